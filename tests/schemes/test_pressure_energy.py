"""Pressure-energy SPH plugin (SWIFT PressureEnergy): the smoothed pressure and its identities,
conservation of the force loop, the weighted-pressure drift, the Sod shock tube in 1D and 3D and
the square test.

Small particle sets are driven through the bound scheme methods of a Simulation built from
generated initial conditions (helpers of the ANARCHY-PE and SPHENIX tests); the Sod tests run the
full integrator. Long runs are marked slow; SPH_TEST_SCALE (0 < s <= 1) scales their resolution,
and what they assert does not depend on it (ratios to a reference run at the same resolution, or
bounds that hold at every resolution measured).
"""
from __future__ import annotations

import contextlib
import io
import os
import warnings

import numpy as np
import pytest

from drivers.cli import main
from drivers.compare import read_statistics, snapshot_fields
from sphcore.problems import sod_shock
from sphcore.scheme import get_scheme
from sphcore.snapshot import read_snapshot
from test_anarchy_pe import contact_ics, lattice_ics, make_sim, periodic_distance, run_square
from test_sphenix import _in_repo, run_sod  # noqa: F401 (fixture)
from test_traditional import one_thread  # noqa: F401 (fixture: one OpenMP thread)

SCHEME = "pressure-energy"
GAMMA = 5.0 / 3.0
#: resolution factor of the slow tests (CI runs them smaller)
SCALE = float(os.environ.get("SPH_TEST_SCALE", "1"))


def scaled(n: int, minimum: int) -> int:
    """A slow test's resolution n times SPH_TEST_SCALE, at least `minimum`, rounded to even."""
    return max(minimum, 2 * int(round(0.5 * n * SCALE)))


def force(sim):
    """Density and force loops with every particle active."""
    sim.hydro.density(sim.tree, sim.all_active)
    sim.hydro.force(sim.tree, sim.all_active)


def energy_rate_residual(p):
    """|sum m (v . a + du/dt)| / sum m (|v . a| + |du/dt|): zero up to round-off when every pair's
    work and heating cancel."""
    va = np.einsum("ij,ij->i", p.v, p.a_hydro)
    return abs(np.sum(p.m * (va + p.du_dt))) / np.sum(p.m * (np.abs(va) + np.abs(p.du_dt)))


def test_descriptor_and_default_parameters():
    """The registry entry: u as the thermodynamic variable, density and force loops only, no
    start-up rerun, and SWIFT PressureEnergy's one key (fixed alpha 0.8); feedback sets no switch."""
    scheme = get_scheme(SCHEME)
    assert scheme.thermodynamic_variable == "u" and not scheme.extra_init_density
    assert scheme.loops == ("density", "force") and scheme.feedback_sets == ()
    assert {p.name: p.default for p in scheme.parameters} == {"viscosity_alpha": 0.8}


# ------------------------------------------------------------------------------------------------
# Identities of the smoothed pressure and conservation of the force loop

def test_uniform_u_reduces_to_density_energy_sph(tmp_path):
    """For uniform u (perturbed 3D lattice, masses spread by 30 %, random velocities):
    Pbar = (gamma-1) u rho, F_i = u F_i(density-energy), so f_ij u_j = u (1 - F_i^DE/m_j) and the
    acceleration and du/dt equal traditional SPH's (same h: h depends on positions only) to
    round-off (1e-12 relative to the largest |a|, |du/dt|; measured ~1e-15), without viscosity
    (traditional's has f_ij in it, this scheme's does not); nor is dh/dt compared, for the same
    reason."""
    rng = np.random.default_rng(5)
    n = 8 ** 3
    ics = lattice_ics(3, 8, u=1.5, jitter=0.3, v_scale=0.3, masses=rng.uniform(0.7, 1.3, n) / n, seed=2)
    pe = make_sim(tmp_path / "pe", ics, ["SPH:viscosity_alpha=0"], scheme=SCHEME).particles
    tr = make_sim(tmp_path / "tr", ics, ["SPH:viscosity_alpha=0"], scheme="traditional").particles
    np.testing.assert_array_equal(pe.h, tr.h)
    np.testing.assert_allclose(pe.P, (GAMMA - 1.0) * 1.5 * pe.rho, rtol=1e-13)
    np.testing.assert_allclose(pe.F, 1.5 * tr.F, rtol=1e-12, atol=1e-12 * np.abs(pe.F).max())
    assert np.abs(pe.a_hydro - tr.a_hydro).max() < 1e-12 * np.abs(tr.a_hydro).max()
    assert np.abs(pe.du_dt - tr.du_dt).max() < 1e-12 * np.abs(tr.du_dt).max()


