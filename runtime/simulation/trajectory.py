"""Trajectory files (``.npz``, docs/scenario-format.md "Trajectory file"),
written atomically: a temporary file in the target's folder, renamed over
the target only when complete."""

from __future__ import annotations

import zipfile
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..derivation.model import ModelError

FORMAT = 1

# spec keys: name -> number of columns per row (None: 1-D over rows; "n": n_total)
SPEC_KEYS = {
    "t": None, "r_BN_N": 3, "v_BN_N": 3, "r_CN_N": 3, "v_CN_N": 3, "sigma_BN": 3,
    "omega_BN_B": 3, "theta": "n", "theta_dot": "n", "E_orb": None, "H_orb_N": 3,
    "E_rot": None, "H_rot_N": 3,
}

# per-DOF arrays (K, n_total): their CSV columns are named after the DOFs
DOF_KEYS = ("theta", "theta_dot", "theta_ref", "theta_dot_ref", "u_command", "u_applied")


def column_names(key: str, dof_names=None, width: int = 0) -> list[str]:
    """The CSV columns of one key (docs/scenario-format.md, "CSV"): ``key(dof)``
    for each DOF when ``dof_names`` is given, else ``key[1]`` ... ``key[width]``."""
    if dof_names is not None:
        return [f"{key}({d})" for d in dof_names]
    return [f"{key}[{j}]" for j in range(1, width + 1)]


@dataclass
class Trajectory:
    """A run's recorded rows: one named array per key of the trajectory file
    (docs/scenario-format.md), ``save`` (.npz) and ``to_csv``."""

    t: np.ndarray
    r_BN_N: np.ndarray
    v_BN_N: np.ndarray
    r_CN_N: np.ndarray
    v_CN_N: np.ndarray
    sigma_BN: np.ndarray
    omega_BN_B: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    dof_names: np.ndarray
    E_orb: np.ndarray
    H_orb_N: np.ndarray
    E_rot: np.ndarray
    H_rot_N: np.ndarray
    # keys added to the first format's (docs/scenario-format.md)
    dof_labels: np.ndarray | None = None   # the components' names of the DOFs (None: dof_names)
    name: str = ""
    m_sc: float = 0.0
    mu: float = 0.0
    nonconservative: tuple = ()
    theta_ref: np.ndarray | None = None
    theta_dot_ref: np.ndarray | None = None
    u_command: np.ndarray | None = None   # (K, n_total) motor command before its limits
    u_applied: np.ndarray | None = None   # (K, n_total) motor torque applied from that row on
    L_ctrl_B: np.ndarray | None = None
    sigma_BR: np.ndarray | None = None
    steps: int = 0
    rejected: int = 0
    wall_time: float = 0.0
    drift_tol: np.ndarray | None = None  # verify's default tolerances of E_orb, H_orb_N, E_rot, H_rot_N
    extra: dict = field(default_factory=dict)

    @property
    def n_total(self) -> int:
        return self.theta.shape[1]

    @property
    def labels(self) -> list[str]:
        """Each DOF's label (``arm.link[2].axis[1]``), its ``dof_names`` entry
        when the file has none."""
        src = self.dof_names if self.dof_labels is None else self.dof_labels
        return [str(x) for x in src]

    def label(self, i: int) -> str:
        """DOF i for a message: the label, and its ``dof_names`` entry beside it when they differ."""
        lbl, name = self.labels[i], str(self.dof_names[i])
        return lbl if lbl == name else f"{lbl} ({name})"

    def arrays(self) -> dict[str, np.ndarray]:
        """The trajectory file's keys and arrays (docs/scenario-format.md)."""
        arrays = {k: getattr(self, k) for k in SPEC_KEYS}
        arrays["dof_names"] = np.asarray(self.dof_names, dtype=str).reshape(-1)
        arrays["dof_labels"] = np.asarray(self.labels, dtype=str).reshape(-1)
        arrays.update(format=np.int64(FORMAT), name=np.str_(self.name), m_sc=np.float64(self.m_sc),
                      mu=np.float64(self.mu),
                      nonconservative=np.asarray(list(self.nonconservative), dtype=str).reshape(-1),
                      steps=np.int64(self.steps), rejected=np.int64(self.rejected),
                      wall_time=np.float64(self.wall_time))
        for key in ("theta_ref", "theta_dot_ref", "u_command", "u_applied", "L_ctrl_B", "sigma_BR",
                    "drift_tol"):
            if getattr(self, key) is not None:
                arrays[key] = getattr(self, key)
        arrays.update(self.extra)
        return arrays

    def save(self, path) -> None:
        """Write the .npz atomically (nothing is left behind on failure)."""
        arrays = self.arrays()
        with atomic_path(Path(path)) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)

    def to_csv(self, path) -> None:
        """Write the per-row arrays as CSV, atomically: one row per recorded
        time, one column per component, headed ``t``, ``r_BN_N[1]``, ...,
        ``theta(arm.body[1])``, ... (docs/scenario-format.md, "CSV").  The
        scalars (``m_sc``, ``mu``, ...) are in the .npz only."""
        K = len(self.t)
        names = [str(n) for n in np.asarray(self.dof_names).reshape(-1)]
        header, columns = [], []
        bodies = [str(b) for b in np.asarray(self.extra.get("output_bodies", [])).reshape(-1)]
        for key, a in self.arrays().items():
            a = np.asarray(a)
            if a.ndim == 0 or a.shape[0] != K or a.ndim > 3 or not np.issubdtype(a.dtype, np.number):
                continue
            if a.ndim == 1:
                header.append(key)
                columns.append(a.astype(float))
                continue
            if a.ndim == 3 and a.shape[1] == len(bodies):   # (K, nb, 3) per output body: key(body)[1], ...
                header += [c for b in bodies for c in column_names(f"{key}({b})", width=a.shape[2])]
                columns += list(a.astype(float).reshape(K, -1).T)
                continue
            header += column_names(key, names if key in DOF_KEYS else None, a.shape[1])
            columns += list(a.astype(float).T)
        with atomic_path(Path(path)) as tmp:
            np.savetxt(tmp, np.column_stack(columns), delimiter=",", fmt="%.17g",
                       header=",".join(header), comments="")


