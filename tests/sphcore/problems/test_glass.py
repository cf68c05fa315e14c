"""Glasses (sphcore.problems.glass): relaxed by the code itself to below 1 per cent density noise,
without a lattice's order, cached on disk (reused, atomically written, a corrupt file replaced), tiled
for the two densities of the Sod tube, and usable as ``layout: glass`` by the problem generators."""
import warnings
from pathlib import Path

import numpy as np
import pytest

from drivers.cli import main
from sphcore.problems import ProblemParameterError, glass, sod_shock, square_test
from sphcore.problems.lattices import lattice
from sphcore.snapshot import read_snapshot

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(autouse=True)
def glass_cache(tmp_path, monkeypatch):
    """Every test gets an empty cache folder of its own through SPH_GLASS_CACHE."""
    folder = tmp_path / "glasses"
    monkeypatch.setenv("SPH_GLASS_CACHE", str(folder))
    return folder


def _no_relaxation(monkeypatch):
    """Make any relaxation fail the test (to prove that a call was served from the cache)."""
    def refuse(*args, **kwargs):
        raise AssertionError("relax() was called")
    monkeypatch.setattr(glass, "relax", refuse)


def structure_factor(x, dim, n, direction):
    """S(G) = |sum_j exp(i G.x_j)|^2 / N at G = 2 pi n direction (a reciprocal-lattice vector of the
    n-per-side lattice): N for that lattice, ~1 (exponentially distributed) for an orderless set."""
    k = 2.0 * np.pi * n * np.asarray(direction, dtype=float)
    return float(np.abs(np.exp(1j * (x[:, :dim] @ k)).sum()) ** 2 / len(x))


@pytest.mark.parametrize("dim,n", [(2, 16), (3, 8)])
def test_glass_is_uniform_to_one_per_cent_and_has_no_lattice_order(dim, n, glass_cache):
    """The relaxed glass: n^dim particles inside the unit box; density noise std(rho)/mean(rho)
    below the spec's 1 per cent, measured again by a fresh run's own density loop (not only the
    relaxation's last step: the positions returned are the ones measured); and no lattice order:
    at the first reciprocal-lattice vectors S(G) stays below 20, where the lattice gives N
    (256, 512) and a random set ~1 (a value above 20 has probability e^-20 for an orderless set;
    a start of one particle per lattice cell re-grew S(G) to 13 per cent of N, see glass.py)."""
    g = glass.glass(dim, n)
    assert not g.from_cache and g.steps > 0
    assert g.x.shape == (n ** dim, 3)
    assert np.all((g.x[:, :dim] >= 0) & (g.x[:, :dim] < 1)) and np.all(g.x[:, dim:] == 0)
    assert g.noise < 0.01
    noise = glass.measured_noise(g.x, dim)
    print(f"{dim}D {n}^{dim}: {g.steps} steps, noise {g.noise:.4f} (relaxation), {noise:.4f} (rerun)")
    assert noise < 0.01
    for direction in np.eye(dim).tolist() + [[1.0] * dim]:
        assert structure_factor(g.x, dim, n, direction) < 20.0, direction
    assert g.path == glass.cache_path(dim, n) and g.path.parent == glass_cache


def test_random_start_is_not_uniform():
    """The test of the test: the random start has several per cent noise (so the relaxation, not
    the start, brings it below 1 per cent)."""
    rng = np.random.default_rng(0)
    x = np.zeros((256, 3))
    x[:, :2] = rng.random((256, 2))
    assert glass.measured_noise(x, 2) > 0.05


def test_second_call_loads_the_cache_without_relaxing(monkeypatch, glass_cache):
    """A second call reads the file written by the first (the same positions bit for bit) and runs
    no relaxation; nothing but the glass file is left in the cache folder (the temporary file of
    the atomic write was renamed)."""
    first = glass.glass(2, 16)
    _no_relaxation(monkeypatch)
    second = glass.glass(2, 16)
    assert second.from_cache and not first.from_cache
    np.testing.assert_array_equal(second.x, first.x)
    assert second.noise == first.noise and second.steps == first.steps
    assert [p.name for p in glass_cache.iterdir()] == [first.path.name]
    assert first.path.stat().st_mode & 0o777 == 0o644


