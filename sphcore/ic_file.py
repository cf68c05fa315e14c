"""Initial conditions from SWIFT/GADGET-style HDF5 files (and writing them).

Reads ``Header`` (BoxSize, Dimension, Flag_Entropy_ICs, NumPart_Total, MassTable), ``PartType0``
(Coordinates, Velocities, Masses or MassTable[0], SmoothingLength(s), InternalEnergy/InternalEnergies,
ParticleIDs) and the optional ``Units`` group, converting to the run's internal units as SWIFT does.
With ``Flag_Entropy_ICs`` set, ``InternalEnergy`` holds entropies (SWIFT reads the same dataset), and
the ICs say so (``InitialConditions.entropy``).
Every failure is one :class:`InitialConditionsError` line naming the file, the dataset or attribute, and
the fix.
"""
from __future__ import annotations

import os

import h5py
import numpy as np

from .fields import DIMENSIONLESS, LENGTH, MASS, SPECIFIC_ENERGY, VELOCITY
from .ic_options import wrap_periodic
from .initial_conditions import InitialConditions, InitialConditionsError
from .snapshot import open_atomic
from .units import UnitSystem

# dataset names accepted for each field (first one is what write_ic_file writes), and their units
_DATASETS = {
    "x": (("Coordinates",), LENGTH),
    "v": (("Velocities",), VELOCITY),
    "m": (("Masses",), MASS),
    "h": (("SmoothingLength", "SmoothingLengths"), LENGTH),
    "u": (("InternalEnergy", "InternalEnergies"), SPECIFIC_ENERGY),
    "ids": (("ParticleIDs",), DIMENSIONLESS),
}
_GADGET_TYPE_COUNT = 6


def read_ic_file(path, *, dim: int | None = None, periodic=True, units: UnitSystem | None = None,
                 smoothing_length_scaling: float = 1.0, part: tuple[int, int] = (0, 1),
                 clean_h_eta: float | None = None) -> InitialConditions:
    """Read and validate gas initial conditions; positions along periodic axes are wrapped into the
    box, as SWIFT does.

    dim                       run dimension; ``None`` takes Header/Dimension (default 3)
    periodic                  bool or per-axis bools (unused axes are forced open)
    units                     the run's internal units; if the file has a ``Units`` group, values are
                              converted from it (``None``: the file's values are taken as they are)
    smoothing_length_scaling  factor applied to the file's h (SWIFT's InitialConditions:smoothing_length_scaling)
    part                      (k, parts): read only the k-th of `parts` equal contiguous slices of the
                              particles (an MPI rank's share; the others are never loaded)
    clean_h_eta               SWIFT's InitialConditions:cleanup_smoothing_lengths: smoothing lengths that
                              are zero, not finite or above a quarter of the smallest box side become
                              clean_h_eta times the mean particle spacing (the h iteration converges
                              from there)
    """
    path = os.fspath(path)
    src = f"IC file {path}"
    if not os.path.exists(path):
        raise InitialConditionsError(f"{src}: file not found (relative paths start from {os.getcwd()}); "
                                     f"check InitialConditions:file_name")
    if os.path.isdir(path) or not h5py.is_hdf5(path):
        raise InitialConditionsError(f"{src}: not an HDF5 file; ICs must be SWIFT/GADGET HDF5 "
                                     f"(GADGET binary formats are not supported)")
    try:
        with h5py.File(path, "r") as f:
            ics = _read(f, src, dim, periodic, units, smoothing_length_scaling, part, clean_h_eta)
    except OSError as err:
        raise InitialConditionsError(f"{src}: cannot be read as HDF5 ({err})") from None
    wrap_periodic(ics)
    ics.validate()
    return ics


