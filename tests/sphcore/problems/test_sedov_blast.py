"""Sedov-Taylor blast: similarity solution, generator, error metrics, plot."""
import numpy as np
import pytest

from sphcore.problems import ProblemParameterError, sedov_blast

GAMMA = 5.0 / 3.0

# reference constants [C]: (dim, gamma) -> xi0, r_s, v_s, P_s at t = 0.05, P_c/P_s
TABLE = {
    (3, 5 / 3): (1.15167, 0.34747, 2.7797, 5.7952, 0.306),
    (3, 1.4): (1.03278, 0.31160, 2.4928, 5.1783, 0.366),
    (2, 5 / 3): (1.15379, 0.25799, 2.5799, 4.9921, 0.322),
    (2, 1.4): (1.00402, 0.22451, 2.2451, 4.2002, 0.373),
    (1, 5 / 3): (1.18370, 0.16065, 2.1420, 3.4413, 0.353),
    (1, 1.4): (0.97543, 0.13239, 1.7651, 2.5965, 0.390),
}


def _shock_values(t, dim, gamma):
    r_s = sedov_blast.shock_radius(t, dim, gamma)
    v_s = 2 * r_s / ((dim + 2) * t)
    return r_s, v_s, 2 * v_s ** 2 / (gamma + 1)


@pytest.mark.parametrize("case", TABLE)
def test_constants_match_spec_table(case):
    """xi0 (to 1e-4, the table's 5 decimals plus rounding), r_s, v_s, post-shock P_s at t = 0.05 and
    the central pressure ratio P(0)/P_s (quoted to 3 decimals: tolerance 1e-3)."""
    dim, gamma = case
    xi0, r_s, v_s, P_s, p_ratio = TABLE[case]
    assert sedov_blast.xi0(dim, gamma) == pytest.approx(xi0, abs=1e-4)
    got = _shock_values(0.05, dim, gamma)
    np.testing.assert_allclose(got, (r_s, v_s, P_s), rtol=1e-4)
    centre = sedov_blast.exact_solution([0.0], 0.05, dim, gamma)
    assert centre["P"][0] / got[2] == pytest.approx(p_ratio, abs=1e-3)


def test_shock_radius_3d_at_end_time():
    """r_s(0.05) = 0.34747 in 3D for E0 = rho0 = 1 (spec), quoted to 5 decimals."""
    assert sedov_blast.shock_radius(0.05, 3) == pytest.approx(0.34747, abs=1e-5)


@pytest.mark.parametrize("case", TABLE)
def test_energy_integral_equals_E0(case):
    """int (rho v^2/2 + P/(gamma-1)) dV over the blast (dV = S_d r^(d-1) dr, S_1 = 2 for the two-sided
    slab) equals E0. The trapezoid rule on 2e4 radii is accurate to ~1e-8 here (quadratic convergence
    checked against 2e3 radii), so 1e-6 is tighter than the spec's 1e-3 with a wide margin."""
    dim, gamma = case
    E0, t = 2.5, 0.03
    r_s = sedov_blast.shock_radius(t, dim, gamma, E0=E0)
    r = np.linspace(0, r_s * (1 - 1e-12), 20_000)
    e = sedov_blast.exact_solution(r, t, dim, gamma, E0=E0)
    density = 0.5 * e["rho"] * e["v"] ** 2 + e["P"] / (gamma - 1)
    surface = {1: 2.0, 2: 2 * np.pi, 3: 4 * np.pi}[dim]
    energy = np.trapezoid(density * surface * r ** (dim - 1), r)
    assert energy == pytest.approx(E0, rel=1e-6)


@pytest.mark.parametrize("dim,gamma", [(3, 5 / 3), (2, 1.4), (1, 5 / 3)])
def test_rankine_hugoniot_jump_at_the_shock(dim, gamma):
    """Just inside r_s the solution takes the strong-shock values rho = rho0 (gamma+1)/(gamma-1),
    v = 2 v_s/(gamma+1), P = 2 rho0 v_s^2/(gamma+1), which conserve mass, momentum and energy flux
    across a shock moving at v_s into cold gas at rest. 1e-9 inside r_s: agreement to 1e-6."""
    t = 0.05
    r_s, v_s, _ = _shock_values(t, dim, gamma)
    e = sedov_blast.exact_solution([r_s * (1 - 1e-9), r_s * (1 + 1e-9)], t, dim, gamma)
    rho2, v2, P2 = e["rho"][0], e["v"][0], e["P"][0]
    w = v_s - v2                                        # post-shock speed in the shock frame
    assert rho2 * w == pytest.approx(1.0 * v_s, rel=1e-6)
    assert rho2 * w ** 2 + P2 == pytest.approx(1.0 * v_s ** 2, rel=1e-6)
    assert 0.5 * w ** 2 + gamma * P2 / ((gamma - 1) * rho2) == pytest.approx(0.5 * v_s ** 2, rel=1e-6)
    assert (e["rho"][1], e["v"][1], e["P"][1]) == (1.0, 0.0, 0.0)   # undisturbed beyond r_s


def test_density_is_monotonic_inside_the_shell():
    """rho rises monotonically from 0 at the centre to its post-shock value (standard case)."""
    r = np.linspace(0, sedov_blast.shock_radius(0.05, 3) * (1 - 1e-9), 5000)
    rho = sedov_blast.exact_solution(r, 0.05, 3)["rho"]
    assert rho[0] < 1e-100 and np.all(np.diff(rho) > 0)


