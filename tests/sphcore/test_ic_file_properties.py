"""Property test: whatever an HDF5 file holds, the IC reader returns valid initial conditions or
raises InitialConditionsError with a message; never another exception or a traceback."""
import h5py
import numpy as np
import pytest

from sphcore.initial_conditions import InitialConditionsError
from sphcore.ic_file import read_ic_file

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

NAMES = ["Coordinates", "Velocities", "Masses", "SmoothingLength", "InternalEnergy", "ParticleIDs",
         "SmoothingLengths", "InternalEnergies", "Density"]
VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.integers(min_value=-2 ** 40, max_value=2 ** 40))


@st.composite
def ic_files(draw):
    n = draw(st.integers(min_value=0, max_value=6))
    header = draw(st.dictionaries(st.sampled_from(["BoxSize", "NumPart_Total", "Dimension",
                                                   "Flag_Entropy_ICs", "MassTable", "Other"]),
                                  st.lists(VALUES, min_size=0, max_size=6), max_size=6))
    datasets = {}
    for name in draw(st.lists(st.sampled_from(NAMES), max_size=len(NAMES), unique=True)):
        rows = draw(st.sampled_from([n, max(n - 1, 0), n + 1]))
        cols = draw(st.sampled_from([None, 1, 3, 2]))
        shape = (rows,) if cols is None else (rows, cols)
        values = draw(st.lists(VALUES, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
        datasets[name] = np.array(values, dtype=np.float64).reshape(shape)
    has_gas = draw(st.booleans())
    return header, datasets, has_gas


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(spec=ic_files())
def test_ic_reader_never_crashes(tmp_path, spec):
    header, datasets, has_gas = spec
    path = tmp_path / "ics.hdf5"
    with h5py.File(path, "w") as f:
        h = f.create_group("Header")
        for key, value in header.items():
            h.attrs[key] = np.array(value, dtype=np.float64)
        if has_gas:
            g = f.create_group("PartType0")
            for name, data in datasets.items():
                g.create_dataset(name, data=data)
    try:
        ics = read_ic_file(path)
    except InitialConditionsError as exc:
        assert str(exc) and "\n" not in str(exc)
    else:
        ics.validate()
