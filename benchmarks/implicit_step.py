"""The implicit integrator against RK4 on a stiff chain (issue 13, part 6):
the paper's flexible panel in 64 subpanels (128 DOF), 600 s of its MRP slew,
``integrator = "implicit"`` (radau5) at rtol = 1e-8 against RK4 at its largest
stable step, in the same run.

    python -m benchmarks.implicit_step            # the issue's figures (minutes)
                                                  # (its file: panel_generator.py 64 --implicit 1e-8)
    python -m benchmarks.implicit_step --quick    # 8 subpanels, short: checks it works

1. RK4's largest stable step, found honestly.  An estimate first: the
   eigenvalues of the exact Jacobian at t = 0, each scaled to the edge of
   RK4's stability region along its own ray.  Then bisection on real runs:
   a step is stable when RK4 integrates ``--probe`` s (default 5 s, 10^5
   steps near the limit) without the loop stopping and ends within 1e-6 rad
   of the implicit run at rtol = 1e-10; the bracket [0.5, 1.5] x the
   estimate is checked at both ends and halved ``--bisections`` times.  The
   timed step is the largest divisor of the 1 s output interval not above
   the stable end (so RK4's rows fall on the implicit run's).
2. Timing.  Each run is its own ``kanechain run FILE -o OUT --quiet``
   process: the whole process is its wall time, the integration the
   trajectory's ``wall_time`` (the compiled loop alone).  radau5 runs the
   full 600 s (median of ``--repeats`` processes).  RK4 at that step would
   take tens of minutes, so it runs over the first ``--rk4-duration`` s
   (default 30 s) and is extrapolated: its steps all cost the same (fixed
   step, the same work whatever the state), so
   integration(600 s) = integration(T) x 600 / T, and
   process(600 s) = process(T) + integration(T) x (600 / T - 1).
3. Accuracy.  radau5 at rtol = 1e-8 against the converged reference, radau5
   at rtol = 1e-12 (its own convergence shown by rtol = 1e-11 against 1e-12),
   over the full 600 s; and against the timed RK4 run over its T, an
   independent method: the largest hinge-angle difference and the largest
   principal angle between the hub attitudes, rad.
4. The implicit run's work: steps, rejections, Jacobians, factorizations (a
   real and a complex one each), derivative evaluations.

Rows (benchmark "implicit-panel") are merged into this CPU's entry of
``benchmarks/results.json``: impl ``kanechain-radau5`` and ``kanechain-rk4``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .results_io import not_written_because, save_rows

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DURATION = 600.0
OUTPUT_DT = 1.0


def panel_text(n: int, rtol: float) -> str:
    """The generator's implicit scenario for n subpanels
    (``scenarios/panel_generator.py N --implicit RTOL``: atol = 1e-2 rtol)."""
    sys.path.insert(0, str(ROOT / "scenarios"))
    try:
        import panel_generator
    finally:
        sys.path.pop(0)
    return panel_generator.scenario_text(n, implicit_rtol=rtol)


def with_simulation(text: str, **keys) -> str:
    """The scenario with its [simulation] table replaced by these keys."""
    table = "[simulation]\n" + "".join(f"{k} = {v!r}\n" if not isinstance(v, str) else f'{k} = "{v}"\n'
                                       for k, v in keys.items())
    out, n = re.subn(r"\[simulation\]\n(?:[^\[\n][^\n]*\n)*", table + "\n", text, count=1)
    if n != 1:
        raise RuntimeError("the generator's scenario has no [simulation] table")
    return out


def implicit_keys(duration: float, rtol: float, dt: float = 0.01) -> dict:
    return dict(duration=duration, dt=dt, output_dt=OUTPUT_DT, integrator="implicit", rtol=rtol,
                atol=1e-2 * rtol)


def rk4_ray_radius(phi: float) -> float:
    """|z| at the edge of RK4's stability region |R(z)| <= 1 along z = r e^(i phi)."""
    R = lambda r: abs(sum((r * np.exp(1j * phi)) ** k / f for k, f in enumerate((1, 1, 2, 6, 24))))  # noqa: E731
    lo, hi = 0.0, 4.0
    if R(hi) <= 1.0:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if R(mid) <= 1.0 else (lo, mid)
    return lo


def eigen_estimate(scenario) -> tuple[float, float]:
    """(RK4's stability limit from the fast eigenvalues of the Jacobian at t = 0, |lambda|max)."""
    from kanechain.simulation.integrate import build, initial_state

    sm = build(scenario)
    x0 = initial_state(scenario, sm.mass_props)
    lam = np.linalg.eigvals(sm.jacobian(0.0, x0)[0])
    # the fast decaying modes bound the step; the slow ones (the orbit's, the
    # controller's) lie where RK4's region hugs the origin and bound nothing
    lam = lam[(lam.real < 0.0) & (np.abs(lam) >= 0.01 * np.abs(lam).max())]
    limits = [rk4_ray_radius(float(np.angle(z))) / abs(z) for z in lam]
    return float(min(limits)), float(np.abs(lam).max())


