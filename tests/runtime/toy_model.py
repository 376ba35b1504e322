"""The closed-form toy model of toy_model.h for the Python runtime, operation for operation: a
three-leg planar point "robot", pose P = (x, y), legs g_k = |P - A_k|^2 - theta_k^2 with
A0 = (0, 0), A1 = (a, 0), A2 = (0, b), params (a, b). Locking theta0 = R keeps P on the circle
of radius R about the origin; the reading of leg 1 reverses where P is on the x axis
(theta1 = |R - a| or R + a), that of leg 2 on the y axis. Indicators F_S = det[r_i; r_j],
r_k = 2 (P - A_k).

This module is a model for mrp_runtime (import mrp_runtime first, or it is loaded from the source
tree): scalar kernels on lists of floats and `_batch` kernels on arrays with a leading batch axis.
`model(batch=False)` is the same robot without the batch kernels (the runtime then loops).
"""

from __future__ import annotations

import importlib.util
import math
import sys
import types
from pathlib import Path

import numpy as np


def _runtime():
    if "mrp_runtime" not in sys.modules:
        path = Path(__file__).resolve().parents[2] / "mrpgen/runtime/python/mrp_runtime.py"
        spec = importlib.util.spec_from_file_location("mrp_runtime", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules["mrp_runtime"] = module
        spec.loader.exec_module(module)
    return sys.modules["mrp_runtime"]


Scheme = _runtime().Scheme

M, DOF, NPOSE, NPARAMS, NSUBSETS, MAX_PASSIVE, ORIENTATION = 3, 2, 2, 2, 3, 1, 2
# lock one, drive one, watch one (locked, driver, passive, indicator, driver subset)
SCHEMES = [
    Scheme((0,), 2, (1,), (0,), 1, "lock 0, drive 2, watch 1"),
    Scheme((0,), 1, (2,), (1,), 0, "lock 0, drive 1, watch 2"),
    Scheme((1,), 2, (0,), (0,), 2, "lock 1, drive 2, watch 0"),
    Scheme((1,), 0, (2,), (2,), 0, "lock 1, drive 0, watch 2"),
    Scheme((2,), 1, (0,), (1,), 2, "lock 2, drive 1, watch 0"),
    Scheme((2,), 0, (1,), (2,), 1, "lock 2, drive 0, watch 1"),
]
SUBSETS = [(0, 1), (0, 2), (1, 2)]
NOMINAL = [0.5, 0.4]
HOME = [0.2, 0.1]
STROKE_MIN = [0.0, 0.0, 0.0]
STROKE_MAX = [2.0, 2.0, 2.0]
CALIBRATE = [True, True]


def closure_and_jacobian(x, theta, p):
    ax, ay = (0.0, p[0], 0.0), (0.0, 0.0, p[1])
    g, J = [0.0] * 3, [0.0] * 6
    for k in range(3):
        dx, dy = x[0] - ax[k], x[1] - ay[k]
        g[k] = dx * dx + dy * dy - theta[k] * theta[k]
        J[2 * k] = 2.0 * dx
        J[2 * k + 1] = 2.0 * dy
    return g, J


def jacobian_theta(x, theta, p):
    J = [0.0] * 9
    for k in range(3):
        J[4 * k] = -2.0 * theta[k]
    return J


def jacobian_params(x, theta, p):
    return [0.0, 0.0, -2.0 * (x[0] - p[0]), 0.0, 0.0, -2.0 * (x[1] - p[1])]


def ik(x, p):
    return [math.sqrt(x[0] * x[0] + x[1] * x[1]),
            math.sqrt((x[0] - p[0]) * (x[0] - p[0]) + x[1] * x[1]),
            math.sqrt(x[0] * x[0] + (x[1] - p[1]) * (x[1] - p[1]))]


def indicator_gradient(s, x, p):
    """F_s of subset s (a 1-element list) with its gradient, as toy_indicators_gradient."""
    a, b, X, Y = p[0], p[1], x[0], x[1]
    if s == 0:
        return [4.0 * a * Y], [0.0, 4.0 * a], [4.0 * Y, 0.0]
    if s == 1:
        return [-4.0 * b * X], [-4.0 * b, 0.0], [0.0, -4.0 * X]
    if s == 2:
        return ([4.0 * (X - a) * (Y - b) - 4.0 * X * Y],
                [4.0 * (Y - b) - 4.0 * Y, 4.0 * (X - a) - 4.0 * X],
                [-4.0 * (Y - b), -4.0 * (X - a)])
    raise ValueError(f"subset {s}")


# ---- the same kernels on batches: inputs (B or 1, n) arrays, outputs (B, size)


def _cols(*cols):
    return np.stack(np.broadcast_arrays(*[np.asarray(c, dtype=float) for c in cols]), axis=-1)


def closure_and_jacobian_batch(x, theta, p):
    zero = np.zeros_like(p[:, 0])
    ax, ay = (zero, p[:, 0], zero), (zero, zero, p[:, 1])
    g, J = [], []
    for k in range(3):
        dx, dy = x[:, 0] - ax[k], x[:, 1] - ay[k]
        g.append(dx * dx + dy * dy - theta[:, k] * theta[:, k])
        J += [2.0 * dx, 2.0 * dy]
    return _cols(*g), _cols(*J)


def jacobian_theta_batch(x, theta, p):
    z = np.zeros_like(theta[:, 0])
    return _cols(-2.0 * theta[:, 0], z, z, z, -2.0 * theta[:, 1], z, z, z, -2.0 * theta[:, 2])


def jacobian_params_batch(x, theta, p):
    z = np.zeros_like(x[:, 0])
    return _cols(z, z, -2.0 * (x[:, 0] - p[:, 0]), z, z, -2.0 * (x[:, 1] - p[:, 1]))


def ik_batch(x, p):
    X, Y = x[:, 0], x[:, 1]
    return _cols(np.sqrt(X * X + Y * Y), np.sqrt((X - p[:, 0]) * (X - p[:, 0]) + Y * Y),
                 np.sqrt(X * X + (Y - p[:, 1]) * (Y - p[:, 1])))


def indicator_gradient_batch(s, x, p):
    a, b, X, Y = p[:, 0], p[:, 1], x[:, 0], x[:, 1]
    z = np.zeros_like(X)
    if s == 0:
        return _cols(4.0 * a * Y), _cols(z, 4.0 * a), _cols(4.0 * Y, z)
    if s == 1:
        return _cols(-4.0 * b * X), _cols(-4.0 * b, z), _cols(z, -4.0 * X)
    if s == 2:
        return (_cols(4.0 * (X - a) * (Y - b) - 4.0 * X * Y),
                _cols(4.0 * (Y - b) - 4.0 * Y, 4.0 * (X - a) - 4.0 * X),
                _cols(-4.0 * (Y - b), -4.0 * (X - a)))
    raise ValueError(f"subset {s}")


_FIELDS = ("M", "DOF", "NPOSE", "NPARAMS", "NSUBSETS", "MAX_PASSIVE", "ORIENTATION", "SCHEMES",
           "SUBSETS", "NOMINAL", "HOME", "STROKE_MIN", "STROKE_MAX", "CALIBRATE",
           "closure_and_jacobian", "jacobian_theta", "jacobian_params", "indicator_gradient",
           "ik")
_BATCH = ("closure_and_jacobian_batch", "jacobian_theta_batch", "jacobian_params_batch",
          "indicator_gradient_batch", "ik_batch")


def model(batch=True, **overrides):
    """The toy robot as a namespace (with or without the batch kernels), fields overridable."""
    names = _FIELDS + (_BATCH if batch else ())
    fields = {name: globals()[name] for name in names}
    if batch:  # batch=None takes the batch kernels on every call, however few its rows
        fields["BATCH_MIN_ROWS"] = 1
    fields.update(overrides)
    return types.SimpleNamespace(**fields)


def nan_closure_and_jacobian(x, theta, p):
    """closure_and_jacobian, but g_k is nan for a negative reading theta_k (as a kernel taking
    the square root of a negative number would): the toy_nan_* functions of toy_lib.c."""
    g, J = closure_and_jacobian(x, theta, p)
    return [math.nan if theta[k] < 0.0 else g[k] for k in range(3)], J
