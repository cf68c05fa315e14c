"""`mpiexec -n N sph run`: the MPI decomposition reproduces the serial run bit for bit.

"Round-off" here is zero: the loops of every rank visit each particle's neighbours in the serial
(key, id) order over own and halo particles, so every floating-point sum is the serial one. The
tests therefore compare every snapshot field, particle by particle (matched by id), for exact
equality, and the particle order of the gathered snapshot too. They run 2 and 4 ranks on the two
cores of the CI machine (oversubscribed), with individual time-steps, the time-step limiter and the
debug check that no particle is lost or duplicated by a migration (--check-ids).
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from sphcore.ic_file import write_ic_file
from sphcore.problems import sedov_blast

pytestmark = pytest.mark.mpi

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
SCHEMES = ("traditional", "sphenix", "anarchy-pe")


def sph(args, ranks=None, timeout=600):
    """Run `sph ARGS` (under `mpiexec -n ranks` when given) with one OpenMP thread."""
    cmd = [str(BIN / "sph"), *args, "--no-progress", "--threads", "1"]
    if ranks:
        assert (BIN / "mpiexec").exists(), "mpiexec missing: install the package with the [mpi] extra"
        cmd = [str(BIN / "mpiexec"), "-n", str(ranks), *cmd]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


def read(path):
    with h5py.File(path, "r") as f:
        gas = f["PartType0"]
        return {name: gas[name][...] for name in gas}, float(f["Header"].attrs["Time"][0])


def assert_identical(serial, parallel):
    (a, ta), (b, tb) = read(serial), read(parallel)
    assert ta == tb
    assert sorted(a) == sorted(b)
    assert np.array_equal(a["ParticleIDs"], b["ParticleIDs"]), "gathered snapshot not in serial order"
    for name in a:
        assert np.array_equal(a[name], b[name]), f"{name} differs from the serial run"


def run_pair(tmp_path, config, scheme, ranks, snapshot, *sets, mpi_args=()):
    overrides = [x for s in sets for x in ("--set", s)]
    serial = tmp_path / f"{scheme}_serial"
    if not (serial / snapshot).exists():
        done = sph(["run", f"configs/{config}", "--scheme", scheme, "--output-dir", str(serial), *overrides])
        assert done.returncode == 0, done.stderr
    out = tmp_path / f"{scheme}_{ranks}"
    done = sph(["run", f"configs/{config}", "--scheme", scheme, "--output-dir", str(out), "--check-ids",
                "--summary-json", str(out / "summary.json"), *mpi_args, *overrides], ranks=ranks)
    assert done.returncode == 0, done.stderr
    assert_identical(serial / snapshot, out / snapshot)
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("ranks", [2, 4])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_sedov_3d_matches_serial(tmp_path_factory, scheme, ranks):
    """3D Sedov blast, individual time-steps: bins spread over several levels, the limiter wakes
    particles ahead of the shock, particles migrate between ranks at re-sorts."""
    tmp = tmp_path_factory.mktemp(f"sedov_{scheme}_{ranks}")
    summary = run_pair(tmp, "sedov_3d.yml", scheme, ranks, "sedov_0005.hdf5",
                       "InitialConditions:resolution=16")
    assert summary["ranks"] == ranks
    assert all(r["particles"] > 0 for r in summary["rank_timers"])
    assert sum(r["halo_particles"] for r in summary["rank_timers"]) > 0
    # the first partition, made before any time-step, is redone once the bins are known
    assert all(r["repartitions"] >= 2 for r in summary["rank_timers"])


@pytest.mark.parametrize("ranks", [2, 4])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_sod_3d_matches_serial(tmp_path_factory, scheme, ranks):
    """3D Sod shock tube: the gas streams across rank boundaries, so particles migrate."""
    tmp = tmp_path_factory.mktemp(f"sod_{scheme}_{ranks}")
    summary = run_pair(tmp, "sod_shock_3d.yml", scheme, ranks, "sodShock_0001.hdf5",
                       "InitialConditions:resolution=16", "TimeIntegration:time_end=0.1",
                       "Snapshots:delta_time=0.1")
    assert sum(r["migrated"] for r in summary["rank_timers"]) > 0


@pytest.mark.parametrize("config, snapshot, sets", [
    ("sod_shock_1d.yml", "sodShock_0001.hdf5", ("InitialConditions:resolution=200",)),
    ("gresho_2d.yml", "gresho_0001.hdf5", ("InitialConditions:resolution=24", "TimeIntegration:time_end=0.1",
                                           "Snapshots:delta_time=0.1")),
])
def test_1d_and_2d_match_serial(tmp_path, config, snapshot, sets):
    """The decomposition in one and two dimensions (keys and halos over fewer axes): a 1D shock
    tube and the 2D Gresho vortex on 2 ranks give the serial snapshot bit for bit."""
    run_pair(tmp_path, config, "traditional", 2, snapshot, *sets)


def test_a_view_too_thin_is_widened_and_the_step_redone(tmp_path):
    """--halo-margin 1 leaves no room for h to grow: after a density loop whose h iteration
    outgrew the view, every rank restores its active particles, rebuilds its view with twice the
    margin and redoes the step. The result is still the serial one."""
    summary = run_pair(tmp_path, "sedov_3d.yml", "traditional", 2, "sedov_0002.hdf5",
                       "InitialConditions:resolution=16", "TimeIntegration:time_end=0.02",
                       mpi_args=("--halo-margin", "1"))
    assert sum(r["halo_retries"] for r in summary["rank_timers"]) > 0


def test_halo_margin_below_one_is_refused(tmp_path):
    done = sph(["run", "configs/sedov_3d.yml", "--output-dir", str(tmp_path), "--halo-margin", "0.8"], ranks=2)
    assert done.returncode == 2
    assert done.stderr.count("option --halo-margin = 0.8: expected a finite number >= 1") == 1
    assert not list(tmp_path.glob("*.hdf5"))


def test_feedback_and_limiter_match_serial(tmp_path):
    """A thermal feedback event (targets chosen across ranks by distance) whose heated particles
    wake their neighbours through the limiter on other ranks."""
    summary = run_pair(tmp_path, "feedback_event_3d.yml", "sphenix", 2, "feedback_0002.hdf5",
                       "InitialConditions:resolution=10", "TimeIntegration:time_end=2e-5")
    assert summary["limited"] > 0


@pytest.mark.parametrize("entropy", [False, True])
def test_ic_file_read_in_slices(tmp_path, entropy):
    """A SWIFT IC file: each rank reads only its slice; the run matches the serial one. With
    Flag_Entropy_ICs = 1 too (the values are entropies, converted after the first density loop)."""
    ics = sedov_blast.generate(3, resolution=12)
    write_ic_file(tmp_path / "sedov.hdf5", ics)
    if entropy:
        with h5py.File(tmp_path / "sedov.hdf5", "r+") as f:
            f["Header"].attrs["Flag_Entropy_ICs"] = np.array([1, 0, 0, 0, 0, 0], np.uint32)
    scene = (ROOT / "configs/sedov_3d.yml").read_text().replace("generator:  sedov_blast",
                                                                   "file_name: sedov.hdf5\n  # generator: none")
    lines = [line for line in scene.splitlines() if not line.strip().startswith(("resolution:", "layout:",
                                                                                 "dimension:"))]
    (tmp_path / "scene.yml").write_text("\n".join(lines) + "\n")
    outs = []
    for ranks in (None, 2):
        out = tmp_path / f"out_{ranks}"
        done = sph(["run", str(tmp_path / "scene.yml"), "--output-dir", str(out),
                    "--set", "TimeIntegration:time_end=0.01"], ranks=ranks)
        assert done.returncode == 0, done.stderr
        outs.append(out / "sedov_0001.hdf5")
    assert_identical(*outs)


def test_rank_failure_stops_every_rank_with_its_message(tmp_path):
    """dt_min above the blast centre's time-step fails on the rank that owns the centre only: the
    run stops (no hang) with that rank's message."""
    done = sph(["run", "configs/sedov_3d.yml", "--output-dir", str(tmp_path),
                "--set", "InitialConditions:resolution=12", "--set", "TimeIntegration:dt_min=9e-3"],
               ranks=2, timeout=120)
    assert done.returncode != 0
    assert "error on rank" in done.stderr and "dt_min" in done.stderr
    assert "Traceback" not in done.stderr


