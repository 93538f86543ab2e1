"""Run the paper's two scenarios and draw their figures (``make scenarios``).

    python scenarios/paper.py {arm,panel,all} [--out DIR] [--subpanels N]

For each scenario: the trajectory (``DIR/<name>.npz``), figures like the
paper's (arm: Figs. 9 and 10; panel: Figs. 12 and 13), a conservation figure
like Fig. B1 for the scenario's conservative variant (no damping, no
references, no controller, started with nonzero rates so that every term of
the equations is exercised), and a printed summary.

The arm and the panel themselves are scenario files
(``scenarios/robotic_arm.toml``, ``scenarios/flexible_panel.toml``); this
script only runs them through ``kanechain`` and looks at the results.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from kanechain.analysis import plotting
from kanechain.analysis.verify import drift

HERE = Path(__file__).resolve().parent
ARM_FILE = HERE / "robotic_arm.toml"
PANEL_FILE = HERE / "flexible_panel.toml"

# Conservative variants: the paper's models set moving by initial rates
# instead of references and a controller.  Integrated at a step small enough
# that RK4 truncation stays below round-off, so the figure shows Fig. B1's
# round-off random walk.
CONSERVATIVE_DT = {"arm": 0.001, "panel": 0.002}
CONSERVATIVE_DURATION = 100.0


# ---------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------


def load_arm():
    from kanechain.scenario.loader import load

    return load(ARM_FILE)


def load_panel(n_subpanels: int | None = None):
    """The paper's panel, or the same panel in n subpanels (panel_generator)."""
    import tomllib

    from kanechain.scenario.loader import from_dict, load

    if n_subpanels is None or n_subpanels == 5:
        return load(PANEL_FILE)
    sys.path.insert(0, str(HERE))
    from panel_generator import scenario_text

    return from_dict(tomllib.loads(scenario_text(n_subpanels)))


def with_step(scenario, dt: float, duration: float | None = None):
    """The same scenario at another step (output every second kept)."""
    sim = dataclasses.replace(scenario.simulation, dt=dt,
                              duration=duration or scenario.simulation.duration)
    return dataclasses.replace(scenario, simulation=sim)


def conservative_variant(scenario, omega0, theta_dot0: float, dt: float):
    """No damping, no motor torque, no references, no controller; the hub
    and every hinge start moving."""
    from kanechain.derivation.model import Chain, Model

    chains = [Chain(ch.name, [b.with_hinge(c=0.0, u_motor=0.0, theta_ref=0.0, theta_dot_ref=0.0,
                                           theta_dot=theta_dot0 * (-1) ** i)
                              for i, b in enumerate(ch.bodies)])
              for ch in scenario.model.chains]
    model = Model(scenario.model.hub, chains)
    hub_state = dataclasses.replace(scenario.hub_state, omega_BN_B=np.asarray(omega0, float))
    sim = dataclasses.replace(scenario.simulation, duration=CONSERVATIVE_DURATION, dt=dt)
    return dataclasses.replace(scenario, model=model, hub_state=hub_state, profiles={},
                               controller=None, simulation=sim,
                               name=scenario.name.split(" (")[0] + ", conservative variant")


def run(scenario):
    from kanechain.simulation.integrate import run as integrate

    t0 = time.perf_counter()
    traj = integrate(scenario)
    return traj, time.perf_counter() - t0


# ---------------------------------------------------------------------------
# Labels
# ---------------------------------------------------------------------------

AXIS_NAMES = {(1.0, 0.0, 0.0): "pitch", (0.0, 1.0, 0.0): "roll", (0.0, 0.0, 1.0): "yaw"}


def arm_labels(scenario) -> list[str]:
    """'link 1 pitch (theta_1)' etc., from the arm's axes (Table 5's names)."""
    out = []
    for i, b in enumerate(scenario.bodies(), start=1):
        link = b.where.split(".link[")[1].split("]")[0]
        axis = AXIS_NAMES.get(tuple(float(x) for x in b.s_hat_S), "axis")
        out.append(f"link {link} {axis} ($\\theta_{i}$)")
    return out


def panel_labels(scenario) -> tuple[list[str], list[str]]:
    """Bending angles theta_i and torsion angles beta_i (Fig. 11's names)."""
    n = scenario.model.n_total // 2
    return ([f"subpanel {i} bending $\\theta_{{{i}}}$" for i in range(1, n + 1)],
            [f"subpanel {i} torsion $\\beta_{{{i}}}$" for i in range(1, n + 1)])


# ---------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------


