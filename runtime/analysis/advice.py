"""Is the fixed RK4 step fine enough for this scenario?

RK4's error per step grows as (|lambda| dt)^5 for a mode of rate |lambda| and
it goes unstable beyond |lambda| dt ~ 2.8.  The fastest modes are the
hinges' spring-damper modes and the initial spin rates.  The estimate
linearizes about the initial configuration: the mass matrix of the whole
free system (hub translation and rotation, every free hinge) from the
partial velocities of every body, the hinges' stiffness and damping, and the
eigenvalues of the first-order system of lambda^2 M + lambda C + K = 0.
"""

from __future__ import annotations

import numpy as np

from ..derivation.model import chain_partials
from ..derivation.reference import tilde
from ..scenario import Scenario

COARSE = 1.0     # |lambda| dt above this: drift visibly above round-off
UNSTABLE = 2.5   # near RK4's stability limit on the real and imaginary axes


def system_matrices(scenario: Scenario):
    """Mass, stiffness and damping matrices in u = [v_B, omega, theta_dot (free)]."""
    model = scenario.model
    hub = model.hub
    bodies = scenario.bodies()
    free = [i for i, b in enumerate(bodies) if not b.hinge.locked]
    n = model.n_total
    N = 6 + n
    M = np.zeros((N, N))

    def add(mass, r, I, Jv_theta, Jw_theta):
        Jv = np.zeros((3, N)); Jw = np.zeros((3, N))
        Jv[:, 0:3] = np.eye(3)
        Jv[:, 3:6] = -tilde(r)
        Jw[:, 3:6] = np.eye(3)
        Jv[:, 6:] = Jv_theta
        Jw[:, 6:] = Jw_theta
        M[:] += mass * Jv.T @ Jv + Jw.T @ I @ Jw

    zero = np.zeros((3, n))
    add(hub.mass, hub.r_BcB_B, hub.I_Bc_B, zero, zero)
    off = model.offsets
    theta = np.array([b.hinge.theta for b in bodies])
    for k, chain in enumerate(model.chains):
        p = chain_partials(chain, theta[off[k]:off[k + 1]])
        for j in range(chain.n):
            Jv, Jw = np.zeros((3, n)), np.zeros((3, n))
            Jv[:, off[k]:off[k + 1]] = p.V[j].T
            Jw[:, off[k]:off[k + 1]] = p.W[j].T
            add(p.m[j], p.r_Sc[j], p.I[j], Jv, Jw)
    keep = list(range(6)) + [6 + i for i in free]
    M = M[np.ix_(keep, keep)]
    K = np.zeros_like(M); C = np.zeros_like(M)
    for row, i in enumerate(free, start=6):
        K[row, row] = bodies[i].hinge.k
        C[row, row] = bodies[i].hinge.c
    return M, K, C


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
