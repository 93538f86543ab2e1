"""``kanechain mc run | resume | scenario | trajectory | summary``
(docs/monte-carlo.md).

Exit status as for the other commands: 0 done (a campaign whose runs failed
is done too: each failure is on record with its reason), 2 bad input (one
line naming the file, the entry and the key, or the argument; nothing
written), 130 interrupted (the finished runs are kept: ``mc resume``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from .. import arguments
from ..atomic import atomic_path
from ..analysis.advice import drift_tolerance
from ..derivation.model import ModelError
from ..scenario.loader import from_dict, inline_csv, read_document
from ..simulation.integrate import run as integrate
from ..simulation.trajectory import Trajectory

# The campaign modules are imported by the commands that use them: the
# ``kanechain`` parser builds these subcommands on every call, and a plain
# ``kanechain run`` must not load SciPy, Zarr, tqdm or Dask.


# The driver holds a few numbers per run (which are done, the summary's columns): beyond
# this many runs its arrays alone reach gigabytes, and a campaign of 1e12 runs failed on
# its first allocation after OUT was made.
MAX_RUNS = 10**8


def add_parser(sub) -> None:
    mc = sub.add_parser("mc", help="Monte Carlo campaigns (docs/monte-carlo.md)")
    s = mc.add_subparsers(dest="mc_command", required=True)
    r = s.add_parser("run", help="run a campaign of dispersed scenarios into a store OUT")
    r.add_argument("scenario", help="nominal scenario file (.toml)")
    r.add_argument("--dispersions", required=True, metavar="DISP", help="dispersion file (.toml)")
    r.add_argument("-n", "--runs", type=int, required=True, metavar="N", help="number of runs")
    r.add_argument("--seed", type=int, required=True, metavar="S", help="seed (integer >= 0)")
    r.add_argument("-o", "--output", required=True, metavar="OUT", help="campaign folder to create")
    r.add_argument("--keep", metavar="CHANNELS", help="comma-separated trajectory keys to store "
                                                     "(default: all)")
    r.add_argument("--output-dt", type=float, metavar="DT", help="stored sample interval "
                                                               "(default: the scenario's output_dt)")
    r.add_argument("--runs-per-chunk", type=int, metavar="B", help="runs stored per chunk file "
                                                                 "(default: N/50, 1 to 32)")
    _executor_arguments(r)
    e = s.add_parser("resume", help="finish an interrupted campaign")
    e.add_argument("out", metavar="OUT", help="campaign folder")
    _executor_arguments(e)
    c = s.add_parser("scenario", help="the exact scenario file of one run")
    c.add_argument("out", metavar="OUT")
    c.add_argument("run", type=int, metavar="RUN", help="run number (from 0)")
    c.add_argument("-o", "--output", required=True, metavar="RUN.toml")
    t = s.add_parser("trajectory", help="one run's trajectory file, as kanechain run writes it")
    t.add_argument("out", metavar="OUT")
    t.add_argument("run", type=int, metavar="RUN", help="run number (from 0)")
    t.add_argument("-o", "--output", required=True, metavar="RUN.npz")
    m = s.add_parser("summary", help="statistics, worst runs and figures of a campaign")
    m.add_argument("out", metavar="OUT")
    m.add_argument("--plot", metavar="DIR", help="write the figures (PNG) into this folder")
    m.add_argument("--worst", type=int, default=5, metavar="K", help="list this many worst runs")
    m.add_argument("--worst-by", default="final.attitude_error", metavar="COLUMN",
                   help="final-state column ranking the worst runs (largest |value|)")


def _executor_arguments(p) -> None:
    p.add_argument("--workers", type=int, metavar="K", help="local worker processes "
                                                           "(default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster "
                                                         "(tcp://host:port or a scheduler file)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no report")


def main(args: argparse.Namespace) -> int:
    handlers = {"run": cmd_run, "resume": cmd_resume, "scenario": cmd_scenario,
                "trajectory": cmd_trajectory, "summary": cmd_summary}
    try:
        return handlers[args.mc_command](args)
    except KeyboardInterrupt:
        out = getattr(args, "output", None) if args.mc_command == "run" else getattr(args, "out", None)
        print(f"kanechain mc: interrupted; the finished runs are kept (kanechain mc resume {out})",
              file=sys.stderr)
        return 130


# -- mc run / resume ---------------------------------------------------------

def cmd_run(args) -> int:
    import tomllib

    import tomli_w

    from .plan import Campaign, channel_shapes, prepare
    from .store import create

    for flag, value, low in (("-n", args.runs, 1), ("--seed", args.seed, 0),
                             ("--runs-per-chunk", 1 if args.runs_per_chunk is None else args.runs_per_chunk, 1)):
        if value < low:
            raise ModelError(flag, f"must be >= {low}, got {value}")
    if args.runs > MAX_RUNS:
        raise ModelError("-n", f"a campaign has at most {MAX_RUNS:.0e} runs, got {args.runs}")
    if args.runs_per_chunk is not None and args.runs_per_chunk > args.runs:
        # a chunk is allocated whole when written: 1e9 runs a chunk was a 7.8 TiB array
        raise ModelError("--runs-per-chunk", f"at most -n ({args.runs}) runs a chunk, "
                                             f"got {args.runs_per_chunk}")
    workers = _workers(args)
    src = arguments.scenario_input(args.scenario)
    disp_path = arguments.scenario_input(args.dispersions, "--dispersions", "a dispersion file")
    out = arguments.new_folder(args.output, "-o", _resume_hint(args.output))
    doc = read_document(src)
    try:
        from_dict(doc, src.parent)
        # the campaign's record holds the knots of its CSV files, not their names: every
        # run, a resume and mc scenario read them from it, wherever they are started
        doc = inline_csv(doc, src.parent)
    except ModelError as err:
        raise err.with_source(src.name) from None
    if args.output_dt is not None:
        doc["simulation"]["output_dt"] = args.output_dt
        try:
            from_dict(doc)
        except ModelError as err:
            raise ModelError("--output-dt", err.message) from None
    text = tomli_w.dumps(doc)
    assert tomllib.loads(text) == doc, "the scenario document does not round-trip through TOML"
    try:
        disp_text = disp_path.read_text(encoding="utf-8")
    except OSError as err:
        raise ModelError("(file)", f"cannot read: {err.strerror}", str(disp_path)) from None
    except UnicodeDecodeError as err:
        raise ModelError("(file)", f"not a dispersion file: byte {err.start} is not UTF-8 text "
                                   "(a TOML file is UTF-8)", disp_path.name) from None
    keep = tuple(channel_shapes(doc)) if args.keep is None else _keep(args.keep)
    campaign = Campaign(text, disp_text, disp_path.name, args.seed, args.runs, keep)
    prepared = prepare(campaign)
    client = _client(args)
    store = create(out, campaign, prepared, args.runs_per_chunk)
    return _execute(store, prepared, workers, client, args.quiet)


def cmd_resume(args) -> int:
    from .plan import prepare
    from .store import Store

    workers = _workers(args)
    store = Store(args.out)
    prepared = prepare(store.campaign())
    client = _client(args)
    return _execute(store, prepared, workers, client, args.quiet)


def _workers(args) -> int | None:
    from .executor import default_workers

    if args.workers is not None and args.scheduler is not None:
        raise ModelError("--workers", "give --workers (local) or --scheduler (Dask), not both")
    if args.scheduler is not None:
        return None
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1:
        raise ModelError("--workers", f"must be >= 1, got {workers}")
    return workers


def _client(args):
    from .executor import connect

    return None if args.scheduler is None else connect(args.scheduler)


def _keep(text: str) -> tuple[str, ...]:
    """--keep's channel names, in order, each once."""
    names = tuple(dict.fromkeys(k.strip() for k in text.split(",") if k.strip()))
    if not names:
        raise ModelError("--keep", f"no channel named in {text!r} (comma-separated trajectory "
                                   "keys, e.g. theta,sigma_BN)")
    return names


