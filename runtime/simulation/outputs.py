"""The interface layer's outputs (issue 12): per-body states, hinge reaction
loads and component outputs, computed from recorded rows.

The frames and points of every body at every row come from the chain's one
forward pass (``derivation.model.chain_frames``, vectorized over the rows);
velocities and accelerations from the kernel's own phase 1 and the loop's
stage derivative at the row, which leave, per body, its inertial angular
velocity, the B-frame velocity of its center of mass and its velocity-product
accelerations, and the hub and hinge accelerations, in the workspace.  This
module reads those slots (by the layout of ``templates.layout``) and turns
them into inertial outputs; nothing here integrates or has dynamics of its
own.

Hinge reaction loads: the force and the torque about S_i that body i's
parent transmits through hinge i to bodies i..N of the chain (Newton-Euler
of those bodies: F_i = sum m_j a_j, L_i = sum I_j alpha_j + omega_j x I_j
omega_j + r_{Sc_j/S_i} x m_j a_j), in S_i components, less the loads on those
bodies (``[[load]]``: F_i -= sum F, L_i -= sum r_{P/S_i} x F + T).
Gravity's uniform field at the system's center of mass loads nothing (the
kernel's accelerations are relative to it); with ``[gravity] gradient`` each
body's share beyond it (the loop's own, ``Simulator.gravity_parts``: a force
at its center of mass and a torque about it) is subtracted as such a load.
The hinge's own torque (motor and spring-damper) is the s_i component of L_i.
"""

from __future__ import annotations

import numpy as np

from ..attitude import dcm_to_mrp_rows, mrp_to_dcm_rows
from ..derivation.model import chain_frames
from ..templates.layout import BODY_SLOTS, HUB_SLOTS, block_size, offsets

_BODY = {o["name"]: o for o in offsets(BODY_SLOTS)}
_HUB = {o["name"]: o for o in offsets(HUB_SLOTS)}
# the body slots read here, in this order
_READ = ("S", "R_S", "R_SC", "I_SC", "OMEGA_SN", "RPRIME_SC", "ACC_BIAS", "ALPHA_BIAS")


def _hub_slot(hub: np.ndarray, name: str) -> np.ndarray:
    o = _HUB[name]
    return hub[:, o["offset"]:o["offset"] + o["size"]]


def workspace_rows(sm, t, X, U, L, F, locked, dynamics: bool, loads=None):
    """Per row the kernel's per-body slots (dict of (K, n, ...) arrays, B
    components) and hub accelerations, after the loop's stage derivative
    with the row's recorded inputs (body loads ``loads`` as recorded, (K,
    n_loads, 9)) or after kinematics alone."""
    slots = [(_BODY[k]["offset"], _BODY[k]["size"]) for k in _READ]
    table, hub, xdot = sm.workspace_rows(t, X, U, L, F, locked, block_size(HUB_SLOTS),
                                         block_size(BODY_SLOTS), slots, dynamics, loads)
    out, col = {}, 0
    for key in _READ:
        size = _BODY[key]["size"]
        a = table[:, :, col:col + size]
        out[key] = a.reshape(a.shape[:2] + ((3, 3) if size == 9 else (3,)))
        col += size
    out["RDDOT"] = _hub_slot(hub, "RDDOT")
    out["OMEGADOT"] = _hub_slot(hub, "OMEGADOT")
    return out, xdot


def frames_rows(model, theta) -> np.ndarray:
    """[B S_i] of every body at every row, (K, n, 3, 3)."""
    parts, lo = [], 0
    for ch in model.chains:
        parts.append(chain_frames(ch, theta[:, lo:lo + ch.n]).dcm_BS)
        lo += ch.n
    return np.concatenate(parts, axis=1) if parts else np.zeros(theta.shape[:1] + (0, 3, 3))


