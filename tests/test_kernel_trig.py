"""The kernel's own vectorized sine and cosine (``sincos_all`` in
generated/kanechain_kernel_body.h) against libm's, through ``math``.

The kernel computes cos and sin of every hinge angle in one vectorized pass
(Cody-Waite reduction by pi/2, Cephes' polynomials), not with one libm call
per hinge.  Compiled here with the project's flags from the general kernel's
translation unit; every result must be within 2^-53 (half an ulp of 1) of
libm's, absolutely
(an entry of a rotation matrix), at angles up to a reaction wheel's many
turns and at the quadrant boundaries, and non-finite angles must give NaN as
libm's do.
"""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest

from kanechain.templates.build import C_FLAGS, compiler

from .support import GENERATED

CALLER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "kanechain_kernel.c"   /* the general kernel, for its static sincos_all */
int main(void)
{
    int n;
    if (scanf("%d", &n) != 1) return 1;
    double *x = malloc(n * sizeof *x), *c = malloc(n * sizeof *c), *s = malloc(n * sizeof *s);
    for (int i = 0; i < n; ++i)
        if (scanf("%lf", x + i) != 1) return 1;
    sincos_all(x, n, c, s);
    for (int i = 0; i < n; ++i) printf("%.17g %.17g\n", c[i], s[i]);
    return 0;
}
"""


@pytest.fixture(scope="module")
def sincos_all(tmp_path_factory):
    folder = tmp_path_factory.mktemp("trig")
    src, exe = folder / "trig.c", folder / "trig"
    src.write_text(CALLER)
    subprocess.run([*compiler(), *C_FLAGS, "-I", str(GENERATED), str(src), "-o", str(exe), "-lm"], check=True)

    def run(x):
        inp = f"{len(x)}\n" + "\n".join(repr(float(v)) for v in x) + "\n"
        out = subprocess.run([str(exe)], input=inp, capture_output=True, text=True, check=True).stdout.split()
        v = np.array([float(t) for t in out]).reshape(-1, 2)
        return v[:, 0], v[:, 1]
    return run


def test_within_half_an_ulp_of_one_of_libm(sincos_all):
    rng = np.random.default_rng(7)
    x = np.concatenate([
        rng.uniform(-4.0, 4.0, 5000),              # hinge angles
        rng.uniform(-1e3, 1e3, 5000),
        rng.uniform(-1e6, 1e6, 5000),              # a wheel at 300 rad/s for an hour
        rng.uniform(-2.0**26, 2.0**26, 5000),      # the end of the vectorized range
        np.arange(-400, 401) * (math.pi / 4),      # octant and quadrant boundaries
        np.nextafter(np.arange(-40, 41) * (math.pi / 4), np.inf),
        [0.0, -0.0, 5e-324, 1e-300, 2.0**26, -(2.0**26), 2.0**26 + 1, 1e10, -1e300],
    ])
    c, s = sincos_all(x)
    dc = np.abs(c - np.array([math.cos(v) for v in x]))
    ds = np.abs(s - np.array([math.sin(v) for v in x]))
    worst = int(np.argmax(np.maximum(dc, ds)))
    assert max(dc.max(), ds.max()) <= 2.0**-53, f"x = {x[worst]!r}: cos off by {dc[worst]:.3g}, sin by {ds[worst]:.3g}"


def test_special_angles(sincos_all):
    c, s = sincos_all([math.inf, -math.inf, math.nan, -0.0])
    assert np.all(np.isnan(c[:3])) and np.all(np.isnan(s[:3]))
    assert c[3] == 1.0 and s[3] == 0.0     # (the sign of a zero sine is not kept: it enters only products)