def rk4_stable(scenario, dt: float, probe: float) -> tuple[bool, float]:
    """RK4 at dt over about ``probe`` s: (completes and ends within 1e-6 rad of radau5, the difference)."""
    from kanechain.scenario import Simulation
    from kanechain.simulation.integrate import IntegrationError, run

    steps = int(np.ceil(probe / dt))
    T = steps * dt
    try:
        a = run(dataclasses.replace(scenario, simulation=Simulation(duration=T, dt=dt, output_dt=T)))
    except IntegrationError:
        return False, float("inf")
    b = run(dataclasses.replace(scenario, simulation=Simulation(
        duration=T, dt=T / 1000, output_dt=T, integrator="implicit", rtol=1e-10, atol=1e-12)))
    d = float(np.abs(a.theta[-1] - b.theta[-1]).max())
    return bool(np.isfinite(d) and d <= 1e-6), d


def largest_stable_step(scenario, estimate: float, probe: float, bisections: int, log) -> tuple[float, list]:
    lo, hi = 0.5 * estimate, 1.5 * estimate
    probes = []
    for dt, want in ((lo, True), (hi, False)):
        ok, d = rk4_stable(scenario, dt, probe)
        probes.append(dict(dt=dt, stable=ok, theta_difference=d))
        log(f"  RK4 dt = {dt:.6g} s: {'stable' if ok else 'unstable'} (end difference {d:.2g} rad)")
        if ok != want:
            raise RuntimeError(f"RK4 at dt = {dt:.6g} s is {'stable' if ok else 'unstable'}, against the "
                               f"eigenvalue estimate {estimate:.6g} s: widen the bracket")
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        ok, d = rk4_stable(scenario, mid, probe)
        probes.append(dict(dt=mid, stable=ok, theta_difference=d))
        log(f"  RK4 dt = {mid:.6g} s: {'stable' if ok else 'unstable'} (end difference {d:.2g} rad)")
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo, probes


