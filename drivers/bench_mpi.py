"""`sph bench --mpi`: the 3D Sedov blast on 1, 2 and 4 MPI ranks (one OpenMP thread each).

Each configuration runs `--repeats` times in its own `mpiexec -bind-to core` (1 rank: the serial
driver, no MPI); the rank counts take turns (1, 2, 4, 1, 2, 4, ...) so that the ratios are
measured side by side under the same machine load; the table gives medians and the range of wall
times. By default the runs go to the scene's own end time. Columns: time per step, speed-up over
one rank (the median, over the repeats, of the ratio of the one-rank run's wall time to that of
the run next to it in the turn: robust to the machine's load drifting between turns), the
communication share (time inside MPI calls, waiting included, over the wall time,
mean over ranks) and the load imbalance (largest over mean of the ranks' hydro-loop times,
minus 1). A second table gives the machine's ceiling (drivers/mpi_ceiling.py): the speed-up of
equal work on every rank with an allreduce after each phase, about as often as the Sedov's ranks
meet; what no code can beat on this machine.
"""
from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from sphcore.scheme import registry

SEDOV = Path(__file__).resolve().parent.parent / "configs" / "sedov_3d.yml"
BIN = Path(sys.executable).parent
LOOPS = ("density", "gradient", "force")
#: Work units (sorts of 20 000 doubles, about 0.2 ms each) per phase of the ceiling, over all ranks.
CEILING_UNITS = 48


class BenchRunFailed(RuntimeError):
    """A benchmark run exited with an error (its command and stderr are the message)."""


def run_once(scheme: str, ranks: int, resolution: int, time_end: float, out: Path) -> dict:
    """One Sedov run; returns its summary (sph run --summary-json)."""
    summary = out / "summary.json"
    cmd = [str(BIN / "sph"), "run", str(SEDOV), "--scheme", scheme, "--threads", "1", "--no-progress",
           "--overwrite", "--output-dir", str(out), "--summary-json", str(summary),
           "--set", f"InitialConditions:resolution={resolution}", "--set", f"TimeIntegration:time_end={time_end}",
           "--set", f"Snapshots:time_first={time_end}"]
    launch(cmd, ranks)
    return json.loads(summary.read_text())


def launch(cmd: list, ranks: int) -> str:
    """Run `cmd` (on `ranks` MPI ranks, each bound to a core of its own as on a cluster, when
    more than one) with one OpenMP thread; its stdout, or BenchRunFailed."""
    if ranks > 1:
        cmd = [str(BIN / "mpiexec"), "-bind-to", "core", "-n", str(ranks), *cmd]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=Path(__file__).resolve().parent.parent,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    if done.returncode != 0:
        raise BenchRunFailed(f"sph: error: a benchmark run failed: {' '.join(cmd)}\n{done.stderr[-2000:]}")
    return done.stdout


def shares(summary: dict) -> tuple[float, float]:
    """(communication share, load imbalance) of an MPI run's summary; (0, 0) for a serial one."""
    ranks = summary.get("rank_timers")
    if not ranks:
        return 0.0, 0.0
    wall = summary["wall_time"]
    comm = statistics.mean(r["communication"] / wall for r in ranks)
    loops = [sum(r[k] for k in LOOPS) for r in ranks]
    return comm, max(loops) / statistics.mean(loops) - 1.0


def paired_speedup(serial_walls, walls) -> float:
    """Median over the turns of the serial run's wall time over that of the run in the same turn."""
    return statistics.median(one / other for one, other in zip(serial_walls, walls))


