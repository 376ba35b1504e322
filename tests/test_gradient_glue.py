"""The shared gradient kernels of robots with many subsets (model.GradientGlue), checked against
independent numbers: numpy determinants and inverses for the cofactor kernel, central finite
differences of the indicators for the glued gradient (also where the subset's rows are singular,
the case the MRP Newton needs), and C against Python."""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import numpy as np
import pytest

from mrpgen.description import load
from mrpgen.package import load_package

ROOT = Path(__file__).resolve().parent.parent

GLUED = ["hexapod7", "octapod8"]  # more than PER_SUBSET_GRADIENTS subsets


@pytest.fixture(scope="module", params=GLUED)
def pkg(request):
    robot = load(ROOT / "robots" / f"{request.param}.yaml")
    return load_package(ROOT / "generated" / robot.name)


def first_column_minors(a: np.ndarray) -> list[float]:
    """det of rows T and columns 0..|T|-1 for |T| = 2..n-1, T in the kernel's order."""
    n = len(a)
    return [np.linalg.det(a[list(t)][:, :k])
            for k in range(2, n) for t in combinations(range(n), k)]


def cofactor_matrix(a: np.ndarray) -> np.ndarray:
    """C_ij = (-1)^(i+j) det(a without row i and column j), by numpy determinants."""
    n = len(a)
    c = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            sub = np.delete(np.delete(a, i, axis=0), j, axis=1)
            c[i, j] = (-1) ** (i + j) * np.linalg.det(sub)
    return c


def test_cofactors_against_numpy(pkg):
    """Regular (C = det a inv(a)^T), rank n - 1 (C from explicit minors, non-zero, det 0) and
    rank n - 2 (C = 0) matrices."""
    rng = np.random.default_rng(3)
    n = pkg.DOF
    for rank in (n, n - 1, n - 2):
        for _ in range(5):
            a = rng.standard_normal((n, rank)) @ rng.standard_normal((rank, n))
            det, c = pkg._cofactors_raw(*a.tolist(), first_column_minors(a))
            c = np.array(c).reshape(n, n)
            scale = np.abs(cofactor_matrix(a)).max() + np.abs(a).max() ** (n - 1) * 1e-3
            if rank == n:
                assert det[0] == pytest.approx(np.linalg.det(a), rel=1e-12)
                assert np.abs(c - np.linalg.det(a) * np.linalg.inv(a).T).max() < 1e-10 * scale
            else:
                assert abs(det[0]) < 1e-12 * np.abs(a).max() ** n
            assert np.abs(c - cofactor_matrix(a)).max() < 1e-11 * scale
            if rank == n - 1:  # the MRP case: the cofactors are what the gradient is made of
                # |adj a| is the product of the n - 1 largest singular values
                assert np.abs(c).max() > 0.1 * np.prod(np.linalg.svd(a)[1][:n - 1]) / n


def fd_gradient(pkg, s: int, x: np.ndarray, p: np.ndarray, h: float = 1e-6):
    def f(xx, pp):
        return pkg.indicators(xx, pp)[s]
    dx = [(f(x + h * e, p) - f(x - h * e, p)) / (2 * h) for e in np.eye(len(x))]
    dp = [(f(x, p + h * e) - f(x, p - h * e)) / (2 * h) for e in np.eye(len(p))]
    return np.array(dx), np.array(dp)


def singular_pose(pkg, s: int, rng) -> np.ndarray:
    """A pose where subset s's rows are singular (F_s = 0): a sign change of F_s along a
    random line through home, refined by bisection (independent of the generated MRP Newton)."""
    home = np.array(pkg.HOME)
    for _ in range(40):
        v = rng.standard_normal(len(home)) * np.r_[np.full(3, 0.1), np.full(3, 0.6)]
        ts = np.linspace(0.0, 1.0, 41)
        fs = [pkg.indicators(home + t * v)[s] for t in ts]
        for t0, t1, f0, f1 in zip(ts, ts[1:], fs, fs[1:]):
            if f0 * f1 < 0:
                for _ in range(60):
                    tm = 0.5 * (t0 + t1)
                    fm = pkg.indicators(home + tm * v)[s]
                    t0, t1, f0 = (tm, t1, fm) if fm * f0 > 0 else (t0, tm, f0)
                return home + 0.5 * (t0 + t1) * v
    raise AssertionError(f"no zero of F_{s} found near home")


