"""Fixtures shared by several test folders.

``module_glass_cache``: one glass cache (SPH_GLASS_CACHE) per test module, in a temporary folder.

``plugin``: the out-of-tree toy scheme of ``tests/toy_scheme/`` (a setuptools/Cython project that
registers ``toy`` in the ``sphpkg.schemes`` entry-point group), pip-installed once per session and
uninstalled at its end. It is built against the installed sphcore (the ``.pxd`` and ``.pxi`` files
are found below sphcore's parent folder), so it is installed without build isolation: everything it
needs (setuptools, Cython, numpy, sphcore) is already installed, and no network is needed.
"""
import importlib
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

TOY_DIR = Path(__file__).resolve().parent / "toy_scheme"
TOY_DIST = "toy-sph"


def pip(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True, text=True,
                          timeout=timeout)


class Plugin:
    """The toy plugin, built from the copy `src`: install() and uninstall() are idempotent, so a
    test may uninstall it and a later one install it again (from the same build folder)."""

    def __init__(self, src: Path):
        self.src = src
        self.installed = False

    def install(self):
        if self.installed:
            return
        if pip("--version").returncode != 0:
            pytest.skip(f"pip is not available for {sys.executable}: cannot install the toy plugin")
        missing = [m for m in ("setuptools", "Cython", "numpy") if importlib.util.find_spec(m) is None]
        if missing:
            # the plugin compiles against the *installed* sphcore, so it cannot be built in an isolated
            # build environment (which would not have sphcore): its build deps must be installed here
            pytest.skip(f"{', '.join(missing)} not installed in this environment; the toy plugin is built "
                        "without build isolation against the installed sphcore (pip install cython setuptools)")
        # offline: every build requirement is already in this environment
        res = pip("install", "--no-build-isolation", "--no-deps", "-q", str(self.src))
        assert res.returncode == 0, f"pip install of the toy plugin failed:\n{res.stdout}\n{res.stderr}"
        self.installed = True
        importlib.invalidate_caches()

    def uninstall(self):
        if self.installed:
            res = pip("uninstall", "-y", "-q", TOY_DIST)
            assert res.returncode == 0, f"pip uninstall failed:\n{res.stdout}\n{res.stderr}"
            self.installed = False
            importlib.invalidate_caches()


@pytest.fixture(scope="session")
def plugin(tmp_path_factory):
    """The installed toy plugin (call install() again after a test that uninstalled it)."""
    # build from a copy: pip/setuptools/Cython write build/, *.egg-info and hydro.c beside the sources
    src = tmp_path_factory.mktemp("toy") / "toy_scheme"
    shutil.copytree(TOY_DIR, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "*.c", "*.so"))
    p = Plugin(src)
    try:
        p.install()
        yield p
    finally:
        p.uninstall()


@pytest.fixture(scope="module")
def module_glass_cache(tmp_path_factory):
    """One glass cache (SPH_GLASS_CACHE) for a test module: the glasses its scenes need are relaxed
    once per module, in a temporary folder."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SPH_GLASS_CACHE", str(tmp_path_factory.mktemp("glasses")))
        yield
