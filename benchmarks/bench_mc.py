"""Monte Carlo campaign throughput (issue 11): ``kanechain mc run`` against
Basilisk's own Monte Carlo ``Controller`` on the paper's flexible panel
(``scenarios/flexible_panel.toml``: 5 subpanels, 10 DOF, MRP feedback to an
inertial target, 600 s at dt = 0.1 s, RK4), with the same dispersions (hinge
k and c of bending and torsion, panel mass, initial hub attitude and rate,
each normal about its nominal), the same number of worker processes and the
same channels retained at 1 s (hub sigma_BN and omega_BN_B, every hinge
angle).

    python -m benchmarks.bench_mc                      # 200 runs, 1 and 2 workers
    python -m benchmarks.bench_mc --runs 4 --no-save   # a quick correctness pass

First, what two workers can gain on this machine at all
(``benchmarks/concurrency.py``): one plain run of the panel in a process of
its own against two at the same moment, rows ``"impl": "plain-run"``; their
runs/s with 2 over 1 is the ceiling of the campaign's 2-worker scaling.

Basilisk side: a ``SimBaseClass`` with Spacecraft, one
SpinningBodyNDOFStateEffector (the bodies kanechain's ``flexible_panel``
builds), point-mass gravity, and Basilisk's FSW chain simpleNav ->
inertial3D -> attTrackingError -> mrpFeedback (Ki = -1: no integral) ->
extForceTorque, all in one task at dt.  The hub attitude and rate are
dispersed on their nested paths (``scObject.hub.sigma_BNInit``); a spinning
body's k, c and mass have setters only, so they are dispersed on proxy
attributes of the simulation that the execution function applies, as a
Basilisk user does.  The gains follow kanechain's ``T``/``xi`` rule from the
run's own (dispersed) inertia.

Both tools are checked to have applied the dispersions: kanechain's record
against the model it built (hinge k, c, masses) and the run's initial
state; Basilisk's drawn values (its archived parameters) against what its
objects hold after the run (read back through the getters) and the
retained initial state; and Basilisk's runs against kanechain integrating
the same drawn values, whose hinge-angle difference must be far below the
run-to-run spread.

kanechain's campaigns run 5 times for each worker count, the counts
interleaved, and its rows hold the median (``--rounds``): one campaign of
200 panel runs takes 3-6 s, where this shared machine's speed drifts by
20 %; Basilisk's take minutes each and run once.

Rows ``{"benchmark": "mc", "impl": "kanechain-mc" | "basilisk-mc",
"workers": K, "runs": N, "runs_per_s": x}`` are merged into
``benchmarks/results.json``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from kanechain.campaign import worker
from kanechain.campaign.draws import scenario_document, unflatten
from kanechain.campaign.plan import prepare
from kanechain.campaign.store import Store, runs_per_chunk
from kanechain.cli import main as kanechain_main
from kanechain.components import flexible_panel
from kanechain.derivation.model import Hub, Model
from kanechain.scenario.controller import MrpPD
from kanechain.scenario.loader import from_dict
from kanechain.scenario.orbit import Orbit
from kanechain.simulation.integrate import run as integrate
from tests.support.basilisk_model import set_spinning_body

from . import concurrency
from .results_io import not_written_because, save_rows

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "flexible_panel.toml"
DOC = tomllib.loads(SCENARIO.read_text())
PANEL = DOC["effector"][0]
HUB = DOC["hub"]
DT, DURATION, OUTPUT_DT = (DOC["simulation"][k] for k in ("dt", "duration", "output_dt"))

# (scenario key, Basilisk path, nominal, std): normal about the nominal in both tools
SCALARS = [
    ("panel.k_bending", "k_bending", PANEL["k_bending"], 40.0),
    ("panel.c_bending", "c_bending", PANEL["c_bending"], 8.0),
    ("panel.k_torsion", "k_torsion", PANEL["k_torsion"], 2.0),
    ("panel.c_torsion", "c_torsion", PANEL["c_torsion"], 1.0),
    ("panel.mass", "panel_mass", PANEL["mass"], 5.0),
]
VECTORS = [
    ("hub.sigma_BN", "scObject.hub.sigma_BNInit", HUB["sigma_BN"], [0.02, 0.02, 0.02]),
    ("hub.omega_BN_B", "scObject.hub.omega_BN_BInit", HUB["omega_BN_B"], [1e-3, 1e-3, 1e-3]),
]
NS = 1_000_000_000


def dispersion_file() -> str:
    out = []
    for key, _, _, std in SCALARS + VECTORS:
        out.append(f'[[dispersion]]\nkey = "{key}"\ndist = "normal"\nstd = {json.dumps(std)}\n')
    return "\n".join(out)


# -- kanechain ---------------------------------------------------------------

def kanechain_campaign(folder: Path, runs: int, workers: int, round_: int = 0) -> tuple[float, Path]:
    disp = folder / "dispersions.toml"
    disp.write_text(dispersion_file())
    out = folder / f"kanechain_{workers}_{round_}"
    start = time.perf_counter()
    rc = kanechain_main(["mc", "run", str(SCENARIO), "--dispersions", str(disp), "-n", str(runs),
                         "--seed", "1", "-o", str(out), "--workers", str(workers), "-q",
                         "--keep", "sigma_BN,omega_BN_B,theta"])
    wall = time.perf_counter() - start
    if rc != 0:
        raise SystemExit(f"bench_mc: kanechain mc run exited {rc}")
    return wall, out


def panel_chain(values: dict):
    """kanechain's flexible panel with the given panel values (the nominal elsewhere)."""
    kw = {k: PANEL[k] for k in ("length", "width", "thickness", "mass", "n_subpanels", "r_HB_B",
                                "k_bending", "c_bending", "k_torsion", "c_torsion")}
    kw.update(values)
    return flexible_panel(PANEL["name"], **kw)


