"""Components are setup layers only: each must build exactly the chain a user
would write by hand as a general spinning-body effector, from Python and from
a scenario file, and report bad input under its own table and key.

Instantaneous closed forms (no integration) are checked here against the
NumPy reference of the recursion; trajectory-level checks are in
``test_components_runs.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kanechain import components as comp
from kanechain.scenario import loader
from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model, ModelError
from kanechain.derivation.reference import accelerations, chain_kinematics, energy_momentum, tilde
from kanechain.derivation.samples import random_inertia, random_rotation, random_unit

BODY_PHYSICS = [f.name for f in dataclasses.fields(Body) if f.name not in ("where", "label")]


def assert_same_chain(built: Chain, hand: Chain) -> None:
    """Identical physics, field by field and bit for bit (``where`` and
    ``label`` excepted: they only name the table and the DOF for messages)."""
    assert built.name == hand.name
    assert built.n == hand.n
    for i, (a, b) in enumerate(zip(built.bodies, hand.bodies)):
        for key in BODY_PHYSICS:
            va, vb = getattr(a, key), getattr(b, key)
            assert np.array_equal(np.asarray(va), np.asarray(vb)), (i, key, va, vb)


def from_toml(text: str) -> Model:
    import tomllib
    head = """
[simulation]
duration = 1.0
dt = 0.1
[hub]
mass = 100.0
I_Bc_B = [[10.0, 0.0, 0.0], [0.0, 11.0, 0.0], [0.0, 0.0, 12.0]]
"""
    return loader.from_dict(tomllib.loads(head + text))


# ---------------------------------------------------------------------------
# The paper's two models, written by hand body by body from Tables 5 and 7
# ---------------------------------------------------------------------------

ARM_LINK_I = [[38.625, 0.0, 0.0], [0.0, 0.375, 0.0], [0.0, 0.0, 38.625]]


def paper_arm_by_hand() -> Chain:
    zero = np.zeros((3, 3))
    common = Hinge(k=500.0, c=100.0)
    return Chain("arm", (
        Body(0.0, zero, [0, 0, 0], [0, 1.5, 2.7], [1, 0, 0], hinge=common),
        Body(50.0, ARM_LINK_I, [0, 1.5, 0], [0, 0, 0], [0, 0, 1], hinge=common),
        Body(0.0, zero, [0, 0, 0], [0, 3.0, 0], [1, 0, 0], hinge=common),
        Body(50.0, ARM_LINK_I, [0, 1.5, 0], [0, 0, 0], [0, 0, 1], hinge=common),
    ))


def paper_arm_component() -> Chain:
    axes = lambda: [comp.Axis(s_hat_S=[1, 0, 0], k=500.0, c=100.0),
                    comp.Axis(s_hat_S=[0, 0, 1], k=500.0, c=100.0)]
    return comp.robotic_arm("arm", links=[
        comp.Link(mass=50.0, I_Sc_S=ARM_LINK_I, r_ScS_S=[0, 1.5, 0], r_SP_P=[0, 1.5, 2.7], axes=axes()),
        comp.Link(mass=50.0, I_Sc_S=ARM_LINK_I, r_ScS_S=[0, 1.5, 0], r_SP_P=[0, 3.0, 0], axes=axes()),
    ])


def paper_panel_by_hand(n: int = 5) -> Chain:
    """Table 7 for n = 5: subpanels of 20 kg, inertia diag(21.75, 15.15, 36.6)."""
    assert n == 5
    I_sub = np.diag([21.75, 15.15, 36.6])
    bodies = []
    for i in range(5):
        root = [0, 1.5, 2.85] if i == 0 else [0, 3.6, 0]
        bodies.append(Body(0.0, np.zeros((3, 3)), [0, 0, 0], root, [1, 0, 0], hinge=Hinge(k=400.0, c=80.0)))
        bodies.append(Body(20.0, I_sub, [0, 1.8, 0], [0, 0, 0], [0, 1, 0], hinge=Hinge(k=20.0, c=10.0)))
    return Chain("panel", bodies)


PAPER_PANEL = dict(length=18.0, width=3.0, thickness=0.3, mass=100.0, n_subpanels=5,
                   r_HB_B=[0.0, 1.5, 2.85], k_bending=400.0, c_bending=80.0,
                   k_torsion=20.0, c_torsion=10.0)


def test_robotic_arm_is_the_papers_table_5_chain():
    assert_same_chain(paper_arm_component(), paper_arm_by_hand())


def test_flexible_panel_reproduces_table_7_exactly_from_size_and_mass():
    chain = comp.flexible_panel("panel", **PAPER_PANEL)
    assert_same_chain(chain, paper_panel_by_hand())
    # the inertia is computed, not typed in: exact to the last bit
    assert chain.bodies[1].I_Sc_S.tolist() == [[21.75, 0, 0], [0, 15.15, 0], [0, 0, 36.6]]


def test_scenario_files_build_the_papers_chains():
    arm = loader.load("scenarios/robotic_arm.toml")
    assert_same_chain(arm.model.chains[0], paper_arm_by_hand())
    panel = loader.load("scenarios/flexible_panel.toml")
    assert_same_chain(panel.model.chains[0], paper_panel_by_hand())
    assert panel.controller.gains(panel.model) == pytest.approx((36.124444444, 731.52), rel=1e-9)


def test_arm_scenario_profiles_are_table_6():
    s = loader.load("scenarios/robotic_arm.toml")
    finals = [s.profiles[f"arm.body[{i}]"].theta_final for i in range(1, 5)]
    assert np.allclose(np.degrees(finals), [-30.0, 45.0, 90.0, -20.0], rtol=0, atol=1e-12)
    acc = [s.profiles[f"arm.body[{i}]"].a for i in range(1, 5)]
    assert np.allclose(np.degrees(acc), [0.01, 0.01, 0.02, 0.02], rtol=1e-14, atol=0)
    assert all(s.profiles[f"arm.body[{i}]"].T_s == 10.0 for i in range(1, 5))


# ---------------------------------------------------------------------------
# Flexible panel: any number of subpanels
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 7, 16])
def test_flexible_panel_lumps_to_the_whole_plate(n):
    """Undeflected, the subpanels together are the homogeneous plate: total
    mass, CoM at the plate's middle and, about that CoM, the inertia of the
    whole plate (parallel-axis theorem over the strips)."""
    rng = np.random.default_rng(n)
    L, W, T, m = rng.uniform(5, 20), rng.uniform(1, 4), rng.uniform(0.05, 0.5), rng.uniform(10, 200)
    dcm = random_rotation(rng)
    r0 = rng.normal(size=3)
    chain = comp.flexible_panel("p", length=L, width=W, thickness=T, mass=m, n_subpanels=n,
                                r_HB_B=r0, dcm_HB=dcm, k_bending=1.0, k_torsion=1.0)
    assert chain.n == 2 * n
    model = Model(Hub(1.0, np.eye(3)), [chain])
    em = energy_momentum(model, np.zeros(3), np.zeros(2 * n), np.zeros(2 * n))
    assert em.m_sc == pytest.approx(1.0 + m, rel=1e-14)
    # CoM of the plate: r0 + [H B]^T [0, L/2, 0]
    plate_com = r0 + dcm.T @ np.array([0.0, L / 2, 0.0])
    assert np.allclose((1.0 + m) * em.c_B, m * plate_com, rtol=0, atol=1e-12 * m * (1 + L))
    # inertia of the panel about its CoM in H components, via a unit-rate probe
    I_plate_H = comp.box_inertia(m, (W, L, T))
    I_panel_B = np.zeros((3, 3))
    kin = chain_kinematics(chain, np.zeros(2 * n), np.zeros(2 * n), np.zeros(3))
    for i in range(2 * n):
        d = kin.r_Sc[i] - plate_com
        I_panel_B += kin.I[i] - kin.m[i] * tilde(d) @ tilde(d)
    assert np.allclose(dcm @ I_panel_B @ dcm.T, I_plate_H, rtol=0, atol=1e-12 * np.max(I_plate_H))


def test_flexible_panel_dof_order_and_initial_angles():
    chain = comp.flexible_panel("p", **{**PAPER_PANEL, "theta_bending": [0.1, 0.2, 0.3, 0.4, 0.5],
                                        "theta_dot_torsion": -0.01})
    assert [b.s_hat_S.tolist() for b in chain.bodies[:2]] == [[1, 0, 0], [0, 1, 0]]
    assert [b.hinge.theta for b in chain.bodies[0::2]] == [0.1, 0.2, 0.3, 0.4, 0.5]
    assert [b.hinge.theta_dot for b in chain.bodies[1::2]] == [-0.01] * 5
    assert all(b.mass == 0.0 for b in chain.bodies[0::2])


# ---------------------------------------------------------------------------
# Reaction wheel, panels, VSCMG, arm: the same chains written by hand
# ---------------------------------------------------------------------------


def test_reaction_wheel_is_one_body_in_its_wheel_frame():
    """Spin axis B's z, imbalance direction B's x: W = (z, x, y) by hand."""
    wheel = comp.Wheel(mass=5.0, J_s=0.2, J_t=0.11, com_offset=1e-4, product_of_inertia=2e-5,
                       theta_dot=300.0, u_motor=0.01, c=1e-5)
    built = comp.reaction_wheel("rw", wheel=wheel, spin_axis_B=[0, 0, 1], r_WB_B=[0.5, -0.2, 0.1],
                                transverse_axis_B=[1, 0, 0])
    hand = Chain("rw", (Body(5.0, [[0.2, 0, 2e-5], [0, 0.11, 0], [2e-5, 0, 0.11]], [0, 1e-4, 0],
                             [0.5, -0.2, 0.1], [1, 0, 0], dcm_S0P=[[0, 0, 1], [1, 0, 0], [0, 1, 0]],
                             hinge=Hinge(theta_dot=300.0, u_motor=0.01, c=1e-5)),))
    assert_same_chain(built, hand)


def test_reaction_wheel_frame_for_any_axis():
    rng = np.random.default_rng(7)
    for _ in range(20):
        g = random_unit(rng)
        hint = rng.normal(size=3)
        chain = comp.reaction_wheel("rw", wheel=comp.Wheel(mass=1.0, J_s=1.0, J_t=0.6, com_offset=0.01),
                                    spin_axis_B=g, transverse_axis_B=hint)
        C = chain.bodies[0].dcm_S0P
        assert np.allclose(C @ C.T, np.eye(3), atol=1e-14) and np.linalg.det(C) > 0
        assert np.allclose(C.T @ [1, 0, 0], g, atol=1e-14)          # spin axis in B
        w2 = hint - (hint @ g) * g
        assert np.allclose(C.T @ [0, 1, 0], w2 / np.linalg.norm(w2), atol=1e-14)  # imbalance direction
        # without a hint the frame is still proper
        C = comp.reaction_wheel("rw", wheel=comp.Wheel(mass=1.0, J_s=1.0, J_t=0.6),
                                spin_axis_B=g).bodies[0].dcm_S0P
        assert np.allclose(C @ C.T, np.eye(3), atol=1e-14) and np.linalg.det(C) > 0
        assert np.allclose(C.T @ [1, 0, 0], g, atol=1e-14)


def test_hinged_panel_by_hand():
    rng = np.random.default_rng(3)
    I, dcm, r = random_inertia(rng, 1.0), random_rotation(rng), rng.normal(size=3)
    panel = comp.Panel(mass=30.0, I_Sc_S=I, d=1.2, k=50.0, c=2.0, theta=0.1, theta_ref=0.05)
    built = comp.hinged_panel("sa", panel=panel, r_HB_B=r, dcm_HB=dcm)
    hand = Chain("sa", (Body(30.0, I, [-1.2, 0, 0], r, [0, 1, 0], dcm_S0P=dcm,
                             hinge=Hinge(k=50.0, c=2.0, theta=0.1, theta_ref=0.05)),))
    assert_same_chain(built, hand)


def test_dual_hinged_panel_by_hand():
    rng = np.random.default_rng(4)
    I1, I2, dcm, r = random_inertia(rng, 1.0), random_inertia(rng, 1.0), random_rotation(rng), rng.normal(size=3)
    p1 = comp.Panel(mass=30.0, I_Sc_S=I1, d=1.0, k=50.0, c=2.0)
    p2 = comp.Panel(mass=20.0, I_Sc_S=I2, d=0.8, k=40.0, c=1.0, theta_dot=0.01)
    built = comp.dual_hinged_panel("sa", panels=[p1, p2], l1=2.0, r_H1B_B=r, dcm_H1B=dcm)
    hand = Chain("sa", (
        Body(30.0, I1, [-1.0, 0, 0], r, [0, 1, 0], dcm_S0P=dcm, hinge=Hinge(k=50.0, c=2.0)),
        Body(20.0, I2, [-0.8, 0, 0], [-2.0, 0, 0], [0, 1, 0], hinge=Hinge(k=40.0, c=1.0, theta_dot=0.01)),
    ))
    assert_same_chain(built, hand)


def test_vscmg_is_gimbal_then_wheel():
    """Gimbal axis B's z, spin axis B's x: G = (x, z cross x = y, z) by hand."""
    I_G = np.diag([0.1, 0.12, 0.15])
    built = comp.vscmg(
        "cmg", r_GB_B=[0.3, 0.4, -0.5], gimbal_axis_B=[0, 0, 1], spin_axis_B=[1, 0, 0],
        gimbal=comp.Gimbal(mass=2.0, I_Sc_S=I_G, r_ScS_S=[0, 0, 0.05], theta=0.2, theta_dot=0.1,
                           u_motor=0.3),
        wheel=comp.Wheel(mass=4.0, J_s=0.08, J_t=0.05, com_offset=1e-5, theta_dot=600.0,
                         u_motor=-0.01),
        r_WG_G=[0, 0, 0.1])
    hand = Chain("cmg", (
        Body(2.0, I_G, [0, 0, 0.05], [0.3, 0.4, -0.5], [0, 0, 1], dcm_S0P=np.eye(3),
             hinge=Hinge(theta=0.2, theta_dot=0.1, u_motor=0.3)),
        Body(4.0, np.diag([0.08, 0.05, 0.05]), [0, 1e-5, 0], [0, 0, 0.1], [1, 0, 0],
             hinge=Hinge(theta_dot=600.0, u_motor=-0.01)),
    ))
    assert_same_chain(built, hand)


def test_vscmg_frame_for_any_axes():
    rng = np.random.default_rng(11)
    g_g = random_unit(rng)
    g_s = np.cross(g_g, random_unit(rng))
    g_s /= np.linalg.norm(g_s)
    chain = comp.vscmg("cmg", r_GB_B=[0, 0, 0], gimbal_axis_B=g_g, spin_axis_B=g_s,
                       gimbal=comp.Gimbal(), wheel=comp.Wheel(mass=1.0, J_s=0.1, J_t=0.06))
    C = chain.bodies[0].dcm_S0P
    assert np.allclose(C @ C.T, np.eye(3), atol=1e-14) and np.linalg.det(C) > 0
    assert np.allclose(C.T @ chain.bodies[0].s_hat_S, g_g, atol=1e-14)
    assert np.allclose(C.T @ chain.bodies[1].s_hat_S, g_s, atol=1e-14)


def test_robotic_arm_joints_of_one_to_three_axes():
    rng = np.random.default_rng(5)
    links, hand = [], []
    for nax in (1, 2, 3):
        I, r_c, r_j, dcm = random_inertia(rng, 1.0), rng.normal(size=3), rng.normal(size=3), random_rotation(rng)
        axes = [random_unit(rng) for _ in range(nax)]
        ks = rng.uniform(1, 10, nax)
        links.append(comp.Link(mass=7.0, I_Sc_S=I, r_ScS_S=r_c, r_SP_P=r_j, dcm_S0P=dcm,
                               axes=[comp.Axis(s_hat_S=a, k=k, theta=0.1 * j)
                                     for j, (a, k) in enumerate(zip(axes, ks))]))
        for j, (a, k) in enumerate(zip(axes, ks)):
            first, last = j == 0, j == nax - 1
            hand.append(Body(7.0 if last else 0.0, I if last else np.zeros((3, 3)),
                             r_c if last else np.zeros(3), r_j if first else np.zeros(3), a,
                             dcm_S0P=dcm if first else np.eye(3), hinge=Hinge(k=k, theta=0.1 * j)))
    assert_same_chain(comp.robotic_arm("arm", links=links), Chain("arm", hand))


# ---------------------------------------------------------------------------
# Scenario-file layer: same chains as the Python API, profiles, bad input
# ---------------------------------------------------------------------------

WHEEL_TOML = """
[[effector]]
type = "reaction_wheel"
name = "rw1"
spin_axis_B = [0.0, 0.0, 1.0]
transverse_axis_B = [1.0, 0.0, 0.0]
r_WB_B = [0.5, -0.2, 0.1]
mass = 5.0
J_s = 0.2
J_t = 0.11
com_offset = 1e-4
product_of_inertia = 2e-5
theta_dot = 300.0
u_motor = 0.01
c = 1e-5
"""

DUAL_TOML = """
[[effector]]
type = "dual_hinged_panel"
name = "sa"
r_H1B_B = [0.5, 1.0, 0.0]
dcm_H1B = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
l1 = 2.0
[[effector.panel]]
mass = 30.0
I_Sc_S = [[10.0, 0.0, 0.0], [0.0, 12.0, 0.0], [0.0, 0.0, 20.0]]
d = 1.0
k = 50.0
c = 2.0
[effector.panel.profile]
type = "bang_bang"
theta_final = 0.5
a = 0.01
[[effector.panel]]
mass = 20.0
I_Sc_S = [[8.0, 0.0, 0.0], [0.0, 9.0, 0.0], [0.0, 0.0, 15.0]]
d = 0.8
k = 40.0
c = 1.0
theta_dot = 0.01
"""

VSCMG_TOML = """
[[effector]]
type = "vscmg"
name = "cmg"
r_GB_B = [0.3, 0.4, -0.5]
gimbal_axis_B = [0.0, 0.0, 1.0]
spin_axis_B = [1.0, 0.0, 0.0]
[effector.gimbal]
mass = 2.0
I_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.12, 0.0], [0.0, 0.0, 0.15]]
r_ScS_S = [0.0, 0.0, 0.05]
theta = 0.2
theta_dot = 0.1
u_motor = 0.3
[effector.wheel]
mass = 4.0
J_s = 0.08
J_t = 0.05
com_offset = 1e-5
r_WG_G = [0.0, 0.0, 0.1]
theta_dot = 600.0
u_motor = -0.01
"""

HINGED_TOML = """
[[effector]]
type = "hinged_panel"
name = "sa"
r_HB_B = [0.0, 1.0, 0.5]
mass = 30.0
I_Sc_S = [[10.0, 0.0, 0.0], [0.0, 12.0, 0.0], [0.0, 0.0, 20.0]]
d = 1.2
k = 50.0
c = 2.0
theta = 0.1
theta_ref = 0.05
"""


def test_file_reaction_wheel_equals_python():
    model = from_toml(WHEEL_TOML)
    py = comp.reaction_wheel("rw1", wheel=comp.Wheel(
        mass=5.0, J_s=0.2, J_t=0.11, com_offset=1e-4, product_of_inertia=2e-5, theta_dot=300.0,
        u_motor=0.01, c=1e-5), spin_axis_B=[0, 0, 1], r_WB_B=[0.5, -0.2, 0.1], transverse_axis_B=[1, 0, 0])
    assert_same_chain(model.model.chains[0], py)


def test_file_hinged_panel_equals_python():
    model = from_toml(HINGED_TOML)
    py = comp.hinged_panel("sa", panel=comp.Panel(mass=30.0, I_Sc_S=np.diag([10.0, 12.0, 20.0]), d=1.2,
                                                  k=50.0, c=2.0, theta=0.1, theta_ref=0.05),
                           r_HB_B=[0, 1.0, 0.5])
    assert_same_chain(model.model.chains[0], py)


def test_file_dual_hinged_panel_equals_python_with_its_profile():
    s = from_toml(DUAL_TOML)
    py = comp.dual_hinged_panel("sa", panels=[
        comp.Panel(mass=30.0, I_Sc_S=np.diag([10.0, 12.0, 20.0]), d=1.0, k=50.0, c=2.0),
        comp.Panel(mass=20.0, I_Sc_S=np.diag([8.0, 9.0, 15.0]), d=0.8, k=40.0, c=1.0, theta_dot=0.01)],
        l1=2.0, r_H1B_B=[0.5, 1.0, 0.0], dcm_H1B=[[0, 1, 0], [-1, 0, 0], [0, 0, 1]])
    assert_same_chain(s.model.chains[0], py)
    assert list(s.profiles) == ["sa.body[1]"]
    assert s.profiles["sa.body[1]"].theta_final == 0.5


def test_file_vscmg_equals_python():
    s = from_toml(VSCMG_TOML)
    py = comp.vscmg("cmg", r_GB_B=[0.3, 0.4, -0.5], gimbal_axis_B=[0, 0, 1], spin_axis_B=[1, 0, 0],
                    gimbal=comp.Gimbal(mass=2.0, I_Sc_S=np.diag([0.1, 0.12, 0.15]), r_ScS_S=[0, 0, 0.05],
                                       theta=0.2, theta_dot=0.1, u_motor=0.3),
                    wheel=comp.Wheel(mass=4.0, J_s=0.08, J_t=0.05, com_offset=1e-5, theta_dot=600.0,
                                     u_motor=-0.01), r_WG_G=[0, 0, 0.1])
    assert_same_chain(s.model.chains[0], py)


def test_file_flexible_panel_equals_python_and_takes_lists():
    s = from_toml("""
