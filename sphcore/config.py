"""Scene files: read a SWIFT parameter file, validate it and fill in the defaults.

A scene is a SWIFT parameter file (read as SWIFT reads it: :mod:`sphcore.parameter_file`) of
sections (``TimeIntegration``, ``SPH``, ``InitialConditions``, ...) with SWIFT's section and key
names, so that a SWIFT parameter file for a hydro test runs as it is. Every value is text until
the parameter that reads it gives it a type. Everything is checked before a run starts, and every
problem is reported as a one-line :class:`ConfigError` naming the file and line (or the override),
section, key, bad value and what is allowed, e.g.::

    scene.yml:12: SPH:resolution_eta = 'abc': expected a finite number > 0
    scene.yml:13: SPH: unknown key 'resolution_etta' (did you mean 'resolution_eta'?)

Sections and keys of SWIFT that this package does not simulate or implement, and keys that no
SWIFT module reads and are no near miss of a key used here, are accepted with a
:class:`ConfigWarning` and listed in :attr:`Scene.unused` with the reason. The hydro scheme adds its own keys to ``SPH`` and the problem generator its
own to ``InitialConditions``; both are found through lookup functions given by the caller, so this
module knows nothing about the registries.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
import reprlib
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

from .parameter_file import (ParameterFileError, format_parameter_file, read_parameter_file,
                             split_array, unquote)
from .swift_physics import apply_physics_flags

__all__ = [
    "REQUIRED",
    "SWIFT_UNSIMULATED_SECTIONS",
    "ConfigError",
    "ConfigWarning",
    "ParamSpec",
    "Scene",
    "Section",
    "SECTIONS",
    "check_value",
    "load_scene",
    "parse_override",
    "show_value",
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

#: Longest name of one file or folder (bytes) and whole path that Linux file systems accept.
NAME_MAX, PATH_MAX = 255, 4096
#: Longest base name of the files a run writes (bytes): room for the endings the package adds
#: ("_0000.hdf5", ".txt") and for the temporary name a file is written under before its rename.
BASE_NAME_MAX = 200
_PATH_KINDS = {
    "path": f"a string naming a path (not empty, no NUL, at most {PATH_MAX} bytes, names of at "
            f"most {NAME_MAX})",
    "name": f"a string naming a file (not empty, no '/' or NUL, at most {BASE_NAME_MAX} bytes)",
}


def _is_file_name(value: str, kind: str) -> bool:
    """True if ``value`` can name a file or folder (``kind`` "path") or one file ("name")."""
    encoded = value.encode("utf-8", "surrogateescape")
    if not value.strip() or b"\0" in encoded:
        return False
    if kind == "name":
        return b"/" not in encoded and len(encoded) <= BASE_NAME_MAX
    return len(encoded) <= PATH_MAX and max(map(len, encoded.split(b"/"))) <= NAME_MAX

_repr = reprlib.Repr()
_repr.maxstring = _repr.maxother = 60


# The number forms SWIFT's reader (C's scanf) takes: 7, -7, +7, 007, 1., .5, 1e-7, 2.5E+3, inf, nan
_INT_TEXT = re.compile(r"[+-]?[0-9]+")
_FLOAT_TEXT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?|[+-]?(inf(inity)?|nan)",
                         re.IGNORECASE)


def show_value(value: Any) -> str:
    """Short one-line repr of a value for error messages; a number given as text shows as the
    number it is (``1.5``, not ``'1.5'``)."""
    if isinstance(value, str) and _FLOAT_TEXT.fullmatch(value.strip()):
        return _repr.repr(value.strip())[1:-1]
    return _repr.repr(value)


def _number_from_text(text: str) -> int | float:
    """The int or float a value text holds, in SWIFT's number forms; ValueError otherwise."""
    text = text.strip(" \t")
    if _INT_TEXT.fullmatch(text):
        return int(text)
    if _FLOAT_TEXT.fullmatch(text):
        return float(text)
    raise ValueError("not a number")


