"""Build the toy schemes against the installed sphcore: generate, for each, the module that
instantiates the core's loops with its hydro.pxi, then compile it."""
import os
import sys

import numpy
import sphcore
from Cython.Build import cythonize
from setuptools import Extension, setup
from sphcore.plugin_build import write_module

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import toy_exchange  # noqa: E402  (the packages of this project, beside this file)
import toy_sph  # noqa: E402

# The folder holding the installed sphcore package: Cython finds `sphcore/templates/*.pxi` and
# `sphcore/*.pxd` below it.
CORE_PARENT = os.path.dirname(os.path.dirname(os.path.abspath(sphcore.__file__)))
SCHEMES = (toy_sph.SCHEME, toy_exchange.SCHEME)

setup(
    ext_modules=cythonize(
        [Extension(s.module, [os.path.relpath(write_module(s, s.package))],
                   include_dirs=[numpy.get_include()], extra_compile_args=["-O2"],
                   define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")])
         for s in SCHEMES],
        include_path=[CORE_PARENT],
        compiler_directives={"language_level": 3, "boundscheck": False, "wraparound": False,
                             "cdivision": True, "initializedcheck": False},
    ),
)
