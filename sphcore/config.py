"""Scene files: read a SWIFT-style YAML parameter file, validate it and fill in the defaults.

A scene is a YAML mapping of sections (``TimeIntegration``, ``SPH``, ``InitialConditions``, ...)
to mappings of keys, with SWIFT's section and key names so that a SWIFT parameter file for a hydro
test runs as it is. Everything is checked before a run starts, and every problem is reported as a
one-line :class:`ConfigError` naming the file (or the override), section, key, bad value and what
is allowed, e.g.::

    scene.yml: SPH:resolution_eta = 'abc': expected a finite number > 0
    scene.yml: SPH: unknown key 'resolution_etta' (did you mean 'resolution_eta'?)

Sections and keys of SWIFT that this package does not simulate or implement are accepted with a
:class:`ConfigWarning`. The hydro scheme adds its own keys to ``SPH`` and the problem generator its
own to ``InitialConditions``; both are found through lookup functions given by the caller, so this
module knows nothing about the registries.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import reprlib
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

import yaml

__all__ = [
    "REQUIRED",
    "SWIFT_UNSIMULATED_SECTIONS",
    "ConfigError",
    "ConfigWarning",
    "ParamSpec",
    "Scene",
    "Section",
    "SECTIONS",
    "load_scene",
    "parse_override",
]


class ConfigError(ValueError):
    """A scene file or override that cannot be run; the message is one line."""


class ConfigWarning(UserWarning):
    """A SWIFT section or key that is accepted but has no effect here."""


class _Required:
    """Type of the :data:`REQUIRED` sentinel."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()
"""Default of a parameter that the scene must give."""

_KINDS = {
    float: "a finite number",
    int: "an integer",
    bool: "a boolean (0, 1, true or false)",
    str: "a string",
}
_BOOL_WORDS = {"0": False, "1": True, "false": False, "true": True}

_repr = reprlib.Repr()
_repr.maxstring = _repr.maxother = 60


def _show(value: Any) -> str:
    """Short one-line repr of a value for error messages."""
    return _repr.repr(value)


def _to_number(value: Any, kind: type) -> float | int:
    """Convert ``value`` to a float or int, accepting numeric strings such as SWIFT's ``1e-7``.

    PyYAML (YAML 1.1) reads ``1e-7`` as a string, because its float pattern needs a dot and a
    signed exponent; SWIFT's parser reads it as a number, so we do too.
    """
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    if isinstance(value, str):
        try:
            value = int(value)
        except ValueError:
            value = float(value)
    if not isinstance(value, (int, float)):
        raise ValueError("not a number")
    if kind is float:
        value = float(value)  # OverflowError for huge ints
        if not math.isfinite(value):
            raise ValueError("not finite")
        return value
    if isinstance(value, float):
        if not value.is_integer():
            raise ValueError("not an integer")
        value = int(value)
    return value


