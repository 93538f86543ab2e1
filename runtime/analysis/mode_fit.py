"""Hinge springs and dampers that give target modes (docs/modes.md).

Given the first m (1 to 3) target modes of a family (a panel's bending
modes, from a finite-element model or a test: natural frequency and damping
ratio each), find m springs (one per consecutive group of the family's
hinges, root to tip) and m dampers (on the hinges where damping reaches the
targets, ``fit_hinges``) so that omega_r / omega_r* - 1 = 0 and
zeta_r / zeta_r* - 1 = 0, with ``scipy.optimize.least_squares`` on log k and
log c (positive by construction).  The Jacobian is analytic: the eigenvalue
sensitivities of ``modes.solve`` (d lambda / d k_i, d lambda / d c_i) summed
over each group, through omega = |lambda| and zeta = -Re lambda / |lambda|.

M does not depend on k or c, so it is built once.  A mode belongs to the
family when more than half of its strain energy (sum k_i |x_i|^2) is in the
family's hinges; the targets are the family's slowest m oscillatory modes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..components import flexible_panel
from ..derivation.model import Chain, Hub, Model, ModelError
from . import modes as modal
from .needs_scipy import least_squares, nnls
from .second_order import SecondOrderSystem, structural_system

MAX_TARGETS = 3
# the solve stops when a step changes log k, log c by less than this (relative)
XTOL = 1e-15
SPAN = 12.0   # log k, log c stay within this of the start (a factor of 1.6e5)


@dataclass(frozen=True)
class Target:
    """A mode to reproduce: natural frequency (rad/s) and damping ratio."""

    omega_n: float
    zeta: float


@dataclass(frozen=True)
class Fit:
    """The springs found per spring group, the dampers per damper group (each
    a tuple of the family's hinge coordinates), the family's fitted modes and
    the largest relative residual."""

    k: np.ndarray
    c: np.ndarray
    spring_groups: tuple[tuple[int, ...], ...]
    damper_groups: tuple[tuple[int, ...], ...]
    omega_n: np.ndarray
    zeta: np.ndarray
    residual: float
    evaluations: int

    def per_hinge(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """k and c of each of n hinge coordinates (zero outside the groups)."""
        k, c = np.zeros(n), np.zeros(n)
        for value, members in zip(self.k, self.spring_groups):
            k[list(members)] = value
        for value, members in zip(self.c, self.damper_groups):
            c[list(members)] = value
        return k, c


def check_targets(targets, where: str = "targets") -> list[Target]:
    """1..3 modes, frequencies ascending and > 0, damping ratios in (0, 1)."""
    targets = [t if isinstance(t, Target) else Target(*t) for t in targets]
    if not 1 <= len(targets) <= MAX_TARGETS:
        raise ModelError(where, f"give 1 to {MAX_TARGETS} target modes, got {len(targets)}")
    for i, t in enumerate(targets, start=1):
        if not (np.isfinite(t.omega_n) and t.omega_n > 0.0):
            raise ModelError(f"{where}[{i}]", f"frequency must be > 0, got {t.omega_n}")
        if not (np.isfinite(t.zeta) and 0.0 < t.zeta < 1.0):
            raise ModelError(f"{where}[{i}]", f"damping ratio must be in (0, 1), got {t.zeta}")
    w = [t.omega_n for t in targets]
    if any(b <= a for a, b in zip(w, w[1:])):
        raise ModelError(where, f"target frequencies must increase, got {w}")
    return targets


def family_modes(system: SecondOrderSystem, modes: modal.Modes, family) -> np.ndarray:
    """Indices (ascending omega_n) of the modes with most strain energy in ``family``."""
    k = np.diag(system.K)[system.hinges]
    energy = k[None, :] * np.abs(modes.shapes[:, system.hinges]) ** 2
    share = energy[:, list(family)].sum(axis=1) / energy.sum(axis=1)
    return np.flatnonzero(share > 0.5)


def _strain_shares(system: SecondOrderSystem, modes: modal.Modes, picked, family) -> np.ndarray:
    """e[r, i]: the share of mode r's strain energy in family hinge i."""
    k = np.diag(system.K)[system.hinges][list(family)]
    e = k[None, :] * np.abs(modes.shapes[picked][:, system.n_hub + np.array(family)]) ** 2
    return e / e.sum(axis=1, keepdims=True)


class _Problem:
    """The family's first m modes as functions of log k and log c of the
    spring and damper groups; the residuals are relative, omega_n first."""

    def __init__(self, system, family, w_t, z_t, springs, dampers):
        self.system, self.family, self.w_t, self.z_t = system, list(family), w_t, z_t
        self.springs, self.dampers = springs, dampers
        self.m = len(w_t)

    def assembled(self, p) -> SecondOrderSystem:
        h, s = self.system.n_hub, self.system
        K, C = s.K.copy(), s.C.copy()
        for i in self.family:          # the family's dampers are the groups' or none
            C[h + i, h + i] = 0.0
        for g, members in enumerate(self.springs):
            for i in members:
                K[h + i, h + i] = np.exp(p[g])
        for g, members in enumerate(self.dampers or ()):
            for i in members:
                C[h + i, h + i] = np.exp(p[len(self.springs) + g])
        return replace(s, K=K, C=C)

    def evaluate(self, p):
        s = self.assembled(p)
        md = modal.solve(s)
        picked = family_modes(s, md, self.family)[:self.m]
        if len(picked) < self.m:
            raise ModelError("targets", f"the model has only {len(picked)} oscillatory modes of "
                                        f"this family at these springs, {self.m} asked for")
        return s, md, picked

    def residuals(self, p) -> np.ndarray:
        _, md, picked = self.evaluate(p)
        r = [md.omega_n[picked] / self.w_t - 1.0]
        if self.dampers is not None:
            r.append(md.zeta[picked] / self.z_t - 1.0)
        return np.concatenate(r)

    def jacobian(self, p) -> np.ndarray:
        _, md, picked = self.evaluate(p)
        lam, w, z = md.eigenvalues[picked], md.omega_n[picked], md.zeta[picked]
        cols = [(g, md.dlambda_dk) for g in range(len(self.springs))]
        cols += [(len(self.springs) + g, md.dlambda_dc) for g in range(len(self.dampers or ()))]
        groups = list(self.springs) + list(self.dampers or ())
        J = np.zeros((len(self.residuals(p)), len(p)))
        for (col, d), members in zip(cols, groups):
            # d lambda / d log p = p * sum over the group's hinges of d lambda / d p_i
            dlam = np.exp(p[col]) * d[picked][:, list(members)].sum(axis=1)
            dw = (np.conj(lam) * dlam).real / w            # omega = |lambda|
            J[:self.m, col] = dw / self.w_t
            if self.dampers is not None:
                J[self.m:, col] = (-dlam.real - z * dw) / w / self.z_t   # zeta = -Re(lambda) / omega
        return J

    def solve(self, p0):
        # trust-region reflective within e^+-SPAN of the start: a step never leaves
        # the physical range (exp overflow, or a spring so soft the mode is lost)
        return least_squares(self.residuals, p0, jac=self.jacobian, method="trf",
                             bounds=(p0 - SPAN, p0 + SPAN), xtol=XTOL, ftol=XTOL, gtol=XTOL,
                             max_nfev=200)


def fit_hinges(system: SecondOrderSystem, family, targets) -> Fit:
    """k and c of ``family`` (hinge coordinates, root to tip) so that the
    family's first len(targets) modes are the targets (module docstring):

    1. springs: m consecutive groups, scaled so the first undamped frequency
       is the first target, then solved for the m undamped frequencies;
    2. dampers: for light damping zeta_r / omega_r = 1/2 sum_i (c_i / k_i) e_ri
       (e_ri: mode r's strain-energy share in hinge i), a linear problem in
       c_i / k_i >= 0, solved by non-negative least squares; its basic
       solution names m hinges, each given its own damper (when it names
       fewer, the dampers are the spring groups instead);
    3. all 2m together, from there, on the exact eigenvalues."""
    targets = check_targets(targets)
    m = len(targets)
    family = list(family)
    if len(family) < m:
        raise ModelError("targets", f"{m} target modes need at least {m} hinges, got {len(family)}")
    springs = tuple(tuple(int(i) for i in g) for g in np.array_split(family, m))
    w_t = np.array([t.omega_n for t in targets])
    z_t = np.array([t.zeta for t in targets])
    h = system.n_hub
    evaluations = 0

    k0 = np.array([system.K[h + i, h + i] for i in family])
    k0 = np.where(k0 > 0.0, k0, 1.0)
    stage1 = _Problem(system, family, w_t, z_t, springs, None)
    start = np.log([k0[[family.index(i) for i in g]].mean() for g in springs])
    _, md, picked = stage1.evaluate(start)
    start += 2.0 * np.log(w_t[0] / md.omega_n[picked[0]])
    sol = stage1.solve(start)
    evaluations += sol.nfev
    s, md, picked = stage1.evaluate(sol.x)

    e = _strain_shares(s, md, picked, family)
    tau, _ = nnls(e, 2.0 * z_t / w_t)
    chosen = [family[i] for i in np.flatnonzero(tau > 0.0)]
    tries = []
    if len(chosen) == m:
        k_of = {i: float(np.exp(sol.x[g])) for g, members in enumerate(springs) for i in members}
        c0 = [tau[family.index(i)] * k_of[i] for i in chosen]
        tries.append((tuple((i,) for i in chosen), np.log(c0)))
    tries.append((springs, np.log(2.0 * z_t[0] / w_t[0]) + sol.x))
    best = None
    for dampers, c_start in tries:
        problem = _Problem(system, family, w_t, z_t, springs, dampers)
        joint = problem.solve(np.concatenate([sol.x, c_start]))
        evaluations += joint.nfev
        _, md, picked = problem.evaluate(joint.x)
        res = float(np.max(np.abs(problem.residuals(joint.x))))
        fit = Fit(np.exp(joint.x[:m]), np.exp(joint.x[m:]), springs, dampers, md.omega_n[picked],
                  md.zeta[picked], res, evaluations)
        if best is None or fit.residual < best.residual:
            best = fit
        if best.residual <= XTOL * 1e6:
            break
    return replace(best, evaluations=evaluations)


def fitted_flexible_panel(name: str, *, bending_modes, **panel) -> tuple[Chain, Fit]:
    """``components.flexible_panel`` with its bending springs and dampers
    solved for: ``bending_modes`` lists (omega_n rad/s, zeta) of the first
    1-3 bending modes of the panel cantilevered at its root (a fixed hub, as
    a finite-element model or a test on a fixture gives them); ``panel``
    holds the component's other arguments (k_bending, c_bending, if given,
    are only the start's stiffness ratios)."""
    chain = flexible_panel(name, **panel)
    # a fixed root: the hub's mass properties do not enter the hinge block
    system = structural_system(Model(Hub(1.0, np.eye(3)), [chain]), hub="fixed")
    n = len(chain.bodies) // 2
    family = [2 * i for i in range(n)]                  # DOF order: bending 1, torsion 1, ...
    fit = fit_hinges(system, family, bending_modes)
    k, c = fit.per_hinge(len(system.dofs))
    panel = dict(panel, k_bending=list(k[family]), c_bending=list(c[family]))
    return flexible_panel(name, **panel), fit
