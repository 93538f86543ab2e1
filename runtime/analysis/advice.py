"""Is the fixed RK4 step fine enough for this scenario?

RK4's error per step grows as (|lambda| dt)^5 for a mode of rate |lambda| and
it goes unstable beyond |lambda| dt ~ 2.8.  The fastest modes are the
hinges' spring-damper modes, the initial spin rates and, under gravity, the
orbit's angular rate at periapsis.  The estimate linearizes about the
initial configuration: the mass matrix of the whole free system (hub
translation and rotation, every free hinge; the one of ``second_order``),
the hinges' stiffness and damping, and the eigenvalues of the first-order
system of lambda^2 M + lambda C + K = 0 (with numpy only: ``run`` loads no
scipy).
"""

from __future__ import annotations

import numpy as np

from ..derivation.model import ModelError
from ..generated._kernels import KernelError
from ..scenario import CenterOfMass, PointB, Scenario
from ..scenario.orbit import Orbit
from .second_order import structural_system

COARSE = 1.0     # |lambda| dt above this: drift visibly above round-off
UNSTABLE = 2.5   # near RK4's stability limit on the real and imaginary axes
RK4_LIMIT = 2.78 # where RK4's stability region ends on the real axis (2.83 on the imaginary)


def system_matrices(scenario: Scenario):
    """Mass, stiffness and damping matrices in u = [v_B, omega, theta_dot (free)]
    at the initial angles (``second_order.structural_system``, hub free).
    Finite inputs whose products overflow (a 1e300 m offset) are a
    ModelError naming the hub or the first body whose mass properties do."""
    try:
        s = structural_system(scenario.model, "free")
    except KernelError:   # the kernel's own solves, of numbers out of range
        part = _overflowing(scenario.model)
        if part == "(model)":
            raise ModelError(part, UNFACTORABLE) from None
        s = None
    if s is None or not np.all(np.isfinite(s.M)):
        raise ModelError(_overflowing(scenario.model), "its mass, inertia and distance from B "
                                                       "overflow double precision (beyond 1e308)")
    return s.M, s.K, s.C


UNFACTORABLE = ("the model's mass matrix cannot be formed or factored at its initial state "
                "(a mass, length or inertia far out of range?)")


def _overflowing(model) -> str:
    """The first part whose m |r|^2 or inertia leaves double precision."""
    with np.errstate(all="ignore"):
        hub = model.hub
        if not np.isfinite(hub.mass * (hub.r_BcB_B @ hub.r_BcB_B)):
            return "hub.r_BcB_B"
        if not np.all(np.isfinite(hub.mass * hub.I_Bc_B)):
            return "hub.I_Bc_B"
        for chain in model.chains:
            reach = 0.0
            for b in chain.bodies:
                reach += float(np.linalg.norm(b.r_SP_P))
                rho = reach + float(np.linalg.norm(b.r_ScS_S))
                if not np.isfinite(b.mass * rho * rho + np.trace(b.I_Sc_S)):
                    return b.where
    return "(model)"


def initial_orbit(scenario: Scenario):
    """(r, v) of the orbit at t = 0, N components, or None without gravity:
    C's for orbital elements and r_CN_N/v_CN_N, B's for r_BN_N/v_BN_N (C is
    then a body's length away, which does not matter at orbital scale)."""
    tr = scenario.hub_state.translation
    if scenario.gravity is None or tr is None:
        return None
    if isinstance(tr, Orbit):
        return tr.state(scenario.gravity.mu)
    if isinstance(tr, CenterOfMass):
        return tr.r_CN_N, tr.v_CN_N
    assert isinstance(tr, PointB)
    return tr.r_BN_N, tr.v_BN_N


def periapsis(mu: float, r: np.ndarray, v: np.ndarray) -> float:
    """Periapsis radius of the Kepler orbit through (r, v): p / (1 + e)."""
    h = np.cross(r, v)
    e_vec = ((v @ v - mu / np.linalg.norm(r)) * r - (r @ v) * v) / mu
    return float(h @ h / mu / (1.0 + np.linalg.norm(e_vec)))


def orbit_rate(scenario: Scenario) -> float:
    """The orbit's angular rate at periapsis, h / r_p^2, rad/s (0 without gravity)."""
    rv = initial_orbit(scenario)
    if rv is None:
        return 0.0
    r, v = rv
    if not np.any(r):
        return 0.0
    r_p = periapsis(scenario.gravity.mu, r, v)
    h = float(np.linalg.norm(np.cross(r, v)))
    return h / (r_p * r_p) if r_p > 0.0 else 0.0   # (a radial fall has no rate about N)


def fastest_rate(scenario: Scenario) -> float:
    """The fastest rate of the motion, rad/s: the bodies' (``body_rate``) or
    the orbit's at periapsis, whichever is higher."""
    return max(body_rate(scenario), orbit_rate(scenario))