def value_text(value: Any) -> str:
    """A typed value as parameter-file text that reads back to the same value (floats exactly,
    flags as SWIFT's 0/1)."""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(value_text(item) for item in value) + "]"
    return str(value)


def _to_number(value: Any, kind: type) -> float | int:
    """Convert ``value`` (a number, or its text in SWIFT's forms such as ``1e-7``) to a float or
    int; an integer may be written as a float with no fraction (``1e3``)."""
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    if isinstance(value, str):
        value = _number_from_text(value)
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
    allowed values, ``path`` makes a string a file or folder path ("path") or the base name of
    files the run writes ("name"). A default of ``None`` means "optional, no value". With
    ``size``, the value is SWIFT's array ``[a, b, ...]`` of that many items (a tuple), each checked
    as above. ``c_name`` is the name a scheme's compiled hooks know the parameter by (default:
    ``name``).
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
    path: str | None = None
    c_name: str | None = None
    size: int | None = None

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
        if self.path is not None:
            return _PATH_KINDS[self.path]
        bounds = []
        if self.minimum is not None:
            bounds.append(f"{'>' if self.exclusive_minimum else '>='} {self.minimum:g}")
        if self.maximum is not None:
            bounds.append(f"{'<' if self.exclusive_maximum else '<='} {self.maximum:g}")
        one = " ".join([_KINDS[self.type], " and ".join(bounds)]).strip()
        return one if self.size is None else f"an array of {self.size} items [a, b, ...], each {one}"

    def coerce(self, value: Any) -> Any:
        """Return ``value`` as this parameter's type; raise ValueError if it is not allowed."""
        if value is None and self.default is None:
            return None
        if self.size is not None:
            items = split_array(value) if isinstance(value, str) else value
            if not isinstance(items, (list, tuple)) or len(items) != self.size:
                raise ValueError(self.allowed())
            try:
                return tuple(dataclasses.replace(self, size=None, default=REQUIRED).coerce(item)
                             for item in items)
            except ValueError:
                raise ValueError(self.allowed()) from None
        try:
            if self.type is bool:
                value = _to_bool(value)
            elif self.type is str:
                if not isinstance(value, str):
                    raise ValueError("not a string")
                if self.path is not None and not _is_file_name(value, self.path):
                    raise ValueError("not a file name")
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
        exclusive_maximum=getattr(obj, "exclusive_maximum", False), path=getattr(obj, "path", None),
        size=getattr(obj, "size", None))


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

