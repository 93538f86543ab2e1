"""The same hub with one reaction wheel or one VSCMG run through Basilisk's
Spacecraft + ReactionWheelStateEffector or VSCMGStateEffector: the
independent implementations of the motor limits and friction kanechain's
wheels and VSCMGs are checked against.

Mapping notes (Basilisk 2.12.1):
- The wheel is Basilisk's ``JitterFullyCoupled`` model, which carries the
  wheel's mass and full inertia itself (its ``BalancedWheels`` model expects
  them in the hub): ``gsHat_B``, ``w2Hat0_B``, ``w3Hat0_B`` are the rows of
  the wheel body's ``dcm_S0P``; ``Js``, ``Jt``, ``Jg`` and ``U_d = J13`` its
  inertia, ``U_s = mass * d`` with ``d`` the CoM offset along w2.
- The VSCMG is Basilisk's ``vscmgBalancedWheels`` model: gimbal and wheel
  centres of mass at the gimbal pivot ``rGB_B``, gimbal inertia
  diag(IG1, IG2, IG3) and wheel inertia diag(IW1, IW2 = IW3) in the gimbal
  frame [gs, gt, gg]; it has no wheel-angle state, so its history carries
  the gimbal angle and the rates only.
- Limits and friction map one to one (``u_max``, ``u_min``, ``Omega_max``,
  ``P_max``, ``fCoulomb``, ``fStatic``, ``betaStatic``, ``cViscous``,
  ``omegaLimitCycle``; for the VSCMG ``u_s_max``, ``u_s_min``,
  ``Omega_max``, ``u_s_f``, ``u_g_max``, ``u_g_min``, ``u_g_f``, and the
  ramps through ``wheelLinearFrictionRatio``, ``gimbalLinearFrictionRatio``
  and ``gammaDot_max``, see run_vscmg); an unset kanechain limit is
  Basilisk's "off" value (-1, or 0 for u_min).
- The commands are one stand-alone message.  The effector is added to the
  task before the spacecraft, so at every task time it limits the command
  from the speeds at the start of the step the spacecraft then integrates,
  holding the result over that step.
"""

from __future__ import annotations

import itertools

import numpy as np

from .basilisk_model import History, HubState, _col, basilisk_spacecraft, basilisk_task

_names = itertools.count()


def _given(act, name: str, off: float) -> float:
    value = None if act is None else getattr(act, name)
    return off if value is None else value


def _simulation(scenario, effector, keep, state_names):
    """Spacecraft with the scenario's hub (PointB translation), the effector
    added to the task before it; returns a function stepping it ``steps``
    times and returning (t, X), X the rows [hub states, *state_names]."""
    sim, dt_ns = basilisk_task(scenario.simulation.dt, "act")
    hs = scenario.hub_state
    hub = HubState(r_BN_N=tuple(hs.translation.r_BN_N), v_BN_N=tuple(hs.translation.v_BN_N),
                   sigma_BN=tuple(hs.sigma_BN), omega_BN_B=tuple(hs.omega_BN_B))
    sc = basilisk_spacecraft(scenario.model, hub, "act_spacecraft")
    sc.addStateEffector(effector)
    sim.AddModelToTask("act_task", effector)
    sim.AddModelToTask("act_task", sc)
    sim.InitializeSimulation()
    dm = sc.dynManager
    dm.getStateObject(sc.hub.nameOfHubPosition).setState(_col(hub.r_BN_N))
    dm.getStateObject(sc.hub.nameOfHubVelocity).setState(_col(hub.v_BN_N))
    names = (sc.hub.nameOfHubPosition, sc.hub.nameOfHubVelocity, sc.hub.nameOfHubSigma,
             sc.hub.nameOfHubOmega) + tuple(state_names)

    def state():
        return np.concatenate([np.asarray(dm.getStateObject(name).getState(), float).ravel()
                               for name in names])

    def advance(steps: int):
        t, X = [0.0], [state()]
        for _ in range(steps):
            sim.ConfigureStopTime(sim.TotalSim.CurrentNanos + dt_ns)
            sim.ExecuteSimulation()
            t.append(sim.TotalSim.CurrentNanos * 1e-9)
            X.append(state())
        _alive = (keep, sc)  # noqa: F841  the messages and configs outlive the run
        return np.asarray(t), np.asarray(X)

    return advance


def run_wheel(scenario, steps: int) -> History:
    """``steps`` RK4 steps of the scenario's dt: a hub and one
    ``reaction_wheel`` chain; theta = the wheel angle, theta_dot = Omega."""
    from Basilisk.architecture import messaging
    from Basilisk.simulation import reactionWheelStateEffector

    (chain,) = scenario.model.chains
    (body,) = chain.bodies
    hinge, act = body.hinge, body.hinge.actuator
    W = np.asarray(body.dcm_S0P, float)
    I_W = np.asarray(body.I_Sc_S, float)
    rw = reactionWheelStateEffector.RWConfigPayload()
    rw.RWModel = messaging.JitterFullyCoupled
    rw.gsHat_B, rw.w2Hat0_B, rw.w3Hat0_B = _col(W[0]), _col(W[1]), _col(W[2])
    rw.rWB_B = _col(body.r_SP_P)
    rw.mass = body.mass
    rw.Js, rw.Jt, rw.Jg = I_W[0, 0], I_W[1, 1], I_W[2, 2]
    rw.U_d = I_W[0, 2]
    rw.U_s = body.mass * body.r_ScS_S[1]
    rw.Omega = hinge.theta_dot
    rw.theta = hinge.theta
    rw.cViscous = hinge.c
    rw.u_max = _given(act, "u_max", -1.0)
    rw.u_min = _given(act, "u_min", 0.0)
    rw.Omega_max = _given(act, "Omega_max", -1.0)
    rw.P_max = _given(act, "P_max", -1.0)
    rw.fCoulomb = _given(act, "f_coulomb", 0.0)
    rw.fStatic = _given(act, "f_static", 0.0)
    rw.betaStatic = _given(act, "beta_static", -1.0)
    rw.omegaLimitCycle = _given(act, "Omega_limit_cycle", 1e-4)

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
    advance = _simulation(scenario, eff, (rw, cmd, eff), (tag + "_thetas", tag + "_Omegas"))
    return History.from_states(*advance(steps), 1)


