"""What ``mc summary`` reports: per-column statistics of the final-state
figures and dispersed values over the runs that finished, percentile
envelopes over time, and the worst runs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .figures_of_merit import attitude_error
from .store import Store

PERCENTILES = (1.0, 50.0, 99.0)


@dataclass(frozen=True)
class Table:
    runs: np.ndarray          # (N,) run numbers
    status: list[str]         # "ok", a failure reason, or "not run"
    values: np.ndarray        # (N, V)
    finals: np.ndarray        # (N, F)
    value_columns: list[str]
    final_columns: list[str]

    @property
    def ok(self) -> np.ndarray:
        return np.array([s == "ok" for s in self.status], bool)


def table(store: Store) -> Table:
    runs, status, values, finals = [], [], [], []
    for run, meta, v, f in store.table():
        runs.append(run)
        status.append(meta.get("status", "not run"))
        values.append(v)
        finals.append(f)
    return Table(np.array(runs), status, np.array(values).reshape(len(runs), -1),
                 np.array(finals).reshape(len(runs), -1), store.value_columns, store.final_columns)


def describe(columns: list[str], X: np.ndarray) -> str:
    """One line per column: mean, std and percentiles over the rows of X."""
    width = max([len(c) for c in columns] + [6])
    head = f"{'column':<{width}} {'mean':>12} {'std':>11} {'min':>12} {'p1':>12} {'p50':>12} {'p99':>12} {'max':>12}"
    lines = [head]
    for j, name in enumerate(columns):
        x = X[:, j]
        x = x[np.isfinite(x)]
        if len(x) == 0:
            lines.append(f"{name:<{width}} (no finished run)")
            continue
        p1, p50, p99 = np.percentile(x, PERCENTILES)
        lines.append(f"{name:<{width}} {x.mean():>12.5g} {x.std():>11.4g} {x.min():>12.5g} "
                     f"{p1:>12.5g} {p50:>12.5g} {p99:>12.5g} {x.max():>12.5g}")
    return "\n".join(lines)


def worst(t: Table, by: str, count: int) -> list[tuple[int, float]]:
    """The finished runs with the largest |value| of column ``by``."""
    j = t.final_columns.index(by)
    score = np.abs(t.finals[:, j])
    order = [i for i in np.argsort(-np.where(t.ok, score, -np.inf), kind="stable") if t.ok[i]]
    return [(int(t.runs[i]), float(t.finals[i, j])) for i in order[:count]]


def envelope(series: np.ndarray, percentiles=PERCENTILES) -> np.ndarray:
    """(len(percentiles), K) percentiles over runs of a (runs, K) series."""
    return np.percentile(series, percentiles, axis=0)


def attitude_error_series(store: Store, runs: np.ndarray) -> tuple[str, np.ndarray] | None:
    """(label, (runs, K) principal angle in rad) from sigma_BR when it was
    kept (the controller's error), else from sigma_BN; None when neither was."""
    kept = dict(store.channels)
    for name, label in (("sigma_BR", "attitude error |sigma_BR|"), ("sigma_BN", "attitude from N")):
        if name in kept:
            s = store.channel(name, runs)
            return label, attitude_error(s.reshape(-1, 3)).reshape(s.shape[:2])
    return None
