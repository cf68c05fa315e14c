"""Build every Cython extension of the package (-O3; OpenMP when a test compile shows the compiler
has it), after generating each built-in scheme's loop module from its declaration."""
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy
from Cython.Build import cythonize
from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).parent
EXTENSION_DIRS = ("sphcore", "schemes")
sys.path.insert(0, str(ROOT))


def write_scheme_modules() -> None:
    """The generated _loops.pyx of every built-in scheme (sphcore.plugin_build)."""
    from schemes import SCHEMES
    from sphcore.plugin_build import PluginBuildError, write_module

    for scheme in SCHEMES:
        try:
            write_module(scheme)
        except PluginBuildError as exc:
            sys.exit(f"error: {exc}")


def compiler_has_openmp() -> bool:
    """Compile and link a tiny OpenMP program with the default C compiler."""
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        return False
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "omp.c"
        src.write_text("#include <omp.h>\nint main(void){return omp_get_max_threads() > 0 ? 0 : 1;}\n")
        res = subprocess.run([cc, "-fopenmp", str(src), "-o", str(Path(tmp) / "omp")],
                             capture_output=True)
        return res.returncode == 0


def find_extensions(openmp: bool):
    cflags = ["-O3", "-fno-math-errno", "-Wno-unused-function", "-Wno-unreachable-code"]
    ldflags = []
    if openmp:
        cflags.append("-fopenmp")
        ldflags.append("-fopenmp")
    exts = []
    for top in EXTENSION_DIRS:
        for pyx in sorted((ROOT / top).rglob("*.pyx")):
            rel = pyx.relative_to(ROOT).with_suffix("")
            exts.append(Extension(".".join(rel.parts), [str(pyx.relative_to(ROOT))],
                                  include_dirs=[numpy.get_include()],
                                  extra_compile_args=cflags, extra_link_args=ldflags,
                                  define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")]))
    return exts


write_scheme_modules()
OPENMP = compiler_has_openmp()
if not OPENMP:
    print("warning: the C compiler has no OpenMP; building serial extensions", file=sys.stderr)

setup(
    ext_modules=cythonize(
        find_extensions(OPENMP),
        include_path=[str(ROOT)],
        compiler_directives={"language_level": 3, "boundscheck": False, "wraparound": False,
                             "cdivision": True, "initializedcheck": False},
        compile_time_env={"HAVE_OPENMP": OPENMP},
    ),
    cmdclass={"build_ext": build_ext},
)
