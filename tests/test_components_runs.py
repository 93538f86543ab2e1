"""Trajectory-level checks of the components (they need the compiled
integrator): each component from a scenario file runs exactly like the same
model written by hand as ``spinning_bodies`` chains, and the closed forms
that exist hold along the whole run.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from kanechain import components as comp
from kanechain.derivation.model import Hub, Model
from kanechain.scenario import HubState, Scenario, Simulation, loader
from kanechain.simulation.integrate import run

HEAD = """
[simulation]
duration = 4.0
dt = 0.01
output_dt = 0.1

[gravity]
mu = 3.986004415e14

[hub]
mass = 800.0
I_Bc_B = [[900.0, 12.0, -7.0], [12.0, 1100.0, 9.0], [-7.0, 9.0, 700.0]]
r_BcB_B = [0.05, -0.03, 0.02]
omega_BN_B = [0.01, -0.02, 0.015]
[hub.orbit]
a = 7000e3
e = 0.01
"""

COMPONENTS = """
[[effector]]
type = "reaction_wheel"
name = "rw"
spin_axis_B = [0.0, 0.0, 1.0]
transverse_axis_B = [1.0, 0.0, 0.0]
r_WB_B = [0.4, 0.2, -0.1]
mass = 5.0
J_s = 0.2
J_t = 0.11
com_offset = 1e-3
product_of_inertia = 2e-3
theta_dot = 50.0
u_motor = 0.05

[[effector]]
type = "vscmg"
name = "cmg"
r_GB_B = [-0.3, 0.4, 0.2]
gimbal_axis_B = [0.0, 1.0, 0.0]
spin_axis_B = [0.0, 0.0, 1.0]
[effector.gimbal]
mass = 2.0
I_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.12, 0.0], [0.0, 0.0, 0.15]]
r_ScS_S = [0.01, 0.0, 0.02]
theta_dot = 0.1
k = 3.0
c = 0.5
[effector.gimbal.profile]
type = "bang_bang"
theta_final = 0.3
a = 0.2
[effector.wheel]
mass = 4.0
J_s = 0.08
J_t = 0.05
r_WG_G = [0.0, 0.0, 0.1]
theta_dot = 80.0
u_motor = -0.02

[[effector]]
type = "dual_hinged_panel"
name = "wing"
r_H1B_B = [0.0, -1.0, 0.5]
dcm_H1B = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
l1 = 2.0
[[effector.panel]]
mass = 30.0
I_Sc_S = [[10.0, 0.0, 0.0], [0.0, 12.0, 0.0], [0.0, 0.0, 20.0]]
d = 1.0
k = 50.0
c = 2.0
theta = 0.05
[[effector.panel]]
mass = 20.0
I_Sc_S = [[8.0, 0.0, 0.0], [0.0, 9.0, 0.0], [0.0, 0.0, 15.0]]
d = 0.8
k = 40.0
theta_dot = 0.02

[[effector]]
type = "robotic_arm"
name = "arm"
[[effector.link]]
mass = 10.0
I_Sc_S = [[2.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 2.0]]
r_ScS_S = [0.0, 0.6, 0.0]
r_SP_P = [0.5, 0.5, 1.0]
[[effector.link.axis]]
s_hat_S = [0.0, 0.0, 1.0]
k = 20.0
c = 4.0
[[effector.link.axis]]
s_hat_S = [1.0, 0.0, 0.0]
k = 20.0
c = 4.0
[effector.link.axis.profile]
type = "smoothed_bang_bang"
theta_final = 0.4
a = 0.2
T_s = 0.5
[[effector.link.axis]]
s_hat_S = [0.0, 1.0, 0.0]
k = 20.0
theta_dot = -0.05

