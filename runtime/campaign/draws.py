"""Run i's dispersed values and the scenario document they make.

Entry k of run i draws from its own stream, ``SeedSequence(seed,
spawn_key=(i, k))`` (the k-th child of the i-th child of the seed), so a
run's values depend only on (seed, i) and on its own entries, never on which
worker ran it, in what order, or on how many runs the campaign has.
"""

from __future__ import annotations

import numpy as np

from .dispersions import Dispersion, as_toml_value


def rng_for(seed: int, run: int, entry: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(run, entry))))


def draw(dispersions: tuple[Dispersion, ...], seed: int, run: int) -> list[np.ndarray]:
    """Run ``run``'s value of every dispersed key, in file order.  An entry
    that cannot draw (an inertia spread too wide for its nominal) raises
    ValueError naming the key."""
    out = []
    for k, disp in enumerate(dispersions):
        try:
            out.append(np.asarray(disp.draw(rng_for(seed, run, k)), float).reshape(disp.nominal.shape))
        except ValueError as err:
            raise ValueError(f"{disp.key}: {err}") from None
    return out


def flatten(values: list[np.ndarray]) -> np.ndarray:
    """One row of the stored values table (the columns of ``column_names``)."""
    return np.concatenate([v.reshape(-1) for v in values]) if values else np.zeros(0)


def unflatten(dispersions: tuple[Dispersion, ...], row: np.ndarray) -> list[np.ndarray]:
    out, at = [], 0
    for disp in dispersions:
        size = disp.nominal.size
        out.append(np.asarray(row[at:at + size], float).reshape(disp.nominal.shape))
        at += size
    return out


def column_names(dispersions: tuple[Dispersion, ...]) -> list[str]:
    return [c for disp in dispersions for c in disp.columns()]


def scenario_document(nominal: dict, dispersions: tuple[Dispersion, ...], values) -> dict:
    """The nominal document with every dispersed value written in: exactly
    what the run integrates and what ``mc scenario`` writes.  Only the tables
    and arrays on the way to a dispersed key are copied (a deep copy of the
    whole document was a tenth of a run's overhead); the rest is shared with
    ``nominal``, which nothing writes to: the loader only reads a document."""
    doc = dict(nominal)
    for disp, value in zip(dispersions, values):
        node = doc
        for step in disp.path[:-1]:
            node[step] = node[step].copy()  # a table (dict) or an array of tables (list)
            node = node[step]
        node[disp.path[-1]] = as_toml_value(value)
    return doc
