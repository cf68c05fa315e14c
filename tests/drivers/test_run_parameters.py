"""`sph run` records the parameters it used: used_parameters.yml reproduces the run bit for bit, and
`--dry-run` validates, reports and writes the two files without taking a step."""
from pathlib import Path

import h5py
import numpy as np

from drivers.cli import main
from sphcore.memory import scene_memory
from sphcore.openmp import max_threads
from sphcore.parameter_file import read_parameter_file
from sphcore.scenes import load as load_scene_file

ROOT = Path(__file__).resolve().parents[2]
SOD = str(ROOT / "configs/sod_shock_1d.yml")
SMALL = ["--set", "InitialConditions:resolution=200", "--set", "TimeIntegration:time_end=0.02",
         "--set", "Snapshots:delta_time=0.01"]


def _particles(path):
    with h5py.File(path, "r") as f:
        return {name: f["PartType0"][name][...] for name in f["PartType0"]}


def test_used_parameters_reproduce_the_run(tmp_path):
    """A run (with overrides and a SWIFT section it ignores) writes used_parameters.yml with every
    key it read and unused_parameters.yml with the ignored keys and their reasons; `sph run` of the
    used file alone gives bit-identical snapshots and statistics."""
    scene = tmp_path / "sod.yml"
    scene.write_text(Path(SOD).read_text() + "\nGravity:\n  eta:\t0.025\n")
    first, second = tmp_path / "first", tmp_path / "second"
    assert main(["run", str(scene), "--output-dir", str(first), "--no-progress", *SMALL,
                 "--scheme", "sphenix"]) == 0
    used = read_parameter_file(str(first / "used_parameters.yml")).sections
    assert used["Scheme"]["name"] == "sphenix"
    assert used["InitialConditions"]["resolution"] == "200"
    assert used["SPH"]["h_tolerance"] == "0.0001"                     # a default, filled in
    assert "Gravity" not in used
    unused = (first / "unused_parameters.yml").read_text()
    assert "\nGravity:\n  eta: 0.025  # SWIFT module not simulated here\n" in unused
    assert main(["run", str(first / "used_parameters.yml"), "--output-dir", str(second),
                 "--no-progress"]) == 0
    names = sorted(p.name for p in first.glob("*.hdf5"))
    assert names == sorted(p.name for p in second.glob("*.hdf5")) and len(names) == 3
    for name in names:
        a, b = _particles(first / name), _particles(second / name)
        assert a.keys() == b.keys()
        for field in a:
            np.testing.assert_array_equal(a[field], b[field], err_msg=f"{name}: {field}")
    rows = [np.loadtxt(folder / "statistics.txt") for folder in (first, second)]
    np.testing.assert_array_equal(*rows)
    assert (read_parameter_file(str(second / "used_parameters.yml")).sections == used)


def test_dry_run_reports_and_writes_the_parameter_files(tmp_path, capsys):
    """--dry-run prints the particles, scheme, effects, outputs and the memory estimate a run checks
    (sphcore.memory.scene_memory: the same bytes), writes the two parameter files and nothing else,
    and exits 0."""
    out = tmp_path / "dry"
    assert main(["run", SOD, "--output-dir", str(out), "--dry-run", *SMALL]) == 0
    text = capsys.readouterr().out
    assert "225 gas particles in 1D, scheme traditional" in text
    assert "simulating hydrodynamics; not simulating cooling" in text
    assert "would write 3 snapshot(s) sodShock_0000.hdf5 to sodShock_0002.hdf5 at t = 0 to 0.02" in text
    assert "no step taken" in text
    estimate, _ = scene_memory(load_scene_file(SOD, ["InitialConditions:resolution=200"]),
                               threads=max_threads())
    assert f"expected memory: about {estimate.describe()}" in text
    assert sorted(p.name for p in out.iterdir()) == ["unused_parameters.yml", "used_parameters.yml"]


def test_dry_run_fails_as_the_run_does(tmp_path, capsys):
    """A scene the run refuses (here: a box too small for the kernel, found only when the particles
    exist) fails --dry-run with the same message and status, and writes nothing."""
    bad = ["--set", "InitialConditions:resolution=8"]
    assert main(["run", SOD, "--output-dir", str(tmp_path / "a"), "--dry-run", *bad]) == 2
    dry = capsys.readouterr().err
    assert main(["run", SOD, "--output-dir", str(tmp_path / "b"), "--no-progress", *bad]) == 2
    real = capsys.readouterr().err
    assert "kernel support" in dry and dry == real
    assert not (tmp_path / "a").exists()
