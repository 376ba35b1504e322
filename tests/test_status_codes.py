"""Statuses mean what they say: no solver returns OK with a non-finite output, in C or Python,
and the C refuses to compile where IEEE semantics (NaN, infinity) are switched off."""

from __future__ import annotations

import itertools
import math
import shutil
import subprocess

import numpy as np
import pytest
from conftest import ROOT

from mrpgen.package import load_package

PKG = load_package(ROOT / "generated" / "fourrpr")
LOCKED = [0.2987, 0.0, 0.0, 0.2987]
SCHEME = 5  # lock theta1+theta4, drive theta3, watch theta2
SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, 5e-324]


@pytest.fixture(scope="module", params=["python", "c"])
def impl(request):
    return PKG if request.param == "python" else PKG.c_library()


def _finite_or_failed(status: int, *arrays) -> None:
    if status == PKG.OK:
        for a in arrays:
            assert np.isfinite(np.asarray(a, dtype=float)).all(), (PKG.STATUS[status], arrays)


def test_trace_refuses_non_finite_inputs(impl):
    good = impl.trace(SCHEME, LOCKED, n_steps=5)
    assert good.status == PKG.OK and len(good.poses) == 6
    home = list(PKG.HOME)
    for where, bad in itertools.product(("start", "params", "theta", "step"), SPECIAL[:3]):
        start, params, theta, step = home[:], list(PKG.NOMINAL), LOCKED[:], 0.002
        if where == "start":
            start[1] = bad
        elif where == "params":
            params[2] = bad
        elif where == "theta":
            theta[0] = bad
        else:
            step = bad
        curve = impl.trace(SCHEME, theta, start, params, step=step, n_steps=5)
        assert curve.status == PKG.BAD_ARGUMENT, (where, bad, curve.status)
        assert np.isfinite(curve.poses).all()


def test_mrp_never_ok_with_non_finite_output(impl):
    guess = [0.16, 0.25, -0.5]
    ok = impl.mrp(SCHEME, LOCKED, guess=guess)
    assert ok.status == PKG.OK and np.isfinite(ok.dtheta_dparams).all()
    seen = set()
    for where, value in itertools.product(("theta", "params", "guess"), SPECIAL):
        theta, params, g = LOCKED[:], list(PKG.NOMINAL), guess[:]
        {"theta": theta, "params": params, "guess": g}[where][0] = value
        res = impl.mrp(SCHEME, theta, guess=g, params=params)
        seen.add(res.status)
        _finite_or_failed(res.status, res.x, res.theta, res.dtheta_dparams)
        if res.status != PKG.OK:
            assert np.isnan(res.theta).all() and np.isnan(res.dtheta_dparams).all()
    assert seen - {PKG.OK}, "special inputs never failed"


def test_fk_never_ok_with_non_finite_output(impl):
    theta = PKG.ik(PKG.HOME)
    for value in SPECIAL:
        for i in range(3):
            guess = list(PKG.HOME)
            guess[i] = value
            res = impl.fk(theta, [0, 1, 2], guess=guess)
            _finite_or_failed(res.status, res.x)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
@pytest.mark.parametrize("flag", ["-ffast-math", "-ffinite-math-only"])
def test_c_refuses_fast_math(flag, tmp_path):
    src = ROOT / "generated" / "fourrpr" / "fourrpr.c"
    res = subprocess.run(["gcc", "-std=c99", flag, "-c", str(src), "-o", str(tmp_path / "x.o")],
                         capture_output=True, text=True)
    assert res.returncode != 0
    assert "-ffast-math" in res.stderr and "#error" in res.stderr
