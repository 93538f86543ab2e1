"""Motor limits and friction of wheels and VSCMGs (docs/components.md,
"Motor limits and friction"): side by side with Basilisk's
ReactionWheelStateEffector in every limit and friction regime, the energy
bookkeeping of the applied torques, the scenario-file keys and the
``u_applied`` trajectory key."""

from __future__ import annotations

import tomllib
from dataclasses import replace

import numpy as np
import pytest

from kanechain import components as comp
from kanechain.derivation.model import Actuator, Hub, ModelError, Model
from kanechain.derivation.samples import random_inertia, random_unit
from kanechain.scenario import HubState, PointB, Scenario, Simulation, loader
from kanechain.simulation.integrate import run
from kanechain.simulation.trajectory import load


def wheel_scenario(seed: int, actuator, *, u_motor: float, Omega: float, c: float = 0.0,
                   duration: float = 10.0, dt: float = 0.01, output_dt: float | None = None):
    """A general hub (full inertia, CoM off B, tumbling, translating) and one
    imbalanced wheel on a random axis through a point off B."""
    rng = np.random.default_rng(seed)
    hub = Hub(mass=rng.uniform(200.0, 400.0), I_Bc_B=random_inertia(rng, 100.0),
              r_BcB_B=rng.uniform(-0.3, 0.3, 3))
    wheel = comp.Wheel(mass=5.0, J_s=0.2, J_t=0.11, com_offset=0.002, product_of_inertia=0.003,
                       theta_dot=Omega, u_motor=u_motor, c=c, actuator=actuator)
    chain = comp.reaction_wheel("rw", wheel=wheel, spin_axis_B=random_unit(rng),
                                r_WB_B=rng.uniform(-0.5, 0.5, 3), transverse_axis_B=random_unit(rng))
    state = HubState(sigma_BN=rng.uniform(-0.3, 0.3, 3), omega_BN_B=rng.uniform(-0.05, 0.05, 3),
                     translation=PointB(rng.uniform(-1.0, 1.0, 3), rng.uniform(-0.1, 0.1, 3)))
    return Scenario(Model(hub, [chain]), Simulation(duration=duration, dt=dt, output_dt=output_dt),
                    state, name=f"wheel {seed}")


def states(h) -> np.ndarray:
    return np.hstack([h.r_BN_N, h.v_BN_N, h.sigma_BN, h.omega_BN_B, h.theta, h.theta_dot])


# regime: (actuator, u_motor, initial Omega, viscous c, what the run must show)
REGIMES = {
    "saturation of a constant command": (Actuator(u_max=0.1), 0.3, 10.0, 0.0),
    "command inside the deadband": (Actuator(u_min=0.05), 0.03, 10.0, 0.0),
    "Coulomb plus viscous spin-down": (Actuator(f_coulomb=0.01), 0.0, 3.0, 0.002),
    "Coulomb plus viscous spin-down to rest": (Actuator(f_coulomb=0.01), 0.0, 0.3, 0.002),
    "spin-down to rest, well-posed ramp": (Actuator(f_coulomb=0.01, Omega_limit_cycle=0.01),
                                           0.0, 0.3, 0.002),
    "Stribeck spin-up from rest": (Actuator(f_coulomb=0.005, f_static=0.01, beta_static=0.05),
                                   0.02, 0.0, 0.001),
    "power limit followed by the speed cut": (Actuator(P_max=1.0, Omega_max=9.0), 0.2, 5.0, 0.0),
}


