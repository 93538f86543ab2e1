"""benchmarks/results.json: ``{"cpu": ..., "rows": [...]}``, written by
several benchmark scripts of one ``make bench`` run.  Each script merges its
rows, replacing only earlier rows of the same (benchmark, impl, n, workers), so no
script clobbers another's."""

from __future__ import annotations

import json
import os
import platform
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results.json"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load(path: Path = RESULTS) -> dict:
    if not path.exists():
        return {"cpu": cpu_model(), "rows": []}
    data = json.loads(path.read_text())
    data.setdefault("rows", [])
    return data


def merge_rows(rows: list[dict], path: Path = RESULTS, **extra) -> None:
    """Replace rows with the same (benchmark, impl, n, workers); keep everyone else's.
    ``extra`` top-level keys (e.g. a run's agreement summary) are set too."""
    data = load(path)
    key = lambda r: (r.get("benchmark"), r.get("impl"), r.get("n"), r.get("workers"))
    new = {key(r) for r in rows}
    data["rows"] = [r for r in data["rows"] if key(r) not in new] + rows
    data["cpu"] = cpu_model()
    data.update(extra)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)
