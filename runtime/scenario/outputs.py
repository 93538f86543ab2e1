"""What a run writes besides the state (issue 12, the interface layer):
per-body states and hinge loads, and the outputs of components (wheel speed
and power, an arm's end effector, a panel's normal and Sun incidence).

Without an ``Output`` nothing of this is computed or written.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..derivation.model import ModelError, as_vector3


@dataclass(frozen=True)
class WheelOutput:
    """A wheel's speed (rad/s and rpm, relative to its parent) and motor power
    u * Omega (u the motor command), keys ``<name>.speed``, ``.rpm``, ``.power``."""

    name: str
    dof: str


@dataclass(frozen=True)
class EndEffectorOutput:
    """The point ``point_S`` of the last body of chain ``chain`` (in that body's
    frame, from its hinge point): ``<name>.r_EN_N``, ``.v_EN_N`` (inertial
    position and velocity, N components), ``.sigma_EN`` (the last body's
    attitude) and ``.omega_EN_E`` (its inertial angular velocity)."""

    name: str
    chain: str
    point_S: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "point_S", as_vector3(self.point_S, "point_S"))


@dataclass(frozen=True)
class PanelOutput:
    """The unit normal ``normal_S`` of body ``dof`` in N components,
    ``<name>.n_N``, and with a Sun given the angle between the normal and the
    direction to the Sun, ``<name>.sun_incidence`` (rad; 0 when the Sun is
    straight above the face the normal points out of)."""

    name: str
    dof: str
    normal_S: np.ndarray

    def __post_init__(self):
        n = as_vector3(self.normal_S, "normal_S")
        norm = float(np.linalg.norm(n))
        if not norm > 0.0:
            raise ModelError("normal_S", "must be a nonzero vector")
        object.__setattr__(self, "normal_S", n / norm)


@dataclass(frozen=True)
class Sun:
    """The Sun as a fixed direction ``direction_N`` (from the spacecraft) or a
    fixed position ``r_SunN_N`` (the direction is then from each panel)."""

    direction_N: np.ndarray | None = None
    r_SunN_N: np.ndarray | None = None

    def __post_init__(self):
        if (self.direction_N is None) == (self.r_SunN_N is None):
            raise ModelError("sun", "give direction_N or r_SunN_N (one of them)")
        if self.direction_N is not None:
            d = as_vector3(self.direction_N, "direction_N")
            if not np.linalg.norm(d) > 0.0:
                raise ModelError("direction_N", "must be a nonzero vector")
            object.__setattr__(self, "direction_N", d / np.linalg.norm(d))
        else:
            object.__setattr__(self, "r_SunN_N", as_vector3(self.r_SunN_N, "r_SunN_N"))


@dataclass(frozen=True)
class Output:
    """``bodies``: "all", or a tuple of DOF names, or () for none: per body
    ``r_SN_N``, ``r_ScN_N``, ``sigma_SN``, ``omega_SN_S`` (and with
    ``hinge_loads`` ``F_hinge_S``, ``L_hinge_S``), each (K, bodies, 3)."""

    bodies: str | tuple = ()
    hinge_loads: bool = False
    wheels: tuple = ()
    end_effectors: tuple = ()
    panels: tuple = ()
    sun: Sun | None = None

    def __post_init__(self):
        if self.bodies != "all":
            object.__setattr__(self, "bodies", tuple(self.bodies))
            twice = next((n for i, n in enumerate(self.bodies) if n in self.bodies[:i]), None)
            if twice is not None:   # it would be written twice, as two bodies
                raise ModelError("bodies", f"{twice!r} is listed twice")
        for key in ("wheels", "end_effectors", "panels"):
            object.__setattr__(self, key, tuple(getattr(self, key)))
        names = self.names()
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ModelError("name", f"two component outputs are named {dup[0]!r}")

    def names(self) -> list[str]:
        """The component outputs' names (prefixes of their keys)."""
        return [o.name for o in (*self.wheels, *self.end_effectors, *self.panels)]

    def body_indices(self, dof_names) -> list[int]:
        """Indices (into the model's DOFs) of the bodies whose states are written."""
        if self.bodies == "all":
            return list(range(len(dof_names)))
        index = {n: i for i, n in enumerate(dof_names)}
        for name in self.bodies:
            if name not in index:
                raise ModelError("output.bodies", f"no such body {name!r} (bodies: {', '.join(dof_names)})")
        return [index[n] for n in self.bodies]

    def check(self, model) -> None:
        """Every name refers to a body or chain of the model."""
        names = model.dof_names
        self.body_indices(names)
        for o in (*self.wheels, *self.panels):
            if o.dof not in names:
                raise ModelError(f"output.{o.name}.dof", f"no such body {o.dof!r} (bodies: {', '.join(names)})")
        chains = [c.name for c in model.chains]
        for o in self.end_effectors:
            if o.chain not in chains:
                raise ModelError(f"output.{o.name}.chain", f"no such chain {o.chain!r} (chains: {', '.join(chains)})")
