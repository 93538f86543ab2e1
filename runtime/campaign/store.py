"""The campaign folder OUT.

    OUT/campaign.toml     seed, runs, retained channels, the dispersion file's name,
                          the SHA-256 of scenario.toml and dispersions.toml
    OUT/scenario.toml     the nominal scenario every run starts from (output_dt applied)
    OUT/dispersions.toml  the dispersion file, verbatim
    OUT/runs.zarr/        Zarr v3 group, chunks of B consecutive runs along the first axis:
        t       (K,)          the nominal output times (for figures; each run keeps its own)
        traj    (N, K, C)     the retained channels side by side (attrs: channels, flat)
        values  (N, V)        the dispersed values (attrs: columns)
        final   (N, F)        final-state figures (attrs: columns)
        meta    (N,)          JSON per run: status and the run's scalars
    OUT/summary.csv       one row per run, written when every run is done

B (``runs_per_chunk``) is fixed when the folder is made, from the number of
runs alone, so the layout never depends on who runs the campaign.  A chunk is
written by one process at a time: a task is the runs of one chunk.  Results
are written chunk by chunk (Zarr's local store writes each chunk to a
temporary file and renames it), ``meta`` last: a run is done exactly when its
entry in ``meta`` is set.  A run cut short by a kill has no ``meta`` entry
yet, is run again on resume and overwrites its other entries with the same
bytes; a chunk's bytes depend only on its contents, not on how many writes
filled it.  The folder itself appears whole or not at all (built beside OUT,
renamed).
"""

from __future__ import annotations

import asyncio
import csv
import hashlib
import json
import math
import os
import shutil
import tempfile
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomli_w
import zarr
from zarr.codecs import ZstdCodec
from zarr.core.sync import sync

from ..atomic import atomic_path
from ..derivation.model import ModelError
from .plan import SCENARIO_FILE, Campaign, Prepared

FORMAT = 1
CAMPAIGN_FILE, DISPERSIONS_FILE, ARRAYS, SUMMARY = (
    "campaign.toml", "dispersions.toml", "runs.zarr", "summary.csv")
BLOCK = 1024  # runs read at a time when streaming over the store
MAX_RUNS_PER_CHUNK = 32
# zstd's fastest level: the trajectories' bits barely compress (the channels
# are smooth but every mantissa differs), so the default level's extra work
# (2.9x the time here) bought well under 1 % of the bytes
COMPRESSORS = (ZstdCodec(level=1),)


@dataclass(frozen=True)
class RunResult:
    """What one run puts in the store."""

    run: int
    meta: str                 # JSON: status and the run's scalars
    values: np.ndarray        # the dispersed values (NaN when they could not be drawn)
    finals: np.ndarray        # final-state figures (NaN unless the run finished)
    rows: np.ndarray | None   # (K, width) kept channels, None unless the run finished

    @property
    def status(self) -> str:
        return json.loads(self.meta)["status"]


