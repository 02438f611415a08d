/* Status helpers, models compiled in, and checks shared by the estimators. */
#include "internal.h"

int slip_all_finite_shared(const slip_real_t *v, int32_t n)
{
    return slip_all_finite_here(v, n);
}

int slip_status_is_error(slip_status_t s)
{
    return s < 0 ? 1 : 0;
}

const char *slip_status_name(slip_status_t s)
{
    switch (s) {
#define SLIP_STATUS_CASE(code) \
    case code:                 \
        return #code;
        SLIP_STATUS_LIST(SLIP_STATUS_CASE)
#undef SLIP_STATUS_CASE
    }
    return "SLIP_UNKNOWN";
}

slip_status_t slip_status_from_warnings(uint32_t warnings)
{
    static const slip_status_t by_severity[SLIP_N_WARNINGS] = SLIP_WARNINGS_BY_SEVERITY;
    int i;
    if (warnings == 0) {
        return SLIP_OK;
    }
    for (i = 0; i < SLIP_N_WARNINGS; ++i) {
        if (warnings & (uint32_t)by_severity[i]) {
            return by_severity[i];
        }
    }
    return SLIP_OK;
}

/* The checks of slip_check_step_inputs one after the other, for a step the one-pass test refused:
 * the first failing one gives the status (argument, non-finite, range, in this order). */
static slip_status_t step_input_error(const slip_model_t *m, const slip_real_t *u, const slip_real_t *z,
                                      const uint8_t *mask, slip_real_t dt, slip_real_t *zbuf, slip_real_t *maskbuf,
                                      int *any_meas)
{
    int32_t j;
    int any = 0;
    if (!slip_all_finite(&dt, 1)) { /* not isfinite: newlib makes it a __fpclassifyf call */
        return SLIP_ERR_NONFINITE;
    }
    if (!(dt > 0)) {
        return SLIP_ERR_ARGUMENT;
    }
    if (dt > m->dt_max) {
        return SLIP_ERR_RANGE;
    }
    if (mask != NULL) {
        for (j = 0; j < m->nz; ++j) {
            if (mask[j] > 1) {
                return SLIP_ERR_ARGUMENT;
            }
        }
    }
    if (!slip_all_finite(u, m->nu)) {
        return SLIP_ERR_NONFINITE;
    }
    if (!slip_in_range(u, m->nu, m->input_lower, m->input_upper)) {
        return SLIP_ERR_RANGE;
    }
    for (j = 0; j < m->nz; ++j) {
        int on = mask == NULL ? 1 : mask[j];
        if (on && !slip_all_finite(&z[j], 1)) {
            return SLIP_ERR_NONFINITE;
        }
    }
    for (j = 0; j < m->nz; ++j) {
        int on = mask == NULL ? 1 : mask[j];
        if (on && !slip_in_range(&z[j], 1, &m->measurement_lower[j], &m->measurement_upper[j])) {
            return SLIP_ERR_RANGE;
        }
        zbuf[j] = on ? z[j] : (slip_real_t)0;
        maskbuf[j] = on ? (slip_real_t)1 : (slip_real_t)0;
        any |= on;
    }
    *any_meas = any;
    return SLIP_OK;
}

/* The common case in one pass: 1 if every check passes (zbuf, maskbuf and *any_meas then written), else 0
 * (the skid-steer's u and z on the M4F at -Os: ~155 instructions, ~420 by the checks in order). A NaN
 * fails every comparison, and the values' finiteness (for a range with an infinite bound) is one sum of
 * v * 0 (slip_all_finite_here), tested once at the end. */
static int step_inputs_pass(const slip_model_t *m, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_real_t *zbuf, slip_real_t *maskbuf, int *any_meas)
{
    const slip_real_t *lo = m->input_lower, *hi = m->input_upper;
    const int32_t nu = m->nu, nz = m->nz;
    int32_t j;
    int any = 0;
    slip_real_t fin = dt * (slip_real_t)0;
    if (!(dt > 0 && dt <= m->dt_max)) {
        return 0;
    }
    for (j = 0; j < nu; ++j) {
        const slip_real_t v = u[j];
        if (!(v >= lo[j] && v <= hi[j])) {
            return 0;
        }
        fin += v * (slip_real_t)0;
    }
    lo = m->measurement_lower;
    hi = m->measurement_upper;
    for (j = 0; j < nz; ++j) {
        const int on = mask == NULL ? 1 : mask[j];
        slip_real_t v = 0, b = 0;
        if (on) {
            v = z[j];
            if (on != 1 || !(v >= lo[j] && v <= hi[j])) {
                return 0;
            }
            fin += v * (slip_real_t)0;
            b = 1;
            any = 1;
        }
        zbuf[j] = v;
        maskbuf[j] = b;
    }
    *any_meas = any;
    return fin == 0;
}

slip_status_t slip_check_step_inputs(const slip_model_t *m, const slip_real_t *u, const slip_real_t *z,
                                     const uint8_t *mask, slip_real_t dt, slip_real_t *zbuf, slip_real_t *maskbuf,
                                     int *any_meas)
{
    if (u == NULL || (z == NULL && m->nz > 0)) {
        return SLIP_ERR_ARGUMENT;
    }
    if (step_inputs_pass(m, u, z, mask, dt, zbuf, maskbuf, any_meas)) {
        return SLIP_OK;
    }
    /* a refusal: the checks in order give the status */
    return step_input_error(m, u, z, mask, dt, zbuf, maskbuf, any_meas);
}

