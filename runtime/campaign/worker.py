"""The runs of a campaign, in whatever process executes them.

A process prepares its campaign once (``install``: parse the scenario and the
dispersion file, lay out the columns; a local worker takes the driver's
preparation instead, ``use``); every run then costs its draws, one
``from_dict`` of the dispersed document and the compiled loop's set-up (the
kernel and loop are compiled once, at install time of the package), plus the
integration itself.  A task is a batch: the runs of one store chunk.  A local
worker writes its batch into the store itself (one write per array and
chunk; the driver only hears each run's status), a Dask worker sends the
results back, because it may have no access to the driver's disk.  A run
never raises: a draw that breaks a model check or an integration that fails
comes back as a result whose status says why.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..derivation.model import ModelError
from ..simulation.integrate import IntegrationError
from ..simulation.integrate import run as integrate
from ..scenario.loader import from_dict
from ..simulation.trajectory import Trajectory
from . import figures_of_merit
from .draws import draw, flatten, scenario_document
from .orphans import exit_with_parent
from .plan import Campaign, Prepared, prepare
from .store import RunResult, Store

Outcome = tuple[int, str]  # (run, status): what the driver hears of a run written here

_prepared: Prepared | None = None
_store: Store | None = None


def install(campaign: Campaign, folder: str | None = None) -> None:
    """Prepare this process for ``campaign``; with ``folder``, batches are
    written into that campaign folder here."""
    use(prepare(campaign), folder)


def start_local(prepared: Prepared, folder: str) -> None:
    """The local pool's initializer: this worker ends with the driver
    (``orphans``) and takes the driver's preparation.  Its floating-point
    warnings are off, as in the command's own process (cli.main; a forked
    worker inherits that, a spawned one does not): a draw whose numbers leave
    double precision is a run's failure on record ("bad draw: ... contains a
    non-finite number"), not numpy's warning text on the terminal."""
    np.seterr(all="ignore")
    exit_with_parent()
    use(prepared, folder)


def use(prepared: Prepared, folder: str | None = None) -> None:
    """Take a preparation made elsewhere (the local pool's initializer: the
    driver's, inherited by a forked worker or pickled in 12 kB to a spawned
    one, where preparing again costs every worker 0.14 s, a probe run
    included)."""
    global _prepared, _store
    _prepared = prepared
    _store = None if folder is None else Store(Path(folder))


def run_batch(runs: list[int]) -> list[Outcome]:
    """Run and store a batch (a local worker, installed with the folder)."""
    results = [run_one(run) for run in runs]
    _store.write(results)
    return [(r.run, r.status) for r in results]


def run_batch_on(campaign: Campaign, runs: list[int]) -> list[RunResult]:
    """A batch's results, preparing the process first if it holds another
    campaign (Dask workers get the campaign with every task)."""
    if _prepared is None or _prepared.campaign.digest != campaign.digest:
        install(campaign)
    return [run_one(run) for run in runs]


def run_one(run: int) -> RunResult:
    p = _prepared
    nan_values = np.full(len(p.value_columns), np.nan)
    try:
        values = draw(p.dispersions, p.campaign.seed, run)
    except ValueError as err:
        return failed(p, run, f"bad draw: {err}", nan_values)
    row = flatten(values)
    try:
        scenario = from_dict(scenario_document(p.nominal, p.dispersions, values))
    except ModelError as err:
        return failed(p, run, f"bad draw: {err}", row)
    try:
        # (verify's default tolerances are the record's function: mc trajectory computes them)
        traj = integrate(scenario, tolerances=False)
    except IntegrationError as err:
        return failed(p, run, f"integration failed: {err}", row)
    controller = scenario.controller is not None
    meta = dict(status="ok", m_sc=traj.m_sc, mu=traj.mu, nonconservative=list(traj.nonconservative),
                steps=traj.steps, rejected=traj.rejected)
    return RunResult(run, _json(meta), row, figures_of_merit.values(traj, controller, p.conserved),
                     channels(traj, p.channels))


def failed(p: Prepared, run: int, reason: str, values: np.ndarray) -> RunResult:
    return RunResult(run, _json(dict(status=reason)), values,
                     np.full(len(p.final_columns), np.nan), None)


def channels(traj: Trajectory, layout) -> np.ndarray:
    """The kept channels side by side, one row per output time."""
    cols = [np.asarray(getattr(traj, name), float).reshape(len(traj.t), width) for name, width in layout]
    return np.concatenate(cols, axis=1) if cols else np.zeros((len(traj.t), 0))


def _json(meta: dict) -> str:
    # sorted keys and repr floats: the same run gives the same bytes everywhere
    return json.dumps(meta, sort_keys=True)
