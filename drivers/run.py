"""`sph run` and `sph schemes`."""
from __future__ import annotations

import json
import os
import sys
import time
import warnings
from pathlib import Path

from sphcore.config import ConfigWarning
from sphcore.domain import DEFAULT_HALO_MARGIN
from sphcore.scenes import load as load_scene_file
from sphcore.scheme import registry
from sphcore.snapshot import snapshot_name



def load(args):
    """The validated scene of a `run`-like command line."""
    overrides = list(args.overrides) + list(getattr(args, "swift_overrides", []))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene_file(args.scene, overrides, args.scheme,
                                physics_flags=getattr(args, "physics", None) or ())
    for message in scene.warnings:
        print(f"sph: warning: {message}", file=sys.stderr)
    return scene


def set_threads(n):
    from sphcore.openmp import has_openmp, max_threads, set_num_threads

    if n is not None:
        set_num_threads(n)
    return max_threads() if has_openmp() else 1


def _launch_value(names, default: int) -> int:
    for var in names:
        if os.environ.get(var, "").isdigit():
            return int(os.environ[var])
    return default


def mpi_world_size() -> int:
    """Number of processes of the MPI launch this process belongs to (1 outside mpiexec)."""
    return _launch_value(("PMI_SIZE", "OMPI_COMM_WORLD_SIZE"), 1)


def mpi_world_rank() -> int:
    """This process's rank in its MPI launch (0 outside mpiexec), known before MPI starts."""
    return _launch_value(("PMI_RANK", "OMPI_COMM_WORLD_RANK"), 0)


def output_dir(args, scene=None) -> Path:
    """The folder of a `run` command line's outputs: --output-dir, else the scene's Output:folder
    (the current folder when it names none, or before the scene is read)."""
    if args.output_dir:
        return Path(args.output_dir)
    return Path(scene.get("Output", "folder")) if scene is not None else Path(".")


def run_command(args) -> int:
    if mpi_world_size() > 1:
        return _run_mpi(args)
    if args.check_ids:
        print("sph: note: --check-ids only checks something under MPI", file=sys.stderr)
    if args.halo_margin != DEFAULT_HALO_MARGIN:
        print("sph: note: --halo-margin only matters under MPI", file=sys.stderr)
    return _run(args)


def _run_mpi(args) -> int:
    """`sph run` on every rank of an MPI launch. An error on any rank stops every rank with that
    rank's message (MPI_Abort); errors every rank meets alike are printed once, by rank 0."""
    from mpi4py import MPI

    from drivers.internal_errors import TRACEBACK_FILE, report
    from drivers.mpi_domain import MPIDomain
    from sphcore.errors import USER_ERRORS

    comm = MPI.COMM_WORLD
    try:
        return _run(args, MPIDomain(comm, check_ids=args.check_ids, halo_margin=args.halo_margin))
    except BaseException as exc:       # noqa: B902 -- every failure must stop every rank
        if comm.rank != 0:
            time.sleep(1.0)            # an error all ranks share is reported by rank 0 alone
        where = f" on rank {comm.rank} of {comm.size}"
        if isinstance(exc, USER_ERRORS):
            code = 2
            print(f"sph: error{where}: {exc}", file=sys.stderr, flush=True)
        elif isinstance(exc, Exception):
            name = Path(TRACEBACK_FILE).stem + f"_rank{comm.rank}.txt"
            code = report(exc, output_dir(args), where, name)
        else:
            code = 130 if isinstance(exc, KeyboardInterrupt) else 1
            print(f"sph: error{where}: {'interrupted' if code == 130 else type(exc).__name__}",
                  file=sys.stderr, flush=True)
        time.sleep(0.5)                # let mpiexec forward the message before the abort kills its pipes
        comm.Abort(code)
        return code


