"""`sph compare`: run a scene for every scheme x knob values x resolution and compare the results.

Each combination runs in its own child process (``python -m drivers.cli run ...``), one after another
by default, so that its wall time, CPU time (user + system) and peak memory (``os.wait4``) are its
own. After a run the parent reads

* the last snapshot (``sphcore.snapshot.read_snapshot``) and evaluates the problem module's
  ``error_metrics(fields, time, gamma, dim=...)`` on it;
* ``statistics.txt`` for the conservation errors: the drift of E_kin + E_int, of the momentum (in
  units of the largest sqrt(2 M E_kin), a typical momentum of the flow, since it starts at 0) and of
  the angular momentum about the origin (relative to its initial value; only when it is non-zero);
* ``timesteps.txt`` for the number of steps, particle-updates and the time spent in steps.

Results go to OUTPUT_DIR/compare.csv, compare.json (everything, plus campaign counters), compare.md
(a Markdown table) and PNG plots: error against wall time (one line per scheme/knob variant through
its resolutions, the non-dominated runs ringed: the Pareto front), error against resolution with the
least-squares log-log slope of each variant in the legend, and the profiles of every variant at one
resolution over the exact solution.

Cache: every run lives in CACHE_DIR/<scheme>-r<resolution>-<key>/ (default CACHE_DIR =
OUTPUT_DIR/runs). The key hashes the scene file's bytes (and its IC file's, when it reads one), the
scheme, the varied knobs, the fixed ``--set`` overrides, the resolution, the thread count (timings
depend on it) and the code version: a hash of the files the child executes (sphcore's
.py/.pyx/.pxd/.pxi and compiled extensions, drivers/cli.py and run.py, schemes/__init__.py,
setup.py, pyproject.toml, and the scheme's own package with its extension). Other schemes' packages
and other problems' modules are left out, so that editing one scheme or adding a problem does not
invalidate the other runs. ``git rev-parse HEAD`` is recorded with every run but is not part of the
key: the hash already covers the working tree, committed or not, while HEAD moves with every commit
of tests, docs or other schemes in a tree several developers share, which would throw away runs of
unchanged code. A run whose files changed while it ran is reported (naming the files) but not
cached, and a run is keyed by the files as they are when it starts, not when the campaign started.
A run is reused when its record.json exists; runs that failed are reused too, unless
``--rerun-failed``; runs killed by a signal or by ``--timeout`` are never cached.

Status of a run: ``ok``; ``failed`` (non-zero exit: the reason is the last line of its stderr, no
snapshot, a timeout, or the metric evaluation raised); ``unstable`` (the run stopped on non-finite
values or a collapsing time-step, or its last snapshot holds non-finite values); ``drift`` (it
reached the end, but max |E(t) - E(0)|/E(0) exceeded ``--max-energy-drift``). Every run appears in
the tables with its reason, none is dropped; unstable and drift runs with metrics are drawn as
crosses, outside the lines, fits and Pareto front.

Problem modules may define ``PRIMARY_METRICS`` (the metrics plotted by default; otherwise the
``L1_<q>`` metrics with a single underscore) and ``profiles(fields, time, gamma, dim=...)`` returning
the data behind their profile plot (see sphcore/problems/gresho_chan.py); Sod and Sedov get theirs
from :data:`_PROFILE_ADAPTERS` below, any other problem its own ``plot`` per run.
"""
from __future__ import annotations

import csv
import hashlib
import importlib.util
import inspect
import itertools
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sphcore.config import ConfigError, ConfigWarning, parse_override
from sphcore.problems import get_problem
from sphcore.run_files import STATISTICS_COLUMNS, read_statistics
from sphcore.scenes import load
from sphcore.scheme import get_scheme, registry
from sphcore.snapshot import read_snapshot

#: Columns of compare.csv before the knob columns and the error metrics.
BASE_COLUMNS = (
    "scheme", "knobs", "resolution", "status", "reason", "n_particles", "steps", "updates",
    "wall_time_s", "cpu_time_s", "peak_rss_mb", "step_time_s", "updates_per_s", "threads",
    "snapshot_time", "energy_drift", "energy_drift_max", "momentum_drift",
    "angular_momentum_drift", "cached", "code", "key", "run_dir")

#: Substrings of a child's last stderr line that mean the integration blew up (status "unstable"),
#: beside the word "nan": non-finite values, a time-step collapsing below the time-line's resolution.
UNSTABLE_MARKERS = ("non-finite", "is shorter than", "FloatingPointError")

#: Statuses of runs that reached the end time but are not ok: their metrics are shown as crosses.
ENDED_BADLY = ("unstable", "drift")
SOURCE_SUFFIXES = (".py", ".pyx", ".pxd", ".pxi")
ROOT = Path(__file__).resolve().parent.parent
POLL_S = 0.2
HEARTBEAT_S = 30.0


class CompareError(ConfigError):
    """A bad `sph compare` command line (reported in one line, exit status 2)."""


# -- the campaign's runs -----------------------------------------------------------------------------

@dataclass(frozen=True)
class RunSpec:
    """One combination: scheme, varied knobs ((\"SECTION:key\", value) pairs) and resolution."""

    scheme: str
    knobs: tuple
    resolution: int

    @property
    def variant(self) -> str:
        """Scheme and knobs, the label of one line in the plots."""
        return self.scheme + (" " + knobs_text(self.knobs) if self.knobs else "")

    @property
    def label(self) -> str:
        return f"{self.variant} r={self.resolution}"


def knobs_text(knobs) -> str:
    return ";".join(f"{k}={v}" for k, v in knobs)


def parse_list(text: str, what: str, convert=str) -> list:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise CompareError(f"--{what} {text!r}: give a comma-separated list")
    try:
        return [convert(t) for t in items]
    except ValueError:
        raise CompareError(f"--{what} {text!r}: every entry must be {convert.__name__}") from None


def parse_vary(texts) -> list:
    """``["SPH:kernel=cubic_spline,wendland_c6", ...]`` -> [("SPH:kernel", [values]), ...]."""
    out, seen = [], set()
    for text in texts:
        try:
            section, key, value = parse_override(text)
        except ConfigError as exc:
            raise CompareError(f"--vary {text!r}: {exc}") from None
        name = f"{section}:{key}"
        if name in seen:
            raise CompareError(f"--vary {text!r}: {name} is varied twice; give all its values at once")
        if name == "InitialConditions:resolution":
            raise CompareError("--vary InitialConditions:resolution: use --resolutions")
        seen.add(name)
        out.append((name, parse_list(str(value), "vary")))
    return out


def combinations(schemes, varies, resolutions) -> list:
    """Every scheme x knob value combination x resolution, in that nesting order."""
    names = [n for n, _ in varies]
    value_sets = list(itertools.product(*[v for _, v in varies])) or [()]
    return [RunSpec(s, tuple(zip(names, vals)), r)
            for s in schemes for vals in value_sets for r in resolutions]


