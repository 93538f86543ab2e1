"""Physical parameters of a hub carrying chains of sequentially rotating bodies.

These dataclasses are the one description of a model that every stage shares:
the SymPy derivation evaluates at them, the NumPy reference and the generated
kernels compute with them, the runtime builds them from scenario files.
They are immutable; workspaces live elsewhere.

Conventions (docs/scenario-format.md): ``[AB]`` maps B components to
A components; body ``i`` has frame ``S_i`` with origin at its hinge point, its
zero-angle orientation relative to its parent is ``dcm_S0P = [S_i0 P]`` and it
spins by ``theta_i`` about ``s_hat_S`` (components in ``S_i``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from functools import cached_property

import numpy as np

# Tolerances of the physical checks.  The data are user input in double
# precision written with a handful of digits, so 1e-9 accepts any axis or DCM
# typed to ten digits and rejects every genuinely wrong one.
UNIT_TOL = 1e-9
ORTHO_TOL = 1e-9
SYM_TOL = 1e-9


class ModelError(ValueError):
    """Invalid physical data.  ``where`` names the offending field, e.g.
    ``arm.body[2].s_hat_S``; ``source`` (a file name) is filled in by loaders."""

    def __init__(self, where: str, message: str, source: str | None = None):
        self.where = where
        self.message = message
        self.source = source
        super().__init__(self._text())

    def _text(self) -> str:
        head = f"{self.source}: " if self.source else ""
        return f"{head}{self.where}: {self.message}"

    def with_source(self, source: str) -> "ModelError":
        return ModelError(self.where, self.message, source)


# Input conversions shared by every dataclass that takes user numbers: each
# returns a read-only float array (or a float) or raises ModelError at `where`.

def as_vector3(value, where: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(where, f"expected 3 numbers, got {value!r}") from None
    if arr.shape != (3,):
        raise ModelError(where, f"expected 3 numbers, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ModelError(where, "contains a non-finite number")
    arr.setflags(write=False)
    return arr


def as_matrix33(value, where: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(where, f"expected a 3x3 matrix, got {value!r}") from None
    if arr.shape != (3, 3):
        raise ModelError(where, f"expected a 3x3 matrix, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ModelError(where, "contains a non-finite number")
    arr.setflags(write=False)
    return arr


def as_scalar(value, where: str) -> float:
    if isinstance(value, bool):
        raise ModelError(where, f"expected a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ModelError(where, f"expected a number, got {value!r}") from None
    if not math.isfinite(x):  # (not numpy: 30x the cost on a float, and a campaign run converts ~140)
        raise ModelError(where, "is not finite")
    return x


# Each check below is a pure function of the values it looks at, and a Monte
# Carlo campaign builds its nominal model again in every run with a few
# values changed (a dispersed hinge stiffness leaves every mass property as
# it was; a component repeats one plate's inertia): a value that passed a
# check is not checked again.  Only passes are kept, so a failing value is
# checked, and named at its ``where``, every time.
_PASSED: set = set()
PASSED_MAX = 1 << 14  # bounded: forgotten all at once when full


def _values_key(check: str, *parts) -> tuple:
    """What a check's outcome depends on: arrays by shape and bits."""
    return (check, *((p.shape, p.tobytes()) if isinstance(p, np.ndarray) else p for p in parts))


def _passed(key: tuple) -> bool:
    return key in _PASSED


def _remember(key: tuple) -> None:
    if len(_PASSED) >= PASSED_MAX:
        _PASSED.clear()
    _PASSED.add(key)


def check_inertia(I: np.ndarray, where: str, definite: bool) -> None:
    """Symmetric, positive (semi)definite, and obeying the triangle inequality
    of principal moments (a physical body cannot violate it)."""
    I = np.asarray(I, float)
    key = _values_key("inertia", I, definite)
    if _passed(key):
        return
    scale = max(1.0, float(np.max(np.abs(I))))
    if np.max(np.abs(I - I.T)) > SYM_TOL * scale:
        raise ModelError(where, "inertia is not symmetric")
    eig = np.linalg.eigvalsh(0.5 * (I + I.T))
    floor = -1e-12 * scale
    if definite and eig[0] <= 1e-12 * scale:
        raise ModelError(where, f"inertia is not positive definite (principal moments {eig})")
    if eig[0] < floor:
        raise ModelError(where, f"inertia is not positive semidefinite (principal moments {eig})")
    if eig[2] > eig[0] + eig[1] + 1e-9 * scale:
        raise ModelError(
            where,
            f"principal moments {eig} break the triangle inequality (no rigid body has them)",
        )
    _remember(key)


