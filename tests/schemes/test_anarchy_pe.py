"""ANARCHY-PE scheme plugin: pressure-entropy core, ANARCHY-PU switches
and dissipation, start-up, feedback, Sod and square tests, the weighted-pressure drift weakness.

Small particle sets are driven through the bound scheme methods (density / gradient / force) of a
Simulation built from generated initial conditions (``sim.initialise()`` runs the start-up of spec
3.4: density pass with provisional weights, convert_quantities, the extra density pass, then the
fake step's density, gradient and force loops and the first half kick, which changes only v_full
and A_full). The Sod and square tests run the full integrator.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.initial_conditions import InitialConditions
from sphcore.problems import get_problem, sod_shock, square_test
from sphcore.problems.lattices import cubic
from sphcore.run_files import STATISTICS_COLUMNS
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation
from sphcore.snapshot import read_snapshot
from sphcore.timeline import MAX_NR_TIMESTEPS

CONFIG = "configs/sod_shock_1d.yml"
SQUARE_CONFIG = "configs/square_test_2d.yml"
GAMMA = 5.0 / 3.0
ETA = 1.2348
NO_DISSIPATION = ["SPH:viscosity_alpha=0", "SPH:viscosity_alpha_min=0", "SPH:viscosity_alpha_max=0",
                  "SPH:diffusion_alpha=0", "SPH:diffusion_alpha_max=0"]


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


def scene_for(overrides=(), scheme="anarchy-pe", config=CONFIG):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_scene(config, list(overrides), scheme=scheme, scheme_lookup=get_scheme,
                          problem_lookup=get_problem)


def lattice_ics(dim, n_side, *, u=1.0, jitter=0.0, v_scale=0.0, masses=None, seed=1):
    """Periodic unit box with a cubic lattice of n_side^dim particles (optionally perturbed by
    +-jitter/2 spacings, moving with Gaussian velocities of rms v_scale); masses default to the
    spacing^dim (rho = 1)."""
    rng = np.random.default_rng(seed)
    x = cubic([n_side] * dim, [0.0] * dim, [1.0] * dim)
    n = len(x)
    dx = 1.0 / n_side
    x[:, :dim] = np.mod(x[:, :dim] + jitter * dx * rng.uniform(-0.5, 0.5, (n, dim)), 1.0)
    v = np.zeros((n, 3))
    v[:, :dim] = v_scale * rng.normal(size=(n, dim))
    m = np.full(n, dx ** dim) if masses is None else np.asarray(masses, dtype=float)
    ics = InitialConditions(x=x, v=v, m=m, u=np.broadcast_to(np.asarray(u, dtype=float), (n,)).copy(),
                            h=np.full(n, ETA * dx), ids=np.arange(1, n + 1, dtype=np.int64),
                            box_size=np.ones(3), periodic=np.arange(3) < dim, dim=dim,
                            source="test lattice")
    ics.validate()
    return ics


def make_sim(tmp_path, ics, overrides=(), scheme="anarchy-pe"):
    sim = Simulation(scene_for(overrides, scheme), tmp_path, overwrite=True, progress=False, ics=ics)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim.initialise()
    return sim


def loops(sim):
    sim.hydro.density(sim.tree, sim.all_active)
    sim.hydro.gradient(sim.tree, sim.all_active)
    sim.hydro.force(sim.tree, sim.all_active)


def set_entropy_at_rest(sim, A):
    """Replace A (and A_full) by the given values and redo the loops for the gas at rest: the
    core's reset_predicted also sets v = v_full (which kick1 changed), so v is zeroed again."""
    p = sim.particles
    p.A_full[:] = A
    sim.hydro.reset_predicted(sim.all_active)
    p.v[:] = 0.0
    p.v_full[:] = 0.0
    loops(sim)


def set_dt(sim, dt, time_bin=3):
    """Give every particle the step length dt (= 2^(bin+1) time_base) seen by the switches."""
    sim.particles.time_bin[:] = time_bin
    sim.hydro.set_time_base(dt / 2 ** (time_bin + 1))


def heating(p):
    """Q = dA/dt rhobar^(gamma-1)/(gamma-1), the force loop's heating rate (energy/mass/time)."""
    return p.dA_dt * p.rhobar ** (GAMMA - 1.0) / (GAMMA - 1.0)


def periodic_distance(p, i):
    d = p.x - p.x[i]
    for k in range(p.dim):
        d[:, k] -= p.box_size[k] * np.round(d[:, k] / p.box_size[k])
    return np.sqrt((d ** 2).sum(axis=1))


# ------------------------------------------------------------------------------------------------
# Descriptor and defaults (spec 3.5)

def test_descriptor_and_default_parameters():
    """The registry entry: entropy as thermodynamic variable, the extra start-up density pass,
    density/gradient/force loops, and the default table of spec 3.5 (SWIFT AnarchyPU numbers)."""
    scheme = get_scheme("anarchy-pe")
    assert scheme.thermodynamic_variable == "A" and scheme.extra_init_density
    assert scheme.loops == ("density", "gradient", "force")
    defaults = {p.name: p.default for p in scheme.parameters}
    assert defaults == {"viscosity_alpha": 0.1, "viscosity_alpha_min": 0.0,
                        "viscosity_alpha_max": 2.0, "viscosity_length": 0.25,
                        "diffusion_alpha": 0.0, "diffusion_beta": 0.01,
                        "diffusion_alpha_min": 0.0, "diffusion_alpha_max": 1.0}


# ------------------------------------------------------------------------------------------------
# Conservation of the force loop (spec 3.6)

