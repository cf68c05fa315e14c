"""The speed-up this machine allows N MPI ranks, whatever the code: the same total work split
equally over the ranks, with an allreduce after each phase (as the ranks of an SPH run meet several
times a step), against all of it on one rank. On a shared or virtual machine the cores do not run
equally fast, and every phase then waits for the slowest one.

`sph bench --mpi` runs it as `mpiexec -bind-to core -n N python -m drivers.mpi_ceiling PHASES UNITS`
(one rank: plain python); it prints the wall time as JSON. A unit of work is a sort of 20 000
doubles (about 0.2 ms); each phase has UNITS units in all, UNITS / N on each rank.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np
from mpi4py import MPI

SORTED = 20000


def main(argv) -> int:
    phases, units = (int(a) for a in argv)
    comm = MPI.COMM_WORLD
    if units % comm.size:
        print(f"mpi_ceiling: {units} units per phase do not split over {comm.size} ranks", file=sys.stderr)
        return 2
    data = np.random.default_rng(comm.rank).random(SORTED)
    mine, one, out = units // comm.size, np.zeros(1), np.zeros(1)
    np.sort(data)
    comm.Barrier()
    t0 = time.perf_counter()
    for _ in range(phases):
        for _ in range(mine):
            np.sort(data)
        comm.Allreduce(one, out)
    wall = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    if comm.rank == 0:
        print(json.dumps({"wall_time": wall, "ranks": comm.size, "phases": phases}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