@pytest.mark.parametrize("regime", REGIMES)
def test_wheel_matches_basilisk(regime):
    """RK4 at dt = 0.01 over 10 s, every state within 1e-9 of Basilisk's."""
    pytest.importorskip("Basilisk")
    from .support.basilisk_wheel import run_wheel

    act, u, Omega, c = REGIMES[regime]
    s = wheel_scenario(3, act, u_motor=u, Omega=Omega, c=c)
    traj = run(s)
    ref = run_wheel(s, 1000)
    assert np.max(np.abs(states(traj) - states(ref))) < 1e-9
    W, ua = traj.theta_dot[:, 0], traj.u_applied[:, 0]
    # the run is in the regime it is named after
    if regime.startswith("saturation"):
        assert np.all(ua == 0.1) and np.all(traj.u_command[:, 0] == 0.3)
    elif regime.startswith("command inside"):
        assert np.all(ua == 0.0)
    elif regime.endswith("well-posed ramp"):
        assert abs(W[-1]) < 1e-4 and np.all(np.abs(W) <= 0.3 + 1e-12)  # settled in the ramp
    elif regime.endswith("to rest"):
        # the default ramp is too stiff for dt = 0.01: RK4 stalls at a spurious
        # fixed point above it, where Coulomb friction alone would take
        # 0.05 rad/s off in the last second
        assert 1e-4 < abs(W[-1]) < 1e-3 and abs(W[-1] - W[-100]) < 1e-7
    elif regime.startswith("Coulomb"):
        assert 0.5 < W[-1] < 3.0
    elif regime.startswith("Stribeck"):
        assert W[0] == 0.0 and W[-1] > 0.1
    else:
        limited = np.flatnonzero(np.abs(ua * W) > 1.0 - 1e-12)
        cut = np.flatnonzero(ua == 0.0)
        assert limited.size and cut.size and limited[0] < cut[0]
        assert np.allclose(np.abs(ua[limited] * W[limited]), 1.0, rtol=1e-12)
        assert np.all(np.abs(W[cut]) >= 9.0)


def vscmg_scenario(seed: int, gimbal_act, wheel_act, *, u_gimbal: float, u_wheel: float,
                   gamma_dot: float = 0.05, Omega: float = 5.0, duration: float = 10.0,
                   dt: float = 0.01):
    """A general hub and a VSCMG on a random gimbal axis: massive gimbal
    (diagonal inertia in G, Basilisk's balanced model), wheel at the pivot."""
    rng = np.random.default_rng(seed)
    hub = Hub(mass=rng.uniform(200.0, 400.0), I_Bc_B=random_inertia(rng, 100.0),
              r_BcB_B=rng.uniform(-0.3, 0.3, 3))
    g_g = random_unit(rng)
    g_s = random_unit(rng)
    g_s = (g_s - (g_s @ g_g) * g_g) / np.linalg.norm(g_s - (g_s @ g_g) * g_g)
    gimbal = comp.Gimbal(mass=3.0, I_Sc_S=np.diag([0.1, 0.2, 0.3]), theta=0.2,
                         theta_dot=gamma_dot, u_motor=u_gimbal, actuator=gimbal_act)
    wheel = comp.Wheel(mass=4.0, J_s=0.15, J_t=0.08, theta_dot=Omega, u_motor=u_wheel,
                       actuator=wheel_act)
    chain = comp.vscmg("cmg", gimbal=gimbal, wheel=wheel, r_GB_B=rng.uniform(-0.5, 0.5, 3),
                       gimbal_axis_B=g_g, spin_axis_B=g_s)
    state = HubState(sigma_BN=rng.uniform(-0.3, 0.3, 3), omega_BN_B=rng.uniform(-0.05, 0.05, 3),
                     translation=PointB(rng.uniform(-1.0, 1.0, 3), rng.uniform(-0.1, 0.1, 3)))
    return Scenario(Model(hub, [chain]), Simulation(duration=duration, dt=dt), state, name="vscmg")


# regime: (gimbal actuator, wheel actuator, keyword arguments of vscmg_scenario)
VSCMG_REGIMES = {
    "saturation, speed cut and Coulomb friction": (
        Actuator(u_max=0.05, f_coulomb=0.002), Actuator(u_max=0.1, Omega_max=8.0, f_coulomb=0.003),
        dict(u_gimbal=0.2, u_wheel=0.3)),
    "deadband": (Actuator(u_min=0.05), Actuator(u_min=0.01), dict(u_gimbal=0.03, u_wheel=0.005)),
    "speed cut of a decelerating command": (
        None, Actuator(Omega_max=4.0, f_coulomb=0.01), dict(u_gimbal=0.0, u_wheel=-0.05, Omega=4.3)),
    "Coulomb friction through zero rate": (
        Actuator(f_coulomb=0.01), Actuator(f_coulomb=0.1),
        dict(u_gimbal=0.0, u_wheel=0.0, gamma_dot=0.02)),
    "Coulomb friction ramps": (
        Actuator(f_coulomb=0.01, Omega_limit_cycle=0.01),
        Actuator(f_coulomb=0.1, Omega_max=50.0, Omega_limit_cycle=0.5),
        dict(u_gimbal=0.0, u_wheel=0.0, gamma_dot=0.02)),
}


