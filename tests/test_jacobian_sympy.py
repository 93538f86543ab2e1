"""The kernel's exact Jacobian against sympy.physics.mechanics' own
linearization of the Kane model (KanesMethod.to_linearizer, on the general
model: symbolic angles, the spec's DCMs, symbolic [S0 P]) at a random general
model and state, N = 1: to 1e-12.  SymPy takes a minute or two here, so longer
chains are left to `make check-derivation` (its "linearize" rows) and to the
differences of tests/test_kernel_jacobian.py."""

from __future__ import annotations

from kanechain.derivation import check


def test_jacobian_equals_kanes_method_linearization_n1():
    row = check.linearize_row((1,))
    assert row.passed, f"kc_jacobian differs from KanesMethod.linearize by {row.residual:.3g}"
