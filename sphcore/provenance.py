"""What produced an output: the package version and the git revision of its source tree.

SWIFT records both in its snapshots (``Code`` group) and parameter files; its plotting scripts read
them. Outside a git checkout the revision is "unknown".
"""
from __future__ import annotations

import functools
import subprocess
import time
from importlib import metadata
from pathlib import Path

__all__ = ["code_version", "git_revision", "provenance_lines"]


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``sphpkg <version>`` of the installed package."""
    try:
        return f"sphpkg {metadata.version('sphpkg')}"
    except metadata.PackageNotFoundError:
        return "sphpkg (not installed)"


@functools.lru_cache(maxsize=1)
def git_revision() -> str:
    """The commit of the source tree this package runs from, or "unknown"."""
    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
                              capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    revision = done.stdout.strip()
    return revision if done.returncode == 0 and revision else "unknown"


def provenance_lines() -> tuple[str, ...]:
    """The comment lines SWIFT puts at the top of its parameter files."""
    return (f"code version: {code_version()}", f"git revision: {git_revision()}",
            f"current date: {time.strftime('%H:%M:%S %Y-%m-%d %Z', time.gmtime())}")
