"""SWIFT's InitialConditions options (replicate, shift, remap_ids, the periodic wrap) and entropy ICs,
on small IC files, through the start-up path of a run (load_scene, then Simulation)."""
import warnings

import h5py
import numpy as np
import pytest

from sphcore.config import ConfigWarning, load_scene
from sphcore.ic_file import write_ic_file
from sphcore.initial_conditions import InitialConditions
from sphcore.problems import get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

SCENE = """\
TimeIntegration:
  time_end: 0.01
  dt_min:   1e-9
  dt_max:   1e-3
Snapshots:
  basename:   out
  delta_time: 0.01
Statistics:
  delta_time: 0.01
SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
InitialConditions:
  file_name: ics.hdf5
  periodic:  1
"""


def lattice(n_side=8, dim=3, box=1.0, ids_from=1):
    """A cubic lattice of equal masses in a periodic box, u = 1 + x (so copies can be told apart)."""
    axes = [(np.arange(n_side) + 0.5) * box / n_side] * dim
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    n = len(grid)
    x = np.zeros((n, 3))
    x[:, :dim] = grid
    sizes = np.ones(3)
    sizes[:dim] = box
    return InitialConditions(x=x, v=np.zeros((n, 3)), m=np.full(n, box ** dim / n), u=1.0 + x[:, 0],
                             h=np.full(n, 1.2348 * box / n_side),
                             ids=np.arange(ids_from, ids_from + n, dtype=np.int64), box_size=sizes,
                             periodic=np.array([True] * dim + [False] * (3 - dim)), dim=dim)


