"""Hub attitude controller: MRP proportional-derivative feedback to an inertial
target (Schaub and Junkins, Analytical Mechanics of Space Systems, Sec. 8.4),

    L_B = -K sigma_BR - P omega_BR,     omega_BR = omega_BN (the target is inertial),

with gains given directly or from a settling time T and damping ratio xi of
the linearized closed loop about the largest principal axis:
P = 2 I_max / T, K = (P / xi)^2 / I_max.  I_max is the largest principal
inertia about B of the undeflected spacecraft (every hinge at theta = 0).

The compiled loop evaluates the same law (``integrator.c``); this module
computes gains and gives the Python form for the reference integrator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..derivation.model import Model, ModelError, as_scalar, as_vector3
from ..derivation.reference import chain_positions


@dataclass(frozen=True)
class MrpPD:
    """Give either ``K`` and ``P`` or settling time ``T`` and damping ``xi``.
    ``period`` > 0 samples the torque at t = 0, period, 2 period, ... and holds
    it (zero-order hold); 0 evaluates it at every integrator stage."""

    sigma_RN: np.ndarray = field(default_factory=lambda: np.zeros(3))
    K: float | None = None
    P: float | None = None
    T: float | None = None
    xi: float | None = None
    period: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "sigma_RN", as_vector3(self.sigma_RN, "sigma_RN"))
        for key in ("K", "P", "T", "xi"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, as_scalar(getattr(self, key), key))
        object.__setattr__(self, "period", as_scalar(self.period, "period"))
        direct = self.K is not None or self.P is not None
        settling = self.T is not None or self.xi is not None
        if direct and settling:
            raise ModelError("T" if self.T is not None else "xi",
                             "give the gains K and P, or T and xi, not both")
        if direct:
            for key in ("K", "P"):
                if getattr(self, key) is None:
                    raise ModelError(key, "K and P go together: this one is missing")
                if getattr(self, key) < 0.0:
                    raise ModelError(key, f"must be >= 0, got {getattr(self, key)}")
        elif settling:
            for key in ("T", "xi"):
                if getattr(self, key) is None:
                    raise ModelError(key, "T and xi go together: this one is missing")
                if not getattr(self, key) > 0.0:
                    raise ModelError(key, f"must be > 0, got {getattr(self, key)}")
        else:
            raise ModelError("K", "give the gains K and P, or settling time T and damping xi")
        if self.period < 0.0:
            raise ModelError("period", f"must be >= 0, got {self.period}")

    def gains(self, model: Model) -> tuple[float, float]:
        """(K, P), from T and xi when those were given."""
        if self.K is not None:
            return self.K, self.P
        return gains_from_settling(largest_principal_inertia(model), self.T, self.xi)


def gains_from_settling(I_max: float, T: float, xi: float) -> tuple[float, float]:
    """P = 2 I_max / T, K = (P / xi)^2 / I_max."""
    P = 2.0 * I_max / T
    return (P / xi) ** 2 / I_max, P


def inertia_about_B(model: Model) -> np.ndarray:
    """Inertia of the whole undeflected spacecraft about point B, B components
    (Eq. 42 at theta = 0: the parallel-axis theorem on the hub and every
    body, -m [r~][r~] = m (|r|^2 [E] - r r^T), summed over all bodies at once:
    a campaign computes it in every run whose masses are dispersed)."""
    hub = model.hub
    kins = [chain_positions(chain, np.zeros(chain.n)) for chain in model.chains]
    m = np.concatenate([[hub.mass], *(k.m for k in kins)])
    r = np.vstack([hub.r_BcB_B, *(k.r_Sc for k in kins)])
    I = hub.I_Bc_B + sum(k.I.sum(axis=0) for k in kins)
    return I + (m @ (r * r).sum(axis=1)) * np.eye(3) - (m[:, None] * r).T @ r


def largest_principal_inertia(model: Model) -> float:
    return float(np.linalg.eigvalsh(inertia_about_B(model))[-1])


def mrp_shadow(s: np.ndarray) -> np.ndarray:
    return -s / float(s @ s)


# The relative attitude and the torque in plain floats: a flight-software callback
# evaluates them once per call, where NumPy costs about a microsecond per operation
# on 3-vectors (np.cross alone several) and floats a few tens of nanoseconds.

def _floats3(v) -> list:
    """The numbers of a 3-vector as Python numbers (the callers unpack three)."""
    return v.tolist() if type(v) is np.ndarray else np.asarray(v, dtype=float).tolist()


def _mrp_subtract(b: tuple, r: tuple) -> tuple[float, float, float]:
    """mrp_subtract on 3-tuples of floats."""
    b0, b1, b2 = b
    r0, r1, r2 = r
    rr = r0 * r0 + r1 * r1 + r2 * r2
    bb, rb = b0 * b0 + b1 * b1 + b2 * b2, r0 * b0 + r1 * b1 + r2 * b2
    den = 1.0 + rr * bb + 2.0 * rb
    if abs(den) < 0.1:                    # the shadow set of sigma_BN
        b0, b1, b2 = -b0 / bb, -b1 / bb, -b2 / bb
        bb, rb = b0 * b0 + b1 * b1 + b2 * b2, r0 * b0 + r1 * b1 + r2 * b2
        den = 1.0 + rr * bb + 2.0 * rb
    p, q = 1.0 - rr, 1.0 - bb
    o0 = (p * b0 - q * r0 + 2.0 * (b1 * r2 - b2 * r1)) / den
    o1 = (p * b1 - q * r1 + 2.0 * (b2 * r0 - b0 * r2)) / den
    o2 = (p * b2 - q * r2 + 2.0 * (b0 * r1 - b1 * r0)) / den
    oo = o0 * o0 + o1 * o1 + o2 * o2
    if oo > 1.0:
        return -o0 / oo, -o1 / oo, -o2 / oo
    return o0, o1, o2


def mrp_subtract(sigma_BN: np.ndarray, sigma_RN: np.ndarray) -> np.ndarray:
    """sigma_BR from sigma_BN and sigma_RN, the short rotation (|sigma_BR| <= 1).
    Near a 360 deg relative rotation the closed form's denominator vanishes;
    the shadow set of sigma_BN describes the same attitude without that."""
    return np.array(_mrp_subtract(_floats3(sigma_BN), _floats3(sigma_RN)))


def torque_floats(sigma_BN, omega_BN_B, sigma_RN, K: float, P: float) -> tuple[float, float, float]:
    """L_B = -K sigma_BR - P omega_BR as three floats (``torque`` without the array)."""
    K, P = float(K), float(P)
    s0, s1, s2 = _mrp_subtract(_floats3(sigma_BN), _floats3(sigma_RN))
    w0, w1, w2 = _floats3(omega_BN_B)
    return -K * s0 - P * w0, -K * s1 - P * w1, -K * s2 - P * w2


def torque(sigma_BN, omega_BN_B, sigma_RN, K: float, P: float) -> np.ndarray:
    """L_B = -K sigma_BR - P omega_BR."""
    return np.array(torque_floats(sigma_BN, omega_BN_B, sigma_RN, K, P))
