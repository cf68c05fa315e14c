"""Invariants of a run, checked every step in check mode (`sph run --check`, `sph check`):

* no NaN or infinity in any floating-point field;
* u (and any entropy field A) at or above the floor, density positive;
* h inside [h_min, h_max];
* every particle inside the box on periodic axes;
* total energy, including what effects add (feedback) or remove (cooling) and the external
  potential energy, within `energy_tolerance` of its start value (when set);
* total momentum within `momentum_tolerance` (relative to sum m |v|) when no external force acts.

A violation writes a diagnostic file (step, time, the offending particles' ids, all their fields and
their neighbours' ids) and a crash snapshot next to the outputs, then stops the run with a message
naming the particles. A normal snapshot is never written with bad values. Under MPI every rank
checks its own particles and all ranks fail a check together (sums and flags are reduced over the
ranks); rank 0 writes the diagnostics of every rank's offending particles and the crash snapshot.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np


class InvariantViolation(RuntimeError):
    """An invariant failed; the message names the check, the step and the particles."""


class InvariantChecker:
    """energy_tolerance / momentum_tolerance: relative bounds (None: not checked)."""

    def __init__(self, energy_tolerance: float | None = None, momentum_tolerance: float | None = None):
        self.energy_tolerance = energy_tolerance
        self.momentum_tolerance = momentum_tolerance
        self.E0 = None
        self.P0 = None
        self.checks = 0

    def budget(self, sim) -> tuple[float, np.ndarray, float]:
        """Total energy corrected for effects (E + E_radiated - E_injected), momentum, and sum m|v|
        (over all ranks under MPI)."""
        s = sim.statistics()
        injected = sim.domain.sum(float(sum(getattr(e, "injected", 0.0) for e in sim.effects)))
        E = s["E_kin"] + s["E_int"] + s.get("E_pot", 0.0) + s.get("E_rad", 0.0) - injected
        p = sim.particles
        return E, s["mom"], sim.domain.sum(float(np.sum(p.m * np.linalg.norm(p.v, axis=1))))

    def start(self, sim):
        self.E0, self.P0, _ = self.budget(sim)

    def check(self, sim):
        """Raise InvariantViolation (after writing the diagnostics) if any invariant fails."""
        self.checks += 1
        p = sim.particles
        for name in p.field_names():
            arr = p[name]
            if arr.dtype.kind == "f":
                self._bound(sim, ~np.isfinite(arr.reshape(p.n, -1)).all(axis=1),
                            f"field {name!r} is NaN or infinite")
        u_min = sim.core_params["u_min"]
        self._bound(sim, p.u < u_min * (1 - 1e-12), f"u below the floor {u_min:.6g}")
        if p.has("A"):
            self._bound(sim, p["A"] < 0, "entropy A negative")
        self._bound(sim, p.rho <= 0, "density not positive")
        h_max = sim.core_params["h_max"]
        self._bound(sim, (p.h <= sim.core_params["h_min"]) | (p.h > h_max * (1 + 1e-12)),
                    f"h outside (h_min, h_max = {h_max:.6g}]")
        for k in range(p.dim):
            if p.periodic[k]:
                self._bound(sim, (p.x[:, k] < 0) | (p.x[:, k] >= p.box_size[k]), f"outside the box along axis {k}")
        if self.E0 is None or (self.energy_tolerance is None and self.momentum_tolerance is None):
            return
        E, P, mv = self.budget(sim)
        if self.energy_tolerance is not None and abs(E - self.E0) > self.energy_tolerance * abs(self.E0):
            self.fail(sim, f"total energy {E:.10g} drifted from {self.E0:.10g} by more than "
                           f"{self.energy_tolerance:g} (relative)", None)
        external = any(e.section == "ExternalPotential" for e in sim.effects)
        if self.momentum_tolerance is not None and not external and mv > 0:
            dP = np.linalg.norm(P - self.P0) / mv
            if dP > self.momentum_tolerance:
                self.fail(sim, f"total momentum changed by {dP:.3g} of sum m|v| "
                               f"(tolerance {self.momentum_tolerance:g})", None)

    def _bound(self, sim, bad, what):
        """Fail if any particle on any rank is flagged in `bad` (every rank decides alike)."""
        if sim.domain.max(bool(np.any(bad))):
            self.fail(sim, what, bad)

    def fail(self, sim, what: str, bad):
        """Write the diagnostic file and a crash snapshot (under MPI: every rank calls this; rank 0
        writes both, with the offending particles of every rank), then raise."""
        p = sim.particles
        idx = np.flatnonzero(bad)[:20] if bad is not None else np.zeros(0, dtype=np.int64)
        report = {"check": what, "step": sim.step, "time": sim.timeline.time(sim.ti_current),
                  "scheme": sim.scheme.name, "particles": []}
        neighbours = None
        if idx.size and sim.tree is not None:
            with np.errstate(all="ignore"):
                H = np.nan_to_num(sim.kernel.gamma * p.h, nan=0.0, posinf=0.0)
                x = np.nan_to_num(p.x)
                try:
                    neighbours = sim.tree.neighbour_lists(np.ascontiguousarray(x), np.ascontiguousarray(H), False)
                except Exception:          # the tree itself may hold the bad values
                    neighbours = None
        for i in idx:
            entry = {name: np.asarray(p[name][i]).tolist() for name in p.field_names()}
            if neighbours is not None:
                off, nb = neighbours
                entry["neighbour_ids"] = p.ids[nb[off[i]:off[i + 1]]].tolist()
            report["particles"].append(entry)
        report["particles"] = sim.domain.gather_list(report["particles"])
        diag = Path(sim.output_dir) / f"crash_{sim.step:06d}.json"
        if sim.domain.is_root:
            sim.output_dir.mkdir(parents=True, exist_ok=True)
            diag.write_text(json.dumps(report, indent=1, default=str))
        crash = sim.write_crash_snapshot()
        ids = [entry["ids"] for entry in report["particles"] or []][:20]
        raise InvariantViolation(f"step {sim.step} (t = {report['time']:.6g}): {what}"
                                 + (f" for particle ids {ids}" if ids else "")
                                 + f"; diagnostics in {diag}, crash snapshot {crash}")
