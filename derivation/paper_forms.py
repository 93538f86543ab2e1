"""The paper's printed recursive summation forms, evaluated literally.

One function per printed equation (or group), with the summation bounds as
printed and the subscripts as corrected in ERRATA.md (``S_i`` -> ``Sc_i``
where the text lost the center-of-mass subscript, ``[I_{S_i,S_i}]`` ->
``[I_{S_i,Sc_i}]``, Table 2's sign).  They are what ``check.py`` compares
with the SymPy Kane model.  No recursion of ``reference.py`` is reused here.

Every function works on numpy arrays of floats (numeric checks) or of exact
polynomials (object arrays of ``sympy.polys.rings`` elements, symbolic
identities): only +, -, * and @ are used.  All vectors are B components.
Indices are 0-based in code (body i of the text is ``i - 1`` here); the
parent of body 0 is the hub, "S_{-1}" = B.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def tilde(v) -> np.ndarray:
    z = v[0] * 0
    return np.array([[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]])


def zeros(shape, like) -> np.ndarray:
    z = np.empty(shape, dtype=object if isinstance(like, np.ndarray) and like.dtype == object else float)
    z.fill(like.flat[0] * 0 if isinstance(like, np.ndarray) else like * 0)
    return z


def eye(like) -> np.ndarray:
    I = zeros((3, 3), like)
    one = (like.flat[0] * 0 + 1) if isinstance(like, np.ndarray) else 1.0
    for k in range(3):
        I[k, k] = one
    return I


@dataclass(frozen=True)
class Chain:
    """One chain at an instant, B components: axes s_i, hinge points
    r_{S_i/B}, centers of mass r_{Sc_i/B}, inertias [I_{S_i,Sc_i}], masses,
    rates theta_dot_i."""

    s: np.ndarray       # (n, 3)
    r_S: np.ndarray     # (n, 3)
    r_Sc: np.ndarray    # (n, 3)
    I: np.ndarray       # (n, 3, 3)
    m: np.ndarray       # (n,)
    theta_dot: np.ndarray  # (n,)

    @property
    def n(self) -> int:
        return len(self.m)


@dataclass(frozen=True)
class Hub:
    m: object
    r_Bc: np.ndarray    # r_{Bc/B}
    I: np.ndarray       # [I_{hub,Bc}]


# ---------------------------------------------------------------------------
# Kinematics, Eqs. 17-30


def omega_SB(ch: Chain, i: int):
    """Eq. 27 (B-relative part): omega_{S_i/B} = sum_{j<=i} s_j theta_dot_j."""
    return sum((ch.s[j] * ch.theta_dot[j] for j in range(i + 1)), ch.s[0] * 0)


def omega_rel(ch: Chain, j: int):
    """omega_{S_j/S_{j-1}} = s_j theta_dot_j."""
    return ch.s[j] * ch.theta_dot[j]


def omega_SS(ch: Chain, i: int, j: int):
    """omega_{S_i/S_j} = sum_{j<k<=i} s_k theta_dot_k."""
    return sum((ch.s[k] * ch.theta_dot[k] for k in range(j + 1, i + 1)), ch.s[0] * 0)


def rprime_Sc(ch: Chain, i: int):
    """Eq. 22: r'_{Sc_i/B} = -sum_{j<=i} [r~_{Sc_i/S_j}] s_j theta_dot_j."""
    return sum((-tilde(ch.r_Sc[i] - ch.r_S[j]) @ ch.s[j] * ch.theta_dot[j] for j in range(i + 1)),
               ch.s[0] * 0)


def rprime_S(ch: Chain, i: int):
    """Eq. 19: r'_{S_i/B} = -sum_{j<i} [r~_{S_i/S_j}] s_j theta_dot_j (hinge i is fixed in body i-1)."""
    return sum((-tilde(ch.r_S[i] - ch.r_S[j]) @ ch.s[j] * ch.theta_dot[j] for j in range(i)),
               ch.s[0] * 0)


def rprime_Sc_S(ch: Chain, i: int, j: int, omega, frame: str = "B"):
    """r'_{Sc_i/S_j} of Eq. 26.  The text leaves its frame open; Eq. 24 shows
    it is the B-frame derivative (ERRATA).  The alternatives are kept to show
    that they fail: "S_j" (derivative seen from body j) and "N" (inertial)."""
    rp = rprime_Sc(ch, i) - rprime_S(ch, j)
    if frame == "B":
        return rp
    r = ch.r_Sc[i] - ch.r_S[j]
    if frame == "S_j":
        return rp - tilde(omega_SB(ch, j)) @ r
    if frame == "N":
        return rp + tilde(omega) @ r
    raise ValueError(frame)


