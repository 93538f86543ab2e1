"""Where the runs execute: a local pool of worker processes (the default) or
an existing Dask distributed cluster.  Both stream: at most a few runs per
worker are in flight, and each result goes to ``on_result`` (the store) as it
arrives, in whatever order the runs finish.

A local worker that dies (killed, or crashed by a run) breaks the pool; the
runs that were in flight are then run again one at a time in a fresh
single-worker pool, so the run that kills its worker is recorded as failed
and the others finish normally, and the campaign goes on in a new pool.  On
Dask, the scheduler reschedules the tasks of a lost worker; a task that lost
its worker too often (KilledWorker) is recorded as failed.
"""

from __future__ import annotations

import multiprocessing
import os
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Callable

import numpy as np

from ..derivation.model import ModelError
from . import worker
from .plan import Campaign, Prepared

IN_FLIGHT = 2  # runs queued per worker: enough to keep it busy, little held in memory
WORKER_DIED = "worker process died while running it"
CONNECT_TIMEOUT = "10s"


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_local(prepared: Prepared, todo, workers: int, on_result: Callable,
              notify: Callable[[str], None]) -> None:
    campaign = prepared.campaign
    pending = deque(todo)
    while pending:
        suspects = _pool_pass(campaign, pending, workers, on_result)
        if suspects:
            notify(f"a worker process died; running the runs it may have held "
                   f"({', '.join(map(str, suspects))}) again one at a time")
            _isolate(prepared, suspects, on_result)


def _pool(campaign: Campaign, workers: int) -> ProcessPoolExecutor:
    # spawn: a fresh interpreter per worker, whatever threads the driver runs
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=worker.install, initargs=(campaign,))


def _pool_pass(campaign: Campaign, pending: deque, workers: int, on_result) -> list[int]:
    """Run from ``pending`` until it is empty or the pool breaks; returns the
    runs that were in flight when it broke."""
    pool = _pool(campaign, workers)
    inflight: dict = {}
    try:
        while pending or inflight:
            while pending and len(inflight) < IN_FLIGHT * workers:
                run = pending.popleft()
                try:
                    inflight[pool.submit(worker.run_one, run)] = run
                except BrokenProcessPool:
                    pending.appendleft(run)
                    return sorted(inflight.values())
            done, _ = wait(inflight, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    result = future.result()
                except BrokenProcessPool:
                    return sorted(inflight.values())
                del inflight[future]
                on_result(result)
        return []
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _isolate(prepared: Prepared, suspects: list[int], on_result) -> None:
    """Each suspect alone: the one that breaks a pool by itself is recorded as failed."""
    pool = None
    try:
        for run in suspects:
            pool = pool or _pool(prepared.campaign, 1)
            try:
                result = pool.submit(worker.run_one, run).result()
            except BrokenProcessPool:
                pool.shutdown(wait=True)
                pool = None
                result = worker.failed(prepared, run, WORKER_DIED, _nan_values(prepared))
            on_result(result)
    finally:
        if pool is not None:
            pool.shutdown(wait=True)


def _nan_values(prepared: Prepared) -> np.ndarray:
    return np.full(len(prepared.value_columns), np.nan)


def connect(scheduler: str):
    """A Dask client for a ``tcp://host:port`` address or a scheduler file."""
    from distributed import Client

    is_file = Path(scheduler).is_file()
    if not is_file and "://" not in scheduler:
        raise ModelError("--scheduler", f"{scheduler}: no such scheduler file (or give an "
                                        "address, tcp://host:port)")
    try:
        if is_file:
            return Client(scheduler_file=scheduler, timeout=CONNECT_TIMEOUT)
        return Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError, KeyError) as err:
        raise ModelError("--scheduler", f"cannot connect to {scheduler}: {err}") from None


def run_dask(prepared: Prepared, todo, client, on_result: Callable) -> None:
    from distributed import KilledWorker, as_completed

    campaign = prepared.campaign
    shared = client.scatter(campaign, broadcast=True, hash=False)
    slots = IN_FLIGHT * max(1, sum(client.nthreads().values()))
    runs = iter(todo)

    def submit(run):
        return client.submit(worker.run_on, shared, run, pure=False,
                             key=f"kanechain-mc-{campaign.digest[:16]}-{run}")

    first = [submit(run) for _, run in zip(range(slots), runs)]
    queue = as_completed(first)
    for future in queue:
        run = int(future.key.rsplit("-", 1)[1])
        try:
            result = future.result()
        except KilledWorker:
            result = worker.failed(prepared, run, WORKER_DIED, _nan_values(prepared))
        future.release()
        on_result(result)
        nxt = next(runs, None)
        if nxt is not None:
            queue.add(submit(nxt))
