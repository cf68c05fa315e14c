"""SWIFT/GADGET HDF5 initial conditions: round trip, accepted variants, and one clear error per bad file."""
import h5py
import numpy as np
import pytest

from sphcore.ic_file import read_ic_file, write_ic_file
from sphcore.initial_conditions import InitialConditions, InitialConditionsError
from sphcore.units import UnitSystem


def make_ics(n_side=4, dim=3):
    """Equal-mass particles on a lattice in the unit box (unused axes zero)."""
    axes = [(np.arange(n_side) + 0.5) / n_side] * dim
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    n = len(grid)
    x = np.zeros((n, 3))
    x[:, :dim] = grid
    v = np.zeros((n, 3))
    v[:, 0] = np.linspace(-1, 1, n)
    return InitialConditions(x=x, v=v, m=np.full(n, 1.0 / n), u=np.linspace(1, 2, n),
                             h=np.full(n, 1.2 / n_side), ids=np.arange(1, n + 1, dtype=np.int64),
                             box_size=np.ones(3), periodic=np.array([True] * dim + [False] * (3 - dim)), dim=dim)


def write_raw(path, n=8, header=None, drop=(), replace=None, groups=("Header", "PartType0")):
    """A hand-made IC file (GADGET style: 6 particle types, some (N, 1) datasets) for the error catalogue."""
    rng = np.random.default_rng(0)
    data = {"Coordinates": rng.random((n, 3)), "Velocities": np.zeros((n, 3)), "Masses": np.ones((n, 1)),
            "SmoothingLength": np.full(n, 0.3), "InternalEnergy": np.ones(n), "ParticleIDs": np.arange(n).reshape(n, 1)}
    data.update(replace or {})
    attrs = {"BoxSize": 1.0, "NumPart_Total": [n, 0, 0, 0, 0, 0], "NumPart_Total_HighWord": [0] * 6,
             "MassTable": [0.0] * 6, "Flag_Entropy_ICs": 0, "NumFilesPerSnapshot": 1}
    attrs.update(header or {})
    with h5py.File(path, "w") as f:
        if "Header" in groups:
            f.create_group("Header").attrs.update({k: v for k, v in attrs.items() if v is not None})
        if "PartType0" in groups:
            gas = f.create_group("PartType0")
            for name, value in data.items():
                if name not in drop:
                    gas.create_dataset(name, data=value)
    return path


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_round_trip(tmp_path, dim):
    """write_ic_file then read_ic_file returns the same particles, box, dimension and periodicity."""
    ics = make_ics(dim=dim)
    path = tmp_path / "ics.hdf5"
    write_ic_file(path, ics)
    back = read_ic_file(path)
    for name in ("x", "v", "m", "u", "h", "ids", "box_size", "periodic"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ics, name), err_msg=name)
    assert back.dim == dim and back.ids.dtype == np.int64


def test_units_group_is_converted(tmp_path):
    """ICs in kpc/Msun/km/s read into a cgs run are scaled by the cgs factors (SWIFT's conversion on read)."""
    astro = UnitSystem.from_config({"UnitMass_in_cgs": 1.98841e33, "UnitLength_in_cgs": 3.08567758e21,
                                    "UnitVelocity_in_cgs": 1e5, "UnitCurrent_in_cgs": 1, "UnitTemp_in_cgs": 1})
    ics = make_ics()
    path = tmp_path / "ics.hdf5"
    write_ic_file(path, ics, units=astro)
    back = read_ic_file(path, units=UnitSystem.cgs())
    np.testing.assert_allclose(back.x, ics.x * astro.length, rtol=1e-14)
    np.testing.assert_allclose(back.box_size, ics.box_size * astro.length, rtol=1e-14)
    np.testing.assert_allclose(back.v, ics.v * 1e5, rtol=1e-14)
    np.testing.assert_allclose(back.u, ics.u * 1e10, rtol=1e-14)
    np.testing.assert_allclose(back.m, ics.m * astro.mass, rtol=1e-14)
    np.testing.assert_array_equal(back.ids, ics.ids)


def test_gadget_variants_are_accepted(tmp_path):
    """Scalar BoxSize, (N, 1) datasets, plural SWIFT names, MassTable masses and h scaling all read."""
    path = write_raw(tmp_path / "ics.hdf5", header={"MassTable": [0.5, 0, 0, 0, 0, 0]}, drop=("Masses",),
                     replace={"SmoothingLengths": np.full(8, 0.3), "InternalEnergies": np.ones((8, 1))})
    with h5py.File(path, "a") as f:
        del f["PartType0/SmoothingLength"], f["PartType0/InternalEnergy"]
    ics = read_ic_file(path, smoothing_length_scaling=2.0)
    np.testing.assert_array_equal(ics.m, 0.5)
    np.testing.assert_allclose(ics.h, 0.6)
    assert ics.u.shape == (8,) and ics.ids.shape == (8,)
    np.testing.assert_array_equal(ics.box_size, [1.0, 1.0, 1.0])
    assert ics.dim == 3


