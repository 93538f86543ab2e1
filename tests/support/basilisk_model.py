"""The same model run through Basilisk's Spacecraft + SpinningBodyNDOFStateEffector.

This is the independent implementation kanechain is checked against (tests) and
timed against (benchmarks).  ``build_basilisk`` maps a ``derivation.model.Model``
and the hub's initial state onto one Basilisk simulation; ``run_basilisk``
integrates it with Basilisk's RK4 and reads the state history.

Mapping notes (Basilisk 2.12.1):
- One ``SpinningBodyNDOFStateEffector`` per chain; ``SpinningBody`` fields map
  one to one (``I_Sc_S`` -> ``ISPntSc_S``, ``s_hat_S`` -> ``sHat_S`` ...).
  Basilisk builds ``[B S] = [S0 P]^T [S0 S]`` with ``[S0 S]`` the principal
  rotation by ``-theta`` about ``s_hat``, the spec's ``[S P] = [S S0][S0 P]``.
- Basilisk takes the translational initial state of the system's CoM C
  (``r_CN_NInit``, ``v_CN_NInit``).  Given B's state, it is converted to C's
  for those fields and then written into the hub's states after
  initialization, so B starts exactly where it was asked to.
- The effectors are added to the task before the spacecraft: an effector
  reads its motor-torque and reference messages in its ``UpdateState``, and in
  the other order the spacecraft's energy at t = 0 is computed with
  theta_ref = 0 (the states are unaffected: measured identical to 1e-16).
- Motor torques and lock flags travel in one message per effector (at most 36
  entries), references in one message per body; all are stand-alone messages
  written once, since kanechain's inputs are constant.  Basilisk locks an axis
  by zeroing its rate state at every evaluation and dropping the hinge's
  couplings from M_theta and its rows of A*, B*, C*, which for a hinge at rest
  is kanechain's theta_ddot = 0 with the reduced solve.
- The states are read from the dynamics manager, not from output messages, so
  the history does not depend on when in the task a message is written (with
  this task order the recorders happen to agree, measured to the bit).
- Each effector gets explicit state names: Basilisk's default names come from a
  process-wide counter that object destruction decrements, so two effectors
  built while an older simulation is being freed could share a name.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from kanechain.derivation.model import Model
from kanechain.derivation.reference import energy_momentum, mrp_to_dcm

# Size of ArrayMotorTorqueMsgPayload.motorTorque (Basilisk's MAX_EFF_CNT).
MAX_MOTOR_TORQUES = 36

_names = itertools.count()


@dataclass(frozen=True)
class HubState:
    """Initial state of the hub: point B's position and velocity, attitude,
    rate; or, with ``r_CN_N``/``v_CN_N`` given, the system CoM's instead of B's."""

    r_BN_N: tuple = (0.0, 0.0, 0.0)
    v_BN_N: tuple = (0.0, 0.0, 0.0)
    sigma_BN: tuple = (0.0, 0.0, 0.0)
    omega_BN_B: tuple = (0.0, 0.0, 0.0)
    r_CN_N: tuple | None = None
    v_CN_N: tuple | None = None


@dataclass(frozen=True)
class Loads:
    """Environment: point-mass gravity at N (mu, or None), constant hub torque
    about B (B components) and force at B (N components); with
    ``gravity_gradient`` Basilisk's GravityGradientEffector on the spacecraft
    (the torque 3 mu / R^3 R_hat x [I_C] R_hat of the whole spacecraft, its
    inertia about C)."""

    mu: float | None = None
    L_B: tuple = (0.0, 0.0, 0.0)
    F_N: tuple = (0.0, 0.0, 0.0)
    gravity_gradient: bool = False


@dataclass
class BasiliskSim:
    """A built, initialized simulation and the handles needed to step and read it."""

    sim: object
    spacecraft: object
    effectors: list
    dt_ns: int
    keep: list  # messages and effectors Python must keep alive while the sim runs

    def state(self) -> np.ndarray:
        """Current x = [r_BN_N, v_BN_N, sigma_BN, omega_BN_B, theta, theta_dot]."""
        dm = self.spacecraft.dynManager
        hub = self.spacecraft.hub
        parts = [np.asarray(dm.getStateObject(name).getState(), float).ravel()
                 for name in (hub.nameOfHubPosition, hub.nameOfHubVelocity,
                              hub.nameOfHubSigma, hub.nameOfHubOmega)]
        theta = [np.asarray(dm.getStateObject(e.getNameOfThetaState()).getState(), float).ravel()
                 for e in self.effectors]
        theta_dot = [np.asarray(dm.getStateObject(e.getNameOfThetaDotState()).getState(), float).ravel()
                     for e in self.effectors]
        return np.concatenate(parts + theta + theta_dot)

    def advance(self, steps: int) -> None:
        """Integrate ``steps`` more RK4 steps."""
        stop = self.sim.TotalSim.CurrentNanos + steps * self.dt_ns
        self.sim.ConfigureStopTime(stop)
        self.sim.ExecuteSimulation()


def _col(v) -> list:
    return [[float(a)] for a in v]


def _mat(m) -> list:
    return [[float(a) for a in row] for row in np.asarray(m, float)]


def _spinning_body(body, module):
    sb = module.SpinningBody()
    set_spinning_body(sb, body)
    return sb


def set_spinning_body(sb, body) -> None:
    """Write a kanechain Body's fields into a Basilisk SpinningBody (a new
    one, or one an effector holds, from ``getSpinningBody(i)``)."""
    sb.setMass(body.mass)
    sb.setISPntSc_S(_mat(body.I_Sc_S))
    sb.setDCM_S0P(_mat(body.dcm_S0P))
    sb.setR_ScS_S(_col(body.r_ScS_S))
    sb.setR_SP_P(_col(body.r_SP_P))
    sb.setSHat_S(_col(body.s_hat_S))
    sb.setThetaInit(body.hinge.theta)
    sb.setThetaDotInit(body.hinge.theta_dot)
    sb.setK(body.hinge.k)
    sb.setC(body.hinge.c)


def initial_C_state(model: Model, hub: HubState) -> tuple[np.ndarray, np.ndarray]:
    """r_CN_N, v_CN_N from B's state: r_C = r_B + [NB] c, v_C = v_B + [NB] cdot."""
    if hub.r_CN_N is not None:
        return np.asarray(hub.r_CN_N, float), np.asarray(hub.v_CN_N, float)
    theta = [b.hinge.theta for ch in model.chains for b in ch.bodies]
    theta_dot = [b.hinge.theta_dot for ch in model.chains for b in ch.bodies]
    em = energy_momentum(model, np.asarray(hub.omega_BN_B, float), theta, theta_dot)
    NB = mrp_to_dcm(np.asarray(hub.sigma_BN, float)).T
    r_C = np.asarray(hub.r_BN_N, float) + NB @ em.c_B
    v_C = np.asarray(hub.v_BN_N, float) + NB @ em.cdot_B
    return r_C, v_C


