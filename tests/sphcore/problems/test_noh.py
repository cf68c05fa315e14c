"""Noh implosion: exact solution, generator, error metrics, plot, and a short 2D SPHENIX run."""
import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import ProblemParameterError, get_problem, noh
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

GAMMA = 5.0 / 3.0


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


@pytest.mark.parametrize("dim,rho,P,rho_pre", [(1, 4.0, 4 / 3, 1.0), (2, 16.0, 16 / 3, 3.0),
                                               (3, 64.0, 64 / 3, 9.0)])
def test_exact_values_from_the_spec(dim, rho, P, rho_pre):
    """Reference values [C]: r_sh = t/3 = 0.2 at t = 0.6; behind it rho = 4^d, P = 4^d/3,
    u = 1/2, v = 0; at r = 0.3 the cold inflow has rho = (1 + t/r)^(d-1) = 1, 3, 9, v = -1.
    Closed-form values: round-off tolerance."""
    assert noh.shock_radius(0.6) == pytest.approx(0.2, rel=1e-14)
    e = noh.exact_solution([0.1, 0.3], 0.6, dim, GAMMA)
    np.testing.assert_allclose([e["rho"][0], e["P"][0], e["u"][0], e["v"][0]], [rho, P, 0.5, 0.0],
                               rtol=1e-13)
    assert e["rho"][1] == pytest.approx(rho_pre, rel=1e-13)
    assert e["v"][1] == -1.0
    assert e["P"][1] < 1e-4          # P0 1e-6 adiabatically compressed: negligible


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("gamma", [5 / 3, 1.4])
def test_rankine_hugoniot_jump(dim, gamma):
    """In the frame of the shock (speed v_sh = (gamma-1)/2) the cold inflow (rho_pre(r_sh),
    speed 1 + v_sh, P = 0) and the post-shock gas (speed v_sh) carry the same mass, momentum and
    energy fluxes: the exact solution is a strong shock. Round-off tolerance 1e-12 (the 1e-6 P0 is
    removed)."""
    t = 0.6
    r_sh = noh.shock_radius(t, gamma)
    e = noh.exact_solution([r_sh * (1 - 1e-12), r_sh * (1 + 1e-12)], t, dim, gamma, P0=0.0)
    w_post, w_pre = noh.shock_speed(gamma), 1.0 + noh.shock_speed(gamma)
    rho2, P2, rho1 = e["rho"][0], e["P"][0], e["rho"][1]
    assert rho1 * w_pre == pytest.approx(rho2 * w_post, rel=1e-10)
    assert rho1 * w_pre ** 2 == pytest.approx(rho2 * w_post ** 2 + P2, rel=1e-10)
    h2 = gamma * P2 / ((gamma - 1) * rho2)
    assert 0.5 * w_pre ** 2 == pytest.approx(0.5 * w_post ** 2 + h2, rel=1e-10)


@pytest.mark.parametrize("dim,params,n,centre_at_rest", [
    (1, {}, 1001, True),
    (2, {}, 128 ** 2, False),
    (3, {}, 2 * 32 ** 3, True),
    (3, {"layout": "cubic", "resolution": 16}, 16 ** 3, False),
])
def test_generator(dim, params, n, centre_at_rest):
    """Equal masses summing to rho0 2^d; every particle falls at |v| = 1 towards (1, 1, 1) except
    one exactly at the centre (1D odd count, BCC corner sub-lattice), which is at rest; cold gas
    u = P0/((gamma-1) rho0). Round-off tolerance."""
    ic = noh.generate(dim, **params)
    ic.validate()
    assert ic.n == n
    assert np.all(ic.m == ic.m[0])
    assert ic.m.sum() == pytest.approx(2.0 ** dim, rel=1e-12)
    np.testing.assert_allclose(ic.u, 1e-6 / (GAMMA - 1), rtol=1e-14)
    dx = ic.x[:, :dim] - 1.0
    r = np.linalg.norm(dx, axis=1)
    speed = np.linalg.norm(ic.v, axis=1)
    at_centre = r < 1e-12
    assert at_centre.sum() == int(centre_at_rest)
    assert np.all(speed[at_centre] == 0)
    np.testing.assert_allclose(speed[~at_centre], 1.0, rtol=1e-14)
    inward = np.sum(dx * ic.v[:, :dim], axis=1)[~at_centre] / r[~at_centre]
    np.testing.assert_allclose(inward, -1.0, rtol=1e-12)
    assert list(ic.box_size[:dim]) == [2.0] * dim and list(ic.periodic) == [k < dim for k in range(3)]


def test_generator_rejects_bad_parameters():
    with pytest.raises(ProblemParameterError):
        noh.generate(3, resolution=31)
    with pytest.raises(ProblemParameterError):
        noh.generate(2, layout="bcc")
    with pytest.raises(ProblemParameterError, match="did you mean 'resolution'"):
        noh.generate(2, resolutio=64)


