"""benchmarks/results.md from benchmarks/results.json (every benchmark's rows).

    python -m benchmarks.report
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

from .results_io import HERE, RESULTS, load

MD = HERE / "results.md"
BASELINE = "pinocchio-aba"
# column order of the kernel table; impls not listed follow in name order
KERNEL_ORDER = ["kanechain-c-recursive", "kanechain-c-dense", "kanechain-c-special-recursive",
                "kanechain-c-special-dense", "kanechain-c-sympy", "pinocchio-aba-world",
                "pinocchio-aba-wheel", "pinocchio-aba-wheel-world",
                "kanechain-python-recursive", "kanechain-python-dense", "kanechain-python-evaluate",
                "pinocchio-python",
                "numpy-reference"]
TARGETS = """\
Targets of issue 3 (C-level timing, ratio to `pinocchio-aba` in the same run):
recursive kernel <= 0.5x at every N (moonshot 0.3x); dense kernel <= 0.6x for
N <= 16 and <= 1.5x at N = 64; Python call overhead <= 300 ns at N = 1."""


def _ns(x: float) -> str:
    if x >= 1e6:
        return f"{x / 1e6:.2f} ms"
    if x >= 1e4:
        return f"{x / 1e3:.1f} us"
    return f"{x:.0f} ns"


def kernel_section(rows: list[dict]) -> list[str]:
    by = defaultdict(dict)
    for r in rows:
        by[r["n"]][r["impl"]] = r
    impls = {r["impl"] for r in rows} - {BASELINE}
    cols = [i for i in KERNEL_ORDER if i in impls] + sorted(impls - set(KERNEL_ORDER))
    out = ["## Kernel: one full state-derivative evaluation", "",
           "One chain of N flexible-panel subpanels on the paper's hub "
           "(`tests/support/kernel_chain.py`), random state; median ns per evaluation, "
           f"and in parentheses the ratio to `{BASELINE}` (Pinocchio's C++ `aba`, "
           "header-only, -O3 -march=native) of the same run. "
           "`benchmarks/bench_kernels.py` describes each implementation.", "",
           "| N | " + " | ".join([BASELINE, *cols]) + " | max rel. diff vs Pinocchio |",
           "|---:|" + "---:|" * (len(cols) + 2)]
    for n in sorted(by):
        row = by[n]
        if BASELINE not in row:
            continue
        cells = [_ns(row[BASELINE]["ns_per_eval"])]
        for c in cols:
            r = row.get(c)
            cells.append("" if r is None else
                         f"{_ns(r['ns_per_eval'])} ({r['ns_per_eval'] / row[BASELINE]['ns_per_eval']:.2f}x)")
        worst = max(r.get("rel_diff_vs_pinocchio_aba", 0.0) for r in row.values())
        out.append(f"| {n} | " + " | ".join(cells) + f" | {worst:.1e} |")
    c_cols = [c for c in cols if c.startswith("kanechain-c-")]  # the C-loop timings
    out += ["", "Against the fastest Pinocchio variant of each N (whichever of the "
            "`pinocchio-aba*` rows is quickest):", "",
            "| N | fastest Pinocchio | " + " | ".join(c_cols) + " |",
            "|---:|---|" + "---:|" * len(c_cols)]
    for n in sorted(by):
        pins = {i: r for i, r in by[n].items() if i.startswith("pinocchio-aba")}
        if not pins:
            continue
        best = min(pins, key=lambda i: pins[i]["ns_per_eval"])
        best_ns = pins[best]["ns_per_eval"]
        cells = [f"`{best}` {_ns(best_ns)}"]
        for c in c_cols:
            r = by[n].get(c)
            cells.append("" if r is None else f"{r['ns_per_eval'] / best_ns:.2f}x")
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    out += ["", TARGETS, ""]
    out += target_lines(by)
    return out


def target_lines(by) -> list[str]:
    def ratio(n, impl):
        r, b = by[n].get(impl), by[n].get(BASELINE)
        return None if r is None or b is None else r["ns_per_eval"] / b["ns_per_eval"]

    lines = []
    ns = sorted(by)
    rec = [(n, ratio(n, "kanechain-c-recursive")) for n in ns]
    rec = [(n, x) for n, x in rec if x is not None]
    if rec:
        worst = max(x for _, x in rec)
        lines.append(f"- recursive: worst ratio {worst:.2f}x "
                     f"({'meets' if worst <= 0.5 else 'misses'} <= 0.5x)")
    dense = [(n, ratio(n, "kanechain-c-dense")) for n in ns]
    dense = [(n, x) for n, x in dense if x is not None]
    if dense:
        small = [x for n, x in dense if n <= 16]
        big = [x for n, x in dense if n == 64]
        if small:
            lines.append(f"- dense, N <= 16: worst ratio {max(small):.2f}x "
                         f"({'meets' if max(small) <= 0.6 else 'misses'} <= 0.6x)")
        if big:
            lines.append(f"- dense, N = 64: {big[0]:.2f}x ({'meets' if big[0] <= 1.5 else 'misses'} <= 1.5x)")
    for py, c in (("kanechain-python-recursive", "kanechain-c-recursive"),
                  ("kanechain-python-evaluate", "kanechain-c-recursive"),
                  ("pinocchio-python", BASELINE)):
        if 1 in by and py in by[1] and c in by[1]:
            over = by[1][py]["ns_per_eval"] - by[1][c]["ns_per_eval"]
            tail = f" ({'meets' if over <= 300 else 'misses'} <= 300 ns)" if py.startswith("kanechain") else ""
            floor = by[1][py].get("python_loop_floor_ns")
            loop = "" if floor is None else (f", of which {floor:.0f} ns is the timing loop's own "
                                             "cost per call (calling the builtin `int()`)")
            lines.append(f"- Python call overhead at N = 1, `{py}` minus `{c}`: {over:.0f} ns{tail}{loop}")
    return lines


def generic_section(bench: str, rows: list[dict]) -> list[str]:
    keys = sorted({k for r in rows for k in r} - {"benchmark", "impl", "n"})
    out = [f"## {bench}", "", "| impl | n | " + " | ".join(keys) + " |",
           "|---|---:|" + "---:|" * len(keys)]
    for r in sorted(rows, key=lambda r: (r.get("n", 0), r["impl"])):
        cells = []
        for k in keys:
            v = r.get(k, "")
            cells.append(f"{v:.4g}" if isinstance(v, float) else str(v))
        out.append(f"| {r['impl']} | {r.get('n', '')} | " + " | ".join(cells) + " |")
    return out + [""]


def render(results: Path = RESULTS) -> str:
    data = load(results)
    groups = defaultdict(list)
    for r in data["rows"]:
        groups[r.get("benchmark", "")].append(r)
    out = ["# kanechain benchmarks", "",
           "Written by `make bench` from `benchmarks/results.json`; all figures of one "
           "benchmark come from the same run.", "", f"CPU: {data.get('cpu', 'unknown')}", ""]
    setup = data.get("kernel_bench_setup")
    if setup:
        out += ["Kernel benchmark set-up: " + ", ".join(f"{k} {v}" for k, v in setup.items()), ""]
    if "kernel-eval" in groups:
        out += kernel_section(groups.pop("kernel-eval"))
        out.append("")
    for bench in sorted(groups):
        out += generic_section(bench or "(unnamed)", groups[bench])
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="results.md from results.json")
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--out", type=Path, default=MD)
    args = ap.parse_args(argv)
    args.out.write_text(render(args.results))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
