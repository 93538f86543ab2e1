"""NumPy reference of the recursive backsubstitution formulation.

This is the oracle the generated kernels are tested against: plain, literal,
one function per equation group of the paper, with the paper's summation forms
(O(N^2) and O(N^3) where the paper writes them so).  All vectors are in B-frame
components.  Where the printed text lost a subscript, the form here is the one
the SymPy derivation proves (see ERRATA.md): ``r_{S_i/...}`` in Eqs. 36-57
means ``r_{Sc_i/...}`` and ``[I_{S_i,S_i}]`` means ``[I_{S_i,Sc_i}]``.

Inputs: a ``Model``; per call the hub attitude is irrelevant (everything is in
B), so the state is ``omega_BN_B``, ``theta``, ``theta_dot``, plus the external
force ``F_B`` acting at B, the torque ``L_B`` about B and the hinge torques
``u``.  Outputs ``rddot_BN_B``, ``omegadot_BN_B`` and ``theta_ddot``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import Chain, Model


def tilde(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: tilde(a) @ b == a x b."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def prv_dcm(s: np.ndarray, theta: float) -> np.ndarray:
    """[S S0] for a rotation by theta about unit axis s (spec's DCM convention)."""
    c, sn = np.cos(theta), np.sin(theta)
    return c * np.eye(3) - sn * tilde(s) + (1.0 - c) * np.outer(s, s)


def mrp_to_dcm(sigma: np.ndarray) -> np.ndarray:
    """[BN] from the MRPs sigma_BN."""
    s2 = float(sigma @ sigma)
    st = tilde(sigma)
    return np.eye(3) + (8.0 * st @ st - 4.0 * (1.0 - s2) * st) / (1.0 + s2) ** 2


def mrp_rate(sigma: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """sigma_dot = 1/4 [(1 - s^2) I + 2 [s~] + 2 s s^T] omega."""
    s2 = float(sigma @ sigma)
    Bm = (1.0 - s2) * np.eye(3) + 2.0 * tilde(sigma) + 2.0 * np.outer(sigma, sigma)
    return 0.25 * Bm @ omega


@dataclass
class ChainPositions:
    """Where the bodies of one chain are at given hinge angles, B components (Eq. 17)."""

    s: np.ndarray          # (n,3) spin axes s_hat_i
    m: np.ndarray          # (n,) masses
    I: np.ndarray          # (n,3,3) [I_{S_i,Sc_i}] in B components
    r_S: np.ndarray        # (n,3) hinge points r_{S_i/B}
    r_Sc: np.ndarray       # (n,3) centers of mass r_{Sc_i/B}
    dcm_BS: np.ndarray     # (n,3,3) [B S_i]


@dataclass
class ChainKinematics(ChainPositions):
    """Per-body kinematic quantities of one chain, B components (Eqs. 17-30):
    the positions and frames, then the rates and acceleration biases."""

    omega_SB: np.ndarray   # (n,3) omega_{S_i/B}
    omega_SN: np.ndarray   # (n,3) omega_{S_i/N}
    rprime_Sc: np.ndarray  # (n,3) r'_{Sc_i/B}, B-frame derivative
    acc_bias: np.ndarray   # (n,3) rddot_{Sc_i/N} with rddot_B, omegadot_B, theta_ddot = 0
    alpha_bias: np.ndarray  # (n,3) omegadot_{S_i/N} with omegadot_B, theta_ddot = 0
    theta_dot: np.ndarray  # (n,)


def chain_positions(chain: Chain, theta) -> ChainPositions:
    """Hinge points, centers of mass, frames and inertias of every body of one
    chain (Eq. 17); no rates, so set-up code (the controller's inertia about B)
    need not pay for the velocity terms of ``chain_kinematics``."""
    n = chain.n
    theta = np.asarray(theta, float)
    s = np.zeros((n, 3)); m = np.zeros(n); I = np.zeros((n, 3, 3))
    r_S = np.zeros((n, 3)); r_Sc = np.zeros((n, 3)); dcm_BS = np.zeros((n, 3, 3))
    dcm_BP = np.eye(3)
    r_P = np.zeros(3)
    for i, body in enumerate(chain.bodies):
        # Eq. 17: hinge i is fixed in the parent frame
        r_S[i] = r_P + dcm_BP @ body.r_SP_P
        dcm_SP = prv_dcm(body.s_hat_S, theta[i]) @ body.dcm_S0P
        dcm_BS[i] = dcm_BP @ dcm_SP.T
        s[i] = dcm_BS[i] @ body.s_hat_S
        r_Sc[i] = r_S[i] + dcm_BS[i] @ body.r_ScS_S
        I[i] = dcm_BS[i] @ body.I_Sc_S @ dcm_BS[i].T
        m[i] = body.mass
        dcm_BP, r_P = dcm_BS[i], r_S[i]
    return ChainPositions(s, m, I, r_S, r_Sc, dcm_BS)


def chain_kinematics(chain: Chain, theta, theta_dot, omega_BN_B) -> ChainKinematics:
    """Positions (Eq. 17), velocities (Eqs. 22, 27) and the velocity-product
    parts of the accelerations (Eqs. 26, 30) of every body of one chain."""
    n = chain.n
    theta_dot = np.asarray(theta_dot, float)
    w = np.asarray(omega_BN_B, float)
    pos = chain_positions(chain, theta)
    s, m, I, r_S, r_Sc, dcm_BS = pos.s, pos.m, pos.I, pos.r_S, pos.r_Sc, pos.dcm_BS

    # Eq. 27
    omega_SB = np.zeros((n, 3))
    omega_PB = np.zeros(3)
    for i in range(n):
        omega_SB[i] = omega_PB + s[i] * theta_dot[i]
        omega_PB = omega_SB[i]
    omega_SN = omega_SB + w

    # Eq. 22: r'_{Sc_i/B} = sum_{j<=i} theta_dot_j s_j x r_{Sc_i/S_j}
    rprime_Sc = np.zeros((n, 3))
    for i in range(n):
        for j in range(i + 1):
            rprime_Sc[i] += theta_dot[j] * np.cross(s[j], r_Sc[i] - r_S[j])

    # Eq. 30 with omegadot_B = 0, theta_ddot = 0:
    #   -[omega_{S_i/B}~] omega_B - sum_j [omega_{S_i/S_j}~] omega_{S_j/S_{j-1}}
    alpha_bias = np.zeros((n, 3))
    for i in range(n):
        alpha_bias[i] = -np.cross(omega_SB[i], w)
        for j in range(i + 1):
            alpha_bias[i] -= np.cross(omega_SB[i] - omega_SB[j], s[j] * theta_dot[j])

    # Eq. 26 with rddot_B = 0, omegadot_B = 0, theta_ddot = 0
    acc_bias = np.zeros((n, 3))
    for i in range(n):
        a = np.cross(w, np.cross(w, r_Sc[i])) + 2.0 * np.cross(w, rprime_Sc[i])
        for j in range(i + 1):
            # [omega_{S_j/S_{j-1}}~] r'_{Sc_i/S_j}: B-frame derivative of r_{Sc_i/S_j}
            rp_ij = rprime_Sc[i] - _rprime_point(j, s, r_S, theta_dot)
            a += np.cross(s[j] * theta_dot[j], rp_ij)
        for j in range(i):
            a -= np.cross(r_Sc[i] - r_S[j + 1], np.cross(omega_SB[j], s[j + 1] * theta_dot[j + 1]))
        acc_bias[i] = a

    return ChainKinematics(s, m, I, r_S, r_Sc, dcm_BS, omega_SB, omega_SN,
                           rprime_Sc, acc_bias, alpha_bias, theta_dot)


def _rprime_point(j: int, s, r_S, theta_dot) -> np.ndarray:
    """r'_{S_j/B}: hinge j is fixed in body j-1, so sum_{k<j} theta_dot_k s_k x r_{S_j/S_k}."""
    out = np.zeros(3)
    for k in range(j):
        out += theta_dot[k] * np.cross(s[k], r_S[j] - r_S[k])
    return out


def effector_mass_matrix(kin: ChainKinematics) -> np.ndarray:
    """M_theta (Eq. 48): entry (n, i) sums over bodies j >= max(n, i)."""
    n = len(kin.m)
    M = np.zeros((n, n))
    for a in range(n):
        for b in range(n):
            acc = np.zeros((3, 3))
            for j in range(max(a, b), n):
                acc += kin.I[j] - kin.m[j] * tilde(kin.r_Sc[j] - kin.r_S[a]) @ tilde(kin.r_Sc[j] - kin.r_S[b])
            M[a, b] = kin.s[a] @ acc @ kin.s[b]
    return M


def effector_A_star(kin: ChainKinematics) -> np.ndarray:
    """A*_theta (Eq. 49), rows n: -s_n^T sum_{i>=n} m_i [r~_{Sc_i/S_n}]."""
    n = len(kin.m)
    A = np.zeros((n, 3))
    for a in range(n):
        acc = np.zeros((3, 3))
        for i in range(a, n):
            acc += kin.m[i] * tilde(kin.r_Sc[i] - kin.r_S[a])
        A[a] = -kin.s[a] @ acc
    return A


def effector_B_star(kin: ChainKinematics) -> np.ndarray:
    """B*_theta (Eq. 50), rows n: -s_n^T sum_{i>=n} ([I_i] - m_i [r~_{Sc_i/S_n}][r~_{Sc_i/B}])."""
    n = len(kin.m)
    B = np.zeros((n, 3))
    for a in range(n):
        acc = np.zeros((3, 3))
        for i in range(a, n):
            acc += kin.I[i] - kin.m[i] * tilde(kin.r_Sc[i] - kin.r_S[a]) @ tilde(kin.r_Sc[i])
        B[a] = -kin.s[a] @ acc
    return B


def effector_C_star(kin: ChainKinematics, u) -> np.ndarray:
    """C*_theta (Eq. 51): u_n minus the velocity-product inertia forces of the
    bodies outboard of hinge n."""
    n = len(kin.m)
    C = np.array(u, float).copy()
    for a in range(n):
        acc = np.zeros(3)
        for i in range(a, n):
            acc += np.cross(kin.omega_SN[i], kin.I[i] @ kin.omega_SN[i]) + kin.I[i] @ kin.alpha_bias[i]
            acc += kin.m[i] * np.cross(kin.r_Sc[i] - kin.r_S[a], kin.acc_bias[i])
        C[a] -= kin.s[a] @ acc
    return C


def effector_solve(M, A_star, B_star, C_star):
    """Eq. 12: A_theta, B_theta, C_theta = M_theta^-1 [A*, B*, C*]."""
    X = np.linalg.solve(M, np.column_stack([A_star, B_star, C_star]))
    return X[:, 0:3], X[:, 3:6], X[:, 6]


def _translational_coupling(kin: ChainKinematics) -> np.ndarray:
    """Columns g_i = -(sum_{j>=i} m_j [r~_{Sc_j/S_i}]) s_i of Eqs. 52, 53, 56."""
    n = len(kin.m)
    g = np.zeros((n, 3))
    for i in range(n):
        acc = np.zeros((3, 3))
        for j in range(i, n):
            acc += kin.m[j] * tilde(kin.r_Sc[j] - kin.r_S[i])
        g[i] = -acc @ kin.s[i]
    return g


def _rotational_coupling(kin: ChainKinematics) -> np.ndarray:
    """Columns h_i = (sum_{j>=i} [I_j] - m_j [r~_{Sc_j/B}][r~_{Sc_j/S_i}]) s_i of Eqs. 54, 55, 57."""
    n = len(kin.m)
    h = np.zeros((n, 3))
    for i in range(n):
        acc = np.zeros((3, 3))
        for j in range(i, n):
            acc += kin.I[j] - kin.m[j] * tilde(kin.r_Sc[j]) @ tilde(kin.r_Sc[j] - kin.r_S[i])
        h[i] = acc @ kin.s[i]
    return h


@dataclass
class MassProperties:
    m_sc: float
    c: np.ndarray        # r_{C/B}
    c_prime: np.ndarray  # c', B-frame derivative
    I_sc_B: np.ndarray   # Eq. 42
    I_sc_B_prime: np.ndarray  # Eq. 43


def mass_properties(model: Model, kins: list[ChainKinematics]) -> MassProperties:
    """Eqs. 34a-34d, 42, 43 over the hub (body 0) and every chain."""
    hub = model.hub
    m_sc = hub.mass
    first = hub.mass * hub.r_BcB_B
    first_p = np.zeros(3)
    I_sc = hub.I_Bc_B - hub.mass * tilde(hub.r_BcB_B) @ tilde(hub.r_BcB_B)
    I_sc_p = np.zeros((3, 3))
    for kin in kins:
        for i in range(len(kin.m)):
            r, rp, Ii, wi = kin.r_Sc[i], kin.rprime_Sc[i], kin.I[i], kin.omega_SB[i]
            m_sc += kin.m[i]
            first += kin.m[i] * r
            first_p += kin.m[i] * rp
            I_sc += Ii - kin.m[i] * tilde(r) @ tilde(r)
            I_sc_p += tilde(wi) @ Ii - Ii @ tilde(wi) - kin.m[i] * (tilde(r) @ tilde(rp) + tilde(rp) @ tilde(r))
    return MassProperties(m_sc, first / m_sc, first_p / m_sc, I_sc, I_sc_p)


@dataclass
class HubSystem:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    v_trans: np.ndarray
    v_rot: np.ndarray


def hub_system(model: Model, kins, solves, mp: MassProperties, omega, F_B, L_B) -> HubSystem:
    """Eqs. 52-57: the hub's 6x6 system after backsubstituting every effector
    (Eq. 11), with the rigid hub's own terms (Eqs. 7, 8, 34, 42, 43)."""
    w = np.asarray(omega, float)
    m_sc, c, cp = mp.m_sc, mp.c, mp.c_prime
    A = m_sc * np.eye(3)
    B = -m_sc * tilde(c)
    C = m_sc * tilde(c)
    D = mp.I_sc_B.copy()
    v_trans = (np.asarray(F_B, float) - 2.0 * m_sc * np.cross(w, cp)
               - m_sc * np.cross(w, np.cross(w, c)))
    v_rot = (np.asarray(L_B, float) - np.cross(w, mp.I_sc_B @ w) - mp.I_sc_B_prime @ w)
    for kin, (At, Bt, Ct) in zip(kins, solves):
        g = _translational_coupling(kin)
        h = _rotational_coupling(kin)
        n = len(kin.m)
        # remaining velocity-product terms of Eqs. 56, 57 (the parts of each
        # body's acceleration that are neither centripetal nor Coriolis in omega_B)
        for i in range(n):
            r, rp = kin.r_Sc[i], kin.rprime_Sc[i]
            a_rel = kin.acc_bias[i] - np.cross(w, np.cross(w, r)) - 2.0 * np.cross(w, rp)
            v_trans -= kin.m[i] * a_rel
            wSN, wSB, Ii = kin.omega_SN[i], kin.omega_SB[i], kin.I[i]
            alpha_rel = kin.alpha_bias[i] + np.cross(wSB, w)
            v_rot -= (np.cross(wSN, Ii @ wSB) + Ii @ alpha_rel
                      + kin.m[i] * np.cross(w, np.cross(r, rp)))
            v_rot -= kin.m[i] * np.cross(r, a_rel)
        for i in range(n):
            A += np.outer(g[i], At[i])
            B += np.outer(g[i], Bt[i])
            C += np.outer(h[i], At[i])
            D += np.outer(h[i], Bt[i])
            v_trans -= g[i] * Ct[i]
            v_rot -= h[i] * Ct[i]
    return HubSystem(A, B, C, D, v_trans, v_rot)


def schur_solve(hs: HubSystem):
    """Eqs. 14, 15: omegadot_B first from the Schur complement of [A], then rddot_B."""
    Ainv_B = np.linalg.solve(hs.A, hs.B)
    Ainv_v = np.linalg.solve(hs.A, hs.v_trans)
    omegadot = np.linalg.solve(hs.D - hs.C @ Ainv_B, hs.v_rot - hs.C @ Ainv_v)
    rddot = Ainv_v - Ainv_B @ omegadot
    return rddot, omegadot


def backsubstitute(solve, rddot, omegadot) -> np.ndarray:
    """Eq. 11: theta_ddot = A_theta rddot_B + B_theta omegadot_B + C_theta."""
    At, Bt, Ct = solve
    return At @ rddot + Bt @ omegadot + Ct


@dataclass
class Accelerations:
    rddot_BN_B: np.ndarray
    omegadot_BN_B: np.ndarray
    theta_ddot: np.ndarray
    hub: HubSystem
    blocks: list  # per chain: dict with M_theta, A_star, B_star, C_star, A_theta, B_theta, C_theta


def _split(model: Model, x) -> list[np.ndarray]:
    x = np.asarray(x, float)
    off = model.offsets
    return [x[off[k]:off[k + 1]] for k in range(len(model.chains))]


def accelerations(model: Model, omega_BN_B, theta, theta_dot, u=None,
                  F_B=(0.0, 0.0, 0.0), L_B=(0.0, 0.0, 0.0)) -> Accelerations:
    """Full BSM evaluation: kinematics, effector terms, effector solves, hub
    system, Schur solve and backsubstitution, for every chain on the hub."""
    if u is None:
        u = np.zeros(model.n_total)
    kins = [chain_kinematics(ch, th, thd, omega_BN_B)
            for ch, th, thd in zip(model.chains, _split(model, theta), _split(model, theta_dot))]
    blocks, solves = [], []
    for ch, kin, uc in zip(model.chains, kins, _split(model, u)):
        M = effector_mass_matrix(kin)
        As, Bs, Cs = effector_A_star(kin), effector_B_star(kin), effector_C_star(kin, uc)
        sol = effector_solve(M, As, Bs, Cs)
        solves.append(sol)
        blocks.append(dict(M_theta=M, A_star=As, B_star=Bs, C_star=Cs,
                           A_theta=sol[0], B_theta=sol[1], C_theta=sol[2]))
    mp = mass_properties(model, kins)
    hs = hub_system(model, kins, solves, mp, omega_BN_B, F_B, L_B)
    rddot, omegadot = schur_solve(hs)
    thdd = np.concatenate([backsubstitute(s, rddot, omegadot) for s in solves]) if solves else np.zeros(0)
    return Accelerations(rddot, omegadot, thdd, hs, blocks)


@dataclass
class EnergyMomentum:
    m_sc: float
    c_B: np.ndarray          # r_{C/B}
    cdot_B: np.ndarray       # inertial velocity of C relative to B, B components
    T_rot: float             # kinetic energy of all bodies relative to C (Eq. B1 plus the hub)
    H_rot_C_B: np.ndarray    # angular momentum of all bodies about C, B components (Eq. B2 plus the hub)


def energy_momentum(model: Model, omega_BN_B, theta, theta_dot) -> EnergyMomentum:
    """Rotational kinetic energy and angular momentum about C of hub and chains."""
    w = np.asarray(omega_BN_B, float)
    kins = [chain_kinematics(ch, th, thd, w)
            for ch, th, thd in zip(model.chains, _split(model, theta), _split(model, theta_dot))]
    mp = mass_properties(model, kins)
    c = mp.c
    cdot = mp.c_prime + np.cross(w, c)
    hub = model.hub
    # (mass, r_{X/B}, inertial velocity rel. B, inertia in B, omega_{X/N})
    bodies = [(hub.mass, hub.r_BcB_B, np.cross(w, hub.r_BcB_B), hub.I_Bc_B, w)]
    for kin in kins:
        for i in range(len(kin.m)):
            v = kin.rprime_Sc[i] + np.cross(w, kin.r_Sc[i])
            bodies.append((kin.m[i], kin.r_Sc[i], v, kin.I[i], kin.omega_SN[i]))
    T, H = 0.0, np.zeros(3)
    for m, r, v, I, om in bodies:
        rc, vc = r - c, v - cdot
        T += 0.5 * om @ I @ om + 0.5 * m * vc @ vc
        H += I @ om + m * np.cross(rc, vc)
    return EnergyMomentum(mp.m_sc, c, cdot, float(T), H)