def test_momentum_and_energy_rate_conservation(tmp_path):
    """All active, perturbed 3D lattice with random u in [0.5, 2], masses spread by 30 % and
    velocities at Mach ~ 0.5 (viscosity acts): the pair bracket of the equation of motion is
    symmetric in i <-> j and its work on i is the heating of the energy equation, so
    |sum m a| / sum m |a| < 1e-12 and sum m (v . a + du/dt) = 0 to 1e-13 of sum m (|v.a| + |du/dt|)
    (float64 round-off of ~60-term sums; measured ~1e-17)."""
    rng = np.random.default_rng(7)
    n = 8 ** 3
    ics = lattice_ics(3, 8, u=rng.uniform(0.5, 2.0, n), jitter=0.3, v_scale=0.5,
                      masses=rng.uniform(0.7, 1.3, n) / n, seed=3)
    sim = make_sim(tmp_path, ics, scheme=SCHEME)
    p = sim.particles
    assert np.ptp(p.u) > 1.0 and np.abs(p.P / ((GAMMA - 1.0) * p.rho * p.u) - 1.0).max() > 0.1
    ma = p.m[:, None] * p.a_hydro
    assert np.linalg.norm(ma.sum(axis=0)) / np.linalg.norm(ma, axis=1).sum() < 1e-12
    assert energy_rate_residual(p) < 1e-13


def test_contact_in_pressure_equilibrium(tmp_path):
    """The 2D contact of the ANARCHY-PE test (rho 1 | 0.25 at P = 1, cubic spline, alpha 0, all
    active), over |x - 12| < 6: the smoothed pressure sees the pressure equilibrium that the
    density-energy pressure (gamma-1) rho u misses. Measured: traditional max |a_x| 2.02,
    max |P - 1| 0.51; pressure-energy max |a_x| 0.109 (ratio 0.054), max |Pbar - 1| 0.108. Asserted (the ANARCHY-PE bounds): max |a_x| <= 0.25 and max |Pbar - 1|
    <= 0.5 of traditional's."""
    sims = {s: make_sim(tmp_path / s, contact_ics(), ["SPH:kernel=cubic_spline", "SPH:viscosity_alpha=0"],
                        scheme=s) for s in (SCHEME, "traditional")}
    out = {}
    for s, sim in sims.items():
        p = sim.particles
        sel = np.abs(p.x[:, 0] - 12.0) < 6.0
        out[s] = np.abs(p.a_hydro[sel, 0]).max(), np.abs(p.P[sel] - 1.0).max()
    (a_pe, dP_pe), (a_tr, dP_tr) = out[SCHEME], out["traditional"]
    assert a_tr > 1.0 and dP_tr > 0.4
    assert a_pe <= 0.25 * a_tr and dP_pe <= 0.5 * dP_tr, out


