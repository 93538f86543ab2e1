"""Scenario keys as the scenario file spells them, found in the parsed TOML
document (the dict the loader's ``from_dict`` takes).

``hub.mass``, ``hub.controller.T``, ``hub.orbit.e``, ``gravity.mu``: tables
by name.  Anything else starts with an effector's ``name``: ``panel.k_bending``
is a key of the effector named ``panel``; ``arm.body[2].k`` is ``k`` of the
second ``[[effector.body]]`` of the effector ``arm`` (counted from 1, as the
loader's messages and the DOF names count), ``arm.link[1].axis[2].k`` and
``cmg.gimbal.k`` are keys of a component's sub-tables, and
``arm.body[3].profile.a`` a profile parameter.  ``[simulation]`` is not
dispersible: it fixes the shape of every stored trajectory.
"""

from __future__ import annotations

import re

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")
TABLES = ("hub", "gravity")


class KeyProblem(ValueError):
    """A key that names nothing dispersible in this scenario (the text says why)."""


def resolve(doc: dict, key: str) -> tuple:
    """The path of ``key`` in ``doc``: dict keys (str) and list positions
    (int, from 0).  The key must be written in the scenario file: its value
    there is the nominal value of the dispersion."""
    head, _, rest = key.partition(".")
    if head == "simulation":
        raise KeyProblem("[simulation] cannot be dispersed (it fixes the stored trajectories' shape)")
    if head in TABLES:
        path, node, where = (head,), doc.get(head), head
        if not isinstance(node, dict):
            raise KeyProblem(f"the scenario has no [{head}] table")
    else:
        path, node, rest = _effector(doc, key)
        where = key[:len(key) - len(rest) - 1]
    if not rest:
        raise KeyProblem("names a table, not a value")
    for part in rest.split("."):
        m = _PART.fullmatch(part)
        if m is None:
            raise KeyProblem(f"{part!r} is not a key (write name or name[N], N from 1)")
        name, index = m.group(1), m.group(2)
        if not isinstance(node, dict) or name not in node:
            raise KeyProblem(f"{where}: no key {name!r} in the scenario file "
                             f"(write its nominal value there to disperse it)")
        node, path, where = node[name], path + (name,), f"{where}.{part}"
        if index is not None:
            i = int(index)
            if not (isinstance(node, list) and node and all(isinstance(x, dict) for x in node)):
                raise KeyProblem(f"{name} is not an array of tables, so {part} names nothing")
            if not 1 <= i <= len(node):
                raise KeyProblem(f"{name}[{i}]: there are {len(node)} (counted from 1)")
            node, path = node[i - 1], path + (i - 1,)
    if isinstance(node, dict):
        raise KeyProblem("names a table, not a value")
    return path


def _effector(doc: dict, key: str):
    effectors = doc.get("effector", [])
    names = [e.get("name") for e in effectors if isinstance(e, dict)]
    # the longest name first: an effector's name may itself contain a dot
    for name in sorted({n for n in names if isinstance(n, str) and n}, key=len, reverse=True):
        if key.startswith(name + "."):
            if name in TABLES or name == "simulation":
                raise KeyProblem(f"the effector name {name!r} is also a table's: rename the effector")
            j = names.index(name)
            return ("effector", j), effectors[j], key[len(name) + 1:]
    head = key.partition(".")[0]
    known = ", ".join([*TABLES, *[n for n in names if isinstance(n, str)]])
    raise KeyProblem(f"{head!r} is neither a table nor an effector's name (known: {known})")


def get(doc: dict, path: tuple):
    node = doc
    for step in path:
        node = node[step]
    return node


def put(doc: dict, path: tuple, value) -> None:
    """Set the value at ``path`` (the containers on the way must exist)."""
    node = get(doc, path[:-1])
    node[path[-1]] = value
