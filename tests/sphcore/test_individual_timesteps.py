"""Individual time-steps: saving against global steps on the Sedov
blast, energy conservation with and without the time-step limiter, the limiter's neighbour
condition, and the wake-up / synchronisation of particles hit by a feedback event."""
import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.initial_conditions import InitialConditions
from sphcore.problems import get_problem, lattices, sedov_blast
from sphcore.run_files import compute_statistics
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation
from sphcore.timeline import dti_of_bin


def scene(path, *overrides, scheme=None):
    return load_scene(path, list(overrides), scheme, scheme_lookup=get_scheme, problem_lookup=get_problem)


def energy(sim):
    s = compute_statistics(sim.particles)
    return s["E_kin"] + s["E_int"]


@pytest.fixture(scope="module")
def sedov_runs(tmp_path_factory):
    """3D Sedov (BCC, 8192 particles) to t = 0.05 three ways: individual steps with the limiter,
    global steps, individual steps without the limiter."""
    runs = {}
    for name, over in {"individual": [], "global": ["TimeIntegration:global_timestep=1"],
                       "no_limiter": ["TimeIntegration:time_step_limiter=0"]}.items():
        sim = Simulation(scene("configs/sedov_3d.yml", *over), tmp_path_factory.mktemp(name),
                         progress=False)
        summary = sim.run()
        p = sim.particles
        fields = dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h)
        runs[name] = dict(summary=summary, energy=energy(sim),
                          metrics=sedov_blast.error_metrics(fields, summary["time"], dim=3))
    return runs


def test_individual_steps_save_updates_and_agree_with_global(sedov_runs):
    """Individual steps do at least 3x fewer particle-updates than global steps (measured 4.5x) while
    the shell density L1 agrees within 15% and the shock radius within one bin of the profile
    (0.01): the two runs differ only by when cold particles far from the shock are updated."""
    ind, glo = sedov_runs["individual"], sedov_runs["global"]
    assert glo["summary"]["updates"] >= 3 * ind["summary"]["updates"]
    assert ind["metrics"]["L1_rho"] == pytest.approx(glo["metrics"]["L1_rho"], rel=0.15)
    assert abs(ind["metrics"]["r_shock"] - glo["metrics"]["r_shock"]) <= 0.0100001


def test_energy_conserved_with_limiter_and_not_without(sedov_runs):
    """E0 = 1 (+1.5e-6 background). With the limiter the total energy stays within 2e-3 (measured
    1.1e-3, the order of the KDK error of the first steps of the point explosion); without it,
    cold particles on long steps are hit by the shock mid-step and the error exceeds 1% (measured
    4.8%): the reason the limiter exists (Saitoh & Makino 2009)."""
    e_init = 1.0 + 1.5e-6
    assert abs(sedov_runs["individual"]["energy"] - e_init) < 2e-3
    assert abs(sedov_runs["no_limiter"]["energy"] - e_init) > 1e-2
    assert sedov_runs["individual"]["summary"]["limited"] > 0


def test_no_active_particle_has_a_neighbour_more_than_two_bins_above(tmp_path):
    """After every step of a Sedov run, every particle that started a step has no gather neighbour
    on a bin more than 2 above its own (the limiter's invariant, section 7)."""
    sim = Simulation(scene("configs/sedov_3d.yml", "InitialConditions:resolution=16",
                           "TimeIntegration:time_end=0.01"), tmp_path, progress=False)
    sim.initialise()
    p = sim.particles
    for _ in range(30):
        ti_prev = sim.ti_current
        sim.advance()
        starting = np.flatnonzero(sim.ti_current % dti_of_bin(p.time_bin) == 0)
        offsets, idx = sim.tree.neighbour_lists(p.x, sim.kernel.gamma * p.h, False)
        for i in starting:
            ngb = idx[offsets[i]:offsets[i + 1]]
            assert np.all(p.time_bin[ngb] <= p.time_bin[i] + 2), (sim.step, i)
        assert sim.ti_current > ti_prev


def hot_and_cold_box(n_side=16, u_cold=1.0, u_hot=100.0):
    """Periodic unit box, BCC lattice, rho = 1, at rest; x < 0.25 hot, the rest cold."""
    x = lattices.bcc(np.array([n_side, n_side, n_side]), np.zeros(3), np.ones(3))
    n = len(x)
    u = np.where(x[:, 0] < 0.25, u_hot, u_cold)
    return InitialConditions(x=x, v=np.zeros((n, 3)), m=np.full(n, 1.0 / n), u=u,
                             h=np.full(n, 1.2348 * n ** (-1 / 3)), ids=np.arange(1, n + 1, dtype=np.int64),
                             box_size=np.ones(3), periodic=np.ones(3, dtype=bool), dim=3, source="test box")


