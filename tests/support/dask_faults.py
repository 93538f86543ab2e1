"""A Dask worker killed while it holds a campaign batch, at a moment fixed by
the cluster's own state rather than by a test's polling.

``KillAtStart`` is a worker plugin: every time a task whose key starts with
``prefix`` begins executing on any worker of the cluster, it takes the next
number (a file created exclusively in ``folder``: one number per start,
across all worker processes); the start that gets number ``at`` SIGKILLs its
own worker process there and then, so exactly one worker dies, and it dies
holding that batch.  The nanny restarts it with the plugin, which goes on
counting.  ``starts(folder)`` reads back every start: (number, key, pid).
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

from distributed import WorkerPlugin


class KillAtStart(WorkerPlugin):
    name = "kanechain-kill-at-start"

    def __init__(self, folder: str, prefix: str, at: int):
        self.folder, self.prefix, self.at = folder, prefix, at

    def transition(self, key, start, finish, **kwargs):
        if finish != "executing" or not str(key).startswith(self.prefix):
            return
        number = _take_number(Path(self.folder), f"{key} {os.getpid()}")
        if number == self.at:
            os.kill(os.getpid(), signal.SIGKILL)


def _take_number(folder: Path, record: str) -> int:
    n = 0
    while True:
        try:
            fd = os.open(folder / f"start-{n:04d}", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            n += 1
            continue
        # written before any kill: the record of the start that kills is whole
        os.write(fd, record.encode())
        os.close(fd)
        return n


def starts(folder) -> list[tuple[int, str, int]]:
    out = []
    for path in sorted(Path(folder).glob("start-*")):
        key, pid = path.read_text().rsplit(" ", 1)
        out.append((int(path.name.split("-")[1]), key, int(pid)))
    return out
