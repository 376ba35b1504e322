/*
 * mrp_calibrate_main.c: the standalone calibration program of mrpgen's runtime, copied verbatim
 * into every generated package and included by <robot>_calibrate.c, which defines first
 *   MRP_ROBOT(f)    the robot's function f (<robot>_f), MRP_ROBOT_C(c) its constant (<ROBOT>_c),
 *   MRP_PROGRAM     the program's name ("<robot>_calibrate"),
 * after _POSIX_C_SOURCE and the robot's header. Usage, input, output and exit codes: the
 * comment of <robot>_calibrate.c.
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The CSV reader (the contract of docs/data-format.md): mrpgen's runtime, verbatim. */
#include "mrp_csv.c"

/* ============================================================================ the records
 * Columns and values of docs/data-format.md section 2, the rules and messages of
 * mrpgen/data.py read_measurements; robot names come from the generated API only. */

typedef struct {
    long n, cap;
    int *scheme, *k;
    long *line;
    double *readings, *weights, *dx;
} records;

static void records_free(records *rec)
{
    free(rec->scheme);
    free(rec->k);
    free(rec->line);
    free(rec->readings);
    free(rec->weights);
    free(rec->dx);
    memset(rec, 0, sizeof *rec);
}

/* p resized to count elements of size bytes, 0 if that overflows or there is no memory (p
 * then stays valid). */
static void *resize(void *p, size_t count, size_t size)
{
    if (size != 0 && count > SIZE_MAX / size) return 0;
    return realloc(p, count * size);
}

static int records_reserve(records *rec)
{
    void *q;
    long cap;
    if (rec->n < rec->cap) return 0;
    cap = rec->cap ? 2 * rec->cap : 64;
    if (cap > CSV_MAX_RECORDS) cap = CSV_MAX_RECORDS;
#define RECORDS_GROW(field, per)                                                              \
    q = resize(rec->field, (size_t)cap * (per), sizeof *rec->field);                        \
    if (!q) return -1;                                                                        \
    rec->field = q;
    RECORDS_GROW(scheme, 1)
    RECORDS_GROW(k, 1)
    RECORDS_GROW(line, 1)
    RECORDS_GROW(readings, MRP_ROBOT_C(M))
    RECORDS_GROW(weights, 1)
    RECORDS_GROW(dx, 1)
#undef RECORDS_GROW
    rec->cap = cap;
    return 0;
}

/* Index of the actuator named s[0..n), -1 if none. */
static int actuator_index(const char *s, size_t n)
{
    int i;
    for (i = 0; i < MRP_ROBOT_C(M); ++i) {
        const char *name = MRP_ROBOT(actuator_name)(i);
        if (strlen(name) == n && memcmp(name, s, n) == 0) return i;
    }
    return -1;
}

static void put_actuator_list(FILE *o)
{
    int i;
    fputs(" (actuators: ", o);
    for (i = 0; i < MRP_ROBOT_C(M); ++i) fprintf(o, "%s%s", i ? ", " : "", MRP_ROBOT(actuator_name)(i));
    fputc(')', o);
}

/* The actuator named in field s of column `column`, or -1 (printed). */
static int actuator_field(const char *path, long line, const char *column, const char *s)
{
    int idx;
    if (*s == '\0') return csv_fail(path, line, column, "empty (expected an actuator name)");
    idx = actuator_index(s, strlen(s));
    if (idx < 0) {
        csv_where(path, line, column);
        fputs("unknown actuator ", stderr);
        csv_put_quoted(stderr, s);
        put_actuator_list(stderr);
        fputc('\n', stderr);
    }
    return idx;
}

/* A finite number in field s (*v), or -1 (printed). */
static int number_field(const char *path, long line, const char *column, const char *s, double *v)
{
    const int kind = csv_number(s, v);
    if (kind == 0) return 0;
    if (kind == 1) return csv_fail(path, line, column, "empty (expected a number)");
    csv_where(path, line, column);
    fputs(kind == 2 ? "not a number " : "not a finite number ", stderr);
    csv_put_quoted(stderr, s);
    fputc('\n', stderr);
    return -1;
}

/* Print "column: <what><s>" for a value s known to be a plain number. */
static int value_fail(const char *path, long line, const char *column, const char *what,
    const char *s)
{
    csv_where(path, line, column);
    fputs(what, stderr);
    csv_put_text(stderr, s, strlen(s), 0);
    fputc('\n', stderr);
    return -1;
}

