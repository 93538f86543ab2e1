"""How the generated kernels and the runtime's integration loop are compiled: one flag list.

``C_FLAGS`` is the whole of the C compiler's options for both extension modules
(pyproject.toml names ``BuildExt`` as setuptools' ``build_ext``), for the
benchmark's own C build (benchmarks/bench_kernels.py) and for the tests that
compile the kernels themselves, so a benchmark times the code a user runs.
Python's own CFLAGS (``-fwrapv -g -O3 -Wall ...``, from its configure run) and
``$CFLAGS`` are not used: the machine code depends on them, and the one place
that chooses it is here.  Loaded by setuptools as a plain file, so it imports only the standard
library and setuptools.
"""

from __future__ import annotations

import os
import shlex
import sysconfig

from setuptools.command.build_ext import build_ext

C_FLAGS = (
    "-O3",
    # the package is always compiled on the machine that runs it (pip install from source)
    "-march=native",
    # contract a * b + c into FMA, as gcc does by default in GNU C mode; explicit, because
    # -std=c99/c11 would turn it off and C++ keeps it (Pinocchio's build)
    "-ffp-contract=fast",
    "-DNDEBUG",
)


def compiler() -> list[str]:
    """The C compiler command without options: $CC, else the one Python was built with."""
    return shlex.split(os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc")


class BuildExt(build_ext):
    """setuptools' build_ext (Cython's, when installed) with C_FLAGS in place of Python's CFLAGS."""

    def finalize_options(self):
        # Cython writes a .pyx's C translation into the build folder, not next to the .pyx
        # (generated/ holds only what `make derive` writes)
        self.cython_c_in_temp = True
        super().finalize_options()

    def build_extensions(self):
        if self.compiler.compiler_type == "unix":
            pic = shlex.split(sysconfig.get_config_var("CCSHARED") or "-fPIC")
            self.compiler.set_executables(compiler_so=[*compiler(), *pic, *C_FLAGS])
        super().build_extensions()
