/*
 * C unit tests of the slipest runtime, for every compiled-in model and estimator:
 * every status path, rejected inputs (NULL, dt, NaN/Inf, mask) leave the state bit for bit unchanged,
 * masked measurements, all masked (SLIP_WARN_NO_MEASUREMENT), stopped wheel (SLIP_WARN_SLIP_HELD),
 * SMO gain violations, long runs keep P symmetric positive definite, the low-pass design; the MHE
 * (when the generated folder has it): fallback with max_iter 1, rejected steps keep the window.
 */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "slipest/slipest.h"

static int failures = 0;
static int checks = 0;

#define CHECK(cond)                                                                                   \
    do {                                                                                              \
        ++checks;                                                                                     \
        if (!(cond)) {                                                                                \
            ++failures;                                                                               \
            fprintf(stderr, "%s:%d: CHECK failed: %s [%s]\n", __FILE__, __LINE__, #cond, context);    \
        }                                                                                             \
    } while (0)

#define CHECK_STATUS(expr, want)                                                                      \
    do {                                                                                              \
        slip_status_t got_ = (expr);                                                                  \
        ++checks;                                                                                     \
        if (got_ != (want)) {                                                                         \
            ++failures;                                                                               \
            fprintf(stderr, "%s:%d: %s returned %s, expected %s [%s]\n", __FILE__, __LINE__, #expr,   \
                    slip_status_name(got_), slip_status_name(want), context);                         \
        }                                                                                             \
    } while (0)

static char context[256] = "";

#if SLIP_REAL_IS_FLOAT
#define TOL_SYM 1e-5
#else
#define TOL_SYM 1e-12
#endif

/* deterministic pseudo-random numbers in [-1, 1] */
static unsigned long lcg_state = 12345u;
static double urand(void)
{
    lcg_state = (lcg_state * 1103515245u + 12345u) & 0x7fffffffu;
    return (double)lcg_state / (double)0x3fffffff - 1.0;
}

/* A plausible moving input and a measurement consistent with a state x (measured states copied). */
static void make_sample(const slip_model_t *m, const slip_real_t *x, double speed, slip_real_t *u, slip_real_t *z)
{
    int32_t i;
    for (i = 0; i < m->nu; ++i) {
        u[i] = (slip_real_t)(speed * (1.0 + 0.1 * urand()));
    }
    for (i = 0; i < m->nz; ++i) {
        int k = slip_state_index(m, m->measurement_names[i]);
        z[i] = (slip_real_t)((k >= 0 ? (double)x[k] : 0.0) + 0.001 * urand());
    }
}

/* mask[i] = 1 for the measurements make_sample makes consistent with the state (those reading a state
 * by name); 0 for the others (a gyro's yaw rate, a GNSS velocity: make_sample gives them 0). */
static void state_measurements(const slip_model_t *m, uint8_t *mask)
{
    int32_t i;
    for (i = 0; i < m->nz; ++i) {
        mask[i] = slip_state_index(m, m->measurement_names[i]) >= 0;
    }
}

/* The local-origin tests' measurements: z rounded to millimetre steps (z + offset is then exact in float
 * too) and zb = z with the translation measurements moved by offset. */
static void offset_sample(const slip_model_t *m, double offset, slip_real_t *z, slip_real_t *zb)
{
    int32_t i;
    for (i = 0; i < m->nz; ++i) {
        z[i] = (slip_real_t)(floor((double)z[i] * 1024.0 + 0.5) / 1024.0);
        zb[i] = z[i];
    }
    for (i = 0; i < m->nx; ++i) {
        if (m->translation_measurement[i] >= 0) {
            zb[m->translation_measurement[i]] = (slip_real_t)(z[m->translation_measurement[i]] + offset);
        }
    }
}

static int slip_all_finite_test(const slip_real_t *v, int32_t n)
{
    int32_t i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

static int chol_pd(const slip_real_t *P, int32_t n)
{
    double l[SLIP_NX_MAX * SLIP_NX_MAX];
    int32_t i, j, k;
    for (j = 0; j < n; ++j) {
        for (i = j; i < n; ++i) {
            double s = (double)P[i + j * n];
            for (k = 0; k < j; ++k) {
                s -= l[i + k * n] * l[j + k * n];
            }
            if (i == j) {
                if (!(s > 0)) {
                    return 0;
                }
                l[j + j * n] = sqrt(s);
            } else {
                l[i + j * n] = s / l[j + j * n];
            }
        }
    }
    return 1;
}

static double asym(const slip_real_t *P, int32_t n)
{
    double worst = 0.0, scale = 1e-300;
    int32_t i, j;
    for (i = 0; i < n * n; ++i) {
        if (fabs((double)P[i]) > scale) {
            scale = fabs((double)P[i]);
        }
    }
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            double d = fabs((double)P[i + j * n] - (double)P[j + i * n]);
            if (d > worst) {
                worst = d;
            }
        }
    }
    return worst / scale;
}

static void test_status(void)
{
    strcpy(context, "status");
    CHECK(slip_status_is_error(SLIP_ERR_ARGUMENT) == 1);
    CHECK(slip_status_is_error(SLIP_WARN_SLIP_HELD) == 0);
    CHECK(slip_status_is_error(SLIP_OK) == 0);
    CHECK(strcmp(slip_status_name(SLIP_ERR_NOT_POSITIVE_DEFINITE), "SLIP_ERR_NOT_POSITIVE_DEFINITE") == 0);
    CHECK(strcmp(slip_status_name((slip_status_t)99), "SLIP_UNKNOWN") == 0);
    CHECK(slip_status_from_warnings(0) == SLIP_OK);
    CHECK(slip_status_from_warnings(SLIP_WARN_SLIP_HELD | SLIP_WARN_NO_MEASUREMENT) == SLIP_WARN_SLIP_HELD);
    CHECK(slip_status_from_warnings(SLIP_WARN_SLIP_HELD | SLIP_WARN_GAIN_VIOLATION) == SLIP_WARN_GAIN_VIOLATION);
    CHECK(slip_status_from_warnings(SLIP_WARNING_MASK) == SLIP_WARN_NOT_CONVERGED);
    CHECK(slip_status_from_warnings(SLIP_WARN_NO_MEASUREMENT) == SLIP_WARN_NO_MEASUREMENT);
}

static void test_models(void)
{
    int i;
    strcpy(context, "models");
    CHECK(slip_model_count() >= 1);
    CHECK(slip_model_at(-1) == NULL);
    CHECK(slip_model_at(slip_model_count()) == NULL);
    CHECK(slip_find_model(NULL) == NULL);
    CHECK(slip_find_model("no_such_model") == NULL);
    for (i = 0; i < slip_model_count(); ++i) {
        const slip_model_t *m = slip_model_at(i);
        slip_real_t z[SLIP_NZ_MAX], x0[SLIP_NX_MAX];
        uint8_t mask[SLIP_NZ_MAX];
        int32_t j;
        CHECK(slip_find_model(m->name) == m);
        CHECK(slip_model_function(m, "no_such_function") == NULL);
        CHECK(slip_state_index(m, m->state_names[m->nx - 1]) == m->nx - 1);
        CHECK(slip_state_index(m, "no_such_state") == -1);
        CHECK(slip_input_index(m, m->input_names[0]) == 0);
        /* the structure hash: its own passes, any other is refused */
        CHECK_STATUS(slip_model_check_hash(m, m->spec_hash), SLIP_OK);
        CHECK_STATUS(slip_model_check_hash(m, "0000000000000000"), SLIP_ERR_MODEL);
        CHECK_STATUS(slip_model_check_hash(m, NULL), SLIP_ERR_ARGUMENT);
        CHECK_STATUS(slip_model_check_hash(NULL, m->spec_hash), SLIP_ERR_ARGUMENT);
        CHECK(m->n_params >= 0 && m->n_params <= SLIP_NP_MAX);
        for (j = 0; j < m->n_params; ++j) {
            CHECK(slip_param_index(m, m->param_names[j]) == j);
            CHECK(m->param_units[j] != NULL && isfinite(m->param_default[j]));
        }
        CHECK(slip_param_index(m, "no_such_parameter") == -1);
        for (j = 0; j < m->nz; ++j) {
            z[j] = (slip_real_t)(j + 1);
            mask[j] = 1;
        }
        mask[0] = 0;
        CHECK_STATUS(slip_initial_state(m, z, mask, x0), SLIP_OK);
        CHECK_STATUS(slip_initial_state(NULL, z, mask, x0), SLIP_ERR_ARGUMENT);
        CHECK_STATUS(slip_initial_state(m, z, mask, NULL), SLIP_ERR_ARGUMENT);
        for (j = 0; j < m->nz; ++j) {
            int k = slip_state_index(m, m->measurement_names[j]);
            if (k >= 0) {
                CHECK(x0[k] == (j == 0 ? (slip_real_t)0 : z[j]));
            }
        }
        for (j = 0; j < m->n_slip; ++j) {
            CHECK(x0[m->slip_index[j]] == 0);
        }
    }
}