[[effector]]
type = "flexible_panel"
name = "panel"
length = 18.0
width = 3.0
thickness = 0.3
mass = 100.0
n_subpanels = 5
r_HB_B = [0.0, 1.5, 2.85]
k_bending = 400.0
c_bending = 80.0
k_torsion = 20.0
c_torsion = 10.0
theta_bending = [0.01, 0.02, 0.03, 0.04, 0.05]
theta_dot_torsion = 0.001
""")
    py = comp.flexible_panel("panel", **PAPER_PANEL, theta_bending=[0.01, 0.02, 0.03, 0.04, 0.05],
                             theta_dot_torsion=0.001)
    assert_same_chain(s.model.chains[0], py)


def test_several_components_on_one_hub():
    s = from_toml(WHEEL_TOML + VSCMG_TOML + HINGED_TOML)
    assert [c.name for c in s.model.chains] == ["rw1", "cmg", "sa"]
    assert s.model.dof_names == ("rw1.body[1]", "cmg.body[1]", "cmg.body[2]", "sa.body[1]")


BAD = [
    (WHEEL_TOML.replace("J_s = 0.2", "J_s = 0.0"), "rw1.J_s"),
    (WHEEL_TOML.replace("spin_axis_B = [0.0, 0.0, 1.0]", "spin_axis_B = [0.0, 0.0, 2.0]"), "rw1.spin_axis_B"),
    (WHEEL_TOML.replace("transverse_axis_B = [1.0, 0.0, 0.0]", "transverse_axis_B = [0.0, 0.0, -3.0]"),
     "rw1.transverse_axis_B"),
    (WHEEL_TOML.replace("J_t = 0.11", "J_t = 0.01"), "rw1.product_of_inertia"),  # triangle inequality
    (WHEEL_TOML + "Omega = 3.0\n", "rw1.Omega"),
    (WHEEL_TOML.replace("mass = 5.0", "mass = \"5\""), "rw1.mass"),
    (HINGED_TOML.replace("d = 1.2\n", ""), "sa.d"),
    (HINGED_TOML + "theta_reff = 0.1\n", "sa.theta_reff"),
    (DUAL_TOML.replace("l1 = 2.0", "l1 = -2.0"), "sa.l1"),
    (DUAL_TOML + "[[effector.panel]]\nmass = 1.0\nI_Sc_S = [[1,0,0],[0,1,0],[0,0,1]]\nd = 0.1\n", "sa.panel"),
    (DUAL_TOML.replace("a = 0.01", "a = -0.01"), "sa.panel[1].profile.a"),
    (DUAL_TOML.replace("[effector.panel.profile]", "theta_ref = 0.2\n[effector.panel.profile]"),
     "sa.panel[1].theta_ref"),
    (DUAL_TOML.replace("d = 0.8", "d = 0.8\nspring = 3.0"), "sa.panel[2].spring"),
    (VSCMG_TOML.replace("spin_axis_B = [1.0, 0.0, 0.0]", "spin_axis_B = [0.0, 0.6, 0.8]"), "cmg.spin_axis_B"),
    (VSCMG_TOML.replace("[effector.wheel]", "[effector.rotor]"), "cmg.wheel"),
    (VSCMG_TOML.replace("r_ScS_S = [0.0, 0.0, 0.05]", "r_ScS_S = [0.0, 0.05]"), "cmg.gimbal.r_ScS_S"),
]


@pytest.mark.parametrize("text, where", BAD)
def test_bad_component_input_names_the_table_and_key(text, where, tmp_path):
    f = tmp_path / "bad.toml"
    full = """
