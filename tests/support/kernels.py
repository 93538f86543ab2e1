"""Random general kernel models and states, and the error measure, shared by
the kernel tests (test_kernel_*.py).

Random general models (seeded): random unit axes, CoM offsets not orthogonal
to the axes, full inertia tensors in random orientation, random zero-angle
DCMs, a hub with an offset CoM, nonzero rates, hinge torques and external
loads; some intermediate bodies massless, some hinges locked on request.

Error measure: for each output array, max |kernel - reference| / max |reference|
(norm-wise, because individual components can be arbitrarily close to zero).
"""

from __future__ import annotations

import numpy as np

from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model

SOLVERS = ("recursive", "dense")


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def random_inertia(rng, scale=1.0) -> np.ndarray:
    # principal moments in [1, 2] always satisfy the triangle inequality
    R = random_rotation(rng)
    return scale * R @ np.diag(rng.uniform(1.0, 2.0, 3)) @ R.T


def random_unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_body(rng, where, massless=False, locked=False) -> Body:
    m = 0.0 if massless else rng.uniform(0.3, 3.0)
    return Body(
        mass=m,
        I_Sc_S=np.zeros((3, 3)) if massless else random_inertia(rng, 0.2 * m),
        r_ScS_S=rng.normal(scale=0.5, size=3),
        r_SP_P=rng.normal(scale=0.8, size=3),
        s_hat_S=random_unit(rng),
        dcm_S0P=random_rotation(rng),
        hinge=Hinge(locked=locked),
        where=where,
    )


def random_model(rng, lengths, massless_every=0, locked=()) -> Model:
    """Chains of the given lengths; every `massless_every`-th body (never a tip) massless;
    `locked` a set of (chain, body) indices."""
    hub = Hub(mass=rng.uniform(5.0, 20.0), I_Bc_B=random_inertia(rng, 5.0), r_BcB_B=rng.normal(scale=0.3, size=3))
    chains = []
    for c, n in enumerate(lengths):
        bodies = []
        for i in range(n):
            massless = massless_every > 0 and (i + 1) % massless_every == 0 and i < n - 1
            bodies.append(random_body(rng, f"c{c}.body[{i + 1}]", massless, (c, i) in locked))
        chains.append(Chain(f"c{c}", tuple(bodies)))
    return Model(hub, tuple(chains))


def random_state(rng, n):
    return dict(
        omega=rng.normal(scale=0.5, size=3),
        theta=rng.uniform(-np.pi, np.pi, n),
        theta_dot=rng.normal(scale=0.7, size=n),
        u=rng.normal(size=n),
        F_B=rng.normal(size=3),
        L_B=rng.normal(size=3),
    )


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
