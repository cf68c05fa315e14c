"""Traditional SPH (SWIFT Minimal): conservation, symmetry and Sod accuracy.

Instantaneous checks call the compiled loops on particle sets built here (``sim.initialise()`` runs
density, force and the first half kick; the kick changes only v_full and u_full, so ``a_hydro`` and
``du_dt`` are the force loop's output for the initial predicted v and u). Runs use the Sod scenes of
``configs/``.
"""
import warnings
from pathlib import Path

import numpy as np
import pytest
import swiftsimio
import unyt

from sphcore.config import ConfigWarning, load_scene
from sphcore.initial_conditions import InitialConditions
from sphcore.openmp import has_openmp, max_threads, set_num_threads
from sphcore.problems import get_problem, sod_shock
from sphcore.run_files import STATISTICS_COLUMNS, compute_statistics
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
SCENE_1D = CONFIGS / "sod_shock_1d.yml"
SCENE_3D = CONFIGS / "sod_shock_3d.yml"
ETA = 1.2348


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Run this module's simulations on one OpenMP thread. Results do not depend on the thread count
    (checked bit for bit below), the problems are small (<= 2304 particles) and a single thread keeps
    the wall time predictable when the machine is shared (OpenMP's spin-waiting makes 2 threads on 2
    busy cores many times slower)."""
    before = max_threads()
    set_num_threads(1)
    yield
    set_num_threads(before)


def load(path, *overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scene(path, list(overrides), scheme_lookup=get_scheme, problem_lookup=get_problem)


def lattice_ics(dim, side, *, perturb=0.0, v_rms=0.0, masses=None, u=None, seed=0):
    """Unit-spacing periodic lattice, optionally perturbed (uniform, +-perturb/2 per axis) and moving."""
    rng = np.random.default_rng(seed)
    g = np.arange(side) + 0.5
    mesh = np.meshgrid(*([g] * dim), indexing="ij")
    n = mesh[0].size
    x, v = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(dim):
        x[:, k] = mesh[k].ravel() + perturb * (rng.random(n) - 0.5)
        v[:, k] = v_rms * rng.normal(size=n)
    box = np.ones(3)
    box[:dim] = side
    x[:, :dim] %= side
    return InitialConditions(x=x, v=v, m=np.ones(n) if masses is None else masses,
                             u=np.ones(n) if u is None else u, h=np.full(n, ETA), ids=np.arange(1, n + 1),
                             box_size=box, periodic=np.arange(3) < dim, dim=dim, source="test lattice")


def initialised(tmp_path, ics, *overrides):
    sim = Simulation(load(SCENE_1D, *overrides), tmp_path, overwrite=True, progress=False, ics=ics)
    sim.initialise()
    return sim


def residuals(p):
    """(|sum m a| / sum m |a|, |sum m (v.a + du/dt)| / sum m |v.a|) with the predicted v."""
    ma = p.m[:, None] * p.a_hydro
    mom = np.linalg.norm(ma.sum(0)) / np.linalg.norm(ma, axis=1).sum()
    va = np.einsum("ij,ij->i", p.v, p.a_hydro)
    energy = abs(np.sum(p.m * (va + p.du_dt))) / np.sum(p.m * np.abs(va))
    return mom, energy


# ---------------------------------------------------------------------------------------------
# instantaneous conservation and symmetry

@pytest.mark.parametrize("masses", ["equal", "unequal"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_momentum_and_energy_conserved_by_the_pair_force(tmp_path, dim, masses):
    """All particles active on a perturbed lattice (30 % of the spacing) with random velocities
    (Mach ~ 1, so the viscosity and the Balsara switch act) and random u; optionally random masses
    (factor 4 spread, so f_ij = 1 - F_i/m_j differs from f_ji).

    The force of traditional SPH is pairwise antisymmetric (r_ij = -r_ji from the minimum
    image, the pair set r < max(H_i, H_j) symmetric), so sum m a = 0, and its du/dt is built so that
    sum m (v.a + du/dt) = 0 exactly (pressure and viscous parts cancel pair by pair). What remains is
    float64 summation round-off, ~1e-16 times sqrt(terms): both residuals must be < 1e-12.
    Measured: momentum ~1e-17, energy ~1e-16."""
    side = {1: 64, 2: 16, 3: 8}[dim]
    n = side ** dim
    rng = np.random.default_rng(dim)
    m = rng.uniform(0.5, 2.0, n) if masses == "unequal" else None
    ics = lattice_ics(dim, side, perturb=0.3, v_rms=1.0, masses=m, u=rng.uniform(0.5, 1.5, n), seed=dim)
    sim = initialised(tmp_path, ics)
    p = sim.particles
    assert np.any(p.B > 0.05), "the viscosity must be switched on for this test to mean anything"
    mom, energy = residuals(p)
    assert mom < 1e-12
    assert energy < 1e-12


def test_two_particle_pair_antisymmetry(tmp_path):
    """Two active particles (1D, open box) with different masses, h, u and velocities approaching
    each other: m_1 a_1 = -m_2 a_2 to round-off (the pair force is antisymmetric term by term) and
    the energy identity holds for the pair alone."""
    x = np.zeros((2, 3))
    x[:, 0] = [1.0, 1.8]
    v = np.zeros((2, 3))
    v[:, 0] = [0.7, -0.4]
    ics = InitialConditions(x=x, v=v, m=np.array([1.0, 2.5]), u=np.array([1.0, 3.0]),
                            h=np.array([0.6, 0.9]), ids=np.array([1, 2]), box_size=np.array([4.0, 1, 1]),
                            periodic=np.array([False] * 3), dim=1, source="pair")
    sim = initialised(tmp_path, ics)
    p = sim.particles
    ma = p.m * p.a_hydro[:, 0]
    assert abs(ma[0]) > 0.1
    assert abs(ma[0] + ma[1]) <= 1e-14 * abs(ma[0])
    assert np.all(p.a_hydro[:, 1:] == 0.0)
    mom, energy = residuals(p)
    assert energy < 1e-14


@pytest.mark.parametrize("kernel", ["cubic_spline", "quartic_spline", "wendland_c2"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_lattice_at_rest_feels_no_force(tmp_path, dim, kernel):
    """A uniform lattice at rest is in equilibrium: by symmetry every particle's pressure forces cancel,
    so |a| < 1e-12 P/(rho h) (the size of one neighbour's term; the cancellation leaves summation
    round-off), du/dt = 0 exactly (every v_ij = 0) and vsig = 2c (mu = 0, all c equal to round-off:
    rho differs between particles by ~1e-15 only). No compression: div v = 0, so Balsara B = 0."""
    side = {1: 32, 2: 16, 3: 10}[dim]
    sim = initialised(tmp_path, lattice_ics(dim, side), f"SPH:kernel={kernel}")
    p = sim.particles
    scale = p.P / (p.rho * p.h)
    assert np.all(np.linalg.norm(p.a_hydro, axis=1) < 1e-12 * scale)
    assert np.all(p.du_dt == 0.0)
    np.testing.assert_allclose(p.vsig, 2.0 * p.c, rtol=1e-12)
    assert np.all(p.div_v == 0.0) and np.all(p.B == 0.0)


# ---------------------------------------------------------------------------------------------
# Sod 1D convergence

# Both time-integration modes: global steps (the spec's conditions for the conservation checks:
# every particle kicked with the same dt, so the pairwise-antisymmetric force conserves momentum
# exactly) and the package default, individual power-of-two steps (SWIFT's scheme: a force between
# an active and an inactive particle is applied to the active one only, so momentum and energy are
# conserved to the integration error only, not to round-off).
MODES = {"global": "TimeIntegration:global_timestep=1", "individual": "TimeIntegration:global_timestep=0"}
RESOLUTIONS = (200, 400, 800, 1600)
# the individual-step ladder stops at 800 (the 1600 run would add ~4 s for little information)
LADDER = {"global": RESOLUTIONS, "individual": RESOLUTIONS[:-1]}
# Measured L1 (quartic spline, eta 1.2348, CFL 0.1; the lead measured the same L1_rho with global steps):
#   resolution   global: L1_rho  L1_P     L1_v      individual: L1_rho  L1_P     L1_v
#   200                  0.01687 0.02172  0.02759               0.01690 0.02175  0.02775
#   400                  0.00908 0.01183  0.01749               0.00912 0.01188  0.01768
#   800                  0.00472 0.00619  0.00812               0.00475 0.00622  0.00821
#   1600                 0.00244 0.00316  0.00513               0.00247 0.00320  0.00527
# The runs are deterministic (one-sided loops: no dependence on thread count), so the thresholds are
# the larger measurement plus 10 %: room for compiler/platform round-off at the shock, not for a
# regression.
L1_MAX = {
    200: dict(rho=0.0186, P=0.0240, v=0.0306),
    400: dict(rho=0.0101, P=0.0131, v=0.0195),
    800: dict(rho=0.00523, P=0.00685, v=0.00904),
    1600: dict(rho=0.00272, P=0.00352, v=0.00580),
}


def fields_of(p):
    return dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h)


@pytest.fixture(scope="module", params=list(MODES))
def sod_1d(request, tmp_path_factory):
    mode = request.param
    out = {}
    for res in LADDER[mode]:
        sim = Simulation(load(SCENE_1D, f"InitialConditions:resolution={res}", MODES[mode]),
                         tmp_path_factory.mktemp(f"sod1d_{mode}_{res}"), overwrite=True, progress=False)
        assert sim.global_timestep == (mode == "global")
        p0 = sim.particles
        E0 = np.sum(p0.m * p0.u)
        summary = sim.run()
        out[res] = (sim, summary, E0)
    return mode, out


@pytest.mark.parametrize("res", RESOLUTIONS)
def test_sod_1d_l1_errors_below_measured_thresholds(sod_1d, res):
    """Windowed L1 of rho, P and v_x against the exact Riemann solution at t = 0.2 (sod_shock.md
    metric 1, windows of +-0.05 around the four waves), below the measured values + 10 %."""
    mode, runs = sod_1d
    if res not in runs:
        pytest.skip(f"resolution {res} is run with global steps only (time budget)")
    sim, summary, _ = runs[res]
    assert summary["time"] == pytest.approx(0.2, rel=1e-12)
    err = sod_shock.error_metrics(fields_of(sim.particles), summary["time"], dim=1)
    for q, bound in L1_MAX[res].items():
        assert err[f"L1_{q}"] < bound, (mode, res, q, err[f"L1_{q}"])


def test_sod_1d_converges(sod_1d):
    """The L1 errors fall with resolution, close to first order as expected for SPH with artificial
    viscosity at discontinuities (sod_shock.md: slopes -0.5 to -1). Measured slopes against N: rho -0.95,
    P -0.94, v -0.82; every doubling reduces rho and P errors by 0.52-0.54 and v by 0.46-0.63. Asserted:
    each doubling at most 0.75 (rho, P) / 0.8 (v) of the previous error, fitted slope < -0.8 (rho, P)
    and < -0.6 (v)."""
    mode, runs = sod_1d
    errs = {q: [] for q in ("rho", "P", "v")}
    for res in LADDER[mode]:
        sim, summary, _ = runs[res]
        e = sod_shock.error_metrics(fields_of(sim.particles), summary["time"], dim=1)
        for q in errs:
            errs[q].append(e[f"L1_{q}"])
    for q, ratio_max, slope_max in (("rho", 0.75, -0.8), ("P", 0.75, -0.8), ("v", 0.8, -0.6)):
        e = np.array(errs[q])
        assert np.all(e[1:] < ratio_max * e[:-1]), (mode, q, e)
        slope = np.polyfit(np.log(LADDER[mode]), np.log(e), 1)[0]
        assert slope < slope_max, (mode, q, slope)


@pytest.mark.parametrize("res", RESOLUTIONS)
def test_sod_1d_conserves_momentum_and_energy(sod_1d, res):
    """Periodic tube, gas initially at rest.

    Global steps: total momentum stays 0 to round-off (measured |sum m v| / sum m |v| <= 6e-16;
    asserted < 1e-12), and E = sum m (v^2/2 + u) drifts by the KDK integration error only, first order
    in dt ~ 1/N here: measured |E(0.2) - E(0)|/E(0) = 1.7e-5, 8.6e-6, 4.2e-6, 2.1e-6 for N_L = 200..1600;
    asserted below 4e-3/N_L (2x the measurement, far below the spec's 1e-3).
    Individual steps: measured momentum <= 2e-15 (the 1D tube), energy drift 1.1e-4, 8.2e-5, 6.7e-5,
    6.0e-5 (dominated by the active/inactive force asymmetry, hardly falling with N); asserted:
    momentum < 1e-3 (not a round-off property with individual steps), energy < 2.5e-4."""
    mode, runs = sod_1d
    if res not in runs:
        pytest.skip(f"resolution {res} is run with global steps only (time budget)")
    sim, _, E0 = runs[res]
    p = sim.particles
    st = compute_statistics(p)
    mom = np.linalg.norm(st["mom"]) / np.sum(p.m * np.linalg.norm(p.v, axis=1))
    drift = abs(st["E_kin"] + st["E_int"] - E0) / E0
    if mode == "global":
        assert mom < 1e-12 and drift < 4e-3 / res, (mom, drift)
    else:
        assert mom < 1e-3 and drift < 2.5e-4, (mom, drift)


def test_results_do_not_depend_on_thread_count(tmp_path):
    """The loops accumulate into the active particle only (no atomics, fixed per-particle order), so
    a run on 1 thread and on 2 threads must agree bit for bit (schemes/README.md). Individual steps
    (the default), so the active-subset loops and the time-step limiter are exercised."""
    if not has_openmp():
        pytest.skip("extensions built without OpenMP: a single thread only")
    before = max_threads()
    runs = []
    try:
        for threads, sub in ((1, "t1"), (2, "t2")):
            set_num_threads(threads)
            sim = Simulation(load(SCENE_1D, "InitialConditions:resolution=200", "TimeIntegration:time_end=0.05",
                                  "Snapshots:delta_time=0.05"),
                             tmp_path / sub, overwrite=True, progress=False)
            sim.run()
            order = np.argsort(sim.particles.ids)
            runs.append({k: sim.particles[k][order].copy() for k in ("x", "v", "rho", "u", "h", "time_bin")})
    finally:
        set_num_threads(before)
    for k in runs[0]:
        np.testing.assert_array_equal(runs[0][k], runs[1][k], err_msg=k)


# ---------------------------------------------------------------------------------------------
# Sod 3D: energy drift, momentum, snapshot read-back

KERNELS_3D = ("cubic_spline", "quartic_spline")
# Measured at resolution 16 (BCC, 2304 particles, CFL 0.1, eta 1.2348, t = 0.2), relative energy
# error max over statistics.txt (every 0.01) / at t = 0.2, momentum |sum m v_x| / sum m |v|, L1:
#   kernel   steps     global: max dE  dE(0.2)  momentum   individual: max dE  dE(0.2)  momentum
#   cubic    52                4.8e-5  4.4e-5   <3e-17                 9.9e-5  6.5e-5   2.2e-4
#   quartic  42                5.9e-5  5.4e-5   <3e-17                 4.7e-5  1.4e-5   1.7e-5
#   L1_rho / L1_P / L1_v: cubic 0.0486 / 0.0567 / 0.0700, quartic 0.0455 / 0.0532 / 0.0674 (both modes
#   within 0.3 %).
# (Resolution 32, 18432 particles, global steps: cubic 2.4e-5, quartic 2.9e-5 - the drift is the KDK
# integration error at the shock and halves with the resolution; 10-30 s, so not run here.)
ENERGY_DRIFT_MAX = {"global": 1.5e-4,       # 2.5x the largest measurement; spec expects < 1e-3
                    "individual": 3e-4}     # 3x the largest measurement
L1_MAX_3D = {"cubic_spline": dict(rho=0.0536, P=0.0625, v=0.0771),
             "quartic_spline": dict(rho=0.0501, P=0.0586, v=0.0742)}


@pytest.fixture(scope="module", params=[(k, m) for k in KERNELS_3D for m in MODES],
                ids=lambda km: f"{km[0]}-{km[1]}")
def sod_3d(request, tmp_path_factory):
    kernel, mode = request.param
    out = tmp_path_factory.mktemp(f"sod3d_{kernel}_{mode}")
    sim = Simulation(load(SCENE_3D, "InitialConditions:resolution=16", f"SPH:kernel={kernel}", MODES[mode]),
                     out, overwrite=True, progress=False)
    p = sim.particles
    E0 = float(np.sum(p.m * p.u) + 0.5 * np.sum(p.m * np.einsum("ij,ij->i", p.v, p.v)))
    summary = sim.run()
    return kernel, mode, sim, summary, E0, out


def test_sod_3d_total_energy_drift(sod_3d):
    """Total energy E_kin + E_int over the whole run (every statistics.txt line, every 0.01) and at the
    end (compute_statistics on the final particles) stays within ENERGY_DRIFT_MAX of E(0) relative
    (global steps: < 1e-3). The first line must be E(0) itself
    (written before any step), to the file's 7 digits."""
    kernel, mode, sim, summary, E0, out = sod_3d
    cols = [key for key, *_ in STATISTICS_COLUMNS]
    table = np.loadtxt(out / "statistics.txt", comments="#", ndmin=2)
    t = table[:, cols.index("time")]
    E = table[:, cols.index("E_kin")] + table[:, cols.index("E_int")]
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.2, rel=1e-6) and len(t) == 21
    assert E[0] == pytest.approx(E0, rel=1e-6)
    assert np.max(np.abs(E - E0)) / E0 < ENERGY_DRIFT_MAX[mode]
    st = compute_statistics(sim.particles)
    assert abs(st["E_kin"] + st["E_int"] - E0) / E0 < ENERGY_DRIFT_MAX[mode]
    assert st["E_kin"] > 0.01 * E0   # the tube did evolve


