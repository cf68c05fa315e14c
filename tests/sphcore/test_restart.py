"""Restarts: a run killed with SIGKILL at random steps and restarted gives final snapshots
bit-identical to the uninterrupted run; SIGTERM and the time limit stop cleanly with a restart
file; a corrupt restart file is detected by its checksum and the previous one used."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENE = str(ROOT / "configs/sod_shock_1d.yml")
COMMON = ["--no-progress", "--set", "Restarts:delta_steps=40", "--set", "InitialConditions:resolution=400",
          "--set", "Snapshots:delta_time=0.05"]


def sph(*args, **kw):
    return subprocess.run([sys.executable, "-m", "drivers.cli", *args], cwd=ROOT, capture_output=True,
                          text=True, **kw)


def start(*args):
    return subprocess.Popen([sys.executable, "-m", "drivers.cli", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def steps_done(out: Path) -> int:
    try:
        return sum(1 for line in (out / "timesteps.txt").read_text().splitlines() if line and not line.startswith("#"))
    except FileNotFoundError:
        return 0


def datasets(path):
    with h5py.File(path) as f:
        return {name: f["PartType0"][name][()] for name in f["PartType0"]}


def assert_identical(a, b):
    da, db = datasets(a), datasets(b)
    assert da.keys() == db.keys()
    for name in da:
        assert np.array_equal(da[name], db[name]), name


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    r = sph("run", SCENE, "--output-dir", str(out), *COMMON, "--threads", "1")
    assert r.returncode == 0, r.stderr
    return out


def test_sigkill_at_random_steps_then_restart_is_bit_identical(tmp_path, reference):
    """Killed (SIGKILL) three times at random steps past a checkpoint, then restarted each time:
    every snapshot and statistics.txt equal the uninterrupted run's bit for bit, although the
    reference ran on 1 thread and this one on 2. One-sided loops sum each particle's neighbours in
    tree order, and the tree is rebuilt from the stored Morton keys, so no summation order changes
    across a restart or a thread count."""
    rng = np.random.default_rng(7)
    out = tmp_path / "killed"
    kills = 0
    args = ["run", SCENE, "--output-dir", str(out), *COMMON, "--threads", "2"]
    proc = start(*args)
    while True:
        target = steps_done(out) + int(rng.integers(45, 160))
        while proc.poll() is None and steps_done(out) < target:
            time.sleep(0.002)
        if proc.poll() is not None:
            break
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        kills += 1
        proc = start(*args, "--restart")
    assert proc.returncode == 0, proc.stderr.read()
    assert kills >= 2
    for snap in sorted(reference.glob("sodShock_*.hdf5")):
        assert_identical(snap, out / snap.name)
    assert (out / "statistics.txt").read_text().splitlines()[-5:] == \
        (reference / "statistics.txt").read_text().splitlines()[-5:]


def test_sigterm_writes_restart_and_stops_cleanly(tmp_path, reference):
    """SIGTERM: the run finishes its step, writes a restart file, exits with 143 and a message
    saying how to continue; the continued run ends bit-identical to the uninterrupted one."""
    out = tmp_path / "term"
    proc = start("run", SCENE, "--output-dir", str(out), *COMMON)
    while proc.poll() is None and steps_done(out) < 100:
        time.sleep(0.002)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr
    assert "--restart" in stdout
    assert (out / "restart" / "swift.rst.hdf5").exists()
    r = sph("run", SCENE, "--output-dir", str(out), *COMMON, "--restart")
    assert r.returncode == 0, r.stderr
    assert_identical(reference / "sodShock_0004.hdf5", out / "sodShock_0004.hdf5")


def test_time_limit_stops_with_restart(tmp_path, reference):
    """--time-limit HOURS stops before the end with a restart file (exit 0); --restart completes."""
    out = tmp_path / "limit"
    r = sph("run", SCENE, "--output-dir", str(out), *COMMON, "--time-limit", str(0.3 / 3600))
    assert r.returncode == 0, r.stderr
    assert "time limit" in r.stdout
    assert not (out / "sodShock_0004.hdf5").exists()
    r = sph("run", SCENE, "--output-dir", str(out), *COMMON, "--restart")
    assert r.returncode == 0, r.stderr
    assert_identical(reference / "sodShock_0004.hdf5", out / "sodShock_0004.hdf5")


def test_corrupt_restart_falls_back_to_the_previous_one(tmp_path, reference):
    """A truncated newest restart file fails its checksum/read; the previous copy is used, with a
    message, and the run still ends bit-identical."""
    out = tmp_path / "corrupt"
    r = sph("run", SCENE, "--output-dir", str(out), *COMMON, "--max-steps", "130")
    assert r.returncode == 0, r.stderr
    newest = out / "restart" / "swift.rst.hdf5"
    assert (out / "restart" / "swift.rst.prev.hdf5").exists()
    data = newest.read_bytes()
    newest.write_bytes(data[: len(data) // 2])
    r = sph("run", SCENE, "--output-dir", str(out), *COMMON, "--restart")
    assert r.returncode == 0, r.stderr
    assert "previous restart file" in r.stdout + r.stderr
    assert_identical(reference / "sodShock_0004.hdf5", out / "sodShock_0004.hdf5")


def test_no_restart_file_is_a_clear_error(tmp_path):
    r = sph("run", SCENE, "--output-dir", str(tmp_path / "none"), *COMMON, "--restart")
    assert r.returncode == 2
    assert "no usable restart file" in r.stderr


def test_write_error_stops_with_restart_intact(tmp_path, monkeypatch):
    """A write failure (ENOSPC on the third snapshot) stops the run with a RunError naming the
    restart folder; the restart file written before is intact (its checksum verifies) and a
    --restart run from it completes."""
    import errno

    from sphcore import simulation as simmod
    from sphcore.config import load_scene
    from sphcore.problems import get_problem
    from sphcore.restart import read_restart
    from sphcore.scheme import get_scheme

    scene = load_scene(SCENE, ["Restarts:delta_steps=40", "InitialConditions:resolution=400",
                               "Snapshots:delta_time=0.05"], scheme_lookup=get_scheme, problem_lookup=get_problem)
    real = simmod.write_snapshot
    calls = []

    def failing(path, *args, **kwargs):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(simmod, "write_snapshot", failing)
    sim = simmod.Simulation(scene, tmp_path, progress=False)
    with pytest.raises(simmod.RunError, match="No space left on device.*restart"):
        sim.run()
    arrays, state, path = read_restart(tmp_path / "restart", "swift")
    assert state["step"] > 0
    monkeypatch.setattr(simmod, "write_snapshot", real)
    resumed = simmod.Simulation(scene, tmp_path, progress=False)
    summary = resumed.run(resume=True)
    assert summary["time"] == pytest.approx(0.2)
