"""Tests of sphcore.config: scene files are validated before a run, with one-line, specific errors.

The scheme and problem registries are replaced by small fakes, so these tests only exercise the
loader's contract with them (``scheme_lookup`` / ``problem_lookup``).
"""

import dataclasses
from pathlib import Path
import re
import types
import warnings

import pytest
import yaml

from sphcore.config import (REQUIRED, SECTIONS, SWIFT_UNSIMULATED_SECTIONS, ConfigError,
                            ConfigWarning, ParamSpec, Scene, load_scene, parse_override)


# ---------------------------------------------------------------------------------------------
# fakes of the scheme and problem registries

class UnknownName(KeyError):
    """What a registry raises for a name it does not know."""


SCHEMES = {
    "traditional": types.SimpleNamespace(
        name="traditional", parameters=(ParamSpec("viscosity_alpha", float, 0.8, minimum=0.0),)),
    "sphenix": types.SimpleNamespace(
        name="sphenix", parameters=(ParamSpec("viscosity_alpha", float, 0.1, minimum=0.0),
                                    ParamSpec("diffusion_beta", float, 1.0, minimum=0.0))),
}


@dataclasses.dataclass(frozen=True)
class ProblemParameter:
    """A problem module's own parameter class (not ParamSpec): converted by attribute."""
    name: str
    type: type
    default: object
    doc: str = ""
    choices: tuple = None
    minimum: float = None


PROBLEMS = {
    "sod_shock": types.SimpleNamespace(
        PARAMETERS=(ProblemParameter("num_on_side", int, 32, "particles per side", minimum=4),
                    ProblemParameter("rho_left", float, 1.0, "left density", minimum=0.0)),
        DIMENSIONS=(1, 3)),
    "square_test": types.SimpleNamespace(
        PARAMETERS=(ProblemParameter("density_contrast", float, 4.0),), DIMENSIONS=(2,)),
}


def scheme_lookup(name):
    """The fake scheme registry: a scheme object, or UnknownName."""
    try:
        return SCHEMES[name]
    except KeyError:
        raise UnknownName(f"unknown scheme {name!r} (known: {', '.join(SCHEMES)})") from None


def problem_lookup(name):
    """The fake problem registry: a problem module, or UnknownName."""
    try:
        return PROBLEMS[name]
    except KeyError:
        raise UnknownName(f"unknown generator {name!r} (known: {', '.join(PROBLEMS)})") from None


#: The SPH keys of every fake scheme (what sphcore.scenes.load gives from the registry).
SCHEME_KEYS = {p.name for s in SCHEMES.values() for p in s.parameters}


def load(path, overrides=(), scheme=None):
    """load_scene with the fake registries (default scheme "traditional"), turning ConfigWarnings off."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scene(path, overrides, scheme, scheme_lookup=scheme_lookup,
                          problem_lookup=problem_lookup, default_scheme="traditional",
                          scheme_keys=SCHEME_KEYS)


# ---------------------------------------------------------------------------------------------
# scenes

GOOD = {
    "TimeIntegration": {"time_end": 0.2, "dt_min": 1e-7, "dt_max": 1e-2},
    "Snapshots": {"basename": "sod", "delta_time": 0.05},
    "Statistics": {"delta_time": 1e-2},
    "SPH": {"resolution_eta": 1.2348, "CFL_condition": 0.1},
    "InitialConditions": {"generator": "sod_shock", "num_on_side": 16},
}

# A SWIFT hydro-test parameter file, as SWIFT users write it.
SWIFT_SOD = """\
InternalUnitSystem:
  UnitMass_in_cgs:     1   # Grams
  UnitLength_in_cgs:   1   # Centimeters
  UnitVelocity_in_cgs: 1   # Centimeters per second
  UnitCurrent_in_cgs:  1   # Amperes
  UnitTemp_in_cgs:     1   # Kelvin
TimeIntegration:
  time_begin: 0.
  time_end:   0.2
  dt_min:     1e-7
  dt_max:     1e-2
Snapshots:
  basename:   sodShock
  time_first: 0.
  delta_time: 0.2
  compression: 1
Statistics:
  delta_time: 1e-2
SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
InitialConditions:
  file_name: ./sodShock.hdf5
  periodic:  1
EAGLEChemistry:
  init_abundance_metal: 0.014
EAGLECooling:
  dir_name: ./coolingtables/
