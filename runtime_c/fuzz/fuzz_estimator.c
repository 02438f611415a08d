/*
 * libFuzzer harness of one estimator's C API (compiled once per estimator: -DFUZZ_EKF, -DFUZZ_UKF,
 * -DFUZZ_SMO or -DFUZZ_MHE), built with clang -fsanitize=fuzzer,address,undefined (CMakeLists.txt
 * beside this file; scripts/fuzz.py builds and runs it).
 *
 * The input drives: the model, a configuration (each part the model's default or fuzzed), init, then
 * a sequence of operations: a step (u, z, mask, dt) or a reset (x0, P0 / z0). Every number is decoded
 * from the bytes as a realistic value (a 16-bit mantissa times 2^-12 .. 2^11), a special one (NaN,
 * +-inf, +-DBL_MAX, FLT_MAX, 1e300, denormals, +-0 ...) or raw 8 bytes (take_real).
 *
 * The contract checked (slipest.h; a violation aborts, and libFuzzer keeps the input):
 * - a rejected call (negative status) leaves the estimator bit for bit as it was: every member before
 *   the scratch space `work`, but the buffer of a double-buffered state that is not current (state_of);
 * - a rejected step leaves `out` untouched (the SMO: but after SLIP_ERR_NONFINITE_RESULT or
 *   SLIP_ERR_EVAL, which may write it partly, as documented);
 * - an accepted step's state and out.x are finite (Kalman: and out.p_diag; with -DFUZZ_CHECK_NIS,
 *   out.nis too);
 * - no crash, no memory error, no undefined behaviour (the sanitizers).
 */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "slipest/slipest.h"

#if defined(FUZZ_EKF)
#define EST_NAME "ekf"
typedef slip_ekf_t est_t;
typedef slip_ekf_out_t out_t;
#define EST_CONFIG slip_ekf_config_t
#define EST_INIT slip_ekf_init
#define EST_STEP slip_ekf_step
#define EST_STATE slip_ekf_state
#define KALMAN 1
#define EST_WORK k.work
#elif defined(FUZZ_UKF)
#define EST_NAME "ukf"
typedef slip_ukf_t est_t;
typedef slip_ukf_out_t out_t;
#define EST_CONFIG slip_ukf_config_t
#define EST_INIT slip_ukf_init
#define EST_STEP slip_ukf_step
#define EST_STATE slip_ukf_state
#define KALMAN 1
#define EST_WORK k.work
#elif defined(FUZZ_SMO)
#define EST_NAME "smo"
typedef slip_smo_t est_t;
typedef slip_smo_out_t out_t;
#define EST_STEP slip_smo_step
#define EST_STATE slip_smo_state
#define KALMAN 0
#define EST_WORK work
#elif defined(FUZZ_MHE)
#define EST_NAME "mhe"
typedef slip_mhe_t est_t;
typedef slip_mhe_out_t out_t;
#define EST_STEP slip_mhe_step
#define EST_STATE slip_mhe_state
#define KALMAN 0
#define EST_WORK work
#else
#error "define one of FUZZ_EKF, FUZZ_UKF, FUZZ_SMO, FUZZ_MHE"
#endif

/* The operations of one input (more only slow each execution down). */
#define MAX_OPS 48

typedef struct {
    const uint8_t *p;
    size_t n;
} reader_t;

static uint8_t take_byte(reader_t *r)
{
    if (r->n == 0) {
        return 0;
    }
    --r->n;
    return *r->p++;
}

static const double special[16] = {
    NAN, INFINITY, -INFINITY, DBL_MAX, -DBL_MAX, (double)FLT_MAX, 1e300, -1e300,
    1e30, 1e-300, 4.9e-324, 0.0, -0.0, 1e7, -1e7, 1e15,
};

/* tag < 16: a special value; < 32: 8 raw bytes; else a 16-bit mantissa times 2^((tag - 32) % 24 - 12). */
static slip_real_t take_real(reader_t *r)
{
    uint8_t tag = take_byte(r);
    if (tag < 16) {
        return (slip_real_t)special[tag];
    }
    if (tag < 32) {
        double d = 0.0;
        uint8_t b[8];
        int i;
        for (i = 0; i < 8; ++i) {
            b[i] = take_byte(r);
        }
        memcpy(&d, b, sizeof d);
        return (slip_real_t)d;
    }
    {
        int16_t m = (int16_t)(uint16_t)((uint16_t)take_byte(r) | ((uint16_t)take_byte(r) << 8));
        return (slip_real_t)ldexp((double)m / 32768.0, (tag - 32) % 24 - 12);
    }
}

static void take_reals(reader_t *r, slip_real_t *v, int32_t n)
{
    int32_t i;
    for (i = 0; i < n; ++i) {
        v[i] = take_real(r);
    }
}