/* The scheme (*scheme, *k) of the record in r (columns col[0..2]: locked, driver, passive), or
 * -1 (printed). The checks and their order are those of mrpgen/data.py _Lookup.scheme. */
static int record_scheme(const csv_reader *r, const long *col, int *scheme, int *k)
{
    const char *path = r->path, *f = csv_field(r, col[0]), *p;
    const long line = r->first_line;
    const size_t flen = strlen(f);
    const char *part[MRP_ROBOT_C(DOF)];
    size_t plen[MRP_ROBOT_C(DOF)];
    int locked[MRP_ROBOT_C(DOF)], nparts = 0, empty = 0, i, j, s, driver, passive;
    long count = 0;
    for (p = f; flen > 0;) { /* split at '+', strip each part */
        const char *plus = strchr(p, '+'), *e = plus ? plus : f + flen;
        while (p < e && (*p == ' ' || *p == '\t')) ++p;
        while (e > p && (e[-1] == ' ' || e[-1] == '\t')) --e;
        empty = empty || e == p;
        if (count < MRP_ROBOT_C(DOF) - 1) {
            part[count] = p;
            plen[count] = (size_t)(e - p);
        }
        ++count;
        if (!plus) break;
        p = plus + 1;
    }
    if (empty) {
        csv_where(path, line, "locked");
        fputs("empty actuator name in ", stderr);
        csv_put_quoted(stderr, f);
        fputc('\n', stderr);
        return -1;
    }
    if (count != MRP_ROBOT_C(DOF) - 1) {
        csv_where(path, line, "locked");
        fprintf(stderr, "expected %d actuator names joined by '+' (dof - 1), got %ld",
                MRP_ROBOT_C(DOF) - 1, count);
        if (flen > 0) {
            fputs(" in ", stderr);
            csv_put_quoted(stderr, f);
        }
        fputc('\n', stderr);
        return -1;
    }
    nparts = (int)count;
    for (i = 0; i < nparts; ++i) {
        locked[i] = actuator_index(part[i], plen[i]);
        if (locked[i] < 0) {
            csv_where(path, line, "locked");
            fputs("unknown actuator ", stderr);
            csv_put_text(stderr, part[i], plen[i], 1);
            put_actuator_list(stderr);
            fputc('\n', stderr);
            return -1;
        }
    }
    for (i = 0; i < nparts; ++i) {
        for (j = 0; j < nparts; ++j) {
            if (j != i && locked[j] == locked[i]) {
                csv_where(path, line, "locked");
                fputs("actuator ", stderr);
                csv_put_text(stderr, part[i], plen[i], 1);
                fputs(" is listed twice\n", stderr);
                return -1;
            }
        }
    }
    driver = actuator_field(path, line, "driver", csv_field(r, col[1]));
    if (driver < 0) return -1;
    for (i = 0; i < nparts; ++i) {
        if (locked[i] == driver) {
            csv_where(path, line, "driver");
            csv_put_quoted(stderr, csv_field(r, col[1]));
            fputs(" is locked\n", stderr);
            return -1;
        }
    }
    passive = actuator_field(path, line, "passive", csv_field(r, col[2]));
    if (passive < 0) return -1;
    for (i = 0; i < nparts; ++i) {
        if (locked[i] == passive) {
            csv_where(path, line, "passive");
            csv_put_quoted(stderr, csv_field(r, col[2]));
            fputs(" is locked\n", stderr);
            return -1;
        }
    }
    if (passive == driver) {
        csv_where(path, line, "passive");
        csv_put_quoted(stderr, csv_field(r, col[2]));
        fputs(" is the driver\n", stderr);
        return -1;
    }
    for (s = 0; s < MRP_ROBOT_C(NSCHEMES); ++s) {
        int sl[MRP_ROBOT_C(DOF)] = {0}, sd = 0, sp[MRP_ROBOT_C(MAX_PASSIVE)] = {0};
        int si[MRP_ROBOT_C(MAX_PASSIVE)] = {0}, sds = 0, match;
        MRP_ROBOT(scheme)(s, sl, &sd, sp, si, &sds);
        match = sd == driver;
        for (i = 0; i < nparts && match; ++i) {
            int hit = 0;
            for (j = 0; j < nparts; ++j) hit = hit || sl[j] == locked[i];
            match = hit;
        }
        for (j = 0; j < MRP_ROBOT_C(MAX_PASSIVE) && match; ++j) {
            if (sp[j] == passive) {
                *scheme = s;
                *k = j;
                return 0;
            }
        }
    }
    return csv_fail(path, line, 0, "no actuation scheme of the robot has these names "
                    "(internal error)");
}