def basilisk_task(dt: float, prefix: str):
    """A Basilisk simulation with one process ``<prefix>_process`` running one
    task ``<prefix>_task`` of period ``dt`` (a whole number of nanoseconds,
    Basilisk's clock): (sim, dt_ns)."""
    from Basilisk.utilities import SimulationBaseClass

    dt_ns = int(round(dt * 1e9))
    if dt_ns <= 0 or abs(dt_ns - dt * 1e9) > 1e-6 * dt * 1e9:
        raise ValueError(f"dt = {dt} s is not a whole number of nanoseconds (Basilisk's clock)")
    sim = SimulationBaseClass.SimBaseClass()
    sim.SetProgressBar(False)
    proc = sim.CreateNewProcess(f"{prefix}_process")
    proc.addTask(sim.CreateNewTask(f"{prefix}_task", dt_ns))
    return sim, dt_ns


def basilisk_spacecraft(model: Model, hub: HubState, tag: str):
    """Basilisk's Spacecraft with the model's hub and its initial state (C's,
    from the hub's state and the bodies')."""
    from Basilisk.simulation import spacecraft

    sc = spacecraft.Spacecraft()
    sc.ModelTag = tag
    sc.hub.mHub = model.hub.mass
    sc.hub.IHubPntBc_B = _mat(model.hub.I_Bc_B)
    sc.hub.r_BcB_B = _col(model.hub.r_BcB_B)
    r_C, v_C = initial_C_state(model, hub)
    sc.hub.r_CN_NInit = _col(r_C)
    sc.hub.v_CN_NInit = _col(v_C)
    sc.hub.sigma_BNInit = _col(hub.sigma_BN)
    sc.hub.omega_BN_BInit = _col(hub.omega_BN_B)
    return sc


