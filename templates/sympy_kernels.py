"""Kernels emitted from the SymPy Kane model (derivation/symbolic_kernel.py).

The derivation gives, for one chain of n = 1..3 bodies, straight-line C
assignments for the full (6+n) mass matrix MM and forcing f of Kane's
equations (Eqs. 3-5), MM [rddot_BN_B; omegadot_BN_B; theta''] = f.  Here
they are arranged for the template kc_sympy.c.jinja:

- ``sympy_n<n>``: reads the parameters from the kc_model (one chain of n
  bodies), an implementation independent of the recursive kernels for the
  equivalence tests;
- ``sympy_panel_n<n>``: the benchmark model's numbers (specializations.py)
  as constants, the SymPy-with-numbers kernel the benchmark times.

Both keep the general entry-point signature.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..derivation import symbolic_kernel
from . import specializations

SYMPY_SIZES = (1, 2, 3)
PANEL_SIZES = tuple(n for n in specializations.SPECIAL_SIZES if n in SYMPY_SIZES)

# how a kc_dynamics argument or kc_model field is read, by the derivation's input table
ARGUMENTS = {"omega_BN_B", "theta", "theta_dot", "F_B", "L_B", "u"}
IDENT = re.compile(r"[A-Za-z_]\w*")


@dataclass(frozen=True)
class SympyKernel:
    name: str            # entry points kc_<name>_...
    n: int
    description: str
    context: dict


def _stage(lhs: str) -> str:
    """Which of symbolic_kernel's four stages an assignment belongs to (for the comments)."""
    if lhs.startswith(("cos_theta_", "sin_theta_")):
        return "trigonometry of the hinge angles"
    if lhs.startswith("dcm_"):
        return "[B S_k] = [B P][S_k P]^T, [S_k P] = [S_k S_k0](theta_k)[S_k0 P] (spec DCMs)"
    if re.fullmatch(r"t\d+", lhs):
        return "common subexpressions of MM and f (sympy.cse)"
    if re.fullmatch(r"M_\d+_\d+|f_\d+", lhs):
        return "MM (lower triangle) and f of Kane's equations F_r + F*_r = 0 (Eqs. 3-5)"
    return "axis, offsets and inertia of every body in B components (the instant model's parameters)"


def _grouped(assignments):
    """[(stage comment, [(lhs, rhs), ...]), ...] in order."""
    groups = []
    for lhs, rhs in assignments:
        stage = _stage(lhs)
        if not groups or groups[-1][0] != stage:
            groups.append((stage, []))
        groups[-1][1].append((lhs, rhs))
    return groups


def _used_inputs(code, assignments):
    used = set()
    for _, rhs in assignments:
        used.update(IDENT.findall(rhs))
    return [(name, field, index) for name, field, index in code.inputs if name in used]


def _read(field, index, model) -> str:
    if field in ARGUMENTS:
        return f"{field}[{index}]"
    if model is None:
        return f"m->{field}" if field == "hub_mass" else f"m->{field}[{index}]"
    bodies = [b for ch in model.chains for b in ch.bodies]
    hub = model.hub
    if field == "hub_mass":
        value = hub.mass
    elif field == "hub_I_Bc_B":
        value = hub.I_Bc_B.ravel()[index]
    elif field == "hub_r_BcB_B":
        value = hub.r_BcB_B[index]
    elif field == "mass":
        value = bodies[index].mass
    else:
        width = 9 if field in ("I_Sc_S", "dcm_S0P") else 3
        value = getattr(bodies[index // width], field).ravel()[index % width]
    return specializations.c_number(value)


def kernel(code, name: str, model=None, description: str = "") -> SympyKernel:
    o = 6 + code.n
    context = dict(
        n=code.n,
        o=o,
        baked=model is not None,
        inputs=[(nm, _read(field, index, model)) for nm, field, index in _used_inputs(code, code.assignments)],
        groups=_grouped(code.assignments),
        lower=[(i, j, code.mass_matrix[i][j]) for i in range(o) for j in range(i + 1)],
        forcing=list(enumerate(code.forcing)),
    )
    return SympyKernel(name, code.n, description, context)


def sympy_kernels() -> list[SympyKernel]:
    out = []
    for n in SYMPY_SIZES:
        out.append(kernel(symbolic_kernel.generate(n), f"sympy_n{n}", None,
                          f"SymPy Kane model, one chain of {n} bodies, parameters from the kc_model"))
    for n in PANEL_SIZES:
        out.append(kernel(symbolic_kernel.generate(n), f"sympy_panel_n{n}", specializations.panel_model(n),
                          f"SymPy Kane model with the benchmark's numbers: paper's hub (Table 3) and {n} "
                          f"flexible-panel subpanel(s) (Table 7)"))
    return out
