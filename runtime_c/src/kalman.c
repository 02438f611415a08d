/* EKF and UKF: one runner over a generated step (x, L, u, z, mask, dt, q, r, p) ->
 * (x_next, L_next, P_next, innovation, nis, observable, min_pivot), as Python's KalmanRunner.
 * The state is (x, L), L the lower Cholesky factor of the covariance P = L L^T (square-root filters:
 * P positive definite by construction, see slipest.models.ekf); P is kept beside it for the caller. */
#include "internal.h"

const char *const slip_kalman_in[] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p", NULL};
const char *const slip_kalman_out[] = {"x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot",
                                       NULL};

const char *const slip_gate_out[] = {"group_nis", NULL};

enum { OUT_X, OUT_L, OUT_P, OUT_INNOV, OUT_NIS, OUT_OBS, OUT_PIVOT };

/* With SLIP_LOCAL_ORIGIN: moves the origin of each translation state by whole units so that
 * |x[i]| < 1 (slip_origin_shift). Then x_abs = x + origin. */
static void kalman_set_origin(slip_kalman_t *k, slip_real_t *x)
{
    const slip_model_t *m = k->model;
    int32_t i;
    for (i = 0; i < m->nx; ++i) {
#if SLIP_LOCAL_ORIGIN
        slip_real_t shift = m->translation_measurement[i] >= 0 ? slip_origin_shift(x[i]) : (slip_real_t)0;
        if (shift != 0) {
            x[i] -= shift;
            k->origin[i] += shift;
        }
#endif
        k->x_abs[i] = x[i] + k->origin[i];
    }
}

