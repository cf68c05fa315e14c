"""Feedback event: physical constants of the set-up, generator, the scene's unit/floor/heating
consistency, energy-budget metrics, plot, and short runs of the injection (Feedback effect route)."""
import warnings

import astropy.constants as const
import astropy.units as au
import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import ProblemParameterError, feedback_event as fe, get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

GAMMA = 5.0 / 3.0
SCENE = "configs/feedback_event_3d.yml"


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


def make_sim(tmp_path, *overrides, scheme="sphenix", resolution=16):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene(SCENE, [f"InitialConditions:resolution={resolution}", *overrides],
                           scheme=scheme, scheme_lookup=get_scheme, problem_lookup=get_problem)
    return Simulation(scene, tmp_path, overwrite=True, progress=False)


def test_constants_match_the_spec():
    """Reference values [C], to 4 figures: rho = 0.1 m_p cm^-3 =
    1.6726e-25 g cm^-3, u_bg = 7.893e11 erg/g (3187.5 K, mu 0.5), u(10^7.5 K) = 7.831e15 erg/g,
    E_inj = 1.557e55 erg; SWIFT's 32^3 glass of 1e6 M_sun particles fills L = 23.67 kpc with mean
    spacing 0.74 kpc (here the BCC default, 2 x 16^3, fills 14.91 kpc with the same spacing);
    time unit 977.8 Gyr, t_end = 1e-4 = 97.8 Myr; adiabatic Sedov radii 0.92, 2.32, 4.42, 5.78 kpc
    at 1, 10, 50, 97.8 Myr."""
    c = fe.constants()
    cgs_density = c["rho"] * fe.UNIT_MASS_CGS / fe.UNIT_LENGTH_CGS ** 3
    assert cgs_density == pytest.approx(1.6726e-25, rel=1e-4)
    to_cgs = fe.UNIT_VELOCITY_CGS ** 2
    assert c["u_bg"] * to_cgs == pytest.approx(7.893e11, rel=2e-4)
    assert c["u_hot"] * to_cgs == pytest.approx(7.831e15, rel=1e-4)
    assert c["E_inj"] / c["erg"] == pytest.approx(1.557e55, rel=1e-3)
    assert (32 ** 3 * c["m"] / c["rho"]) ** (1 / 3) / c["kpc"] == pytest.approx(23.67, rel=2e-4)
    assert (c["m"] / c["rho"]) ** (1 / 3) / c["kpc"] == pytest.approx(0.74, abs=5e-3)
    assert fe.box_side(32) / c["kpc"] == pytest.approx(14.91, rel=1e-3)
    assert 1.0 / c["myr"] / 1e3 == pytest.approx(977.8, rel=1e-4)
    assert fe.END_TIME / c["myr"] == pytest.approx(97.8, rel=1e-3)
    radii = [fe.sedov_radius(t * c["myr"]) / c["kpc"] for t in (1, 10, 50, 97.8)]
    np.testing.assert_allclose(radii, [0.92, 2.32, 4.42, 5.78], atol=6e-3)


