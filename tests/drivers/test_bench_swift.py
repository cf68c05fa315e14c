"""`sph bench --swift PATH`: both codes on the same IC and parameter files, taking turns, without
needing SWIFT: a stand-in binary records what it was given and how it was started."""
import sys

import h5py
import yaml

from drivers.cli import main

STAND_IN = f"""#!{sys.executable}
import json, os, sys, time
params = sys.argv[-1]
with open(params) as f:
    text = f.read()
os.stat("ics.hdf5")
with open(os.environ["STAND_IN_CALLS"], "a") as f:
    f.write(json.dumps({{"argv": sys.argv[1:], "omp": os.environ.get("OMP_NUM_THREADS"),
                        "periodic": "periodic: 1" in text}}) + "\\n")
time.sleep(0.05)
sys.exit(3 if "FAIL" in os.environ else 0)
"""


def stand_in(tmp_path):
    path = tmp_path / "swift"
    path.write_text(STAND_IN)
    path.chmod(0o755)
    return path


def test_paired_runs_on_the_same_files(tmp_path, capsys, monkeypatch):
    """Each workload runs ours and the binary in turns on one IC file and one SWIFT parameter file:
    the binary gets SWIFT's run.sh flags (--hydro, --limiter for the Sedov blast), --threads=N and
    the parameter file last, as many times as --repeats, and the table gives both wall times and
    their ratio, one row per workload and thread count."""
    import json

    calls = tmp_path / "calls.jsonl"
    monkeypatch.setenv("STAND_IN_CALLS", str(calls))
    out = tmp_path / "report.md"
    assert main(["bench", "--swift", str(stand_in(tmp_path)), "--schemes", "traditional", "--resolutions", "16",
                 "--sedov-resolution", "12", "--threads", "1", "--repeats", "2", "--output", str(out)]) == 0
    text = out.read_text()
    rows = [line for line in text.splitlines() if line.startswith("| Sod 3D") or line.startswith("| Sedov 3D")]
    assert len(rows) == 2, text
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        ours, swift, ratio = float(cells[3]), float(cells[4]), float(cells[5])
        assert ours > 0 and swift > 0 and ratio > 0
    assert "SWIFT / ours" in capsys.readouterr().out
    seen = [json.loads(line) for line in calls.read_text().splitlines()]
    assert [c["argv"] for c in seen] == [["--hydro", "--threads=1", "params.yml"]] * 2 + \
                                        [["--hydro", "--limiter", "--threads=1", "params.yml"]] * 2
    assert all(c["omp"] == "1" and c["periodic"] for c in seen)


def test_workload_files_read_as_swift_reads_them(tmp_path):
    """The parameter file holds SWIFT's sections only (no generator, no package keys) and names the
    IC file, which holds the scene's particles in SWIFT's format."""
    from drivers.bench_swift import WORKLOADS, write_workload

    n = write_workload(WORKLOADS[0][1], 16, tmp_path)
    params = yaml.safe_load((tmp_path / "params.yml").read_text())
    assert set(params) == {"InternalUnitSystem", "TimeIntegration", "Snapshots", "Statistics", "SPH",
                           "InitialConditions"}
    assert params["InitialConditions"] == {"file_name": "./ics.hdf5", "periodic": 1}
    assert "kernel" not in params["SPH"] and params["SPH"]["resolution_eta"] == 1.2348
    with h5py.File(tmp_path / "ics.hdf5", "r") as f:
        assert f["PartType0/Coordinates"].shape == (n, 3) and n > 1000


def test_failures_are_one_line_errors(tmp_path, capsys, monkeypatch):
    """A failing binary stops the bench with its exit status and the end of its output; a path
    that is not an executable, or no single scheme to compare, is a one-line error."""
    swift = stand_in(tmp_path)
    monkeypatch.setenv("STAND_IN_CALLS", str(tmp_path / "calls.jsonl"))
    monkeypatch.setenv("FAIL", "1")
    assert main(["bench", "--swift", str(swift), "--schemes", "traditional", "--resolutions", "16",
                 "--sedov-resolution", "12", "--threads", "1", "--repeats", "1"]) == 1
    assert "failed with exit status 3" in capsys.readouterr().err
    assert main(["bench", "--swift", str(tmp_path / "none"), "--schemes", "traditional"]) == 2
    assert "not an executable file" in capsys.readouterr().err
    assert main(["bench", "--swift", str(swift)]) == 2
    assert "name it with --schemes" in capsys.readouterr().err