@pytest.fixture(scope="module")
def random_set(tmp_path_factory):
    """3D BCC set: two interpenetrating 8^3 cubic lattices with mass ratio 2, perturbed by 30 % of
    the spacing, random velocities (Mach ~ 0.5), random u in [0.5, 2] and hand-set random alpha_V in [0, 2], alpha_D in [0, 1], so that the
    pressure, viscosity and conduction terms all act with unequal masses and weights."""
    rng = np.random.default_rng(7)
    n_side = 8
    a = cubic([n_side] * 3, [0.0] * 3, [1.0] * 3)
    b = np.mod(a + 0.5 / n_side, 1.0)
    x = np.concatenate([a, b])
    n = len(x)
    x = np.mod(x + 0.3 / n_side * rng.uniform(-0.5, 0.5, (n, 3)), 1.0)
    m = np.r_[np.full(len(a), 1.0), np.full(len(b), 2.0)] / n
    ics = InitialConditions(x=x, v=0.5 * rng.normal(size=(n, 3)), m=m, u=rng.uniform(0.5, 2.0, n),
                            h=np.full(n, ETA / (2 ** (1 / 3) * n_side)), ids=np.arange(1, n + 1),
                            box_size=np.ones(3), periodic=np.ones(3, dtype=bool), dim=3)
    sim = make_sim(tmp_path_factory.mktemp("random"), ics)
    p = sim.particles
    p.alpha_V[:] = rng.uniform(0.0, 2.0, n)
    p.alpha_D[:] = rng.uniform(0.0, 1.0, n)
    sim.hydro.force(sim.tree, sim.all_active)
    return sim


def test_momentum_conservation_unequal_masses(random_set):
    """All active: the bracket of the pressure-entropy EoM (3.3) is symmetric in i <-> j and the
    viscous term is built from symmetric pair quantities, so the one-sided sums are pairwise
    antisymmetric for any masses and weights: |sum m a| / sum m |a| < 1e-12 (float64 round-off;
    measured 4.6e-18)."""
    p = random_set.particles
    assert np.ptp(p.m) > 0 and np.ptp(p.At) > 0.1
    ma = p.m[:, None] * p.a_hydro
    residual = np.linalg.norm(ma.sum(axis=0)) / np.linalg.norm(ma, axis=1).sum()
    assert residual < 1e-12


def test_two_particle_pair_antisymmetry(tmp_path):
    """Two active particles (1D, open box) with different masses, h, u and approaching velocities:
    m_1 a_1 = -m_2 a_2 to round-off (1e-14 relative), and the transverse components are zero."""
    x = np.zeros((2, 3))
    x[:, 0] = [1.0, 1.8]
    v = np.zeros((2, 3))
    v[:, 0] = [0.7, -0.4]
    ics = InitialConditions(x=x, v=v, m=np.array([1.0, 2.5]), u=np.array([1.0, 3.0]),
                            h=np.array([0.6, 0.9]), ids=np.array([1, 2]), box_size=np.array([4.0, 1, 1]),
                            periodic=np.zeros(3, dtype=bool), dim=1, source="pair")
    sim = make_sim(tmp_path, ics, ["SPH:viscosity_alpha=1.0"])
    p = sim.particles
    ma = p.m * p.a_hydro[:, 0]
    assert abs(ma[0]) > 0.1
    assert abs(ma[0] + ma[1]) <= 1e-14 * abs(ma[0])
    assert np.all(p.a_hydro[:, 1:] == 0.0)


def test_dissipation_bookkeeping(tmp_path):
    """Spec 3.6 bookkeeping, all active, non-cosmological, alpha_V = 0.8 and alpha_D = 0.5 held
    fixed by min = max = initial (checked after the switch update). The force loop is rerun with
    the coefficients zeroed one at a time to split the terms:
    * viscosity alone: sum m (v . a_visc + Q_visc) = 0, relative to sum m (|v . a_visc| + |Q_visc|)
      (pair terms cancel exactly; a_visc = a - a_pressure adds round-off of the pressure force;
      asserted 1e-12, measured 6.9e-18);
    * conduction alone: sum m Q_cond = 0 relative to sum m |Q_cond| (partner gets -D_ij; asserted
      1e-13, measured 8.4e-18), and it exerts no force (a identical);
    * no dissipation: Q = 0, dA/dt = 0 exactly; and Q is additive over the two terms."""
    rng = np.random.default_rng(11)
    n = 12 ** 2
    ics = lattice_ics(2, 12, u=rng.uniform(0.5, 2.0, n), jitter=0.3, v_scale=1.0,
                      masses=rng.uniform(0.5, 1.5, n) / n, seed=4)
    sim = make_sim(tmp_path, ics, ["SPH:viscosity_alpha=0.8", "SPH:viscosity_alpha_min=0.8",
                                   "SPH:viscosity_alpha_max=0.8", "SPH:diffusion_alpha=0.5",
                                   "SPH:diffusion_alpha_min=0.5", "SPH:diffusion_alpha_max=0.5"])
    p = sim.particles
    set_dt(sim, 1e-3)
    sim.hydro.gradient(sim.tree, sim.all_active)
    np.testing.assert_array_equal(p.alpha_V, 0.8)
    np.testing.assert_array_equal(p.alpha_D, 0.5)
    assert np.all(p.b > 0.0)

    def force():
        sim.hydro.force(sim.tree, sim.all_active)
        return p.a_hydro.copy(), heating(p)

    a_all, Q_all = force()
    p.alpha_D[:] = 0.0
    a_visc_p, Q_visc = force()
    p.alpha_V[:] = 0.0
    a_pres, Q_none = force()
    p.alpha_D[:] = 0.5
    a_cond_p, Q_cond = force()
    np.testing.assert_array_equal(Q_none, 0.0)
    np.testing.assert_array_equal(a_cond_p, a_pres)
    np.testing.assert_array_equal(a_all, a_visc_p)
    a_visc = a_visc_p - a_pres
    va = np.einsum("ij,ij->i", p.v, a_visc)
    assert np.abs(va).sum() > 1e-2 * np.abs(np.einsum("ij,ij->i", p.v, a_pres)).sum()
    assert abs(np.sum(p.m * (va + Q_visc))) / np.sum(p.m * (np.abs(va) + np.abs(Q_visc))) < 1e-12
    assert abs(np.sum(p.m * Q_cond)) / np.sum(p.m * np.abs(Q_cond)) < 1e-13
    np.testing.assert_allclose(Q_all, Q_visc + Q_cond, rtol=1e-12, atol=1e-14 * np.abs(Q_all).max())


