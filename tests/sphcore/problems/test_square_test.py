"""Square test problem: generator, static solution, metrics, plot,
registry and scene file."""
import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import PROBLEMS, ProblemParameterError, get_problem, square_test
from sphcore.problems.lattices import cubic
from sphcore.scheme import get_scheme

GAMMA = 5.0 / 3.0


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


def test_equal_mass_generator_matches_swift_makeic():
    """SWIFT makeIC.py at L = 64: 3072 outer points ((i + 1/2)/64 outside the square) and 4096
    inner points (0.25 + (i + 1/2)/128), all of mass 1/L^2; u = 3.75 outside and 0.9375 inside
    (P = 2.5); h_0 = 1.2348/64 everywhere; ids 1..N, outer first; periodic in x and y. Exact
    counts; positions and values to round-off (1e-14)."""
    ic = square_test.generate(2)
    L = 64
    inside = square_test._inside(ic.x)
    assert ic.n == 7168 and (~inside).sum() == 3072 and inside.sum() == 4096
    assert not inside[:3072].any() and inside[3072:].all()
    np.testing.assert_array_equal(ic.m, 1.0 / L ** 2)
    assert ic.m.sum() == pytest.approx(0.75 * 1.0 + 0.25 * 4.0, rel=1e-12)
    np.testing.assert_allclose(ic.u[~inside], 3.75, rtol=1e-14)
    np.testing.assert_allclose(ic.u[inside], 0.9375, rtol=1e-14)
    np.testing.assert_allclose(ic.h, 1.2348 / L, rtol=1e-14)
    np.testing.assert_array_equal(ic.ids, np.arange(1, ic.n + 1))
    assert list(ic.periodic) == [True, True, False] and ic.dim == 2
    inner = ic.x[inside]
    np.testing.assert_allclose(np.unique(np.round(inner[:, 0], 12)),
                               0.25 + (np.arange(L) + 0.5) / (2 * L), rtol=1e-12)
    outer = ic.x[~inside]
    assert set(np.round(outer[:, 0] * L - 0.5, 9)) <= set(range(L))


def test_unequal_mass_generator():
    """masses: unequal (makeICDifferentMasses.py): one 2L x 2L lattice, particles 4x heavier inside
    the square (1/L^2 against 1/(4 L^2)), the same total mass 1.75 and u values; outer first."""
    L = 16
    ic = square_test.generate(2, resolution=L, masses="unequal")
    inside = square_test._inside(ic.x)
    assert ic.n == 4 * L * L and inside.sum() == L * L
    np.testing.assert_allclose(ic.m[inside], 1.0 / L ** 2, rtol=1e-15)
    np.testing.assert_allclose(ic.m[~inside], 0.25 / L ** 2, rtol=1e-15)
    assert ic.m.sum() == pytest.approx(1.75, rel=1e-12)
    assert not inside[: ic.n - L * L].any()
    np.testing.assert_allclose(ic.u[inside], 0.9375, rtol=1e-14)


@pytest.mark.parametrize("dim,params", [
    (2, {"resolution": 30}),           # edges would cut through lattice rows
    (2, {"masses": "random"}),         # not offered
    (2, {"resoltion": 64}),            # typo
    (3, {}),                           # 2D only
])
def test_generator_rejects_bad_parameters(dim, params):
    with pytest.raises(ProblemParameterError):
        square_test.generate(dim, **params)


def test_exact_solution_is_static():
    e = square_test.exact_solution(np.array([[0.5, 0.5, 0], [0.1, 0.9, 0], [0.26, 0.74, 0]]), 3.0)
    np.testing.assert_array_equal(e["rho"], [4.0, 1.0, 4.0])
    np.testing.assert_array_equal(e["P"], 2.5)
    np.testing.assert_array_equal(e["v"], 0.0)
    np.testing.assert_allclose(e["u"], [0.9375, 3.75, 0.9375], rtol=1e-14)


def test_metrics_of_the_initial_state(tmp_path):
    """On the generator's own particles (layout inferred from N, masses estimated from rho and h):
    no pressure noise, no motion, L1_shape = 0 exactly (same interpolation twice), and corner fill
    high: 0.99 at L = 64 (the interpolation rounds the corners by ~H_in only). The interpolated
    grid holds the total mass 1.75 (pixel quadrature of the kernels: 1e-3)."""
    f = square_test.initial_fields(resolution=64)
    f.pop("m")
    m = square_test.error_metrics(f, 0.0, GAMMA, dim=2)
    assert m["P_noise_mean"] == m["P_noise_max"] == 0.0 and m["E_kin_ratio"] == 0.0
    assert m["L1_shape"] == 0.0 and m["corner_fill"] == m["corner_fill_initial"]
    assert m["corner_fill"] > 0.95
    g = square_test.initial_fields(resolution=32)
    grid = square_test.density_grid(g["x"], g["m"], g["h"])
    assert grid.mean() == pytest.approx(1.75, rel=1e-3)
    assert square_test._infer_layout(7 * 32 * 32 // 4) == (32, "equal")
    assert square_test._infer_layout(4 * 32 * 32) == (32, "unequal")


def test_metrics_see_a_circle_and_a_pressure_ring():
    """The equal-area circle (radius 0.282) has almost no density above 2.5 in the corner zones
    (only the zones' innermost pixels touch the circle: measured 0.006; asserted < 0.02) and L1_shape of order (area between square and circle) x jump / jump ~ 0.05; a pressure
    ring (+20 % on particles near the edge) shows in the pressure noise; a velocity field in
    E_kin_ratio."""
    L = 64
    x = cubic([2 * L, 2 * L], [0.0, 0.0], [1.0, 1.0])
    r = np.hypot(x[:, 0] - 0.5, x[:, 1] - 0.5)
    circle = r < np.sqrt(0.25 / np.pi)
    m = np.where(circle, 1.0, 0.25) / L ** 2
    rho = np.where(circle, 4.0, 1.0)
    P = np.where(np.abs(r - 0.282) < 0.02, 3.0, 2.5)
    v = np.zeros((len(x), 3))
    v[:, 0] = 0.01
    f = dict(x=x, v=v, m=m, rho=rho, h=1.2348 * np.sqrt(m / rho), P=P, u=2.5 / ((GAMMA - 1) * rho))
    out = square_test.error_metrics(f, 1.0, GAMMA, dim=2, resolution=L, masses="unequal")
    assert out["corner_fill"] < 0.02 and out["corner_fill_initial"] > 0.95
    assert 0.02 < out["L1_shape"] < 0.1
    assert out["P_noise_max"] == pytest.approx(0.2) and out["P_noise_mean"] > 0.0
    assert out["E_kin_ratio"] > 0.0


def test_plot_writes_png(tmp_path):
    path = tmp_path / "square.png"
    square_test.plot(square_test.initial_fields(resolution=16), 0.0, path, GAMMA, dim=2,
                     title="anarchy-pe")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_registered_and_scene_file_loads():
    """The problem is registered and configs/square_test_2d.yml validates with its keys."""
    assert get_problem("square_test") is square_test and "square_test" in PROBLEMS
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene("configs/square_test_2d.yml", ["InitialConditions:resolution=32"],
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
    ic = scene.sections["InitialConditions"]
    assert ic["generator"] == "square_test" and ic["resolution"] == 32 and ic["masses"] == "equal"
    assert scene.sections["TimeIntegration"]["time_end"] == 4.0
