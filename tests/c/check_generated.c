/* Test harness for a generated robot library: reads cases from stdin, prints every output.
 * Built by tests/test_c_library.py with -DROBOT_HEADER, -DPREFIX, -DPREFIX_UPPER, once with
 * -Wall -Wextra -Werror -pedantic and once under -fsanitize=address,undefined.
 * Input per case: NPOSE pose values, M theta values, NPARAMS parameter values.
 * Output per case: lines "<name> v0 v1 ..." with %.17g. */
#include <stdio.h>
#include ROBOT_HEADER

#include "robot_macros.h"

static void put(const char *name, int status, const double *v, int n)
{
    int i;
    printf("%s %d", name, status);
    for (i = 0; i < n; ++i) printf(" %.17g", v[i]);
    printf("\n");
}

static int read_vec(double *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (scanf("%lf", &v[i]) != 1) return 0;
    }
    return 1;
}

int main(void)
{
    double x[NP], theta[M], params[NPAR], g[ROWS], jx[ROWS * NP], jt[M * M], jp[ROWS * NPAR];
    double th[M], F[NSUB], dFdx[NP], dFdp[NPAR], f1, xf[NP], xh[NP];
    int s, it, sel[DOF];
    while (read_vec(x, NP) && read_vec(theta, M) && read_vec(params, NPAR)) {
        put("closure", ROBOT(closure)(x, theta, params, g), g, ROWS);
        put("jacobian_pose", ROBOT(jacobian_pose)(x, theta, params, jx), jx, ROWS * NP);
        put("jacobian_theta", ROBOT(jacobian_theta)(x, theta, params, jt), jt, M * M);
        put("jacobian_params", ROBOT(jacobian_params)(x, theta, params, jp), jp, ROWS * NPAR);
        put("ik", ROBOT(ik)(x, params, th), th, M);
        put("indicators", ROBOT(indicators)(x, params, F), F, NSUB);
        {   /* batched entry points: two items each (the second mrp record has a bad scheme) */
            double x2[2 * NP], th2[2 * M], F2[2 * NSUB], xo[2 * NP], tm[2 * M], dtp[2 * M * NPAR];
            int st2[2], it2[2], sc2[2], k2[2], i;
            for (i = 0; i < NP; ++i) x2[i] = x2[NP + i] = x[i];
            put("ik_many", ROBOT(ik_many)(2, x2, params, th2, st2), th2, 2 * M);
            put("indicators_many", ROBOT(indicators_many)(2, x2, params, F2, st2), F2, 2 * NSUB);
            ROBOT(subset)(0, sel);
            put("fk_many", ROBOT(fk_many)(2, th2, sel, params, 0, xo, it2, st2), xo, 0);
            sc2[0] = 0;
            sc2[1] = CAT(PREFIX_UPPER, NSCHEMES);
            k2[0] = k2[1] = 0;
            put("mrp_many", ROBOT(mrp_many)(2, sc2, k2, th2, params, 0, 0.1, xo, tm, dtp, it2, st2),
                xo, 0);
            printf("mrp_many_status %d %d\n", st2[0], st2[1]);
            put("bad_many", ROBOT(ik_many)(-1, x2, params, th2, st2), th2, 0);
        }
        for (s = 0; s < NSUB; ++s) {
            printf("subset %d\n", s);
            put("indicators_gradient.F", ROBOT(indicators_gradient)(s, x, params, F, dFdx, dFdp), F, NSUB);
            put("indicators_gradient.dFdx", 0, dFdx, NP);
            put("indicators_gradient.dFdp", 0, dFdp, NPAR);
            put("indicator_gradient.F", ROBOT(indicator_gradient)(s, x, params, &f1, dFdx, dFdp), &f1, 1);
            ROBOT(subset)(s, sel);
            /* FK of this subset from the home pose, at the readings of pose x */
            ROBOT(home)(xh);
            put("fk", ROBOT(fk)(th, sel, params, xh, xf, &it), xf, NP);
            printf("fk_iterations %d\n", it);
        }
        put("bad_subset", ROBOT(indicators_gradient)(NSUB, x, params, F, dFdx, dFdp), F, 0);
        sel[0] = -1;
        put("fk_bad_select", ROBOT(fk)(th, sel, params, x, xf, &it), xf, 0);
    }
    return 0;
}
