"""Internal errors: a failure that is not the user's input is a fault of the package.

The user gets one line that says so and names the step that failed; the full traceback goes to a
file in the command's output folder (for the bug report), not to the terminal. Code marks its
steps with :func:`step`; the innermost step a failure passes through is the one named.
"""
from __future__ import annotations

import contextlib
import sys
import tempfile
import traceback
from pathlib import Path

#: Name of the file that receives the traceback, in the output folder.
TRACEBACK_FILE = "sph_internal_error.txt"
#: Longest excerpt of the exception's own message shown on the terminal.
MESSAGE_CHARS = 200
_STEP = "sph_step"


@contextlib.contextmanager
def step(description):
    """Name the step the enclosed code performs: a string, or a function giving it when a failure
    happens (for a step whose state matters, e.g. the time-step number)."""
    try:
        yield
    except Exception as exc:
        if not hasattr(exc, _STEP):
            try:
                setattr(exc, _STEP, description() if callable(description) else description)
            except AttributeError:      # an exception type without attributes: the outer step names it
                pass
        raise


def report(exc: BaseException, folder: Path, where: str = "", name: str = TRACEBACK_FILE) -> int:
    """Print the one-line report of internal error ``exc`` (with ``where``, e.g. the MPI rank), write
    its traceback to ``folder/name`` (the temporary folder if that cannot be written); exit status 1."""
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    path = _write(Path(folder) / name, text) or _write(Path(tempfile.gettempdir()) / name, text)
    message = " ".join(str(exc).split())
    if len(message) > MESSAGE_CHARS:
        message = message[:MESSAGE_CHARS] + "..."
    failed = getattr(exc, _STEP, "the command")
    saved = f"full traceback in {path}" if path else "the traceback could not be written anywhere"
    print(f"sph: internal error{where} while {failed} (a fault of sph, not of the input): "
          f"{type(exc).__name__}: {message}; {saved}", file=sys.stderr, flush=True)
    return 1


def _write(path: Path, text: str) -> Path | None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError:
        return None
    return path