def test_weighted_pressure_drift(tmp_path):
    """Inject 100x u into one particle i of a uniform 2D lattice at rest (feedback_reset), drift
    without a density loop, then re-sum (the approximation inactive particles live with):
    * drift: Pbar_i is rescaled by i's own energy ratio, exactly 100 Pbar_old (1e-12); every
      other particle keeps its Pbar (its own u did not change);
    * re-sum: Pbar_i gains only its self term, (gamma-1) m (u_new - u_old) W(0,h) h^-2 (asserted
      to 1e-12 against this closed form); with the quintic spline in 2D that is a factor
      1 + 99 w_self, w_self = m W(0) h^-2 / rho = 0.39, so the drifted value is ~2.5x too high
      (asserted > 2); the neighbours' re-summed Pbar_j rise (they see the hot energy), which their
      drifted values ignored (asserted: all >= 1, max > 2);
    * u_i stays u_new (the energy itself is conserved, unlike the pressure-entropy scheme)."""
    sim = make_sim(tmp_path, lattice_ics(2, 16, u=1.0), ["SPH:kernel=quintic_spline"], scheme=SCHEME)
    p = sim.particles
    i = 77
    P_old, u_old, h_i = p.P.copy(), p.u[i], p.h[i]
    u_new = 100.0 * u_old
    sim.hydro.feedback_reset([i], u_new)
    sim.hydro.drift(1e-4)
    drifted = p.P.copy()
    own_ratio = np.where(np.arange(p.n) == i, 100.0, 1.0)
    np.testing.assert_allclose(drifted, own_ratio * P_old, rtol=1e-12)
    near = (periodic_distance(p, i) < sim.kernel.gamma * p.h) & (own_ratio == 1.0)

    sim.hydro.density(sim.tree, sim.all_active)
    expected = P_old[i] + (GAMMA - 1.0) * p.m[i] * (u_new - u_old) * sim.kernel.w_root / h_i ** 2
    assert p.P[i] == pytest.approx(expected, rel=1e-12)
    assert drifted[i] / p.P[i] > 2.0
    rise = p.P[near] / drifted[near]
    assert near.sum() >= 8 and np.all(rise >= 1.0) and rise.max() > 2.0, rise
    assert p.u[i] == pytest.approx(u_new, rel=1e-12)


# ------------------------------------------------------------------------------------------------
# Sod shock tube 1D (configs/sod_shock_1d.yml: quartic spline, CFL 0.1, t = 0.2), global steps

@pytest.fixture(scope="module")
def sod(tmp_path_factory):
    """(metrics, final energy, simulation) of the global-step runs at 200 and 400."""
    return {(s, res): run_sod(tmp_path_factory.mktemp(f"{s}{res}"), s, res)
            for s in (SCHEME, "traditional") for res in (200, 400)}


#: L1 (pooled wave windows) upper bounds: the measured pressure-energy values plus ~10 %
#: (deterministic runs). Measured (rho, P, v, u): 200: 0.01871, 0.02343, 0.03432, 0.04147;
#: 400: 0.01036, 0.01325, 0.02174, 0.02582; 800 (slow test): 0.00531, 0.00682, 0.01020, 0.01298.
#: (Traditional on the same ICs: 200: 0.0169, 0.0217, 0.0276, 0.0385; 400: 0.0091, 0.0118,
#: 0.0175, 0.0239; the pressure-energy shock is a little wider, its contact much cleaner.)
SOD_L1_MAX = {200: dict(rho=0.0206, P=0.0258, v=0.0378, u=0.0456),
              400: dict(rho=0.0114, P=0.0146, v=0.0239, u=0.0284)}


def test_sod_l1(sod):
    """L1 errors against the exact solution (sod_shock.error_metrics) below the measured bounds,
    and each shrinks by > 1.4 from 200 to 400 (measured 1.58-1.81: first order at the
    discontinuities)."""
    for res, bounds in SOD_L1_MAX.items():
        metrics = sod[SCHEME, res][0]
        for q, bound in bounds.items():
            assert metrics[f"L1_{q}"] < bound, (res, q, metrics[f"L1_{q}"])
    for q in SOD_L1_MAX[200]:
        assert sod[SCHEME, 200][0][f"L1_{q}"] > 1.4 * sod[SCHEME, 400][0][f"L1_{q}"], q


def test_sod_contact_blip_smaller_than_traditional(sod):
    """The smoothed pressure removes most of the pressure blip at the contact (max |P - p*|/p*
    within 3h of it): measured 0.0433 / 0.0407 (0.0405 at 800) against traditional's 0.148 /
    0.146. Asserted: below 0.35 of traditional's at both resolutions."""
    for res in (200, 400):
        pe, tr = sod[SCHEME, res][0]["contact_blip"], sod["traditional", res][0]["contact_blip"]
        assert pe < 0.35 * tr, (res, pe, tr)