def test_no_dissipation_keeps_entropy_exactly(tmp_path):
    """Spec 3.6: with every viscosity and conduction coefficient 0, dA/dt = 0 exactly for every
    particle at every step of a Sod run (1D, 200 + 25 particles, t = 0.2, 256 steps) and A_full of
    every particle is unchanged at the end (bit for bit: each kick adds exactly 0). The pressure
    force alone moves the gas (|v| reaches ~0.9)."""
    sim = Simulation(scene_for(["InitialConditions:resolution=200"] + NO_DISSIPATION), tmp_path,
                     overwrite=True, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim.initialise()
    p = sim.particles
    A0 = dict(zip(p.ids.tolist(), p.A_full.tolist()))
    assert np.all(p.dA_dt == 0.0)
    while sim.ti_current < MAX_NR_TIMESTEPS:
        sim.advance()
        assert np.all(p.dA_dt == 0.0), sim.step
    assert sim.step > 100 and np.abs(p.v[:, 0]).max() > 0.5
    np.testing.assert_array_equal(p.A_full, [A0[i] for i in p.ids.tolist()])


# ------------------------------------------------------------------------------------------------
# Uniform states, reduction to density-entropy SPH, start-up (spec 3.6)

@pytest.mark.parametrize("dim,n_side,kernel", [(2, 16, "quintic_spline"), (3, 8, "cubic_spline")])
def test_uniform_lattice_start_up(tmp_path, dim, n_side, kernel):
    """Uniform lattice at rest, uniform u: after the start-up (provisional weights u^(1/gamma),
    convert, rerun) every weight is equal, so rhobar = rho and Pbar = A rhobar^gamma =
    (gamma-1) rho u_IC to round-off (1e-13 relative); u keeps the IC value; the lattice is in
    equilibrium (|a| < 1e-12 P/(rho h), dA/dt = 0 exactly: v = 0 and alpha_D = 0) and vsig = 2c."""
    sim = make_sim(tmp_path, lattice_ics(dim, n_side, u=1.3), [f"SPH:kernel={kernel}"])
    p = sim.particles
    np.testing.assert_allclose(p.rhobar, p.rho, rtol=1e-13)
    np.testing.assert_allclose(p.P, (GAMMA - 1.0) * p.rho * 1.3, rtol=1e-13)
    np.testing.assert_allclose(p.A * p.rhobar ** GAMMA, p.P, rtol=1e-14)
    np.testing.assert_allclose(p.u, 1.3, rtol=1e-13)
    np.testing.assert_allclose(p.At, p.A ** (1.0 / GAMMA), rtol=1e-15)
    assert np.all(np.linalg.norm(p.a_hydro, axis=1) < 1e-12 * p.P / (p.rho * p.h))
    assert np.all(p.dA_dt == 0.0)
    np.testing.assert_allclose(p.vsig, 2.0 * p.c, rtol=1e-12)


def test_reduces_to_density_entropy_sph_for_uniform_A(tmp_path):
    """Spec 3.6 reduction: uniform A = 0.7 on a perturbed 2D lattice with unequal masses (at rest,
    alpha 0): all weights are equal, so rhobar = rho, F_PE = A^(1/gamma) F_DE (same f_ij) and the
    pressure force equals Traditional's (section 1, same h) with u_i = A rho_i^(gamma-1)/(gamma-1)
    to 1e-12 relative to max |a| (measured ~1e-15)."""
    rng = np.random.default_rng(5)
    n = 16 ** 2
    ics = lattice_ics(2, 16, jitter=0.4, masses=rng.uniform(0.5, 2.0, n) / n, seed=2)
    over = NO_DISSIPATION + ["SPH:kernel=quartic_spline"]
    pe = make_sim(tmp_path / "pe", ics, over)
    p = pe.particles
    A0 = 0.7
    set_entropy_at_rest(pe, A0)
    tr = make_sim(tmp_path / "tr", ics, ["SPH:viscosity_alpha=0", "SPH:kernel=quartic_spline"],
                  scheme="traditional")
    q = tr.particles
    order = np.argsort(q.ids)[np.searchsorted(np.sort(q.ids), p.ids)]   # q index of each p particle
    np.testing.assert_array_equal(q.h[order], p.h)
    np.testing.assert_array_equal(q.rho[order], p.rho)
    q.u[:] = A0 * q.rho ** (GAMMA - 1.0) / (GAMMA - 1.0)
    q.u_full[:] = q.u
    tr.hydro.density(tr.tree, tr.all_active)
    tr.hydro.force(tr.tree, tr.all_active)
    np.testing.assert_allclose(p.rhobar, p.rho, rtol=1e-14)
    np.testing.assert_allclose(p.F, A0 ** (1.0 / GAMMA) * q.F[order], rtol=1e-12,
                               atol=1e-14 * np.abs(p.F).max())
    np.testing.assert_allclose(p.P, q.P[order], rtol=1e-13)
    scale = np.abs(q.a_hydro).max()
    assert scale > 1.0
    assert np.abs(p.a_hydro - q.a_hydro[order]).max() < 1e-12 * scale


def contact_ics():
    """Spec 3.6 contact: equal masses 0.25, spacing 0.5 for -12 < x < 0 (rho 1) and 1.0 for
    0 < x < 12 (rho 0.25), shifted by +12 (contact at x = 12), periodic in y (L_y = 8), open in
    x, P = 1, at rest; h_0 = eta (m/rho)^(1/2)."""
    xl = cubic([24, 16], [0.0, 0.0], [12.0, 8.0])
    xr = cubic([12, 8], [12.0, 0.0], [24.0, 8.0])
    x = np.concatenate([xl, xr])
    n = len(x)
    rho = np.r_[np.ones(len(xl)), np.full(len(xr), 0.25)]
    return InitialConditions(x=x, v=np.zeros((n, 3)), m=np.full(n, 0.25),
                             u=1.0 / ((GAMMA - 1.0) * rho), h=ETA * np.sqrt(0.25 / rho),
                             ids=np.arange(1, n + 1), box_size=np.array([24.0, 8.0, 1.0]),
                             periodic=np.array([False, True, False]), dim=2, source="contact")


def test_contact_in_pressure_equilibrium(tmp_path):
    """Spec 3.6, 2D contact at P = 1 (cubic spline, eta 1.2348, all active, alpha 0), over
    |x - 12| < 6. Measured (float64; spec reference values in brackets):
      Traditional  max |a_x| = 2.024 [~2.0], max |P - 1| = 0.510 [~0.51];
      ANARCHY-PE after the start-up from u: max |a_x| = 0.252 (ratio 0.124 [~0.12]),
        max |Pbar - 1| = 0.122 [~0.12], start-up max |u(A, rhobar)/u_IC - 1| = 0.053 [~5 %];
      ANARCHY-PE with A = P/rho_IC^gamma set directly: max |a_x| = 0.106 (ratio 0.052 [~0.05]),
        max |Pbar - 1| = 0.173 [~0.17].
    Asserted (spec): a ratio <= 0.25 and Pbar deviation <= 0.5 of Traditional's P deviation for
    both, start-up u error < 0.1; plus the measured values to +-5 % (deterministic)."""
    tr = make_sim(tmp_path / "tr", contact_ics(), ["SPH:kernel=cubic_spline", "SPH:viscosity_alpha=0"],
                  scheme="traditional")
    q = tr.particles
    sel = np.abs(q.x[:, 0] - 12.0) < 6.0
    a_tr, dP_tr = np.abs(q.a_hydro[sel, 0]).max(), np.abs(q.P[sel] - 1.0).max()

    pe = make_sim(tmp_path / "pe", contact_ics(), ["SPH:kernel=cubic_spline"] + NO_DISSIPATION)
    p = pe.particles
    sel = np.abs(p.x[:, 0] - 12.0) < 6.0
    rho_ic = np.where(p.x[:, 0] < 12.0, 1.0, 0.25)
    u_err = np.abs(p.u * (GAMMA - 1.0) * rho_ic - 1.0).max()
    a_pe, dP_pe = np.abs(p.a_hydro[sel, 0]).max(), np.abs(p.P[sel] - 1.0).max()
    set_entropy_at_rest(pe, 1.0 / rho_ic ** GAMMA)
    a_ex, dP_ex = np.abs(p.a_hydro[sel, 0]).max(), np.abs(p.P[sel] - 1.0).max()

    assert a_pe <= 0.25 * a_tr and a_ex <= 0.25 * a_tr
    assert dP_pe <= 0.5 * dP_tr and dP_ex <= 0.5 * dP_tr
    assert u_err < 0.1
    np.testing.assert_allclose([a_tr, dP_tr, a_pe, dP_pe, u_err, a_ex, dP_ex],
                               [2.024, 0.510, 0.252, 0.122, 0.053, 0.106, 0.173], rtol=0.05)


# ------------------------------------------------------------------------------------------------
# Switches (spec 3.2 = 4.2), on a 2D lattice at rest with uniform u: div v = 0, lap u = 0,
# vsig = 2c, so the hand-set inputs are the only drivers.

@pytest.fixture
def rest_lattice(tmp_path):
    return make_sim(tmp_path, lattice_ics(2, 16, u=1.5),
                    ["SPH:viscosity_alpha_min=0.05", "SPH:diffusion_alpha=0.5"])


def test_lattice_at_rest_gradient_inputs(rest_lattice):
    """At rest on a uniform lattice: div v = 0, lap u = 0 (to round-off) and vsig = 2c."""
    sim, p = rest_lattice, rest_lattice.particles
    sim.hydro.gradient(sim.tree, sim.all_active)
    assert np.abs(p.div_v).max() < 1e-12 and np.abs(p.lap_u).max() < 1e-9
    np.testing.assert_allclose(p.vsig, 2.0 * p.c, rtol=1e-14)


@pytest.mark.parametrize("div_v, div_v_prev", [(-2.0, -1.0), (1.0, 2.0)])
def test_viscosity_rises_to_alpha_loc(rest_lattice, div_v, div_v_prev):
    """Ddiv = -1/Dt < 0: S = H^2/Dt, alpha_loc = alpha_max S/(vsig^2/4 + S) with vsig = 2c, and
    alpha_V jumps to alpha_loc (> its 0.1). The source acts also for a diverging flow
    (div v = 1 > 0, ANARCHY-PU has no div v < 0 condition). div_v_prev = div_v afterwards."""
    sim, p = rest_lattice, rest_lattice.particles
    dt = 1e-3
    set_dt(sim, dt)
    p.div_v[:] = div_v
    p.div_v_prev[:] = div_v_prev
    sim.hydro.gradient(sim.tree, sim.all_active)
    H = sim.kernel.gamma * p.h
    S = H ** 2 / dt
    alpha_loc = 2.0 * S / (0.25 * p.vsig ** 2 + S)
    assert np.all(alpha_loc > 0.1)
    np.testing.assert_allclose(p.alpha_V, alpha_loc, rtol=1e-13)
    np.testing.assert_array_equal(p.div_v_prev, div_v)


def test_viscosity_exponential_decay_and_floor(rest_lattice):
    """No source at rest (div v = div_v_prev = 0): alpha_V = alpha_loc + (alpha_V - alpha_loc)
    exp(-ell_V Dt c/H) with alpha_loc = 0, i.e. exp(-k ell_V Dt c/H) after k steps (ell_V = 0.25;
    1e-12 relative), then clamped at alpha_V,min = 0.05."""
    sim, p = rest_lattice, rest_lattice.particles
    H = sim.kernel.gamma * p.h
    rate = 0.25 * p.c / H
    dt = 0.05 / rate.max()
    set_dt(sim, dt)
    p.alpha_V[:] = 1.0
    for step in range(1, 11):
        sim.hydro.gradient(sim.tree, sim.all_active)
        np.testing.assert_allclose(p.alpha_V, np.exp(-rate * dt * step), rtol=1e-12)
    set_dt(sim, 100 * dt)
    sim.hydro.gradient(sim.tree, sim.all_active)
    np.testing.assert_array_equal(p.alpha_V, 0.05)


def test_zero_step_changes_nothing(rest_lattice):
    """Dt = 0 (bin 0, the start-up step): Ddiv = 0 even for a strongly converging flow, the decay
    factor is exp(0) = 1 and the diffusion step has length 0: alpha_V, alpha_D unchanged."""
    sim, p = rest_lattice, rest_lattice.particles
    p.time_bin[:] = 0
    p.alpha_V[:] = 0.3
    p.div_v[:] = -5.0
    p.div_v_prev[:] = 0.0
    sim.hydro.gradient(sim.tree, sim.all_active)
    np.testing.assert_array_equal(p.alpha_V, 0.3)
    np.testing.assert_array_equal(p.alpha_D, 0.5)


def test_diffusion_decays_at_rest_and_stays_bounded(rest_lattice, tmp_path):
    """lap u = 0 at rest: forward Euler decay alpha_D <- alpha_D - (alpha_D - alpha_D,min)
    vsig Dt/H (vsig = 2c), clamped at alpha_D,min = 0 by an overshooting step. A hot spot (u x 100)
    with beta_D = 100 drives alpha_D to alpha_D,max = 0.7 on the cold side (lap u > 0) and to the
    minimum at the hot particle (lap u < 0): alpha_D stays in [min, max]."""
    sim, p = rest_lattice, rest_lattice.particles
    H = sim.kernel.gamma * p.h
    dt = 0.2 * (H / (2.0 * p.c)).min()
    set_dt(sim, dt)
    expected = p.alpha_D.copy()
    for _ in range(4):
        sim.hydro.gradient(sim.tree, sim.all_active)
        expected = expected * (1.0 - 2.0 * p.c * dt / H)
        np.testing.assert_allclose(p.alpha_D, expected, rtol=1e-12)
    set_dt(sim, 10 * H.max() / p.c.min())
    sim.hydro.gradient(sim.tree, sim.all_active)
    np.testing.assert_array_equal(p.alpha_D, 0.0)

    u = np.ones(256)
    u[100] = 100.0
    hot_sim = make_sim(tmp_path / "hot", lattice_ics(2, 16, u=u),
                       ["SPH:diffusion_beta=100", "SPH:diffusion_alpha_max=0.7"])
    q = hot_sim.particles
    set_dt(hot_sim, 1e-2)
    hot = int(np.flatnonzero(q.ids == 101)[0])
    hot_sim.hydro.gradient(hot_sim.tree, hot_sim.all_active)
    assert q.lap_u[hot] < 0 and q.alpha_D[hot] == 0.0
    assert q.alpha_D.max() == 0.7 and q.alpha_D.min() >= 0.0


# ------------------------------------------------------------------------------------------------
# Kick, floors, feedback, no neighbours (spec 3.4)

def test_kick_limiter_and_entropy_floor(tmp_path):
    """kick_extra: A_full can at most halve in one kick; with SPH:minimal_temperature set
    (u_min = 0.6 here, IC u = 1) a kick that would go below A_min = (gamma-1) u_min
    rhobar^(1-gamma) stops at A_min exactly and sets dA/dt = 0, so u(A_full, rhobar) = u_min."""
    sim = make_sim(tmp_path, lattice_ics(2, 8, u=1.0))
    p, act = sim.particles, sim.all_active
    A0 = p.A_full.copy()
    p.dA_dt[:] = -1e6
    sim.hydro.kick(act, np.ones(len(act)))
    np.testing.assert_array_equal(p.A_full, 0.5 * A0)

    # u_min = k_B T/(mu m_p (gamma-1)) in the scene's cgs units: choose T for u_min = 0.6
    T = 0.6 / float(sim.units.temperature_to_internal_energy(1.0, 4.0 / (1.0 + 3.0 * 0.752), GAMMA))
    floored = make_sim(tmp_path / "floor", lattice_ics(2, 8, u=1.0),
                       [f"SPH:minimal_temperature={T!r}"])
    q = floored.particles
    u_min = floored.core_params["u_min"]
    assert u_min == pytest.approx(0.6, rel=1e-6)
    q.dA_dt[:] = -0.45 * q.A_full       # 0.55 A_full after a unit kick (limiter passes): u < u_min
    floored.hydro.kick(floored.all_active, np.ones(floored.particles.n))
    np.testing.assert_allclose(q.A_full * q.rhobar ** (GAMMA - 1) / (GAMMA - 1), u_min, rtol=1e-13)
    np.testing.assert_array_equal(q.dA_dt, 0.0)


def test_feedback_reset(rest_lattice):
    """feedback_reset (3.4, choice): A = A_full = (gamma-1) u_new rhobar^(1-gamma) at the current
    rhobar, so u = u_new exactly (round-off) until the next density pass; Pbar, c from it;
    vsig >= 2c; alpha_V = 2, alpha_D = 0; IndexError outside the particle range."""
    p = rest_lattice.particles
    i = 5
    rhobar = p.rhobar[i]
    rest_lattice.hydro.feedback_reset([i], 150.0)
    assert p.A[i] == p.A_full[i] == pytest.approx((GAMMA - 1) * 150.0 * rhobar ** (1 - GAMMA), rel=1e-15)
    assert p.rhobar[i] == rhobar
    assert p.u[i] == pytest.approx(150.0, rel=1e-14)
    assert p.P[i] == pytest.approx(p.A[i] * rhobar ** GAMMA, rel=1e-15)
    assert p.c[i] == pytest.approx(np.sqrt(GAMMA * p.P[i] / rhobar), rel=1e-15)
    assert p.At[i] == pytest.approx(p.A[i] ** (1 / GAMMA), rel=1e-15)
    assert p.vsig[i] >= 2.0 * p.c[i]
    assert p.alpha_V[i] == 2.0 and p.alpha_D[i] == 0.0
    with pytest.raises(IndexError):
        rest_lattice.hydro.feedback_reset([p.n], 1.0)


def test_no_neighbours_fallback(tmp_path):
    """Two particles far apart in an open box with a small h_max: the h iteration reaches h_max
    without neighbours; rho = rhobar = m W(0, h), derivatives 0, F = 0, then reset_gradient gives
    vsig = 2c, lap_u = 0, and the force and the entropy rate are zero; u stays the IC value."""
    x = np.array([[0.1, 0.0, 0.0], [0.9, 0.0, 0.0]])
    ics = InitialConditions(x=x, v=np.zeros((2, 3)), m=np.ones(2), u=np.array([1.0, 2.0]),
                            h=np.full(2, 0.01), ids=np.array([1, 2]), box_size=np.ones(3),
                            periodic=np.zeros(3, dtype=bool), dim=1)
    sim = make_sim(tmp_path, ics, ["SPH:h_max=0.05"])
    p = sim.particles
    np.testing.assert_array_equal(p.h, 0.05)
    np.testing.assert_array_equal(p.dY_dh, 0.0)
    np.testing.assert_allclose(p.rho, sim.kernel.w_root / 0.05, rtol=1e-14)
    np.testing.assert_array_equal(p.rhobar, p.rho)
    np.testing.assert_array_equal(p.F, 0.0)
    np.testing.assert_allclose(p.u[np.argsort(p.ids)], [1.0, 2.0], rtol=1e-14)
    np.testing.assert_allclose(p.vsig, 2.0 * p.c, rtol=1e-15)
    np.testing.assert_array_equal(p.lap_u, 0.0)
    np.testing.assert_array_equal(p.a_hydro, 0.0)
    np.testing.assert_array_equal(p.dA_dt, 0.0)


def test_energy_protocol_for_effects(tmp_path):
    """The entropy scheme serves the core's energy-variable protocol (BoundScheme.energy_rate /
    full_energy / add_energy_rate, used by effects that work in u): constant cooling du/dt = -1 of
    a uniform 3D box at rest (rho, rhobar constant, so the du <-> dA conversion at fixed rhobar is
    exact) follows u(t) = 1 - t to round-off (1e-12; measured 1e-14) down to the floor 0.25, never
    below it, and the radiated energy equals sum m (u0 - u_full) (1e-10)."""
    from sphcore.units import mean_molecular_weight
    n_side = 6
    x = np.concatenate([cubic([n_side] * 3, [0.0] * 3, [1.0] * 3),
                        cubic([n_side] * 3, [0.0] * 3, [1.0] * 3) + 0.5 / n_side])
    n = len(x)
    ics = InitialConditions(x=np.mod(x, 1.0), v=np.zeros((n, 3)), m=np.full(n, 1.0 / n), u=np.ones(n),
                            h=np.full(n, ETA * n ** (-1 / 3)), ids=np.arange(1, n + 1),
                            box_size=np.ones(3), periodic=np.ones(3, dtype=bool), dim=3)
    probe = scene_for(config="configs/sod_shock_3d.yml")
    units_sim = Simulation(probe, tmp_path / "probe", overwrite=True, progress=False, ics=ics)
    T_floor = float(units_sim.units.internal_energy_to_temperature(
        0.25, mean_molecular_weight(0.0, 0.752, 1e4), GAMMA))
    scene = scene_for(["TimeIntegration:time_end=1.0", "TimeIntegration:dt_max=0.05",
                       "Snapshots:delta_time=1.0", "Statistics:delta_time=0.1",
                       "Cooling:model=constant", "Cooling:cooling_rate=1.0",
                       f"Cooling:minimal_temperature={T_floor!r}"], config="configs/sod_shock_3d.yml")
    sim = Simulation(scene, tmp_path, overwrite=True, progress=False, ics=ics)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim.initialise()
    p = sim.particles
    while sim.ti_current < MAX_NR_TIMESTEPS:
        sim.advance()
        t = sim.timeline.time(sim.ti_current)
        assert np.all(p.u >= 0.25 * (1 - 1e-12))
        np.testing.assert_allclose(p.u, max(1.0 - t, 0.25), rtol=1e-12)
    E_rad = sim.statistics()["E_rad"]
    assert E_rad == pytest.approx(np.sum(p.m * (1.0 - sim.hydro.full_energy(sim.all_active))), rel=1e-10)


def test_results_do_not_depend_on_thread_count(tmp_path):
    """One-sided loops (schemes/README.md; the density pass reads the weights At_j, which none of
    its hooks writes): a short Sod run on 1 and on 2 threads agrees bit for bit."""
    from sphcore.openmp import has_openmp, max_threads, set_num_threads
    if not has_openmp():
        pytest.skip("extensions built without OpenMP: a single thread only")
    before = max_threads()
    runs = []
    try:
        for threads in (1, 2):
            set_num_threads(threads)
            sim = Simulation(scene_for(["InitialConditions:resolution=200", "TimeIntegration:time_end=0.05",
                                        "Snapshots:delta_time=0.05"]), tmp_path / f"t{threads}",
                             overwrite=True, progress=False)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sim.run()
            order = np.argsort(sim.particles.ids)
            runs.append({k: sim.particles[k][order].copy() for k in ("x", "v", "rho", "A_full", "h", "alpha_V")})
    finally:
        set_num_threads(before)
    for k in runs[0]:
        np.testing.assert_array_equal(runs[0][k], runs[1][k], err_msg=k)


# ------------------------------------------------------------------------------------------------
# The weighted-pressure drift weakness

def test_weighted_pressure_drift_weakness(tmp_path):
    """Inject 100x u into one particle i of a uniform 2D lattice at
    rest (feedback_reset), drift without re-running the density loop, then re-sum.
    * Drift: rhobar_i is kept, so the drifted Pbar_i = A_new rhobar_i^gamma is exactly 100 Pbar_old;
      every neighbour keeps its old Pbar (1e-12).
    * Re-sum: Y_i changes only by i's own term m (At_new - At_old) W(0,h) h^-2, so
      Pbar_i = (Y_i + m dAt W(0,h) h^-2)^gamma (asserted to 1e-12 against this closed form).
      With the quintic spline in 2D the self weight is 39 % of sum W, so Pbar_i rises by
      (1 + 0.39 (100^(1/gamma) - 1))^gamma = 24.3 only: the drifted value is 4.11x too high
      (asserted > 3). The 20 neighbours' re-summed Pbar_j rise by factors 1.004-5.43 (they see the
      hot weight), which their drifted values ignore (asserted: all >= 1, max > 2).
    * Known limitation (spec 3.4): after the re-sum u_i = u(A_new, rhobar_i) = 0.568 u_new, since
      rhobar_i = Y_i/At_i dropped (asserted < 0.8): the injected energy is not conserved."""
    sim = make_sim(tmp_path, lattice_ics(2, 16, u=1.0), ["SPH:kernel=quintic_spline"])
    p = sim.particles
    i = 77
    P_old, Y_old, At_old, h_i = p.P.copy(), p.Y[i], p.At[i], p.h[i]
    u_new = 100.0 * p.u[i]
    sim.hydro.feedback_reset([i], u_new)
    At_new = p.At[i]
    sim.hydro.drift(1e-4)
    assert p.P[i] == pytest.approx(100.0 * P_old[i], rel=1e-12)
    others = np.arange(p.n) != i
    np.testing.assert_allclose(p.P[others], P_old[others], rtol=1e-12)
    drifted = p.P.copy()
    near = (periodic_distance(p, i) < sim.kernel.gamma * p.h) & others

    sim.hydro.density(sim.tree, sim.all_active)
    expected = (Y_old + p.m[i] * (At_new - At_old) * sim.kernel.w_root / h_i ** 2) ** GAMMA
    assert p.P[i] == pytest.approx(expected, rel=1e-12)
    ratio = drifted[i] / p.P[i]
    assert ratio > 3.0, ratio
    rise = p.P[near] / drifted[near]
    assert near.sum() >= 8 and np.all(rise >= 1.0) and rise.max() > 2.0, rise
    assert p.u[i] < 0.8 * u_new


# ------------------------------------------------------------------------------------------------
# Sod shock tube 1D (configs/sod_shock_1d.yml, quartic spline, CFL 0.1, t = 0.2)

def run_sod(tmp_path, scheme, resolution):
    """Run the 1D Sod scene; returns (error metrics, energies, summary). energies: E_IC (sum m u of
    the ICs), E_start and E_end = sum m (v^2/2 + u) after the start-up and at t = 0.2 (first and
    last lines of statistics.txt, 7 digits)."""
    sim = Simulation(scene_for([f"InitialConditions:resolution={resolution}"], scheme), tmp_path,
                     overwrite=True, progress=False)
    p = sim.particles
    E_IC = float(np.sum(p.m * p.u))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = sim.run()
    fields = dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h)
    cols = [key for key, *_ in STATISTICS_COLUMNS]
    table = np.loadtxt(tmp_path / "statistics.txt", comments="#", ndmin=2)
    E = table[:, cols.index("E_kin")] + table[:, cols.index("E_int")]
    energies = dict(E_IC=E_IC, E_start=float(E[0]), E_end=float(E[-1]))
    return sod_shock.error_metrics(fields, summary["time"], GAMMA, dim=1), energies, summary


