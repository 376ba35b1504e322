"""mrpgen.expr: the safe expression language of robot files.

parse -> evaluate and parse -> to_sympy must agree with each other and with Python's own
arithmetic (used here as the reference on trusted text); everything outside the whitelist must be
rejected with an ExprError whose message is one line.
"""

from __future__ import annotations

import math

import pytest
import sympy as sp

from mrpgen import expr as ex

ENV = {"k": 0.15, "LH": 0.5, "LV": 0.45, "L1": -0.01}
NAMES = frozenset(ENV)
SYMBOLS = {name: sp.Symbol(name, real=True) for name in ENV}
MATH = {name: getattr(math, name) for name in ex.FUNCTIONS} | {"pi": math.pi}

GOOD = [
    "1",
    "-k",
    "+k",
    "k/2",
    "sqrt(3)/2*k",
    "LH - 2*k + L1",
    "k**2 + LV**2",
    "-k**2",
    "2**-1",
    "2**3**2",
    "(LH + LV) / (k - 1)",
    "sin(pi/6) + cos(k)",
    "atan(LV/LH) - asin(k) + acos(k)",
    "exp(log(LH)) * tan(k)",
    "1e-3 * LH",
    "  k  ",
    "sqrt(LH**2 + LV**2) - (k + L1)",
]


def _reference(text: str) -> float:
    """Python's value of a trusted test expression."""
    return float(eval(text.strip(), {"__builtins__": {}}, {**MATH, **ENV}))


@pytest.mark.parametrize("text", GOOD)
def test_parse_evaluate_sympy_agree(text: str) -> None:
    tree = ex.parse(text, NAMES)
    value = ex.evaluate(tree, ENV)
    assert value == pytest.approx(_reference(text), rel=1e-14, abs=1e-15)
    symbolic = ex.to_sympy(tree, SYMBOLS)
    assert {str(s) for s in sp.sympify(symbolic).free_symbols} == ex.names_in(tree)
    numeric = float(sp.sympify(symbolic).subs({SYMBOLS[n]: v for n, v in ENV.items()}).evalf(30))
    assert numeric == pytest.approx(value, rel=1e-14, abs=1e-15)


@pytest.mark.parametrize(("value", "expected"), [(3, 3.0), (0.15, 0.15), (-2.5, -2.5), (0, 0.0)])
def test_yaml_numbers(value, expected) -> None:
    tree = ex.parse(value, NAMES)
    assert tree == ex.Num(expected)
    assert ex.evaluate(tree, {}) == expected


def test_tree_shape() -> None:
    assert ex.parse("-k**2", NAMES) == ex.Neg(ex.BinOp("**", ex.Name("k"), ex.Num(2.0)))
    assert ex.parse("sqrt(k)", NAMES) == ex.Call("sqrt", ex.Name("k"))
    assert ex.parse("+k", NAMES) == ex.Name("k")
    assert ex.parse("pi", NAMES) == ex.Num(math.pi)


def test_names_in() -> None:
    assert ex.names_in(ex.parse("sqrt(LH**2 + LV**2) - k", NAMES)) == {"LH", "LV", "k"}
    assert ex.names_in(ex.parse("sqrt(3)/2", NAMES)) == set()


def test_to_sympy_is_exact_for_short_numbers() -> None:
    k = SYMBOLS["k"]
    assert ex.to_sympy(ex.parse("0.15", NAMES), SYMBOLS) == sp.Rational(3, 20)
    assert ex.to_sympy(ex.parse("sqrt(3)/2*k", NAMES), SYMBOLS) == sp.sqrt(3) * k / 2
    assert ex.to_sympy(ex.parse(2, NAMES), SYMBOLS) == sp.Integer(2)
    long = ex.to_sympy(ex.parse("0.123456789012", NAMES), SYMBOLS)
    assert float(long) == 0.123456789012


def test_evaluate_math_errors_are_python_errors() -> None:
    # The loader turns these into RobotFileError at the nominal values; here they surface raw.
    with pytest.raises(ZeroDivisionError):
        ex.evaluate(ex.parse("k/(LH - 0.5)", NAMES), ENV)
    with pytest.raises(ValueError):
        ex.evaluate(ex.parse("sqrt(L1)", NAMES), ENV)
    with pytest.raises(ValueError):  # real power only: never a complex number
        ex.evaluate(ex.parse("L1**0.5", NAMES), ENV)
    assert ex.evaluate(ex.parse("L1**3", NAMES), ENV) == pytest.approx(-1e-6)


