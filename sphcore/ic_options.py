"""SWIFT's ``InitialConditions`` options applied to loaded initial conditions, in SWIFT's order.

1. ``remap_ids``: the gas particles get the ids 1..N in file order (SWIFT numbers dark matter
   first, then gas; without dark matter the gas starts at 1).
2. ``replicate: R``: the box is copied R times along each axis (R^3 copies in 3D; R^d along the
   d axes of a d-dimensional run) and the box grows by R. Copy c = i R^2 + j R + k (axes x, y, z)
   is shifted by (i Lx, j Ly, k Lz), as in SWIFT. SWIFT keeps every copy's ids unchanged; ids
   must be unique here, so copy c adds c times the span of the original ids (ids 1..N become
   1..R^d N in copy order, which is what SWIFT gives with ``remap_ids`` applied after copying).
3. ``shift: [dx, dy, dz]``: added to every position (internal units).
4. Along a periodic axis every position is wrapped into [0, L), as SWIFT does when it sorts the
   particles into cells (a row of particles at x = L lands on x = 0).
"""
from __future__ import annotations

import numpy as np

from .initial_conditions import InitialConditions

__all__ = ["apply_ic_options", "wrap_periodic"]


def remap_ids(ics: InitialConditions) -> None:
    """Ids 1..N in the order of the particles."""
    ics.ids = np.arange(1, ics.n + 1, dtype=np.int64)


def replicate(ics: InitialConditions, copies: int) -> None:
    """The box and its particles copied ``copies`` times along each of the run's axes."""
    if copies == 1:
        return
    box = np.asarray(ics.box_size, dtype=np.float64)
    grid = [range(copies) if axis < ics.dim else range(1) for axis in range(3)]
    offsets = np.array([(i, j, k) for i in grid[0] for j in grid[1] for k in grid[2]], np.float64)
    count = len(offsets)
    span = int(ics.ids.max() - ics.ids.min() + 1) if ics.n else 0
    ics.x = (ics.x[None, :, :] + (offsets * box)[:, None, :]).reshape(-1, 3)
    for name in ("v", "m", "u", "h"):
        value = getattr(ics, name)
        setattr(ics, name, np.tile(value, (count,) + (1,) * (value.ndim - 1)))
    ics.ids = (ics.ids[None, :] + span * np.arange(count, dtype=np.int64)[:, None]).reshape(-1)
    scale = np.ones(3)
    scale[:ics.dim] = copies
    ics.box_size = box * scale


def wrap_periodic(ics: InitialConditions) -> None:
    """Positions along the periodic axes wrapped into [0, L)."""
    for axis in range(ics.dim):
        if ics.periodic[axis]:
            length = float(ics.box_size[axis])
            wrapped = np.mod(ics.x[:, axis], length)
            wrapped[wrapped >= length] = 0.0     # mod of a tiny negative number rounds up to L
            ics.x[:, axis] = wrapped


def apply_ic_options(ics: InitialConditions, options: dict) -> InitialConditions:
    """``remap_ids``, ``replicate`` and ``shift`` of a validated ``InitialConditions`` section
    applied to ``ics`` (changed in place and returned), then the periodic wrap."""
    if options.get("remap_ids"):
        remap_ids(ics)
    replicate(ics, options.get("replicate", 1))
    shift = np.asarray(options.get("shift", (0.0, 0.0, 0.0)), dtype=np.float64)
    if np.any(shift[:ics.dim] != 0):
        ics.x = ics.x.copy()
        ics.x[:, :ics.dim] += shift[:ics.dim]
    wrap_periodic(ics)
    return ics