static void test_lowpass(void)
{
    /* python: design_lowpass(0.5, 0.01, 2, "zoh").coefficients */
    static const double want[6] = {0.999513787443651, 0.03072320757558004, -0.030723207575580048,
                                   0.956064610610662, 0.0004862125563489253, 0.030723207575580048};
    /* python: design_lowpass(0.5, 0.01, 1, "zoh" / "tustin").coefficients (first order: its own code) */
    static const double want1[2][2] = {{0.9690724263048106, 0.03092757369518936},
                                       {0.9690699219933061, 0.030930078006693992}};
    slip_real_t c[SLIP_LPF_NC_MAX];
    int i, order, method;
    strcpy(context, "lowpass");
#if SLIP_LPF_ORDER_MAX > 1
    CHECK_STATUS(slip_lowpass_design((slip_real_t)0.5, (slip_real_t)0.01, 2, SLIP_LPF_ZOH, c), SLIP_OK);
    for (i = 0; i < 6; ++i) {
        /* float: designed in float (rounding of ~10 operations on values <= 1) */
        CHECK(fabs((double)c[i] - want[i]) <= (SLIP_REAL_IS_FLOAT ? 1e-6 : 1e-14));
    }
#else
    (void)want;
    CHECK_STATUS(slip_lowpass_design((slip_real_t)0.5, (slip_real_t)0.01, 2, SLIP_LPF_ZOH, c), SLIP_ERR_ARGUMENT);
#endif
    for (method = 0; method <= 1; ++method) {
        CHECK_STATUS(slip_lowpass_design((slip_real_t)0.5, (slip_real_t)0.01, 1, (slip_lpf_method_t)method, c),
                     SLIP_OK);
        for (i = 0; i < 2; ++i) {
            CHECK(fabs((double)c[i] - want1[method][i]) <= (SLIP_REAL_IS_FLOAT ? 1e-6 : 1e-14));
        }
    }
    for (method = 0; method <= 1; ++method) {
        for (order = 1; order <= SLIP_LPF_ORDER_MAX; ++order) {
            /* DC gain (I - Ad)^-1 Bd, first entry, = 1: solve by Gaussian elimination */
            double a[16], b[4];
            int n = order, j, k;
            sprintf(context, "lowpass order %d method %d", order, method);
            CHECK_STATUS(slip_lowpass_design(2.0, 0.02, order, (slip_lpf_method_t)method, c), SLIP_OK);
            for (j = 0; j < n; ++j) {
                for (k = 0; k < n; ++k) {
                    a[j * n + k] = (j == k ? 1.0 : 0.0) - (double)c[j * n + k];
                }
                b[j] = (double)c[n * n + j];
            }
            for (k = 0; k < n; ++k) {
                for (j = k + 1; j < n; ++j) {
                    double f = a[j * n + k] / a[k * n + k];
                    int l;
                    for (l = k; l < n; ++l) {
                        a[j * n + l] -= f * a[k * n + l];
                    }
                    b[j] -= f * b[k];
                }
            }
            for (k = n - 1; k >= 0; --k) {
                for (j = k + 1; j < n; ++j) {
                    b[k] -= a[k * n + j] * b[j];
                }
                b[k] /= a[k * n + k];
            }
            CHECK(fabs(b[0] - 1.0) < (SLIP_REAL_IS_FLOAT ? 1e-4 : 1e-9));
        }
    }
    strcpy(context, "lowpass errors");
    CHECK_STATUS(slip_lowpass_design(0.5, 0.01, 0, SLIP_LPF_ZOH, c), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_lowpass_design(0.5, 0.01, 5, SLIP_LPF_ZOH, c), SLIP_ERR_ARGUMENT);
    for (order = 1; order <= SLIP_LPF_ORDER_MAX; ++order) {
        CHECK_STATUS(slip_lowpass_design(0.5, 0.01, order, (slip_lpf_method_t)7, c), SLIP_ERR_ARGUMENT);
        CHECK_STATUS(slip_lowpass_design(0.5, 0.01, order, SLIP_LPF_ZOH, NULL), SLIP_ERR_ARGUMENT);
        CHECK_STATUS(slip_lowpass_design(-0.5, 0.01, order, SLIP_LPF_ZOH, c), SLIP_ERR_ARGUMENT);
        CHECK_STATUS(slip_lowpass_design(0.5, 0.0, order, SLIP_LPF_ZOH, c), SLIP_ERR_ARGUMENT);
        CHECK_STATUS(slip_lowpass_design(NAN, 0.01, order, SLIP_LPF_ZOH, c), SLIP_ERR_NONFINITE);
        CHECK_STATUS(slip_lowpass_design(0.5, INFINITY, order, SLIP_LPF_ZOH, c), SLIP_ERR_NONFINITE);
    }
}

/* -- Kalman filters (EKF and UKF share the runner; both public APIs are exercised) ------------- */

typedef struct {
    int ukf;
    slip_ekf_t ekf;
    slip_ukf_t ukf_;
} kf_t;

static kf_t kf_store, kf_copy;

static slip_status_t kf_init(kf_t *f, const slip_model_t *m, const slip_kalman_config_t *cfg)
{
    return f->ukf ? slip_ukf_init(&f->ukf_, m, cfg) : slip_ekf_init(&f->ekf, m, cfg);
}
static slip_status_t kf_step(kf_t *f, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask, slip_real_t dt,
                             slip_kalman_out_t *out)
{
    return f->ukf ? slip_ukf_step(&f->ukf_, u, z, mask, dt, out) : slip_ekf_step(&f->ekf, u, z, mask, dt, out);
}
static slip_status_t kf_reset(kf_t *f, const slip_real_t *x0, const slip_real_t *P0)
{
    return f->ukf ? slip_ukf_reset(&f->ukf_, x0, P0) : slip_ekf_reset(&f->ekf, x0, P0);
}
static const slip_real_t *kf_x(const kf_t *f)
{
    return f->ukf ? slip_ukf_state(&f->ukf_) : slip_ekf_state(&f->ekf);
}
static const slip_real_t *kf_P(const kf_t *f)
{
    return f->ukf ? slip_ukf_covariance(&f->ukf_) : slip_ekf_covariance(&f->ekf);
}
static slip_kalman_t *kf_k(kf_t *f)
{
    return f->ukf ? &f->ukf_.k : &f->ekf.k;
}

/* The filter's state (x and P) equals the saved copy's. */
static int kf_same_state(kf_t *a, kf_t *b, int32_t nx)
{
    return kf_k(a)->cur == kf_k(b)->cur
           && memcmp(kf_k(a)->origin, kf_k(b)->origin, (size_t)nx * sizeof(slip_real_t)) == 0
           && memcmp(kf_k(a)->x_abs, kf_k(b)->x_abs, (size_t)nx * sizeof(slip_real_t)) == 0
           && memcmp(kf_k(a)->x[kf_k(a)->cur], kf_k(b)->x[kf_k(b)->cur], (size_t)nx * sizeof(slip_real_t)) == 0
           && memcmp(kf_k(a)->P[kf_k(a)->cur], kf_k(b)->P[kf_k(b)->cur], (size_t)(nx * nx) * sizeof(slip_real_t)) == 0
           && memcmp(kf_k(a)->L[kf_k(a)->cur], kf_k(b)->L[kf_k(b)->cur], (size_t)(nx * nx) * sizeof(slip_real_t)) == 0;
}

/* 1 if @p l (n x n, column-major) is the Cholesky factor of the diagonal @p p: sqrt of its diagonal, zeros elsewhere. */
static int is_diagonal_factor(const slip_real_t *l, const slip_real_t *p, int32_t n)
{
    int32_t i, j;
    for (j = 0; j < n; ++j) {
        for (i = 0; i < n; ++i) {
            slip_real_t want = i == j ? (slip_real_t)sqrt((double)p[i + i * n]) : (slip_real_t)0;
            if (l[i + j * n] != want) {
                return 0;
            }
        }
    }
    return 1;
}

/* The health probabilities: the defaults take the descriptor's quantiles (Python's, correctly rounded),
 * given as 0 or as their value; 1 (off) needs none; another probability has its quantiles computed at
 * init (SLIP_HEALTH_ANY_PROBABILITY: against scipy's chi2.ppf / norm.ppf) or is refused (a build
 * without the quantile code). */
static void test_health_probabilities(const slip_model_t *m)
{
    static slip_ekf_t ekf;
    slip_kalman_config_t cfg = {NULL, NULL, NULL, NULL, NULL, {0, 0, 0, 0, 0}};
    const slip_health_defaults_t *d = m->health_defaults;
    const slip_health_t *h = &ekf.k.health;
#if SLIP_HEALTH_ANY_PROBABILITY
    const double rel = SLIP_REAL_IS_FLOAT ? 1e-6 : 1e-12; /* the float quantile: a few ulp (normal_quantile) */
#endif
    int32_t j;
    if (slip_model_function(m, "ekf_step") == NULL || !m->has_default_tuning) {
        return;
    }
    sprintf(context, "%s health probabilities", m->name);
    for (j = 0; j < 2; ++j) { /* 0: the defaults; their values given */
        cfg.health.gate_probability = j == 0 ? 0.0 : (double)d->gate_probability;
        cfg.health.divergence_probability = j == 0 ? 0.0 : (double)d->divergence_probability;
        CHECK_STATUS(slip_ekf_init(&ekf, m, &cfg), SLIP_OK);
        CHECK(d->n_gate_threshold >= 1 && h->threshold[0] == (slip_real_t)HUGE_VAL);
        CHECK(h->threshold[1] == d->gate_threshold[0]);
        CHECK(d->n_gate_threshold < 2 || h->threshold[2] == d->gate_threshold[1]);
        CHECK(d->n_gate_threshold >= SLIP_NZ_MAX || h->threshold[d->n_gate_threshold + 1] == (slip_real_t)HUGE_VAL);
        CHECK(h->div_z == d->divergence_z && h->div_z1 == d->divergence_z1 && h->div_chi2_2 == d->divergence_chi2_2);
    }
    cfg.health.gate_probability = 1.0; /* off: every build */
    cfg.health.divergence_probability = 1.0;
    CHECK_STATUS(slip_ekf_init(&ekf, m, &cfg), SLIP_OK);
    CHECK(h->threshold[1] == (slip_real_t)HUGE_VAL && h->div_chi2_2 == (slip_real_t)HUGE_VAL);
    cfg.health.divergence_probability = 0.0;
    cfg.health.gate_probability = 0.99;
#if SLIP_HEALTH_ANY_PROBABILITY
    CHECK_STATUS(slip_ekf_init(&ekf, m, &cfg), SLIP_OK);
    CHECK(fabs((double)h->threshold[1] / 6.6348966010212145 - 1) < rel);
    CHECK(d->n_gate_threshold < 2 || fabs((double)h->threshold[2] / 9.21034037197618 - 1) < rel);
    CHECK(h->div_z == d->divergence_z);
#else
    CHECK_STATUS(slip_ekf_init(&ekf, m, &cfg), SLIP_ERR_ARGUMENT);
#endif
    cfg.health.gate_probability = 0.0;
    cfg.health.divergence_probability = 0.99;
#if SLIP_HEALTH_ANY_PROBABILITY
    CHECK_STATUS(slip_ekf_init(&ekf, m, &cfg), SLIP_OK);
    CHECK(fabs((double)h->div_z / 2.3263478740408408 - 1) < rel);
    CHECK(fabs((double)h->div_z1 / 2.5758293035489004 - 1) < rel);
    CHECK(fabs((double)h->div_chi2_2 / 9.21034037197618 - 1) < rel);
    CHECK(h->threshold[1] == d->gate_threshold[0]);
#else
    CHECK_STATUS(slip_ekf_init(&ekf, m, &cfg), SLIP_ERR_ARGUMENT);
#endif
}

