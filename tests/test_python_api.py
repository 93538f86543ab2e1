"""The public Python API (`import kanechain as kc`) and docs/python-api.md.

The example of the doc is run exactly as written (the code block is read
from the file, so the doc and the test cannot diverge), and its physics is
checked against closed forms: each balanced wheel's absolute spin obeys
J_s d(omega_BN . s + Omega)/dt = u_motor exactly, the motors are internal
(H_rot_N constant, E_rot grows by their work u (theta - theta_0)), and
gravity acts at C (a circular Kepler orbit, E_orb and H_orb_N constant).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

import kanechain as kc

DOC = Path(__file__).resolve().parents[1] / "docs" / "python-api.md"
MU, RADIUS = 3.986004415e14, 7000e3


def example_code() -> str:
    text = DOC.read_text(encoding="utf-8")
    return re.search(r"## Example\n.*?```python\n(.*?)```", text, re.S).group(1)


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    """Run the doc's example in a fresh folder; its namespace and that folder."""
    folder = tmp_path_factory.mktemp("api")
    here = Path.cwd()
    namespace: dict = {}
    try:
        os.chdir(folder)
        exec(compile(example_code(), str(DOC), "exec"), namespace)
    finally:
        os.chdir(here)
    return namespace, folder


def test_the_example_fits_in_25_lines():
    lines = example_code().strip("\n").splitlines()
    assert len(lines) <= 25, len(lines)


def test_public_names():
    for name in ("load", "simulate", "Trajectory", "Hub", "Body", "Chain", "Scenario", "components",
                 "Hinge", "Model", "Simulation", "HubState", "Orbit", "Gravity", "load_trajectory"):
        assert hasattr(kc, name), name
    assert set(kc.__all__) <= set(dir(kc))
    assert callable(kc.components.reaction_wheel) and callable(kc.components.robotic_arm)


def test_the_example_builds_what_the_doc_says(example):
    ns, _ = example
    scenario, traj = ns["scenario"], ns["traj"]
    assert isinstance(scenario, kc.Scenario) and isinstance(traj, kc.Trajectory)
    names = list(traj.dof_names)
    assert names[:3] == ["rw1.body[1]", "rw2.body[1]", "rw3.body[1]"]
    assert names[3:] == [f"arm.body[{i}]" for i in range(1, 5)]  # two links, two axes each
    axes = [b.dcm_S0P[0] for ch in scenario.model.chains[:3] for b in ch.bodies]  # each wheel's spin axis in B
    np.testing.assert_allclose(np.array(axes) @ np.array(axes).T, np.eye(3), atol=1e-15)
    assert scenario.hub_state.translation.a == RADIUS and scenario.hub_state.translation.e == 0.0
    assert traj.t[-1] == 60.0


def test_wheel_speeds_follow_the_motor_torque(example):
    """Omega(t) = Omega(0) + u t / J_s - (omega_BN(t) - omega_BN(0)) . s for a balanced
    wheel on axis s (here the B axes, so the hub rate component is a column)."""
    ns, _ = example
    traj, wheels = ns["traj"], ns["wheels"]
    u = np.array([w.bodies[0].hinge.u_motor for w in wheels])
    J_s = np.array([w.bodies[0].I_Sc_S[0, 0] for w in wheels])
    assert np.all(u > 0) and np.all(traj.theta_dot[0, :3] == 0.0)  # spun up from rest
    expected = u * traj.t[:, None] / J_s - (traj.omega_BN_B - traj.omega_BN_B[0])
    np.testing.assert_allclose(traj.theta_dot[:, :3], expected, rtol=0, atol=1e-11)  # measured 3.6e-14
    assert np.all(traj.theta_dot[-1, :3] > 7.0)  # the motors did spin them up (7.5, 15, 22.5 rad/s)


def test_momentum_and_orbit_are_conserved(example):
    ns, _ = example
    traj = ns["traj"]
    assert traj.nonconservative == ("motor torque (u_motor)",)

    def rel(a):
        a = np.atleast_2d(np.asarray(a).T).T
        return np.max(np.linalg.norm(a - a[0], axis=1)) / np.linalg.norm(a[0])

    assert rel(traj.H_rot_N) < 1e-12  # measured 4.8e-15: the motors are internal
    assert rel(traj.H_orb_N) < 1e-12 and rel(traj.E_orb) < 1e-12  # measured 4e-15, 8e-15
    # E_rot grows by the motors' work, exactly u (theta - theta_0) for constant torques
    u = np.array([w.bodies[0].hinge.u_motor for w in ns["wheels"]])
    work = (traj.theta[:, :3] - traj.theta[0, :3]) @ u
    assert work[-1] > 30.0
    np.testing.assert_allclose(traj.E_rot - traj.E_rot[0], work, rtol=0, atol=1e-12 * work[-1])  # 3e-15
    # gravity at C: a circular orbit of 7000 km
    np.testing.assert_allclose(np.linalg.norm(traj.r_CN_N, axis=1), RADIUS, rtol=1e-13)
    np.testing.assert_allclose(np.linalg.norm(traj.v_CN_N, axis=1), np.sqrt(MU / RADIUS), rtol=1e-13)


def test_the_written_files_hold_the_trajectory(example):
    ns, folder = example
    traj = ns["traj"]
    back = kc.load_trajectory(folder / "example.npz")
    for key in ("t", "theta", "theta_dot", "omega_BN_B", "H_rot_N", "E_rot"):
        np.testing.assert_array_equal(getattr(back, key), getattr(traj, key))
    with open(folder / "example.csv", encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    table = np.loadtxt(folder / "example.csv", delimiter=",", skiprows=1)
    assert table.shape == (len(traj.t), len(header))
    column = {name: table[:, j] for j, name in enumerate(header)}
    np.testing.assert_array_equal(column["t"], traj.t)
    np.testing.assert_array_equal(column["omega_BN_B[3]"], traj.omega_BN_B[:, 2])
    np.testing.assert_array_equal(column["theta_dot(rw2.body[1])"], traj.theta_dot[:, 1])
    np.testing.assert_array_equal(column["theta(arm.body[4])"], traj.theta[:, 6])
    np.testing.assert_array_equal(column["E_rot"], traj.E_rot)


def test_load_reads_a_scenario_file():
    scenario = kc.load(Path(__file__).resolve().parents[1] / "scenarios" / "robotic_arm.toml")
    assert isinstance(scenario, kc.Scenario)
    assert list(scenario.model.dof_names) == [f"arm.body[{i}]" for i in range(1, 5)]