def _run(args, domain=None) -> int:
    from drivers.internal_errors import step
    from sphcore.simulation import Simulation

    with step("reading the scene"):
        scene = load(args)
    threads = set_threads(args.threads)
    out = output_dir(args, scene)
    root = domain is None or domain.is_root
    with step("setting up the run (initial conditions, particles, scheme)"):
        sim = Simulation(scene, out, overwrite=args.overwrite, progress=not args.no_progress, domain=domain)
    sim.time_limit_hours = args.time_limit or 0.0
    if args.check:
        from sphcore.invariants import InvariantChecker
        sim.invariants = InvariantChecker()
    p = sim.particles
    ranks = f", {sim.domain.size} MPI ranks" if sim.domain.size > 1 else ""
    say = print if root else (lambda *a, **k: None)
    say(f"sph: scene {args.scene}: {sim.n_total} gas particles in {p.dim}D, scheme {sim.scheme.name}, "
        f"kernel {sim.kernel.name} (N_ngb {sim.kernel.neighbour_number(scene.get('SPH', 'resolution_eta')):.1f}), "
        f"{threads} thread(s){ranks}, output in {out}/")
    from sphcore.effects import effect_classes
    simulated = ["hydrodynamics"] + [e.description for e in sim.effects]
    skipped = [cls.description for name, cls in effect_classes().items() if name not in scene.sections]
    say(f"sph: simulating {', '.join(simulated)}; not simulating {', '.join(skipped + ['self-gravity'])}")
    if getattr(args, "dry_run", False):
        if root:
            for line in dry_run_report(sim):
                say(f"sph: {line}")
            for path in sim.write_parameter_files():
                say(f"sph: wrote {path}")
            say("sph: dry run: the scene is valid; no step taken")
        return 0
    with step(lambda: f"running the scene, at time-step {sim.step} (t = {sim.t_drifted:.6g})"):
        summary = sim.run(max_steps=args.max_steps, resume=args.restart)
    if args.summary_json and root:
        with step("writing the summary JSON"):
            _write_json(Path(args.summary_json), summary)
    t = summary["timers"]
    say(f"sph: done: t = {summary['time']:.6g} in {summary['steps']} steps, {summary['updates']} particle-updates, "
        f"{summary['wall_time']:.2f} s wall ({summary['updates_per_second']:.3g} updates/s; "
        f"density {t['density']:.2f} s, gradient {t['gradient']:.2f} s, force {t['force']:.2f} s, "
        f"tree {t['tree']:.2f} s)")
    for path in summary["snapshots"]:
        say(f"sph: wrote {path}")
    if "stopped" in summary:
        if scene.get("Restarts", "enable"):
            launch = f"mpiexec -n {sim.domain.size} sph" if sim.domain.size > 1 else "sph"
            say(f"sph: stopped ({summary['stopped']}) at step {summary['steps']} with a restart file in "
                f"{sim.restart_folder()}/; continue with: {launch} run {args.scene} --restart"
                + (f" --output-dir {args.output_dir}" if args.output_dir else ""))
        else:
            say(f"sph: stopped ({summary['stopped']}) at step {summary['steps']}")
        return {"SIGINT": 130, "SIGTERM": 143}.get(summary["stopped"], 0)
    return 0


def dry_run_report(sim) -> list[str]:
    """What a run of `sim` would do, one line per fact (printed by `sph run --dry-run` after the
    particles, scheme and effects): the snapshots, the statistics, the output folder and the
    time-line, and the expected memory (the estimate a run checks before its particles exist)."""
    from sphcore.memory import scene_memory
    from sphcore.openmp import has_openmp, max_threads

    sec = sim.scene.sections
    times = sim.snapshot_times()
    basename = sec["Snapshots"]["basename"]
    if times:
        names = snapshot_name(basename, 0) + (f" to {snapshot_name(basename, len(times) - 1)}"
                                              if len(times) > 1 else "")
        snapshots = f"{len(times)} snapshot(s) {names} at t = {times[0]:g} to {times[-1]:g}"
    else:
        snapshots = "no snapshot"
    stats = sec["Statistics"]
    return [f"would write {snapshots} in {sim.snapshot_folder()}/, a statistics line every "
            f"{stats['delta_time']:g} ({stats['energy_file_name']}.txt, {stats['timestep_file_name']}.txt) "
            f"in {sim.output_dir}/",
            f"time-line: t = {sim.timeline.time_begin:g} to {sim.timeline.time_end:g}, "
            f"dt in [{sec['TimeIntegration']['dt_min']:g}, {sec['TimeIntegration']['dt_max']:g}]",
            memory_line(scene_memory(sim.scene, threads=max_threads() if has_openmp() else 1,
                                     ranks=sim.domain.size))]


def memory_line(found) -> str:
    """The dry run's line of the memory estimate (found: scene_memory's answer, or None)."""
    if found is None:
        return "expected memory: not estimated (the particle count is not known before the run)"
    return f"expected memory: about {found[0].describe()}"


def _write_json(path: Path, data: dict) -> None:
    """Write a JSON file atomically (temporary file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=_plain))
    os.replace(tmp, path)


def _plain(value):
    return value.tolist() if hasattr(value, "tolist") else str(value)


def schemes_command() -> int:
    for name, scheme in sorted(registry().items()):
        print(f"{name}: {scheme.description}")
        print(f"    loops: {', '.join(scheme.loops)}; thermodynamic variable: {scheme.thermodynamic_variable}")
        for p in scheme.parameters:
            print(f"    SPH:{p.name} = {p.default!r}  ({p.doc})")
    return 0
