"""`kanechain linearize` and kanechain.analysis.linearize (docs/linearize.md).

The Jacobian itself is proven in test_sim_jacobian.py; here: the model's
rows and columns and their selection, the operating point at a time, the
closed forms of a rigid hub, the exports, LIN.npz, the command's misuse,
and the doc's LQR example, run as written and checked against the linear
model's own sampled-data prediction (the nonlinear closed loop departs from
it by the square of the initial error).
"""

from __future__ import annotations

import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import kanechain as kc
from kanechain.analysis import linearize as linear
from kanechain.analysis.jacobian import jacobian
from kanechain.cli import main
from kanechain.derivation.model import ModelError

from tests.support.scenarios import random_scenario

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "linearize.md"
PANEL = ROOT / "scenarios" / "flexible_panel.toml"


def example_code() -> str:
    return re.search(r"## Example: .*?```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S).group(1)


def run_example(code: str) -> dict:
    here, namespace = Path.cwd(), {}
    try:
        os.chdir(ROOT)
        exec(compile(code, str(DOC), "exec"), namespace)
    finally:
        os.chdir(here)
    return namespace


def rigid_hub(sigma=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)) -> kc.Scenario:
    I = np.array([[40.0, 2.0, -1.0], [2.0, 30.0, 0.5], [-1.0, 0.5, 25.0]])
    return kc.Scenario(model=kc.Model(kc.Hub(mass=80.0, I_Bc_B=I, r_BcB_B=[0.0, 0.0, 0.0]), []),
                       simulation=kc.Simulation(duration=10.0, dt=0.01, output_dt=1.0),
                       hub_state=kc.HubState(sigma_BN=sigma, omega_BN_B=omega))


def test_rigid_hub_closed_forms():
    """At rest: d sigma_dot / d omega = I/4 (the MRP kinematics at sigma = 0),
    d omega_dot / d L_B = I_Bc^-1, d v_dot / d F_N = 1/m, nothing else."""
    s = rigid_hub()
    lin = linear.linearize(s)
    idx = lambda pat: linear.select(lin.state_names, [pat], "states")  # noqa: E731
    ins = lambda pat: linear.select(lin.input_names, [pat], "inputs")  # noqa: E731
    I_inv = np.linalg.inv(s.model.hub.I_Bc_B)
    assert np.allclose(lin.A[np.ix_(idx("sigma_BN[*]"), idx("omega_BN_B[*]"))], np.eye(3) / 4, atol=1e-15)
    assert np.allclose(lin.A[np.ix_(idx("r_BN_N[*]"), idx("v_BN_N[*]"))], np.eye(3), atol=1e-15)
    assert np.allclose(lin.B[np.ix_(idx("omega_BN_B[*]"), ins("L_B[*]"))], I_inv, rtol=1e-13, atol=1e-16)
    assert np.allclose(lin.B[np.ix_(idx("v_BN_N[*]"), ins("F_N[*]"))], np.eye(3) / 80.0, rtol=1e-13)
    assert np.count_nonzero(np.abs(lin.A) > 1e-15) == 6
    assert np.count_nonzero(np.abs(lin.B) > 1e-15) == 9 + 3
    assert lin.C.shape == (12, 12) and np.array_equal(lin.C, np.eye(12)) and not lin.D.any()


def test_spinning_hub_gyroscopic_block():
    """A spinning rigid hub: d omega_dot / d omega = I^-1 ([I w]x - [w]x I), Euler's equations."""
    w = np.array([0.3, -0.2, 0.1])
    s = rigid_hub(sigma=(0.1, -0.2, 0.05), omega=w)
    lin = linear.linearize(s, outputs=["omega_BN_B[*]"])
    I = s.model.hub.I_Bc_B
    cross = lambda v: np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])  # noqa: E731
    want = np.linalg.solve(I, cross(I @ w) - cross(w) @ I)
    rows = linear.select(lin.state_names, ["omega_BN_B[*]"], "states")
    assert np.allclose(lin.A[np.ix_(rows, rows)], want, rtol=1e-12, atol=1e-15)
    assert lin.output_names == ("omega_BN_B[1]", "omega_BN_B[2]", "omega_BN_B[3]")
    assert np.array_equal(lin.C, np.eye(12)[rows])
    # F_N enters in N components: d v_dot / d F_N = I/m whatever the attitude, and no torque
    assert not np.abs(lin.B[rows][:, 3:6]).any()