def _resume_hint(out: str) -> str:
    from .store import is_campaign

    if is_campaign(Path(out)):
        return f" (to finish a campaign there: kanechain mc resume {out})"
    return " and is not an empty folder (mc run creates the campaign folder)"


MAX_REPORTED = 10  # failed runs named on the terminal; all are in summary.csv


def _execute(store, prepared, workers, client, quiet: bool) -> int:
    from tqdm import tqdm

    from .executor import run_dask, run_local

    store.clean()
    done = store.done()
    todo = [i for i in range(store.runs) if not done[i]]
    bar = tqdm(total=store.runs, initial=store.runs - len(todo), unit="run", file=sys.stderr,
               disable=quiet or not sys.stderr.isatty(), smoothing=0.05, dynamic_ncols=True)
    failed = []

    def notify(message: str) -> None:
        bar.write(f"kanechain mc: {message}", file=sys.stderr)

    def on_done(outcomes):
        bar.update(len(outcomes))
        for run, status in outcomes:
            if status != "ok":
                failed.append(run)
                if len(failed) <= MAX_REPORTED:
                    notify(f"run {run}: {status}")

    batches = store.batches(todo)
    start = time.perf_counter()
    try:
        if client is None:
            run_local(prepared, store, batches, workers, on_done, notify)
        else:
            try:
                run_dask(prepared, store, batches, client, on_done)
            finally:
                client.close()
    finally:
        bar.close()
    wall = time.perf_counter() - start
    summary = store.write_summary()
    if not quiet:
        where = (f"{workers} local worker{'s' if workers != 1 else ''}" if client is None
                 else "the Dask cluster")
        rate = f", {len(todo) / wall:.3g} runs/s" if todo and wall > 0 else ""
        more = f" (first {MAX_REPORTED} named above)" if len(failed) > MAX_REPORTED else ""
        if todo:
            print(f"kanechain mc: {len(todo)} runs on {where} in {wall:.3g} s{rate}; "
                  f"{len(failed)} of them failed{more}")
        else:   # a resume of a finished campaign
            print(f"kanechain mc: nothing left to run: all {store.runs} runs are stored")
        print(f"wrote {store.folder} ({store.runs} runs) and {summary}")
    return 0