def _text_file(path):
    path.write_text("this is not HDF5\n")
    return path


def _mutate(field, index, value):
    def build(path):
        data = {"Coordinates": np.random.default_rng(0).random((8, 3)), "Masses": np.ones(8),
                "SmoothingLength": np.full(8, 0.3), "ParticleIDs": np.arange(8)}
        arr = data[field]
        arr[index] = value
        return write_raw(path, replace={field: arr})
    return build


# (case, builder, read_ic_file kwargs, fragments the one-line message must contain)
BAD_FILES = [
    ("missing file", lambda p: p, {}, ["file not found", "InitialConditions:file_name"]),
    ("text renamed .hdf5", _text_file, {}, ["not an HDF5 file"]),
    ("no Header", lambda p: write_raw(p, groups=("PartType0",)), {}, ["no 'Header' group"]),
    ("no PartType0", lambda p: write_raw(p, groups=("Header",)), {}, ["no 'PartType0' group", "gas"]),
    ("no BoxSize", lambda p: write_raw(p, header={"BoxSize": None}), {}, ["'Header/BoxSize' is missing"]),
    ("missing Masses", lambda p: write_raw(p, drop=("Masses",)), {}, ["'PartType0/Masses' is missing", "MassTable"]),
    ("missing ParticleIDs", lambda p: write_raw(p, drop=("ParticleIDs",)), {}, ["'PartType0/ParticleIDs' is missing"]),
    ("mismatched lengths", lambda p: write_raw(p, replace={"InternalEnergy": np.ones(7)}), {},
     ["'PartType0/InternalEnergy' has 7 entries", "Coordinates has 8", "one entry per particle"]),
    ("header count", lambda p: write_raw(p, header={"NumPart_Total": [9, 0, 0, 0, 0, 0]}), {},
     ["'Header/NumPart_Total[0]' says 9"]),
    ("2-column coordinates", lambda p: write_raw(p, replace={"Coordinates": np.full((8, 2), 0.5)}), {},
     ["'PartType0/Coordinates' has shape (8, 2)", "expected (8, 3)"]),
    ("dimension mismatch", lambda p: write_raw(p, header={"Dimension": 2}), {"dim": 3},
     ["'Header/Dimension' is 2", "run is 3D"]),
    ("float ids", lambda p: write_raw(p, replace={"ParticleIDs": np.arange(8.0)}), {}, ["must be integers"]),
    ("NaN position", _mutate("Coordinates", (3, 1), np.nan), {}, ["'x' is NaN or infinite", "ids [3]"]),
    ("negative mass", _mutate("Masses", 2, -1.0), {}, ["'m' must be positive", "ids [2]"]),
    ("zero h", _mutate("SmoothingLength", 5, 0.0), {}, ["'h' must be positive", "ids [5]"]),
    ("duplicate ids", _mutate("ParticleIDs", 1, 0), {}, ["1 duplicate particle id"]),
]


@pytest.mark.parametrize("case, build, kwargs, fragments", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_bad_ic_files(tmp_path, case, build, kwargs, fragments):
    """Each broken IC file gives one InitialConditionsError line naming the file and what is wrong."""
    path = build(tmp_path / "ics.hdf5")
    with pytest.raises(InitialConditionsError) as err:
        read_ic_file(path, **kwargs)
    message = str(err.value)
    assert "\n" not in message
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, (case, message)


def test_open_box_allows_particles_outside(tmp_path):
    """With periodic=False a particle outside [0, L) is legal (open boundaries); in a periodic box it
    is wrapped into [0, L), as SWIFT does (1.5 - 1 is exact)."""
    path = _mutate("Coordinates", (4, 0), 1.5)(tmp_path / "ics.hdf5")
    assert read_ic_file(path, periodic=False).x[4, 0] == 1.5
    assert read_ic_file(path, periodic=True).x[4, 0] == 0.5


def test_entropy_flag_is_read(tmp_path):
    """Flag_Entropy_ICs = 1 marks the ICs' InternalEnergy values as entropies (the run converts
    them once it has the densities)."""
    path = write_raw(tmp_path / "ics.hdf5", header={"Flag_Entropy_ICs": [1, 0, 0, 0, 0, 0]})
    assert read_ic_file(path).entropy
    assert not read_ic_file(write_raw(tmp_path / "plain.hdf5")).entropy


def test_write_refuses_overwrite_and_invalid_ics(tmp_path):
    """write_ic_file validates first and never replaces an existing file unless asked."""
    path = tmp_path / "ics.hdf5"
    write_ic_file(path, make_ics())
    with pytest.raises(FileExistsError, match="--overwrite"):
        write_ic_file(path, make_ics())
    bad = make_ics()
    bad.m[0] = -1
    with pytest.raises(InitialConditionsError):
        write_ic_file(tmp_path / "bad.hdf5", bad)
    assert not (tmp_path / "bad.hdf5").exists()
