/* Fuzz harness for a generated robot library (built by tests/test_fuzz.py with -DROBOT_HEADER,
 * -DPREFIX, -DPREFIX_UPPER and -fsanitize=address,undefined -fno-sanitize-recover=all).
 *
 * Usage: harness FUNCTION SEED CASES
 * Calls FUNCTION CASES times with inputs drawn from a seeded generator (xorshift64*): every
 * double is, at random, a special value (NaN, +-inf, +-0, denormals, +-DBL_MAX, 1e308, 1e154,
 * ...), a value near the robot's home pose / nominal parameters / home readings, or a random
 * magnitude 10^[-320, 308]; integer arguments mix valid indices with INT_MIN, -1, out-of-range
 * and INT_MAX. Buffers are malloc'ed with their exact documented size, so AddressSanitizer sees
 * any write past them. A contract violation prints one line
 *     VIOLATION <function> case=<i> <what>; <inputs as hex floats>
 * and the run goes on; the summary line is "DONE <function> cases=<n> ok=<k> violations=<v>".
 * Contract: the status is one of the enum values; on OK every documented output is finite
 * (and trace writes n_steps + 1 poses). A crash or a sanitizer report ends the process. */
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include ROBOT_HEADER

#include "../c/robot_macros.h"
#define ST_OK CAT(PREFIX_UPPER, OK)
#define ST_LAST CAT(PREFIX_UPPER, UNREACHABLE)

static unsigned long long rng_state;
static long n_ok, n_bad;
static const char *fname;
static long case_no;
static char inputs[8192];

static unsigned long long next_u64(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ULL;
}

static double uniform(void) { return (double)(next_u64() >> 11) * (1.0 / 9007199254740992.0); }
static int below(int n) { return (int)(next_u64() % (unsigned long long)n); }

static double special(void)
{
    static const double table[] = {0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, -1e-300, 5e-324, -5e-324,
                                   2.2250738585072014e-308, 1e-310, DBL_MAX, -DBL_MAX, 1e308,
                                   -1e308, 1e154, -1e154, 1e-160, 1e16, 6.283185307179586,
                                   3.141592653589793, 1e6, -1e6};
    const int n = (int)(sizeof table / sizeof table[0]);
    const int i = below(n + 4);
    if (i == n) return NAN;
    if (i == n + 1) return -NAN;
    if (i == n + 2) return HUGE_VAL;
    if (i == n + 3) return -HUGE_VAL;
    return table[i];
}

static double magnitude(void)
{
    const double v = pow(10.0, -320.0 + 628.0 * uniform());
    return next_u64() & 1 ? v : -v;
}

/* near `base`: mostly realistic, sometimes special or of random magnitude (one mode per call) */
static double mix(double base, double spread, int mode)
{
    switch (mode) {
    case 0: return base + spread * (2.0 * uniform() - 1.0);
    case 1: return below(4) ? base + spread * (2.0 * uniform() - 1.0) : special();
    case 2: return below(4) ? base + spread * (2.0 * uniform() - 1.0) : magnitude();
    default: return below(2) ? special() : magnitude();
    }
}

static void record(const char *name, const double *v, int n)
{
    size_t len = strlen(inputs);
    int i;
    if (len > sizeof inputs - 64) return;
    len += (size_t)snprintf(inputs + len, sizeof inputs - len, " %s=[", name);
    for (i = 0; i < n && len < sizeof inputs - 40; ++i)
        len += (size_t)snprintf(inputs + len, sizeof inputs - len, "%s%a", i ? "," : "", v[i]);
    if (len < sizeof inputs - 2) strcat(inputs, "]");
}

static void record_int(const char *name, int v)
{
    size_t len = strlen(inputs);
    if (len < sizeof inputs - 40) snprintf(inputs + len, sizeof inputs - len, " %s=%d", name, v);
}

static void violation(const char *what, int status)
{
    ++n_bad;
    printf("VIOLATION %s case=%ld %s (status %d);%s\n", fname, case_no, what, status, inputs);
}

static int all_finite(const double *v, long n)
{
    long i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) return 0;
    }
    return 1;
}

/* the status contract: a known status; OK only with finite outputs */
static void check(int status, const double *out, long n, const char *what)
{
    if (status < ST_OK || status > ST_LAST) {
        violation("unknown status", status);
    } else if (status == ST_OK) {
        ++n_ok;
        if (!all_finite(out, n)) {
            char msg[128];
            snprintf(msg, sizeof msg, "status ok but %s not finite", what);
            violation(msg, status);
        }
    }
}

