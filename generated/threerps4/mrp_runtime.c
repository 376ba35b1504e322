/*
 * mrp_runtime.c: linear algebra, Newton forward kinematics, the MRP locator with its
 * sensitivities, 1-DOF curve tracing, the pose fit and the calibration driver, for any robot
 * described by an mrp_model (mrp_runtime.h). Included by the robot's C file: all static.
 * The Python runtime (mrp_runtime.py) implements the same algorithms with the same statuses.
 */
#include <math.h>

#include "mrp_runtime.h"

/* The status checks rely on IEEE semantics (isfinite, NaN comparisons are false). */
#if defined(__FAST_MATH__) || defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error "mrp_runtime.c must not be compiled with -ffast-math or -ffinite-math-only: its checks for NaN and infinity would be removed"
#endif

/* ---------------------------------------------------------------- workspace */

typedef struct {
    double *p;
    long left;
} mrp_ws;

/* n doubles from the workspace (never null: MRP_WORK_SIZE covers every call path). */
static double *mrp_take(mrp_ws *w, long n)
{
    double *out = w->p;
    w->p += n;
    w->left -= n;
    return out;
}

static long mrp_work_size(const mrp_model *md)
{
    return MRP_WORK_SIZE(md->m + md->npassive, md->npose, md->npose, md->nparams, md->nsubsets);
}

/* Row i of a square system on `legs` (nl legs): the legs, then the passive constraint rows
 * m .. m + npassive - 1 of a lower-mobility robot. */
static int mrp_row(const mrp_model *md, const int *legs, int nl, int i)
{
    return i < nl ? legs[i] : md->m + (i - nl);
}

static const char *mrp_status_name(int status)
{
    switch (status) {
    case MRP_OK: return "ok";
    case MRP_NO_CONVERGENCE: return "no_convergence";
    case MRP_SINGULAR: return "singular";
    case MRP_BAD_ARGUMENT: return "bad_argument";
    case MRP_MRP_NOT_FOUND: return "mrp_not_found";
    case MRP_RANK_DEFICIENT: return "rank_deficient";
    case MRP_NO_RECORDS: return "no_records";
    case MRP_OUTSIDE_STROKE: return "outside_stroke";
    case MRP_UNREACHABLE: return "unreachable";
    default: return "unknown";
    }
}

/* 1 if every v[i] is finite: v - v is 0 for finite v, NaN for infinity and NaN. Branch-free
 * (an integer AND reduction the compiler may vectorise): the kernels check every output. */
static int mrp_all_finite(const double *v, long n)
{
    /* v - v is +0 exactly for finite v and NaN otherwise; two sums keep the loop short (the
     * kernels check every output with it) */
    double a = 0.0, b = 0.0;
    long i;
    for (i = 0; i + 1 < n; i += 2) {
        a += v[i] - v[i];
        b += v[i + 1] - v[i + 1];
    }
    if (i < n) a += v[i] - v[i];
    return a + b == 0.0;
}

/* ---------------------------------------------------------------- linear algebra */

/* Solve a X = B in place (a: n x n row-major, destroyed; B: n x nrhs row-major, overwritten by
 * X), partial pivoting. SINGULAR when a pivot falls below 1e-13 of the largest entry of a. */
