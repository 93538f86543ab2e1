"""Energy and angular momentum entry point against the NumPy reference."""

from __future__ import annotations

import numpy as np
import pytest

from kanechain.derivation import reference as ref
from kanechain.generated._kernels import Kernel
from .support.kernels import random_model, random_state, rel


@pytest.mark.parametrize("lengths", [[1], [3], [2, 5, 1], [16], [64]], ids=str)
def test_energy_momentum_matches_reference(lengths):
    rng = np.random.default_rng(400 + sum(lengths))
    model = random_model(rng, lengths, massless_every=3)
    s = random_state(rng, model.n_total)
    m_sc, c, cdot, T, H = Kernel(model).energy_momentum(s["omega"], s["theta"], s["theta_dot"])
    r = ref.energy_momentum(model, s["omega"], s["theta"], s["theta_dot"])
    tol = 1e-13 if max(lengths) <= 16 else 1e-12
    assert rel(m_sc, r.m_sc) < 1e-15
    assert rel(c, r.c_B) < tol
    assert rel(cdot, r.cdot_B) < tol
    assert rel(T, r.T_rot) < tol
    assert rel(H, r.H_rot_C_B) < tol
    assert T > 0.0


def test_energy_is_independent_of_the_solver_and_of_a_prior_dynamics_call():
    rng = np.random.default_rng(3)
    model = random_model(rng, [4, 2])
    s = random_state(rng, model.n_total)
    a = Kernel(model, solver="dense")
    a.accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
    ea = a.energy_momentum(s["omega"], s["theta"], s["theta_dot"])
    eb = Kernel(model).energy_momentum(s["omega"], s["theta"], s["theta_dot"])
    assert ea[3] == eb[3] and np.array_equal(ea[4], eb[4])
