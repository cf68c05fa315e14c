"""The particle set: a struct of arrays holding only the fields someone declared."""
from __future__ import annotations

import numpy as np

from .fields import CORE_FIELDS, FieldSpec


class ParticleSet:
    """Particles of one run (or one MPI rank).

    dim        1, 2 or 3 (run-time); positions always carry 3 components, the unused ones zero
    box_size   (3,) box lengths in internal units (unused axes: 1)
    periodic   (3,) bools, periodic or open per axis (unused axes: False)

    Fields are numpy arrays reached as attributes (``p.rho``) or items (``p["rho"]``).
    """

    def __init__(self, n: int, dim: int, box_size, periodic, extra_fields=()):
        if dim not in (1, 2, 3):
            raise ValueError(f"dimension must be 1, 2 or 3, got {dim}")
        self.n = int(n)
        self.dim = int(dim)
        box = np.ones(3)
        box[:dim] = np.broadcast_to(np.asarray(box_size, dtype=float).ravel()[:dim] if np.ndim(box_size) else box_size, (dim,))
        self.box_size = box
        per = np.zeros(3, dtype=bool)
        per[:dim] = np.broadcast_to(np.asarray(periodic, dtype=bool).ravel()[:dim] if np.ndim(periodic) else periodic, (dim,))
        self.periodic = per
        self._arrays: dict[str, np.ndarray] = {}
        self.specs: dict[str, FieldSpec] = {}
        for spec in CORE_FIELDS:
            self.declare(spec)
        for spec in extra_fields:
            self.declare(spec)

    def declare(self, spec: FieldSpec) -> np.ndarray:
        """Allocate a field (filled with spec.initial) unless it exists with the same declaration; return its array."""
        old = self.specs.get(spec.name)
        if old is not None:
            if (old.dtype, old.components) != (spec.dtype, spec.components):
                raise ValueError(f"field {spec.name!r} declared twice with different dtype/shape")
            return self._arrays[spec.name]
        self.specs[spec.name] = spec
        arr = np.full(spec.shape(self.n), spec.initial, dtype=spec.dtype)
        self._arrays[spec.name] = arr
        return arr

    def has(self, name: str) -> bool:
        return name in self._arrays

    def __getitem__(self, name: str) -> np.ndarray:
        return self._arrays[name]

    def __setitem__(self, name: str, value) -> None:
        """Copy values into an existing field (keeps the array, so compiled views stay valid)."""
        self._arrays[name][...] = value

    def __getattr__(self, name: str):
        arrays = self.__dict__.get("_arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        raise AttributeError(f"particle set has no field {name!r} (declared: {sorted(arrays or ())})")

    def field_names(self):
        return list(self._arrays)

    def empty_like(self, n: int, filled: bool = True) -> "ParticleSet":
        """A set of n particles with the same box and the same declared fields, holding each
        field's initial value (filled=False: uninitialised memory, for a caller that writes every
        field of every particle)."""
        if not filled:
            return self._over({name: np.empty(spec.shape(n), dtype=spec.dtype)
                               for name, spec in self.specs.items()}, n)
        new = ParticleSet(n, self.dim, self.box_size, self.periodic)
        for spec in self.specs.values():
            new.declare(spec)
        return new

    def take(self, idx: np.ndarray) -> "ParticleSet":
        """A new set holding copies of particles idx, in that order."""
        new = self.empty_like(len(idx))
        for name, arr in self._arrays.items():
            new._arrays[name][...] = arr[idx]
        return new

    def view(self, start: int, stop: int) -> "ParticleSet":
        """Particles start..stop-1 as a set sharing this one's memory (a write to either is seen by
        both). Fields declared on the view later are its own."""
        return self._over({name: arr[start:stop] for name, arr in self._arrays.items()}, stop - start)

    def _over(self, arrays: dict, n: int) -> "ParticleSet":
        """A set with this one's box and declarations whose fields are `arrays` (n particles)."""
        new = ParticleSet(0, self.dim, self.box_size, self.periodic)
        new.n = int(n)
        new.specs = dict(self.specs)
        new._arrays = arrays
        return new

    def reorder(self, perm: np.ndarray) -> None:
        """Permute every field in place by ``perm`` (new index k holds old particle perm[k])."""
        for name, arr in self._arrays.items():
            arr[...] = arr[perm]

    def wrap_positions(self) -> None:
        """Map positions on periodic axes back into [0, L)."""
        for k in range(self.dim):
            if self.periodic[k]:
                L = self.box_size[k]
                np.mod(self.x[:, k], L, out=self.x[:, k])
                # np.mod can return L itself for tiny negative inputs
                self.x[:, k][self.x[:, k] >= L] = 0.0

    def nbytes(self) -> int:
        return sum(a.nbytes for a in self._arrays.values())
