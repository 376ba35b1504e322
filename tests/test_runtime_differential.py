"""Differential test of the two runtimes: the C one (mrp_runtime.c on the toy model, compiled from
tests/runtime/toy_lib.c with the strict flags and called through ctypes) and the Python one
(mrp_runtime.py on tests/runtime/toy_model.py) get the same inputs, seeded random well-posed
ones and every failure path, and must agree: statuses and iteration counts identically, numbers
within 1e-12 (relative to max(1, |value|)) and, beyond that, equal as doubles (EXACT). The
calibration runs in Python both with the toy's batch kernels and without them (loops). Inputs
straddle the thresholds (pivot 1e-13, driver 1e-9, projection 1e-14, rank 1e-9) and reach the
Levenberg-Marquardt path, so a wrong threshold or update in either runtime fails the test.

Where the C runtime leaves an output unwritten (early returns) the buffers start at the values
the Python runtime documents for that case (nan pose, params0, ...). Variants of the toy reach
the paths its kernels cannot: a closure that gives nan (toy_nan_*), an orientation coordinate
(toy_angle_*: six starts and the angle wrap of the pose fit).
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT


def _import(name, path):
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


rt = _import("mrp_runtime", ROOT / "mrpgen" / "runtime" / "python" / "mrp_runtime.py")
toy = _import("toy_model", ROOT / "tests" / "runtime" / "toy_model.py")

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

RTOL = 1e-12
# Beyond the tolerance, every number must be the same double (0.0 == -0.0): both runtimes do the
# same IEEE operations in the same order (sums accumulated sequentially; ISO C mode compiles
# without FMA contraction; sqrt and floor are correctly rounded), so any difference means the
# order of operations drifted, which can flip a status at a threshold. False: RTOL only.
EXACT = True
NAN = math.nan
INF = math.inf
BATCH = toy.model(batch=True)
LOOP = toy.model(batch=False)
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-fPIC", "-shared"]

_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)


def _dp(a):
    return a.ctypes.data_as(_D)


def _ip(a):
    return a.ctypes.data_as(_I)


def _f(v, shape=None):
    a = np.array(v, dtype=float, order="C")
    return a if shape is None else a.reshape(shape)


def _i(v):
    return np.array(v, dtype=np.intc, order="C").reshape(-1)


class CRuntime:
    """The C runtime on the toy model, with the Python runtime's signatures and results."""

    def __init__(self, path, variant=""):
        """variant "nan": the toy_nan_* functions (a closure kernel that gives nan for negative
        readings) for fk, mrp, trace, fit_pose; "angle": the toy_angle_model descriptor
        (ORIENTATION 1) for fit_pose and calibrate."""
        lib = self.lib = ctypes.CDLL(str(path))
        self.path, self.variant = path, variant
        self.pre = {"": "toy_", "nan": "toy_nan_", "angle": "toy_angle_"}[variant]
        c_int, c_long, c_double = ctypes.c_int, ctypes.c_long, ctypes.c_double
        lib.toy_det.restype = c_double
        lib.toy_status_name.restype = ctypes.c_char_p
        for name in ("toy_solve", "toy_fk", "toy_mrp", "toy_project", "toy_tangent",
                     "toy_trace", "toy_fit_from", "toy_fit_pose", "toy_calibrate", "toy_nan_fk",
                     "toy_nan_mrp", "toy_nan_trace", "toy_nan_fit_pose", "toy_angle_fit_pose"):
            getattr(lib, name).restype = c_int
        lib.toy_solve.argtypes = [c_int, _D, _D, c_int]
        lib.toy_det.argtypes = [c_int, _D]
        lib.toy_jacobi_svd.argtypes = [_D, c_long, c_int, _D, _D]
        for pre in ("toy_", "toy_nan_"):
            getattr(lib, pre + "fk").argtypes = [_D, _I, _D, _D, _D, _I]
            getattr(lib, pre + "mrp").argtypes = [c_int, c_int, _D, _D, _D, c_double, _D, _D,
                                                  _D, _I]
            getattr(lib, pre + "trace").argtypes = [c_int, _D, _D, _D, c_double, c_int, c_int,
                                                    _D, _I]
            getattr(lib, pre + "fit_pose").argtypes = [_D, _D, _D, _D]
        lib.toy_angle_fit_pose.argtypes = [_D, _D, _D, _D]
        lib.toy_project.argtypes = [_I, _D, _D, _D]
        lib.toy_tangent.argtypes = [_I, _D, _D, _D, _D, _D]
        lib.toy_fit_from.argtypes = [_D, _D, _D, c_int]
        lib.toy_calibrate.argtypes = [c_int, c_int, _I, _I, _D, _D, _I, c_int, _D, c_int, _D,
                                      _D, _D, _I, _D, _I, _D, _D]

    def _fn(self, name):
        return getattr(self.lib, self.pre + name)

    def status_name(self, status):
        return self.lib.toy_status_name(status).decode()

    def solve(self, a, b):
        a, b = _f(a), _f(b)
        n = a.shape[0]
        nrhs = 1 if b.ndim == 1 else b.shape[1]
        x = b.copy()
        status = self.lib.toy_solve(n, _dp(a), _dp(x), nrhs)
        if status != rt.OK:
            x[...] = NAN
        return x, status

    def det(self, a):
        a = _f(a)
        return self.lib.toy_det(a.shape[0], _dp(a))

    def jacobi_svd(self, a):
        A = _f(a)
        n = A.shape[1]
        V, sv = np.zeros((n, n)), np.zeros(n)
        self.lib.toy_jacobi_svd(_dp(A), A.shape[0], n, _dp(V), _dp(sv))
        return sv, V, A

    def fk(self, theta, select, params, guess):
        x, it = np.full(2, NAN), _i([0])
        status = self._fn("fk")(_dp(_f(theta)), _ip(_i(select)), _dp(_f(params)),
                                 _dp(_f(guess)), _dp(x), _ip(it))
        return x, status, int(it[0])

    def mrp(self, scheme, k, theta, params, guess, radius):
        x, th, sens, it = np.zeros(2), np.zeros(3), np.zeros((3, 2)), _i([0])
        status = self._fn("mrp")(scheme, k, _dp(_f(theta)), _dp(_f(params)), _dp(_f(guess)),
                                  radius, _dp(x), _dp(th), _dp(sens), _ip(it))
        if status != rt.OK:  # the Python runtime's outputs are nan unless OK
            x[:], th[:], sens[:] = NAN, NAN, NAN
        return x, th, sens, status, int(it[0])

    def project(self, locked, theta, params, x):
        x = _f(x)
        status = self.lib.toy_project(_ip(_i(locked)), _dp(_f(theta)), _dp(_f(params)), _dp(x))
        return x, status

    def tangent(self, locked, theta, params, x, prev=None):
        t = np.zeros(2)
        status = self.lib.toy_tangent(_ip(_i(locked)), _dp(_f(theta)), _dp(_f(params)),
                                      _dp(_f(x)), None if prev is None else _dp(_f(prev)),
                                      _dp(t))
        return t, status

    def trace(self, scheme, theta, params, start, step, n_steps, direction):
        poses, n = np.zeros((max(n_steps, 0) + 1, 2)), _i([0])
        status = self._fn("trace")(scheme, _dp(_f(theta)), _dp(_f(params)), _dp(_f(start)),
                                    step, n_steps, direction, _dp(poses), _ip(n))
        return poses[:n[0]], status

    def fit_from(self, theta, params, x, max_iter):
        x = _f(x)
        status = self.lib.toy_fit_from(_dp(_f(theta)), _dp(_f(params)), _dp(x), max_iter)
        return x, status

    def fit_pose(self, theta, params, guess):
        x = np.zeros(2)
        status = self._fn("fit_pose")(_dp(_f(theta)), _dp(_f(params)), _dp(_f(guess)), _dp(x))
        return x, status

    def calibrate(self, scheme, k, readings, weights, cal, use_driver, params0, max_iter):
        """mrp_calibrate; returns a dict with the fields of the Python Calibration."""
        n = len(scheme)
        ud = 1 if use_driver else 0
        R = _f(readings).reshape(n, 3)
        hist_rows = max(0, max_iter) + 1 if 0 <= max_iter <= rt.MAX_ITER_LIMIT else 1
        params = _f(params0).copy()
        sigma, null = np.full(2, NAN), np.zeros(2)
        residuals = np.full((n, 1 + ud), NAN)
        rstat = _i([rt.BAD_ARGUMENT] * n)
        hist = np.full((hist_rows, 3), NAN)
        iinfo, dinfo = _i([0, 0, 0, -1, 0]), np.zeros(3)
        w = None if weights is None else _f(weights)
        status = self.lib.toy_calibrate(
            1 if self.variant == "angle" else 0, n, _ip(_i(scheme)), _ip(_i(k)), _dp(R),
            None if w is None else _dp(w), _ip(_i([1 if c else 0 for c in cal])), ud,
            _dp(_f(params0)), max_iter, _dp(params),
            _dp(sigma), _dp(residuals), _ip(rstat), _dp(hist), _ip(iinfo), _dp(dinfo),
            _dp(null))
        assert status >= 0, "toy_calibrate: out of memory"
        iterations = int(iinfo[0])
        return {"status": status, "params": params, "sigma": sigma, "residuals": residuals,
                "record_status": rstat.astype(int), "iterations": iterations,
                "rank": int(iinfo[1]), "records_used": int(iinfo[2]),
                "lost_record": int(iinfo[3]), "lost_status": int(iinfo[4]), "condition": dinfo[0],
                "rms_first": dinfo[1], "rms_last": dinfo[2], "null_vector": null,
                "history": hist[:iterations + 1] if not math.isnan(dinfo[1]) else hist[:0]}


