/*
 * The C runtime on the toy model of toy_model.h as a shared library with plain entry points, for
 * the differential test C vs Python (tests/test_runtime_differential.py, through ctypes). Every
 * static runtime function is exported (also keeps -Wunused-function quiet under -Werror).
 * Workspaces are allocated here; a failed allocation returns -1.
 */
#include <stdlib.h>

#include "mrp_runtime.c"
#include "toy_model.h"

static mrp_ws toy_ws(double *work)
{
    mrp_ws w;
    w.p = work;
    w.left = TOY_WORK;
    return w;
}

const char *toy_status_name(int status)
{
    return mrp_status_name(status);
}

int toy_solve(int n, double *a, double *b, int nrhs)
{
    return nrhs == 1 ? mrp_solve(n, a, b) : mrp_solve_multi(n, a, b, nrhs);
}

double toy_det(int n, double *a)
{
    return mrp_det(n, a);
}

void toy_jacobi_svd(double *A, long rows, int n, double *V, double *sv)
{
    mrp_jacobi_svd(A, rows, n, V, sv);
}

int toy_fk(const double *theta, const int *select, const double *params, const double *guess,
    double *x, int *iterations)
{
    double work[TOY_WORK];
    return mrp_fk(toy_model(), toy_ws(work), theta, select, params, guess, x, iterations);
}

int toy_mrp(int scheme, int k, const double *theta, const double *params, const double *guess,
    double radius, double *x, double *theta_mrp, double *dtheta_dparams, int *iterations)
{
    double work[TOY_WORK];
    return mrp_mrp(toy_model(), toy_ws(work), scheme, k, theta, params, guess, radius, x,
                   theta_mrp, dtheta_dparams, iterations);
}

int toy_project(const int *locked, const double *theta, const double *params, double *x)
{
    double work[TOY_WORK];
    return mrp_project(toy_model(), toy_ws(work), locked, theta, params, x);
}

int toy_tangent(const int *locked, const double *theta, const double *params, const double *x,
    const double *prev, double *t)
{
    double work[TOY_WORK];
    return mrp_tangent(toy_model(), toy_ws(work), locked, theta, params, x, prev, t);
}

int toy_trace(int scheme, const double *theta, const double *params, const double *start,
    double step, int n_steps, int direction, double *poses, int *n_out)
{
    double work[TOY_WORK];
    return mrp_trace(toy_model(), toy_ws(work), scheme, theta, params, start, step, n_steps,
                     direction, poses, n_out);
}

int toy_fit_from(const double *theta, const double *params, double *x, int max_iter)
{
    double work[TOY_WORK];
    return mrp_fit_from(toy_model(), toy_ws(work), theta, params, x, max_iter);
}

int toy_fit_pose(const double *theta, const double *params, const double *guess, double *x)
{
    double work[TOY_WORK];
    return mrp_fit_pose(toy_model(), toy_ws(work), theta, params, guess, x);
}

/* The toy's descriptor with ORIENTATION 1 (y taken for an angle): the pose fit then tries six
 * starts and wraps y near the guess. Not a robot; it exercises those paths in both runtimes. */
static mrp_model toy_angle_model(void)
{
    mrp_model md = *toy_model();
    md.orientation = 1;
    return md;
}

int toy_angle_fit_pose(const double *theta, const double *params, const double *guess,
    double *x)
{
    double work[TOY_WORK];
    const mrp_model md = toy_angle_model();
    return mrp_fit_pose(&md, toy_ws(work), theta, params, guess, x);
}

/* mrp_calibrate (angle: on toy_angle_model) with its workspace allocated here; the summary
 * unpacked into iinfo (iterations, rank, records_used, lost_record, lost_status) and dinfo
 * (condition, rms_first,
 * rms_last). Outputs the runtime leaves unwritten on an early return keep what the caller put
 * there. */
int toy_calibrate(int angle, int n, const int *scheme, const int *k, const double *readings,
    const double *weights, const int *cal, int use_driver, const double *params0, int max_iter,
    double *params, double *sigma, double *residuals, int *record_status, double *history,
    int *iinfo, double *dinfo, double *null_vector)
{
    const mrp_model angled = toy_angle_model();
    const mrp_model *md = angle ? &angled : toy_model();
    const long nwork = mrp_calibrate_work_size(md, n < 0 ? 0 : n, use_driver);
    double *work = malloc((size_t)nwork * sizeof *work);
    int cols[2], status;
    mrp_calibration_summary info;
    if (!work) return -1;
    /* as mrp_calibrate initialises it (it returns before that on a bad max_iter) */
    info.iterations = info.rank = info.records_used = 0;
    info.condition = HUGE_VAL;
    info.rms_first = info.rms_last = NAN;
    info.lost_record = -1;
    info.lost_status = MRP_OK;
    status = mrp_calibrate(md, work, nwork, cols, n, scheme, k, readings, weights, cal,
                           use_driver, params0, max_iter, params, sigma, residuals,
                           record_status, history, &info, null_vector);
    free(work);
    iinfo[0] = info.iterations;
    iinfo[1] = info.rank;
    iinfo[2] = info.records_used;
    iinfo[3] = info.lost_record;
    iinfo[4] = info.lost_status;
    dinfo[0] = info.condition;
    dinfo[1] = info.rms_first;
    dinfo[2] = info.rms_last;
    return status;
}

/* The toy with a kernel that can give nan: g_k is nan for a negative reading theta_k (as a
 * generated kernel taking the square root of a negative number would). For the paths that only
 * non-finite kernel values reach, and the known deviations of the Python runtime. */
static int toy_nan_closure(const double *x, const double *theta, const double *p, double *g,
    double *J)
{
    int k;
    toy_closure_and_jacobian(x, theta, p, g, J);
    for (k = 0; k < 3; ++k) {
        if (theta[k] < 0.0) g[k] = NAN;
    }
    return MRP_OK;
}

static mrp_model toy_nan_model(void)
{
    mrp_model md = *toy_model();
    md.closure_and_jacobian = toy_nan_closure;
    return md;
}

int toy_nan_fk(const double *theta, const int *select, const double *params,
    const double *guess, double *x, int *iterations)
{
    double work[TOY_WORK];
    const mrp_model md = toy_nan_model();
    return mrp_fk(&md, toy_ws(work), theta, select, params, guess, x, iterations);
}

int toy_nan_mrp(int scheme, int k, const double *theta, const double *params,
    const double *guess, double radius, double *x, double *theta_mrp, double *dtheta_dparams,
    int *iterations)
{
    double work[TOY_WORK];
    const mrp_model md = toy_nan_model();
    return mrp_mrp(&md, toy_ws(work), scheme, k, theta, params, guess, radius, x, theta_mrp,
                   dtheta_dparams, iterations);
}

int toy_nan_trace(int scheme, const double *theta, const double *params, const double *start,
    double step, int n_steps, int direction, double *poses, int *n_out)
{
    double work[TOY_WORK];
    const mrp_model md = toy_nan_model();
    return mrp_trace(&md, toy_ws(work), scheme, theta, params, start, step, n_steps, direction,
                     poses, n_out);
}

int toy_nan_fit_pose(const double *theta, const double *params, const double *guess, double *x)
{
    double work[TOY_WORK];
    const mrp_model md = toy_nan_model();
    return mrp_fit_pose(&md, toy_ws(work), theta, params, guess, x);
}

const char *toy_record_reason(int code)
{
    return mrp_record_reason(code);
}
