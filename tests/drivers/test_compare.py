"""`sph compare` end to end on the 1D Sod (a few seconds per run): the result files and their
columns, errors that fall with resolution, reuse of cached runs, a failed run kept with its reason;
and the small pieces (knob parsing, slope fit, Pareto front, conservation drifts)."""
import contextlib
import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from drivers import compare
from drivers.cli import main
from sphcore.scheme import registry

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "configs/sod_shock_1d.yml"
#: 1D Sod resolutions: N_L particles, a multiple of 8 (100 is not: the generator refuses it).
RESOLUTIONS = (96, 200)


def _variants() -> list:
    """Two schemes if a second one is registered, else traditional with two viscosities."""
    other = [n for n in ("sphenix", "anarchy-pe") if n in registry()]
    if other:
        return ["--schemes", f"traditional,{other[0]}"]
    return ["--schemes", "traditional", "--vary", "SPH:viscosity_alpha=0.5,1.0"]


def _compare(out: Path, *extra) -> tuple:
    """Run `sph compare` in this process (its runs are child processes); (exit status, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["compare", str(SCENE), "--resolutions", ",".join(map(str, RESOLUTIONS)),
                   "--threads", "1", "--output-dir", str(out), *extra])
    return rc, err.getvalue()


@pytest.fixture(scope="module", autouse=True)
def frozen_sources():
    """The tree is shared with other developers, whose edits change the real code version between
    (or during) two campaigns and so, rightly, the cache key: the campaign tests pin the per-file
    digests (the children still run the real code); test_code_version checks the real ones."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(compare, "source_digests",
                   lambda scheme, problem=None: {"sources": f"pinned for {scheme}, {problem}"})
        yield


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    rc, err = _compare(out, *_variants())
    return out, rc, err


def _json(out: Path) -> dict:
    return json.loads((out / "compare.json").read_text())