def test_sod_3d_momentum_conserved(sod_3d):
    """Periodic box, gas at rest initially. Global steps: |sum m v| / sum m |v| < 1e-12 at t = 0.2
    along every axis (measured ~3e-17: each kick adds dt sum m a, zero to round-off). Individual
    steps: < 1e-3 along x (measured 2.2e-4 cubic, 1.7e-5 quartic, from one-sided active/inactive
    forces); y and z stay round-off by the symmetry of the set-up (< 1e-12)."""
    kernel, mode, sim, summary, E0, out = sod_3d
    p = sim.particles
    mom = np.abs(compute_statistics(p)["mom"]) / np.sum(p.m * np.linalg.norm(p.v, axis=1))
    if mode == "global":
        assert np.all(mom < 1e-12), mom
    else:
        assert mom[0] < 1e-3 and np.all(mom[1:] < 1e-12), mom


def test_sod_3d_accuracy(sod_3d):
    """Windowed L1 (rho, P, v_x) at resolution 16 below the measurement + 10 % (deterministic run)."""
    kernel, mode, sim, summary, E0, out = sod_3d
    err = sod_shock.error_metrics(fields_of(sim.particles), summary["time"], dim=3)
    for q, bound in L1_MAX_3D[kernel].items():
        assert err[f"L1_{q}"] < bound, (kernel, mode, q, err[f"L1_{q}"])


