"""`make check-derivation`: the SymPy Kane model against the paper's printed forms.

One row per (equation, N, method):

symbolic  exact polynomial identity: Kane minus the printed form (as
          corrected in ERRATA.md) is the zero polynomial.  "instant" rows use
          the instant model (general symbolic axes, offsets, inertias, masses,
          rates, accelerations, loads; see kane.py for why it covers every
          configuration); "general angle" rows use the model with a symbolic
          angle theta(t), the spec's DCM and a non-trivial exact zero-angle DCM,
          reduced modulo cos^2 + sin^2 = 1 and |s| = 1.  Residual: number of
          terms left (0 passes).
numeric   random general models and states (derivation/samples.py, seeded),
          20 points: Kane evaluated at the B-frame values of the configuration
          against the printed forms evaluated from the model's own kinematics;
          residual: max over points of max|Kane - paper| / max|Kane|, passes
          at <= 1e-12.  "general angle" rows evaluate the model with symbolic
          angles, S-frame parameters and random zero-angle DCMs instead (its
          kinematics lambdified, Eq. 4 summed numerically).
refute    numeric, the text *as printed* where ERRATA.md corrects it: must
          disagree with Kane (relative residual > 1e-3) or the erratum is void.
linearize the generated kernel's exact Jacobian (kc_jacobian: the accelerations
          with respect to omega_BN_B, theta, theta_dot, F_B, L_B, u) against
          sympy.physics.mechanics' own linearization of the Kane model
          (KanesMethod.to_linearizer, linearization.py) at a random general
          model and non-equilibrium state, one or more chains of N <= 3 in
          all, one with a massless intermediate body; residual: the largest over the six column blocks of
          max|kernel - SymPy| / max|SymPy| in that block (so a small block,
          d/d theta say, cannot hide under a large one), passes at <= 1e-12.
          One point per chain signature: SymPy takes minutes at N = 3.

Exit status is nonzero if any row fails.  `--quick` stops the numeric rows
at N = 3.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..generated._kernels import Kernel
from . import kane
from . import paper_forms as pf
from .linearization import kanes_jacobian
from .polys import PolyContext, nonzero_terms
from .samples import random_model, random_state

NUMERIC_TOL = 1e-12
# (chain lengths, massless (chain, body) pairs) of the "linearize" rows, N <= 3 in all;
# the deep chain (3,) is the slow one: ~15 min and 1.8 GB (KanesMethod alone ~3 min)
LINEARIZE = (((1,), ()), ((2,), ()), ((1, 1), ()), ((2,), ((0, 0),)), ((1, 1, 1), ()), ((3,), ()))
REFUTE_MIN = 1e-3
POINTS = 20

# seconds spent deriving each model (kane.build, and for the symbolic rows the
# conversion to exact polynomials), by (method, N); also charged to the first
# row of each group in the table
DERIVATION_SECONDS: dict[tuple[str, int], float] = {}


@dataclass
class Row:
    equation: str
    n: int
    method: str
    residual: float
    seconds: float
    passed: bool


# ---------------------------------------------------------------------------
# helpers


def _cross(a, b):
    return pf.tilde(a) @ b


@dataclass
class Sides:
    """Kane's quantities and the inputs of the printed forms, in one algebra
    (exact polynomials or floats)."""

    hub: pf.Hub
    chain: pf.Chain
    omega: np.ndarray
    v: np.ndarray
    vdot: np.ndarray
    omegadot: np.ndarray
    theta_ddot: np.ndarray
    F_B: np.ndarray
    L_B: np.ndarray
    u: np.ndarray
    MM: np.ndarray
    nonMM: np.ndarray
    fr: np.ndarray
    V: list           # per body partial velocities (hub first)
    W: list
    acc: list         # per body (no hub)
    alpha: list
    Ath: np.ndarray   # free A_theta, B_theta, C_theta (n x 3, n x 3, n) for Eqs. 52-57
    Bth: np.ndarray
    Cth: np.ndarray

    @property
    def rddot(self):
        return self.vdot + _cross(self.omega, self.v)

    @property
    def udot(self):
        return np.concatenate([self.vdot, self.omegadot, self.theta_ddot])

    def kane_minus_F(self):
        """-(F_r + F*_r) = MM u' + nonMM - F_r."""
        return self.MM @ self.udot + self.nonMM - self.fr


