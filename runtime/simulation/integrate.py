"""Run a Scenario through the compiled loop (``integrator.c`` via
``kanechain.simulation._integrate``) and collect the trajectory.

Python only sets up: it packs the hinge inputs, reference and input
profiles into flat arrays, converts the initial translation to point B, and
then calls the loop once (or in chunks of about a tenth of a second when a
progress callback wants to hear about it).  The loop records every row
itself.  It pauses only where Python must act: at lock events, and at every
period of a flight-software callback (``run(..., fsw=, period=)``, see
``simulation.fsw``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..analysis.advice import drift_tolerance, inertia_bound, stability_limit
from ..derivation.model import ACTUATOR_LAWS, Actuator
from ..derivation.reference import mrp_to_dcm
from ..generated._kernels import Kernel, api_capsule
from ..scenario import MULTIPLE_TOL, QUANTITIES, CenterOfMass, PointB, Scenario, affected, steps_in
from ..scenario.body_loads import segments as body_load_segments
from ..scenario.orbit import Orbit
from ..scenario.profiles import pack
from ..templates.layout import BODY_SLOTS, HUB_SLOTS, block_size, offsets
from . import fsw as fsw_loop
from ._integrate import (ACTUATOR_FIELDS, AUX, DONE, DRIFT, ERRORS, FACTOR, METHODS, MORE,
                         NONFINITE, PAUSED, WATCH, Simulator)
from .outputs import outputs as output_arrays
from .trajectory import Trajectory


# The divergence watch: between two recorded rows, a quantity this motion
# conserves (E_orb, H_orb_N, E_rot, H_rot_N; see Scenario.nonconservative)
# may change by at most this much per step, relative to its size (integrator.c,
# watch_scales).  A resolved RK4 or dopri5 step changes it by round-off; RK4 at
# |lambda| dt = 0.65 on an oscillator already loses 1e-3 of its energy per step.
DRIFT_BOUND = 1e-3


class IntegrationError(RuntimeError):
    """The integration could not go on (blow-up, singular configuration):
    one line saying when and what.  ``partial`` is the trajectory up to the
    last recorded row before the failure."""

    def __init__(self, message: str, partial: Trajectory | None = None):
        super().__init__(message)
        self.partial = partial


@dataclass(frozen=True)
class StepGrid:
    """Fixed-step grid: n_steps steps of dt, the last one last_h long."""

    n_steps: int
    last_h: float


def step_grid(duration: float, dt: float) -> StepGrid:
    n = steps_in(duration, dt)
    if n is not None:
        return StepGrid(n, dt)
    full = int(np.floor(duration / dt))
    return StepGrid(full + 1, duration - full * dt)


def initial_state(scenario: Scenario, mass_props) -> np.ndarray:
    """x0 = [r_BN_N, v_BN_N, sigma_BN, omega_BN_B, theta, theta_dot].
    ``mass_props(omega, theta, theta_dot) -> (m_sc, c_B, cdot_B)`` turns a
    center-of-mass state into the state of B: r_BN = r_CN - [NB] c,
    v_BN = v_CN - [NB] cdot (cdot the inertial velocity of C relative to B)."""
    hs = scenario.hub_state
    bodies = scenario.bodies()
    theta = np.array([b.hinge.theta for b in bodies])
    theta_dot = np.array([b.hinge.theta_dot for b in bodies])
    tr = hs.translation
    r, v = np.zeros(3), np.zeros(3)
    if isinstance(tr, PointB):
        r, v = tr.r_BN_N, tr.v_BN_N
    elif isinstance(tr, (CenterOfMass, Orbit)):
        r_CN, v_CN = ((tr.r_CN_N, tr.v_CN_N) if isinstance(tr, CenterOfMass)
                      else tr.state(scenario.gravity.mu))
        _, c_B, cdot_B = mass_props(hs.omega_BN_B, theta, theta_dot)
        NB = mrp_to_dcm(hs.sigma_BN).T
        r, v = r_CN - NB @ c_B, v_CN - NB @ cdot_B
    return np.concatenate([r, v, hs.sigma_BN, hs.omega_BN_B, theta, theta_dot])


def actuator_rows(bodies) -> np.ndarray | None:
    """One row of the loop's kc_actuator per DOF (0: off), or None when no
    hinge has motor limits or friction."""
    if all(b.hinge.actuator is None for b in bodies):
        return None
    acts = [b.hinge.actuator or Actuator() for b in bodies]
    values = {"Omega_limit_cycle": lambda a: a.ramp, "law": lambda a: ACTUATOR_LAWS[a.law]}
    return np.array([[values[f](a) if f in values else getattr(a, f) or 0.0
                      for f in ACTUATOR_FIELDS] for a in acts])


def workspace_layout() -> tuple:
    """What the loop's gravity gradient and body loads read from the kernel's
    workspace (integrator.h, kc_layout): block lengths and body-slot offsets."""
    body = {o["name"]: o["offset"] for o in offsets(BODY_SLOTS)}
    return (block_size(HUB_SLOTS), block_size(BODY_SLOTS), body["S"], body["R_S"], body["R_SC"],
            body["I_SC"])


def build(scenario: Scenario, solver: str = "recursive", watch: bool = True):
    """The compiled loop's Simulator for this scenario (not yet started).  ``solver`` is the
    kernel's (``Kernel``): keep the default "recursive" for long chains, where "dense" is
    less accurate (2.5e-10 relative at N = 64 on the benchmark chain against 2.4e-14).
    ``watch``: the divergence watch on the quantities the scenario conserves
    (off under flight software, whose commands the scenario does not show)."""
    sim = scenario.simulation
    bodies = scenario.bodies()
    seg_start, seg_t0, seg_coef = pack(scenario.reference_segments())
    ctrl = scenario.controller
    K, P = ctrl.gains(scenario.model) if ctrl else (0.0, 0.0)
    grid = step_grid(sim.duration, sim.dt)
    ctrl_stride = 0
    if ctrl is not None and ctrl.period > 0.0:
        ctrl_stride = steps_in(ctrl.period, sim.dt)
    kernel = Kernel(scenario.model, solver=solver)
    motor = scenario.inputs.motor_segments(scenario.model.dof_names)
    hub = scenario.inputs.hub_segments()
    loads = scenario.body_loads
    load_profile = body_load_segments(loads)
    return Simulator(
        kernel, api_capsule(),
        k=[b.hinge.k for b in bodies], c=[b.hinge.c for b in bodies],
        u_motor=[b.hinge.u_motor for b in bodies], rate_bias=[b.hinge.theta_dot_ref for b in bodies],
        seg_start=seg_start, seg_t0=seg_t0, seg_coef=seg_coef, act=actuator_rows(bodies),
        mu=scenario.gravity.mu if scenario.gravity else 0.0,
        L_B=scenario.loads.L_B, F_N=scenario.loads.F_N,
        controller=1 if ctrl else 0, K=K, P=P,
        sigma_RN=ctrl.sigma_RN if ctrl else np.zeros(3),
        ctrl_period=ctrl.period if ctrl else 0.0,
        method=METHODS[sim.integrator],
        dt=sim.dt, duration=sim.duration, n_steps=grid.n_steps, last_h=grid.last_h,
        out_stride=sim.output_stride, ctrl_stride=ctrl_stride,
        rtol=sim.rtol or 0.0, atol=sim.atol or 0.0,
        t_out=sim.output_times(),
        gradient=bool(scenario.gravity and scenario.gravity.gradient), layout=workspace_layout(),
        loads=[ld.packed(scenario.model.dof_names) for ld in loads],
        load_profile=pack(load_profile) if load_profile is not None else None,
        u_profile=pack(motor) if motor is not None else None,
        hub_profile=pack(hub) if hub is not None else None,
        watch=_watch(scenario) if watch else 0, drift_bound=DRIFT_BOUND,
        I_scale=inertia_bound(scenario.model))


def _watch(scenario: Scenario) -> int:
    """The divergence watch's bits: the quantities this motion conserves."""
    free = affected(scenario.nonconservative())
    return sum(WATCH[q] for q in QUANTITIES if q not in free)


