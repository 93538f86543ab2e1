"""`kanechain modes`: the linearized structure's mass matrix against Kane's
(40-digit model), the modes against closed forms (a panel on a very heavy
hub, a symmetric free-free pair of panels), against the nonlinear run, the
eigenvalue sensitivities against differences, rigid-mode bookkeeping, the
participation's completeness, the command and its file."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from kanechain import components as kc
from kanechain.analysis import modes as modal
from kanechain.analysis.second_order import structural_system, system_mass_matrix
from kanechain.cli import main
from kanechain.derivation import highprec, samples
from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model
from kanechain.scenario import HubState, PointB, Scenario, Simulation
from kanechain.simulation.integrate import run

from .support.scenarios import random_model


def _scenario(model: Model, **kw) -> Scenario:
    return Scenario(model=model, simulation=Simulation(duration=1.0, dt=0.1), **kw)


def _with_hinges(model: Model, **per_body) -> Model:
    """The model with hinge fields set per body, values in DOF order."""
    it = {key: iter(v) for key, v in per_body.items()}
    chains = [Chain(ch.name, [b.with_hinge(**{key: float(next(v)) if key != "locked" else next(v)
                                              for key, v in it.items()})
                              for b in ch.bodies]) for ch in model.chains]
    return Model(model.hub, chains)


@pytest.mark.parametrize("seed,lengths,massless", [
    (1, (3,), ()), (2, (2, 4), ((1, 1),)), (3, (1, 1, 3), ((2, 0),)), (4, (6,), ((0, 2), (0, 3)))])
def test_mass_matrix_is_kanes_at_40_digits(seed, lengths, massless):
    """The (6+n) mass matrix from the kernel's blocks equals the one of the
    independent 40-digit Kane model (partial velocities, no BSM form), at
    random general models and angles: several chains, massless bodies, hub
    CoM off B, full inertias."""
    rng = np.random.default_rng(seed)
    model = samples.random_model(rng, lengths, massless=massless)
    theta = rng.uniform(-np.pi, np.pi, model.n_total)
    M = system_mass_matrix(model, theta)
    exact = highprec.accelerations(model, np.zeros(3), theta, np.zeros(model.n_total))
    M_exact = np.array([[float(x) for x in row] for row in exact.mass_matrix])
    assert np.max(np.abs(M - M_exact)) <= 1e-12 * np.max(np.abs(M_exact))
    assert np.min(np.linalg.eigvalsh(M)) > 0.0


def test_locked_hinges_are_not_coordinates():
    """A locked hinge drops its row and column (it is rigid, its angle set)."""
    rng = np.random.default_rng(5)
    model = _with_hinges(random_model(rng, (3, 2)), locked=[False, True, False, False, True],
                         theta_dot=[0.0] * 5)
    theta = np.array([b.hinge.theta for ch in model.chains for b in ch.bodies])
    full = system_mass_matrix(model, theta)
    for hub, keep in (("free", [0, 1, 2, 3, 4, 5, 6, 8, 9]), ("fixed", [6, 8, 9])):
        s = structural_system(model, hub)
        assert s.coordinates[s.n_hub:] == ("chain1.body[1]", "chain1.body[3]", "chain2.body[1]")
        np.testing.assert_array_equal(s.M, full[np.ix_(keep, keep)])


def _panel_on_hub(hub_mass: float, hub_inertia: float, k: float, c: float):
    I = np.array([[3.0, 0.4, -0.2], [0.4, 5.0, 0.3], [-0.2, 0.3, 6.0]])
    panel = kc.Panel(mass=20.0, I_Sc_S=I, d=1.2, k=k, c=c)
    chain = kc.hinged_panel("panel", panel=panel, r_HB_B=[0.3, 1.0, -0.4],
                            dcm_HB=samples.random_rotation(np.random.default_rng(7)))
    hub = Hub(hub_mass, hub_inertia * np.diag([1.0, 1.3, 0.8]), [0.1, -0.2, 0.05])
    # the closed form: inertia about the hinge axis (panel y), CoM d along -x
    return Model(hub, [chain]), I[1, 1] + 20.0 * 1.2 ** 2


@pytest.mark.parametrize("hub,tol", [("fixed", 1e-13), ("free", 1e-9)])
def test_panel_on_very_heavy_hub_is_sqrt_k_over_I_hinge(hub, tol):
    k, c = 30.0, 0.8
    model, I_hinge = _panel_on_hub(1e10, 1e12, k, c)
    m = modal.solve(structural_system(model, hub))
    assert m.n_rigid == (6 if hub == "free" else 0)
    assert len(m.omega_n) == 1 and len(m.overdamped) == 0
    assert abs(m.omega_n[0] / np.sqrt(k / I_hinge) - 1.0) <= tol
    assert abs(m.zeta[0] / (c / (2.0 * np.sqrt(k * I_hinge))) - 1.0) <= tol


def _symmetric_pair(M_h, J_h, m, J, a, d, k, c):
    """Hub with its CoM at B and two equal panels at y = +-a bending about
    +-x (mirror images in the plane y = 0), CoM d further out along y."""
    I = np.diag([J, 0.7 * J, 1.3 * J])
    hinge = Hinge(k=k, c=c)
    right = Body(m, I, [0.0, d, 0.0], [0.0, a, 0.0], [1.0, 0.0, 0.0], hinge=hinge, where="right")
    left = Body(m, I, [0.0, -d, 0.0], [0.0, -a, 0.0], [-1.0, 0.0, 0.0], hinge=hinge, where="left")
    hub = Hub(M_h, np.diag([J_h, 1.4 * J_h, 0.9 * J_h]))
    return Model(hub, [Chain("right", [right]), Chain("left", [left])])


def test_symmetric_free_free_pair_splits_as_the_two_mass_model():
    """The analytical model.  Hub: heave w (z) and roll phi (about x), mass
    M_h and roll inertia J_h; panel i: bending angle theta_i, mass m, inertia J
    about its CoM about x, CoM d from its hinge at distance a from B.  CoM
    heights w + (a + d) phi + d theta_1 and w - (a + d) phi + d theta_2, roll
    angles phi + theta_1 and phi - theta_2, so

      2T = M_h w'^2 + J_h phi'^2 + m (w' + (a+d) phi' + d theta_1')^2 + J (phi' + theta_1')^2
                                 + m (w' - (a+d) phi' + d theta_2')^2 + J (phi' - theta_2')^2,
      2V = k (theta_1^2 + theta_2^2).

    Symmetric (theta_1 = theta_2 = theta, phi = 0): linear momentum zero
    gives w = -2 m d theta / (M_h + 2m), leaving (2 m d^2 + 2J - 4 m^2 d^2 /
    (M_h + 2 m)) theta'' + 2 c theta' + 2 k theta = 0.  Antisymmetric
    (theta_1 = -theta_2 = theta, w = 0): angular momentum zero gives phi =
    -2 (m (a+d) d + J) theta / I_tot, I_tot = J_h + 2 m (a+d)^2 + 2 J, leaving
    (2 m d^2 + 2 J - 4 (m (a+d) d + J)^2 / I_tot) theta'' + 2 c theta' + 2 k theta = 0.
    Each is one degree of freedom: omega_n = sqrt(2k / M_r), zeta = c / sqrt(2 k M_r)."""
    M_h, J_h, m, J, a, d, k, c = 50.0, 40.0, 8.0, 1.5, 1.1, 0.9, 25.0, 0.6
    model = _symmetric_pair(M_h, J_h, m, J, a, d, k, c)
    M_sym = 2 * m * d ** 2 + 2 * J - 4 * m ** 2 * d ** 2 / (M_h + 2 * m)
    I_tot = J_h + 2 * m * (a + d) ** 2 + 2 * J
    M_anti = 2 * m * d ** 2 + 2 * J - 4 * (m * (a + d) * d + J) ** 2 / I_tot
    modes = modal.solve(structural_system(model, "free"))
    assert modes.n_rigid == 6 and len(modes.omega_n) == 2
    expect = {"symmetric": M_sym, "antisymmetric": M_anti}
    by_kind = {}
    for r in range(2):
        x = modes.shapes[r]
        kind = "symmetric" if np.sign(x[6].real) == np.sign(x[7].real) else "antisymmetric"
        by_kind[kind] = r
        M_r = expect[kind]
        assert abs(modes.omega_n[r] / np.sqrt(2 * k / M_r) - 1.0) <= 1e-12
        assert abs(modes.zeta[r] / (c / np.sqrt(2 * k * M_r)) - 1.0) <= 1e-12
        # the shape: equal or opposite bending, the hub heaving or rolling as predicted
        np.testing.assert_allclose(x[7], x[6] if kind == "symmetric" else -x[6], rtol=1e-12)
        heave = -2 * m * d / (M_h + 2 * m) if kind == "symmetric" else 0.0
        roll = 0.0 if kind == "symmetric" else -2 * (m * (a + d) * d + J) / I_tot
        np.testing.assert_allclose(x[[2, 3]], np.array([heave, roll]) * x[6], atol=1e-12)
        np.testing.assert_allclose(x[[0, 1, 4, 5]], 0.0, atol=1e-12)
    assert sorted(by_kind) == ["antisymmetric", "symmetric"]
    # the heavier-coupled antisymmetric mode (roll) is the faster one here
    assert (M_anti < M_sym) == (by_kind["antisymmetric"] == 1)


def test_rigid_modes_are_counted_and_left_out():
    """Free hub: 6; each free hinge without a spring adds one: without a
    damper it condenses out, with one it is a zero eigenvalue plus a decay."""
    rng = np.random.default_rng(11)
    base = random_model(rng, (2, 2), inputs=True)
    k = [b.hinge.k for ch in base.chains for b in ch.bodies]
    c = [b.hinge.c for ch in base.chains for b in ch.bodies]
    wheel_free = _with_hinges(base, k=[k[0], 0.0, k[2], k[3]], c=[c[0], 0.0, c[2], c[3]])
    wheel_damped = _with_hinges(base, k=[k[0], k[1], 0.0, k[3]])
    # (model, rigid hinges, eigenvalues kept: 2 per sprung or damped hinge, less one zero
    # per damped hinge without a spring)
    for model, rigid, kept in ((base, 0, 8), (wheel_free, 1, 6), (wheel_damped, 1, 7)):
        for hub, extra in (("free", 6), ("fixed", 0)):
            m = modal.solve(structural_system(model, hub))
            assert m.n_rigid == rigid + extra
            assert 2 * len(m.omega_n) + len(m.overdamped) == kept
            # no zero left in: every reported eigenvalue is well away from 0
            assert np.all(m.omega_n > 1e-3) and np.all(m.overdamped > 1e-3)


def test_modes_solve_the_quadratic_eigenproblem():
    """Residual of (lambda^2 M + lambda C + K) x at random general models
    with damping, both hubs; omega_n ascending."""
    rng = np.random.default_rng(21)
    model = random_model(rng, (3, 2), inputs=True)
    for hub in ("free", "fixed"):
        s = structural_system(model, hub)
        m = modal.solve(s)
        assert np.all(np.diff(m.omega_n) >= 0.0)
        for lam, x in zip(m.eigenvalues, m.shapes):
            Q = lam ** 2 * s.M + lam * s.C + s.K
            assert np.linalg.norm(Q @ x) <= 1e-12 * np.linalg.norm(Q, 2) * np.linalg.norm(x)
        assert np.max(np.abs(m.shapes[:, s.n_hub:]), axis=1) == pytest.approx(1.0, rel=1e-14)


def test_eigenvalue_sensitivities_match_differences():
    rng = np.random.default_rng(31)
    model = random_model(rng, (3, 1), inputs=True)
    for hub in ("free", "fixed"):
        s = structural_system(model, hub)
        m = modal.solve(s)
        h = s.n_hub
        for which, deriv in (("K", m.dlambda_dk), ("C", m.dlambda_dc)):
            for i in range(len(s.dofs)):
                # fourth-order central difference: truncation ~ step^4, round-off ~ eps / step
                step = 1e-3 * max(1.0, getattr(s, which)[h + i, h + i])
                lam = {}
                for j in (-2, -1, 1, 2):
                    mat = getattr(s, which).copy()
                    mat[h + i, h + i] += j * step
                    lam[j] = modal.solve(replace(s, **{which: mat})).eigenvalues
                fd = (lam[-2] - 8 * lam[-1] + 8 * lam[1] - lam[2]) / (12 * step)
                np.testing.assert_allclose(deriv[:, i], fd, rtol=1e-8,
                                           atol=1e-10 * np.max(np.abs(fd)))


def test_participation_is_complete_for_cantilevered_modes():
    """Undamped, every hinge sprung, hub fixed: the effective masses of all
    modes add up to the hinges' whole coupling to each hub direction."""
    rng = np.random.default_rng(41)
    model = random_model(rng, (3, 2))
    m = modal.solve(structural_system(model, "fixed"))
    assert len(m.omega_n) == 5
    np.testing.assert_allclose(m.participation.sum(axis=0), 1.0, rtol=1e-10)


def test_modes_predict_the_small_motion_of_the_nonlinear_run():
    """Start a random general model (free hub, damped) at rest with its hinges
    a little off their spring references; the hinge angles of the compiled
    RK4 run follow the modal superposition of the linear system to O(delta^2)."""
    rng = np.random.default_rng(51)
    model = random_model(rng, (2, 2), inputs=True)
    model = _with_hinges(model, u_motor=[0.0] * 4, theta_dot=[0.0] * 4, theta_dot_ref=[0.0] * 4)
    theta0 = np.array([b.hinge.theta for ch in model.chains for b in ch.bodies])
    delta = 1e-5 * rng.uniform(-1.0, 1.0, 4)
    at_rest = _with_hinges(model, theta_ref=theta0)
    moved = _with_hinges(model, theta=theta0 + delta, theta_ref=theta0)
    s = structural_system(at_rest, "free")
    m = modal.solve(s)
    duration = 2.0 * np.pi / m.omega_n[0]
    sc = Scenario(model=moved, simulation=Simulation(duration=duration, dt=duration / 4000,
                                                     output_dt=duration / 40),
                  hub_state=HubState(translation=PointB(np.zeros(3), np.zeros(3))))
    traj = run(sc)
    # the linear response from q(0) = [0, delta], q'(0) = 0 in the modes' own terms
    n = len(s.coordinates)
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(s.M, s.K), -np.linalg.solve(s.M, s.C)]])
    z0 = np.concatenate([np.zeros(6), delta, np.zeros(n)])
    lin = np.array([(scipy.linalg.expm(A * t) @ z0)[6:n] for t in traj.t])
    assert np.max(np.abs(traj.theta - theta0 - lin)) <= 1e-4 * np.max(np.abs(delta))
    # and the damped modal frequencies are the ones of the same matrix
    ev = np.linalg.eigvals(A)
    osc = np.sort(np.abs(ev[ev.imag > 1e-9]))
    np.testing.assert_allclose(osc, m.omega_n, rtol=1e-10)


