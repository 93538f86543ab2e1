"""The ``kanechain`` command: run, verify and plot scenarios, and their structural modes.

Exit status: 0 success; 1 ``verify`` found a conserved quantity drifting
past its tolerance; 2 misuse or bad input (one line naming the argument, or
the file, table and key; nothing written); 3 the integration diverged or
could not go on (one line saying when and what; nothing written unless
``--keep-partial``); 141 standard output's reader left (``| head``).
``run`` loads no plotting or symbolic library (matplotlib is imported by the
figure functions when they draw, tqdm when a bar shows).

Every file argument is checked before any work (``arguments``).  A command
group is one function adding its subparsers, each with ``handler`` set, to
``COMMANDS``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from . import arguments
from .analysis import linearize as linear
from .analysis import plausibility, verify
from .analysis.advice import UNFACTORABLE, step_warning
from .analysis.plotting import FIGURES, all_figures, conservation_figure
from .analysis.second_order import HUBS, notes, structural_system
from .campaign import commands as campaign_commands
from .arguments import Misuse
from .derivation.model import ModelError
from .generated._kernels import KernelError
from .scenario import QUANTITIES
from .scenario.loader import load
from .simulation.integrate import IntegrationError, run
from .simulation.trajectory import Trajectory
from .simulation.trajectory import load as load_trajectory

_IMPORTED = time.perf_counter()

OK, DRIFTED, BAD_INPUT, DIVERGED = 0, 1, 2, 3
BROKEN_PIPE = 141   # 128 + SIGPIPE: what the shell reports for a tool its reader left

# what run -o can write, by suffix: the Trajectory method that writes it
TRAJECTORY_WRITERS = {s: m for s, m in ((".npz", "save"), (".csv", "to_csv"))
                      if hasattr(Trajectory, m)}
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
PLOT_FILES = tuple(FIGURES)


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one Misuse line (exit 2), not
    the usage text."""

    def error(self, message):
        raise Misuse(f"{message} (see {self.prog} --help)")


