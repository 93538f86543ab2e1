"""Conservation (paper, Appendix B) through the compiled loop on random
general scenarios: with no damping, motors, moving references or external
loads, E_orb, H_orb_N, E_rot, H_rot_N are constants of the motion.

Bounds: the issue asks <= 1e-12 relative over 1 s at dt = 1e-4, and
Basilisk's own test 1e-13; the random walk of round-off over 1e4 steps
measures ~1e-14 here, so 1e-13 is asserted.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kanechain.derivation.model import Chain, Model
from kanechain.simulation.integrate import run
from kanechain.scenario import Scenario
from .support.scenarios import random_scenario
from kanechain.analysis.verify import drifts

DRIFT_BOUND = 1e-13


def max_drifts(traj) -> dict:
    return {d.quantity: d for d in drifts(traj)}


@pytest.mark.parametrize("seed,sizes,gravity", [
    (101, (1,), False),
    (102, (8,), True),
    (103, (3, 5), False),
    (104, (2, 1, 4), True),
    (111, (5,), False),
    (112, (2, 2, 2, 2), True),
    (113, (6, 7), True),
    (114, (4,), False),
])
def test_conservative_scenarios_conserve_all_four(seed, sizes, gravity):
    sc = random_scenario(seed, sizes, gravity=gravity, duration=1.0, dt=1e-4, output_dt=1e-2)
    assert sc.nonconservative() == []
    traj = run(sc)
    assert traj.steps == 10_000
    # the motion is not trivial: the hinges really move
    assert np.max(np.abs(traj.theta[-1] - traj.theta[0])) > 0.05
    for q, d in max_drifts(traj).items():
        assert d.relative, f"{q} starts at zero: no relative drift"
        assert d.expected_constant
        assert d.max <= DRIFT_BOUND, f"{q}: relative drift {d.max:.3e}"


def test_rk4_drift_falls_as_dt_to_the_fourth():
    """Halving dt divides the truncation-dominated drift by 2^4 = 16."""
    out = []
    for dt in (0.02, 0.01):
        sc = random_scenario(105, (2, 3), gravity=True, duration=2.0, dt=dt, output_dt=dt)
        out.append(max_drifts(run(sc)))
    for q in ("E_rot", "H_rot_N"):
        coarse, fine = out[0][q].max, out[1][q].max
        assert coarse > 1e-11, f"{q} drift {coarse:.2e} is at round-off: no order to measure"
        assert 14.0 <= coarse / fine <= 18.0, f"{q}: ratio {coarse / fine:.2f}"


def test_rk4_state_error_falls_as_dt_to_the_fourth():
    """The global error of the state against a fine run: order 4."""
    kw = dict(gravity=False, duration=2.0, output_dt=0.5, inputs=True)
    ref = run(random_scenario(106, (3,), dt=1.25e-3, **kw))
    errs = []
    for dt in (0.02, 0.01):
        traj = run(random_scenario(106, (3,), dt=dt, **kw))
        errs.append(np.max(np.abs(traj.theta - ref.theta)))
    assert 13.0 <= errs[0] / errs[1] <= 19.0, errs


def with_inputs(sc: Scenario, **changes) -> Scenario:
    chains = [Chain(ch.name, [b.with_hinge(**changes) for b in ch.bodies]) for ch in sc.model.chains]
    return replace(sc, model=Model(sc.model.hub, chains))


@pytest.mark.parametrize("gravity", [False, True])
def test_motor_torques_keep_momenta_but_not_energy(gravity):
    """Motor torques are internal: both angular momenta and the orbital
    energy stay constant, the rotational energy does not."""
    sc0 = random_scenario(107, (3, 2), gravity=gravity, duration=1.0, dt=1e-4, output_dt=1e-2)
    rng = np.random.default_rng(7)
    chains = [Chain(ch.name, [b.with_hinge(u_motor=rng.uniform(-2.0, 2.0)) for b in ch.bodies])
              for ch in sc0.model.chains]
    sc = replace(sc0, model=Model(sc0.model.hub, chains))
    assert sc.nonconservative() == ["motor torque (u_motor)"]
    d = max_drifts(run(sc))
    for q in ("H_orb_N", "H_rot_N", "E_orb"):
        assert d[q].expected_constant
        assert d[q].max <= DRIFT_BOUND, f"{q}: {d[q].max:.3e}"
    assert not d["E_rot"].expected_constant
    assert d["E_rot"].max > 1e-3


def test_damping_dissipates_rotational_energy_and_keeps_momenta():
    sc0 = random_scenario(108, (4,), gravity=True, duration=1.0, dt=1e-3, output_dt=1e-2, spring=True)
    sc = with_inputs(sc0, c=0.5)
    traj = run(sc)
    d = max_drifts(traj)
    assert np.all(np.diff(traj.E_rot) < 0.0), "damping must dissipate at every row"
    for q in ("H_orb_N", "H_rot_N", "E_orb"):
        assert d[q].max <= DRIFT_BOUND, f"{q}: {d[q].max:.3e}"


def test_locked_hinges_conserve():
    sc0 = random_scenario(109, (4, 3), gravity=True, duration=1.0, dt=1e-4, output_dt=1e-2)
    chains = [Chain(ch.name, [b.with_hinge(locked=True, theta_dot=0.0) if i in (0, 2) else b
                              for i, b in enumerate(ch.bodies)]) for ch in sc0.model.chains]
    sc = replace(sc0, model=Model(sc0.model.hub, chains))
    for q, d in max_drifts(run(sc)).items():
        assert d.max <= DRIFT_BOUND, f"{q}: {d.max:.3e}"


def test_dopri5_conserves_to_its_tolerance():
    sc = random_scenario(110, (3, 2), gravity=True, duration=5.0, dt=0.01, output_dt=0.5,
                         integrator="dopri5", rtol=1e-12, atol=1e-14)
    traj = run(sc)
    for q, d in max_drifts(traj).items():
        assert d.max <= 1e-11, f"{q}: {d.max:.3e}"
