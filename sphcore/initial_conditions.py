"""Initial conditions as produced by a problem generator or read from an IC file, with validation."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class InitialConditionsError(ValueError):
    """Initial conditions that cannot be run; the message names the source, the field and the fix."""


@dataclass
class InitialConditions:
    """Gas particles in internal units.

    x (N,3) positions, v (N,3) velocities, m (N,) masses, u (N,) specific internal energies,
    h (N,) initial smoothing-length guesses (SWIFT convention, h not H), ids (N,) int64,
    box_size (3,), periodic (3,) bools, dim 1/2/3, source: where they came from (for messages).
    entropy: u holds entropies A instead (SWIFT's Flag_Entropy_ICs); the run converts them to
    u = A rho^(gamma - 1) / (gamma - 1) once the densities are known.
    """

    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    u: np.ndarray
    h: np.ndarray
    ids: np.ndarray
    box_size: np.ndarray
    periodic: np.ndarray
    dim: int
    source: str = "initial conditions"
    entropy: bool = False

    @property
    def n(self) -> int:
        return len(self.m)

    def validate(self, share: bool = False) -> None:
        """Raise InitialConditionsError naming the first problem found. `share`: these are one MPI
        rank's share of the particles (it may be empty; ids are checked across ranks elsewhere)."""
        src, n = self.source, len(self.m)
        if self.dim not in (1, 2, 3):
            raise InitialConditionsError(f"{src}: dimension must be 1, 2 or 3, got {self.dim}")
        if n == 0 and not share:
            raise InitialConditionsError(f"{src}: no gas particles")
        shapes = {"x": (n, 3), "v": (n, 3), "m": (n,), "u": (n,), "h": (n,), "ids": (n,)}
        for name, shape in shapes.items():
            arr = getattr(self, name)
            if arr.shape != shape:
                raise InitialConditionsError(
                    f"{src}: field {name!r} has shape {arr.shape}, expected {shape} "
                    f"(all fields need one entry per particle)")
        for name in ("x", "v", "m", "u", "h"):
            bad = ~np.isfinite(getattr(self, name))
            if bad.any():
                idx = np.argwhere(bad.reshape(n, -1).any(axis=1)).ravel()
                raise InitialConditionsError(
                    f"{src}: field {name!r} is NaN or infinite for {len(idx)} particle(s), "
                    f"ids {self.ids[idx[:5]].tolist()}")
        for name in ("m", "h"):
            bad = getattr(self, name) <= 0
            if bad.any():
                raise InitialConditionsError(
                    f"{src}: field {name!r} must be positive; {int(bad.sum())} particle(s) are not, "
                    f"ids {self.ids[bad][:5].tolist()}")
        bad = self.u < 0
        if bad.any():
            raise InitialConditionsError(
                f"{src}: internal energy must be >= 0; {int(bad.sum())} particle(s) are negative, "
                f"ids {self.ids[bad][:5].tolist()}")
        uniq = np.unique(self.ids)
        if len(uniq) != n:
            raise InitialConditionsError(f"{src}: {n - len(uniq)} duplicate particle id(s)")
        box = np.asarray(self.box_size, dtype=float)
        for k in range(self.dim):
            if not box[k] > 0:
                raise InitialConditionsError(f"{src}: box size along axis {k} must be positive, got {box[k]}")
            if self.periodic[k]:
                xk = self.x[:, k]
                out = (xk < 0) | (xk >= box[k])
                if out.any():
                    raise InitialConditionsError(
                        f"{src}: {int(out.sum())} particle(s) outside the periodic box along axis {k} "
                        f"[0, {box[k]}), ids {self.ids[out][:5].tolist()}; wrap the positions or fix the box size")
        for k in range(self.dim, 3):
            if np.any(self.x[:, k] != 0) or np.any(self.v[:, k] != 0):
                raise InitialConditionsError(
                    f"{src}: a {self.dim}D run needs zero position and velocity components along axis {k}")
