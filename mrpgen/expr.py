"""Safe arithmetic expressions for robot files.

Text such as ``"sqrt(3)/2*k"`` is parsed with :mod:`ast` and only a whitelist of node types is
accepted (numbers, parameter names, + - * / **, unary minus, a few functions). Nothing is ever
evaluated by Python: the result is a small tree of our own that can be evaluated numerically
(used by the loader and the Pinocchio reference) or converted to sympy (used by the symbolic
model). Those two paths share only this parser.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from .limits import NUMBER

FUNCTIONS: dict[str, Callable[[float], float]] = {
    "sqrt": math.sqrt,
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "asin": math.asin,
    "acos": math.acos,
    "atan": math.atan,
    "exp": math.exp,
    "log": math.log,
}
CONSTANTS = {"pi": math.pi}
BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
MAX_TEXT = 500
#: Bounds that keep the exact (sympy) arithmetic on constants small and every constant printable
#: as a C double: literal numbers are 0 or in [MIN_LITERAL, MAX_LITERAL] in magnitude, every
#: constant subexpression's value is 0 or in [MIN_CONSTANT, MAX_CONSTANT], and a power's
#: exponent is a constant of magnitude at most MAX_EXPONENT.
MAX_LITERAL = 1e15
MIN_LITERAL = 1e-15
MAX_CONSTANT = 1e100
MIN_CONSTANT = 1e-100
MAX_EXPONENT = 64


class ExprError(ValueError):
    """The text is not an admissible arithmetic expression (message says why)."""


@dataclass(frozen=True)
class Num:
    value: float


@dataclass(frozen=True)
class Name:
    name: str


@dataclass(frozen=True)
class Neg:
    arg: Expr


@dataclass(frozen=True)
class BinOp:
    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True)
class Call:
    func: str
    arg: Expr


Expr = Num | Name | Neg | BinOp | Call


def parse(value: object, names: frozenset[str] | set[str]) -> Expr:
    """Parse a YAML scalar (number or string) into an :data:`Expr` over ``names``."""
    if isinstance(value, bool):
        raise ExprError(f"expected a number or an expression, got boolean {value!r}")
    if isinstance(value, (int, float)):
        return Num(_literal(value, repr(value) if isinstance(value, float) else str(value)))
    if not isinstance(value, str):
        raise ExprError(f"expected a number or an expression, got {type(value).__name__}")
    if len(value) > MAX_TEXT:
        raise ExprError(f"expression longer than {MAX_TEXT} characters")
    odd = next((ch for ch in value if ord(ch) > 127), None)
    if odd is not None:  # Python folds fullwidth and other lookalike letters into ASCII names
        raise ExprError(f"non-ASCII character U+{ord(odd):04X} in expression {_short(value)!r} "
                        "(expressions are written in ASCII)")
    if "#" in value:  # Python would silently drop the rest as a comment
        raise ExprError(f"'#' is not allowed in expression {_short(value)!r} (no comments)")
    try:
        tree = ast.parse(value.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExprError(f"cannot parse expression {value!r}: {exc.msg}") from None
    except (ValueError, RecursionError, MemoryError) as exc:  # e.g. NUL bytes, deep nesting
        raise ExprError(f"cannot parse expression {value!r}: {exc}") from None
    for node in ast.walk(tree):  # Python also reads 1_0, 0x10, 0o7, 0b11 as numbers
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            written = ast.get_source_segment(value.strip(), node) or ""
            if not NUMBER.fullmatch(written):
                raise ExprError(f"number {_short(written)!r} in {_short(value)!r}: written in a "
                                "form mrpgen does not read (plain decimal only, e.g. 0.15 or "
                                "1.5e-1)")
    return _convert(tree.body, value, frozenset(names))


def _short(text: str) -> str:
    return text if len(text) <= 60 else text[:57] + "..."


def _literal(value: int | float, text: str) -> float:
    """A literal number as a float, refused when not finite or outside the literal range."""
    if isinstance(value, int) and abs(value) > MAX_LITERAL:
        raise ExprError(f"number {_short(text)} is too large (limit {MAX_LITERAL:g} in "
                        "magnitude)")
    number = float(value)
    if not math.isfinite(number):
        raise ExprError(f"number {_short(text)!r} is not finite")
    if number != 0 and not MIN_LITERAL <= abs(number) <= MAX_LITERAL:
        raise ExprError(f"number {_short(text)} is outside the admissible range (0 or "
                        f"{MIN_LITERAL:g} to {MAX_LITERAL:g} in magnitude)")
    return number


def _constant(expr: Expr, text: str) -> Expr:
    """Check the value of a constant subexpression: finite, no underflow, bounded."""
    if names_in(expr):
        return expr
    try:
        value = evaluate(expr, {})
    except (ArithmeticError, ValueError) as exc:
        raise ExprError(f"cannot evaluate {_short(text)!r}: {exc}") from None
    if not math.isfinite(value) or abs(value) > MAX_CONSTANT:
        raise ExprError(f"a constant in {_short(text)!r} exceeds {MAX_CONSTANT:g} in magnitude")
    if value != 0 and abs(value) < MIN_CONSTANT or value == 0 and _underflows(expr):
        raise ExprError(f"a constant in {_short(text)!r} is below {MIN_CONSTANT:g} in "
                        "magnitude (underflow)")
    return expr


def _underflows(expr: Expr) -> bool:
    """A product, quotient or power of nonzero constants that evaluated to zero."""
    if not isinstance(expr, BinOp) or expr.op not in "*/**":
        return False
    return evaluate(expr.left, {}) != 0 and (expr.op == "**" or evaluate(expr.right, {}) != 0)


def _convert(node: ast.AST, text: str, names: frozenset[str]) -> Expr:
    """Our tree of an AST node from the whitelist; every constant subexpression checked."""
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        if isinstance(node.value, int) and abs(node.value) > MAX_LITERAL:
            raise ExprError(f"number {_short(ast.unparse(node))} is too large (limit "
                            f"{MAX_LITERAL:g} in magnitude) in {_short(text)!r}")
        return Num(_literal(node.value, ast.unparse(node)))
    if isinstance(node, ast.Name):
        if node.id in names:
            return Name(node.id)
        if node.id in CONSTANTS:
            return Num(CONSTANTS[node.id])
        raise ExprError(f"undefined parameter {node.id!r} in {text!r}")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        arg = _convert(node.operand, text, names)
        return Neg(arg) if isinstance(node.op, ast.USub) else arg  # -c is checked as c
    if isinstance(node, ast.BinOp) and type(node.op) in BINOPS:
        op = BINOPS[type(node.op)]
        left, right = _convert(node.left, text, names), _convert(node.right, text, names)
        if op == "**":
            if names_in(right):
                raise ExprError(f"the exponent {ast.unparse(node.right)!r} in {_short(text)!r} "
                                "must be a constant number")
            if abs(evaluate(right, {})) > MAX_EXPONENT:
                raise ExprError(f"the exponent {ast.unparse(node.right)[:40]!r} in "
                                f"{_short(text)!r} exceeds {MAX_EXPONENT} in magnitude")
        return _constant(BinOp(op, left, right), text)
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
            and node.func.id in FUNCTIONS and len(node.args) == 1 and not node.keywords):
        return _constant(Call(node.func.id, _convert(node.args[0], text, names)), text)
    part = ast.unparse(node)
    where = "" if part == text.strip() else f" in {text!r}"
    raise ExprError(f"not allowed in an expression: {part!r}{where} "
                    f"(allowed: numbers, parameter names, + - * / **, "
                    f"{', '.join(sorted(FUNCTIONS))}, pi)")


def names_in(expr: Expr) -> set[str]:
    """Parameter names an expression refers to."""
    if isinstance(expr, Name):
        return {expr.name}
    if isinstance(expr, Neg):
        return names_in(expr.arg)
    if isinstance(expr, Call):
        return names_in(expr.arg)
    if isinstance(expr, BinOp):
        return names_in(expr.left) | names_in(expr.right)
    return set()


def evaluate(expr: Expr, env: Mapping[str, float]) -> float:
    """Numeric value with parameters taken from ``env`` (pure Python floats)."""
    if isinstance(expr, Num):
        return expr.value
    if isinstance(expr, Name):
        return float(env[expr.name])
    if isinstance(expr, Neg):
        return -evaluate(expr.arg, env)
    if isinstance(expr, Call):
        return FUNCTIONS[expr.func](evaluate(expr.arg, env))
    a, b = evaluate(expr.left, env), evaluate(expr.right, env)
    if expr.op == "+":
        return a + b
    if expr.op == "-":
        return a - b
    if expr.op == "*":
        return a * b
    if expr.op == "/":
        return a / b
    return math.pow(a, b)  # real power: ValueError (not a complex result) for (-8) ** (1/3)


def to_sympy(expr: Expr, symbols: Mapping[str, object]):
    """Convert to a sympy expression, parameters replaced by ``symbols[name]``."""
    import sympy as sp

    if isinstance(expr, Num):
        v = expr.value
        return sp.Integer(int(v)) if v.is_integer() else sp.nsimplify(v, rational=True) \
            if len(repr(v)) <= 8 else sp.Float(v, 17)
    if isinstance(expr, Name):
        return symbols[expr.name]
    if isinstance(expr, Neg):
        return -to_sympy(expr.arg, symbols)
    if isinstance(expr, Call):
        if expr.func == "log":
            return sp.log(to_sympy(expr.arg, symbols))
        return getattr(sp, expr.func)(to_sympy(expr.arg, symbols))
    a, b = to_sympy(expr.left, symbols), to_sympy(expr.right, symbols)
    return {"+": a + b, "-": a - b, "*": a * b, "/": a / b, "**": a**b}[expr.op]
