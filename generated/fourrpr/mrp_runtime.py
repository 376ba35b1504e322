"""mrp_runtime.py: the hand-written numerical runtime of mrpgen for Python, copied verbatim into
every generated package (numpy and the standard library only; it imports nothing of mrpgen).

The same algorithms, thresholds and statuses as the C runtime (mrp_runtime.c): linear algebra
(LU with the pivot test, determinant, one-sided Jacobi SVD), Newton forward kinematics, the MRP
locator with its sensitivities, 1-DOF curve tracing, the multi-start pose fit and the
Gauss-Newton / Levenberg-Marquardt calibration. The Newton steps are ported line by line, in the
C's order of floating-point operations (sums accumulated sequentially from 0.0), so that C and
Python agree to rounding (in practice bit for bit) and always on statuses.

A robot ("model") is any object (a module, a namespace) with the attributes of the C mrp_model:

    M, DOF, NPOSE, NPARAMS, NSUBSETS, MAX_PASSIVE, NPASSIVE (passive constraint rows of a
    lower-mobility robot, default 0: DOF + NPASSIVE = NPOSE), ORIENTATION (index of the first
    orientation coordinate of the pose; NPOSE when it has no angles), SCHEMES (rows with
    .locked (DOF - 1 legs), .driver, .passive, .indicators (indicator subset of each passive
    actuator), .driver_subset: see Scheme), SUBSETS, NOMINAL, HOME, STROKE_MIN, STROKE_MAX,
    CALIBRATE,

and the generated kernels, plain functions on lists of floats returning sequences of floats:

    closure_and_jacobian(x, theta, params) -> (g[M + NPASSIVE], J[(M + NPASSIVE) * NPOSE])
    jacobian_theta(x, theta, params) -> dg/dtheta [M * M]
    jacobian_params(x, theta, params) -> dg/dparams [(M + NPASSIVE) * NPARAMS]

Rows M .. M + NPASSIVE - 1 are passive constraints h(x) = 0: every square Newton system (FK,
MRP, curve) takes them besides its DOF (or DOF - 1) leg rows.
    indicator_gradient(subset, x, params) -> (F_subset as a 1-element sequence,
                                              dF_subset/dx[NPOSE], dF_subset/dparams[NPARAMS])
    ik(x, params) -> theta[M]

Optionally the same kernels vectorised, named with a `_batch` suffix: every input a 2-D float
array with a leading batch axis of length B or 1 (broadcast; the runtime passes params as one
row), every output an array of shape (B, size) (a (1, size) or (size,) one is broadcast),
`subset` a plain int. The calibration (and mrp_many, fit_pose_many) then runs the records in
lockstep through the same elementwise operations; without them it loops over records. Both give
the same results when the batch kernels compute what the scalar ones do (bit for bit when they
use the same operations).

The solvers return a status (OK ... OUTSIDE_STROKE, the numbers of mrp_runtime.h) with their
results; whatever the C checks at run time is a status here too, and no solver returns OK with
a non-finite output. Where Python differs from the C, on purpose:
  * array inputs of the wrong size raise ValueError (C cannot see them), so does a model with
    DOF + NPASSIVE != NPOSE (the C assumes it: its Newton systems are solved as square);
  * results are new arrays; mrp's outputs are nan unless OK (the C leaves its iterate), fk's
    pose is nan on BAD_ARGUMENT (the C does not write it);
  * calibrate returns every field on every path: on an early BAD_ARGUMENT every record is
    BAD_ARGUMENT, residuals are nan, history is empty (the C leaves those buffers unwritten);
    and it returns NO_CONVERGENCE where the C would return OK with an overflowed (non-finite)
    rms or residual.
"""

from __future__ import annotations

import math
import operator
from typing import NamedTuple

import numpy as np

OK = 0
NO_CONVERGENCE = 1
SINGULAR = 2
BAD_ARGUMENT = 3
MRP_NOT_FOUND = 4
RANK_DEFICIENT = 5
NO_RECORDS = 6
OUTSIDE_STROKE = 7
UNREACHABLE = 8  # a leg cannot reach the pose: no reading exists (crank, slider legs)
#: numerical rank of the calibration: singular values above RANK_TOL times the largest
#: (column-scaled Jacobian; MRP_RANK_TOL of the C)
RANK_TOL = 1e-9

STATUS = {OK: "ok", NO_CONVERGENCE: "no_convergence", SINGULAR: "singular",
          BAD_ARGUMENT: "bad_argument", MRP_NOT_FOUND: "mrp_not_found",
          RANK_DEFICIENT: "rank_deficient", NO_RECORDS: "no_records",
          OUTSIDE_STROKE: "outside_stroke", UNREACHABLE: "unreachable"}

FK_MAX_ITER = 50
MAX_ITER_LIMIT = 1000
#: calibration: the Levenberg-Marquardt damping after a rejected step (and of the first step,
#: when it does better than the undamped one) is at least LAMBDA_MIN times the largest squared
#: singular value of the scaled Jacobian
LAMBDA_MIN = 1e-6
#: calibration: the damped first step is tried when the undamped one is more than PROBE_RATIO
#: times as long (largest component)
PROBE_RATIO = 2.0
#: calibration: converged when the undamped step is below 1e-13 of the largest parameter (or 1),
#: or below FLOOR_STEP of it and it no longer lowers the cost (rounding)
FLOOR_STEP = 1e-8
#: rows per numpy batch (records, or records x fit_pose starts): the batch kernels keep every
#: intermediate of a straight-line program alive, so memory grows with the rows of one batch;
#: the results do not depend on it (every row is computed by the same elementwise operations)
CHUNK = 4096

_TWO_PI = 6.283185307179586
_PI = 3.141592653589793
_HALF_PI = 1.5707963267948966
_TILT = (0.0, 0.5, -0.5)
_INF = math.inf
_NAN = math.nan


def status_name(status) -> str:
    """The name of a status ('unknown' for anything else), as mrp_status_name."""
    return STATUS.get(status, "unknown")


class Scheme(NamedTuple):
    """One measuring scheme: DOF - 1 locked actuators, the driver, the passive actuators with
    the indicator subset of each (the MRP of passive[k] is where F[indicators[k]] = 0) and the
    subset locked + driver, which must be regular at the MRP."""
    locked: tuple
    driver: int
    passive: tuple
    indicators: tuple
    driver_subset: int
    label: str = ""


class FKResult(NamedTuple):
    x: np.ndarray
    status: int
    iterations: int


class MRPResult(NamedTuple):
    x: np.ndarray  # pose at the MRP
    theta: np.ndarray  # all M readings there
    dtheta_dparams: np.ndarray  # (M, NPARAMS) sensitivities of the readings
    status: int
    iterations: int


class MRPBatch(NamedTuple):
    x: np.ndarray  # (B, NPOSE)
    theta: np.ndarray  # (B, M)
    dtheta_dparams: np.ndarray  # (B, M, NPARAMS)
    status: np.ndarray  # (B,) ints
    iterations: np.ndarray  # (B,) ints


class Trace(NamedTuple):
    poses: np.ndarray  # (n, NPOSE), n <= n_steps + 1 points along the curve
    status: int


class Calibration(NamedTuple):
    status: int
    params: np.ndarray  # the estimate (uncalibrated parameters at params0)
    sigma: np.ndarray  # standard deviations (nan: not calibrated or not determined)
    residuals: np.ndarray  # (n, 1 + use_driver) at the estimate, nan for excluded records
    record_status: np.ndarray  # (n,) OK for used records, else why excluded
    history: np.ndarray  # (iterations + 1, NPARAMS + 1): params and rms per iteration
    iterations: int
    rank: int  # of the column-scaled identification Jacobian
    condition: float
    records_used: int
    rms_first: float  # weighted rms residual at params0
    rms_last: float  # at the estimate
    null_vector: np.ndarray  # unidentifiable direction (RANK_DEFICIENT), else zeros
    lost_record: int = -1  # first record that lost its model MRP at the last rejected step
    lost_status: int = OK  # why: a status of mrp or RECORD_MODEL_OUTSIDE_STROKE + actuator
    #: Python only (the C reports null_vector alone): every unidentified direction as a column
    #: (NPARAMS, NCAL - rank; the first is null_vector), and per history row the largest |step|
    #: of the accepted step and the Levenberg-Marquardt damping after it (0, 0 for params0)
    null_space: np.ndarray = None
    steps: np.ndarray = None


# ---------------------------------------------------------------- helpers


def _fl(v):
    """A kernel output or an input vector as a list of Python floats."""
    if isinstance(v, np.ndarray):
        return np.asarray(v, dtype=float).ravel().tolist()
    return [float(a) for a in v]


def _vector(v, n, what):
    """Input vector of n floats as a list (ValueError on the wrong size)."""
    out = np.asarray(v, dtype=float)
    if out.ndim != 1 or out.shape[0] != n:
        raise ValueError(f"{what}: expected {n} values, got shape {out.shape}")
    return out.tolist()


def _index(v):
    """v as an int, or None when it is not an integer."""
    try:
        return operator.index(v)
    except TypeError:
        return None


def _all_finite(v):
    for a in v:
        if not math.isfinite(a):
            return False
    return True


def _div(a, b):
    """a / b with IEEE semantics where b may be zero (Python raises ZeroDivisionError)."""
    try:
        return a / b
    except ZeroDivisionError:
        if a != a or a == 0.0:
            return _NAN
        return math.copysign(_INF, a) * math.copysign(1.0, b)


def _floor(v):
    """floor() of C: a float, and inf / nan pass through (math.floor raises on them)."""
    return float(math.floor(v)) if math.isfinite(v) else v


def _seqsum(v):
    """((0.0 + v[0]) + v[1]) + ...: the C loops' summation order (np.sum is pairwise)."""
    return float(np.cumsum(np.concatenate(([0.0], v)))[-1])


def _seqsum_rows(a):
    """_seqsum of every column of a (rows, c) array: shape (c,)."""
    return np.cumsum(np.concatenate((np.zeros((1,) + a.shape[1:]), a)), axis=0)[-1]


class _Dims(NamedTuple):
    m: int
    dof: int
    npose: int
    nparams: int
    nsubsets: int
    max_passive: int
    orientation: int
    npassive: int = 0
    #: the platform's coordinates, the first of the pose (fewer than npose with chain legs)
    nplatform: int = 0

    @property
    def rows(self) -> int:
        """Closure rows: the M legs, then the passive constraints."""
        return self.m + self.npassive


def _dims(model):
    d = _Dims(int(model.M), int(model.DOF), int(model.NPOSE), int(model.NPARAMS),
              int(model.NSUBSETS), int(model.MAX_PASSIVE), int(model.ORIENTATION),
              int(getattr(model, "NPASSIVE", 0)),
              int(getattr(model, "NPLATFORM", model.NPOSE)))
    if d.dof + d.npassive != d.npose:
        # the Newton systems are square (as in the C runtime)
        raise ValueError(f"model: DOF {d.dof} + NPASSIVE {d.npassive} != NPOSE {d.npose}")
    return d


def _with_passive(d, legs):
    """The rows of a square system: the given legs, then every passive constraint row."""
    return list(legs) + list(range(d.m, d.rows))


