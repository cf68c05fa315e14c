"""Density loop and smoothing-length iteration of the core.

Every test runs the compiled density loop of the traditional scheme (the density sums and the h
iteration are the core's template, shared by all schemes) on particle sets built here, through the
public path ``Simulation(scene, ics=...)``, ``sim.initialise()`` and ``sim.hydro.density(tree, active)``.
"""
import warnings
from pathlib import Path

import numpy as np
import pytest

from sphcore.config import ConfigWarning, load_scene
from sphcore.initial_conditions import InitialConditions
from sphcore.openmp import max_threads, set_num_threads
from sphcore.problems import get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

# only the scene's SPH and time-line settings are used: the ICs are built here
SCENE = Path(__file__).resolve().parents[2] / "configs" / "sod_shock_1d.yml"
ETA = 1.2348
H_TOL = 1e-4                          # SPH:h_tolerance default

# Relative density error of the unit lattice (spacing 1, m = 1) at the
# converged h, per dimension, and the converged h/eta in 3D.
TABLE = {
    "cubic_spline": ({1: 1.5e-4, 2: 1.9e-3, 3: 4.0e-3}, 0.99866),
    "quartic_spline": ({1: 2e-7, 2: -2.1e-4, 3: -8.8e-5}, 1.00003),
    "quintic_spline": ({1: 3.1e-5, 2: -7.3e-5, 3: -9.2e-5}, 1.00003),
    "wendland_c2": ({1: 1.7e-2, 2: 2.2e-2, 3: 1.8e-2}, 0.99395),
    "wendland_c4": ({2: 7.2e-3, 3: 6.5e-3}, 0.99783),
    "wendland_c6": ({2: 3.4e-3, 3: 3.3e-3}, 0.99891),
}
ACCURATE = ("quartic_spline", "quintic_spline")
CASES = [(k, d) for k, (errs, _) in TABLE.items() for d in errs]
# Lattice cells per side: the periodic box must hold 2 H of the largest kernel started at 2 h*
# (Wendland C6, H/h = 2.45 in 3D: 2 H = 12.1 < 14).
SIDE = {1: 24, 2: 20, 3: 14}


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """One OpenMP thread: the sets are small, and the wall time stays predictable on a shared machine."""
    before = max_threads()
    set_num_threads(1)
    yield
    set_num_threads(before)


def lattice_ics(dim, side, h0=ETA, masses=None):
    """Unit-spacing Cartesian lattice at cell centres of a periodic box of ``side`` cells, at rest."""
    g = np.arange(side) + 0.5
    mesh = np.meshgrid(*([g] * dim), indexing="ij")
    n = mesh[0].size
    x = np.zeros((n, 3))
    for k in range(dim):
        x[:, k] = mesh[k].ravel()
    box = np.ones(3)
    box[:dim] = side
    return InitialConditions(x=x, v=np.zeros((n, 3)), m=np.ones(n) if masses is None else masses,
                             u=np.ones(n), h=np.full(n, float(h0)), ids=np.arange(1, n + 1),
                             box_size=box, periodic=np.arange(3) < dim, dim=dim, source="test lattice")


def points_ics(x, box, periodic, dim, h0):
    x = np.asarray(x, dtype=float)
    n = len(x)
    return InitialConditions(x=x, v=np.zeros((n, 3)), m=np.ones(n), u=np.ones(n), h=np.full(n, float(h0)),
                             ids=np.arange(1, n + 1), box_size=np.asarray(box, float),
                             periodic=np.asarray(periodic, bool), dim=dim, source="test points")


