"""The linearized structure at rest: M q'' + C q' + K q = 0 about a configuration.

Coordinates q (velocities u = q' at rest): the displacement of B (B
components), the hub's small rotation vector phi (its rate is omega_BN_B),
and the angle of every free hinge.  Locked hinges are not coordinates (they
stay where they are).  With ``hub = "fixed"`` only the hinge angles remain.

What enters, and why nothing else does, at zero rates (docs/modes.md):

- M is the model's exact mass matrix at the configuration's angles, the
  (6+n) x (6+n) matrix of Kane's equations in u = [v_B, omega, theta_dot]
  (Eqs. 34, 42, 48-50); the hub fixed keeps its hinge block, the
  block-diagonal of every chain's M_theta (Eq. 48).  M(q) also depends on
  the angles, but that dependence multiplies q'' and so is second order.
- K and C are the hinge springs and dampers, diagonal: the hinge torque
  u = u_motor - k (theta - theta_ref) - c (theta_dot - theta_dot_ref) has
  d u / d theta = -k and d u / d theta_dot = -c.  The references and the motor
  torque are forcing, not stiffness.
- Every velocity-product term (Coriolis, centrifugal, gyroscopic: Eqs. 26,
  30, 51, 56, 57) is quadratic in the rates, so its Jacobian vanishes at
  rest: no gyroscopic coupling, no centrifugal stiffening.
- Gravity acts at the system's center of mass C (a uniform field over the
  spacecraft), so it exerts no torque about C and no relative force between
  the bodies: no gravity-gradient stiffness.  The orbit of C itself (mean
  motion ~1e-3 rad/s) is not a structural mode and is left out.
- The hub attitude controller and constant external loads are not part of
  the open-loop structure (``kanechain linearize`` is the place for them).

``notes`` lists what a scenario sets that these modes leave out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..derivation.model import Model
from ..derivation.reference import tilde
from ..generated._kernels import Kernel
from ..scenario import Scenario

HUB_COORDINATES = ("B.x", "B.y", "B.z", "hub.phi_x", "hub.phi_y", "hub.phi_z")
HUBS = ("free", "fixed")


@dataclass(frozen=True)
class SecondOrderSystem:
    """M q'' + C q' + K q = 0.  ``coordinates`` names q's entries;
    ``dofs[i]`` is the index (into ``Model.dof_names``) of hinge coordinate i;
    the first ``n_hub`` (6 or 0) coordinates are the hub's.  ``coupling``
    is the hub rows of the full mass matrix against the hinge coordinates,
    M[0:6, hinges] (kg m and kg m^2: the momentum about B a unit hinge rate
    gives), kept for the modal participation whichever the hub."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    coordinates: tuple[str, ...]
    dofs: tuple[int, ...]
    n_hub: int
    hub: str
    coupling: np.ndarray

    @property
    def hinges(self) -> slice:
        """The hinge coordinates' positions in q."""
        return slice(self.n_hub, len(self.coordinates))


