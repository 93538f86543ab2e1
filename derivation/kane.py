"""SymPy Kane model of a rigid hub carrying chains of sequentially rotating bodies.

Everything is derived from first principles with ``sympy.physics.mechanics``:
frames, points and rigid bodies are placed by position vectors; velocities and
accelerations are inertial time derivatives of those positions (SymPy's
``Vector.dt`` applies the transport theorem); partial velocities are
derivatives with respect to the generalized speeds; the generalized active
forces F_r (Eq. 3) and inertia forces F*_r (Eq. 4) are summed from them, the
coefficients of u' taken as derivatives of the accelerations (so the mass
matrix's symmetry is a result, not an assumption).  SymPy's ``KanesMethod``
forms the same equations on request, as a cross-check.  No equation of the
paper is used here: this module is what the paper's recursive forms are
checked against (``check.py``, ``paper_forms.py``).

Generalized speeds (Eq. 16), all vectors in hub-frame B components:
    u = [v_B (3), omega_BN (3), theta_dot_1 .. theta_dot_n]
with v_B the inertial velocity of point B.  Kane's equations are
    F_r + F*_r = 0,    -F*_r = sum_k MM[r, k] u_k' + nonMM[r],
so ``mass_matrix`` (MM) and ``forcing`` (F_r - nonMM) give MM u' = forcing.

Two configurations of the same model:

``general``  body i has a frame S_i0 fixed in its parent with
             [S_i0 P] = dcm_S0P (symbolic or numeric), and S_i turns about
             s_hat by theta_i(t) with the spec's DCM
             [S_i S_i0] = cos I - sin [s~] + (1 - cos) s s^T.
             SymPy derives omega_{S_i/S_i0} from that DCM (Poisson's equation);
             the result, kept in ``derived_omega``, equals theta_dot s_hat only
             on the unit sphere |s| = 1, which the check proves; the frame is
             then given omega_{S_i/S_i0} = u_{6+i} s_hat.
``instant``  the general model at the instant theta = 0 with dcm_S0P = I
             (the DCM as its first-order Taylor polynomial in theta, exact in
             value and first derivative, all that is differentiated):
             every body frame coincides with B at that instant, so each body
             parameter *is* its B-frame component.  Kane's F*_r at an instant
             depends only on the instantaneous vectors (axes, offsets,
             inertias) and rates, and any configuration of any chain is such
             an instant after a constant change of each body's basis, so this
             small polynomial model covers every configuration: evaluate it at
             the B-frame values of the real configuration
             (``b_frame_parameters``).  ``check.py`` proves the two agree.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.physics.mechanics import (KanesMethod, Point, ReferenceFrame, RigidBody,
                                     dynamicsymbols, inertia)
from sympy.physics.vector import partial_velocity

from .model import Model

T = dynamicsymbols._t
AXES = "xyz"
# the six independent entries of a symmetric inertia, in sympy's inertia() order
INERTIA_KEYS = ("xx", "yy", "zz", "xy", "yz", "zx")


def _vec(frame: ReferenceFrame, col) -> sp.Expr:
    return col[0] * frame.x + col[1] * frame.y + col[2] * frame.z


def tilde(v) -> sp.Matrix:
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def prv_dcm(s, theta) -> sp.Matrix:
    """[S S0] of the spec: rotation by theta about the unit axis s."""
    s = sp.Matrix(s)
    return sp.cos(theta) * sp.eye(3) - sp.sin(theta) * tilde(s) + (1 - sp.cos(theta)) * s * s.T


def _sym_inertia(prefix: str) -> tuple[sp.Matrix, tuple[sp.Symbol, ...]]:
    xx, yy, zz, xy, yz, zx = (sp.Symbol(f"{prefix}_{k}") for k in INERTIA_KEYS)
    return sp.Matrix([[xx, xy, zx], [xy, yy, yz], [zx, yz, zz]]), (xx, yy, zz, xy, yz, zx)


def _sym_vec(prefix: str, kind=sp.Symbol) -> sp.Matrix:
    return sp.Matrix([kind(f"{prefix}_{a}") for a in AXES])


@dataclass(frozen=True)
class BodySymbols:
    """Parameters of body k (global index over all chains, 0-based) and its
    hinge: mass, inertia about Sc (S comps), r_{Sc/S} (S comps),
    r_{S/P} (parent comps), spin axis (S comps), [S0 P], angle, speed."""

    mass: sp.Symbol
    I_S: sp.Matrix
    r_ScS: sp.Matrix
    r_SP: sp.Matrix
    s: sp.Matrix
    dcm_S0P: sp.Matrix
    theta: sp.Function
    speed: sp.Function
    torque: sp.Symbol


@dataclass(frozen=True)
class BodyKinematics:
    """What the derivation produced for one body, B components."""

    s_B: sp.Matrix        # spin axis
    r_S_B: sp.Matrix      # r_{S/B}, hinge point
    r_Sc_B: sp.Matrix     # r_{Sc/B}, center of mass
    I_B: sp.Matrix        # [I_{S,Sc}]
    V: sp.Matrix          # 3 x (6+n): partial velocities of Sc (column r = d v_Sc / d u_r)
    W: sp.Matrix          # 3 x (6+n): partial angular velocities of S
    acc: sp.Matrix        # inertial acceleration of Sc, in terms of u and u'
    alpha: sp.Matrix      # inertial angular acceleration of S
    omega_N: sp.Matrix    # omega_{S/N}


@dataclass(frozen=True)
class KaneModel:
    chain_lengths: tuple[int, ...]
    angles: str
    hub_mass: sp.Symbol
    hub_I: sp.Matrix
    hub_r: sp.Matrix
    bodies: tuple[BodySymbols, ...]
    v: tuple                    # v_B components (dynamicsymbols)
    w: tuple                    # omega_BN components
    speeds: tuple               # all generalized speeds u_1 .. u_{6+n}
    udots: tuple                # their time derivatives
    F_B: sp.Matrix              # external force at B, B comps
    L_B: sp.Matrix              # external torque about B, B comps
    hub: BodyKinematics
    kin: tuple[BodyKinematics, ...]
    mass_matrix: sp.Matrix      # MM: -F* = MM u' + nonMM (None if built without forces)
    nonMM: sp.Matrix            # velocity-product part of -F*
    fr: sp.Matrix               # generalized active forces F_r
    derived_omega: tuple        # general: omega_{S_i/S_i0} from the DCM, S_i0 comps
    kanes_method: tuple | None  # (mass_matrix, forcing) from sympy's KanesMethod, if asked
    kanes_object: object = None  # that KanesMethod itself (its equations before the instant is taken), if asked

    @property
    def n(self) -> int:
        return sum(self.chain_lengths)

    @property
    def forcing(self) -> sp.Matrix:
        """F_r - nonMM: right-hand side of MM u' = forcing."""
        return self.fr - self.nonMM

    def parameter_symbols(self) -> list[sp.Symbol]:
        """Every model parameter symbol, in a stable order (numbers where the
        model was built with ``parameters``)."""
        return _parameters(self.hub_mass, self.hub_I, self.hub_r, self.bodies)

    def load_symbols(self) -> list[sp.Symbol]:
        return [*self.F_B, *self.L_B, *(b.torque for b in self.bodies)]