"""

DELETE = object()


def scene_text(patch=None):
    """GOOD as YAML, with ``{"Section:key": value}`` set (``DELETE`` removes) and
    ``{"Section": value}`` replacing (or deleting) a whole section."""
    data = {section: dict(keys) for section, keys in GOOD.items()}
    for where, value in (patch or {}).items():
        section, _, key = where.partition(":")
        target = data if not key else data.setdefault(section, {})
        name = key or section
        if value is DELETE:
            target.pop(name, None)
        else:
            target[name] = value
    return yaml.safe_dump(data, sort_keys=False)


@pytest.fixture
def write(tmp_path):
    """Write text to tmp_path/scene.yml and return its path."""
    def _write(text, name="scene.yml"):
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path
    return _write


# ---------------------------------------------------------------------------------------------
# good scenes

def test_good_scene_resolves_with_defaults(write):
    """A minimal scene gets every documented default (time-line and
    temperature floor), the default scheme with its parameters, and the generator's defaults."""
    scene = load(write(scene_text()))
    assert isinstance(scene, Scene)
    assert scene.scheme_name == "traditional"
    assert scene.get("Scheme", "name") == "traditional"
    assert scene.sections["InternalUnitSystem"] == {
        f"Unit{u}_in_cgs": 1.0 for u in ("Mass", "Length", "Velocity", "Current", "Temp")}
    assert scene.sections["TimeIntegration"] == {
        "time_begin": 0.0, "time_end": 0.2, "dt_min": 1e-7, "dt_max": 1e-2,
        "global_timestep": False, "time_step_limiter": True}
    assert scene.sections["Statistics"] == {
        "delta_time": 1e-2, "time_first": 0.0, "energy_file_name": "statistics",
        "timestep_file_name": "timesteps"}
    sph = scene.sections["SPH"]
    assert sph == {
        "resolution_eta": 1.2348, "CFL_condition": 0.1, "h_tolerance": 1e-4,
        "h_max": 3.4028235e38, "h_min_ratio": 0.0, "max_volume_change": 1.4,
        "max_ghost_iterations": 30, "minimal_temperature": 0.0, "initial_temperature": 0.0,
        "H_mass_fraction": 0.752, "H_ionization_temperature": 1e4,
        "use_mass_weighted_num_ngb": False, "kernel": "quartic_spline",
        "adiabatic_index": 5.0 / 3.0, "viscosity_alpha": 0.8}
    assert type(sph["max_ghost_iterations"]) is int
    assert scene.sections["InitialConditions"] == {
        "generator": "sod_shock", "dimension": 3, "periodic": True,
        "smoothing_length_scaling": 1.0, "replicate": 1, "shift": (0.0, 0.0, 0.0),
        "remap_ids": False, "cleanup_h_factors": False, "cleanup_velocity_factors": False,
        "cleanup_smoothing_lengths": False, "generate_gas_in_ics": False,
        "num_on_side": 16, "rho_left": 1.0}
    assert scene.warnings == []


def test_swift_parameter_file_runs_with_warnings(write):
    """SWIFT's SodShock_3D parameter file loads as it is: '1e-7' is a number, 'periodic: 1' a
    bool; EAGLE sections and Snapshots:compression give warnings (with the line), not errors, and
    every key they hold is listed as unused with the reason."""
    path = write(SWIFT_SOD)
    with pytest.warns(ConfigWarning) as record:
        scene = load_scene(path, scheme_lookup=scheme_lookup, problem_lookup=problem_lookup,
                           default_scheme="traditional", scheme_keys=SCHEME_KEYS)
    assert scene.get("TimeIntegration", "dt_min") == 1e-7
    assert type(scene.get("TimeIntegration", "dt_min")) is float
    assert scene.get("InitialConditions", "periodic") is True
    assert scene.get("InitialConditions", "file_name") == "./sodShock.hdf5"
    assert "dimension" not in scene.sections["InitialConditions"]
    assert "compression" not in scene.sections["Snapshots"]
    assert len(scene.warnings) == 3
    assert [str(w.message) for w in record] == scene.warnings
    assert any("'EAGLECooling'" in w and "does not simulate" in w for w in scene.warnings)
    assert f"{path}:16: Snapshots:compression = 1: SWIFT parameter not implemented here; ignored" \
        in scene.warnings
    assert scene.unused == {
        ("Snapshots", "compression"): ("1", "SWIFT parameter not implemented here"),
        ("EAGLEChemistry", "init_abundance_metal"): ("0.014", "SWIFT module not simulated here"),
        ("EAGLECooling", "dir_name"): ("./coolingtables/", "SWIFT module not simulated here")}