# -- cache keys --------------------------------------------------------------------------------------

def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def scene_digest(scene_path: Path, scene) -> str:
    """Hash of the scene file's bytes, and of its IC file when it reads one."""
    h = hashlib.sha256(scene_path.read_bytes())
    ic = scene.sections.get("InitialConditions", {})
    if ic.get("file_name"):
        path = Path(ic["file_name"])
        if not path.is_absolute() and not path.exists():
            path = scene_path.parent / path
        if path.exists():
            h.update(path.read_bytes())
    return h.hexdigest()


def _scheme_source_dir(scheme_name: str):
    """The folder of a scheme plugin's package (None if the scheme is unknown)."""
    try:
        scheme = get_scheme(scheme_name)
        spec = importlib.util.find_spec(scheme.package)
    except (KeyError, ImportError, ValueError):
        return None
    if spec is None:
        return None
    if spec.submodule_search_locations:
        return Path(list(spec.submodule_search_locations)[0])
    return Path(spec.origin).parent if spec.origin else None


def _is_extension(path: Path) -> bool:
    """A compiled extension module (.so/.pyd): hashed too, since a .pyx edited but not yet rebuilt
    (or rebuilt with other flags) runs other code than its source says."""
    return path.suffix in (".so", ".pyd")


def source_files(scheme_name: str, problem: str | None = None) -> list:
    """The sources a child run of ``scheme_name`` (on the generator ``problem``) executes: see the
    module docstring. Given ``problem``, the other problems' modules are left out, as the other
    schemes' packages are: they are imported, but do not take part in the run."""
    import sphcore
    from sphcore.problems import PROBLEMS

    core = Path(sphcore.__file__).resolve().parent
    root = core.parent
    files = [p for p in core.rglob("*") if p.suffix in SOURCE_SUFFIXES or _is_extension(p)]
    files += [root / "drivers" / n for n in ("__init__.py", "cli.py", "run.py")]
    files += [root / "schemes" / "__init__.py", root / "setup.py", root / "pyproject.toml"]
    scheme_dir = _scheme_source_dir(scheme_name)
    if scheme_dir is not None:
        files += [p for p in scheme_dir.rglob("*") if p.suffix in SOURCE_SUFFIXES or _is_extension(p)]
    files = {p.resolve() for p in files if p.is_file()}
    if problem is not None:
        files -= {Path(m.__file__).resolve() for name, m in PROBLEMS.items() if name != problem}
    return sorted(files)


def git_head(root: Path = ROOT) -> str:
    try:
        res = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "no-git"
    return res.stdout.strip() if res.returncode == 0 else "no-git"


def source_digests(scheme_name: str, problem: str | None = None) -> dict:
    """sha256 of each file of :func:`source_files` (path -> hex digest)."""
    out = {}
    for path in source_files(scheme_name, problem):
        try:
            out[str(path)] = _sha(path.read_bytes())
        except OSError:          # a file being replaced by another developer's editor
            out[str(path)] = "<unreadable>"
    return out


def code_version(scheme_name: str, digests: dict | None = None) -> dict:
    """``{"git": HEAD or "no-git", "sources": sha256 over the run's files' paths and digests,
    "core": the same over the files outside the scheme's package, "scheme": over those inside}``;
    only "sources" enters the cache key (core and scheme say which part changed)."""
    digests = source_digests(scheme_name) if digests is None else digests
    scheme_dir = _scheme_source_dir(scheme_name)
    prefix = str(scheme_dir.resolve()) + os.sep if scheme_dir is not None else None

    def blob(items):
        return _sha("".join(f"{path}\0{digest}\n" for path, digest in sorted(items)).encode())

    own = [(p, d) for p, d in digests.items() if prefix and p.startswith(prefix)]
    rest = [(p, d) for p, d in digests.items() if not (prefix and p.startswith(prefix))]
    return {"git": git_head(), "sources": blob(digests.items()), "core": blob(rest),
            "scheme": blob(own)}


def run_key(scene_sha: str, spec: RunSpec, fixed: list, threads, version: dict) -> str:
    blob = json.dumps({"scene": scene_sha, "scheme": spec.scheme, "knobs": sorted(spec.knobs),
                       "set": list(fixed), "resolution": spec.resolution, "threads": threads,
                       "code": version["sources"]}, sort_keys=True)
    return _sha(blob.encode())[:16]


def run_dir_name(spec: RunSpec, key: str) -> str:
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", spec.scheme)
    return f"{safe}-r{spec.resolution}-{key}"


# -- reading a finished run --------------------------------------------------------------------------

def conservation_errors(stats: dict) -> dict:
    """Energy, momentum and angular-momentum drifts over the run (see the module docstring)."""
    E = stats["E_kin"] + stats["E_int"] + stats["E_pot"]
    E0 = E[0]
    out = dict(energy_drift=float((E[-1] - E0) / abs(E0)) if E0 else float("nan"),
               energy_drift_max=float(np.max(np.abs(E - E0)) / abs(E0)) if E0 else float("nan"))
    mom = np.stack([stats[f"mom_{c}"] for c in "xyz"], axis=1)
    scale = math.sqrt(2.0 * float(np.max(stats["total_mass"])) * float(np.max(stats["E_kin"])))
    out["momentum_drift"] = (float(np.max(np.linalg.norm(mom - mom[0], axis=1))) / scale
                             if scale > 0 else float("nan"))
    L = np.stack([stats[f"ang_mom_{c}"] for c in "xyz"], axis=1)
    L0 = float(np.linalg.norm(L[0]))
    out["angular_momentum_drift"] = (float(np.max(np.linalg.norm(L - L[0], axis=1))) / L0
                                     if L0 > 0 else float("nan"))
    return out


def read_timesteps(path: Path) -> dict:
    """Steps, particle-updates and the summed per-step wall-clock time [s] of timesteps.txt."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.size == 0:
        return {"steps": 0, "updates": 0, "step_time_s": 0.0}
    return {"steps": int(data[-1, 0]), "updates": int(data[:, 7].sum()),
            "step_time_s": float(data[:, 12].sum()) / 1e3}


def _snapshot_index(path: Path) -> int:
    m = re.search(r"_(\d+)\.hdf5$", path.name)
    return int(m.group(1)) if m else -1


def snapshots(out: Path) -> list:
    return sorted(out.glob("*.hdf5"), key=lambda p: (_snapshot_index(p), p.name))


def snapshot_fields(snap: dict) -> dict:
    f = snap["fields"]
    fields = {"x": f["Coordinates"], "v": f["Velocities"], "rho": f["Densities"],
              "P": f["Pressures"], "u": f["InternalEnergies"], "h": f["SmoothingLengths"]}
    if "Masses" in f:
        fields["m"] = f["Masses"]
    return fields


def _scalar(value):
    return np.ravel(value)[0] if isinstance(value, np.ndarray) else value


def problem_params(module, parameters: dict) -> dict:
    """The generator options recorded in a snapshot's Parameters, typed."""
    out = {}
    for p in module.PARAMETERS:
        text = parameters.get(f"InitialConditions:{p.name}")
        if text is None:
            continue
        if p.type is bool:
            out[p.name] = str(text).strip().lower() in ("1", "true")
        elif p.type in (int, float):
            value = float(text)
            out[p.name] = int(value) if p.type is int else value
        else:
            out[p.name] = str(text)
    return out


