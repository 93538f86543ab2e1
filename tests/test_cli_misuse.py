"""Every command-line misuse: exit 2, one line on standard error naming the
argument, nothing written and no input changed; divergence and implausible
inputs; DOF labels in trajectories, figures and messages."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kanechain.cli import main
from kanechain.scenario.loader import from_dict, load
from kanechain.simulation.trajectory import load as load_trajectory

from .support.cli import run_refused, snapshot
from .test_cli import CONSERVATIVE, SPEC_STYLE
from .test_components import HINGED_TOML, VSCMG_TOML, WHEEL_TOML

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    (d / "s.toml").write_text(CONSERVATIVE.replace("duration = 2.0", "duration = 0.1"))
    assert main(["run", str(d / "s.toml"), "-o", str(d / "t.npz"), "-q"]) == 0
    (d / "trunc.npz").write_bytes((d / "t.npz").read_bytes()[:3000])
    (d / "folder").mkdir()
    (d / "README.md").write_text("a user's file\n")
    (d / "latin1.toml").write_bytes("name = \"caf\xe9\"\n".encode("latin-1"))
    return d


# (arguments with {d} the inputs folder, the start of the message after "kanechain: ")
MISUSE = [
    (["run", "{d}/t.npz", "-o", "{d}/y.npz"], "scenario {d}/t.npz: is an .npz archive"),
    (["run", "{d}/s.toml", "-o", "{d}/folder"], "-o {d}/folder: is an existing folder"),
    (["run", "{d}/s.toml", "-o", "/proc/x.npz"], "-o /proc/x.npz: cannot write in /proc"),
    (["run", "{d}/s.toml", "-o", "{d}/nope/x.npz"], "-o {d}/nope/x.npz: folder {d}/nope does not exist"),
    (["run", "{d}/s.toml", "-o", "{d}/x.txt"], "-o {d}/x.txt: cannot write a '.txt' file"),
    (["run", "{d}/s.toml", "-o", "{d}/s.toml"], "-o {d}/s.toml: cannot write a '.toml' file"),
    (["run", "{d}/nope.toml", "-o", "{d}/x.npz"], "scenario {d}/nope.toml: no such file"),
    (["run", "{d}/folder", "-o", "{d}/x.npz"], "scenario {d}/folder: is a folder"),
    (["run", "{d}/latin1.toml", "-o", "{d}/x.npz"], "latin1.toml: (file): not a scenario file: byte"),
    (["run", "{d}/s.toml", "-o", "{d}/x.npz", "--frobnicate"], "unrecognized arguments: --frobnicate"),
    (["run", "{d}/s.toml"], "the following arguments are required: -o/--output"),
    (["frobnicate"], "argument command: invalid choice: 'frobnicate'"),
    ([], "the following arguments are required: command"),
    (["verify", "{d}/t.npz", "--plot", "{d}/nope/x.png"], "--plot {d}/nope/x.png: folder {d}/nope does not exist"),
    (["verify", "{d}/t.npz", "--plot", "{d}/folder"], "--plot {d}/folder: is an existing folder"),
    (["verify", "{d}/t.npz", "--plot", "{d}/x.npz"], "--plot {d}/x.npz: cannot write a '.npz' file"),
    (["verify", "{d}/trunc.npz"], "trunc.npz: (file): not a readable trajectory file"),
    (["verify", "{d}/t.npz", "--tol", "-1"], "argument --tol: must be a finite number > 0, got '-1'"),
    (["verify", "{d}/t.npz", "--tol", "0"], "argument --tol: must be a finite number > 0, got '0'"),
    (["verify", "{d}/t.npz", "--tol", "nan"], "argument --tol: must be a finite number > 0, got 'nan'"),
    (["verify", "{d}/t.npz", "--tol", "x"], "argument --tol: expected a number, got 'x'"),
    (["plot", "{d}/t.npz", "-o", "{d}/README.md"], "-o {d}/README.md: is an existing file, not a folder"),
    (["plot", "{d}/s.toml", "-o", "{d}/figs"], "trajectory {d}/s.toml: is a text file, not a trajectory"),
    (["plot", "{d}/trunc.npz", "-o", "{d}/figs"], "trunc.npz: (file): not a readable trajectory file"),
    (["plot", "{d}/t.npz", "-o", "/proc/figs"], "-o /proc/figs: cannot write in /proc"),
]


@pytest.mark.parametrize("argv, message", MISUSE)
def test_misuse_is_one_line_exit_2_nothing_written(argv, message, files, capsys):
    before = snapshot(files)
    argv = [a.format(d=files) for a in argv]
    assert main(argv) == 2
    cap = capsys.readouterr()
    assert cap.err.startswith("kanechain: " + message.format(d=files)), cap.err
    assert cap.err.count("\n") == 1 and cap.out == ""
    assert snapshot(files) == before


def test_the_output_may_not_be_an_input(files, tmp_path, capsys):
    scenario = tmp_path / "odd.png"      # a scenario file named like a figure
    scenario.write_text((files / "s.toml").read_text())
    before = scenario.read_bytes()
    assert main(["verify", str(scenario), "--plot", str(scenario)]) == 2
    assert "is the input file" in capsys.readouterr().err
    assert scenario.read_bytes() == before


def test_help_exits_0(capsys):
    assert main(["--help"]) == 0
    assert "exit status" in capsys.readouterr().out


def test_plausibility_warnings_name_the_key(tmp_path, capsys):
    text = (ROOT / "scenarios" / "robotic_arm.toml").read_text()
    km = text.replace("a = 8000e3 ", "a = 7000.0 ").replace("mu = 3.986004415e14 ", "mu = 3.986004415e14\nradius = 6371e3 ")
    light = text.replace("mass = 1000.0", "mass = 0.05")
    short = text.replace("output_dt = 1.0", "output_dt = 400.0")
    for body, needle in [(km, "kanechain: warning: hub.orbit.a: the orbit's periapsis 6300 m is below "
                              "gravity.radius = 6.371e+06 m"),
                         (km, "kanechain: warning: hub.orbit.a: the orbital period 0.184 s is not much "
                              "longer than simulation.dt = 0.2 s"),
                         (light, "kanechain: warning: hub.mass: 0.05 kg is over 1000x lighter than the "
                                 "effectors (100 kg)"),
                         (short, "kanechain: warning: simulation.output_dt: 400 s is longer than "
                                 "simulation.duration = 300 s")]:
        p = tmp_path / "w.toml"
        p.write_text(body)
        main(["run", str(p), "-o", str(tmp_path / "w.npz"), "-q"])
        assert needle in capsys.readouterr().err, needle
    # the paper's scenarios draw no warning
    for name in ("robotic_arm", "flexible_panel"):
        assert main(["run", str(ROOT / "scenarios" / f"{name}.toml"), "-o", str(tmp_path / "p.npz"), "-q"]) == 0
        assert capsys.readouterr().err == ""


def test_km_orbit_diverges_with_exit_3(tmp_path):
    """The issue's case: a = 7000 (km meant) puts the orbit inside the Earth
    with a 0.18 s period; it used to write E_orb drifting by 3.2."""
    text = (ROOT / "scenarios" / "robotic_arm.toml").read_text().replace("a = 8000e3 ", "a = 7000.0 ")
    p = tmp_path / "km.toml"
    p.write_text(text)
    assert run_refused(p, "-q", status=3)[-1].startswith("kanechain: RK4 diverged at t = ")


def test_one_giant_step_diverges(tmp_path):
    """The issue's case: dt = 100 s in a 60 s run wrote a hub rate of 1e8 rad/s."""
    text = (ROOT / "scenarios" / "robotic_arm.toml").read_text()
    text = text.replace("duration = 300.0", "duration = 60.0").replace("dt = 0.2 ", "dt = 100.0 ")
    p = tmp_path / "big.toml"
    p.write_text(text.replace("output_dt = 1.0", ""))
    last = run_refused(p, "-q", status=3)[-1]
    assert last.startswith("kanechain: RK4 diverged at t = 60 s: dt = 100 s exceeds the stability "
                           "limit 0.66")


