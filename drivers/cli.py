"""The `sph` command: run, schemes, plot, compare, check, bench, feedback-study."""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from drivers.options import MAX_THREADS, list_of, number, one_of, path
from sphcore.domain import DEFAULT_HALO_MARGIN
from sphcore.swift_physics import SWIFT_PHYSICS_FLAGS


def _say_error(message: str) -> None:
    """Print a user error; in an MPI launch, where every rank meets it alike, rank 0 alone does."""
    from drivers.run import mpi_world_rank
    if mpi_world_rank() == 0:
        print(f"sph: error: {message}", file=sys.stderr)


class _Parser(argparse.ArgumentParser):
    """argparse with its own errors (unknown option, missing argument) in one line, exit status 2."""

    def error(self, message):
        _say_error(f"{message} (see `{self.prog} --help`)")
        sys.exit(2)


def _schemes() -> tuple:
    from sphcore.scheme import registry
    return tuple(sorted(registry()))


def _problems() -> tuple:
    from sphcore.problems import PROBLEMS
    return tuple(sorted(PROBLEMS))


def _feedback_variants() -> tuple:
    from drivers.feedback_study import variants
    return tuple(variants())


def _cases() -> tuple:
    from drivers.check import cases
    return tuple(cases())


THREADS = {"minimum": 1, "maximum": MAX_THREADS}
POSITIVE = {"minimum": 0.0, "exclusive_minimum": True}
#: SWIFT's --with-hydro choices (for the report of `sph bench --swift`)
SWIFT_HYDRO_SCHEMES = ("gadget2", "minimal", "pressure-entropy", "pressure-energy", "pressure-energy-monaghan",
                       "phantom", "gizmo-mfv", "gizmo-mfm", "shadowswift", "planetary", "remix", "sphenix",
                       "gasoline", "anarchy-pu")