# what a damaged or foreign file raises while it is read
_UNREADABLE = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, KeyError, IndexError,
               TypeError)

# optional added keys: name -> columns per row (None: one per DOF, not per row)
_ADDED_ARRAYS = {"theta_ref": "n", "theta_dot_ref": "n", "u_command": "n", "u_applied": "n",
                 "L_ctrl_B": 3, "sigma_BR": 3,
                 "dof_labels": None, "drift_tol": 4}


def load(path) -> Trajectory:
    """Read a trajectory file; a missing or malformed spec key is a ModelError
    naming the file and the key, and so is a file that is no readable .npz
    (truncated, another kind of file, a folder)."""
    path = Path(path)
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ModelError("(file)", "not a trajectory file: an .npy array, not an .npz archive",
                             path.name)
        with data:
            return _read(data, path.name)
    except ModelError as err:
        raise err.with_source(path.name) from None
    except _UNREADABLE as err:
        why = getattr(err, "strerror", None) or str(err) or type(err).__name__
        raise ModelError("(file)", f"not a readable trajectory file: {why}", path.name) from None


# the scalar keys: name -> what they hold (numbers finite, counts >= 0)
_SCALARS = {"format": "count", "name": "text", "m_sc": "number", "mu": "number",
            "wall_time": "number", "steps": "count", "rejected": "count"}