def test_sod_energy_global_steps(sod):
    """Global steps. (1) The pair terms conserve energy to round-off: a density and force loop
    with every particle active on the final state gives sum m (v . a + du/dt) = 0 to 1e-13 of
    sum m (|v . a| + |du/dt|) (measured ~1e-17). (2) What is left over the run is the KDK
    integration error at the shock, first order in dt: (E(0.2) - E_IC)/E_IC = -1.53e-5 / -7.6e-6
    at 200 / 400 (-3.7e-6 at 800). Asserted: below 3e-5 and 2e-5, and falling by > 1.5 per
    doubling."""
    drifts = []
    for res, bound in ((200, 3e-5), (400, 2e-5)):
        _, E, sim = sod[SCHEME, res]
        E0 = float(np.sum(sim.ics.m * sim.ics.u))
        drifts.append(abs(E - E0) / E0)
        assert drifts[-1] < bound, (res, drifts[-1])
        force(sim)
        assert energy_rate_residual(sim.particles) < 1e-13
    assert drifts[0] > 1.5 * drifts[1]


@pytest.mark.slow
def test_sod_convergence_and_individual_steps(tmp_path):
    """At 800 (times SPH_TEST_SCALE) with global steps and with the default individual steps
    and limiter. Global: L1 below the 400 bounds scaled as 1/resolution plus 10 % (measured at
    800: 0.0053, 0.0068, 0.0102, 0.0130, i.e. 1.95-2.13 per doubling). Individual steps: L1
    within 35 % of the global-step run (measured at 800: rho +3 %, P +2 %, u +11 %, v +28 %, the
    shock window's velocity profile the most sensitive to the step hierarchy) and the energy
    within 5e-4 of E_IC (measured +2.0e-4 / +1.5e-4 / +1.2e-4 at 200 / 400 / 800, traditional
    +1.1e-4 / 8.2e-5 / 6.7e-5). The excess over traditional is the weighted-pressure drift: an
    inactive particle's Pbar ignores its active neighbours' energy changes, so the pressure of a
    pair is not the same on its two sides' steps; 5e-4 is the bound the SPHENIX test holds
    individual steps to, and holds at every resolution measured."""
    res = scaled(800, 200)
    glob, _, _ = run_sod(tmp_path / "global", SCHEME, res)
    indiv, E, sim = run_sod(tmp_path / "individual", SCHEME, res, global_steps=False)
    for q, bound in SOD_L1_MAX[400].items():
        assert glob[f"L1_{q}"] < 1.1 * bound * 400 / res, (q, glob[f"L1_{q}"])
        assert indiv[f"L1_{q}"] < 1.35 * glob[f"L1_{q}"], (q, indiv[f"L1_{q}"], glob[f"L1_{q}"])
    E0 = float(np.sum(sim.ics.m * sim.ics.u))
    assert abs(E - E0) / E0 < 5e-4


# ------------------------------------------------------------------------------------------------
# Sod shock tube 3D: `sph run configs/sod_shock_3d.yml --scheme pressure-energy` (BCC lattices,
# quartic spline, individual time-steps)

def sph_run_sod_3d(out, scheme, resolution):
    """Run the 3D Sod scene through the command line; returns (metrics at t = 0.2, relative
    energy change over the run from statistics.txt)."""
    args = ["run", "configs/sod_shock_3d.yml", "--scheme", scheme, "--output-dir", str(out),
            "--no-progress", "--threads", "1", "--set", f"InitialConditions:resolution={resolution}"]
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(args) == 0, err.getvalue()
    snap = read_snapshot(sorted(out.glob("*.hdf5"))[-1])
    assert float(np.ravel(snap["header"]["Time"])[0]) == pytest.approx(0.2)
    stats = read_statistics(out / "statistics.txt")
    E = stats["E_kin"] + stats["E_int"]
    return sod_shock.error_metrics(snapshot_fields(snap), 0.2, GAMMA, dim=3), abs(E[-1] - E[0]) / E[0]