def _scheme(model, s):
    """SCHEMES[s], or None when s is not a scheme index (BAD_ARGUMENT)."""
    s = _index(s)
    if s is None or s < 0 or s >= len(model.SCHEMES):
        return None
    return model.SCHEMES[s]


def _passive_ok(model, sc, k):
    k = _index(k)
    return (sc is not None and k is not None and 0 <= k < int(model.MAX_PASSIVE)
            and k < len(sc.passive) and sc.passive[k] >= 0)


def _params_or_nominal(model, params, nq):
    return _vector(model.NOMINAL if params is None else params, nq, "params")


# ---------------------------------------------------------------- linear algebra


def _solve(n, a, b, nrhs):
    """mrp_solve_multi on flat row-major lists: a (n x n, destroyed), b (n x nrhs, overwritten
    by the solution). SINGULAR when a pivot falls below 1e-13 of the largest |a| entry."""
    if n == 0:
        return OK
    scale = 0.0
    for v in a:
        if abs(v) > scale:
            scale = abs(v)
    if not scale > 0.0 or not math.isfinite(scale):
        return SINGULAR
    for k in range(n):
        p = k
        best = abs(a[k * n + k])
        for i in range(k + 1, n):
            if abs(a[i * n + k]) > best:
                best = abs(a[i * n + k])
                p = i
        if not best > 1e-13 * scale:
            return SINGULAR
        if p != k:
            for j in range(n):
                a[k * n + j], a[p * n + j] = a[p * n + j], a[k * n + j]
            for c in range(nrhs):
                b[k * nrhs + c], b[p * nrhs + c] = b[p * nrhs + c], b[k * nrhs + c]
        piv = a[k * n + k]
        for i in range(k + 1, n):
            f = a[i * n + k] / piv
            for j in range(k, n):
                a[i * n + j] -= f * a[k * n + j]
            for c in range(nrhs):
                b[i * nrhs + c] -= f * b[k * nrhs + c]
    for k in range(n - 1, -1, -1):
        piv = a[k * n + k]
        for c in range(nrhs):
            s = b[k * nrhs + c]
            for j in range(k + 1, n):
                s -= a[k * n + j] * b[j * nrhs + c]
            b[k * nrhs + c] = s / piv
    return OK


