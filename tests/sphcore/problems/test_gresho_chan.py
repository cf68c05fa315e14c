"""Gresho-Chan vortex: the exact solution is a steady state, the generator's particles, the metrics."""
import numpy as np
import pytest

from sphcore.problems import PROBLEMS, ProblemParameterError, get_problem, gresho_chan

GAMMA = 5.0 / 3.0


def test_registered_with_the_other_problems():
    """The registry holds the vortex beside the problems already there (square_test included)."""
    assert get_problem("gresho_chan") is gresho_chan
    assert {"sod_shock", "sedov_blast", "square_test", "gresho_chan"} <= set(PROBLEMS)


def test_pressure_gradient_balances_the_centrifugal_force():
    """Steady state: dP/dr = rho v_phi^2 / r everywhere (spec: the pressure holds the rotation).
    Central differences with step 1e-5: truncation error ~ step^2 P'''/6 < 2e-8 (P''' ~ 8/r^3 at
    r >= 0.05), round-off ~ 1e-16 P / step ~ 1e-10; points within 3 steps of the kinks at r = 0.2
    and 0.4, where P'' jumps, are left out. Tolerance 1e-6 (the force peaks at 5)."""
    step = 1e-5
    r = np.linspace(0.05, 0.69, 6401)
    r = r[(np.abs(r - 0.2) > 3 * step) & (np.abs(r - 0.4) > 3 * step)]
    for P0 in (0.0, 3.0):
        dP = (gresho_chan.pressure(r + step, P0) - gresho_chan.pressure(r - step, P0)) / (2 * step)
        exact = gresho_chan.exact_solution(r, 0.0, GAMMA, P0)
        centrifugal = exact["rho"] * exact["v_phi"] ** 2 / r
        np.testing.assert_allclose(dP, centrifugal, atol=1e-6, rtol=0)


def test_profiles_are_continuous_and_match_the_spec_values():
    """v_phi peaks at 1 at r = 0.2 and vanishes from r = 0.4; P(0.2) = 5.5 and P(0.4) = 3 + 4 ln 2
    on both sides of each kink (spec [C]); eps = 1e-12 leaves only round-off (1e-10)."""
    eps = 1e-12
    v = gresho_chan.azimuthal_velocity([0.2 - eps, 0.2 + eps, 0.4 - eps, 0.4 + eps])
    np.testing.assert_allclose(v, [1, 1, 0, 0], atol=1e-10)
    P = gresho_chan.pressure([0.2 - eps, 0.2 + eps, 0.4 - eps, 0.4 + eps])
    np.testing.assert_allclose(P, [5.5, 5.5, 3 + 4 * np.log(2), 3 + 4 * np.log(2)], atol=1e-10)
    assert gresho_chan.pressure([0.0])[0] == 5.0
    # the peak Mach number quoted by the spec: v_phi,max / c_s(0.2) = 0.33
    assert 1.0 / np.sqrt(GAMMA * 5.5) == pytest.approx(0.33, abs=0.005)


def test_exact_solution_does_not_change_in_time():
    """Steady state: the solution at t = 1 is the one at t = 0, exactly."""
    r = np.linspace(0, 0.7, 71)
    at0, at1 = gresho_chan.exact_solution(r, 0.0), gresho_chan.exact_solution(r, 1.0)
    for q in ("rho", "P", "v_phi", "u"):
        np.testing.assert_array_equal(at0[q], at1[q])


@pytest.mark.parametrize("dim,params,n", [
    (2, {}, 64 ** 2),
    (2, {"resolution": 32}, 32 ** 2),
    (3, {}, 2 * 16 ** 3),                                   # bcc, 32 points per side
    (3, {"resolution": 16, "layout": "cubic"}, 16 ** 3),
])
def test_generator_counts_masses_and_fields(dim, params, n):
    """Equal masses 1/N fill the unit box (rho = 1); positions inside the periodic box; u is
    P(r)/((gamma-1) rho); the velocity is azimuthal with |v| = v_phi(r) and no z part; h_0 is
    eta (m/rho)^(1/dim). Every value is one or two float operations from the formulae: 1e-12."""
    ic = gresho_chan.generate(dim, GAMMA, 1.2348, **params)
    assert ic.n == n and ic.dim == dim
    np.testing.assert_allclose(ic.m, 1.0 / n, rtol=1e-14)
    assert ic.m.sum() == pytest.approx(1.0, rel=1e-12)
    assert np.all((ic.x[:, :dim] >= 0) & (ic.x[:, :dim] < 1))
    assert list(ic.periodic[:dim]) == [True] * dim
    dx, dy = ic.x[:, 0] - 0.5, ic.x[:, 1] - 0.5
    r = np.hypot(dx, dy)
    np.testing.assert_allclose(ic.u, gresho_chan.pressure(r) / (GAMMA - 1), rtol=1e-12)
    np.testing.assert_allclose(np.hypot(ic.v[:, 0], ic.v[:, 1]), gresho_chan.azimuthal_velocity(r),
                               atol=1e-12)
    np.testing.assert_allclose(ic.v[:, 0] * dx + ic.v[:, 1] * dy, 0.0, atol=1e-12)   # no radial part
    assert np.all(ic.v[:, 2] == 0)
    np.testing.assert_allclose(ic.h, 1.2348 * (1.0 / n) ** (1.0 / dim), rtol=1e-12)
    assert len(np.unique(ic.ids)) == n