def _exact_fields(dim, time=0.6, stretch=1.0, **params):
    """Generator positions carrying the exact solution evaluated at r/stretch."""
    ic = noh.generate(dim, **params)
    dx = ic.x[:, :dim] - 1.0
    r = np.linalg.norm(dx, axis=1)
    e = noh.exact_solution(r / stretch, time, dim, GAMMA)
    v = np.zeros((ic.n, 3))
    v[:, :dim] = dx / np.where(r > 0, r, 1)[:, None] * e["v"][:, None]
    return dict(x=ic.x, v=v, rho=e["rho"], P=e["P"], u=e["u"], h=ic.h)


@pytest.mark.parametrize("dim,params", [(2, {"resolution": 128}), (3, {"resolution": 32})])
def test_metrics_vanish_on_the_exact_solution(dim, params):
    """The exact solution sampled on the particles: every L1 is 0 to round-off, the plateau and
    wall-heating ratios are 1, the binned half-way crossing lies within one pre-shock lattice
    spacing of r_sh = 0.2 and the pre-shock u is the negligible compressed P0."""
    m = noh.error_metrics(_exact_fields(dim, **params), 0.6, GAMMA, dim=dim, **params)
    for key in ("L1_rho_plateau", "L1_rho", "L1_P", "L1_v", "L1_u", "L1_rho_post", "L1_rho_pre",
                "L1rel_rho"):
        assert m[key] == pytest.approx(0.0, abs=1e-12), key
    assert m["plateau_density_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert m["wall_heating_rho"] == pytest.approx(1.0, rel=1e-12)
    assert m["wall_heating_A"] == pytest.approx(1.0, rel=1e-12)
    spacing = 2.0 / params["resolution"]
    assert abs(m["r_shock"] - 0.2) < spacing
    assert m["preshock_heating"] < 1e-4


def test_metrics_see_a_displaced_shock_and_wall_heating():
    """A solution stretched by 10 per cent (shock at 0.22) puts density errors of order rho_post
    into a ring: L1_rho grows and the measured shock moves out; halving the central density is
    reported as wall_heating_rho = 0.5."""
    exact = noh.error_metrics(_exact_fields(2), 0.6, GAMMA, dim=2)
    wrong = noh.error_metrics(_exact_fields(2, stretch=1.1), 0.6, GAMMA, dim=2)
    assert wrong["L1_rho"] > 0.5 and wrong["r_shock"] > exact["r_shock"] + 0.01
    fields = _exact_fields(2)
    r = np.linalg.norm(fields["x"][:, :2] - 1.0, axis=1)
    fields["rho"] = np.where(r < 0.05, 0.5 * fields["rho"], fields["rho"])
    assert noh.error_metrics(fields, 0.6, GAMMA, dim=2)["wall_heating_rho"] == pytest.approx(0.5)


def test_plot_writes_png(tmp_path):
    path = tmp_path / "noh.png"
    noh.plot(_exact_fields(2, resolution=32), 0.6, path, GAMMA, dim=2, title="sphenix")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _run_2d(tmp_path, resolution):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene("configs/noh_2d.yml", [f"InitialConditions:resolution={resolution}",
                                                  "Snapshots:delta_time=0.6"],
                           scheme="sphenix", scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path / str(resolution), overwrite=True, progress=False)
    summary = sim.run()
    p = sim.particles
    fields = dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h)
    return noh.error_metrics(fields, summary["time"], GAMMA, dim=2)


def test_sphenix_2d_post_shock_plateau(tmp_path):
    """SPHENIX, 2D square lattice, t = 0.6 (the scene), 32^2 and 64^2 (~10 s). Measured here
    (OMP_NUM_THREADS=1, deterministic): plateau (0.05 < r < 0.15) density / 16 = 0.52 (32^2),
    0.80 (64^2), 0.93 (128^2, the spec's 15 per cent acceptance, too slow for this test); L1_rho
    there 7.7, 3.2 (1.1 at 128^2); shock at 0.271, 0.228 (0.214); wall heating rho_c/rho_post =
    0.31, 0.47 (0.72); pre-shock heating u/(v0^2/2) = 0.29, 0.016 (0.004).
    Asserted with margins around the 64^2 values: plateau within 25 per cent of 4^d (the 15 per
    cent of the spec needs 128^2), L1 halving with resolution (the spec's "decreases"), the shock
    within 0.2 +- 0.04 (2.5 pre-shock spacings; the central density deficit pushes it out) and
    moving in with resolution, the switch keeping the converging flow cold (< 0.05, spec metric 4),
    and the central density deficit that is wall heating (reported; < 1 asserted)."""
    coarse = _run_2d(tmp_path, 32)
    fine = _run_2d(tmp_path, 64)
    assert 0.75 < fine["plateau_density_ratio"] < 1.05
    assert fine["L1_rho_plateau"] < 0.6 * coarse["L1_rho_plateau"]
    assert abs(fine["r_shock"] - 0.2) < 0.04
    assert fine["r_shock"] < coarse["r_shock"]
    assert fine["preshock_heating"] < 0.05
    assert fine["wall_heating_rho"] < 1.0
