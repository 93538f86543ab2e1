"""C assignment lists of the SymPy Kane equations, for an independent kernel.

For one chain of n = 1..3 bodies this emits, from the Kane model of
``kane.py``, the full (6+n) x (6+n) mass matrix MM and forcing f of
MM [rddot_BN_B, omegadot_BN_B, theta_ddot] = f, as straight-line C99 code
over the runtime parameters in the ``kc_model`` layout (docs: kc_context,
generated/kanechain_kernel.h).  The B-frame velocity of B is taken as zero,
so the first three speed derivatives are rddot_BN_B itself.

The code has four stages, each a list of assignments:
  1. cos and sin of every angle;
  2. the spec's DCMs: [S_k P] = [S_k S_k0](theta_k) [S_k0 P], [B S_k] = [B P] [S_k P]^T;
  3. the instant model's parameters: axis, offsets and inertia of every body
     in B components (the symbols of kane.build(..., "instant"));
  4. MM (lower triangle; MM is symmetric) and f, common subexpressions
     eliminated by sympy.cse, printed by sympy's C99 printer.

Everything is returned as plain data (``KernelCode``); the codegen helper
renders it through its templates.  Output is deterministic: symbol names are
fixed by position, cse temporaries are numbered in order.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter

from . import kane

MAX_N = 3


@dataclass(frozen=True)
class KernelCode:
    n: int
    inputs: tuple[tuple[str, str, int], ...]   # (C name, kc_model field or argument, index); only those read
    outputs: tuple[str, ...]                   # names assigned last: M_i_j (i >= j), f_i
    assignments: tuple[tuple[str, str], ...]   # (lhs, C99 rhs), in order; every lhs is a new const double
    mass_matrix: tuple[tuple[str, ...], ...]   # (6+n) x (6+n) output names (symmetric: M_i_j for i >= j)
    forcing: tuple[str, ...]                   # 6+n output names


def _input_symbols(n: int):
    """Runtime inputs, named after the kc_model fields and the kc_dynamics
    arguments; body k's entries are at k*3 + j / k*9 + 3*i + j of the chain."""
    def arr(field, count):
        return [(sp.Symbol(f"{field}_{i}"), field, i) for i in range(count)]
    ins = [(sp.Symbol("hub_mass"), "hub_mass", 0)]
    ins += arr("hub_I_Bc_B", 9) + arr("hub_r_BcB_B", 3)
    ins += arr("mass", n) + arr("I_Sc_S", 9 * n) + arr("r_ScS_S", 3 * n) + arr("r_SP_P", 3 * n)
    ins += arr("s_hat_S", 3 * n) + arr("dcm_S0P", 9 * n)
    ins += arr("omega_BN_B", 3) + arr("theta", n) + arr("theta_dot", n)
    ins += arr("F_B", 3) + arr("L_B", 3) + arr("u", n)
    return ins


def _m3(symbols, base):
    return sp.Matrix(3, 3, [symbols[base + k] for k in range(9)])


def _v3(symbols, base):
    return sp.Matrix([symbols[base + k] for k in range(3)])


