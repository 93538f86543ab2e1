"""[output] (issue 12): per-body states and hinge reaction loads in
trajectories, against computations from the recorded state outside the
kernel: Pinocchio's forward kinematics (frames, velocities) and its RNEA
(the spatial force each joint transmits, from Pinocchio's own ABA
accelerations), and a free-body balance of the hub; component outputs
against closed forms."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from kanechain.attitude import dcm_to_mrp_rows, mrp_to_dcm_rows
from kanechain.derivation.reference import mrp_to_dcm, tilde
from kanechain.scenario.outputs import EndEffectorOutput, Output, PanelOutput, Sun, WheelOutput
from kanechain.simulation.integrate import build, run

from .support.pinocchio_model import pinocchio_inputs, to_pinocchio
from .support.scenarios import random_scenario


def _hinge_torques(sc, tr, k):
    """u = u_motor - k (theta - theta_ref) - c (theta_dot - theta_dot_ref) at row k."""
    bodies = sc.bodies()
    um = np.array([b.hinge.u_motor for b in bodies])
    kk = np.array([b.hinge.k for b in bodies])
    cc = np.array([b.hinge.c for b in bodies])
    return (um - kk * (tr.theta[k] - tr.theta_ref[k]) - cc * (tr.theta_dot[k] - tr.theta_dot_ref[k]))


@pytest.fixture(scope="module")
def general_run():
    sc = random_scenario(11, (3, 2), gravity=True, duration=0.3, dt=1e-3, output_dt=0.1, inputs=True)
    sc = dataclasses.replace(sc, output=Output(bodies="all", hinge_loads=True))
    return sc, run(sc)


def test_mrp_rows_against_the_one_row_form():
    rng = np.random.default_rng(5)
    s = rng.uniform(-0.57, 0.57, (200, 3))
    C = mrp_to_dcm_rows(s)
    for k in range(200):
        np.testing.assert_allclose(C[k], mrp_to_dcm(s[k]), atol=1e-15)
    np.testing.assert_allclose(dcm_to_mrp_rows(C), s, atol=1e-14)


def test_body_states_against_pinocchio_forward_kinematics(general_run):
    sc, tr = general_run
    pm = to_pinocchio(sc.model, exact_axes=False)
    data = pm.createData()
    bodies = sc.bodies()
    e = tr.extra
    assert e["r_SN_N"].shape == (len(tr.t), sc.model.n_total, 3)
    assert list(e["output_bodies"]) == list(sc.model.dof_names)
    for k in range(len(tr.t)):
        BN = mrp_to_dcm(tr.sigma_BN[k])
        inp = pinocchio_inputs(pm, tr.omega_BN_B[k], tr.theta[k], tr.theta_dot[k], np.zeros(5),
                               np.zeros(3), np.zeros(3), v_BN_B=BN @ tr.v_BN_N[k],
                               sigma_BN=tr.sigma_BN[k], r_BN_N=tr.r_BN_N[k])
        pin.forwardKinematics(pm, data, inp.q, inp.v)
        for i, body in enumerate(bodies):
            M = data.oMi[i + 2]               # universe, hub, then the bodies in order
            # relative to B (7e6 m away: the absolute positions agree to their last bit)
            r_B = tr.r_BN_N[k]
            np.testing.assert_allclose(e["r_SN_N"][k, i] - r_B, M.translation - r_B, rtol=0, atol=1e-8)
            np.testing.assert_allclose(e["r_ScN_N"][k, i] - r_B, M.act(body.r_ScS_S) - r_B, rtol=0, atol=1e-8)
            np.testing.assert_allclose(mrp_to_dcm(e["sigma_SN"][k, i]), M.rotation.T, atol=1e-13)
            np.testing.assert_allclose(e["omega_SN_S"][k, i], data.v[i + 2].angular, atol=1e-13)
    assert np.all(np.linalg.norm(e["sigma_SN"], axis=-1) <= 1.0)


def test_hinge_loads_against_pinocchio_rnea(general_run):
    """Pinocchio's ABA gives the accelerations from the recorded state and
    hinge torques; its RNEA then gives the force each joint transmits to its
    subtree (data.f, joint frame, about the joint origin = S_i).  The loads do
    not depend on the position and velocity of B (Galilean invariance), so
    Pinocchio gets B at rest at N: its spatial form would otherwise cancel
    the ~1e3 m/s^2 of omega x v_B at orbital speed."""
    sc, tr = general_run
    pm = to_pinocchio(sc.model, exact_axes=False)
    data = pm.createData()
    e = tr.extra
    n = sc.model.n_total
    for k in range(len(tr.t)):
        u = _hinge_torques(sc, tr, k)
        inp = pinocchio_inputs(pm, tr.omega_BN_B[k], tr.theta[k], tr.theta_dot[k], u, np.zeros(3),
                               np.zeros(3), sigma_BN=tr.sigma_BN[k])
        ddq = pin.aba(pm, data, inp.q, inp.v, inp.tau, inp.fext)
        tau = pin.rnea(pm, data, inp.q, inp.v, ddq)
        np.testing.assert_allclose(tau[6:], u, atol=1e-9)
        scale = max(1.0, max(np.abs(data.f[j].vector).max() for j in range(2, n + 2)))
        for i in range(n):
            np.testing.assert_allclose(e["F_hinge_S"][k, i], data.f[i + 2].linear, rtol=0, atol=1e-10 * scale)
            np.testing.assert_allclose(e["L_hinge_S"][k, i], data.f[i + 2].angular, rtol=0, atol=1e-10 * scale)


def test_hinge_loads_balance_the_hub(general_run):
    """Free body of the hub: the loads of the chains' first hinges, reversed,
    plus the external ones, give the hub's own Newton-Euler equations with the
    loop's accelerations (non-gravitational: gravity is uniform)."""
    _hub_balance(*general_run)


