"""MPI domain decomposition with mpi4py: `mpiexec -n N sph run SCENE.yml`.

Ranks own contiguous ranges of the Morton curve, chosen so that the steps take the least time:
a particle costs an update each time its time-step bin makes it active, and `STEP_COST` updates
each step (drift, re-sorts, its part of the view), and since the ranks meet several times a step,
a step lasts as long as its busiest rank. Of the splits that balance the expected work and those
that balance the active particles of each kind of step, the one with the cheapest cycle of steps
wins (see `MPIDomain._partition`). At every re-sort (after drifts, when the integrator re-orders
the particles) the keys are recomputed and particles whose key left their rank's range migrate;
the ranges themselves are recomputed when the steps since the last partition (once there are at
least as many particle-updates as particles) took more than 1 + `imbalance_threshold` times as
long as balanced steps would have, and once at the first re-sort, because the first partition is
made before any particle has a time-step.

At every re-sort each rank also builds its *local view*: its own particles plus copies of every
remote particle that any of its particles may interact with before the next re-sort: those within
`halo_margin` x H_i + allowance of one of its particles i (gather loops), or with one of its
particles within their own `halo_margin` x H_j + allowance (the symmetric force loop). The
allowance covers the drift of two particles towards each other until the next re-sort. The view is
kept in the serial (key, id) order. The own particles form one contiguous block of it (the ranges
of the curve are contiguous), so the integrator's particle set *is* that block: loops, kicks and
time-steps write the view directly.

Between re-sorts the view persists. Each rank drifts the whole view, copies included (the drift is
the same compiled arithmetic on the same values, so the copies stay bit-identical to their owners).
At the end of a step, with the step summary, an owner sends the particles it changed outside drifts
(those kicked since the last loops: the active ones, time-step changes, the limiter, feedback all
come with a kick), before the next drift; between loops it sends, of its active particles, the
fields that changed since their copies last got them (found by comparing bytes with the rows saved
at the start). Only active particles and the copies they
changed travel. After the density loop every rank checks that no h iteration, and no drifted
support, outgrew the view; if one did, the active particles are restored, the view is rebuilt with
a doubled margin and the stages are redone. Every particle sums its neighbours in the serial order,
so the MPI result is bit-identical to the serial one, whatever the number of ranks. The
pair-exchange loop of conservative schemes needs no increments sent back: each rank evaluates the
pairs of its own particles itself, active copies as partners included, from the same bits as the
partner's owner, so an own inactive particle receives what a remote active partner gives it.

A rank that finishes a loop early does not wait for the others: the refresh before a gradient or
force loop travels (in eagerly sent pieces, see `Exchange`) while the rank sums that loop for its
interior particles, which have no copy within reach; likewise the time-step limiter's markers
travel while it walks its own. Neither exchange needs a collective call.

Snapshots are gathered to rank 0, which writes one file that reads as a serial snapshot; initial
conditions are read by every rank for its own slice only. A restart file is one file too, written
by rank 0 with every rank's particles and its own counters and effects' states; the run continues
from it on as many ranks, each rebuilding its view from its own particles in their stored order.
"""
from __future__ import annotations

import numpy as np
from mpi4py import MPI

from sphcore.domain import DEFAULT_HALO_MARGIN, check_restart_ranks, distance2, timed
from sphcore.initial_conditions import InitialConditionsError
from sphcore.neighbours import (Tree, curve_order, limiter_marks, morton_frame, morton_keys,
                                tree_points_near_boxes)
from sphcore.rows import changed_columns, copy_rows, pack_rows, unpack_rows
from sphcore.run_errors import RunError
from sphcore.simulation import RESORT_DRIFT_FRACTION
from sphcore.timeline import NO_BIN

#: Particles per box in the domain summaries a rank sends the others.
BOX_CHUNK = 32
#: Per-step cost of a particle, in particle-updates (measured on the 3D Sedov blast on 2 ranks:
#: about 0.26 us of drift, re-sort and view upkeep per own particle and step against 11 us an update).
STEP_COST = 0.025
#: Largest message piece MPICH's shared-memory transport sends eagerly (measured: 8 000 bytes
#: go at once, 12 000 wait for the receiver).
EAGER_BYTES = 8000
#: MPI tags of the refreshes between loops and of the time-step limiter's markers.
REFRESH_TAG = 17
LIMITER_TAG = 18