def _inertia_entries(I: sp.Matrix) -> tuple:
    return (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[1, 2], I[0, 2])


def _parameters(hub_mass, hub_I, hub_r, bodies) -> list:
    out = [hub_mass, *_inertia_entries(hub_I), *hub_r]
    for b in bodies:
        out += [b.mass, *_inertia_entries(b.I_S), *b.r_ScS, *b.r_SP, *b.s]
        out += [x for x in b.dcm_S0P if isinstance(x, sp.Symbol)]
    return out


def _make_symbols(chain_lengths, angles, dcm, inputs=False) -> tuple:
    n = sum(chain_lengths)
    torque = dynamicsymbols if inputs else sp.Symbol
    bodies = []
    for k in range(n):
        I_S, _ = _sym_inertia(f"I_{k}")
        if angles == "instant" or dcm == "identity":
            D = sp.eye(3)
        elif dcm is None or dcm == "symbolic":
            D = sp.Matrix(3, 3, [sp.Symbol(f"D_{k}_{i}{j}") for i in range(3) for j in range(3)])
        else:
            D = sp.Matrix(dcm[k])
        bodies.append(BodySymbols(
            mass=sp.Symbol(f"m_{k}"), I_S=I_S, r_ScS=_sym_vec(f"d_{k}"),
            r_SP=_sym_vec(f"rho_{k}"), s=_sym_vec(f"s_{k}"), dcm_S0P=D,
            theta=dynamicsymbols(f"theta_{k}"), speed=dynamicsymbols(f"thd_{k}"),
            torque=torque(f"u_{k}")))
    return tuple(bodies)


