"""The generator behind ``make derive``: renders templates/*.jinja into generated/.

    python -m kanechain.templates.render OUTDIR

Everything that varies between emitted files (names, layouts, signatures,
baked-in numbers) is prepared here and in the small modules next to it; the
templates hold the structure.  Output is deterministic: rerunning gives
byte-identical files.
"""

from __future__ import annotations

import sys
from pathlib import Path

import jinja2

from . import api, layout, specializations, sympy_kernels

GENERATOR_VERSION = "kanechain-codegen 1"
TEMPLATE_DIR = Path(__file__).resolve().parent
CAPSULE_NAME = "kanechain.kc_api"
HEADER = "kanechain_kernel.h"
SPECIAL_HEADER = "kanechain_special.h"
SYMPY_HEADER = "kanechain_sympy.h"
BODY = "kanechain_kernel_body.h"
JACOBIAN_BODY = "kanechain_jacobian_body.h"


def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def generic_kernel_data() -> dict:
    """Context of the general kernel: any number of chains of any length, read from kc_model."""
    return dict(
        version=GENERATOR_VERSION,
        prefix="kc_",
        header=HEADER,
        capsule_name=CAPSULE_NAME,
        functions=api.FUNCTIONS,
        jacobian_functions=api.JACOBIAN_FUNCTIONS,
        api_table=api.API_TABLE,
        hub_slots=layout.offsets(layout.HUB_SLOTS),
        hub_doubles=layout.block_size(layout.HUB_SLOTS),
        body_slots=layout.offsets(layout.BODY_SLOTS),
        body_doubles=layout.block_size(layout.BODY_SLOTS),
        lanes=layout.JACOBIAN_LANES,
        solve_blocks=layout.JACOBIAN_SOLVE_BLOCKS,
        jbody_slots=layout.offsets(layout.JBODY_SLOTS),
        jbody_doubles=layout.block_size(layout.JBODY_SLOTS),
        spec=None,
    )


def special_kernel_data(sp: specializations.Special) -> dict:
    """Context of a kernel specialized for one model: the same body, constants in place of kc_model."""
    data = generic_kernel_data()
    data.update(prefix=f"kc_{sp.name}_", header=SPECIAL_HEADER, spec=specializations.model_constants(sp))
    return data


def outputs() -> dict[str, str]:
    """File name in generated/ -> text."""
    env = environment()
    data = generic_kernel_data()
    files = {
        HEADER: env.get_template("kanechain_kernel.h.jinja").render(data),
        BODY: env.get_template("kanechain_kernel_body.h.jinja").render(data),
        JACOBIAN_BODY: env.get_template("kanechain_jacobian_body.h.jinja").render(data, functions=api.JACOBIAN_FUNCTIONS),
        "kanechain_kernel.c": env.get_template("kanechain_kernel.c.jinja").render(data),
        "_kernels.pyx": env.get_template("_kernels.pyx.jinja").render(data),
    }
    specials = specializations.specials()
    files[SPECIAL_HEADER] = env.get_template("kanechain_special.h.jinja").render(data, specials=specials)
    special_c = env.get_template("kc_special.c.jinja")
    for sp in specials:
        files[f"kc_{sp.name}.c"] = special_c.render(special_kernel_data(sp))
    sympy = sympy_kernels.sympy_kernels()
    if sympy:
        by_name = {f.name: f for f in api.FUNCTIONS}
        files[SYMPY_HEADER] = env.get_template("kanechain_sympy.h.jinja").render(
            data, kernels=sympy, workspace_fn=by_name["workspace_doubles"], accelerations_fn=by_name["accelerations"])
        sympy_c = env.get_template("kc_sympy.c.jinja")
        for sk in sympy:
            files[f"kc_{sk.name}.c"] = sympy_c.render(data, prefix=f"kc_{sk.name}_", header=SYMPY_HEADER, sk=sk,
                                                      c=sk.context)
    return files


def write(outdir: Path) -> list[Path]:
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in sorted(outputs().items()):
        path = outdir / name
        # rewrite only what changed, so a rerun leaves timestamps (and rebuilds) alone
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        written.append(path)
    return written


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -m kanechain.templates.render OUTDIR", file=sys.stderr)
        return 2
    for path in write(Path(argv[1])):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