def check_kanechain(out: Path, runs) -> None:
    """The record against what was built and integrated: each recorded panel
    value is in the run's model, the recorded attitude and rate are its
    initial state."""
    store = Store(out)
    prepared = prepare(store.campaign())
    cols = store.value_columns
    for run in runs:
        v = store.run_values(run)
        model = from_dict(scenario_document(prepared.nominal, prepared.dispersions,
                                            unflatten(prepared.dispersions, v))).model
        bodies = model.chains[0].bodies
        bending, torsion = bodies[0::2], bodies[1::2]
        assert all(b.hinge.k == v[cols.index("panel.k_bending")] for b in bending)
        assert all(b.hinge.c == v[cols.index("panel.c_bending")] for b in bending)
        assert all(b.hinge.k == v[cols.index("panel.k_torsion")] for b in torsion)
        assert all(b.hinge.c == v[cols.index("panel.c_torsion")] for b in torsion)
        assert np.isclose(sum(b.mass for b in bodies), v[cols.index("panel.mass")], rtol=1e-14)
        rows = store.run_rows(run)
        for key, at in (("hub.sigma_BN", 1), ("hub.omega_BN_B", 4)):
            assert np.array_equal(rows[0, at:at + 3], [v[cols.index(f"{key}[{i}]")] for i in range(3)])


# -- Basilisk ----------------------------------------------------------------

def _col(v) -> list:
    return [[float(x)] for x in v]