def _numbers(data, k: str, source: str) -> np.ndarray:
    """A key's array of real numbers as float (a string, complex or boolean
    array is an error naming the key, not a cast)."""
    a = data[k]
    if a.dtype.kind not in "iuf":
        raise ModelError(k, f"expected numbers, got an array of {a.dtype}", source)
    return np.asarray(a, float)


def _scalar(data, k: str, source: str):
    v, what = data[k], _SCALARS[k]
    if v.shape != ():
        raise ModelError(k, f"expected a single value, got shape {v.shape}", source)
    if what == "text":
        if v.dtype.kind != "U":
            raise ModelError(k, f"expected a string, got {v.dtype}", source)
        return str(v)
    if v.dtype.kind not in ("iu" if what == "count" else "iuf") or not np.isfinite(v) or v < 0:
        raise ModelError(k, f"expected {'an integer' if what == 'count' else 'a number'} >= 0, "
                            f"got {v.item()!r}", source)
    return int(v) if what == "count" else float(v)


def _read(data, source: str) -> Trajectory:
    keys = set(data.files)
    for k in list(SPEC_KEYS) + ["dof_names"]:
        if k not in keys:
            raise ModelError(k, "missing from the trajectory file", source)
    if "format" in keys and _scalar(data, "format", source) != FORMAT:
        raise ModelError("format", f"this kanechain reads trajectory format {FORMAT}, the file is "
                                   f"format {data['format'].item()!r}", source)
    t, names = data["t"], data["dof_names"]
    if t.ndim != 1 or t.shape[0] == 0:
        raise ModelError("t", f"expected a non-empty 1-D array, got shape {t.shape}", source)
    if names.ndim != 1 or names.dtype.kind != "U":
        raise ModelError("dof_names", f"expected a 1-D array of strings, got {names.dtype} "
                                      f"of shape {names.shape}", source)
    K, n = t.shape[0], names.shape[0]
    out = {}
    for k, cols in SPEC_KEYS.items():
        a = _numbers(data, k, source)
        want = (K,) if cols is None else (K, n if cols == "n" else cols)
        if a.shape != want:
            raise ModelError(k, f"expected shape {want}, got {a.shape}", source)
        out[k] = a
    # the rows a run records are at increasing times (also a --keep-partial file's)
    bad = ~np.isfinite(out["t"]) | np.append(False, np.diff(out["t"]) <= 0.0)
    if bad.any():
        i = int(np.argmax(bad))
        after = f" after {float(out['t'][i - 1])!r}" if i else ""
        raise ModelError("t", f"times must be finite and increase (row {i + 1}: "
                              f"{float(out['t'][i])!r}{after})", source)
    out["dof_names"] = names
    known = {f.name for f in fields(Trajectory)}
    for k in keys - set(out):
        if k == "format":
            continue
        v = data[k]
        if k in known and k != "extra":
            if k in _ADDED_ARRAYS:
                cols = _ADDED_ARRAYS[k]
                want = {None: (n,), 4: (4,)}.get(cols) or (K, n if cols == "n" else cols)
                if v.shape != want:
                    raise ModelError(k, f"expected shape {want}, got {v.shape}", source)
                if cols is None:
                    if v.dtype.kind != "U":
                        raise ModelError(k, f"expected strings, got an array of {v.dtype}", source)
                    v = v.astype(str)
                else:
                    v = _numbers(data, k, source)
                if k == "drift_tol" and not np.all((v > 0.0) & np.isfinite(v)):
                    raise ModelError(k, f"expected 4 tolerances > 0, got {v.tolist()}", source)
            elif k in _SCALARS:
                v = _scalar(data, k, source)
            elif k == "nonconservative":
                if v.ndim != 1 or (v.size and v.dtype.kind != "U"):
                    raise ModelError(k, f"expected a 1-D array of strings, got {v.dtype} of shape "
                                        f"{v.shape}", source)
                v = tuple(str(s) for s in v)
            out[k] = v
        else:
            out.setdefault("extra", {})[k] = v
    return Trajectory(**out)
