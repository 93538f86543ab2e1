"""Loads on any body (issue 12, part 3): a force at a point of a body and a
torque on it, constant, profiled or commanded, applied by the compiled loop
at every stage as Kane generalized forces (integrator.c, body_loads).

- generalized forces: at random states of random general models the loop's
  accelerations with the loads equal those without them plus hub force, hub
  torque and hinge torques equal to an independent sum of the loads dotted
  with partial velocities found by finite differences of the chain's
  forward pass (derivation.model.chain_frames);
- momentum: over a free run the change of total linear momentum and of
  angular momentum about N equals the loads' impulse and angular impulse
  (Simpson's rule over the recorded loads);
- locked chain: the motion equals that of the same loads moved to the hub;
- closed forms: each input's sign and frame on a heavy hub with one body;
- flight software: a commanded load is the constant one held;
- bad input: one line naming file, table and key.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import kanechain as kc
from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model, ModelError, chain_frames
from kanechain.derivation.reference import mrp_to_dcm
from kanechain.derivation.samples import random_model
from kanechain.scenario import HubState, Loads, PointB, Scenario, Simulation
from kanechain.scenario.body_loads import BodyLoad
from kanechain.scenario.inputs import Linear
from kanechain.scenario.loader import from_dict, load
from kanechain.scenario.outputs import Output
from kanechain.simulation.fsw import Command
from kanechain.simulation.integrate import build, initial_state

from .support.cli import run_refused

ROOT = Path(__file__).resolve().parents[1]


def _loads(rng, model) -> tuple:
    """One load of every kind on a general model: body-frame force and torque at a
    general point of the last body of chain 0, an inertial force and torque on body 1
    of chain 1, a profiled body-frame load, and a load on the hub at a point."""
    names = model.dof_names
    c0_last = names[model.chains[0].n - 1]
    c1_first = names[model.chains[0].n]
    profile = Linear([0.0, 0.3, 0.6, 1.0], rng.uniform(-2.0, 2.0, (4, 6)))
    return (
        BodyLoad("a", c0_last, rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3)),
        BodyLoad("b", c1_first, rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3),
                 F_frame="N", L_frame="N"),
        BodyLoad("c", names[1], rng.uniform(-1, 1, 3), profile=profile, L_frame="N"),
        BodyLoad("d", "hub", rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3)),
    )


def _scenario(model, body_loads=(), duration=1.0, dt=1e-3, sigma=None, omega=None, theta_dot=None, **kw):
    rng = np.random.default_rng(5)
    if theta_dot is not None:
        chains = [Chain(ch.name, [dataclasses.replace(b, hinge=dataclasses.replace(b.hinge, theta_dot=w))
                                  for b, w in zip(ch.bodies, theta_dot[lo:lo + ch.n])])
                  for ch, lo in zip(model.chains, np.cumsum([0] + [c.n for c in model.chains]))]
        model = Model(model.hub, chains)
    hs = HubState(sigma_BN=rng.uniform(-0.3, 0.3, 3) if sigma is None else sigma,
                  omega_BN_B=rng.uniform(-0.2, 0.2, 3) if omega is None else omega,
                  translation=PointB(rng.uniform(-1, 1, 3), rng.uniform(-0.1, 0.1, 3)))
    return Scenario(model=model, simulation=Simulation(duration=duration, dt=dt), hub_state=hs,
                    body_loads=body_loads, **kw)


# ---- the generalized forces, against partial velocities by finite differences --------------

def _partials(model, theta, omega_B, r_P_B_of, j, h=1e-6):
    """Independent oracle: d v_P / d(generalized speeds) and d omega_j / d(...) in B
    components, columns (v_B (3), omega_B (3), theta_dot (n)): v_P = v_B + omega_B x r_P
    + sum dr_P/dtheta_i theta_dot_i, omega_j = omega_B + sum_{i on j's path} s_i theta_dot_i."""
    n = model.n_total
    Vp = np.zeros((3, 6 + n))
    Wj = np.zeros((3, 6 + n))
    r_P = r_P_B_of(theta)
    Vp[:, 0:3] = np.eye(3)
    Vp[:, 3:6] = -np.array([[0, -r_P[2], r_P[1]], [r_P[2], 0, -r_P[0]], [-r_P[1], r_P[0], 0]])
    Wj[:, 3:6] = np.eye(3)
    s = _frames(model, theta)[2]
    lo = 0
    for ch in model.chains:
        for i in range(lo, lo + ch.n):
            e = np.zeros(n)
            e[i] = h
            Vp[:, 6 + i] = (r_P_B_of(theta + e) - r_P_B_of(theta - e)) / (2 * h)
            if j is not None and lo <= i <= j < lo + ch.n:      # the hinges from the hub to body j
                Wj[:, 6 + i] = s[i]
        lo += ch.n
    return Vp, Wj


def _frames(model, theta):
    """dcm_BS, r_S, s of every body (B components) from the NumPy forward pass."""
    parts, lo = [], 0
    for ch in model.chains:
        parts.append(chain_frames(ch, theta[lo:lo + ch.n]))
        lo += ch.n
    return (np.concatenate([p.dcm_BS for p in parts]), np.concatenate([p.r_S for p in parts]),
            np.concatenate([p.s for p in parts]))


@pytest.mark.parametrize("seed,lengths", [(1, (3, 2)), (2, (1, 4)), (3, (2, 2, 3))])
def test_generalized_forces_are_the_loads_on_the_partial_velocities(seed, lengths):
    rng = np.random.default_rng(seed)
    model = random_model(rng, lengths)
    loads = _loads(rng, model)
    sc = _scenario(model, loads, theta_dot=rng.uniform(-0.5, 0.5, model.n_total))
    bare = _scenario(model, theta_dot=rng.uniform(-0.5, 0.5, model.n_total))
    n = model.n_total
    names = list(model.dof_names)
    for _ in range(3):
        x = initial_state(sc, build(sc).mass_props)
        x[12:12 + n] = rng.uniform(-np.pi, np.pi, n)
        x[12 + n:] = rng.uniform(-1, 1, n)
        x[6:9] = rng.uniform(-0.5, 0.5, 3)
        t = float(rng.uniform(0.0, 1.0))
        BN = mrp_to_dcm(x[6:9])
        Q = np.zeros(6 + n)          # generalized forces: F_B, L_B (about B), hinge torques
        for ld in loads:
            j = names.index(ld.body) if ld.body != "hub" else None
            prof = ld.profile(t) if ld.profile is not None else np.zeros(6)

            def r_P_B(theta, j=j, ld=ld):
                if j is None:
                    return ld.point_S
                dcm, r_S, _ = _frames(model, theta)
                return r_S[j] + dcm[j] @ ld.point_S
            dcm_BS = _frames(model, x[12:12 + n])[0][j] if j is not None else np.eye(3)
            to_B = {"S": dcm_BS, "N": BN}
            F = to_B[ld.F_frame] @ (ld.F + prof[:3])
            T = to_B[ld.L_frame] @ (ld.L + prof[3:])
            Vp, Wj = _partials(model, x[12:12 + n], x[9:12], r_P_B, j)
            Q += Vp.T @ F + Wj.T @ T     # Kane: F_r = v_P,r . F + omega_j,r . T
        with_loads = build(sc, watch=False).derivative(t, x)
        ref = build(bare, watch=False)
        ref.set_commands(u=Q[6:], L_B=Q[3:6], F_N=BN.T @ Q[0:3])
        expected = ref.derivative(t, x)
        scale = np.abs(expected).max()
        assert np.abs(with_loads - expected).max() < 1e-8 * scale, np.abs(with_loads - expected).max()
        # the loads do something here: without them the accelerations differ at O(1)
        assert np.abs(build(bare, watch=False).derivative(t, x) - expected).max() > 1e-3 * scale


# ---- momentum balance over a run -----------------------------------------------------------

def _simpson(y, h):
    return h / 3.0 * (y[0] + y[-1] + 4.0 * y[1:-1:2].sum(0) + 2.0 * y[2:-1:2].sum(0))


@pytest.mark.parametrize("seed,lengths", [(4, (3, 2)), (6, (2, 1))])
def test_momentum_changes_by_the_impulse_of_the_loads(seed, lengths):
    rng = np.random.default_rng(seed)
    model = random_model(rng, lengths)
    loads = _loads(rng, model)
    sc = _scenario(model, loads, duration=1.0, dt=1e-3, theta_dot=rng.uniform(-0.5, 0.5, model.n_total))
    tr = kc.simulate(sc)
    assert len(tr.t) == 1001
    F = sum(tr.extra[f"{ld.name}.F_N"] for ld in loads)
    M = sum(np.cross(tr.extra[f"{ld.name}.r_PN_N"], tr.extra[f"{ld.name}.F_N"]) + tr.extra[f"{ld.name}.L_N"]
            for ld in loads)
    P = tr.m_sc * tr.v_CN_N
    H = tr.H_orb_N + tr.H_rot_N       # about N: m r_CN x v_CN + H about C
    impulse, ang_impulse = _simpson(F, 1e-3), _simpson(M, 1e-3)
    # Simpson's and RK4's quadratures of the same smooth load differ by O(h^4) (the profile's
    # knots sit on Simpson's panel boundaries): measured <= 1.9e-13 relative at dt = 1e-3 s,
    # 16x that at 2e-3 s, so 1e-10 is the discretization's bound, not round-off's.
    assert np.linalg.norm(P[-1] - P[0] - impulse) < 1e-10 * np.linalg.norm(impulse)
    assert np.linalg.norm(H[-1] - H[0] - ang_impulse) < 1e-10 * np.linalg.norm(ang_impulse)
    assert np.linalg.norm(impulse) > 0.5 and np.linalg.norm(ang_impulse) > 0.5


# ---- a locked chain: the same load moved to the hub ---------------------------------------

def test_locked_chain_moves_as_with_the_load_on_the_hub():
    rng = np.random.default_rng(11)
    model = random_model(rng, (3, 2), locked=[(0, 0), (0, 1), (0, 2), (1, 0), (1, 1)])
    n = model.n_total
    theta = np.array([b.hinge.theta for ch in model.chains for b in ch.bodies])
    dcm, r_S, _ = _frames(model, theta)
    j = 2                                        # the last body of chain 0
    p, F_S, T_S, F_N = rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3)
    on_body = (BodyLoad("a", model.dof_names[j], p, F_S, T_S),
               BodyLoad("b", model.dof_names[j], p, F_N, F_frame="N"))
    r_P = r_S[j] + dcm[j] @ p                    # the same point, fixed in the hub
    # moved to the hub: a force at B along [B S_j] F_S plus the torque about B, and
    # the inertial force at the same point of the hub
    on_hub = (BodyLoad("a", "hub", np.zeros(3), dcm[j] @ F_S),
              BodyLoad("b", "hub", r_P, F_N, F_frame="N"))
    hub_torque = Loads(L_B=np.cross(r_P, dcm[j] @ F_S) + dcm[j] @ T_S)
    a = kc.simulate(_scenario(model, on_body, duration=2.0, dt=1e-2))
    b = kc.simulate(_scenario(model, on_hub, duration=2.0, dt=1e-2, loads=hub_torque))
    for key in ("r_BN_N", "v_BN_N", "sigma_BN", "omega_BN_B"):
        x, y = getattr(a, key), getattr(b, key)
        assert np.abs(x - y).max() < 1e-12 * max(1.0, np.abs(y).max()), key
    assert np.all(a.theta_dot == 0.0)
    assert np.abs(a.omega_BN_B[-1] - a.omega_BN_B[0]).max() > 0.1     # the loads turned it
    # and an inertial force at B is the hub's own F_N
    c = kc.simulate(_scenario(model, (BodyLoad("b", "hub", np.zeros(3), F_N, F_frame="N"),), 2.0, 1e-2))
    d = kc.simulate(_scenario(model, (), 2.0, 1e-2, loads=Loads(F_N=F_N)))
    assert np.abs(c.r_BN_N - d.r_BN_N).max() < 1e-12 * np.abs(d.r_BN_N).max()
    assert np.abs(c.omega_BN_B - d.omega_BN_B).max() < 1e-14
    assert n == 5


# ---- sign and frame of each input, closed form --------------------------------------------

def _one_body(sigma_BN):
    """A hub too heavy to move (1e12 kg, 1e12 kg m^2) carrying one body on a hinge about
    z through S = B + (1, 0, 0), its CoM a = 0.5 m out along x, I_zz = 2 kg m^2 about it."""
    hub = Hub(1e12, 1e12 * np.eye(3), np.zeros(3))
    body = Body(mass=4.0, I_Sc_S=np.diag([1.0, 3.0, 2.0]), r_ScS_S=np.array([0.5, 0.0, 0.0]),
                r_SP_P=np.array([1.0, 0.0, 0.0]), s_hat_S=np.array([0.0, 0.0, 1.0]), hinge=Hinge(),
                where="arm.body[1]")
    return Model(hub, [Chain("arm", [body])]), np.asarray(sigma_BN, float)


@pytest.mark.parametrize("frame", ["S", "N"])
def test_sign_and_frame_of_each_input(frame):
    # the hub turned 90 deg about x (sigma = tan(pi/8) x): N's y is B's -z, N's z is B's y;
    # the body is at theta = 0, so S = B
    model, sigma = _one_body([np.tan(np.pi / 8), 0.0, 0.0])
    BN = mrp_to_dcm(sigma)
    J = 2.0 + 4.0 * 0.5 ** 2                     # inertia about the hinge axis
    f, l, tau = 3.0, 0.8, 0.7
    # a force +f along the body's y at x = l turns it by +l f about z; a torque +tau about z by +tau
    F_S, T_S = np.array([0.0, f, 0.0]), np.array([0.0, 0.0, tau])
    give = (lambda v: v) if frame == "S" else (lambda v: BN.T @ v)   # the same vectors in N
    ld = BodyLoad("x", "arm.body[1]", np.array([l, 0.0, 0.0]), give(F_S), give(T_S), frame, frame)
    sc = _scenario(model, (ld,), sigma=sigma, omega=np.zeros(3))
    sm = build(sc, watch=False)
    x = initial_state(sc, sm.mass_props)
    x[3:6] = 0.0
    xdot = sm.derivative(0.0, x)
    assert abs(xdot[12 + 1] - (l * f + tau) / J) < 1e-10
    # Newton: the system's center of mass accelerates by F / m_sc (N components)
    m_sc = 1e12 + 4.0
    sm2 = build(_scenario(model, (dataclasses.replace(ld, L=np.zeros(3)),), sigma=sigma, omega=np.zeros(3)),
                watch=False)
    a_C = _com_acceleration(sm2, x)
    assert np.allclose(a_C * m_sc, BN.T @ F_S, rtol=1e-9, atol=0)
    # recorded as applied: F and T in N, at P
    row = sm.load_row(0.0, x)[0]
    assert np.allclose(row[0:3], BN.T @ F_S, atol=1e-14) and np.allclose(row[3:6], BN.T @ T_S, atol=1e-14)
    assert np.allclose(row[6:9], x[0:3] + BN.T @ np.array([1.0 + l, 0.0, 0.0]), atol=1e-14)


def _com_acceleration(sm, x, h=1e-4):
    """d v_CN / dt from the derivative: the CoM velocity at x + h xdot, central difference."""
    xdot = sm.derivative(0.0, x)

    def v_C(xx):
        _, c_B, cdot_B = sm.mass_props(xx[9:12], xx[12:12 + sm.n_total], xx[12 + sm.n_total:])
        return xx[3:6] + mrp_to_dcm(xx[6:9]).T @ cdot_B
    return (v_C(x + h * xdot) - v_C(x - h * xdot)) / (2 * h)


# ---- commanded by flight software ---------------------------------------------------------

def test_a_commanded_load_is_the_constant_one_held():
    rng = np.random.default_rng(21)
    model = random_model(rng, (2,))
    F, T, p = rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    const = _scenario(model, (BodyLoad("thr", model.dof_names[1], p, F, T),), 1.0, 1e-2)
    declared = _scenario(model, (BodyLoad("thr", model.dof_names[1], p),), 1.0, 1e-2)
    a = kc.simulate(const)
    b = kc.simulate(declared, fsw=lambda t, s: Command(loads={"thr": {"F": F, "L": T}}), period=0.1)
    assert np.abs(a.omega_BN_B - b.omega_BN_B).max() < 1e-15
    assert np.abs(a.theta - b.theta).max() < 1e-15
    assert np.array_equal(a.extra["thr.F_N"], b.extra["thr.F_N"])
    with pytest.raises(ModelError, match="no such load 'nope'"):
        kc.simulate(declared, fsw=lambda t, s: Command(loads={"nope": {"F": F}}), period=0.1)


def test_hinge_loads_count_the_loads_on_outboard_bodies():
    """F_hinge of the root hinge of a chain at rest with its hub fixed in space by a huge
    mass: the hinge carries the load on the tip (no motion at t = 0, no inertia force)."""
    model, sigma = _one_body([0.0, 0.0, 0.0])
    F = np.array([0.0, 0.0, 2.0])                 # along the hinge axis: no turning
    sc = _scenario(model, (BodyLoad("x", "arm.body[1]", np.array([1.0, 0.0, 0.0]), F),), 0.01, 1e-2,
                   sigma=sigma, omega=np.zeros(3), output=Output(bodies="all", hinge_loads=True))
    tr = kc.simulate(sc)
    # the body does not accelerate (rigid hub, force along the axis): the hinge holds -F and
    # the moment -(r_P/S x F), in S
    assert np.allclose(tr.extra["F_hinge_S"][0, 0], -F, atol=1e-9)
    assert np.allclose(tr.extra["L_hinge_S"][0, 0], -np.cross([1.0, 0.0, 0.0], F), atol=1e-9)


# ---- scenario files and the example -------------------------------------------------------

BASE = {"simulation": {"duration": 1.0, "dt": 0.01},
        "hub": {"mass": 100.0, "I_Bc_B": [[10, 0, 0], [0, 12, 0], [0, 0, 14]]},
        "effector": [{"name": "arm", "type": "spinning_bodies", "body": [
            {"mass": 5.0, "I_Sc_S": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "r_ScS_S": [0.5, 0, 0],
             "r_SP_P": [1, 0, 0], "s_hat_S": [0, 0, 1]}]}]}


