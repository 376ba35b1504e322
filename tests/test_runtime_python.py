"""The Python runtime (mrpgen/runtime/python/mrp_runtime.py) on its own, through the closed-form
toy model of tests/runtime/toy_model.py (the port of toy_model.h): the checks of toy_test.c
(fold problems, every failure status, linear-algebra edge cases) and the Python side: the batch
kernels give the same results as the loops, inputs of the wrong size raise, no import of mrpgen,
never OK with a non-finite output."""

from __future__ import annotations

import ast
import importlib.util
import math
import sys
import time

import numpy as np
import pytest
from conftest import ROOT

RUNTIME = ROOT / "mrpgen" / "runtime" / "python" / "mrp_runtime.py"


def _import(name, path):
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


rt = _import("mrp_runtime", RUNTIME)
toy = _import("toy_model", ROOT / "tests" / "runtime" / "toy_model.py")

NAN, INF = math.nan, math.inf
MODELS = {"batch": toy.model(batch=True), "loop": toy.model(batch=False)}
TOY = MODELS["loop"]
P = [0.5, 0.4]


def near(a, b, tol):
    return np.all(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)) <= tol)


# ---------------------------------------------------------------- module


def test_self_contained_numpy_and_stdlib_only():
    tree = ast.parse(RUNTIME.read_text())
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "relative import"
            roots.add(node.module.split(".")[0])
    assert roots <= {"__future__", "math", "operator", "typing", "numpy"}, roots


def test_statuses():
    header = (ROOT / "mrpgen" / "runtime" / "c" / "mrp_runtime.h").read_text()
    names = ["OK", "NO_CONVERGENCE", "SINGULAR", "BAD_ARGUMENT", "MRP_NOT_FOUND",
             "RANK_DEFICIENT", "NO_RECORDS", "OUTSIDE_STROKE", "UNREACHABLE"]
    for number, name in enumerate(names):
        assert getattr(rt, name) == number
        assert f"#define MRP_{name} {number}" in header
        assert rt.STATUS[number] == name.lower() == rt.status_name(number)
    assert rt.status_name(9) == rt.status_name(-1) == "unknown"
    assert rt.Scheme((0,), 2, (1,), (0,), 1).label == ""


def test_model_must_be_square():
    with pytest.raises(ValueError, match="DOF"):
        rt.fk(toy.model(NPOSE=3), [1, 1, 1], [0, 1], P, [0, 0, 0])


# ---------------------------------------------------------------- linear algebra


def test_linear_algebra():
    a = [[4, 1, 0], [1, 3, 1], [0, 1, 2]]
    x, status = rt.solve(a, [5, 5, 3])
    assert status == rt.OK and near(x, [1, 1, 1], 1e-15)
    assert rt.solve([[1, 2], [2, 4]], [1, 1])[1] == rt.SINGULAR  # rank deficient
    assert rt.solve([[1, 1], [1, 1 + 1e-15]], [1, 2])[1] == rt.SINGULAR  # ill-conditioned
    x, status = rt.solve([[1, 0], [0, NAN]], [1, 1])
    assert status == rt.SINGULAR and np.isnan(x).all()
    assert rt.solve([[INF, 0], [0, 1]], [1, 1])[1] == rt.SINGULAR
    assert rt.solve(np.zeros((2, 2)), [1, 1])[1] == rt.SINGULAR
    x, status = rt.solve(np.zeros((0, 0)), np.zeros(0))
    assert status == rt.OK and x.shape == (0,)
    assert rt.det([[2, 0, 0], [0, 3, 0], [0, 0, 4]]) == 24.0
    assert rt.det([[0, 1], [1, 0]]) == -1.0
    assert rt.det([[1, 2], [2, 4]]) == 0.0
    assert rt.det(np.zeros((0, 0))) == 1.0
    sv, V, AV = rt.jacobi_svd([[3, 0], [0, 2], [0, 0]])
    assert near(sorted(sv), [2, 3], 1e-15)


