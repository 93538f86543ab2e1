"""Physics checks of the compiled kernel that do not use the reference.

At any state, the accelerations must satisfy the power and angular-momentum
balances of the whole system:

    d/dt (T_rot + 1/2 m_sc |v_C|^2) = F_B . v_B + L_B . omega + u . theta_dot
    d/dt H_C (inertial)             = L_B - c x F_B          (torque about C)

The time derivatives are central differences along the state derivative the
kernel returns (h = 1e-5), with the hub velocity v_B (B components) obeying
v_B' = rddot_B - omega x v_B.  Truncation and rounding of the differences
leave 1e-10 to 1e-8 relative here; the tolerance 1e-7 still fails a 1e-5
relative error in theta_ddot by two orders of magnitude.
"""

from __future__ import annotations

import numpy as np
import pytest

from kanechain.generated._kernels import Kernel
from .support.kernels import SOLVERS, random_model, random_state

H = 1e-5


def energy_and_momentum(k, v_B, w, th, thd):
    m_sc, c, cdot, T_rot, H_C = k.energy_momentum(w, th, thd)
    v_C = v_B + cdot
    return T_rot + 0.5 * m_sc * v_C @ v_C, H_C, c


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("lengths", [[1], [4], [3, 2, 5]], ids=str)
def test_power_and_angular_momentum_balance(lengths, solver):
    rng = np.random.default_rng(600 + sum(lengths))
    model = random_model(rng, lengths, massless_every=3)
    s = random_state(rng, model.n_total)
    v_B = rng.normal(size=3)
    k = Kernel(model, solver=solver)
    w, th, thd = s["omega"], s["theta"], s["theta_dot"]
    rd, wd, thdd = (a.copy() for a in k.accelerations(w, th, thd, s["u"], s["F_B"], s["L_B"]))
    vd = rd - np.cross(w, v_B)

    def at(t):
        return energy_and_momentum(k, v_B + t * vd, w + t * wd, th + t * thd, thd + t * thdd)

    (Tp, Hp, _), (Tm, Hm, _) = at(H), at(-H)
    T0, H0, c = energy_and_momentum(k, v_B, w, th, thd)
    power = s["F_B"] @ v_B + s["L_B"] @ w + s["u"] @ thd
    dT = (Tp - Tm) / (2 * H)
    scale_T = max(abs(power), abs(dT), 1e-3 * T0)
    assert abs(dT - power) <= 1e-7 * scale_T, (dT, power)
    dH = (Hp - Hm) / (2 * H) + np.cross(w, H0)
    torque = s["L_B"] - np.cross(c, s["F_B"])
    assert np.max(np.abs(dH - torque)) <= 1e-7 * max(np.max(np.abs(torque)), np.max(np.abs(dH)))