def _to_bool(value: Any) -> bool:
    """Convert SWIFT's 0/1 or YAML's true/false (or their text) to a bool."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in _BOOL_WORDS:
        return _BOOL_WORDS[value.strip().lower()]
    raise ValueError("not a boolean")


@dataclass(frozen=True)
class ParamSpec:
    """One key of a section: its type, default (or :data:`REQUIRED`) and allowed values.

    ``type`` is one of ``float``, ``int``, ``bool`` or ``str``. ``minimum``/``maximum`` bound
    numbers (inclusive unless ``exclusive_minimum``/``exclusive_maximum``), ``choices`` lists the
    allowed values. A default of ``None`` means "optional, no value".
    """

    name: str
    type: type
    default: Any = REQUIRED
    doc: str = ""
    choices: tuple | None = None
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    c_name: str | None = None

    def __post_init__(self):
        if self.type not in _KINDS:
            raise TypeError(f"parameter {self.name!r}: type must be float, int, bool or str, "
                            f"not {self.type!r}")
        if self.choices is not None:
            object.__setattr__(self, "choices", tuple(self.choices))
        if self.default is not REQUIRED and self.default is not None:
            try:
                object.__setattr__(self, "default", self.coerce(self.default))
            except ValueError:
                raise TypeError(f"parameter {self.name!r}: default {self.default!r} is not "
                                f"{self.allowed()}") from None

    @property
    def required(self) -> bool:
        """True if the scene must give this key."""
        return self.default is REQUIRED

    def allowed(self) -> str:
        """What is allowed, in words: 'a finite number > 0', "one of 'a', 'b'"."""
        if self.choices is not None:
            return "one of " + ", ".join(map(repr, self.choices))
        bounds = []
        if self.minimum is not None:
            bounds.append(f"{'>' if self.exclusive_minimum else '>='} {self.minimum:g}")
        if self.maximum is not None:
            bounds.append(f"{'<' if self.exclusive_maximum else '<='} {self.maximum:g}")
        return " ".join([_KINDS[self.type], " and ".join(bounds)]).strip()

    def coerce(self, value: Any) -> Any:
        """Return ``value`` as this parameter's type; raise ValueError if it is not allowed."""
        if value is None and self.default is None:
            return None
        try:
            if self.type is bool:
                value = _to_bool(value)
            elif self.type is str:
                if not isinstance(value, str):
                    raise ValueError("not a string")
            else:
                value = _to_number(value, self.type)
        except (ValueError, OverflowError):
            raise ValueError(self.allowed()) from None
        if self.choices is not None and value not in self.choices:
            raise ValueError(self.allowed())
        if self.minimum is not None and (value < self.minimum or
                                         (self.exclusive_minimum and value == self.minimum)):
            raise ValueError(self.allowed())
        if self.maximum is not None and (value > self.maximum or
                                         (self.exclusive_maximum and value == self.maximum)):
            raise ValueError(self.allowed())
        return value


def _as_param_spec(obj: Any, dim: int | None = None) -> ParamSpec:
    """A :class:`ParamSpec` from any object with the same attributes (a plugin's own class).

    A dimension-dependent default (an object with ``default_for(dim)``) is taken for ``dim``.
    A missing default, or a default that is not a plain value (another module's "required"
    sentinel), makes the parameter required.
    """
    if isinstance(obj, ParamSpec):
        return obj
    if dim is not None and hasattr(obj, "default_for"):
        default = obj.default_for(dim)
    else:
        default = getattr(obj, "default", REQUIRED)
    if default is not None and not isinstance(default, (bool, int, float, str)):
        default = REQUIRED
    return ParamSpec(
        name=obj.name, type=obj.type, default=default, doc=getattr(obj, "doc", ""),
        choices=getattr(obj, "choices", None), minimum=getattr(obj, "minimum", None),
        maximum=getattr(obj, "maximum", None),
        exclusive_minimum=getattr(obj, "exclusive_minimum", False),
        exclusive_maximum=getattr(obj, "exclusive_maximum", False))


@dataclass(frozen=True)
class Section:
    """The schema of one section: its parameters and the SWIFT keys accepted but ignored."""

    name: str
    params: tuple[ParamSpec, ...]
    ignored: frozenset[str] = frozenset()

    def extended(self, extra: Iterable[Any], owner: str, dim: int | None = None) -> Section:
        """This section plus a plugin's parameters (which may not redefine built-in keys);
        ``dim`` selects dimension-dependent defaults."""
        extra = tuple(_as_param_spec(p, dim) for p in extra)
        names = {p.name for p in self.params}
        for p in extra:
            if p.name in names:
                raise TypeError(f"{owner} parameter {p.name!r} redefines the built-in key "
                                f"{self.name}:{p.name}")
            names.add(p.name)
        return dataclasses.replace(self, params=self.params + extra,
                                   ignored=self.ignored - names)


def _positive(name: str, doc: str, default: Any = REQUIRED) -> ParamSpec:
    """A float parameter that must be > 0."""
    return ParamSpec(name, float, default, doc, minimum=0.0, exclusive_minimum=True)


_UNITS = ("Mass", "Length", "Velocity", "Current", "Temp")
_KERNELS = ("cubic_spline", "quartic_spline", "quintic_spline",
            "wendland_c2", "wendland_c4", "wendland_c6")

