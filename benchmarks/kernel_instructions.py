"""Instructions per kernel evaluation, counted by valgrind's callgrind: the repeatable
before/after figure for kernel work on a loaded machine (wall-clock timings are not).

    python -m benchmarks.kernel_instructions                    # recursive, N = 1, 2, ..., 64
    python -m benchmarks.kernel_instructions --solver 1 --sizes 64
    python -m benchmarks.kernel_instructions --solver jacobian      # kc_jacobian

The C timing program of benchmarks/bench_kernels.py (benchmarks/cpp/kc_kernel_bench.c, the
general kernel, the benchmark's chain and state) is built with C_FLAGS but ``-march=x86-64-v3``
for ``-march=native`` (AVX2 and FMA: valgrind cannot run AVX-512 code, so this counts the
code of an AVX2 machine, not what ``make bench`` times on an AVX-512 one), and run under
callgrind with one timed call after its warm-up; the count is the inclusive instructions of
every ``kc_accelerations`` call (``kc_jacobian`` for ``--solver jacobian``) divided by their
number.  Same inputs every call: the count
is exact and repeatable.  The kernel is compiled to assembly and each register-to-register
``vmovq`` assembled in its other encoding (``{load}``, F3 0F 7E): valgrind 3.19 has no
decoder for the 66 0F D6 one the assembler picks; same instruction, same count.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from kanechain.templates.build import C_FLAGS, compiler

from tests.support.kernel_chain import SIZES, chain_model, chain_state
from .bench_kernels import BUILD, CPP, ROOT, kc_input_text

# kc_time (benchmarks/cpp/timing.h) with SAMPLES = 1 and MIN_SAMPLE_NS = 0: 100 warm-up calls,
# one calibration call, one timed sample of one call; then kc_kernel_bench.c's own call
CALLS = 100 + 1 + 1 + 1
# -march=native expands into -mavx512f and the rest, which a later -march would not undo
FLAGS = [f if f != "-march=native" else "-march=x86-64-v3" for f in C_FLAGS]
VMOVQ_RR = re.compile(r"^(\s*)vmovq(\s+%xmm\d+,\s*%xmm\d+)$", re.M)


def build() -> Path:
    gen, out = ROOT / "generated", BUILD / "kc_kernel_bench_x86_64_v3"
    BUILD.mkdir(parents=True, exist_ok=True)
    asm, obj = BUILD / "kanechain_kernel_x86_64_v3.s", BUILD / "kanechain_kernel_x86_64_v3.o"
    cc = [*compiler(), *FLAGS, f"-I{gen}"]
    subprocess.run([*cc, "-S", str(gen / "kanechain_kernel.c"), "-o", str(asm)], check=True)
    asm.write_text(VMOVQ_RR.sub(r"\1{load} vmovq\2", asm.read_text()))
    subprocess.run([*cc, "-c", str(asm), "-o", str(obj)], check=True)
    subprocess.run([*cc, f"-I{CPP}", str(CPP / "kc_kernel_bench.c"), str(obj), "-o", str(out), "-lm"], check=True)
    return out


def instructions(exe: Path, model_file: Path, solver: str) -> float:
    function = "kc_jacobian" if solver == "jacobian" else "kc_accelerations"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        f"--toggle-collect={function}", str(exe), str(model_file), solver, "1", "0"],
                       check=True, capture_output=True)
        total = re.search(r"^summary: (\d+)", out.read_text(), re.M)
    return int(total.group(1)) / CALLS


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="callgrind instructions per kc_accelerations (or kc_jacobian) call")
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--solver", default="0", choices=("0", "1", "jacobian"),
                    help="0 recursive (default), 1 dense, jacobian: kc_jacobian (recursive)")
    args = ap.parse_args(argv)
    exe = build()
    for n in args.sizes:
        model_file = BUILD / f"kanechain_n{n}.txt"
        model_file.write_text(kc_input_text(chain_model(n), chain_state(n)))
        ins = instructions(exe, model_file, args.solver)
        print(f"N = {n:2d}  {ins:10.0f} instructions per call  {ins / n:7.0f} per body", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