@pytest.mark.parametrize("regime", VSCMG_REGIMES)
def test_vscmg_matches_basilisk(regime):
    """Against Basilisk's VSCMGStateEffector in each regime its law has: both
    torque clamps, both deadbands, the wheel speed cut (of a decelerating
    command too), Coulomb friction held over the step, through zero rate
    without a ramp and with both ramps.  RK4 at dt = 0.01 over 10 s, every
    state within 1e-9."""
    pytest.importorskip("Basilisk")
    from .support.basilisk_wheel import run_vscmg

    gimbal_act, wheel_act, kw = VSCMG_REGIMES[regime]
    s = vscmg_scenario(2, gimbal_act, wheel_act, **kw)
    traj = run(s)
    ref = run_vscmg(s, 1000)
    ours = np.hstack([traj.r_BN_N, traj.v_BN_N, traj.sigma_BN, traj.omega_BN_B,
                      traj.theta[:, :1], traj.theta_dot])
    assert np.max(np.abs(ours - states(ref))) < 1e-9
    ua, rate = traj.u_applied, traj.theta_dot
    # the run is in the regime it is named after; u_applied holds the
    # Coulomb friction, as Basilisk's u_s_current and u_g_current
    if regime == "deadband":
        assert np.all(ua == 0.0)
    elif regime.startswith("saturation"):
        assert np.all(rate > 0.0)
        assert np.all(ua[:, 0] == 0.05 - 0.002) and ua[0, 1] == 0.1 - 0.003
        cut = ua[:, 1] == -0.003
        assert np.any(cut) and np.all(rate[cut, 1] >= 8.0)
    elif regime.startswith("speed cut"):
        cut = rate[:, 1] >= 4.0
        assert cut[0] and not cut[-1]  # the command only acts once friction took the wheel below
        assert np.all(ua[cut, 1] == -0.01) and np.all(ua[~cut, 1] == -0.05 - 0.01)
    elif regime.endswith("zero rate"):
        # both rates reach zero and chatter about it: the held friction flips sign
        for i in (0, 1):
            assert np.any(rate[:, i] < 0.0) and np.any(ua[:, i] > 0.0) and np.any(ua[:, i] < 0.0)
    else:
        # settled inside the ramps, where the friction is proportional to the rate
        assert abs(rate[-1, 0]) < 0.01 and abs(rate[-1, 1]) < 0.5
        inside = np.abs(rate[:, 1]) < 0.5
        assert np.any(inside)
        assert np.allclose(ua[inside, 1], -0.1 * rate[inside, 1] / 0.5, rtol=0, atol=1e-15)


def test_energy_balance_of_motor_and_friction_work():
    """E_rot(t) - E_rot(0) = motor work + Coulomb work + viscous work: the
    held motor torque and the Coulomb torque are constant over a step, so
    their work is u (theta_k+1 - theta_k) exactly; the viscous work is
    -c int Omega^2 dt (trapezoids).  Power-limited, then speed-cut, spinning
    down by friction; dt = 1e-4, to 1e-10 of the work done."""
    f_c, c = 0.004, 0.001
    s = wheel_scenario(5, Actuator(u_max=0.15, P_max=0.5, Omega_max=4.0, f_coulomb=f_c),
                       u_motor=0.2, Omega=2.5, c=c, duration=4.0, dt=1e-4)
    traj = run(s)
    W, dtheta = traj.theta_dot[:, 0], np.diff(traj.theta[:, 0])
    assert np.all(W > 0.0)  # Coulomb friction is -f_c throughout
    motor = np.sum(traj.u_applied[:-1, 0] * dtheta)
    coulomb = -f_c * np.sum(dtheta)
    viscous = -c * np.trapezoid(W * W, traj.t)
    work = motor + coulomb + viscous
    dE = traj.E_rot[-1] - traj.E_rot[0]
    assert np.any(traj.u_applied[:, 0] == 0.0) and np.any(traj.u_applied[:, 0] == 0.15)
    assert abs(dE - work) < 1e-10 * (abs(motor) + abs(coulomb) + abs(viscous))


