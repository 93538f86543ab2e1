"""Figures of a trajectory (matplotlib, imported only by ``plot`` and
``verify --plot``): hinge angles and rates (like the paper's Figs. 9, 12),
hub attitude and rate (Figs. 10, 13), conservation (Fig. B1) and the motor
torques commanded against applied (wheels with limits)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..simulation.trajectory import Trajectory
from .verify import drift


def pyplot():
    """matplotlib.pyplot on the file backend, imported only when a figure is drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def finish(fig, title: str, path) -> Path:
    """Title, layout, and the file: written atomically like the trajectory
    (rendered to a temporary name, then renamed)."""
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    pyplot().close(fig)
    return Path(path)


def _title(traj: Trajectory, what: str) -> str:
    return f"{traj.name}: {what}" if traj.name else what


def conservation_figure(traj: Trajectory, path, what: str = "conservation, change from t = 0") -> Path:
    """Four panels like the paper's Fig. B1: orbital angular momentum and
    energy, rotational angular momentum and energy, relative to t = 0 (or
    absolute where the initial value is zero, see ``verify.drift``)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    panels = [("H_orb_N", "(a) orbital angular momentum $H_{orb}$", axes[0, 0]),
              ("E_orb", "(b) orbital energy $E_{orb}$", axes[0, 1]),
              ("H_rot_N", "(c) rotational angular momentum about C $H_{rot}$", axes[1, 0]),
              ("E_rot", "(d) rotational energy $E_{rot}$ (kinetic + springs)", axes[1, 1])]
    for key, label, ax in panels:
        x = np.asarray(getattr(traj, key), float)
        d = drift(traj, key)
        scale = abs(d.initial) if d.relative else 1.0
        X = key[0]  # H or E
        if d.relative:
            ylabel = f"relative difference $({X} - {X}_0)/|{X}_0|$"
        else:
            ylabel = "difference " + ("[N m s]" if X == "H" else "[J]")
        if x.ndim == 2:
            for i, comp in enumerate("xyz"):
                ax.plot(traj.t, (x[:, i] - x[0, i]) / scale, label=f"{comp} (N frame)")
            ax.legend(loc="best", fontsize=8)
        else:
            ax.plot(traj.t, (x - x[0]) / scale, color="C0")
        ax.set_title(label, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    lines = [_title(traj, what)]
    if traj.nonconservative:
        lines.append("not conservative: " + "; ".join(traj.nonconservative))
    return finish(fig, "\n".join(w for line in lines for w in textwrap.wrap(line, 110)), path)


def hinges_figure(traj: Trajectory, path) -> Path:
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    for i, name in enumerate(traj.dof_names):
        line, = a1.plot(traj.t, np.degrees(traj.theta[:, i]), label=str(name))
        a2.plot(traj.t, np.degrees(traj.theta_dot[:, i]), color=line.get_color(), label=str(name))
        if traj.theta_ref is not None and np.any(traj.theta_ref[:, i] != traj.theta_ref[0, i]):
            a1.plot(traj.t, np.degrees(traj.theta_ref[:, i]), "--", color=line.get_color(), lw=0.8)
            a2.plot(traj.t, np.degrees(traj.theta_dot_ref[:, i]), "--", color=line.get_color(), lw=0.8)
    a1.set_ylabel("hinge angle theta [deg]")
    a2.set_ylabel("hinge rate theta_dot [deg/s]")
    a2.set_xlabel("time [s]")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    if traj.n_total:
        a1.legend(loc="best", fontsize=8, ncol=2 if traj.n_total > 6 else 1)
    ref = " (dashed: references)" if traj.theta_ref is not None else ""
    return finish(fig, _title(traj, "hinge angles and rates" + ref), path)


def hub_figure(traj: Trajectory, path) -> Path:
    plt = pyplot()
    error = traj.sigma_BR is not None
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    sig = traj.sigma_BR if error else traj.sigma_BN
    for i in range(3):
        a1.plot(traj.t, sig[:, i], label=f"sigma_{i + 1}")
        a2.plot(traj.t, traj.omega_BN_B[:, i], label=f"omega_{i + 1} (B frame)")
    a1.set_ylabel("attitude error sigma_BR (MRP)" if error else "hub attitude sigma_BN (MRP)")
    a2.set_ylabel("hub rate omega_BN_B [rad/s]")
    a2.set_xlabel("time [s]")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    return finish(fig, _title(traj, "hub attitude error and rate" if error else "hub attitude and rate"),
                  path)


def motor_dofs(traj: Trajectory) -> list[int]:
    """The DOFs with a motor: a nonzero command or applied torque at some row."""
    if traj.u_applied is None:
        return []
    cmd = traj.u_command if traj.u_command is not None else traj.u_applied
    return [i for i in range(traj.n_total) if np.any(cmd[:, i]) or np.any(traj.u_applied[:, i])]


def motor_torques_figure(traj: Trajectory, path) -> Path:
    """One panel per motorized DOF: the command (dashed) and the torque the
    motor applies after its limits (solid), held from each row to the next."""
    plt = pyplot()
    dofs = motor_dofs(traj)
    fig, axes = plt.subplots(len(dofs), 1, figsize=(10, 2.2 + 1.8 * len(dofs)), sharex=True,
                             squeeze=False)
    for ax, i in zip(axes[:, 0], dofs):
        if traj.u_command is not None:
            ax.step(traj.t, traj.u_command[:, i], "--", where="post", color="0.5", lw=1.0,
                    label="commanded")
        ax.step(traj.t, traj.u_applied[:, i], where="post", color="C0", label="applied")
        ax.set_ylabel(f"{traj.dof_names[i]}\ntorque [N m]", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    return finish(fig, _title(traj, "motor torque, commanded and applied (after limits)"), path)


def all_figures(traj: Trajectory, folder) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = [hinges_figure(traj, folder / "hinges.png"), hub_figure(traj, folder / "hub.png"),
           conservation_figure(traj, folder / "conservation.png")]
    if motor_dofs(traj):
        out.append(motor_torques_figure(traj, folder / "motors.png"))
    return out