SECTIONS: dict[str, Section] = {s.name: s for s in (
    Section("InternalUnitSystem", tuple(
        _positive(f"Unit{u}_in_cgs", f"internal unit of {u.lower()} in cgs", 1.0)
        for u in _UNITS)),
    Section("TimeIntegration", (
        ParamSpec("time_begin", float, 0.0, "start time (internal units)"),
        ParamSpec("time_end", float, REQUIRED, "end time (internal units)"),
        _positive("dt_min", "smallest allowed time-step (internal units)"),
        _positive("dt_max", "largest allowed time-step (internal units)"),
        ParamSpec("global_timestep", bool, False, "all particles on the smallest step (testing)"),
        ParamSpec("time_step_limiter", bool, True,
                  "keep neighbours within 2 time-bins and wake up inactive ones (SWIFT --limiter)"),
    ), ignored=frozenset({"max_dt_RMS_factor"})),
    Section("Snapshots", (
        ParamSpec("basename", str, REQUIRED, "common part of the snapshot file names"),
        ParamSpec("time_first", float, 0.0, "time of the first snapshot (internal units)"),
        _positive("delta_time", "time between snapshots (internal units)"),
    ), ignored=frozenset(
        {"subdir", "scale_factor_first", "invoke_stf", "invoke_fof", "invoke_ps", "compression",
         "distributed", "lustre_OST_count", "use_delta_from_edge", "delta_from_edge",
         "output_list_on", "output_list", "select_output_on", "select_output", "run_on_dump",
         "dump_command", "int_time_label_on"} | {f"Unit{u}_in_cgs" for u in _UNITS})),
    Section("Statistics", (
        _positive("delta_time", "time between statistics lines (internal units)"),
        ParamSpec("time_first", float, 0.0, "time of the first statistics line"),
        ParamSpec("energy_file_name", str, "statistics", "conserved quantities file (no .txt)"),
        ParamSpec("timestep_file_name", str, "timesteps", "per-step timing file (no .txt)"),
    ), ignored=frozenset({"scale_factor_first", "output_list_on", "output_list"})),
    Section("SPH", (
        _positive("resolution_eta", "target h in units of the mean inter-particle separation"),
        ParamSpec("CFL_condition", float, REQUIRED, "Courant factor", minimum=0.0, maximum=1.0,
                  exclusive_minimum=True, exclusive_maximum=True),
        _positive("h_tolerance", "relative tolerance of the smoothing-length iteration", 1e-4),
        _positive("h_max", "largest smoothing length (internal units)", 3.4028235e38),
        ParamSpec("h_min_ratio", float, 0.0, "smallest h in units of the softening", minimum=0.0),
        ParamSpec("max_volume_change", float, 1.4, "largest kernel volume change in one step",
                  minimum=1.0, exclusive_minimum=True),
        ParamSpec("max_ghost_iterations", int, 30, "iterations allowed for h to converge",
                  minimum=10, exclusive_minimum=True),
        ParamSpec("minimal_temperature", float, 0.0, "temperature floor (K; 0 = none)",
                  minimum=0.0),
        ParamSpec("initial_temperature", float, 0.0, "start-up temperature (K; 0 = use the ICs)",
                  minimum=0.0),
        ParamSpec("H_mass_fraction", float, 0.752, "hydrogen mass fraction X",
                  minimum=0.0, maximum=1.0),
        _positive("H_ionization_temperature", "neutral/ionised transition temperature (K)", 1e4),
        ParamSpec("use_mass_weighted_num_ngb", bool, False, "GADGET-style neighbour count"),
        ParamSpec("kernel", str, "quartic_spline", "SPH kernel", choices=_KERNELS),
        ParamSpec("adiabatic_index", float, 5.0 / 3.0, "gamma of the ideal gas",
                  minimum=1.0, exclusive_minimum=True),
    ), ignored=frozenset({"particle_splitting", "particle_splitting_mass_threshold",
                          "generate_random_ids"})),
    Section("InitialConditions", (
        ParamSpec("periodic", bool, True, "periodic box"),
        _positive("smoothing_length_scaling", "factor applied to the ICs' smoothing lengths", 1.0),
    ), ignored=frozenset(
        {"generate_gas_in_ics", "cleanup_h_factors", "cleanup_velocity_factors",
         "cleanup_smoothing_lengths", "stars_smoothing_length", "black_holes_smoothing_length",
         "shift", "replicate", "remap_ids", "metadata_group_name"})),
    Section("Scheme", (ParamSpec("name", str, None, "hydro scheme (--scheme wins)"),)),
    Section("Restarts", (
        ParamSpec("enable", bool, True, "write restart files"),
        ParamSpec("save", bool, True, "keep the previous restart file as a copy"),
        ParamSpec("onexit", bool, False, "also write a restart file when the run ends"),
        ParamSpec("subdir", str, "restart", "folder of the restart files, inside the output folder"),
        ParamSpec("basename", str, "swift", "common part of the restart file names"),
        _positive("delta_hours", "wall-clock hours between restart files", 5.0),
        ParamSpec("delta_steps", int, 0, "also write one every this many steps (0: off)", minimum=0),
        ParamSpec("max_run_time", float, 0.0, "stop with a restart file after this many wall-clock hours "
                  "(0: no limit)", minimum=0.0),
    ), ignored=frozenset({"stop_steps", "resubmit_on_exit", "resubmit_command", "lose_restarts"})),
)}
"""Built-in schema of the sections this package uses, before the scheme and generator keys."""