def check_unit_axis(s: np.ndarray, where: str) -> None:
    s = np.asarray(s, float)
    key = _values_key("axis", s)
    if _passed(key):
        return
    norm = float(np.linalg.norm(s))
    if norm == 0.0:
        raise ModelError(where, "axis has zero length")
    if abs(norm - 1.0) > UNIT_TOL:
        raise ModelError(where, f"axis is not a unit vector (norm {norm:.12g})")
    _remember(key)


def check_dcm(C: np.ndarray, where: str) -> None:
    C = np.asarray(C, float)
    key = _values_key("dcm", C)
    if _passed(key):
        return
    err = float(np.max(np.abs(C @ C.T - np.eye(3))))
    if err > ORTHO_TOL:
        raise ModelError(where, f"DCM is not orthonormal (max |C C^T - I| = {err:.3g})")
    det = float(np.linalg.det(C))
    if det < 0.0:
        raise ModelError(where, "DCM is left-handed (determinant -1)")
    _remember(key)


@dataclass(frozen=True)
class Hub:
    """Rigid hub: mass, inertia about its CoM Bc (B components), Bc from B."""

    mass: float
    I_Bc_B: np.ndarray
    r_BcB_B: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        where = "hub"
        object.__setattr__(self, "mass", as_scalar(self.mass, f"{where}.mass"))
        object.__setattr__(self, "I_Bc_B", as_matrix33(self.I_Bc_B, f"{where}.I_Bc_B"))
        object.__setattr__(self, "r_BcB_B", as_vector3(self.r_BcB_B, f"{where}.r_BcB_B"))
        if self.mass <= 0.0:
            raise ModelError(f"{where}.mass", f"must be > 0, got {self.mass}")
        check_inertia(self.I_Bc_B, f"{where}.I_Bc_B", definite=True)


# Motor limits that are off unless > 0, and friction torques that must be >= 0
ACTUATOR_POSITIVE = ("u_max", "Omega_max", "P_max", "beta_static", "Omega_limit_cycle")
ACTUATOR_NONNEGATIVE = ("u_min", "f_coulomb", "f_static")
# Actuator.law -> kc_actuator.law (actuators.h): Basilisk's
# reactionWheelStateEffector, VSCMGStateEffector's wheel and gimbal
ACTUATOR_LAWS = {"reaction_wheel": 0.0, "vscmg_wheel": 1.0, "vscmg_gimbal": 2.0}


