"""The contract every registered hydro scheme is held to.

Every test is parametrised over the schemes of ``sphcore.scheme.registry()`` (the built-in ones and
every plugin installed in the environment) plus the out-of-tree schemes this suite installs itself
(OUT_OF_TREE: the toy plugin of tests/toy_scheme, through the session's ``plugin`` fixture). A new
scheme is held to all of it by registering; what differs between schemes is declared by the scheme
(``Scheme.energy_tolerance``, ``Scheme.feedback_sets``), not written here. A scheme that a test
package installs itself (not registered when the suite is collected) is added to OUT_OF_TREE with
the fixture that installs it.

Only public paths are used: scenes from ``load_scene``, ``Simulation`` (``initialise``, ``advance``,
``run``), the bound scheme's methods, and ``sph run`` under ``mpiexec`` in a child process.
"""
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from sphcore.config import ConfigWarning, load_scene
from sphcore.initial_conditions import InitialConditions
from sphcore.openmp import has_openmp, max_threads, set_num_threads
from sphcore.problems import get_problem
from sphcore.scheme import get_scheme, registry
from sphcore.simulation import Simulation
from sphcore.snapshot import read_snapshot
from sphcore.timeline import MAX_NR_TIMESTEPS
from test_sphenix import GLOBAL_STEPS, _in_repo, lattice_ics, make_sim, scene_for  # noqa: F401 (fixture)
from test_traditional import one_thread  # noqa: F401 (fixture: one OpenMP thread unless a test sets another count)

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
EPS = np.finfo(np.float64).eps

#: schemes this suite installs itself when they are not registered yet: name -> installing fixture
#: (the toy plugin package registers an SPH scheme and a conservative one on the pair-exchange loop)
OUT_OF_TREE = {"toy": "plugin", "toy-exchange": "plugin"}
REGISTERED = registry()
SCHEMES = sorted(REGISTERED) + sorted(set(OUT_OF_TREE) - set(REGISTERED))

#: the run the thread, MPI and restart properties compare: the 3D Sedov blast of configs/ at
#: resolution 12 (432 particles, bcc), individual time-steps, to t = 0.05 (12-16 steps, six snapshots)
RUN_CONFIG = ROOT / "configs" / "sedov_3d.yml"
RUN_SETS = ("InitialConditions:resolution=12",)
RUN_SNAPSHOTS = tuple(f"sedov_{i:04d}.hdf5" for i in range(6))


@pytest.fixture(scope="module", params=SCHEMES)
def scheme(request):
    """The scheme under test, installed first when this suite provides it."""
    name = request.param
    if name not in REGISTERED:
        request.getfixturevalue(OUT_OF_TREE[name]).install()
    return get_scheme(name)


def run_scene(scheme_name, out, threads=1, sets=RUN_SETS, max_steps=None, resume=False):
    """Run the comparison scene (with `sets`) in this process on `threads` OpenMP threads; returns
    the summary."""
    before = max_threads()
    set_num_threads(threads)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConfigWarning)
            scene = load_scene(RUN_CONFIG, sets, scheme_name, scheme_lookup=get_scheme, problem_lookup=get_problem)
        return Simulation(scene, out, overwrite=True, progress=False).run(max_steps=max_steps, resume=resume)
    finally:
        set_num_threads(before)


@pytest.fixture(scope="module")
def reference(scheme, tmp_path_factory):
    """The comparison run on one thread (its snapshots are what every other run must reproduce)."""
    out = tmp_path_factory.mktemp(f"reference_{scheme.name}")
    summary = run_scene(scheme.name, out)
    assert summary["steps"] > 10 and len(summary["snapshots"]) == len(RUN_SNAPSHOTS)
    return out


