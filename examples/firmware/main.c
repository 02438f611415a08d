/*
 * slipest firmware example: the embedded scenario (scenario.h) through the EKF, the SMO and the MHE of
 * the slipest C runtime, one estimator after the other, printing every estimate. The MHE runs when the
 * model has one compiled in (CMakeLists.txt: FW_MHE_WINDOW, its window N), else it is skipped.
 *
 * Output (stdout: semihosting on the board), one line per step:
 *   <est> <k> <status> <x_0> ... <x_nx-1> | <bits of x_0> ... <bits of x_nx-1>
 * est: ekf, smo or mhe; k: sample (0 = the initial state); status: the warning bits of the step, or the
 * negative error code of a rejected step; x_i: %.9g (float) or %.17g (double); bits: the IEEE-754 bits
 * in hex (8 digits float, 16 double), so a comparison is exact. Then "sizeof", "mhe iterations", "stack"
 * and "done" lines.
 * Exit code: 0 when every init and step succeeded, 1 otherwise (a fault exits 3 from the fault handler).
 *
 * Every step runs between slip_marker_begin() and slip_marker_end() (scripts/arm_costs.py counts the
 * instructions between them) and with the stack painted before it (the high-water mark of one step).
 */
#include <stdio.h>
#include <string.h>

#include "fw_platform.h"
#include "fw_print.h"
#include "scenario.h"
#include "slipest/slipest.h"

enum { EST_EKF = 0, EST_SMO = 1, EST_MHE = 2, EST_COUNT = 3 };
static const char *const est_names[EST_COUNT] = {"ekf", "smo", "mhe"};

/* Which estimator the current marker pair belongs to: EST_EKF 0, EST_SMO 1, EST_MHE 2 (read by
 * scripts/arm_costs.py). */
volatile uint32_t fw_marker_tag;

/* Caller-owned estimator structs and outputs: static, not on the stack. */
static slip_ekf_t ekf;
static slip_smo_t smo;
static slip_mhe_t mhe;
static slip_ekf_out_t ekf_out;
static slip_smo_out_t smo_out;
static slip_mhe_out_t mhe_out;
static uint32_t stack_max[EST_COUNT];
/* MHE Gauss-Newton iterations over the accepted steps, their maximum, and the steps that fell back */
static long mhe_iter_sum, mhe_iter_max, mhe_fallbacks;

static void print_state(const char *tag, int k, int status, const slip_real_t *x, int nx)
{
    if (!fw_options.quiet) {
        fw_print_state(tag, k, status, x, nx);
    }
}

static slip_status_t step_measured(int est, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                                   slip_real_t dt)
{
    slip_status_t s;
    uint32_t used;
    fw_marker_tag = (uint32_t)est;
    fw_stack_paint();
    slip_marker_begin();
    if (est == EST_EKF) {
        s = slip_ekf_step(&ekf, u, z, mask, dt, &ekf_out);
    } else if (est == EST_SMO) {
        s = slip_smo_step(&smo, u, z, mask, dt, &smo_out);
    } else {
        s = slip_mhe_step(&mhe, u, z, mask, dt, &mhe_out);
    }
    slip_marker_end();
    used = fw_stack_used();
    if (used > stack_max[est]) {
        stack_max[est] = used;
    }
    return s;
}

static const slip_real_t *est_state(int est)
{
    return est == EST_EKF ? slip_ekf_state(&ekf) : est == EST_SMO ? slip_smo_state(&smo) : slip_mhe_state(&mhe);
}

/* Runs estimator est over the scenario; returns the number of failed inits / rejected steps. */
/* The MHE's real-time budget: at most FW_MHE_MAX_ITER Gauss-Newton iterations per step (then the EKF
 * estimate is reported with SLIP_WARN_NOT_CONVERGED), which bounds the worst step (~55k instructions an
 * iteration at N = 10 on the M4F float build: 3 fit the 200k of a 100 Hz loop at 100 MHz with 80% left).
 * The tolerance is the descriptor's (FW_MHE_TOL 0): the float descriptor's is MHEOptions.float_tol,
 * above the float resolution of the Gauss-Newton step (the double default is not reached in float:
 * 20-50% of the steps would run out of iterations; scripts/mhe_float.py, scripts/outage_runs.py). */
#ifndef FW_MHE_MAX_ITER
#define FW_MHE_MAX_ITER 3
#endif
#ifndef FW_MHE_RTI
#define FW_MHE_RTI 0
#endif
#ifndef FW_MHE_TOL
#define FW_MHE_TOL 0.0 /* 0: the descriptor's default (mhe_defaults->tol) */
#endif

