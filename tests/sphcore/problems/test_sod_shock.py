"""Sod shock tube: exact Riemann solution, generator, error metrics, plot; and the problem registry."""
import numpy as np
import pytest

from sphcore.problems import (PROBLEMS, ProblemParameter, ProblemParameterError,
                              UnknownProblemError, get_problem, sod_shock)

GAMMA = 5.0 / 3.0

# reference values [C]: (gamma, rho_R) -> star state and t = 0.2 positions
TABLE = {
    (5 / 3, 1 / 8): ((0.29395, 0.84119, 0.47969, 0.22981, 1.84447), (0.7418, 0.9661, 1.1682, 1.3689)),
    (5 / 3, 9 / 64): ((0.30387, 0.82099, 0.48934, 0.26282, 1.76583), (0.7418, 0.9607, 1.1642, 1.3532)),
    (1.4, 1 / 8): ((0.30313, 0.92745, 0.42632, 0.26557, 1.75216), (0.7634, 0.9859, 1.1855, 1.3504)),
}


@pytest.mark.parametrize("case", TABLE)
def test_star_state_and_wave_positions_match_spec_table(case):
    """p*, v*, rho*_L, rho*_R, shock speed and the four wave positions at t = 0.2 (x0 = 1) reproduce
    the spec table, which quotes 4-5 decimals: tolerance 1e-4 covers the rounding only."""
    gamma, rho_R = case
    star_ref, pos_ref = TABLE[case]
    s = sod_shock.star_state(gamma, rho_R=rho_R, t=0.2)
    got = (s["p_star"], s["v_star"], s["rho_star_L"], s["rho_star_R"], s["shock_speed"])
    np.testing.assert_allclose(got, star_ref, atol=1e-4, rtol=0)
    got = (s["x_head"], s["x_tail"], s["x_contact"], s["x_shock"])
    np.testing.assert_allclose(got, pos_ref, atol=1e-4, rtol=0)


@pytest.mark.parametrize("gamma", [5 / 3, 1.4])
def test_rankine_hugoniot_jump_at_the_shock(gamma):
    """Across the right shock (frame moving at S), mass, momentum and energy fluxes are continuous:
    rho w, rho w^2 + P, w^2/2 + gamma P/((gamma-1) rho) with w = v - S. The star state comes from a
    root solve to 1e-15, so the fluxes agree to 1e-10."""
    s = sod_shock.star_state(gamma)
    S = s["shock_speed"]
    pre = dict(rho=0.125, P=0.1, w=-S)
    post = dict(rho=s["rho_star_R"], P=s["p_star"], w=s["v_star"] - S)
    for flux in (lambda q: q["rho"] * q["w"],
                 lambda q: q["rho"] * q["w"] ** 2 + q["P"],
                 lambda q: 0.5 * q["w"] ** 2 + gamma * q["P"] / ((gamma - 1) * q["rho"])):
        assert flux(pre) == pytest.approx(flux(post), rel=1e-10)


def test_rarefaction_is_isentropic_and_continuous():
    """Inside the left fan the entropy A = P/rho^gamma and the Riemann invariant v + 2c/(gamma-1)
    equal their left-state values; rho joins the left state at the head and rho*_L at the tail.
    Closed-form expressions: agreement to 1e-12 (continuity to 1e-8 for a 1e-9 step)."""
    s = sod_shock.star_state(GAMMA, t=0.2)
    x = np.linspace(s["x_head"], s["x_tail"], 101)[1:-1]
    e = sod_shock.exact_solution(x, 0.2, GAMMA)
    np.testing.assert_allclose(e["A"], 1.0, rtol=1e-12)
    c = np.sqrt(GAMMA * e["P"] / e["rho"])
    np.testing.assert_allclose(e["v"] + 2 * c / (GAMMA - 1), 2 * s["c_L"] / (GAMMA - 1), rtol=1e-12)
    eps = 1e-9
    edges = sod_shock.exact_solution(
        [s["x_head"] - eps, s["x_head"] + eps, s["x_tail"] - eps, s["x_tail"] + eps], 0.2, GAMMA)
    np.testing.assert_allclose(edges["rho"], [1, 1, s["rho_star_L"], s["rho_star_L"]], rtol=1e-8)


