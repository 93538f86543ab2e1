"""Monte Carlo campaigns end to end (issue 11): the same OUT from 1 and 2
local workers and a Dask LocalCluster, kill-and-resume, the recorded run
reproduced bit for bit by ``kanechain run``, failures on record, bad
dispersion files refused with nothing written."""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kanechain.campaign.store import Store
from kanechain.cli import main
from kanechain.derivation.model import ModelError
from kanechain.derivation.reference import mrp_to_dcm
from kanechain.simulation.trajectory import load as load_trajectory

DATA = Path(__file__).resolve().parent / "data"
SCENARIO = DATA / "mc_tiny.toml"
DISPERSIONS = DATA / "mc_tiny_disp.toml"
RUNS = 6


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def assert_same_folder(a: Path, b: Path) -> None:
    fa, fb = files(a), files(b)
    assert sorted(fa) == sorted(fb)
    different = [k for k in fa if fa[k] != fb[k]]
    assert not different, different


def mc_run(out: Path, *extra, runs=RUNS, disp=DISPERSIONS, scenario=SCENARIO) -> int:
    return main(["mc", "run", str(scenario), "--dispersions", str(disp), "-n", str(runs),
                 "--seed", "7", "-o", str(out), "-q", *extra])


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("mc") / "ref"
    assert mc_run(out, "--workers", "1") == 0
    return out


