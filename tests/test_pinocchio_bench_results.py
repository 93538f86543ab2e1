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


def test_rounds_pair_each_ratio_with_its_own_round(tmp_path):
    """bench_kernels.combine_rounds: a slow spell in one round moves every implementation timed
    in it, so the ratio is the median of each round's own ratio, and the report shows it."""
    code = ("import json; from benchmarks.bench_kernels import combine_rounds; "
            "t = lambda ns: dict(median_ns=ns, q1_ns=ns, q3_ns=ns, samples=3); "
            "rounds = [{'pinocchio-aba': (t(1000.0), 0), 'pinocchio-aba-world': (t(900.0), 0), 'kc': (t(300.0), 1)}, "
            "{'pinocchio-aba': (t(1500.0), 0), 'pinocchio-aba-world': (t(1400.0), 0), 'kc': (t(450.0), 2)}, "
            "{'pinocchio-aba': (t(1000.0), 0), 'pinocchio-aba-world': (t(1100.0), 0), 'kc': (t(310.0), 3)}]; "
            "print(json.dumps({k: v for k, v in combine_rounds(rounds).items()}))")
    out = json.loads(subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True,
                                    text=True).stdout)
    row, acc = out["kc"]
    assert acc == 3 and row["rounds"] == 3 and row["samples"] == 9
    assert row["ns_per_eval"] == 310.0 and row["round_ns"] == [300.0, 450.0, 310.0]
    # rounds' ratios 300/900, 450/1400, 310/1000; the medians' ratio would be 310/1000
    assert abs(row["ratio_to_fastest_pinocchio"] - 450.0 / 1400.0) < 1e-15
    assert abs(row["ratio_range"][0] - 0.31) < 1e-15 and abs(row["ratio_range"][1] - 1 / 3) < 1e-15
    path = tmp_path / "results.json"
    merge_rows([dict(kernel_row("pinocchio-aba", 1, 1000.0), ratio_to_fastest_pinocchio=1.0),
                dict(kernel_row("kanechain-c-recursive", 1, 310.0), ratio_to_fastest_pinocchio=0.31)], path)
    assert "| 1 | `pinocchio-aba` 1000 ns | 310 ns (0.31x) |" in render(path)


def save_rows(rows, path, **flags):
    """benchmarks.results_io.save_rows with the reason a script derives from its flags."""
    code = ("import json, sys, types; from benchmarks.results_io import save_rows, not_written_because; "
            "a = json.loads(sys.argv[1]); "
            "print(save_rows(a['rows'], not_written_because(types.SimpleNamespace(**a['flags'])), a['path']))")
    args = json.dumps(dict(rows=rows, path=str(path), flags=flags))
    return subprocess.run([sys.executable, "-c", code, args], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout.splitlines()


def test_quick_and_no_write_runs_leave_results_alone(tmp_path):
    path = tmp_path / "results.json"
    merge_rows([kernel_row("kanechain-c", 4, 300.0)], path)
    before = path.read_bytes()
    for flags, reason in (({"quick": True}, "quick run"), ({"no_write": True}, "--no-write"),
                          ({"no_save": True}, "--no-write")):
        assert save_rows([kernel_row("kanechain-c", 4, 1.0)], path, **flags) == \
            [f"({reason}: results.json not written)", "False"]
        assert path.read_bytes() == before
    assert save_rows([kernel_row("kanechain-c", 4, 1.0)], path, quick=False) == \
        [f"wrote 1 rows to {path}", "True"]
    rows = this_cpu(json.loads(path.read_text()))["rows"]
    assert [r["ns_per_eval"] for r in rows] == [1.0]
