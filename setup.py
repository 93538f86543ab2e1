"""The two compiled extensions (everything else is in pyproject.toml; the
extensions are here because setuptools marks ext-modules in pyproject.toml
experimental and warns on every install).  Both are compiled with the one
flag list of templates/build.py (C_FLAGS, applied by its build_ext, which
pyproject.toml names as the build_ext command), which the benchmark's C
build uses too, but the C that Cython writes from the .pyx wrappers, which
gets WRAPPER_FLAGS.  That build_ext cythonizes both .pyx at once and compiles
every translation unit of both side by side (one per core), the kernel, the
longest, first: keep its extension first."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        # the generated C kernel and its Cython wrapper (generated/, emitted by
        # `make derive` and committed); setuptools cythonizes the .pyx at build time
        Extension("kanechain.generated._kernels",
                  sources=["generated/_kernels.pyx", "generated/kanechain_kernel.c"],
                  include_dirs=["generated"]),
        # the runtime's compiled integration loop; it calls the kernel above only
        # through its kc_api capsule, so it needs the kernel's header and nothing else
        Extension("kanechain.simulation._integrate",
                  sources=["runtime/simulation/_integrate.pyx", "runtime/simulation/integrator.c",
                           "runtime/simulation/actuators.c", "runtime/simulation/lu.c"],
                  include_dirs=["generated", "runtime/simulation"]),
    ],
)
