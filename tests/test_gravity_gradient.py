"""[gravity] gradient = true (issue 12): every body (and the hub) in the
field at its own center of mass and through its own inertia.

- A rigid spacecraft (every hinge locked) at rest: the loop's angular
  acceleration is the classical gravity-gradient torque
  3 mu / R^5 (R x I_C R) through I_C (R and I_C of the whole spacecraft
  about C), to the O(size / R) of the expansion; zero in an equilibrium
  attitude (a principal axis along R).
- General chains moving on an orbit: E_orb + E_rot + V_gg and
  H_orb_N + H_rot_N (about N's origin) are conserved, while each part
  exchanges far more than the drift.
- Basilisk's GravityGradientEffector (the torque 3 mu / R^3 R_hat x [I_C]
  R_hat of the whole spacecraft about C) on a rigid spacecraft: the hub
  alone (its CoM off B), where both are the same second-order torque, to
  round-off; and a general chain locked rigid, where kanechain's per-part
  field differs from the lumped one by the expansion's next order,
  O(d / R) of the torque (d the parts' distance from C).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from kanechain.derivation.model import Body, Chain, Hinge, Model
from kanechain.derivation.reference import mrp_to_dcm, tilde
from kanechain.scenario import Gravity
from kanechain.scenario.orbit import Orbit
from kanechain.simulation.integrate import build, initial_state, run

from kanechain.derivation.model import Hub, chain_frames
from kanechain.derivation.samples import random_model
from kanechain.scenario import CenterOfMass, HubState, Scenario, Simulation

from .support.basilisk_model import from_scenario, run_basilisk
from .support.scenarios import MU_EARTH, random_scenario


def _locked(sc):
    def lock(b):
        return dataclasses.replace(b, hinge=Hinge(theta=b.hinge.theta, locked=True))
    model = Model(sc.model.hub, [Chain(c.name, [lock(b) for b in c.bodies]) for c in sc.model.chains])
    return dataclasses.replace(sc, model=model, profiles={})


def _composite(sc, x):
    """Mass, CoM from B and inertia about C of the whole spacecraft, B components."""
    hub = sc.model.hub
    parts = [(hub.mass, hub.r_BcB_B, hub.I_Bc_B)]
    lo = 12
    for ch in sc.model.chains:
        f = chain_frames(ch, x[lo:lo + ch.n])
        for i, b in enumerate(ch.bodies):
            D = f.dcm_BS[i]
            parts.append((b.mass, f.r_Sc[i], D @ b.I_Sc_S @ D.T))
        lo += ch.n
    m = sum(p[0] for p in parts)
    c = sum(p[0] * p[1] for p in parts) / m
    I = sum(p[2] - p[0] * tilde(p[1] - c) @ tilde(p[1] - c) for p in parts)
    return m, c, I


def test_rigid_spacecraft_feels_the_classical_gravity_gradient_torque():
    base = random_scenario(41, (3, 2), gravity=True, duration=1.0, dt=1e-3)
    sc = _locked(dataclasses.replace(base, gravity=Gravity(MU_EARTH, gradient=True)))
    sc = dataclasses.replace(sc, hub_state=dataclasses.replace(sc.hub_state, omega_BN_B=np.zeros(3)))
    sm = build(sc)
    x = initial_state(sc, sm.mass_props)
    m, c, I_C = _composite(sc, x)
    BN = mrp_to_dcm(x[6:9])
    R = BN @ x[0:3] + c                                # C from N, B components
    tau = 3.0 * MU_EARTH / np.linalg.norm(R) ** 5 * np.cross(R, I_C @ R)
    wdot = sm.derivative(0.0, x)[9:12]
    expect = np.linalg.solve(I_C, tau)
    size = 5.0  # m: the spacecraft's extent
    assert np.linalg.norm(tau) > 0
    np.testing.assert_allclose(wdot, expect, atol=10 * size / np.linalg.norm(R) * np.abs(expect).max())
    # without the gradient the rigid spacecraft does not turn
    plain = build(dataclasses.replace(sc, gravity=Gravity(MU_EARTH)))
    np.testing.assert_allclose(plain.derivative(0.0, x)[9:12], 0.0, atol=1e-15)
    # an equilibrium attitude: a principal axis of I_C along R
    evals, evecs = np.linalg.eigh(I_C)
    r_hat_B = evecs[:, 0]
    R_N = BN.T @ (np.linalg.norm(R) * r_hat_B)         # put C on that axis
    x_eq = x.copy()
    x_eq[0:3] = R_N - BN.T @ c
    wdot_eq = sm.derivative(0.0, x_eq)[9:12]
    assert np.abs(wdot_eq).max() < 10 * size / np.linalg.norm(R) * np.abs(expect).max()


def test_energy_and_momentum_with_the_arm_moving():
    """Free general chains orbiting close to a small body (a = 200 m, mu =
    1e3 m^3/s^2: the spacecraft's size over its distance is what sets the
    gravity gradient against the orbital energy), 20 s: the gradient's work is
    visible in E_orb + E_rot, and the sum with V_gg stays constant to
    round-off; the total angular momentum about N too."""
    base = random_scenario(42, (3, 2), gravity=True, duration=20.0, dt=2e-3, output_dt=0.5)
    sc = dataclasses.replace(base, gravity=Gravity(1e3, gradient=True),
                             hub_state=dataclasses.replace(base.hub_state,
                                                           translation=Orbit(a=200.0, e=0.1, i=0.3)))
    tr = run(sc)
    assert "V_gg" in tr.extra and any(r.startswith("gravity gradient") for r in tr.nonconservative)
    E = tr.E_orb + tr.E_rot + tr.extra["V_gg"]
    exchanged = np.abs((tr.E_orb + tr.E_rot) - (tr.E_orb[0] + tr.E_rot[0])).max()
    drift = np.abs(E - E[0]).max()
    H = tr.H_orb_N + tr.H_rot_N
    H_exchanged = np.abs(tr.H_rot_N - tr.H_rot_N[0]).max()
    H_drift = np.abs(H - H[0]).max()
    print(f"energy exchanged {exchanged:.3e} J, drift {drift:.3e} J; "
          f"H_rot exchanged {H_exchanged:.3e}, total drift {H_drift:.3e}")
    assert exchanged > 1e6 * drift        # measured 3.5e-2 J against 5.5e-11 J
    assert H_exchanged > 1e6 * H_drift    # measured 0.40 against 4.2e-9 N m s


def _rigid_on_orbit(model, duration=600.0, dt=0.5):
    """A tumbling rigid spacecraft on a 7000 km circular orbit, with the gradient."""
    r = 7.0e6
    hs = HubState(sigma_BN=np.array([0.1, -0.2, 0.3]), omega_BN_B=np.array([1e-3, -2e-3, 5e-4]),
                  translation=CenterOfMass(np.array([r, 0.0, 0.0]), np.array([0.0, np.sqrt(MU_EARTH / r), 0.0])))
    return Scenario(model=model, simulation=Simulation(duration=duration, dt=dt, output_dt=10.0),
                    hub_state=hs, gravity=Gravity(MU_EARTH, gradient=True))


def _against_basilisk(sc):
    """(kanechain, Basilisk, kanechain without the gradient) over the same RK4 grid."""
    model, hub, loads = from_scenario(sc)
    assert loads.gravity_gradient
    sim = sc.simulation
    bsk = run_basilisk(model, hub, loads, dt=sim.dt, steps=round(sim.duration / sim.dt),
                       output_every=sim.output_stride)
    return run(sc), bsk, run(dataclasses.replace(sc, gravity=Gravity(MU_EARTH)))


def test_gravity_gradient_matches_basilisk_on_the_hub_alone():
    rng = np.random.default_rng(3)
    Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    hub = Hub(500.0, Q @ np.diag([300.0, 500.0, 800.0]) @ Q.T, np.array([0.3, -0.2, 0.4]))
    sc = _rigid_on_orbit(Model(hub, []))
    kc_, bsk, plain = _against_basilisk(sc)
    # the gradient turns it by O(0.1) in 600 s; both integrate the same torque with RK4 on the
    # same grid, so they differ by round-off: measured 4.2e-13 (sigma), 8.4e-15 rad/s (omega)
    assert np.abs(kc_.sigma_BN - plain.sigma_BN).max() > 0.05
    assert np.abs(kc_.sigma_BN - bsk.sigma_BN).max() < 1e-11
    assert np.abs(kc_.omega_BN_B - bsk.omega_BN_B).max() < 1e-13
    # kanechain also applies the inertia term's force (MacCullagh), which Basilisk's effector
    # leaves out: its displacement is at most 1/2 a t^2 with a <= (3 tr I + 21 I_max) mu / (2 m R^4)
    R, T = 7.0e6, sc.simulation.duration
    a = (3 * np.trace(hub.I_Bc_B) + 21 * np.linalg.eigvalsh(hub.I_Bc_B).max()) * MU_EARTH / (2 * hub.mass * R ** 4)
    assert np.abs(kc_.r_BN_N - bsk.r_BN_N).max() < 0.5 * a * T ** 2 + 1e-8    # 1e-8 m: round-off at 7e6 m


def test_gravity_gradient_matches_basilisk_on_a_locked_chain():
    rng = np.random.default_rng(7)
    rm = random_model(rng, (3, 2), hub_mass=(200.0, 400.0))
    chains = [Chain(c.name, [dataclasses.replace(b, hinge=Hinge(theta=float(rng.uniform(-1, 1)), locked=True))
                             for b in c.bodies]) for c in rm.chains]
    sc = _rigid_on_orbit(Model(rm.hub, chains))
    kc_, bsk, plain = _against_basilisk(sc)
    x0 = initial_state(sc, build(sc).mass_props)
    _, c, _ = _composite(sc, x0)
    d = max(np.linalg.norm(rm.hub.r_BcB_B - c), *(np.linalg.norm(f - c) for lo, ch in _chain_starts(sc.model)
                                                   for f in chain_frames(ch, x0[lo:lo + ch.n]).r_Sc))
    bound = 3.0 * d / 7.0e6     # the next order of the expansion, relative to the torque
    for key in ("sigma_BN", "omega_BN_B"):
        effect = np.abs(getattr(kc_, key) - getattr(plain, key)).max()
        diff = np.abs(getattr(kc_, key) - getattr(bsk, key)).max()
        assert effect > 1e-4 and diff < bound * effect, (key, diff / effect, bound)   # measured 1.2e-7, 6.8e-8


def _chain_starts(model):
    lo = 12
    for ch in model.chains:
        yield lo, ch
        lo += ch.n