# SWIFT's InitialConditions flags for cosmological (GADGET) ICs: what they would do
_COSMOLOGICAL_IC_FLAGS = {
    "cleanup_h_factors": "remove GADGET's h-factors from the ICs' units",
    "cleanup_velocity_factors": "remove GADGET's sqrt(a) factor from the velocities",
    "generate_gas_in_ics": "split dark-matter particles into gas and dark matter",
}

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
        ParamSpec("basename", str, REQUIRED, "common part of the snapshot file names", path="name"),
        ParamSpec("time_first", float, 0.0, "time of the first snapshot (internal units)"),
        _positive("delta_time", "time between snapshots (internal units)"),
        ParamSpec("subdir", str, ".", "folder of the snapshots, inside the run's output folder"),
    ), ignored=frozenset(
        {"scale_factor_first", "invoke_stf", "invoke_fof", "invoke_ps", "compression",
         "distributed", "lustre_OST_count", "use_delta_from_edge", "delta_from_edge",
         "output_list_on", "output_list", "select_output_on", "select_output", "run_on_dump",
         "dump_command", "int_time_label_on"} | {f"Unit{u}_in_cgs" for u in _UNITS})),
    Section("Statistics", (
        _positive("delta_time", "time between statistics lines (internal units)"),
        ParamSpec("time_first", float, 0.0, "time of the first statistics line"),
        ParamSpec("energy_file_name", str, "statistics", "conserved quantities file (no .txt)", path="name"),
        ParamSpec("timestep_file_name", str, "timesteps", "per-step timing file (no .txt)", path="name"),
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
                  minimum=10, exclusive_minimum=True, maximum=10000),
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
        ParamSpec("replicate", int, 1, "copies of the box along each axis", minimum=1),
        ParamSpec("shift", float, (0.0, 0.0, 0.0), "added to every position (internal units)",
                  size=3),
        ParamSpec("remap_ids", bool, False, "number the particles 1..N in file order"),
        ParamSpec("cleanup_smoothing_lengths", bool, False,
                  "replace zero, non-finite or box-sized smoothing lengths of an IC file by an "
                  "estimate from the mean particle spacing"),
        *(ParamSpec(name, bool, False, f"{what} (refused: cosmological ICs)")
          for name, what in _COSMOLOGICAL_IC_FLAGS.items()),
    ), ignored=frozenset(
        {"stars_smoothing_length", "black_holes_smoothing_length", "metadata_group_name"})),
    Section("Scheme", (ParamSpec("name", str, None, "hydro scheme (--scheme wins)"),)),
    Section("Output", (ParamSpec("folder", str, ".", "the run's output folder (--output-dir wins); "
                                 "SWIFT writes into the current folder"),)),
    Section("Restarts", (
        ParamSpec("enable", bool, True, "write restart files"),
        ParamSpec("save", bool, True, "keep the previous restart file as a copy"),
        ParamSpec("onexit", bool, False, "also write a restart file when the run ends"),
        ParamSpec("subdir", str, "restart", "folder of the restart files, inside the output folder",
                  path="path"),
        ParamSpec("basename", str, "swift", "common part of the restart file names", path="name"),
        _positive("delta_hours", "wall-clock hours between restart files", 5.0),
        ParamSpec("delta_steps", int, 0, "also write one every this many steps (0: off)", minimum=0),
        ParamSpec("max_run_time", float, 0.0, "stop with a restart file after this many wall-clock hours "
                  "(0: no limit)", minimum=0.0),
    ), ignored=frozenset({"stop_steps", "resubmit_on_exit", "resubmit_command", "lose_restarts"})),
)}
"""Built-in schema of the sections this package uses, before the scheme and generator keys."""

_FILE_NAME = ParamSpec("file_name", str, REQUIRED, "SWIFT/GADGET-style HDF5 initial conditions", path="path")
_GENERATOR = ParamSpec("generator", str, REQUIRED, "built-in problem generator")

SWIFT_UNSIMULATED_SECTIONS = frozenset({
    # run control, I/O and parallelism
    "MetaData", "Scheduler", "DomainDecomposition", "CSDS", "ForceChecks",
    "LineOfSight", "PowerSpectrum", "StructureFinding", "FOF",
    # physics modules
    "PhysicalConstants", "Cosmology", "Gravity", "Stars", "Neutrino", "EoS",
    "PointMassPotential", "IsothermalPotential", "HernquistPotential", "NFWPotential",
    "NFW_MNPotential", "DiscPatchPotential", "SineWavePotential", "ConstantPotential",
    "MWPotential2014Potential",
    "EAGLEEntropyFloor", "QLAEntropyFloor", "GEARPressureFloor",
    "ConstCooling", "LambdaCooling", "EAGLECooling", "QLACooling", "COLIBRECooling",
    "GrackleCooling", "PS2020Cooling", "LambdaTTableCooling",
    "EAGLEChemistry", "GEARChemistry", "AGORAChemistry",
    "EAGLEStarFormation", "QLAStarFormation", "GEARStarFormation",
    "EAGLEFeedback", "GEARFeedback", "AGORAFeedback", "GEARSupernovaeII", "GEARStellarWind",
    "EAGLEAGN", "SPINJETAGN", "XrayEmissivity",
    "DefaultSink", "BasicSink", "GEARSink", "DebugRT", "GEARRT", "SPHM1RT",
    "BalsaraKimForcing", "RobertsFlowForcing",
    "RobertsFlowAccelerationForcing", "LightconeCommon", "Lightcone0", "Lightcone1",
})
"""SWIFT sections of modules this package does not simulate: accepted with a warning. (SWIFT reads
only the sections of the modules it was built with and the flags it was given.)"""

