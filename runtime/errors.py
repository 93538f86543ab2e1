"""One error type for bad input: the model's, so every message reads
``file: table.key: what is wrong``."""

from __future__ import annotations

from contextlib import contextmanager

from .derivation.model import ModelError

ScenarioError = ModelError


@contextmanager
def within(prefix: str):
    """Re-raise a ModelError whose ``where`` is relative (``a``) under a table
    path (``arm.body[2].profile.a``)."""
    try:
        yield
    except ModelError as err:
        where = f"{prefix}.{err.where}" if err.where else prefix
        raise ModelError(where, err.message, err.source) from None