def test_sod_3d_errors_fall_with_resolution(tmp_path):
    """`sph run configs/sod_shock_3d.yml` as a user runs it (traditional SPH, quartic spline,
    individual time-steps), at resolutions 16 and 24, read back with swiftsimio: the windowed L1 of
    rho, P and v_x each fall by at least 15% (measured 16 -> 24 -> 32: rho 0.0455, 0.0354, 0.0266;
    P 0.0532, 0.0409, 0.0327; v 0.0674, 0.0514, 0.0441, so 22-24% per step; the runs are
    deterministic, and the margin allows only for platform round-off)."""
    from drivers.cli import main
    err = {}
    for res in (16, 24):
        out = tmp_path / f"r{res}"
        assert main(["run", str(SCENE_3D), "--output-dir", str(out), "--no-progress",
                     "--set", f"InitialConditions:resolution={res}"]) == 0
        data = swiftsimio.load(str(out / "sodShock_0001.hdf5"))
        gas = data.gas
        fields = dict(x=gas.coordinates.value, v=gas.velocities.value, rho=gas.densities.value,
                      P=gas.pressures.value, u=gas.internal_energies.value, h=gas.smoothing_lengths.value)
        err[res] = sod_shock.error_metrics(fields, float(data.metadata.time), dim=3)
    for q in ("rho", "P", "v"):
        assert err[24][f"L1_{q}"] < 0.85 * err[16][f"L1_{q}"], (q, err[16][f"L1_{q}"], err[24][f"L1_{q}"])


