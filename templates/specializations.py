"""Models baked into specialized kernels at generation time.

A specialized kernel is a small C file (templates/kc_special.c.jinja) that
defines one model's numbers as C constants and its sizes as compile-time loop
bounds, then includes the general kernel's body
(generated/kanechain_kernel_body.h), so the compiler can fold the zeros and
ones of coordinate axes and aligned frames.  The model is the benchmark's:
the paper's hub (Table 3) carrying one chain of N flexible-panel subpanels
(Table 7), hinge axes alternating bending (x) and torsion (y), the first
hinge on the hub's face at [0, 1.5, 2.85] m (tests/support/kernel_chain.py
builds the same model; a test checks they agree).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..derivation.model import Body, Chain, Hub, Model

# Only where the benchmark shows they pay: `make bench` times each of these against the general
# kernel on the same chain (benchmarks/results.md, the kanechain-c-special-* columns).  Beyond a
# few bodies the loop work dominates and folding the model's constants no longer helps.
SPECIALIZED = {"recursive": (1, 2, 4), "dense": (1, 2)}
SPECIAL_SIZES = tuple(sorted({n for sizes in SPECIALIZED.values() for n in sizes}))

HUB_MASS = 1000.0                                               # Table 3
HUB_INERTIA = ((3750.0, 0.0, 0.0), (0.0, 3750.0, 0.0), (0.0, 0.0, 1500.0))
SUBPANEL_MASS = 20.0                                            # Table 7
SUBPANEL_INERTIA = ((21.75, 0.0, 0.0), (0.0, 15.15, 0.0), (0.0, 0.0, 36.6))
SUBPANEL_COM = (0.0, 1.8, 0.0)
HINGE_SPACING = (0.0, 3.6, 0.0)
FIRST_HINGE = (0.0, 1.5, 2.85)
BENDING = (1.0, 0.0, 0.0)
TORSION = (0.0, 1.0, 0.0)


def panel_model(n: int):
    bodies = [Body(mass=SUBPANEL_MASS, I_Sc_S=SUBPANEL_INERTIA, r_ScS_S=SUBPANEL_COM,
                       r_SP_P=FIRST_HINGE if i == 0 else HINGE_SPACING,
                       s_hat_S=BENDING if i % 2 == 0 else TORSION, where=f"panel.body[{i + 1}]")
              for i in range(n)]
    return Model(Hub(HUB_MASS, HUB_INERTIA), [Chain("panel", bodies)])


@dataclass(frozen=True)
class Special:
    name: str        # the entry points' prefix without "kc_" and the trailing "_"
    solver: str
    model: object
    description: str


def specials() -> list[Special]:
    return [Special(f"panel_n{n}_{solver}", solver, panel_model(n),
                    f"paper's hub (Table 3) and {n} flexible-panel subpanel(s) (Table 7), {solver} solver")
            for solver, sizes in SPECIALIZED.items() for n in sizes]


def c_number(x: float) -> str:
    """Shortest round-trip decimal (repr), so the constant is the double exactly."""
    return repr(float(x))


def c_numbers(values) -> str:
    return ", ".join(c_number(v) for v in values)


def model_constants(sp: Special) -> dict:
    """The template context of one specialized model: numbers as C literals."""
    m = sp.model
    bodies = [b for ch in m.chains for b in ch.bodies]

    def flat(attr):
        return c_numbers(x for b in bodies for x in getattr(b, attr).ravel())

    return dict(
        name=sp.name,
        description=sp.description,
        solver="KC_SOLVER_DENSE" if sp.solver == "dense" else "KC_SOLVER_RECURSIVE",
        n_chains=len(m.chains),
        n_total=m.n_total,
        max_chain=max(ch.n for ch in m.chains),
        offsets=", ".join(str(k) for k in m.offsets),
        hub_mass=c_number(m.hub.mass),
        hub_I=c_numbers(m.hub.I_Bc_B.ravel()),
        hub_r=c_numbers(m.hub.r_BcB_B),
        mass=c_numbers(b.mass for b in bodies),
        I_Sc_S=flat("I_Sc_S"),
        r_ScS_S=flat("r_ScS_S"),
        r_SP_P=flat("r_SP_P"),
        s_hat_S=flat("s_hat_S"),
        dcm_S0P=flat("dcm_S0P"),
        any_locked=any(b.hinge.locked for b in bodies),
        locked=", ".join("1" if b.hinge.locked else "0" for b in bodies),
    )
