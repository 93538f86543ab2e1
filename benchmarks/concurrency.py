"""What two worker processes can gain on this machine at all: one plain
compiled run of a scenario (the paper's flexible panel by default) timed in a
process of its own, against two processes running the same thing at the same
moment.  When the two CPUs are hyperthreads of one core (which a virtual
machine may not show: its vCPUs can be SMT siblings on the host whatever
``lscpu`` says), the pair is slower per run, and that factor bounds the
campaign's 2-worker scaling before any campaign code runs.

    python -m benchmarks.concurrency                   # 30 runs a process, 5 rounds
    python -m benchmarks.concurrency --runs 10 --rounds 3
    python -m benchmarks.concurrency --save            # rows into benchmarks/results.json

Alone and pair rounds alternate, so a load that comes and goes hits both
alike; per-run figures are medians over every timed run of a kind.  Prints
one JSON object; ``benchmarks/bench_mc.py`` stores it as rows.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import statistics
import time
from pathlib import Path

from .results_io import load, merge_rows, this_machine

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "flexible_panel.toml"


def topology() -> dict:
    """What the guest is told about its CPUs (a hypervisor may hide SMT)."""
    out = {}
    for cpu in sorted(Path("/sys/devices/system/cpu").glob("cpu[0-9]*")):
        siblings = cpu / "topology" / "thread_siblings_list"
        if siblings.exists():
            out[cpu.name] = siblings.read_text().strip()
    return out


def _runner(path: str, runs: int, barrier, results) -> None:
    """One process: build once, one untimed run, then ``runs`` timed runs
    started together with the other process of the round."""
    from kanechain.scenario.loader import load
    from kanechain.simulation.integrate import run as integrate

    scenario = load(path)
    integrate(scenario)
    barrier.wait()
    wall, cpu, loop = [], [], []
    for _ in range(runs):
        w0, c0 = time.perf_counter(), time.thread_time()
        traj = integrate(scenario)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
        loop.append(traj.wall_time)
    results.put((wall, cpu, loop))


def _round(path: str, procs: int, runs: int, ctx) -> tuple[list, list, list, float]:
    barrier, results = ctx.Barrier(procs + 1), ctx.Queue()
    ps = [ctx.Process(target=_runner, args=(path, runs, barrier, results)) for _ in range(procs)]
    for p in ps:
        p.start()
    barrier.wait()
    start = time.perf_counter()
    got = [results.get() for _ in ps]
    elapsed = time.perf_counter() - start
    for p in ps:
        p.join()
    return ([x for g in got for x in g[0]], [x for g in got for x in g[1]],
            [x for g in got for x in g[2]], procs * runs / elapsed)


def _busy_s() -> float | None:
    """CPU seconds the whole machine has been busy (all CPUs; /proc/stat's
    first line less idle and iowait; steal counts: it is time a host gave to
    others), or None where there is no /proc/stat."""
    try:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return None
    total = sum(fields[:8])  # user .. steal (guest is counted in user)
    return (total - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")


def _own_s() -> float:
    """CPU seconds of this process and its finished children."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def measure(path: Path = SCENARIO, runs: int = 30, rounds: int = 5) -> dict:
    ctx = multiprocessing.get_context("spawn")
    busy0, own0, wall0 = _busy_s(), _own_s(), time.perf_counter()
    kinds = {1: ([], [], [], []), 2: ([], [], [], [])}
    for _ in range(rounds):
        for procs in (1, 2):
            wall, cpu, loop, rate = _round(str(path), procs, runs, ctx)
            for acc, new in zip(kinds[procs], (wall, cpu, loop, [rate])):
                acc.extend(new)
    # what other jobs kept busy meanwhile, in CPUs: the machine's busy time
    # less this measurement's own (a load average would count the benchmark's
    # own processes, and the steps of make bench before it); other jobs slow
    # the pair's wall time, not the fastest run's
    busy1, own1, wall1 = _busy_s(), _own_s(), time.perf_counter()
    other = None if busy0 is None else max(0.0, (busy1 - busy0) - (own1 - own0)) / (wall1 - wall0)
    out = {"scenario": path.name, "runs_per_process": runs, "rounds": rounds,
           "thread_siblings": topology(), "other_load": other}
    for procs, (wall, cpu, loop, rates) in kinds.items():
        out[procs] = {"run_s": statistics.median(wall), "run_cpu_s": statistics.median(cpu),
                      "loop_s": statistics.median(loop), "min_run_s": min(wall),
                      "runs_per_s": statistics.median(rates)}
    # per-run time of two at once over one alone: 1 on two real cores,
    # up to 2 when the "two" CPUs are one core's hyperthreads
    out["slowdown"] = out[2]["run_s"] / out[1]["run_s"]
    out["ceiling"] = 2.0 / out["slowdown"]
    return out


def row(c: dict, procs: int) -> dict:
    """The results.json row of ``measure``'s figures for 1 or 2 processes."""
    return {"benchmark": "mc", "impl": "plain-run", "workers": procs,
            **{k: c[procs][k] for k in ("runs_per_s", "run_s", "min_run_s", "run_cpu_s")},
            "other_load": c["other_load"]}


def check(c: dict) -> dict:
    return {k: c[k] for k in ("thread_siblings", "slowdown", "ceiling", "runs_per_process", "rounds",
                              "other_load")}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=30, help="timed runs per process and round")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--scenario", type=Path, default=SCENARIO)
    p.add_argument("--save", action="store_true", help="merge the rows into benchmarks/results.json")
    args = p.parse_args(argv)
    c = measure(args.scenario, args.runs, args.rounds)
    print(json.dumps(c, indent=1))
    if args.save:
        data = load()
        entry = this_machine(data)
        merge_rows([row(c, 1), row(c, 2)], mc_check={**entry.get("mc_check", {}), "ceiling": check(c)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
