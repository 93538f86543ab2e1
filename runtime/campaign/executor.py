"""Where the runs execute: a local pool of worker processes (the default) or
an existing Dask distributed cluster.  A task is a batch, the runs of one
store chunk (``Store.batches``).  Both stream: at most a few batches per
worker are in flight, and ``on_done`` hears each run's (run, status) as its
batch is stored, in whatever order the batches finish.

Local workers write their batches into the store themselves (each chunk has
one writer at a time, since a chunk is one task), so the driver does no
writing and little else while the workers run.  A local worker that dies
(killed, or crashed by a run) breaks the pool; the runs of the batches that
were in flight and are not stored are then run again one at a time in a fresh
single-worker pool, so the run that kills its worker is recorded as failed
and the others finish normally, and the campaign goes on in a new pool.  A
driver that dies takes its workers with it (``orphans``).

Dask workers send their results back and the driver writes them, so they need
no shared disk.  The scheduler reschedules the tasks of a lost worker; a batch
that lost its worker too often (KilledWorker) is split into single runs, and
a single run that did is recorded as failed.  A task the scheduler cancels
(it drops a client's tasks when the client's connection breaks, even for a
moment) is submitted again, up to MAX_CANCELLED times a batch.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
from collections import deque
from concurrent.futures import FIRST_COMPLETED, CancelledError, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Callable

import numpy as np

from ..derivation.model import ModelError
from . import worker
from .plan import Prepared
from .store import Store
from .worker import Outcome

IN_FLIGHT = 2  # batches queued per worker: enough to keep it busy, little held in memory
WORKER_DIED = "worker process died while running it"
CONNECT_TIMEOUT = "10s"
MAX_CANCELLED = 3  # times one batch's Dask task may be cancelled before the campaign stops

# How a local worker starts.  fork on Linux: a copy of the driver, its modules
# (numpy, Zarr, the compiled kernels) and its preparation already in memory,
# ready in milliseconds.  A spawned worker started a fresh interpreter that
# imported all of them and the driver's main module again: 0.4-0.6 s per
# campaign before its first run, which held 2 workers to 1.76x the runs/s of 1
# on 200 panel runs (fork: 1.96x).  The threads the driver may run when it
# forks are Zarr's event loop (Zarr starts a new one in a forked child:
# os.register_at_fork) and tqdm's monitor (a worker draws no bar); a worker
# opens the store itself.  Elsewhere spawn, the platform's safe default (on
# macOS, fork is unsafe with the system's libraries).
START_METHOD = "fork" if sys.platform.startswith("linux") else "spawn"


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_local(prepared: Prepared, store: Store, batches: list[list[int]], workers: int,
              on_done: Callable[[list[Outcome]], None], notify: Callable[[str], None]) -> None:
    pending = deque(batches)
    while pending:
        suspects = _pool_pass(prepared, store, pending, workers, on_done)
        suspects = [run for run, done in zip(suspects, store.done_runs(suspects)) if not done]
        if suspects:
            notify(f"a worker process died; running the runs it may have held "
                   f"({', '.join(map(str, suspects))}) again one at a time")
            _isolate(prepared, store, suspects, on_done)


def _pool(prepared: Prepared, store: Store, workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(START_METHOD),
                               initializer=worker.start_local, initargs=(prepared, str(store.folder)))


def _pool_pass(prepared: Prepared, store: Store, pending: deque, workers: int,
               on_done) -> list[int]:
    """Run batches from ``pending`` until it is empty or the pool breaks;
    returns the runs of the batches that were in flight when it broke."""
    pool = _pool(prepared, store, workers)
    inflight: dict = {}
    try:
        while pending or inflight:
            while pending and len(inflight) < IN_FLIGHT * workers:
                batch = pending.popleft()
                try:
                    inflight[pool.submit(worker.run_batch, batch)] = batch
                except BrokenProcessPool:
                    pending.appendleft(batch)
                    return sorted(r for b in inflight.values() for r in b)
            done, _ = wait(inflight, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    outcomes = future.result()
                except BrokenProcessPool:
                    return sorted(r for b in inflight.values() for r in b)
                del inflight[future]
                on_done(outcomes)
        return []
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _isolate(prepared: Prepared, store: Store, suspects: list[int], on_done) -> None:
    """Each suspect alone: the one that breaks a pool by itself is recorded as
    failed (by the driver: that pool has no worker left to write)."""
    pool = None
    try:
        for run in suspects:
            pool = pool or _pool(prepared, store, 1)
            try:
                outcomes = pool.submit(worker.run_batch, [run]).result()
            except BrokenProcessPool:
                pool.shutdown(wait=True)
                pool = None
                result = worker.failed(prepared, run, WORKER_DIED, _nan_values(prepared))
                store.write([result])
                outcomes = [(run, result.status)]
            on_done(outcomes)
    finally:
        if pool is not None:
            pool.shutdown(wait=True)


def _nan_values(prepared: Prepared) -> np.ndarray:
    return np.full(len(prepared.value_columns), np.nan)


def connect(scheduler: str):
    """A Dask client for a ``tcp://host:port`` address or a scheduler file."""
    from distributed import Client

    address = _scheduler_address(scheduler)
    try:
        return Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as err:
        raise ModelError("--scheduler", f"cannot connect to {scheduler}: {err}") from None
    except Exception as err:  # noqa: BLE001 - whatever a server that is no scheduler sends back
        raise ModelError("--scheduler", f"cannot connect to {scheduler}: what answered at "
                                        f"{address} is not a Dask scheduler "
                                        f"({type(err).__name__}: {err})") from None


