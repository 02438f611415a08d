/*
 * slipest generated code: DO NOT EDIT (regenerate instead; edits are lost).
 *
 * model:      skid_steer_gyro_doppler (slipest.models.skid_steer.SkidSteerGyroDoppler)
 * parameters: r [m], b [m], min_wheel_speed [rad/s], velocity_x [m], velocity_y [m] (run-time input p)
 * spec hash:  f82b63a8279e82f2 (structure)
 * estimator:  descriptor of ekf, ukf, smo, mhe
 * precision:  double (casadi_real double, casadi_int int32_t)
 * generator:  slipest.codegen, casadi 3.8.2
 * regenerate: slipest codegen --model skid_steer_gyro_doppler   (--out DIR for another folder than generated/)
 * defaults:   r=0.15, b=0.5, min_wheel_speed=0.05, velocity_x=0.0, velocity_y=0.0
 */

#include <math.h>
#include <stddef.h>

#include "slip_skid_steer_gyro_doppler_model.h"
#if SLIPEST_WITH_EKF
#include "slip_skid_steer_gyro_doppler_ekf_d.h"
#endif
#if SLIPEST_WITH_UKF
#include "slip_skid_steer_gyro_doppler_ukf_d.h"
#endif
#if SLIPEST_WITH_SMO
#include "slip_skid_steer_gyro_doppler_smo_d.h"
#endif
#if SLIPEST_WITH_MHE
#include "slip_skid_steer_gyro_doppler_mhe_d.h"
#endif

static const char *const slip_skid_steer_gyro_doppler_d_state_names[7] = {"X", "Y", "phi", "i_l", "i_r", "alpha", "b_g"};
static const char *const slip_skid_steer_gyro_doppler_d_input_names[2] = {"w_l", "w_r"};
static const char *const slip_skid_steer_gyro_doppler_d_measurement_names[6] = {"X", "Y", "phi", "yaw_rate", "v_e", "v_n"};
static const char *const slip_skid_steer_gyro_doppler_d_param_names[5] = {"r", "b", "min_wheel_speed", "velocity_x", "velocity_y"};
static const char *const slip_skid_steer_gyro_doppler_d_param_units[5] = {"m", "m", "rad/s", "m", "m"};
static const double slip_skid_steer_gyro_doppler_d_param_default[5] = {0.15, 0.5, 0.05, 0.0, 0.0};
static const int32_t slip_skid_steer_gyro_doppler_d_slip_index[3] = {3, 4, 5};
static const uint8_t slip_skid_steer_gyro_doppler_d_angle_state_mask[7] = {0, 0, 1, 0, 0, 0, 0};
static const uint8_t slip_skid_steer_gyro_doppler_d_angle_measurement_mask[6] = {0, 0, 1, 0, 0, 0};
static const int32_t slip_skid_steer_gyro_doppler_d_translation_measurement[7] = {0, 1, -1, -1, -1, -1, -1};
static const double slip_skid_steer_gyro_doppler_d_state_lower[7] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL, -1.0, -1.0, -1.0, -HUGE_VAL};
static const double slip_skid_steer_gyro_doppler_d_state_upper[7] = {HUGE_VAL, HUGE_VAL, HUGE_VAL, 0.95, 0.95, 1.0, HUGE_VAL};
static const double slip_skid_steer_gyro_doppler_d_input_lower[2] = {-500.0, -500.0};
static const double slip_skid_steer_gyro_doppler_d_input_upper[2] = {500.0, 500.0};
static const double slip_skid_steer_gyro_doppler_d_measurement_lower[6] = {-10000000.0, -10000000.0, -25.132741228718345, -1000000000.0, -1000000000.0, -1000000000.0};
static const double slip_skid_steer_gyro_doppler_d_measurement_upper[6] = {10000000.0, 10000000.0, 25.132741228718345, 1000000000.0, 1000000000.0, 1000000000.0};
static const double slip_skid_steer_gyro_doppler_d_state_range_lower[7] = {-10000000.0, -10000000.0, -25.132741228718345, -1.0, -1.0, -1.0, -1000000000.0};
static const double slip_skid_steer_gyro_doppler_d_state_range_upper[7] = {10000000.0, 10000000.0, 25.132741228718345, 0.95, 0.95, 1.0, 1000000000.0};
static const double slip_skid_steer_gyro_doppler_d_param_lower[5] = {0.001, 0.01, 0.0, -1000000000.0, -1000000000.0};
static const double slip_skid_steer_gyro_doppler_d_param_upper[5] = {10.0, 100.0, 100.0, 1000000000.0, 1000000000.0};
static const double slip_skid_steer_gyro_doppler_d_q[7] = {1e-06, 1e-06, 1e-06, 0.010000000000000002, 0.010000000000000002, 0.0025000000000000005, 4e-08};
static const double slip_skid_steer_gyro_doppler_d_r[6] = {0.0004, 0.0004, 0.0001, 0.0001, 0.0025000000000000005, 0.0025000000000000005};
static const double slip_skid_steer_gyro_doppler_d_p0[49] = {0.0004, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0004, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.09, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.09, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.04000000000000001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0001};