# -- mc scenario / trajectory ------------------------------------------------

def _run_record(out: str, run: int):
    """(store, prepared, meta, values) of a finished run, or a ModelError."""
    from .draws import unflatten
    from .plan import prepare
    from .store import Store

    store = Store(out)
    if not 0 <= run < store.runs:
        raise ModelError("RUN", f"no run {run}: the campaign has runs 0 to {store.runs - 1}")
    meta = store.run_meta(run)
    if not meta:
        raise ModelError("RUN", f"run {run} has not run yet (kanechain mc resume {out})")
    prepared = prepare(store.campaign())
    row = store.run_values(run)
    if not prepared.value_columns or not all(x == x for x in row):
        values = None
    else:
        values = unflatten(prepared.dispersions, row)
    return store, prepared, meta, values


def _scenario_text(out: str, run: int) -> tuple[str, dict]:
    import tomli_w

    from .draws import scenario_document

    store, prepared, meta, values = _run_record(out, run)
    if values is None and prepared.value_columns:
        raise ModelError("RUN", f"run {run} has no drawn values ({meta['status']})")
    doc = scenario_document(prepared.nominal, prepared.dispersions, values or [])
    head = (f"# Run {run} of the Monte Carlo campaign {store.folder.name} "
            f"(seed {prepared.campaign.seed}), status: {meta['status']}.\n"
            "# Every dispersed value is written in: `kanechain run` of this file "
            "reproduces the run bit for bit.\n")
    return head + tomli_w.dumps(doc), meta


def cmd_scenario(args) -> int:
    path = _output(args.output, args.out, ".toml")
    text, _ = _scenario_text(args.out, args.run)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)
    print(f"wrote {path}")
    return 0


