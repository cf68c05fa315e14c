"""`sph run` driven with random option values and random mutations of a small scene (values of the
wrong type, out of range, extreme, NaN and infinite, empty, very long strings, keys and sections
deleted). Whatever the input, the command ends with exit status 0 or 2; an exit 2 prints one error
line and no traceback; a failed run leaves no half-written file: every HDF5 file in its output
folder is complete, no temporary file is left, and a run refused before it started wrote nothing.

The runs are in-process (no interpreter start per example) on a 90-particle 1D Sod tube, three steps
at most and one thread (appended after the random options, which are checked wherever they stand);
the memory limit is lowered to 32 MiB so that a random resolution cannot make a long run (it is
refused by the memory estimate instead). A fixed number of examples keeps it near a minute.
"""
import contextlib
import io
import re
import shutil
import string
import tempfile
from pathlib import Path
from unittest import mock

import h5py
import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from drivers.cli import main  # noqa: E402
from sphcore.openmp import max_threads, set_num_threads  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BASE = yaml.safe_load((ROOT / "configs/sod_shock_1d.yml").read_text())
BASE["InitialConditions"]["resolution"] = 80
#: Keys a mutation may set: the scene's own and some optional ones.
EXTRA_KEYS = [("SPH", "h_max"), ("SPH", "h_tolerance"), ("SPH", "max_ghost_iterations"),
              ("SPH", "minimal_temperature"), ("SPH", "adiabatic_index"), ("SPH", "h_min_ratio"),
              ("TimeIntegration", "global_timestep"), ("Restarts", "delta_steps"),
              ("Restarts", "subdir"), ("Statistics", "energy_file_name"),
              ("InitialConditions", "layout"), ("InitialConditions", "periodic"),
              ("InitialConditions", "smoothing_length_scaling")]
KEYS = [(s, k) for s, values in BASE.items() for k in values] + EXTRA_KEYS
FUZZ_MEMORY = (32 * 2 ** 20, "the fuzz test's limit")
SNAPSHOT = re.compile(r"_\d{4}\.hdf5$")

text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
long_text = st.builds(lambda c, n: c * n, st.sampled_from("ax/é\0 "), st.integers(200, 5000))
values = st.one_of(
    st.integers(-10, 10 ** 4), st.integers(), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-300, 1e300, 2 ** 63, "", " ", "nan", "inf", "1e-7", True, None]),
    st.booleans(), text, long_text, st.lists(st.integers(), max_size=3),
    st.dictionaries(text, st.integers(), max_size=2))
mutation = st.one_of(
    st.tuples(st.just("set"), st.sampled_from(KEYS), values),
    st.tuples(st.just("delete key"), st.sampled_from(KEYS), st.none()),
    st.tuples(st.just("delete section"), st.sampled_from(sorted(BASE)), st.none()))

number_text = st.one_of(st.integers(-5, 5).map(str), st.floats(allow_nan=True, allow_infinity=True).map(str),
                        st.sampled_from(["", "x", "1e400", "-0", "0x10", "2.5", "1e3", " 3", "9" * 40]))
name_text = st.text(string.ascii_letters + string.digits + "_.", max_size=300)
option = st.one_of(
    st.tuples(st.sampled_from(["--threads", "--max-steps", "--time-limit", "--halo-margin"]), number_text),
    st.tuples(st.just("--scheme"), st.one_of(st.sampled_from(["sphenix", "anarchy-pe"]), text)),
    st.tuples(st.sampled_from(["--summary-json", "--output-dir"]), name_text),
    st.tuples(st.sampled_from(["--set", "-P"]), st.builds(lambda k, v: f"{k[0]}:{k[1]}={v}",
                                                           st.sampled_from(KEYS), text)),
    st.tuples(st.sampled_from(["--overwrite", "--check", "--restart", "--check-ids"]), st.none()))


def _mutated(mutations) -> dict:
    scene = yaml.safe_load(yaml.safe_dump(BASE))
    for kind, target, value in mutations:
        if kind == "delete section":
            scene.pop(target, None)
        elif kind == "delete key":
            scene.get(target[0], {}).pop(target[1], None)
        elif isinstance(scene.get(target[0]), dict):
            scene[target[0]][target[1]] = value
    return scene


def _argv(folder: Path, options) -> list:
    argv = ["run", str(folder / "scene.yml"), "--no-progress"]
    for name, value in options:
        if name in ("--summary-json", "--output-dir"):
            value = str(folder / value) if value else ""
        argv += [name] if value is None else [f"{name}={value}"]
    return argv + ["--max-steps", "3", "--threads", "1", "--output-dir", str(folder / "out")]


def _check_outputs(out: Path, started: bool) -> None:
    """No temporary file; every HDF5 file complete; nothing at all from a run refused at start."""
    files = [p for p in out.rglob("*") if p.is_file()] if out.exists() else []
    if not started:
        assert files == [], files
    for path in files:
        assert not path.name.endswith((".tmp", ".new.hdf5")), path
        if path.suffix == ".hdf5":             # opens, and a snapshot has its particles
            with h5py.File(path, "r") as f:
                assert len(f) and (not SNAPSHOT.search(path.name) or "PartType0/Coordinates" in f), path


@settings(max_examples=200, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(mutations=st.lists(mutation, max_size=3), options=st.lists(option, max_size=3))
def test_sph_run_never_ends_in_a_traceback(mutations, options):
    folder = Path(tempfile.mkdtemp(prefix="sph-fuzz-"))
    threads = max_threads()           # the runs set one thread; the tests after them get theirs back
    try:
        try:
            (folder / "scene.yml").write_text(yaml.safe_dump(_mutated(mutations), allow_unicode=True))
        except yaml.YAMLError:
            hypothesis.assume(False)
        out, err = io.StringIO(), io.StringIO()
        with mock.patch("sphcore.memory.available_memory", return_value=FUZZ_MEMORY), \
                contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(_argv(folder, options))
        lines = err.getvalue().splitlines()
        assert rc in (0, 2), err.getvalue()
        assert "Traceback" not in err.getvalue()
        if rc == 2:
            errors = [line for line in lines if line.startswith("sph: error")]
            assert len(errors) == 1 and errors[0] == lines[-1], lines
            assert all(line.startswith("sph: ") for line in lines), lines
        _check_outputs(folder / "out", started="sph: scene " in out.getvalue())
    finally:
        set_num_threads(threads)
        shutil.rmtree(folder, ignore_errors=True)