def acceleration_Sc(ch: Chain, i: int, omega, rddot, omegadot, theta_ddot, rprime_frame: str = "B"):
    """Eq. 26: inertial acceleration of Sc_i."""
    r = ch.r_Sc[i]
    w = tilde(omega)
    a = rddot - tilde(r) @ omegadot
    for j in range(i + 1):
        a = a - tilde(r - ch.r_S[j]) @ ch.s[j] * theta_ddot[j]
    a = a + w @ (w @ r) + 2 * (w @ rprime_Sc(ch, i))
    for j in range(i + 1):
        a = a + tilde(omega_rel(ch, j)) @ rprime_Sc_S(ch, i, j, omega, rprime_frame)
    for j in range(i):  # text: j = 1 .. i-1
        a = a - tilde(r - ch.r_S[j + 1]) @ (tilde(omega_SB(ch, j)) @ omega_rel(ch, j + 1))
    return a


def angular_acceleration_S(ch: Chain, i: int, omega, omegadot, theta_ddot):
    """Eq. 30: inertial angular acceleration of S_i."""
    al = omegadot - tilde(omega_SB(ch, i)) @ omega
    for j in range(i + 1):
        al = al + ch.s[j] * theta_ddot[j] - tilde(omega_SS(ch, i, j)) @ omega_rel(ch, j)
    return al


# ---------------------------------------------------------------------------
# Table 2: partial velocities (columns r = 1 .. 6+n)


def table2_body(ch: Chain, i: int, sign: int = -1):
    """Columns of v_r^{Sc_i} and omega_r^{S_i}.  Rows 6+j: sign * [r~_{Sc_i/S_j}] s_j;
    the text prints sign +1, the derivative gives -1 (ERRATA)."""
    n = ch.n
    like = ch.s
    V = zeros((3, 6 + n), like)
    W = zeros((3, 6 + n), like)
    V[:, 0:3] = eye(like)
    V[:, 3:6] = -tilde(ch.r_Sc[i])
    W[:, 3:6] = eye(like)
    for j in range(i + 1):
        V[:, 6 + j] = sign * (tilde(ch.r_Sc[i] - ch.r_S[j]) @ ch.s[j])
        W[:, 6 + j] = ch.s[j]
    return V, W


def table2_hub(hub: Hub, n: int):
    """Columns of v_r^{Bc} and omega_r^B."""
    like = hub.r_Bc
    V = zeros((3, 6 + n), like)
    W = zeros((3, 6 + n), like)
    V[:, 0:3] = eye(like)
    V[:, 3:6] = -tilde(hub.r_Bc)
    W[:, 3:6] = eye(like)
    return V, W


# ---------------------------------------------------------------------------
# Mass properties, Eqs. 34, 42, 43 (the hub is body 0, every chain adds its bodies)


@dataclass(frozen=True)
class MassProperties:
    m_sc: object
    m_c: np.ndarray          # m_sc c            (Eq. 34b)
    m_cprime: np.ndarray     # m_sc c'           (Eq. 34c)
    I_sc: np.ndarray         # [I_{sc,B}]        (Eq. 42)
    I_sc_prime: np.ndarray   # [I'_{sc,B}]       (Eq. 43)


def mass_properties(hub: Hub, chains) -> MassProperties:
    m_sc = hub.m
    m_c = hub.r_Bc * hub.m
    m_cp = hub.r_Bc * 0
    I_sc = hub.I - tilde(hub.r_Bc) @ tilde(hub.r_Bc) * hub.m
    I_scp = hub.I * 0
    for ch in chains:
        for i in range(ch.n):
            r, rp, I, wSB = ch.r_Sc[i], rprime_Sc(ch, i), ch.I[i], tilde(omega_SB(ch, i))
            m_sc = m_sc + ch.m[i]
            m_c = m_c + r * ch.m[i]
            m_cp = m_cp + rp * ch.m[i]
            I_sc = I_sc + I - tilde(r) @ tilde(r) * ch.m[i]
            I_scp = I_scp + wSB @ I - I @ wSB - (tilde(r) @ tilde(rp) + tilde(rp) @ tilde(r)) * ch.m[i]
    return MassProperties(m_sc, m_c, m_cp, I_sc, I_scp)


