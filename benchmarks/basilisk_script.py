"""A plain Basilisk script doing what ``kanechain run SCENARIO.toml -o OUT.npz`` does.

    python benchmarks/basilisk_script.py SCENARIO.toml -o OUT.npz

It is the whole-process baseline of the benchmark: start Python, import
Basilisk, read the scenario, build Spacecraft + SpinningBodyNDOFStateEffector,
integrate with RK4, record the states at output_dt with message recorders and
write them.  It imports only the standard library, NumPy and Basilisk, as a
Basilisk user's script would, and understands the subset of the scenario
format the benchmark files use (no gravity, loads, motor torques or
references: anything else is refused rather than ignored).

Point B's initial state is written into the hub states after initialization,
because Basilisk's own initial-state fields are those of the system CoM C.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import tomllib

import numpy as np

SIM_KEYS = {"duration", "dt", "integrator", "output_dt"}
HUB_KEYS = {"mass", "I_Bc_B", "r_BcB_B", "sigma_BN", "omega_BN_B", "r_BN_N", "v_BN_N"}
BODY_KEYS = {"mass", "I_Sc_S", "r_ScS_S", "r_SP_P", "dcm_S0P", "s_hat_S", "theta", "theta_dot", "k", "c"}


def _refuse_unknown(table: dict, allowed: set, where: str) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise SystemExit(f"basilisk_script: {where}.{extra[0]}: not supported by this script")


def _col(v):
    return [[float(a)] for a in v]


def build(scenario: dict):
    from Basilisk.simulation import spacecraft, spinningBodyNDOFStateEffector as sbnd
    from Basilisk.utilities import SimulationBaseClass

    _refuse_unknown(scenario, {"name", "simulation", "hub", "effector"}, "scenario")
    simc, hubc = scenario["simulation"], scenario["hub"]
    _refuse_unknown(simc, SIM_KEYS, "simulation")
    _refuse_unknown(hubc, HUB_KEYS, "hub")
    if simc.get("integrator", "rk4") != "rk4":
        raise SystemExit("basilisk_script: simulation.integrator: only rk4")
    dt_ns = int(round(simc["dt"] * 1e9))
    out_ns = int(round(simc.get("output_dt", simc["dt"]) * 1e9))

    sim = SimulationBaseClass.SimBaseClass()
    sim.SetProgressBar(False)
    proc = sim.CreateNewProcess("dynamics")
    proc.addTask(sim.CreateNewTask("task", dt_ns))

    sc = spacecraft.Spacecraft()
    sc.ModelTag = "spacecraft"
    sc.hub.mHub = hubc["mass"]
    sc.hub.IHubPntBc_B = hubc["I_Bc_B"]
    sc.hub.r_BcB_B = _col(hubc.get("r_BcB_B", [0.0, 0.0, 0.0]))
    sc.hub.sigma_BNInit = _col(hubc.get("sigma_BN", [0.0, 0.0, 0.0]))
    sc.hub.omega_BN_BInit = _col(hubc.get("omega_BN_B", [0.0, 0.0, 0.0]))

    keep, effectors = [], []
    for e, effc in enumerate(scenario.get("effector", [])):
        _refuse_unknown(effc, {"type", "name", "body"}, f"effector[{e + 1}]")
        eff = sbnd.SpinningBodyNDOFStateEffector()
        eff.ModelTag = effc["name"]
        for i, bc in enumerate(effc["body"]):
            _refuse_unknown(bc, BODY_KEYS, f"{effc['name']}.body[{i + 1}]")
            body = sbnd.SpinningBody()
            body.setMass(bc["mass"])
            body.setISPntSc_S(bc["I_Sc_S"])
            body.setDCM_S0P(bc.get("dcm_S0P", [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
            body.setR_ScS_S(_col(bc["r_ScS_S"]))
            body.setR_SP_P(_col(bc["r_SP_P"]))
            body.setSHat_S(_col(bc["s_hat_S"]))
            body.setThetaInit(bc.get("theta", 0.0))
            body.setThetaDotInit(bc.get("theta_dot", 0.0))
            body.setK(bc.get("k", 0.0))
            body.setC(bc.get("c", 0.0))
            eff.addSpinningBody(body)
            keep.append(body)
        sc.addStateEffector(eff)
        sim.AddModelToTask("task", eff)
        effectors.append(eff)
    sim.AddModelToTask("task", sc)

    state_rec = sc.scStateOutMsg.recorder(out_ns)
    sim.AddModelToTask("task", state_rec)
    body_recs = []
    for eff, effc in zip(effectors, scenario.get("effector", [])):
        for i in range(len(effc["body"])):
            rec = eff.spinningBodyOutMsgs[i].recorder(out_ns)
            sim.AddModelToTask("task", rec)
            body_recs.append(rec)

    sim.InitializeSimulation()
    dm = sc.dynManager
    dm.getStateObject(sc.hub.nameOfHubPosition).setState(_col(hubc.get("r_BN_N", [0.0, 0.0, 0.0])))
    dm.getStateObject(sc.hub.nameOfHubVelocity).setState(_col(hubc.get("v_BN_N", [0.0, 0.0, 0.0])))
    return sim, int(round(simc["duration"] * 1e9)), state_rec, body_recs, keep


def main(argv=None) -> int:
    start = time.perf_counter()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("-o", "--output", required=True)
    args = ap.parse_args(argv)
    with open(args.scenario, "rb") as f:
        scenario = tomllib.load(f)

    sim, stop_ns, state_rec, body_recs, _keep = build(scenario)
    sim.ConfigureStopTime(stop_ns)
    sim.ExecuteSimulation()

    out = dict(t=state_rec.times() * 1e-9, r_BN_N=state_rec.r_BN_N, v_BN_N=state_rec.v_BN_N,
               sigma_BN=state_rec.sigma_BN, omega_BN_B=state_rec.omega_BN_B,
               theta=np.column_stack([r.theta for r in body_recs]),
               theta_dot=np.column_stack([r.thetaDot for r in body_recs]))
    folder = os.path.dirname(os.path.abspath(args.output))
    fd, tmp = tempfile.mkstemp(suffix=".npz", dir=folder)
    os.close(fd)
    np.savez(tmp, **out)
    os.replace(tmp, args.output)
    print(f"basilisk_script: {len(out['t'])} rows, {time.perf_counter() - start:.3f} s after start",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