def write_ic_file(path, ics: InitialConditions, *, units: UnitSystem | None = None,
                  overwrite: bool = False) -> None:
    """Write ``ics`` (validated first) in SWIFT's IC layout; ``units`` adds a ``Units`` group."""
    ics.validate()
    n = ics.n
    num = np.zeros(_GADGET_TYPE_COUNT, np.int64)
    num[0] = n
    header = {
        "BoxSize": np.asarray(ics.box_size, np.float64),
        "Dimension": np.array([ics.dim], np.int32),
        "NumPart_ThisFile": num,
        "NumPart_Total": (num & 0xFFFFFFFF).astype(np.uint32),
        "NumPart_Total_HighWord": (num >> 32).astype(np.uint32),
        "MassTable": np.zeros(_GADGET_TYPE_COUNT),
        "Flag_Entropy_ICs": np.zeros(_GADGET_TYPE_COUNT, np.uint32),
        "NumFilesPerSnapshot": np.array([1], np.int32),
        "Time": np.array([0.0]),
    }
    with open_atomic(path, overwrite) as f:
        f.create_group("Header").attrs.update(header)
        f.create_group("RuntimePars").attrs["PeriodicBoundariesOn"] = np.array(
            [int(np.all(ics.periodic[:ics.dim]))], np.int32)
        if units is not None:
            f.create_group("Units").attrs.update(units.swift_attributes())
        gas = f.create_group("PartType0")
        for field, (names, _) in _DATASETS.items():
            gas.create_dataset(names[0], data=getattr(ics, field))


def _header_int(header, key: str, src: str, index: int = 0) -> int:
    """An integer Header attribute (first or given element), or a one-line error naming it."""
    values = np.ravel(np.asarray(header[key]))
    try:
        value = float(values[index])
    except (IndexError, TypeError, ValueError):
        raise InitialConditionsError(f"{src}: attribute 'Header/{key}' has no usable value at index {index}; "
                                     f"expected an integer") from None
    if not np.isfinite(value) or value != int(value) or abs(value) > 2 ** 62:
        raise InitialConditionsError(f"{src}: attribute 'Header/{key}' = {value!r} is not an integer")
    return int(value)


