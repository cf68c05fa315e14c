"""Which particles this process owns, and the operations that cross process boundaries.

A `Simulation` asks its domain to order the particles along the space-filling curve, to run the
hydro loops, to find the time-step limiter's marks and to reduce, gather and check across
processes. `SerialDomain` is the single-process case: one process owns every particle and every
reduction is the identity. The MPI decomposition (drivers/mpi_domain.py) implements the same
methods, so neither the integrator nor any scheme plugin knows whether it runs under MPI.
"""
from __future__ import annotations

import contextlib
import time as wallclock

import numpy as np

from .neighbours import Tree, limiter_marks, morton_order
from .run_errors import RunError
from .timeline import NO_BIN

#: Under MPI, the factor on supports within which copies of other ranks' particles are kept.
DEFAULT_HALO_MARGIN = 1.25

#: The stages `Domain.loops` runs, as names of the bound scheme's loops (`convert` is SWIFT's
#: convert_quantities, run once after the first density pass).
STAGES = ("density", "convert", "gradient", "force")


class SerialDomain:
    """Every particle in this process."""

    rank, size, is_root, comm = 0, 1, True, None

    def sum(self, value):
        return value

    def min(self, value):
        return value

    def max(self, value):
        return value

    def step_summary(self, bin_min: int, bin_max: int, updates: int, stop, checkpoint: bool = False):
        """Smallest and largest bin, particle-updates, the stop request (a reason or None) and
        whether a restart file is due, of the step over all ranks: every rank stops, and writes
        its part of a restart file, at the same step."""
        return bin_min, bin_max, updates, stop, checkpoint

    def part(self) -> tuple[int, int]:
        """(this rank, number of ranks): the share of the initial conditions it loads."""
        return 0, 1

    def validate(self, ics) -> None:
        ics.validate()

    def sort(self, sim) -> None:
        """Put the particles in curve order and build the tree over them."""
        p = sim.particles
        perm, sim.tree_keys = morton_order(p.x, p.box_size, p.periodic, p.dim, p.ids)
        p.reorder(perm)
        sim.tree = Tree(p.x, sim.kernel.gamma * p.h, sim.tree_keys, p.box_size, p.periodic)

    def drift(self, sim, dt: float) -> float:
        """Drift every particle by dt [internal time]; returns the largest |v_full|^2 of them."""
        return sim.hydro.drift(dt)

    def touch(self, idx) -> None:
        """Particles idx changed outside the hydro loops (under MPI their copies on other ranks
        are refreshed before the next loops); nothing to do in one process."""

    def loops(self, sim, active, stages) -> None:
        """Run the hydro stages (names from STAGES) for the active particles."""
        for stage in stages:
            sim.run_stage(sim.hydro, sim.tree, active, stage)

    def limiter_marks(self, sim, starting) -> np.ndarray:
        """Time-step limiter marks of every particle (NO_BIN: none) from the particles `starting` a
        step now. Only a particle more than 2 bins below the longest step can mark a neighbour.
        Positions have not changed since the step's force loop fitted the tree's boxes to them."""
        p = sim.particles
        bins = p.time_bin
        markers = starting[bins[starting].astype(np.int64) + 2 < (int(bins.max()) if p.n else 0)]
        if markers.size == 0:
            return np.full(p.n, NO_BIN, dtype=np.int8)
        return limiter_marks(sim.tree, p.x, sim.kernel.gamma * p.h, bins, markers, bins[markers])

    def nearest_ids(self, particles, centre, count: int) -> np.ndarray:
        """Ids of the `count` particles nearest to `centre` (minimum image; ties in curve order)."""
        d2 = distance2(particles, centre)
        return particles.ids[np.argsort(d2, kind="stable")[:count]]

    def gather(self, particles):
        """All particles (in curve order) on the root rank, None elsewhere."""
        return particles

    def gather_list(self, items: list):
        """Every process's items, joined in rank order, on the root; None elsewhere."""
        return items

    def gather_restart(self, arrays: dict, state: dict):
        """A restart file's (arrays, state) from every process's own, on the root; None elsewhere."""
        return arrays, state

    def scatter_restart(self, arrays: dict, state: dict, path) -> tuple[dict, dict]:
        """This process's share (arrays, state) of a restart file's contents."""
        check_restart_ranks(state, 1, path)
        return arrays, state

    def restored(self, sim) -> None:
        """After a restart: the tree over the restored particles, from their stored keys."""
        p = sim.particles
        sim.tree = Tree(p.x, sim.kernel.gamma * p.h, sim.tree_keys, p.box_size, p.periodic)

    def check_ids(self, sim) -> None:
        """Debug check that no particle was lost or duplicated (a no-op in one process)."""

    def timers(self) -> dict:
        return {}


def check_restart_ranks(state: dict, size: int, path) -> None:
    """Refuse a restart file written by a different number of processes (each rank's counters and
    effects' states are its own)."""
    written = len(state.get("ranks", [None]))
    if written != size:
        launch = f"mpiexec -n {written} sph run ... --restart" if written > 1 else "one process"
        raise RunError(f"{path} was written by {written} process(es), this run has {size}: continue it "
                       f"with {launch}")


def distance2(particles, centre) -> np.ndarray:
    d = particles.x - np.asarray(centre, dtype=float)
    for k in range(particles.dim):
        if particles.periodic[k]:
            d[:, k] -= particles.box_size[k] * np.round(d[:, k] / particles.box_size[k])
    return np.einsum("ij,ij->i", d, d)


@contextlib.contextmanager
def timed(timers: dict, key: str):
    """Add the wall time of the `with` block to timers[key]."""
    t0 = wallclock.perf_counter()
    try:
        yield
    finally:
        timers[key] = timers.get(key, 0.0) + wallclock.perf_counter() - t0
