"""The runtime's chain-path indicator functions on their own: F = det of chosen rows of a
closure Jacobian and the weights W = adj(A)^T of its gradient (mrp_subset_det_weights,
subset_det_weights), exact where A is singular; C and Python bit for bit, against numpy."""

from __future__ import annotations

import shutil
import subprocess
from itertools import combinations

import numpy as np
import pytest
from conftest import ROOT

from mrpgen.runtime.python import mrp_runtime as rt

RUNTIME = ROOT / "mrpgen" / "runtime" / "c"
MAIN = ROOT / "tests" / "runtime" / "adjugate_main.c"
#: strict, but this driver calls only two of the runtime's static functions
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wno-unused-function"]


def cofactor_adjugate(a: np.ndarray) -> np.ndarray:
    """adj(a) from its definition: adj_ji = (-1)^(i+j) det(a without row i, column j)."""
    n = len(a)
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            minor = np.delete(np.delete(a, i, 0), j, 1)
            out[j, i] = (-1) ** (i + j) * (np.linalg.det(minor) if n > 1 else 1.0)
    return out


def cases(seed: int = 0):
    """(n, nrows, rows, J): full rank, rank n - 1 (a row a combination of others: the MRP),
    rank n - 2 and an exact zero row, for n = 1..7."""
    rng = np.random.default_rng(seed)
    for n in range(1, 8):
        nrows = n + 2
        for kind in ("full", "n-1", "n-2", "zero"):
            J = rng.normal(size=(nrows, n))
            rows = sorted(rng.choice(nrows, n, replace=False).tolist())
            if kind == "n-1" and n >= 2:
                J[rows[-1]] = J[rows[0]] * 0.75 - J[rows[1]] * 1.5
            if kind == "n-2" and n >= 3:
                J[rows[-1]] = J[rows[0]]
                J[rows[-2]] = 2.0 * J[rows[1]]
            if kind == "zero":
                J[rows[n // 2]] = 0.0
            yield n, nrows, rows, J


@pytest.mark.parametrize("case", list(cases()), ids=lambda c: f"n{c[0]}")
def test_python_against_numpy(case):
    n, nrows, rows, J = case
    F, W = rt.subset_det_weights(n, nrows, rows, J.ravel().tolist())
    A = J[rows]
    scale = max(1.0, float(np.prod(np.linalg.norm(A, axis=1))))
    assert abs(F - np.linalg.det(A)) <= 1e-12 * scale
    adj = cofactor_adjugate(A)
    W = np.array(W).reshape(nrows, n)
    assert np.allclose(W[rows], adj.T, atol=1e-12 * scale)
    others = [r for r in range(nrows) if r not in rows]
    assert not W[others].any()
    # the gradient identity behind the weights: d det(A) = sum W_rb dJ_rb (central differences)
    dJ = np.random.default_rng(n).normal(size=J.shape)
    h = 1e-6
    fd = (np.linalg.det((J + h * dJ)[rows]) - np.linalg.det((J - h * dJ)[rows])) / (2 * h)
    assert abs(fd - float(np.sum(W * dJ))) <= 1e-7 * scale
    assert abs(rt.subset_det(n, rows, J.ravel().tolist()) - np.linalg.det(A)) <= 1e-12 * scale


def test_singular_weights_are_the_null_vectors():
    """At rank n - 1 the adjugate is v w^T (right and left null vectors): its columns span the
    kernel, which is what makes the MRP gradient exact where F = 0."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(5, 5))
    A[4] = A[0] - 2 * A[2]
    F, W = rt.subset_det_weights(5, 5, list(range(5)), A.ravel().tolist())
    adj = np.array(W).reshape(5, 5).T
    assert abs(F) < 1e-12
    assert np.linalg.matrix_rank(adj, tol=1e-9) == 1
    assert np.abs(A @ adj).max() < 1e-12 and np.abs(adj @ A).max() < 1e-12


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
@pytest.mark.parametrize("flags", [["-O2"], ["-O1", "-g", "-fsanitize=address,undefined",
                                             "-fno-sanitize-recover=all"]],
                         ids=["O2", "sanitizers"])
def test_c_equals_python_bit_for_bit(flags, tmp_path):
    exe = tmp_path / "adj"
    subprocess.run(["gcc", *STRICT, *flags, f"-I{RUNTIME}", str(MAIN), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    all_cases = list(cases(1))
    text = "".join(f"{n} {nrows} {' '.join(map(str, rows))} "
                   f"{' '.join(repr(float(v)) for v in J.ravel())}\n"
                   for n, nrows, rows, J in all_cases)
    res = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=60,
                         check=True)
    lines = res.stdout.split("\n")
    for (n, nrows, rows, J), line in zip(all_cases, lines, strict=False):
        got = [float.fromhex(v) for v in line.split()]
        F, W = rt.subset_det_weights(n, nrows, rows, J.ravel().tolist())
        D = rt.subset_det(n, rows, J.ravel().tolist())
        assert got == [F, *W, D]
    assert len([ln for ln in lines if ln]) == len(all_cases)


def test_subsets_of_a_closure_jacobian():
    """Every delta-subset's rows of one Jacobian: the same F as numpy, sign included."""
    rng = np.random.default_rng(5)
    m, npassive, n = 4, 3, 6  # 4 leg rows, 3 passive rows: subsets of 3 legs + passive
    J = rng.normal(size=(m + npassive, n))
    for s in combinations(range(m), n - npassive):
        rows = list(s) + list(range(m, m + npassive))
        F, _ = rt.subset_det_weights(n, m + npassive, rows, J.ravel().tolist())
        assert abs(F - np.linalg.det(J[rows])) < 1e-12


def _same(a, b) -> bool:
    """Equal bit for bit: the same nan positions, and elsewhere equal values of equal sign."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    nan = np.isnan(a)
    return (a.shape == b.shape and np.array_equal(nan, np.isnan(b))
            and np.array_equal(a[~nan], b[~nan])
            and np.array_equal(np.signbit(a[~nan]), np.signbit(b[~nan])))


def hard_batches(seed: int = 7):
    """(n, A (B, n * n)) batches whose rows need different pivots: random, small integers (ties
    in the pivot search), rank n - 1 and n - 2, all zero, a nan (one at a_00), an inf, near
    underflow."""
    rng = np.random.default_rng(seed)
    for n in (1, 2, 3, 5, 9):
        rows = []
        for kind in range(8):
            for rep in range(3):
                a = rng.normal(size=(n, n))
                if kind == 1:
                    a = rng.integers(-2, 3, size=(n, n)).astype(float)
                if kind == 2 and n >= 2:
                    a[-1] = 0.5 * a[0] - a[1 % n]
                if kind == 3 and n >= 3:
                    a[-1], a[-2] = a[0], 2.0 * a[1]
                if kind == 4:
                    a[:] = 0.0
                if kind == 5:  # the first on the diagonal: a nan pivot candidate
                    a[(0, 0) if rep == 0 else (rng.integers(n), rng.integers(n))] = np.nan
                if kind == 6:
                    a[rng.integers(n), rng.integers(n)] = -np.inf
                if kind == 7:
                    a *= 1e-300
                rows.append(a.ravel())
        yield n, np.array(rows)[rng.permutation(len(rows))]


def test_batch_adjugate_is_the_scalar_bit_for_bit():
    """adjugate_batch / subset_det_weights_batch (the chain robots' batch indicator gradient,
    which the Python MRP solve and calibration run records through) give every row what the
    scalar functions give it, to the bit, singular and non-finite rows included."""
    count = 0
    for n, A in hard_batches():
        F, adj = rt.adjugate_batch(n, A)
        for r, a in enumerate(A):
            f, ad = rt.adjugate(n, a.tolist())
            assert _same([f], F[r:r + 1]) and _same(ad, adj[r]), (n, r)
            count += 1
    assert count == 5 * 24
    for n, nrows, rows, J in cases(2):
        Jb = np.stack([J.ravel(), 2.0 * J.ravel(), np.zeros(J.size)])
        F, W = rt.subset_det_weights_batch(n, nrows, rows, Jb)
        for r, Jr in enumerate(Jb):
            f, w = rt.subset_det_weights(n, nrows, rows, Jr.tolist())
            assert _same([f], F[r:r + 1]) and _same(w, W[r]), (n, r)


def test_batch_solve_is_the_scalar_bit_for_bit():
    """The batch Newton solve (_solve_b, every row below the pivot eliminated at once) against
    the scalar _solve: the same SINGULAR rows, the same solutions to the bit."""
    for n, A in hard_batches(8):
        B = len(A)
        b = np.random.default_rng(n).normal(size=(B, n, 2))
        a2, b2 = A.reshape(B, n, n).copy(), b.copy()
        with np.errstate(all="ignore"):  # as its callers: the zero and non-finite rows
            ok = rt._solve_b(a2, b2)
        for r in range(B):
            x = b[r].ravel().tolist()
            status = rt._solve(n, A[r].tolist(), x, 2)
            assert (status == rt.OK) == ok[r], (n, r)
            if ok[r]:
                assert _same(x, b2[r].ravel()), (n, r)
