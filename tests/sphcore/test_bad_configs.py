"""A catalogue of broken scenes and IC files, each through the whole start-up path a run takes
(``load_scene`` then ``Simulation``): every one must stop with its own clear error - a
ConfigError, InitialConditionsError, KernelError or RuntimeError subclass, one line, naming the file,
the key or field, the bad value and (where there is one) the fix or the nearest valid name - and
must be one of ``sphcore.errors.USER_ERRORS``, which the ``sph`` command prints without a traceback.

Each scene is the shipped 1D Sod scene with one edit, so the error is the edit's and nothing else's.
"""
import re
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest

from sphcore.config import ConfigError, ConfigWarning, load_scene
from sphcore.errors import USER_ERRORS
from sphcore.ic_file import write_ic_file
from sphcore.initial_conditions import InitialConditions, InitialConditionsError
from sphcore.kernels import KernelError
from sphcore.problems import get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import RunError, Simulation

BASE = (Path(__file__).resolve().parents[2] / "configs" / "sod_shock_1d.yml").read_text()
GENERATOR = "generator:  sod_shock\n  dimension:  1\n  resolution: 800"


def edit(old, new):
    assert old in BASE, old
    return BASE.replace(old, new)


def from_file(name):
    return edit(GENERATOR, f"file_name: {name}")


def start(tmp_path, text, overrides=()):
    """Write the scene beside any IC files of the case and take it through a run's start-up."""
    path = tmp_path / "scene.yml"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene(path, list(overrides), scheme_lookup=get_scheme, problem_lookup=get_problem)
    return Simulation(scene, tmp_path / "out", overwrite=True, progress=False)


def good_ics(n=64, L=4.0, dim=1):
    """A valid 1D periodic lattice (the file variants below break one value of it)."""
    x = np.zeros((n, 3))
    x[:, 0] = (np.arange(n) + 0.5) * L / n
    return InitialConditions(x=x, v=np.zeros((n, 3)), m=np.full(n, L / n), u=np.ones(n),
                             h=np.full(n, 1.2348 * L / n), ids=np.arange(1, n + 1),
                             box_size=np.array([L, 1.0, 1.0]), periodic=np.array([True, False, False]),
                             dim=dim, source="test")


def ic_file(tmp_path, name, dataset=None, index=None, value=None, ics=None):
    """A valid IC file written by write_ic_file, then one value changed with h5py (write_ic_file
    validates, so it cannot write a broken file itself)."""
    path = tmp_path / name
    write_ic_file(path, ics or good_ics())
    if dataset is not None:
        with h5py.File(path, "r+") as f:
            f["PartType0"][dataset][index] = value
    return name


