"""Straight-line programs: derivation on a sequence of small assignments (OpenSYMORO style).

Big quantities (determinants of leg-Jacobian minors, their gradients) are never built as one
expanded expression tree; they are sequences ``s_i = f_i(inputs, s_0..s_{i-1})`` with small
``f_i``. Gradients come from reverse-mode differentiation of the program, so their cost is a
small multiple of the program's, and intermediate results are shared between outputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp


@dataclass
class Program:
    """An ordered list of assignments ``symbol = expression``."""

    statements: list[tuple[sp.Symbol, sp.Expr]] = field(default_factory=list)
    prefix: str = "s"

    def __post_init__(self) -> None:
        self._index = {sym: i for i, (sym, _) in enumerate(self.statements)}
        #: function applications already assigned (sin(a) -> its symbol): derivatives that
        #: produce them again (d cos(a)/da = -sin(a)) read the statement instead
        self._known: dict[sp.Expr, sp.Symbol] = {}

    def assign(self, expr: sp.Expr, name: str | None = None) -> sp.Expr:
        """Append ``name = expr`` and return the new symbol (atoms are returned as they are)."""
        if expr.is_Atom:
            return expr
        sym = sp.Symbol(name or f"{self.prefix}{len(self.statements)}", real=True)
        if sym in self._index:  # one symbol for two values: the program would be cyclic
            raise ValueError(f"straight-line program: {sym} assigned twice")
        self._index[sym] = len(self.statements)
        self.statements.append((sym, expr))
        if isinstance(expr, sp.Function):
            self._known.setdefault(expr, sym)
        return sym

    def __contains__(self, sym: object) -> bool:
        return sym in self._index

    def gradient(self, output: sp.Expr, wrt: list[sp.Symbol], cache: dict | None = None,
                 name: str = "a") -> list[sp.Expr]:
        """Reverse-mode derivatives d(output)/d(wrt); new adjoint statements are appended.

        ``cache`` memoises partial derivatives of statements (shared across calls).
        """
        cache = {} if cache is None else cache
        adjoint: dict[sp.Symbol, list[sp.Expr]] = {}
        self._seed(output, sp.Integer(1), adjoint, cache)
        for i in range(len(self.statements) - 1, -1, -1):
            sym, expr = self.statements[i]
            terms = adjoint.pop(sym, None)
            if not terms:
                continue
            adj = self.assign(sp.Add(*terms), f"{name}{len(self.statements)}")
            self._seed(expr, adj, adjoint, cache, key=sym)
        out = []
        for w in wrt:
            terms = adjoint.get(w, [])
            out.append(sp.Add(*terms) if terms else sp.Integer(0))
        return out

    def _seed(self, expr, adj, adjoint, cache, key=None) -> None:
        for u in sorted(expr.free_symbols, key=sp.default_sort_key):
            ck = (key if key is not None else expr, u)
            if ck not in cache:
                d = sp.diff(expr, u)
                cache[ck] = d.xreplace(self._known) if self._known else d
            d = cache[ck]
            if d != 0:
                adjoint.setdefault(u, []).append(adj * d if adj != 1 else d)