def test_cache_file_name_holds_every_setting():
    names = {glass.cache_path(*args).name for args in
             [(2, 16), (3, 16), (2, 32), (2, 16, "wendland_c2"), (2, 16, "quartic_spline", 1.5)]}
    assert len(names) == 5
    assert glass.cache_path(2, 16).name == \
        f"glass_2d_n16_quartic_spline_eta1.2348_v{glass.FORMAT_VERSION}.npz"


def test_cache_folder_defaults_to_the_user_cache(monkeypatch):
    monkeypatch.delenv("SPH_GLASS_CACHE")
    assert glass.cache_dir() == Path.home() / ".cache" / "sphpkg" / "glasses"


def _truncate(path):
    path.write_bytes(path.read_bytes()[:200])


def _flip_a_position(path):
    """Rewrite the file with one coordinate changed but the old checksum (silent corruption)."""
    with np.load(path) as data:
        content = {k: data[k] for k in data.files}
    content["x"][7, 0] = 0.5 * content["x"][7, 0] + 0.25
    np.savez(path, **content)


def _garbage(path):
    path.write_bytes(b"not a glass")


@pytest.mark.parametrize("corrupt", [_truncate, _flip_a_position, _garbage])
def test_corrupt_cache_file_is_reported_and_regenerated(corrupt, glass_cache):
    """A truncated, silently altered or foreign cache file is detected (zip/npz read error or
    checksum), reported in a GlassCacheWarning naming the file, and replaced by a new relaxation,
    whose file then loads cleanly."""
    good = glass.glass(2, 16)
    corrupt(good.path)
    with pytest.warns(glass.GlassCacheWarning, match=good.path.name):
        again = glass.glass(2, 16)
    assert not again.from_cache and again.noise < 0.01
    np.testing.assert_array_equal(again.x, good.x)       # same seed, same glass
    with warnings.catch_warnings():
        warnings.simplefilter("error", glass.GlassCacheWarning)
        assert glass.glass(2, 16).from_cache


def test_cached_glass_of_another_setting_is_not_used(glass_cache):
    """A file copied under another glass's name (here the 2D 16^2 glass named as the 2D 18^2 one)
    does not match its name and is replaced."""
    source = glass.glass(2, 16).path
    target = glass.cache_path(2, 18)
    target.write_bytes(source.read_bytes())
    with pytest.warns(glass.GlassCacheWarning, match="another glass"):
        g = glass.glass(2, 18)
    assert g.x.shape == (18 ** 2, 3) and not g.from_cache


def test_too_few_particles_per_side_is_a_parameter_error():
    """The kernel support must fit in half the periodic box (as a run requires)."""
    with pytest.raises(ProblemParameterError, match="at least 5 per side"):
        glass.glass(3, 4)


def test_relaxation_that_does_not_converge_is_a_run_error():
    """Out of steps: a GlassError (a RunError: `sph` prints it in one line) naming the noise."""
    from sphcore.run_errors import RunError

    with pytest.raises(RunError, match="density noise .* after 2 steps"):
        glass.relax(2, 16, max_steps=2)


