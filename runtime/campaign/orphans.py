"""A local worker process ends when the driver that started it dies.

A pool worker waits for its next batch on a queue whose write end it holds
itself (a child gets both ends, forked or spawned), so a driver killed with
SIGKILL never wakes it: it would sit idle for ever.  Every multiprocessing
child has its parent's sentinel, a pipe that reads end-of-file the moment
the parent is gone (its process ended, however); a daemon thread waits on it
and ends the process.  (A forked child also holds the write ends of the
sentinels of the children forked before it; it ends on its own sentinel,
which releases theirs, so the last one started ends first and the others
follow.)  This works with every start method, whether the worker is idle or
running a batch (the integration releases the GIL, and Python code
hands it over every few milliseconds).  A batch cut short this way is not
stored, as after any kill: ``mc resume`` runs it again.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from multiprocessing.connection import wait

ORPHANED = 70  # the exit status of a worker whose driver died (EX_SOFTWARE)


def exit_with_parent() -> None:
    """In a multiprocessing child: end this process as soon as its parent is gone
    (at once when it is gone already).  Nothing in a process that has no
    multiprocessing parent."""
    parent = multiprocessing.parent_process()
    if parent is None:
        return
    threading.Thread(target=_wait_then_exit, args=(parent.sentinel,), daemon=True,
                     name="kanechain-exit-with-parent").start()


def _wait_then_exit(sentinel) -> None:
    wait([sentinel])
    # os._exit: no clean-up that could block on the dead parent's queues
    os._exit(ORPHANED)