def test_command_writes_the_modes_file(tmp_path, capsys):
    out = tmp_path / "modes.npz"
    assert main(["modes", "scenarios/flexible_panel.toml", "--hub", "fixed", "-o", str(out)]) == 0
    printed = capsys.readouterr()
    assert "10 structural modes, 0 rigid" in printed.out
    assert "controller is left out" in printed.err
    with np.load(out) as f:
        assert int(f["n_rigid"]) == 0
        assert f["shapes"].shape == (10, 10) and f["omega_n"].shape == f["zeta"].shape == (10,)
        assert np.all(np.diff(f["omega_n"]) > 0)
        np.testing.assert_allclose(f["frequency_hz"], f["omega_n"] / (2 * np.pi), rtol=1e-15)
        assert str(f["hub"]) == "fixed" and list(f["coordinates"])[0] == "panel.body[1]"
    assert main(["modes", "scenarios/flexible_panel.toml", "-o", str(out)]) == 0
    with np.load(out) as f:
        assert int(f["n_rigid"]) == 6 and f["shapes"].shape == (10, 16)


def test_command_names_hinges_as_the_component_does(capsys):
    """The table and the notes name a DOF the way the component and the error
    messages do (arm.link[2].axis[1]); the file keeps the trajectory's DOF names."""
    assert main(["modes", "scenarios/robotic_arm.toml", "--hub", "fixed"]) == 0
    printed = capsys.readouterr()
    rows = printed.out.splitlines()[2:]
    assert len(rows) == 4 and all(r.split()[-1].startswith("arm.link[") for r in rows)
    assert ("reference profiles are forcing, left out: arm.link[1].axis[1], arm.link[1].axis[2], "
            "arm.link[2].axis[1], arm.link[2].axis[2]") in printed.err
    assert "arm.body[" not in printed.out + printed.err