@pytest.mark.parametrize("section", sorted(SWIFT_UNSIMULATED_SECTIONS))
def test_every_unsimulated_swift_section_is_a_warning(write, section):
    """Each SWIFT module section we do not simulate is accepted with one warning, whatever it
    holds, and is left out of the resolved scene."""
    scene = load(write(scene_text({section: {"anything": "[1, 2]", "other": "text"}})))
    assert len(scene.warnings) == 1 and repr(section) in scene.warnings[0]
    assert section not in scene.sections


def test_swift_sph_keys_of_other_schemes_are_ignored_with_a_warning(write):
    """SWIFT's SPH keys of another scheme (diffusion_beta under traditional) warn; the same key
    is a real parameter under a scheme that declares it."""
    path = write(scene_text({"SPH:diffusion_beta": 0.5}))
    scene = load(path)
    assert "diffusion_beta" not in scene.sections["SPH"]
    assert any("SPH:diffusion_beta = 0.5" in w for w in scene.warnings)
    scene = load(path, scheme="sphenix")
    assert scene.get("SPH", "diffusion_beta") == 0.5 and scene.warnings == []


@pytest.mark.parametrize("text, value", [
    ("1e-7", 1e-7), ("1E+3", 1e3), ("2", 2.0), ("0.5", 0.5), ("'3e2'", 300.0)])
def test_numbers_as_swift_writes_them(write, text, value):
    """Floats may be written as ints, with exponents and in quotes, as SWIFT reads them."""
    path = write(scene_text().replace("resolution_eta: 1.2348", f"resolution_eta: {text}"))
    eta = load(path).get("SPH", "resolution_eta")
    assert eta == value and type(eta) is float


@pytest.mark.parametrize("text, value", [
    ("0", False), ("1", True), ("true", True), ("false", False), ("'1'", True), ("'False'", False)])
def test_bools_as_swift_writes_them(write, text, value):
    """SWIFT writes bools as 0/1; YAML's true/false and their quoted forms also work."""
    path = write(scene_text() + f"  periodic: {text}\n")
    assert load(path).get("InitialConditions", "periodic") is value


def test_ints_accept_integral_floats_and_strings(write):
    """An int key accepts 40.0 and '40' (SWIFT reads numbers from text) but stays an int."""
    for text in ("40.0", "'40'", "4e1"):
        path = write(scene_text().replace("num_on_side: 16", f"num_on_side: {text}"))
        value = load(path).get("InitialConditions", "num_on_side")
        assert value == 40 and type(value) is int


# ---------------------------------------------------------------------------------------------
# overrides and the scheme name

def test_overrides_in_both_forms(write):
    """--set Section:key=value and SWIFT's -P Section:key:value both override the file, with the
    value text typed by the parameter that reads it, and may set a key the file does not have."""
    scene = load(write(scene_text()), ["SPH:CFL_condition=0.2", "TimeIntegration:dt_max:0.001",
                                       "SPH:kernel=wendland_c2", "Snapshots:time_first = 0.1",
                                       "InitialConditions:periodic=0"])
    assert scene.get("SPH", "CFL_condition") == 0.2
    assert scene.get("TimeIntegration", "dt_max") == 0.001
    assert scene.get("SPH", "kernel") == "wendland_c2"
    assert scene.get("Snapshots", "time_first") == 0.1
    assert scene.get("InitialConditions", "periodic") is False


def test_override_creates_a_missing_section(write):
    """An override may supply a section the file lacks (here all of Statistics)."""
    path = write(scene_text({"Statistics": DELETE}))
    assert load(path, ["Statistics:delta_time=0.5"]).get("Statistics", "delta_time") == 0.5


@pytest.mark.parametrize("text, expected", [
    ("SPH:resolution_eta=1.2", ("SPH", "resolution_eta", "1.2")),
    ("SPH:resolution_eta:1.2", ("SPH", "resolution_eta", "1.2")),
    ("Snapshots:basename=out", ("Snapshots", "basename", "out")),
    ("InitialConditions:file_name:C:/ics/a.hdf5",
     ("InitialConditions", "file_name", "C:/ics/a.hdf5")),
    ("Scheme:name=sphenix", ("Scheme", "name", "sphenix")),
    ("InitialConditions:periodic=true", ("InitialConditions", "periodic", "true")),
    ("SPH:resolution_eta = 1.2\t", ("SPH", "resolution_eta", "1.2")),
])
def test_parse_override(text, expected):
    """parse_override splits at the first ':' and then the first '=' or ':'; the value is text."""
    assert parse_override(text) == expected


@pytest.mark.parametrize("text", ["SPH", "SPH:resolution_eta", ":key=1", "SPH:=1", "SPH:kernel="])
def test_parse_override_rejects_malformed(text):
    """A malformed override is a ConfigError that names it and the expected form."""
    with pytest.raises(ConfigError, match="override"):
        parse_override(text)