@pytest.fixture(scope="module")
def clib(tmp_path_factory):
    so = tmp_path_factory.mktemp("toy_lib") / "toy_lib.so"
    subprocess.run(["gcc", *FLAGS, f"-I{ROOT / 'mrpgen' / 'runtime' / 'c'}",
                    str(ROOT / "tests" / "runtime" / "toy_lib.c"), "-o", str(so), "-lm"],
                   check=True, capture_output=True, text=True)
    return CRuntime(so)


# ---------------------------------------------------------------- comparison


class Diff:
    """Collects disagreements (shown together at the end) and counts comparisons."""

    def __init__(self):
        self.bad, self.inexact, self.values, self.exact, self.cases = [], [], 0, 0, 0

    def equal(self, what, c, p):
        if not np.array_equal(np.asarray(c), np.asarray(p)):
            self.bad.append(f"{what}: C {c} Python {p}")

    def close(self, what, c, p):
        c, p = np.asarray(c, dtype=float), np.asarray(p, dtype=float)
        if c.shape != p.shape:
            self.bad.append(f"{what}: shape C {c.shape} Python {p.shape}")
            return
        self.values += c.size
        same = (c == p) | (np.isnan(c) & np.isnan(p))
        self.exact += int(np.sum(same))
        if not same.all():
            self.inexact.append(f"{what}: C {c.tolist()} Python {p.tolist()}")
        with np.errstate(invalid="ignore", over="ignore"):
            fin = np.isfinite(c) & np.isfinite(p)
            tol = RTOL * np.maximum(1.0, np.abs(np.where(fin, c, 0.0)))
            ok = same | (fin & (np.abs(np.where(fin, c - p, 0.0)) <= tol))
        if not ok.all():
            self.bad.append(f"{what}: C {c.tolist()} Python {p.tolist()}")

    def check(self):
        assert not self.bad, (f"{len(self.bad)} disagreements in {self.cases} cases:\n"
                              + "\n".join(self.bad[:20]))
        assert not EXACT or not self.inexact, (
            f"within {RTOL} but not bit for bit, {len(self.inexact)} times (the order of the "
            "floating-point operations differs):\n" + "\n".join(self.inexact[:20]))