_TIMELINE_TICKS = 2 ** 57  # max_nr_timesteps


def _lookup_message(exc: KeyError, name: str, what: str) -> str:
    """The message of a lookup's KeyError, or a generic one if it only repeats the name."""
    message = str(exc.args[0]) if exc.args else ""
    return message if message and message != name else f"unknown {what}"


def parse_override(text: str) -> tuple[str, str, str]:
    """Split ``Section:key=value`` (or SWIFT's ``-P Section:key:value``) into its three parts.

    The value is text, as in a parameter file (one pair of enclosing quotes taken off, so ``''``
    is the empty string): the parameter that reads it gives it its type.
    """
    section, sep, rest = str(text).partition(":")
    cut = min((i for i in (rest.find("="), rest.find(":")) if i >= 0), default=-1)
    key, value = rest[:cut].strip(), rest[cut + 1:].strip(" \t")
    if not sep or cut < 0 or not section.strip() or not key:
        raise ConfigError(f"override {show_value(text)}: expected Section:key=value "
                          "(or Section:key:value)")
    if not value:
        raise ConfigError(f"override {show_value(text)}: no value after the key")
    return section.strip(), key, unquote(value)


def _read_scene_file(path: str) -> tuple[dict, dict]:
    """The sections of a scene file and the line of each key; ConfigError if unreadable,
    malformed or empty."""
    try:
        parsed = read_parameter_file(path)
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    except ParameterFileError as exc:
        raise ConfigError(str(exc)) from None
    if not parsed.sections:
        raise ConfigError(f"{path}: empty file: expected sections such as TimeIntegration, "
                          "SPH and InitialConditions")
    return parsed.sections, parsed.lines


@dataclass
class Scene:
    """A validated scene: every section of :data:`SECTIONS` with typed values and defaults filled.

    ``sections`` maps section -> key -> value, including the scheme's ``SPH`` keys, the
    generator's ``InitialConditions`` keys and ``Scheme:name`` (the resolved scheme).
    ``warnings`` holds the messages about ignored SWIFT sections and keys; ``unused`` maps each
    (section, key) the file or an override gave but the run does not read to (its text, the
    reason); ``texts`` holds the text each used key was given as.
    """

    path: str
    sections: dict[str, dict[str, Any]]
    scheme_name: str
    warnings: list[str] = field(default_factory=list)
    unused: dict[tuple[str, str], tuple[str, str]] = field(default_factory=dict)
    texts: dict[tuple[str, str], str] = field(default_factory=dict)

    def get(self, section: str, key: str) -> Any:
        """The value of ``Section:key``."""
        try:
            return self.sections[section][key]
        except KeyError:
            raise KeyError(f"{section}:{key} is not in the scene") from None

    def flat(self) -> dict[str, Any]:
        """``{"Section:key": value}`` for every key (the snapshots' ``Parameters`` group)."""
        return {f"{s}:{k}": v for s, values in self.sections.items() for k, v in values.items()}

    def to_yaml(self, header: tuple[str, ...] = ()) -> str:
        """SWIFT's ``used_parameters.yml``: every key the run reads, as the scene gave it or as
        its default; :func:`load_scene` reads it back to the same sections."""
        used = {section: {key: self.texts.get((section, key), value_text(value))
                          for key, value in values.items() if value is not None}
                for section, values in self.sections.items()}
        return format_parameter_file("used parameter file", used, header=header)

    def unused_yaml(self, header: tuple[str, ...] = ()) -> str:
        """SWIFT's ``unused_parameters.yml``: every key given but not read, with the reason."""
        sections: dict[str, dict[str, str]] = {}
        for (section, key), (text, _) in self.unused.items():
            sections.setdefault(section, {})[key] = text
        reasons = {where: reason for where, (_, reason) in self.unused.items()}
        return format_parameter_file("unused parameter file", sections, reasons, header)


