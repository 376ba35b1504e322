/*
 * mrp_runtime.h: the hand-written numerical runtime of mrpgen, copied verbatim into every
 * generated package. It knows no robot: a robot is a constant descriptor (dimensions, scheme and
 * subset tables, nominal values, strokes) plus its generated straight-line kernels, reached
 * through function pointers. C99, libm only, no globals, no allocation: every function works in
 * a caller-supplied workspace whose size MRP_WORK_SIZE gives at compile time.
 *
 * The robot's translation unit includes mrp_runtime.c, so every runtime function is static:
 * two robots' libraries link into one program without clashing symbols.
 */
#ifndef MRP_RUNTIME_H
#define MRP_RUNTIME_H

/* Statuses; every runtime function returns one. */
#define MRP_OK 0
#define MRP_NO_CONVERGENCE 1
#define MRP_SINGULAR 2
#define MRP_BAD_ARGUMENT 3
#define MRP_MRP_NOT_FOUND 4
#define MRP_RANK_DEFICIENT 5
#define MRP_NO_RECORDS 6
#define MRP_OUTSIDE_STROKE 7
#define MRP_UNREACHABLE 8 /* a leg cannot reach the pose: no reading exists (crank, slider) */

/* Why calibration excluded a record (record_status): OK (used), a status of mrp at params0
 * (no model MRP near the readings), or one of these; the last four plus the index of the
 * actuator at fault. Screened in this order: scheme/k, weight, readings not finite, outside
 * the strokes, mirror branch, then the model MRP (its readings inside the strokes). */
#define MRP_RECORD_BAD_SCHEME 16
#define MRP_RECORD_BAD_WEIGHT 17
#define MRP_RECORD_NOT_FINITE 1000
#define MRP_RECORD_OUTSIDE_STROKE 2000
#define MRP_RECORD_NEGATIVE_LENGTH 3000
#define MRP_RECORD_MODEL_OUTSIDE_STROKE 4000

#define MRP_FK_MAX_ITER 50
/* numerical rank of the calibration: singular values above MRP_RANK_TOL times the largest */
#define MRP_RANK_TOL 1e-9
#define MRP_MAX_ITER_LIMIT 1000
/* calibration: the Levenberg-Marquardt damping after a rejected step (and of the first step,
 * when it does better than the undamped one) is at least MRP_LAMBDA_MIN times the largest
 * squared singular value of the scaled Jacobian */
#define MRP_LAMBDA_MIN 1e-6
/* calibration: the damped first step is tried when the undamped one is more than
 * MRP_PROBE_RATIO times as long (largest component) */
#define MRP_PROBE_RATIO 2.0
/* calibration: converged when the undamped step is below 1e-13 of the largest parameter (or
 * 1), or below MRP_FLOOR_STEP of it and it no longer lowers the cost (rounding) */
#define MRP_FLOOR_STEP 1e-8

/* Kernel signatures (generated straight-line code). */
typedef int (*mrp_closure_jacobian_fn)(const double *x, const double *theta,
    const double *params, double *g, double *J);
typedef int (*mrp_jacobian_fn)(const double *x, const double *theta, const double *params,
    double *J);
/* one subset's indicator F (a single value) with dF/dx and dF/dparams */
typedef int (*mrp_indicator_gradient_fn)(int subset, const double *x, const double *params,
    double *F, double *dFdx, double *dFdp);
typedef int (*mrp_ik_fn)(const double *x, const double *params, double *theta);

/* A robot as the runtime sees it. Scheme row s of `schemes` (row length dof + 2 max_passive + 1):
 * locked[dof - 1], driver, passive[max_passive], indicator subset of each passive actuator
 * [max_passive], the driver's subset. `subsets`: nsubsets rows of dof legs. `orientation`: index
 * of the first orientation coordinate of the pose (2 planar: phi; 3 spatial: roll, pitch, yaw). */
typedef struct {
    int m, dof, npose, nparams, nsubsets, nschemes, max_passive, orientation;
    const int *schemes;
    const int *subsets;
    const double *nominal, *home, *stroke_min, *stroke_max;
    const int *calibrated;
    mrp_closure_jacobian_fn closure_and_jacobian;
    mrp_jacobian_fn jacobian_theta, jacobian_params;
    mrp_indicator_gradient_fn indicator_gradient;
    mrp_ik_fn ik;
    /* passive constraint rows of a lower-mobility robot (dof + npassive = npose): rows m ..
     * m + npassive - 1 of closure_and_jacobian and jacobian_params, taken by every square
     * Newton system besides its legs */
    int npassive;
    /* the platform's coordinates, the first of the pose: npose, or fewer for a robot with
     * chain legs, whose pose is (platform pose, joint coordinates) */
    int nplatform;
} mrp_model;

/* Doubles of workspace any runtime function but mrp_calibrate needs (compile-time constant;
 * a lower-mobility robot passes m + npassive for m and npose for dof). */
#define MRP_WORK_SIZE(m, dof, npose, nparams, nsubsets) \
    (3L * (m) * (npose) + 3L * (m) * (nparams) + (long)(m) * (m) + 4L * (m) + 2L * (nsubsets) \
     + 4L * (npose) + 2L * (nparams) + 3L * (dof) * (dof) + 2L * (dof) * (nparams) \
     + 2L * (dof) + 2L * (npose) * (npose) + 2L * (m) + 16L)

/* Calibration summary written by mrp_calibrate (null_vector: nparams doubles, caller's). */
typedef struct {
    int iterations;       /* Gauss-Newton / Levenberg-Marquardt iterations taken */
    int rank;             /* rank of the (column-scaled) identification Jacobian */
    int records_used;     /* records with a model MRP near their readings */
    double condition;     /* its condition number (scaled columns) */
    double rms_first;     /* rms residual at params0 (weighted) */
    double rms_last;      /* rms residual at the estimate */
    int lost_record;      /* first record that lost its model MRP at the last rejected step, -1 */
    int lost_status;      /* why: a status of mrp or MRP_RECORD_MODEL_OUTSIDE_STROKE + actuator */
} mrp_calibration_summary;

#endif /* MRP_RUNTIME_H */
