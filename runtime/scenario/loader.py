"""Scenario file (TOML, docs/scenario-format.md) to a ``Scenario``.

A thin layer: it checks types and keys (an unknown key is an error) and hands
the values to the dataclasses, which check the physics.  Every error is one
``ModelError`` whose text names the file, the table and the key.

Effector types other than ``spinning_bodies`` come from
``scenario.readers.EFFECTOR_TYPES``: a mapping from the type name to a
function ``read(table: Table) -> Chain | (Chain, profiles)`` that reads its
keys through ``scenario.tables.Table`` (so it gets the same checks and
messages), ``profiles`` mapping DOF names to profiles.

``SCHEMA`` is every key the loader accepts, table by table (each reader
declares its keys; ``Table`` refuses to read an undeclared one), the tree
docs/scenario-format.md documents.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np

from ..derivation.model import Body, Chain, Hinge, Hub, Model, ModelError
from ..errors import within
from . import CenterOfMass, Gravity, HubState, Loads, PointB, Scenario, Simulation
from .body_loads import BodyLoad
from .controller import MrpPD
from .inputs import Inputs, Linear, LockEvent, read_csv_columns
from .orbit import Orbit
from .outputs import EndEffectorOutput, Output, PanelOutput, Sun, WheelOutput
from .readers import EFFECTOR_KEYS, EFFECTOR_TYPES
from .tables import Keys, Table, hinge_inputs

# -- the keys the loader's own readers read ------------------------------------

SIMULATION = Keys("[simulation]", ("duration", "dt", "integrator", "output_dt", "rtol", "atol"))
GRAVITY = Keys("[gravity]", ("mu", "gradient", "radius"))
ORBIT = Keys("[hub.orbit]", ("a", "e", "i", "raan", "argp", "f"))
CONTROLLER = Keys("[hub.controller]", ("type", "sigma_RN", "K", "P", "T", "xi", "period"))
HUB = Keys("[hub]", ("mass", "I_Bc_B", "r_BcB_B", "sigma_BN", "omega_BN_B", "r_BN_N", "v_BN_N",
                     "r_CN_N", "v_CN_N", "L_B", "F_N"),
           tables={"orbit": ORBIT, "controller": CONTROLLER})
# every effector type's keys: readers.EFFECTOR_KEYS itself, so a type
# registered there later is part of the schema too
EFFECTOR = Keys("[[effector]]", ("name", "type"), types=EFFECTOR_KEYS)
INPUT = Keys("[input]", tables={
    "motor": Keys("[[input.motor]]", ("dof", "t", "u", "csv")),
    "hub": Keys("[input.hub]", ("t", "L_B", "F_N", "csv")),
    "lock": Keys("[[input.lock]]", ("dof", "t", "locked"))})
OUTPUT = Keys("[output]", ("bodies", "hinge_loads"), tables={
    "wheel": Keys("[[output.wheel]]", ("dof", "name")),
    "end_effector": Keys("[[output.end_effector]]", ("chain", "point_S", "name")),
    "panel": Keys("[[output.panel]]", ("dof", "normal_S", "name"))})
SUN = Keys("[sun]", ("direction_N", "r_SunN_N"))
LOAD = Keys("[[load]]", ("name", "body", "point_S", "F_S", "F_N", "L_S", "L_N"), tables={
    "profile": Keys("[load.profile]", ("t", "F_S", "F_N", "L_S", "L_N", "csv"))})
SCHEMA = Keys("Top level", ("name",), tables={
    "simulation": SIMULATION, "gravity": GRAVITY, "hub": HUB, "effector": EFFECTOR,
    "input": INPUT, "output": OUTPUT, "sun": SUN, "load": LOAD})

# -- file -> dataclasses -----------------------------------------------------

def read_document(path) -> dict:
    """A scenario file's TOML document, the dict ``from_dict`` takes; a file
    that is not readable UTF-8 TOML is one ModelError naming it."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise ModelError("(syntax)", f"not valid TOML: {err}", path.name) from None
    except UnicodeDecodeError as err:
        raise ModelError("(file)", f"not a scenario file: byte {err.start} is not UTF-8 text "
                                   "(a TOML file is UTF-8)", path.name) from None
    except RecursionError:
        raise ModelError("(syntax)", "nested too deeply to read", path.name) from None
    except OSError as err:
        raise ModelError("(file)", f"cannot read: {err.strerror}", str(path)) from None