def _kinematics(body_frame, point, origin, N, B, speeds) -> tuple:
    """Velocity of `point` as the inertial derivative of its position from B
    (transport theorem in Vector.dt), its acceleration as the derivative of
    that velocity, and the partial velocities by differentiation (Eqs. 1, 2)."""
    vel = origin.vel(N) + point.pos_from(origin).dt(N)
    point.set_vel(N, vel)
    omega = body_frame.ang_vel_in(N)
    partials = partial_velocity([vel, omega], list(speeds), N)
    V = sp.Matrix.hstack(*[p.to_matrix(B) for p in partials[0]])
    W = sp.Matrix.hstack(*[p.to_matrix(B) for p in partials[1]])
    return V, W, vel.dt(N).to_matrix(B), omega.dt(N).to_matrix(B), omega.to_matrix(B)


def _inertia_forces(kins, masses, udots) -> tuple[sp.Matrix, sp.Matrix]:
    """Eq. 4: -F*_r = sum_i v_r^i . m_i a_i + omega_r^i . (I_i alpha_i + omega_i x I_i omega_i),
    split into MM, the coefficients of u' (the accelerations are linear in u':
    their derivatives with respect to u' are taken), and nonMM, the rest."""
    o = len(udots)
    MM, nonMM = sp.zeros(o, o), sp.zeros(o, 1)
    zero = dict.fromkeys(udots, 0)
    for kin, m in zip(kins, masses):
        I = kin.I_B
        MM += kin.V.T * (m * kin.acc.jacobian(list(udots))) + kin.W.T * (I * kin.alpha.jacobian(list(udots)))
        nonMM += (kin.V.T * (m * kin.acc.xreplace(zero))
                  + kin.W.T * (I * kin.alpha.xreplace(zero) + kin.omega_N.cross(I * kin.omega_N)))
    return MM, nonMM