def _scheduler_address(scheduler: str) -> str:
    """The address of ``--scheduler``: itself, or the ``address`` of the scheduler
    file it names (the JSON ``dask scheduler --scheduler-file`` writes)."""
    path = Path(scheduler)
    if not path.is_file():
        if "://" not in scheduler:
            raise ModelError("--scheduler", f"{scheduler}: no such scheduler file (or give an "
                                            "address, tcp://host:port)")
        return scheduler
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        info = None
    address = info.get("address") if isinstance(info, dict) else None
    if not (isinstance(address, str) and "://" in address):
        raise ModelError("--scheduler", f"{scheduler}: not a scheduler file (the JSON with the "
                                        "scheduler's \"address\" that dask scheduler "
                                        "--scheduler-file writes)")
    return address


def run_dask(prepared: Prepared, store: Store, batches: list[list[int]], client,
             on_done: Callable[[list[Outcome]], None]) -> None:
    from distributed import KilledWorker, as_completed

    campaign = prepared.campaign
    shared = [client.scatter(campaign, broadcast=True, hash=False)]
    slots = IN_FLIGHT * max(1, sum(client.nthreads().values()))
    pending = deque(batches)
    tasks: dict = {}
    cancelled: dict[int, int] = {}  # first run of a batch -> times its task was cancelled

    def submit(batch):
        again = cancelled.get(batch[0], 0)  # (a new key: the scheduler may still hold the old one)
        future = client.submit(worker.run_batch_on, shared[0], batch, pure=False,
                               key=f"kanechain-mc-{campaign.digest[:16]}-{batch[0]}-{len(batch)}"
                                   + (f"-again{again}" if again else ""))
        tasks[future.key] = batch
        return future

    queue = as_completed([submit(pending.popleft()) for _ in range(min(slots, len(pending)))])
    for future in queue:
        batch = tasks.pop(future.key)
        try:
            results = future.result()
        except KilledWorker:
            if len(batch) > 1:  # find the run that kills workers: each alone
                pending.extendleft([run] for run in reversed(batch))
                results = []
            else:
                results = [worker.failed(prepared, batch[0], WORKER_DIED, _nan_values(prepared))]
        except CancelledError as err:
            # the scheduler forgot the task: the client lost its connection (it
            # reconnects, but the scheduler drops a lost client's tasks and data)
            # or someone cancelled it; nothing of the batch is stored, so run it again
            cancelled[batch[0]] = cancelled.get(batch[0], 0) + 1
            if cancelled[batch[0]] > MAX_CANCELLED:
                runs = f"run {batch[0]}" if len(batch) == 1 else f"runs {batch[0]}-{batch[-1]}"
                raise ModelError("--scheduler", f"the cluster cancelled the task of {runs} "
                                                f"{MAX_CANCELLED + 1} times ({getattr(err, 'reason', err)}); "
                                                f"the finished runs are kept (kanechain mc resume "
                                                f"{store.folder})") from None
            if shared[0].status != "finished":
                shared[0] = client.scatter(campaign, broadcast=True, hash=False)
            pending.appendleft(batch)
            results = []
        future.release()
        if results:
            store.write(results)
            on_done([(r.run, r.status) for r in results])
        while pending and len(tasks) < slots:
            queue.add(submit(pending.popleft()))
