/* Sliding mode observer runner over the generated smo_init (x0, z0, m0, p) -> xo and
 * smo_step (xo, u, z, mask, dt, gains, lpf, p) -> (xo_next, x, violation, observable, bound, bound_model, s, eq,
 * model_observable),
 * as Python's slipest.models.smo.SMO. Per step it only binds pointers, calls the step and checks the
 * result: the step writes the next observer state into the spare half of a double buffer (an accepted
 * step flips an index, a rejected one leaves the state as it was) and the other outputs straight into
 * the caller's slip_smo_out_t (the argument and output pointers that do not change are bound once,
 * smo_bind); the filter coefficients are designed in init (cfg->dt) and again only
 * for a step with another dt. Health (Python's SMO runner, slipest.models.smo "Health"): each step first
 * evaluates the generated smo_gate (x, u, z, mask, dt, var, age, gains, r, p) -> (group_nis, channel_nis)
 * on the current estimate; the groups of the observer's channels that fail their gate are masked out
 * of the step (slip_health_*, as the Kalman filters), the accepted channels' NIS enters the divergence
 * test, and an accepted step sets each accepted channel's var to r and its age to 0 (the others age by dt). */
#include "internal.h"

static const char *const init_in[] = {"x0", "z0", "m0", "p", NULL};
static const char *const init_out[] = {"xo", NULL};
static const char *const step_in[] = {"xo", "u", "z", "mask", "dt", "gains", "lpf", "p", NULL};
static const char *const step_out[] = {"xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq",
                                       "model_observable", NULL};

static const char *const check_in[] = {"xo", "u", "z", "mask", "gains", "p", NULL};
static const char *const check_out[] = {"xo_next", "violation", "bound", NULL};

static const char *const gate_in[] = {"x", "u", "z", "mask", "dt", "var", "age", "gains", "r", "p", NULL};
static const char *const gate_out[] = {"group_nis", "channel_nis", NULL};

enum { OUT_XO, OUT_X, OUT_VIOL, OUT_OBS, OUT_BOUND, OUT_BOUND_MODEL, OUT_S, OUT_EQ, OUT_MODEL_OBS };

/* The pointers of smo_step's and smo_gate's arguments and outputs that are the same every step (into
 * @p smo: bound again when the struct was copied, or after smo_eval_init, which uses work->arg and res
 * too); a step sets the observer state, u and the filter, and res[OUT_X...] when out changes. */
static void smo_bind(slip_smo_t *smo)
{
    slip_smo_work_t *w = &smo->work;
    w->arg[2] = w->z;
    w->arg[3] = w->mask;
    w->arg[4] = &w->dt;
    w->arg[5] = smo->gains;
    w->arg[7] = smo->params;
    w->gate_arg[2] = w->z;
    w->gate_arg[3] = w->mask;
    w->gate_arg[4] = &w->dt;
    w->gate_arg[5] = smo->var;
    w->gate_arg[6] = smo->age;
    w->gate_arg[7] = smo->gains;
    w->gate_arg[8] = smo->r;
    w->gate_arg[9] = smo->params;
    w->gate_res[0] = w->group_nis;
    w->gate_res[1] = w->channel_nis;
    w->bound_out = NULL;
    w->bound_self = smo;
}

/* res[OUT_X...]: straight into @p out, or (NULL) work->out, which holds every output (slip_function_matches
 * checked the total at init). */
static void smo_bind_out(slip_smo_t *smo, slip_smo_out_t *out)
{
    slip_smo_work_t *w = &smo->work;
    if (out != NULL) {
        w->res[OUT_X] = out->x;
        w->res[OUT_VIOL] = out->violation;
        w->res[OUT_OBS] = out->observable;
        w->res[OUT_BOUND] = out->bound;
        w->res[OUT_BOUND_MODEL] = out->bound_model;
        w->res[OUT_S] = out->s;
        w->res[OUT_EQ] = out->eq;
        w->res[OUT_MODEL_OBS] = out->model_observable;
        w->bound_out = out;
    } else {
        const int32_t nx = smo->model->nx, nk = smo->n_conditions;
        slip_real_t *o = w->out;
        w->res[OUT_X] = o;
        o += nx;
        w->res[OUT_VIOL] = o;
        o += nk;
        w->res[OUT_OBS] = o;
        o += nx;
        w->res[OUT_BOUND] = o;
        o += nk;
        w->res[OUT_BOUND_MODEL] = o;
        o += nk;
        w->res[OUT_S] = o;
        o += smo->n_s;
        w->res[OUT_EQ] = o;
        o += smo->n_eq;
        w->res[OUT_MODEL_OBS] = o;
        w->bound_out = w;
    }
}

