"""Accuracy of the compiled kernels against the 40-digit Kane model (derivation/highprec.py).

The NumPy reference rounds in double precision like the kernels, so agreement
with it bounds the difference of two roundings; this measures each kernel's
own error against values that are exact to ~25 digits more than a double.

Error measure, per output block (rddot_BN_B, omegadot_BN_B, theta_ddot over
every chain): max |kernel - exact| / max |exact|.  Norm-wise, because single
components may be arbitrarily close to zero; per block, because the blocks
carry different units (m/s^2, rad/s^2) and sizes, and one max over the
stacked vector would let the largest block hide the error of the others.

Targets (issue 3): <= 1e-12 for both solvers at random general models with
N <= 16 per chain; on the 64-subpanel benchmark chain (angles zero or small,
where cond(M_theta) is ~2.5e7, or random within +-1 rad, cond 5.3e6) <= 1e-11
for the recursive (default) solve and <= 1e-9 for the dense Cholesky one.
Measured (issue 9): general models <= 7.1e-15 (recursive) and <= 3.2e-14
(dense); the 64-chain <= 2.4e-14 (recursive; 1.3e-14 to 5.4e-14 over six more
random-angle states), and 1.5e-11 straight, 2.5e-10
at random angles (dense): the dense solve's accuracy limit, from cond(M_theta)
and the cancellation in assembling the hub's 6x6 system (Eqs. 52-57) from
the rigid totals and the effector solutions; the Kernel and integrate say so.
The NumPy reference itself is off by up to 8.4e-11 there.

highprec itself is checked against the NumPy reference (an independent
formulation: BSM recursion, effector solves, Schur complement) so a wrong
high-precision model cannot pass unnoticed.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np
import pytest

from .support.kernel_chain import chain_model, chain_state
from kanechain.derivation import highprec, reference
from kanechain.derivation.samples import random_model, random_state
from kanechain.generated._kernels import Kernel

SOLVERS = ("recursive", "dense")
BLOCKS = ("rddot_BN_B", "omegadot_BN_B", "theta_ddot")

# chain lengths on one hub, and the (chain, body) pairs made massless
GENERAL = {
    "1": ((1,), ()),
    "2": ((2,), ()),
    "3": ((3,), ((0, 1),)),
    "5": ((5,), ()),
    "8": ((8,), ((0, 2), (0, 5))),
    "12": ((12,), ()),
    "16": ((16,), ((0, 7),)),
    "3-5": ((3, 5), ()),
    "16-4-1": ((16, 4, 1), ((1, 0),)),
    "2-7-1-6": ((2, 7, 1, 6), ((1, 3), (3, 0))),
}
STRAIGHT_N = 64
# (seed, max |theta|): straight, nearly so, and bent like the benchmark's random state
STRAIGHT = {"zero-angles": (0, 0.0), "small-angles": (1, 0.05), "random-angles": (2, 1.0)}

GENERAL_TOL = 1e-12
STRAIGHT_TOL = {"recursive": 1e-11, "dense": 1e-9}
VS_REFERENCE_TOL = 1e-13


def rel(a, exact) -> float:
    a, exact = np.asarray(a, float), np.asarray(exact, float)
    return float(np.max(np.abs(a - exact)) / np.max(np.abs(exact)))


def assert_general(model) -> None:
    """The structure a special case could hide behind is absent."""
    assert np.linalg.norm(model.hub.r_BcB_B) > 0.05
    for chain in model.chains:
        for b in chain.bodies:
            if b.mass == 0.0:
                continue
            off_diagonal = np.abs(b.I_Sc_S[~np.eye(3, dtype=bool)])
            assert off_diagonal.min() > 1e-4 * np.trace(b.I_Sc_S), b.where
            r = b.r_ScS_S
            assert abs(b.s_hat_S @ r) > 1e-3 * np.linalg.norm(r), f"{b.where}: CoM orthogonal to the axis"


def args(state) -> tuple:
    return tuple(np.ascontiguousarray(x, float) for x in state)


@lru_cache(maxsize=None)
def general_case(name):
    lengths, massless = GENERAL[name]
    rng = np.random.default_rng(4000 + list(GENERAL).index(name))
    model = random_model(rng, lengths, massless=massless)
    s = random_state(rng, model)
    state = args((s.omega_BN_B, s.theta, s.theta_dot, s.u, s.F_B, s.L_B))
    return model, state, highprec.accelerations(model, *state)


@lru_cache(maxsize=None)
def straight_case(name):
    """The benchmark chain (64 Table 7 subpanels, axes alternating x, y),
    straight or nearly so, with the benchmark's random rates and loads."""
    seed, amplitude = STRAIGHT[name]
    model = chain_model(STRAIGHT_N)
    s = chain_state(STRAIGHT_N, seed)
    theta = np.random.default_rng(seed).uniform(-amplitude, amplitude, STRAIGHT_N)
    state = args((s["omega_BN_B"], theta, s["theta_dot"], s["u"], s["F_B"], s["L_B"]))
    return model, state, highprec.accelerations(model, *state)


