"""A new component in a few lines (the README's example): a dish antenna on a
two-axis gimbal, azimuth about z then elevation about x.

    python scenarios/example_component.py [--out DIR]

It slews the dish's elevation by 60 deg with a smoothed bang-bang profile
and draws the hinge angles and the hub's reaction.
"""

import argparse
from pathlib import Path

import numpy as np

from kanechain.analysis import plotting
from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model
from kanechain.scenario import readers
from kanechain.scenario.tables import dof_name, read_hinge, subtable


# -- the component: a function that returns the general effector's bodies --
def antenna(name, *, mass, I_Sc_S, boom, r_GB_B, azimuth=Hinge(), elevation=Hinge()):
    """Dish of ``mass`` and inertia ``I_Sc_S`` (about its CoM) whose CoM is
    ``boom`` m out along the gimbal's y axis; gimbal pivot at ``r_GB_B``."""
    return Chain(name, (
        Body(0.0, np.zeros((3, 3)), [0, 0, 0], r_GB_B, [0, 0, 1],   # massless azimuth stage
             hinge=azimuth, where=f"{name}.azimuth"),
        Body(mass, I_Sc_S, [0, boom, 0], [0, 0, 0], [1, 0, 0],      # the dish, in elevation
             hinge=elevation, where=f"{name}.elevation"),
    ))


# -- optional: make it a scenario-file type, type = "antenna" --
def _read_antenna(t):
    profiles = {}
    az, el = subtable(t, "azimuth"), subtable(t, "elevation")
    chain = antenna(t.where, mass=t.number("mass"), I_Sc_S=t.matrix("I_Sc_S"),
                    boom=t.number("boom"), r_GB_B=t.vector("r_GB_B"),
                    azimuth=Hinge(**read_hinge(az, profiles, dof_name(t, 1))),
                    elevation=Hinge(**read_hinge(el, profiles, dof_name(t, 2))))
    az.finish()
    el.finish()
    return chain, profiles


readers.EFFECTOR_TYPES["antenna"] = _read_antenna


def slew_scenario():
    """The antenna on the paper's hub, its elevation profiled to 60 deg."""
    from kanechain.scenario.profiles import SmoothedBangBang
    from kanechain.scenario import Scenario, Simulation

    hub = Hub(1000.0, np.diag([3750.0, 3750.0, 1500.0]))
    dish = antenna("dish", mass=40.0, I_Sc_S=np.diag([10.0, 2.0, 10.0]), boom=1.2,
                   r_GB_B=[0.0, 1.5, 3.0], azimuth=Hinge(k=200.0, c=60.0),
                   elevation=Hinge(k=200.0, c=60.0))
    return Scenario(model=Model(hub, [dish]), name="dish antenna slew",
                    simulation=Simulation(duration=200.0, dt=0.1, output_dt=0.5),
                    profiles={"dish.body[2]": SmoothedBangBang(theta_final=np.radians(60.0),
                                                               a=np.radians(0.05), T_s=10.0)})


def figure(traj, path):
    plt = plotting.pyplot()
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for i, label in enumerate(["azimuth", "elevation"]):
        line, = a.plot(traj.t, np.degrees(traj.theta[:, i]), label=f"{label} ({traj.dof_names[i]})")
        a.plot(traj.t, np.degrees(traj.theta_ref[:, i]), "--", color=line.get_color(), lw=0.9)
    for k in range(3):
        b.plot(traj.t, traj.omega_BN_B[:, k] * 1e3, label=f"$\\omega_{{{k + 1}}}$")
    a.set_ylabel("gimbal angle [deg]")
    a.set_title("(a) gimbal angles (dashed: references)", fontsize=10)
    b.set_ylabel("hub rate $\\omega_{B/N}$, B frame [mrad/s]")
    b.set_title("(b) the hub's reaction", fontsize=10)
    b.set_xlabel("time [s]")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle("A new component: dish antenna on a two-axis gimbal, elevation slew", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    from kanechain.simulation.integrate import run

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/example")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    traj = run(slew_scenario())
    figure(traj, out / "antenna.png")
    print(f"elevation {np.degrees(traj.theta[-1, 1]):.4f} deg, hub rate "
          f"{np.linalg.norm(traj.omega_BN_B[-1]):.2e} rad/s; figure {out / 'antenna.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