def _status_mix(statuses, *required):
    missing = [rt.STATUS[s] for s in required if s not in statuses]
    assert not missing, f"the inputs no longer reach {missing}: {sorted(set(statuses))}"


# ---------------------------------------------------------------- linear algebra


def _matrices(rng):
    out = [np.zeros((0, 0)), np.zeros((2, 2)), [[1.0, 2.0], [2.0, 4.0]],
           [[1.0, 0.0], [0.0, NAN]], [[NAN, 0.0], [0.0, 1.0]], [[INF, 0.0], [0.0, 1.0]],
           [[1.0, 1.0], [1.0, 1.0 + 1e-15]], [[0.0, 1.0], [1.0, 0.0]],
           [[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]]]
    # straddling the pivot threshold 1e-13 (relative to the largest entry)
    out += [[[1.0, 1.0], [1.0, 1.0 + d]] for d in np.geomspace(2e-14, 5e-13, 24)]
    out += [[[1.0, 0.0, 0.0], [0.0, d, 0.0], [0.0, 0.0, 1.0]] for d in (9.9e-14, 1e-13, 1.01e-13)]
    for n in range(1, 7):
        for _ in range(12):
            a = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-3, 3)
            if rng.random() < 0.25 and n > 1:  # rank deficient
                a[-1] = a[:-1].T @ rng.standard_normal(n - 1)
            out.append(a)
    return [np.asarray(a, dtype=float) for a in out]


def test_linear_algebra(clib):
    rng = np.random.default_rng(20261215)
    diff, statuses = Diff(), []
    for j, a in enumerate(_matrices(rng)):
        n = a.shape[0]
        for b in (rng.standard_normal(n), rng.standard_normal((n, 3))):
            diff.cases += 1
            (xc, sc), (xp, sp) = clib.solve(a, b), rt.solve(a, b)
            statuses.append(sp)
            diff.equal(f"solve {j} status", sc, sp)
            diff.close(f"solve {j} x", xc, xp)
        diff.close(f"det {j}", clib.det(a), rt.det(a))
    for rows, n in [(3, 2), (1, 1), (0, 2), (2, 3), (5, 5), (40, 6), (200, 8)]:
        for scale in (1.0, 1e-150, 1e150):
            a = rng.standard_normal((rows, n)) * scale
            if n > 2:
                a[:, 2] = a[:, 0] + a[:, 1]  # rank deficient
            diff.cases += 1
            for name, c, p in zip(("sv", "V", "AV"), clib.jacobi_svd(a), rt.jacobi_svd(a)):
                diff.close(f"svd {rows}x{n} {name}", c, p)
    diff.check()
    _status_mix(statuses, rt.OK, rt.SINGULAR)


def _params(rng):
    return [rng.uniform(0.3, 0.7), rng.uniform(0.2, 0.6)]


def test_fk(clib):
    rng = np.random.default_rng(1)
    diff, statuses = Diff(), []
    pairs = [(i, j) for i in range(3) for j in range(3) if i != j]
    cases = []
    for _ in range(300):
        p = _params(rng)
        P = rng.uniform(-1.0, 1.0, 2)
        th = toy.ik(P.tolist(), p)
        cases.append((th, pairs[rng.integers(6)], p, P + rng.normal(0.0, 0.3, 2)))
    p = [0.5, 0.4]
    cases += [
        ([0.3, 0.3, 0.3], (1, 1), p, [0.25, 0.25]),  # duplicate leg
        ([0.3, 0.3, 0.3], (0, 3), p, [0.25, 0.25]),  # leg out of range
        ([0.3, 0.3, 0.3], (-1, 0), p, [0.25, 0.25]),
        ([NAN, 0.3, 0.3], (0, 1), p, [0.25, 0.25]),  # non-finite reading of a selected leg
        ([0.3, 0.3, NAN], (0, 1), p, [0.25, 0.25]),  # not selected: not read
        ([0.3, 0.3, 0.3], (0, 1), [0.5, INF], [0.25, 0.25]),
        ([0.3, 0.3, 0.3], (0, 1), p, [NAN, 0.25]),
        ([0.25, 0.25, 0.0], (0, 1), p, [0.25, 0.0]),  # singular: legs 0, 1 on the x axis
        ([0.1, 0.1, 0.1], (0, 1), p, [0.25, 0.25]),  # circles that do not meet
        ([0.0, 0.5, 0.5], (0, 1), p, [100.0, 30.0]),  # slow Newton onto a point circle
        ([1e200, 1e200, 1e200], (0, 1), p, [0.3, 0.3]),  # overflow
        ([1.5e154, 1.5e154, 0.0], (0, 1), p, [0.25, 0.25]),
    ]
    for j, (th, sel, p, guess) in enumerate(cases):
        diff.cases += 1
        xc, sc, ic = clib.fk(th, sel, p, guess)
        xp, sp, ip = rt.fk(BATCH, th, sel, p, guess)
        statuses.append(sp)
        diff.equal(f"fk {j} status", sc, sp)
        diff.equal(f"fk {j} iterations", ic, ip)
        diff.close(f"fk {j} x", xc, xp)
    diff.check()
    _status_mix(statuses, rt.OK, rt.SINGULAR, rt.BAD_ARGUMENT, rt.NO_CONVERGENCE)


