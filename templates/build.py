"""How the generated kernels and the runtime's integration loop are compiled: one flag list.

``C_FLAGS`` is the whole of the C compiler's options for both extension modules
(pyproject.toml names ``BuildExt`` as setuptools' ``build_ext``), for the
benchmark's own C build (benchmarks/bench_kernels.py) and for the tests that
compile the kernels themselves, so a benchmark times the code a user runs.
Python's own CFLAGS (``-fwrapv -g -O3 -Wall ...``, from its configure run) and
``$CFLAGS`` are not used: the machine code depends on them, and the one place
that chooses it is here.  Loaded by setuptools as a plain file, so it imports only the standard
library, setuptools and (when the build has it, as pyproject.toml's build requirements
make sure) Cython.
"""

from __future__ import annotations

import os
import shlex
import sysconfig
from concurrent.futures import ThreadPoolExecutor

from setuptools.command.build_ext import build_ext
from setuptools.modified import newer_group

C_FLAGS = (
    "-O3",
    # the package is always compiled on the machine that runs it (pip install from source)
    "-march=native",
    # contract a * b + c into FMA, as gcc does by default in GNU C mode; explicit, because
    # -std=c99/c11 would turn it off and C++ keeps it (Pinocchio's build)
    "-ffp-contract=fast",
    "-DNDEBUG",
)

# Appended for the C that Cython writes from a .pyx (gcc takes the last -O): the Python
# wrappers only convert arguments, take buffers and count references around calls into the
# kernels and the loop, which keep C_FLAGS.  At -O3 they were half of the build's compile
# time.  At -O1 they compile in 0.4x the time, and callgrind counts 0-2% more instructions
# through them than at -O3 (Kernel.accelerations +1.5% and .evaluate -0.1% at N = 1, a 10 Hz
# Python flight-software callback +0.3%, a run's set-up +1.9%), where -O0 costs 4-32% more.
# -fexpensive-optimizations (on from -O2) is what makes gcc put vzeroupper before the returns
# of code that used the AVX registers: without it a Kernel method returned with the upper
# AVX state dirty (tests/test_avx_state.py); it adds no compile time measurable here.
WRAPPER_FLAGS = ("-O1", "-fexpensive-optimizations")


def compiler() -> list[str]:
    """The C compiler command without options: $CC, else the one Python was built with."""
    return shlex.split(os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc")


def jobs() -> int:
    """How many translation units to compile at once: one per core this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class BuildExt(build_ext):
    """setuptools' build_ext (Cython's, when installed) with C_FLAGS in place of Python's CFLAGS,
    every .pyx cythonized and every translation unit of every extension compiled side by side."""

    def finalize_options(self):
        # Cython writes a .pyx's C translation into the build folder, not next to the .pyx
        # (generated/ holds only what `make derive` writes)
        self.cython_c_in_temp = True
        super().finalize_options()

    def build_extensions(self):
        if self.compiler.compiler_type == "unix":
            pic = shlex.split(sysconfig.get_config_var("CCSHARED") or "-fPIC")
            self.compiler.set_executables(compiler_so=[*compiler(), *pic, *C_FLAGS])
        self.check_extensions_list(self.extensions)
        stale = [ext for ext in self.extensions if self.force or newer_group(
            [*ext.sources, *ext.depends], self.get_ext_fullpath(ext.name), "newer")]
        built = self._compile(stale, self._cythonize(stale))
        # build_ext itself then only links what is built (and compiles anything else)
        compile_one_by_one = self.compiler.compile

        def compile_or_reuse(sources, output_dir=None, **options):
            if set(sources) <= built:
                return self.compiler.object_filenames(sources, output_dir=output_dir)
            return compile_one_by_one(sources, output_dir=output_dir, **options)

        self.compiler.compile = compile_or_reuse
        try:
            super().build_extensions()
        finally:
            self.compiler.compile = compile_one_by_one

    def _cythonize(self, extensions) -> set[str]:
        """Translate every .pyx of extensions to C in build_temp, one process per .pyx at once
        (Cython's build_ext does one at a time, on threads that share the GIL); returns the C
        files written."""
        pyx = [src for ext in extensions for src in ext.sources if src.endswith(".pyx")]
        if not pyx:
            return set()
        # imported here: the tests and benchmarks import C_FLAGS where Cython is not installed
        from Cython.Build import cythonize

        includes = sorted({d for ext in extensions for d in ext.include_dirs})
        translated = cythonize(extensions, nthreads=min(jobs(), len(pyx)), build_dir=self.build_temp,
                               include_path=includes, force=self.force, quiet=True)
        wrappers = set()
        for ext, done in zip(extensions, translated):
            wrappers |= {c for src, c in zip(ext.sources, done.sources) if src.endswith(".pyx")}
            ext.sources = done.sources
        return wrappers

    def _compile(self, extensions, wrappers: set[str]) -> set[str]:
        """Compile every translation unit of extensions, jobs() at once: those with C_FLAGS
        first in the order setup.py lists them (the kernel with its Jacobian, the longest, is
        first), then the wrappers with WRAPPER_FLAGS, the largest first; returns the sources."""
        units = [(ext, src) for ext in extensions for src in ext.sources if src not in wrappers]
        units += sorted(((ext, src) for ext in extensions for src in ext.sources if src in wrappers),
                        key=lambda unit: -os.path.getsize(unit[1]))

        def compile_unit(unit):
            ext, src = unit
            extra = [*(ext.extra_compile_args or []), *(WRAPPER_FLAGS if src in wrappers else ())]
            macros = [*ext.define_macros, *((name,) for name in ext.undef_macros)]
            self.compiler.compile([src], output_dir=self.build_temp, macros=macros,
                                  include_dirs=ext.include_dirs, debug=self.debug,
                                  extra_postargs=extra, depends=ext.depends)

        with ThreadPoolExecutor(jobs()) as pool:
            for _ in pool.map(compile_unit, units):
                pass
        return {src for _, src in units}
