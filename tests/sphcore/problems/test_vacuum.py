"""Expansion into vacuum (sphcore.problems.vacuum): the exact solution's own identities, the
generator, and every scheme's gas front against the exact flow along the particles.

Tolerances come from the kernel: SPH smooths the initial edge over one kernel support
H0 = gamma_K h0 of the initial smoothing length, so the front layer's position may differ from the
exact Lagrangian one by up to H0, and its velocity by up to what the exact fan's velocity changes
over the kernel's full width 2 H0 (the fan's velocity gradient is 2/((gamma+1) t)).
"""
import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import ProblemParameterError, get_problem, vacuum
from sphcore.scheme import get_scheme, registry
from sphcore.simulation import Simulation

SCHEMES = sorted(registry())
GAMMA = 5.0 / 3.0


#: The glass scenes relax their tiny glasses once per module.
pytestmark = pytest.mark.usefixtures("module_glass_cache")


def test_exact_solution_conserves_mass_and_follows_its_particles():
    """At t = 0.1 the exact profile still holds the slab's mass rho0 * 0.5 (trapezoid sum on 2e6
    points, 1e-6 relative: the profile is continuous, with a (x_f - x)^3 foot at the fronts); the
    mass beyond lagrangian_position(s) equals rho0 s for elements inside the fan (1e-4 relative to
    the fan's mass, the same quadrature); the front moves at 2 c0/(gamma - 1) = 3 c0 and the
    element at s = 0 rides on it; the velocity there is the front's and 0 behind the head."""
    t = 0.1
    c0 = vacuum.sound_speed(GAMMA)
    x = np.linspace(0.0, vacuum.SIDE, 2_000_001)
    ex = vacuum.exact_solution(x, t, GAMMA)
    assert np.trapezoid(ex["rho"], x) == pytest.approx(vacuum.RHO0 * vacuum.WIDTH, rel=1e-6)
    assert vacuum.front_speed(GAMMA) == pytest.approx(3.0 * c0, rel=1e-15)
    edge = vacuum.EDGES[1]
    for s in (0.001, 0.01, 0.05, 0.12):
        X = float(vacuum.lagrangian_position(s, t, GAMMA))
        beyond = x >= edge + X
        assert np.trapezoid(ex["rho"][beyond], x[beyond]) == pytest.approx(vacuum.RHO0 * s, abs=1e-4 * c0 * t)
    assert float(vacuum.lagrangian_position(0.0, t, GAMMA)) == pytest.approx(3.0 * c0 * t, rel=1e-14)
    assert float(vacuum.lagrangian_position(0.2, t, GAMMA)) == -0.2     # behind the head: at rest
    v = vacuum.exact_solution(np.array([edge + 3 * c0 * t, edge - c0 * t - 1e-9, 0.3]), t, GAMMA)["v"]
    assert v[0] == pytest.approx(3 * c0) and v[1] == 0.0 and v[2] == pytest.approx(-3 * c0)


