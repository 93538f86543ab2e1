"""The ``kanechain`` command: run, verify and plot scenarios, and their structural modes.

Exit status: 0 success; 1 the integration failed or ``verify --tol`` found
a drift above the tolerance; 2 bad input (one line naming file, table, key;
nothing written).  ``run`` loads no plotting or symbolic library (matplotlib
is imported by the figure functions when they draw, tqdm when a bar shows).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .analysis import verify
from .analysis.advice import step_warning
from .analysis.plotting import all_figures, conservation_figure
from .analysis.second_order import HUBS, notes, structural_system
from .campaign import commands as campaign_commands
from .derivation.model import ModelError
from .scenario.loader import load
from .simulation.integrate import IntegrationError, run
from .simulation.trajectory import load as load_trajectory

BAD_INPUT = 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="kanechain", description=(
        "Integrate a hub carrying chains of spinning bodies. Every table and key of "
        "a scenario file, and every key of a trajectory file: docs/scenario-format.md "
        "(in the kanechain source tree)."))
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="integrate a scenario and write its trajectory")
    r.add_argument("scenario", help="scenario file (.toml)")
    r.add_argument("-o", "--output", required=True, help="trajectory file to write (.npz)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    v = sub.add_parser("verify", help="conservation drift of a scenario run or a trajectory")
    v.add_argument("input", help="scenario file (.toml, run first) or trajectory (.npz)")
    v.add_argument("--plot", metavar="FILE.png", help="write a conservation figure like Fig. B1")
    v.add_argument("--tol", type=float, help="exit 1 when a quantity that should be constant "
                                             "drifts (relative, max) more than this")
    v.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    g = sub.add_parser("plot", help="figures of a trajectory")
    g.add_argument("trajectory", help="trajectory file (.npz)")
    g.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the PNG files")
    m = sub.add_parser("modes", help="structural modes at the scenario's configuration (docs/modes.md)")
    m.add_argument("scenario", help="scenario file (.toml)")
    m.add_argument("--hub", choices=HUBS, default="free",
                   help="free: the free-flying spacecraft (6 rigid modes); fixed: the chains "
                        "cantilevered on a fixed hub")
    m.add_argument("-o", "--output", metavar="MODES.npz", help="write the modes here")
    m.add_argument("--plot", metavar="DIR", help="folder for drawings of the mode shapes")
    campaign_commands.add_parser(sub)
    return p


class _Progress:
    """A tqdm bar over simulated time, shown on a terminal once the run has
    taken more than a second (so short runs print nothing)."""

    def __init__(self, duration: float, enabled: bool):
        self.duration, self.enabled, self.bar = duration, enabled, None

    def __call__(self, t: float, steps: int, elapsed: float) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            if elapsed < 1.0 or t >= self.duration:
                return
            from tqdm import tqdm

            # started late: the first second of work is in `initial`, so the rate
            # and the time remaining come from the updates that follow
            self.bar = tqdm(total=self.duration, initial=t, unit="s", unit_scale=True, leave=False,
                            bar_format="{l_bar}{bar}| t = {n_fmt}/{total_fmt} s [{elapsed}<{remaining}]")
            return
        self.bar.update(min(t, self.duration) - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _simulate(path: str, quiet: bool):
    scenario = load(path)
    warn = step_warning(scenario)
    if warn:
        print(f"kanechain: {warn}", file=sys.stderr)
    progress = _Progress(scenario.simulation.duration, enabled=not quiet and sys.stderr.isatty())
    try:
        traj = run(scenario, progress=progress)
    finally:
        progress.close()
    return scenario, traj


def _summary(traj) -> str:
    rate = traj.steps / traj.wall_time if traj.wall_time > 0 else float("inf")
    rej = f", {traj.rejected} rejected" if traj.rejected else ""
    return (f"{traj.steps} steps{rej} in {traj.wall_time:.4g} s wall time "
            f"({rate:,.0f} steps/s), {len(traj.t)} rows, t = {traj.t[-1]:g} s")


def cmd_run(args) -> int:
    start = time.perf_counter()
    _, traj = _simulate(args.scenario, args.quiet)
    out = Path(args.output)
    if not out.parent.is_dir():
        raise ModelError("-o", f"folder {str(out.parent)!r} does not exist", out.name)
    traj.save(out)
    if not args.quiet:
        print(f"kanechain run: {_summary(traj)}")
        print(f"wrote {out} (process total {time.perf_counter() - start:.3g} s)")
    return 0


def cmd_verify(args) -> int:
    if args.input.endswith(".npz"):
        traj = load_trajectory(args.input)
    else:
        _, traj = _simulate(args.input, args.quiet)
        print(f"kanechain verify: {_summary(traj)}")
    ds = verify.drifts(traj)
    print(verify.report(traj, ds))
    warn = verify.warning(traj)
    if warn:
        print(warn, file=sys.stderr)
    if args.plot:
        conservation_figure(traj, args.plot)
        print(f"wrote {args.plot}")
    if args.tol is not None:
        bad = [d for d in ds if d.expected_constant and d.relative and d.max > args.tol]
        if bad:
            print("drift above --tol " + f"{args.tol:g}: " + ", ".join(
                f"{d.quantity} {d.max:.3e}" for d in bad), file=sys.stderr)
            return 1
    return 0


def cmd_plot(args) -> int:
    traj = load_trajectory(args.trajectory)
    for path in all_figures(traj, args.output):
        print(f"wrote {path}")
    return 0


def cmd_modes(args) -> int:
    # scipy (the eigensolver) is loaded by this command only, like matplotlib by the figures
    from .analysis import modes as modal
    from .analysis import modes_file

    scenario = load(args.scenario)
    out = Path(args.output) if args.output else None
    if out is not None and not out.parent.is_dir():
        raise ModelError("-o", f"folder {str(out.parent)!r} does not exist", out.name)
    if args.plot and Path(args.plot).exists() and not Path(args.plot).is_dir():
        raise ModelError("--plot", f"{args.plot!r} is not a folder", args.plot)
    system = structural_system(scenario.model, args.hub)
    result = modal.solve(system)
    for line in notes(scenario):
        print(f"kanechain modes: note: {line}", file=sys.stderr)
    print(modal.table(result))
    if out is not None:
        modes_file.save(result, out, scenario.name)
        print(f"wrote {out}")
    if args.plot:
        from .analysis.mode_figures import MAX_DRAWN, mode_figures

        for path in mode_figures(scenario, result, system.dofs, args.plot):
            print(f"wrote {path}")
        if len(result.omega_n) > MAX_DRAWN:
            print(f"drew the first {MAX_DRAWN} of {len(result.omega_n)} modes")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return {"run": cmd_run, "verify": cmd_verify, "plot": cmd_plot,
                "modes": cmd_modes, "mc": campaign_commands.main}[args.command](args)
    except ModelError as err:
        print(f"kanechain: {err}", file=sys.stderr)
        return BAD_INPUT
    except IntegrationError as err:
        print(f"kanechain: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("kanechain: interrupted, nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
