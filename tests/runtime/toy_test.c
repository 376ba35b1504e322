/*
 * The C runtime on its own (no generated robot): closed-form fold problems of the toy model,
 * every failure status, and linear-algebra edge cases. Prints one line per failed check and
 * "N checks, F failed"; exit status 1 on any failure. Built strict and with sanitizers.
 */
#include <stdio.h>
#include <string.h>

#include "mrp_runtime.c"
#include "toy_model.h"

static int checks = 0, failed = 0;

#define CHECK(cond) do { ++checks; if (!(cond)) { ++failed; \
    printf("FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond); } } while (0)
#define NEAR(a, b, tol) CHECK(fabs((a) - (b)) <= (tol))

static mrp_ws workspace(double *work)
{
    mrp_ws w;
    w.p = work;
    w.left = TOY_WORK;
    return w;
}

static void test_linear_algebra(void)
{
    double a[9] = { 4, 1, 0, 1, 3, 1, 0, 1, 2 }, b[3] = { 5, 5, 3 };
    double sing[4] = { 1, 2, 2, 4 }, sb[2] = { 1, 1 };
    double ill[4] = { 1, 1, 1, 1 + 1e-15 }, ib[2] = { 1, 2 };
    double nan_a[4] = { 1, 0, 0, NAN }, nb[2] = { 1, 1 };
    double d[9] = { 2, 0, 0, 0, 3, 0, 0, 0, 4 }, V[9], sv[3];
    double A[6] = { 3, 0, 0, 2, 0, 0 }; /* 3 x 2, columns of norms 3 and 2 */
    CHECK(mrp_solve(3, a, b) == MRP_OK);
    NEAR(b[0], 1.0, 1e-15);
    NEAR(b[1], 1.0, 1e-15);
    NEAR(b[2], 1.0, 1e-15);
    CHECK(mrp_solve(2, sing, sb) == MRP_SINGULAR);
    CHECK(mrp_solve(2, ill, ib) == MRP_SINGULAR);
    CHECK(mrp_solve(2, nan_a, nb) == MRP_SINGULAR);
    CHECK(mrp_solve(0, a, b) == MRP_OK);
    NEAR(mrp_det(3, d), 24.0, 0.0);
    mrp_jacobi_svd(A, 3, 2, V, sv);
    NEAR(sv[0] > sv[1] ? sv[0] : sv[1], 3.0, 1e-15);
    NEAR(sv[0] > sv[1] ? sv[1] : sv[0], 2.0, 1e-15);
}

static void test_mrp(void)
{
    double work[TOY_WORK], x[2], th[3], sens[6];
    const double theta[3] = { 0.8, 0.0, 0.0 }, p[2] = { 0.5, 0.4 };
    const double near[2] = { 0.75, 0.1 }, far[2] = { -0.75, 0.1 };
    const mrp_model *md = toy_model();
    int it;
    /* closest MRP of leg 1: P = (R, 0), theta1 = R - a, d theta1 / da = -1 */
    CHECK(mrp_mrp(md, workspace(work), 0, 0, theta, p, near, 0.25, x, th, sens, &it) == MRP_OK);
    NEAR(x[0], 0.8, 1e-14);
    NEAR(x[1], 0.0, 1e-14);
    NEAR(th[1], 0.3, 1e-14);
    NEAR(th[2], sqrt(0.64 + 0.16), 1e-14);
    NEAR(sens[1 * 2 + 0], -1.0, 1e-12);
    NEAR(sens[1 * 2 + 1], 0.0, 1e-12);
    NEAR(sens[2 * 2 + 0], 0.0, 1e-12);
    NEAR(sens[2 * 2 + 1], 0.4 / sqrt(0.8), 1e-12);
    NEAR(sens[0], 0.0, 1e-12);
    /* farthest MRP: theta1 = R + a, d theta1 / da = +1 */
    CHECK(mrp_mrp(md, workspace(work), 0, 0, theta, p, far, 1.0, x, th, sens, &it) == MRP_OK);
    NEAR(th[1], 1.3, 1e-14);
    NEAR(sens[1 * 2 + 0], 1.0, 1e-12);
    /* leaves the ball of the radius around the guess */
    {
        const double top[2] = { 0.1, 0.79 };
        CHECK(mrp_mrp(md, workspace(work), 0, 0, theta, p, top, 0.05, x, th, sens, &it)
              == MRP_MRP_NOT_FOUND);
    }
    /* driver singular at the MRP: with b = 0 leg 2 coincides with leg 0 */
    {
        const double p0[2] = { 0.5, 0.0 };
        CHECK(mrp_mrp(md, workspace(work), 0, 0, theta, p0, near, 0.25, x, th, sens, &it)
              == MRP_SINGULAR);
    }
    /* bad arguments */
    {
        const double tn[3] = { NAN, 0, 0 }, pn[2] = { 0.5, INFINITY }, gn[2] = { NAN, 0 };
        CHECK(mrp_mrp(md, workspace(work), 0, 0, tn, p, near, 0.25, x, th, sens, &it)
              == MRP_BAD_ARGUMENT);
        CHECK(mrp_mrp(md, workspace(work), 0, 0, theta, pn, near, 0.25, x, th, sens, &it)
              == MRP_BAD_ARGUMENT);
        CHECK(mrp_mrp(md, workspace(work), 0, 0, theta, p, gn, 0.25, x, th, sens, &it)
              == MRP_BAD_ARGUMENT);
        CHECK(mrp_mrp(md, workspace(work), -1, 0, theta, p, near, 0.25, x, th, sens, &it)
              == MRP_BAD_ARGUMENT);
        CHECK(mrp_mrp(md, workspace(work), 6, 0, theta, p, near, 0.25, x, th, sens, &it)
              == MRP_BAD_ARGUMENT);
        CHECK(mrp_mrp(md, workspace(work), 0, 1, theta, p, near, 0.25, x, th, sens, &it)
              == MRP_BAD_ARGUMENT);
        CHECK(mrp_mrp(md, workspace(work), 0, 0, theta, p, near, 0.0, x, th, sens, &it)
              == MRP_BAD_ARGUMENT);
        CHECK(mrp_mrp(md, workspace(work), 0, 0, theta, p, near, INFINITY, x, th, sens, &it)
              == MRP_BAD_ARGUMENT);
    }
}

static void test_fk_trace_fit(void)
{
    double work[TOY_WORK], x[2], th[3], poses[21 * 2];
    const double p[2] = { 0.5, 0.4 }, P[2] = { 0.3, 0.2 }, guess[2] = { 0.25, 0.25 };
    const mrp_model *md = toy_model();
    const int sel[2] = { 0, 1 }, dup[2] = { 1, 1 }, out[2] = { 0, 3 };
    int it, n, i;
    toy_ik(P, p, th);
    CHECK(mrp_fk(md, workspace(work), th, sel, p, guess, x, &it) == MRP_OK);
    NEAR(x[0], 0.3, 1e-14);
    NEAR(x[1], 0.2, 1e-14);
    CHECK(mrp_fk(md, workspace(work), th, dup, p, guess, x, &it) == MRP_BAD_ARGUMENT);
    CHECK(mrp_fk(md, workspace(work), th, out, p, guess, x, &it) == MRP_BAD_ARGUMENT);
    {
        const double zero[2] = { 0.25, 0.0 }; /* legs 0 and 1 collinear on the x axis */
        double t0[3] = { 0.25, 0.25, 0.0 };
        CHECK(mrp_fk(md, workspace(work), t0, sel, p, zero, x, &it) == MRP_SINGULAR);
    }
    /* trace: every point on the circle of radius theta0, spaced by the step */
    {
        const double theta[3] = { 0.8, 0, 0 };
        CHECK(mrp_trace(md, workspace(work), 0, theta, p, guess, 0.01, 20, 1, poses, &n)
              == MRP_OK);
        CHECK(n == 21);
        for (i = 0; i < n; ++i)
            NEAR(sqrt(poses[2 * i] * poses[2 * i] + poses[2 * i + 1] * poses[2 * i + 1]), 0.8,
                 1e-13);
        for (i = 1; i < n; ++i)
            NEAR(hypot(poses[2 * i] - poses[2 * i - 2], poses[2 * i + 1] - poses[2 * i - 1]),
                 0.01, 1e-4);
        {
            const double bad[2] = { NAN, 0.0 };
            CHECK(mrp_trace(md, workspace(work), 0, theta, p, bad, 0.01, 20, 1, poses, &n)
                  == MRP_BAD_ARGUMENT && n == 0);
            CHECK(mrp_trace(md, workspace(work), 0, theta, p, guess, INFINITY, 20, 1, poses, &n)
                  == MRP_BAD_ARGUMENT);
            CHECK(mrp_trace(md, workspace(work), 0, theta, p, guess, 0.01, 20, 0, poses, &n)
                  == MRP_BAD_ARGUMENT);
        }
    }
    /* fit_pose from consistent readings */
    CHECK(mrp_fit_pose(md, workspace(work), th, p, guess, x) == MRP_OK);
    NEAR(x[0], 0.3, 1e-12);
    NEAR(x[1], 0.2, 1e-12);
}

/* Records at the true parameters: scheme 0 (lock 0 at R, MRP of leg 1 at (R, 0)) and scheme 1
 * (lock 0 at R, MRP of leg 2 at (0, R)). */
static int records(const double *truth, int with_b, int *scheme, int *k, double *readings)
{
    static const double R[4] = { 0.7, 0.8, 0.9, 1.0 };
    int n = 0, i;
    for (i = 0; i < 4; ++i) {
        scheme[n] = 0;
        k[n] = 0;
        readings[3 * n] = R[i];
        readings[3 * n + 1] = R[i] - truth[0];
        readings[3 * n + 2] = sqrt(R[i] * R[i] + truth[1] * truth[1]);
        ++n;
        if (!with_b) continue;
        scheme[n] = 1;
        k[n] = 0;
        readings[3 * n] = R[i];
        readings[3 * n + 1] = sqrt(R[i] * R[i] + truth[0] * truth[0]);
        readings[3 * n + 2] = R[i] - truth[1];
        ++n;
    }
    return n;
}

static void test_calibrate(void)
{
    enum { N = 8 };
    const double truth[2] = { 0.52, 0.37 };
    const mrp_model *md = toy_model();
    double readings[3 * N], params[2], sigma[2], res[N], hist[21 * 3], nv[2];
    double work[2 * N * 2 + 2 * N * 3 + 3 * 4 + 12 + TOY_WORK];
    int scheme[N], k[N], rst[N], cols[2], n;
    mrp_calibration_summary info;
    const long nw = (long)(sizeof work / sizeof work[0]);
    CHECK(mrp_calibrate_work_size(md, N, 0) <= nw);
    n = records(truth, 1, scheme, k, readings);
    CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        20, params, sigma, res, rst, hist, &info, nv) == MRP_OK);
    NEAR(params[0], truth[0], 1e-13);
    NEAR(params[1], truth[1], 1e-13);
    CHECK(info.rank == 2 && info.records_used == n);
    /* one record with a NaN reading: excluded, the rest still determine both */
    readings[3 * 2 + 1] = NAN;
    CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        20, params, sigma, res, rst, hist, &info, nv) == MRP_OK);
    CHECK(rst[2] == MRP_RECORD_NOT_FINITE + 1 && info.records_used == n - 1 && isnan(res[2]));
    CHECK(strcmp(mrp_record_reason(rst[2]), "reading not finite") == 0);
    readings[3 * 2 + 1] = 0.25;
    /* a reading outside its stroke [0, 2] is excluded, never matched to a mirror solution */
    readings[3 * 4 + 2] = 2.5;
    CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        20, params, sigma, res, rst, hist, &info, nv) == MRP_OK);
    CHECK(rst[4] == MRP_RECORD_OUTSIDE_STROKE + 2);
    CHECK(strcmp(mrp_record_reason(rst[4]), "outside stroke") == 0);
    NEAR(params[1], truth[1], 1e-13);
    readings[3 * 4 + 2] = -0.3; /* negative: outside the stroke too */
    CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        20, params, sigma, res, rst, hist, &info, nv) == MRP_OK);
    CHECK(rst[4] == MRP_RECORD_OUTSIDE_STROKE + 2);
    {
        const double bad_w[N] = { 1, 1, 1, 1, 1, 1, 0, 1 };
        n = records(truth, 1, scheme, k, readings);
        CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, bad_w, toy_cal, 0,
                            toy_nominal, 20, params, sigma, res, rst, hist, &info, nv) == MRP_OK);
        CHECK(rst[6] == MRP_RECORD_BAD_WEIGHT);
    }
    {   /* weights are relative: denormal or huge weights give the unweighted estimate */
        const double tiny[N] = { 5e-324, 5e-324, 5e-324, 5e-324, 5e-324, 5e-324, 5e-324, 5e-324 };
        const double huge[N] = { 1e308, 1e308, 1e308, 1e308, 1e308, 1e308, 1e308, 1e308 };
        CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, tiny, toy_cal, 0,
                            toy_nominal, 20, params, sigma, res, rst, hist, &info, nv) == MRP_OK);
        NEAR(params[0], truth[0], 1e-13);
        CHECK(isfinite(sigma[0]) && isfinite(info.rms_last));
        CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, huge, toy_cal, 0,
                            toy_nominal, 20, params, sigma, res, rst, hist, &info, nv) == MRP_OK);
        NEAR(params[1], truth[1], 1e-13);
        CHECK(isfinite(sigma[1]) && isfinite(info.rms_last));
    }
    NEAR(params[0], truth[0], 1e-13);
    /* only leg-1 records: b is not identified, the null vector is (0, +-1) */
    n = records(truth, 0, scheme, k, readings);
    CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        20, params, sigma, res, rst, hist, &info, nv) == MRP_RANK_DEFICIENT);
    CHECK(info.rank == 1);
    NEAR(fabs(nv[1]) / hypot(nv[0], nv[1]), 1.0, 1e-12);
    /* argument checks */
    CHECK(mrp_calibrate(md, work, nw, cols, 0, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        20, params, sigma, res, rst, hist, &info, nv) == MRP_NO_RECORDS);
    CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        -1, params, sigma, res, rst, hist, &info, nv) == MRP_BAD_ARGUMENT);
    CHECK(mrp_calibrate(md, work, nw, cols, n, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        MRP_MAX_ITER_LIMIT + 1, params, sigma, res, rst, hist, &info, nv)
          == MRP_BAD_ARGUMENT);
    CHECK(mrp_calibrate(md, work, 10, cols, n, scheme, k, readings, 0, toy_cal, 0, toy_nominal,
                        20, params, sigma, res, rst, hist, &info, nv) == MRP_BAD_ARGUMENT);
}

int main(void)
{
    test_linear_algebra();
    test_mrp();
    test_fk_trace_fit();
    test_calibrate();
    CHECK(mrp_status_name(MRP_OUTSIDE_STROKE)[0] == 'o');
    printf("%d checks, %d failed\n", checks, failed);
    return failed != 0;
}
