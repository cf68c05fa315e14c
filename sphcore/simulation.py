"""One run of a scene: set-up from the validated configuration, the KDK loop, outputs.

Time integration follows spec/time_integration.md with power-of-two bins on the integer time-line.
This release integrates with a global step (every particle on the smallest bin); the step is built
from per-particle bins so that individual time-steps slot in.
"""
from __future__ import annotations

import os
import time as wallclock
from pathlib import Path

import numpy as np

from . import problems
from .ic_file import read_ic_file
from .kernels import KernelFunction
from .neighbours import Tree, morton_order
from .particles import ParticleSet
from .run_files import StatisticsFile, TimestepsFile, compute_statistics
from .scheme import get_scheme
from .snapshot import snapshot_name, write_snapshot
from .timeline import MAX_NR_TIMESTEPS, TimeLine, dti_of_bin
from .units import UnitSystem

#: Steps between Morton re-sorts of the particles; the tree is refitted on the other steps.
REBUILD_EVERY = 8


class RunError(RuntimeError):
    """A run that cannot continue (non-finite values, a time-step below dt_min, ...)."""


def mean_molecular_weight(T: float, X: float, T_ion: float) -> float:
    """Neutral (T <= T_ion) or fully ionised primordial gas (time_integration.md section 6)."""
    return 4.0 / (1.0 + 3.0 * X) if T <= T_ion else 4.0 / (8.0 - 5.0 * (1.0 - X))


def load_initial_conditions(scene, units: UnitSystem):
    """ICs from the scene's generator or its SWIFT/GADGET file (validated)."""
    ic = scene.sections["InitialConditions"]
    sph = scene.sections["SPH"]
    if ic.get("generator"):
        module = problems.get_problem(ic["generator"])
        params = {p.name: ic[p.name] for p in module.PARAMETERS if p.name in ic}
        ics = module.generate(ic["dimension"], gamma=sph["adiabatic_index"], eta=sph["resolution_eta"], **params)
    else:
        path = Path(ic["file_name"])
        if not path.is_absolute() and not path.exists():
            beside = Path(scene.path).parent / path
            path = beside if beside.exists() else path
        ics = read_ic_file(path, periodic=ic["periodic"], units=units,
                           smoothing_length_scaling=ic["smoothing_length_scaling"])
    ics.validate()
    return ics


