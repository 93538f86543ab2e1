"""The flight-software loop (issue 12): run(scenario, fsw=callback, period=dt_c)
with zero-order-held commands, and the joint-space tracking controller."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kanechain.derivation.model import ModelError
from kanechain.joint_tracking import tracking_setup
from kanechain.scenario.controller import MrpPD, torque
from kanechain.scenario.inputs import Inputs, LockEvent
from kanechain.scenario.loader import load
from kanechain.scenario.outputs import Output, WheelOutput
from kanechain.simulation.fsw import Command
from kanechain.simulation.integrate import run

from .support import ROOT
from .support.scenarios import random_scenario

SIGMA_RN = np.array([0.1, -0.2, 0.3])


@pytest.mark.parametrize("integrator", ["rk4", "dopri5", "implicit"])
def test_held_hub_torque_equals_the_built_in_sampled_controller(integrator):
    """The MRP PD written as Python flight software at period 0.05 s moves the
    spacecraft as the compiled loop's own sampled-and-held controller."""
    sc = random_scenario(31, (3, 2), gravity=True, duration=0.5, dt=1e-3, output_dt=0.01,
                         inputs=True, integrator=integrator)
    K, P = 40.0, 120.0
    builtin = run(dataclasses.replace(sc, controller=MrpPD(sigma_RN=SIGMA_RN, K=K, P=P, period=0.05)))
    calls = []

    def fsw(t, state):
        calls.append(t)
        return Command(L_B=torque(state.sigma_BN, state.omega_BN_B, SIGMA_RN, K, P))

    import kanechain as kc
    tr = kc.simulate(sc, fsw=fsw, period=0.05)         # the public entry point
    np.testing.assert_allclose(calls, np.arange(10) * 0.05, atol=1e-12)
    for key in ("sigma_BN", "omega_BN_B", "theta", "theta_dot", "r_BN_N"):
        np.testing.assert_allclose(getattr(tr, key), getattr(builtin, key), rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(getattr(builtin, key)).max()))
    # (the built-in controller samples once more at the end; the callback is not called there)
    np.testing.assert_allclose(tr.extra["L_ext_B"][:-1], builtin.L_ctrl_B[:-1], atol=1e-9)


def test_motor_commands_locks_and_outputs_reach_the_callback():
    """Motor torques commanded by name are held until the next call; a lock
    from the callback stops the hinge; the callback sees the component
    outputs at its own time."""
    sc = random_scenario(32, (2,), gravity=False, duration=0.4, dt=1e-3, output_dt=0.01, spring=False)
    names = sc.model.dof_names
    sc = dataclasses.replace(sc, output=Output(wheels=(WheelOutput("w", names[0]),)))
    seen = []

    def fsw(t, state):
        seen.append((t, state.outputs["w.speed"], state.theta_dot[0]))
        if t < 0.2 - 1e-9:
            return {"u": {names[0]: 2.0 * (t + 0.1)}}
        return {"locked": {names[1]: True}, "u": {names[0]: 0.0}}

    tr = run(sc, fsw=fsw, period=0.1)
    assert [round(s[0], 9) for s in seen] == [0.0, 0.1, 0.2, 0.3]
    for _, speed, rate in seen:
        assert speed == rate
    k = np.searchsorted(tr.t, [0.0, 0.1, 0.2, 0.3] , side="left")
    u = tr.u_command[:, 0]
    assert np.all(u[k[0]:k[1]] == pytest.approx(0.2)) and np.all(u[k[1]:k[2]] == pytest.approx(0.4))
    assert np.all(u[k[2]:] == 0.0)
    assert np.all(tr.theta_dot[k[2]:, 1] == 0.0) and tr.extra["locked"][k[2]:, 1].all()
    assert not tr.extra["locked"][:k[2], 1].any()


def test_fsw_errors_are_one_clear_line():
    sc = random_scenario(33, (2,), gravity=False, duration=0.1, dt=1e-3)
    with pytest.raises(ModelError, match="period: 0.0105 is not a multiple of dt"):
        run(sc, fsw=lambda t, s: None, period=0.0105)
    with pytest.raises(ModelError, match=r"fsw.u: no such hinge 'nope'"):
        run(sc, fsw=lambda t, s: {"u": {"nope": 1.0}}, period=0.01)
    with pytest.raises(ModelError, match=r"fsw.torque: unknown command"):
        run(sc, fsw=lambda t, s: {"torque": 1.0}, period=0.01)


def _free_arm(dt: float):
    """The paper's arm with k = c = 0 hinges; its reference profiles go to the controller."""
    sc = load(ROOT / "scenarios" / "robotic_arm.toml")
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, dt=dt))


def test_joint_tracking_follows_the_paper_arm_profile():
    """Closed loop at 5 Hz (the scenario's dt = 0.2 s): the arm tracks the
    paper's smoothed bang-bang profiles to better than 1e-3 deg all along
    (measured 2.6e-4 deg); Basilisk's hub-held form with the same gains
    leaves the hub's reaction to the PD (measured 1.0e-2 deg)."""
    errors = {}
    for hub in ("free", "held"):
        sc, ctl = tracking_setup(_free_arm(0.2), "arm", K=1.0, P=2.0, hub=hub)
        assert all(b.hinge.k == 0.0 and b.hinge.c == 0.0 for b in sc.bodies()) and not sc.profiles
        tr = run(sc, fsw=ctl, period=0.2)
        ref = np.array([ctl.reference(t)[0] for t in tr.t])
        errors[hub] = np.degrees(np.abs(tr.theta - ref).max())
    assert errors["free"] < 1e-3
    assert errors["held"] > 10 * errors["free"]
    np.testing.assert_allclose(np.degrees(tr.theta[-1]), [-30.0, 45.0, 90.0, -20.0], atol=1e-3)


def test_joint_tracking_reference_derivatives():
    """The controller's reference rate and acceleration are the derivatives of
    its angle (central differences)."""
    _, ctl = tracking_setup(_free_arm(0.2), "arm", K=1.0, P=2.0)
    h = 1e-4
    for t in (3.0, 11.0, 25.0, 70.0):
        th_m, th_p = ctl.reference(t - h)[0], ctl.reference(t + h)[0]
        _, rate, acc = ctl.reference(t)
        np.testing.assert_allclose(rate, (th_p - th_m) / (2 * h), atol=1e-9)
        np.testing.assert_allclose(acc, (ctl.reference(t + h)[1] - ctl.reference(t - h)[1]) / (2 * h),
                                   atol=1e-9)


def test_example_script_runs(tmp_path, capsys):
    """scenarios/fsw_joint_tracking.py: the example runs and writes its figure."""
    import runpy
    mod = runpy.run_path(str(ROOT / "scenarios" / "fsw_joint_tracking.py"))
    assert mod["main"](["--out", str(tmp_path)]) == 0
    assert (tmp_path / "fsw_joint_tracking.png").stat().st_size > 0
    errors = [float(line.split()[-2]) for line in capsys.readouterr().out.splitlines() if "deg" in line]
    assert len(errors) == 4 and max(errors) < 1e-3
