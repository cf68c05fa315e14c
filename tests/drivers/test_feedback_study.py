"""`sph feedback-study`: the command writes the figure and the tables, refuses unknown variants in
one line (exit status 2), and reproduces the table committed under docs/feedback_event/."""
import csv
import math
import os
from pathlib import Path

import pytest

from drivers import feedback_study as study
from drivers.cli import main

DOCS = Path(__file__).resolve().parents[2] / "docs" / "feedback_event"


def read_rows(path):
    with open(path, newline="") as f:
        return {row["variant"]: row for row in csv.DictReader(f)}


def test_writes_the_figure_and_the_tables(tmp_path):
    """Two variants to 0.5 Myr: the PNG, the CSV and the Markdown table with one row each, and
    nothing else (the runs go to a temporary folder)."""
    assert main(["feedback-study", "--output-dir", str(tmp_path), "--variants", "sphenix,no conduction",
                 "--t-end-myr", "0.5"]) == 0
    assert (tmp_path / study.FIGURE).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = read_rows(tmp_path / study.TABLE_CSV)
    assert list(rows) == ["sphenix", "no conduction"]
    assert math.isnan(float(rows["no conduction"]["alpha_D_ngb"]))      # no snapshot at 1 Myr yet
    md = (tmp_path / study.TABLE_MD).read_text().splitlines()
    assert len(md) == 4 and md[2].startswith("| sphenix |")
    assert sorted(os.listdir(tmp_path)) == sorted([study.FIGURE, study.TABLE_CSV, study.TABLE_MD])


def test_unknown_variant_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["feedback-study", "--output-dir", str(tmp_path), "--variants", "sphenix,nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0] and "original" in err[0]


@pytest.mark.slow
def test_reproduces_the_committed_table(tmp_path):
    """The rows of SPHENIX and the original conduction (10 Myr; the runs do not depend on the
    number of threads) equal the committed docs/feedback_event/feedback_study.csv to its printed
    digits."""
    assert main(["feedback-study", "--output-dir", str(tmp_path), "--variants", "sphenix,original"]) == 0
    committed, now = read_rows(DOCS / study.TABLE_CSV), read_rows(tmp_path / study.TABLE_CSV)
    for label in now:
        assert now[label] == committed[label]
