"""kc_sim_jacobian (kanechain.analysis.jacobian): the exact A = d xdot / d x and
B = d xdot / d (L_B, F_N, u_motor) of the compiled loop's state derivative,
against eighth-order central differences of that derivative, on random
general scenarios with every input of a stage on: point-mass gravity on an
orbit and the gravity gradient, springs and dampers about moving references,
motor torques and profiles, external torque and force, the attitude
controller sampled at every stage (and held); several chains, locked hinges,
massless intermediate bodies; friction on its ramp and Stribeck branches."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kanechain.analysis.jacobian import jacobian
from kanechain.derivation.model import Actuator, Chain, Model
from kanechain.scenario import Gravity
from kanechain.scenario.body_loads import BodyLoad
from kanechain.scenario.inputs import Linear
from kanechain.simulation.integrate import build, initial_state
from .support.differences import central_jacobian
from .test_runtime_loop import everything_on

TOL = 1e-8


def blocks(n):
    return dict(r=slice(0, 3), v=slice(3, 6), sigma=slice(6, 9), omega=slice(9, 12),
                theta=slice(12, 12 + n), theta_dot=slice(12 + n, 12 + 2 * n))


def assert_blockwise(J, Jn, steps, rows, cols, label):
    """Each (row block, column block) of the Jacobian times the steps (the change per step) on its
    own scale, so a small block cannot hide under a large one; a block a thousand times smaller than
    its rows' largest is held to 1e-3 of that (below it the differences' round-off takes over)."""
    Js, Jns = J * steps, Jn * steps
    for rn, rs in rows.items():
        row_scale = np.abs(Jns[rs]).max() if Jns[rs].size else 0.0
        for cn, cs in cols.items():
            ref = Jns[rs, cs]
            if ref.size == 0 or row_scale == 0.0:
                continue
            scale = max(np.abs(ref).max(), 1e-3 * row_scale)
            err = np.abs(Js[rs, cs] - ref).max() / scale
            assert err <= TOL, f"{label}: d {rn} / d {cn} differs by {err:.3g} (scale {scale:.3g})"


def check(sc, t, x=None, inputs=True, prepare=None):
    """``prepare(sm, x0)``: set the simulator's step up before the Jacobian (else started at x0)"""
    sm = build(sc, watch=False)
    x0 = initial_state(sc, sm.mass_props) if x is None else x
    sm.start(x0)
    if prepare:
        prepare(sm, x0)
    jac = jacobian(sc, t, x0, simulator=sm)
    n = sc.model.n_total
    assert jac.A.shape == (12 + 2 * n, 12 + 2 * n) and jac.B.shape == (12 + 2 * n, 6 + n)
    assert len(jac.state_names) == 12 + 2 * n and len(jac.input_names) == 6 + n
    h = 1e-4 * np.maximum(1.0, np.abs(x0))
    An = central_jacobian(lambda y: sm.derivative(t, y), x0, h)
    assert_blockwise(jac.A, An, h, blocks(n), blocks(n), "A")
    if inputs:
        def f(p):
            sm.set_commands(u=p[6:], L_B=p[:3], F_N=p[3:6])
            return sm.derivative(t, x0)
        Bn = central_jacobian(f, np.zeros(6 + n), 1e-3)
        sm.set_commands(u=np.zeros(n), L_B=np.zeros(3), F_N=np.zeros(3))
        assert_blockwise(jac.B, Bn, 1e-3, blocks(n), dict(L_B=slice(0, 3), F_N=slice(3, 6), u=slice(6, 6 + n)), "B")
    return jac


@pytest.mark.parametrize("seed, sizes, gravity", [(1, (1,), True), (2, (3, 2), False), (3, (2, 1, 4), True)])
def test_everything_on(seed, sizes, gravity):
    sc = everything_on(seed, sizes, gravity)
    for t in (0.0, 0.0105, 0.07):
        check(sc, t)


def locked_and_massless(sc):
    """chain 1's second body massless, its third hinge locked"""
    chains = []
    for c, ch in enumerate(sc.model.chains):
        bodies = list(ch.bodies)
        if c == 0:
            bodies[1] = replace(bodies[1], mass=0.0, I_Sc_S=np.zeros((3, 3)))
            bodies[2] = bodies[2].with_hinge(locked=True, theta_dot=0.0)
        chains.append(Chain(ch.name, bodies))
    return replace(sc, model=Model(sc.model.hub, chains))


def test_orbit_gradient_locked_massless_several_chains():
    sc = locked_and_massless(everything_on(5, (4, 3, 2), True))
    sc = replace(sc, gravity=Gravity(sc.gravity.mu, gradient=True))
    jac = check(sc, 0.031)
    lk = 12 + sc.model.n_total + 2
    assert not jac.A[lk].any() and not jac.B[lk].any(), "a locked hinge's theta_ddot row is not zero"


def test_strong_gravity_gradient():
    """a near attractor (mu = 40 m^3/s^2 some 10 m off), so the gradient's forces and torques are
    of the size of the others and each of its derivatives is checked on its own scale"""
    sc = locked_and_massless(everything_on(6, (3, 2), False))
    sc = replace(sc, gravity=Gravity(40.0, gradient=True))
    check(sc, 0.02)


