"""The derivation check's machinery: exact polynomial identities, the rows
of `make check-derivation` (small N here; the full table runs in
`make check-derivation`), and that a wrong form is caught."""

import numpy as np
import sympy as sp

from kanechain.derivation import check, kane
from kanechain.derivation import paper_forms as pf
from kanechain.derivation.polys import PolyContext, nonzero_terms


def test_reduction_modulo_unit_circle_and_sphere():
    th = sp.Function("th")(sp.Symbol("t"))
    x, y, z, a = sp.symbols("x y z a")
    c, s = sp.cos(th), sp.sin(th)
    ctx = PolyContext([a], unit_axes=[(x, y, z)], angles=[th])
    on_variety = ((c**2 + s**2 - 1) * (a * x + z**3) + (x**2 + y**2 + z**2 - 1) * (c * a - 2)).expand()
    assert not ctx.reduce(ctx(on_variety))
    assert ctx.reduce(ctx(c**3)) == ctx(c - c * s**2)
    assert ctx.reduce(ctx(z**3 * a)) == ctx((z - z * x**2 - z * y**2) * a)
    assert ctx.reduce(ctx(c**2 + s**2 + a)) == ctx(1 + a)
    # a polynomial off the variety stays nonzero
    assert nonzero_terms(ctx, np.array([ctx(c * s - z)], dtype=object)) > 0


def test_conversion_is_exact():
    a, b = sp.symbols("a b")
    shared = (a + 2 * b) ** 2
    expr = shared * (shared - sp.Rational(1, 3) * a) + shared
    ctx = PolyContext([expr])
    assert ctx(expr) == ctx(sp.expand(expr))


def test_symbolic_rows_n1_n2_pass():
    for n in (1, 2):
        rows = check.symbolic_rows(n)
        assert len(rows) == 11
        assert all(r.passed and r.residual == 0 for r in rows), [(r.equation, r.residual) for r in rows]


def test_symbolic_check_detects_a_wrong_form():
    """The printed Table 2 sign, compared exactly, leaves terms."""
    km = kane.build((2,), "instant")
    ctx = check._context(km, False)
    S = check._symbolic_sides(km, ctx)
    V_printed, _ = pf.table2_body(S.chain, 1, sign=+1)
    V_right, _ = pf.table2_body(S.chain, 1)
    assert nonzero_terms(ctx, S.V[2] - V_printed) > 0
    assert nonzero_terms(ctx, S.V[2] - V_right) == 0


def test_poisson_row_general_angle():
    km = kane.build((1,), "general", dcm=check.exact_dcms(1))
    ctx = check._context(km, True)
    row = check._poisson_row(km, ctx, 1)
    assert row.passed and row.residual == 0


def test_exact_dcms_are_proper_rotations():
    for C in check.exact_dcms(3):
        C = sp.Matrix(C)
        assert C * C.T == sp.eye(3) and C.det() == 1 and C != sp.eye(3)


def test_numeric_rows_and_refutations():
    rows = check.numeric_rows(2, points=3)
    assert all(r.passed for r in rows), [(r.equation, r.residual) for r in rows]
    assert max(r.residual for r in rows) < 1e-12
    refute = check.refute_rows(n=3, points=2)
    assert all(r.passed and r.residual > 1e-3 for r in refute)


def test_main_prints_a_row_per_check_and_total_time(capsys, monkeypatch):
    monkeypatch.setattr(check, "run", lambda **kw: [check.Row("Eq. 48 M_theta", 1, "numeric", 1e-16, 0.1, True)])
    assert check.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert "total wall time" in out
    monkeypatch.setattr(check, "run", lambda **kw: [check.Row("Eq. 48 M_theta", 1, "numeric", 1.0, 0.1, False)])
    assert check.main(["--quick"]) == 1
