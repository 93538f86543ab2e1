"""Kernel benchmark: ns per full state-derivative evaluation (one call
computing rddot_BN_B, omegadot_BN_B and every theta_ddot) of the chain of
``tests/support/kernel_chain.py`` for N = 1, 2, 4, ..., 64, all measured in one
run, with a check that every implementation computes the same numbers.

    python -m benchmarks.bench_kernels            # the figures (minutes; the first
                                                  # header-only Pinocchio build takes 5-10)
    python -m benchmarks.bench_kernels --quick    # short samples: checks everything works

Every implementation is timed in a process of its own: each C/C++ timing
program runs alone, and the Python-level timings run in fresh interpreters
(benchmarks/python_timing.py), kanechain's with no other peer's compiled
extension loaded, so that no library runs after another has left the vector
state dirty or the caches warm with its own data.  This driver only builds,
writes the inputs and compares.  All C and C++ code is compiled with the one
flag list of kanechain.templates.build (C_FLAGS), the extension's.

Implementations (``impl`` in results.json, benchmark ``kernel-eval``):

- ``pinocchio-aba[-wheel][-world][-tau]``: Pinocchio 4.1's C++ ``aba``
  (free-flyer root) timed in C++ (benchmarks/cpp/pinocchio_aba_bench.cpp),
  eight variants: compiled here header-only with C_FLAGS, or ``-wheel``
  calling the ``aba`` compiled into the wheel's libpinocchio_default (built for
  a generic x86-64, so this program is too: Eigen's ABI depends on the vector
  width); LOCAL convention, or ``-world`` (same ddq, other internal frames);
  the force and torque at B as an external force on the root, or ``-tau`` as
  the free flyer's joint torque with the ``aba`` that takes no external
  forces.  Ratios are to the fastest of the eight at each N; ``pinocchio-aba``
  is the reference of the agreement check;
- ``kanechain-c-recursive``, ``kanechain-c-dense``: the generated C kernel
  (generated/kanechain_kernel.c) timed in a C loop
  (benchmarks/cpp/kc_kernel_bench.c), solver 0 and 1;
- ``kanechain-c-recursive-no-avx512``: the recursive kernel built with
  ``-mno-avx512f`` added, on CPUs that have AVX-512: whether it helps;
- ``kanechain-c-special-recursive``, ``kanechain-c-special-dense``: the
  kernels generated for this very model (generated/kanechain_special.h: its
  numbers and sizes compiled in), where ``make derive`` emits one for the N;
  likewise any other kernel generated for it (``special_kernels``: e.g. the
  SymPy-emitted ones, ``kanechain-c-sympy``);
- ``kanechain-python-recursive``, ``kanechain-python-dense``: the same
  kernels called from Python through ``kanechain.generated._kernels.Kernel``
  with preallocated outputs; the difference to the C loop at N = 1 is the
  Python call overhead;
- ``kanechain-python-evaluate``: the recursive kernel through ``bind()`` once
  and ``evaluate()`` per call (arrays fixed in advance, the cheapest call);
- ``pinocchio-python``: ``pinocchio.aba`` called from Python;
- ``numpy-reference``: ``kanechain.derivation.reference.accelerations``
  (fewer samples: it is seconds per call at N = 64).

Timing: a sample is a run of back-to-back calls lasting at least
``--min-sample-us``; a timing is the median over ``--samples`` samples of ns
per call (benchmarks/cpp/timing.h, and the same scheme in Python).  Every
implementation is timed once per round, in ``--rounds`` rounds one after
another (a fresh process each time), and its figure is the median over the
rounds; its ratio to the fastest Pinocchio variant is the median over rounds of
each round's own ratio (combine_rounds).  Why: a process's speed on this
shared machine drifts by up to 40% over seconds, and timed once (one ~50 ms
window each) an implementation got whichever spell it fell into; the C loop
once came out slower than the same kernel called from Python.

Agreement: every implementation's accelerations are compared with the C++
``pinocchio-aba`` output at the same state, max |difference| / max |value|
over each of rddot, omegadot and theta_ddot; more than 1e-10 fails the run.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from kanechain.derivation.model import Model
from kanechain.templates.build import C_FLAGS, compiler

from tests.support.kernel_chain import SIZES, chain_model, chain_state
from .results_io import RESULTS, cpu_flags, not_written_because, save_rows

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CPP = HERE / "cpp"
BUILD = ROOT / "build" / "bench"
AGREE_TOL = 1e-10
BENCHMARK = "kernel-eval"

# Pinocchio's CMake target sets these (its joint variant exceeds boost's
# default MPL limits).
PIN_DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
QUIET = ["-w"]  # Eigen and boost headers warn a lot under -O3; none of it is ours


# --------------------------------------------------------------------- build

def cmeel_prefix() -> Path:
    import pinocchio
    for parent in Path(pinocchio.__file__).resolve().parents:
        if parent.name == "cmeel.prefix":
            return parent
    raise RuntimeError("pinocchio is not installed from the `pin` wheel (no cmeel.prefix)")


def _build(out: Path, cmd: list[str], sources: list[Path]) -> Path:
    """Compile unless the binary is newer than its sources and was built
    with the same command (a stamp file holds it)."""
    stamp = out.with_suffix(".cmd")
    text = " ".join(cmd)
    if (out.exists() and stamp.exists() and stamp.read_text() == text
            and all(out.stat().st_mtime > s.stat().st_mtime for s in sources)):
        return out
    print(f"compiling {out.name} ...", flush=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    stamp.write_text(text)
    print(f"  {time.perf_counter() - t0:.0f} s", flush=True)
    return out


def build_pinocchio(wheel_lib: bool) -> Path:
    prefix = cmeel_prefix()
    inc, eigen, lib = prefix / "include", prefix / "include" / "eigen3", prefix / "lib"
    if not (eigen / "Eigen" / "Core").exists():
        raise RuntimeError(f"no Eigen headers in {eigen}: pip install cmeel-eigen (the bench extra)")
    src = CPP / "pinocchio_aba_bench.cpp"
    cxx = os.environ.get("CXX", "g++")
    if wheel_lib:
        out = BUILD / "pinocchio_aba_bench_wheel"
        cmd = [cxx, "-std=c++17", "-O3", "-DNDEBUG", *QUIET, *PIN_DEFINES,
               "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", f"-I{inc}", f"-I{eigen}", str(src),
               "-o", str(out), f"-L{lib}", "-lpinocchio_default", f"-Wl,-rpath,{lib}"]
    else:
        out = BUILD / "pinocchio_aba_bench"
        cmd = [cxx, "-std=c++17", *C_FLAGS, *QUIET, *PIN_DEFINES, f"-I{inc}", f"-I{eigen}", str(src),
               "-o", str(out)]
    return _build(out, cmd, [src, CPP / "pinocchio_problem.h", CPP / "timing.h"])


SPECIAL_RE = re.compile(r"^int kc_(\w+)_accelerations\(", re.M)
# kernels generated for the benchmarked chain are named [<family>_]panel_n<N>[_<variant>]
# (templates/specializations.py): family "" is the specialized recursive kernel, e.g.
# panel_n2_dense -> kanechain-c-special-dense; sympy_panel_n2 -> kanechain-c-sympy
SPECIAL_NAME = re.compile(r"^(?:(\w+?)_)?panel_n(\d+)(?:_(\w+))?$")


def special_kernels() -> dict[str, tuple[int, str]]:
    """Kernels generated for the benchmarked chain, declared in generated/*.h
    (besides the general kernel's header), each in generated/kc_<name>.c:
    name -> (N, impl)."""
    gen = ROOT / "generated"
    out = {}
    for header in sorted(gen.glob("*.h")):
        if header.name == "kanechain_kernel.h":
            continue
        for name in SPECIAL_RE.findall(header.read_text()):
            m = SPECIAL_NAME.match(name)
            if m and (gen / f"kc_{name}.c").exists():
                family, n, variant = m.group(1), int(m.group(2)), m.group(3)
                impl = "kanechain-c-" + (family or "special").replace("_", "-")
                out[name] = (n, impl + (f"-{variant.replace('_', '-')}" if variant else ""),
                             header.name)
    return out


def special_table(names) -> str:
    rows = "".join(f'    {{"{k}", kc_{k}_workspace_doubles, kc_{k}_accelerations}},\n' for k in names)
    includes = "".join(f'#include "{h}"\n' for h in sorted({names[k][2] for k in names}))
    return ("/* written by benchmarks/bench_kernels.py: the specialized kernels by name */\n"
            + includes +
            "typedef int (*kc_accelerations_fn)(const kc_model *, double *, const double *, const double *,\n"
            "    const double *, const double *, const double *, const double *, double *, double *, double *);\n"
            "typedef struct kc_special_entry { const char *name; size_t (*workspace_doubles)(const kc_model *);\n"
            "    kc_accelerations_fn accelerations; } kc_special_entry;\n"
            f"const kc_special_entry kc_special_table[] = {{\n{rows}    {{0, 0, 0}}\n}};\n")