def test_held_controller():
    check(everything_on(7, (2, 2), True, period=0.05), 0.02)


def test_friction_ramp_and_stribeck():
    """friction in force at every stage: a Coulomb ramp, the Stribeck branch (its flag set by a
    stage near rest, kept while the speed grows) and the Coulomb constant"""
    sc = everything_on(9, (3,), False)
    ch = sc.model.chains[0]
    acts = (Actuator(f_coulomb=0.3, Omega_limit_cycle=5.0),
            Actuator(f_coulomb=0.2, f_static=0.4, beta_static=2.0, Omega_limit_cycle=1e-3),
            Actuator(f_coulomb=0.1))
    bodies = [b.with_hinge(actuator=a) for b, a in zip(ch.bodies, acts)]
    sc = replace(sc, model=Model(sc.model.hub, [Chain(ch.name, bodies)]))
    n = 3

    def near_rest_first(sm, x0):
        x_s = x0.copy()
        x_s[12 + n + 1] = 1e-5 * np.sign(x0[12 + n + 1])
        sm.start(x_s)
        sm.derivative(0.0, x_s)      # sets the Stribeck flag of hinge 2

    sm_x0 = build(sc, watch=False)
    x0 = initial_state(sc, sm_x0.mass_props)
    x0[12 + n:] = (0.7, 0.3, -0.2)      # in the ramp; beyond it on the Stribeck branch; Coulomb
    check(sc, 0.0, x0, prepare=near_rest_first)


def with_body_loads(sc, seed, scale=30.0):
    """Loads on bodies of every kind, of the size of the other forces: on the last body of the
    first chain (force in its frame at a point off its axis, torque in N), on its second body
    (massless after locked_and_massless; force in N, torque in its frame, and a profile on top),
    on its third (locked there), on the second body of the second chain, and on the hub (force in
    N at a point off B, torque in B)."""
    rng = np.random.default_rng(seed + 2000)
    names, n0 = sc.model.dof_names, len(sc.model.chains[0].bodies)
    v = lambda: rng.uniform(-scale, scale, 3)  # noqa: E731
    p = lambda: rng.uniform(-1.5, 1.5, 3)  # noqa: E731
    profile = Linear([0.0, 0.02, 0.05], rng.uniform(-scale, scale, (3, 6)))
    return replace(sc, body_loads=(
        BodyLoad("tip", names[n0 - 1], p(), v(), v(), F_frame="S", L_frame="N"),
        BodyLoad("second", names[1], p(), v(), v(), F_frame="N", L_frame="S", profile=profile),
        BodyLoad("third", names[2], p(), v(), v(), F_frame="S", L_frame="S"),
        BodyLoad("other_chain", names[n0 + 1], p(), v(), v(), F_frame="S", L_frame="N"),
        BodyLoad("hub_thruster", "hub", p(), v(), v(), F_frame="N", L_frame="S")))


def test_loads_on_bodies():
    """forces at body points and torques, in the bodies' frames and in N, on several chains, on a
    massless and on a locked body and on the hub, at random general states (all rates nonzero):
    against the differences; and their share of A is far above the tolerance, so leaving any of
    them out fails"""
    base = locked_and_massless(everything_on(8, (4, 3), True))
    sc = with_body_loads(base, 8)
    jac = check(sc, 0.031)
    n = sc.model.n_total
    sm = build(base, watch=False)
    x0 = initial_state(sc, sm.mass_props)
    sm.start(x0)
    A0 = jacobian(base, 0.031, x0, simulator=sm).A
    h = 1e-4 * np.maximum(1.0, np.abs(x0))
    b = blocks(n)
    for k, ld in enumerate(sc.body_loads):
        only = jacobian(replace(base, body_loads=(ld,)), 0.031, x0).A - A0
        share = np.abs(only[b["theta_dot"]] * h).max() / np.abs(jac.A[b["theta_dot"]] * h).max()
        assert share > 1e3 * TOL, f"load {ld.name}: its share of d theta_ddot / d x is only {share:.2g}"


def test_loads_on_bodies_at_random_states():
    """the same loads on other random general models and states, an orbit's gravity gradient on"""
    for seed, sizes in ((9, (3, 2)), (10, (5, 2, 3))):
        sc = with_body_loads(everything_on(seed, sizes, True), seed)
        sc = replace(sc, gravity=Gravity(sc.gravity.mu, gradient=True))
        rng = np.random.default_rng(seed)
        sm = build(sc, watch=False)
        x = np.array(initial_state(sc, sm.mass_props))
        n = sc.model.n_total
        x[6:9] = rng.uniform(-0.6, 0.6, 3)                  # a general attitude
        x[9:12] = rng.normal(scale=0.2, size=3)
        x[12:12 + n] = rng.uniform(-1.0, 1.0, n)
        x[12 + n:] = rng.normal(scale=0.5, size=n)
        check(sc, 0.04, x)
