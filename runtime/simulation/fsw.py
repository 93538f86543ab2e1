"""Where the compiled loop pauses for Python: lock events and a flight-software
callback (issue 12).

``run(scenario, fsw=callback, period=dt_c)`` calls ``callback(t, state)`` at
t = 0, dt_c, 2 dt_c, ... with a ``FswState``; it returns a ``Command`` (or
a dict of its fields, or None for "no change").  Commands are held until the
next call (zero-order hold, as flight software runs): the loop integrates the
whole period in C with them and pauses again.  With rk4 the period must be a
multiple of dt; with dopri5 the steps land on the call times.

A lock (an event of ``[[input.lock]]``, or ``Command.locked``) is a perfectly
inelastic stop of the hinge (``scenario.inputs``): the impulsive hinge torque
that zeroes its rate is found from the loop's own derivative (the response
of the accelerations to a unit torque at that hinge, which is the column of
the inverse mass matrix), and every rate jumps by that response times the
impulse.  Being internal, the impulse leaves total momentum unchanged.

The call itself, ``FswState`` and ``Command`` are the compiled loop's
(``_integrate.pyx``): a Command of numbers is read there; this module reads
the rest (dicts, hinge names, locks, loads) and keeps the schedule.  Without
a progress callback the loop runs from one call to the next in C and comes
back here only at lock events and the end.
"""

from __future__ import annotations

import numpy as np

from ..derivation.model import ModelError
from ..scenario import MULTIPLE_TOL, steps_in
from ._integrate import Command, FswState
from .outputs import body_states, component_outputs, frames_rows, workspace_rows


def lock(sm, i: int) -> None:
    """Lock hinge i now, with the inelastic velocity jump (module docstring)."""
    n = sm.n_total
    x = sm.x
    if sm.locked[i]:
        return
    t = sm.t
    base = sm.derivative(t, x)
    sm.u_cmd[i] += 1.0
    try:
        response = sm.derivative(t, x) - base        # accelerations per unit hinge torque
    finally:
        sm.u_cmd[i] -= 1.0
    vel = np.r_[3:6, 9:12, 12 + n:12 + 2 * n]
    c = response[vel]
    c_ii = c[6 + i]                                  # e_i^T M^-1 e_i > 0
    x[vel] -= c * (x[12 + n + i] / c_ii)
    x[12 + n + i] = 0.0
    sm.locked[i] = 1
    sm.set_state(x)


def unlock(sm, i: int) -> None:
    sm.locked[i] = 0


