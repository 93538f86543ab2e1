"""kanechain: a rigid hub carrying chains of sequentially rotating bodies,
integrated with Kane's method in the backsubstitution form.

    import kanechain as kc
    scenario = kc.load("scenarios/robotic_arm.toml")   # or build one: docs/python-api.md
    traj = kc.simulate(scenario)                       # a Trajectory of named arrays
    traj.save("arm.npz"); traj.to_csv("arm.csv")

The model (``Hub``, ``Body``, ``Chain``, ``Hinge``, ``Model``), the run's
settings (``Scenario``, ``Simulation``, ``HubState``, ``Gravity``, ``Loads``,
``BodyLoad``, ``PointB``, ``CenterOfMass``, ``Orbit``, ``MrpPD``, the profiles) and the
component builders (``kc.components``) are the dataclasses and functions the
scenario files mirror (docs/scenario-format.md).
"""

from __future__ import annotations

from . import components
from .derivation.model import Actuator, Body, Chain, Hinge, Hub, Model, ModelError
from .scenario import CenterOfMass, Gravity, HubState, Loads, PointB, Scenario, Simulation
from .scenario.body_loads import BodyLoad
from .scenario.controller import MrpPD
from .scenario.loader import load
from .scenario.orbit import Orbit
from .scenario.profiles import BangBang, Constant, SmoothedBangBang
from .simulation.trajectory import Trajectory
from .simulation.trajectory import load as load_trajectory


def simulate(scenario: Scenario, progress=None, fsw=None, period: float | None = None) -> Trajectory:
    """Integrate ``scenario`` (``progress(t, steps, elapsed)`` is called now
    and then when given) and return its Trajectory.  ``fsw(t, state)``, a
    flight-software callback, is called every ``period`` s from t = 0; its
    commands are held in between (docs/python-api.md, "Flight software")."""
    # imported here, not at the top: the compiled loop is needed to run, while
    # `import kanechain` also serves the stages that build it (make derive)
    from .simulation.integrate import run

    return run(scenario, progress=progress, fsw=fsw, period=period)


__all__ = [
    "Actuator", "BangBang", "Body", "BodyLoad", "CenterOfMass", "Chain", "Constant", "Gravity", "Hinge", "Hub",
    "HubState", "Loads", "Model", "ModelError", "MrpPD", "Orbit", "PointB", "Scenario", "Simulation",
    "SmoothedBangBang", "Trajectory", "components", "load", "load_trajectory", "simulate",
]
