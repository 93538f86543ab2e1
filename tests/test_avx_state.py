"""Every public call into the compiled extensions returns with the upper AVX
state clean.

If a call leaves the upper halves of the YMM registers dirty, every
legacy-SSE instruction that runs next in the process (the Python interpreter,
an SSE build of Pinocchio, any user code) pays an AVX-SSE transition penalty.
XGETBV with ECX = 1 reads XINUSE, the processor's record of which state
components are not in their initial configuration; bit 2 is the upper halves
of YMM0-15.  A small probe library, compiled here for plain x86-64 (no AVX of
its own), reads it:

- in C, right after each exported kernel function (every entry of
  templates/api.py, taken from the installed extension) returns, with the
  state cleared just before the call;
- from Python, right after each public method of ``Kernel`` and of the
  integration loop's ``Simulator``.  A control call that leaves the state
  dirty on purpose proves that such a read sees it.

Skipped only where the CPU has no XGETBV leaf 1 (CPUID.(EAX=0DH, ECX=1):EAX
bit 2), e.g. on non-x86 machines.
"""

from __future__ import annotations

import ctypes
import platform
import subprocess
from pathlib import Path

import numpy as np
import pytest

import kanechain.generated._kernels as kernels
from kanechain.derivation.model import Chain, Model
from kanechain.derivation.samples import random_model
from kanechain.scenario.loader import load
from kanechain.simulation._integrate import Simulator
from kanechain.simulation.integrate import build, initial_state
from kanechain.templates import api

from .support import SCENARIOS
from .support.kernel_chain import chain_model

YMM_UPPER = 1 << 2  # XINUSE bit 2: the upper 128 bits of YMM0-15

PROBE_HEAD = r"""
#include <stdint.h>
#include <cpuid.h>
#include "kanechain_kernel.h"

/* 1 if XGETBV with ECX = 1 exists: OSXSAVE (CPUID.1:ECX bit 27) and CPUID.(0DH, 1):EAX bit 2 */
int has_xgetbv1(void)
{
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d) || !(c & (1u << 27))) return 0;
    if (__get_cpuid_max(0, 0) < 0xd) return 0;
    __cpuid_count(0xd, 1, a, b, c, d);
    return (a >> 2) & 1;
}

static uint64_t xgetbv(unsigned ecx)
{
    uint32_t lo, hi;
    __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(ecx));
    return ((uint64_t)hi << 32) | lo;
}

uint64_t xinuse(void) { return xgetbv(1); }

/* AVX enabled by the OS (XCR0 bit 2): then vzeroupper and 256-bit moves are legal */
int has_avx(void) { return (xgetbv(0) >> 2) & 1; }

static void clean(void) { if (has_avx()) __asm__ volatile("vzeroupper"); }

/* the control: return with a nonzero upper YMM0 and no vzeroupper */
void make_dirty(void)
{
    if (has_avx()) __asm__ volatile("vpcmpeqd %%ymm0, %%ymm0, %%ymm0" ::: "xmm0");
}
"""


def probe_source() -> str:
    """The probe: per kernel entry point, a function that calls it through a pointer (the
    installed extension's symbol) and returns XINUSE right after."""
    out = [PROBE_HEAD]
    for f in api.FUNCTIONS:
        args = ", ".join(["void *fn", f.c_args()])
        out.append(f"uint64_t after_{f.name}({args})\n{{\n    clean();\n"
                   f"    (({f.ret} (*)({f.abstract_args()}))fn)({f.call_args()});\n"
                   "    return xinuse();\n}\n")
    return "\n".join(out)


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    if platform.machine().lower() not in ("x86_64", "amd64", "i386", "i686"):
        pytest.skip(f"XGETBV is an x86 instruction; this CPU is {platform.machine()}")
    folder = tmp_path_factory.mktemp("avx_probe")
    src, lib = folder / "probe.c", folder / "probe.so"
    src.write_text(probe_source())
    include = Path(kernels.__file__).resolve().parent
    # -mno-avx: the probe itself must not touch the YMM state it reads
    subprocess.run(["gcc", "-O2", "-mno-avx", "-shared", "-fPIC", "-Wall", "-Werror", "-I", str(include),
                    str(src), "-o", str(lib)], check=True, capture_output=True, text=True)
    p = ctypes.CDLL(str(lib))
    p.has_xgetbv1.restype = ctypes.c_int
    if not p.has_xgetbv1():
        pytest.skip("this CPU has no XGETBV with ECX = 1 (CPUID.(EAX=0DH, ECX=1):EAX bit 2)")
    p.xinuse.restype = ctypes.c_uint64
    p.has_avx.restype = ctypes.c_int
    for f in api.FUNCTIONS:
        fn = getattr(p, f"after_{f.name}")
        fn.restype = ctypes.c_uint64
        fn.argtypes = [ctypes.c_void_p] + [ctypes.c_int if a.ctype == "int" and not (a.pointer or a.length)
                                           else ctypes.c_void_p for a in f.args]
    return p


def models():
    """A general model (random axes, offsets and inertias, two chains, one hinge locked) and the
    benchmark's kind of long chain, so both solvers run their loops and unrolled paths."""
    rng = np.random.default_rng(9)
    general = random_model(rng, chain_lengths=(3, 2))
    chains = [Chain(c.name, [b.with_hinge(locked=(c.name, i) == ("chain0", 1)) for i, b in enumerate(c.bodies)])
              for c in general.chains]
    general = Model(general.hub, chains)
    return {"general": general, "chain64": chain_model(64)}