def load(path) -> Scenario:
    """Read and check a scenario file; every error names the file."""
    path = Path(path)
    data = read_document(path)
    try:
        return from_dict(data, path.parent)
    except ModelError as err:
        raise err.with_source(path.name) from None
    except (np.linalg.LinAlgError, OverflowError, FloatingPointError):
        # finite numbers whose products leave double precision (a length of 1e300 m)
        raise ModelError("(model)", "the model's numbers overflow double precision in its checks "
                                    "(a mass, length or inertia far out of range?)", path.name) from None


def from_dict(data: dict, folder: Path | None = None) -> Scenario:
    """``folder``: where relative paths (CSV profiles) are found; the
    current directory when None."""
    top = Table(data, "", SCHEMA)
    name = top.string("name", "")
    sim = top.table("simulation")
    if sim is None:
        raise ModelError("simulation", "missing required table")
    simulation = _simulation(sim)
    grav = top.table("gravity")
    gravity = None
    if grav is not None:
        mu, radius = grav.number("mu"), grav.number("radius", None)
        gradient = grav.boolean("gradient", False)
        grav.finish()
        with within("gravity"):
            gravity = Gravity(mu, gradient, radius)
    hub_t = top.table("hub")
    if hub_t is None:
        raise ModelError("hub", "missing required table")
    hub, hub_state, loads, controller = _hub(hub_t)
    chains, profiles = [], {}
    for k, eff in enumerate(top.tables("effector"), start=1):
        chain, prof = _effector(eff, k)
        chains.append(chain)
        profiles.update(prof)
    inp = top.table("input")
    inputs = _inputs(inp, Path(".") if folder is None else folder) if inp is not None else Inputs()
    out = top.table("output")
    sun_t = top.table("sun")
    sun = _sun(sun_t) if sun_t is not None else None
    output = _output(out, sun) if out is not None else None
    if sun is not None and output is None:
        raise ModelError("sun", "a [sun] is used by [[output.panel]] tables, and there is no [output]")
    body_loads = [_body_load(row, k, Path(".") if folder is None else folder)
                  for k, row in enumerate(top.tables("load"), start=1)]
    top.finish()
    model = Model(hub, chains)
    return Scenario(model=model, simulation=simulation, hub_state=hub_state, gravity=gravity,
                    loads=loads, profiles=profiles, controller=controller, name=name,
                    inputs=inputs, output=output, body_loads=tuple(body_loads))


# -- [[load]]: loads on bodies ------------------------------------------------------

def _frame(t: Table, profile: Table | None, quantity: str) -> str:
    """The components of a load's force ("F") or torque ("L"): "S" or "N",
    from the keys given in the table and its profile (one frame each; S when
    neither is given)."""
    given = [(tab, f"{quantity}_{f}") for tab in (t, profile) if tab is not None for f in ("S", "N")
             if tab.has(f"{quantity}_{f}")]
    frames = {key[-1] for _, key in given}
    if len(frames) > 1:
        tab, key = next((tab, key) for tab, key in given if key[-1] != given[0][1][-1])
        raise ModelError(tab.key(key), f"{given[0][1]} is given too: a load's "
                                       f"{'force' if quantity == 'F' else 'torque'} has one frame")
    return frames.pop() if frames else "S"


def _load_knot_keys(t: Table, profile: Table | None) -> tuple[str, str]:
    """The keys of a load's force and torque, F_S or F_N and L_S or L_N (its frames)."""
    return f"F_{_frame(t, profile, 'F')}", f"L_{_frame(t, profile, 'L')}"