def _on_circle(rng, scheme, R, p):
    """A pose near the circle of the locked leg of `scheme` (radius R)."""
    centre = {0: (0.0, 0.0), 1: (p[0], 0.0), 2: (0.0, p[1])}[toy.SCHEMES[scheme].locked[0]]
    phi = rng.uniform(0.0, 2.0 * math.pi)
    return [centre[0] + R * math.cos(phi), centre[1] + R * math.sin(phi)]


def _mrp_cases(rng):
    cases = []
    for _ in range(400):
        p = _params(rng)
        s = int(rng.integers(6))
        R = rng.uniform(0.2, 1.2)
        th = [NAN, NAN, NAN]
        th[toy.SCHEMES[s].locked[0]] = R
        g = _on_circle(rng, s, R, p)
        cases.append((s, 0, th, p, g, float(rng.choice([0.05, 0.25, 1.0, 3.0]))))
    p, th, near = [0.5, 0.4], [0.8, 0.0, 0.0], [0.75, 0.1]
    cases += [
        (0, 0, th, p, near, 0.25), (0, 0, th, p, [-0.75, 0.1], 1.0),  # closest, farthest
        (0, 0, th, p, [0.1, 0.79], 0.05),  # leaves the ball
        (0, 0, th, [0.5, 0.0], near, 0.25),  # singular driver (b = 0)
        (0, 0, th, p, [0.0, 0.0], 0.25),  # singular Newton system at the centre
        (0, 0, [NAN, 0, 0], p, near, 0.25), (0, 0, th, [0.5, INF], near, 0.25),
        (0, 0, th, p, [NAN, 0.0], 0.25), (-1, 0, th, p, near, 0.25), (6, 0, th, p, near, 0.25),
        (0, 1, th, p, near, 0.25), (0, -1, th, p, near, 0.25), (0, 0, th, p, near, 0.0),
        (0, 0, th, p, near, -1.0), (0, 0, th, p, near, INF), (0, 0, th, p, near, NAN),
        (0, 0, [1e200, 0, 0], p, near, 0.25),  # overflow: non-finite step
        (0, 0, [0.0, 0, 0], p, [1e3, 0.5], 1e4),  # point circle: linear Newton, 50 iterations
        (0, 0, [0.0, 0, 0], p, [0.1, 0.05], 1.0),
        (2, 0, [0.0, 0.3, 0.0], p, [0.8, 0.01], 0.25), (3, 0, [0.0, 0.3, 0.0], p, [0.3, 0.3], 1.0),
    ]
    # b -> 0: the driver (leg 2) nears leg 0, |F|/norms ~ b/R straddles the threshold 1e-9
    cases += [(0, 0, th, [0.5, b], near, 0.25) for b in np.geomspace(1e-10, 1e-5, 16)]
    return cases


def test_mrp(clib):
    rng = np.random.default_rng(2)
    diff, statuses = Diff(), []
    for j, (s, k, th, p, g, radius) in enumerate(_mrp_cases(rng)):
        diff.cases += 1
        c = clib.mrp(s, k, th, p, g, radius)
        py = rt.mrp(BATCH, s, k, th, p, g, radius)
        statuses.append(py.status)
        diff.equal(f"mrp {j} status", c[3], py.status)
        diff.equal(f"mrp {j} iterations", c[4], py.iterations)
        for name, cv, pv in zip(("x", "theta", "sens"), c[:3], py[:3]):
            diff.close(f"mrp {j} {name}", cv, pv)
    diff.check()
    _status_mix(statuses, rt.OK, rt.MRP_NOT_FOUND, rt.SINGULAR, rt.BAD_ARGUMENT,
                rt.NO_CONVERGENCE)


def test_mrp_many_batch_and_loop(clib):
    """mrp_many (lockstep batch and loop) record by record against the C mrp: every case of
    test_mrp, in groups of one params vector and radius."""
    rng = np.random.default_rng(3)
    diff, statuses = Diff(), []
    groups = {}
    for case in _mrp_cases(rng):
        groups.setdefault((tuple(case[3]), case[5]), []).append(case)
    for (p, radius), cases in groups.items():
        S, K, T, G = ([c[0] for c in cases], [c[1] for c in cases], [c[2] for c in cases],
                      [c[4] for c in cases])
        ref = [clib.mrp(s, k, th, list(p), g, radius) for s, k, th, g in zip(S, K, T, G)]
        for name, model in (("batch", BATCH), ("loop", LOOP)):
            out = rt.mrp_many(model, S, K, T, list(p), G, radius)
            statuses += out.status.tolist()
            for j, c in enumerate(ref):
                diff.cases += 1
                what = f"mrp_many {name} {p} {radius} {j}"
                diff.equal(f"{what} status", (c[3], c[4]), (out.status[j], out.iterations[j]))
                for field, cv, pv in zip(("x", "theta", "sens"), c[:3], out[:3]):
                    diff.close(f"{what} {field}", cv, pv[j])
    diff.check()
    _status_mix(statuses, rt.OK, rt.MRP_NOT_FOUND, rt.SINGULAR, rt.BAD_ARGUMENT,
                rt.NO_CONVERGENCE)


