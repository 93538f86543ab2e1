"""Hinge springs and dampers that give target modes (docs/modes.md).

Given the first m (1 to 3) target modes of a family (a panel's bending
modes, from a finite-element model or a test: natural frequency and damping
ratio each), split the family's hinges into m consecutive groups (root to
tip) with one spring k_g and one damper c_g each, and solve the 2m equations
omega_r / omega_r* - 1 = 0, zeta_r / zeta_r* - 1 = 0 for the 2m unknowns
log k_g, log c_g (logarithms keep them positive) with
``scipy.optimize.least_squares``.  The Jacobian is analytic: the eigenvalue
sensitivities of ``modes.solve`` (d lambda / d k_i, d lambda / d c_i) summed
over each group, through omega = |lambda| and zeta = -Re lambda / |lambda|.

M does not depend on k or c, so it is built once.  A mode belongs to the
family when more than half of its strain energy (sum k_i |x_i|^2) is in the
family's hinges; the targets are the family's slowest m oscillatory modes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares

from ..components import flexible_panel
from ..derivation.model import Chain, Hub, Model, ModelError
from . import modes as modal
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
    """Per group the spring and damper found, the group's hinge coordinates,
    the family's fitted modes and the largest relative residual."""

    k: np.ndarray
    c: np.ndarray
    groups: tuple[tuple[int, ...], ...]
    omega_n: np.ndarray
    zeta: np.ndarray
    residual: float
    evaluations: int

    def per_hinge(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """k and c of each of the family's n hinges, in family order."""
        k, c = np.zeros(n), np.zeros(n)
        for g, members in enumerate(self.groups):
            k[list(members)] = self.k[g]
            c[list(members)] = self.c[g]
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


def fit_hinges(system: SecondOrderSystem, family, targets) -> Fit:
    """k and c per group of ``family`` (hinge coordinates, root to tip) so
    that the family's first len(targets) modes are the targets."""
    targets = check_targets(targets)
    m = len(targets)
    family = list(family)
    if len(family) < m:
        raise ModelError("targets", f"{m} target modes need at least {m} hinges, got {len(family)}")
    groups = tuple(tuple(int(i) for i in g) for g in np.array_split(family, m))
    w_t = np.array([t.omega_n for t in targets])
    z_t = np.array([t.zeta for t in targets])
    h = system.n_hub

    def assembled(p):
        K, C = system.K.copy(), system.C.copy()
        for g, members in enumerate(groups):
            for i in members:
                K[h + i, h + i] = np.exp(p[g])
                C[h + i, h + i] = np.exp(p[m + g])
        return replace(system, K=K, C=C)

    def evaluate(p):
        s = assembled(p)
        md = modal.solve(s)
        picked = family_modes(s, md, family)[:m]
        if len(picked) < m:
            raise ModelError("targets", f"the model has only {len(picked)} oscillatory modes of "
                                        f"this family at these springs, {m} asked for")
        return md, picked

    def residuals(p):
        md, picked = evaluate(p)
        return np.concatenate([md.omega_n[picked] / w_t - 1.0, md.zeta[picked] / z_t - 1.0])

    def jacobian(p):
        md, picked = evaluate(p)
        lam, w, z = md.eigenvalues[picked], md.omega_n[picked], md.zeta[picked]
        J = np.zeros((2 * m, 2 * m))
        for g, members in enumerate(groups):
            idx = list(members)
            for col, d in ((g, md.dlambda_dk), (m + g, md.dlambda_dc)):
                # d lambda / d log p = p * sum over the group's hinges of d lambda / d p_i
                dlam = np.exp(p[col]) * d[picked][:, idx].sum(axis=1)
                dw = (np.conj(lam) * dlam).real / w            # omega = |lambda|
                dz = (-dlam.real - z * dw) / w                  # zeta = -Re(lambda) / omega
                J[:m, col] = dw / w_t
                J[m:, col] = dz / z_t
        return J

    # start: the family's springs scaled so its first undamped frequency is the
    # first target, dampers stiffness-proportional for the first damping ratio
    k0 = np.array([system.K[h + i, h + i] for i in family])
    k0 = np.where(k0 > 0.0, k0, 1.0)
    undamped = replace(system, C=np.zeros_like(system.C))
    K = system.K.copy()
    K[np.ix_([h + i for i in family], [h + i for i in family])] = np.diag(k0)
    first = modal.solve(replace(undamped, K=K))
    picked = family_modes(replace(undamped, K=K), first, family)
    scale = (w_t[0] / first.omega_n[picked[0]]) ** 2 if len(picked) else 1.0
    k_start = np.array([scale * k0[[family.index(i) for i in g]].mean() for g in groups])
    p0 = np.log(np.concatenate([k_start, 2.0 * z_t[0] / w_t[0] * k_start]))
    # trust-region reflective within e^+-SPAN of the start: a step never leaves
    # the physical range (exp overflow, or a spring so soft the mode is lost)
    sol = least_squares(residuals, p0, jac=jacobian, method="trf", bounds=(p0 - SPAN, p0 + SPAN),
                        xtol=XTOL, ftol=XTOL, gtol=XTOL, max_nfev=200)
    md, picked = evaluate(sol.x)
    res = np.concatenate([md.omega_n[picked] / w_t - 1.0, md.zeta[picked] / z_t - 1.0])
    return Fit(np.exp(sol.x[:m]), np.exp(sol.x[m:]), groups, md.omega_n[picked],
               md.zeta[picked], float(np.max(np.abs(res))), int(sol.nfev))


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