@dataclass(frozen=True, kw_only=True)
class Actuator:
    """The motor limits and the friction (besides the damper ``c``) of a
    hinge, with the semantics of Basilisk's reactionWheelStateEffector, or
    for a VSCMG's parts its VSCMGStateEffector (``law``; docs/components.md,
    "Motor limits and friction"); ``None`` is off.  The runtime applies the
    limits to the motor command once per step, from the rate at the start
    of the step, and evaluates the friction at every integrator stage (a
    VSCMG part's Coulomb friction once per step, with the limits)."""

    u_max: float | None = None        # N m, clamp of the command
    u_min: float | None = None        # N m, deadband
    Omega_max: float | None = None    # rad/s, no torque that speeds the hinge past it
    P_max: float | None = None        # W, |u Omega| limit
    f_coulomb: float | None = None    # N m
    f_static: float | None = None     # N m, Stribeck breakaway torque (with beta_static)
    beta_static: float | None = None  # rad/s, Stribeck speed scale (with f_static)
    # rad/s, below it friction is a linear ramp: Basilisk's omegaLimitCycle
    # (default 1e-4, as Basilisk's wheel) or a VSCMG's Omega_max
    # wheelLinearFrictionRatio (default none, as Basilisk's VSCMG); a wider
    # one makes the ramp well-posed at a coarse step
    Omega_limit_cycle: float | None = None
    # whose semantics (ACTUATOR_LAWS), set by the component, not a file key
    law: str = "reaction_wheel"

    def checked(self, where: str, prefix: str = "") -> "Actuator":
        """These parameters as floats, or the ModelError naming
        ``where.<prefix><field>`` (a file's key)."""
        if self.law not in ACTUATOR_LAWS:
            raise ModelError(f"{where}.actuator", f"law must be one of {', '.join(ACTUATOR_LAWS)}, "
                             f"got {self.law!r}")
        kw = {"law": self.law}
        for f in fields(self):
            if f.name == "law":
                continue
            value = getattr(self, f.name)
            key = f"{where}.{prefix}{f.name}"
            if value is None:
                kw[f.name] = None
                continue
            x = as_scalar(value, key)
            if f.name in ACTUATOR_POSITIVE and not x > 0.0:
                raise ModelError(key, f"must be > 0, got {x} (leave it out for no limit)")
            if f.name in ACTUATOR_NONNEGATIVE and not x >= 0.0:
                raise ModelError(key, f"must be >= 0, got {x}")
            kw[f.name] = x
        if (kw["f_static"] is None) != (kw["beta_static"] is None):
            given, missing = (("f_static", "beta_static") if kw["beta_static"] is None
                              else ("beta_static", "f_static"))
            raise ModelError(f"{where}.{prefix}{missing}",
                             f"the Stribeck friction needs both f_static and beta_static "
                             f"({prefix}{given} is given)")
        return Actuator(**kw)

    @property
    def friction(self) -> bool:
        return bool(self.f_coulomb) or self.beta_static is not None

    @property
    def ramp(self) -> float:
        """The friction ramp's half-width, rad/s (0: none): Omega_limit_cycle
        or the default of the friction law that runs (a VSCMG part with the
        Stribeck branch runs the reaction wheel's)."""
        if self.Omega_limit_cycle is not None:
            return self.Omega_limit_cycle
        return 1e-4 if self.law == "reaction_wheel" or self.beta_static is not None else 0.0


@dataclass(frozen=True, kw_only=True)
class Hinge:
    """The hinge that carries a body: its initial state and torque inputs,
    ``u = u_motor - k (theta - theta_ref) - c (theta_dot - theta_dot_ref)``
    (docs/scenario-format.md, conventions), the motor command going through ``actuator``'s
    limits and its friction added when given; a locked hinge stays at
    ``theta``.  Component parts that carry a hinge (``components.Wheel``
    etc.) extend it."""

    theta: float = 0.0
    theta_dot: float = 0.0
    k: float = 0.0
    c: float = 0.0
    u_motor: float = 0.0
    theta_ref: float = 0.0
    theta_dot_ref: float = 0.0
    locked: bool = False
    actuator: Actuator | None = None

    def checked(self, where: str) -> "Hinge":
        """These inputs as a plain Hinge of floats, or the ModelError naming
        ``where.<field>``."""
        kw = {}
        for name in HINGE_NUMBERS:
            kw[name] = as_scalar(getattr(self, name), f"{where}.{name}")
        if not isinstance(self.locked, bool):
            raise ModelError(f"{where}.locked", f"expected true or false, got {self.locked!r}")
        for name in ("k", "c"):
            if kw[name] < 0.0:
                raise ModelError(f"{where}.{name}", f"must be >= 0, got {kw[name]}")
        actuator = self.actuator
        if actuator is not None:
            if not isinstance(actuator, Actuator):
                raise ModelError(f"{where}.actuator", f"expected an Actuator, got {actuator!r}")
            actuator = actuator.checked(where)
        return Hinge(**kw, locked=self.locked, actuator=actuator)


HINGE_FIELDS = tuple(f.name for f in fields(Hinge))
HINGE_NUMBERS = tuple(name for name in HINGE_FIELDS if name not in ("locked", "actuator"))