def test_pivot_threshold():
    # pivot d relative to the largest entry 1: SINGULAR from 1e-13 down
    for d, status in [(2e-13, rt.OK), (1e-13, rt.SINGULAR), (5e-14, rt.SINGULAR)]:
        a = [[1, 0, 0], [0, d, 0], [0, 0, 1]]
        assert rt.solve(a, [1, 1, 1])[1] == status, d


def test_linear_algebra_against_numpy():
    rng = np.random.default_rng(7)
    for n in range(1, 7):
        for _ in range(10):
            a = rng.standard_normal((n, n))
            b = rng.standard_normal((n, 3))
            a0, b0 = a.copy(), b.copy()
            x, status = rt.solve(a, b)
            assert status == rt.OK and near(x, np.linalg.solve(a, b),
                                            1e-10 * np.linalg.cond(a))
            assert np.array_equal(a, a0) and np.array_equal(b, b0)  # inputs untouched
            assert near(rt.solve(a, b[:, 0])[0], x[:, 0], 0.0)  # one right-hand side alike
            assert abs(rt.det(a) - np.linalg.det(a)) <= 1e-12 * max(1.0, abs(np.linalg.det(a)))
            rows = n + int(rng.integers(0, 5))
            m = rng.standard_normal((rows, n))
            sv, V, AV = rt.jacobi_svd(m)
            assert near(np.sort(sv)[::-1], np.linalg.svd(m, compute_uv=False), 1e-12)
            assert near(V.T @ V, np.eye(n), 1e-13) and near(m @ V, AV, 1e-13)
    # rank deficient: a zero singular value, and the null vector in V
    m = rng.standard_normal((6, 3))
    m[:, 2] = m[:, 0] - 2 * m[:, 1]
    sv, V, _ = rt.jacobi_svd(m)
    j = int(np.argmin(sv))
    assert sv[j] <= 1e-14 * sv.max() and near(m @ V[:, j], 0, 1e-14)


def test_shapes_are_checked():
    with pytest.raises(ValueError):
        rt.solve([[1, 2]], [1])
    with pytest.raises(ValueError):
        rt.det([[1, 2]])
    with pytest.raises(ValueError):
        rt.mrp(TOY, 0, 0, [0.8, 0.0], P, [0.75, 0.1])  # M readings
    with pytest.raises(ValueError):
        rt.fk(TOY, [0.3, 0.3, 0.3], [0], P, [0.25, 0.25])  # DOF legs
    with pytest.raises(ValueError):
        rt.calibrate(TOY, [0], [0], [[0.8, 0.3, 0.9]], weights=[1.0, 1.0])
    with pytest.raises(ValueError, match="batch"):
        rt.mrp_many(TOY, [0], [0], [[0.8, 0, 0]], P, [[0.75, 0.1]], batch=True)


# ---------------------------------------------------------------- motion reversal points


@pytest.mark.parametrize("name", MODELS)
def test_mrp_closed_form(name):
    model = MODELS[name]
    theta = [0.8, 0.0, 0.0]
    # closest MRP of leg 1: P = (R, 0), theta1 = R - a, d theta1 / da = -1
    res = rt.mrp(model, 0, 0, theta, P, [0.75, 0.1], 0.25)
    assert res.status == rt.OK and res.iterations > 0
    assert near(res.x, [0.8, 0.0], 1e-14)
    assert near(res.theta, [0.8, 0.3, math.sqrt(0.64 + 0.16)], 1e-14)
    assert near(res.dtheta_dparams, [[0, 0], [-1, 0], [0, 0.4 / math.sqrt(0.8)]], 1e-12)
    # farthest MRP: theta1 = R + a, d theta1 / da = +1
    res = rt.mrp(model, 0, 0, theta, P, [-0.75, 0.1], 1.0)
    assert res.status == rt.OK
    assert near(res.theta[1], 1.3, 1e-14) and near(res.dtheta_dparams[1], [1, 0], 1e-12)
    # scheme 1: the MRP of leg 2 at (0, R), theta2 = R - b
    res = rt.mrp(model, 1, 0, theta, P, [0.1, 0.7], 0.25)
    assert res.status == rt.OK and near(res.theta[2], 0.4, 1e-14)
    assert near(res.dtheta_dparams[2], [0, -1], 1e-12)
    assert near(res.theta[1], math.sqrt(0.64 + 0.25), 1e-14)
    assert near(res.dtheta_dparams[1], [0.5 / math.sqrt(0.89), 0], 1e-12)
    # the batch entry point gives the same, bit for bit
    many = rt.mrp_many(model, [0, 0, 1], [0, 0, 0], [theta] * 3, P,
                       [[0.75, 0.1], [-0.75, 0.1], [0.1, 0.7]], 0.25)
    one = rt.mrp(model, 0, 0, theta, P, [0.75, 0.1], 0.25)
    assert np.array_equal(many.x[0], one.x) and np.array_equal(many.theta[0], one.theta)
    assert np.array_equal(many.dtheta_dparams[0], one.dtheta_dparams)
    assert many.status.tolist() == [rt.OK] * 3