def test_conservative_run_passes_the_default_tolerance(tmp_path, capsys):
    p = tmp_path / "c.toml"
    p.write_text(CONSERVATIVE)
    assert main(["verify", str(p)]) == 0
    out = capsys.readouterr().out
    tol = dict(kv.split() for kv in out.split("integrator and step): ")[1].splitlines()[0].split(", "))
    assert all(1e-12 < float(v) <= 1e-3 for v in tol.values())


COMPONENTS = '''
[simulation]
duration = 0.2
dt = 0.001
[hub]
mass = 500.0
I_Bc_B = [[300, 0, 0], [0, 250, 0], [0, 0, 200]]
''' + WHEEL_TOML + VSCMG_TOML + HINGED_TOML


def test_dof_labels_are_the_components_names(tmp_path, capsys):
    import tomllib
    s = from_dict(tomllib.loads(COMPONENTS))
    assert s.model.dof_names == ("rw1.body[1]", "cmg.body[1]", "cmg.body[2]", "sa.body[1]")
    assert s.model.dof_labels == ("rw1.spin", "cmg.gimbal", "cmg.wheel", "sa.hinge")
    arm = load(ROOT / "scenarios" / "robotic_arm.toml")
    assert arm.model.dof_labels == ("arm.link[1].axis[1]", "arm.link[1].axis[2]",
                                    "arm.link[2].axis[1]", "arm.link[2].axis[2]")
    p = tmp_path / "c.toml"
    p.write_text(COMPONENTS)
    assert main(["run", str(p), "-o", str(tmp_path / "c.npz"), "-q"]) == 0
    traj = load_trajectory(tmp_path / "c.npz")
    assert list(traj.dof_labels) == list(s.model.dof_labels)
    assert traj.label(0) == "rw1.spin (rw1.body[1])"
    # the plain chain's labels are its DOF names
    assert list(load_trajectory_of(tmp_path, SPEC_STYLE).dof_labels) == ["arm.body[1]"]