def _body_load(data, k: int, folder: Path) -> BodyLoad:
    t = Table(data, f"load[{k}]", LOAD)
    name = t.string("name", f"load[{k}]")
    body = t.string("body")
    prof = t.table("profile")
    F_key, L_key = _load_knot_keys(t, prof)
    F_frame, L_frame = F_key[-1], L_key[-1]
    profile = None
    if prof is not None:
        knots = _knots(prof, (F_key, L_key), folder)
        times = next(iter(knots.values())).t
        zeros = np.zeros((len(times), 3))
        with within(prof.where):
            profile = Linear(times, np.hstack([knots[F_key].values if F_key in knots else zeros,
                                               knots[L_key].values if L_key in knots else zeros]))
        prof.finish()
    kw = dict(point_S=t.vector("point_S", np.zeros(3)), F=t.vector(F_key, np.zeros(3)),
              L=t.vector(L_key, np.zeros(3)))
    with within(t.where):
        load = BodyLoad(name=name, body=body, F_frame=F_frame, L_frame=L_frame, profile=profile, **kw)
    t.finish()
    return load


# -- [input]: motor and hub profiles, lock events ---------------------------------

def _knots(t: Table, keys: tuple, folder: Path) -> dict:
    """Piecewise-linear profiles sharing knot times: ``t`` and each of ``keys``
    (a number per knot for "u", 3 numbers per knot otherwise), or ``csv``, a
    file with the columns t, then every key's in order.  Returns {key: Linear}
    for the keys given (a CSV gives them all)."""
    width = _widths(keys)
    if t.has("csv"):
        for other in ("t", *keys):
            if t.has(other):
                raise ModelError(t.key(other), "give the knots or a csv file, not both")
        name = t.string("csv")
        with within(t.where):   # its errors name t.csv and the file's line
            times, columns = _csv_knots(folder / name, keys)
        return {key: _linear(t, times, block, "csv", "csv") for key, block in columns.items()}
    times = t.numbers("t", None)
    given = [key for key in keys if t.has(key)]
    if times is None or not given:
        raise ModelError(t.key("t" if times is None else keys[0]),
                         f"missing required key (knots t and {' or '.join(keys)}, or a csv file)")
    out = {}
    for key in given:
        values = t.numbers(key) if width[key] == 1 else t.rows3(key)
        out[key] = _linear(t, times, values, key)
    return out


def _widths(keys: tuple) -> dict:
    """Numbers per knot of each key of a profile table: one for a motor's "u", else 3."""
    return {key: 1 if key == "u" else 3 for key in keys}


def _csv_knots(path: Path, keys: tuple) -> tuple[np.ndarray, dict]:
    """A CSV file of knots: its times and, for each key in order, its columns
    (K, width) after the time column."""
    width = _widths(keys)
    times, values = read_csv_columns(path, sum(width.values()))
    out, col = {}, 0
    for key in keys:
        out[key] = values[:, col:col + width[key]]
        col += width[key]
    return times, out


# the value keys of the profile tables of [input] (a [load.profile]'s follow its load's frames)
MOTOR_KNOTS, HUB_KNOTS = ("u",), ("L_B", "F_N")


def inline_csv(doc: dict, folder: Path) -> dict:
    """A copy of a scenario document (one that loads) with each ``csv`` file of
    knots ([[input.motor]], [input.hub], [load.profile]) read, relative to
    ``folder`` as ``load`` reads it, and written in as the table's ``t`` and
    value keys: a document that needs no other file (a campaign's record)."""
    out = copy.deepcopy(doc)
    inp = out.get("input", {})
    given = [(row, MOTOR_KNOTS) for row in inp.get("motor", [])]
    if "hub" in inp:
        given.append((inp["hub"], HUB_KNOTS))
    given += [(row["profile"], _load_knot_keys(Table(row, ""), Table(row["profile"], "")))
              for row in out.get("load", []) if "profile" in row]
    for table, keys in given:
        if "csv" in table:
            times, columns = _csv_knots(folder / table.pop("csv"), keys)
            table["t"] = times.tolist()
            for key, block in columns.items():
                table[key] = (block[:, 0] if block.shape[1] == 1 else block).tolist()
    return out