@functools.lru_cache(maxsize=None)
def build(chain_lengths: tuple[int, ...], angles: str = "instant", dcm=None,
          with_kanes_method: bool = False, forces: bool = True, parameters: tuple | None = None,
          inputs: bool = False) -> KaneModel:
    """Kane model of a hub with chains of the given lengths.

    angles: "instant" (theta = 0, body frames aligned with B; parameters are
    B components) or "general" (symbolic theta(t), spec DCMs).  dcm (general
    only): None/"symbolic" for symbolic [S0 P] entries, "identity", or a tuple
    of n 3x3 nested tuples (exact numbers).  with_kanes_method: also form the
    equations with sympy's KanesMethod (slow beyond n = 2), kept in
    ``kanes_method`` as (mass_matrix, forcing) for the cross-check.
    forces=False stops after the kinematics (mass_matrix and nonMM are None):
    the general model's symbolic F*_r sums are slow beyond n = 1.
    parameters: numbers for parameter_symbols() (in its order), put in for
    the symbols before anything is derived (constants, so nothing derived
    differs but the size of the expressions: what lets KanesMethod and its
    linearization reach n = 3); the model's parameter fields then hold them.
    inputs: the loads (F_B, L_B, hinge torques) as dynamicsymbols, the
    inputs KanesMethod.linearize finds as its r."""
    if angles not in ("instant", "general"):
        raise ValueError(f"angles must be 'instant' or 'general', got {angles!r}")
    chain_lengths = tuple(int(c) for c in chain_lengths)
    bodies = _make_symbols(chain_lengths, angles, dcm, inputs)
    hub_mass = sp.Symbol("m_hub")
    hub_I, _ = _sym_inertia("I_hub")
    hub_r = _sym_vec("r_hub")
    if parameters is not None:
        put = dict(zip(_parameters(hub_mass, hub_I, hub_r, bodies), map(sp.sympify, parameters), strict=True))
        hub_mass, hub_I, hub_r = (x.xreplace(put) for x in (hub_mass, hub_I, hub_r))
        bodies = tuple(BodySymbols(**{f: getattr(b, f).xreplace(put) for f in BodySymbols.__dataclass_fields__})
                       for b in bodies)

    N = ReferenceFrame("N")
    B = ReferenceFrame("B")
    v = tuple(dynamicsymbols(f"v_{a}") for a in AXES)
    w = tuple(dynamicsymbols(f"w_{a}") for a in AXES)
    speeds = (*v, *w, *(b.speed for b in bodies))
    udots = tuple(u.diff(T) for u in speeds)
    # theta' = u_{6+k}; in the instant model everything is then taken at theta = 0
    qdot_map = {b.theta.diff(T): b.speed for b in bodies}
    at = {b.theta: 0 for b in bodies} if angles == "instant" else {}

    def resolve(x):
        x = x.xreplace(qdot_map)
        return x.xreplace(at) if at else x

    # The hub's attitude in N never enters: every vector is resolved in B.
    B.set_ang_vel(N, _vec(B, w))
    PB = Point("B")
    PB.set_vel(N, _vec(B, v))

    Bc = PB.locatenew("Bc", _vec(B, hub_r))
    V, W, acc, alpha, omN = _kinematics(B, Bc, PB, N, B, speeds)
    hub_kin = BodyKinematics(sp.zeros(3, 1), sp.zeros(3, 1), hub_r, hub_I, V, W, acc, alpha, omN)
    rigid = [RigidBody("hub", Bc, B, hub_mass, (inertia(B, *_inertia_entries(hub_I)), Bc))]
    load = dynamicsymbols if inputs else sp.Symbol
    F_B = _sym_vec("F_B", load)
    L_B = _sym_vec("L_B", load)
    loads = [(PB, _vec(B, F_B)), (B, _vec(B, L_B))]
    # Eq. 3 for the external force at B and torque on the hub
    V_B = sp.Matrix.hstack(*[p.to_matrix(B) for p in partial_velocity([PB.vel(N)], list(speeds), N)[0]])
    fr = V_B.T * F_B + W.T * L_B
    W_parent = {B: W}

    kins, derived = [], []
    k = 0
    for length in chain_lengths:
        parent, parent_point = B, PB
        for _ in range(length):
            b = bodies[k]
            S0 = ReferenceFrame(f"S{k}0")
            S = ReferenceFrame(f"S{k}")
            if angles == "general":
                S0.orient_dcm(parent, b.dcm_S0P)          # [S0 P], constant
                S.orient_dcm(S0, prv_dcm(b.s, b.theta))    # [S S0](theta), spec convention
                derived.append(S.ang_vel_in(S0).to_matrix(S0))
            else:
                # First-order Taylor polynomial of the spec DCM at theta = 0:
                # its value and first time derivative are exact there, and
                # nothing below differentiates a DCM twice (positions are
                # constant in their frames; velocities are differentiated once).
                S0.orient_dcm(parent, sp.eye(3))
                S.orient_dcm(S0, sp.eye(3) - b.theta * tilde(b.s))
            S.set_ang_vel(S0, b.speed * _vec(S, b.s))
            hinge = parent_point.locatenew(f"H{k}", _vec(parent, b.r_SP))   # fixed in the parent
            hinge.set_vel(N, PB.vel(N) + hinge.pos_from(PB).dt(N))
            Sc = hinge.locatenew(f"Sc{k}", _vec(S, b.r_ScS))                # fixed in S
            V, W, acc, alpha, omN = _kinematics(S, Sc, PB, N, B, speeds)
            I_dyadic = inertia(S, *_inertia_entries(b.I_S))
            kin = BodyKinematics(
                s_B=_vec(S, b.s).to_matrix(B), r_S_B=hinge.pos_from(PB).to_matrix(B),
                r_Sc_B=Sc.pos_from(PB).to_matrix(B), I_B=I_dyadic.to_matrix(B),
                V=V, W=W, acc=acc, alpha=alpha, omega_N=omN)
            kins.append(_apply(kin, resolve))
            rigid.append(RigidBody(f"body{k}", Sc, S, b.mass, (I_dyadic, Sc)))
            # hinge torque u_k s_hat acts on body k and, reversed, on its parent (Eq. 3)
            torque = b.torque * _vec(S, b.s)
            loads += [(S, torque), (parent, -torque)]
            fr += resolve((W - W_parent[parent]).T * torque.to_matrix(B))
            W_parent[S] = W
            parent, parent_point = S, hinge
            k += 1

    hub_kin = _apply(hub_kin, resolve)
    masses = [hub_mass] + [b.mass for b in bodies]
    MM, nonMM = _inertia_forces([hub_kin, *kins], masses, udots) if forces else (None, None)
    kanes = K = None
    if with_kanes_method:
        km = KanesMethod(N, q_ind=[b.theta for b in bodies], u_ind=list(speeds),
                         kd_eqs=[b.theta.diff(T) - b.speed for b in bodies])
        km.kanes_equations(rigid, loads)
        kanes, K = (resolve(km.mass_matrix), resolve(km.forcing)), km
    return KaneModel(chain_lengths, angles, hub_mass, hub_I, hub_r, bodies, v, w, speeds,
                     udots, F_B, L_B, hub_kin, tuple(kins), MM, nonMM, fr, tuple(derived), kanes, K)