def _comparisons(S: Sides):
    """Yields (equation label, Kane sides, paper sides) for every identity;
    both are lists of arrays in the same algebra, computed lazily so that each
    row's time includes the evaluation of its printed form."""
    ch, hub, n = S.chain, S.hub, S.chain.n
    K = S.kane_minus_F()
    # Table 2
    Vh, Wh = pf.table2_hub(hub, n)
    kv = [S.V[0], S.W[0]]
    pv = [Vh, Wh]
    for i in range(n):
        Vi, Wi = pf.table2_body(ch, i)
        kv += [S.V[i + 1], S.W[i + 1]]
        pv += [Vi, Wi]
    yield ("Table 2 partial velocities", kv, pv)
    yield ("Eq. 26 acceleration of Sc_i",
                [S.acc[i] for i in range(n)],
                [pf.acceleration_Sc(ch, i, S.omega, S.rddot, S.omegadot, S.theta_ddot) for i in range(n)])
    yield ("Eq. 30 angular acceleration of S_i",
                [S.alpha[i] for i in range(n)],
                [pf.angular_acceleration_S(ch, i, S.omega, S.omegadot, S.theta_ddot) for i in range(n)])
    yield ("Eq. 35 translation, F*_1-3",
                [K[0:3]], [pf.eq35_residual_form(hub, [ch], S.omega, S.rddot, S.omegadot, [S.theta_ddot], S.F_B)])
    yield ("Eq. 44 rotation, F*_4-6",
                [K[3:6]], [pf.eq44_residual_form(hub, [ch], S.omega, S.rddot, S.omegadot, [S.theta_ddot], S.L_B)])
    yield ("Eq. 47 effector rows, F*_6+n",
                [K[6:]], [np.array([pf.eq47_residual_form(ch, k, S.omega, S.rddot, S.omegadot, S.theta_ddot, S.u[k])
                                    for k in range(n)])])
    Me = S.MM[6:, 6:]
    yield ("Eq. 48 M_theta", [Me], [pf.effector_mass_matrix(ch)])
    yield ("Eq. 49 A*_theta", [-S.MM[6:, 0:3]], [pf.effector_A_star(ch)])
    yield ("Eq. 50 B*_theta", [-S.MM[6:, 3:6]], [pf.effector_B_star(ch)])
    forcing = S.fr - S.nonMM
    wxv = _cross(S.omega, S.v)
    yield ("Eq. 51 C*_theta", [forcing[6:] + S.MM[6:, 0:3] @ wxv], [pf.effector_C_star(ch, S.omega, S.u)])
    # Eqs. 52-57 claim to be Kane's hub rows (Eqs. 35, 44) once Eq. 11,
    # theta_ddot = A_theta rddot + B_theta omegadot + C_theta, is substituted.
    # Both sides are affine in A_theta, B_theta, C_theta, so the claim is an
    # identity in free A_theta, B_theta, C_theta (Eq. 12, their values, is
    # checked with the solves in the numeric "Eqs. 11-15" row).
    thdd = S.Ath @ S.rddot + S.Bth @ S.omegadot + S.Cth
    udot = np.concatenate([S.rddot - wxv, S.omegadot, thdd])
    kane_hub = (S.MM @ udot + S.nonMM - S.fr)[0:6]
    hs = pf.hub_system(hub, [ch], [(S.Ath, S.Bth, S.Cth)], S.omega, S.F_B, S.L_B)
    x = np.concatenate([S.rddot, S.omegadot])
    paper_hub = np.block([[hs.A, hs.B], [hs.C, hs.D]]) @ x - np.concatenate([hs.v_trans, hs.v_rot])
    yield ("Eqs. 52-57 hub rows after Eq. 11", [kane_hub], [paper_hub])


