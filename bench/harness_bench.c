/* Timing loop for generated functions; ROBOT(name) expands to <robot>_<name>.
 * Compiled by bench/bench.py with -DROBOT_HEADER and -DPREFIX. Prints ns/call medians of the
 * thread's CPU time (on a shared machine, the slices other processes take are not counted). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include ROBOT_HEADER

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)
#define ROBOT(n) CAT(PREFIX, n)

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double d = *(const double *)a - *(const double *)b;
    return (d > 0) - (d < 0);
}

#define REPS 15
#define TIME(label, N, stmt)                                                   \
    do {                                                                       \
        double t_[REPS];                                                       \
        int r_;                                                                \
        long i_;                                                               \
        for (r_ = 0; r_ < REPS; ++r_) {                                        \
            double t0_ = now();                                                \
            for (i_ = 0; i_ < (N); ++i_) {                                     \
                x[i_ & 1] += 1e-12;                                            \
                stmt;                                                          \
                sink += buf[0];                                                \
            }                                                                  \
            t_[r_] = (now() - t0_) / (N) * 1e9;                                \
        }                                                                      \
        qsort(t_, REPS, sizeof t_[0], cmp);                                    \
        printf("%s %.2f\n", label, t_[REPS / 2]);                              \
    } while (0)

int main(void)
{
    enum { NP = CAT(PREFIX_UPPER, NPOSE), M = CAT(PREFIX_UPPER, M), NPAR = CAT(PREFIX_UPPER, NPARAMS),
           ROWS = CAT(PREFIX_UPPER, M) + CAT(PREFIX_UPPER, NPASSIVE) };
    double x[NP], theta[M], params[NPAR], buf[ROWS * NPAR + ROWS * NP + 64], dx[NP], dp[NPAR], F;
    double sink = 0.0;
    long n = 200000;
    ROBOT(nominal)(params);
    ROBOT(home)(x);
    ROBOT(ik)(x, params, theta);
    TIME("residual_jacobian", n, ROBOT(closure_and_jacobian)(x, theta, params, buf, buf + M));
    TIME("indicators", n, ROBOT(indicators)(x, params, buf));
    TIME("indicator_gradient", n, ROBOT(indicator_gradient)(0, x, params, &F, dx, dp); buf[0] = F + dp[0]);
    TIME("indicators_plus_gradient", n, ROBOT(indicators_gradient)(0, x, params, buf, dx, dp); buf[0] += dx[0]);
    fprintf(stderr, "sink %g\n", sink);
    return 0;
}
