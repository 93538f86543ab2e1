"""Reference profiles theta_ref(t), theta_dot_ref(t) for a hinge's spring-damper.

Every profile is an analytic function of time, handed to the compiled loop as
a piecewise polynomial in local time (``theta_ref = sum_k c_k (t - t0)^k``,
degree <= 5) so it is evaluated exactly at every integrator stage.  Before the
first segment the profile holds its start value, after the last its end value.

Smoothed bang-bang (issue 5): from theta_0 to theta_final with peak angular
acceleration ``a`` and smoothing time ``T_s``, zero rate at both ends, five
segments of acceleration (sign of theta_final - theta_0; tau local time):

1. ramp up over T_s:        a (3 tau^2/T_s^2 - 2 tau^3/T_s^3)
2. constant over t_b:       a
3. reversal over 2 T_s:     a (1 - 3 tau^2/(2 T_s^2) + tau^3/(2 T_s^3))
4. constant over t_b:       -a
5. ramp down over T_s:      -a (1 - 3 tau^2/T_s^2 + 2 tau^3/T_s^3)

Integrating twice, the travel is a (t_b^2 + 3 T_s t_b + 21/10 T_s^2), so
t_b = (-3 T_s + sqrt(0.6 T_s^2 + 4 |delta| / a)) / 2, which needs
|delta| >= 2.1 a T_s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..derivation.model import Hinge, as_scalar
from ..errors import ScenarioError, within

DEGREE = 5  # highest power of local time in a segment


@dataclass(frozen=True)
class Segment:
    """theta_ref(t) = sum_k coef[k] (t - t0)^k for t0 <= t (until the next segment)."""

    t0: float
    coef: tuple[float, ...]  # DEGREE + 1 coefficients, increasing powers


def _integrate_twice(acc: np.ndarray, theta0: float, rate0: float) -> np.ndarray:
    """Coefficients (increasing powers) of theta(tau) from those of its acceleration."""
    out = np.zeros(DEGREE + 1)
    out[0], out[1] = theta0, rate0
    for k, ak in enumerate(acc):
        out[k + 2] += ak / ((k + 1) * (k + 2))
    return out


def _poly_end(coef: np.ndarray, tau: float) -> tuple[float, float]:
    """theta and theta_dot at local time tau."""
    p = np.polynomial.polynomial
    return float(p.polyval(tau, coef)), float(p.polyval(tau, p.polyder(coef)))


def _chain_segments(t_start: float, theta0: float, accs, durations) -> list[Segment]:
    """Segments from acceleration polynomials, continuous in theta and rate,
    followed by the final hold."""
    segs, t, th, rate = [], t_start, theta0, 0.0
    for acc, d in zip(accs, durations):
        if d <= 0.0:
            continue
        coef = _integrate_twice(np.asarray(acc, float), th, rate)
        segs.append(Segment(t, tuple(coef)))
        th, rate = _poly_end(coef, d)
        t += d
    return segs + [Segment(t, (th,) + (0.0,) * DEGREE)]


@dataclass(frozen=True)
class Constant:
    """theta_ref(t) = theta_ref, theta_dot_ref = 0."""

    theta_ref: float = 0.0

    def __post_init__(self):
        _finite(self)

    def segments(self, theta_initial: float) -> list[Segment]:
        return [Segment(0.0, (self.theta_ref,) + (0.0,) * DEGREE)]

    def moving(self) -> bool:
        return False


@dataclass(frozen=True)
class BangBang:
    """Constant acceleration a toward theta_final for t_b, then -a for t_b,
    t_b = sqrt(|delta| / a).  theta_0 defaults to the hinge's initial angle."""

    theta_final: float
    a: float
    theta_0: float | None = None
    t_start: float = 0.0

    def __post_init__(self):
        _finite(self)
        _positive(self.a, "a")
        _nonnegative(self.t_start, "t_start")

    def segments(self, theta_initial: float) -> list[Segment]:
        th0 = theta_initial if self.theta_0 is None else self.theta_0
        delta = self.theta_final - th0
        a = math.copysign(self.a, delta)
        t_b = math.sqrt(abs(delta) / self.a)
        segs = _chain_segments(self.t_start, th0, [[a], [-a]], [t_b, t_b])
        # the last hold lands on theta_final up to round-off; make it exact
        segs[-1] = Segment(segs[-1].t0, (self.theta_final,) + (0.0,) * DEGREE)
        return [Segment(0.0, (th0,) + (0.0,) * DEGREE)] + segs

    def moving(self) -> bool:
        return True


