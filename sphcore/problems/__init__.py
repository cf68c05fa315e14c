"""Built-in test problems: a registry of problem modules and the declaration of their options.

Each problem is one module (pyro2 style) holding

    NAME          registry name, as written in ``InitialConditions: {generator: NAME}``
    DIMENSIONS    tuple of the dimensions it can be built in
    PARAMETERS    tuple of :class:`ProblemParameter`, the generator's options
    generate(dim, gamma, eta, **params) -> InitialConditions
    particle_count(dim, **params) -> int   (optional: see :func:`particle_count`)
    exact_solution(...), error_metrics(fields, time, ...), plot(fields, time, path, ...)

so that ``sph run``, ``sph compare``, ``sph plot`` and the tests use the same code.
"""
from __future__ import annotations

import difflib
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np


class UnknownProblemError(KeyError):
    """A problem name that is not in the registry; the message lists the known names."""

    def __str__(self) -> str:  # KeyError would print the repr of the message
        return str(self.args[0])


class ProblemParameterError(ValueError):
    """A generator option that is unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class ProblemParameter:
    """One option of a problem generator.

    name      key in the ``InitialConditions`` section
    type      Python type of the value (int, float, str or bool)
    default   the value used when the key is absent, or a dict ``{dim: value}`` when it depends on
              the dimension (see :meth:`default_for`)
    doc       one line for error messages and ``--help``
    choices   allowed values, or None
    minimum   smallest allowed value (inclusive), or None
    """

    name: str
    type: type
    default: Any
    doc: str
    choices: tuple | None = None
    minimum: float | None = None

    def default_for(self, dim: int) -> Any:
        """The default in ``dim`` dimensions."""
        return self.default[dim] if isinstance(self.default, dict) else self.default

    def check(self, value: Any, problem: str) -> Any:
        """Return ``value`` converted to :attr:`type`, or raise ProblemParameterError saying why not."""
        where = f"InitialConditions: generator {problem!r}, key {self.name!r}"
        if not _has_type(value, self.type):
            raise ProblemParameterError(
                f"{where}: value {value!r} is not of type {self.type.__name__} ({self.doc})")
        value = self.type(value)
        if self.choices is not None and value not in self.choices:
            raise ProblemParameterError(
                f"{where}: value {value!r} is not one of {list(self.choices)} ({self.doc})")
        if self.type in (int, float) and self.minimum is not None and value < self.minimum:
            raise ProblemParameterError(
                f"{where}: value {value!r} is below the minimum {self.minimum} ({self.doc})")
        return value


def _has_type(value: Any, type_: type) -> bool:
    """True if ``value`` is a ``type_`` (an integral float counts as int, an int as float, a bool as
    neither)."""
    if type_ is bool or isinstance(value, bool):
        return type_ is bool and isinstance(value, (bool, np.bool_))
    if type_ is int:
        return isinstance(value, numbers.Integral) or (
            isinstance(value, numbers.Real) and float(value).is_integer())
    if type_ is float:
        return isinstance(value, numbers.Real)
    return isinstance(value, type_)


def resolve_parameters(module, dim: int, params: dict) -> dict:
    """The generator options of ``module`` in ``dim`` dimensions: ``params`` checked, defaults filled in.

    Raises ProblemParameterError for a dimension the problem does not have, an unknown key (with a
    "did you mean") or a bad value.
    """
    if dim not in module.DIMENSIONS:
        raise ProblemParameterError(
            f"InitialConditions: generator {module.NAME!r} exists in {list(module.DIMENSIONS)} "
            f"dimensions, not {dim!r}")
    declared = {p.name: p for p in module.PARAMETERS}
    for key in params:
        if key not in declared:
            near = difflib.get_close_matches(key, declared, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ProblemParameterError(
                f"InitialConditions: generator {module.NAME!r} has no key {key!r}{hint} "
                f"(known keys: {sorted(declared)})")
    return {name: p.check(params[name], module.NAME) if name in params else p.default_for(dim)
            for name, p in declared.items()}


def scene_options(module, ic: dict) -> dict:
    """The generator options of ``module`` that a scene's validated ``InitialConditions`` gives."""
    return {p.name: ic[p.name] for p in module.PARAMETERS if p.name in ic}


def particle_count(module, dim: int, params: dict) -> int:
    """How many particles ``module.generate(dim, **params)`` makes, found without making them (for
    the memory estimate); where a generator cuts a region out of its lattices, the count before the
    cut (an upper bound). ``module.particle_count`` if it has one, else the ``layout`` lattice of
    ``resolution`` points per side of its box."""
    if hasattr(module, "particle_count"):
        return module.particle_count(dim, **params)
    p = resolve_parameters(module, dim, params)
    return lattice_count(p["layout"], (p["resolution"],) * dim)


def get_problem(name: str):
    """The problem module registered as ``name``; UnknownProblemError (a KeyError) if there is none."""
    try:
        return PROBLEMS[name]
    except KeyError:
        near = difflib.get_close_matches(str(name), PROBLEMS, n=3)
        hint = f"did you mean {' or '.join(repr(n) for n in near)}? " if near else ""
        raise UnknownProblemError(
            f"unknown problem {name!r}: {hint}known problems: {', '.join(sorted(PROBLEMS))}") from None


# Imported after the definitions above, which the problem modules import from this package.
from .lattices import lattice_count  # noqa: E402
from . import blob_test, cooling_multidt, feedback_event, gresho_chan, interacting_blast_waves, kelvin_helmholtz, noh, sedov_blast, sod_shock, square_test, vacuum  # noqa: E402,E501

#: Problem name -> module.
PROBLEMS = {module.NAME: module for module in (sod_shock, sedov_blast, square_test, gresho_chan, noh, kelvin_helmholtz, blob_test, feedback_event, cooling_multidt, vacuum, interacting_blast_waves)}  # noqa: E501
