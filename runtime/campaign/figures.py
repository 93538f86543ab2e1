"""``mc summary --plot DIR``: percentile envelopes over time (hinge angles,
attitude error, rates, as in Basilisk's Monte Carlo plots) and histograms
of the final-state figures and of the dispersed values."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.plotting import finish, pyplot
from . import statistics
from .store import Store

MAX_PANELS = 12  # per figure; a long chain shows its first hinges


def _band(ax, t, series, color="C0", label=None):
    lo, mid, hi = statistics.envelope(series)
    ax.fill_between(t, lo, hi, color=color, alpha=0.25, lw=0,
                    label=None if label is None else f"{label} 1-99 %")
    ax.plot(t, mid, color=color, lw=1.2, label=None if label is None else f"{label} median")


def _grid(n: int):
    cols = min(n, 3) if n > 1 else 1
    return math.ceil(n / cols), cols


def time_axes(axes, n: int) -> None:
    """The first ``n`` panels of a grid that shares its time axis: the rest
    hidden, and the time axis labelled under the lowest panel of each column,
    also where it stands above an empty slot of the last row (sharex shows
    tick labels on the bottom row only)."""
    cols = axes.shape[1]
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    for j in range(max(0, n - cols), n):
        axes.flat[j].set_xlabel("t (s)")
        axes.flat[j].tick_params(axis="x", labelbottom=True)


def hinge_envelopes(store: Store, runs: np.ndarray, path: Path) -> Path | None:
    kept = dict(store.channels)
    if "theta" not in kept or not len(runs):
        return None
    plt = pyplot()
    dofs = list(store.dof_names)[:MAX_PANELS]
    theta = store.channel("theta", runs)
    t = store.times
    rows, cols = _grid(len(dofs))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.6 * rows + 0.6), sharex=True,
                             squeeze=False)
    for j, dof in enumerate(dofs):
        ax = axes.flat[j]
        _band(ax, t, np.degrees(theta[:, :, j]), label="theta" if j == 0 else None)
        ax.set_title(dof, fontsize=9)
        ax.set_ylabel("deg")
        ax.grid(alpha=0.3)
    time_axes(axes, len(dofs))
    axes.flat[0].legend(fontsize=7, loc="best")
    return finish(fig, f"hinge angles over {len(runs)} runs: median and 1-99 % envelope", path)


def hub_envelopes(store: Store, runs: np.ndarray, path: Path) -> Path | None:
    kept = dict(store.channels)
    att = statistics.attitude_error_series(store, runs)
    if (att is None and "omega_BN_B" not in kept) or not len(runs):
        return None
    plt = pyplot()
    t = store.times
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    if att is not None:
        label, series = att
        _band(axes[0], t, np.degrees(series), label="angle")
        axes[0].set_yscale("log")
        axes[0].set_title(f"{label} (principal angle)", fontsize=10)
        axes[0].set_ylabel("deg")
        axes[0].legend(fontsize=8)
    if "omega_BN_B" in kept:
        omega = np.degrees(store.channel("omega_BN_B", runs))
        for i in range(3):
            _band(axes[1], t, omega[:, :, i], color=f"C{i}", label=f"omega_{i + 1}")
        axes[1].set_title("hub rate omega_BN_B", fontsize=10)
        axes[1].set_ylabel("deg/s")
        axes[1].legend(fontsize=7, ncol=3)
    for ax in axes:
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    return finish(fig, f"hub over {len(runs)} runs: median and 1-99 % envelope", path)


HEADLINE = ("final.attitude_error", "final.rate", "peak.", "drift.")


def histograms(columns: list[str], X: np.ndarray, title: str, path: Path,
               only=None) -> Path | None:
    """One histogram per column (those starting with one of ``only``, when given)."""
    keep = [j for j, c in enumerate(columns) if np.isfinite(X[:, j]).any()
            and (only is None or c.startswith(only))][:MAX_PANELS * 2]
    if not keep:
        return None
    plt = pyplot()
    cols = min(4, len(keep))
    rows = math.ceil(len(keep) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.4 * rows + 0.6), squeeze=False)
    for ax, j in zip(axes.flat, keep):
        x = X[:, j][np.isfinite(X[:, j])]
        ax.hist(x, bins=max(5, min(40, int(np.sqrt(len(x))) + 1)), color="C0", alpha=0.8)
        ax.set_title(columns[j], fontsize=8)
        ax.tick_params(labelsize=7)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4))
    for ax in list(axes.flat)[len(keep):]:
        ax.set_visible(False)
    return finish(fig, title, path)


# what all_figures may write into its folder (mc summary checks the folder takes them first)
FILES = ("mc_hinges.png", "mc_hub.png", "mc_final_histograms.png", "mc_dispersed_histograms.png")


def all_figures(store: Store, t: statistics.Table, folder) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    runs = t.runs[t.ok]
    hinges, hub, finals, values = (folder / name for name in FILES)
    out = [hinge_envelopes(store, runs, hinges),
           hub_envelopes(store, runs, hub),
           histograms(t.final_columns, t.finals[t.ok], f"final-state figures, {len(runs)} runs",
                      finals, only=HEADLINE),
           histograms(t.value_columns, t.values, f"dispersed values, {len(t.runs)} runs",
                      values)]
    return [p for p in out if p is not None]
