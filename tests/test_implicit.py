"""The implicit integrator (issue 13, part 6): ``integrator = "implicit"``
(Radau IIA of order 5, ``"radau5"``) in the compiled loop, against fine
explicit runs on seeded random general models (several chains, locked
hinges, massless intermediate bodies), the paper's panel with its
controller, conservation to the tolerance asked, every stage-evaluated
input (profiles, motor limits and friction, lock events, the flight-software
loop) and a failing run's one-line message."""

from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

from kanechain.analysis.verify import drifts
from kanechain.derivation.model import Actuator, Chain, Model
from kanechain.scenario import HubState, PointB, Scenario, Simulation
from kanechain.scenario.body_loads import BodyLoad
from kanechain.scenario.controller import mrp_subtract
from kanechain.scenario.inputs import Inputs, Linear, LockEvent
from kanechain.scenario.loader import from_dict
from kanechain.simulation.integrate import IntegrationError, build, initial_state, run

from .support import scenario_script
from .support.cli import run_refused
from .support.scenarios import random_scenario


def states(tr) -> np.ndarray:
    return np.hstack([tr.r_BN_N, tr.v_BN_N, tr.sigma_BN, tr.omega_BN_B, tr.theta, tr.theta_dot])


def implicit(sc: Scenario, rtol: float, atol: float | None = None, dt: float = 0.01,
             integrator: str = "implicit") -> Scenario:
    sim = sc.simulation
    return dataclasses.replace(sc, simulation=Simulation(
        duration=sim.duration, dt=dt, output_dt=sim.output_dt, integrator=integrator, rtol=rtol,
        atol=rtol * 1e-2 if atol is None else atol))


def with_locked_and_massless(sc: Scenario) -> Scenario:
    """Hinge 2 of each chain locked at rest; chain 1's first body massless (an
    intermediate axis of a two-axis joint)."""
    chains = []
    for c, ch in enumerate(sc.model.chains):
        bodies = [b.with_hinge(locked=True, theta_dot=0.0) if i == 1 else b for i, b in enumerate(ch.bodies)]
        if c == 0:
            b0 = bodies[0]
            bodies[0] = dataclasses.replace(b0, mass=0.0, I_Sc_S=np.zeros((3, 3)))
        chains.append(Chain(ch.name, bodies))
    return dataclasses.replace(sc, model=Model(sc.model.hub, chains))


def test_both_names_select_radau5():
    sc = random_scenario(40, (2,), gravity=False, duration=0.5, dt=0.01, output_dt=0.1)
    a, b = run(implicit(sc, 1e-9)), run(implicit(sc, 1e-9, integrator="radau5"))
    np.testing.assert_array_equal(states(a), states(b))
    assert a.steps == b.steps > 0


def test_kinematic_rows_of_the_jacobian_are_exact():
    """radau5 eliminates r' = v and theta' = theta_dot from its Newton
    matrices; that is exact only if those rows of J are the identity blocks."""
    sc = with_locked_and_massless(random_scenario(41, (3, 2), gravity=True, inputs=True, dt=0.01,
                                                  output_dt=0.1))
    sm = build(implicit(sc, 1e-8))
    n = sc.model.n_total
    rng = np.random.default_rng(41)
    x = initial_state(sc, sm.mass_props) + rng.uniform(-0.1, 0.1, 12 + 2 * n) * np.r_[0, 0, 0, np.ones(9 + 2 * n)]
    J = sm.jacobian(0.3, x)[0]
    E = np.zeros((3 + n, 12 + 2 * n))
    E[:3, 3:6] = np.eye(3)
    E[3:, 12 + n:] = np.eye(n)
    np.testing.assert_array_equal(J[np.r_[0:3, 12:12 + n]], E)
    assert np.abs(J[np.r_[3:12, 12 + n:12 + 2 * n]]).max() > 0.0


