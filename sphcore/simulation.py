"""One run of a scene: set-up from the validated configuration, the KDK loop, outputs.

Time integration: KDK leapfrog with individual time-steps on
power-of-two bins of the integer time-line; only particles whose step ends now run the loops, the
others are drifted. The time-step limiter keeps neighbours within two bins and wakes up inactive
particles (section 4). `TimeIntegration:global_timestep` puts every particle on the smallest bin.
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
import time as wallclock
from pathlib import Path

import numpy as np

from . import problems
from .domain import SerialDomain
from .energy_budget import EnergyLedger
from .effects import effect_classes
from .ic_file import read_ic_file, share
from .ic_options import apply_ic_options
from .kernels import KernelFunction
from .memory import check_memory, scene_memory
from .particles import ParticleSet
from .provenance import provenance_lines
from .restart import read_restart, restart_paths, write_restart
from .run_errors import RunError
from .run_files import StatisticsFile, TimestepsFile, compute_statistics, write_text_atomic
from .scheme import get_scheme
from .snapshot import snapshot_name, write_snapshot
from .timeline import MAX_NR_TIMESTEPS, NO_BIN, TimeLine, constrain_bins, dti_of_bin, max_active_bin
from .units import UnitSystem, mean_molecular_weight

#: The particles are re-sorted along the Morton curve (and the tree rebuilt) once the largest drift
#: since the last sort may exceed this fraction of the smallest smoothing length; on other steps
#: the tree is only refitted (boxes and H_max), which keeps every query exact but less tight.
RESORT_DRIFT_FRACTION = 0.5


def load_initial_conditions(scene, units: UnitSystem, domain=None):
    """ICs from the scene's generator or its SWIFT/GADGET file with SWIFT's InitialConditions
    options applied (sphcore.ic_options), validated; with an MPI `domain`, this rank's contiguous
    share of them (a file is read only where this rank's share lies, unless the options renumber
    or copy the particles, which needs all of them)."""
    domain = domain or SerialDomain()
    ic = scene.sections["InitialConditions"]
    sph = scene.sections["SPH"]
    generated = bool(ic.get("generator"))
    whole = generated or ic["remap_ids"] or ic["replicate"] > 1
    if generated:
        module = problems.get_problem(ic["generator"])
        ics = module.generate(ic["dimension"], gamma=sph["adiabatic_index"], eta=sph["resolution_eta"],
                              **problems.scene_options(module, ic))
    else:
        path = Path(ic["file_name"])
        if not path.is_absolute() and not path.exists():
            beside = Path(scene.path).parent / path
            path = beside if beside.exists() else path
        ics = read_ic_file(path, periodic=ic["periodic"], units=units,
                           smoothing_length_scaling=ic["smoothing_length_scaling"],
                           part=(0, 1) if whole else domain.part(),
                           clean_h_eta=sph["resolution_eta"] if ic["cleanup_smoothing_lengths"] else None)
    apply_ic_options(ics, ic)
    if whole and domain.size > 1:
        mine = share(ics.n, domain.part())
        for name in ("x", "v", "m", "u", "h", "ids"):
            setattr(ics, name, getattr(ics, name)[mine])
    domain.validate(ics)
    return ics


def _check_memory(scene, domain) -> None:
    """Refuse a run that will not fit in this machine's memory, before its particles exist."""
    from .openmp import has_openmp, max_threads

    found = scene_memory(scene, threads=max_threads() if has_openmp() else 1, ranks=domain.size)
    if found is None:
        return
    share = 1.0
    if domain.comm is not None:
        from mpi4py import MPI
        machine = domain.comm.Split_type(MPI.COMM_TYPE_SHARED)
        share = machine.size / domain.size
        machine.Free()
    estimate, where = found
    check_memory(estimate, f"{scene.path}: InitialConditions: {where}", share=share)