/* Read and validate the measurement file at path into rec: 0, or -1 (one line printed). */
static int read_records(const char *path, records *rec)
{
    static const char *const fixed[] = {"locked", "driver", "passive"};
    csv_reader r;
    long col[3 + MRP_ROBOT_C(M)], col_dx = -1, col_weight = -1, nh, j, c;
    int got, i;
    if (csv_open(&r, path) < 0) {
        csv_close(&r);
        return -1;
    }
    got = csv_next(&r);
    if (got == 0) {
        csv_where(path, 0, 0);
        fputs("empty file (expected a header row: locked,driver,passive", stderr);
        for (i = 0; i < MRP_ROBOT_C(M); ++i) fprintf(stderr, ",%s", MRP_ROBOT(actuator_name)(i));
        fputs(")\n", stderr);
        got = -1;
    }
    if (got < 0) goto fail;
    nh = r.nfields;
    if (nh > CSV_MAX_COLUMNS) {
        csv_where(path, r.first_line, 0);
        fprintf(stderr, "too many columns (%ld; the limit is %ld)\n", nh, CSV_MAX_COLUMNS);
        goto fail;
    }
    for (j = 0; j < nh; ++j) {
        const char *name = csv_field(&r, j);
        if (*name == '\0') {
            csv_where(path, r.first_line, 0);
            fprintf(stderr, "header field %ld is empty\n", j + 1);
            goto fail;
        }
        for (c = 0; c < j; ++c) {
            if (strcmp(csv_field(&r, c), name) == 0) {
                csv_where(path, r.first_line, name);
                fprintf(stderr, "duplicate column (fields %ld and %ld)\n", c + 1, j + 1);
                goto fail;
            }
        }
    }
    for (i = 0; i < 3 + MRP_ROBOT_C(M); ++i) {
        const char *want = i < 3 ? fixed[i] : MRP_ROBOT(actuator_name)(i - 3);
        col[i] = -1;
        for (j = 0; j < nh && col[i] < 0; ++j) {
            if (strcmp(csv_field(&r, j), want) == 0) col[i] = j;
        }
        if (col[i] < 0) {
            csv_fail(path, r.first_line, want, "required column is missing");
            goto fail;
        }
    }
    for (j = 0; j < nh; ++j) {
        if (strcmp(csv_field(&r, j), "dx") == 0) col_dx = j;
        if (strcmp(csv_field(&r, j), "weight") == 0) col_weight = j;
    }
    while ((got = csv_next(&r)) > 0) {
        const long line = r.first_line, n = rec->n;
        double *t;
        if (n == CSV_MAX_RECORDS) {
            csv_where(path, line, 0);
            fprintf(stderr, "too many records (the limit is %ld)\n", CSV_MAX_RECORDS);
            goto fail;
        }
        if (r.nfields != nh) {
            csv_where(path, line, 0);
            fprintf(stderr, "expected %ld fields as in the header, got %ld\n", nh, r.nfields);
            goto fail;
        }
        if (records_reserve(rec) < 0) {
            csv_fail(path, 0, 0, "out of memory");
            goto fail;
        }
        if (record_scheme(&r, col, &rec->scheme[n], &rec->k[n]) < 0) goto fail;
        t = rec->readings + (size_t)n * MRP_ROBOT_C(M);
        for (i = 0; i < MRP_ROBOT_C(M); ++i) {
            if (number_field(path, line, MRP_ROBOT(actuator_name)(i), csv_field(&r, col[3 + i]),
                             &t[i]) < 0)
                goto fail;
        }
        rec->dx[n] = NAN;
        rec->weights[n] = 1.0;
        if (col_dx >= 0 && *csv_field(&r, col_dx)) {
            const char *s = csv_field(&r, col_dx);
            if (number_field(path, line, "dx", s, &rec->dx[n]) < 0) goto fail;
            if (rec->dx[n] < 0.0) {
                value_fail(path, line, "dx", "negative resolution ", s);
                goto fail;
            }
        }
        if (col_weight >= 0 && *csv_field(&r, col_weight)) {
            const char *s = csv_field(&r, col_weight);
            if (number_field(path, line, "weight", s, &rec->weights[n]) < 0) goto fail;
            if (!(rec->weights[n] > 0.0)) {
                value_fail(path, line, "weight", "must be > 0, got ", s);
                goto fail;
            }
        }
        rec->line[n] = line;
        ++rec->n;
    }
    if (got < 0) goto fail;
    csv_close(&r);
    if (rec->n == 0) return csv_fail(path, 0, 0, "no records (only a header)");
    return 0;
fail:
    csv_close(&r);
    return -1;
}

