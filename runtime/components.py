"""Components: thin setup layers over the one general spinning-body effector.

The paper's architecture (Sec. II, Fig. 6): one general N-DOF effector holds
all the mechanics; a component only turns its own parameters into that
effector's bodies.  Every builder here returns a ``derivation.model.Chain``
and nothing else: no component has equations of motion of its own, so each is
exactly as correct as the general effector it feeds.

Python: call the builders (``reaction_wheel``, ``hinged_panel``,
``dual_hinged_panel``, ``vscmg``, ``robotic_arm``, ``flexible_panel``) and put
the chains in a ``Model``; reference profiles attach to DOF names
(``arm.body[3]``) in ``Scenario.profiles``.

Scenario files: ``[[effector]]`` tables with ``type = "reaction_wheel"``
etc., read by ``scenario.readers`` (``docs/components-hook.md``); the keys of
each type are the builder's keyword arguments (docs/scenario-format.md), and
every table that holds one DOF's hinge inputs may carry that DOF's
``[...profile]`` table.  This module reads no files.

Per-DOF hinge inputs are the general effector's ``derivation.model.Hinge``
(docs/scenario-format.md, conventions); the parts below that sit on a hinge extend it with
their own parameters, and a body built from a part takes it as its hinge.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from .derivation.model import (
    Actuator,
    Body,
    Chain,
    Hinge,
    ModelError,
    as_matrix33,
    as_scalar,
    as_vector3,
    check_dcm,
    check_inertia,
    check_unit_axis,
)

ZERO3 = (0.0, 0.0, 0.0)
ZERO33 = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
EYE3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
X_HAT, Y_HAT, Z_HAT = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)


# ---------------------------------------------------------------------------
# Parameters of one DOF and of the parts that components are made of
# ---------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Axis(Hinge):
    """One axis of a robotic-arm joint: the unit spin axis, in the frame the
    joint's previous axes have turned (the joint frame for its first axis)."""

    s_hat_S: Sequence[float]


@dataclass(frozen=True, kw_only=True)
class Link:
    """One rigid link of a robotic arm and the joint that carries it.

    ``r_SP_P``: the joint point relative to the previous joint point (to B for
    the first link), in the previous link's frame (B for the first);
    ``dcm_S0P``: the joint frame relative to that frame; ``axes``: the joint's
    1-3 axes in order.  Mass properties about the link's CoM ``r_ScS_S``
    (from the joint point), in the link frame."""

    mass: float
    I_Sc_S: Sequence[Sequence[float]]
    r_ScS_S: Sequence[float]
    r_SP_P: Sequence[float]
    axes: Sequence[Axis]
    dcm_S0P: Sequence[Sequence[float]] = EYE3


@dataclass(frozen=True, kw_only=True)
class Panel(Hinge):
    """One rigid panel on a hinge.  Its frame is the hinge frame at zero
    angle; the hinge axis is its y axis and its CoM lies a distance ``d``
    along -x (Basilisk's hinged-rigid-body convention)."""

    mass: float
    I_Sc_S: Sequence[Sequence[float]]
    d: float


@dataclass(frozen=True, kw_only=True)
class Wheel(Hinge):
    """A spinning wheel: axial inertia ``J_s`` and transverse ``J_t`` about
    its CoM, static imbalance as the CoM offset ``com_offset`` along the wheel
    frame's w2 (Basilisk's U_s = mass * com_offset), dynamic imbalance as the
    product of inertia J_13 = ``product_of_inertia`` (Basilisk's U_d).
    ``theta_dot`` is the wheel speed relative to its carrier (Omega),
    ``u_motor`` the motor torque, ``c`` an optional viscous friction,
    ``actuator`` the motor's limits and Coulomb/Stribeck friction."""

    mass: float
    J_s: float
    J_t: float
    com_offset: float = 0.0
    product_of_inertia: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Gimbal(Hinge):
    """The gimbal structure of a VSCMG (massless by default), its mass
    properties about its CoM ``r_ScS_S`` from the gimbal pivot, gimbal frame."""

    mass: float = 0.0
    I_Sc_S: Sequence[Sequence[float]] = ZERO33
    r_ScS_S: Sequence[float] = ZERO3


