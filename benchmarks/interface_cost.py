"""Cost of the interface layer (issue 12) against the plain run:

1. outputs: the 64-body panel (``tests/support/panel.py``, 64 DOF, RK4
   dt = 1e-3 s, 10 s simulated, a row every 0.01 s) plain, against the same
   run with ``[output] bodies = "all"`` (per-body states) and with
   ``hinge_loads`` as well; whole ``run()`` calls, the outputs' computation
   from the rows included.
2. flight software: the paper's flexible panel (``scenarios/flexible_panel.toml``,
   600 s, dt = 0.1 s) with its compiled MRP controller sampled at 10 Hz,
   against the same controller written in Python as a 10 Hz flight-software
   callback (``run(..., fsw=, period=0.1)``).

    python -m benchmarks.interface_cost            # the timed figures
    python -m benchmarks.interface_cost --quick    # a few seconds, to check it works

Before timing, each pair is checked: the outputs do not change the motion
and have the shapes asked for; the Python controller moves the panel as
the compiled one does (hub attitude within 1e-9).  The figure is the median
wall time of ``repeats`` runs.  Rows (benchmark "outputs-64" and "fsw-panel")
are merged into results.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time

import numpy as np

from kanechain.scenario import HubState, Scenario, Simulation
from kanechain.scenario.controller import torque
from kanechain.scenario.loader import load
from kanechain.scenario.outputs import Output
from kanechain.simulation.fsw import Command
from kanechain.simulation.integrate import run
from tests.support import SCENARIOS
from tests.support.panel import HUB_OMEGA, panel_model
from .results_io import RESULTS, merge_rows

N_PANEL = 64


def panel_64(duration: float, output: Output | None) -> Scenario:
    return Scenario(model=panel_model(N_PANEL),
                    simulation=Simulation(duration=duration, dt=1e-3, output_dt=0.01),
                    hub_state=HubState(omega_BN_B=HUB_OMEGA), output=output, name="64-body panel")


OUTPUTS = {"plain": None, "bodies": Output(bodies="all"),
           "bodies+loads": Output(bodies="all", hinge_loads=True)}


def paper_panel(duration: float, python_fsw: bool):
    """(scenario, fsw callback or None): the compiled 10 Hz controller, or none
    and the same law as a Python callback."""
    sc = load(SCENARIOS / "flexible_panel.toml")
    sim = dataclasses.replace(sc.simulation, duration=duration)
    ctrl = sc.controller
    K, P = ctrl.gains(sc.model)
    if not python_fsw:
        return dataclasses.replace(sc, simulation=sim, controller=dataclasses.replace(ctrl, period=0.1)), None
    sigma_RN = ctrl.sigma_RN

    def fsw(t, state):
        return Command(L_B=torque(state.sigma_BN, state.omega_BN_B, sigma_RN, K, P))

    return dataclasses.replace(sc, simulation=sim, controller=None), fsw


def timed(make, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        sc, fsw = make()
        t0 = time.perf_counter()
        run(sc, fsw=fsw, period=0.1 if fsw else None)
        out.append(time.perf_counter() - t0)
    return out


def check() -> None:
    runs = {k: run(panel_64(0.05, o)) for k, o in OUTPUTS.items()}
    for k, tr in runs.items():
        if not np.array_equal(tr.theta, runs["plain"].theta):
            raise RuntimeError(f"outputs {k!r} changed the motion")
    if runs["bodies+loads"].extra["L_hinge_S"].shape != (6, N_PANEL, 3):
        raise RuntimeError("hinge loads of the wrong shape")
    sc, _ = paper_panel(20.0, False)
    builtin = run(sc)
    sc, fsw = paper_panel(20.0, True)
    python = run(sc, fsw=fsw, period=0.1)
    err = np.abs(python.sigma_BN - builtin.sigma_BN).max()
    if not err < 1e-9:
        raise RuntimeError(f"the Python controller departs from the compiled one by {err}")
    print(f"check: outputs leave the motion bit-identical; Python vs compiled controller {err:.1e}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="interface layer: cost of outputs and of the Python FSW loop")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="short runs, one repeat, nothing written")
    args = ap.parse_args(argv)
    dur64, dur_panel = (0.2, 10.0) if args.quick else (10.0, 600.0)
    if args.quick:
        args.repeats = 1
    check()
    rows = []
    med = {}
    for key, out in OUTPUTS.items():
        s = timed(lambda out=out: (panel_64(dur64, out), None), args.repeats)
        med[key] = statistics.median(s)
        print(f"64-body panel, {key:13s}: {med[key] * 1e3:9.2f} ms per run "
              f"({med[key] / med['plain']:.3f}x plain; median of {len(s)}, min {min(s) * 1e3:.2f})")
        rows.append(dict(benchmark="outputs-64", impl=f"kanechain-{key}", n=N_PANEL, seconds=med[key],
                         duration=dur64, ratio_vs_plain=med[key] / med["plain"]))
    for python in (False, True):
        s = timed(lambda python=python: paper_panel(dur_panel, python), args.repeats)
        key = "python-fsw-10Hz" if python else "compiled-controller-10Hz"
        med[key] = statistics.median(s)
        base = med["compiled-controller-10Hz"]
        print(f"paper panel, {key:25s}: {med[key] * 1e3:9.2f} ms per run "
              f"({med[key] / base:.3f}x compiled; median of {len(s)}, min {min(s) * 1e3:.2f})")
        rows.append(dict(benchmark="fsw-panel", impl=f"kanechain-{key}", n=10, seconds=med[key],
                         duration=dur_panel, ratio_vs_compiled=med[key] / base))
    if args.quick:
        print("(quick run: results.json not written)")
        return 0
    merge_rows(rows)
    print(f"wrote {len(rows)} rows to {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
