"""High-order central differences: the numerical oracle of the exact Jacobians.

The eighth-order stencil's truncation error is O(h^8) and its round-off
O(eps / h), so at h ~ 1e-3 (in the units of a well-scaled state) both are far
below the 1e-8 relative agreement the Jacobian tests ask for.
"""

from __future__ import annotations

import numpy as np

# weights of f(x + k h) - f(x - k h), k = 1..4, for f'(x) h
_WEIGHTS = (4.0 / 5.0, -1.0 / 5.0, 4.0 / 105.0, -1.0 / 280.0)


def central_jacobian(f, x, h=1e-3, columns=None):
    """d f / d x at x, column by column (all, or the indices in ``columns``; others zero); ``h``
    a step or one step per component."""
    x = np.asarray(x, float)
    f0 = np.asarray(f(x), float)
    steps = np.broadcast_to(np.asarray(h, float), x.shape)
    J = np.zeros((f0.size, x.size))
    for j in range(x.size) if columns is None else columns:
        h = steps[j]
        for k, w in enumerate(_WEIGHTS, 1):
            e = np.zeros_like(x)
            e[j] = k * h
            J[:, j] += w * (np.asarray(f(x + e), float) - np.asarray(f(x - e), float)) / h
    return J


def rel(a, b) -> float:
    """max |a - b| / max |b|: norm-wise, since single entries may be arbitrarily near zero."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