@dataclass(frozen=True)
class SmoothedBangBang:
    """The five-segment smoothed bang-bang of the module docstring."""

    theta_final: float
    a: float
    T_s: float
    theta_0: float | None = None
    t_start: float = 0.0

    def __post_init__(self):
        _finite(self)
        _positive(self.a, "a")
        _positive(self.T_s, "T_s")
        _nonnegative(self.t_start, "t_start")

    def coast_time(self, theta_initial: float) -> float:
        """t_b that makes the travel a (t_b^2 + 3 T_s t_b + 2.1 T_s^2) equal |delta|."""
        th0 = theta_initial if self.theta_0 is None else self.theta_0
        delta = abs(self.theta_final - th0)
        T = self.T_s
        if delta == 0.0:
            return 0.0
        if delta < 2.1 * self.a * T * T * (1.0 - 1e-12):
            raise ScenarioError(
                "theta_final",
                f"travel {delta:.6g} rad is shorter than the smoothing alone covers "
                f"(2.1 a T_s^2 = {2.1 * self.a * T * T:.6g} rad): lower a or T_s",
            )
        return max(0.0, 0.5 * (-3.0 * T + math.sqrt(0.6 * T * T + 4.0 * delta / self.a)))

    def segments(self, theta_initial: float) -> list[Segment]:
        th0 = theta_initial if self.theta_0 is None else self.theta_0
        delta = self.theta_final - th0
        hold0 = Segment(0.0, (th0,) + (0.0,) * DEGREE)
        if delta == 0.0:
            return [hold0]
        t_b = self.coast_time(theta_initial)
        a = math.copysign(self.a, delta)
        T = self.T_s
        accs = [
            [0.0, 0.0, 3.0 * a / T**2, -2.0 * a / T**3],          # 1: ramp up
            [a],                                                  # 2: constant +a
            [a, 0.0, -1.5 * a / T**2, 0.5 * a / T**3],            # 3: reversal
            [-a],                                                 # 4: constant -a
            [-a, 0.0, 3.0 * a / T**2, -2.0 * a / T**3],           # 5: ramp down
        ]
        segs = _chain_segments(self.t_start, th0, accs, [T, t_b, 2.0 * T, t_b, T])
        segs[-1] = Segment(segs[-1].t0, (self.theta_final,) + (0.0,) * DEGREE)
        return [hold0] + segs

    def moving(self) -> bool:
        return True


Profile = Constant | BangBang | SmoothedBangBang

KINDS = {"constant": Constant, "bang_bang": BangBang, "smoothed_bang_bang": SmoothedBangBang}


def _finite(profile) -> None:
    """Every number a profile is given is finite: a NaN or an infinity would
    reach the loop as the reference itself and end the run as a divergence."""
    for f in fields(profile):
        value = getattr(profile, f.name)
        if value is not None:
            object.__setattr__(profile, f.name, as_scalar(value, f.name))


def _positive(x: float, key: str) -> None:
    if not x > 0.0:
        raise ScenarioError(key, f"must be > 0, got {x}")


def _nonnegative(x: float, key: str) -> None:
    if not x >= 0.0:
        raise ScenarioError(key, f"must be >= 0, got {x}")


def evaluate(segments: list[Segment], t: float) -> tuple[float, float]:
    """theta_ref, theta_dot_ref at time t (the same rule as the compiled loop)."""
    seg = segments[0]
    for s in segments:
        if t >= s.t0:
            seg = s
    return _poly_end(np.asarray(seg.coef), t - seg.t0)


def pack(per_dof: list[list[Segment]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat arrays for the compiled loop: start index of each DOF's segments
    (n + 1 entries), segment start times, coefficients (DEGREE + 1 per segment)."""
    start = np.zeros(len(per_dof) + 1, dtype=np.intc)
    t0, coef = [], []
    for i, segs in enumerate(per_dof):
        start[i + 1] = start[i] + len(segs)
        for s in segs:
            t0.append(s.t0)
            coef.append(s.coef)
    return (start, np.array(t0, float).reshape(-1),
            np.array(coef, float).reshape(-1, DEGREE + 1))


def check_profile_on(hinge: Hinge, profile, where: str) -> None:
    """The rules for a reference profile on a hinge, ``where`` naming the
    profile's table: not on a locked hinge, not together with a constant
    reference, and a travel the profile can make from the hinge's angle."""
    if hinge.locked:
        raise ScenarioError(where, "a locked hinge takes no reference profile")
    if hinge.theta_ref != 0.0 or hinge.theta_dot_ref != 0.0:
        raise ScenarioError(where, "give a profile or theta_ref/theta_dot_ref, not both")
    with within(where):
        profile.segments(hinge.theta)  # solves t_b: a travel too short fails here
