"""Hostile and newcomer input the other suites do not reach: every case is
one ``kanechain: ...`` line with exit status 2 (or the documented status),
no traceback, nothing written and no file the user had changed.

Each case here failed before its fix: a traceback, a message naming the
wrong file or key, a silently accepted file or value, or an output written
over a campaign's own files.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from .support.cli import call, snapshot

DATA = Path(__file__).resolve().parent / "data"
MC_SCENARIO = DATA / "mc_tiny.toml"
MC_DISPERSIONS = DATA / "mc_tiny_disp.toml"

def cli(argv) -> tuple[int, str, str]:
    """``call`` of arguments that may be paths and numbers."""
    return call([str(a) for a in argv])


def refused(argv, folder: Path, message: str) -> None:
    """``argv`` exits 2 with the one line ``kanechain: <message>...``, and
    ``folder`` is as it was, byte for byte."""
    before = snapshot(folder)
    rc, out, err = cli(argv)
    assert rc == 2, (rc, out, err)
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith(f"kanechain: {message}"), err
    assert snapshot(folder) == before


# -- mc run: its files ------------------------------------------------------

def _mc_run(tmp_path, scenario=MC_SCENARIO, disp=MC_DISPERSIONS, out="out", *extra, runs=2):
    return ["mc", "run", scenario, "--dispersions", disp, "-n", runs, "--seed", "1",
            "-o", tmp_path / out, "-q", "--workers", "1", *extra]


@pytest.mark.parametrize("name, data, message", [
    # these three were a UnicodeDecodeError traceback (exit 1)
    ("latin1.toml", "name = \"caf\xe9\"\n".encode("latin-1"),
     "latin1.toml: (file): not a scenario file: byte 11 is not UTF-8 text"),
    ("garbage.toml", b"\xe9\x00\xff\xfe" * 16, "garbage.toml: (file): not a scenario file: byte 0"),
    ("t.npz", b"PK\x03\x04" + b"\xd9" * 60, "scenario {d}/t.npz: is an .npz archive"),
])
def test_mc_run_refuses_a_scenario_that_is_not_toml_text(name, data, message, tmp_path):
    (tmp_path / name).write_bytes(data)
    refused(_mc_run(tmp_path, scenario=tmp_path / name), tmp_path, message.format(d=tmp_path))


@pytest.mark.parametrize("name, data, message", [
    ("d.npz", b"PK\x03\x04" + b"\xd9" * 60, "--dispersions {d}/d.npz: is an .npz archive (a trajectory?), "
                                           "not a dispersion file (TOML text)"),
    ("d.toml", b"key = \"\xff\"\n", "d.toml: (file): not a dispersion file: byte 7 is not UTF-8 text"),
])
def test_mc_run_refuses_a_dispersion_file_that_is_not_toml_text(name, data, message, tmp_path):
    (tmp_path / name).write_bytes(data)
    refused(_mc_run(tmp_path, disp=tmp_path / name), tmp_path, message.format(d=tmp_path))


def test_mc_run_names_the_output_it_cannot_write(tmp_path):
    # was "cannot write /proc/.out.dgyu8042: ...", a temporary name, after the scenario's checks
    refused(_mc_run(tmp_path, out="/proc/out"), tmp_path, "-o /proc/out: cannot write in /proc")
    (tmp_path / "notes.txt").write_text("a user's file\n")
    refused(_mc_run(tmp_path, out="notes.txt"), tmp_path,
            f"-o {tmp_path}/notes.txt: exists and is not an empty folder")


def test_mc_run_refuses_a_campaign_too_large_to_hold(tmp_path):
    # -n 1000000000000 made OUT, then failed allocating 931 GiB (a numpy MemoryError traceback)
    argv = _mc_run(tmp_path, runs=10**12)
    refused(argv, tmp_path, "-n: a campaign has at most 1e+08 runs, got 1000000000000")


def test_mc_run_refuses_a_chunk_larger_than_the_campaign(tmp_path):
    # --runs-per-chunk 1000000000 made OUT, then a worker failed allocating the chunk (7.8 TiB)
    argv = _mc_run(tmp_path, MC_SCENARIO, MC_DISPERSIONS, "out", "--runs-per-chunk", "1000000000")
    refused(argv, tmp_path, "--runs-per-chunk: at most -n (2) runs a chunk, got 1000000000")


def test_mc_run_refuses_an_empty_keep(tmp_path):
    # --keep , stored a campaign of times only, exit 0
    refused(_mc_run(tmp_path, MC_SCENARIO, MC_DISPERSIONS, "out", "--keep", ","), tmp_path,
            "--keep: no channel named in ','")


# -- mc --scheduler: fail fast, one line ------------------------------------------

@pytest.fixture
def not_a_scheduler():
    """A TCP server that answers every connection with bytes no Dask scheduler sends."""
    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def serve():
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            with conn:
                with contextlib.suppress(OSError):
                    conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n" + b"\xff" * 64)
                    conn.recv(1024)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join()
    server.close()


def test_a_server_that_is_no_scheduler_is_one_line(not_a_scheduler, tmp_path):
    # was a numpy MemoryError traceback (the reply read as a frame length of exabytes)
    refused(_mc_run(tmp_path)[:-2] + ["--scheduler", not_a_scheduler], tmp_path,
            f"--scheduler: cannot connect to {not_a_scheduler}: what answered at")


@pytest.mark.parametrize("text", ["[simulation\n", '{"type": "Scheduler"}', '{"address": 5}'])
def test_a_scheduler_file_without_an_address_is_one_line(text, tmp_path):
    # a TOML file given as the scheduler file was an AssertionError traceback
    (tmp_path / "cluster.json").write_text(text)
    argv = _mc_run(tmp_path)[:-2] + ["--scheduler", tmp_path / "cluster.json"]
    refused(argv, tmp_path, f"--scheduler: {tmp_path}/cluster.json: not a scheduler file")


# -- mc scenario / trajectory / summary: outputs ------------------------------------

@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("mc") / "camp"
    rc, _, err = cli(["mc", "run", MC_SCENARIO, "--dispersions", MC_DISPERSIONS, "-n", "1",
                       "--seed", "3", "-o", out, "-q", "--workers", "1"])
    assert rc == 0, err
    return out


@pytest.mark.parametrize("command, target, message", [
    # each of these overwrote the campaign's own file, exit 0
    ("scenario", "scenario.toml", "-o {out}/scenario.toml: is the input file"),
    ("scenario", "campaign.toml", "-o {out}/campaign.toml: is the input file"),
    ("scenario", "dispersions.toml", "-o {out}/dispersions.toml: is the input file"),
    # these wrote a trajectory or a scenario under any name
    ("trajectory", "summary.csv", "-o {out}/summary.csv: cannot write a '.csv' file (this command writes .npz)"),
    ("trajectory", "../run.toml", "-o {out}/../run.toml: cannot write a '.toml' file"),
    ("scenario", "../run.npz", "-o {out}/../run.npz: cannot write a '.npz' file (this command writes .toml)"),
    # was "cannot write .../.x.2ge2ewyt.tmp: Is a directory"
    ("scenario", "runs.zarr", "-o {out}/runs.zarr: is an existing folder"),
])
def test_mc_outputs_are_checked_like_the_other_commands(campaign, command, target, message):
    refused(["mc", command, campaign, "0", "-o", campaign / target], campaign.parent,
            message.format(out=campaign))


@pytest.mark.parametrize("extra, message", [
    (["--worst", "-3"], "--worst: must be >= 0, got -3"),
    # a misspelled column was ignored when no worst runs were listed
    (["--worst", "0", "--worst-by", "final.atitude_error"], "--worst-by: no column 'final.atitude_error'"),
    # was "cannot write x: File exists" after the statistics were printed
    (["--plot", "{out}/summary.csv"], "--plot {out}/summary.csv: is an existing file, not a folder"),
    (["--plot", "/proc/figs"], "--plot /proc/figs: cannot write in /proc"),
])
def test_mc_summary_checks_its_arguments_before_printing(campaign, extra, message):
    argv = ["mc", "summary", campaign, *[a.format(out=campaign) for a in extra]]
    refused(argv, campaign.parent, message.format(out=campaign))


# -- scenario files: values the loader let through, keys it named wrongly ----------

NOMINAL = MC_SCENARIO.read_text().replace("duration = 2.0", "duration = 0.05")
PROFILE = 'theta_final = 0.5\na = 0.5\nT_s = 0.2\n'
HUB = "[hub]\n"


@pytest.mark.parametrize("old, new, message", [
    # a non-finite profile parameter ran, and ended as "RK4 diverged" (exit 3) or a singular mass matrix
    (PROFILE, PROFILE.replace("0.5\na", "nan\na"), "arm.body[2].profile.theta_final: is not finite"),
    (PROFILE, PROFILE + "theta_0 = -inf\n", "arm.body[2].profile.theta_0: is not finite"),
    (PROFILE, PROFILE + "t_start = inf\n", "arm.body[2].profile.t_start: is not finite"),
    ('type = "smoothed_bang_bang"\n' + PROFILE, 'type = "constant"\ntheta_ref = nan\n',
     "arm.body[2].profile.theta_ref: is not finite"),
    # an infinite torque at a knot was reported as the knot times (input.motor[1].u.t)
    (HUB, '[[input.motor]]\ndof = "arm.body[1]"\nt = [0, 1]\nu = [0, inf]\n' + HUB,
     "input.motor[1].u: must be finite numbers (knot 2: [inf])"),
    (HUB, '[[input.motor]]\ndof = "arm.body[1]"\nt = [1, 0]\nu = [0, 1]\n' + HUB,
     "input.motor[1].t: knot times must increase"),
    (HUB, '[[load]]\nbody = "hub"\n[load.profile]\nt = [0, 1]\nF_N = [[0, 0, 0], [nan, 0, 0]]\n' + HUB,
     "load[1].profile.F_N: must be finite numbers (knot 2: [nan, 0.0, 0.0])"),
    # was input.hub.csv.csv
    (HUB, '[input.hub]\ncsv = "nope.csv"\n' + HUB, "input.hub.csv: cannot read"),
    # two contradictory lock events at one time: the later in the file won, silently
    (HUB, '[[input.lock]]\ndof = "arm.body[1]"\nt = 0.02\nlocked = true\n'
          '[[input.lock]]\ndof = "arm.body[1]"\nt = 0.02\nlocked = false\n' + HUB,
     "input.lock.arm.body[1]: two lock events at t = 0.02 for one hinge"),
    # a body listed twice was written twice, as two bodies
    (HUB, '[output]\nbodies = ["arm.body[1]", "arm.body[1]"]\n' + HUB,
     "output.bodies: 'arm.body[1]' is listed twice"),
])
def test_bad_values_name_their_key(old, new, message, tmp_path):
    assert old in NOMINAL
    (tmp_path / "s.toml").write_text(NOMINAL.replace(old, new, 1))
    refused(["run", tmp_path / "s.toml", "-o", tmp_path / "out.npz", "-q"], tmp_path,
            f"s.toml: {message}")


def test_a_knots_file_that_is_not_utf8_is_named_not_the_scenario(tmp_path):
    # was "s.toml: (file): not a scenario file: byte 0 is not UTF-8 text"
    (tmp_path / "u.csv").write_bytes(b"t,u\n0,1\n1,\xff\n")
    (tmp_path / "s.toml").write_text(NOMINAL.replace(
        HUB, '[[input.motor]]\ndof = "arm.body[1]"\ncsv = "u.csv"\n' + HUB, 1))
    refused(["run", tmp_path / "s.toml", "-o", tmp_path / "out.npz", "-q"], tmp_path,
            f"s.toml: input.motor[1].csv: {tmp_path}/u.csv: byte 10 is not UTF-8 text")


# -- trajectory files: wrong dtypes, scalars, times, format ------------------------

@pytest.fixture(scope="module")
def trajectory(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("traj")
    (folder / "s.toml").write_text(NOMINAL)
    rc, _, err = cli(["run", folder / "s.toml", "-o", folder / "t.npz", "-q"])
    assert rc == 0, err
    with np.load(folder / "t.npz") as data:
        return dict(data)


@pytest.mark.parametrize("key, value, message", [
    # each of these was read: a cast (complex, bool), a NaN tolerance that failed every
    # quantity (exit 1), a format this kanechain does not know, times out of order (exit 0) ...
    ("E_rot", lambda a: a + 1j, "E_rot: expected numbers, got an array of complex128"),
    ("E_rot", lambda a: a > 0, "E_rot: expected numbers, got an array of bool"),
    ("drift_tol", lambda a: np.full(4, np.nan), "drift_tol: expected 4 tolerances > 0, got [nan, nan, nan, nan]"),
    ("drift_tol", lambda a: -a, "drift_tol: expected 4 tolerances > 0"),
    ("format", lambda a: np.int64(2), "format: this kanechain reads trajectory format 1, the file is format 2"),
    ("t", lambda a: a[::-1].copy(), "t: times must be finite and increase (row 2:"),
    ("t", lambda a: np.where(a > 0.0, np.nan, a), "t: times must be finite and increase (row 2: nan after 0.0)"),
    ("steps", lambda a: np.float64(2.7), "steps: expected an integer >= 0, got 2.7"),
    ("dof_labels", lambda a: np.arange(len(a)), "dof_labels: expected strings, got an array of int64"),
    # ... or one line that named no key
    ("E_rot", lambda a: a.astype(str), "E_rot: expected numbers, got an array of <U"),
    ("m_sc", lambda a: np.array([1.0, 2.0]), "m_sc: expected a single value, got shape (2,)"),
    ("nonconservative", lambda a: np.str_("x"), "nonconservative: expected a 1-D array of strings"),
])
@pytest.mark.parametrize("command", ["verify", "plot"])
def test_a_damaged_trajectory_names_its_key(trajectory, key, value, message, command, tmp_path):
    np.savez(tmp_path / "t.npz", **{**trajectory, key: value(trajectory[key])})
    argv = [command, tmp_path / "t.npz", *(["-q"] if command == "verify" else ["-o", tmp_path / "figs"])]
    refused(argv, tmp_path, f"t.npz: {message}")


# -- mc: draws that reach past double precision ---------------------------------

def test_a_uniform_range_that_overflows_is_refused(tmp_path):
    # numpy's OverflowError in the worker was the driver's traceback, the campaign half made
    (tmp_path / "d.toml").write_text('[[dispersion]]\nkey = "hub.mass"\ndist = "uniform"\n'
                                     'low = -1e308\nhigh = 1e308\n')
    refused(_mc_run(tmp_path, disp=tmp_path / "d.toml"), tmp_path,
            "d.toml: dispersion[1] (hub.mass): high: high - low must be finite")


def test_a_run_the_kernel_cannot_start_is_recorded_as_failed(tmp_path):
    # a hub of 1e308 kg: the kernel's hub solve failed inside the failure report of the run
    # (KernelError: hub system of Eq. 13 is singular), a traceback that ended the campaign
    (tmp_path / "d.toml").write_text('[[dispersion]]\nkey = "hub.mass"\ndist = "normal"\n'
                                     'mean = 1e308\nstd = 0.0\n')
    rc, out, err = cli(_mc_run(tmp_path, disp=tmp_path / "d.toml", runs=1))
    assert rc == 0 and "Traceback" not in err, err
    assert err.startswith("kanechain mc: run 0: integration failed: RK4 stopped at t = 0 s"), err
    summary = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert summary[1].startswith("0,integration failed: RK4 stopped at t = 0 s"), summary


# -- modes and linearize of chains that have no free hinge ---------------------

CONTROLLER = '[hub.controller]\ntype = "mrp_pd"\nsigma_RN = [0.0, 0.0, 0.0]\nK = 5.0\nP = 30.0\n'
HUB_ONLY = NOMINAL.split("[[effector]]")[0].replace(CONTROLLER, "")
ARM_BODY_1 = "[[effector]]" + NOMINAL.split("[[effector]]")[1].split("[[effector.body]]\nmass = 3.0")[0]


@pytest.mark.parametrize("scenario", [HUB_ONLY, HUB_ONLY + ARM_BODY_1 + "locked = true\n"])
@pytest.mark.parametrize("hub", ["free", "fixed"])
def test_modes_of_a_spacecraft_without_free_hinges(scenario, hub, tmp_path):
    # was "ValueError: attempt to get argmax of an empty sequence" (a traceback)
    (tmp_path / "s.toml").write_text(scenario)
    rc, out, err = cli(["modes", tmp_path / "s.toml", "--hub", hub, "-o", tmp_path / "m.npz"])
    assert rc == 0 and "Traceback" not in err, err
    rigid = 6 if hub == "free" else 0
    assert out.startswith(f"0 structural modes, {rigid} rigid (zero-frequency) left out, hub {hub}\n"), out
    with np.load(tmp_path / "m.npz") as m:
        assert m["omega_n"].shape == (0,)


@pytest.mark.parametrize("body", ["locked = true\n", "k = 0.0\n"])
def test_linearize_at_equilibrium_with_a_hinge_without_stiffness(body, tmp_path):
    # a locked hinge, or a free one without a spring, made d theta_ddot / d theta singular:
    # numpy's LinAlgError traceback; any angle of them balances, so they keep theirs
    text = (HUB_ONLY + ARM_BODY_1).replace("k = 10.0\n", body)
    (tmp_path / "s.toml").write_text(text)
    rc, out, err = cli(["linearize", tmp_path / "s.toml", "--at", "equilibrium", "-o", tmp_path / "l.npz"])
    assert rc == 0 and err == "", err
    with np.load(tmp_path / "l.npz") as lin:
        names = list(lin["state_names"])
        x0 = lin["x"]
    assert x0[names.index("theta(arm.body[1])")] == 0.0


# -- argument misuse: empty names, a folder in a figure's place, a reader that left ------

@pytest.mark.parametrize("argv, message", [
    # an empty name was the current folder: "scenario : is a folder, not a file"
    (["run", "", "-o", "{d}/x.npz"], "scenario: an empty name, not a file"),
    (["run", "{d}/s.toml", "-o", ""], "-o: an empty name, not a file"),
    (["verify", ""], "input: an empty name, not a file"),
    (["mc", "run", "{d}/s.toml", "--dispersions", MC_DISPERSIONS, "-n", "1", "--seed", "1", "-o", ""],
     "-o: an empty name, not a file"),
    # a folder where a mode's figure goes was found when drawing it, after the table was printed:
    # "cannot write .../.mode_01.png.4wtyh7br.png: Is a directory"
    (["modes", "{d}/s.toml", "--plot", "{d}/figs"], "--plot {d}/figs: {d}/figs/mode_01.png exists and is not a regular file"),
])
def test_argument_misuse_is_one_line(argv, message, tmp_path):
    (tmp_path / "s.toml").write_text(HUB_ONLY + ARM_BODY_1)
    (tmp_path / "figs" / "mode_01.png").mkdir(parents=True)
    refused([str(a).format(d=tmp_path) for a in argv], tmp_path, message.format(d=tmp_path))


def test_a_reader_that_leaves_stops_the_command_quietly(trajectory, tmp_path):
    # kanechain verify t.npz | head -1 was "kanechain: cannot write : Broken pipe", exit 2
    np.savez(tmp_path / "t.npz", **trajectory)
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run([sys.executable, "-m", "kanechain.cli", "verify", str(tmp_path / "t.npz")],
                              stdout=write, stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write)
    assert done.returncode == 141 and done.stderr == "", done.stderr


# -- mc of a scenario that reads CSV files of knots ---------------------------------

CSV_TABLES = ('[[input.motor]]\ndof = "arm.body[1]"\ncsv = "u.csv"\n[input.hub]\ncsv = "hub.csv"\n'
              '[[load]]\nbody = "arm.body[2]"\nF_N = [0.0, 0.0, 0.1]\n[load.profile]\ncsv = "load.csv"\n')


def _csv_files(folder: Path) -> None:
    (folder / "u.csv").write_text("t,u\n0,0\n0.02,0.5\n0.04,-0.25\n")
    (folder / "hub.csv").write_text("t,Lx,Ly,Lz,Fx,Fy,Fz\n0,1,2,3,4,5,6\n0.03,0,0,0.5,0,0,0\n")
    (folder / "load.csv").write_text("t,Fx,Fy,Fz,Lx,Ly,Lz\n0,0.1,0,0,0,0,0.2\n0.05,0,0.3,0,0,0,0\n")


def test_inline_csv_writes_in_the_knots_the_loader_reads(tmp_path):
    import tomllib

    from kanechain.scenario.loader import from_dict, inline_csv

    _csv_files(tmp_path)
    doc = tomllib.loads(NOMINAL.replace(HUB, CSV_TABLES + HUB, 1))
    inline = inline_csv(doc, tmp_path)
    assert "csv" not in str(inline) and "csv" in str(doc)    # a copy: the document is as it was
    a, b = from_dict(doc, tmp_path), from_dict(inline)
    np.testing.assert_array_equal(a.inputs.motor["arm.body[1]"].values, b.inputs.motor["arm.body[1]"].values)
    for key in ("hub_torque", "hub_force"):
        np.testing.assert_array_equal(getattr(a.inputs, key).values, getattr(b.inputs, key).values)
    (x,), (y,) = a.body_loads, b.body_loads
    np.testing.assert_array_equal(x.profile.values, y.profile.values)
    assert x.F_frame == y.F_frame == "N"


def test_mc_records_the_knots_of_its_csv_files(tmp_path):
    # mc run read a scenario's CSV files relative to the current folder (kanechain run: to the
    # scenario's): "s.toml: input.motor[1].csv: cannot read u.csv", and a campaign that did
    # start recorded only the file's name, so a resume or mc scenario read whatever it held then
    _csv_files(tmp_path)
    (tmp_path / "s.toml").write_text(NOMINAL.replace(HUB, CSV_TABLES + HUB, 1))
    rc, _, err = cli(_mc_run(tmp_path, scenario=tmp_path / "s.toml", runs=1))
    assert rc == 0, err
    for name in ("u.csv", "hub.csv", "load.csv"):
        (tmp_path / name).unlink()
    assert "csv" not in (tmp_path / "out" / "scenario.toml").read_text()
    rc, _, err = cli(["mc", "scenario", tmp_path / "out", "0", "-o", tmp_path / "r0.toml"])
    assert rc == 0, err
    rc, _, err = cli(["mc", "trajectory", tmp_path / "out", "0", "-o", tmp_path / "t0.npz"])
    assert rc == 0, err
    rc, _, err = cli(["run", tmp_path / "r0.toml", "-o", tmp_path / "r0.npz", "-q"])
    assert rc == 0, err
    with np.load(tmp_path / "r0.npz") as again, np.load(tmp_path / "t0.npz") as stored:
        for key in ("theta", "sigma_BN", "omega_BN_B", "u_command"):
            np.testing.assert_array_equal(again[key], stored[key])


def test_a_draw_past_double_precision_is_on_record_not_a_warning(tmp_path, capfd):
    # a local worker showed numpy's RuntimeWarning text (overflow in matmul) on the terminal
    (tmp_path / "d.toml").write_text('[[dispersion]]\nkey = "hub.I_Bc_B"\ndist = "inertia"\n'
                                     'moment_std = 1e308\nmax_angle = 0.1\n')
    rc, _, err = cli(_mc_run(tmp_path, disp=tmp_path / "d.toml", runs=1))
    assert rc == 0, err
    assert err == "kanechain mc: run 0: bad draw: hub.I_Bc_B: contains a non-finite number\n", err
    workers = capfd.readouterr().err    # the worker processes' own standard error
    assert workers == "", workers


@pytest.mark.parametrize("mass, message", [
    ("1e308", "arm.body[1]: its mass, inertia and distance from B overflow double precision"),
    # nothing overflows at 1e20 kg, the kernel still cannot factor it: not called an overflow
    ("100000000000000000000", "(model): the model's mass matrix cannot be formed or factored"),
])
def test_a_mass_the_kernel_cannot_factor_names_why(mass, message, tmp_path):
    (tmp_path / "s.toml").write_text((HUB_ONLY + ARM_BODY_1).replace("mass = 5.0", f"mass = {mass}"))
    refused(["run", tmp_path / "s.toml", "-o", tmp_path / "out.npz", "-q"], tmp_path, f"s.toml: {message}")


def test_the_csv_of_a_run_holds_its_output_bodies(tmp_path):
    # run -o x.csv left out every (K, nb, 3) array of [output] (r_SN_N ... L_hinge_S), silently
    import csv

    out = '[output]\nbodies = "all"\nhinge_loads = true\n'
    (tmp_path / "s.toml").write_text(HUB_ONLY.replace(HUB, out + HUB, 1) + ARM_BODY_1)
    for suffix in ("npz", "csv"):
        rc, _, err = cli(["run", tmp_path / "s.toml", "-o", tmp_path / f"t.{suffix}", "-q"])
        assert rc == 0, err
    header, *rows = list(csv.reader((tmp_path / "t.csv").open()))
    table = np.array(rows, float)
    with np.load(tmp_path / "t.npz") as npz:
        for key in ("r_SN_N", "r_ScN_N", "sigma_SN", "omega_SN_S", "F_hinge_S", "L_hinge_S"):
            got = table[:, [header.index(f"{key}(arm.body[1])[{j}]") for j in (1, 2, 3)]]
            np.testing.assert_array_equal(got, npz[key][:, 0, :])


def test_mc_trajectory_has_the_keys_of_kanechain_run(tmp_path):
    # a scenario with [output]: mc trajectory wrote the file without r_SN_N, r_ScN_N, sigma_SN,
    # omega_SN_S and output_bodies (the store holds the trajectory's own channels only), exit 0
    (tmp_path / "s.toml").write_text(NOMINAL.replace(HUB, '[output]\nbodies = "all"\n' + HUB, 1))
    rc, _, err = cli(_mc_run(tmp_path, scenario=tmp_path / "s.toml", runs=1))
    assert rc == 0, err
    rc, _, err = cli(["mc", "trajectory", tmp_path / "out", "0", "-o", tmp_path / "t0.npz"])
    assert rc == 0 and "has keys the store does not hold (r_SN_N, r_ScN_N" in err, err
    assert cli(["mc", "scenario", tmp_path / "out", "0", "-o", tmp_path / "r0.toml"])[0] == 0
    assert cli(["run", tmp_path / "r0.toml", "-o", tmp_path / "r0.npz", "-q"])[0] == 0
    with np.load(tmp_path / "t0.npz") as got, np.load(tmp_path / "r0.npz") as want:
        assert sorted(got.files) == sorted(want.files)
        for key in want.files:
            if key != "wall_time":
                np.testing.assert_array_equal(got[key], want[key], err_msg=key)
