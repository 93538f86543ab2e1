"""What a campaign is, and what every process derives from it once.

A ``Campaign`` is plain text and numbers (the scenario as run, the dispersion
file, seed, number of runs, retained channels), so it is what the driver
sends to workers and what the store keeps; ``prepare`` turns it into the
parsed scenario document, the checked dispersions and the column layouts,
identically in every process.
"""

from __future__ import annotations

import copy
import hashlib
import tomllib
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from ..derivation.model import ModelError
from ..scenario.loader import from_dict
from ..scenario import QUANTITIES, Scenario, affected
from ..simulation.integrate import run as integrate
from ..simulation.trajectory import Trajectory
from . import figures_of_merit
from .dispersions import Dispersion
from .dispersions import read as read_dispersions
from .draws import column_names

SCENARIO_FILE = "scenario.toml"  # the nominal scenario as every run starts from it


@dataclass(frozen=True)
class Campaign:
    scenario_toml: str       # the nominal scenario document (output_dt applied), TOML
    dispersions_toml: str    # the dispersion file, verbatim
    dispersions_name: str    # its file name, for messages
    seed: int
    runs: int
    keep: tuple[str, ...]    # stored trajectory channels

    @cached_property
    def digest(self) -> str:
        h = hashlib.sha256()
        for part in (self.scenario_toml, self.dispersions_toml, self.dispersions_name,
                     str(self.seed), str(self.runs), ",".join(self.keep)):
            h.update(part.encode())
            h.update(b"\0")
        return h.hexdigest()


def channel_shapes(nominal: dict) -> dict[str, tuple]:
    """Every per-row array a run of this scenario writes to its trajectory
    file, with its shape per row (``()`` for one number per row), read off a
    one-step run of the nominal document, so the layout follows whatever the
    integrator records.  ``t`` is one of them: the loop records the times it
    reached, which may differ from the nominal grid by round-off."""
    return _shapes(_one_step(nominal))


def _one_step(nominal: dict) -> Trajectory:
    probe = copy.deepcopy(nominal)
    probe["simulation"]["duration"] = probe["simulation"]["dt"]
    probe["simulation"]["output_dt"] = probe["simulation"]["dt"]
    return integrate(from_dict(probe))


def _shapes(traj: Trajectory) -> dict[str, tuple]:
    rows = traj.t.shape[0]
    return {f.name: getattr(traj, f.name).shape[1:] for f in fields(Trajectory)
            if f.name not in ("dof_names", "dof_labels", "drift_tol") and isinstance(getattr(traj, f.name), np.ndarray)
            and getattr(traj, f.name).shape[:1] == (rows,)}


def conserved(scenario: Scenario) -> tuple[str, ...]:
    """The quantities the nominal scenario keeps constant (their drift is a
    final-state figure)."""
    free = affected(scenario.nonconservative())
    return tuple(q for q in QUANTITIES if q not in free)


@dataclass(frozen=True)
class Prepared:
    campaign: Campaign
    nominal: dict                         # the parsed scenario document
    scenario: Scenario                    # the nominal scenario
    dispersions: tuple[Dispersion, ...]
    value_columns: tuple[str, ...]
    channels: tuple[tuple[str, int], ...]  # kept channels and their columns per row
    flat: tuple[str, ...]                 # the kept channels with one number per row
    all_channels: tuple[str, ...]         # every channel a run has
    final_columns: tuple[str, ...]
    conserved: tuple[str, ...]
    # the keys a run's trajectory file has beyond the channels (the interface layer's:
    # [output], [[load]], ...), which the store does not hold: mc trajectory integrates again
    unstored: tuple[str, ...] = ()

    @property
    def times(self) -> np.ndarray:
        return self.scenario.simulation.output_times()

    @property
    def width(self) -> int:
        return sum(w for _, w in self.channels)


def prepare(campaign: Campaign) -> Prepared:
    """Parse and check everything; errors are ModelErrors naming the file."""
    try:
        nominal = tomllib.loads(campaign.scenario_toml)
        scenario = from_dict(nominal)
    except ModelError as err:
        raise err.with_source(SCENARIO_FILE) from None
    dispersions = read_dispersions(campaign.dispersions_toml, campaign.dispersions_name, nominal)
    probe = _one_step(nominal)
    shapes = _shapes(probe)
    unknown = [k for k in campaign.keep if k not in shapes]
    if unknown:
        raise ModelError("--keep", f"no trajectory channel {unknown[0]!r} in this scenario "
                                   f"(channels: {', '.join(shapes)})")
    cons = conserved(scenario)
    finals = figures_of_merit.names(scenario.model.dof_names, scenario.controller is not None, cons)
    keep = ("t", *(k for k in campaign.keep if k != "t"))  # every run keeps its times
    return Prepared(campaign, nominal, scenario, dispersions, tuple(column_names(dispersions)),
                    tuple((k, int(np.prod(shapes[k]))) for k in keep),
                    tuple(k for k in keep if shapes[k] == ()), tuple(shapes), tuple(finals), cons,
                    tuple(probe.extra))