static double *dalloc(long n) { return (double *)malloc((size_t)(n > 0 ? n : 1) * sizeof(double)); }

static void gen_pose(double *x, int mode)
{
    double home[NP];
    int i;
    ROBOT(home)(home);
    for (i = 0; i < NP; ++i) x[i] = mix(home[i], i < NP / 2 ? 0.05 : 0.3, mode);
}

static void gen_params(double *p, int mode)
{
    double nominal[NPAR];
    int i;
    ROBOT(nominal)(nominal);
    for (i = 0; i < NPAR; ++i) p[i] = mix(nominal[i], 2e-3, mode);
}

/* readings near those of a pose near home (the pose is written to x) */
static void gen_theta(double *th, double *x, int mode)
{
    double nominal[NPAR], t0[M];
    int i;
    gen_pose(x, 0);
    ROBOT(nominal)(nominal);
    ROBOT(ik)(x, nominal, t0);
    for (i = 0; i < M; ++i) th[i] = mix(t0[i], 1e-3, mode);
}

static int gen_index(int n)
{
    static const int odd[] = {INT_MIN, -1, INT_MAX, INT_MAX - 1, INT_MIN + 1};
    if (below(4)) return below(n);
    if (below(2)) return n + below(3);
    return odd[below(5)];
}

static int mode(void)
{
    static const int weights[] = {0, 0, 1, 1, 2, 3};
    return weights[below(6)];
}