/* ============================================================================ the program */

#define PROGRAM MRP_PROGRAM
#define MAX_ITER_LIMIT 1000

typedef struct {
    const char *path;
    int use_driver, check, max_iter, cal[MRP_ROBOT_C(NPARAMS)];
} options;

/* A command-line argument in a message: quoted and escaped, never cut. */
static void put_arg(FILE *o, const char *s, size_t n)
{
    csv_put_text_n(o, s, n, 1, (size_t)-1);
}

/* Print "PROGRAM: <what>[<text quoted>][<tail>]" and return 2. */
static int arg_fail(const char *what, const char *text, const char *tail)
{
    fprintf(stderr, "%s: %s", PROGRAM, what);
    if (text) put_arg(stderr, text, strlen(text));
    fprintf(stderr, "%s\n", tail ? tail : "");
    return 2;
}

static void usage(FILE *o)
{
    fprintf(o, "usage: %s measurements.csv [--use-driver] [--calibrate NAME,...] "
            "[--max-iter N] [--check]\n", PROGRAM);
}

/* --calibrate NAME,NAME,...: exact parameter names, each once. 0 or 2 (printed). */
static int parse_calibrate(const char *list, int *cal)
{
    const char *p = list;
    int j;
    for (j = 0; j < MRP_ROBOT_C(NPARAMS); ++j) cal[j] = 0;
    for (;;) {
        const char *comma = strchr(p, ','), *e = comma ? comma : p + strlen(p);
        const size_t n = (size_t)(e - p);
        int found = -1;
        if (n == 0) return arg_fail("--calibrate: empty parameter name in ", list, 0);
        for (j = 0; j < MRP_ROBOT_C(NPARAMS); ++j) {
            const char *name = MRP_ROBOT(parameter_name)(j);
            if (strlen(name) == n && memcmp(name, p, n) == 0) found = j;
        }
        if (found < 0) {
            fprintf(stderr, "%s: --calibrate: unknown parameter ", PROGRAM);
            put_arg(stderr, p, n);
            fputs(" (parameters:", stderr);
            for (j = 0; j < MRP_ROBOT_C(NPARAMS); ++j)
                fprintf(stderr, "%s %s", j ? "," : "", MRP_ROBOT(parameter_name)(j));
            fputs(")\n", stderr);
            return 2;
        }
        if (cal[found]) {
            fprintf(stderr, "%s: --calibrate: parameter ", PROGRAM);
            put_arg(stderr, p, n);
            fputs(" is listed twice\n", stderr);
            return 2;
        }
        cal[found] = 1;
        if (!comma) return 0;
        p = comma + 1;
    }
}

/* A decimal integer in [lo, hi] (optional sign, ASCII digits only, no overflow): 0 or -1. */
static int parse_int(const char *s, long lo, long hi, long *v)
{
    long x = 0;
    int neg = 0;
    if (*s == '+' || *s == '-') neg = *s++ == '-';
    if (*s == '\0') return -1;
    for (; *s; ++s) {
        if (*s < '0' || *s > '9') return -1;
        if (x <= hi) x = 10 * x + (*s - '0'); /* saturates above hi: no overflow */
    }
    *v = neg ? -x : x;
    return *v >= lo && *v <= hi ? 0 : -1;
}