def build_kernel(specials, extra_flags=(), name="kc_kernel_bench") -> Path:
    """The C timing program with the general kernel and every specialized one."""
    gen = ROOT / "generated"
    BUILD.mkdir(parents=True, exist_ok=True)
    srcs = [CPP / "kc_kernel_bench.c", gen / "kanechain_kernel.c"]
    defines = []
    if specials:
        table = BUILD / "kc_special_table.c"
        text = special_table(specials)
        if not table.exists() or table.read_text() != text:
            table.write_text(text)
        srcs += [table, *(gen / f"kc_{k}.c" for k in specials)]
        defines = ["-DKC_WITH_SPECIALS"]
    out = BUILD / name
    cmd = [*compiler(), *C_FLAGS, *extra_flags, *defines, f"-I{gen}", f"-I{CPP}", *map(str, srcs), "-o",
           str(out), "-lm"]
    headers = [gen / "kanechain_kernel.h", gen / "kanechain_kernel_body.h", gen / "kanechain_jacobian_body.h",
               CPP / "timing.h"]
    headers += sorted({gen / h for _, _, h in specials.values()})
    return _build(out, cmd, [*srcs, *headers])


# -------------------------------------------------------------------- inputs

def kc_input_text(model: Model, st: dict) -> str:
    """kc_model arrays and one state for kc_kernel_bench.c (its key list)."""
    bodies = [b for ch in model.chains for b in ch.bodies]
    hub = model.hub
    rows = {
        "n_chains": [len(model.chains)],
        "chain_offset": list(model.offsets),
        "hub_mass": [hub.mass],
        "hub_I_Bc_B": np.ravel(hub.I_Bc_B),
        "hub_r_BcB_B": hub.r_BcB_B,
        "mass": [b.mass for b in bodies],
        "I_Sc_S": np.ravel([b.I_Sc_S for b in bodies]),
        "r_ScS_S": np.ravel([b.r_ScS_S for b in bodies]),
        "r_SP_P": np.ravel([b.r_SP_P for b in bodies]),
        "s_hat_S": np.ravel([b.s_hat_S for b in bodies]),
        "dcm_S0P": np.ravel([b.dcm_S0P for b in bodies]),
        "omega": st["omega_BN_B"],
        "theta": st["theta"],
        "theta_dot": st["theta_dot"],
        "F_B_L_B": np.concatenate([st["F_B"], st["L_B"]]),
        "u": st["u"],
    }
    return "".join(k + "".join(f" {float(x)!r}" for x in v) + "\n" for k, v in rows.items())


