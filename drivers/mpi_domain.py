"""MPI domain decomposition with mpi4py: `mpiexec -n N sph run SCENE.yml`.

Ranks own contiguous ranges of the Morton curve, chosen so that each range carries the same
expected work (particles weighted by how often their time-step bin makes them active). At every
re-sort (after drifts, when the integrator re-orders the particles) the keys are recomputed and
particles whose key left their rank's range migrate; the ranges themselves are recomputed when the
work measured since the last partition is imbalanced by more than `imbalance_threshold`.

Before the hydro loops of a step, each rank receives as halo every remote particle within reach of
its active particles: within the active particles' support H_i (gather loops) or within the remote
particle's own H_j (the symmetric force loop), both enlarged by `halo_margin` because h changes in
the density iteration. After the density loop every rank checks that no h iteration outgrew the
margin; if one did, the loops are redone from the unchanged particles with a doubled margin. Between
loops, the fields of active particles are sent again to the ranks that hold them as halo ("the
results a later loop needs"). The loops run on the merged set of own and halo particles, kept in
the same (key, id) order as the serial run, so every particle sums its neighbours in the serial
order: the MPI result is bit-identical to the serial one, whatever the number of ranks.

Snapshots are gathered to rank 0, which writes one file that reads as a serial snapshot; initial
conditions are read by every rank for its own slice only. Restart files are not written under MPI.
"""
from __future__ import annotations

import numpy as np
from mpi4py import MPI

from sphcore.domain import distance2, timed
from sphcore.initial_conditions import InitialConditionsError
from sphcore.neighbours import (Tree, curve_order, limiter_marks, morton_frame, morton_keys,
                                points_near_boxes)
from sphcore.run_errors import RunError

#: Particles per box in the domain summaries a rank sends the others.
BOX_CHUNK = 64


class RowLayout:
    """Packs chosen fields of chosen particles into rows of bytes (one row per particle) and back."""

    def __init__(self, columns):
        """columns: (name, dtype, components) in a fixed order, the same on every rank."""
        self.columns = [(name, np.dtype(dtype), comps) for name, dtype, comps in columns]
        self.widths = [dt.itemsize * comps for _, dt, comps in self.columns]
        self.row_bytes = int(sum(self.widths))

    @classmethod
    def of(cls, particles, extra=()):
        cols = [(name, spec.dtype, spec.components) for name, spec in sorted(particles.specs.items())]
        return cls(cols + list(extra))

    def pack(self, arrays, idx) -> np.ndarray:
        """(len(idx), row_bytes) uint8 rows of arrays[name][idx]."""
        parts = [np.ascontiguousarray(arrays[name][idx], dtype=dt).reshape(len(idx), comps).view(np.uint8)
                 for name, dt, comps in self.columns]
        return np.hstack(parts) if parts else np.zeros((len(idx), 0), np.uint8)

    def unpack(self, rows) -> dict:
        out, off = {}, 0
        for (name, dt, comps), w in zip(self.columns, self.widths):
            arr = np.ascontiguousarray(rows[:, off:off + w]).view(dt)
            out[name] = arr.reshape(len(rows)) if comps == 1 else arr.reshape(len(rows), comps)
            off += w
        return out


class Halo:
    """One step's working set (own particles near the active ones, plus the halo, in curve order)
    and who sent what to whom."""

    def __init__(self, merged, keys, local, merged_of_own, halo_idx, exports, sources, halo_active,
                 own_active, reach, box_reach):
        self.merged = merged            # ParticleSet of the working set, (key, id) order
        self.keys = keys                # their Morton keys
        self.local = local              # own particles in the working set (own indices)
        self.merged_of_own = merged_of_own  # working-set index of each own particle (-1: absent)
        self.halo_idx = halo_idx        # working-set index of each received particle (receive order)
        self.exports = exports          # per rank: own indices sent to it
        self.sources = sources          # per rank: slice of the receive order it sent
        self.halo_active = halo_active  # received particles that are active this step
        self.own_active = own_active    # own particles that are active this step
        self.reach = reach              # margin x H of each own particle when the halo was chosen
        self.box_reach = box_reach      # per active particle: the reach of its box in the summary