def solve(a, b):
    """Solve a x = b (a: n x n; b: n or n x nrhs) by LU with partial pivoting, as mrp_solve.
    Returns (x, status); x is nan when SINGULAR (a pivot below 1e-13 max|a|, or a not finite)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    n = a.shape[0] if a.ndim == 2 else -1
    if a.ndim != 2 or a.shape[1] != n or b.ndim not in (1, 2) or b.shape[0] != n:
        raise ValueError(f"solve: a {a.shape} and b {b.shape} do not make a square system")
    nrhs = 1 if b.ndim == 1 else b.shape[1]
    aa, bb = a.ravel().tolist(), b.ravel().tolist()
    status = _solve(n, aa, bb, nrhs)
    x = np.array(bb, dtype=float).reshape(b.shape)
    if status != OK:
        x[...] = _NAN
    return x, status


def _det(n, a):
    """mrp_det on a flat row-major list (destroyed)."""
    det = 1.0
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(a[i * n + k]) > abs(a[p * n + k]):
                p = i
        if a[p * n + k] == 0.0:
            return 0.0
        if p != k:
            for j in range(n):
                a[k * n + j], a[p * n + j] = a[p * n + j], a[k * n + j]
            det = -det
        det *= a[k * n + k]
        piv = a[k * n + k]
        for i in range(k + 1, n):
            f = a[i * n + k] / piv
            for j in range(k, n):
                a[i * n + j] -= f * a[k * n + j]
    return det


def adjugate(n, a):
    """(det, adj) of the n x n matrix a (row-major list, not modified), as mrp_adjugate:
    complete-pivoting LU, adj(U) by back substitution that never divides by the last pivot;
    rank <= n - 2 gives (0.0, zeros)."""
    a = list(a)
    pr, pc = list(range(n)), list(range(n))
    sign, det = 1, 1.0
    for k in range(n):
        bi = bj = k
        best = -1.0
        for i in range(k, n):
            for j in range(k, n):
                v = abs(a[i * n + j])
                if v > best:
                    best, bi, bj = v, i, j
        if bi != k:
            for j in range(n):
                a[k * n + j], a[bi * n + j] = a[bi * n + j], a[k * n + j]
            pr[k], pr[bi] = pr[bi], pr[k]
            sign = -sign
        if bj != k:
            for i in range(n):
                a[i * n + k], a[i * n + bj] = a[i * n + bj], a[i * n + k]
            pc[k], pc[bj] = pc[bj], pc[k]
            sign = -sign
        det *= a[k * n + k]
        if a[k * n + k] == 0.0:
            if k < n - 1:
                return 0.0, [0.0] * (n * n)
            break
        for i in range(k + 1, n):
            f = a[i * n + k] / a[k * n + k]
            a[i * n + k] = f
            for j in range(k + 1, n):
                a[i * n + j] -= f * a[k * n + j]
    V = [0.0] * (n * n)
    for j in range(n):
        prod = 1.0
        for k in range(n):
            if k != j:
                prod *= a[k * n + k]
        V[j * n + j] = prod
        for i in range(j - 1, -1, -1):
            acc = 0.0
            for k in range(i + 1, j + 1):
                acc += a[i * n + k] * V[k * n + j]
            V[i * n + j] = -acc / a[i * n + i]
    W = [1.0 if i == j else 0.0 for i in range(n) for j in range(n)]
    for j in range(n):
        for i in range(j + 1, n):
            acc = 0.0
            for k in range(j, i):
                acc += a[i * n + k] * W[k * n + j]
            W[i * n + j] = -acc
    adj = [0.0] * (n * n)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += V[i * n + k] * W[k * n + j]
            adj[pc[i] * n + pr[j]] = sign * acc
    return sign * det, adj


def adjugate_batch(n, a):
    """adjugate(n, row) of every row of a (B, n * n): (det (B,), adj (B, n * n)), bit for bit.
    The same operations in the same order, vectorised over the batch: each row picks its own
    pivots (the first largest |entry| in row-major order; nan never), and every sum runs over
    the same terms, in the same order, as the scalar loops (a masked term is skipped, not
    added as a zero)."""
    a = np.array(a, dtype=float).reshape(-1, n, n)
    B = a.shape[0]
    b = np.arange(B)
    pr = np.tile(np.arange(n), (B, 1))
    pc = pr.copy()
    sign = np.ones(B)
    det = np.ones(B)
    dead = np.zeros(B, dtype=bool)  # a zero pivot before the last: (0.0, zeros)
    with np.errstate(all="ignore"):
        for k in range(n):
            v = np.abs(a[:, k:, k:]).reshape(B, -1)
            idx = np.argmax(np.where(np.isnan(v), -1.0, v), axis=1)
            bi, bj = k + idx // (n - k), k + idx % (n - k)
            row = a[b, k, :].copy()
            a[b, k, :] = a[b, bi, :]
            a[b, bi, :] = row
            t = pr[b, k].copy()
            pr[b, k] = pr[b, bi]
            pr[b, bi] = t
            col = a[b, :, k].copy()
            a[b, :, k] = a[b, :, bj]
            a[b, :, bj] = col
            t = pc[b, k].copy()
            pc[b, k] = pc[b, bj]
            pc[b, bj] = t
            sign = np.where(bi != k, -sign, sign)
            sign = np.where(bj != k, -sign, sign)
            piv = a[:, k, k].copy()
            det = det * piv
            if k == n - 1:
                break
            dead |= piv == 0.0
            f = a[:, k + 1:, k] / piv[:, None]
            a[:, k + 1:, k] = f
            a[:, k + 1:, k + 1:] -= f[:, :, None] * a[:, k, None, k + 1:]
        diag = np.diagonal(a, axis1=1, axis2=2).copy()
        V = np.zeros((B, n, n))
        for j in range(n):
            prod = np.ones(B)
            for k in range(n):
                if k != j:
                    prod = prod * diag[:, k]
            V[:, j, j] = prod
        for i in range(n - 2, -1, -1):  # V[i, j] for every j > i, from the rows below
            js = np.arange(i + 1, n)
            acc = np.zeros((B, n - i - 1))
            for k in range(i + 1, n):
                acc = np.where(k <= js, acc + a[:, i, k, None] * V[:, k, i + 1:], acc)
            V[:, i, i + 1:] = -acc / a[:, i, i, None]
        W = np.broadcast_to(np.eye(n), (B, n, n)).copy()
        for i in range(1, n):  # W[i, j] for every j < i, from the rows above
            js = np.arange(i)
            acc = np.zeros((B, i))
            for k in range(i):
                acc = np.where(k >= js, acc + a[:, i, k, None] * W[:, k, :i], acc)
            W[:, i, :i] = -acc
        acc = np.zeros((B, n, n))
        for k in range(n):
            acc = acc + V[:, :, k, None] * W[:, None, k, :]
    adj = np.empty((B, n, n))
    adj[b[:, None, None], pc[:, :, None], pr[:, None, :]] = sign[:, None, None] * acc
    adj[dead] = 0.0
    return np.where(dead, 0.0, sign * det), adj.reshape(B, n * n)


def subset_det_weights_batch(n, nrows, rows, J):
    """subset_det_weights of every row of J (B, nrows * n): (F (B,), W (B, nrows * n))."""
    J = np.asarray(J, dtype=float)
    F, adj = adjugate_batch(n, J[:, [rows[i] * n + j for i in range(n) for j in range(n)]])
    W = np.zeros((J.shape[0], nrows * n))
    for i in range(n):
        W[:, rows[i] * n:(rows[i] + 1) * n] = adj[:, i::n]
    return F, W


def subset_det_weights(n, nrows, rows, J):
    """(F, W) as mrp_subset_det_weights: F = det of the rows `rows` of J (nrows x n, flat) and
    the weights W (flat nrows x n, zero off the rows) with W[rows[i]][j] = adj[j][i]."""
    a = [float(J[rows[i] * n + j]) for i in range(n) for j in range(n)]
    F, adj = adjugate(n, a)
    W = [0.0] * (nrows * n)
    for i in range(n):
        for j in range(n):
            W[rows[i] * n + j] = adj[j * n + i]
    return F, W


def subset_det(n, rows, J):
    """det of the rows `rows` of J (flat, n columns), as mrp_subset_det."""
    return _det(n, [float(J[rows[i] * n + j]) for i in range(n) for j in range(n)])


def det(a) -> float:
    """Determinant of a small square matrix by partial-pivoting elimination, as mrp_det."""
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"det: a {a.shape} is not square")
    return _det(a.shape[0], a.ravel().tolist())


def _jacobi(A):
    """mrp_jacobi_svd on a float array A (rows, n), overwritten by U diag(sv): returns V (n, n)
    and sv (column norms at convergence, not sorted). Rotations act on whole columns; the dot
    products are accumulated row by row as in the C."""
    rows, n = A.shape
    V = np.eye(n)
    for _sweep in range(60):
        off = 0.0
        for i in range(n - 1):
            for j in range(i + 1, n):
                ai, aj = A[:, i].copy(), A[:, j].copy()
                alpha, beta, gamma = _seqsum_rows(np.stack((ai * ai, aj * aj, ai * aj), 1))
                alpha, beta, gamma = float(alpha), float(beta), float(gamma)
                if gamma == 0.0 or abs(gamma) <= 1e-15 * math.sqrt(alpha * beta):
                    continue
                r = _div(abs(gamma), math.sqrt(alpha * beta))
                if r > off:
                    off = r
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                A[:, i] = c * ai - s * aj
                A[:, j] = s * ai + c * aj
                vi, vj = V[:, i].copy(), V[:, j].copy()
                V[:, i] = c * vi - s * vj
                V[:, j] = s * vi + c * vj
        if off <= 1e-15:
            break
    sv = np.sqrt(_seqsum_rows(A * A)) if rows else np.zeros(n)
    return V, sv


def jacobi_svd(a):
    """One-sided Jacobi SVD, as mrp_jacobi_svd: a (rows x n) = U diag(sv) V^T. Returns (sv, V,
    AV) with AV = a V = U diag(sv); sv unsorted (the order of the columns of a)."""
    A = np.array(a, dtype=float)
    if A.ndim != 2:
        raise ValueError(f"jacobi_svd: a {A.shape} is not a matrix")
    V, sv = _jacobi(A)
    return sv, V, A


# ---------------------------------------------------------------- forward kinematics


def fk(model, theta, select, params=None, guess=None) -> FKResult:
    """Forward kinematics: Newton on the DOF legs `select` (closing g_select = 0 at their
    readings theta[select]) from `guess` (default HOME), as mrp_fk. x is the last iterate (nan
    on BAD_ARGUMENT)."""
    d = _dims(model)
    theta = _vector(theta, d.m, "theta")
    params = _params_or_nominal(model, params, d.nparams)
    guess = _vector(model.HOME if guess is None else guess, d.npose, "guess")
    sel = [_index(s) for s in select]
    if len(sel) != d.dof:
        raise ValueError(f"select: expected {d.dof} legs, got {len(sel)}")
    bad = FKResult(np.full(d.npose, _NAN), BAD_ARGUMENT, 0)
    for i in range(d.dof):
        if sel[i] is None or sel[i] < 0 or sel[i] >= d.m:
            return bad
        for j in range(i):
            if sel[j] == sel[i]:
                return bad
        if not math.isfinite(theta[sel[i]]):
            return bad
    if not _all_finite(guess) or not _all_finite(params):
        return bad
    x, status, it = _fk(model.closure_and_jacobian, d, theta, sel, params, guess)
    return FKResult(np.array(x), status, it)


def _fk(cj, d, theta, sel, params, guess):
    n, np_ = d.npose, d.npose
    sel = _with_passive(d, sel)
    x = list(guess)
    for it in range(1, FK_MAX_ITER + 1):
        step, size = 0.0, 1.0
        g, J = cj(x, theta, params)
        g, J = _fl(g), _fl(J)
        b = [-g[s] for s in sel]
        a = [J[s * np_ + j] for s in sel for j in range(np_)]
        status = _solve(n, a, b, 1)
        if status != OK:
            return x, status, it
        for j in range(np_):
            x[j] += b[j]
            if abs(b[j]) > step:
                step = abs(b[j])
            if abs(x[j]) > size:
                size = abs(x[j])
        if not math.isfinite(step) or not _all_finite(x):
            return x, NO_CONVERGENCE, it
        if step <= 1e-13 * size:
            _canonical_pose(d, x)
            return x, OK, it
    return x, NO_CONVERGENCE, FK_MAX_ITER


def _wrap(a):
    """a in (-pi, pi], the same angle (as mrp_wrap)."""
    a = math.fmod(a, _TWO_PI)
    if a > _PI:
        a -= _TWO_PI
    elif a <= -_PI:
        a += _TWO_PI
    return a


def _canonical_pose(d, x):
    """x's orientation in its canonical range, in place (as mrp_canonical_pose): planar phi in
    (-pi, pi]; spatial pitch in [-pi/2, pi/2] ((roll + pi, pi - pitch, yaw + pi) is the same
    rotation), roll and yaw in (-pi, pi]."""
    o, angles = d.orientation, d.nplatform - d.orientation
    if angles == 1:
        x[o] = _wrap(x[o])
    elif angles == 3:
        pitch = _wrap(x[o + 1])
        if pitch > _HALF_PI or pitch < -_HALF_PI:
            pitch = (_PI if pitch > 0.0 else -_PI) - pitch
            x[o] += _PI
            x[o + 2] += _PI
        x[o + 1] = pitch
        x[o] = _wrap(x[o])
        x[o + 2] = _wrap(x[o + 2])


# ---------------------------------------------------------------- motion reversal points


def _mrp_system(model, d, locked, subset, theta, params, x, with_gp):
    """Newton system of the MRP: rows g_locked = 0 and F_subset = 0. Returns (b, a, gp): the
    residual, its pose Jacobian (dof x npose) and, if with_gp, its parameter derivative."""
    np_, nq = d.npose, d.nparams
    rows = _with_passive(d, locked[:d.dof - 1])
    g, J = model.closure_and_jacobian(x, theta, params)
    g, J = _fl(g), _fl(J)
    F, dFdx, dFdp = model.indicator_gradient(subset, x, params)
    F, dFdx, dFdp = _fl(F), _fl(dFdx), _fl(dFdp)
    Jp = _fl(model.jacobian_params(x, theta, params)) if with_gp else None
    b = [g[r] for r in rows] + [F[0]]
    a = [J[r * np_ + j] for r in rows for j in range(np_)] + dFdx
    gp = None
    if with_gp:
        gp = [Jp[r * nq + j] for r in rows for j in range(nq)] + dFdp
    return b, a, gp


def mrp(model, scheme, k, theta, params=None, guess=None, radius=0.25) -> MRPResult:
    """MRP of passive actuator SCHEMES[scheme].passive[k] with the locked actuators at
    theta[locked] (other entries not read), as mrp_mrp: Newton on {g_l = 0, F_(l+i) = 0} from
    `guess` (default HOME), steps longer than radius/4 shortened; MRP_NOT_FOUND when an iterate
    leaves the max-norm ball of `radius` about the guess, SINGULAR when the system or the driver
    is singular. The readings there and their parameter sensitivities by implicit
    differentiation. All outputs nan unless OK."""
    d = _dims(model)
    m, n, np_, nq = d.m, d.dof, d.npose, d.nparams
    theta = _vector(theta, m, "theta")
    params = _params_or_nominal(model, params, nq)
    guess = _vector(model.HOME if guess is None else guess, np_, "guess")
    radius = float(radius)
    sc = _scheme(model, scheme)
    if not _passive_ok(model, sc, k) or not radius > 0.0 or not radius < _INF:
        return _mrp_fail(d, BAD_ARGUMENT, 0)
    for i in range(n - 1):
        if not math.isfinite(theta[sc.locked[i]]):
            return _mrp_fail(d, BAD_ARGUMENT, 0)
    if not _all_finite(params) or not _all_finite(guess):
        return _mrp_fail(d, BAD_ARGUMENT, 0)
    status, it, x, th, sens = _mrp(model, d, sc, _index(k), theta, params, guess, radius)
    if status != OK:
        return _mrp_fail(d, status, it)
    return MRPResult(np.array(x), np.array(th), np.array(sens).reshape(m, nq), OK, it)


def _mrp_fail(d, status, it):
    return MRPResult(np.full(d.npose, _NAN), np.full(d.m, _NAN),
                     np.full((d.m, d.nparams), _NAN), status, it)


def _mrp(model, d, sc, k, theta, params, guess, radius):
    """mrp_mrp after its argument checks: (status, iterations, x, theta_mrp, sens flat)."""
    m, n, np_, nq = d.m, d.dof, d.npose, d.nparams
    locked, subset, dsub = sc.locked, sc.indicators[k], sc.driver_subset
    x = list(guess)
    it, converged = 0, False
    for it in range(1, FK_MAX_ITER + 1):
        step, size, dist = 0.0, 1.0, 0.0
        b, a, _ = _mrp_system(model, d, locked, subset, theta, params, x, False)
        b = [-v for v in b]
        if _solve(np_, a, b, 1) != OK:
            return SINGULAR, it, None, None, None
        if not _all_finite(b[:np_]):
            return NO_CONVERGENCE, it, None, None, None  # a NaN step is no convergence
        for j in range(np_):
            if abs(b[j]) > step:
                step = abs(b[j])
        for j in range(np_):
            x[j] += b[j] * (0.25 * radius / step) if step > 0.25 * radius else b[j]
            if abs(x[j]) > size:
                size = abs(x[j])
            if abs(x[j] - guess[j]) > dist:
                dist = abs(x[j] - guess[j])
        if dist > radius:
            return MRP_NOT_FOUND, it, None, None, None
        if step <= 1e-13 * size:
            converged = True
            break
    if not converged:
        return NO_CONVERGENCE, FK_MAX_ITER, None, None, None
    # readings at the MRP, and the driver must be regular there
    th = _fl(model.ik(x, params))
    g, J = model.closure_and_jacobian(x, th, params)
    J = _fl(J)
    F = _fl(model.indicator_gradient(dsub, x, params)[0])[0]
    norms = 1.0
    for i in range(n):
        leg = locked[i] if i < n - 1 else sc.driver
        r = 0.0
        for j in range(np_):
            r += J[leg * np_ + j] * J[leg * np_ + j]
        norms *= math.sqrt(r)
    if not abs(F) > 1e-9 * norms:
        return SINGULAR, it, None, None, None
    # implicit differentiation: dx/dparams = -a^-1 gp and
    # dtheta_k/dparams = -(r_k dx/dparams + dg_k/dparams) / (dg_k/dtheta_k)
    b, a, gp = _mrp_system(model, d, locked, subset, theta, params, x, True)
    gp = [-v for v in gp]
    if _solve(np_, a, gp, nq) != OK:
        return SINGULAR, it, None, None, None
    Jp = _fl(model.jacobian_params(x, th, params))
    jt = _fl(model.jacobian_theta(x, th, params))
    sens = [0.0] * (m * nq)
    for i in range(m):
        l2 = -jt[i * m + i]
        if not l2 != 0.0:
            return SINGULAR, it, None, None, None
        for j in range(nq):
            s = Jp[i * nq + j]
            for c in range(np_):
                s += J[i * np_ + c] * gp[c * nq + j]
            sens[i * nq + j] = s / l2
    # never OK with a non-finite output (overflow near the range of doubles)
    if not _all_finite(x) or not _all_finite(th) or not _all_finite(sens):
        return NO_CONVERGENCE, it, None, None, None
    return OK, it, x, th, sens


# ---------------------------------------------------------------- 1-DOF curves


def _project(cj, d, locked, theta, params, x):
    """Minimum-norm Newton onto g_locked = 0 (x, a list, in place), as mrp_project."""
    locked = _with_passive(d, locked[:d.dof - 1])
    np_, nl = d.npose, len(locked)
    for _it in range(30):
        step, size = 0.0, 1.0
        g, J = cj(x, theta, params)
        g, J = _fl(g), _fl(J)
        y = [g[locked[i]] for i in range(nl)]
        a = [0.0] * (nl * nl)
        for i in range(nl):
            for j in range(nl):
                s = 0.0
                for c in range(np_):
                    s += J[locked[i] * np_ + c] * J[locked[j] * np_ + c]
                a[i * nl + j] = s
        if nl > 0 and _solve(nl, a, y, 1) != OK:
            return SINGULAR
        for c in range(np_):
            dc = 0.0
            for i in range(nl):
                dc -= J[locked[i] * np_ + c] * y[i]
            x[c] += dc
            if abs(dc) > step:
                step = abs(dc)
            if abs(x[c]) > size:
                size = abs(x[c])
        if not math.isfinite(step):
            return NO_CONVERGENCE
        if step <= 1e-14 * size:
            return OK
    return NO_CONVERGENCE


def _tangent(cj, d, locked, theta, params, x, prev):
    """Unit tangent t_c = (-1)^c det(J_locked without column c), oriented along prev (if not
    None), as mrp_tangent: (t, status)."""
    locked = _with_passive(d, locked[:d.dof - 1])
    np_, nl = d.npose, len(locked)
    _g, J = cj(x, theta, params)
    J = _fl(J)
    t = [0.0] * np_
    norm, rows, dot = 0.0, 1.0, 0.0
    for c in range(np_):
        a = [J[locked[i] * np_ + col] for i in range(nl) for col in range(np_) if col != c]
        t[c] = (-1.0 if c % 2 else 1.0) * (_det(nl, a) if nl > 0 else 1.0)
        norm += t[c] * t[c]
    for i in range(nl):
        r = 0.0
        for c in range(np_):
            r += J[locked[i] * np_ + c] * J[locked[i] * np_ + c]
        rows *= math.sqrt(r)
    norm = math.sqrt(norm)
    if not norm > 1e-10 * rows:
        return t, SINGULAR
    for c in range(np_):
        t[c] /= norm
        if prev is not None:
            dot += t[c] * prev[c]
    if dot < 0.0:
        t = [-v for v in t]
    return t, OK


def _locked_list(d, locked):
    out = [_index(v) for v in locked]
    if len(out) != d.dof - 1 or any(v is None or not 0 <= v < d.m for v in out):
        raise ValueError(f"locked: expected {d.dof - 1} leg indices in 0..{d.m - 1}")
    return out


def project(model, locked, theta, params, x):
    """Minimum-norm Newton from x onto the curve g_locked = 0 (mrp_project): (x, status)."""
    d = _dims(model)
    x = _vector(x, d.npose, "x")
    status = _project(model.closure_and_jacobian, d, _locked_list(d, locked),
                      _vector(theta, d.m, "theta"),
                      _params_or_nominal(model, params, d.nparams), x)
    return np.array(x), status


def tangent(model, locked, theta, params, x, prev=None):
    """Unit tangent of the curve g_locked = 0 at x, oriented along prev (mrp_tangent):
    (t, status); SINGULAR where the locked legs are singular."""
    d = _dims(model)
    t, status = _tangent(model.closure_and_jacobian, d, _locked_list(d, locked),
                         _vector(theta, d.m, "theta"),
                         _params_or_nominal(model, params, d.nparams),
                         _vector(x, d.npose, "x"),
                         None if prev is None else _vector(prev, d.npose, "prev"))
    return np.array(t), status


def trace(model, scheme, theta, params, start, step, n_steps, direction=1) -> Trace:
    """Arc-length continuation of the 1-DOF curve of SCHEMES[scheme] (locked actuators at
    theta[locked]) from `start` projected onto it, n_steps steps of length `step` in the
    direction +1 / -1 of the tangent, as mrp_trace. Returns Trace(poses (n, NPOSE), status);
    the poses so far when it stops early."""
    d = _dims(model)
    np_ = d.npose
    theta = _vector(theta, d.m, "theta")
    params = _params_or_nominal(model, params, d.nparams)
    start = _vector(model.HOME if start is None else start, np_, "start")
    step = float(step)
    n_steps = _index(n_steps)
    sc = _scheme(model, scheme)
    empty = np.zeros((0, np_))
    if (sc is None or not (step > 0.0 and step < _INF) or n_steps is None or n_steps < 0
            or direction not in (1, -1)):
        return Trace(empty, BAD_ARGUMENT)
    locked = list(sc.locked)
    for c in range(d.dof - 1):
        if not math.isfinite(theta[locked[c]]):
            return Trace(empty, BAD_ARGUMENT)
    if not _all_finite(params) or not _all_finite(start):
        return Trace(empty, BAD_ARGUMENT)
    cj = model.closure_and_jacobian
    x = list(start)
    if _project(cj, d, locked, theta, params, x) != OK or not _all_finite(x):
        return Trace(empty, NO_CONVERGENCE)
    # the curve ends where a leg can no longer reach the platform (no reading there)
    if not _all_finite(_fl(model.ik(x, params))):
        return Trace(empty, UNREACHABLE)
    poses = [x[:]]
    t, status = _tangent(cj, d, locked, theta, params, x, None)
    if status != OK:
        return Trace(np.array(poses), SINGULAR)
    t = [v * direction for v in t]
    for _n in range(1, n_steps + 1):
        dist = 0.0
        y = [x[c] + step * t[c] for c in range(np_)]
        if (not _all_finite(y) or _project(cj, d, locked, theta, params, y) != OK
                or not _all_finite(y)):
            return Trace(np.array(poses), NO_CONVERGENCE)
        t2, status = _tangent(cj, d, locked, theta, params, y, t)
        if status != OK:
            return Trace(np.array(poses), SINGULAR)
        for c in range(np_):
            if abs(y[c] - x[c]) > dist:
                dist = abs(y[c] - x[c])
        if not dist <= 3.0 * step:  # nan too
            return Trace(np.array(poses), NO_CONVERGENCE)
        if not _all_finite(_fl(model.ik(y, params))):
            return Trace(np.array(poses), UNREACHABLE)
        x, t = y, t2
        poses.append(x[:])
    return Trace(np.array(poses), OK)


# ---------------------------------------------------------------- pose fit


def _fit_from(cj, d, theta, params, x, max_iter, first=0):
    """Gauss-Newton on all closure residuals from x (a list, in place) in the coordinates
    first.. (the others held), as mrp_fit_part / mrp_fit_from."""
    np_, m = d.npose, d.rows
    n = np_ - first
    for _it in range(max_iter):
        step, size = 0.0, 1.0
        g, J = cj(x, theta, params)
        g, J = _fl(g), _fl(J)
        b = [0.0] * n
        a = [0.0] * (n * n)
        for i in range(n):
            bi = 0.0
            for r in range(m):
                bi -= J[r * np_ + first + i] * g[r]
            b[i] = bi
            for j in range(n):
                s = 0.0
                for r in range(m):
                    s += J[r * np_ + first + i] * J[r * np_ + first + j]
                a[i * n + j] = s
        if _solve(n, a, b, 1) != OK:
            return SINGULAR
        for i in range(n):
            x[first + i] += b[i]
            if abs(b[i]) > step:
                step = abs(b[i])
            if abs(x[first + i]) > size:
                size = abs(x[first + i])
        if not math.isfinite(step):
            return NO_CONVERGENCE
        # a starting guess for mrp, which refines it
        if step <= 1e-8 * size:
            return OK
    return NO_CONVERGENCE


def _fit_start(cj, d, theta, params, x):
    """A start of fit_pose, as mrp_fit_start: chain legs' joints first (platform held)."""
    if d.nplatform < d.npose:
        _fit_from(cj, d, theta, params, x, 4, d.nplatform)
    return _fit_from(cj, d, theta, params, x, 4)