def test_writes_tables_and_plots_with_the_right_columns(campaign):
    """compare.csv has the base columns (scheme, knobs, resolution, status, reason, particle number,
    steps, updates, wall/CPU time, peak memory, updates/s, conservation drifts) and the problem's
    metrics; one row per combination; the JSON and Markdown hold the same runs; the three plots
    are PNGs; progress (runs done, running, time left) went to stderr."""
    out, rc, err = campaign
    assert rc == 0
    with open(out / "compare.csv") as fh:
        rows = list(csv.DictReader(fh))
    columns = list(rows[0])
    for c in compare.BASE_COLUMNS:
        assert c in columns
    for m in ("L1_rho", "L1_P", "L1_v", "L1_u", "L1_A", "contact_blip"):
        assert m in columns
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows), rows
    for r in rows:
        assert int(r["n_particles"]) == int(r["resolution"]) * 9 // 8       # N_L + N_L/8
        assert int(r["steps"]) > 0 and int(r["updates"]) >= int(r["steps"])
        assert float(r["wall_time_s"]) > 0 and float(r["cpu_time_s"]) > 0
        assert float(r["peak_rss_mb"]) > 10                                # a Python with numpy
        assert abs(float(r["energy_drift_max"])) < 0.01                     # periodic tube: conserved
    data = _json(out)
    assert len(data["runs"]) == 4 and data["campaign"]["started"] == 4
    md = (out / "compare.md").read_text()
    assert md.count("| ok |") == 4
    for name in ("compare_pareto.png", "compare_convergence.png", f"compare_profiles_r{RESOLUTIONS[-1]}.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    assert "done" in err and "running" in err and "left" in err


def test_errors_fall_with_resolution(campaign):
    """Every variant's L1 density and pressure errors are smaller at the higher resolution, and the
    fitted slopes are negative (first-order-ish SPH on a shock tube: about -0.5 to -1)."""
    out, _, _ = campaign
    data = _json(out)
    by_variant = {}
    for r in data["runs"]:
        by_variant.setdefault((r["scheme"], json.dumps(r["knobs"])), []).append(r)
    assert len(by_variant) == 2
    for runs in by_variant.values():
        lo, hi = sorted(runs, key=lambda r: r["resolution"])
        for m in ("L1_rho", "L1_P"):
            assert hi["metrics"][m] < lo["metrics"][m], (m, lo["metrics"][m], hi["metrics"][m])
    for row in data["slopes"].values():
        assert row["L1_rho"] < -0.2


def test_rerun_reuses_the_cache(campaign):
    """The same command again starts no child process: every run comes from the cache with the
    same numbers, and the tables are written again."""
    out, _, _ = campaign
    before = _json(out)
    rc, err = _compare(out, *_variants())
    after = _json(out)
    assert rc == 0
    assert after["campaign"]["started"] == 0 and after["campaign"]["cached"] == 4
    assert "4 from the cache, 0 to run" in err and "start " not in err
    assert [r["metrics"] for r in after["runs"]] == [r["metrics"] for r in before["runs"]]
    assert all(r["cached"] for r in after["runs"])


def test_energy_drift_threshold_applies_to_cached_runs(campaign):
    """A tighter --max-energy-drift than the runs' ~1e-4 marks every run "drift" with the reason,
    from the cache (the threshold is not part of the key); the default restores "ok"."""
    out, _, _ = campaign
    rc, _ = _compare(out, *_variants(), "--max-energy-drift", "1e-9")
    data = _json(out)
    assert rc == 0 and data["campaign"]["started"] == 0
    assert all(r["status"] == "drift" and "energy drift" in r["reason"] for r in data["runs"])
    assert data["campaign"]["drift"] == 4
    _compare(out, *_variants())
    assert all(r["status"] == "ok" and r["reason"] == "" for r in _json(out)["runs"])


def test_a_failed_run_is_listed_with_its_reason(tmp_path):
    """An invalid knob value (resolution_eta = -1) makes every run's scene invalid: the runs are
    in the CSV and the Markdown table as failed, with the child's one-line error as the reason."""
    rc, _ = _compare(tmp_path, "--schemes", "traditional", "--vary", "SPH:resolution_eta=-1")
    assert rc == 0
    with open(tmp_path / "compare.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2
    for r in rows:
        assert r["status"] == "failed" and r["SPH:resolution_eta"] == "-1"
        assert "resolution_eta" in r["reason"] and "> 0" in r["reason"]
    md = (tmp_path / "compare.md").read_text()
    assert md.count("| failed |") == 2 and "expected a finite number > 0" in md


def test_bad_vary_is_a_one_line_error(tmp_path, capsys):
    """A --vary without '=' stops before any run, naming the option."""
    assert main(["compare", str(SCENE), "--vary", "SPH:kernel", "--output-dir", str(tmp_path)]) == 2
    assert "--vary" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_combinations_and_knob_parsing():
    """Every scheme x knob value x resolution, knobs in the order given."""
    varies = compare.parse_vary(["SPH:kernel=cubic_spline,wendland_c6", "SPH:resolution_eta=1.2,1.5"])
    assert varies == [("SPH:kernel", ["cubic_spline", "wendland_c6"]), ("SPH:resolution_eta", ["1.2", "1.5"])]
    specs = compare.combinations(["a", "b"], varies, [16, 32])
    assert len(specs) == 16
    assert specs[0].knobs == (("SPH:kernel", "cubic_spline"), ("SPH:resolution_eta", "1.2"))
    with pytest.raises(compare.CompareError):
        compare.parse_vary(["SPH:kernel=a", "SPH:kernel=b"])


def test_slope_fit_and_pareto_front():
    """The least-squares log-log slope of an exact power law is its exponent (to round-off); the
    Pareto front keeps exactly the runs that no other beats in both time and error."""
    res = np.array([16, 32, 64, 128])
    slope, _ = compare.fit_slope(res, 3.0 * res ** -0.8)
    assert slope == pytest.approx(-0.8, abs=1e-12)
    assert compare.fit_slope([16], [1.0]) is None
    t, e = [1, 2, 3, 4], [1.0, 0.5, 0.7, 0.1]
    assert compare.pareto_mask(t, e).tolist() == [True, True, False, True]


def test_conservation_drifts():
    """Energy drift relative to E(0); momentum drift in units of sqrt(2 M E_kin,max); angular
    momentum only when it starts non-zero."""
    n = 3
    stats = {k: np.zeros(n) for k, _, _, _ in compare.STATISTICS_COLUMNS}
    stats["total_mass"][:] = 2.0
    stats["E_int"][:] = [1.0, 0.9, 0.8]
    stats["E_kin"][:] = [0.0, 0.1, 0.25]
    stats["mom_x"][:] = [0.0, 0.0, 0.1]
    d = compare.conservation_errors(stats)
    assert d["energy_drift"] == pytest.approx(0.05)
    assert d["energy_drift_max"] == pytest.approx(0.05)
    assert d["momentum_drift"] == pytest.approx(0.1 / np.sqrt(2 * 2.0 * 0.25))
    assert np.isnan(d["angular_momentum_drift"])


def test_unstable_messages():
    """The core's blow-up errors mark a run unstable; a configuration error does not."""
    assert compare.is_unstable_message("sph: error: non-finite values after step 12 (t = 0.1)")
    assert compare.is_unstable_message("sph: error: time-step [1e-12] of particles [3] is shorter "
                                       "than 4 ticks of the time-line")
    assert not compare.is_unstable_message("sph: error: override 'SPH:resolution_eta=-1': "
                                           "SPH:resolution_eta = -1: expected a finite number > 0")


def test_code_version_covers_the_run_sources_only():
    """The key's code version hashes the core, the drivers a run executes, the run's own problem
    and scheme (sources and compiled module), not the other schemes and problems; one changed file
    changes it."""
    names = {Path(p).relative_to(ROOT).as_posix() for p in compare.source_files("traditional", "sod_shock")}
    assert {"sphcore/simulation.py", "sphcore/neighbours.pyx", "sphcore/templates/loops.pxi",
            "sphcore/problems/__init__.py", "sphcore/problems/sod_shock.py",
            "drivers/run.py", "schemes/traditional/hydro.pxi"} <= names
    assert "sphcore/problems/sedov_blast.py" not in names
    assert any(n.startswith("schemes/traditional/_loops.") and n.endswith(".so") for n in names)
    assert not any(n.startswith("schemes/") and "/traditional/" not in n and n != "schemes/__init__.py"
                   for n in names)
    assert "drivers/compare.py" not in names
    digests = {"a.py": "1", "b.pyx": "2"}
    v = compare.code_version("traditional", digests)
    assert v == compare.code_version("traditional", dict(digests))
    assert v["sources"] != compare.code_version("traditional", {**digests, "b.pyx": "3"})["sources"]


def test_timeout_kills_the_run_and_does_not_cache_it(tmp_path):
    """A run killed by --timeout is listed as failed with the reason and leaves no cache record
    (it would be reused otherwise); 0.3 s is shorter than the start-up of Python with numpy."""
    rc, _ = _compare(tmp_path, "--schemes", "traditional", "--timeout", "0.3")
    assert rc == 0
    data = _json(tmp_path)
    assert [r["status"] for r in data["runs"]] == ["failed", "failed"]
    assert all("timeout" in r["reason"] for r in data["runs"])
    assert not list((tmp_path / "runs").glob("*/record.json"))