class RowLayout:
    """Packs chosen fields of particles into rows of bytes (one row per particle) and back."""

    def __init__(self, columns):
        """columns: (name, dtype, components) in a fixed order, the same on every rank."""
        self.columns = [(name, np.dtype(dtype), comps) for name, dtype, comps in columns]
        self.widths = [dt.itemsize * comps for _, dt, comps in self.columns]
        self.row_bytes = int(sum(self.widths))

    @classmethod
    def of(cls, particles, extra=()):
        cols = [(name, spec.dtype, spec.components) for name, spec in sorted(particles.specs.items())]
        return cls(cols + list(extra))

    def pack(self, arrays, idx=None) -> np.ndarray:
        """(rows, row_bytes) uint8: arrays[name][idx] (all of arrays[name] when idx is None)."""
        n = len(idx) if idx is not None else len(arrays[self.columns[0][0]])
        rows = np.empty((n, self.row_bytes), dtype=np.uint8)
        off = 0
        for (name, dt, comps), w in zip(self.columns, self.widths):
            values = arrays[name][idx] if idx is not None else arrays[name]
            rows[:, off:off + w] = np.ascontiguousarray(values, dtype=dt).reshape(n, comps).view(np.uint8)
            off += w
        return rows

    def unpack(self, rows) -> dict:
        return {name: self.column(rows, name) for name, _, _ in self.columns}

    def column(self, rows, name) -> np.ndarray:
        """One column of packed rows, as an array of its dtype."""
        k = [c[0] for c in self.columns].index(name)
        _, dt, comps = self.columns[k]
        off = sum(self.widths[:k])
        arr = np.ascontiguousarray(rows[:, off:off + self.widths[k]]).view(dt)
        return arr.reshape(len(rows)) if comps == 1 else arr.reshape(len(rows), comps)

    def byte_columns(self, particles) -> list:
        """The particle set's fields of this layout (its leading columns) as (n, bytes) uint8
        views, for the compiled sphcore.rows copies."""
        return [particles[name].view(np.uint8).reshape(particles.n, dt.itemsize * comps)
                for name, dt, comps in self.columns if particles.has(name)]


class Exchange:
    """Non-blocking messages between every pair of ranks that really travel while both compute.

    A message goes in pieces of at most EAGER_BYTES, which MPI delivers eagerly (a larger message
    waits for the receiver to enter MPI, so it would not overlap with anything). The first piece
    starts with the message's length; the others are received when the exchange finishes, from
    where they already wait. With `eager` false a message goes whole (fewer calls, for an exchange
    that finishes right after a collective call, in which MPI moves it anyway)."""

    def __init__(self, comm, tag, messages, capacities, timers, eager: bool = True):
        """messages / capacities: per other rank, the uint8 message to send it / the most bytes it
        may send (the receive buffer)."""
        self.comm, self.tag, self.timers = comm, tag, timers
        piece = self.piece = EAGER_BYTES if eager else 1 << 62
        self.requests, self.buffers, self.sent = [], {}, []
        with timed(timers, "communication"):
            for r, body in messages.items():
                message = np.concatenate([np.array([body.size], dtype=np.int64).view(np.uint8), body])
                self.sent.append(message)            # alive until the sends complete
                for off in range(0, message.size, piece):
                    self.requests.append(comm.Isend([message[off:off + piece], MPI.BYTE], dest=r, tag=tag))
            for r, size in capacities.items():
                buffer = np.empty(8 + size, dtype=np.uint8)
                self.buffers[r] = (buffer, comm.Irecv([buffer[:piece], MPI.BYTE], source=r, tag=tag))

    def finish(self) -> dict:
        """Wait for everything; returns per other rank the message it sent this one."""
        got = {}
        with timed(self.timers, "communication"):
            for r, (buffer, first) in self.buffers.items():
                first.Wait()
                end = 8 + int(buffer[:8].view(np.int64)[0])
                for off in range(self.piece, end, self.piece):
                    self.comm.Recv([buffer[off:min(off + self.piece, end)], MPI.BYTE], source=r, tag=self.tag)
                got[r] = buffer[8:end]
            MPI.Request.Waitall(self.requests)
        return got


class LocalView:
    """A rank's own particles and the copies of remote particles they may meet before the next
    re-sort, in the serial (key, id) order."""

    def __init__(self, particles, start, hydro, tree, exports, halo_slots, reach, box_reach,
                 margin, drift0):
        self.particles = particles      # ParticleSet of the view
        self.start = start              # own particles are the block [start, start + n_own)
        self.hydro = hydro              # the scheme bound to the view
        self.tree = tree                # tree over the view
        self.exports = exports          # per rank: own indices it holds copies of (increasing)
        self.halo_slots = halo_slots    # per rank: view index of each copy of its particles, in its export order
        self.reach = reach              # per own particle: margin H + allowance when the view was built
        # own particles no rank holds a copy of: no remote particle is within their force reach
        # (the coverage checks after the density loop guarantee it), see MPIDomain._run_stages
        self.interior = np.ones(len(reach), dtype=bool)
        for e in exports:
            self.interior[e] = False
        self.box_reach = box_reach      # per own particle: the reach of its box in the summary
        self.margin = margin
        self.drift0 = drift0            # the integrator's drift_since_sort when the view was built
        # a refresh row: every field's bytes, then the particle's position in the export list
        self.layout = RowLayout.of(particles, [("export_pos", np.int64, 1)])
        self.columns = self.layout.byte_columns(particles)