def evaluate_snapshot(path: Path, first: Path | None = None) -> dict:
    """Time, particle number, fields and error metrics of one snapshot of a generator run."""
    snap = read_snapshot(path)
    params, hydro = snap["parameters"], snap["hydro_scheme"]
    name = params.get("InitialConditions:generator")
    problem = get_problem(name) if name and name != "None" else None   # None: an IC file, no metric
    fields = snapshot_fields(snap)
    t = float(_scalar(snap["header"]["Time"]))
    dim = int(_scalar(hydro["Dimension"]))
    gamma = float(_scalar(hydro["Adiabatic index"]))
    finite = all(np.all(np.isfinite(fields[k])) for k in ("x", "v", "rho", "P", "u", "h"))
    metrics = _metrics(problem, fields, t, gamma, dim, params, hydro, first, path) \
        if finite and problem is not None else {}
    return {"problem": name if problem is not None else None, "time": t, "dim": dim, "gamma": gamma,
            "n_particles": len(fields["rho"]), "finite": finite,
            "metrics": {k: float(v) for k, v in metrics.items()},
            "time_end": float(params.get("TimeIntegration:time_end", "nan")),
            "statistics_file": params.get("Statistics:energy_file_name", "statistics") + ".txt",
            "timesteps_file": params.get("Statistics:timestep_file_name", "timesteps") + ".txt"}


def run_options(function, hydro: dict) -> dict:
    """The run's kernel and eta (from a snapshot's HydroScheme attributes) for a problem function
    whose signature takes them (the square test's interpolation), else nothing."""
    accepted = inspect.signature(function).parameters
    options = {}
    if "kernel" in accepted:
        options["kernel"] = str(hydro.get("Kernel function", "quartic_spline"))
    if "eta" in accepted and "Kernel eta" in hydro:
        options["eta"] = float(_scalar(hydro["Kernel eta"]))
    return options


def _metrics(problem, fields, t, gamma, dim, params, hydro, first, path) -> dict:
    """The problem's error_metrics, given the generator options and, where its signature takes
    them, the run's kernel, eta and initial (first-snapshot) fields."""
    kwargs = problem_params(problem, params)
    kwargs.update(run_options(problem.error_metrics, hydro))
    accepted = inspect.signature(problem.error_metrics).parameters
    if "initial" in accepted and first is not None and first != path:
        kwargs["initial"] = snapshot_fields(read_snapshot(first))
    return problem.error_metrics(fields, t, gamma, dim=dim, **kwargs)


def last_line(path: Path) -> str:
    try:
        lines = [l.strip() for l in path.read_text(errors="replace").splitlines() if l.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def is_unstable_message(text: str) -> bool:
    low = text.lower()
    return any(m.lower() in low for m in UNSTABLE_MARKERS) or re.search(r"\bnan\b", low) is not None


def assess(record: dict, run_dir: Path, max_energy_drift: float) -> dict:
    """Fill a finished child's record: status, reason, counters, conservation and error metrics."""
    out = run_dir / "out"
    rc = record["returncode"]
    if rc != 0 and record.get("status") is None:      # (a timeout has set both already)
        reason = last_line(run_dir / "stderr.txt") or (
            f"killed by signal {-rc}" if rc < 0 else f"exit status {rc}")
        record.update(status="unstable" if is_unstable_message(reason) else "failed", reason=reason)
    try:
        snaps = snapshots(out) if out.is_dir() else []
        if snaps:
            ev = evaluate_snapshot(snaps[-1], snaps[0])
            record.update(n_particles=ev["n_particles"], snapshot=str(snaps[-1]),
                          snapshot_time=ev["time"], time_end=ev["time_end"], problem=ev["problem"],
                          dim=ev["dim"], gamma=ev["gamma"])
            if rc == 0:
                record["metrics"] = ev["metrics"]
                if not ev["finite"]:
                    record.update(status="unstable",
                                  reason=f"non-finite values in {snaps[-1].name}")
                elif ev["problem"] is None:
                    record["note"] = "no exact solution: the scene reads an IC file"
                elif not math.isclose(ev["time"], ev["time_end"], rel_tol=1e-9, abs_tol=1e-12):
                    record["note"] = (f"metrics at t = {ev['time']:.6g}, the last snapshot; the end "
                                      f"time is {ev['time_end']:.6g}")
            stats_path, steps_path = out / ev["statistics_file"], out / ev["timesteps_file"]
        else:
            stats_path, steps_path = out / "statistics.txt", out / "timesteps.txt"
            if rc == 0:
                record.update(status="failed", reason="the run wrote no snapshot")
        if steps_path.exists():
            record.update(read_timesteps(steps_path))
        if stats_path.exists():
            record.update(conservation_errors(read_statistics(stats_path)))
    except Exception as exc:  # noqa: BLE001 - any failure to read or evaluate is the run's result
        if record.get("status") in (None, "ok"):
            record.update(status="failed", reason=f"evaluation: {type(exc).__name__}: {exc}")
    if record.get("status") is None:
        record["status"] = "ok"
        apply_drift_threshold(record, max_energy_drift)
    updates, step_time = record.get("updates"), record.get("step_time_s")
    if updates and step_time:
        record["updates_per_s"] = updates / step_time
    record.setdefault("reason", record.get("note", ""))
    return record


def apply_drift_threshold(record: dict, max_energy_drift) -> dict:
    """Status "drift" for a run that reached the end with max |E(t)-E(0)|/E(0) above the threshold,
    "ok" again below it (the threshold is not part of the cache key: it is applied to cached runs
    too). Failed and unstable runs are left as they are."""
    if record.get("status") not in ("ok", "drift"):
        return record
    drift = record.get("energy_drift_max", float("nan"))
    if max_energy_drift is not None and math.isfinite(drift) and drift > max_energy_drift:
        record.update(status="drift", reason=f"max energy drift {drift:.3g} exceeds "
                                             f"--max-energy-drift {max_energy_drift:g}")
    elif record["status"] == "drift":
        record.update(status="ok", reason=record.get("note", ""))
    return record


# -- launching and the campaign loop -----------------------------------------------------------------

def child_command(scene: Path, spec: RunSpec, out: Path, fixed: list, threads) -> list:
    cmd = [sys.executable, "-m", "drivers.cli", "run", str(scene), "--output-dir", str(out),
           "--no-progress", "--scheme", spec.scheme,
           "--set", f"InitialConditions:resolution={spec.resolution}"]
    for text in fixed:
        cmd += ["--set", text]
    for name, value in spec.knobs:
        cmd += ["--set", f"{name}={value}"]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    return cmd


@dataclass
class Job:
    spec: RunSpec
    key: str
    run_dir: Path
    version: dict
    digests: dict = field(default_factory=dict)
    record: dict | None = None
    proc: subprocess.Popen | None = None
    lock: object = None
    started: float = 0.0
    files: list = field(default_factory=list)


def _atomic_json(path: Path, data) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=_json_default) + "\n")
    os.replace(tmp, path)


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def _try_lock(run_dir: Path):
    """An exclusive advisory lock on run_dir/lock (None if another `sph compare` holds it)."""
    import fcntl

    run_dir.mkdir(parents=True, exist_ok=True)
    fh = open(run_dir / "lock", "w")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        return None
    return fh


