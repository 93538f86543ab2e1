"""The exact Jacobians against sympy.physics.mechanics' own linearization of
the Kane model (KanesMethod.to_linearizer on the general model: symbolic
angles, the spec's DCMs, the random model's parameters put in as numbers;
derivation/linearization.py), at a random general model and non-equilibrium
state (nonzero rates, loads and motor torques), two chains of one body
(N = 2), to 1e-12 in every column block:

- kc_jacobian, the kernel's d(rddot_BN_B, omegadot, theta_ddot) / d(omega,
  theta, theta_dot, F_B, L_B, u);
- kc_sim_jacobian (kanechain.analysis.jacobian), A and B of the whole state
  derivative in the loop's state (r_BN_N, v_BN_N, sigma_BN, omega_BN_B,
  theta, theta_dot) and inputs (L_B, F_N, u_motor): SymPy's derivative of
  the composed map, the hub's MRP kinematics and [BN](sigma) (from SymPy's
  own quaternion orientation, the kinematics proven against SymPy's angular
  velocity of it) around the accelerations as KanesMethod linearized them.

SymPy takes about 20 s of CPU here; a chain of two, N = 3 and the other
signatures are `make check-derivation`'s "linearize" rows, and longer chains
are left to the differences of tests/test_kernel_jacobian.py and
tests/test_sim_jacobian.py."""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp
from sympy.physics.mechanics import ReferenceFrame, dynamicsymbols

from kanechain.analysis.jacobian import jacobian
from kanechain.derivation import check
from kanechain.derivation.linearization import kanes_jacobian
from kanechain.derivation.model import Hinge
from kanechain.derivation.samples import random_model
from kanechain.generated._kernels import Kernel
from kanechain.scenario import HubState, Loads, PointB, Scenario, Simulation

TOL = 1e-12
SIGMA = sp.symbols("sigma1:4")


def _moving_hinge(rng, body):
    return Hinge(theta=rng.uniform(-np.pi, np.pi), theta_dot=rng.uniform(-1.0, 1.0), u_motor=rng.uniform(-1.0, 1.0))


def dcm_BN(sigma) -> sp.Matrix:
    """[BN] of the MRPs sigma by SymPy's own orientation: the quaternion (Euler parameters) of the
    same rotation, q0 = (1 - s^2) / (1 + s^2), q = 2 sigma / (1 + s^2)."""
    s2 = sum(x ** 2 for x in sigma)
    N, B = ReferenceFrame("N"), ReferenceFrame("B")
    B.orient_quaternion(N, [(1 - s2) / (1 + s2), *(2 * x / (1 + s2) for x in sigma)])
    return B.dcm(N), (N, B)


