"""The campaign folder OUT.

    OUT/campaign.toml     seed, runs, retained channels, the dispersion file's name
    OUT/scenario.toml     the nominal scenario every run starts from (output_dt applied)
    OUT/dispersions.toml  the dispersion file, verbatim
    OUT/runs.zarr/        Zarr v3 group, one chunk per run along the first axis:
        t       (K,)          the nominal output times (for figures; each run keeps its own)
        traj    (N, K, C)     the retained channels side by side (attrs: channels, flat)
        values  (N, V)        the dispersed values (attrs: columns)
        final   (N, F)        final-state figures (attrs: columns)
        meta    (N,)          JSON per run: status and the run's scalars
    OUT/summary.csv       one row per run, written when every run is done

A run is written chunk by chunk (Zarr's local store writes each chunk to a
temporary file and renames it) and ``meta`` last: a run is done exactly when
its ``meta`` chunk exists.  A run cut short by a kill has no ``meta`` yet, is
run again on resume and overwrites its other chunks with the same bytes.
The folder itself appears whole or not at all (built beside OUT, renamed).
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import tomli_w
import zarr

from ..atomic import atomic_path
from ..derivation.model import ModelError
from .plan import SCENARIO_FILE, Campaign, Prepared
from .worker import RunResult

FORMAT = 1
CAMPAIGN_FILE, DISPERSIONS_FILE, ARRAYS, SUMMARY = (
    "campaign.toml", "dispersions.toml", "runs.zarr", "summary.csv")
BLOCK = 1024  # runs read at a time when streaming over the store


def is_campaign(folder: Path) -> bool:
    return (Path(folder) / CAMPAIGN_FILE).is_file()


def create(folder, campaign: Campaign, prepared: Prepared) -> "Store":
    """Lay out an empty campaign in ``folder`` (which must not exist, or be an
    empty folder)."""
    folder = Path(folder)
    parent = folder.parent if str(folder.parent) else Path(".")
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{folder.name}."))
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        (tmp / SCENARIO_FILE).write_text(campaign.scenario_toml)
        (tmp / DISPERSIONS_FILE).write_text(campaign.dispersions_toml)
        (tmp / CAMPAIGN_FILE).write_text(tomli_w.dumps(dict(
            format=FORMAT, seed=campaign.seed, runs=campaign.runs, keep=list(campaign.keep),
            dispersions_name=campaign.dispersions_name)))
        _arrays(tmp / ARRAYS, campaign.runs, prepared)
        if folder.is_dir():
            folder.rmdir()  # empty (checked by the caller); replaced by the finished layout
        os.rename(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return Store(folder)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _arrays(path: Path, n: int, p: Prepared) -> None:
    g = zarr.open_group(path, mode="w")
    t = p.times
    K = len(t)
    g.create_array("t", data=t, chunks=(K,))
    traj = g.create_array("traj", shape=(n, K, p.width), chunks=(1, K, max(p.width, 1)),
                          dtype="f8", fill_value=np.nan)
    traj.attrs["channels"] = [[name, width] for name, width in p.channels]
    traj.attrs["flat"] = list(p.flat)
    traj.attrs["dof_names"] = list(p.scenario.model.dof_names)
    traj.attrs["dof_labels"] = list(p.scenario.model.dof_labels)
    traj.attrs["name"] = p.scenario.name
    values = g.create_array("values", shape=(n, len(p.value_columns)),
                            chunks=(1, max(len(p.value_columns), 1)), dtype="f8", fill_value=np.nan)
    values.attrs["columns"] = list(p.value_columns)
    final = g.create_array("final", shape=(n, len(p.final_columns)),
                           chunks=(1, max(len(p.final_columns), 1)), dtype="f8", fill_value=np.nan)
    final.attrs["columns"] = list(p.final_columns)
    g.create_array("meta", shape=(n,), chunks=(1,), dtype=str)


class Store:
    """An existing campaign folder."""

    def __init__(self, folder):
        self.folder = Path(folder)
        if not is_campaign(self.folder):
            raise ModelError("OUT", "not a campaign folder (no campaign.toml)", str(self.folder))
        self.group = zarr.open_group(self.folder / ARRAYS, mode="r+")
        self.traj, self.values, self.final, self.meta = (
            self.group[k] for k in ("traj", "values", "final", "meta"))
        self.runs = self.meta.shape[0]

    def campaign(self) -> Campaign:
        info = tomllib.loads((self.folder / CAMPAIGN_FILE).read_text())
        if info.get("format") != FORMAT:
            raise ModelError("format", f"campaign format {info.get('format')!r}, this kanechain "
                                       f"reads {FORMAT}", str(self.folder / CAMPAIGN_FILE))
        return Campaign((self.folder / SCENARIO_FILE).read_text(),
                        (self.folder / DISPERSIONS_FILE).read_text(), info["dispersions_name"],
                        int(info["seed"]), int(info["runs"]), tuple(info["keep"]))

    @property
    def times(self) -> np.ndarray:
        return self.group["t"][:]

    @property
    def channels(self) -> list[tuple[str, int]]:
        return [(name, int(w)) for name, w in self.traj.attrs["channels"]]

    @property
    def flat(self) -> list[str]:
        """The stored channels with one number per row (1-D in a trajectory file)."""
        return list(self.traj.attrs["flat"])

    @property
    def value_columns(self) -> list[str]:
        return list(self.values.attrs["columns"])

    @property
    def final_columns(self) -> list[str]:
        return list(self.final.attrs["columns"])

    def clean(self) -> None:
        """Remove what a killed writer left: temporary chunk files."""
        for tmp in (self.folder / ARRAYS).rglob("*.partial"):
            tmp.unlink(missing_ok=True)

    def done(self) -> np.ndarray:
        """A boolean per run: its result is stored."""
        out = np.zeros(self.runs, bool)
        for start in range(0, self.runs, BLOCK):
            block = self.meta[start:start + BLOCK]
            out[start:start + len(block)] = [m != "" for m in block]
        return out

    def write(self, result: RunResult) -> None:
        i = result.run
        if result.rows is not None:
            self.traj[i] = result.rows
        self.values[i] = result.values
        self.final[i] = result.finals
        self.meta[i] = result.meta  # last: the run counts as done from here on

    def run_meta(self, i: int) -> dict:
        text = str(self.meta[i])
        return json.loads(text) if text else {}

    def run_values(self, i: int) -> np.ndarray:
        return self.values[i]

    def run_rows(self, i: int) -> np.ndarray:
        return self.traj[i]

    def channel(self, name: str, runs: np.ndarray) -> np.ndarray:
        """(len(runs), K, width) of one channel over the given runs."""
        at = 0
        for key, width in self.channels:
            if key == name:
                out = np.empty((len(runs), len(self.times), width))
                for b in range(0, len(runs), BLOCK):
                    idx = runs[b:b + BLOCK]
                    out[b:b + len(idx)] = self.traj.get_orthogonal_selection(
                        (idx, slice(None), slice(at, at + width)))
                return out
            at += width
        raise KeyError(name)

    def table(self):
        """Stream (run, meta, values row, final row) over every run, in order."""
        for start in range(0, self.runs, BLOCK):
            meta, values, final = (a[start:start + BLOCK] for a in (self.meta, self.values, self.final))
            for k in range(len(meta)):
                text = str(meta[k])
                yield start + k, (json.loads(text) if text else {}), values[k], final[k]

    def write_summary(self) -> Path:
        """OUT/summary.csv: run, status, the dispersed values, the final-state
        figures; floats in round-trip repr, empty where a run has none."""
        path = self.folder / SUMMARY
        header = ["run", "status", *self.value_columns, *self.final_columns]
        with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
            out = csv.writer(fh, lineterminator="\n")
            out.writerow(header)
            for run, meta, values, final in self.table():
                out.writerow([run, meta.get("status", "not run"),
                              *[_number(x) for x in values], *[_number(x) for x in final]])
        return path


def _number(x) -> str:
    x = float(x)
    return "" if math.isnan(x) else repr(x)