def _fmt_s(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s" if m else f"{s}s"


class Campaign:
    """The runs of one `sph compare`: cache look-up, child processes, progress on stderr."""

    def __init__(self, scene: Path, scene_sha: str, specs: list, fixed: list, threads, cache_dir: Path,
                 *, jobs: int = 1, timeout: float | None = None, rerun_failed: bool = False,
                 force: bool = False, max_energy_drift: float | None = 0.05, dim: int = 3,
                 problem: str | None = None, stream=None):
        self.scene, self.scene_sha, self.specs = scene, scene_sha, specs
        self.fixed, self.threads, self.cache_dir = fixed, threads, cache_dir
        self.jobs, self.timeout = max(1, jobs), timeout
        self.rerun_failed, self.force = rerun_failed, force
        self.max_energy_drift, self.dim, self.stream = max_energy_drift, dim, stream
        self.problem = problem
        self.started = self.cached = 0
        self.t0 = time.perf_counter()

    # progress -------------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        print(f"sph compare: {text}", file=self.stream or sys.stderr, flush=True)

    def _predict(self, spec: RunSpec, done: list) -> float:
        """Wall time of a run from the finished ones of the same variant (else scheme, else any):
        their time in steps scaled as resolution^(dim + 1) (N ~ res^dim particles, steps ~ res)
        plus the smallest time outside the steps seen (start-up, ICs, snapshots)."""
        timed = [j for j in done if j.record and j.record.get("status") == "ok"
                 and math.isfinite(j.record.get("wall_time_s", math.nan))
                 and math.isfinite(j.record.get("step_time_s", math.nan))]
        if not timed:
            return math.nan
        overhead = min(max(j.record["wall_time_s"] - j.record["step_time_s"], 0.0) for j in timed)
        for pick in (lambda j: j.spec.variant == spec.variant, lambda j: j.spec.scheme == spec.scheme,
                     lambda j: True):
            ref = [j for j in timed if pick(j)]
            if ref:
                est = [j.record["step_time_s"] * (spec.resolution / j.spec.resolution) ** (self.dim + 1)
                       for j in ref]
                return overhead + float(np.median(est))
        return math.nan

    def _progress(self, done, running, pending) -> str:
        left = sum(self._predict(j.spec, done) for j in pending)
        now = time.perf_counter()
        left += sum(max(self._predict(j.spec, done) - (now - j.started), 0.0) for j in running)
        left /= self.jobs
        return (f"{len(done)}/{len(self.specs)} done ({self.cached} cached), {len(running)} running, "
                f"{len(pending)} waiting; elapsed {_fmt_s(now - self.t0)}, "
                f"~{_fmt_s(left)} left")

    # jobs -----------------------------------------------------------------------------------------
    def _job(self, spec: RunSpec) -> Job:
        digests = source_digests(spec.scheme, self.problem)
        version = code_version(spec.scheme, digests)
        key = run_key(self.scene_sha, spec, self.fixed, self.threads, version)
        return Job(spec, key, self.cache_dir / run_dir_name(spec, key), version, digests)

    def _rekey(self, job: Job) -> None:
        """Key ``job`` by the sources as they are now (the tree is shared with other developers)."""
        fresh = self._job(job.spec)
        if fresh.key != job.key:
            job.key, job.run_dir = fresh.key, fresh.run_dir
            job.version, job.digests = fresh.version, fresh.digests

    def _cached_record(self, job: Job):
        path = job.run_dir / "record.json"
        if self.force or not path.exists():
            return None
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            return None
        if self.rerun_failed and record.get("status") != "ok":
            return None
        return record

    def _launch(self, job: Job) -> None:
        out = job.run_dir / "out"
        if out.exists():                 # a run that never finished: start from scratch
            shutil.rmtree(out)
        cmd = child_command(self.scene, job.spec, out, self.fixed, self.threads)
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
        env.setdefault("MPLBACKEND", "Agg")
        stdout = open(job.run_dir / "stdout.txt", "w")
        stderr = open(job.run_dir / "stderr.txt", "w")
        job.files = [stdout, stderr]
        job.record = {"key": job.key, "scheme": job.spec.scheme, "knobs": dict(job.spec.knobs),
                      "set": list(self.fixed), "resolution": job.spec.resolution,
                      "threads": self.threads, "command": cmd, "code_version": job.version,
                      "scene": str(self.scene), "scene_sha256": self.scene_sha,
                      "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        job.started = time.perf_counter()
        job.proc = subprocess.Popen(cmd, stdout=stdout, stderr=stderr, stdin=subprocess.DEVNULL,
                                    env=env, start_new_session=True)
        self.started += 1
        self.say(f"start {job.spec.label} (pid {job.proc.pid})")

    def _reap(self, job: Job, block: bool = False):
        """(returncode, rusage) of a finished child, or None while it runs."""
        pid, status, usage = os.wait4(job.proc.pid, 0 if block else os.WNOHANG)
        if pid == 0:
            return None
        job.proc.returncode = os.waitstatus_to_exitcode(status)
        return job.proc.returncode, usage

    def _kill(self, job: Job) -> None:
        try:
            os.killpg(job.proc.pid, signal.SIGKILL)       # the child's own session (its OpenMP etc.)
        except ProcessLookupError:
            pass

    def _finish(self, job: Job, rc: int, usage, timed_out: bool) -> None:
        wall = time.perf_counter() - job.started
        for fh in job.files:
            fh.close()
        rec = job.record
        rec.update(returncode=rc, wall_time_s=wall, cpu_time_s=usage.ru_utime + usage.ru_stime,
                   user_time_s=usage.ru_utime, system_time_s=usage.ru_stime,
                   peak_rss_mb=usage.ru_maxrss / 1024.0, run_dir=str(job.run_dir))
        if timed_out:
            rec.update(status="failed", reason=f"timeout: killed after {self.timeout:g} s")
        assess(rec, job.run_dir, self.max_energy_drift)
        after = source_digests(job.spec.scheme, self.problem)
        cacheable = not timed_out and rc >= 0
        if after != job.digests:
            cacheable = False
            changed = sorted(Path(p).name for p in set(after) | set(job.digests)
                             if after.get(p) != job.digests.get(p))
            rec["note"] = (f"not cached: {', '.join(changed[:3])}{' ...' if len(changed) > 3 else ''} "
                           f"changed while it ran")
            rec["reason"] = rec["reason"] or rec["note"]
        rec["cached"] = False
        if cacheable:
            _atomic_json(job.run_dir / "record.json", rec)
        job.lock.close()
        self.say(f"done  {job.spec.label}: {rec['status']}"
                 + (f" ({rec['reason']})" if rec.get("status") != "ok" and rec.get("reason") else "")
                 + f", {wall:.1f} s wall, {rec['cpu_time_s']:.1f} s CPU, {rec['peak_rss_mb']:.0f} MB")

    def run(self) -> list:
        """Run (or reuse) every combination; returns the records in the order of ``specs``."""
        jobs = [self._job(s) for s in self.specs]
        done, pending, running = [], [], []
        for job in jobs:
            record = self._cached_record(job)
            if record is not None:
                record["cached"] = True
                job.record = record
                done.append(job)
                self.cached += 1
            else:
                pending.append(job)
        self.say(f"{len(jobs)} runs: {self.cached} from the cache, {len(pending)} to run "
                 f"(cache {self.cache_dir})")
        last_beat = time.perf_counter()
        try:
            while pending or running:
                blocked = 0
                for job in list(pending):
                    if len(running) >= self.jobs:
                        break
                    self._rekey(job)                 # the code may have changed since the start
                    job.lock = _try_lock(job.run_dir)
                    if job.lock is None:             # another `sph compare` is running it
                        blocked += 1
                        continue
                    record = self._cached_record(job)
                    if record is not None:           # ... and has just finished it
                        job.lock.close()
                        record["cached"] = True
                        job.record = record
                        self.cached += 1
                        pending.remove(job)
                        done.append(job)
                        continue
                    pending.remove(job)
                    self._launch(job)
                    running.append(job)
                for job in list(running):
                    timed_out = False
                    result = self._reap(job)
                    if result is None and self.timeout and time.perf_counter() - job.started > self.timeout:
                        self._kill(job)
                        result, timed_out = self._reap(job, block=True), True
                    if result is not None:
                        self._finish(job, *result, timed_out)
                        running.remove(job)
                        done.append(job)
                        self.say(self._progress(done, running, pending))
                if time.perf_counter() - last_beat > HEARTBEAT_S and (running or blocked):
                    last_beat = time.perf_counter()
                    names = ", ".join(f"{j.spec.label} ({_fmt_s(last_beat - j.started)})" for j in running)
                    self.say(self._progress(done, running, pending)
                             + (f"; running {names}" if names else "")
                             + (f"; {blocked} held by another sph compare" if blocked else ""))
                if running or pending:
                    time.sleep(POLL_S)
        except BaseException:
            for job in running:
                self._kill(job)
                self._reap(job, block=True)
                for fh in job.files:
                    fh.close()
            raise
        return [j.record for j in jobs]


# -- outputs -----------------------------------------------------------------------------------------

def primary_metrics(problem, records: list, requested=None) -> list:
    found = []
    for r in records:
        for k in r.get("metrics", {}):
            if k not in found:
                found.append(k)
    if requested:
        return [m for m in requested if m in found] or list(requested)
    declared = getattr(problem, "PRIMARY_METRICS", None) if problem is not None else None
    if declared:
        return [m for m in declared if m in found]
    return [k for k in found if k.startswith("L1_") and k.count("_") == 1]


def rows_of(records: list, knob_names: list, metric_names: list) -> list:
    rows = []
    for r in records:
        row = {c: r.get(c, "") for c in BASE_COLUMNS}
        row["knobs"] = knobs_text(r.get("knobs", {}).items())
        row["cached"] = bool(r.get("cached"))
        row["code"] = _code(r)
        for k in knob_names:
            row[k] = r.get("knobs", {}).get(k, "")
        for m in metric_names:
            row[m] = r.get("metrics", {}).get(m, "")
        rows.append(row)
    return rows


def _code(record: dict) -> str:
    """Short code version of a run: 8 hex digits of its core hash + 8 of its scheme's."""
    v = record.get("code_version", {})
    return f"{v.get('core', v.get('sources', ''))[:8]}+{v.get('scheme', '')[:8]}"


def write_csv(path: Path, rows: list, columns: list) -> None:
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})


