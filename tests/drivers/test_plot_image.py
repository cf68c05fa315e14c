"""Maps of snapshots: the package's own (sphcore.images, `sph plot --image`) against exact values
and against swiftsimio's projection and slice images, which must work on our 2D and 3D snapshots."""
from pathlib import Path

import numpy as np
import pytest

from drivers.cli import main
from drivers.plot import snapshot_map
from sphcore.images import surface_density
from sphcore.kernels import KernelFunction
from sphcore.snapshot import read_snapshot

swiftsimio = pytest.importorskip("swiftsimio")
from swiftsimio.visualisation import project_gas, slice_gas  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def lattice(dim, n):
    """A periodic unit-box lattice of n^dim equal masses (total 1), h = eta / n."""
    g = (np.arange(n) + 0.5) / n
    x = np.zeros((n ** dim, 3))
    x[:, :dim] = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    return x, np.full(n ** dim, 1.0 / n ** dim), np.full(n ** dim, 1.2348 / n)


@pytest.mark.parametrize("dim, pixels, tol", [(3, 64, 1e-4), (2, 50, 1e-3)])
def test_uniform_lattice_maps_to_its_density(dim, pixels, tol):
    """A uniform periodic lattice of unit density: the map is 1 everywhere (mass per area of a unit
    column in 3D, density in 2D) up to the kernel interpolation error of a lattice (measured 4e-5
    in 3D, 5e-4 in 2D), and it integrates to the total mass to round-off (each particle spreads
    exactly its mass, and the periodic wrap loses none)."""
    x, m, h = lattice(dim, 16)
    image = surface_density(x, m, h, KernelFunction("quartic_spline", dim), np.ones(3), np.ones(3, bool),
                            pixels, pixels)
    assert np.abs(image - 1.0).max() < tol
    assert image.sum() / pixels ** 2 == pytest.approx(1.0, rel=1e-12)


def test_open_edges_keep_what_falls_inside():
    """On a box without periodic wrap the particles at the edge lose the part of their kernel
    beyond it: the map integrates to less than the total mass, and its middle is still 1."""
    x, m, h = lattice(3, 16)
    image = surface_density(x, m, h, KernelFunction("quartic_spline", 3), np.ones(3), np.zeros(3, bool), 64, 64)
    assert 0.9 < image.sum() / 64 ** 2 < 1.0
    assert np.abs(image[16:48, 16:48] - 1.0).max() < 1e-4


@pytest.fixture(scope="module")
def snapshots(tmp_path_factory):
    """Sedov blasts in 2D (resolution 48) and 3D (resolution 16) to t = 0.01: {dim: path}."""
    out = tmp_path_factory.mktemp("maps")
    paths = {}
    for dim, resolution in ((2, 48), (3, 16)):
        run = out / f"sedov_{dim}d"
        assert main(["run", str(ROOT / f"configs/sedov_{dim}d.yml"), "--output-dir", str(run), "--no-progress",
                     "--set", f"InitialConditions:resolution={resolution}", "--set", "TimeIntegration:time_end=0.01",
                     "--set", "Snapshots:delta_time=0.01"]) == 0
        paths[dim] = run / "sedov_0001.hdf5"
    return paths


@pytest.mark.parametrize("dim", [2, 3])
def test_swiftsimio_images_agree_with_ours(snapshots, dim):
    """swiftsimio's projection and slice work on our snapshots (finite, positive maps), and its
    projection agrees with ours: the same total mass over the box to 1 per cent (our map holds it
    exactly), and pixel by pixel to 5 per cent, 1.5 per cent on average. swiftsimio smooths with
    its own kernel and samples it differently, which shows at the blast's shell, a few pixels
    wide (measured: at most 3.3 per cent, 0.7 on average, in 2D, where the map spans a factor 10;
    0.9 and 0.3 per cent in 3D, where the column through the blast varies by 8 per cent)."""
    path = snapshots[dim]
    data = swiftsimio.load(str(path))
    pixels = 64
    theirs = np.asarray(project_gas(data, resolution=pixels, project="masses", parallel=False).value).T
    sliced = np.asarray(slice_gas(data, resolution=pixels, z_slice=0.5 * data.metadata.boxsize[2],
                                  project="densities", parallel=False).value) if dim == 3 else None
    ours, box, _ = snapshot_map(path, read_snapshot(path), pixels)
    assert theirs.shape == ours.shape == (pixels, pixels)
    assert np.all(np.isfinite(theirs)) and theirs.max() > 0.0
    if sliced is not None:
        assert np.all(np.isfinite(sliced)) and sliced.max() > 0.0
    total = float(np.sum(read_snapshot(path)["fields"]["Masses"]))
    cell = box[0] * box[1] / pixels ** 2
    assert ours.sum() * cell == pytest.approx(total, rel=1e-12)
    assert theirs.mean() * box[0] * box[1] == pytest.approx(total, rel=0.01)
    assert np.abs(ours / theirs - 1.0).max() < 0.05
    assert np.abs(ours - theirs).mean() / theirs.mean() < 0.015


def test_sph_plot_image_writes_the_map(snapshots, tmp_path, capsys):
    """`sph plot --image` writes the profile plot and NAME_image.png beside it; a 1D snapshot is
    refused with a one-line error naming the dimension."""
    out = tmp_path / "sedov.png"
    assert main(["plot", str(snapshots[3]), "-o", str(out), "--image", "--pixels", "96"]) == 0
    assert out.stat().st_size > 10_000
    assert (tmp_path / "sedov_image.png").stat().st_size > 10_000
    run = tmp_path / "sod"
    assert main(["run", str(ROOT / "configs/sod_shock_1d.yml"), "--output-dir", str(run), "--no-progress",
                 "--set", "InitialConditions:resolution=96", "--set", "TimeIntegration:time_end=0.01",
                 "--set", "Snapshots:delta_time=0.01"]) == 0
    capsys.readouterr()
    assert main(["plot", str(run / "sodShock_0001.hdf5"), "-o", str(tmp_path / "sod.png"), "--image"]) == 2
    err = capsys.readouterr().err
    assert "a map needs a 2D or 3D snapshot, this one is 1D" in err and "Traceback" not in err
