"""benchmarks/results.json: the figures of every CPU the benchmarks ran on,
side by side.

    {"machines": [{"cpu": ..., "cpu_flags": ..., "label": ..., <set-up keys>,
                   "rows": [...]}, ...]}

Several scripts of one ``make bench`` run merge their rows into the entry of
the CPU they run on (by its model name), replacing only earlier rows of the
same (benchmark, impl, n, workers) there, so no script clobbers another's and no CPU's
figures replace another's.  ``label`` (short, e.g. "previous figures") and ``note`` say what an entry's
figures are when they are not this code's: an entry with a label is never
merged into.
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

from kanechain.atomic import atomic_path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results.json"


def _cpuinfo(key: str) -> str | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.split(":", 1)[0].strip() == key:
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def cpu_model() -> str:
    return _cpuinfo("model name") or platform.processor() or platform.machine()


def cpu_flags() -> str:
    """The CPU's feature flags as /proc/cpuinfo lists them (empty where there is none)."""
    return _cpuinfo("flags") or ""


def load(path: Path = RESULTS) -> dict:
    if not path.exists():
        return {"machines": []}
    data = json.loads(path.read_text())
    data.setdefault("machines", [])
    return data


def this_machine(data: dict) -> dict:
    """The entry of the CPU this process runs on, created if it is new."""
    cpu = cpu_model()
    for m in data["machines"]:
        if m.get("cpu") == cpu and not m.get("label"):
            return m
    m = {"cpu": cpu, "cpu_flags": cpu_flags(), "rows": []}
    data["machines"].insert(0, m)
    return m


def merge_rows(rows: list[dict], path: Path = RESULTS, **extra) -> None:
    """Into this CPU's entry: replace rows with the same (benchmark, impl, n, workers), keep the rest.
    ``extra`` keys (e.g. a script's set-up) are set on the entry too."""
    data = load(path)
    m = this_machine(data)
    key = lambda r: (r.get("benchmark"), r.get("impl"), r.get("n"), r.get("workers"))
    new = {key(r) for r in rows}
    m["rows"] = [r for r in m["rows"] if key(r) not in new] + rows
    m["cpu_flags"] = cpu_flags()
    m.update(extra)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(data, indent=1) + "\n")


def not_written_because(args) -> str | None:
    """Why a script's run leaves results.json alone (its --quick or --no-write), or None."""
    if getattr(args, "quick", False):
        return "quick run"
    if getattr(args, "no_write", False) or getattr(args, "no_save", False):
        return "--no-write"
    return None


def save_rows(rows: list[dict], reason_not: str | None, path: Path = RESULTS, **extra) -> bool:
    """Merge ``rows`` (see merge_rows) and say where, or say why they were not
    written; True when written.  Every benchmark script ends with this, so the
    figures of a quick or a --no-write run can never land in results.json."""
    if reason_not:
        print(f"({reason_not}: results.json not written)")
        return False
    merge_rows(rows, Path(path), **extra)
    print(f"wrote {len(rows)} rows to {path}")
    return True