def _apply(kin: BodyKinematics, fn) -> BodyKinematics:
    return BodyKinematics(*(fn(getattr(kin, f)) for f in BodyKinematics.__dataclass_fields__))


# ---------------------------------------------------------------------------
# Numeric evaluation of the instant model at a real configuration


def b_frame_parameters(model: Model, theta) -> dict[str, np.ndarray]:
    """Values of the instant model's parameters at a configuration: the B
    components of every body's axis, offsets and inertia.  The orientation
    of body k follows the spec: [S_k P] = [S_k S_k0](theta_k) [S_k0 P]."""
    theta = np.asarray(theta, float)
    out = {"m": [], "I": [], "d": [], "rho": [], "s": []}
    k = 0
    for chain in model.chains:
        dcm_BP = np.eye(3)
        for body in chain.bodies:
            s = body.s_hat_S
            c, sn = np.cos(theta[k]), np.sin(theta[k])
            st = np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
            dcm_SS0 = c * np.eye(3) - sn * st + (1 - c) * np.outer(s, s)
            dcm_BS = dcm_BP @ (dcm_SS0 @ body.dcm_S0P).T
            out["m"].append(body.mass)
            out["I"].append(dcm_BS @ body.I_Sc_S @ dcm_BS.T)
            out["d"].append(dcm_BS @ body.r_ScS_S)
            out["rho"].append(dcm_BP @ body.r_SP_P)
            out["s"].append(dcm_BS @ s)
            dcm_BP = dcm_BS
            k += 1
    return {key: np.array(val) for key, val in out.items()}