# ---------------------------------------------------------------------------
# Velocity-product groups shared by Eqs. 35, 44, 47, 51, 56, 57


def _trans_extra(ch: Chain, i: int):
    """sum_{j<=i} [w~_{S_j/S_{j-1}}] r'_{Sc_i/S_j} - sum_{j<i} [r~_{Sc_i/S_{j+1}}][w~_{S_j/B}] w_{S_{j+1}/S_j}."""
    out = ch.s[0] * 0
    for j in range(i + 1):
        out = out + tilde(omega_rel(ch, j)) @ rprime_Sc_S(ch, i, j, None)
    for j in range(i):
        out = out - tilde(ch.r_Sc[i] - ch.r_S[j + 1]) @ (tilde(omega_SB(ch, j)) @ omega_rel(ch, j + 1))
    return out


def _rot_extra(ch: Chain, i: int, omega):
    """[w~_{S_i/N}][I_i] w_{S_i/B} - [I_i] sum_{j<i} [w~_{S_i/S_j}] w_{S_j/S_{j-1}} + m_i [w~_B][r~_{Sc_i/B}] r'_{Sc_i/B}."""
    I = ch.I[i]
    wSB = omega_SB(ch, i)
    out = tilde(wSB + omega) @ (I @ wSB)
    for j in range(i):
        out = out - I @ (tilde(omega_SS(ch, i, j)) @ omega_rel(ch, j))
    return out + tilde(omega) @ (tilde(ch.r_Sc[i]) @ rprime_Sc(ch, i)) * ch.m[i]


# ---------------------------------------------------------------------------
# Eq. 35: translational equation of motion


def translational_lhs_coeffs(mp: MassProperties, ch_list):
    """Coefficients of Eq. 35's left side: m_sc I, -m_sc [c~], and for each
    chain the columns -(sum_{j>=i} m_j [r~_{Sc_j/S_i}]) s_i of theta_ddot_i."""
    like = mp.m_c
    cols = []
    for ch in ch_list:
        g = []
        for i in range(ch.n):
            acc = zeros((3, 3), like)
            for j in range(i, ch.n):
                acc = acc + tilde(ch.r_Sc[j] - ch.r_S[i]) * ch.m[j]
            g.append(-(acc @ ch.s[i]))
        cols.append(g)
    return eye(like) * mp.m_sc, -tilde(mp.m_c), cols


def translational_rhs(mp: MassProperties, ch_list, omega, F_ext):
    """Eq. 35's right side."""
    w = tilde(omega)
    out = F_ext - 2 * (w @ mp.m_cprime) - w @ (w @ mp.m_c)
    for ch in ch_list:
        for i in range(ch.n):
            out = out - _trans_extra(ch, i) * ch.m[i]
    return out


def eq35_residual_form(hub, chains, omega, rddot, omegadot, theta_ddots, F_ext):
    """Eq. 35 as LHS - RHS.  Kane's equation F_{1-3} + F*_{1-3} = 0 with
    F_{1-3} = F_ext rearranged the text's way, so LHS - RHS = -(F_{1-3} + F*_{1-3})
    for any accelerations: that is what is compared."""
    mp = mass_properties(hub, chains)
    A, B, cols = translational_lhs_coeffs(mp, chains)
    lhs = A @ rddot + B @ omegadot
    for g, thdd in zip(cols, theta_ddots):
        for i, gi in enumerate(g):
            lhs = lhs + gi * thdd[i]
    return lhs - translational_rhs(mp, chains, omega, F_ext)


# ---------------------------------------------------------------------------
# Eq. 44: rotational equation of motion


def rotational_lhs_coeffs(mp: MassProperties, ch_list):
    """Coefficients of Eq. 44's left side: m_sc [c~], [I_sc,B], and the
    columns (sum_{j>=i} [I_j] - m_j [r~_{Sc_j/B}][r~_{Sc_j/S_i}]) s_i."""
    like = mp.m_c
    cols = []
    for ch in ch_list:
        h = []
        for i in range(ch.n):
            acc = zeros((3, 3), like)
            for j in range(i, ch.n):
                acc = acc + ch.I[j] - tilde(ch.r_Sc[j]) @ tilde(ch.r_Sc[j] - ch.r_S[i]) * ch.m[j]
            h.append(acc @ ch.s[i])
        cols.append(h)
    return tilde(mp.m_c), mp.I_sc, cols