static void test_kalman(const slip_model_t *m, int ukf)
{
    kf_t *f = &kf_store;
    const char *name = ukf ? "ukf" : "ekf";
    slip_kalman_config_t cfg = {NULL, NULL, NULL, NULL, NULL, {0, 0, 0, 0, 0}};
    slip_kalman_out_t out;
    slip_real_t params[SLIP_NP_MAX];
    slip_real_t u[SLIP_NU_MAX], z[SLIP_NZ_MAX], zbad[SLIP_NZ_MAX], ubad[SLIP_NU_MAX];
    slip_real_t q[SLIP_NX_MAX], r[SLIP_NZ_MAX], p0[SLIP_NX_MAX * SLIP_NX_MAX], x0[SLIP_NX_MAX], xbad[SLIP_NX_MAX];
    uint8_t mask[SLIP_NZ_MAX], none[SLIP_NZ_MAX];
    int32_t nx = m->nx, nz = m->nz, i, j;
    slip_status_t s;
    long k;
    const slip_real_t dt = (slip_real_t)0.02;

    memset(f, 0, sizeof *f);
    f->ukf = ukf;
    sprintf(context, "%s %s init", m->name, name);
    if (slip_model_function(m, ukf ? "ukf_step" : "ekf_step") == NULL) {
        CHECK_STATUS(kf_init(f, m, NULL), SLIP_ERR_MODEL);
        return;
    }
    /* not initialised */
    make_sample(m, kf_k(f)->x[0], 1.0, u, z); /* zeros: before init */
    CHECK_STATUS(kf_step(f, u, z, NULL, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(kf_reset(f, z, NULL), SLIP_ERR_ARGUMENT);
    CHECK(kf_x(f) == NULL && kf_P(f) == NULL);
    CHECK_STATUS(ukf ? slip_ukf_init(NULL, m, NULL) : slip_ekf_init(NULL, m, NULL), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(kf_init(f, NULL, NULL), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(ukf ? slip_ukf_step(NULL, u, z, NULL, dt, &out) : slip_ekf_step(NULL, u, z, NULL, dt, &out),
                 SLIP_ERR_ARGUMENT);
    if (!m->has_default_tuning) {
        /* a model with no default tuning (a user's own): init without one is an argument error; the
           tests below need the defaults (its filters run in Python's tests through slip_replay) */
        CHECK_STATUS(kf_init(f, m, NULL), SLIP_ERR_ARGUMENT);
        CHECK(kf_x(f) == NULL);
        return;
    }
    /* bad tuning */
    memcpy(q, m->q, (size_t)nx * sizeof *q);
    memcpy(r, m->r, (size_t)nz * sizeof *r);
    memcpy(p0, m->p0, (size_t)(nx * nx) * sizeof *p0);
    cfg.q = q;
    cfg.r = r;
    cfg.p0 = p0;
    r[0] = 0;
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_ARGUMENT);
    r[0] = (slip_real_t)NAN;
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_NONFINITE);
    r[0] = m->r[0];
    q[1] = -1;
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_ARGUMENT);
    q[1] = (slip_real_t)INFINITY;
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_NONFINITE);
    q[1] = m->q[1];
    p0[1] = (slip_real_t)0.5; /* not symmetric */
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_ARGUMENT);
    p0[1] = 0;
    p0[0] = -1; /* a variance outside [variance_min, variance_max] */
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_RANGE);
    p0[0] = 0; /* semi-definite: rejected too (the state is its Cholesky factor) */
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_RANGE);
    p0[0] = (slip_real_t)1e13;
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_RANGE);
    /* indefinite by a correlation beside a large variance: the absolute test rejects it (a test relative
       to the largest entry passed such a P0 in float, issue 15) */
    p0[0] = (slip_real_t)1e4;
    p0[1 + nx] = (slip_real_t)1e4;
    p0[nx - 1 + (nx - 2) * nx] = p0[nx - 2 + (nx - 1) * nx] = (slip_real_t)1.01 * p0[nx * nx - 1]; /* > the last variance */
    p0[nx - 2 + (nx - 2) * nx] = p0[nx * nx - 1];
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_NOT_POSITIVE_DEFINITE);
    memcpy(p0, m->p0, (size_t)(nx * nx) * sizeof *p0);
    q[0] = (slip_real_t)2e12; /* above variance_max */
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_RANGE);
    q[0] = m->q[0];
    r[0] = (slip_real_t)1e-20; /* below variance_min */
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_RANGE);
    r[0] = m->r[0];
    for (i = 0; i < nx; ++i) { /* an initial state outside the state ranges */
        xbad[i] = 0;
    }
    xbad[m->slip_index[0]] = (slip_real_t)2; /* a slip above its bound */
    cfg.x0 = xbad;
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_RANGE);
    cfg.x0 = NULL;
    if (m->n_params > 0) { /* a model parameter outside its range */
        memcpy(params, m->param_default, (size_t)m->n_params * sizeof *params);
        params[0] = m->param_upper[0] * 2 + 1;
        cfg.params = params;
        CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_RANGE);
        cfg.params = NULL;
    }
    if (m->n_params > 0) { /* a non-finite model parameter */
        memcpy(params, m->param_default, (size_t)m->n_params * sizeof *params);
        params[0] = (slip_real_t)NAN;
        cfg.params = params;
        CHECK_STATUS(kf_init(f, m, &cfg), SLIP_ERR_NONFINITE);
        cfg.params = NULL;
    }
    CHECK(kf_x(f) == NULL); /* every rejected init left it uninitialised */
    /* good */
    for (i = 0; i < nz; ++i) {
        z[i] = (slip_real_t)(0.1 * (i + 1));
    }
    slip_initial_state(m, z, NULL, x0);
    cfg.x0 = x0;
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_OK);
    CHECK(memcmp(kf_x(f), x0, (size_t)nx * sizeof *x0) == 0);
    CHECK(memcmp(kf_P(f), m->p0, (size_t)(nx * nx) * sizeof *p0) == 0);
    CHECK(is_diagonal_factor(kf_k(f)->L[kf_k(f)->cur], m->p0, nx));
    CHECK_STATUS(kf_init(f, m, NULL), SLIP_OK); /* defaults, x0 = 0 */
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_OK);

    /* a few good steps */
    sprintf(context, "%s %s steps", m->name, name);
    for (k = 0; k < 50; ++k) {
        make_sample(m, kf_x(f), 1.0, u, z);
        s = kf_step(f, u, z, NULL, dt, &out);
        CHECK(!slip_status_is_error(s));
        CHECK(s == slip_status_from_warnings(out.warnings));
    }
    CHECK(memcmp(out.x, kf_x(f), (size_t)nx * sizeof *x0) == 0);

    /* rejected inputs leave the state unchanged */
    sprintf(context, "%s %s rejections", m->name, name);
    make_sample(m, kf_x(f), 1.0, u, z);
    kf_copy = *f;
    out.warnings = 12345u;
    CHECK_STATUS(kf_step(f, NULL, z, NULL, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(kf_step(f, u, NULL, NULL, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(kf_step(f, u, z, NULL, 0, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(kf_step(f, u, z, NULL, -dt, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(kf_step(f, u, z, NULL, (slip_real_t)NAN, &out), SLIP_ERR_NONFINITE);
    CHECK_STATUS(kf_step(f, u, z, NULL, (slip_real_t)INFINITY, &out), SLIP_ERR_NONFINITE);
    for (i = 0; i < m->nu; ++i) {
        memcpy(ubad, u, sizeof ubad);
        ubad[i] = (slip_real_t)NAN;
        CHECK_STATUS(kf_step(f, ubad, z, NULL, dt, &out), SLIP_ERR_NONFINITE);
        ubad[i] = (slip_real_t)-INFINITY;
        CHECK_STATUS(kf_step(f, ubad, z, NULL, dt, &out), SLIP_ERR_NONFINITE);
    }
    for (i = 0; i < nz; ++i) {
        memcpy(zbad, z, sizeof zbad);
        zbad[i] = (slip_real_t)NAN;
        CHECK_STATUS(kf_step(f, u, zbad, NULL, dt, &out), SLIP_ERR_NONFINITE);
        zbad[i] = (slip_real_t)INFINITY;
        CHECK_STATUS(kf_step(f, u, zbad, NULL, dt, &out), SLIP_ERR_NONFINITE);
        for (j = 0; j < nz; ++j) {
            mask[j] = 1;
        }
        mask[i] = 2;
        CHECK_STATUS(kf_step(f, u, z, mask, dt, &out), SLIP_ERR_ARGUMENT);
    }
    CHECK_STATUS(kf_reset(f, NULL, NULL), SLIP_ERR_ARGUMENT);
    memcpy(xbad, kf_x(f), (size_t)nx * sizeof *x0);
    xbad[0] = (slip_real_t)NAN;
    CHECK_STATUS(kf_reset(f, xbad, NULL), SLIP_ERR_NONFINITE);
    memcpy(p0, m->p0, (size_t)(nx * nx) * sizeof *p0);
    p0[nx * nx - 1] = -1;
    CHECK_STATUS(kf_reset(f, kf_x(&kf_copy), p0), SLIP_ERR_RANGE);
    p0[nx * nx - 1] = m->p0[nx * nx - 1];
    p0[nx - 1 + (nx - 2) * nx] = p0[nx - 2 + (nx - 1) * nx] = (slip_real_t)1.01 * p0[nx * nx - 1];
    p0[nx - 2 + (nx - 2) * nx] = p0[nx * nx - 1];
    CHECK_STATUS(kf_reset(f, kf_x(&kf_copy), p0), SLIP_ERR_NOT_POSITIVE_DEFINITE);
    memcpy(xbad, kf_x(f), (size_t)nx * sizeof *x0);
    xbad[m->slip_index[0]] = (slip_real_t)-2;
    CHECK_STATUS(kf_reset(f, xbad, NULL), SLIP_ERR_RANGE);
    CHECK(kf_same_state(f, &kf_copy, nx));
    CHECK(out.warnings == 12345u); /* out not written on error */

    /* a factor whose covariance is singular, and no process noise to lift it: a pivot 0, rejected */
    for (i = 0; i < nx; ++i) {
        q[i] = 0;
    }
    memcpy(p0, m->p0, (size_t)(nx * nx) * sizeof *p0);
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_OK);
    for (i = 0; i < nx * nx; ++i) {
        kf_k(f)->L[kf_k(f)->cur][i] = 0;
    }
    kf_copy = *f;
    CHECK_STATUS(kf_step(f, u, z, NULL, dt, &out), SLIP_ERR_NOT_POSITIVE_DEFINITE);
    CHECK(kf_same_state(f, &kf_copy, nx));
    memcpy(q, m->q, (size_t)nx * sizeof *q);
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_OK);
    /* a NaN in the state (not possible through the API): the result is not finite, rejected */
    kf_k(f)->L[kf_k(f)->cur][0] = (slip_real_t)NAN;
    kf_copy = *f;
    CHECK_STATUS(kf_step(f, u, z, NULL, dt, &out), SLIP_ERR_NONFINITE_RESULT);
    CHECK(kf_same_state(f, &kf_copy, nx));
    CHECK_STATUS(kf_init(f, m, &cfg), SLIP_OK);
    if (!ukf) { /* kalman.c reads all of P only when a variance is >= 1e37 (P = L L^T bounds the rest below) */
        static const uint8_t unmeasured[SLIP_NZ_MAX] = {0};
        int32_t last = nx * nx - 1;
        kf_k(f)->L[kf_k(f)->cur][last] = (slip_real_t)4e18; /* variance 1.6e37: finite, all of P read */
        s = kf_step(f, u, z, unmeasured, dt, &out);
        CHECK(s >= SLIP_OK && kf_P(f)[last] >= (slip_real_t)1e37 && slip_all_finite_test(kf_P(f), nx * nx));
        CHECK_STATUS(kf_init(f, m, &cfg), SLIP_OK);
        kf_k(f)->L[kf_k(f)->cur][last] = (slip_real_t)2e19; /* variance 4e38: beyond FLT_MAX, fine in double */
        kf_copy = *f;
        s = kf_step(f, u, z, unmeasured, dt, &out);
        if (SLIP_REAL_IS_FLOAT) {
            CHECK_STATUS(s, SLIP_ERR_NONFINITE_RESULT);
            CHECK(kf_same_state(f, &kf_copy, nx));
        } else {
            CHECK(s >= SLIP_OK && kf_P(f)[last] >= (slip_real_t)3.9e38 && slip_all_finite_test(kf_P(f), nx * nx));
        }
        CHECK_STATUS(kf_init(f, m, &cfg), SLIP_OK);
    }
    /* inputs outside their physical ranges (slipest.models.ranges): rejected before anything is computed */
    kf_copy = *f;
    out.warnings = 12345u;
    for (i = 0; i < m->nu; ++i) {
        memcpy(ubad, u, sizeof ubad);
        ubad[i] = m->input_upper[i] * (slip_real_t)1.5;
        CHECK_STATUS(kf_step(f, ubad, z, NULL, dt, &out), SLIP_ERR_RANGE);
        ubad[i] = (slip_real_t)(SLIP_REAL_IS_FLOAT ? 1e30 : 1e300);
        CHECK_STATUS(kf_step(f, ubad, z, NULL, dt, &out), SLIP_ERR_RANGE);
    }
    for (i = 0; i < nz; ++i) {
        memcpy(zbad, z, sizeof zbad);
        zbad[i] = m->measurement_lower[i] * (slip_real_t)1.5;
        CHECK_STATUS(kf_step(f, u, zbad, NULL, dt, &out), SLIP_ERR_RANGE);
        zbad[i] = (slip_real_t)(SLIP_REAL_IS_FLOAT ? FLT_MAX : DBL_MAX); /* the NIS would be inf */
        CHECK_STATUS(kf_step(f, u, zbad, NULL, dt, &out), SLIP_ERR_RANGE);
    }
    CHECK_STATUS(kf_step(f, u, z, NULL, m->dt_max * (slip_real_t)1.01, &out), SLIP_ERR_RANGE);
    CHECK_STATUS(kf_step(f, u, z, NULL, (slip_real_t)(SLIP_REAL_IS_FLOAT ? FLT_MAX : DBL_MAX), &out), SLIP_ERR_RANGE);
    CHECK(kf_same_state(f, &kf_copy, nx));
    CHECK(out.warnings == 12345u); /* out not written on error */
    CHECK_STATUS(kf_reset(f, kf_x(f), NULL), SLIP_OK);
    CHECK(memcmp(kf_P(f), m->p0, (size_t)(nx * nx) * sizeof *p0) == 0);

    /* masked measurements: a NaN where masked is not read */
    sprintf(context, "%s %s masks", m->name, name);
    make_sample(m, kf_x(f), 1.0, u, z);
    for (j = 0; j < nz; ++j) {
        mask[j] = 1;
        none[j] = 0;
    }
    mask[0] = 0;
    z[0] = (slip_real_t)NAN;
    s = kf_step(f, u, z, mask, dt, &out);
    CHECK(!slip_status_is_error(s));
    CHECK((out.warnings & SLIP_WARN_NO_MEASUREMENT) == 0);
    CHECK(out.innovation[0] == 0);
    for (j = 0; j < nz; ++j) {
        z[j] = (slip_real_t)NAN;
    }
    s = kf_step(f, u, z, none, dt, &out);
    /* moving, nothing measured: no-measurement (neither stopped nor unobservable by design) */
    CHECK(s == SLIP_WARN_NO_MEASUREMENT);
    CHECK((out.warnings & SLIP_HELD_BITS) == 0);
    CHECK((out.warnings & SLIP_WARN_NO_MEASUREMENT) != 0);
    CHECK(out.nis == 0);

    /* stopped wheel: slips unobservable, held (estimate and variance unchanged) */
    sprintf(context, "%s %s stopped", m->name, name);
    CHECK_STATUS(kf_reset(f, x0, NULL), SLIP_OK);
    for (k = 0; k < 20; ++k) {
        make_sample(m, kf_x(f), 1.0, u, z);
        kf_step(f, u, z, NULL, dt, &out);
    }
    kf_copy = *f;
    for (k = 0; k < 10; ++k) {
        make_sample(m, kf_x(f), 0.0, u, z);
        s = kf_step(f, u, z, NULL, dt, &out);
        /* the most severe bit: the synthetic fixes may also be gated (SLIP_WARN_GATED) */
        CHECK(s == slip_status_from_warnings(out.warnings));
        CHECK((out.warnings & SLIP_WARN_SLIP_HELD) != 0);
    }
    for (j = 0; j < m->n_slip; ++j) {
        int32_t si = m->slip_index[j];
        CHECK(out.observable[si] == 0);
        CHECK(fabs((double)kf_x(f)[si] - (double)kf_x(&kf_copy)[si]) <= TOL_SYM); /* UKF: sigma-point mean roundoff */
    }

    /* long run: P stays symmetric positive definite, the state finite */
    sprintf(context, "%s %s long run", m->name, name);
    CHECK_STATUS(kf_reset(f, x0, NULL), SLIP_OK);
    for (k = 0; k < 20000; ++k) {
        double speed = (k / 2000) % 3 == 2 ? 0.0 : 1.0 + 0.5 * sin((double)k * 1e-3);
        make_sample(m, kf_x(f), speed, u, z);
        for (j = 0; j < nz; ++j) {
            mask[j] = (uint8_t)((k + j) % 7 != 0);
        }
        s = kf_step(f, u, z, mask, dt, &out);
        if (slip_status_is_error(s)) {
            CHECK(!slip_status_is_error(s));
            break;
        }
        if (k % 1000 == 999) {
            CHECK(asym(kf_P(f), nx) <= TOL_SYM);
            CHECK(chol_pd(kf_P(f), nx));
        }
    }
    CHECK(asym(kf_P(f), nx) <= TOL_SYM);
    CHECK(chol_pd(kf_P(f), nx));
}

/* -- SMO --------------------------------------------------------------------------------------- */

static slip_smo_t smo, smo_copy;

/* SLIP_LOCAL_ORIGIN: a run shifted by 4096 m (4.9e-4 m float resolution there) gives the slips of the
 * unshifted run, bit for bit in the float build (both run the same arithmetic relative to their origins);
 * the estimate is reported in model coordinates. */
static void test_local_origin(const slip_model_t *m, int ukf)
{
    static kf_t a, b, pred;
    static const uint8_t none[SLIP_NZ_MAX] = {0};
    uint8_t states_only[SLIP_NZ_MAX];
    const double offset = 4096.0;
    slip_real_t x0[SLIP_NX_MAX], u[SLIP_NU_MAX], u_pred[SLIP_NU_MAX], z[SLIP_NZ_MAX], zb[SLIP_NZ_MAX];
    slip_kalman_out_t oa, ob;
    int32_t i, k, nx = m->nx, shifted = 0;
    double worst_slip = 0.0, worst_pos = 0.0, moved = 0.0;
    sprintf(context, "%s %s local origin", m->name, ukf ? "ukf" : "ekf");
    if (slip_model_function(m, ukf ? "ukf_step" : "ekf_step") == NULL || !m->has_default_tuning) {
        return;
    }
    a.ukf = b.ukf = ukf;
    for (i = 0; i < nx; ++i) {
        x0[i] = (slip_real_t)0;
    }
    CHECK_STATUS(kf_init(&a, m, NULL), SLIP_OK);
    CHECK_STATUS(kf_init(&b, m, NULL), SLIP_OK);
    for (i = 0; i < nx; ++i) {
        if (m->translation_measurement[i] >= 0) {
            x0[i] = (slip_real_t)offset;
            ++shifted;
        }
    }
    CHECK(shifted > 0);
    state_measurements(m, states_only);
    CHECK_STATUS(kf_reset(&b, x0, NULL), SLIP_OK);
    for (k = 0; k < 300; ++k) {
        /* a measurement consistent with the model: the prediction of a copy of a with nothing measured */
        pred = a;
        make_sample(m, kf_x(&a), 8.0, u, z);
        CHECK(kf_step(&pred, u, z, none, (slip_real_t)0.02, &oa) >= SLIP_OK);
        memcpy(u_pred, u, sizeof u);
        make_sample(m, kf_x(&pred), 8.0, u, z);
        memcpy(u, u_pred, sizeof u); /* the input of the prediction */
        offset_sample(m, offset, z, zb);
        CHECK(kf_step(&a, u, z, states_only, (slip_real_t)0.02, &oa) >= SLIP_OK); /* OK or a warning */
        CHECK(kf_step(&b, u, zb, states_only, (slip_real_t)0.02, &ob) >= SLIP_OK);
    }
    for (i = 0; i < nx; ++i) {
        if (m->translation_measurement[i] >= 0) {
            double d = fabs((double)kf_x(&b)[i] - offset - (double)kf_x(&a)[i]);
            worst_pos = d > worst_pos ? d : worst_pos;
            CHECK(fabs((double)ob.x[i] - (double)kf_x(&b)[i]) == 0.0);
            moved = moved > fabs((double)kf_x(&a)[i]) ? moved : fabs((double)kf_x(&a)[i]);
        }
    }
    for (i = 0; i < m->n_slip; ++i) {
        double d = fabs((double)kf_x(&b)[m->slip_index[i]] - (double)kf_x(&a)[m->slip_index[i]]);
        worst_slip = d > worst_slip ? d : worst_slip;
    }
    CHECK(moved > 3.0);
    CHECK(worst_slip <= (SLIP_LOCAL_ORIGIN ? 0.0 : 1e-9));
    CHECK(worst_pos <= (SLIP_REAL_IS_FLOAT ? 1e-3 : 1e-9)); /* reported at 4096 m: float's resolution there */
}

static void test_smo(const slip_model_t *m)
{
    const slip_function_t *fs = slip_model_function(m, "smo_step");
    slip_smo_config_t cfg;
    slip_smo_out_t out;
    slip_real_t gains[SLIP_SMO_IN_NUMEL_MAX], u[SLIP_NU_MAX], z[SLIP_NZ_MAX], zbad[SLIP_NZ_MAX], x0[SLIP_NX_MAX];
    slip_real_t xbad[SLIP_NX_MAX];
    slip_real_t us[5 * SLIP_NU_MAX], zs[5 * SLIP_NZ_MAX], xs[5 * SLIP_NX_MAX];
    slip_status_t st[5];
    uint8_t mask[SLIP_NZ_MAX];
    int32_t ng, i, j, nx = m->nx;
    long k;
    slip_status_t s;
    const slip_real_t dt = (slip_real_t)0.02;

    sprintf(context, "%s smo init", m->name);
    memset(&smo, 0, sizeof smo);
    cfg.gains = gains;
    cfg.cutoff_hz = 0.5;
    cfg.filter_method = SLIP_LPF_ZOH;
    cfg.x0 = NULL;
    cfg.dt = 0;
    cfg.params = NULL;
    cfg.r = NULL;
    cfg.p0 = NULL;
    memset(&cfg.health, 0, sizeof cfg.health);
    if (fs == NULL) {
        gains[0] = 1;
        CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_MODEL);
        return;
    }
    ng = fs->numel_in[5];
    for (i = 0; i < ng; ++i) {
        gains[i] = (slip_real_t)50.0; /* large: no violation */
    }
    make_sample(m, x0, 1.0, u, z);
    CHECK_STATUS(slip_smo_step(&smo, u, z, NULL, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK(slip_smo_state(&smo) == NULL);
    CHECK_STATUS(slip_smo_init(NULL, m, &cfg), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_smo_init(&smo, NULL, &cfg), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_smo_init(&smo, m, NULL), SLIP_ERR_ARGUMENT);
    cfg.gains = NULL;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.gains = gains;
    gains[0] = -1;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_ARGUMENT);
    gains[0] = (slip_real_t)NAN;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_NONFINITE);
    gains[0] = 50;
    cfg.cutoff_hz = 0;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.cutoff_hz = NAN;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_NONFINITE);
    cfg.cutoff_hz = 0.5;
    cfg.filter_method = (slip_lpf_method_t)5;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.filter_method = SLIP_LPF_TUSTIN;
    cfg.dt = -dt;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.dt = (slip_real_t)NAN;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_ERR_NONFINITE);
    cfg.dt = 0;
    CHECK(slip_smo_state(&smo) == NULL);
    for (i = 0; i < m->nz; ++i) {
        z[i] = (slip_real_t)(0.1 * (i + 1));
    }
    slip_initial_state(m, z, NULL, x0);
    cfg.x0 = x0;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_OK);
    cfg.filter_method = SLIP_LPF_ZOH;
    CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_OK);
    CHECK_STATUS(slip_smo_reset(&smo, x0, z, NULL), SLIP_OK);
    CHECK(memcmp(slip_smo_state(&smo), x0, (size_t)nx * sizeof *x0) == 0);

    sprintf(context, "%s smo steps", m->name);
    for (k = 0; k < 200; ++k) {
        make_sample(m, slip_smo_state(&smo), 1.0, u, z);
        s = slip_smo_step(&smo, u, z, NULL, dt, &out);
        CHECK(!slip_status_is_error(s));
        CHECK(s == slip_status_from_warnings(out.warnings));
        CHECK((out.warnings & SLIP_WARN_GAIN_VIOLATION) == 0);
    }
    CHECK(out.n_conditions == fs->numel_out[2]);

    sprintf(context, "%s smo rejections", m->name);
    make_sample(m, slip_smo_state(&smo), 1.0, u, z);
    smo_copy = smo;
    CHECK_STATUS(slip_smo_step(&smo, NULL, z, NULL, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_smo_step(&smo, u, z, NULL, 0, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_smo_step(&smo, u, z, NULL, (slip_real_t)NAN, &out), SLIP_ERR_NONFINITE);
    for (i = 0; i < m->nz; ++i) {
        memcpy(zbad, z, sizeof zbad);
        zbad[i] = (slip_real_t)INFINITY;
        CHECK_STATUS(slip_smo_step(&smo, u, zbad, NULL, dt, &out), SLIP_ERR_NONFINITE);
    }
    u[0] = (slip_real_t)NAN;
    CHECK_STATUS(slip_smo_step(&smo, u, z, NULL, dt, &out), SLIP_ERR_NONFINITE);
    u[0] = 1;
    mask[0] = 3;
    for (j = 1; j < m->nz; ++j) {
        mask[j] = 1;
    }
    CHECK_STATUS(slip_smo_step(&smo, u, z, mask, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_smo_reset(&smo, x0, z, mask), SLIP_ERR_ARGUMENT);
    memcpy(xbad, slip_smo_state(&smo), (size_t)nx * sizeof *xbad);
    xbad[nx - 1] = (slip_real_t)NAN;
    CHECK_STATUS(slip_smo_reset(&smo, xbad, NULL, NULL), SLIP_ERR_NONFINITE);
    /* rejected inputs leave everything but the scratch as it was, both state buffers included */
    CHECK(memcmp(&smo, &smo_copy, offsetof(slip_smo_t, work)) == 0);
    /* an observer state that overflows: non-finite result, rejected */
    for (i = 0; i < smo.n_xo; ++i) {
        smo.xo[smo.cur][i] = (slip_real_t)(SLIP_REAL_IS_FLOAT ? 3e38 : 1.7e308);
    }
    smo_copy = smo;
    s = slip_smo_step(&smo, u, z, NULL, (slip_real_t)1e-30, &out);
    CHECK(s == SLIP_ERR_NONFINITE_RESULT);
    CHECK(smo.cur == smo_copy.cur);
    CHECK(memcmp(slip_smo_state(&smo), smo_copy.xo[smo_copy.cur], sizeof smo.xo[0]) == 0);
    CHECK(smo.lpf_dt == smo_copy.lpf_dt);
    CHECK(memcmp(smo.lpf, smo_copy.lpf, sizeof smo.lpf) == 0);
    /* and with out NULL (outputs into the scratch) */
    s = slip_smo_step(&smo, u, z, NULL, (slip_real_t)1e-30, NULL);
    CHECK(s == SLIP_ERR_NONFINITE_RESULT);
    CHECK(memcmp(slip_smo_state(&smo), smo_copy.xo[smo_copy.cur], sizeof smo.xo[0]) == 0);
    CHECK_STATUS(slip_smo_reset(&smo, x0, NULL, NULL), SLIP_OK);

    /* all masked */
    sprintf(context, "%s smo masks", m->name);
    for (j = 0; j < m->nz; ++j) {
        mask[j] = 0;
        z[j] = (slip_real_t)NAN;
    }
    s = slip_smo_step(&smo, u, z, mask, dt, &out);
    CHECK(!slip_status_is_error(s));
    CHECK((out.warnings & SLIP_WARN_NO_MEASUREMENT) != 0);
    CHECK((out.warnings & SLIP_WARN_SLIP_UNOBSERVED) == 0); /* nothing measured: not "by design" */

    /* stopped wheel: slips held */
    sprintf(context, "%s smo stopped", m->name);
    for (k = 0; k < 200; ++k) {
        make_sample(m, slip_smo_state(&smo), 1.0, u, z);
        slip_smo_step(&smo, u, z, NULL, dt, &out);
    }
    smo_copy = smo;
    for (k = 0; k < 10; ++k) {
        make_sample(m, slip_smo_state(&smo), 0.0, u, z);
        s = slip_smo_step(&smo, u, z, NULL, dt, &out);
        CHECK(s == SLIP_WARN_SLIP_HELD);
    }
    for (j = 0; j < m->n_slip; ++j) {
        CHECK(out.observable[m->slip_index[j]] == 0);
        CHECK(slip_smo_state(&smo)[m->slip_index[j]] == slip_smo_state(&smo_copy)[m->slip_index[j]]);
    }

    /* a copy of the struct steps as the original would (the pointers the step binds once into the struct:
     * the copy's into itself), and leaves the original as it was: the copy first, then the original */
    sprintf(context, "%s smo copied", m->name);
    smo_copy = smo;
    for (k = 0; k < 5; ++k) {
        make_sample(m, slip_smo_state(&smo_copy), 1.0, u, z);
        memcpy(&zs[k * SLIP_NZ_MAX], z, sizeof z);
        memcpy(&us[k * SLIP_NU_MAX], u, sizeof u);
        st[k] = slip_smo_step(&smo_copy, u, z, NULL, dt, &out);
        memcpy(&xs[k * SLIP_NX_MAX], out.x, (size_t)nx * sizeof *out.x);
    }
    for (k = 0; k < 5; ++k) {
        CHECK(slip_smo_step(&smo, &us[k * SLIP_NU_MAX], &zs[k * SLIP_NZ_MAX], NULL, dt, &out) == st[k]);
        CHECK(memcmp(&xs[k * SLIP_NX_MAX], out.x, (size_t)nx * sizeof *out.x) == 0);
    }
    CHECK(memcmp(slip_smo_state(&smo), slip_smo_state(&smo_copy), (size_t)smo.n_xo * sizeof smo.xo[0][0]) == 0);

    /* gains 0: every corrected channel violates its Lyapunov condition; with the health tests on, the
     * moving measurements the gains cannot explain are gated and the NIS diverges (the more severe bit) */
    sprintf(context, "%s smo gain violation", m->name);
    for (i = 0; i < ng; ++i) {
        gains[i] = 0;
    }
    for (j = 0; j < 2; ++j) {
        cfg.health.gate_probability = j == 0 ? 1.0 : 0.0; /* 1: no gate, no divergence test; 0: the defaults */
        cfg.health.divergence_probability = cfg.health.gate_probability;
        CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_OK);
        for (k = 0; k < 50; ++k) {
            make_sample(m, slip_smo_state(&smo), 1.0, u, z);
            for (i = 0; i < m->nz; ++i) {
                z[i] = (slip_real_t)((double)z[i] + 0.05 * (double)k); /* moving measurements */
            }
            s = slip_smo_step(&smo, u, z, NULL, dt, &out);
        }
        CHECK(s == (j == 0 ? SLIP_WARN_GAIN_VIOLATION : SLIP_WARN_DIVERGED));
        CHECK((out.warnings & SLIP_WARN_GAIN_VIOLATION) != 0);
        CHECK(j == 0 ? slip_smo_health(&smo)->gated_steps == 0 : slip_smo_health(&smo)->gated_steps > 0);
    }

    /* dt changes: new filter coefficients are designed and cached */
    sprintf(context, "%s smo dt", m->name);
    make_sample(m, slip_smo_state(&smo), 1.0, u, z);
    CHECK(!slip_status_is_error(slip_smo_step(&smo, u, z, NULL, (slip_real_t)0.05, &out)));
    CHECK(smo.lpf_dt == (slip_real_t)0.05);

    /* nominal dt: designed in init; out NULL gives the same state as out given */
    sprintf(context, "%s smo nominal dt", m->name);
    {
        slip_real_t c[SLIP_LPF_NC_MAX];
        cfg.dt = dt;
        CHECK_STATUS(slip_smo_init(&smo, m, &cfg), SLIP_OK);
        CHECK(smo.lpf_dt == dt);
        CHECK_STATUS(slip_lowpass_design(cfg.cutoff_hz, dt, (int)smo.order, cfg.filter_method, c), SLIP_OK);
        CHECK(memcmp(smo.lpf, c, (size_t)smo.n_lpf * sizeof c[0]) == 0);
        smo_copy = smo;
        for (k = 0; k < 20; ++k) {
            make_sample(m, slip_smo_state(&smo), 1.0, u, z);
            s = slip_smo_step(&smo, u, z, NULL, dt, &out);
            CHECK(!slip_status_is_error(s));
            CHECK(s == slip_status_from_warnings(out.warnings));
            CHECK(memcmp(out.x, slip_smo_state(&smo), (size_t)nx * sizeof out.x[0]) == 0);
            CHECK(slip_smo_step(&smo_copy, u, z, NULL, dt, NULL) == s);
            CHECK(memcmp(slip_smo_state(&smo), slip_smo_state(&smo_copy), (size_t)smo.n_xo * sizeof out.x[0]) == 0);
        }
        CHECK(smo.lpf_dt == dt);
        CHECK(memcmp(smo.lpf, c, (size_t)smo.n_lpf * sizeof c[0]) == 0);
        cfg.dt = 0;
    }
}

/* -- MHE ------------------------------------------------------------------------------------------ */

static slip_mhe_t mhe, mhe_copy;

/* The newest window sample's arrival covariance factor (Lbuf is a ring from lhead). */
static slip_real_t *mhe_newest_factor(slip_mhe_t *e)
{
    return e->Lbuf + ((e->lhead + e->count - 1) % (e->N + 1)) * e->model->nx * e->model->nx;
}

/* Everything but the scratch equals the saved copy's (window, arrival history, estimate, count). */
/* The MHE's state: every member before its work area, except the health counters (a rejected step
 * counts itself in rejected_steps, as the Kalman filters' do; the estimator state stays). */
static int mhe_same_state(const slip_mhe_t *a, const slip_mhe_t *b)
{
    static slip_mhe_t t;
    memcpy(&t, b, sizeof t);
    t.health.counters = a->health.counters;
    return memcmp(a, &t, offsetof(slip_mhe_t, work)) == 0;
}

/* SLIP_LOCAL_ORIGIN in the MHE: a run shifted by 4096 m (float resolution 4.9e-4 m there) gives the
 * slips, iteration counts and convergence decisions of the unshifted run, bit for bit in the float build
 * (the window is kept relative to the local origin: both solve the same windows); the estimates are
 * reported in model coordinates (out.x, out.x_ekf, slip_mhe_state). Without the local origin the float
 * windows at 4096 m lose the positions' resolution and the slips differ. */
static void test_mhe_local_origin(const slip_model_t *m)
{
    static slip_mhe_t a, b;
    static slip_ekf_t gen, pred;
    static const uint8_t none[SLIP_NZ_MAX] = {0};
    uint8_t states_only[SLIP_NZ_MAX];
    slip_ekf_out_t og;
    slip_real_t u_pred[SLIP_NU_MAX];
    const double offset = 4096.0;
    slip_mhe_config_t cfg;
    slip_mhe_out_t oa, ob;
    slip_real_t x0[SLIP_NX_MAX], u[SLIP_NU_MAX], z[SLIP_NZ_MAX], zb[SLIP_NZ_MAX];
    int32_t i, k, nx = m->nx, shifted = 0, n_conv = 0, same_path = 1;
    double worst_slip = 0.0, worst_pos = 0.0, moved = 0.0;
    const slip_real_t dt = (slip_real_t)0.02;
    sprintf(context, "%s mhe local origin", m->name);
    if (slip_mhe_horizon(m) == 0 || !m->has_default_tuning) {
        return;
    }
    memset(&cfg, 0, sizeof cfg);
#if SLIP_REAL_IS_FLOAT
    cfg.tol = 1e-5; /* the firmware's: the default tol is below float resolution */
#endif
    for (i = 0; i < nx; ++i) {
        x0[i] = (slip_real_t)0;
    }
    CHECK_STATUS(slip_mhe_init(&a, m, &cfg), SLIP_OK);
    for (i = 0; i < nx; ++i) {
        if (m->translation_measurement[i] >= 0) {
            x0[i] = (slip_real_t)offset;
            ++shifted;
        }
    }
    CHECK(shifted > 0);
    cfg.x0 = x0;
    CHECK_STATUS(slip_mhe_init(&b, m, &cfg), SLIP_OK);
    for (i = 0; i < nx; ++i) {
        CHECK(slip_mhe_state(&b)[i] == x0[i]);
    }
    CHECK_STATUS(slip_ekf_init(&gen, m, NULL), SLIP_OK);
    state_measurements(m, states_only);
    for (k = 0; k < 300; ++k) {
        /* data consistent with the model: the prediction of an EKF (gen) with nothing measured */
        pred = gen;
        make_sample(m, slip_ekf_state(&gen), 8.0, u, z);
        CHECK(slip_ekf_step(&pred, u, z, none, dt, &og) >= SLIP_OK);
        memcpy(u_pred, u, sizeof u);
        make_sample(m, slip_ekf_state(&pred), 8.0, u, z);
        memcpy(u, u_pred, sizeof u);
        offset_sample(m, offset, z, zb);
        CHECK(slip_ekf_step(&gen, u, z, states_only, dt, &og) >= SLIP_OK);
        CHECK(!slip_status_is_error(slip_mhe_step(&a, u, z, states_only, dt, &oa)));
        CHECK(!slip_status_is_error(slip_mhe_step(&b, u, zb, states_only, dt, &ob)));
        n_conv += oa.converged;
        if (oa.iterations != ob.iterations || oa.converged != ob.converged) {
            same_path = 0;
        }
        for (i = 0; i < m->n_slip; ++i) {
            int32_t j = m->slip_index[i];
            double d = fabs((double)ob.x[j] - (double)oa.x[j]);
            worst_slip = d > worst_slip ? d : worst_slip;
        }
    }
    for (i = 0; i < nx; ++i) {
        if (m->translation_measurement[i] >= 0) {
            double d = fabs((double)ob.x[i] - offset - (double)oa.x[i]);
            worst_pos = d > worst_pos ? d : worst_pos;
            CHECK(fabs((double)ob.x_ekf[i] - offset - (double)oa.x_ekf[i]) <= (SLIP_REAL_IS_FLOAT ? 1e-3 : 1e-9));
            moved = moved > fabs((double)oa.x[i]) ? moved : fabs((double)oa.x[i]);
        }
        CHECK(slip_mhe_state(&b)[i] == ob.x[i]);
    }
    CHECK(moved > 3.0); /* the origin moved during the run */
    CHECK(n_conv > 150);
#if SLIP_LOCAL_ORIGIN
    CHECK(same_path);
    CHECK(worst_slip == 0.0);
#else
    (void)same_path;
    CHECK(worst_slip <= 1e-6);
#endif
    CHECK(worst_pos <= (SLIP_REAL_IS_FLOAT ? 1e-3 : 1e-9)); /* reported at 4096 m: float's resolution there */
}

static void test_mhe(const slip_model_t *m)
{
    slip_mhe_config_t cfg;
    slip_mhe_out_t out;
    slip_real_t u[SLIP_NU_MAX], z[SLIP_NZ_MAX], x0[SLIP_NX_MAX], p0[SLIP_NX_MAX * SLIP_NX_MAX];
    slip_real_t lb[SLIP_NX_MAX], ub[SLIP_NX_MAX], q[SLIP_NX_MAX];
    uint8_t mask[SLIP_NZ_MAX];
    int32_t nx = m->nx, nz = m->nz, i, N;
    slip_status_t s;
    long k;
    int n_conv = 0, n_fallback = 0, n_held = 0;
    const slip_real_t dt = (slip_real_t)0.02;

    memset(&mhe, 0, sizeof mhe);
    memset(&cfg, 0, sizeof cfg);
    sprintf(context, "%s mhe init", m->name);
    N = slip_mhe_horizon(m);
    if (slip_model_function(m, "mhe_stage") == NULL) {
        CHECK(N == 0);
        CHECK_STATUS(slip_mhe_init(&mhe, m, NULL), SLIP_ERR_MODEL);
        CHECK(slip_mhe_state(&mhe) == NULL);
        return;
    }
    CHECK(N >= 1 && N + 1 <= SLIP_MHE_NODES_MAX);
    CHECK(slip_mhe_horizon(NULL) == 0);
    /* not initialised / NULL */
    make_sample(m, mhe.x, 1.0, u, z);
    CHECK_STATUS(slip_mhe_step(&mhe, u, z, NULL, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_mhe_step(NULL, u, z, NULL, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_mhe_reset(&mhe, mhe.x, NULL), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_mhe_init(NULL, m, NULL), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_mhe_init(&mhe, NULL, NULL), SLIP_ERR_ARGUMENT);
    if (!m->has_default_tuning) {
        CHECK_STATUS(slip_mhe_init(&mhe, m, NULL), SLIP_ERR_ARGUMENT); /* no tuning given, none in the model */
        return;
    }
    /* bad configurations */
    memcpy(p0, m->p0, (size_t)(nx * nx) * sizeof *p0);
    memcpy(q, m->q, (size_t)nx * sizeof *q);
    cfg.p0 = p0;
    cfg.q = q;
    cfg.tol = -1.0;
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.tol = NAN;
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.tol = 0.0;
    cfg.max_iter = -2;
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.max_iter = 0;
    cfg.n_ls = -1;
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.n_ls = 0;
    cfg.q_floor = -1e-10;
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_ARGUMENT);
    cfg.q_floor = 0.0;
    q[0] = (slip_real_t)NAN;
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_NONFINITE);
    q[0] = m->q[0];
    p0[0] = 0; /* the arrival weight must be positive definite: a variance out of range */
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_RANGE);
    p0[0] = m->p0[0];
    p0[nx - 1 + (nx - 2) * nx] = p0[nx - 2 + (nx - 1) * nx] = (slip_real_t)1.01 * p0[nx * nx - 1]; /* indefinite */
    p0[nx - 2 + (nx - 2) * nx] = p0[nx * nx - 1];
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_NOT_POSITIVE_DEFINITE);
    memcpy(p0, m->p0, (size_t)(nx * nx) * sizeof *p0);
    p0[1] = (slip_real_t)1e-3; /* not symmetric */
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_ARGUMENT);
    p0[1] = m->p0[1];
    for (i = 0; i < nx; ++i) {
        lb[i] = (slip_real_t)1;
        ub[i] = (slip_real_t)0;
    }
    cfg.lb = lb;
    cfg.ub = ub;
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_ERR_ARGUMENT); /* lb > ub */
    cfg.lb = cfg.ub = NULL;
    CHECK(slip_mhe_state(&mhe) == NULL); /* every rejected init left it uninitialised */

    /* good: defaults, then from a first measurement */
    CHECK_STATUS(slip_mhe_init(&mhe, m, NULL), SLIP_OK);
    CHECK(mhe.N == N && mhe.count == 1);
    for (i = 0; i < nz; ++i) {
        z[i] = (slip_real_t)(0.1 * (i + 1));
    }
    slip_initial_state(m, z, NULL, x0);
    cfg.x0 = x0;