def build_basilisk(model: Model, hub: HubState = HubState(), loads: Loads = Loads(),
                   dt: float = 0.01) -> BasiliskSim:
    """Spacecraft, one SpinningBodyNDOFStateEffector per chain, gravity, constant
    hub loads, motor torques and references, in a task of period ``dt`` (RK4)."""
    from Basilisk.architecture import messaging
    from Basilisk.simulation import spinningBodyNDOFStateEffector as sbnd

    sim, dt_ns = basilisk_task(dt, "kc")
    sc = basilisk_spacecraft(model, hub, "kc_spacecraft")

    keep, effectors = [], []
    for chain in model.chains:
        if chain.bodies[-1].mass <= 0.0:
            # kanechain accepts a massless tip with inertia; Basilisk's Reset refuses it
            raise ValueError(f"{chain.bodies[-1].where}: Basilisk needs the last body of a chain "
                             "to have mass")
        eff = sbnd.SpinningBodyNDOFStateEffector()
        tag = f"kc{next(_names)}_{chain.name}"
        eff.ModelTag = tag
        eff.setNameOfThetaState(tag + "_theta")
        eff.setNameOfThetaDotState(tag + "_thetaDot")
        for body in chain.bodies:
            sb = _spinning_body(body, sbnd)
            eff.addSpinningBody(sb)
            keep.append(sb)
        u = [b.hinge.u_motor for b in chain.bodies]
        if any(u):
            if chain.n > MAX_MOTOR_TORQUES:
                raise ValueError(f"{chain.name}: Basilisk's motor-torque message holds at most "
                                 f"{MAX_MOTOR_TORQUES} torques, the chain has {chain.n} bodies")
            payload = messaging.ArrayMotorTorqueMsgPayload()
            payload.motorTorque = u + [0.0] * (MAX_MOTOR_TORQUES - len(u))
            msg = messaging.ArrayMotorTorqueMsg().write(payload)
            eff.motorTorqueInMsg.subscribeTo(msg)
            keep.append(msg)
        locked = [int(b.hinge.locked) for b in chain.bodies]
        if any(locked):
            if chain.n > MAX_MOTOR_TORQUES:
                raise ValueError(f"{chain.name}: Basilisk's lock message holds at most "
                                 f"{MAX_MOTOR_TORQUES} flags, the chain has {chain.n} bodies")
            payload = messaging.ArrayEffectorLockMsgPayload()
            payload.effectorLockFlag = locked + [0] * (MAX_MOTOR_TORQUES - len(locked))
            msg = messaging.ArrayEffectorLockMsg().write(payload)
            eff.motorLockInMsg.subscribeTo(msg)
            keep.append(msg)
        for i, body in enumerate(chain.bodies):
            if body.hinge.theta_ref or body.hinge.theta_dot_ref:
                payload = messaging.HingedRigidBodyMsgPayload()
                payload.theta = body.hinge.theta_ref
                payload.thetaDot = body.hinge.theta_dot_ref
                msg = messaging.HingedRigidBodyMsg().write(payload)
                eff.spinningBodyRefInMsgs[i].subscribeTo(msg)
                keep.append(msg)
        sc.addStateEffector(eff)
        effectors.append(eff)
        # before the spacecraft, so its t = 0 energy sees the references
        sim.AddModelToTask("kc_task", eff)

    if any(loads.L_B) or any(loads.F_N):
        from Basilisk.simulation import extForceTorque
        ext = extForceTorque.ExtForceTorque()
        ext.ModelTag = "kc_loads"
        ext.extTorquePntB_B = _col(loads.L_B)
        ext.extForce_N = _col(loads.F_N)
        sc.addDynamicEffector(ext)
        sim.AddModelToTask("kc_task", ext)
        keep.append(ext)

    if loads.mu is not None:
        from Basilisk.simulation import gravityEffector, spacecraft
        body = gravityEffector.GravBodyData()
        body.planetName = "central_body"
        body.mu = float(loads.mu)
        body.isCentralBody = True
        sc.gravField.gravBodies = spacecraft.GravBodyVector([body])
        keep.append(body)
        if loads.gravity_gradient:
            from Basilisk.simulation import GravityGradientEffector
            gg = GravityGradientEffector.GravityGradientEffector()
            gg.ModelTag = "kc_gravity_gradient"
            gg.addPlanetName(body.planetName)
            sc.addDynamicEffector(gg)
            sim.AddModelToTask("kc_task", gg)
            keep.append(gg)
    elif loads.gravity_gradient:
        raise ValueError("the gravity gradient needs gravity (mu)")

    sim.AddModelToTask("kc_task", sc)
    sim.InitializeSimulation()
    if hub.r_CN_N is None:
        # B's state exactly as given, not rebuilt from C's by Basilisk (which
        # would change r_BN_N by round-off of |r_CN_N|)
        dm = sc.dynManager
        dm.getStateObject(sc.hub.nameOfHubPosition).setState(_col(hub.r_BN_N))
        dm.getStateObject(sc.hub.nameOfHubVelocity).setState(_col(hub.v_BN_N))
    return BasiliskSim(sim, sc, effectors, dt_ns, keep)


