"""Pinocchio's articulated-body algorithm against the NumPy reference.

Two independent formulations of the same dynamics (Featherstone's ABA on a
free-flyer tree, and the paper's backsubstitution recursion) must give the
same hub and hinge accelerations; this proves the mapping of
tests/support/pinocchio_model.py that the benchmark relies on, and the
reference once more.  Parameters are random and general (unit axes in any
direction, CoM offsets off the axes, full inertia tensors, hub CoM offset,
nonzero rates, torques and external loads), seeded.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from .support.pinocchio_model import aba_accelerations, pinocchio_inputs, to_pinocchio
from kanechain.derivation.model import Body, Chain, Hub, Model
from kanechain.derivation.reference import accelerations, prv_dcm

# Both sides are backward-stable double-precision solves of the same system;
# on these chains they agree to 1e-15..7e-14 (2e-13 at N = 32), so 1e-12
# holds with margin, while a mapping error shows at O(1) (last test).
REL_TOL = 1e-12


def unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def rotation(rng) -> np.ndarray:
    return prv_dcm(unit(rng), rng.uniform(-np.pi, np.pi))


def inertia(rng, mass: float) -> np.ndarray:
    """Inertia about the CoM of a random cloud of point masses: full, and
    physical (triangle inequality) by construction."""
    pts = rng.normal(scale=rng.uniform(0.2, 1.5), size=(6, 3))
    pts -= pts.mean(axis=0)
    w = mass / len(pts)
    return sum(w * (p @ p * np.eye(3) - np.outer(p, p)) for p in pts)


def random_body(rng, where: str, massless: bool = False) -> Body:
    mass = 0.0 if massless else rng.uniform(1.0, 50.0)
    return Body(
        mass=mass,
        I_Sc_S=np.zeros((3, 3)) if massless else inertia(rng, mass),
        r_ScS_S=rng.normal(size=3),
        r_SP_P=rng.normal(scale=2.0, size=3),
        s_hat_S=unit(rng),
        dcm_S0P=rotation(rng),
        where=where,
    )


def random_model(rng, lengths, massless=()) -> Model:
    """Chains of the given lengths; ``massless`` lists (chain, body) indices
    of massless, inertialess intermediate bodies (axes of multi-DOF joints)."""
    hub = Hub(mass=rng.uniform(200.0, 1500.0), I_Bc_B=inertia(rng, 800.0),
              r_BcB_B=rng.normal(scale=0.5, size=3))
    chains = []
    for c, n in enumerate(lengths):
        bodies = [random_body(rng, f"c{c}.body[{i + 1}]", (c, i) in massless) for i in range(n)]
        chains.append(Chain(f"c{c}", bodies))
    return Model(hub, chains)


def random_state(rng, n: int) -> dict:
    return dict(
        omega_BN_B=rng.normal(scale=0.3, size=3),
        theta=rng.uniform(-np.pi, np.pi, n),
        theta_dot=rng.normal(scale=0.5, size=n),
        u=rng.normal(scale=10.0, size=n),
        F_B=rng.normal(scale=50.0, size=3),
        L_B=rng.normal(scale=20.0, size=3),
    )


def rel_err(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def check_agreement(model: Model, rng, exact_axes: bool = True) -> list[float]:
    st = random_state(rng, model.n_total)
    ref = accelerations(model, **st)
    pm = to_pinocchio(model, exact_axes=exact_axes)
    # the hub's translational velocity, attitude and position are free in
    # Pinocchio's state and must not change the B-frame accelerations
    inputs = pinocchio_inputs(pm, st["omega_BN_B"], st["theta"], st["theta_dot"], st["u"],
                              st["F_B"], st["L_B"], v_BN_B=rng.normal(scale=5.0, size=3),
                              sigma_BN=0.5 * unit(rng), r_BN_N=rng.normal(scale=1e3, size=3))
    rddot, omegadot, thdd = aba_accelerations(pm, pm.createData(), inputs)
    errs = [rel_err(rddot, ref.rddot_BN_B), rel_err(omegadot, ref.omegadot_BN_B),
            rel_err(thdd, ref.theta_ddot)]
    assert max(errs) <= REL_TOL, (errs, model.offsets)
    return errs


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 16])
def test_one_chain(n):
    rng = np.random.default_rng(100 + n)
    for _ in range(3):
        check_agreement(random_model(rng, [n]), rng)


def test_several_chains_with_massless_intermediate_bodies():
    rng = np.random.default_rng(7)
    for _ in range(3):
        model = random_model(rng, [4, 1, 6], massless={(0, 0), (0, 2), (2, 1), (2, 2)})
        check_agreement(model, rng)


def test_coordinate_axes_use_exact_joints():
    """Axes that are exactly coordinate axes map to RX/RY/RZ (what the
    benchmark times); they must agree with RevoluteUnaligned and the reference."""
    rng = np.random.default_rng(11)
    hub = Hub(mass=1000.0, I_Bc_B=inertia(rng, 800.0), r_BcB_B=rng.normal(scale=0.5, size=3))
    axes = [np.eye(3)[k] for k in (0, 1, 2, 0, 1)]
    bodies = [Body(mass=rng.uniform(1, 30), I_Sc_S=inertia(rng, 10.0), r_ScS_S=rng.normal(size=3),
                   r_SP_P=rng.normal(size=3), s_hat_S=a, dcm_S0P=rotation(rng))
              for a in axes]
    model = Model(hub, [Chain("arm", bodies)])
    pm = to_pinocchio(model)
    assert [pm.joints[j].shortname() for j in range(2, pm.njoints)] == [
        "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRX", "JointModelRY"]
    seed = rng.integers(1 << 30)
    exact = check_agreement(model, np.random.default_rng(seed), exact_axes=True)
    general = check_agreement(model, np.random.default_rng(seed), exact_axes=False)
    assert np.allclose(exact, general, rtol=0, atol=REL_TOL)


def test_wrong_placement_is_detected():
    """The check has teeth: mapping [S0 P] instead of its transpose (a
    plausible slip) changes the accelerations at O(1)."""
    rng = np.random.default_rng(3)
    model = random_model(rng, [3])
    st = random_state(rng, model.n_total)
    ref = accelerations(model, **st)
    pm = to_pinocchio(model)
    for j, body in zip(range(2, pm.njoints), model.chains[0].bodies):
        pm.jointPlacements[j] = pin.SE3(np.array(body.dcm_S0P), np.array(body.r_SP_P))
    inputs = pinocchio_inputs(pm, st["omega_BN_B"], st["theta"], st["theta_dot"], st["u"],
                              st["F_B"], st["L_B"])
    _, _, thdd = aba_accelerations(pm, pm.createData(), inputs)
    assert rel_err(thdd, ref.theta_ddot) > 1e-3


# The generated kernel against Pinocchio: Pinocchio is fast, so this reaches
# N = 64 at general parameters, where the NumPy reference takes seconds.
# Bounds of issue 3: 1e-12 up to N = 16, 1e-10 beyond (M_theta's
# conditioning grows with N; the dense solve feels it, the recursive barely).
def kernel_bound(n: int) -> float:
    return 1e-12 if n <= 16 else 1e-10


@pytest.mark.parametrize("solver", ["recursive", "dense"])
@pytest.mark.parametrize("lengths", [[1], [7], [16], [2, 9, 5], [32], [64]])
def test_generated_kernel_matches_pinocchio(solver, lengths):
    from kanechain.generated._kernels import Kernel

    rng = np.random.default_rng(sum(lengths) + 17 * len(lengths))
    massless = {(c, i) for c, n in enumerate(lengths) for i in range(0, n - 1, 3)}
    model = random_model(rng, lengths, massless=massless)
    pm = to_pinocchio(model)
    data = pm.createData()
    kernel = Kernel(model, solver=solver)
    worst = 0.0
    for _ in range(3):
        st = random_state(rng, model.n_total)
        inputs = pinocchio_inputs(pm, st["omega_BN_B"], st["theta"], st["theta_dot"], st["u"],
                                  st["F_B"], st["L_B"], v_BN_B=rng.normal(scale=5.0, size=3),
                                  sigma_BN=0.5 * unit(rng))
        want = aba_accelerations(pm, data, inputs)
        got = kernel.accelerations(st["omega_BN_B"], st["theta"], st["theta_dot"], st["u"],
                                   st["F_B"], st["L_B"])
        worst = max(worst, *(rel_err(g, w) for g, w in zip(got, want)))
    assert worst <= kernel_bound(model.n_total), worst
