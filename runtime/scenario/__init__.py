"""A scenario in Python: the dataclasses the scenario file mirrors.

The physical model is ``derivation.model`` (Hub, Body, Chain, Model); this
module adds what a run needs on top: simulation settings, gravity, the hub's
initial attitude and translation, constant external loads, per-hinge
reference profiles and the hub attitude controller.  ``scenario.loader.load``
builds a Scenario from a TOML file; code may build one directly.

The package is the scenario input: these dataclasses and their parts
(``profiles``, ``orbit``, ``controller``), and the file layer that reads them
(``loader``; ``tables``, the typed TOML table and the hinge and profile
readers; ``readers``, the component effector types).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..derivation.model import Model, ModelError, as_scalar, as_vector3
from .body_loads import check as check_body_loads
from .controller import MrpPD
from .inputs import Inputs
from .orbit import Orbit
from .outputs import Output
from .profiles import KINDS as PROFILE_KINDS
from .profiles import Constant, Profile, Segment, check_profile_on

INTEGRATORS = ("rk4", "dopri5", "implicit", "radau5")
ADAPTIVE = ("dopri5", "implicit", "radau5")  # take rtol and atol; dt is their first trial step
# "implicit" names the implicit method, which is Radau IIA of order 5 ("radau5")
MULTIPLE_TOL = 1e-9  # output_dt / dt may differ from an integer by this, relative
MAX_STEPS = 1e10     # fixed steps in a run: hours of computing, and far inside a C long
MAX_ROWS = 1e8       # recorded rows: the trajectory is held in memory


def steps_in(interval: float, dt: float) -> int | None:
    """interval / dt when it is a whole number (to round-off), else None."""
    q = interval / dt
    n = round(q)
    return n if n >= 1 and abs(q - n) <= MULTIPLE_TOL * max(1.0, q) else None


@dataclass(frozen=True)
class Simulation:
    """``duration`` need not be a multiple of ``dt`` (the last step is then
    shorter).  ``rtol``/``atol`` belong to the adaptive integrators
    (``"dopri5"``, and ``"implicit"``, i.e. ``"radau5"``), for which ``dt`` is
    the first trial step."""

    duration: float
    dt: float
    integrator: str = "rk4"
    output_dt: float | None = None
    rtol: float | None = None
    atol: float | None = None

    def __post_init__(self):
        for key in ("duration", "dt"):
            object.__setattr__(self, key, as_scalar(getattr(self, key), key))
            if not getattr(self, key) > 0.0:
                raise ModelError(key, f"must be > 0, got {getattr(self, key)}")
        if self.integrator not in INTEGRATORS:
            raise ModelError("integrator", f"unknown integrator {self.integrator!r} "
                                           f"(known: {', '.join(INTEGRATORS)})")
        if self.output_dt is None:
            object.__setattr__(self, "output_dt", self.dt)
        object.__setattr__(self, "output_dt", as_scalar(self.output_dt, "output_dt"))
        if not self.output_dt > 0.0:
            raise ModelError("output_dt", f"must be > 0, got {self.output_dt}")
        if steps_in(self.output_dt, self.dt) is None:
            raise ModelError("output_dt", f"{self.output_dt} is not a multiple of dt = {self.dt}")
        if self.duration / self.dt > MAX_STEPS:
            raise ModelError("dt", f"{self.dt:g} s would take {self.duration / self.dt:.3g} steps over "
                                   f"duration = {self.duration:g} s (at most {MAX_STEPS:.0e})")
        if self.output_dt / self.dt > MAX_STEPS:
            raise ModelError("output_dt", f"{self.output_dt:g} s is more than {MAX_STEPS:.0e} steps of "
                                          f"dt = {self.dt:g} s")
        if self.duration / self.output_dt > MAX_ROWS:
            raise ModelError("output_dt", f"{self.output_dt:g} s would record "
                                          f"{self.duration / self.output_dt:.3g} rows (at most "
                                          f"{MAX_ROWS:.0e}): a longer output_dt")
        for key in ("rtol", "atol"):
            value = getattr(self, key)
            if value is None:
                continue
            if self.integrator not in ADAPTIVE:
                raise ModelError(key, "applies to the adaptive integrators only "
                                      f"({', '.join(ADAPTIVE)})")
            object.__setattr__(self, key, as_scalar(value, key))
            if not getattr(self, key) > 0.0:
                raise ModelError(key, f"must be > 0, got {getattr(self, key)}")
        if self.integrator in ADAPTIVE:
            if self.rtol is None:
                object.__setattr__(self, "rtol", 1e-10)
            if self.atol is None:
                object.__setattr__(self, "atol", 1e-12)

    @property
    def output_stride(self) -> int:
        """Fixed steps between recorded rows."""
        return steps_in(self.output_dt, self.dt)

    def output_times(self) -> np.ndarray:
        """t = 0, every output_dt, and duration (the last row) when it is off that grid."""
        k = int(math.floor(self.duration / self.output_dt * (1.0 + MULTIPLE_TOL)))
        t = np.arange(k + 1) * self.output_dt
        if self.duration - t[-1] > MULTIPLE_TOL * self.duration:
            t = np.append(t, self.duration)
        else:
            t[-1] = min(t[-1], self.duration)
        return t


@dataclass(frozen=True)
class Gravity:
    """Point-mass central body at N, evaluated at the system center of mass C
    (a uniform field on every body); with ``gradient`` each body (and the hub)
    feels it at its own center of mass and through its own inertia
    (MacCullagh's potential, ``integrator.c``: gravity_part).  ``radius``
    (optional, m) is the body's radius, used only to warn about an orbit
    whose periapsis lies inside it."""

    mu: float
    gradient: bool = False
    radius: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "mu", as_scalar(self.mu, "mu"))
        if not isinstance(self.gradient, bool):
            raise ModelError("gradient", f"expected true or false, got {self.gradient!r}")
        if not self.mu > 0.0:
            raise ModelError("mu", f"must be > 0, got {self.mu}")
        if self.radius is not None:
            object.__setattr__(self, "radius", as_scalar(self.radius, "radius"))
            if not self.radius > 0.0:
                raise ModelError("radius", f"must be > 0, got {self.radius}")


@dataclass(frozen=True)
class PointB:
    """Initial position and inertial velocity of the hub's point B."""

    r_BN_N: np.ndarray
    v_BN_N: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "r_BN_N", as_vector3(self.r_BN_N, "r_BN_N"))
        object.__setattr__(self, "v_BN_N", as_vector3(self.v_BN_N, "v_BN_N"))


