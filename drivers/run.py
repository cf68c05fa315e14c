"""`sph run` and `sph schemes`."""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

from sphcore.config import ConfigWarning, load_scene
from sphcore.problems import get_problem
from sphcore.scheme import get_scheme, registry



def load(args):
    """The validated scene of a `run`-like command line."""
    overrides = list(args.overrides) + list(getattr(args, "swift_overrides", []))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene(args.scene, overrides, args.scheme, scheme_lookup=get_scheme,
                           problem_lookup=get_problem)
    for message in scene.warnings:
        print(f"sph: warning: {message}", file=sys.stderr)
    return scene


def set_threads(n):
    from sphcore.openmp import has_openmp, max_threads, set_num_threads

    if n is not None:
        set_num_threads(n)
    return max_threads() if has_openmp() else 1


def run_command(args) -> int:
    from sphcore.simulation import Simulation

    scene = load(args)
    threads = set_threads(args.threads)
    out = Path(args.output_dir) if args.output_dir else Path("output") / Path(args.scene).stem
    sim = Simulation(scene, out, overwrite=args.overwrite, progress=not args.no_progress)
    sim.time_limit_hours = args.time_limit or 0.0
    if args.check:
        from sphcore.invariants import InvariantChecker
        sim.invariants = InvariantChecker()
    p = sim.particles
    print(f"sph: scene {args.scene}: {p.n} gas particles in {p.dim}D, scheme {sim.scheme.name}, "
          f"kernel {sim.kernel.name} (N_ngb {sim.kernel.neighbour_number(scene.get('SPH', 'resolution_eta')):.1f}), "
          f"{threads} thread(s), output in {out}/")
    from sphcore.effects import effect_classes
    simulated = ["hydrodynamics"] + [e.description for e in sim.effects]
    skipped = [cls.description for name, cls in effect_classes().items() if name not in scene.sections]
    print(f"sph: simulating {', '.join(simulated)}; not simulating {', '.join(skipped + ['self-gravity'])}")
    summary = sim.run(max_steps=args.max_steps, resume=args.restart)
    t = summary["timers"]
    print(f"sph: done: t = {summary['time']:.6g} in {summary['steps']} steps, {summary['updates']} particle-updates, "
          f"{summary['wall_time']:.2f} s wall ({summary['updates_per_second']:.3g} updates/s; "
          f"density {t['density']:.2f} s, gradient {t['gradient']:.2f} s, force {t['force']:.2f} s, "
          f"tree {t['tree']:.2f} s)")
    for path in summary["snapshots"]:
        print(f"sph: wrote {path}")
    if "stopped" in summary:
        print(f"sph: stopped ({summary['stopped']}) at step {summary['steps']} with a restart file in "
              f"{sim.restart_folder()}/; continue with: sph run {args.scene} --restart"
              + (f" --output-dir {args.output_dir}" if args.output_dir else ""))
        return {"SIGINT": 130, "SIGTERM": 143}.get(summary["stopped"], 0)
    return 0


def schemes_command() -> int:
    for name, scheme in sorted(registry().items()):
        print(f"{name}: {scheme.description}")
        print(f"    loops: {', '.join(scheme.loops)}; thermodynamic variable: {scheme.thermodynamic_variable}")
        for p in scheme.parameters:
            print(f"    SPH:{p.name} = {p.default!r}  ({p.doc})")
    return 0