@pytest.fixture(scope="module")
def sod(tmp_path_factory):
    out = {}
    for scheme, resolutions in (("anarchy-pe", (200, 400, 800)), ("traditional", (200, 400, 800))):
        for res in resolutions:
            out[scheme, res] = run_sod(tmp_path_factory.mktemp(f"{scheme}{res}"), scheme, res)
    return out


#: L1 (pooled wave windows) upper bounds: measured ANARCHY-PE values plus ~10 % (deterministic
#: runs: the margin only absorbs harmless round-off changes of the integrator). Measured
#: (rho, P, v, u): 200: 0.01603, 0.01869, 0.02685, 0.03855; 400: 0.00894, 0.01050, 0.01715,
#: 0.02283; 800: 0.00504, 0.00605, 0.00892, 0.01222.
SOD_L1_MAX = {200: dict(rho=0.0177, P=0.0206, v=0.0296, u=0.0424),
              400: dict(rho=0.0099, P=0.0116, v=0.0189, u=0.0252),
              800: dict(rho=0.0056, P=0.0067, v=0.0099, u=0.0135)}


def test_sod_l1_converges(sod):
    """ANARCHY-PE Sod L1 errors against the exact solution (sod_shock.error_metrics) are below the
    measured thresholds and shrink with resolution: each doubling (200 -> 400 -> 800) reduces
    every L1 by a factor > 1.4 (measured 1.57-1.92, first order at the discontinuities)."""
    for res, bounds in SOD_L1_MAX.items():
        metrics = sod["anarchy-pe", res][0]
        for q, bound in bounds.items():
            assert metrics[f"L1_{q}"] < bound, (res, q, metrics[f"L1_{q}"])
    for q in ("rho", "P", "v", "u"):
        l1 = [sod["anarchy-pe", r][0][f"L1_{q}"] for r in (200, 400, 800)]
        assert l1[0] > 1.4 * l1[1] > 1.4 * 1.4 * l1[2], (q, l1)


