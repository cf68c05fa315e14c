"""Blob (cloud-crushing) test: set-up constants, generator, cloud diagnostics, plot, smoke run."""
import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import ProblemParameterError, blob_test as bt, get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

GAMMA = 5.0 / 3.0


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


@pytest.mark.parametrize("n,rho_w", [(32, 256.0), (64, 1024.0)])
def test_state_matches_the_spec(n, rho_w):
    """Reference values [C]: m = 1/num_on_side, rho_wind = 2 k^3 m (256, 1024), cloud
    lattice int(n 10^(1/3)) = 68, 137 points per unit length, actual contrast (k_c/k)^3 = 9.60
    (not 10), t_cc = sqrt(chi) R / v = 0.31. Canonical energies: exact pressure balance and an
    adiabatic Mach number of 2.7; SWIFT's variants give P_cloud/P_wind = 0.96 and an adiabatic
    Mach number 2.7/sqrt(gamma) = 2.09. Round-off tolerances; 3 figures where the spec rounds."""
    s = bt.state(n)
    assert s["rho_wind"] == rho_w and s["m"] == 1.0 / n
    assert int(n * 10 ** (1 / 3)) == {32: 68, 64: 137}[n]
    assert s["chi"] == pytest.approx(9.60, abs=5e-3)
    assert s["t_cc"] == pytest.approx(0.31, abs=5e-3)
    assert s["P_cloud"] == pytest.approx(s["P_wind"], rel=1e-14)
    assert 1.0 / s["c_wind"] == pytest.approx(2.7, rel=1e-14)
    swift = bt.state(n, pressure="swift", mach_definition="swift")
    assert swift["P_cloud"] / swift["P_wind"] == pytest.approx(s["chi"] / 10, rel=1e-14)
    assert 1.0 / swift["c_wind"] == pytest.approx(2.7 / np.sqrt(GAMMA), rel=1e-14)


@pytest.mark.parametrize("n", [16, 32])
def test_generator(n):
    """Equal masses; the cloud (first, ids 1..N_c) fills r < R at rest with u_cloud, the wind fills
    r > R with v_x = 1 and u_wind; the wind lattice has 4 x 2 k^3 sites minus those cut out; the
    cloud count is its lattice density times the sphere's volume to within the lattice's surface
    effect: 3 per cent at 32 (SWIFT: ~350; 331 here), 24 per cent at 16 (51 against 41)."""
    ic = bt.generate(3, resolution=n)
    ic.validate()
    s = bt.state(n)
    n_c, n_w = bt.particle_counts(n)
    assert ic.n == n_c + n_w and np.all(ic.m == 1.0 / n)
    r = np.linalg.norm(ic.x - bt.CENTRE, axis=1)
    cloud = np.arange(ic.n) < n_c
    assert np.all(r[cloud] < bt.RADIUS) and np.all(r[~cloud] > bt.RADIUS)
    assert np.all(ic.v[cloud] == 0) and np.all(ic.v[~cloud, 0] == 1.0)
    np.testing.assert_allclose(ic.u[cloud], s["u_cloud"], rtol=1e-14)
    np.testing.assert_allclose(ic.u[~cloud], s["u_wind"], rtol=1e-14)
    volume = 4 / 3 * np.pi * bt.RADIUS ** 3
    assert n_w + round(volume * 2 * s["k"] ** 3) == pytest.approx(4 * 2 * s["k"] ** 3, abs=0.1 * n_c)
    assert n_c == pytest.approx(volume * 2 * s["k_c"] ** 3, rel=0.25 if n == 16 else 0.03)
    assert list(ic.box_size) == [4.0, 1.0, 1.0]
    if n == 32:
        assert n_c == 331


def test_generator_rejects_odd_lattice():
    with pytest.raises(ProblemParameterError):
        bt.generate(3, resolution=33)


def test_metrics_on_the_lattice_state():
    """With the lattice densities the whole cloud counts as cloud (f = 1) and nothing of the wind
    does; heating the cloud above 0.9 u_wind, or diluting it below 0.64 rho_cloud, removes it.
    Without the generator options (``sph plot``) the resolution is inferred from N."""
    ic = bt.generate(3, resolution=16)
    s = bt.state(16)
    n_c, _ = bt.particle_counts(16)
    rho = np.where(np.arange(ic.n) < n_c, s["rho_cloud"], s["rho_wind"])
    fields = dict(x=ic.x, v=ic.v, rho=rho, u=ic.u, h=ic.h)
    m = bt.error_metrics(fields, 0.31, GAMMA, resolution=16)
    assert m["cloud_fraction"] == 1.0 and m["cloud_velocity"] == 0.0
    assert m["t_over_tcc"] == pytest.approx(0.31 / s["t_cc"])
    assert bt.error_metrics(fields, 0.0, GAMMA)["cloud_fraction"] == 1.0      # inferred 16
    hot = dict(fields, u=np.where(np.arange(ic.n) < n_c // 2, s["u_wind"], ic.u))
    assert bt.error_metrics(hot, 0.0, GAMMA)["cloud_fraction"] == pytest.approx(1 - (n_c // 2) / n_c)
    thin = dict(fields, rho=0.6 * rho)
    assert bt.error_metrics(thin, 0.0, GAMMA)["cloud_fraction"] == 0.0
    with pytest.raises(ProblemParameterError):
        bt.error_metrics(dict(fields, rho=rho[:-1], u=ic.u[:-1]), 0.0, GAMMA)


def test_plot_writes_png(tmp_path):
    ic = bt.generate(3, resolution=16)
    path = tmp_path / "blob.png"
    bt.plot(dict(x=ic.x, v=ic.v, rho=np.full(ic.n, 32.0), u=ic.u, h=ic.h), 0.0, path, GAMMA,
            title="sphenix", resolution=16)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_smoke_run_sphenix(tmp_path):
    """The scene at num_on_side 16 (4.1k particles, only 51 in the cloud) to t = 0.1 = 0.32 t_cc
    (~7 s): a smoke test that the set-up runs, not a result. With SPH densities the cloud's surface
    particles fall below 0.64 rho_cloud, so f(0) = 27/51 = 0.53 at this size (1.0 at num_on_side 32); at
    t = 0.1 f is still 0.53 and the cloud has been pushed to v_x = 0.088 (measured). Asserted: the
    cloud is still there (f > 0.4), moving downstream but far slower than the wind (0 < v < 0.3)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene("configs/blob_test_3d.yml",
                           ["InitialConditions:resolution=16", "TimeIntegration:time_end=0.1",
                            "Snapshots:delta_time=0.1"],
                           scheme="sphenix", scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path, overwrite=True, progress=False)
    summary = sim.run()
    p = sim.particles
    m = bt.error_metrics(dict(x=p.x, v=p.v, rho=p.rho, u=p.u), summary["time"], GAMMA)
    assert m["cloud_fraction"] > 0.4
    assert 0.0 < m["cloud_velocity"] < 0.3