def test_exact_solution_at_t0_is_the_initial_step():
    """At t = 0 the solution is the initial discontinuity: left state for x < 1, right one beyond."""
    e = sod_shock.exact_solution([0.5, 1.5], 0.0, GAMMA)
    np.testing.assert_allclose(e["rho"], [1, 0.125])
    np.testing.assert_allclose(e["P"], [1, 0.1])
    np.testing.assert_allclose(e["v"], [0, 0])


@pytest.mark.parametrize("dim,params,n_L,n_R", [
    (1, {}, 800, 100),
    (1, {"resolution": 1600}, 1600, 200),
    (2, {}, 64 * 32, 24 * 12),
    (3, {}, 2 * 2 * 16 ** 3, 2 * 2 * 8 ** 3),                       # 18432 particles
    (3, {"resolution": 64}, 2 * 2 * 32 ** 3, 2 * 2 * 16 ** 3),      # 147456 particles
    (3, {"layout": "cubic", "resolution": 16}, 2 * 16 ** 3, 2 * 8 ** 3),
])
def test_generator_counts_masses_and_density_contrast(dim, params, n_L, n_R):
    """Equal-mass particles: the density contrast rho_L/rho_R (8, or 64/9 in 2D) is the ratio of
    number densities; total mass = box-averaged density x volume. Masses are one float division,
    so the sums hold to 1e-12 relative; counts are exact. The IC validates (periodic box, ids 1..N)."""
    ic = sod_shock.generate(dim, **params)
    ic.validate()
    x = ic.x[:, 0]
    left = x < 1.0
    assert (left.sum(), (~left).sum()) == (n_L, n_R)
    assert np.all(ic.m == ic.m[0])
    volume = np.prod(ic.box_size[:dim])
    rho_R = sod_shock.right_density(dim)
    assert ic.m.sum() == pytest.approx(0.5 * volume * (1.0 + rho_R), rel=1e-12)
    assert n_L / n_R == pytest.approx(1.0 / rho_R, rel=1e-12)
    np.testing.assert_array_equal(ic.ids, np.arange(1, ic.n + 1))
    assert list(ic.periodic) == [k < dim for k in range(3)]
    np.testing.assert_allclose(ic.u[left], 1.5, rtol=1e-14)
    np.testing.assert_allclose(ic.u[~left], 0.1 / ((GAMMA - 1) * rho_R), rtol=1e-14)


def test_1d_generator_reproduces_swift_positions_and_h():
    """SWIFT's SodShock_1D makeIC: x = (i + 1/2)/800 and 1 + (j + 1/2)/100, h = 1.2348/800 and
    1.2348/100, u_L = 1.5, u_R = 1.2 (spec set-up). Round-off tolerance 1e-14."""
    ic = sod_shock.generate(1)
    np.testing.assert_allclose(ic.x[:800, 0], (np.arange(800) + 0.5) / 800, rtol=1e-14)
    np.testing.assert_allclose(ic.x[800:, 0], 1 + (np.arange(100) + 0.5) / 100, rtol=1e-14)
    np.testing.assert_allclose(ic.h[:800], 1.2348 / 800, rtol=1e-14)
    np.testing.assert_allclose(ic.h[800:], 1.2348 / 100, rtol=1e-14)
    np.testing.assert_allclose(ic.u[800:], 1.2, rtol=1e-14)


@pytest.mark.parametrize("dim,params", [
    (1, {"resolution": 100}),          # not a multiple of 8
    (2, {"resolution": 40}),           # not a multiple of 16
    (3, {"resolution": 30}),           # BCC needs a multiple of 4
    (1, {"layout": "bcc"}),            # BCC is 3D only here
    (1, {"resoltion": 800}),           # typo
    (2, {"layout": "hcp"}),            # no such layout
    (4, {}),                           # no such dimension
])
def test_generator_rejects_bad_parameters(dim, params):
    """Bad options raise ProblemParameterError (a ValueError) naming the key."""
    with pytest.raises(ProblemParameterError):
        sod_shock.generate(dim, **params)


def test_unknown_key_gets_did_you_mean():
    with pytest.raises(ProblemParameterError, match="did you mean 'resolution'"):
        sod_shock.generate(1, resoltion=800)


