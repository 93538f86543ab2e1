"""Cost of the interface layer (issue 12) against the plain run:

1. ``outputs-64``: the 64-body panel (``tests/support/panel.py``, 64 DOF, RK4
   dt = 1e-3 s, 10 s simulated, a row every 0.01 s) plain, against the same
   run with ``[output] bodies = "all"`` (per-body states) and with
   ``hinge_loads`` as well; whole ``run()`` calls, the outputs' computation
   from the rows included.
2. ``loads-64``: the same panel plain, against a load on its tip body (a
   constant force at a point, body frame: the thruster case), the same load
   as a profile, and a load on every one of its 64 bodies; each load is
   evaluated at every stage in the compiled loop.
3. ``fsw-panel``: the paper's flexible panel (``scenarios/flexible_panel.toml``,
   600 s, dt = 0.1 s) with its MRP controller written in Python as a 10 Hz
   flight-software callback (``run(..., fsw=, period=0.1)``), against the
   same controller compiled and sampled at 10 Hz (the same motion without
   the Python loop: the issue's "at most 2x the run without it") and against
   the panel with no controller at all; a 10 Hz callback that returns a
   constant command, the loop's own cost per call without a control law's;
   and the same MRP PD written as a user minding its cost writes a 10 Hz law
   (``torque_floats``: plain floats, L_B a tuple; "python-fsw-10Hz" calls the
   runtime's ``torque``, which returns an array).

    python -m benchmarks.interface_cost                # the timed figures (about 4 min)
    python -m benchmarks.interface_cost --quick        # a few seconds, to check it works

How it times: each group runs in a fresh interpreter of its own (so one
group's allocations and caches do not carry into the next, and no peer's
extension, Basilisk or Pinocchio, is loaded there: the child refuses to time
if one is).  Within a group the variants run in interleaved rounds (each
round runs every variant once, in turn), so a change of the machine's load
hits all of them alike (a first, untimed round warms up); a variant's figure
is its median wall time over the rounds, its ratio the median over the rounds of its time divided by that
same round's baseline.  Before timing, each group checks what it times: the
outputs leave the motion bit-identical and have the shapes asked for; the
loads move the panel and a load commanded by flight software moves it as
the same constant load; the Python controller moves the panel as the
compiled one does (hub attitude within 1e-9).  Rows are merged into
results.json (benchmarks "outputs-64", "loads-64", "fsw-panel").
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import subprocess
import sys
import time

import numpy as np

from kanechain.scenario import HubState, Scenario, Simulation
from kanechain.scenario.body_loads import BodyLoad
from kanechain.scenario.controller import torque, torque_floats
from kanechain.scenario.inputs import Linear
from kanechain.scenario.loader import load
from kanechain.scenario.outputs import Output
from kanechain.simulation.fsw import Command
from kanechain.simulation.integrate import run
from tests.support import SCENARIOS
from tests.support.panel import HUB_OMEGA, panel_model
from .results_io import not_written_because, save_rows

N_PANEL = 64
PEERS = ("pinocchio", "Basilisk", "eigenpy")
DURATIONS = {"outputs-64": (10.0, 0.2), "loads-64": (10.0, 0.2), "fsw-panel": (600.0, 10.0)}  # timed, quick


def panel_64(duration: float, output: Output | None = None, loads=()) -> Scenario:
    return Scenario(model=panel_model(N_PANEL),
                    simulation=Simulation(duration=duration, dt=1e-3, output_dt=0.01),
                    hub_state=HubState(omega_BN_B=HUB_OMEGA), output=output, body_loads=loads,
                    name="64-body panel")


def _tip_load(model, profiled: bool = False) -> BodyLoad:
    tip = model.dof_names[-1]
    if profiled:   # 0 -> 2 N over the first second, held: a thruster ramping up
        return BodyLoad("tip", tip, [0.0, 0.5, 0.0], profile=Linear([0.0, 1.0], [[0.0] * 6, [0, 0, 2.0, 0, 0, 0]]))
    return BodyLoad("tip", tip, [0.0, 0.5, 0.0], [0.0, 0.0, 2.0])


def _every_body(model) -> tuple:
    return tuple(BodyLoad(f"b{i}", name, [0.0, 0.1, 0.0], [0.0, 0.0, 0.05], F_frame="N")
                 for i, name in enumerate(model.dof_names))


def outputs_group(duration: float) -> dict:
    """variant -> () -> (scenario, fsw, period); the first variant is the baseline."""
    return {key: (lambda out=out: (panel_64(duration, out), None, None)) for key, out in
            (("plain", None), ("bodies", Output(bodies="all")),
             ("bodies+loads", Output(bodies="all", hinge_loads=True)))}


def loads_group(duration: float) -> dict:
    model = panel_model(N_PANEL)
    return {"plain": lambda: (panel_64(duration), None, None),
            "load-tip": lambda: (panel_64(duration, loads=(_tip_load(model),)), None, None),
            "load-tip-profile": lambda: (panel_64(duration, loads=(_tip_load(model, True),)), None, None),
            "load-every-body": lambda: (panel_64(duration, loads=_every_body(model)), None, None)}


def paper_panel(duration: float, mode: str):
    """(scenario, fsw callback or None, period): mode "none" (no controller),
    "compiled" (its MRP PD sampled at 10 Hz in the loop), "python" (the same
    law as a 10 Hz Python callback, through the runtime's NumPy ``torque``),
    "floats" (the same law as a user minding its cost writes it: plain floats,
    a tuple for L_B) or "constant" (a 10 Hz callback returning one constant hub
    torque: the loop without a law)."""
    sc = load(SCENARIOS / "flexible_panel.toml")
    sim = dataclasses.replace(sc.simulation, duration=duration)
    ctrl = sc.controller
    if mode == "none":
        return dataclasses.replace(sc, simulation=sim, controller=None), None, None
    if mode == "compiled":
        return dataclasses.replace(sc, simulation=sim, controller=dataclasses.replace(ctrl, period=0.1)), None, None
    K, P = ctrl.gains(sc.model)
    sigma_RN = ctrl.sigma_RN
    held = Command(L_B=np.array([1e-3, 0.0, 0.0]))

    def fsw(t, state):
        if mode == "constant":
            return held
        if mode == "floats":
            return Command(L_B=torque_floats(state.sigma_BN, state.omega_BN_B, sigma_RN, K, P))
        return Command(L_B=torque(state.sigma_BN, state.omega_BN_B, sigma_RN, K, P))

    return dataclasses.replace(sc, simulation=sim, controller=None), fsw, 0.1


def fsw_group(duration: float) -> dict:
    return {"compiled-controller-10Hz": lambda: paper_panel(duration, "compiled"),
            "no-controller": lambda: paper_panel(duration, "none"),
            "python-fsw-10Hz": lambda: paper_panel(duration, "python"),
            "python-fsw-10Hz-constant-command": lambda: paper_panel(duration, "constant"),
            "python-fsw-10Hz-floats": lambda: paper_panel(duration, "floats")}


GROUPS = {"outputs-64": outputs_group, "loads-64": loads_group, "fsw-panel": fsw_group}


def check(group: str) -> str:
    """What the group times does what it says (module docstring); a line to print."""
    if group == "outputs-64":
        runs = {k: run(make()[0]) for k, make in outputs_group(0.05).items()}
        for k, tr in runs.items():
            if not np.array_equal(tr.theta, runs["plain"].theta):
                raise RuntimeError(f"outputs {k!r} changed the motion")
        if runs["bodies+loads"].extra["L_hinge_S"].shape != (6, N_PANEL, 3):
            raise RuntimeError("hinge loads of the wrong shape")
        return "outputs leave the motion bit-identical"
    if group == "loads-64":
        model = panel_model(N_PANEL)
        plain = run(panel_64(0.2))
        runs = {k: run(make()[0]) for k, make in loads_group(0.2).items() if k != "plain"}
        for k, tr in runs.items():
            if not np.abs(tr.theta - plain.theta).max() > 1e-9:
                raise RuntimeError(f"{k}: the load does not move the panel")
        declared = panel_64(0.2, loads=(dataclasses.replace(_tip_load(model), F=np.zeros(3)),))
        held = run(declared, fsw=lambda t, s: Command(loads={"tip": {"F": [0.0, 0.0, 2.0]}}), period=0.1)
        err = np.abs(held.theta - runs["load-tip"].theta).max()
        if not err < 1e-12:
            raise RuntimeError(f"the commanded load departs from the constant one by {err}")
        return f"the loads move the panel; commanded vs constant load {err:.1e} rad"
    sc, _, _ = paper_panel(20.0, "compiled")
    builtin = run(sc)
    errs = []
    for mode in ("python", "floats"):
        sc, fsw, period = paper_panel(20.0, mode)
        errs.append(np.abs(run(sc, fsw=fsw, period=period).sigma_BN - builtin.sigma_BN).max())
        if not errs[-1] < 1e-9:
            raise RuntimeError(f"the Python controller ({mode}) departs from the compiled one by {errs[-1]}")
    return f"Python vs compiled controller {errs[0]:.1e} (NumPy torque), {errs[1]:.1e} (floats)"


def time_group(group: str, rounds: int, quick: bool) -> dict:
    """In this process: check, then interleaved rounds.  {variant: [seconds per round]}."""
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in PEERS)
    if loaded:
        raise RuntimeError(f"refusing to time with a peer's extension loaded: {', '.join(loaded)}")
    print(f"{group}: check: {check(group)}", file=sys.stderr)
    duration = DURATIONS[group][1 if quick else 0]
    variants = GROUPS[group](duration)
    times = {k: [] for k in variants}
    for r in range(rounds + 1):       # round 0 warms up (first calls, caches) and is not kept
        for key, make in variants.items():
            sc, fsw, period = make()
            t0 = time.perf_counter()
            run(sc, fsw=fsw, period=period)
            if r:
                times[key].append(time.perf_counter() - t0)
    return times


def rows_of(group: str, times: dict, duration: float) -> list[dict]:
    base_key = next(iter(times))
    base = times[base_key]
    rows = []
    for key, s in times.items():
        ratio = statistics.median(a / b for a, b in zip(s, base))
        med = statistics.median(s)
        print(f"{group}, {key:25s}: {med * 1e3:9.2f} ms per run ({ratio:.3f}x {base_key}, median of "
              f"{len(s)} interleaved rounds; min {min(s) * 1e3:.2f} ms)")
        rows.append(dict(benchmark=group, impl=f"kanechain-{key}", n=N_PANEL if group != "fsw-panel" else 10,
                         seconds=med, duration=duration, rounds=len(s), baseline=f"kanechain-{base_key}",
                         ratio_vs_baseline=ratio))
    if group == "fsw-panel":   # the Python loop against the run without any controller too
        none = times["no-controller"]
        for row in rows:
            key = row["impl"].removeprefix("kanechain-")
            if key.startswith("python-fsw"):
                r = statistics.median(a / b for a, b in zip(times[key], none))
                print(f"{group}, {key} against no-controller: {r:.3f}x")
                row["ratio_vs_no_controller"] = r
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="interface layer: cost of outputs, body loads and the Python FSW loop")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="short runs, one round, nothing written")
    ap.add_argument("--group", choices=sorted(GROUPS), help=argparse.SUPPRESS)  # the child's job
    args = ap.parse_args(argv)
    if args.quick:
        args.rounds = 1
    if args.group:    # a child: time one group, print its times as JSON
        print(json.dumps(time_group(args.group, args.rounds, args.quick)))
        return 0
    rows = []
    for group in GROUPS:
        cmd = [sys.executable, "-m", "benchmarks.interface_cost", "--group", group, "--rounds", str(args.rounds)]
        p = subprocess.run(cmd + (["--quick"] if args.quick else []), stdout=subprocess.PIPE, text=True)
        if p.returncode != 0:
            print(f"interface_cost: the {group} process failed (status {p.returncode})", file=sys.stderr)
            return 1
        rows += rows_of(group, json.loads(p.stdout), DURATIONS[group][1 if args.quick else 0])
    save_rows(rows, not_written_because(args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
