"""sympy.physics.mechanics' own linearization of the Kane model: the oracle of
the exact Jacobians (generated/kanechain_jacobian_body.h) for short chains.

``KanesMethod`` forms the equations of the general model of ``kane.build``
(symbolic angles theta_k(t), the spec's DCMs, [S0 P] a parameter), and its
own ``Linearizer`` (``KanesMethod.to_linearizer``) linearizes them about the
operating point: the state (theta; v_B = 0, omega_BN_B, theta_dot), the
accelerations there (from KanesMethod's own mass matrix and forcing) and the
loads (the model's inputs, dynamicsymbols, found by to_linearizer as its r).
The instant model, which the other checks use, will not do here: its DCMs
are exact in value and first derivative at theta = 0 only, and the
accelerations hold the DCMs' time derivatives, whose angle derivatives are
second derivatives (it is off by 6e-3 on a random N = 1 model).

What keeps this within minutes up to N = 3, and what is and is not put in:

- the model parameters (masses, inertias, offsets, axes, [S0 P] of a random
  general ``Model``) are numbers before KanesMethod forms anything
  (``kane.build(parameters=...)``): they are constants, so nothing derived
  changes but the size of the expressions.  The generalized coordinates,
  speeds, their derivatives and the inputs stay symbolic until the
  Linearizer has differentiated; the operating point goes in after, as
  ``Linearizer.linearize(op_point=...)`` does it;
- each of the Linearizer's equations (f_0 ... f_a of to_linearizer) is
  rewritten as its expanded polynomial in cos theta_k, sin theta_k and the
  speeds, accelerations and inputs (floating-point coefficients, reduced
  with cos^2 + sin^2 = 1): the same functions of time, with no shared
  nested products for SymPy's differentiation (which substitutes a Dummy
  for each function it differentiates by, through the whole expression) to
  walk again and again.  A new ``Linearizer`` of those equations, with
  to_linearizer's own coordinates, speeds and inputs, then linearizes.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.physics.mechanics.linearize import Linearizer
from sympy.polys.domains import RR

from . import kane
from .model import Model
from .polys import PolyContext

_EQUATION_PARTS = ("f_0", "f_1", "f_2", "f_3", "f_4", "f_c", "f_v", "f_a")


def general_arguments(model: Model) -> list[float]:
    """Numbers for the general model's parameter_symbols(): S-frame parameters and the [S0 P]"""
    hub = model.hub
    args = [hub.mass, *kane._inertia_entries(sp.Matrix(hub.I_Bc_B)), *hub.r_BcB_B]
    for ch in model.chains:
        for b in ch.bodies:
            args += [b.mass, *kane._inertia_entries(sp.Matrix(b.I_Sc_S)), *b.r_ScS_S, *b.r_SP_P, *b.s_hat_S,
                     *np.ravel(b.dcm_S0P)]
    return [float(a) for a in args]


def kanes_method(model: Model) -> kane.KaneModel:
    """The general Kane model of ``model``'s chains with its parameters put in and the loads as
    inputs, and sympy's KanesMethod of it (``kanes_object``)."""
    return kane.build(tuple(c.n for c in model.chains), "general", dcm="symbolic", with_kanes_method=True,
                      forces=False, parameters=tuple(general_arguments(model)), inputs=True)


def _expanded(km: kane.KaneModel, matrices):
    """The matrices' entries as expanded polynomials (see the module docstring)."""
    entries = [x for M in matrices for x in M]
    ctx = PolyContext(entries, angles=[b.theta for b in km.bodies], domain=RR)
    return [M.applyfunc(lambda x: ctx.expr(ctx.reduce(ctx(x)))) for M in matrices]


def kanes_jacobian(model: Model, omega_BN_B, theta, theta_dot, u, F_B, L_B) -> tuple[np.ndarray, np.ndarray]:
    """(rddot_BN_B, omegadot_BN_B, theta_ddot) at this state (v_B = 0), from KanesMethod's
    MM u' = forcing, and their derivatives with respect to (omega_BN_B, theta, theta_dot, F_B, L_B,
    u) by KanesMethod's Linearizer: the kernel's (6 + n) x (9 + 3 n) layout (kc_jacobian's pair).
    No locked hinges (the Kane model has none)."""
    km = kanes_method(model)
    K, n = km.kanes_object, km.n
    lin = K.to_linearizer()
    *parts, MM, forcing = _expanded(km, [getattr(lin, p) for p in _EQUATION_PARTS]
                                    + [K.mass_matrix, K.forcing])
    values = {b.theta: sp.Float(th) for b, th in zip(km.bodies, theta)}
    values.update(zip(km.speeds, map(sp.Float, [0.0, 0.0, 0.0, *omega_BN_B, *theta_dot])))
    values.update(zip(km.load_symbols(), map(sp.Float, [*F_B, *L_B, *u])))
    # the operating point's accelerations from KanesMethod's own equations, MM u' = forcing
    MM = np.array(MM.xreplace(values), float)
    f = np.array(forcing.xreplace(values), float).reshape(-1)
    udot = np.linalg.solve(MM, f)
    values.update(zip(km.udots, map(sp.Float, udot)))
    num = Linearizer(*parts, lin.q, lin.u, q_i=lin.q_i, q_d=lin.q_d, u_i=lin.u_i, u_d=lin.u_d, r=lin.r,
                     lams=lin.lams)
    A, B = num.linearize(op_point=values, A_and_B=True, simplify=False)
    A, B = np.array(A, float), np.array(B, float)
    # the linearizer's state is (theta; v_B, omega, theta_dot), its rates' rows n.. are (v_B', omega', theta'')
    # (v_B' = rddot_B - omega x v_B = rddot_B at v_B = 0, and its derivatives there too); its
    # inputs are in to_linearizer's order, put in the kernel's (F_B, L_B, u)
    if set(lin.r) != set(km.load_symbols()):
        raise ValueError(f"the linearizer's inputs {list(lin.r)} are not the model's loads")
    column = {r: j for j, r in enumerate(lin.r)}
    inputs = [column[r] for r in km.load_symbols()]
    return udot, np.hstack([A[n:, n + 3:n + 6], A[n:, :n], A[n:, n + 6:], B[n:][:, inputs]])
