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
        if not math.isfinite(value):
            raise ExprError(f"number {value!r} is not finite")
        return Num(float(value))
    if not isinstance(value, str):
        raise ExprError(f"expected a number or an expression, got {type(value).__name__}")
    if len(value) > MAX_TEXT:
        raise ExprError(f"expression longer than {MAX_TEXT} characters")
    try:
        tree = ast.parse(value.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExprError(f"cannot parse expression {value!r}: {exc.msg}") from None
    except (ValueError, RecursionError, MemoryError) as exc:  # e.g. NUL bytes, deep nesting
        raise ExprError(f"cannot parse expression {value!r}: {exc}") from None
    return _convert(tree.body, value, frozenset(names))


def _convert(node: ast.AST, text: str, names: frozenset[str]) -> Expr:
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        try:
            number = float(node.value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise ExprError(f"number {ast.unparse(node)[:40]!r} is not finite in {text!r}")
        return Num(number)
    if isinstance(node, ast.Name):
        if node.id in names:
            return Name(node.id)
        if node.id in CONSTANTS:
            return Num(CONSTANTS[node.id])
        raise ExprError(f"undefined parameter {node.id!r} in {text!r}")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        arg = _convert(node.operand, text, names)
        return Neg(arg) if isinstance(node.op, ast.USub) else arg
    if isinstance(node, ast.BinOp) and type(node.op) in BINOPS:
        return BinOp(BINOPS[type(node.op)], _convert(node.left, text, names),
                     _convert(node.right, text, names))
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
            and node.func.id in FUNCTIONS and len(node.args) == 1 and not node.keywords):
        return Call(node.func.id, _convert(node.args[0], text, names))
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
