"""Restart files: everything a run needs to continue exactly where it stopped.

A restart file (HDF5) holds every particle field, the Morton keys the current tree was built from
(so the resumed run rebuilds the identical tree), the time-line and output state, each effect's
state and the resolved scene. It is written to a temporary name, fsync'ed and renamed over
`<basename>.rst.hdf5`; the previous file is kept as `<basename>.rst.prev.hdf5`. A SHA-256 digest of
the contents is stored inside and checked on reading, so a truncated or corrupt file is detected and
the previous one used instead.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np

from .snapshot import open_atomic

FORMAT_VERSION = 1


class RestartError(RuntimeError):
    """No usable restart file."""


def restart_paths(folder: Path, basename: str) -> tuple[Path, Path]:
    return folder / f"{basename}.rst.hdf5", folder / f"{basename}.rst.prev.hdf5"


def _digest(arrays: dict, state_json: str) -> str:
    h = hashlib.sha256(state_json.encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write_restart(folder: Path, basename: str, arrays: dict, state: dict, keep_previous: bool = True) -> Path:
    """Write arrays (name -> numpy array) and a JSON-serialisable state atomically."""
    folder.mkdir(parents=True, exist_ok=True)
    path, prev = restart_paths(folder, basename)
    state_json = json.dumps(state, sort_keys=True)
    tmp = folder / f"{basename}.rst.new.hdf5"
    with open_atomic(tmp, overwrite=True) as f:
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["state"] = state_json
        f.attrs["sha256"] = _digest(arrays, state_json)
        g = f.create_group("arrays")
        for name, a in arrays.items():
            g.create_dataset(name, data=a)
    if path.exists() and keep_previous:
        path.replace(prev)
    tmp.replace(path)
    return path


def _read_one(path: Path) -> tuple[dict, dict]:
    with h5py.File(path, "r") as f:
        if int(f.attrs["format_version"]) != FORMAT_VERSION:
            raise RestartError(f"{path}: restart format {f.attrs['format_version']} is not {FORMAT_VERSION}")
        state_json = str(f.attrs["state"])
        arrays = {name: ds[()] for name, ds in f["arrays"].items()}
        stored = str(f.attrs["sha256"])
    if _digest(arrays, state_json) != stored:
        raise RestartError(f"{path}: checksum mismatch (corrupt or truncated restart file)")
    return arrays, json.loads(state_json)


def read_restart(folder: Path, basename: str, warn=print) -> tuple[dict, dict, Path]:
    """The newest valid restart: the current file, else the previous copy (with a message)."""
    path, prev = restart_paths(folder, basename)
    errors = []
    for candidate in (path, prev):
        if not candidate.exists():
            errors.append(f"{candidate}: not found")
            continue
        try:
            arrays, state = _read_one(candidate)
        except (OSError, KeyError, ValueError, RestartError) as exc:
            errors.append(f"{candidate}: unreadable ({exc})")
            continue
        if candidate == prev and errors:
            warn(f"sph: warning: {errors[0]}; continuing from the previous restart file {prev}")
        return arrays, state, candidate
    raise RestartError("no usable restart file: " + "; ".join(errors))
