"""Compile toy_sph/hydro.pyx against the installed sphcore's loop templates and declarations."""
import os

import numpy
import sphcore
from Cython.Build import cythonize
from setuptools import Extension, setup

# The folder holding the installed sphcore package: Cython finds `sphcore/templates/loops.pxi`
# and `sphcore/*.pxd` below it.
CORE_PARENT = os.path.dirname(os.path.dirname(os.path.abspath(sphcore.__file__)))

setup(
    ext_modules=cythonize(
        [Extension("toy_sph.hydro", ["toy_sph/hydro.pyx"], include_dirs=[numpy.get_include()],
                   extra_compile_args=["-O2"],
                   define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")])],
        include_path=[CORE_PARENT],
        compiler_directives={"language_level": 3, "boundscheck": False, "wraparound": False,
                             "cdivision": True, "initializedcheck": False},
    ),
)
