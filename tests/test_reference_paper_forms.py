"""The NumPy reference's blocks (derivation/reference.py, which uses a few
recursions of its own) against the paper's printed forms evaluated literally
(derivation/paper_forms.py), on random general models with several chains."""

import numpy as np
import pytest

from kanechain.derivation import paper_forms as pf
from kanechain.derivation import reference as ref
from kanechain.derivation.samples import random_model, random_state


@pytest.mark.parametrize("lengths", [(1,), (3,), (2, 2), (5,)])
def test_reference_blocks_equal_printed_forms(lengths):
    rng = np.random.default_rng(sum(lengths) + 17 * len(lengths))
    for _ in range(4):
        model = random_model(rng, lengths)
        s = random_state(rng, model)
        r = ref.accelerations(model, s.omega_BN_B, s.theta, s.theta_dot, s.u, s.F_B, s.L_B)
        chains = pf.chains_at(model, s.theta, s.theta_dot)
        off = model.offsets
        for c, (ch, blk) in enumerate(zip(chains, r.blocks)):
            u = s.u[off[c]:off[c + 1]]
            for name, printed in (("M_theta", pf.effector_mass_matrix(ch)), ("A_star", pf.effector_A_star(ch)),
                                  ("B_star", pf.effector_B_star(ch)),
                                  ("C_star", pf.effector_C_star(ch, s.omega_BN_B, u))):
                scale = np.max(np.abs(printed))
                assert np.max(np.abs(blk[name] - printed)) < 1e-13 * scale, name
        us = [s.u[off[c]:off[c + 1]] for c in range(len(lengths))]
        rd, wd, th = pf.bsm_accelerations(pf.hub_of(model), chains, s.omega_BN_B, s.F_B, s.L_B, us)
        x_ref = np.concatenate([r.rddot_BN_B, r.omegadot_BN_B, r.theta_ddot])
        x_pf = np.concatenate([rd, wd, *th])
        assert np.max(np.abs(x_ref - x_pf)) < 1e-12 * np.max(np.abs(x_ref))


def test_reference_kinematics_equal_printed_eq26_eq30():
    rng = np.random.default_rng(8)
    model = random_model(rng, (4,))
    s = random_state(rng, model)
    kin = ref.chain_kinematics(model.chains[0], s.theta, s.theta_dot, s.omega_BN_B)
    ch = pf.chains_at(model, s.theta, s.theta_dot)[0]
    z3, zn = np.zeros(3), np.zeros(4)
    for i in range(4):
        assert np.allclose(kin.acc_bias[i], pf.acceleration_Sc(ch, i, s.omega_BN_B, z3, z3, zn), atol=1e-14, rtol=0)
        assert np.allclose(kin.alpha_bias[i], pf.angular_acceleration_S(ch, i, s.omega_BN_B, z3, zn),
                           atol=1e-14, rtol=0)
        assert np.allclose(kin.rprime_Sc[i], pf.rprime_Sc(ch, i), atol=1e-14, rtol=0)
