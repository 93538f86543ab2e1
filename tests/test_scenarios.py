"""The paper's two scenarios (Sec. VI): the behaviour issue 5 asks of them,
the panel generator, and their conservative variants (Fig. B1).

The runs go through ``kanechain.simulation.integrate.run`` exactly as ``make
scenarios`` does (``scenarios/paper.py``).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from kanechain.analysis.verify import drift
from kanechain.scenario import loader
from kanechain.scenario.controller import mrp_subtract

from .support import SCENARIOS as SCEN
from .support import scenario_script

paper = scenario_script("paper")
generator = scenario_script("panel_generator")


def rotation_angle(sigma_a, sigma_b) -> float:
    """Angle of the rotation between two attitudes given as MRPs."""
    return 4.0 * math.atan(float(np.linalg.norm(mrp_subtract(sigma_a, sigma_b))))


def relative_drift(traj, quantity: str) -> float:
    """max_t |x(t) - x(0)| / |x(0)|, the verify command's drift (never the
    absolute fallback: these quantities start far from zero)."""
    d = drift(traj, quantity)
    assert d.relative, quantity
    return d.max


# ---------------------------------------------------------------------------
# Robotic arm (Sec. VI.A)
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def arm():
    scenario = paper.load_arm()
    traj, _ = paper.run(scenario)
    return scenario, traj


@pytest.fixture(scope="module")
def arm_fine(arm):
    traj, _ = paper.run(paper.with_step(arm[0], 0.01))
    return traj


def test_arm_scenario_is_the_papers_run(arm):
    scenario, traj = arm
    assert scenario.simulation.duration == 300.0 and scenario.simulation.dt == 0.2
    assert scenario.simulation.output_dt == 1.0
    assert traj.steps == 1500 and traj.t.shape == (301,)
    # Table 4: C on an 8000 km, e = 0.1 orbit, at periapsis
    mu = scenario.gravity.mu
    r, v = np.linalg.norm(traj.r_CN_N[0]), np.linalg.norm(traj.v_CN_N[0])
    assert r == pytest.approx(8000e3 * 0.9, rel=1e-14)
    assert 0.5 * v * v - mu / r == pytest.approx(-mu / (2 * 8000e3), rel=1e-12)


def test_arm_joints_end_on_their_targets(arm):
    """Table 6, within 0.01 deg; the spring-damper has had 150 s to settle
    after the slowest profile ends (about 144 s), with time constant
    2 I / c of about 3 s, so the error is in fact at round-off."""
    scenario, traj = arm
    targets = np.array([scenario.profiles[n].theta_final for n in scenario.model.dof_names])
    assert np.allclose(np.degrees(targets), [-30.0, 45.0, 90.0, -20.0], atol=1e-12)
    err = np.degrees(np.abs(traj.theta[-1] - targets))
    assert np.all(err < 0.01), err
    assert np.all(np.degrees(np.abs(traj.theta_dot[-1])) < 1e-6)


def test_arm_hub_is_at_rest_at_the_end(arm):
    _, traj = arm
    assert np.linalg.norm(traj.omega_BN_B[-1]) < 1e-6
    # it did move: the reaction to the arm is of order mrad/s (Fig. 10)
    assert np.max(np.abs(traj.omega_BN_B)) > 1e-3


def test_arm_motion_is_internal_angular_momentum_stays_zero(arm):
    """The profiled spring-dampers are internal torques: the rotational
    angular momentum about C, zero at the start, stays below 1e-5 N m s at
    dt = 0.2 s (references evaluated at every RK4 stage)."""
    _, traj = arm
    assert np.all(traj.H_rot_N[0] == 0.0)
    assert np.max(np.linalg.norm(traj.H_rot_N, axis=1)) < 1e-5


def test_arm_momentum_error_is_rk4_truncation(arm, arm_fine):
    """The residual momentum is RK4's truncation error: 20 times smaller a
    step makes it 20^4 = 160000 times smaller (within a factor 2)."""
    coarse = np.max(np.linalg.norm(arm[1].H_rot_N, axis=1))
    fine = np.max(np.linalg.norm(arm_fine.H_rot_N, axis=1))
    assert 20**4 / 2 < coarse / fine < 20**4 * 2, (coarse, fine)


def test_arm_step_sizes_agree_on_the_final_attitude(arm, arm_fine):
    """dt = 0.2 s and dt = 0.01 s: final hub attitudes within 1e-6 rad."""
    _, traj = arm
    assert np.array_equal(traj.t, arm_fine.t)
    assert rotation_angle(traj.sigma_BN[-1], arm_fine.sigma_BN[-1]) < 1e-6
    # and the arm actually turned the hub (the paper's Fig. 10a: about 0.05 in sigma_3)
    assert rotation_angle(traj.sigma_BN[-1], np.zeros(3)) > 0.1


def test_arm_orbit_is_untouched(arm):
    _, traj = arm
    assert relative_drift(traj, "E_orb") < 1e-8
    assert relative_drift(traj, "H_orb_N") < 1e-8


# ---------------------------------------------------------------------------
# Flexible panel (Sec. VI.B)
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def panel():
    scenario = paper.load_panel()
    traj, _ = paper.run(scenario)
    return scenario, traj


def test_panel_scenario_is_the_papers_run(panel):
    scenario, traj = panel
    assert scenario.simulation.duration == 600.0 and scenario.simulation.dt == 0.1
    assert traj.steps == 6000 and traj.t.shape == (601,)
    K, P = scenario.controller.gains(scenario.model)
    assert P == pytest.approx(731.52, rel=1e-12) and K == pytest.approx(36.124444444444, rel=1e-12)
    assert np.allclose(traj.sigma_BR[0], mrp_subtract(np.zeros(3), [0.3, 0.4, 0.5]), atol=1e-15)


def test_panel_attitude_error_decays(panel):
    _, traj = panel
    err = np.linalg.norm(traj.sigma_BR, axis=1)
    assert err[0] == pytest.approx(math.sqrt(0.5), rel=1e-12)
    assert err[-1] < 1e-3
    # decays throughout: each minute's largest error is below the previous one's
    per_minute = [err[(traj.t >= 60 * k) & (traj.t < 60 * (k + 1))].max() for k in range(10)]
    assert all(b < a for a, b in zip(per_minute, per_minute[1:])), per_minute
    assert np.linalg.norm(traj.omega_BN_B[-1]) < 1e-4


def test_panel_hinge_angles_are_excited_then_decay(panel):
    _, traj = panel
    peak = np.max(np.abs(traj.theta), axis=0)
    assert np.all(np.degrees(peak) > 0.05), np.degrees(peak)   # the slew excites every DOF
    last = np.max(np.abs(traj.theta[traj.t >= 540.0]), axis=0)
    assert np.all(last < 1e-3 * peak), last / peak


def test_panel_orbit_is_untouched(panel):
    _, traj = panel
    assert relative_drift(traj, "E_orb") < 1e-8
    assert relative_drift(traj, "H_orb_N") < 1e-8


def test_panel_with_other_subpanel_counts_behaves_alike():
    """The generator's panel in 3 and 8 subpanels: the same slew, the same
    decay (the lumping only refines the flexible model)."""
    for n in (3, 8):
        scenario = paper.load_panel(n)
        assert scenario.model.n_total == 2 * n
        traj, _ = paper.run(scenario)
        assert np.linalg.norm(traj.sigma_BR[-1]) < 1e-3
        assert relative_drift(traj, "E_orb") < 1e-8 and relative_drift(traj, "H_orb_N") < 1e-8


# ---------------------------------------------------------------------------
# Conservative variants (the figures like Fig. B1)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["arm", "panel"])
def test_conservative_variants_conserve_all_four(which):
    """No damping, references or controller, everything moving: E_orb,
    H_orb_N, E_rot and H_rot_N constant to 1e-12 over 100 s at the figure's
    step (RK4 truncation then sits below round-off accumulation)."""
    if which == "arm":
        s = paper.conservative_variant(paper.load_arm(), [1e-3, -2e-3, 1.5e-3], 0.02,
                                       paper.CONSERVATIVE_DT["arm"])
    else:
        s = paper.conservative_variant(paper.load_panel(), [2e-3, -1e-3, 1.5e-3], 0.01,
                                       paper.CONSERVATIVE_DT["panel"])
    assert s.nonconservative() == []
    traj, _ = paper.run(s)
    for key in ("E_orb", "H_orb_N", "E_rot", "H_rot_N"):
        assert relative_drift(traj, key) < 1e-12, key


# ---------------------------------------------------------------------------
# Panel generator
# ---------------------------------------------------------------------------


def test_flexible_panel_file_is_the_generators_output():
    assert (SCEN / "flexible_panel.toml").read_text() == generator.scenario_text(5)


@pytest.mark.parametrize("n", [1, 5, 16])
def test_generator_expanded_form_is_the_same_scenario(n):
    compact = loader.from_dict(tomllib.loads(generator.scenario_text(n)))
    expanded = loader.from_dict(tomllib.loads(generator.scenario_text(n, expand=True)))
    assert compact.model.dof_names == expanded.model.dof_names
    for a, b in zip(compact.bodies(), expanded.bodies()):
        for f in dataclasses.fields(a):
            if f.name != "where":
                assert np.array_equal(getattr(a, f.name), getattr(b, f.name)), (n, f.name)
    ca, cb = compact.controller, expanded.controller
    assert np.array_equal(ca.sigma_RN, cb.sigma_RN)
    assert (ca.T, ca.xi, ca.K, ca.P, ca.period) == (cb.T, cb.xi, cb.K, cb.P, cb.period)
    assert compact.simulation == expanded.simulation


def test_generator_command_line(tmp_path):
    out = tmp_path / "panel7.toml"
    assert generator.main(["7", "-o", str(out)]) == 0
    s = loader.load(out)
    assert s.model.n_total == 14
    assert s.bodies()[1].mass == pytest.approx(100.0 / 7, rel=1e-15)
    with pytest.raises(SystemExit):
        generator.main(["0"])
