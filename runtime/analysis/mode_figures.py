"""Drawings of mode shapes (``kanechain modes --plot``): each chain as lines
through its hinge points and centers of mass, at rest and deflected by
plus and minus the mode, in three orthographic views of the hub frame B.

Each body with mass is also drawn as the three axes of its equivalent
uniform box (the box with the same mass and inertia about the CoM: half
extents a_k = sqrt(3 (I_1 + I_2 + I_3 - 2 I_k) / (2 m)) along its principal
axes), so a twist about the line of hinges shows too: for a subpanel these
are its width, length and thickness.  The points come from the one forward
pass of the chain kinematics (``derivation.model.chain_partials``) at the
deflected angles, and a free
hub's part of the mode moves the whole drawing rigidly (B displaced, the
picture turned by the hub's rotation vector).  The amplitude moves the
drawing's farthest-moving point (a CoM or box corner) by
``REACH`` times the drawing's size at rest (its largest distance from B),
or turns a body by ``TURN``, whichever is smaller: a fixed angle per hinge
would curl a finely lumped panel into a circle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..derivation.model import chain_partials
from ..scenario import Scenario
from .modes import Modes
from .needs_scipy import Rotation
from .plotting import finish, pyplot

REACH = 0.2        # the largest point displacement drawn, relative to the drawing's size
TURN = 0.25        # rad, the largest rotation of a body drawn (the mode stays visibly linear)
MAX_DRAWN = 12     # figures for at most the first (slowest) this many modes
VIEWS = (("y", "z", "seen from +x"), ("x", "z", "seen from -y"), ("x", "y", "seen from +z"))
AXIS = {"x": 0, "y": 1, "z": 2}


def box_axes(m: float, I: np.ndarray, r_c: np.ndarray) -> np.ndarray:
    """The equivalent box's three axes through the CoM r_c, as (3, 2, 3) segments."""
    moments, axes = np.linalg.eigh(I)
    half = np.sqrt(np.maximum(1.5 * (moments.sum() - 2.0 * moments) / m, 0.0))
    return np.stack([[r_c - h * a, r_c + h * a] for h, a in zip(half, axes.T)])


def chain_points(scenario: Scenario, theta) -> list[tuple[np.ndarray, np.ndarray, list]]:
    """Per chain: (B, its hinge points..., the last CoM) as the drawn line,
    the CoMs of its massive bodies and their box axes, B components."""
    out = []
    off = scenario.model.offsets
    for k, chain in enumerate(scenario.model.chains):
        p = chain_partials(chain, np.asarray(theta[off[k]:off[k + 1]], float))
        line = np.vstack([np.zeros((1, 3)), p.r_S, p.r_Sc[-1:]])
        heavy = np.flatnonzero(p.m > 0.0)
        boxes = np.array([box_axes(p.m[j], p.I[j], p.r_Sc[j]) for j in heavy]).reshape(-1, 2, 3)
        out.append((line, p.r_Sc[heavy], boxes))
    return out


def amplitude(scenario: Scenario, modes: Modes, r: int, dofs) -> float:
    """The multiple of the mode's real part that moves the farthest-moving
    point (a CoM or box corner) by REACH times the drawing's size at rest,
    or turns a body by TURN if that is smaller.  Displacements and turns are
    the mode's linear ones, from the partial velocities: body j turns by
    W_j x + phi and its point p moves by V_j x + (W_j x) x (p - r_Sc_j)
    + x_B + phi x p (phi, x_B: a free hub's part)."""
    x = modes.shapes[r].real
    theta = np.array([b.hinge.theta for b in scenario.bodies()])
    angles = np.zeros(len(theta))
    angles[list(dofs)] = x[modes.n_hub:]
    x_B, phi = (x[0:3], x[3:6]) if modes.n_hub else (np.zeros(3), np.zeros(3))
    size = reach = turn = 0.0
    off = scenario.model.offsets
    for k, chain in enumerate(scenario.model.chains):
        p = chain_partials(chain, theta[off[k]:off[k + 1]])
        xk = angles[off[k]:off[k + 1]]
        for j in np.flatnonzero(p.m > 0.0):
            pts = box_axes(p.m[j], p.I[j], p.r_Sc[j]).reshape(-1, 3)
            move = (p.V[j].T @ xk + np.cross(p.W[j].T @ xk, pts - p.r_Sc[j])
                    + x_B + np.cross(phi, pts))
            size = max(size, float(np.max(np.linalg.norm(pts, axis=1))))
            reach = max(reach, float(np.max(np.linalg.norm(move, axis=1))))
            turn = max(turn, float(np.linalg.norm(p.W[j].T @ xk + phi)))
    scales = [REACH * size / reach if reach > 0.0 else np.inf, TURN / turn if turn > 0.0 else np.inf]
    return min(scales) if np.isfinite(min(scales)) else 0.0