@dataclass(frozen=True)
class Body:
    """One rigid body of a chain and the hinge that carries it.

    Geometry and mass properties define the dynamics; ``hinge`` holds the
    inputs the runtime evaluates into the hinge torque.
    """

    mass: float
    I_Sc_S: np.ndarray
    r_ScS_S: np.ndarray
    r_SP_P: np.ndarray
    s_hat_S: np.ndarray
    dcm_S0P: np.ndarray = field(default_factory=lambda: np.eye(3))
    hinge: Hinge = Hinge()
    where: str = "body"
    label: str = ""   # the DOF's name in its component's terms when ``where`` is not one (rw1.spin)

    def __post_init__(self):
        w = self.where
        object.__setattr__(self, "mass", as_scalar(self.mass, f"{w}.mass"))
        for name in ("r_ScS_S", "r_SP_P", "s_hat_S"):
            object.__setattr__(self, name, as_vector3(getattr(self, name), f"{w}.{name}"))
        for name in ("I_Sc_S", "dcm_S0P"):
            object.__setattr__(self, name, as_matrix33(getattr(self, name), f"{w}.{name}"))
        if not isinstance(self.hinge, Hinge):
            raise ModelError(f"{w}.hinge", f"expected a Hinge, got {self.hinge!r}")
        object.__setattr__(self, "hinge", self.hinge.checked(w))
        if self.mass < 0.0:
            raise ModelError(f"{w}.mass", f"must be >= 0, got {self.mass}")
        check_inertia(self.I_Sc_S, f"{w}.I_Sc_S", definite=False)
        check_unit_axis(self.s_hat_S, f"{w}.s_hat_S")
        check_dcm(self.dcm_S0P, f"{w}.dcm_S0P")

    def with_hinge(self, **changes) -> "Body":
        """The same body with some hinge inputs changed."""
        return replace(self, hinge=replace(self.hinge, **changes))


@dataclass(frozen=True)
class Chain:
    """An ordered chain of bodies 1..n; body 1's parent is the hub."""

    name: str
    bodies: tuple[Body, ...]

    def __post_init__(self):
        object.__setattr__(self, "bodies", tuple(self.bodies))
        if not self.name or not isinstance(self.name, str):
            raise ModelError("effector.name", "must be a non-empty string")
        if len(self.bodies) == 0:
            raise ModelError(f"{self.name}.body", "a chain needs at least one body")

    @property
    def n(self) -> int:
        return len(self.bodies)


@dataclass(frozen=True)
class Model:
    hub: Hub
    chains: tuple[Chain, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "chains", tuple(self.chains))
        names = [c.name for c in self.chains]
        for name in names:
            if names.count(name) > 1:
                raise ModelError(f"{name}.name", "effector names must be unique")
        for chain in self.chains:
            check_chain_regular(chain)

    # The layout below is computed once per model (a Model is immutable;
    # the runtime asks for it many times a run)
    @cached_property
    def n_total(self) -> int:
        return sum(c.n for c in self.chains)

    @cached_property
    def offsets(self) -> tuple[int, ...]:
        """Index of each chain's first DOF in the stacked theta, plus the total."""
        out, k = [0], 0
        for c in self.chains:
            k += c.n
            out.append(k)
        return tuple(out)

    @cached_property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(f"{c.name}.body[{i + 1}]" for c in self.chains for i in range(c.n))

    @cached_property
    def dof_labels(self) -> tuple[str, ...]:
        """Each DOF in its component's own terms (``arm.link[2].axis[1]``,
        ``rw1.spin``): the body's ``label``, else its ``where``; the
        ``dof_names`` entry where that is not a name of its own inside the
        chain (``where`` left at its default, the bare chain name, a repeat)."""
        names = self.dof_names
        out = []
        for c in self.chains:
            for b in c.bodies:
                own = b.label or b.where
                out.append(own if own.startswith(f"{c.name}.") else None)
        return tuple(lbl if lbl is not None and out.count(lbl) == 1 else name
                     for lbl, name in zip(out, names))


@dataclass(frozen=True)
class ChainPartials:
    """Per body j of a chain at given angles, B components: mass m[j],
    inertia about its CoM I[j], CoM position from B r_Sc[j] (Eq. 17), and
    the partial velocity of its CoM V[j, a] and partial angular velocity
    W[j, a] with respect to hinge rate a (Table 2, rows 7..6+N), hub held
    fixed; its hinge point from B r_S[j] (Eq. 17)."""

    m: np.ndarray
    I: np.ndarray
    r_Sc: np.ndarray
    V: np.ndarray
    W: np.ndarray
    r_S: np.ndarray


