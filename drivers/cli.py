"""The `sph` command: run, schemes, plot, compare, check, bench."""
from __future__ import annotations

import argparse
import sys

from sphcore.domain import DEFAULT_HALO_MARGIN
from sphcore.swift_physics import SWIFT_PHYSICS_FLAGS


def _add_scene_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="YAML scene file (SWIFT parameter-file sections)")
    p.add_argument("--scheme", help="hydro scheme (overrides Scheme:name); see `sph schemes`")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION:key=value",
                   help="override one value of the scene (repeatable)")
    p.add_argument("-P", dest="swift_overrides", action="append", default=[], metavar="SECTION:key:value",
                   help="SWIFT-style override (repeatable)")
    p.add_argument("--threads", type=int, help="OpenMP threads (default: all cores)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sph", description="Smoothed particle hydrodynamics for astrophysics.")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a scene")
    _add_scene_options(run)
    run.add_argument("--output-dir", help="folder for statistics.txt, timesteps.txt and the parameter files, "
                                          "with the snapshots in its Snapshots:subdir (default: Output:folder, "
                                          "else the current folder)")
    run.add_argument("--overwrite", action="store_true", help="replace existing output files")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--max-steps", type=int, help="stop after this many steps")
    run.add_argument("--restart", action="store_true",
                     help="continue from the newest valid restart file in the output folder")
    run.add_argument("--time-limit", type=float, metavar="HOURS",
                     help="stop with a restart file after this much wall-clock time")
    run.add_argument("--check", action="store_true",
                     help="check the invariants (finite fields, floors, h range, box) every step")
    run.add_argument("--halo-margin", type=float, default=DEFAULT_HALO_MARGIN, metavar="F",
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
    run.add_argument("--summary-json", metavar="FILE",
                     help="write the run's summary (steps, updates, timers; per rank under MPI) as JSON")

    sub.add_parser("schemes", help="list the registered hydro schemes and their parameters")

    plot = sub.add_parser("plot", help="plot a snapshot against the problem's exact solution")
    plot.add_argument("snapshot")
    plot.add_argument("-o", "--output", help="PNG path (default: the snapshot's name with .png)")
    plot.add_argument("--problem", help="problem name when the snapshot does not record its generator")

    compare = sub.add_parser("compare", help="run a scene for several schemes, knob values and resolutions; "
                                             "tables and plots of error against cost")
    compare.add_argument("scene", help="YAML scene file of a built-in problem (its exact solution gives the errors)")
    compare.add_argument("--schemes", help="comma-separated scheme names (default: every registered scheme)")
    compare.add_argument("--resolutions", help="comma-separated InitialConditions:resolution values "
                                               "(default: the scene's)")
    compare.add_argument("--vary", action="append", default=[], metavar="SECTION:key=v1,v2,...",
                         help="values of one knob to compare (repeatable: every combination runs)")
    compare.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION:key=value",
                         help="override one value of the scene in every run (repeatable)")
    compare.add_argument("--threads", type=int, help="OpenMP threads of each run (default: all cores)")
    compare.add_argument("--jobs", type=int, default=1,
                         help="runs at the same time (default 1; more disturbs the timings)")
    compare.add_argument("--output-dir", required=True, help="folder for compare.csv/.json/.md and the plots")
    compare.add_argument("--cache-dir", help="folder of the cached runs (default: OUTPUT_DIR/runs)")
    compare.add_argument("--metrics", help="comma-separated error metrics to plot (default: the problem's main ones)")
    compare.add_argument("--profile-resolution", type=int,
                         help="resolution of the profile plot (default: the highest that finished)")
    compare.add_argument("--timeout", type=float, help="kill a run after this many seconds (reported as failed)")
    compare.add_argument("--max-energy-drift", type=float, default=0.05,
                         help="status 'drift' for a run whose max |E(t)-E(0)|/E(0) exceeds this (default 0.05)")
    compare.add_argument("--rerun-failed", action="store_true", help="rerun cached runs that failed")
    compare.add_argument("--force", action="store_true", help="rerun every combination, ignoring the cache")

    check = sub.add_parser("check", help="stability suite: every stress case x scheme in check mode; "
                                         "report (Markdown, JSON, plots) of finished/invariants/time")
    check.add_argument("--schemes", help="comma-separated scheme names (default: every registered scheme)")
    check.add_argument("--quick", action="store_true", help="tiny sizes (seconds per run, for the test suite)")
    check.add_argument("--output-dir", default="output/check",
                       help="folder for check.md/.json, the plots and the runs (default: output/check)")
    check.add_argument("--cases", help="comma-separated case names (default: all; see drivers/check.py)")
    check.add_argument("--jobs", type=int, default=1, help="runs at the same time (default 1; more disturbs the timings)")
    check.add_argument("--threads", type=int, help="OpenMP threads of each run (default: OMP_NUM_THREADS or all cores)")
    check.add_argument("--timeout", type=float, help="seconds before a run is killed and reported "
                                                     "(default 300 quick, 3600 full)")
    check.add_argument("--no-tolerances", action="store_true",
                       help="record the energy and momentum budgets without enforcing them (to re-measure "
                            "the tolerances); the other invariants still stop a run")

    bench = sub.add_parser("bench", help="measure particle-updates per second and the neighbour search")
    bench.add_argument("--schemes", default="traditional,sphenix,anarchy-pe", help="comma-separated scheme names")
    bench.add_argument("--resolutions", default="32,64", help="3D Sod resolutions (particles per tile side)")
    bench.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    bench.add_argument("--steps", type=int, default=9, help="timed steps per configuration")
    bench.add_argument("--sedov-resolution", type=int, default=32, help="3D Sedov resolution for the "
                       "individual vs global time-step comparison")
    bench.add_argument("--output", help="also write the report (Markdown) to this file")
    bench.add_argument("--mpi", action="store_true",
                       help="instead: the 3D Sedov on 1, 2 and 4 MPI ranks (time per step, communication "
                            "share, imbalance)")
    bench.add_argument("--ranks", default="1,2,4", help="with --mpi: comma-separated rank counts")
    bench.add_argument("--mpi-resolution", type=int, default=48, help="with --mpi: 3D Sedov resolution")
    bench.add_argument("--mpi-time-end", type=float, default=None,
                       help="with --mpi: end time of the runs (default: the scene's, t = 0.05)")
    bench.add_argument("--repeats", type=int, default=5, help="with --mpi: runs per configuration (median)")
    bench.add_argument("--ceiling-phases", type=int, default=500,
                       help="with --mpi: phases of the machine's ceiling (equal work per rank, an allreduce "
                            "after each phase; 0: skip it)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from sphcore.errors import USER_ERRORS

    try:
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
        if args.command == "check":
            from drivers.check import check_command
            return check_command(args)
        if args.command == "bench" and args.mpi:
            from drivers.bench_mpi import mpi_bench_command
            return mpi_bench_command(args)
        if args.command == "bench":
            from drivers.bench import bench_command
            return bench_command(args)
    except USER_ERRORS as exc:
        print(f"sph: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sph: interrupted", file=sys.stderr)
        return 130
    return 1


if __name__ == "__main__":
    sys.exit(main())
