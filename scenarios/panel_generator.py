"""Write the paper's flexible-panel scenario (Sec. VI.B) for any number of subpanels.

    python scenarios/panel_generator.py N [-o FILE] [--expand] [--mode F_HZ ZETA ...] [--implicit RTOL]

The panel is always the paper's 18 x 3 x 0.3 m, 100 kg plate on the 1000 kg
hub, slewing to sigma_RN = [0.3, 0.4, 0.5] under MRP feedback (T = 50 s,
xi = 0.9) for 10 minutes at dt = 0.1 s; N only changes how finely it is
lumped.  By default the panel is a ``flexible_panel`` component table; with
``--expand`` it is written out as the equivalent ``spinning_bodies`` chain,
body by body (the same model: the tests check both against each other).
``scenarios/flexible_panel.toml`` is this script's output for N = 5.

The paper gives every hinge the same spring and damper whatever the
lumping, so finer lumping makes the chain stiffer: its fastest linearized
mode grows about as N^3 (|lambda| = 7.6 1/s for N = 5, 48 for N = 8, 434 for
N = 16), mostly through the bending dampers acting on ever smaller
subpanels.  Classic RK4 is stable only for |lambda| dt below about 2.8, so
the generator picks the RK4 step: the paper's 0.1 s, or the largest step of
the 1-2-5 series (a divisor of the 1 s output interval) with
|lambda|max dt <= 1 (``--dt`` overrides it).  ``--implicit RTOL`` instead
writes ``integrator = "implicit"`` (Radau IIA, docs/scenario-format.md) at
that rtol: its steps follow the slow motion the controller and the panel's
first modes make, whatever the lumping (64 subpanels: the free spacecraft's
fastest mode 1.45e4 1/s, RK4 unstable above 1.92e-4 s, 3.1 million steps;
the implicit run at rtol 1e-8 takes 771 steps for the 600 s and is within
2e-9 rad of a converged run: benchmarks/implicit_step.py).

``--mode F_HZ ZETA`` (one to three times, slowest first) gives target
frequencies and damping ratios of the panel's first bending modes,
cantilevered at its root (from a finite-element model or a test on a
fixture); the generator then solves for per-subpanel bending springs and
dampers that reproduce them (``kanechain.analysis.mode_fit``, docs/modes.md),
prints the fit and its residual, and writes them into the scenario.
Targets no panel of this lumping reaches are refused (exit status 2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from kanechain.derivation.model import ModelError

PANEL = dict(length=18.0, width=3.0, thickness=0.3, mass=100.0, r_HB_B=[0.0, 1.5, 2.85],
             k_bending=400.0, c_bending=80.0, k_torsion=20.0, c_torsion=10.0)

HEAD = """\
# The paper's Section VI.B: a spacecraft with a highly flexible panel, slewing
# from rest to an inertial target attitude under MRP feedback.
# Written by scenarios/panel_generator.py {n}{expand_flag} (edit that, not this file).
# Run:  kanechain run {path} -o out/{stem}.npz
name = "flexible panel, {n} subpanels (Vaz Carneiro, Allard, Schaub, Sec. VI.B)"

[simulation]
duration = 600.0          # 10 min
{step}output_dt = 1.0

[gravity]
mu = 3.986004415e14       # Earth, m^3/s^2

[hub]                     # Table 3: a 3 x 3 x 6 m box of 1000 kg
mass = 1000.0
I_Bc_B = [[3750.0, 0.0, 0.0], [0.0, 3750.0, 0.0], [0.0, 0.0, 1500.0]]
r_BcB_B = [0.0, 0.0, 0.0]
sigma_BN = [0.0, 0.0, 0.0]
omega_BN_B = [0.0, 0.0, 0.0]

[hub.orbit]               # Table 4
a = 8000e3                # m
e = 0.1
i = 0.0
raan = 0.0
argp = 0.0
f = 0.0

[hub.controller]          # MRP feedback to the inertial target
type = "mrp_pd"
sigma_RN = [0.3, 0.4, 0.5]
T = 50.0                  # s, settling time
xi = 0.9                  # damping ratio

