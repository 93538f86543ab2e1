"""Kernels specialized for one model (generated/kc_panel_n*_*.c) against the general kernel.

Each specialized kernel is compiled with a small C caller (as the benchmark
does) and evaluated at random states; the general kernel, through Python,
with the same model, must agree to rounding: the arithmetic is the same apart
from the constants the compiler folds (1e-13 relative).  The baked-in model
must be the benchmark's chain (tests/support/kernel_chain.py).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from kanechain.generated._kernels import Kernel
from kanechain.templates import specializations as spz
from kanechain.templates.build import C_FLAGS, compiler
from .support.kernels import rel

ROOT = Path(__file__).resolve().parents[1]
GEN = ROOT / "generated"
STATES = 3

CALLER_HEAD = r"""
#include <stdio.h>
#include <stdlib.h>
#include "kanechain_special.h"
typedef int (*acc_fn)(const kc_model *, double *, const double *, const double *, const double *,
                      const double *, const double *, const double *, double *, double *, double *);
typedef void (*kin_fn)(const kc_model *, double *, const double *, const double *, const double *);
typedef void (*em_fn)(const kc_model *, const double *, double *, double *);
typedef size_t (*ws_fn)(const kc_model *);
static int rd(double *x, int n) { for (int i = 0; i < n; ++i) if (scanf("%lf", x + i) != 1) return 1; return 0; }
static int run(const char *name, int n, ws_fn wsd, acc_fn acc, kin_fn kin, em_fn em)
{
    double *ws = malloc(wsd(NULL) * sizeof(double)), *th = malloc(n * sizeof(double));
    double *thd = malloc(n * sizeof(double)), *u = malloc(n * sizeof(double)), *thdd = malloc(n * sizeof(double));
    double w[3], F[3], L[3], r[3], wd[3], T, H[3];
    for (int s = 0; s < STATES; ++s) {
        if (rd(w, 3) || rd(th, n) || rd(thd, n) || rd(u, n) || rd(F, 3) || rd(L, 3)) return 1;
        if (acc(NULL, ws, w, th, thd, F, L, u, r, wd, thdd)) return 2;
        kin(NULL, ws, w, th, thd);
        em(NULL, ws, &T, H);
        printf("%s", name);
        for (int k = 0; k < 3; ++k) printf(" %.17g", r[k]);
        for (int k = 0; k < 3; ++k) printf(" %.17g", wd[k]);
        for (int k = 0; k < n; ++k) printf(" %.17g", thdd[k]);
        printf(" %.17g %.17g %.17g %.17g\n", T, H[0], H[1], H[2]);
    }
    free(ws); free(th); free(thd); free(u); free(thdd);
    return 0;
}
int main(void)
{
"""


def caller_source(specials) -> str:
    lines = [f"#define STATES {STATES}", CALLER_HEAD]
    for sp in specials:
        p = f"kc_{sp.name}_"
        lines.append(f'    if (run("{sp.name}", {sp.model.n_total}, {p}workspace_doubles, {p}accelerations, '
                     f"{p}kinematics, {p}energy_momentum)) return 1;")
    lines.append("    return 0;\n}\n")
    return "\n".join(lines)


def state(rng, n):
    return dict(omega=rng.normal(scale=0.3, size=3), theta=rng.uniform(-np.pi, np.pi, n),
                theta_dot=rng.normal(scale=0.5, size=n), u=rng.normal(scale=10.0, size=n),
                F_B=rng.normal(scale=10.0, size=3), L_B=rng.normal(scale=10.0, size=3))


def test_special_model_is_the_benchmark_chain():
    from .support.kernel_chain import chain_model

    for n in spz.SPECIAL_SIZES:
        a, b = spz.panel_model(n), chain_model(n)
        assert a.hub.mass == b.hub.mass and np.array_equal(a.hub.I_Bc_B, b.hub.I_Bc_B)
        assert np.array_equal(a.hub.r_BcB_B, b.hub.r_BcB_B)
        assert len(a.chains) == len(b.chains) == 1
        for x, y in zip(a.chains[0].bodies, b.chains[0].bodies, strict=True):
            for attr in ("mass", "I_Sc_S", "r_ScS_S", "r_SP_P", "s_hat_S", "dcm_S0P"):
                assert np.array_equal(getattr(x, attr), getattr(y, attr)), (n, attr)
            assert x.hinge.locked == y.hinge.locked, n


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")
def test_specialized_kernels_match_the_general_kernel(tmp_path):
    specials = spz.specials()
    src = tmp_path / "caller.c"
    src.write_text(caller_source(specials))
    exe = tmp_path / "caller"
    objs = []
    for sp in specials:   # one translation unit each, as the header says
        obj = tmp_path / f"{sp.name}.o"
        subprocess.run([*compiler(), *C_FLAGS, "-Wall", "-Werror", "-I", str(GEN), "-c",
                        str(GEN / f"kc_{sp.name}.c"), "-o", str(obj)], check=True)
        objs.append(str(obj))
    subprocess.run([*compiler(), *C_FLAGS, "-Wall", "-Werror", "-I", str(GEN), str(src), *objs, "-lm",
                    "-o", str(exe)], check=True)

    rng = np.random.default_rng(2024)
    inputs, expected = [], []
    for sp in specials:
        n = sp.model.n_total
        k = Kernel(sp.model, solver=sp.solver)
        for _ in range(STATES):
            s = state(rng, n)
            inputs.append(" ".join(repr(float(x)) for key in ("omega", "theta", "theta_dot", "u", "F_B", "L_B")
                                   for x in np.ravel(s[key])))
            acc = k.accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
            em = k.energy_momentum(s["omega"], s["theta"], s["theta_dot"])
            expected.append((sp.name, n, acc, em))
    out = subprocess.run([str(exe)], input="\n".join(inputs) + "\n", check=True, capture_output=True,
                         text=True).stdout.strip().split("\n")
    assert len(out) == len(expected)
    for line, (name, n, (rd, wd, thdd), em) in zip(out, expected):
        fields = line.split()
        assert fields[0] == name
        x = np.array([float(v) for v in fields[1:]])
        got = dict(rddot=x[:3], omegadot=x[3:6], theta_ddot=x[6:6 + n], T=x[6 + n], H=x[7 + n:])
        err = {"rddot": rel(got["rddot"], rd), "omegadot": rel(got["omegadot"], wd),
               "theta_ddot": rel(got["theta_ddot"], thdd), "T": rel(got["T"], em[3]), "H": rel(got["H"], em[4])}
        # The specialized kernel folds the model's constants, and the extension is
        # built with -march=native (FMA), so the two round differently.  The
        # recursive solve is backward stable and keeps them within 1e-13; the
        # dense solve's Cholesky of M_theta (cond 1.1e5 at N = 16 on this chain)
        # amplifies that rounding, so it is held to the kernels' stated accuracy
        # for N <= 16 (1e-12, issue 3), against which it measures 3e-13.
        bound = 1e-12 if name.endswith("_dense") else 1e-13
        assert max(err.values()) <= bound, f"{name}: {err}"