def _all_nan(res):
    return all(np.isnan(v).all() for v in (res.x, res.theta, res.dtheta_dparams))


def test_mrp_failures():
    theta, near_, p = [0.8, 0.0, 0.0], [0.75, 0.1], P
    # leaves the ball of the radius around the guess
    res = rt.mrp(TOY, 0, 0, theta, p, [0.1, 0.79], 0.05)
    assert res.status == rt.MRP_NOT_FOUND and _all_nan(res)
    # driver singular at the MRP: with b = 0 leg 2 coincides with leg 0
    res = rt.mrp(TOY, 0, 0, theta, [0.5, 0.0], near_, 0.25)
    assert res.status == rt.SINGULAR and _all_nan(res)
    # the Newton system is singular at the centre of the circle
    assert rt.mrp(TOY, 0, 0, theta, p, [0.0, 0.0], 0.25).status == rt.SINGULAR
    # overflow: the Newton step turns nan (SINGULAR, as in the C: the nan iterate 'converges'
    # and fails the driver test)
    res = rt.mrp(TOY, 0, 0, [1e200, 0, 0], p, near_, 0.25)
    assert res.status != rt.OK and _all_nan(res)
    # a point circle: Newton converges linearly and runs out of iterations
    res = rt.mrp(TOY, 0, 0, [0.0, 0, 0], p, [1e3, 0.5], 1e4)
    assert res.status == rt.NO_CONVERGENCE and res.iterations == rt.FK_MAX_ITER
    bad = [(0, 0, [NAN, 0, 0], p, near_, 0.25), (0, 0, theta, [0.5, INF], near_, 0.25),
           (0, 0, theta, p, [NAN, 0], 0.25), (-1, 0, theta, p, near_, 0.25),
           (6, 0, theta, p, near_, 0.25), (0, 1, theta, p, near_, 0.25),
           (0, -1, theta, p, near_, 0.25), (0.5, 0, theta, p, near_, 0.25),
           (0, 0, theta, p, near_, 0.0), (0, 0, theta, p, near_, -1.0),
           (0, 0, theta, p, near_, INF), (0, 0, theta, p, near_, NAN)]
    for args in bad:
        res = rt.mrp(TOY, *args)
        assert res.status == rt.BAD_ARGUMENT and res.iterations == 0 and _all_nan(res), args
    # readings other than the locked ones are not read
    assert rt.mrp(TOY, 0, 0, [0.8, NAN, INF], p, near_, 0.25).status == rt.OK


# ---------------------------------------------------------------- fk, trace, fit


