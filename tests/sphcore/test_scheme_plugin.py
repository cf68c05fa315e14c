"""A hydro scheme from a separate package plugs in with no edit to sphcore/, schemes/ or drivers/.

``tests/toy_scheme/`` is a complete plugin: a setuptools/Cython project whose ``toy_sph/hydro.pxi``
holds its hooks (pressure-only SPH: the core's density sums and h iteration, its own force pair, no
viscosity), whose setup.py has sphcore.plugin_build generate the module that instantiates the core's
loops with them, and which registers ``toy`` in the
``sphpkg.schemes`` entry-point group. It is built against the installed sphcore (the ``.pxd`` and
``.pxi`` files are found below sphcore's parent folder); the ``plugin`` fixture (tests/conftest.py)
pip-installs it without build isolation and uninstalls it at the end.
"""
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import sphcore
from schemes import SCHEMES
from sphcore.config import ConfigWarning, load_scene
from sphcore.problems import get_problem, sod_shock
from sphcore.run_files import compute_statistics
from sphcore.scheme import Scheme, get_scheme, registry
from sphcore.simulation import Simulation
from sphcore.snapshot import read_snapshot

TOY_DIR = Path(__file__).resolve().parents[1] / "toy_scheme"
REPO = Path(__file__).resolve().parents[2]
SCENE_1D = REPO / "configs" / "sod_shock_1d.yml"


def test_toy_package_layout():
    """The plugin is a standalone project: pyproject with a Cython build requirement and the entry
    point, setup.py taking the include path from the installed sphcore and generating the loop
    module from the declaration, and the hooks in hydro.pxi."""
    pyproject = (TOY_DIR / "pyproject.toml").read_text()
    assert 'requires = ["setuptools>=61", "cython>=3", "numpy"]' in pyproject
    assert '[project.entry-points."sphpkg.schemes"]' in pyproject and 'toy = "toy_sph:SCHEME"' in pyproject
    setup = (TOY_DIR / "setup.py").read_text()
    assert "os.path.dirname(os.path.dirname(os.path.abspath(sphcore.__file__)))" in setup
    assert "include_path=[CORE_PARENT]" in setup and "numpy.get_include()" in setup
    assert "write_module(" in setup
    assert "cdef inline void force_pair(" in (TOY_DIR / "toy_sph" / "hydro.pxi").read_text()
    # the core ships what a plugin compiles against
    core = Path(sphcore.__file__).parent
    for name in ("templates/loops.pxi", "templates/context.pxi", "core_fields.pxd", "kernels.pxd",
                 "neighbours.pxd", "hydro_blocks.pxd", "plugin_build.py"):
        assert (core / name).is_file(), name


def test_registry_lists_the_plugin(plugin):
    """After installation the registry holds "toy" (from the entry point, not from schemes/), next to
    the built-in schemes; its compiled module lives outside the core's folders."""
    schemes = registry()
    assert "toy" in schemes and "traditional" in schemes
    toy = schemes["toy"]
    assert isinstance(toy, Scheme) and toy.module == "toy_sph._loops" and toy.loops == ("density", "force")
    assert "toy" not in {s.name for s in SCHEMES}
    compiled = Path(toy.compiled().__file__).resolve()
    assert compiled.suffix in (".so", ".pyd")
    for folder in ("sphcore", "schemes", "drivers"):
        assert not compiled.is_relative_to(REPO / folder)
    assert get_scheme("toy") == toy


def test_sph_schemes_command_lists_the_plugin(plugin):
    """`sph schemes` (run as a fresh interpreter, so entry points are discovered from scratch)
    prints the toy scheme and its description."""
    res = subprocess.run([sys.executable, "-m", "drivers.cli", "schemes"], capture_output=True, text=True,
                         cwd=REPO, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "toy: toy plugin: pressure-only SPH" in res.stdout
    assert "traditional:" in res.stdout


def test_sod_runs_with_the_plugin(plugin, tmp_path):
    """A 1D Sod scene (resolution 200) runs with --scheme toy to t_end = 0.2 and writes its snapshots,
    recording the scheme. The toy is a real hydro scheme: momentum is conserved to round-off
    (antisymmetric pair force; measured 1e-16), total energy to 1e-3 (measured 2.6e-5: KDK error only),
    and the profile is a Sod solution, if a noisy one without viscosity (measured windowed L1_rho 0.023,
    L1_v 0.057, against 0.017 and 0.028 for traditional SPH; asserted < 0.04 and < 0.1)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scene = load_scene(SCENE_1D, ["InitialConditions:resolution=200"], scheme="toy",
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
    assert scene.scheme_name == "toy"
    sim = Simulation(scene, tmp_path, overwrite=True, progress=False)
    p = sim.particles
    E0 = float(np.sum(p.m * p.u))
    summary = sim.run()
    assert summary["time"] == pytest.approx(0.2, rel=1e-12)
    assert len(summary["snapshots"]) == 2 and all(os.path.isfile(s) for s in summary["snapshots"])
    snap = read_snapshot(summary["snapshots"][-1])
    assert snap["hydro_scheme"]["Scheme"] == "toy"
    assert snap["header"]["Time"] == pytest.approx(0.2, rel=1e-12)
    assert "InternalEnergyRates" in snap["fields"]
    st = compute_statistics(p)
    assert abs(st["mom"][0]) < 1e-12 * np.sum(p.m * np.abs(p.v[:, 0]))
    assert abs(st["E_kin"] + st["E_int"] - E0) / E0 < 1e-3
    err = sod_shock.error_metrics(dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h), summary["time"], dim=1)
    assert err["L1_rho"] < 0.04 and err["L1_v"] < 0.1, err


def test_uninstall_removes_the_scheme(plugin):
    """pip uninstall takes the scheme out of the registry again (last test of the module)."""
    plugin.uninstall()
    assert "toy" not in registry()
    with pytest.raises(KeyError, match="unknown scheme 'toy'"):
        get_scheme("toy")