def test_energy_balance_of_the_vscmg_law():
    """A VSCMG's held torques include its Coulomb friction (the gimbal's
    through zero rate, the wheel's at its speed cut), so E_rot(t) - E_rot(0) is
    sum over the DOFs of u_applied (theta_k+1 - theta_k); dt = 1e-4, to
    1e-10 of the work done."""
    s = vscmg_scenario(4, Actuator(u_max=0.05, f_coulomb=0.004),
                       Actuator(u_max=0.2, Omega_max=5.2, f_coulomb=0.03),
                       u_gimbal=-0.2, u_wheel=0.3, duration=2.0, dt=1e-4)
    traj = run(s)
    works = np.sum(traj.u_applied[:-1] * np.diff(traj.theta, axis=0), axis=0)
    dE = traj.E_rot[-1] - traj.E_rot[0]
    ua = traj.u_applied
    assert np.any(ua[:, 1] == -0.03) and np.any(ua[:, 1] == 0.2 - 0.03)  # cut, and accelerating
    assert np.any(traj.theta_dot[:, 0] < 0.0) and np.any(traj.theta_dot[:, 0] > 0.0)
    assert abs(dE - works.sum()) < 1e-10 * np.sum(np.abs(works))


def test_vscmg_stribeck_extension_is_the_wheel_friction_law():
    """With f_static and beta_static (Basilisk's VSCMG has no Stribeck
    friction) a VSCMG part's friction is the reaction-wheel law at every
    stage, nothing folded into the held torque: the run equals the one with
    the parts' law set to the reaction wheel's, bit for bit, and differs
    from the held Coulomb friction of the VSCMG law."""
    stribeck = dict(f_coulomb=0.005, f_static=0.01, beta_static=0.05)
    s = vscmg_scenario(6, Actuator(**stribeck), Actuator(u_max=0.1, **stribeck),
                       u_gimbal=0.02, u_wheel=0.05, gamma_dot=0.0, duration=2.0)
    (chain,) = s.model.chains
    as_wheel = [replace(b, hinge=replace(b.hinge, actuator=replace(b.hinge.actuator,
                                                                    law="reaction_wheel")))
                for b in chain.bodies]
    assert [b.hinge.actuator.law for b in chain.bodies] == ["vscmg_gimbal", "vscmg_wheel"]
    wheel_law = Scenario(Model(s.model.hub, [replace(chain, bodies=as_wheel)]), s.simulation,
                         s.hub_state, name=s.name)
    held = vscmg_scenario(6, Actuator(f_coulomb=0.005), Actuator(u_max=0.1, f_coulomb=0.005),
                          u_gimbal=0.02, u_wheel=0.05, gamma_dot=0.0, duration=2.0)
    a, b, c = run(s), run(wheel_law), run(held)
    assert np.array_equal(states(a), states(b)) and np.array_equal(a.u_applied, b.u_applied)
    assert np.all(a.u_applied[:, 1] == 0.05)
    assert np.max(np.abs(a.theta_dot - c.theta_dot)) > 1e-4


HEAD = """
[simulation]
duration = 0.5
dt = 0.01
[hub]
mass = 100.0
I_Bc_B = [[10.0, 0.0, 0.0], [0.0, 11.0, 0.0], [0.0, 0.0, 12.0]]

[[effector]]
type = "hinged_panel"
name = "panel"
r_HB_B = [0.5, 0.0, 0.0]
mass = 10.0
I_Sc_S = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
d = 0.5
k = 20.0
theta = 0.1
"""

WHEEL = """
[[effector]]
type = "reaction_wheel"
name = "rw"
spin_axis_B = [0.0, 0.6, 0.8]
mass = 5.0
J_s = 0.2
J_t = 0.11
theta_dot = 100.0
u_motor = 0.5
c = 1e-4
u_max = 0.2
u_min = 0.001
Omega_max = 600.0
P_max = 50.0
f_coulomb = 0.002
f_static = 0.004
beta_static = 0.1
"""

VSCMG = """
[[effector]]
type = "vscmg"
name = "cmg"
r_GB_B = [0.3, 0.4, -0.5]
gimbal_axis_B = [0.0, 0.0, 1.0]
spin_axis_B = [1.0, 0.0, 0.0]
wheel_u_max = 0.1
wheel_f_coulomb = 0.001
gimbal_u_max = 0.05
gimbal_Omega_max = 0.5
[effector.gimbal]
u_motor = -0.3
[effector.wheel]
mass = 3.0
J_s = 0.1
J_t = 0.05
theta_dot = 200.0
u_motor = 0.4
"""


def scenario_of(text: str):
    return loader.from_dict(tomllib.loads(text))


