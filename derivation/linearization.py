"""sympy.physics.mechanics' own linearization of the Kane model: the oracle of
the exact Jacobians (generated/kanechain_jacobian_body.h) for short chains.

``KanesMethod`` forms the equations of the general model of ``kane.build``
(symbolic angles theta_k(t), the spec's DCMs, symbolic [S0 P]), and its own
``Linearizer`` (``KanesMethod.to_linearizer``) linearizes them about the
operating point: the state (theta; v_B = 0, omega_BN_B, theta_dot), the
accelerations there (from KanesMethod's own mass matrix and forcing) and the
loads.  The instant model, which the other checks use, will not do here: its
DCMs are exact in value and first derivative at theta = 0 only, and the
accelerations hold the DCMs' time derivatives, whose angle derivatives are
second derivatives (it is off by 6e-3 on a random N = 1 model).

The model parameters and the loads (as inputs, dynamicsymbols) are put in as
numbers before the Linearizer differentiates; even so SymPy takes a minute or
two for N = 1 (it differentiates with respect to functions of time by
substitution) and much longer beyond.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp
from sympy.physics.mechanics import dynamicsymbols
from sympy.physics.mechanics.linearize import Linearizer

from . import kane
from .model import Model

_EQUATION_PARTS = ("f_0", "f_1", "f_2", "f_3", "f_4", "f_c", "f_v", "f_a")


@functools.lru_cache(maxsize=None)
def _kanes_method(chain_lengths: tuple[int, ...]):
    km = kane.build(chain_lengths, "general", dcm="symbolic", with_kanes_method=True, forces=False)
    return km, km.kanes_object, km.kanes_object.to_linearizer()


def general_arguments(model: Model) -> list[float]:
    """Numbers for the general model's parameter_symbols(): S-frame parameters and the [S0 P]"""
    hub = model.hub
    args = [hub.mass, *kane._inertia_entries(sp.Matrix(hub.I_Bc_B)), *hub.r_BcB_B]
    for ch in model.chains:
        for b in ch.bodies:
            args += [b.mass, *kane._inertia_entries(sp.Matrix(b.I_Sc_S)), *b.r_ScS_S, *b.r_SP_P, *b.s_hat_S,
                     *np.ravel(b.dcm_S0P)]
    return [float(a) for a in args]


def kanes_jacobian(model: Model, omega_BN_B, theta, theta_dot, u, F_B, L_B) -> np.ndarray:
    """d (rddot_BN_B, omegadot_BN_B, theta_ddot) / d (omega_BN_B, theta, theta_dot, F_B, L_B, u) at
    this state (v_B = 0), by KanesMethod's Linearizer: the kernel's (6 + n) x (9 + 3 n) layout.
    No locked hinges (the Kane model has none)."""
    km, K, lin = _kanes_method(tuple(c.n for c in model.chains))
    n = km.n
    params = dict(zip(km.parameter_symbols(), map(sp.Float, general_arguments(model))))
    loads = km.load_symbols()
    inputs = [dynamicsymbols(f"p_{k}") for k in range(len(loads))]
    sub = {**params, **dict(zip(loads, inputs))}
    values = dict(zip(inputs, map(sp.Float, [*F_B, *L_B, *u])))
    values.update({b.theta: sp.Float(th) for b, th in zip(km.bodies, theta)})
    values.update(zip(km.speeds, map(sp.Float, [0.0, 0.0, 0.0, *omega_BN_B, *theta_dot])))
    # the operating point's accelerations from KanesMethod's own equations, MM u' = forcing
    MM = np.array(K.mass_matrix.xreplace(sub).xreplace(values), float)
    f = np.array(K.forcing.xreplace(sub).xreplace(values), float).reshape(-1)
    values.update(zip(km.udots, map(sp.Float, np.linalg.solve(MM, f))))
    num = Linearizer(*(getattr(lin, p).xreplace(sub) for p in _EQUATION_PARTS), lin.q, lin.u, q_i=lin.q_i,
                     q_d=lin.q_d, u_i=lin.u_i, u_d=lin.u_d, r=inputs, lams=lin.lams)
    A, B = num.linearize(op_point=values, A_and_B=True, simplify=False)
    A, B = np.array(A, float), np.array(B, float)
    # the linearizer's state is (theta; v_B, omega, theta_dot), its rates' rows n.. are (v_B', omega', theta'')
    # (v_B' = rddot_B - omega x v_B = rddot_B at v_B = 0, and its derivatives there too)
    rows = A[n:], B[n:]
    return np.hstack([rows[0][:, n + 3:n + 6], rows[0][:, :n], rows[0][:, n + 6:], rows[1]])