def create_sim():
    """The Controller's simulation creation function: the nominal panel, not
    yet initialized (the dispersions are applied to it first)."""
    from Basilisk.architecture import messaging
    from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpFeedback
    from Basilisk.simulation import (extForceTorque, gravityEffector, simpleNav, spacecraft,
                                     spinningBodyNDOFStateEffector)
    from Basilisk.utilities import SimulationBaseClass

    sim = SimulationBaseClass.SimBaseClass()
    sim.SetProgressBar(False)
    proc = sim.CreateNewProcess("process")
    dt_ns = int(round(DT * NS))
    proc.addTask(sim.CreateNewTask("task", dt_ns))

    sc = spacecraft.Spacecraft()
    sc.ModelTag = "panel_spacecraft"
    sc.hub.mHub = HUB["mass"]
    sc.hub.IHubPntBc_B = HUB["I_Bc_B"]
    sc.hub.r_BcB_B = _col(HUB["r_BcB_B"])
    sc.hub.sigma_BNInit = _col(HUB["sigma_BN"])
    sc.hub.omega_BN_BInit = _col(HUB["omega_BN_B"])
    o = DOC["hub"]["orbit"]
    r_CN, v_CN = Orbit(a=o["a"], e=o["e"], i=o["i"], raan=o["raan"], argp=o["argp"],
                       f=o["f"]).state(DOC["gravity"]["mu"])
    sc.hub.r_CN_NInit = _col(r_CN)
    sc.hub.v_CN_NInit = _col(v_CN)

    eff = spinningBodyNDOFStateEffector.SpinningBodyNDOFStateEffector()
    eff.ModelTag = "panel"
    for body in panel_chain({}).bodies:
        sb = spinningBodyNDOFStateEffector.SpinningBody()
        set_spinning_body(sb, body)
        eff.addSpinningBody(sb)
    sc.addStateEffector(eff)

    grav = gravityEffector.GravBodyData()
    grav.planetName = "earth"
    grav.mu = DOC["gravity"]["mu"]
    grav.isCentralBody = True
    sc.gravField.gravBodies = spacecraft.GravBodyVector([grav])

    nav = simpleNav.SimpleNav()
    nav.ModelTag = "nav"
    nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
    ref = inertial3D.inertial3D()
    ref.ModelTag = "reference"
    ref.sigma_R0N = HUB["controller"]["sigma_RN"]
    err = attTrackingError.attTrackingError()
    err.ModelTag = "error"
    err.attNavInMsg.subscribeTo(nav.attOutMsg)
    err.attRefInMsg.subscribeTo(ref.attRefOutMsg)
    ctrl = mrpFeedback.mrpFeedback()
    ctrl.ModelTag = "mrpFeedback"
    ctrl.guidInMsg.subscribeTo(err.attGuidOutMsg)
    ctrl.Ki = -1.0  # no integral term: kanechain's MRP PD
    ext = extForceTorque.ExtForceTorque()
    ext.ModelTag = "control_torque"
    ext.cmdTorqueInMsg.subscribeTo(ctrl.cmdTorqueOutMsg)
    sc.addDynamicEffector(ext)

    for model in (sc, eff, ext, nav, ref, err, ctrl):
        sim.AddModelToTask("task", model)

    sim.msgRecList = {"scState": sc.scStateOutMsg.recorder(int(OUTPUT_DT * NS))}
    for i in range(len(panel_chain({}).bodies)):
        sim.msgRecList[f"body{i}"] = eff.spinningBodyOutMsgs[i].recorder(int(OUTPUT_DT * NS))
    for rec in sim.msgRecList.values():
        sim.AddModelToTask("task", rec)

    # what the execution function needs, and the proxies the dispersions set
    sim.scObject, sim.effector, sim.control, sim.messaging = sc, eff, ctrl, messaging
    for _, proxy, nominal, _ in SCALARS:
        setattr(sim, proxy, nominal)
    return sim


def execute_sim(sim) -> None:
    """The Controller's execution function: apply the proxies (rebuilding
    the bodies exactly as kanechain's flexible_panel does for these values),
    the gains and the vehicle configuration, then run 600 s."""
    values = {k.split(".")[1]: float(getattr(sim, proxy)) for k, proxy, _, _ in SCALARS}
    chain = panel_chain(values)
    for i, body in enumerate(chain.bodies):
        set_spinning_body(sim.effector.getSpinningBody(i), body)
    model = Model(Hub(HUB["mass"], HUB["I_Bc_B"], HUB["r_BcB_B"]), [chain])
    c = HUB["controller"]
    sim.control.K, sim.control.P = MrpPD(sigma_RN=c["sigma_RN"], T=c["T"], xi=c["xi"]).gains(model)
    config = sim.messaging.VehicleConfigMsgPayload()
    config.ISCPntB_B = [float(x) for x in np.asarray(HUB["I_Bc_B"]).reshape(-1)]
    sim.config_msg = sim.messaging.VehicleConfigMsg().write(config)
    sim.control.vehConfigInMsg.subscribeTo(sim.config_msg)
    sim.InitializeSimulation()
    sim.ConfigureStopTime(int(round(DURATION * NS)))
    sim.ExecuteSimulation()


