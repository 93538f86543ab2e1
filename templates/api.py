"""Entry points of the generated C kernels: names, signatures, contracts.

One table feeds the C header, the C source and the Cython externs, so the
three cannot disagree.  The first six functions (and the ``kc_api`` table of
function pointers) are the contract the runtime codes against; the last three
expose the BSM blocks (as Basilisk does) for tests and callers.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Arg:
    ctype: str          # e.g. "const double"
    name: str
    length: int = 0     # C array parameter length; 0 means a plain pointer or scalar
    pointer: bool = False

    def c(self) -> str:
        if self.length:
            return f"{self.ctype} {self.name}[{self.length}]"
        return f"{self.ctype} {'*' if self.pointer else ''}{self.name}"

    def ptr(self) -> str:
        """The same parameter as Cython spells it (arrays as pointers)."""
        star = "*" if (self.length or self.pointer) else ""
        return f"{self.ctype} {star}{self.name}"

    def abstract(self) -> str:
        """Type only, for the kc_api function-pointer fields."""
        star = " *" if (self.length or self.pointer) else ""
        return f"{self.ctype}{star}"


@dataclass(frozen=True)
class Function:
    name: str           # without the prefix
    ret: str
    args: tuple[Arg, ...]
    doc: str
    in_api_table: bool = False

    def c_args(self) -> str:
        return ", ".join(a.c() for a in self.args)

    def ptr_args(self) -> str:
        return ", ".join(a.ptr() for a in self.args)

    def call_args(self) -> str:
        """The parameters as the arguments of a call passing them on."""
        return ", ".join(a.name for a in self.args)

    def abstract_args(self) -> str:
        return ", ".join(a.abstract() for a in self.args)


MODEL = Arg("const kc_model", "m", pointer=True)
WS = Arg("double", "ws", pointer=True)
WS_IN = Arg("const double", "ws", pointer=True)

FUNCTIONS = (
    Function("workspace_doubles", "size_t", (MODEL,),
             "Length of the workspace the caller allocates once per model.", True),
    Function("kinematics", "void",
             (MODEL, WS, Arg("const double", "omega_BN_B", 3),
              Arg("const double", "theta", pointer=True), Arg("const double", "theta_dot", pointer=True)),
             "Phase 1: positions, velocities and velocity-product accelerations of every body (Eqs. 17-30).",
             True),
    Function("mass_props", "void",
             (MODEL, WS_IN, Arg("double", "m_sc", pointer=True), Arg("double", "c_B", 3),
              Arg("double", "cdot_B", 3)),
             "After phase 1: system mass, CoM r_C/B and its inertial velocity relative to B (Eq. 34).",
             True),
    Function("dynamics", "int",
             (MODEL, WS, Arg("const double", "F_B", 3), Arg("const double", "L_B", 3),
              Arg("const double", "u", pointer=True), Arg("double", "rddot_BN_B", 3),
              Arg("double", "omegadot_BN_B", 3), Arg("double", "theta_ddot", pointer=True)),
             "Phase 2: accelerations (Eqs. 11-15, 48-57); returns 0, or nonzero if a factorization failed.",
             True),
    Function("energy_momentum", "void",
             (MODEL, WS_IN, Arg("double", "T_rot", pointer=True), Arg("double", "H_rot_C_B", 3)),
             "After phase 1: kinetic energy relative to C and angular momentum about C, hub included (Eqs. B1, B2).",
             True),
    Function("body_frames", "void",
             (MODEL, WS_IN, Arg("double", "dcm_BS", pointer=True)),
             "After phase 1: [B S_i] of every body (9 n_total doubles, row-major; Eq. 17's frames), for"
             " loads given in a body's frame.", True),
    Function("accelerations", "int",
             (MODEL, WS, Arg("const double", "omega_BN_B", 3), Arg("const double", "theta", pointer=True),
              Arg("const double", "theta_dot", pointer=True), Arg("const double", "F_B", 3),
              Arg("const double", "L_B", 3), Arg("const double", "u", pointer=True),
              Arg("double", "rddot_BN_B", 3), Arg("double", "omegadot_BN_B", 3),
              Arg("double", "theta_ddot", pointer=True)),
             "Both phases."),
    Function("effector_terms", "void",
             (MODEL, WS, Arg("int", "chain"), Arg("double", "M_theta", pointer=True),
              Arg("double", "ABC_star", pointer=True)),
             "After kc_dynamics: chain's M_theta (n x n, row-major, Eq. 48) and [A* B* C*] (n x 7, Eqs. 49-51),"
             " all DOFs, locked ones included."),
    Function("effector_solution", "void",
             (MODEL, WS_IN, Arg("int", "chain"), Arg("double", "ABC_theta", pointer=True)),
             "After kc_dynamics: chain's [A_theta B_theta C_theta] (n x 7, Eq. 12); locked rows are zero."),
    Function("hub_system", "void",
             (MODEL, WS_IN, Arg("double", "A", 9), Arg("double", "B", 9), Arg("double", "C", 9),
              Arg("double", "D", 9), Arg("double", "v_trans", 3), Arg("double", "v_rot", 3)),
             "After kc_dynamics: the hub's 6x6 system of Eq. 13 (Eqs. 52-57), row-major."),
)

JACOBIAN_FUNCTIONS = (
    Function("jacobian_workspace_doubles", "size_t", (MODEL,),
             "Length of the Jacobian workspace kc_jacobian takes besides the kernel's.", True),
    Function("jacobian", "int",
             (MODEL, WS, Arg("double", "jws", pointer=True), Arg("const double", "omega_BN_B", 3),
              Arg("const double", "theta", pointer=True), Arg("const double", "theta_dot", pointer=True),
              Arg("const double", "F_B", 3), Arg("const double", "L_B", 3), Arg("const double", "u", pointer=True),
              Arg("double", "rddot_BN_B", 3), Arg("double", "omegadot_BN_B", 3),
              Arg("double", "theta_ddot", pointer=True), Arg("double", "J", pointer=True)),
             "Both phases and the exact Jacobian J (6 + n rows: rddot_BN_B, omegadot_BN_B, theta_ddot; row-major)"
             " of the accelerations with respect to the 9 + 3 n columns omega_BN_B, theta, theta_dot, F_B, L_B, u;"
             " locked rows are zero.  Returns as kc_dynamics.", True),
)
"""The exact Jacobian (kanechain_jacobian_body.h), in the general kernel only."""

API_TABLE = tuple(f for f in FUNCTIONS + JACOBIAN_FUNCTIONS if f.in_api_table)
