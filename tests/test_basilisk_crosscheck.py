"""Basilisk cross-check: the same scenario through Basilisk's Spacecraft +
SpinningBodyNDOFStateEffector and through an independent integrator, RK4 at
the same step, must give the same states to round-off."""

from __future__ import annotations

import numpy as np
import pytest

from kanechain.derivation import samples
from kanechain.derivation.model import Body, Chain, Hinge, Model
from kanechain.derivation.reference import accelerations, energy_momentum, mrp_rate, mrp_to_dcm

from .support.basilisk_model import HubState, Loads, run_basilisk


# ---------------------------------------------------------------- random models

def basilisk_hinge(inputs: bool):
    """Hinge inputs for ``samples.random_body``: springs always, damping,
    motor torques and references with ``inputs``."""
    def draw(rng, body: Body) -> Hinge:
        return Hinge(
            theta=rng.uniform(-0.6, 0.6),
            theta_dot=rng.uniform(-0.3, 0.3),
            k=rng.uniform(0.0, 40.0),
            c=rng.uniform(0.0, 5.0) if inputs else 0.0,
            u_motor=rng.uniform(-2.0, 2.0) if inputs else 0.0,
            theta_ref=rng.uniform(-0.3, 0.3) if inputs else 0.0,
            theta_dot_ref=rng.uniform(-0.1, 0.1) if inputs else 0.0,
        )
    return draw


def random_model(seed: int, sizes, inputs: bool = False, massless_first: bool = False) -> Model:
    """``samples.random_model`` at spacecraft scale; ``massless_first``: the
    first body of every chain longer than one is massless (Basilisk needs the
    tip massive)."""
    massless = {(c, 0) for c, n in enumerate(sizes) if massless_first and n > 1}
    return samples.random_model(np.random.default_rng(seed), sizes, massless=massless,
                                hinge=basilisk_hinge(inputs), hub_mass=(300.0, 1000.0),
                                body_mass=(5.0, 50.0), names=[f"chain{c + 1}" for c in range(len(sizes))])


def random_hub_state(seed: int, orbit: bool) -> HubState:
    rng = np.random.default_rng(seed + 1000)
    if orbit:
        r = np.array([-4020338.690396649, 7490566.741852513, 5248299.211589362])
        v = np.array([-5199.77710904224, -3436.681645356935, 1041.576797498721])
    else:
        r, v = rng.uniform(-10.0, 10.0, 3), rng.uniform(-1.0, 1.0, 3)
    return HubState(r_BN_N=tuple(r), v_BN_N=tuple(v),
                    sigma_BN=tuple(rng.uniform(-0.3, 0.3, 3)),
                    omega_BN_B=tuple(rng.uniform(-0.1, 0.1, 3)))


# ------------------------------------------------- independent Python RK4 oracle

def hinge_torques(model: Model, theta, theta_dot) -> np.ndarray:
    """u = u_motor - k (theta - theta_ref) - c (theta_dot - theta_dot_ref)."""
    h = [body.hinge for ch in model.chains for body in ch.bodies]
    return np.array([x.u_motor - x.k * (th - x.theta_ref) - x.c * (thd - x.theta_dot_ref)
                     for x, th, thd in zip(h, theta, theta_dot)])


def state_derivative(model: Model, loads: Loads, x: np.ndarray) -> np.ndarray:
    n = model.n_total
    r, v, sigma, omega = x[0:3], x[3:6], x[6:9], x[9:12]
    theta, theta_dot = x[12:12 + n], x[12 + n:]
    BN = mrp_to_dcm(sigma)
    acc = accelerations(model, omega, theta, theta_dot, hinge_torques(model, theta, theta_dot),
                        F_B=BN @ np.asarray(loads.F_N, float), L_B=np.asarray(loads.L_B, float))
    rddot_N = BN.T @ acc.rddot_BN_B
    if loads.mu is not None:
        # uniform field: the acceleration at C, applied to every body alike
        r_C = r + BN.T @ energy_momentum(model, omega, theta, theta_dot).c_B
        rddot_N = rddot_N - loads.mu * r_C / np.linalg.norm(r_C) ** 3
    return np.concatenate([v, rddot_N, mrp_rate(sigma, omega), acc.omegadot_BN_B,
                           theta_dot, acc.theta_ddot])


