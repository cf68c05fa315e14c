"""The memory a run will hold, estimated before any particle exists, and the memory this machine has.

:func:`estimate_memory` adds up, per particle, what a run keeps: the particle fields that the core,
the scheme and the effects declare, the initial conditions the run holds, the tree with its sort
keys, and the per-step scratch arrays; per thread, the neighbour lists of the loops; under MPI,
each rank's view (its particles plus copies of its neighbours') and the snapshot gather on rank 0.
:func:`check_memory` refuses a run whose estimate exceeds :func:`available_memory` (MemAvailable of
/proc/meminfo, or what a cgroup limit leaves if that is lower), before anything is allocated.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from .run_errors import RunError

#: Bytes per particle of the initial conditions the run keeps: x and v (3 float64 each), m, u, h
#: (float64) and ids (int64).
IC_BYTES = 10 * 8
#: Bytes per particle of the tree: 2 nodes per particle of 72 bytes each (6 box bounds and H_max as
#: float64, 4 int32), the leaf, group and per-particle index arrays (4 int32), the kept Morton keys
#: (uint64) and the sort's order and H arrays (int64, float64).
TREE_BYTES = 2 * 72 + 4 * 4 + 3 * 8
#: Bytes per particle of the scratch arrays of one step when every particle is active: the active
#: index list (int32), time-steps, bins and their integer lengths (4 x 8), the integrator's masks
#: and bins (4 x 1), and the copy of one vector field that a re-sort permutes through (24).
STEP_BYTES = 4 + 4 * 8 + 4 + 24
#: Per thread: candidate particles of one group's tree walk (4 float64 each), a neighbour list
#: entry (int32 index, float64 r^2, 3 float64 dx) for each; the candidates are taken as
#: CANDIDATES_PER_NEIGHBOUR times the kernel's neighbour number.
CANDIDATE_BYTES, NEIGHBOUR_BYTES, CANDIDATES_PER_NEIGHBOUR = 4 * 8, 4 + 8 + 24, 16
#: Under MPI a rank's view holds at most as many copies of other ranks' particles as its own.
VIEW_COPIES = 1.0
#: Rank 0 gathers every particle for a snapshot or restart file: packed rows received, unpacked
#: arrays, and the gathered particle set (3 copies of the fields).
GATHER_COPIES = 3


@dataclass
class MemoryEstimate:
    """Bytes a run will hold, by part; ``particles`` is the run's total particle count."""

    particles: int
    parts: dict[str, int] = field(default_factory=dict)

    @property
    def total(self) -> int:
        return sum(self.parts.values())

    def describe(self) -> str:
        """'1.78 PiB for 5e+14 particles (particle fields 1.1 PiB, ...)'."""
        listed = ", ".join(f"{name} {format_bytes(b)}" for name, b in self.parts.items() if b)
        return f"{format_bytes(self.total)} for {self.particles:.4g} particles ({listed})"


class MemoryLimitError(RunError):
    """A run whose memory estimate exceeds the memory available."""


