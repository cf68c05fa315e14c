"""The built-in hydro scheme plugins: every sub-package whose ``__init__.py`` declares ``SCHEME``
(a sphcore.scheme.Scheme), with its hooks in ``hydro.pxi``. The package's ``sphpkg.schemes``
entry point names :data:`SCHEMES`, so a new sub-package is registered with no edit elsewhere."""
import importlib
import pkgutil


def _discover() -> tuple:
    found = []
    for info in pkgutil.iter_modules(__path__):
        if info.ispkg:
            scheme = getattr(importlib.import_module(f"{__name__}.{info.name}"), "SCHEME", None)
            if scheme is not None:
                found.append(scheme)
    return tuple(found)


SCHEMES = _discover()