def test_override_errors_name_the_override(write):
    """A bad overridden value or unknown overridden key is reported against the override, and a
    failed check across keys says that overrides took part."""
    path = write(scene_text())
    with pytest.raises(ConfigError) as exc:
        load(path, ["SPH:resolution_eta=abc"])
    assert str(exc.value) == ("override 'SPH:resolution_eta=abc': SPH:resolution_eta = 'abc': "
                              "expected a finite number > 0")
    with pytest.raises(ConfigError) as exc:
        load(path, ["SPH:resolution_etta=1"])
    assert str(exc.value) == ("override 'SPH:resolution_etta=1': SPH: unknown key "
                              "'resolution_etta' (did you mean 'resolution_eta'?)")
    with pytest.raises(ConfigError, match=r"^override 'TimeIntegraton:dt_min=1': unknown section "
                                          r"'TimeIntegraton' \(did you mean 'TimeIntegration'\?\)"):
        load(path, ["TimeIntegraton:dt_min=1"])
    with pytest.raises(ConfigError) as exc:
        load(path, ["TimeIntegration:dt_min:0.1"])
    assert str(exc.value) == (f"{path} with overrides: TimeIntegration: dt_min = 0.1 must be "
                              "<= dt_max = 0.01")


def test_scheme_precedence(write):
    """--scheme wins over Scheme:name, which wins over the default; the scheme's keys join SPH."""
    plain = write(scene_text(), "plain.yml")
    named = write(scene_text({"Scheme": {"name": "sphenix"}}), "named.yml")
    assert load(plain).scheme_name == "traditional"
    assert load(named).scheme_name == "sphenix"
    assert load(named).get("SPH", "viscosity_alpha") == 0.1
    assert load(named, scheme="traditional").scheme_name == "traditional"
    assert load(plain, ["Scheme:name=sphenix"]).scheme_name == "sphenix"
    assert load(plain, scheme="sphenix").get("Scheme", "name") == "sphenix"
    scene = load_scene(plain, scheme_lookup=scheme_lookup, problem_lookup=problem_lookup,
                       default_scheme="sphenix")
    assert scene.scheme_name == "sphenix"


def test_flat_and_round_trip(write, tmp_path):
    """flat() gives every 'Section:key'; to_yaml() reloads to the same scene with no warnings."""
    scene = load(write(SWIFT_SOD), ["SPH:kernel=cubic_spline"], scheme="sphenix")
    flat = scene.flat()
    assert flat["SPH:kernel"] == "cubic_spline" and flat["Scheme:name"] == "sphenix"
    assert len(flat) == sum(len(keys) for keys in scene.sections.values())
    again = load(write(scene.to_yaml(), "resolved.yml"))
    assert again.sections == scene.sections and again.warnings == []


# ---------------------------------------------------------------------------------------------
# the catalogue of bad scenes: each gives its own error

BAD_TEXT = [  # (id, file text, expected message after the path)
    ("line-without-colon", "SPH:\n  resolution_eta: 1.2\n  CFL_condition 0.1\n",
     r":3: invalid line 'CFL_condition 0.1': expected 'Section:' or an indented 'key: value'$"),
    ("section-as-value", "InitialConditions: [1, 2\nTimeIntegration: {}\n",
     r":1: InitialConditions = '\[1, 2': expected a mapping of key: value$"),
    ("duplicate-key", "SPH:\n  resolution_eta: 1.2\n  resolution_eta: 1.3\n",
     r":3: duplicate key 'SPH:resolution_eta' \(first at line 2\)$"),
    ("duplicate-key-tab", "SPH:\n  resolution_eta: 1.2\n  resolution_eta:\t1.3\n",
     r":3: duplicate key 'SPH:resolution_eta'"),
    ("duplicate-section", "SPH:\n  resolution_eta: 1.2\nTimeIntegration:\n  dt_min: 1\n"
     "SPH:\n  CFL_condition: 0.1\n", r":5: section 'SPH' is given twice \(first at line 1\)$"),
    ("key-without-value", "SPH:\n  resolution_eta:\n", r":2: SPH:resolution_eta has no value"),
    ("uneven-indentation", "SPH:\n  resolution_eta: 1.2\n    CFL_condition: 0.1\n",
     r":3: 'CFL_condition' is indented by 4 characters, the keys above it in SPH by 2$"),
    ("indented-outside-section", "  resolution_eta: 1.2\n", r":1: indented line .* outside a section"),
    ("list-at-top", "- SPH\n- TimeIntegration\n", r":1: invalid line '- SPH'"),
    ("scalar-at-top", "just text\n", r":1: invalid line 'just text'"),
    ("empty-file", "", r": empty file"),
    ("comments-only", "# nothing here\n", r": empty file"),
]

