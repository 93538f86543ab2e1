"""``MODES.npz``, what ``kanechain modes -o`` writes (docs/modes.md), written
atomically like trajectories.

Keys (the first four are the contract of issue 13): ``omega_n`` (rad/s) and
``zeta`` of the oscillatory structural modes in ascending omega_n,
``shapes`` (modes x coordinates, complex), ``n_rigid``; then
``frequency_hz``, ``eigenvalues``, ``coordinates``, ``participation``,
``effective_mass``, ``overdamped``, ``hub``, ``name``, ``format``.
"""

from __future__ import annotations

import numpy as np

from ..atomic import atomic_path
from .modes import HUB_DIRECTIONS, Modes

FORMAT = 1


def save(modes: Modes, path, name: str = "") -> None:
    arrays = dict(
        omega_n=modes.omega_n, zeta=modes.zeta, shapes=modes.shapes,
        n_rigid=np.int64(modes.n_rigid), frequency_hz=modes.frequency_hz,
        eigenvalues=modes.eigenvalues, coordinates=np.array(modes.coordinates, dtype=str),
        participation=modes.participation, effective_mass=modes.effective_mass,
        hub_directions=np.array(HUB_DIRECTIONS), overdamped=modes.overdamped,
        hub=np.array(modes.hub), name=np.array(name), format=np.int64(FORMAT))
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