def test_generator_rejects_what_it_cannot_build():
    """1D does not exist; a 2D bcc lattice and an odd bcc side are refused with the key named."""
    with pytest.raises(ProblemParameterError, match="dimensions"):
        gresho_chan.generate(1)
    with pytest.raises(ProblemParameterError, match="layout"):
        gresho_chan.generate(2, layout="bcc")
    with pytest.raises(ProblemParameterError, match="resolution"):
        gresho_chan.generate(3, resolution=15)


def _exact_fields(ic, P0=0.0):
    r = np.hypot(ic.x[:, 0] - 0.5, ic.x[:, 1] - 0.5)
    P = gresho_chan.pressure(r, P0)
    return dict(x=ic.x, v=ic.v, rho=np.ones(ic.n), P=P, u=P / (GAMMA - 1), h=ic.h)


@pytest.mark.parametrize("dim,resolution", [(2, 64), (3, 16)])
def test_metrics_of_the_exact_solution_vanish(dim, resolution):
    """The generator's particles carry the exact solution: every L1 is round-off (< 1e-12), the
    peak is kept (retention 1), and the binned peak of a lattice is just under 1 (bins of 0.02 next
    to the kink average v_phi over r = 0.18..0.22, so 0.9-1)."""
    ic = gresho_chan.generate(dim, GAMMA, resolution=resolution)
    m = gresho_chan.error_metrics(_exact_fields(ic), 1.0, GAMMA, dim=dim)
    for key in ("L1_vphi", "L1_vphi_binned", "L1_P", "L1_rho"):
        assert m[key] < 1e-12, key
    assert m["peak_retention"] == pytest.approx(1.0, abs=1e-12)
    assert 0.9 < m["peak_vphi"] <= 1.0


def test_metrics_measure_a_decayed_vortex():
    """Halving every velocity halves v_phi: L1_vphi is then the mean of v_phi(r)/2 over the
    particles with 0.02 < r < 0.6, and the peak retention is 1/2 (to round-off)."""
    ic = gresho_chan.generate(2, GAMMA, resolution=64)
    fields = _exact_fields(ic)
    fields["v"] = 0.5 * ic.v
    m = gresho_chan.error_metrics(fields, 1.0, GAMMA, dim=2)
    r = np.hypot(ic.x[:, 0] - 0.5, ic.x[:, 1] - 0.5)
    sel = (r > 0.02) & (r < 0.6)
    assert m["L1_vphi"] == pytest.approx(np.mean(0.5 * gresho_chan.azimuthal_velocity(r[sel])), rel=1e-12)
    assert m["peak_retention"] == pytest.approx(0.5, rel=1e-12)


def test_plot_writes_a_png(tmp_path):
    """The plot draws the particles over the exact profiles into a PNG of a few tens of kB."""
    ic = gresho_chan.generate(2, GAMMA, resolution=32)
    path = tmp_path / "gresho.png"
    gresho_chan.plot(_exact_fields(ic), 1.0, path, GAMMA, dim=2, title="exact")
    assert path.stat().st_size > 10_000


def test_scene_file_validates():
    """configs/gresho_2d.yml is a valid scene of this generator (2D, t_end = 1 as in the spec)."""
    from pathlib import Path

    from sphcore.config import load_scene
    from sphcore.scheme import get_scheme

    scene = load_scene(Path(__file__).resolve().parents[3] / "configs/gresho_2d.yml",
                       scheme_lookup=get_scheme, problem_lookup=get_problem)
    ic = scene.sections["InitialConditions"]
    assert (ic["generator"], ic["dimension"]) == ("gresho_chan", 2)
    assert scene.sections["TimeIntegration"]["time_end"] == gresho_chan.END_TIME
