"""Cost of wheel friction per RK4 step: the paper's flexible panel (Sec.
VI.B, 5 subpanels, 10 DOF, ``tests/support/panel.py``) plus three reaction
wheels, with every friction term on against the same run without friction.

    python -m benchmarks.actuator_step            # the timed figures
    python -m benchmarks.actuator_step --quick    # a few seconds, to check it works

With friction: every wheel has Coulomb friction, the Stribeck parameters
and a viscous damper (docs/components.md, "Motor limits and friction"); one
wheel spins up from rest under a constant command, so its Stribeck branch
(two exponentials and a tanh per stage) is the one evaluated, the other two
spin at +-100 rad/s.  Without friction: the same model, commands and
initial state with no Actuator and c = 0.  RK4, dt = 0.01 s, 100 s
simulated; the run is advanced in ``CHUNKS`` equal timed pieces (build,
start and output excluded) and the figure is the median ns per step.

Before timing, both runs are checked over 2 s: each completes, and the
friction run's wheel speeds differ from the frictionless run's by the
friction it claims to apply (the spinning wheels lose (f_c + c |Omega|) t /
J_s to 5%, the one from rest gains less).

Rows (benchmark "friction-step", impl "kanechain-friction" and
"kanechain-no-friction", n = n_total) are merged into results.json.
"""

from __future__ import annotations

import argparse
import statistics
import sys

import numpy as np

from kanechain import components as comp
from kanechain.derivation.model import Actuator, Model
from kanechain.scenario import HubState, Scenario, Simulation
from kanechain.simulation.integrate import run
from tests.support.panel import HUB_OMEGA, panel_model
from .basilisk_step import CHUNKS, loop_ns_per_step
from .results_io import not_written_because, save_rows

PANEL_DOF = 10
FRICTION = Actuator(f_coulomb=0.005, f_static=0.01, beta_static=0.05)
VISCOUS = 1e-4
WHEEL_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
WHEEL_SPEEDS = (0.0, 100.0, -100.0)
U_CMD = 0.05


def scenario(friction: bool, duration: float, dt: float, output_dt: float) -> Scenario:
    panel = panel_model(PANEL_DOF)
    wheels = []
    for i, (axis, speed) in enumerate(zip(WHEEL_AXES, WHEEL_SPEEDS), start=1):
        wheel = comp.Wheel(mass=5.0, J_s=0.2, J_t=0.11, theta_dot=speed,
                           u_motor=U_CMD if i == 1 else 0.0,
                           c=VISCOUS if friction else 0.0, actuator=FRICTION if friction else None)
        wheels.append(comp.reaction_wheel(f"rw{i}", wheel=wheel, spin_axis_B=axis,
                                          r_WB_B=(0.3 * i, -0.2, 0.1)))
    model = Model(panel.hub, panel.chains + tuple(wheels))
    return Scenario(model=model, simulation=Simulation(duration=duration, dt=dt, output_dt=output_dt),
                    hub_state=HubState(omega_BN_B=HUB_OMEGA),
                    name=f"panel + 3 wheels, {'with' if friction else 'no'} friction")


def check(dt: float) -> None:
    """Both runs do what they claim over 2 s (see the module docstring)."""
    on, off = (run(scenario(f, 2.0, dt, 0.1)) for f in (True, False))
    w_on, w_off = on.theta_dot[-1, -3:], off.theta_dot[-1, -3:]
    if not (0.0 < w_on[0] < w_off[0]):
        raise RuntimeError(f"wheel 1 from rest: {w_on[0]} with friction, {w_off[0]} without")
    if not (abs(w_on[1]) < abs(w_off[1]) and abs(w_on[2]) < abs(w_off[2])):
        raise RuntimeError(f"spinning wheels did not slow down: {w_on[1:]} vs {w_off[1:]}")
    # Coulomb + viscous over 2 s on the spinning wheels, up to the hub coupling
    expect = 2.0 * (FRICTION.f_coulomb + VISCOUS * 100.0) / 0.2
    lost = np.abs(w_off[1:]) - np.abs(w_on[1:])
    if not np.all(np.abs(lost - expect) < 0.05 * expect):
        raise RuntimeError(f"spinning wheels lost {lost} rad/s, friction accounts for {expect}")
    if "friction (f_coulomb, f_static)" not in on.nonconservative:
        raise RuntimeError("the friction run does not report friction")
    print(f"check: wheel 1 {w_on[0]:.4f} vs {w_off[0]:.4f} rad/s, spinning wheels lost "
          f"{lost[0]:.4f}, {lost[1]:.4f} rad/s (friction: {expect:.4f})")


def ns_per_step(friction: bool, dt: float, duration: float, repeats: int) -> list[float]:
    steps = int(round(duration / dt))
    piece = max(1, steps // CHUNKS)
    return loop_ns_per_step(scenario(friction, steps * dt, dt, piece * dt), repeats)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="wheel friction: cost per RK4 step")
    ap.add_argument("--duration", type=float, default=100.0, help="simulated s per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="1 s, one run, nothing written")
    args = ap.parse_args(argv)
    if args.quick:
        args.duration, args.repeats = 1.0, 1
    dt = 0.01
    check(dt)
    n = PANEL_DOF + len(WHEEL_AXES)
    med = {}
    for friction in (False, True):
        s = ns_per_step(friction, dt, args.duration, args.repeats)
        med[friction] = statistics.median(s)
        print(f"{'with' if friction else 'no'} friction, n = {n}: {med[friction] / 1e3:8.2f} us per RK4 step "
              f"(median of {len(s)}, min {min(s) / 1e3:.2f})")
    ratio = med[True] / med[False]
    print(f"friction costs {ratio:.3f}x the frictionless step")
    rows = [dict(benchmark="friction-step", impl="kanechain-no-friction", n=n, ns_per_step=med[False],
                 dt=dt, duration=args.duration),
            dict(benchmark="friction-step", impl="kanechain-friction", n=n, ns_per_step=med[True],
                 dt=dt, duration=args.duration, ratio_vs_no_friction=ratio)]
    save_rows(rows, not_written_because(args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
