"""The scenario-file readers of the component effector types.

``EFFECTOR_TYPES`` maps a ``[[effector]]`` ``type`` to its reader (the
loader handles ``spinning_bodies`` itself).  Each reader takes the effector's
``Table`` (named after the effector, its ``type`` and ``name`` already read),
reads its keys through it (each type declares them in ``EFFECTOR_KEYS``, the
schema docs/scenario-format.md documents) (so an unknown key, a wrong type or a missing key
is the loader's one clear error), calls the component's builder in
``kanechain.components`` and returns (Chain, {dof name: profile}).  Register
a new type by adding a reader to ``EFFECTOR_TYPES`` before loading
(docs/components-hook.md, scenarios/example_component.py).
"""

from __future__ import annotations

from ..components import (EYE3, ZERO3, ZERO33, Axis, Gimbal, Link, Panel, Wheel, dual_hinged_panel,
                          flexible_panel, hinged_panel, reaction_wheel, robotic_arm, vscmg)
from ..derivation.model import Actuator, ModelError
from .tables import HINGE, Keys, dof_name, read_hinge, subtable, subtables

# -- the keys each type reads (docs/scenario-format.md, "Component effector types")

WHEEL = ("mass", "J_s", "J_t", "com_offset", "product_of_inertia")
PANEL = ("mass", "I_Sc_S", "d")
# read by _read_actuator, optionally prefixed; the law is the component's
ACTUATOR = tuple(name for name in Actuator.__dataclass_fields__ if name != "law")


def _read_actuator(t, prefix: str = "") -> Actuator | None:
    """The motor-limit and friction keys ``<prefix>u_max`` etc. of table t
    (docs/components.md, "Motor limits and friction"; keys ACTUATOR); None when it has none."""
    kw = {name: t.number(prefix + name, None) for name in ACTUATOR}
    kw = {name: v for name, v in kw.items() if v is not None}
    return Actuator(**kw).checked(t.where, prefix) if kw else None


def _read_wheel(t, profiles: dict, dof: str, actuator: Actuator | None = None) -> Wheel:
    kw = dict(mass=t.number("mass"), J_s=t.number("J_s"), J_t=t.number("J_t"),
              com_offset=t.number("com_offset", 0.0),
              product_of_inertia=t.number("product_of_inertia", 0.0))
    return Wheel(**kw, **read_hinge(t, profiles, dof), actuator=actuator)


def _read_panel(t, profiles: dict, dof: str) -> Panel:
    kw = dict(mass=t.number("mass"), I_Sc_S=t.matrix("I_Sc_S"), d=t.number("d"))
    return Panel(**kw, **read_hinge(t, profiles, dof))


def _file_reaction_wheel(t):
    profiles: dict = {}
    wheel = _read_wheel(t, profiles, dof_name(t, 1), _read_actuator(t))
    chain = reaction_wheel(t.where, wheel=wheel, spin_axis_B=t.vector("spin_axis_B"),
                           r_WB_B=t.vector("r_WB_B", ZERO3),
                           transverse_axis_B=t.vector("transverse_axis_B", None))
    return chain, profiles


def _file_hinged_panel(t):
    profiles: dict = {}
    panel = _read_panel(t, profiles, dof_name(t, 1))
    chain = hinged_panel(t.where, panel=panel, r_HB_B=t.vector("r_HB_B"),
                         dcm_HB=t.matrix("dcm_HB", EYE3))
    return chain, profiles


def _file_dual_hinged_panel(t):
    profiles: dict = {}
    rows = subtables(t, "panel")
    if len(rows) != 2:
        raise ModelError(t.key("panel"), f"a dual-hinged panel has exactly 2 [[effector.panel]] "
                                         f"tables, got {len(rows)}")
    panels = []
    for i, row in enumerate(rows, start=1):
        panels.append(_read_panel(row, profiles, dof_name(t, i)))
        row.finish()
    chain = dual_hinged_panel(t.where, panels=panels, l1=t.number("l1"),
                              r_H1B_B=t.vector("r_H1B_B"), dcm_H1B=t.matrix("dcm_H1B", EYE3))
    return chain, profiles


def _file_vscmg(t):
    profiles: dict = {}
    g = subtable(t, "gimbal")
    gimbal = Gimbal(mass=g.number("mass", 0.0), I_Sc_S=g.matrix("I_Sc_S", ZERO33),
                    r_ScS_S=g.vector("r_ScS_S", ZERO3), **read_hinge(g, profiles, dof_name(t, 1)),
                    actuator=_read_actuator(t, "gimbal_"))
    g.finish()
    wt = subtable(t, "wheel")
    wheel = _read_wheel(wt, profiles, dof_name(t, 2), _read_actuator(t, "wheel_"))
    r_WG_G = wt.vector("r_WG_G", ZERO3)
    wt.finish()
    chain = vscmg(t.where, gimbal=gimbal, wheel=wheel, r_GB_B=t.vector("r_GB_B"),
                  gimbal_axis_B=t.vector("gimbal_axis_B"), spin_axis_B=t.vector("spin_axis_B"),
                  r_WG_G=r_WG_G)
    return chain, profiles


