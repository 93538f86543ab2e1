"""Flight software in Python: the paper's robotic arm (Sec. VI.A) driven by a
joint-space tracking controller instead of its hinge springs.

The hinges' springs and dampers are taken off (k = c = 0) and their
smoothed bang-bang reference profiles go to ``kanechain.joint_tracking``'s
controller, called at 5 Hz by ``run(..., fsw=, period=)``: a PD on the
reference with feed-forward of the reference acceleration through the
chain's mass matrix, the commands held between calls.

    python scenarios/fsw_joint_tracking.py [--out DIR] [--period S]

prints the largest tracking error per joint and writes
``DIR/fsw_joint_tracking.png`` (the errors over time).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from kanechain.analysis import plotting
from kanechain.joint_tracking import tracking_setup
from kanechain.scenario.loader import load
from kanechain.simulation.integrate import run

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/fsw", help="folder of the figure")
    ap.add_argument("--period", type=float, default=0.2, help="control period, s (a multiple of dt)")
    args = ap.parse_args(argv)
    scenario, controller = tracking_setup(load(HERE / "robotic_arm.toml"), "arm", K=1.0, P=2.0)
    traj = run(scenario, fsw=controller, period=args.period)
    ref = np.array([controller.reference(t)[0] for t in traj.t])
    err = np.degrees(traj.theta - ref)
    for name, e in zip(traj.dof_names, np.abs(err).max(axis=0)):
        print(f"{name}: largest tracking error {e:.2e} deg")
    plt = plotting.pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, e in zip(traj.dof_names, err.T):
        ax.plot(traj.t, e, label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("theta - theta_ref [deg]")
    ax.legend()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plotting.finish(fig, f"paper's arm, joint tracking at {1 / args.period:g} Hz, k = c = 0 hinges",
                    out / "fsw_joint_tracking.png")
    print(f"wrote {out / 'fsw_joint_tracking.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