# ---------------------------------------------------------------- curves, pose fit


def test_trace_project_tangent(clib):
    rng = np.random.default_rng(4)
    diff, statuses = Diff(), []
    cases = []
    for _ in range(120):
        p = _params(rng)
        s = int(rng.integers(6))
        R = rng.uniform(0.05, 1.0)
        th = [NAN, NAN, NAN]
        th[toy.SCHEMES[s].locked[0]] = R
        start = np.array(_on_circle(rng, s, R, p)) + rng.normal(0.0, 0.05, 2)
        cases.append((s, th, p, start.tolist(), rng.uniform(0.001, 0.3),
                      int(rng.integers(0, 40)), int(rng.choice([1, -1]))))
    p, th, g = [0.5, 0.4], [0.8, 0.0, 0.0], [0.25, 0.25]
    cases += [
        (0, th, p, g, 0.01, 20, 1), (0, th, p, [NAN, 0.0], 0.01, 20, 1),
        (0, th, p, g, INF, 20, 1), (0, th, p, g, 0.0, 20, 1), (0, th, p, g, NAN, 20, 1),
        (0, th, p, g, 0.01, -1, 1), (0, th, p, g, 0.01, 20, 0), (0, th, p, g, 0.01, 20, 2),
        (-1, th, p, g, 0.01, 20, 1), (6, th, p, g, 0.01, 20, 1), (0, [NAN, 0, 0], p, g, 0.01, 5, 1),
        (0, th, [NAN, 0.4], g, 0.01, 5, 1), (0, th, p, g, 0.01, 0, -1),
        (0, [0.0, 0, 0], p, g, 0.01, 5, 1),  # a point circle: the projection stalls
        (0, [1e-160, 0, 0], p, g, 0.01, 5, 1), (0, th, p, [0.0, 0.0], 0.01, 5, 1),
        (0, th, p, g, 1.0, 10, 1), (0, th, p, g, 50.0, 10, 1), (0, [1e200, 0, 0], p, g, 0.1, 5, 1),
        (0, th, p, g, 1e308, 3, 1), (0, th, p, g, 1e300, 3, -1),  # the predictor overflows
        (0, th, [1e300, 1e300], g, 0.01, 3, 1), (2, [0, 0.3, 0], [1e300, 0.4], g, 0.01, 3, 1),
    ]
    # onto a point circle the projection halves |x| each step: 30 steps reach the tolerance
    # 1e-14 from |x| up to ~1e-5 only
    cases += [(0, [0.0, 0, 0], p, [s0, 0.5 * s0], 0.01, 0, 1)
              for s0 in np.geomspace(1e-6, 1e-3, 13)]
    for j, (s, th, p, start, step, n, direction) in enumerate(cases):
        diff.cases += 1
        pc, sc = clib.trace(s, th, p, start, step, n, direction)
        pp, sp = rt.trace(BATCH, s, th, p, start, step, n, direction)
        statuses.append(sp)
        diff.equal(f"trace {j} status", sc, sp)
        diff.close(f"trace {j} poses", pc, pp)
        if 0 <= s < 6 and all(map(math.isfinite, start)):
            locked = toy.SCHEMES[s].locked
            thf = [0.0 if math.isnan(v) else v for v in th]
            xc, sc = clib.project(locked, thf, p, start)
            xp, sp = rt.project(BATCH, locked, thf, p, start)
            diff.equal(f"project {j} status", sc, sp)
            diff.close(f"project {j} x", xc, xp)
            prev = rng.standard_normal(2).tolist()
            for pr in (None, prev):
                tc, sc = clib.tangent(locked, thf, p, start, pr)
                tp, sp = rt.tangent(BATCH, locked, thf, p, start, pr)
                diff.equal(f"tangent {j} status", sc, sp)
                diff.close(f"tangent {j} t", tc, tp)
    diff.check()
    _status_mix(statuses, rt.OK, rt.BAD_ARGUMENT, rt.NO_CONVERGENCE)


def test_fit_pose_and_fit_from(clib):
    rng = np.random.default_rng(5)
    diff, statuses = Diff(), []
    cases = []
    for _ in range(150):
        p = _params(rng)
        P = rng.uniform(-1.0, 1.0, 2)
        th = np.array(toy.ik(P.tolist(), p)) + rng.normal(0.0, float(rng.choice([0, 1e-3])), 3)
        cases.append((th.tolist(), p, (P + rng.normal(0.0, 0.5, 2)).tolist()))
    p = [0.5, 0.4]
    cases += [([NAN, 0.3, 0.3], p, [0.2, 0.1]), ([0.3, 0.3, 0.3], [NAN, 0.4], [0.2, 0.1]),
              ([0.3, 0.3, 0.3], p, [0.0, 0.0]), ([0.0, 0.5, 0.4], p, [0.0, 0.0]),
              ([1e200, 1e200, 1e200], p, [0.2, 0.1]), ([0.3, 0.3, 0.3], p, [INF, 0.1])]
    for j, (th, p, guess) in enumerate(cases):
        diff.cases += 1
        xc, sc = clib.fit_pose(th, p, guess)
        xp, sp = rt.fit_pose(BATCH, th, p, guess)
        statuses.append(sp)
        diff.equal(f"fit_pose {j} status", sc, sp)
        diff.close(f"fit_pose {j} x", xc, xp)
        for max_iter in (0, 1, 3, 8):
            xc, sc = clib.fit_from(th, p, guess, max_iter)
            xp, sp = rt.fit_from(BATCH, th, p, guess, max_iter)
            diff.equal(f"fit_from {j}/{max_iter} status", sc, sp)
            diff.close(f"fit_from {j}/{max_iter} x", xc, xp)
    # the batch fit (as the calibration screens records) against the C, record by record
    T = [c[0] for c in cases]
    for model in (BATCH, LOOP):
        X, S = rt.fit_pose_many(model, T, [0.5, 0.4], toy.HOME)
        for j, th in enumerate(T):
            xc, sc = clib.fit_pose(th, [0.5, 0.4], toy.HOME)
            diff.equal(f"fit_pose_many {j} status", sc, S[j])
            diff.close(f"fit_pose_many {j} x", xc, X[j])
    diff.check()
    _status_mix(statuses, rt.OK, rt.NO_CONVERGENCE)


