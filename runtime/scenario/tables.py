"""Reading a scenario file's tables: ``Table`` (one TOML table, every read
type-checked, unknown keys rejected) and the readers every effector type
shares, of one DOF's hinge inputs and of a ``[profile]`` table.

Every error is one ``ModelError`` naming the table and the key; the loader
adds the file.
"""

from __future__ import annotations

import numpy as np

from ..derivation.model import HINGE_NUMBERS, Hinge, ModelError
from ..errors import within
from .profiles import KINDS as PROFILE_KINDS
from .profiles import check_profile_on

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

    def _typed(self, key, default, ok, expected: str, convert, shown=None):
        """The value of ``key`` when ``ok`` accepts it, converted; the default
        (unchecked) when the key is absent; else the one error naming the key."""
        v = self._get(key, default)
        if v is default and default is not _MISSING:
            return v
        if not ok(v):
            raise ModelError(self.key(key), f"expected {expected}, got {(shown or _kind)(v)}")
        return convert(v)

    def number(self, key: str, default=_MISSING):
        return self._typed(key, default, _is_number, "a number", float)

    def positive_integer(self, key: str, default=_MISSING):
        return self._typed(key, default, lambda v: _is_number(v) and isinstance(v, int) and v >= 1,
                           "a positive integer", int, repr)

    def number_or_numbers(self, key: str, default=_MISSING):
        """A number, or an array of numbers (one per subpanel, say)."""
        if not isinstance(self.data.get(key), list):
            return self.number(key, default)
        values = self._get(key, default)
        for i, x in enumerate(values, start=1):
            if not _is_number(x):
                raise ModelError(f"{self.key(key)}[{i}]", f"expected a number, got {x!r}")
        return [float(x) for x in values]

    def vector(self, key: str, default=_MISSING):
        return self._typed(key, default, lambda v: _is_array(v, 3, _is_number),
                           "an array of 3 numbers", _floats)

    def matrix(self, key: str, default=_MISSING):
        return self._typed(key, default,
                           lambda v: _is_array(v, 3, lambda row: _is_array(row, 3, _is_number)),
                           "a 3x3 array of numbers", _floats)

    def string(self, key: str, default=_MISSING):
        return self._typed(key, default, lambda v: isinstance(v, str), "a string", str)

    def boolean(self, key: str, default=_MISSING):
        return self._typed(key, default, lambda v: isinstance(v, bool), "true or false", bool)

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


def _is_array(v, n: int, item) -> bool:
    return isinstance(v, list) and len(v) == n and all(item(x) for x in v)


def _floats(v) -> np.ndarray:
    return np.array(v, float)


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
        # checked here too, so the message names the component's own table
        check_profile_on(Hinge(**kw), profile, t.key("profile"))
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