def test_hinge_loads_with_the_gravity_gradient_balance_the_hub():
    """The same free body with ``[gravity] gradient = true``: each body's
    gravity beyond the uniform field (its own position and inertia) loads the
    hinges inboard of it, and the hub's own share acts on the hub (the oracle's
    MacCullagh force and torque, written here: minus the gradient of the
    potential by central differences, and 3 mu / R^3 (R_hat x I R_hat)).  The
    chains' shares reach the first hinges with 1e4 times the balance's
    tolerance, so leaving them out fails."""
    sc = random_scenario(12, (3, 2), gravity=True, duration=0.3, dt=1e-3, output_dt=0.1, inputs=True)
    sc = dataclasses.replace(sc, gravity=dataclasses.replace(sc.gravity, gradient=True),
                             output=Output(bodies="all", hinge_loads=True))
    tr = run(sc)
    sm = build(sc)
    X = np.hstack([tr.r_BN_N, tr.v_BN_N, tr.sigma_BN, tr.omega_BN_B, tr.theta, tr.theta_dot])
    chain_share = np.abs(sm.gravity_parts(X)[:, :, 0:3].sum(axis=1)).max()
    tol = _hub_balance(sc, tr, hub_gravity=_hub_gravity_gradient)
    assert chain_share > 1e4 * tol


def _hub_gravity_gradient(sc, tr, k):
    """(F, L about the hub's CoM) of the hub's gravity beyond the uniform field at C, B
    components: MacCullagh's V = -mu m / R - mu / (2 R^3) (tr I - 3 R^T I R / R^2)."""
    hub, mu = sc.model.hub, sc.gravity.mu
    BN = mrp_to_dcm(tr.sigma_BN[k])
    R = BN @ tr.r_BN_N[k] + hub.r_BcB_B                     # from the attracting body to the hub's CoM
    I = hub.I_Bc_B

    def V2(R):                                               # the inertia term
        r = np.linalg.norm(R)
        return -mu / (2 * r ** 3) * (np.trace(I) - 3 * R @ I @ R / r ** 2)

    h = 1e-6 * np.linalg.norm(R)
    F_2 = -np.array([(V2(R + h * e) - V2(R - h * e)) / (2 * h) for e in np.eye(3)])
    r_C = BN @ tr.r_CN_N[k]
    F_pm = -mu * hub.mass * (R / np.linalg.norm(R) ** 3 - r_C / np.linalg.norm(r_C) ** 3)
    u = R / np.linalg.norm(R)
    return F_pm + F_2, 3 * mu / np.linalg.norm(R) ** 3 * np.cross(u, I @ u)


