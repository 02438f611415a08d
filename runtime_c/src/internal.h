/* Internal helpers of the slipest runtime (not installed). */
#ifndef SLIPEST_INTERNAL_H
#define SLIPEST_INTERNAL_H

#include <math.h>
#include <string.h>

#include "slipest/slipest.h"

#define SLIP_MAGIC_EKF 0x534b4546u
#define SLIP_MAGIC_UKF 0x534b5546u
#define SLIP_MAGIC_SMO 0x53534d4fu
#define SLIP_MAGIC_MHE 0x534d4845u

extern const slip_model_t *const slip_compiled_models[SLIP_MODEL_COUNT];

/** 1 if the two NUL-terminated names are equal. The lookups by name run only at init; newlib's strcmp
 *  (word at a time) is 732 bytes of flash on a Cortex-M4F, this loop about 20. */
static inline int slip_name_equal(const char *a, const char *b)
{
    while (*a != '\0' && *a == *b) {
        ++a;
        ++b;
    }
    return *a == *b;
}

/** 1 if all n values are finite: v * 0 is (+-)0 for a finite v and NaN for an infinite or NaN one, and a
 *  sum with a NaN is NaN; branch-free, so cheaper than isfinite per value (x86: 8 instructions a value
 *  with isfinite; the M4F: ~5), one multiply-accumulate a value (the M4F's vmla: 3 instructions a value
 *  with the loads and the loop, 4.5 with v - v summed), and by 4 for a quarter of the loop overhead. */
static inline int slip_all_finite_here(const slip_real_t *v, int32_t n)
{
    slip_real_t a = 0;
    int32_t i;
    for (i = 0; i + 4 <= n; i += 4) {
        a += v[i] * (slip_real_t)0;
        a += v[i + 1] * (slip_real_t)0;
        a += v[i + 2] * (slip_real_t)0;
        a += v[i + 3] * (slip_real_t)0;
    }
    for (; i < n; ++i) {
        a += v[i] * (slip_real_t)0;
    }
    return a == 0;
}

/* slip_all_finite: inline where speed is asked for; in a file compiled with -Os, a call of the one
 * external copy in status.c (slip_all_finite_shared): gcc -Os does not inline it and would give every
 * file its own copy (5 x 132 bytes on a Cortex-M4F). */
int slip_all_finite_shared(const slip_real_t *v, int32_t n);
#if defined(__OPTIMIZE_SIZE__)
#define slip_all_finite slip_all_finite_shared
#else
#define slip_all_finite slip_all_finite_here
#endif

/** The local origin's move for a translation state x (SLIP_LOCAL_ORIGIN): the whole-unit shift that
 *  brings x below 1 in magnitude, 0 if it is already (or too large to move exactly). trunc(x) lies in
 *  (x / 2, x] for |x| >= 1, so x - trunc(x) is exact (Sterbenz), and so is origin + trunc(x) while the
 *  origin is an integer below 2^24. */
static inline slip_real_t slip_origin_shift(slip_real_t x)
{
    return (x >= 1 || x <= -1) && x < (slip_real_t)1e9 && x > (slip_real_t)-1e9 ? (slip_real_t)(int32_t)x
                                                                                 : (slip_real_t)0;
}

/** Input and output names of the Kalman step (ekf_step, ukf_step): kalman.c's, also checked by the MHE. */
extern const char *const slip_kalman_in[];
extern const char *const slip_kalman_out[];

/**
 * The model parameters an estimator keeps: @p given (model->n_params values; NULL: the descriptor's
 * param_default) into @p dst (SLIP_NP_MAX). SLIP_ERR_MODEL if the model has more parameters than this
 * build holds, SLIP_ERR_NONFINITE if a value is not finite; @p dst is written only on SLIP_OK.
 */
slip_status_t slip_copy_params(const slip_model_t *m, const slip_real_t *given, slip_real_t *dst);

/** Relative tolerance of the symmetry check of a given covariance at init/reset (Python: estimator.SYMMETRY_TOL). */
#define SLIP_SYMMETRY_TOL ((slip_real_t)(SLIP_REAL_IS_FLOAT ? 1e-6 : 1e-12))

/* |v| in one instruction (vabs; v < 0 ? -v : v keeps -0 negative, so a compiler may not make it one): each use is a
 * magnitude, where -0 and +0 are the same */
static inline slip_real_t slip_abs(slip_real_t v)
{
#if SLIP_REAL_IS_FLOAT
    return fabsf(v);
#else
    return fabs(v);
#endif
}

static inline slip_real_t slip_sqrt(slip_real_t v)
{
#if SLIP_REAL_IS_FLOAT
    return sqrtf(v);
#else
    return sqrt(v);
#endif
}

/** An n x n matrix (column-major) given as a covariance: SLIP_ERR_NONFINITE if a value is not finite,
 *  SLIP_ERR_ARGUMENT if it is not symmetric to rounding (relative to its largest entry, at least 1), else SLIP_OK. */
