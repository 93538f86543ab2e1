"""Inputs that vary in time (issue 12): motor torque profiles, hub torque and
force profiles (each input's sign and frame in a closed-form case), CSV
tables, and lock/unlock events (momentum kept, the energy lost in closed
form, the locked hinge at rest)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model, ModelError
from kanechain.scenario import HubState, PointB, Scenario, Simulation
from kanechain.scenario.inputs import Inputs, Linear, LockEvent
from kanechain.scenario.loader import from_dict, load
from kanechain.simulation.integrate import build, run

from .support.scenarios import random_scenario

I_HUB = np.diag([300.0, 400.0, 500.0])


def _wheel_scenario(inputs: Inputs, duration=4.0, dt=0.01, locked=False) -> Scenario:
    """A balanced wheel (axial inertia J_s about B's z, CoM at B) on a hub with
    its CoM at B, all at rest: about z, J_s (theta'' + omega_z') = u and
    I_z omega_z' = -u."""
    wheel = Body(mass=4.0, I_Sc_S=np.diag([0.1, 0.1, 0.2]), r_ScS_S=[0, 0, 0], r_SP_P=[0, 0, 0],
                 s_hat_S=[0, 0, 1], where="rw.body[1]", hinge=Hinge(locked=locked))
    model = Model(Hub(100.0, I_HUB), [Chain("rw", [wheel])])
    return Scenario(model=model, simulation=Simulation(duration=duration, dt=dt),
                    hub_state=HubState(translation=PointB([1.0, 2.0, 3.0], [0.0, 0.0, 0.0])),
                    inputs=inputs)


def _integral(prof: Linear, t):
    """Exact integral from 0 of a piecewise-linear profile (trapezoids)."""
    fine = np.union1d(prof.t, t)
    vals = prof(fine)[:, 0]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (vals[1:] + vals[:-1]) * np.diff(fine))])
    return np.interp(t, fine, cum) + prof.values[0, 0] * min(prof.t[0], 0.0)


def test_motor_torque_profile_sign_and_closed_form():
    prof = Linear([0.0, 1.0, 2.5, 3.0], [0.0, 0.4, -0.2, 0.1])
    tr = run(_wheel_scenario(Inputs(motor={"rw.body[1]": prof})))
    u_int = _integral(prof, tr.t)
    # RK4 integrates the piecewise-linear torque exactly when the knots are on the step grid
    np.testing.assert_allclose(tr.omega_BN_B[:, 2], -u_int / I_HUB[2, 2], atol=1e-14)
    np.testing.assert_allclose(tr.theta_dot[:, 0], u_int * (1 / 0.2 + 1 / I_HUB[2, 2]), atol=1e-12)
    np.testing.assert_allclose(tr.u_command[:, 0], prof(tr.t)[:, 0], atol=1e-15)
    assert "motor torque profiles (rw.body[1])" in tr.nonconservative


def test_hub_torque_in_B_and_force_in_N():
    """Hub turned 90 deg about z: a torque along B's x turns it about B's x
    alone (diagonal inertia, at rest), and a force along N's x accelerates B
    along N's x whatever the attitude."""
    L = Linear([0.0, 2.0, 4.0], [[3.0, 0, 0], [-1.0, 0, 0], [0.0, 0, 0]])
    F = Linear([0.0, 1.0, 4.0], [[0.0, 0, 0], [50.0, 0, 0], [50.0, 0, 0]])
    sc = _wheel_scenario(Inputs(hub_torque=L, hub_force=F), locked=True)
    sc = dataclasses.replace(sc, hub_state=HubState(sigma_BN=[0, 0, np.tan(np.pi / 8)],
                                                    translation=PointB([0, 0, 0], [0, 0, 0])))
    tr = run(sc)
    # the locked wheel adds its transverse inertia 0.1 to the hub's about x
    np.testing.assert_allclose(tr.omega_BN_B[:, 0], _integral(Linear(L.t, L.values[:, 0]), tr.t) / 300.1,
                               atol=1e-14)
    np.testing.assert_allclose(tr.omega_BN_B[:, 1:], 0.0, atol=1e-15)
    np.testing.assert_allclose(tr.v_CN_N[:, 0], _integral(Linear(F.t, F.values[:, 0]), tr.t) / 104.0,
                               atol=1e-12)
    np.testing.assert_allclose(tr.v_CN_N[:, 1:], 0.0, atol=1e-13)
    np.testing.assert_allclose(tr.extra["L_ext_B"], L(tr.t), atol=1e-15)
    np.testing.assert_allclose(tr.extra["F_ext_N"], F(tr.t), atol=1e-15)