def runs_per_chunk(runs: int) -> int:
    """B: a chunk file holds this many runs (4 files per B runs in all).
    About 50 chunks at least, so a campaign's last chunks spread over the
    workers (a worker's last task is at most 1/50 of the campaign), and at
    most 32 runs a chunk, so the files stay small and a kill loses little."""
    return max(1, min(MAX_RUNS_PER_CHUNK, runs // 50))


def is_campaign(folder: Path) -> bool:
    return (Path(folder) / CAMPAIGN_FILE).is_file()


def create(folder, campaign: Campaign, prepared: Prepared, per_chunk: int | None = None) -> "Store":
    """Lay out an empty campaign in ``folder`` (which must not exist, or be an
    empty folder), ``per_chunk`` runs a chunk (default ``runs_per_chunk``)."""
    folder = Path(folder)
    parent = folder.parent if str(folder.parent) else Path(".")
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{folder.name}."))
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        (tmp / SCENARIO_FILE).write_text(campaign.scenario_toml)
        (tmp / DISPERSIONS_FILE).write_text(campaign.dispersions_toml)
        (tmp / CAMPAIGN_FILE).write_text(tomli_w.dumps(dict(
            format=FORMAT, seed=campaign.seed, runs=campaign.runs, keep=list(campaign.keep),
            dispersions_name=campaign.dispersions_name,
            scenario_sha256=_sha256(campaign.scenario_toml),
            dispersions_sha256=_sha256(campaign.dispersions_toml))))
        _arrays(tmp / ARRAYS, campaign.runs, prepared,
                runs_per_chunk(campaign.runs) if per_chunk is None else per_chunk)
        if folder.is_dir():
            folder.rmdir()  # empty (checked by the caller); replaced by the finished layout
        os.rename(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return Store(folder)


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


@contextmanager
def _reading(folder: Path, what: str):
    """A campaign file or array that cannot be read (a chunk file truncated,
    a file removed or edited by hand) as one line naming it, not a
    traceback from deep in Zarr, zstd, JSON or TOML."""
    try:
        yield
    except ModelError:
        raise
    except (OSError, RuntimeError, ValueError, KeyError, TypeError) as err:
        if isinstance(err, KeyError):
            reason = f"no {err.args[0]!r}"
        elif isinstance(err, OSError) and err.strerror:
            reason = err.strerror
        else:
            reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ModelError(what, f"cannot be read ({reason}): the campaign folder is damaged",
                         str(folder)) from None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _arrays(path: Path, n: int, p: Prepared, b: int) -> None:
    g = zarr.open_group(path, mode="w")
    t = p.times
    K = len(t)
    g.create_array("t", data=t, chunks=(K,))
    traj = g.create_array("traj", shape=(n, K, p.width), chunks=(b, K, max(p.width, 1)),
                          dtype="f8", fill_value=np.nan, compressors=COMPRESSORS)
    traj.attrs["channels"] = [[name, width] for name, width in p.channels]
    traj.attrs["flat"] = list(p.flat)
    traj.attrs["dof_names"] = list(p.scenario.model.dof_names)
    traj.attrs["dof_labels"] = list(p.scenario.model.dof_labels)
    traj.attrs["name"] = p.scenario.name
    values = g.create_array("values", shape=(n, len(p.value_columns)),
                            chunks=(b, max(len(p.value_columns), 1)), dtype="f8", fill_value=np.nan,
                            compressors=COMPRESSORS)
    values.attrs["columns"] = list(p.value_columns)
    final = g.create_array("final", shape=(n, len(p.final_columns)),
                           chunks=(b, max(len(p.final_columns), 1)), dtype="f8", fill_value=np.nan,
                           compressors=COMPRESSORS)
    final.attrs["columns"] = list(p.final_columns)
    g.create_array("meta", shape=(n,), chunks=(b,), dtype=str)


class Store:
    """An existing campaign folder."""

    def __init__(self, folder):
        self.folder = Path(folder)
        if not is_campaign(self.folder):
            raise ModelError("OUT", "not a campaign folder (no campaign.toml)", str(self.folder))
        # the arrays' layout and attributes are read here, so that a damaged
        # store is found before anything runs or is written
        with _reading(self.folder, ARRAYS):
            self.group = zarr.open_group(self.folder / ARRAYS, mode="r+")
            self.traj, self.values, self.final, self.meta = (
                self.group[k] for k in ("traj", "values", "final", "meta"))
            self.runs = self.meta.shape[0]
            self.per_chunk = self.meta.chunks[0]
            a = self.traj.attrs
            self.channels = [(str(name), int(w)) for name, w in a["channels"]]
            # the stored channels with one number per row (1-D in a trajectory file)
            self.flat = [str(x) for x in a["flat"]]
            self.dof_names, self.dof_labels = list(a["dof_names"]), list(a["dof_labels"])
            self.name = str(a["name"])
            self.value_columns = [str(c) for c in self.values.attrs["columns"]]
            self.final_columns = [str(c) for c in self.final.attrs["columns"]]

    def campaign(self) -> Campaign:
        """The campaign as made; its scenario and dispersion files must be the
        ones it was made with (a run of an edited scenario would mix two
        campaigns in one folder)."""
        with _reading(self.folder, CAMPAIGN_FILE):
            info = tomllib.loads((self.folder / CAMPAIGN_FILE).read_text())
        if info.get("format") != FORMAT:
            raise ModelError("format", f"campaign format {info.get('format')!r}, this kanechain "
                                       f"reads {FORMAT}", str(self.folder / CAMPAIGN_FILE))
        texts = {}
        for name in (SCENARIO_FILE, DISPERSIONS_FILE):
            with _reading(self.folder, name):
                texts[name] = (self.folder / name).read_text()
            # (a campaign made before the digests were recorded has none)
            digest = info.get(f"{Path(name).stem}_sha256")
            if digest is not None and digest != _sha256(texts[name]):
                raise ModelError(name, "changed since the campaign was made (its SHA-256 is not "
                                       "the one campaign.toml records): put the original back, "
                                       "or start a new campaign from the changed file",
                                 str(self.folder))
        with _reading(self.folder, CAMPAIGN_FILE):
            return Campaign(texts[SCENARIO_FILE], texts[DISPERSIONS_FILE], str(info["dispersions_name"]),
                            int(info["seed"]), int(info["runs"]), tuple(str(k) for k in info["keep"]))

    @property
    def times(self) -> np.ndarray:
        with _reading(self.folder, f"{ARRAYS}/t"):
            return self.group["t"][:]

    def clean(self) -> None:
        """Remove what a killed writer left: temporary chunk files."""
        for tmp in (self.folder / ARRAYS).rglob("*.partial"):
            tmp.unlink(missing_ok=True)

    def done(self) -> np.ndarray:
        """A boolean per run: its result is stored (and its chunk files are there)."""
        out = np.zeros(self.runs, bool)
        for start in range(0, self.runs, BLOCK):
            with _reading(self.folder, f"{ARRAYS}/meta"):
                metas = _parsed(self.meta[start:start + BLOCK])
            out[start:start + len(metas)] = [bool(m) for m in metas]
            self.check_chunks(start, metas)
        return out

    def check_chunks(self, start: int, metas: list[dict]) -> None:
        """The data chunk files of the runs ``start``, ``start + 1``, ... whose
        ``metas`` say ok.  Zarr reads a chunk file that is not there as its
        fill value, so a file deleted by hand (or left out of a copy) would
        read as NaN values and trajectories of runs on record as ok.  Only
        an ok run's chunks must exist: Zarr writes no file for a chunk that
        is all fill value, such as the final figures of a chunk of failed
        runs."""
        chunks = sorted({(start + k) // self.per_chunk for k, m in enumerate(metas)
                         if m.get("status") == "ok"})
        for name, array in (("traj", self.traj), ("values", self.values), ("final", self.final)):
            if array.size == 0:
                continue  # no column: Zarr writes no chunk at all
            for c in chunks:
                key = array.metadata.encode_chunk_key((c,) + (0,) * (array.ndim - 1))
                if not (self.folder / ARRAYS / name / key).is_file():
                    first = c * self.per_chunk
                    last = min(first + self.per_chunk, self.runs) - 1
                    runs = f"run {first}" if first == last else f"runs {first}-{last}"
                    raise ModelError(f"{ARRAYS}/{name}/{key}",
                                     f"missing (the chunk file of {runs}, stored as finished): "
                                     f"the campaign folder is damaged", str(self.folder))

    def done_runs(self, runs: list[int]) -> list[bool]:
        """Whether each of these runs is stored."""
        if not runs:
            return []
        with _reading(self.folder, f"{ARRAYS}/meta"):
            return [m != "" for m in self.meta.get_orthogonal_selection((np.array(runs),))]

    def batches(self, runs) -> list[list[int]]:
        """``runs`` grouped by the chunk that holds them, in order: the tasks
        (one writer per chunk at a time)."""
        out: dict[int, list[int]] = {}
        for run in sorted(runs):
            out.setdefault(run // self.per_chunk, []).append(run)
        return list(out.values())

    def write(self, results: list[RunResult]) -> None:
        """Results of runs of one or more chunks: the data of all of them,
        then their ``meta`` entries (from here on they count as done).  One
        assignment per array and chunk."""
        groups: dict[int, list[RunResult]] = {}
        for r in sorted(results, key=lambda r: r.run):
            groups.setdefault(r.run // self.per_chunk, []).append(r)
        data, meta = [], []
        for group in groups.values():
            kept = [r for r in group if r.rows is not None]
            if kept:
                data.append((self.traj, [r.run for r in kept], np.stack([r.rows for r in kept])))
            idx = [r.run for r in group]
            data.append((self.values, idx, np.stack([r.values for r in group])))
            data.append((self.final, idx, np.stack([r.finals for r in group])))
            meta.append((self.meta, idx, np.array([r.meta for r in group], dtype=str)))
        if all(_consecutive(runs) for _, runs, _ in data + meta):
            sync(_assign_all(data, meta))
        else:  # a resumed chunk with gaps: one assignment after the other
            for array, runs, values in data + meta:
                array.set_orthogonal_selection((np.array(runs),), values)

    def run_meta(self, i: int) -> dict:
        with _reading(self.folder, f"{ARRAYS}/meta"):
            meta, = _parsed([self.meta[i]])
        self.check_chunks(i, [meta])
        return meta

    def run_values(self, i: int) -> np.ndarray:
        with _reading(self.folder, f"{ARRAYS}/values"):
            return self.values[i]

    def run_rows(self, i: int) -> np.ndarray:
        with _reading(self.folder, f"{ARRAYS}/traj"):
            return self.traj[i]

    def channel(self, name: str, runs: np.ndarray) -> np.ndarray:
        """(len(runs), K, width) of one channel over the given runs."""
        at = 0
        for key, width in self.channels:
            if key == name:
                out = np.empty((len(runs), len(self.times), width))
                for b in range(0, len(runs), BLOCK):
                    idx = runs[b:b + BLOCK]
                    with _reading(self.folder, f"{ARRAYS}/traj"):
                        out[b:b + len(idx)] = self.traj.get_orthogonal_selection(
                            (idx, slice(None), slice(at, at + width)))
                return out
            at += width
        raise KeyError(name)

    def table(self):
        """Stream (run, meta, values row, final row) over every run, in order."""
        for start in range(0, self.runs, BLOCK):
            block = []
            for name, array in (("meta", self.meta), ("values", self.values), ("final", self.final)):
                with _reading(self.folder, f"{ARRAYS}/{name}"):
                    block.append(array[start:start + BLOCK])
            meta, values, final = block
            with _reading(self.folder, f"{ARRAYS}/meta"):
                metas = _parsed(meta)
            self.check_chunks(start, metas)
            for k in range(len(meta)):
                yield start + k, metas[k], values[k], final[k]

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


def _parsed(entries) -> list[dict]:
    """``meta`` entries as dicts; a run not stored yet (an empty entry) as {}."""
    return [json.loads(str(m)) if str(m) else {} for m in entries]


def _consecutive(runs: list[int]) -> bool:
    return runs[-1] - runs[0] + 1 == len(runs)


async def _assign_all(data, meta) -> None:
    """``array[runs] = values`` for every entry of ``data`` at once, then of
    ``meta``: in one call into Zarr's event loop.  Each call costs 0.1 ms
    to 0.4 ms of hand-over between threads (more when the loop's thread has
    slept through a run), and the assignments of one chunk's arrays (distinct
    chunk files) then wait on their encodings and file writes together; a
    chunk of four runs of the paper's panel took 6.5 ms as four calls and
    5.4 ms as one."""
    def assign(array, runs, values):
        return array.async_array.setitem(slice(runs[0], runs[-1] + 1), values)

    await asyncio.gather(*(assign(*entry) for entry in data))
    await asyncio.gather(*(assign(*entry) for entry in meta))


def _number(x) -> str:
    x = float(x)
    return "" if math.isnan(x) else repr(x)