class _Sources:
    """Where each value came from (the file and line, or an override), to name it in errors."""

    def __init__(self, path: str, lines: dict[tuple[str, str | None], int]):
        self.path = path
        self.lines = lines
        self.overrides: dict[tuple[str, str | None], str] = {}

    def __call__(self, section: str, key: str | None = None) -> str:
        """Where ``Section:key`` (or the section itself) came from."""
        if (section, key) in self.overrides:
            return self.overrides[(section, key)]
        line = self.lines.get((section, key), self.lines.get((section, None)))
        return f"{self.path}:{line}" if line is not None else self.path

    def section(self, section: str) -> str:
        """Where a section's values as a whole came from (for checks across keys)."""
        touched = any(name == section for name, _ in self.overrides)
        return f"{self.path} with overrides" if touched else self(section)


class _Unused:
    """The keys a scene gives that the run does not read, with the reason, and the warnings."""

    NOT_SIMULATED = "SWIFT module not simulated here"
    NOT_IMPLEMENTED = "SWIFT parameter not implemented here"
    NOT_READ = "read by no SWIFT module"

    def __init__(self, sources: _Sources):
        self.sources = sources
        self.keys: dict[tuple[str, str], tuple[str, str]] = {}
        self.messages: list[str] = []

    def section(self, name: str, values: Any, read_by_swift: bool = True) -> None:
        """A whole section of a SWIFT module that is not simulated (or that no module reads)."""
        what = ("belongs to a SWIFT module this package does not simulate" if read_by_swift
                else "is read by no SWIFT module")
        self.messages.append(f"{self.sources(name)}: section {name!r} {what}; ignored")
        for key, value in (values.items() if isinstance(values, dict) else ()):
            self.keys[(name, key)] = (str(value),
                                      self.NOT_SIMULATED if read_by_swift else self.NOT_READ)

    def key(self, section: str, key: str, value: Any, reason: str) -> None:
        """One key that is not read."""
        what = {self.NOT_IMPLEMENTED: "SWIFT parameter not implemented here",
                self.NOT_READ: "no SWIFT module reads this key"}[reason]
        self.messages.append(f"{self.sources(section, key)}: {section}:{key} = {show_value(value)}: "
                             f"{what}; ignored")
        self.keys[(section, key)] = (str(value), reason)


def _apply_overrides(raw: dict, overrides: Iterable[str], sources: _Sources) -> None:
    """Set each ``Section:key=value`` override in the raw scene, remembering where it came from."""
    for text in overrides:
        section, key, value = parse_override(text)
        where = f"override {show_value(text)}"
        if raw.get(section) is None:
            if section not in raw:
                sources.overrides[(section, None)] = where
            raw[section] = {}
        if isinstance(raw[section], dict):  # otherwise the section itself is reported as bad
            raw[section][key] = value
            sources.overrides[(section, key)] = where


def _check_section_names(raw: dict, sources: _Sources, unused: _Unused,
                         optional: Iterable[str] = ()) -> None:
    """Warning for a SWIFT section not simulated here, and for a section no SWIFT module reads
    unless it is a near miss of a section used here (then an error, with "did you mean")."""
    known = [*SECTIONS, *optional]
    for name in raw:
        if name in known:
            continue
        if name in SWIFT_UNSIMULATED_SECTIONS:
            unused.section(name, raw[name])
            continue
        close = _near_miss(name, known)
        if close is not None:
            raise ConfigError(f"{sources(name)}: unknown section {show_value(name)} "
                              f"(did you mean {close!r}?)")
        unused.section(name, raw[name], read_by_swift=False)


def _section_values(raw: dict, name: str, sources: _Sources) -> dict:
    """The raw mapping of a section (empty if absent or empty)."""
    values = raw.get(name)
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise ConfigError(f"{sources(name)}: {name} = {show_value(values)}: expected a mapping "
                          "of key: value")
    return values