def _add_scene_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", **path(), help="YAML scene file (SWIFT parameter-file sections)")
    p.add_argument("--scheme", help="hydro scheme (overrides Scheme:name); see `sph schemes`")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION:key=value",
                   help="override one value of the scene (repeatable)")
    p.add_argument("-P", dest="swift_overrides", action="append", default=[], metavar="SECTION:key:value",
                   help="SWIFT-style override (repeatable)")
    p.add_argument("--threads", **number(int, **THREADS), help="OpenMP threads (default: all cores)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="sph", description="Smoothed particle hydrodynamics for astrophysics.")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a scene")
    _add_scene_options(run)
    run.add_argument("--output-dir", **path(), help="folder for statistics.txt, timesteps.txt and the "
                     "parameter files, with the snapshots in its Snapshots:subdir (default: "
                     "Output:folder, else the current folder)")
    run.add_argument("--overwrite", action="store_true", help="replace existing output files")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--max-steps", **number(int, minimum=1), help="stop after this many steps")
    run.add_argument("--restart", action="store_true",
                     help="continue from the newest valid restart file in the output folder")
    run.add_argument("--time-limit", **number(float, **POSITIVE), metavar="HOURS",
                     help="stop with a restart file after this much wall-clock time")
    run.add_argument("--check", action="store_true",
                     help="check the invariants (finite fields, floors, h range, box) every step")
    run.add_argument("--halo-margin", **number(float, minimum=1.0), default=DEFAULT_HALO_MARGIN, metavar="F",
                     help="under MPI: the factor on smoothing-length supports within which copies of "
                          "other ranks' particles are kept (doubled for a step whose h iteration "
                          f"outgrows it; default {DEFAULT_HALO_MARGIN})")
    run.add_argument("--check-ids", action="store_true",
                     help="under MPI: check every step that each particle lives on exactly one rank")
    run.add_argument("--dry-run", action="store_true",
                     help="validate the scene, print what would be simulated, write used_parameters.yml "
                          "and unused_parameters.yml, take no step")
    for flag, text in SWIFT_PHYSICS_FLAGS.items():
        run.add_argument(f"--{flag}", dest="physics", action="append_const", const=flag, help=text)
    run.add_argument("--summary-json", **path(), metavar="FILE",
                     help="write the run's summary (steps, updates, timers; per rank under MPI) as JSON")

    sub.add_parser("schemes", help="list the registered hydro schemes and their parameters")

    plot = sub.add_parser("plot", help="plot a snapshot against the problem's exact solution")
    plot.add_argument("snapshot", **path())
    plot.add_argument("-o", "--output", **path(), help="PNG path (default: the snapshot's name with .png)")
    plot.add_argument("--problem", **one_of(_problems), help="problem name when the snapshot does not record its generator")
    plot.add_argument("--image", action="store_true",
                      help="also write a map (NAME_image.png beside the profile plot): the projected density "
                           "of a 3D snapshot, the density of a 2D one")
    plot.add_argument("--pixels", **number(int, minimum=8, maximum=8192), default=512,
                      help="pixels per side of the --image map (default: 512)")

    compare = sub.add_parser("compare", help="run a scene for several schemes, knob values and resolutions; "
                                             "tables and plots of error against cost")
    compare.add_argument("scene", **path(), help="YAML scene file of a built-in problem (its exact solution gives the errors)")
    compare.add_argument("--schemes", **list_of(str, _schemes), help="comma-separated scheme names (default: every registered scheme)")
    compare.add_argument("--resolutions", **list_of(int, minimum=1), help="comma-separated InitialConditions:resolution values "
                                               "(default: the scene's)")
    compare.add_argument("--vary", action="append", default=[], metavar="SECTION:key=v1,v2,...",
                         help="values of one knob to compare (repeatable: every combination runs)")
    compare.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION:key=value",
                         help="override one value of the scene in every run (repeatable)")
    compare.add_argument("--threads", **number(int, **THREADS), help="OpenMP threads of each run (default: all cores)")
    compare.add_argument("--jobs", **number(int, minimum=1), default=1,
                         help="runs at the same time (default 1; more disturbs the timings)")
    compare.add_argument("--output-dir", **path(), required=True, help="folder for compare.csv/.json/.md and the plots")
    compare.add_argument("--cache-dir", **path(), help="folder of the cached runs (default: OUTPUT_DIR/runs)")
    compare.add_argument("--metrics", **list_of(str), help="comma-separated error metrics to plot (default: the problem's main ones)")
    compare.add_argument("--profile-resolution", **number(int, minimum=1),
                         help="resolution of the profile plot (default: the highest that finished)")
    compare.add_argument("--timeout", **number(float, **POSITIVE), help="kill a run after this many seconds (reported as failed)")
    compare.add_argument("--max-energy-drift", **number(float, **POSITIVE), default=0.05,
                         help="status 'drift' for a run whose max |E(t)-E(0)|/E(0) exceeds this (default 0.05)")
    compare.add_argument("--rerun-failed", action="store_true", help="rerun cached runs that failed")
    compare.add_argument("--force", action="store_true", help="rerun every combination, ignoring the cache")

    study = sub.add_parser("feedback-study", help="the feedback event with SPHENIX, its conduction ablations "
                                                  "and every registered scheme: figure and tables")
    study.add_argument("--output-dir", **path(), default="docs/feedback_event",
                       help="folder for feedback_study.png, .csv and .md (default: docs/feedback_event; "
                            "the runs go to a temporary folder)")
    study.add_argument("--variants", **list_of(str, _feedback_variants),
                       help="comma-separated variants (default: all: SPHENIX, its conduction ablations and every "
                            "other registered scheme)")
    study.add_argument("--t-end-myr", **number(float, **POSITIVE), default=10.0, metavar="MYR",
                       help="end time of every run (default 10)")
    study.add_argument("--threads", **number(int, **THREADS), help="OpenMP threads (default: all cores)")

    check = sub.add_parser("check", help="stability suite: every stress case x scheme in check mode; "
                                         "report (Markdown, JSON, plots) of finished/invariants/time")
    check.add_argument("--schemes", **list_of(str, _schemes), help="comma-separated scheme names (default: every registered scheme)")
    check.add_argument("--quick", action="store_true", help="tiny sizes (seconds per run, for the test suite)")
    check.add_argument("--output-dir", **path(), default="output/check",
                       help="folder for check.md/.json, the plots and the runs (default: output/check)")
    check.add_argument("--cases", **list_of(str, _cases), help="comma-separated case names (default: all; see drivers/check.py)")
    check.add_argument("--jobs", **number(int, minimum=1), default=1, help="runs at the same time (default 1; more disturbs the timings)")
    check.add_argument("--threads", **number(int, **THREADS), help="OpenMP threads of each run (default: OMP_NUM_THREADS or all cores)")
    check.add_argument("--timeout", **number(float, **POSITIVE), help="seconds before a run is killed and reported "
                                                     "(default 300 quick, 3600 full)")
    check.add_argument("--no-tolerances", action="store_true",
                       help="record the energy and momentum budgets without enforcing them (to re-measure "
                            "the tolerances); the other invariants still stop a run")

    bench = sub.add_parser("bench", help="measure particle-updates per second and the neighbour search")
    bench.add_argument("--schemes", **list_of(str, _schemes), help="comma-separated scheme names (default: every registered scheme)")
    bench.add_argument("--resolutions", **list_of(int, minimum=1), default="32,64", help="3D Sod resolutions (particles per tile side)")
    bench.add_argument("--threads", **list_of(int, **THREADS), default="1,2", help="comma-separated thread counts")
    bench.add_argument("--steps", **number(int, minimum=1), default=9, help="timed steps per configuration")
    bench.add_argument("--sedov-resolution", **number(int, minimum=1), default=32, help="3D Sedov resolution for the "
                       "individual vs global time-step comparison")
    bench.add_argument("--output", **path(), help="also write the report (Markdown) to this file")
    bench.add_argument("--mpi", action="store_true",
                       help="instead: the 3D Sedov on 1, 2 and 4 MPI ranks (time per step, communication "
                            "share, imbalance)")
    bench.add_argument("--ranks", **list_of(int, minimum=1), default="1,2,4", help="with --mpi: comma-separated rank counts")
    bench.add_argument("--mpi-resolution", **number(int, minimum=1), default=48, help="with --mpi: 3D Sedov resolution")
    bench.add_argument("--mpi-time-end", **number(float, **POSITIVE), default=None,
                       help="with --mpi: end time of the runs (default: the scene's, t = 0.05)")
    bench.add_argument("--repeats", **number(int, minimum=1), default=5,
                       help="with --mpi or --swift: runs per configuration (median)")
    bench.add_argument("--swift", **path(), metavar="PATH",
                       help="instead: a SWIFT binary and this package on the same IC and parameter files "
                            "(3D Sod at --resolutions, 3D Sedov at --sedov-resolution), taking turns; "
                            "--schemes names the one scheme to compare")
    bench.add_argument("--swift-hydro", **one_of(lambda: SWIFT_HYDRO_SCHEMES), metavar="NAME", help="with --swift: the hydro scheme the SWIFT binary was "
                                                             "built with, for the report (default: the scheme)")
    bench.add_argument("--swift-timeout", **number(float, **POSITIVE), default=3600.0,
                       help="with --swift: seconds one run may take (default: 3600)")
    bench.add_argument("--ceiling-phases", **number(int, minimum=0), default=500,
                       help="with --mpi: phases of the machine's ceiling (equal work per rank, an allreduce "
                            "after each phase; 0: skip it)")
    return parser