# ---------------------------------------------------------------------------
# symbolic sides


def _symbolic_sides(km: kane.KaneModel, ctx: PolyContext) -> Sides:
    n = km.n
    kin = km.kin
    chain = pf.Chain(
        s=np.array([ctx.array(k.s_B) for k in kin]),
        r_S=np.array([ctx.array(k.r_S_B) for k in kin]),
        r_Sc=np.array([ctx.array(k.r_Sc_B) for k in kin]),
        I=np.array([ctx.array(k.I_B) for k in kin]),
        m=np.array([ctx(b.mass) for b in km.bodies], dtype=object),
        theta_dot=np.array([ctx(b.speed) for b in km.bodies], dtype=object))
    hub = pf.Hub(ctx(km.hub_mass), ctx.array(km.hub_r), ctx.array(km.hub_I))
    g = lambda xs: np.array([ctx(x) for x in xs], dtype=object)
    return Sides(
        hub=hub, chain=chain, omega=g(km.w), v=g(km.v), vdot=g(km.udots[0:3]),
        omegadot=g(km.udots[3:6]), theta_ddot=g(km.udots[6:]), F_B=ctx.array(km.F_B),
        L_B=ctx.array(km.L_B), u=g([b.torque for b in km.bodies]),
        MM=ctx.array(km.mass_matrix), nonMM=ctx.array(km.nonMM),
        # F_r on the unit sphere: the hinge torque's u |s|^2 is u (small
        # polynomials, reduced once here instead of in every large difference)
        fr=np.array([ctx.reduce(f) for f in ctx.array(km.fr)], dtype=object),
        V=[ctx.array(km.hub.V)] + [ctx.array(k.V) for k in kin],
        W=[ctx.array(km.hub.W)] + [ctx.array(k.W) for k in kin],
        acc=[ctx.array(k.acc) for k in kin], alpha=[ctx.array(k.alpha) for k in kin],
        Ath=ctx.array(backsubstitution_symbols(n)[0]), Bth=ctx.array(backsubstitution_symbols(n)[1]),
        Cth=ctx.array(backsubstitution_symbols(n)[2]))


def backsubstitution_symbols(n: int):
    """Free symbols standing for A_theta, B_theta (n x 3) and C_theta (n)."""
    A = sp.Matrix(n, 3, lambda i, j: sp.Symbol(f"Atheta_{i}_{j}"))
    B = sp.Matrix(n, 3, lambda i, j: sp.Symbol(f"Btheta_{i}_{j}"))
    C = sp.Matrix(n, 1, lambda i, j: sp.Symbol(f"Ctheta_{i}"))
    return A, B, C


def _all_exprs(km: kane.KaneModel):
    exprs = [*km.mass_matrix, *km.nonMM, *km.fr]
    for k in (km.hub, *km.kin):
        exprs += [*k.V, *k.W, *k.acc, *k.alpha, *k.s_B, *k.r_S_B, *k.r_Sc_B, *k.I_B]
    return exprs


def _context(km: kane.KaneModel, general: bool) -> PolyContext:
    extra = [*km.speeds, *km.udots, *km.load_symbols(), *km.parameter_symbols(),
             *(x for M in backsubstitution_symbols(km.n) for x in M)]
    # |s| = 1 enters even at the instant: the hinge torque u s_hat has
    # generalized active force u |s|^2.
    axes = [tuple(b.s) for b in km.bodies]
    angles = [b.theta for b in km.bodies] if general else []
    return PolyContext(_all_exprs(km), extra, unit_axes=axes, angles=angles)