def check_value(spec: ParamSpec, value: Any, label: str) -> Any:
    """``spec.coerce(value)``, or a ConfigError ``"<label> = <value>: expected <allowed>"``."""
    try:
        return spec.coerce(value)
    except ValueError as exc:
        raise ConfigError(f"{label} = {show_value(value)}: expected {exc}") from None


def _coerce(spec: ParamSpec, section: str, value: Any, sources: _Sources) -> Any:
    """:func:`check_value` naming where the value came from and its ``Section:key``."""
    return check_value(spec, value, f"{sources(section, spec.name)}: {section}:{spec.name}")


def _near_miss(name: str, candidates: Iterable[str]) -> str | None:
    """The candidate ``name`` is probably a misspelling of (ignoring case), or None."""
    lower = {c.lower(): c for c in candidates}
    close = difflib.get_close_matches(str(name).lower(), lower, n=1)
    return lower[close[0]] if close else None


def _validate(schema: Section, values: dict, sources: _Sources, unused: _Unused) -> dict:
    """Typed values of one section with defaults filled. A key that is not a parameter here is
    an error when it is a near miss of one ("did you mean"), else noted as unused."""
    specs = {p.name: p for p in schema.params}
    for key, value in values.items():
        if key in schema.ignored:
            unused.key(schema.name, key, value, _Unused.NOT_IMPLEMENTED)
        elif key not in specs:
            close = _near_miss(key, specs)
            if close is not None:
                raise ConfigError(f"{sources(schema.name, key)}: {schema.name}: unknown key "
                                  f"{show_value(key)} (did you mean {close!r}?)")
            unused.key(schema.name, key, value, _Unused.NOT_READ)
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
    """The scheme name (``--scheme`` > ``Scheme:name`` > default) and the looked-up scheme; with no
    default, ``scheme_lookup(None)`` gives the registry's default scheme."""
    given = _validate(SECTIONS["Scheme"], _section_values(raw, "Scheme", sources), sources,
                      _Unused(sources))
    if scheme is not None:
        name, where, note = scheme, "--scheme", ""
    elif given["name"] is not None:
        name, where, note = given["name"], sources("Scheme", "name"), ""
    else:
        name, where, note = default_scheme, sources.path, " (the default)"
    try:
        found = scheme_lookup(name)
        return (found.name if name is None else name), found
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
    """SWIFT's start-up checks of the time-line."""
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
    """The initial temperature may not be below the floor."""
    t_init, t_min = v["initial_temperature"], v["minimal_temperature"]
    if t_init != 0 and t_init < t_min:
        return f"initial_temperature = {t_init:g} is below minimal_temperature = {t_min:g}"
    return None


def _check_initial_conditions(v: dict) -> str | None:
    """SWIFT's flags for cosmological ICs are refused: this package runs no cosmology."""
    for name, what in _COSMOLOGICAL_IC_FLAGS.items():
        if v.get(name):
            return (f"{name} = 1 ({what}) is for cosmological ICs, which this package does not "
                    f"run; set it to 0 or remove it")
    return None


_CHECKS = {"TimeIntegration": _check_time_integration, "SPH": _check_sph,
           "InitialConditions": _check_initial_conditions}

#: Most snapshots, or statistics lines, that a scene's delta_time may ask for (their times are
#: listed when the run starts).
MAX_OUTPUTS = 10 ** 6


def _check_output_count(sections: dict, name: str) -> str | None:
    """Snapshots and statistics lines from time_first every delta_time up to time_end: at most
    MAX_OUTPUTS of them."""
    v, t_end = sections[name], sections["TimeIntegration"]["time_end"]
    count = (t_end - v["time_first"]) / v["delta_time"]
    if count > MAX_OUTPUTS:
        return (f"delta_time = {v['delta_time']:g} asks for {count:.3g} outputs from time_first = "
                f"{v['time_first']:g} to time_end = {t_end:g}; at most {MAX_OUTPUTS} are allowed")
    return None