def run_timer(cmd: list) -> dict:
    """Run a timing program; its output is 'key numbers...' lines."""
    out = subprocess.run([str(c) for c in cmd], check=True, capture_output=True, text=True).stdout
    res = {}
    for line in out.splitlines():
        key, *vals = line.split()
        res[key] = np.array([float(v) for v in vals])
    return res


# ------------------------------------------------------------ python timing

def run_python_peer(peer: str, n: int, args) -> dict:
    """benchmarks/python_timing.py in a fresh interpreter: impl -> (timing, accelerations)."""
    cmd = [sys.executable, "-m", "benchmarks.python_timing", peer, str(n), str(args.samples),
           str(args.min_sample_us * 1e3)]
    if peer == "reference":
        cmd.append(str(args.numpy_budget_s))
    out = json.loads(subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout)
    return {impl: (r, tuple(np.array(a) for a in r.pop("acc"))) for impl, r in out.items()}


# ----------------------------------------------------------------- agreement

def rel_diff(a, b) -> float:
    """Worst of the three outputs' max |a - b| / max |b|."""
    worst = 0.0
    for x, y in zip(a, b):
        x, y = np.asarray(x, float), np.asarray(y, float)
        worst = max(worst, float(np.max(np.abs(x - y)) / max(float(np.max(np.abs(y))), 1e-300)))
    return worst