static inline slip_status_t slip_check_symmetric(const slip_real_t *p, int32_t n)
{
    int32_t i, j;
    slip_real_t scale = 1;
    if (!slip_all_finite(p, n * n)) {
        return SLIP_ERR_NONFINITE;
    }
    for (i = 0; i < n * n; ++i) {
        if (slip_abs(p[i]) > scale) {
            scale = slip_abs(p[i]);
        }
    }
    for (j = 0; j < n; ++j) {
        for (i = 0; i < j; ++i) {
            if (slip_abs(p[i + j * n] - p[j + i * n]) > SLIP_SYMMETRY_TOL * scale) {
                return SLIP_ERR_ARGUMENT;
            }
        }
    }
    return SLIP_OK;
}

/** 1 if lo[i] <= v[i] <= hi[i] for the n values (a NaN is outside). */
static inline int slip_in_range(const slip_real_t *v, int32_t n, const slip_real_t *lo, const slip_real_t *hi)
{
    int32_t i;
    for (i = 0; i < n; ++i) {
        if (!(v[i] >= lo[i] && v[i] <= hi[i])) {
            return 0;
        }
    }
    return 1;
}

/**
 * A covariance given by the caller (P0, model->nx square): SLIP_ERR_NONFINITE / SLIP_ERR_ARGUMENT as
 * slip_check_symmetric, SLIP_ERR_RANGE if a diagonal entry is outside [variance_min, variance_max],
 * SLIP_ERR_NOT_POSITIVE_DEFINITE unless its plain Cholesky factorisation succeeds (an absolute test:
 * every pivot > 0, no tolerance). On SLIP_OK @p p_sym receives its lower triangle mirrored (the triangle
 * the factor reads) and @p l its lower Cholesky factor with zeros above the diagonal (n*n each, column-major),
 * as Python's slipest.models.estimator.checked_covariance.
 */
/* The "held" warnings of a Kalman step (Python's slipest.models.ekf.held_status): SLIP_WARN_SLIP_HELD
 * where a slip's obs is 0 (stopped), SLIP_WARN_SLIP_UNOBSERVED where it is observable but its variance after
 * the update (p_next: the full covariance, column-major; NULL: diag(L_next L_next^T)) stays above
 * (1 - SLIP_UNINFORMED_REL) (diag(L_prev L_prev^T) + q obs dt), and only if something was measured
 * (measured != 0: a step without any measurement is SLIP_WARN_NO_MEASUREMENT, not "by design"). */
uint32_t slip_kalman_held(const slip_model_t *m, const slip_real_t *L_prev, const slip_real_t *L_next,
                          const slip_real_t *p_next, const slip_real_t *q, const slip_real_t *obs, slip_real_t dt,
                          int measured);

slip_status_t slip_covariance_factor(const slip_model_t *m, const slip_real_t *p, slip_real_t *p_sym, slip_real_t *l);

/**
 * The noise tuning of a Kalman filter or MHE (q: nx, r: nz): SLIP_ERR_NONFINITE for a non-finite value,
 * SLIP_ERR_ARGUMENT for q < 0 or r <= 0, SLIP_ERR_RANGE for q above variance_max or r outside
 * [variance_min, variance_max] (slipest.models.ranges), else SLIP_OK.
 */
slip_status_t slip_check_tuning(const slip_model_t *m, const slip_real_t *q, const slip_real_t *r);

/** An initial state x0 (nx; NULL: none given, SLIP_OK): SLIP_ERR_NONFINITE, SLIP_ERR_RANGE outside the
 *  model's state ranges (state_range_lower/upper), else SLIP_OK. */
slip_status_t slip_check_x0(const slip_model_t *m, const slip_real_t *x0);

/** A view of a family's work struct (slip_kalman_work_t, slip_smo_work_t) with its capacities. */
typedef struct slip_work_view {
    const slip_real_t **arg;
    slip_real_t **res;
    slip_real_t *out;
    int32_t n_arg, n_res, n_iw, n_w, n_out, n_in_numel;
} slip_work_view_t;

#define SLIP_WORK_VIEW(wk, in_cap)                                                                  \
    {(wk)->arg, (wk)->res, (wk)->out, (int32_t)(sizeof (wk)->arg / sizeof (wk)->arg[0]),            \
     (int32_t)(sizeof (wk)->res / sizeof (wk)->res[0]), (int32_t)(sizeof (wk)->iw / sizeof (wk)->iw[0]), \
     (int32_t)(sizeof (wk)->w / sizeof (wk)->w[0]), (int32_t)(sizeof (wk)->out / sizeof (wk)->out[0]), (in_cap)}

/**
 * Checks the common step inputs and fills zbuf (masked entries zeroed) and maskbuf (mask as reals).
 * Returns SLIP_OK or an error; *any_meas is set to 1 if some measurement is present.
 */