def _hub_balance(sc, tr, hub_gravity=None) -> float:
    """Assert the hub's Newton-Euler equations from the first hinges' loads; ``hub_gravity(sc,
    tr, k)`` the hub's gravity beyond the uniform field (F at its CoM, L about it, B
    components).  Returns the largest tolerance used (N or N m)."""
    sm = build(sc)
    hub = sc.model.hub
    n = sc.model.n_total
    first = np.cumsum([0] + [c.n for c in sc.model.chains])[:-1]
    I_B = hub.I_Bc_B - hub.mass * tilde(hub.r_BcB_B) @ tilde(hub.r_BcB_B)
    e = tr.extra
    mu = sc.gravity.mu
    tol = 0.0
    for k in range(len(tr.t)):
        x = np.concatenate([tr.r_BN_N[k], tr.v_BN_N[k], tr.sigma_BN[k], tr.omega_BN_B[k],
                            tr.theta[k], tr.theta_dot[k]])
        xdot = sm.derivative(tr.t[k], x)
        BN = mrp_to_dcm(tr.sigma_BN[k])
        g_N = -mu * tr.r_CN_N[k] / np.linalg.norm(tr.r_CN_N[k]) ** 3
        a_B = BN @ (xdot[3:6] - g_N)
        w, wd = tr.omega_BN_B[k], xdot[9:12]
        F, L = np.zeros(3), np.zeros(3)
        c = hub.r_BcB_B
        if hub_gravity is not None:
            F_g, L_g = hub_gravity(sc, tr, k)
            F, L = F + F_g, L + L_g + np.cross(c, F_g)
        for i in first:
            S_to_B = _dcm_BS(sc, tr, k, i)
            r_S = BN @ (e["r_SN_N"][k, i] - tr.r_BN_N[k])
            f_B, l_B = S_to_B @ e["F_hinge_S"][k, i], S_to_B @ e["L_hinge_S"][k, i]
            F -= f_B
            L -= l_B + np.cross(r_S, f_B)
        tol_F, tol_L = 1e-9 * max(1.0, np.abs(F).max()), 1e-9 * max(1.0, np.abs(L).max())
        np.testing.assert_allclose(F, hub.mass * (a_B + np.cross(wd, c) + np.cross(w, np.cross(w, c))),
                                   rtol=0, atol=tol_F)
        np.testing.assert_allclose(L, I_B @ wd + np.cross(w, I_B @ w) + hub.mass * np.cross(c, a_B),
                                   rtol=0, atol=tol_L)
        tol = max(tol, tol_F, tol_L)
    assert n > 0
    return tol


def _dcm_BS(sc, tr, k, i):
    """[B S_i] from the recorded attitudes: [B N][N S_i]."""
    return mrp_to_dcm(tr.sigma_BN[k]) @ mrp_to_dcm(tr.extra["sigma_SN"][k, i]).T


def test_no_output_writes_nothing_new():
    sc = random_scenario(12, (2,), gravity=False, duration=0.05, dt=1e-3)
    assert run(sc).extra == {}