def kernel_errors(model, state, exact, solver) -> dict:
    out = Kernel(model, solver=solver).accelerations(*state)
    return {key: rel(val, getattr(exact, key)) for key, val in zip(BLOCKS, out)}


def assert_within(err, tol, label):
    worst = max(err, key=err.get)
    assert err[worst] <= tol, f"{label}: {worst} off by {err[worst]:.3g} > {tol:g}; all: {err}"


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("name", GENERAL)
def test_general_models_match_highprec(name, solver):
    model, state, exact = general_case(name)
    assert_general(model)
    assert_within(kernel_errors(model, state, exact, solver), GENERAL_TOL, f"{name} {solver}")


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("name", STRAIGHT)
def test_straight_64_chain_matches_highprec(name, solver):
    model, state, exact = straight_case(name)
    assert_within(kernel_errors(model, state, exact, solver), STRAIGHT_TOL[solver], f"{name} {solver}")


@pytest.mark.parametrize("name", ["1", "2", "3", "3-5", "2-7-1-6"])
def test_highprec_matches_reference(name):
    model, state, exact = general_case(name)
    r = reference.accelerations(model, *state)
    err = {key: rel(getattr(r, key), getattr(exact, key)) for key in BLOCKS}
    assert_within(err, VS_REFERENCE_TOL, f"highprec vs reference {name}")


@pytest.mark.parametrize("name", ["3", "2-7-1-6"])
def test_highprec_mass_matrix_is_the_effector_mass_matrix(name):
    """Kane's full mass matrix is symmetric, and its theta-theta block of each
    chain is the paper's M_theta (Eq. 48) as the reference computes it."""
    model, state, exact = general_case(name)
    M = np.array([[float(x) for x in row] for row in exact.mass_matrix])
    assert np.max(np.abs(M - M.T)) <= 1e-14 * np.max(np.abs(M))
    assert np.all(np.linalg.eigvalsh(M) > 0.0)
    theta, theta_dot, off = state[1], state[2], model.offsets
    for k, chain in enumerate(model.chains):
        sl = slice(off[k], off[k + 1])
        kin = reference.chain_kinematics(chain, theta[sl], theta_dot[sl], state[0])
        M_theta = reference.effector_mass_matrix(kin)
        block = M[6 + off[k]:6 + off[k + 1], 6 + off[k]:6 + off[k + 1]]
        assert rel(block, M_theta) <= 1e-14, f"chain {k}"
    # chains are coupled only through the hub
    if len(model.chains) > 1:
        assert np.all(M[6 + off[0]:6 + off[1], 6 + off[1]:] == 0.0)


def test_highprec_refuses_locked_hinges():
    rng = np.random.default_rng(9)
    model = random_model(rng, (2,))
    chain = model.chains[0]
    chain = replace(chain, bodies=(chain.bodies[0], chain.bodies[1].with_hinge(locked=True)))
    model = replace(model, chains=(chain,))
    with pytest.raises(ValueError, match="locked"):
        highprec.accelerations(model, np.zeros(3), np.zeros(2), np.zeros(2))