_FILE_NAME = ParamSpec("file_name", str, REQUIRED, "SWIFT/GADGET-style HDF5 initial conditions")
_GENERATOR = ParamSpec("generator", str, REQUIRED, "built-in problem generator")

SWIFT_UNSIMULATED_SECTIONS = frozenset({
    # run control, I/O and parallelism
    "MetaData", "Scheduler", "DomainDecomposition", "CSDS", "ForceChecks",
    "LineOfSight", "PowerSpectrum", "StructureFinding", "FOF",
    # physics modules
    "PhysicalConstants", "Cosmology", "Gravity", "Stars", "Neutrino", "EoS",
    "PointMassPotential", "IsothermalPotential", "HernquistPotential", "NFWPotential",
    "NFW_MNPotential", "DiscPatchPotential", "SineWavePotential", "ConstantPotential",
    "EAGLEEntropyFloor", "QLAEntropyFloor", "GEARPressureFloor",
    "ConstCooling", "LambdaCooling", "EAGLECooling", "QLACooling", "COLIBRECooling",
    "GrackleCooling",
    "EAGLEChemistry", "GEARChemistry",
    "EAGLEStarFormation", "QLAStarFormation", "GEARStarFormation",
    "EAGLEFeedback", "GEARFeedback", "EAGLEAGN",
    "DefaultSink", "GEARSink", "DebugRT", "GEARRT",
})
"""SWIFT sections of modules this package does not simulate: accepted with a warning."""

_TIMELINE_TICKS = 2 ** 57  # max_nr_timesteps (spec/time_integration.md section 1)


def _did_you_mean(name: Any, candidates: Iterable[str], listed: Iterable[str], what: str) -> str:
    """'(did you mean 'x'?)' for a near miss among ``candidates`` (ignoring case), else the
    ``listed`` names."""
    lower = {c.lower(): c for c in candidates}
    close = difflib.get_close_matches(str(name).lower(), lower, n=1)
    if close:
        return f"(did you mean {lower[close[0]]!r}?)"
    return f"({what}: {', '.join(listed)})"


def _lookup_message(exc: KeyError, name: str, what: str) -> str:
    """The message of a lookup's KeyError, or a generic one if it only repeats the name."""
    message = str(exc.args[0]) if exc.args else ""
    return message if message and message != name else f"unknown {what}"


def parse_override(text: str) -> tuple[str, str, Any]:
    """Split ``Section:key=value`` (or SWIFT's ``-P Section:key:value``) into its three parts.

    The value is read with ``yaml.safe_load``, so ``1``, ``0.5``, ``true`` and ``name`` get the
    types they would have in the file.
    """
    section, sep, rest = str(text).partition(":")
    cut = min((i for i in (rest.find("="), rest.find(":")) if i >= 0), default=-1)
    key, value_text = rest[:cut].strip(), rest[cut + 1:]
    if not sep or cut < 0 or not section.strip() or not key:
        raise ConfigError(f"override {_show(text)}: expected Section:key=value "
                          "(or Section:key:value)")
    try:
        value = yaml.safe_load(value_text) if value_text.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f"override {_show(text)}: value is not valid YAML: "
                          f"{' '.join(str(exc).split())}") from None
    return section.strip(), key, value


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (SWIFT refuses too)."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode) -> dict:
    seen = []
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {_show(key)}", key_node.start_mark)
        seen.append(key)
    return loader.construct_mapping(node, deep=True)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _read_yaml(path: str) -> dict:
    """The top-level mapping of a scene file; ConfigError if unreadable, malformed or empty."""
    try:
        with open(path, encoding="utf-8") as stream:
            data = yaml.load(stream, Loader=_StrictLoader)
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else path
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"{where}: invalid YAML: {' '.join(problem.split())}") from None
    except RecursionError:
        raise ConfigError(f"{path}: invalid YAML: nested too deeply") from None
    if data is None:
        raise ConfigError(f"{path}: empty file: expected sections such as TimeIntegration, "
                          "SPH and InitialConditions")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of sections "
                          f"(Section: {{key: value}}), not a {type(data).__name__}")
    return data