def assert_snapshots_identical(expected_dir, got_dir):
    """Every snapshot of the comparison run: same time, same particle order, every field equal."""
    for name in RUN_SNAPSHOTS:
        a, b = read_snapshot(expected_dir / name), read_snapshot(got_dir / name)
        assert a["header"]["Time"] == b["header"]["Time"], name
        assert sorted(a["fields"]) == sorted(b["fields"]), name
        for field, values in a["fields"].items():
            assert np.array_equal(values, b["fields"][field]), f"{name}: {field} differs"


def total_energy(p):
    return float(np.sum(p.m * (0.5 * np.sum(p.v ** 2, axis=1) + p.u)))


def pair_momenta(sim):
    """Each particle's momentum from one force loop of every particle: m a (force loop, per unit
    time) or the momentum its pairs gave it (pair-exchange loop, over the step)."""
    p = sim.particles
    active = np.arange(p.n, dtype=np.int32)
    if not sim.scheme.exchanges_pairs:
        sim.hydro.force(sim.tree, active)
        return p.m[:, None] * p.a_hydro
    pending = p[sim.scheme.pending_momentum]
    pending[:] = 0.0
    sim.hydro.force(sim.tree, active)
    return pending.copy()


def total_momentum(sim):
    """sum m v_full plus the momentum pairs gave but no kick has applied yet [M L / t]."""
    p = sim.particles
    momentum = (p.m[:, None] * p.v_full).sum(axis=0)
    if sim.scheme.exchanges_pairs:
        momentum += p[sim.scheme.pending_momentum].sum(axis=0)
    return momentum


# ------------------------------------------------------------------------------------------------

def test_pair_momentum_conservation(scheme, tmp_path):
    """One force loop on a 3D lattice (512 particles) perturbed by 30 % of the spacing, with
    random velocities (Mach ~ 0.5, so the dissipation acts), random u and masses spread by 30 %,
    all particles active on a global step: the pair forces are antisymmetric (a pair-exchange
    scheme's two increments are equal and opposite), so the total cancels up to the round-off of
    each particle's sum. Each particle sums about N_ngb pair terms, each rounded to a relative
    eps, so |sum_i m_i a_i| <= 4 eps N_ngb sum_i m_i |a_i| (5.8e-14; measured 3e-17 to 8e-17:
    the rounding errors add like a random walk)."""
    rng = np.random.default_rng(7)
    ics = lattice_ics(3, 8, u=rng.uniform(0.5, 2.0, 512), jitter=0.3, v_scale=0.5, mass_spread=0.3, seed=3)
    sim = make_sim(tmp_path, ics, [GLOBAL_STEPS], scheme=scheme.name)
    ma = pair_momenta(sim)
    n_ngb = sim.kernel.neighbour_number(sim.scene.sections["SPH"]["resolution_eta"])
    residual = np.linalg.norm(ma.sum(axis=0)) / np.linalg.norm(ma, axis=1).sum()
    assert np.all(np.isfinite(ma)) and np.abs(ma).max() > 0.0
    assert residual <= 4.0 * EPS * n_ngb, (residual, 4.0 * EPS * n_ngb)


def test_uniform_lattice_at_rest_stays_at_rest(scheme, tmp_path):
    """A periodic 3D cubic lattice (512 particles, u = 1) at rest: by symmetry every particle's
    pair forces cancel, so |a| is round-off of a sum of N_ngb terms of size c^2/h:
    |a| <= eps N_ngb c^2/h (measured 0.026 to 0.049 of it). After 5 steps the accelerations are
    still that small and the velocities at most that times the time run."""
    sim = make_sim(tmp_path, lattice_ics(3, 8, u=1.0), scheme=scheme.name)
    p = sim.particles
    n_ngb = sim.kernel.neighbour_number(sim.scene.sections["SPH"]["resolution_eta"])
    a_bound = EPS * n_ngb * np.max(p.c ** 2 / p.h)
    assert np.abs(p.a_hydro).max() <= a_bound
    t = 0.0
    for _ in range(5):
        t += sim.advance()[0]
    assert t > 0.0
    assert np.abs(p.v).max() <= a_bound * t and np.abs(p.a_hydro).max() <= a_bound


