"""Conservation check of a trajectory (paper, Appendix B): the relative drift
from t = 0 of the orbital and rotational energy and angular momentum.

Relative drift of a scalar X: (X(t) - X(0)) / |X(0)|; of a vector H:
|H(t) - H(0)| / |H(0)|.  When X(0) is zero (or negligible against the largest
|X(t)|) no relative drift exists and the absolute change is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scenario import QUANTITIES, affected
from ..simulation.trajectory import Trajectory

NEGLIGIBLE = 1e-9  # |X(0)| below this fraction of max |X(t)| counts as zero


@dataclass(frozen=True)
class Drift:
    quantity: str
    initial: float          # |X(0)| (signed for scalars)
    series: np.ndarray      # drift at each row (relative, or absolute when not relative)
    relative: bool
    expected_constant: bool

    @property
    def max(self) -> float:
        return float(np.max(np.abs(self.series)))

    @property
    def final(self) -> float:
        return float(self.series[-1])


def drift(traj: Trajectory, quantity: str, expected_constant: bool = True) -> Drift:
    x = np.asarray(getattr(traj, quantity), float)
    if x.ndim == 1:
        change, size0, peak = x - x[0], abs(x[0]), float(np.max(np.abs(x)))
        initial = float(x[0])
    else:
        change = np.linalg.norm(x - x[0], axis=1)
        size0, peak = float(np.linalg.norm(x[0])), float(np.max(np.linalg.norm(x, axis=1)))
        initial = size0
    relative = bool(size0 > 0.0 and size0 >= NEGLIGIBLE * peak)
    series = change / size0 if relative else change
    return Drift(quantity, initial, series, relative, expected_constant)


def drifts(traj: Trajectory) -> list[Drift]:
    free = affected(traj.nonconservative)
    return [drift(traj, q, q not in free) for q in QUANTITIES]


def report(traj: Trajectory, ds: list[Drift]) -> str:
    lines = [f"{'quantity':<9} {'X(0)':>14} {'max drift':>11} {'final drift':>12}  kind      constant?"]
    for d in ds:
        kind = "relative" if d.relative else "absolute"
        lines.append(f"{d.quantity:<9} {d.initial:>14.6e} {d.max:>11.3e} {d.final:>12.3e}  "
                     f"{kind:<9} {'yes' if d.expected_constant else 'no'}")
    lines.append(f"over t = {traj.t[0]:g} .. {traj.t[-1]:g} s, {len(traj.t)} rows")
    return "\n".join(lines)


def warning(traj: Trajectory) -> str | None:
    if not traj.nonconservative:
        return None
    free = sorted(affected(traj.nonconservative), key=QUANTITIES.index)
    return ("warning: the scenario is not conservative (" + "; ".join(traj.nonconservative)
            + "): drift of " + ", ".join(free) + " is expected")
