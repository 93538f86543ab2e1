"""Python-level kernel timings, one peer per process (run by benchmarks/bench_kernels.py):

    python -m benchmarks.python_timing PEER N SAMPLES MIN_SAMPLE_NS [NUMPY_BUDGET_S]

PEER is ``kanechain`` (the generated kernel through ``Kernel``: ``accelerations``
with preallocated outputs for both solvers, and ``bind`` + ``evaluate``),
``pinocchio`` (``pinocchio.aba`` from Python) or ``reference`` (the NumPy
reference of kanechain.derivation).  Each is timed in a fresh interpreter that
loads no other peer's compiled extension: the kanechain process imports
neither Pinocchio nor Basilisk, so nothing has touched the vector state or the
caches before it (numpy is the one other extension there, and every peer's).
Prints one JSON object: impl -> timing and accelerations at the benchmark's
state of the chain of N bodies.
"""

from __future__ import annotations

import functools
import json
import sys
import time

import numpy as np

from tests.support.kernel_chain import chain_model, chain_state


def time_python(fn, samples: int, min_sample_ns: float) -> dict:
    """The scheme of benchmarks/cpp/timing.h: calibrate the calls per sample, median."""
    for _ in range(min(100, samples * 10)):
        fn()
    inner = 1
    clock = time.perf_counter_ns
    while True:
        t0 = clock()
        for _ in range(inner):
            fn()
        if clock() - t0 >= min_sample_ns or inner >= 1 << 24:
            break
        inner *= 2
    per = []
    for _ in range(samples):
        t0 = clock()
        for _ in range(inner):
            fn()
        per.append((clock() - t0) / inner)
    per.sort()
    return dict(median_ns=per[len(per) // 2], q1_ns=per[len(per) // 4],
                q3_ns=per[(3 * len(per)) // 4], samples=samples, inner=inner)


def _acc(rddot, omegadot, theta_ddot) -> list:
    return [np.asarray(x, float).tolist() for x in (rddot, omegadot, theta_ddot)]


PEERS = ("pinocchio", "Basilisk", "eigenpy")


def kanechain(n: int, samples: int, min_ns: float) -> dict:
    from kanechain.generated._kernels import Kernel

    loaded = sorted(m for m in sys.modules if m.split(".")[0] in PEERS)
    if loaded:
        raise RuntimeError(f"another peer's extension is loaded in the kanechain timing process: {loaded}")

    model, st = chain_model(n), chain_state(n)
    out = {}
    for solver in ("recursive", "dense"):
        k = Kernel(model, solver=solver)
        outs = (np.empty(3), np.empty(3), np.empty(n))
        call = functools.partial(k.accelerations, st["omega_BN_B"], st["theta"], st["theta_dot"],
                                 st["u"], st["F_B"], st["L_B"], *outs)
        t = time_python(call, samples, min_ns)
        call()
        out[f"kanechain-python-{solver}"] = dict(t, acc=_acc(*outs))
        if solver == "recursive":
            outs = (np.empty(3), np.empty(3), np.empty(n))
            k.bind(st["omega_BN_B"], st["theta"], st["theta_dot"], st["u"], st["F_B"], st["L_B"], *outs)
            t = time_python(k.evaluate, samples, min_ns)
            k.evaluate()
            out["kanechain-python-evaluate"] = dict(t, acc=_acc(*outs))
    return out


def pinocchio(n: int, samples: int, min_ns: float) -> dict:
    import pinocchio as pin

    from tests.support.pinocchio_model import kanechain_accelerations, pinocchio_inputs, to_pinocchio

    st = chain_state(n)
    pm = to_pinocchio(chain_model(n))
    inputs = pinocchio_inputs(pm, st["omega_BN_B"], st["theta"], st["theta_dot"], st["u"],
                              st["F_B"], st["L_B"])
    data = pm.createData()
    fext = pin.StdVec_Force()
    for f in inputs.fext:
        fext.append(f)
    aba = functools.partial(pin.aba, pm, data, inputs.q, inputs.v, inputs.tau, fext)
    t = time_python(aba, samples, min_ns)
    return {"pinocchio-python": dict(t, acc=_acc(*kanechain_accelerations(np.array(aba()), inputs.v)))}


def reference(n: int, samples: int, min_ns: float, budget_s: float) -> dict:
    from kanechain.derivation.reference import accelerations

    ref = functools.partial(accelerations, chain_model(n), **chain_state(n))
    t0 = time.perf_counter()
    acc = ref()
    once = time.perf_counter() - t0
    samples = int(max(3, min(samples, budget_s / max(once, 1e-9))))
    t = time_python(ref, samples, 0.0)
    return {"numpy-reference": dict(t, acc=_acc(acc.rddot_BN_B, acc.omegadot_BN_B, acc.theta_ddot))}


def loop_floor(samples: int, min_ns: float) -> float:
    """What the timing loop itself costs per call: the cheapest builtin."""
    return time_python(int, samples, min_ns)["median_ns"]


def main(argv) -> int:
    peer, n, samples, min_ns = argv[0], int(argv[1]), int(argv[2]), float(argv[3])
    if peer == "kanechain":
        out = kanechain(n, samples, min_ns)
    elif peer == "pinocchio":
        out = pinocchio(n, samples, min_ns)
    elif peer == "reference":
        out = reference(n, samples, min_ns, float(argv[4]))
    else:
        print(f"unknown peer {peer!r} (kanechain, pinocchio or reference)", file=sys.stderr)
        return 2
    floor = loop_floor(samples, min_ns)
    for row in out.values():
        row["python_loop_floor_ns"] = floor
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