REJECTED = [
    # names that are not given
    ("kk + 1", "undefined parameter 'kk'"),
    ("theta1", "undefined parameter 'theta1'"),
    ("sqrt", "undefined parameter 'sqrt'"),
    ("__builtins__", "undefined parameter '__builtins__'"),
    # calls of functions that are not whitelisted, or with a wrong signature
    ("abs(k)", "not allowed in an expression: 'abs(k)'"),
    ("atan2(k, LH)", "not allowed"),
    ("eval('1')", "not allowed"),
    ("__import__('os').system('true')", "not allowed"),
    ("getattr(k, 'real')", "not allowed"),
    ("sqrt(k, LH)", "not allowed"),
    ("sqrt()", "not allowed"),
    ("sqrt(*[k])", "not allowed"),
    ("k(2)", "not allowed"),
    # keyword arguments
    ("sqrt(x=k)", "not allowed"),
    ("sqrt(k, base=2)", "not allowed"),
    ("log(**{'x': k})", "not allowed"),
    # attribute access
    ("k.real", "not allowed in an expression: 'k.real'"),
    ("(1).__class__", "not allowed"),
    ("math.pi", "not allowed"),
    ("sqrt(k).conjugate()", "not allowed"),
    # subscripts
    ("k[0]", "not allowed in an expression: 'k[0]'"),
    ("(1, 2)[0]", "not allowed"),
    # lambda and comprehensions
    ("lambda: k", "not allowed"),
    ("(lambda: k)()", "not allowed"),
    ("[k for i in (1, 2)]", "not allowed"),
    ("(k for i in (1, 2))", "not allowed"),
    ("{i: k for i in (1,)}", "not allowed"),
    # strings
    ("'k'", "not allowed in an expression: \"'k'\""),
    ("'a' * 3", "not allowed"),
    ("f'{k}'", "not allowed"),
    ("b'1'", "not allowed"),
    # booleans and None as expression text
    ("True", "not allowed"),
    ("k * False", "not allowed"),
    ("None", "not allowed"),
    # other syntax outside the whitelist
    ("k if LH else LV", "not allowed"),
    ("k < LH", "not allowed"),
    ("k and LH", "not allowed"),
    ("not k", "not allowed"),
    ("~1", "not allowed"),
    ("k // 2", "not allowed"),
    ("k % 2", "not allowed"),
    ("k ^ 2", "not allowed"),
    ("k @ k", "not allowed"),
    ("(y := 1)", "not allowed"),
    ("[k, 1]", "not allowed"),
    ("{k}", "not allowed"),
    ("...", "not allowed"),
    ("1j", "not allowed"),
    ("1e999", "is not finite"),
    ("1" + "0" * 400, "is too large"),
    # bounded work and magnitudes: exact constant arithmetic never explodes
    ("k + 0.5**(10**10)", "exceeds 64 in magnitude"),
    ("(1/2)**(2**31)", "exceeds 64 in magnitude"),
    ("k + 0.5**(10**5)", "exceeds 64 in magnitude"),
    ("k**LH", "must be a constant number"),
    ("2**(k*0)", "must be a constant number"),
    ("(1e15*1e15)**4 + k", "exceeds 1e+100"),
    ("1e-15**8 * k", "underflow"),
    ("exp(exp(10))", "cannot evaluate"),
    ("1e16", "outside the admissible range"),
    ("1e-16 + k", "outside the admissible range"),
    ("(10**15)**7", "exceeds 1e+100"),
    # lookalikes and comments that Python would silently accept
    ("k # c", "'#' is not allowed"),
    ("\uff4b", "non-ASCII character U+FF4B"),
    ("k + \u0661", "non-ASCII character U+0661"),
    ("\u212a", "non-ASCII character U+212A"),
    # not an expression at all
    ("", "cannot parse expression"),
    ("k +", "cannot parse expression"),
    ("k = 1", "cannot parse expression"),
    ("import os", "cannot parse expression"),
    ("k\n+ 1", "cannot parse expression"),
    ("k\x00", "cannot parse expression"),
    ("(" * 210 + "k" + ")" * 210, "cannot parse expression"),  # Python's nesting limit
    # very long text
    ("k+" * 250 + "k", "longer than 500 characters"),
]


@pytest.mark.parametrize(("text", "fragment"), REJECTED, ids=[t[:40] for t, _ in REJECTED])
def test_rejected_text(text: str, fragment: str) -> None:
    with pytest.raises(ex.ExprError) as info:
        ex.parse(text, NAMES)
    message = str(info.value)
    assert fragment in message, message
    assert "\n" not in message and "\x00" not in message, message


@pytest.mark.parametrize(
    ("value", "fragment"),
    [
        (True, "got boolean True"),
        (False, "got boolean False"),
        (None, "got NoneType"),
        ([1, 2], "got list"),
        ({"a": 1}, "got dict"),
        (float("inf"), "is not finite"),
        (float("nan"), "is not finite"),
        (10**400, "is too large"),  # an unquoted 400-digit YAML integer
        (-(10**16), "is too large"),
        (1e300, "outside the admissible range"),
    ],
)
def test_rejected_values(value, fragment: str) -> None:
    with pytest.raises(ex.ExprError, match=fragment):
        ex.parse(value, NAMES)


def test_exactly_max_text_is_accepted() -> None:
    text = "k+" * 249 + "k"
    text += " " * (ex.MAX_TEXT - len(text))
    assert len(text) == ex.MAX_TEXT
    assert ex.evaluate(ex.parse(text, NAMES), ENV) == pytest.approx(250 * 0.15)


def test_deep_but_short_text_is_fine() -> None:
    assert ex.evaluate(ex.parse("-" * 498 + "k", NAMES), ENV) == 0.15
    assert ex.evaluate(ex.parse("(" * 150 + "k" + ")" * 150, NAMES), ENV) == 0.15


def test_names_must_be_given() -> None:
    assert ex.parse("k", {"k"}) == ex.Name("k")
    with pytest.raises(ex.ExprError, match="undefined parameter 'k'"):
        ex.parse("k", frozenset())


def test_expr_error_is_a_value_error() -> None:
    assert issubclass(ex.ExprError, ValueError)


def test_nothing_is_executed(tmp_path) -> None:
    marker = tmp_path / "pwned"
    for text in (f"__import__('os').system('touch {marker}')",
                 f"open('{marker}', 'w').close()",
                 f"sqrt(__import__('pathlib').Path('{marker}').touch())"):
        with pytest.raises(ex.ExprError):
            ex.parse(text, NAMES)
    assert not marker.exists()