# ---------------------------------------------------------------- calibration


def mrp_readings(scheme, R, truth, sign=1.0):
    """All three readings at the MRP of SCHEMES[scheme] with its locked leg at R (closed form):
    the point where the locked circle crosses the line of the indicator."""
    a, b = truth
    h = math.hypot(a, b)
    P = {0: (sign * R, 0.0), 1: (0.0, sign * R), 2: (a + sign * R, 0.0),
         3: (a - sign * R * a / h, sign * R * b / h), 4: (0.0, b + sign * R),
         5: (sign * R * a / h, b - sign * R * b / h)}[scheme]
    return toy.ik(list(P), list(truth))


def _records(rng, truth, n, schemes, noise):
    S, R = [], []
    for _ in range(n):
        s = int(rng.choice(schemes))
        th = np.array(mrp_readings(s, rng.uniform(0.4, 1.1), truth, rng.choice([1.0, -1.0])))
        S.append(s)
        R.append((th + rng.normal(0.0, noise, 3)).tolist())
    return S, [0] * n, R


def _calibration_cases(rng):
    cases = []
    for _ in range(30):
        truth = _params(rng)
        n = int(rng.integers(2, 14))
        S, K, R = _records(rng, truth, n, list(range(6)), float(rng.choice([0.0, 1e-5, 1e-3])))
        weights = None if rng.random() < 0.5 else rng.uniform(0.5, 2.0, n).tolist()
        cal = [[True, True], [True, False], [False, True]][int(rng.integers(3))]
        p0 = (np.array(truth) + rng.normal(0.0, 0.03, 2)).tolist()
        cases.append((S, K, R, weights, cal, bool(rng.random() < 0.5), p0,
                      int(rng.choice([0, 1, 2, 20]))))
    truth, p0 = [0.52, 0.37], [0.5, 0.4]
    S, K, R = _records(rng, truth, 8, [0, 1], 0.0)
    S1, K1, R1 = _records(rng, truth, 6, [0, 2], 1e-4)  # leg 1 only: b is not identified
    nan_r = [r[:] for r in R]
    nan_r[2][1] = NAN
    far = [r[:] for r in R]
    far[3] = [0.8, 5.0, 0.1]  # no model MRP near these readings
    bad_s = S[:]
    bad_s[1] = 9
    outside = [r[:] for r in R]
    outside[4][2] = 2.5  # toy strokes [0, 2]
    mirror = [r[:] for r in R]
    mirror[5][0] = -0.0  # inside the stroke, but dg_0/dtheta_0 = -2 theta_0 is not < 0
    cases += [
        (S, K, R, None, [True, True], False, p0, 20),
        (S, K, nan_r, None, [True, True], False, p0, 20),  # one NaN record excluded
        (S, K, far, None, [True, True], True, p0, 20),
        (bad_s, K, R, None, [True, True], False, p0, 20),  # a bad scheme index in one record
        (S, [0, 1] + K[2:], R, None, [True, True], False, p0, 20),  # a bad passive index
        (S1, K1, R1, None, [True, True], False, p0, 20),  # rank deficient
        (S1, K1, R1, None, [True, False], True, p0, 20),
        (S, K, R, [1.0, 0.0] + [1.0] * 6, [True, True], False, p0, 20),  # weight 0: excluded
        (S, K, R, [1.0, -1.0] + [1.0] * 6, [True, True], False, p0, 20),
        (S, K, R, [INF] + [1.0] * 7, [True, True], False, p0, 20),
        (S, K, R, [NAN] + [1.0] * 7, [True, True], False, p0, 20),
        (S, K, [[NAN, 0.0, 0.0]] * 8, None, [True, True], False, p0, 20),  # no records left
        ([], [], [], None, [True, True], False, p0, 20),  # n = 0
        (S, K, R, None, [True, True], False, p0, -1),  # bad max_iter
        (S, K, R, None, [True, True], False, p0, rt.MAX_ITER_LIMIT + 1),
        (S, K, R, None, [True, True], False, [NAN, 0.4], 20),  # non-finite params0
        (S, K, R, None, [False, False], False, p0, 20),  # nothing to calibrate
        (S, K, R, None, [True, True], False, p0, 0),  # no iteration: estimate = params0
        (S, K, R, None, [True, True], True, [0.3, 0.6], 1),  # stops before convergence
        (S[:1], K[:1], R[:1], None, [True, True], False, p0, 20),  # fewer residuals than params
        (S, K, outside, None, [True, True], False, p0, 20),  # a reading outside its stroke
        (S, K, mirror, None, [True, True], True, p0, 20),  # a negative reading (mirror branch)
        (S, K, R, [5e-324] * 8, [True, True], False, p0, 20),  # relative weights: the
        (S, K, R, [1e308] * 8, [True, True], True, p0, 20),  # unweighted estimate
    ]
    # the rank threshold 1e-9: three scheme-3 records (sensitivities along (a, b)) and one of
    # scheme 0 (along a) whose weight w makes the scaled columns nearly parallel (~sqrt(w))
    S3 = [3, 3, 3, 0]
    R3 = [mrp_readings(s, r, [0.5, 0.4]) for s, r in zip(S3, (0.3, 0.5, 0.7, 0.8))]
    cases += [(S3, [0] * 4, R3, [1.0, 1.0, 1.0, w], [True, True], False, [0.51, 0.39], 20)
              for w in np.geomspace(1e-22, 1e-10, 13)]
    # far starts on the nonlinear schemes: rejected Gauss-Newton steps, Levenberg-Marquardt
    for _ in range(24):
        truth = _params(rng)
        S, K, R = _records(rng, truth, int(rng.integers(3, 10)), [2, 3, 4, 5],
                           float(rng.choice([1e-4, 1e-3])))
        p0 = (np.array(truth) + rng.normal(0.0, 0.15, 2)).tolist()
        cases.append((S, K, R, None, [True, True], bool(rng.random() < 0.5), p0, 20))
    return cases


