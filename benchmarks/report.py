"""benchmarks/results.md from benchmarks/results.json: every CPU's figures,
side by side, then each CPU's in full.

    python -m benchmarks.report
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

from .results_io import HERE, RESULTS, load

MD = HERE / "results.md"
PINOCCHIO = "pinocchio-aba"       # every C++ aba variant's impl starts with this
# column order of the kernel table; impls not listed follow in name order
KERNEL_ORDER = ["kanechain-c-recursive", "kanechain-c-dense", "kanechain-c-special-recursive",
                "kanechain-c-special-dense", "kanechain-c-sympy", "kanechain-c-recursive-no-avx512",
                "kanechain-python-recursive", "kanechain-python-dense", "kanechain-python-evaluate",
                "pinocchio-python", "numpy-reference"]
# the CPU flags that decide which vector code the compiler may emit
SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl", "avx512_fp16", "amx_tile")
TARGETS = """\
Targets, against the fastest Pinocchio variant of the same N and run: the
default recursive kernel <= 0.35x at every N (issue 9; issue 3 asked <= 0.5x
of `pinocchio-aba`); dense kernel <= 0.6x for N <= 16 and <= 1.5x at N = 64;
Python call overhead <= 300 ns at N = 1."""


def _ns(x: float) -> str:
    if x >= 1e6:
        return f"{x / 1e6:.2f} ms"
    if x >= 1e4:
        return f"{x / 1e3:.1f} us"
    return f"{x:.0f} ns"


def _title(m: dict) -> str:
    return m["cpu"] + (f" ({m['label']})" if m.get("label") else "")


def by_n(rows: list[dict]) -> dict:
    out = defaultdict(dict)
    for r in rows:
        out[r["n"]][r["impl"]] = r
    return out


def fastest_pinocchio(row: dict) -> tuple[str, float] | None:
    """The quickest of the C++ ``pinocchio-aba*`` variants timed at one N (frame convention,
    external force or joint torque, header-only or the wheel's library)."""
    pins = {i: r["ns_per_eval"] for i, r in row.items() if i.startswith(PINOCCHIO)}
    if not pins:
        return None
    best = min(pins, key=pins.get)
    return best, pins[best]


def kernel_section(rows: list[dict]) -> list[str]:
    by = by_n(rows)
    impls = {r["impl"] for r in rows if not r["impl"].startswith(PINOCCHIO)}
    cols = [i for i in KERNEL_ORDER if i in impls] + sorted(impls - set(KERNEL_ORDER))
    out = ["### Kernel: one full state-derivative evaluation", "",
           "One chain of N flexible-panel subpanels on the paper's hub "
           "(`tests/support/kernel_chain.py`), random state; median ns per evaluation, and in "
           "parentheses the ratio to the fastest Pinocchio C++ `aba` variant of the same N "
           "(next table), the median over interleaved rounds of each round's ratio. "
           "`benchmarks/bench_kernels.py` describes each implementation.", "",
           "| N | fastest Pinocchio | " + " | ".join(cols) + " | max rel. diff vs Pinocchio |",
           "|---:|---|" + "---:|" * (len(cols) + 1)]
    for n in sorted(by):
        best = fastest_pinocchio(by[n])
        if best is None:
            continue
        cells = [f"`{best[0]}` {_ns(best[1])}"]
        for c in cols:
            r = by[n].get(c)
            cells.append("" if r is None else f"{_ns(r['ns_per_eval'])} ({row_ratio(r, best[1]):.2f}x)")
        worst = max(r.get("rel_diff_vs_pinocchio_aba", 0.0) for r in by[n].values())
        out.append(f"| {n} | " + " | ".join(cells) + f" | {worst:.1e} |")
    pins = sorted({r["impl"] for r in rows if r["impl"].startswith(PINOCCHIO)})
    out += ["", "Pinocchio's `aba` variants, each timed in its own process:", "",
            "| N | " + " | ".join(pins) + " |", "|---:|" + "---:|" * len(pins)]
    for n in sorted(by):
        cells = [_ns(by[n][p]["ns_per_eval"]) if p in by[n] else "" for p in pins]
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    out += ["", TARGETS, ""]
    out += target_lines(by)
    return out


def row_ratio(r: dict, fastest_ns: float) -> float:
    """The ratio bench_kernels measured (the median of each round's ratio to that round's
    fastest Pinocchio), else, for rows from before it did, the ratio of the figures."""
    return r.get("ratio_to_fastest_pinocchio", r["ns_per_eval"] / fastest_ns)


def ratio_to_fastest(row: dict, impl: str) -> float | None:
    best = fastest_pinocchio(row)
    r = row.get(impl)
    return None if best is None or r is None else row_ratio(r, best[1])


def target_lines(by) -> list[str]:
    lines = []
    ns = sorted(by)
    rec = [x for x in (ratio_to_fastest(by[n], "kanechain-c-recursive") for n in ns) if x is not None]
    if rec:
        lines.append(f"- recursive: worst ratio {max(rec):.2f}x "
                     f"({'meets' if max(rec) <= 0.35 else 'misses'} <= 0.35x)")
    small = [x for n in ns if n <= 16 for x in [ratio_to_fastest(by[n], "kanechain-c-dense")] if x is not None]
    big = [x for n in ns if n == 64 for x in [ratio_to_fastest(by[n], "kanechain-c-dense")] if x is not None]
    if small:
        lines.append(f"- dense, N <= 16: worst ratio {max(small):.2f}x "
                     f"({'meets' if max(small) <= 0.6 else 'misses'} <= 0.6x)")
    if big:
        lines.append(f"- dense, N = 64: {big[0]:.2f}x ({'meets' if big[0] <= 1.5 else 'misses'} <= 1.5x)")
    for py, c in (("kanechain-python-recursive", "kanechain-c-recursive"),
                  ("kanechain-python-evaluate", "kanechain-c-recursive"),
                  ("pinocchio-python", PINOCCHIO)):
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
    out = [f"### {bench}", "", "| impl | n | " + " | ".join(keys) + " |",
           "|---|---:|" + "---:|" * len(keys)]
    for r in sorted(rows, key=lambda r: (r.get("n", 0), r["impl"])):
        cells = []
        for k in keys:
            v = r.get(k, "")
            cells.append(f"{v:.4g}" if isinstance(v, float) else str(v))
        out.append(f"| {r['impl']} | {r.get('n', '')} | " + " | ".join(cells) + " |")
    return out + [""]


def side_by_side(machines: list[dict]) -> list[str]:
    """Per N, the recursive and dense kernels against each CPU's fastest Pinocchio, and the
    speed-ups over Basilisk."""
    if not machines:
        return []
    heads = [_title(m) for m in machines]
    kernel = [by_n([r for r in m["rows"] if r.get("benchmark") == "kernel-eval"]) for m in machines]
    out = ["## Side by side", "",
           "Kernel time over the fastest Pinocchio `aba` variant of the same CPU and run "
           "(recursive / dense):", "",
           "| N | " + " | ".join(heads) + " |", "|---:|" + "---:|" * len(heads)]
    for n in sorted({n for k in kernel for n in k}):
        cells = []
        for k in kernel:
            rec, den = (ratio_to_fastest(k.get(n, {}), i) for i in ("kanechain-c-recursive", "kanechain-c-dense"))
            cells.append("" if rec is None else f"{rec:.2f}x" + ("" if den is None else f" / {den:.2f}x"))
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    speed = []
    for bench, what in (("rk4-step", "RK4 step"), ("whole-process", "whole process")):
        for m in machines:
            for r in m["rows"]:
                if r.get("benchmark") == bench and "speedup_vs_basilisk" in r:
                    speed.append((what, r["n"], _title(m), r["speedup_vs_basilisk"]))
    if speed:
        keys = sorted({(w, n) for w, n, _, _ in speed}, key=lambda k: (k[0] != "RK4 step", k[1]))
        got = {(w, n, h): x for w, n, h, x in speed}
        out += ["", "kanechain's speed-up over Basilisk (same model, same integrator and step):", "",
                "| figure | n | " + " | ".join(heads) + " |", "|---|---:|" + "---:|" * len(heads)]
        for w, n in keys:
            cells = [f"{got[(w, n, h)]:.1f}x" if (w, n, h) in got else "" for h in heads]
            out.append(f"| {w} | {n} | " + " | ".join(cells) + " |")
    return out + [""]


def machine_section(m: dict) -> list[str]:
    out = [f"## {_title(m)}", ""]
    if m.get("note"):
        out += [m["note"], ""]
    flags = set(m.get("cpu_flags", "").split())
    if flags:
        out += ["CPU vector features: " + (" ".join(f for f in SIMD_FLAGS if f in flags) or "none of "
                                           + ", ".join(SIMD_FLAGS)) + " (all flags in results.json)", ""]
    setup = m.get("kernel_bench_setup")
    if setup:
        out += ["Kernel benchmark set-up: " + ", ".join(f"{k} {v}" for k, v in setup.items()), ""]
    groups = defaultdict(list)
    for r in m["rows"]:
        groups[r.get("benchmark", "")].append(r)
    if "kernel-eval" in groups:
        out += kernel_section(groups.pop("kernel-eval"))
        out.append("")
    for bench in sorted(groups):
        out += generic_section(bench or "(unnamed)", groups[bench])
        if bench == "mc":
            out += mc_lines(groups[bench], m.get("mc_check", {}).get("ceiling"))
    return out


def mc_lines(rows: list[dict], ceiling: dict | None) -> list[str]:
    """Issue 11's targets: 40x Basilisk's runs/s at equal workers, 2 workers
    1.8x of 1, a run's cost at most 5 ms beyond its integration; beside them
    what 2 plain runs at once gain on this machine."""
    by = {(r["impl"], r.get("workers")): r["runs_per_s"] for r in rows}
    lines = ["Targets (issue 11): at least 40x Basilisk's runs/s at equal workers; 2 workers at "
             "least 1.8x the runs/s of 1; a run at most 5 ms beyond its integration.", ""]
    for w in sorted({w for i, w in by if i == "kanechain-mc"}):
        if ("basilisk-mc", w) in by:
            x = by["kanechain-mc", w] / by["basilisk-mc", w]
            lines.append(f"- {w} worker{'s' if w != 1 else ''}: {x:.1f}x Basilisk "
                         f"({'meets' if x >= 40 else 'misses'} 40x)")
    if ("kanechain-mc", 1) in by and ("kanechain-mc", 2) in by:
        x = by["kanechain-mc", 2] / by["kanechain-mc", 1]
        lines.append(f"- 2 workers / 1 worker: {x:.2f}x ({'meets' if x >= 1.8 else 'misses'} 1.8x)")
    for r in rows:
        if r["impl"] == "kanechain-mc" and r.get("overhead_ms_per_run") is not None:
            x = r["overhead_ms_per_run"]
            lines.append(f"- a run's cost beyond its integration ({r['integration_s'] * 1e3:.1f} ms): "
                         f"{x:.2f} ms, of which the chunk's writes {r['writes_ms_per_run']:.2f} ms "
                         f"({'meets' if x <= 5 else 'misses'} 5 ms)")
    plain = {r["workers"]: r for r in rows if r["impl"] == "plain-run"}
    if 1 in plain and 2 in plain:
        x = plain[2]["runs_per_s"] / plain[1]["runs_per_s"]
        where = "" if not ceiling else ("; the CPUs' thread siblings as the guest sees them: "
                                        + ", ".join(f"{k}: {v}" for k, v in ceiling["thread_siblings"].items()))
        lines.append(f"- the machine's ceiling (`benchmarks/concurrency.py`): two plain runs of the panel "
                     f"at once give {x:.2f}x the runs/s of one alone; median run "
                     f"{plain[1]['run_s'] * 1e3:.1f} ms alone, {plain[2]['run_s'] * 1e3:.1f} ms two at once, "
                     f"fastest {plain[1]['min_run_s'] * 1e3:.1f} / {plain[2]['min_run_s'] * 1e3:.1f} ms{where}")
        other, load = plain[1].get("other_load"), plain[1].get("load_average")
        if other is not None:
            lines.append(f"- other jobs kept {other:.2f} CPUs busy meanwhile (the machine's busy time "
                         "less the measurement's own)" + (
                             ": the medians and the ratio show that load, not the CPUs; the figure "
                             "that decides is one taken on a quiet machine" if other > 0.2 else ""))
        elif load is not None and load > 0.5:  # figures taken before other_load was measured
            lines.append(f"- measured at a 1-minute load average of {load:.1f}, which counts the "
                         "benchmark's own processes too")
    return lines + [""]


def render(results: Path = RESULTS) -> str:
    data = load(results)
    out = ["# kanechain benchmarks", "",
           "Written by `make bench` from `benchmarks/results.json`, one section per CPU; all "
           "figures of one benchmark on one CPU come from the same run, each implementation "
           "timed in its own process.", ""]
    out += side_by_side(data["machines"])
    for m in data["machines"]:
        out += machine_section(m)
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