def test_bad_ics_reported_once(tmp_path):
    """A NaN mass in one rank's slice of an IC file: every rank stops, the message is printed once."""
    write_ic_file(tmp_path / "bad.hdf5", sedov_blast.generate(3, resolution=12))
    with h5py.File(tmp_path / "bad.hdf5", "r+") as f:
        f["PartType0/Masses"][3] = np.nan
    scene = (ROOT / "configs/sedov_3d.yml").read_text().replace("generator:  sedov_blast", "file_name: bad.hdf5")
    lines = [line for line in scene.splitlines() if not line.strip().startswith(("resolution:", "layout:",
                                                                                 "dimension:"))]
    (tmp_path / "scene.yml").write_text("\n".join(lines) + "\n")
    done = sph(["run", str(tmp_path / "scene.yml"), "--output-dir", str(tmp_path / "out")], ranks=2, timeout=120)
    assert done.returncode != 0
    assert done.stderr.count("'m' is NaN") == 1, done.stderr
    assert not (tmp_path / "out" / "sedov_0000.hdf5").exists()


def test_ctrl_c_stops_every_rank_cleanly(tmp_path):
    """SIGINT to mpiexec (Ctrl-C): every rank finishes the same step and the run exits with 130."""
    import signal
    import time

    cmd = [str(BIN / "mpiexec"), "-n", "2", str(BIN / "sph"), "run", "configs/sedov_3d.yml", "--no-progress",
           "--threads", "1", "--output-dir", str(tmp_path), "--set", "InitialConditions:resolution=32",
           "--set", "TimeIntegration:time_end=1.0"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})
    stats = tmp_path / "statistics.txt"
    deadline = time.monotonic() + 120
    def steps_logged():
        return sum(1 for line in stats.read_text().splitlines() if not line.startswith("#")) if stats.exists() else 0

    while time.monotonic() < deadline and steps_logged() < 3:       # well into the run
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "stopped (SIGINT)" in out


