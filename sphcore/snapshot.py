"""Snapshots in SWIFT's HDF5 layout, so that ``swiftsimio.load()`` and yt's SWIFT frontend read them unmodified.

Layout (as SWIFT's ``single_io.c`` / ``common_io.c`` write it): ``Header``, ``Cosmology``, ``Units`` and
``InternalCodeUnits``, ``Parameters`` ("Section:key" string attributes), ``HydroScheme``, ``SubgridScheme``,
``Policy``, ``RuntimePars``, ``Code`` and ``PartType0`` with one dataset per written field, each carrying
SWIFT's unit attributes. Numeric attributes are always arrays (length 1 for scalars), strings fixed-length.
Values are stored in internal units, exactly as SWIFT does; the unit attributes say how to convert them.
"""
from __future__ import annotations

import contextlib
import os
import platform
import socket
import tempfile
import time as _time

import h5py
import numpy as np

from .fields import DIMENSIONLESS, UNIT_SYMBOLS, FieldSpec


class SnapshotError(ValueError):
    """A file given as a snapshot that is not a readable snapshot (one line, exit status 2)."""
from .particles import ParticleSet
from .provenance import code_version, git_revision
from .units import UnitSystem

#: Number of particle types in SWIFT's headers (gas, DM, background DM, sinks, stars, black holes, neutrinos).
SWIFT_TYPE_COUNT = 7

_CGS_SYMBOLS = {"M": "g", "L": "cm", "t": "s", "I": "A", "T": "K"}
_REQUIRED_HYDRO_KEYS = ("Scheme", "Kernel function", "Adiabatic index")
# YAML sections whose presence switches on a SWIFT engine policy.
_POLICY_SECTIONS = {"self gravity": "Gravity", "external gravity": "ExternalPotential",
                    "cooling": "Cooling", "feedback": "Feedback"}


def snapshot_name(basename: str, index: int) -> str:
    """SWIFT's snapshot file name: ``<basename>_<index:04d>.hdf5``."""
    return f"{basename}_{index:04d}.hdf5"


@contextlib.contextmanager
def open_atomic(path, overwrite: bool = False):
    """Yield an ``h5py.File`` open on a temporary name beside ``path``, renamed to ``path`` on success.

    The file is closed and fsync'ed before the rename; on any error the temporary file is removed and
    ``path`` is untouched. An existing ``path`` is replaced only when ``overwrite`` is true.
    """
    path = os.fspath(path)
    if os.path.exists(path) and not overwrite:
        raise FileExistsError(f"{path} already exists; remove it or run with --overwrite to replace it")
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            yield f
        _fsync(tmp, os.O_RDONLY)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))


def write_snapshot(path, particles: ParticleSet, *, time: float, step: int, units: UnitSystem,
                   parameters: dict, hydro_scheme: dict, run_name: str = "sph",
                   overwrite: bool = False, extra_header: dict | None = None) -> None:
    """Write one SWIFT-format snapshot of ``particles`` at ``time`` (internal units) after ``step``.

    parameters    the run's full resolved configuration, ``{section: {key: value}}``, written as
                  ``Parameters`` attributes "Section:key" with string values
    hydro_scheme  ``HydroScheme`` attributes: must hold "Scheme", "Kernel function" and
                  "Adiabatic index", plus every scheme parameter (SWIFT's names, e.g. "Kernel eta",
                  "CFL parameter", "Alpha viscosity"); "Dimension" is added from the particles
    extra_header  additional ``Header`` attributes
    Every field of ``particles.specs`` with a ``snapshot_name`` becomes ``PartType0/<snapshot_name>``,
    and SWIFT's fields that no field writes are derived from the fields (:data:`SWIFT_DERIVED_FIELDS`).
    """
    missing = [k for k in _REQUIRED_HYDRO_KEYS if k not in hydro_scheme]
    if missing:
        raise ValueError(f"hydro_scheme lacks {missing}; a snapshot's HydroScheme needs {list(_REQUIRED_HYDRO_KEYS)}")
    written = _written_fields(particles)
    with open_atomic(path, overwrite) as f:
        _set_attrs(f.create_group("Header"), {**_header(particles, time, step, run_name), **(extra_header or {})})
        _set_attrs(f.create_group("Cosmology"), {"Cosmological run": np.array([0], np.int32)})
        _set_attrs(f.create_group("Units"), units.swift_attributes())
        _set_attrs(f.create_group("InternalCodeUnits"), units.swift_attributes())
        _set_attrs(f.create_group("Parameters"), flatten_parameters(parameters))
        _set_attrs(f.create_group("HydroScheme"), {**hydro_scheme, "Dimension": np.array([particles.dim], np.int32)})
        f.create_group("SubgridScheme")
        policy = {"hydro": 1, "cosmological integration": 0}
        policy.update({name: int(section in parameters) for name, section in _POLICY_SECTIONS.items()})
        _set_attrs(f.create_group("Policy"), {k: np.array([v], np.int32) for k, v in policy.items()})
        periodic = particles.periodic[:particles.dim]
        _set_attrs(f.create_group("RuntimePars"), {
            "PeriodicBoundariesOn": np.array([int(periodic.all())], np.int32),
            "PeriodicAxes": particles.periodic.astype(np.int32)})
        _set_attrs(f.create_group("Code"), {
            "Code": "SWIFT", "Code Version": code_version(), "Git Revision": git_revision(),
            "Git Branch": "unknown", "Git Date": "unknown", "Configuration options": "sphpkg",
            "CFLAGS": "", "Compiler Name": platform.python_implementation(),
            "Compiler Version": platform.python_version(), "HDF5 library version": h5py.version.hdf5_version})
        gas = f.create_group("PartType0")
        _set_attrs(gas, {"NumberOfParticles": np.array([particles.n], np.int64)})
        f["GasParticles"] = h5py.SoftLink("/PartType0")
        for name, spec in written:
            dset = gas.create_dataset(spec.snapshot_name, data=particles[name])
            _set_attrs(dset, _dataset_unit_attributes(spec, units))
        gamma = float(hydro_scheme["Adiabatic index"])
        for name, description, unit_of, needs, derive in SWIFT_DERIVED_FIELDS:
            if name not in gas and all(particles.has(n) for n in needs):
                spec = FieldSpec(name, units=unit_of(gamma), snapshot_name=name, description=description)
                dset = gas.create_dataset(name, data=derive(particles, gamma))
                _set_attrs(dset, _dataset_unit_attributes(spec, units))