#if SLIP_REAL_IS_FLOAT
    cfg.tol = 1e-4; /* the default tol is below float resolution: mostly fallbacks */
#endif
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_OK);
    CHECK(memcmp(slip_mhe_state(&mhe), x0, (size_t)nx * sizeof *x0) == 0);

    /* steps through the filling window and beyond */
    sprintf(context, "%s mhe steps", m->name);
    for (k = 0; k < 2 * N + 5; ++k) {
        make_sample(m, slip_mhe_state(&mhe), 1.0, u, z);
        s = slip_mhe_step(&mhe, u, z, NULL, dt, &out);
        CHECK(!slip_status_is_error(s));
        CHECK(s == slip_status_from_warnings(out.warnings));
        CHECK(out.iterations >= 1 && out.iterations <= 10);
        CHECK(out.converged == 0 || out.converged == 1);
        CHECK(slip_all_finite_test(out.x, nx));
        CHECK(mhe.count == (k + 2 < N + 1 ? k + 2 : N + 1));
        if (out.converged) {
            ++n_conv;
            CHECK((out.warnings & SLIP_WARN_NOT_CONVERGED) == 0);
        } else {
            CHECK((out.warnings & SLIP_WARN_NOT_CONVERGED) != 0);
            CHECK(memcmp(out.x, out.x_ekf, (size_t)nx * sizeof out.x[0]) == 0);
        }
        for (i = 0; i < m->n_slip; ++i) {
            int32_t j = m->slip_index[i];
            CHECK(out.x[j] >= (slip_real_t)m->state_lower[j] - (slip_real_t)1e-12 || !out.converged);
            CHECK(out.x[j] <= (slip_real_t)m->state_upper[j] + (slip_real_t)1e-12 || !out.converged);
        }
    }
    CHECK(n_conv > N); /* the default budget converges on this smooth data */

    /* rejected inputs keep the whole state (window, arrival history, estimate) bit for bit */
    sprintf(context, "%s mhe rejected", m->name);
    memcpy(&mhe_copy, &mhe, sizeof mhe);
    make_sample(m, slip_mhe_state(&mhe), 1.0, u, z);
    u[0] = (slip_real_t)NAN;
    CHECK_STATUS(slip_mhe_step(&mhe, u, z, NULL, dt, &out), SLIP_ERR_NONFINITE);
    CHECK(mhe_same_state(&mhe, &mhe_copy));
    make_sample(m, slip_mhe_state(&mhe), 1.0, u, z);
    z[0] = (slip_real_t)NAN;
    CHECK_STATUS(slip_mhe_step(&mhe, u, z, NULL, dt, &out), SLIP_ERR_NONFINITE);
    CHECK(mhe_same_state(&mhe, &mhe_copy));
    CHECK_STATUS(slip_mhe_step(&mhe, u, z, NULL, (slip_real_t)0, &out), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_mhe_step(&mhe, u, z, NULL, (slip_real_t)NAN, &out), SLIP_ERR_NONFINITE);
    CHECK_STATUS(slip_mhe_step(&mhe, NULL, z, NULL, dt, &out), SLIP_ERR_ARGUMENT);
    for (i = 0; i < nz; ++i) {
        mask[i] = 2;
    }
    CHECK_STATUS(slip_mhe_step(&mhe, u, z, mask, dt, &out), SLIP_ERR_ARGUMENT);
    CHECK(mhe_same_state(&mhe, &mhe_copy));
    /* a NaN where the mask is 0 is not read */
    for (i = 0; i < nz; ++i) {
        mask[i] = 1;
    }
    mask[0] = 0;
    s = slip_mhe_step(&mhe, u, z, mask, dt, &out);
    CHECK(!slip_status_is_error(s));
    CHECK(!mhe_same_state(&mhe, &mhe_copy));
    /* inputs outside their ranges: rejected, state kept */
    memcpy(&mhe_copy, &mhe, sizeof mhe);
    make_sample(m, slip_mhe_state(&mhe), 1.0, u, z);
    for (i = 0; i < m->nu; ++i) {
        u[i] = (slip_real_t)1e30;
    }
    CHECK_STATUS(slip_mhe_step(&mhe, u, z, NULL, dt, &out), SLIP_ERR_RANGE);
    make_sample(m, slip_mhe_state(&mhe), 1.0, u, z);
    CHECK_STATUS(slip_mhe_step(&mhe, u, z, NULL, m->dt_max * 2, &out), SLIP_ERR_RANGE);
    CHECK(mhe_same_state(&mhe, &mhe_copy));
    /* the arrival EKF step is not finite (a NaN in its factor, not possible through the API): rejected */
    mhe_newest_factor(&mhe)[0] = (slip_real_t)NAN;
    memcpy(&mhe_copy, &mhe, sizeof mhe);
    CHECK(slip_status_is_error(slip_mhe_step(&mhe, u, z, NULL, dt, &out)));
    CHECK(mhe_same_state(&mhe, &mhe_copy));
    mhe_newest_factor(&mhe)[0] = mhe.l0[0];

    /* all measurements masked: prediction only, flagged */
    sprintf(context, "%s mhe masked", m->name);
    for (i = 0; i < nz; ++i) {
        mask[i] = 0;
    }
    make_sample(m, slip_mhe_state(&mhe), 1.0, u, z);
    s = slip_mhe_step(&mhe, u, z, mask, dt, &out);
    CHECK(!slip_status_is_error(s) && (out.warnings & SLIP_WARN_NO_MEASUREMENT) != 0);

    /* stopped wheels: unobservable slips are held */
    sprintf(context, "%s mhe held", m->name);
    for (k = 0; k < 5; ++k) {
        make_sample(m, slip_mhe_state(&mhe), 0.0, u, z);
        s = slip_mhe_step(&mhe, u, z, NULL, dt, &out);
        CHECK(!slip_status_is_error(s));
        if (out.warnings & SLIP_WARN_SLIP_HELD) {
            ++n_held;
        }
    }
    CHECK(n_held == 5);

    /* reset: empty window at x0 */
    sprintf(context, "%s mhe reset", m->name);
    x0[0] = (slip_real_t)NAN;
    CHECK_STATUS(slip_mhe_reset(&mhe, x0, NULL), SLIP_ERR_NONFINITE);
    x0[0] = 0;
    p0[0] = -1;
    CHECK_STATUS(slip_mhe_reset(&mhe, x0, p0), SLIP_ERR_RANGE);
    p0[0] = m->p0[0];
    for (i = 0; i < nx * nx; ++i) {
        p0[i] = (slip_real_t)(2.0 * (double)m->p0[i]);
    }
    CHECK_STATUS(slip_mhe_reset(&mhe, x0, p0), SLIP_OK);
    CHECK(mhe.count == 1 && memcmp(slip_mhe_state(&mhe), x0, (size_t)nx * sizeof *x0) == 0);
    CHECK(is_diagonal_factor(mhe.Lbuf, p0, nx));  /* this reset's arrival covariance */
    CHECK(is_diagonal_factor(mhe.l0, m->p0, nx)); /* the configured one is kept */
    CHECK_STATUS(slip_mhe_reset(&mhe, x0, NULL), SLIP_OK);
    CHECK(is_diagonal_factor(mhe.Lbuf, m->p0, nx));
    memcpy(p0, m->p0, (size_t)(nx * nx) * sizeof *p0);

    /* max_iter 1: the first iteration of a noisy window does not pass the test: EKF fallback */
    sprintf(context, "%s mhe fallback", m->name);
    cfg.max_iter = 1;
    CHECK_STATUS(slip_mhe_init(&mhe, m, &cfg), SLIP_OK);
    for (k = 0; k < N + 5; ++k) {
        make_sample(m, slip_mhe_state(&mhe), 1.0, u, z);
        s = slip_mhe_step(&mhe, u, z, NULL, dt, &out);
        CHECK(!slip_status_is_error(s));
        CHECK(out.iterations == 1);
        if (!out.converged) {
            ++n_fallback;
            CHECK(s == SLIP_WARN_NOT_CONVERGED);
            CHECK(memcmp(out.x, out.x_ekf, (size_t)nx * sizeof out.x[0]) == 0);
            CHECK(memcmp(slip_mhe_state(&mhe), out.x_ekf, (size_t)nx * sizeof out.x[0]) == 0);
        }
    }
    CHECK(n_fallback > 0);
}