@dataclass(frozen=True)
class ChainFrames:
    """The chain's forward pass at angles theta of shape (..., n) (one
    configuration, or one per row), B components: [B S_j] dcm_BS (..., n, 3, 3),
    hinge points r_S and centers of mass r_Sc from B and spin axes s (..., n, 3)
    (Eqs. 17, 27)."""

    dcm_BS: np.ndarray
    r_S: np.ndarray
    r_Sc: np.ndarray
    s: np.ndarray


def chain_frames(chain: Chain, theta) -> ChainFrames:
    """Frames and points from the hub outward (module docstring of ChainFrames);
    vectorized over the leading axes of theta."""
    theta = np.asarray(theta, float)
    lead = theta.shape[:-1]
    n = chain.n
    dcm_BS = np.zeros(lead + (n, 3, 3)); r_S = np.zeros(lead + (n, 3))
    r_Sc = np.zeros(lead + (n, 3)); s = np.zeros(lead + (n, 3))
    dcm_BP, r_P = np.broadcast_to(np.eye(3), lead + (3, 3)), np.zeros(lead + (3,))
    for i, b in enumerate(chain.bodies):
        r_S[..., i, :] = r_P + dcm_BP @ b.r_SP_P
        ct, st = np.cos(theta[..., i])[..., None, None], np.sin(theta[..., i])[..., None, None]
        sx = np.array([[0, -b.s_hat_S[2], b.s_hat_S[1]], [b.s_hat_S[2], 0, -b.s_hat_S[0]],
                       [-b.s_hat_S[1], b.s_hat_S[0], 0]])
        dcm_SS0 = ct * np.eye(3) - st * sx + (1 - ct) * np.outer(b.s_hat_S, b.s_hat_S)
        D = dcm_BP @ np.swapaxes(dcm_SS0 @ b.dcm_S0P, -1, -2)
        dcm_BS[..., i, :, :] = D
        s[..., i, :] = D @ b.s_hat_S
        r_Sc[..., i, :] = r_S[..., i, :] + D @ b.r_ScS_S
        dcm_BP, r_P = D, r_S[..., i, :]
    return ChainFrames(dcm_BS, r_S, r_Sc, s)


def chain_partials(chain: Chain, theta: np.ndarray) -> ChainPartials:
    """The chain's forward pass (``chain_frames``) and its partial-velocity
    table; vectorized over the leading axes of theta, as ``chain_frames``
    (the arrays get them in front)."""
    return with_mass_properties(chain, *chain_motion(chain, theta))


def chain_motion(chain: Chain, theta: np.ndarray) -> tuple[ChainFrames, np.ndarray, np.ndarray]:
    """The chain's frames and its partial velocities V[j, a] and partial
    angular velocities W[j, a] (Table 2, rows 7..6+N; ``ChainPartials``):
    its geometry's part, independent of the bodies' masses and inertias."""
    n = chain.n
    f = chain_frames(chain, theta)
    s, r_S, r_Sc = f.s, f.r_S, f.r_Sc
    outboard = np.tril(np.ones((n, n)))  # [j, a] = 1 when body j is outboard of (or is) hinge a
    V = np.cross(s[..., None, :, :], r_Sc[..., :, None, :] - r_S[..., None, :, :]) * outboard[:, :, None]
    W = np.broadcast_to(s[..., None, :, :], s.shape[:-2] + (n, n, 3)) * outboard[:, :, None]
    return f, V, W


def with_mass_properties(chain: Chain, f: ChainFrames, V: np.ndarray, W: np.ndarray) -> ChainPartials:
    """``chain_motion``'s table with the bodies' masses and inertias (in B) added."""
    I_S = np.array([b.I_Sc_S for b in chain.bodies]).reshape(chain.n, 3, 3)
    I = f.dcm_BS @ I_S @ np.swapaxes(f.dcm_BS, -1, -2)
    m = np.array([b.mass for b in chain.bodies], float)
    return ChainPartials(m, I, f.r_Sc, V, W, f.r_S)


