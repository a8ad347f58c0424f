"""The one compiled extension, ``cosim.compiled_core._core`` (cosim/compiled_core/): the compiled core,
the law's step and the platoon's Pinocchio work in C++, built against the pin wheel's own headers
(``libpinocchio``, ``cmeel-boost``) and ``cmeel-eigen``, build requirements in pyproject.toml. Required:
without a C++17 compiler the install stops with one line saying what to install. Everything else about
the package is declared in pyproject.toml.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from pathlib import Path

from pybind11.setup_helpers import ParallelCompile, Pybind11Extension, build_ext
from setuptools import setup

NO_COMPILER = (
    "uav-platoon-cosim: building its compiled core needs a C++17 compiler on the PATH "
    "(g++ or clang++; Debian/Ubuntu: apt install g++), or CXX naming one"
)


class BuildCore(build_ext):
    """build_ext that stops at once, in one line, where there is no C++ compiler to build the core."""

    def run(self):
        cxx = (os.environ.get("CXX") or "c++").split()[0]
        if shutil.which(cxx) is None and shutil.which("g++") is None and shutil.which("clang++") is None:
            sys.exit(NO_COMPILER)
        super().run()


# the three units (the bindings, ABA, the law's terms) compile side by side, one per core
ParallelCompile("COSIM_BUILD_JOBS", default=0).install()
SOURCES = ["cosim/compiled_core/module.cpp", "cosim/compiled_core/aba.cpp", "cosim/compiled_core/terms.cpp"]


def source_hash() -> str:
    """What cosim/compiled_core/__init__.py compares, to refuse an extension built from other sources (its
    ``_source_hash``, written again here: the build environment cannot import the package)."""
    h = hashlib.sha256()
    for f in sorted((Path(__file__).parent / "cosim" / "compiled_core").glob("*.[ch]pp")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def cmeel_include() -> list[str]:
    """The include folders of the cmeel prefix that holds Pinocchio's headers (the build environment's)."""
    for entry in sys.path:
        inc = Path(entry) / "cmeel.prefix" / "include"
        if (inc / "pinocchio" / "multibody.hpp").is_file() and (inc / "eigen3" / "Eigen").is_dir():
            return [str(inc), str(inc / "eigen3")]
    return []  # no headers: the optional build fails, the install goes on without it


setup(
    ext_modules=[
        Pybind11Extension(
            "cosim.compiled_core._core",
            SOURCES,
            # the headers the units include: an edited one rebuilds them (setuptools compares times)
            depends=sorted(str(p) for p in Path("cosim/compiled_core").glob("*.hpp")),
            include_dirs=cmeel_include(),
            # the compile definitions of the pin wheel's CMake config (lib/cmake/pinocchio)
            define_macros=[
                ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
                ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
                ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
                ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
                ("COSIM_PINSTEP_SOURCE", f'"{source_hash()}"'),
            ],
            # -ffp-contract=off: no fused multiply-add, so the bits are those of the Python path's
            extra_compile_args=["-O2", "-ffp-contract=off", "-g0"],
            cxx_std=17,
        )
    ],
    cmdclass={"build_ext": BuildCore},
)
