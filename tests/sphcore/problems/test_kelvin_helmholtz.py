"""Kelvin-Helmholtz growth-rate test (variant B): linear theory, generator, mode-amplitude estimator,
growth-rate fit, plot, and a short SPHENIX run."""
import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import ProblemParameterError, get_problem, kelvin_helmholtz as kh
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

GAMMA = 5.0 / 3.0


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


def test_linear_growth_rate_from_the_spec():
    """sigma = (U0/(2d)) sqrt(exp(-4kd) - (1-2kd)^2) = 3.17 for U0 = 0.5, d = 0.0317, k = 4 pi
    (spec [C], quoted to 3 figures: tolerance 5e-3), tending to the vortex-sheet value U0 k = 6.28
    as d -> 0 (1e-3 at d = 1e-5, the first correction being O(kd)), and 0 beyond the stability
    boundary 2kd ~ 1.28."""
    assert kh.linear_growth_rate() == pytest.approx(3.17, abs=5e-3)
    assert kh.linear_growth_rate(d=1e-5) == pytest.approx(0.5 * 4 * np.pi, rel=1e-3)
    assert kh.linear_growth_rate(d=0.0) == pytest.approx(2 * np.pi, rel=1e-14)
    assert kh.linear_growth_rate(d=0.06) == 0.0


def test_shear_profile_and_seed():
    """v_x is -0.5 outside, +0.5 in 1/4 + d <= y <= 3/4 - d, continuous linear ramps (0 at the layer
    centres); the seed is 5e-4 sin(4 pi x) times two Gaussians of width 4 d."""
    d = kh.D
    y = np.array([0.0, 0.25 - d, 0.25, 0.25 + d, 0.5, 0.75 - d, 0.75, 0.75 + d, 0.99])
    np.testing.assert_allclose(kh.shear_velocity(y), [-0.5, -0.5, 0, 0.5, 0.5, 0.5, 0, -0.5, -0.5],
                               atol=1e-14)
    assert kh.seed_velocity(0.125, 0.25) == pytest.approx(5e-4 * (1 + np.exp(-0.25 / (32 * d * d))))


@pytest.mark.parametrize("dim,params,n", [(2, {}, 128 ** 2), (2, {"resolution": 32}, 32 ** 2),
                                          (3, {"resolution": 16}, 2 * 8 ** 3)])
def test_generator(dim, params, n):
    """Equal masses 1/N (uniform rho = 1), u = P/((gamma-1) rho) = 3.75 everywhere (P = 2.5),
    velocities from the profile and seed formulas at each particle (round-off)."""
    ic = kh.generate(dim, **params)
    ic.validate()
    assert ic.n == n
    assert np.all(ic.m == ic.m[0]) and ic.m.sum() == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(ic.u, 3.75, rtol=1e-14)
    np.testing.assert_allclose(ic.v[:, 0], kh.shear_velocity(ic.x[:, 1]), atol=1e-15)
    np.testing.assert_allclose(ic.v[:, 1], kh.seed_velocity(ic.x[:, 0], ic.x[:, 1]), atol=1e-18)
    assert np.all(ic.v[:, 2] == 0)


def test_generator_rejects_bad_parameters():
    with pytest.raises(ProblemParameterError):
        kh.generate(2, layout="bcc")
    with pytest.raises(ProblemParameterError):
        kh.generate(3, resolution=15)


@pytest.mark.parametrize("resolution,tol", [(64, 2e-3), (128, 3e-4)])
def test_mode_amplitude_of_the_seed(resolution, tol):
    """The estimator on the initial lattice reproduces the continuous M(0) = B int g e / int e
    = 4.136e-4 (the seed's Gaussians are not the weight's exponentials, so M(0) < B); the
    midpoint-rule error of the lattice sums falls with resolution (measured 4.0e-4 relative at
    64^2, 1.0e-4 at 128^2). Each layer alone gives the same, and a phase shift of the seed along x
    does not change M (it is the modulus of the sin and cos projections)."""
    ic = kh.generate(2, resolution=resolution)
    volume = ic.m / 1.0
    M0 = kh.initial_mode_amplitude()
    assert M0 == pytest.approx(4.1359e-4, rel=1e-4)
    assert kh.mode_amplitude(ic.x, ic.v, volume) == pytest.approx(M0, rel=tol)
    for layer in ("lower", "upper"):
        assert kh.mode_amplitude(ic.x, ic.v, volume, layer) == pytest.approx(M0, rel=tol)
    shifted = ic.v.copy()
    shifted[:, 1] = kh.seed_velocity(ic.x[:, 0] + 0.1, ic.x[:, 1])
    assert kh.mode_amplitude(ic.x, shifted, volume) == pytest.approx(M0, rel=tol)


