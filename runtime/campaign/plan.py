"""What a campaign is, and what every process derives from it once.

A ``Campaign`` is plain text and numbers (the scenario as run, the dispersion
file, seed, number of runs, retained channels), so it is what the driver
sends to workers and what the store keeps; ``prepare`` turns it into the
parsed scenario document, the checked dispersions and the column layouts,
identically in every process.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..derivation.model import ModelError
from ..scenario.loader import from_dict
from ..scenario import QUANTITIES, Scenario, affected
from ..simulation.trajectory import SPEC_KEYS
from . import figures_of_merit
from .dispersions import Dispersion
from .dispersions import read as read_dispersions
from .draws import column_names

SCENARIO_FILE = "scenario.toml"  # the nominal scenario as every run starts from it
OPTIONAL_CHANNELS = ("theta_ref", "theta_dot_ref", "L_ctrl_B", "sigma_BR")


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


def channel_widths(scenario: Scenario) -> dict[str, int]:
    """Every trajectory array a run of this scenario has, with its columns
    per row.  ``t`` is one of them: the loop records the times it reached,
    which may differ from the nominal grid by round-off."""
    n = scenario.model.n_total
    out = {k: (1 if cols is None else n if cols == "n" else cols) for k, cols in SPEC_KEYS.items()}
    out.update(theta_ref=n, theta_dot_ref=n, L_ctrl_B=3)
    if scenario.controller is not None:
        out["sigma_BR"] = 3
    return out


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
    channels: tuple[tuple[str, int], ...]  # kept channels and their widths
    final_columns: tuple[str, ...]
    conserved: tuple[str, ...]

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
    widths = channel_widths(scenario)
    unknown = [k for k in campaign.keep if k not in widths]
    if unknown:
        raise ModelError("--keep", f"no trajectory channel {unknown[0]!r} in this scenario "
                                   f"(channels: {', '.join(widths)})")
    cons = conserved(scenario)
    finals = figures_of_merit.names(scenario.model.dof_names, scenario.controller is not None, cons)
    keep = ("t", *(k for k in campaign.keep if k != "t"))  # every run keeps its times
    return Prepared(campaign, nominal, scenario, dispersions, tuple(column_names(dispersions)),
                    tuple((k, widths[k]) for k in keep), tuple(finals), cons)