def symbolic_rows(n: int, general: bool = False) -> list[Row]:
    t0 = time.perf_counter()
    if general:
        km = kane.build((n,), "general", dcm=exact_dcms(n))
        label = "symbolic, general angle"
    else:
        km = kane.build((n,), "instant")
        label = "symbolic, instant"
    ctx = _context(km, general)
    S = _symbolic_sides(km, ctx)
    setup = time.perf_counter() - t0
    rows = []
    t1 = time.perf_counter()
    for eq, ks, ps in _comparisons(S):
        terms = sum(nonzero_terms(ctx, np.asarray(k) - np.asarray(p)) for k, p in zip(ks, ps))
        rows.append(Row(eq, n, label, float(terms), time.perf_counter() - t1, terms == 0))
        t1 = time.perf_counter()
    rows[0].seconds += setup   # the derivation itself, charged to the first row
    DERIVATION_SECONDS[(label, n)] = setup
    if general:
        rows.append(_poisson_row(km, ctx, n))
    return rows


def _poisson_row(km, ctx, n) -> Row:
    """Poisson's equation: the angular velocity SymPy derives from the spec
    DCM, omega~ = -[S S0]' [S S0]^T, is theta_dot s_hat on |s| = 1."""
    t0 = time.perf_counter()
    terms = 0
    for b, w in zip(km.bodies, km.derived_omega):
        # SymPy's trigsimp returns multiple angles (sin 2 theta): expand them
        w = sp.expand_trig(w.xreplace({b.theta.diff(kane.T): b.speed}))
        terms += nonzero_terms(ctx, ctx.array(w) - ctx.array(b.speed * b.s))
    return Row("Poisson: omega from the spec DCM = theta_dot s", n, "symbolic, general angle",
               float(terms), time.perf_counter() - t0, terms == 0)


def exact_dcms(n: int) -> tuple:
    """Exact proper rotations for the symbolic general-angle rows: signed
    permutations (det +1, none the identity), so the zero-angle DCM is not
    trivial yet keeps the polynomials small.  Random rotations are in the
    numeric rows."""
    base = (((0, -1, 0), (0, 0, 1), (-1, 0, 0)),
            ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
            ((1, 0, 0), (0, 0, -1), (0, 1, 0)))
    return tuple(tuple(tuple(sp.Integer(x) for x in row) for row in base[k % 3]) for k in range(n))


def kanes_method_row(n: int) -> Row:
    """The partial-velocity sums of kane.build against sympy's KanesMethod."""
    t0 = time.perf_counter()
    km = kane.build((n,), "general", dcm=exact_dcms(n), with_kanes_method=True)
    ctx = _context(km, True)
    MM_k, f_k = km.kanes_method
    terms = nonzero_terms(ctx, ctx.array(km.mass_matrix) - ctx.array(MM_k))
    terms += nonzero_terms(ctx, ctx.array(km.forcing) - ctx.array(f_k))
    return Row("Eq. 4 sums = sympy KanesMethod", n, "symbolic, general angle", float(terms),
               time.perf_counter() - t0, terms == 0)


# ---------------------------------------------------------------------------
# numeric sides


@functools.lru_cache(maxsize=None)
def _numeric_functions(n: int, general: bool = False):
    """Kane's outputs lambdified.  Instant model: arguments are the B-frame
    values of a configuration; outputs MM, nonMM, F_r and the kinematics.
    General model (symbolic angles and zero-angle DCMs, S-frame parameters):
    the kinematics only; Eq. 4 is summed numerically in _general_forces."""
    km = (kane.build((n,), "general", dcm="symbolic", forces=False) if general
          else kane.build((n,), "instant"))
    rep = kane.speed_symbols(km)
    angles = [sp.Symbol(f"theta_{k}_value") for k in range(n)]
    if general:
        rep.update({b.theta: a for b, a in zip(km.bodies, angles)})
    bodies = [km.hub, *km.kin]
    outs = [km.fr, [k.V for k in bodies], [k.W for k in bodies], [k.acc for k in bodies],
            [k.alpha for k in bodies], [k.omega_N for k in bodies], [k.I_B for k in bodies]]
    if not general:
        outs += [km.mass_matrix, km.nonMM]

    def sub(x):
        return [sub(y) for y in x] if isinstance(x, list) else x.xreplace(rep)

    args = [km.parameter_symbols(), angles, [rep[u] for u in km.speeds], [rep[u] for u in km.udots],
            km.load_symbols()]
    return km, sp.lambdify(args, [sub(o) for o in outs], modules="numpy", cse=True)


