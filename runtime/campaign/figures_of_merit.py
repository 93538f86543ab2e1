"""The final-state figures of one run (summary.csv's columns after the
dispersed values): attitude, rates, hinge angles, conservation drift.

``names`` and ``values`` walk the same list in the same order; the names
depend only on the scenario's layout (its DOFs, whether it has a
controller), so every run of a campaign has the same columns.
"""

from __future__ import annotations

import numpy as np

from ..simulation.trajectory import Trajectory
from ..analysis.verify import drift


def attitude_error(sigma: np.ndarray) -> np.ndarray:
    """Principal rotation angle (rad) of MRP rows: 4 atan |sigma|."""
    return 4.0 * np.arctan(np.linalg.norm(np.atleast_2d(sigma), axis=1))


def names(dof_names, controller: bool, conserved: tuple[str, ...]) -> list[str]:
    out = [f"final.sigma_BN[{i}]" for i in range(3)] + [f"final.omega_BN_B[{i}]" for i in range(3)]
    out += ["final.rate", "final.attitude_error"]
    if controller:
        out += [f"final.sigma_BR[{i}]" for i in range(3)]
    for dof in dof_names:
        out += [f"final.{dof}.theta", f"final.{dof}.theta_dot", f"peak.{dof}.theta"]
    out += [f"drift.{q}" for q in conserved]
    return out


def values(traj: Trajectory, controller: bool, conserved: tuple[str, ...]) -> np.ndarray:
    """``attitude_error`` is measured from the controller's target when there
    is one (sigma_BR), else from N (sigma_BN); drift is verify's relative
    (or, for a zero initial value, absolute) maximum drift."""
    row = [*traj.sigma_BN[-1], *traj.omega_BN_B[-1], float(np.linalg.norm(traj.omega_BN_B[-1]))]
    row.append(float(attitude_error(traj.sigma_BR[-1] if controller else traj.sigma_BN[-1])[0]))
    if controller:
        row += list(traj.sigma_BR[-1])
    for j in range(traj.theta.shape[1]):
        row += [traj.theta[-1, j], traj.theta_dot[-1, j], float(np.max(np.abs(traj.theta[:, j])))]
    row += [drift(traj, q).max for q in conserved]
    return np.array(row, float)