def test_pair_exchange_conserves_momentum_with_individual_steps(scheme, tmp_path):
    """A pair-exchange scheme gives both particles of a pair their equal and opposite increments,
    the inactive one included, so on the comparison run (individual time-steps over several
    bins) the total momentum, kicked plus pending, stays at its start value after every step.
    The Sedov blast starts at rest (total exactly 0), so the bound is the round-off of the sums,
    1e-13 of sum m |v_full|. A one-sided SPH force loop gives an inactive particle nothing, so
    this holds for it only with global steps (test_pair_momentum_conservation)."""
    if not scheme.exchanges_pairs:
        pytest.skip(f"{scheme.name} runs the one-sided force loop")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene(RUN_CONFIG, RUN_SETS, scheme.name, scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path, overwrite=True, progress=False)
    p = sim.particles
    assert np.all(p.v == 0.0)
    sim.initialise()
    bins = set()
    while sim.ti_current < MAX_NR_TIMESTEPS:
        sim.advance()
        bins.update(np.unique(p.time_bin).tolist())
        scale = float(np.sum(p.m * np.linalg.norm(p.v_full, axis=1)))
        assert np.all(np.abs(total_momentum(sim)) <= 1e-13 * scale), (sim.step, total_momentum(sim), scale)
    assert len(bins) > 1 and scale > 0.0


def test_two_threads_bit_identical(scheme, reference, tmp_path):
    """The loops accumulate into the active particle in a fixed neighbour order, so 2 OpenMP
    threads give every field of every snapshot bit for bit as 1 thread."""
    if not has_openmp():
        pytest.skip("extensions built without OpenMP: a single thread only")
    run_scene(scheme.name, tmp_path, threads=2)
    assert_snapshots_identical(reference, tmp_path)


