"""Cooling under multiple time-steps: generator variants, the static kernel reference of part 1
(against the spec's numbers), the schemes' neighbour pressures on the static lattice, the part-2
diagnostics and a short part-2 run."""
import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import ProblemParameterError, cooling_multidt as cm, get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

GAMMA = 5.0 / 3.0
SCENE = "configs/cooling_multidt_3d.yml"


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


def make_sim(tmp_path, *overrides, scheme="sphenix", ics=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene(SCENE, list(overrides), scheme=scheme, scheme_lookup=get_scheme,
                           problem_lookup=get_problem)
        return Simulation(scene, tmp_path, overwrite=True, progress=False, ics=ics)


@pytest.mark.parametrize("variant,n_hot,u_bg,u_hot", [("static", 1, 10.0, 1000.0),
                                                      ("single", 1, 1.0, 100.0),
                                                      ("many", 82, 1.0, 100.0)])
def test_generator(variant, n_hot, u_bg, u_hot):
    """BCC 2 x 16^3 = 8192 equal masses 1/N at rest; the heated particles are ids 1..N_hot (one at
    the exact centre, or round(0.01 N) = 82 random ones), at 100 u_bg; for 'many' no two heated
    particles are within three mean spacings (the quartic kernel's support is 2.5), so none is a
    neighbour of another."""
    ic = cm.generate(3, variant=variant)
    ic.validate()
    assert ic.n == 8192 and np.all(ic.m == 1.0 / 8192) and np.all(ic.v == 0)
    hot = ic.u > u_bg
    assert hot.sum() == n_hot and np.all(hot[:n_hot])
    np.testing.assert_allclose(ic.u[hot], u_hot)
    np.testing.assert_allclose(ic.u[~hot], u_bg)
    if variant != "many":
        np.testing.assert_allclose(ic.x[0], 0.5, atol=1e-15)
    else:
        d = ic.x[:n_hot, None, :] - ic.x[None, :n_hot, :]
        d -= np.round(d)
        r = np.linalg.norm(d, axis=2) + np.eye(n_hot)
        assert r.min() >= 3.0 / 16 / 2 ** (1 / 3)
        assert np.array_equal(cm.generate(3, variant="many").x, ic.x)       # seeded: reproducible
        assert not np.array_equal(cm.generate(3, variant="many", seed=1).x[:n_hot], ic.x[:n_hot])


def test_generator_rejects_bad_parameters():
    with pytest.raises(ProblemParameterError):
        cm.generate(3, resolution=31)
    with pytest.raises(ProblemParameterError, match="did you mean 'variant'"):
        cm.generate(3, varient="single")


@pytest.mark.parametrize("kernel,P_energy,P_entropy", [("cubic_spline", 7.09, 2.95),
                                                       ("wendland_c2", 6.90, 2.88)])
def test_static_reference_matches_the_spec(kernel, P_energy, P_entropy):
    """spec part 1 [C]: the central hot particle's nearest neighbour at eta = 1.2348 has 59
    neighbours (itself included) with the cubic spline and gives the hot particle the weight
    0.062; its smoothed pressure before/after the cooling differs by 7.09 (pressure-energy) and
    2.95 (pressure-entropy), 6.90 and 2.88 with Wendland C2. The spec quotes 3 figures from its own
    rerun; we get 7.084 for the first (h solved exactly from the h equation), hence 0.01."""
    ref = cm.static_reference(kernel)
    assert ref["pressure_energy"] == pytest.approx(P_energy, abs=0.01)
    assert ref["pressure_entropy"] == pytest.approx(P_entropy, abs=0.01)
    assert ref["density"] == 1.0
    if kernel == "cubic_spline":
        assert ref["n_ngb"] + 1 == 59
        assert ref["hot_weight"] == pytest.approx(0.062, abs=1e-3)        # 0.0615


def test_drift_history_matches_the_spec():
    """spec part 1 [C]: with the "smooth" drift (paper eq. 35) the pressure-energy neighbour's
    pressure over the truth runs 7.09, 3.0, 0.40, 8e-8, then 0 (collapse); the "approximate" drift
    (eq. 36) stays at 7.09 for all ten hot steps; density-based SPH is exact at every step (1e-12:
    the spec's acceptance for SPHENIX and traditional)."""
    h = cm.drift_history("pressure_energy")
    np.testing.assert_allclose(h["smooth"][:3], [7.09, 3.0, 0.40], atol=0.01)
    assert 5e-8 < h["smooth"][3] < 1.2e-7 and np.all(h["smooth"][4:] < 1e-30)
    np.testing.assert_allclose(h["approximate"], h["approximate"][0])
    assert len(h["n"]) == 11 and np.all(h["exact"] == 1)
    d = cm.drift_history("density")
    for rule in ("approximate", "smooth", "exact"):
        np.testing.assert_allclose(d[rule], 1.0, rtol=1e-12)
    with pytest.raises(ValueError):
        cm.drift_history("pressure")


def _neighbour_pressure(tmp_path, scheme, cooled):
    """Pressure the scheme gives the hot particle's nearest neighbour on the static lattice, with
    the hot particle at u_hot or already cooled to u_bg (start-up density and force loops)."""
    ic = cm.generate(3, variant="static")
    if cooled:
        ic.u[:] = cm.ENERGIES["static"][0]
    sim = make_sim(tmp_path / f"{scheme}{int(cooled)}", "InitialConditions:variant=static",
                   scheme=scheme, ics=ic)
    sim.initialise()
    p = sim.particles
    hot = int(np.flatnonzero(p.ids == 1)[0])
    d = p.x - p.x[hot]
    d -= np.round(d)
    r2 = np.einsum("ij,ij->i", d, d)
    r2[hot] = np.inf
    j = int(np.argmin(r2))
    return float(p.P[j]), int(p.ids[j])


@pytest.mark.parametrize("scheme", ["sphenix", "traditional"])
def test_density_schemes_neighbour_pressure_is_exact(tmp_path, scheme):
    """Part 1 with the schemes' own loops (about 1 s each): for density-energy SPH the neighbour's
    pressure does not contain the hot particle's energy, so a neighbour that stays inactive while
    the hot particle cools uses the right pressure (relative difference < 1e-12; measured 0)."""
    hot, j_hot = _neighbour_pressure(tmp_path, scheme, cooled=False)
    cold, j_cold = _neighbour_pressure(tmp_path, scheme, cooled=True)
    assert j_hot == j_cold
    assert hot == pytest.approx(cold, rel=1e-12)


def test_anarchy_pe_neighbour_pressure_carries_the_hot_energy(tmp_path):
    """Part 1, ANARCHY-PE (the failure the test records): the inactive neighbour's smoothed
    pressure Pbar = A rhobar^gamma keeps the hot particle's entropy weight until it is active
    again. Measured ratio 4.37 (quartic spline), above the spec's 2.9 for A proportional to u,
    because the scheme sets A_hot = (gamma-1) u_hot rhobar_hot^(1-gamma) with the hot particle's
    own low weighted density (A_hot/A_bg = 206 rather than 100). Asserted: wrong by more than
    1.5x (spec: 'expected 1.5-3x')."""
    hot, _ = _neighbour_pressure(tmp_path, "anarchy-pe", cooled=False)
    cold, _ = _neighbour_pressure(tmp_path, "anarchy-pe", cooled=True)
    assert hot / cold > 1.5


def test_initial_energy_and_metrics():
    """spec part 2 [C]: each heated particle radiates 99 m = 99/8192 = 0.0121; 82 of them 0.99.
    On the ICs the kinetic fraction is 0 and, with E_rad = 0, the accounting error is 0; after
    cooling to the floor with E_rad = 0.0121 it is still 0."""
    single = cm.initial_energy("single")
    assert single["E_radiated_expected"] == pytest.approx(99 / 8192, rel=1e-14)
    assert cm.initial_energy("many")["E_radiated_expected"] == pytest.approx(82 * 99 / 8192, rel=1e-14)
    ic = cm.generate(3, variant="single")
    fields = dict(x=ic.x, v=ic.v, u=ic.u, rho=np.ones(ic.n))
    m = cm.error_metrics(fields, 0.0, GAMMA, E_rad=0.0)
    assert m["kinetic_fraction"] == 0 and m["accounting_error"] == pytest.approx(0, abs=1e-12)
    cooled = dict(fields, u=np.ones(ic.n))
    m = cm.error_metrics(cooled, 0.1, GAMMA, E_rad=99 / 8192)
    assert m["accounting_error"] == pytest.approx(0, abs=1e-12) and m["u_max"] == 1.0
    assert cm.error_metrics(fields, 0.0, GAMMA, resolution=16)["kinetic_fraction"] == 0  # N wins
    with pytest.raises(ProblemParameterError):
        cm.error_metrics({k: v[:-1] for k, v in fields.items()}, 0.0, GAMMA)


def test_plot_writes_png(tmp_path):
    ic = cm.generate(3, variant="single")
    path = tmp_path / "cm.png"
    cm.plot(dict(x=ic.x, v=ic.v, u=ic.u, rho=np.ones(ic.n)), 0.0, path, GAMMA, title="sphenix")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_part2_single_sphenix(tmp_path):
    """Part 2, variant 'single', SPHENIX with individual steps and the limiter, the scene to
    t = 0.1 (~6 s): the hot particle sits 6 bins (64x) below the background, cools to the floor,
    and the budget closes. Measured: E_rad = 0.012130 against 99 m = 0.012085 (+0.4 per cent, the
    kick's "lose at most half" clamp against the effect's bookkeeping), accounting error
    (E_kin + E_th + E_rad - E_0)/E_rad,expected = +4.3e-3, E_kin/E_rad,expected = 2.9e-4; the
    global-step run (--set TimeIntegration:global_timestep=1, ~5x the updates, not run here) gives
    4.3e-3 and 2.8e-4 and neighbour velocities within 1.6 per cent rms. ANARCHY-PE, for the record:
    accounting error 0.10 with both time-steppings (E_rad overcounts by 10 per cent), neighbour
    velocities within 3 per cent. Asserted: |accounting error| < 1e-2, E_kin < 1e-3 E_radiated,
    every particle back near the floor (u_max = 1.0014: neighbours heated by the hot particle's work
    in their last step; cooling takes any excess off within a step), E_rad within 1 per cent of
    99 m."""
    start = make_sim(tmp_path / "start")
    start.initialise()
    bins, ids = start.particles.time_bin, start.particles.ids
    assert np.median(bins) - bins[ids == 1][0] >= 5
    sim = make_sim(tmp_path / "run")
    p = sim.particles
    summary = sim.run()
    E_rad = sim.statistics()["E_rad"]
    m = cm.error_metrics(dict(x=p.x, v=p.v, u=p.u, rho=p.rho), summary["time"], GAMMA, E_rad=E_rad)
    assert abs(m["accounting_error"]) < 1e-2
    assert m["kinetic_fraction"] < 1e-3
    assert m["u_max"] < 1.01
    assert E_rad == pytest.approx(cm.initial_energy("single")["E_radiated_expected"], rel=0.01)
