"""Figures of a trajectory (matplotlib, imported only when one is drawn):
hinge angles and rates, one row per effector (like the paper's Figs. 9,
12), hub attitude, rates and controller torque (Figs. 10, 13),
conservation (Fig. B1) and the motor torques commanded against applied
(wheels with limits).  Units: angles deg, rates deg/s (wheel speeds also
rpm), torques N m, time s; every line carries its DOF label."""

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


RPM_PER_DEG_S = 60.0 / 360.0


def _is_spin(label: str) -> bool:
    """A wheel's spin DOF (components name them ``rw1.spin``, ``cmg.wheel``):
    its angle and rate dwarf every other hinge's, so it gets a row of its own."""
    return label.endswith((".spin", ".wheel"))


def hinge_groups(traj: Trajectory) -> list[tuple[str, list[int]]]:
    """(title, DOF indices) of each row of the hinge figure: one per
    effector, its wheel spins apart, in DOF order."""
    out: dict[tuple[str, bool], list[int]] = {}
    for i, (name, label) in enumerate(zip(traj.dof_names, traj.labels)):
        chain = str(name).rsplit(".body[", 1)[0]
        out.setdefault((chain, _is_spin(label)), []).append(i)
    return [(f"{chain} wheel" if spin else chain, idx) for (chain, spin), idx in out.items()]


def _has_reference(traj: Trajectory, i: int) -> bool:
    """A commanded reference exists: a profile, a nonzero set point or a rate reference."""
    if traj.theta_ref is None:
        return False
    return bool(np.any(traj.theta_ref[:, i] != 0.0) or np.any(traj.theta_dot_ref[:, i] != 0.0))


def _short(label: str, chain: str) -> str:
    return label[len(chain) + 1:] if label.startswith(chain + ".") else label


def hinges_figure(traj: Trajectory, path) -> Path:
    """One row per effector (wheel spins in their own row): angles [deg] on
    the left, rates [deg/s, and rpm for wheels] on the right, each line
    labelled with its DOF label, references dashed where they exist."""
    plt = pyplot()
    groups = hinge_groups(traj)
    rows = max(len(groups), 1)
    fig, axes = plt.subplots(rows, 2, figsize=(12, 1.0 + 2.6 * rows), sharex=True, squeeze=False)
    if not groups:
        for ax in axes[0]:
            ax.text(0.5, 0.5, "no hinge degrees of freedom", ha="center", va="center",
                    transform=ax.transAxes)
    for (title, idx), (a1, a2) in zip(groups, axes):
        chain = title.split(":")[0]
        refs = [i for i in idx if _has_reference(traj, i)]
        for i in idx:
            label = _short(traj.labels[i], chain)
            line, = a1.plot(traj.t, np.degrees(traj.theta[:, i]), label=label)
            a2.plot(traj.t, np.degrees(traj.theta_dot[:, i]), color=line.get_color(), label=label)
        for i in refs:   # on top, in black, so a reference tracked exactly still shows
            ref = dict(color="k", ls=(0, (4, 3)), lw=0.9, zorder=3)
            a1.plot(traj.t, np.degrees(traj.theta_ref[:, i]), **ref,
                    label="reference" if i == refs[0] else None)
            a2.plot(traj.t, np.degrees(traj.theta_dot_ref[:, i]), **ref)
        dashed = " (dashed: references)" if refs else ""
        spin = title.endswith(" wheel")
        a1.set_title(f"{title} angle{dashed}" if spin else f"{title}: angles{dashed}", fontsize=10)
        a2.set_title(f"{title} speed{dashed}" if spin else f"{title}: rates{dashed}", fontsize=10)
        a1.set_ylabel("angle [deg]")
        a2.set_ylabel("rate [deg/s]")
        if spin:
            a2.secondary_yaxis("right", functions=(lambda x: x * RPM_PER_DEG_S,
                                                   lambda x: x / RPM_PER_DEG_S)).set_ylabel("[rpm]")
        ncol = 1 if len(idx) <= 6 else 2 if len(idx) <= 16 else 3
        a1.legend(loc="best", fontsize=7 if len(idx) > 6 else 8, ncol=ncol)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    return finish(fig, _title(traj, "hinge angles and rates, one row per effector"), path)


def _controller_torque(traj: Trajectory) -> bool:
    return traj.L_ctrl_B is not None and (traj.sigma_BR is not None or bool(np.any(traj.L_ctrl_B)))


def hub_figure(traj: Trajectory, path) -> Path:
    """Hub attitude (MRPs; the attitude error under a controller), hub rates
    [deg/s] and, with a controller, its torque [N m]: one panel each."""
    plt = pyplot()
    error = traj.sigma_BR is not None
    torque = _controller_torque(traj)
    n = 3 if torque else 2
    fig, axes = plt.subplots(n, 1, figsize=(10, 1.0 + 2.7 * n), sharex=True)
    sig = traj.sigma_BR if error else traj.sigma_BN
    for i in range(3):
        axes[0].plot(traj.t, sig[:, i], label=f"sigma_{i + 1}")
        axes[1].plot(traj.t, np.degrees(traj.omega_BN_B[:, i]), label=f"omega_{i + 1} (B frame)")
        if torque:
            axes[2].plot(traj.t, traj.L_ctrl_B[:, i], label=f"L_{i + 1} (B frame)")
    if error:
        axes[0].set_title("hub attitude error sigma_BR (MRP, relative to the controller's target)",
                          fontsize=10)
    else:
        axes[0].set_title("hub attitude sigma_BN (MRP)", fontsize=10)
    axes[0].set_ylabel("MRP [-]")
    axes[1].set_title("hub angular velocity omega_BN_B", fontsize=10)
    axes[1].set_ylabel("rate [deg/s]")
    if torque:
        axes[2].set_title("controller torque on the hub L_ctrl_B", fontsize=10)
        axes[2].set_ylabel("torque [N m]")
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    what = "hub attitude error, rates and controller torque" if torque else "hub attitude and rates"
    return finish(fig, _title(traj, what), path)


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
            ax.step(traj.t, traj.u_command[:, i], where="post", color="k", ls=(0, (4, 3)), lw=0.9,
                    zorder=3, label="commanded")   # on top: a command met exactly still shows
        ax.step(traj.t, traj.u_applied[:, i], where="post", color="C0", label="applied")
        ax.set_ylabel(f"{traj.labels[i]}\ntorque [N m]", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    return finish(fig, _title(traj, "motor torque, commanded and applied (after limits)"), path)


FIGURES = {"hinges.png": hinges_figure, "hub.png": hub_figure, "conservation.png": conservation_figure,
           "motors.png": motor_torques_figure}   # motors.png: only with a motorized DOF


def all_figures(traj: Trajectory, folder) -> list[Path]:
    """The figures of ``FIGURES`` this trajectory has into ``folder``
    (created when missing); each file is written whole or not at all, and a
    failure removes the ones this call wrote."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    try:
        for name, draw in FIGURES.items():
            if draw is motor_torques_figure and not motor_dofs(traj):
                continue
            out.append(draw(traj, folder / name))
    except BaseException:
        for p in out:
            p.unlink(missing_ok=True)
        raise
    return out