@dataclass
class Scene:
    """A validated scene: every section of :data:`SECTIONS` with typed values and defaults filled.

    ``sections`` maps section -> key -> value, including the scheme's ``SPH`` keys, the
    generator's ``InitialConditions`` keys and ``Scheme:name`` (the resolved scheme).
    ``warnings`` holds the messages about ignored SWIFT sections and keys.
    """

    path: str
    sections: dict[str, dict[str, Any]]
    scheme_name: str
    warnings: list[str] = field(default_factory=list)

    def get(self, section: str, key: str) -> Any:
        """The value of ``Section:key``."""
        try:
            return self.sections[section][key]
        except KeyError:
            raise KeyError(f"{section}:{key} is not in the scene") from None

    def flat(self) -> dict[str, Any]:
        """``{"Section:key": value}`` for every key (the snapshots' ``Parameters`` group)."""
        return {f"{s}:{k}": v for s, values in self.sections.items() for k, v in values.items()}

    def to_yaml(self) -> str:
        """The resolved scene as YAML; :func:`load_scene` reads it back to the same scene."""
        return yaml.safe_dump(self.sections, sort_keys=False, default_flow_style=False)


class _Sources:
    """Where each value came from (the file or an override), to name it in error messages."""

    def __init__(self, path: str):
        self.path = path
        self.overrides: dict[tuple[str, str | None], str] = {}

    def __call__(self, section: str, key: str | None = None) -> str:
        """Where ``Section:key`` (or the section itself) came from."""
        return self.overrides.get((section, key), self.path)

    def section(self, section: str) -> str:
        """Where a section's values as a whole came from (for checks across keys)."""
        touched = any(name == section for name, _ in self.overrides)
        return f"{self.path} with overrides" if touched else self.path


def _apply_overrides(raw: dict, overrides: Iterable[str], sources: _Sources) -> None:
    """Set each ``Section:key=value`` override in the raw scene, remembering where it came from."""
    for text in overrides:
        section, key, value = parse_override(text)
        where = f"override {_show(text)}"
        if raw.get(section) is None:
            if section not in raw:
                sources.overrides[(section, None)] = where
            raw[section] = {}
        if isinstance(raw[section], dict):  # otherwise the section itself is reported as bad
            raw[section][key] = value
            sources.overrides[(section, key)] = where


def _check_section_names(raw: dict, sources: _Sources, messages: list[str],
                         optional: Iterable[str] = ()) -> None:
    """Error for an unknown section, warning for a SWIFT section not simulated here."""
    known = [*SECTIONS, *optional]
    for name in raw:
        if name in known:
            continue
        if name in SWIFT_UNSIMULATED_SECTIONS:
            messages.append(f"{sources(name)}: section {name!r} belongs to a SWIFT module this "
                            "package does not simulate; ignored")
            continue
        hint = _did_you_mean(name, [*known, *SWIFT_UNSIMULATED_SECTIONS], known,
                             "sections used here")
        raise ConfigError(f"{sources(name)}: unknown section {_show(name)} {hint}")


def _section_values(raw: dict, name: str, sources: _Sources) -> dict:
    """The raw mapping of a section (empty if absent or empty)."""
    values = raw.get(name)
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise ConfigError(f"{sources(name)}: {name} = {_show(values)}: expected a mapping "
                          "of key: value")
    return values


def _coerce(spec: ParamSpec, section: str, value: Any, sources: _Sources) -> Any:
    """``spec.coerce(value)`` with a ConfigError naming where the value came from."""
    try:
        return spec.coerce(value)
    except ValueError as exc:
        raise ConfigError(f"{sources(section, spec.name)}: {section}:{spec.name} = "
                          f"{_show(value)}: expected {exc}") from None


