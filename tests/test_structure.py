"""The package's structure: one import path, no import cycles.

- ``kanechain`` is imported from this working tree (the editable install), so
  the suite tests what is checked out;
- every module of the package loads once, under one name: no file of the
  checkout is in ``sys.modules`` twice (``derivation.model`` next to
  ``kanechain.derivation.model``, say), in a fresh interpreter that imports
  all of them and in this test session;
- the import graph of the package, read from the source (every ``import``,
  at the top or inside a function), has no cycle.
"""

from __future__ import annotations

import ast
import importlib
import json
import subprocess
import sys
from pathlib import Path

import kanechain

from .support import ROOT

# the package's folders in the checkout (pyproject.toml's package-dir)
PACKAGE_DIRS = {"kanechain": ROOT / "runtime", "kanechain.derivation": ROOT / "derivation",
                "kanechain.templates": ROOT / "templates", "kanechain.generated": ROOT / "generated"}


def package_modules() -> dict[str, Path]:
    """Module name -> source file, for every .py/.pyx module of the package."""
    out = {}
    for root_name, folder in PACKAGE_DIRS.items():
        for path in sorted(folder.rglob("*")):
            if path.suffix not in (".py", ".pyx") or "__pycache__" in path.parts:
                continue
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            if root_name == "kanechain" and parts and parts[0] in ("derivation", "templates", "generated"):
                continue  # not under runtime/
            out[".".join([root_name, *parts])] = path
    return out


MODULES = package_modules()


def is_package(name: str) -> bool:
    return MODULES[name].stem == "__init__" or name in PACKAGE_DIRS


def imports_of(name: str) -> set[str]:
    """The package modules that module ``name`` imports anywhere in its source."""
    path = MODULES[name]
    if path.suffix == ".pyx":
        return set()  # the Cython wrappers import only numpy and C headers
    tree = ast.parse(path.read_text(), str(path))
    here = name if is_package(name) else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            # `from pkg import sub` imports the submodule pkg.sub when there is one
            targets = [mod] + [f"{mod}.{alias.name}" for alias in node.names]
        else:
            continue
        found.update(t for t in targets if t in MODULES and t != name)
    return found


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def folder_of(name: str) -> Path:
    return Path(importlib.import_module(name).__file__).resolve().parent


def test_the_package_is_the_working_tree():
    assert Path(kanechain.__file__).resolve() == ROOT / "runtime" / "__init__.py"
    assert folder_of("kanechain.derivation.model") == ROOT / "derivation"
    # the compiled extensions are built in place, next to their sources
    assert folder_of("kanechain.generated._kernels") == ROOT / "generated"
    assert folder_of("kanechain.simulation._integrate") == ROOT / "runtime" / "simulation"


def test_the_scan_sees_the_package():
    assert {"kanechain.cli", "kanechain.scenario", "kanechain.scenario.loader", "kanechain.components",
            "kanechain.simulation.integrate", "kanechain.analysis.plotting", "kanechain.derivation.kane",
            "kanechain.templates.render", "kanechain.generated._kernels"} <= set(MODULES)
    assert "kanechain.scenario.readers" in imports_of("kanechain.scenario.loader")
    assert "kanechain.scenario" in imports_of("kanechain.scenario.loader")        # from . import
    assert "kanechain.analysis.advice" in imports_of("kanechain.cli")
    assert "kanechain.derivation.symbolic_kernel" in imports_of("kanechain.templates.sympy_kernels")


def test_no_import_cycles():
    graph = {name: imports_of(name) for name in MODULES}
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


SOURCE_DIRS = [*PACKAGE_DIRS.values(), ROOT / "tests", ROOT / "benchmarks", ROOT / "scenarios"]


def ours(f: str | None) -> bool:
    """A file of the checkout's sources (not of the virtualenv inside it)."""
    return bool(f) and any(Path(f).resolve().is_relative_to(d) for d in SOURCE_DIRS)


def files_twice(files: dict[str, str | None]) -> dict[str, list[str]]:
    """{module name: file} -> the source files behind more than one name."""
    by_file: dict[str, list[str]] = {}
    for name, f in files.items():
        if ours(f):
            by_file.setdefault(str(Path(f).resolve()), []).append(name)
    return {f: names for f, names in by_file.items() if len(names) > 1}


def test_every_module_loads_once_under_one_name():
    """A fresh interpreter imports every module of the package: each file is
    one module, and all of them are kanechain.*."""
    code = (
        "import importlib, sys, json\n"
        f"names = {sorted(MODULES)!r}\n"
        "for n in names:\n"
        "    importlib.import_module(n)\n"
        "out = {n: getattr(m, '__file__', None) for n, m in sys.modules.items()}\n"
        "print(json.dumps(out))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True,
                          text=True)
    files = json.loads(done.stdout)
    loaded = {n for n, f in files.items() if ours(f)}
    assert set(MODULES) <= loaded
    assert all(n.startswith("kanechain") for n in loaded), sorted(loaded)
    assert not files_twice(files)


def test_this_session_loaded_no_module_twice():
    """In the test process too (the suite has imported much by now): no file
    of the checkout stands under two module names."""
    assert not files_twice({n: getattr(m, "__file__", None) for n, m in list(sys.modules.items())})
    bare = [n for n in sys.modules if n.split(".")[0] in ("derivation", "templates", "generated", "runtime")]
    assert not bare, bare