BAD_PATCH = [  # (id, patch of GOOD, expected message after the path)
    ("unknown-section-near-miss", {"TimeIntegation": {"dt_min": 1}},
     r": unknown section 'TimeIntegation' \(did you mean 'TimeIntegration'\?\)"),
    ("unknown-section-wrong-case", {"sph": {}},
     r": unknown section 'sph' \(did you mean 'SPH'\?\)"),
    ("unknown-key-near-miss", {"SPH:resolution_etta": 1.2},
     r": SPH: unknown key 'resolution_etta' \(did you mean 'resolution_eta'\?\)"),
    ("section-not-mapping", {"SPH": 3}, r": SPH = 3: expected a mapping of key: value"),
    ("wrong-type-number", {"SPH:resolution_eta": "abc"},
     r": SPH:resolution_eta = 'abc': expected a finite number > 0$"),
    ("wrong-type-nan", {"SPH:resolution_eta": "nan"},
     r": SPH:resolution_eta = nan: expected a finite number > 0$"),
    ("wrong-type-list", {"TimeIntegration:time_end": "[1, 2]"},
     r": TimeIntegration:time_end = '\[1, 2\]': expected a finite number$"),
    ("wrong-type-bool-as-number", {"SPH:CFL_condition": True},
     r": SPH:CFL_condition = 'true': expected a finite number > 0 and < 1$"),
    ("wrong-type-int-as-float-text", {"SPH:max_ghost_iterations": "3O"},
     r": SPH:max_ghost_iterations = '3O': expected an integer > 10 and <= 10000$"),
    ("wrong-type-bool", {"InitialConditions:periodic": 2},
     r": InitialConditions:periodic = 2: expected a boolean \(0, 1, true or false\)$"),
    ("wrong-type-int", {"SPH:max_ghost_iterations": 30.5},
     r": SPH:max_ghost_iterations = 30.5: expected an integer > 10 and <= 10000$"),
    ("null-value", {"SPH:CFL_condition": None}, r": SPH:CFL_condition = 'null': expected"),
    ("out-of-range-cfl", {"SPH:CFL_condition": 1.5},
     r": SPH:CFL_condition = 1.5: expected a finite number > 0 and < 1$"),
    ("out-of-range-ghost-iterations", {"SPH:max_ghost_iterations": 10},
     r": SPH:max_ghost_iterations = 10: expected an integer > 10 and <= 10000$"),
    ("out-of-range-negative-temperature", {"SPH:minimal_temperature": -1.0},
     r": SPH:minimal_temperature = -1.0: expected a finite number >= 0$"),
    ("out-of-range-gamma", {"SPH:adiabatic_index": 1},
     r": SPH:adiabatic_index = 1: expected a finite number > 1$"),
    ("out-of-range-scheme-parameter", {"SPH:viscosity_alpha": -0.1},
     r": SPH:viscosity_alpha = -0.1: expected a finite number >= 0$"),
    ("out-of-range-generator-parameter", {"InitialConditions:num_on_side": 2},
     r": InitialConditions:num_on_side = 2: expected an integer >= 4$"),
    ("missing-required-key", {"TimeIntegration:dt_min": DELETE},
     r": TimeIntegration: missing required key 'dt_min' \(smallest allowed time-step"),
    ("missing-section", {"SPH": DELETE}, r": SPH: missing required key 'resolution_eta'"),
    ("both-file-and-generator", {"InitialConditions:file_name": "ics.hdf5"},
     r": InitialConditions: give exactly one of 'file_name' .* or 'generator' .*; found both"),
    ("neither-file-nor-generator", {"InitialConditions:generator": DELETE},
     r": InitialConditions: give exactly one of .*; found neither"),
    ("unknown-scheme", {"Scheme": {"name": "sphenx"}},
     r": Scheme:name = 'sphenx': unknown scheme 'sphenx' \(known: traditional, sphenix\)"),
    ("unknown-scheme-key", {"Scheme": {"nmae": "sphenix"}},
     r": Scheme: unknown key 'nmae' \(did you mean 'name'\?\)"),
    ("unknown-generator", {"InitialConditions:generator": "sod_shok"},
     r": InitialConditions:generator = 'sod_shok': unknown generator 'sod_shok' \(known: "),
    ("generator-a-number", {"InitialConditions:generator": 3},
     r": InitialConditions:generator = '3': unknown generator '3'"),
    ("unknown-kernel", {"SPH:kernel": "gaussian"},
     r": SPH:kernel = 'gaussian': expected one of 'cubic_spline', 'quartic_spline', "),
    ("dimension-not-in-generator", {"InitialConditions:dimension": 2},
     r": InitialConditions:dimension = 2: generator 'sod_shock' supports 1, 3$"),
    ("dimension-out-of-range", {"InitialConditions:dimension": 4},
     r": InitialConditions:dimension = 4: expected one of 1, 2, 3$"),
    ("dt-min-above-dt-max", {"TimeIntegration:dt_min": 0.1},
     r": TimeIntegration: dt_min = 0.1 must be <= dt_max = 0.01$"),
    ("dt-max-above-run-length", {"TimeIntegration:dt_max": 0.5},
     r": TimeIntegration: dt_max = 0.5 must be <= time_end - time_begin = 0.2$"),
    ("end-before-begin", {"TimeIntegration:time_begin": 0.3},
     r": TimeIntegration: time_end = 0.2 must be later than time_begin = 0.3$"),
    ("dt-min-below-time-base", {"TimeIntegration:dt_min": 1e-30},
     r": TimeIntegration: dt_min = 1e-30 is below the time-line resolution"),
    ("initial-below-minimal-temperature",
     {"SPH:minimal_temperature": 1e4, "SPH:initial_temperature": 100},
     r": SPH: initial_temperature = 100 is below minimal_temperature = 10000$"),
]