@pytest.mark.parametrize("seed,sizes", [(42, (2, 2)), (43, (3, 1, 2))])
def test_radau5_matches_fine_rk4_on_random_general_models(seed, sizes):
    """Several chains, locked hinges, a massless body, damping, motor torques
    and reference rates (every stage input), an orbit: within 1e-9 of RK4 at
    a 50x finer step, in far fewer steps."""
    kw = dict(gravity=True, duration=2.0, output_dt=0.25, inputs=True)
    fine = run(with_locked_and_massless(random_scenario(seed, sizes, dt=1e-3, **kw)))
    a = run(implicit(with_locked_and_massless(random_scenario(seed, sizes, dt=1e-3, **kw)), 1e-10, dt=0.05))
    np.testing.assert_array_equal(a.t, fine.t)
    assert a.steps < 2000 / 10
    xa, xb = states(a), states(fine)
    rel_r = np.abs(xa[:, :3] - xb[:, :3]).max() / np.abs(xb[:, :3]).max()
    assert rel_r < 1e-13
    assert np.abs(xa[:, 3:] - xb[:, 3:]).max() < 1e-9
    locked = [i for i, b in enumerate(a.dof_names) if b.endswith("body[2]")]
    assert np.all(a.theta_dot[:, locked] == 0.0)


def test_tolerance_controls_the_error():
    """Tightening rtol by 1e3 shrinks the error against a fine RK4 run by more than 30."""
    kw = dict(gravity=False, duration=3.0, output_dt=0.5, inputs=True)
    fine = run(random_scenario(44, (3, 2), dt=5e-4, **kw))
    errs = [np.abs(run(implicit(random_scenario(44, (3, 2), dt=0.1, **kw), rtol)).theta - fine.theta).max()
            for rtol in (1e-6, 1e-9)]
    assert errs[1] < errs[0] / 30 and errs[1] < 1e-8


@pytest.mark.parametrize("rtol", [1e-8, 1e-11])
def test_conserves_to_the_tolerance_asked(rtol):
    """A conservative random model (two chains, gravity, springs, moving
    hinges and hub): E_orb, H_orb_N, E_rot, H_rot_N stay within rtol of
    their size over 5 s."""
    sc = random_scenario(45, (3, 2), gravity=True, duration=5.0, dt=0.01, output_dt=0.5)
    tr = run(implicit(sc, rtol))
    assert not tr.nonconservative
    for d in drifts(tr):
        assert d.max <= rtol, f"{d.quantity}: {d.max:.3e}"


def _attitude_error(sigma_a, sigma_b) -> float:
    """Largest principal angle between two attitude histories, rad."""
    return max(4.0 * np.arctan(np.linalg.norm(mrp_subtract(a, b))) for a, b in zip(sigma_a, sigma_b))


def test_paper_panel_with_its_controller_matches_converged_rk4():
    """The paper's panel in 8 subpanels (16 DOF, fastest mode 48 1/s), its MRP
    controller slewing the hub for the full 600 s: at rtol = 1e-8 the hinge
    angles and the hub attitude are within 1e-6 rad of RK4 at dt = 5 ms (which
    agrees with RK4 at 2.5 ms to 1e-9), in under a tenth of RK4's steps.
    (The 64-subpanel run is benchmarks/implicit_step.py's.)"""
    gen = scenario_script("panel_generator")
    sc = from_dict(tomllib.loads(gen.scenario_text(8, implicit_rtol=1e-8)))
    assert (sc.simulation.integrator, sc.simulation.rtol, sc.simulation.atol) == ("implicit", 1e-8, 1e-10)
    ref = [run(dataclasses.replace(sc, simulation=Simulation(duration=600.0, dt=dt, output_dt=1.0)))
           for dt in (5e-3, 2.5e-3)]
    assert np.abs(ref[0].theta - ref[1].theta).max() < 1e-9
    tr = run(sc)
    assert np.abs(tr.theta - ref[1].theta).max() < 1e-6
    assert _attitude_error(tr.sigma_BN, ref[1].sigma_BN) < 1e-6
    assert np.abs(tr.theta).max() > 1e-3 and np.linalg.norm(tr.sigma_BR[-1]) < 1e-3  # it did slew
    assert tr.steps < ref[0].steps / 10


