"""The ``kanechain`` command as the tests call it: in this process with its
output captured, a folder's contents as digests, and a ``run`` the command
must refuse (the shape of every bad-scenario test: exit status, the lines on
standard error, nothing written)."""

from __future__ import annotations

import contextlib
import hashlib
import io
import subprocess
import sys
from pathlib import Path

from kanechain.cli import main


def call(argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)`` in this process: its exit status, standard output and standard error.
    Redirected rather than read from pytest's capsys, so that hypothesis' tests (which cannot
    take a function-scoped fixture) call it too."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def snapshot(folder: Path) -> dict[str, str]:
    """Everything below ``folder``, by path relative to it: a file's SHA-256, "dir" for a folder."""
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file()
            else "dir" for p in sorted(folder.rglob("*"))}


def run_refused(scenario: Path, *options: str, status: int = 2, process: bool = False) -> list[str]:
    """``kanechain run SCENARIO -o <its folder>/out.npz OPTIONS``, which must fail: asserts the
    exit status, that standard error is whole lines, and that afterwards the scenario's folder
    holds the scenario, byte for byte as it was, and nothing else (no output, not even a
    temporary file; a missing scenario: an empty folder).  Returns standard error's lines, for
    the caller's checks of the message.  In this process (cli.main), or with ``process`` as
    ``python -m kanechain.cli`` in a process of its own started in that folder: the exit status
    the shell sees."""
    folder = scenario.parent
    held = snapshot(folder)
    assert set(held) <= {scenario.name}, f"{folder} holds more than the scenario: {sorted(held)}"
    argv = ["run", str(scenario), "-o", str(folder / "out.npz"), *options]
    if process:
        p = subprocess.run([sys.executable, "-m", "kanechain.cli", *argv], capture_output=True, text=True,
                           cwd=folder)
        rc, err = p.returncode, p.stderr
    else:
        rc, _, err = call(argv)
    lines = err.splitlines()
    assert rc == status, (rc, err)
    assert err == "".join(line + "\n" for line in lines), f"standard error is not whole lines: {err!r}"
    assert snapshot(folder) == held, f"something was written or changed: {sorted(snapshot(folder))}"
    return lines