# ---------------------------------------------------------------------- main

def setup_info() -> dict:
    import pinocchio
    cc = compiler()
    version = subprocess.run([*cc, "--version"], capture_output=True, text=True).stdout.splitlines()
    return {"compiler": version[0] if version else " ".join(cc), "flags": " ".join(C_FLAGS),
            "pinocchio": pinocchio.__version__, "python": sys.version.split()[0],
            "numpy": np.__version__, "timing": "each implementation in a process of its own"}


PIN_VARIANTS = [(lib, convention, forces) for lib in ("pin", "pin_wheel") for convention in ("local", "world")
                for forces in ("fext", "tau")]


def pin_impl(lib: str, convention: str, forces: str) -> str:
    return ("pinocchio-aba" + ("-wheel" if lib == "pin_wheel" else "") + ("-world" if convention == "world" else "")
            + ("-tau" if forces == "tau" else ""))


def _scalar(t: dict, key: str) -> float:
    return float(np.ravel(t[key])[0])


def combine_rounds(rounds: list[dict]) -> dict:
    """impl -> (row figures, accelerations) from the rounds' timings (each round: impl ->
    (timing, accelerations)).  ns_per_eval and the quartiles are medians over the rounds of
    each round's figures; ratio_to_fastest_pinocchio is the median over rounds of the ratio to
    that round's fastest Pinocchio variant, so the two sides of a ratio are timed seconds
    apart; ratio_range is the rounds' smallest and largest ratio.  The accelerations are
    those of the last round an impl ran in."""
    fastest = [min(_scalar(t, "median_ns") for impl, (t, _) in timed.items() if impl.startswith("pinocchio-aba"))
               for timed in rounds]
    out = {}
    for impl in dict.fromkeys(i for timed in rounds for i in timed):
        ran = [(timed[impl][0], f) for timed, f in zip(rounds, fastest) if impl in timed]
        per = [t for t, _ in ran]
        ratios = [_scalar(t, "median_ns") / f for t, f in ran]
        row = dict(ns_per_eval=float(np.median([_scalar(t, "median_ns") for t in per])),
                   q1_ns=float(np.median([_scalar(t, "q1_ns") for t in per])),
                   q3_ns=float(np.median([_scalar(t, "q3_ns") for t in per])),
                   samples=int(sum(_scalar(t, "samples") for t in per)), rounds=len(per),
                   round_ns=[_scalar(t, "median_ns") for t in per],
                   ratio_to_fastest_pinocchio=float(np.median(ratios)),
                   ratio_range=[min(ratios), max(ratios)])
        if "python_loop_floor_ns" in per[0]:
            row["python_loop_floor_ns"] = float(np.median([t["python_loop_floor_ns"] for t in per]))
        out[impl] = (row, next(timed[impl][1] for timed in reversed(rounds) if impl in timed))
    return out


