"""Reference profiles (issue 5 item 1) and the hub attitude controller
(item 2): the profile segments against the issue's formulas, their
evaluation in the compiled loop, controller gains and closed-loop behaviour."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from kanechain.scenario.controller import (MrpPD, gains_from_settling, inertia_about_B,
                                           largest_principal_inertia, mrp_subtract)
from kanechain.derivation.model import Hub, Model, ModelError
from kanechain.derivation.reference import chain_kinematics, mass_properties, mrp_to_dcm
from kanechain.simulation.integrate import build, initial_state, run
from kanechain.scenario.profiles import BangBang, Constant, SmoothedBangBang, evaluate
from kanechain.scenario import HubState, Scenario, Simulation
from tests.support.scenarios import random_model

P = np.polynomial.polynomial
ROOT = Path(__file__).resolve().parents[1]


def acceleration(segs, t):
    seg = [s for s in segs if t >= s.t0][-1] if t >= segs[0].t0 else segs[0]
    return float(P.polyval(t - seg.t0, P.polyder(np.asarray(seg.coef), 2)))


@pytest.mark.parametrize("theta0,theta_final,a,T_s,t_start", [
    (0.0, -0.5235987755982988, 1.7453292519943296e-4, 10.0, 0.0),   # the arm's first joint
    (0.3, 1.5707963267948966, 3.490658503988659e-4, 10.0, 0.0),
    (-1.0, 2.0, 0.5, 0.4, 1.25),
])
def test_smoothed_bang_bang_follows_the_five_segments(theta0, theta_final, a, T_s, t_start):
    prof = SmoothedBangBang(theta_final=theta_final, a=a, T_s=T_s, theta_0=theta0, t_start=t_start)
    segs = prof.segments(theta_initial=99.0)  # theta_0 given: the hinge's angle is not used
    t_b = prof.coast_time(99.0)
    sgn = math.copysign(1.0, theta_final - theta0)
    # travel a (t_b^2 + 3 T_s t_b + 2.1 T_s^2) = |delta|
    assert a * (t_b ** 2 + 3 * T_s * t_b + 2.1 * T_s ** 2) == pytest.approx(abs(theta_final - theta0), rel=1e-14)
    bounds = t_start + np.cumsum([0.0, T_s, t_b, 2 * T_s, t_b, T_s])
    np.testing.assert_allclose([s.t0 for s in segs[1:]], bounds, rtol=1e-15, atol=1e-12)
    # the acceleration of each segment is the issue's formula
    formulas = [
        lambda tau: a * (3 * tau**2 / T_s**2 - 2 * tau**3 / T_s**3),
        lambda tau: a,
        lambda tau: a * (1 - 3 * tau**2 / (2 * T_s**2) + tau**3 / (2 * T_s**3)),
        lambda tau: -a,
        lambda tau: -a * (1 - 3 * tau**2 / T_s**2 + 2 * tau**3 / T_s**3),
    ]
    for k, f in enumerate(formulas):
        for frac in (0.1, 0.37, 0.5, 0.83, 0.99):
            tau = frac * (bounds[k + 1] - bounds[k])
            assert acceleration(segs, bounds[k] + tau) == pytest.approx(sgn * f(tau), rel=1e-9, abs=1e-12 * a)
    # continuous angle, rate and acceleration at every boundary: the left
    # segment's polynomial at its end equals the right one's at its start
    for left, right in zip(segs[:-1], segs[1:]):
        c_l, c_r = np.asarray(left.coef), np.asarray(right.coef)
        tau = right.t0 - left.t0
        for d in range(3):
            lv = P.polyval(tau, P.polyder(c_l, d)) if d else P.polyval(tau, c_l)
            rv = c_r[d] * math.factorial(d)
            scale = [max(1.0, abs(theta_final), abs(theta0)), a * (T_s + t_b), a][d]
            assert abs(lv - rv) <= 1e-12 * scale, (d, lv, rv)
    assert evaluate(segs, t_start - 1.0) == (theta0, 0.0)
    assert evaluate(segs, t_start) == pytest.approx((theta0, 0.0), abs=1e-15)
    end = evaluate(segs, bounds[-1] + 1e3)
    assert end == (theta_final, 0.0)
    # the last moving segment really reaches theta_final (not only the hold)
    th, thd = evaluate(segs, bounds[-1] - 1e-12)
    assert th == pytest.approx(theta_final, abs=1e-12 * max(1.0, abs(theta_final)))
    assert abs(thd) < 1e-10 * a * T_s + 1e-15
    # the peak acceleration is a
    ts = np.linspace(bounds[0], bounds[-1], 4001)
    assert max(abs(acceleration(segs, t)) for t in ts) == pytest.approx(a, rel=1e-12)


def test_smoothed_bang_bang_too_short_travel_is_refused():
    prof = SmoothedBangBang(theta_final=0.01, a=0.01, T_s=10.0)
    with pytest.raises(ModelError, match="shorter than the smoothing"):
        prof.segments(0.0)


def test_bang_bang_and_constant():
    bb = BangBang(theta_final=-2.0, a=0.5, t_start=1.0)
    segs = bb.segments(theta_initial=1.0)  # theta_0 defaults to the hinge's angle
    t_b = math.sqrt(3.0 / 0.5)
    assert evaluate(segs, 0.5) == (1.0, 0.0)
    assert acceleration(segs, 1.0 + 0.5 * t_b) == pytest.approx(-0.5)
    assert acceleration(segs, 1.0 + 1.5 * t_b) == pytest.approx(0.5)
    th, thd = evaluate(segs, 1.0 + t_b)
    assert th == pytest.approx(-0.5, rel=1e-14) and thd == pytest.approx(-0.5 * t_b, rel=1e-14)
    assert evaluate(segs, 1.0 + 2 * t_b + 1e-9)[0] == -2.0
    assert evaluate(segs, 1.0 + 2 * t_b - 1e-12)[0] == pytest.approx(-2.0, abs=1e-11)
    assert evaluate(Constant(0.7).segments(0.0), 123.0) == (0.7, 0.0)
    assert not Constant(0.7).moving() and bb.moving()


def test_compiled_loop_evaluates_the_same_profiles():
    """kc_reference (C) against the Python evaluation at arbitrary stage times."""
    from .support.scenarios import random_scenario
    base = random_scenario(21, (3,), gravity=False, duration=1.0, dt=0.01)
    names = base.model.dof_names
    profiles = {names[0]: SmoothedBangBang(theta_final=2.0, a=3.0, T_s=0.1, t_start=0.05),
                names[1]: BangBang(theta_final=-1.0, a=4.0),
                names[2]: Constant(0.25)}
    from dataclasses import replace
    from kanechain.derivation.model import Chain
    chain = Chain("chain1", [b.with_hinge(theta_ref=0.0, theta_dot_ref=0.0) for b in base.model.chains[0].bodies])
    sc = replace(base, model=Model(base.model.hub, [chain]), profiles=profiles)
    sm = build(sc)
    x = initial_state(sc, sm.mass_props)
    segs = sc.reference_segments()
    for t in np.linspace(-0.1, 2.0, 97):
        _, _, ref, _ = sm.record(t, x)
        for i in range(3):
            th, thd = evaluate(segs[i], t)
            assert ref[i] == pytest.approx(th, rel=1e-15, abs=1e-15)
            assert ref[3 + i] == pytest.approx(thd, rel=1e-13, abs=1e-14)


# -- controller ------------------------------------------------------------

def test_flexible_panel_gains_are_the_issues():
    """I_max = 18288 kg m^2, P = 731.52 N m s, K = 36.124 N m (issue 5)."""
    from kanechain.scenario.loader import load
    sc = load(ROOT / "scenarios" / "flexible_panel.toml")
    I_max = largest_principal_inertia(sc.model)
    assert I_max == pytest.approx(18288.0, rel=1e-12)
    K, Pg = sc.controller.gains(sc.model)
    assert Pg == pytest.approx(731.52, rel=1e-12)
    assert K == pytest.approx(36.124, abs=5e-4)
    assert (K, Pg) == gains_from_settling(I_max, 50.0, 0.9)


@pytest.mark.parametrize("seed", range(8))
def test_inertia_about_B_is_eq_42s_at_zero_angles(seed):
    """The controller's inertia about B against the reference's
    (``mass_properties``, body by body, Eq. 42) at theta = 0, on seeded random
    general models of 1-3 chains: random axes and frames, CoM offsets,
    full inertia tensors, a hub CoM offset."""
    rng = np.random.default_rng(seed)
    model = random_model(rng, [int(n) for n in rng.integers(1, 6, size=1 + seed % 3)])
    assert np.linalg.norm(model.hub.r_BcB_B) > 0
    kins = [chain_kinematics(ch, np.zeros(ch.n), np.zeros(ch.n), np.zeros(3)) for ch in model.chains]
    want = mass_properties(model, kins).I_sc_B
    got = inertia_about_B(model)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def random_mrp(rng, max_norm=1.0):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v) * rng.uniform(0.0, max_norm)


def test_mrp_subtract_is_the_relative_attitude():
    rng = np.random.default_rng(5)
    cases = [(random_mrp(rng), random_mrp(rng)) for _ in range(200)]
    s = random_mrp(rng)
    s = s / np.linalg.norm(s)  # |s| = 1: s and -s are the same attitude (the denominator vanishes)
    cases += [(s, -s * (1 - 1e-9)), (s, -s)]
    for sBN, sRN in cases:
        sBR = mrp_subtract(sBN, sRN)
        assert sBR @ sBR <= 1.0 + 1e-15
        np.testing.assert_allclose(mrp_to_dcm(sBR), mrp_to_dcm(sBN) @ mrp_to_dcm(sRN).T, atol=1e-9)


def rigid_hub_slew(period=0.0):
    hub = Hub(1000.0, [[900.0, 10.0, -5.0], [10.0, 800.0, 20.0], [-5.0, 20.0, 600.0]], [0.1, -0.05, 0.2])
    ctrl = MrpPD(sigma_RN=[0.3, 0.4, 0.5], T=20.0, xi=0.9, period=period)
    return Scenario(model=Model(hub, ()), simulation=Simulation(duration=200.0, dt=0.1, output_dt=1.0),
                    hub_state=HubState(), controller=ctrl)


@pytest.mark.parametrize("period", [0.0, 0.5])
def test_controller_slews_a_rigid_hub_to_the_target(period):
    """Near the target the loop is linear, 4 I sigma'' + 4 P sigma' + K sigma = 0
    (sigma' = omega / 4): about the largest principal axis the roots are
    (-P +- sqrt(P^2 - I_max K)) / (2 I_max), complex for xi < 1, so the error
    decays as exp(-t P / (2 I_max)) = exp(-t / T), and no other axis is slower."""
    sc = rigid_hub_slew(period)
    traj = run(sc)
    err = np.linalg.norm(traj.sigma_BR, axis=1)
    assert err[0] == pytest.approx(np.linalg.norm(mrp_subtract(np.zeros(3), [0.3, 0.4, 0.5])), rel=1e-15)
    assert np.all(np.diff(err[10:]) < 0.0)
    late = slice(100, 201)
    slope = np.polyfit(traj.t[late], np.log(err[late]), 1)[0]
    assert -1.1 / sc.controller.T <= slope <= -0.9 / sc.controller.T, slope
    assert err[-1] < 2e-4
    np.testing.assert_allclose(mrp_to_dcm(traj.sigma_BN[-1]), mrp_to_dcm(np.array([0.3, 0.4, 0.5])), atol=1e-3)


def test_controller_needs_a_complete_gain_set():
    with pytest.raises(ModelError, match="not both"):
        MrpPD(K=1.0, P=2.0, T=3.0, xi=0.5)
    with pytest.raises(ModelError, match="missing"):
        MrpPD(T=3.0)
    with pytest.raises(ModelError, match="give the gains"):
        MrpPD()