def test_selected_bodies_only():
    sc = random_scenario(13, (3, 2), gravity=False, duration=0.05, dt=1e-3, output_dt=0.01)
    names = sc.model.dof_names
    sel = (names[4], names[1])
    tr_all = run(dataclasses.replace(sc, output=Output(bodies="all")))
    tr = run(dataclasses.replace(sc, output=Output(bodies=sel)))
    assert tr.extra["r_SN_N"].shape == (6, 2, 3)
    assert list(tr.extra["output_bodies"]) == list(sel)
    np.testing.assert_array_equal(tr.extra["sigma_SN"], tr_all.extra["sigma_SN"][:, [4, 1]])
    np.testing.assert_array_equal(tr.theta, tr_all.theta)  # outputs do not touch the motion


def test_component_outputs_closed_forms():
    """Wheel speed/rpm/power, end-effector pose and velocity and a panel's
    normal and Sun incidence, against forms from the recorded state."""
    sc = random_scenario(14, (3, 2), gravity=False, duration=0.2, dt=1e-3, output_dt=0.05, inputs=True)
    names = sc.model.dof_names
    point = np.array([0.3, -0.2, 0.5])
    out = Output(wheels=(WheelOutput("w", names[3]),),
                 end_effectors=(EndEffectorOutput("tip", "chain1", point),),
                 panels=(PanelOutput("p", names[4], [0.0, 0.0, 2.0]),),
                 sun=Sun(direction_N=[1.0, 1.0, 0.0]), bodies="all")
    tr = run(dataclasses.replace(sc, output=out))
    e = tr.extra
    b3 = sc.bodies()[3]
    np.testing.assert_array_equal(e["w.speed"], tr.theta_dot[:, 3])
    np.testing.assert_allclose(e["w.rpm"], tr.theta_dot[:, 3] * 60 / (2 * np.pi), rtol=1e-15)
    np.testing.assert_allclose(e["w.power"], b3.hinge.u_motor * tr.theta_dot[:, 3], rtol=1e-15)
    # the tip: r_E = r_S + [N S] point; its velocity by differentiating the position spline
    NS = np.swapaxes(mrp_to_dcm_rows(e["sigma_SN"][:, 2]), -1, -2)
    r_E = e["r_SN_N"][:, 2] + np.einsum("kab,b->ka", NS, point)
    np.testing.assert_allclose(e["tip.r_EN_N"], r_E, atol=1e-12)
    np.testing.assert_array_equal(e["tip.sigma_EN"], e["sigma_SN"][:, 2])
    fine = run(dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, output_dt=1e-3),
                                   output=out))
    h = 1e-3
    v_fd = (fine.extra["tip.r_EN_N"][2:] - fine.extra["tip.r_EN_N"][:-2]) / (2 * h)
    np.testing.assert_allclose(fine.extra["tip.v_EN_N"][1:-1], v_fd, atol=1e-5)
    n_N = np.einsum("kab,b->ka", np.swapaxes(mrp_to_dcm_rows(e["sigma_SN"][:, 4]), -1, -2), [0, 0, 1.0])
    np.testing.assert_allclose(e["p.n_N"], n_N, atol=1e-15)
    np.testing.assert_allclose(np.cos(e["p.sun_incidence"]), n_N @ (np.array([1, 1, 0]) / np.sqrt(2)),
                               atol=1e-14)


_FILE = """
[simulation]
duration = 0.1
dt = 0.01
[hub]
mass = 100.0
I_Bc_B = [[300.0, 0, 0], [0, 400.0, 0], [0, 0, 500.0]]
[[effector]]
name = "rw"
type = "reaction_wheel"
mass = 4.0
J_s = 0.2
J_t = 0.1
spin_axis_B = [0, 0, 1]
theta_dot = 10.0
u_motor = 0.01
{extra}
"""


