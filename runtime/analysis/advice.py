"""Is the fixed RK4 step fine enough for this scenario?

RK4's error per step grows as (|lambda| dt)^5 for a mode of rate |lambda| and
it goes unstable beyond |lambda| dt ~ 2.8.  The fastest modes are the
hinges' spring-damper modes and the initial spin rates.  The estimate
linearizes about the initial configuration: the mass matrix of the whole
free system (hub translation and rotation, every free hinge; the one of
``second_order``), the hinges' stiffness and damping, and the eigenvalues of
the first-order system of lambda^2 M + lambda C + K = 0 (with numpy only:
``run`` loads no scipy).
"""

from __future__ import annotations

import numpy as np

from ..scenario import Scenario
from .second_order import structural_system

COARSE = 1.0     # |lambda| dt above this: drift visibly above round-off
UNSTABLE = 2.5   # near RK4's stability limit on the real and imaginary axes


def system_matrices(scenario: Scenario):
    """Mass, stiffness and damping matrices in u = [v_B, omega, theta_dot (free)]
    at the initial angles (``second_order.structural_system``, hub free)."""
    s = structural_system(scenario.model, "free")
    return s.M, s.K, s.C


def fastest_rate(scenario: Scenario) -> float:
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
        M_eff = M[6:, 6:] - M[6:, :6] @ np.linalg.solve(M[:6, :6], M[:6, 6:])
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