def _general_forces(fn, args_but_udot, masses, udot):
    """Eq. 4 summed numerically over the general model's kinematics:
    -F*(u') = sum V^T m a(u') + W^T (I alpha(u') + omega x I omega).
    The accelerations are affine in u', so MM's columns are differences."""
    params, theta, speeds, loads = args_but_udot

    def minus_frstar(ud):
        _, V, W, acc, alpha, om, I = fn(params, theta, speeds, ud, loads)
        out = 0.0
        for m, Vk, Wk, ak, alk, wk, Ik in zip(masses, V, W, acc, alpha, om, I):
            Vk, Wk, Ik = np.array(Vk, float), np.array(Wk, float), np.array(Ik, float)
            ak, alk, wk = (np.array(x, float).reshape(-1) for x in (ak, alk, wk))
            out = out + Vk.T @ (m * ak) + Wk.T @ (Ik @ alk + np.cross(wk, Ik @ wk))
        return out

    o = len(udot)
    nonMM = minus_frstar(np.zeros(o))
    MM = np.column_stack([minus_frstar(np.eye(o)[k]) - nonMM for k in range(o)])
    return MM, nonMM


def _general_arguments(model) -> list[float]:
    """S-frame parameters and [S0 P] of a one-chain Model, in parameter_symbols() order."""
    hub = model.hub
    I6 = lambda I: [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[1, 2], I[0, 2]]
    out = [hub.mass, *I6(hub.I_Bc_B), *hub.r_BcB_B]
    for b in model.chains[0].bodies:
        out += [b.mass, *I6(b.I_Sc_S), *b.r_ScS_S, *b.r_SP_P, *b.s_hat_S, *np.ravel(b.dcm_S0P)]
    return [float(x) for x in out]


def _numeric_sides(n: int, rng, general: bool = False) -> Sides:
    km, fn = _numeric_functions(n, general)
    model = random_model(rng, (n,))
    st = random_state(rng, model)
    udot = rng.uniform(-1.0, 1.0, 6 + n)
    speeds = np.concatenate([st.v_B, st.omega_BN_B, st.theta_dot])
    loads = np.concatenate([st.F_B, st.L_B, st.u])
    params = _general_arguments(model) if general else kane.instant_arguments(km, model, st.theta)
    out = fn(params, st.theta, speeds, udot, loads)
    fr, V, W, acc, alpha = out[0:5]
    if general:
        masses = [model.hub.mass] + [b.mass for b in model.chains[0].bodies]
        MM, nonMM = _general_forces(fn, (params, st.theta, speeds, loads), masses, udot)
    else:
        MM, nonMM = out[7:9]
    acc, alpha = acc[1:], alpha[1:]     # V, W keep the hub first; accelerations are the bodies'
    f = lambda x: np.array(x, float)
    vec = lambda x: np.array(x, float).reshape(-1)
    chain = pf.chains_at(model, st.theta, st.theta_dot)[0]
    return Sides(hub=pf.hub_of(model), chain=chain, omega=st.omega_BN_B, v=st.v_B, vdot=udot[0:3],
                 omegadot=udot[3:6], theta_ddot=udot[6:], F_B=st.F_B, L_B=st.L_B, u=st.u,
                 MM=f(MM), nonMM=vec(nonMM), fr=vec(fr), V=[f(x) for x in V], W=[f(x) for x in W],
                 acc=[vec(x) for x in acc], alpha=[vec(x) for x in alpha],
                 Ath=rng.uniform(-1, 1, (n, 3)), Bth=rng.uniform(-1, 1, (n, 3)), Cth=rng.uniform(-1, 1, n))


def _rel(ks, ps) -> float:
    num = max(float(np.max(np.abs(np.asarray(k, float) - np.asarray(p, float)))) for k, p in zip(ks, ps))
    den = max(float(np.max(np.abs(np.asarray(k, float)))) for k in ks)
    return num / max(den, 1e-300)


