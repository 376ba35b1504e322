/*
 * A three-leg planar point "robot" with a closed form, for testing the runtime on its own:
 * pose P = (x, y), legs g_k = |P - A_k|^2 - theta_k^2 with A0 = (0, 0), A1 = (a, 0), A2 = (0, b),
 * params (a, b). Locking theta0 = R keeps P on the circle of radius R about the origin; the
 * reading of leg 1 reverses where P is on the x axis (theta1 = |R - a| or R + a), that of leg 2
 * on the y axis. Indicators F_S = det[r_i; r_j], r_k = 2 (P - A_k).
 */
#include <math.h>

#include "mrp_runtime.h"

static int toy_closure_and_jacobian(const double *x, const double *theta, const double *p,
    double *g, double *J)
{
    const double ax[3] = { 0.0, p[0], 0.0 }, ay[3] = { 0.0, 0.0, p[1] };
    int k;
    for (k = 0; k < 3; ++k) {
        const double dx = x[0] - ax[k], dy = x[1] - ay[k];
        g[k] = dx * dx + dy * dy - theta[k] * theta[k];
        J[2 * k] = 2.0 * dx;
        J[2 * k + 1] = 2.0 * dy;
    }
    return MRP_OK;
}

static int toy_jacobian_theta(const double *x, const double *theta, const double *p, double *J)
{
    int k;
    (void)x;
    (void)p;
    for (k = 0; k < 9; ++k) J[k] = 0.0;
    for (k = 0; k < 3; ++k) J[4 * k] = -2.0 * theta[k];
    return MRP_OK;
}

static int toy_jacobian_params(const double *x, const double *theta, const double *p, double *J)
{
    (void)theta;
    J[0] = 0.0; J[1] = 0.0;
    J[2] = -2.0 * (x[0] - p[0]); J[3] = 0.0;
    J[4] = 0.0; J[5] = -2.0 * (x[1] - p[1]);
    return MRP_OK;
}

static int toy_ik(const double *x, const double *p, double *theta)
{
    theta[0] = sqrt(x[0] * x[0] + x[1] * x[1]);
    theta[1] = sqrt((x[0] - p[0]) * (x[0] - p[0]) + x[1] * x[1]);
    theta[2] = sqrt(x[0] * x[0] + (x[1] - p[1]) * (x[1] - p[1]));
    return MRP_OK;
}

/* subsets {0,1}, {0,2}, {1,2}: F[0] = F_s and its gradient */
static int toy_indicators_gradient(int s, const double *x, const double *p, double *F,
    double *dFdx, double *dFdp)
{
    const double a = p[0], b = p[1], X = x[0], Y = x[1];
    switch (s) {
    case 0:
        F[0] = 4.0 * a * Y;
        dFdx[0] = 0.0; dFdx[1] = 4.0 * a; dFdp[0] = 4.0 * Y; dFdp[1] = 0.0;
        break;
    case 1:
        F[0] = -4.0 * b * X;
        dFdx[0] = -4.0 * b; dFdx[1] = 0.0; dFdp[0] = 0.0; dFdp[1] = -4.0 * X;
        break;
    case 2:
        F[0] = 4.0 * (X - a) * (Y - b) - 4.0 * X * Y;
        dFdx[0] = 4.0 * (Y - b) - 4.0 * Y; dFdx[1] = 4.0 * (X - a) - 4.0 * X;
        dFdp[0] = -4.0 * (Y - b); dFdp[1] = -4.0 * (X - a);
        break;
    default: return MRP_BAD_ARGUMENT;
    }
    return MRP_OK;
}

/* schemes: lock one, drive one, watch one (locked, driver, passive, indicator, driver subset) */
static const int toy_schemes[6 * 5] = {
    0, 2, 1, 0, 1,  /* lock 0, drive 2, watch 1 */
    0, 1, 2, 1, 0,  /* lock 0, drive 1, watch 2 */
    1, 2, 0, 0, 2,
    1, 0, 2, 2, 0,
    2, 1, 0, 1, 2,
    2, 0, 1, 2, 1,
};
static const int toy_subsets[3 * 2] = { 0, 1, 0, 2, 1, 2 };
static const double toy_nominal[2] = { 0.5, 0.4 };
static const double toy_home[2] = { 0.2, 0.1 };
static const double toy_smin[3] = { 0.0, 0.0, 0.0 }, toy_smax[3] = { 2.0, 2.0, 2.0 };
static const int toy_cal[2] = { 1, 1 };

static const mrp_model *toy_model(void)
{
    static const mrp_model md = {
        3, 2, 2, 2, 3, 6, 1, 2, toy_schemes, toy_subsets, toy_nominal, toy_home, toy_smin,
        toy_smax, toy_cal, toy_closure_and_jacobian, toy_jacobian_theta, toy_jacobian_params,
        toy_indicators_gradient, toy_ik, 0, 2 };
    return &md;
}

#define TOY_WORK MRP_WORK_SIZE(3, 2, 2, 2, 3)