# ---------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------


def box_inertia(mass: float, size: Sequence[float]) -> np.ndarray:
    """Inertia about its CoM of a homogeneous box with edges ``size = [lx, ly,
    lz]`` along its axes: I_xx = m (ly^2 + lz^2) / 12 etc.  (Written in this
    order so Table 7's values come out exactly in floating point.)"""
    lx, ly, lz = (float(v) for v in size)
    return np.diag([
        mass * (ly * ly + lz * lz) / 12.0,
        mass * (lx * lx + lz * lz) / 12.0,
        mass * (lx * lx + ly * ly) / 12.0,
    ])


def wheel_frame(spin_axis, transverse_hint, where: str) -> np.ndarray:
    """[W P]: rows w1 = the unit spin axis, w2 = the part of the hint normal
    to w1 (or a fixed normal direction without a hint), w3 = w1 x w2."""
    w1 = as_vector3(spin_axis, where)
    check_unit_axis(w1, where)
    if transverse_hint is None:
        # the basis vector least aligned with w1 gives a well-conditioned normal
        hint = np.eye(3)[int(np.argmin(np.abs(w1)))]
    else:
        hint = as_vector3(transverse_hint, where.rsplit(".", 1)[0] + ".transverse_axis_B")
    w2 = hint - (hint @ w1) * w1
    norm = float(np.linalg.norm(w2))
    if norm < 1e-9:
        raise ModelError(where.rsplit(".", 1)[0] + ".transverse_axis_B",
                         "must not be parallel to the spin axis")
    w2 = w2 / norm
    return np.array([w1, w2, np.cross(w1, w2)])


def _number(value, where: str, low: float | None = None, strict: bool = False) -> float:
    x = as_scalar(value, where)
    if low is not None and (x <= low if strict else x < low):
        raise ModelError(where, f"must be {'>' if strict else '>='} {low}, got {x}")
    return x


def _inertia(value, where: str) -> np.ndarray:
    I = as_matrix33(value, where)
    check_inertia(I, where, definite=False)
    return I


def _dcm(value, where: str) -> np.ndarray:
    C = as_matrix33(value, where)
    check_dcm(C, where)
    return C


def _wheel_body(wheel: Wheel, r_SP_P, dcm_S0P, where: str, label: str = "") -> Body:
    """The wheel spins about the first axis of its frame (its dcm_S0P)."""
    J_s = _number(wheel.J_s, f"{where}.J_s", 0.0, strict=True)
    J_t = _number(wheel.J_t, f"{where}.J_t", 0.0)
    J13 = as_scalar(wheel.product_of_inertia, f"{where}.product_of_inertia")
    I_W = np.array([[J_s, 0.0, J13], [0.0, J_t, 0.0], [J13, 0.0, J_t]])
    check_inertia(I_W, f"{where}.product_of_inertia", definite=False)
    return Body(mass=_number(wheel.mass, f"{where}.mass", 0.0), I_Sc_S=I_W,
                r_ScS_S=(0.0, as_scalar(wheel.com_offset, f"{where}.com_offset"), 0.0),
                r_SP_P=r_SP_P, s_hat_S=X_HAT, dcm_S0P=dcm_S0P, hinge=wheel, where=where,
                label=label)


def _panel_body(panel: Panel, r_SP_P, dcm_S0P, where: str, label: str = "") -> Body:
    return Body(mass=_number(panel.mass, f"{where}.mass", 0.0),
                I_Sc_S=_inertia(panel.I_Sc_S, f"{where}.I_Sc_S"),
                r_ScS_S=(-as_scalar(panel.d, f"{where}.d"), 0.0, 0.0), r_SP_P=r_SP_P,
                s_hat_S=Y_HAT, dcm_S0P=dcm_S0P, hinge=panel, where=where, label=label)