def test_campaign_layout_and_summary(reference):
    store = Store(reference)
    assert store.done().all()
    rows = (reference / "summary.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert header[:3] == ["run", "status", "hub.mass"]
    assert "hub.omega_BN_B[0]" in header and "arm.body[2].I_Sc_S[0][1]" in header
    assert "final.attitude_error" in header and "final.arm.body[1].theta" in header
    assert len(rows) == RUNS + 1
    assert all(r.split(",")[1] == "ok" for r in rows[1:])
    # every draw differs from the nominal and from the other runs
    values = np.array([store.run_values(i) for i in range(RUNS)])
    assert len({tuple(v) for v in values}) == RUNS
    nominal = tomllib.loads((reference / "scenario.toml").read_text())
    assert nominal == tomllib.loads(SCENARIO.read_text())


def test_resuming_a_finished_campaign_says_so_and_changes_nothing(reference, tmp_path, capsys):
    out = tmp_path / "done"
    shutil.copytree(reference, out)
    capsys.readouterr()
    assert main(["mc", "resume", str(out), "--workers", "1"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        f"kanechain mc: nothing left to run: all {RUNS} runs are stored",
        f"wrote {out} ({RUNS} runs) and {out / 'summary.csv'}"]
    assert_same_folder(reference, out)


def test_same_out_with_two_workers(reference, tmp_path):
    out = tmp_path / "two"
    assert mc_run(out, "--workers", "2") == 0
    assert_same_folder(reference, out)


def test_same_out_on_a_dask_cluster(reference, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        assert mc_run(out, "--scheduler", cluster.scheduler_address) == 0
    assert_same_folder(reference, out)


def test_a_chunk_s_bytes_do_not_depend_on_how_its_runs_were_written(reference, tmp_path):
    """Runs written all at once, or a few at a time in any order and with
    gaps inside a chunk (as after a worker died and its runs went one by
    one): the same files."""
    from kanechain.campaign import worker
    from kanechain.campaign.plan import prepare
    from kanechain.campaign.store import create

    campaign = Store(reference).campaign()
    prepared = prepare(campaign)
    worker.install(campaign)
    results = [worker.run_one(run) for run in range(RUNS)]
    whole = create(tmp_path / "whole", campaign, prepared, per_chunk=4)
    whole.write(results)
    pieces = create(tmp_path / "pieces", campaign, prepared, per_chunk=4)
    written = set()
    for part in ([5, 0, 2], [3], [1, 4]):
        pieces.write([results[i] for i in part])
        written.update(part)
        assert [bool(d) for d in pieces.done()] == [i in written for i in range(RUNS)]
    assert_same_folder(tmp_path / "whole", tmp_path / "pieces")


def test_a_run_s_document_is_the_nominal_with_its_values_put_in(reference):
    """The dispersed document shares the tables no dispersion touches with the
    nominal: it equals a deep copy with every value put in, and building
    runs from it leaves the nominal as it was."""
    import copy

    from kanechain.campaign.draws import draw, scenario_document
    from kanechain.campaign.keys import put
    from kanechain.campaign.plan import prepare
    from kanechain.scenario.loader import from_dict

    campaign = Store(reference).campaign()
    prepared = prepare(campaign)
    for run in range(3):
        values = draw(prepared.dispersions, campaign.seed, run)
        doc = scenario_document(prepared.nominal, prepared.dispersions, values)
        expected = copy.deepcopy(prepared.nominal)
        for disp, value in zip(prepared.dispersions, values):
            put(expected, disp.path, value.tolist())
        assert doc == expected
        from_dict(doc)
    assert prepared.nominal == tomllib.loads(campaign.scenario_toml)


def test_scenario_of_a_run_reproduces_it_bit_for_bit(reference, tmp_path):
    store = Store(reference)
    for run in (0, 4):
        toml = tmp_path / f"run{run}.toml"
        assert main(["mc", "scenario", str(reference), str(run), "-o", str(toml)]) == 0
        doc = tomllib.loads(toml.read_text())
        # the dispersed values are written in, exactly as recorded
        assert doc["hub"]["mass"] == store.run_values(run)[0]
        again = tmp_path / f"run{run}.npz"
        assert main(["run", str(toml), "-o", str(again), "-q"]) == 0
        extracted = tmp_path / f"mc{run}.npz"
        assert main(["mc", "trajectory", str(reference), str(run), "-o", str(extracted)]) == 0
        a, b = np.load(again), np.load(extracted)
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            if key != "wall_time":
                assert a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key]), key


def test_dispersions_are_applied(reference):
    """What the runs integrated carries the recorded values: the initial hub
    attitude and rate, and the spacecraft mass."""
    store = Store(reference)
    cols = store.value_columns
    layout, at = {}, 0
    for name, width in store.channels:
        layout[name] = slice(at, at + width)
        at += width
    for run in range(RUNS):
        v, rows, meta = store.run_values(run), store.run_rows(run), store.run_meta(run)
        val = lambda key: np.array([v[cols.index(f"{key}[{i}]")] for i in range(3)])  # noqa: E731
        assert np.array_equal(rows[0, layout["omega_BN_B"]], val("hub.omega_BN_B"))
        assert np.array_equal(rows[0, layout["sigma_BN"]], val("hub.sigma_BN"))
        assert meta["m_sc"] == pytest.approx(v[cols.index("hub.mass")] + 5.0 + 3.0 + 2.0, rel=1e-14)


def test_trajectory_readable_by_verify_and_plot(reference, tmp_path):
    npz = tmp_path / "r1.npz"
    assert main(["mc", "trajectory", str(reference), "1", "-o", str(npz)]) == 0
    assert main(["verify", str(npz)]) == 0
    assert main(["plot", str(npz), "-o", str(tmp_path / "fig")]) == 0
    assert len(list((tmp_path / "fig").glob("*.png"))) >= 2


def test_keep_and_output_dt_and_trajectory_from_the_record(reference, tmp_path):
    out = tmp_path / "lean"
    assert mc_run(out, "--workers", "1", "--keep", "sigma_BN,theta", "--output-dt", "0.5") == 0
    store = Store(out)
    assert store.channels == [("t", 1), ("sigma_BN", 3), ("theta", 3)]
    assert np.allclose(store.times, [0.0, 0.5, 1.0, 1.5, 2.0])
    assert store.traj.shape == (RUNS, 5, 7)
    # the dispersed values do not depend on the retention
    assert np.array_equal(store.values[:], Store(reference).values[:])
    # a run whose channels were not all kept is integrated again from its record
    npz = tmp_path / "r2.npz"
    assert main(["mc", "trajectory", str(out), "2", "-o", str(npz)]) == 0
    traj = load_trajectory(npz)
    assert np.array_equal(traj.sigma_BN, store.run_rows(2)[:, 1:4])
    assert np.array_equal(traj.theta, store.run_rows(2)[:, 4:])
    full = load_trajectory(_extract(reference, 2, tmp_path))
    assert np.array_equal(traj.theta[-1], full.theta[-1])  # same integration, coarser rows


def _extract(out: Path, run: int, tmp_path: Path) -> Path:
    npz = tmp_path / f"full{run}.npz"
    assert main(["mc", "trajectory", str(out), str(run), "-o", str(npz)]) == 0
    return npz


def test_summary_prints_statistics_and_writes_figures(reference, tmp_path, capsys):
    assert main(["mc", "summary", str(reference), "--plot", str(tmp_path / "figs")]) == 0
    text = capsys.readouterr().out
    assert f"{RUNS} runs, {RUNS} ok" in text
    assert "final.attitude_error" in text and "worst 5 runs" in text and "hub.mass = " in text
    names = sorted(p.name for p in (tmp_path / "figs").glob("*.png"))
    assert names == ["mc_dispersed_histograms.png", "mc_final_histograms.png", "mc_hinges.png",
                     "mc_hub.png"]


# -- failures on record ------------------------------------------------------

def test_bad_draws_and_diverging_runs_are_recorded(tmp_path, capsys):
    disp = tmp_path / "wild.toml"
    disp.write_text('[[dispersion]]\nkey = "hub.mass"\ndist = "normal"\nstd = 150.0\n\n'
                    '[[dispersion]]\nkey = "arm.body[1].k"\ndist = "uniform"\nlow = 1.0\nhigh = 1e12\n')
    out = tmp_path / "wild"
    assert mc_run(out, "--workers", "1", disp=disp, runs=8) == 0
    store = Store(out)
    status = [store.run_meta(i)["status"] for i in range(8)]
    bad = [i for i, s in enumerate(status) if s.startswith("bad draw: hub.mass: must be > 0")]
    diverged = [i for i, s in enumerate(status) if s.startswith("integration failed: ") and "at t = " in s]
    assert bad and diverged, status
    masses = store.values[:, 0]
    assert all(masses[i] <= 0.0 for i in bad)
    err = capsys.readouterr().err
    assert f"run {bad[0]}: bad draw: hub.mass" in err
    with open(out / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[bad[0]]["status"].startswith("bad draw: hub.mass: must be > 0")
    assert rows[bad[0]]["final.attitude_error"] == ""
    assert float(rows[bad[0]]["hub.mass"]) == masses[bad[0]]


# -- kill and resume ---------------------------------------------------------

def slow(duration: float) -> str:
    return SCENARIO.read_text().replace("duration = 2.0", f"duration = {duration}")


def _driver(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "kanechain.cli", "mc", *args], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)


def _workers_of(pid: int) -> list[int]:
    """The pool worker processes of a driver."""
    children = [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    # (forked workers have the driver's command line; multiprocessing's
    # resource tracker, where there is one, is no worker)
    return [c for c in children if b"resource_tracker" not in Path(f"/proc/{c}/cmdline").read_bytes()]


def _group(pgid: int) -> dict[int, str]:
    """The live (not zombie) processes of a process group, with their command lines."""
    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmd = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, IndexError):
            continue  # ended meanwhile
        if int(fields[2]) == pgid and fields[0] != "Z":
            out[int(stat.parent.name)] = cmd
    return out


def _group_after(pgid: int, timeout: float) -> dict[int, str]:
    """What is left of a process group after ``timeout`` seconds at most."""
    deadline = time.monotonic() + timeout
    while (left := _group(pgid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


def _kill_when(proc, out: Path, runs_done: int, victim="driver") -> list[int]:
    """Kill the driver (SIGKILL; it must take every process it started with
    it) or one of its workers once ``runs_done`` runs are stored; the
    workers the driver had then."""
    deadline = time.monotonic() + 120
    store = None  # opened once: the folder appears complete (renamed into place)
    while store is None or int(store.done().sum()) < runs_done:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline
        if store is None and (out / "campaign.toml").exists():
            store = Store(out)
        time.sleep(0.005)
    if victim == "driver":
        workers = _workers_of(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        survivors = _group_after(proc.pid, timeout=30)
        if survivors:  # ours: end them before failing
            os.killpg(proc.pid, signal.SIGKILL)
        assert not survivors, f"outlived their driver: {survivors}"
        return workers
    else:
        workers = _workers_of(proc.pid)
        os.kill(workers[0], signal.SIGKILL)
        return workers


def _slow_campaign(tmp_path, runs: int, seed: int, per_chunk: int, duration: float = 30.0):
    """A scenario whose runs take long enough to be caught mid-campaign, the
    arguments of a campaign of it (``per_chunk`` runs a store chunk and a
    task), and that campaign run uninterrupted."""
    scenario = tmp_path / "slow.toml"
    scenario.write_text(slow(duration))
    args = [str(scenario), "-n", str(runs), "--seed", str(seed), "--dispersions", str(DISPERSIONS),
            "--runs-per-chunk", str(per_chunk)]
    ref = tmp_path / "ref"
    assert main(["mc", "run", *args, "-o", str(ref), "--workers", "2", "-q"]) == 0
    return args, ref


def test_killed_driver_resumes_to_the_same_out(tmp_path):
    args, ref = _slow_campaign(tmp_path, 16, 3, per_chunk=3)  # chunks of 3 runs, the last of 1
    out = tmp_path / "out"
    proc = _driver(["run", *args, "-o", str(out), "--workers", "2", "-q"], tmp_path)
    _kill_when(proc, out, 0)  # as soon as the store exists
    assert not Store(out).done().any()
    proc = _driver(["resume", str(out), "--workers", "2", "-q"], tmp_path)
    # a third of the way: both workers are running batches, and end with the driver
    assert len(_kill_when(proc, out, 5)) == 2
    assert 5 <= Store(out).done().sum() < 16 and not (out / "summary.csv").exists()
    assert main(["mc", "resume", str(out), "--workers", "1", "-q"]) == 0
    assert_same_folder(ref, out)


def test_killed_worker_does_not_lose_or_repeat_runs(tmp_path):
    args, ref = _slow_campaign(tmp_path, 8, 5, per_chunk=2)
    out = tmp_path / "out"
    proc = _driver(["run", *args, "-o", str(out), "--workers", "2"], tmp_path)
    _kill_when(proc, out, 2, victim="worker")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err.decode()
    assert "a worker process died" in err.decode()
    assert_same_folder(ref, out)


def test_killed_dask_worker_does_not_lose_or_repeat_runs(tmp_path):
    """A Dask worker process SIGKILLed while it holds a batch: the scheduler
    gives the batch to a worker again (its nanny restarts the dead one) and
    the finished OUT equals the uninterrupted campaign's.  The worker kills
    itself as the third batch begins executing (``KillAtStart``), after two
    batches have started: a test that polled the cluster from outside and
    then killed had to hit a window of the campaign's last few runs (two
    runs of 20 ms a batch here), and under load missed it."""
    from distributed import Client, LocalCluster

    from tests.support.dask_faults import KillAtStart, starts

    args, ref = _slow_campaign(tmp_path, 12, 11, per_chunk=2, duration=2.0)
    out, record = tmp_path / "out", tmp_path / "starts"
    record.mkdir()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.register_plugin(KillAtStart(str(record), "kanechain-mc-", at=2))
        before = set(client.run(os.getpid).values())
        proc = _driver(["run", *args, "-o", str(out), "--scheduler", cluster.scheduler_address, "-q"],
                       tmp_path)
        _, err = proc.communicate(timeout=300)
        client.wait_for_workers(2, timeout=120)
        after = set(client.run(os.getpid).values())
    assert proc.returncode == 0, err.decode()
    runs = starts(record)
    assert [n for n, _, _ in runs] == list(range(len(runs)))
    _, killed, pid = runs[2]
    # the killed worker was one of the cluster's, it is gone, and its batch ran
    # again, to the end, on another worker process
    assert pid in before and pid not in after
    again = [p for _, key, p in runs[3:] if key == killed]
    assert again and pid not in again
    # all 6 batches ran (one that had finished on the killed worker and was
    # not fetched yet runs again too: its result died with the worker)
    assert len({key for _, key, _ in runs}) == 6, runs
    assert all(Store(out).run_meta(i)["status"] == "ok" for i in range(12))
    assert_same_folder(ref, out)


def _run_dask_cancelling(reference: Path, out: Path) -> list:
    """run_dask on a fresh copy of ``reference``'s campaign, with a second
    client force-cancelling every task in flight as the first batch is stored
    (what the scheduler does to a client whose connection broke: seen under
    load as FutureCancelledError 'already forgotten', which ended the
    campaign with a traceback).  The keys it cancelled."""
    from distributed import Client, Future, LocalCluster

    from kanechain.campaign import executor
    from kanechain.campaign.plan import prepare
    from kanechain.campaign.store import create

    done = Store(reference)
    campaign = done.campaign()
    prepared = prepare(campaign)
    store = create(out, campaign, prepared, done.per_chunk)
    cancelled: list = []
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, \
            Client(cluster) as client, Client(cluster) as other:
        def on_done(outcomes):
            if not cancelled:
                keys = [k for k in client.futures if str(k).startswith("kanechain-mc-")]
                other.cancel([Future(k, other) for k in keys], force=True)
                cancelled.extend(keys)
        executor.run_dask(prepared, store, store.batches(range(store.runs)), client, on_done)
    store.write_summary()
    return cancelled


def test_cancelled_dask_tasks_are_submitted_again(reference, tmp_path):
    out = tmp_path / "out"
    cancelled = _run_dask_cancelling(reference, out)
    assert cancelled  # the batch in flight beside the stored one
    assert_same_folder(reference, out)


def test_a_task_cancelled_too_often_stops_the_campaign_in_one_line(reference, tmp_path,
                                                                   monkeypatch):
    """(and shows that the test above went through the cancellation)"""
    from kanechain.campaign import executor

    monkeypatch.setattr(executor, "MAX_CANCELLED", 0)
    with pytest.raises(ModelError, match=r"--scheduler: the cluster cancelled the task of runs? "
                                         r"\d+(-\d+)? 1 times \(.*\); the finished runs are kept "
                                         r"\(kanechain mc resume .*out\)"):
        _run_dask_cancelling(reference, tmp_path / "out")


# -- bad input: exit 2, one line, nothing written ----------------------------

GOOD = '[[dispersion]]\nkey = "hub.mass"\ndist = "normal"\nstd = 1.0\n'
MALFORMED = {
    "not toml": ("[[dispersion]\n", "not valid TOML"),
    "no entries": ("x = 1\n", "x: unknown key"),
    "empty": ("", "expected one or more [[dispersion]]"),
    "unknown key": ('[[dispersion]]\nkey = "hub.masss"\ndist = "normal"\nstd = 1.0\n',
                    "dispersion[1] (hub.masss): key: hub: no key 'masss'"),
    "unknown effector": ('[[dispersion]]\nkey = "boom.k"\ndist = "normal"\nstd = 1.0\n',
                         "'boom' is neither a table nor an effector"),
    "body out of range": ('[[dispersion]]\nkey = "arm.body[3].k"\ndist = "normal"\nstd = 1.0\n',
                          "body[3]: there are 2"),
    "absent key": ('[[dispersion]]\nkey = "arm.body[1].theta"\ndist = "normal"\nstd = 1.0\n',
                   "no key 'theta' in the scenario file"),
    "not numeric": ('[[dispersion]]\nkey = "hub.controller.type"\ndist = "normal"\nstd = 1.0\n',
                    "not numeric"),
    "simulation": ('[[dispersion]]\nkey = "simulation.dt"\ndist = "normal"\nstd = 1.0\n',
                   "[simulation] cannot be dispersed"),
    "table": ('[[dispersion]]\nkey = "hub.controller"\ndist = "normal"\nstd = 1.0\n',
              "names a table"),
    "unknown dist": ('[[dispersion]]\nkey = "hub.mass"\ndist = "gauss"\nstd = 1.0\n',
                     "dist: expected one of"),
    "missing parameter": ('[[dispersion]]\nkey = "hub.mass"\ndist = "uniform"\nlow = 1.0\n',
                          "high: missing"),
    "unknown parameter": ('[[dispersion]]\nkey = "hub.mass"\ndist = "normal"\nstd = 1.0\nlo = 2\n',
                          "lo: unknown parameter"),
    "negative std": ('[[dispersion]]\nkey = "hub.mass"\ndist = "normal"\nstd = -1.0\n',
                     "std: must be >= 0"),
    "low above high": ('[[dispersion]]\nkey = "hub.mass"\ndist = "uniform"\nlow = 2.0\nhigh = 1.0\n',
                       "low: must be below high"),
    "wrong length": ('[[dispersion]]\nkey = "hub.omega_BN_B"\ndist = "normal"\nstd = [1.0, 2.0]\n',
                     "std: expected 1 or 3 numbers"),
    "attitude of a rate": ('[[dispersion]]\nkey = "hub.omega_BN_B"\ndist = "attitude"\n'
                           'max_angle = 0.1\n', "attitude applies to an MRP"),
    "angle too large": ('[[dispersion]]\nkey = "hub.sigma_BN"\ndist = "attitude"\nmax_angle = 4.0\n',
                        "max_angle: must be in (0, pi]"),
    "inertia of a vector": ('[[dispersion]]\nkey = "hub.r_BcB_B"\ndist = "inertia"\n'
                            'moment_std = 0.1\nmax_angle = 0.1\n', "inertia applies to an inertia"),
    "normal on a matrix": ('[[dispersion]]\nkey = "hub.I_Bc_B"\ndist = "normal"\nstd = 1.0\n',
                           "does not apply to a 3x3 matrix"),
    "cone of zero": ('[[dispersion]]\nkey = "hub.controller.sigma_RN"\ndist = "cone"\n'
                     'max_angle = 0.1\n', "needs a nonzero nominal vector"),
    "lognormal of a negative": ('[[dispersion]]\nkey = "hub.omega_BN_B"\ndist = "lognormal"\n'
                                'sigma = 0.1\n', "strictly positive median"),
    "twice": (GOOD + "\n" + GOOD, "dispersion[2] (hub.mass): key: already dispersed"),
    "string parameter": ('[[dispersion]]\nkey = "rw.mass"\ndist = "normal"\nstd = 1.0\n'
                      '[[dispersion]]\nkey = "hub.mass"\ndist = "normal"\nstd = "1"\n',
                      "dispersion[2] (hub.mass): std: expected a number"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_dispersion_file_exits_2_and_writes_nothing(case, tmp_path, capsys):
    text, expected = MALFORMED[case]
    disp = tmp_path / "disp.toml"
    disp.write_text(text)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert mc_run(tmp_path / "out", "--workers", "1", disp=disp) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("kanechain: disp.toml: "), err
    assert expected in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_key_that_takes_no_real_value_is_refused(tmp_path, capsys):
    scenario = tmp_path / "panel.toml"
    scenario.write_text(SCENARIO.read_text() + '\n[[effector]]\ntype = "flexible_panel"\nname = "p"\n'
                        'length = 4.0\nwidth = 1.0\nthickness = 0.1\nmass = 10.0\nn_subpanels = 2\n'
                        'r_HB_B = [0.0, 1.0, 0.0]\nk_bending = 10.0\n')
    disp = tmp_path / "disp.toml"
    disp.write_text('[[dispersion]]\nkey = "p.n_subpanels"\ndist = "normal"\nstd = 1.0\n')
    assert mc_run(tmp_path / "out", "--workers", "1", disp=disp, scenario=scenario) == 2
    assert "p.n_subpanels): key: does not take a real value" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, expected", [
    (["-n", "0"], "-n: must be >= 1"),
    (["--seed", "-1"], "--seed: must be >= 0"),
    (["--workers", "0"], "--workers: must be >= 1"),
    (["--runs-per-chunk", "0"], "--runs-per-chunk: must be >= 1"),
    (["--keep", "theta,nope"], "--keep: no trajectory channel 'nope'"),
    (["--output-dt", "0.015"], "--output-dt: 0.015 is not a multiple of dt"),
    (["--scheduler", "tcp://127.0.0.1:notaport"], "--scheduler: cannot connect"),
    (["--scheduler", "cluster.json"], "--scheduler: cluster.json: no such scheduler file"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "give --workers (local) or"),
])
def test_bad_arguments_exit_2_and_write_nothing(args, expected, tmp_path, capsys):
    assert mc_run(tmp_path / "out", *args) == 2  # argparse keeps the last -n / --seed
    err = capsys.readouterr().err.strip()
    assert expected in err and err.count("\n") == 0, err
    assert list(tmp_path.iterdir()) == []


def test_existing_out_and_bad_run_numbers(reference, tmp_path, capsys):
    assert mc_run(reference, "--workers", "1") == 2
    assert "exists (to finish a campaign there: kanechain mc resume" in capsys.readouterr().err
    assert main(["mc", "scenario", str(reference), str(RUNS), "-o", str(tmp_path / "x.toml")]) == 2
    assert f"no run {RUNS}" in capsys.readouterr().err
    assert main(["mc", "resume", str(tmp_path)]) == 2
    assert "not a campaign folder" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_attitude_draws_stay_within_their_bound(reference):
    """On record: every dispersed hub attitude is within 0.2 rad of the nominal."""
    
    store = Store(reference)
    cols = store.value_columns
    nominal = mrp_to_dcm(np.array([0.1, -0.05, 0.2]))
    for run in range(RUNS):
        v = store.run_values(run)
        sigma = np.array([v[cols.index(f"hub.sigma_BN[{i}]")] for i in range(3)])
        angle = Rotation.from_matrix((mrp_to_dcm(sigma) @ nominal.T).T).magnitude()
        assert 0.0 < angle <= 0.2


def test_a_campaign_needs_no_scipy(tmp_path):
    """SciPy is an optional extra (modes): the driver and a worker's run,
    truncated normals and attitudes included, work without it."""
    code = f"""
import sys
sys.modules["scipy"] = None
from kanechain.cli import main
from kanechain.derivation.model import ModelError
from kanechain.campaign import worker
from kanechain.campaign.store import Store
out = {str(tmp_path / "out")!r}
assert main(["mc", "run", {str(SCENARIO)!r}, "--dispersions", {str(DISPERSIONS)!r}, "-n", "2",
             "--seed", "7", "-o", out, "--workers", "1", "-q"]) == 0
worker.install(Store(out).campaign())
assert worker.run_one(1).status == "ok"
assert "scipy" not in [m.split(".")[0] for m in sys.modules if sys.modules[m] is not None]
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("n", range(1, 13))
def test_every_column_of_the_hinge_figure_shows_its_time_axis(n):
    """Below the lowest panel of each column (above an empty slot of the
    last row too, where sharex had hidden it) the time axis has its label
    and tick labels; the panels above another panel have none."""
    from kanechain.analysis.plotting import pyplot
    from kanechain.campaign.figures import _grid, time_axes

    rows, cols = _grid(n)
    fig, axes = pyplot().subplots(rows, cols, sharex=True, squeeze=False)
    time_axes(axes, n)
    fig.canvas.draw()
    for j, ax in enumerate(axes.flat):
        assert ax.get_visible() == (j < n)
        if j < n:
            lowest = j + cols >= n
            labels = [t.get_text() for t in ax.get_xticklabels() if t.get_visible()]
            assert (ax.get_xlabel() == "t (s)") == lowest, (n, j)
            assert bool(labels) and all(labels) if lowest else not any(labels), (n, j, labels)
    pyplot().close(fig)