[[effector]]
type = "flexible_panel"
name = "panel"
length = 6.0
width = 2.0
thickness = 0.1
mass = 40.0
n_subpanels = 2
r_HB_B = [0.0, 1.2, 0.0]
k_bending = 60.0
c_bending = 3.0
k_torsion = 30.0
c_torsion = 1.0
theta_bending = [0.02, -0.01]
"""

# The same bodies, written out by hand from each component's definition
# (docs/components.md), with the same profiles on the same DOFs.
BY_HAND = """
[[effector]]
type = "spinning_bodies"
name = "rw"
[[effector.body]]                     # wheel frame rows: w1 = z, w2 = x, w3 = y
mass = 5.0
I_Sc_S = [[0.2, 0.0, 2e-3], [0.0, 0.11, 0.0], [2e-3, 0.0, 0.11]]
r_ScS_S = [0.0, 1e-3, 0.0]
r_SP_P = [0.4, 0.2, -0.1]
dcm_S0P = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
s_hat_S = [1.0, 0.0, 0.0]
theta_dot = 50.0
u_motor = 0.05

[[effector]]
type = "spinning_bodies"
name = "cmg"
[[effector.body]]                     # gimbal frame rows: g_s = z, g_t = y x z = x, g_g = y
mass = 2.0
I_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.12, 0.0], [0.0, 0.0, 0.15]]
r_ScS_S = [0.01, 0.0, 0.02]
r_SP_P = [-0.3, 0.4, 0.2]
dcm_S0P = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
s_hat_S = [0.0, 0.0, 1.0]
theta_dot = 0.1
k = 3.0
c = 0.5
[effector.body.profile]
type = "bang_bang"
theta_final = 0.3
a = 0.2
[[effector.body]]
mass = 4.0
I_Sc_S = [[0.08, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.05]]
r_ScS_S = [0.0, 0.0, 0.0]
r_SP_P = [0.0, 0.0, 0.1]
s_hat_S = [1.0, 0.0, 0.0]
theta_dot = 80.0
u_motor = -0.02

[[effector]]
type = "spinning_bodies"
name = "wing"
[[effector.body]]
mass = 30.0
I_Sc_S = [[10.0, 0.0, 0.0], [0.0, 12.0, 0.0], [0.0, 0.0, 20.0]]
r_ScS_S = [-1.0, 0.0, 0.0]
r_SP_P = [0.0, -1.0, 0.5]
dcm_S0P = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
s_hat_S = [0.0, 1.0, 0.0]
k = 50.0
c = 2.0
theta = 0.05
[[effector.body]]
mass = 20.0
I_Sc_S = [[8.0, 0.0, 0.0], [0.0, 9.0, 0.0], [0.0, 0.0, 15.0]]
r_ScS_S = [-0.8, 0.0, 0.0]
r_SP_P = [-2.0, 0.0, 0.0]
s_hat_S = [0.0, 1.0, 0.0]
k = 40.0
theta_dot = 0.02

[[effector]]
type = "spinning_bodies"
name = "arm"
[[effector.body]]
mass = 0.0
I_Sc_S = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
r_ScS_S = [0.0, 0.0, 0.0]
r_SP_P = [0.5, 0.5, 1.0]
s_hat_S = [0.0, 0.0, 1.0]
k = 20.0
c = 4.0
[[effector.body]]
mass = 0.0
I_Sc_S = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
r_ScS_S = [0.0, 0.0, 0.0]
r_SP_P = [0.0, 0.0, 0.0]
s_hat_S = [1.0, 0.0, 0.0]
k = 20.0
c = 4.0
[effector.body.profile]
type = "smoothed_bang_bang"
theta_final = 0.4
a = 0.2
T_s = 0.5
[[effector.body]]
mass = 10.0
I_Sc_S = [[2.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 2.0]]
r_ScS_S = [0.0, 0.6, 0.0]
r_SP_P = [0.0, 0.0, 0.0]
s_hat_S = [0.0, 1.0, 0.0]
k = 20.0
theta_dot = -0.05