def _massless_body(s_hat_S, r_SP_P, dcm_S0P, hinge: Hinge, where: str) -> Body:
    """The intermediate axis of a multi-DOF joint: it only carries a frame."""
    return Body(mass=0.0, I_Sc_S=ZERO33, r_ScS_S=ZERO3, r_SP_P=r_SP_P, s_hat_S=s_hat_S,
                dcm_S0P=dcm_S0P, hinge=hinge, where=where)


# ---------------------------------------------------------------------------
# Components
# ---------------------------------------------------------------------------


def reaction_wheel(name: str, *, wheel: Wheel, spin_axis_B, r_WB_B=ZERO3,
                   transverse_axis_B=None) -> Chain:
    """A (possibly imbalanced) reaction wheel at ``r_WB_B`` spinning about the
    unit ``spin_axis_B`` (B components).  Wheel frame W: w1 the spin axis,
    w2 ``transverse_axis_B`` made normal to w1 (the direction of the static
    imbalance; any normal by default), w3 = w1 x w2."""
    dcm_WB = wheel_frame(spin_axis_B, transverse_axis_B, f"{name}.spin_axis_B")
    return Chain(name, (_wheel_body(wheel, as_vector3(r_WB_B, f"{name}.r_WB_B"), dcm_WB, name,
                                    f"{name}.spin"),))


def hinged_panel(name: str, *, panel: Panel, r_HB_B, dcm_HB=EYE3) -> Chain:
    """A rigid panel on one hinge at ``r_HB_B`` (B components), hinge frame
    ``dcm_HB = [H B]``: hinge axis h2, CoM a distance ``panel.d`` along -h1."""
    return Chain(name, (_panel_body(panel, as_vector3(r_HB_B, f"{name}.r_HB_B"),
                                    _dcm(dcm_HB, f"{name}.dcm_HB"), name, f"{name}.hinge"),))


def dual_hinged_panel(name: str, *, panels: Sequence[Panel], l1: float, r_H1B_B,
                      dcm_H1B=EYE3) -> Chain:
    """Two panels in series (Basilisk's dual-hinged rigid body): panel 1
    hinged to the hub at ``r_H1B_B`` with hinge frame ``dcm_H1B``; panel 2
    hinged to panel 1 a distance ``l1`` along panel 1's -x axis, its hinge
    frame aligned with panel 1's.  Both hinge axes are the panels' y."""
    if len(panels) != 2:
        raise ModelError(f"{name}.panel", f"a dual-hinged panel has exactly 2 panels, got {len(panels)}")
    l1 = _number(l1, f"{name}.l1", 0.0)
    first = _panel_body(panels[0], as_vector3(r_H1B_B, f"{name}.r_H1B_B"),
                        _dcm(dcm_H1B, f"{name}.dcm_H1B"), f"{name}.panel[1]")
    second = _panel_body(panels[1], (-l1, 0.0, 0.0), EYE3, f"{name}.panel[2]")
    return Chain(name, (first, second))


def _with_law(part, law: str):
    """part with its actuator following law (a VSCMG's parts follow Basilisk's
    VSCMGStateEffector)."""
    if not isinstance(part.actuator, Actuator):
        return part  # None, or what the body's check reports
    return replace(part, actuator=replace(part.actuator, law=law))