def test_fk():
    th = toy.ik([0.3, 0.2], P)
    x, status, it = rt.fk(TOY, th, [0, 1], P, [0.25, 0.25])
    assert status == rt.OK and near(x, [0.3, 0.2], 1e-14) and 0 < it < rt.FK_MAX_ITER
    for sel in ([1, 1], [0, 3], [-1, 0]):
        res = rt.fk(TOY, th, sel, P, [0.25, 0.25])
        assert res.status == rt.BAD_ARGUMENT and res.iterations == 0 and np.isnan(res.x).all()
    for args in ([NAN, th[1], th[2]], P, [0.25, 0.25]), (th, [0.5, NAN], [0.25, 0.25]), \
            (th, P, [INF, 0.25]):
        assert rt.fk(TOY, args[0], [0, 1], *args[1:]).status == rt.BAD_ARGUMENT
    # legs 0 and 1 collinear on the x axis
    assert rt.fk(TOY, [0.25, 0.25, 0.0], [0, 1], P, [0.25, 0.0]).status == rt.SINGULAR
    # circles that do not meet
    assert rt.fk(TOY, [0.1, 0.1, 0.1], [0, 1], P, [0.25, 0.25]).status != rt.OK


def test_fk_never_ok_with_nan():
    """A kernel nan in one residual: the step's max skips nan, the iterate must be checked."""
    nan_toy = toy.model(batch=False, closure_and_jacobian=toy.nan_closure_and_jacobian)
    x, status, it = rt.fk(nan_toy, [-0.3, 0.3, 0.3], [0, 1], P, [0.25, 0.25])
    assert status == rt.NO_CONVERGENCE and np.isnan(x).all()


def test_trace_circle():
    theta = [0.8, 0.0, 0.0]
    poses, status = rt.trace(TOY, 0, theta, P, [0.25, 0.25], 0.01, 20, 1)
    assert status == rt.OK and poses.shape == (21, 2)
    assert near(np.hypot(*poses.T), 0.8, 1e-13)
    assert near(np.hypot(*np.diff(poses, axis=0).T), 0.01, 1e-4)
    back, status = rt.trace(TOY, 0, theta, P, [0.25, 0.25], 0.01, 20, -1)
    assert status == rt.OK and np.array_equal(back[0], poses[0])
    (u0, u1), (v0, v1) = poses[1] - poses[0], back[1] - back[0]
    assert u0 * v0 + u1 * v1 < 0 and abs(u0 * v1 - u1 * v0) < 2e-6  # opposite ways
    poses, status = rt.trace(TOY, 0, theta, P, [0.25, 0.25], 0.01, 0, 1)
    assert status == rt.OK and poses.shape == (1, 2)
    bad = [(0, theta, P, [NAN, 0], 0.01, 20, 1), (0, theta, P, [0.25, 0.25], INF, 20, 1),
           (0, theta, P, [0.25, 0.25], 0.0, 20, 1), (0, theta, P, [0.25, 0.25], 0.01, -1, 1),
           (0, theta, P, [0.25, 0.25], 0.01, 20, 0), (0, theta, P, [0.25, 0.25], 0.01, 2.5, 1),
           (6, theta, P, [0.25, 0.25], 0.01, 20, 1), (0, [NAN, 0, 0], P, [0.25, 0.25], 0.01, 20, 1),
           (0, theta, [0.5, NAN], [0.25, 0.25], 0.01, 20, 1)]
    for args in bad:
        poses, status = rt.trace(TOY, *args)
        assert status == rt.BAD_ARGUMENT and poses.shape == (0, 2), args
    # a point circle: the projection does not converge
    assert rt.trace(TOY, 0, [0.0, 0, 0], P, [0.25, 0.25], 0.01, 5, 1).status == rt.NO_CONVERGENCE
    t, status = rt.tangent(TOY, [0], theta, P, [0.8, 0.0], prev=[0.0, -1.0])
    assert status == rt.OK and near(t, [0.0, -1.0], 1e-15)
    x, status = rt.project(TOY, [0], theta, P, [0.4, 0.3])
    assert status == rt.OK and near(np.hypot(*x), 0.8, 1e-15)