def bench_size(n: int, exes: dict, args) -> list[dict]:
    from tests.support.pinocchio_model import dump_text, kanechain_accelerations, pinocchio_inputs, to_pinocchio

    model, st = chain_model(n), chain_state(n)
    pm = to_pinocchio(model)
    inputs = pinocchio_inputs(pm, st["omega_BN_B"], st["theta"], st["theta_dot"], st["u"],
                              st["F_B"], st["L_B"])
    BUILD.mkdir(parents=True, exist_ok=True)
    pin_file, kc_file = BUILD / f"pinocchio_n{n}.txt", BUILD / f"kanechain_n{n}.txt"
    pin_file.write_text(dump_text(pm, inputs))
    kc_file.write_text(kc_input_text(model, st))
    min_ns = args.min_sample_us * 1e3

    # every timing program and Python peer once per round, the rounds one after another: a slow
    # spell of the shared machine (seconds long, up to 40% here) then falls into one round of
    # every implementation instead of into all the samples of one
    timers = {}  # impl -> (command, its accelerations from the program's output)
    for lib, convention, forces in PIN_VARIANTS:
        timers[pin_impl(lib, convention, forces)] = (
            [exes[lib], pin_file, args.samples, min_ns, convention, forces],
            lambda r: kanechain_accelerations(r["ddq"], inputs.v))
    kernels = [("kc", "kanechain-c-recursive", "0"), ("kc", "kanechain-c-dense", "1")]
    kernels += [("kc", impl, name) for name, (size, impl, _) in exes.get("specials", {}).items() if size == n]
    if "kc_no_avx512" in exes:
        kernels.append(("kc_no_avx512", "kanechain-c-recursive-no-avx512", "0"))
    for exe, impl, solver in kernels:
        if exe in exes:
            timers[impl] = ([exes[exe], kc_file, solver, args.samples, min_ns],
                            lambda r: (r["rddot"], r["omegadot"], r["theta_ddot"]))
    rounds = []  # per round: impl -> (timing dict, accelerations)
    for k in range(args.rounds):
        timed = {impl: (r, acc(r)) for impl, (cmd, acc) in timers.items() for r in [run_timer(cmd)]}
        # the NumPy reference takes up to seconds a call: timed in the first round only
        peers = ["kanechain", "pinocchio"] + (["reference"] if n <= args.numpy_max_n and k == 0 else [])
        for peer in peers:
            timed.update(run_python_peer(peer, n, args))
        rounds.append(timed)

    base_acc = rounds[-1]["pinocchio-aba"][1]
    rows, bad = [], []
    for impl, (t, acc) in combine_rounds(rounds).items():
        diff = rel_diff(acc, base_acc)
        if diff > AGREE_TOL:
            bad.append(f"{impl}: {diff:.2e}")
        rows.append(dict(benchmark=BENCHMARK, impl=impl, n=n, rel_diff_vs_pinocchio_aba=diff, **t))
        lo, hi = t["ratio_range"]
        print(f"N = {n:2d}  {impl:32s} {t['ns_per_eval']:12.1f} ns  {t['ratio_to_fastest_pinocchio']:6.2f}x "
              f"(rounds {lo:.2f}-{hi:.2f})  diff {diff:.1e}", flush=True)
    if bad:
        raise RuntimeError(f"N = {n}: accelerations disagree with Pinocchio beyond {AGREE_TOL:g}: "
                           + "; ".join(bad))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="kanechain kernels against Pinocchio's aba")
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--samples", type=int, default=101, help="samples per timing of one round (median)")
    ap.add_argument("--rounds", type=int, default=5,
                    help="interleaved rounds, every implementation timed once in each (median over rounds)")
    ap.add_argument("--min-sample-us", type=float, default=500.0, help="minimum length of one sample")
    ap.add_argument("--numpy-max-n", type=int, default=64)
    ap.add_argument("--numpy-budget-s", type=float, default=10.0, help="time for the reference per N")
    ap.add_argument("--quick", action="store_true", help="few short samples; results.json untouched")
    ap.add_argument("--no-write", action="store_true", help="do not touch results.json")
    ap.add_argument("--results", type=Path, default=RESULTS, help="results file to merge into")
    args = ap.parse_args(argv)
    if args.quick:
        args.samples, args.min_sample_us, args.numpy_max_n, args.numpy_budget_s = 5, 50.0, 16, 0.5
        args.rounds = 2

    exes = {"pin": build_pinocchio(wheel_lib=False), "pin_wheel": build_pinocchio(wheel_lib=True)}
    exes["specials"] = special_kernels()
    exes["kc"] = build_kernel(exes["specials"])
    if "avx512f" in cpu_flags().split():
        exes["kc_no_avx512"] = build_kernel({}, ["-mno-avx512f"], "kc_kernel_bench_no_avx512")

    rows = []
    for n in args.sizes:
        rows += bench_size(n, exes, args)
    if save_rows(rows, not_written_because(args), args.results, kernel_bench_setup=setup_info()):
        from .report import main as report
        report(["--results", str(args.results), "--out", str(args.results.with_suffix(".md"))])
    return 0


if __name__ == "__main__":
    sys.exit(main())
