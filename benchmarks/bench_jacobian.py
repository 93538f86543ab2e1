"""Jacobian benchmark: ns per exact Jacobian of the accelerations on the chain
of ``tests/support/kernel_chain.py``, N = 1, 2, 4, ..., 64, kanechain's
``kc_jacobian`` against Pinocchio's ``computeABADerivatives``.

    python -m benchmarks.bench_jacobian            # the figures
    python -m benchmarks.bench_jacobian --quick    # short samples: checks everything works

Implementations (``impl`` in results.json, benchmark ``jacobian-eval``):

- ``kanechain-c-jacobian``: generated/kanechain_kernel.c's ``kc_jacobian``
  (both phases and d(rddot_BN_B, omegadot_BN_B, theta_ddot) / d(omega_BN_B,
  theta, theta_dot, F_B, L_B, u), 9 + 3 N columns), timed in C
  (benchmarks/cpp/kc_kernel_bench.c, solver "jacobian");
- ``pinocchio-aba-derivatives``: Pinocchio's C++ ``computeABADerivatives``
  (free-flyer root, LOCAL convention, the force and torque at B as the root's
  external force; ddq and d ddq / d(q, v, tau), 18 + 3 N columns), compiled
  header-only with the same C_FLAGS (benchmarks/cpp/pinocchio_aba_derivatives_bench.cpp).

Each runs in a process of its own, as in benchmarks/bench_kernels.py (the same
timing scheme, inputs and checks): the accelerations of both agree with each
other to 1e-10, and so do the input columns, kanechain's d a / d(F_B, L_B, u)
against Pinocchio's Minv, which is the same matrix (the root's LOCAL frame is
B, its generalized force the force and torque at B).  The state columns are
proven against differences and SymPy in the tests (tests/test_kernel_jacobian.py).
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from kanechain.templates.build import C_FLAGS

from tests.support.kernel_chain import SIZES, chain_model, chain_state
from .bench_kernels import (AGREE_TOL, BUILD, CPP, PIN_DEFINES, QUIET, _build, build_kernel, cmeel_prefix,
                            kc_input_text, rel_diff, run_timer, setup_info)
from .results_io import RESULTS, not_written_because, save_rows

BENCHMARK = "jacobian-eval"


def build_pinocchio_derivatives():
    prefix = cmeel_prefix()
    inc, eigen = prefix / "include", prefix / "include" / "eigen3"
    src = CPP / "pinocchio_aba_derivatives_bench.cpp"
    out = BUILD / "pinocchio_aba_derivatives_bench"
    cmd = [os.environ.get("CXX", "g++"), "-std=c++17", *C_FLAGS, *QUIET, *PIN_DEFINES, f"-I{inc}", f"-I{eigen}",
           str(src), "-o", str(out)]
    return _build(out, cmd, [src, CPP / "pinocchio_problem.h", CPP / "timing.h"])


def bench_size(n: int, exes: dict, args) -> list[dict]:
    from tests.support.pinocchio_model import dump_text, kanechain_accelerations, pinocchio_inputs, to_pinocchio

    model, st = chain_model(n), chain_state(n)
    pm = to_pinocchio(model)
    inputs = pinocchio_inputs(pm, st["omega_BN_B"], st["theta"], st["theta_dot"], st["u"], st["F_B"], st["L_B"])
    BUILD.mkdir(parents=True, exist_ok=True)
    pin_file, kc_file = BUILD / f"pinocchio_n{n}.txt", BUILD / f"kanechain_n{n}.txt"
    pin_file.write_text(dump_text(pm, inputs))
    kc_file.write_text(kc_input_text(model, st))
    min_ns = args.min_sample_us * 1e3
    pin = run_timer([exes["pin"], pin_file, args.samples, min_ns])
    kc = run_timer([exes["kc"], kc_file, "jacobian", args.samples, min_ns])
    k = 6 + n
    checks = {
        "accelerations": rel_diff((kc["rddot"], kc["omegadot"], kc["theta_ddot"]),
                                  kanechain_accelerations(pin["ddq"], inputs.v)),
        "M^-1": rel_diff((kc["Minv"].reshape(k, k),), (pin["Minv"].reshape(k, k),)),
    }
    bad = [f"{what}: {d:.2e}" for what, d in checks.items() if d > AGREE_TOL]
    if bad:
        raise RuntimeError(f"N = {n}: kc_jacobian and computeABADerivatives disagree beyond {AGREE_TOL:g}: "
                           + "; ".join(bad))
    base = float(np.ravel(pin["median_ns"])[0])
    rows = []
    for impl, t in (("pinocchio-aba-derivatives", pin), ("kanechain-c-jacobian", kc)):
        med = float(np.ravel(t["median_ns"])[0])
        rows.append(dict(benchmark=BENCHMARK, impl=impl, n=n, ns_per_eval=med, q1_ns=float(np.ravel(t["q1_ns"])[0]),
                         q3_ns=float(np.ravel(t["q3_ns"])[0]), samples=int(np.ravel(t["samples"])[0]),
                         ratio_to_pinocchio=med / base, rel_diff_accelerations=checks["accelerations"],
                         rel_diff_minv=checks["M^-1"]))
        print(f"N = {n:2d}  {impl:28s} {med:12.1f} ns  {med / base:6.2f}x", flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="kanechain's exact Jacobian against Pinocchio's computeABADerivatives")
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--samples", type=int, default=101, help="samples per timing (median)")
    ap.add_argument("--min-sample-us", type=float, default=500.0, help="minimum length of one sample")
    ap.add_argument("--quick", action="store_true", help="few short samples; results.json untouched")
    ap.add_argument("--no-write", action="store_true", help="do not touch results.json")
    ap.add_argument("--results", default=RESULTS, help="results file to merge into")
    args = ap.parse_args(argv)
    if args.quick:
        args.samples, args.min_sample_us = 5, 50.0
    exes = {"pin": build_pinocchio_derivatives(), "kc": build_kernel({}, name="kc_jacobian_bench")}
    rows = []
    for n in args.sizes:
        rows += bench_size(n, exes, args)
    save_rows(rows, not_written_because(args), args.results, jacobian_bench_setup=setup_info())
    return 0


if __name__ == "__main__":
    sys.exit(main())