def test_trace_never_ok_with_nan():
    """A kernel nan with a Jacobian that does not see it: the projection 'converges' on nan
    (the step's max skips nan), the tangent is regular; the trace must not return OK."""
    def closure(x, theta, p):
        return [NAN, 0.0, 0.0], [1.0, 0.0, 0.0, 1.0, 1.0, 1.0]

    model = toy.model(batch=False, closure_and_jacobian=closure)
    for n_steps in (0, 3):
        poses, status = rt.trace(model, 0, [0.8, 0, 0], P, [0.25, 0.25], 0.01, n_steps, 1)
        assert status == rt.NO_CONVERGENCE and poses.shape == (0, 2)
    # a predictor that overflows (step 1e308)
    poses, status = rt.trace(TOY, 0, [0.8, 0, 0], P, [0.25, 0.25], 1e308, 3, 1)
    assert status == rt.NO_CONVERGENCE and np.isfinite(poses).all() and len(poses) == 1


def test_fit_pose():
    th = toy.ik([0.3, 0.2], P)
    x, status = rt.fit_pose(TOY, th, P, [0.25, 0.25])
    assert status == rt.OK and near(x, [0.3, 0.2], 1e-12)
    x, status = rt.fit_pose(TOY, [NAN, 0.3, 0.3], P, [0.25, 0.25])
    assert status == rt.NO_CONVERGENCE and np.array_equal(x, [0.25, 0.25])  # the guess back
    x, status = rt.fit_from(TOY, th, P, [0.25, 0.25], 20)
    assert status == rt.OK and near(x, [0.3, 0.2], 1e-8)
    assert rt.fit_from(TOY, th, P, [0.25, 0.25], 0)[1] == rt.NO_CONVERGENCE
    rng = np.random.default_rng(8)
    T = [toy.ik(rng.uniform(-1, 1, 2).tolist(), P) for _ in range(40)] + [[NAN, 0, 0]]
    for name, model in MODELS.items():
        X, S = rt.fit_pose_many(model, T, P)
        for j, th in enumerate(T):
            x, status = rt.fit_pose(TOY, th, P)
            assert S[j] == status and np.array_equal(X[j], x), (name, j)


class _OverflowingGuess:
    """A planar frame (x, y, phi) whose Gauss-Newton step is +1e10 in phi from every start:
    the guess's start (phi = 0 + j 1e10) ends its 4 steps at a finite pose whose squared
    residual overflows (2e154^2 = inf), the other starts at 1e300; after 8 more steps the
    guess's start too is at 1e300."""

    M = DOF = NPOSE = 3
    NPARAMS, NSUBSETS, MAX_PASSIVE, ORIENTATION = 1, 1, 1, 2
    HOME, NOMINAL = [0.0, 0.0, 0.0], [0.0]

    def closure_and_jacobian(self, x, theta, params):
        phi = x[2]
        guess_start = abs(phi - round(phi / 1e10) * 1e10) < 0.5
        f = 2e154 if guess_start and phi < 4.5e10 else 1e150
        k = f / 1e10
        return [0.0, 0.0, f], [k, 0.0, 0.0, 0.0, k, 0.0, 0.0, 0.0, -k]

    def closure_and_jacobian_batch(self, X, T, P):
        out = [self.closure_and_jacobian(x, None, None) for x in np.asarray(X).tolist()]
        return np.array([g for g, _ in out]), np.array([j for _, j in out])


def test_fit_pose_batch_skips_an_overflowing_guess_start():
    """The guess's own start is refined and compared only when its cost is finite, in the
    batch path as in the scalar one and mrp_fit_pose (cost0 < HUGE_VAL)."""
    model = _OverflowingGuess()
    x, status = rt.fit_pose(model, [0.0, 0.0, 0.0], [0.0])
    X, S = rt.fit_pose_many(model, [[0.0, 0.0, 0.0]], [0.0], batch=True)
    assert status == S[0] == rt.OK
    assert abs(x[2] - (12e10 + 2 * math.pi / 6) % (2 * math.pi)) < 1e-3  # start 1, refined
    assert np.array_equal(X[0], x)