@pytest.mark.parametrize("where", ["near home", "singular"])
def test_glued_gradient_against_finite_differences(pkg, where):
    """Every subset (hexapod7) or a spread of them (octapod8): the glued gradient equals central
    differences of the indicator; the C equals the Python."""
    rng = np.random.default_rng(5)
    lib = pkg.c_library()
    p = np.array(pkg.NOMINAL)
    subsets = range(len(pkg.SUBSETS)) if len(pkg.SUBSETS) <= 8 else range(0, len(pkg.SUBSETS), 5)
    for s in subsets:
        if where == "singular":
            x = singular_pose(pkg, s, rng)
        else:
            x = np.array(pkg.HOME) + rng.uniform(-1, 1, len(pkg.HOME)) * 0.02
        F, dFdx, dFdp = pkg.indicator_gradient(s, x, p)
        fx, fp = fd_gradient(pkg, s, x, p)
        scale = np.abs(np.r_[fx, fp]).max()
        assert np.abs(dFdx - fx).max() < 1e-6 * scale, (s, where)
        assert np.abs(dFdp - fp).max() < 1e-6 * scale, (s, where)
        if where == "singular":
            assert abs(F) < 1e-9 * scale and np.abs(dFdx).max() > 1e-3 * scale
        cF, cx, cp = lib.indicator_gradient(s, x, p)
        assert abs(cF - F) <= 1e-12 * scale and np.abs(cx - dFdx).max() <= 1e-12 * scale
        assert np.abs(cp - dFdp).max() <= 1e-12 * scale
        allF, ax, ap = lib.indicators_gradient(s, x, p)
        assert np.array_equal(ax, cx) and np.array_equal(ap, cp)
        assert np.abs(allF - pkg.indicators(x, p)).max() <= 1e-12 * max(1.0, np.abs(allF).max())
        bF, bx, bp = pkg.MODEL.indicator_gradient_batch(s, x[None], p[None])
        assert np.abs(bx[0] - dFdx).max() <= 1e-12 * scale
        assert np.abs(bp[0] - dFdp).max() <= 1e-12 * scale


def test_glue_with_passive_constraint_rows(tmp_path):
    """A lower-mobility robot beyond PER_SUBSET_GRADIENTS (3-RPS + 2 U-P-S, 10 subsets): the
    cofactors of [R_S; H_x] through the glue against the Pinocchio reference (verify) and
    central differences."""
    from mrpgen.codegen.build import build
    from mrpgen.verify import compare

    path = ROOT / "tests" / "data" / "threerps5.yaml"
    build(path, tmp_path / "g")
    pkg = load_package(tmp_path / "g")
    assert len(pkg.SUBSETS) == 10 and pkg.NPASSIVE == 3
    rep = compare(load(path), pkg, 8, 0)
    assert not rep.failures(), rep.failures()
    rng = np.random.default_rng(1)
    p = np.array(pkg.NOMINAL)
    for s in range(len(pkg.SUBSETS)):
        x = np.array(pkg.HOME) + rng.uniform(-1, 1, 6) * [0.005, 0.005, 0.02, 0.05, 0.05, 0.02]
        _, dFdx, dFdp = pkg.indicator_gradient(s, x, p)
        fx, fp = fd_gradient(pkg, s, x, p)
        scale = np.abs(np.r_[fx, fp]).max()
        assert np.abs(dFdx - fx).max() < 1e-6 * scale and np.abs(dFdp - fp).max() < 1e-6 * scale



def raw_gradient(pkg, name: str, s: int, x: np.ndarray, p: np.ndarray, into: str = ""):
    """(status, F, dFdx, dFdp) of the C <robot>_<name>(s, x, params, F, dFdx, dFdp) called on
    raw buffers; ``into`` "x" / "p": dFdx / dFdp written over that input, in place."""
    import ctypes

    fn = getattr(pkg.c_library()._lib, f"{pkg.NAME}_{name}")
    fn.restype = ctypes.c_int
    xb, pb = np.array(x, dtype=float), np.array(p, dtype=float)
    F = np.empty(len(pkg.SUBSETS) if name == "indicators_gradient" else 1)
    dx = xb if into == "x" else np.empty(len(xb))
    dp = pb if into == "p" else np.empty(len(pb))
    ptr = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
    status = fn(ctypes.c_int(s), ptr(xb), ptr(pb), ptr(F), ptr(dx), ptr(dp))
    return status, F, dx, dp


