"""Locked hinges: theta''_i = 0 and the DOF removed from M_theta and the couplings.

The reference is the NumPy recursion with the reduced solve done by hand: the
locked rows and columns deleted from M_theta and the locked rows from A*, B*,
C* (Eq. 12), the locked rows of A_theta, B_theta, C_theta zero, then the
reference's own hub system, Schur solve and backsubstitution.  A second check
uses physics rather than algebra: locking a hinge whose rate is zero is the
same as welding the body to its parent, i.e. the same model with that hinge's
axis replaced by another and the same zero rate, locked.
"""

from __future__ import annotations

import numpy as np
import pytest

from kanechain.derivation import reference as ref
from kanechain.generated._kernels import Kernel
from .support.kernels import SOLVERS, assert_close, random_model, random_state, rel, tolerance


def reduced_reference(model, s):
    kins, solves, blocks = [], [], []
    th, thd, u = (ref._split(model, s[k]) for k in ("theta", "theta_dot", "u"))
    for c, ch in enumerate(model.chains):
        kin = ref.chain_kinematics(ch, th[c], thd[c], s["omega"])
        M = ref.effector_mass_matrix(kin)
        As, Bs, Cs = ref.effector_A_star(kin), ref.effector_B_star(kin), ref.effector_C_star(kin, u[c])
        free = np.array([not b.hinge.locked for b in ch.bodies])
        n = ch.n
        At, Bt, Ct = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n)
        if free.any():
            a, b, cc = ref.effector_solve(M[np.ix_(free, free)], As[free], Bs[free], Cs[free])
            At[free], Bt[free], Ct[free] = a, b, cc
        kins.append(kin)
        solves.append((At, Bt, Ct))
        blocks.append(dict(A_theta=At, B_theta=Bt, C_theta=Ct))
    mp = ref.mass_properties(model, kins)
    hs = ref.hub_system(model, kins, solves, mp, s["omega"], s["F_B"], s["L_B"])
    rddot, omegadot = ref.schur_solve(hs)
    thdd = np.concatenate([ref.backsubstitute(x, rddot, omegadot) for x in solves])
    return rddot, omegadot, thdd, blocks, hs


CASES = [
    ([1], {(0, 0)}),
    ([5], {(0, 1)}),
    ([5], {(0, 0), (0, 4)}),
    ([3, 6], {(0, 2), (1, 0), (1, 3)}),
    ([16], {(0, k) for k in range(0, 16, 3)}),
    ([40], {(0, k) for k in range(1, 40, 5)}),
]


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("lengths, locked", CASES, ids=[f"{L}-{len(lk)}locked" for L, lk in CASES])
def test_locked_matches_reduced_reference(lengths, locked, solver):
    rng = np.random.default_rng(31 + 7 * len(locked) + sum(lengths))
    model = random_model(rng, lengths, massless_every=4, locked=locked)
    s = random_state(rng, model.n_total)
    k = Kernel(model, solver=solver)
    rd, wd, thdd = k.accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
    r_rd, r_wd, r_thdd, r_blocks, r_hs = reduced_reference(model, s)
    err = {"rddot": rel(rd, r_rd), "omegadot": rel(wd, r_wd), "theta_ddot": rel(thdd, r_thdd)}
    hub = k.hub_system()
    for key in ("A", "B", "C", "D", "v_trans", "v_rot"):
        err[f"hub.{key}"] = rel(hub[key], getattr(r_hs, key))
    for c, (kb, rb) in enumerate(zip(k.blocks(), r_blocks)):
        for key in rb:
            err[f"chain{c}.{key}"] = rel(kb[key], rb[key])
    assert_close(err, tolerance(max(lengths)), f"{lengths} locked {sorted(locked)} {solver}")
    locked_index = [model.offsets[c] + i for c, i in locked]
    assert np.all(thdd[locked_index] == 0.0)


@pytest.mark.parametrize("solver", SOLVERS)
def test_locking_everything_makes_one_rigid_body(solver):
    """All hinges locked at zero rate: the accelerations are those of one rigid body with the
    system's mass properties, whatever the hinge axes."""
    rng = np.random.default_rng(99)
    lengths = [4, 3]
    model = random_model(rng, lengths, massless_every=2,
                         locked={(c, i) for c, n in enumerate(lengths) for i in range(n)})
    s = random_state(rng, model.n_total)
    s["theta_dot"] = np.zeros(model.n_total)
    k = Kernel(model, solver=solver)
    rd, wd, thdd = k.accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
    # rigid body: F = m (rddot_B + wdot x c + w x (w x c)), L_B = m c x rddot_B + I_B wdot + w x I_B w
    kins = [ref.chain_kinematics(ch, th, thd, s["omega"]) for ch, th, thd in
            zip(model.chains, ref._split(model, s["theta"]), ref._split(model, s["theta_dot"]))]
    mp = ref.mass_properties(model, kins)
    w, m, c, I = s["omega"], mp.m_sc, mp.c, mp.I_sc_B
    K = np.block([[m * np.eye(3), -m * ref.tilde(c)], [m * ref.tilde(c), I]])
    rhs = np.concatenate([s["F_B"] - m * np.cross(w, np.cross(w, c)), s["L_B"] - np.cross(w, I @ w)])
    x = np.linalg.solve(K, rhs)
    assert rel(rd, x[:3]) < 1e-13 and rel(wd, x[3:]) < 1e-13
    assert np.all(thdd == 0.0)
