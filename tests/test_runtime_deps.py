"""What a run needs: `kanechain run` and `plot` work with none of the
optional dependencies importable (SciPy, SymPy, Jinja2, mpmath: the
`modes`, `derive` and `test` extras of pyproject.toml), as in the
runtime-only install of `make demo`; `kanechain modes` without SciPy says
in one line what to install and exits with status 2."""

from __future__ import annotations

import subprocess
import sys

from .support import ROOT

OPTIONAL = ("scipy", "sympy", "jinja2", "mpmath", "pytest", "hypothesis")


def kanechain_without_optional(*argv: str) -> subprocess.CompletedProcess:
    """The command in a fresh interpreter where the optional packages cannot
    be imported (a None in sys.modules makes `import x` fail as if absent)."""
    code = (f"import sys\nfor name in {OPTIONAL!r}:\n    sys.modules[name] = None\n"
            f"from kanechain.cli import main\nsys.exit(main({list(argv)!r}))\n")
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)


def test_a_run_and_its_figures_need_no_optional_dependency(tmp_path):
    out = tmp_path / "arm.npz"
    done = kanechain_without_optional("run", str(ROOT / "scenarios" / "robotic_arm.toml"), "-o", str(out), "-q")
    assert done.returncode == 0, done.stderr
    assert out.is_file()
    done = kanechain_without_optional("plot", str(out), "-o", str(tmp_path / "figures"))
    assert done.returncode == 0, done.stderr
    assert sorted(p.suffix for p in (tmp_path / "figures").iterdir()) and "Traceback" not in done.stderr


def test_modes_without_scipy_says_what_to_install():
    done = kanechain_without_optional("modes", str(ROOT / "scenarios" / "flexible_panel.toml"))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "SciPy" in lines[0] and 'kanechain[modes]' in lines[0], done.stderr
