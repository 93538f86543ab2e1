"""The random draws of a dispersion: plain functions of a NumPy Generator and
the parameters, each returning a new value for one scenario key.

Rotations follow the spec's DCM convention: ``prv_dcm(e, phi)`` is
``[S S0]`` for a rotation by phi about e, ``mrp_to_dcm(sigma_BN)`` is
``[BN]``.  A dispersed attitude is ``[B' N] = R [B N]`` with R a rotation
whose angle never exceeds ``max_angle``; dispersed principal axes turn the
same way.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from ..derivation.reference import mrp_to_dcm, prv_dcm


def uniform(rng: np.random.Generator, low, high, shape) -> np.ndarray:
    return rng.uniform(low, high, size=shape)


def normal(rng: np.random.Generator, mean, std, shape) -> np.ndarray:
    return mean + std * rng.standard_normal(shape)


_STANDARD = NormalDist()


def _phi(x: float) -> float:
    """The standard normal CDF by erfc, which keeps its digits in the lower tail."""
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def truncated_normal(rng: np.random.Generator, mean, std, low, high, shape) -> np.ndarray:
    """Normal(mean, std) conditioned on low <= x <= high, per component, by
    inverting the CDF: z = Phi^-1(Phi(a) + u (Phi(b) - Phi(a))).  Bounds
    wholly in the upper tail are mirrored into the lower one, where Phi
    keeps its digits.  A component with std = 0 is its mean.  (The standard
    library's NormalDist inverts Phi to full precision, so a campaign needs
    no SciPy.)"""
    mean, std, low, high = (np.broadcast_to(np.asarray(x, float), shape) for x in (mean, std, low, high))
    u = np.broadcast_to(rng.uniform(size=shape), shape)
    out = np.empty(shape)
    for i in np.ndindex(shape):
        if not std[i] > 0.0:
            out[i] = mean[i]
            continue
        a, b = (low[i] - mean[i]) / std[i], (high[i] - mean[i]) / std[i]
        flip = a > 0.0
        lo, hi = (-b, -a) if flip else (a, b)
        p = _phi(lo) + u[i] * (_phi(hi) - _phi(lo))
        z = min(max(_STANDARD.inv_cdf(min(max(p, 5e-324), 1.0 - 2.0 ** -53)), lo), hi)
        out[i] = mean[i] + std[i] * (-z if flip else z)
    return out


def lognormal(rng: np.random.Generator, median, sigma, shape) -> np.ndarray:
    """median * exp(sigma z): strictly positive for a positive median."""
    return median * np.exp(sigma * rng.standard_normal(shape))


def unit_vector(rng: np.random.Generator) -> np.ndarray:
    """Uniform on the unit sphere."""
    while True:
        v = rng.standard_normal(3)
        n = float(np.linalg.norm(v))
        if n > 1e-12:
            return v / n


def cone(rng: np.random.Generator, v: np.ndarray, max_angle: float) -> np.ndarray:
    """The direction of v turned uniformly (in solid angle) within the cone of
    half-angle max_angle about it; the length of v is kept."""
    norm = float(np.linalg.norm(v))
    u = v / norm
    # a unit normal to u: the axis least aligned with u, orthogonalized
    e1 = np.eye(3)[int(np.argmin(np.abs(u)))]
    e1 = e1 - (e1 @ u) * u
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    cos_t = 1.0 - rng.uniform() * (1.0 - math.cos(max_angle))
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    phi = 2.0 * math.pi * rng.uniform()
    return norm * (cos_t * u + sin_t * (math.cos(phi) * e1 + math.sin(phi) * e2))


def scaled_norm(rng: np.random.Generator, v: np.ndarray, mean: float, std: float) -> np.ndarray:
    """v with its length drawn from Normal(mean, std); the direction is kept."""
    return v / float(np.linalg.norm(v)) * (mean + std * rng.standard_normal())


def rotation_angle(rng: np.random.Generator, max_angle: float) -> float:
    """The angle of a rotation uniformly distributed (Haar measure) over the
    rotations of angle <= max_angle: density (1 - cos phi), so the CDF is
    (phi - sin phi) / (m - sin m), inverted by bisection (monotone)."""
    target = rng.uniform() * (max_angle - math.sin(max_angle))
    lo, hi = 0.0, max_angle
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mid - math.sin(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def small_rotation(rng: np.random.Generator, max_angle: float) -> np.ndarray:
    """A DCM drawn uniformly from the rotations of angle <= max_angle."""
    return prv_dcm(unit_vector(rng), rotation_angle(rng, max_angle))


def dcm_to_mrp(C: np.ndarray) -> np.ndarray:
    """sigma with mrp_to_dcm(sigma) = C, the short set (|sigma| <= 1): the
    Euler parameters by Shepperd's method (from the largest of their squares,
    so no division loses digits), then sigma = beta_1:3 / (1 + beta_0) with
    beta_0 >= 0."""
    C = np.asarray(C, float)
    tr = C[0, 0] + C[1, 1] + C[2, 2]
    sq = np.array([1.0 + tr, 1.0 + 2.0 * C[0, 0] - tr, 1.0 + 2.0 * C[1, 1] - tr,
                   1.0 + 2.0 * C[2, 2] - tr]) / 4.0
    k = int(np.argmax(sq))
    b = np.empty(4)
    b[k] = math.sqrt(sq[k])
    # the products beta_i beta_j of the DCM's off-diagonal sums and differences
    p = {(0, 1): (C[1, 2] - C[2, 1]) / 4.0, (0, 2): (C[2, 0] - C[0, 2]) / 4.0,
         (0, 3): (C[0, 1] - C[1, 0]) / 4.0, (1, 2): (C[0, 1] + C[1, 0]) / 4.0,
         (1, 3): (C[2, 0] + C[0, 2]) / 4.0, (2, 3): (C[1, 2] + C[2, 1]) / 4.0}
    for j in range(4):
        if j != k:
            b[j] = p[(min(j, k), max(j, k))] / b[k]
    if b[0] < 0.0:
        b = -b
    return b[1:] / (1.0 + b[0])


def attitude_mrp(rng: np.random.Generator, sigma: np.ndarray, max_angle: float) -> np.ndarray:
    return dcm_to_mrp(small_rotation(rng, max_angle) @ mrp_to_dcm(sigma))


def attitude_dcm(rng: np.random.Generator, C: np.ndarray, max_angle: float) -> np.ndarray:
    return small_rotation(rng, max_angle) @ C


def physical_moments(m: np.ndarray) -> bool:
    """Positive principal moments obeying the triangle inequality (each at most
    the sum of the other two) with a margin that survives round-off."""
    m = np.sort(m)
    return bool(m[0] > 0.0 and m[2] <= (m[0] + m[1]) * (1.0 - 1e-12))


INERTIA_TRIES = 10_000


def inertia(rng: np.random.Generator, I: np.ndarray, moment_std, max_angle: float) -> np.ndarray:
    """Principal moments scaled by (1 + moment_std z), redrawn until they are
    positive and obey the triangle inequality (so every draw is a rigid
    body's inertia), and the principal axes turned within max_angle.  The
    result is symmetric to the last bit.  Raises ValueError when no physical
    draw came in INERTIA_TRIES (a spread far too wide for the nominal)."""
    moments, axes = np.linalg.eigh(np.asarray(I, float))
    for _ in range(INERTIA_TRIES):
        drawn = moments * (1.0 + np.asarray(moment_std, float) * rng.standard_normal(3))
        if physical_moments(drawn):
            break
    else:
        raise ValueError(f"no physical principal moments in {INERTIA_TRIES} draws")
    R = small_rotation(rng, max_angle) if max_angle > 0.0 else np.eye(3)
    V = R @ axes
    J = V @ np.diag(drawn) @ V.T
    return 0.5 * (J + J.T)