def _validate(schema: Section, values: dict, sources: _Sources, messages: list[str]) -> dict:
    """Typed values of one section with defaults filled; warnings for ignored SWIFT keys."""
    specs = {p.name: p for p in schema.params}
    for key, value in values.items():
        if key in schema.ignored:
            messages.append(f"{sources(schema.name, key)}: {schema.name}:{key} = {_show(value)}: "
                            "SWIFT parameter not implemented here; ignored")
        elif key not in specs:
            raise ConfigError(f"{sources(schema.name, key)}: {schema.name}: unknown key "
                              f"{_show(key)} {_did_you_mean(key, specs, specs, 'allowed keys')}")
    result = {}
    for spec in schema.params:
        if spec.name in values:
            result[spec.name] = _coerce(spec, schema.name, values[spec.name], sources)
        elif spec.required:
            doc = f" ({spec.doc})" if spec.doc else ""
            raise ConfigError(f"{sources(schema.name)}: {schema.name}: missing required key "
                              f"{spec.name!r}{doc}")
        else:
            result[spec.name] = spec.default
    return result


def _resolve_scheme(raw: dict, scheme: str | None, default_scheme: str | None,
                    scheme_lookup: Callable[[str], Any], sources: _Sources) -> tuple[str, Any]:
    """The scheme name (``--scheme`` > ``Scheme:name`` > default) and the looked-up scheme."""
    given = _validate(SECTIONS["Scheme"], _section_values(raw, "Scheme", sources), sources, [])
    if scheme is not None:
        name, where, note = scheme, "--scheme", ""
    elif given["name"] is not None:
        name, where, note = given["name"], sources("Scheme", "name"), ""
    elif default_scheme is not None:
        name, where, note = default_scheme, sources.path, " (the default)"
    else:
        raise ConfigError(f"{sources.path}: no hydro scheme: give Scheme:name or --scheme")
    try:
        return name, scheme_lookup(name)
    except KeyError as exc:
        raise ConfigError(f"{where}: Scheme:name = {name!r}{note}: "
                          f"{_lookup_message(exc, name, 'scheme')}") from None


def _initial_conditions_schema(raw: dict, problem_lookup: Callable[[str], Any],
                               sources: _Sources) -> tuple[Section, tuple[int, ...] | None]:
    """The ``InitialConditions`` schema: with ``file_name``, or with a generator and its keys.

    Returns the schema and the generator's supported dimensions (None when reading a file).
    """
    base = SECTIONS["InitialConditions"]
    values = _section_values(raw, base.name, sources)
    given = [key for key in (_FILE_NAME.name, _GENERATOR.name) if key in values]
    if len(given) != 1:
        found = "both" if given else "neither"
        raise ConfigError(f"{sources(base.name)}: {base.name}: give exactly one of 'file_name' "
                          f"(an HDF5 file) or 'generator' (a built-in problem); found {found}")
    if given == [_FILE_NAME.name]:
        return Section(base.name, (_FILE_NAME, *base.params), base.ignored), None
    name = _coerce(_GENERATOR, base.name, values[_GENERATOR.name], sources)
    try:
        problem = problem_lookup(name)
    except KeyError as exc:
        raise ConfigError(f"{sources(base.name, _GENERATOR.name)}: {base.name}:generator = "
                          f"{name!r}: {_lookup_message(exc, name, 'generator')}") from None
    dimensions = tuple(problem.DIMENSIONS)
    dimension = ParamSpec("dimension", int, 3 if 3 in dimensions else max(dimensions),
                          "number of space dimensions", choices=(1, 2, 3))
    schema = Section(base.name, (_GENERATOR, dimension, *base.params), base.ignored)
    dim = (_coerce(dimension, base.name, values["dimension"], sources)
           if "dimension" in values else dimension.default)
    return schema.extended(problem.PARAMETERS, f"generator {name!r}", dim), dimensions