def body_rate(scenario: Scenario) -> float:
    """Largest |lambda| of the linearized spring-damper modes, or the largest
    initial rate if that is higher, rad/s.  The hub carries no spring, so its
    six speeds condense out exactly (the Schur complement of the hub block:
    the hinges' mass matrix with the hub free), leaving the 2 n_free
    first-order system [[0, 1], [-M^-1 K, -M^-1 C]]."""
    M, K, C = system_matrices(scenario)
    rates = [float(np.linalg.norm(scenario.hub_state.omega_BN_B))]
    rates += [abs(b.hinge.theta_dot) for b in scenario.bodies() if not b.hinge.locked]
    if M.shape[0] > 6 and (np.any(K) or np.any(C)):
        # (the model checks guarantee M_eff is positive definite)
        with np.errstate(all="ignore"):
            M_eff = M[6:, 6:] - M[6:, :6] @ np.linalg.solve(M[:6, :6], M[:6, 6:])
            A = (np.linalg.solve(M_eff, K[6:, 6:]), np.linalg.solve(M_eff, C[6:, 6:]))
        if not all(np.all(np.isfinite(a)) for a in A):
            free = [b for b in scenario.bodies() if not b.hinge.locked]
            worst = max(free, key=lambda b: max(b.hinge.k, b.hinge.c))
            raise ModelError(f"{worst.where}.{'k' if worst.hinge.k >= worst.hinge.c else 'c'}",
                             "the hinges' stiffness or damping against their inertia overflows "
                             "double precision")
        rates.append(mode_rate(M_eff, K[6:, 6:], C[6:, 6:]))
    return max(rates)


def mode_rate(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> float:
    """Largest |lambda| of M q'' + C q' + K q = 0: the eigenvalues of the
    first-order system [[0, 1], [-M^-1 K, -M^-1 C]]."""
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def step_warning(scenario: Scenario) -> str | None:
    """A one-line warning when the fixed RK4 step looks too coarse, else None."""
    sim = scenario.simulation
    if sim.integrator != "rk4":
        return None
    lam = fastest_rate(scenario)
    q = lam * sim.dt
    if q <= COARSE:
        return None
    what = "RK4 is likely unstable" if q > UNSTABLE else "expect drift well above round-off"
    return (f"warning: dt = {sim.dt:g} s is coarse for the fastest mode of this scenario "
            f"(|lambda| = {lam:.3g} rad/s, |lambda| dt = {q:.2g}): {what}; "
            f"dt <= {COARSE / lam:.3g} s keeps |lambda| dt <= {COARSE:g}")


def inertia_bound(model) -> float:
    """An upper bound on the largest principal inertia about B in any
    configuration, kg m^2: the hub's about B plus, for each body, the trace
    of its inertia and its mass times the square of the farthest its CoM can
    be from B (the sum of the hinge offsets on its way out, plus its own
    CoM offset).  Cheap: no kinematics."""
    hub = model.hub
    r = float(np.linalg.norm(hub.r_BcB_B))
    out = float(np.linalg.eigvalsh(hub.I_Bc_B)[-1]) + hub.mass * r * r
    for chain in model.chains:
        reach = 0.0
        for b in chain.bodies:
            reach += float(np.linalg.norm(b.r_SP_P))
            rho = reach + float(np.linalg.norm(b.r_ScS_S))
            out += float(np.trace(b.I_Sc_S)) + b.mass * rho * rho
    return out


def stability_limit(scenario: Scenario) -> float:
    """The largest RK4 step the fastest mode at t = 0 allows, s (inf when nothing moves)."""
    lam = fastest_rate(scenario)
    return RK4_LIMIT / lam if lam > 0.0 else float("inf")


ROUNDOFF_PER_STEP = 1e3 * np.finfo(float).eps  # relative round-off a step may add to a quantity


TOL_CAP = 1e-3   # no default tolerance is looser: a larger drift is not conservation


def drift_tolerance(scenario: Scenario, steps: int) -> np.ndarray:
    """The relative drift ``verify`` accepts by default from each of E_orb,
    H_orb_N, E_rot, H_rot_N (``scenario.QUANTITIES`` order) after ``steps``
    steps: ten times what the integrator may lose per step, added up over
    the steps, and at most TOL_CAP.  Per step, RK4 on a mode of rate |lambda| loses
    (|lambda| dt)^6 / 72 of its energy (|R(i q)|^2 = 1 - q^6/72 + ... for
    RK4's amplification factor R), with the bodies' fastest rate for the
    rotational pair, and for the orbital pair the faster of the orbit's rate
    and the bodies' (v_CN is a nonlinear function of the hub and hinge states,
    so their truncation error reaches E_orb and H_orb_N even without gravity);
    dopri5 and radau5 (implicit) up to their rtol.  Plus ROUNDOFF_PER_STEP of round-off either way."""
    sim = scenario.simulation
    if sim.integrator == "rk4":
        bodies = body_rate(scenario)
        per_step = np.array([max(orbit_rate(scenario), bodies)] * 2 + [bodies] * 2)
        per_step = (per_step * sim.dt) ** 6 / 72.0
    else:
        per_step = np.full(4, sim.rtol)
    return np.minimum(10.0 * max(steps, 1) * (per_step + ROUNDOFF_PER_STEP), TOL_CAP)
