"""Batched C entry points (<robot>_ik_many, _indicators_many, _fk_many, _mrp_many): the same
results as one call per item, bit for bit, and wrong lengths refused by the binding."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import ROOT

from mrpgen.package import load_package

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None,
                                reason="no C compiler")
ROBOTS = ("fourrpr", "fourrrr", "fivebar3", "hexapod7")


@pytest.fixture(scope="module", params=ROBOTS)
def lib(request):
    pkg = load_package(ROOT / "generated" / request.param)
    return pkg, pkg.c_library()


def poses(pkg, n, rng, span=0.02):
    dim = 2 if len(pkg.HOME) <= 3 else 3
    s = np.where(np.arange(len(pkg.HOME)) < dim, span, 2.5 * span)
    return np.array(pkg.HOME) + s * rng.uniform(-1, 1, (n, len(pkg.HOME)))


def test_ik_and_indicators_many_equal_single_calls(lib):
    pkg, c = lib
    rng = np.random.default_rng(1)
    xs = poses(pkg, 25, rng)
    p = pkg.NOMINAL + 1e-4 * rng.uniform(-1, 1, len(pkg.NOMINAL))
    assert np.array_equal(c.ik_many(xs, p), np.array([c.ik(x, p) for x in xs]))
    assert np.array_equal(c.indicators_many(xs, p), np.array([c.indicators(x, p) for x in xs]))
    assert np.array_equal(c.ik_many(xs.ravel(), p), c.ik_many(xs, p))  # flat rows accepted
    assert c.ik_many(np.zeros((0, len(pkg.HOME)))).shape == (0, pkg.M)


def test_fk_many_equals_single_calls(lib):
    pkg, c = lib
    rng = np.random.default_rng(2)
    xs = poses(pkg, 12, rng)
    thetas = c.ik_many(xs)
    guesses = xs + 1e-3 * rng.uniform(-1, 1, xs.shape)
    for sel in pkg.SUBSETS[:3]:
        out = c.fk_many(thetas, sel, guesses)
        single = [c.fk(t, sel, g) for t, g in zip(thetas, guesses)]
        assert list(out.status) == [r.status for r in single]
        assert list(out.iterations) == [r.iterations for r in single]
        ok = out.status == 0
        assert ok.any()
        assert np.array_equal(out.x[ok], np.array([r.x for r in single])[ok])
    home = c.fk_many(thetas[:2], pkg.SUBSETS[0])  # guess None: HOME for every item
    assert np.array_equal(home.x[0], c.fk(thetas[0], pkg.SUBSETS[0]).x)


def test_mrp_many_equals_single_calls(lib):
    pkg, c = lib
    rng = np.random.default_rng(3)
    n = 2 * len(pkg.SCHEMES)
    schemes = np.arange(n) % len(pkg.SCHEMES)
    ks = np.array([i % len(pkg.SCHEMES[s].passive) for i, s in enumerate(schemes)])
    theta = np.array(pkg.ik(pkg.HOME)) + 1e-3 * rng.uniform(-1, 1, (n, pkg.M))
    guess = poses(pkg, n, rng, 0.01)
    out = c.mrp_many(schemes, theta, guess, k=ks)
    single = [c.mrp(int(s), t, g, k=int(k)) for s, t, g, k in zip(schemes, theta, guess, ks)]
    assert list(out.status) == [r.status for r in single]
    assert list(out.iterations) == [r.iterations for r in single]
    for name in ("x", "theta", "dtheta_dparams"):
        want = np.array([getattr(r, name) for r in single])
        ok = out.status == 0
        assert np.array_equal(getattr(out, name)[ok], want[ok]), name
        assert np.isnan(getattr(out, name)[~ok]).all() or name == "x"


def test_wrong_lengths_refused(lib):
    pkg, c = lib
    npose, m = len(pkg.HOME), pkg.M
    x2 = np.array([pkg.HOME] * 2)
    th2 = np.array([pkg.ik(pkg.HOME)] * 2)
    with pytest.raises(ValueError, match="expected n x"):
        c.ik_many(np.zeros((2, npose + 1)))
    with pytest.raises(ValueError, match="expected n x"):
        c.indicators_many(np.zeros(2 * npose + 1))
    with pytest.raises(ValueError, match="params"):
        c.indicators_many(x2, np.zeros(len(pkg.NOMINAL) + 1))
    with pytest.raises(ValueError, match="expected 2 rows"):
        c.fk_many(th2, pkg.SUBSETS[0], guess=x2[:1])
    with pytest.raises(ValueError, match="select"):
        c.fk_many(th2, list(pkg.SUBSETS[0]) + [0])
    with pytest.raises(ValueError, match="expected n x"):
        c.mrp_many([0, 0], np.zeros((2, m - 1)))
    with pytest.raises(ValueError, match="scheme"):
        c.mrp_many([0], th2)
    with pytest.raises(ValueError, match="k: expected 2"):
        c.mrp_many([0, 0], th2, k=[0])
    with pytest.raises(ValueError, match="expected 2 rows"):
        c.mrp_many([0, 0], th2, guess=np.zeros((3, npose)))


def test_failing_item_is_named(lib):
    pkg, c = lib
    xs = np.array([pkg.HOME, [np.nan] * len(pkg.HOME), pkg.HOME])
    with pytest.raises(RuntimeError, match=r"indicators_many \(item 1\)"):
        c.indicators_many(xs)
