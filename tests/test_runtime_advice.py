"""The coarse-step warning: the linearized fastest mode against closed forms,
and silence on the paper's scenarios at their published steps."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from kanechain.analysis.advice import fastest_rate, step_warning, system_matrices
from kanechain.cli import main
from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model
from kanechain.derivation.reference import energy_momentum
from kanechain.scenario.loader import load
from kanechain.scenario import HubState, Scenario, Simulation
from .support.scenarios import random_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_mass_matrix_gives_the_kinetic_energy():
    sc = random_scenario(31, (2, 3), gravity=False)
    M, _, _ = system_matrices(sc)
    w = sc.hub_state.omega_BN_B
    th = np.array([b.hinge.theta for b in sc.bodies()])
    thd = np.array([b.hinge.theta_dot for b in sc.bodies()])
    v = np.array([0.3, -0.1, 0.2])
    em = energy_momentum(sc.model, w, th, thd)
    T = em.T_rot + 0.5 * em.m_sc * np.sum((v + em.cdot_B) ** 2)
    u = np.r_[v, w, thd]
    assert 0.5 * u @ M @ u == pytest.approx(T, rel=1e-13)


@pytest.mark.parametrize("c", [0.0, 3.0])
def test_hinged_panel_on_a_heavy_hub(c):
    """sqrt(k / I_hinge) undamped; the roots of I s^2 + c s + k with damping."""
    I_c, m, r = 2.0, 5.0, 1.2
    I_hinge = I_c + m * r * r
    k = 400.0
    panel = Body(mass=m, I_Sc_S=np.diag([I_c, 1.0, 1.5]), r_ScS_S=[0.0, r, 0.0], r_SP_P=[0.0, 1.0, 0.0],
                 s_hat_S=[1.0, 0.0, 0.0], hinge=Hinge(k=k, c=c), where="p.body[1]")
    hub = Hub(1e10, np.diag([1e12, 1e12, 1e12]))
    sc = Scenario(model=Model(hub, [Chain("p", [panel])]), simulation=Simulation(duration=1.0, dt=0.01))
    expected = max(abs(np.roots([I_hinge, c, k])))
    assert fastest_rate(sc) == pytest.approx(expected, rel=1e-8)


def test_paper_scenarios_are_fine_at_their_steps():
    for name in ("robotic_arm", "flexible_panel"):
        assert step_warning(load(ROOT / "scenarios" / f"{name}.toml")) is None


def test_coarse_step_warns_on_the_command_line(tmp_path, capsys):
    sc = load(ROOT / "scenarios" / "robotic_arm.toml")
    lam = fastest_rate(sc)
    coarse = replace(sc, simulation=Simulation(duration=10.0, dt=2.0 / lam))
    assert "coarse" in step_warning(coarse) and "unstable" not in step_warning(coarse)
    assert "unstable" in step_warning(replace(sc, simulation=Simulation(duration=10.0, dt=3.0 / lam)))
    text = (ROOT / "scenarios" / "robotic_arm.toml").read_text().replace("dt = 0.2 ", "dt = 0.5 ")
    assert "dt = 0.5 " in text
    p = tmp_path / "arm.toml"
    p.write_text(text)
    assert main(["run", str(p), "-o", str(tmp_path / "o.npz"), "-q"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("kanechain: warning: dt = 0.5 s is coarse") and "dt <= " in err


def test_spin_rates_count():
    sc = random_scenario(32, (1,), gravity=False, spring=False)
    fast = replace(sc, hub_state=HubState(omega_BN_B=[0.0, 0.0, 300.0]))
    assert fastest_rate(fast) == pytest.approx(300.0)
    assert step_warning(replace(fast, simulation=Simulation(duration=1.0, dt=0.01))) is not None