def mrp_rate_matrix(sigma) -> sp.Matrix:
    """sigma' = B(sigma) omega_BN_B / 4, B = (1 - s^2) I + 2 [sigma~] + 2 sigma sigma^T."""
    s = sp.Matrix(sigma)
    tilde = sp.Matrix([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
    return (1 - (s.T * s)[0]) * sp.eye(3) + 2 * tilde + 2 * s * s.T


@functools.lru_cache(maxsize=None)
def case():
    """A random general scenario (no gravity, springs or dampers: the Kane model's dynamics with
    constant hub loads and motor torques), its state, its Jacobians, and KanesMethod's."""
    rng = np.random.default_rng(1302)
    model = random_model(rng, (1, 1), hinge=_moving_hinge)
    sc = Scenario(model=model, simulation=Simulation(duration=1.0, dt=1e-3),
                  hub_state=HubState(sigma_BN=rng.uniform(-0.5, 0.5, 3), omega_BN_B=rng.uniform(-1.0, 1.0, 3),
                                     translation=PointB(rng.uniform(-5, 5, 3), rng.uniform(-1, 1, 3))),
                  gravity=None, loads=Loads(L_B=rng.uniform(-5, 5, 3), F_N=rng.uniform(-5, 5, 3)))
    jac = jacobian(sc)
    n = model.n_total
    sigma, omega = jac.x[6:9], jac.x[9:12]
    theta, theta_dot = jac.x[12:12 + n], jac.x[12 + n:]
    u = np.array([b.hinge.u_motor for ch in model.chains for b in ch.bodies])
    C = np.array(dcm_BN(SIGMA)[0].subs(dict(zip(SIGMA, sigma))), float)
    F_B = C @ sc.loads.F_N
    acc, J = kanes_jacobian(model, omega, theta, theta_dot, u, F_B, sc.loads.L_B)
    return sc, jac, (omega, theta, theta_dot, u, F_B, sc.loads.L_B), acc, J


def test_kernel_jacobian_equals_kanes_method_linearization():
    sc, _, state, acc, J_sympy = case()
    acc_k, J = Kernel(sc.model).jacobian(*state)
    assert np.abs(acc_k - acc).max() <= TOL * np.abs(acc).max()
    res = check.jacobian_residual(J_sympy, J)
    assert res <= TOL, f"kc_jacobian differs from KanesMethod.linearize by {res:.3g}"
    assert check.jacobian_residual(J_sympy, 1.000001 * J) > 1e-7   # the comparison can fail


def test_mrp_kinematics_is_sympy_orientations_angular_velocity():
    """SymPy's angular velocity of the quaternion orientation of sigma(t), with sigma' = B omega / 4
    put in, is omega: an identity of rational functions."""
    sig = dynamicsymbols("s1:4")
    w = sp.symbols("w1:4")
    _, (N, B) = dcm_BN(sig)
    rates = mrp_rate_matrix(sig) * sp.Matrix(w) / 4
    omega = B.ang_vel_in(N).to_matrix(B).subs({s.diff(dynamicsymbols._t): r for s, r in zip(sig, rates)})
    assert all(sp.cancel(sp.together(x - wk)) == 0 for x, wk in zip(omega, w))


def test_sim_jacobian_is_the_chain_rule_around_kanes_method_linearization():
    sc, jac, (omega0, theta0, theta_dot0, u0, F_B0, L_B0), acc, J = case()
    n = sc.model.n_total
    x = sp.Matrix(sp.symbols(f"x0:{12 + 2 * n}"))
    p = sp.Matrix(sp.symbols(f"p0:{6 + n}"))
    v, sigma, omega, theta, theta_dot = x[3:6, 0], x[6:9, 0], x[9:12, 0], x[12:12 + n, 0], x[12 + n:, 0]
    C = dcm_BN(list(sigma))[0]
    # the Kane model's arguments: the hub loads are the constant ones plus the inputs, F_N turned into B
    y = sp.Matrix([*omega, *theta, *theta_dot, *(C * (sp.Matrix(sc.loads.F_N) + p[3:6, 0])),
                   *(sp.Matrix(L_B0) + p[0:3, 0]), *(sp.Matrix(u0) + p[6:, 0])])
    y0 = sp.Matrix([*omega0, *theta0, *theta_dot0, *F_B0, *L_B0, *u0])
    # the accelerations as KanesMethod linearized them: the same value and first derivatives at y0
    a = sp.Matrix(acc) + sp.Matrix(J) * (y - y0)
    f = sp.Matrix([*v, *(C.T * a[0:3, 0]), *(mrp_rate_matrix(sigma) * omega / 4), *a[3:6, 0], *theta_dot,
                   *a[6:, 0]])
    at = {**dict(zip(x, jac.x)), **dict.fromkeys(p, 0.0)}
    xdot = np.array(f.xreplace(at), float).ravel()
    A = np.array(f.jacobian(x).xreplace(at), float)
    B = np.array(f.jacobian(p).xreplace(at), float)
    assert np.abs(xdot - jac.xdot).max() <= TOL * np.abs(jac.xdot).max()
    rows = dict(r=slice(0, 3), v=slice(3, 6), sigma=slice(6, 9), omega=slice(9, 12), theta=slice(12, 12 + n),
                theta_dot=slice(12 + n, 12 + 2 * n))
    inputs = dict(L_B=slice(0, 3), F_N=slice(3, 6), u=slice(6, 6 + n))
    for name, (K, S, cols) in dict(A=(jac.A, A, rows), B=(jac.B, B, inputs)).items():
        for rn, rs in rows.items():
            scale = np.abs(S[rs]).max()
            for cn, cs in cols.items():
                # each block against its own size, or its rows' where it is (nearly) zero
                err = np.abs(K[rs, cs] - S[rs, cs]).max() / max(np.abs(S[rs, cs]).max(), 1e-3 * scale, 1e-300)
                assert err <= TOL, f"{name}: d {rn} / d {cn} differs from SymPy's by {err:.3g}"
