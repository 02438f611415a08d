/* Sliding mode observer runner over the generated smo_init (x0, z0, m0) -> xo and
 * smo_step (xo, u, z, mask, dt, gains, lpf) -> (xo_next, x, violation, observable, bound, bound_model, s, eq),
 * as Python's slipest.models.smo.SMO: the filter coefficients are designed for each new dt. */
#include "internal.h"

static const char *const init_in[] = {"x0", "z0", "m0", NULL};
static const char *const init_out[] = {"xo", NULL};
static const char *const step_in[] = {"xo", "u", "z", "mask", "dt", "gains", "lpf", NULL};
static const char *const step_out[] = {"xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq",
                                       NULL};

enum { OUT_XO, OUT_X, OUT_VIOL, OUT_OBS, OUT_BOUND, OUT_BOUND_MODEL, OUT_S, OUT_EQ };

/* xo = smo_init(x0, z0 masked, m0) into work->res[0] (scratch only: nothing else is written) */
static slip_status_t smo_eval_init(const slip_model_t *m, const slip_function_t *init_fn, int32_t n_xo,
                                   slip_smo_work_t *w, const slip_real_t *x0, const slip_real_t *z0, const uint8_t *m0)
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
    const slip_function_t *fi, *fs;
    int32_t i, nc, n_xo, ng, order;
    slip_status_t s;
    double coef[SLIP_LPF_NC_MAX];
    slip_real_t zeros[SLIP_NX_MAX];
    if (smo == NULL || model == NULL || cfg == NULL || cfg->gains == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    if (model->nx < 1 || model->nx > SLIP_NX_MAX || model->nz > SLIP_NZ_MAX || model->nu > SLIP_NU_MAX) {
        return SLIP_ERR_MODEL;
    }
    fi = slip_model_function(model, "smo_init");
    fs = slip_model_function(model, "smo_step");
    {
        slip_work_view_t v = SLIP_WORK_VIEW(&smo->work, SLIP_SMO_IN_NUMEL_MAX);
        if (!slip_function_matches(fi, init_in, init_out, &v) || !slip_function_matches(fs, step_in, step_out, &v)) {
            return SLIP_ERR_MODEL;
        }
    }
    n_xo = fs->numel_in[0];
    ng = fs->numel_in[5];
    nc = fs->numel_in[6];
    for (order = 1; order <= SLIP_LPF_ORDER_MAX && order * order + order != nc; ++order) {
    }
    if (order > SLIP_LPF_ORDER_MAX || fi->numel_out[0] != n_xo || fs->numel_out[OUT_XO] != n_xo
        || fs->numel_out[OUT_X] != model->nx || fs->numel_out[OUT_OBS] != model->nx || n_xo < model->nx
        || fs->numel_in[1] != model->nu || fs->numel_in[2] != model->nz || fi->numel_in[0] != model->nx
        || fs->numel_out[OUT_VIOL] != fs->numel_out[OUT_BOUND]) {
        return SLIP_ERR_MODEL;
    }
    if (!slip_all_finite(cfg->gains, ng) || !isfinite(cfg->cutoff_hz)
        || (cfg->x0 != NULL && !slip_all_finite(cfg->x0, model->nx))) {
        return SLIP_ERR_NONFINITE;
    }
    for (i = 0; i < ng; ++i) {
        if (cfg->gains[i] < 0) {
            return SLIP_ERR_ARGUMENT;
        }
    }
    /* validates cutoff and method (as Python's design at dt = 0.01) */
    s = slip_lowpass_design(cfg->cutoff_hz, 0.01, (int)order, cfg->filter_method, coef);
    if (s != SLIP_OK) {
        return s;
    }
    for (i = 0; i < model->nx; ++i) {
        zeros[i] = (slip_real_t)0;
    }
    s = smo_eval_init(model, fi, n_xo, &smo->work, cfg->x0 != NULL ? cfg->x0 : zeros, NULL, NULL);
    if (s != SLIP_OK) {
        return s;
    }
    /* accepted: commit */
    memcpy(smo->xo, smo->work.res[0], (size_t)n_xo * sizeof *smo->xo);
    smo->model = model;
    smo->init_fn = fi;
    smo->step = fs;
    smo->n_xo = n_xo;
    smo->n_gains = ng;
    smo->order = order;
    smo->n_lpf = nc;
    memcpy(smo->gains, cfg->gains, (size_t)ng * sizeof *smo->gains);
    smo->cutoff_hz = cfg->cutoff_hz;
    smo->filter_method = cfg->filter_method;
    smo->lpf_dt = 0.0;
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
    if (!slip_all_finite(x0, smo->model->nx)) {
        return SLIP_ERR_NONFINITE;
    }
    if (mask0 != NULL) {
        for (j = 0; j < smo->model->nz; ++j) {
            if (mask0[j] > 1) {
                return SLIP_ERR_ARGUMENT;
            }
        }
    }
    s = smo_eval_init(smo->model, smo->init_fn, smo->n_xo, &smo->work, x0, z0, mask0);
    if (s != SLIP_OK) {
        return s;
    }
    memcpy(smo->xo, smo->work.res[0], (size_t)smo->n_xo * sizeof *smo->xo);
    return SLIP_OK;
}