def _positive(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (x > 0.0 and math.isfinite(x)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return x


def _add_run(sub) -> None:
    r = sub.add_parser("run", help="integrate a scenario and write its trajectory")
    r.add_argument("scenario", help="scenario file (.toml)")
    r.add_argument("-o", "--output", required=True,
                   help=f"trajectory file to write ({', '.join(TRAJECTORY_WRITERS)})")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no log")
    r.add_argument("--keep-partial", action="store_true",
                   help="when the run diverges, write the rows recorded before it (exit 3 still)")
    r.set_defaults(handler=cmd_run)


def _add_verify(sub) -> None:
    v = sub.add_parser("verify", help="conservation drift of a scenario run or a trajectory")
    v.add_argument("input", help="scenario file (.toml, run first) or trajectory (.npz)")
    v.add_argument("--plot", metavar="FILE.png",
                   help="write a conservation figure like Fig. B1 (.png, .pdf or .svg)")
    v.add_argument("--tol", type=_positive,
                   help="exit 1 when a quantity that should be constant drifts (relative, max) "
                        "more than this; default: set by the integrator and step of the run")
    v.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    v.set_defaults(handler=cmd_verify)


def _add_plot(sub) -> None:
    g = sub.add_parser("plot", help="figures of a trajectory")
    g.add_argument("trajectory", help="trajectory file (.npz)")
    g.add_argument("-o", "--output", required=True, metavar="DIR",
                   help=f"folder for the figures ({', '.join(PLOT_FILES)})")
    g.set_defaults(handler=cmd_plot)


def _add_modes(sub) -> None:
    m = sub.add_parser("modes", help="structural modes at the scenario's configuration (docs/modes.md)")
    m.add_argument("scenario", help="scenario file (.toml)")
    m.add_argument("--hub", choices=HUBS, default="free",
                   help="free: the free-flying spacecraft (6 rigid modes); fixed: the chains "
                        "cantilevered on a fixed hub")
    m.add_argument("-o", "--output", metavar="MODES.npz", help="write the modes here")
    m.add_argument("--plot", metavar="DIR", help="folder for drawings of the mode shapes")
    m.set_defaults(handler=cmd_modes)


def _at(text: str):
    if text == linear.EQUILIBRIUM:
        return text
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a time in s or 'equilibrium', got {text!r}") from None
    if not (x >= 0.0 and math.isfinite(x)):
        raise argparse.ArgumentTypeError(f"must be a finite time >= 0 s, got {text!r}")
    return x


def _add_linearize(sub) -> None:
    g = sub.add_parser("linearize", help="A, B, C, D about a state of the scenario (docs/linearize.md)")
    g.add_argument("scenario", help="scenario file (.toml)")
    g.add_argument("--at", type=_at, default=0.0, metavar="TIME",
                   help="linearize about the state at TIME s of the run (default 0: the initial "
                        "state), or 'equilibrium': at rest, the hinges where their springs balance")
    g.add_argument("--inputs", nargs="+", default=["*"], metavar="NAME",
                   help="input names or patterns, e.g. 'loads.L_B[*]' '*.u_motor' (default: all)")
    g.add_argument("--outputs", nargs="+", metavar="NAME",
                   help="state names or patterns, e.g. 'hub.sigma_BN[*]' '*.theta' (default: the state)")
    g.add_argument("-o", "--output", required=True, metavar="LIN.npz", help="write the model here")
    g.set_defaults(handler=cmd_linearize)


def _add_mc(sub) -> None:
    campaign_commands.add_parser(sub)
    sub.choices["mc"].set_defaults(handler=campaign_commands.main)


COMMANDS = [_add_run, _add_verify, _add_plot, _add_modes, _add_linearize, _add_mc]


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="kanechain", description=(
        "Integrate a hub carrying chains of spinning bodies. Every table and key of "
        "a scenario file, and every key of a trajectory file: docs/scenario-format.md "
        "(in the kanechain source tree)."),
        epilog="exit status: 0 success, 1 verify found a drift, 2 misuse or bad input "
               "(nothing written), 3 the integration diverged")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in COMMANDS:
        add(sub)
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


def _warn(text: str) -> None:
    text = text.removeprefix("warning: ")
    print(f"kanechain: warning: {text}", file=sys.stderr)


def _plan(scenario, source) -> str:
    """The line printed before integrating."""
    sim = scenario.simulation
    name = scenario.name or source.name
    if sim.integrator == "rk4":
        steps = math.ceil(sim.duration / sim.dt * (1.0 - 1e-12))
        grid = (f"rk4, dt = {sim.dt:g} s, duration = {sim.duration:g} s, "
                f"{steps} step{'s' if steps != 1 else ''}")
    else:
        method = "implicit radau5" if sim.integrator == "implicit" else sim.integrator
        grid = (f"{method} (rtol {sim.rtol:g}, atol {sim.atol:g}), first step dt = {sim.dt:g} s, "
                f"duration = {sim.duration:g} s, adaptive steps")
    return f"{name}: {scenario.model.n_total} DOF, {grid}"


def _simulate(path, quiet: bool, command: str):
    scenario = load(path)
    try:
        warnings = [step_warning(scenario), *plausibility.warnings(scenario)]
    except ModelError as err:   # numbers whose products leave double precision
        raise err.with_source(path.name) from None
    except (np.linalg.LinAlgError, KernelError):
        raise ModelError("(model)", UNFACTORABLE, path.name) from None
    for text in warnings:
        if text:
            _warn(text)
    if not quiet:
        print(f"kanechain {command}: {_plan(scenario, path)}", flush=True)
    progress = _Progress(scenario.simulation.duration, enabled=not quiet and sys.stderr.isatty())
    try:
        traj = run(scenario, progress=progress)
    finally:
        progress.close()
    return scenario, traj


def process_seconds() -> float:
    """Wall time since this process started, interpreter start-up and imports
    included (Linux: the start time in /proc/self/stat); elsewhere since this
    module was imported."""
    try:
        with open("/proc/self/stat") as fh:
            start = int(fh.read().rsplit(")", 1)[1].split()[19]) / os.sysconf("SC_CLK_TCK")
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - start
        if 0.0 <= age < 1e7:
            return age
    except (OSError, ValueError, IndexError, AttributeError):
        pass
    return time.perf_counter() - _IMPORTED


def _summary(traj) -> str:
    rate = traj.steps / traj.wall_time if traj.wall_time > 0 else float("inf")
    rej = f", {traj.rejected} rejected" if traj.rejected else ""
    return (f"{traj.steps} steps{rej}, {len(traj.t)} rows to t = {traj.t[-1]:g} s; integration "
            f"{traj.wall_time:.3g} s ({rate:,.0f} steps/s)")


def _write_trajectory(traj, out) -> None:
    getattr(traj, TRAJECTORY_WRITERS[out.suffix.lower()])(out)


def cmd_run(args) -> int:
    src = arguments.scenario_input(args.scenario)
    out = arguments.output_file(args.output, "-o", TRAJECTORY_WRITERS, inputs=[src])
    try:
        _, traj = _simulate(src, args.quiet, "run")
    except IntegrationError as err:
        if args.keep_partial and err.partial is not None:
            _write_trajectory(err.partial, out)
            print(f"kanechain: {err}; kept {len(err.partial.t)} rows to t = {err.partial.t[-1]:g} s "
                  f"in {out}", file=sys.stderr)
            return DIVERGED
        raise
    _write_trajectory(traj, out)
    if not args.quiet:
        print(f"kanechain run: {_summary(traj)}; process total {process_seconds():.3g} s "
              f"(imports included)")
        print(f"wrote {out}")
    return OK


def _tolerances(args, traj) -> tuple[dict, str]:
    """Quantity -> tolerance, and where it comes from."""
    if args.tol is not None:
        return {q: args.tol for q in QUANTITIES}, "--tol"
    if traj.drift_tol is not None:
        return dict(zip(QUANTITIES, traj.drift_tol)), "the defaults of this run's integrator and step"
    return {}, ""


def cmd_verify(args) -> int:
    p, kind = arguments.input_file(args.input, "input")
    if kind not in ("npz", "text"):
        raise Misuse(f"input {args.input}: is {arguments.KIND_TEXT[kind]}, not a scenario (.toml) "
                     f"or a trajectory (.npz)")
    if args.plot:
        arguments.output_file(args.plot, "--plot", FIGURE_SUFFIXES, inputs=[p])
    if kind == "npz":
        traj = load_trajectory(p)
    else:
        _, traj = _simulate(p, args.quiet, "verify")
        print(f"kanechain verify: {_summary(traj)}")
    ds = verify.drifts(traj)
    print(verify.report(traj, ds))
    warn = verify.warning(traj)
    if warn:
        _warn(warn)
    if args.plot:
        conservation_figure(traj, args.plot)
        print(f"wrote {args.plot}")
    tols, why = _tolerances(args, traj)
    if not tols:
        print("no tolerance: the file records none and --tol was not given")
        return OK
    print(f"tolerance ({why}): " + ", ".join(f"{q} {tol:.3g}" for q, tol in tols.items()))
    bad = [d for d in ds if d.expected_constant and d.relative and not d.max <= tols[d.quantity]]
    if bad:
        print("kanechain verify: drift above the tolerance: " + ", ".join(
            f"{d.quantity} {d.max:.3e} > {tols[d.quantity]:.3g}" for d in bad), file=sys.stderr)
        return DRIFTED
    return OK


def cmd_plot(args) -> int:
    src = arguments.trajectory_input(args.trajectory)
    folder = arguments.output_folder(args.output, "-o", PLOT_FILES, inputs=[src])
    traj = load_trajectory(src)
    for path in all_figures(traj, folder):
        print(f"wrote {path}")
    return OK


def cmd_modes(args) -> int:
    # scipy (the eigensolver) is loaded by this command only, like matplotlib by the figures
    from .analysis import modes as modal
    from .analysis import modes_file

    src = arguments.scenario_input(args.scenario)
    out = arguments.output_file(args.output, "-o", (".npz",), inputs=[src]) if args.output else None
    if args.plot:
        arguments.output_folder(args.plot, "--plot", (), inputs=[src])
    scenario = load(src)
    system = structural_system(scenario.model, args.hub)
    result = modal.solve(system)
    if args.plot:   # the figures' names follow the modes: checked again with them
        from .analysis.mode_figures import figure_names

        arguments.output_folder(args.plot, "--plot", figure_names(result), inputs=[src])
    for line in notes(scenario):
        print(f"kanechain modes: note: {line}", file=sys.stderr)
    print(modal.table(result, dict(zip(scenario.model.dof_names, scenario.model.dof_labels))))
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


def cmd_linearize(args) -> int:
    src = arguments.scenario_input(args.scenario)
    out = arguments.output_file(args.output, "-o", (".npz",), inputs=[src])
    lin = linear.linearize(load(src), at=args.at, inputs=args.inputs, outputs=args.outputs)
    print(linear.summary(lin))
    linear.save(lin, out)
    print(f"wrote {out}")
    return OK


def main(argv=None) -> int:
    try:
        args = _parser().parse_args(argv)
        # a number out of range shows as inf or NaN and is caught as such, not as
        # numpy's warning text in front of the user
        with np.errstate(all="ignore"):
            status = args.handler(args)
        sys.stdout.flush()   # here, so that a reader gone before the end is seen below
        return status
    except BrokenPipeError:
        # standard output's reader left (kanechain ... | head): stop there, quietly; the
        # interpreter's last flush at exit goes to /dev/null instead
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return BROKEN_PIPE
    except (Misuse, ModelError) as err:
        print(f"kanechain: {err}", file=sys.stderr)
        return BAD_INPUT
    except IntegrationError as err:
        print(f"kanechain: {err}; nothing written", file=sys.stderr)
        return DIVERGED
    except OSError as err:       # a write that failed after the checks (disk full, ...)
        print(f"kanechain: cannot write {err.filename or ''}: {err.strerror or err}", file=sys.stderr)
        return BAD_INPUT
    except SystemExit as done:   # --help
        return done.code if isinstance(done.code, int) else OK
    except KeyboardInterrupt:
        print("kanechain: interrupted, nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