def test_profiles_evaluated_at_every_stage():
    """Knots off the step grid: the loop still evaluates the torque at each
    stage time (RK4 on a kinked torque: error O(dt^2) at the kink, not the
    O(1) of a sampled-and-held torque)."""
    prof = Linear([0.0, 0.305, 1.0], [0.0, 1.0, 0.0])
    errs = []
    for dt in (0.01, 0.005):
        tr = run(_wheel_scenario(Inputs(motor={"rw.body[1]": prof}), duration=1.0, dt=dt))
        errs.append(abs(tr.omega_BN_B[-1, 2] + _integral(prof, np.array([1.0]))[0] / 500.0))
    assert errs[1] < errs[0] / 3.0 and errs[0] < 1e-7


def _toml(inputs: str) -> dict:
    import tomllib
    return tomllib.loads(f"""
[simulation]
duration = 1.0
dt = 0.01
[hub]
mass = 100.0
I_Bc_B = [[300.0, 0, 0], [0, 400.0, 0], [0, 0, 500.0]]
[[effector]]
name = "rw"
type = "spinning_bodies"
[[effector.body]]
mass = 4.0
I_Sc_S = [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.2]]
r_ScS_S = [0, 0, 0]
r_SP_P = [0, 0, 0]
s_hat_S = [0, 0, 1]
{inputs}
""")


def test_csv_profile_equals_the_inline_one(tmp_path):
    (tmp_path / "u.csv").write_text("# motor torque\nt,u\n0,0\n0.5,0.4\n1.0,-0.2\n")
    a = from_dict(_toml('[[input.motor]]\ndof = "rw.body[1]"\ncsv = "u.csv"'), tmp_path)
    b = from_dict(_toml('[[input.motor]]\ndof = "rw.body[1]"\nt = [0, 0.5, 1.0]\nu = [0, 0.4, -0.2]'))
    np.testing.assert_array_equal(a.inputs.motor["rw.body[1]"].values, b.inputs.motor["rw.body[1]"].values)
    np.testing.assert_array_equal(run(a).theta_dot, run(b).theta_dot)
    (tmp_path / "hub.csv").write_text("t,Lx,Ly,Lz,Fx,Fy,Fz\n0,1,2,3,4,5,6\n1,0,0,0,0,0,0\n")
    c = from_dict(_toml('[input.hub]\ncsv = "hub.csv"'), tmp_path)
    np.testing.assert_array_equal(c.inputs.hub_force.values, [[4, 5, 6], [0, 0, 0]])


@pytest.mark.parametrize("text, where, what", [
    ('[[input.motor]]\ndof = "rw.body[2]"\nt = [0, 1]\nu = [0, 1]', "input.motor.rw.body[2]", "no such hinge"),
    ('[[input.motor]]\ndof = "rw.body[1]"\nt = [0, 1, 1]\nu = [0, 1, 2]', "input.motor[1].t", "increase"),
    ('[[input.motor]]\ndof = "rw.body[1]"\nt = [0, 1]\nu = [0, "a"]', "input.motor[1].u", "array of numbers"),
    ('[[input.motor]]\ndof = "rw.body[1]"\nt = [0, 1]', "input.motor[1].u", "missing"),
    ('[[input.motor]]\ndof = "rw.body[1]"\ncsv = "nope.csv"', "input.motor[1].csv", "cannot read"),
    ('[input.hub]\nt = [0, 1]\nL_B = [1, 2]', "input.hub.L_B", "arrays of 3 numbers"),
    ('[[input.lock]]\ndof = "rw.body[1]"\nt = 0.505\nlocked = true', "input.lock.rw.body[1].t",
     "multiple of dt"),
    ('[[input.lock]]\ndof = "rw.body[1]"\nt = 0.5', "input.lock[1].locked", "missing"),
    ('[input]\nmotors = 1', "input.motors", "unknown key"),
])
def test_bad_inputs_name_the_key(text, where, what, tmp_path):
    with pytest.raises(ModelError) as err:
        from_dict(_toml(text), tmp_path)
    assert where in str(err.value) and what in str(err.value)


def test_bad_csv_names_the_line(tmp_path):
    (tmp_path / "u.csv").write_text("t,u\n0,0\n0.5,x\n")
    with pytest.raises(ModelError, match=r"u.csv, line 3: not a number"):
        from_dict(_toml('[[input.motor]]\ndof = "rw.body[1]"\ncsv = "u.csv"'), tmp_path)
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nduration = 1.0\ndt = 0.1\n[hub]\nmass = 1.0\n'
                    'I_Bc_B = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]\n[input.hub]\nt=[0]\nF_N=[[1,2]]\n')
    with pytest.raises(ModelError, match=r"s.toml.*input.hub.F_N"):
        load(path)


