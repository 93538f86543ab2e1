"""Hinge springs and dampers fitted to target modes (analysis/mode_fit, the
panel generator's --mode): the fitted panel's modes, recomputed from the
chain and from the written scenario file, equal the targets to 1e-6."""

from __future__ import annotations

import numpy as np
import pytest

from kanechain.analysis import mode_fit, modes as modal
from kanechain.analysis.second_order import structural_system
from kanechain.components import flexible_panel
from kanechain.derivation.model import Hub, Model, ModelError
from kanechain.scenario import loader

from .support import scenario_script

generator = scenario_script("panel_generator")
PANEL = {key: v for key, v in generator.PANEL.items() if key not in ("k_bending", "c_bending")}
FIXED = Hub(1.0, np.eye(3))  # a fixed root: the hub's properties do not enter


def bending_modes(chain):
    """(omega_n, zeta) of the chain's bending modes, cantilevered, from scratch."""
    s = structural_system(Model(FIXED, [chain]), "fixed")
    m = modal.solve(s)
    picked = mode_fit.family_modes(s, m, range(0, len(s.dofs), 2))
    return m.omega_n[picked], m.zeta[picked]


def reachable_targets(n, m, seed):
    """The first m bending modes of a panel with random per-subpanel bending
    springs and dampers: targets that some choice of hinges reproduces."""
    rng = np.random.default_rng(seed)
    groups = np.array_split(np.arange(n), m)
    k, c = np.zeros(n), np.zeros(n)
    for g in groups:
        k[g] = rng.uniform(150.0, 2000.0)
        c[g] = k[g] * rng.uniform(0.005, 0.2)
    w, z = bending_modes(flexible_panel("panel", n_subpanels=n, k_bending=list(k),
                                        c_bending=list(c), **PANEL))
    return list(zip(w[:m], z[:m]))


@pytest.mark.parametrize("n,m,seed", [(1, 1, 1), (5, 1, 2), (5, 2, 3), (5, 3, 4), (8, 3, 5), (16, 2, 6)])
def test_fitted_panel_has_the_target_modes(n, m, seed):
    targets = reachable_targets(n, m, seed)
    # start from the paper's springs, far from the targets' hinges
    chain, fit = mode_fit.fitted_flexible_panel("panel", n_subpanels=n, bending_modes=targets,
                                                k_bending=400.0, c_bending=80.0, **PANEL)
    w, z = bending_modes(chain)
    t = np.array(targets)
    np.testing.assert_allclose(w[:m], t[:, 0], rtol=1e-6)
    np.testing.assert_allclose(z[:m], t[:, 1], rtol=1e-6)
    assert fit.residual <= 1e-9
    assert len(fit.k) == m and np.all(fit.k > 0) and np.all(fit.c > 0)


# a uniform cantilever beam's first bending frequencies (1.875^2 : 4.694^2 : 7.855^2), all
# modes damped alike: what a finite-element model typically gives
BEAM = (1.0, 6.267, 17.547)


@pytest.mark.parametrize("n,m", [(5, 2), (16, 3)])
def test_equal_damping_ratios_of_a_beam_are_reached(n, m):
    targets = [(0.2 * r, 0.005) for r in BEAM[:m]]
    chain, fit = mode_fit.fitted_flexible_panel("panel", n_subpanels=n, bending_modes=targets,
                                                k_bending=400.0, c_bending=80.0, **PANEL)
    w, z = bending_modes(chain)
    np.testing.assert_allclose(w[:m], [t[0] for t in targets], rtol=1e-6)
    np.testing.assert_allclose(z[:m], [t[1] for t in targets], rtol=1e-6)


def test_generator_writes_the_fitted_scenario(tmp_path, capsys):
    targets = reachable_targets(5, 3, 7)
    out = tmp_path / "panel.toml"
    args = ["5", "-o", str(out)]
    for w, z in targets:
        args += ["--mode", repr(float(w / (2 * np.pi))), repr(float(z))]
    assert generator.main(args) == 0
    assert "largest relative residual" in capsys.readouterr().err
    scenario = loader.load(out)
    (chain,) = scenario.model.chains
    w, z = bending_modes(chain)
    t = np.array(targets)
    np.testing.assert_allclose(w[:3], t[:, 0], rtol=1e-6)
    np.testing.assert_allclose(z[:3], t[:, 1], rtol=1e-6)
    # the torsion hinges and everything else are the paper's
    assert all(b.hinge.k == 20.0 and b.hinge.c == 10.0 for b in chain.bodies[1::2])


@pytest.mark.parametrize("modes,says", [
    # equal damping ratios for the first three: needs a hinge damping only the first mode
    ([("0.0318", "0.005"), ("0.1993", "0.005"), ("0.558", "0.005")], "out of reach"),
    ([("0.2", "0.01"), ("0.1", "0.01")], "must increase"),
    ([("0.1", "1.5")], "damping ratio"),
    ([("0.1", "0.01")] * 4, "1 to 3"),
])
def test_generator_refuses_bad_targets(tmp_path, capsys, modes, says):
    out = tmp_path / "panel.toml"
    args = ["5", "-o", str(out)]
    for f, z in modes:
        args += ["--mode", f, z]
    assert generator.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
    assert not out.exists()


def test_more_targets_than_hinges_is_refused():
    with pytest.raises(ModelError, match="at least 3 hinges"):
        mode_fit.fitted_flexible_panel("panel", n_subpanels=2, bending_modes=[(0.2, 0.01), (1.0, 0.02),
                                                                              (3.0, 0.03)], **PANEL)


def test_per_subpanel_springs_are_the_scalar_ones_when_equal():
    a = flexible_panel("panel", n_subpanels=3, k_bending=300.0, c_bending=2.0, **PANEL)
    b = flexible_panel("panel", n_subpanels=3, k_bending=[300.0] * 3, c_bending=[2.0] * 3, **PANEL)
    assert all(x.hinge == y.hinge for x, y in zip(a.bodies, b.bodies))
    with pytest.raises(ModelError, match=r"panel.k_bending: expected one value per subpanel \(3\)"):
        flexible_panel("panel", n_subpanels=3, k_bending=[1.0, 2.0], **PANEL)
    with pytest.raises(ModelError, match=r"panel.c_bending\[2\]"):
        flexible_panel("panel", n_subpanels=3, c_bending=[1.0, -2.0, 1.0], **PANEL)