@pytest.mark.parametrize("dim,layout,count", [(1, "cubic", 16), (2, "glass", 32 * 32 // 2 // 2),
                                              (2, "cubic", 256), (3, "cubic", 16 ** 3)])
def test_generator_fills_the_slab_at_unit_density(dim, layout, count):
    """N particles of equal mass rho0 V / N inside |x - 1| < 0.25 at rest with u = P0/((gamma-1)
    rho0) (resolution 32: 16 points across the slab, 32 for the glass tiles)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)      # the lattice's stalling front
        ic = vacuum.generate(dim, GAMMA, resolution=32, layout=layout)
    assert ic.n == count
    assert np.all(np.abs(ic.x[:, 0] - vacuum.CENTRE) < 0.5 * vacuum.WIDTH)
    assert ic.m.sum() == pytest.approx(vacuum.RHO0 * vacuum.WIDTH ** dim, rel=1e-12)
    assert np.all(ic.u == pytest.approx(vacuum.P0 / (GAMMA - 1.0)))
    assert np.all(ic.v == 0.0)


@pytest.mark.parametrize("dim,params,message", [
    (3, {"layout": "bcc"}, "not one of \\['cubic', 'glass'\\]"),
    (1, {"layout": "glass"}, "'glass' does not exist in 1D"),
    (2, {"resolution": 48}, "needs a multiple of 32, got 48"),
])
def test_generator_refuses_bad_options(dim, params, message):
    with pytest.raises(ProblemParameterError, match=message):
        vacuum.generate(dim, GAMMA, **params)


def run(dim, scheme, resolution, layout, tmp_path):
    """The scene configs/vacuum_<dim>d.yml to t = 0.1; returns (simulation, kernel support H0)."""
    cfg = load_scene(f"configs/vacuum_{dim}d.yml",
                     [f"InitialConditions:resolution={resolution}", f"InitialConditions:layout={layout}",
                      "Snapshots:delta_time=1", "Statistics:delta_time=0.1"], scheme,
                     scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(cfg, tmp_path, progress=False)
    H0 = sim.kernel.gamma * float(sim.ics.h[0])
    sim.run()
    return sim, H0


def front_errors(sim, resolution, layout):
    """The vacuum problem's metrics at the end of the run, and the largest amount by which any
    particle trails the exact position of the fluid element that started one kernel support
    further inside (its initial position from the initial conditions, by id)."""
    p = sim.particles
    t = sim.timeline.time(sim.ti_current)
    fields = dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h, m=p.m)
    metrics = vacuum.error_metrics(fields, t, sim.gamma, dim=p.dim, resolution=resolution, layout=layout)
    x0 = sim.ics.x[np.argsort(sim.ics.ids), 0][np.searchsorted(np.sort(sim.ics.ids), p.ids)]
    right = x0 >= vacuum.CENTRE
    s0 = np.where(right, vacuum.EDGES[1] - x0, x0 - vacuum.EDGES[0])
    out = np.where(right, p.x[:, 0] - vacuum.EDGES[1], vacuum.EDGES[0] - p.x[:, 0])
    H0 = sim.kernel.gamma * float(sim.ics.h[0])
    trailing = float(np.max(vacuum.lagrangian_position(s0 + H0, t, sim.gamma) - out))
    return metrics, trailing, t


def check_front(sim, H0, resolution, layout):
    metrics, trailing, t = front_errors(sim, resolution, layout)
    v_tolerance = 2.0 / (sim.gamma + 1.0) * 2.0 * H0 / t
    assert abs(metrics["front_lag"]) <= H0, metrics
    assert abs(metrics["front_velocity_error"]) <= v_tolerance, metrics
    assert trailing <= 0.0, trailing
    return metrics


@pytest.mark.parametrize("scheme", SCHEMES)
def test_1d_front_follows_the_exact_expansion(scheme, tmp_path):
    """1D, 200 particles: the outermost particle within H0 = 0.006 of its exact Lagrangian position
    (measured 0.0017-0.0047 ahead) and within 2/(gamma+1) 2 H0 / t = 0.09 of its exact velocity
    (measured 0.01-0.04 fast, of 2.66); no particle behind the element one support inside it;
    L1 of density below 1 per cent of rho0 (measured 0.4 per cent). The offset of the front does not
    shrink with resolution (0.0045-0.0053 ahead from 200 to 1600 particles: a 13 per cent shift of
    the front particle's mass coordinate m/2, to which the exact position X ~ m^(1/4) is singularly
    sensitive), so this H0 criterion holds up to about 240 particles across the slab."""
    sim, H0 = run(1, scheme, 400, "cubic", tmp_path)
    metrics = check_front(sim, H0, 400, "cubic")
    assert metrics["L1_rho"] < 0.01


@pytest.mark.parametrize("scheme", SCHEMES)
def test_2d_glass_front_follows_the_exact_expansion(scheme, tmp_path):
    """2D glass, 64 x 64 particles in the slab: the front layer within H0 = 0.019 of its exact
    Lagrangian position (measured 0.0073-0.0077 ahead), its velocity within 0.29 of the exact 2.26
    (measured 0.08 fast), no particle behind the element one support inside it, L1 of density below
    2 per cent of rho0 (measured 0.8 per cent)."""
    sim, H0 = run(2, scheme, 128, "glass", tmp_path)
    metrics = check_front(sim, H0, 128, "glass")
    assert metrics["L1_rho"] < 0.02


def test_2d_lattice_front_stalls(tmp_path):
    """The same slab on a square lattice (traditional SPH; every scheme alike): the planar layers part
    by more than a kernel support, each keeps rho ~ 0.4 rho0 from its own particles at h = 0.0154
    (2 spacings), and they coast. The front layer ends 0.041 (> H0 = 0.019) behind its exact
    position at 1.47 instead of 2.26: the reason the problem's 2D and 3D default is a glass, and
    the generator warns."""
    with pytest.warns(RuntimeWarning, match="the front stalls"):
        sim, H0 = run(2, "traditional", 128, "cubic", tmp_path)
    metrics, _, t = front_errors(sim, 128, "cubic")
    assert metrics["front_lag"] > 2.0 * H0
    assert metrics["front_velocity_error"] > 2.0 / (sim.gamma + 1.0) * 2.0 * H0 / t
    assert metrics["h_max"] < 2.1 * vacuum.WIDTH / 64


@pytest.mark.slow
@pytest.mark.parametrize("scheme", SCHEMES)
def test_3d_glass_front_follows_the_exact_expansion(scheme, tmp_path):
    """3D glass, 16^3 particles in the slab: the front layer within H0 = 0.078 of its exact position
    (measured 0.008 ahead, SPHENIX), its velocity within 1.2 of the exact 1.59 (measured 0.014),
    no particle behind the element one support inside it."""
    sim, H0 = run(3, scheme, 32, "glass", tmp_path)
    check_front(sim, H0, 32, "glass")
