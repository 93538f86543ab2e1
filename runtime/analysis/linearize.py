"""Linear models of a scenario about one of its states (``kanechain linearize``,
docs/linearize.md):

    d(dx)/dt = A dx + B du,    dy = C dx + D du

x is the compiled loop's state [r_BN_N, v_BN_N, sigma_BN, omega_BN_B, theta,
theta_dot] and u the inputs added to the scenario's own: a torque about B
(B components), a force at B (N components) and a motor torque at every
hinge.  A and B are the loop's exact Jacobian (``Simulator.jacobian``,
integrator.c's kc_sim_jacobian) at that state: the hinge springs and
dampers, gravity and the scenario's attitude controller, when it has one,
are part of the linearized system.  The outputs are state entries, so C
selects rows of the identity and D is zero.

Rows and columns are named as ``analysis.jacobian`` names them (the
trajectory's CSV columns: ``sigma_BN[1]``, ``theta(panel.body[3])``,
``L_B[2]``, ``u_motor(arm.body[1])``), and ``--inputs`` / ``--outputs``
take those names or patterns of them where ``*`` stands for any text
(``omega_BN_B[*]``, ``theta(*)``); brackets are literal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from ..atomic import atomic_path
from ..derivation.model import ModelError
from ..scenario import Scenario
from ..simulation.integrate import DONE, IntegrationError, build, failure, initial_state
from .jacobian import jacobian

FORMAT = 1


@dataclass(frozen=True)
class LinearModel:
    """A, B, C, D about the state ``x`` at time ``t``, rows and columns named."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple
    t: float
    x: np.ndarray
    name: str = ""

    def reduced(self, states) -> "LinearModel":
        """The model on the state entries matching ``states`` (names or
        patterns), in their order.  Only exact: the states left out must not
        drive the ones kept (A's block from them is zero), as r_BN_N and
        v_BN_N do not drive the rotation without gravity; the outputs must
        be among the states kept."""
        keep = select(self.state_names, states, "states")
        drop = [i for i in range(len(self.state_names)) if i not in keep]
        coupled = np.abs(self.A[np.ix_(keep, drop)]).max(initial=0.0)
        if coupled > 0.0:
            k, d = np.unravel_index(np.argmax(np.abs(self.A[np.ix_(keep, drop)])), (len(keep), len(drop)))
            raise ModelError("states", f"{self.state_names[drop[d]]} drives {self.state_names[keep[k]]} "
                                       f"(A = {self.A[keep[k], drop[d]]:.3g}): keep it too")
        used = np.flatnonzero(np.abs(self.C[:, drop]).max(axis=1, initial=0.0) > 0.0)
        if used.size:
            raise ModelError("states", f"output {self.output_names[used[0]]} is a state left out")
        return replace(self, A=self.A[np.ix_(keep, keep)], B=self.B[keep], C=self.C[:, keep],
                       state_names=tuple(self.state_names[i] for i in keep), x=self.x[keep])

    def to_control(self):
        """This model as a python-control state space, signals named (the ``linear`` extra;
        not the system: python-control reserves '.' in system names for interconnections)."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, states=list(self.state_names),
                          inputs=list(self.input_names), outputs=list(self.output_names))

    def to_scipy(self):
        """This model as a ``scipy.signal.StateSpace`` (the ``modes`` or ``linear`` extra)."""
        from scipy import signal

        return signal.StateSpace(self.A, self.B, self.C, self.D)


def select(names, patterns, what: str) -> list[int]:
    """Indices of ``names`` matching each of ``patterns`` in turn (names, or
    patterns where ``*`` is any text), without repeats; a pattern matching
    nothing is an error naming it."""
    names = list(names)
    out: list[int] = []
    for p in patterns:
        rx = re.compile(".*".join(map(re.escape, p.split("*"))))
        hits = [i for i, n in enumerate(names) if rx.fullmatch(n)]
        if not hits:
            raise ModelError(what, f"{p!r} matches none of the {len(names)} names "
                                   f"({names[0]}, ..., {names[-1]}; docs/linearize.md)")
        out += [i for i in hits if i not in out]
    return out


def operating_point(scenario: Scenario, at: float) -> tuple:
    """(sm, x): the scenario's compiled loop and its state at time ``at``
    (0 <= at <= duration), integrated there with the scenario's own settings."""
    duration = scenario.simulation.duration
    if not (0.0 <= at <= duration):
        raise ModelError("--at", f"{at:g} s is outside the run, 0 to {duration:g} s")
    if at == 0.0:
        sm = build(scenario, watch=False)
        x = initial_state(scenario, sm.mass_props)
        sm.start(x)
        return sm, x
    short = replace(scenario, simulation=replace(scenario.simulation, duration=at))
    sm = build(short)
    sm.start(initial_state(short, sm.mass_props))
    rc = sm.advance(0)
    if rc != DONE:
        raise IntegrationError(failure(short, sm, rc))
    return sm, sm.state()


EQUILIBRIUM = "equilibrium"


