"""Kernels emitted from the SymPy Kane model (generated/kc_sympy_*.c) against the
recursive kernel.

The SymPy kernels solve Kane's full (6+n) system with no recursion of the
paper (derivation/kane.py, rendered by templates/kc_sympy.c.jinja); the
recursive kernel must agree at random general parameters and states (random
axes, offsets, full inertias, DCMs, hub CoM offset; a massless middle body at
n = 3) to 1e-12 relative, and the panel kernels (numbers compiled in) with the
recursive kernel on the benchmark's chain.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from kanechain.generated._kernels import Kernel
from kanechain.templates import specializations as spz
from kanechain.templates import sympy_kernels as syk
from .support.kernels import random_model, random_state, rel

ROOT = Path(__file__).resolve().parents[1]
GEN = ROOT / "generated"
KERNELS = [f"sympy_n{n}" for n in syk.SYMPY_SIZES] + [f"sympy_panel_n{n}" for n in syk.PANEL_SIZES]
STATES = 4

CALLER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "kanechain_sympy.h"
typedef int (*acc_fn)(const kc_model *, double *, const double *, const double *, const double *,
                      const double *, const double *, const double *, double *, double *, double *);
typedef struct { const char *name; size_t (*wsd)(const kc_model *); acc_fn acc; } entry;
static const entry table[] = {
%(table)s
    {0, 0, 0}};
static int rd(double *x, int n) { for (int i = 0; i < n; ++i) if (scanf("%%lf", x + i) != 1) return 1; return 0; }
int main(void)
{
    char name[64];
    int n;
    while (scanf("%%63s %%d", name, &n) == 2) {
        const entry *e = table;
        while (e->name && strcmp(e->name, name)) ++e;
        if (!e->name) return 4;
        int off[2] = {0, n};
        double *p = malloc(sizeof(double) * (13 + 40 * n + 12));
        double *mass = p + 13, *I = mass + n, *rc = I + 9 * n, *rp = rc + 3 * n, *s = rp + 3 * n;
        double *E = s + 3 * n, *w = E + 9 * n, *th = w + 3, *thd = th + n, *u = thd + n, *F = u + n, *L = F + 3;
        if (rd(p, 13 + 28 * n) || rd(w, 3 + 3 * n + 6)) return 1;
        kc_model m = {1, n, off, p[0], {0}, {0}, mass, I, rc, rp, s, E, NULL, 0};
        memcpy(m.hub_I_Bc_B, p + 1, 9 * sizeof(double));
        memcpy(m.hub_r_BcB_B, p + 10, 3 * sizeof(double));
        double *ws = malloc(sizeof(double) * e->wsd(NULL)), r[3], wd[3], *thdd = malloc(sizeof(double) * n);
        int status = e->acc(&m, ws, w, th, thd, F, L, u, r, wd, thdd);
        printf("%%s %%d", name, status);
        for (int k = 0; k < 3; ++k) printf(" %%.17g", r[k]);
        for (int k = 0; k < 3; ++k) printf(" %%.17g", wd[k]);
        for (int k = 0; k < n; ++k) printf(" %%.17g", thdd[k]);
        printf("\n");
        free(p); free(ws); free(thdd);
    }
    return 0;
}
"""


def model_numbers(model) -> list[float]:
    bodies = model.chains[0].bodies
    out = [model.hub.mass, *model.hub.I_Bc_B.ravel(), *model.hub.r_BcB_B, *(b.mass for b in bodies)]
    for attr in ("I_Sc_S", "r_ScS_S", "r_SP_P", "s_hat_S", "dcm_S0P"):
        out += [x for b in bodies for x in getattr(b, attr).ravel()]
    return out


@pytest.fixture(scope="module")
def caller(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs a C compiler")
    assert all((GEN / f"kc_{k}.c").exists() for k in KERNELS), "run make derive"
    tmp = tmp_path_factory.mktemp("sympy")
    table = "\n".join(f'    {{"{k}", kc_{k}_workspace_doubles, kc_{k}_accelerations}},' for k in KERNELS)
    src = tmp / "caller.c"
    src.write_text(CALLER % {"table": table})
    exe = tmp / "caller"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Werror", "-I", str(GEN), str(src),
                    *(str(GEN / f"kc_{k}.c") for k in KERNELS), "-lm", "-o", str(exe)], check=True)
    return exe


def run(exe, cases):
    """cases: (kernel name, model, state) -> [(status, rddot, omegadot, theta_ddot)]"""
    lines = []
    for name, model, s in cases:
        nums = model_numbers(model) + [*s["omega"], *s["theta"], *s["theta_dot"], *s["u"], *s["F_B"], *s["L_B"]]
        lines.append(f"{name} {model.n_total} " + " ".join(repr(float(x)) for x in nums))
    out = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    results = []
    for line, (name, model, _) in zip(out.stdout.strip().split("\n"), cases, strict=True):
        f = line.split()
        assert f[0] == name
        x = np.array([float(v) for v in f[2:]])
        results.append((int(f[1]), x[:3], x[3:6], x[6:]))
    return results


def compare(results, cases, tol):
    for (status, rd, wd, thdd), (name, model, s) in zip(results, cases):
        assert status == 0, name
        want = Kernel(model).accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
        err = {"rddot": rel(rd, want[0]), "omegadot": rel(wd, want[1]), "theta_ddot": rel(thdd, want[2])}
        assert max(err.values()) <= tol, f"{name}: {err}"


def test_sympy_kernels_match_the_recursive_kernel(caller):
    rng = np.random.default_rng(77)
    cases = []
    for n in syk.SYMPY_SIZES:
        for _ in range(STATES):
            model = random_model(rng, [n], massless_every=2 if n == 3 else 0)
            cases.append((f"sympy_n{n}", model, random_state(rng, n)))
    compare(run(caller, cases), cases, 1e-12)


def test_sympy_panel_kernels_match_the_recursive_kernel(caller):
    rng = np.random.default_rng(78)
    cases = [(f"sympy_panel_n{n}", spz.panel_model(n), random_state(rng, n))
             for n in syk.PANEL_SIZES for _ in range(STATES)]
    compare(run(caller, cases), cases, 1e-12)


def test_sympy_kernel_refuses_another_model(caller):
    rng = np.random.default_rng(79)
    model = random_model(rng, [3])
    case = [("sympy_n2", random_model(rng, [2]), random_state(rng, 2))]
    # a 3-body model handed to the 2-body kernel: the kernel checks n_total and returns 3
    case_bad = [("sympy_n2", model, random_state(rng, 3))]
    assert run(caller, case)[0][0] == 0
    lines_ok = run(caller, case_bad)
    assert lines_ok[0][0] == 3