def _file_robotic_arm(t):
    profiles: dict = {}
    links, index = [], 0
    rows = subtables(t, "link")
    if not rows:
        raise ModelError(t.key("link"), "an arm needs at least one [[effector.link]]")
    for lt in rows:
        axes = []
        axis_rows = subtables(lt, "axis")
        if not axis_rows:
            raise ModelError(lt.key("axis"), "a joint needs 1 to 3 [[effector.link.axis]] tables")
        for at in axis_rows:
            index += 1
            axes.append(Axis(s_hat_S=at.vector("s_hat_S"), **read_hinge(at, profiles, dof_name(t, index))))
            at.finish()
        links.append(Link(mass=lt.number("mass"), I_Sc_S=lt.matrix("I_Sc_S"),
                          r_ScS_S=lt.vector("r_ScS_S"), r_SP_P=lt.vector("r_SP_P"),
                          dcm_S0P=lt.matrix("dcm_S0P", EYE3), axes=axes))
        lt.finish()
    return robotic_arm(t.where, links=links), profiles


def _file_flexible_panel(t):
    kw = dict(n_subpanels=t.positive_integer("n_subpanels"), length=t.number("length"),
              width=t.number("width"), thickness=t.number("thickness"), mass=t.number("mass"),
              r_HB_B=t.vector("r_HB_B"), dcm_HB=t.matrix("dcm_HB", EYE3))
    for key in ("k_bending", "c_bending", "k_torsion", "c_torsion",
                "theta_bending", "theta_dot_bending", "theta_torsion", "theta_dot_torsion"):
        kw[key] = t.number_or_numbers(key, 0.0)
    return flexible_panel(t.where, **kw), {}


def _type(kind: str) -> str:
    return f'[[effector]] type = "{kind}"'


# one body of the general chain (read by loader._body)
BODY = Keys("[[effector.body]]", ("mass", "I_Sc_S", "r_ScS_S", "r_SP_P", "s_hat_S", "dcm_S0P"),
            groups=(HINGE,))

# type name -> the keys its reader reads, beside the effector's own type and name
EFFECTOR_KEYS = {
    "spinning_bodies": Keys(_type("spinning_bodies"), tables={"body": BODY}),  # loader._effector
    "reaction_wheel": Keys(_type("reaction_wheel"),
                           (*WHEEL, "spin_axis_B", "r_WB_B", "transverse_axis_B", *ACTUATOR),
                           groups=(HINGE,)),
    "hinged_panel": Keys(_type("hinged_panel"), (*PANEL, "r_HB_B", "dcm_HB"), groups=(HINGE,)),
    "dual_hinged_panel": Keys(_type("dual_hinged_panel"), ("l1", "r_H1B_B", "dcm_H1B"), tables={
        "panel": Keys("[[effector.panel]]", PANEL, groups=(HINGE,))}),
    "vscmg": Keys(_type("vscmg"), (
        "r_GB_B", "gimbal_axis_B", "spin_axis_B",
        *(f"{part}_{key}" for part in ("wheel", "gimbal") for key in ACTUATOR)), tables={
            "gimbal": Keys("[effector.gimbal]", ("mass", "I_Sc_S", "r_ScS_S"), groups=(HINGE,)),
            "wheel": Keys("[effector.wheel]", (*WHEEL, "r_WG_G"), groups=(HINGE,))}),
    "robotic_arm": Keys(_type("robotic_arm"), tables={
        "link": Keys("[[effector.link]]", ("mass", "I_Sc_S", "r_ScS_S", "r_SP_P", "dcm_S0P"), tables={
            "axis": Keys("[[effector.link.axis]]", ("s_hat_S",), groups=(HINGE,))})}),
    "flexible_panel": Keys(_type("flexible_panel"), (
        "length", "width", "thickness", "mass", "n_subpanels", "r_HB_B", "dcm_HB",
        "k_bending", "c_bending", "k_torsion", "c_torsion",
        "theta_bending", "theta_dot_bending", "theta_torsion", "theta_dot_torsion")),
}

# type name -> reader; the loader's hook (docs/components-hook.md)
EFFECTOR_TYPES = {
    "reaction_wheel": _file_reaction_wheel,
    "hinged_panel": _file_hinged_panel,
    "dual_hinged_panel": _file_dual_hinged_panel,
    "vscmg": _file_vscmg,
    "robotic_arm": _file_robotic_arm,
    "flexible_panel": _file_flexible_panel,
}
