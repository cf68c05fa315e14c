"""Pressure-energy SPH on the problems that single out smoothed pressures: cooling under multiple
time-steps (the inactive neighbour's pressure, static and in a run) and a feedback event (the
injected energy against the request). Helpers are those of the problems' own tests."""
import warnings

import numpy as np
import pytest

from sphcore.problems import cooling_multidt as cm, feedback_event as fe
from sphcore.timeline import MAX_NR_TIMESTEPS, max_active_bin
from test_cooling_multidt import _neighbour_pressure, make_sim
from test_feedback_event import make_sim as make_feedback_sim

SCHEME = "pressure-energy"
GAMMA = 5.0 / 3.0
#: background temperature of the feedback event [K]
T_BG = 3187.5


def test_neighbour_pressure_carries_the_hot_energy(tmp_path):
    """Part 1 of the cooling multi-dt problem with the scheme's own loops: on the static lattice the
    hot particle's nearest neighbour has Pbar = (gamma-1) sum_k m_k u_k W_jk, which contains the
    hot energy with the weight f = W_j,hot / sum_k W_jk. An inactive neighbour keeps that Pbar
    while the hot particle cools, so it is off by 1 - f + 100 f: the problem's reference gives 7.09
    (pressure-energy) against 2.95 (pressure-entropy, A ~ u) for the cubic spline, and 6.99 against
    2.91 for the scene's quartic spline (f = 0.061). Measured 6.9917 (8e-6 from the reference: the
    h iteration's tolerance); ANARCHY-PE on the same lattice 4.37. Asserted: the scheme's ratio
    equals the reference's to 1e-3, and exceeds the pressure-entropy factor by > 1.5."""
    hot, j_hot = _neighbour_pressure(tmp_path, SCHEME, cooled=False)
    cold, j_cold = _neighbour_pressure(tmp_path, SCHEME, cooled=True)
    ref = cm.static_reference("quartic_spline")
    assert j_hot == j_cold
    assert hot / cold == pytest.approx(ref["pressure_energy"], rel=1e-3)
    assert ref["pressure_energy"] > 1.5 * ref["pressure_entropy"]


def worst_inactive_pressure_error(tmp_path, scheme, t_end=0.01):
    """Part 2, variant 'single', individual steps and the limiter, to t_end (the hot particle
    cools within its first ~2e-3): after every step, for each neighbour j of the heated particle
    (r < H_j) that was inactive in it, the pressure the force loop used against the truth
    recomputed from the current state (the scheme's own pressure formula with the sums redone:
    Pbar_j = (gamma-1) sum_k m_k u_k W_jk for pressure-energy, (gamma-1) rho_j u_j with
    rho_j = sum_k m_k W_jk for density-energy SPH). Returns max |P_used / P_true - 1|."""
    sim = make_sim(tmp_path, f"TimeIntegration:time_end={t_end}", scheme=scheme)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim.initialise()
        p, k, worst = sim.particles, sim.kernel, 0.0
        smoothed = sim.hydro.name == SCHEME
        while sim.ti_current < MAX_NR_TIMESTEPS:
            ti_next = sim.next_step_end()
            inactive = p.time_bin > max_active_bin(ti_next)
            ids_inactive = p.ids[inactive]
            sim.advance(ti_next)
            hot = int(np.flatnonzero(p.ids == 1)[0])
            d = p.x - p.x[hot]
            d -= np.round(d)
            r = np.sqrt(np.einsum("ij,ij->i", d, d))
            near = np.flatnonzero((r < k.gamma * p.h) & np.isin(p.ids, ids_inactive))
            for j in near:
                dj = p.x - p.x[j]
                dj -= np.round(dj)
                w = k.W(np.sqrt(np.einsum("ij,ij->i", dj, dj)), p.h[j])
                true = (GAMMA - 1.0) * (np.sum(p.m * p.u * w) if smoothed else np.sum(p.m * w) * p.u[j])
                worst = max(worst, abs(p.P[j] / true - 1.0))
    return worst