def numeric_rows(n: int, points: int = POINTS, seed: int = 20240, general: bool = False) -> list[Row]:
    t0 = time.perf_counter()
    _numeric_functions(n, general)
    setup = time.perf_counter() - t0
    rng = np.random.default_rng(seed + n + (1000 if general else 0))
    label = "numeric, general angle" if general else "numeric"
    worst: dict[str, float] = {}
    times: dict[str, float] = {}
    accel = 0.0
    for _ in range(points):
        S = _numeric_sides(n, rng, general)
        t1 = time.perf_counter()
        for eq, ks, ps in _comparisons(S):
            worst[eq] = max(worst.get(eq, 0.0), _rel(ks, ps))
            times[eq] = times.get(eq, 0.0) + time.perf_counter() - t1
            t1 = time.perf_counter()
        accel = max(accel, _acceleration_residual(S))
        times["accel"] = times.get("accel", 0.0) + time.perf_counter() - t1
    rows = [Row(eq, n, label, r, times[eq], r <= NUMERIC_TOL) for eq, r in worst.items()]
    rows[0].seconds += setup
    DERIVATION_SECONDS[(label, n)] = setup
    rows.append(Row("Eqs. 11-15 accelerations (Schur, backsubst.)", n, label, accel, times["accel"],
                    accel <= NUMERIC_TOL))
    return rows


def _acceleration_residual(S: Sides) -> float:
    """The printed solve chain (Eqs. 48-51, 12, 52-57, 14, 15, 11) against the
    full solve of Kane's MM u' = forcing."""
    x = np.linalg.solve(S.MM, S.fr - S.nonMM)
    kane_acc = np.concatenate([x[0:3] + np.cross(S.omega, S.v), x[3:6], x[6:]])
    r, w, th = pf.bsm_accelerations(S.hub, [S.chain], S.omega, S.F_B, S.L_B, [S.u])
    paper = np.concatenate([r, w, th[0]])
    return float(np.max(np.abs(kane_acc - paper)) / np.max(np.abs(kane_acc)))


def refute_rows(n: int = 3, points: int = 5, seed: int = 777) -> list[Row]:
    """The printed text where ERRATA.md corrects it must disagree with Kane."""
    rng = np.random.default_rng(seed)
    worst: dict[str, float] = {}
    t0 = time.perf_counter()
    for _ in range(points):
        S = _numeric_sides(n, rng)
        ch, hub = S.chain, S.hub
        lit = pf.literal_hinge_reading(ch)
        cases = {
            "Table 2 as printed: +[r~_Sc_i/S_j] s_j": (
                [S.V[i + 1] for i in range(n)], [pf.table2_body(ch, i, sign=+1)[0] for i in range(n)]),
            "Eq. 26 with r'_Sc_i/S_j taken in S_j": (
                S.acc, [pf.acceleration_Sc(ch, i, S.omega, S.rddot, S.omegadot, S.theta_ddot, "S_j")
                        for i in range(n)]),
            "Eq. 26 with r'_Sc_i/S_j inertial": (
                S.acc, [pf.acceleration_Sc(ch, i, S.omega, S.rddot, S.omegadot, S.theta_ddot, "N")
                        for i in range(n)]),
            "Eq. 48 as printed: r_S_i, [I_S_i,S_i]": ([S.MM[6:, 6:]], [pf.effector_mass_matrix(lit)]),
            "Eq. 35 as printed: r_S_i for r_Sc_i": (
                [S.kane_minus_F()[0:3]],
                [pf.eq35_residual_form(hub, [lit], S.omega, S.rddot, S.omegadot, [S.theta_ddot], S.F_B)]),
        }
        for eq, (ks, ps) in cases.items():
            worst[eq] = max(worst.get(eq, 0.0), _rel(ks, ps))
    dt = (time.perf_counter() - t0) / max(1, len(worst))
    return [Row(eq, n, "refute (printed must fail)", r, dt, r > REFUTE_MIN) for eq, r in worst.items()]