def make_sim(tmp_path, ics, kernel="quartic_spline", overrides=()):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene(SCENE, [f"SPH:kernel={kernel}", f"SPH:resolution_eta={ETA}", *overrides],
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
    return Simulation(scene, tmp_path, overwrite=True, progress=False, ics=ics)


@pytest.fixture(scope="module")
def converged(tmp_path_factory):
    """Lattice of every kernel/dimension after sim.initialise() (two density calls from h0 = eta)."""
    out = {}
    for kernel, dim in CASES:
        sim = make_sim(tmp_path_factory.mktemp("lat"), lattice_ics(dim, SIDE[dim]), kernel)
        sim.initialise()
        out[kernel, dim] = sim
    return out


@pytest.mark.parametrize("kernel,dim", CASES)
def test_lattice_density_matches_spec_table(converged, kernel, dim):
    """rho of a uniform unit lattice (rho_true = 1) at the converged h reproduces the reference table of lattice density errors.

    The residual rho - 1 is the kernel's discretisation (self-contribution) bias on a lattice; it is
    nearly independent of where inside the h tolerance the iteration stops (rho and N move together,
    rho ~ N/h^d with N ~ h^d), so the quartic and quintic values are checked to 1e-5 absolute (the
    table's 2-digit rounding, <= 5e-6, plus slack) and the others to the spec's +-20%.
    Quartic/quintic must also be within 2.5e-4 of 1: the spec says "< 2e-4" but its own table (a fully
    converged Newton solve) gives -2.1e-4 for the 2D quartic spline, and we measure -2.07e-4, so 2e-4
    cannot be the bound there (spec inconsistency, reported). Every particle of the lattice is
    equivalent, so the spread of rho is round-off (< 1e-12).
    """
    p = converged[kernel, dim].particles
    err = p.rho - 1.0
    expected = TABLE[kernel][0][dim]
    assert np.ptp(p.rho) < 1e-12
    if kernel in ACCURATE:
        assert np.all(np.abs(err) < 2.5e-4)
        assert np.all(np.abs(err - expected) < 1e-5), (err.mean(), expected)
    else:
        assert np.all(np.abs(err - expected) <= 0.2 * abs(expected)), (err.mean(), expected)


@pytest.mark.parametrize("kernel", list(TABLE))
def test_lattice_converged_h_matches_spec_table_3d(converged, kernel):
    """Converged h/eta in 3D matches the table to the h tolerance (1e-4) plus the 5-digit rounding."""
    p = converged[kernel, 3].particles
    np.testing.assert_allclose(p.h / ETA, TABLE[kernel][1], atol=H_TOL + 5e-6, rtol=0)


@pytest.mark.parametrize("kernel,dim", CASES)
def test_neighbour_number_identity(converged, kernel, dim):
    """On a converged particle rho h^d / m = N_i = n_i h^d exactly for equal masses (both sums use the
    same kernel values; only the factor m differs), and N_i = eta^d to the h tolerance: the iteration
    stops when |dh| <= eps h, and N ~ h^d, so |N - eta^d| / eta^d <= d * eps."""
    sim = converged[kernel, dim]
    p = sim.particles
    N = p["n"] * p.h ** dim
    np.testing.assert_allclose(p.rho * p.h ** dim / p.m, N, rtol=1e-12, atol=0)
    assert np.max(np.abs(N - ETA ** dim)) / ETA ** dim <= dim * H_TOL
    assert sim.kernel.eta_d == pytest.approx(ETA ** dim, rel=1e-15)


@pytest.mark.parametrize("start", [0.5, 2.0])
@pytest.mark.parametrize("kernel,dim", CASES)
def test_iteration_converges_from_half_and_double_h(converged, tmp_path, kernel, dim, start):
    """From h0 = 0.5 h* and 2 h* (h* the converged h) the iteration converges in < 10 iterations to the
    same h* (within the tolerance: both end within eps h of the root) and the same density (rho moves
    much less than h inside the tolerance, see above: 1e-5 relative)."""
    ref = converged[kernel, dim].particles
    h_star = float(ref.h[0])
    sim = make_sim(tmp_path, lattice_ics(dim, SIDE[dim]), kernel)
    sim.initialise()
    sim.particles.h[:] = start * h_star
    iterations = sim.hydro.density(sim.tree, sim.all_active)
    p = sim.particles
    assert iterations < 10
    np.testing.assert_allclose(p.h, h_star, rtol=2 * H_TOL)
    np.testing.assert_allclose(p.rho, ref.rho[0], rtol=1e-5)


def test_unequal_masses_keep_number_density_target(converged, tmp_path):
    """With unequal masses the neighbour criterion is on the number density (SWIFT wcount), so h on the
    lattice is the equal-mass h*, whatever the masses (same iteration from the same h0: equal to
    round-off of the differently ordered sums, 1e-12): N_i = eta^d to d*eps, and
    rho_i = sum_j m_j W_ij (checked against a direct numpy sum over all periodic pairs to 1e-12)."""
    dim, side = 2, 12
    rng = np.random.default_rng(3)
    m = rng.uniform(0.5, 2.0, side ** dim)
    sim = make_sim(tmp_path, lattice_ics(dim, side, masses=m))
    sim.initialise()
    p = sim.particles
    N = p["n"] * p.h ** dim
    assert np.max(np.abs(N - ETA ** dim)) / ETA ** dim <= dim * H_TOL
    np.testing.assert_allclose(p.h, converged["quartic_spline", dim].particles.h[0], rtol=1e-12)
    # brute-force density with the converged h
    dx = p.x[:, None, :dim] - p.x[None, :, :dim]
    dx -= side * np.round(dx / side)
    r = np.sqrt((dx ** 2).sum(-1))
    W = np.stack([sim.kernel.W(r[i], p.h[i]) for i in range(p.n)])
    rho = W @ p.m
    np.testing.assert_allclose(p.rho, rho, rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# no neighbours, h_max (the iteration's bounds, and the "no neighbours" fallback)

def assert_no_neighbour_fallback(sim, i):
    """At h_max with the no-neighbour flag, rho = m W(0,h), n = W(0,h),
    drho/dh = dn/dh = 0 (zero, not the self-only value), div v = curl v = 0, and F = 0 (h >= 0.9999 h_max)."""
    p, k = sim.particles, sim.kernel
    h_max = sim.core_params["h_max"]
    assert p.h[i] == h_max
    w0 = k.w_root / h_max ** p.dim
    assert p.rho[i] == pytest.approx(p.m[i] * w0, rel=1e-14)
    assert p["n"][i] == pytest.approx(w0, rel=1e-14)
    assert p.drho_dh[i] == 0.0 and p.dn_dh[i] == 0.0
    assert p.div_v[i] == 0.0 and np.all(p.curl_v[i] == 0.0)
    assert p.F[i] == 0.0
    assert np.all(np.isfinite(p.a_hydro[i])) and np.isfinite(p.du_dt[i])


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_single_particle_in_periodic_box_reaches_h_max(tmp_path, dim):
    """One particle alone in a periodic box never has a neighbour (the minimum image never finds
    itself), so h doubles until it reaches h_max, which the core clamps to (L/2)/gamma_K (H must fit
    in half the box), and the fallback applies. It feels no force and keeps vsig = 2c (Traditional
    leaves vsig to reset_acceleration), so the run can continue."""
    L = 10.0
    box, per = np.ones(3), np.zeros(3, bool)
    box[:dim], per[:dim] = L, True
    x = np.zeros((1, 3))
    x[0, :dim] = 3.0
    sim = make_sim(tmp_path, points_ics(x, box, per, dim, h0=1.0))
    assert sim.core_params["h_max"] == pytest.approx(0.5 * L / sim.kernel.gamma, rel=1e-15)
    sim.initialise()
    assert_no_neighbour_fallback(sim, 0)
    p = sim.particles
    assert np.all(p.a_hydro == 0.0) and p.du_dt[0] == 0.0
    assert p.vsig[0] == pytest.approx(2.0 * p.c[0], rel=1e-15)


def test_isolated_particle_next_to_a_cluster(tmp_path):
    """A particle far from a cluster (1D periodic box of 40; the cluster is 18.8 away) next to
    particles that converge normally (N = eta to eps).

    First density call from h0 = 0.12: its h doubles to 7.68 (H = 14.9, still no neighbour), then
    15.36 > h_max = 20/gamma_K is clamped and the no-neighbour fallback applies (SWIFT keeps the
    no-neighbour sums although H(h_max) = 20 reaches the cluster). A second call starts at h_max, now
    finds the far cluster member (q = 0.94) and accepts h_max by step 4 (f < 0 at h_max) with its real,
    slightly larger sums, and F = 0 by the h > 0.9999 h_max safeguard. The force loop's pair set
    (r < max(H_i, H_j)) stays symmetric, so momentum balances to round-off."""
    x = np.zeros((9, 3))
    x[:8, 0] = np.arange(8) * 0.1 + 1.0     # cluster spacing 0.1
    x[8, 0] = 20.5
    sim = make_sim(tmp_path, points_ics(x, [40, 1, 1], [1, 0, 0], 1, h0=0.12))
    sim.initialise()
    p = sim.particles
    iso = int(np.flatnonzero(p.ids == 9)[0])
    rest = p.ids != 9
    h_max = sim.core_params["h_max"]
    # after initialise (two density calls): accepted at h_max with a neighbour, F = 0
    w0 = sim.kernel.w_root / h_max
    assert p.h[iso] == h_max and p.F[iso] == 0.0
    assert w0 < p.rho[iso] < 1.001 * w0 and p.drho_dh[iso] != 0.0
    N = p["n"][rest] * p.h[rest]
    assert np.max(np.abs(N - ETA)) / ETA <= H_TOL
    ma = p.m[:, None] * p.a_hydro
    assert np.abs(ma.sum(0)).max() <= 1e-12 * np.abs(ma).sum()
    # one density call from the small h: the no-neighbour fallback
    p.h[iso] = 0.12
    sim.hydro.density(sim.tree, sim.all_active)
    assert_no_neighbour_fallback(sim, iso)


def test_no_neighbour_branch_doubles_h_and_counts_iterations(tmp_path):
    """The no-neighbour branch doubles h each iteration (step 1), so from h0 = h_max 2^-2.5 the
    iteration runs exactly 3 passes: 2^-1.5, 2^-0.5, then 2^0.5 h_max >= h_max is clamped to h_max and
    accepted. The density call must report those 3 iterations (its documented return value)."""
    x = np.zeros((1, 3))
    x[0, 0] = 3.0
    sim = make_sim(tmp_path, points_ics(x, [10, 1, 1], [1, 0, 0], 1, h0=0.1))
    sim.initialise()
    h_max = sim.core_params["h_max"]
    sim.particles.h[:] = h_max * 2.0 ** -2.5
    iterations = sim.hydro.density(sim.tree, sim.all_active)
    assert_no_neighbour_fallback(sim, 0)
    assert iterations == 3


def test_iteration_limit_is_exact(tmp_path):
    """max_ghost_iterations is the number of passes allowed: from h0 = h_max 2^-10.5 the doubling needs
    exactly 11 passes, which SPH:max_ghost_iterations = 11 (the smallest value allowed) permits."""
    x = np.zeros((1, 3))
    x[0, 0] = 3.0
    sim = make_sim(tmp_path, points_ics(x, [10, 1, 1], [1, 0, 0], 1, h0=0.1),
                   overrides=["SPH:max_ghost_iterations=11"])
    sim.initialise()
    sim.particles.h[:] = sim.core_params["h_max"] * 2.0 ** -10.5
    sim.hydro.density(sim.tree, sim.all_active)
    assert_no_neighbour_fallback(sim, 0)


def test_isolated_particle_in_open_box_with_h_max(tmp_path):
    """In an open box h_max is the user's SPH:h_max (no periodic clamp): an isolated particle ends at
    exactly that h with the fallback."""
    x = np.array([[3.0, 3.0, 3.0]])
    sim = make_sim(tmp_path, points_ics(x, [10, 10, 10], [0, 0, 0], 3, h0=1.0), overrides=["SPH:h_max=4"])
    assert sim.core_params["h_max"] == 4.0
    sim.initialise()
    assert_no_neighbour_fallback(sim, 0)


def test_isolated_particle_in_open_box_without_h_max_is_a_clear_error(tmp_path):
    """With the default h_max (FLT_MAX) and no periodic clamp an isolated particle would need ~130
    doublings: after max_ghost_iterations (30) the core must stop with SWIFT's error, a RuntimeError
    naming the iteration limit and the particle id, not crash otherwise."""
    x = np.array([[3.0, 3.0, 3.0]])
    sim = make_sim(tmp_path, points_ics(x, [10, 10, 10], [0, 0, 0], 3, h0=1.0))
    assert sim.core_params["h_max"] == pytest.approx(3.4028235e38)
    with pytest.raises(RuntimeError, match=r"did not converge after 30 iterations.*ids \[1\]"):
        sim.initialise()
