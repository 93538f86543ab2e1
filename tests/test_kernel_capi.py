"""The C-level contract: the kc_api capsule, model_ptr(), and the header in plain C.

The runtime's integrator calls the kernel through the capsule's function table
with the Kernel's kc_model; these calls, made here through ctypes, must give
bit-identical results to the Python methods.  The header and source must also
build as plain C99 with a C caller (how the benchmarks time the kernel).
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from kanechain.derivation.model import chain_frames
from kanechain.generated import _kernels
from kanechain.generated._kernels import Kernel
from .support.kernels import SOLVERS, random_model, random_state

ROOT = Path(__file__).resolve().parents[1]
P = ctypes.c_void_p
D = ctypes.POINTER(ctypes.c_double)


class KcApi(ctypes.Structure):
    _fields_ = [
        ("workspace_doubles", ctypes.CFUNCTYPE(ctypes.c_size_t, P)),
        ("kinematics", ctypes.CFUNCTYPE(None, P, D, D, D, D)),
        ("mass_props", ctypes.CFUNCTYPE(None, P, D, D, D, D)),
        ("dynamics", ctypes.CFUNCTYPE(ctypes.c_int, P, D, D, D, D, D, D, D)),
        ("energy_momentum", ctypes.CFUNCTYPE(None, P, D, D, D)),
        ("body_frames", ctypes.CFUNCTYPE(None, P, D, D)),
    ]


def api_table() -> KcApi:
    cap = _kernels.api_capsule()
    get = ctypes.pythonapi.PyCapsule_GetPointer
    get.restype, get.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    get_name = ctypes.pythonapi.PyCapsule_GetName
    get_name.restype, get_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    assert get_name(cap) == b"kanechain.kc_api"
    return KcApi.from_address(get(cap, b"kanechain.kc_api"))


def ptr(a: np.ndarray):
    return a.ctypes.data_as(D)


@pytest.mark.parametrize("solver", SOLVERS)
def test_capsule_table_matches_python_methods(solver):
    rng = np.random.default_rng(8)
    model = random_model(rng, [3, 5], massless_every=2)
    n = model.n_total
    s = {k: np.ascontiguousarray(v, dtype=float) for k, v in random_state(rng, n).items()}
    k = Kernel(model, solver=solver)
    api = api_table()
    mp = k.model_ptr()
    nws = api.workspace_doubles(mp)
    assert nws == k.workspace_doubles() > 0
    ws = np.full(nws, np.nan)   # the kernel must not read what it did not write
    api.kinematics(mp, ptr(ws), ptr(s["omega"]), ptr(s["theta"]), ptr(s["theta_dot"]))
    rd, wd, thdd = np.empty(3), np.empty(3), np.empty(n)
    status = api.dynamics(mp, ptr(ws), ptr(s["F_B"]), ptr(s["L_B"]), ptr(s["u"]), ptr(rd), ptr(wd), ptr(thdd))
    assert status == 0
    rd2, wd2, thdd2 = k.accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
    assert np.array_equal(rd, rd2) and np.array_equal(wd, wd2) and np.array_equal(thdd, thdd2)

    m_sc, c, cdot = np.empty(1), np.empty(3), np.empty(3)
    api.mass_props(mp, ptr(ws), ptr(m_sc), ptr(c), ptr(cdot))
    T, H = np.empty(1), np.empty(3)
    api.energy_momentum(mp, ptr(ws), ptr(T), ptr(H))
    e = k.energy_momentum(s["omega"], s["theta"], s["theta_dot"])
    assert m_sc[0] == e[0] and np.array_equal(c, e[1]) and np.array_equal(cdot, e[2])
    assert T[0] == e[3] and np.array_equal(H, e[4])

    # [B S_i] of every body after phase 1, against the chain's forward pass in NumPy
    frames = np.empty((n, 3, 3))
    api.body_frames(mp, ptr(ws), ptr(frames))
    lo = 0
    for ch in model.chains:
        ref = chain_frames(ch, s["theta"][lo:lo + ch.n]).dcm_BS
        assert np.abs(frames[lo:lo + ch.n] - ref).max() < 1e-14
        lo += ch.n
    assert np.array_equal(k.body_frames(s["theta"]), frames)


def test_output_arrays_are_filled_in_place():
    rng = np.random.default_rng(9)
    model = random_model(rng, [4])
    s = random_state(rng, 4)
    k = Kernel(model)
    outs = (np.empty(3), np.empty(3), np.empty(4))
    got = k.accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"], *outs)
    assert all(g is o for g, o in zip(got, outs))
    fresh = k.accelerations(s["omega"], s["theta"], s["theta_dot"], s["u"], s["F_B"], s["L_B"])
    assert all(np.array_equal(a, b) for a, b in zip(outs, fresh))


C_CALLER = r"""
#include <stdio.h>
#include "kanechain_kernel.h"
int main(void)
{
    /* two chains, 1 and 2 bodies, the middle one massless */
    const int off[3] = {0, 1, 3};
    const double mass[3] = {2.0, 0.0, 1.5};
    const double I[27] = {0.3, 0.01, 0.02, 0.01, 0.4, 0.03, 0.02, 0.03, 0.5,
                          0, 0, 0, 0, 0, 0, 0, 0, 0,
                          0.2, 0.0, 0.01, 0.0, 0.25, 0.0, 0.01, 0.0, 0.3};
    const double rc[9] = {0.3, 0.1, -0.2, 0.2, 0.0, 0.1, 0.5, -0.1, 0.05};
    const double rp[9] = {1.0, 0.2, 0.0, -0.8, 0.5, 0.1, 0.0, 0.0, 0.7};
    const double s[9] = {0.0, 0.0, 1.0, 0.6, 0.8, 0.0, 0.0, 1.0, 0.0};
    const double E[27] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 0, -1, 0, 0, 0, 0, 1};
    kc_model m = {2, 3, off, 50.0, {10, 0.1, 0, 0.1, 12, 0.2, 0, 0.2, 9}, {0.05, -0.02, 0.1},
                  mass, I, rc, rp, s, E, NULL, KC_SOLVER_RECURSIVE};
    double ws[4096], th[3] = {0.3, -1.0, 2.0}, thd[3] = {0.5, -0.2, 0.9}, u[3] = {0.1, 0.0, -0.3};
    double w[3] = {0.1, -0.2, 0.3}, F[3] = {1.0, 0.0, -2.0}, L[3] = {0.0, 0.5, 0.1};
    double rd[3], wd[3], thdd[3];
    if (kc_workspace_doubles(&m) > sizeof ws / sizeof ws[0]) return 3;
    for (int solver = 0; solver < 2; ++solver) {
        m.solver = solver;
        if (kc_accelerations(&m, ws, w, th, thd, F, L, u, rd, wd, thdd)) return 2;
        printf("%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
               rd[0], rd[1], rd[2], wd[0], wd[1], wd[2], thdd[0], thdd[1], thdd[2]);
    }
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")
def test_plain_c_caller(tmp_path):
    from kanechain.derivation.model import Body, Chain, Hub, Model

    src = tmp_path / "caller.c"
    src.write_text(C_CALLER)
    exe = tmp_path / "caller"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(ROOT / "generated"),
                    str(src), str(ROOT / "generated" / "kanechain_kernel.c"), "-lm", "-o", str(exe)], check=True)
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split("\n")
    got = [np.array([float(x) for x in line.split()]) for line in lines[:2]]

    r = lambda a: np.array(a, float).reshape(3, 3)
    eye = np.eye(3)
    I = [r([0.3, 0.01, 0.02, 0.01, 0.4, 0.03, 0.02, 0.03, 0.5]), np.zeros((3, 3)),
         r([0.2, 0.0, 0.01, 0.0, 0.25, 0.0, 0.01, 0.0, 0.3])]
    rc = [[0.3, 0.1, -0.2], [0.2, 0.0, 0.1], [0.5, -0.1, 0.05]]
    rp = [[1.0, 0.2, 0.0], [-0.8, 0.5, 0.1], [0.0, 0.0, 0.7]]
    s = [[0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [0.0, 1.0, 0.0]]
    E = [eye, eye, r([0, 1, 0, -1, 0, 0, 0, 0, 1])]
    bodies = [Body(mass=mv, I_Sc_S=I[i], r_ScS_S=rc[i], r_SP_P=rp[i], s_hat_S=s[i], dcm_S0P=E[i])
              for i, mv in enumerate([2.0, 0.0, 1.5])]
    model = Model(Hub(50.0, r([10, 0.1, 0, 0.1, 12, 0.2, 0, 0.2, 9]), [0.05, -0.02, 0.1]),
                  (Chain("a", bodies[:1]), Chain("b", bodies[1:])))
    args = (np.array([0.1, -0.2, 0.3]), np.array([0.3, -1.0, 2.0]), np.array([0.5, -0.2, 0.9]),
            np.array([0.1, 0.0, -0.3]), np.array([1.0, 0.0, -2.0]), np.array([0.0, 0.5, 0.1]))
    for solver, line in zip(SOLVERS, got):
        want = np.concatenate(Kernel(model, solver=solver).accelerations(*args))
        # same source, but compiled with other flags: equal to rounding
        assert np.max(np.abs(line - want)) <= 1e-14 * np.max(np.abs(want))


def test_bind_evaluate_equals_accelerations_and_bad_arrays_are_named():
    rng = np.random.default_rng(10)
    model = random_model(rng, [3])
    s = random_state(rng, 3)
    k = Kernel(model, solver="dense")
    ins = [s[key] for key in ("omega", "theta", "theta_dot", "u", "F_B", "L_B")]
    outs = (np.empty(3), np.empty(3), np.empty(3))
    k.bind(*ins, *outs)
    k.evaluate()
    want = k.accelerations(*ins)
    assert all(np.array_equal(a, b) for a, b in zip(outs, want))
    with pytest.raises(ValueError, match="theta_dot"):
        k.accelerations(s["omega"], s["theta"], np.zeros(4))
    with pytest.raises(ValueError, match="rddot_out"):
        k.accelerations(*ins, rddot_out=np.zeros(3, dtype=np.float32))
    with pytest.raises(TypeError, match="theta_ddot_out"):
        k.accelerations(*ins, theta_ddot_out=np.zeros(6)[::2])
    with pytest.raises(ValueError, match="omega"):
        k.accelerations(np.zeros(3, dtype=np.int64), s["theta"], s["theta_dot"])