def _cell(value, fmt: str = ".3g") -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else format(value, fmt)
    return str(value).replace("|", "\\|")


def fit_slope(x, y):
    """Least-squares slope of log y against log x over the finite positive points (None if < 2)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2 or len(np.unique(x[ok])) < 2:
        return None
    slope, intercept = np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)
    return float(slope), float(intercept)


def variants_of(records: list) -> dict:
    """Variant label -> its records sorted by resolution."""
    out = {}
    for r in records:
        label = r["scheme"] + (" " + knobs_text(r["knobs"].items()) if r.get("knobs") else "")
        out.setdefault(label, []).append(r)
    return {k: sorted(v, key=lambda r: r["resolution"]) for k, v in out.items()}


def _ok(r: dict, metric: str, status=("ok",)) -> bool:
    v = r.get("metrics", {}).get(metric)
    return r.get("status") in status and v is not None and math.isfinite(v) and v > 0


def _mark_unstable(ax, runs: list, metric: str, x_key: str, color: str) -> bool:
    """Crosses at the runs that reached the end but are unstable or drifted (kept out of lines, fits
    and the front); True if any was drawn."""
    bad = [r for r in runs if _ok(r, metric, ENDED_BADLY)]
    for r in bad:
        ax.plot(r[x_key], r["metrics"][metric], "x", color=color, ms=7, mew=1.5)
    return bool(bad)


def _legend(ax, crosses: bool) -> None:
    if crosses:
        ax.plot([], [], "x", color="grey", ms=7, mew=1.5, label="unstable or drift (see the table)")
    ax.legend(fontsize=6)


def slopes(records: list, metrics: list) -> dict:
    out = {}
    for label, runs in variants_of(records).items():
        for m in metrics:
            good = [r for r in runs if _ok(r, m)]
            fit = fit_slope([r["resolution"] for r in good], [r["metrics"][m] for r in good])
            out.setdefault(label, {})[m] = None if fit is None else fit[0]
    return out


def write_markdown(path: Path, meta: dict, records: list, knob_names: list, metrics: list,
                   slope_table: dict, plots: list) -> None:
    lines = [f"# sph compare: {meta['scene']}", "",
             f"Command: `{meta['command']}`", "",
             f"Problem {meta['problem']} ({meta['dim']}D), end time {meta['time_end']:g}; "
             f"code {meta['git'][:12]}; {meta['campaign']['runs']} runs "
             f"({meta['campaign']['cached']} from the cache, {meta['campaign']['started']} started). "
             "Wall time: the child process (start-up, ICs, steps, snapshots); updates/s: "
             "particle-updates per second of step time; max |dE|/E: largest drift of E_kin + E_int "
             "over the run; max |dp|/p: largest drift of the total momentum in units of "
             "sqrt(2 M E_kin,max). Timings on a shared machine are noisy.", ""]
    cores = sorted({_code(r).split("+")[0] for r in records})
    per_scheme = {}
    for r in records:
        per_scheme.setdefault(r["scheme"], set()).add(_code(r).split("+")[1])
    moved = sorted(name for name, v in per_scheme.items() if len(v) > 1)
    mixed = len(cores) > 1 or bool(moved)
    if mixed:
        lines += [f"The tree changed between these runs: {len(cores)} version(s) of the core"
                  + (f", several of scheme(s) {', '.join(moved)}" if moved else "")
                  + " (column `code`: core hash + scheme hash).", ""]
    head = ["scheme", *knob_names, "res", "N", "status", "steps", "updates", "wall [s]", "CPU [s]",
            "peak RSS [MB]", "updates/s", "max \\|dE\\|/E", "max \\|dp\\|/p", *metrics,
            *(["code"] if mixed else []), "reason"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in records:
        cells = [r["scheme"], *[r.get("knobs", {}).get(k, "") for k in knob_names], r["resolution"],
                 r.get("n_particles", ""), r.get("status", ""), r.get("steps", ""), r.get("updates", ""),
                 _cell(r.get("wall_time_s"), ".1f"), _cell(r.get("cpu_time_s"), ".1f"),
                 _cell(r.get("peak_rss_mb"), ".0f"), _cell(r.get("updates_per_s")),
                 _cell(r.get("energy_drift_max"), ".1e"), _cell(r.get("momentum_drift"), ".1e"),
                 *[_cell(r.get("metrics", {}).get(m, ""), ".4g") for m in metrics],
                 *([_code(r)] if mixed else []), _cell(r.get("reason", ""))]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    if slope_table and metrics:
        lines += ["", "Convergence: least-squares slope of log(error) against log(resolution) "
                      "(over the runs that finished; 2 points give the exact two-point slope):", "",
                  "| variant | " + " | ".join(metrics) + " |", "|---|" + "---|" * len(metrics)]
        for label, row in slope_table.items():
            if all(v is None for v in row.values()):
                continue
            lines.append(f"| {label} | " + " | ".join("" if row.get(m) is None else f"{row[m]:.2f}"
                                                     for m in metrics) + " |")
    if plots:
        lines += ["", "Plots: " + ", ".join(f"`{Path(p).name}`" for p in plots)]
    path.write_text("\n".join(lines) + "\n")


# -- plots -------------------------------------------------------------------------------------------

def _figure(n_panels: int, width: float = 4.2, height: float = 3.4):
    from matplotlib.figure import Figure

    cols = 2 if n_panels == 4 else min(n_panels, 3)
    rows = math.ceil(n_panels / cols)
    fig = Figure(figsize=(width * cols, height * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    return fig, axes[:n_panels]


def _log_axes(ax, xlabel: str, ylabel: str) -> None:
    """Log-log axes with plain-number tick labels (also on the minor ticks of a short range)."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    ax.set(xscale="log", yscale="log", xlabel=xlabel, ylabel=ylabel)
    plain = FuncFormatter(lambda v, _: f"{v:.3g}")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(plain)
        lo, hi = sorted(axis.get_view_interval())
        axis.set_minor_formatter(plain if lo > 0 and hi / lo < 10 else NullFormatter())
    ax.grid(True, which="both", alpha=0.3)


