/* Null-pointer harness for a generated robot library: every public function with all its
 * arrays, then with each array in turn null. Built by tests/test_c_library.py with
 * -DROBOT_HEADER, -DPREFIX, -DPREFIX_UPPER under -fsanitize=address,undefined (a write through
 * a null pointer aborts the run). Prints "<function> <null argument, -1: none> <status>" per
 * call; the void functions print "<function> <null argument> done". */
#include <stdio.h>
#include ROBOT_HEADER

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)
#define ROBOT(n) CAT(PREFIX, n)
#define NP CAT(PREFIX_UPPER, NPOSE)
#define M CAT(PREFIX_UPPER, M)
#define NPAR CAT(PREFIX_UPPER, NPARAMS)
#define NSUB CAT(PREFIX_UPPER, NSUBSETS)
#define DOF CAT(PREFIX_UPPER, DOF)
#define MAXP CAT(PREFIX_UPPER, MAX_PASSIVE)
#define ROWS (M + CAT(PREFIX_UPPER, NPASSIVE))
#define STEPS 3

/* argument i of the call, or null when it is the one under test */
#define N(i, p) (nul == (i) ? 0 : (p))
#define EACH(count) for (nul = -1; nul < (count); ++nul)
#define SAY(name, status) printf("%s %d %d\n", (name), nul, (status))

int main(void)
{
    double x[NP], theta[M], params[NPAR], g[ROWS], jx[ROWS * NP], jt[M * M], jp[ROWS * NPAR];
    double F[NSUB], f1, dFdx[NP], dFdp[NPAR], xo[NP], tm[M], dtp[M * NPAR];
    double poses[(STEPS + 1) * NP], lo[M], hi[M];
    int nul, it, sel[DOF], locked[DOF], driver, passive[MAXP], inds[MAXP], dsub, legs[DOF];
    ROBOT(nominal)(params);
    ROBOT(home)(x);
    ROBOT(ik)(x, params, theta);
    ROBOT(subset)(0, sel);
    EACH(4) SAY("closure", ROBOT(closure)(N(0, x), N(1, theta), N(2, params), N(3, g)));
    EACH(4) SAY("jacobian_pose", ROBOT(jacobian_pose)(N(0, x), N(1, theta), N(2, params), N(3, jx)));
    EACH(4) SAY("jacobian_theta", ROBOT(jacobian_theta)(N(0, x), N(1, theta), N(2, params), N(3, jt)));
    EACH(4) SAY("jacobian_params",
                ROBOT(jacobian_params)(N(0, x), N(1, theta), N(2, params), N(3, jp)));
    EACH(5) SAY("closure_and_jacobian",
                ROBOT(closure_and_jacobian)(N(0, x), N(1, theta), N(2, params), N(3, g), N(4, jx)));
    EACH(3) SAY("ik", ROBOT(ik)(N(0, x), N(1, params), N(2, tm)));
    EACH(3) SAY("indicators", ROBOT(indicators)(N(0, x), N(1, params), N(2, F)));
    EACH(5) SAY("indicator_gradient", ROBOT(indicator_gradient)(0, N(0, x), N(1, params),
                N(2, &f1), N(3, dFdx), N(4, dFdp)));
    EACH(5) SAY("indicators_gradient", ROBOT(indicators_gradient)(0, N(0, x), N(1, params),
                N(2, F), N(3, dFdx), N(4, dFdp)));
    EACH(6) SAY("fk", ROBOT(fk)(N(0, theta), N(1, sel), N(2, params), N(3, x), N(4, xo),
                N(5, &it)));
    EACH(7) SAY("mrp", ROBOT(mrp)(0, 0, N(0, theta), N(1, params), N(2, x), 0.25, N(3, xo),
                N(4, tm), N(5, dtp), N(6, &it)));
    EACH(5) SAY("trace", ROBOT(trace)(0, N(0, theta), N(1, params), N(2, x), 1e-3, STEPS, 1,
                N(3, poses), N(4, &it)));
    EACH(4) SAY("fit_pose", ROBOT(fit_pose)(N(0, theta), N(1, params), N(2, x), N(3, xo)));
    EACH(5) SAY("scheme", ROBOT(scheme)(0, N(0, locked), N(1, &driver), N(2, passive),
                N(3, inds), N(4, &dsub)));
    EACH(1) SAY("subset", ROBOT(subset)(0, N(0, legs)));
    EACH(1) {
        ROBOT(nominal)(N(0, params));
        printf("nominal %d done\n", nul);
    }
    EACH(1) {
        ROBOT(home)(N(0, x));
        printf("home %d done\n", nul);
    }
    EACH(2) {
        ROBOT(strokes)(N(0, lo), N(1, hi));
        printf("strokes %d done\n", nul);
    }
    return 0;
}