def applied_values(sim) -> dict:
    """Retained with each run: what the Basilisk objects hold after it."""
    bodies = [sim.effector.getSpinningBody(i) for i in range(len(sim.msgRecList) - 1)]
    return {"k": [b.getK() for b in bodies], "c": [b.getC() for b in bodies],
            "mass": [b.getMass() for b in bodies]}


def basilisk_campaign(folder: Path, runs: int, workers: int):
    from Basilisk.utilities.MonteCarlo.Controller import Controller
    from Basilisk.utilities.MonteCarlo.Dispersions import NormalDispersion, NormalVectorCartDispersion
    from Basilisk.utilities.MonteCarlo.RetentionPolicy import RetentionPolicy

    mc = Controller()
    mc.setSimulationFunction(create_sim)
    mc.setExecutionFunction(execute_sim)
    mc.setExecutionCount(runs)
    mc.setArchiveDir(str(folder / f"basilisk_{workers}"))
    mc.setShouldDisperseSeeds(False)
    mc.setThreadCount(workers)
    mc.setVerbose(False)
    mc.setShowProgressBar(False)
    for _, proxy, nominal, std in SCALARS:
        mc.addDispersion(NormalDispersion(proxy, mean=nominal, stdDeviation=std))
    for _, path, nominal, std in VECTORS:
        mc.addDispersion(NormalVectorCartDispersion(path, mean=list(map(float, nominal)),
                                                    stdDeviation=list(std)))
    policy = RetentionPolicy(rate=int(OUTPUT_DT * NS))
    policy.addMessageLog("scState", ["sigma_BN", "omega_BN_B"])
    for i in range(len(panel_chain({}).bodies)):
        policy.addMessageLog(f"body{i}", ["theta"])
    policy.addRetentionFunction(applied_values)
    mc.addRetentionPolicy(policy)
    start = time.perf_counter()
    failed = mc.executeSimulations()
    wall = time.perf_counter() - start
    if failed:
        raise SystemExit(f"bench_mc: Basilisk runs failed: {failed}")
    return wall, mc


def _parameter(params: dict, name: str):
    value = params[name]
    return json.loads(value) if isinstance(value, str) else value