class Simulation:
    """A scene set up and ready to run.

    scene       a validated sphcore.config.Scene
    output_dir  folder for statistics.txt, timesteps.txt, the parameter and restart files, with the
                snapshots in its Snapshots:subdir (created)
    overwrite   replace existing output files instead of refusing
    progress    show a progress bar (simulation time, steps, particle-updates/s)
    domain      which particles this process owns (default: all; drivers/mpi_domain.py for MPI)
    """

    def __init__(self, scene, output_dir, *, overwrite: bool = False, progress: bool = True,
                 ics=None, domain=None):
        self.scene = scene
        self.domain = domain = domain or SerialDomain()
        self.output_dir = Path(output_dir)
        self.overwrite = overwrite
        self.progress = progress
        sec = scene.sections
        sph = sec["SPH"]
        self.units = UnitSystem.from_config(sec["InternalUnitSystem"])
        self.gamma = sph["adiabatic_index"]
        self.scheme = get_scheme(scene.scheme_name)
        if ics is None:
            _check_memory(scene, domain)
        self.ics = ics if ics is not None else load_initial_conditions(scene, self.units, domain)
        ics = self.ics
        self.kernel = KernelFunction(sph["kernel"], ics.dim, sph["resolution_eta"])
        H_max = 0.5 * min(ics.box_size[k] for k in range(ics.dim) if ics.periodic[k]) if ics.periodic[:ics.dim].any() else np.inf
        p = ParticleSet(ics.n, ics.dim, ics.box_size, ics.periodic)
        for name in ("x", "v", "m", "u", "h", "ids"):
            p[name] = getattr(ics, name)
        h_max0 = domain.max(float(p.h.max()) if p.n else 0.0)
        if self.kernel.gamma * h_max0 >= H_max:
            raise RunError(f"the kernel support of the initial smoothing lengths ({self.kernel.gamma * h_max0:.4g}) "
                           f"does not fit in half the periodic box ({H_max:.4g}); use more particles or a larger box")
        self.particles = p
        X, T_ion = sph["H_mass_fraction"], sph["H_ionization_temperature"]
        T_min = sph["minimal_temperature"]
        u_min = 0.0
        with np.errstate(over="ignore"):             # an overflow is refused just below
            if T_min > 0:
                u_min = float(self.units.temperature_to_internal_energy(
                    T_min, mean_molecular_weight(T_min, X, T_ion), self.gamma))
            if sph["initial_temperature"] > 0:
                T0 = sph["initial_temperature"]
                p.u[:] = self.units.temperature_to_internal_energy(T0, mean_molecular_weight(T0, X, T_ion),
                                                                   self.gamma)
        for key, u in (("minimal_temperature", u_min), ("initial_temperature", p.u[0] if p.n else 0.0)):
            if not np.isfinite(u):
                raise RunError(f"{scene.path}: SPH:{key} = {sph[key]:g} K is an internal energy beyond "
                               f"double precision in these units")
        ti = sec["TimeIntegration"]
        self.timeline = TimeLine(ti["time_begin"], ti["time_end"], ti["dt_min"], ti["dt_max"])
        self.core_params = {
            "h_tolerance": sph["h_tolerance"], "h_max": min(sph["h_max"], H_max / self.kernel.gamma),
            "h_min": 0.0, "CFL_condition": sph["CFL_condition"],
            "max_volume_change": sph["max_volume_change"], "u_min": u_min,
            "max_ghost_iterations": sph["max_ghost_iterations"],
            "use_mass_weighted_num_ngb": sph["use_mass_weighted_num_ngb"],
            "time_base": self.timeline.time_base,
        }
        self.effects = []
        for name, cls in effect_classes().items():
            if name in sec:
                for spec in cls.fields:
                    p.declare(spec)
                self.effects.append(cls(sec[name], self))
        self.ledger = EnergyLedger(p)
        self.core_params["u_min"] = max([u_min] + [getattr(e, "u_floor", 0.0) for e in self.effects])
        scheme_params = {q.name: sph[q.name] for q in self.scheme.parameters}
        self.hydro = self.scheme.bind(p, self.kernel, self.core_params, scheme_params, self.gamma)
        self.tree = None
        self.drift_since_sort = 0.0
        self.timers = {"tree": 0.0, "density": 0.0, "gradient": 0.0, "force": 0.0, "other": 0.0}
        self.updates = 0
        self.n_total = domain.sum(p.n)
        self.step = 0
        self.ti_current = 0
        self.t_drifted = self.timeline.time_begin
        self.global_timestep = ti["global_timestep"]
        self._feedback = []
        self.snapshots = []
        self.out_times, self.stat_times = [], []
        self.limited = self.synchronised = 0
        self.tree_keys = None
        self.time_limit_hours = 0.0
        self._stop = None
        self._start = None
        self._wall_before = 0.0
        self._last_restart_wall = 0.0
        self._overwrite_from = None
        self.invariants = None          # an InvariantChecker in check mode
        self.limiter = ti["time_step_limiter"] and not self.global_timestep

    @property
    def all_active(self) -> np.ndarray:
        return np.arange(self.particles.n, dtype=np.int32)

    def adopt(self, particles: ParticleSet) -> None:
        """Make `particles` this process's particle set (after an MPI migration) and rebind the scheme."""
        self.particles = particles
        self.hydro = self.scheme.bind(particles, self.kernel, self.core_params, self.hydro.params, self.gamma)

    def run_stage(self, hydro, tree, active, stage: str, h_seen=None, prepare: bool = True,
                  own=None) -> None:
        """One hydro stage (sphcore.domain.STAGES) of `hydro` for the active particles, timed.
        `prepare` false: the gradient sums only (an MPI rank sums its interior particles first);
        stage "prepare_force" then finishes them. `own`: see BoundScheme.force."""
        t0 = wallclock.perf_counter()
        if stage == "density":
            hydro.density(tree, active, h_seen)
        elif stage == "convert":
            hydro.convert_quantities()
        elif stage == "gradient":
            hydro.gradient(tree, active, prepare)
        elif stage == "prepare_force":
            hydro.prepare_force(active)
        else:
            hydro.force(tree, active, own)
        timer = {"convert": "density", "prepare_force": "gradient"}.get(stage, stage)
        self.timers[timer] += wallclock.perf_counter() - t0

    # -- outputs ---------------------------------------------------------------------------------
    def hydro_scheme_attributes(self) -> dict:
        sph = self.scene.sections["SPH"]
        attrs = {"Scheme": self.scheme.name, "Kernel function": self.kernel.name,
                 "Adiabatic index": self.gamma, "Kernel eta": sph["resolution_eta"],
                 "Kernel target N_ngb": self.kernel.neighbour_number(sph["resolution_eta"]),
                 "CFL parameter": sph["CFL_condition"], "Smoothing length tolerance": sph["h_tolerance"],
                 "Thermal variable": self.scheme.thermodynamic_variable,
                 "Kernel gamma": self.kernel.gamma, "Kernel delta N_ngb": 0.0,
                 "Neighbour number definition": ("mass-weighted" if sph["use_mass_weighted_num_ngb"]
                                                 else "unweighted"),
                 "MHD Scheme": "None",
                 "Maximal smoothing length [internal units]": self.core_params["h_max"],
                 "Volume log(max(delta h))": float(np.log(sph["max_volume_change"])),
                 "Volume max change time-step": sph["max_volume_change"],
                 "Max ghost iterations": np.array([sph["max_ghost_iterations"]], np.int32),
                 "Minimal temperature": sph["minimal_temperature"],
                 "Minimal energy per unit mass": self.core_params["u_min"],
                 "Initial temperature": sph["initial_temperature"],
                 "Hydrogen mass fraction": sph["H_mass_fraction"],
                 "Hydrogen ionization transition temperature": sph["H_ionization_temperature"]}
        attrs.update({f"{k}": v for k, v in self.hydro.params.items()})
        return attrs

    def snapshot_header(self) -> dict:
        """SWIFT's Header attributes that come from the run: the time-line's tick (TimeBase_dt) and
        the shift applied to the ICs (Shift)."""
        shift = np.zeros(3)
        shift[:] = self.scene.sections["InitialConditions"]["shift"]
        return {"TimeBase_dt": np.array([self.timeline.time_base]), "TimeBase_dloga": np.array([0.0]),
                "Shift": shift}

    def snapshot_folder(self) -> Path:
        """Where the snapshots go: Snapshots:subdir inside the output folder (SWIFT's rule)."""
        return self.output_dir / self.scene.sections["Snapshots"]["subdir"]

    def write_parameter_files(self) -> list[Path]:
        """SWIFT's ``used_parameters.yml`` (every key the run reads, defaults filled in) and
        ``unused_parameters.yml`` (keys given but not read, with the reason) in the output folder;
        the first given back to ``sph run`` runs the same simulation."""
        header = provenance_lines()
        self.output_dir.mkdir(parents=True, exist_ok=True)
        paths = []
        for name, text in (("used_parameters.yml", self.scene.to_yaml(header)),
                           ("unused_parameters.yml", self.scene.unused_yaml(header))):
            write_text_atomic(self.output_dir / name, text)
            paths.append(self.output_dir / name)
        return paths

    def snapshot_times(self) -> list[float]:
        """The times of the snapshots a run from the start writes (internal units): every
        Snapshots:delta_time from time_first, and a final one at time_end (SWIFT always writes
        one when the run ends, numbered after the others)."""
        snap, tl = self.scene.sections["Snapshots"], self.timeline
        times = _schedule(snap["time_first"], snap["delta_time"], tl.time_begin, tl.time_end)
        if times and abs(times[-1] - tl.time_end) <= 1e-12 * abs(tl.time_end):
            return times
        return times + [tl.time_end]

    def statistics(self) -> dict:
        """Conserved quantities for statistics.txt, with the effects' columns (E_pot, E_rad, E_inj)
        and the energy the floors and limits added (E_floor, sphcore.energy_budget)."""
        stats = compute_statistics(self.particles, comm=self.domain.comm)
        for effect in self.effects:
            stats.update({k: self.domain.sum(v) for k, v in effect.statistics(self).items()})
        stats["E_floor"] = self.domain.sum(self.ledger.floors)
        return stats

    def write_crash_snapshot(self) -> Path:
        """The particles as they are (bad values included), for diagnosis; never a normal snapshot
        name. Under MPI every rank calls this and rank 0 writes every rank's particles."""
        path = self.output_dir / f"crash_{self.step:06d}.hdf5"
        everyone = self.domain.gather(self.particles)
        if everyone is not None:
            write_snapshot(path, everyone, time=self.t_drifted, step=self.step, units=self.units,
                           parameters=self.scene.sections, hydro_scheme=self.hydro_scheme_attributes(),
                           run_name=Path(self.scene.path).stem, overwrite=True,
                           extra_header=self.snapshot_header())
        return path

    def write_snapshot(self, index: int, t: float):
        """Snapshot `index` at time t (under MPI: gathered to the root rank, which writes it)."""
        snap = self.scene.sections["Snapshots"]
        path = self.snapshot_folder() / snapshot_name(snap["basename"], index)
        finite = np.all(np.isfinite(self.particles.u)) and np.all(np.isfinite(self.particles.x))
        if not self.domain.min(bool(finite)):
            raise RunError(f"refusing to write {path}: non-finite particle values")
        overwrite = self.overwrite or (self._overwrite_from is not None and index >= self._overwrite_from)
        everyone = self.domain.gather(self.particles)
        if everyone is None:
            return path
        write_snapshot(path, everyone, time=t, step=self.step, units=self.units,
                       parameters=self.scene.sections, hydro_scheme=self.hydro_scheme_attributes(),
                       run_name=Path(self.scene.path).stem, overwrite=overwrite,
                       extra_header=self.snapshot_header())
        return path

    # -- the steps -------------------------------------------------------------------------------
    def _sort_and_build_tree(self):
        t0 = wallclock.perf_counter()
        self.domain.sort(self)
        self.drift_since_sort = 0.0
        self.timers["tree"] += wallclock.perf_counter() - t0

    def _hydro_loops(self, active):
        gradient = ("gradient",) if "gradient" in self.scheme.loops else ()
        self.domain.loops(self, active, ("density",) + gradient + ("force",))
        self.updates += len(active)

    def _drift_to(self, t: float):
        dt = t - self.t_drifted
        if dt > 0:
            v2_max = self.domain.drift(self, dt)      # largest |v_full|^2, which the drift keeps
            self.drift_since_sort += dt * float(np.sqrt(self.domain.max(v2_max)))
            self.t_drifted = t

    def _kick(self, idx, ticks):
        """Kick particles idx over `ticks` integer ticks each (an int or an array). Every change to a
        particle outside the hydro loops comes with a kick (time-step bins, feedback, the limiter)."""
        self.domain.touch(idx)
        dt = np.empty(idx.shape)
        dt[:] = np.asarray(ticks, dtype=np.float64) * self.timeline.time_base
        self.ledger.kick(self, idx, ticks, dt)

    def _timesteps(self, idx):
        """Requested time-steps: the scheme's (CFL, h change) and every effect's limit."""
        dt = self.hydro.timesteps(idx)
        for effect in self.effects:
            limit = effect.timestep(self, idx)
            if limit is not None:
                dt = np.minimum(dt, limit)
        return dt

    def _after_force(self, active):
        for effect in self.effects:
            effect.after_force(self, active)
        self.ledger.record_rates(self, active)

    def _new_bins(self, active) -> np.ndarray:
        """Bins of the active particles' next steps."""
        p = self.particles
        dt = self._timesteps(active)
        bins = self.timeline.bins_from_dt(dt, p.ids[active])
        if np.any(bins < 1):
            k = np.flatnonzero(bins < 1)[:5]
            raise RunError(f"time-step {dt[k].tolist()} of particles {p.ids[active][k].tolist()} is shorter "
                           f"than 4 ticks of the time-line")
        if self.global_timestep:
            bins[:] = self.domain.min(int(bins.min()) if bins.size else NO_BIN)
        cap = p.min_ngb_bin[active] if self.limiter else None
        return constrain_bins(bins, p.time_bin[active], self.ti_current, cap)

    def _apply_limiter(self, starting) -> np.ndarray:
        """Wake up neighbours more than 2 bins above a particle starting a step now (section 4.2).
        Returns the inactive particles whose new step starts now (they join kick1)."""
        p = self.particles
        marks = self.domain.limiter_marks(self, starting)
        marked = np.flatnonzero(marks < NO_BIN).astype(np.int32)
        if marked.size == 0:
            return marked
        target = marks[marked].astype(np.int64) + 2
        is_starting = np.zeros(p.n, dtype=bool)
        is_starting[starting] = True
        now = is_starting[marked]
        p.time_bin[marked[now]] = np.minimum(p.time_bin[marked[now]], target[now])
        ina, b_new = marked[~now], target[~now]
        keep = b_new < p.time_bin[ina]
        ina, b_new = ina[keep], b_new[keep]
        if ina.size == 0:
            return ina
        D_old = dti_of_bin(p.time_bin[ina])
        ti_beg_old = (self.ti_current // D_old) * D_old
        D_new = dti_of_bin(b_new)
        ti_beg_new = ti_beg_old + ((self.ti_current - ti_beg_old) // D_new) * D_new
        self._kick(ina, -D_old // 2)                       # undo kick1
        self._kick(ina, ti_beg_new - ti_beg_old)           # full kick to the new step start
        p.time_bin[ina] = b_new
        later = ti_beg_new != self.ti_current
        self._kick(ina[later], D_new[later] // 2)          # kick1 of a step that started earlier
        self.limited += int(ina.size)
        return ina[~later]

    def _synchronise(self, flagged, active) -> np.ndarray:
        """Cut the steps of inactive particles flagged by feedback short so they end now, with a
        fresh time-step that starts now (section 4.3). Returns those particles."""
        p = self.particles
        is_active = np.zeros(p.n, dtype=bool)
        is_active[active] = True
        sync = np.unique(flagged[~is_active[flagged]]).astype(np.int32)
        if sync.size == 0:
            return sync
        D_old = dti_of_bin(p.time_bin[sync])
        ti_beg_old = (self.ti_current // D_old) * D_old
        self._kick(sync, -D_old // 2)
        self._kick(sync, self.ti_current - ti_beg_old)
        bins = self.timeline.bins_from_dt(self._timesteps(sync), p.ids[sync])
        if self.limiter:
            bins = np.minimum(bins, p.min_ngb_bin[sync].astype(np.int64) + 2)
        p.time_bin[sync] = np.minimum(bins, max_active_bin(self.ti_current))
        self.synchronised += int(sync.size)
        return sync

    def _start_steps(self, active, flagged=None):
        """New bins, synchronisation, limiter, then kick1 of every particle whose step starts now."""
        p = self.particles
        p.time_bin[active] = self._new_bins(active)
        starting = active
        if flagged is not None and flagged.size:
            starting = np.concatenate([active, self._synchronise(flagged, active)]).astype(np.int32)
        if self.limiter:
            woken = self._apply_limiter(starting)
            if woken.size:
                starting = np.concatenate([starting, woken]).astype(np.int32)
        self._kick(starting, dti_of_bin(p.time_bin[starting]) // 2)

    def heat(self, ids, u_new):
        """Queue an energy injection (feedback): at the next step's feedback stage the particles with
        these ids get specific internal energy u_new [internal units] through the scheme's feedback
        reset, and inactive ones are synchronised onto a fresh short step."""
        self._feedback.append((np.atleast_1d(np.asarray(ids, dtype=np.int64)),
                               np.atleast_1d(np.asarray(u_new, dtype=np.float64))))

    def _apply_feedback(self) -> np.ndarray:
        """Inject the queued energies (step 7 of section 2); returns the heated particles' indices."""
        if not self._feedback:
            return np.zeros(0, dtype=np.int32)
        p = self.particles
        order = np.argsort(p.ids)
        heated = []
        for ids, u_new in self._feedback:
            pos = np.searchsorted(p.ids, ids, sorter=order)
            idx = order[np.minimum(pos, p.n - 1)] if p.n else np.zeros(len(ids), dtype=np.int64)
            found = p.ids[idx] == ids if p.n else np.zeros(len(ids), dtype=bool)
            if self.domain.size == 1 and not found.all():
                raise RunError(f"feedback: no particle with id(s) {ids[~found][:5].tolist()}")
            # under MPI every rank heats the particles it owns
            self.hydro.feedback_reset(idx[found], np.broadcast_to(u_new, idx.shape)[found])
            heated.append(idx[found])
        self._feedback = []
        return np.concatenate(heated).astype(np.int32)

    def _check_finite(self, active):
        """Raise if a particle updated this step (the loops and the kick of `active`) holds a
        non-finite value; the others only drifted with finite velocities."""
        p = self.particles
        if 4 * len(active) > p.n:                # most were active: whole arrays beat gathers
            active = np.arange(p.n)
            fields = (p.u, p.rho, p.x, p.v)
        else:
            fields = (p.u[active], p.rho[active], p.x[active], p.v[active])
        with np.errstate(over="ignore", invalid="ignore"):      # a NaN or inf anywhere shows in the sum
            if np.isfinite(sum(float(np.sum(a)) for a in fields)):
                return
        bad = ~(np.isfinite(fields[0]) & np.isfinite(fields[1]) & np.isfinite(fields[2]).all(axis=1)
                & np.isfinite(fields[3]).all(axis=1))
        if bad.any():
            k = active[np.flatnonzero(bad)[:5]]
            raise RunError(f"non-finite values after step {self.step} (t = {self.t_drifted:.6g}) for "
                           f"{int(bad.sum())} particle(s), ids {p.ids[k].tolist()}")

    def initialise(self):
        """SWIFT's start-up: density, convert_quantities, a fake step with dt = 0, first kick."""
        p = self.particles
        p.v_full[:] = p.v
        p.time_bin[:] = 0
        self.limited = 0
        self.synchronised = 0
        self._sort_and_build_tree()
        active = self.all_active
        if self.ics.entropy:
            self._entropy_to_energy(active)
        self.domain.loops(self, active, ("density", "convert") + (("density",) if self.scheme.extra_init_density else ()))
        self._hydro_loops(active)
        self._after_force(active)
        self.updates = 0
        t0 = self.timeline.time_begin
        for effect in self.effects:
            effect.feedback(self, t0, t0)
        self._start_steps(active, self._apply_feedback())
        if self.invariants is not None:
            self.invariants.start(self)
            self.invariants.check(self)

    def _entropy_to_energy(self, active):
        """SWIFT's entropy ICs: u = A rho^(gamma - 1) / (gamma - 1) from the ICs' entropies A and
        the first densities (which do not depend on u). Under MPI the copies get the converted u
        with the next loops' refresh, like every field the loops changed."""
        self.domain.loops(self, active, ("density",))
        p = self.particles
        p.u[:] = p.u * p.rho ** (self.gamma - 1.0) / (self.gamma - 1.0)

    def next_step_end(self) -> int:
        """ti_end_min: the earliest end of any particle's current step."""
        bins = self.particles.time_bin
        present = np.flatnonzero(np.bincount(bins, minlength=1)) if bins.size else []
        dti = dti_of_bin(present)                  # the distinct bins decide it
        local = int(((self.ti_current // dti + 1) * dti).min()) if dti.size else MAX_NR_TIMESTEPS
        return self.domain.min(local)

    def advance(self, ti_next: int | None = None):
        """One step to the next step end (ti_next, if the caller has it from next_step_end): drift
        all, loops and kick2 of the active particles, their new time-steps, the limiter, kick1.
        Returns (dt, number of active particles)."""
        tl = self.timeline
        if ti_next is None:
            ti_next = self.next_step_end()
        self._drift_to(tl.time(ti_next))
        h_min = self.domain.min(float(self.particles.h.min()) if self.particles.n else np.inf)
        if self.drift_since_sort > RESORT_DRIFT_FRACTION * h_min:
            self._sort_and_build_tree()
        p = self.particles
        active = np.flatnonzero(p.time_bin <= max_active_bin(ti_next)).astype(np.int32)
        dti = dti_of_bin(p.time_bin[active])
        self._hydro_loops(active)
        t0 = wallclock.perf_counter()
        self._after_force(active)
        self._kick(active, dti // 2)
        self.hydro.reset_predicted(active)
        dt = (ti_next - self.ti_current) * tl.time_base
        t_prev = tl.time(self.ti_current)
        self.ti_current = ti_next
        self.step += 1
        if self.invariants is not None:
            self.invariants.check(self)
        else:
            self._check_finite(active)
        for effect in self.effects:
            effect.feedback(self, t_prev, tl.time(ti_next))
        flagged = self._apply_feedback()
        if self.ti_current < MAX_NR_TIMESTEPS:
            self._start_steps(active, flagged)
        self.timers["other"] += wallclock.perf_counter() - t0
        return dt, len(active)

    # -- restarts --------------------------------------------------------------------------------
    def restart_folder(self) -> Path:
        return self.output_dir / self.scene.sections["Restarts"]["subdir"]

    def _state(self) -> dict:
        return {"ti_current": self.ti_current, "step": self.step, "t_drifted": self.t_drifted,
                "drift_since_sort": self.drift_since_sort, "updates": self.updates,
                "limited": self.limited, "synchronised": self.synchronised, "timers": self.timers,
                "out_times": self.out_times, "stat_times": self.stat_times, "snapshots": self.snapshots,
                "wall_time": self.wall_time(), "scheme": self.scheme.name, "n": self.particles.n,
                "feedback": [(ids.tolist(), u.tolist()) for ids, u in self._feedback],
                "effects": {e.section: e.get_state() for e in self.effects},
                "energy_ledger": self.ledger.get_state(),
                "scene": self.scene.to_yaml()}

    def write_restart(self) -> Path:
        """Checkpoint the run at the current step boundary (sphcore.restart; under MPI every rank
        calls it and the root writes the one file)."""
        arrays = {f"particles.{name}": self.particles[name] for name in self.particles.field_names()}
        arrays["tree_keys"] = self.tree_keys
        cfg = self.scene.sections["Restarts"]
        whole = self.domain.gather_restart(arrays, self._state())
        path = restart_paths(self.restart_folder(), cfg["basename"])[0]
        if whole is not None:
            path = write_restart(self.restart_folder(), cfg["basename"], *whole, cfg["save"])
        self._last_restart_wall = wallclock.perf_counter()
        return path

    def restore(self, warn=print) -> Path:
        """Load the newest valid restart file of this run's output folder."""
        cfg = self.scene.sections["Restarts"]
        arrays, state, path = read_restart(self.restart_folder(), cfg["basename"], warn)
        if state["scheme"] != self.scheme.name or state["n"] != self.n_total:
            raise RunError(f"{path} is a restart of a {state['scheme']} run with {state['n']} particles; "
                           f"this scene has {self.scheme.name} with {self.n_total}")
        arrays, state = self.domain.scatter_restart(arrays, state, path)
        p = self.particles
        if len(arrays["tree_keys"]) != p.n:         # under MPI, this rank's share of the particles
            p = p.empty_like(len(arrays["tree_keys"]))
        for key, value in arrays.items():
            if key.startswith("particles.") and p.has(key[len("particles."):]):
                p[key[len("particles."):]] = value
        if p is not self.particles:
            self.adopt(p)
        self.tree_keys = arrays["tree_keys"]
        for key in ("ti_current", "step", "t_drifted", "drift_since_sort", "updates", "limited",
                    "synchronised", "timers", "out_times", "stat_times", "snapshots"):
            setattr(self, key, state[key])
        self._wall_before = state["wall_time"]
        self._feedback = [(np.asarray(i, np.int64), np.asarray(u, float)) for i, u in state["feedback"]]
        for e in self.effects:
            e.set_state(state["effects"].get(e.section, {}))
        self.ledger.set_state(state.get("energy_ledger", {}))
        self._overwrite_from = len(self.snapshots)
        self.domain.restored(self)
        return path

    def wall_time(self) -> float:
        return self._wall_before + (wallclock.perf_counter() - self._start if self._start else 0.0)

    def request_stop(self, reason: str):
        """Stop at the end of the current step, writing a restart file (signal handlers call this)."""
        self._stop = reason

    def _checkpoint_due(self) -> bool:
        cfg = self.scene.sections["Restarts"]
        if not cfg["enable"]:
            return False
        if cfg["delta_steps"] > 0 and self.step % cfg["delta_steps"] == 0:
            return True
        return wallclock.perf_counter() - self._last_restart_wall >= 3600.0 * cfg["delta_hours"]

    def _time_limit_reached(self) -> bool:
        limit = self.time_limit_hours or self.scene.sections["Restarts"]["max_run_time"]
        return limit > 0 and self.wall_time() >= 3600.0 * limit

    # -- the run ---------------------------------------------------------------------------------
    def run(self, max_steps: int | None = None, resume: bool = False) -> dict:
        """Run to TimeIntegration:time_end (or max_steps) writing every output; with `resume`,
        continue from the newest restart file. Returns a summary (with "stopped" when a signal or
        the time limit ended the run early, after writing a restart file)."""
        sec = self.scene.sections
        stats_cfg, tl = sec["Statistics"], self.timeline
        root, domain = self.domain.is_root, self.domain
        restarts = sec["Restarts"]["enable"]
        if root:
            self.snapshot_folder().mkdir(parents=True, exist_ok=True)
        if resume:
            self.restore()
            resume_step = self.step
        else:
            self.out_times = self.snapshot_times()
            self.stat_times = _schedule(stats_cfg["time_first"], stats_cfg["delta_time"], tl.time_begin, tl.time_end)
            resume_step = None
        if root:
            stats_file = StatisticsFile(self.output_dir / f"{stats_cfg['energy_file_name']}.txt", self.units,
                                        gamma=self.gamma, overwrite=self.overwrite, resume_step=resume_step)
            info = {"Hydrodynamic scheme": self.scheme.name, "Hydrodynamic kernel": self.kernel.name,
                    "Number of particles": self.n_total,
                    "Number of threads": os.environ.get("OMP_NUM_THREADS", "all")}
            if domain.size > 1:
                info["Number of MPI ranks"] = domain.size
            steps_file = TimestepsFile(self.output_dir / f"{stats_cfg['timestep_file_name']}.txt", info=info,
                                       overwrite=self.overwrite, resume_step=resume_step)
            self.write_parameter_files()
        else:
            stats_file = steps_file = _NoFile()
        if domain.comm is not None:
            domain.comm.Barrier()          # the root has made the output folder
        self._start = self._last_restart_wall = wallclock.perf_counter()
        bar = _progress_bar(tl.time_end - tl.time_begin, self.progress and root,
                            tl.time(self.ti_current) - tl.time_begin)
        stopped = None
        with stats_file, steps_file, _stop_on_signals(self), _output_errors(self):
            if not resume:
                self.initialise()
                self._outputs(tl.time_begin, stats_file, at_start=True)
            while self.ti_current < MAX_NR_TIMESTEPS and (max_steps is None or self.step < max_steps):
                ti_next = self.next_step_end()
                t_next = tl.time(ti_next)
                while self.out_times and self.out_times[0] < t_next - 1e-12 * abs(t_next):
                    self._drift_to(self.out_times[0])
                    self._snapshot(self.out_times.pop(0))
                t_step = wallclock.perf_counter()
                dt, n_upd = self.advance(ti_next)
                t_now = tl.time(self.ti_current)
                bins = self.particles.time_bin
                if self._stop is None and self._time_limit_reached():
                    self._stop = "time limit"
                due = restarts and self.ti_current < MAX_NR_TIMESTEPS and self._checkpoint_due()
                # every rank decides from the same summary: a signal arriving after it waits a step
                bin_min, bin_max, n_upd, stop, due = domain.step_summary(
                    int(bins.min()) if bins.size else NO_BIN, int(bins.max()) if bins.size else 0, n_upd, self._stop,
                    due)
                domain.check_ids(self)
                steps_file.write(self.step, t_now, dt, bin_min, bin_max, n_upd,
                                 1e3 * (wallclock.perf_counter() - t_step))
                self._outputs(t_now, stats_file)
                bar.advance(dt, self.step, self.updates * domain.size / max(self.wall_time(), 1e-9))
                if stop is not None:
                    self._stop = stop
                    if restarts and self.ti_current < MAX_NR_TIMESTEPS:
                        self.write_restart()
                    stopped = self._stop
                    break
                if due:
                    self.write_restart()
            if restarts and stopped is None and sec["Restarts"]["onexit"]:
                self.write_restart()
        bar.close()
        wall = domain.max(self.wall_time())
        updates = domain.sum(self.updates)
        summary = {"steps": self.step, "updates": updates, "wall_time": wall,
                   "updates_per_second": updates / wall if wall > 0 else 0.0,
                   "snapshots": list(self.snapshots), "timers": dict(self.timers),
                   "n_particles": self.n_total, "time": tl.time(self.ti_current),
                   "limited": domain.sum(self.limited), "synchronised": domain.sum(self.synchronised)}
        if domain.size > 1:
            summary["ranks"] = domain.size
            summary["rank_timers"] = domain.comm.allgather({**self.timers, **domain.timers(),
                                                            "updates": self.updates, "particles": self.particles.n})
        if stopped:
            summary["stopped"] = stopped
        return summary

    def _snapshot(self, t: float):
        self.snapshots.append(str(self.write_snapshot(len(self.snapshots), t)))

    def _outputs(self, t_now: float, stats_file, at_start: bool = False):
        """Statistics lines and snapshots due at t_now (the end of a step, or the start)."""
        eps = 0.0 if at_start else 1e-12
        while self.stat_times and self.stat_times[0] <= t_now * (1 + eps):
            self.stat_times.pop(0)
            stats_file.write(self.step, t_now, self.statistics())
        while self.out_times and self.out_times[0] <= t_now * (1 + eps):
            self.out_times.pop(0)
            self._snapshot(t_now)


@contextlib.contextmanager
def _output_errors(sim):
    """A failed write (full disk, lost file system) stops the run with one clear message; the last
    restart file is never touched by a failed write (restart files are replaced by rename)."""
    try:
        yield
    except OSError as exc:
        folder = sim.restart_folder()
        raise RunError(f"writing outputs failed at step {sim.step}: {exc}; the newest restart file in "
                       f"{folder} is intact: free space or fix the file system, then continue with --restart") from exc


@contextlib.contextmanager
def _stop_on_signals(sim):
    """SIGTERM and SIGINT end the run cleanly at the end of the current step (with a restart file)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}

    def handler(signum, frame):
        sim.request_stop(signal.Signals(signum).name)

    for sig in previous:
        signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _schedule(first: float, delta: float, t_begin: float, t_end: float) -> list:
    """Output times first, first + delta, ... inside [t_begin, t_end] (end included, round-off aware)."""
    times, k = [], 0
    while True:
        t = first + k * delta
        if t > t_end * (1 + 1e-12) + 1e-300:
            return times
        if t >= t_begin:
            times.append(min(t, t_end))
        k += 1


class _NoFile:
    """Stands in for statistics.txt and timesteps.txt on the MPI ranks that do not write them."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def write(self, *args, **kwargs):
        pass


class _progress_bar:
    """tqdm bar over simulation time with steps and particle-updates/s (a no-op when disabled)."""

    def __init__(self, total: float, enabled: bool, done: float = 0.0):
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=done, unit="t", mininterval=0.5, dynamic_ncols=True,
                            bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}{postfix}]")

    def advance(self, dt, step, rate):
        if self.bar is not None:
            self.bar.set_postfix_str(f"step {step}, {rate:.3g} updates/s", refresh=False)
            self.bar.update(dt)

    def close(self):
        if self.bar is not None:
            self.bar.close()