#if SLIPEST_WITH_EKF
static const char *const slip_skid_steer_gyro_doppler_d_ekf_step_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_ekf_step_name_out[7] = {"x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot"};
static const int32_t slip_skid_steer_gyro_doppler_d_ekf_step_numel_in[9] = {7, 49, 2, 6, 6, 1, 7, 6, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_ekf_step_numel_out[7] = {7, 49, 49, 6, 1, 7, 1};
#endif
#if SLIPEST_WITH_EKF
static const char *const slip_skid_steer_gyro_doppler_d_ekf_gate_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_ekf_gate_name_out[1] = {"group_nis"};
static const int32_t slip_skid_steer_gyro_doppler_d_ekf_gate_numel_in[9] = {7, 49, 2, 6, 6, 1, 7, 6, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_ekf_gate_numel_out[1] = {4};
#endif
#if SLIPEST_WITH_UKF
static const char *const slip_skid_steer_gyro_doppler_d_ukf_step_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_ukf_step_name_out[7] = {"x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot"};
static const int32_t slip_skid_steer_gyro_doppler_d_ukf_step_numel_in[9] = {7, 49, 2, 6, 6, 1, 7, 6, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_ukf_step_numel_out[7] = {7, 49, 49, 6, 1, 7, 1};
#endif
#if SLIPEST_WITH_UKF
static const char *const slip_skid_steer_gyro_doppler_d_ukf_gate_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_ukf_gate_name_out[1] = {"group_nis"};
static const int32_t slip_skid_steer_gyro_doppler_d_ukf_gate_numel_in[9] = {7, 49, 2, 6, 6, 1, 7, 6, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_ukf_gate_numel_out[1] = {4};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_skid_steer_gyro_doppler_d_smo_init_name_in[4] = {"x0", "z0", "m0", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_smo_init_name_out[1] = {"xo"};
static const int32_t slip_skid_steer_gyro_doppler_d_smo_init_numel_in[4] = {7, 6, 6, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_smo_init_numel_out[1] = {32};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_skid_steer_gyro_doppler_d_smo_step_name_in[8] = {"xo", "u", "z", "mask", "dt", "gains", "lpf", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_smo_step_name_out[9] = {"xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq", "model_observable"};
static const int32_t slip_skid_steer_gyro_doppler_d_smo_step_numel_in[8] = {32, 2, 6, 6, 1, 4, 6, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_smo_step_numel_out[9] = {32, 7, 3, 7, 3, 3, 3, 6, 7};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_skid_steer_gyro_doppler_d_smo_gate_name_in[10] = {"x", "u", "z", "mask", "dt", "var", "age", "gains", "r", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_smo_gate_name_out[2] = {"group_nis", "channel_nis"};
static const int32_t slip_skid_steer_gyro_doppler_d_smo_gate_numel_in[10] = {7, 2, 6, 6, 1, 3, 3, 4, 6, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_smo_gate_numel_out[2] = {4, 3};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_gyro_doppler_d_mhe_arrival_name_in[3] = {"x0", "xbar", "Lbar"};
static const char *const slip_skid_steer_gyro_doppler_d_mhe_arrival_name_out[3] = {"cost", "g", "H"};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_arrival_numel_in[3] = {7, 7, 49};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_arrival_numel_out[3] = {1, 7, 49};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_gyro_doppler_d_mhe_stage_name_in[12] = {"x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p", "g_acc"};
static const char *const slip_skid_steer_gyro_doppler_d_mhe_stage_name_out[6] = {"cost", "g_prev", "g", "H_pp", "H_pc", "H_cc"};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_stage_numel_in[12] = {7, 7, 2, 1, 6, 6, 1, 7, 7, 6, 5, 7};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_stage_numel_out[6] = {1, 7, 7, 49, 49, 49};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_gyro_doppler_d_mhe_arrival_cost_name_in[3] = {"x0", "xbar", "Lbar"};
static const char *const slip_skid_steer_gyro_doppler_d_mhe_arrival_cost_name_out[1] = {"cost"};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_arrival_cost_numel_in[3] = {7, 7, 49};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_arrival_cost_numel_out[1] = {1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_gyro_doppler_d_mhe_stage_cost_name_in[11] = {"x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_mhe_stage_cost_name_out[1] = {"cost"};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_stage_cost_numel_in[11] = {7, 7, 2, 1, 6, 6, 1, 7, 7, 6, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_stage_cost_numel_out[1] = {1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_gyro_doppler_d_mhe_factor0_name_in[3] = {"Hc", "Hp", "b"};
static const char *const slip_skid_steer_gyro_doppler_d_mhe_factor0_name_out[4] = {"L", "y", "inv", "min_pivot"};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_factor0_numel_in[3] = {49, 49, 7};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_factor0_numel_out[4] = {49, 7, 7, 1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_gyro_doppler_d_mhe_factor_name_in[7] = {"Hc", "Hp", "He", "Lp", "invp", "b", "yp"};
static const char *const slip_skid_steer_gyro_doppler_d_mhe_factor_name_out[5] = {"L", "Ct", "y", "inv", "min_pivot"};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_factor_numel_in[7] = {49, 49, 49, 49, 7, 7, 7};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_factor_numel_out[5] = {49, 49, 7, 7, 1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_gyro_doppler_d_mhe_back_name_in[5] = {"L", "inv", "Ct", "y", "dn"};
static const char *const slip_skid_steer_gyro_doppler_d_mhe_back_name_out[1] = {"d"};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_back_numel_in[5] = {49, 7, 49, 7, 7};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_back_numel_out[1] = {7};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_gyro_doppler_d_mhe_predict_name_in[4] = {"x", "u", "dt", "p"};
static const char *const slip_skid_steer_gyro_doppler_d_mhe_predict_name_out[1] = {"x_next"};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_predict_numel_in[4] = {7, 2, 1, 5};
static const int32_t slip_skid_steer_gyro_doppler_d_mhe_predict_numel_out[1] = {7};
#endif

/* Position of each function in slip_skid_steer_gyro_doppler_d_functions (with the estimators left in) */
enum slip_skid_steer_gyro_doppler_d_function_index {
#if SLIPEST_WITH_EKF
    slip_skid_steer_gyro_doppler_d_index_ekf_step,
#endif
#if SLIPEST_WITH_EKF
    slip_skid_steer_gyro_doppler_d_index_ekf_gate,
#endif
#if SLIPEST_WITH_UKF
    slip_skid_steer_gyro_doppler_d_index_ukf_step,
#endif
#if SLIPEST_WITH_UKF
    slip_skid_steer_gyro_doppler_d_index_ukf_gate,
#endif
#if SLIPEST_WITH_SMO
    slip_skid_steer_gyro_doppler_d_index_smo_init,
#endif
#if SLIPEST_WITH_SMO
    slip_skid_steer_gyro_doppler_d_index_smo_step,
#endif
#if SLIPEST_WITH_SMO
    slip_skid_steer_gyro_doppler_d_index_smo_gate,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_gyro_doppler_d_index_mhe_arrival,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_gyro_doppler_d_index_mhe_stage,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_gyro_doppler_d_index_mhe_arrival_cost,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_gyro_doppler_d_index_mhe_stage_cost,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_gyro_doppler_d_index_mhe_factor0,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_gyro_doppler_d_index_mhe_factor,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_gyro_doppler_d_index_mhe_back,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_gyro_doppler_d_index_mhe_predict,
#endif
    slip_skid_steer_gyro_doppler_d_n_functions
};

/* The functions, then a zero entry (so the array is never empty) */
static const slip_function_d_t slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_n_functions + 1] = {
#if SLIPEST_WITH_EKF
    {"ekf_step", "ekf", "slip_skid_steer_gyro_doppler_ekf_step_d", slip_skid_steer_gyro_doppler_ekf_step_d,
     9, 7, slip_skid_steer_gyro_doppler_d_ekf_step_name_in, slip_skid_steer_gyro_doppler_d_ekf_step_name_out, slip_skid_steer_gyro_doppler_d_ekf_step_numel_in, slip_skid_steer_gyro_doppler_d_ekf_step_numel_out,
     9, 7, 0, 0},
#endif
#if SLIPEST_WITH_EKF
    {"ekf_gate", "ekf", "slip_skid_steer_gyro_doppler_ekf_gate_d", slip_skid_steer_gyro_doppler_ekf_gate_d,
     9, 1, slip_skid_steer_gyro_doppler_d_ekf_gate_name_in, slip_skid_steer_gyro_doppler_d_ekf_gate_name_out, slip_skid_steer_gyro_doppler_d_ekf_gate_numel_in, slip_skid_steer_gyro_doppler_d_ekf_gate_numel_out,
     9, 1, 0, 0},
#endif
#if SLIPEST_WITH_UKF
    {"ukf_step", "ukf", "slip_skid_steer_gyro_doppler_ukf_step_d", slip_skid_steer_gyro_doppler_ukf_step_d,
     9, 7, slip_skid_steer_gyro_doppler_d_ukf_step_name_in, slip_skid_steer_gyro_doppler_d_ukf_step_name_out, slip_skid_steer_gyro_doppler_d_ukf_step_numel_in, slip_skid_steer_gyro_doppler_d_ukf_step_numel_out,
     9, 7, 0, 0},
#endif
#if SLIPEST_WITH_UKF
    {"ukf_gate", "ukf", "slip_skid_steer_gyro_doppler_ukf_gate_d", slip_skid_steer_gyro_doppler_ukf_gate_d,
     9, 1, slip_skid_steer_gyro_doppler_d_ukf_gate_name_in, slip_skid_steer_gyro_doppler_d_ukf_gate_name_out, slip_skid_steer_gyro_doppler_d_ukf_gate_numel_in, slip_skid_steer_gyro_doppler_d_ukf_gate_numel_out,
     9, 1, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_init", "smo", "slip_skid_steer_gyro_doppler_smo_init_d", slip_skid_steer_gyro_doppler_smo_init_d,
     4, 1, slip_skid_steer_gyro_doppler_d_smo_init_name_in, slip_skid_steer_gyro_doppler_d_smo_init_name_out, slip_skid_steer_gyro_doppler_d_smo_init_numel_in, slip_skid_steer_gyro_doppler_d_smo_init_numel_out,
     4, 1, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_step", "smo", "slip_skid_steer_gyro_doppler_smo_step_d", slip_skid_steer_gyro_doppler_smo_step_d,
     8, 9, slip_skid_steer_gyro_doppler_d_smo_step_name_in, slip_skid_steer_gyro_doppler_d_smo_step_name_out, slip_skid_steer_gyro_doppler_d_smo_step_numel_in, slip_skid_steer_gyro_doppler_d_smo_step_numel_out,
     8, 9, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_gate", "smo", "slip_skid_steer_gyro_doppler_smo_gate_d", slip_skid_steer_gyro_doppler_smo_gate_d,
     10, 2, slip_skid_steer_gyro_doppler_d_smo_gate_name_in, slip_skid_steer_gyro_doppler_d_smo_gate_name_out, slip_skid_steer_gyro_doppler_d_smo_gate_numel_in, slip_skid_steer_gyro_doppler_d_smo_gate_numel_out,
     10, 2, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_arrival", "mhe", "slip_skid_steer_gyro_doppler_mhe_arrival_d", slip_skid_steer_gyro_doppler_mhe_arrival_d,
     3, 3, slip_skid_steer_gyro_doppler_d_mhe_arrival_name_in, slip_skid_steer_gyro_doppler_d_mhe_arrival_name_out, slip_skid_steer_gyro_doppler_d_mhe_arrival_numel_in, slip_skid_steer_gyro_doppler_d_mhe_arrival_numel_out,
     3, 3, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_stage", "mhe", "slip_skid_steer_gyro_doppler_mhe_stage_d", slip_skid_steer_gyro_doppler_mhe_stage_d,
     12, 6, slip_skid_steer_gyro_doppler_d_mhe_stage_name_in, slip_skid_steer_gyro_doppler_d_mhe_stage_name_out, slip_skid_steer_gyro_doppler_d_mhe_stage_numel_in, slip_skid_steer_gyro_doppler_d_mhe_stage_numel_out,
     12, 6, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_arrival_cost", "mhe", "slip_skid_steer_gyro_doppler_mhe_arrival_cost_d", slip_skid_steer_gyro_doppler_mhe_arrival_cost_d,
     3, 1, slip_skid_steer_gyro_doppler_d_mhe_arrival_cost_name_in, slip_skid_steer_gyro_doppler_d_mhe_arrival_cost_name_out, slip_skid_steer_gyro_doppler_d_mhe_arrival_cost_numel_in, slip_skid_steer_gyro_doppler_d_mhe_arrival_cost_numel_out,
     3, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_stage_cost", "mhe", "slip_skid_steer_gyro_doppler_mhe_stage_cost_d", slip_skid_steer_gyro_doppler_mhe_stage_cost_d,
     11, 1, slip_skid_steer_gyro_doppler_d_mhe_stage_cost_name_in, slip_skid_steer_gyro_doppler_d_mhe_stage_cost_name_out, slip_skid_steer_gyro_doppler_d_mhe_stage_cost_numel_in, slip_skid_steer_gyro_doppler_d_mhe_stage_cost_numel_out,
     11, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_factor0", "mhe", "slip_skid_steer_gyro_doppler_mhe_factor0_d", slip_skid_steer_gyro_doppler_mhe_factor0_d,
     3, 4, slip_skid_steer_gyro_doppler_d_mhe_factor0_name_in, slip_skid_steer_gyro_doppler_d_mhe_factor0_name_out, slip_skid_steer_gyro_doppler_d_mhe_factor0_numel_in, slip_skid_steer_gyro_doppler_d_mhe_factor0_numel_out,
     3, 4, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_factor", "mhe", "slip_skid_steer_gyro_doppler_mhe_factor_d", slip_skid_steer_gyro_doppler_mhe_factor_d,
     7, 5, slip_skid_steer_gyro_doppler_d_mhe_factor_name_in, slip_skid_steer_gyro_doppler_d_mhe_factor_name_out, slip_skid_steer_gyro_doppler_d_mhe_factor_numel_in, slip_skid_steer_gyro_doppler_d_mhe_factor_numel_out,
     7, 5, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_back", "mhe", "slip_skid_steer_gyro_doppler_mhe_back_d", slip_skid_steer_gyro_doppler_mhe_back_d,
     5, 1, slip_skid_steer_gyro_doppler_d_mhe_back_name_in, slip_skid_steer_gyro_doppler_d_mhe_back_name_out, slip_skid_steer_gyro_doppler_d_mhe_back_numel_in, slip_skid_steer_gyro_doppler_d_mhe_back_numel_out,
     5, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_predict", "mhe", "slip_skid_steer_gyro_doppler_mhe_predict_d", slip_skid_steer_gyro_doppler_mhe_predict_d,
     4, 1, slip_skid_steer_gyro_doppler_d_mhe_predict_name_in, slip_skid_steer_gyro_doppler_d_mhe_predict_name_out, slip_skid_steer_gyro_doppler_d_mhe_predict_numel_in, slip_skid_steer_gyro_doppler_d_mhe_predict_numel_out,
     4, 1, 0, 0},
#endif
    {0}
};

#if SLIPEST_WITH_SMO
static const char *const slip_skid_steer_gyro_doppler_d_smo_defaults_gain_names[4] = {"Lv", "La", "Lw", "L2"};
static const double slip_skid_steer_gyro_doppler_d_smo_defaults_gains[4] = {2.0, 0.6, 3.5, 1.0};
static const slip_smo_defaults_d_t slip_skid_steer_gyro_doppler_d_smo_defaults = {
    .n_gains = 4,
    .gain_names = slip_skid_steer_gyro_doppler_d_smo_defaults_gain_names,
    .gains = slip_skid_steer_gyro_doppler_d_smo_defaults_gains,
    .cutoff_hz = 0.5,
    .filter_method = 0,
    .order = 2,
    .discretisation = "implicit",
    .slip_angle_channel = "lateral",
    .sin_min = 0.2,
    .feedforward = 0,
    .on_stop = "freeze",
    .min_charge = 0.0,
    .profile = "full",
    .check_period = 1.0,
};
#endif
#if SLIPEST_WITH_MHE
static const slip_mhe_defaults_d_t slip_skid_steer_gyro_doppler_d_mhe_defaults = {
    .N = 20,
    .max_iter = 10,
    .n_ls = 8,
    .tol = 1e-07,
    .q_floor = 1e-10,
    .est_factor = 0.5,
    .ls_beta = 0.5,
    .max_rate = 0.5,
    .ls_sigma = 0.0001,
    .ls_rtol = 1e-12,
    .small_step = 1e-06,
    .eps_active = 1e-06,
    .rti = 0,
};
#endif

static const int32_t slip_skid_steer_gyro_doppler_d_group[6] = {0, 0, 1, 2, 3, 3};
static const double slip_skid_steer_gyro_doppler_d_gate_threshold[2] = {10.827566170662935, 13.815510557964272};
static const slip_health_defaults_d_t slip_skid_steer_gyro_doppler_d_health_defaults = {0.999, 10, 20, 0.999, HUGE_VAL, 4, slip_skid_steer_gyro_doppler_d_group, 2, slip_skid_steer_gyro_doppler_d_gate_threshold, 3.090232306167813, 3.2905267314919255, 13.815510557964272};

const slip_model_d_t slip_skid_steer_gyro_doppler_model_d = {
    .name = "skid_steer_gyro_doppler",
    .spec_hash = SLIP_SKID_STEER_GYRO_DOPPLER_SPEC_HASH,
    .casadi_version = "3.8.2",
    .nx = SLIP_SKID_STEER_GYRO_DOPPLER_NX, .nu = SLIP_SKID_STEER_GYRO_DOPPLER_NU, .nz = SLIP_SKID_STEER_GYRO_DOPPLER_NZ,
    .state_names = slip_skid_steer_gyro_doppler_d_state_names,
    .input_names = slip_skid_steer_gyro_doppler_d_input_names,
    .measurement_names = slip_skid_steer_gyro_doppler_d_measurement_names,
    .n_params = SLIP_SKID_STEER_GYRO_DOPPLER_NP,
    .param_names = slip_skid_steer_gyro_doppler_d_param_names,
    .param_units = slip_skid_steer_gyro_doppler_d_param_units,
    .param_default = slip_skid_steer_gyro_doppler_d_param_default,
    .n_slip = SLIP_SKID_STEER_GYRO_DOPPLER_N_SLIP,
    .slip_index = slip_skid_steer_gyro_doppler_d_slip_index,
    .angle_state_mask = slip_skid_steer_gyro_doppler_d_angle_state_mask,
    .angle_measurement_mask = slip_skid_steer_gyro_doppler_d_angle_measurement_mask,
    .translation_measurement = slip_skid_steer_gyro_doppler_d_translation_measurement,
    .state_lower = slip_skid_steer_gyro_doppler_d_state_lower,
    .state_upper = slip_skid_steer_gyro_doppler_d_state_upper,
    .input_lower = slip_skid_steer_gyro_doppler_d_input_lower,
    .input_upper = slip_skid_steer_gyro_doppler_d_input_upper,
    .measurement_lower = slip_skid_steer_gyro_doppler_d_measurement_lower,
    .measurement_upper = slip_skid_steer_gyro_doppler_d_measurement_upper,
    .state_range_lower = slip_skid_steer_gyro_doppler_d_state_range_lower,
    .state_range_upper = slip_skid_steer_gyro_doppler_d_state_range_upper,
    .param_lower = slip_skid_steer_gyro_doppler_d_param_lower,
    .param_upper = slip_skid_steer_gyro_doppler_d_param_upper,
    .course_state = 2,
    .course_east = 4,
    .course_north = 5,
    .course_min_speed = 0.5,
    .dt_max = 3600.0,
    .variance_min = 1e-18,
    .variance_max = 100000000.0,
    .has_default_tuning = 1,
    .q = slip_skid_steer_gyro_doppler_d_q,
    .r = slip_skid_steer_gyro_doppler_d_r,
    .p0 = slip_skid_steer_gyro_doppler_d_p0,
    .n_functions = slip_skid_steer_gyro_doppler_d_n_functions,
    .functions = slip_skid_steer_gyro_doppler_d_functions,
#if SLIPEST_WITH_EKF
    .ekf_step = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_ekf_step],
#else
    .ekf_step = NULL,
#endif
#if SLIPEST_WITH_EKF
    .ekf_gate = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_ekf_gate],
#else
    .ekf_gate = NULL,
#endif
#if SLIPEST_WITH_UKF
    .ukf_step = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_ukf_step],
#else
    .ukf_step = NULL,
#endif
#if SLIPEST_WITH_UKF
    .ukf_gate = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_ukf_gate],
#else
    .ukf_gate = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_init = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_smo_init],
#else
    .smo_init = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_step = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_smo_step],
#else
    .smo_step = NULL,
#endif
    .smo_check = NULL,  /* not generated */
#if SLIPEST_WITH_SMO
    .smo_gate = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_smo_gate],
#else
    .smo_gate = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_arrival = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_mhe_arrival],
#else
    .mhe_arrival = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_stage = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_mhe_stage],
#else
    .mhe_stage = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_arrival_cost = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_mhe_arrival_cost],
#else
    .mhe_arrival_cost = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_stage_cost = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_mhe_stage_cost],
#else
    .mhe_stage_cost = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_factor0 = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_mhe_factor0],
#else
    .mhe_factor0 = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_factor = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_mhe_factor],
#else
    .mhe_factor = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_back = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_mhe_back],
#else
    .mhe_back = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_predict = &slip_skid_steer_gyro_doppler_d_functions[slip_skid_steer_gyro_doppler_d_index_mhe_predict],
#else
    .mhe_predict = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_defaults = &slip_skid_steer_gyro_doppler_d_smo_defaults,
#else
    .smo_defaults = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_defaults = &slip_skid_steer_gyro_doppler_d_mhe_defaults,
#else
    .mhe_defaults = NULL,
#endif
    .health_defaults = &slip_skid_steer_gyro_doppler_d_health_defaults,
};
