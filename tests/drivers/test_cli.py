"""The `sph` command end to end: run, refuse to overwrite, plot, schemes, the SWIFT parameter-file route."""
import re
from pathlib import Path

import h5py
import numpy as np
import pytest

from drivers.cli import main
from sphcore.ic_file import write_ic_file
from sphcore.problems import sod_shock

ROOT = Path(__file__).resolve().parents[2]


def test_run_plot_and_no_overwrite(tmp_path, capsys):
    """A 1D Sod run writes both snapshots and the two text files; a second run into the same folder
    stops with a one-line error naming --overwrite (no output is clobbered); `sph plot` writes a PNG."""
    out = tmp_path / "sod"
    args = ["run", str(ROOT / "configs/sod_shock_1d.yml"), "--output-dir", str(out), "--no-progress",
            "--set", "InitialConditions:resolution=200"]
    assert main(args) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["sodShock_0000.hdf5", "sodShock_0001.hdf5", "statistics.txt", "timesteps.txt",
                     "unused_parameters.yml", "used_parameters.yml"]
    before = (out / "sodShock_0001.hdf5").stat().st_mtime_ns
    assert main(args) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (out / "sodShock_0001.hdf5").stat().st_mtime_ns == before
    assert main(["plot", str(out / "sodShock_0001.hdf5"), "-o", str(tmp_path / "sod.png")]) == 0
    assert (tmp_path / "sod.png").stat().st_size > 10_000


def test_bad_scene_is_one_line_error(tmp_path, capsys):
    """A misspelt key stops before anything runs, with a did-you-mean and no traceback."""
    rc = main(["run", str(ROOT / "configs/sod_shock_1d.yml"), "--output-dir", str(tmp_path),
               "--set", "SPH:resolution_etta=1.2"])
    err = capsys.readouterr().err
    assert rc == 2 and "resolution_eta" in err and "Traceback" not in err
    assert not any(tmp_path.iterdir())


def test_schemes_lists_traditional(capsys):
    assert main(["schemes"]) == 0
    assert "traditional:" in capsys.readouterr().out


SWIFT_PARAMETER_FILE = """\
# A SWIFT hydro-test parameter file (examples/HydroTests/SodShock_3D/sodShock.yml layout)
MetaData:
  run_name: sodShock-3D
InternalUnitSystem:
  UnitMass_in_cgs:     1
  UnitLength_in_cgs:   1
  UnitVelocity_in_cgs: 1
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1
Scheduler:
  max_top_level_cells: 8
TimeIntegration:
  time_begin: 0.
  time_end:   0.2
  dt_min:     1e-7
  dt_max:     1e-2
Snapshots:
  basename:            sodShock
  time_first:          0.
  delta_time:          0.2
  compression:         1
Statistics:
  delta_time:          1e-2
SPH:
  resolution_eta:        1.2348
  CFL_condition:         0.1
InitialConditions:
  file_name:  ./sodShock.hdf5
  periodic:   1
"""


def test_swift_parameter_file_route_matches_generator(tmp_path):
    """SWIFT's parameter file with a SWIFT-format IC file runs as it is (unsimulated sections only
    warn) and gives the same particles as the built-in generator with the same settings: densities
    agree to round-off (1e-12) particle by particle (matched by ParticleIDs); swiftsimio reads it."""
    swiftsimio = pytest.importorskip("swiftsimio")
    ics = sod_shock.generate(3, resolution=16)
    write_ic_file(tmp_path / "sodShock.hdf5", ics)
    (tmp_path / "sodShock.yml").write_text(SWIFT_PARAMETER_FILE)
    assert main(["run", str(tmp_path / "sodShock.yml"), "--output-dir", str(tmp_path / "swift"),
                 "--no-progress", "--set", "SPH:kernel=quartic_spline"]) == 0
    assert main(["run", str(ROOT / "configs/sod_shock_3d.yml"), "--output-dir", str(tmp_path / "gen"),
                 "--no-progress", "--set", "InitialConditions:resolution=16", "--set", "Scheme:name=traditional"]) == 0
    a = swiftsimio.load(str(tmp_path / "swift" / "sodShock_0001.hdf5"))
    with h5py.File(tmp_path / "gen" / "sodShock_0001.hdf5") as f:
        ids_b, rho_b = f["PartType0/ParticleIDs"][:], f["PartType0/Densities"][:]
    ids_a, rho_a = a.gas.particle_ids.value, a.gas.densities.value
    assert np.array_equal(np.sort(ids_a), np.sort(ids_b))
    np.testing.assert_allclose(rho_a[np.argsort(ids_a)], rho_b[np.argsort(ids_b)], rtol=1e-12)
    assert float(a.metadata.time) == pytest.approx(0.2)


def test_readme_commands_are_what_ci_runs():
    """The README's two commands are exactly the lines .ci/run executes."""
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci/run").read_text()
    blocks = re.findall(r"```bash\n(.*?)\n```", readme, re.S)
    assert blocks[0] in ci and blocks[1] in ci


def _fail(*args, **kwargs):
    raise ZeroDivisionError("float division by zero\nin an inner loop")


@pytest.mark.parametrize("target, step", [
    ("sphcore.simulation.Simulation.advance", "while running the scene, at time-step 0 (t = 0)"),
    ("sphcore.simulation.load_initial_conditions", "while setting up the run (initial conditions, "
                                                   "particles, scheme)"),
    ("drivers.run.load", "while reading the scene"),
    ("drivers.run.set_threads", "while running `sph run`"),
])
def test_internal_error_is_one_line_and_a_traceback_file(tmp_path, capsys, monkeypatch, target, step):
    """A failure that is not the input's: exit status 1, one line saying so and naming the step
    that failed, and the traceback in the output folder, not on the terminal."""
    monkeypatch.setattr(target, _fail)
    out = tmp_path / "out"
    rc = main(["run", str(ROOT / "configs/sod_shock_1d.yml"), "--output-dir", str(out), "--no-progress",
               "--set", "InitialConditions:resolution=80"])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1 and "Traceback" not in err, err
    trace = out / "sph_internal_error.txt"
    assert err.startswith(f"sph: internal error {step} (a fault of sph, not of the input): ZeroDivisionError: "
                          f"float division by zero in an inner loop; full traceback in {trace}"), err
    text = trace.read_text()
    assert text.startswith("Traceback (most recent call last):") and "in _fail" in text


def test_plot_of_a_file_that_is_not_a_snapshot(tmp_path, capsys):
    """A text file, and an HDF5 file without particles, given to `sph plot`: exit status 2, one line
    naming the file and what is wrong with it."""
    (tmp_path / "text.hdf5").write_text("not HDF5")
    h5py.File(tmp_path / "empty.hdf5", "w").close()
    for name, problem in (("text.hdf5", "not a readable HDF5 file"), ("empty.hdf5", "'Coordinates' is missing")):
        assert main(["plot", str(tmp_path / name), "--problem", "sod_shock", "-o", str(tmp_path / "p.png")]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"sph: error: snapshot {tmp_path / name}: ") and problem in err, err
        assert err.count("\n") == 1
    assert not (tmp_path / "p.png").exists()