def arm_figures(traj, scenario, folder: Path) -> list[Path]:
    """Fig. 9 (angles and rates with their references) and Fig. 10 (hub)."""
    plt = plotting.pyplot()
    t = traj.t / 60.0
    labels = arm_labels(scenario)
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True)
    for i, label in enumerate(labels):
        line, = a.plot(t, np.degrees(traj.theta[:, i]), label=label)
        a.plot(t, np.degrees(traj.theta_ref[:, i]), "--", color=line.get_color(), lw=0.9)
        b.plot(t, np.degrees(traj.theta_dot[:, i]), color=line.get_color(), label=label)
        b.plot(t, np.degrees(traj.theta_dot_ref[:, i]), "--", color=line.get_color(), lw=0.9)
    a.set_ylabel("angle [deg]")
    a.set_title("(a) joint angles (dashed: profiled references)", fontsize=10)
    b.set_ylabel("angle rate [deg/s]")
    b.set_title("(b) joint angle rates (dashed: profiled references)", fontsize=10)
    b.set_xlabel("time [min]")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    p9 = plotting.finish(fig, "Robotic arm: time history of all degrees of freedom (cf. paper Fig. 9)",
                 folder / "robotic_arm_joints.png")

    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True)
    for k in range(3):
        a.plot(t, traj.sigma_BN[:, k], label=f"$\\sigma_{{{k + 1}}}$")
        b.plot(t, np.degrees(traj.omega_BN_B[:, k]), label=f"$\\omega_{{{k + 1}}}$")
    a.set_ylabel("MRP $\\sigma_{B/N}$ [-]")
    a.set_title("(a) hub attitude", fontsize=10)
    b.set_ylabel("$\\omega_{B/N}$, B frame [deg/s]")
    b.set_title("(b) hub angular velocity", fontsize=10)
    b.set_xlabel("time [min]")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    p10 = plotting.finish(fig, "Robotic arm: time history of the hub's states (cf. paper Fig. 10)",
                  folder / "robotic_arm_hub.png")
    return [p9, p10]


def panel_figures(traj, scenario, folder: Path, stem: str = "flexible_panel") -> list[Path]:
    """Fig. 12 (bending and torsion angles and rates) and Fig. 13 (hub errors)."""
    plt = plotting.pyplot()
    t = traj.t / 60.0
    bend, twist = panel_labels(scenario)
    n = len(bend)
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True)
    for i in range(n):
        axes[0, 0].plot(t, np.degrees(traj.theta[:, 2 * i]), label=bend[i])
        axes[0, 1].plot(t, np.degrees(traj.theta[:, 2 * i + 1]), label=twist[i])
        axes[1, 0].plot(t, np.degrees(traj.theta_dot[:, 2 * i]), label=bend[i])
        axes[1, 1].plot(t, np.degrees(traj.theta_dot[:, 2 * i + 1]), label=twist[i])
    titles = [["(a) bending angles", "(b) torsional angles"],
              ["(c) bending angle rates", "(d) torsional angle rates"]]
    units = ["angle [deg]", "angle rate [deg/s]"]
    for r in range(2):
        for c in range(2):
            ax = axes[r, c]
            ax.set_title(titles[r][c], fontsize=10)
            ax.set_ylabel(units[r])
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=7, ncol=2 if n > 5 else 1)
        axes[1, r].set_xlabel("time [min]")
    p12 = plotting.finish(fig, f"Flexible panel ({n} subpanels): time history of all degrees of freedom "
                       "(cf. paper Fig. 12)", folder / f"{stem}_hinges.png")

    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True)
    for k in range(3):
        a.plot(t, traj.sigma_BR[:, k], label=f"$\\sigma_{{{k + 1}}}$")
        b.plot(t, np.degrees(traj.omega_BN_B[:, k]), label=f"$\\omega_{{{k + 1}}}$")
    a.set_ylabel("MRP $\\sigma_{B/R}$ [-]")
    a.set_title("(a) attitude error relative to the target $\\sigma_{R/N}$ = [0.3, 0.4, 0.5]",
                fontsize=10)
    b.set_ylabel("$\\omega_{B/R}$, B frame [deg/s]")
    b.set_title("(b) angular velocity error (the target is inertial: $\\omega_{B/R} = \\omega_{B/N}$)",
                fontsize=10)
    b.set_xlabel("time [min]")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    p13 = plotting.finish(fig, f"Flexible panel ({n} subpanels): time history of the hub's states "
                       "(cf. paper Fig. 13)", folder / f"{stem}_hub.png")
    return [p12, p13]


def conservation_figure(traj, dt: float, path: Path) -> Path:
    """Fig. B1: change from t = 0 of the four constants of motion."""
    return plotting.conservation_figure(traj, path, f"conservation (cf. paper Fig. B1), RK4 dt = {dt:.3g} s")


# ---------------------------------------------------------------------------
# Summaries
# ---------------------------------------------------------------------------


def max_drift(traj, quantity: str) -> float:
    """max_t |x(t) - x(0)| / |x(0)| (vector norms for vectors), the verify command's drift."""
    return drift(traj, quantity).max


def conservation_lines(traj) -> list[str]:
    return ["  drift (max relative from t = 0): "
            + ", ".join(f"{q} {max_drift(traj, q):.2e}" for q in ("E_orb", "H_orb_N", "E_rot", "H_rot_N"))]


