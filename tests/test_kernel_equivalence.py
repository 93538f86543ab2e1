"""The compiled kernel against the NumPy reference (derivation/reference.py).

Random general models (seeded): random unit axes, CoM offsets not orthogonal
to the axes, full inertia tensors in random orientation, random zero-angle
DCMs, a hub with an offset CoM, nonzero rates, hinge torques and external
loads.  Several chains share the hub; some intermediate bodies are massless.

Error measure: for each output array, max |kernel - reference| / max |reference|
(norm-wise, because individual components can be arbitrarily close to zero).
Tolerances from the issue: 1e-12 for N <= 16, 1e-10 up to N = 64, where
cond(M_theta) grows with N and both sides round differently.
"""

from __future__ import annotations

import numpy as np
import pytest

from kanechain.derivation import reference as ref
from kanechain.generated._kernels import Kernel

from .support.kernels import SOLVERS, assert_close, random_model, random_state, rel, tolerance

def compare(model, state, solver):
    """All kernel outputs against the reference; returns {output name: rel. difference}."""
    k = Kernel(model, solver=solver)
    rd, wd, thdd = k.accelerations(state["omega"], state["theta"], state["theta_dot"], state["u"],
                                   state["F_B"], state["L_B"])
    r = ref.accelerations(model, state["omega"], state["theta"], state["theta_dot"], state["u"],
                          state["F_B"], state["L_B"])
    err = {"rddot": rel(rd, r.rddot_BN_B), "omegadot": rel(wd, r.omegadot_BN_B), "theta_ddot": rel(thdd, r.theta_ddot)}
    hub = k.hub_system()
    for key, rv in (("A", r.hub.A), ("B", r.hub.B), ("C", r.hub.C), ("D", r.hub.D),
                    ("v_trans", r.hub.v_trans), ("v_rot", r.hub.v_rot)):
        err[f"hub.{key}"] = rel(hub[key], rv)
    for c, (kb, rb) in enumerate(zip(k.blocks(), r.blocks)):
        for key in ("M_theta", "A_star", "B_star", "C_star", "A_theta", "B_theta", "C_theta"):
            err[f"chain{c}.{key}"] = rel(kb[key], rb[key])
    return err


SINGLE_CHAIN_N = list(range(1, 17)) + [20, 24, 32, 48, 64]


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("n", SINGLE_CHAIN_N)
def test_single_chain_matches_reference(n, solver):
    rng = np.random.default_rng(1000 + n)
    model = random_model(rng, [n], massless_every=3 if n >= 3 else 0)
    state = random_state(rng, n)
    assert_close(compare(model, state, solver), tolerance(n), f"N={n} {solver}")


MULTI = [[1, 1], [3, 1, 5], [2, 7, 1, 4], [16, 16], [6, 0 + 9, 12, 3]]


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("lengths", MULTI, ids=lambda L: "-".join(map(str, L)))
def test_several_chains_match_reference(lengths, solver):
    rng = np.random.default_rng(sum(lengths) * 7 + len(lengths))
    model = random_model(rng, lengths, massless_every=2)
    state = random_state(rng, model.n_total)
    assert_close(compare(model, state, solver), tolerance(max(lengths)), f"{lengths} {solver}")


@pytest.mark.parametrize("n", [1, 4, 16, 64])
def test_dense_and_recursive_agree(n):
    rng = np.random.default_rng(77 + n)
    model = random_model(rng, [n, max(1, n // 4)], massless_every=4)
    s = random_state(rng, model.n_total)
    out = {}
    for solver in SOLVERS:
        k = Kernel(model, solver=solver)
        out[solver] = (k.accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"]),
                       k.blocks(), k.hub_system())
    (a1, b1, h1), (a2, b2, h2) = out["recursive"], out["dense"]
    err = {f"acc{j}": rel(x, y) for j, (x, y) in enumerate(zip(a1, a2))}
    for key in h1:
        err[f"hub.{key}"] = rel(h1[key], h2[key])
    for c, (x, y) in enumerate(zip(b1, b2)):
        for key in x:
            err[f"chain{c}.{key}"] = rel(x[key], y[key])
    assert_close(err, tolerance(n), f"dense vs recursive N={n}")


def test_zero_rates_and_loads_give_zero_accelerations():
    """At rest with no loads every acceleration vanishes (not merely small)."""
    rng = np.random.default_rng(5)
    model = random_model(rng, [4, 2], massless_every=2)
    n = model.n_total
    for solver in SOLVERS:
        rd, wd, thdd = Kernel(model, solver=solver).accelerations(
            np.zeros(3), rng.uniform(-3, 3, n), np.zeros(n), np.zeros(n), np.zeros(3), np.zeros(3))
        assert np.max(np.abs(np.concatenate([rd, wd, thdd]))) < 1e-15


def test_no_chains_is_a_rigid_body():
    rng = np.random.default_rng(6)
    model = random_model(rng, [])
    s = random_state(rng, 0)
    r = ref.accelerations(model, s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
    for solver in SOLVERS:
        rd, wd, thdd = Kernel(model, solver=solver).accelerations(
            s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
        assert rel(rd, r.rddot_BN_B) < 1e-14 and rel(wd, r.omegadot_BN_B) < 1e-14 and thdd.shape == (0,)
