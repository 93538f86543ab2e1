"""The SymPy Kane equations (derivation/kane.py), evaluated numerically,
against the NumPy reference of the paper's recursion (derivation/reference.py)
at random general parameters; properties of Kane's mass matrix."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kanechain.derivation import kane
from kanechain.derivation import reference as ref
from kanechain.derivation.model import Body, Chain, Hub, Model, ModelError
from kanechain.derivation.samples import random_inertia, random_model, random_rotation, random_state

# Both sides are O(1) sums of O(1) products in double precision followed by
# a solve; the observed agreement is 1e-16..1e-14 relative, so 1e-11 is tight
# while leaving room for the conditioning of the random mass matrices.
TOL = 1e-11


def _compare(model: Model, s) -> float:
    rd, wd, thdd = kane.kane_accelerations(model, s.omega_BN_B, s.theta, s.theta_dot, s.u, s.F_B, s.L_B)
    r = ref.accelerations(model, s.omega_BN_B, s.theta, s.theta_dot, s.u, s.F_B, s.L_B)
    kane_x = np.concatenate([rd, wd, thdd])
    ref_x = np.concatenate([r.rddot_BN_B, r.omegadot_BN_B, r.theta_ddot])
    return float(np.max(np.abs(kane_x - ref_x)) / np.max(np.abs(kane_x)))


@pytest.mark.parametrize("n", [1, 2, 3, 4])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kane_matches_reference_single_chain(n, seed):
    rng = np.random.default_rng(1000 * n + seed)
    model = random_model(rng, (n,))
    assert _compare(model, random_state(rng, model)) < TOL


@pytest.mark.parametrize("lengths", [(2, 1), (1, 3)])
def test_kane_matches_reference_two_chains_on_one_hub(lengths):
    rng = np.random.default_rng(sum(lengths) * 7)
    for _ in range(3):
        model = random_model(rng, lengths)
        assert _compare(model, random_state(rng, model)) < TOL


def test_kane_matches_reference_massless_intermediate_bodies():
    """A three-axis joint (two massless, inertialess bodies) carrying a link,
    then a plain hinge: the paper's multi-DOF joint construction."""
    rng = np.random.default_rng(99)
    for _ in range(3):
        model = random_model(rng, (4,), massless={(0, 0), (0, 1)})
        assert model.chains[0].bodies[0].mass == 0.0
        assert not np.any(model.chains[0].bodies[1].I_Sc_S)
        assert _compare(model, random_state(rng, model)) < TOL


def test_kane_accelerations_respond_to_every_input():
    """Guards against a comparison that cannot fail: each input changes the
    accelerations, and the reference follows."""
    rng = np.random.default_rng(5)
    model = random_model(rng, (2,))
    s = random_state(rng, model)
    base = np.concatenate(kane.kane_accelerations(model, s.omega_BN_B, s.theta, s.theta_dot, s.u, s.F_B, s.L_B))
    for name in ("omega_BN_B", "theta", "theta_dot", "u", "F_B", "L_B"):
        args = dict(omega_BN_B=s.omega_BN_B, theta=s.theta, theta_dot=s.theta_dot, u=s.u, F_B=s.F_B, L_B=s.L_B)
        args[name] = np.asarray(args[name]) + 0.1
        moved = np.concatenate(kane.kane_accelerations(model, **args))
        assert np.max(np.abs(moved - base)) > 1e-6, name


@pytest.mark.parametrize("lengths", [(1,), (3,), (2, 1)])
def test_kane_mass_matrix_symmetric_positive_definite(lengths):
    nk = kane.numeric(lengths)
    rng = np.random.default_rng(len(lengths) * 10 + sum(lengths))
    for _ in range(5):
        model = random_model(rng, lengths)
        s = random_state(rng, model)
        MM, _ = nk.system(model, s.omega_BN_B, s.theta, s.theta_dot)
        scale = np.max(np.abs(MM))
        assert np.max(np.abs(MM - MM.T)) < 1e-14 * scale
        assert np.linalg.eigvalsh(MM)[0] > 1e-9 * scale


def test_kane_mass_matrix_symmetric_exactly():
    """MM is formed from the accelerations' derivatives with respect to u',
    not from the partial velocities twice, so its symmetry is a property of
    the derivation: proven here as a polynomial identity for N = 2."""
    from kanechain.derivation.polys import PolyContext
    km = kane.build((2,), "instant")
    ctx = PolyContext(list(km.mass_matrix), km.parameter_symbols())
    MM = ctx.array(km.mass_matrix)
    assert all(not d for d in np.ravel(MM - MM.T))
    assert any(MM[i, j] for i in range(8) for j in range(8) if i != j)


# ---------------------------------------------------------------------------
# hypothesis: parameters drawn value by value

unit = st.floats(-1.0, 1.0, allow_nan=False)
vec3 = st.tuples(unit, unit, unit)


@st.composite
def bodies(draw, where):
    axis = np.array(draw(vec3))
    if np.linalg.norm(axis) < 0.2:
        axis = np.array([0.3, -0.5, 0.8])
    mass = draw(st.floats(0.1, 10.0))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    return Body(mass=mass, I_Sc_S=random_inertia(rng, mass), r_ScS_S=2 * np.array(draw(vec3)),
                r_SP_P=2 * np.array(draw(vec3)), s_hat_S=axis / np.linalg.norm(axis),
                dcm_S0P=random_rotation(rng), where=where)


@st.composite
def models(draw):
    n = draw(st.integers(1, 3))
    hub_mass = draw(st.floats(1.0, 50.0))
    hub = Hub(hub_mass, random_inertia(np.random.default_rng(draw(st.integers(0, 1000))), hub_mass),
              np.array(draw(vec3)))
    body_list = [draw(bodies(f"arm.body[{i + 1}]")) for i in range(n)]
    try:
        return Model(hub, [Chain("arm", body_list)])
    except ModelError:
        # a drawn axis that passes through all outboard mass with no inertia
        # about it is legitimately rejected; hypothesis draws again
        from hypothesis import reject
        reject()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model=models(), state_seed=st.integers(0, 2**31 - 1))
def test_kane_matches_reference_hypothesis(model, state_seed):
    s = random_state(np.random.default_rng(state_seed), model)
    assert _compare(model, s) < TOL