def pareto_mask(t, e) -> np.ndarray:
    """True for the runs no other run beats in both wall time and error."""
    t, e = np.asarray(t, float), np.asarray(e, float)
    keep = np.ones(len(t), bool)
    for i in range(len(t)):
        keep[i] = not np.any((t <= t[i]) & (e <= e[i]) & ((t < t[i]) | (e < e[i])))
    return keep


def plot_pareto(path: Path, records: list, metrics: list, title: str) -> None:
    fig, axes = _figure(len(metrics))
    for ax, m in zip(axes, metrics):
        pts, crosses = [], False
        for i, (label, runs) in enumerate(variants_of(records).items()):
            crosses |= _mark_unstable(ax, runs, m, "wall_time_s", f"C{i % 10}")
            good = [r for r in runs if _ok(r, m)]
            if not good:
                continue
            good.sort(key=lambda r: r["wall_time_s"])
            t = [r["wall_time_s"] for r in good]
            e = [r["metrics"][m] for r in good]
            ax.plot(t, e, "o-", color=f"C{i % 10}", ms=4, label=label)
            for r in good:
                ax.annotate(str(r["resolution"]), (r["wall_time_s"], r["metrics"][m]), fontsize=6,
                            textcoords="offset points", xytext=(3, 3))
            pts += list(zip(t, e))
        if pts:
            t, e = np.array(pts).T
            front = pareto_mask(t, e)
            ax.plot(t[front], e[front], "o", ms=9, mfc="none", mec="k", mew=0.8,
                    label="Pareto front")
        _log_axes(ax, "wall time [s]", m)
        if ax is axes[0]:
            _legend(ax, crosses)
    fig.suptitle(f"{title}: error against wall time (labels: resolution)")
    fig.savefig(path, dpi=90)


def plot_convergence(path: Path, records: list, metrics: list, title: str) -> None:
    fig, axes = _figure(len(metrics))
    for ax, m in zip(axes, metrics):
        crosses = False
        for i, (label, runs) in enumerate(variants_of(records).items()):
            crosses |= _mark_unstable(ax, runs, m, "resolution", f"C{i % 10}")
            good = [r for r in runs if _ok(r, m)]
            if not good:
                continue
            res = np.array([r["resolution"] for r in good], float)
            err = np.array([r["metrics"][m] for r in good])
            fit = fit_slope(res, err)
            text = label if fit is None else f"{label}: slope {fit[0]:.2f}"
            ax.plot(res, err, "o", color=f"C{i % 10}", ms=4, label=text)
            if fit is not None:
                line = np.geomspace(res.min(), res.max(), 20)
                ax.plot(line, np.exp(fit[1]) * line ** fit[0], "--", color=f"C{i % 10}", lw=1)
        _log_axes(ax, "resolution", m)
        _legend(ax, crosses)
    fig.suptitle(f"{title}: error against resolution (dashed: log-log least squares)")
    fig.savefig(path, dpi=90)