def run(scenario: Scenario, progress=None, solver: str = "recursive", fsw=None,
        period: float | None = None, tolerances: bool = True) -> Trajectory:
    """Integrate the scenario.  ``progress(t, steps, elapsed)`` is called
    between chunks of about 0.1 s of computing when given.  ``fsw(t, state)``
    is a flight-software callback called every ``period`` seconds from t = 0
    (``simulation.fsw``); its commands are held until the next call.
    ``solver``: as for ``build`` (the dense solve is less accurate on long
    chains).  ``tolerances=False`` leaves ``drift_tol`` out: it is a function
    of the scenario and the step count alone (``drift_tolerance``), which a
    campaign run, whose every millisecond counts, computes only when a user
    extracts the run (``mc trajectory``)."""
    sm = build(scenario, solver, watch=fsw is None)
    x0 = initial_state(scenario, sm.mass_props)
    rc = sm.start(x0)
    start = time.perf_counter()
    pauses = fsw_loop.Pauses(scenario, fsw, period)
    if rc == 0:
        pauses.begin(sm)
        rc = PAUSED
    while rc == PAUSED:
        if fsw is not None and progress is None:   # from call to call in C, up to an event
            rc = pauses.calls_until_event(sm)
            if rc != PAUSED:
                break
        pauses.arm(sm)
        rc = _advance(sm, progress, start)
        if rc == PAUSED:
            pauses.act(sm)
    wall = time.perf_counter() - start
    if rc != DONE:
        message = failure(scenario, sm, rc)
        partial = _trajectory(scenario, sm, wall, pauses, tolerances) if sm.rows > 0 else None
        if partial is not None:
            partial.extra["failure"] = np.str_(message)
        raise IntegrationError(message, partial)
    return _trajectory(scenario, sm, wall, pauses, tolerances)