def process(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def attitude_error(sa: np.ndarray, sb: np.ndarray) -> float:
    from kanechain.scenario.controller import mrp_subtract

    return max(4.0 * float(np.arctan(np.linalg.norm(mrp_subtract(a, b)))) for a, b in zip(sa, sb))


def differences(a, b, rows: int | None = None) -> tuple[float, float]:
    """(largest hinge-angle difference, largest attitude angle) over the first rows, rad."""
    k = slice(0, rows)
    return float(np.abs(a["theta"][k] - b["theta"][k]).max()), attitude_error(a["sigma_BN"][k], b["sigma_BN"][k])


def implicit_counts(scenario) -> dict:
    """radau5's work over the run, in this process (the loop's own counters)."""
    from kanechain.simulation.integrate import build, initial_state

    sm = build(scenario)
    if sm.start(initial_state(scenario, sm.mass_props)) != 0 or sm.advance(0) != 0:
        raise RuntimeError("the implicit run failed")
    return dict(steps=int(sm.steps), rejected=int(sm.rejected), **sm.implicit_counts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="radau5 against RK4 at its largest stable step, stiff panel")
    ap.add_argument("--subpanels", type=int, default=64)
    ap.add_argument("--rtol", type=float, default=1e-8, help="of the implicit run; atol is 1e-2 times it")
    ap.add_argument("--rk4-duration", type=float, default=30.0, help="simulated s of the timed RK4 run")
    ap.add_argument("--probe", type=float, default=5.0, help="simulated s of each stability probe")
    ap.add_argument("--bisections", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3, help="processes of the implicit run (median)")
    ap.add_argument("--quick", action="store_true", help="8 subpanels, 60 s: checks the script works")
    ap.add_argument("--no-write", action="store_true", help="print, do not touch results.json")
    args = ap.parse_args(argv)
    duration = DURATION
    if args.quick:
        args.subpanels, args.rk4_duration, args.probe, args.bisections, args.repeats = 8, 10.0, 2.0, 3, 1
        duration = 60.0
    import kanechain as kc
    from kanechain.scenario.loader import from_dict
    import tomllib

    log = lambda s: print(s, flush=True)  # noqa: E731
    n = args.subpanels
    exe = shutil.which("kanechain", path=str(Path(sys.executable).parent)) or shutil.which("kanechain")
    if exe is None:
        raise RuntimeError("no `kanechain` command next to this Python")
    text = panel_text(n, args.rtol)
    base = from_dict(tomllib.loads(text))
    n_dof = base.model.n_total
    estimate, lam = eigen_estimate(base)
    log(f"panel, {n} subpanels ({n_dof} DOF): |lambda|max = {lam:.4g} 1/s at t = 0, RK4 limit from the "
        f"eigenvalues {estimate:.6g} s")
    dt_stable, probes = largest_stable_step(base, estimate, args.probe, args.bisections, log)
    dt_rk4 = OUTPUT_DT / np.ceil(OUTPUT_DT / dt_stable * (1.0 - 1e-12))
    log(f"RK4's largest stable step {dt_stable:.6g} s (bisection); timed at {dt_rk4:.6g} s = 1 s / "
        f"{OUTPUT_DT / dt_rk4:.0f}")

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)

        def timed(name: str, f: Path) -> tuple[float, dict]:
            out = folder / f"{name}.npz"
            wall = process([exe, "run", str(f), "-o", str(out), "--quiet"])
            return wall, dict(np.load(out))

        def kanechain_run(name: str, keys: dict) -> tuple[float, dict]:
            f = folder / f"{name}.toml"
            f.write_text(with_simulation(text, **keys))
            return timed(name, f)

        # the implicit run: the generator's file as it is (--quick: shorter)
        walls, rad = [], None
        radau_file = folder / "radau5.toml"
        radau_file.write_text(text if not args.quick else with_simulation(text, **implicit_keys(duration, args.rtol)))
        for _ in range(args.repeats):
            w, rad = timed("radau5", radau_file)
            walls.append((w, float(rad["wall_time"])))
        rad_process = statistics.median(w for w, _ in walls)
        rad_integration = statistics.median(i for _, i in walls)
        counts = implicit_counts(kc.load(radau_file))
        log(f"radau5 rtol {args.rtol:g}, atol {1e-2 * args.rtol:g}, {duration:g} s: integration {rad_integration:.3f} s, "
            f"process {rad_process:.3f} s (median of {len(walls)}); {counts}")
        _, ref12 = kanechain_run("reference12", implicit_keys(duration, 1e-12))
        _, ref11 = kanechain_run("reference11", implicit_keys(duration, 1e-11))
        conv = differences(ref11, ref12)
        acc = differences(rad, ref12)
        log(f"reference radau5 rtol 1e-11 against 1e-12: {conv[0]:.2g} rad (hinges), {conv[1]:.2g} rad (hub)")
        log(f"radau5 rtol {args.rtol:g} against the reference: {acc[0]:.2g} rad (hinges), {acc[1]:.2g} rad (hub)")

        T = args.rk4_duration
        rk_process, rk = kanechain_run("rk4", dict(duration=T, dt=float(dt_rk4), output_dt=OUTPUT_DT))
        rk_integration = float(rk["wall_time"])
        scale = duration / T
        rk_integration_full = rk_integration * scale
        rk_process_full = rk_process + rk_integration * (scale - 1.0)
        rows_T = len(rk["t"])
        np.testing.assert_allclose(rk["t"], rad["t"][:rows_T], rtol=0, atol=1e-9)
        vs_rk4 = differences(rad, rk, rows_T)
        log(f"RK4 dt {dt_rk4:.6g} s over {T:g} s: integration {rk_integration:.3f} s, process {rk_process:.3f} s "
            f"({int(rk['steps'])} steps); over {duration:g} s (extrapolated) {rk_integration_full:.1f} s, "
            f"{rk_process_full:.1f} s")
        log(f"radau5 against RK4 over its {T:g} s: {vs_rk4[0]:.2g} rad (hinges), {vs_rk4[1]:.2g} rad (hub)")
        speed_i, speed_p = rk_integration_full / rad_integration, rk_process_full / rad_process
        log(f"radau5 is {speed_i:.1f}x faster in integration (target 50x), {speed_p:.1f}x in the whole "
            f"process (target 20x)")

    common = dict(benchmark="implicit-panel", n=n_dof, subpanels=n, duration=duration)
    rows.append(dict(common, impl="kanechain-radau5", rtol=args.rtol, atol=1e-2 * args.rtol,
                     integration_s=rad_integration, process_s=rad_process, runs=len(walls), **counts,
                     theta_error_rad=acc[0], attitude_error_rad=acc[1],
                     reference_convergence_rad=max(conv), against_rk4_rad=max(vs_rk4),
                     speedup_integration=speed_i, speedup_process=speed_p))
    rows.append(dict(common, impl="kanechain-rk4", dt=float(dt_rk4), dt_stable=dt_stable,
                     dt_eigen_estimate=estimate, lambda_max=lam, probe_s=args.probe,
                     probes=probes, timed_duration=T, integration_s_timed=rk_integration,
                     process_s_timed=rk_process, integration_s=rk_integration_full,
                     process_s=rk_process_full, steps=int(round(duration / dt_rk4))))
    if not save_rows(rows, not_written_because(args)):
        print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