def rotational_rhs(mp: MassProperties, ch_list, omega, L_B):
    """Eq. 44's right side."""
    w = tilde(omega)
    out = L_B - w @ (mp.I_sc @ omega) - mp.I_sc_prime @ omega
    for ch in ch_list:
        for i in range(ch.n):
            out = out - _rot_extra(ch, i, omega)
            out = out - tilde(ch.r_Sc[i]) @ _trans_extra(ch, i) * ch.m[i]
    return out


def eq44_residual_form(hub, chains, omega, rddot, omegadot, theta_ddots, L_B):
    """Eq. 44 as LHS - RHS (= -(F_{4-6} + F*_{4-6}) with F_{4-6} = L_B)."""
    mp = mass_properties(hub, chains)
    C, D, cols = rotational_lhs_coeffs(mp, chains)
    lhs = C @ rddot + D @ omegadot
    for h, thdd in zip(cols, theta_ddots):
        for i, hi in enumerate(h):
            lhs = lhs + hi * thdd[i]
    return lhs - rotational_rhs(mp, chains, omega, L_B)


# ---------------------------------------------------------------------------
# Eq. 47: the n-th effector equation, and Eqs. 48-51: its terms


def _effector_velocity_terms(ch: Chain, n: int, omega):
    """The bracket of Eq. 47 (and Eq. 51) summed over i >= n, before s_n^T."""
    w = tilde(omega)
    out = ch.s[0] * 0
    for i in range(n, ch.n):
        I = ch.I[i]
        wSB = omega_SB(ch, i)
        wSN = wSB + omega
        out = out + tilde(wSN) @ (I @ wSN) - I @ (tilde(wSB) @ omega)
        for j in range(i):
            out = out - I @ (tilde(omega_SS(ch, i, j)) @ omega_rel(ch, j))
        r = ch.r_Sc[i]
        bracket = w @ (w @ r) + 2 * (w @ rprime_Sc(ch, i)) + _trans_extra(ch, i)
        out = out + tilde(r - ch.r_S[n]) @ bracket * ch.m[i]
    return out


def eq47_residual_form(ch: Chain, n: int, omega, rddot, omegadot, theta_ddot, u_n):
    """Eq. 47 as LHS - RHS (= -(F_{6+n} + F*_{6+n}) with F_{6+n} = u_n)."""
    sn = ch.s[n]
    lhs = sn[0] * 0
    for i in range(n + 1):          # text: i = 1 .. n, j = n .. N
        acc = ch.I[0] * 0
        for j in range(n, ch.n):
            acc = acc + ch.I[j] - tilde(ch.r_Sc[j] - ch.r_S[n]) @ tilde(ch.r_Sc[j] - ch.r_S[i]) * ch.m[j]
        lhs = lhs + sn @ (acc @ ch.s[i]) * theta_ddot[i]
    for i in range(n + 1, ch.n):    # text: i = n+1 .. N, j = i .. N
        acc = ch.I[0] * 0
        for j in range(i, ch.n):
            acc = acc + ch.I[j] - tilde(ch.r_Sc[j] - ch.r_S[n]) @ tilde(ch.r_Sc[j] - ch.r_S[i]) * ch.m[j]
        lhs = lhs + sn @ (acc @ ch.s[i]) * theta_ddot[i]
    tA = ch.I[0] * 0
    tB = ch.I[0] * 0
    for i in range(n, ch.n):
        tA = tA + tilde(ch.r_Sc[i] - ch.r_S[n]) * ch.m[i]
        tB = tB + ch.I[i] - tilde(ch.r_Sc[i] - ch.r_S[n]) @ tilde(ch.r_Sc[i]) * ch.m[i]
    rhs = u_n - sn @ (tA @ rddot) - sn @ (tB @ omegadot) - sn @ _effector_velocity_terms(ch, n, omega)
    return lhs - rhs


def effector_mass_matrix(ch: Chain):
    """Eq. 48: M_theta[n, i] = s_n^T sum_{j >= max(n, i)} ([I_j] - m_j [r~_{Sc_j/S_n}][r~_{Sc_j/S_i}]) s_i."""
    M = zeros((ch.n, ch.n), ch.s)
    for n in range(ch.n):
        for i in range(ch.n):
            acc = ch.I[0] * 0
            for j in range(max(n, i), ch.n):   # the two cases of Eq. 48
                acc = acc + ch.I[j] - tilde(ch.r_Sc[j] - ch.r_S[n]) @ tilde(ch.r_Sc[j] - ch.r_S[i]) * ch.m[j]
            M[n, i] = ch.s[n] @ (acc @ ch.s[i])
    return M