def python_rk4(model: Model, hub: HubState, loads: Loads, dt: float, steps: int) -> np.ndarray:
    """Classic RK4 on the whole state, MRP shadow switch after each full step.
    Returns the states at every step, (steps + 1, 12 + 2 n)."""
    x = np.concatenate([hub.r_BN_N, hub.v_BN_N, hub.sigma_BN, hub.omega_BN_B,
                        [b.hinge.theta for ch in model.chains for b in ch.bodies],
                        [b.hinge.theta_dot for ch in model.chains for b in ch.bodies]]).astype(float)
    out = [x.copy()]
    f = lambda y: state_derivative(model, loads, y)
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        s2 = x[6:9] @ x[6:9]
        if s2 > 1.0:
            x[6:9] = -x[6:9] / s2
        out.append(x.copy())
    return np.array(out)


def stacked(h) -> np.ndarray:
    return np.hstack([h.r_BN_N, h.v_BN_N, h.sigma_BN, h.omega_BN_B, h.theta, h.theta_dot])


def state_errors(X: np.ndarray, Y: np.ndarray, n: int) -> dict:
    """Largest differences over the run: positions and velocities relative to
    their largest magnitude, MRPs, rates and angles absolute."""
    d = np.abs(X - Y)
    rel = lambda sl: d[:, sl].max() / max(1.0, np.abs(X[:, sl]).max())
    return {"r_BN_N": rel(slice(0, 3)), "v_BN_N": rel(slice(3, 6)),
            "sigma_BN": d[:, 6:9].max(), "omega_BN_B": d[:, 9:12].max(),
            "theta": d[:, 12:12 + n].max(), "theta_dot": d[:, 12 + n:].max()}


# ------------------------------------ Basilisk against the Python RK4 oracle
#
# This proves the mapping onto Basilisk (frames, DCM conventions, hinge torque,
# gravity at C, the effector/spacecraft ordering, reading the states) without
# kanechain's compiled code.  Two evaluations of the same RK4 step that differ
# only in the order of floating-point operations agree to a few ulps; over
# 100 steps of these (non-chaotic, 1 s) runs the difference stays below 1e-14,
# so 1e-12 leaves margin for amplification while catching any modelling
# difference (measured: a transposed dcm_S0P gives 1.4, switching the MRPs
# inside the RK4 stages instead of after the step 2e-3).
ORACLE_TOL = 1e-12

ORACLE_CASES = {
    # one body, tumbling hub fast enough to switch the MRPs to the shadow set
    "n1-shadow": dict(seed=11, sizes=(1,), inputs=False, massless_first=False,
                      hub=HubState(r_BN_N=(1.0, -2.0, 0.5), v_BN_N=(0.1, 0.0, -0.2),
                                   sigma_BN=(0.5, 0.6, 0.55), omega_BN_B=(1.2, 0.8, -1.0)),
                      loads=Loads(), steps=100),
    # two chains, a massless intermediate axis, motor torques, springs, dampers,
    # references, hub torque and force, point-mass gravity in orbit
    "2chains-inputs-gravity": dict(seed=12, sizes=(2, 3), inputs=True, massless_first=True,
                                   hub=random_hub_state(12, orbit=True),
                                   loads=Loads(mu=3.986004415e14, L_B=(0.3, -0.2, 0.1),
                                               F_N=(1.0, 2.0, -1.0)),
                                   steps=80),
}