def vscmg(name: str, *, gimbal: Gimbal, wheel: Wheel, r_GB_B, gimbal_axis_B, spin_axis_B,
          r_WG_G=ZERO3) -> Chain:
    """A variable-speed control-moment gyroscope: the gimbal turns about the
    unit ``gimbal_axis_B`` through its pivot ``r_GB_B``; the wheel, at
    ``r_WG_G`` from the pivot (gimbal frame), spins about ``spin_axis_B``
    (its direction at zero gimbal angle, normal to the gimbal axis).

    Gimbal frame G: g_s = spin axis, g_t = g_g x g_s, g_g = gimbal axis; the
    wheel frame is G at zero wheel angle, so the static imbalance lies along
    g_t.  DOFs: gimbal angle (``gimbal.theta``), wheel angle (``wheel.theta``,
    speed ``wheel.theta_dot``)."""
    g_g = as_vector3(gimbal_axis_B, f"{name}.gimbal_axis_B")
    check_unit_axis(g_g, f"{name}.gimbal_axis_B")
    g_s = as_vector3(spin_axis_B, f"{name}.spin_axis_B")
    check_unit_axis(g_s, f"{name}.spin_axis_B")
    if abs(float(g_s @ g_g)) > 1e-9:
        raise ModelError(f"{name}.spin_axis_B", "must be normal to the gimbal axis")
    dcm_GB = np.array([g_s, np.cross(g_g, g_s), g_g])
    gimbal, wheel = _with_law(gimbal, "vscmg_gimbal"), _with_law(wheel, "vscmg_wheel")
    gw = f"{name}.gimbal"
    gimbal_body = Body(mass=_number(gimbal.mass, f"{gw}.mass", 0.0),
                       I_Sc_S=_inertia(gimbal.I_Sc_S, f"{gw}.I_Sc_S"),
                       r_ScS_S=as_vector3(gimbal.r_ScS_S, f"{gw}.r_ScS_S"),
                       r_SP_P=as_vector3(r_GB_B, f"{name}.r_GB_B"), s_hat_S=Z_HAT,
                       dcm_S0P=dcm_GB, hinge=gimbal, where=gw)
    wheel_body = _wheel_body(wheel, as_vector3(r_WG_G, f"{name}.r_WG_G"), EYE3, f"{name}.wheel")
    return Chain(name, (gimbal_body, wheel_body))


def robotic_arm(name: str, *, links: Sequence[Link]) -> Chain:
    """A serial arm.  A joint of m axes is m bodies: m - 1 massless
    intermediate bodies at the joint point, then the link on the last axis
    (Sec. VI.A: a massless pitch body about x, then the link about z).
    Bodies in order: link 1's axes, link 2's axes, ..."""
    if len(links) == 0:
        raise ModelError(f"{name}.link", "an arm needs at least one link")
    bodies = []
    for i, link in enumerate(links, start=1):
        lw = f"{name}.link[{i}]"
        axes = tuple(link.axes)
        if not 1 <= len(axes) <= 3:
            raise ModelError(f"{lw}.axis", f"a joint has 1 to 3 axes, got {len(axes)}")
        mass = _number(link.mass, f"{lw}.mass", 0.0)
        I = _inertia(link.I_Sc_S, f"{lw}.I_Sc_S")
        r_ScS_S = as_vector3(link.r_ScS_S, f"{lw}.r_ScS_S")
        r_joint = as_vector3(link.r_SP_P, f"{lw}.r_SP_P")
        dcm_joint = _dcm(link.dcm_S0P, f"{lw}.dcm_S0P")
        for j, axis in enumerate(axes, start=1):
            aw = f"{lw}.axis[{j}]"
            # the joint's later axes sit at the same point, in the turned frame
            r_SP_P, dcm_S0P = (r_joint, dcm_joint) if j == 1 else (ZERO3, EYE3)
            s_hat = as_vector3(axis.s_hat_S, f"{aw}.s_hat_S")
            if j < len(axes):
                bodies.append(_massless_body(s_hat, r_SP_P, dcm_S0P, axis, aw))
            else:
                bodies.append(Body(mass=mass, I_Sc_S=I, r_ScS_S=r_ScS_S, r_SP_P=r_SP_P,
                                   s_hat_S=s_hat, dcm_S0P=dcm_S0P, hinge=axis, where=aw))
    return Chain(name, tuple(bodies))


def _per_subpanel(value, n: int, where: str) -> list[float]:
    """One number for every subpanel, or a list of n numbers."""
    if isinstance(value, (list, tuple, np.ndarray)):
        if len(value) != n:
            raise ModelError(where, f"expected one value per subpanel ({n}), got {len(value)}")
        return [as_scalar(v, f"{where}[{i + 1}]") for i, v in enumerate(value)]
    return [as_scalar(value, where)] * n


