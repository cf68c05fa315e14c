"""SWIFT's run-time physics flags, and the SWIFT sections they make SWIFT read, as this package's
effect sections.

SWIFT chooses its physics on the command line (``swift --hydro --cooling --limiter ...``) and reads
each module's parameters from the module's own section. :func:`apply_physics_flags` does the same
for the flags whose physics this package simulates, rewriting the SWIFT section as the package's
effect section with the same physics and units:

``--cooling``           ``LambdaCooling`` -> ``Cooling`` with ``model: lambda``: du/dt =
                        -n_H^2 Lambda / rho, the floor at ``SPH:minimal_temperature`` (SWIFT's hydro
                        minimal energy), the time-step ``cooling_tstep_mult`` u / |du/dt| (no limit
                        when not given); ``rapid_cooling`` is refused.
                        ``ConstCooling`` -> ``Cooling`` with ``model: constant``: du/dt =
                        -cooling_rate, the floor at ``min_energy`` (both internal units).
``--external-gravity``  ``PointMassPotential`` (with ``softening``, as SWIFT's softened point mass
                        reads it), ``IsothermalPotential`` (``epsilon`` the softening)
                        and ``ConstantPotential`` (``g_cgs`` converted to internal units) ->
                        ``ExternalPotential``; ``useabspos: 0`` puts the centre relative to the
                        box centre. ``timestep_mult`` becomes the potential's time-step factor (no
                        limit when not given); SWIFT scales it with |a|/|da/dt|, this package with
                        sqrt(r/|a|).
``--limiter``           ``TimeIntegration:time_step_limiter: 1``.
``--hydro``             hydrodynamics, which every run has.

A flag for physics this package does not simulate, or a section that asks for it (``MHD``,
``BoundaryParticles``), stops the load with a :class:`ConfigError` naming it. Without the flags, SWIFT's sections are only warned about (sphcore.config).
"""
from __future__ import annotations

from typing import Callable

from .parameter_file import split_array

__all__ = ["SIMULATED_FLAGS", "SWIFT_PHYSICS_FLAGS", "apply_physics_flags"]

#: SWIFT's physics flags this package simulates, with what they switch on here.
SIMULATED_FLAGS = {
    "hydro": "hydrodynamics (always on)",
    "limiter": "the time-step limiter (TimeIntegration:time_step_limiter)",
    "cooling": "cooling with SWIFT's LambdaCooling or ConstCooling section",
    "external-gravity": "the potential of SWIFT's PointMassPotential, IsothermalPotential or "
                        "ConstantPotential section",
    "feedback": "the Feedback section's energy injections",
}
#: SWIFT's physics flags of modules this package does not simulate, with what they switch on.
UNSIMULATED_FLAGS = {
    "self-gravity": "self-gravity", "stars": "star particles", "star-formation": "star formation",
    "black-holes": "black holes", "sinks": "sink particles", "cosmology": "cosmological integration",
}
#: SWIFT sections whose presence asks for physics this package does not have (SWIFT reads them when
#: built with the feature, and the examples that carry them need it).
REFUSED_SECTIONS = {
    "MHD": "magnetohydrodynamics",
    "BoundaryParticles": "boundary particles (particles held fixed or driven by their ids)",
}
#: Every SWIFT physics flag `sph run` accepts, as SWIFT spells it, with its help text.
SWIFT_PHYSICS_FLAGS = {**{flag: f"SWIFT's --{flag}: {what}" for flag, what in SIMULATED_FLAGS.items()},
                       **{flag: f"SWIFT's --{flag}: refused (this package does not simulate {what})"
                          for flag, what in UNSIMULATED_FLAGS.items()}}

_COOLING_SECTIONS = ("LambdaCooling", "ConstCooling")
_POTENTIAL_SECTIONS = ("PointMassPotential", "IsothermalPotential", "ConstantPotential")
_OTHER_POTENTIALS = ("HernquistPotential", "NFWPotential", "NFW_MNPotential", "DiscPatchPotential",
                     "SineWavePotential")
_NO_LIMIT = "3.4028235e+38"          # SWIFT's FLT_MAX: a time-step factor that never limits


def apply_physics_flags(raw: dict, lines: dict, flags, error: Callable[[str], Exception],
                        where: Callable[..., str]) -> None:
    """Rewrite the raw scene (section -> key -> text) for SWIFT's ``flags`` (names without the
    dashes). ``lines`` gets each new key's line (that of the SWIFT key it comes from); ``where``
    names a section or key's origin and ``error(message)`` builds the exception to raise."""
    flags = set(flags)
    for name, what in REFUSED_SECTIONS.items():
        if name in raw:
            raise error(f"{where(name)}: section {name!r}: this package does not simulate {what}")
    for flag, what in UNSIMULATED_FLAGS.items():
        if flag in flags:
            raise error(f"--{flag}: this package does not simulate {what}; run without --{flag}")
    if "cooling" in flags:
        _cooling(raw, lines, error, where)
    if "external-gravity" in flags:
        _external_potential(raw, lines, error, where)
    if "feedback" in flags and "Feedback" not in raw:
        raise error("--feedback: SWIFT's stellar feedback needs star particles, which this package "
                    "does not simulate; its Feedback section injects energy without stars")
    if "limiter" in flags:
        raw.setdefault("TimeIntegration", {})
        if isinstance(raw["TimeIntegration"], dict):
            raw["TimeIntegration"]["time_step_limiter"] = "1"