def test_file_keys_are_the_actuator():
    s = scenario_of(HEAD + WHEEL + VSCMG)
    hinges = {name: b.hinge for name, b in zip(s.model.dof_names, s.bodies())}
    assert hinges["rw.body[1]"].actuator == Actuator(
        u_max=0.2, u_min=0.001, Omega_max=600.0, P_max=50.0, f_coulomb=0.002, f_static=0.004,
        beta_static=0.1)
    assert hinges["rw.body[1]"].c == 1e-4
    assert hinges["cmg.body[1]"].actuator == Actuator(u_max=0.05, Omega_max=0.5, law="vscmg_gimbal")
    assert hinges["cmg.body[2]"].actuator == Actuator(u_max=0.1, f_coulomb=0.001, law="vscmg_wheel")
    assert hinges["panel.body[1]"].actuator is None
    assert "friction (f_coulomb, f_static)" in s.nonconservative()


def test_u_applied_is_the_limited_command_per_dof(tmp_path):
    """(K, n_total), zero for the panel (no motor), the clamped command for
    the wheel and the gimbal, the command itself where nothing limits it;
    written to and read from the trajectory file."""
    s = scenario_of(HEAD + WHEEL + VSCMG)
    traj = run(s)
    K, n = traj.t.shape[0], s.model.n_total
    assert traj.u_applied.shape == traj.u_command.shape == (K, n)
    cols = {name: i for i, name in enumerate(s.model.dof_names)}
    assert np.all(traj.u_applied[:, cols["panel.body[1]"]] == 0.0)
    assert np.all(traj.u_applied[:, cols["rw.body[1]"]] == 0.2)
    assert np.all(traj.u_command[:, cols["rw.body[1]"]] == 0.5)
    assert np.all(traj.u_applied[:, cols["cmg.body[2]"]] == 0.1 - 0.001)  # the held Coulomb friction
    gimbal = traj.u_applied[:, cols["cmg.body[1]"]]
    rate = traj.theta_dot[:, cols["cmg.body[1]"]]
    assert gimbal[0] == -0.05 and np.all((gimbal == -0.05) | ((gimbal == 0.0) & (rate <= -0.5)))
    traj.save(tmp_path / "t.npz")
    back = load(tmp_path / "t.npz")
    assert np.array_equal(back.u_applied, traj.u_applied)
    assert np.array_equal(back.u_command, traj.u_command)


def test_dopri5_holds_the_limited_torque_per_step():
    """The adaptive integrator applies the same limits; with a command that
    only saturates (the held torque never changes) it meets RK4 at a fine step."""
    kw = dict(u_motor=0.3, Omega=10.0, c=0.002, duration=2.0)
    act = Actuator(u_max=0.1, f_coulomb=0.01)
    fine = run(wheel_scenario(7, act, dt=1e-3, output_dt=0.1, **kw))
    s = wheel_scenario(7, act, dt=1e-3, output_dt=0.1, **kw)
    s = Scenario(s.model, Simulation(duration=2.0, dt=1e-3, output_dt=0.1, integrator="dopri5",
                                     rtol=1e-12, atol=1e-12), s.hub_state, name=s.name)
    adaptive = run(s)
    assert np.max(np.abs(states(fine) - states(adaptive))) < 1e-9
    assert np.all(adaptive.u_applied == 0.1)


@pytest.mark.parametrize("text, where", [
    (WHEEL.replace("u_max = 0.2", "u_max = 0.0"), "rw.u_max"),
    (WHEEL.replace("u_max = 0.2", "Omega_limit_cycle = 0.0"), "rw.Omega_limit_cycle"),
    (WHEEL.replace("u_min = 0.001", "u_min = -1.0"), "rw.u_min"),
    (WHEEL.replace("beta_static = 0.1", ""), "rw.beta_static"),
    (WHEEL.replace("f_static = 0.004", ""), "rw.f_static"),
    (WHEEL.replace("P_max = 50.0", "P_max = \"fast\""), "rw.P_max"),
    (VSCMG.replace("gimbal_u_max = 0.05", "gimbal_u_max = -0.05"), "cmg.gimbal_u_max"),
    (VSCMG.replace("gimbal_u_max = 0.05", "gimbal_umax = 0.05"), "cmg.gimbal_umax"),
])
def test_bad_actuator_keys_name_the_key(text, where):
    with pytest.raises(ModelError) as err:
        scenario_of(HEAD + text)
    assert err.value.where == where