@pytest.mark.parametrize("text, expected", [c[1:] for c in BAD_TEXT], ids=[c[0] for c in BAD_TEXT])
def test_bad_file_text_gives_its_error(write, text, expected):
    """Unreadable YAML and non-mapping files give a one-line error with the file (and line)."""
    path = write(text)
    with pytest.raises(ConfigError) as exc:
        load(path)
    message = str(exc.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    assert re.search(expected, message[len(str(path)):]), message


@pytest.mark.parametrize("patch, expected", [c[1:] for c in BAD_PATCH],
                         ids=[c[0] for c in BAD_PATCH])
def test_bad_scene_gives_its_error(write, patch, expected):
    """Each bad scene gives a one-line ConfigError naming the file, section, key, bad value and
    what is allowed."""
    path = write(scene_text(patch))
    with pytest.raises(ConfigError) as exc:
        load(path)
    message = str(exc.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ") or message.startswith(f"{path}:"), message
    assert re.search(expected, message[len(str(path)):]), message


def test_brief_examples_verbatim(write):
    """The two messages quoted in the design brief come out exactly."""
    for patch, tail in [
            ({"SPH:resolution_eta": "abc"},
             "SPH:resolution_eta = 'abc': expected a finite number > 0"),
            ({"SPH:resolution_etta": 1.2},
             "SPH: unknown key 'resolution_etta' (did you mean 'resolution_eta'?)")]:
        path = write(scene_text(patch))
        with pytest.raises(ConfigError) as exc:
            load(path)
        assert re.fullmatch(rf"{re.escape(str(path))}:\d+: {re.escape(tail)}", str(exc.value))


def test_unknown_scheme_from_command_line(write):
    """An unknown --scheme is reported against --scheme and Scheme:name."""
    with pytest.raises(ConfigError, match=r"^--scheme: Scheme:name = 'anarchy': unknown scheme"):
        load(write(scene_text()), scheme="anarchy")


def test_missing_file(tmp_path):
    """A file that does not exist is a ConfigError naming it."""
    path = tmp_path / "nope.yml"
    with pytest.raises(ConfigError, match="cannot read"):
        load(path)


def test_two_dimensional_generator_defaults_to_its_dimension(write):
    """A generator without 3 in DIMENSIONS gets its largest dimension when none is given."""
    path = write(scene_text({"InitialConditions": {"generator": "square_test"}}))
    scene = load(path)
    assert scene.get("InitialConditions", "dimension") == 2
    assert scene.get("InitialConditions", "density_contrast") == 4.0


def test_generator_parameter_without_default_is_required(write):
    """A problem parameter whose default is another module's sentinel is required."""
    PROBLEMS["needs_seed"] = types.SimpleNamespace(
        PARAMETERS=(ProblemParameter("seed", int, object()),), DIMENSIONS=(3,))
    try:
        path = write(scene_text({"InitialConditions": {"generator": "needs_seed"}}))
        with pytest.raises(ConfigError, match="missing required key 'seed'"):
            load(path)
        assert load(path, ["InitialConditions:seed=7"]).get("InitialConditions", "seed") == 7
    finally:
        del PROBLEMS["needs_seed"]


# ---------------------------------------------------------------------------------------------
# ParamSpec and plugin mistakes

def test_paramspec_rejects_bad_definitions():
    """A plugin's bad parameter definition is a TypeError at import, not a user ConfigError."""
    with pytest.raises(TypeError, match="type must be"):
        ParamSpec("x", list)
    with pytest.raises(TypeError, match="default 0.0 is not a finite number > 0"):
        ParamSpec("x", float, 0.0, minimum=0.0, exclusive_minimum=True)
    assert ParamSpec("x", float).required and ParamSpec("x", float).default is REQUIRED
    default = ParamSpec("x", float, 1).default
    assert default == 1.0 and type(default) is float


def test_scheme_may_not_redefine_builtin_sph_keys(write):
    """A scheme parameter with the name of a built-in SPH key is a plugin error (TypeError)."""
    SCHEMES["clash"] = types.SimpleNamespace(name="clash",
                                             parameters=(ParamSpec("kernel", str, "x"),))
    try:
        with pytest.raises(TypeError, match="redefines the built-in key SPH:kernel"):
            load(write(scene_text()), scheme="clash")
    finally:
        del SCHEMES["clash"]


def test_schema_section_names_are_swift_names():
    """The sections used here are SWIFT's names plus our Scheme, and none is also 'unsimulated'."""
    assert list(SECTIONS) == ["InternalUnitSystem", "TimeIntegration", "Snapshots", "Statistics",
                              "SPH", "InitialConditions", "Scheme", "Output", "Restarts"]
    assert not set(SECTIONS) & SWIFT_UNSIMULATED_SECTIONS


# ---------------------------------------------------------------------------------------------
# property tests: nothing but a Scene or a ConfigError comes out

try:
    from hypothesis import given, settings, strategies as st
except ImportError:  # the property tests below are skipped
    st = None


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """One file rewritten by each example (hypothesis dislikes function-scoped fixtures)."""
    return tmp_path_factory.mktemp("hypothesis") / "scene.yml"


def assert_scene_or_config_error(path, overrides=()):
    """load() returns a Scene or raises a one-line ConfigError, nothing else."""
    try:
        assert isinstance(load(path, overrides), Scene)
    except ConfigError as exc:
        assert "\n" not in str(exc)


if st is None:
    def test_property_tests_need_hypothesis():
        """Placeholder that reports the property tests as skipped without hypothesis."""
        pytest.importorskip("hypothesis")
else:
    scalars = (st.none() | st.booleans() | st.integers() | st.floats()
               | st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12))
    values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=3)
                          | st.dictionaries(st.text(max_size=6), inner, max_size=3), max_leaves=8)
    # a one-line value: what a SWIFT parameter file can hold
    flat_values = scalars.filter(lambda v: not isinstance(v, str) or "\n" not in v)
    known_sections = st.sampled_from([*SECTIONS, "Gravity", "Sph"])
    known_keys = st.sampled_from(sorted({p.name for s in SECTIONS.values() for p in s.params}
                                        | {"file_name", "generator", "dimension", "num_on_side",
                                           "compression", "viscosity_alpha", "name"}))
    yaml_chars = st.sampled_from(list(":-[]{},#&*!|>'\"%@` \n\t") + list("abcSPH019.e"))

    @settings(max_examples=200, deadline=None)
    @given(text=st.text(yaml_chars, max_size=80) | st.text(max_size=80))
    def test_random_text_gives_scene_or_config_error(scratch, text):
        """Arbitrary YAML-ish text is never anything but a Scene or a one-line ConfigError."""
        scratch.write_text(text, encoding="utf-8")
        assert_scene_or_config_error(scratch)

    @settings(max_examples=200, deadline=None)
    @given(data=st.dictionaries(st.text(max_size=8) | known_sections, values, max_size=6))
    def test_random_nested_dicts_give_scene_or_config_error(scratch, data):
        """Arbitrary nested mappings are never anything but a Scene or a one-line ConfigError."""
        scratch.write_text(yaml.safe_dump(data), encoding="utf-8")
        assert_scene_or_config_error(scratch)

    @settings(max_examples=300, deadline=None)
    @given(changes=st.lists(st.tuples(known_sections, known_keys, flat_values | st.just(DELETE)),
                            max_size=4),
           overrides=st.lists(st.text(max_size=20)
                              | st.builds("{}:{}={}".format, known_sections, known_keys,
                                          st.text(max_size=6)),
                              max_size=2))
    def test_mutated_good_scenes_give_scene_or_config_error(scratch, changes, overrides):
        """A valid scene with random keys set, removed or overridden is a Scene or a ConfigError."""
        patch = {f"{section}:{key}": value for section, key, value in changes}
        scratch.write_text(scene_text(patch), encoding="utf-8")
        assert_scene_or_config_error(scratch, overrides)


