"""fit_pose's keep-the-guess rule (MRP_GUESS_FACTOR in the C runtime, GUESS_FACTOR in the
Python one, both 10): the start from the guess is kept unless another start fits the readings
more than 10 times better (squared closure residual). Pinned on both runtimes of the 4RPR.

The case: C at (0.2, 0.2) and leg 2 fix two platform angles, phi_a = 0 (home) and the mirrored
phi_b = -1.176 (B reflected in the line C-A2); leg 3's reading is moved a fraction `a` of the
way from its value at phi_a to its value at phi_b. Both poses are then local minima of the
squared closure residual, and `a` sets which fits better and by how much. The minima and their
costs come from an independent damped Gauss-Newton to convergence (numpy, from each branch).
"""

from __future__ import annotations

import importlib
import shutil

import numpy as np
import pytest
from conftest import ROOT

from mrpgen.package import load_package

PKG = load_package(ROOT / "generated" / "fourrpr")
CAL = importlib.import_module(PKG.__name__ + ".calibration")
P = np.array(PKG.NOMINAL, dtype=float)
XA = np.array([0.2, 0.2, 0.0])
XB = np.array([0.2, 0.2, -1.1760237939448033])  # B mirrored in the line C-A2
GUESS = XA + np.array([0.003, -0.002, 0.02])  # near branch a (as a previous record's pose)


def _readings(a: float) -> np.ndarray:
    ta, tb = np.asarray(PKG.ik(XA, P)), np.asarray(PKG.ik(XB, P))
    th = ta.copy()
    th[2] = ta[2] + a * (tb[2] - ta[2])
    return th


def _minimum(x, th):
    """Local minimum of |g(x, th)|^2 from x (damped Gauss-Newton to convergence) and its cost."""
    x = np.array(x, dtype=float)
    for _ in range(300):
        g, J = PKG.closure_and_jacobian(x, th, P)
        g, J = np.asarray(g), np.asarray(J).reshape(len(g), -1)
        step = np.linalg.solve(J.T @ J + 1e-9 * np.eye(len(x)), -J.T @ g)
        x = x + step
        if np.abs(step).max() < 1e-14:
            break
    g = np.asarray(PKG.closure(x, th, P))
    return x, float(g @ g)


def _engines():
    yield "python", lambda th: CAL._rt.fit_pose(CAL.MODEL, th, P, GUESS)
    if shutil.which("cc") or shutil.which("gcc"):
        lib = importlib.import_module(PKG.__name__ + ".cbinding").load()
        yield "c", lambda th: lib.fit_pose(th, GUESS, P)


@pytest.mark.parametrize("a, keeps_guess", [(0.5, True), (0.8, False)])
def test_keep_the_guess_branch(a, keeps_guess):
    th = _readings(a)
    ya, ca = _minimum(XA, th)
    yb, cb = _minimum(XB, th)
    assert np.abs(ya - yb).max() > 0.5  # two distinct branches
    # a = 0.5: the mirrored branch fits better, but by less than 10x (1.9x); a = 0.8: by 27x
    assert 1.5 < ca / cb < 3.0 if keeps_guess else ca / cb > 20.0
    want = ya if keeps_guess else yb
    for name, fit in _engines():
        x, status = fit(th)
        assert status == PKG.OK, name
        # fit_pose stops after 4 + 8 Gauss-Newton steps: a guess for mrp, close to the minimum
        assert np.abs(np.asarray(x) - want).max() < 1e-6, (name, x, want)