@pytest.mark.parametrize("case", sorted(ORACLE_CASES))
def test_basilisk_matches_python_rk4(case):
    c = ORACLE_CASES[case]
    model = random_model(c["seed"], c["sizes"], inputs=c["inputs"], massless_first=c["massless_first"])
    dt = 0.01
    X = python_rk4(model, c["hub"], c["loads"], dt, c["steps"])
    Y = stacked(run_basilisk(model, c["hub"], c["loads"], dt=dt, steps=c["steps"]))
    assert X.shape == Y.shape
    # the run must actually move: a frozen or empty history would agree trivially
    assert np.abs(X[-1, 12:] - X[0, 12:]).max() > 1e-2
    if case == "n1-shadow":
        # the switch sigma -> -sigma/|sigma|^2 near |sigma| = 1 flips the vector
        jumps = np.linalg.norm(np.diff(X[:, 6:9], axis=0), axis=1)
        assert np.any(jumps > 1.5), "the scenario is meant to cross |sigma| = 1"
    err = state_errors(X, Y, model.n_total)
    assert max(err.values()) <= ORACLE_TOL, err


# ------------------------------------------- Basilisk against the kanechain runtime
#
# The cross-check: the same scenario through Basilisk and through
# kanechain's compiled RK4 loop at the same step.  Measured over these 20-60 s
# runs (6000 steps at most): largest difference 9.4e-14 (angles, rates, MRPs;
# positions and velocities relative), 2e-15 to 1e-13 per case: the ulp-level
# differences of two implementations grown by the dynamics.  The issue asks
# <= 1e-9; the tolerance here is 1e-11, a hundred times the worst measured figure
# and still far below what any modelling difference gives (oracle tests above).
RUNTIME_TOL = 1e-11
MU_EARTH = 3.986004415e14


def _runtime_scenario(seed, sizes, *, duration, inputs=True, massless_first=False, gravity=False,
                      translation=None, loads=False, lock=(), dt=0.01, output_every=10):

    from kanechain.scenario import Gravity, HubState as KcHubState, Loads as KcLoads, Scenario, Simulation

    model = random_model(seed, sizes, inputs=inputs, massless_first=massless_first)
    if lock:
        chains = []
        for c, chain in enumerate(model.chains):
            bodies = [b.with_hinge(locked=True, theta_dot=0.0) if (c, i) in lock else b
                      for i, b in enumerate(chain.bodies)]
            chains.append(Chain(chain.name, tuple(bodies)))
        model = Model(model.hub, tuple(chains))
    rng = np.random.default_rng(seed + 2000)
    state = KcHubState(sigma_BN=rng.uniform(-0.4, 0.4, 3), omega_BN_B=rng.uniform(-0.2, 0.2, 3),
                       translation=translation)
    return Scenario(model=model,
                    simulation=Simulation(duration=duration, dt=dt, output_dt=output_every * dt),
                    hub_state=state, gravity=Gravity(MU_EARTH) if gravity else None,
                    loads=KcLoads(L_B=rng.uniform(-1.0, 1.0, 3), F_N=rng.uniform(-5.0, 5.0, 3))
                    if loads else KcLoads(),
                    name=f"crosscheck {seed} {sizes}")