# ---------------------------------------------------------------------------------------------
# keys nothing reads, SWIFT's InitialConditions options and the used-parameter file

def test_section_no_swift_module_reads_is_unused_with_a_warning(write):
    """A section that no SWIFT module reads and that is no near miss of a section used here warns
    and its keys are listed as unused (SWIFT ignores it too)."""
    scene = load(write(scene_text({"Wibble": {"a": 1}})))
    assert scene.unused == {("Wibble", "a"): ("1", "read by no SWIFT module")}
    assert any("section 'Wibble' is read by no SWIFT module; ignored" in w for w in scene.warnings)


def test_key_no_swift_module_reads_is_unused_with_a_warning(write):
    """A key that is no near miss of a key used here (SWIFT's obsolete SPH:delta_neighbours, or
    InitialConditions:dimension with an IC file) warns and is listed as unused, read by nothing."""
    scene = load(write(scene_text({"SPH:delta_neighbours": 0.1})))
    assert scene.unused == {("SPH", "delta_neighbours"): ("0.1", "read by no SWIFT module")}
    assert any("SPH:delta_neighbours = 0.1: no SWIFT module reads this key" in w
               for w in scene.warnings)
    scene = load(write(scene_text({"InitialConditions": {"file_name": "a.hdf5", "dimension": 3}})))
    assert ("InitialConditions", "dimension") in scene.unused


