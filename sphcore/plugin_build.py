"""Build support of scheme plugins: the compiled module that instantiates the core's loops.

A scheme folder holds its declaration (``__init__.py``, a :class:`sphcore.scheme.Scheme`) and its
hooks (``hydro.pxi``: physics only). :func:`write_module` writes ``_loops.pyx`` beside them, the
module the core runs: the C structs of the scheme's fields and parameters with their fill code
(from its FieldSpec and ParamSpec declarations), the hooks, and the core's loop templates for the
loops the scheme declares. ``setup.py`` calls it for the built-in schemes; a plugin outside the
package calls it from its own ``setup.py``. Every hook is checked first: a missing one, or one with
another signature, stops the build with a :class:`PluginBuildError` naming the hook and the scheme.
"""
from __future__ import annotations

import importlib.util
import re
from dataclasses import dataclass
from pathlib import Path

HOOKS_FILE = "hydro.pxi"
MODULE_NAME = "_loops"


class PluginBuildError(Exception):
    """A scheme's hooks do not match the protocol."""


@dataclass(frozen=True)
class Hook:
    """One compiled hook: ``cdef inline RETURNS NAME(PARAMS) noexcept nogil`` in hydro.pxi."""

    name: str
    returns: str
    params: tuple[str, ...]
    doc: str
    loop: str | None = None      # required only for schemes that run this loop ("gradient")

    def signature(self) -> str:
        return f"cdef inline {self.returns} {self.name}({', '.join(self.params)}) noexcept nogil"


_PAIR = ("Ctx*", "int", "int", "double", "const double*")
HOOKS = (
    Hook("init", "void", ("Ctx*", "int", "DensityAcc*"), "start i's density sums"),
    Hook("density_pair", "void", _PAIR + ("double", "double", "DensityAcc*"),
         "gather pair j of i (r < H_i) with Wt and Wt' at r/h_i"),
    Hook("end_density", "void", ("Ctx*", "int", "DensityAcc*"),
         "finish and store i's density sums (rho, n and their h-derivatives are the core's)"),
    Hook("has_no_neighbours", "void", ("Ctx*", "int"),
         "fall-back of a particle that found no neighbour at h_max"),
    Hook("prepare_gradient", "void", ("Ctx*", "int"), "after the density loop", loop="gradient"),
    Hook("reset_gradient", "void", ("Ctx*", "int", "GradientAcc*"), "start i's gradient sums",
         loop="gradient"),
    Hook("gradient_pair", "void", _PAIR + ("double", "double", "GradientAcc*"),
         "gather pair j of i, as in the density loop", loop="gradient"),
    Hook("end_gradient", "void", ("Ctx*", "int", "GradientAcc*"), "store i's gradient sums",
         loop="gradient"),
    Hook("prepare_force", "void", ("Ctx*", "int"),
         "after the gradient loop (or the density loop without one), once all sums are done"),
    Hook("reset_acceleration", "void", ("Ctx*", "int", "ForceAcc*"), "start i's force sums",
         loop="force"),
    Hook("force_pair", "void", _PAIR + ("ForceAcc*",), "pair j of i with r < max(H_i, H_j)",
         loop="force"),
    Hook("end_force", "void", ("Ctx*", "int", "ForceAcc*"), "store i's force sums", loop="force"),
    Hook("reset_exchange", "void", ("Ctx*", "int", "ExchangeAcc*"), "start k's exchange sums",
         loop="exchange"),
    Hook("exchange_pair", "void", ("Ctx*", "int", "int", "double", "const double*", "double",
                                   "ExchangeAcc*"),
         "pair (l, r), l < r, dx = x_l - x_r: add sign times l's increment to the accumulator",
         loop="exchange"),
    Hook("end_exchange", "void", ("Ctx*", "int", "ExchangeAcc*"),
         "add k's summed increments to its fields", loop="exchange"),
    Hook("predict_extra", "void", ("Ctx*", "int", "double"),
         "drift of the scheme's predicted quantities over dt"),
    Hook("kick_extra", "void", ("Ctx*", "int", "double"), "kick of the evolved variables over dt"),
    Hook("reset_predicted_values", "void", ("Ctx*", "int"), "after the second kick"),
    Hook("compute_timestep", "double", ("Ctx*", "int"),
         "the scheme's own time-step limit (INFINITY: none beyond the core's)"),
    Hook("convert_quantities", "void", ("Ctx*", "int"), "once, after the first density loop"),
    Hook("feedback_reset", "void", ("Ctx*", "int", "double"),
         "energy injection: i's specific energy becomes u_new"),
    Hook("energy_rate", "double", ("Ctx*", "int"), "du/dt of i [L^2/t^3]"),
    Hook("full_energy", "double", ("Ctx*", "int"), "u of i at its last kick [L^2/t^2]"),
    Hook("add_energy_rate", "void", ("Ctx*", "int", "double"), "add an effect's du/dt to i"),
)
#: Accumulator structs the hooks keep a particle's sums in, and the loop that needs each.
ACCUMULATORS = {"DensityAcc": None, "GradientAcc": "gradient", "ForceAcc": "force",
                "ExchangeAcc": "exchange"}

