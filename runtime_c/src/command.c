/* Commanded wheel speeds: the actual speed through a first-order motor lag (slipest.models.command). */
#include "internal.h"

#if SLIP_REAL_IS_FLOAT
#include "slip_motor_lag_f.h"
#define SLIP_MOTOR_LAG slip_motor_lag_f
#if slip_motor_lag_f_SZ_IW != 0 || slip_motor_lag_f_SZ_W != 0
#error "slip_motor_lag_f needs work arrays: pass them in slip_command_lag_step"
#endif
#else
#include "slip_motor_lag_d.h"
#define SLIP_MOTOR_LAG slip_motor_lag_d
#if slip_motor_lag_d_SZ_IW != 0 || slip_motor_lag_d_SZ_W != 0
#error "slip_motor_lag_d needs work arrays: pass them in slip_command_lag_step"
#endif
#endif

slip_status_t slip_command_lag_init(slip_command_lag_t *lag, int32_t n, const slip_real_t *tau)
{
    int32_t i;
    if (lag == NULL || tau == NULL || n < 1 || n > SLIP_NU_MAX) {
        return SLIP_ERR_ARGUMENT;
    }
    for (i = 0; i < n; ++i) {
        /* 0: an encoder; else (0, SLIP_MOTOR_LAG_TAU_MAX] (NaN fails both tests) */
        if (!(tau[i] == 0 || (tau[i] > 0 && tau[i] <= (slip_real_t)SLIP_MOTOR_LAG_TAU_MAX))) {
            return SLIP_ERR_RANGE;
        }
    }
    memset(lag, 0, sizeof *lag);
    lag->n = n;
    for (i = 0; i < n; ++i) {
        lag->tau[i] = tau[i];
    }
    return SLIP_OK;
}

slip_status_t slip_command_lag_step(slip_command_lag_t *lag, const slip_real_t *u, slip_real_t dt,
                                    slip_real_t *u_actual)
{
    slip_real_t w_next[SLIP_NU_MAX], mean[SLIP_NU_MAX];
    const slip_real_t *arg[4];
    slip_real_t *res[2];
    int32_t i;
    if (lag == NULL || u == NULL || u_actual == NULL || lag->n < 1 || lag->n > SLIP_NU_MAX) {
        return SLIP_ERR_ARGUMENT;
    }
    if (!slip_all_finite(u, lag->n)) {
        return SLIP_ERR_NONFINITE;
    }
    if (!lag->started) {
        for (i = 0; i < lag->n; ++i) {
            lag->w[i] = lag->cmd[i] = u_actual[i] = u[i];   /* steady state */
        }
        lag->started = 1;
        return SLIP_OK;
    }
    for (i = 0; i < lag->n; ++i) {   /* dt matters to a commanded input only (encoders: the estimator checks it) */
        if (lag->tau[i] > 0 && !(dt > 0 && dt <= (slip_real_t)SLIP_MOTOR_LAG_DT_MAX)) {
            return SLIP_ERR_RANGE;
        }
    }
    for (i = 0; i < lag->n; ++i) {
        w_next[i] = mean[i] = u[i];
        if (lag->tau[i] > 0) {
            arg[0] = &lag->w[i];
            arg[1] = &lag->cmd[i];
            arg[2] = &dt;
            arg[3] = &lag->tau[i];
            res[0] = &w_next[i];
            res[1] = &mean[i];
            SLIP_MOTOR_LAG(arg, res, NULL, NULL, 0);   /* no work arrays (SZ_IW, SZ_W 0: checked above) */
        }
    }
    for (i = 0; i < lag->n; ++i) {
        lag->w[i] = w_next[i];
        lag->cmd[i] = u[i];
        u_actual[i] = mean[i];
    }
    return SLIP_OK;
}