def run_vscmg(scenario, steps: int) -> History:
    """``steps`` RK4 steps: a hub and one balanced ``vscmg`` chain (massive
    gimbal with diagonal inertia, wheel at the pivot, J_t its two transverse
    moments).  theta = [gimbal angle], theta_dot = [gimbal rate, Omega]."""
    from Basilisk.architecture import messaging
    from Basilisk.simulation import vscmgStateEffector

    (chain,) = scenario.model.chains
    gimbal, wheel = chain.bodies
    G = np.asarray(gimbal.dcm_S0P, float)
    I_G = np.asarray(gimbal.I_Sc_S, float)
    I_W = np.asarray(wheel.I_Sc_S, float)
    ga, wa = gimbal.hinge.actuator, wheel.hinge.actuator
    v = messaging.VSCMGConfigMsgPayload()
    v.VSCMGModel = messaging.vscmgBalancedWheels
    v.rGB_B = _col(gimbal.r_SP_P)
    v.gsHat0_B, v.gtHat0_B, v.ggHat_B = _col(G[0]), _col(G[1]), _col(G[2])
    v.massG, v.massW = gimbal.mass, wheel.mass
    v.IG1, v.IG2, v.IG3 = I_G[0, 0], I_G[1, 1], I_G[2, 2]
    v.IW1, v.IW2, v.IW3 = I_W[0, 0], I_W[1, 1], I_W[2, 2]
    v.U_s = v.U_d = v.l = v.L = 0.0
    v.rGcG_G = _col((0.0, 0.0, 0.0))
    v.gamma, v.gammaDot = gimbal.hinge.theta, gimbal.hinge.theta_dot
    v.Omega = wheel.hinge.theta_dot
    v.u_s_max = _given(wa, "u_max", -1.0)
    v.u_s_min = _given(wa, "u_min", 0.0)
    v.Omega_max = _given(wa, "Omega_max", -1.0)
    v.u_s_f = _given(wa, "f_coulomb", 0.0)
    v.u_g_max = _given(ga, "u_max", -1.0)
    v.u_g_min = _given(ga, "u_min", 0.0)
    v.u_g_f = _given(ga, "f_coulomb", 0.0)
    # the friction ramps: the wheel's half-width is Omega_max
    # wheelLinearFrictionRatio; the gimbal's, switched on by
    # gimbalLinearFrictionRatio > 0, is gammaDot_max wheelLinearFrictionRatio
    # in Basilisk's source but gammaDot_max gimbalLinearFrictionRatio in the
    # bsk 2.12.1 wheel (measured), so both ratios are set equal; a wheel
    # without a speed limit gets one no run reaches
    w_lc = 0.0 if wa is None else wa.ramp
    g_lc = 0.0 if ga is None else ga.ramp
    v.wheelLinearFrictionRatio = v.gimbalLinearFrictionRatio = -1.0
    v.gammaDot_max = -1.0
    if w_lc > 0.0 or g_lc > 0.0:
        if v.Omega_max <= 0.0:
            v.Omega_max = 1e6
        v.wheelLinearFrictionRatio = w_lc / v.Omega_max if w_lc > 0.0 else 1e-300
    if g_lc > 0.0:
        v.gimbalLinearFrictionRatio = v.wheelLinearFrictionRatio
        v.gammaDot_max = g_lc / v.wheelLinearFrictionRatio

    eff = vscmgStateEffector.VSCMGStateEffector()
    tag = f"cmg{next(_names)}"
    eff.ModelTag = tag
    eff.nameOfVSCMGOmegasState = tag + "_Omegas"
    eff.nameOfVSCMGThetasState = tag + "_thetas"
    eff.nameOfVSCMGGammasState = tag + "_gammas"
    eff.nameOfVSCMGGammaDotsState = tag + "_gammaDots"
    eff.AddVSCMG(v)
    payload = messaging.VSCMGArrayTorqueMsgPayload()
    payload.wheelTorque = [wheel.hinge.u_motor] + [0.0] * 35
    payload.gimbalTorque = [gimbal.hinge.u_motor] + [0.0] * 35
    cmd = messaging.VSCMGArrayTorqueMsg().write(payload)
    eff.cmdsInMsg.subscribeTo(cmd)
    advance = _simulation(scenario, eff, (v, cmd, eff),
                          (tag + "_gammas", tag + "_gammaDots", tag + "_Omegas"))
    t, X = advance(steps)
    return History(t, X[:, 0:3], X[:, 3:6], X[:, 6:9], X[:, 9:12], X[:, 12:13], X[:, 13:15])
