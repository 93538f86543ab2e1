"""The benchmark's results file: several scripts merge rows into one
results.json in one `make bench` run, and results.md is rendered from it.
No timing here (speed is measured by `make bench`, not by tests).

The benchmarks are run as modules from the repository root, never imported
into the test process: ``merge_rows`` runs ``benchmarks.results_io`` in a
child Python, ``render`` runs ``python -m benchmarks.report``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def merge_rows(rows, path, **extra):
    code = ("import json, sys; from pathlib import Path; from benchmarks.results_io import merge_rows; "
            "a = json.loads(sys.argv[1]); merge_rows(a['rows'], Path(a['path']), **a['extra'])")
    args = json.dumps(dict(rows=rows, path=str(path), extra=extra))
    subprocess.run([sys.executable, "-c", code, args], cwd=ROOT, check=True)


def render(path) -> str:
    out = Path(path).with_suffix(".md")
    subprocess.run([sys.executable, "-m", "benchmarks.report", "--results", str(path), "--out", str(out)],
                   cwd=ROOT, check=True, capture_output=True)
    return out.read_text()


def kernel_row(impl, n, ns, diff=1e-15):
    return dict(benchmark="kernel-eval", impl=impl, n=n, ns_per_eval=ns,
                rel_diff_vs_pinocchio_aba=diff)


def this_cpu(data):
    entries = [m for m in data["machines"] if not m.get("label")]
    assert len(entries) == 1
    return entries[0]


def test_merge_replaces_own_rows_and_keeps_others(tmp_path):
    path = tmp_path / "results.json"
    basilisk = dict(benchmark="rk4-step", impl="basilisk-run", n=4, ns_per_step=123.0)
    merge_rows([basilisk], path)
    merge_rows([kernel_row("pinocchio-aba", 1, 600.0), kernel_row("kanechain-c-recursive", 1, 200.0)], path)
    merge_rows([kernel_row("kanechain-c-recursive", 1, 180.0)], path, kernel_bench_setup={"flags": "-O3"})
    m = this_cpu(json.loads(path.read_text()))
    assert m["cpu"] and "cpu_flags" in m
    assert m["kernel_bench_setup"] == {"flags": "-O3"}
    rows = {(r["benchmark"], r["impl"], r["n"]): r for r in m["rows"]}
    assert len(m["rows"]) == 3
    assert rows[("rk4-step", "basilisk-run", 4)] == basilisk
    assert rows[("kernel-eval", "kanechain-c-recursive", 1)]["ns_per_eval"] == 180.0
    assert rows[("kernel-eval", "pinocchio-aba", 1)]["ns_per_eval"] == 600.0


def test_other_cpus_figures_are_kept_side_by_side(tmp_path):
    """An entry of another CPU (or labelled earlier figures of this one) is never merged into,
    and the report shows both."""
    path = tmp_path / "results.json"
    old = dict(cpu="Some Other CPU", label="previous figures", note="taken the old way", cpu_flags="sse2",
               rows=[kernel_row("pinocchio-aba", 1, 900.0), kernel_row("kanechain-c-recursive", 1, 450.0)])
    path.write_text(json.dumps({"machines": [old]}))
    merge_rows([kernel_row("pinocchio-aba", 1, 600.0), kernel_row("pinocchio-aba-world-tau", 1, 500.0),
                kernel_row("kanechain-c-recursive", 1, 150.0)], path)
    data = json.loads(path.read_text())
    assert len(data["machines"]) == 2 and old in data["machines"]
    md = render(path)
    assert "## Some Other CPU (previous figures)" in md and "taken the old way" in md
    assert "| 1 | 0.30x | 0.50x |" in md      # this CPU's against its fastest variant, then the old


def test_report_ratios_and_targets(tmp_path):
    path = tmp_path / "results.json"
    merge_rows([kernel_row("pinocchio-aba", 1, 600.0), kernel_row("pinocchio-aba-world", 1, 500.0),
                kernel_row("kanechain-c-recursive", 1, 150.0),
                kernel_row("kanechain-c-dense", 1, 350.0, diff=3e-12),
                kernel_row("pinocchio-aba", 64, 20000.0), kernel_row("kanechain-c-recursive", 64, 12000.0),
                dict(benchmark="rk4-step", impl="basilisk-run", n=4, ns_per_step=5e4)], path)
    md = render(path)
    assert "| 1 | `pinocchio-aba-world` 500 ns | 150 ns (0.30x) | 350 ns (0.70x) | 3.0e-12 |" in md
    assert "| 64 | `pinocchio-aba` 20.0 us | 12.0 us (0.60x) |  | 1.0e-15 |" in md
    assert "recursive: worst ratio 0.60x (misses <= 0.35x)" in md
    assert "dense, N <= 16: worst ratio 0.70x (misses <= 0.6x)" in md
    assert "### rk4-step" in md and "basilisk-run" in md