@dataclass(frozen=True)
class CenterOfMass:
    """Initial position and inertial velocity of the system center of mass C."""

    r_CN_N: np.ndarray
    v_CN_N: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "r_CN_N", as_vector3(self.r_CN_N, "r_CN_N"))
        object.__setattr__(self, "v_CN_N", as_vector3(self.v_CN_N, "v_CN_N"))


Translation = PointB | CenterOfMass | Orbit


@dataclass(frozen=True)
class HubState:
    """Initial hub attitude and rate, and translation (None: B at rest at N)."""

    sigma_BN: np.ndarray = field(default_factory=lambda: np.zeros(3))
    omega_BN_B: np.ndarray = field(default_factory=lambda: np.zeros(3))
    translation: Translation | None = None

    def __post_init__(self):
        object.__setattr__(self, "sigma_BN", as_vector3(self.sigma_BN, "sigma_BN"))
        object.__setattr__(self, "omega_BN_B", as_vector3(self.omega_BN_B, "omega_BN_B"))


@dataclass(frozen=True)
class Loads:
    """Constant external torque about B (B components) and force at B (N components)."""

    L_B: np.ndarray = field(default_factory=lambda: np.zeros(3))
    F_N: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        object.__setattr__(self, "L_B", as_vector3(self.L_B, "L_B"))
        object.__setattr__(self, "F_N", as_vector3(self.F_N, "F_N"))


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs.  ``profiles`` maps a DOF name (``arm.body[2]``,
    see ``Model.dof_names``) to the reference profile of that hinge; hinges
    without one use the body's constant ``theta_ref``/``theta_dot_ref``."""

    model: Model
    simulation: Simulation
    hub_state: HubState = field(default_factory=HubState)
    gravity: Gravity | None = None
    loads: Loads = field(default_factory=Loads)
    profiles: dict = field(default_factory=dict)
    controller: MrpPD | None = None
    name: str = ""
    inputs: Inputs = field(default_factory=Inputs)
    output: Output | None = None
    body_loads: tuple = ()          # body_loads.BodyLoad, loads on any body

    def __post_init__(self):
        object.__setattr__(self, "profiles", dict(self.profiles))
        object.__setattr__(self, "body_loads", tuple(self.body_loads))
        self._check_translation()
        self._check_hinges()
        if self.controller is not None and self.controller.period / self.simulation.dt > MAX_STEPS:
            raise ModelError("hub.controller.period", f"{self.controller.period:g} s is more than "
                                                      f"{MAX_STEPS:.0e} steps of dt")
        self._check_inputs()
        if self.output is not None:
            self.output.check(self.model)
        outputs = self.output.names() if self.output is not None else ()
        check_body_loads(self.body_loads, self.model.dof_names, outputs)
        if self.controller is not None and self.controller.period > 0.0:
            if steps_in(self.controller.period, self.simulation.dt) is None:
                raise ModelError("hub.controller.period",
                                 f"{self.controller.period} is not a multiple of dt = {self.simulation.dt}")

    def _check_translation(self):
        tr = self.hub_state.translation
        if isinstance(tr, Orbit) and self.gravity is None:
            raise ModelError("hub.orbit", "orbital elements need a [gravity] table (mu)")
        if self.gravity is not None and tr is None:
            raise ModelError("hub", "with [gravity] the spacecraft needs an initial position "
                                    "(r_BN_N and v_BN_N, r_CN_N and v_CN_N, or [hub.orbit])")
        if isinstance(tr, CenterOfMass) and self.gravity is not None and not np.any(tr.r_CN_N):
            raise ModelError("hub.r_CN_N", "the center of mass sits at the attracting body's center")

    def _check_hinges(self):
        names = self.model.dof_names
        bodies = [b for ch in self.model.chains for b in ch.bodies]
        for key, profile in self.profiles.items():
            if key not in names:
                raise ModelError(f"{key}.profile", "no such hinge (hinges: " + ", ".join(
                    dof if dof == lbl else f"{dof} = {lbl}"
                    for dof, lbl in zip(names, self.model.dof_labels)) + ")")
            if not isinstance(profile, tuple(PROFILE_KINDS.values())):
                raise ModelError(f"{key}.profile", f"not a profile: {profile!r}")
        for name, body in zip(names, bodies):
            prof = self.profiles.get(name)
            if body.hinge.locked and body.hinge.theta_dot != 0.0:
                raise ModelError(f"{body.where}.theta_dot", "a locked hinge starts (and stays) at rest")
            if prof is not None:
                check_profile_on(body.hinge, prof, f"{body.where}.profile")

    def _check_inputs(self):
        names = self.model.dof_names
        for dof in self.inputs.motor:
            if dof not in names:
                raise ModelError(f"input.motor.{dof}", f"no such hinge (hinges: {', '.join(names)})")
        for ev in self.inputs.events:
            if ev.dof not in names:
                raise ModelError(f"input.lock.{ev.dof}", f"no such hinge (hinges: {', '.join(names)})")
            if ev.t >= self.simulation.duration:
                raise ModelError(f"input.lock.{ev.dof}.t", f"{ev.t} is not before the end "
                                                           f"({self.simulation.duration})")
            if self.simulation.integrator == "rk4" and steps_in(ev.t, self.simulation.dt) is None:
                raise ModelError(f"input.lock.{ev.dof}.t",
                                 f"{ev.t} is not a multiple of dt = {self.simulation.dt}")
            if ev.dof in self.profiles:
                raise ModelError(f"input.lock.{ev.dof}", "a hinge with a reference profile cannot be locked")

    # -- what the compiled loop and the checks need -------------------------

    def bodies(self):
        return [b for ch in self.model.chains for b in ch.bodies]

    def reference_segments(self) -> list[list[Segment]]:
        """Per DOF, theta_ref(t) as polynomial segments."""
        out = []
        for name, body in zip(self.model.dof_names, self.bodies()):
            prof: Profile = self.profiles.get(name, Constant(body.hinge.theta_ref))
            out.append(prof.segments(body.hinge.theta))
        return out

    def nonconservative(self) -> list[str]:
        """Why E_orb, H_orb_N, E_rot, H_rot_N need not all be constants of this
        motion (empty when they are); ``affected`` tells which may drift.
        Locked hinges do no work and count as conservative."""
        return list(self._nonconservative)

    @cached_property
    def _nonconservative(self) -> tuple[str, ...]:
        # once per scenario (immutable): a run asks when it builds and when it records
        why = []
        names, labels = self.model.dof_names, dict(zip(self.model.dof_names, self.model.dof_labels))
        free = [(n, b) for n, b in zip(names, self.bodies()) if not b.hinge.locked]
        if any(b.hinge.c != 0.0 for _, b in free):
            why.append("damping (c > 0)")
        if any(b.hinge.u_motor != 0.0 for _, b in free):
            why.append("motor torque (u_motor)")
        if any(b.hinge.actuator is not None and b.hinge.actuator.friction for _, b in free):
            why.append("friction (f_coulomb, f_static)")
        if self.inputs.motor:
            why.append("motor torque profiles (" + ", ".join(self.inputs.motor) + ")")
        moving = [n for n, b in free
                  if b.hinge.theta_dot_ref != 0.0 or (n in self.profiles and self.profiles[n].moving())]
        if moving:
            why.append("moving references (" + ", ".join(labels[n] for n in moving) + ")")
        if np.any(self.loads.L_B):
            why.append("external torque (L_B)")
        if np.any(self.loads.F_N):
            why.append("external force (F_N)")
        if self.inputs.hub_torque is not None:
            why.append("external torque profile")
        if self.inputs.hub_force is not None:
            why.append("external force profile")
        acting = [ld.name for ld in self.body_loads if ld.moving()]
        if acting:
            why.append("loads on bodies (" + ", ".join(acting) + ")")
        if self.gravity is not None and self.gravity.gradient:
            why.append("gravity gradient (E_orb + E_rot + V_gg and H_orb_N + H_rot_N are conserved)")
        if any(ev.locked for ev in self.inputs.events):
            why.append("lock events (inelastic)")
        if self.controller is not None:
            why.append("attitude controller torque")
        return tuple(why)


QUANTITIES = ("E_orb", "H_orb_N", "E_rot", "H_rot_N")

# Internal hinge torques (damping, motors, moving references) do work but
# exert no net force or torque on the system; gravity acts at C, so the
# motion of C is a Kepler orbit whatever the bodies do.
_AFFECTS = {
    "damping": ("E_rot",),
    "motor torque": ("E_rot",),
    "moving references": ("E_rot",),
    "external torque": ("E_rot", "H_rot_N"),
    "attitude controller": ("E_rot", "H_rot_N"),
    "external force": QUANTITIES,
    "loads on bodies": QUANTITIES,
    "lock events": ("E_rot",),
    "gravity gradient": QUANTITIES,
    "friction": ("E_rot",),
    "flight software": QUANTITIES,
}


def affected(reasons) -> set[str]:
    """The quantities that the given ``nonconservative()`` reasons let drift."""
    out = set()
    for reason in reasons:
        for head, qs in _AFFECTS.items():
            if reason.startswith(head):
                out.update(qs)
    return out