FIELDS = ("params", "sigma", "residuals", "history", "condition", "rms_first", "rms_last",
          "null_vector")
INT_FIELDS = ("status", "record_status", "iterations", "rank", "records_used", "lost_record",
              "lost_status")


def test_calibrate(clib):
    rng = np.random.default_rng(6)
    diff, statuses = Diff(), []
    for j, (S, K, R, w, cal, ud, p0, max_iter) in enumerate(_calibration_cases(rng)):
        c = clib.calibrate(S, K, R, w, cal, ud, p0, max_iter)
        for model in (BATCH, LOOP):
            diff.cases += 1
            py = rt.calibrate(model, S, K, R, w, cal, ud, p0, max_iter)._asdict()
            statuses.append(py["status"])
            for f in INT_FIELDS:
                diff.equal(f"calibrate {j} {f}", c[f], py[f])
            for f in FIELDS:
                diff.close(f"calibrate {j} {f}", c[f], py[f])
    diff.check()
    _status_mix(statuses, rt.OK, rt.RANK_DEFICIENT, rt.NO_CONVERGENCE, rt.NO_RECORDS,
                rt.BAD_ARGUMENT)


def test_record_codes(clib):
    """The screening codes of both runtimes (NaN reading -> 1001, outside stroke -> 2000 + i,
    bad weight, bad scheme), their texts, and relative weights: all-equal weights of 5e-324 or
    1e308 give the unweighted estimate bit for bit, in C and in Python."""
    truth, p0 = [0.52, 0.37], [0.5, 0.4]
    S, K, R = _records(np.random.default_rng(8), truth, 8, [0, 1], 0.0)
    R[2][1], R[4][2], R[6][0] = NAN, 2.5, -0.0
    w = [1.0] * 8
    w[3] = 0.0
    S[7] = 9
    want = [rt.OK, rt.OK, rt.RECORD_NOT_FINITE + 1, rt.RECORD_BAD_WEIGHT,
            rt.RECORD_OUTSIDE_STROKE + 2, rt.OK, rt.RECORD_NEGATIVE_LENGTH + 0,
            rt.RECORD_BAD_SCHEME]
    c = clib.calibrate(S, K, R, w, [True, True], False, p0, 20)
    assert c["record_status"].tolist() == want
    for model in (BATCH, LOOP):
        py = rt.calibrate(model, S, K, R, w, [True, True], False, p0, 20)
        assert py.record_status.tolist() == want
        assert rt.screen_records(model, S, K, R, w, p0).tolist() == want
    S, K, R = _records(np.random.default_rng(9), truth, 8, [0, 1, 2, 3], 1e-4)
    ref = rt.calibrate(BATCH, S, K, R, None, [True, True], True, p0, 20)
    assert clib.calibrate(S, K, R, None, [True, True], True, p0, 20)["params"].tolist() \
        == ref.params.tolist()
    for weight in (5e-324, 1e308):
        c = clib.calibrate(S, K, R, [weight] * 8, [True, True], True, p0, 20)
        assert c["params"].tolist() == ref.params.tolist()
        assert np.array_equal(c["residuals"], ref.residuals)
        for model in (BATCH, LOOP):
            py = rt.calibrate(model, S, K, R, [weight] * 8, [True, True], True, p0, 20)
            assert py.status == c["status"] == ref.status
            assert py.params.tolist() == ref.params.tolist()
            assert np.array_equal(py.residuals, ref.residuals)
    clib.lib.toy_record_reason.restype = ctypes.c_char_p
    clib.lib.toy_record_reason.argtypes = [ctypes.c_int]
    for code in (-1, 0, 1, 2, 4, 7, 15, 16, 17, 999, 1000, 1002, 2001, 3000, 4002, 5000, 99999):
        assert clib.lib.toy_record_reason(code).decode() == rt.record_reason(code), code


def test_statuses_and_names(clib):
    for status in range(-1, 9):
        assert clib.status_name(status) == rt.status_name(status)
    header = (ROOT / "mrpgen" / "runtime" / "c" / "mrp_runtime.h").read_text()
    for name, value in rt.STATUS.items():
        assert f"#define MRP_{value.upper()} {name}" in header
        assert getattr(rt, value.upper()) == name
    assert f"#define MRP_FK_MAX_ITER {rt.FK_MAX_ITER}" in header
    assert f"#define MRP_MAX_ITER_LIMIT {rt.MAX_ITER_LIMIT}" in header