class MPIDomain:
    """The particles of one MPI rank, and every operation that crosses ranks (see the module doc).

    comm                 an mpi4py communicator
    check_ids            debug mode: every step, check that each particle id lives on exactly one rank
    imbalance_threshold  repartition at a re-sort when the steps since the last partition (at
                         least one update per particle), each as long as its busiest rank's
                         updates plus STEP_COST per particle, exceed 1 + this times their mean
    halo_margin          factor on supports when choosing halo particles (doubled on a miss)
    """

    def __init__(self, comm, *, check_ids: bool = False, imbalance_threshold: float = 0.05,
                 halo_margin: float = DEFAULT_HALO_MARGIN):
        self.comm = comm
        self.rank, self.size = comm.rank, comm.size
        self.others = [r for r in range(self.size) if r != self.rank]
        self.is_root = self.rank == 0
        self.check = check_ids
        self.imbalance_threshold = imbalance_threshold
        self.halo_margin = halo_margin
        self.splits = None            # (size - 1,) uint64: rank r owns keys in [splits[r-1], splits[r])
        self._split_without_bins = False  # the splits were made before any particle had a time-step
        self._loads = []              # per step since the last re-sort: (active, own) particles
        self._balance = np.zeros(3)   # since the last partition: busiest and mean work, updates
        self.view = None              # the LocalView, built at every re-sort
        self._touched = None          # own particles changed outside the loops since the last loops
        # every copy holds its owner's fields (after a step summary or a view build; the same on
        # every rank): the next loops need not refresh the touched particles first
        self._copies_current = False
        self._timers = {"communication": 0.0, "halo_particles": 0, "halo_retries": 0,
                        "repartitions": 0, "migrated": 0, "copies_refreshed": 0}

    # -- reductions ------------------------------------------------------------------------------
    def _scalar_reduce(self, value, op):
        """Allreduce of one number through a buffer (no pickling: this runs several times a step)."""
        if isinstance(value, (bool, np.bool_)):
            kind, cast = np.int64, bool
        elif isinstance(value, (int, np.integer)) and -2**63 <= value < 2**63:
            kind, cast = np.int64, int
        elif isinstance(value, (float, np.floating)):
            kind, cast = np.float64, float
        else:
            return self.comm.allreduce(value, op=op)
        out = np.empty(1, dtype=kind)
        self.comm.Allreduce(np.array([value], dtype=kind), out, op=op)
        return cast(out[0])

    def sum(self, value):
        return self._scalar_reduce(value, MPI.SUM)

    def min(self, value):
        return self._scalar_reduce(value, MPI.MIN)

    def max(self, value):
        return self._scalar_reduce(value, MPI.MAX)

    def step_summary(self, bin_min, bin_max, updates, stop, checkpoint=False):
        """The step's summary over all ranks (see SerialDomain.step_summary). Every own particle
        changed since the last loops (the active ones, and those the limiter, feedback or a
        synchronisation kicked) also refreshes its copies here: the rows go out before the
        summary's allgather and are unpacked after it, so the ranks meet once, and the next loops
        start without an exchange."""
        pending = self._start_touched_refresh() if self.view is not None else None
        rows = self.comm.allgather((bin_min, bin_max, updates, stop, checkpoint))
        if pending is not None:
            self._finish_refresh(pending)
            self._copies_current = True
        reasons = [r[3] for r in rows if r[3] is not None]
        return (min(r[0] for r in rows), max(r[1] for r in rows), sum(r[2] for r in rows),
                reasons[0] if reasons else None, any(r[4] for r in rows))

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
            if dest.size > 1 and np.any(dest[1:] < dest[:-1]):      # most callers group rows by rank
                rows = rows[np.argsort(dest, kind="stable")]
            rows = np.ascontiguousarray(rows)
            row_bytes = rows.shape[1] * rows.dtype.itemsize
            counts = np.bincount(dest, minlength=self.size).astype(np.int64)
            recv_counts = np.empty(self.size, dtype=np.int64)
            self.comm.Alltoall(counts, recv_counts)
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

    def _to_holders(self, selected):
        """For the own particles flagged in the bool mask `selected`: (view indices, destination
        ranks, positions in the destinations' export lists), one entry per rank holding a copy."""
        v = self.view
        pos = [np.flatnonzero(selected[e]) for e in v.exports]
        dest = np.concatenate([np.full(q.size, r, dtype=np.int64) for r, q in enumerate(pos)])
        idx = v.start + np.concatenate([e[q] for e, q in zip(v.exports, pos)]).astype(np.int64)
        return idx, dest, np.concatenate(pos).astype(np.int64)

    def _holder_rows(self, selected, columns):
        """For the own particles flagged in `selected`, one row per rank holding a copy: the bytes
        of `columns`, then the particle's position in that rank's export list; and each row's
        rank (the rows are grouped by it)."""
        idx, dest, pos = self._to_holders(selected)
        rows = np.empty((len(idx), sum(c.shape[1] for c in columns) + 8), dtype=np.uint8)
        pack_rows(columns, idx, rows)
        rows[:, -8:] = pos.view(np.uint8).reshape(-1, 8)
        return rows, dest

    def _per_rank(self, rows, dest, header=None) -> dict:
        """Rows grouped by their rank `dest` as one uint8 message for each other rank, each
        message starting with `header` (uint8) if given."""
        bounds = np.searchsorted(dest, np.arange(self.size + 1))
        head = [header] if header is not None else []
        return {r: np.concatenate(head + [rows[bounds[r]:bounds[r + 1]].reshape(-1).view(np.uint8)])
                for r in self.others}

    def _start_touched_refresh(self):
        """Start refreshing every field of the own particles changed since the last loops on
        every rank holding copies of them (whole messages: a collective call or the finish
        follows at once); the pending refresh for _finish_refresh."""
        everything = np.ones(len(self.view.columns), dtype=bool)
        pending = self._start_refresh(self._touched, everything, 0, eager=False)
        self._touched[:] = False
        return pending

    # -- ordering, partition, migration and the local view ---------------------------------------
    def sort(self, sim) -> None:
        """Recompute the keys in the global frame, repartition if imbalanced, migrate the particles
        whose key left this rank's range, sort each rank's particles by (key, id), build the view."""
        p = sim.particles
        lo, span = morton_frame(p.x, p.box_size, p.periodic, p.dim)
        for k in range(p.dim):
            if not p.periodic[k]:             # the frame of the whole particle set
                x_lo = self.min(float(p.x[:, k].min()) if p.n else np.inf)
                x_hi = self.max(float(p.x[:, k].max()) if p.n else -np.inf)
                lo[k], span[k] = x_lo, max(x_hi - x_lo, 1e-300)
        keys = morton_keys(p.x, lo, span, p.dim)
        if self.splits is None or self._split_without_bins or self._imbalanced(sim.n_total):
            self.splits = self._partition(keys, p.time_bin.astype(np.int64))
            # before the first time-steps every bin is 0: split again once they are known
            self._split_without_bins = self.max(int(p.time_bin.max()) if p.n else 0) == 0
            self._loads, self._balance = [], np.zeros(3)
            self._timers["repartitions"] += 1
        dest = np.searchsorted(self.splits, keys, side="right")
        layout = RowLayout.of(p, [("sort_key", np.uint64, 1)])
        leaving = dest != self.rank
        self._timers["migrated"] += int(leaving.sum())
        arrays = {name: p[name] for name in p.field_names()}
        arrays["sort_key"] = keys
        received, _ = self._alltoallv(layout.pack(arrays, np.flatnonzero(leaving)), dest[leaving])
        stay = np.flatnonzero(~leaving)
        new = p.empty_like(stay.size + len(received), filled=False)
        new_keys = np.concatenate([keys[stay], layout.column(received, "sort_key")])
        order = curve_order(new_keys, np.concatenate([p.ids[stay], layout.column(received, "ids")]))
        slot = np.empty(new.n, dtype=np.int64)           # new index of stayers, then arrivals
        slot[order] = np.arange(new.n)
        columns = layout.byte_columns(new)
        copy_rows(layout.byte_columns(p), stay.astype(np.int64), columns, slot[:stay.size])
        unpack_rows(columns, slot[stay.size:], received)
        self._build_view(sim, new, new_keys[order], self.halo_margin)

    def _imbalanced(self, n_total: int) -> bool:
        """Whether the steps since the last partition took more than 1 + imbalance_threshold
        times as long as balanced ones would have, in the work model of _partition; judged only
        over at least one update per particle (a few steps say little). Folds the steps since the
        last re-sort into the running sums."""
        mine = np.array(self._loads, dtype=np.float64).reshape(-1, 2)
        loads = np.empty((self.size,) + mine.shape)
        self.comm.Allgather(mine, loads)
        self._loads = []
        busiest = loads[:, :, 0].max(axis=0).sum() + STEP_COST * loads[:, :, 1].max(axis=0).sum()
        mean = (loads[:, :, 0].sum() + STEP_COST * loads[:, :, 1].sum()) / self.size
        self._balance += [busiest, mean, loads[:, :, 0].sum()]
        busiest, mean, updates = self._balance
        return updates >= n_total and busiest > (1 + self.imbalance_threshold) * mean

    def _partition(self, keys, bins) -> np.ndarray:
        """Splits of the curve for the particles' current keys and time-step bins that minimise
        the modelled wall time of a cycle of steps. Ranks meet several times a step, so a step
        takes as long as its busiest rank: the cost of a cycle is, summed over the steps of the
        cycle, the largest number of active particles on a rank (a step that ends bin L activates
        every bin <= L) plus STEP_COST times the largest number of particles. Candidates: the
        splits that balance the expected work (updates plus STEP_COST per particle and step) and
        those that balance each step's active particles; the cheapest wins (ties: the first)."""
        b_min = self.min(int(bins.min()) if bins.size else NO_BIN)
        b_max = self.max(int(bins.max()) if bins.size else 0)
        levels = np.arange(b_min, max(b_max, b_min) + 1)
        # fraction of a cycle's steps whose active bins are exactly those <= L
        freq = np.ldexp(1.0, b_min - levels - 1)
        freq[-1] *= 2.0
        order = np.argsort(keys, kind="stable")
        k_sorted, b_sorted = keys[order], bins[order]
        active = (b_sorted[:, None] <= levels[None, :]).astype(np.float64)
        work = np.ldexp(1.0, -b_sorted) + STEP_COST * np.ldexp(1.0, -b_min)
        candidates = self._split(k_sorted, np.column_stack([work, active]))
        # per candidate: each rank's active particles per level and its particle count
        cum = np.zeros((len(keys) + 1, len(levels) + 1))
        cum[1:, :-1] = np.cumsum(active, axis=0)
        cum[1:, -1] = np.arange(1, len(keys) + 1)
        edges = np.searchsorted(k_sorted, candidates, side="left")          # (candidates, size - 1)
        at = np.concatenate([np.zeros((len(candidates), 1), dtype=np.int64), edges,
                             np.full((len(candidates), 1), len(keys))], axis=1)
        per_rank = self._array_reduce(np.ascontiguousarray(np.diff(cum[at], axis=1)), MPI.SUM)
        busiest = per_rank.max(axis=1)                                      # (candidates, levels + 1)
        cost = busiest[:, :-1] @ freq + STEP_COST * busiest[:, -1]
        return candidates[int(np.argmin(cost))]

    def _split(self, k_sorted, weights) -> np.ndarray:
        """For every column of `weights` (particles in the order of the sorted keys `k_sorted`),
        the keys splitting the curve into `size` ranges of equal total weight: (columns, size - 1),
        by bisection on the key value, one small allreduce per bit."""
        cum = np.zeros((len(k_sorted) + 1, weights.shape[1]))
        cum[1:] = np.cumsum(weights, axis=0)
        total = self._array_reduce(np.ascontiguousarray(cum[-1]), MPI.SUM)
        targets = total[:, None] * (np.arange(1, self.size) / self.size)[None, :]
        columns = np.arange(weights.shape[1])[:, None]
        lo = np.zeros(targets.shape, dtype=np.uint64)
        hi = np.full(targets.shape, np.uint64(1) << np.uint64(63), dtype=np.uint64)
        for _ in range(64):
            mid = lo + (hi - lo) // np.uint64(2)
            below = self._array_reduce(cum[np.searchsorted(k_sorted, mid, side="left"), columns], MPI.SUM)
            left = below >= targets
            hi = np.where(left, mid, hi)
            lo = np.where(left, lo, mid + np.uint64(1))
            if np.all(lo >= hi):
                break
        return lo

    def _build_view(self, sim, own, keys, margin) -> None:
        """Make the local view of the own particles `own` ((key, id) order, Morton keys `keys`):
        receive copies of the remote particles within reach, merge in curve order, and hand the
        integrator the own block of it."""
        gamma = sim.kernel.gamma
        H = gamma * own.h
        h_min = self.min(float(own.h.min()) if own.n else np.inf)
        allowance = 2.0 * RESORT_DRIFT_FRACTION * h_min   # two particles' drift until the next re-sort
        reach = margin * H + allowance
        boxes = self.comm.allgather(self._boxes(own.x, reach))
        own_tree = Tree(own.x, H, keys, own.box_size, own.periodic)
        exports = []
        for r, (lo, hi, R) in enumerate(boxes):
            near = (tree_points_near_boxes(own_tree, own.x, H, margin, allowance, lo, hi, R)
                    if r != self.rank else np.zeros(0, dtype=np.uint8))
            exports.append(np.flatnonzero(near))
        dest = np.concatenate([np.full(e.size, r, dtype=np.int64) for r, e in enumerate(exports)])
        layout = RowLayout.of(own, [("sort_key", np.uint64, 1)])
        sent = np.concatenate(exports).astype(np.int64)
        rows = np.empty((sent.size, layout.row_bytes), dtype=np.uint8)
        pack_rows(layout.byte_columns(own), sent, rows)
        rows[:, -8:] = keys[sent].view(np.uint8).reshape(-1, 8)
        received, sources = self._alltoallv(rows, dest)
        # The ranks own consecutive ranges of the curve and each sends its copies in its own
        # (key, id) order, so the view in curve order is: the copies from lower ranks, the own
        # particles, the copies from higher ranks.
        start = sources[self.rank].start            # (a rank sends itself nothing)
        n_own, n = own.n, own.n + len(received)
        slots = np.arange(n, dtype=np.int64)
        copy_slots = np.concatenate([slots[:start], slots[start + n_own:]])
        view_keys = np.empty(n, dtype=np.uint64)
        view_keys[start:start + n_own] = keys
        view_keys[copy_slots] = layout.column(received, "sort_key")
        if n > 1 and np.any(view_keys[1:] < view_keys[:-1]):
            raise RunError("MPI decomposition: the ranks' ranges of the curve overlap")
        full = own.empty_like(n, filled=False)
        columns = layout.byte_columns(full)
        copy_rows(layout.byte_columns(own), slots[:n_own], columns, slots[start:start + n_own])
        unpack_rows(columns, copy_slots, received)
        halo_slots = [copy_slots[s] for s in sources]
        sim.adopt(full.view(start, start + n_own))
        sim.tree_keys = keys
        sim.tree = None                       # the loops use the view's tree
        hydro = sim.scheme.bind(full, sim.kernel, sim.core_params, sim.hydro.params, sim.gamma)
        tree = Tree(full.x, gamma * full.h, view_keys, full.box_size, full.periodic)
        _, _, R = boxes[self.rank]
        self.view = LocalView(full, start, hydro, tree, exports, halo_slots, reach,
                              np.repeat(R, BOX_CHUNK)[:n_own], margin, sim.drift_since_sort)
        self._touched = np.zeros(n_own, dtype=bool)
        self._copies_current = True
        self._timers["halo_particles"] += len(received)

    # -- the integrator's hooks ------------------------------------------------------------------
    def drift(self, sim, dt: float) -> float:
        """Drift the whole view (own particles and copies) by dt; returns the largest |v_full|^2
        of the own particles."""
        v = self.view
        return v.hydro.drift(dt, v.start, v.start + sim.particles.n)

    def touch(self, idx) -> None:
        """Own particles idx changed outside the loops: refresh their copies before the next loops."""
        if self.view is not None:
            self._touched[idx] = True

    def loops(self, sim, active, stages) -> None:
        """Run the stages on this rank's active particles in its view (see the module doc)."""
        if not self._copies_current:              # after the start-up, which has no step summary
            self._finish_refresh(self._start_touched_refresh())
        elif self._touched.any():
            raise RunError("MPI decomposition: particles changed between the step summary and the loops")
        self._touched[:] = False
        v = self.view
        act = (v.start + np.asarray(active, dtype=np.int64))
        saved = np.empty((act.size, v.layout.row_bytes), dtype=np.uint8)
        pack_rows(v.columns, act, saved)          # to restore them for a retry, and to see what changed
        while not self._run_stages(sim, active, stages, saved):
            unpack_rows(self.view.columns, self.view.start + np.asarray(active, dtype=np.int64), saved)
            self._timers["halo_retries"] += 1
            self._build_view(sim, sim.particles, sim.tree_keys, 2.0 * self.view.margin)
        self._touched[active] = True
        if "convert" in stages:
            self._touched[:] = True
        self._copies_current = False
        self._loads.append((len(active), sim.particles.n))

    def _run_stages(self, sim, active, stages, saved) -> bool:
        """The stages in the view; False (on every rank) if the view did not cover an h iteration
        or a drifted support. After each stage but the last the active particles' copies get the
        fields that changed since the copies last got them (`saved`: the rows at the start).

        The refresh before a gradient or force loop overlaps with the sums of the interior active
        particles (those no other rank holds a copy of): the coverage checks guarantee that no
        copy lies within their reach, so their sums never read a copy; for the force loop the
        copies' h are zeroed meanwhile so that the symmetric neighbour search cannot pick one up
        either. The rank then waits only if another rank is still in its earlier loop after that
        work."""
        v = self.view
        m = v.particles
        gamma = sim.kernel.gamma
        rows = v.start + np.asarray(active, dtype=np.int64)  # the active particles in the view
        act = rows.astype(np.int32)
        is_active = np.zeros(sim.particles.n, dtype=bool)
        is_active[active] = True
        drift = 2.0 * (sim.drift_since_sort - v.drift0)      # two particles' drift since the build
        held = saved                                         # the active rows as their copies hold them
        pending = None                                       # a refresh under way
        exchange = sim.scheme.exchanges_pairs
        for k, stage in enumerate(stages):
            uncovered = 0
            if stage == "force" and exchange:
                if pending is not None and not self._finish_refresh(pending):
                    return False
                self._exchange_sums(sim, act)
            elif stage in ("gradient", "force") and pending is not None and act.size:
                inner = v.interior[np.asarray(active, dtype=np.int64)]
                if inner.any():
                    self._interior_sums(sim, act[inner], stage)
                if not self._finish_refresh(pending):
                    return False
                if not inner.all():
                    sim.run_stage(v.hydro, v.tree, act[~inner], stage, prepare=False)
                if stage == "gradient":                      # once every gradient sum is done
                    sim.run_stage(v.hydro, v.tree, act, "prepare_force")
            else:
                if pending is not None and not self._finish_refresh(pending):
                    return False
                if stage == "density":
                    h_seen = np.zeros(m.n)
                    if act.size:
                        sim.run_stage(v.hydro, v.tree, act, stage, h_seen)
                    gathered = np.all(gamma * h_seen[act] + drift <= v.box_reach[active])
                    exported = np.all(gamma * sim.particles.h + drift <= v.reach)
                    uncovered = int(not (gathered and exported))
                elif act.size:
                    sim.run_stage(v.hydro, v.tree, act, stage)
            pending = None
            if k < len(stages) - 1:
                pending = self._start_refresh(is_active, changed_columns(v.columns, rows, held), uncovered)
                if k < len(stages) - 2:                      # another refresh follows
                    held = np.empty_like(saved)
                    pack_rows(v.columns, rows, held)
            elif stage == "density":                         # the last stage: only the check
                if self._array_reduce(np.array([uncovered], dtype=np.int64), MPI.MAX)[0]:
                    return False
        return pending is None or self._finish_refresh(pending)

    def _exchange_sums(self, sim, act) -> None:
        """The pair-exchange loop of the view, once the copies are refreshed: every own particle
        sums its pairs with an active member, the member a copy included, so an own inactive
        particle receives the increments of a remote active partner (each side evaluates the pair
        itself, in the serial order, from the same bits). A copy is active when its bin is at most
        the largest bin active on any rank (its bin is current since the step summary)."""
        v = self.view
        bins = v.particles.time_bin
        top = self.max(int(bins[act].max()) if act.size else -1)
        lo, hi = v.start, v.start + sim.particles.n
        copies = np.concatenate([np.arange(lo), np.arange(hi, v.particles.n)])
        active = np.sort(np.concatenate([act, copies[bins[copies] <= top]])).astype(np.int32)
        if active.size:
            sim.run_stage(v.hydro, v.tree, active, "force", own=(lo, hi))

    def _interior_sums(self, sim, act, stage) -> None:
        """The gradient sums (without prepare_force) or the force loop of interior active
        particles `act` (view indices) while the copies are not yet refreshed. Their gather
        neighbours are all own particles; for the symmetric force search the copies' smoothing
        lengths are zeroed meanwhile, so that no copy can be a neighbour (see _run_stages)."""
        v = self.view
        if stage == "gradient":
            sim.run_stage(v.hydro, v.tree, act, stage, prepare=False)
            return
        h = v.particles.h
        lo, hi = v.start, v.start + sim.particles.n
        kept = np.concatenate([h[:lo], h[hi:]])
        h[:lo] = 0.0
        h[hi:] = 0.0
        try:
            sim.run_stage(v.hydro, v.tree, act, stage)
        finally:
            h[:lo] = kept[:lo]
            h[hi:] = kept[lo:]

    def _start_refresh(self, selected, changed, uncovered: int, eager: bool = True):
        """Send, to every other rank, this rank's coverage flag and the changed columns (mask
        `changed` over the view's columns) of its particles flagged in `selected` that the rank
        holds copies of. Returns (flag, the Exchange) for _finish_refresh."""
        v = self.view
        changed = np.asarray(changed, dtype=bool)
        rows, dest = self._holder_rows(selected, [c for c, keep in zip(v.columns, changed) if keep])
        header = np.concatenate([[uncovered], changed]).astype(np.int64).view(np.uint8)
        capacities = {r: header.size + len(v.halo_slots[r]) * v.layout.row_bytes for r in self.others}
        return uncovered, Exchange(self.comm, REFRESH_TAG, self._per_rank(rows, dest, header), capacities,
                                   self._timers, eager)

    def _finish_refresh(self, pending) -> bool:
        """Complete a refresh of _start_refresh: unpack every rank's rows into its copies.
        False (the same on every rank: each hears every flag) if some view was not covered."""
        uncovered, exchange = pending
        v = self.view
        ok = not uncovered
        header_bytes = 8 * (1 + len(v.columns))
        for r, message in exchange.finish().items():
            flags = message[:header_bytes].view(np.int64)
            if flags[0]:
                ok = False
            columns = [c for c, keep in zip(v.columns, flags[1:]) if keep]
            received = message[header_bytes:].reshape(-1, sum(c.shape[1] for c in columns) + 8)
            export_pos = np.ascontiguousarray(received[:, -8:]).view(np.int64).reshape(-1)
            unpack_rows(columns, v.halo_slots[r][export_pos], received)
            self._timers["copies_refreshed"] += len(received)
        return ok

    # -- time-step limiter, feedback targets, outputs, checks ------------------------------------
    def limiter_marks(self, sim, starting) -> np.ndarray:
        """Marks of this rank's particles from the particles starting a step now on every rank
        within their reach: each starting particle's new bin goes to the ranks holding a copy of
        it, and while those messages travel the rank walks its own markers. Only markers more than
        2 bins below this rank's longest step can mark one of its particles."""
        v = self.view
        m = v.particles
        own = sim.particles
        is_starting = np.zeros(own.n, dtype=bool)
        is_starting[starting] = True
        idx, dest, pos = self._to_holders(is_starting)
        rows = np.column_stack([pos, m.time_bin[idx].astype(np.int64)])
        exchange = Exchange(self.comm, LIMITER_TAG, self._per_rank(rows, dest),
                            {r: 16 * len(v.halo_slots[r]) for r in self.others}, self._timers)
        bin_max = int(own.time_bin.max()) if own.n else 0
        H = sim.kernel.gamma * m.h
        # positions have not changed since the force loop fitted the view's tree to them
        marks = np.full(m.n, NO_BIN, dtype=np.int8)

        def walk(slots, bins):
            keep = bins.astype(np.int64) + 2 < bin_max
            if keep.any():
                np.minimum(marks, limiter_marks(v.tree, m.x, H, m.time_bin, slots[keep], bins[keep],
                                                target_start=v.start, target_stop=v.start + own.n), out=marks)

        walk(v.start + np.asarray(starting, dtype=np.int64), own.time_bin[starting])
        for r, message in exchange.finish().items():
            got = message.view(np.int64).reshape(-1, 2)
            walk(v.halo_slots[r][got[:, 0]], got[:, 1].astype(np.int8))
        return marks[v.start:v.start + own.n]

    def gather_list(self, items: list):
        """Every rank's items, joined in rank order, on rank 0; None elsewhere."""
        parts = self.comm.gather(items, root=0)
        return [item for part in parts for item in part] if self.is_root else None

    def gather_restart(self, arrays: dict, state: dict):
        """Every rank's restart arrays, joined in rank (= curve) order, and a state that holds every
        rank's own (counters, effects' states) and the split of the curve, on rank 0; None
        elsewhere."""
        counts = self.comm.allgather(len(arrays["tree_keys"]))
        parts = {name: self.comm.gather(np.ascontiguousarray(arrays[name]), root=0) for name in sorted(arrays)}
        states = self.comm.gather(state, root=0)
        if not self.is_root:
            return None
        whole = {name: np.concatenate(p) for name, p in parts.items()}
        return whole, {**states[0], "n": int(sum(counts)), "ranks": states, "rank_counts": counts,
                       "splits": [int(k) for k in self.splits], "split_without_bins": self._split_without_bins}

    def scatter_restart(self, arrays: dict, state: dict, path) -> tuple[dict, dict]:
        """This rank's particles and state from a restart file written by as many ranks."""
        check_restart_ranks(state, self.size, path)
        counts = state["rank_counts"]
        first = int(sum(counts[:self.rank]))
        mine = {name: a[first:first + counts[self.rank]] for name, a in arrays.items()}
        self.splits = np.array(state["splits"], dtype=np.uint64)
        self._split_without_bins = bool(state["split_without_bins"])
        self._loads, self._balance = [], np.zeros(3)
        return mine, state["ranks"][self.rank]

    def restored(self, sim) -> None:
        """After a restart: the view over the restored own particles, in their stored order."""
        self._build_view(sim, sim.particles, sim.tree_keys, self.halo_margin)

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