/* Parse the command line into o. -1: go on; 0: done (--help); 2: bad arguments (printed). */
static int parse_args(int argc, char **argv, options *o)
{
    int a, j, seen_use_driver = 0, seen_check = 0, seen_max_iter = 0, seen_calibrate = 0;
    int options_end = 0;
    o->path = 0;
    o->use_driver = o->check = 0;
    o->max_iter = 50;
    for (j = 0; j < MRP_ROBOT_C(NPARAMS); ++j) o->cal[j] = MRP_ROBOT(calibrated)(j);
    for (a = 1; a < argc; ++a) {
        const char *arg = argv[a], *eq = strchr(arg, '='), *value = 0;
        size_t len = eq ? (size_t)(eq - arg) : strlen(arg);
        int *seen = 0, takes_value = 0;
        if (options_end || arg[0] != '-' || arg[1] == '\0') {
            if (arg[0] == '\0') return arg_fail("empty measurement file name", 0, 0);
            if (o->path) {
                fprintf(stderr, "%s: more than one measurement file: ", PROGRAM);
                put_arg(stderr, o->path, strlen(o->path));
                fputs(" and ", stderr);
                put_arg(stderr, arg, strlen(arg));
                fputc('\n', stderr);
                return 2;
            }
            o->path = arg;
            continue;
        }
        if (strcmp(arg, "--") == 0) {
            options_end = 1;
            continue;
        }
        if (strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0) {
            usage(stdout);
            return 0;
        }
        if (len == 12 && strncmp(arg, "--use-driver", len) == 0) seen = &seen_use_driver;
        else if (len == 7 && strncmp(arg, "--check", len) == 0) seen = &seen_check;
        else if (len == 10 && strncmp(arg, "--max-iter", len) == 0) seen = &seen_max_iter, takes_value = 1;
        else if (len == 11 && strncmp(arg, "--calibrate", len) == 0) seen = &seen_calibrate, takes_value = 1;
        if (!seen) {
            arg_fail("unknown option ", arg, " (options: --use-driver, --calibrate NAME,..., "
                     "--max-iter N, --check, --help)");
            return 2;
        }
        if (*seen) {
            fprintf(stderr, "%s: option %.*s given twice\n", PROGRAM, (int)len, arg);
            return 2;
        }
        *seen = 1;
        if (!takes_value) {
            if (eq) {
                fprintf(stderr, "%s: option %.*s takes no value\n", PROGRAM, (int)len, arg);
                return 2;
            }
            if (seen == &seen_use_driver) o->use_driver = 1;
            else o->check = 1;
            continue;
        }
        if (eq) {
            value = eq + 1;
        } else if (a + 1 < argc) {
            value = argv[++a];
        } else {
            fprintf(stderr, "%s: option %s needs a value\n", PROGRAM, arg);
            return 2;
        }
        if (seen == &seen_max_iter) {
            long v = 0;
            if (parse_int(value, 0, MAX_ITER_LIMIT, &v) < 0) /* 0: the start parameters, no step */
                return arg_fail("--max-iter: expected an integer from 0 to 1000, got ", value, 0);
            o->max_iter = (int)v;
        } else if (parse_calibrate(value, o->cal) != 0) {
            return 2;
        }
    }
    if (!o->path) {
        usage(stderr);
        return 2;
    }
    return -1;
}

/* --check: every record as line,locked,driver,passive,<readings>,dx,weight. */
static void print_records(const records *rec)
{
    long r;
    int i;
    printf("line,locked,driver,passive");
    for (i = 0; i < MRP_ROBOT_C(M); ++i) printf(",%s", MRP_ROBOT(actuator_name)(i));
    printf(",dx,weight\n");
    for (r = 0; r < rec->n; ++r) {
        int sl[MRP_ROBOT_C(DOF)] = {0}, sd = 0, sp[MRP_ROBOT_C(MAX_PASSIVE)] = {0};
        int si[MRP_ROBOT_C(MAX_PASSIVE)] = {0}, sds = 0;
        MRP_ROBOT(scheme)(rec->scheme[r], sl, &sd, sp, si, &sds);
        printf("%ld,", rec->line[r]);
        for (i = 0; i < MRP_ROBOT_C(DOF) - 1; ++i)
            printf("%s%s", i ? "+" : "", MRP_ROBOT(actuator_name)(sl[i]));
        printf(",%s,%s", MRP_ROBOT(actuator_name)(sd), MRP_ROBOT(actuator_name)(sp[rec->k[r]]));
        for (i = 0; i < MRP_ROBOT_C(M); ++i) printf(",%.17g", rec->readings[(size_t)r * MRP_ROBOT_C(M) + i]);
        if (isnan(rec->dx[r])) printf(",");
        else printf(",%.17g", rec->dx[r]);
        printf(",%.17g\n", rec->weights[r]);
    }
}

