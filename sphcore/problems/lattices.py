"""Regular lattices of equal-mass particles in 1, 2 or 3 dimensions, cut to a box region.

A region is ``[lo[k], hi[k])`` along each used axis k (its length gives the dimension); positions are
returned as float64 arrays of shape (N, 3) with zeros along unused axes, the convention of
:class:`sphcore.initial_conditions.InitialConditions`. Conventions:

* cubic lattice of ``n[k]`` cells along axis k: one point per cell centre,
  ``x_i = lo + (i + 1/2) (hi - lo)/n``, i = 0..n-1;
* BCC lattice of ``n[k]`` cells: the cubic lattice plus a second one shifted by half a cell along
  every axis, i.e. the cell centres and the cell corners ``lo + i (hi - lo)/n`` (2 prod(n) points);
* "points per side" p (the problem files' resolution): p cells for a cubic lattice, p/2 cells of
  each sub-lattice for a BCC one, so a unit cube holds p^3 or 2 (p/2)^3 points.

* glass (:mod:`.glass`): a relaxed glass of p[k] points along axis k; the spacing (hi - lo)/p
  must be the same on every axis, and the region is tiled with copies of one glass of g points per
  side, g the greatest common divisor of the p[k], scaled to a cube of side g times the spacing
  (SWIFT's tiling of its glass files).

Every point lies inside the region, and a region's lattice tiles periodically: copies of the
region placed side by side continue the lattice without gaps or doubled points (a glass too: it is
relaxed in a periodic box).
"""
from __future__ import annotations

import math

import numpy as np

from . import glass as _glass

LAYOUTS = ("cubic", "bcc", "glass")


def _axes(n, lo, hi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = np.atleast_1d(np.asarray(n))
    lo = np.atleast_1d(np.asarray(lo, dtype=float))
    hi = np.atleast_1d(np.asarray(hi, dtype=float))
    if not (len(n) == len(lo) == len(hi)) or not 1 <= len(n) <= 3:
        raise ValueError(f"lattice: n, lo and hi need one entry per used axis (1 to 3), got "
                         f"{n.tolist()}, {lo.tolist()}, {hi.tolist()}")
    if not np.issubdtype(n.dtype, np.integer) or np.any(n < 1):
        raise ValueError(f"lattice: cells per axis must be positive integers, got {n.tolist()}")
    if np.any(hi <= lo):
        raise ValueError(f"lattice: region needs hi > lo on every axis, got lo={lo.tolist()}, "
                         f"hi={hi.tolist()}")
    return n, lo, hi


def _grid(coords: list[np.ndarray]) -> np.ndarray:
    """All combinations of the per-axis coordinates, as (N, 3) with zero-padded unused axes."""
    mesh = np.meshgrid(*coords, indexing="ij")
    x = np.zeros((mesh[0].size, 3))
    for k, xk in enumerate(mesh):
        x[:, k] = xk.ravel()
    return x


def cubic(n, lo, hi) -> np.ndarray:
    """Cubic (square in 2D, uniform in 1D) lattice of ``n[k]`` cells per axis at cell centres.

    n: cells per used axis; lo, hi: region bounds (length units). Returns (prod(n), 3) positions.
    """
    n, lo, hi = _axes(n, lo, hi)
    a = (hi - lo) / n
    return _grid([lo[k] + (np.arange(n[k]) + 0.5) * a[k] for k in range(len(n))])


def bcc(n, lo, hi) -> np.ndarray:
    """Body-centred cubic lattice: cell centres and cell corners of ``n[k]`` cells per axis.

    n: cells per used axis of each sub-lattice; lo, hi: region bounds (length units).
    Returns (2 prod(n), 3) positions, the centre sub-lattice first.
    """
    n, lo, hi = _axes(n, lo, hi)
    a = (hi - lo) / n
    corners = _grid([lo[k] + np.arange(n[k]) * a[k] for k in range(len(n))])
    return np.concatenate([cubic(n, lo, hi), corners])


def glass_region(points_per_side, lo, hi, *, kernel: str = _glass.DEFAULT_KERNEL,
                 eta: float = 1.2348) -> np.ndarray:
    """A glass of ``points_per_side[k]`` points along axis k over [lo, hi): copies of one cached glass
    (kernel, eta: of its relaxation) scaled to cubic tiles. The spacing (hi - lo)/p must be equal
    on every axis. Returns (prod(p), 3) positions."""
    p = np.atleast_1d(np.asarray(points_per_side))
    _, lo, hi = _axes(p, lo, hi)
    spacing = (hi - lo) / p
    if not np.allclose(spacing, spacing[0], rtol=1e-12, atol=0.0):
        raise ValueError(f"lattice: a glass needs the same spacing along every axis, got "
                         f"{spacing.tolist()} for {p.tolist()} points over {(hi - lo).tolist()}")
    n_tile = int(np.gcd.reduce(p))
    return _glass.tiled(n_tile, n_tile * float(spacing[0]), lo, hi, kernel, eta)


def lattice_count(layout: str, points_per_side) -> int:
    """The number of points :func:`lattice` gives for ``layout`` and ``points_per_side``, without
    making them: prod(p) for cubic and glass, 2 prod(p/2) for BCC (a Python int: no overflow)."""
    p = [int(k) for k in np.atleast_1d(points_per_side)]
    if layout == "bcc":
        return 2 * math.prod(k // 2 for k in p)
    return math.prod(p)


def lattice(layout: str, points_per_side, lo, hi, *, eta: float = 1.2348,
            kernel: str = _glass.DEFAULT_KERNEL) -> np.ndarray:
    """The ``layout`` ("cubic", "bcc" or "glass") arrangement with ``points_per_side[k]`` points along
    axis k.

    For "bcc" every entry must be even (p/2 cells per sub-lattice). Returns (N, 3) positions with
    N = prod(p) for cubic and glass and 2 prod(p/2) for BCC. eta, kernel: of the glass's
    relaxation (see :func:`glass_region`; ignored by the lattices).
    """
    p = np.atleast_1d(np.asarray(points_per_side))
    if not np.issubdtype(p.dtype, np.integer):
        raise ValueError(f"lattice: points per side must be integers, got {p.tolist()}")
    if layout == "cubic":
        return cubic(p, lo, hi)
    if layout == "bcc":
        if np.any(p % 2):
            raise ValueError(f"lattice: a BCC lattice needs an even number of points per side, "
                             f"got {p.tolist()}")
        return bcc(p // 2, lo, hi)
    if layout == "glass":
        return glass_region(p, lo, hi, kernel=kernel, eta=eta)
    raise ValueError(f"lattice: unknown layout {layout!r}; known layouts: {list(LAYOUTS)}")