def system_mass_matrix(model: Model, theta) -> np.ndarray:
    """The (6+n) x (6+n) mass matrix in u = [v_B, omega_BN_B, theta_dot], all
    hinges (locked ones too), from the generated kernel's dense path:

        [[ m_sc I      -m_sc [c~]   -A*^T ]
         [ m_sc [c~]   [I_sc,B]     -B*^T ]
         [ -A*         -B*          M_theta ]]

    m_sc, c (Eq. 34) and the inertia about C, [I_C] (the angular momentum per
    unit hub rate with the hinges at rest, H = [I_C] omega), moved to B by the
    parallel-axis theorem, [I_sc,B] = [I_C] - m_sc [c~][c~] (Eq. 42); per
    chain M_theta, A*_theta, B*_theta (Eqs. 48-50), the rows of Kane's
    equations of its hinges.  Chains couple only through the hub, so their
    off-diagonal blocks are zero."""
    n = model.n_total
    theta = np.ascontiguousarray(theta, dtype=float)
    kernel = Kernel(model, solver="dense")
    rest = np.zeros(n)
    I_C = np.empty((3, 3))
    for j in range(3):
        # H = [I_C] omega: the j-th column is the momentum at a unit rate about axis j
        m_sc, c, _, _, H = kernel.energy_momentum(np.eye(3)[j].copy(), theta, rest)
        I_C[:, j] = H
    M = np.zeros((6 + n, 6 + n))
    M[0:3, 0:3] = m_sc * np.eye(3)
    M[0:3, 3:6] = -m_sc * tilde(c)
    M[3:6, 0:3] = m_sc * tilde(c)
    M[3:6, 3:6] = I_C - m_sc * tilde(c) @ tilde(c)
    kernel.accelerations(np.zeros(3), theta, rest)
    off = model.offsets
    for k, block in enumerate(kernel.blocks()):
        rows = slice(6 + off[k], 6 + off[k + 1])
        M[rows, rows] = block["M_theta"]
        M[rows, 0:3] = -block["A_star"]
        M[rows, 3:6] = -block["B_star"]
        M[0:3, rows] = -block["A_star"].T
        M[3:6, rows] = -block["B_star"].T
    return M


def structural_system(model: Model, hub: str = "free") -> SecondOrderSystem:
    """M, C, K of the model's structure at its hinges' angles (a scenario's
    initial ones), at rest."""
    if hub not in HUBS:
        raise ValueError(f"hub must be one of {HUBS}, got {hub!r}")
    bodies = [b for ch in model.chains for b in ch.bodies]
    theta = np.array([b.hinge.theta for b in bodies])
    dofs = tuple(i for i, b in enumerate(bodies) if not b.hinge.locked)
    n_hub = 6 if hub == "free" else 0
    hinges = [6 + i for i in dofs]
    keep = (list(range(6)) if n_hub else []) + hinges
    M_full = system_mass_matrix(model, theta)
    M = M_full[np.ix_(keep, keep)]
    k = np.concatenate([np.zeros(n_hub), [bodies[i].hinge.k for i in dofs]])
    c = np.concatenate([np.zeros(n_hub), [bodies[i].hinge.c for i in dofs]])
    names = HUB_COORDINATES[:n_hub] + tuple(model.dof_names[i] for i in dofs)
    return SecondOrderSystem(M, np.diag(c), np.diag(k), names, dofs, n_hub, hub,
                             M_full[np.ix_(range(6), hinges)])


def notes(scenario: Scenario) -> list[str]:
    """What the scenario sets that modes at rest leave out, one line each."""
    out = []
    bodies = scenario.bodies()
    names = scenario.model.dof_names
    labels = dict(zip(names, scenario.model.dof_labels))   # as the components name them, the way errors do
    free = [(name, b) for name, b in zip(names, bodies) if not b.hinge.locked]
    if np.any(scenario.hub_state.omega_BN_B) or any(b.hinge.theta_dot for _, b in free):
        out.append("the initial rates are ignored: the modes are those at rest "
                   "(no gyroscopic or centrifugal terms)")
    # At rest the hinges are in equilibrium when their torque vanishes:
    # u_motor - k (theta - theta_ref) = 0.  Off it, the modes are still those of
    # the structure at the given angles (the preload is a constant forcing).
    off = [labels[name] for name, b in free
           if name not in scenario.profiles
           and b.hinge.u_motor - b.hinge.k * (b.hinge.theta - b.hinge.theta_ref) != 0.0]
    moving = [labels[name] for name, _ in free if name in scenario.profiles]
    if off:
        out.append("hinge torque not zero at the initial angles (off the spring's reference): "
                   + ", ".join(off) + "; modes are at the initial angles, the preload is left out")
    if moving:
        out.append("reference profiles are forcing, left out: " + ", ".join(moving))
    if scenario.controller is not None:
        out.append("the hub attitude controller is left out (open-loop structural modes)")
    if np.any(scenario.loads.L_B) or np.any(scenario.loads.F_N):
        out.append("the constant external loads are left out")
    return out