PARTITION_SCRIPT = """
import json, sys
import numpy as np
from mpi4py import MPI
from drivers.mpi_domain import STEP_COST, MPIDomain
comm = MPI.COMM_WORLD
# 1000 particles along the curve: the first 100 on the shortest step (bin 1), the rest on bin 4;
# every other particle lives on each rank (the partition needs no order among ranks)
keys = (np.arange(1000, dtype=np.uint64) << np.uint64(50))[comm.rank::2]
bins = np.where(np.arange(1000) < 100, 1, 4)[comm.rank::2]
split = MPIDomain(comm)._partition(keys, bins)
if comm.rank == 0:
    print(json.dumps({"split": int(split[0]), "step_cost": STEP_COST}))
"""


def test_partition_minimises_the_cycle_of_steps(tmp_path):
    """100 particles on bin 1 and 900 on bin 4, on 2 ranks: a cycle of 8 shortest steps has 7 with
    only the 100 active and one with all 1000. Balancing the expected updates (2^-bin) would cut
    after about 200 particles: one rank does all the frequent steps and most of the big one. The
    cheapest cycle (the step-weighted busiest rank, checked here against every cut) halves the
    particles instead: the frequent steps cannot get shorter than 100 once one rank has all their
    particles, but the big step halves (the cycle is 21% shorter)."""
    script = tmp_path / "partition.py"
    script.write_text(PARTITION_SCRIPT)
    done = subprocess.run([str(BIN / "mpiexec"), "-n", "2", sys.executable, str(script)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout)
    below = int(np.searchsorted(np.arange(1000, dtype=np.uint64) << np.uint64(50), np.uint64(got["split"])))

    def cycle(cut):          # 7 of 8 steps: bin 1 only; 1 of 8: everyone (plus the per-step cost)
        small = max(min(cut, 100), 100 - min(cut, 100))
        return 7 / 8 * small + 1 / 8 * max(cut, 1000 - cut) + got["step_cost"] * max(cut, 1000 - cut)

    best = min(range(1001), key=cycle)
    assert below == best == 500
    work = np.where(np.arange(1000) < 100, 2.0 ** -1, 2.0 ** -4) + got["step_cost"] * 2.0 ** -1
    balanced = int(np.searchsorted(np.cumsum(work), work.sum() / 2))
    assert 190 < balanced < 220 and cycle(below) < 0.85 * cycle(balanced)


@pytest.mark.parametrize("config, scheme, snapshot, sets, stop", [
    ("sedov_3d.yml", "traditional", "sedov_0005.hdf5", ("InitialConditions:resolution=16",), (15, 7)),
    ("feedback_event_3d.yml", "sphenix", "feedback_0002.hdf5",
     ("InitialConditions:resolution=10", "TimeIntegration:time_end=2e-5"), (400, 150)),
])
def test_restart_under_mpi_continues_bit_identically(tmp_path, config, scheme, snapshot, sets, stop):
    """2 ranks stop after some steps (the last restart file a few steps earlier), then
    `mpiexec -n 2 sph run --restart` continues from the one file rank 0 wrote: the final snapshot is
    the serial run's, bit for bit (for the feedback scene, with the cooling's and the feedback's
    state of each rank restored to it). The file holds every rank's share and its own counters, so
    it resumes on as many ranks only; one process is refused with a message naming the count."""
    common = ["run", f"configs/{config}", "--scheme", scheme, *[x for s in sets for x in ("--set", s)]]
    serial, parallel = tmp_path / "serial", tmp_path / "mpi"
    assert sph([*common, "--output-dir", str(serial)]).returncode == 0
    max_steps, every = stop
    first = sph([*common, "--output-dir", str(parallel), "--max-steps", str(max_steps),
                 "--set", f"Restarts:delta_steps={every}"], ranks=2)
    assert first.returncode == 0, first.stderr
    assert (parallel / "restart" / "swift.rst.hdf5").exists() and not (parallel / snapshot).exists()
    alone = sph([*common, "--output-dir", str(parallel), "--restart"])
    assert alone.returncode != 0 and "written by 2 process(es)" in alone.stderr and "mpiexec -n 2" in alone.stderr
    resumed = sph([*common, "--output-dir", str(parallel), "--restart"], ranks=2)
    assert resumed.returncode == 0, resumed.stderr
    assert_identical(serial / snapshot, parallel / snapshot)


CHECK_SCRIPT = """
import json, sys
import numpy as np
from mpi4py import MPI
from drivers.mpi_domain import MPIDomain
from sphcore.config import load_scene
from sphcore.invariants import InvariantChecker, InvariantViolation
from sphcore.problems import get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation
comm = MPI.COMM_WORLD
scene = load_scene("configs/sedov_3d.yml", ["InitialConditions:resolution=8"], scheme_lookup=get_scheme,
                   problem_lookup=get_problem)
sim = Simulation(scene, sys.argv[1], progress=False, domain=MPIDomain(comm))
sim.invariants = InvariantChecker()
sim.initialise()
sim.advance()
target = int(sim.domain.max(int(sim.particles.ids.max())))   # on the last rank
sim.particles.u[sim.particles.ids == target] = np.nan
try:
    sim.invariants.check(sim)
    outcome = "no violation"
except InvariantViolation as exc:
    outcome = str(exc)
everyone = comm.gather(outcome, root=0)
if comm.rank == 0:
    print(json.dumps({"target": target, "outcomes": everyone, "n": sim.n_total}))
"""


def test_check_mode_under_mpi_stops_every_rank_at_a_violation(tmp_path):
    """--check under MPI: a NaN in a particle of the last rank makes every rank fail the same
    check at the same step; rank 0 names the particle and writes the diagnostic file (with that
    particle) and a crash snapshot of every rank's particles."""
    script = tmp_path / "check.py"
    script.write_text(CHECK_SCRIPT)
    done = subprocess.run([str(BIN / "mpiexec"), "-n", "2", sys.executable, str(script), str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout.splitlines()[-1])
    root, other = got["outcomes"]
    assert "field 'u' is NaN or infinite" in root and f"ids [{got['target']}]" in root
    assert "field 'u' is NaN or infinite" in other             # the rank without the particle stops too
    diag = json.loads(next((tmp_path / "out").glob("crash_*.json")).read_text())
    assert [p["ids"] for p in diag["particles"]] == [got["target"]]
    with h5py.File(next((tmp_path / "out").glob("crash_*.hdf5"))) as f:
        ids = f["PartType0/ParticleIDs"][...]
    assert len(ids) == len(np.unique(ids)) == got["n"]


def test_check_mode_under_mpi_passes_a_clean_run(tmp_path):
    """--check under MPI on a run without a violation: every invariant holds on every rank at
    every step, and the answer is still the serial one."""
    run_pair(tmp_path, "sedov_3d.yml", "traditional", 2, "sedov_0005.hdf5", "InitialConditions:resolution=16",
             mpi_args=("--check",))