def test_mode_amplitude_of_a_pure_mode():
    """For v_y = A sin(4 pi x) exactly (uniform in y) the weights cancel and M = A (the
    normalisation McNally et al. chose: the spec's M(0) = 0.01 for their seed of 0.01); the
    k = 2 pi mode is invisible to it."""
    ic = kh.generate(2, resolution=64)
    v = np.zeros_like(ic.v)
    v[:, 1] = 0.01 * np.sin(4 * np.pi * ic.x[:, 0])
    assert kh.mode_amplitude(ic.x, v, ic.m) == pytest.approx(0.01, rel=1e-12)
    v[:, 1] = 0.01 * np.sin(2 * np.pi * ic.x[:, 0])
    assert kh.mode_amplitude(ic.x, v, ic.m) < 1e-15


def test_metrics_on_the_initial_state():
    """E_y = sum m v_y^2/2 (2.86e-8 for the 128^2 seed, against the integral B^2/4 int g^2 dy =
    2.81e-8 of the continuum, the Gaussians' overlap neglected: 2 per cent), M = M(0) and the
    linear-prediction ratio 1 at t = 0 (the estimator's lattice error, 1.0e-4)."""
    ic = kh.generate(2)
    fields = dict(x=ic.x, v=ic.v, rho=np.ones(ic.n), m=ic.m)
    m = kh.error_metrics(fields, 0.0, GAMMA, dim=2)
    continuum = 0.25 * 5e-4 ** 2 * 2 * np.sqrt(16 * np.pi) * kh.D
    assert m["E_y"] == pytest.approx(continuum, rel=0.02)
    assert m["linear_prediction_ratio"] == pytest.approx(1.0, abs=3e-4)
    assert m["growth_rate_linear"] == pytest.approx(3.17, abs=5e-3)
    assert np.isnan(m["mean_growth_rate"])
    del fields["m"]                   # snapshots without masses: equal masses 1/N assumed
    assert kh.error_metrics(fields, 0.0, GAMMA, dim=2)["E_y"] == pytest.approx(m["E_y"], rel=1e-12)


def test_growth_rate_fit_recovers_an_exponential():
    """A synthetic linear phase E_y = E0 exp(2 sigma t) that saturates at 1e5 E0: the fit window
    (10 E0 < E_y < E_max/100) recovers sigma to round-off, from E_y and from M = sqrt(E_y)."""
    t = np.linspace(0, 4, 101)
    sigma = 3.17
    E = 1e-8 * np.minimum(np.exp(2 * sigma * t), 1e5)
    fit = kh.growth_rate(t, E)
    assert fit["sigma"] == pytest.approx(sigma, rel=1e-10)
    assert 0.3 < fit["t_start"] < fit["t_end"] < 1.2
    assert kh.growth_rate(t, np.sqrt(E), quantity="M")["sigma"] == pytest.approx(sigma, rel=1e-10)
    assert np.isnan(kh.growth_rate(t[:5], E[:5])["sigma"])


def test_plot_writes_png(tmp_path):
    ic = kh.generate(2, resolution=32)
    path = tmp_path / "kh.png"
    kh.plot(dict(x=ic.x, v=ic.v, rho=np.ones(ic.n), h=ic.h), 0.0, path, GAMMA, dim=2, title="sphenix")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sphenix_mode_grows(tmp_path):
    """SPHENIX on the 32^2 square lattice to t = 1.6 (~7 s). The seeded k = 4 pi mode must grow,
    but at this resolution the shear ramps (2d = 0.063) are two particle spacings wide and the
    kernel (support 0.08) smears them, which lowers the growth rate (a layer twice as thick is
    linearly stable): measured M(1.6)/M(0) = 6.5 (mean rate 1.2, against sigma = 3.17; a fit of M
    over 1.3 < t < 2.0 of a run to t = 4 gives 2.0); at 64^2 M(1.6)/M(0) = 6.8, and at 128^2 (12 min)
    M grows at 2.3-2.5 for 0.6 < t < 2 (the window fit gives 2.35), still 25 per cent below linear
    theory on a square lattice (the spec's 15 per cent is for SWIFT's glass). E_y is useless on
    a lattice this coarse: shearing lattice rows put ~100x the seed's energy into noise by t = 0.2
    (measured E_y(0.2) = 7e-6 against 2.9e-8), which is why the mode amplitude, a projection on the
    seeded mode, is the asserted diagnostic. Asserted: growth by more than e (M(1.6) > 2.7 M(0))
    and a mean rate below linear theory (M(1.6) < M(0) exp(3.17 x 1.6)), in both layers."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene("configs/kelvin_helmholtz_2d.yml",
                           ["InitialConditions:resolution=32", "TimeIntegration:time_end=1.6",
                            "Snapshots:delta_time=1.6"],
                           scheme="sphenix", scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path, overwrite=True, progress=False)
    summary = sim.run()
    p = sim.particles
    m = kh.error_metrics(dict(x=p.x, v=p.v, rho=p.rho, m=p.m), summary["time"], GAMMA, dim=2)
    M0 = m["mode_amplitude_0"]
    for key in ("mode_amplitude", "mode_amplitude_lower", "mode_amplitude_upper"):
        assert 2.7 * M0 < m[key] < M0 * np.exp(3.17 * 1.6), key
