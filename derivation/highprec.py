"""High-precision Kane model: the accelerations of a hub and its chains in
40-digit arithmetic (mpmath), independent of the backsubstitution recursion.

This is the yardstick for the accuracy of the compiled kernels: where the
NumPy reference (reference.py) rounds like the kernels do, this evaluates the
same physics with ~25 more digits than a double carries, so the difference
kernel - highprec is the kernel's own rounding error.

It shares no formula with the BSM path beyond the definitions: the
velocity-product accelerations come from the elementary point/frame recursion
(not Eqs. 26, 30), the equations of motion are Kane's equations assembled
from the partial-velocity table (Table 2, with the sign of ERRATA.md row 1:
``v_r = s_j x r_{Sc_i/S_j}``) into the full (6+n) x (6+n) mass matrix, and
the generalized accelerations come from one LU solve of the whole system
(no effector solves, no Schur complement, no backsubstitution).

Conventions as in reference.py: everything in hub-frame B components; the
unknowns are ``rddot_BN_B`` (inertial acceleration of B), ``omegadot_BN_B``
and ``theta_ddot``; ``F_B`` acts at B, ``L_B`` is a torque about B, ``u`` the
hinge torques.  The hub is body 0 with its CoM at ``r_BcB_B``.  Locked hinges
are refused (their reaction is not part of this model).

Every float input and parameter is converted exactly (``mpf(float)``); only
cos, sin and the arithmetic round, at 40 digits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from mpmath import mp, mpf

from .model import Body, Chain, Hub, Model

DPS = 40

Vec = list  # three mpf
Mat = list  # three rows of three mpf


# --- exact conversion and 3-vector algebra on lists of mpf ------------------

def to_vec(x) -> Vec:
    return [mpf(float(a)) for a in np.asarray(x, float).reshape(3)]


def to_mat(x) -> Mat:
    return [[mpf(float(a)) for a in row] for row in np.asarray(x, float).reshape(3, 3)]


def zeros() -> Vec:
    return [mpf(0), mpf(0), mpf(0)]


def identity() -> Mat:
    return [[mpf(1) if i == j else mpf(0) for j in range(3)] for i in range(3)]


def add(a: Vec, b: Vec) -> Vec:
    return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]


def sub(a: Vec, b: Vec) -> Vec:
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def scale(k, a: Vec) -> Vec:
    return [k * a[0], k * a[1], k * a[2]]


def dot(a: Vec, b: Vec):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def matvec(A: Mat, x: Vec) -> Vec:
    return [dot(row, x) for row in A]


def transpose(A: Mat) -> Mat:
    return [[A[j][i] for j in range(3)] for i in range(3)]


def matmul(A: Mat, B: Mat) -> Mat:
    Bt = transpose(B)
    return [[dot(row, col) for col in Bt] for row in A]


def tilde(v: Vec) -> Mat:
    z = mpf(0)
    return [[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]]


def prv_dcm(s: Vec, theta) -> Mat:
    """[S_i S_i0] = cos I - sin [s~] + (1 - cos) s s^T (the spec's convention)."""
    c, sn = mp.cos(theta), mp.sin(theta)
    st = tilde(s)
    return [[(c if i == j else 0) - sn * st[i][j] + (1 - c) * s[i] * s[j] for j in range(3)]
            for i in range(3)]


# --- kinematics --------------------------------------------------------------

@dataclass
class BodyKinematics:
    """One body at the current state, B components; the accelerations are the
    velocity-product parts (rddot_B = omegadot_B = theta_ddot = 0)."""

    mass: mpf
    I_c: Mat            # [B S] I_Sc_S [S B], about the CoM
    r_S: Vec            # hinge point r_{S_i/B} (B itself for the hub)
    r_Sc: Vec           # CoM r_{Sc_i/B}
    s: Vec | None       # spin axis s_i (None for the hub)
    omega: Vec          # omega_{S_i/N}
    acc_bias: Vec       # rddot_{Sc_i/N}
    alpha_bias: Vec     # omegadot_{S_i/N}
    dof: int | None     # index of its hinge in the stacked theta (None for the hub)
    parent: "BodyKinematics | None"  # inboard body of the same chain, None for body 1


def hub_kinematics(hub: Hub, omega_B: Vec) -> BodyKinematics:
    r_Bc = to_vec(hub.r_BcB_B)
    acc = cross(omega_B, cross(omega_B, r_Bc))  # centripetal only: B does not accelerate here
    return BodyKinematics(mpf(float(hub.mass)), to_mat(hub.I_Bc_B), zeros(), r_Bc, None,
                          omega_B, acc, zeros(), None, None)


def body_frame(body: Body, dcm_BP: Mat, theta) -> Mat:
    """[B S_i] = [B P] [S_i P]^T with [S_i P] = [S_i S_i0] [S_i0 P]."""
    dcm_SP = matmul(prv_dcm(to_vec(body.s_hat_S), theta), to_mat(body.dcm_S0P))
    return matmul(dcm_BP, transpose(dcm_SP))


def chain_kinematics(chain: Chain, theta, theta_dot, omega_B: Vec, first_dof: int) -> list[BodyKinematics]:
    """Positions, rates and velocity-product accelerations body by body from
    the hub outwards, by the rigid-body point and frame rules:
    hinge i is fixed in its parent, s_i is fixed in its parent (so its
    inertial rate is omega_P x s_i), the CoM is fixed in body i."""
    out = []
    dcm_BP, r_P = identity(), zeros()
    omega_P, alpha_P, acc_P = omega_B, zeros(), zeros()  # hub frame; rddot_B = omegadot_B = 0
    parent = None
    for i, body in enumerate(chain.bodies):
        th, thd = mpf(float(theta[i])), mpf(float(theta_dot[i]))
        d = matvec(dcm_BP, to_vec(body.r_SP_P))           # r_{S_i/S_{i-1}}, fixed in the parent
        r_S = add(r_P, d)
        dcm_BS = body_frame(body, dcm_BP, th)
        s = matvec(dcm_BS, to_vec(body.s_hat_S))
        c = matvec(dcm_BS, to_vec(body.r_ScS_S))          # r_{Sc_i/S_i}, fixed in body i
        r_Sc = add(r_S, c)
        I_c = matmul(matmul(dcm_BS, to_mat(body.I_Sc_S)), transpose(dcm_BS))
        omega = add(omega_P, scale(thd, s))
        alpha = add(alpha_P, cross(omega_P, scale(thd, s)))
        acc_S = add(acc_P, add(cross(alpha_P, d), cross(omega_P, cross(omega_P, d))))
        acc_Sc = add(acc_S, add(cross(alpha, c), cross(omega, cross(omega, c))))
        kin = BodyKinematics(mpf(float(body.mass)), I_c, r_S, r_Sc, s, omega, acc_Sc, alpha,
                             first_dof + i, parent)
        out.append(kin)
        dcm_BP, r_P, omega_P, alpha_P, acc_P, parent = dcm_BS, r_S, omega, alpha, acc_S, kin
    return out


def system_kinematics(model: Model, omega_BN_B, theta, theta_dot) -> list[BodyKinematics]:
    """The hub (body 0) followed by every chain's bodies."""
    _refuse_locked(model)
    omega_B = to_vec(omega_BN_B)
    bodies = [hub_kinematics(model.hub, omega_B)]
    off = model.offsets
    for k, chain in enumerate(model.chains):
        sl = slice(off[k], off[k + 1])
        bodies += chain_kinematics(chain, theta[sl], theta_dot[sl], omega_B, off[k])
    return bodies


def _refuse_locked(model: Model) -> None:
    for chain in model.chains:
        for body in chain.bodies:
            if body.hinge.locked:
                raise ValueError(f"{body.where}: highprec does not model locked hinges")


# --- Kane's equations ----------------------------------------------------------

def partial_velocities(kin: BodyKinematics) -> list[tuple[int, Vec, Vec]]:
    """Table 2: the nonzero columns (r, v_r^{Sc_i}, omega_r^{S_i}) of one body.
    r = 0..2: rddot_B; 3..5: omegadot_B; 6 + dof_j for each hinge j at or
    inboard of the body in its chain."""
    e = identity()
    cols = [(k, e[k], zeros()) for k in range(3)]
    cols += [(3 + k, cross(e[k], kin.r_Sc), e[k]) for k in range(3)]  # columns of -[r~_{Sc_i/B}]
    j = kin if kin.s is not None else None
    while j is not None:
        cols.append((6 + j.dof, cross(j.s, sub(kin.r_Sc, j.r_S)), j.s))
        j = j.parent
    return cols


def kane_system(bodies: list[BodyKinematics], n: int):
    """Mass matrix M and velocity-product bias b of Kane's equations
    F_r + F*_r = 0, F*_r = -sum_i (m_i v_r . rddot_Sc_i + omega_r . (I_i omegadot_i
    + omega_i x I_i omega_i)), so that M udot + b = F."""
    size = 6 + n
    M = [[mpf(0)] * size for _ in range(size)]
    b = [mpf(0)] * size
    for kin in bodies:
        cols = partial_velocities(kin)
        I_w = [matvec(kin.I_c, w) for _, _, w in cols]
        torque = add(matvec(kin.I_c, kin.alpha_bias), cross(kin.omega, matvec(kin.I_c, kin.omega)))
        m_acc = scale(kin.mass, kin.acc_bias)
        for (r, v_r, w_r) in cols:
            row = M[r]
            m_v = scale(kin.mass, v_r)
            for (c, v_c, _), Iw_c in zip(cols, I_w):
                row[c] += dot(m_v, v_c) + dot(w_r, Iw_c)
            b[r] += dot(v_r, m_acc) + dot(w_r, torque)
    return M, b


def generalized_forces(F_B, L_B, u) -> list:
    """F_r: F_B at B has v_r = I for rows 1-3 and 0 elsewhere, L_B acts on the hub
    (omega_r = I for rows 4-6), hinge torque u_j acts +u s_j on body j and
    -u s_j on its parent, whose partial angular velocity for rate j is 0."""
    return to_vec(F_B) + to_vec(L_B) + [mpf(float(x)) for x in u]


def solve(M, rhs) -> list:
    x = mp.lu_solve(mp.matrix(M), mp.matrix(rhs))
    return [x[i] for i in range(len(rhs))]


@dataclass(frozen=True)
class HighPrecAccelerations:
    rddot_BN_B: np.ndarray      # floats, rounded from the exact values below
    omegadot_BN_B: np.ndarray
    theta_ddot: np.ndarray
    rddot_mp: list              # mpf, 40 digits
    omegadot_mp: list
    theta_ddot_mp: list
    mass_matrix: list           # Kane's (6+n) x (6+n) mass matrix, mpf; its theta block is M_theta (Eq. 48)


def accelerations(model: Model, omega_BN_B, theta, theta_dot, u=None,
                  F_B=(0.0, 0.0, 0.0), L_B=(0.0, 0.0, 0.0)) -> HighPrecAccelerations:
    """rddot_BN_B, omegadot_BN_B, theta_ddot from M udot = F - b at 40 digits."""
    n = model.n_total
    theta = np.asarray(theta, float).reshape(n)
    theta_dot = np.asarray(theta_dot, float).reshape(n)
    u = np.zeros(n) if u is None else np.asarray(u, float).reshape(n)
    with mp.workdps(DPS):
        bodies = system_kinematics(model, omega_BN_B, theta, theta_dot)
        M, b = kane_system(bodies, n)
        F = generalized_forces(F_B, L_B, u)
        x = solve(M, [F[r] - b[r] for r in range(6 + n)])
    floats = np.array([float(v) for v in x])
    return HighPrecAccelerations(floats[0:3], floats[3:6], floats[6:], x[0:3], x[3:6], x[6:], M)