slip_status_t slip_smo_step(slip_smo_t *smo, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_smo_out_t *out)
{
    const slip_model_t *m;
    const slip_function_t *fn;
    slip_smo_work_t *w;
    slip_real_t lpf[SLIP_LPF_NC_MAX];
    const slip_real_t *lpf_use = smo == NULL ? NULL : smo->lpf;
    int32_t i, nx, nk;
    int any = 0;
    int new_lpf = 0;
    uint32_t warnings = 0;
    slip_status_t s;
    if (smo == NULL || smo->magic != SLIP_MAGIC_SMO) {
        return SLIP_ERR_ARGUMENT;
    }
    m = smo->model;
    fn = smo->step;
    w = &smo->work;
    nx = m->nx;
    s = slip_check_step_inputs(m, u, z, mask, dt, w->z, w->mask, &any);
    if (s != SLIP_OK) {
        return s;
    }
    w->dt = dt;
    if ((double)dt != smo->lpf_dt) {
        double coef[SLIP_LPF_NC_MAX];
        s = slip_lowpass_design(smo->cutoff_hz, (double)dt, (int)smo->order, smo->filter_method, coef);
        if (s != SLIP_OK) {
            return s;
        }
        for (i = 0; i < smo->n_lpf; ++i) {
            lpf[i] = (slip_real_t)coef[i];
        }
        lpf_use = lpf;
        new_lpf = 1;
    }
    w->arg[0] = smo->xo;
    w->arg[1] = u;
    w->arg[2] = w->z;
    w->arg[3] = w->mask;
    w->arg[4] = &w->dt;
    w->arg[5] = smo->gains;
    w->arg[6] = lpf_use;
    {
        slip_work_view_t v = SLIP_WORK_VIEW(w, SLIP_SMO_IN_NUMEL_MAX);
        if (!slip_bind_outputs(fn, &v)) {
            return SLIP_ERR_MODEL;
        }
    }
    if (fn->eval(w->arg, w->res, w->iw, w->w, 0) != 0) {
        return SLIP_ERR_EVAL;
    }
    if (!slip_all_finite(w->res[OUT_XO], smo->n_xo) || !slip_all_finite(w->res[OUT_X], nx)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    for (i = 0; i < m->n_slip; ++i) {
        if (w->res[OUT_OBS][m->slip_index[i]] == 0) {
            warnings |= (uint32_t)SLIP_WARN_SLIP_HELD;
        }
    }
    nk = fn->numel_out[OUT_VIOL];
    for (i = 0; i < nk; ++i) {
        if (w->res[OUT_VIOL][i] > 0) {
            warnings |= (uint32_t)SLIP_WARN_GAIN_VIOLATION;
        }
    }
    if (!any) {
        warnings |= (uint32_t)SLIP_WARN_NO_MEASUREMENT;
    }
    /* accepted: commit */
    memcpy(smo->xo, w->res[OUT_XO], (size_t)smo->n_xo * sizeof *smo->xo);
    if (new_lpf) {
        memcpy(smo->lpf, lpf, (size_t)smo->n_lpf * sizeof *lpf);
        smo->lpf_dt = (double)dt;
    }
    if (out != NULL) {
        int32_t ns = fn->numel_out[OUT_S], ne = fn->numel_out[OUT_EQ];
        memcpy(out->x, w->res[OUT_X], (size_t)nx * sizeof *out->x);
        memcpy(out->observable, w->res[OUT_OBS], (size_t)nx * sizeof *out->x);
        memcpy(out->violation, w->res[OUT_VIOL], (size_t)nk * sizeof *out->x);
        memcpy(out->bound, w->res[OUT_BOUND], (size_t)nk * sizeof *out->x);
        memcpy(out->bound_model, w->res[OUT_BOUND_MODEL], (size_t)fn->numel_out[OUT_BOUND_MODEL] * sizeof *out->x);
        memcpy(out->s, w->res[OUT_S], (size_t)ns * sizeof *out->x);
        memcpy(out->eq, w->res[OUT_EQ], (size_t)ne * sizeof *out->x);
        out->n_conditions = nk;
        out->n_s = ns;
        out->n_eq = ne;
        out->warnings = warnings;
    }
    return slip_status_from_warnings(warnings);
}

const slip_real_t *slip_smo_state(const slip_smo_t *smo)
{
    return smo == NULL || smo->magic != SLIP_MAGIC_SMO ? NULL : smo->xo;
}