def test_selection_patterns_and_names():
    s = kc.load(PANEL)
    lin = linear.linearize(s, inputs=["u_motor(*)", "L_B[3]"], outputs=["theta(*)", "sigma_BN[*]"])
    n = s.model.n_total
    assert lin.input_names == tuple(f"u_motor({d})" for d in s.model.dof_names) + ("L_B[3]",)
    assert lin.output_names[:n] == tuple(f"theta({d})" for d in s.model.dof_names)
    assert lin.output_names[n:] == ("sigma_BN[1]", "sigma_BN[2]", "sigma_BN[3]")
    full = jacobian(s)
    assert np.array_equal(lin.A, full.A)
    assert np.array_equal(lin.B[:, -1], full.B[:, 2])
    with pytest.raises(ModelError, match=r"inputs.*'L_B\[4\]' matches none"):
        linear.linearize(s, inputs=["L_B[4]"])
    with pytest.raises(ModelError, match="outputs.*'thta"):
        linear.linearize(s, outputs=["thta(*)"])


def test_at_time_is_the_run_state_there():
    """--at T linearizes about the state the run reaches at T."""
    s = kc.load(PANEL)
    s = replace(s, simulation=replace(s.simulation, duration=20.0))
    traj = kc.simulate(s)
    k = int(np.flatnonzero(traj.t == 10.0)[0])
    lin = linear.linearize(s, at=10.0)
    x = np.concatenate([traj.r_BN_N[k], traj.v_BN_N[k], traj.sigma_BN[k], traj.omega_BN_B[k],
                        traj.theta[k], traj.theta_dot[k]])
    assert np.array_equal(lin.x, x) and lin.t == 10.0
    assert np.allclose(lin.A, jacobian(s, 10.0, x).A, rtol=0, atol=1e-12 * np.abs(lin.A).max())
    with pytest.raises(ModelError, match="--at: 30 s is outside the run, 0 to 20 s"):
        linear.linearize(s, at=30.0)


def test_reduced_refuses_a_state_that_drives_the_rest():
    lin = linear.linearize(kc.load(PANEL))        # on its orbit: gravity couples r to v
    with pytest.raises(ModelError, match=r"states: r_BN_N\[\d\] drives v_BN_N"):
        lin.reduced(["v_BN_N[*]", "sigma_BN[*]", "omega_BN_B[*]", "theta*"])
    free = linear.linearize(rigid_hub(omega=(0.1, 0.0, 0.2)))   # no gravity: r, v drive nothing
    with pytest.raises(ModelError, match=r"states: output r_BN_N\[1\] is a state left out"):
        free.reduced(["sigma_BN[*]", "omega_BN_B[*]"])
    rot = linear.linearize(rigid_hub(omega=(0.1, 0.0, 0.2)), outputs=["sigma_BN[*]"]).reduced(
        ["omega_BN_B[*]", "sigma_BN[*]"])
    assert rot.state_names[:3] == ("omega_BN_B[1]", "omega_BN_B[2]", "omega_BN_B[3]")
    assert np.array_equal(rot.A, free.A[np.ix_([9, 10, 11, 6, 7, 8], [9, 10, 11, 6, 7, 8])])
    assert np.array_equal(rot.C, np.eye(6)[3:])


def test_exports_and_file(tmp_path):
    control = pytest.importorskip("control")  # the linear extra, installed by make test
    lin = linear.linearize(kc.load(PANEL), inputs=["L_B[*]"], outputs=["sigma_BN[*]"])
    sys = lin.to_control()
    assert isinstance(sys, control.StateSpace)
    assert sys.input_labels == list(lin.input_names) and sys.output_labels == list(lin.output_names)
    assert sys.state_labels == list(lin.state_names)
    ss = lin.to_scipy()
    assert np.array_equal(ss.A, lin.A) and np.array_equal(ss.B, lin.B)
    path = tmp_path / "lin.npz"
    linear.save(lin, path)
    back = linear.load(path)
    for key in ("A", "B", "C", "D", "x"):
        assert np.array_equal(getattr(back, key), getattr(lin, key))
    assert back.state_names == lin.state_names and back.input_names == lin.input_names
    assert back.output_names == lin.output_names and back.t == lin.t and back.name == lin.name