def effector_A_star(ch: Chain):
    """Eq. 49: A*_n = -s_n^T sum_{i>=n} m_i [r~_{Sc_i/S_n}]."""
    A = zeros((ch.n, 3), ch.s)
    for n in range(ch.n):
        acc = ch.I[0] * 0
        for i in range(n, ch.n):
            acc = acc + tilde(ch.r_Sc[i] - ch.r_S[n]) * ch.m[i]
        A[n] = -(ch.s[n] @ acc)
    return A


def effector_B_star(ch: Chain):
    """Eq. 50: B*_n = -s_n^T sum_{i>=n} ([I_i] - m_i [r~_{Sc_i/S_n}][r~_{Sc_i/B}])."""
    Bs = zeros((ch.n, 3), ch.s)
    for n in range(ch.n):
        acc = ch.I[0] * 0
        for i in range(n, ch.n):
            acc = acc + ch.I[i] - tilde(ch.r_Sc[i] - ch.r_S[n]) @ tilde(ch.r_Sc[i]) * ch.m[i]
        Bs[n] = -(ch.s[n] @ acc)
    return Bs


def effector_C_star(ch: Chain, omega, u):
    """Eq. 51: C*_n = u_n - s_n^T (velocity-product inertia terms of the bodies i >= n)."""
    C = zeros((ch.n,), ch.s)
    for n in range(ch.n):
        C[n] = u[n] - ch.s[n] @ _effector_velocity_terms(ch, n, omega)
    return C


# ---------------------------------------------------------------------------
# Eqs. 52-57: hub system after backsubstitution; Eqs. 12-15, 11: solves


@dataclass(frozen=True)
class HubSystem:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    v_trans: np.ndarray
    v_rot: np.ndarray


def _mass_coupling(ch: Chain, i: int):
    """(sum_{j>=i} m_j [r~_{Sc_j/S_i}]) s_i of Eqs. 52, 53, 56."""
    acc = ch.I[0] * 0
    for j in range(i, ch.n):
        acc = acc + tilde(ch.r_Sc[j] - ch.r_S[i]) * ch.m[j]
    return acc @ ch.s[i]


def _inertia_coupling(ch: Chain, i: int):
    """(sum_{j>=i} [I_j] - m_j [r~_{Sc_j/B}][r~_{Sc_j/S_i}]) s_i of Eqs. 54, 55, 57."""
    acc = ch.I[0] * 0
    for j in range(i, ch.n):
        acc = acc + ch.I[j] - tilde(ch.r_Sc[j]) @ tilde(ch.r_Sc[j] - ch.r_S[i]) * ch.m[j]
    return acc @ ch.s[i]


def hub_system(hub: Hub, chains, solves, omega, F_ext, L_B, scale=1) -> HubSystem:
    """Eqs. 52-57 with [A_theta, B_theta, C_theta] of each chain in `solves`.
    `scale` multiplies every term that has no A_theta, B_theta or C_theta:
    passing adj(M_theta) [A*, B*, C*] and scale = det(M_theta) gives
    det(M_theta) times the system, a polynomial (symbolic identities)."""
    mp = mass_properties(hub, chains)
    A = eye(mp.m_c) * mp.m_sc * scale                                    # Eq. 52
    B = -tilde(mp.m_c) * scale                                           # Eq. 53
    C = tilde(mp.m_c) * scale                                            # Eq. 54
    D = mp.I_sc * scale                                                  # Eq. 55
    vT = translational_rhs(mp, chains, omega, F_ext) * scale             # Eq. 56
    vR = rotational_rhs(mp, chains, omega, L_B) * scale                  # Eq. 57
    for ch, (Ath, Bth, Cth) in zip(chains, solves):
        for i in range(ch.n):
            g, h = _mass_coupling(ch, i), _inertia_coupling(ch, i)
            A = A - np.outer(g, Ath[i])
            B = B - np.outer(g, Bth[i])
            C = C + np.outer(h, Ath[i])
            D = D + np.outer(h, Bth[i])
            vT = vT + g * Cth[i]
            vR = vR - h * Cth[i]
    return HubSystem(A, B, C, D, vT, vR)


