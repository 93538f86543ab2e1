"""Inputs that load fine but are physically implausible, most often a unit
slip (km for m, tonnes for kg): one warning per finding, naming the key.
They never stop a run."""

from __future__ import annotations

import math

import numpy as np

from ..scenario import CenterOfMass, PointB, Scenario
from .advice import initial_orbit, periapsis

STEPS_PER_ORBIT = 20    # fewer steps than this per orbital period: the period is "not much longer than dt"
HUB_RATIO = 1000.0      # a hub this many times lighter than what it carries


def _orbit_key(scenario: Scenario) -> str:
    tr = scenario.hub_state.translation
    if isinstance(tr, PointB):
        return "hub.r_BN_N"
    if isinstance(tr, CenterOfMass):
        return "hub.r_CN_N"
    return "hub.orbit.a"


def warnings(scenario: Scenario) -> list[str]:
    """``key: what looks wrong`` lines (empty when nothing does)."""
    out = []
    sim = scenario.simulation
    rv = initial_orbit(scenario)
    if rv is not None and np.any(rv[0]):
        mu, (r, v) = scenario.gravity.mu, rv
        key = _orbit_key(scenario)
        r_p = periapsis(mu, r, v)
        R = scenario.gravity.radius
        if R is not None and r_p < R:
            out.append(f"{key}: the orbit's periapsis {r_p:.4g} m is below gravity.radius = "
                       f"{R:.4g} m (an orbit inside the central body: a length in km?)")
        energy = np.float64(0.5 * (v @ v) - mu / np.linalg.norm(r))
        if energy < 0.0:
            period = 2.0 * math.pi * np.sqrt((-mu / (2.0 * energy)) ** 3 / mu)   # inf past 1e308
            if period < STEPS_PER_ORBIT * sim.dt:
                out.append(f"{key}: the orbital period {period:.3g} s is not much longer than "
                           f"simulation.dt = {sim.dt:g} s (fewer than {STEPS_PER_ORBIT} steps "
                           f"per orbit)")
    m_hub = scenario.model.hub.mass
    m_chains = sum(b.mass for b in scenario.bodies())
    if m_hub * HUB_RATIO <= m_chains:
        out.append(f"hub.mass: {m_hub:g} kg is over {HUB_RATIO:g}x lighter than the effectors "
                   f"({m_chains:g} kg) it carries (a mass in tonnes?)")
    if sim.output_dt > sim.duration:
        out.append(f"simulation.output_dt: {sim.output_dt:g} s is longer than simulation.duration "
                   f"= {sim.duration:g} s: only t = 0 and the end are recorded")
    return out