def test_tiles_repeat_one_glass_without_seams():
    """Sod 2D-style tiling: two copies of the 16^2 glass scaled to 0.5-side tiles fill [0, 1) x
    [0, 0.5); both halves are the scaled glass; across the tile boundary (x = 0.5) and the periodic
    edges the particles are no closer than inside a tile (the glass is periodic, so copies join
    without a seam): nearest-neighbour distances within 5 per cent of the glass's own minimum."""
    from scipy.spatial import cKDTree

    x = glass.tiled(16, 0.5, [0.0, 0.0], [1.0, 0.5])
    unit = glass.glass(2, 16).x
    assert x.shape == (512, 3)
    np.testing.assert_allclose(x[:256, :2], 0.5 * unit[:, :2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(x[256:, :2] - [0.5, 0.0], 0.5 * unit[:, :2], rtol=0, atol=1e-15)
    d_tiled = cKDTree(x[:, :2], boxsize=[1.0, 0.5]).query(x[:, :2], k=2)[0][:, 1]
    d_unit = cKDTree(unit[:, :2], boxsize=1.0).query(unit[:, :2], k=2)[0][:, 1]
    assert d_tiled.min() > 0.95 * 0.5 * d_unit.min()
    with pytest.raises(ValueError, match="whole number of tiles"):
        glass.tiled(16, 0.3, [0.0, 0.0], [1.0, 0.5])
    with pytest.raises(ValueError, match="same spacing"):
        lattice("glass", (16, 16), [0.0, 0.0], [1.0, 0.5])


def test_sod_glass_generator_keeps_equal_masses_and_the_density_contrast():
    """Sod 2D with layout glass: the same particle numbers and equal masses as the lattices
    (m = 1/(2 N_L) of the 1 x 0.5 left half), and the code's own start-up densities in the bulk
    of each side (away from the interfaces at x = 0, 1, 2 by 0.2) are 1 and 9/64 within 1 per cent
    on average with under 1 per cent scatter: the tiled, scaled glasses make the intended states."""
    from sphcore.simulation import Simulation
    from sphcore.config import load_scene
    from sphcore.problems import get_problem
    from sphcore.scheme import get_scheme

    lat = sod_shock.generate(2, resolution=32)
    ic = sod_shock.generate(2, resolution=32, layout="glass")
    assert ic.n == lat.n and np.all(ic.m == lat.m)
    assert "glass" in ic.source
    scene = load_scene(ROOT / "configs/sod_shock_2d.yml", ["InitialConditions:resolution=32",
                                                            "InitialConditions:layout=glass"],
                       scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, "unused", progress=False)
    sim.initialise()
    p = sim.particles
    x = p.x[:, 0]
    for lo, hi, rho in ((0.2, 0.8, 1.0), (1.2, 1.8, 9.0 / 64.0)):
        bulk = p.rho[(x > lo) & (x < hi)]
        assert abs(bulk.mean() / rho - 1) < 0.01 and bulk.std() / bulk.mean() < 0.01, (lo, hi)


def test_square_glass_generator_has_the_two_densities():
    """Square test with layout glass: the inner glass (L^2 points scaled into the square) and the
    outer glass cut to the outside keep m = 1/L^2 and about 7 L^2/4 particles."""
    ic = square_test.generate(2, resolution=16, layout="glass")
    assert np.all(ic.m == 1.0 / 16 ** 2)
    inside = square_test._inside(ic.x)
    assert inside.sum() == 16 ** 2
    assert abs((~inside).sum() - 3 * 16 ** 2 / 4) < 0.1 * 16 ** 2


def test_a_glass_scene_runs_and_plots(tmp_path, capsys):
    """`sph run` of the 2D Sedov scene with --set InitialConditions:layout=glass for a few steps
    conserves the mass exactly and the total energy to 1e-3 (the spec's Sedov budget), and `sph
    plot` draws it."""
    out = tmp_path / "run"
    args = ["run", str(ROOT / "configs/sedov_2d.yml"), "--output-dir", str(out), "--no-progress",
            "--set", "InitialConditions:resolution=24", "--set", "InitialConditions:layout=glass",
            "--set", "TimeIntegration:time_end=0.002", "--set", "TimeIntegration:dt_max=0.002",
            "--set", "Snapshots:delta_time=0.002", "--set", "Statistics:delta_time=0.001"]
    assert main(args) == 0
    snaps = sorted(out.glob("*.hdf5"))
    first, last = (read_snapshot(s)["fields"] for s in (snaps[0], snaps[-1]))
    assert len(first["Masses"]) == 24 ** 2
    assert first["Masses"].sum() == last["Masses"].sum()
    E = [np.sum(f["Masses"] * (f["InternalEnergies"] + 0.5 * np.sum(f["Velocities"] ** 2, axis=1)))
         for f in (first, last)]
    assert abs(E[1] / E[0] - 1) < 1e-3
    assert main(["plot", str(snaps[-1]), "-o", str(tmp_path / "sedov.png")]) == 0
    assert (tmp_path / "sedov.png").stat().st_size > 10_000