def _deflected(scenario: Scenario, modes: Modes, r: int, scale: float, dofs):
    """The drawing's points with the mode's real part times ``scale`` added."""
    x = scale * modes.shapes[r].real
    theta = np.array([b.hinge.theta for b in scenario.bodies()])
    theta[list(dofs)] += x[modes.n_hub:]
    pts = chain_points(scenario, theta)
    if modes.n_hub:
        turn = Rotation.from_rotvec(x[3:6])
        pts = [(x[0:3] + turn.apply(line), x[0:3] + turn.apply(com),
                x[0:3] + turn.apply(boxes.reshape(-1, 3)).reshape(boxes.shape))
               for line, com, boxes in pts]
    return pts


def mode_figure(scenario: Scenario, modes: Modes, r: int, dofs, path) -> Path:
    plt = pyplot()
    rest = chain_points(scenario, [b.hinge.theta for b in scenario.bodies()])
    a = amplitude(scenario, modes, r, dofs)
    plus, minus = (_deflected(scenario, modes, r, s * a, dofs) for s in (1.0, -1.0))
    # the hub as its equivalent box too, moved rigidly by a free hub's part of the mode
    hub = scenario.model.hub
    at_rest = box_axes(hub.mass, hub.I_Bc_B, hub.r_BcB_B)
    hubs = [at_rest]
    for sign in (1.0, -1.0):
        x = sign * a * modes.shapes[r].real
        if modes.n_hub:
            turned = Rotation.from_rotvec(x[3:6]).apply(at_rest.reshape(-1, 3)).reshape(at_rest.shape)
            hubs.append(x[0:3] + turned)
        else:
            hubs.append(at_rest)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.8))
    for ax, (h, v, seen) in zip(axes, VIEWS):
        i, j = AXIS[h], AXIS[v]
        ax.plot([0.0], [0.0], "ks", ms=7, label="hub point B at rest")
        for k, ((l0, c0, b0), (lp, cp, bp), (lm, cm, bm)) in enumerate(zip(rest, plus, minus)):
            color = f"C{k}"
            ax.plot(l0[:, i], l0[:, j], "-", color="0.6", lw=1.5, zorder=1,
                    label="at rest" if k == 0 else None)
            ax.plot(lp[:, i], lp[:, j], "-o", color=color, lw=2.0, ms=3,
                    label=f"{scenario.model.chains[k].name}, +mode")
            ax.plot(lm[:, i], lm[:, j], "--o", color=color, lw=1.2, ms=2, alpha=0.6,
                    label=f"{scenario.model.chains[k].name}, -mode")
            for boxes, style, width, alpha in ((b0, "-", 0.8, 0.5), (bp, "-", 1.0, 0.9),
                                               (bm, "--", 0.8, 0.5)):
                for seg in boxes:
                    ax.plot(seg[:, i], seg[:, j], style, lw=width, alpha=alpha,
                            color="0.6" if boxes is b0 else color)
            for com in (cp, cm):
                ax.plot(com[:, i], com[:, j], "o", mfc="white", mec=color, ms=5, lw=0)
        for hub, style, alpha in zip(hubs, ("-", "-", "--"), (0.5, 0.9, 0.5)):
            for seg in hub:
                ax.plot(seg[:, i], seg[:, j], style, color="k", lw=1.2, alpha=alpha)
        if modes.n_hub:
            for sign in (1.0, -1.0):
                b = sign * a * modes.shapes[r].real[0:3]
                ax.plot([b[i]], [b[j]], "ks", mfc="none", ms=7)
        ax.set_xlabel(f"{h} [m] (B frame)")
        ax.set_ylabel(f"{v} [m]")
        ax.set_title(seen, fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
    name = f"{scenario.name}: " if scenario.name else ""
    title = (f"{name}mode {r + 1}, omega_n = {modes.omega_n[r]:.5g} rad/s "
             f"({modes.frequency_hz[r]:.5g} Hz), zeta = {modes.zeta[r]:.4g}, hub {modes.hub}\n"
             f"drawn with the largest hinge deflection {np.degrees(a * np.max(np.abs(modes.shapes[r].real[modes.n_hub:]))):.3g} deg; "
             "dots: hinge points, open circles: centers of mass, crosses: body extents (black: the hub)")
    return finish(fig, title, path)


def figure_names(modes: Modes) -> list[str]:
    """The files ``mode_figures`` writes: mode_01.png, ... for the first MAX_DRAWN modes."""
    return [f"mode_{r + 1:02d}.png" for r in range(min(MAX_DRAWN, len(modes.omega_n)))]


def mode_figures(scenario: Scenario, modes: Modes, dofs, folder) -> list[Path]:
    """The drawings of ``figure_names`` in ``folder`` (created)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [mode_figure(scenario, modes, r, dofs, folder / name)
            for r, name in enumerate(figure_names(modes))]