def test_feedback_wakes_and_synchronises_inactive_particles(tmp_path):
    """A cold particle on a long step, heated by 10^4 while it is inactive, is synchronised: its step
    is cut to end now and its new bin satisfies the CFL condition with vsig >= 2 c_new; within the
    same step all its gather neighbours are limited to at most 2 bins above it; the total energy
    exceeds that of an identical run without the injection by exactly the injected amount (1e-9
    relative: the loops are deterministic, so both runs agree bit for bit up to the injection)."""
    cfg = scene("configs/sedov_3d.yml", "TimeIntegration:time_end=1.0", "TimeIntegration:dt_max=0.1")
    sim = Simulation(cfg, tmp_path / "heated", progress=False, ics=hot_and_cold_box())
    ref = Simulation(cfg, tmp_path / "reference", progress=False, ics=hot_and_cold_box())
    for s in (sim, ref):
        s.initialise()
        for _ in range(3):
            s.advance()
    p = sim.particles
    # a cold particle far from the hot slab, inactive at the next step end
    ti_next = sim.next_step_end()
    cold = np.flatnonzero((p.x[:, 0] > 0.6) & (ti_next % dti_of_bin(p.time_bin) != 0))
    assert cold.size, "the cold region should be on longer steps than the hot one"
    target = int(p.ids[cold[0]])
    old_bin = int(p.time_bin[cold[0]])
    u_old = float(p.u[cold[0]])
    m = float(p.m[cold[0]])
    sim.heat(target, 1e4 * u_old)
    sim.advance()
    ref.advance()
    i = int(np.flatnonzero(p.ids == target)[0])
    assert sim.synchronised == 1
    new_bin = int(p.time_bin[i])
    assert new_bin < old_bin
    dt_new = dti_of_bin(new_bin) * sim.timeline.time_base
    c_new = np.sqrt(5.0 / 3.0 * (2.0 / 3.0) * 1e4 * u_old)
    assert dt_new <= 2 * 0.1 * sim.kernel.gamma * p.h[i] / (2 * c_new) * (1 + 1e-12)
    assert sim.ti_current % dti_of_bin(new_bin) == 0            # its new step starts now
    offsets, idx = sim.tree.neighbour_lists(p.x, sim.kernel.gamma * p.h, False)
    ngb = idx[offsets[i]:offsets[i + 1]]
    assert np.all(p.time_bin[ngb] <= new_bin + 2)
    assert sim.limited > 0
    injected = m * (1e4 - 1.0) * u_old
    assert energy(sim) - energy(ref) == pytest.approx(injected, rel=1e-9)


@pytest.mark.parametrize("scheme,energy_tolerance", [("traditional", 1e-2), ("sphenix", 1e-2), ("anarchy-pe", 0.3)])
def test_every_scheme_runs_sedov_with_individual_steps(tmp_path, scheme, energy_tolerance):
    """Each scheme runs the 3D Sedov blast (resolution 16) with individual steps by default: fewer
    particle-updates than steps x particles, the shock where the similarity solution puts it to
    within 2 bins of the profile (0.02; at 1024 particles the shell is ~2 h wide), and total energy
    within 1% for the density-energy schemes. ANARCHY-PE loses energy here (measured 23% with
    individual steps, 17% global): its dissipation is converted to dA/dt at fixed rhobar, but rhobar
    of every neighbour depends on the particle's A (weights A^(1/gamma)), so the energy implied by
    (A, rhobar) is not conserved when A changes; without conduction the loss is 2%, without any
    dissipation 0.2%. The bound keeps that documented weakness visible without hiding a larger one."""
    sim = Simulation(scene("configs/sedov_3d.yml", "InitialConditions:resolution=16", scheme=scheme),
                     tmp_path, progress=False)
    summary = sim.run()
    assert not sim.global_timestep and sim.limiter
    assert summary["updates"] < 0.8 * summary["steps"] * sim.particles.n
    p = sim.particles
    m = sedov_blast.error_metrics(dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h), summary["time"], dim=3)
    assert abs(m["r_shock"] - m["r_shock_exact"]) < 0.02 + 1.5 * m["h_shell"]
    assert abs(energy(sim) - 1.0) < energy_tolerance