def _check_time_integration(v: dict) -> str | None:
    """SWIFT's start-up checks of the time-line (spec/time_integration.md section 3)."""
    span = v["time_end"] - v["time_begin"]
    if span <= 0:
        return f"time_end = {v['time_end']:g} must be later than time_begin = {v['time_begin']:g}"
    if v["dt_min"] > v["dt_max"]:
        return f"dt_min = {v['dt_min']:g} must be <= dt_max = {v['dt_max']:g}"
    if v["dt_max"] > span:
        return f"dt_max = {v['dt_max']:g} must be <= time_end - time_begin = {span:g}"
    if v["dt_min"] < span / _TIMELINE_TICKS:
        return (f"dt_min = {v['dt_min']:g} is below the time-line resolution "
                f"(time_end - time_begin) / 2^57 = {span / _TIMELINE_TICKS:g}")
    return None


def _check_sph(v: dict) -> str | None:
    """The initial temperature may not be below the floor (spec/time_integration.md section 6)."""
    t_init, t_min = v["initial_temperature"], v["minimal_temperature"]
    if t_init != 0 and t_init < t_min:
        return f"initial_temperature = {t_init:g} is below minimal_temperature = {t_min:g}"
    return None


_CHECKS = {"TimeIntegration": _check_time_integration, "SPH": _check_sph}


def load_scene(path: str | os.PathLike, overrides: Iterable[str] = (), scheme: str | None = None,
               *, scheme_lookup: Callable[[str], Any], problem_lookup: Callable[[str], Any],
               default_scheme: str | None = None, scheme_keys: Iterable[str] = (),
               optional_sections: dict[str, Iterable[Any]] | None = None) -> Scene:
    """Read, override and validate a scene file; raise :class:`ConfigError` on any problem.

    ``overrides`` are ``Section:key=value`` or ``Section:key:value`` strings applied on top of the
    file. The scheme is ``scheme`` (the command line's ``--scheme``) if given, else
    ``Scheme:name``, else ``default_scheme``. ``scheme_lookup(name)`` returns an object whose
    ``parameters`` extend ``SPH``; ``scheme_keys`` are the ``SPH`` keys of the other schemes (of
    this package or SWIFT), accepted with a warning; ``problem_lookup(name)`` returns a module whose ``PARAMETERS``
    extend ``InitialConditions`` and whose ``DIMENSIONS`` list the allowed ``dimension`` values.
    Both raise KeyError for an unknown name. ``optional_sections`` maps the sections of physics
    effects to their parameters: such a section is validated and kept only when the scene has it.
    Warnings about ignored SWIFT sections and keys are
    kept in ``Scene.warnings`` and emitted as :class:`ConfigWarning`.
    """
    path = os.fspath(path)
    sources = _Sources(path)
    raw = _read_yaml(path)
    _apply_overrides(raw, overrides, sources)
    messages: list[str] = []
    if optional_sections is None:
        from .effects import effect_sections
        optional_sections = effect_sections()
    _check_section_names(raw, sources, messages, optional_sections)

    scheme_name, scheme_obj = _resolve_scheme(raw, scheme, default_scheme, scheme_lookup, sources)
    ic_schema, dimensions = _initial_conditions_schema(raw, problem_lookup, sources)
    schemas = dict(SECTIONS, InitialConditions=ic_schema,
                   SPH=dataclasses.replace(SECTIONS["SPH"], ignored=SECTIONS["SPH"].ignored
                                           | frozenset(scheme_keys)).extended(
                       scheme_obj.parameters, f"scheme {scheme_name!r}"))
    for name, params in optional_sections.items():
        if name in raw:
            schemas[name] = Section(name, tuple(_as_param_spec(p) for p in params))

    sections = {}
    for name, schema in schemas.items():
        sections[name] = _validate(schema, _section_values(raw, name, sources), sources, messages)
        problem = _CHECKS[name](sections[name]) if name in _CHECKS else None
        if problem:
            raise ConfigError(f"{sources.section(name)}: {name}: {problem}")
    sections["Scheme"]["name"] = scheme_name

    ic = sections["InitialConditions"]
    if dimensions is not None and ic["dimension"] not in dimensions:
        raise ConfigError(f"{sources('InitialConditions', 'dimension')}: "
                          f"InitialConditions:dimension = {ic['dimension']}: generator "
                          f"{ic['generator']!r} supports {', '.join(map(str, dimensions))}")

    for message in messages:
        warnings.warn(message, ConfigWarning, stacklevel=2)
    return Scene(path=path, sections=sections, scheme_name=scheme_name, warnings=messages)
