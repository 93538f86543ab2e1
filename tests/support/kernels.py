"""Random general kernel models and states (``derivation.samples``, with
massless intermediate bodies and locked hinges on request), and the error
measure, shared by the kernel tests (test_kernel_*.py).

Error measure: for each output array, max |kernel - reference| / max |reference|
(norm-wise, because individual components can be arbitrarily close to zero).
"""

from __future__ import annotations

import numpy as np

from kanechain.derivation import samples
from kanechain.derivation.model import Model

SOLVERS = ("recursive", "dense")


def random_model(rng, lengths, massless_every=0, locked=()) -> Model:
    """``samples.random_model`` with every ``massless_every``-th body (never a
    tip) massless; ``locked`` a set of (chain, body) indices."""
    massless = {(c, i) for c, n in enumerate(lengths) for i in range(n - 1)
                if massless_every > 0 and (i + 1) % massless_every == 0}
    return samples.random_model(rng, lengths, massless=massless, locked=set(locked))


def random_state(rng, n) -> dict:
    """``samples.random_state`` as the keyword arguments of ``Kernel.accelerations``
    (``omega`` for ``omega_BN_B``)."""
    s = samples.random_state(rng, n)
    return dict(omega=s.omega_BN_B, theta=s.theta, theta_dot=s.theta_dot, u=s.u, F_B=s.F_B, L_B=s.L_B)


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if b.size == 0:
        return 0.0
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def tolerance(n_max_chain: int) -> float:
    return 1e-12 if n_max_chain <= 16 else 1e-10


def assert_close(err, tol, label):
    worst = max(err, key=err.get)
    assert err[worst] <= tol, f"{label}: {worst} differs by {err[worst]:.3g} > {tol:g}; all: {err}"