def start(tmp_path, ics, options=(), *, entropy=False):
    """Write `ics` (with Flag_Entropy_ICs set when `entropy`), load the scene with `options` as
    overrides and set up the run."""
    write_ic_file(tmp_path / "ics.hdf5", ics, overwrite=True)
    if entropy:
        with h5py.File(tmp_path / "ics.hdf5", "r+") as f:
            f["Header"].attrs["Flag_Entropy_ICs"] = np.array([1, 0, 0, 0, 0, 0], np.uint32)
    path = tmp_path / "scene.yml"
    path.write_text(SCENE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene(path, list(options), scheme_lookup=get_scheme, problem_lookup=get_problem)
    return Simulation(scene, tmp_path / "out", overwrite=True, progress=False)


def test_replicate_copies_the_box_as_swift(tmp_path):
    """replicate: 2 in 3D gives 8 copies in SWIFT's order (copy c = 4i + 2j + k shifted by
    (i, j, k) box lengths), a box twice as large, the same mass density, and unique ids: copy c
    adds c times the original id span (ids 1..N become 1..8N in copy order). Exact: the copies are
    the originals plus whole box lengths, sums of exactly representable numbers."""
    ics = lattice()
    sim = start(tmp_path, ics, ["InitialConditions:replicate=2"])
    n = ics.n
    got = sim.ics
    assert got.n == 8 * n
    np.testing.assert_array_equal(got.box_size, [2.0, 2.0, 2.0])
    for c, (i, j, k) in enumerate((i, j, k) for i in range(2) for j in range(2) for k in range(2)):
        block = slice(c * n, (c + 1) * n)
        np.testing.assert_array_equal(got.x[block], ics.x + [i, j, k])
        np.testing.assert_array_equal(got.ids[block], ics.ids + c * n)
        np.testing.assert_array_equal(got.u[block], ics.u)
    assert got.m.sum() / np.prod(got.box_size) == pytest.approx(ics.m.sum() / np.prod(ics.box_size),
                                                               rel=1e-15)


def test_replicate_in_2d_copies_along_the_two_axes(tmp_path):
    """A 2D run copies along x and y only (R^2 copies), leaving z zero."""
    ics = lattice(dim=2)
    sim = start(tmp_path, ics, ["InitialConditions:replicate=3"])
    assert sim.ics.n == 9 * ics.n
    np.testing.assert_array_equal(sim.ics.box_size[:2], [3.0, 3.0])
    assert np.all(sim.ics.x[:, 2] == 0)
    assert len(np.unique(sim.ics.ids)) == sim.ics.n


def test_remap_ids_then_replicate(tmp_path):
    """remap_ids numbers the file's particles 1..N first (here they start at 1000), then the copies
    continue the numbering, as SWIFT orders the two."""
    ics = lattice(ids_from=1000)
    sim = start(tmp_path, ics, ["InitialConditions:remap_ids=1", "InitialConditions:replicate=2"])
    np.testing.assert_array_equal(sim.ics.ids, np.arange(1, 8 * ics.n + 1))


def test_shift_and_periodic_wrap(tmp_path):
    """shift adds to every position, and along a periodic axis the positions are wrapped into
    [0, L) (1e-15: one rounding of the sum)."""
    ics = lattice()
    sim = start(tmp_path, ics, ["InitialConditions:shift=[0.25, 0, 0.5]"])
    expected = ics.x + [0.25, 0.0, 0.5]
    expected = np.where(expected >= 1.0, expected - 1.0, expected)
    np.testing.assert_allclose(sim.ics.x, expected, rtol=0, atol=1e-15)


def test_row_on_the_periodic_boundary_runs(tmp_path):
    """A file with particles exactly at x = L (refused before, wrapped by SWIFT) starts, with those
    particles at x = 0."""
    ics = lattice()
    path = tmp_path / "ics.hdf5"
    write_ic_file(path, ics, overwrite=True)
    with h5py.File(path, "r+") as f:
        x = f["PartType0/Coordinates"][...]
        row = x[:, 0] == 0.0625
        x[row, 0] = 1.0
        f["PartType0/Coordinates"][...] = x
    (tmp_path / "scene.yml").write_text(SCENE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene(tmp_path / "scene.yml", scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path / "out", overwrite=True, progress=False)
    assert np.all(sim.ics.x[row, 0] == 0.0)
    assert np.all((sim.ics.x[:, 0] >= 0) & (sim.ics.x[:, 0] < 1))


@pytest.mark.parametrize("scheme", ["traditional", "anarchy-pe"])
def test_entropy_ics_give_the_internal_energy_run(tmp_path, scheme):
    """ICs with Flag_Entropy_ICs = 1 hold A; after start-up u = A rho^(gamma-1) / (gamma-1) with the
    first densities, so the file with A = (gamma-1) u / rho^(gamma-1) starts exactly like the file
    with u. On a uniform lattice rho is the same for every particle; the tolerance (1e-12
    relative) allows the round trip of the power through rho."""
    ics = lattice()
    plain = start(tmp_path, ics, [f"Scheme:name={scheme}"])
    plain.initialise()
    gamma = plain.gamma
    rho = plain.particles.rho.copy()
    order = np.argsort(plain.particles.ids)
    entropic = lattice()
    entropic.u = (gamma - 1.0) * ics.u / rho[order] ** (gamma - 1.0)
    sim = start(tmp_path, entropic, [f"Scheme:name={scheme}"], entropy=True)
    assert sim.ics.entropy
    sim.initialise()
    mine = np.argsort(sim.particles.ids)
    np.testing.assert_allclose(sim.particles.u[mine], plain.particles.u[order], rtol=1e-12)


def test_cleanup_smoothing_lengths(tmp_path):
    """cleanup_smoothing_lengths: 1 replaces zero and box-sized smoothing lengths of the file by
    eta times the mean spacing (1/8 here, a cube root: 1e-15) and keeps the others."""
    ics = lattice()
    path = tmp_path / "ics.hdf5"
    write_ic_file(path, ics, overwrite=True)
    with h5py.File(path, "r+") as f:
        h = f["PartType0/SmoothingLength"]
        h[0], h[1] = 0.0, 5.0
    (tmp_path / "scene.yml").write_text(SCENE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene(tmp_path / "scene.yml", ["InitialConditions:cleanup_smoothing_lengths=1"],
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path / "out", overwrite=True, progress=False)
    np.testing.assert_allclose(sim.ics.h[:2], [1.2348 / 8] * 2, rtol=1e-15)
    np.testing.assert_array_equal(sim.ics.h[2:], ics.h[2:])