int main(int argc, char **argv)
{
    options opt;
    records rec;
    double *work = 0, *residuals = 0, *history = 0;
    double p0[MRP_ROBOT_C(NPARAMS)], params[MRP_ROBOT_C(NPARAMS)], sigma[MRP_ROBOT_C(NPARAMS)];
    int *rstatus = 0, status, j, result = 2;
    long i, nwork;
    MRP_ROBOT(calibration_info) info;
    memset(&rec, 0, sizeof rec);
    status = parse_args(argc, argv, &opt);
    if (status >= 0) return status;
    if (read_records(opt.path, &rec) < 0) goto done;
    if (opt.check) {
        print_records(&rec);
        csv_where(opt.path, 0, 0);
        fprintf(stderr, "%ld records, valid\n", rec.n);
        result = 0;
        goto done;
    }
    /* n <= CSV_MAX_RECORDS and max_iter <= MAX_ITER_LIMIT keep every size below 2^31 */
    nwork = MRP_ROBOT(calibrate_work_size)((int)rec.n, opt.use_driver);
    work = resize(0, (size_t)nwork, sizeof *work);
    residuals = resize(0, (size_t)rec.n * 2, sizeof *residuals);
    rstatus = resize(0, (size_t)rec.n, sizeof *rstatus);
    history = resize(0, (size_t)(opt.max_iter + 1) * (MRP_ROBOT_C(NPARAMS) + 1), sizeof *history);
    if (nwork <= 0 || !work || !residuals || !rstatus || !history) {
        fprintf(stderr, "%s: out of memory\n", PROGRAM);
        goto done;
    }
    for (i = 0; i < rec.n; ++i) rstatus[i] = MRP_ROBOT_C(OK);
    MRP_ROBOT(nominal)(p0);
    status = MRP_ROBOT(calibrate)((int)rec.n, rec.scheme, rec.k, rec.readings, rec.weights, opt.cal,
                                  opt.use_driver, p0, opt.max_iter, params, sigma, residuals,
                                  rstatus, history, &info, work);
    result = 1;
    if (status != MRP_ROBOT_C(BAD_ARGUMENT)) {
        for (i = 0; i < rec.n; ++i) {
            if (rstatus[i] == MRP_ROBOT_C(OK)) continue;
            csv_where(opt.path, rec.line[i], 0);
            fprintf(stderr, "excluded: %s", MRP_ROBOT(record_reason)(rstatus[i]));
            if (rstatus[i] >= 1000)
                fprintf(stderr, ": %s\n", MRP_ROBOT(actuator_name)(rstatus[i] % 1000));
            else
                fprintf(stderr, " (%s)\n", MRP_ROBOT(status_name)(rstatus[i]));
        }
    }
    if (status == MRP_ROBOT_C(RANK_DEFICIENT)) {
        csv_where(opt.path, 0, 0);
        fprintf(stderr, "rank_deficient: rank %d; these records cannot identify", info.rank);
        for (j = 0; j < MRP_ROBOT_C(NPARAMS); ++j) {
            if (fabs(info.null_vector[j]) > 1e-12)
                fprintf(stderr, " %+.3g*%s", info.null_vector[j], MRP_ROBOT(parameter_name)(j));
        }
        fprintf(stderr, "\n");
        goto done;
    }
    if (status != MRP_ROBOT_C(OK)) {
        csv_where(opt.path, 0, 0);
        fprintf(stderr, "calibration failed: %s\n", MRP_ROBOT(status_name)(status));
        goto done;
    }
    printf("parameter,estimate,sigma,calibrated\n");
    for (j = 0; j < MRP_ROBOT_C(NPARAMS); ++j)
        printf("%s,%.17g,%.17g,%d\n", MRP_ROBOT(parameter_name)(j), params[j], sigma[j], opt.cal[j]);
    fprintf(stderr, "%d parameters from %d MRPs, rms residual before %.3g after %.3g, condition %.3g, "
            "%d iterations\n", info.rank, info.records_used, info.rms_first, info.rms_last,
            info.condition, info.iterations);
    result = 0;
done:
    free(work);
    free(residuals);
    free(rstatus);
    free(history);
    records_free(&rec);
    return result;
}