class _PassiveRowDecides(_OverflowingGuess):
    """2 actuator rows and 1 passive row on (x, y, phi), J = 1e20 I (every start converges
    at once): the starts' residuals are constants. The guess's start (phi = 0) fits the
    actuator rows as well as start 1 (phi = pi/3) but its passive row 10 times worse."""

    M, DOF, NPASSIVE = 2, 2, 1

    def closure_and_jacobian(self, x, theta, params):
        k = round(x[2] / (math.pi / 3))
        g = {0: [0.1, 0.0, 1.0], 1: [0.1, 0.0, 0.1]}.get(k, [1.0, 1.0, 1.0])
        return g, (1e20 * np.eye(3)).ravel().tolist()


def test_fit_pose_batch_compares_the_guess_start_on_every_row():
    """The guess's own start is kept or not on the squared residual of every closure row
    (passive rows too), in the batch path as in the scalar one and mrp_fit_pose."""
    model = _PassiveRowDecides()
    x, status = rt.fit_pose(model, [0.0, 0.0], [0.0])
    X, S = rt.fit_pose_many(model, [[0.0, 0.0]], [0.0], batch=True)
    assert status == S[0] == rt.OK
    assert abs(x[2] - math.pi / 3) < 1e-12  # 1.01 > 10 * 0.02: start 1, not the guess's
    assert np.array_equal(X[0], x)


# ---------------------------------------------------------------- calibration


def records(truth, with_b):
    """As toy_test.c: scheme 0 (lock 0 at R, MRP of leg 1 at (R, 0)) and scheme 1 (lock 0 at R,
    MRP of leg 2 at (0, R)), readings in closed form at the true parameters."""
    S, K, R = [], [], []
    for r in (0.7, 0.8, 0.9, 1.0):
        S.append(0)
        K.append(0)
        R.append([r, r - truth[0], math.sqrt(r * r + truth[1] * truth[1])])
        if with_b:
            S.append(1)
            K.append(0)
            R.append([r, math.sqrt(r * r + truth[0] * truth[0]), r - truth[1]])
    return S, K, R


TRUTH = [0.52, 0.37]


@pytest.mark.parametrize("name", MODELS)
def test_calibrate_recovers_the_truth(name):
    model = MODELS[name]
    S, K, R = records(TRUTH, True)
    res = rt.calibrate(model, S, K, R, None, toy.CALIBRATE, False, toy.NOMINAL, 20)
    assert res.status == rt.OK and near(res.params, TRUTH, 1e-13)
    assert res.rank == 2 and res.records_used == len(S) and res.iterations >= 1
    assert res.record_status.tolist() == [rt.OK] * len(S)
    assert res.history.shape == (res.iterations + 1, 3)
    assert near(res.history[0, :2], toy.NOMINAL, 0) and res.history[0, 2] == res.rms_first
    assert res.rms_first > 1e-3 and res.rms_last <= 1e-14 and res.residuals.shape == (8, 1)
    assert np.isfinite(res.condition) and res.condition >= 1.0
    # with the driver readings too, and weights
    res = rt.calibrate(model, S, K, R, [2.0] * len(S), toy.CALIBRATE, True, toy.NOMINAL, 20)
    assert res.status == rt.OK and near(res.params, TRUTH, 1e-13)
    assert res.residuals.shape == (8, 2)


def test_calibrate_noise_sigma():
    rng = np.random.default_rng(9)
    S, K, R = records(TRUTH, True)
    R = (np.array(R) + rng.normal(0, 1e-4, (len(R), 3))).tolist()
    res = rt.calibrate(TOY, S, K, R, None, None, True, None, 20)
    assert res.status == rt.OK and near(res.params, TRUTH, 1e-3)
    assert np.all(np.isfinite(res.sigma)) and np.all(res.sigma > 0) and np.all(res.sigma < 1e-3)
    assert 1e-5 < res.rms_last < 1e-3 and np.isfinite(res.residuals).all()
    # only a calibrated: b keeps its value, and has no sigma
    res = rt.calibrate(TOY, S, K, R, None, [True, False], False, [0.5, 0.37], 20)
    assert res.status == rt.OK and res.params[1] == 0.37 and math.isnan(res.sigma[1])