def state(model, seed=1):
    rng = np.random.default_rng(seed)
    n = model.n_total
    return dict(omega=rng.normal(size=3), theta=rng.uniform(-np.pi, np.pi, n), theta_dot=rng.normal(size=n),
                u=rng.normal(size=n), F_B=rng.normal(size=3), L_B=rng.normal(size=3))


def dirty(x: int) -> bool:
    return bool(x & YMM_UPPER)


@pytest.mark.parametrize("solver", sorted(kernels.SOLVERS))
@pytest.mark.parametrize("name", ["general", "chain64"])
def test_each_exported_kernel_function_returns_clean(probe, name, solver):
    model = models()[name]
    k = kernels.Kernel(model, solver=solver)
    lib = ctypes.CDLL(kernels.__file__)     # the installed extension, already loaded
    st = state(model)
    n = model.n_total
    ws = np.zeros(k.workspace_doubles())
    w, th, thd, u, F, L = (np.ascontiguousarray(st[key], dtype=float)
                           for key in ("omega", "theta", "theta_dot", "u", "F_B", "L_B"))
    out = np.zeros(64 + n * n + 23 * n)      # every output, in disjoint slices
    o = lambda k0: out.ctypes.data + 8 * k0
    p = lambda a: a.ctypes.data
    m = k.model_ptr()
    args = {
        "workspace_doubles": [m],
        "kinematics": [m, p(ws), p(w), p(th), p(thd)],
        "mass_props": [m, p(ws), o(0), o(1), o(4)],
        "dynamics": [m, p(ws), p(F), p(L), p(u), o(0), o(3), o(64)],
        "energy_momentum": [m, p(ws), o(0), o(1)],
        "body_frames": [m, p(ws), o(64 + n * n + 14 * n)],
        "accelerations": [m, p(ws), p(w), p(th), p(thd), p(F), p(L), p(u), o(0), o(3), o(64)],
        "effector_terms": [m, p(ws), 0, o(64), o(64 + n * n)],
        "effector_solution": [m, p(ws), 0, o(64 + n * n + 7 * n)],
        "hub_system": [m, p(ws), o(0), o(9), o(18), o(27), o(36), o(39)],
    }
    assert set(args) == {f.name for f in api.FUNCTIONS}
    found = {}
    # in the order a caller uses them: the blocks read the workspace of the last kc_dynamics
    for f in sorted(api.FUNCTIONS, key=lambda f: list(args).index(f.name)):
        fn = ctypes.cast(getattr(lib, f"kc_{f.name}"), ctypes.c_void_p).value
        found[f"kc_{f.name}"] = getattr(probe, f"after_{f.name}")(fn, *args[f.name])
    assert np.all(np.isfinite(out))
    bad = {fn: hex(x) for fn, x in found.items() if dirty(x)}
    assert not bad, f"upper YMM state left dirty (XINUSE) by {bad}"


def test_a_dirty_return_is_seen_from_python(probe):
    """The control: the Python-level reads below can see a dirty state."""
    if not probe.has_avx():
        pytest.skip("AVX is not enabled: the upper YMM state cannot become dirty")
    probe.make_dirty()
    assert dirty(probe.xinuse())


def test_kernel_methods_return_clean(probe):
    for name, model in models().items():
        for solver in sorted(kernels.SOLVERS):
            k = kernels.Kernel(model, solver=solver)
            st = state(model)
            n = model.n_total
            outs = (np.empty(3), np.empty(3), np.empty(n))
            calls = {
                "accelerations": lambda: k.accelerations(st["omega"], st["theta"], st["theta_dot"], st["u"],
                                                         st["F_B"], st["L_B"], *outs),
                "accelerations (allocating)": lambda: k.accelerations(st["omega"], st["theta"], st["theta_dot"]),
                "bind": lambda: k.bind(st["omega"], st["theta"], st["theta_dot"], st["u"], st["F_B"], st["L_B"],
                                       *outs),
                "evaluate": k.evaluate,
                "energy_momentum": lambda: k.energy_momentum(st["omega"], st["theta"], st["theta_dot"]),
                "blocks": k.blocks,
                "hub_system": k.hub_system,
                "workspace_doubles": k.workspace_doubles,
            }
            for call, fn in calls.items():
                fn()
                x = probe.xinuse()
                assert not dirty(x), f"{name}, {solver}: Kernel.{call}() left XINUSE = {x:#x}"


def test_integration_loop_returns_clean(probe):
    scenario = load(SCENARIOS / "robotic_arm.toml")   # controller, profiles, gravity
    for solver in sorted(kernels.SOLVERS):
        sm = build(scenario, solver=solver)
        assert isinstance(sm, Simulator)
        x0 = initial_state(scenario, sm.mass_props)
        x = probe.xinuse()
        assert not dirty(x), f"{solver}: Simulator.mass_props() left XINUSE = {x:#x}"
        calls = {
            "start": lambda: sm.start(x0),
            "advance": lambda: sm.advance(50),
            "derivative": lambda: sm.derivative(0.0, x0),
            "record": lambda: sm.record(0.0, x0),
            "time_stage": lambda: sm.time_stage(0.0, x0, 3),
            "advance (to the end)": lambda: sm.advance(0),
        }
        for call, fn in calls.items():
            fn()
            x = probe.xinuse()
            assert not dirty(x), f"{solver}: Simulator.{call}() left XINUSE = {x:#x}"
