"""docs/scenario-format.md is the complete reference of the formats.

The loader's schema (``loader.SCHEMA``: the keys each reader declares, and
``Table`` refuses to read an undeclared one) is walked table by table: every
accepted key needs its row, with unit, default, allowed values, frame and
meaning, in the section of its table, and every row must name a key the
loader accepts.  Every key a trajectory file holds needs its row too.  A key
added to the format fails here, naming the key and the section to add it to.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model
from kanechain.scenario import Scenario, Simulation
from kanechain.scenario.controller import MrpPD
from kanechain.scenario.loader import SCHEMA
from kanechain.scenario.tables import UNDECLARED, Keys
from kanechain.simulation.integrate import IntegrationError, run

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "docs" / "scenario-format.md"
COLUMNS = ("key", "unit", "default", "allowed", "frame", "meaning")
TRAJECTORY = "Trajectory file (.npz)"


def sections(text: str) -> dict[str, str]:
    """Heading (backticks dropped) -> the text under it, up to the next heading."""
    out, head, body = {}, None, []
    for line in text.splitlines():
        m = re.match(r"#{2,4} (.*)", line)
        if m:
            if head is not None:
                out[head] = "\n".join(body)
            head, body = m.group(1).replace("`", "").strip(), []
        else:
            body.append(line)
    if head is not None:
        out[head] = "\n".join(body)
    return out


def rows(body: str) -> dict[str, list[str]]:
    """The first table of a section: each name of a row's first cell
    (``a``, ``b`` in "`a`, `b`"; plain text such as "hinge keys") -> its cells."""
    out = {}
    for line in body.splitlines():
        if not line.startswith("|") or set(line) <= set("|- "):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip()[1:-1])]  # \| is a literal |
        names = re.findall(r"`([^`]+)`", cells[0]) or [cells[0]]
        for name in names:
            out[name] = cells
    out.pop("key", None)  # the header row
    return out


def table_key(name: str) -> str:
    """``[hub.orbit]`` -> ``orbit``, ``[[effector.link.axis]]`` -> ``axis``."""
    return name.strip("[]").rsplit(".", 1)[-1]


def nodes(keys: Keys, seen=None):
    """Every table node of the schema: sub-tables, groups and types."""
    seen = [] if seen is None else seen
    if keys is UNDECLARED or any(k is keys for k in seen):
        return seen
    seen.append(keys)
    for child in (*keys.tables.values(), *keys.groups, *keys.types.values()):
        nodes(child, seen)
    return seen


DOC = REFERENCE.read_text(encoding="utf-8")
SECTIONS = sections(DOC)
SCHEMA_NODES = nodes(SCHEMA)


def _where(node: Keys) -> str:
    return f"the section `{node.heading}` of docs/scenario-format.md"


def test_schema_is_walked():
    headings = {n.heading for n in SCHEMA_NODES}
    # the walk reaches the nested component tables and the profile types
    for h in ("[hub.orbit]", "[[effector.link.axis]]", "[effector.wheel]", "Hinge keys",
              '[...profile] type = "smoothed_bang_bang"', '[[effector]] type = "flexible_panel"'):
        assert h in headings
    assert sum(len(n.keys) for n in SCHEMA_NODES) > 100


@pytest.mark.parametrize("node", SCHEMA_NODES, ids=lambda n: n.heading)
def test_every_accepted_key_is_documented(node: Keys):
    assert node.heading in SECTIONS, (
        f"the loader accepts the table {node.heading} (keys {', '.join(node.all_keys())}), "
        f"but docs/scenario-format.md has no heading '### `{node.heading}`': add that section "
        f"with a table of its keys ({' | '.join(COLUMNS)})")
    documented = rows(SECTIONS[node.heading])
    for key in node.keys:
        assert key in documented, (
            f"{node.heading}: the loader accepts the key '{key}', which docs/scenario-format.md "
            f"does not document: add a row | `{key}` | unit | default | allowed | frame | meaning | "
            f"to {_where(node)}")
        cells = documented[key]
        assert len(cells) == len(COLUMNS) and all(cells), (
            f"{node.heading}: the row of '{key}' in docs/scenario-format.md needs all of "
            f"{', '.join(COLUMNS)} (write — where none applies), got {cells}")
    for key, sub in node.tables.items():
        assert any(n.startswith("[") and table_key(n) == key for n in documented), (
            f"{node.heading}: the loader accepts the sub-table '{key}', which {_where(node)} "
            f"does not list: add a row | `{sub.heading.split(' ')[0]}` | ... |")
    for group in node.groups:
        assert group.heading.lower() in (n.lower() for n in documented), (
            f"{node.heading} takes the {group.heading.lower()} ({', '.join(group.all_keys())}): "
            f"add a row | {group.heading.lower()} | | | | | see [{group.heading}](...) | to {_where(node)}")


@pytest.mark.parametrize("node", SCHEMA_NODES, ids=lambda n: n.heading)
def test_every_documented_key_is_accepted(node: Keys):
    group_rows = {g.heading.lower() for g in node.groups}
    for name in rows(SECTIONS.get(node.heading, "")):
        if name.lower() in group_rows:
            continue
        accepted = table_key(name) in node.tables if name.startswith("[") else name in node.keys
        assert accepted, (f"{_where(node)} documents '{name}', which the loader does not accept "
                          f"in {node.heading} (accepted: {', '.join(node.all_keys())})")


def _controlled_run():
    body = Body(mass=2.0, I_Sc_S=np.diag([0.3, 0.2, 0.3]), r_ScS_S=[0.1, 0.5, 0.0],
                r_SP_P=[0.0, 1.0, 0.0], s_hat_S=[1.0, 0.0, 0.0], where="arm.body[1]")
    scenario = Scenario(model=Model(Hub(100.0, np.diag([10.0, 11.0, 12.0])), [Chain("arm", [body])]),
                        simulation=Simulation(duration=0.2, dt=0.1),
                        controller=MrpPD(sigma_RN=[0.1, 0.0, 0.0], K=1.0, P=5.0))
    return run(scenario)


def test_every_trajectory_key_is_documented(tmp_path):
    traj = _controlled_run()  # a controller: the run writes every optional key
    path = tmp_path / "t.npz"
    traj.save(path)
    with np.load(path) as data:
        written = set(data.files)
    documented = rows(SECTIONS[TRAJECTORY])
    for key in sorted(written):
        assert key in documented, (
            f"a trajectory file holds '{key}', which docs/scenario-format.md does not document: "
            f"add a row | `{key}` | shape | unit | frame | meaning | to its section "
            f"'## Trajectory file (`.npz`)'")
        assert len(documented[key]) == 5 and all(documented[key]), documented[key]
    # a diverged run kept with --keep-partial adds its one-line report
    stiff = Body(mass=2.0, I_Sc_S=np.diag([0.3, 0.2, 0.3]), r_ScS_S=[0.1, 0.5, 0.0],
                 r_SP_P=[0.0, 1.0, 0.0], s_hat_S=[1.0, 0.0, 0.0], hinge=Hinge(theta=0.1, k=1e6),
                 where="arm.body[1]")
    with pytest.raises(IntegrationError) as err:
        run(Scenario(model=Model(Hub(100.0, np.diag([10.0, 11.0, 12.0])), [Chain("arm", [stiff])]),
                     simulation=Simulation(duration=1.0, dt=0.1)))
    err.value.partial.save(tmp_path / "partial.npz")
    with np.load(tmp_path / "partial.npz") as data:
        assert set(data.files) - written == {"failure"}
        written |= set(data.files)
    stale = set(documented) - written
    assert not stale, f"docs/scenario-format.md documents trajectory keys no run writes: {sorted(stale)}"


def test_reference_is_self_contained():
    """No tracked file points outside the repository (the format's first
    spec and the paper's text lived in a folder beside it)."""
    outside = re.compile("|".join(["\\.\\./" + "shared", "shared" + "/spec", "shared" + "/paper"]))
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True,
                           text=True).stdout.split("\0")
    offenders = [f for f in files if f and (ROOT / f).is_file()
                 and outside.search((ROOT / f).read_text(encoding="utf-8", errors="replace"))]
    assert offenders == [], f"these files refer to a file outside the repository: {offenders}"