@functools.lru_cache(maxsize=None)
def generate(n: int) -> KernelCode:
    if not 1 <= n <= MAX_N:
        raise ValueError(f"symbolic kernels exist for 1 <= n <= {MAX_N}, got {n}")
    km = kane.build((n,), "instant")
    ins = _input_symbols(n)
    S = {str(sym): sym for sym, _, _ in ins}
    get = lambda field: [S[f"{field}_{i}"] for i in range(sum(1 for _, f, _ in ins if f == field))]
    I_S, r_ScS, r_SP, s_S, D = (get(f) for f in ("I_Sc_S", "r_ScS_S", "r_SP_P", "s_hat_S", "dcm_S0P"))
    theta = get("theta")
    stages: list[tuple[sp.Symbol, sp.Expr]] = []

    # stage 1: trigonometry
    ct = [sp.Symbol(f"cos_theta_{k}") for k in range(n)]
    st = [sp.Symbol(f"sin_theta_{k}") for k in range(n)]
    for k in range(n):
        stages += [(ct[k], sp.cos(theta[k])), (st[k], sp.sin(theta[k]))]

    # stage 2: DCMs (spec convention) and stage 3: B-frame parameters
    dcm_BP = sp.eye(3)
    values = {}
    for k, b in enumerate(km.bodies):
        s = _v3(s_S, 3 * k)
        st_ = kane.tilde(s)
        dcm_SS0 = ct[k] * sp.eye(3) - st[k] * st_ + (1 - ct[k]) * s * s.T
        dcm_SP_expr = dcm_SS0 * _m3(D, 9 * k)
        dcm_SP = sp.Matrix(3, 3, [sp.Symbol(f"dcm_SP{k}_{i}{j}") for i in range(3) for j in range(3)])
        stages += [(dcm_SP[i, j], dcm_SP_expr[i, j]) for i in range(3) for j in range(3)]
        dcm_BS_expr = dcm_BP * dcm_SP.T
        dcm_BS = sp.Matrix(3, 3, [sp.Symbol(f"dcm_BS{k}_{i}{j}") for i in range(3) for j in range(3)])
        stages += [(dcm_BS[i, j], dcm_BS_expr[i, j]) for i in range(3) for j in range(3)]
        I_B = dcm_BS * _m3(I_S, 9 * k) * dcm_BS.T
        rho_B = dcm_BP * _v3(r_SP, 3 * k)
        d_B = dcm_BS * _v3(r_ScS, 3 * k)
        s_B = dcm_BS * s
        for sym, val in zip(b.r_SP, rho_B):
            values[sym] = val
        for sym, val in zip(b.r_ScS, d_B):
            values[sym] = val
        for sym, val in zip(b.s, s_B):
            values[sym] = val
        for sym, val in zip(kane._inertia_entries(b.I_S), kane._inertia_entries(I_B)):
            values[sym] = val
        dcm_BP = dcm_BS
    stage3 = [(sym, values[sym]) for b in km.bodies
              for sym in (*b.r_SP, *b.r_ScS, *b.s, *kane._inertia_entries(b.I_S))]
    stages += stage3

    # stage 4: Kane's MM and forcing at v_B = 0
    direct = {km.hub_mass: S["hub_mass"]}
    for sym, idx in zip(kane._inertia_entries(km.hub_I), (0, 4, 8, 1, 5, 2)):
        direct[sym] = S[f"hub_I_Bc_B_{idx}"]
    for j in range(3):
        direct[km.hub_r[j]] = S[f"hub_r_BcB_B_{j}"]
        direct[km.F_B[j]] = S[f"F_B_{j}"]
        direct[km.L_B[j]] = S[f"L_B_{j}"]
        direct[km.v[j]] = sp.Integer(0)
        direct[km.w[j]] = S[f"omega_BN_B_{j}"]
    for k, b in enumerate(km.bodies):
        direct[b.mass] = S[f"mass_{k}"]
        direct[b.speed] = S[f"theta_dot_{k}"]
        direct[b.torque] = S[f"u_{k}"]
    o = 6 + n
    MM = km.mass_matrix.xreplace(direct)
    f = km.forcing.xreplace(direct)
    names, exprs = [], []
    for i in range(o):
        for j in range(i + 1):
            names.append(f"M_{i}_{j}")
            exprs.append(MM[i, j])
    for i in range(o):
        names.append(f"f_{i}")
        exprs.append(f[i])
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"), order="canonical")

    # inputs the code reads (the symmetric inertias use the upper triangle only)
    used = set().union(*(e.free_symbols for _, e in stages), *(e.free_symbols for _, e in temps),
                       *(e.free_symbols for e in reduced))
    ins = [x for x in ins if x[0] in used]

    printer = C99CodePrinter()
    code = printer.doprint
    assignments = [(str(lhs), code(rhs)) for lhs, rhs in stages]
    assignments += [(str(lhs), code(rhs)) for lhs, rhs in temps]
    assignments += [(name, code(e)) for name, e in zip(names, reduced)]
    mass = tuple(tuple(f"M_{max(i, j)}_{min(i, j)}" for j in range(o)) for i in range(o))
    return KernelCode(n=n, inputs=tuple((str(sym), field, i) for sym, field, i in ins),
                      outputs=tuple(names), assignments=tuple(assignments), mass_matrix=mass,
                      forcing=tuple(f"f_{i}" for i in range(o)))
