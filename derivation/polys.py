"""Exact polynomials for the symbolic identities of ``check.py``.

SymPy expressions from the Kane model are converted, once and with sharing
(memoized over the expression DAG), into sparse polynomials over QQ
(``sympy.polys.rings``).  Both sides of an identity then live in the same
ring, where "the difference simplifies to zero" is decided exactly and fast:
a polynomial is zero iff it has no terms.  No ``simplify`` guesswork.

In the general-angle model the DCMs bring cos(theta_k), sin(theta_k) and the
axis components s_k; the identities hold on the variety
cos^2 + sin^2 = 1, |s_k| = 1, so differences are reduced modulo those
relations.  Their leading terms (cos_k^2 and s_kz^2 in a lex order that puts
those generators first) are coprime, so the relations form a Groebner basis
and the remainder is zero exactly when the difference vanishes on the variety.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.polys.domains import QQ
from sympy.polys.orderings import lex
from sympy.polys.rings import ring


def _leaves(expr, out: set):
    stack = [expr]
    seen = set()
    while stack:
        e = stack.pop()
        if e in seen:
            continue
        seen.add(e)
        if isinstance(e, (sp.Symbol, AppliedUndef, sp.Derivative, sp.cos, sp.sin)):
            out.add(e)
        elif e.is_Number:
            continue
        else:
            stack.extend(e.args)


def _name(atom) -> str:
    if isinstance(atom, sp.Derivative):
        return f"{_name(atom.expr)}_dot"
    if isinstance(atom, AppliedUndef):
        return atom.func.__name__
    if isinstance(atom, (sp.cos, sp.sin)):
        return f"{type(atom).__name__}_{_name(atom.args[0])}"
    return str(atom)


class PolyContext:
    """A polynomial ring over every leaf of the given expressions, plus the
    extra leaves; `unit_axes` are 3-tuples of symbols constrained to the unit
    sphere, `angles` the theta(t) whose cos and sin obey cos^2 + sin^2 = 1."""

    def __init__(self, exprs, extra=(), unit_axes=(), angles=(), domain=QQ):
        leaves: set = set(extra)
        for e in exprs:
            _leaves(sp.sympify(e), leaves)
        leads = [sp.cos(a) for a in angles] + [ax[2] for ax in unit_axes]
        seconds = [sp.sin(a) for a in angles] + [c for ax in unit_axes for c in ax[:2]]
        leaves |= set(leads) | set(seconds)
        rest = sorted(leaves - set(leads), key=_name)
        self.atoms = leads + rest
        names = [_name(a) for a in self.atoms]
        if len(set(names)) != len(names):
            raise ValueError("two leaves share a name")
        self.R, *gens = ring(",".join(names), domain, lex)
        self.gen = dict(zip(self.atoms, gens))
        # lead**2 = rest: cos^2 = 1 - sin^2, s_z^2 = 1 - s_x^2 - s_y^2
        self.rules = ([(self.atoms.index(sp.cos(a)), 1 - self.gen[sp.sin(a)] ** 2) for a in angles]
                      + [(self.atoms.index(z), 1 - self.gen[x] ** 2 - self.gen[y] ** 2)
                         for x, y, z in unit_axes])
        self._memo: dict = {}

    def __call__(self, expr):
        """Polynomial of a SymPy expression (memoized: shared subtrees are converted once)."""
        expr = sp.sympify(expr)
        memo = self._memo
        if expr in memo:
            return memo[expr]
        stack = [(expr, False)]
        while stack:
            e, ready = stack.pop()
            if e in memo:
                continue
            g = self.gen.get(e)
            if g is not None:
                memo[e] = g
                continue
            if e.is_Number:
                # an inexact domain (RR) takes Floats, QQ exact numbers only
                exact = e.is_Rational or not self.R.domain.is_Exact
                memo[e] = self.R(self.R.domain.convert(e)) if exact else self._fail(e)
                continue
            if not ready:
                stack.append((e, True))
                stack.extend((a, False) for a in e.args if a not in memo)
                continue
            if e.is_Add:
                acc = self.R.zero
                for a in e.args:
                    acc += memo[a]
                memo[e] = acc
            elif e.is_Mul:
                acc = self.R.one
                for a in e.args:
                    acc *= memo[a]
                memo[e] = acc
            elif e.is_Pow and e.exp.is_Integer and e.exp >= 0:
                memo[e] = memo[e.base] ** int(e.exp)
            else:
                self._fail(e)
        return memo[expr]

    def expr(self, p) -> sp.Expr:
        """The polynomial as a SymPy expression in the original leaves (a sum of monomials)."""
        return p.as_expr(*self.atoms)

    def _fail(self, e):
        raise ValueError(f"not a polynomial in the ring's leaves: {e}")

    def array(self, M) -> np.ndarray:
        """Object array of polynomials from a SymPy Matrix (or list)."""
        M = sp.Matrix(M)
        out = np.empty(M.shape, dtype=object)
        for idx in np.ndindex(*M.shape):
            out[idx] = self(M[idx])
        return out[:, 0] if M.shape[1] == 1 else out

    def reduce(self, p):
        """Normal form modulo the unit-circle and unit-sphere relations: every
        lead^e becomes lead^(e mod 2) rest^(e div 2).  The rests are free of
        leads, so one pass gives the remainder of division by the Groebner
        basis {lead^2 - rest} (the leads' squares are coprime leading terms)."""
        if not self.rules or not p:
            return p
        leads = [i for i, _ in self.rules]
        groups: dict = {}
        for monom, coeff in p.items():
            key = tuple(monom[i] // 2 for i in leads)
            if not any(key):
                key = ()
            m = list(monom)
            for i in leads:
                m[i] %= 2
            g = groups.setdefault(key, {})
            t = tuple(m)
            g[t] = g.get(t, 0) + coeff
        out = self.R.zero
        for key, terms in groups.items():
            q = self.R(dict((m, c) for m, c in terms.items() if c))
            for (_, rest), k in zip(self.rules, key):
                if k:
                    q = q * rest ** k
            out += q
        return out


def nonzero_terms(ctx: PolyContext, diffs) -> int:
    """Total number of terms left in the reduced differences (0: identity
    holds).  A difference that is already the zero polynomial holds without
    the relations and skips the (slow) reduction."""
    return sum(len(ctx.reduce(d)) if d else 0 for d in np.ravel(diffs))