[[effector]]
type = "spinning_bodies"
name = "panel"
[[effector.body]]                     # subpanel 1 bending
mass = 0.0
I_Sc_S = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
r_ScS_S = [0.0, 0.0, 0.0]
r_SP_P = [0.0, 1.2, 0.0]
s_hat_S = [1.0, 0.0, 0.0]
k = 60.0
c = 3.0
theta = 0.02
[[effector.body]]                     # subpanel 1 torsion: 20 kg, 2 x 3 x 0.1 m
mass = 20.0
I_Sc_S = [[15.016666666666666, 0.0, 0.0], [0.0, 6.683333333333333, 0.0], [0.0, 0.0, 21.666666666666668]]
r_ScS_S = [0.0, 1.5, 0.0]
r_SP_P = [0.0, 0.0, 0.0]
s_hat_S = [0.0, 1.0, 0.0]
k = 30.0
c = 1.0
[[effector.body]]                     # subpanel 2 bending
mass = 0.0
I_Sc_S = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
r_ScS_S = [0.0, 0.0, 0.0]
r_SP_P = [0.0, 3.0, 0.0]
s_hat_S = [1.0, 0.0, 0.0]
k = 60.0
c = 3.0
theta = -0.01
[[effector.body]]                     # subpanel 2 torsion
mass = 20.0
I_Sc_S = [[15.016666666666666, 0.0, 0.0], [0.0, 6.683333333333333, 0.0], [0.0, 0.0, 21.666666666666668]]
r_ScS_S = [0.0, 1.5, 0.0]
r_SP_P = [0.0, 0.0, 0.0]
s_hat_S = [0.0, 1.0, 0.0]
k = 30.0
c = 1.0
"""

TRAJ_KEYS = ("t", "r_BN_N", "v_BN_N", "sigma_BN", "omega_BN_B", "theta", "theta_dot",
             "E_orb", "H_orb_N", "E_rot", "H_rot_N", "theta_ref", "theta_dot_ref")


def test_components_run_exactly_like_the_chains_written_by_hand():
    """Five component types on one hub (with profiles, motor torques,
    imbalances, a three-axis joint, gravity) against the same bodies written
    as spinning_bodies: bit-identical trajectories."""
    built = loader.from_dict(tomllib.loads(HEAD + COMPONENTS))
    hand = loader.from_dict(tomllib.loads(HEAD + BY_HAND))
    assert built.model.dof_names == hand.model.dof_names
    assert sorted(built.profiles) == sorted(hand.profiles) == ["arm.body[2]", "cmg.body[1]"]
    a, b = run(built), run(hand)
    for key in TRAJ_KEYS:
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    # the run did something: every DOF moved
    assert np.all(np.max(np.abs(a.theta - a.theta[0]), axis=0) > 1e-4)


def _run_python(chains, hub, omega=(0.0, 0.0, 0.0), duration=10.0, dt=0.01, output_dt=0.1):
    scenario = Scenario(model=Model(hub, chains),
                        simulation=Simulation(duration=duration, dt=dt, output_dt=output_dt),
                        hub_state=HubState(omega_BN_B=np.asarray(omega, float)))
    return scenario, run(scenario)


def _principal_hub(rng, axis, I_axis):
    """A hub with a full inertia tensor having ``axis`` as a principal axis."""
    e2 = np.cross(axis, rng.normal(size=3))
    e2 /= np.linalg.norm(e2)
    E = np.column_stack([axis, e2, np.cross(axis, e2)])
    return E @ np.diag([I_axis, rng.uniform(300, 500), rng.uniform(300, 500)]) @ E.T


def test_balanced_wheel_spun_up_by_its_motor():
    """A balanced wheel on a principal axis of the hub, started at rest,
    motor torque u: angular momentum about C stays zero, so the hub
    counter-rotates, I_hub omega = -J_s (omega + Omega), and with u constant
    omega(t) = -u t / I_hub, Omega(t) = u t (1 / J_s + 1 / I_hub), the hub
    turning by -u t^2 / (2 I_hub) about the axis.  The rates are linear in
    t, which RK4 integrates exactly: only round-off remains."""
    rng = np.random.default_rng(42)
    g = rng.normal(size=3)
    g /= np.linalg.norm(g)
    I_axis, J_s, u = 400.0, 0.15, 0.08
    hub = Hub(500.0, _principal_hub(rng, g, I_axis), 0.3 * g)
    wheel = comp.reaction_wheel("rw", wheel=comp.Wheel(mass=4.0, J_s=J_s, J_t=0.09, u_motor=u),
                                spin_axis_B=g, r_WB_B=-0.5 * g)
    _, traj = _run_python([wheel], hub, duration=60.0, dt=0.05, output_dt=1.0)
    t = traj.t
    assert np.allclose(traj.omega_BN_B, np.outer(-u * t / I_axis, g), rtol=0, atol=1e-15)
    assert np.allclose(traj.theta_dot[:, 0], u * t * (1 / J_s + 1 / I_axis), rtol=1e-13, atol=1e-13)
    assert np.allclose(I_axis * traj.omega_BN_B @ g, -J_s * (traj.omega_BN_B @ g + traj.theta_dot[:, 0]),
                       rtol=0, atol=1e-13)
    # round-off only: eps per step, relative to the wheel's momentum J_s Omega
    h_scale = J_s * traj.theta_dot[-1, 0]
    assert np.max(np.linalg.norm(traj.H_rot_N, axis=1)) < traj.steps * np.finfo(float).eps * h_scale
    # hub angle from the MRPs (the attitude stays a rotation about g)
    phi = 4.0 * np.arctan(traj.sigma_BN @ g)
    assert np.allclose(np.cross(traj.sigma_BN, g), 0.0, atol=1e-15)
    assert np.allclose(phi, -u * t**2 / (2 * I_axis), rtol=0, atol=1e-12)
    assert np.allclose(traj.theta[:, 0], u * t**2 / 2 * (1 / J_s + 1 / I_axis), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("c", [0.0, 6.0])
def test_hinged_panel_on_a_heavy_hub_oscillates_at_sqrt_k_over_I_hinge(c):
    """A hinged panel on a hub 1e12 times heavier than itself: a fixed-base
    torsional oscillator, I_hinge theta'' + c theta' + k theta = 0 with
    I_hinge = I_yy + m d^2 (linear at any amplitude: no gravity, fixed axis).
    theta(t) = theta_0 e^(-zeta w t) (cos w_d t + zeta / sqrt(1 - zeta^2) sin w_d t)."""
    rng = np.random.default_rng(9)
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    R = q @ np.diag(np.sign(np.diag(r)))
    R = R if np.linalg.det(R) > 0 else -R
    m, d, k = 25.0, 1.4, 90.0
    I = R @ np.diag([12.0, 9.0, 16.0]) @ R.T
    theta0 = 0.2
    panel = comp.hinged_panel("sa", panel=comp.Panel(mass=m, I_Sc_S=I, d=d, k=k, c=c, theta=theta0),
                              r_HB_B=rng.normal(size=3), dcm_HB=R.T)
    hub = Hub(1e14, 1e15 * np.eye(3))
    _, traj = _run_python([panel], hub, duration=20.0, dt=0.002)
    I_hinge = I[1, 1] + m * d * d
    w = math.sqrt(k / I_hinge)
    zeta = c / (2.0 * math.sqrt(k * I_hinge))
    wd = w * math.sqrt(1 - zeta**2)
    t = traj.t
    expected = theta0 * np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    # RK4 phase error ~ w t (w dt)^4 / 120 ~ 1e-12; hub motion ~ 1e-13
    assert np.allclose(traj.theta[:, 0], expected, rtol=0, atol=1e-10 * theta0)
    assert np.max(np.abs(traj.theta[:, 0])) == pytest.approx(theta0, rel=1e-12)  # it oscillates ...
    assert np.min(traj.theta[:, 0]) < -0.5 * theta0                         # ... through zero


def _conserved_drifts(traj):
    out = {}
    for key in ("E_orb", "H_orb_N", "E_rot", "H_rot_N"):
        x = np.asarray(getattr(traj, key))
        d = x - x[0]
        out[key] = (np.max(np.linalg.norm(d, axis=1)) / np.linalg.norm(x[0]) if x.ndim == 2
                    else np.max(np.abs(d)) / abs(x[0]))
    return out


def test_vscmg_motors_are_internal_torques():
    """Gimbal and wheel motor torques on a VSCMG with an imbalanced wheel and
    general axes: the rotational angular momentum about C stays constant
    (the torques act between the bodies), while the energy changes.  (No
    gravity: C starts nearly at rest, so E_orb has no scale to drift against.)"""
    rng = np.random.default_rng(13)
    g_g = rng.normal(size=3)
    g_g /= np.linalg.norm(g_g)
    g_s = np.cross(g_g, rng.normal(size=3))
    g_s /= np.linalg.norm(g_s)
    cmg = comp.vscmg("cmg", r_GB_B=rng.normal(size=3), gimbal_axis_B=g_g, spin_axis_B=g_s,
                     gimbal=comp.Gimbal(mass=3.0, I_Sc_S=np.diag([0.2, 0.25, 0.3]),
                                        r_ScS_S=[0.02, -0.01, 0.03], theta_dot=0.2, u_motor=0.4),
                     wheel=comp.Wheel(mass=5.0, J_s=0.1, J_t=0.06, com_offset=2e-3,
                                      product_of_inertia=1e-3, theta_dot=20.0, u_motor=0.05),
                     r_WG_G=[0.0, 0.05, 0.1])
    hub = Hub(300.0, np.array([[250.0, 3.0, -2.0], [3.0, 300.0, 4.0], [-2.0, 4.0, 200.0]]), [0.1, 0.0, -0.1])
    # the imbalanced wheel shakes the system at its spin rate: Omega dt = 0.005
    # keeps RK4's truncation (it falls as dt^4) below 1e-13 over the run
    scenario, traj = _run_python([cmg], hub, omega=[0.01, 0.02, -0.01], duration=5.0, dt=0.00025)
    assert scenario.nonconservative() == ["motor torque (u_motor)"]
    d = _conserved_drifts(traj)
    assert d["H_rot_N"] < 1e-12, d
    assert d["E_rot"] > 1e-3, d          # the motors do work
    assert np.ptp(traj.theta[:, 0]) > 0.5  # and turn the gimbal


@pytest.mark.parametrize("name", ["dual_hinged_panel", "robotic_arm", "flexible_panel", "reaction_wheel"])
def test_components_without_damping_conserve_all_four(name):
    """Springs only, everything moving, gravity on: E_orb, H_orb_N, E_rot and
    H_rot_N constant (round-off over 2000 RK4 steps)."""
    rng = np.random.default_rng(["dual_hinged_panel", "robotic_arm", "flexible_panel",
                                 "reaction_wheel"].index(name))
    if name == "dual_hinged_panel":
        chain = comp.dual_hinged_panel("c", panels=[
            comp.Panel(mass=30.0, I_Sc_S=np.diag([10.0, 12.0, 20.0]), d=1.0, k=50.0, theta=0.1),
            comp.Panel(mass=20.0, I_Sc_S=np.diag([8.0, 9.0, 15.0]), d=0.8, k=40.0, theta_dot=0.05)],
            l1=2.0, r_H1B_B=[0.3, 1.0, -0.2])
    elif name == "robotic_arm":
        axes = [comp.Axis(s_hat_S=[0, 0, 1], k=20.0, theta_dot=0.1),
                comp.Axis(s_hat_S=[1, 0, 0], k=25.0, theta_dot=-0.05),
                comp.Axis(s_hat_S=[0, 1, 0], k=15.0, theta_dot=0.2)]
        chain = comp.robotic_arm("c", links=[
            comp.Link(mass=10.0, I_Sc_S=np.diag([2.0, 0.5, 2.0]), r_ScS_S=[0.1, 0.6, 0.0],
                      r_SP_P=[0.5, 0.5, 1.0], axes=axes),
            comp.Link(mass=6.0, I_Sc_S=np.diag([1.0, 0.3, 1.0]), r_ScS_S=[0.0, 0.5, 0.05],
                      r_SP_P=[0.0, 1.2, 0.0], axes=axes[:2])])
    elif name == "flexible_panel":
        chain = comp.flexible_panel("c", length=8.0, width=2.0, thickness=0.1, mass=40.0, n_subpanels=3,
                                    r_HB_B=[0.0, 1.0, 0.3], k_bending=200.0, k_torsion=50.0,
                                    theta_dot_bending=0.02, theta_torsion=[0.01, -0.02, 0.03])
    else:
        chain = comp.reaction_wheel("c", wheel=comp.Wheel(mass=5.0, J_s=0.2, J_t=0.12, com_offset=1e-3,
                                                          product_of_inertia=3e-3, theta_dot=20.0),
                                    spin_axis_B=[0.6, 0.0, 0.8], r_WB_B=[0.2, -0.3, 0.4])
    hub = Hub(500.0, np.array([[400.0, 5.0, -3.0], [5.0, 450.0, 2.0], [-3.0, 2.0, 350.0]]), [0.05, 0.02, -0.04])
    model = Model(hub, [chain])
    from kanechain.scenario.orbit import Orbit
    from kanechain.scenario import Gravity
    scenario = Scenario(model=model, simulation=Simulation(duration=2.0, dt=0.001, output_dt=0.1),
                        hub_state=HubState(omega_BN_B=rng.uniform(-0.02, 0.02, 3),
                                           translation=Orbit(a=7000e3, e=0.05)),
                        gravity=Gravity(3.986004415e14))
    assert scenario.nonconservative() == []
    traj = run(scenario)
    d = _conserved_drifts(traj)
    assert all(v < 1e-12 for v in d.values()), d


def test_readme_example_component_from_python_and_file(example_component):
    """The README's new component: the Python function, its file reader and
    a profiled slew (the internal motion leaves the momentum at zero)."""
    ex = example_component
    text = HEAD.replace("omega_BN_B = [0.01, -0.02, 0.015]", "") + """