def check_basilisk(mc, runs) -> dict:
    """Basilisk's drawn values against what its objects held and its runs'
    initial state; then each run against kanechain integrating the same
    values: the largest hinge-angle difference and the spread across runs."""
    diffs, finals = [], []
    for run in runs:
        params, data = mc.getParameters(run), mc.getRetainedData(run)
        drawn = {proxy: float(_parameter(params, proxy)) for _, proxy, _, _ in SCALARS}
        held = data["custom"]
        assert np.allclose(held["k"][0::2], drawn["k_bending"], rtol=0, atol=0)
        assert np.allclose(held["c"][0::2], drawn["c_bending"], rtol=0, atol=0)
        assert np.allclose(held["k"][1::2], drawn["k_torsion"], rtol=0, atol=0)
        assert np.allclose(held["c"][1::2], drawn["c_torsion"], rtol=0, atol=0)
        assert np.isclose(sum(held["mass"]), drawn["panel_mass"], rtol=1e-14)
        vectors = {key: np.ravel(_parameter(params, path)).astype(float) for key, path, _, _ in VECTORS}
        msgs = data["messages"]
        assert np.allclose(msgs["scState.sigma_BN"][0, 1:], vectors["hub.sigma_BN"], rtol=0, atol=1e-15)
        assert np.allclose(msgs["scState.omega_BN_B"][0, 1:], vectors["hub.omega_BN_B"], rtol=0, atol=1e-15)
        theta_bsk = np.column_stack([msgs[f"body{i}.theta"][:, 1] for i in range(10)])
        doc = json.loads(json.dumps(DOC))
        for key, proxy, _, _ in SCALARS:
            doc["effector"][0][key.split(".")[1]] = drawn[proxy]
        doc["hub"]["sigma_BN"] = vectors["hub.sigma_BN"].tolist()
        doc["hub"]["omega_BN_B"] = vectors["hub.omega_BN_B"].tolist()
        theta_kc = integrate(from_dict(doc)).theta
        n = min(len(theta_kc), len(theta_bsk))
        diffs.append(float(np.max(np.abs(theta_kc[:n] - theta_bsk[:n]))))
        finals.append(theta_kc[:n])
    spread = float(np.max(np.ptp(np.array(finals), axis=0))) if len(finals) > 1 else float("nan")
    worst = max(diffs)
    if len(finals) > 1 and not worst < 0.1 * spread:
        raise SystemExit(f"bench_mc: Basilisk and kanechain hinge angles differ by {worst:.3g} rad, "
                         f"not far below the run-to-run spread {spread:.3g} rad")
    return {"max_theta_difference_rad": worst, "theta_spread_across_runs_rad": spread}


# -- the benchmark -----------------------------------------------------------