def _runtime_cases():
    from kanechain.scenario.orbit import Orbit
    from kanechain.scenario import CenterOfMass, PointB

    leo_r = [-4020338.690396649, 7490566.741852513, 5248299.211589362]
    leo_v = [-5199.77710904224, -3436.681645356935, 1041.576797498721]
    return {
        # one body, conservative (springs only), a minute of free drift
        # (this one and the next cross |sigma| = 1: the shadow switch is compared too)
        "n1-60s": dict(seed=28, sizes=(1,), duration=60.0, inputs=False,
                       translation=PointB([1.0, 2.0, 3.0], [0.1, 0.0, 0.0])),
        # gravity from orbital elements of C, motor torques, dampers, references
        "n4-orbit": dict(seed=22, sizes=(4,), duration=60.0, gravity=True,
                         translation=Orbit(a=7.5e6, e=0.05, i=0.3, raan=1.0, argp=0.5, f=0.2)),
        # two chains, massless intermediate axes, hub torque and force
        "2chains-3-5-loads": dict(seed=23, sizes=(3, 5), duration=30.0, massless_first=True,
                                  translation=PointB([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), loads=True),
        # gravity with C's initial state given, massless first axis
        "n8-gravity-C": dict(seed=24, sizes=(8,), duration=30.0, massless_first=True, gravity=True,
                             translation=CenterOfMass([7.0e6, 1.0e5, -2.0e5], [10.0, 7500.0, 100.0])),
        # sixteen bodies in orbit, every input and load
        "n16-gravity-loads": dict(seed=25, sizes=(16,), duration=20.0, gravity=True, loads=True,
                                  translation=PointB(leo_r, leo_v)),
        # two chains of 2 and 16 bodies, gravity, loads
        "2chains-2-16": dict(seed=26, sizes=(2, 16), duration=20.0, massless_first=True, gravity=True,
                             loads=True, translation=Orbit(a=8.0e6, e=0.1, i=0.0, raan=0.0, argp=0.0, f=0.0)),
        # locked hinges (Basilisk's motorLockInMsg), one per chain, in the middle and at the tip
        "2chains-locked": dict(seed=27, sizes=(4, 3), duration=30.0, lock=((0, 1), (1, 2)),
                               translation=PointB([5.0, -1.0, 2.0], [0.0, 0.2, -0.1]), loads=True),
    }


RUNTIME_CASES = ["n1-60s", "n4-orbit", "2chains-3-5-loads", "n8-gravity-C", "n16-gravity-loads",
                 "2chains-2-16", "2chains-locked"]


def _panel_scenario():
    """The benchmark's 16-DOF flexible panel over 20 s: axis-aligned, symmetric
    numbers, the structured case random models miss.  (An early kernel's 3x3
    pivoted LU mixed two row-swap conventions and went wrong, by 4e-5 in
    theta_ddot, only while this panel passed t = 9.4..11.3 s.)"""
    from kanechain.scenario import HubState as KcHubState, Scenario, Simulation

    from .support.panel import HUB_OMEGA, panel_model

    return Scenario(model=panel_model(16), simulation=Simulation(duration=20.0, dt=0.01, output_dt=0.1),
                    hub_state=KcHubState(omega_BN_B=HUB_OMEGA), name="panel 16")


@pytest.mark.parametrize("case", RUNTIME_CASES + ["panel16"])
def test_basilisk_matches_kanechain_runtime(case):
    from kanechain.simulation.integrate import run

    from .support.basilisk_model import from_scenario

    scenario = _panel_scenario() if case == "panel16" else _runtime_scenario(**_runtime_cases()[case])
    sim = scenario.simulation
    traj = run(scenario)
    model, hub, loads = from_scenario(scenario)
    steps = int(round(sim.duration / sim.dt))
    bsk = run_basilisk(model, hub, loads, dt=sim.dt, steps=steps, output_every=sim.output_stride)

    np.testing.assert_allclose(traj.t, bsk.t, rtol=0, atol=1e-12 * sim.duration)
    X = np.hstack([traj.r_BN_N, traj.v_BN_N, traj.sigma_BN, traj.omega_BN_B, traj.theta, traj.theta_dot])
    Y = stacked(bsk)
    assert X.shape == Y.shape == (steps // sim.output_stride + 1, 12 + 2 * model.n_total)
    assert np.abs(X[-1, 12:] - X[0, 12:]).max() > 1e-2  # the hinges moved
    if case in ("n1-60s", "n4-orbit"):
        assert np.linalg.norm(np.diff(X[:, 6:9], axis=0), axis=1).max() > 1.5, "expected an MRP switch"
    locked = np.array([b.hinge.locked for ch in model.chains for b in ch.bodies])
    if locked.any():
        n = model.n_total
        assert np.all(traj.theta_dot[:, locked] == 0.0) and np.all(Y[:, 12 + n:][:, locked] == 0.0)
    err = state_errors(X, Y, model.n_total)
    assert max(err.values()) <= RUNTIME_TOL, err
