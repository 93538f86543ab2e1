"""The same hub and reaction wheel run through Basilisk's Spacecraft +
ReactionWheelStateEffector: the independent implementation of the motor
limits and friction kanechain's wheels are checked against.

Mapping notes (Basilisk 2.12.1):
- The wheel is Basilisk's ``JitterFullyCoupled`` model, which carries the
  wheel's mass and full inertia itself (its ``BalancedWheels`` model expects
  them in the hub): ``gsHat_B``, ``w2Hat0_B``, ``w3Hat0_B`` are the rows of
  the wheel body's ``dcm_S0P``; ``Js``, ``Jt``, ``Jg`` and ``U_d = J13`` its
  inertia, ``U_s = mass * d`` with ``d`` the CoM offset along w2.
- Limits and friction map one to one (``u_max``, ``u_min``, ``Omega_max``,
  ``P_max``, ``fCoulomb``, ``fStatic``, ``betaStatic``, ``cViscous``); an
  unset kanechain limit is Basilisk's "off" value (-1, or 0 for u_min).
- The motor command is one stand-alone ArrayMotorTorqueMsg.  The wheel
  effector is added to the task before the spacecraft, so at every task
  time it limits the command from the wheel speed at the start of the step
  the spacecraft then integrates (its ``ConfigureRWRequests``), holding it
  over that step.
"""

from __future__ import annotations

import itertools

import numpy as np

from .basilisk_model import History, _col, _mat, initial_C_state

_names = itertools.count()


def run_wheel(scenario, steps: int) -> History:
    """Integrate ``steps`` RK4 steps of the scenario's dt: a hub (state
    as PointB) and one ``reaction_wheel`` chain.  Returns the states with
    theta = the wheel angle, theta_dot = Omega."""
    from Basilisk.architecture import messaging
    from Basilisk.simulation import reactionWheelStateEffector, spacecraft
    from Basilisk.utilities import SimulationBaseClass

    from .basilisk_model import HubState

    model = scenario.model
    (chain,) = model.chains
    (body,) = chain.bodies
    hinge, act = body.hinge, body.hinge.actuator
    dt = scenario.simulation.dt
    dt_ns = int(round(dt * 1e9))

    sim = SimulationBaseClass.SimBaseClass()
    sim.SetProgressBar(False)
    proc = sim.CreateNewProcess("rw_process")
    proc.addTask(sim.CreateNewTask("rw_task", dt_ns))

    hs = scenario.hub_state
    tr = hs.translation
    hub = HubState(r_BN_N=tuple(tr.r_BN_N), v_BN_N=tuple(tr.v_BN_N),
                   sigma_BN=tuple(hs.sigma_BN), omega_BN_B=tuple(hs.omega_BN_B))
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "rw_spacecraft"
    sc.hub.mHub = model.hub.mass
    sc.hub.IHubPntBc_B = _mat(model.hub.I_Bc_B)
    sc.hub.r_BcB_B = _col(model.hub.r_BcB_B)
    r_C, v_C = initial_C_state(model, hub)
    sc.hub.r_CN_NInit = _col(r_C)
    sc.hub.v_CN_NInit = _col(v_C)
    sc.hub.sigma_BNInit = _col(hub.sigma_BN)
    sc.hub.omega_BN_BInit = _col(hub.omega_BN_B)

    W = np.asarray(body.dcm_S0P, float)
    I_W = np.asarray(body.I_Sc_S, float)
    rw = reactionWheelStateEffector.RWConfigPayload()
    rw.RWModel = messaging.JitterFullyCoupled
    rw.gsHat_B = _col(W[0])
    rw.w2Hat0_B = _col(W[1])
    rw.w3Hat0_B = _col(W[2])
    rw.rWB_B = _col(body.r_SP_P)
    rw.mass = body.mass
    rw.Js, rw.Jt, rw.Jg = I_W[0, 0], I_W[1, 1], I_W[2, 2]
    rw.U_d = I_W[0, 2]
    rw.U_s = body.mass * body.r_ScS_S[1]
    rw.Omega = hinge.theta_dot
    rw.theta = hinge.theta
    rw.cViscous = hinge.c

    def given(name, off):
        value = None if act is None else getattr(act, name)
        return off if value is None else value

    rw.u_max = given("u_max", -1.0)
    rw.u_min = given("u_min", 0.0)
    rw.Omega_max = given("Omega_max", -1.0)
    rw.P_max = given("P_max", -1.0)
    rw.fCoulomb = given("f_coulomb", 0.0)
    rw.fStatic = given("f_static", 0.0)
    rw.betaStatic = given("beta_static", -1.0)

    eff = reactionWheelStateEffector.ReactionWheelStateEffector()
    tag = f"rw{next(_names)}"
    eff.ModelTag = tag
    eff.nameOfReactionWheelOmegasState = tag + "_Omegas"
    eff.nameOfReactionWheelThetasState = tag + "_thetas"
    eff.addReactionWheel(rw)
    payload = messaging.ArrayMotorTorqueMsgPayload()
    payload.motorTorque = [hinge.u_motor] + [0.0] * 35
    cmd = messaging.ArrayMotorTorqueMsg().write(payload)
    eff.rwMotorCmdInMsg.subscribeTo(cmd)
    sc.addStateEffector(eff)
    sim.AddModelToTask("rw_task", eff)
    sim.AddModelToTask("rw_task", sc)
    sim.InitializeSimulation()
    dm = sc.dynManager
    dm.getStateObject(sc.hub.nameOfHubPosition).setState(_col(hub.r_BN_N))
    dm.getStateObject(sc.hub.nameOfHubVelocity).setState(_col(hub.v_BN_N))

    def state():
        h = sc.hub
        parts = [np.asarray(dm.getStateObject(name).getState(), float).ravel()
                 for name in (h.nameOfHubPosition, h.nameOfHubVelocity, h.nameOfHubSigma,
                              h.nameOfHubOmega, tag + "_thetas", tag + "_Omegas")]
        return np.concatenate(parts)

    t, X = [0.0], [state()]
    for _ in range(steps):
        sim.ConfigureStopTime(sim.TotalSim.CurrentNanos + dt_ns)
        sim.ExecuteSimulation()
        t.append(sim.TotalSim.CurrentNanos * 1e-9)
        X.append(state())
    _keep = (rw, cmd, eff)  # noqa: F841  alive until the run is read
    return History.from_states(t, X, 1)