def flexible_panel(name: str, *, length: float, width: float, thickness: float,
                   mass: float, n_subpanels: int, r_HB_B, dcm_HB=EYE3,
                   k_bending=0.0, c_bending=0.0, k_torsion=0.0, c_torsion=0.0,
                   theta_bending=0.0, theta_dot_bending=0.0,
                   theta_torsion=0.0, theta_dot_torsion=0.0) -> Chain:
    """A homogeneous rectangular panel (``length`` along the hinge frame's y,
    ``width`` along x, ``thickness`` along z) cut into ``n_subpanels`` equal
    rigid plates in series, the lumped-mass model of Sec. VI.B.

    Each subpanel is two bodies: a massless body bending about x at the
    subpanel's root edge, then the plate twisting about y.  The first root
    is at ``r_HB_B`` with hinge frame ``dcm_HB``, the next ones
    ``length / n`` further along y; each plate has mass ``mass / n``, its CoM
    half a subpanel out along y and the box inertia of a ``width x length/n x
    thickness`` plate.  Springs and dampers (k_bending, c_bending,
    k_torsion, c_torsion), initial angles and rates: one number for all
    subpanels or one per subpanel, root first (``analysis.mode_fit`` solves
    for per-subpanel bending springs and dampers from target modes).  DOF order: bending 1,
    torsion 1, bending 2, torsion 2, ..."""
    w = name
    if isinstance(n_subpanels, bool) or not isinstance(n_subpanels, (int, np.integer)) \
            or n_subpanels < 1:
        raise ModelError(f"{w}.n_subpanels", f"expected a positive integer, got {n_subpanels!r}")
    n = int(n_subpanels)
    length = _number(length, f"{w}.length", 0.0, strict=True)
    width = _number(width, f"{w}.width", 0.0, strict=True)
    thickness = _number(thickness, f"{w}.thickness", 0.0)
    mass = _number(mass, f"{w}.mass", 0.0, strict=True)
    r_root = as_vector3(r_HB_B, f"{w}.r_HB_B")
    dcm_root = _dcm(dcm_HB, f"{w}.dcm_HB")
    k_b, c_b, k_t, c_t = ([_number(v, f"{w}.{key}[{i + 1}]" if np.ndim(value) else f"{w}.{key}", 0.0)
                           for i, v in enumerate(_per_subpanel(value, n, f"{w}.{key}"))]
                          for key, value in (("k_bending", k_bending), ("c_bending", c_bending),
                                             ("k_torsion", k_torsion), ("c_torsion", c_torsion)))
    th_b = _per_subpanel(theta_bending, n, f"{w}.theta_bending")
    thd_b = _per_subpanel(theta_dot_bending, n, f"{w}.theta_dot_bending")
    th_t = _per_subpanel(theta_torsion, n, f"{w}.theta_torsion")
    thd_t = _per_subpanel(theta_dot_torsion, n, f"{w}.theta_dot_torsion")

    m_sub, l_sub = mass / n, length / n
    I_sub = box_inertia(m_sub, (width, l_sub, thickness))
    bodies = []
    for i in range(n):
        sw = f"{w}.subpanel[{i + 1}]"
        root, dcm = (r_root, dcm_root) if i == 0 else ((0.0, l_sub, 0.0), EYE3)
        bend = Hinge(theta=th_b[i], theta_dot=thd_b[i], k=k_b[i], c=c_b[i])
        twist = Hinge(theta=th_t[i], theta_dot=thd_t[i], k=k_t[i], c=c_t[i])
        bodies.append(_massless_body(X_HAT, root, dcm, bend, f"{sw}.bending"))
        bodies.append(Body(mass=m_sub, I_Sc_S=I_sub, r_ScS_S=(0.0, l_sub / 2.0, 0.0),
                           r_SP_P=ZERO3, s_hat_S=Y_HAT, hinge=twist, where=f"{sw}.torsion"))
    return Chain(name, tuple(bodies))
