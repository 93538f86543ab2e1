"""Random general models and states: the one generator of the derivation
checks and of the tests (tests/support adds the test-specific hinge inputs).

"General" means no structure a special case could hide behind: random unit
axes, centers of mass not orthogonal to the axes, full inertia tensors (a
cloud of point masses, so every tensor is physical), random proper DCMs, a
hub whose center of mass is off B, nonzero angles, rates and loads.
Everything is drawn from a numpy Generator, so a seed fixes it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .model import Body, Chain, Hinge, Hub, Model


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A proper orthonormal matrix (det +1)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def random_unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_inertia(rng: np.random.Generator, mass: float) -> np.ndarray:
    """Inertia about the centroid of a few random point masses of total `mass`:
    symmetric, positive definite, obeying the triangle inequality."""
    w = rng.uniform(0.2, 1.0, 5)
    w *= mass / w.sum()
    p = rng.uniform(-1.0, 1.0, (5, 3))
    p -= (w[:, None] * p).sum(0) / mass
    I = sum(wk * (pk @ pk * np.eye(3) - np.outer(pk, pk)) for wk, pk in zip(w, p))
    return 0.5 * (I + I.T)


def random_body(rng: np.random.Generator, where: str, massless: bool = False, *,
                mass=(0.5, 3.0), locked: bool = False, hinge=None) -> Body:
    """A body of mass drawn from ``mass`` (zero when ``massless``) with the
    inertia of a random point cloud, a CoM off its hinge in a general
    direction, a random unit axis and zero-angle DCM.  ``hinge(rng, body)``,
    when given, draws the hinge inputs from the drawn body (springs scaled to
    its inertia, say); else the hinge is at rest with no inputs."""
    m = 0.0 if massless else float(rng.uniform(*mass))
    body = Body(
        mass=m,
        I_Sc_S=np.zeros((3, 3)) if massless else random_inertia(rng, m),
        r_ScS_S=rng.uniform(-1.0, 1.0, 3),
        r_SP_P=rng.uniform(-1.5, 1.5, 3),
        s_hat_S=random_unit(rng),
        dcm_S0P=random_rotation(rng),
        hinge=Hinge(locked=locked),
        where=where,
    )
    if hinge is not None:
        body = replace(body, hinge=replace(hinge(rng, body), locked=locked))
    return body


def random_model(rng: np.random.Generator, chain_lengths=(3,), massless=(), *, locked=(),
                 hinge=None, hub_mass=(5.0, 20.0), body_mass=(0.5, 3.0), names=None) -> Model:
    """Hub plus chains; ``massless`` and ``locked`` list (chain index, body
    index) pairs of massless, inertialess bodies (intermediate axes of a
    multi-DOF joint) and of locked hinges; ``hinge`` as in ``random_body``;
    chains named ``names`` or chain0, chain1, ..."""
    m_hub = float(rng.uniform(*hub_mass))
    hub = Hub(m_hub, random_inertia(rng, m_hub), rng.uniform(-0.5, 0.5, 3))
    chains = []
    for c, n in enumerate(chain_lengths):
        name = names[c] if names else f"chain{c}"
        bodies = [random_body(rng, f"{name}.body[{i + 1}]", (c, i) in massless, mass=body_mass,
                              locked=(c, i) in locked, hinge=hinge) for i in range(n)]
        chains.append(Chain(name, bodies))
    return Model(hub, chains)


@dataclass(frozen=True)
class State:
    omega_BN_B: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    u: np.ndarray
    F_B: np.ndarray
    L_B: np.ndarray
    v_B: np.ndarray


def random_state(rng: np.random.Generator, model: Model | int) -> State:
    """A random state and inputs for ``model`` (or for n hinges)."""
    n = model if isinstance(model, int) else model.n_total
    return State(
        omega_BN_B=rng.uniform(-1.0, 1.0, 3),
        theta=rng.uniform(-np.pi, np.pi, n),
        theta_dot=rng.uniform(-1.0, 1.0, n),
        u=rng.uniform(-1.0, 1.0, n),
        F_B=rng.uniform(-5.0, 5.0, 3),
        L_B=rng.uniform(-5.0, 5.0, 3),
        v_B=rng.uniform(-1.0, 1.0, 3),
    )