def effector_solve(M, A_star, B_star, C_star):
    """Eq. 12 (numeric)."""
    X = np.linalg.solve(np.asarray(M, float), np.column_stack([A_star, B_star, C_star]).astype(float))
    return X[:, 0:3], X[:, 3:6], X[:, 6]


def schur_solve(hs: HubSystem):
    """Eqs. 14, 15 (numeric)."""
    A, B, C, D = (np.asarray(x, float) for x in (hs.A, hs.B, hs.C, hs.D))
    vT, vR = np.asarray(hs.v_trans, float), np.asarray(hs.v_rot, float)
    Ainv = np.linalg.inv(A)
    omegadot = np.linalg.solve(D - C @ Ainv @ B, vR - C @ Ainv @ vT)
    rddot = Ainv @ (vT - B @ omegadot)
    return rddot, omegadot


def backsubstitute(solve, rddot, omegadot):
    """Eq. 11: theta_ddot = A_theta rddot + B_theta omegadot + C_theta."""
    At, Bt, Ct = solve
    return At @ rddot + Bt @ omegadot + Ct


def bsm_accelerations(hub: Hub, chains, omega, F_ext, L_B, u_list):
    """The whole printed chain numerically: Eqs. 48-51, 12, 52-57, 14-15, 11."""
    solves = [effector_solve(effector_mass_matrix(ch), effector_A_star(ch), effector_B_star(ch),
                             effector_C_star(ch, omega, u)) for ch, u in zip(chains, u_list)]
    hs = hub_system(hub, chains, solves, omega, F_ext, L_B)
    rddot, omegadot = schur_solve(hs)
    return rddot, omegadot, [backsubstitute(s, rddot, omegadot) for s in solves]


# ---------------------------------------------------------------------------
# Literal readings of the printed text, kept to show that they are wrong


def literal_hinge_reading(ch: Chain) -> Chain:
    """The text read as printed in Eqs. 36-57: r_{S_i/...} (hinge point, not
    the center of mass) and [I_{S_i,S_i}] (inertia about the hinge point)."""
    I_hinge = np.array([ch.I[i] - tilde(ch.r_Sc[i] - ch.r_S[i]) @ tilde(ch.r_Sc[i] - ch.r_S[i]) * ch.m[i]
                        for i in range(ch.n)])
    return Chain(ch.s, ch.r_S, ch.r_S.copy(), I_hinge, ch.m, ch.theta_dot)


# ---------------------------------------------------------------------------
# Numeric instants of a Model (Eq. 17 with the spec's DCMs)


def _prv(s, theta):
    c, sn = np.cos(theta), np.sin(theta)
    return c * np.eye(3) - sn * tilde(s) + (1.0 - c) * np.outer(s, s)


def chains_at(model, theta, theta_dot) -> list[Chain]:
    """Every chain of a derivation.model.Model at a configuration, B components:
    [S_i P] = [S_i S_i0](theta_i) [S_i0 P], r_{S_i/B} = r_{S_{i-1}/B} + [B P] r_{S_i/P}."""
    theta = np.asarray(theta, float)
    theta_dot = np.asarray(theta_dot, float)
    out, k = [], 0
    for chain in model.chains:
        n = chain.n
        s = np.zeros((n, 3)); r_S = np.zeros((n, 3)); r_Sc = np.zeros((n, 3)); I = np.zeros((n, 3, 3))
        dcm_BP, r_P = np.eye(3), np.zeros(3)
        for i, b in enumerate(chain.bodies):
            dcm_BS = dcm_BP @ (_prv(b.s_hat_S, theta[k + i]) @ b.dcm_S0P).T
            r_S[i] = r_P + dcm_BP @ b.r_SP_P
            r_Sc[i] = r_S[i] + dcm_BS @ b.r_ScS_S
            s[i] = dcm_BS @ b.s_hat_S
            I[i] = dcm_BS @ b.I_Sc_S @ dcm_BS.T
            dcm_BP, r_P = dcm_BS, r_S[i]
        out.append(Chain(s, r_S, r_Sc, I, np.array([b.mass for b in chain.bodies]), theta_dot[k:k + n]))
        k += n
    return out


def hub_of(model) -> Hub:
    return Hub(model.hub.mass, np.array(model.hub.r_BcB_B, float), np.array(model.hub.I_Bc_B, float))
