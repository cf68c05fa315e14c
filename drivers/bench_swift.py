"""`sph bench --swift PATH`: this package and a SWIFT binary on the same initial conditions and the
same parameter file, whole processes taking turns, with their wall times and SWIFT's / ours.

The workloads are the 3D Sod at each `--resolutions` and the 3D Sedov blast at
`--sedov-resolution`, from the scenes of configs/: their ICs are written once as a SWIFT IC file,
and their SWIFT sections (units, time integration, outputs, SPH resolution and CFL) as a SWIFT
parameter file that both codes read. SWIFT runs as its examples' run.sh runs these problems
(`--hydro`, and `--limiter` for the Sedov blast) with `--threads=N`; ours runs `sph run` on the
same file with the same flags, `--scheme` and `--threads N`. Each pair is repeated `--repeats`
times; the table gives the medians and the median of the per-turn ratios, so load that changes
between turns affects both codes alike. SWIFT is not needed for anything else.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from sphcore.ic_file import write_ic_file
from sphcore.scenes import load
from sphcore.simulation import load_initial_conditions
from sphcore.units import UnitSystem

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
#: (name, scene, SWIFT's run-time flags as its run.sh gives them, the resolution option)
WORKLOADS = (("Sod 3D", CONFIGS / "sod_shock_3d.yml", ("--hydro",), "resolutions"),
             ("Sedov 3D", CONFIGS / "sedov_3d.yml", ("--hydro", "--limiter"), "sedov_resolution"))
#: the SWIFT sections of a scene a SWIFT binary reads, and the SPH keys SWIFT has
SWIFT_SECTIONS = ("InternalUnitSystem", "TimeIntegration", "Snapshots", "Statistics")
SWIFT_SPH_KEYS = ("resolution_eta", "CFL_condition", "h_tolerance", "h_max", "max_ghost_iterations",
                  "max_volume_change", "minimal_temperature", "initial_temperature")
IC_FILE = "ics.hdf5"
PARAMETER_FILE = "params.yml"


class SwiftBenchError(RuntimeError):
    """A run of either code failed: the message names the command and the end of its output."""


def write_workload(scene_path: Path, resolution: int, folder: Path) -> int:
    """The scene at `resolution` as a SWIFT IC file and parameter file in `folder`; returns the
    number of particles. Only keys the scene gives are written; the rest take SWIFT's defaults,
    which are this package's too."""
    scene = load(str(scene_path), [f"InitialConditions:resolution={resolution}"])
    raw = yaml.safe_load(scene_path.read_text())
    ics = load_initial_conditions(scene, UnitSystem.from_config(scene.sections["InternalUnitSystem"]))
    folder.mkdir(parents=True, exist_ok=True)
    write_ic_file(folder / IC_FILE, ics, overwrite=True)
    params = {name: raw[name] for name in SWIFT_SECTIONS if name in raw}
    params["SPH"] = {k: v for k, v in raw.get("SPH", {}).items() if k in SWIFT_SPH_KEYS}
    params["InitialConditions"] = {"file_name": f"./{IC_FILE}", "periodic": 1}
    (folder / PARAMETER_FILE).write_text(yaml.safe_dump(params, sort_keys=False))
    return ics.n


def timed(cmd: list, cwd: Path, threads: int, timeout: float) -> float:
    """Wall time [s] of the whole process `cmd` run in `cwd` with `threads` OpenMP threads;
    SwiftBenchError if it fails."""
    t0 = time.perf_counter()
    try:
        done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                              env={**os.environ, "OMP_NUM_THREADS": str(threads)})
    except subprocess.TimeoutExpired:
        raise SwiftBenchError(f"{' '.join(cmd)} (in {cwd}) took longer than {timeout:g} s") from None
    except OSError as exc:
        raise SwiftBenchError(f"cannot run {cmd[0]}: {exc.strerror}") from None
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-5:])
        raise SwiftBenchError(f"{' '.join(cmd)} (in {cwd}) failed with exit status {done.returncode}:\n{tail}")
    return wall


def paired_runs(ours: list, swift: list, ours_dir: Path, swift_dir: Path, threads: int, repeats: int,
                timeout: float) -> dict:
    """`repeats` turns of ours then SWIFT: median walls [s] and median per-turn ratio SWIFT / ours."""
    walls = {"ours": [], "swift": []}
    for _ in range(repeats):
        walls["ours"].append(timed(ours, ours_dir, threads, timeout))
        walls["swift"].append(timed(swift, swift_dir, threads, timeout))
    return {"ours": statistics.median(walls["ours"]), "swift": statistics.median(walls["swift"]),
            "ratio": statistics.median(s / o for s, o in zip(walls["swift"], walls["ours"]))}


def swift_bench_command(args) -> int:
    """The table of paired runs of the one scheme of --schemes against the SWIFT binary args.swift."""
    schemes = [s for s in (args.schemes or "").split(",") if s]
    if len(schemes) != 1:
        print("sph: error: --swift compares one scheme with the SWIFT binary: name it with --schemes "
              "(the scheme the binary was built with, e.g. --schemes sphenix)", file=sys.stderr)
        return 2
    scheme = schemes[0]
    threads = [int(t) for t in args.threads.split(",") if t]
    swift = Path(args.swift).resolve()
    if not swift.is_file() or not os.access(swift, os.X_OK):
        print(f"sph: error: --swift {args.swift}: not an executable file", file=sys.stderr)
        return 2
    sph = Path(sys.executable).parent / "sph"
    hydro = args.swift_hydro or scheme
    lines = ["# sph bench --swift", "",
             f"This package's `{scheme}` against SWIFT ({swift}, built with the `{hydro}` hydro), the "
             f"same IC file and parameter file, whole processes taking turns, median of {args.repeats} "
             f"turns; SWIFT / ours above 1 means this package is faster.", "",
             "| workload | particles | threads | ours [s] | SWIFT [s] | SWIFT / ours |", "|---|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name, scene, flags, option in WORKLOADS:
            value = getattr(args, option)
            for resolution in [int(r) for r in str(value).split(",") if r]:
                folder = Path(tmp) / f"{scene.stem}_{resolution}"
                n = write_workload(scene, resolution, folder / "ics")
                for nt in threads:
                    ours_dir, swift_dir = folder / f"ours_{nt}", folder / f"swift_{nt}"
                    for d in (ours_dir, swift_dir):
                        d.mkdir(exist_ok=True)
                        for f in (IC_FILE, PARAMETER_FILE):
                            (d / f).unlink(missing_ok=True)
                            (d / f).symlink_to(folder / "ics" / f)
                    ours = [str(sph), "run", PARAMETER_FILE, *flags, "--scheme", scheme, "--no-progress",
                            "--overwrite", "--threads", str(nt)]
                    theirs = [str(swift), *flags, f"--threads={nt}", PARAMETER_FILE]
                    try:
                        r = paired_runs(ours, theirs, ours_dir, swift_dir, nt, args.repeats, args.swift_timeout)
                    except SwiftBenchError as exc:
                        print(f"sph: error: {exc}", file=sys.stderr)
                        return 1
                    line = f"| {name} | {n} | {nt} | {r['ours']:.2f} | {r['swift']:.2f} | {r['ratio']:.2f} |"
                    lines.append(line)
                    print(line, flush=True)
    if args.output:
        Path(args.output).write_text("\n".join(lines) + "\n")
    return 0
