"""Fixtures shared by the test modules; the helpers themselves live in
``tests/support`` (oracles, random models, paths)."""

from __future__ import annotations

import pytest

from .support import scenario_script


@pytest.fixture(scope="session")
def example_component():
    """``scenarios/example_component.py``, the README's new component; loading
    it registers its ``antenna`` effector type."""
    return scenario_script("example_component")