_C_TYPES = {float: "double", int: "int", bool: "bint"}
_DEF = re.compile(r"^cdef\s+(?:inline\s+)?([A-Za-z_][\w ]*?\**)\s*\b([A-Za-z_]\w*)\s*\(([^)]*)\)([^:\n]*):",
                  re.M)
_STRUCT = re.compile(r"^ctypedef\s+struct\s+(\w+)\s*:", re.M)


def _param_type(param: str) -> str:
    """'const double* dx' -> 'const double*' (the declared name dropped, spacing normalised)."""
    text = re.sub(r"\s*\*\s*", "* ", param.split("=")[0].strip()).strip()
    words = text.split()
    return " ".join(words[:-1]).replace(" *", "*") if len(words) > 1 else text


def check_hooks(scheme, text: str, where: str) -> None:
    """Raise PluginBuildError unless `text` (a hooks file) defines every hook and accumulator the
    scheme's loops need, with the protocol's signatures."""
    found = {}
    for m in _DEF.finditer(text):
        params = tuple(_param_type(p) for p in m.group(3).split(",") if p.strip())
        found[m.group(2)] = (" ".join(m.group(1).split()), params, m.group(4))
    structs = set(_STRUCT.findall(text))
    problems = []
    for hook in HOOKS:
        if hook.loop is not None and hook.loop not in scheme.loops:
            if hook.name in found:
                problems.append(f"hook {hook.name} is defined but the scheme runs no {hook.loop} loop")
            continue
        if hook.name not in found:
            problems.append(f"hook {hook.name} ({hook.doc}) is missing: define `{hook.signature()}`")
            continue
        returns, params, tail = found[hook.name]
        if returns != hook.returns or params != hook.params or "noexcept" not in tail \
                or "nogil" not in tail:
            problems.append(f"hook {hook.name} is `cdef {returns} {hook.name}({', '.join(params)})"
                            f"{tail.rstrip()}`; expected `{hook.signature()}`")
    for struct, loop in ACCUMULATORS.items():
        if (loop is None or loop in scheme.loops) and struct not in structs:
            problems.append(f"accumulator struct {struct} is missing: define `ctypedef struct {struct}:`")
    if problems:
        raise PluginBuildError(f"scheme {scheme.name!r} ({where}): " + "; ".join(problems))


def _fields_struct(scheme) -> list[str]:
    lines = ["ctypedef struct SchemeFields:"]
    for f in scheme.fields:
        if f.dtype != "f8":
            raise PluginBuildError(f"scheme {scheme.name!r}: field {f.name!r} has dtype {f.dtype!r}; "
                                   "the compiled hooks see float64 fields only")
        shape = "" if f.components == 1 else f"(n, {f.components}) "
        lines.append(f"    double* {f.name}    # {shape}{f.description}")
    if not scheme.fields:
        lines.append("    char no_fields")
    return lines


