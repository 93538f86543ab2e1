"""Inputs that vary in time (issue 12): motor torque profiles per hinge, hub
torque and force profiles, and lock/unlock events.

A profile is piecewise linear in time through its knots ``(t_k, value_k)``
(given in the scenario file or read from a CSV file); before the first knot
it holds the first value, after the last the last.  The compiled loop
evaluates it at every integrator stage, as a piecewise polynomial in the
format of ``profiles.pack``.

A lock event at time t locks (``locked = true``) or unlocks a hinge.  Locking
is a perfectly inelastic stop: an impulsive torque at that hinge (internal,
so total linear and angular momentum are unchanged) brings its rate to zero,
and the rates of the hub and of every other hinge jump accordingly; kinetic
energy drops.  Unlocking changes no rate: the hinge starts free at the rate
zero it had.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..derivation.model import ModelError, as_scalar
from .profiles import DEGREE, Segment


@dataclass(frozen=True)
class Linear:
    """Piecewise-linear function of time through the knots (t, values);
    ``values`` has one row per knot and ``width`` columns."""

    t: np.ndarray
    values: np.ndarray

    def __post_init__(self):
        t = np.asarray(self.t, float).reshape(-1)
        v = np.asarray(self.values, float)
        if v.ndim == 1:
            v = v.reshape(-1, 1)
        if len(t) < 1:
            raise ModelError("t", "a profile needs at least one knot")
        if not np.all(np.isfinite(t)):
            raise ModelError("t", "knots must be finite numbers")
        if not np.all(np.isfinite(v)):
            k = int(np.argmax(~np.all(np.isfinite(v.reshape(len(v), -1)), axis=1))) + 1
            raise ModelError("values", f"must be finite numbers (knot {k}: {v[k - 1].tolist()})")
        if np.any(np.diff(t) <= 0.0):
            k = int(np.argmax(np.diff(t) <= 0.0)) + 2
            raise ModelError("t", f"knot times must increase (knot {k}: {t[k - 1]} after {t[k - 2]})")
        if v.shape[0] != len(t):
            raise ModelError("values", f"{v.shape[0]} values for {len(t)} knot times")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", v)

    @property
    def width(self) -> int:
        return self.values.shape[1]

    def segments(self, column: int = 0) -> list[Segment]:
        """One column as polynomial segments: a hold of the first value, one
        linear piece per interval, a hold of the last value."""
        t, v = self.t, self.values[:, column]
        zeros = (0.0,) * (DEGREE - 1)
        segs = [Segment(float(t[0]), (float(v[0]), 0.0) + zeros)]
        for k in range(len(t) - 1):
            slope = (v[k + 1] - v[k]) / (t[k + 1] - t[k])
            segs.append(Segment(float(t[k]), (float(v[k]), float(slope)) + zeros))
        segs.append(Segment(float(t[-1]), (float(v[-1]), 0.0) + zeros))
        return segs

    def __call__(self, t) -> np.ndarray:
        """The value at time(s) t (for checks): np.interp per column."""
        return np.stack([np.interp(t, self.t, self.values[:, j]) for j in range(self.width)], -1)


def zero_segments() -> list[Segment]:
    return [Segment(0.0, (0.0,) * (DEGREE + 1))]


@dataclass(frozen=True)
class LockEvent:
    """At time ``t``, lock (``locked`` true) or unlock the hinge ``dof``."""

    dof: str
    t: float
    locked: bool

    def __post_init__(self):
        object.__setattr__(self, "t", as_scalar(self.t, "t"))
        if not self.t > 0.0:
            raise ModelError("t", f"an event happens at t > 0, got {self.t}")
        if not isinstance(self.locked, bool):
            raise ModelError("locked", f"expected true or false, got {self.locked!r}")


@dataclass(frozen=True)
class Inputs:
    """``motor``: DOF name -> Linear of one column (N m, added to u_motor);
    ``hub_torque``: Linear of 3 columns, torque about B in B components;
    ``hub_force``: Linear of 3 columns, force at B in N components;
    ``events``: lock events, in time order."""

    motor: dict = None
    hub_torque: Linear | None = None
    hub_force: Linear | None = None
    events: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "motor", dict(self.motor or {}))
        object.__setattr__(self, "events", tuple(sorted(self.events, key=lambda e: e.t)))
        seen = set()
        for ev in self.events:
            if (ev.dof, ev.t) in seen:   # which one holds would be the order of the file
                raise ModelError(f"lock.{ev.dof}", f"two lock events at t = {ev.t} for one hinge")
            seen.add((ev.dof, ev.t))
        for key in ("hub_torque", "hub_force"):
            prof = getattr(self, key)
            if prof is not None and prof.width != 3:
                raise ModelError(key, f"expected 3 columns per knot, got {prof.width}")
        for dof, prof in self.motor.items():
            if not isinstance(prof, Linear) or prof.width != 1:
                raise ModelError(f"{dof}.motor", "expected a one-column Linear profile")

    def motor_segments(self, dof_names) -> list[list[Segment]] | None:
        """Per DOF, the motor profile's segments (zero where none); None without any."""
        if not self.motor:
            return None
        return [self.motor[n].segments() if n in self.motor else zero_segments() for n in dof_names]

    def hub_segments(self) -> list[list[Segment]] | None:
        """Six channels (torque B, then force N); None without any hub profile."""
        if self.hub_torque is None and self.hub_force is None:
            return None
        out = []
        for prof in (self.hub_torque, self.hub_force):
            out += [prof.segments(j) if prof is not None else zero_segments() for j in range(3)]
        return out


def read_csv_columns(path, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Knots from a CSV file: time in the first column, ``columns`` values
    after it; lines starting with ``#`` and one header line of names are
    skipped.  Errors are ModelErrors naming the line."""
    try:
        text = open(path, encoding="utf-8").read().splitlines()
    except OSError as err:
        raise ModelError("csv", f"cannot read {path}: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ModelError("csv", f"{path}: byte {err.start} is not UTF-8 text "
                                "(a CSV file of knots is read as UTF-8)") from None
    rows = []
    for lineno, line in enumerate(text, start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        try:
            nums = [float(c) for c in cells]
        except ValueError:
            if not rows and lineno == next(i for i, ln in enumerate(text, 1)
                                           if ln.strip() and not ln.strip().startswith("#")):
                continue  # the header line
            raise ModelError("csv", f"{path}, line {lineno}: not a number in {line!r}") from None
        if len(nums) != columns + 1:
            raise ModelError("csv", f"{path}, line {lineno}: expected {columns + 1} columns "
                                    f"(t and {columns} values), got {len(nums)}")
        rows.append(nums)
    if not rows:
        raise ModelError("csv", f"{path}: no rows of numbers")
    a = np.array(rows)
    return a[:, 0], a[:, 1:]