slip_status_t slip_check_step_inputs(const slip_model_t *m, const slip_real_t *u, const slip_real_t *z,
                                     const uint8_t *mask, slip_real_t dt, slip_real_t *zbuf, slip_real_t *maskbuf,
                                     int *any_meas);

/** 1 if function @p fn has inputs/outputs named as expected (NULL-terminated lists) and fits @p v. */
int slip_function_matches(const slip_function_t *fn, const char *const *in_names, const char *const *out_names,
                          const slip_work_view_t *v);

/** Points v->res at consecutive slices of v->out; returns 0 if they do not fit. */
int slip_bind_outputs(const slip_function_t *fn, const slip_work_view_t *v);

/** One step's gate and divergence decisions (Python's HealthPlan), applied by slip_health_commit. Only the
 *  first n_groups / nz entries of the per-group / per-measurement arrays are set. */
typedef struct slip_health_plan {
    int32_t present[SLIP_NZ_MAX];      /**< per group: channels present in the step's mask */
    int32_t consecutive[SLIP_NZ_MAX];  /**< per group: consecutive rejections after this step */
    uint8_t gated[SLIP_NZ_MAX];        /**< per measurement: 1 if gated out */
    int32_t reopened;                  /**< groups accepted by reopen_after */
    uint32_t warnings;                 /**< SLIP_WARN_GATED, SLIP_WARN_DIVERGED */
    int32_t push, dof;                 /**< 1: the step enters the window with nis over dof channels */
    slip_real_t nis;
    slip_real_t standing[SLIP_NX_MAX]; /**< per state: held stretch (s) after this step (if has_standing) */
    int32_t has_standing;              /**< 1: slip_health_starts filled standing (else commit keeps the health's) */
    int32_t n_reopen;                  /**< slips to re-open after this step (slip_health_starts) */
    int32_t reopen[SLIP_NX_MAX];       /**< their state indices, increasing */
} slip_health_plan_t;

/** Settings (cfg NULL or 0 members: m->health_defaults) and thresholds: SLIP_ERR_ARGUMENT out of range,
 *  SLIP_ERR_NONFINITE for a NaN probability, SLIP_ERR_MODEL without health_defaults. Then reset it. */
slip_status_t slip_health_init(slip_health_t *h, const slip_model_t *m, const slip_health_config_t *cfg);
/** Gate and window state empty, counters 0. */
void slip_health_reset(slip_health_t *h);
/** The step's plan for its mask (nz reals 0/1). */
void slip_health_plan(const slip_health_t *h, int32_t nz, const slip_real_t *mask, slip_health_plan_t *p);
/** 1 if the full step's NIS exceeds the smallest threshold of a present group (else every group passes). */
int slip_health_needs_gate(const slip_health_t *h, const slip_health_plan_t *p, slip_real_t nis_full);
/** No gate needed: the present groups' counts restart. */
void slip_health_passed(const slip_health_t *h, slip_health_plan_t *p);
/** Masks out (in @p mask) the groups failing their gate (re-opening applied); 1 if the mask changed. */
int slip_health_gate(const slip_health_t *h, slip_health_plan_t *p, int32_t nz, const slip_real_t *group_nis,
                     slip_real_t *mask);
/** The divergence test with the update's NIS over @p mask_used; the step's health warnings. */
uint32_t slip_health_update(const slip_health_t *h, slip_health_plan_t *p, int32_t nz, slip_real_t nis,
                            const slip_real_t *mask_used);
/** The slips to re-open after this step (Python's HealthPlan.starts): each held slip's (@p obs 0) stretch
 *  grows by @p dt; an observable one whose stretch reached start_reopen_s is listed. Returns their count. */
int32_t slip_health_starts(const slip_health_t *h, slip_health_plan_t *p, const slip_model_t *m,
                           const slip_real_t *obs, slip_real_t dt);
/** The plan's slips re-opened in the column-major factor @p L (nx*nx, lower) and, if not NULL, @p P
 *  (nx*nx): variance p0[i * p0_stride] (the prior's diagonal: stride nx + 1 in a matrix, 1 in a vector),
 *  cross-covariances 0 (Python's slipest.models.health.reopen_slip). */
void slip_health_reopen(const slip_health_plan_t *p, const slip_real_t *p0, int32_t p0_stride, int32_t nx,
                        slip_real_t *L, slip_real_t *P);
/** Applies an accepted step's plan (gate counts, window, counters). */
void slip_health_commit(slip_health_t *h, const slip_health_plan_t *p, int32_t nz);

/** The result errors of a step, counted in slip_health_counters_t::rejected_steps. */
static inline int slip_is_result_error(slip_status_t s)
{
    return s == SLIP_ERR_NOT_POSITIVE_DEFINITE || s == SLIP_ERR_NONFINITE_RESULT || s == SLIP_ERR_EVAL;
}

/** Output names of the gate functions (ekf_gate, ukf_gate). */
extern const char *const slip_gate_out[];

#endif /* SLIPEST_INTERNAL_H */
