"""Loading a scene with the registries wired in: the schemes, the problems and the default scheme."""
from __future__ import annotations

import os
from typing import Iterable

from .config import Scene, load_scene
from .problems import get_problem
from .scheme import default_scheme, get_scheme, registry


def load(path: str | os.PathLike, overrides: Iterable[str] = (), scheme: str | None = None,
         physics_flags: Iterable[str] = ()) -> Scene:
    """Read, override and validate a scene file (see :func:`sphcore.config.load_scene`): the scheme
    is ``scheme``, else ``Scheme:name``, else the registry's default; the ``SPH`` keys of every
    registered scheme are known, those of other schemes accepted with a warning; ``physics_flags``
    are SWIFT's command-line physics flags."""
    keys = {p.name for s in registry().values() for p in s.parameters}
    return load_scene(path, overrides, scheme, scheme_lookup=get_scheme, problem_lookup=get_problem,
                      default_scheme=default_scheme(), scheme_keys=keys, physics_flags=physics_flags)
