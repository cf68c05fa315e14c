"""Physics effects: cooling against the analytic u(t), the feedback injection's energy, a cold ring
orbiting an external point mass, and effects that are absent costing nothing."""
import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.effects.cooling import Cooling
from sphcore.initial_conditions import InitialConditions
from sphcore.problems import get_problem, lattices
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation
from sphcore.units import UnitSystem, mean_molecular_weight

BASE = "configs/sod_shock_3d.yml"      # units cgs, CFL 0.1; ICs are given directly below


def uniform_box(n_side=8, u0=1.0):
    """Periodic unit box, BCC lattice, rho = 1, at rest, uniform u: no hydro force acts."""
    x = lattices.bcc(np.array([n_side] * 3), np.zeros(3), np.ones(3))
    n = len(x)
    return InitialConditions(x=x, v=np.zeros((n, 3)), m=np.full(n, 1.0 / n), u=np.full(n, u0),
                             h=np.full(n, 1.2348 * n ** (-1 / 3)), ids=np.arange(1, n + 1, dtype=np.int64),
                             box_size=np.ones(3), periodic=np.ones(3, dtype=bool), dim=3, source="uniform box")


def make(tmp_path, ics, *overrides, t_end=1.0):
    scene = load_scene(BASE, [f"TimeIntegration:time_end={t_end}", "TimeIntegration:dt_max=0.05",
                              f"Snapshots:delta_time={t_end}", f"Statistics:delta_time={t_end / 10}", *overrides],
                       scheme_lookup=get_scheme, problem_lookup=get_problem)
    return Simulation(scene, tmp_path, progress=False, ics=ics)


def temperature_of(u_int, sph_defaults=(0.752, 1e4), gamma=5 / 3):
    X, T_ion = sph_defaults
    return float(UnitSystem.cgs().internal_energy_to_temperature(u_int, mean_molecular_weight(0.0, X, T_ion), gamma))


def test_constant_cooling_follows_analytic_u_and_stops_at_the_floor(tmp_path):
    """du/dt = -rate in a box at rest: KDK integrates a constant rate exactly, so u(t) = u0 - rate t
    to round-off (1e-10) until the floor; the per-step rate limiter then lands u exactly on the floor
    (never below, never negative); E_rad equals the energy the gas lost by the statistics' time,
    sum m (u0 - u) with the predicted u (the kicks run half a step ahead of it, and E_rad refers
    to the current time), to 1e-10; nothing is added by floors (E_floor = 0: the limiter lands
    the kicks on the floor)."""
    u0, rate, u_floor = 1.0, 1.0, 0.25
    sim = make(tmp_path, uniform_box(u0=u0), "Cooling:model=constant", f"Cooling:cooling_rate={rate}",
               f"Cooling:minimal_temperature={temperature_of(u_floor)}")
    sim.initialise()
    p = sim.particles
    while sim.ti_current < 2 ** 57:
        sim.advance()
        t = sim.timeline.time(sim.ti_current)
        expected = max(u0 - rate * t, u_floor)
        assert np.all(p.u >= u_floor * (1 - 1e-12))
        np.testing.assert_allclose(p.u, expected, rtol=1e-10)
        stats = sim.statistics()
        assert stats["E_rad"] == pytest.approx(np.sum(p.m * (u0 - p.u)), rel=1e-10, abs=1e-14)
        assert stats["E_floor"] == pytest.approx(0.0, abs=1e-14)
    assert np.allclose(p.u, u_floor, rtol=1e-12)


def test_cooling_time_step_limit(tmp_path):
    """The cooling time-step is timestep_factor * u / |du/dt| (SWIFT's criterion): with factor 0.01,
    u = 1 and rate 1 the first step is at most 0.01."""
    sim = make(tmp_path, uniform_box(), "Cooling:cooling_rate=1.0", "Cooling:timestep_factor=0.01",
               f"Cooling:minimal_temperature={temperature_of(0.25)}")
    sim.initialise()
    dt, _ = sim.advance()
    assert 0.005 < dt <= 0.01 * (1 + 1e-12)