@pytest.mark.parametrize("name", ["indicator_gradient", "indicators_gradient"])
def test_glued_gradient_in_place(pkg, name):
    """The kernels read their private scratch where needed and write it where computed, but
    every read of x and params comes before the first write of a caller's output: a gradient
    written over its own input (dFdx into x, dFdp into params) equals central differences of
    the indicator, as the out-of-place call does."""
    rng = np.random.default_rng(11)
    p = np.array(pkg.NOMINAL)
    for s in (0, len(pkg.SUBSETS) - 1):
        x = np.array(pkg.HOME) + rng.uniform(-1, 1, len(pkg.HOME)) * 0.02
        fx, fp = fd_gradient(pkg, s, x, p)
        scale = np.abs(np.r_[fx, fp]).max()
        for into in ("", "x", "p"):
            status, F, dx, dp = raw_gradient(pkg, name, s, x, p, into)
            assert status == 0, (s, into)
            assert np.abs(dx - fx).max() < 1e-6 * scale, (s, into)
            assert np.abs(dp - fp).max() < 1e-6 * scale, (s, into)
            assert abs(F[s if name == "indicators_gradient" else 0]
                       - pkg.indicators(x, p)[s]) <= 1e-12 * scale, (s, into)


def test_glued_gradient_never_returns_non_finite(pkg):
    """A parameter of a leg outside the subset set to inf or NaN: F_s is finite, the rows'
    vector-Jacobian product is not (zero weights times non-finite rows); the glue's one-sum
    check must report it (a status), never OK with a non-finite gradient."""
    p0 = np.array(pkg.NOMINAL)
    x = np.array(pkg.HOME)
    s = 0
    outside = [k for k in range(pkg.M) if k not in pkg.SUBSETS[s]][0]
    names = [n for n in pkg.PARAMETERS if n[1:] == f"{outside + 1}x" and n[0] == "b"]
    j = pkg.PARAMETERS.index(names[0])
    for bad in (np.inf, -np.inf, np.nan):
        p = p0.copy()
        p[j] = bad
        F = pkg.indicators(x, p)
        assert np.isfinite(F[s]) and not np.isfinite(F).all()
        status, F1, dx, dp = raw_gradient(pkg, "indicator_gradient", s, x, p)
        assert np.isfinite(F1[0])
        assert status != pkg.OK or np.isfinite(np.r_[dx, dp]).all(), (bad, status)


def test_glue_on_a_planar_robot(tmp_path):
    """A planar robot beyond PER_SUBSET_GRADIENTS (5 R-P-R legs, 10 subsets): rows dg/dx, not
    twist rows; the glued gradient of every subset against central differences, the C against
    the Python, the in-place call against the out-of-place one."""
    from mrpgen.codegen.build import build

    build(ROOT / "tests" / "data" / "fiverpr.yaml", tmp_path / "g")
    pkg = load_package(tmp_path / "g")
    assert len(pkg.SUBSETS) == 10 and hasattr(pkg, "_cofactors_raw")
    lib = pkg.c_library()
    rng = np.random.default_rng(2)
    p = np.array(pkg.NOMINAL)
    for s in range(len(pkg.SUBSETS)):
        x = np.array(pkg.HOME) + rng.uniform(-1, 1, 3) * [0.02, 0.02, 0.1]
        F, dFdx, dFdp = pkg.indicator_gradient(s, x, p)
        fx, fp = fd_gradient(pkg, s, x, p)
        scale = np.abs(np.r_[fx, fp]).max()
        assert np.abs(dFdx - fx).max() < 1e-6 * scale and np.abs(dFdp - fp).max() < 1e-6 * scale
        cF, cx, cp = lib.indicator_gradient(s, x, p)
        assert abs(cF - F) <= 1e-12 * scale and np.abs(cx - dFdx).max() <= 1e-12 * scale
        assert np.abs(cp - dFdp).max() <= 1e-12 * scale
        status, _, ix, ip = raw_gradient(pkg, "indicator_gradient", s, x, p, "p")
        assert status == 0 and np.array_equal(ix, cx) and np.array_equal(ip, cp)
