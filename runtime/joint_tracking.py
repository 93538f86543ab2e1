"""A joint-space tracking controller for the flight-software loop (issue 12),
a PD on the reference with feed-forward of the reference acceleration
through the effector's mass matrix, as Basilisk's ``hingedJointArrayMotor``:
with the desired acceleration

    a = theta_ddot_ref + K (theta_ref - theta) + P (theta_dot_ref - theta_dot)

(K [1/s^2] and P [1/s] per-DOF gains),

- ``hub="held"`` (Basilisk's form): u = M_theta a - C*_0, M_theta the
  effector's mass matrix (Eq. 48) and C*_0 its right-hand side (Eq. 51) at
  zero hinge torque: the effector's Eq. 10 with the hub accelerations taken
  as zero (the hub's reaction assumed cancelled); the PD must correct what the
  hub's motion then leaves.
- ``hub="free"`` (the default): u = M_eff (a - theta_ddot_0), with
  theta_ddot_0 the hinge accelerations at zero hinge torque and M_eff the
  inverse of d theta_ddot / d u, the chain's mass matrix with the hub free
  (Eqs. 12-15 solved together; the kernel's response to a unit torque at
  each hinge): the feed-forward then gives a exactly at the sampled state.

Both read the model through the kernel at the sampled state; the commands
are held over the control period (``simulation.fsw``).

Use: ``run(scenario, fsw=JointTracking(scenario, "arm", references, K, P), period=dt_c)``
with the hinges' own springs, dampers and references off (k = c = 0).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .derivation.model import Chain, Model, ModelError
from .generated._kernels import Kernel
from .scenario.profiles import DEGREE
from .simulation.fsw import Command


class JointTracking:
    """The controller of the module docstring for one chain; ``references``
    maps each of its DOF names to a reference profile (``scenario.profiles``
    kinds); DOFs without one hold their initial angle."""

    def __init__(self, scenario, chain: str, references: dict, K, P, hub: str = "free"):
        if hub not in ("free", "held"):
            raise ModelError("hub", f"expected \"free\" or \"held\", got {hub!r}")
        self.hub = hub
        model = scenario.model
        names = [c.name for c in model.chains]
        if chain not in names:
            raise ModelError("chain", f"no such chain {chain!r} (chains: {', '.join(names)})")
        self.chain = names.index(chain)
        lo = sum(c.n for c in model.chains[:self.chain])
        n = model.chains[self.chain].n
        self.dofs = slice(lo, lo + n)
        self.dof_names = model.dof_names[lo:lo + n]
        unknown = set(references) - set(self.dof_names)
        if unknown:
            raise ModelError("references", f"{sorted(unknown)[0]!r} is not a DOF of chain {chain!r}")
        bodies = model.chains[self.chain].bodies
        self.segments = []
        for name, body in zip(self.dof_names, bodies):
            prof = references.get(name)
            self.segments.append(prof.segments(body.hinge.theta) if prof is not None else None)
        self.theta0 = np.array([b.hinge.theta for b in bodies])
        self.K = np.broadcast_to(np.asarray(K, float), (n,)).copy()
        self.P = np.broadcast_to(np.asarray(P, float), (n,)).copy()
        self.kernel = Kernel(model)
        self._zeros = np.zeros(model.n_total)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """theta_ref, theta_dot_ref, theta_ddot_ref of the chain's DOFs at t."""
        n = len(self.segments)
        out = np.zeros((3, n))
        out[0] = self.theta0
        powers = np.arange(DEGREE + 1)
        for i, segs in enumerate(self.segments):
            if segs is None:
                continue
            seg = segs[0]
            for s in segs:
                if t >= s.t0:
                    seg = s
            c, tau = np.asarray(seg.coef), t - seg.t0
            out[0, i] = c @ tau ** powers
            out[1, i] = (c[1:] * powers[1:]) @ tau ** powers[:-1]
            out[2, i] = (c[2:] * powers[2:] * powers[1:-1]) @ tau ** powers[:-2]
        return out[0], out[1], out[2]

    def __call__(self, t, state) -> Command:
        theta_ref, rate_ref, acc_ref = self.reference(t)
        th, thd = state.theta[self.dofs], state.theta_dot[self.dofs]
        desired = acc_ref + self.K * (theta_ref - th) + self.P * (rate_ref - thd)
        args = (np.ascontiguousarray(state.omega_BN_B), np.ascontiguousarray(state.theta),
                np.ascontiguousarray(state.theta_dot))
        base = self.kernel.accelerations(*args, u=self._zeros)[2][self.dofs].copy()
        if self.hub == "held":
            blocks = self.kernel.blocks()[self.chain]
            u = blocks["M_theta"] @ desired - blocks["C_star"]
        else:
            n = len(self.dof_names)
            G = np.empty((n, n))             # d theta_ddot / d u, hub free (linear in u)
            unit = self._zeros.copy()
            for j in range(n):
                unit[self.dofs.start + j] = 1.0
                G[:, j] = self.kernel.accelerations(*args, u=unit)[2][self.dofs] - base
                unit[self.dofs.start + j] = 0.0
            u = np.linalg.solve(G, desired - base)
        return Command(u=dict(zip(self.dof_names, u)))


def tracking_setup(scenario, chain: str, K, P, hub: str = "free"):
    """(scenario, controller): the chain's hinges with their springs and
    dampers off (k = c = 0) and their reference profiles handed to a
    ``JointTracking`` controller instead."""
    names = [c.name for c in scenario.model.chains]
    if chain not in names:
        raise ModelError("chain", f"no such chain {chain!r} (chains: {', '.join(names)})")
    k = names.index(chain)
    target = scenario.model.chains[k]
    lo = sum(c.n for c in scenario.model.chains[:k])
    dofs = set(scenario.model.dof_names[lo:lo + target.n])

    def free(body):
        return dataclasses.replace(body, hinge=dataclasses.replace(body.hinge, k=0.0, c=0.0))

    chains = [Chain(c.name, [free(b) for b in c.bodies]) if c is target else c for c in scenario.model.chains]
    references = {d: p for d, p in scenario.profiles.items() if d in dofs}
    profiles = {d: p for d, p in scenario.profiles.items() if d not in dofs}
    free_scenario = dataclasses.replace(scenario, model=Model(scenario.model.hub, chains), profiles=profiles)
    return free_scenario, JointTracking(free_scenario, chain, references, K, P, hub)