def _momentum(sm, x):
    """Total linear momentum (N) and angular momentum about N's origin (N)."""
    aux = sm.record(0.0, x)[1]
    m = aux[20]
    return m * aux[3:6], aux[11:14] + m * np.cross(aux[0:3], aux[3:6])


def test_lock_event_keeps_momentum_and_stops_the_hinge():
    """Lock hinge 2 of a random general chain at t = 0.2, unlock it at 0.4:
    linear and angular momentum go through both unchanged; the kinetic
    energy drops by 1/2 theta_dot^2 / (e_i^T M^-1 e_i); while locked the hinge
    neither moves nor turns; unlocking changes no rate."""
    sc = random_scenario(21, (3, 2), gravity=False, duration=0.6, dt=1e-3, output_dt=1e-3, spring=False)
    i = 1
    name = sc.model.dof_names[i]
    sc = dataclasses.replace(sc, inputs=Inputs(events=(LockEvent(name, 0.2, True), LockEvent(name, 0.4, False))))
    tr = run(sc)
    sm = build(sc)
    k_lock, k_unlock = 200, 400
    assert tr.t[k_lock] == pytest.approx(0.2) and tr.t[k_unlock] == pytest.approx(0.4)
    locked = tr.extra["locked"][:, i]
    assert not locked[:k_lock].any() and locked[k_lock:k_unlock].all() and not locked[k_unlock:].any()
    assert np.all(tr.theta_dot[k_lock:k_unlock + 1, i] == 0.0)
    assert np.all(tr.theta[k_lock:k_unlock + 1, i] == tr.theta[k_lock, i])
    # momentum: the same before (reintegrated to 0.2 without the event) and after
    free = run(dataclasses.replace(sc, inputs=Inputs(),
                                   simulation=dataclasses.replace(sc.simulation, duration=0.2)))
    x_before = np.concatenate([free.r_BN_N[-1], free.v_BN_N[-1], free.sigma_BN[-1], free.omega_BN_B[-1],
                               free.theta[-1], free.theta_dot[-1]])
    x_after = np.concatenate([tr.r_BN_N[k_lock], tr.v_BN_N[k_lock], tr.sigma_BN[k_lock],
                              tr.omega_BN_B[k_lock], tr.theta[k_lock], tr.theta_dot[k_lock]])
    n = sc.model.n_total
    P0, H0 = _momentum(sm, x_before)
    P1, H1 = _momentum(sm, x_after)
    np.testing.assert_allclose(P1, P0, atol=1e-12 * np.abs(P0).max())
    np.testing.assert_allclose(H1, H0, atol=1e-12 * np.abs(H0).max())
    # positions and angles do not jump (the runs are the same arithmetic up to the event)
    np.testing.assert_array_equal(x_after[:3], x_before[:3])
    np.testing.assert_array_equal(x_after[6:9], x_before[6:9])
    np.testing.assert_array_equal(x_after[12:12 + n], x_before[12:12 + n])
    # energy lost in closed form: response to a unit hinge torque gives e_i^T M^-1 e_i
    base = sm.derivative(0.2, x_before)
    sm.set_commands(u=np.eye(n)[i])
    c_ii = sm.derivative(0.2, x_before)[12 + n + i] - base[12 + n + i]
    dT = 0.5 * x_before[12 + n + i] ** 2 / c_ii
    E0, E1 = free.E_rot[-1] + 0.5 * free.m_sc * free.v_CN_N[-1] @ free.v_CN_N[-1], \
        tr.E_rot[k_lock] + 0.5 * tr.m_sc * tr.v_CN_N[k_lock] @ tr.v_CN_N[k_lock]
    assert dT > 1e-4 * E0
    assert E0 - E1 == pytest.approx(dT, rel=1e-9)
    # while locked, and after unlocking, the motion conserves everything again
    for lo, hi in ((k_lock, k_unlock), (k_unlock, len(tr.t) - 1)):
        assert abs(tr.E_rot[hi] - tr.E_rot[lo]) < 1e-10 * abs(tr.E_rot[lo])
        np.testing.assert_allclose(tr.H_rot_N[hi], tr.H_rot_N[lo], atol=1e-10 * np.abs(tr.H_rot_N[lo]).max())
    # unlocking: the rates continue (the hinge starts free at rest)
    assert tr.theta_dot[k_unlock, i] == 0.0 and tr.theta_dot[k_unlock + 1, i] != 0.0
