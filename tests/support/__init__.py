"""Test support: the oracles and shared helpers of the suite, outside the
installed package (``kanechain`` ships none of this).

- ``scenarios``: random general scenarios, and ``fuse_locked`` (a locked
  chain as the rigid body it must move like);
- ``reference_loop``: the compiled integration loop in plain Python over the
  NumPy reference;
- ``kernels``: random kernel models and states, and the error measure of the
  kernel tests;
- ``basilisk_model``, ``pinocchio_model``: the same model in Basilisk and in
  Pinocchio (independent implementations; the benchmarks time against them);
- ``panel``, ``kernel_chain``: the benchmark's flexible-panel models;
- ``dask_faults``: a Dask worker plugin that kills its worker as a given
  campaign batch begins executing (the worker-kill test).
- ``cli``: the ``kanechain`` command called in this process with its output
  captured, a folder's contents as digests, and ``run_refused``, the bad-scenario
  tests' one check of exit status, whole lines on standard error and nothing
  written.

The benchmarks (run as ``python -m benchmarks.<name>`` from the repository
root) import these as ``tests.support.<name>``; no test imports
``benchmarks``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
GENERATED = ROOT / "generated"


def scenario_script(name: str):
    """``scenarios/<name>.py`` as a module (they are scripts, not a package),
    loaded once under its own name."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, SCENARIOS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod
