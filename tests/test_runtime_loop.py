"""The compiled integration loop against its Python oracle (reference_loop:
the same stage inputs and RK4 over the NumPy reference of the recursion),
stage by stage and step by step, on random general scenarios with every
input switched on: gravity at C, springs, dampers, motor torques, moving
references, external torque and force, the attitude controller."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kanechain.scenario.controller import MrpPD
from kanechain.derivation.model import Chain, Model
from kanechain.derivation.reference import energy_momentum, mrp_to_dcm
from kanechain.simulation.integrate import IntegrationError, build, initial_state, run
from kanechain.scenario.orbit import Orbit
from kanechain.scenario.profiles import BangBang, SmoothedBangBang
from .support.reference_loop import ReferenceLoop
from kanechain.scenario import CenterOfMass, HubState, Loads, Scenario, Simulation
from .support.scenarios import fuse_locked, random_scenario

BLOCKS = {"r": slice(0, 3), "v": slice(3, 6), "sigma": slice(6, 9), "omega": slice(9, 12)}


def everything_on(seed, sizes, gravity=True, period=0.0, dt=1e-2, duration=0.2, **kw):
    """A random scenario with every input of the loop active."""
    base = random_scenario(seed, sizes, gravity=gravity, inputs=True, dt=dt, duration=duration, **kw)
    names = base.model.dof_names
    rng = np.random.default_rng(seed + 1000)
    profiles = {
        # a profile switching segments inside the run, so stages straddle boundaries
        names[0]: SmoothedBangBang(theta_final=1.0, a=20.0, T_s=0.02, t_start=0.01),
        names[-1]: BangBang(theta_final=-0.4, a=30.0),
    }
    chains = [Chain(ch.name, [b.with_hinge(theta_ref=0.0, theta_dot_ref=0.0) if b.where in profiles else b
                              for b in ch.bodies])  # a profile replaces the constant references
              for ch in base.model.chains]
    return Scenario(model=Model(base.model.hub, chains), simulation=base.simulation,
                    hub_state=base.hub_state, gravity=base.gravity,
                    loads=Loads(L_B=rng.uniform(-2, 2, 3), F_N=rng.uniform(-5, 5, 3)),
                    profiles=profiles,
                    controller=MrpPD(sigma_RN=rng.uniform(-0.5, 0.5, 3), T=5.0, xi=0.8, period=period))


def numpy_mass_props(model):
    def mp(w, th, thd):
        em = energy_momentum(model, w, th, thd)
        return em.m_sc, em.c_B, em.cdot_B
    return mp


def state_rows(traj):
    return np.hstack([traj.r_BN_N, traj.v_BN_N, traj.sigma_BN, traj.omega_BN_B, traj.theta, traj.theta_dot])


def assert_blocks_close(a, b, n, rtol):
    """Blockwise relative agreement: each block of the state against its own size."""
    blocks = dict(BLOCKS, theta=slice(12, 12 + n), theta_dot=slice(12 + n, 12 + 2 * n))
    for name, sl in blocks.items():
        scale = max(np.max(np.abs(b[..., sl])), 1e-300)
        err = np.max(np.abs(a[..., sl] - b[..., sl])) / scale
        assert err <= rtol, f"{name}: relative difference {err:.3e}"


@pytest.mark.parametrize("seed,sizes,gravity", [(1, (1,), True), (2, (3, 2), False), (3, (2, 1, 4), True)])
def test_stage_derivative_matches_reference(seed, sizes, gravity):
    sc = everything_on(seed, sizes, gravity)
    sm, ref = build(sc), ReferenceLoop(sc)
    x0 = initial_state(sc, numpy_mass_props(sc.model))
    rng = np.random.default_rng(seed)
    n = sc.model.n_total
    # stage times on either side of profile segment boundaries and in between
    for t in (0.0, 0.009, 0.0105, 0.031, 0.07, 0.13, 0.5):
        x = x0 + rng.normal(scale=0.05, size=x0.size) * np.r_[np.zeros(6), np.ones(6 + 2 * n)]
        assert_blocks_close(sm.derivative(t, x), ref.derivative(t, x), n, 1e-13)


def test_initial_state_from_center_of_mass_matches_numpy():
    sc = everything_on(4, (2, 3))
    assert isinstance(sc.hub_state.translation, Orbit)
    sm = build(sc)
    a = initial_state(sc, sm.mass_props)
    b = initial_state(sc, numpy_mass_props(sc.model))
    np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-9)
    # and the recorded C is the orbit's
    traj = run(sc)
    r, v = sc.hub_state.translation.state(sc.gravity.mu)
    np.testing.assert_allclose(traj.r_CN_N[0], r, rtol=1e-15, atol=1e-8)
    np.testing.assert_allclose(traj.v_CN_N[0], v, rtol=1e-15, atol=1e-11)


@pytest.mark.parametrize("period", [0.0, 0.05])
def test_rk4_trajectory_matches_reference_loop(period):
    """20 RK4 steps of the full loop (controller at every stage, or held for
    5 steps) agree with the Python oracle to round-off."""
    sc = everything_on(5, (2, 3), period=period, dt=1e-2, duration=0.2)
    traj = run(sc)
    ref = ReferenceLoop(sc)
    x0 = initial_state(sc, numpy_mass_props(sc.model))
    t, xs = ref.run(x0, 20, 1e-2)
    np.testing.assert_allclose(traj.t, t, rtol=0, atol=1e-15)
    assert_blocks_close(state_rows(traj), xs, sc.model.n_total, 1e-12)
    # recorded quantities from the kernel's energy_momentum equal the reference's
    for k in (0, 7, 20):
        c = ref.conserved(t[k], xs[k])
        for key in ("E_orb", "E_rot"):
            assert abs(getattr(traj, key)[k] - c[key]) <= 1e-12 * abs(c[key])
        for key in ("H_orb_N", "H_rot_N", "r_CN_N", "v_CN_N"):
            scale = np.linalg.norm(c[key])
            assert np.linalg.norm(getattr(traj, key)[k] - c[key]) <= 1e-12 * scale, key
        np.testing.assert_allclose(traj.sigma_BR[k], c["sigma_BR"], atol=1e-12)


def test_zero_order_hold_holds_between_samples():
    sc = everything_on(6, (2,), period=0.05, dt=1e-2, duration=0.2, output_dt=1e-2)
    traj = run(sc)
    L = traj.L_ctrl_B
    for start in range(0, 20, 5):
        block = L[start:start + 5]
        np.testing.assert_array_equal(block, np.broadcast_to(block[0], block.shape))
    assert np.all(np.abs(L[5] - L[0]) > 0)
    # evaluated at every stage instead, the recorded torque is the law at the row
    sc2 = everything_on(6, (2,), period=0.0, dt=1e-2, duration=0.2, output_dt=1e-2)
    t2 = run(sc2)
    K, P = sc2.controller.gains(sc2.model)
    from kanechain.scenario.controller import torque
    for k in (0, 9, 20):
        np.testing.assert_allclose(
            t2.L_ctrl_B[k], torque(t2.sigma_BN[k], t2.omega_BN_B[k], sc2.controller.sigma_RN, K, P),
            rtol=1e-13, atol=1e-13)


def test_references_recorded_are_the_profiles():
    sc = everything_on(7, (3,), dt=1e-3, duration=0.1, output_dt=1e-3)
    traj = run(sc)
    from kanechain.scenario.profiles import evaluate
    segs = sc.reference_segments()
    for k in range(0, len(traj.t), 7):
        for i in range(sc.model.n_total):
            th, thd = evaluate(segs[i], traj.t[k])
            thd += sc.bodies()[i].hinge.theta_dot_ref
            assert abs(traj.theta_ref[k, i] - th) <= 1e-15 * max(1.0, abs(th))
            assert abs(traj.theta_dot_ref[k, i] - thd) <= 1e-13 * max(1.0, abs(thd))


def test_mrp_shadow_switch_after_full_steps():
    """A hub tumbling through 180 deg: |sigma| stays <= 1 at every row, the
    attitude is continuous across the switch, and the oracle (which switches
    after full steps too) agrees."""
    sc0 = random_scenario(8, (2,), gravity=False, duration=1.0, dt=1e-2)
    sc = Scenario(model=sc0.model, simulation=sc0.simulation,
                  hub_state=HubState(sigma_BN=[0.0, 0.0, 0.9], omega_BN_B=[0.3, -0.2, 2.0],
                                     translation=sc0.hub_state.translation))
    traj = run(sc)
    norms = np.linalg.norm(traj.sigma_BN, axis=1)
    assert norms.max() <= 1.0
    jumps = np.where(np.linalg.norm(np.diff(traj.sigma_BN, axis=0), axis=1) > 0.5)[0]
    assert len(jumps) >= 1, "the run never crossed |sigma| = 1"
    for j in jumps:  # the DCM is continuous where the MRPs jump
        d = np.abs(mrp_to_dcm(traj.sigma_BN[j + 1]) - mrp_to_dcm(traj.sigma_BN[j])).max()
        assert d < 0.05
    ref = ReferenceLoop(sc)
    t, xs = ref.run(initial_state(sc, numpy_mass_props(sc.model)), 100, 1e-2)
    assert_blocks_close(state_rows(traj), xs, sc.model.n_total, 1e-12)


def test_initial_sigma_beyond_one_starts_on_the_shadow_set():
    sc0 = random_scenario(9, (1,), gravity=False, duration=0.02, dt=1e-2)
    s = np.array([0.9, 0.8, 0.5])
    sc = Scenario(model=sc0.model, simulation=sc0.simulation,
                  hub_state=HubState(sigma_BN=s, translation=sc0.hub_state.translation))
    traj = run(sc)
    np.testing.assert_allclose(traj.sigma_BN[0], -s / (s @ s), rtol=1e-15)


@pytest.mark.parametrize("seed,sizes", [(10, (3,)), (11, (2, 4))])
def test_locked_hinges_move_like_fused_rigid_bodies(seed, sizes):
    """A locked hinge is a rigid joint: the run equals that of the model in
    which every locked body is merged into its parent."""
    sc0 = random_scenario(seed, sizes, gravity=True, duration=0.5, dt=1e-3, output_dt=0.05)
    chains, locked = [], []
    for ch in sc0.model.chains:
        bodies = []
        for i, b in enumerate(ch.bodies):
            lock = i in (0, 2) or (i == 1 and ch.n == 2)
            if lock and i < ch.n - 1:  # keep the last body free so the chain stays regular
                b = b.with_hinge(locked=True, theta_dot=0.0)
                locked.append(b.where)
            bodies.append(b)
        chains.append(Chain(ch.name, bodies))
    model = Model(sc0.model.hub, chains)
    assert locked
    sc = Scenario(model=model, simulation=sc0.simulation, hub_state=sc0.hub_state, gravity=sc0.gravity)
    fused_model = fuse_locked(model)
    fused = Scenario(model=fused_model, simulation=sc0.simulation, hub_state=sc0.hub_state,
                     gravity=sc0.gravity)
    a, b = run(sc), run(fused)
    names = list(model.dof_names)
    is_locked = np.array([n in locked for n in names])
    # locked angles hold, their rates stay exactly zero
    np.testing.assert_array_equal(a.theta[:, is_locked], np.broadcast_to(a.theta[0, is_locked], a.theta[:, is_locked].shape))
    assert np.all(a.theta_dot[:, is_locked] == 0.0)
    free = [names.index(b.where) for ch in fused_model.chains for b in ch.bodies]  # where: original DOF name
    for key in ("r_CN_N", "v_CN_N", "sigma_BN", "omega_BN_B", "E_rot", "H_rot_N"):
        x, y = getattr(a, key), getattr(b, key)
        assert np.max(np.abs(x - y)) <= 1e-11 * max(np.max(np.abs(y)), 1e-3), key
    np.testing.assert_allclose(a.theta[:, free], b.theta, rtol=0, atol=1e-11)
    np.testing.assert_allclose(a.theta_dot[:, free], b.theta_dot, rtol=0, atol=1e-11)
    np.testing.assert_allclose(a.r_BN_N, b.r_BN_N, rtol=1e-13, atol=1e-9)


def test_dopri5_lands_on_outputs_and_matches_fine_rk4():
    sc_d = random_scenario(12, (2, 2), gravity=True, duration=2.0, dt=0.05, output_dt=0.25,
                           inputs=True, integrator="dopri5", rtol=1e-11, atol=1e-13)
    sc_r = random_scenario(12, (2, 2), gravity=True, duration=2.0, dt=1e-3, output_dt=0.25,
                           inputs=True)
    a, b = run(sc_d), run(sc_r)
    np.testing.assert_array_equal(a.t, np.arange(9) * 0.25)
    assert a.steps < 2000 / 4, "dopri5 should take far fewer steps than the fine RK4"
    n = sc_r.model.n_total
    xa, xb = state_rows(a), state_rows(b)
    for name, sl in dict(BLOCKS, theta=slice(12, 12 + n), theta_dot=slice(12 + n, 12 + 2 * n)).items():
        if name == "r":  # positions relative to the orbit radius
            err = np.max(np.abs(xa[:, sl] - xb[:, sl])) / np.max(np.abs(xb[:, sl]))
            assert err < 1e-12, name
        else:
            assert np.max(np.abs(xa[:, sl] - xb[:, sl])) < 1e-8, name


def test_dopri5_tolerance_controls_the_error():
    """Tightening rtol by 1e3 shrinks the error against a fine RK4 run."""
    kw = dict(gravity=False, duration=3.0, output_dt=0.5, inputs=True)
    fine = run(random_scenario(13, (3,), dt=5e-4, **kw))
    errs = []
    for rtol in (1e-6, 1e-9):
        d = run(random_scenario(13, (3,), dt=0.1, integrator="dopri5", rtol=rtol, atol=rtol * 1e-2, **kw))
        errs.append(np.max(np.abs(d.theta - fine.theta)))
    assert errs[1] < errs[0] / 30
    assert errs[1] < 1e-7


def test_duration_not_a_multiple_of_dt_ends_exactly_at_duration():
    sc = random_scenario(14, (2,), gravity=False, duration=0.105, dt=0.01, output_dt=0.02)
    traj = run(sc)
    np.testing.assert_allclose(traj.t, [0, 0.02, 0.04, 0.06, 0.08, 0.10, 0.105], rtol=0, atol=1e-15)
    assert traj.t[-1] == 0.105
    assert traj.steps == 11
    ref = ReferenceLoop(sc)
    x = initial_state(sc, numpy_mass_props(sc.model))
    for j in range(10):
        x = ref.rk4_step(j * 0.01, 0.01, x)
    x = ref.rk4_step(0.1, 0.005, x)
    assert_blocks_close(state_rows(traj)[-1], x, sc.model.n_total, 1e-12)


def test_a_blow_up_is_an_integration_error():
    sc0 = random_scenario(15, (2,), gravity=False, duration=50.0, dt=5.0)
    stiff = [b.with_hinge(k=1e9) for b in sc0.model.chains[0].bodies]
    sc = Scenario(model=Model(sc0.model.hub, [Chain("chain1", stiff)]),
                  simulation=sc0.simulation, hub_state=sc0.hub_state)
    with pytest.raises(IntegrationError, match=r"^RK4 diverged at t = 5 s: dt = 5 s exceeds the "
                                                r"stability limit .* of the fastest mode \(") as err:
        run(sc)
    assert err.value.partial.t.tolist() == [0.0, 5.0]   # the row that showed it, kept for --keep-partial


def test_center_of_mass_translation_without_gravity():
    # dt small enough that RK4's truncation (~(omega dt)^5 per step) sits below round-off
    sc0 = random_scenario(16, (3,), gravity=False, duration=0.5, dt=1e-3, output_dt=0.1)
    r, v = np.array([1.0, -2.0, 3.0]), np.array([0.1, 0.2, -0.3])
    sc = Scenario(model=sc0.model, simulation=sc0.simulation,
                  hub_state=HubState(sigma_BN=sc0.hub_state.sigma_BN, omega_BN_B=sc0.hub_state.omega_BN_B,
                                     translation=CenterOfMass(r, v)))
    traj = run(sc)
    # no external force: C moves in a straight line at constant speed
    np.testing.assert_allclose(traj.r_CN_N, r + np.outer(traj.t, v), rtol=0, atol=1e-13)
    np.testing.assert_allclose(traj.v_CN_N, np.broadcast_to(v, traj.v_CN_N.shape), rtol=0, atol=1e-14)
    assert np.linalg.norm(traj.r_BN_N[0] - r) > 1e-3  # B is not C here


def test_hub_only_scenario_runs():
    from kanechain.derivation.model import Hub
    hub = Hub(500.0, np.diag([100.0, 200.0, 250.0]), [0.1, 0.0, 0.0])
    sc = Scenario(model=Model(hub, ()), simulation=Simulation(duration=1.0, dt=0.01),
                  hub_state=HubState(omega_BN_B=[0.1, 0.5, 0.02]))
    traj = run(sc)
    assert traj.theta.shape == (101, 0)
    H = traj.H_rot_N
    assert np.max(np.abs(H - H[0])) <= 1e-12 * np.linalg.norm(H[0])


def test_dopri5_samples_a_held_controller_on_its_grid():
    """dopri5 clips its steps to the controller's sample times: the result
    equals a fine RK4 run with the same hold."""
    kw = dict(gravity=False, duration=3.0, output_dt=0.25, inputs=True)
    ctrl = MrpPD(sigma_RN=[0.2, -0.1, 0.3], T=4.0, xi=0.9, period=0.5)
    a = replace(random_scenario(17, (2, 1), dt=0.05, integrator="dopri5", rtol=1e-11, atol=1e-13, **kw),
                controller=ctrl)
    b = replace(random_scenario(17, (2, 1), dt=1e-3, **kw), controller=ctrl)
    ta, tb = run(a), run(b)
    np.testing.assert_array_equal(ta.t, tb.t)
    for k in range(0, len(ta.t) - 1, 2):  # rows at 0, 0.5, 1.0 ...: a new sample each
        np.testing.assert_array_equal(ta.L_ctrl_B[k], ta.L_ctrl_B[k + 1])
    assert np.max(np.abs(ta.L_ctrl_B - tb.L_ctrl_B)) < 1e-7 * np.max(np.abs(tb.L_ctrl_B))
    assert np.max(np.abs(ta.omega_BN_B - tb.omega_BN_B)) < 1e-9
    assert np.max(np.abs(ta.theta - tb.theta)) < 1e-8


@pytest.mark.parametrize("integrator", ["rk4", "dopri5", "implicit"])
def test_duration_shorter_than_output_dt_records_start_and_end(integrator):
    sc = random_scenario(18, (2,), gravity=False, duration=0.3, dt=0.1, output_dt=0.5, integrator=integrator)
    traj = run(sc)
    np.testing.assert_array_equal(traj.t, [0.0, 0.3])
    assert traj.theta.shape == (2, 2)
