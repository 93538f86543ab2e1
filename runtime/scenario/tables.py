"""Reading a scenario file's tables: ``Keys`` (what one table accepts, as
its reader declares it), ``Table`` (one TOML table, every read type-checked
against those keys, unknown keys rejected) and the readers every effector
type shares, of one DOF's hinge inputs and of a ``[profile]`` table.

Every error is one ``ModelError`` naming the table and the key; the loader
adds the file.  The declared keys are the schema that docs/scenario-format.md
documents: ``loader.SCHEMA`` is its root, and tests/test_format_reference.py
walks it and fails on any key the reference does not list.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..derivation.model import HINGE_NUMBERS, Hinge, ModelError
from ..errors import within
from .profiles import KINDS as PROFILE_KINDS
from .profiles import check_profile_on

_MISSING = object()
REFERENCE = "docs/scenario-format.md"


@dataclass(frozen=True)
class Keys:
    """The keys one table of a scenario file accepts, declared by its reader.

    ``heading`` is the table's section in docs/scenario-format.md; ``keys``
    its values; ``tables`` its sub-tables (``[key]`` or ``[[key]]``) by key;
    ``groups`` sets of keys shared by several tables (the hinge keys), each
    documented once under its own heading; ``types`` the keys added by each
    value of the table's ``type`` (effector types, profile types), which
    ``variant`` merges in once the reader knows the type."""

    heading: str
    keys: tuple[str, ...] = ()
    tables: dict = field(default_factory=dict)
    groups: tuple["Keys", ...] = ()
    types: dict = field(default_factory=dict)

    def all_keys(self) -> tuple[str, ...]:
        return self._all_keys

    @cached_property
    def _all_keys(self) -> tuple[str, ...]:
        # once per Keys (they are immutable): every read of a table asks
        own = (*self.keys, *self.tables)
        return own + tuple(k for g in self.groups for k in g.all_keys() if k not in own)

    @cached_property
    def _accepted(self) -> frozenset[str]:
        return frozenset(self._all_keys)

    def accepts(self, key: str) -> bool:
        return key in self._accepted

    def table(self, key: str) -> "Keys":
        for node in (self, *self.groups):
            if key in node.tables:
                return node.tables[key]
        return UNDECLARED

    def variant(self, kind: str) -> "Keys":
        """These keys plus those of ``type = kind`` (UNDECLARED for a type that
        declares none, e.g. one registered by a user)."""
        v = self.types.get(kind)
        if v is None:
            return UNDECLARED
        return Keys(v.heading, (*self.keys, *v.keys), {**self.tables, **v.tables},
                    (*self.groups, *v.groups))


class _Undeclared(Keys):
    """The keys of a table whose reader declares none: every read is allowed."""

    def accepts(self, key: str) -> bool:
        return True

    def table(self, key: str) -> Keys:
        return self

    def variant(self, kind: str) -> Keys:
        return self


UNDECLARED = _Undeclared("")


class UndeclaredKeyError(RuntimeError):
    """A reader read a key its ``Keys`` do not declare: a bug in the reader
    (never the user's input), caught by any test that loads that table."""


class Table:
    """One TOML table with its dotted name; every read is type-checked and
    ``finish()`` rejects the keys nobody read."""

    def __init__(self, data, where: str, keys: Keys = UNDECLARED):
        if not isinstance(data, dict):
            raise ModelError(where, f"expected a table, got {_kind(data)}")
        self.data, self.where, self.read, self.keys = data, where, set(), keys

    def key(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def has(self, key: str) -> bool:
        return key in self.data

    def see(self) -> str:
        """Where the reference documents this table, for error messages."""
        return f"see {self.keys.heading} in {REFERENCE}" if self.keys.heading else f"see {REFERENCE}"

    def _get(self, key, default):
        if not self.keys.accepts(key):
            raise UndeclaredKeyError(
                f"the reader of {self.keys.heading} reads {key!r}, which its Keys do not declare: "
                f"add {key!r} to that Keys (runtime/scenario/loader.py, readers.py or tables.py) "
                f"and document it "
                f"under {self.keys.heading} in {REFERENCE}")
        self.read.add(key)
        if key in self.data:
            return self.data[key]
        if default is _MISSING:
            raise ModelError(self.key(key), f"missing required key ({self.see()})")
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

    def numbers(self, key: str, default=_MISSING):
        """A non-empty array of numbers (the knots of a profile, say)."""
        return self._typed(key, default, lambda v: isinstance(v, list) and len(v) > 0 and
                           all(_is_number(x) for x in v), "a non-empty array of numbers",
                           lambda v: np.array(v, float))

    def rows3(self, key: str, default=_MISSING):
        """A non-empty array of arrays of 3 numbers, as an (n, 3) array."""
        return self._typed(key, default, lambda v: isinstance(v, list) and len(v) > 0 and
                           all(isinstance(r, list) and len(r) == 3 and all(_is_number(x) for x in r)
                               for r in v),
                           "a non-empty array of arrays of 3 numbers", lambda v: np.array(v, float))

    def strings(self, key: str, default=_MISSING):
        """An array of strings, as a tuple."""
        return self._typed(key, default, lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v),
                           "an array of strings", tuple)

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
        return None if v is None else Table(v, where or self.key(key), self.keys.table(key))

    def tables(self, key: str) -> list[dict]:
        """Array of tables (``[[key]]``), possibly empty."""
        v = self._get(key, [])
        if not (isinstance(v, list) and all(isinstance(x, dict) for x in v)):
            raise ModelError(self.key(key), f"expected an array of tables [[{key}]], got {_kind(v)}")
        return v

    def finish(self) -> None:
        unknown = [k for k in self.data if k not in self.read]
        if unknown:
            known = ", ".join(sorted(self.keys.all_keys() or self.read))
            raise ModelError(self.key(unknown[0]), f"unknown key (known here: {known}; {self.see()})")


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
        # the right length with a wrong element inside: name the element, or
        # "expected an array of 3 numbers, got an array of 3" says nothing
        bad = next(((i, x) for i, x in enumerate(v, start=1) if not (_is_number(x) or isinstance(x, list))),
                   None)
        return f"an array of {len(v)}" + ("" if bad is None else f" whose element [{bad[0]}] is {_kind(bad[1])}")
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

# [...profile]: its type, then that type's keys
PROFILE = Keys("[...profile]", ("type",), types={
    kind: Keys(f'[...profile] type = "{kind}"', keys) for kind, keys in PROFILE_KEYS.items()})

# the hinge keys of every table that holds one DOF (read by hinge_inputs)
HINGE = Keys("Hinge keys", (*HINGE_NUMBERS, "locked"), tables={"profile": PROFILE})


def profile_from_table(p: Table):
    kind = p.string("type")
    if kind not in PROFILE_KINDS:
        raise ModelError(p.key("type"), f"unknown profile type {kind!r} "
                                        f"(known: {', '.join(PROFILE_KINDS)})")
    p.keys = p.keys.variant(kind)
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
    keys = t.keys.table(key)
    return [Table(row, f"{t.where}.{key}[{i}]", keys) for i, row in enumerate(t.tables(key), start=1)]


def dof_name(t, index: int) -> str:
    """The DOF name of body ``index`` (from 1) of the effector being read."""
    return f"{t.where}.body[{index}]"
