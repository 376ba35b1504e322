/* Instruction-count driver for generated functions (valgrind callgrind); ROBOT(name) expands to
 * <robot>_<name>. Compiled by bench/bench.py with -DROBOT_HEADER and -DPREFIX like
 * harness_bench.c. Usage: harness_count QUANTITY CALLS; bench.py runs it for two call counts
 * and divides the difference of the totals by the difference of the counts (set-up cancels). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include ROBOT_HEADER

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)
#define ROBOT(n) CAT(PREFIX, n)

int main(int argc, char **argv)
{
    enum { NP = CAT(PREFIX_UPPER, NPOSE), M = CAT(PREFIX_UPPER, M), NPAR = CAT(PREFIX_UPPER, NPARAMS) };
    double x[NP], theta[M], params[NPAR], buf[M * NPAR + M * NP + 64], dx[NP], dp[NPAR], F;
    double sink = 0.0;
    static const char *names[] = { "residual_jacobian", "indicators", "indicator_gradient",
                                   "indicators_plus_gradient" };
    long n = argc > 2 ? atol(argv[2]) : 0, i;
    int q = -1, k;
    for (k = 0; k < 4; ++k)
        if (argc > 1 && !strcmp(argv[1], names[k])) q = k;
    if (q < 0) return 2;
    ROBOT(nominal)(params);
    ROBOT(home)(x);
    ROBOT(ik)(x, params, theta);
    for (i = 0; i < n; ++i) {
        x[i & 1] += 1e-12;
        switch (q) {
        case 0: ROBOT(closure_and_jacobian)(x, theta, params, buf, buf + M); break;
        case 1: ROBOT(indicators)(x, params, buf); break;
        case 2: ROBOT(indicator_gradient)(0, x, params, &F, dx, dp); buf[0] = F + dp[0]; break;
        default: ROBOT(indicators_gradient)(0, x, params, buf, dx, dp); buf[0] += dx[0]; break;
        }
        sink += buf[0];
    }
    printf("%g\n", sink);
    return 0;
}
