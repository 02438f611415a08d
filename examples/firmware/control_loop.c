/*
 * The README's fixed-rate loop ("Deploying to a controller") with the EKF and the SMO, as a program of
 * its own (control_loop.elf on the board, control_loop on the host): what a controller that runs these
 * two estimators links in, the figure scripts/arm_costs.py reports as the EKF + SMO flash. The sensors
 * are the embedded scenario (scenario.h) and the timer interrupt is a loop over its samples.
 *
 * Prints the last estimate of each estimator as main.c does (fw_print.h),
 * so tests/test_firmware.py can check it against the full firmware; exit code 0 when every init and
 * step succeeded, else 1.
 */
#include <stdio.h>
#include <string.h>

#include "fw_platform.h"
#include "fw_print.h"
#include "scenario.h"
#include "slipest/slipest.h"

/* The vehicle: its model's structure hash and parameters (here the embedded scenario's; on a real
 * controller the values of the vehicle file, e.g. written by the build from it) */
#define vehicle_spec_hash fw_scenario_spec_hash
#define vehicle_params fw_scenario_params

static int sample;   /* the sample the "sensors" read */
static int failures; /* rejected inits and steps */

static void wheel_speeds(slip_real_t u[2]) /* rad/s, left and right */
{
    memcpy(u, &fw_scenario_u[sample * 2], 2 * sizeof u[0]);
}

static void gnss_pose(slip_real_t z[3], uint8_t mask[3]) /* x, y, heading; mask 0: no fix */
{
    memcpy(z, &fw_scenario_z[sample * 3], 3 * sizeof z[0]);
    memcpy(mask, &fw_scenario_mask[sample * 3], 3);
}

/* ---- the README's example ---------------------------------------------------------------------- */
static slip_ekf_t ekf; /* caller-owned, scratch inside, no malloc */
static slip_smo_t smo;
static slip_ekf_out_t ekf_out;
static slip_smo_out_t smo_out;

static void slip_task_init(slip_real_t period)
{
    const slip_model_t *m = slip_find_model("skid_steer");
    slip_real_t z0[3], x0[SLIP_NX_MAX];
    uint8_t m0[3];
    slip_ekf_config_t ekf_cfg = {NULL, NULL, NULL, NULL, NULL, {0, 0, 0, 0, 0}}; /* the model's default tuning */
    slip_smo_config_t smo_cfg;
    gnss_pose(z0, m0);
    /* the C must be generated from the vehicle's model structure; its parameters are passed at run time */
    if (m == NULL || slip_model_check_hash(m, vehicle_spec_hash) != SLIP_OK
        || slip_initial_state(m, z0, m0, x0) != SLIP_OK) { /* pose copied, slips 0 */
        ++failures;
        return;
    }
    ekf_cfg.x0 = x0;
    ekf_cfg.params = vehicle_params;
    failures += slip_ekf_init(&ekf, m, &ekf_cfg) != SLIP_OK;
    failures += slip_smo_default_config(m, &smo_cfg) != SLIP_OK; /* the generated gains and cut-off */
    smo_cfg.x0 = x0;
    smo_cfg.dt = period; /* the filter is designed for the loop period here, not in the interrupt */
    smo_cfg.params = vehicle_params;
    failures += slip_smo_init(&smo, m, &smo_cfg) != SLIP_OK;
    failures += slip_smo_reset(&smo, x0, z0, m0) != SLIP_OK; /* seeds the SMO's measured rates */
}

static void timer_irq(slip_real_t dt) /* every period */
{
    slip_real_t u[2], z[3];
    uint8_t mask[3];
    wheel_speeds(u);
    gnss_pose(z, mask);
    failures += slip_status_is_error(slip_ekf_step(&ekf, u, z, mask, dt, &ekf_out));
    failures += slip_status_is_error(slip_smo_step(&smo, u, z, mask, dt, &smo_out));
    /* publish out.x[3], out.x[4], out.x[5]: i_l, i_r, alpha; out.warnings: slip held, ... */
}
/* ------------------------------------------------------------------------------------------------ */

int main(void)
{
    slip_task_init((slip_real_t)(fw_scenario_t[1] - fw_scenario_t[0]));
    for (sample = 1; failures == 0 && sample < fw_scenario_k; ++sample) {
        timer_irq((slip_real_t)(fw_scenario_t[sample] - fw_scenario_t[sample - 1]));
    }
    --sample;
    if (failures == 0) {
        fw_print_state("ekf", sample, (int)ekf_out.warnings, slip_ekf_state(&ekf), 6); /* skid_steer: 6 states */
        fw_print_state("smo", sample, (int)smo_out.warnings, slip_smo_state(&smo), 6);
    }
    printf("control_loop: %d samples, %d failures\n", sample + 1, failures);
    fw_exit(failures == 0 ? 0 : 1);
    return 0;
}
