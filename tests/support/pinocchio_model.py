"""The same system as a Pinocchio kinematic tree, and the state conversions.

A kanechain ``Model`` (one hub, chains of single-axis bodies) is a tree:

- root joint: a free flyer whose frame is the hub frame B with origin at the
  point B, carrying the hub's inertia (mass, CoM ``r_BcB_B``, inertia about
  the CoM ``I_Bc_B``, all in B);
- body i of a chain: a revolute joint about ``s_hat_S`` (``RX``/``RY``/``RZ``
  when the axis is exactly a coordinate axis, ``RevoluteUnaligned``
  otherwise) whose frame is S_i, placed in its parent's frame by
  ``parent_M_child = (R = [P S_i0] = dcm_S0P^T, p = r_SP_P)``, carrying
  ``(mass, r_ScS_S, I_Sc_S)``.  Pinocchio's revolute joint rotates the child
  by ``exp(theta [s~])`` (child to parent), which is ``[S_i0 S_i] =
  [S_i S_i0]^T`` of the scenario spec, so the joint angle is ``theta_i``
  itself.  Each chain is one branch off the root, added in chain order, so
  Pinocchio's ``v[6:]`` is kanechain's stacked ``theta_dot``.

Pinocchio's free-flyer velocity is in the LOCAL frame (``v[0:3] = v_BN_B``,
``v[3:6] = omega_BN_B``) and ``aba`` returns the spatial acceleration of the
hub in B, whose linear part is ``d/dt (v_BN_B)`` of the B components; the
inertial (classical) acceleration of the point B is that plus ``omega x v``.
Gravity is zero, as in the kernel; the external force at B and torque about
B are Pinocchio's external force on the root joint, expressed in its frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kanechain.derivation.model import Model
from kanechain.derivation.reference import mrp_to_dcm

_AXIS_JOINTS = ((np.array([1.0, 0.0, 0.0]), pin.JointModelRX),
                (np.array([0.0, 1.0, 0.0]), pin.JointModelRY),
                (np.array([0.0, 0.0, 1.0]), pin.JointModelRZ))


def revolute_joint(s_hat_S: np.ndarray, exact_axes: bool = True):
    """Pinocchio's joint for a rotation about the unit axis s_hat_S."""
    if exact_axes:
        for axis, joint in _AXIS_JOINTS:
            if np.array_equal(s_hat_S, axis):
                return joint()
    return pin.JointModelRevoluteUnaligned(np.array(s_hat_S, dtype=float))


def to_pinocchio(model: Model, exact_axes: bool = True) -> pin.Model:
    """The Pinocchio model of a kanechain model (module docstring)."""
    for chain in model.chains:
        for body in chain.bodies:
            if body.hinge.locked:
                raise ValueError(f"{body.where}: locked hinges are not mapped to Pinocchio")
    pm = pin.Model()
    pm.gravity = pin.Motion.Zero()
    hub = model.hub
    root = pm.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "hub")
    pm.appendBodyToJoint(root, pin.Inertia(hub.mass, hub.r_BcB_B, hub.I_Bc_B), pin.SE3.Identity())
    for chain in model.chains:
        parent = root
        for i, body in enumerate(chain.bodies):
            placement = pin.SE3(np.array(body.dcm_S0P).T, np.array(body.r_SP_P))
            joint = pm.addJoint(parent, revolute_joint(body.s_hat_S, exact_axes), placement,
                                f"{chain.name}.body[{i + 1}]")
            pm.appendBodyToJoint(joint, pin.Inertia(body.mass, body.r_ScS_S, body.I_Sc_S),
                                 pin.SE3.Identity())
            parent = joint
    return pm


@dataclass(frozen=True)
class PinocchioInputs:
    """Arguments of ``pinocchio.aba`` for one kanechain state."""

    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    fext: list  # one pin.Force per joint, universe first


def pinocchio_inputs(pm: pin.Model, omega_BN_B, theta, theta_dot, u, F_B, L_B,
                     v_BN_B=(0.0, 0.0, 0.0), sigma_BN=(0.0, 0.0, 0.0),
                     r_BN_N=(0.0, 0.0, 0.0)) -> PinocchioInputs:
    """Free-flyer configuration (position of B in N, quaternion of [NB]) and
    LOCAL velocity; the hub's attitude, position and velocity of B do not
    change the B-frame accelerations, which the cross-check proves by
    drawing them at random."""
    dcm_NB = mrp_to_dcm(np.asarray(sigma_BN, float)).T
    quat = pin.Quaternion(dcm_NB).coeffs()  # x, y, z, w
    q = np.concatenate([np.asarray(r_BN_N, float), quat, np.asarray(theta, float)])
    v = np.concatenate([np.asarray(v_BN_B, float), np.asarray(omega_BN_B, float),
                        np.asarray(theta_dot, float)])
    tau = np.concatenate([np.zeros(6), np.asarray(u, float)])
    fext = [pin.Force.Zero() for _ in range(pm.njoints)]
    fext[1] = pin.Force(np.asarray(F_B, float), np.asarray(L_B, float))
    return PinocchioInputs(q, v, tau, fext)


def kanechain_accelerations(ddq: np.ndarray, v: np.ndarray):
    """(rddot_BN_B, omegadot_BN_B, theta_ddot) from aba's ddq and the LOCAL v:
    the classical acceleration of B is the spatial one plus omega x v."""
    a_lin, omegadot = ddq[0:3], ddq[3:6]
    rddot = a_lin + np.cross(v[3:6], v[0:3])
    return rddot, omegadot.copy(), ddq[6:].copy()


def aba_accelerations(pm: pin.Model, data: pin.Data, inputs: PinocchioInputs):
    """Pinocchio's articulated-body accelerations in kanechain's variables."""
    ddq = pin.aba(pm, data, inputs.q, inputs.v, inputs.tau, inputs.fext)
    return kanechain_accelerations(np.array(ddq), inputs.v)


def dump_text(pm: pin.Model, inputs: PinocchioInputs) -> str:
    """The tree and one state as plain numbers for the C++ timing program
    (benchmarks/cpp/pinocchio_aba_bench.cpp), so it times exactly the model
    checked here.  Per joint after the root: parent, joint code (x, y, z or
    u with the axis), placement (R row-major, p), inertia (m, c, I about c)."""
    rows = [f"njoints {pm.njoints - 1} nq {pm.nq} nv {pm.nv}"]
    for j in range(1, pm.njoints):
        name = pm.joints[j].shortname()
        if name == "JointModelFreeFlyer":
            code = "f"
        elif name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
            code = name[-1].lower()
        elif name == "JointModelRevoluteUnaligned":
            code = "u " + " ".join(repr(float(a)) for a in pm.joints[j].extract().axis)
        else:
            raise ValueError(f"joint {j}: {name} has no text form")
        M = pm.jointPlacements[j]
        inertia = pm.inertias[j]
        nums = [*M.rotation.ravel(), *M.translation, inertia.mass, *inertia.lever,
                *inertia.inertia.ravel()]
        rows.append(f"joint {pm.parents[j]} {code} " + " ".join(repr(float(x)) for x in nums))
    for name, vec in (("q", inputs.q), ("v", inputs.v), ("tau", inputs.tau)):
        rows.append(name + " " + " ".join(repr(float(x)) for x in vec))
    f = inputs.fext[1]
    rows.append("fext " + " ".join(repr(float(x)) for x in (*f.linear, *f.angular)))
    return "\n".join(rows) + "\n"