def _take(raw: dict, lines: dict, swift: str, target: str, keys: dict, error, where) -> dict:
    """Move the SWIFT section ``swift`` to ``target``: ``keys`` maps each SWIFT key to (our key,
    its default text or None if required, conversion of the text or None)."""
    given = raw.pop(swift)
    if not isinstance(given, dict):
        raise error(f"{where(swift)}: {swift} = {given!r}: expected a mapping of key: value")
    out = {}
    for key, value in given.items():
        if key not in keys:
            raise error(f"{where(swift, key)}: {swift}: key {key!r} is not simulated here "
                        f"(known: {', '.join(keys)})")
    for key, (ours, default, convert) in keys.items():
        if key in given:
            out[ours] = convert(given[key]) if convert else given[key]
            if (swift, key) in lines:
                lines[(target, ours)] = lines[(swift, key)]
        elif default is None:
            raise error(f"{where(swift)}: {swift}: missing required key {key!r}")
        elif default:
            out[ours] = default
    lines.setdefault((target, None), lines.get((swift, None)))
    return out


def _only_one(raw: dict, sections, target: str, flag: str, error, where) -> str | None:
    present = [name for name in sections if name in raw]
    if target in raw and present:
        raise error(f"{where(present[0])}: --{flag} reads {present[0]}, but the scene also has "
                    f"{target}; give one of them")
    if len(present) > 1:
        raise error(f"{where(present[1])}: --{flag} with both {present[0]} and {present[1]}; "
                    "keep the one to simulate")
    return present[0] if present else None


def _cooling(raw, lines, error, where):
    swift = _only_one(raw, _COOLING_SECTIONS, "Cooling", "cooling", error, where)
    if swift is None:
        if "Cooling" not in raw:
            others = [name for name in raw if name.endswith("Cooling")]
            found = (f"; this package does not simulate SWIFT's {', '.join(others)}" if others
                     else "")
            raise error(f"--cooling: the scene has none of LambdaCooling, ConstCooling or "
                        f"Cooling{found}")
        return
    if swift == "LambdaCooling":
        given = raw[swift] if isinstance(raw[swift], dict) else {}
        if given.get("rapid_cooling", "0").strip() not in ("0", ""):
            raise error(f"{where(swift, 'rapid_cooling')}: LambdaCooling:rapid_cooling = "
                        f"{given['rapid_cooling']}: rapid cooling is not implemented; set it to 0")
        sph = raw.get("SPH") if isinstance(raw.get("SPH"), dict) else {}
        cooling = _take(raw, lines, swift, "Cooling", {
            "lambda_nH2_cgs": ("lambda_cgs", None, None),
            "cooling_tstep_mult": ("timestep_factor", _NO_LIMIT, None),
            "rapid_cooling": ("rapid_cooling", "", None)}, error, where)
        cooling.pop("rapid_cooling", None)
        cooling.update(model="lambda", minimal_temperature=sph.get("minimal_temperature", "0"))
    else:
        cooling = _take(raw, lines, swift, "Cooling", {
            "cooling_rate": ("cooling_rate", None, None),
            "min_energy": ("minimal_energy", None, None),
            "cooling_tstep_mult": ("timestep_factor", None, None)}, error, where)
        cooling.update(model="constant", minimal_temperature="0")     # the floor is min_energy
    raw["Cooling"] = cooling


def _array(count: int, names: tuple[str, ...]):
    """A converter of SWIFT's array text of ``count`` items to {name: item text}."""
    def convert(text):
        items = split_array(text)
        if items is None or len(items) != count:
            raise ValueError(text)
        return dict(zip(names, items))
    return convert


def _external_potential(raw, lines, error, where):
    others = [name for name in _OTHER_POTENTIALS if name in raw]
    if others:
        raise error(f"{where(others[0])}: --external-gravity with {others[0]}: this potential is not "
                    "simulated by this package (only point mass, isothermal and constant)")
    swift = _only_one(raw, _POTENTIAL_SECTIONS, "ExternalPotential", "external-gravity", error, where)
    if swift is None:
        if "ExternalPotential" not in raw:
            raise error("--external-gravity: the scene has none of PointMassPotential, "
                        "IsothermalPotential, ConstantPotential or ExternalPotential")
        return
    vector = _array(3, ("x", "y", "z"))
    if swift == "ConstantPotential":
        keys = {"g_cgs": ("g_cgs", None, None)}
    else:
        keys = {"position": ("position", None, None), "useabspos": ("useabspos", None, None),
                "timestep_mult": ("timestep_factor", _NO_LIMIT, None)}
        keys.update({"mass": ("mass", None, None), "softening": ("softening", "0", None)}
                    if swift == "PointMassPotential" else
                    {"vrot": ("vrot", None, None), "epsilon": ("softening", None, None)})
    potential = _take(raw, lines, swift, "ExternalPotential", keys, error, where)
    for key, prefix in (("position", "position"), ("g_cgs", "acceleration")):
        if key in potential:
            text = potential.pop(key)
            try:
                parts = vector(text)
            except ValueError:
                raise error(f"{where(swift, key)}: {swift}:{key} = {text!r}: expected an array of "
                            "3 numbers [x, y, z]") from None
            potential.update({f"{prefix}_{axis}": value for axis, value in parts.items()})
    if swift == "ConstantPotential":
        potential.update(type="constant", acceleration_units="cgs")
    else:
        potential["type"] = "point_mass" if swift == "PointMassPotential" else "isothermal"
    raw["ExternalPotential"] = potential