# An 18 x 3 x 0.3 m, 100 kg panel in {n} subpanels of {m_sub:g} kg: each a massless
# bending body about x, then the subpanel twisting about y.  Subpanel inertia
# diag({Ixx:.10g}, {Iyy:.10g}, {Izz:.10g}) kg m^2 about its CoM [0, {com:.10g}, 0] m, first
# hinge [0, 1.5, 2.85] m from B, hinge spacing [0, {spacing:.10g}, 0] m{table7}.
"""

COMPONENT = """\
[[effector]]
type = "flexible_panel"
name = "panel"
length = 18.0             # m, along the hinge frame's y
width = 3.0               # m, along x
thickness = 0.3           # m, along z
mass = 100.0              # kg
n_subpanels = {n}
r_HB_B = [0.0, 1.5, 2.85] # m, root of the first subpanel from B
k_bending = 400.0         # N m/rad
c_bending = 80.0          # N m s/rad
k_torsion = 20.0          # N m/rad
c_torsion = 10.0          # N m s/rad
"""


# the paper's 0.1 s, then 0.05, 0.02, 0.01, 0.005, ... (written so each is the decimal it reads)
STEPS = [0.1] + [float(f"{m}e-{e}") for e in range(2, 10) for m in (5, 2, 1)]


# the fit must reach the targets to this (largest relative residual of omega_n and zeta)
FIT_TOL = 1e-9


def panel_chain(n: int, bending_modes=None):
    """(the panel's chain, the fit or None): the paper's springs, or with
    ``bending_modes`` [(omega_n rad/s, zeta), ...] the bending springs and
    dampers fitted to them (ModelError when they are out of reach)."""
    from kanechain.analysis.mode_fit import fitted_flexible_panel
    from kanechain.components import flexible_panel
    from kanechain.derivation.model import ModelError

    if not bending_modes:
        return flexible_panel("panel", n_subpanels=n, **PANEL), None
    chain, fit = fitted_flexible_panel("panel", n_subpanels=n, bending_modes=bending_modes, **PANEL)
    if fit.residual > FIT_TOL:
        raise ModelError("--mode", "these targets are out of reach of the panel's hinges "
                                   f"(largest relative residual {fit.residual:.3g}: "
                                   f"{fit_summary(fit, bending_modes)}); see docs/modes.md")
    return chain, fit


def fit_summary(fit, bending_modes) -> str:
    import math

    return "; ".join(f"mode {r + 1}: {w / (2 * math.pi):.6g} Hz, zeta {z:.6g} "
                     f"(target {t[0] / (2 * math.pi):.6g} Hz, {t[1]:.6g})"
                     for r, (w, z, t) in enumerate(zip(fit.omega_n, fit.zeta, bending_modes)))


def fastest_mode(chain) -> float:
    """|lambda|max of the panel's hinge dynamics linearized about the
    undeflected state on a fixed hub: theta_ddot = -M^-1 (K theta + C theta_dot),
    M the effector mass matrix (Eq. 48) at theta = 0."""
    from kanechain.analysis.advice import mode_rate
    from kanechain.derivation.reference import chain_kinematics, effector_mass_matrix

    kin = chain_kinematics(chain, np.zeros(chain.n), np.zeros(chain.n), np.zeros(3))
    return mode_rate(effector_mass_matrix(kin), np.diag([b.hinge.k for b in chain.bodies]),
                     np.diag([b.hinge.c for b in chain.bodies]))


def _vec(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def _mat(m) -> str:
    return "[" + ", ".join(_vec(row) for row in m) + "]"


def expanded_bodies(chain) -> str:
    """The component's chain written out as [[effector.body]] tables."""
    out = ['[[effector]]\ntype = "spinning_bodies"\nname = "panel"\n']
    for i, b in enumerate(chain.bodies):
        kind = "bending" if i % 2 == 0 else "torsion"
        out.append(f"\n[[effector.body]]                 # subpanel {i // 2 + 1}, {kind}\n"
                   f"mass = {b.mass!r}\nI_Sc_S = {_mat(b.I_Sc_S)}\nr_ScS_S = {_vec(b.r_ScS_S)}\n"
                   f"r_SP_P = {_vec(b.r_SP_P)}\ns_hat_S = {_vec(b.s_hat_S)}\n"
                   f"k = {b.hinge.k!r}\nc = {b.hinge.c!r}\n")
    return "".join(out)


def fitted_springs(chain, fit, bending_modes) -> str:
    """The component's bending keys with the fitted per-subpanel values."""
    bend = chain.bodies[0::2]
    lines = "\n".join("#   " + part for part in fit_summary(fit, bending_modes).split("; "))
    return (f"# bending springs and dampers fitted to {len(fit.k)} target mode(s), panel "
            f"cantilevered at its root\n# (largest relative residual {fit.residual:.2g}):\n"
            f"{lines}\n"
            f"k_bending = {_vec([b.hinge.k for b in bend])}\n"
            f"c_bending = {_vec([b.hinge.c for b in bend])}\n")


IMPLICIT_STEP = """\
dt = 0.01                 # s, the implicit integrator's first trial step
integrator = "implicit"   # Radau IIA of order 5: steps sized to the slow motion, not the stiff hinges
rtol = {rtol!r}
atol = {atol!r}
"""


def scenario_text(n: int, expand: bool = False, path: str = "scenarios/flexible_panel.toml",
                  dt: float | None = None, bending_modes=None, panel=None,
                  implicit_rtol: float | None = None) -> str:
    """The scenario; ``bending_modes`` [(omega_n rad/s, zeta), ...] fits the
    bending springs and dampers to them (``panel``: panel_chain's result, if
    already at hand); ``implicit_rtol`` integrates with the implicit
    integrator at that rtol (atol 1e-2 times it) instead of RK4."""
    if n < 1:
        raise ValueError(f"the number of subpanels must be >= 1, got {n}")
    chain, fit = panel if panel is not None else panel_chain(n, bending_modes)
    if implicit_rtol is not None:  # no RK4 step to choose, so no eigenvalues to compute
        step, flags = (IMPLICIT_STEP.format(rtol=implicit_rtol, atol=implicit_rtol * 1e-2),
                       f" --implicit {implicit_rtol!r}")
    else:
        lam = fastest_mode(chain)
        if dt is None:
            dt = next(h for h in STEPS if h * lam <= 1.0)
            dt_note = f"fastest linearized mode {lam:.3g} 1/s, dt |lambda| = {dt * lam:.2f}"
        else:
            dt_note = f"given; fastest linearized mode {lam:.3g} 1/s, dt |lambda| = {dt * lam:.2f}"
        step = f"dt = {dt!r:<21}# s, RK4 ({dt_note})\n"
        flags = "" if "given" not in dt_note else f" --dt {dt!r}"
    m_sub, l_sub = PANEL["mass"] / n, PANEL["length"] / n
    w, t = PANEL["width"], PANEL["thickness"]
    flags = (" --expand" if expand else "") + flags
    for w, z in bending_modes or ():
        flags += f" --mode {float(w / (2 * np.pi))!r} {float(z)!r}"
    head = HEAD.format(
        n=n, expand_flag=flags, step=step, path=path, stem=Path(path).stem,
        m_sub=m_sub, Ixx=m_sub * (l_sub * l_sub + t * t) / 12.0,
        Iyy=m_sub * (w * w + t * t) / 12.0, Izz=m_sub * (w * w + l_sub * l_sub) / 12.0,
        com=l_sub / 2.0, spacing=l_sub, table7=" (Table 7)" if n == 5 else "")
    if expand:
        return head + expanded_bodies(chain)
    body = COMPONENT.format(n=n)
    if fit is not None:
        body = "\n".join(line for line in body.splitlines()
                          if not line.startswith(("k_bending", "c_bending"))) + "\n"
        body += fitted_springs(chain, fit, bending_modes)
    return head + body


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("n", type=int, help="number of subpanels (>= 1)")
    ap.add_argument("-o", "--output", help="scenario file to write (default: standard output)")
    ap.add_argument("--expand", action="store_true",
                    help="write the explicit spinning_bodies chain instead of the component")
    ap.add_argument("--dt", type=float, default=None,
                    help="RK4 step in s (default: chosen from the chain's fastest mode)")
    ap.add_argument("--implicit", type=float, default=None, metavar="RTOL",
                    help="integrate with the implicit integrator (Radau IIA) at this rtol, atol 1e-2 "
                         "times it, instead of RK4 (for finely lumped, stiff panels)")
    ap.add_argument("--mode", nargs=2, type=float, action="append", metavar=("F_HZ", "ZETA"),
                    help="target frequency (Hz) and damping ratio of a bending mode of the panel "
                         "cantilevered at its root; one to three times, slowest first: fits the "
                         "bending springs and dampers")
    args = ap.parse_args(argv)
    if args.n < 1:
        ap.error(f"the number of subpanels must be >= 1, got {args.n}")
    if args.implicit is not None and not args.implicit > 0:
        ap.error(f"--implicit: rtol must be > 0, got {args.implicit}")
    if args.implicit is not None and args.dt is not None:
        ap.error("--dt is RK4's step: not with --implicit")
    if args.dt is not None and not (args.dt > 0 and round(1.0 / args.dt) * args.dt == 1.0):
        ap.error(f"--dt must be > 0 and divide the 1 s output interval, got {args.dt}")
    targets = [(2.0 * np.pi * f, z) for f, z in args.mode or ()]
    if args.output and not Path(args.output).resolve().parent.is_dir():
        print(f"panel_generator: -o: folder {str(Path(args.output).parent)!r} does not exist",
              file=sys.stderr)
        return 2
    try:
        panel = panel_chain(args.n, targets)
    except ModelError as err:
        print(f"panel_generator: {err}", file=sys.stderr)
        return 2
    if panel[1] is not None:
        print(f"panel_generator: fitted {len(targets)} bending mode(s), largest relative residual "
              f"{panel[1].residual:.2g}: {fit_summary(panel[1], targets)}", file=sys.stderr)
    text = scenario_text(args.n, args.expand, args.output or f"panel_{args.n}.toml", args.dt,
                         targets, panel, args.implicit)
    if args.output:
        Path(args.output).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