def equilibrium(scenario: Scenario, iterations: int = 50) -> tuple:
    """(sm, x): the structure at rest at the scenario's initial attitude and
    place: every rate zero, and the hinge angles where the hinge
    accelerations vanish (the springs balance gravity's gradient, a
    preload, a reference), by Newton's method on d theta_ddot / d theta of
    the exact Jacobian.  It is an equilibrium when the hub's angular
    acceleration vanishes there too; a scenario whose controller or loads
    turn the hub (or whose orbit moves it: r_BN_N and v_BN_N are kept as
    they are) gets no rotational equilibrium, and the error says which."""
    sm = build(scenario, watch=False)
    x = np.array(initial_state(scenario, sm.mass_props), dtype=float)
    n = scenario.model.n_total
    theta, rates = slice(12, 12 + n), np.r_[9:12, 12 + n:12 + 2 * n]
    x[rates] = 0.0
    sm.start(x)
    acc = lambda: sm.derivative(0.0, x)[rates]  # noqa: E731   omega_dot, theta_ddot
    # Newton to round-off: until a step no longer moves the angles.  The
    # least-squares step is Newton's where d theta_ddot / d theta is regular;
    # a locked hinge (a zero row and column) or a free one without a spring
    # (any angle balances) leaves it singular, and takes no step.
    for _ in range(iterations if n else 0):
        step = np.linalg.lstsq(sm.jacobian(0.0, x)[0][12 + n:, theta], acc()[3:], rcond=None)[0]
        x[theta] -= step
        sm.start(x)
        if np.abs(step).max() <= 1e-15 * max(1.0, np.abs(x[theta]).max()):
            break
    else:
        if n and np.abs(acc()[3:]).max() > 1e-10 * max(1.0, np.abs(sm.derivative(0.0, x)).max()):
            raise ModelError("--at", f"no structural equilibrium found: the hinge accelerations are "
                                     f"still {np.abs(acc()[3:]).max():.3g} after {iterations} Newton steps")
    omega_dot = acc()[:3]
    if np.abs(omega_dot).max() > 1e-12 * max(1.0, np.abs(sm.derivative(0.0, x)).max()):
        raise ModelError("--at", f"no equilibrium at the scenario's attitude: at rest the hub still "
                                 f"accelerates at {np.abs(omega_dot).max():.3g} rad/s^2 (its controller, "
                                 f"loads or gravity gradient turn it)")
    return sm, x


def linearize(scenario: Scenario, at=0.0, inputs=("*",), outputs=None) -> LinearModel:
    """The linear model of ``scenario`` about its state at time ``at``, or
    at rest when ``at`` is "equilibrium" (``equilibrium``); ``inputs`` and
    ``outputs`` are names or patterns (docs/linearize.md), the outputs by
    default the whole state."""
    sm, x = equilibrium(scenario) if at == EQUILIBRIUM else operating_point(scenario, float(at))
    at = 0.0 if at == EQUILIBRIUM else float(at)
    jac = jacobian(scenario, at, x, simulator=sm)
    A, B, states, ins = jac.A, jac.B, list(jac.state_names), list(jac.input_names)
    cols = select(ins, inputs, "inputs")
    rows = list(range(len(states))) if outputs is None else select(states, outputs, "outputs")
    C = np.eye(len(states))[rows]
    return LinearModel(A=A, B=B[:, cols], C=C, D=np.zeros((len(rows), len(cols))),
                       state_names=tuple(states), input_names=tuple(ins[i] for i in cols),
                       output_names=tuple(states[i] for i in rows), t=at, x=np.asarray(x),
                       name=scenario.name)


def summary(lin: LinearModel, shown: int = 6) -> str:
    """What ``kanechain linearize`` prints: sizes, then A's eigenvalues as the
    stability and the slowest oscillatory modes show them."""
    lam = np.linalg.eigvals(lin.A)
    scale = max(float(np.abs(lam).max(initial=0.0)), 1.0)
    zero = np.abs(lam) <= 1e-9 * scale
    osc = lam[(lam.imag > 1e-9 * scale) & ~zero]
    osc = osc[np.argsort(np.abs(osc))]
    lines = [f"{lin.name or 'scenario'} linearized at t = {lin.t:g} s: {len(lin.state_names)} states, "
             f"{len(lin.input_names)} inputs, {len(lin.output_names)} outputs",
             f"eigenvalues of A: {int(zero.sum())} at zero, {len(osc)} oscillatory pairs, "
             f"largest real part {lam.real.max(initial=0.0):.6g} 1/s"]
    for z in osc[:shown]:
        wn = abs(z)
        lines.append(f"  {wn:12.6g} rad/s  {wn / (2 * np.pi):12.6g} Hz  zeta {-z.real / wn + 0.0:9.3g}")
    if len(osc) > shown:
        lines.append(f"  ... {len(osc) - shown} more (all in LIN.npz's A)")
    return "\n".join(lines)


def save(lin: LinearModel, path) -> None:
    """``LIN.npz``: A, B, C, D, their names, the operating point (t, x)."""
    arrays = dict(A=lin.A, B=lin.B, C=lin.C, D=lin.D,
                  state_names=np.array(lin.state_names, dtype=str),
                  input_names=np.array(lin.input_names, dtype=str),
                  output_names=np.array(lin.output_names, dtype=str),
                  t=np.float64(lin.t), x=lin.x, name=np.array(lin.name), format=np.int64(FORMAT))
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)


def load(path) -> LinearModel:
    with np.load(path, allow_pickle=False) as z:
        return LinearModel(A=z["A"], B=z["B"], C=z["C"], D=z["D"],
                           state_names=tuple(z["state_names"].tolist()),
                           input_names=tuple(z["input_names"].tolist()),
                           output_names=tuple(z["output_names"].tolist()),
                           t=float(z["t"]), x=z["x"], name=str(z["name"]))