def mpi_bench_command(args) -> int:
    schemes = [s for s in args.schemes.split(",") if s] if args.schemes else sorted(registry())
    ranks = [int(r) for r in args.ranks.split(",") if r]
    if any(r > 1 for r in ranks) and not (BIN / "mpiexec").exists():
        print(f"sph: error: no mpiexec beside {sys.executable}; install the package with the [mpi] extra",
              file=sys.stderr)
        return 2
    if args.mpi_time_end is None:                  # the scene as configured
        args.mpi_time_end = float(yaml.safe_load(SEDOV.read_text())["TimeIntegration"]["time_end"])
    lines = ["# sph bench --mpi", "",
             f"3D Sedov ({SEDOV.name}, resolution {args.mpi_resolution}, individual time-steps) to "
             f"t = {args.mpi_time_end}, one OpenMP thread per rank, median of {args.repeats} runs "
             f"(the rank counts taking turns).", "",
             "| scheme | ranks | particles | steps | wall [s] | wall range [s] | time/step [ms] | speed-up | communication | imbalance |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    try:
        _run_all(args, schemes, ranks, lines)
    except BenchRunFailed as exc:
        print(str(exc).rstrip(), file=sys.stderr)
        return 1
    if args.ceiling_phases > 0:
        try:
            _ceiling(args, ranks, lines)
        except BenchRunFailed as exc:
            print(str(exc).rstrip(), file=sys.stderr)
            return 1
    if args.output:
        Path(args.output).write_text("\n".join(lines) + "\n")
    return 0


def ceiling_once(ranks: int, phases: int, units: int) -> dict:
    """One run of drivers/mpi_ceiling.py; returns its JSON line."""
    out = launch([sys.executable, "-m", "drivers.mpi_ceiling", str(phases), str(units)], ranks)
    return json.loads(out.splitlines()[-1])


def _ceiling(args, ranks, lines) -> None:
    """The machine's ceiling at every rank count (the counts taking turns); rows printed and
    appended to `lines`."""
    units = math.lcm(*ranks) * math.ceil(CEILING_UNITS / math.lcm(*ranks))
    head = ["", f"Machine ceiling: {args.ceiling_phases} phases of {units} sorts of 20 000 doubles in all, "
                f"split equally over the ranks, an allreduce after each phase; median of {args.repeats} runs.",
            "", "| work | ranks | phases | wall [s] | wall range [s] | speed-up |", "|---|---|---|---|---|---|"]
    lines.extend(head)
    print("\n".join(head), flush=True)
    walls = {k: [] for k in ranks}
    for _ in range(args.repeats):
        for k in ranks:
            walls[k].append(ceiling_once(k, args.ceiling_phases, units)["wall_time"])
    for k in ranks:
        speedup = f"{paired_speedup(walls[1], walls[k]):.2f}x" if 1 in walls else "-"
        line = (f"| ceiling | {k} | {args.ceiling_phases} | {statistics.median(walls[k]):.2f} | "
                f"{min(walls[k]):.2f}-{max(walls[k]):.2f} | {speedup} |")
        lines.append(line)
        print(line, flush=True)


def _run_all(args, schemes, ranks, lines) -> None:
    """Every scheme at every rank count, the counts taking turns; a table row each, printed and
    appended to `lines`."""
    with tempfile.TemporaryDirectory() as tmp:
        for scheme in schemes:
            runs = {k: [] for k in ranks}
            for i in range(args.repeats):          # rank counts take turns: the same machine load
                for k in ranks:
                    runs[k].append(run_once(scheme, k, args.mpi_resolution, args.mpi_time_end,
                                            Path(tmp) / f"{scheme}_{k}_{i}"))
            for k in ranks:
                walls = [r["wall_time"] for r in runs[k]]
                wall = statistics.median(walls)
                comm = statistics.median(shares(r)[0] for r in runs[k])
                imbalance = statistics.median(shares(r)[1] for r in runs[k])
                steps = runs[k][0]["steps"]
                speedup = (f"{paired_speedup([r['wall_time'] for r in runs[1]], walls):.2f}x"
                           if 1 in runs else "-")
                line = (f"| {scheme} | {k} | {runs[k][0]['n_particles']} | {steps} | {wall:.2f} | "
                        f"{min(walls):.2f}-{max(walls):.2f} | {1e3 * wall / steps:.1f} | {speedup} | "
                        f"{100 * comm:.0f}% | {100 * imbalance:.0f}% |")
                lines.append(line)
                print(line, flush=True)
