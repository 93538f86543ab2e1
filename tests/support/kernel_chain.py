"""The system whose state derivative the kernel benchmark times: the
paper's hub (Table 3) carrying one chain of N flexible-panel subpanels
(Table 7, constants shared with tests/support/panel.py).

Each of the N bodies is one subpanel (20 kg, inertia diag(21.75, 15.15,
36.6) kg m^2 about its CoM, CoM [0, 1.8, 0] m from its hinge, next hinge
[0, 3.6, 0] m further out; the first hinge on the hub's face as in
tests/support/panel.py), and the hinge axes alternate bending (x) and torsion
(y).  So N counts degrees of freedom and bodies alike, N = 1 is one hinged
subpanel, and every body carries mass.  The Basilisk comparison
(tests/support/panel.py) instead gives each subpanel both axes on one hinge
through a massless intermediate body, which needs N even; at equal N both
algorithms do the same work per body either way.  The axes are exact
coordinate axes, so Pinocchio gets its specialized RX/RY joints while the
kanechain kernel is the general one.

The state is random, seeded per N: angles within +-1 rad, rates of a
slewing spacecraft, hinge torques, an external force and torque at B.
"""

from __future__ import annotations

import numpy as np

from kanechain.derivation.model import Body, Chain, Hub, Model

from .panel import (FIRST_HINGE, HINGE_SPACING, HUB_INERTIA, HUB_MASS, SUBPANEL_COM,
                    SUBPANEL_INERTIA, SUBPANEL_MASS)

SIZES = (1, 2, 4, 8, 16, 32, 64)
BENDING = (1.0, 0.0, 0.0)
TORSION = (0.0, 1.0, 0.0)


def chain_model(n: int) -> Model:
    bodies = [Body(mass=SUBPANEL_MASS, I_Sc_S=SUBPANEL_INERTIA, r_ScS_S=SUBPANEL_COM,
                   r_SP_P=FIRST_HINGE if i == 0 else HINGE_SPACING,
                   s_hat_S=BENDING if i % 2 == 0 else TORSION, where=f"panel.body[{i + 1}]")
              for i in range(n)]
    return Model(Hub(HUB_MASS, HUB_INERTIA), [Chain("panel", bodies)])


def chain_state(n: int, seed: int = 0) -> dict:
    """Keyword arguments of reference.accelerations for one random state."""
    rng = np.random.default_rng(1000 * seed + n)
    return dict(
        omega_BN_B=rng.normal(scale=0.05, size=3),
        theta=rng.uniform(-1.0, 1.0, n),
        theta_dot=rng.normal(scale=0.1, size=n),
        u=rng.normal(scale=10.0, size=n),
        F_B=rng.normal(scale=10.0, size=3),
        L_B=rng.normal(scale=10.0, size=3),
    )