[simulation]
duration = 1.0
dt = 0.1
[hub]
mass = 100.0
I_Bc_B = [[10.0, 0.0, 0.0], [0.0, 11.0, 0.0], [0.0, 0.0, 12.0]]
""" + text
    f.write_text(full)
    with pytest.raises(ModelError) as err:
        loader.load(f)
    assert str(err.value).startswith(f"bad.toml: {where}:"), str(err.value)


ARM_TOML = """
[[effector]]
type = "robotic_arm"
name = "arm"
[[effector.link]]
mass = 50.0
I_Sc_S = [[38.625, 0.0, 0.0], [0.0, 0.375, 0.0], [0.0, 0.0, 38.625]]
r_ScS_S = [0.0, 1.5, 0.0]
r_SP_P = [0.0, 1.5, 2.7]
[[effector.link.axis]]
s_hat_S = [1.0, 0.0, 0.0]
k = 500.0
[[effector.link.axis]]
s_hat_S = [0.0, 0.0, 1.0]
k = 500.0
[effector.link.axis.profile]
type = "smoothed_bang_bang"
theta_final = 0.5
a = 0.001
T_s = 10.0
"""

BAD_ARM = [
    (ARM_TOML.replace("theta_final = 0.5", "theta_final = 0.05"), "arm.link[1].axis[2].profile.theta_final"),
    (ARM_TOML.replace("s_hat_S = [1.0, 0.0, 0.0]", "s_hat_S = [0.0, 0.0, 0.0]"), "arm.link[1].axis[1].s_hat_S"),
    (ARM_TOML.replace("r_SP_P = [0.0, 1.5, 2.7]", "r_SP_P = [0.0, 1.5, 2.7]\naxes = 2"), "arm.link[1].axes"),
    (ARM_TOML + "[[effector.link.axis]]\ns_hat_S = [0.0, 1.0, 0.0]\n"
     "[[effector.link.axis]]\ns_hat_S = [1.0, 0.0, 0.0]\n", "arm.link[1].axis"),
    (ARM_TOML.replace("k = 500.0\n[effector", "k = 500.0\nlocked = true\n[effector"),
     "arm.link[1].axis[2].profile"),
    ("[[effector]]\ntype = \"robotic_arm\"\nname = \"arm\"\n", "arm.link"),
    ("[[effector]]\ntype = \"reaction_wheels\"\nname = \"rw\"\n", "rw.type"),
    ("[[effector]]\ntype = \"flexible_panel\"\nname = \"p\"\nlength = 1.0\nwidth = 1.0\nthickness = 0.1\n"
     "mass = 1.0\nn_subpanels = 2.5\nr_HB_B = [0.0, 0.0, 0.0]\n", "p.n_subpanels"),
    ("[[effector]]\ntype = \"flexible_panel\"\nname = \"p\"\nlength = 1.0\nwidth = 1.0\nthickness = 0.1\n"
     "mass = 1.0\nn_subpanels = 2\nr_HB_B = [0.0, 0.0, 0.0]\ntheta_bending = [0.1]\n", "p.theta_bending"),
    ("[[effector]]\ntype = \"flexible_panel\"\nname = \"p\"\nlength = 1.0\nwidth = 1.0\nthickness = 0.1\n"
     "mass = 1.0\nn_subpanels = 0\nr_HB_B = [0.0, 0.0, 0.0]\n", "p.n_subpanels"),
    ("[[effector]]\ntype = \"flexible_panel\"\nname = \"p\"\nlength = 1.0\nwidth = 1.0\nthickness = 0.1\n"
     "mass = 1.0\nn_subpanels = 2\nr_HB_B = [0.0, 0.0, 0.0]\ntheta_bending = [0.1, \"x\"]\n",
     "p.theta_bending[2]"),
    ("[[effector]]\ntype = \"flexible_panel\"\nname = \"p\"\nlength = 1.0\nwidth = 1.0\nthickness = 0.1\n"
     "mass = 0.0\nn_subpanels = 2\nr_HB_B = [0.0, 0.0, 0.0]\n", "p.mass"),
]


@pytest.mark.parametrize("text, where", BAD_ARM)
def test_bad_arm_and_panel_input_names_the_table_and_key(text, where, tmp_path):
    test_bad_component_input_names_the_table_and_key(text, where, tmp_path)


def test_arm_file_profile_lands_on_its_dof():
    s = from_toml(ARM_TOML)
    assert list(s.profiles) == ["arm.body[2]"]
    assert s.model.chains[0].bodies[1].mass == 50.0 and s.model.chains[0].bodies[0].mass == 0.0


def test_python_errors_name_the_component_field():
    with pytest.raises(ModelError, match=r"^arm\.link\[1\]\.axis: a joint has 1 to 3 axes, got 4"):
        comp.robotic_arm("arm", links=[comp.Link(mass=1.0, I_Sc_S=np.eye(3), r_ScS_S=[0, 1, 0],
                                                 r_SP_P=[0, 0, 0],
                                                 axes=[comp.Axis(s_hat_S=[1, 0, 0])] * 4)])
    with pytest.raises(ModelError, match=r"^p\.n_subpanels"):
        comp.flexible_panel("p", **{**PAPER_PANEL, "n_subpanels": 0})
    with pytest.raises(ModelError, match=r"^sa\.panel: a dual-hinged panel has exactly 2"):
        comp.dual_hinged_panel("sa", panels=[], l1=1.0, r_H1B_B=[0, 0, 0])


# ---------------------------------------------------------------------------
# Instantaneous closed forms through the reference recursion
# ---------------------------------------------------------------------------


def test_balanced_wheel_motor_torque_reacts_on_the_hub():
    """At any wheel speed, a balanced wheel on a principal axis of the hub:
    the motor torque u spins the hub back at -u / I_hub (about the axis) and
    the wheel up at u / J_s + u / I_hub (angular momentum about C is
    conserved: I_hub omega + J_s (omega + Omega) stays constant)."""
    rng = np.random.default_rng(21)
    for _ in range(5):
        g = random_unit(rng)
        # hub inertia with g as a principal axis; the hub CoM and the wheel on that axis
        e1 = g
        e2 = np.cross(g, random_unit(rng)); e2 /= np.linalg.norm(e2)
        E = np.column_stack([e1, e2, np.cross(e1, e2)])
        I_axis = rng.uniform(50, 100)
        I_hub = E @ np.diag([I_axis, rng.uniform(50, 100), rng.uniform(50, 100)]) @ E.T
        hub = Hub(rng.uniform(50, 100), I_hub, rng.uniform(-1, 1) * g)
        J_s, u = rng.uniform(0.05, 0.2), rng.uniform(-0.5, 0.5)
        wheel = comp.reaction_wheel("rw", wheel=comp.Wheel(mass=3.0, J_s=J_s, J_t=0.6 * J_s, u_motor=u),
                                    spin_axis_B=g, r_WB_B=rng.uniform(-1, 1) * g)
        model = Model(hub, [wheel])
        omega = rng.uniform(-0.1, 0.1) * g
        Omega = rng.uniform(-300, 300)
        acc = accelerations(model, omega, [rng.uniform(-3, 3)], [Omega], u=[u])
        # round-off of the wheel inertia rotated into B, times the spin rate squared
        tol = 50 * np.finfo(float).eps * (J_s * Omega**2 + abs(u)) / I_axis
        assert np.allclose(acc.omegadot_BN_B, -u / I_axis * g, rtol=0, atol=tol)
        assert acc.theta_ddot[0] == pytest.approx(u / J_s + u / I_axis, rel=0, abs=tol * I_axis / J_s)
        assert np.allclose(acc.rddot_BN_B, 0.0, atol=1e-14)


def test_hinged_panel_on_a_heavy_hub_has_stiffness_over_hinge_inertia():
    """Hub 1e10 times heavier: theta_ddot = -k theta / I_hinge with
    I_hinge = I_yy + m d^2 (the panel's inertia about its hinge axis)."""
    rng = np.random.default_rng(8)
    I = random_inertia(rng, 5.0)
    m, d, k = 20.0, 1.3, 80.0
    panel = comp.hinged_panel("sa", panel=comp.Panel(mass=m, I_Sc_S=I, d=d, k=k),
                              r_HB_B=rng.normal(size=3), dcm_HB=random_rotation(rng))
    model = Model(Hub(1e12, 1e13 * np.eye(3)), [panel])
    theta = 0.3
    u = [-k * theta]
    acc = accelerations(model, np.zeros(3), [theta], [0.0], u=u)
    I_hinge = I[1, 1] + m * d * d
    assert acc.theta_ddot[0] == pytest.approx(-k * theta / I_hinge, rel=1e-9)
