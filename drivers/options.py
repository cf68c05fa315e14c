"""Typed options of the `sph` command line, checked as scene values are.

Each option's value is checked by a :class:`sphcore.config.ParamSpec` (its type, range and choices)
when argparse meets it, and a bad value stops the command with the scene values' one-line message
naming the option, the value and what is allowed (exit status 2), e.g.::

    option --threads = '0': expected an integer >= 1

The helpers return the keyword arguments of ``ArgumentParser.add_argument``::

    parser.add_argument("--threads", **number(int, minimum=1), help="...")
"""
from __future__ import annotations

import argparse
from typing import Any, Callable

from sphcore.config import ConfigError, ParamSpec, check_value, show_value

#: Most OpenMP threads an option may ask for (each thread holds its own stack and scratch lists).
MAX_THREADS = 1024


class OptionError(ConfigError):
    """A command-line option value that is not allowed (one line, exit status 2)."""


def _label(action: argparse.Action, option_string: str | None) -> str:
    return f"option {option_string}" if option_string else f"argument {action.metavar or action.dest}"


class _Checked(argparse.Action):
    """Stores the value as ``spec`` coerces it; ``spec`` may be a function returning the ParamSpec
    (choices known only once a registry is loaded)."""

    def __init__(self, option_strings, dest, spec=None, **kwargs):
        self.spec = spec
        super().__init__(option_strings, dest, **kwargs)

    def param(self) -> ParamSpec:
        return self.spec() if callable(self.spec) else self.spec

    def check(self, value: str, label: str) -> Any:
        try:
            return check_value(self.param(), value, label)
        except ConfigError as exc:
            raise OptionError(str(exc)) from None

    def __call__(self, parser, namespace, value, option_string=None):
        setattr(namespace, self.dest, self.check(value, _label(self, option_string)))


class _CheckedList(_Checked):
    """A comma-separated list whose every entry ``spec`` allows; stores the text as given."""

    def __call__(self, parser, namespace, value, option_string=None):
        label = _label(self, option_string)
        entries = [entry.strip() for entry in value.split(",")]
        if not any(entries):
            raise OptionError(f"{label} = {show_value(value)}: expected a comma-separated list, each "
                              f"entry {self.param().allowed()}")
        for entry in entries:
            if entry:
                self.check(entry, f"{label} entry")
        setattr(namespace, self.dest, value)


def _spec(kind: type, **allowed) -> ParamSpec:
    return ParamSpec("option", kind, None, **allowed)


def number(kind: type, **bounds) -> dict:
    """An int or float option within ``bounds`` (ParamSpec's minimum, maximum, exclusive_...)."""
    return {"action": _Checked, "spec": _spec(kind, **bounds)}


def one_of(choices: Callable[[], tuple]) -> dict:
    """A name among ``choices()`` (called when the option is met)."""
    return {"action": _Checked, "spec": lambda: _spec(str, choices=tuple(choices()))}


def list_of(kind: type, choices: Callable[[], tuple] | None = None, **bounds) -> dict:
    """A comma-separated list of ``kind`` values within ``bounds`` or among ``choices()``."""
    spec = (lambda: _spec(kind, choices=tuple(choices()))) if choices else _spec(kind, **bounds)
    return {"action": _CheckedList, "spec": spec}


def path() -> dict:
    """A file or folder path."""
    return {"action": _Checked, "spec": _spec(str, path="path")}