def arm_summary(traj, scenario, wall: float) -> str:
    targets = [scenario.profiles[name].theta_final for name in scenario.model.dof_names]
    labels = [lab.split(" ($")[0] for lab in arm_labels(scenario)]
    lines = [f"{scenario.name}",
             f"  {scenario.simulation.duration:g} s at dt = {scenario.simulation.dt:g} s: "
             f"{traj.steps} RK4 steps, integration {traj.wall_time * 1e3:.1f} ms, "
             f"run with set-up {wall * 1e3:.1f} ms",
             f"  {'DOF':<14} {'final [deg]':>14} {'target [deg]':>13} {'error [deg]':>12}"]
    for lab, th, tgt in zip(labels, traj.theta[-1], targets):
        lines.append(f"  {lab:<14} {np.degrees(th):14.6f} {np.degrees(tgt):13.3f} "
                     f"{np.degrees(th - tgt):12.2e}")
    lines += [f"  final hub rate |omega_BN_B| = {np.linalg.norm(traj.omega_BN_B[-1]):.2e} rad/s",
              f"  final hub attitude sigma_BN = {np.array2string(traj.sigma_BN[-1], precision=6)}",
              f"  rotational angular momentum about C (zero at start): max |H_rot_N| = "
              f"{np.max(np.linalg.norm(traj.H_rot_N, axis=1)):.2e} N m s",
              f"  orbital drift (max relative): E_orb {max_drift(traj, 'E_orb'):.2e}, "
              f"H_orb_N {max_drift(traj, 'H_orb_N'):.2e}"]
    return "\n".join(lines)


def panel_summary(traj, scenario, wall: float) -> str:
    err = np.linalg.norm(traj.sigma_BR, axis=1)
    last = traj.t >= traj.t[-1] - 60.0
    lines = [f"{scenario.name}",
             f"  {scenario.simulation.duration:g} s at dt = {scenario.simulation.dt:g} s: "
             f"{traj.steps} RK4 steps, integration {traj.wall_time * 1e3:.1f} ms, "
             f"run with set-up {wall * 1e3:.1f} ms",
             f"  attitude error |sigma_BR|: start {err[0]:.3f}, max {err.max():.3f}, "
             f"final {err[-1]:.2e} (target sigma_RN = {scenario.controller.sigma_RN.tolist()})",
             f"  final hub rate |omega_BN_B| = {np.linalg.norm(traj.omega_BN_B[-1]):.2e} rad/s",
             f"  hinge angles, max |angle| [deg]: over the run "
             f"{np.degrees(np.max(np.abs(traj.theta))):.3f}, in the last minute "
             f"{np.degrees(np.max(np.abs(traj.theta[last]))):.2e}, final "
             f"{np.degrees(np.max(np.abs(traj.theta[-1]))):.2e}",
             f"  orbital drift (max relative): E_orb {max_drift(traj, 'E_orb'):.2e}, "
             f"H_orb_N {max_drift(traj, 'H_orb_N'):.2e}"]
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------


def do_arm(out: Path) -> list[Path]:
    scenario = load_arm()
    traj, wall = run(scenario)
    traj.save(out / "robotic_arm.npz")
    print(arm_summary(traj, scenario, wall))
    figs = arm_figures(traj, scenario, out)
    cons = conservative_variant(scenario, omega0=[1e-3, -2e-3, 1.5e-3], theta_dot0=0.02,
                                dt=CONSERVATIVE_DT["arm"])
    ctraj, _ = run(cons)
    print(f"{cons.name}: {cons.simulation.duration:g} s at dt = {cons.simulation.dt:g} s")
    print("\n".join(conservation_lines(ctraj)))
    figs.append(conservation_figure(ctraj, cons.simulation.dt, out / "robotic_arm_conservation.png"))
    return figs


def do_panel(out: Path, n_subpanels: int | None = None) -> list[Path]:
    scenario = load_panel(n_subpanels)
    stem = "flexible_panel" if n_subpanels in (None, 5) else f"flexible_panel_{n_subpanels}"
    traj, wall = run(scenario)
    traj.save(out / f"{stem}.npz")
    print(panel_summary(traj, scenario, wall))
    figs = panel_figures(traj, scenario, out, stem)
    cons = conservative_variant(scenario, omega0=[2e-3, -1e-3, 1.5e-3], theta_dot0=0.01,
                                dt=CONSERVATIVE_DT["panel"])
    ctraj, _ = run(cons)
    print(f"{cons.name}: {cons.simulation.duration:g} s at dt = {cons.simulation.dt:g} s")
    print("\n".join(conservation_lines(ctraj)))
    figs.append(conservation_figure(ctraj, cons.simulation.dt, out / f"{stem}_conservation.png"))
    return figs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("which", choices=["arm", "panel", "all"])
    ap.add_argument("--out", default="out/scenarios", help="folder for trajectories and figures")
    ap.add_argument("--subpanels", type=int, default=None,
                    help="run the panel with this many subpanels (default: the paper's 5)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figs = []
    if args.which in ("arm", "all"):
        figs += do_arm(out)
    if args.which in ("panel", "all"):
        if args.which == "all":
            print()
        figs += do_panel(out, args.subpanels)
    print("\nfigures:\n" + "\n".join(f"  {p}" for p in figs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