def test_a_load_table_reads_as_the_dataclass():
    d = dict(BASE, load=[{"name": "thr", "body": "arm.body[1]", "point_S": [1.0, 0.0, 0.0], "F_N": [0, 1, 0],
                          "profile": {"t": [0.0, 1.0], "F_N": [[0, 0, 0], [1, 0, 0]], "L_S": [[0, 0, 1], [0, 0, 0]]}}])
    ld = from_dict(d).body_loads[0]
    assert (ld.name, ld.body, ld.F_frame, ld.L_frame) == ("thr", "arm.body[1]", "N", "S")
    assert np.array_equal(ld.profile.values, [[0, 0, 0, 0, 0, 1], [1, 0, 0, 0, 0, 0]])


@pytest.mark.parametrize("load,where,fragment", [
    ({"body": "arm.body[7]"}, "load[1].body", "no such body 'arm.body[7]'"),
    ({"body": "arm.body[1]", "F_S": [1, 0, 0], "F_N": [0, 1, 0]}, "load[1].F_N", "one frame"),
    ({"body": "arm.body[1]", "L_N": [1, 0, 0], "profile": {"t": [0.0], "L_S": [[0, 0, 1]]}},
     "load[1].profile.L_S", "one frame"),
    ({"body": "arm.body[1]", "F": [1, 0, 0]}, "load[1].F", "unknown key"),
    ({"body": "arm.body[1]", "point_S": [1, 0]}, "load[1].point_S", "3"),
    ({"point_S": [1, 0, 0]}, "load[1].body", "missing"),
    ({"body": "arm.body[1]", "profile": {"t": [1.0, 0.0], "F_S": [[0, 0, 0], [1, 0, 0]]}}, "load[1].profile", "increase"),
])
def test_bad_load_tables_name_file_table_and_key(tmp_path, load, where, fragment):
    import tomli_w
    src = tmp_path / "bad.toml"
    src.write_bytes(tomli_w.dumps(dict(BASE, load=[load])).encode())
    with pytest.raises(ModelError) as info:
        kc.load(src)
    text = str(info.value)
    assert text.startswith(f"bad.toml: {where}") and fragment in text and "\n" not in text, text


def test_bad_load_exits_2_from_the_command_line(tmp_path):
    import tomli_w
    src = tmp_path / "bad.toml"
    src.write_bytes(tomli_w.dumps(dict(BASE, load=[{"body": "hub", "F_S": [1, 0, 0], "F_N": [1, 0, 0]}])).encode())
    assert run_refused(src, process=True) == [
        "kanechain: bad.toml: load[1].F_N: F_S is given too: a load's force has one frame"]


def test_example_thruster_on_the_arm_tip(tmp_path):
    """scenarios/arm_thruster.toml from the command line: the thruster's impulse is in the
    momentum of the system (linear, no gravity in the balance: E_orb's Kepler part aside,
    m dv_C/dt = F + gravity at C), and it fires only between 100 s and 160 s."""
    out = tmp_path / "thr.npz"
    p = subprocess.run([sys.executable, "-m", "kanechain.cli", "run", str(ROOT / "scenarios/arm_thruster.toml"),
                        "-o", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    tr = kc.load_trajectory(out)
    F = tr.extra["thruster.F_N"]
    t = tr.t
    assert np.all(F[t < 100.0] == 0.0) and np.all(F[t > 160.0] == 0.0)
    assert np.allclose(np.linalg.norm(F[(t >= 101.0) & (t <= 159.0)], axis=1), 5.0, rtol=1e-12)
    # the thrust turns with the link: it is [N S] (5, 0, 0) of the last body
    sc = load(ROOT / "scenarios/arm_thruster.toml")
    k = int(np.searchsorted(t, 130.0))
    n = sc.model.n_total
    dcm = _frames(sc.model, tr.theta[k])[0][n - 1]
    NB = mrp_to_dcm(tr.sigma_BN[k]).T
    assert np.allclose(F[k], NB @ dcm @ [5.0, 0.0, 0.0], atol=1e-12)
    # the tip point is the end-effector output's point
    assert np.allclose(tr.extra["thruster.r_PN_N"], tr.extra["tip.r_EN_N"], rtol=0, atol=1e-6)
    assert "loads on bodies (thruster)" in tr.nonconservative