def _advance(sm, progress, start) -> int:
    """Advance to the end or the next pause; DONE, PAUSED or an error status."""
    if progress is None:
        return sm.advance(0)
    chunk = 64
    while True:
        t0 = time.perf_counter()
        rc = sm.advance(chunk)
        lap = time.perf_counter() - t0
        progress(sm.t, sm.steps, time.perf_counter() - start)
        if rc != MORE:
            return rc
        # aim at ~0.1 s per chunk
        chunk = int(min(max(chunk * 0.1 / max(lap, 1e-6), 16), chunk * 8 + 16))


def failure(scenario: Scenario, sm, rc: int) -> str:
    """One line: when the run stopped, why, and what showed it.  A failure
    with an RK4 step beyond the fastest mode's stability limit is a
    divergence whatever showed it (a NaN stage can break a factorization)."""
    sim = scenario.simulation
    limit = float("nan")
    if sim.integrator == "rk4":
        try:
            limit = stability_limit(scenario)
        except (ValueError, np.linalg.LinAlgError):  # no linearization at this configuration
            pass
    x = sm.state()
    blew_up = rc in (NONFINITE, DRIFT) or not np.all(np.isfinite(x)) or sim.dt > limit
    name = "radau5" if sim.integrator == "implicit" else sim.integrator
    head = f"{name.upper()} {'diverged' if blew_up else 'stopped'} at t = {sm.failed_t:.6g} s"
    if rc == NONFINITE:
        what = f"{_state_entry(scenario, int(np.flatnonzero(~np.isfinite(x))[0]))} became non-finite"
    elif rc == DRIFT:
        q = next(q for q, bit in WATCH.items() if bit == sm.failed_what)
        what = (f"{q}, a constant of this motion, moved by {sm.failed_change:.3g} of its size per "
                f"step (bound {DRIFT_BOUND:g})")
    elif blew_up:
        what = "a stage's mass matrix could not be factored" if rc == FACTOR else ERRORS.get(rc, rc)
    else:
        what = ERRORS.get(rc, f"error {rc}")
    cause = None
    if blew_up and sim.dt > limit:
        cause = f"dt = {sim.dt:g} s exceeds the stability limit {limit:.3g} s of the fastest mode"
    elif blew_up and np.isfinite(limit):
        cause = f"dt = {sim.dt:g} s is within the stability limit {limit:.3g} s of the fastest mode at t = 0"
    return f"{head}: {cause} ({what})" if cause else f"{head}: {what}"