def body_states(ws: dict, dcm_BS, r_BN_N, v_BN_N, sigma_BN, omega_BN_B) -> dict:
    """Per body, N components unless named: hinge point r_SN_N, center of mass
    r_ScN_N and its velocity v_ScN_N, attitude [S N] (dcm_SN) and sigma_SN,
    angular velocity omega_SN_S; (K, n, 3) each, dcm_SN (K, n, 3, 3)."""
    NB = np.swapaxes(mrp_to_dcm_rows(sigma_BN), -1, -2)              # (K, 3, 3)
    to_N = lambda v: np.einsum("kab,knb->kna", NB, v)  # noqa: E731
    r_S, r_Sc = ws["R_S"], ws["R_SC"]
    # inertial velocity of Sc relative to B: r' + omega_B x r (Eq. 22 plus transport)
    v_Sc_B = ws["RPRIME_SC"] + np.cross(omega_BN_B[:, None, :], r_Sc)
    SB = np.swapaxes(dcm_BS, -1, -2)                                 # [S B]
    dcm_SN = SB @ np.swapaxes(NB, -1, -2)[:, None]                   # [S B][B N]
    return dict(
        r_SN_N=r_BN_N[:, None, :] + to_N(r_S),
        r_ScN_N=r_BN_N[:, None, :] + to_N(r_Sc),
        v_ScN_N=v_BN_N[:, None, :] + to_N(v_Sc_B),
        dcm_SN=dcm_SN,
        sigma_SN=dcm_to_mrp_rows(dcm_SN),
        omega_SN_S=np.einsum("knab,knb->kna", SB, ws["OMEGA_SN"]),
    )


def external_loads_B(body_loads, dof_names, loads, r_BN_N, sigma_BN) -> list:
    """The loads on bodies of the chains, as recorded ((K, n_loads, 9): F_N,
    T_N, r_PN_N), in B components: (body index, F, T, r_{P/B}) each."""
    BN = mrp_to_dcm_rows(sigma_BN)
    to_B = lambda v: np.einsum("kab,kb->ka", BN, v)  # noqa: E731
    return [(dof_names.index(ld.body), to_B(loads[:, k, 0:3]), to_B(loads[:, k, 3:6]),
             to_B(loads[:, k, 6:9] - r_BN_N)) for k, ld in enumerate(body_loads) if ld.body in dof_names]


def gravity_gradient_loads(sm, X, ws: dict) -> list:
    """Each body's gravity beyond the uniform field at C (the loop's gravity gradient) at the
    rows X, as loads on bodies (``external_loads_B``'s form): at its center of mass."""
    parts = sm.gravity_parts(X)
    return [(j, parts[:, j, 0:3], parts[:, j, 3:6], ws["R_SC"][:, j]) for j in range(parts.shape[1])]


def hinge_loads(model, ws: dict, dcm_BS, theta_ddot, external=()) -> tuple[np.ndarray, np.ndarray]:
    """(F_hinge_S, L_hinge_S), (K, n, 3): the force at S_i and the torque about
    S_i that hinge i transmits to bodies i..N of its chain (module docstring),
    S_i components; ``external``: the loads on bodies (``external_loads_B``)."""
    mass = np.array([b.mass for ch in model.chains for b in ch.bodies])
    s, r_S, r_Sc, I, w = ws["S"], ws["R_S"], ws["R_SC"], ws["I_SC"], ws["OMEGA_SN"]
    rddot, omegadot = ws["RDDOT"], ws["OMEGADOT"]
    K, n = r_S.shape[:2]
    F = np.zeros((K, n, 3))
    L = np.zeros((K, n, 3))
    offsets_ = np.cumsum([0] + [ch.n for ch in model.chains])
    for c in range(len(model.chains)):
        lo, hi = offsets_[c], offsets_[c + 1]
        # accelerations of each body of the chain (Eqs. 26, 30 with every term)
        alpha = ws["ALPHA_BIAS"][:, lo:hi] + omegadot[:, None, :]
        acc = ws["ACC_BIAS"][:, lo:hi] + rddot[:, None, :] + np.cross(omegadot[:, None, :], r_Sc[:, lo:hi])
        for j in range(lo, hi):
            sj = s[:, j] * theta_ddot[:, j, None]                     # theta''_j s_j
            alpha[:, j - lo:] += sj[:, None, :]
            acc[:, j - lo:] += np.cross(sj[:, None, :], r_Sc[:, j:hi] - r_S[:, j:j + 1])
        f = mass[lo:hi, None] * acc                                   # m_j a_j
        Iw = np.einsum("knab,knb->kna", I[:, lo:hi], w[:, lo:hi])
        nj = np.einsum("knab,knb->kna", I[:, lo:hi], alpha) + np.cross(w[:, lo:hi], Iw)
        # a load on body j: f_j -= F, and its moment about Sc_j, n_j -= (r_P - r_Sc_j) x F + T
        for j, F_ext, T_ext, r_P in external:
            if lo <= j < hi:
                f[:, j - lo] -= F_ext
                nj[:, j - lo] -= np.cross(r_P - r_Sc[:, j], F_ext) + T_ext
        # sums over bodies j >= i, inward
        F_sum = np.zeros((K, 3))
        N_sum = np.zeros((K, 3))          # about B
        for i in range(hi - 1, lo - 1, -1):
            F_sum = F_sum + f[:, i - lo]
            N_sum = N_sum + nj[:, i - lo] + np.cross(r_Sc[:, i], f[:, i - lo])
            F[:, i] = F_sum
            L[:, i] = N_sum - np.cross(r_S[:, i], F_sum)                # moved to S_i
    SB = np.swapaxes(dcm_BS, -1, -2)
    return np.einsum("knab,knb->kna", SB, F), np.einsum("knab,knb->kna", SB, L)