def test_panel_generator_writes_the_implicit_scenario(tmp_path, capsys):
    gen = scenario_script("panel_generator")
    out = tmp_path / "panel_3.toml"
    assert gen.main(["3", "--implicit", "1e-7", "-o", str(out)]) == 0
    sim = from_dict(tomllib.loads(out.read_text())).simulation
    assert (sim.integrator, sim.rtol, sim.atol, sim.duration) == ("implicit", 1e-7, 1e-9, 600.0)
    for bad in (["3", "--implicit", "0"], ["3", "--implicit", "1e-7", "--dt", "0.01"]):
        with pytest.raises(SystemExit) as err:
            gen.main(bad)
        assert err.value.code == 2
    assert "--implicit" in capsys.readouterr().err


def test_profiles_limits_and_friction_as_the_explicit_loops():
    """A motor torque profile with a knot off any step, a hub torque profile, a
    wheel with torque limits and Coulomb friction (held per step, as dopri5):
    radau5 meets dopri5 at the same tight tolerance."""
    sc = random_scenario(46, (2, 1), gravity=False, duration=2.0, dt=1e-3, output_dt=0.25, inputs=True)
    names = sc.model.dof_names
    chains = [Chain(ch.name, [b.with_hinge(actuator=Actuator(u_max=0.5, f_coulomb=0.01)) if ch.name == "chain2"
                              else b for b in ch.bodies]) for ch in sc.model.chains]
    sc = dataclasses.replace(sc, model=Model(sc.model.hub, chains), inputs=Inputs(
        motor={names[0]: Linear([0.0, 0.613, 2.0], [0.0, 0.8, -0.3])},
        hub_torque=Linear([0.0, 1.1, 2.0], [[0.5, 0.0, -0.2], [0.0, 0.3, 0.1], [0.2, 0.0, 0.0]])))
    a = run(implicit(sc, 1e-11, dt=0.01))
    b = run(implicit(sc, 1e-11, dt=0.01, integrator="dopri5"))
    assert np.abs(states(a)[:, 3:] - states(b)[:, 3:]).max() < 1e-8
    np.testing.assert_array_equal(a.u_command, b.u_command)


def test_loads_on_bodies():
    """A force at a body's point and a torque (body frame and N), one on a locked hinge's body, a
    profiled one on the hub: radau5 (its exact Jacobian carries the loads) meets dopri5 at the same
    tight tolerance."""
    sc = with_locked_and_massless(random_scenario(48, (3, 2), gravity=True, duration=1.0, dt=1e-3,
                                                  output_dt=0.25, inputs=True))
    names = sc.model.dof_names
    sc = dataclasses.replace(sc, body_loads=(
        BodyLoad("tip", names[2], [0.3, -0.2, 0.5], [2.0, -1.0, 3.0], [0.4, 0.1, -0.6], F_frame="S", L_frame="N"),
        BodyLoad("locked", names[1], [0.1, 0.4, 0.0], [-1.5, 0.5, 1.0], [0.2, -0.3, 0.1], F_frame="N"),
        BodyLoad("other", names[4], [0.0, 0.2, -0.3], [1.0, 2.0, -1.0], [0.0, 0.5, 0.2], L_frame="N"),
        BodyLoad("hub", "hub", [0.5, 0.0, 0.2], [0.5, 1.0, 0.0], F_frame="N",
                 profile=Linear([0.0, 0.4, 1.0], [[0.0] * 6, [1.0, 0.0, -1.0, 0.2, 0.0, 0.1], [0.0] * 6]))))
    a = run(implicit(sc, 1e-11, dt=0.01))
    b = run(implicit(sc, 1e-11, dt=0.01, integrator="dopri5"))
    np.testing.assert_array_equal(a.t, b.t)
    assert np.abs(states(a)[:, 3:] - states(b)[:, 3:]).max() < 1e-8
    unloaded = run(implicit(dataclasses.replace(sc, body_loads=()), 1e-11, dt=0.01, integrator="dopri5"))
    assert np.abs(states(a)[-1, 3:] - states(unloaded)[-1, 3:]).max() > 1e-4   # the loads matter


