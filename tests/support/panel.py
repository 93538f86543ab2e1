"""The benchmark model: the paper's flexible panel (Sec. VI.B, Table 7) as one chain.

Each subpanel is two DOF on one hinge point: a massless body bending about x,
then the subpanel itself twisting about y.  The hub is the Basilisk example's
(1000 kg, a 3 m x 3 m x 6 m box); the first hinge sits on the hub's +y face at
[0, 1.5, 2.85] from B, the next ones 3.6 m apart along the previous subpanel.
``n_dof`` must be even (2 per subpanel); Basilisk needs the last body massive,
which the subpanel is.

``panel_scenario_toml`` writes the same model as a scenario file (format of
``docs/scenario-format.md``), so ``kanechain run`` and the Basilisk
script read one file.
"""

from __future__ import annotations

import numpy as np

from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model

HUB_MASS = 1000.0
HUB_INERTIA = ((3750.0, 0.0, 0.0), (0.0, 3750.0, 0.0), (0.0, 0.0, 1500.0))  # m/12 (l^2+h^2, ...)
SUBPANEL_MASS = 20.0
SUBPANEL_INERTIA = ((21.75, 0.0, 0.0), (0.0, 15.15, 0.0), (0.0, 0.0, 36.6))
SUBPANEL_COM = (0.0, 1.8, 0.0)
HINGE_SPACING = (0.0, 3.6, 0.0)
FIRST_HINGE = (0.0, 1.5, 2.85)
BENDING_AXIS, BENDING = (1.0, 0.0, 0.0), dict(k=400.0, c=80.0)
TORSION_AXIS, TORSION = (0.0, 1.0, 0.0), dict(k=20.0, c=10.0)

# A tumbling hub and a deflected panel, so every term of the dynamics is
# exercised (Basilisk's cost does not depend on the state, kanechain's neither).
HUB_OMEGA = (0.02, -0.01, 0.03)
INITIAL_BENDING = 0.05   # rad, every bending hinge
INITIAL_TORSION = -0.02  # rad, every torsion hinge


def panel_model(n_dof: int) -> Model:
    if n_dof < 2 or n_dof % 2:
        raise ValueError(f"the panel has 2 DOF per subpanel, n_dof = {n_dof} is not even")
    bodies = []
    for p in range(n_dof // 2):
        bodies.append(Body(mass=0.0, I_Sc_S=np.zeros((3, 3)), r_ScS_S=np.zeros(3),
                           r_SP_P=FIRST_HINGE if p == 0 else HINGE_SPACING, s_hat_S=BENDING_AXIS,
                           hinge=Hinge(theta=INITIAL_BENDING, **BENDING), where=f"panel.body[{2 * p + 1}]"))
        bodies.append(Body(mass=SUBPANEL_MASS, I_Sc_S=SUBPANEL_INERTIA, r_ScS_S=SUBPANEL_COM,
                           r_SP_P=np.zeros(3), s_hat_S=TORSION_AXIS,
                           hinge=Hinge(theta=INITIAL_TORSION, **TORSION), where=f"panel.body[{2 * p + 2}]"))
    return Model(Hub(HUB_MASS, HUB_INERTIA), (Chain("panel", tuple(bodies)),))


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return "[" + ", ".join(_num(a) for a in v) + "]"


def _mat(m) -> str:
    return "[" + ", ".join(_vec(row) for row in np.asarray(m, float)) + "]"


def panel_scenario_toml(n_dof: int, duration: float, dt: float, output_dt: float | None = None) -> str:
    """The panel as a scenario file: no gravity, B starts at rest at N."""
    model = panel_model(n_dof)
    lines = [f'name = "flexible panel, {n_dof} DOF"', "",
             "[simulation]", f"duration = {_num(duration)}", f"dt = {_num(dt)}", 'integrator = "rk4"']
    if output_dt is not None:
        lines.append(f"output_dt = {_num(output_dt)}")
    hub = model.hub
    lines += ["", "[hub]", f"mass = {_num(hub.mass)}", f"I_Bc_B = {_mat(hub.I_Bc_B)}",
              f"r_BcB_B = {_vec(hub.r_BcB_B)}", f"omega_BN_B = {_vec(HUB_OMEGA)}"]
    for chain in model.chains:
        lines += ["", "[[effector]]", 'type = "spinning_bodies"', f'name = "{chain.name}"']
        for b in chain.bodies:
            lines += ["", "[[effector.body]]", f"mass = {_num(b.mass)}", f"I_Sc_S = {_mat(b.I_Sc_S)}",
                      f"r_ScS_S = {_vec(b.r_ScS_S)}", f"r_SP_P = {_vec(b.r_SP_P)}",
                      f"dcm_S0P = {_mat(b.dcm_S0P)}", f"s_hat_S = {_vec(b.s_hat_S)}",
                      f"theta = {_num(b.hinge.theta)}", f"theta_dot = {_num(b.hinge.theta_dot)}",
                      f"k = {_num(b.hinge.k)}", f"c = {_num(b.hinge.c)}"]
    return "\n".join(lines) + "\n"