static int slip_names_match(int32_t n, const char *const *names, const char *const *want)
{
    int32_t i;
    for (i = 0; i < n; ++i) {
        if (want[i] == NULL || names[i] == NULL || !slip_name_equal(names[i], want[i])) {
            return 0;
        }
    }
    return want[n] == NULL;
}

static int slip_work_fits(const slip_function_t *fn, const slip_work_view_t *v)
{
    int32_t i, total = 0;
    if (fn->sz_arg > v->n_arg || fn->sz_res > v->n_res || fn->sz_iw > v->n_iw || fn->sz_w > v->n_w
        || fn->n_in > v->n_arg || fn->n_out > v->n_res) {
        return 0;
    }
    for (i = 0; i < fn->n_out; ++i) {
        total += fn->numel_out[i];
    }
    for (i = 0; i < fn->n_in; ++i) {
        if (fn->numel_in[i] > v->n_in_numel) {
            return 0;
        }
    }
    return total <= v->n_out;
}

int slip_function_matches(const slip_function_t *fn, const char *const *in_names, const char *const *out_names,
                          const slip_work_view_t *v)
{
    if (fn == NULL || fn->eval == NULL) {
        return 0;
    }
    return slip_names_match(fn->n_in, fn->name_in, in_names) && slip_names_match(fn->n_out, fn->name_out, out_names)
           && slip_work_fits(fn, v);
}

int slip_bind_outputs(const slip_function_t *fn, const slip_work_view_t *v)
{
    int32_t i, off = 0;
    for (i = 0; i < fn->n_out; ++i) {
        if (off + fn->numel_out[i] > v->n_out) {
            return 0;
        }
        v->res[i] = v->out + off;
        off += fn->numel_out[i];
    }
    for (; i < v->n_res; ++i) {
        v->res[i] = NULL;
    }
    return 1;
}

/* 1 if the Cholesky factorisation of a (n x n, column-major, lower triangle read) succeeds: every pivot > 0;
 * @p l receives the factor's lower triangle. In slip_real_t: a float build links no software double for it (a
 * Cortex-M4F has a single-precision FPU only). Python's slipest.models.estimator.cholesky_factor is this loop. */
static int slip_cholesky_ok(const slip_real_t *a, int32_t n, slip_real_t *l)
{
    int32_t i, j, k;
    for (j = 0; j < n; ++j) {
        for (i = j; i < n; ++i) {
            slip_real_t s = a[i + j * n];
            for (k = 0; k < j; ++k) {
                s -= l[i + k * n] * l[j + k * n];
            }
            if (i == j) {
                if (!(s > 0)) {
                    return 0;
                }
                l[j + j * n] = slip_sqrt(s);
            } else {
                l[i + j * n] = s / l[j + j * n];
            }
        }
    }
    return 1;
}

slip_status_t slip_covariance_factor(const slip_model_t *m, const slip_real_t *p, slip_real_t *p_sym, slip_real_t *l)
{
    const int32_t n = m->nx;
    int32_t i, j;
    slip_status_t s = slip_check_symmetric(p, n);
    if (s != SLIP_OK) {
        return s;
    }
    for (i = 0; i < n; ++i) {
        if (!(p[i + i * n] >= m->variance_min && p[i + i * n] <= m->variance_max)) {
            return SLIP_ERR_RANGE;
        }
    }
    for (i = 0; i < n * n; ++i) {
        l[i] = 0;
    }
    if (!slip_cholesky_ok(p, n, l)) {
        return SLIP_ERR_NOT_POSITIVE_DEFINITE;
    }
    for (j = 0; j < n; ++j) {
        for (i = j; i < n; ++i) {
            p_sym[i + j * n] = p[i + j * n];
            p_sym[j + i * n] = p[i + j * n];
        }
    }
    return SLIP_OK;
}

slip_status_t slip_check_tuning(const slip_model_t *m, const slip_real_t *q, const slip_real_t *r)
{
    int32_t i;
    if (!slip_all_finite(q, m->nx) || !slip_all_finite(r, m->nz)) {
        return SLIP_ERR_NONFINITE;
    }
    for (i = 0; i < m->nx; ++i) {
        if (q[i] < 0) {
            return SLIP_ERR_ARGUMENT;
        }
    }
    for (i = 0; i < m->nz; ++i) {
        if (!(r[i] > 0)) {
            return SLIP_ERR_ARGUMENT;
        }
    }
    for (i = 0; i < m->nx; ++i) {
        if (q[i] > m->variance_max) {
            return SLIP_ERR_RANGE;
        }
    }
    for (i = 0; i < m->nz; ++i) {
        if (r[i] < m->variance_min || r[i] > m->variance_max) {
            return SLIP_ERR_RANGE;
        }
    }
    return SLIP_OK;
}

slip_status_t slip_check_x0(const slip_model_t *m, const slip_real_t *x0)
{
    if (x0 == NULL) {
        return SLIP_OK;
    }
    if (!slip_all_finite(x0, m->nx)) {
        return SLIP_ERR_NONFINITE;
    }
    return slip_in_range(x0, m->nx, m->state_range_lower, m->state_range_upper) ? SLIP_OK : SLIP_ERR_RANGE;
}
