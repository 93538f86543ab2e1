"""The kernel's exact Jacobian (generated/kanechain_jacobian_body.h) against
eighth-order central differences of the kernel itself: seeded random general
models (random unit axes, CoM offsets off the axes, full inertias, a hub CoM
off B), several chains, locked hinges, massless intermediate bodies, random
non-equilibrium states, both solvers, N up to 64; and the benchmark chain at
N = 64.  The sympy.physics.mechanics linearization is the oracle of
tests/test_jacobian_sympy.py."""

from __future__ import annotations

import numpy as np
import pytest

from kanechain.derivation import samples
from kanechain.derivation.model import Hinge
from kanechain.generated._kernels import Kernel
from .support.differences import central_jacobian, rel
from .support.kernel_chain import chain_model, chain_state
from .support.kernels import SOLVERS, random_model, random_state
from .support.scenarios import fuse_locked

CASES = [
    ((1,), 0, ()),
    ((3,), 0, ()),
    ((4, 2, 5), 2, {(0, 1), (2, 3)}),
    ((2, 1, 3), 0, {(1, 0)}),
    ((12, 7), 3, {(0, 5), (1, 0)}),
    ((30, 30, 4), 4, {(0, 9), (1, 29)}),
    ((64,), 5, {(0, 17)}),
]


def accelerations_of(kernel, n):
    """x = (omega, theta, theta_dot, F_B, L_B, u) -> (rddot_BN_B, omegadot_BN_B, theta_ddot)"""
    def f(x):
        r = kernel.accelerations(x[:3].copy(), x[3:3 + n].copy(), x[3 + n:3 + 2 * n].copy(),
                                 u=x[9 + 2 * n:].copy(), F_B=x[3 + 2 * n:6 + 2 * n].copy(),
                                 L_B=x[6 + 2 * n:9 + 2 * n].copy())
        return np.concatenate(r)
    return f


def check(model, s, solver, tol=1e-8):
    n = model.n_total
    k = Kernel(model, solver)
    acc, J = k.jacobian(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
    x = np.concatenate([s["omega"], s["theta"], s["theta_dot"], s["F_B"], s["L_B"], s["u"]])
    f = accelerations_of(k, n)
    assert np.array_equal(acc, f(x)), "the Jacobian call's accelerations differ from the kernel's"
    Jn = central_jacobian(f, x)
    assert J.shape == (6 + n, 9 + 3 * n)
    err = rel(J, Jn)
    assert err <= tol, f"{solver}: Jacobian differs from central differences by {err:.3g}"
    # each column block on its own scale: a small block must not hide under a large one
    blocks = np.split(np.arange(9 + 3 * n), [3, 3 + n, 3 + 2 * n, 6 + 2 * n, 9 + 2 * n])
    for name, cols in zip(("omega", "theta", "theta_dot", "F_B", "L_B", "u"), blocks):
        if cols.size and np.abs(Jn[:, cols]).max() > 0:
            assert rel(J[:, cols], Jn[:, cols]) <= tol, f"{solver}: d a / d {name}"
    return J


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("lengths, massless_every, locked", CASES, ids=[str(c[0]) for c in CASES])
def test_jacobian_matches_central_differences(lengths, massless_every, locked, solver):
    rng = np.random.default_rng(1300 + sum(lengths))
    model = random_model(rng, lengths, massless_every=massless_every, locked=locked)
    s = random_state(rng, model.n_total)
    J = check(model, s, solver, tol=1e-8 if sum(lengths) <= 30 or solver == "recursive" else 1e-7)
    for c, ch in enumerate(model.chains):
        for i, b in enumerate(ch.bodies):
            if b.hinge.locked:
                assert not J[6 + model.offsets[c] + i].any(), "a locked hinge's row is not zero"


def test_benchmark_chain_64():
    s = chain_state(64)
    s = dict(omega=s["omega_BN_B"], theta=s["theta"], theta_dot=s["theta_dot"], u=s["u"], F_B=s["F_B"],
             L_B=s["L_B"])
    check(chain_model(64), s, "recursive")


def test_input_columns_are_the_inverse_mass_matrix():
    """d a / d (F_B, L_B, u) = M^-1 exactly: symmetric positive definite after the hub's rows
    are put in the same order as its columns, and independent of the rates."""
    rng = np.random.default_rng(77)
    model = random_model(rng, (3, 4), massless_every=2)
    s = random_state(rng, model.n_total)
    n = model.n_total
    k = Kernel(model)
    _, J = k.jacobian(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
    Minv = J[:, 3 + 2 * n:]
    assert rel(Minv, Minv.T) < 1e-13
    assert np.linalg.eigvalsh(0.5 * (Minv + Minv.T)).min() > 0
    _, J0 = k.jacobian(np.zeros(3), s["theta"], np.zeros(n))
    assert rel(J0[:, 3 + 2 * n:], Minv) < 1e-13


@pytest.mark.parametrize("solver", SOLVERS)
def test_locked_hinges_give_the_fused_models_jacobian(solver):
    """A locked hinge is a rigid joint: at a random non-equilibrium state the Jacobian of a model
    with locked hinges (several chains, a massless intermediate body, a locked first body) is, in
    the free rows and columns, the Jacobian of the same system with every locked body merged into
    its parent (tests/support/scenarios.fuse_locked, built independently of the kernel), to
    round-off; the locked rows and the locked motor torques' columns are zero."""
    rng = np.random.default_rng(1331)
    model = samples.random_model(rng, (3, 2, 2), massless={(0, 0)}, locked={(0, 1), (1, 0), (2, 1)},
                                 hinge=lambda rng, body: Hinge(theta=rng.uniform(-np.pi, np.pi)))
    fused = fuse_locked(model)
    n, m = model.n_total, fused.n_total
    locked = np.array([b.hinge.locked for ch in model.chains for b in ch.bodies])
    free = np.flatnonzero(~locked)
    assert m == free.size == n - 3
    s = random_state(rng, n)
    theta = np.array([b.hinge.theta for ch in model.chains for b in ch.bodies])
    theta[free] = s["theta"][free]
    theta_dot = np.where(locked, 0.0, s["theta_dot"])
    acc, J = Kernel(model, solver).jacobian(s["omega"], theta, theta_dot, s["u"], s["F_B"], s["L_B"])
    acc_f, J_f = Kernel(fused, solver).jacobian(s["omega"], theta[free], theta_dot[free], s["u"][free],
                                                s["F_B"], s["L_B"])
    rows = np.concatenate([np.arange(6), 6 + free])
    cols = np.concatenate([np.arange(3), 3 + free, 3 + n + free, 3 + 2 * n + np.arange(6), 9 + 2 * n + free])
    assert rel(acc[rows], acc_f) <= 1e-12
    blocks = np.split(np.arange(9 + 3 * m), [3, 3 + m, 3 + 2 * m, 6 + 2 * m, 9 + 2 * m])
    for name, cs in zip(("omega", "theta", "theta_dot", "F_B", "L_B", "u"), blocks):
        assert rel(J[np.ix_(rows, cols[cs])], J_f[:, cs]) <= 1e-12, f"{solver}: d a / d {name}"
    assert not J[6 + np.flatnonzero(locked)].any(), "a locked hinge's row is not zero"
    assert not J[:, 9 + 2 * n + np.flatnonzero(locked)].any(), "a locked hinge's motor torque acts"