def fit_from(model, theta, params, x, max_iter=8):
    """Gauss-Newton on all M closure residuals from x, at most max_iter steps (mrp_fit_from):
    (x, status)."""
    d = _dims(model)
    x = _vector(x, d.npose, "x")
    status = _fit_from(model.closure_and_jacobian, d, _vector(theta, d.m, "theta"),
                       _params_or_nominal(model, params, d.nparams), x, int(max_iter))
    return np.array(x), status


def _n_starts(d):
    spatial = d.nplatform - d.orientation == 3
    angles = d.orientation < d.nplatform
    return (6 * 9 if spatial else 6 if angles else 1), spatial, angles


def _start(d, guess, k, spatial):
    y = list(guess)
    y[d.nplatform - 1] += _TWO_PI * (k % 6) / 6.0
    if spatial:
        y[d.nplatform - 3] += _TILT[(k // 18) % 3]  # roll, then pitch (as the C)
        y[d.nplatform - 2] += _TILT[(k // 6) % 3]
    return y


#: fit_pose keeps the start from the guess (refined) unless the best start fits the readings
#: this many times better (squared closure residual, both refined): a pose on another assembly
#: branch that fits about as well (e.g. at parameters 1 mm off) is not taken (mrp_fit_pose,
#: MRP_GUESS_FACTOR).
GUESS_FACTOR = 10.0


def _cost(cj, x, theta, params):
    """Squared closure residual at x (summed in order, as the C)."""
    g = _fl(cj(x, theta, params)[0])
    c = 0.0
    for v in g:
        c += v * v
    return c


def _fit_pose(cj, d, theta, params, guess):
    n_starts, spatial, angles = _n_starts(d)
    best, found, x, cost0, y0 = _INF, False, None, _INF, None
    for k in range(n_starts):
        y = _start(d, guess, k, spatial)
        st = _fit_start(cj, d, theta, params, y)  # unconverged fits count too
        if st == SINGULAR or not _all_finite(y):
            continue
        cost = _cost(cj, y, theta, params)
        if k == 0:
            cost0, y0 = cost, y[:]
        if cost < best * (1.0 - 1e-9):
            best, found, x = cost, True, y[:]
    if not found:
        return list(guess), NO_CONVERGENCE
    _fit_from(cj, d, theta, params, x, 8)  # refine the best start (a guess for mrp)
    if cost0 > best and cost0 < _INF:
        # the guess's own start, refined the same way: kept when it fits about as well
        _fit_from(cj, d, theta, params, y0, 8)
        if _all_finite(y0) and _cost(cj, y0, theta, params) <= GUESS_FACTOR * _cost(
                cj, x, theta, params):
            x = y0
    if angles:
        last = d.nplatform - 1
        dd = x[last] - guess[last]
        x[last] = guess[last] + (dd - _TWO_PI * _floor(dd / _TWO_PI + 0.5))
    return x, OK if _all_finite(x) else NO_CONVERGENCE


def fit_pose(model, theta, params=None, guess=None):
    """Pose that best fits all readings, as mrp_fit_pose: Gauss-Newton (4 steps) from `guess`
    (default HOME) and from 5 more starts with the last pose angle turned by multiples of
    2 pi / 6 (spatial: each also with roll / pitch offsets in {0, 0.5, -0.5}); the smallest
    residual (the guess's own start unless another is GUESS_FACTOR times smaller) is refined
    (8 steps) and its last angle reported on the turn nearest the guess.
    Returns (x, status); OK means a finite pose (a starting guess for mrp), not convergence."""
    d = _dims(model)
    x, status = _fit_pose(model.closure_and_jacobian, d, _vector(theta, d.m, "theta"),
                          _params_or_nominal(model, params, d.nparams),
                          _vector(model.HOME if guess is None else guess, d.npose, "guess"))
    return np.array(x), status


# ---------------------------------------------------------------- batches (lockstep)


_BATCH_KERNELS = ("closure_and_jacobian_batch", "jacobian_theta_batch",
                  "jacobian_params_batch", "indicator_gradient_batch", "ik_batch")


def has_batch(model) -> bool:
    """True when the model has all five `_batch` kernels."""
    return all(callable(getattr(model, name, None)) for name in _BATCH_KERNELS)


#: batch=None takes the vectorised path from this many rows (records, or records x starts of
#: the pose fit) on: below it numpy's per-call overhead costs more than the loop saves
#: (bench/bench_batch_rows.py prints the crossover: about 30 rows on the 4RPR and hexapod7). Both
#: paths give the same results bit for bit, so the choice is one of speed only. A model may
#: set its own BATCH_MIN_ROWS.
BATCH_MIN_ROWS = 32


def _use_batch(model, batch, kernels=_BATCH_KERNELS, rows=None):
    """Whether to take the vectorised path: ``batch`` (None: when the model has every one of
    ``kernels`` and the call has at least the model's BATCH_MIN_ROWS ``rows``, default the
    module's; rows None: any count)."""
    lacks = [name for name in kernels if not callable(getattr(model, name, None))]
    if batch is None:
        least = getattr(model, "BATCH_MIN_ROWS", BATCH_MIN_ROWS)
        return not lacks and (rows is None or rows >= least)
    if batch and lacks:
        raise ValueError("batch=True but the model lacks " + ", ".join(lacks))
    return bool(batch)


def _columns(values, rows):
    """A list of per-entry arrays (B,) or floats -> a (rows, len(values)) array."""
    out = np.empty((rows, len(values)))
    for i, v in enumerate(values):
        out[:, i] = v  # floats broadcast
    return out


def rows_kernel(kernel):
    """A `_batch` kernel (inputs 2-D (B or 1, n) arrays, outputs (B, size)) from a straight-line
    kernel written entry by entry: kernel(*inputs, m=np) with each input a list of its columns,
    returning a list of entries (arrays (B,) or floats), or a tuple of such lists. The generated
    kernels are of that kind: one body for floats (m=math) and for batches (m=np)."""
    def batch(*inputs):
        arrays = [np.asarray(a, dtype=float) for a in inputs]
        rows = max(a.shape[0] for a in arrays)
        out = kernel(*[list(a.T) for a in arrays], m=np)
        if isinstance(out, tuple):
            return tuple(_columns(o, rows) for o in out)
        return _columns(out, rows)
    return batch


def _out(v, rows, size):
    """A batch kernel's output as a (rows, size) array (a (1, size) or (size,) one broadcast)."""
    a = np.asarray(v, dtype=float)
    if a.shape == (rows, size):
        return a
    if a.ndim == 1 and a.shape[0] == size:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != size or a.shape[0] not in (1, rows):
        raise ValueError(f"batch kernel output of shape {a.shape}, expected ({rows}, {size})")
    return np.broadcast_to(a, (rows, size))


class _Tables(NamedTuple):
    """The scheme table as arrays, for lookups over records: locked legs (S, DOF - 1), driver
    (S,), passive actuators and their indicator subsets (S, width; -1 / 0 where absent), which
    passive indices k are valid (S, width: k < MAX_PASSIVE and passive >= 0), driver subset."""
    locked: np.ndarray
    driver: np.ndarray
    passive: np.ndarray
    indicators: np.ndarray
    k_ok: np.ndarray
    dsub: np.ndarray
    #: the locked legs, then the passive constraint rows (S, NPOSE - 1): the MRP system's rows
    rows: np.ndarray


def _tables(model, d):
    schemes = model.SCHEMES
    ns = len(schemes)
    width = max([1] + [len(sc.passive) for sc in schemes])
    passive = np.full((ns, width), -1, dtype=np.int64)
    indicators = np.zeros((ns, width), dtype=np.int64)
    for s, sc in enumerate(schemes):
        passive[s, :len(sc.passive)] = sc.passive
        indicators[s, :len(sc.indicators)] = sc.indicators
    k_ok = (np.arange(width) < d.max_passive) & (passive >= 0)
    locked = np.array([list(sc.locked) for sc in schemes], dtype=np.int64).reshape(ns, d.dof - 1)
    rows = np.array([_with_passive(d, sc.locked) for sc in schemes],
                    dtype=np.int64).reshape(ns, d.npose - 1)
    return _Tables(locked, np.array([sc.driver for sc in schemes], dtype=np.int64), passive,
                   indicators, k_ok, np.array([sc.driver_subset for sc in schemes], dtype=np.int64),
                   rows)


def _indices(values, n):
    """Scheme or passive indices as int64 (n,) and the mask of the entries that are integers
    (operator.index; anything else is BAD_ARGUMENT / RECORD_BAD_SCHEME)."""
    if isinstance(values, np.ndarray) and values.dtype.kind in "iu" and values.shape == (n,):
        big = np.iinfo(np.int64).max
        ok = values <= big if values.dtype.kind == "u" else np.ones(n, dtype=bool)
        return np.where(ok, values, 0).astype(np.int64), ok
    out, ok = np.zeros(n, dtype=np.int64), np.ones(n, dtype=bool)
    for r, v in enumerate(values):
        i = _index(v)
        if i is None or not -2**62 < i < 2**62:
            ok[r] = False
        else:
            out[r] = i
    return out, ok


def _scheme_ok(tab, s, k, ok):
    """Records whose scheme index s and passive index k are valid (_passive_ok, vectorised)."""
    ns, width = tab.k_ok.shape
    ok = ok & (s >= 0) & (s < ns) & (k >= 0) & (k < width)
    if not ok.any():
        return ok
    return ok & tab.k_ok[np.where(ok, s, 0), np.where(ok, k, 0)]


def _chunks(n, size):
    """Slices of at most `size` (>= 1) rows covering range(n)."""
    size = max(1, int(size))
    return [slice(a, min(n, a + size)) for a in range(0, n, size)]


def _cj_b(model, d, X, T, P):
    g, J = model.closure_and_jacobian_batch(X, T, P)
    B = len(X)
    return _out(g, B, d.rows), _out(J, B, d.rows * d.npose).reshape(B, d.rows, d.npose)


def _ind_b(model, d, subsets, X, P):
    """indicator_gradient_batch per distinct subset: F (B,) (each row's own subset), dFdx,
    dFdp."""
    B = len(X)
    F = np.empty(B)
    dFdx = np.empty((B, d.npose))
    dFdp = np.empty((B, d.nparams))
    for s in np.unique(subsets):
        sel = subsets == s
        f, fx, fp = model.indicator_gradient_batch(int(s), X[sel], P)
        n = int(sel.sum())
        F[sel] = _out(f, n, 1)[:, 0]
        dFdx[sel] = _out(fx, n, d.npose)
        dFdp[sel] = _out(fp, n, d.nparams)
    return F, dFdx, dFdp


def _max_abs(v, init):
    """Row-wise max(init, |v_j|) skipping nan, as the C's `if (fabs(v) > m) m = fabs(v)`."""
    out = np.full(v.shape[0], init)
    av = np.abs(v)
    for j in range(v.shape[1]):
        out = np.where(av[:, j] > out, av[:, j], out)
    return out


def _solve_b(a, b):
    """_solve for a batch, in place: a (B, n, n), b (B, n, nrhs); returns the rows that are not
    SINGULAR. The same elementwise operations, pivots chosen per row."""
    B, n = a.shape[0], a.shape[1]
    ok = np.ones(B, dtype=bool)
    if n == 0:
        return ok
    scale = np.fmax.reduce(np.abs(a).reshape(B, n * n), axis=1, initial=0.0)
    ok &= (scale > 0.0) & np.isfinite(scale)
    rows = np.arange(B)
    for k in range(n):
        # the first row of the largest |a_ik|, i >= k (nan never beats; a nan a_kk stays)
        v = np.abs(a[:, k:, k])
        p = k + np.argmax(np.where(np.isnan(v), -1.0, v), axis=1)
        p = np.where(np.isnan(v[:, 0]), k, p)
        best = np.abs(a[rows, p, k])
        ok &= best > 1e-13 * scale
        sw = p != k
        if sw.any():
            r, q = rows[sw], p[sw]
            a[r, k], a[r, q] = a[r, q].copy(), a[r, k].copy()
            b[r, k], b[r, q] = b[r, q].copy(), b[r, k].copy()
        piv = a[:, k, k].copy()
        # every row below at once: each reads only row k, as the scalar row loop
        f = (a[:, k + 1:, k] / piv[:, None])[:, :, None]
        a[:, k + 1:, k:] -= f * a[:, k, None, k:]
        b[:, k + 1:, :] -= f * b[:, k, None, :]
    for k in range(n - 1, -1, -1):
        s = b[:, k, :].copy()
        for j in range(k + 1, n):
            s -= a[:, k, j, None] * b[:, j, :]
        b[:, k, :] = s / a[:, k, k, None]
    return ok


def _fit_from_b(model, d, T, P, X, max_iter, first=0):
    """_fit_from for a batch (X (B, NPOSE) in place; coordinates first.. only, the others
    held): statuses (B,)."""
    B, np_, m = len(X), d.npose, d.rows
    n = np_ - first
    status = np.full(B, NO_CONVERGENCE)
    act = np.arange(B)
    for _it in range(max_iter):
        if act.size == 0:
            break
        xa = X[act]
        g, J = _cj_b(model, d, xa, T[act], P)
        b = np.zeros((len(act), n))
        a = np.zeros((len(act), n, n))
        for r in range(m):
            Jr = J[:, r, first:]
            b = b - Jr * g[:, r, None]
            a = a + Jr[:, :, None] * Jr[:, None, :]
        rhs = b[:, :, None].copy()
        ok = _solve_b(a, rhs)
        b = rhs[:, :, 0]
        status[act[~ok]] = SINGULAR
        act, xa, b = act[ok], xa[ok], b[ok]
        xa[:, first:] = xa[:, first:] + b
        X[act] = xa
        step = _max_abs(b, 0.0)
        size = _max_abs(xa[:, first:], 1.0)
        bad = ~np.isfinite(step)
        done = ~bad & (step <= 1e-8 * size)
        status[act[bad]] = NO_CONVERGENCE
        status[act[done]] = OK
        act = act[~bad & ~done]
    return status


def _sq_b(g, m):
    """Per row of g (B, >= m): the sum of squares of its first m entries, in order."""
    c = np.zeros(len(g))
    for i in range(m):
        c = c + g[:, i] * g[:, i]
    return c


def _fit_pose_b(model, d, T, P, G):
    """_fit_pose for a batch: T (B, M) readings, G (B, NPOSE) guesses: (X, statuses). The
    starts of all records run as one batch (row r * n_starts + k: start k of record r); the
    best start of each record is then chosen in the order of the C."""
    B, np_, last = len(T), d.npose, d.nplatform - 1
    n_starts, spatial, angles = _n_starts(d)
    ks = np.tile(np.arange(n_starts), B)
    Y = np.repeat(G, n_starts, axis=0)
    Y[:, last] += np.array([_TWO_PI * (k % 6) / 6.0 for k in range(n_starts)])[ks]
    if spatial:
        Y[:, last - 2] += np.array([_TILT[(k // 18) % 3] for k in range(n_starts)])[ks]
        Y[:, last - 1] += np.array([_TILT[(k // 6) % 3] for k in range(n_starts)])[ks]
    TT = np.repeat(T, n_starts, axis=0)
    if d.nplatform < np_:  # _fit_start: chain legs' joints first (platform held)
        _fit_from_b(model, d, TT, P, Y, 4, d.nplatform)
    st = _fit_from_b(model, d, TT, P, Y, 4)  # unconverged fits count too
    usable = ((st != SINGULAR) & np.isfinite(Y).all(axis=1)).reshape(B, n_starts)
    g = _cj_b(model, d, Y, TT, P)[0]
    cost = _sq_b(g, d.rows).reshape(B, n_starts)
    Y = Y.reshape(B, n_starts, np_)
    best = np.full(B, _INF)
    found = np.zeros(B, dtype=bool)
    X = G.copy()
    for k in range(n_starts):
        better = usable[:, k] & (cost[:, k] < best * (1.0 - 1e-9))
        best = np.where(better, cost[:, k], best)
        found |= better
        X[better] = Y[better, k]
    own = found & usable[:, 0] & (cost[:, 0] > best) & (cost[:, 0] < _INF)  # as _fit_pose
    Y0 = Y[:, 0].copy()
    status = np.full(B, NO_CONVERGENCE)
    f = np.flatnonzero(found)
    if f.size:
        Xf = X[f]
        _fit_from_b(model, d, T[f], P, Xf, 8)  # refine the best start (a guess for mrp)
        o = np.flatnonzero(own[f])
        if o.size:  # the guess's own start, refined the same way: kept if about as good
            Yo = Y0[f[o]]
            _fit_from_b(model, d, T[f[o]], P, Yo, 8)
            c0 = _sq_b(_cj_b(model, d, Yo, T[f[o]], P)[0], d.rows)
            cb = _sq_b(_cj_b(model, d, Xf[o], T[f[o]], P)[0], d.rows)
            keep = np.isfinite(Yo).all(axis=1) & (c0 <= GUESS_FACTOR * cb)
            Xf[o[keep]] = Yo[keep]
        if angles:
            dd = Xf[:, last] - G[f, last]
            Xf[:, last] = G[f, last] + (dd - _TWO_PI * np.floor(dd / _TWO_PI + 0.5))
        X[f] = Xf
        status[f] = np.where(np.isfinite(Xf).all(axis=1), OK, NO_CONVERGENCE)
    X[~found] = G[~found]
    return X, status


def _system_b(model, d, locked, subsets, T, P, X, with_gp):
    """_mrp_system for a batch: locked (B, NPOSE - 1) rows (the locked legs, then the passive
    constraints: _Tables.rows), subsets (B,)."""
    B = len(X)
    g, J = _cj_b(model, d, X, T, P)
    F, dFdx, dFdp = _ind_b(model, d, subsets, X, P)
    rows = np.arange(B)[:, None]
    b = np.concatenate((g[rows, locked], F[:, None]), axis=1)
    a = np.concatenate((J[rows, locked], dFdx[:, None, :]), axis=1)
    gp = None
    if with_gp:
        Jp = _out(model.jacobian_params_batch(X, T, P), B, d.rows * d.nparams)
        Jp = Jp.reshape(B, d.rows, d.nparams)
        gp = np.concatenate((Jp[rows, locked], dFdp[:, None, :]), axis=1)
    return b, a, gp


def _mrp_b(model, d, tab, schemes, ks, T, P, G, radius):
    """_mrp for a batch of records that passed the argument checks (schemes (B,), ks (B,)
    int arrays, tab: _tables): (status, iterations, x, theta, sens) arrays; outputs nan unless
    OK."""
    B, m, n, np_, nq = len(T), d.m, d.dof, d.npose, d.nparams
    locked = tab.locked[schemes]
    rows = tab.rows[schemes]
    driver = tab.driver[schemes]
    subset = tab.indicators[schemes, ks]
    dsub = tab.dsub[schemes]
    status = np.full(B, NO_CONVERGENCE)
    iters = np.zeros(B, dtype=int)
    X = G.copy()
    conv = np.zeros(B, dtype=bool)
    act = np.arange(B)
    q = 0.25 * radius
    for it in range(1, FK_MAX_ITER + 1):
        if act.size == 0:
            break
        xa = X[act]
        b, a, _ = _system_b(model, d, rows[act], subset[act], T[act], P, xa, False)
        b = -b
        rhs = b[:, :, None].copy()
        ok = _solve_b(a, rhs)
        b = rhs[:, :, 0]
        iters[act] = it
        status[act[~ok]] = SINGULAR
        act, xa, b = act[ok], xa[ok], b[ok]
        step = _max_abs(b, 0.0)
        bad = ~np.isfinite(b).all(axis=1)  # a NaN step is no convergence
        status[act[bad]] = NO_CONVERGENCE
        act, xa, b, step = act[~bad], xa[~bad], b[~bad], step[~bad]
        short = step > q
        factor = np.where(short, q / np.where(short, step, 1.0), 1.0)
        xa = xa + np.where(short[:, None], b * factor[:, None], b)
        X[act] = xa
        size = _max_abs(xa, 1.0)
        dist = _max_abs(xa - G[act], 0.0)
        away = dist > radius
        status[act[away]] = MRP_NOT_FOUND
        done = ~away & (step <= 1e-13 * size)
        conv[act[done]] = True
        act = act[~away & ~done]
    c = np.flatnonzero(conv)
    x_out = np.full((B, np_), _NAN)
    th_out = np.full((B, m), _NAN)
    sens_out = np.full((B, m, nq), _NAN)
    if c.size == 0:
        return status, iters, x_out, th_out, sens_out
    xc, Tc = X[c], T[c]
    th = _out(model.ik_batch(xc, P), len(c), m)
    _g, J = _cj_b(model, d, xc, th, P)
    F = _ind_b(model, d, dsub[c], xc, P)[0]
    legs = np.concatenate((locked[c], driver[c, None]), axis=1)
    Jl = J[np.arange(len(c))[:, None], legs]  # (C, n, np)
    norms = np.ones(len(c))
    for i in range(n):
        r = np.zeros(len(c))
        for j in range(np_):
            r = r + Jl[:, i, j] * Jl[:, i, j]
        norms = norms * np.sqrt(r)
    ok = np.abs(F) > 1e-9 * norms
    _b, a, gp = _system_b(model, d, rows[c], subset[c], Tc, P, xc, True)
    gp = -gp
    ok &= _solve_b(a, gp)
    Jp = _out(model.jacobian_params_batch(xc, th, P), len(c), d.rows * nq).reshape(
        len(c), d.rows, nq)[:, :m]
    J = J[:, :m]
    jt = _out(model.jacobian_theta_batch(xc, th, P), len(c), m * m).reshape(len(c), m, m)
    l2 = -np.diagonal(jt, axis1=1, axis2=2)  # (C, m)
    ok &= (l2 != 0.0).all(axis=1)
    s = Jp.copy()
    for cc in range(np_):
        s = s + J[:, :, cc, None] * gp[:, None, cc, :]
    sens = s / l2[:, :, None]
    status[c[~ok]] = SINGULAR
    fin = (np.isfinite(xc).all(axis=1) & np.isfinite(th).all(axis=1)
           & np.isfinite(sens).all(axis=(1, 2)))
    status[c[ok & ~fin]] = NO_CONVERGENCE
    good = ok & fin
    status[c[good]] = OK
    x_out[c[good]] = xc[good]
    th_out[c[good]] = th[good]
    sens_out[c[good]] = sens[good]
    return status, iters, x_out, th_out, sens_out


def _mrp_checked(d, tab, s, s_ok, k, k_ok, T, P, G, radius):
    """Argument checks of mrp per record, vectorised: the mask of the valid records."""
    B = len(T)
    if not (radius > 0.0 and radius < _INF) or not np.isfinite(P).all():
        return np.zeros(B, dtype=bool)
    valid = _scheme_ok(tab, s, k, s_ok & k_ok) & np.isfinite(G).all(axis=1)
    if valid.any() and d.dof > 1:
        legs = tab.locked[np.where(valid, s, 0)]
        valid &= np.isfinite(T[np.arange(B)[:, None], legs]).all(axis=1)
    return valid


def _mrp_many(model, d, scheme, k, T, P, G, radius, batch, chunk=None):
    """mrp of every record (T (B, M) readings, G (B, NPOSE) guesses, P params list); with
    batch, CHUNK (or `chunk`) records at a time through the batch kernels."""
    B, m, np_, nq = len(T), d.m, d.npose, d.nparams
    if not batch:
        out = [mrp(model, scheme[r], k[r], T[r], P, G[r], radius) for r in range(B)]
        return MRPBatch(np.array([o.x for o in out]).reshape(B, np_),
                        np.array([o.theta for o in out]).reshape(B, m),
                        np.array([o.dtheta_dparams for o in out]).reshape(B, m, nq),
                        np.array([o.status for o in out], dtype=int),
                        np.array([o.iterations for o in out], dtype=int))
    status = np.full(B, BAD_ARGUMENT)
    iters = np.zeros(B, dtype=int)
    x = np.full((B, np_), _NAN)
    th = np.full((B, m), _NAN)
    sens = np.full((B, m, nq), _NAN)
    tab = _tables(model, d)
    s, s_ok = _indices(scheme, B)
    kk, k_ok = _indices(k, B)
    Parr = np.asarray(P, dtype=float)
    v = np.flatnonzero(_mrp_checked(d, tab, s, s_ok, kk, k_ok, T, Parr, G, radius))
    for c in _chunks(v.size, CHUNK if chunk is None else chunk):
        r = v[c]
        with np.errstate(all="ignore"):
            res = _mrp_b(model, d, tab, s[r], kk[r], T[r], Parr[None, :], G[r], radius)
        status[r], iters[r], x[r], th[r], sens[r] = res
    return MRPBatch(x, th, sens, status, iters)


def _rows(v, n, width, what):
    a = np.array(v, dtype=float)
    if a.size == 0 and n == 0:
        return a.reshape(0, width)
    if a.ndim == 1 and a.shape[0] == width and n == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape != (n, width):
        raise ValueError(f"{what}: expected shape ({n}, {width}), got {a.shape}")
    return a


def mrp_many(model, scheme, k, thetas, params=None, guesses=None, radius=0.25, *,
             batch=None, chunk=None) -> MRPBatch:
    """mrp of many records at once: record r is mrp(model, scheme[r], k[r], thetas[r], params,
    guesses[r], radius). With the model's `_batch` kernels (batch None: when it has them and
    B >= BATCH_MIN_ROWS) the records run in lockstep (CHUNK records at a time, or `chunk`:
    memory stays bounded), with the same results and statuses as the loop."""
    d = _dims(model)
    thetas = np.asarray(thetas, dtype=float)
    B = len(thetas)
    T = _rows(thetas, B, d.m, "thetas")
    P = _params_or_nominal(model, params, d.nparams)
    G = (np.tile(np.asarray(model.HOME, dtype=float), (B, 1)) if guesses is None
         else _rows(guesses, B, d.npose, "guesses"))
    scheme, k = list(scheme), list(k)
    if len(scheme) != B or len(k) != B:
        raise ValueError(f"scheme and k: expected {B} entries each")
    return _mrp_many(model, d, scheme, k, T, P, G, float(radius),
                     _use_batch(model, batch, rows=B), chunk)


def fit_pose_many(model, thetas, params=None, guess=None, *, batch=None, chunk=None):
    """fit_pose of many records (rows of thetas) from one guess (default HOME):
    (X (B, NPOSE), statuses (B,)), vectorised with the model's `_batch` kernels."""
    d = _dims(model)
    thetas = np.asarray(thetas, dtype=float)
    B = len(thetas)
    T = _rows(thetas, B, d.m, "thetas")
    P = _params_or_nominal(model, params, d.nparams)
    g = _vector(model.HOME if guess is None else guess, d.npose, "guess")
    # the pose fit needs the closure kernel only (a model without the indicator batch kernel
    # takes the vectorised path too)
    return _fit_pose_many(model, d, T, P, g,
                          _use_batch(model, batch, ("closure_and_jacobian_batch",),
                                     B * _n_starts(d)[0]), chunk)


def _fit_pose_many(model, d, T, P, guess, batch, chunk=None):
    """_fit_pose of every row of T from one guess; with batch, in pieces of at most CHUNK (or
    `chunk`) rows of records x starts."""
    B = len(T)
    if not batch:
        out = [_fit_pose(model.closure_and_jacobian, d, T[r].tolist(), P, guess)
               for r in range(B)]
        return (np.array([x for x, _ in out], dtype=float).reshape(B, d.npose),
                np.array([s for _, s in out], dtype=int))
    X, status = np.empty((B, d.npose)), np.empty(B, dtype=int)
    Parr = np.asarray(P, dtype=float)[None, :]
    per = (CHUNK if chunk is None else chunk) // _n_starts(d)[0]
    for c in _chunks(B, per):
        G = np.tile(np.asarray(guess, dtype=float), (c.stop - c.start, 1))
        with np.errstate(all="ignore"):
            X[c], status[c] = _fit_pose_b(model, d, T[c], Parr, G)
    return X, status


# ---------------------------------------------------------------- calibration

#: record_status codes (mrp_runtime.h): OK (used), a status of mrp at params0 (no model MRP near
#: the readings), or one of these; the last four plus the index of the actuator at fault
RECORD_BAD_SCHEME = 16  # scheme or passive index out of range
RECORD_BAD_WEIGHT = 17  # weight not a finite number > 0
RECORD_NOT_FINITE = 1000  # + i: reading of actuator i is NaN or infinite
RECORD_OUTSIDE_STROKE = 2000  # + i: reading of actuator i outside its stroke
RECORD_NEGATIVE_LENGTH = 3000  # + i: dg_i/dtheta_i >= 0 at HOME (the mirror of the closure)
RECORD_MODEL_OUTSIDE_STROKE = 4000  # + i: the model MRP's reading of actuator i outside


def record_reason(code) -> str:
    """The kind of a record_status code, as mrp_record_reason ("ok", "outside stroke", ...;
    the actuator is code % 1000)."""
    code = int(code)
    if code == OK:
        return "ok"
    if code == RECORD_BAD_SCHEME:
        return "bad scheme or passive index"
    if code == RECORD_BAD_WEIGHT:
        return "weight is not a finite number > 0"
    if 0 < code < 1000:
        return "no model MRP near the readings"
    return {RECORD_NOT_FINITE: "reading not finite", RECORD_OUTSIDE_STROKE: "outside stroke",
            RECORD_NEGATIVE_LENGTH: "mirror branch (negative leg length, or a crank or slider "
                                    "on its other branch)",
            RECORD_MODEL_OUTSIDE_STROKE: "model MRP outside stroke"}.get(
                code // 1000 * 1000 if code > 0 else -1, "unknown")


def _first(bad, base):
    """Per row of the boolean (n, M) `bad`: base + the first actuator flagged, -1 if none."""
    return np.where(bad.any(axis=1), base + np.argmax(bad, axis=1), -1)


def _outside_stroke(model, TH):
    """Per row of TH (n, M): the first reading outside its stroke (or not finite), -1 if none
    (mrp_outside_stroke)."""
    lo = np.asarray(model.STROKE_MIN, dtype=float)
    hi = np.asarray(model.STROKE_MAX, dtype=float)
    return _first(~((TH >= lo) & (TH <= hi)), 0)


def _screen(model, d, scheme, k, T, W, P, batch, chunk=None):
    """mrp_screen_record of every record (scheme, k: _indices pairs (ints, is an int); T (n, M),
    W (n,) or None, P params list): codes."""
    m = d.m
    (s, s_ok), (kk, k_ok) = scheme, k
    code = np.where(_scheme_ok(_tables(model, d), s, kk, s_ok & k_ok), OK, RECORD_BAD_SCHEME)
    if W is not None:
        code[(code == OK) & ~(np.isfinite(W) & (W > 0.0))] = RECORD_BAD_WEIGHT
    for c in (_first(~np.isfinite(T), RECORD_NOT_FINITE),
              np.where(_outside_stroke(model, T) >= 0,
                       RECORD_OUTSIDE_STROKE + _outside_stroke(model, T), -1)):
        code = np.where((code == OK) & (c >= 0), c, code)
    rest = np.flatnonzero(code == OK)
    if rest.size:
        # dg_i/dtheta_i = -2 (offset_i + theta_i) < 0: a positive leg length, not the mirror
        home = _vector(model.HOME, d.npose, "HOME")
        if batch:
            jt = np.empty((rest.size, m * m))
            for c in _chunks(rest.size, CHUNK if chunk is None else chunk):
                with np.errstate(all="ignore"):
                    jt[c] = _out(model.jacobian_theta_batch(
                        np.asarray(home)[None, :], T[rest[c]], np.asarray(P)[None, :]),
                        c.stop - c.start, m * m)
        else:
            jt = np.array([_fl(model.jacobian_theta(home, T[r].tolist(), P)) for r in rest])
        diag = jt.reshape(rest.size, m, m)[:, np.arange(m), np.arange(m)]
        c = _first(~(diag < 0.0), RECORD_NEGATIVE_LENGTH)
        code[rest] = np.where(c >= 0, c, OK)
    return code


def screen_records(model, scheme, k, readings, weights=None, params=None, *, batch=None):
    """record_status of each record from its data alone (mrp_screen_record): in this order
    RECORD_BAD_SCHEME, RECORD_BAD_WEIGHT, RECORD_NOT_FINITE, RECORD_OUTSIDE_STROKE,
    RECORD_NEGATIVE_LENGTH (+ the first actuator at fault), else OK."""
    d = _dims(model)
    T = np.asarray(readings, dtype=float)
    n = len(T)
    T = _rows(T, n, d.m, "readings")
    W = None if weights is None else np.asarray(weights, dtype=float).reshape(n)
    return _screen(model, d, _indices(list(scheme), n), _indices(list(k), n), T, W,
                   _params_or_nominal(model, params, d.nparams), _use_batch(model, batch, rows=n))


def _calib_eval(model, d, used, cols, p, poses, batch, chunk):
    """Residuals e[nres] and scaled Jacobian A[nres, ncal] of the used records at p
    (mrp_calib_eval): rows passive (and driver) of each record in order. poses (the Newton
    starts, one row per used record) are updated. Returns (status, e, A, failed): OK, or the
    status of the first failing record (its mrp, or RECORD_MODEL_OUTSIDE_STROKE + actuator)
    and its position among the used records."""
    scheme, k, T, w, legs = used
    out = _mrp_many(model, d, scheme, k, T, p, poses, 0.25, batch, chunk)
    st = np.where(out.status != OK, out.status, OK)
    ok = st == OK
    if ok.any():
        c = _outside_stroke(model, out.theta[ok])
        st[ok] = np.where(c >= 0, RECORD_MODEL_OUTSIDE_STROKE + c, OK)
    bad = np.flatnonzero(st != OK)
    if bad.size:
        return int(st[bad[0]]), None, None, int(bad[0])
    poses[:] = out.x
    rr = np.arange(len(T))[:, None]
    e = (w * (T[rr, legs] - out.theta[rr, legs])).reshape(-1)
    A = (-w[:, :, None] * out.dtheta_dparams[rr, legs][:, :, cols]).reshape(-1, len(cols))
    return OK, e, A, -1


def _scaled(A):
    """Column norms of A (1 for zero columns) and A with its columns scaled to unit norm."""
    s2 = _seqsum_rows(A * A)
    scale = np.where(s2 > 0.0, np.sqrt(np.where(s2 > 0.0, s2, 1.0)), 1.0)
    return scale, A / scale


def _relative_weights(W: np.ndarray, wmax: float) -> np.ndarray:
    """sqrt(W / wmax); where W / wmax underflows to 0 (1e-300 beside 1e300) sqrt(W) /
    sqrt(wmax) instead, > 0 for every weight > 0, so the residuals e / wr stay finite (C
    mrp_relative_weight)."""
    wr = np.sqrt(W / wmax)
    return np.where(wr > 0.0, wr, np.sqrt(W) / math.sqrt(wmax))


def calibrate(model, scheme, k, readings, weights=None, cal=None, use_driver=False,
              params0=None, max_iter=50, *, batch=None, chunk=None) -> Calibration:
    """Calibrate the parameters flagged in cal[NPARAMS] (default CALIBRATE) from n MRP records,
    as mrp_calibrate: record r is the MRP of passive actuator SCHEMES[scheme[r]].passive[k[r]]
    with all M readings[r] (weight weights[r], default 1; weights are relative, normalised by
    the largest used one). Gauss-Newton with Levenberg-Marquardt damping (after a rejected step,
    and on the first step when that does better) from params0 (default NOMINAL), at most
    max_iter (0..1000) iterations, converged when the undamped step is negligible (FLOOR_STEP).
    Records are screened (record_status: screen_records, then the model MRP at params0 from
    the pose that best fits the readings, its readings inside the strokes).
    Statuses: OK, NO_CONVERGENCE, RANK_DEFICIENT (null_vector: the unidentified direction),
    NO_RECORDS, BAD_ARGUMENT. lost_record / lost_status: the first record that lost its model
    MRP at the last rejected trial step (-1 / OK if none). batch: lockstep evaluation of the
    records with the model's `_batch` kernels (None: when it has them and the rows reach
    BATCH_MIN_ROWS), CHUNK records (or
    `chunk`) at a time; the same results either way. Beyond the C's outputs: null_space (all
    unidentified directions, the first is null_vector) and steps (per history row the largest
    |step| taken and the damping after it)."""
    with np.errstate(all="ignore"):  # IEEE results, as the C's (nan / inf where it gets them)
        return _calibrate(model, scheme, k, readings, weights, cal, use_driver, params0,
                          max_iter, batch, chunk)


def _longest_step(V_l, proj, sv_l, scale_l, ncal: int, lam: float) -> float:
    """The largest |component| of the step -V diag(1 / (sv^2 + lam)) proj / scale (lists), in
    the C's order of operations (mrp_longest_step)."""
    longest = 0.0
    for j in range(ncal):
        s = 0.0
        for c in range(ncal):
            s += _div(V_l[j][c] * proj[c], sv_l[c] * sv_l[c] + lam)
        if abs(-s / scale_l[j]) > longest:
            longest = abs(-s / scale_l[j])
    return longest


def _calibrate(model, scheme, k, readings, weights, cal, use_driver, params0, max_iter, batch,
               chunk):
    """calibrate, under np.errstate(all="ignore")."""
    d = _dims(model)
    m, np_, nq = d.m, d.npose, d.nparams
    T = np.asarray(readings, dtype=float)
    n = len(T)
    T = _rows(T, n, m, "readings")
    if len(scheme) != n or len(k) != n:
        raise ValueError(f"scheme and k: expected {n} entries each")
    scheme, k = _indices(scheme, n), _indices(k, n)  # (ints, is an int) each
    W = None
    if weights is not None:
        W = np.asarray(weights, dtype=float)
        if W.shape != (n,):
            raise ValueError(f"weights: expected {n} values, got shape {W.shape}")
    cal = [bool(c) for c in (model.CALIBRATE if cal is None else cal)]
    if len(cal) != nq:
        raise ValueError(f"cal: expected {nq} flags, got {len(cal)}")
    p0 = np.array(model.NOMINAL if params0 is None else params0, dtype=float)
    if p0.shape != (nq,):
        raise ValueError(f"params0: expected {nq} values, got shape {p0.shape}")
    ud = 1 if use_driver else 0
    # the pose fit runs records x starts rows, the rest one row per record
    fit_batch = _use_batch(model, batch, rows=n * _n_starts(d)[0])
    batch = _use_batch(model, batch, rows=n)
    max_iter_i = _index(max_iter)

    params = p0.copy()
    sigma = np.full(nq, _NAN)
    null_vector = np.zeros(nq)
    residuals = np.full((n, 1 + ud), _NAN)
    record_status = np.full(n, BAD_ARGUMENT)
    history, steps = [], []
    null_space = np.zeros((nq, 0))
    info = {"iterations": 0, "rank": 0, "records_used": 0, "condition": _INF,
            "rms_first": _NAN, "rms_last": _NAN, "lost_record": -1, "lost_status": OK}

    def result(status):
        hist = np.array(history, dtype=float).reshape(-1, nq + 1)
        return Calibration(status, params.copy(), sigma, residuals, record_status, hist,
                           info["iterations"], info["rank"], info["condition"],
                           info["records_used"], info["rms_first"], info["rms_last"],
                           null_vector, info["lost_record"], info["lost_status"], null_space,
                           np.array(steps, dtype=float).reshape(-1, 2))

    if max_iter_i is None or max_iter_i < 0 or max_iter_i > MAX_ITER_LIMIT:
        return result(BAD_ARGUMENT)
    max_iter = max_iter_i
    if not np.isfinite(p0).all():
        return result(BAD_ARGUMENT)
    cols = [j for j in range(nq) if cal[j]]
    ncal = len(cols)
    if ncal == 0:
        return result(BAD_ARGUMENT)

    # screening: the data alone, then the model MRP at params0 from the pose that best fits
    # the readings; excluded records keep the reason in record_status
    poses = np.zeros((n, np_))
    record_status = _screen(model, d, scheme, k, T, W, p0.tolist(), batch, chunk)
    scheme, k = scheme[0], k[0]  # the ints: every record that passed the screening has them
    cand = np.flatnonzero(record_status == OK)
    if cand.size:
        fits, _ = _fit_pose_many(model, d, T[cand], p0.tolist(),
                                 _vector(model.HOME, np_, "HOME"), fit_batch, chunk)
        scr = _mrp_many(model, d, scheme[cand], k[cand], T[cand], p0.tolist(), fits, 0.25,
                        batch, chunk)
        st = scr.status.copy()
        ok = st == OK
        if ok.any():
            c = _outside_stroke(model, scr.theta[ok])
            st[ok] = np.where(c >= 0, RECORD_MODEL_OUTSIDE_STROKE + c, OK)
        record_status[cand] = st
        poses[cand] = np.where((st == OK)[:, None], scr.x, fits)
    recs = np.flatnonzero(record_status == OK)
    info["records_used"] = len(recs)
    if len(recs) == 0:
        return result(NO_RECORDS)
    # the used records: schemes, passive indices, readings, sqrt(weight / largest), legs read
    wmax = 0.0
    if W is not None:
        for r in recs.tolist():
            if W[r] > wmax:
                wmax = float(W[r])
    wr = np.ones(len(recs)) if W is None else _relative_weights(W[recs], wmax)
    tab = _tables(model, d)
    legs = tab.passive[scheme[recs], k[recs]][:, None]
    if ud:
        legs = np.concatenate((legs, tab.driver[scheme[recs]][:, None]), axis=1)
    used = (scheme[recs], k[recs], T[recs], wr[:, None], legs)
    poses = poses[recs]

    def evaluate(p, poses_):
        return _calib_eval(model, d, used, cols, p.tolist(), poses_, batch, chunk)

    status, e, A, _failed = evaluate(params, poses)
    if status != OK:
        return result(NO_CONVERGENCE)  # lost what the screening found
    nres = len(e)
    cost = _seqsum(e * e)
    info["rms_first"] = info["rms_last"] = math.sqrt(cost / nres)
    history.append(params.tolist() + [info["rms_first"]])
    steps.append([0.0, 0.0])
    lam, outcome = 0.0, NO_CONVERGENCE
    for it in range(1, max_iter + 1):
        accepted, rank = False, 0
        biggest, size, cost2 = 0.0, 1.0, 0.0
        # column scaling, SVD of the scaled Jacobian (A is kept: the SVD works on a copy A2)
        scale, A2 = _scaled(A)
        V, sv = _jacobi(A2)
        scale_l, V_l, sv_l = scale.tolist(), V.tolist(), sv.tolist()
        smax = 0.0
        for c in range(ncal):
            if sv_l[c] > smax:
                smax = sv_l[c]
        smin, cmin = _INF, 0
        for c in range(ncal):
            if sv_l[c] > RANK_TOL * smax:
                rank += 1
            if sv_l[c] < smin:
                smin, cmin = sv_l[c], c
        info["rank"] = rank
        info["condition"] = smax / smin if smin > 0.0 else _INF
        if rank < ncal:
            for j in range(ncal):
                null_vector[cols[j]] = V_l[j][cmin] / scale_l[j]
            # every unidentified direction, the smallest singular value first (cmin)
            null = sorted((c for c in range(ncal) if not sv_l[c] > 1e-9 * smax),
                          key=lambda c: sv_l[c])
            null_space = np.zeros((nq, len(null)))
            for i, c in enumerate(null):
                for j in range(ncal):
                    null_space[cols[j], i] = V_l[j][c] / scale_l[j]
            outcome = RANK_DEFICIENT
            break
        # proj_c = (A2 column c) . e ... step = -V diag(1 / (sv^2 + lam)) proj
        proj = _seqsum_rows(A2 * e[:, None]).tolist()
        # converged when the undamped (Gauss-Newton) step is negligible, not a damped one
        gauss_newton = _longest_step(V_l, proj, sv_l, scale_l, ncal, 0.0)
        # the first step: the undamped one, unless it is more than PROBE_RATIO times as long as
        # the damped one (LAMBDA_MIN) and the damped one lowers the cost more. From the nominal
        # parameters an undamped step can throw weakly identified directions far out (their
        # linear model is poor while the others are still wrong), and the damped steps then
        # crawl back along a curved valley. The damped step is then tried first (probe), its
        # cost kept in `damped`
        lam_min = LAMBDA_MIN * smax * smax
        probe = it == 1 and gauss_newton > PROBE_RATIO * _longest_step(V_l, proj, sv_l, scale_l,
                                                                       ncal, lam_min)
        damped = _INF
        if probe:
            lam = lam_min
        pl = params.tolist()
        for _tries in range(30):
            step = [0.0] * nq
            biggest, size = 0.0, 1.0
            for j in range(ncal):
                s = 0.0
                for c in range(ncal):
                    s += V_l[j][c] * proj[c] / (sv_l[c] * sv_l[c] + lam)
                step[cols[j]] = -s / scale_l[j]
            trial = [0.0] * nq
            for j in range(nq):
                trial[j] = pl[j] + step[j]
                if abs(step[j]) > biggest:
                    biggest = abs(step[j])
                if abs(pl[j]) > size:
                    size = abs(pl[j])
            trial = np.array(trial)
            poses2 = poses.copy()
            status, e2, A2n, failed = evaluate(trial, poses2)
            if probe:  # the damped first step's cost; then the undamped step
                probe = False
                if status == OK:
                    damped = _seqsum(e2 * e2)
                lam = 0.0
                continue
            if status != OK:  # damp: a record lost its model MRP at the trial
                info["lost_record"], info["lost_status"] = int(recs[failed]), status
            else:
                cost2 = _seqsum(e2 * e2)
                if lam == 0.0 and damped < cost2:  # the damped first step does better
                    damped = _INF
                    lam = lam_min
                    continue
                if biggest <= 1e-13 * size or cost2 <= cost * (1.0 + 1e-9):
                    accepted = True
                    break
            lam = lam * 10.0 if lam * 10.0 > lam_min else lam_min
        if not accepted:
            break
        # an undamped step that no longer lowers the cost: the rounding floor is reached
        flat = lam == 0.0 and cost2 >= cost
        lam = lam / 10.0 if lam > 1e-12 * smax * smax else 0.0
        params, poses, e, A, cost = trial, poses2, e2, A2n, cost2
        info["iterations"] = it
        info["rms_last"] = math.sqrt(cost / nres)
        history.append(params.tolist() + [info["rms_last"]])
        steps.append([biggest, lam])
        if (gauss_newton <= 1e-13 * size or cost == 0.0
                or (flat and gauss_newton <= FLOOR_STEP * size)):
            outcome = OK
            break
    if outcome != RANK_DEFICIENT and nres > ncal:
        # sigma_a^2 = s^2 sum_c V_ac^2 / sv_c^2 / scale_a^2, from the SVD at the estimate
        s2 = cost / float(nres - ncal)
        scale, A2 = _scaled(A)
        V, sv = _jacobi(A2)
        scale_l, V_l, sv_l = scale.tolist(), V.tolist(), sv.tolist()
        for j in range(ncal):
            s = 0.0
            for c in range(ncal):
                s += _div(V_l[j][c] * V_l[j][c], sv_l[c] * sv_l[c])
            sigma[cols[j]] = math.sqrt(s2 * s) / scale_l[j]
    residuals[recs] = (e / np.repeat(wr, 1 + ud)).reshape(len(recs), 1 + ud)
    if outcome == OK and not (np.isfinite(params).all() and math.isfinite(info["rms_last"])
                              and np.isfinite(residuals[recs]).all()):
        outcome = NO_CONVERGENCE  # never OK with a non-finite estimate (overflow)
    return result(outcome)