def _exact_fields(dim, time=0.2, **params):
    ic = sod_shock.generate(dim, **params)
    e = sod_shock.exact_solution(ic.x[:, 0], time, GAMMA, rho_R=sod_shock.right_density(dim))
    v = np.zeros((ic.n, 3))
    v[:, 0] = e["v"]
    return dict(x=ic.x, v=v, rho=e["rho"], P=e["P"], u=e["u"], h=ic.h)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_metrics_vanish_on_the_exact_solution(dim):
    """The exact solution sampled on the particles has zero error in every norm and no blip."""
    m = sod_shock.error_metrics(_exact_fields(dim), 0.2, GAMMA, dim=dim)
    for key, value in m.items():
        assert value == pytest.approx(0.0, abs=1e-14), key
    assert {"L1_rho", "L1_P", "L1_v", "L1_u", "L1_A", "L1_global_rho", "L1rel_global_rho",
            "L1_rho_contact", "contact_blip"} <= set(m)


def test_metrics_grow_for_perturbed_profiles():
    """A profile lagging by 0.01 (one window holds 0.1 of length) gives windowed L1(rho) of order
    (jump x 0.01/0.1) ~ 0.01-0.03; a +10 per cent pressure bump at the contact gives a blip of 0.1."""
    f = _exact_fields(1)
    lag = sod_shock.exact_solution(f["x"][:, 0] - 0.01, 0.2, GAMMA)
    m = sod_shock.error_metrics(dict(f, rho=lag["rho"], P=lag["P"], u=lag["u"]), 0.2, GAMMA, dim=1)
    assert 0.005 < m["L1_rho"] < 0.05
    assert m["L1_rho_contact"] > m["L1_rho_head"]      # the larger jump gives the larger error
    assert m["L1_global_rho"] > 0 and m["L1rel_global_rho"] > 0

    star = sod_shock.star_state(GAMMA)
    near = np.abs(f["x"][:, 0] - star["x_contact"]) < 3 * f["h"]
    bumped = np.where(near, 1.1 * f["P"], f["P"])
    m = sod_shock.error_metrics(dict(f, P=bumped), 0.2, GAMMA, dim=1)
    assert m["contact_blip"] == pytest.approx(0.1, rel=1e-9)


def test_metrics_ignore_the_periodic_image_region():
    """Particles outside 0.3 < x < 1.6 (reached by the mirrored Riemann problem) never count."""
    f = _exact_fields(1)
    outside = (f["x"][:, 0] < 0.3) | (f["x"][:, 0] > 1.6)
    garbage = dict(f, rho=np.where(outside, 99.0, f["rho"]), P=np.where(outside, 99.0, f["P"]))
    m = sod_shock.error_metrics(garbage, 0.2, GAMMA, dim=1)
    assert max(m.values()) == pytest.approx(0.0, abs=1e-14)


def test_plot_writes_png(tmp_path):
    path = tmp_path / "sod.png"
    sod_shock.plot(_exact_fields(1), 0.2, path, GAMMA, dim=1, title="traditional")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_registry_finds_problems_and_suggests_near_misses():
    """get_problem returns the module; a typo raises UnknownProblemError, a KeyError, whose message
    suggests the near name and lists the known ones."""
    assert get_problem("sod_shock") is sod_shock
    assert {"sod_shock", "sedov_blast"} <= set(PROBLEMS)
    with pytest.raises(KeyError) as err:
        get_problem("sod_shok")
    assert isinstance(err.value, UnknownProblemError)
    assert "did you mean 'sod_shock'" in str(err.value) and "sedov_blast" in str(err.value)


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_registered_problems_declare_their_options(name):
    """Every problem module declares NAME, DIMENSIONS (ints) and PARAMETERS (ProblemParameter), and
    its defaults pass its own checks in every dimension it has (what the config validator reads)."""
    module = get_problem(name)
    assert module.NAME == name
    assert all(isinstance(d, int) for d in module.DIMENSIONS)
    for p in module.PARAMETERS:
        assert isinstance(p, ProblemParameter)
        for dim in module.DIMENSIONS:
            assert p.check(p.default_for(dim), name) == p.default_for(dim)