def _state_entry(scenario: Scenario, i: int) -> str:
    """State component i by name: omega_BN_B[2], theta_dot of arm.link[1].axis[2] (arm.body[2])."""
    n = scenario.model.n_total
    if i < 12:
        key = ("r_BN_N", "v_BN_N", "sigma_BN", "omega_BN_B")[i // 3]
        return f"{key}[{i % 3 + 1}]"
    j = (i - 12) % n
    label, name = scenario.model.dof_labels[j], scenario.model.dof_names[j]
    dof = label if label == name else f"{label} ({name})"
    return f"{'theta' if i < 12 + n else 'theta_dot'} of {dof}"


def _trajectory(scenario: Scenario, sm, wall: float, pauses, tolerances: bool) -> Trajectory:
    K = sm.rows
    n = scenario.model.n_total
    x, aux, ref, motor = sm.out_x[:K], sm.out_aux[:K], sm.out_ref[:K], sm.out_motor[:K]
    col = lambda key: np.ascontiguousarray(aux[:, AUX[key]])  # noqa: E731
    ctrl = scenario.controller
    return Trajectory(
        t=sm.out_t[:K].copy(), r_BN_N=x[:, 0:3].copy(), v_BN_N=x[:, 3:6].copy(),
        r_CN_N=col("r_CN_N"), v_CN_N=col("v_CN_N"), sigma_BN=x[:, 6:9].copy(),
        omega_BN_B=x[:, 9:12].copy(), theta=x[:, 12:12 + n].copy(),
        theta_dot=x[:, 12 + n:12 + 2 * n].copy(),
        dof_names=np.array(scenario.model.dof_names, dtype=str).reshape(-1),
        dof_labels=np.array(scenario.model.dof_labels, dtype=str).reshape(-1),
        E_orb=col("E_orb"), H_orb_N=col("H_orb_N"), E_rot=col("E_rot"), H_rot_N=col("H_rot_N"),
        name=scenario.name, m_sc=float(aux[0, AUX["m_sc"]]),
        mu=scenario.gravity.mu if scenario.gravity else 0.0,
        nonconservative=tuple(scenario.nonconservative()),
        theta_ref=np.ascontiguousarray(ref[:, :n]), theta_dot_ref=np.ascontiguousarray(ref[:, n:2 * n]),
        u_command=np.ascontiguousarray(motor[:, :n]), u_applied=np.ascontiguousarray(motor[:, n:2 * n]),
        L_ctrl_B=col("L_ctrl_B"), sigma_BR=col("sigma_BR") if ctrl else None,
        steps=int(sm.steps), rejected=int(sm.rejected), wall_time=wall,
        drift_tol=drift_tolerance(scenario, int(sm.steps)) if tolerances else None,
        extra=_interface_arrays(scenario, sm, K, pauses))


def _interface_arrays(scenario: Scenario, sm, K: int, pauses) -> dict:
    """The added keys of the interface layer: the hub loads and locked flags
    when anything varies them, and the ``[output]`` arrays."""
    n = scenario.model.n_total
    extra = {}
    locked = sm.out_locked[:K, :max(n, 1)]
    U = np.ascontiguousarray(sm.out_motor[:K, n:2 * n]) if n else np.zeros((K, 1))  # applied torques
    aux = sm.out_aux[:K]
    L, F = aux[:, AUX["L_ext_B"]], aux[:, AUX["F_ext_N"]]
    inputs = scenario.inputs
    if inputs.hub_torque is not None or inputs.hub_force is not None or pauses.fsw is not None:
        extra["L_ext_B"], extra["F_ext_N"] = np.ascontiguousarray(L), np.ascontiguousarray(F)
    if scenario.gravity is not None and scenario.gravity.gradient:
        extra["V_gg"] = np.ascontiguousarray(aux[:, AUX["V_gg"]])
    if inputs.events or pauses.fsw is not None:
        extra["locked"] = np.ascontiguousarray(locked[:, :n]).astype(bool)
    loads = sm.out_loads[:K, :len(scenario.body_loads)]
    for k, ld in enumerate(scenario.body_loads):
        for key, col in (("F_N", 0), ("L_N", 3), ("r_PN_N", 6)):
            extra[f"{ld.name}.{key}"] = np.ascontiguousarray(loads[:, k, col:col + 3])
    if scenario.output is not None:
        extra.update(output_arrays(scenario, sm, sm.out_t[:K], sm.out_x[:K], U, L, F, locked, loads))
    return extra


__all__ = ["run", "build", "initial_state", "step_grid", "IntegrationError", "MULTIPLE_TOL",
           "DRIFT_BOUND"]
