"""Integration cost per RK4 step, in process, and whole-process wall time:
Basilisk's Spacecraft + SpinningBodyNDOFStateEffector against kanechain on the
same flexible-panel model (``tests/support/panel.py``), measured in the same run.

    python -m benchmarks.basilisk_step            # the issue's figures (minutes at n = 64)
    python -m benchmarks.basilisk_step --quick    # a few seconds, to check it works

Per step (issue 4, item 6): n = 4, 16, 64, RK4, dt = 0.01 s, 100 s simulated.
Start-up and output are excluded: the simulation is built and initialized,
then the 100 s are integrated in ``CHUNKS`` equal pieces, each timed; the
figure is the median over the pieces (and over ``--repeats`` runs).

Whole process: a 15 s, dt = 1e-3 run of the 16-DOF panel from one scenario
file, ``benchmarks/basilisk_script.py`` against ``kanechain run``, median wall
time over ``--process-repeats`` processes.  Before timing, the script's output
is checked against ``basilisk_model`` on a short run, so the baseline
integrates the model it claims to; after, the two trajectory files are
compared (<= 1e-9), so both processes did the same work.

Each per-step figure is taken in a fresh interpreter of its own (this module
with ``--worker basilisk`` or ``--worker kanechain``), so neither library runs
after the other's compiled code has left the vector state dirty or the caches
full of its data; the kanechain worker does not import Basilisk.

Rows are merged into this CPU's entry of ``benchmarks/results.json``
(benchmarks/results_io.py), replacing earlier rows of the same benchmark,
impl and n: impl ``basilisk-run``
and ``kanechain-run``; per-step rows carry ``ns_per_step``, whole-process rows
``wall_s``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tests.support.basilisk_model import HubState, build_basilisk, run_basilisk
from tests.support.panel import HUB_OMEGA, panel_model, panel_scenario_toml
from .results_io import not_written_because, save_rows

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CHUNKS = 10


def basilisk_ns_per_step(n: int, dt: float, duration: float, repeats: int) -> list[float]:
    """ns per RK4 step of each timed piece of each run."""
    steps = int(round(duration / dt))
    piece = max(1, steps // CHUNKS)
    samples = []
    for _ in range(repeats):
        bsk = build_basilisk(panel_model(n), HubState(omega_BN_B=HUB_OMEGA), dt=dt)
        done = 0
        while done < steps:
            k = min(piece, steps - done)
            t0 = time.perf_counter_ns()
            bsk.advance(k)
            samples.append((time.perf_counter_ns() - t0) / k)
            done += k
    return samples


def kanechain_ns_per_step(n: int, dt: float, duration: float, repeats: int) -> list[float]:
    """The same measurement through kanechain's compiled loop."""
    from kanechain.scenario import HubState as KcHubState, Scenario, Simulation

    steps = int(round(duration / dt))
    piece = max(1, steps // CHUNKS)
    scenario = Scenario(model=panel_model(n),
                        simulation=Simulation(duration=steps * dt, dt=dt, output_dt=piece * dt),
                        hub_state=KcHubState(omega_BN_B=HUB_OMEGA), name=f"panel {n}")
    return loop_ns_per_step(scenario, repeats)


def loop_ns_per_step(scenario, repeats: int) -> list[float]:
    """ns per step of each timed piece of each run of a scenario through
    kanechain's compiled loop: build and start (not timed), then ``advance``
    one output interval at a time.  A row is recorded once per piece only,
    like Basilisk's run without recorders."""
    from kanechain.simulation.integrate import build, initial_state

    sim = scenario.simulation
    steps = int(round(sim.duration / sim.dt))
    piece = sim.output_stride
    samples = []
    for _ in range(repeats):
        sm = build(scenario)
        if sm.start(initial_state(scenario, sm.mass_props)) != 0:
            raise RuntimeError("kanechain: the loop refused the initial state")
        done = 0
        while done < steps:
            k = min(piece, steps - done)
            t0 = time.perf_counter_ns()
            rc = sm.advance(k)
            samples.append((time.perf_counter_ns() - t0) / k)
            done += k
            if rc < 0:
                raise RuntimeError(f"kanechain: integration failed (status {rc})")
        if sm.steps != steps:
            raise RuntimeError(f"kanechain took {sm.steps} steps, expected {steps}")
    return samples


def check_script_matches_model(python: str, folder: Path) -> float:
    """Run the Basilisk script on a short version of the scenario and compare
    with basilisk_model on the same model: the largest state difference."""
    n, dt, steps = 16, 1e-3, 200
    path = folder / "check.toml"
    path.write_text(panel_scenario_toml(n, steps * dt, dt))
    out = folder / "check.npz"
    subprocess.run([python, str(HERE / "basilisk_script.py"), str(path), "-o", str(out)],
                   check=True, capture_output=True)
    got = np.load(out)
    ref = run_basilisk(panel_model(n), HubState(omega_BN_B=HUB_OMEGA), dt=dt, steps=steps)
    if got["t"].shape != ref.t.shape or np.abs(got["t"] - ref.t).max() > 1e-12:
        raise RuntimeError(f"basilisk_script recorded times {got['t'][:3]}..., expected {ref.t[:3]}...")
    return max(float(np.abs(got[k] - getattr(ref, k)).max())
               for k in ("r_BN_N", "v_BN_N", "sigma_BN", "omega_BN_B", "theta", "theta_dot"))


WORKERS = {"basilisk": basilisk_ns_per_step, "kanechain": kanechain_ns_per_step}


def ns_per_step_in_own_process(peer: str, n: int, dt: float, duration: float, repeats: int) -> list[float]:
    """``WORKERS[peer]`` run by a fresh interpreter (``--worker``): its samples."""
    cmd = [sys.executable, "-m", "benchmarks.basilisk_step", "--worker", peer, "--sizes", str(n),
           "--dt", repr(dt), "--duration", repr(duration), "--repeats", str(repeats)]
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return json.loads(out.splitlines()[-1])


def wall_times(cmd: list[str], repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        out.append(time.perf_counter() - t0)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Basilisk vs kanechain: RK4 step cost and whole-process time")
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 16, 64])
    ap.add_argument("--duration", type=float, default=100.0, help="simulated s per run (per-step)")
    ap.add_argument("--repeats", type=int, default=1, help="runs per size; each gives %d timed pieces" % CHUNKS)
    ap.add_argument("--process-duration", type=float, default=15.0)
    ap.add_argument("--process-repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="1 s per size, one process run: checks the script works")
    ap.add_argument("--no-write", action="store_true", help="print, do not touch results.json")
    ap.add_argument("--dt", type=float, default=0.01, help="RK4 step of the per-step figures")
    ap.add_argument("--worker", choices=sorted(WORKERS),
                    help="time one peer per step at the one size given, print its samples as JSON")
    args = ap.parse_args(argv)
    dt = args.dt
    if args.worker:
        print(json.dumps(WORKERS[args.worker](args.sizes[0], dt, args.duration, args.repeats)))
        return 0
    if args.quick:
        args.duration, args.process_duration, args.process_repeats = 1.0, 1.0, 1
    import Basilisk
    bsk_version = getattr(Basilisk, "__version__", "2.12.1")
    rows = []

    for n in args.sizes:
        s = ns_per_step_in_own_process("basilisk", n, dt, args.duration, args.repeats)
        med = statistics.median(s)
        print(f"basilisk-run   n = {n:3d}: {med / 1e3:10.2f} us per RK4 step "
              f"(median of {len(s)}, min {min(s) / 1e3:.2f})")
        row = dict(benchmark="rk4-step", impl="basilisk-run", n=n, ns_per_step=med,
                   samples=len(s), dt=dt, duration=args.duration, basilisk=bsk_version)
        rows.append(row)
        k = ns_per_step_in_own_process("kanechain", n, dt, args.duration, args.repeats)
        kmed = statistics.median(k)
        rows.append(dict(benchmark="rk4-step", impl="kanechain-run", n=n, ns_per_step=kmed,
                         samples=len(k), dt=dt, duration=args.duration,
                         speedup_vs_basilisk=med / kmed))
        print(f"kanechain-run  n = {n:3d}: {kmed / 1e3:10.2f} us per RK4 step, "
              f"{med / kmed:.1f}x faster than Basilisk")

    python = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        err = check_script_matches_model(python, folder)
        print(f"basilisk_script agrees with basilisk_model to {err:.1e}")
        if err > 1e-12:
            raise RuntimeError(f"basilisk_script integrates a different model (difference {err:.3g})")
        n, pdt = 16, 1e-3
        scenario = folder / f"panel{n}.toml"
        scenario.write_text(panel_scenario_toml(n, args.process_duration, pdt))
        bsk_cmd = [python, str(HERE / "basilisk_script.py"), str(scenario), "-o", str(folder / "bsk.npz")]
        w = wall_times(bsk_cmd, args.process_repeats)
        bmed = statistics.median(w)
        print(f"basilisk-run   whole process, {n} DOF, {args.process_duration:g} s at dt = {pdt:g}: {bmed:.3f} s")
        rows.append(dict(benchmark="whole-process", impl="basilisk-run", n=n, wall_s=bmed, runs=len(w),
                         dt=pdt, duration=args.process_duration, basilisk=bsk_version))
        exe = shutil.which("kanechain", path=str(Path(python).parent)) or shutil.which("kanechain")
        if exe is None:
            print("kanechain-run  whole process: not measured (no `kanechain` command yet)")
        else:
            kc_cmd = [exe, "run", str(scenario), "-o", str(folder / "kc.npz"), "--quiet"]
            try:
                kw = wall_times(kc_cmd, args.process_repeats)
            except subprocess.CalledProcessError as exc:
                print(f"kanechain-run  whole process: `kanechain run` failed ({exc.returncode})")
            else:
                kmed = statistics.median(kw)
                a, b = np.load(folder / "kc.npz"), np.load(folder / "bsk.npz")
                diff = max(float(np.abs(a[k] - b[k]).max())
                           for k in ("t", "r_BN_N", "sigma_BN", "omega_BN_B", "theta", "theta_dot"))
                print(f"kanechain-run  whole process: {kmed:.3f} s, {bmed / kmed:.1f}x faster than Basilisk "
                      f"(trajectories agree to {diff:.1e})")
                if diff > 1e-9:
                    raise RuntimeError(f"kanechain run and the Basilisk script disagree by {diff:.3g}")
                rows.append(dict(benchmark="whole-process", impl="kanechain-run", n=n, wall_s=kmed,
                                 runs=len(kw), dt=pdt, duration=args.process_duration,
                                 speedup_vs_basilisk=bmed / kmed))

    save_rows(rows, not_written_because(args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