class Simulation:
    """A scene set up and ready to run.

    scene       a validated sphcore.config.Scene
    output_dir  folder for snapshots, statistics.txt and timesteps.txt (created)
    overwrite   replace existing output files instead of refusing
    progress    show a progress bar (simulation time, steps, particle-updates/s)
    """

    def __init__(self, scene, output_dir, *, overwrite: bool = False, progress: bool = True,
                 ics=None):
        self.scene = scene
        self.output_dir = Path(output_dir)
        self.overwrite = overwrite
        self.progress = progress
        sec = scene.sections
        sph = sec["SPH"]
        self.units = UnitSystem.from_config(sec["InternalUnitSystem"])
        self.gamma = sph["adiabatic_index"]
        self.scheme = get_scheme(scene.scheme_name)
        self.ics = ics if ics is not None else load_initial_conditions(scene, self.units)
        ics = self.ics
        self.kernel = KernelFunction(sph["kernel"], ics.dim, sph["resolution_eta"])
        H_max = 0.5 * min(ics.box_size[k] for k in range(ics.dim) if ics.periodic[k]) if ics.periodic[:ics.dim].any() else np.inf
        p = ParticleSet(ics.n, ics.dim, ics.box_size, ics.periodic)
        for name in ("x", "v", "m", "u", "h", "ids"):
            p[name] = getattr(ics, name)
        if self.kernel.gamma * p.h.max() >= H_max:
            raise RunError(f"the kernel support of the initial smoothing lengths ({self.kernel.gamma * p.h.max():.4g}) "
                           f"does not fit in half the periodic box ({H_max:.4g}); use more particles or a larger box")
        self.particles = p
        X, T_ion = sph["H_mass_fraction"], sph["H_ionization_temperature"]
        T_min = sph["minimal_temperature"]
        u_min = 0.0
        if T_min > 0:
            u_min = float(self.units.temperature_to_internal_energy(
                T_min, mean_molecular_weight(T_min, X, T_ion), self.gamma))
        if sph["initial_temperature"] > 0:
            T0 = sph["initial_temperature"]
            p.u[:] = self.units.temperature_to_internal_energy(T0, mean_molecular_weight(T0, X, T_ion), self.gamma)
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
        scheme_params = {q.name: sph[q.name] for q in self.scheme.parameters}
        self.hydro = self.scheme.bind(p, self.kernel, self.core_params, scheme_params, self.gamma)
        self.tree = None
        self.steps_since_rebuild = 0
        self.timers = {"tree": 0.0, "density": 0.0, "gradient": 0.0, "force": 0.0, "other": 0.0}
        self.updates = 0
        self.step = 0
        self.ti_current = 0
        self.time_bin = 0
        self.t_drifted = self.timeline.time_begin
        self.all_active = np.arange(p.n, dtype=np.int32)

    # -- outputs ---------------------------------------------------------------------------------
    def hydro_scheme_attributes(self) -> dict:
        sph = self.scene.sections["SPH"]
        attrs = {"Scheme": self.scheme.name, "Kernel function": self.kernel.name,
                 "Adiabatic index": self.gamma, "Kernel eta": sph["resolution_eta"],
                 "Kernel target N_ngb": self.kernel.neighbour_number(sph["resolution_eta"]),
                 "CFL parameter": sph["CFL_condition"], "Smoothing length tolerance": sph["h_tolerance"],
                 "Thermal variable": self.scheme.thermodynamic_variable}
        attrs.update({f"{k}": v for k, v in self.hydro.params.items()})
        return attrs

    def write_snapshot(self, index: int, t: float):
        snap = self.scene.sections["Snapshots"]
        path = self.output_dir / snapshot_name(snap["basename"], index)
        if not np.all(np.isfinite(self.particles.u)) or not np.all(np.isfinite(self.particles.x)):
            raise RunError(f"refusing to write {path}: non-finite particle values")
        write_snapshot(path, self.particles, time=t, step=self.step, units=self.units,
                       parameters=self.scene.sections, hydro_scheme=self.hydro_scheme_attributes(),
                       run_name=Path(self.scene.path).stem, overwrite=self.overwrite)
        return path

    # -- the steps -------------------------------------------------------------------------------
    def _sort_and_build_tree(self):
        t0 = wallclock.perf_counter()
        p = self.particles
        perm, keys = morton_order(p.x, p.box_size, p.periodic, p.dim)
        p.reorder(perm)
        self.tree = Tree(p.x, self.kernel.gamma * p.h, keys, p.box_size, p.periodic)
        self.steps_since_rebuild = 0
        self.timers["tree"] += wallclock.perf_counter() - t0

    def _hydro_loops(self, active):
        t0 = wallclock.perf_counter()
        self.hydro.density(self.tree, active)
        t1 = wallclock.perf_counter()
        self.hydro.gradient(self.tree, active)
        t2 = wallclock.perf_counter()
        self.hydro.force(self.tree, active)
        t3 = wallclock.perf_counter()
        self.timers["density"] += t1 - t0
        self.timers["gradient"] += t2 - t1
        self.timers["force"] += t3 - t2
        self.updates += len(active)

    def _drift_to(self, t: float):
        dt = t - self.t_drifted
        if dt > 0:
            self.hydro.drift(dt)
            self.t_drifted = t

    def _new_time_bin(self, active) -> int:
        dt = self.hydro.timesteps(active)
        bins = self.timeline.bins_from_dt(dt, self.particles.ids[active])
        new_bin = int(bins.min())
        if new_bin < 1:
            raise RunError(f"time-step {dt.min():.3e} is shorter than 4 ticks of the time-line")
        return self.timeline.limit_new_bin(new_bin, self.time_bin, self.ti_current)

    def _check_finite(self):
        p = self.particles
        bad = ~(np.isfinite(p.u) & np.isfinite(p.rho) & np.isfinite(p.x).all(axis=1) & np.isfinite(p.v).all(axis=1))
        if bad.any():
            k = np.flatnonzero(bad)[:5]
            raise RunError(f"non-finite values after step {self.step} (t = {self.t_drifted:.6g}) for "
                           f"{int(bad.sum())} particle(s), ids {p.ids[k].tolist()}")

    def initialise(self):
        """SWIFT's start-up: density, convert_quantities, a fake step with dt = 0, first kick."""
        p = self.particles
        p.v_full[:] = p.v
        p.time_bin[:] = 0
        self._sort_and_build_tree()
        active = self.all_active
        t0 = wallclock.perf_counter()
        self.hydro.density(self.tree, active)
        self.hydro.convert_quantities()
        self.timers["density"] += wallclock.perf_counter() - t0
        self._hydro_loops(active)
        self.updates = 0
        self.time_bin = self._new_time_bin(active)
        p.time_bin[:] = self.time_bin
        self.hydro.kick(active, 0.5 * dti_of_bin(self.time_bin) * self.timeline.time_base)

    def advance(self):
        """One global step: drift, loops, kick2, time-step, kick1. Returns (dt, updates)."""
        p = self.particles
        tl = self.timeline
        active = self.all_active
        dti = int(dti_of_bin(self.time_bin))
        ti_next = self.ti_current + dti
        half_dt = 0.5 * dti * tl.time_base
        self._drift_to(tl.time(ti_next))
        if self.steps_since_rebuild >= REBUILD_EVERY:
            self._sort_and_build_tree()
        self.steps_since_rebuild += 1
        self._hydro_loops(active)
        t0 = wallclock.perf_counter()
        self.hydro.kick(active, half_dt)
        self.hydro.reset_predicted(active)
        self.ti_current = ti_next
        self.step += 1
        self._check_finite()
        if self.ti_current < MAX_NR_TIMESTEPS:
            self.time_bin = self._new_time_bin(active)
            p.time_bin[:] = self.time_bin
            self.hydro.kick(active, 0.5 * dti_of_bin(self.time_bin) * tl.time_base)
        self.timers["other"] += wallclock.perf_counter() - t0
        return dti * tl.time_base, len(active)

    def run(self, max_steps: int | None = None) -> dict:
        """Run to TimeIntegration:time_end (or max_steps) writing every output; returns a summary."""
        sec = self.scene.sections
        snap, stats_cfg, tl = sec["Snapshots"], sec["Statistics"], self.timeline
        self.output_dir.mkdir(parents=True, exist_ok=True)
        out_times = _schedule(snap["time_first"], snap["delta_time"], tl.time_begin, tl.time_end)
        stat_times = _schedule(stats_cfg["time_first"], stats_cfg["delta_time"], tl.time_begin, tl.time_end)
        stats_file = StatisticsFile(self.output_dir / f"{stats_cfg['energy_file_name']}.txt", self.units,
                                    gamma=self.gamma, overwrite=self.overwrite)
        steps_file = TimestepsFile(self.output_dir / f"{stats_cfg['timestep_file_name']}.txt",
                                   info={"Hydrodynamic scheme": self.scheme.name,
                                         "Hydrodynamic kernel": self.kernel.name,
                                         "Number of particles": self.particles.n,
                                         "Number of threads": os.environ.get("OMP_NUM_THREADS", "all")},
                                   overwrite=self.overwrite)
        start = wallclock.perf_counter()
        written = []
        bar = _progress_bar(tl.time_end - tl.time_begin, self.progress)
        with stats_file, steps_file:
            self.initialise()
            t_now = tl.time_begin
            while out_times and out_times[0] <= t_now:
                written.append(self.write_snapshot(len(written), out_times.pop(0)))
            while stat_times and stat_times[0] <= t_now:
                stats_file.write(self.step, stat_times.pop(0), compute_statistics(self.particles))
            while self.ti_current < MAX_NR_TIMESTEPS and (max_steps is None or self.step < max_steps):
                t_next = tl.time(self.ti_current + int(dti_of_bin(self.time_bin)))
                while out_times and out_times[0] < t_next - 1e-12 * abs(t_next):
                    self._drift_to(out_times[0])
                    written.append(self.write_snapshot(len(written), out_times.pop(0)))
                t_step = wallclock.perf_counter()
                dt, n_upd = self.advance()
                t_now = tl.time(self.ti_current)
                steps_file.write(self.step, t_now, dt, self.time_bin, self.time_bin, n_upd,
                                 1e3 * (wallclock.perf_counter() - t_step))
                while stat_times and stat_times[0] <= t_now * (1 + 1e-12):
                    stat_times.pop(0)
                    stats_file.write(self.step, t_now, compute_statistics(self.particles))
                while out_times and out_times[0] <= t_now * (1 + 1e-12):
                    out_times.pop(0)
                    written.append(self.write_snapshot(len(written), t_now))
                bar.advance(dt, self.step, self.updates / max(wallclock.perf_counter() - start, 1e-9))
        bar.close()
        wall = wallclock.perf_counter() - start
        return {"steps": self.step, "updates": self.updates, "wall_time": wall,
                "updates_per_second": self.updates / wall if wall > 0 else 0.0,
                "snapshots": [str(s) for s in written], "timers": dict(self.timers),
                "n_particles": self.particles.n, "time": tl.time(self.ti_current)}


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


class _progress_bar:
    """tqdm bar over simulation time with steps and particle-updates/s (a no-op when disabled)."""

    def __init__(self, total: float, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit="t", mininterval=0.5, dynamic_ncols=True,
                            bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}{postfix}]")

    def advance(self, dt, step, rate):
        if self.bar is not None:
            self.bar.set_postfix_str(f"step {step}, {rate:.3g} updates/s", refresh=False)
            self.bar.update(dt)

    def close(self):
        if self.bar is not None:
            self.bar.close()