def test_unsupported_gamma_raises():
    with pytest.raises(ValueError):
        sedov_blast.xi0(3, 2.0)


@pytest.mark.parametrize("dim,params,n", [
    (1, {}, 1001),
    (2, {}, 128 ** 2),
    (3, {}, 2 * 16 ** 3),
    (3, {"layout": "cubic", "resolution": 16}, 16 ** 3),
])
def test_generator_counts_masses_and_energy(dim, params, n):
    """Equal masses m = rho0/N with total mass rho0 x volume = 1; total thermal energy = E0 +
    background P0/(gamma-1) over the non-injected particles. Round-off tolerance 1e-12."""
    ic = sedov_blast.generate(dim, **params)
    ic.validate()
    assert ic.n == n
    assert np.all(ic.m == ic.m[0])
    assert ic.m.sum() == pytest.approx(1.0, rel=1e-12)
    n_inject = {1: 3, 2: 21, 3: 15}[dim]
    u0 = 1e-6 / (GAMMA - 1)
    hot = ic.u > u0
    assert hot.sum() == n_inject
    assert np.sum(ic.m * ic.u) == pytest.approx(1.0 + (n - n_inject) * ic.m[0] * u0, rel=1e-12)
    assert list(ic.periodic) == [k < dim for k in range(3)]


def test_bcc_injection_is_symmetric():
    """With 3D BCC the 15 nearest sites are the central particle, its 8 first neighbours at
    sqrt(3)/2 a and its 6 second neighbours at a: a symmetric injection whose energy centroid is the
    box centre to round-off."""
    ic = sedov_blast.generate(3)
    hot = ic.u > 1.0
    r = np.sort(np.linalg.norm(ic.x[hot] - 0.5, axis=1))
    a = 1 / 16
    np.testing.assert_allclose(r, [0] + [np.sqrt(3) / 2 * a] * 8 + [a] * 6, atol=1e-14)
    np.testing.assert_allclose(ic.x[hot].mean(axis=0), 0.5, atol=1e-14)


def test_generator_rejects_bad_parameters():
    with pytest.raises(ProblemParameterError):
        sedov_blast.generate(3, resolution=31)        # odd BCC side
    with pytest.raises(ProblemParameterError):
        sedov_blast.generate(1, resolution=2, n_inject=3)
    with pytest.raises(ProblemParameterError, match="did you mean 'n_inject'"):
        sedov_blast.generate(2, n_injct=21)


def _exact_fields(dim, time=0.05, stretch=1.0, **params):
    """Generator positions carrying the exact solution (evaluated at r/stretch)."""
    ic = sedov_blast.generate(dim, **params)
    dx = ic.x[:, :dim] - 0.5
    r = np.linalg.norm(dx, axis=1)
    e = sedov_blast.exact_solution(r / stretch, time, dim, GAMMA, P0=1e-6)
    v = np.zeros((ic.n, 3))
    v[:, :dim] = dx / np.where(r > 0, r, 1)[:, None] * e["v"][:, None]
    return dict(x=ic.x, v=v, rho=e["rho"], P=e["P"], u=e["u"], h=ic.h)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_metrics_vanish_on_the_exact_solution(dim):
    """The exact solution sampled on the particles: zero shell L1; the binned density peak lies
    within 1.5 bins (0.015) of r_s; bin averages of the thin shell reach 0.5-1 of the jump 4 rho0."""
    m = sedov_blast.error_metrics(_exact_fields(dim), 0.05, GAMMA, dim=dim)
    for q in ("rho", "P", "v", "u"):
        assert m[f"L1_{q}"] == pytest.approx(0.0, abs=1e-12)
    assert m["r_shock_exact"] == pytest.approx(sedov_blast.shock_radius(0.05, dim), rel=1e-12)
    assert abs(m["r_shock"] - m["r_shock_exact"]) < 0.015
    assert 0.5 < m["peak_density_ratio"] <= 1.0
    assert m["h_shell"] > 0


def test_metrics_grow_for_a_displaced_shell():
    """A blast 5 per cent too large moves the shell by ~0.017 (more than a bin) and puts density
    errors of order rho0 over a few per cent of the L1 region: L1_rho > 0.05, measured r_s larger."""
    exact = sedov_blast.error_metrics(_exact_fields(3), 0.05, GAMMA, dim=3)
    wrong = sedov_blast.error_metrics(_exact_fields(3, stretch=1.05), 0.05, GAMMA, dim=3)
    assert wrong["L1_rho"] > 0.05 and wrong["L1_P"] > 0.05
    assert wrong["r_shock"] > exact["r_shock"]


def test_metric_region_scales_with_the_shock_radius():
    """At another time the shell region follows r_s(t): the exact solution still scores zero and a
    stretched one does not."""
    t = 0.02
    assert sedov_blast.error_metrics(_exact_fields(2, t), t, GAMMA, dim=2)["L1_rho"] == 0.0
    assert sedov_blast.error_metrics(_exact_fields(2, t, 1.05), t, GAMMA, dim=2)["L1_rho"] > 0.05


def test_plot_writes_png(tmp_path):
    path = tmp_path / "sedov.png"
    sedov_blast.plot(_exact_fields(2), 0.05, path, GAMMA, dim=2, title="sphenix")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