def share(n: int, part: tuple[int, int]) -> slice:
    """The k-th of `parts` near-equal contiguous slices of range(n)."""
    k, parts = part
    return slice(n * k // parts, n * (k + 1) // parts)


def _read(f, src, dim, periodic, units, h_scaling, part=(0, 1), clean_h_eta=None) -> InitialConditions:
    for group, what in (("Header", "BoxSize and NumPart_Total"), ("PartType0", "the gas particles")):
        if group not in f:
            raise InitialConditionsError(f"{src}: no '{group}' group; a SWIFT/GADGET IC file needs "
                                         f"{group} with {what}")
    header = f["Header"].attrs

    if "BoxSize" not in header:
        raise InitialConditionsError(f"{src}: attribute 'Header/BoxSize' is missing; add the box side "
                                     f"length(s) (a scalar or 3 values)")
    box = np.ravel(np.asarray(header["BoxSize"], dtype=float))
    if box.size not in (1, 3):
        raise InitialConditionsError(f"{src}: 'Header/BoxSize' has {box.size} values; give 1 (cubic) or 3")
    box = np.broadcast_to(box, (3,)).copy()

    file_dim = _header_int(header, "Dimension", src) if "Dimension" in header else None
    if file_dim is not None and file_dim not in (1, 2, 3):
        raise InitialConditionsError(f"{src}: 'Header/Dimension' is {file_dim}; it must be 1, 2 or 3")
    if dim is not None and file_dim is not None and dim != file_dim:
        raise InitialConditionsError(f"{src}: 'Header/Dimension' is {file_dim} but the run is {dim}D; "
                                     f"fix the file or the run's dimension")
    dim = dim or file_dim or 3

    entropy = "Flag_Entropy_ICs" in header and bool(_header_int(header, "Flag_Entropy_ICs", src))
    if "NumFilesPerSnapshot" in header and _header_int(header, "NumFilesPerSnapshot", src) > 1:
        raise InitialConditionsError(f"{src}: ICs split over several files are not supported "
                                     f"('Header/NumFilesPerSnapshot' > 1); merge them into one file")

    gas = f["PartType0"]
    if "Coordinates" not in gas:
        raise InitialConditionsError(f"{src}: dataset 'PartType0/Coordinates' is missing; positions are required")
    n = gas["Coordinates"].shape[0] if gas["Coordinates"].ndim else 0
    if "NumPart_Total" in header:
        total = _header_int(header, "NumPart_Total", src)
        if "NumPart_Total_HighWord" in header:
            total += _header_int(header, "NumPart_Total_HighWord", src) << 32
        if total != n:
            raise InitialConditionsError(f"{src}: 'Header/NumPart_Total[0]' says {total} gas particles but "
                                         f"PartType0/Coordinates has {n}; fix the header count")

    mass_table = np.ravel(np.asarray(header["MassTable"], dtype=float)) if "MassTable" in header else np.zeros(1)
    if mass_table.size == 0:
        mass_table = np.zeros(1)
    data = {}
    mine = share(n, part)
    for field, (names, _) in _DATASETS.items():
        name = next((nm for nm in names if nm in gas), None)
        if name is None and field == "m" and mass_table[0] > 0:
            data["m"] = np.full(mine.stop - mine.start, float(mass_table[0]))
            continue
        if name is None:
            alt = " (or Header/MassTable[0] > 0 for equal masses)" if field == "m" else ""
            raise InitialConditionsError(f"{src}: dataset 'PartType0/{names[0]}' is missing{alt}; "
                                         f"it is required for every gas particle")
        data[field] = _dataset(gas[name], f"PartType0/{name}", n, field in ("x", "v"), src, mine)

    if not np.issubdtype(data["ids"].dtype, np.integer):
        raise InitialConditionsError(f"{src}: 'PartType0/ParticleIDs' has dtype {data['ids'].dtype}; "
                                     f"particle IDs must be integers")
    data["ids"] = data["ids"].astype(np.int64)
    data["h"] = data["h"] * float(h_scaling)
    if clean_h_eta is not None and n:
        spacing = (np.prod(box[:dim]) / n) ** (1.0 / dim)
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(data["h"]) | (data["h"] <= 0) | (data["h"] > 0.25 * box[:dim].min())
        data["h"][bad] = clean_h_eta * spacing

    if units is not None and "Units" in f:
        try:
            file_units = UnitSystem.from_swift_attributes(f["Units"].attrs, src)
        except ValueError as err:
            raise InitialConditionsError(str(err)) from None
        same = all(np.isclose(file_units.cgs_factor({s: 1}), units.cgs_factor({s: 1}), rtol=1e-12, atol=0)
                   for s in ("M", "L", "t"))
        if entropy and not same:
            raise InitialConditionsError(f"{src}: entropy ICs ('Header/Flag_Entropy_ICs' = 1) in units other than "
                                         f"the run's InternalUnitSystem; write them in the run's units")
        for field, (_, exponents) in _DATASETS.items():
            if exponents:
                data[field] = data[field] * (file_units.cgs_factor(exponents) / units.cgs_factor(exponents))
        box = box * (file_units.length / units.length)

    per = np.zeros(3, dtype=bool)
    per[:dim] = np.broadcast_to(np.ravel(np.asarray(periodic, dtype=bool))[:dim], (dim,))
    return InitialConditions(box_size=box, periodic=per, dim=dim, source=src, entropy=entropy, **data)


def _dataset(dset, name: str, n: int, vector: bool, src: str, rows: slice) -> np.ndarray:
    """Read rows of one dataset, checking it has one entry (vector: 3 components) per particle."""
    shape = dset.shape
    if len(shape) == 0 or shape[0] != n:
        count = shape[0] if len(shape) else "no"
        raise InitialConditionsError(f"{src}: '{name}' has {count} entries but PartType0/Coordinates has {n}; "
                                     f"every PartType0 dataset needs one entry per particle")
    if vector:
        if shape != (n, 3):
            raise InitialConditionsError(f"{src}: '{name}' has shape {shape}, expected ({n}, 3); "
                                         f"SWIFT stores 3 components, zero along unused axes")
        return dset[rows].astype(np.float64)
    if shape not in ((n,), (n, 1)):
        raise InitialConditionsError(f"{src}: '{name}' has shape {shape}, expected ({n},) or ({n}, 1)")
    arr = dset[rows].reshape(-1)
    return arr if np.issubdtype(arr.dtype, np.integer) else arr.astype(np.float64)