/* xo = smo_init(x0, z0 masked, m0) into work->res[0] (scratch only: nothing else is written) */
static slip_status_t smo_eval_init(const slip_model_t *m, const slip_function_t *init_fn, int32_t n_xo,
                                   slip_smo_work_t *w, const slip_real_t *x0, const slip_real_t *z0, const uint8_t *m0,
                                   const slip_real_t *params)
{
    int32_t j;
    for (j = 0; j < m->nz; ++j) {
        int on = z0 != NULL && (m0 == NULL || m0[j]) && isfinite(z0[j]);
        w->z[j] = on ? z0[j] : (slip_real_t)0;
        w->mask[j] = on ? (slip_real_t)1 : (slip_real_t)0;
    }
    w->arg[0] = x0;
    w->arg[1] = w->z;
    w->arg[2] = w->mask;
    w->arg[3] = params;
    {
        slip_work_view_t v = SLIP_WORK_VIEW(w, SLIP_SMO_IN_NUMEL_MAX);
        if (!slip_bind_outputs(init_fn, &v)) {
            return SLIP_ERR_MODEL;
        }
    }
    if (init_fn->eval(w->arg, w->res, w->iw, w->w, 0) != 0) {
        return SLIP_ERR_EVAL;
    }
    if (!slip_all_finite(w->res[0], n_xo)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    return SLIP_OK;
}

slip_status_t slip_smo_init(slip_smo_t *smo, const slip_model_t *model, const slip_smo_config_t *cfg)
{
    const slip_function_t *fi, *fs, *fc, *fg;
    int32_t i, nc, n_xo, ng, order, n_ch;
    slip_status_t s;
    slip_health_t health;
    const slip_real_t *r, *p0;
    slip_real_t no_q[SLIP_NX_MAX] = {0};
    slip_real_t coef[SLIP_LPF_NC_MAX];
    slip_real_t zeros[SLIP_NX_MAX];
    slip_real_t params[SLIP_NP_MAX];
    if (smo == NULL || model == NULL || cfg == NULL || cfg->gains == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    if (model->nx < 1 || model->nx > SLIP_NX_MAX || model->nz > SLIP_NZ_MAX || model->nu > SLIP_NU_MAX) {
        return SLIP_ERR_MODEL;
    }
    fi = slip_model_function(model, "smo_init");
    fs = slip_model_function(model, "smo_step");
    fc = slip_model_function(model, "smo_check"); /* the lean profile only */
    fg = slip_model_function(model, "smo_gate");
    {
        slip_work_view_t v = SLIP_WORK_VIEW(&smo->work, SLIP_SMO_IN_NUMEL_MAX);
        if (!slip_function_matches(fi, init_in, init_out, &v) || !slip_function_matches(fs, step_in, step_out, &v)
            || (fc != NULL && !slip_function_matches(fc, check_in, check_out, &v))
            || !slip_function_matches(fg, gate_in, gate_out, &v)) {
            return SLIP_ERR_MODEL;
        }
    }
    s = slip_health_init(&health, model, &cfg->health);
    if (s != SLIP_OK) {
        return s;
    }
    if (health.start_reopen_s < (slip_real_t)HUGE_VAL) { /* in slip_real_t: no double compare in a float build */
        return SLIP_ERR_ARGUMENT; /* no covariance to re-open: refused, not ignored (Python's SMO alike) */
    }
    n_ch = fg->numel_in[5];
    if (fg->numel_in[0] != model->nx || fg->numel_in[2] != model->nz || fg->numel_in[3] != model->nz
        || fg->numel_in[6] != n_ch || fg->numel_in[7] != fs->numel_in[5] || fg->numel_in[8] != model->nz
        || fg->numel_in[9] != model->n_params
        || fg->numel_out[0] != health.n_groups || fg->numel_out[1] != n_ch
        || n_ch < 1 || n_ch > model->nz || n_ch > model->nx) {
        return SLIP_ERR_MODEL;
    }
    if (fc != NULL && (fc->numel_in[0] != fs->numel_in[0] || fc->numel_out[0] != fs->numel_in[0]
                       || fc->numel_out[1] != fs->numel_out[OUT_VIOL] || fc->numel_out[2] != fs->numel_out[OUT_BOUND]
                       || model->smo_defaults == NULL || !(model->smo_defaults->check_period > 0))) {
        return SLIP_ERR_MODEL;
    }
    n_xo = fs->numel_in[0];
    ng = fs->numel_in[5];
    nc = fs->numel_in[6];
    for (order = 1; order <= SLIP_LPF_ORDER_MAX && order * order + order != nc; ++order) {
    }
    if (order > SLIP_LPF_ORDER_MAX || fi->numel_out[0] != n_xo || fs->numel_out[OUT_XO] != n_xo
        || fs->numel_out[OUT_X] != model->nx || fs->numel_out[OUT_OBS] != model->nx || n_xo < model->nx
        || fs->numel_out[OUT_MODEL_OBS] != model->nx
        || fs->numel_in[1] != model->nu || fs->numel_in[2] != model->nz || fi->numel_in[0] != model->nx
        || fs->numel_in[7] != model->n_params || fi->numel_in[3] != model->n_params
        || fs->numel_out[OUT_VIOL] != fs->numel_out[OUT_BOUND]) {
        return SLIP_ERR_MODEL;
    }
    if (fs->numel_out[OUT_VIOL] > SLIP_SMO_OUT_NUMEL_MAX || fs->numel_out[OUT_BOUND_MODEL] != fs->numel_out[OUT_VIOL]
        || fs->numel_out[OUT_S] > SLIP_SMO_OUT_NUMEL_MAX || fs->numel_out[OUT_EQ] > SLIP_SMO_OUT_NUMEL_MAX) {
        return SLIP_ERR_MODEL; /* the outputs are written straight into slip_smo_out_t */
    }
    if (!slip_all_finite(cfg->gains, ng) || !isfinite(cfg->cutoff_hz) || !isfinite(cfg->dt)
        || (cfg->x0 != NULL && !slip_all_finite(cfg->x0, model->nx))) {
        return SLIP_ERR_NONFINITE;
    }
    for (i = 0; i < ng; ++i) {
        if (cfg->gains[i] < 0) {
            return SLIP_ERR_ARGUMENT;
        }
    }
    if (cfg->dt < 0) {
        return SLIP_ERR_ARGUMENT;
    }
    if (cfg->dt > model->dt_max) {
        return SLIP_ERR_RANGE;
    }
    r = cfg->r != NULL ? cfg->r : model->r;
    p0 = cfg->p0 != NULL ? cfg->p0 : model->p0;
    if (r == NULL || p0 == NULL) {
        return SLIP_ERR_ARGUMENT; /* no default tuning in the model */
    }
    for (i = 0; i < model->nx; ++i) {
        slip_real_t v = p0[i * model->nx + i];
        if (!isfinite(v)) {
            return SLIP_ERR_NONFINITE;
        }
        if (v < 0) {
            return SLIP_ERR_ARGUMENT;
        }
    }
    s = slip_check_tuning(model, no_q, r); /* r alone: the gate reads no process noise */
    if (s == SLIP_OK) {
        s = slip_check_x0(model, cfg->x0);
    }
    if (s == SLIP_OK) {
        s = slip_copy_params(model, cfg->params, params);
    }
    if (s != SLIP_OK) {
        return s;
    }
    /* designs for the nominal dt (validates cutoff and method; with dt 0: as Python's check at dt = 0.01) */
    s = slip_lowpass_design(cfg->cutoff_hz, cfg->dt > 0 ? cfg->dt : (slip_real_t)0.01, (int)order,
                            cfg->filter_method, coef);
    if (s != SLIP_OK) {
        return s;
    }
    for (i = 0; i < model->nx; ++i) {
        zeros[i] = (slip_real_t)0;
    }
    s = smo_eval_init(model, fi, n_xo, &smo->work, cfg->x0 != NULL ? cfg->x0 : zeros, NULL, NULL, params);
    if (s != SLIP_OK) {
        return s;
    }
    /* accepted: commit */
    smo->cur = 0;
    memcpy(smo->xo[0], smo->work.res[0], (size_t)n_xo * sizeof smo->xo[0][0]);
    smo->model = model;
    memcpy(smo->params, params, sizeof params);
    smo->init_fn = fi;
    smo->step = fs;
    smo->check = fc;
    smo->gate = fg;
    smo->health = health;
    smo->n_channels = n_ch;
    memcpy(smo->r, r, (size_t)model->nz * sizeof *r);
    for (i = 0; i < model->nx; ++i) {
        smo->p0_diag[i] = p0[i * model->nx + i];
    }
    for (i = 0; i < n_ch; ++i) {
        smo->var[i] = smo->p0_diag[i];
        smo->age[i] = 0;
    }
    smo->check_period = fc != NULL ? model->smo_defaults->check_period : (slip_real_t)0;
    smo->check_window = smo->check_period; /* no z0: the first step starts the first window */
    smo->n_xo = n_xo;
    smo->n_gains = ng;
    smo->order = order;
    smo->n_lpf = nc;
    smo->n_conditions = fs->numel_out[OUT_VIOL];
    smo->n_s = fs->numel_out[OUT_S];
    smo->n_eq = fs->numel_out[OUT_EQ];
    memcpy(smo->gains, cfg->gains, (size_t)ng * sizeof *smo->gains);
    smo->cutoff_hz = cfg->cutoff_hz;
    smo->filter_method = cfg->filter_method;
    memcpy(smo->lpf, coef, (size_t)nc * sizeof *coef);
    smo->lpf_dt = cfg->dt; /* 0: no step has dt 0, so the first step designs */
    smo_bind(smo);
    smo->magic = SLIP_MAGIC_SMO;
    return SLIP_OK;
}

slip_status_t slip_smo_reset(slip_smo_t *smo, const slip_real_t *x0, const slip_real_t *z0, const uint8_t *mask0)
{
    slip_status_t s;
    int32_t j;
    if (smo == NULL || smo->magic != SLIP_MAGIC_SMO || x0 == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    s = slip_check_x0(smo->model, x0);
    if (s != SLIP_OK) {
        return s;
    }
    if (mask0 != NULL) {
        for (j = 0; j < smo->model->nz; ++j) {
            if (mask0[j] > 1) {
                return SLIP_ERR_ARGUMENT;
            }
        }
    }
    s = smo_eval_init(smo->model, smo->init_fn, smo->n_xo, &smo->work, x0, z0, mask0, smo->params);
    if (s != SLIP_OK) {
        smo_bind(smo); /* smo_eval_init used work->arg and res */
        return s;
    }
    memcpy(smo->xo[smo->cur], smo->work.res[0], (size_t)smo->n_xo * sizeof smo->xo[0][0]);
    smo_bind(smo);
    smo->check_window = z0 != NULL ? (slip_real_t)0 : smo->check_period; /* z0 starts the first window */
    slip_health_reset(&smo->health);
    for (j = 0; j < smo->n_channels; ++j) {
        smo->var[j] = smo->p0_diag[j];
        smo->age[j] = 0;
    }
    return SLIP_OK;
}

/* The lean profile's Lyapunov check over the window that ends with this step: smo_check(xo_next, ...)
 * -> (xo_next with the next window started, violation, bound), the state into work->xo_check and
 * copied back over xo_next, violation and bound into the step's outputs. */
static slip_status_t smo_eval_check(slip_smo_t *smo, slip_real_t *xo_next, const slip_real_t *u, slip_real_t *viol,
                                    slip_real_t *bound)
{
    slip_smo_work_t *w = &smo->work;
    const slip_real_t *arg[SLIP_SMO_SZ_ARG_MAX]; /* its own: the step's and the gate's stay bound */
    slip_real_t *res[SLIP_SMO_SZ_RES_MAX];
    arg[0] = xo_next;
    arg[1] = u;
    arg[2] = w->z;
    arg[3] = w->mask;
    arg[4] = smo->gains;
    arg[5] = smo->params;
    res[0] = w->xo_check;
    res[1] = viol;
    res[2] = bound;
    if (smo->check->eval(arg, res, w->iw, w->w, 0) != 0) {
        return SLIP_ERR_EVAL;
    }
    if (!slip_all_finite(w->xo_check, smo->n_xo)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    memcpy(xo_next, w->xo_check, (size_t)smo->n_xo * sizeof *xo_next);
    return SLIP_OK;
}

/* smo_gate on the current estimate, then the gate's decisions (slip_health_gate) on the observer's
 * channels: work->read is the mask the step uses for them (copied into work->mask), *nis the accepted
 * channels' NIS summed in channel order (as Python). */
static slip_status_t smo_eval_gate(slip_smo_t *smo, const slip_real_t *u, slip_health_plan_t *plan, slip_real_t *nis)
{
    slip_smo_work_t *w = &smo->work;
    const int32_t nz = smo->model->nz, n_ch = smo->n_channels;
    slip_real_t sum = 0;
    int32_t j;
    w->gate_arg[0] = smo->xo[smo->cur]; /* its first nx entries: the estimate */
    w->gate_arg[1] = u;
    if (smo->gate->eval(w->gate_arg, w->gate_res, w->iw, w->w, 0) != 0) {
        return SLIP_ERR_EVAL;
    }
    if (!slip_all_finite(w->group_nis, smo->health.n_groups)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    for (j = 0; j < nz; ++j) { /* the channels the observer reads: the others are not gated (nor used) */
        w->read[j] = j < n_ch ? w->mask[j] : (slip_real_t)0;
    }
    slip_health_plan(&smo->health, nz, w->read, plan);
    if (slip_health_gate(&smo->health, plan, nz, w->group_nis, w->read)) { /* else read[:n_ch] = mask[:n_ch] */
        for (j = 0; j < n_ch; ++j) {
            w->mask[j] = w->read[j];
        }
    }
    for (j = 0; j < n_ch; ++j) {
        if (w->read[j] != 0) {
            sum += w->channel_nis[j];
        }
    }
    *nis = sum;
    return SLIP_OK;
}

static slip_status_t smo_step(slip_smo_t *smo, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                              slip_real_t dt, slip_smo_out_t *out);

/* A step whose result is rejected (eval, non-finite) counts in the health's rejected_steps. */
slip_status_t slip_smo_step(slip_smo_t *smo, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_smo_out_t *out)
{
    slip_status_t s = smo_step(smo, u, z, mask, dt, out);
    if (smo != NULL && smo->magic == SLIP_MAGIC_SMO) {
        smo->health.counters.rejected_steps += (uint32_t)slip_is_result_error(s);
    }
    return s;
}

static slip_status_t smo_step(slip_smo_t *smo, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                              slip_real_t dt, slip_smo_out_t *out)
{
    const slip_model_t *m;
    slip_smo_work_t *w;
    slip_real_t lpf[SLIP_LPF_NC_MAX];
    slip_real_t *xo_next;
    const slip_real_t *obs, *model_obs;
    int32_t i, nk, nxt, n_ch;
    slip_real_t window = 0;
    int any = 0;
    int new_lpf = 0;
    int checked = 0;
    uint32_t warnings = 0;
    slip_status_t s;
    slip_health_plan_t plan;
    slip_real_t nis = 0;
    if (smo == NULL || smo->magic != SLIP_MAGIC_SMO) {
        return SLIP_ERR_ARGUMENT;
    }
    m = smo->model;
    w = &smo->work;
    n_ch = smo->n_channels;
    if (w->bound_self != smo) {
        smo_bind(smo); /* a copied struct: its pointers into itself */
    }
    s = slip_check_step_inputs(m, u, z, mask, dt, w->z, w->mask, &any);
    if (s != SLIP_OK) {
        return s;
    }
    w->dt = dt;
    s = smo_eval_gate(smo, u, &plan, &nis);
    if (s != SLIP_OK) {
        return s;
    }
    w->arg[6] = smo->lpf;
    if (dt != smo->lpf_dt) {
        s = slip_lowpass_design(smo->cutoff_hz, dt, (int)smo->order, smo->filter_method, lpf);
        if (s != SLIP_OK) {
            return s;
        }
        w->arg[6] = lpf;
        new_lpf = 1;
    }
    nxt = 1 - smo->cur;
    xo_next = smo->xo[nxt];
    nk = smo->n_conditions;
    w->arg[0] = smo->xo[smo->cur];
    w->arg[1] = u;
    w->res[OUT_XO] = xo_next;
    if (w->bound_out != (out != NULL ? (const void *)out : (const void *)w)) {
        smo_bind_out(smo, out);
    }
    i = smo->step->eval(w->arg, w->res, w->iw, w->w, 0);
    w->arg[6] = smo->lpf; /* not the stack's lpf after this call */
    if (i != 0) {
        return SLIP_ERR_EVAL;
    }
    /* xo_next[0:nx] is the estimate x (the layout of smo_step): checking xo_next checks x */
    if (!slip_all_finite(xo_next, smo->n_xo)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    if (smo->check != NULL) { /* lean: the conditions once per window, as Python's SMO runner */
        window = smo->check_window + dt;
        if (window >= smo->check_period) {
            s = smo_eval_check(smo, xo_next, u, w->res[OUT_VIOL], w->res[OUT_BOUND]);
            if (s != SLIP_OK) {
                return s;
            }
            window = 0;
            checked = 1;
        }
    }
    obs = w->res[OUT_OBS];
    model_obs = w->res[OUT_MODEL_OBS];
    for (i = 0; i < m->n_slip; ++i) { /* held: stopped (the model says so) or unobservable by design */
        int32_t j = m->slip_index[i];
        if (obs[j] == 0) {
            if (model_obs[j] == 0) {
                warnings |= (uint32_t)SLIP_WARN_SLIP_HELD;
            } else if (any) { /* nothing measured: SLIP_WARN_NO_MEASUREMENT, not "by design" */
                warnings |= (uint32_t)SLIP_WARN_SLIP_UNOBSERVED;
            }
        }
    }
    if (smo->check == NULL || checked) { /* lean: the step's violation is 0 but after a check */
        const slip_real_t *viol = w->res[OUT_VIOL];
        for (i = 0; i < nk; ++i) {
            if (viol[i] > 0) {
                warnings |= (uint32_t)SLIP_WARN_GAIN_VIOLATION;
            }
        }
    }
    if (!any) {
        warnings |= (uint32_t)SLIP_WARN_NO_MEASUREMENT;
    }
    warnings |= slip_health_update(&smo->health, &plan, m->nz, nis, w->read);
    /* accepted: commit */
    slip_health_commit(&smo->health, &plan, m->nz);
    for (i = 0; i < n_ch; ++i) { /* accepted: on the measurement (var r), else one dt older */
        if (w->read[i] != 0) {
            smo->var[i] = smo->r[i];
            smo->age[i] = 0;
        } else {
            smo->age[i] += dt;
        }
    }
    smo->cur = nxt;
    smo->check_window = window;
    if (new_lpf) {
        memcpy(smo->lpf, lpf, (size_t)smo->n_lpf * sizeof *lpf);
        smo->lpf_dt = dt;
    }
    if (out != NULL) {
        out->n_conditions = nk;
        out->n_s = smo->n_s;
        out->n_eq = smo->n_eq;
        out->nis = nis;
        for (i = 0; i < m->nz; ++i) {
            out->mask_used[i] = w->mask[i] != 0;
        }
        out->warnings = warnings;
    }
    return slip_status_from_warnings(warnings);
}

const slip_real_t *slip_smo_state(const slip_smo_t *smo)
{
    return smo == NULL || smo->magic != SLIP_MAGIC_SMO ? NULL : smo->xo[smo->cur];
}

const slip_health_counters_t *slip_smo_health(const slip_smo_t *smo)
{
    return smo == NULL || smo->magic != SLIP_MAGIC_SMO ? NULL : &smo->health.counters;
}