def _c_param(scheme, p) -> tuple[str, str]:
    """The C type and name of one ParamSpec."""
    if p.type is str and not p.choices:
        raise PluginBuildError(f"scheme {scheme.name!r}: parameter {p.name!r} is a free string; "
                               "give it choices to reach the compiled hooks")
    return ("int" if p.type is str else _C_TYPES[p.type]), (p.c_name or p.name)


def _params_struct(scheme) -> list[str]:
    lines = ["ctypedef struct SchemeParams:"]
    enums = []
    for p in scheme.parameters:
        ctype, cname = _c_param(scheme, p)
        lines.append(f"    {ctype} {cname}    # SPH:{p.name}: {p.doc}")
        if p.type is str:
            enums += [f"    {cname.upper()}_{str(choice).upper()} = {k}"
                      for k, choice in enumerate(p.choices)]
    if not scheme.parameters:
        lines.append("    char no_parameters")
    if enums:
        lines += ["", "cdef enum:    # the choices of the string parameters, as stored in SchemeParams"]
        lines += enums
    return lines


def _fill_code(scheme) -> list[str]:
    lines = ["cdef int fill_scheme_fields(SchemeFields* s, object p) except -1:"]
    lines += [f'    s.{f.name} = field_ptr(p, "{f.name}", {f.components})' for f in scheme.fields]
    lines += ["    return 0", "", "",
              "cdef int fill_scheme_params(SchemeParams* sp, dict params) except -1:"]
    for p in scheme.parameters:
        _, cname = _c_param(scheme, p)
        value = f'params["{p.name}"]'
        if p.type is str:
            value = f"{tuple(p.choices)!r}.index({value})"
        elif p.type is bool:
            value = f"1 if {value} else 0"
        lines.append(f"    sp.{cname} = {value}")
    lines.append("    return 0")
    return lines


def generate_module(scheme, hooks_text: str, where: str = HOOKS_FILE) -> str:
    """The text of the scheme's ``_loops.pyx``."""
    check_hooks(scheme, hooks_text, where)
    gradient = "gradient" in scheme.loops
    after_density = "prepare_gradient" if gradient else "prepare_force"
    lines = [
        f"# Generated by sphcore.plugin_build from the declaration of scheme {scheme.name!r}: do not edit",
        "# (every build writes it again). The scheme's hooks are in hydro.pxi beside this file.",
        "from sphcore.core_fields cimport field_ptr", "",
        *_fields_struct(scheme), "", *_params_struct(scheme), "",
        'include "sphcore/templates/context.pxi"',
        f'include "{HOOKS_FILE}"', "", "",
        *_fill_code(scheme), "", "",
        "# the density loop's gather lists are kept for the gradient loop",
        f"cdef bint KEEP_DENSITY_LISTS = {gradient}", "", "",
        "cdef inline void after_density(Ctx* x, int i) noexcept nogil:",
        f"    {after_density}(x, i)", "", "",
        'include "sphcore/templates/loops.pxi"',
    ]
    if gradient:
        lines.append('include "sphcore/templates/gradient_loop.pxi"')
    lines.append(f'include "sphcore/templates/{scheme.loops[-1]}_loop.pxi"')
    return "\n".join(lines) + "\n"


def scheme_folder(scheme) -> Path:
    """The folder of the scheme's package (its declaration and hooks)."""
    spec = importlib.util.find_spec(scheme.package)
    if spec is None or not spec.submodule_search_locations:
        raise PluginBuildError(f"scheme {scheme.name!r}: package {scheme.package!r} not found")
    return Path(list(spec.submodule_search_locations)[0])


def write_module(scheme, folder: str | Path | None = None) -> Path:
    """Write the scheme's ``_loops.pyx`` into its folder (only when its text changes, so an
    unchanged scheme is not recompiled); return its path."""
    folder = Path(folder) if folder is not None else scheme_folder(scheme)
    hooks = folder / HOOKS_FILE
    if not hooks.is_file():
        raise PluginBuildError(f"scheme {scheme.name!r}: no hooks file {hooks}")
    text = generate_module(scheme, hooks.read_text(), str(hooks))
    target = folder / f"{MODULE_NAME}.pyx"
    if not target.is_file() or target.read_text() != text:
        target.write_text(text)
    return target