def test_output_tables_from_a_file(tmp_path):
    import tomllib
    from kanechain.scenario.loader import from_dict
    sc = from_dict(tomllib.loads(_FILE.format(extra="""
[output]
bodies = ["rw.body[1]"]
hinge_loads = true
[[output.wheel]]
dof = "rw.body[1]"
[[output.panel]]
dof = "rw.body[1]"
normal_S = [1, 0, 0]
name = "disc"
[[output.end_effector]]
chain = "rw"
point_S = [0.1, 0, 0]
name = "rim"
[sun]
r_SunN_N = [1.0e11, 0, 0]
""")))
    tr = run(sc)
    e = tr.extra
    assert e["r_SN_N"].shape == (11, 1, 3)
    np.testing.assert_allclose(e["rw.power"], 0.01 * tr.theta_dot[:, 0], rtol=1e-15)
    # the hinge's own torque is the axial component of its load: the motor's 0.01 N m
    s_hat = sc.bodies()[0].s_hat_S
    np.testing.assert_allclose(e["L_hinge_S"][:, 0] @ s_hat, 0.01, rtol=1e-12)
    assert set(e) >= {"disc.n_N", "disc.sun_incidence", "rim.r_EN_N", "rim.v_EN_N"}


@pytest.mark.parametrize("extra, where, what", [
    ('[output]\nbodies = "some"', "output.bodies", '"all" or an array'),
    ('[output]\nbodies = ["rw.body[2]"]', "output.bodies", "no such body"),
    ('[output]\nhinge_loads = true', "output.hinge_loads", "give bodies too"),
    ('[output]\n[[output.wheel]]\ndof = "x.body[1]"', "output.x.dof", "no such body"),
    ('[output]\n[[output.end_effector]]\nchain = "rw"', "output.end_effector[1].point_S", "missing"),
    ('[output]\n[[output.panel]]\ndof = "rw.body[1]"\nnormal_S = [0, 0, 0]', "normal_S", "nonzero"),
    ('[sun]\ndirection_N = [1, 0, 0]', "sun", "no [output]"),
    ('[output]\n[sun]\ndirection_N = [1, 0, 0]\nr_SunN_N = [1, 0, 0]', "sun", "one of them"),
    ('[output]\nbodys = "all"', "output.bodys", "unknown key"),
])
def test_bad_output_tables_name_the_key(extra, where, what):
    import tomllib
    from kanechain.derivation.model import ModelError
    from kanechain.scenario.loader import from_dict
    with pytest.raises(ModelError) as err:
        from_dict(tomllib.loads(_FILE.format(extra=extra)))
    assert where in str(err.value) and what in str(err.value)


def test_interface_trajectory_keys_are_documented():
    """Every key a run with every output and input writes is in the format
    reference (docs/scenario-format.md, 'Trajectory keys of the interface
    layer'), component keys under their <name>. prefix."""
    import re

    from kanechain.scenario.inputs import Inputs, Linear, LockEvent
    from .support import ROOT
    sc = random_scenario(15, (3, 2), gravity=False, duration=0.04, dt=1e-3, output_dt=0.01, spring=False)
    names = sc.model.dof_names
    out = Output(bodies="all", hinge_loads=True, wheels=(WheelOutput("w", names[3]),),
                 end_effectors=(EndEffectorOutput("tip", "chain1", [0, 0, 1]),),
                 panels=(PanelOutput("p", names[4], [0.0, 0.0, 1.0]),), sun=Sun(direction_N=[1, 0, 0]))
    inputs = Inputs(hub_torque=Linear([0, 1], [[0, 0, 0], [1, 0, 0]]),
                    events=(LockEvent(names[0], 0.02, True),))
    tr = run(dataclasses.replace(sc, output=out, inputs=inputs))
    text = (ROOT / "docs" / "scenario-format.md").read_text(encoding="utf-8")
    body = text.split("### Trajectory keys of the interface layer", 1)[1].split("\n## ", 1)[0]
    documented = set(re.findall(r"^\| `([^`]+)`", body, flags=re.M)) | set(
        re.findall(r"`(<name>\.[A-Za-z_]+)`", body))
    for key in tr.extra:
        name = re.sub(r"^(w|tip|p)\.", "<name>.", key)
        assert name in documented, f"{key} is not documented"