# ---------------------------------------------------------------- an orientation coordinate

ANGLE = {"batch": toy.model(batch=True, ORIENTATION=1), "loop": toy.model(ORIENTATION=1)}


@pytest.fixture(scope="module")
def clib_angle(clib):
    return CRuntime(clib.path, "angle")


def test_orientation_starts_and_wrap(clib_angle):
    """The toy's descriptor with ORIENTATION 1 (y taken for an angle; toy_angle_model in C):
    fit_pose then runs six starts (ties within 1e-9 keep the first) and wraps y near the guess,
    alone, batched and in the calibration's screening."""
    rng = np.random.default_rng(7)
    diff, statuses = Diff(), []
    cases = []
    for _ in range(80):
        p = _params(rng)
        P = rng.uniform(-1.0, 1.0, 2)
        th = np.array(toy.ik(P.tolist(), p)) + rng.normal(0.0, float(rng.choice([0, 1e-3])), 3)
        cases.append((th.tolist(), p, (P + rng.normal(0.0, 2.0, 2)).tolist()))
    cases += [([NAN, 0.3, 0.3], [0.5, 0.4], [0.2, 0.1]), ([0.3, 0.3, 0.3], [0.5, 0.4], [0.0, 40.0])]
    for j, (th, p, guess) in enumerate(cases):
        diff.cases += 1
        xc, sc = clib_angle.fit_pose(th, p, guess)
        xp, sp = rt.fit_pose(ANGLE["loop"], th, p, guess)
        statuses.append(sp)
        diff.equal(f"fit_pose {j} status", sc, sp)
        diff.close(f"fit_pose {j} x", xc, xp)
    T = [c[0] for c in cases]
    for name, model in ANGLE.items():
        X, S = rt.fit_pose_many(model, T, [0.5, 0.4], [0.3, -7.0])
        for j, th in enumerate(T):
            xc, sc = clib_angle.fit_pose(th, [0.5, 0.4], [0.3, -7.0])
            diff.equal(f"fit_pose_many {name} {j} status", sc, S[j])
            diff.close(f"fit_pose_many {name} {j} x", xc, X[j])
    for j, (S, K, R, w, cal, ud, p0, max_iter) in enumerate(_calibration_cases(rng)[:30]):
        c = clib_angle.calibrate(S, K, R, w, cal, ud, p0, max_iter)
        for model in ANGLE.values():
            diff.cases += 1
            py = rt.calibrate(model, S, K, R, w, cal, ud, p0, max_iter)._asdict()
            for f in INT_FIELDS:
                diff.equal(f"calibrate {j} {f}", c[f], py[f])
            for f in FIELDS:
                diff.close(f"calibrate {j} {f}", c[f], py[f])
    diff.check()
    _status_mix(statuses, rt.OK, rt.NO_CONVERGENCE)


# ---------------------------------------------------------------- kernels that give nan

NAN_TOY = toy.model(batch=False, closure_and_jacobian=toy.nan_closure_and_jacobian)


@pytest.fixture(scope="module")
def clib_nan(clib):
    return CRuntime(clib.path, "nan")


def test_nan_kernels(clib_nan):
    """A closure kernel that gives nan (toy_nan_*: for a negative reading): fk, mrp, trace and
    fit_pose fail alike in both runtimes (never OK with a nan pose)."""
    diff = Diff()
    p, g = [0.5, 0.4], [0.25, 0.25]
    for th, sel in [([0.3, 0.3, -0.3], (0, 1)), ([0.3, -0.3, 0.3], (0, 2)),
                    ([-0.3, 0.3, 0.3], (0, 1))]:  # the last: a nan residual of a selected leg
        diff.cases += 1
        xc, sc, ic = clib_nan.fk(th, sel, p, g)
        xp, sp, ip = rt.fk(NAN_TOY, th, sel, p, g)
        diff.equal(f"fk {sel} status", (sc, ic), (sp, ip))
        diff.close(f"fk {sel} x", xc, xp)
    for th in ([-0.8, 0.0, 0.0], [0.8, -1.0, 0.0]):
        diff.cases += 1
        c = clib_nan.mrp(0, 0, th, p, [0.75, 0.1], 0.25)
        py = rt.mrp(NAN_TOY, 0, 0, th, p, [0.75, 0.1], 0.25)
        diff.equal(f"mrp {th} status", c[3:], (py.status, py.iterations))
        for name, cv, pv in zip(("x", "theta", "sens"), c[:3], py[:3]):
            diff.close(f"mrp {th} {name}", cv, pv)
    for n in (0, 1, 5):
        diff.cases += 1
        pc, sc = clib_nan.trace(0, [-0.8, 0.0, 0.0], p, g, 0.01, n, 1)
        pp, sp = rt.trace(NAN_TOY, 0, [-0.8, 0.0, 0.0], p, g, 0.01, n, 1)
        diff.equal(f"trace {n} status", sc, sp)
        diff.close(f"trace {n} poses", pc, pp)
    for th in ([-0.3, 0.3, 0.3], [0.3, 0.3, -0.1]):
        diff.cases += 1
        xc, sc = clib_nan.fit_pose(th, p, toy.HOME)
        xp, sp = rt.fit_pose(NAN_TOY, th, p, toy.HOME)
        diff.equal(f"fit_pose {th} status", sc, sp)
        diff.close(f"fit_pose {th} x", xc, xp)
    diff.check()