static void run(void)
{
    double x[NP], th[M], p[NPAR], guess[NP], xt[NP];
    int md = mode(), i;
    inputs[0] = '\0';
    gen_pose(x, md);
    gen_theta(th, xt, md);
    gen_params(p, below(3) ? md : 0);
    gen_pose(guess, below(2) ? md : 0);
    if (below(2)) { /* start from the pose the readings came from, slightly off */
        for (i = 0; i < NP; ++i) guess[i] = mix(xt[i], 1e-3, below(3) ? 0 : md);
    }

    if (strcmp(fname, "closure") == 0) {
        double *g = dalloc(ROWS);
        record("x", x, NP); record("theta", th, M); record("params", p, NPAR);
        check(ROBOT(closure)(x, th, p, g), g, ROWS, "g");
        free(g);
    } else if (strcmp(fname, "jacobian_pose") == 0) {
        double *J = dalloc(ROWS * NP);
        record("x", x, NP); record("theta", th, M); record("params", p, NPAR);
        check(ROBOT(jacobian_pose)(x, th, p, J), J, ROWS * NP, "J");
        free(J);
    } else if (strcmp(fname, "jacobian_theta") == 0) {
        double *J = dalloc(M * M);
        record("x", x, NP); record("theta", th, M); record("params", p, NPAR);
        check(ROBOT(jacobian_theta)(x, th, p, J), J, M * M, "J");
        free(J);
    } else if (strcmp(fname, "jacobian_params") == 0) {
        double *J = dalloc(ROWS * NPAR);
        record("x", x, NP); record("theta", th, M); record("params", p, NPAR);
        check(ROBOT(jacobian_params)(x, th, p, J), J, ROWS * NPAR, "J");
        free(J);
    } else if (strcmp(fname, "closure_and_jacobian") == 0) {
        double *g = dalloc(ROWS), *J = dalloc(ROWS * NP);
        int st;
        record("x", x, NP); record("theta", th, M); record("params", p, NPAR);
        st = ROBOT(closure_and_jacobian)(x, th, p, g, J);
        check(st, g, ROWS, "g");
        if (st == ST_OK) { --n_ok; check(st, J, ROWS * NP, "J"); }
        free(g); free(J);
    } else if (strcmp(fname, "ik") == 0) {
        double *t = dalloc(M);
        record("x", x, NP); record("params", p, NPAR);
        check(ROBOT(ik)(x, p, t), t, M, "theta");
        free(t);
    } else if (strcmp(fname, "indicators") == 0) {
        double *F = dalloc(NSUB);
        record("x", x, NP); record("params", p, NPAR);
        check(ROBOT(indicators)(x, p, F), F, NSUB, "F");
        free(F);
    } else if (strcmp(fname, "indicators_gradient") == 0
               || strcmp(fname, "indicator_gradient") == 0) {
        const int single = fname[9] == '_';
        const int s = gen_index(NSUB);
        double *F = dalloc(single ? 1 : NSUB), *gx = dalloc(NP), *gp = dalloc(NPAR);
        int st;
        record_int("subset", s); record("x", x, NP); record("params", p, NPAR);
        st = single ? ROBOT(indicator_gradient)(s, x, p, F, gx, gp)
                    : ROBOT(indicators_gradient)(s, x, p, F, gx, gp);
        check(st, F, single ? 1 : NSUB, "F");
        if (st == ST_OK) {
            n_ok -= 2;
            check(st, gx, NP, "dFdx");
            check(st, gp, NPAR, "dFdp");
        }
        free(F); free(gx); free(gp);
    } else if (strcmp(fname, "fk") == 0) {
        int sel[DOF], it = -7, st;
        double *out = dalloc(NP);
        if (below(4)) {
            ROBOT(subset)(below(NSUB), sel);
        } else {
            for (i = 0; i < DOF; ++i) sel[i] = gen_index(M);
        }
        for (i = 0; i < DOF; ++i) record_int("select", sel[i]);
        record("theta", th, M); record("params", p, NPAR); record("guess", guess, NP);
        st = ROBOT(fk)(th, sel, p, guess, out, &it);
        check(st, out, NP, "x");
        if (it < 0 || it > CAT(PREFIX_UPPER, FK_MAX_ITER)) violation("iterations out of range", st);
        free(out);
    } else if (strcmp(fname, "mrp") == 0) {
        const int s = below(5) ? below(NSCH) : gen_index(NSCH);
        const int k = below(5) ? below(MAXP) : gen_index(MAXP);
        static const double radii[] = {0.25, 0.1, 1.0, 1e-300, 0.0, -1.0, 1e308};
        double radius = below(3) ? 0.25 : (below(2) ? radii[below(7)] : special());
        double *xo = dalloc(NP), *to = dalloc(M), *d = dalloc(M * NPAR);
        int it = -7, st;
        record_int("scheme", s); record_int("k", k); record("theta", th, M);
        record("params", p, NPAR); record("guess", guess, NP); record("radius", &radius, 1);
        st = ROBOT(mrp)(s, k, th, p, guess, radius, xo, to, d, &it);
        check(st, xo, NP, "x");
        if (st == ST_OK) {
            n_ok -= 2;
            check(st, to, M, "theta_mrp");
            check(st, d, M * NPAR, "dtheta_dparams");
        }
        free(xo); free(to); free(d);
    } else if (strcmp(fname, "trace") == 0) {
        const int s = below(5) ? below(NSCH) : gen_index(NSCH);
        const int n_steps = below(6) ? below(6) : (below(2) ? -1 : INT_MIN);
        static const int dirs[] = {0, 2, -2, INT_MIN, INT_MAX};
        const int dir = below(5) ? (below(2) ? 1 : -1) : dirs[below(5)];
        double step = below(3) ? 1e-3 * (1.0 + uniform()) : special();
        const long npts = n_steps >= 0 ? (long)n_steps + 1 : 1;
        double *poses = dalloc(npts * NP);
        int n_out = -7, st;
        record_int("scheme", s); record_int("n_steps", n_steps); record_int("direction", dir);
        record("step", &step, 1); record("theta", th, M); record("params", p, NPAR);
        record("start", guess, NP);
        st = ROBOT(trace)(s, th, p, guess, step, n_steps, dir, poses, &n_out);
        if (n_out < 0 || n_out > npts) {
            violation("n_out out of range", st);
        } else {
            check(st, poses, (long)n_out * NP, "poses");
            if (st == ST_OK && n_out != npts) violation("ok but fewer than n_steps + 1 poses", st);
        }
        free(poses);
    } else if (strcmp(fname, "fit_pose") == 0) {
        double *out = dalloc(NP);
        record("theta", th, M); record("params", p, NPAR); record("guess", guess, NP);
        check(ROBOT(fit_pose)(th, p, guess, out), out, NP, "x");
        free(out);
    } else if (strcmp(fname, "calibrate") == 0) {
        const int n = below(4) ? 1 + below(6) : (below(2) ? 0 : -1);
        const int use_driver = below(2);
        static const int iters[] = {0, 1, 2, 5, 20, -1, INT_MIN};
        const int max_iter = iters[below(7)];
        const long nn = n > 0 ? n : 1;
        int *sch = malloc((size_t)nn * sizeof(int)), *kk = malloc((size_t)nn * sizeof(int));
        int *rst = malloc((size_t)nn * sizeof(int)), cal[NPAR], r;
        double *rd = dalloc(nn * M), *w = dalloc(nn), p0[NPAR], est[NPAR], sig[NPAR];
        double *res = dalloc(nn * 2), *hist = dalloc(((long)(max_iter > 0 ? max_iter : 0) + 1)
                                                     * (NPAR + 1));
        double *work = dalloc(ROBOT(calibrate_work_size)(n > 0 ? n : 0, use_driver));
        CAT(PREFIX, calibration_info) info;
        int st;
        gen_params(p0, below(3) ? 0 : md);
        for (i = 0; i < NPAR; ++i) cal[i] = below(4) != 0;
        for (r = 0; r < n; ++r) {
            double xr[NP], nominal[NPAR], xm[NP], tm[M], dd[M * NPAR];
            int it, sc = below(6) ? below(NSCH) : gen_index(NSCH);
            sch[r] = sc;
            kk[r] = below(6) ? 0 : gen_index(MAXP);
            gen_pose(xr, 0);
            ROBOT(nominal)(nominal);
            ROBOT(ik)(xr, nominal, rd + (long)r * M);
            /* an exact MRP when the locator finds one, then mutated readings */
            if (sc >= 0 && sc < NSCH
                && ROBOT(mrp)(sc, 0, rd + (long)r * M, nominal, xr, 0.25, xm, tm, dd, &it) == ST_OK)
                memcpy(rd + (long)r * M, tm, sizeof tm);
            for (i = 0; i < M; ++i) rd[(long)r * M + i] = mix(rd[(long)r * M + i], 1e-5, md);
            w[r] = below(5) ? 1.0 : (below(2) ? special() : magnitude());
        }
        record_int("n", n); record_int("use_driver", use_driver); record_int("max_iter", max_iter);
        record("params0", p0, NPAR); record("readings", rd, (n > 0 ? n : 0) * M);
        record("weights", w, n > 0 ? n : 0);
        for (r = 0; r < n; ++r) record_int("scheme", sch[r]);
        st = ROBOT(calibrate)(n, sch, kk, rd, below(3) ? w : 0, cal, use_driver, p0, max_iter,
                              est, sig, res, rst, below(4) ? hist : 0, &info, work);
        check(st, est, NPAR, "params");
        if (st == ST_OK) {
            --n_ok;
            check(st, &info.rms_last, 1, "info.rms_last");
        }
        for (r = 0; r < n; ++r) {
            if (st != CAT(PREFIX_UPPER, BAD_ARGUMENT)
                && strcmp(ROBOT(record_reason)(rst[r]), "unknown") == 0)
                violation("unknown record status", rst[r]);
        }
        free(sch); free(kk); free(rst); free(rd); free(w); free(res); free(hist); free(work);
    } else if (strcmp(fname, "tables") == 0) {
        /* index-taking helpers with any index */
        int i = gen_index(NSCH), legs[DOF], locked[DOF], drv, pas[MAXP], ind[MAXP], ds;
        const char *s;
        record_int("i", i);
        s = ROBOT(status_name)(i);
        if (!s) violation("status_name returned NULL", i);
        (void)ROBOT(scheme)(i, locked, &drv, pas, ind, &ds);
        (void)ROBOT(subset)(i, legs);
        (void)ROBOT(calibrated)(i);
        s = ROBOT(actuator_name)(i);
        if (s && (i < 0 || i >= M)) violation("actuator_name out of range not NULL", i);
        s = ROBOT(parameter_name)(i);
        if (s && (i < 0 || i >= NPAR)) violation("parameter_name out of range not NULL", i);
        s = ROBOT(pose_name)(i);
        if (s && (i < 0 || i >= NP)) violation("pose_name out of range not NULL", i);
        (void)ROBOT(calibrate_work_size)(i, i & 1);
        ++n_ok;
    } else {
        fprintf(stderr, "harness: unknown function %s\n", fname);
        exit(64);
    }
}

int main(int argc, char **argv)
{
    long n, i;
    if (argc != 4) {
        fprintf(stderr, "usage: %s FUNCTION SEED CASES\n", argv[0]);
        return 64;
    }
    fname = argv[1];
    rng_state = 0x9E3779B97F4A7C15ULL ^ strtoull(argv[2], 0, 10);
    for (i = 0; fname[i]; ++i) rng_state = rng_state * 31 + (unsigned char)fname[i];
    if (!rng_state) rng_state = 1;
    n = strtol(argv[3], 0, 10);
    for (case_no = 0; case_no < n; ++case_no) run();
    printf("DONE %s cases=%ld ok=%ld violations=%ld\n", fname, n, n_ok, n_bad);
    return 0;
}
