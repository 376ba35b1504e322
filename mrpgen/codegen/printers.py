"""Expression printers, one per target language, tuned for straight-line numeric code."""

from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter


def _small_power(printer, expr: sp.Pow, mul: str, inv: str, sqrt: str) -> str | None:
    base, e = expr.base, expr.exp
    if e.is_Integer and 2 <= int(e) <= 4:
        b = printer.parenthesize(base, 100)
        return mul.join([b] * int(e))
    if e.is_Integer and -4 <= int(e) <= -1:
        b = printer.parenthesize(base, 100)
        return f"{inv}/({mul.join([b] * -int(e))})"
    if e == sp.Rational(1, 2):
        return f"{sqrt}({printer._print(base)})"
    if e == -sp.Rational(1, 2):
        return f"{inv}/{sqrt}({printer._print(base)})"
    return None


class _Numeric:
    """Shared by both printers: integer powers as products, exact double literals."""

    sqrt_name = "sqrt"

    def _print_Pow(self, expr):
        out = _small_power(self, expr, "*", "1.0", self.sqrt_name)
        return out if out is not None else super()._print_Pow(expr)

    def _print_Rational(self, expr):
        return f"({float(expr.p)!r}/{float(expr.q)!r})"

    def _print_Integer(self, expr):
        return f"{float(expr.p)!r}" if abs(expr.p) < 2**53 else super()._print_Integer(expr)

    def _print_Float(self, expr):
        return repr(float(expr))


class CPrinter(_Numeric, C99CodePrinter):
    """C99 for straight-line numeric code (no M_PI / M_SQRT2 macros: they are POSIX, not C99)."""

    def __init__(self, settings=None):
        super().__init__(settings)
        self.math_macros = {}

    def _print_Pi(self, expr):
        return repr(float(expr))


class PyPrinter(_Numeric, PythonCodePrinter):
    """Scalar Python with the math module."""

    sqrt_name = "math.sqrt"

    def __init__(self):
        super().__init__({"fully_qualified_modules": True, "standard": "python3"})