static int run(const slip_model_t *m, int est)
{
    const int nu = fw_scenario_nu, nz = fw_scenario_nz;
    int k, n = fw_scenario_k, failures = 0;
    slip_real_t x0[SLIP_NX_MAX];
    slip_status_t s;
    const slip_real_t *x;

    if (fw_options.max_steps != 0u && (uint32_t)n > fw_options.max_steps + 1u) {
        n = (int)fw_options.max_steps + 1;
    }
    /* row 0: initial state from the first measurement (measured states copied, slips 0) */
    s = slip_initial_state(m, &fw_scenario_z[0], &fw_scenario_mask[0], x0);
    if (s == SLIP_OK && est == EST_EKF) {
        slip_ekf_config_t cfg = {NULL, NULL, NULL, NULL, NULL, {0, 0, 0, 0, 0}}; /* the model's default tuning */
        cfg.x0 = x0;
        cfg.params = fw_scenario_params; /* the vehicle's */
        s = slip_ekf_init(&ekf, m, &cfg);
    } else if (s == SLIP_OK && est == EST_MHE) {
        slip_mhe_config_t cfg;
        memset(&cfg, 0, sizeof cfg); /* the model's default tuning and the generated MHE constants */
        cfg.x0 = x0;
        cfg.max_iter = FW_MHE_MAX_ITER;
        cfg.tol = FW_MHE_TOL;
        cfg.params = fw_scenario_params;
        cfg.N = slip_mhe_horizon_max(); /* the window the build's buffers hold (CMakeLists.txt: FW_MHE_WINDOW) */
        cfg.rti = FW_MHE_RTI ? 1 : -1;
        s = slip_mhe_init(&mhe, m, &cfg);
    } else if (s == SLIP_OK) {
        slip_smo_config_t cfg;
        s = slip_smo_default_config(m, &cfg); /* the generated gains and cut-off */
        if (s == SLIP_OK) {
            cfg.x0 = x0;
            cfg.dt = (slip_real_t)(fw_scenario_t[1] - fw_scenario_t[0]); /* the loop period: filter designed in init */
            cfg.params = fw_scenario_params;
            s = slip_smo_init(&smo, m, &cfg);
        }
        if (s == SLIP_OK) {
            s = slip_smo_reset(&smo, x0, &fw_scenario_z[0], &fw_scenario_mask[0]);
        }
    }
    if (s != SLIP_OK) {
        if (!fw_options.quiet) {
            printf("error %s init: %s\n", est_names[est], slip_status_name(s));
        }
        return 1;
    }
    x = est_state(est);
    print_state(est_names[est], 0, 0, x, m->nx);
    for (k = 1; k < n; ++k) {
        const slip_real_t dt = (slip_real_t)(fw_scenario_t[k] - fw_scenario_t[k - 1]);
        uint32_t warnings;
        s = step_measured(est, &fw_scenario_u[k * nu], &fw_scenario_z[k * nz], &fw_scenario_mask[k * nz], dt);
        warnings = est == EST_EKF ? ekf_out.warnings : est == EST_SMO ? smo_out.warnings : mhe_out.warnings;
        if (slip_status_is_error(s)) {
            ++failures;
        } else if (est == EST_MHE) {
            mhe_iter_sum += (long)mhe_out.iterations;
            mhe_iter_max = mhe_out.iterations > mhe_iter_max ? (long)mhe_out.iterations : mhe_iter_max;
            mhe_fallbacks += mhe_out.converged ? 0 : 1;
        }
        x = est_state(est);
        print_state(est_names[est], k, slip_status_is_error(s) ? (int)s : (int)warnings, x, m->nx);
    }
    return failures;
}

int main(void)
{
    const slip_model_t *m = slip_find_model(fw_scenario_model);
    int est, failures = 0, n_est;

    if (fw_options.fault_test) {
        fw_trigger_fault();
    }
    if (!fw_options.quiet) {
        printf("# slipest firmware: %s, %s build, model %s, scenario %s, %d samples\n", fw_board(),
               SLIP_REAL_IS_FLOAT ? "float" : "double", fw_scenario_model, fw_scenario_name, fw_scenario_k);
    }
    if (m == NULL || m->nu != fw_scenario_nu || m->nz != fw_scenario_nz || m->n_params != fw_scenario_n_params) {
        if (!fw_options.quiet) {
            printf("error: model %s is not compiled in or its sizes differ from the scenario's\n", fw_scenario_model);
        }
        return 1;
    }
    if (slip_model_check_hash(m, fw_scenario_spec_hash) != SLIP_OK) {
        if (!fw_options.quiet) {
            printf("error: model %s: the compiled C has structure hash %s, the scenario's model %s: regenerate\n",
                   fw_scenario_model, m->spec_hash, fw_scenario_spec_hash);
        }
        return 1;
    }
    /* the MHE when compiled in (CMakeLists.txt: FW_MHE_WINDOW > 0); without it, EKF and SMO only */
    n_est = slip_mhe_horizon(m) > 0 ? EST_COUNT : EST_MHE;
    if (!fw_options.quiet) {
        printf("sizeof slip_ekf_t %u slip_ekf_out_t %u slip_smo_t %u slip_smo_out_t %u slip_mhe_t %u "
               "slip_mhe_out_t %u\n",
               (unsigned)sizeof(slip_ekf_t), (unsigned)sizeof(slip_ekf_out_t), (unsigned)sizeof(slip_smo_t),
               (unsigned)sizeof(slip_smo_out_t), (unsigned)sizeof(slip_mhe_t), (unsigned)sizeof(slip_mhe_out_t));
        printf("mhe window N %d%s\n", n_est == EST_COUNT ? (int)slip_mhe_horizon_max() : 0,
               n_est == EST_COUNT && FW_MHE_RTI ? " rti" : "");
    }
    for (est = 0; est < n_est; ++est) {
        failures += run(m, est);
    }
    if (!fw_options.quiet) {
        if (n_est == EST_COUNT) {
            printf("mhe iterations sum %ld max %ld fallbacks %ld\n", mhe_iter_sum, mhe_iter_max, mhe_fallbacks);
        }
        printf("stack ekf %u smo %u", (unsigned)stack_max[EST_EKF], (unsigned)stack_max[EST_SMO]);
        if (n_est == EST_COUNT) {
            printf(" mhe %u", (unsigned)stack_max[EST_MHE]);
        }
        printf("\ndone failures %d\n", failures);
    }
    return failures == 0 ? 0 : 1;
}