static int mrp_solve_multi(int n, double *a, double *b, int nrhs)
{
    int i, j, k, c;
    double scale = 0.0;
    if (n == 0) return MRP_OK;
    for (i = 0; i < n * n; ++i) {
        if (fabs(a[i]) > scale) scale = fabs(a[i]);
    }
    if (!(scale > 0.0) || !isfinite(scale)) return MRP_SINGULAR;
    for (k = 0; k < n; ++k) {
        int p = k;
        double best = fabs(a[k * n + k]);
        for (i = k + 1; i < n; ++i) {
            if (fabs(a[i * n + k]) > best) {
                best = fabs(a[i * n + k]);
                p = i;
            }
        }
        if (!(best > 1e-13 * scale)) return MRP_SINGULAR;
        if (p != k) {
            double t;
            for (j = 0; j < n; ++j) {
                t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
            for (c = 0; c < nrhs; ++c) {
                t = b[k * nrhs + c];
                b[k * nrhs + c] = b[p * nrhs + c];
                b[p * nrhs + c] = t;
            }
        }
        for (i = k + 1; i < n; ++i) {
            const double f = a[i * n + k] / a[k * n + k];
            for (j = k; j < n; ++j) a[i * n + j] -= f * a[k * n + j];
            for (c = 0; c < nrhs; ++c) b[i * nrhs + c] -= f * b[k * nrhs + c];
        }
    }
    for (k = n - 1; k >= 0; --k) {
        for (c = 0; c < nrhs; ++c) {
            double s = b[k * nrhs + c];
            for (j = k + 1; j < n; ++j) s -= a[k * n + j] * b[j * nrhs + c];
            b[k * nrhs + c] = s / a[k * n + k];
        }
    }
    return MRP_OK;
}

/* mrp_solve_multi with one right-hand side: the same arithmetic on every entry that is read
 * again (the columns left of the pivot are not updated: no later step reads them), without
 * the loops over right-hand sides; the Newton steps of FK, the pose fit and the MRP call it. */
static int mrp_solve(int n, double *a, double *b)
{
    int i, j, k;
    double scale = 0.0;
    if (n == 0) return MRP_OK;
    for (i = 0; i < n * n; ++i) {
        if (fabs(a[i]) > scale) scale = fabs(a[i]);
    }
    if (!(scale > 0.0) || !isfinite(scale)) return MRP_SINGULAR;
    for (k = 0; k < n; ++k) {
        double *ak = a + k * n, best = fabs(ak[k]);
        int p = k;
        for (i = k + 1; i < n; ++i) {
            if (fabs(a[i * n + k]) > best) {
                best = fabs(a[i * n + k]);
                p = i;
            }
        }
        if (!(best > 1e-13 * scale)) return MRP_SINGULAR;
        if (p != k) {
            double *ap = a + p * n, t;
            for (j = k; j < n; ++j) {
                t = ak[j];
                ak[j] = ap[j];
                ap[j] = t;
            }
            t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        for (i = k + 1; i < n; ++i) {
            double *ai = a + i * n;
            const double f = ai[k] / ak[k];
            for (j = k + 1; j < n; ++j) ai[j] -= f * ak[j];
            b[i] -= f * b[k];
        }
    }
    for (k = n - 1; k >= 0; --k) {
        double s = b[k];
        for (j = k + 1; j < n; ++j) s -= a[k * n + j] * b[j];
        b[k] = s / a[k * n + k];
    }
    return MRP_OK;
}

/* Determinant of a small n x n matrix (row-major, destroyed) by partial-pivoting elimination. */
static double mrp_det(int n, double *a)
{
    int i, j, k;
    double det = 1.0;
    for (k = 0; k < n; ++k) {
        int p = k;
        for (i = k + 1; i < n; ++i) {
            if (fabs(a[i * n + k]) > fabs(a[p * n + k])) p = i;
        }
        if (a[p * n + k] == 0.0) return 0.0;
        if (p != k) {
            for (j = 0; j < n; ++j) {
                const double t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
            det = -det;
        }
        det *= a[k * n + k];
        for (i = k + 1; i < n; ++i) {
            const double f = a[i * n + k] / a[k * n + k];
            for (j = k; j < n; ++j) a[i * n + j] -= f * a[k * n + j];
        }
    }
    return det;
}

#ifdef MRP_CHAIN_INDICATORS
/* The chain path's indicators (robots with chain legs define MRP_CHAIN_INDICATORS before
 * including this file): F_S = det[E_S; Phi_z], rows of the closure Jacobian, evaluated here
 * numerically rather than expanded into a generated program. */

/* The adjugate of a square n x n matrix a (row-major, destroyed), stable where a is singular:
 * complete-pivoting LU P a Q = L U, adj(a) = det(P) det(Q) Q adj(U) L^-1 P, where adj(U) is
 * built by back substitution that never divides by the last pivot (the small one where a has
 * rank n - 1). Rank <= n - 2 (a zero pivot before the last): adj = 0. Returns det(a).
 * work: 2 n^2 doubles; iwork: 2 n ints. */
static double mrp_adjugate(int n, double *a, double *adj, double *work, int *iwork)
{
    double *V = work, *W = work + (long)n * n;
    int *pr = iwork, *pc = iwork + n;
    int i, j, k, sign = 1;
    double det = 1.0;
    for (i = 0; i < n; ++i) pr[i] = pc[i] = i;
    for (k = 0; k < n; ++k) {
        int bi = k, bj = k;
        double best = -1.0;
        for (i = k; i < n; ++i) {
            for (j = k; j < n; ++j) {
                if (fabs(a[i * n + j]) > best) {
                    best = fabs(a[i * n + j]);
                    bi = i;
                    bj = j;
                }
            }
        }
        if (bi != k) {
            for (j = 0; j < n; ++j) {
                const double t = a[k * n + j];
                a[k * n + j] = a[bi * n + j];
                a[bi * n + j] = t;
            }
            i = pr[k]; pr[k] = pr[bi]; pr[bi] = i;
            sign = -sign;
        }
        if (bj != k) {
            for (i = 0; i < n; ++i) {
                const double t = a[i * n + k];
                a[i * n + k] = a[i * n + bj];
                a[i * n + bj] = t;
            }
            j = pc[k]; pc[k] = pc[bj]; pc[bj] = j;
            sign = -sign;
        }
        det *= a[k * n + k];
        if (a[k * n + k] == 0.0) {
            if (k < n - 1) {  /* rank <= n - 2: every (n-1)-minor vanishes */
                for (i = 0; i < n * n; ++i) adj[i] = 0.0;
                return 0.0;
            }
            break;
        }
        for (i = k + 1; i < n; ++i) {
            const double f = a[i * n + k] / a[k * n + k];
            a[i * n + k] = f;
            for (j = k + 1; j < n; ++j) a[i * n + j] -= f * a[k * n + j];
        }
    }
    /* V = adj(U): V_jj = prod_{k != j} u_kk, V_ij = -(sum_{k=i+1..j} u_ik V_kj) / u_ii */
    for (j = 0; j < n; ++j) {
        double prod = 1.0;
        for (k = 0; k < n; ++k) {
            if (k != j) prod *= a[k * n + k];
        }
        for (i = 0; i < n; ++i) V[i * n + j] = 0.0;
        V[j * n + j] = prod;
        for (i = j - 1; i >= 0; --i) {
            double acc = 0.0;
            for (k = i + 1; k <= j; ++k) acc += a[i * n + k] * V[k * n + j];
            V[i * n + j] = -acc / a[i * n + i];
        }
    }
    /* W = L^-1 (unit lower triangular) */
    for (j = 0; j < n; ++j) {
        for (i = 0; i < n; ++i) W[i * n + j] = i == j ? 1.0 : 0.0;
        for (i = j + 1; i < n; ++i) {
            double acc = 0.0;
            for (k = j; k < i; ++k) acc += a[i * n + k] * W[k * n + j];
            W[i * n + j] = -acc;
        }
    }
    /* adj(a)[pc[r]][pr[c]] = sign (V W)[r][c] */
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            double acc = 0.0;
            for (k = 0; k < n; ++k) acc += V[i * n + k] * W[k * n + j];
            adj[pc[i] * n + pr[j]] = sign * acc;
        }
    }
    return sign * det;
}

/* The indicator of a subset from the closure Jacobian J (nrows x n, row-major): F = det A,
 * A the rows rows[0..n-1] of J, and the weights of its gradient's vector-Jacobian product,
 * W (nrows x n; zero off the subset's rows): W[rows[i]][j] = adj(A)[j][i], so that
 * dF = sum_rb W_rb dJ_rb. Exact where A is singular (mrp_adjugate). work: 4 n^2 doubles; iwork:
 * 2 n ints. */
static double mrp_subset_det_weights(int n, int nrows, const int *rows, const double *J,
    double *W, double *work, int *iwork)
{
    double *a = work, *adj = work + (long)n * n, F;
    int i, j;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) a[i * n + j] = J[(long)rows[i] * n + j];
    F = mrp_adjugate(n, a, adj, work + 2L * n * n, iwork);
    for (i = 0; i < nrows * n; ++i) W[i] = 0.0;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) W[(long)rows[i] * n + j] = adj[j * n + i];
    return F;
}

/* det of the rows rows[0..n-1] of J (nrows x n): the indicator alone. work: n^2 doubles. */
static double mrp_subset_det(int n, const int *rows, const double *J, double *work)
{
    int i, j;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) work[i * n + j] = J[(long)rows[i] * n + j];
    return mrp_det(n, work);
}
#endif /* MRP_CHAIN_INDICATORS */


/* One-sided Jacobi SVD of A (rows x n, row-major, overwritten by U * diag(sv)): V (n x n) and
 * sv[n] (column norms at convergence, not sorted). */