@pytest.mark.parametrize("resolution,heat", [(16, False), (32, False), (16, True)])
def test_generator(resolution, heat):
    """BCC lattice of 2 (n/2)^3 equal masses of 1e6 M_sun at rest, all at 3187.5 K except, with
    heat_in_ics, particle 1 at 10^7.5 K; particle 1 sits exactly at the box centre; the mean density
    is the set-up's (round-off)."""
    ic = fe.generate(3, resolution=resolution, heat_in_ics=heat)
    ic.validate()
    c = fe.constants()
    n = 2 * (resolution // 2) ** 3
    assert ic.n == n and ic.ids[0] == fe.HOT_ID
    assert np.all(ic.m == ic.m[0])
    msun_g = float(au.Quantity(1e6 * const.M_sun).to_value(au.g))
    assert ic.m[0] == pytest.approx(msun_g / fe.UNIT_MASS_CGS, rel=1e-12)
    assert ic.m.sum() / np.prod(ic.box_size) == pytest.approx(c["rho"], rel=1e-12)
    np.testing.assert_allclose(ic.x[0], 0.5 * ic.box_size, rtol=1e-14)
    T = fe.temperature(ic.u)
    np.testing.assert_allclose(T[1:], 3187.5, rtol=1e-12)
    assert T[0] == pytest.approx(10 ** 7.5 if heat else 3187.5, rel=1e-12)
    assert np.all(ic.v == 0)


def test_generator_rejects_odd_resolution():
    with pytest.raises(ProblemParameterError):
        fe.generate(3, resolution=17)


def test_scene_is_consistent_with_the_generator(tmp_path):
    """The scene's units are the module's; its Cooling floor (3187.5 K with X = 1, fully ionised)
    is exactly u_bg, so the background does not cool; its Feedback heats particle 1 by
    delta u = u(10^7.5 K) - u_bg (delta_T given to 9 figures: 1e-9); the lambda model's cooling
    time of the heated particle, u rho/(n_H^2 Lambda) with n_H = rho/m_p = 0.1, is 41.5 Myr (the
    spec's 85 Myr is for n_H = 0.07, i.e. X = 0.7: ratio (0.1/0.07)^2 = 2.04)."""
    sim = make_sim(tmp_path)
    c = fe.constants()
    assert sim.units == fe.UNITS
    cooling = next(e for e in sim.effects if e.section == "Cooling")
    feedback = next(e for e in sim.effects if e.section == "Feedback")
    assert cooling.u_floor == pytest.approx(c["u_bg"], rel=1e-14)
    assert feedback.delta_u == pytest.approx(c["delta_u"], rel=1e-9)
    assert feedback.targets(sim).tolist() == [fe.HOT_ID]
    t_cool = c["u_hot"] / -cooling.rate(np.array([c["u_hot"]]), np.array([c["rho"]]))[0] / c["myr"]
    assert t_cool == pytest.approx(41.5, rel=2e-3)
    assert t_cool * (0.1 / 0.07) ** 2 == pytest.approx(85, rel=0.02)


def test_metrics_on_the_initial_state():
    """On the ICs: no kinetic or excess energy; with the hot particle E_th_excess = 1 and all of it
    hot; E_rad closes the budget; one particle put at 10^6 K is 1e6 M_sun of leakage."""
    ic = fe.generate(3, resolution=16, heat_in_ics=True)
    fields = dict(x=ic.x, v=ic.v, u=ic.u, rho=np.full(ic.n, fe.constants()["rho"]))
    m = fe.error_metrics(fields, 0.0, GAMMA)
    assert m["E_kin"] == 0 and m["E_th_excess"] == pytest.approx(1.0, rel=1e-12)
    assert m["hot_fraction"] == pytest.approx(1.0, rel=1e-12)
    assert m["leak_number"] == 0 and np.isnan(m["radiated_fraction"])
    c = fe.constants()
    u = ic.u.copy()
    u[0] = c["u_bg"] + 0.5 * c["delta_u"]                       # half the energy radiated ...
    u[1] = 1e6 * c["u_per_K"]                                   # ... one particle at 10^6 K
    m = fe.error_metrics(dict(fields, u=u), 1e-6, GAMMA, E_rad=0.5 * c["E_inj"])
    extra = (u[1] - c["u_bg"]) * c["m"] / c["E_inj"]
    assert m["energy_budget_error"] == pytest.approx(extra, rel=1e-9)
    assert m["leak_number"] == 1 and m["leak_mass"] == pytest.approx(1e6)


def test_plot_writes_png(tmp_path):
    ic = fe.generate(3, resolution=16, heat_in_ics=True)
    path = tmp_path / "feedback.png"
    fe.plot(dict(x=ic.x, v=ic.v, u=ic.u, rho=np.full(ic.n, fe.constants()["rho"])), 1e-6, path, GAMMA,
            title="sphenix")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_feedback_at_time_begin_fires_without_help(tmp_path):
    """The scene's event at time_first = 0 should heat particle 1 at start-up."""
    sim = make_sim(tmp_path, "TimeIntegration:time_end=1e-6", "Snapshots:delta_time=1e-6",
                   "TimeIntegration:dt_max=1e-6")
    sim.run()
    feedback = next(e for e in sim.effects if e.section == "Feedback")
    assert len(feedback.events) == 1


@pytest.mark.parametrize("scheme", ["sphenix", "traditional"])
def test_injection_through_the_feedback_effect(tmp_path, scheme):
    """Density-energy schemes change one u: the energy added at t = 0 by the scene's Feedback
    section equals the request (u(10^7.5 K) - u_bg) m to 1e-6 (measured 5e-11, the 9-figure
    delta_T). The synchronisation and limiter put the heated particle on a short step with every
    neighbour (r < 2 h) at most 2 bins above it (measured hot bin 47,
    neighbours 49, background 52), i.e. the ~100x shorter step of the 10^4x hotter particle."""
    sim = make_sim(tmp_path, scheme=scheme)
    p = sim.particles
    before = dict(zip(p.ids.tolist(), p.u.tolist()))
    sim.initialise()
    u_before = np.array([before[i] for i in p.ids.tolist()])
    assert fe.injection_accuracy(u_before, p.u, p.m) == pytest.approx(1.0, abs=1e-6)
    feedback = next(e for e in sim.effects if e.section == "Feedback")
    assert feedback.injected == pytest.approx(fe.constants()["E_inj"], rel=1e-6)
    hot = int(np.flatnonzero(p.ids == fe.HOT_ID)[0])
    d = p.x - p.x[hot]
    d -= p.box_size * np.round(d / p.box_size)
    near = (np.linalg.norm(d, axis=1) < 2 * p.h[hot]) & (np.arange(p.n) != hot)
    assert near.sum() > 10
    assert np.all(p.time_bin[near] <= p.time_bin[hot] + 2)
    assert p.time_bin.max() - p.time_bin[hot] >= 4


def _budget_run(tmp_path, t_myr, *overrides):
    c = fe.constants()
    t_end = t_myr * c["myr"]
    sim = make_sim(tmp_path, f"TimeIntegration:time_end={t_end}", f"Snapshots:delta_time={t_end}",
                   f"TimeIntegration:dt_max={min(t_end, 1e-5)}", f"Statistics:delta_time={t_end / 10}",
                   *overrides)
    summary = sim.run()
    p = sim.particles
    m = fe.error_metrics(dict(x=p.x, v=p.v, u=p.u, rho=p.rho), summary["time"], GAMMA,
                         E_rad=sim.statistics()["E_rad"])
    return sim, m


def test_energy_budget_early_and_statistics_file(tmp_path):
    """SPHENIX with cooling to 2 Myr (~1 s): E_kin + (E_th - E_th,bg) + E_rad = E_inj to 2 per cent
    (measured +0.9 per cent: what the individual time-steps create in the first steps of the 10^4x
    hotter particle, tests/sphcore/test_energy_budget.py; the floors add nothing here), about 6 per
    cent radiated (measured 0.059) and the rest split into kinetic (0.17) and thermal (0.78).
    statistics.txt gives the same budget as sim.statistics() at the end."""
    sim, m = _budget_run(tmp_path, 2.0)
    assert abs(m["energy_budget_error"]) < 0.02
    assert 0.03 < m["radiated_fraction"] < 0.08
    assert 0.1 < m["E_kin"] < 0.25 and 0.7 < m["E_th_excess"] < 0.85
    b = fe.energy_budget(tmp_path / "statistics.txt")
    assert b["E_rad"][-1] == pytest.approx(m["radiated_fraction"], rel=1e-5)
    assert b["E_kin"][-1] == pytest.approx(m["E_kin"], rel=1e-5)
    assert b["E_th_excess"][0] == pytest.approx(1.0, rel=1e-5)     # t = 0, after the injection


def test_energy_budget_closes_at_10_myr(tmp_path):
    """SPHENIX with cooling to 10 Myr: the budget closes to 3 per cent (measured +1.4 per cent, all
    of it created by the individual time-steps in the first Myr; E_floor is 0 to 1e-11 of E_inj
    here, the floor's clamps all undo cooling and are netted in E_rad)."""
    _, m = _budget_run(tmp_path, 10.0)
    assert abs(m["energy_budget_error"]) < 0.03