def test_sod_contact_blip_smaller_than_traditional(sod):
    """The smoothed pressure removes most of the pressure blip at the contact (max |P - p*|/p* within
    3h of it): measured ANARCHY-PE 0.0397 / 0.0351 / 0.0298 at 200 / 400 / 800 against
    Traditional's 0.149 / 0.146 / 0.146 on the same ICs (ratio 0.20-0.27). Asserted: below 0.35 of
    Traditional's at every resolution, and decreasing with resolution."""
    for res in (200, 400, 800):
        pe, tr = sod["anarchy-pe", res][0]["contact_blip"], sod["traditional", res][0]["contact_blip"]
        assert pe < 0.35 * tr, (res, pe, tr)
    blips = [sod["anarchy-pe", r][0]["contact_blip"] for r in (200, 400, 800)]
    assert blips[0] > blips[1] > blips[2]


def test_sod_energy_and_snapshot(sod):
    """Total energy sum m (v^2/2 + u(A, rhobar)). The start-up changes it: after the rerun of the
    density loop the implied u differs from the IC u near the contact (spec 3.4, A is not
    recomputed): measured (E_start - E_IC)/E_IC = -1.18e-3 / -5.9e-4 / -2.9e-4 at 200 / 400 / 800
    (halving with the contact width; asserted < 2.5e-3 and decreasing). The run itself
    (individual time-steps, t = 0.2) then drifts by (E_end - E_start)/E_IC = 3.2e-5 / 2.2e-5 /
    1.6e-5 (asserted < 1e-4; spec 3.6 expects < 1e-3). The t = 0.2 snapshot carries the scheme's
    fields under SWIFT's names, with Pressures = Entropies WeightedDensity^gamma."""
    startup = []
    for res in (200, 400, 800):
        E = sod["anarchy-pe", res][1]
        startup.append(abs(E["E_start"] - E["E_IC"]) / E["E_IC"])
        drift = abs(E["E_end"] - E["E_start"]) / E["E_IC"]
        assert startup[-1] < 2.5e-3 and drift < 1e-4, (res, startup[-1], drift)
    assert startup[0] > startup[1] > startup[2]
    snap = read_snapshot(sod["anarchy-pe", 800][2]["snapshots"][-1])
    for name in ("Entropies", "WeightedDensity", "ViscosityParameters", "DiffusionParameters",
                 "LaplacianInternalEnergies", "InternalEnergies", "Pressures"):
        assert name in snap["fields"], name
    f = snap["fields"]
    np.testing.assert_allclose(f["Pressures"], f["Entropies"] * f["WeightedDensity"] ** GAMMA, rtol=1e-12)