def cmd_trajectory(args) -> int:
    from .draws import scenario_document

    path = _output(args.output, args.out, ".npz")
    store, prepared, meta, values = _run_record(args.out, args.run)
    if meta["status"] != "ok":
        raise ModelError("RUN", f"run {args.run} has no trajectory: {meta['status']}")
    layout = store.channels
    scenario = from_dict(scenario_document(prepared.nominal, prepared.dispersions, values or []))
    if {name for name, _ in layout} != set(prepared.all_channels) or prepared.unstored:
        # not all of the run's trajectory is stored: the record reproduces the run exactly
        why = (f"has keys the store does not hold ({', '.join(prepared.unstored)})"
               if prepared.unstored else f"was stored with --keep {','.join(n for n, _ in layout)}")
        print(f"kanechain mc: run {args.run} {why}; integrating it again from its record",
              file=sys.stderr)
        traj = integrate(scenario)
        traj.wall_time = 0.0
    else:
        rows, at, arrays = store.run_rows(args.run), 0, {}
        for name, width in layout:
            block = rows[:, at:at + width]
            arrays[name] = block[:, 0].copy() if name in store.flat else block.copy()
            at += width
        traj = Trajectory(dof_names=np.array(store.dof_names, dtype=str),
                          dof_labels=np.array(store.dof_labels, dtype=str),
                          name=store.name, m_sc=meta["m_sc"], mu=meta["mu"],
                          nonconservative=tuple(meta["nonconservative"]), steps=meta["steps"],
                          rejected=meta["rejected"],
                          # kanechain run's, from the run's scenario and step count
                          drift_tol=drift_tolerance(scenario, int(meta["steps"])), **arrays)
    traj.save(path)
    print(f"wrote {path}")
    return 0


def _campaign_files(out: str) -> list[Path]:
    """The files of the campaign folder OUT: inputs no output may replace."""
    folder = Path(out)
    return [p for p in folder.iterdir() if p.is_file()] if folder.is_dir() else []


def _output(name: str, out: str, suffix: str) -> Path:
    """The -o file of mc scenario / trajectory: a ``suffix`` file, not one of OUT's."""
    return arguments.output_file(name, "-o", (suffix,), inputs=_campaign_files(out))


# -- mc summary --------------------------------------------------------------

def cmd_summary(args) -> int:
    from . import statistics
    from .store import Store

    store = Store(args.out)
    if args.worst < 0:
        raise ModelError("--worst", f"must be >= 0, got {args.worst}")
    if args.worst_by not in store.final_columns:
        raise ModelError("--worst-by", f"no column {args.worst_by!r} (columns: "
                                       f"{', '.join(store.final_columns)})")
    if args.plot:
        from .figures import FILES

        arguments.output_folder(args.plot, "--plot", FILES, inputs=_campaign_files(args.out))
    t = statistics.table(store)
    ok = t.ok
    failures = [(int(r), s) for r, s in zip(t.runs, t.status) if s != "ok"]
    print(f"campaign {store.folder}: {len(t.runs)} runs, {int(ok.sum())} ok, "
          f"{len(failures)} not ok")
    for run, status in failures[:MAX_REPORTED]:
        print(f"  run {run}: {status}")
    if len(failures) > MAX_REPORTED:
        print(f"  ... {len(failures) - MAX_REPORTED} more in {store.folder / 'summary.csv'}")
    print("\nfinal-state figures over the finished runs:")
    print(statistics.describe(t.final_columns, t.finals[ok]))
    if t.value_columns:
        print("\ndispersed values over all runs:")
        print(statistics.describe(t.value_columns, t.values))
    if args.worst > 0 and ok.any():
        print(f"\nworst {min(args.worst, int(ok.sum()))} runs by |{args.worst_by}|:")
        for run, score in statistics.worst(t, args.worst_by, args.worst):
            i = int(np.flatnonzero(t.runs == run)[0])
            drawn = ", ".join(f"{c} = {t.values[i, j]:.6g}" for j, c in enumerate(t.value_columns))
            print(f"  run {run}: {args.worst_by} = {score:.6g}; {drawn}")
    if args.plot:
        from .figures import all_figures

        for path in all_figures(store, t, args.plot):
            print(f"wrote {path}")
    return 0