def per_run_cost(out: Path, batches: int = 5) -> dict:
    """A run's cost in the worker beyond its integration, seconds, timed in
    this process on finished chunks of a campaign (run again: the store gets
    the same bytes).  Chunk 0 warms up; then each of the next ``batches``
    chunks is one timed batch, as ``worker.run_batch`` runs it: every run's
    ``worker.run_one`` (draws, the dispersed scenario and its checks, the
    loop's set-up, the integration, the trajectory and the figures of merit),
    then the chunk's writes (``Store.write``).  Distinct runs each batch: the
    model checks remember the values they passed, and a repeated run would
    find its own.  The integration is the loop's own time (``wall_time``) of
    the same runs integrated again.  Medians over the batches of each batch's
    per-run figures."""
    store = Store(out)
    campaign = store.campaign()
    worker.install(campaign, str(out))
    prepared = prepare(campaign)
    chunks = store.batches(range(store.runs))
    worker.run_batch(chunks[0])
    rows = []
    for batch in chunks[1:1 + batches]:
        start = time.perf_counter()
        results = [worker.run_one(run) for run in batch]
        ran = time.perf_counter()
        store.write(results)
        end = time.perf_counter()
        loop = [integrate(from_dict(scenario_document(prepared.nominal, prepared.dispersions,
                                                      unflatten(prepared.dispersions, store.run_values(run))))).wall_time
                for run in batch]
        n = len(batch)
        rows.append(((end - start) / n, float(np.mean(loop)), (end - ran) / n))
    whole, integration, writes = (float(np.median([r[k] for r in rows])) for k in range(3))
    overhead = float(np.median([r[0] - r[1] for r in rows]))
    return {"integration_s": integration, "worker_s_per_run": whole,
            "overhead_ms_per_run": overhead * 1e3, "writes_ms_per_run": writes * 1e3,
            "timed_batches": len(rows), "runs_per_batch": len(chunks[1]) if len(chunks) > 1 else 0}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--check", type=int, default=4, help="runs checked for applied dispersions")
    p.add_argument("--no-save", action="store_true", help="do not write benchmarks/results.json")
    p.add_argument("--rounds", type=int, default=5,
                   help="kanechain campaigns per worker count, interleaved (median)")
    p.add_argument("--cost-batches", type=int, default=15,
                   help="batches timed for the per-run cost beyond the integration (median)")
    p.add_argument("--ceiling-runs", type=int, default=30,
                   help="plain runs per process and round of the 2-process ceiling (0: skip it)")
    args = p.parse_args(argv)
    rows, checks = [], {}
    if args.ceiling_runs > 0:
        c = concurrency.measure(SCENARIO, args.ceiling_runs, rounds=5)
        for procs in (1, 2):
            rows.append(concurrency.row(c, procs))
        checks["ceiling"] = concurrency.check(c)
        print(f"plain run alone {c[1]['run_s'] * 1e3:.1f} ms, two at once {c[2]['run_s'] * 1e3:.1f} ms "
              f"each: 2 processes give {c[2]['runs_per_s'] / c[1]['runs_per_s']:.2f}x the runs/s of 1 "
              f"(thread siblings {c['thread_siblings']})", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        # each worker count's campaign args.rounds times, the counts interleaved (a
        # campaign of 200 panel runs takes 3-6 s, where the machine's speed drifts)
        walls: dict[int, list[float]] = {w: [] for w in args.workers}
        first: dict[int, Path] = {}  # each worker count's first campaign, kept for the checks
        for k in range(args.rounds):
            for workers in args.workers:
                wall, out = kanechain_campaign(folder, args.runs, workers, k)
                walls[workers].append(wall)
                if workers in first:
                    shutil.rmtree(out)
                else:
                    first[workers] = out
                    check_kanechain(out, range(min(args.check, args.runs)))
        for workers in args.workers:
            wall = statistics.median(walls[workers])
            rate = args.runs / wall
            row = {"benchmark": "mc", "impl": "kanechain-mc", "workers": workers, "runs": args.runs,
                   "runs_per_s": rate, "seconds": wall, "rounds": args.rounds}
            if workers == 1 and args.runs >= 2 * runs_per_chunk(args.runs):
                cost = per_run_cost(first[1], batches=args.cost_batches)
                row.update(cost)
                print(f"one run: integration {cost['integration_s'] * 1e3:.1f} ms, whole run in the "
                      f"worker {cost['worker_s_per_run'] * 1e3:.1f} ms (+{cost['overhead_ms_per_run']:.2f} ms, "
                      f"of which the chunk's writes {cost['writes_ms_per_run']:.2f} ms; medians of "
                      f"{cost['timed_batches']} batches of {cost['runs_per_batch']} runs)")
            rows.append(row)
            print(f"kanechain-mc  workers {workers}: {args.runs} runs in {wall:.3g} s, "
                  f"{rate:.3g} runs/s (median of {args.rounds} interleaved rounds: "
                  f"{', '.join(f'{w:.3g}' for w in walls[workers])} s)", flush=True)
        for workers in args.workers:
            wall, mc = basilisk_campaign(folder, args.runs, workers)
            checks[f"basilisk_{workers}"] = check_basilisk(mc, range(min(args.check, args.runs)))
            rate = args.runs / wall
            rows.append({"benchmark": "mc", "impl": "basilisk-mc", "workers": workers,
                         "runs": args.runs, "runs_per_s": rate, "seconds": wall})
            print(f"basilisk-mc   workers {workers}: {args.runs} runs in {wall:.3g} s, "
                  f"{rate:.3g} runs/s; applied-dispersion check {checks[f'basilisk_{workers}']}",
                  flush=True)
    by = {(r["impl"], r["workers"]): r["runs_per_s"] for r in rows}
    for workers in args.workers:
        print(f"workers {workers}: kanechain / Basilisk = "
              f"{by['kanechain-mc', workers] / by['basilisk-mc', workers]:.1f}x")
    if 1 in args.workers and 2 in args.workers:
        ceiling = (f" (two plain runs at once: {by['plain-run', 2] / by['plain-run', 1]:.2f}x one alone)"
                   if ("plain-run", 2) in by else "")
        print(f"kanechain 2 workers / 1 worker = {by['kanechain-mc', 2] / by['kanechain-mc', 1]:.2f}x"
              f"{ceiling}")
    save_rows(rows, not_written_because(args), mc_check=checks)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
