"""The dispersion file (docs/monte-carlo.md), read and checked against the
scenario document before any run.

Every problem is one ``ModelError`` naming the file, the entry and the key:
``disp.toml: dispersion[2] (hub.mass): std: must be >= 0, got -1``.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass

import numpy as np

from ..derivation.model import ModelError
from ..scenario.loader import from_dict
from . import distributions as d
from .keys import KeyProblem, get, put, resolve

# dist -> (required parameters, optional parameters)
PARAMETERS = {
    "uniform": (("low", "high"), ()),
    "normal": (("std",), ("mean",)),
    "truncnormal": (("std", "low", "high"), ("mean",)),
    "lognormal": (("sigma",), ("median",)),
    "cone": (("max_angle",), ("norm_std",)),
    "norm": (("std",), ("mean",)),
    "attitude": (("max_angle",), ()),
    "inertia": (("moment_std", "max_angle"), ()),
}
PER_COMPONENT = ("uniform", "normal", "truncnormal", "lognormal")


@dataclass(frozen=True)
class Dispersion:
    """One checked entry: its key's path in the scenario document, the nominal
    value (an array of the key's shape) and the parameters as arrays."""

    entry: int              # position in the file, from 1
    key: str
    path: tuple
    dist: str
    nominal: np.ndarray
    params: dict

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        p, x0, shape = self.params, self.nominal, self.nominal.shape
        if self.dist == "uniform":
            return d.uniform(rng, p["low"], p["high"], shape)
        if self.dist == "normal":
            return d.normal(rng, p.get("mean", x0), p["std"], shape)
        if self.dist == "truncnormal":
            return d.truncated_normal(rng, p.get("mean", x0), p["std"], p["low"], p["high"], shape)
        if self.dist == "lognormal":
            return d.lognormal(rng, p.get("median", x0), p["sigma"], shape)
        if self.dist == "cone":
            v = d.cone(rng, x0, float(p["max_angle"]))
            if "norm_std" in p:
                v = d.scaled_norm(rng, v, float(np.linalg.norm(x0)), float(p["norm_std"]))
            return v
        if self.dist == "norm":
            return d.scaled_norm(rng, x0, float(p.get("mean", np.linalg.norm(x0))), float(p["std"]))
        if self.dist == "attitude":
            if x0.shape == (3,):
                return d.attitude_mrp(rng, x0, float(p["max_angle"]))
            return d.attitude_dcm(rng, x0, float(p["max_angle"]))
        if self.dist == "inertia":
            return d.inertia(rng, x0, p["moment_std"], float(p["max_angle"]))
        raise AssertionError(self.dist)

    def columns(self) -> list[str]:
        """summary.csv names of the drawn value's components (zero-based)."""
        return columns(self.key, self.nominal.shape)


def columns(key: str, shape: tuple) -> list[str]:
    if shape == ():
        return [key]
    if len(shape) == 1:
        return [f"{key}[{i}]" for i in range(shape[0])]
    return [f"{key}[{i}][{j}]" for i in range(shape[0]) for j in range(shape[1])]


class _Entry:
    """Error messages of one entry: file, entry number, key."""

    def __init__(self, source: str, k: int, key: str):
        self.source, self.k, self.key = source, k, key

    def error(self, message: str) -> ModelError:
        label = f"dispersion[{self.k}]" + (f" ({self.key})" if self.key else "")
        return ModelError(label, message, self.source)


def read(text: str, source: str, doc: dict) -> tuple[Dispersion, ...]:
    """Parse and check a dispersion file's text against the scenario document
    ``doc`` (the parsed scenario file, which must itself load)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ModelError("(syntax)", f"not valid TOML: {err}", source) from None
    extra = sorted(set(data) - {"dispersion"})
    if extra:
        raise ModelError(extra[0], "unknown key (a dispersion file holds [[dispersion]] tables)", source)
    rows = data.get("dispersion")
    if not (isinstance(rows, list) and rows and all(isinstance(r, dict) for r in rows)):
        raise ModelError("dispersion", "expected one or more [[dispersion]] tables", source)
    out, seen = [], {}
    for k, row in enumerate(rows, start=1):
        disp = _entry(row, k, source, doc)
        if disp.key in seen:
            raise _Entry(source, k, disp.key).error(
                f"key: already dispersed by dispersion[{seen[disp.key]}] (one entry per key)")
        seen[disp.key] = k
        out.append(disp)
    return tuple(out)


def _entry(row: dict, k: int, source: str, doc: dict) -> Dispersion:
    key = row.get("key")
    e = _Entry(source, k, key if isinstance(key, str) else "")
    if not isinstance(key, str) or not key:
        raise e.error("key: expected the scenario key as a string (e.g. \"hub.mass\")")
    dist = row.get("dist")
    if dist not in PARAMETERS:
        raise e.error(f"dist: expected one of {', '.join(PARAMETERS)}, got {dist!r}")
    required, optional = PARAMETERS[dist]
    for name in row:
        if name not in ("key", "dist", *required, *optional):
            raise e.error(f"{name}: unknown parameter for dist = {dist!r} "
                          f"(takes {', '.join(required + optional)})")
    for name in required:
        if name not in row:
            raise e.error(f"{name}: missing (dist = {dist!r} needs {', '.join(required)})")
    try:
        path = resolve(doc, key)
    except KeyProblem as err:
        raise e.error(f"key: {err}") from None
    nominal = _numeric(get(doc, path), e)
    params = {name: _parameter(row[name], name, nominal.shape, dist, e) for name in row
              if name not in ("key", "dist")}
    _check(dist, str(path[-1]), nominal, params, e)
    _takes_real_values(doc, path, nominal, e)
    return Dispersion(k, key, path, dist, nominal, params)


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _numeric(value, e: _Entry) -> np.ndarray:
    if _is_number(value):
        return np.array(float(value))
    if isinstance(value, list) and value and all(_is_number(x) for x in value):
        return np.array(value, float)
    if (isinstance(value, list) and len(value) == 3 and all(
            isinstance(r, list) and len(r) == 3 and all(_is_number(x) for x in r) for r in value)):
        return np.array(value, float)
    raise e.error(f"key: its value in the scenario is not numeric ({value!r})")


def _parameter(value, name: str, shape: tuple, dist: str, e: _Entry) -> np.ndarray:
    """A number, or for per-component distributions of a vector one number per component."""
    if _is_number(value):
        x = np.array(float(value))
    elif (dist in PER_COMPONENT and len(shape) == 1 and isinstance(value, list)
          and all(_is_number(v) for v in value)):
        if len(value) != shape[0]:
            raise e.error(f"{name}: expected 1 or {shape[0]} numbers (one per component), "
                          f"got {len(value)}")
        x = np.array(value, float)
    elif dist == "inertia" and name == "moment_std" and isinstance(value, list) and \
            len(value) == 3 and all(_is_number(v) for v in value):
        x = np.array(value, float)
    else:
        raise e.error(f"{name}: expected a number, got {value!r}")
    if not np.all(np.isfinite(x)):
        raise e.error(f"{name}: must be finite, got {value!r}")
    return x


def _check(dist: str, leaf: str, x0: np.ndarray, p: dict, e: _Entry) -> None:
    """Consistency of the parameters with each other and with the nominal value."""
    if dist in PER_COMPONENT and x0.ndim == 2:
        raise e.error(f"dist: {dist!r} does not apply to a 3x3 matrix (use inertia for I_..., "
                      "attitude for dcm_...)")
    if dist in ("cone", "norm"):
        if x0.shape != (3,):
            raise e.error(f"dist: {dist!r} applies to a 3-vector, the key's value has shape {x0.shape}")
        if not np.linalg.norm(x0) > 0.0:
            raise e.error(f"dist: {dist!r} needs a nonzero nominal vector (it keeps its direction "
                          "or its length)")
    if dist == "attitude" and not ((leaf.startswith("sigma_") and x0.shape == (3,))
                                   or (leaf.startswith("dcm_") and x0.shape == (3, 3))):
        raise e.error("dist: attitude applies to an MRP set (sigma_...) or a DCM (dcm_...)")
    if dist == "inertia":
        if not (leaf.startswith("I_") and x0.shape == (3, 3)):
            raise e.error("dist: inertia applies to an inertia tensor (I_...)")
        if not np.linalg.eigvalsh(0.5 * (x0 + x0.T))[0] > 0.0:
            raise e.error("dist: inertia needs a positive definite nominal inertia")
    for name in ("std", "norm_std", "moment_std"):
        if name in p and np.any(p[name] < 0.0):
            raise e.error(f"{name}: must be >= 0, got {p[name].tolist()}")
    if "sigma" in p and not np.all(p["sigma"] > 0.0):
        raise e.error(f"sigma: must be > 0, got {p['sigma'].tolist()}")
    if "max_angle" in p and not 0.0 < float(p["max_angle"]) <= math.pi:
        raise e.error(f"max_angle: must be in (0, pi] rad, got {float(p['max_angle'])}")
    if "low" in p and not np.all(np.broadcast_to(p["low"], x0.shape) < np.broadcast_to(p["high"], x0.shape)):
        raise e.error(f"low: must be below high, got low = {p['low'].tolist()}, high = {p['high'].tolist()}")
    if "low" in p and not np.all(np.isfinite(p["high"] - p["low"])):
        # NumPy's uniform draws low + (high - low) u, and refuses a range that overflows
        raise e.error(f"high: high - low must be finite, got low = {p['low'].tolist()}, "
                      f"high = {p['high'].tolist()}")
    if dist == "lognormal" and not np.all(p.get("median", x0) > 0.0):
        raise e.error("median: lognormal needs a strictly positive median (the nominal unless given)")


def _takes_real_values(doc: dict, path: tuple, nominal: np.ndarray, e: _Entry) -> None:
    """The key must accept a real value (an integer count such as
    n_subpanels does not): load the scenario with the nominal written as reals."""
    trial = copy.deepcopy(doc)
    put(trial, path, as_toml_value(nominal))
    try:
        from_dict(trial)
    except ModelError as err:
        raise e.error(f"key: does not take a real value ({err.where}: {err.message})") from None


def as_toml_value(x: np.ndarray):
    """A drawn value as the scenario document holds it: Python floats (whose
    repr round-trips), lists for vectors and matrices."""
    return np.asarray(x, float).tolist()