def load_trajectory_of(tmp_path, text):
    p = tmp_path / "x.toml"
    p.write_text(text.replace("duration = 300.0", "duration = 1.0"))
    assert main(["run", str(p), "-o", str(tmp_path / "x.npz"), "-q"]) == 0
    return load_trajectory(tmp_path / "x.npz")


def test_a_file_without_labels_reads_with_its_dof_names(tmp_path):
    traj = load_trajectory_of(tmp_path, SPEC_STYLE)
    with np.load(tmp_path / "x.npz") as d:
        np.savez(tmp_path / "old.npz", **{k: d[k] for k in d.files if k not in ("dof_labels", "drift_tol")})
    old = load_trajectory(tmp_path / "old.npz")
    assert old.labels == ["arm.body[1]"] and old.drift_tol is None
    assert traj.labels == old.labels


def test_plot_panels_follow_the_effectors(tmp_path, capsys):
    from kanechain.analysis.plotting import hinge_groups
    p = tmp_path / "c.toml"
    p.write_text(COMPONENTS)
    main(["run", str(p), "-o", str(tmp_path / "c.npz"), "-q"])
    traj = load_trajectory(tmp_path / "c.npz")
    assert hinge_groups(traj) == [("rw1 wheel", [0]), ("cmg", [1]), ("cmg wheel", [2]), ("sa", [3])]
    assert main(["plot", str(tmp_path / "c.npz"), "-o", str(tmp_path / "figs")]) == 0
    # the wheels have motors: their torques too
    assert sorted(q.name for q in (tmp_path / "figs").iterdir()) == ["conservation.png", "hinges.png", "hub.png",
                                                                  "motors.png"]
