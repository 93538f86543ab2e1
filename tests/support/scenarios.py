"""Random general scenarios for the tests (seeded), over the one random
model generator ``derivation.samples`` ("general" as the developers' guide
asks: random unit axes, centers of mass not orthogonal to the axes, full
inertia tensors, a hub center of mass off B, nonzero rates), and
``fuse_locked``, the rigid body a locked chain must move like.
"""

from __future__ import annotations

import numpy as np

from kanechain.derivation import samples
from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model
from kanechain.derivation.reference import prv_dcm, tilde
from kanechain.scenario import Gravity, HubState, Loads, PointB, Scenario, Simulation
from kanechain.scenario.orbit import Orbit

MU_EARTH = 3.986004415e14


def spring_hinge(*, spring: bool = True, inputs: bool = False):
    """Hinge inputs for ``samples.random_body``: a nonzero angle and rate;
    ``spring`` a stiffness near the hinge's own inertia (modes near 1 rad/s)
    and a reference angle; ``inputs`` damping, a motor torque and a reference
    rate too (not conservative)."""
    def draw(rng, body: Body) -> Hinge:
        kw = dict(theta=rng.uniform(-1.0, 1.0), theta_dot=rng.uniform(-0.5, 0.5))
        s, r = body.s_hat_S, body.r_ScS_S
        I_axis = float(s @ (body.I_Sc_S - body.mass * tilde(r) @ tilde(r)) @ s)
        if spring:
            kw.update(k=rng.uniform(0.2, 1.0) * I_axis, theta_ref=rng.uniform(-0.5, 0.5))
        if inputs:
            kw.update(c=rng.uniform(0.1, 0.5) * I_axis, u_motor=rng.uniform(-1.0, 1.0),
                      theta_dot_ref=rng.uniform(-0.1, 0.1))
        return Hinge(**kw)
    return draw


def random_model(rng, sizes, *, spring: bool = True, inputs: bool = False) -> Model:
    """``samples.random_model`` at spacecraft scale (a 200-800 kg hub, 2-20 kg
    bodies) with ``spring_hinge`` inputs; chains chain1, chain2, ..."""
    return samples.random_model(rng, sizes, hinge=spring_hinge(spring=spring, inputs=inputs),
                                hub_mass=(200.0, 800.0), body_mass=(2.0, 20.0),
                                names=[f"chain{k + 1}" for k in range(len(sizes))])


def random_scenario(seed: int, sizes, *, gravity: bool, duration: float = 1.0, dt: float = 1e-4,
                    output_dt: float | None = None, inputs: bool = False, spring: bool = True,
                    integrator: str = "rk4", **sim) -> Scenario:
    """A random general scenario: conservative unless ``inputs``."""
    rng = np.random.default_rng(seed)
    model = random_model(rng, sizes, spring=spring, inputs=inputs)
    translation = None
    if gravity:
        translation = Orbit(a=rng.uniform(7.0e6, 9.0e6), e=rng.uniform(0.0, 0.2),
                            i=rng.uniform(0.0, 1.0), raan=rng.uniform(0.0, 6.0),
                            argp=rng.uniform(0.0, 6.0), f=rng.uniform(0.0, 6.0))
    else:
        translation = PointB(rng.uniform(-10.0, 10.0, 3), rng.uniform(-1.0, 1.0, 3))
    state = HubState(sigma_BN=rng.uniform(-0.4, 0.4, 3), omega_BN_B=rng.uniform(-0.2, 0.2, 3),
                     translation=translation)
    return Scenario(model=model,
                    simulation=Simulation(duration=duration, dt=dt, output_dt=output_dt,
                                          integrator=integrator, **sim),
                    hub_state=state, gravity=Gravity(MU_EARTH) if gravity else None,
                    loads=Loads(), name=f"random {seed} {tuple(sizes)}")


def fuse_locked(model: Model) -> Model:
    """The same mechanical system with every locked hinge replaced by a rigid
    joint: a locked body merges into its parent (the previous body, or the
    hub), and its children are re-expressed in the parent's frame.  A locked
    chain of the compiled kernel must move exactly like this one."""
    hub = model.hub
    hub_parts = []  # (mass, r_c/B, I about own CoM in B)
    chains = []
    for chain in model.chains:
        out: list[dict] = []  # bodies in construction, their own frames
        # transform from the current "parent frame" P' of the next body to the
        # frame the next body's r_SP_P/dcm_S0P refer to: origin shift, rotation
        parent_R = np.eye(3)      # [P P']: maps P' components to the true parent's
        parent_shift = np.zeros(3)  # origin of P' (a locked body's hinge) in parent comps
        for body in chain.bodies:
            r_SP = parent_shift + parent_R @ body.r_SP_P
            dcm = body.dcm_S0P @ parent_R.T      # [S0 P] from [S0 P'] [P' P]
            if body.hinge.locked:
                # frame of this body in its parent: [S P] = [S S0(theta)] [S0 P]
                dcm_SP = prv_dcm(body.s_hat_S, body.hinge.theta) @ dcm
                R_PS = dcm_SP.T
                r_c_P = r_SP + R_PS @ body.r_ScS_S
                I_P = R_PS @ body.I_Sc_S @ R_PS.T
                if out:
                    _merge(out[-1], body.mass, r_c_P, I_P)
                else:
                    hub_parts.append((body.mass, r_c_P, I_P))
                parent_R, parent_shift = R_PS, r_SP
            else:
                out.append(dict(mass=body.mass, I_Sc_S=body.I_Sc_S.copy(), r_ScS_S=body.r_ScS_S.copy(),
                                r_SP_P=r_SP, s_hat_S=body.s_hat_S, dcm_S0P=dcm, hinge=body.hinge,
                                where=body.where))
                parent_R, parent_shift = np.eye(3), np.zeros(3)
        bodies = [Body(**d) for d in out]
        if bodies:
            chains.append(Chain(chain.name, bodies))
    m, c, I = hub.mass, hub.r_BcB_B.copy(), hub.I_Bc_B.copy()
    for mp, rp, Ip in hub_parts:
        m, c, I = _combine(m, c, I, mp, rp, Ip)
    return Model(Hub(m, I, c), chains)


def _combine(m1, c1, I1, m2, c2, I2):
    """Mass, CoM and inertia about the CoM of two rigid parts (same frame)."""
    m = m1 + m2
    c = (m1 * c1 + m2 * c2) / m
    d1, d2 = c1 - c, c2 - c
    I = I1 - m1 * tilde(d1) @ tilde(d1) + I2 - m2 * tilde(d2) @ tilde(d2)
    return m, c, 0.5 * (I + I.T)


def _merge(target: dict, mass, r_c_P, I_P) -> None:
    """Add a part to a body: the part is given in the body's own frame
    relative to its hinge point, the frame its locked child's r_SP_P uses."""
    m, c, Ic = _combine(target["mass"], target["r_ScS_S"], target["I_Sc_S"], mass, r_c_P, I_P)
    target.update(mass=m, r_ScS_S=c, I_Sc_S=Ic)
