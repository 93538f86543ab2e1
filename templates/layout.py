"""Workspace layout of the generated kernels: which quantity lives where.

The kernel keeps every intermediate in one caller-allocated array of doubles:
a hub block, then one fixed-size block per body, then one dense M_theta per
chain (used by the dense solver only).  The templates emit these tables as C
``#define``s, so the layout is stated once, here, with the equation each slot
holds.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Slot:
    name: str      # C macro suffix
    size: int      # doubles
    what: str      # the quantity, in the paper's notation
    eq: str = ""   # equation tag of the paper, if any


HUB_SLOTS = (
    Slot("OMEGA", 3, "omega_BN_B of the last kc_kinematics call"),
    Slot("A", 9, "[A], row-major", "Eq. 52"),
    Slot("B", 9, "[B], row-major", "Eq. 53"),
    Slot("C", 9, "[C], row-major", "Eq. 54"),
    Slot("D", 9, "[D], row-major", "Eq. 55"),
    Slot("V_TRANS", 3, "v_Trans", "Eq. 56"),
    Slot("V_ROT", 3, "v_Rot", "Eq. 57"),
    Slot("RDDOT", 3, "rddot_BN_B of the last kc_dynamics call", "Eq. 15"),
    Slot("OMEGADOT", 3, "omegadot_BN_B of the last kc_dynamics call", "Eq. 14"),
)

BODY_SLOTS = (
    # phase 1: kinematics
    Slot("S", 3, "spin axis s_hat_i", "Eq. 27"),
    Slot("R_S", 3, "hinge point r_{S_i/B}", "Eq. 17"),
    Slot("R_SC", 3, "center of mass r_{Sc_i/B}", "Eq. 17"),
    Slot("I_SC", 9, "[I_{S_i,Sc_i}] in B components, row-major"),
    Slot("OMEGA_SN", 3, "omega_{S_i/N}", "Eq. 27"),
    Slot("RPRIME_SC", 3, "r'_{Sc_i/B}, B-frame derivative", "Eq. 22"),
    Slot("ACC_BIAS", 3, "rddot_{Sc_i/N} with rddot_B, omegadot_B, theta_ddot = 0", "Eq. 26"),
    Slot("ALPHA_BIAS", 3, "omegadot_{S_i/N} with omegadot_B, theta_ddot = 0", "Eq. 30"),
    # phase 2: both solvers
    Slot("U", 1, "hinge torque u_i of the last kc_dynamics call", "Eq. 51"),
    # phase 2: recursive solver (articulated-body sweep, hub held fixed)
    Slot("ART_U", 6, "U_i = [I^A_i] S_i (angular; linear), hinge i's motion subspace S_i = (s_i; 0) at S_i"),
    Slot("ART_DINV", 1, "1 / (S_i^T U_i), the articulated inertia about hinge i"),
    Slot("ART_E", 1, "u_i - S_i^T p^A_i, hinge torque less the articulated bias"),
    # phase 2: dense solver (composite-body suffix sums from the tip)
    Slot("G", 3, "-(sum_{j>=i} m_j [r~_{Sc_j/S_i}]) s_i = -A*_i", "Eqs. 49, 52, 53, 56"),
    Slot("H", 3, "(sum_{j>=i} [I_j] - m_j [r~_{Sc_j/B}][r~_{Sc_j/S_i}]) s_i = -B*_i", "Eqs. 50, 54, 55, 57"),
    Slot("Q", 3, "(inertia of bodies i..N about S_i) s_i", "Eq. 48"),
    Slot("X", 8, "row i of [A_theta B_theta C_theta], and a zero padding the row to 8", "Eq. 12"),
)


def offsets(slots) -> list[dict]:
    """Each slot with its offset, and the block size, for the templates."""
    out, k = [], 0
    for s in slots:
        out.append(dict(name=s.name, size=s.size, offset=k, what=s.what, eq=s.eq))
        k += s.size
    return out


def block_size(slots) -> int:
    return sum(s.size for s in slots)


JACOBIAN_LANES = 8
"""The most directions the Jacobian propagates at once (the room its tangent slots have): one
AVX-512 register of doubles; the kernel takes one register's worth, 8, 4 (AVX) or 2."""

JACOBIAN_SOLVE_BLOCKS = 2
"""Blocks of lanes the Jacobian's M^-1 sweeps take at once (the room its E slot has): each sweep is a
serial recursion along the chain, two independent ones keep the vector units busy."""

JBODY_SLOTS = (
    # the inverse dynamics at the solved accelerations
    Slot("OMEGA_SB", 3, "omega_{S_i/B}", "Eq. 27"),
    Slot("ALPHA_SB", 3, "B-frame derivative of omega_{S_i/B}, theta_ddot included", "Eq. 30"),
    Slot("RPRIME_SC", 3, "r'_{Sc_i/B}", "Eq. 22"),
    Slot("OMEGA_SN", 3, "omega_{S_i/N}", "Eq. 27"),
    Slot("ALPHA_SN", 3, "omegadot_{S_i/N}", "Eq. 30"),
    Slot("F", 3, "inertia force m_i rddot_{Sc_i/N}", "Eq. 26"),
    Slot("N_B", 3, "inertia moment about B of body i"),
    Slot("F_SUM", 3, "sum of F over bodies i..N of the chain"),
    Slot("N_SUM", 3, "sum of N_B over bodies i..N of the chain"),
    Slot("ACC", 3, "rddot_{Sc_i/N}", "Eq. 26"),
    Slot("EULER", 3, "moment about Sc_i, [I] omegadot_{S_i/N} + omega_{S_i/N} x [I] omega_{S_i/N}"),
    Slot("RPRIME_S", 3, "r'_{S_i/B}", "Eq. 22"),
    Slot("ACC_S", 3, "rddot_{S_i/N}"),
    # tangents, JACOBIAN_LANES directions each, [component][lane]
    Slot("D_S", 3 * JACOBIAN_LANES, "tangent of s_hat_i"),
    Slot("D_R_S", 3 * JACOBIAN_LANES, "tangent of r_{S_i/B}"),
    Slot("D_N_B", 3 * JACOBIAN_LANES, "tangent of N_B"),
    Slot("D_F", 3 * JACOBIAN_LANES, "tangent of F"),
    Slot("E", JACOBIAN_SOLVE_BLOCKS * JACOBIAN_LANES,
         "solve of M^-1: hinge torque less the articulated bias, per column", "Eq. 12"),
)