class MPIDomain:
    """The particles of one MPI rank, and every operation that crosses ranks (see the module doc).

    comm                 an mpi4py communicator
    check_ids            debug mode: every step, check that each particle id lives on exactly one rank
    imbalance_threshold  repartition at a re-sort when max/mean work per rank exceeds 1 + this
    halo_margin          factor on supports when choosing halo particles (doubled on a miss)
    """

    supports_restarts = False

    def __init__(self, comm, *, check_ids: bool = False, imbalance_threshold: float = 0.1,
                 halo_margin: float = 1.25):
        self.comm = comm
        self.rank, self.size = comm.rank, comm.size
        self.is_root = self.rank == 0
        self.check = check_ids
        self.imbalance_threshold = imbalance_threshold
        self.halo_margin = halo_margin
        self.splits = None            # (size - 1,) uint64: rank r owns keys in [splits[r-1], splits[r])
        self.work = 0                 # particle-updates since the last partition
        self._timers = {"communication": 0.0, "halo_particles": 0, "halo_retries": 0,
                        "repartitions": 0, "migrated": 0}

    # -- reductions ------------------------------------------------------------------------------
    def sum(self, value):
        return self.comm.allreduce(value, op=MPI.SUM)

    def min(self, value):
        return self.comm.allreduce(value, op=MPI.MIN)

    def max(self, value):
        return self.comm.allreduce(value, op=MPI.MAX)

    def any(self, flag) -> bool:
        return bool(self.comm.allreduce(bool(flag), op=MPI.LOR))

    def step_summary(self, bin_min, bin_max, updates, stop):
        rows = self.comm.allgather((bin_min, bin_max, updates, stop))
        reasons = [r[3] for r in rows if r[3] is not None]
        return (min(r[0] for r in rows), max(r[1] for r in rows), sum(r[2] for r in rows),
                reasons[0] if reasons else None)

    def _array_reduce(self, arr, op):
        out = np.empty_like(arr)
        self.comm.Allreduce(np.ascontiguousarray(arr), out, op=op)
        return out

    def part(self):
        return self.rank, self.size

    def timers(self) -> dict:
        return dict(self._timers)

    # -- initial conditions ----------------------------------------------------------------------
    def validate(self, ics) -> None:
        """Validate every rank's share; all ranks raise the first rank's error (no rank hangs)."""
        try:
            ics.validate(share=True)
            problem = None
        except InitialConditionsError as exc:
            problem = str(exc)
        problems = [p for p in self.comm.allgather(problem) if p]
        if problems:
            raise InitialConditionsError(problems[0])
        if self.sum(ics.n) == 0:
            raise InitialConditionsError(f"{ics.source}: no gas particles")
        ids = ics.ids.astype(np.int64)
        received, _ = self._alltoallv(ids.reshape(-1, 1), ids % self.size)
        duplicates = self.sum(int(received.size - np.unique(received).size))
        if duplicates:
            raise InitialConditionsError(f"{ics.source}: {duplicates} duplicate particle id(s)")

    # -- communication primitives ----------------------------------------------------------------
    def _alltoallv(self, rows, dest):
        """Send row k of the 2D array `rows` to rank dest[k]; returns the received rows (in source
        rank order, each source's rows in its order) and the slice of them each rank sent."""
        with timed(self._timers, "communication"):
            order = np.argsort(dest, kind="stable")
            rows = np.ascontiguousarray(rows[order])
            row_bytes = rows.shape[1] * rows.dtype.itemsize
            counts = np.bincount(dest, minlength=self.size).astype(np.int64)
            recv_counts = np.asarray(self.comm.alltoall(counts.tolist()), dtype=np.int64)
            send = rows.view(np.uint8).reshape(-1)
            recv = np.empty(int(recv_counts.sum()) * row_bytes, dtype=np.uint8)
            sdispl = np.concatenate([[0], np.cumsum(counts)[:-1]]) * row_bytes
            rdispl = np.concatenate([[0], np.cumsum(recv_counts)[:-1]]) * row_bytes
            self.comm.Alltoallv([send, (counts * row_bytes, sdispl), MPI.BYTE],
                                [recv, (recv_counts * row_bytes, rdispl), MPI.BYTE])
            starts = np.concatenate([[0], np.cumsum(recv_counts)])
            sources = [slice(int(starts[r]), int(starts[r + 1])) for r in range(self.size)]
            return recv.view(rows.dtype).reshape(-1, rows.shape[1]), sources

    def _boxes(self, x, reach=None, chunk=BOX_CHUNK):
        """Bounding boxes of consecutive chunks of positions (curve order) and their largest reach."""
        if len(x) == 0:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        starts = np.arange(0, len(x), chunk)
        lo = np.minimum.reduceat(x, starts, axis=0)
        hi = np.maximum.reduceat(x, starts, axis=0)
        R = np.maximum.reduceat(reach, starts) if reach is not None else np.zeros(len(starts))
        return np.ascontiguousarray(lo), np.ascontiguousarray(hi), np.ascontiguousarray(R)

    def _send_near(self, p, x, reach, boxes):
        """Per particle, the rank it goes to for each remote rank whose boxes it reaches: returns
        (particle indices, destination ranks), grouped by destination."""
        idx, dest = [], []
        for r, (lo, hi, R) in enumerate(boxes):
            if r == self.rank or len(lo) == 0:
                continue
            sel = np.flatnonzero(points_near_boxes(x, reach, lo, hi, R, p.box_size, p.periodic))
            idx.append(sel)
            dest.append(np.full(sel.size, r, dtype=np.int64))
        if not idx:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.concatenate(idx), np.concatenate(dest)

    # -- ordering, partition and migration -------------------------------------------------------
    def sort(self, sim) -> None:
        """Recompute the keys in the global frame, repartition if imbalanced, migrate the particles
        whose key left this rank's range, sort each rank's particles by (key, id), build its tree."""
        p = sim.particles
        lo, span = morton_frame(p.x, p.box_size, p.periodic, p.dim)
        for k in range(p.dim):
            if not p.periodic[k]:             # the frame of the whole particle set
                x_lo = self.min(float(p.x[:, k].min()) if p.n else np.inf)
                x_hi = self.max(float(p.x[:, k].max()) if p.n else -np.inf)
                lo[k], span[k] = x_lo, max(x_hi - x_lo, 1e-300)
        keys = morton_keys(p.x, lo, span, p.dim)
        work = self.comm.allgather(self.work)
        if self.splits is None or max(work) > (1 + self.imbalance_threshold) * max(np.mean(work), 1e-300):
            self.splits = self._split(keys, np.ldexp(1.0, -p.time_bin.astype(np.int64)))
            self.work = 0
            self._timers["repartitions"] += 1
        dest = np.searchsorted(self.splits, keys, side="right")
        layout = RowLayout.of(p, [("sort_key", np.uint64, 1)])
        leaving = dest != self.rank
        self._timers["migrated"] += int(leaving.sum())
        arrays = {name: p[name] for name in p.field_names()}
        arrays["sort_key"] = keys
        rows = layout.pack(arrays, np.flatnonzero(leaving))
        received, _ = self._alltoallv(rows, dest[leaving])
        came = layout.unpack(received)
        stay = np.flatnonzero(~leaving)
        new = p.empty_like(stay.size + len(received))
        new_keys = np.concatenate([keys[stay], came["sort_key"]])
        order = curve_order(new_keys, np.concatenate([p.ids[stay], came["ids"]]))
        for name in p.field_names():
            new[name] = np.concatenate([p[name][stay], came[name]])[order]
        sim.adopt(new)
        sim.tree_keys = new_keys[order]
        sim.tree = Tree(new.x, sim.kernel.gamma * new.h, sim.tree_keys, new.box_size, new.periodic)

    def _split(self, keys, weights) -> np.ndarray:
        """Keys splitting the curve into `size` ranges of equal total weight (bisection on the key
        value, one small allreduce per bit)."""
        order = np.argsort(keys, kind="stable")
        k_sorted = keys[order]
        cum = np.concatenate([[0.0], np.cumsum(weights[order])])
        total = self.sum(float(cum[-1]))
        targets = total * np.arange(1, self.size) / self.size
        lo = np.zeros(self.size - 1, dtype=np.uint64)
        hi = np.full(self.size - 1, np.uint64(1) << np.uint64(63), dtype=np.uint64)
        for _ in range(64):
            mid = lo + (hi - lo) // np.uint64(2)
            below = self._array_reduce(cum[np.searchsorted(k_sorted, mid, side="left")], MPI.SUM)
            left = below >= targets
            hi = np.where(left, mid, hi)
            lo = np.where(left, lo, mid + np.uint64(1))
            if np.all(lo >= hi):
                break
        return lo

    # -- hydro loops -----------------------------------------------------------------------------
    def loops(self, sim, active, stages) -> None:
        """Run the stages on this rank's active particles with their halos (see the module doc)."""
        margin = self.halo_margin
        while True:
            halo = self._exchange_halo(sim, active, margin)
            if self._run_stages(sim, halo, active, stages):
                break
            margin *= 2.0
            self._timers["halo_retries"] += 1
        # the loops write only active particles (convert_quantities: every particle)
        own = sim.particles
        back = halo.local if "convert" in stages else active
        for name in own.field_names():
            own[name][back] = halo.merged[name][halo.merged_of_own[back]]
        self.work += len(active)

    def _exchange_halo(self, sim, active, margin) -> "Halo":
        """The step's working set: every particle, own or remote, within reach of this rank's
        active particles (own ones far from any active particle are left out: the cost of a step
        follows its active particles), in the serial curve order."""
        own = sim.particles
        reach = margin * sim.kernel.gamma * own.h
        boxes = self.comm.allgather(self._boxes(own.x[active], reach[active]))
        idx, dest = self._send_near(own, own.x, reach, boxes)
        lo, hi, R = boxes[self.rank]
        local = np.flatnonzero(points_near_boxes(own.x, reach, lo, hi, R, own.box_size, own.periodic))
        is_active = np.zeros(own.n, dtype=np.uint8)
        is_active[active] = 1
        layout = RowLayout.of(own, [("sort_key", np.uint64, 1), ("active", np.uint8, 1)])
        arrays = {name: own[name] for name in own.field_names()}
        arrays["sort_key"], arrays["active"] = sim.tree_keys, is_active
        received, sources = self._alltoallv(layout.pack(arrays, idx), dest)
        came = layout.unpack(received)
        self._timers["halo_particles"] += len(received)
        n_local, n = local.size, local.size + len(received)
        keys = np.concatenate([sim.tree_keys[local], came["sort_key"]])
        perm = curve_order(keys, np.concatenate([own.ids[local], came["ids"]]))
        inv = np.empty(n, dtype=np.int64)
        inv[perm] = np.arange(n)
        merged = own.empty_like(n)
        for name in own.field_names():
            arr = merged[name]
            arr[inv[:n_local]] = own[name][local]
            arr[inv[n_local:]] = came[name]
        merged_of_own = np.full(own.n, -1, dtype=np.int64)
        merged_of_own[local] = inv[:n_local]
        exports = [idx[dest == r] for r in range(self.size)]        # each in increasing index order
        return Halo(merged, keys[perm], local, merged_of_own, inv[n_local:], exports, sources,
                    came["active"].astype(bool), is_active.astype(bool), reach,
                    np.repeat(R, BOX_CHUNK)[:len(active)])

    def _run_stages(self, sim, halo, active, stages) -> bool:
        """The stages on the merged set; False (on every rank) if a halo did not cover an h iteration."""
        m = halo.merged
        gamma = sim.kernel.gamma
        act = halo.merged_of_own[active].astype(np.int32)
        if act.size:          # a rank without active particles still joins every exchange
            hydro = sim.scheme.bind(m, sim.kernel, sim.core_params, sim.hydro.params, sim.gamma)
            tree = Tree(m.x, gamma * m.h, halo.keys, m.box_size, m.periodic)
        for k, stage in enumerate(stages):
            if stage == "density":
                h_seen = np.zeros(m.n)
                if act.size:
                    sim.run_stage(hydro, tree, act, stage, h_seen)
                gathered = np.all(gamma * h_seen[act] <= halo.box_reach)    # every iteration's sums
                exported = np.all(gamma * m.h[act] <= halo.reach[active])   # symmetric halo of others
                if not self.min(bool(gathered and exported)):
                    return False
            elif act.size:
                sim.run_stage(hydro, tree, act, stage)
            if k < len(stages) - 1:
                self._refresh(halo)
        return True

    def _refresh(self, halo) -> None:
        """Send the current fields of the active exported particles to the ranks holding them."""
        m = halo.merged
        layout = RowLayout.of(m)
        sel = [idx[halo.own_active[idx]] for idx in halo.exports]
        dest = np.concatenate([np.full(s.size, r, dtype=np.int64) for r, s in enumerate(sel)])
        sel = np.concatenate(sel)
        arrays = {name: m[name] for name in m.field_names()}
        received, _ = self._alltoallv(layout.pack(arrays, halo.merged_of_own[sel]), dest)
        came = layout.unpack(received)
        slots = np.concatenate([halo.halo_idx[s][halo.halo_active[s]] for s in halo.sources])
        for name in m.field_names():
            m[name][slots] = came[name]

    # -- time-step limiter, feedback targets, outputs, checks ------------------------------------
    def limiter_marks(self, sim, markers) -> np.ndarray:
        """Marks of this rank's particles from the markers of every rank within their reach."""
        p = sim.particles
        H = sim.kernel.gamma * p.h
        lo, hi, _ = self._boxes(p.x)
        boxes = self.comm.allgather((lo, hi, np.zeros(len(lo))))
        mx, mH = np.ascontiguousarray(p.x[markers]), np.ascontiguousarray(H[markers])
        idx, dest = self._send_near(p, mx, mH, boxes)
        rows = np.column_stack([mx, mH, p.time_bin[markers].astype(np.float64)])
        received, _ = self._alltoallv(rows[idx], dest)
        allm = np.vstack([rows, received])
        sim.tree.refit(p.x, H)
        return limiter_marks(sim.tree, p.x, p.time_bin, np.ascontiguousarray(allm[:, :3]),
                             np.ascontiguousarray(allm[:, 3]), allm[:, 4].astype(np.int8))

    def nearest_ids(self, particles, centre, count: int) -> np.ndarray:
        """Ids of the `count` particles nearest to `centre` over all ranks (ties in curve order)."""
        d2 = distance2(particles, centre)
        k = np.argsort(d2, kind="stable")[:count]
        found = self.comm.allgather((d2[k], particles.ids[k]))
        d2_all = np.concatenate([d for d, _ in found])
        ids_all = np.concatenate([i for _, i in found])
        return ids_all[np.argsort(d2_all, kind="stable")[:count]]

    def gather(self, particles):
        """Every rank's particles, in rank (= curve) order, as one set on rank 0; None elsewhere."""
        layout = RowLayout.of(particles)
        rows = layout.pack({name: particles[name] for name in particles.field_names()},
                           np.arange(particles.n))
        with timed(self._timers, "communication"):
            counts = self.comm.gather(rows.size, root=0)
            recv = None
            if self.is_root:
                recv = np.empty(sum(counts), dtype=np.uint8)
                displs = np.concatenate([[0], np.cumsum(counts)[:-1]])
                self.comm.Gatherv(rows.reshape(-1), [recv, (counts, displs), MPI.BYTE], root=0)
            else:
                self.comm.Gatherv(rows.reshape(-1), None, root=0)
        if not self.is_root:
            return None
        came = layout.unpack(recv.reshape(-1, layout.row_bytes))
        everyone = particles.empty_like(len(recv) // layout.row_bytes)
        for name in particles.field_names():
            everyone[name] = came[name]
        return everyone

    def check_ids(self, sim) -> None:
        """Debug mode: raise if a particle was lost or duplicated (ids routed to id % size)."""
        if not self.check:
            return
        ids = sim.particles.ids
        received, _ = self._alltoallv(ids.reshape(-1, 1), ids % self.size)
        duplicates = self.sum(int(received.size - np.unique(received).size))
        total = self.sum(int(ids.size))
        if duplicates or total != sim.n_total:
            raise RunError(f"after step {sim.step}: {total} particles on the ranks for {sim.n_total} in the "
                           f"run, {duplicates} duplicated id(s): the decomposition lost or copied particles")