def format_bytes(n: float) -> str:
    """'1.5 GiB': binary units, three significant digits."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024.0
    raise AssertionError("unreachable")


def field_bytes(specs) -> int:
    """Bytes per particle of the fields ``specs`` (FieldSpec: dtype and components)."""
    import numpy as np
    return sum(np.dtype(s.dtype).itemsize * s.components for s in specs)


def estimate_memory(n: int, field_specs, *, neighbour_number: float, threads: int = 1,
                    ranks: int = 1) -> MemoryEstimate:
    """The memory of a run of ``n`` particles in all whose particles carry ``field_specs`` (core,
    scheme and effects' FieldSpecs), on ``threads`` OpenMP threads per rank and ``ranks`` MPI ranks
    in all; ``neighbour_number`` is the kernel's N_ngb."""
    per_field = field_bytes(field_specs)
    view = 1.0 + (VIEW_COPIES if ranks > 1 else 0.0)
    parts = {
        "particle fields": math.ceil(n * view * per_field),
        "initial conditions": n * IC_BYTES,
        "tree": math.ceil(n * view * TREE_BYTES),
        "step scratch": math.ceil(n * view * STEP_BYTES),
        "neighbour lists": math.ceil(ranks * threads * CANDIDATES_PER_NEIGHBOUR * neighbour_number
                                     * (CANDIDATE_BYTES + NEIGHBOUR_BYTES)),
    }
    if ranks > 1:
        parts["snapshot gather on rank 0"] = n * GATHER_COPIES * per_field
    return MemoryEstimate(int(n), parts)


def _read_int(path: str) -> int | None:
    try:
        text = Path(path).read_text().split()[0]
    except (OSError, IndexError):
        return None
    return int(text) if text.isdigit() else None


def available_memory() -> tuple[int, str] | None:
    """(bytes, where from) of the memory a new allocation can get without swapping: MemAvailable of
    /proc/meminfo, or the room a cgroup limit leaves (limit - usage) if that is lower; None where
    neither can be read (not Linux)."""
    found = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                found.append((int(line.split()[1]) * 1024, "MemAvailable in /proc/meminfo"))
    except (OSError, ValueError, IndexError):
        pass
    for limit, usage in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                         ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                          "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        cap, used = _read_int(limit), _read_int(usage)
        if cap is not None and used is not None and cap < 2 ** 60:
            found.append((max(cap - used, 0), f"the cgroup limit {limit} less its usage"))
    return min(found) if found else None


def planned_particles(scene) -> tuple[int, str] | None:
    """(number of particles, where it comes from) of a validated scene, found without making or
    reading the particles: the generator's count, or the length of the IC file's gas positions;
    None for a file that cannot be read (reading it then reports why)."""
    from . import problems

    ic = scene.sections["InitialConditions"]
    if ic.get("generator"):
        module = problems.get_problem(ic["generator"])
        options = problems.scene_options(module, ic)
        shown = ", ".join(f"{k} = {v!r}" for k, v in options.items())
        return (problems.particle_count(module, ic["dimension"], options),
                f"generator {module.NAME!r} in {ic['dimension']}D ({shown})")
    import h5py
    path = Path(ic["file_name"])
    if not path.is_absolute() and not path.exists():
        path = Path(scene.path).parent / path
    try:
        with h5py.File(path, "r") as f:
            return int(f["PartType0/Coordinates"].shape[0]), f"IC file {path}"
    except (OSError, KeyError, IndexError, TypeError, ValueError):
        return None


def scene_memory(scene, *, threads: int = 1, ranks: int = 1) -> tuple[MemoryEstimate, str] | None:
    """The :func:`estimate_memory` of a validated scene and where its particle count comes from
    (None when the count cannot be known before reading the IC file)."""
    from .effects import effect_classes
    from .fields import CORE_FIELDS
    from .kernels import KernelFunction
    from .scheme import get_scheme

    planned = planned_particles(scene)
    if planned is None:
        return None
    sph, ic = scene.sections["SPH"], scene.sections["InitialConditions"]
    specs = list(CORE_FIELDS) + list(get_scheme(scene.scheme_name).fields)
    for name, cls in effect_classes().items():
        if name in scene.sections:
            specs += list(cls.fields)
    dim = ic.get("dimension", 3)
    n_ngb = KernelFunction(sph["kernel"], dim, sph["resolution_eta"]).neighbour_number(sph["resolution_eta"])
    return estimate_memory(planned[0], specs, neighbour_number=n_ngb, threads=threads, ranks=ranks), planned[1]


def check_memory(estimate: MemoryEstimate, what: str, share: float = 1.0, available=None) -> None:
    """Raise MemoryLimitError when the ``share`` of ``estimate`` that this machine holds (its MPI
    ranks' fraction of the launch) exceeds ``available`` ((bytes, source), by default
    :func:`available_memory`); ``what`` names where the particle count came from."""
    available = available if available is not None else available_memory()
    needed = estimate.total * share
    if available is None or needed <= available[0]:
        return
    here = f"; {format_bytes(needed)} of it on this machine" if share < 1.0 else ""
    raise MemoryLimitError(f"{what}: the run would need about {estimate.describe()}{here}, but only "
                           f"{format_bytes(available[0])} is available ({available[1]}); use fewer "
                           f"particles or a machine with more memory")