def effector_mass_matrix_fast(chain: Chain, theta) -> np.ndarray:
    """M_theta (Eq. 48) assembled from the partial-velocity table, vectorized
    (used for validation, where the literal triple sum would cost O(N^3)),
    also over the leading axes of theta (one matrix per configuration)."""
    return mass_matrix_of(chain_partials(chain, np.asarray(theta, float)))


def mass_matrix_of(p: ChainPartials) -> np.ndarray:
    """M_theta (Eq. 48) of a partial-velocity table: sum over bodies j of
    m_j V_ja . V_jb + W_ja . I_j W_jb, as one matrix product over the
    (body, component) pairs: at N = 10 a quarter of the time of the two
    einsums it replaced, at N = 20 an eighth."""
    def by_rate(X):  # [..., j, a, x] -> [..., a, (j, x)]
        return np.swapaxes(X, -3, -2).reshape(X.shape[:-3] + (X.shape[-2], -1))
    left = np.concatenate([by_rate(p.V * p.m[:, None, None]), by_rate(p.W @ p.I)], axis=-1)
    right = np.concatenate([by_rate(p.V), by_rate(p.W)], axis=-1)
    return left @ np.swapaxes(right, -1, -2)


_MOTIONS: dict = {}  # the chain_motion of check_chain_regular's configurations, by geometry


def _check_motion(chain: Chain) -> tuple[ChainFrames, np.ndarray, np.ndarray]:
    """``chain_motion`` at the zero angles and one generic configuration.
    Kept by the chain's geometry: a campaign that disperses masses or
    inertias builds the same geometry in every run (0.26 of the check's
    0.38 ms on the paper's panel)."""
    key = _values_key("motion", *(x for b in chain.bodies for x in (
        b.r_ScS_S, b.r_SP_P, b.s_hat_S, b.dcm_S0P)))
    if key not in _MOTIONS:
        if len(_MOTIONS) >= PASSED_MAX:
            _MOTIONS.clear()
        rng = np.random.default_rng(12345)
        _MOTIONS[key] = chain_motion(chain, np.stack([np.zeros(chain.n),
                                                      rng.uniform(-np.pi, np.pi, chain.n)]))
    return _MOTIONS[key]


def check_chain_regular(chain: Chain) -> None:
    """The effector mass matrix M_theta (Eq. 48) must be positive definite for
    every configuration.  It is exactly when every free axis drives some mass
    or inertia: a hinge whose outboard bodies are all massless and inertialess,
    or whose axis passes through all outboard mass with zero inertia about it,
    makes M_theta singular.  The check evaluates M_theta at the zero angles and
    at one generic configuration, because a degeneracy that holds at every
    configuration shows at both."""
    free = [i for i, b in enumerate(chain.bodies) if not b.hinge.locked]
    if not free:
        return
    # what M_theta depends on: the bodies' mass properties and geometry and
    # which hinges are free (not the hinge inputs, which a campaign disperses most)
    key = _values_key("regular", tuple(free), *(x for b in chain.bodies for x in (
        b.mass, b.I_Sc_S, b.r_ScS_S, b.r_SP_P, b.s_hat_S, b.dcm_S0P)))
    if _passed(key):
        return
    # The threshold is relative to what the chain carries (inertias, masses
    # times a bound on every lever arm), not to M itself: when every entry of
    # M is roundoff (a point mass on its own axis) M's own scale is roundoff.
    lever2 = sum(float(b.r_SP_P @ b.r_SP_P + b.r_ScS_S @ b.r_ScS_S) for b in chain.bodies)
    scale = sum(float(np.trace(b.I_Sc_S)) + b.mass * lever2 for b in chain.bodies)
    # both configurations in one vectorized pass
    Ms = mass_matrix_of(with_mass_properties(chain, *_check_motion(chain)))[:, free][:, :, free]
    for M, eig in zip(Ms, np.linalg.eigvalsh(0.5 * (Ms + np.swapaxes(Ms, -1, -2)))):
        if scale <= 0.0 or eig[0] <= 1e-12 * scale:
            j = int(np.argmin(np.diag(M)))
            body = chain.bodies[free[j]]
            raise ModelError(
                f"{body.where}",
                "the effector mass matrix M_theta is singular: this hinge and the bodies "
                "outboard of it carry no mass or inertia about its axis",
            )
    _remember(key)
