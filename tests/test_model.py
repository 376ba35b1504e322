"""Symbolic model: program gradients, scheme enumeration, architecture check."""

from __future__ import annotations

from math import comb

import pytest
import sympy as sp
from conftest import ROOT

from mrpgen.description import load
from mrpgen.errors import MrpgenError
from mrpgen.model import derive
from mrpgen.model.schemes import enumerate_schemes, subsets
from mrpgen.model.slp import Program


def test_program_gradient_matches_sympy():
    a, b, c = sp.symbols("a b c", real=True)
    prog = Program()
    s = prog.assign(sp.sin(a) * b)
    t = prog.assign(s * s + c * a)
    out = prog.assign(t * sp.exp(s))
    grad = prog.gradient(out, [a, b, c])
    values = {a: 0.3, b: -1.2, c: 0.7}
    env = {}
    for sym, rhs in prog.statements:
        env[sym] = rhs.xreplace(env)
    expected = [sp.diff(env[out], w) for w in (a, b, c)]
    for g, e in zip(grad, expected, strict=True):
        assert abs(float(g.xreplace(env).xreplace(values)) - float(e.xreplace(values))) < 1e-12


@pytest.mark.parametrize("m,delta", [(4, 3), (7, 6), (5, 3), (8, 6)])
def test_scheme_count(m, delta):
    schemes = enumerate_schemes(m, delta)
    assert len(schemes) == (m - delta + 1) * comb(m, delta - 1)
    assert len(subsets(m, delta)) == comb(m, delta)
    for s in schemes:
        assert len(s.locked) == delta - 1 and len(s.passive) == m - delta
        assert s.driver not in s.locked and s.driver not in s.passive


def test_architectural_singularity_names_the_scheme(tmp_path):
    text = (ROOT / "robots" / "4rpr.yaml").read_text()
    # leg 2 attached at C too: legs 1, 2, 4 meet in one point, their indicator is identically 0
    text = text.replace("base: A2, platform: B,", "base: A2, platform: C,")
    path = tmp_path / "degenerate.yaml"
    path.write_text(text)
    with pytest.raises(MrpgenError, match=r"architectural singularity: .*scheme \d+ \(lock "):
        derive(load(path))


def test_symbolic_sizes_stay_small():
    model = derive(load(ROOT / "robots" / "hexapod7.yaml"))
    # the straight-line program never holds an expanded determinant
    assert max(sp.count_ops(e) for _, e in model.program.statements) < 200