def test_calibrate_excludes_bad_records():
    S, K, R = records(TRUTH, True)
    R[2][1] = NAN
    res = rt.calibrate(TOY, S, K, R, None, None, False, toy.NOMINAL, 20)
    assert res.status == rt.OK and near(res.params, TRUTH, 1e-13)
    assert res.record_status[2] == rt.RECORD_NOT_FINITE + 1 and res.records_used == len(S) - 1
    assert np.isnan(res.residuals[2]).all() and np.isfinite(np.delete(res.residuals, 2)).all()
    R[2][1] = TRUTH[0]
    for w in (0.0, -1.0, INF, NAN):
        weights = [1.0] * len(S)
        weights[5] = w
        res = rt.calibrate(TOY, S, K, R, weights, None, False, toy.NOMINAL, 20)
        assert res.status == rt.OK and res.record_status[5] == rt.RECORD_BAD_WEIGHT, w
    S2, K2 = S[:], K[:]
    S2[1], K2[3] = 9, 1  # a bad scheme, a bad passive index
    res = rt.calibrate(TOY, S2, K2, R, None, None, False, toy.NOMINAL, 20)
    assert res.record_status[1] == res.record_status[3] == rt.RECORD_BAD_SCHEME
    assert res.status == rt.OK and res.records_used == len(S) - 2


def test_calibrate_rank_deficient():
    S, K, R = records(TRUTH, False)  # leg-1 records only: b is not identified
    res = rt.calibrate(TOY, S, K, R, None, None, False, toy.NOMINAL, 20)
    assert res.status == rt.RANK_DEFICIENT and res.rank == 1 and res.iterations == 0
    assert near(abs(res.null_vector[1]) / np.hypot(*res.null_vector), 1.0, 1e-12)
    assert np.isnan(res.sigma).all() and np.isfinite(res.residuals).all()


def test_calibrate_argument_checks():
    S, K, R = records(TRUTH, True)
    res = rt.calibrate(TOY, [], [], [], None, None, False, toy.NOMINAL, 20)
    assert res.status == rt.NO_RECORDS and res.record_status.shape == (0,)
    res = rt.calibrate(TOY, S, K, [[NAN, 0, 0]] * len(S), None, None, False, toy.NOMINAL, 20)
    assert res.status == rt.NO_RECORDS and res.records_used == 0
    for max_iter in (-1, rt.MAX_ITER_LIMIT + 1, 2.5):
        res = rt.calibrate(TOY, S, K, R, None, None, False, toy.NOMINAL, max_iter)
        assert res.status == rt.BAD_ARGUMENT, max_iter
    for p0, cal in (([NAN, 0.4], None), ([0.5, INF], None), (toy.NOMINAL, [False, False])):
        res = rt.calibrate(TOY, S, K, R, None, cal, False, p0, 20)
        assert res.status == rt.BAD_ARGUMENT and res.history.shape == (0, 3)
        assert (res.record_status == rt.BAD_ARGUMENT).all() and np.isnan(res.sigma).all()
    res = rt.calibrate(TOY, S, K, R, None, None, False, toy.NOMINAL, 0)
    assert res.status == rt.NO_CONVERGENCE and res.iterations == 0
    assert np.array_equal(res.params, toy.NOMINAL) and res.rms_first == res.rms_last
    # one step (exact for the passive readings, linear in a and b; not with the driver's)
    res = rt.calibrate(TOY, S, K, R, None, None, True, toy.NOMINAL, 1)
    assert res.status == rt.NO_CONVERGENCE and res.iterations == 1 and res.rms_last > 0


def test_calibrate_batch_equals_loop():
    """The lockstep batch path and the loops: every output bit for bit, noisy records of all six
    schemes, with exclusions."""
    rng = np.random.default_rng(10)
    for trial in range(4):
        truth = [rng.uniform(0.4, 0.6), rng.uniform(0.3, 0.5)]
        S, K, R = [], [], []
        for _ in range(25):
            s = int(rng.integers(2))
            r = rng.uniform(0.6, 1.0)
            if s == 0:
                th = [r, r - truth[0], math.hypot(r, truth[1])]
            else:
                th = [r, math.hypot(r, truth[0]), r - truth[1]]
            S.append(s)
            K.append(0)
            R.append((np.array(th) + rng.normal(0, 1e-4, 3)).tolist())
        R[3] = [0.8, 5.0, 0.1]
        R[7][0] = NAN
        w = rng.uniform(0.5, 2, len(S)).tolist()
        out = [rt.calibrate(m, S, K, R, w, None, trial % 2 == 1, [0.5, 0.4], 20)
               for m in MODELS.values()]
        assert out[0].status == rt.OK
        for field, a, b in zip(out[0]._fields, out[0], out[1]):
            assert np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True), (trial, field)