@dataclass
class History:
    t: np.ndarray          # (K,)
    r_BN_N: np.ndarray     # (K, 3)
    v_BN_N: np.ndarray
    sigma_BN: np.ndarray
    omega_BN_B: np.ndarray
    theta: np.ndarray      # (K, n_total), chains in model order
    theta_dot: np.ndarray

    @classmethod
    def from_states(cls, t, X, n_total: int) -> "History":
        X = np.asarray(X, float)
        n = n_total
        return cls(np.asarray(t, float), X[:, 0:3], X[:, 3:6], X[:, 6:9], X[:, 9:12],
                   X[:, 12:12 + n], X[:, 12 + n:12 + 2 * n])


def run_basilisk(model: Model, hub: HubState = HubState(), loads: Loads = Loads(), *,
                 dt: float, steps: int, output_every: int = 1) -> History:
    """Integrate ``steps`` RK4 steps of ``dt``; record t = 0 and every
    ``output_every`` steps (and the last step)."""
    bsk = build_basilisk(model, hub, loads, dt)
    t, X = [0.0], [bsk.state()]
    done = 0
    while done < steps:
        k = min(output_every, steps - done)
        bsk.advance(k)
        done += k
        t.append(bsk.sim.TotalSim.CurrentNanos * 1e-9)
        X.append(bsk.state())
    return History.from_states(t, X, model.n_total)


def from_scenario(scenario) -> tuple[Model, HubState, Loads]:
    """The Basilisk inputs of a ``kanechain.scenario.Scenario``.  Refuses what
    Basilisk's effector cannot take from constant messages: time-varying
    reference profiles and the hub attitude controller."""
    from kanechain.scenario.orbit import Orbit
    from kanechain.scenario import CenterOfMass, PointB

    if scenario.profiles:
        raise ValueError("reference profiles have no Basilisk counterpart here")
    if scenario.controller is not None:
        raise ValueError("the hub attitude controller has no Basilisk counterpart here")
    hs = scenario.hub_state
    common = dict(sigma_BN=tuple(hs.sigma_BN), omega_BN_B=tuple(hs.omega_BN_B))
    tr = hs.translation
    if tr is None:
        hub = HubState(**common)
    elif isinstance(tr, PointB):
        hub = HubState(r_BN_N=tuple(tr.r_BN_N), v_BN_N=tuple(tr.v_BN_N), **common)
    elif isinstance(tr, CenterOfMass):
        hub = HubState(r_CN_N=tuple(tr.r_CN_N), v_CN_N=tuple(tr.v_CN_N), **common)
    elif isinstance(tr, Orbit):
        r, v = tr.state(scenario.gravity.mu)
        hub = HubState(r_CN_N=tuple(r), v_CN_N=tuple(v), **common)
    else:
        raise ValueError(f"unknown translation {tr!r}")
    loads = Loads(mu=None if scenario.gravity is None else scenario.gravity.mu,
                  L_B=tuple(scenario.loads.L_B), F_N=tuple(scenario.loads.F_N),
                  gravity_gradient=bool(scenario.gravity is not None and scenario.gravity.gradient))
    return scenario.model, hub, loads