def _linear(t: Table, times, values, key: str, times_key: str = "t") -> Linear:
    """The Linear of knots read from table t; an error names the key it came
    from: ``times_key`` for the times, ``key`` for the values."""
    try:
        return Linear(times, values)
    except ModelError as err:
        raise ModelError(t.key(times_key if err.where == "t" else key), err.message) from None


def _inputs(t: Table, folder: Path) -> Inputs:
    motor = {}
    for i, row in enumerate(t.tables("motor"), start=1):
        mt = Table(row, f"input.motor[{i}]", t.keys.table("motor"))
        dof = mt.string("dof")
        if dof in motor:
            raise ModelError(mt.key("dof"), f"a second motor profile for {dof!r}")
        motor[dof] = _knots(mt, MOTOR_KNOTS, folder)["u"]
        mt.finish()
    hub_profiles = {}
    hub = t.table("hub")
    if hub is not None:
        hub_profiles = _knots(hub, HUB_KNOTS, folder)
        hub.finish()
    events = []
    for i, row in enumerate(t.tables("lock"), start=1):
        lt = Table(row, f"input.lock[{i}]", t.keys.table("lock"))
        with within(lt.where):
            events.append(LockEvent(dof=lt.string("dof"), t=lt.number("t"), locked=lt.boolean("locked")))
        lt.finish()
    t.finish()
    with within("input"):
        return Inputs(motor=motor, hub_torque=hub_profiles.get("L_B"), hub_force=hub_profiles.get("F_N"),
                      events=tuple(events))


# -- [output] and [sun] -------------------------------------------------------------

def _sun(t: Table) -> Sun:
    kw = dict(direction_N=t.vector("direction_N", None), r_SunN_N=t.vector("r_SunN_N", None))
    t.finish()
    with within("sun"):
        return Sun(**kw)


def _output(t: Table, sun: Sun | None) -> Output:
    bodies = ()
    if t.has("bodies"):
        try:
            bodies = t.strings("bodies")
        except ModelError:
            bodies = t.string("bodies", None)
            if bodies != "all":
                raise ModelError(t.key("bodies"), 'expected "all" or an array of body names') from None
    loads = t.boolean("hinge_loads", False)
    if loads and not bodies:
        raise ModelError(t.key("hinge_loads"), "hinge loads are written for the output bodies: "
                                               "give bodies too")
    wheels, tips, panels = [], [], []
    for i, row in enumerate(t.tables("wheel"), start=1):
        wt = Table(row, f"output.wheel[{i}]", t.keys.table("wheel"))
        dof = wt.string("dof")
        wheels.append(WheelOutput(wt.string("name", dof.split(".body[")[0]), dof))
        wt.finish()
    for i, row in enumerate(t.tables("end_effector"), start=1):
        et = Table(row, f"output.end_effector[{i}]", t.keys.table("end_effector"))
        chain = et.string("chain")
        with within(et.where):
            tips.append(EndEffectorOutput(et.string("name", chain), chain, et.vector("point_S")))
        et.finish()
    for i, row in enumerate(t.tables("panel"), start=1):
        pt = Table(row, f"output.panel[{i}]", t.keys.table("panel"))
        dof = pt.string("dof")
        with within(pt.where):
            panels.append(PanelOutput(pt.string("name", dof.split(".body[")[0]), dof, pt.vector("normal_S")))
        pt.finish()
    t.finish()
    with within("output"):
        return Output(bodies=bodies, hinge_loads=loads, wheels=tuple(wheels), end_effectors=tuple(tips),
                      panels=tuple(panels), sun=sun)


def _simulation(t: Table) -> Simulation:
    kw = dict(duration=t.number("duration"), dt=t.number("dt"),
              integrator=t.string("integrator", "rk4"), output_dt=t.number("output_dt", None),
              rtol=t.number("rtol", None), atol=t.number("atol", None))
    t.finish()
    with within("simulation"):
        return Simulation(**kw)


