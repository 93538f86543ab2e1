"""Structural modes of M q'' + C q' + K q = 0 (``second_order``): natural
frequencies, damping ratios, shapes, modal participation and the eigenvalues'
sensitivities to the hinge springs and dampers (docs/modes.md).

A mode q = Re(x e^(lambda t)) solves (lambda^2 M + lambda C + K) x = 0.  The
coordinates that carry neither spring nor damper (the free hub's six, and any
free hinge with k = c = 0) condense out exactly: for lambda != 0 their rows
read lambda^2 (M_RR x_R + M_RE x_E) = 0, so x_R = -M_RR^-1 M_RE x_E and the
rest obey the Schur complement M_E = M_EE - M_ER M_RR^-1 M_RE.  Each condensed
coordinate is a zero-frequency (rigid-body) mode, and so is each remaining
hinge with k = 0 (c > 0: a zero eigenvalue and a pure decay).  The remaining
quadratic eigenproblem is solved in its first-order form by scipy's
generalized eigensolver (no inverse of M), A z = lambda B z with
z = [x, lambda x], A = [[0, I], [-K, -C]], B = [[I, 0], [0, M_E]].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .needs_scipy import linalg
from .second_order import SecondOrderSystem

HUB_DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True)
class Modes:
    """The oscillatory modes in ascending omega_n (row r of every array is
    mode r) and what the solve left out of them.

    ``shapes[r]``: x over ``coordinates`` (m for B's displacement, rad for the
    hub rotation and the hinges), scaled so its largest hinge entry is 1 (real;
    complex where damping couples the hinges non-proportionally).
    ``effective_mass[r, j]``: |L_rj|^2 / (x_h^H M_hh x_h), L_r = coupling x_h,
    x_h the hinge part (kg for the translations of B, kg m^2 for the rotations
    about B); ``participation`` divides it by its sum over a complete set of
    undamped cantilevered modes, the diagonal of coupling M_hh^-1 coupling^T.
    ``dlambda_dk[r, i]``, ``dlambda_dc[r, i]``: d lambda_r / d k_i and d c_i of
    hinge coordinate i.  ``overdamped``: the decay rates (1/s) of the real
    eigenvalues, not modes with a frequency."""

    eigenvalues: np.ndarray
    shapes: np.ndarray
    effective_mass: np.ndarray
    participation: np.ndarray
    dlambda_dk: np.ndarray
    dlambda_dc: np.ndarray
    n_rigid: int
    overdamped: np.ndarray
    coordinates: tuple[str, ...]
    hub: str
    n_hub: int

    @property
    def omega_n(self) -> np.ndarray:
        """Natural frequencies |lambda|, rad/s."""
        return np.abs(self.eigenvalues)

    @property
    def zeta(self) -> np.ndarray:
        """Damping ratios -Re(lambda) / |lambda|."""
        return -self.eigenvalues.real / np.abs(self.eigenvalues)

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.omega_n / (2.0 * np.pi)


def _condensed(system: SecondOrderSystem):
    """Indices R (no spring, no damper) and E, and M_E, the Schur complement."""
    k, c = np.diag(system.K), np.diag(system.C)
    R = np.flatnonzero((k == 0.0) & (c == 0.0))
    E = np.flatnonzero((k != 0.0) | (c != 0.0))
    M = system.M
    if len(R) == 0:
        return R, E, M[np.ix_(E, E)], np.zeros((0, len(E)))
    # x_R = -M_RR^-1 M_RE x_E (M_RR is a principal block of a positive definite M)
    back = -linalg.solve(M[np.ix_(R, R)], M[np.ix_(R, E)], assume_a="pos")
    return R, E, M[np.ix_(E, E)] + M[np.ix_(E, R)] @ back, back


def eigenpairs(system: SecondOrderSystem):
    """(lambda, x over all coordinates, n_rigid) of the non-zero eigenvalues:
    the complex ones with Im > 0 and the real ones."""
    R, E, M_E, back = _condensed(system)
    n = len(E)
    k = np.diag(system.K)[E]
    n_zero = int(np.count_nonzero(k == 0.0))       # damped but unsprung hinges
    n_rigid = len(R) + n_zero
    N = len(system.coordinates)
    if n == 0:
        return np.zeros(0, complex), np.zeros((0, N), complex), n_rigid
    I, Z = np.eye(n), np.zeros((n, n))
    A = np.block([[Z, I], [-system.K[np.ix_(E, E)], -system.C[np.ix_(E, E)]]])
    B = np.block([[I, Z], [Z, M_E]])
    lam, z = linalg.eig(A, B)
    # the n_zero exact zeros (K x = 0 with C x != 0) are the smallest |lambda|
    order = np.argsort(np.abs(lam))
    lam, z = lam[order[n_zero:]], z[:, order[n_zero:]]
    keep = lam.imag >= 0.0  # one of each conjugate pair; real eigenvalues have Im = 0 exactly
    lam, xE = lam[keep], z[:n, keep]
    x = np.zeros((N, len(lam)), complex)
    x[E] = xE
    x[R] = back @ xE
    return lam, x.T, n_rigid


def _normalized(x: np.ndarray, hinges: slice) -> np.ndarray:
    """Each row scaled so its largest-magnitude hinge entry is 1."""
    h = x[:, hinges]
    if h.size == 0:   # no modes (a hub without free hinges has none): nothing to scale
        return x
    pivot = h[np.arange(len(h)), np.argmax(np.abs(h), axis=1)]
    return x / pivot[:, None]


def solve(system: SecondOrderSystem) -> Modes:
    """The modes of ``system`` (module docstring)."""
    lam, x, n_rigid = eigenpairs(system)
    oscillatory = lam.imag > 0.0
    overdamped = np.sort(-lam[~oscillatory].real)
    lam, x = lam[oscillatory], x[oscillatory]
    order = np.argsort(np.abs(lam))
    lam, x = lam[order], _normalized(x[order], system.hinges)
    h = system.hinges
    M_hh = system.M[h, h]
    xh = x[:, h]
    L = xh @ system.coupling.T                               # (modes, 6)
    m_modal = np.einsum("ri,ij,rj->r", xh.conj(), M_hh, xh).real
    eff = np.abs(L) ** 2 / m_modal[:, None]
    total = np.einsum("ji,ji->j", system.coupling,
                      np.linalg.solve(M_hh, system.coupling.T).T) if xh.shape[1] else np.zeros(6)
    with np.errstate(invalid="ignore", divide="ignore"):
        part = np.where(total > 0.0, eff / np.where(total > 0.0, total, 1.0), 0.0)
    # d lambda / d p = -x^T (dQ/dp) x / x^T Q'(lambda) x, Q = lambda^2 M + lambda C + K
    # symmetric, so the left eigenvector is x itself (transposed, not conjugated)
    denom = (2.0 * lam * np.einsum("ri,ij,rj->r", x, system.M, x)
             + np.einsum("ri,ij,rj->r", x, system.C, x))
    dk = -xh ** 2 / denom[:, None]
    return Modes(lam, x, eff, part, dk, lam[:, None] * dk, n_rigid, overdamped,
                 system.coordinates, system.hub, system.n_hub)


def table(modes: Modes, labels: dict[str, str] | None = None) -> str:
    """The modes as a text table: frequency, damping, participation (percent
    of the hinges' coupling to each hub direction) and the hinge that moves most,
    named by ``labels`` (a DOF name -> the component's name for it) where given."""
    labels = labels or {}
    head = (f"{len(modes.eigenvalues)} structural modes, {modes.n_rigid} rigid "
            f"(zero-frequency) left out, hub {modes.hub}"
            + (f", {len(modes.overdamped)} overdamped" if len(modes.overdamped) else ""))
    cols = " ".join(f"{'%' + d:>6}" for d in HUB_DIRECTIONS)
    lines = [head]
    if len(modes.eigenvalues):
        lines.append(f"{'mode':>4} {'omega_n rad/s':>14} {'f Hz':>12} {'zeta':>10} {cols}  largest hinge")
    for r in range(len(modes.eigenvalues)):
        pct = " ".join(f"{100 * p:6.1f}" for p in modes.participation[r])
        hinge = modes.coordinates[modes.n_hub + int(np.argmax(np.abs(modes.shapes[r, modes.n_hub:])))]
        lines.append(f"{r + 1:>4} {modes.omega_n[r]:14.7g} {modes.frequency_hz[r]:12.7g} "
                     f"{modes.zeta[r]:10.4g} {pct}  {labels.get(hinge, hinge)}")
    if len(modes.overdamped):
        lines.append("overdamped decay rates 1/s: "
                     + ", ".join(f"{s:.4g}" for s in modes.overdamped))
    return "\n".join(lines)