def test_command_line(tmp_path, capsys):
    out = tmp_path / "lin.npz"
    assert main(["linearize", str(PANEL), "--at", "5", "--inputs", "L_B[*]", "u_motor(*)",
                 "--outputs", "sigma_BN[*]", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "linearized at t = 5 s: 32 states, 13 inputs, 3 outputs" in text and f"wrote {out}" in text
    lin = linear.load(out)
    assert lin.A.shape == (32, 32) and lin.B.shape == (32, 13) and lin.C.shape == (3, 32)
    assert np.allclose(lin.A, linear.linearize(kc.load(PANEL), at=5.0).A, rtol=0, atol=0)


@pytest.mark.parametrize("argv, message", [
    (["--at", "-1"], "--at: must be a finite time >= 0 s"),
    (["--at", "nan"], "--at: must be a finite time >= 0 s"),
    (["--at", "601"], "--at: 601 s is outside the run, 0 to 600 s"),
    (["--inputs", "L_B[0]"], "inputs: 'L_B[0]' matches none"),
    (["--outputs", "nope*"], "outputs: 'nope*' matches none"),
])
def test_command_line_misuse(tmp_path, capsys, argv, message):
    out = tmp_path / "lin.npz"
    assert main(["linearize", str(PANEL), *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_command_line_bad_files(tmp_path, capsys):
    assert main(["linearize", str(PANEL), "-o", str(tmp_path / "lin.csv")]) == 2
    assert "cannot write a '.csv' file" in capsys.readouterr().err
    assert main(["linearize", str(tmp_path), "-o", str(tmp_path / "lin.npz")]) == 2
    assert not list(tmp_path.iterdir())


def _sigma_error_deg(sigma) -> np.ndarray:
    return np.degrees(4 * np.arctan(np.linalg.norm(sigma, axis=-1)))


def test_lqr_example_against_the_linear_prediction():
    """The doc's LQR on the nonlinear model: it brings a 10 deg error to rest,
    and it follows the linear model's own sampled-data closed loop
    x_{k+1} = (Phi - Gamma K) x_k (ZOH at the flight software's period), with
    a departure of second order in the initial error: halving the error
    quarters it."""
    control = pytest.importorskip("control")
    ns = run_example(example_code())
    traj, K, rot, plant = ns["traj"], ns["K"], ns["rot"], ns["plant"]
    assert _sigma_error_deg(traj.sigma_BN[-1]) < 1e-3
    assert _sigma_error_deg(traj.sigma_BN[0]) == pytest.approx(10.0, rel=1e-12)
    d = control.c2d(rot.to_control(), 0.05, method="zoh")
    closed = np.asarray(d.A) - np.asarray(d.B) @ K

    def departure(angle_deg):
        sigma0 = np.tan(np.radians(angle_deg) / 4) * ns["axis"]
        run = kc.simulate(replace(plant, hub_state=replace(plant.hub_state, sigma_BN=sigma0)),
                          fsw=ns["fsw"], period=0.05)
        x = np.concatenate([sigma0, np.zeros(len(rot.state_names) - 3)])
        rows = {int(k): i for i, k in enumerate(np.rint(run.t / 0.05))}   # output rows by period
        worst = 0.0
        for k in range(max(rows) + 1):
            if k in rows:
                worst = max(worst, np.abs(run.sigma_BN[rows[k]] - x[:3]).max())
            x = closed @ x
        return worst, np.abs(sigma0).max()

    (big, size), (small, _) = departure(10.0), departure(5.0)
    assert big < 0.005 * size             # the linear model predicts the 10 deg response to 0.5 %
    assert 3.5 < big / small < 4.5        # and what it misses is of second order


def test_equilibrium_balances_every_hinge():
    """Without gravity, at rest, a chain is in equilibrium where each hinge's
    torque u_motor - k (theta - theta_ref) - c (0 - theta_dot_ref) vanishes,
    whatever the bodies: theta = theta_ref + (u_motor + c theta_dot_ref) / k.
    Random general chains (two of them, CoM offsets, full inertias)."""
    s = random_scenario(31, (3, 2), gravity=False, inputs=True)
    lin = linear.linearize(s, at="equilibrium")
    n = s.model.n_total
    hinges = [b.hinge for b in s.bodies()]
    want = [h.theta_ref + (h.u_motor + h.c * h.theta_dot_ref) / h.k for h in hinges]
    assert np.allclose(lin.x[12:12 + n], want, rtol=1e-12, atol=1e-13)
    assert not lin.x[9:12].any() and not lin.x[12 + n:].any()
    assert np.array_equal(lin.x[6:9], s.hub_state.sigma_BN)
    assert np.abs(jacobian(s, 0.0, lin.x).xdot[9:]).max() < 1e-12
    assert lin.t == 0.0


def test_no_equilibrium_is_one_line(tmp_path, capsys):
    """The paper's panel turns under its controller towards sigma_RN: no rest state there."""
    out = tmp_path / "lin.npz"
    assert main(["linearize", str(PANEL), "--at", "equilibrium", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("kanechain: --at: no equilibrium at the scenario's attitude") and err.count("\n") == 1
    assert not out.exists()


def test_a_load_on_a_body_is_differentiated():
    """The thruster at the arm's tip turns with the link: at t = 130 s (firing),
    A carries its dependence on the state (8th-order central differences of
    the loop's own derivative, 1e-7 of A's scale)."""
    s = kc.load(ROOT / "scenarios" / "arm_thruster.toml")
    lin = linear.linearize(s, at=130.0)
    sm, x = linear.operating_point(s, 130.0)
    f = lambda y: sm.derivative(130.0, y)  # noqa: E731
    coef = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])
    A = np.empty_like(lin.A)
    for j in range(len(x)):
        h = 1e-3 * max(1.0, abs(x[j]))
        A[:, j] = sum(c * f(x + (k - 4) * h * np.eye(len(x))[j]) for k, c in enumerate(coef) if c) / h
    assert np.abs(A - lin.A).max() <= 1e-7 * np.abs(lin.A).max()
