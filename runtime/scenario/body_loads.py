"""Loads on any body (issue 12): a force at a point of a body and a torque on
it, constant, profiled or commanded.

A ``BodyLoad`` acts on one body of a chain (its DOF name) or on the hub
(``"hub"``).  The force acts at the point ``point_S``, fixed in the body and
given in its frame S from its hinge point S (for the hub: in B, from B); the
force's components and the torque's are each in the body's frame S (a
thruster bolted to the body) or in N (a force that keeps its inertial
direction).  Each is the sum of a constant, a piecewise-linear profile
(``scenario.inputs.Linear``, 6 columns: force then torque, in the same
components) and the command a flight-software callback holds
(``simulation.fsw.Command.loads``).  The compiled loop evaluates it at every
integrator stage and applies it as Kane generalized forces (``integrator.c``,
``body_loads``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..derivation.model import ModelError, as_vector3
from .inputs import Linear, zero_segments
from .profiles import Segment

HUB = "hub"          # the body name of the hub
FRAMES = ("S", "N")  # the body's own frame, or inertial


@dataclass(frozen=True)
class BodyLoad:
    """``body``: a DOF name or "hub"; ``point_S`` (m), ``F`` (N) at it and
    ``L`` (N m), constants; ``F_frame``, ``L_frame``: "S" or "N";
    ``profile``: None or a 6-column Linear (F then L, same frames) added to
    the constants; ``name``: the prefix of its trajectory keys and its name
    in flight-software commands."""

    name: str
    body: str
    point_S: np.ndarray = field(default_factory=lambda: np.zeros(3))
    F: np.ndarray = field(default_factory=lambda: np.zeros(3))
    L: np.ndarray = field(default_factory=lambda: np.zeros(3))
    F_frame: str = "S"
    L_frame: str = "S"
    profile: Linear | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ModelError("name", "must be a non-empty string")
        for key in ("point_S", "F", "L"):
            object.__setattr__(self, key, as_vector3(getattr(self, key), key))
        for key in ("F_frame", "L_frame"):
            if getattr(self, key) not in FRAMES:
                raise ModelError(key, f"expected \"S\" or \"N\", got {getattr(self, key)!r}")
        if self.profile is not None and (not isinstance(self.profile, Linear) or self.profile.width != 6):
            raise ModelError("profile", "expected a 6-column Linear profile (force, then torque)")

    def index(self, dof_names, where: str = "load") -> int:
        """The body's DOF index, -1 for the hub."""
        if self.body == HUB:
            return -1
        if self.body not in dof_names:
            raise ModelError(f"{where}.body", f"no such body {self.body!r} "
                                              f"(bodies: hub, {', '.join(dof_names)})")
        return list(dof_names).index(self.body)

    def packed(self, dof_names) -> tuple:
        """The loop's kc_body_load: (body, F in N, T in N, r_PS_S, F, T)."""
        return (self.index(dof_names), int(self.F_frame == "N"), int(self.L_frame == "N"),
                self.point_S, self.F, self.L)

    def moving(self) -> bool:
        """Whether it ever loads anything (a zero load is only declared for commands)."""
        return bool(np.any(self.F) or np.any(self.L)
                    or (self.profile is not None and np.any(self.profile.values)))


def check(loads, dof_names, other_names=()) -> None:
    """Bodies exist; names are unique, also against the component outputs'."""
    names = [ld.name for ld in loads]
    for k, ld in enumerate(loads, start=1):
        ld.index(dof_names, f"load[{k}]")
        if names.count(ld.name) > 1:
            raise ModelError(f"load[{k}].name", f"two loads are named {ld.name!r}")
        if ld.name in other_names:
            raise ModelError(f"load[{k}].name", f"a component output is also named {ld.name!r}")


def segments(loads) -> list[list[Segment]] | None:
    """Six channels per load (F, then L) of the loads' profiles (zero where a
    load has none); None when no load has a profile."""
    if all(ld.profile is None for ld in loads):
        return None
    out = []
    for ld in loads:
        out += [ld.profile.segments(j) if ld.profile is not None else zero_segments() for j in range(6)]
    return out