static slip_status_t kalman_init(slip_kalman_t *k, uint32_t magic, const char *fn_name, const char *gate_name,
                                 const slip_model_t *m, const slip_kalman_config_t *cfg)
{
    static const slip_kalman_config_t none = {NULL, NULL, NULL, NULL, NULL, {0, 0, 0, 0, 0}};
    slip_real_t params[SLIP_NP_MAX];
    slip_health_t health;
    const slip_function_t *fn, *gate = NULL;
    const slip_real_t *q, *r, *p0;
    int32_t i, nx, nz;
    slip_status_t s;
    if (k == NULL || m == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    if (cfg == NULL) {
        cfg = &none;
    }
    nx = m->nx;
    nz = m->nz;
    if (nx < 1 || nx > SLIP_NX_MAX || nz < 0 || nz > SLIP_NZ_MAX || m->nu > SLIP_NU_MAX) {
        return SLIP_ERR_MODEL;
    }
    fn = slip_model_function(m, fn_name);
    {
        slip_work_view_t v = SLIP_WORK_VIEW(&k->work, SLIP_NX_MAX * SLIP_NX_MAX);
        if (!slip_function_matches(fn, slip_kalman_in, slip_kalman_out, &v)) {
            return SLIP_ERR_MODEL;
        }
    }
    if ( fn->numel_in[0] != nx || fn->numel_in[1] != nx * nx
        || fn->numel_in[2] != m->nu || fn->numel_in[3] != nz || fn->numel_in[8] != m->n_params
        || fn->numel_out[OUT_PIVOT] != 1
        || fn->numel_out[OUT_NIS] != 1 || fn->numel_out[OUT_OBS] != nx || fn->numel_out[OUT_X] != nx
        || fn->numel_out[OUT_L] != nx * nx || fn->numel_out[OUT_P] != nx * nx || fn->numel_out[OUT_INNOV] != nz) {
        return SLIP_ERR_MODEL;
    }
    s = slip_health_init(&health, m, &cfg->health);
    if (s != SLIP_OK) {
        return s;
    }
    if (health.threshold[1] < HUGE_VAL) { /* the gate is on: its function is needed */
        slip_work_view_t v = SLIP_WORK_VIEW(&k->work, SLIP_NX_MAX * SLIP_NX_MAX);
        gate = slip_model_function(m, gate_name);
        if (!slip_function_matches(gate, slip_kalman_in, slip_gate_out, &v) || gate->numel_out[0] != health.n_groups
            || gate->numel_in[3] != nz || gate->numel_in[0] != nx) {
            return SLIP_ERR_MODEL;
        }
    }
    q = cfg->q != NULL ? cfg->q : m->q;
    r = cfg->r != NULL ? cfg->r : m->r;
    p0 = cfg->p0 != NULL ? cfg->p0 : m->p0;
    if (q == NULL || r == NULL || p0 == NULL) {
        return SLIP_ERR_ARGUMENT; /* no default tuning in the model */
    }
    s = slip_check_tuning(m, q, r);
    if (s == SLIP_OK) {
        s = slip_check_x0(m, cfg->x0);
    }
    if (s == SLIP_OK) { /* scratch for P0 mirrored and its factor: work.out holds x_next, L_next, P_next ... */
        s = slip_covariance_factor(m, p0, k->work.out, k->work.out + nx * nx);
    }
    if (s == SLIP_OK) {
        s = slip_copy_params(m, cfg->params, params);
    }
    if (s != SLIP_OK) {
        return s;
    }
    k->model = m;
    memcpy(k->params, params, sizeof params);
    k->step = fn;
    k->gate = gate;
    k->health = health;
    memcpy(k->q, q, (size_t)nx * sizeof *q);
    if (nz > 0) {
        memcpy(k->r, r, (size_t)nz * sizeof *r);
    }
    memcpy(k->p0, k->work.out, (size_t)(nx * nx) * sizeof *p0);
    memcpy(k->l0, k->work.out + nx * nx, (size_t)(nx * nx) * sizeof *p0);
    k->cur = 0;
    memcpy(k->P[0], k->p0, (size_t)(nx * nx) * sizeof *p0);
    memcpy(k->L[0], k->l0, (size_t)(nx * nx) * sizeof *p0);
    for (i = 0; i < nx; ++i) {
        k->x[0][i] = cfg->x0 != NULL ? cfg->x0[i] : (slip_real_t)0;
        k->origin[i] = 0;
    }
    kalman_set_origin(k, k->x[0]);
    k->magic = magic;
    return SLIP_OK;
}

static slip_status_t kalman_reset(slip_kalman_t *k, uint32_t magic, const slip_real_t *x0, const slip_real_t *P0)
{
    int32_t nx;
    slip_status_t s;
    if (k == NULL || k->magic != magic || x0 == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    nx = k->model->nx;
    s = slip_check_x0(k->model, x0);
    if (s != SLIP_OK) {
        return s;
    }
    if (P0 != NULL) {
        s = slip_covariance_factor(k->model, P0, k->work.out, k->work.out + nx * nx);
        if (s != SLIP_OK) {
            return s;
        }
    }
    memcpy(k->x[k->cur], x0, (size_t)nx * sizeof *x0);
    memset(k->origin, 0, sizeof k->origin);
    kalman_set_origin(k, k->x[k->cur]);
    memcpy(k->P[k->cur], P0 != NULL ? k->work.out : k->p0, (size_t)(nx * nx) * sizeof *k->p0);
    memcpy(k->L[k->cur], P0 != NULL ? k->work.out + nx * nx : k->l0, (size_t)(nx * nx) * sizeof *k->l0);
    slip_health_reset(&k->health);
    return SLIP_OK;
}

/* 1 if a step's x_next, L_next, P_next and NIS are all finite, with 3 nx + 1 values read in the common case
 * instead of 2 nx^2 + nx + 1. P_next = L_next L_next^T, its lower triangle mirrored (slipest.models.ekf), and L's
 * upper triangle is the generated step's constant 0, so: a finite P_ii has every L_ik, k < i, finite (their
 * squares are its terms; L_ii on its own, as the generated P_ii may square a pivot sqrt(d) back to d), and
 * |P_ij| <= (1 + n eps) sqrt(P_ii P_jj) (Cauchy-Schwarz, rounding of any summation order), finite while every
 * P_ii < 1e37 (FLT_MAX 3.4e38); above that all of P is read. The same answer as reading everything. */
static int kalman_outputs_finite(const slip_real_t *x, const slip_real_t *L, const slip_real_t *P, slip_real_t nis,
                                 int32_t nx)
{
    slip_real_t a = nis * (slip_real_t)0, largest = 0;
    int32_t i;
    for (i = 0; i < nx; ++i) {
        slip_real_t p = P[i * (nx + 1)];
        a += x[i] * (slip_real_t)0 + L[i * (nx + 1)] * (slip_real_t)0 + p * (slip_real_t)0;
        largest = p > largest ? p : largest;
    }
    return a == 0 && (largest < (slip_real_t)1e37 || slip_all_finite(P, nx * nx));
}

/* One call of the step function with @p mask (w->z, w->dt set) into the spare buffers: SLIP_OK or the
 * result's error (nothing committed). */
static slip_status_t kalman_eval(slip_kalman_t *k, const slip_real_t *u, const slip_real_t *mask)
{
    const slip_model_t *m = k->model;
    slip_kalman_work_t *w = &k->work;
    uint32_t next = k->cur ^ 1u;
    int32_t nx = m->nx, nz = m->nz;
    slip_real_t *obs = w->out + nz + 1, pivot;
    w->arg[0] = k->x[k->cur];
    w->arg[1] = k->L[k->cur];
    w->arg[2] = u;
    w->arg[3] = w->z;
    w->arg[4] = mask;
    w->arg[5] = &w->dt;
    w->arg[6] = k->q;
    w->arg[7] = k->r;
    w->arg[8] = k->params;
    w->res[OUT_X] = k->x[next];
    w->res[OUT_L] = k->L[next];
    w->res[OUT_P] = k->P[next];
    w->res[OUT_INNOV] = w->out;
    w->res[OUT_NIS] = w->out + nz;
    w->res[OUT_OBS] = obs;
    w->res[OUT_PIVOT] = obs + nx;
    if (k->step->eval(w->arg, w->res, w->iw, w->w, 0) != 0) {
        return SLIP_ERR_EVAL;
    }
    pivot = obs[nx];
    if (isnan(pivot)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    if (!(pivot > 0)) {
        return SLIP_ERR_NOT_POSITIVE_DEFINITE;
    }
    if (!kalman_outputs_finite(k->x[next], k->L[next], k->P[next], w->out[nz], nx)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    return SLIP_OK;
}

/* The step with the gate (slipest.models.health): the full mask first; if its NIS exceeds the smallest
 * threshold, the gate function's group NIS decide, and the step runs again without the failing groups.
 * w->mask_used receives the update's mask. */
static slip_status_t kalman_gated_eval(slip_kalman_t *k, const slip_real_t *u, slip_health_plan_t *plan)
{
    const slip_model_t *m = k->model;
    slip_kalman_work_t *w = &k->work;
    int32_t nz = m->nz;
    slip_status_t s = kalman_eval(k, u, w->mask);
    if (s != SLIP_OK) {
        return s;
    }
    memcpy(w->mask_used, w->mask, (size_t)nz * sizeof *w->mask);
    slip_health_plan(&k->health, nz, w->mask, plan);
    if (k->gate != NULL && slip_health_needs_gate(&k->health, plan, w->out[nz])) {
        slip_real_t *res0 = w->res[0];
        w->res[0] = w->group_nis; /* the gate's inputs are the step's, still in w->arg */
        w->arg[4] = w->mask;
        if (k->gate->eval(w->arg, w->res, w->iw, w->w, 0) != 0) {
            return SLIP_ERR_EVAL;
        }
        w->res[0] = res0;
        if (slip_health_gate(&k->health, plan, nz, w->group_nis, w->mask_used)) {
            s = kalman_eval(k, u, w->mask_used);
        }
    } else {
        slip_health_passed(&k->health, plan);
    }
    return s;
}

static slip_status_t kalman_step(slip_kalman_t *k, uint32_t magic, const slip_real_t *u, const slip_real_t *z,
                                 const uint8_t *mask, slip_real_t dt, slip_kalman_out_t *out)
{
    const slip_model_t *m;
    slip_kalman_work_t *w;
    slip_real_t *x_next, *P_next, *innov, *obs, *nis, pivot;
    slip_health_plan_t plan;
    uint32_t next;
    int32_t i, nx, nz;
    int any = 0;
    uint32_t warnings = 0;
    slip_status_t s;
    if (k == NULL || k->magic != magic) {
        return SLIP_ERR_ARGUMENT;
    }
    m = k->model;
    w = &k->work;
    nx = m->nx;
    nz = m->nz;
    s = slip_check_step_inputs(m, u, z, mask, dt, w->z, w->mask, &any);
    if (s != SLIP_OK) {
        return s;
    }
#if SLIP_LOCAL_ORIGIN
    for (i = 0; i < nx; ++i) { /* the measurements in the state's local frame */
        int32_t j = m->translation_measurement[i];
        if (j >= 0 && w->mask[j] != 0) {
            w->z[j] -= k->origin[i];
        }
    }
#endif
    /* x_next, L_next and P_next go straight into the spare buffers; the small outputs into work.out
       (sizes checked against the function at init) */
    next = k->cur ^ 1u;
    x_next = k->x[next];
    P_next = k->P[next];
    innov = w->out;
    nis = w->out + nz;
    obs = w->out + nz + 1;
    w->dt = dt;
    s = kalman_gated_eval(k, u, &plan);
    if (s != SLIP_OK) {
        k->health.counters.rejected_steps += (uint32_t)slip_is_result_error(s);
        return s;
    }
    pivot = obs[nx];
    warnings = slip_health_update(&k->health, &plan, nz, *nis, w->mask_used);
    warnings |= slip_kalman_held(m, k->L[k->cur], k->L[next], P_next, k->q, obs, dt, any);
    if (!any) {
        warnings |= (uint32_t)SLIP_WARN_NO_MEASUREMENT;
    }
    if (slip_health_starts(&k->health, &plan, m, obs, dt) > 0) { /* a held slip moving again: its prior back */
        slip_health_reopen(&plan, k->p0, nx + 1, nx, k->L[next], P_next);
    }
    /* accepted: commit */
    k->cur = next;
    kalman_set_origin(k, x_next);
    slip_health_commit(&k->health, &plan, nz);
    if (out != NULL) { /* loops, not memcpy calls: a few values each (the calls were ~5% of a host step) */
        for (i = 0; i < nx; ++i) {
            out->x[i] = k->x_abs[i];
            out->p_diag[i] = P_next[i + i * nx];
            out->observable[i] = obs[i];
        }
        for (i = 0; i < nz; ++i) {
            out->innovation[i] = innov[i];
            out->mask_used[i] = w->mask_used[i] != 0;
        }
        out->nis = *nis;
        out->min_pivot = pivot;
        out->warnings = warnings;
    }
    return slip_status_from_warnings(warnings);
}

/* diag(L L^T)[i] of a column-major lower factor, summed k = 0..i (Python's slipest.models.ekf.factor_diag) */
static slip_real_t factor_diag_entry(const slip_real_t *L, int32_t nx, int32_t i)
{
    slip_real_t s = 0;
    int32_t k;
    for (k = 0; k <= i; ++k) {
        s += L[i + k * nx] * L[i + k * nx];
    }
    return s;
}

uint32_t slip_kalman_held(const slip_model_t *m, const slip_real_t *L_prev, const slip_real_t *L_next,
                          const slip_real_t *p_next, const slip_real_t *q, const slip_real_t *obs, slip_real_t dt,
                          int measured)
{
    uint32_t warnings = 0;
    int32_t i, nx = m->nx;
    for (i = 0; i < m->n_slip; ++i) {
        int32_t j = m->slip_index[i];
        if (obs[j] == 0) {
            warnings |= (uint32_t)SLIP_WARN_SLIP_HELD;
        } else if (measured) {
            slip_real_t after = p_next != NULL ? p_next[j + j * nx] : factor_diag_entry(L_next, nx, j);
            slip_real_t predicted = factor_diag_entry(L_prev, nx, j) + q[j] * obs[j] * dt;
            if (after > ((slip_real_t)1 - (slip_real_t)SLIP_UNINFORMED_REL) * predicted) {
                warnings |= (uint32_t)SLIP_WARN_SLIP_UNOBSERVED;
            }
        }
    }
    return warnings;
}

/* The measurement noise from the next step on; checked as at init (the configured q with it). */
static slip_status_t kalman_set_noise(slip_kalman_t *k, uint32_t magic, const slip_real_t *r)
{
    slip_status_t s;
    if (k == NULL || k->magic != magic || r == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    s = slip_check_tuning(k->model, k->q, r);
    if (s == SLIP_OK && k->model->nz > 0) {
        memcpy(k->r, r, (size_t)k->model->nz * sizeof *r);
    }
    return s;
}

slip_status_t slip_ekf_init(slip_ekf_t *ekf, const slip_model_t *model, const slip_ekf_config_t *cfg)
{
    return ekf == NULL ? SLIP_ERR_ARGUMENT : kalman_init(&ekf->k, SLIP_MAGIC_EKF, "ekf_step", "ekf_gate", model, cfg);
}

slip_status_t slip_ekf_step(slip_ekf_t *ekf, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_ekf_out_t *out)
{
    return ekf == NULL ? SLIP_ERR_ARGUMENT : kalman_step(&ekf->k, SLIP_MAGIC_EKF, u, z, mask, dt, out);
}

slip_status_t slip_ekf_reset(slip_ekf_t *ekf, const slip_real_t *x0, const slip_real_t *P0)
{
    return ekf == NULL ? SLIP_ERR_ARGUMENT : kalman_reset(&ekf->k, SLIP_MAGIC_EKF, x0, P0);
}

slip_status_t slip_ekf_set_noise(slip_ekf_t *ekf, const slip_real_t *r)
{
    return ekf == NULL ? SLIP_ERR_ARGUMENT : kalman_set_noise(&ekf->k, SLIP_MAGIC_EKF, r);
}

const slip_real_t *slip_ekf_state(const slip_ekf_t *ekf)
{
    return ekf == NULL || ekf->k.magic != SLIP_MAGIC_EKF ? NULL : ekf->k.x_abs;
}

const slip_real_t *slip_ekf_covariance(const slip_ekf_t *ekf)
{
    return ekf == NULL || ekf->k.magic != SLIP_MAGIC_EKF ? NULL : ekf->k.P[ekf->k.cur];
}

slip_status_t slip_ukf_init(slip_ukf_t *ukf, const slip_model_t *model, const slip_ukf_config_t *cfg)
{
    return ukf == NULL ? SLIP_ERR_ARGUMENT : kalman_init(&ukf->k, SLIP_MAGIC_UKF, "ukf_step", "ukf_gate", model, cfg);
}

slip_status_t slip_ukf_step(slip_ukf_t *ukf, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_ukf_out_t *out)
{
    return ukf == NULL ? SLIP_ERR_ARGUMENT : kalman_step(&ukf->k, SLIP_MAGIC_UKF, u, z, mask, dt, out);
}

slip_status_t slip_ukf_reset(slip_ukf_t *ukf, const slip_real_t *x0, const slip_real_t *P0)
{
    return ukf == NULL ? SLIP_ERR_ARGUMENT : kalman_reset(&ukf->k, SLIP_MAGIC_UKF, x0, P0);
}

slip_status_t slip_ukf_set_noise(slip_ukf_t *ukf, const slip_real_t *r)
{
    return ukf == NULL ? SLIP_ERR_ARGUMENT : kalman_set_noise(&ukf->k, SLIP_MAGIC_UKF, r);
}

const slip_real_t *slip_ukf_state(const slip_ukf_t *ukf)
{
    return ukf == NULL || ukf->k.magic != SLIP_MAGIC_UKF ? NULL : ukf->k.x_abs;
}

const slip_real_t *slip_ukf_covariance(const slip_ukf_t *ukf)
{
    return ukf == NULL || ukf->k.magic != SLIP_MAGIC_UKF ? NULL : ukf->k.P[ukf->k.cur];
}

const slip_health_counters_t *slip_ekf_health(const slip_ekf_t *ekf)
{
    return ekf == NULL || ekf->k.magic != SLIP_MAGIC_EKF ? NULL : &ekf->k.health.counters;
}

const slip_health_counters_t *slip_ukf_health(const slip_ukf_t *ukf)
{
    return ukf == NULL || ukf->k.magic != SLIP_MAGIC_UKF ? NULL : &ukf->k.health.counters;
}
