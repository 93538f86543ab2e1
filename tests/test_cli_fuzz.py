"""Fuzz the command line: thousands of hypothesis-made mutations of valid
scenario files (wrong types and shapes, missing, renamed and swapped
tables, huge and tiny numbers, NaN and inf, non-UTF-8 bytes, deep nesting,
truncation) and of command lines.  Every one must end with a documented
exit status, standard error of ``kanechain: ...`` lines only (exactly one
for misuse), never a traceback, never a partial or stray file, and no input
changed.

``main()`` runs in-process.  Each mutated scenario's run is capped at a few
hundred steps (its duration shortened, its dt kept), so an example takes
milliseconds; effector types whose size is a number (``flexible_panel``'s
``n_subpanels``) are left out of the bases, since a huge count is a huge,
valid model rather than bad input.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import shutil
import tempfile
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from .support.cli import call, snapshot
from .test_cli import CONSERVATIVE, SPEC_STYLE
from .test_components import HINGED_TOML, VSCMG_TOML, WHEEL_TOML

ROOT = Path(__file__).resolve().parents[1]
MAX_STEPS = 300
EXAMPLES_SCENARIO = 2000
EXAMPLES_ARGV = 1000

COMPONENTS = '''name = "components"
[simulation]
duration = 0.05
dt = 0.001
[gravity]
mu = 3.986004415e14
[hub]
mass = 500.0
I_Bc_B = [[300, 0, 0], [0, 250, 0], [0, 0, 200]]
[hub.orbit]
a = 7000e3
[hub.controller]
T = 30.0
xi = 0.9
''' + WHEEL_TOML + VSCMG_TOML + HINGED_TOML

BASES = [tomllib.loads(text) for text in (
    CONSERVATIVE, SPEC_STYLE, COMPONENTS, (ROOT / "scenarios" / "robotic_arm.toml").read_text())]


# -- a TOML writer for the mutated dicts (inline tables and arrays) ---------

def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, Deep):
        return "[" * v.depth + "1.0" + "]" * v.depth
    raise TypeError(v)


def to_toml(d: dict) -> str:
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in d.items())


# -- mutations -------------------------------------------------------------

def paths(d, prefix=()):
    """Every (path, value) inside nested dicts and lists."""
    out = []
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else ()
    for k, v in items:
        out.append((prefix + (k,), v))
        out += paths(v, prefix + (k,))
    return out


def parent(d, path):
    for k in path[:-1]:
        d = d[k]
    return d


class Deep:
    """An array nested ``depth`` deep, written as text (no recursion here)."""

    def __init__(self, depth: int):
        self.depth = depth


NUMBERS = st.sampled_from([0.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, 1e308, float("nan"),
                           float("inf"), -float("inf"), 5e-324, 10 ** 30, -(10 ** 30), 2 ** 64, 0, 1, -7])
VALUES = st.one_of(
    NUMBERS,
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2 ** 70), max_value=2 ** 70),
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(["rk4", "dopri5", "spinning_bodies", "robotic_arm", "reaction_wheel", "vscmg",
                     "mrp_pd", "smoothed_bang_bang", "", "\x00", "é"]),
    st.lists(NUMBERS, max_size=5),
    st.lists(st.lists(NUMBERS, min_size=3, max_size=3), min_size=3, max_size=3),
    st.dictionaries(st.sampled_from(["mass", "x", "type", "k"]), NUMBERS, max_size=2),
    st.integers(min_value=2, max_value=5000).map(Deep),
)


@st.composite
def mutated_scenario(draw) -> bytes:
    d = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        where = paths(d)
        op = draw(st.sampled_from(["set", "set", "delete", "rename", "swap", "drop_table"]))
        if not where:
            break
        path, _ = draw(st.sampled_from(where))
        box = parent(d, path)
        if op == "set":
            box[path[-1]] = draw(VALUES)
        elif op == "delete" or (op == "drop_table" and isinstance(box, dict)):
            del box[path[-1]]
        elif op == "rename" and isinstance(box, dict):
            box[path[-1] + draw(st.sampled_from(["_", "x", "s", "ion"]))] = box.pop(path[-1])
        elif op == "swap":
            other, _ = draw(st.sampled_from(where))
            obox = parent(d, other)
            with contextlib.suppress(KeyError, IndexError, TypeError):
                box[path[-1]], obox[other[-1]] = obox[other[-1]], box[path[-1]]
    sim = d.get("simulation")
    if isinstance(sim, dict):
        dur, dt = sim.get("duration"), sim.get("dt")
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (dur, dt)) \
                and dt > 0 and math.isfinite(dur) and math.isfinite(dt) and dur / dt > MAX_STEPS:
            sim["duration"] = MAX_STEPS * dt  # a short run, whatever else is wrong
    raw = to_toml(d).encode()
    tail = draw(st.sampled_from(["", "", "", "bytes", "truncate"]))
    if tail == "bytes":
        at = draw(st.integers(min_value=0, max_value=len(raw)))
        raw = raw[:at] + draw(st.binary(min_size=1, max_size=4).filter(_not_utf8)) + raw[at:]
    elif tail == "truncate":
        raw = raw[:draw(st.integers(min_value=0, max_value=len(raw)))]
    return raw


def _not_utf8(b: bytes) -> bool:
    try:
        b.decode()
    except UnicodeDecodeError:
        return True
    return False


# -- the checks ------------------------------------------------------------

def check_stderr(rc: int, err: str) -> None:
    lines = err.splitlines()
    assert "Traceback" not in err, err
    assert all(line.startswith("kanechain") for line in lines), err
    if rc == 2:
        assert len(lines) == 1 or (len(lines) >= 1 and "warning" not in lines[-1]), err
    if rc in (2, 3):
        assert lines and not lines[-1].startswith("kanechain: warning"), err


# derandomized: the suite explores the same examples every run (a failure reproduces);
# drop derandomize locally to explore further
FUZZ = settings(max_examples=EXAMPLES_SCENARIO, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.filter_too_much])


@FUZZ
@given(raw=mutated_scenario())
def test_mutated_scenarios_never_trace_back(raw):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        src = folder / "s.toml"
        src.write_bytes(raw)
        out = folder / "o.npz"
        rc, _, err = call(["run", str(src), "-o", str(out), "-q"])
        assert rc in (0, 2, 3), (rc, err)
        check_stderr(rc, err)
        if rc == 2:
            assert len(err.splitlines()) == 1 or all(
                line.startswith("kanechain: warning") for line in err.splitlines()[:-1]), err
        assert src.read_bytes() == raw                       # the input is untouched
        names = sorted(p.name for p in folder.iterdir())
        assert names == (["o.npz", "s.toml"] if rc == 0 else ["s.toml"]), (rc, names, err)
        if rc == 0:
            rc, _, err = call(["verify", str(out), "-q"])    # what run wrote reads back
            assert rc in (0, 1) and "Traceback" not in err, err


# -- command lines ---------------------------------------------------------

INPUTS = None


def _inputs() -> Path:
    """A folder of the files command lines pick from, made once."""
    global INPUTS
    if INPUTS is None:
        d = Path(tempfile.mkdtemp(prefix="kc-fuzz-"))
        (d / "s.toml").write_text(CONSERVATIVE.replace("duration = 2.0", "duration = 0.05"))
        assert call(["run", str(d / "s.toml"), "-o", str(d / "t.npz"), "-q"])[0] == 0
        (d / "trunc.npz").write_bytes((d / "t.npz").read_bytes()[:2000])
        (d / "bad.toml").write_bytes(b"[simulation\n\xff\xfe")
        (d / "notes.md").write_text("a user's notes\n")
        (d / "dir").mkdir()
        INPUTS = d
    return INPUTS


FILES = ["s.toml", "t.npz", "trunc.npz", "bad.toml", "notes.md", "dir", "missing.toml",
         "new.npz", "new.csv", "new.png", "new.pdf", "new", "newdir/x.npz", "dir/x.npz", "figs",
         "/proc/x.npz", "/proc/figs"]   # (never "/" or "": a plot there would land outside the sandbox)
TOKENS = st.one_of(
    st.sampled_from(["run", "verify", "plot", "modes", "-o", "--output", "-q", "--quiet",
                     "--keep-partial", "--tol", "--plot", "--hub", "free", "fixed", "--frob", "-x",
                     "-1", "0", "nan", "inf", "1e-9", "abc", "--", "-"]),
    st.sampled_from(FILES).map(lambda f: f if f.startswith("/") else "{d}/" + f),
)


@settings(max_examples=EXAMPLES_ARGV, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(argv=st.lists(TOKENS, max_size=7), command=st.sampled_from(["run", "verify", "plot", "modes", None]))
def test_command_lines_never_trace_back(argv, command):
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for p in _inputs().iterdir():
            (shutil.copytree if p.is_dir() else shutil.copy)(p, work / p.name)
        before = snapshot(work)
        args = ([command] if command else []) + [a.format(d=work) for a in argv]
        rc, _, err = call(args)
        assert rc in (0, 1, 2, 3), (args, rc, err)
        check_stderr(rc, err)
        after = snapshot(work)
        for name, digest in before.items():                 # no input changed or removed
            assert after.get(name) == digest, (args, name, err)
        new = set(after) - set(before)
        assert not any(Path(n).name.startswith(".") for n in new), (args, new)  # no temporary left behind
        if rc in (2, 3):
            assert not new, (args, rc, new, err)             # misuse writes nothing