def _hub(t: Table):
    hub = Hub(mass=t.number("mass"), I_Bc_B=t.matrix("I_Bc_B"),
              r_BcB_B=t.vector("r_BcB_B", np.zeros(3)))
    given = [k for k in ("r_BN_N", "v_BN_N", "r_CN_N", "v_CN_N", "orbit") if t.has(k)]
    kinds = {("r_BN_N", "v_BN_N"): "B", ("r_CN_N", "v_CN_N"): "C", ("orbit",): "orbit"}
    chosen = [keys for keys in kinds if any(k in given for k in keys)]
    if len(chosen) > 1:
        raise ModelError(t.key(chosen[1][0]),
                         "give one translational initial state (r_BN_N and v_BN_N, "
                         "r_CN_N and v_CN_N, or [hub.orbit]), not several")
    translation = None
    if chosen:
        keys = chosen[0]
        for k in keys:
            if k not in given:
                other = keys[0] if k == keys[1] else keys[1]
                raise ModelError(t.key(k), f"missing: {other} needs its partner {k}")
        if keys == ("orbit",):
            o = t.table("orbit")
            with within(o.where):
                translation = Orbit(a=o.number("a"), e=o.number("e", 0.0), i=o.number("i", 0.0),
                                    raan=o.number("raan", 0.0), argp=o.number("argp", 0.0),
                                    f=o.number("f", 0.0))
            o.finish()
        elif keys[0] == "r_BN_N":
            translation = PointB(t.vector("r_BN_N"), t.vector("v_BN_N"))
        else:
            translation = CenterOfMass(t.vector("r_CN_N"), t.vector("v_CN_N"))
    state = HubState(sigma_BN=t.vector("sigma_BN", np.zeros(3)),
                     omega_BN_B=t.vector("omega_BN_B", np.zeros(3)), translation=translation)
    loads = Loads(L_B=t.vector("L_B", np.zeros(3)), F_N=t.vector("F_N", np.zeros(3)))
    ctrl = t.table("controller")
    controller = None
    if ctrl is not None:
        kind = ctrl.string("type", "mrp_pd")
        if kind != "mrp_pd":
            raise ModelError(ctrl.key("type"), f"unknown controller type {kind!r} (known: mrp_pd)")
        with within(ctrl.where):
            controller = MrpPD(sigma_RN=ctrl.vector("sigma_RN", np.zeros(3)),
                               K=ctrl.number("K", None), P=ctrl.number("P", None),
                               T=ctrl.number("T", None), xi=ctrl.number("xi", None),
                               period=ctrl.number("period", 0.0))
        ctrl.finish()
    t.finish()
    return hub, state, loads, controller


def _effector(data: dict, k: int):
    where = f"effector[{k}]"
    t = Table(data, where, EFFECTOR)
    name = t.string("name")
    if not name:
        raise ModelError(t.key("name"), "must be a non-empty string")
    t.where = name  # from here on the effector's tables are named after it
    kind = t.string("type")
    t.keys = t.keys.variant(kind)
    if kind == "spinning_bodies":
        bodies, profiles = [], {}
        rows = t.tables("body")
        if not rows:
            raise ModelError(f"{name}.body", "a chain needs at least one [[effector.body]]")
        for i, row in enumerate(rows, start=1):
            body, profile = _body(Table(row, f"{name}.body[{i}]", t.keys.table("body")))
            bodies.append(body)
            if profile is not None:
                profiles[body.where] = profile
        t.finish()
        return Chain(name, bodies), profiles
    if kind not in EFFECTOR_TYPES:
        known = ", ".join(["spinning_bodies", *sorted(EFFECTOR_TYPES)])
        raise ModelError(t.key("type"), f"unknown effector type {kind!r} (known: {known})")
    built = EFFECTOR_TYPES[kind](t)
    t.finish()
    chain, profiles = built if isinstance(built, tuple) else (built, {})
    return chain, profiles


def _body(t: Table):
    kw = dict(mass=t.number("mass"), I_Sc_S=t.matrix("I_Sc_S"), r_ScS_S=t.vector("r_ScS_S"),
              r_SP_P=t.vector("r_SP_P"), s_hat_S=t.vector("s_hat_S"),
              dcm_S0P=t.matrix("dcm_S0P", np.eye(3)))
    hinge, profile = hinge_inputs(t)
    body = Body(where=t.where, **kw, hinge=Hinge(**hinge))
    t.finish()
    return body, profile
