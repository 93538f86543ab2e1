"""The C assignment lists of derivation/symbolic_kernel.py, compiled with the
system C compiler and run through ctypes, against the SymPy Kane model and
the NumPy reference."""

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from kanechain.derivation import kane, symbolic_kernel
from kanechain.derivation import reference as ref
from kanechain.derivation.samples import random_model, random_state

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def _compile(code, tmp_path):
    lines = ["#include <math.h>", "void kc_symbolic(const double *in, double *out) {"]
    lines += [f"    const double {name} = in[{k}];" for k, (name, _, _) in enumerate(code.inputs)]
    lines += [f"    const double {lhs} = {rhs};" for lhs, rhs in code.assignments]
    lines += [f"    out[{k}] = {name};" for k, name in enumerate(code.outputs)]
    lines.append("}")
    src = tmp_path / f"kc_symbolic_{code.n}.c"
    src.write_text("\n".join(lines) + "\n")
    lib = tmp_path / f"kc_symbolic_{code.n}.so"
    subprocess.run(["gcc", "-O1", "-std=c99", "-Wall", "-Werror", "-shared", "-fPIC", "-o", str(lib), str(src), "-lm"],
                   check=True)
    fn = ctypes.CDLL(str(lib)).kc_symbolic
    fn.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double)]
    return fn


def _inputs(code, model, s):
    hub, bodies = model.hub, model.chains[0].bodies
    fields = {
        "hub_mass": [hub.mass], "hub_I_Bc_B": np.ravel(hub.I_Bc_B), "hub_r_BcB_B": hub.r_BcB_B,
        "mass": [b.mass for b in bodies], "I_Sc_S": np.concatenate([np.ravel(b.I_Sc_S) for b in bodies]),
        "r_ScS_S": np.concatenate([b.r_ScS_S for b in bodies]),
        "r_SP_P": np.concatenate([b.r_SP_P for b in bodies]),
        "s_hat_S": np.concatenate([b.s_hat_S for b in bodies]),
        "dcm_S0P": np.concatenate([np.ravel(b.dcm_S0P) for b in bodies]),
        "omega_BN_B": s.omega_BN_B, "theta": s.theta, "theta_dot": s.theta_dot,
        "F_B": s.F_B, "L_B": s.L_B, "u": s.u,
    }
    return np.array([fields[f][i] for _, f, i in code.inputs], float)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_generated_c_matches_kane_and_reference(n, tmp_path):
    code = symbolic_kernel.generate(n)
    fn = _compile(code, tmp_path)
    index = {name: k for k, name in enumerate(code.outputs)}
    rng = np.random.default_rng(40 + n)
    for _ in range(5):
        model = random_model(rng, (n,))
        s = random_state(rng, model)
        x = _inputs(code, model, s)
        out = np.zeros(len(code.outputs))
        fn(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), out.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        M = np.array([[out[index[name]] for name in row] for row in code.mass_matrix])
        f = np.array([out[index[name]] for name in code.forcing])
        M_k, f_k = kane.numeric((n,)).system(model, s.omega_BN_B, s.theta, s.theta_dot, s.u, s.F_B, s.L_B)
        assert np.max(np.abs(M - M_k)) < 1e-13 * np.max(np.abs(M_k))
        assert np.max(np.abs(f - f_k)) < 1e-13 * np.max(np.abs(f_k))
        acc = np.linalg.solve(M, f)
        r = ref.accelerations(model, s.omega_BN_B, s.theta, s.theta_dot, s.u, s.F_B, s.L_B)
        expect = np.concatenate([r.rddot_BN_B, r.omegadot_BN_B, r.theta_ddot])
        assert np.max(np.abs(acc - expect)) < 1e-11 * np.max(np.abs(expect))


def test_generation_is_deterministic_and_well_formed():
    a = symbolic_kernel.generate.__wrapped__(2)
    b = symbolic_kernel.generate.__wrapped__(2)
    assert a == b
    lhs = [l for l, _ in a.assignments]
    assert len(set(lhs)) == len(lhs)
    assert set(a.outputs) <= set(lhs)
    assert len({name for name, _, _ in a.inputs} & set(lhs)) == 0
    assert len(a.forcing) == 8 and len(a.mass_matrix) == 8
    assert all(a.mass_matrix[i][j] == a.mass_matrix[j][i] for i in range(8) for j in range(8))


def test_generate_rejects_unsupported_n():
    with pytest.raises(ValueError):
        symbolic_kernel.generate(4)