def read_snapshot(path) -> dict:
    """Read a SWIFT-format snapshot with plain h5py (for plotting and tests).

    Returns ``{"fields": {SWIFT dataset name: array}, "header": {...}, "units": {...},
    "parameters": {"Section:key": str}, "hydro_scheme": {...}, "runtime": {...}}``; length-1 attributes are unwrapped
    to scalars and strings decoded. Field values are in the file's (internal) units.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"snapshot {path} not found")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise SnapshotError(f"snapshot {path}: not a readable HDF5 file ({exc})") from None
    with f:
        out = {key: _read_attrs(f[group]) if group in f else {}
               for key, group in (("header", "Header"), ("units", "Units"),
                                  ("parameters", "Parameters"), ("hydro_scheme", "HydroScheme"),
                               ("runtime", "RuntimePars"))}
        out["fields"] = {name: dset[...] for name, dset in f["PartType0"].items()} if "PartType0" in f else {}
    return out


SWIFT_DERIVED_FIELDS = (
    ("Entropies", "Co-moving entropies of the particles",
     lambda gamma: {"M": 1.0 - gamma, "L": 3.0 * gamma - 1.0, "t": -2},
     ("u", "rho"), lambda p, gamma: (gamma - 1.0) * p.u * p.rho ** (1.0 - gamma)),
    ("ViscosityParameters", "Viscosity coefficient (alpha_visc) of the particles, multiplied by "
                            "the Balsara switch",
     lambda gamma: DIMENSIONLESS, ("alpha_V", "b"), lambda p, gamma: p["alpha_V"] * p["b"]),
)
"""SWIFT's fields derived where no field of the scheme writes them, with SWIFT's meanings:
``Entropies`` A = (gamma - 1) u rho^(1 - gamma) (SWIFT's density-energy schemes write it from u and
rho), ``ViscosityParameters`` = alpha_V times the Balsara factor b (as SWIFT's SPHENIX writes it)."""


def flatten_parameters(parameters: dict) -> dict:
    """``{section: {key: value}}`` to SWIFT's ``{"Section:key": "value"}`` (nested sections joined by ':')."""
    flat = {}
    for key, value in parameters.items():
        if isinstance(value, dict):
            flat.update({f"{key}:{k}": v for k, v in flatten_parameters(value).items()})
        elif isinstance(value, (list, tuple)):
            flat[str(key)] = "[" + ", ".join(str(v) for v in value) + "]"
        else:
            flat[str(key)] = str(value)
    return flat


def _written_fields(particles: ParticleSet) -> list:
    written, seen = [], {}
    for name, spec in particles.specs.items():
        if spec.snapshot_name is None:
            continue
        if spec.snapshot_name in seen:
            raise ValueError(f"fields {seen[spec.snapshot_name]!r} and {name!r} both write "
                             f"PartType0/{spec.snapshot_name}; give one of them another snapshot_name")
        if not spec.description:
            raise ValueError(f"field {name!r} is written as PartType0/{spec.snapshot_name} "
                             f"but has no description; every output field needs one")
        seen[spec.snapshot_name] = name
        written.append((name, spec))
    return written


def _header(particles: ParticleSet, time: float, step: int, run_name: str) -> dict:
    num = np.zeros(SWIFT_TYPE_COUNT, np.int64)
    num[0] = particles.n
    can_have = np.zeros(SWIFT_TYPE_COUNT, np.int32)
    can_have[0] = 1
    return {
        "BoxSize": np.asarray(particles.box_size, np.float64),
        "Time": np.array([time], np.float64),
        "Dimension": np.array([particles.dim], np.int32),
        "Redshift": np.array([0.0]),
        "Scale-factor": np.array([1.0]),
        "Code": "SWIFT",
        "RunName": run_name,
        "System": socket.gethostname(),
        "Snapshot date": _time.strftime("%H:%M:%S %Y-%m-%d %Z", _time.gmtime()),
        "SnapshotDate": _time.strftime("%H:%M:%S %Y-%m-%d %Z", _time.gmtime()),
        "Step": np.array([step], np.int64),
        "NumPart_ThisFile": num,
        "NumPart_Total": (num & 0xFFFFFFFF).astype(np.uint32),
        "NumPart_Total_HighWord": (num >> 32).astype(np.uint32),
        "TotalNumberOfParticles": num,
        "NumPartTypes": np.array([SWIFT_TYPE_COUNT], np.int32),
        "CanHaveTypes": can_have,
        "MassTable": np.zeros(SWIFT_TYPE_COUNT),
        "Flag_Entropy_ICs": np.zeros(SWIFT_TYPE_COUNT, np.uint32),
        "NumFilesPerSnapshot": np.array([1], np.int32),
        "ThisFile": np.array([0], np.int32),
        "OutputType": "FullVolume",
        "SelectOutput": "Default",
    }


def _dataset_unit_attributes(spec, units: UnitSystem) -> dict:
    """SWIFT's per-dataset attributes. Non-cosmological run (a = 1); the a-scale exponent follows SWIFT's
    default rule (the length exponent), so comoving and physical values coincide."""
    exponents = {s: spec.unit_exponent(s) for s in UNIT_SYMBOLS}
    a_exponent = exponents["L"]
    factor = units.cgs_factor(exponents)
    attrs = {f"U_{s} exponent": np.array([e], np.float32) for s, e in exponents.items()}
    attrs.update({
        "h-scale exponent": np.array([0.0], np.float32),
        "a-scale exponent": np.array([a_exponent], np.float32),
        "Expression for physical CGS units": _cgs_expression(exponents, a_exponent),
        "Conversion factor to CGS (not including cosmological corrections)": np.array([factor]),
        "Conversion factor to physical CGS (including cosmological corrections)": np.array([factor]),
        "Property can be converted to comoving": np.array([1], np.int32),
        "Value stored as physical": np.array([0], np.int32),
        "Description": spec.description,
        "Lossy compression filter": "None",
        "Is Compressed": np.array([0], np.int32),
    })
    return attrs


def _cgs_expression(exponents: dict, a_exponent: float) -> str:
    """SWIFT's unit string, e.g. ``"a^-3 U_M U_L^-3  [ g cm^-3 ]"``; ``"[ - ] "`` when dimensionless."""
    if not any(exponents.values()):
        return "[ - ] "

    def power(symbol, e):
        return symbol if e == 1 else f"{symbol}^{int(e)}" if float(e).is_integer() else f"{symbol}^{e:7.4f}"

    a_part = power("a", a_exponent) + " " if a_exponent else ""
    internal = " ".join(power(f"U_{s}", e) for s, e in exponents.items() if e)
    cgs = " ".join(power(_CGS_SYMBOLS[s], e) for s, e in exponents.items() if e)
    return f"{a_part}{internal}  [ {cgs} ]"


def _attr_value(value):
    """SWIFT's attribute types: strings as fixed-length bytes, numbers (and bools) as 1-D arrays."""
    if isinstance(value, (str, bytes)):
        return np.bytes_(value.encode() if isinstance(value, str) else value)
    arr = np.atleast_1d(np.asarray(value))
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"cannot store {value!r} as an HDF5 attribute (numbers or strings only)")
    return arr.astype(np.int32) if arr.dtype.kind == "b" else arr


def _set_attrs(obj, attrs: dict) -> None:
    for name, value in attrs.items():
        obj.attrs[name] = _attr_value(value)


def _read_attrs(obj) -> dict:
    out = {}
    for name, value in obj.attrs.items():
        if isinstance(value, bytes):
            value = value.decode()
        elif isinstance(value, np.ndarray) and value.size == 1:
            value = value.item()
        out[name] = value
    return out


def _fsync(path: str, flags: int) -> None:
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