def test_initial_conditions_options(write):
    """replicate, shift (SWIFT's array) and remap_ids are read; a shift of the wrong length or a
    cosmological clean-up flag is refused by name."""
    scene = load(write(scene_text({"InitialConditions:replicate": 2,
                                   "InitialConditions:shift": "[0.5, 0, 1e-1]",
                                   "InitialConditions:remap_ids": 1})))
    ic = scene.sections["InitialConditions"]
    assert ic["replicate"] == 2 and ic["shift"] == (0.5, 0.0, 0.1) and ic["remap_ids"] is True
    with pytest.raises(ConfigError, match=r"InitialConditions:shift = '\[1, 2\]': expected an array "
                                          r"of 3 items \[a, b, \.\.\.\], each a finite number$"):
        load(write(scene_text({"InitialConditions:shift": "[1, 2]"})))
    with pytest.raises(ConfigError, match=r"InitialConditions: cleanup_h_factors = 1 \(remove "
                                          r"GADGET's h-factors .*\) is for cosmological ICs"):
        load(write(scene_text({"InitialConditions:cleanup_h_factors": 1})))


def test_used_and_unused_parameter_files(write):
    """to_yaml() is SWIFT's used-parameter file: the scene's own texts for the keys it gave,
    exact defaults for the rest (floats to the last bit), reading back to the same sections;
    unused_yaml() lists the unused keys with their reasons."""
    scene = load(write(SWIFT_SOD), ["SPH:h_tolerance=3e-5"], scheme="sphenix")
    used = scene.to_yaml(header=("code version: test",))
    assert used.startswith("---\n\n# used parameter file\n# code version: test\n")
    assert "  dt_min:" in used and " 1e-7\n" in used           # as the file gave it
    assert " 1.6666666666666667\n" in used                       # the default gamma, exactly
    assert "  name:" in used and "sphenix" in used
    assert "compression" not in used
    again = load(write(used, "used_parameters.yml"))
    assert again.sections == scene.sections and again.unused == {}
    unused = scene.unused_yaml()
    assert "\nSnapshots:\n  compression: 1  # SWIFT parameter not implemented here\n" in unused
    assert "\nEAGLECooling:\n  dir_name: ./coolingtables/  # SWIFT module not simulated here\n" \
        in unused


def test_swift_sedov_3d_file_loads_as_it_comes():
    """SWIFT's own SedovBlast_3D/sedov.yml (a tab after 'buffer_scale:', comments, 5e-2) loads:
    its values are read, Snapshots:compression and the CSDS section are listed as unused."""
    path = Path(__file__).resolve().parents[1] / "data/swift_hydrotests/SedovBlast_3D/sedov.yml"
    scene = load(path)
    assert scene.get("TimeIntegration", "time_end") == 0.05
    assert scene.get("InitialConditions", "smoothing_length_scaling") == 3.33
    assert scene.get("InitialConditions", "file_name") == "./sedov.hdf5"
    assert scene.unused[("CSDS", "buffer_scale")] == ("10", "SWIFT module not simulated here")
    assert ("Snapshots", "compression") in scene.unused
