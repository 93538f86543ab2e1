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


# ---- the compiled call path: the same run as the Python schedule, commands of any form ----------

@pytest.mark.parametrize("integrator", ["rk4", "dopri5"])
def test_compiled_call_path_equals_the_python_schedule(integrator):
    """Without a progress callback the loop goes from call to call in C
    (``Simulator.advance_fsw``); with one, every call comes back to Python's
    schedule (``Pauses.arm``/``act``).  With lock events on a call time and
    between calls, and commands of every kind, both runs are bit-identical."""
    sc = random_scenario(34, (3,), gravity=False, duration=0.5, dt=1e-3, output_dt=0.01, spring=False,
                         integrator=integrator)
    names = sc.model.dof_names
    events = (LockEvent(names[1], 0.2, True), LockEvent(names[1], 0.33, False), LockEvent(names[2], 0.45, True))
    sc = dataclasses.replace(sc, inputs=Inputs(events=events))

    def fsw(t, state):
        k = int(round(t / 0.05))
        L = (0.3 * np.sin(t), -0.2, 0.1 * k)
        forms = [Command(L_B=L), Command(L_B=list(L), u=np.arange(3.0) * t),
                 Command(L_B=np.array(L, dtype=np.float32)), {"F_N": L, "u": {names[0]: t}},
                 Command(F_N=np.array(L).reshape(1, 3), u=[1, 0, k]), None]
        return forms[k % len(forms)]

    fast = run(sc, fsw=fsw, period=0.05)
    slow = run(sc, fsw=fsw, period=0.05, progress=lambda *a: None)
    for key in ("sigma_BN", "omega_BN_B", "theta", "theta_dot", "u_command"):
        assert np.array_equal(getattr(fast, key), getattr(slow, key)), key
    for key in ("L_ext_B", "F_ext_N", "locked"):
        assert np.array_equal(fast.extra[key], slow.extra[key]), key
    assert fast.extra["locked"][-1, 2] and not fast.extra["locked"][-1, 1]
    assert np.abs(fast.extra["L_ext_B"]).max() > 0.1 and np.abs(fast.extra["F_ext_N"]).max() > 0.1


def test_command_forms_are_read_alike():
    """L_B as a tuple, a list, a float64 array, an int list, a float32 array and a
    (1, 3) array: the same run (the first ones read in C, the others by NumPy)."""
    sc = random_scenario(35, (2,), gravity=False, duration=0.2, dt=1e-3, output_dt=0.01)
    runs = [run(sc, fsw=lambda t, s, f=f: Command(L_B=f([1, 0, 2])), period=0.01)
            for f in (tuple, list, lambda v: np.array(v, float), lambda v: v,
                      lambda v: np.array(v, np.float32), lambda v: np.array([v], float))]
    for tr in runs[1:]:
        assert np.array_equal(tr.omega_BN_B, runs[0].omega_BN_B)
    assert np.array_equal(runs[0].extra["L_ext_B"][-1], [1.0, 0.0, 2.0])


def test_the_state_of_a_call_is_its_own():
    """The arrays a call gets are that call's state: kept until the end of the
    run, each equals the trajectory at its time (the next calls do not change it)."""
    sc = random_scenario(36, (2,), gravity=False, duration=0.3, dt=1e-3, output_dt=0.05)
    kept = []
    tr = run(sc, fsw=lambda t, s: kept.append(s), period=0.05)
    assert len(kept) == 6
    for s in kept:
        k = int(np.flatnonzero(np.isclose(tr.t, s.t))[0])
        assert np.array_equal(s.theta, tr.theta[k]) and np.array_equal(s.sigma_BN, tr.sigma_BN[k])
        assert np.array_equal(s.omega_BN_B, tr.omega_BN_B[k]) and np.array_equal(s.theta_dot, tr.theta_dot[k])
        assert s.locked.dtype == bool and not s.locked.any() and s.dof_names == sc.model.dof_names
    assert len({s.t for s in kept}) == 6


def test_bad_command_values_are_one_clear_line():
    sc = random_scenario(37, (2,), gravity=False, duration=0.05, dt=1e-3)
    for cmd, match in ((Command(L_B=(1.0, 2.0)), r"fsw.L_B: expected 3 numbers, got 2"),
                       (Command(F_N=np.zeros(4)), r"fsw.F_N: expected 3 numbers, got 4"),
                       (Command(u=[1.0, 2.0, 3.0]), r"fsw.u: expected 2 motor torques, got 3"),
                       ("torque", r"fsw: the callback returned str, not a Command, dict or None")):
        with pytest.raises(ModelError, match=match) as info:
            run(sc, fsw=lambda t, s, c=cmd: c, period=0.01)
        assert "\n" not in str(info.value)


def test_command_and_state_values():
    import pickle
    c = Command(L_B=(1.0, 2.0, 3.0), locked={"a": True})
    assert c == Command(L_B=(1.0, 2.0, 3.0), locked={"a": True}) and c != Command(L_B=(1.0, 2.0, 3.0))
    assert pickle.loads(pickle.dumps(c)) == c and repr(c) == "Command(L_B=(1.0, 2.0, 3.0), locked={'a': True})"
    with pytest.raises(AttributeError):
        c.L_B = None
    from kanechain.simulation.fsw import FswState
    s = FswState(1.5, [1, 2, 3], [4, 5, 6], [0.1, 0.2, 0.3], [0, 0, 1], [0.5, 0.6], [0.7, 0.8], ("a", "b"),
                 [False, True], {"w.speed": 0.8})
    assert s.t == 1.5 and np.array_equal(s.theta_dot, [0.7, 0.8]) and np.array_equal(s.locked, [False, True])
    assert np.array_equal(s.omega_BN_B, [0, 0, 1]) and s.outputs["w.speed"] == 0.8


def test_a_run_with_flight_software_leaves_no_reference_cycle():
    """The simulator (its output arrays) is freed when the run returns, not at
    the garbage collector's next full pass: no reference cycle through the
    callbacks it holds (a Monte Carlo worker runs thousands)."""
    import gc
    from kanechain.simulation._integrate import Simulator
    sc = random_scenario(38, (2,), gravity=False, duration=0.05, dt=1e-3)
    gc.collect()
    gc.disable()
    try:
        before = sum(isinstance(o, Simulator) for o in gc.get_objects())
        run(sc, fsw=lambda t, s: {"u": {sc.model.dof_names[0]: 1.0}}, period=0.01)
        after = sum(isinstance(o, Simulator) for o in gc.get_objects())
    finally:
        gc.enable()
    assert after == before