def load_scene(path: str | os.PathLike, overrides: Iterable[str] = (), scheme: str | None = None,
               *, scheme_lookup: Callable[[str], Any], problem_lookup: Callable[[str], Any],
               default_scheme: str | None = None, scheme_keys: Iterable[str] = (),
               optional_sections: dict[str, Iterable[Any]] | None = None,
               physics_flags: Iterable[str] = ()) -> Scene:
    """Read, override and validate a scene file; raise :class:`ConfigError` on any problem.

    ``overrides`` are ``Section:key=value`` or ``Section:key:value`` strings applied on top of the
    file. The scheme is ``scheme`` (the command line's ``--scheme``) if given, else
    ``Scheme:name``, else ``default_scheme``. ``scheme_lookup(name)`` returns an object whose
    ``parameters`` extend ``SPH``; ``scheme_keys`` are the ``SPH`` keys of the other schemes (of
    this package or SWIFT), accepted with a warning; ``problem_lookup(name)`` returns a module whose ``PARAMETERS``
    extend ``InitialConditions`` and whose ``DIMENSIONS`` list the allowed ``dimension`` values.
    Both raise KeyError for an unknown name. ``optional_sections`` maps the sections of physics
    effects to their parameters: such a section is validated and kept only when the scene has it.
    ``physics_flags`` are SWIFT's command-line physics flags without the dashes ("cooling", ...):
    they turn SWIFT's module sections into effect sections (sphcore.swift_physics).
    Warnings about ignored SWIFT sections and keys are
    kept in ``Scene.warnings`` and emitted as :class:`ConfigWarning`.
    """
    path = os.fspath(path)
    raw, lines = _read_scene_file(path)
    sources = _Sources(path, lines)
    _apply_overrides(raw, overrides, sources)
    apply_physics_flags(raw, lines, physics_flags, ConfigError, sources)
    unused = _Unused(sources)
    if optional_sections is None:
        from .effects import effect_sections
        optional_sections = effect_sections()
    _check_section_names(raw, sources, unused, optional_sections)

    scheme_name, scheme_obj = _resolve_scheme(raw, scheme, default_scheme, scheme_lookup, sources)
    ic_schema, dimensions = _initial_conditions_schema(raw, problem_lookup, sources)
    schemas = dict(SECTIONS, InitialConditions=ic_schema,
                   SPH=dataclasses.replace(SECTIONS["SPH"], ignored=SECTIONS["SPH"].ignored
                                           | frozenset(scheme_keys)).extended(
                       scheme_obj.parameters, f"scheme {scheme_name!r}"))
    for name, params in optional_sections.items():
        if name in raw:
            schemas[name] = Section(name, tuple(_as_param_spec(p) for p in params))

    sections, texts = {}, {}
    for name, schema in schemas.items():
        given = _section_values(raw, name, sources)
        sections[name] = _validate(schema, given, sources, unused)
        texts.update({(name, key): value for key, value in given.items()
                      if key in sections[name] and isinstance(value, str)})
        problem = _CHECKS[name](sections[name]) if name in _CHECKS else None
        if problem:
            raise ConfigError(f"{sources.section(name)}: {name}: {problem}")
    for name in ("Snapshots", "Statistics"):
        problem = _check_output_count(sections, name)
        if problem:
            raise ConfigError(f"{sources.section(name)}: {name}: {problem}")
    sections["Scheme"]["name"] = texts[("Scheme", "name")] = scheme_name

    ic = sections["InitialConditions"]
    if dimensions is not None and ic["dimension"] not in dimensions:
        raise ConfigError(f"{sources('InitialConditions', 'dimension')}: "
                          f"InitialConditions:dimension = {ic['dimension']}: generator "
                          f"{ic['generator']!r} supports {', '.join(map(str, dimensions))}")

    for message in unused.messages:
        warnings.warn(message, ConfigWarning, stacklevel=2)
    return Scene(path=path, sections=sections, scheme_name=scheme_name, warnings=unused.messages,
                 unused=unused.keys, texts=texts)
