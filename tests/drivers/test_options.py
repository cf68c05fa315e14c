"""Every option of every `sph` command has a type and a range: a bad value stops the command before
anything runs, with exit status 2 and one line naming the option, the value and what is allowed."""
import argparse
from pathlib import Path

import pytest

from drivers.cli import build_parser, main
from drivers.options import _Checked
from sphcore.scheme import registry

ROOT = Path(__file__).resolve().parents[2]
SCENE = str(ROOT / "configs/sod_shock_3d.yml")

#: Options whose values are scene overrides or names that the scene loader checks (with its own
#: one-line errors, see tests/sphcore/test_config.py).
SCENE_CHECKED = {"--set", "-P", "--vary", "--scheme"}


def _subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_every_option_that_takes_a_value_is_typed():
    """Each option of each command that takes a value (not a flag) is checked by a ParamSpec; the
    numbers have a lower bound. The only exceptions are the scene's own overrides and names."""
    untyped = []
    for command, parser in _subparsers().items():
        for action in parser._actions:
            if action.nargs == 0 or isinstance(action, argparse._HelpAction):
                continue
            names = set(action.option_strings) or {action.dest}
            if isinstance(action, _Checked):
                spec = action.param()
                assert spec.type in (int, float, str), (command, names)
                if spec.type in (int, float):
                    assert spec.minimum is not None, (command, names)
            elif not names & SCENE_CHECKED:
                untyped.append((command, sorted(names)))
    assert untyped == []


BAD = [
    (["run", SCENE, "--threads", "0"], "option --threads = 0: expected an integer >= 1 and <= 1024"),
    (["run", SCENE, "--threads", "-3"], "option --threads = -3: expected an integer >= 1"),
    (["run", SCENE, "--threads", "2.5"], "option --threads = 2.5: expected an integer"),
    (["run", SCENE, "--max-steps", "-1"], "option --max-steps = -1: expected an integer >= 1"),
    (["run", SCENE, "--time-limit", "-1"], "option --time-limit = -1: expected a finite number > 0"),
    (["run", SCENE, "--time-limit", "nan"], "option --time-limit = nan: expected a finite number > 0"),
    (["run", SCENE, "--time-limit", "inf"], "option --time-limit = inf: expected a finite number > 0"),
    (["run", SCENE, "--halo-margin", "0.5"], "option --halo-margin = 0.5: expected a finite number >= 1"),
    (["run", SCENE, "--output-dir", ""], "option --output-dir = '': expected a string naming a path"),
    (["run", SCENE, "--output-dir", "x" * 300], "option --output-dir = 'xxxx"),
    (["run", SCENE, "--summary-json", " "], "option --summary-json = ' ': expected a string naming a path"),
    (["run", ""], "argument scene = '': expected a string naming a path"),
    (["plot", "snap.hdf5", "--problem", "sod"], "option --problem = 'sod': expected one of 'blob_test'"),
    (["plot", "snap.hdf5", "-o", ""], "option -o = '': expected a string naming a path"),
    (["compare", SCENE, "--output-dir", "o", "--schemes", "traditional,nope"],
     "option --schemes entry = 'nope': expected one of " + ", ".join(repr(name) for name in sorted(registry()))),
    (["compare", SCENE, "--output-dir", "o", "--resolutions", "16,0"],
     "option --resolutions entry = 0: expected an integer >= 1"),
    (["compare", SCENE, "--output-dir", "o", "--resolutions", ","],
     "option --resolutions = ',': expected a comma-separated list, each entry an integer >= 1"),
    (["compare", SCENE, "--output-dir", "o", "--jobs", "0"], "option --jobs = 0: expected an integer >= 1"),
    (["compare", SCENE, "--output-dir", "o", "--timeout", "0"], "option --timeout = 0: expected a finite number > 0"),
    (["compare", SCENE, "--output-dir", "o", "--max-energy-drift", "-0.1"],
     "option --max-energy-drift = -0.1: expected a finite number > 0"),
    (["compare", SCENE, "--output-dir", "o", "--profile-resolution", "x"],
     "option --profile-resolution = 'x': expected an integer >= 1"),
    (["check", "--cases", "noh_2d,nope"], "option --cases entry = 'nope': expected one of 'noh_2d'"),
    (["check", "--jobs", "-2"], "option --jobs = -2: expected an integer >= 1"),
    (["check", "--threads", "100000"], "option --threads = 100000: expected an integer >= 1 and <= 1024"),
    (["bench", "--threads", "1,0"], "option --threads entry = 0: expected an integer >= 1"),
    (["bench", "--steps", "0"], "option --steps = 0: expected an integer >= 1"),
    (["bench", "--ranks", "1,two"], "option --ranks entry = 'two': expected an integer >= 1"),
    (["bench", "--mpi-time-end=-1e300"], "option --mpi-time-end = -1e300: expected a finite number > 0"),
    (["bench", "--ceiling-phases", "-1"], "option --ceiling-phases = -1: expected an integer >= 0"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[" ".join(a[:1] + a[2:])[:60] for a, _ in BAD])
def test_bad_option_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv, message):
    """Refused while the command line is read: nothing is written (the run's default output folder
    stays absent)."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("sph: error: " + message), captured.err
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("argv, message", [
    (["run"], "the following arguments are required: scene (see `sph run --help`)"),
    (["run", SCENE, "--threads"], "argument --threads: expected one argument"),
    (["run", SCENE, "--frobnicate"], "unrecognized arguments: --frobnicate"),
    (["launch"], "argument command: invalid choice: 'launch'"),
])
def test_argparse_errors_are_one_line(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("sph: error: ") and message in err and err.count("\n") == 1, err


def test_good_values_arrive_typed():
    """Accepted values reach the commands as their types (an int, a float), lists as given."""
    args = build_parser().parse_args(["run", SCENE, "--threads", "2", "--max-steps", "1e1",
                                      "--time-limit", "0.5", "--halo-margin", "1"])
    assert (args.threads, args.max_steps, args.time_limit, args.halo_margin) == (2, 10, 0.5, 1.0)
    assert type(args.threads) is int and type(args.time_limit) is float
    bench = build_parser().parse_args(["bench", "--threads", "1, 2", "--schemes", "sphenix"])
    assert (bench.threads, bench.schemes, bench.steps) == ("1, 2", "sphenix", 9)