def _sod_profiles(problem, fields, t, gamma, dim):
    lo, hi = problem.VALID_RANGE
    line = np.linspace(lo, hi, 2000)
    exact = problem.exact_solution(line, t, gamma, rho_R=problem.right_density(dim))
    return dict(coordinate="$x$", range=(lo, hi), x=fields["x"][:, 0], line=line, exact=exact,
                measured=dict(rho=fields["rho"], P=fields["P"], v=fields["v"][:, 0], u=fields["u"]),
                labels=dict(rho=r"density $\rho$", P="pressure $P$", v="velocity $v_x$",
                            u="internal energy $u$"))


def _sedov_profiles(problem, fields, t, gamma, dim):
    dx = fields["x"][:, :dim] - problem.CENTRE
    r = np.linalg.norm(dx, axis=1)
    v_r = np.sum(dx * fields["v"][:, :dim], axis=1) / np.where(r > 0, r, 1.0)
    line = np.linspace(1e-4, problem.CENTRE, 2000)
    exact = problem.exact_solution(line, t, dim, gamma)
    u_floor = problem.P0 / ((gamma - 1.0) * problem.RHO0) / 3.0    # as sedov_blast.plot: u diverges
    u_top = 30.0 * problem.exact_solution([0.1 * problem.shock_radius(t, dim, gamma)], t, dim, gamma)["u"][0]
    return dict(coordinate="$r$", range=(0.0, problem.CENTRE), x=r, line=line, exact=exact,
                log={"u"}, ylim={"u": (u_floor, u_top)},
                measured=dict(rho=fields["rho"], P=fields["P"], v=v_r, u=fields["u"]),
                labels=dict(rho=r"density $\rho$", P="pressure $P$", v="radial velocity $v_r$",
                            u="internal energy $u$"))


#: Profile data for problems whose module has no ``profiles`` function (yet).
_PROFILE_ADAPTERS = {"sod_shock": _sod_profiles, "sedov_blast": _sedov_profiles}


def profile_data(problem, fields, t, gamma, dim, params):
    """The problem's profile data: ``problem.profiles(fields, t, gamma, dim=..., **params)`` if the
    module has it, else an adapter of :data:`_PROFILE_ADAPTERS`, else None. A dict of
    coordinate (axis label), range (lo, hi), x (per-particle coordinate), measured {q: per-particle
    values}, line (coordinates of the exact curve), exact {q: values on line}, labels {q: axis
    label}, and optionally log (quantities drawn on a log scale) and ylim {q: (lo, hi)}."""
    hook = getattr(problem, "profiles", None)
    if hook is not None:
        return hook(fields, t, gamma, dim=dim, **params)
    adapter = _PROFILE_ADAPTERS.get(problem.NAME)
    return adapter(problem, fields, t, gamma, dim) if adapter else None


def _binned(x, y, lo, hi, bins):
    edges = np.linspace(lo, hi, bins + 1)
    idx = np.digitize(x, edges) - 1
    ok = (idx >= 0) & (idx < bins) & np.isfinite(y)
    count = np.bincount(idx[ok], minlength=bins)
    total = np.bincount(idx[ok], y[ok], minlength=bins)
    centre = 0.5 * (edges[1:] + edges[:-1])
    has = count > 0
    return centre[has], total[has] / count[has]


def plot_profiles(path: Path, records: list, resolution: int, title: str) -> bool:
    """Profiles of every variant's run at ``resolution`` that reached the end (ok, or unstable or
    drift, labelled so) over the exact solution: in 1D the particles themselves (sorted), in 2D/3D
    the mean in bins of the coordinate 2/3 of the median smoothing length wide. False if no
    profile data exists for the problem."""
    chosen = [r for r in records if r["resolution"] == resolution and r.get("metrics")
              and r.get("status") in ("ok", *ENDED_BADLY) and r.get("snapshot")
              and Path(r["snapshot"]).exists() and r.get("problem")]
    if not chosen:
        return False
    panels, exact_drawn = None, False
    fig = axes = None
    for i, r in enumerate(chosen):
        snap = read_snapshot(r["snapshot"])
        problem = get_problem(snap["parameters"]["InitialConditions:generator"])
        fields = snapshot_fields(snap)
        t = float(_scalar(snap["header"]["Time"]))
        dim = int(_scalar(snap["hydro_scheme"]["Dimension"]))
        gamma = float(_scalar(snap["hydro_scheme"]["Adiabatic index"]))
        prof = profile_data(problem, fields, t, gamma, dim, problem_params(problem, snap["parameters"]))
        if prof is None:
            return False
        if panels is None:
            panels = list(prof["labels"])
            fig, axes = _figure(len(panels), 4.6, 3.4)
        lo, hi = prof["range"]
        label = r["scheme"] + (" " + knobs_text(r["knobs"].items()) if r.get("knobs") else "")
        if r["status"] != "ok":
            label += f" ({r['status']})"
        for ax, q in zip(axes, panels):
            x, y = np.asarray(prof["x"]), np.asarray(prof["measured"][q])
            if dim == 1:
                order = np.argsort(x)
                xs, ys = x[order], y[order]
            else:
                width = np.median(fields["h"]) / 1.5          # bins of ~ the resolution length
                bins = int(np.clip((hi - lo) / width, 20, 200))
                xs, ys = _binned(x, y, lo, hi, bins)
            ax.plot(xs, ys, "-", color=f"C{i % 10}", lw=1, label=label)
            if not exact_drawn:
                ax.plot(prof["line"], prof["exact"][q], "-", color="k", lw=0.8, alpha=0.7,
                        label="exact", zorder=0)
            ax.set(xlim=(lo, hi), xlabel=prof["coordinate"], ylabel=prof["labels"][q])
            if q in prof.get("log", ()):
                ax.set_yscale("log")
            if q in prof.get("ylim", {}):
                ax.set_ylim(*prof["ylim"][q])
        exact_drawn = True
    axes[0].legend(fontsize=6)
    how = "particles" if dim == 1 else "bin means"
    fig.suptitle(f"{title}: profiles at resolution {resolution}, t = {t:.3g} ({how})")
    fig.savefig(path, dpi=90)
    return True