# ------------------------------------------------------------------------------------------------
# Square test, L = 32, t = 0.5

def run_square(tmp_path, scheme, t_end=0.5, L=32):
    scene = scene_for([f"InitialConditions:resolution={L}", f"TimeIntegration:time_end={t_end}",
                       f"Snapshots:delta_time={t_end}"], scheme, SQUARE_CONFIG)
    sim = Simulation(scene, tmp_path, overwrite=True, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim.initialise()
    p = sim.particles
    initial = {k: p[k].copy() for k in ("x", "v", "m", "rho", "h", "u", "P")}
    while sim.ti_current < MAX_NR_TIMESTEPS:
        sim.advance()
    fields = {k: p[k] for k in ("x", "v", "m", "rho", "h", "u", "P")}
    return square_test.error_metrics(fields, t_end, GAMMA, initial=initial,
                                     kernel=scene.sections["SPH"]["kernel"])


def test_square_keeps_its_corners(tmp_path):
    """Square test at L = 32 (1792 particles, quartic spline), t = 0.5 (~256 steps each). The
    smoothed pressure has no spurious surface tension: ANARCHY-PE keeps the corners, Traditional
    rounds them. Measured at t = 0.5 (corner fill at t = 0: 0.953 for both, the interpolation's own
    rounding at this resolution):
      ANARCHY-PE  corner fill 0.828, L1_shape 0.016, P noise mean/max 0.016 / 0.085;
      Traditional corner fill 0.018, L1_shape 0.042, P noise mean/max 0.062 / 0.476.
    (ANARCHY-PE keeps eroding slowly: 0.44 at t = 1, mostly the conduction switch smoothing u
    across the contact; 0.69 at t = 1 with diffusion_alpha_max = 0.) Asserted: ANARCHY-PE > 0.7,
    Traditional < 0.2, and ANARCHY-PE better in L1_shape and pressure noise."""
    pe = run_square(tmp_path / "pe", "anarchy-pe")
    tr = run_square(tmp_path / "tr", "traditional")
    assert pe["corner_fill_initial"] == tr["corner_fill_initial"] > 0.9
    assert pe["corner_fill"] > 0.7, pe
    assert tr["corner_fill"] < 0.2, tr
    assert pe["L1_shape"] < 0.6 * tr["L1_shape"]
    assert pe["P_noise_max"] < 0.5 * tr["P_noise_max"]
    assert pe["P_noise_mean"] < 0.5 * tr["P_noise_mean"]
    assert pe["E_kin_ratio"] < 1e-3 and tr["E_kin_ratio"] < 1e-3