@pytest.mark.mpi
@pytest.mark.parametrize("ranks", [2, 4])
def test_mpi_ranks_bit_identical(scheme, reference, tmp_path, ranks):
    """`mpiexec -n 2 sph run` reproduces the serial run's snapshots bit for bit (every rank sums
    each particle's neighbours in the serial order, tests/drivers/test_mpi.py; a pair-exchange
    scheme's rank evaluates its own particles' pairs with active copies itself). 4 ranks (with
    smaller domains, so more pairs across ranks) for the pair-exchange schemes, whose MPI path
    differs from the SPH schemes' (those are run on 4 ranks in tests/drivers/test_mpi.py)."""
    if ranks == 4 and not scheme.exchanges_pairs:
        pytest.skip("4 ranks: the pair-exchange schemes (SPH schemes: tests/drivers/test_mpi.py)")
    mpiexec = BIN / "mpiexec"
    assert mpiexec.exists(), "mpiexec missing: install the package with the [mpi] extra"
    sets = [x for s in RUN_SETS for x in ("--set", s)]
    done = subprocess.run([str(mpiexec), "-n", str(ranks), str(BIN / "sph"), "run", str(RUN_CONFIG), "--scheme", scheme.name,
                           "--output-dir", str(tmp_path), "--no-progress", "--threads", "1", *sets],
                          capture_output=True, text=True, timeout=600, cwd=ROOT,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stderr
    assert_snapshots_identical(reference, tmp_path)


def test_restart_round_trip_bit_identical(scheme, reference, tmp_path):
    """Stopped after 7 steps with a restart file every 3 steps (the last at step 6), then resumed
    from it: every snapshot equals the uninterrupted run's bit for bit (the restart file holds
    every field, and the tree is rebuilt from the stored keys, so no sum changes order)."""
    sets = (*RUN_SETS, "Restarts:delta_steps=3")
    assert run_scene(scheme.name, tmp_path, sets=sets, max_steps=7)["steps"] == 7
    assert (tmp_path / "restart").is_dir()
    run_scene(scheme.name, tmp_path, sets=sets, resume=True)
    assert_snapshots_identical(reference, tmp_path)


def test_energy_conservation_on_sod(scheme, tmp_path):
    """1D Sod shock tube (resolution 200, 225 particles) with global time-steps to t = 0.2: the total
    energy sum m (v^2/2 + u) after each step stays within the scheme's declared energy_tolerance of
    its value at t = 0, after the start-up (whose own change, from the ICs' u to the scheme's
    variable, is not integration: ANARCHY-PE's is -1.2e-3 at this resolution). What is left is the
    KDK integration error at the shock, first order in dt; each scheme declares about twice what it
    measured here (the number is written beside its declaration)."""
    if not np.isfinite(scheme.energy_tolerance):
        pytest.skip(f"{scheme.name} has no energy equation (its declared energy_tolerance is infinite)")
    sim = Simulation(scene_for(["InitialConditions:resolution=200", GLOBAL_STEPS], scheme.name), tmp_path,
                     overwrite=True, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim.initialise()
        p = sim.particles
        E0 = total_energy(p)
        drift = 0.0
        while sim.ti_current < MAX_NR_TIMESTEPS:
            sim.advance()
            drift = max(drift, abs(total_energy(sim.particles) - E0) / E0)
    assert sim.step > 50
    assert drift <= scheme.energy_tolerance, (drift, scheme.energy_tolerance)


def test_no_neighbour_fallback(scheme, tmp_path):
    """Two particles far apart in an open 1D box with h_max = 0.05: the h iteration reaches h_max
    without a neighbour, and the fallback gives the self-only density m W(0)/h_max (to round-off
    of the kernel normalisation); every field stays finite, also after a step."""
    x = np.array([[0.1, 0.0, 0.0], [0.9, 0.0, 0.0]])
    ics = InitialConditions(x=x, v=np.zeros((2, 3)), m=np.array([1.0, 2.0]), u=np.array([1.0, 2.0]),
                            h=np.full(2, 0.01), ids=np.array([1, 2]), box_size=np.ones(3),
                            periodic=np.zeros(3, dtype=bool), dim=1, source="two isolated particles")
    sim = make_sim(tmp_path, ics, ["SPH:h_max=0.05"], scheme=scheme.name)
    p = sim.particles
    np.testing.assert_array_equal(p.h, 0.05)
    np.testing.assert_allclose(p.rho, p.m * sim.kernel.w_root / 0.05, rtol=1e-14)
    sim.advance()
    for name in p.field_names():
        assert np.all(np.isfinite(p[name])), name


def test_feedback_reset_sets_what_the_scheme_declares(scheme, tmp_path):
    """feedback_reset of three particles of a lattice at rest sets their energy (u, and the energy at
    the last kick through full_energy) to the requested one, to round-off of the scheme's conversion
    to its own variable (rtol 1e-14; measured 0 for u itself, 2.2e-16 through ANARCHY-PE's entropy),
    and each field of the scheme's feedback_sets to its declared value (set to something else
    first). The other particles keep every field bit for bit."""
    sim = make_sim(tmp_path, lattice_ics(3, 8, u=1.0), scheme=scheme.name)
    p = sim.particles
    idx = np.array([0, 100, 300])
    u_new = np.array([5.0, 10.0, 20.0])
    for field, value in scheme.feedback_sets:
        assert p.has(field), f"feedback_sets names {field!r}, which {scheme.name} does not declare"
        p[field][idx] = value + 0.5
    rest = np.setdiff1d(np.arange(p.n), idx)
    before = {name: p[name][rest].copy() for name in p.field_names()}
    sim.hydro.feedback_reset(idx, u_new)
    np.testing.assert_allclose(p.u[idx], u_new, rtol=1e-14)
    np.testing.assert_allclose(sim.hydro.full_energy(idx), u_new, rtol=1e-14)
    for field, value in scheme.feedback_sets:
        np.testing.assert_array_equal(p[field][idx], value, err_msg=field)
    for name, values in before.items():
        np.testing.assert_array_equal(p[name][rest], values, err_msg=name)