/* slip_command_lag: argument and range errors, a rejected sample keeps the state, the steady start,
 * an encoder input passed through, and a step command's approach (the lag's numbers: tests/test_command.py) */
static void test_command_lag(void)
{
    slip_command_lag_t lag, before;
    const slip_real_t tau[2] = {(slip_real_t)0.1, 0}, bad_tau[2] = {(slip_real_t)-0.1, 0};
    slip_real_t u[2] = {2, 3}, out[2] = {0, 0}, w = 0;
    int k;
    CHECK_STATUS(slip_command_lag_init(NULL, 2, tau), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_command_lag_init(&lag, 0, tau), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_command_lag_init(&lag, SLIP_NU_MAX + 1, tau), SLIP_ERR_ARGUMENT);
    CHECK_STATUS(slip_command_lag_init(&lag, 2, bad_tau), SLIP_ERR_RANGE);
    CHECK_STATUS(slip_command_lag_init(&lag, 2, tau), SLIP_OK);
    CHECK_STATUS(slip_command_lag_step(&lag, u, 0, out), SLIP_OK);      /* first sample: steady, dt ignored */
    CHECK(out[0] == 2 && out[1] == 3);
    u[0] = 10;
    before = lag;
    CHECK_STATUS(slip_command_lag_step(&lag, u, 0, out), SLIP_ERR_RANGE);
    u[1] = (slip_real_t)NAN;
    CHECK_STATUS(slip_command_lag_step(&lag, u, (slip_real_t)0.01, out), SLIP_ERR_NONFINITE);
    CHECK(memcmp(&lag, &before, sizeof lag) == 0);
    u[1] = 3;
    for (k = 0; k < 100; ++k) {   /* 1 s of 10 ms samples: the command 10 in force from the second one on */
        CHECK_STATUS(slip_command_lag_step(&lag, u, (slip_real_t)0.01, out), SLIP_OK);
        CHECK(out[1] == 3);                                              /* lag 0: an encoder */
        CHECK(out[0] >= w && out[0] <= 10);                              /* rising monotonically to the command */
        w = out[0];
    }
    CHECK(fabs((double)w - 10) < 8 * exp(-9.0));   /* 8 * exp(-t/tau) at the end of the last interval or earlier */
    {   /* encoders only: dt is not the lag's to check (the estimator's range applies) */
        const slip_real_t none[2] = {0, 0};
        CHECK_STATUS(slip_command_lag_init(&lag, 2, none), SLIP_OK);
        CHECK_STATUS(slip_command_lag_step(&lag, u, 0, out), SLIP_OK);
        CHECK_STATUS(slip_command_lag_step(&lag, u, (slip_real_t)1e30, out), SLIP_OK);
        CHECK(out[0] == u[0] && out[1] == u[1]);
    }
}

int main(void)
{
    int i;
    test_status();
    test_command_lag();
    test_models();
    test_lowpass();
    for (i = 0; i < slip_model_count(); ++i) {
        const slip_model_t *m = slip_model_at(i);
        test_kalman(m, 0);
        test_kalman(m, 1);
        test_health_probabilities(m);
        test_local_origin(m, 0);
        test_local_origin(m, 1);
        test_smo(m);
        test_mhe(m);
        test_mhe_local_origin(m);
    }
    printf("test_runtime (%s%s): %d checks, %d failures\n", SLIP_REAL_IS_FLOAT ? "float" : "double",
           SLIP_HEALTH_ANY_PROBABILITY ? "" : ", default health probabilities only", checks, failures);
    return failures == 0 ? 0 : 1;
}
