"""The `kanechain` command: run, verify, plot; trajectory files per spec;
what `run` imports; atomic writes."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kanechain import cli
from kanechain.cli import main
from kanechain.simulation.trajectory import SPEC_KEYS
from kanechain.simulation.trajectory import load as load_trajectory

from .support.cli import run_refused

ROOT = Path(__file__).resolve().parents[1]

CONSERVATIVE = '''name = "two bodies, springs, gravity"

[simulation]
duration = 2.0
dt = 1e-3
output_dt = 0.1

[gravity]
mu = 3.986004415e14

[hub]
mass = 400.0
I_Bc_B = [[200.0, 3.0, -2.0], [3.0, 150.0, 1.0], [-2.0, 1.0, 120.0]]
r_BcB_B = [0.05, -0.1, 0.02]
omega_BN_B = [0.02, -0.01, 0.05]

[hub.orbit]
a = 7500e3
e = 0.05
i = 0.3
f = 1.0

[[effector]]
type = "spinning_bodies"
name = "panel"

[[effector.body]]
mass = 10.0
I_Sc_S = [[2.0, 0.1, 0.0], [0.1, 1.5, 0.0], [0.0, 0.0, 3.0]]
r_ScS_S = [0.1, 1.0, 0.05]
r_SP_P = [0.0, 0.8, 0.4]
s_hat_S = [0.6, 0.0, 0.8]
theta = 0.2
theta_dot = 0.3
k = 8.0

[[effector.body]]
mass = 6.0
I_Sc_S = [[1.0, 0.0, 0.0], [0.0, 0.8, 0.0], [0.0, 0.0, 1.2]]
r_ScS_S = [0.0, 0.7, 0.1]
r_SP_P = [0.0, 2.0, 0.0]
s_hat_S = [1.0, 0.0, 0.0]
theta_dot = -0.2
k = 4.0
theta_ref = 0.1
'''

SPEC_STYLE = '''name = "two-link arm"
[simulation]
duration = 300.0
dt = 0.2
output_dt = 1.0
[gravity]
mu = 3.986004415e14
[hub]
mass = 1000.0
I_Bc_B = [[3750, 0, 0], [0, 3750, 0], [0, 0, 1500]]
r_BN_N = [7000e3, 0.0, 0.0]
v_BN_N = [0.0, 7.5e3, 0.0]
[[effector]]
type = "spinning_bodies"
name = "arm"
[[effector.body]]
mass = 50.0
I_Sc_S = [[38.625, 0, 0], [0, 0.375, 0], [0, 0, 38.625]]
r_ScS_S = [0.0, 1.5, 0.0]
r_SP_P = [0.0, 1.5, 2.7]
s_hat_S = [1.0, 0.0, 0.0]
theta_dot = 0.01
k = 500.0
c = 100.0
'''


@pytest.fixture
def conservative(tmp_path) -> Path:
    p = tmp_path / "cons.toml"
    p.write_text(CONSERVATIVE)
    return p


def test_run_writes_every_spec_key(conservative, tmp_path, capsys):
    out = tmp_path / "traj.npz"
    assert main(["run", str(conservative), "-o", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    # one line before integrating, then the integration and whole-process times
    assert printed[0] == ("kanechain run: two bodies, springs, gravity: 2 DOF, rk4, dt = 0.001 s, "
                          "duration = 2 s, 2000 steps")
    assert printed[1].startswith("kanechain run: 2000 steps, 21 rows to t = 2 s; integration ")
    assert "steps/s" in printed[1] and "process total" in printed[1] and "(imports included)" in printed[1]
    assert printed[2] == f"wrote {out}"
    with np.load(out, allow_pickle=False) as data:
        K = 21
        np.testing.assert_allclose(data["t"], np.arange(K) * 0.1, rtol=0, atol=1e-14)
        for key, cols in SPEC_KEYS.items():
            want = (K,) if cols is None else (K, 2 if cols == "n" else cols)
            assert data[key].shape == want, key
            assert data[key].dtype == np.float64
        assert list(data["dof_names"]) == ["panel.body[1]", "panel.body[2]"]
        assert list(data["dof_labels"]) == ["panel.body[1]", "panel.body[2]"]
        assert data["dof_names"].dtype.kind == "U"
        assert int(data["format"]) == 1 and str(data["name"]) == "two bodies, springs, gravity"
        assert data["nonconservative"].shape == (0,)
        # r_CN_N = r_BN_N + [NB] c: C moves on the orbit given
        from kanechain.scenario.orbit import Orbit
        r0, v0 = Orbit(a=7500e3, e=0.05, i=0.3, f=1.0).state(3.986004415e14)
        np.testing.assert_allclose(data["r_CN_N"][0], r0, rtol=1e-15, atol=1e-8)
        np.testing.assert_allclose(data["v_CN_N"][0], v0, rtol=1e-15, atol=1e-11)
        m = float(data["m_sc"])
        assert m == 416.0
        H = m * np.cross(data["r_CN_N"], data["v_CN_N"])
        # H_orb_N's x-component is pure cancellation (|H| ~ 2e13, H_x ~ 1e-4), so
        # compare each row relative to its norm, not component by component
        scale = np.linalg.norm(H, axis=1, keepdims=True)
        assert np.all(np.abs(data["H_orb_N"] - H) <= 1e-14 * scale)
        E = 0.5 * m * np.sum(data["v_CN_N"] ** 2, axis=1) - 3.986004415e14 * m / np.linalg.norm(data["r_CN_N"], axis=1)
        np.testing.assert_allclose(data["E_orb"], E, rtol=1e-14)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_verify_reports_the_four_drifts(conservative, tmp_path, capsys):
    assert main(["verify", str(conservative), "--plot", str(tmp_path / "b1.png"), "--tol", "1e-12"]) == 0
    cap = capsys.readouterr()
    rows = [line.split() for line in cap.out.splitlines() if line.split()[:1] and line.split()[0] in
            ("E_orb", "H_orb_N", "E_rot", "H_rot_N")]
    assert [r[0] for r in rows] == ["E_orb", "H_orb_N", "E_rot", "H_rot_N"]
    for r in rows:
        assert float(r[2]) <= 1e-12 and r[4] == "relative" and r[5] == "yes"
    assert "not conservative" not in cap.err
    assert (tmp_path / "b1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_verify_of_a_trajectory_file_equals_verify_of_the_run(conservative, tmp_path, capsys):
    out = tmp_path / "t.npz"
    main(["run", str(conservative), "-o", str(out), "--quiet"])
    assert capsys.readouterr().out == ""
    main(["verify", str(conservative)])
    a = capsys.readouterr().out
    main(["verify", str(out)])
    b = capsys.readouterr().out
    table = lambda s: [line for line in s.splitlines() if line.split()[:1] and line.split()[0] in ("E_orb", "H_orb_N", "E_rot", "H_rot_N")]  # noqa: E731
    assert table(a) == table(b) and len(table(a)) == 4


def test_verify_warns_when_not_conservative(tmp_path, capsys):
    p = tmp_path / "arm.toml"
    p.write_text(SPEC_STYLE)
    assert main(["verify", str(p)]) == 0
    cap = capsys.readouterr()
    assert "warning: the scenario is not conservative (damping (c > 0))" in cap.err
    assert "drift of E_rot is expected" in cap.err
    line = [r for r in cap.out.splitlines() if r.startswith("E_rot")][0]
    assert line.split()[-1] == "no"
    # a drift above the tolerance on a quantity that should be constant fails:
    # undamped, omega dt ~ 0.4, RK4 loses ~4e-5 of the mode's energy per step
    coarse = SPEC_STYLE.replace("c = 100.0\n", "")
    p.write_text(coarse)
    assert main(["verify", str(p), "--tol", "1e-14"]) == 1
    assert "E_rot 6.2" in capsys.readouterr().err.split("drift above the tolerance: ")[1]
    assert main(["verify", str(p)]) == 1      # the default tolerance is at most 1e-3
    cap = capsys.readouterr()
    assert "tolerance (the defaults of this run's integrator and step): E_orb " in cap.out
    assert cap.err.splitlines()[-1].startswith("kanechain verify: drift above the tolerance: E_rot 6.2")
    assert main(["verify", str(p), "--tol", "0.5"]) == 0


def test_plot_writes_three_figures(conservative, tmp_path, capsys):
    out = tmp_path / "t.npz"
    main(["run", str(conservative), "-o", str(out), "-q"])
    assert main(["plot", str(out), "-o", str(tmp_path / "figs")]) == 0
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["conservation.png", "hinges.png", "hub.png"]
    for n in names:
        assert (tmp_path / "figs" / n).read_bytes()[:4] == b"\x89PNG"


def test_run_imports_no_plotting_or_symbolic_library(conservative, tmp_path):
    code = (
        "import sys\n"
        "from kanechain.cli import main\n"
        f"assert main(['run', {str(conservative)!r}, '-o', {str(tmp_path / 'x.npz')!r}, '-q']) == 0\n"
        "bad = sorted({m.split('.')[0] for m in sys.modules} & {'sympy', 'matplotlib', 'scipy', 'tqdm', 'mpmath'})\n"
        "print(','.join(bad))\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert p.stdout.strip() == ""


def test_console_script_is_installed():
    exe = Path(sys.executable).parent / "kanechain"
    p = subprocess.run([str(exe), "--help"], capture_output=True, text=True)
    assert p.returncode == 0 and "run" in p.stdout and "verify" in p.stdout and "plot" in p.stdout


def test_divergence_exits_3_and_writes_nothing(tmp_path, capsys):
    p = tmp_path / "stiff.toml"
    p.write_text(SPEC_STYLE.replace("c = 100.0\n", "").replace("k = 500.0", "k = 1e9"))
    warning, err = run_refused(p, "-q", status=3)
    assert warning.startswith("kanechain: warning: dt = 0.2 s is coarse") and "RK4 is likely unstable" in warning
    # when, the cause from the fastest-mode estimate, and what showed it
    assert re.fullmatch(r"kanechain: RK4 diverged at t = [0-9.]+ s: dt = 0.2 s exceeds the stability "
                        r"limit 0.001\d+ s of the fastest mode \(.*\); nothing written", err), err
    # --keep-partial writes the rows up to the divergence, and still exits 3
    out = tmp_path / "o.npz"
    assert main(["run", str(p), "-o", str(out), "-q", "--keep-partial"]) == 3
    assert re.search(r"; kept \d+ rows? to t = [0-9.]+ s in ", capsys.readouterr().err)
    kept = load_trajectory(out)
    assert kept.t[0] == 0.0 and "RK4 diverged" in str(kept.extra["failure"])
    # a run stopped by the watch keeps the row that showed the divergence
    p.write_text(SPEC_STYLE.replace("c = 100.0\n", "").replace("k = 500.0", "k = 5000.0"))
    assert main(["run", str(p), "-o", str(out), "-q", "--keep-partial"]) == 3
    err = capsys.readouterr().err
    assert "RK4 diverged at t = 1 s: dt = 0.2 s is within the stability limit" in err
    assert "(E_rot, a constant of this motion, moved by 0.03" in err
    assert load_trajectory(out).t.tolist() == [0.0, 1.0]


def test_trajectory_write_is_atomic(conservative, tmp_path, monkeypatch):
    from kanechain.simulation import trajectory
    from kanechain.simulation.integrate import run
    from kanechain.scenario.loader import load
    traj = run(load(conservative))
    out = tmp_path / "t.npz"

    def broken(*a, **k):
        raise OSError("disk full")
    monkeypatch.setattr(trajectory.np, "savez", broken)
    with pytest.raises(OSError):
        traj.save(out)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["cons.toml"]


def test_bad_trajectory_file_is_bad_input(conservative, tmp_path, capsys):
    out = tmp_path / "t.npz"
    main(["run", str(conservative), "-o", str(out), "-q"])
    with np.load(out) as d:
        kept = {k: d[k] for k in d.files if k != "E_rot"}
    np.savez(tmp_path / "broken.npz", **kept)
    assert main(["verify", str(tmp_path / "broken.npz")]) == 2
    assert capsys.readouterr().err.strip() == "kanechain: broken.npz: E_rot: missing from the trajectory file"


def test_trajectory_round_trip(conservative, tmp_path):
    from kanechain.simulation.integrate import run
    from kanechain.scenario.loader import load
    a = run(load(conservative))
    a.save(tmp_path / "t.npz")
    b = load_trajectory(tmp_path / "t.npz")
    for key in list(SPEC_KEYS) + ["theta_ref", "theta_dot_ref", "L_ctrl_B"]:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert list(b.dof_names) == list(a.dof_names)
    assert (b.steps, b.name, b.nonconservative) == (a.steps, a.name, a.nonconservative)


def test_progress_bar_only_after_a_second(monkeypatch, capsys):
    bars = []

    class FakeBar:
        def __init__(self, total, initial, **kw):
            bars.append(self)
            self.total, self.n = total, initial

        def update(self, dn):
            self.n += dn

        def close(self):
            self.closed = True
    import tqdm
    monkeypatch.setattr(tqdm, "tqdm", FakeBar)
    p = cli._Progress(10.0, enabled=True)
    p(1.0, 100, 0.5)
    assert bars == []
    p(2.0, 200, 1.2)
    assert len(bars) == 1 and bars[0].n == 2.0
    p(10.0, 1000, 3.0)
    p.close()
    assert bars[0].n == 10.0 and bars[0].closed
    q = cli._Progress(10.0, enabled=False)
    q(5.0, 1, 5.0)
    assert len(bars) == 1


def test_progress_callback_sees_the_run_advance(conservative):
    from kanechain.simulation.integrate import run
    from kanechain.scenario.loader import load
    seen = []
    traj = run(load(conservative), progress=lambda t, steps, elapsed: seen.append((t, steps)))
    assert seen[-1] == (2.0, 2000)
    assert all(a[0] <= b[0] and a[1] <= b[1] for a, b in zip(seen, seen[1:]))
    assert traj.steps == 2000


def test_the_papers_scenarios_run(tmp_path, capsys):
    """The two scenario files of scenarios/ run end to end through the command."""
    for name in ("robotic_arm", "flexible_panel"):
        out = tmp_path / f"{name}.npz"
        assert main(["run", str(ROOT / "scenarios" / f"{name}.toml"), "-o", str(out), "-q"]) == 0
        t = load_trajectory(out)
        assert t.t[-1] == {"robotic_arm": 300.0, "flexible_panel": 600.0}[name]
