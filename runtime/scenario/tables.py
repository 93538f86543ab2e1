"""Reading a scenario file's tables: ``Table`` (one TOML table, every read
type-checked, unknown keys rejected) and the readers every effector type
shares, of one DOF's hinge inputs and of a ``[profile]`` table.

Every error is one ``ModelError`` naming the table and the key; the loader
adds the file.
"""

from __future__ import annotations

import numpy as np

from ..derivation.model import HINGE_NUMBERS, ModelError
from ..errors import within
from .profiles import KINDS as PROFILE_KINDS

_MISSING = object()


class Table:
    """One TOML table with its dotted name; every read is type-checked and
    ``finish()`` rejects the keys nobody read."""

    def __init__(self, data, where: str):
        if not isinstance(data, dict):
            raise ModelError(where, f"expected a table, got {_kind(data)}")
        self.data, self.where, self.read = data, where, set()

    def key(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def has(self, key: str) -> bool:
        return key in self.data

    def _get(self, key, default):
        self.read.add(key)
        if key in self.data:
            return self.data[key]
        if default is _MISSING:
            raise ModelError(self.key(key), "missing required key")
        return default

    def number(self, key: str, default=_MISSING):
        v = self._get(key, default)
        if v is default and default is not _MISSING:
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ModelError(self.key(key), f"expected a number, got {_kind(v)}")
        return float(v)

    def vector(self, key: str, default=_MISSING):
        v = self._get(key, default)
        if v is default and default is not _MISSING:
            return v
        if not (isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v)):
            raise ModelError(self.key(key), f"expected an array of 3 numbers, got {_kind(v)}")
        return np.array(v, float)

    def matrix(self, key: str, default=_MISSING):
        v = self._get(key, default)
        if v is default and default is not _MISSING:
            return v
        if not (isinstance(v, list) and len(v) == 3 and all(
                isinstance(row, list) and len(row) == 3 and all(_is_number(x) for x in row)
                for row in v)):
            raise ModelError(self.key(key), f"expected a 3x3 array of numbers, got {_kind(v)}")
        return np.array(v, float)

    def string(self, key: str, default=_MISSING):
        v = self._get(key, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, str):
            raise ModelError(self.key(key), f"expected a string, got {_kind(v)}")
        return v

    def boolean(self, key: str, default=_MISSING):
        v = self._get(key, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, bool):
            raise ModelError(self.key(key), f"expected true or false, got {_kind(v)}")
        return v

    def table(self, key: str, where: str | None = None) -> "Table | None":
        """Sub-table, or None when absent."""
        v = self._get(key, None)
        return None if v is None else Table(v, where or self.key(key))

    def tables(self, key: str) -> list[dict]:
        """Array of tables (``[[key]]``), possibly empty."""
        v = self._get(key, [])
        if not (isinstance(v, list) and all(isinstance(x, dict) for x in v)):
            raise ModelError(self.key(key), f"expected an array of tables [[{key}]], got {_kind(v)}")
        return v

    def finish(self) -> None:
        unknown = [k for k in self.data if k not in self.read]
        if unknown:
            known = ", ".join(sorted(self.read))
            raise ModelError(self.key(unknown[0]), f"unknown key (known here: {known})")


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _kind(v) -> str:
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, list):
        return f"an array of {len(v)}" if len(v) != 1 else "an array of 1"
    return f"{type(v).__name__} {v!r}"


# -- one DOF's hinge inputs and its [profile] ----------------------------------

def hinge_inputs(t: Table):
    """The hinge keys of a body's (or a component DOF's) table, as ``Hinge``
    keyword arguments, and its optional ``[profile]`` (a Profile or None)."""
    kw = {key: t.number(key, 0.0) for key in HINGE_NUMBERS}
    kw["locked"] = t.boolean("locked", False)
    profile = None
    p = t.table("profile")
    if p is not None:
        for key in ("theta_ref", "theta_dot_ref"):
            if t.has(key):
                raise ModelError(t.key(key), "give theta_ref/theta_dot_ref or a [profile], not both")
        profile = profile_from_table(p)
    return kw, profile


PROFILE_KEYS = {
    "constant": ("theta_ref",),
    "bang_bang": ("theta_final", "a", "theta_0", "t_start"),
    "smoothed_bang_bang": ("theta_final", "a", "T_s", "theta_0", "t_start"),
}
PROFILE_OPTIONAL = {"theta_0": None, "t_start": 0.0, "theta_ref": 0.0}


def profile_from_table(p: Table):
    kind = p.string("type")
    if kind not in PROFILE_KINDS:
        raise ModelError(p.key("type"), f"unknown profile type {kind!r} "
                                        f"(known: {', '.join(PROFILE_KINDS)})")
    kw = {key: p.number(key, PROFILE_OPTIONAL.get(key, _MISSING)) for key in PROFILE_KEYS[kind]}
    p.finish()
    with within(p.where):
        return PROFILE_KINDS[kind](**kw)


# -- helpers for the readers of effector types (scenario.readers, and new types)


def read_hinge(t, profiles: dict, dof: str) -> dict:
    """The hinge keys of one DOF's table as keyword arguments of ``Hinge``;
    its optional ``[profile]`` table goes into ``profiles[dof]``."""
    kw, profile = hinge_inputs(t)
    if profile is not None:
        where = t.key("profile")
        if kw["locked"]:
            raise ModelError(where, "a locked hinge takes no reference profile")
        with within(where):
            profile.segments(kw["theta"])  # a travel too short for the profile fails here
        profiles[dof] = profile
    return kw


def subtable(t, key: str):
    """A required sub-table ``[key]``."""
    sub = t.table(key)
    if sub is None:
        raise ModelError(t.key(key), "missing required table")
    return sub


def subtables(t, key: str):
    """An array of tables ``[[key]]`` as loader Tables named ``effector.key[i]``."""
    return [Table(row, f"{t.where}.{key}[{i}]") for i, row in enumerate(t.tables(key), start=1)]


def dof_name(t, index: int) -> str:
    """The DOF name of body ``index`` (from 1) of the effector being read."""
    return f"{t.where}.body[{index}]"


def number_or_list(t, key: str, default: float):
    """A number, or an array of numbers (one per subpanel etc.)."""
    if t.has(key) and isinstance(t.data[key], list):
        t.read.add(key)
        values = t.data[key]
        for i, v in enumerate(values, start=1):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ModelError(f"{t.key(key)}[{i}]", f"expected a number, got {v!r}")
        return [float(v) for v in values]
    return t.number(key, default)
