"""Scenario files: the spec's example as written, the Python API equal to the
file layer, and bad input: one test per check, each asserting the one-line
message names the file, the table and the key, `kanechain run` exits with
status 2 and no file (not even a temporary one) is left behind."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model, ModelError
from kanechain.simulation.integrate import run
from kanechain.scenario.loader import load
from kanechain.scenario import CenterOfMass, Gravity, HubState, Scenario, Simulation

from .support.cli import run_refused

# The example of docs/scenario-format.md, read from it (comments included).
SPEC_EXAMPLE = re.search(r"## Example\n\n```toml\n(.*?)```", (Path(__file__).resolve().parents[1]
                         / "docs" / "scenario-format.md").read_text(encoding="utf-8"), re.S).group(1)

BASE = '''name = "loader test"

[simulation]
duration = 0.5
dt = 0.01
output_dt = 0.05

[gravity]
mu = 3.986004415e14

[hub]
mass = 500.0
I_Bc_B = [[300.0, 5.0, 0.0], [5.0, 250.0, 1.0], [0.0, 1.0, 200.0]]
r_BcB_B = [0.1, 0.0, -0.05]
sigma_BN = [0.1, 0.2, 0.3]
omega_BN_B = [0.01, -0.02, 0.03]
r_CN_N = [7000e3, 0.0, 0.0]
v_CN_N = [0.0, 7.5e3, 0.0]

[[effector]]
type = "spinning_bodies"
name = "arm"

[[effector.body]]
mass = 10.0
I_Sc_S = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.5]]
r_ScS_S = [0.2, 0.5, 0.1]
r_SP_P = [0.0, 1.0, 0.5]
s_hat_S = [1.0, 0.0, 0.0]
theta = 0.1
k = 5.0

[[effector.body]]
mass = 5.0
I_Sc_S = [[0.5, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.0, 0.3]]
r_ScS_S = [0.0, 0.3, 0.0]
r_SP_P = [0.0, 1.0, 0.0]
dcm_S0P = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
s_hat_S = [0.0, 0.0, 1.0]

[[effector]]
type = "spinning_bodies"
name = "wheel"

[[effector.body]]
mass = 2.0
I_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.15]]
r_ScS_S = [0.0, 0.0, 0.0]
r_SP_P = [0.5, 0.0, 0.0]
s_hat_S = [0.0, 1.0, 0.0]
theta_dot = 10.0
'''

PROFILE = '''
[effector.body.profile]
type = "smoothed_bang_bang"
theta_final = 1.0
a = 0.1
T_s = 1.0
'''
AFTER_BODY1 = "k = 5.0\n"
AFTER_HUB = "v_CN_N = [0.0, 7.5e3, 0.0]\n"
CONTROLLER = "\n[hub.controller]\nT = 5.0\nxi = 0.9\n"


def edit(text: str, *changes) -> str:
    for old, new in changes:
        assert text.count(old) == 1, f"anchor {old!r} is not unique in the base file"
        text = text.replace(old, new)
    return text


# (id, edits, where, message fragment): one per check of docs/scenario-format.md
BAD = [
    ("zero-length axis", [("s_hat_S = [0.0, 0.0, 1.0]", "s_hat_S = [0.0, 0.0, 0.0]")],
     "arm.body[2].s_hat_S", "axis has zero length"),
    ("axis not unit", [("s_hat_S = [0.0, 0.0, 1.0]", "s_hat_S = [0.0, 0.0, 1.1]")],
     "arm.body[2].s_hat_S", "not a unit vector"),
    ("negative body mass", [("mass = 10.0", "mass = -10.0")], "arm.body[1].mass", "must be >= 0"),
    ("hub mass zero", [("mass = 500.0", "mass = 0.0")], "hub.mass", "must be > 0"),
    ("non-finite", [("mass = 10.0", "mass = nan")], "arm.body[1].mass", "finite"),
    ("DCM not orthonormal", [("[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]", "[-1.0, 0.1, 0.0], [0.0, 0.0, 1.0]]")],
     "arm.body[2].dcm_S0P", "not orthonormal"),
    ("DCM left-handed", [("[[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]", "[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]")],
     "arm.body[2].dcm_S0P", "left-handed"),
    ("hub inertia not symmetric", [("[[300.0, 5.0, 0.0]", "[[300.0, 6.0, 0.0]")], "hub.I_Bc_B", "not symmetric"),
    ("hub inertia not positive definite", [("[0.0, 1.0, 200.0]]", "[0.0, 1.0, -200.0]]")],
     "hub.I_Bc_B", "not positive definite"),
    ("body inertia breaks triangle", [("[[0.5, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.0, 0.3]]",
                                       "[[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.5]]")],
     "arm.body[2].I_Sc_S", "triangle inequality"),
    ("body inertia not semidefinite", [("[0.0, 0.0, 0.15]]", "[0.0, 0.0, -0.15]]")],
     "wheel.body[1].I_Sc_S", "not positive semidefinite"),
    ("negative k", [("k = 5.0", "k = -5.0")], "arm.body[1].k", "must be >= 0"),
    ("negative c", [(AFTER_BODY1, AFTER_BODY1 + "c = -1.0\n")], "arm.body[1].c", "must be >= 0"),
    ("unknown key in body", [(AFTER_BODY1, AFTER_BODY1 + 'colour = "red"\n')], "arm.body[1].colour", "unknown key"),
    ("unknown top-level key", [('name = "loader test"', 'name = "loader test"\nfoo = 1')], "foo", "unknown key"),
    ("unknown key in hub", [("mass = 500.0", "mass = 500.0\nmasss = 1.0")], "hub.masss", "unknown key"),
    ("unknown key in simulation", [("output_dt = 0.05", "output_dt = 0.05\nstep = 0.1")],
     "simulation.step", "unknown key"),
    ("unknown table", [(AFTER_HUB, AFTER_HUB + "\n[hub.autopilot]\ngain = 1.0\n")], "hub.autopilot", "unknown key"),
    ("string for a number", [("duration = 0.5", 'duration = "0.5"')], "simulation.duration", "expected a number"),
    ("bool for a number", [("theta = 0.1", "theta = true")], "arm.body[1].theta", "expected a number"),
    ("vector of two", [("r_BcB_B = [0.1, 0.0, -0.05]", "r_BcB_B = [0.1, 0.0]")],
     "hub.r_BcB_B", "expected an array of 3 numbers"),
    ("vector of strings", [("omega_BN_B = [0.01, -0.02, 0.03]", 'omega_BN_B = ["a", "b", "c"]')],
     "hub.omega_BN_B", "expected an array of 3 numbers, got an array of 3 whose element [1] is str 'a'"),
    ("bool inside a vector", [("r_BcB_B = [0.1, 0.0, -0.05]", "r_BcB_B = [0.1, 0.0, true]")],
     "hub.r_BcB_B", "got an array of 3 whose element [3] is bool True"),
    ("matrix 2x3", [("I_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.15]]",
                     "I_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]")], "wheel.body[1].I_Sc_S", "3x3"),
    ("locked not a bool", [(AFTER_BODY1, AFTER_BODY1 + "locked = 1\n")], "arm.body[1].locked", "true or false"),
    ("name not a string", [('name = "wheel"', "name = 3")], "effector[2].name", "expected a string"),
    ("effector name empty", [('name = "wheel"', 'name = ""')], "effector[2].name", "non-empty"),
    ("output_dt not a multiple of dt", [("output_dt = 0.05", "output_dt = 0.055")],
     "simulation.output_dt", "not a multiple of dt"),
    ("dt not positive", [("dt = 0.01", "dt = -0.01")], "simulation.dt", "must be > 0"),
    ("duration not positive", [("duration = 0.5", "duration = 0.0")], "simulation.duration", "must be > 0"),
    ("unknown integrator", [("output_dt = 0.05", 'output_dt = 0.05\nintegrator = "euler"')],
     "simulation.integrator", "unknown integrator"),
    ("rtol with rk4", [("output_dt = 0.05", "output_dt = 0.05\nrtol = 1e-9")], "simulation.rtol", "dopri5"),
    ("two translational states", [(AFTER_HUB, AFTER_HUB + "r_BN_N = [7000e3, 0.0, 0.0]\nv_BN_N = [0.0, 7.5e3, 0.0]\n")],
     "hub.r_CN_N", "give one translational initial state"),
    ("orbit and r_CN_N", [(AFTER_HUB, AFTER_HUB + "\n[hub.orbit]\na = 8000e3\n")],
     "hub.orbit", "give one translational initial state"),
    ("position without velocity", [(AFTER_HUB, "")], "hub.v_CN_N", "needs its partner"),
    ("orbit without gravity", [("[gravity]\nmu = 3.986004415e14\n", ""),
                               ("r_CN_N = [7000e3, 0.0, 0.0]\n" + AFTER_HUB, "\n[hub.orbit]\na = 8000e3\n")],
     "hub.orbit", "need a [gravity]"),
    ("gravity without a position", [("r_CN_N = [7000e3, 0.0, 0.0]\n" + AFTER_HUB, "")],
     "hub", "needs an initial position"),
    ("gravity mu not positive", [("mu = 3.986004415e14", "mu = -1.0")], "gravity.mu", "must be > 0"),
    ("unknown key in gravity", [("mu = 3.986004415e14", "mu = 3.986004415e14\nJ2 = 1e-3")], "gravity.J2", "unknown key"),
    ("orbit eccentricity negative", [("r_CN_N = [7000e3, 0.0, 0.0]\n" + AFTER_HUB, "\n[hub.orbit]\na = 8000e3\ne = -0.1\n")],
     "hub.orbit.e", "eccentricity must be >= 0"),
    ("orbit a does not fit e", [("r_CN_N = [7000e3, 0.0, 0.0]\n" + AFTER_HUB, "\n[hub.orbit]\na = 8000e3\ne = 1.5\n")],
     "hub.orbit.a", "does not fit"),
    ("orbit unknown key", [("r_CN_N = [7000e3, 0.0, 0.0]\n" + AFTER_HUB, "\n[hub.orbit]\na = 8000e3\nomega = 1.0\n")],
     "hub.orbit.omega", "unknown key"),
    ("duplicate effector names", [('name = "wheel"', 'name = "arm"')], "arm.name", "unique"),
    ("singular chain: massless last body", [("mass = 2.0\nI_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.15]]",
                                             "mass = 0.0\nI_Sc_S = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]")],
     "wheel.body[1]", "singular"),
    ("singular chain: axis through the mass, no inertia about it",
     [("mass = 2.0\nI_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.15]]",
       "mass = 2.0\nI_Sc_S = [[0.1, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.1]]")],
     "wheel.body[1]", "singular"),
    ("unknown effector type", [('type = "spinning_bodies"\nname = "wheel"', 'type = "gyro"\nname = "wheel"')],
     "wheel.type", "unknown effector type"),
    ("missing effector type", [('type = "spinning_bodies"\nname = "wheel"', 'name = "wheel"')],
     "wheel.type", "missing required key"),
    ("missing effector name", [('type = "spinning_bodies"\nname = "wheel"', 'type = "spinning_bodies"')],
     "effector[2].name", "missing required key"),
    ("effector without bodies", [(BASE[BASE.index('[[effector.body]]\nmass = 2.0'):], "")],
     "wheel.body", "at least one"),
    ("missing body key", [("r_SP_P = [0.5, 0.0, 0.0]\n", "")], "wheel.body[1].r_SP_P", "missing required key"),
    ("missing hub key", [("mass = 500.0\n", "")], "hub.mass", "missing required key"),
    ("missing [simulation]", [("[simulation]\nduration = 0.5\ndt = 0.01\noutput_dt = 0.05\n", "")],
     "simulation", "missing required table"),
    ("TOML syntax", [("mass = 500.0", "mass = = 500.0")], "(syntax)", "not valid TOML"),
    ("profile: smoothing time not positive", [(AFTER_BODY1, AFTER_BODY1 + PROFILE.replace("T_s = 1.0", "T_s = -1.0"))],
     "arm.body[1].profile.T_s", "must be > 0"),
    ("profile: unknown type", [(AFTER_BODY1, AFTER_BODY1 + PROFILE.replace('"smoothed_bang_bang"', '"sine"'))],
     "arm.body[1].profile.type", "unknown profile type"),
    ("profile: missing key", [(AFTER_BODY1, AFTER_BODY1 + PROFILE.replace("a = 0.1\n", ""))],
     "arm.body[1].profile.a", "missing required key"),
    ("profile: unknown key", [(AFTER_BODY1, AFTER_BODY1 + PROFILE + "T = 3.0\n")],
     "arm.body[1].profile.T", "unknown key"),
    ("profile: travel too short", [(AFTER_BODY1, AFTER_BODY1 + PROFILE.replace("theta_final = 1.0", "theta_final = 0.2"))],
     "arm.body[1].profile.theta_final", "shorter than the smoothing"),
    ("profile and theta_ref", [(AFTER_BODY1, AFTER_BODY1 + "theta_ref = 0.2\n" + PROFILE)],
     "arm.body[1].theta_ref", "not both"),
    ("profile on a locked hinge", [(AFTER_BODY1, AFTER_BODY1 + "locked = true\n" + PROFILE)],
     "arm.body[1].profile", "locked hinge takes no reference profile"),
    ("locked hinge with a rate", [("theta_dot = 10.0", "theta_dot = 10.0\nlocked = true")],
     "wheel.body[1].theta_dot", "locked hinge starts"),
    ("controller: both gain sets", [(AFTER_HUB, AFTER_HUB + CONTROLLER + "K = 1.0\nP = 2.0\n")],
     "hub.controller.T", "not both"),
    ("controller: xi missing", [(AFTER_HUB, AFTER_HUB + CONTROLLER.replace("xi = 0.9\n", ""))],
     "hub.controller.xi", "missing"),
    ("controller: period not a multiple of dt", [(AFTER_HUB, AFTER_HUB + CONTROLLER + "period = 0.015\n")],
     "hub.controller.period", "not a multiple of dt"),
    ("controller: unknown type", [(AFTER_HUB, AFTER_HUB + CONTROLLER + 'type = "lqr"\n')],
     "hub.controller.type", "unknown controller type"),
    ("controller: unknown key", [(AFTER_HUB, AFTER_HUB + CONTROLLER + "sigma_BR = [0.0, 0.0, 0.0]\n")],
     "hub.controller.sigma_BR", "unknown key"),
]


def test_base_and_spec_example_load(tmp_path):
    sc = load(write(tmp_path, "base.toml", BASE))
    assert sc.model.dof_names == ("arm.body[1]", "arm.body[2]", "wheel.body[1]")
    assert isinstance(sc.hub_state.translation, CenterOfMass)
    spec = load(write(tmp_path, "spec.toml", SPEC_EXAMPLE))
    b = spec.model.chains[0].bodies[0]
    assert (b.mass, b.hinge.k, b.hinge.c) == (50.0, 500.0, 100.0)
    assert spec.simulation.output_times()[-1] == 300.0 and len(spec.simulation.output_times()) == 301


def write(folder: Path, name: str, text: str) -> Path:
    p = folder / name
    p.write_text(text)
    return p


def test_bad_input_cases_are_one_per_check():
    assert len({c[0] for c in BAD}) == len(BAD)


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_input_names_file_table_and_key(case, tmp_path):
    _, edits, where, fragment = case
    src = write(tmp_path, "bad.toml", edit(BASE, *edits))
    with pytest.raises(ModelError) as info:
        load(src)
    assert info.value.where == where
    assert info.value.source == "bad.toml"
    text = str(info.value)
    assert text.startswith(f"bad.toml: {where}: ") and fragment in text and "\n" not in text
    assert run_refused(src) == [f"kanechain: {text}"]


def test_exit_status_2_from_the_command(tmp_path):
    src = write(tmp_path, "arm.toml", edit(BASE, ("s_hat_S = [0.0, 0.0, 1.0]", "s_hat_S = [0.0, 0.0, 0.0]")))
    assert run_refused(src, process=True) == ["kanechain: arm.toml: arm.body[2].s_hat_S: axis has zero length"]


def test_missing_file_is_bad_input(tmp_path):
    missing = tmp_path / "nope.toml"
    assert run_refused(missing) == [f"kanechain: scenario {missing}: no such file"]


def test_python_api_builds_the_same_run_as_the_file(tmp_path):
    """The file layer is thin: the same scenario written in Python gives the
    identical trajectory."""
    from kanechain.scenario.profiles import SmoothedBangBang
    from kanechain.scenario.controller import MrpPD
    text = edit(BASE, (AFTER_BODY1, AFTER_BODY1 + PROFILE), (AFTER_HUB, AFTER_HUB + CONTROLLER))
    from_file = load(write(tmp_path, "s.toml", text))
    arm = Chain("arm", [
        Body(mass=10.0, I_Sc_S=np.diag([1.0, 2.0, 2.5]), r_ScS_S=[0.2, 0.5, 0.1], r_SP_P=[0.0, 1.0, 0.5],
             s_hat_S=[1.0, 0.0, 0.0], hinge=Hinge(theta=0.1, k=5.0), where="arm.body[1]"),
        Body(mass=5.0, I_Sc_S=np.diag([0.5, 0.4, 0.3]), r_ScS_S=[0.0, 0.3, 0.0], r_SP_P=[0.0, 1.0, 0.0],
             dcm_S0P=[[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], s_hat_S=[0.0, 0.0, 1.0],
             where="arm.body[2]"),
    ])
    wheel = Chain("wheel", [Body(mass=2.0, I_Sc_S=np.diag([0.1, 0.1, 0.15]), r_ScS_S=[0.0, 0.0, 0.0],
                                 r_SP_P=[0.5, 0.0, 0.0], s_hat_S=[0.0, 1.0, 0.0], hinge=Hinge(theta_dot=10.0),
                                 where="wheel.body[1]")])
    hub = Hub(500.0, [[300.0, 5.0, 0.0], [5.0, 250.0, 1.0], [0.0, 1.0, 200.0]], [0.1, 0.0, -0.05])
    in_code = Scenario(
        model=Model(hub, [arm, wheel]),
        simulation=Simulation(duration=0.5, dt=0.01, output_dt=0.05),
        hub_state=HubState(sigma_BN=[0.1, 0.2, 0.3], omega_BN_B=[0.01, -0.02, 0.03],
                           translation=CenterOfMass([7000e3, 0.0, 0.0], [0.0, 7.5e3, 0.0])),
        gravity=Gravity(3.986004415e14),
        profiles={"arm.body[1]": SmoothedBangBang(theta_final=1.0, a=0.1, T_s=1.0)},
        controller=MrpPD(T=5.0, xi=0.9), name="loader test")
    a, b = run(from_file), run(in_code)
    for key in ("t", "r_BN_N", "sigma_BN", "omega_BN_B", "theta", "theta_dot", "E_rot", "H_rot_N", "L_ctrl_B"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
