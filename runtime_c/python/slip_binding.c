/* Helpers of the Python binding (slip_binding.h). Host-only: it reads the clock. */
#define _POSIX_C_SOURCE 199309L

#include <time.h>

#include "slip_binding.h"

typedef struct {
    const char *name;
    size_t size;
} slip_binding_type_t;

#define SLIP_BINDING_TYPE(t) {#t, sizeof(t)}

/* Every type the binding allocates or reads (the public structs and the scalar typedefs in them). */
static const slip_binding_type_t slip_binding_types[] = {
    SLIP_BINDING_TYPE(slip_real_t), SLIP_BINDING_TYPE(slip_status_t), SLIP_BINDING_TYPE(slip_lpf_method_t),
    SLIP_BINDING_TYPE(slip_model_t), SLIP_BINDING_TYPE(slip_function_t),
    SLIP_BINDING_TYPE(slip_smo_defaults_d_t), SLIP_BINDING_TYPE(slip_mhe_defaults_d_t),
    SLIP_BINDING_TYPE(slip_smo_defaults_f_t), SLIP_BINDING_TYPE(slip_mhe_defaults_f_t),
    SLIP_BINDING_TYPE(slip_ekf_config_t), SLIP_BINDING_TYPE(slip_ukf_config_t),
    SLIP_BINDING_TYPE(slip_ekf_out_t), SLIP_BINDING_TYPE(slip_ukf_out_t),
    SLIP_BINDING_TYPE(slip_function_d_t), SLIP_BINDING_TYPE(slip_model_d_t),
    SLIP_BINDING_TYPE(slip_function_f_t), SLIP_BINDING_TYPE(slip_model_f_t),
    SLIP_BINDING_TYPE(slip_kalman_work_t), SLIP_BINDING_TYPE(slip_smo_work_t), SLIP_BINDING_TYPE(slip_mhe_work_t),
    SLIP_BINDING_TYPE(slip_kalman_config_t), SLIP_BINDING_TYPE(slip_kalman_out_t), SLIP_BINDING_TYPE(slip_kalman_t),
    SLIP_BINDING_TYPE(slip_ekf_t), SLIP_BINDING_TYPE(slip_ukf_t),
    SLIP_BINDING_TYPE(slip_smo_config_t), SLIP_BINDING_TYPE(slip_smo_out_t), SLIP_BINDING_TYPE(slip_smo_t),
    SLIP_BINDING_TYPE(slip_mhe_config_t), SLIP_BINDING_TYPE(slip_mhe_out_t), SLIP_BINDING_TYPE(slip_mhe_t),
    SLIP_BINDING_TYPE(slip_binding_kind_t), SLIP_BINDING_TYPE(slip_command_lag_t),
};

#define SLIP_BINDING_N_TYPES ((int32_t)(sizeof slip_binding_types / sizeof slip_binding_types[0]))

int32_t slip_binding_type_count(void)
{
    return SLIP_BINDING_N_TYPES;
}

const char *slip_binding_type_name(int32_t i)
{
    return i >= 0 && i < SLIP_BINDING_N_TYPES ? slip_binding_types[i].name : NULL;
}

size_t slip_binding_type_size(int32_t i)
{
    return i >= 0 && i < SLIP_BINDING_N_TYPES ? slip_binding_types[i].size : 0;
}

static int64_t slip_binding_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + (int64_t)ts.tv_nsec;
}

int32_t slip_binding_run(slip_binding_kind_t kind, void *est, int32_t n, const double *t, const slip_real_t *u,
                         const slip_real_t *z, const uint8_t *mask, int32_t keep_going, void *outs, int32_t *status,
                         int64_t *ns)
{
    const slip_model_t *m;
    double t_last;
    int32_t i;
    if (est == NULL || t == NULL || u == NULL || z == NULL || mask == NULL || outs == NULL || status == NULL
        || n < 0) {
        return -1;
    }
    switch (kind) {
    case SLIP_BINDING_EKF: m = ((slip_ekf_t *)est)->k.model; break;
    case SLIP_BINDING_UKF: m = ((slip_ukf_t *)est)->k.model; break;
    case SLIP_BINDING_SMO: m = ((slip_smo_t *)est)->model; break;
    case SLIP_BINDING_MHE: m = ((slip_mhe_t *)est)->model; break;
    default: return -1;
    }
    if (m == NULL) {
        return -1;
    }
    t_last = t[0];
    for (i = 0; i < n; ++i) {
        const slip_real_t *ui = u + (size_t)i * (size_t)m->nu;
        const slip_real_t *zi = z + (size_t)i * (size_t)m->nz;
        const uint8_t *mi = mask + (size_t)i * (size_t)m->nz;
        slip_real_t dt = (slip_real_t)(t[i + 1] - t_last);
        int64_t t0 = ns != NULL ? slip_binding_now_ns() : 0;
        slip_status_t s;
        switch (kind) {
        case SLIP_BINDING_EKF: s = slip_ekf_step((slip_ekf_t *)est, ui, zi, mi, dt, (slip_ekf_out_t *)outs + i); break;
        case SLIP_BINDING_UKF: s = slip_ukf_step((slip_ukf_t *)est, ui, zi, mi, dt, (slip_ukf_out_t *)outs + i); break;
        case SLIP_BINDING_SMO: s = slip_smo_step((slip_smo_t *)est, ui, zi, mi, dt, (slip_smo_out_t *)outs + i); break;
        default: s = slip_mhe_step((slip_mhe_t *)est, ui, zi, mi, dt, (slip_mhe_out_t *)outs + i); break;
        }
        if (ns != NULL) {
            ns[i] = slip_binding_now_ns() - t0;
        }
        status[i] = (int32_t)s;
        if (!slip_status_is_error(s)) {
            t_last = t[i + 1];
        } else if (!keep_going || s == SLIP_ERR_ARGUMENT || s == SLIP_ERR_NONFINITE || s == SLIP_ERR_RANGE) {
            return i + 1;
        }
    }
    return n;
}