static void mrp_jacobi_svd(double *A, long rows, int n, double *V, double *sv)
{
    int i, j, sweep;
    long r;
    for (i = 0; i < n * n; ++i) V[i] = 0.0;
    for (i = 0; i < n; ++i) V[i * n + i] = 1.0;
    for (sweep = 0; sweep < 60; ++sweep) {
        double off = 0.0;
        for (i = 0; i < n - 1; ++i) {
            for (j = i + 1; j < n; ++j) {
                double alpha = 0.0, beta = 0.0, gamma = 0.0, zeta, t, c, s;
                for (r = 0; r < rows; ++r) {
                    alpha += A[r * n + i] * A[r * n + i];
                    beta += A[r * n + j] * A[r * n + j];
                    gamma += A[r * n + i] * A[r * n + j];
                }
                if (gamma == 0.0 || fabs(gamma) <= 1e-15 * sqrt(alpha * beta)) continue;
                if (fabs(gamma) / sqrt(alpha * beta) > off) off = fabs(gamma) / sqrt(alpha * beta);
                zeta = (beta - alpha) / (2.0 * gamma);
                t = (zeta >= 0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                c = 1.0 / sqrt(1.0 + t * t);
                s = c * t;
                for (r = 0; r < rows; ++r) {
                    const double ai = A[r * n + i], aj = A[r * n + j];
                    A[r * n + i] = c * ai - s * aj;
                    A[r * n + j] = s * ai + c * aj;
                }
                for (r = 0; r < n; ++r) {
                    const double vi = V[r * n + i], vj = V[r * n + j];
                    V[r * n + i] = c * vi - s * vj;
                    V[r * n + j] = s * vi + c * vj;
                }
            }
        }
        if (off <= 1e-15) break;
    }
    for (i = 0; i < n; ++i) {
        double s2 = 0.0;
        for (r = 0; r < rows; ++r) s2 += A[r * n + i] * A[r * n + i];
        sv[i] = sqrt(s2);
    }
}

/* Column norms of A (rows x n; 1 for a zero column) in scale, A2 = A / scale, and the Jacobi SVD
 * of A2 (overwritten by U diag(sv)): V, sv. A is not changed. */
static void mrp_scaled_svd(const double *A, long rows, int n, double *scale, double *A2,
    double *V, double *sv)
{
    long q;
    int c;
    for (c = 0; c < n; ++c) {
        double s2 = 0.0;
        for (q = 0; q < rows; ++q) s2 += A[q * n + c] * A[q * n + c];
        scale[c] = s2 > 0.0 ? sqrt(s2) : 1.0;
    }
    for (q = 0; q < rows; ++q) {
        for (c = 0; c < n; ++c) A2[q * n + c] = A[q * n + c] / scale[c];
    }
    mrp_jacobi_svd(A2, rows, n, V, sv);
}

/* ---------------------------------------------------------------- tables */

static const int *mrp_scheme_row(const mrp_model *md, int s)
{
    return md->schemes + (long)s * (md->dof + 2 * md->max_passive + 1);
}

/* locked (dof - 1 entries), driver, passive, indicator subsets and driver subset of scheme s. */
static int mrp_scheme(const mrp_model *md, int s, const int **locked, int *driver,
    const int **passive, const int **indicators, int *driver_subset)
{
    const int *row;
    if (s < 0 || s >= md->nschemes) return MRP_BAD_ARGUMENT;
    row = mrp_scheme_row(md, s);
    *locked = row;
    *driver = row[md->dof - 1];
    *passive = row + md->dof;
    *indicators = row + md->dof + md->max_passive;
    *driver_subset = row[md->dof + 2 * md->max_passive];
    return MRP_OK;
}

/* ---------------------------------------------------------------- forward kinematics */

/* a in (-pi, pi], the same angle. */
static double mrp_wrap(double a)
{
    const double pi = 3.14159265358979323846, two_pi = 6.28318530717958647692;
    a = fmod(a, two_pi);
    if (a > pi) a -= two_pi;
    else if (a <= -pi) a += two_pi;
    return a;
}

/* The orientation of pose x in its canonical range, the same platform placement: planar phi in
 * (-pi, pi]; spatial roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) with pitch in
 * [-pi/2, pi/2] ((roll + pi, pi - pitch, yaw + pi) is the same rotation) and roll, yaw in
 * (-pi, pi]. Point platforms have no orientation. */
static void mrp_canonical_pose(const mrp_model *md, double *x)
{
    const int o = md->orientation, angles = md->nplatform - md->orientation;
    const double pi = 3.14159265358979323846, half_pi = 1.57079632679489661923;
    if (angles == 1) {
        x[o] = mrp_wrap(x[o]);
    } else if (angles == 3) {
        double pitch = mrp_wrap(x[o + 1]);
        if (pitch > half_pi || pitch < -half_pi) {
            pitch = (pitch > 0.0 ? pi : -pi) - pitch;
            x[o] += pi;
            x[o + 2] += pi;
        }
        x[o + 1] = pitch;
        x[o] = mrp_wrap(x[o]);
        x[o + 2] = mrp_wrap(x[o + 2]);
    }
}

/* Newton on the dof legs `select` and the passive constraints from guess (x: npose); a
 * converged pose is reported in its canonical range (mrp_canonical_pose). */
static int mrp_fk(const mrp_model *md, mrp_ws w, const double *theta, const int *select,
    const double *params, const double *guess, double *x, int *iterations)
{
    const int n = md->npose, np = md->npose, rows = md->m + md->npassive;
    double *g = mrp_take(&w, rows), *J = mrp_take(&w, (long)rows * np);
    double *a = mrp_take(&w, (long)n * n), *b = mrp_take(&w, n);
    int i, j, it, status;
    *iterations = 0;
    for (i = 0; i < md->dof; ++i) {
        if (select[i] < 0 || select[i] >= md->m) return MRP_BAD_ARGUMENT;
        for (j = 0; j < i; ++j) {
            if (select[j] == select[i]) return MRP_BAD_ARGUMENT;
        }
        if (!isfinite(theta[select[i]])) return MRP_BAD_ARGUMENT;
    }
    if (!mrp_all_finite(guess, np) || !mrp_all_finite(params, md->nparams))
        return MRP_BAD_ARGUMENT;
    for (i = 0; i < np; ++i) x[i] = guess[i];
    for (it = 1; it <= MRP_FK_MAX_ITER; ++it) {
        double step = 0.0, size = 1.0;
        md->closure_and_jacobian(x, theta, params, g, J);
        for (i = 0; i < n; ++i) {
            const int r = mrp_row(md, select, md->dof, i);
            b[i] = -g[r];
            for (j = 0; j < np; ++j) a[i * n + j] = J[r * np + j];
        }
        status = mrp_solve(n, a, b);
        *iterations = it;
        if (status != MRP_OK) return status;
        for (j = 0; j < np; ++j) {
            x[j] += b[j];
            if (fabs(b[j]) > step) step = fabs(b[j]);
            if (fabs(x[j]) > size) size = fabs(x[j]);
        }
        if (!isfinite(step) || !mrp_all_finite(x, np)) return MRP_NO_CONVERGENCE;
        if (step <= 1e-13 * size) {
            mrp_canonical_pose(md, x);
            return MRP_OK;
        }
    }
    return MRP_NO_CONVERGENCE;
}

/* ---------------------------------------------------------------- motion reversal points */

/* Newton system of the MRP with indicator `subset` and `locked` held: rows g_l = 0 and
 * F_subset = 0, with the passive constraint rows after the locked ones (an npose x npose
 * system in the pose). Fills residual b, Jacobian a (if non-null), and the parameter derivative
 * gp (npose x nparams, if non-null). */
static void mrp_mrp_system(const mrp_model *md, mrp_ws w, const int *locked, int subset,
    const double *theta, const double *params, const double *x, double *b, double *a,
    double *gp)
{
    const int np = md->npose, nq = md->nparams, n = md->npose, rows = md->m + md->npassive;
    double *g = mrp_take(&w, rows), *J = mrp_take(&w, (long)rows * np);
    double F, *dFdx = mrp_take(&w, np);
    double *dFdp = mrp_take(&w, nq), *Jp = mrp_take(&w, (long)rows * nq);
    int i, j;
    md->closure_and_jacobian(x, theta, params, g, J);
    md->indicator_gradient(subset, x, params, &F, dFdx, dFdp);
    if (gp) md->jacobian_params(x, theta, params, Jp);
    for (i = 0; i < n - 1; ++i) {
        const int r = mrp_row(md, locked, md->dof - 1, i);
        b[i] = g[r];
        if (a) {
            for (j = 0; j < np; ++j) a[i * np + j] = J[r * np + j];
        }
        if (gp) {
            for (j = 0; j < nq; ++j) gp[i * nq + j] = Jp[r * nq + j];
        }
    }
    b[n - 1] = F;
    if (a) {
        for (j = 0; j < np; ++j) a[(n - 1) * np + j] = dFdx[j];
    }
    if (gp) {
        for (j = 0; j < nq; ++j) gp[(n - 1) * nq + j] = dFdp[j];
    }
}

/* MRP of passive actuator passive[k] of `scheme` with the locked actuators at theta[locked]:
 * Newton on {g_l = 0, F_{l+i} = 0} from guess, steps longer than radius/4 shortened; readings
 * at the MRP and their parameter sensitivities by implicit differentiation. */
static int mrp_mrp(const mrp_model *md, mrp_ws w, int scheme, int k, const double *theta,
    const double *params, const double *guess, double radius, double *x, double *theta_mrp,
    double *dtheta_dparams, int *iterations)
{
    const int np = md->npose, nq = md->nparams, n = md->npose, m = md->m;
    const int rows = m + md->npassive;
    const int *locked = 0, *passive = 0, *inds = 0;
    int driver = 0, dsub = 0, i, j, it, status;
    double *b = mrp_take(&w, n), *a = mrp_take(&w, (long)n * n);
    double *gp = mrp_take(&w, (long)n * nq), *th = mrp_take(&w, m);
    double *J = mrp_take(&w, (long)rows * np), *Jp = mrp_take(&w, (long)rows * nq);
    double *g = mrp_take(&w, rows), F = 0.0;
    double *dFdx = mrp_take(&w, np), *dFdp = mrp_take(&w, nq), *jt = mrp_take(&w, (long)m * m);
    *iterations = 0;
    if (mrp_scheme(md, scheme, &locked, &driver, &passive, &inds, &dsub) != MRP_OK
        || k < 0 || k >= md->max_passive || passive[k] < 0 || !(radius > 0.0)
        || !(radius < HUGE_VAL))
        return MRP_BAD_ARGUMENT;
    for (i = 0; i < md->dof - 1; ++i) {
        if (!isfinite(theta[locked[i]])) return MRP_BAD_ARGUMENT;
    }
    if (!mrp_all_finite(params, nq) || !mrp_all_finite(guess, np)) return MRP_BAD_ARGUMENT;
    for (i = 0; i < np; ++i) x[i] = guess[i];
    for (it = 1; it <= MRP_FK_MAX_ITER; ++it) {
        double step = 0.0, size = 1.0, dist = 0.0;
        mrp_mrp_system(md, w, locked, inds[k], theta, params, x, b, a, 0);
        for (i = 0; i < n; ++i) b[i] = -b[i];
        status = mrp_solve(n, a, b);
        *iterations = it;
        if (status != MRP_OK) return MRP_SINGULAR;
        if (!mrp_all_finite(b, np)) return MRP_NO_CONVERGENCE; /* a NaN step is no convergence */
        for (j = 0; j < np; ++j) {
            if (fabs(b[j]) > step) step = fabs(b[j]);
        }
        for (j = 0; j < np; ++j) {
            x[j] += step > 0.25 * radius ? b[j] * (0.25 * radius / step) : b[j];
            if (fabs(x[j]) > size) size = fabs(x[j]);
            if (fabs(x[j] - guess[j]) > dist) dist = fabs(x[j] - guess[j]);
        }
        if (dist > radius) return MRP_MRP_NOT_FOUND;
        if (step <= 1e-13 * size) break;
    }
    if (it > MRP_FK_MAX_ITER) return MRP_NO_CONVERGENCE;
    /* readings at the MRP, and the driver must be regular there */
    md->ik(x, params, th);
    md->closure_and_jacobian(x, th, params, g, J);
    md->indicator_gradient(dsub, x, params, &F, dFdx, dFdp);
    {
        double norms = 1.0;
        for (i = 0; i < md->dof; ++i) {
            const int leg = i < md->dof - 1 ? locked[i] : driver;
            double r = 0.0;
            for (j = 0; j < np; ++j) r += J[leg * np + j] * J[leg * np + j];
            norms *= sqrt(r);
        }
        if (!(fabs(F) > 1e-9 * norms)) return MRP_SINGULAR;
    }
    /* implicit differentiation: dx/dparams = -a^-1 gp and
     * dtheta_k/dparams = -(r_k dx/dparams + dg_k/dparams) / (dg_k/dtheta_k) */
    mrp_mrp_system(md, w, locked, inds[k], theta, params, x, b, a, gp);
    for (i = 0; i < n * nq; ++i) gp[i] = -gp[i];
    if (mrp_solve_multi(n, a, gp, nq) != MRP_OK) return MRP_SINGULAR;
    md->jacobian_params(x, th, params, Jp);
    md->jacobian_theta(x, th, params, jt);
    for (i = 0; i < m; ++i) {
        const double l2 = -jt[i * m + i];
        if (!(l2 != 0.0)) return MRP_SINGULAR;
        for (j = 0; j < nq; ++j) {
            double s = Jp[i * nq + j];
            int c;
            for (c = 0; c < np; ++c) s += J[i * np + c] * gp[c * nq + j];
            dtheta_dparams[i * nq + j] = s / l2;
        }
        theta_mrp[i] = th[i];
    }
    /* never OK with a non-finite output (overflow near the range of doubles) */
    if (!mrp_all_finite(x, np) || !mrp_all_finite(theta_mrp, m)
        || !mrp_all_finite(dtheta_dparams, (long)m * nq))
        return MRP_NO_CONVERGENCE;
    return MRP_OK;
}

/* ---------------------------------------------------------------- 1-DOF curves */

/* Minimum-norm Newton onto g_locked = 0 (x in place). */
static int mrp_project(const mrp_model *md, mrp_ws w, const int *locked, const double *theta,
    const double *params, double *x)
{
    const int np = md->npose, nl = md->npose - 1, rows = md->m + md->npassive;
    double *g = mrp_take(&w, rows), *J = mrp_take(&w, (long)rows * np);
    double *a = mrp_take(&w, (long)np * np), *y = mrp_take(&w, np);
    int i, j, c, it;
    for (it = 0; it < 30; ++it) {
        double step = 0.0, size = 1.0;
        md->closure_and_jacobian(x, theta, params, g, J);
        for (i = 0; i < nl; ++i) {
            const int ri = mrp_row(md, locked, md->dof - 1, i);
            y[i] = g[ri];
            for (j = 0; j < nl; ++j) {
                const int rj = mrp_row(md, locked, md->dof - 1, j);
                double s = 0.0;
                for (c = 0; c < np; ++c) s += J[ri * np + c] * J[rj * np + c];
                a[i * nl + j] = s;
            }
        }
        if (nl > 0 && mrp_solve(nl, a, y) != MRP_OK) return MRP_SINGULAR;
        for (c = 0; c < np; ++c) {
            double d = 0.0;
            for (i = 0; i < nl; ++i) d -= J[mrp_row(md, locked, md->dof - 1, i) * np + c] * y[i];
            x[c] += d;
            if (fabs(d) > step) step = fabs(d);
            if (fabs(x[c]) > size) size = fabs(x[c]);
        }
        if (!isfinite(step)) return MRP_NO_CONVERGENCE;
        if (step <= 1e-14 * size) return MRP_OK;
    }
    return MRP_NO_CONVERGENCE;
}

/* Unit tangent t_c = (-1)^c det(J_locked without column c), oriented along prev (if non-null). */
static int mrp_tangent(const mrp_model *md, mrp_ws w, const int *locked, const double *theta,
    const double *params, const double *x, const double *prev, double *t)
{
    const int np = md->npose, nl = md->npose - 1, nr = md->m + md->npassive;
    double *g = mrp_take(&w, nr), *J = mrp_take(&w, (long)nr * np);
    double *a = mrp_take(&w, (long)np * np);
    double norm = 0.0, rows = 1.0, dot = 0.0;
    int i, c, col, k;
    md->closure_and_jacobian(x, theta, params, g, J);
    for (c = 0; c < np; ++c) {
        for (i = 0; i < nl; ++i) {
            const int ri = mrp_row(md, locked, md->dof - 1, i);
            for (col = 0, k = 0; col < np; ++col) {
                if (col != c) a[i * nl + k++] = J[ri * np + col];
            }
        }
        t[c] = (c % 2 ? -1.0 : 1.0) * (nl > 0 ? mrp_det(nl, a) : 1.0);
        norm += t[c] * t[c];
    }
    for (i = 0; i < nl; ++i) {
        const int ri = mrp_row(md, locked, md->dof - 1, i);
        double r = 0.0;
        for (c = 0; c < np; ++c) r += J[ri * np + c] * J[ri * np + c];
        rows *= sqrt(r);
    }
    norm = sqrt(norm);
    if (!(norm > 1e-10 * rows)) return MRP_SINGULAR;
    for (c = 0; c < np; ++c) {
        t[c] /= norm;
        if (prev) dot += t[c] * prev[c];
    }
    if (dot < 0.0) {
        for (c = 0; c < np; ++c) t[c] = -t[c];
    }
    return MRP_OK;
}

/* Arc-length continuation of the 1-DOF curve of `scheme` from `start` (projected onto it):
 * poses[(n_steps + 1) * npose], *n_out points. */
static int mrp_trace(const mrp_model *md, mrp_ws w, int scheme, const double *theta,
    const double *params, const double *start, double step, int n_steps, int direction,
    double *poses, int *n_out)
{
    const int np = md->npose;
    const int *locked = 0, *passive = 0, *inds = 0;
    int driver = 0, dsub = 0, n, c;
    double *x = mrp_take(&w, np), *y = mrp_take(&w, np), *t = mrp_take(&w, np);
    double *t2 = mrp_take(&w, np), *th = mrp_take(&w, md->m);
    *n_out = 0;
    if (mrp_scheme(md, scheme, &locked, &driver, &passive, &inds, &dsub) != MRP_OK
        || !(step > 0.0 && step < HUGE_VAL) || n_steps < 0 || (direction != 1 && direction != -1))
        return MRP_BAD_ARGUMENT;
    for (c = 0; c < md->dof - 1; ++c) {
        if (!isfinite(theta[locked[c]])) return MRP_BAD_ARGUMENT;
    }
    if (!mrp_all_finite(params, md->nparams) || !mrp_all_finite(start, np))
        return MRP_BAD_ARGUMENT;
    for (c = 0; c < np; ++c) x[c] = start[c];
    if (mrp_project(md, w, locked, theta, params, x) != MRP_OK || !mrp_all_finite(x, np))
        return MRP_NO_CONVERGENCE;
    /* the curve ends where a leg can no longer reach the platform (no reading there) */
    if (md->ik(x, params, th) != MRP_OK || !mrp_all_finite(th, md->m)) return MRP_UNREACHABLE;
    for (c = 0; c < np; ++c) poses[c] = x[c];
    *n_out = 1;
    if (mrp_tangent(md, w, locked, theta, params, x, 0, t) != MRP_OK) return MRP_SINGULAR;
    for (c = 0; c < np; ++c) t[c] *= direction;
    for (n = 1; n <= n_steps; ++n) {
        double dist = 0.0;
        for (c = 0; c < np; ++c) y[c] = x[c] + step * t[c];
        if (!mrp_all_finite(y, np) || mrp_project(md, w, locked, theta, params, y) != MRP_OK
            || !mrp_all_finite(y, np))
            return MRP_NO_CONVERGENCE;
        if (mrp_tangent(md, w, locked, theta, params, y, t, t2) != MRP_OK) return MRP_SINGULAR;
        for (c = 0; c < np; ++c) {
            if (fabs(y[c] - x[c]) > dist) dist = fabs(y[c] - x[c]);
        }
        if (!(dist <= 3.0 * step)) return MRP_NO_CONVERGENCE; /* NaN too */
        if (md->ik(y, params, th) != MRP_OK || !mrp_all_finite(th, md->m))
            return MRP_UNREACHABLE;
        for (c = 0; c < np; ++c) {
            x[c] = y[c];
            t[c] = t2[c];
            poses[(long)n * np + c] = x[c];
        }
        *n_out = n + 1;
    }
    return MRP_OK;
}

/* ---------------------------------------------------------------- pose fit */

/* Gauss-Newton on all closure residuals from x (in place), at most max_iter steps, in the
 * coordinates first .. npose - 1 (the others held). */
static int mrp_fit_part(const mrp_model *md, mrp_ws w, const double *theta,
    const double *params, double *x, int max_iter, int first)
{
    const int np = md->npose, m = md->m + md->npassive; /* every closure row */
    const int n = np - first;
    double *g = mrp_take(&w, m), *J = mrp_take(&w, (long)m * np);
    double *a = mrp_take(&w, (long)np * np), *b = mrp_take(&w, np);
    int i, j, r, it;
    for (it = 0; it < max_iter; ++it) {
        double step = 0.0, size = 1.0;
        md->closure_and_jacobian(x, theta, params, g, J);
        for (i = 0; i < n; ++i) {
            b[i] = 0.0;
            for (r = 0; r < m; ++r) b[i] -= J[r * np + first + i] * g[r];
            for (j = 0; j < n; ++j) {
                double s = 0.0;
                for (r = 0; r < m; ++r) s += J[r * np + first + i] * J[r * np + first + j];
                a[i * n + j] = s;
            }
        }
        if (mrp_solve(n, a, b) != MRP_OK) return MRP_SINGULAR;
        for (i = 0; i < n; ++i) {
            x[first + i] += b[i];
            if (fabs(b[i]) > step) step = fabs(b[i]);
            if (fabs(x[first + i]) > size) size = fabs(x[first + i]);
        }
        if (!isfinite(step)) return MRP_NO_CONVERGENCE;
        /* a starting guess for mrp, which refines it */
        if (step <= 1e-8 * size) return MRP_OK;
    }
    return MRP_NO_CONVERGENCE;
}

static int mrp_fit_from(const mrp_model *md, mrp_ws w, const double *theta,
    const double *params, double *x, int max_iter)
{
    return mrp_fit_part(md, w, theta, params, x, max_iter, 0);
}

/* A start of mrp_fit_pose: a robot with chain legs first fits its joint coordinates to the
 * start's platform pose (held; 4 steps: each chain closes at that pose as well as the readings
 * allow), then everything (4 steps); other robots everything only. */
static int mrp_fit_start(const mrp_model *md, mrp_ws w, const double *theta,
    const double *params, double *x)
{
    if (md->nplatform < md->npose) (void)mrp_fit_part(md, w, theta, params, x, 4, md->nplatform);
    return mrp_fit_from(md, w, theta, params, x, 4);
}

/* Pose that best fits all readings: Gauss-Newton from guess and from 5 more starts with the
 * last pose angle turned by multiples of 2 pi / 6 (spatial robots: each also with roll/pitch
 * offsets in {0, 0.5, -0.5}), 4 steps each; the smallest residual is refined (8 steps) and
 * reported on the turn nearest the guess. */
/* mrp_fit_pose keeps the start from the guess (refined) unless the best start fits the
 * readings this many times better (squared closure residual, both refined): a pose on another
 * assembly branch that fits about as well (e.g. at parameters 1 mm off) is not taken. */
#define MRP_GUESS_FACTOR 10.0

static int mrp_fit_pose(const mrp_model *md, mrp_ws w, const double *theta,
    const double *params, const double *guess, double *x)
{
    static const double tilt[3] = { 0.0, 0.5, -0.5 };
    const double two_pi = 6.283185307179586;
    const int np = md->npose, m = md->m + md->npassive;
    const int spatial = md->nplatform - md->orientation == 3;
    const int angles = md->orientation < md->nplatform, last = md->nplatform - 1;
    double best = HUGE_VAL, cost0 = HUGE_VAL;
    double *y = mrp_take(&w, np), *g = mrp_take(&w, m), *J = mrp_take(&w, (long)m * np);
    int i, k, found = 0;
    for (k = 0; k < (spatial ? 6 * 9 : angles ? 6 : 1); ++k) {
        double cost = 0.0;
        int st;
        for (i = 0; i < np; ++i) y[i] = guess[i];
        y[last] += two_pi * (k % 6) / 6.0;
        if (spatial) {
            y[last - 2] += tilt[(k / 18) % 3]; /* the order of the Python runtime */
            y[last - 1] += tilt[(k / 6) % 3];
        }
        st = mrp_fit_start(md, w, theta, params, y); /* unconverged fits count too */
        if (st == MRP_SINGULAR || !mrp_all_finite(y, np)) continue;
        md->closure_and_jacobian(y, theta, params, g, J);
        for (i = 0; i < m; ++i) cost += g[i] * g[i];
        if (k == 0) cost0 = cost;
        if (cost < best * (1.0 - 1e-9)) {
            best = cost;
            found = 1;
            for (i = 0; i < np; ++i) x[i] = y[i];
        }
    }
    if (!found) {
        for (i = 0; i < np; ++i) x[i] = guess[i];
        return MRP_NO_CONVERGENCE;
    }
    mrp_fit_from(md, w, theta, params, x, 8); /* refine the best start (a guess for mrp) */
    if (cost0 > best && cost0 < HUGE_VAL) {
        /* the guess's own start, refined the same way: kept when it fits about as well */
        double c0 = 0.0, cb = 0.0;
        for (i = 0; i < np; ++i) y[i] = guess[i];
        mrp_fit_start(md, w, theta, params, y);
        mrp_fit_from(md, w, theta, params, y, 8);
        md->closure_and_jacobian(x, theta, params, g, J);
        for (i = 0; i < m; ++i) cb += g[i] * g[i];
        md->closure_and_jacobian(y, theta, params, g, J);
        for (i = 0; i < m; ++i) c0 += g[i] * g[i];
        if (mrp_all_finite(y, np) && c0 <= MRP_GUESS_FACTOR * cb)
            for (i = 0; i < np; ++i) x[i] = y[i];
    }
    if (angles) {
        const double d = x[last] - guess[last];
        x[last] = guess[last] + (d - two_pi * floor(d / two_pi + 0.5));
    }
    return mrp_all_finite(x, np) ? MRP_OK : MRP_NO_CONVERGENCE;
}

/* ---------------------------------------------------------------- calibration */

/* Doubles of workspace mrp_calibrate needs for n records (beyond MRP_WORK_SIZE). */
static long mrp_calibrate_work_size(const mrp_model *md, long n, int use_driver)
{
    const long nres = n * (1 + (use_driver != 0));
    return 2L * n * md->npose + 2L * nres * (md->nparams + 1) + 3L * md->nparams * md->nparams
           + 6L * md->nparams + mrp_work_size(md);
}

/* Index of the first reading outside its actuator's stroke (or not finite), -1 if none. */
static int mrp_outside_stroke(const mrp_model *md, const double *theta)
{
    int i;
    for (i = 0; i < md->m; ++i) {
        if (!(theta[i] >= md->stroke_min[i] && theta[i] <= md->stroke_max[i])) return i;
    }
    return -1;
}

/* Screening of one record from its data alone (the same checks, in the same order, as the
 * Python runtime's screen_records): OK or an MRP_RECORD_* code. */
static int mrp_screen_record(const mrp_model *md, mrp_ws w, int scheme, int k, const double *t,
    const double *weight, const double *params)
{
    const int *locked = 0, *passive = 0, *inds = 0;
    int driver = 0, dsub = 0, i;
    double *jt = mrp_take(&w, (long)md->m * md->m);
    if (mrp_scheme(md, scheme, &locked, &driver, &passive, &inds, &dsub) != MRP_OK
        || k < 0 || k >= md->max_passive || passive[k] < 0)
        return MRP_RECORD_BAD_SCHEME;
    if (weight && !(isfinite(*weight) && *weight > 0.0)) return MRP_RECORD_BAD_WEIGHT;
    for (i = 0; i < md->m; ++i) {
        if (!isfinite(t[i])) return MRP_RECORD_NOT_FINITE + i;
    }
    i = mrp_outside_stroke(md, t);
    if (i >= 0) return MRP_RECORD_OUTSIDE_STROKE + i;
    /* dg_i/dtheta_i = -2 (offset_i + theta_i) < 0: a positive leg length, not the mirror */
    md->jacobian_theta(md->home, t, params, jt);
    for (i = 0; i < md->m; ++i) {
        if (!(jt[i * md->m + i] < 0.0)) return MRP_RECORD_NEGATIVE_LENGTH + i;
    }
    return MRP_OK;
}

/* The kind of a record_status code ("ok", "outside stroke", ...; the actuator is code % 1000). */
static const char *mrp_record_reason(int code)
{
    if (code == MRP_OK) return "ok";
    if (code == MRP_RECORD_BAD_SCHEME) return "bad scheme or passive index";
    if (code == MRP_RECORD_BAD_WEIGHT) return "weight is not a finite number > 0";
    if (code > 0 && code < 1000) return "no model MRP near the readings";
    switch (code / 1000 * 1000) {
    case MRP_RECORD_NOT_FINITE: return "reading not finite";
    case MRP_RECORD_OUTSIDE_STROKE: return "outside stroke";
    case MRP_RECORD_NEGATIVE_LENGTH:
        return "mirror branch (negative leg length, or a crank or slider on its other branch)";
    case MRP_RECORD_MODEL_OUTSIDE_STROKE: return "model MRP outside stroke";
    default: return "unknown";
    }
}

/* sqrt(weight / wmax), a record's weight relative to the largest; where weight / wmax underflows
 * to 0 (1e-300 beside 1e300) sqrt(weight) / sqrt(wmax) instead, > 0 for every weight > 0, so its
 * residual (e / wr) stays finite. mrp_runtime.py _relative_weights. */
static double mrp_relative_weight(double weight, double wmax)
{
    const double wr = sqrt(weight / wmax);
    return wr > 0.0 ? wr : sqrt(weight) / sqrt(wmax);
}

/* Residuals e[nres] and scaled Jacobian A[nres x ncal] (columns cols) of the used records at p;
 * poses are the Newton starts (updated). Returns OK or, for the first failing record (*failed),
 * the status of its mrp or MRP_RECORD_MODEL_OUTSIDE_STROKE + actuator. */
static int mrp_calib_eval(const mrp_model *md, mrp_ws w, int n, const int *scheme, const int *k,
    const double *readings, const double *weights, double wmax, const int *record_status,
    const int *cols, int ncal, int use_driver, const double *p, double *poses, double *e,
    double *A, long *nres, int *failed)
{
    const int np = md->npose, nq = md->nparams, m = md->m;
    double *th = mrp_take(&w, m), *sens = mrp_take(&w, (long)m * nq), *x = mrp_take(&w, np);
    const int *locked = 0, *passive = 0, *inds = 0;
    int driver = 0, dsub = 0, r, c, it, status;
    long row = 0;
    for (r = 0; r < n; ++r) {
        const double *t = readings + (long)r * m;
        const double wr = weights ? mrp_relative_weight(weights[r], wmax) : 1.0;
        int q;
        if (record_status[r] != MRP_OK) continue;
        status = mrp_mrp(md, w, scheme[r], k[r], t, p, poses + (long)r * np, 0.25, x, th, sens,
                         &it);
        if (status == MRP_OK && (c = mrp_outside_stroke(md, th)) >= 0)
            status = MRP_RECORD_MODEL_OUTSIDE_STROKE + c;
        if (status != MRP_OK) {
            *failed = r;
            return status;
        }
        for (c = 0; c < np; ++c) poses[(long)r * np + c] = x[c];
        mrp_scheme(md, scheme[r], &locked, &driver, &passive, &inds, &dsub);
        for (q = 0; q <= (use_driver != 0); ++q) {
            const int i = q == 0 ? passive[k[r]] : driver;
            e[row] = wr * (t[i] - th[i]);
            for (c = 0; c < ncal; ++c) A[row * ncal + c] = -wr * sens[i * nq + cols[c]];
            ++row;
        }
    }
    *nres = row;
    return MRP_OK;
}

/* The largest |component| of the step -V diag(1 / (sv^2 + lam)) proj / scale (scaled SVD). */
static double mrp_longest_step(const double *V, const double *proj, const double *sv,
                               const double *scale, int ncal, double lam)
{
    double longest = 0.0;
    int j, c;
    for (j = 0; j < ncal; ++j) {
        double s = 0.0;
        for (c = 0; c < ncal; ++c) s += V[j * ncal + c] * proj[c] / (sv[c] * sv[c] + lam);
        if (fabs(-s / scale[j]) > longest) longest = fabs(-s / scale[j]);
    }
    return longest;
}

/* Calibrate the parameters flagged in cal[nparams] from n MRP records (see the robot header):
 * Gauss-Newton with Levenberg-Marquardt damping (after a rejected step, and on the first step
 * when that does better) from params0. `work` holds mrp_calibrate_work_size(md, n, use_driver)
 * doubles, `cols` nparams ints. */
static int mrp_calibrate(const mrp_model *md, double *work, long nwork, int *cols, int n,
    const int *scheme,
    const int *k, const double *readings, const double *weights, const int *cal, int use_driver,
    const double *params0, int max_iter, double *params, double *sigma, double *residuals,
    int *record_status, double *history, mrp_calibration_summary *info, double *null_vector)
{
    const int np = md->npose, nq = md->nparams, m = md->m;
    const long nmax = (long)n * (1 + (use_driver != 0));
    mrp_ws w;
    double *poses, *poses2, *e, *A, *e2, *A2, *V, *sv, *scale, *trial, *step, *proj;
    double lam = 0.0, lam_min, cost, smax, gauss_newton, wmax = 0.0, damped;
    int ncal = 0, r, c, j, it, status, used = 0, failed = -1, flat, probe;
    int result = MRP_NO_CONVERGENCE;
    long q, nres = 0, nres2 = 0;
    if (!info) return MRP_BAD_ARGUMENT;
    info->iterations = 0;
    info->rank = 0;
    info->records_used = 0;
    info->condition = HUGE_VAL;
    info->rms_first = info->rms_last = NAN;
    info->lost_record = -1;
    info->lost_status = MRP_OK;
    if (n < 0 || !null_vector || !cal || !params0 || !params || !sigma || !cols
        || (n > 0 && (!scheme || !k || !readings || !record_status)) || !work
        || max_iter < 0 || max_iter > MRP_MAX_ITER_LIMIT
        || nwork < mrp_calibrate_work_size(md, n, use_driver))
        return MRP_BAD_ARGUMENT;
    w.p = work;
    w.left = nwork;
    poses = mrp_take(&w, (long)n * np);
    poses2 = mrp_take(&w, (long)n * np);
    e = mrp_take(&w, nmax);
    A = mrp_take(&w, nmax * nq);
    e2 = mrp_take(&w, nmax);
    A2 = mrp_take(&w, nmax * nq);
    V = mrp_take(&w, (long)nq * nq);
    sv = mrp_take(&w, nq);
    scale = mrp_take(&w, nq);
    trial = mrp_take(&w, nq);
    step = mrp_take(&w, nq);
    proj = mrp_take(&w, nq);
    for (j = 0; j < nq; ++j) {
        params[j] = params0[j];
        sigma[j] = NAN;
        null_vector[j] = 0.0;
        if (!isfinite(params0[j])) return MRP_BAD_ARGUMENT;
        if (cal[j]) cols[ncal++] = j;
    }
    if (ncal == 0) return MRP_BAD_ARGUMENT;
    /* screening: the data alone, then the model MRP at params0 from the pose that best fits
     * the readings; excluded records keep the reason in record_status */
    for (r = 0; r < n; ++r) {
        mrp_ws inner = w; /* scratch beyond the arrays above */
        double *x, *th, *sens;
        int i;
        x = mrp_take(&inner, np);
        th = mrp_take(&inner, m);
        sens = mrp_take(&inner, (long)m * nq);
        record_status[r] = mrp_screen_record(md, inner, scheme[r], k[r], readings + (long)r * m,
                                             weights ? weights + r : 0, params0);
        if (record_status[r] != MRP_OK) continue;
        mrp_fit_pose(md, inner, readings + (long)r * m, params0, md->home, poses + (long)r * np);
        record_status[r] = mrp_mrp(md, inner, scheme[r], k[r], readings + (long)r * m, params0,
                                   poses + (long)r * np, 0.25, x, th, sens, &it);
        if (record_status[r] == MRP_OK) {
            i = mrp_outside_stroke(md, th);
            if (i >= 0) record_status[r] = MRP_RECORD_MODEL_OUTSIDE_STROKE + i;
        }
        if (record_status[r] == MRP_OK) {
            for (i = 0; i < np; ++i) poses[(long)r * np + i] = x[i];
            ++used;
        }
    }
    info->records_used = used;
    if (used == 0) return MRP_NO_RECORDS;
    for (r = 0; r < n; ++r) { /* weights are relative: normalised by the largest used one */
        if (weights && record_status[r] == MRP_OK && weights[r] > wmax) wmax = weights[r];
    }
    status = mrp_calib_eval(md, w, n, scheme, k, readings, weights, wmax, record_status, cols,
                            ncal, use_driver, params, poses, e, A, &nres, &failed);
    if (status != MRP_OK) return MRP_NO_CONVERGENCE; /* lost what the screening found */
    cost = 0.0;
    for (q = 0; q < nres; ++q) cost += e[q] * e[q];
    info->rms_first = info->rms_last = sqrt(cost / nres);
    if (history) {
        for (j = 0; j < nq; ++j) history[j] = params[j];
        history[nq] = info->rms_first;
    }
    for (it = 1; it <= max_iter; ++it) {
        int accepted = 0, tries, rank = 0;
        double biggest = 0.0, size = 1.0, cost2 = 0.0;
        /* column scaling, SVD of the scaled Jacobian (A is kept: the SVD works on a copy in A2) */
        mrp_scaled_svd(A, nres, ncal, scale, A2, V, sv);
        smax = 0.0;
        for (c = 0; c < ncal; ++c) {
            if (sv[c] > smax) smax = sv[c];
        }
        {
            double smin = HUGE_VAL;
            int cmin = 0;
            for (c = 0; c < ncal; ++c) {
                if (sv[c] > MRP_RANK_TOL * smax) ++rank;
                if (sv[c] < smin) {
                    smin = sv[c];
                    cmin = c;
                }
            }
            info->rank = rank;
            info->condition = smin > 0.0 ? smax / smin : HUGE_VAL;
            if (rank < ncal) {
                for (j = 0; j < ncal; ++j) null_vector[cols[j]] = V[j * ncal + cmin] / scale[j];
                result = MRP_RANK_DEFICIENT;
                break;
            }
        }
        /* proj_c = (A2 column c) . e ... step = -V diag(1 / (sv^2 + lam)) proj */
        for (c = 0; c < ncal; ++c) {
            double s = 0.0;
            for (q = 0; q < nres; ++q) s += A2[q * ncal + c] * e[q];
            proj[c] = s;
        }
        /* converged when the undamped (Gauss-Newton) step is negligible, not a damped one */
        gauss_newton = mrp_longest_step(V, proj, sv, scale, ncal, 0.0);
        /* the first step: the undamped one, unless it is more than MRP_PROBE_RATIO times as
         * long as the damped one (MRP_LAMBDA_MIN) and the damped one lowers the cost more.
         * From the nominal parameters an undamped step can throw weakly identified directions
         * far out (their linear model is poor while the others are still wrong), and the
         * damped steps then crawl back along a curved valley. The damped step is then tried
         * first (probe), its cost kept in `damped` */
        lam_min = MRP_LAMBDA_MIN * smax * smax;
        probe = it == 1 && gauss_newton > MRP_PROBE_RATIO * mrp_longest_step(V, proj, sv, scale,
                                                                             ncal, lam_min);
        damped = HUGE_VAL;
        if (probe) lam = lam_min;
        for (tries = 0; tries < 30; ++tries) {
            for (j = 0; j < nq; ++j) step[j] = 0.0;
            biggest = 0.0;
            size = 1.0;
            for (j = 0; j < ncal; ++j) {
                double s = 0.0;
                for (c = 0; c < ncal; ++c) s += V[j * ncal + c] * proj[c] / (sv[c] * sv[c] + lam);
                step[cols[j]] = -s / scale[j];
            }
            for (j = 0; j < nq; ++j) {
                trial[j] = params[j] + step[j];
                if (fabs(step[j]) > biggest) biggest = fabs(step[j]);
                if (fabs(params[j]) > size) size = fabs(params[j]);
            }
            for (q = 0; q < (long)n * np; ++q) poses2[q] = poses[q];
            status = mrp_calib_eval(md, w, n, scheme, k, readings, weights, wmax, record_status,
                                    cols, ncal, use_driver, trial, poses2, e2, A2, &nres2,
                                    &failed);
            if (probe) { /* the damped first step's cost; then the undamped step */
                probe = 0;
                if (status == MRP_OK) {
                    damped = 0.0;
                    for (q = 0; q < nres2; ++q) damped += e2[q] * e2[q];
                }
                lam = 0.0;
                continue;
            }
            if (status != MRP_OK) { /* damp: a record lost its model MRP at the trial */
                info->lost_record = failed;
                info->lost_status = status;
            } else {
                cost2 = 0.0;
                for (q = 0; q < nres2; ++q) cost2 += e2[q] * e2[q];
                if (lam == 0.0 && damped < cost2) { /* the damped first step does better */
                    damped = HUGE_VAL;
                    lam = lam_min;
                    continue;
                }
                if (biggest <= 1e-13 * size || cost2 <= cost * (1.0 + 1e-9)) {
                    accepted = 1;
                    break;
                }
            }
            lam = lam * 10.0 > lam_min ? lam * 10.0 : lam_min;
        }
        if (!accepted) break;
        /* an undamped step that no longer lowers the cost: the rounding floor is reached */
        flat = lam == 0.0 && cost2 >= cost;
        lam = lam > 1e-12 * smax * smax ? lam / 10.0 : 0.0;
        for (j = 0; j < nq; ++j) params[j] = trial[j];
        for (q = 0; q < (long)n * np; ++q) poses[q] = poses2[q];
        for (q = 0; q < nres; ++q) e[q] = e2[q];
        for (q = 0; q < nres * ncal; ++q) A[q] = A2[q];
        cost = cost2;
        info->iterations = it;
        info->rms_last = sqrt(cost / nres);
        if (history) {
            for (j = 0; j < nq; ++j) history[(long)it * (nq + 1) + j] = params[j];
            history[(long)it * (nq + 1) + nq] = info->rms_last;
        }
        if (gauss_newton <= 1e-13 * size || cost == 0.0
            || (flat && gauss_newton <= MRP_FLOOR_STEP * size)) {
            result = MRP_OK;
            break;
        }
    }
    if (result != MRP_RANK_DEFICIENT && nres > ncal) {
        /* sigma_a^2 = s^2 sum_c V_ac^2 / sv_c^2 / scale_a^2, from the SVD at the estimate */
        const double s2 = cost / (double)(nres - ncal);
        mrp_scaled_svd(A, nres, ncal, scale, A2, V, sv);
        for (j = 0; j < ncal; ++j) {
            double s = 0.0;
            for (c = 0; c < ncal; ++c) s += V[j * ncal + c] * V[j * ncal + c] / (sv[c] * sv[c]);
            sigma[cols[j]] = sqrt(s2 * s) / scale[j];
        }
    }
    if (residuals) {
        long row = 0;
        for (r = 0; r < n; ++r) {
            const double wr = weights ? mrp_relative_weight(weights[r], wmax) : 1.0;
            for (c = 0; c <= (use_driver != 0); ++c) {
                residuals[(long)r * (1 + (use_driver != 0)) + c] =
                    record_status[r] == MRP_OK ? e[row++] / wr : NAN;
            }
        }
    }
    return result;
}
