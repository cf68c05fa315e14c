"""`sph bench` and `sph bench --mpi` at toy sizes: the reports have their rows and columns and
agree with themselves (no timing is asserted; the figures are for the README, not for a test)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sphcore.openmp import has_openmp

BIN = Path(sys.executable).parent


def bench(*args):
    return subprocess.run([str(BIN / "sph"), "bench", *args], capture_output=True, text=True, timeout=600)


def table_rows(text, first_cell):
    return [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()
            if line.startswith(f"| {first_cell} ")]


def test_bench_reports_threads_search_and_time_steps(tmp_path):
    out = tmp_path / "bench.md"
    threads = "1,2" if has_openmp() else "1"
    done = bench("--schemes", "traditional", "--resolutions", "16,24", "--threads", threads, "--steps", "2",
                 "--sedov-resolution", "16", "--output", str(out))
    assert done.returncode == 0, done.stderr
    report = out.read_text()
    sod = [r for r in table_rows(report, "traditional") if len(r) == 11]
    assert [r[3] for r in sod] == 2 * threads.split(",")
    assert [r[2] for r in sod[::len(sod) // 2]] == ["2304", "7776"]     # resolutions 16 and 24
    # the cost per update is the inverse of the one-thread updates/s (3 digits in the table)
    rate = {int(r[2]): float(r[5]) for r in sod if r[3] == "1"}
    cost = float(re.search(r"N=7776: ([0-9.]+)", report).group(1))
    assert cost == pytest.approx(rate[2304] / rate[7776], abs=0.011)
    # our neighbour lists hold exactly the pairs cKDTree finds
    ours, theirs = (int(n) for n in re.findall(r"\((\d+) pairs", report))
    assert ours == theirs > 0
    # individual time-steps update fewer particles than global ones on the Sedov blast
    sedov = {r[1]: int(r[4]) for r in table_rows(report, "traditional") if len(r) == 7}
    assert sedov["individual"] < sedov["global"]


@pytest.mark.mpi
def test_bench_mpi_reports_each_rank_count(tmp_path):
    out = tmp_path / "bench_mpi.md"
    done = bench("--mpi", "--schemes", "traditional", "--ranks", "1,2", "--repeats", "1",
                 "--mpi-resolution", "16", "--mpi-time-end", "0.01", "--ceiling-phases", "10", "--output", str(out))
    assert done.returncode == 0, done.stderr
    rows = table_rows(out.read_text(), "traditional")
    assert [r[1] for r in rows] == ["1", "2"] and len(rows[0]) == 10
    assert rows[0][3] == rows[1][3]                    # the same steps: the MPI run is the serial one
    assert rows[0][7] == "1.00x" and rows[1][7].endswith("x")
    ceiling = table_rows(out.read_text(), "ceiling")   # the machine's own limit, beside the Sedov's
    assert [r[1:3] for r in ceiling] == [["1", "10"], ["2", "10"]] and ceiling[0][5] == "1.00x"
    assert 0.5 < float(ceiling[1][5].rstrip("x")) <= 2.5


def test_bench_mpi_reports_a_failed_run_without_a_traceback(tmp_path):
    done = bench("--mpi", "--schemes", "traditional", "--ranks", "1", "--repeats", "1",
                 "--mpi-resolution", "16", "--mpi-time-end", "0.005")
    assert done.returncode == 1
    assert "a benchmark run failed" in done.stderr and "dt_max = 0.01 must be <=" in done.stderr
    assert "Traceback" not in done.stderr


def test_bench_mpi_speedup_pairs_the_runs_of_one_turn():
    """Load that comes and goes between turns: the pairs of a turn give the speed-up. In the
    second case a slow third turn makes the ratio of the medians 12 / 10 = 1.2; paired, it is 2."""
    from drivers.bench_mpi import paired_speedup
    assert paired_speedup([10.0, 30.0, 12.0], [5.0, 15.0, 6.0]) == 2.0
    assert paired_speedup([10.0, 30.0, 12.0], [5.0, 10.0, 20.0]) == 2.0