def assert_sod_3d(tmp_path, resolution, measured):
    """Pressure-energy against the exact solution and traditional SPH at `resolution`: L1 of rho, P,
    v below `measured` + 10 % when given, rho and P no worse than traditional's + 5 %, the contact
    pressure L1 below half of traditional's, the energy within 1e-3 (individual steps)."""
    pe, dE_pe = sph_run_sod_3d(tmp_path / "pe", SCHEME, resolution)
    tr, _ = sph_run_sod_3d(tmp_path / "tr", "traditional", resolution)
    for q, value in (measured or {}).items():
        assert pe[f"L1_{q}"] < 1.1 * value, (q, pe[f"L1_{q}"])
    for q in ("rho", "P"):
        assert pe[f"L1_{q}"] < 1.05 * tr[f"L1_{q}"], (q, pe[f"L1_{q}"], tr[f"L1_{q}"])
    assert pe["L1_P_contact"] < 0.5 * tr["L1_P_contact"], (pe["L1_P_contact"], tr["L1_P_contact"])
    assert dE_pe < 1e-3
    return pe


def test_sod_3d(tmp_path):
    """Resolution 16 (2304 particles, ~1 s each). Measured pressure-energy L1 rho, P, v 0.0442,
    0.0513, 0.0693 (traditional 0.0455, 0.0532, 0.0674), contact-window pressure L1 0.0121
    against traditional's 0.0376, energy change 6.5e-5 (1e-3 allowed: individual steps, as the
    spec's expected order for KDK)."""
    assert_sod_3d(tmp_path, 16, dict(rho=0.0442, P=0.0513, v=0.0693))


@pytest.mark.slow
def test_sod_3d_converges(tmp_path):
    """Resolution 32 times SPH_TEST_SCALE (18432 particles, ~15 s each). Measured at 32: L1 rho, P,
    v 0.0253, 0.0281, 0.0395 (traditional 0.0266, 0.0327, 0.0441), contact pressure L1 0.0077
    against 0.0379, energy 2.0e-5. Asserted as at 16, and the L1 of rho below resolution 16's
    measured 0.0442 scaled by (16/res)^0.8 (measured exponent 0.80)."""
    res = scaled(32, 16)
    pe = assert_sod_3d(tmp_path, res, None)
    assert pe["L1_rho"] < 1.1 * 0.0442 * (16 / res) ** 0.8


# ------------------------------------------------------------------------------------------------
# Square test (configs/square_test_2d.yml), L = 32 (1792 particles, quartic spline)

@pytest.mark.slow
def test_square_keeps_its_corners(tmp_path):
    """To t = 0.5 times SPH_TEST_SCALE (at least 0.125; ~256 steps, ~20 s per scheme at 0.5). The
    smoothed pressure has no spurious surface tension at the square's edges. Measured (corner fill
    at t = 0: 0.953 for all, the interpolation's own rounding at this resolution):
      t = 0.5    pressure-energy corner fill 0.905, L1_shape 0.0075, P noise mean 0.019;
                 ANARCHY-PE 0.828, 0.0158, 0.016; traditional 0.018, 0.042, 0.062;
      t = 0.125  pressure-energy 0.929, 0.0048, 0.018; ANARCHY-PE 0.929, 0.0088, 0.017;
                 traditional 0.663, 0.022, 0.073.
    (Pressure-energy has no conduction; ANARCHY-PE's switch smooths u across the contact, which
    erodes its corners.) Asserted at either time: corner fill at least ANARCHY-PE's (-0.01) and
    above traditional's by > 0.2; L1_shape at most ANARCHY-PE's and below 0.5 of traditional's;
    the mean pressure noise below 0.5 of traditional's; no spurious motion (E_kin ratio < 1e-3)."""
    t_end = max(0.125, 0.5 * SCALE)
    pe, ap, tr = (run_square(tmp_path / s, s, t_end=t_end) for s in (SCHEME, "anarchy-pe", "traditional"))
    assert pe["corner_fill_initial"] == ap["corner_fill_initial"] == tr["corner_fill_initial"] > 0.9
    assert pe["corner_fill"] >= ap["corner_fill"] - 0.01, (pe, ap)
    assert pe["corner_fill"] > tr["corner_fill"] + 0.2, (pe, tr)
    assert pe["L1_shape"] <= ap["L1_shape"] and pe["L1_shape"] < 0.5 * tr["L1_shape"], (pe, ap, tr)
    assert pe["P_noise_mean"] < 0.5 * tr["P_noise_mean"]
    assert pe["E_kin_ratio"] < 1e-3