def test_lock_events_and_flight_software():
    """Lock and unlock events, and a flight-software callback commanding a
    motor torque every 0.1 s: radau5 lands on the same times as dopri5 and
    meets it at the same tight tolerance; the locked hinge stays at rest."""
    sc = random_scenario(47, (3, 2), gravity=False, duration=0.6, dt=1e-3, output_dt=0.05, spring=False)
    name = sc.model.dof_names[1]
    sc = dataclasses.replace(sc, inputs=Inputs(events=(LockEvent(name, 0.2, True), LockEvent(name, 0.4, False))))

    def fsw(t, state):
        return {"u": {sc.model.dof_names[0]: 0.5 * np.cos(3.0 * t) - 0.2 * state.theta_dot[0]}}

    a = run(implicit(sc, 1e-11, dt=0.01), fsw=fsw, period=0.1)
    b = run(implicit(sc, 1e-11, dt=0.01, integrator="dopri5"), fsw=fsw, period=0.1)
    np.testing.assert_array_equal(a.t, b.t)
    assert np.abs(states(a)[:, 3:] - states(b)[:, 3:]).max() < 1e-8
    k = (a.t >= 0.2 - 1e-12) & (a.t <= 0.4 + 1e-12)
    assert np.all(a.theta_dot[k, 1] == 0.0) and a.extra["locked"][k & (a.t < 0.4 - 1e-12), 1].all()
    assert not a.extra["locked"][~k, 1].any()


def test_bad_tolerance_is_one_line_naming_the_key(tmp_path):
    with pytest.raises(Exception) as err:
        Simulation(duration=1.0, dt=0.1, integrator="implicit", rtol=-1e-6)
    assert "rtol" in str(err.value) and "> 0" in str(err.value)
    with pytest.raises(Exception, match="known: rk4, dopri5, implicit, radau5"):
        Simulation(duration=1.0, dt=0.1, integrator="radau")


FALLING = """
[simulation]
duration = 2000.0
dt = 1.0
integrator = "implicit"
rtol = 1e-8
atol = 1e-6
output_dt = 10.0
[gravity]
mu = 3.986004415e14
[hub]
mass = 100.0
I_Bc_B = [[10.0, 0, 0], [0, 20.0, 0], [0, 0, 25.0]]
r_CN_N = [7000e3, 0.0, 0.0]
v_CN_N = [0.0, 0.0, 0.0]
"""


@pytest.mark.parametrize("integrator, name", [("implicit", "RADAU5"), ("dopri5", "DOPRI5")])
def test_a_failing_run_exits_3_with_one_line(tmp_path, integrator, name):
    """Dropped straight at the Earth's center, the orbit ends in a collision at
    t = pi/2 sqrt(r^3 / (2 mu)) = 1030 s: the step size collapses there, and
    both adaptive loops stop on it (their one shared step_vanished)."""
    text = FALLING.replace('integrator = "implicit"', f'integrator = "{integrator}"')
    p = tmp_path / "falling.toml"
    p.write_text(text)
    err = run_refused(p, "-q", status=3)
    assert len(err) == 1 and err[0].startswith(f"kanechain: {name} stopped at t = "), err
    assert err[0].endswith(": the adaptive step size fell below round-off; nothing written"), err
    t_hit = np.pi / 2 * np.sqrt(7000e3 ** 3 / (2 * 3.986004415e14))
    t_fail = float(err[0].split("at t = ")[1].split(" s")[0])
    assert abs(t_fail - t_hit) < 1.0
    with pytest.raises(IntegrationError):
        run(from_dict(tomllib.loads(text)))
