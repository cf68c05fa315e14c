"""`sph check`, the stability suite (drivers/check.py): the quick campaign for every scheme, its
report, the expected failures, and the status rules.

The quick campaign (14 cases x 3 schemes, each run a child process) is one module fixture. Measured
here with OMP_NUM_THREADS=1 on a two-core machine shared with other jobs (load 3-4), before the
vacuum and blast-wave cases: 27 s for the campaign (24 s of it inside the runs), 33-43 s for this
file. Runs take 0.07 s (the ANARCHY-PE expected failures, which stop at step 1-2) to 3.9 s
(feedback_cooling, ~1400 steps of the cooling shell); the interacting blast waves (800-2300 steps)
are now the longest, about 3x feedback_cooling. Result: pass 35, xfail 7 (ANARCHY-PE on
sedov_point_3d, timestep_hierarchy_2d, the four feedback cases and cooling_multidt).
"""
import json
import time

import pytest

from drivers import check
from drivers.cli import main
from sphcore.scheme import registry

@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("check")
    t0 = time.perf_counter()
    rc = main(["check", "--quick", "--output-dir", str(out)])
    seconds = time.perf_counter() - t0
    report = json.loads((out / "check.json").read_text())
    return dict(rc=rc, out=out, report=report, seconds=seconds,
                runs={(r["case"], r["scheme"]): r for r in report["runs"]})


def test_every_case_and_scheme_has_a_status(quick):
    """check.json and the Markdown table hold one row per case x registered scheme, each with a
    status, the wall time and (for runs that started) the particle number and step count."""
    schemes = sorted(registry())
    assert set(quick["runs"]) == {(c, s) for c in check.cases() for s in schemes}
    md = (quick["out"] / "check.md").read_text()
    for (case, scheme), rec in quick["runs"].items():
        assert rec["status"] in ("pass", "xfail", "FAIL", "XPASS")
        assert rec["wall_time"] >= 0 and rec["n_particles"] > 0 and rec["steps"] > 0
        assert f"| {case} | {scheme} | {rec['status']} |" in md


def test_expected_failures_are_reported_as_expected(quick):
    """ANARCHY-PE on the cooling multi-dt case (spec cooling_multidt.md) stops on the energy budget:
    status xfail, with the reason in the report; the density-based schemes pass it (energy error
    measured 8.5e-4 and 9.3e-4 of the radiated energy, ANARCHY-PE 0.11, tolerance 1e-2)."""
    runs = quick["runs"]
    xf = runs[("cooling_multidt", "anarchy-pe")]
    assert xf["status"] == "xfail" and xf["outcome"] == "violation" and "total energy" in xf["message"]
    assert "expected" in xf["detail"]
    for scheme in ("sphenix", "traditional"):
        assert runs[("cooling_multidt", scheme)]["status"] == "pass"
        assert runs[("cooling_multidt", scheme)]["energy_error_max"] < 5e-3
    md = (quick["out"] / "check.md").read_text()
    assert "| cooling_multidt | anarchy-pe | xfail |" in md
    assert "expected failure for anarchy-pe" in md


def test_nothing_unexpected(quick):
    """Every run is pass or xfail and the command exits 0. An XPASS here means a documented failure
    went away (a fix): update the case's `expected` in drivers/check.py."""
    bad = {k: (r["status"], r.get("detail", "")[:200]) for k, r in quick["runs"].items()
           if r["status"] not in ("pass", "xfail")}
    assert not bad
    assert quick["rc"] == 0


def test_the_stress_is_there(quick):
    """The cases do stress what they claim: the hierarchy case spans >= 12 time-bins, the blob
    contrast is >= 1e4, the colliding flows start at Mach 30, the void case's gas leaves the box,
    feedback events were injected, the Noh runs report their wall heating, the interacting blast
    waves have collided (peak density > 5; 6.5 in the reference), and the vacuum front
    (h grows from 0.019 to ~0.09) keeps within one initial kernel support H0 = 0.038 of its exact
    position (measured 0.007 ahead)."""
    runs = quick["runs"]
    for scheme in registry():
        assert runs[("timestep_hierarchy_2d", scheme)]["bin_spread_max"] >= 12
        assert runs[("interacting_blast_waves_1d", scheme)]["metrics"]["rho_max"] > 5.0     # collided
        vacuum = runs[("vacuum_2d", scheme)]["metrics"]
        assert abs(vacuum["front_lag"]) < 1.977 * 1.2348 / 64 and vacuum["h_max"] > 4 * 1.2348 / 64
        assert runs[("feedback_repeated", scheme)]["metrics"]["events"] == 4 or \
            runs[("feedback_repeated", scheme)]["status"] == "xfail"
    assert float(runs[("blob_vacuum_3d", "sphenix")]["ics"].split("contrast ")[1].rstrip(")")) >= 1e4
    assert runs[("colliding_flows_mach30", "sphenix")]["metrics"]["mach_initial"] == pytest.approx(30)
    assert runs[("void_open_3d", "sphenix")]["metrics"]["fraction_outside_box"] > 0.2
    assert "wall_heating_rho" in runs[("noh_2d", "sphenix")]["metrics"]


def test_report_files_and_time(quick):
    """check.md, check.json and one energy/momentum PNG per case, and the runs' statistics files.
    (The campaign's wall time is reported in check.md, not asserted: a timed test on a shared
    machine measures the load, not the code.)"""
    out = quick["out"]
    for case in check.cases():
        png = out / f"energy_{case}.png"
        assert png.exists() and png.stat().st_size > 5000, case
        assert (out / "runs" / case / "sphenix" / "statistics.txt").exists()


def test_status_rules():
    """classify: an expected failure that finishes is XPASS, one that stops for another reason is
    FAIL, a run that does not reach the required hierarchy is FAIL."""
    case = check.cases()["cooling_multidt"]
    base = {"case": case.name, "size": "quick"}
    assert check.classify(case, {**base, "scheme": "anarchy-pe", "outcome": "finished"})[0] == "XPASS"
    assert check.classify(case, {**base, "scheme": "anarchy-pe", "outcome": "violation",
                                 "message": "step 3: u below the floor"})[0] == "FAIL"
    assert check.classify(case, {**base, "scheme": "anarchy-pe", "outcome": "violation",
                                 "message": "step 3: total energy 1 drifted"})[0] == "xfail"
    assert check.classify(case, {**base, "scheme": "sphenix", "outcome": "finished"})[0] == "pass"
    assert check.classify(case, {**base, "scheme": "sphenix", "outcome": "crash",
                                 "message": "crashed (exit code -11, signal 11)"})[0] == "FAIL"
    hier = check.cases()["timestep_hierarchy_2d"]
    status, detail = check.classify(hier, {"case": hier.name, "size": "quick", "scheme": "sphenix",
                                           "outcome": "finished", "bin_spread_max": 8})
    assert status == "FAIL" and "12" in detail


def test_a_run_over_its_time_is_killed_and_reported(tmp_path):
    """A run that exceeds --timeout is killed; its row says so (status FAIL, outcome timeout)."""
    recs = check.run_campaign(["void_open_3d"], ["sphenix"], "quick", tmp_path, timeout=0.05,
                              log=lambda *a: None)
    assert recs[0]["outcome"] == "timeout" and recs[0]["status"] == "FAIL"


def test_unknown_names_are_one_line_errors(tmp_path, capsys):
    assert main(["check", "--quick", "--schemes", "sphenixx", "--output-dir", str(tmp_path)]) == 2
    assert main(["check", "--quick", "--cases", "nope", "--output-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "sphenixx" in err and "nope" in err and "Traceback" not in err