def plot_each(folder: Path, records: list, resolution: int) -> list:
    """The problem's own plot of every finished run at ``resolution`` (no profile data)."""
    folder.mkdir(exist_ok=True)
    written = []
    for r in records:
        if (r["resolution"] != resolution or r.get("status") != "ok" or not r.get("problem")
                or not Path(r.get("snapshot", "")).is_file()):
            continue
        snap = read_snapshot(r["snapshot"])
        problem = get_problem(snap["parameters"]["InitialConditions:generator"])
        out = folder / (Path(r["run_dir"]).name + ".png")
        problem.plot(snapshot_fields(snap), float(_scalar(snap["header"]["Time"])), out,
                     float(_scalar(snap["hydro_scheme"]["Adiabatic index"])),
                     dim=int(_scalar(snap["hydro_scheme"]["Dimension"])), title=r["scheme"])
        written.append(out)
    return written


# -- the command -------------------------------------------------------------------------------------

def command_line(args) -> str:
    """The `sph compare` command line of ``args`` (for the reports)."""
    parts = ["sph", "compare", str(args.scene)]
    if args.schemes:
        parts += ["--schemes", args.schemes]
    if args.resolutions:
        parts += ["--resolutions", args.resolutions]
    for text in args.vary:
        parts += ["--vary", text]
    for text in args.overrides:
        parts += ["--set", text]
    for flag in ("threads", "jobs", "timeout", "metrics", "profile_resolution", "cache_dir"):
        value = getattr(args, flag)
        if value is not None and not (flag == "jobs" and value == 1):
            parts += [f"--{flag.replace('_', '-')}", str(value)]
    parts += ["--output-dir", str(args.output_dir)]
    return " ".join(parts)


def _base_scene(path: Path, fixed: list, schemes: list):
    """The scene with the fixed overrides, validated for the first scheme that accepts them (an
    override of one scheme's parameter fails only that scheme's runs; one no scheme accepts, or a
    broken scene, stops here before anything runs)."""
    known = [s for s in schemes if s in registry()] or [None]
    first_error = None
    for name in known:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConfigWarning)
                return load(str(path), fixed, name)
        except ConfigError as exc:
            first_error = first_error or exc
    raise first_error


def compare_command(args) -> int:
    scene_path = Path(args.scene).resolve()
    if not scene_path.is_file():
        raise FileNotFoundError(f"scene {args.scene} not found")
    schemes = parse_list(args.schemes, "schemes") if args.schemes else sorted(registry())
    fixed = list(args.overrides)
    varies = parse_vary(args.vary)
    scene = _base_scene(scene_path, fixed, schemes)
    ic = scene.sections["InitialConditions"]
    problem = get_problem(ic["generator"]) if ic.get("generator") else None
    if args.resolutions:
        resolutions = parse_list(args.resolutions, "resolutions", int)
    elif "resolution" in ic:
        resolutions = [ic["resolution"]]
    else:
        raise CompareError("--resolutions: the scene has no InitialConditions:resolution to default to")
    dim = int(ic.get("dimension", 3))
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    cache = Path(args.cache_dir) if args.cache_dir else out / "runs"
    specs = combinations(schemes, varies, resolutions)
    scene_sha = scene_digest(scene_path, scene)
    threads = args.threads
    campaign = Campaign(scene_path, scene_sha, specs, fixed, threads, cache, jobs=args.jobs,
                        timeout=args.timeout, rerun_failed=args.rerun_failed, force=args.force,
                        max_energy_drift=args.max_energy_drift, dim=dim,
                        problem=problem.NAME if problem else None)
    t0 = time.perf_counter()
    records = [apply_drift_threshold(r, args.max_energy_drift) for r in campaign.run()]
    campaign_wall = time.perf_counter() - t0

    knob_names = [n for n, _ in varies]
    requested = parse_list(args.metrics, "metrics") if args.metrics else None
    metrics = primary_metrics(problem, records, requested)
    every_metric = []
    for r in records:
        every_metric += [k for k in r.get("metrics", {}) if k not in every_metric]
    title = scene_path.stem
    plots = []
    finished = [r for r in records if r.get("status") in ("ok", *ENDED_BADLY) and r.get("metrics")]
    try:                  # a plot that cannot be drawn must not cost the tables
        if finished and metrics:
            plot_pareto(out / "compare_pareto.png", records, metrics, title)
            plot_convergence(out / "compare_convergence.png", records, metrics, title)
            plots += [out / "compare_pareto.png", out / "compare_convergence.png"]
        if finished:
            res = args.profile_resolution or max(r["resolution"] for r in finished)
            prof = out / f"compare_profiles_r{res}.png"
            if plot_profiles(prof, records, res, title):
                plots.append(prof)
            else:
                plots += plot_each(out / f"compare_profiles_r{res}", records, res)
    except Exception as exc:  # noqa: BLE001
        campaign.say(f"warning: plotting stopped: {type(exc).__name__}: {exc}")

    slope_table = slopes(records, metrics)
    campaign_info = {"runs": len(records), "started": campaign.started, "cached": campaign.cached,
                     "ok": sum(r.get("status") == "ok" for r in records),
                     "failed": sum(r.get("status") == "failed" for r in records),
                     "unstable": sum(r.get("status") == "unstable" for r in records),
                     "drift": sum(r.get("status") == "drift" for r in records),
                     "wall_time_s": campaign_wall}
    meta = {"scene": str(args.scene), "problem": problem.NAME if problem else None, "dim": dim,
            "time_end": scene.sections["TimeIntegration"]["time_end"], "git": git_head(),
            "command": command_line(args), "campaign": campaign_info}
    columns = list(BASE_COLUMNS[:2]) + knob_names + list(BASE_COLUMNS[2:]) + every_metric
    write_csv(out / "compare.csv", rows_of(records, knob_names, every_metric), columns)
    _atomic_json(out / "compare.json", {**meta, "schemes": schemes, "resolutions": resolutions,
                                        "vary": dict(varies), "set": fixed, "threads": threads,
                                        "metrics": metrics, "all_metrics": every_metric,
                                        "slopes": slope_table, "plots": [str(p) for p in plots],
                                        "runs": records})
    write_markdown(out / "compare.md", meta, records, knob_names, metrics, slope_table, plots)
    bad = campaign_info["failed"] + campaign_info["unstable"] + campaign_info["drift"]
    campaign.say(f"finished in {_fmt_s(campaign_wall)}: {campaign_info['ok']} ok, "
                 f"{campaign_info['failed']} failed, {campaign_info['unstable']} unstable, "
                 f"{campaign_info['drift']} drift "
                 f"({campaign.started} run, {campaign.cached} from the cache); wrote "
                 f"{out / 'compare.md'}, compare.csv, compare.json"
                 + (f" and {len(plots)} plot(s)" if plots else ""))
    if bad:
        campaign.say(f"{bad} run(s) did not finish cleanly: see the reason column of compare.md")
    print((out / "compare.md").read_text())
    return 0