def test_feedback_injects_the_requested_energy(tmp_path):
    """A Feedback event heating the 4 particles nearest the box centre by delta_T = 10^7.5 K
    raises their energy by exactly N m k_B delta_T / ((gamma-1) mu m_p) (ionised mu, astropy
    constants) to 1e-6 relative at injection, and the run records that energy."""
    sim = make(tmp_path, uniform_box(), "Feedback:delta_T=3.16227766e7", "Feedback:time_first=0.01",
               "TimeIntegration:dt_min=1e-14",
               "Feedback:number_of_particles=4", "Feedback:position_x=0.5", "Feedback:position_y=0.5",
               "Feedback:position_z=0.5")
    sim.initialise()
    p = sim.particles
    fb = sim.effects[0]
    u_before = dict(zip(p.ids.tolist(), p.u.tolist()))
    while not fb.events:
        sim.advance()
    ids = np.array(fb.events[0]["ids"])
    idx = np.flatnonzero(np.isin(p.ids, ids))
    gained = float(np.sum(p.m[idx] * (p.u[idx] - np.array([u_before[i] for i in p.ids[idx]]))))
    mu = 4.0 / (8.0 - 5.0 * (1.0 - 0.752))
    du = (const.k_B * 3.16227766e7 * u.K / ((5 / 3 - 1) * mu * const.m_p)).to_value(u.cm ** 2 / u.s ** 2)
    requested = 4 * p.m[0] * du
    assert len(ids) == 4
    assert gained == pytest.approx(requested, rel=1e-6)
    assert fb.injected == pytest.approx(requested, rel=1e-6)


def test_cold_ring_keeps_its_radius_around_a_point_mass(tmp_path):
    """200 cold particles (u = 1e-10) on a circle of radius 1 with circular velocity sqrt(GM/r) = 1
    about a point mass (M = 1/G in cgs units), open boundaries: after one orbit (t = 2 pi) every
    radius is within 1% of 1 (KDK with the potential's step limit 0.03 sqrt(r/a) keeps the orbit
    to ~1e-4; pressure forces are ~1e-10 of gravity)."""
    n = 200
    phi = 2 * np.pi * (np.arange(n) + 0.5) / n
    x = np.zeros((n, 3))
    x[:, 0], x[:, 1] = 2 + np.cos(phi), 2 + np.sin(phi)
    v = np.zeros((n, 3))
    v[:, 0], v[:, 1] = -np.sin(phi), np.cos(phi)
    ics = InitialConditions(x=x, v=v, m=np.full(n, 1e-6), u=np.full(n, 1e-10), h=np.full(n, 0.1),
                            ids=np.arange(1, n + 1, dtype=np.int64), box_size=np.full(3, 4.0),
                            periodic=np.zeros(3, dtype=bool), dim=3, source="ring")
    G = const.G.cgs.value
    sim = make(tmp_path, ics, "ExternalPotential:type=point_mass", f"ExternalPotential:mass={1 / G}",
               "ExternalPotential:position_x=2", "ExternalPotential:position_y=2", "ExternalPotential:position_z=0",
               "TimeIntegration:dt_min=1e-9", "InitialConditions:periodic=0", t_end=2 * np.pi)
    sim.run()
    r = np.hypot(sim.particles.x[:, 0] - 2, sim.particles.x[:, 1] - 2)
    assert np.all(np.abs(r - 1) < 0.01)
    e = sim.statistics()
    assert e["E_pot"] == pytest.approx(-n * 1e-6, rel=0.01)


def test_absent_effects_cost_nothing(tmp_path, monkeypatch):
    """A scene without Cooling/Feedback/ExternalPotential declares none of their fields and never
    calls their code (the hooks are booby-trapped for the run)."""
    def trap(*args, **kwargs):
        raise AssertionError("an absent effect was called")
    for name in ("after_force", "timestep", "on_kick", "statistics", "__init__"):
        monkeypatch.setattr(Cooling, name, trap)
    sim = make(tmp_path, uniform_box(), t_end=0.05)
    sim.run()
    assert sim.effects == []
    assert not sim.particles.has("du_dt_cool")


def test_present_effect_allocates_and_counts(tmp_path):
    """With a Cooling section the cooling field exists and its hooks run every step."""
    sim = make(tmp_path, uniform_box(), "Cooling:cooling_rate=0.1",
               f"Cooling:minimal_temperature={temperature_of(0.25)}", t_end=0.05)
    summary = sim.run()
    assert sim.particles.has("du_dt_cool")
    assert sim.effects[0].calls >= 2 * summary["steps"]