def test_calibrate_cost_is_linear_in_records():
    """3000 records (6000 residuals with the driver) through the batch path: arrays of n rows,
    no n x n matrix; a few seconds at most."""
    rng = np.random.default_rng(11)
    n = 3000
    r = rng.uniform(0.6, 1.0, n)  # > a: the closed forms below need R - a > 0
    s = rng.integers(0, 2, n)
    R = np.where(s[:, None] == 0,
                 np.stack([r, r - TRUTH[0], np.hypot(r, TRUTH[1])], 1),
                 np.stack([r, np.hypot(r, TRUTH[0]), r - TRUTH[1]], 1))
    R = R + rng.normal(0, 1e-5, R.shape)
    t0 = time.perf_counter()
    res = rt.calibrate(MODELS["batch"], s.tolist(), [0] * n, R, None, None, True,
                       toy.NOMINAL, 20)
    elapsed = time.perf_counter() - t0
    assert res.status == rt.OK and res.records_used == n and near(res.params, TRUTH, 1e-6)
    assert res.rms_last < 3e-5
    assert elapsed < 30.0, elapsed


def test_batch_none_loops_below_the_row_threshold():
    """batch=None vectorises from BATCH_MIN_ROWS rows on (the model's own value first): below
    it the loop runs (numpy's per-call overhead is larger), with the same bits either way."""
    calls = []

    def counting(x, theta, p):
        calls.append(len(x))
        return toy.closure_and_jacobian_batch(x, theta, p)

    model = toy.model(batch=True, BATCH_MIN_ROWS=rt.BATCH_MIN_ROWS,
                      closure_and_jacobian_batch=counting)
    assert rt.BATCH_MIN_ROWS == 32
    rng = np.random.default_rng(12)
    truth = [0.52, 0.37]
    for n in (rt.BATCH_MIN_ROWS - 1, rt.BATCH_MIN_ROWS):
        r = rng.uniform(0.6, 1.0, n)
        T = np.stack([r, r - truth[0], np.hypot(r, truth[1])], 1) + rng.normal(0, 1e-4, (n, 3))
        G = np.stack([r, np.zeros(n)], 1)
        calls.clear()
        default = rt.mrp_many(model, [0] * n, [0] * n, T, P, G, 0.25)
        assert bool(calls) == (n >= rt.BATCH_MIN_ROWS), n
        for batch in (True, False):
            other = rt.mrp_many(model, [0] * n, [0] * n, T, P, G, 0.25, batch=batch)
            for a, b in zip(default, other, strict=True):
                assert np.array_equal(a, b), (n, batch)
        calls.clear()
        rt.calibrate(model, [0] * n, [0] * n, T.tolist(), None, None, False, toy.NOMINAL, 3)
        assert bool(calls) == (n >= rt.BATCH_MIN_ROWS), n
    # the pose fit counts records x starts (the toy has one start): 32 records
    calls.clear()
    rt.fit_pose_many(model, T[:31], P)
    assert not calls
    rt.fit_pose_many(model, T, P)
    assert calls
    # the model's own threshold, and batch=True whatever the count
    calls.clear()
    rt.mrp_many(toy.model(batch=True, BATCH_MIN_ROWS=2, closure_and_jacobian_batch=counting),
                [0, 0], [0, 0], T[:2], P, G[:2], 0.25)
    assert calls
    calls.clear()
    rt.mrp_many(model, [0], [0], T[:1], P, G[:1], 0.25, batch=True)
    assert calls
