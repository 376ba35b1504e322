"""MRP location and calibration computed on the Pinocchio reference only (no generated code).

Baseline for the benchmark and an independent check of the generated MRP sensitivities: the
model MRP solves {g_locked(x) = 0, F_S(x) = 0} by Newton, with the reference's closure Jacobian
and a central-difference gradient of its indicator; d(theta0)/d(params) are central differences
of re-solved MRPs on rebuilt models.
"""

from __future__ import annotations

import numpy as np

from mrpgen.errors import NumericalFailure

from .pinocchio_ref import PinocchioReference


def mrp(ref: PinocchioReference, locked, passive, theta, guess, tol=1e-14, max_iter=50):
    """Pose and readings at the MRP of `passive` with `locked` at theta[locked]."""
    subset = tuple(sorted(list(locked) + [passive]))
    locked = list(locked) + list(range(ref.m, ref.m + ref.npassive))  # and passive constraints
    x = np.array(guess, dtype=float)
    h = 1e-7
    for _ in range(max_iter):
        g = ref.closure_residual(x, theta)[locked]
        F = ref.indicator(x, subset)
        dF = np.array([(ref.indicator(x + h * e, subset) - ref.indicator(x - h * e, subset))
                       / (2 * h) for e in np.eye(len(x))])
        A = np.vstack([ref.closure_jacobian_pose(x, theta)[locked], dF])
        step = np.linalg.solve(A, -np.r_[g, F])
        x = x + step
        if np.abs(step).max() <= tol * max(1.0, np.abs(x).max()):
            return x, ref.ik(x)
    raise NumericalFailure("no_convergence", "reference MRP")


def sensitivities(robot, params, locked, passive, theta, x, h=1e-6) -> np.ndarray:
    """d(readings at the MRP)/d(params), (m, n_params), by central differences."""
    out = np.zeros((robot.m, len(params)))
    for j in range(len(params)):
        e = np.zeros(len(params))
        e[j] = h
        tp = mrp(PinocchioReference(robot, params + e), locked, passive, theta, x)[1]
        tm = mrp(PinocchioReference(robot, params - e), locked, passive, theta, x)[1]
        out[:, j] = (tp - tm) / (2 * h)
    return out


def calibrate(robot, records, guesses, params0, max_iter=10, tol=1e-12):
    """Gauss-Newton on MRP residuals; records: (locked, passive, readings). Returns history."""
    p = np.array(params0, dtype=float)
    poses = [np.array(g, dtype=float) for g in guesses]
    history = [p.copy()]
    for _ in range(max_iter):
        ref = PinocchioReference(robot, p)
        e, J = [], []
        for r, (locked, passive, t) in enumerate(records):
            poses[r], th = mrp(ref, locked, passive, t, poses[r])
            e.append(t[passive] - th[passive])
            J.append(-sensitivities(robot, p, locked, passive, t, poses[r])[passive])
        step = np.linalg.lstsq(np.array(J), -np.array(e), rcond=None)[0]
        p = p + step
        history.append(p.copy())
        if np.abs(step).max() <= tol * max(1.0, np.abs(p).max()):
            break
    return history