def test_sod_3d_snapshot_reads_back_with_swiftsimio(sod_3d):
    """The t = 0.2 snapshot, read with swiftsimio, holds the final particles: Coordinates, Densities
    and SmoothingLengths equal sim.particles exactly after matching ParticleIDs (float64 stored as is;
    particles are Morton-reordered during the run, so order is not preserved), with units (the scene's
    internal units are cgs with factors 1: cm, g/cm^3) and the snapshot time."""
    kernel, mode, sim, summary, E0, out = sod_3d
    assert len(summary["snapshots"]) == 2
    data = swiftsimio.load(summary["snapshots"][-1])
    p = sim.particles
    ids = np.asarray(data.gas.particle_ids.value)
    assert sorted(ids.tolist()) == sorted(p.ids.tolist())
    mine = np.argsort(p.ids)
    theirs = np.argsort(ids)
    coords, rho, h = data.gas.coordinates, data.gas.densities, data.gas.smoothing_lengths
    assert coords.units == unyt.cm and rho.units == unyt.g / unyt.cm ** 3 and h.units == unyt.cm
    np.testing.assert_array_equal(coords.to_value("cm")[theirs], p.x[mine])
    np.testing.assert_array_equal(rho.to_value("g/cm**3")[theirs], p.rho[mine])
    np.testing.assert_array_equal(h.to_value("cm")[theirs], p.h[mine])
    assert data.metadata.time.to_value("s") == pytest.approx(0.2, rel=1e-12)
    assert data.metadata.n_gas == p.n