@pytest.mark.parametrize("args,says", [
    (["modes", "missing.toml"], "missing.toml"),
    (["modes", "scenarios/flexible_panel.toml", "-o", "no/such/folder/m.npz"], "-o"),
    (["modes", "scenarios/flexible_panel.toml", "--plot", "scenarios/robotic_arm.toml"], "--plot"),
])
def test_command_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, says):
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0] and "Traceback" not in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_drawn_bodies_are_their_equivalent_boxes():
    """A subpanel's box axes are its width, length and thickness, centered on its CoM."""
    from kanechain.analysis.mode_figures import box_axes

    R = samples.random_rotation(np.random.default_rng(61))
    I = R @ kc.box_inertia(4.0, (3.0, 1.2, 0.3)) @ R.T
    segs = box_axes(4.0, I, np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(segs.mean(axis=1), [[1.0, 2.0, 3.0]] * 3, atol=1e-14)
    lengths = np.sort(np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1))
    np.testing.assert_allclose(lengths, [0.3, 1.2, 3.0], rtol=1e-12)


def test_command_draws_the_mode_shapes(tmp_path, capsys):
    folder = tmp_path / "figs"
    assert main(["modes", "scenarios/robotic_arm.toml", "--plot", str(folder)]) == 0
    names = sorted(p.name for p in folder.iterdir())
    assert names == [f"mode_0{r}.png" for r in range(1, 5)]
    for n in names:
        assert (folder / n).read_bytes()[:4] == b"\x89PNG"