class Pauses:
    """The pause schedule of one run: lock events and flight-software calls."""

    def __init__(self, scenario, fsw, period):
        self.scenario, self.fsw = scenario, fsw
        sim = scenario.simulation
        self.rk4 = sim.integrator == "rk4"
        self.dt, self.duration = sim.dt, sim.duration
        self.names = scenario.model.dof_names
        self.index = {name: i for i, name in enumerate(self.names)}
        self.load_index = {ld.name: k for k, ld in enumerate(scenario.body_loads)}
        self.events = list(scenario.inputs.events)
        self.period = None
        if fsw is not None:
            if period is None or not period > 0.0:
                raise ModelError("period", f"the flight-software period must be > 0, got {period}")
            if self.rk4 and steps_in(period, sim.dt) is None:
                raise ModelError("period", f"{period} is not a multiple of dt = {sim.dt}")
            self.period = float(period)
        self.tol = MULTIPLE_TOL * max(1.0, self.duration)
        self.outputs = None
        if fsw is not None and scenario.output is not None:
            self.outputs = _row_outputs(scenario)

    def begin(self, sm) -> None:
        if self.fsw is not None:
            sm.fsw_setup(self.fsw, self.names, self.outputs, self._apply_any)
            sm.fsw_call()

    def _next_event(self, t: float) -> float | None:
        times = [ev.t for ev in self.events if ev.t > t + self.tol]
        return min(times) if times else None

    def _next_time(self, sm) -> float | None:
        times = [t for t in (self._next_event(sm.t),) if t is not None]
        if self.period is not None:
            tk = sm.fsw_calls * self.period
            if tk < self.duration - self.tol:
                times.append(tk)
        return min(times) if times else None

    def calls_until_event(self, sm) -> int:
        """The flight-software calls up to the next lock event, in the compiled loop;
        PAUSED before the event (``arm`` and ``act`` take it), else DONE or an error."""
        t_event = self._next_event(sm.t)
        final = t_event is None or t_event >= self.duration - self.tol
        return sm.advance_fsw(self.period, self.duration if final else t_event, final, self.tol)

    def arm(self, sm) -> None:
        t_next = self._next_time(sm)
        if t_next is None:
            sm.pause_at(0, 0.0)
        elif self.rk4:
            sm.pause_at(int(round(t_next / self.dt)), 0.0)
        else:
            sm.pause_at(0, t_next)

    def act(self, sm) -> None:
        t = sm.t
        changed = False
        while self.events and self.events[0].t <= t + self.tol:
            ev = self.events.pop(0)
            (lock if ev.locked else unlock)(sm, self.index[ev.dof])
            changed = True
        if self.period is not None and sm.fsw_calls * self.period <= t + self.tol:
            sm.fsw_call()
        elif changed:
            sm.inputs_changed()

    def _apply_any(self, sm, cmd) -> None:
        """What the compiled call path leaves to Python: a dict, names, locks, loads."""
        self._apply(sm, cmd if isinstance(cmd, Command) else _command(cmd))

    def _apply(self, sm, cmd: Command) -> None:
        n = sm.n_total
        if cmd.u is not None:
            if isinstance(cmd.u, dict):
                for name, value in cmd.u.items():
                    sm.u_cmd[self._dof(name, "u")] = float(value)
            else:
                u = np.asarray(cmd.u, float).reshape(-1)
                if u.shape != (n,):
                    raise ModelError("fsw.u", f"expected {n} motor torques, got {u.shape[0]}")
                sm.set_commands(u=u)
        if cmd.L_B is not None or cmd.F_N is not None:
            sm.set_commands(L_B=_vec3(cmd.L_B, "L_B") if cmd.L_B is not None else None,
                            F_N=_vec3(cmd.F_N, "F_N") if cmd.F_N is not None else None)
        for name, parts in (cmd.loads or {}).items():
            if name not in self.load_index:
                known = ", ".join(self.load_index) or "none"
                raise ModelError("fsw.loads", f"no such load {name!r} (loads: {known})")
            if not isinstance(parts, dict) or set(parts) - {"F", "L"}:
                raise ModelError(f"fsw.loads.{name}", 'expected a dict with "F" and/or "L"')
            sm.set_load_command(self.load_index[name],
                                F=_vec3(parts["F"], f"loads.{name}.F") if "F" in parts else None,
                                T=_vec3(parts["L"], f"loads.{name}.L") if "L" in parts else None)
        for name, flag in (cmd.locked or {}).items():
            i = self._dof(name, "locked")
            (lock if flag else unlock)(sm, i)

    def _dof(self, name, key) -> int:
        if name not in self.index:
            raise ModelError(f"fsw.{key}", f"no such hinge {name!r} (hinges: {', '.join(self.names)})")
        return self.index[name]


def _command(d) -> Command:
    if not isinstance(d, dict):
        raise ModelError("fsw", f"the callback returned {type(d).__name__}, not a Command, dict or None")
    unknown = set(d) - {"u", "L_B", "F_N", "locked", "loads"}
    if unknown:
        raise ModelError(f"fsw.{sorted(unknown)[0]}", "unknown command (known: u, L_B, F_N, locked, loads)")
    return Command(**d)


def _vec3(v, key) -> np.ndarray:
    a = np.asarray(v, float).reshape(-1)
    if a.shape != (3,):
        raise ModelError(f"fsw.{key}", f"expected 3 numbers, got {a.shape[0]}")
    return a


def _row_outputs(scenario):
    """f(sm, x): the component outputs at the loop's current time and state x,
    one value (not a row of one) per key, for the callback."""
    n = scenario.model.n_total

    def at(sm, x):
        X = x[None, :]
        U = sm.record(sm.t, x)[3][n:2 * n].reshape(1, -1) if n else np.zeros((1, 1))  # applied
        zeros = np.zeros((1, 3))
        ws, _ = workspace_rows(sm, np.array([sm.t]), X, U, zeros, zeros, sm.locked[None, :], False)
        states = body_states(ws, frames_rows(scenario.model, X[:, 12:12 + n]), X[:, 0:3], X[:, 3:6],
                             X[:, 6:9], X[:, 9:12])
        rows = component_outputs(scenario.output, scenario.model, states, X[:, 12 + n:12 + 2 * n], U)
        return {key: value[0] for key, value in rows.items()}

    return at


__all__ = ["Command", "FswState", "Pauses", "lock", "unlock"]