def instant_arguments(km: KaneModel, model: Model, theta) -> list[float]:
    """Numbers for km.parameter_symbols() (instant model) at a configuration."""
    p = b_frame_parameters(model, theta)
    hub = model.hub
    args = [hub.mass, *_inertia_entries(sp.Matrix(hub.I_Bc_B)), *hub.r_BcB_B]
    for k in range(km.n):
        args += [p["m"][k], *_inertia_entries(sp.Matrix(p["I"][k])), *p["d"][k], *p["rho"][k], *p["s"][k]]
    return [float(a) for a in args]


@dataclass(frozen=True)
class NumericKane:
    """The instant model's mass matrix and forcing, lambdified (with cse)."""

    km: KaneModel
    function: object   # f(params, speeds, udots-free loads) -> (MM, forcing)

    def system(self, model: Model, omega_BN_B, theta, theta_dot, u=None,
               F_B=(0.0, 0.0, 0.0), L_B=(0.0, 0.0, 0.0), v_B=(0.0, 0.0, 0.0)):
        """Full (6+n) mass matrix MM and forcing at a configuration."""
        n = self.km.n
        u = np.zeros(n) if u is None else np.asarray(u, float)
        speeds = [*np.asarray(v_B, float), *np.asarray(omega_BN_B, float), *np.asarray(theta_dot, float)]
        loads = [*np.asarray(F_B, float), *np.asarray(L_B, float), *u]
        MM, f = self.function(instant_arguments(self.km, model, theta), speeds, loads)
        return np.array(MM, float), np.array(f, float).reshape(-1)

    def accelerations(self, model: Model, omega_BN_B, theta, theta_dot, u=None,
                      F_B=(0.0, 0.0, 0.0), L_B=(0.0, 0.0, 0.0)):
        """rddot_BN_B, omegadot_BN_B, theta_ddot from the full solve MM u' = forcing.
        With v_B = 0 the derivative of the speeds v_B is rddot_B itself."""
        MM, f = self.system(model, omega_BN_B, theta, theta_dot, u, F_B, L_B)
        x = np.linalg.solve(MM, f)
        return x[0:3], x[3:6], x[6:]


def speed_symbols(km: KaneModel) -> dict:
    """Plain symbols standing for the speeds and their derivatives (for
    lambdify); derivatives first, so xreplace never meets a bare u(t) inside."""
    rep = {ud: sp.Symbol(f"ud_{k}") for k, ud in enumerate(km.udots)}
    rep.update({u: sp.Symbol(f"u_{k}_speed") for k, u in enumerate(km.speeds)})
    return rep


@functools.lru_cache(maxsize=None)
def numeric(chain_lengths: tuple[int, ...]) -> NumericKane:
    """Cached numeric Kane model for a chain signature, e.g. (3,) or (2, 1)."""
    km = build(tuple(chain_lengths), "instant")
    rep = speed_symbols(km)
    speeds = [rep[u] for u in km.speeds]
    MM = km.mass_matrix.xreplace(rep)
    f = km.forcing.xreplace(rep)
    fn = sp.lambdify([km.parameter_symbols(), speeds, km.load_symbols()], [MM, f],
                     modules="numpy", cse=True)
    return NumericKane(km, fn)


def kane_accelerations(model: Model, omega_BN_B, theta, theta_dot, u=None,
                       F_B=(0.0, 0.0, 0.0), L_B=(0.0, 0.0, 0.0)):
    """Accelerations of a Model from the SymPy Kane equations (full solve)."""
    nk = numeric(tuple(c.n for c in model.chains))
    return nk.accelerations(model, omega_BN_B, theta, theta_dot, u, F_B, L_B)
