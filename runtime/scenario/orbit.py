"""Classical orbital elements of the system center of mass C to its inertial
position and velocity (Schaub and Junkins, Sec. 9.6), about a central body at N."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..derivation.model import ModelError, as_scalar


@dataclass(frozen=True)
class Orbit:
    """a (m), e, i, raan, argp, f (rad).  Ellipses need a > 0, e < 1;
    hyperbolas a < 0, e > 1; e = 1 (a parabola) has no finite a."""

    a: float
    e: float = 0.0
    i: float = 0.0
    raan: float = 0.0
    argp: float = 0.0
    f: float = 0.0

    def __post_init__(self):
        for key in ("a", "e", "i", "raan", "argp", "f"):
            object.__setattr__(self, key, as_scalar(getattr(self, key), key))
        if self.e < 0.0:
            raise ModelError("e", f"eccentricity must be >= 0, got {self.e}")
        if self.e == 1.0:
            raise ModelError("e", "e = 1 (parabola) has no semimajor axis; use r_CN_N, v_CN_N")
        if self.a == 0.0 or (self.a > 0.0) != (self.e < 1.0):
            raise ModelError("a", f"a = {self.a} does not fit e = {self.e} "
                                  "(ellipses have a > 0 and e < 1, hyperbolas a < 0 and e > 1)")
        if 1.0 + self.e * math.cos(self.f) <= 0.0:
            raise ModelError("f", "true anomaly lies beyond the hyperbola's asymptotes")

    def state(self, mu: float) -> tuple[np.ndarray, np.ndarray]:
        """r_CN_N, v_CN_N."""
        p = self.a * (1.0 - self.e * self.e)
        r = p / (1.0 + self.e * math.cos(self.f))
        r_pf = r * np.array([math.cos(self.f), math.sin(self.f), 0.0])
        v_pf = math.sqrt(mu / p) * np.array([-math.sin(self.f), self.e + math.cos(self.f), 0.0])
        dcm_NP = _rot3(self.raan) @ _rot1(self.i) @ _rot3(self.argp)
        return dcm_NP @ r_pf, dcm_NP @ v_pf


def _rot1(x: float) -> np.ndarray:
    c, s = math.cos(x), math.sin(x)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot3(x: float) -> np.ndarray:
    c, s = math.cos(x), math.sin(x)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
