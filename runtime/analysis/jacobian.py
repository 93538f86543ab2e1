"""The exact Jacobians of the compiled state derivative at one (t, x) of a scenario.

``A = d xdot / d x`` and ``B = d xdot / d p`` of ``kc_sim_derivative``, the
state derivative every stage of the loop computes, by ``kc_sim_jacobian``
(runtime/simulation/integrator.h says what is differentiated and how the
non-smooth terms are treated), with the names of their rows and columns:

- the state x = (r_BN_N, v_BN_N, sigma_BN, omega_BN_B, theta, theta_dot),
  named as the trajectory's CSV columns: ``r_BN_N[1]`` ... ``omega_BN_B[3]``,
  ``theta(arm.body[1])``, ..., ``theta_dot(arm.body[1])``, ...;
- the inputs p = (L_B, F_N, u_motor): a torque about B (B components) and a
  force at B (N components) added to the hub loads, and each hinge's applied
  motor torque: ``L_B[1]`` ... ``F_N[3]``, ``u_motor(arm.body[1])``, ...
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scenario import Scenario
from ..simulation.integrate import build, initial_state
from ..simulation.trajectory import column_names

STATE_VECTORS = ("r_BN_N", "v_BN_N", "sigma_BN", "omega_BN_B")
INPUT_VECTORS = ("L_B", "F_N")


@dataclass(frozen=True)
class Jacobian:
    """xdot = f(t, x, p) linearized at (t, x): d xdot = A dx + B dp."""

    t: float
    x: np.ndarray            # (nx,)
    xdot: np.ndarray         # (nx,) f(t, x)
    A: np.ndarray            # (nx, nx)
    B: np.ndarray            # (nx, 6 + n)
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]


def state_names(dof_names) -> tuple[str, ...]:
    vectors = [c for v in STATE_VECTORS for c in column_names(v, width=3)]
    return tuple(vectors + column_names("theta", dof_names) + column_names("theta_dot", dof_names))


def input_names(dof_names) -> tuple[str, ...]:
    return tuple([c for v in INPUT_VECTORS for c in column_names(v, width=3)]
                 + column_names("u_motor", dof_names))


def jacobian(scenario: Scenario, t: float = 0.0, x=None, *, simulator=None, solver: str = "recursive") -> Jacobian:
    """A, B of the scenario's state derivative at (t, x).  ``x`` defaults to the scenario's initial
    state.  ``simulator``: a ``simulation.integrate.build`` Simulator already advanced to t (its
    held motor torques, controller sample and friction flags are those of the step it is in);
    without one, a new one is built and started at x, so those are taken at x."""
    sm = simulator
    if sm is None:
        sm = build(scenario, solver, watch=False)
        if x is None:
            x = initial_state(scenario, sm.mass_props)
        sm.start(x)
    elif x is None:
        x = sm.x
    x = np.array(x, dtype=float)
    A, B = sm.jacobian(t, x)
    dofs = scenario.model.dof_names
    return Jacobian(t=float(t), x=x, xdot=sm.derivative(t, x), A=A, B=B, state_names=state_names(dofs),
                    input_names=input_names(dofs))
