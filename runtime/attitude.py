"""Attitude conversions over many rows at once (numpy broadcasting over the
leading axes); the one-row forms are ``derivation.reference.mrp_to_dcm``."""

from __future__ import annotations

import numpy as np


def mrp_to_dcm_rows(sigma: np.ndarray) -> np.ndarray:
    """[BN] from sigma_BN, shape (..., 3) -> (..., 3, 3):
    I + (8 [s~]^2 - 4 (1 - s^2) [s~]) / (1 + s^2)^2."""
    s = np.asarray(sigma, float)
    s2 = np.einsum("...i,...i->...", s, s)[..., None, None]
    st = np.zeros(s.shape[:-1] + (3, 3))
    st[..., 0, 1], st[..., 0, 2], st[..., 1, 2] = -s[..., 2], s[..., 1], -s[..., 0]
    st[..., 1, 0], st[..., 2, 0], st[..., 2, 1] = s[..., 2], -s[..., 1], s[..., 0]
    return np.eye(3) + (8.0 * st @ st - 4.0 * (1.0 - s2) * st) / (1.0 + s2) ** 2


def dcm_to_mrp_rows(C: np.ndarray) -> np.ndarray:
    """sigma with |sigma| <= 1 from [BN], shape (..., 3, 3) -> (..., 3), through
    the quaternion (Sheppard's method: the largest of the four squared parts
    is taken as the pivot, so no division by a small number)."""
    C = np.asarray(C, float)
    tr = np.trace(C, axis1=-2, axis2=-1)
    d = np.stack([tr, C[..., 0, 0], C[..., 1, 1], C[..., 2, 2]], -1)
    q2 = np.stack([1.0 + tr, 1.0 + 2.0 * d[..., 1] - tr, 1.0 + 2.0 * d[..., 2] - tr,
                   1.0 + 2.0 * d[..., 3] - tr], -1) / 4.0
    pivot = np.argmax(q2, -1)
    # products 4 q_a q_b of the quaternion (beta_0 scalar; beta = axis sin(phi/2), [BN] convention)
    p01 = C[..., 1, 2] - C[..., 2, 1]
    p02 = C[..., 2, 0] - C[..., 0, 2]
    p03 = C[..., 0, 1] - C[..., 1, 0]
    p12 = C[..., 0, 1] + C[..., 1, 0]
    p13 = C[..., 2, 0] + C[..., 0, 2]
    p23 = C[..., 1, 2] + C[..., 2, 1]
    q = np.zeros(C.shape[:-2] + (4,))
    for k, row in enumerate(([None, p01, p02, p03], [p01, None, p12, p13],
                             [p02, p12, None, p23], [p03, p13, p23, None])):
        sel = pivot == k
        if not np.any(sel):
            continue
        qk = np.sqrt(q2[..., k][sel])
        for j in range(4):
            q[..., j][sel] = qk if j == k else row[j][sel] / (4.0 * qk)
    q = np.where(q[..., :1] < 0.0, -q, q)  # beta_0 >= 0: the MRP with |sigma| <= 1
    return q[..., 1:] / (1.0 + q[..., :1])