def component_outputs(output, model, states: dict, theta_dot, u_motor) -> dict:
    """The ``<name>.<quantity>`` arrays of the requested component outputs."""
    index = {name: i for i, name in enumerate(model.dof_names)}
    out = {}
    for wo in output.wheels:
        i = index[wo.dof]
        Omega = theta_dot[:, i]
        out[f"{wo.name}.speed"] = Omega.copy()
        out[f"{wo.name}.rpm"] = Omega * (60.0 / (2.0 * np.pi))
        out[f"{wo.name}.power"] = u_motor[:, i] * Omega
    last = {}
    k = 0
    for ch in model.chains:
        k += ch.n
        last[ch.name] = k - 1
    for eo in output.end_effectors:
        i = last[eo.chain]
        NS = np.swapaxes(states["dcm_SN"][:, i], -1, -2)
        w_S = states["omega_SN_S"][:, i]
        w_N = np.einsum("kab,kb->ka", NS, w_S)
        body = model.chains[[c.name for c in model.chains].index(eo.chain)].bodies[-1]
        r_ESc_N = np.einsum("kab,b->ka", NS, eo.point_S - body.r_ScS_S)  # from the CoM to E
        out[f"{eo.name}.r_EN_N"] = states["r_ScN_N"][:, i] + r_ESc_N
        out[f"{eo.name}.v_EN_N"] = states["v_ScN_N"][:, i] + np.cross(w_N, r_ESc_N)
        out[f"{eo.name}.sigma_EN"] = states["sigma_SN"][:, i].copy()
        out[f"{eo.name}.omega_EN_E"] = w_S.copy()
    for po in output.panels:
        i = index[po.dof]
        NS = np.swapaxes(states["dcm_SN"][:, i], -1, -2)
        n_N = np.einsum("kab,b->ka", NS, po.normal_S)
        out[f"{po.name}.n_N"] = n_N
        sun = output.sun
        if sun is not None:
            if sun.direction_N is not None:
                d = np.broadcast_to(sun.direction_N, n_N.shape)
            else:
                d = sun.r_SunN_N[None, :] - states["r_ScN_N"][:, i]
                d = d / np.linalg.norm(d, axis=1, keepdims=True)
            out[f"{po.name}.sun_incidence"] = np.arccos(np.clip(np.einsum("ka,ka->k", n_N, d), -1.0, 1.0))
    return out


def outputs(scenario, sm, t, X, U, L, F, locked, body_loads) -> dict:
    """Every output the scenario's ``[output]`` asks for, as trajectory keys;
    ``body_loads``: the loads on bodies as recorded (K, n_loads, 9)."""
    output, model = scenario.output, scenario.model
    n = model.n_total
    loads = output.hinge_loads
    ws, xdot = workspace_rows(sm, t, X, U, L, F, locked, dynamics=loads, loads=body_loads)
    dcm_BS = frames_rows(model, X[:, 12:12 + n])
    states = body_states(ws, dcm_BS, X[:, 0:3], X[:, 3:6], X[:, 6:9], X[:, 9:12])
    sel = output.body_indices(model.dof_names)
    out = {}
    if sel:
        for key in ("r_SN_N", "r_ScN_N", "sigma_SN", "omega_SN_S"):
            out[key] = np.ascontiguousarray(states[key][:, sel])
        out["output_bodies"] = np.array([model.dof_names[i] for i in sel], dtype=str).reshape(-1)
        if loads:
            external = external_loads_B(scenario.body_loads, list(model.dof_names), body_loads,
                                        X[:, 0:3], X[:, 6:9])
            if scenario.gravity is not None and scenario.gravity.gradient:
                external += gravity_gradient_loads(sm, X, ws)
            F_S, L_S = hinge_loads(model, ws, dcm_BS, xdot[:, 12 + n:12 + 2 * n], external)
            out["F_hinge_S"] = np.ascontiguousarray(F_S[:, sel])
            out["L_hinge_S"] = np.ascontiguousarray(L_S[:, sel])
    out.update(component_outputs(output, model, states, X[:, 12 + n:12 + 2 * n], U))
    return out
