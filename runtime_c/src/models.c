/* Lookup of the compiled-in models and their functions; first guess of the state. */
#include "internal.h"

#if SLIP_COURSE_HEADING && SLIP_REAL_IS_FLOAT
#include "slip_math_f.h"
#define SLIP_ATAN2 slip_atan2f
#else
#define SLIP_ATAN2 atan2
#endif

int slip_model_count(void)
{
    return SLIP_MODEL_COUNT;
}

const slip_model_t *slip_model_at(int i)
{
    if (i < 0 || i >= SLIP_MODEL_COUNT) {
        return NULL;
    }
    return slip_compiled_models[i];
}

const slip_model_t *slip_find_model(const char *name)
{
    int i;
    if (name == NULL) {
        return NULL;
    }
    for (i = 0; i < SLIP_MODEL_COUNT; ++i) {
        if (slip_name_equal(slip_compiled_models[i]->name, name)) {
            return slip_compiled_models[i];
        }
    }
    return NULL;
}

const slip_function_t *slip_model_function(const slip_model_t *model, const char *name)
{
    int32_t i;
    if (model == NULL || name == NULL) {
        return NULL;
    }
    for (i = 0; i < model->n_functions; ++i) {
        if (slip_name_equal(model->functions[i].name, name)) {
            return &model->functions[i];
        }
    }
    return NULL;
}

static int slip_index_of(int32_t n, const char *const *names, const char *name)
{
    int32_t i;
    if (name == NULL) {
        return -1;
    }
    for (i = 0; i < n; ++i) {
        if (slip_name_equal(names[i], name)) {
            return (int)i;
        }
    }
    return -1;
}

int slip_state_index(const slip_model_t *model, const char *name)
{
    return model == NULL ? -1 : slip_index_of(model->nx, model->state_names, name);
}

int slip_input_index(const slip_model_t *model, const char *name)
{
    return model == NULL ? -1 : slip_index_of(model->nu, model->input_names, name);
}

int slip_measurement_index(const slip_model_t *model, const char *name)
{
    return model == NULL ? -1 : slip_index_of(model->nz, model->measurement_names, name);
}

slip_status_t slip_model_check_hash(const slip_model_t *model, const char *expected_hash)
{
    if (model == NULL || expected_hash == NULL || model->spec_hash == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    return slip_name_equal(model->spec_hash, expected_hash) ? SLIP_OK : SLIP_ERR_MODEL;
}

int slip_param_index(const slip_model_t *model, const char *name)
{
    return model == NULL ? -1 : slip_index_of(model->n_params, model->param_names, name);
}

slip_status_t slip_copy_params(const slip_model_t *m, const slip_real_t *given, slip_real_t *dst)
{
    const slip_real_t *src = given != NULL ? given : m->param_default;
    int32_t i;
    if (m->n_params < 0 || m->n_params > SLIP_NP_MAX || (m->n_params > 0 && src == NULL)) {
        return SLIP_ERR_MODEL;
    }
    if (!slip_all_finite(src, m->n_params)) {
        return SLIP_ERR_NONFINITE;
    }
    if (!slip_in_range(src, m->n_params, m->param_lower, m->param_upper)) {
        return SLIP_ERR_RANGE;
    }
    for (i = 0; i < m->n_params; ++i) {
        dst[i] = src[i];
    }
    return SLIP_OK;
}

slip_status_t slip_initial_state(const slip_model_t *model, const slip_real_t *z0, const uint8_t *mask0,
                                 slip_real_t *x0)
{
    int32_t i, j;
    int heading_measured = 0;
    if (model == NULL || x0 == NULL || (z0 == NULL && model->nz > 0)) {
        return SLIP_ERR_ARGUMENT;
    }
    for (i = 0; i < model->nx; ++i) {
        x0[i] = (slip_real_t)0;
    }
    for (j = 0; j < model->nz; ++j) {
        int k = slip_state_index(model, model->measurement_names[j]);
        if (k >= 0 && (mask0 == NULL || mask0[j]) && isfinite(z0[j])) {
            x0[k] = z0[j];
            heading_measured |= k == model->course_state;
        }
    }
#if SLIP_COURSE_HEADING
    /* a heading no measurement gives: the course of the ground velocity, if fast enough (Model.initial_state) */
    if (model->course_state >= 0 && !heading_measured) {
        int32_t e = model->course_east, n = model->course_north;
        slip_real_t ve = z0[e], vn = z0[n], vmin = model->course_min_speed;
        if ((mask0 == NULL || (mask0[e] && mask0[n])) && isfinite(ve) && isfinite(vn) && ve * ve + vn * vn >= vmin * vmin) {
            x0[model->course_state] = SLIP_ATAN2(vn, ve);
        }
    }
#else
    (void)heading_measured;   /* no compiled-in model has the rule: not linked (slip_atan2f in float) */
#endif
    return SLIP_OK;
}

slip_status_t slip_smo_default_config(const slip_model_t *model, slip_smo_config_t *cfg)
{
    const slip_smo_defaults_t *d;
    const slip_function_t *fs;
    if (model == NULL || cfg == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    d = model->smo_defaults;
    fs = slip_model_function(model, "smo_step");
    if (d == NULL || fs == NULL || fs->n_in <= 5 || fs->numel_in[5] != d->n_gains
        || (d->filter_method != SLIP_LPF_ZOH && d->filter_method != SLIP_LPF_TUSTIN)) {
        return SLIP_ERR_MODEL;
    }
    cfg->gains = d->gains;
    cfg->cutoff_hz = d->cutoff_hz;
    cfg->filter_method = (slip_lpf_method_t)d->filter_method;
    cfg->x0 = NULL;
    cfg->dt = 0; /* the loop period is the caller's: designed at the first step unless set */
    cfg->params = NULL; /* the parameters it was generated with */
    cfg->r = NULL;      /* the gate's tuning: the model's default */
    cfg->p0 = NULL;
    memset(&cfg->health, 0, sizeof cfg->health); /* the model's health_defaults */
    return SLIP_OK;
}