@pytest.mark.slow
def test_inactive_neighbours_use_a_stale_pressure_in_a_run(tmp_path):
    """Part 2 (metric 3, the pressure consistency), the scene to t = 0.01. Density-energy SPH: an
    inactive neighbour's P = (gamma-1) rho u is its own, wrong only by the drift of rho
    (measured 1.1e-4, SPHENIX; asserted < 1e-2). Pressure-energy: the neighbours on longer steps
    keep the hot particle's energy in Pbar, which falls over its ~10 cooling-limited steps, for
    up to three of those steps (the limiter's two bins), so the force loop uses a pressure up to
    31 per cent too high (measured max |Pbar_used/Pbar_true - 1| = 0.307; ANARCHY-PE 2.5). Asserted:
    > 0.1 and > 1000x SPHENIX's. The same run's energy budget and motion (to t = 0.1,
    not repeated here) show how little that costs at this set-up: accounting error 1.1e-2 against
    SPHENIX's 9.3e-3, kinetic energy 3.8e-4 against 2.9e-4 of E_rad, and the multi-dt run's
    neighbour velocities within 1.8 per cent rms of the global-step run's (SPHENIX 1.6 per cent);
    the 'many' variant gives 3.2e-2 against 2.4e-2 and 1.7 per cent for both: the stale
    pressures last a few hot steps and their kicks are small."""
    density = worst_inactive_pressure_error(tmp_path / "sphenix", "sphenix")
    smoothed = worst_inactive_pressure_error(tmp_path / SCHEME, SCHEME)
    assert density < 1e-2 and smoothed > 0.1 and smoothed > 1000.0 * density, (density, smoothed)


# ------------------------------------------------------------------------------------------------
# Feedback event (configs/feedback_event_3d.yml --scheme pressure-energy, resolution 16: 8192
# particles), metric 1: the injected energy against the request

def with_event(sim, action):
    """Call action() (the start-up or the run) of a feedback-scene simulation, warnings silenced;
    returns (sum m u before it, the energy the Feedback effect requested)."""
    before = float(np.sum(sim.particles.m * sim.particles.u))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        action()
    return before, next(e for e in sim.effects if e.section == "Feedback").injected


def injected_over_requested(tmp_path, scheme, jump):
    """The scene's event at t = 0 heats particle 1 from u_bg to jump x u_bg. Returns (energy added
    / the request) right after the injection and after the scheme's loops have re-summed every
    smoothed quantity with the new energy (the energy the scheme then holds, sum m u, minus the
    energy before)."""
    sim = make_feedback_sim(tmp_path, f"Feedback:delta_T={(jump - 1.0) * T_BG!r}", scheme=scheme)
    p = sim.particles
    before, requested = with_event(sim, sim.initialise)
    at_injection = (float(np.sum(p.m * p.u)) - before) / requested
    for loop in sim.scheme.loops:
        getattr(sim.hydro, loop)(sim.tree, sim.all_active)
    return at_injection, (float(np.sum(p.m * p.u)) - before) / requested


@pytest.mark.parametrize("jump", [10.0, 100.0, 10 ** 3.5, 1e4])
def test_feedback_injects_the_requested_energy(tmp_path, jump):
    """Metric 1 for the four jumps of the problem (10, 10^2, 10^3.5, 10^4 x u_bg). The scheme sets
    u = u_new and rescales only the particle's own Pbar; the re-sum changes every Pbar but no u,
    so the energy added is the request to round-off (1e-12; measured 4e-15 at most) at injection
    and after the re-sum. The metric can fail: ANARCHY-PE, which sets A at the current weighted
    density, holds 0.682, 0.491, 0.396 and 0.387 of the request after the re-sum (asserted for the
    smallest jump: below 0.8)."""
    assert injected_over_requested(tmp_path / SCHEME, SCHEME, jump) == pytest.approx((1.0, 1.0), abs=1e-12)
    if jump == 10.0:
        assert injected_over_requested(tmp_path / "anarchy-pe", "anarchy-pe", jump)[1] < 0.8


def test_feedback_energy_budget_like_density_energy_sph(tmp_path):
    """The scene's own event (10^7.5 K, cooling on) to 2 Myr: E_kin + E_th + E_rad - E_before
    equals the request to 2 per cent, as for density-energy SPH (measured +0.99 per cent,
    traditional +0.78 per cent: the first steps of the 10^4x hotter particle, see the SPHENIX
    budget test)."""
    t_end = 2.0 * fe.constants()["myr"]
    sim = make_feedback_sim(tmp_path, f"TimeIntegration:time_end={t_end}", f"Snapshots:delta_time={t_end}",
                            f"TimeIntegration:dt_max={t_end}", f"Statistics:delta_time={t_end / 10}",
                            scheme=SCHEME)
    before, requested = with_event(sim, sim.run)
    p = sim.particles
    total = float(np.sum(p.m * (p.u + 0.5 * np.einsum("ij,ij->i", p.v, p.v)))) + sim.statistics()["E_rad"]
    assert abs((total - before) / requested - 1.0) < 0.02