# ---------------------------------------------------------------------------


EQ_W, METHOD_W = 46, 26


def jacobian_residual(J_sympy, J) -> float:
    """The largest over the column blocks (omega, theta, theta_dot, F_B, L_B, u) of
    max|J - J_sympy| / max|J_sympy| in the block: a small block cannot hide under a large one."""
    n = (J_sympy.shape[1] - 9) // 3
    blocks = np.split(np.arange(9 + 3 * n), [3, 3 + n, 3 + 2 * n, 6 + 2 * n, 9 + 2 * n])
    return max(_rel([J_sympy[:, c]], [J[:, c]]) for c in blocks)


def linearize_row(lengths: tuple[int, ...], massless=(), seed: int = 1313) -> Row:
    """kc_jacobian = KanesMethod's linearization at one random general model and state;
    ``massless``: (chain, body) pairs of massless, inertialess intermediate bodies."""
    rng = np.random.default_rng(seed + sum(lengths))
    model = random_model(rng, lengths, massless=massless)
    st = random_state(rng, model)
    t0 = time.perf_counter()
    _, J_sympy = kanes_jacobian(model, st.omega_BN_B, st.theta, st.theta_dot, st.u, st.F_B, st.L_B)
    _, J = Kernel(model).jacobian(st.omega_BN_B, st.theta, st.theta_dot, st.u, st.F_B, st.L_B)
    res = jacobian_residual(J_sympy, J)
    name = ("Jacobian = KanesMethod.linearize" + (f" {lengths}" if len(lengths) > 1 else "")
            + (f", {len(massless)} massless" if massless else ""))
    return Row(name, sum(lengths), "linearize", res, time.perf_counter() - t0, res <= NUMERIC_TOL)


def _header(out=sys.stdout) -> None:
    print(f"{'equation':<{EQ_W}}  N  {'method':<{METHOD_W}}  {'max residual':>12}  {'time s':>7}  result",
          file=out)


def _print_row(r: Row, out=sys.stdout) -> None:
    res = f"{int(r.residual)} terms" if r.method.startswith("symbolic") else f"{r.residual:.2e}"
    print(f"{r.equation:<{EQ_W}}  {r.n}  {r.method:<{METHOD_W}}  {res:>12}  {r.seconds:7.2f}  "
          f"{'pass' if r.passed else 'FAIL'}", file=out, flush=True)


def run(symbolic_n=(1, 2, 3), general_n=(1,), kanes_n=(1,), numeric_n=(1, 2, 3, 4, 6),
        numeric_general_n=(1, 2), points=POINTS, refute=True, linearize=LINEARIZE, echo=True) -> list[Row]:
    """All rows; printed as they complete when `echo`."""
    rows: list[Row] = []
    if echo:
        _header()

    def add(new):
        rows.extend(new)
        if echo:
            for r in new:
                _print_row(r)

    for n in symbolic_n:
        add(symbolic_rows(n))
    for n in general_n:
        add(symbolic_rows(n, general=True))
    for n in kanes_n:
        add([kanes_method_row(n)])
    for n in numeric_general_n:
        add(numeric_rows(n, points, general=True))
    for n in numeric_n:
        add(numeric_rows(n, points))
    if refute:
        add(refute_rows())
    for lengths, massless in linearize:
        add([linearize_row(lengths, massless)])
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N <= 3 only")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = run(numeric_n=(1, 2, 3) if args.quick else (1, 2, 3, 4, 6))
    total = time.perf_counter() - t0
    failed = [r for r in rows if not r.passed]
    sym = [r for r in rows if r.method.startswith("numeric")] or [Row("", 0, "", 0.0, 0.0, True)]
    print("\nderivation time (model build, lambdify or exact conversion): "
          + "; ".join(f"{m} N={n} {t:.1f} s" for (m, n), t in DERIVATION_SECONDS.items()))
    print(f"{len(rows)} rows, {len(failed)} failed; largest numeric residual "
          f"{max(r.residual for r in sym):.2e}; total wall time {total:.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