[[effector]]
type = "antenna"
name = "dish"
mass = 40.0
I_Sc_S = [[10.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 10.0]]
boom = 1.2
r_GB_B = [0.0, 1.5, 3.0]
[effector.azimuth]
k = 200.0
c = 60.0
[effector.elevation]
k = 200.0
c = 60.0
[effector.elevation.profile]
type = "smoothed_bang_bang"
theta_final = 1.0471975511965976
a = 8.726646259971648e-4
T_s = 10.0
"""
    s = loader.from_dict(tomllib.loads(text))
    py = ex.slew_scenario()
    for a, b in zip(s.bodies(), py.bodies()):
        for key in ("mass", "I_Sc_S", "r_ScS_S", "r_SP_P", "s_hat_S", "dcm_S0P"):
            assert np.array_equal(getattr(a, key), getattr(b, key)), key
        assert a.hinge == b.hinge
    assert list(s.profiles) == ["dish.body[2]"]
    with pytest.raises(loader.ModelError, match=r"^dish\.elevation\.spring: unknown key"):
        loader.from_dict(tomllib.loads(text.replace("[effector.elevation]\n", "[effector.elevation]\nspring = 1.0\n")))
    traj = run(py)
    assert np.degrees(traj.theta[-1, 1]) == pytest.approx(60.0, abs=1e-6)
    assert np.linalg.norm(traj.omega_BN_B[-1]) < 1e-8
    assert np.max(np.linalg.norm(traj.H_rot_N, axis=1)) < 1e-6