# (case id, scene text or builder(tmp_path) -> scene text, overrides, error class, regex fragments)
CASES = [
    ("malformed_line", edit("CFL_condition:  0.1", "CFL_condition  0.1"), (), ConfigError,
     [r"scene\.yml:\d+: invalid line 'CFL_condition  0.1'", r"expected 'Section:' or an indented"]),
    ("uneven_indentation", edit("SPH:\n", "SPH:\n\tCFL_condition: 0.1\n"), (), ConfigError,
     [r"scene\.yml:\d+: '\w+' is indented by 2 characters, the keys above it in SPH by 1"]),
    ("duplicate_key", edit("  CFL_condition:  0.1", "  CFL_condition:  0.1\n  CFL_condition:\t0.2"), (),
     ConfigError, [r"scene\.yml:\d+: duplicate key 'SPH:CFL_condition' \(first at line \d+\)"]),
    ("not_a_mapping", "- TimeIntegration\n- SPH\n", (), ConfigError,
     [r"scene\.yml:1: invalid line '- TimeIntegration'"]),
    ("empty_file", "", (), ConfigError, [r"empty file"]),
    ("unknown_key", edit("resolution_eta", "resolution_etta"), (), ConfigError,
     [r"SPH: unknown key 'resolution_etta'", r"did you mean 'resolution_eta'"]),
    ("unknown_section", edit("TimeIntegration:", "TimeIntegraton:"), (), ConfigError,
     [r"unknown section 'TimeIntegraton'", r"did you mean 'TimeIntegration'"]),
    ("wrong_type_float", edit("CFL_condition:  0.1", "CFL_condition:  fast"), (), ConfigError,
     [r"SPH:CFL_condition = 'fast'", r"expected a finite number > 0 and < 1"]),
    ("wrong_type_int", edit("resolution: 800", "resolution: many"), (), ConfigError,
     [r"InitialConditions:resolution = 'many'", r"expected an integer"]),
    ("wrong_type_override", BASE, ("SPH:h_tolerance=-1e-4",), ConfigError,
     [r"override 'SPH:h_tolerance=-1e-4'", r"SPH:h_tolerance = -1e-4:", r"expected a finite number > 0"]),
    ("missing_required_key", edit("  time_end:   0.2\n", ""), (), ConfigError,
     [r"TimeIntegration: missing required key 'time_end'"]),
    ("too_few_ghost_iterations", BASE, ("SPH:max_ghost_iterations=5",), ConfigError,
     [r"SPH:max_ghost_iterations = 5", r"> 10"]),
    ("dt_min_above_dt_max", edit("dt_min:     1e-7", "dt_min:     0.1"), (), ConfigError,
     [r"dt_min = 0\.1 must be <= dt_max = 0\.01"]),
    ("unknown_scheme", edit("name: traditional", "name: tradtional"), (), ConfigError,
     [r"Scheme:name = 'tradtional'", r"unknown scheme 'tradtional'", r"did you mean 'traditional'"]),
    ("unknown_kernel", edit("quartic_spline", "quartc_spline"), (), ConfigError,
     [r"SPH:kernel = 'quartc_spline'", r"one of .*'quartic_spline'"]),
    ("wendland_c6_in_1d", edit("quartic_spline", "wendland_c6"), (), KernelError,
     [r"'wendland_c6' is not defined in 1D", r"2D or 3D"]),
    ("wendland_c4_in_1d", edit("quartic_spline", "wendland_c4"), (), KernelError,
     [r"'wendland_c4' is not defined in 1D"]),
    ("box_too_small_for_kernel", edit("resolution: 800", "resolution: 8"), (), RunError,
     [r"kernel support of the initial smoothing lengths \(2\.39\d*\)", r"half the periodic box \(1\)",
      r"more particles or a larger box"]),
    ("box_too_small_ic_file", lambda d: from_file(ic_file(d, "small.hdf5", ics=good_ics(n=4, L=1.0))), (),
     RunError, [r"does not fit in half the periodic box \(0\.5\)"]),
    ("missing_ic_file", from_file("nowhere.hdf5"), (), InitialConditionsError,
     [r"IC file nowhere\.hdf5: file not found", r"InitialConditions:file_name"]),
    ("ic_file_not_hdf5", lambda d: (d / "ics.txt").write_text("x y z\n") and from_file("ics.txt"), (),
     InitialConditionsError, [r"ics\.txt: not an HDF5 file"]),
    ("ic_nan_position", lambda d: from_file(ic_file(d, "nan.hdf5", "Coordinates", (5, 0), np.nan)), (),
     InitialConditionsError, [r"nan\.hdf5", r"field 'x' is NaN or infinite for 1 particle\(s\), ids \[6\]"]),
    ("ic_negative_mass", lambda d: from_file(ic_file(d, "neg.hdf5", "Masses", 7, -1.0)), (),
     InitialConditionsError, [r"neg\.hdf5", r"field 'm' must be positive; 1 particle\(s\) are not, ids \[8\]"]),
    ("ic_zero_smoothing_length", lambda d: from_file(ic_file(d, "h0.hdf5", "SmoothingLength", 2, 0.0)), (),
     InitialConditionsError, [r"field 'h' must be positive", r"ids \[3\]"]),
    ("ic_missing_dataset", lambda d: _drop(d, "ParticleIDs") or from_file("noids.hdf5"), (),
     InitialConditionsError, [r"dataset 'PartType0/ParticleIDs' is missing"]),
]


def _drop(tmp_path, dataset):
    ic_file(tmp_path, "noids.hdf5")
    with h5py.File(tmp_path / "noids.hdf5", "r+") as f:
        del f["PartType0"][dataset]


@pytest.mark.parametrize("case,scene,overrides,error,fragments", CASES, ids=[c[0] for c in CASES])
def test_bad_scene_gives_its_error(tmp_path, case, scene, overrides, error, fragments):
    """The case's error class, one line, every fragment in the message, and a user error (CLI-clean)."""
    text = scene(tmp_path) if callable(scene) else scene
    with pytest.raises(error) as info:
        start(tmp_path, text, overrides)
    message = str(info.value)
    assert isinstance(info.value, USER_ERRORS), type(info.value)
    assert isinstance(info.value, (ConfigError, InitialConditionsError, KernelError, RuntimeError))
    assert "\n" not in message, message
    for fragment in fragments:
        assert re.search(fragment, message), (fragment, message)


def test_missing_scene_file(tmp_path):
    """A scene path that does not exist is a ConfigError naming it."""
    with pytest.raises(ConfigError, match=r"nowhere\.yml: cannot read"):
        load_scene(tmp_path / "nowhere.yml", scheme_lookup=get_scheme, problem_lookup=get_problem)


def test_good_ic_file_starts(tmp_path):
    """Control: the unmodified IC file of the catalogue starts (so each error is its edit's)."""
    sim = start(tmp_path, from_file(ic_file(tmp_path, "good.hdf5")))
    assert sim.particles.n == 64


def test_h_iteration_failure_is_a_clear_error(tmp_path):
    """A particle whose smoothing length cannot converge (isolated in an open box, so h_max = FLT_MAX
    and 30 doublings do not get there) stops the run with a RuntimeError naming the iteration limit
    and the particle, as SWIFT does, not with an unrelated exception."""
    ics = good_ics(n=1, L=10.0)
    ics.x[0, 0] = 3.0
    path = tmp_path / "iso.hdf5"
    write_ic_file(path, ics)
    sim = start(tmp_path, from_file("iso.hdf5") + "\n", ["InitialConditions:periodic=0"])
    with pytest.raises(RuntimeError, match=r"did not converge after 30 iterations.*ids \[1\]"):
        sim.run()