static void violation(const char *what, const char *op, int k, slip_status_t s)
{
    fprintf(stderr, "fuzz_%s: contract violated: %s (operation %d: %s, status %s)\n", EST_NAME, what, k, op,
            slip_status_name(s));
    abort();
}

static int all_finite(const slip_real_t *v, int32_t n)
{
    int32_t i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

/* a diagonal covariance from nx fuzzed values, one fuzzed off-diagonal pair */
#if !defined(FUZZ_SMO)
static void take_covariance(reader_t *r, int32_t nx, slip_real_t *P)
{
    int32_t i, j;
    slip_real_t off;
    memset(P, 0, sizeof(slip_real_t) * (size_t)(nx * nx));
    for (i = 0; i < nx; ++i) {
        P[i * nx + i] = take_real(r);
    }
    i = take_byte(r) % nx;
    j = take_byte(r) % nx;
    off = take_real(r);
    if (i != j) {
        P[j * nx + i] = off;
        P[i * nx + j] = off;
    }
}
#endif

static est_t est;          /* static: the MHE's is large */
static est_t before, after;
static out_t out, sentinel;

/* The estimator's state for the comparison: a copy with the scratch of its double buffers cleared
 * (the Kalman filters and the SMO write a step into the buffer that is not current, and only an
 * accepted step makes it current), so only the scratch space is left out. */
static void state_of(const est_t *e, est_t *copy, size_t state_bytes)
{
    memcpy(copy, e, state_bytes);
    /* a rejected step counts itself (health counters' rejected_steps): the one member it may change */
#if KALMAN
    copy->k.health.counters.rejected_steps = 0;
#else
    copy->health.counters.rejected_steps = 0;
#endif
#if KALMAN
    if (copy->k.cur <= 1u) {
        memset(copy->k.x[copy->k.cur ^ 1u], 0, sizeof copy->k.x[0]);
        memset(copy->k.P[copy->k.cur ^ 1u], 0, sizeof copy->k.P[0]);
    }
#elif defined(FUZZ_SMO)
    if (copy->cur == 0 || copy->cur == 1) {
        memset(copy->xo[1 - copy->cur], 0, sizeof copy->xo[0]);
    }
#endif
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    reader_t rd = {data, size};
    const slip_model_t *m;
    uint8_t flags;
    slip_real_t q[SLIP_NX_MAX], rr[SLIP_NZ_MAX], p0[SLIP_NX_MAX * SLIP_NX_MAX], params[SLIP_NP_MAX];
    slip_real_t x0[SLIP_NX_MAX], u[SLIP_NU_MAX], z[SLIP_NZ_MAX];
    uint8_t mask[SLIP_NZ_MAX], ones[SLIP_NZ_MAX];
    slip_status_t s;
    int32_t i, nx;
    int k;
    const size_t state_bytes = offsetof(est_t, EST_WORK);   /* everything but the scratch space */

    if (slip_model_count() <= 0) {
        return 0;
    }
    m = slip_model_at(take_byte(&rd) % slip_model_count());
    nx = m->nx;
    flags = take_byte(&rd);
    memset(ones, 1, sizeof ones);
    /* x0: from a fuzzed first measurement (as slip_initial_state does for a caller), or fuzzed outright */
    take_reals(&rd, z, m->nz);
    if (flags & 16u) {
        take_reals(&rd, x0, nx);
    } else if (slip_initial_state(m, z, ones, x0) != SLIP_OK) {
        memset(x0, 0, sizeof x0);
    }
    if (flags & 8u) {
        take_reals(&rd, params, m->n_params);
    }
    memset(&est, 0, sizeof est);
#if KALMAN
    {
        EST_CONFIG cfg;
        memset(&cfg, 0, sizeof cfg);
        if (flags & 1u) {
            take_reals(&rd, q, nx);
            cfg.q = q;
        }
        if (flags & 2u) {
            take_reals(&rd, rr, m->nz);
            cfg.r = rr;
        }
        if (flags & 4u) {
            take_covariance(&rd, nx, p0);
            cfg.p0 = p0;
        }
        cfg.params = (flags & 8u) ? params : NULL;
        cfg.x0 = x0;
        s = EST_INIT(&est, m, &cfg);
    }
#elif defined(FUZZ_SMO)
    (void)q;
    (void)rr;
    (void)p0;
    {
        slip_smo_config_t cfg;
        slip_real_t gains[64];
        if (slip_smo_default_config(m, &cfg) != SLIP_OK) {
            return 0;
        }
        if (flags & 1u) {
            const slip_function_t *fs = slip_model_function(m, "smo_step");
            int32_t ng = fs->numel_in[5];
            if (ng > (int32_t)(sizeof gains / sizeof gains[0])) {
                return 0;
            }
            take_reals(&rd, gains, ng);
            cfg.gains = gains;
        }
        if (flags & 2u) {
            cfg.cutoff_hz = take_real(&rd);
        }
        if (flags & 4u) {
            cfg.dt = take_real(&rd);
        }
        if (flags & 32u) {
            cfg.filter_method = (slip_lpf_method_t)(take_byte(&rd) % 3);
        }
        cfg.params = (flags & 8u) ? params : NULL;
        cfg.x0 = x0;
        s = slip_smo_init(&est, m, &cfg);
    }
#else
    {
        slip_mhe_config_t cfg;
        memset(&cfg, 0, sizeof cfg);
        if (flags & 1u) {
            take_reals(&rd, q, nx);
            cfg.q = q;
        }
        if (flags & 2u) {
            take_reals(&rd, rr, m->nz);
            cfg.r = rr;
        }
        if (flags & 4u) {
            take_covariance(&rd, nx, p0);
            cfg.p0 = p0;
        }
        if (flags & 32u) {
            cfg.max_iter = (int32_t)(take_byte(&rd) % 8) - 1;  /* -1 (bad), 0 (default), 1..6 */
            cfg.n_ls = (int32_t)(take_byte(&rd) % 6) - 1;
            cfg.tol = (double)take_real(&rd);
        }
        cfg.params = (flags & 8u) ? params : NULL;
        cfg.x0 = x0;
        s = slip_mhe_init(&est, m, &cfg);
    }
#endif
    if (slip_status_is_error(s)) {
        return 0;   /* a rejected configuration: nothing to step */
    }

    for (k = 0; k < MAX_OPS && rd.n > 0; ++k) {
        uint8_t op = take_byte(&rd);
        state_of(&est, &before, state_bytes);
        if (op >= 248) {   /* a reset */
            const char *what = "reset";
            take_reals(&rd, x0, nx);
#if KALMAN || defined(FUZZ_MHE)
            {
                slip_real_t *P = NULL;
                if (op & 1u) {
                    take_covariance(&rd, nx, p0);
                    P = p0;
                }
#if defined(FUZZ_EKF)
                s = slip_ekf_reset(&est, x0, P);
#elif defined(FUZZ_UKF)
                s = slip_ukf_reset(&est, x0, P);
#else
                s = slip_mhe_reset(&est, x0, P);
#endif
            }
#else
            take_reals(&rd, z, m->nz);
            for (i = 0; i < m->nz; ++i) {
                mask[i] = (uint8_t)((op >> (i % 8)) & 1u);
            }
            s = slip_smo_reset(&est, x0, z, mask);
#endif
            state_of(&est, &after, state_bytes);
            if (slip_status_is_error(s)) {
                if (memcmp(&before, &after, state_bytes) != 0) {
                    violation("a rejected reset changed the estimator", what, k, s);
                }
            } else if (!all_finite(EST_STATE(&est), nx)) {
                violation("an accepted reset left a non-finite state", what, k, s);
            }
            continue;
        }
        {
            uint8_t bits = take_byte(&rd);
            slip_real_t dt;
            take_reals(&rd, u, m->nu);
            take_reals(&rd, z, m->nz);
            for (i = 0; i < m->nz; ++i) {
                mask[i] = (uint8_t)((bits >> (i % 7)) & 1u);
            }
            if (bits & 128u) {   /* now and then a mask that is not 0/1 */
                mask[take_byte(&rd) % m->nz] = take_byte(&rd);
            }
            /* dt: mostly a loop period (op < 200), else any number */
            dt = op < 200 ? (slip_real_t)(0.001 + 0.001 * (double)op) : take_real(&rd);
            memset(&out, 0xA5, sizeof out);
            memcpy(&sentinel, &out, sizeof out);
            s = EST_STEP(&est, u, z, mask, dt, &out);
        }
        state_of(&est, &after, state_bytes);
        if (slip_status_is_error(s)) {
            if (memcmp(&before, &after, state_bytes) != 0) {
                violation("a rejected step changed the estimator", "step", k, s);
            }
#if defined(FUZZ_SMO)
            if (s != SLIP_ERR_NONFINITE_RESULT && s != SLIP_ERR_EVAL && memcmp(&out, &sentinel, sizeof out) != 0)
#else
            if (memcmp(&out, &sentinel, sizeof out) != 0)
#endif
            {
                violation("a rejected step wrote out", "step", k, s);
            }
            continue;
        }
        if (!all_finite(EST_STATE(&est), nx) || !all_finite(out.x, nx)) {
            violation("an accepted step gave a non-finite state", "step", k, s);
        }
#if KALMAN
        if (!all_finite(out.p_diag, nx)) {
            violation("an accepted step gave a non-finite covariance", "step", k, s);
        }
#if defined(FUZZ_CHECK_NIS)
        if (!isfinite(out.nis)) {
            violation("an accepted step gave a non-finite NIS", "step", k, s);
        }
#endif
#endif
    }
    return 0;
}