def _output_folder(args) -> Path:
    """Where a command writes, and so where the traceback of an internal error goes."""
    if args.command == "run":
        from drivers.run import output_dir
        return output_dir(args)
    if args.command in ("compare", "check"):
        return Path(args.output_dir)
    if args.command == "plot":
        return Path(args.output or args.snapshot).parent
    if args.command == "bench" and args.output:
        return Path(args.output).parent
    return Path(".")


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A Python warning (numpy's overflow, ...) as one line, without the source line it came from."""
    print(f"sph: warning: {category.__name__}: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv=None) -> int:
    from drivers.internal_errors import report, step
    from sphcore.errors import USER_ERRORS

    args = None
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            with step("reading the command line"):
                args = build_parser().parse_args(argv)
            with step(f"running `sph {args.command}`"):
                return _command(args)
    except SystemExit as exc:         # argparse: --help, or its one-line error
        return exc.code if isinstance(exc.code, int) else 2
    except USER_ERRORS as exc:
        _say_error(str(exc))
        return 2
    except KeyboardInterrupt:
        print("sph: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:          # noqa: BLE001 -- anything else is a fault of sph
        return report(exc, _output_folder(args) if args is not None else Path("."))


def _command(args) -> int:
    if args.command == "run":
        from drivers.run import run_command
        return run_command(args)
    if args.command == "schemes":
        from drivers.run import schemes_command
        return schemes_command()
    if args.command == "plot":
        from drivers.plot import plot_command
        return plot_command(args)
    if args.command == "compare":
        from drivers.compare import compare_command
        return compare_command(args)
    if args.command == "feedback-study":
        from drivers.feedback_study import feedback_study_command
        return feedback_study_command(args)
    if args.command == "check":
        from drivers.check import check_command
        return check_command(args)
    if args.mpi:
        from drivers.bench_mpi import mpi_bench_command
        return mpi_bench_command(args)
    if args.swift:
        from drivers.bench_swift import swift_bench_command
        return swift_bench_command(args)
    from drivers.bench import bench_command
    return bench_command(args)


if __name__ == "__main__":
    sys.exit(main())
