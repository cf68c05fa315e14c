"""SWIFT parameter files: read them line by line as SWIFT's own parser does, and write them back.

SWIFT does not read its parameter files with a YAML library but with a small line parser, and the
files of its examples rely on what that parser allows and YAML refuses. The grammar read here:

* A ``#`` starts a comment, anywhere on a line; blank lines, ``---`` and ``...`` are skipped.
* A line starting in the first column is a section heading ``Section:`` (or ``Section: {}`` for an
  empty one, or ``Section: {key: value, ...}`` on one line) or a top-level ``name: value``.
* An indented line (spaces or tabs) is ``key: value`` of the current section; every key of a
  section has the same indentation. Tabs count as white space anywhere, also between the colon
  and the value.
* Every value is kept as its text, with the white space around it removed and one pair of
  enclosing quotes taken off; it becomes a number, a flag or a string only when a parameter of a
  known type reads it (as in SWIFT, where the reader decides). ``[a, b, c]`` is an array
  (:func:`split_array`).
* A section or a key given twice, a key without a value, a line that is neither and an
  inconsistent indentation are errors naming the file and line (:class:`ParameterFileError`).

:func:`format_parameter_file` writes SWIFT's ``used_parameters.yml``/``unused_parameters.yml``
layout, which this module reads back to the same values.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

__all__ = ["ParameterFile", "ParameterFileError", "format_parameter_file", "read_parameter_file",
           "split_array", "unquote"]

_DOCUMENT_MARKERS = ("---", "...")
_QUOTES = ("'", '"')


class ParameterFileError(ValueError):
    """A parameter file that cannot be read; the message names the file and line."""


@dataclass
class ParameterFile:
    """What a parameter file says, as text.

    sections  section name -> {key: value text}, in file order; a top-level ``name: value`` maps
              to its value text instead of a mapping
    lines     (section, key) -> line number (1-based); (section, None) is the heading's line
    """

    path: str
    sections: dict[str, dict[str, str] | str] = field(default_factory=dict)
    lines: dict[tuple[str, str | None], int] = field(default_factory=dict)


def unquote(text: str) -> str:
    """``text`` without one pair of enclosing quotes, single or double."""
    if len(text) >= 2 and text[0] == text[-1] and text[0] in _QUOTES:
        return text[1:-1]
    return text


def _split_key(line: str) -> tuple[str, str]:
    """``name`` and the value text of ``name: value`` (tabs and spaces around both removed)."""
    name, _, value = line.partition(":")
    return name.strip(" \t"), value.strip(" \t")


def _flow_mapping(text: str, where: str) -> list[tuple[str, str]]:
    """The ``key: value`` pairs of a one-line ``{key: value, ...}``."""
    inner = text[1:-1].strip(" \t")
    pairs = []
    for item in filter(None, (part.strip(" \t") for part in inner.split(","))):
        key, value = _split_key(item)
        if ":" not in item or not key or not value:
            raise ParameterFileError(f"{where}: '{item}' in {text} is not key: value")
        pairs.append((key, unquote(value)))
    return pairs


def read_parameter_file(path: str) -> ParameterFile:
    """Read a SWIFT parameter file (grammar in the module docstring).

    Raises OSError/UnicodeDecodeError for an unreadable file and ParameterFileError for a
    malformed one.
    """
    with open(path, encoding="utf-8") as stream:
        text = stream.read()
    result = ParameterFile(path)
    section = None
    indent = None
    for number, raw in enumerate(text.splitlines(), start=1):
        where = f"{path}:{number}"
        line = raw.split("#", 1)[0].rstrip(" \t\r\n\f\v")
        if not line.strip() or line.strip() in _DOCUMENT_MARKERS:
            continue
        if ":" not in line:
            raise ParameterFileError(f"{where}: invalid line '{line.strip()}': expected "
                                     "'Section:' or an indented 'key: value'")
        name, value = _split_key(line)
        if not name:
            raise ParameterFileError(f"{where}: invalid line '{line.strip()}': no name before ':'")
        if line[0] not in " \t":
            if name in result.sections:
                raise ParameterFileError(f"{where}: section '{name}' is given twice (first at line "
                                         f"{result.lines[(name, None)]})")
            result.lines[(name, None)] = number
            indent = None
            if value.startswith("{") and value.endswith("}"):
                result.sections[name] = {}
                for key, item in _flow_mapping(value, where):
                    _add_key(result, name, key, item, number, where)
                section = None
            elif value:
                result.sections[name] = unquote(value)
                section = None
            else:
                result.sections[name] = {}
                section = name
            continue
        if section is None:
            raise ParameterFileError(f"{where}: indented line '{line.strip()}' outside a section; "
                                     "start the section with 'Section:' in the first column")
        depth = len(line) - len(line.lstrip(" \t"))
        if indent is None:
            indent = depth
        elif depth != indent:
            raise ParameterFileError(f"{where}: '{name}' is indented by {depth} characters, the "
                                     f"keys above it in {section} by {indent}")
        if not value:
            raise ParameterFileError(f"{where}: {section}:{name} has no value (nested sections do "
                                     "not exist in SWIFT parameter files)")
        _add_key(result, section, name, unquote(value), number, where)
    return result


def _add_key(result: ParameterFile, section: str, key: str, value: str, number: int,
             where: str) -> None:
    if key in result.sections[section]:
        raise ParameterFileError(f"{where}: duplicate key '{section}:{key}' (first at line "
                                 f"{result.lines[(section, key)]})")
    result.sections[section][key] = value
    result.lines[(section, key)] = number


_ARRAY = re.compile(r"^\[(.*)\]$")


def split_array(text: str) -> list[str] | None:
    """The items of SWIFT's array value ``[a, b, c]`` (quotes taken off), or None if ``text`` is
    not an array."""
    match = _ARRAY.match(text.strip())
    if match is None:
        return None
    inner = match.group(1).strip()
    return [unquote(item.strip(" \t")) for item in inner.split(",")] if inner else []


def format_parameter_file(title: str, sections: dict[str, dict[str, str]],
                          comments: dict[tuple[str, str], str] | None = None,
                          header: tuple[str, ...] = ()) -> str:
    """SWIFT's layout of ``used_parameters.yml``: ``---``, a comment block (``# <title>`` and the
    ``header`` lines), each section with its keys indented by two spaces, then ``...``.
    ``comments`` adds ``# text`` after a key's value (the reason a key was not used)."""
    comments = comments or {}
    out = ["---", "", f"# {title}", *(f"# {line}" for line in header)]
    for section, keys in sections.items():
        if not keys:
            continue
        out += ["", f"{section}:"]
        width = max(len(key) for key in keys) + 1
        for key, value in keys.items():
            note = comments.get((section, key))
            text = f"  {key + ':':<{width}} {value}"
            out.append(f"{text}  # {note}" if note else text)
    out.append("...")
    return "\n".join(out) + "\n"

