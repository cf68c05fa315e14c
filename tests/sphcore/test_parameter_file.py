"""Tests of sphcore.parameter_file: SWIFT parameter files read as SWIFT's line parser reads them."""
from pathlib import Path

import pytest

from sphcore.parameter_file import (ParameterFileError, format_parameter_file, read_parameter_file,
                                    split_array)

SWIFT_EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "swift_hydrotests"


def read(tmp_path, text):
    path = tmp_path / "params.yml"
    path.write_text(text, encoding="utf-8")
    return read_parameter_file(str(path))


def test_swift_forms_yaml_refuses(tmp_path):
    """Tabs between the colon and the value, tab indentation, comments after '#' anywhere,
    document markers and values with spaces are read as SWIFT reads them; every value is text."""
    parsed = read(tmp_path, "---\n# a comment\nSPH:\n\tresolution_eta:\t1.2348 # eta\n"
                            "\tCFL_condition: 0.1#no space\n\n"
                            "Snapshots:\n  basename:\toutput name   \n  subdir: 'snaps'\n...\n")
    assert parsed.sections == {"SPH": {"resolution_eta": "1.2348", "CFL_condition": "0.1"},
                               "Snapshots": {"basename": "output name", "subdir": "snaps"}}
    assert parsed.lines[("SPH", "CFL_condition")] == 5
    assert parsed.lines[("Snapshots", None)] == 7


def test_one_line_sections(tmp_path):
    """`Section: {}` is an empty section, `Section: {k: v, ...}` a one-line one, and a top-level
    `name: value` keeps its text (the scene loader reports it as not a section)."""
    parsed = read(tmp_path, "Gravity: {}\nScheme: {name: sphenix}\nfoo: 3\n")
    assert parsed.sections == {"Gravity": {}, "Scheme": {"name": "sphenix"}, "foo": "3"}


def test_arrays():
    """SWIFT's arrays [a, b, c], with quotes taken off their items."""
    assert split_array("[1., 2, 3e-1]") == ["1.", "2", "3e-1"]
    assert split_array(" ['a', \"b\"] ") == ["a", "b"]
    assert split_array("[]") == []
    assert split_array("1.0") is None


@pytest.mark.parametrize("text, message", [
    ("SPH:\n  eta: 1\n  eta: 2\n", r":3: duplicate key 'SPH:eta' \(first at line 2\)"),
    ("SPH:\n  eta: 1\nSPH:\n  cfl: 2\n", r":3: section 'SPH' is given twice"),
    ("SPH:\n  eta 1\n", r":2: invalid line 'eta 1'"),
    ("SPH:\n  : 1\n", r":2: invalid line ': 1': no name before ':'"),
    ("SPH:\n  eta:\n", r":2: SPH:eta has no value"),
    ("SPH:\n  eta: 1\n   cfl: 2\n", r":3: 'cfl' is indented by 3 characters"),
    ("  eta: 1\n", r":1: indented line 'eta: 1' outside a section"),
    ("Scheme: {name}\n", r":1: 'name' in \{name\} is not key: value"),
])
def test_malformed_lines_name_file_and_line(tmp_path, text, message):
    """Every malformed line is one ParameterFileError naming the file and the line."""
    with pytest.raises(ParameterFileError, match=message) as exc:
        read(tmp_path, text)
    assert str(exc.value).startswith(str(tmp_path / "params.yml") + ":")


def test_written_file_reads_back(tmp_path):
    """format_parameter_file writes SWIFT's layout (---, comments, sections, ...) that reads back
    to the same texts; reasons become comments."""
    sections = {"SPH": {"resolution_eta": "1.2348", "kernel": "quartic_spline"},
                "Empty": {}, "Snapshots": {"basename": "sedov"}}
    text = format_parameter_file("used parameter file", sections,
                                 {("SPH", "kernel"): "a reason"}, header=("code: sphpkg",))
    assert text.startswith("---\n\n# used parameter file\n# code: sphpkg\n\nSPH:\n")
    assert text.endswith("\n...\n")
    assert "  kernel:         quartic_spline  # a reason\n" in text
    path = tmp_path / "used.yml"
    path.write_text(text)
    assert read_parameter_file(str(path)).sections == {
        "SPH": sections["SPH"], "Snapshots": sections["Snapshots"]}


def test_every_swift_hydro_test_file_reads():
    """Each parameter file of SWIFT's examples/HydroTests (checked in as data) reads without
    error; SedovBlast_3D/sedov.yml, which has a tab after a key, among them."""
    files = sorted(SWIFT_EXAMPLES.glob("*/*.yml"))
    assert len(files) >= 40
    for path in files:
        assert read_parameter_file(str(path)).sections, path
    sedov = read_parameter_file(str(SWIFT_EXAMPLES / "SedovBlast_3D" / "sedov.yml"))
    assert sedov.sections["CSDS"]["buffer_scale"] == "10"
    assert sedov.sections["InitialConditions"]["smoothing_length_scaling"] == "3.33"
