"""`mrpgen verify` compares the C library as well as the Python module on every quantity,
the scheme rates included (they were checked for the Python module only)."""

from __future__ import annotations

import numpy as np
from conftest import ROOT

from mrpgen.description import load
from mrpgen.package import load_package
from mrpgen.verify import TOLERANCES, compare

ROBOT = load(ROOT / "robots" / "4rpr.yaml")
PKG = load_package(ROOT / "generated" / "fourrpr")


class _Pkg:
    """The generated package with its C library replaced by ``lib``."""

    def __init__(self, pkg, lib):
        self._pkg, self._lib = pkg, lib

    def __getattr__(self, name):
        return getattr(self._pkg, name)

    def c_library(self):
        return self._lib


class _WrongIndicator:
    """The C library with indicator `subset` scaled by 2 in `indicators` only."""

    def __init__(self, lib, subset):
        self._lib, self._subset = lib, subset

    def __getattr__(self, name):
        return getattr(self._lib, name)

    def indicators(self, x, params=None):
        f = np.array(self._lib.indicators(x, params))
        f[self._subset] *= 2.0
        return f


def test_every_quantity_is_compared_for_both_engines():
    report = compare(ROBOT, PKG, samples=4, seed=1)
    assert not report.failures(), report.failures()
    assert set(report.errors["python"]) == set(TOLERANCES)
    assert set(report.errors["c"]) == set(TOLERANCES)


def test_a_c_only_error_in_the_indicators_fails_the_c_rates():
    """Scheme rates from the C indicators: a wrong C indicator (Python intact) fails the C rate
    check, not the Python one."""
    sc = PKG.SCHEMES[0]
    bad = _Pkg(PKG, _WrongIndicator(PKG.c_library(), sc.indicators[0]))
    failures = compare(ROBOT, bad, samples=2, seed=1).failures()
    assert any(f.startswith("c: scheme rates (relative)") for f in failures), failures
    assert not any(f.startswith("python:") for f in failures), failures
