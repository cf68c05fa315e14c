"""SPHENIX scheme plugin: pair conservation, switches, conduction, Sod.

Small particle sets are driven through the bound scheme methods (density / gradient / force) of a
Simulation built from generated initial conditions; the Sod tests run the full integrator.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.initial_conditions import InitialConditions
from sphcore.problems import get_problem
from sphcore.problems.lattices import cubic
from sphcore.problems.sod_shock import error_metrics
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

CONFIG = "configs/sod_shock_1d.yml"
GAMMA = 5.0 / 3.0


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


def scene_for(overrides=(), scheme="sphenix"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_scene(CONFIG, list(overrides), scheme=scheme, scheme_lookup=get_scheme,
                          problem_lookup=get_problem)


def lattice_ics(dim, n_side, *, u=1.0, jitter=0.0, v_scale=0.0, mass_spread=0.0, seed=1,
                eta=1.2348):
    """Periodic unit box with a cubic lattice of n_side^dim particles (optionally perturbed)."""
    rng = np.random.default_rng(seed)
    x = cubic([n_side] * dim, [0.0] * dim, [1.0] * dim)
    n = len(x)
    dx = 1.0 / n_side
    x[:, :dim] = np.mod(x[:, :dim] + jitter * dx * rng.uniform(-0.5, 0.5, (n, dim)), 1.0)
    v = np.zeros((n, 3))
    v[:, :dim] = v_scale * rng.normal(size=(n, dim))
    m = dx ** dim * (1.0 + mass_spread * rng.uniform(-1.0, 1.0, n))
    uu = np.broadcast_to(np.asarray(u, dtype=float), (n,)).copy()
    ics = InitialConditions(x=x, v=v, m=m, u=uu, h=np.full(n, eta * dx),
                            ids=np.arange(1, n + 1, dtype=np.int64),
                            box_size=np.r_[np.ones(dim), np.ones(3 - dim)],
                            periodic=np.arange(3) < dim, dim=dim, source="test lattice")
    ics.validate()
    return ics


def make_sim(tmp_path, ics, overrides=(), scheme="sphenix"):
    sim = Simulation(scene_for(overrides, scheme), tmp_path, overwrite=True, progress=False, ics=ics)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim.initialise()
    return sim


def set_dt(sim, dt, time_bin=3):
    """Give every particle the step length dt (= 2^(bin+1) time_base) seen by the switches."""
    sim.particles.time_bin[:] = time_bin
    sim.hydro.set_time_base(dt / 2 ** (time_bin + 1))


def periodic_distance(p, i):
    d = p.x - p.x[i]
    for k in range(p.dim):
        d[:, k] -= p.box_size[k] * np.round(d[:, k] / p.box_size[k])
    return np.sqrt((d ** 2).sum(axis=1))


# ------------------------------------------------------------------------------------------------
# Conservation of the force loop (spec section 2.8)

@pytest.fixture(scope="module")
def random_set(tmp_path_factory):
    """3D perturbed lattice (512 particles), random velocities, energies, unequal masses, and
    hand-set random alpha_V in [0, 2] and alpha_D in [0, 1] so that viscosity and conduction act."""
    rng = np.random.default_rng(7)
    ics = lattice_ics(3, 8, u=rng.uniform(0.5, 2.0, 512), jitter=0.3, v_scale=0.5,
                      mass_spread=0.3, seed=3)
    sim = make_sim(tmp_path_factory.mktemp("random"), ics)
    p = sim.particles
    p.alpha_V[:] = rng.uniform(0.0, 2.0, p.n)
    p.alpha_D[:] = rng.uniform(0.0, 1.0, p.n)
    sim.hydro.force(sim.tree, sim.all_active)
    return sim


def test_momentum_conservation(random_set):
    """All particles active: the one-sided force sums are pairwise antisymmetric, so the total
    momentum rate vanishes to round-off: |sum m a| / sum m |a| < 1e-12 (float64; measured 5e-17)."""
    p = random_set.particles
    ma = p.m[:, None] * p.a_hydro
    residual = np.linalg.norm(ma.sum(axis=0)) / np.linalg.norm(ma, axis=1).sum()
    assert residual < 1e-12


def test_energy_rate_conservation(random_set, tmp_path):
    """sum m (v.a + du/dt) = 0 to round-off (relative to sum m (|v.a| + |du/dt|)), including the
    viscous heating and the conduction term (non-cosmological, all active). Also checks that
    both terms are really present: switching them off changes du/dt by more than 1 percent.
    Bound 1e-13 (measured 1.2e-17)."""
    p = random_set.particles
    va = (p.v * p.a_hydro).sum(axis=1)
    rate = p.m * (va + p.du_dt)
    scale = (p.m * (np.abs(va) + np.abs(p.du_dt))).sum()
    assert abs(rate.sum()) / scale < 1e-13
    du_full = p.du_dt.copy()
    p.alpha_D[:] = 0.0
    random_set.hydro.force(random_set.tree, random_set.all_active)
    du_visc = p.du_dt.copy()
    p.alpha_V[:] = 0.0
    random_set.hydro.force(random_set.tree, random_set.all_active)
    norm = np.abs(du_full).sum()
    assert np.abs(du_full - du_visc).sum() / norm > 1e-2     # conduction
    assert np.abs(du_visc - p.du_dt).sum() / norm > 1e-2     # viscous heating
    sum_cond = (p.m * (du_full - du_visc)).sum() / (p.m * np.abs(du_full - du_visc)).sum()
    assert abs(sum_cond) < 1e-13                              # conduction alone conserves u


# ------------------------------------------------------------------------------------------------
# Switches (spec section 2.4), on a 2D lattice at rest with uniform u: div v = 0, lap u = 0,
# vsig = 2c, so each step's inputs are known exactly and the hand-set ones are the only drivers.

@pytest.fixture
def rest_lattice(tmp_path):
    return make_sim(tmp_path, lattice_ics(2, 16, u=1.5),
                    ["SPH:viscosity_alpha_min=0.05", "SPH:diffusion_alpha=0.5"])


def test_lattice_at_rest_inputs(rest_lattice):
    """At rest on a uniform lattice: div v = 0, lap u = 0 and vsig = 2c exactly (round-off)."""
    p = rest_lattice.particles
    rest_lattice.hydro.gradient(rest_lattice.tree, rest_lattice.all_active)
    assert np.abs(p.div_v).max() < 1e-12 and np.abs(p.lap_u).max() < 1e-10
    np.testing.assert_allclose(p.vsig, 2.0 * p.c, rtol=1e-14)


def test_viscosity_rise_to_alpha_loc(rest_lattice):
    """Converging flow whose div v became more negative over the step (div v = -2, previously -1):
    Ddiv = -1/Dt, S = H^2/Dt, alpha_loc = alpha_max S/(c^2 + S) > alpha_V, so alpha_V jumps to
    alpha_loc at once; div_v_prev and div_v_dt are stored. Exact up to round-off (1e-13)."""
    sim, p = rest_lattice, rest_lattice.particles
    dt = 1e-3
    set_dt(sim, dt)
    p.div_v[:] = -2.0
    p.div_v_prev[:] = -1.0
    sim.hydro.gradient(sim.tree, sim.all_active)
    H = sim.kernel.gamma * p.h
    S = H ** 2 / dt
    alpha_loc = 2.0 * S / (p.c ** 2 + S)
    assert np.all(alpha_loc > 0.1)
    np.testing.assert_allclose(p.alpha_V, alpha_loc, rtol=1e-13)
    np.testing.assert_allclose(p.div_v_dt, -1.0 / dt, rtol=1e-13)
    np.testing.assert_array_equal(p.div_v_prev, -2.0)


def test_viscosity_implicit_decay(rest_lattice):
    """No source at rest: alpha_V <- alpha_V / (1 + r), r = ell_V Dt c / H, each step (exact),
    which approaches exp(-ell_V c t / H) for small steps; clamped at alpha_V,min = 0.05."""
    sim, p = rest_lattice, rest_lattice.particles
    H = sim.kernel.gamma * p.h
    rate = 0.05 * p.c / H                      # ell_V c / H
    dt = 0.01 / rate.max()
    set_dt(sim, dt)
    p.alpha_V[:] = 1.0
    for step in range(1, 21):
        sim.hydro.gradient(sim.tree, sim.all_active)
        np.testing.assert_allclose(p.alpha_V, (1.0 + rate * dt) ** -step, rtol=1e-12)
    # spec rate: within 0.1 percent of the continuous exponential decay after 20 small steps
    np.testing.assert_allclose(p.alpha_V, np.exp(-rate * 20 * dt), rtol=1e-3)
    set_dt(sim, 100 * dt)                      # r = 1 per step: 0.82 / 2^5 < 0.05: clamped
    for _ in range(6):
        sim.hydro.gradient(sim.tree, sim.all_active)
    np.testing.assert_array_equal(p.alpha_V, 0.05)


@pytest.mark.parametrize("div_v, div_v_prev", [(1.0, 2.0), (0.0, 1.0)])
def test_no_viscosity_source_when_diverging(rest_lattice, div_v, div_v_prev):
    """div v >= 0 with a decreasing div v (Ddiv < 0) is no shock: S = 0, alpha_loc = 0, alpha_V
    only decays, alpha/(1 + r) exactly."""
    sim, p = rest_lattice, rest_lattice.particles
    dt = 1e-3
    set_dt(sim, dt)
    p.alpha_V[:] = 0.5
    p.div_v[:] = div_v
    p.div_v_prev[:] = div_v_prev
    sim.hydro.gradient(sim.tree, sim.all_active)
    r = 0.05 * dt * p.c / (sim.kernel.gamma * p.h)
    np.testing.assert_allclose(p.alpha_V, 0.5 / (1.0 + r), rtol=1e-13)
    np.testing.assert_allclose(p.div_v_dt, (div_v - div_v_prev) / dt, rtol=1e-13)


def test_zero_step_gives_no_source(rest_lattice):
    """Dt = 0 (bin 0, the start-up step): Ddiv = 0 even for a strongly converging flow, so
    alpha_V and alpha_D are unchanged (r = 0, forward step of length 0)."""
    sim, p = rest_lattice, rest_lattice.particles
    p.time_bin[:] = 0
    p.alpha_V[:] = 0.3
    p.div_v[:] = -5.0
    p.div_v_prev[:] = 0.0
    sim.hydro.gradient(sim.tree, sim.all_active)
    np.testing.assert_array_equal(p.div_v_dt, 0.0)
    np.testing.assert_array_equal(p.alpha_V, 0.3)
    np.testing.assert_array_equal(p.alpha_D, 0.5)


def test_diffusion_decay_at_rest(rest_lattice):
    """lap u = 0: forward Euler decay alpha_D <- alpha_D - (alpha_D - alpha_D,min) vsig Dt / H with
    vsig = 2c; reaches alpha_D,min = 0 and never goes below it."""
    sim, p = rest_lattice, rest_lattice.particles
    H = sim.kernel.gamma * p.h
    dt = 0.2 * (H / (2.0 * p.c)).min()
    set_dt(sim, dt)
    expected = p.alpha_D.copy()
    for _ in range(5):
        sim.hydro.gradient(sim.tree, sim.all_active)
        expected = expected * (1.0 - 2.0 * p.c * dt / H)
        np.testing.assert_allclose(p.alpha_D, expected, rtol=1e-12)
    set_dt(sim, 10 * H.max() / p.c.min())         # overshooting step: clamped at the minimum
    sim.hydro.gradient(sim.tree, sim.all_active)
    np.testing.assert_array_equal(p.alpha_D, 0.0)


@pytest.mark.parametrize("limiter", [True, False])
def test_diffusion_limiter(tmp_path, limiter):
    """A particle with alpha_V = alpha_V,max makes alpha_D = 0 for itself and every gradient
    neighbour (cap alpha_D,max (1 - 2/2) = 0); elsewhere the cap is alpha_D,max (1 - 0.1/2).
    With SPH:diffusion_limiter = false the cap is alpha_D,max only."""
    sim = make_sim(tmp_path, lattice_ics(2, 16, u=1.0),
                   ["SPH:diffusion_alpha=0.5", f"SPH:diffusion_limiter={str(limiter).lower()}"])
    p = sim.particles
    set_dt(sim, 1e-6)
    j = 37
    p.alpha_V[j] = 2.0
    sim.hydro.gradient(sim.tree, sim.all_active)
    H = sim.kernel.gamma * p.h
    near = periodic_distance(p, j) < H
    assert near.sum() > 10
    np.testing.assert_array_equal(p.alpha_V_maxngb[near], 2.0)
    if limiter:
        np.testing.assert_array_equal(p.alpha_D[near], 0.0)
    else:
        assert np.all(p.alpha_D[near] > 0.49)
    assert np.all(p.alpha_D[~near] > 0.49) and np.all(p.alpha_D <= 1.0)


def test_diffusion_growth_capped_at_max(tmp_path):
    """A strong hot spot with beta_D = 100 and a long step drives alpha_D up on the cold side of the
    jump (lap u > 0) and down on the hot side (lap u < 0); alpha_D never exceeds alpha_D,max and
    reaches it (viscosity_alpha = 0, so the shock limiter's cap equals alpha_D,max)."""
    u = np.ones(256)
    u[100] = 100.0
    sim = make_sim(tmp_path, lattice_ics(2, 16, u=u),
                   ["SPH:diffusion_beta=100", "SPH:viscosity_alpha=0", "SPH:diffusion_alpha_max=0.7"])
    p = sim.particles
    set_dt(sim, 1e-2)
    hot = int(np.flatnonzero(p.ids == 101)[0])
    sim.hydro.gradient(sim.tree, sim.all_active)
    assert p.lap_u[hot] < 0 and p.alpha_D[hot] == 0.0
    assert p.alpha_D.max() == 0.7 and np.all(p.alpha_D >= 0.0)


# ------------------------------------------------------------------------------------------------
# Conduction alone (spec section 2.8)

def test_conduction_alone(tmp_path):
    """1D lattice at rest, uniform rho, u = 1 + 0.2 sin(8 pi x) (16 particles per wavelength), fixed
    alpha_D = 0.5 (beta_D = 0, alpha_D,min = alpha_D,max = diffusion_alpha) and no viscosity
    (viscosity_alpha = viscosity_alpha_min = 0, so the shock limiter's cap is alpha_D,max); u_full
    is stepped by forward Euler (Dt = H/c) with positions and velocities frozen. The total thermal
    energy sum m u is conserved to round-off (1e-13 relative at every one of 60 steps; measured
    ~1e-16), alpha_D stays exactly 0.5 (so alpha_D,ij = 0.5), and the amplitude of the sine decays
    monotonically (measured 0.196 -> 0.085)."""
    n, mode = 64, 4
    x = (np.arange(n) + 0.5) / n
    overrides = ["SPH:diffusion_beta=0", "SPH:diffusion_alpha=0.5", "SPH:diffusion_alpha_min=0.5",
                 "SPH:diffusion_alpha_max=0.5", "SPH:viscosity_alpha=0", "SPH:viscosity_alpha_min=0"]
    sim = make_sim(tmp_path, lattice_ics(1, n, u=1.0 + 0.2 * np.sin(2 * np.pi * mode * x)), overrides)
    p, act = sim.particles, sim.all_active
    p.v_full[:] = 0.0
    p.v[:] = 0.0
    p.u_full[:] = p.u
    dt = (sim.kernel.gamma * p.h / p.c).min()
    set_dt(sim, dt)
    E0 = (p.m * p.u_full).sum()
    amp = []
    for _ in range(60):
        sim.hydro.gradient(sim.tree, act)
        np.testing.assert_array_equal(p.alpha_D, 0.5)
        sim.hydro.force(sim.tree, act)
        p.u_full[:] += dt * p.du_dt
        sim.hydro.reset_predicted(act)
        assert abs((p.m * p.u_full).sum() - E0) / E0 < 1e-13
        amp.append(2.0 * np.mean((p.u - p.u.mean()) * np.sin(2 * np.pi * mode * p.x[:, 0])))
    amp = np.array(amp)
    assert np.all(np.diff(amp) < 0)
    assert amp[-1] < 0.6 * amp[0]


# ------------------------------------------------------------------------------------------------
# Feedback reset and no-neighbour fallback (spec section 2.6)

def test_feedback_reset(rest_lattice):
    """feedback_reset sets u_full = u = u_new, P, c from it, vsig >= 2c, alpha_V = 2, alpha_D = 0."""
    p = rest_lattice.particles
    i = 5
    rest_lattice.hydro.feedback_reset([i], 150.0)
    assert p.u[i] == p.u_full[i] == 150.0
    assert p.P[i] == pytest.approx((GAMMA - 1) * p.rho[i] * 150.0, rel=1e-15)
    assert p.c[i] == pytest.approx(np.sqrt(GAMMA * p.P[i] / p.rho[i]), rel=1e-15)
    assert p.vsig[i] >= 2.0 * p.c[i]
    assert p.alpha_V[i] == 2.0 and p.alpha_D[i] == 0.0
    with pytest.raises(IndexError):
        rest_lattice.hydro.feedback_reset([p.n], 1.0)


def test_feedback_alpha_above_max_warns(tmp_path):
    """viscosity_alpha_max below the feedback reset value 2 makes the limiter's cap negative next to
    heated particles (as in SWIFT); the scheme warns when it is bound."""
    with pytest.warns(RuntimeWarning, match="viscosity_alpha_max"):
        Simulation(scene_for(["SPH:viscosity_alpha_max=1.5"]), tmp_path, overwrite=True,
                   progress=False, ics=lattice_ics(1, 32))


def test_no_neighbours_fallback(tmp_path):
    """Two particles far apart in an open box with a small h_max: the h iteration reaches h_max
    without neighbours; rho = m W(0, h), derivatives 0, then reset_gradient gives vsig = 2c,
    lap_u = 0, and the force is zero."""
    x = np.array([[0.1, 0.0, 0.0], [0.9, 0.0, 0.0]])
    ics = InitialConditions(x=x, v=np.zeros((2, 3)), m=np.ones(2), u=np.ones(2), h=np.full(2, 0.01),
                            ids=np.array([1, 2]), box_size=np.ones(3),
                            periodic=np.zeros(3, dtype=bool), dim=1)
    sim = make_sim(tmp_path, ics, ["SPH:h_max=0.05"])
    p = sim.particles
    np.testing.assert_array_equal(p.h, 0.05)
    np.testing.assert_array_equal(p.drho_dh, 0.0)
    np.testing.assert_allclose(p.rho, sim.kernel.w_root / 0.05, rtol=1e-14)
    np.testing.assert_allclose(p.vsig, 2.0 * p.c, rtol=1e-15)
    np.testing.assert_array_equal(p.lap_u, 0.0)
    np.testing.assert_array_equal(p.a_hydro, 0.0)


# ------------------------------------------------------------------------------------------------
# Sod shock tube 1D (configs/sod_shock_1d.yml: quartic spline, eta 1.2348, CFL 0.1, t = 0.2).
# The convergence, blip and energy checks use global steps (TimeIntegration:global_timestep, as the
# spec's energy check asks), so that they measure the scheme and not the core's bin assignment;
# test_sod_individual_steps runs the default integrator (individual steps + limiter) once.

GLOBAL_STEPS = "TimeIntegration:global_timestep=true"


def run_sod(tmp_path, scheme, resolution, global_steps=True):
    overrides = [f"InitialConditions:resolution={resolution}"] + ([GLOBAL_STEPS] if global_steps else [])
    sim = Simulation(scene_for(overrides, scheme), tmp_path, overwrite=True, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = sim.run()
    p = sim.particles
    fields = dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h)
    E = (p.m * (0.5 * (p.v ** 2).sum(axis=1) + p.u)).sum()
    return error_metrics(fields, summary["time"], GAMMA, dim=1), E, sim


@pytest.fixture(scope="module")
def sod(tmp_path_factory):
    out = {}
    for scheme, resolutions in (("sphenix", (400, 800, 1600)), ("traditional", (800, 1600))):
        for res in resolutions:
            out[scheme, res] = run_sod(tmp_path_factory.mktemp(f"{scheme}{res}"), scheme, res)
    return out


#: L1 (pooled wave windows) upper bounds with global steps: the measured SPHENIX values
#: (400: rho 0.0112, P 0.0133, v 0.0216, u 0.0308; 800: 0.0064, 0.0074, 0.0109, 0.0159;
#: 1600: 0.0036, 0.0041, 0.0067, 0.0088) plus ~10 percent. Runs are deterministic (no
#: thread-count dependence); the margin only absorbs round-off-level changes elsewhere.
#: (Traditional, same ICs: 400: 0.0091, 0.0118, 0.0175, 0.0239; 800: 0.0047, 0.0062, 0.0081,
#: 0.0122; 1600: 0.0024, 0.0032, 0.0051, 0.0066; SPHENIX's smaller initial alpha_V = 0.1 and its
#: diffusion make it somewhat worse in these windows, which is not a requirement either way.)
SOD_L1_MAX = {400: dict(rho=0.0123, P=0.0147, v=0.0238, u=0.0339),
              800: dict(rho=0.0071, P=0.0082, v=0.0120, u=0.0175),
              1600: dict(rho=0.0040, P=0.0045, v=0.0074, u=0.0097)}


def test_sod_l1_converges(sod):
    """SPHENIX Sod L1 errors against the exact solution are below the measured thresholds and
    shrink with resolution: each doubling (400 -> 800 -> 1600) reduces every L1 by a factor
    > 1.4 (measured 1.6-2.0, first order at the discontinuities)."""
    for res, bounds in SOD_L1_MAX.items():
        metrics = sod["sphenix", res][0]
        for q, bound in bounds.items():
            assert metrics[f"L1_{q}"] < bound, (res, q, metrics[f"L1_{q}"])
    for q in ("rho", "P", "v", "u"):
        l1 = [sod["sphenix", r][0][f"L1_{q}"] for r in (400, 800, 1600)]
        assert l1[0] > 1.4 * l1[1] > 1.4 * 1.4 * l1[2], (q, l1)


def test_sod_contact_blip_smaller_than_traditional(sod):
    """Conduction smooths u across the contact, so SPHENIX's pressure blip there (max |P - p*|/p*
    within 3h of the contact) is below Traditional's on the same ICs and shrinks with resolution,
    whereas Traditional's stays at 0.146. Measured SPHENIX 0.150 / 0.109 / 0.072 at 400 / 800 /
    1600. At 400 SPHENIX is not yet better (not asserted): the gas at the contact went through the
    start-up shock and still has alpha_V ~ 1 (it decays on H/(ell_V c) = 20 H/c), so the shock
    limiter keeps alpha_D ~ 0 there."""
    for res in (800, 1600):
        sphenix, trad = sod["sphenix", res][0]["contact_blip"], sod["traditional", res][0]["contact_blip"]
        assert sphenix < 0.85 * trad, (res, sphenix, trad)
    blips = [sod["sphenix", r][0]["contact_blip"] for r in (400, 800, 1600)]
    assert blips[0] > blips[1] > blips[2]


def test_sod_energy_conservation(sod):
    """Total energy sum m (v^2/2 + u) at t = 0.2 equals the initial one (gas at rest) within 5e-5
    relative (spec: < 1e-3 expected for KDK with global steps, CFL 0.1; measured -7.1e-6,
    -3.3e-6, -1.5e-6 at 400 / 800 / 1600, i.e. first order in dt; conduction conserves energy)."""
    for res in (400, 800, 1600):
        _, E, sim = sod["sphenix", res]
        E0 = (sim.ics.m * sim.ics.u).sum()
        assert abs(E - E0) / E0 < 5e-5, (res, E, E0)


def test_sod_viscosity_switch(sod):
    """In the run, alpha_V rises at the shock (> 0.9, measured 0.98 / 0.99) and, in the undisturbed
    gas ahead of it (1.45 < x < 1.55, div v = 0 so no source), decays from the initial 0.1 as
    prod 1/(1 + r_n) = exp(-ell_V c t / H) up to O(r^2) per step: checked to 1e-3 (measured 4e-4)."""
    from sphcore.problems.sod_shock import star_state
    for res in (400, 1600):
        sim = sod["sphenix", res][2]
        p = sim.particles
        x = p.x[:, 0]
        shock = np.abs(x - star_state(GAMMA, rho_R=0.125, t=0.2)["x_shock"]) < 0.02
        assert p.alpha_V[shock].max() > 0.9
        ahead = (x > 1.45) & (x < 1.55)
        expected = 0.1 * np.exp(-0.05 * p.c[ahead] * 0.2 / (sim.kernel.gamma * p.h[ahead]))
        np.testing.assert_allclose(p.alpha_V[ahead], expected, rtol=1e-3)


def test_sod_3d_l1(tmp_path):
    """3D Sod (configs/sod_shock_3d.yml: BCC lattices, quartic spline, individual time-steps) at
    resolution 16 against the exact solution: windowed L1 of rho, P, v below the measured SPHENIX
    values (0.0402, 0.0574, 0.0799) + 10 per cent (deterministic run), and rho within 10 per cent
    of traditional SPH's on the same ICs (measured 0.0455). Measured at resolution 32 (not run
    here, 60 s): SPHENIX 0.0272, 0.0321, 0.0453 (traditional 0.0266, 0.0327, 0.0441), a reduction
    by 1.5-1.8 per doubling, and a contact pressure L1 of 0.029 against traditional's 0.038."""
    out = {}
    for scheme in ("sphenix", "traditional"):
        scene = load_scene("configs/sod_shock_3d.yml", ["InitialConditions:resolution=16"], scheme=scheme,
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
        sim = Simulation(scene, tmp_path / scheme, overwrite=True, progress=False)
        summary = sim.run()
        p = sim.particles
        out[scheme] = error_metrics(dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h), summary["time"],
                                    GAMMA, dim=3)
    for q, measured in (("rho", 0.0402), ("P", 0.0574), ("v", 0.0799)):
        assert out["sphenix"][f"L1_{q}"] < 1.1 * measured, (q, out["sphenix"][f"L1_{q}"])
    assert out["sphenix"]["L1_rho"] < 1.1 * out["traditional"]["L1_rho"]


def test_sod_individual_steps(sod, tmp_path):
    """The default integrator (individual steps, time-step limiter) at 800: the switches see each
    particle's own Dt and inactive neighbours' drifted values. L1 stays within 25 percent of the
    global-step run (measured rho 0.0065, P 0.0075, v 0.0131, u 0.0168: +1 to +21 percent), the
    contact blip stays below 0.85 x Traditional's (measured 0.109), energy within 5e-4 (measured
    +6.9e-5, the same for Traditional: a property of the integrator)."""
    metrics, E, sim = run_sod(tmp_path, "sphenix", 800, global_steps=False)
    ref = sod["sphenix", 800][0]
    for q in ("rho", "P", "v", "u"):
        assert metrics[f"L1_{q}"] < 1.25 * ref[f"L1_{q}"], (q, metrics[f"L1_{q}"], ref[f"L1_{q}"])
    assert metrics["contact_blip"] < 0.85 * sod["traditional", 800][0]["contact_blip"]
    E0 = (sim.ics.m * sim.ics.u).sum()
    assert abs(E - E0) / E0 < 5e-4


# ---------------------------------------------------------------------------------------------
# Sedov 3D: the similarity solution, energy, and the diffusion limiter in the shock

@pytest.fixture(scope="module")
def sedov_sphenix(tmp_path_factory):
    """configs/sedov_3d_sphenix.yml at resolution 24 (3456 particles) with the limiter on and off."""
    from sphcore.problems import sedov_blast
    from sphcore.run_files import compute_statistics

    out = {}
    for name, over in (("limiter", []), ("no_limiter", ["SPH:diffusion_limiter=0"])):
        scene = load_scene("configs/sedov_3d_sphenix.yml", ["InitialConditions:resolution=24", *over],
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
        sim = Simulation(scene, tmp_path_factory.mktemp(name), progress=False)
        summary = sim.run()
        p = sim.particles
        m = sedov_blast.error_metrics(dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h), summary["time"], dim=3)
        r = np.linalg.norm(p.x - 0.5, axis=1)
        shell = (r > m["r_shock"] - 2 * m["h_shell"]) & (r < m["r_shock"] + m["h_shell"])
        s = compute_statistics(p)
        out[name] = dict(metrics=m, alpha_D=p.alpha_D[shell].copy(), alpha_V=p.alpha_V[shell].copy(),
                         energy=s["E_kin"] + s["E_int"])
    return out


def test_sedov_shock_radius_shell_density_and_energy(sedov_sphenix):
    """The shock sits at the similarity radius r_s(0.05) = 0.3475 within 1.5 h of the shell (the
    spec's criterion; the density peak of a 24^3 lattice is smeared over ~2 h), the shell density
    L1 is below 0.45 (measured 0.39 at 32^3, the spec's 0.2 < r < 0.45 window) and the total energy
    is conserved to 1e-3 (measured 7e-4 at 32^3 with individual steps and the limiter)."""
    m = sedov_sphenix["limiter"]["metrics"]
    assert abs(m["r_shock"] - m["r_shock_exact"]) < 1.5 * m["h_shell"]
    assert m["L1_rho"] < 0.45
    assert abs(sedov_sphenix["limiter"]["energy"] - 1.0) < 1e-3


def test_diffusion_limiter_keeps_alpha_D_off_in_the_shock(sedov_sphenix):
    """In the shocked shell alpha_V is near alpha_V,max = 2, so the limiter caps alpha_D at
    alpha_D,max (1 - alpha_V/2) ~ 0 (measured mean 4e-6); with the limiter off the same shell
    conducts (measured mean 0.66)."""
    on, off = sedov_sphenix["limiter"], sedov_sphenix["no_limiter"]
    assert on["alpha_V"].mean() > 1.5
    assert on["alpha_D"].mean() < 1e-3
    assert off["alpha_D"].mean() > 0.3
