/*
 * slipest generated code: DO NOT EDIT (regenerate instead; edits are lost).
 *
 * model:      single_wheel (slipest.models.single_wheel.SingleWheel)
 * parameters: r [m], min_speed [m/s] (run-time input p)
 * spec hash:  8b45dade2001f072 (structure)
 * estimator:  descriptor of ekf, ukf, smo, mhe
 * precision:  double (casadi_real double, casadi_int int32_t)
 * generator:  slipest.codegen, casadi 3.8.2
 * regenerate: slipest codegen --model single_wheel   (--out DIR for another folder than generated/)
 * defaults:   r=0.099, min_speed=0.005
 */

#include <math.h>
#include <stddef.h>

#include "slip_single_wheel_model.h"
#if SLIPEST_WITH_EKF
#include "slip_single_wheel_ekf_d.h"
#endif
#if SLIPEST_WITH_UKF
#include "slip_single_wheel_ukf_d.h"
#endif
#if SLIPEST_WITH_SMO
#include "slip_single_wheel_smo_d.h"
#endif
#if SLIPEST_WITH_MHE
#include "slip_single_wheel_mhe_d.h"
#endif

static const char *const slip_single_wheel_d_state_names[5] = {"X", "Y", "theta", "i", "delta"};
static const char *const slip_single_wheel_d_input_names[2] = {"x_dot", "phi"};
static const char *const slip_single_wheel_d_measurement_names[3] = {"X", "Y", "theta"};
static const char *const slip_single_wheel_d_param_names[2] = {"r", "min_speed"};
static const char *const slip_single_wheel_d_param_units[2] = {"m", "m/s"};
static const double slip_single_wheel_d_param_default[2] = {0.099, 0.005};
static const int32_t slip_single_wheel_d_slip_index[2] = {3, 4};
static const uint8_t slip_single_wheel_d_angle_state_mask[5] = {0, 0, 0, 0, 0};
static const uint8_t slip_single_wheel_d_angle_measurement_mask[3] = {0, 0, 0};
static const int32_t slip_single_wheel_d_translation_measurement[5] = {0, 1, 2, -1, -1};
static const double slip_single_wheel_d_state_lower[5] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL, -1.0, -1.5};
static const double slip_single_wheel_d_state_upper[5] = {HUGE_VAL, HUGE_VAL, HUGE_VAL, 0.95, 1.5};
static const double slip_single_wheel_d_input_lower[2] = {-100.0, -25.132741228718345};
static const double slip_single_wheel_d_input_upper[2] = {100.0, 25.132741228718345};
static const double slip_single_wheel_d_measurement_lower[3] = {-10000000.0, -10000000.0, -10000000.0};
static const double slip_single_wheel_d_measurement_upper[3] = {10000000.0, 10000000.0, 10000000.0};
static const double slip_single_wheel_d_state_range_lower[5] = {-10000000.0, -10000000.0, -10000000.0, -1.0, -1.5};
static const double slip_single_wheel_d_state_range_upper[5] = {10000000.0, 10000000.0, 10000000.0, 0.95, 1.5};
static const double slip_single_wheel_d_param_lower[2] = {0.001, 0.0};
static const double slip_single_wheel_d_param_upper[2] = {10.0, 100.0};
static const double slip_single_wheel_d_q[5] = {1e-06, 1e-06, 1e-06, 0.0025000000000000005, 0.0025000000000000005};
static const double slip_single_wheel_d_r[3] = {4e-06, 4e-06, 0.0001};
static const double slip_single_wheel_d_p0[25] = {2.5e-05, 0.0, 0.0, 0.0, 0.0, 0.0, 2.5e-05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.09, 0.0, 0.0, 0.0, 0.0, 0.0, 0.09};

#if SLIPEST_WITH_EKF
static const char *const slip_single_wheel_d_ekf_step_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_single_wheel_d_ekf_step_name_out[7] = {"x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot"};
static const int32_t slip_single_wheel_d_ekf_step_numel_in[9] = {5, 25, 2, 3, 3, 1, 5, 3, 2};
static const int32_t slip_single_wheel_d_ekf_step_numel_out[7] = {5, 25, 25, 3, 1, 5, 1};
#endif
#if SLIPEST_WITH_EKF
static const char *const slip_single_wheel_d_ekf_gate_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_single_wheel_d_ekf_gate_name_out[1] = {"group_nis"};
static const int32_t slip_single_wheel_d_ekf_gate_numel_in[9] = {5, 25, 2, 3, 3, 1, 5, 3, 2};
static const int32_t slip_single_wheel_d_ekf_gate_numel_out[1] = {2};
#endif
#if SLIPEST_WITH_UKF
static const char *const slip_single_wheel_d_ukf_step_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_single_wheel_d_ukf_step_name_out[7] = {"x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot"};
static const int32_t slip_single_wheel_d_ukf_step_numel_in[9] = {5, 25, 2, 3, 3, 1, 5, 3, 2};
static const int32_t slip_single_wheel_d_ukf_step_numel_out[7] = {5, 25, 25, 3, 1, 5, 1};
#endif
#if SLIPEST_WITH_UKF
static const char *const slip_single_wheel_d_ukf_gate_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_single_wheel_d_ukf_gate_name_out[1] = {"group_nis"};
static const int32_t slip_single_wheel_d_ukf_gate_numel_in[9] = {5, 25, 2, 3, 3, 1, 5, 3, 2};
static const int32_t slip_single_wheel_d_ukf_gate_numel_out[1] = {2};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_single_wheel_d_smo_init_name_in[4] = {"x0", "z0", "m0", "p"};
static const char *const slip_single_wheel_d_smo_init_name_out[1] = {"xo"};
static const int32_t slip_single_wheel_d_smo_init_numel_in[4] = {5, 3, 3, 2};
static const int32_t slip_single_wheel_d_smo_init_numel_out[1] = {24};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_single_wheel_d_smo_step_name_in[8] = {"xo", "u", "z", "mask", "dt", "gains", "lpf", "p"};
static const char *const slip_single_wheel_d_smo_step_name_out[9] = {"xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq", "model_observable"};
static const int32_t slip_single_wheel_d_smo_step_numel_in[8] = {24, 2, 3, 3, 1, 3, 6, 2};
static const int32_t slip_single_wheel_d_smo_step_numel_out[9] = {24, 5, 2, 5, 2, 2, 3, 4, 5};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_single_wheel_d_smo_gate_name_in[10] = {"x", "u", "z", "mask", "dt", "var", "age", "gains", "r", "p"};
static const char *const slip_single_wheel_d_smo_gate_name_out[2] = {"group_nis", "channel_nis"};
static const int32_t slip_single_wheel_d_smo_gate_numel_in[10] = {5, 2, 3, 3, 1, 3, 3, 3, 3, 2};
static const int32_t slip_single_wheel_d_smo_gate_numel_out[2] = {2, 3};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_single_wheel_d_mhe_arrival_name_in[3] = {"x0", "xbar", "Lbar"};
static const char *const slip_single_wheel_d_mhe_arrival_name_out[3] = {"cost", "g", "H"};
static const int32_t slip_single_wheel_d_mhe_arrival_numel_in[3] = {5, 5, 25};
static const int32_t slip_single_wheel_d_mhe_arrival_numel_out[3] = {1, 5, 25};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_single_wheel_d_mhe_stage_name_in[12] = {"x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p", "g_acc"};
static const char *const slip_single_wheel_d_mhe_stage_name_out[6] = {"cost", "g_prev", "g", "H_pp", "H_pc", "H_cc"};
static const int32_t slip_single_wheel_d_mhe_stage_numel_in[12] = {5, 5, 2, 1, 3, 3, 1, 5, 5, 3, 2, 5};
static const int32_t slip_single_wheel_d_mhe_stage_numel_out[6] = {1, 5, 5, 25, 25, 25};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_single_wheel_d_mhe_arrival_cost_name_in[3] = {"x0", "xbar", "Lbar"};
static const char *const slip_single_wheel_d_mhe_arrival_cost_name_out[1] = {"cost"};
static const int32_t slip_single_wheel_d_mhe_arrival_cost_numel_in[3] = {5, 5, 25};
static const int32_t slip_single_wheel_d_mhe_arrival_cost_numel_out[1] = {1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_single_wheel_d_mhe_stage_cost_name_in[11] = {"x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p"};
static const char *const slip_single_wheel_d_mhe_stage_cost_name_out[1] = {"cost"};
static const int32_t slip_single_wheel_d_mhe_stage_cost_numel_in[11] = {5, 5, 2, 1, 3, 3, 1, 5, 5, 3, 2};
static const int32_t slip_single_wheel_d_mhe_stage_cost_numel_out[1] = {1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_single_wheel_d_mhe_factor0_name_in[3] = {"Hc", "Hp", "b"};
static const char *const slip_single_wheel_d_mhe_factor0_name_out[4] = {"L", "y", "inv", "min_pivot"};
static const int32_t slip_single_wheel_d_mhe_factor0_numel_in[3] = {25, 25, 5};
static const int32_t slip_single_wheel_d_mhe_factor0_numel_out[4] = {25, 5, 5, 1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_single_wheel_d_mhe_factor_name_in[7] = {"Hc", "Hp", "He", "Lp", "invp", "b", "yp"};
static const char *const slip_single_wheel_d_mhe_factor_name_out[5] = {"L", "Ct", "y", "inv", "min_pivot"};
static const int32_t slip_single_wheel_d_mhe_factor_numel_in[7] = {25, 25, 25, 25, 5, 5, 5};
static const int32_t slip_single_wheel_d_mhe_factor_numel_out[5] = {25, 25, 5, 5, 1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_single_wheel_d_mhe_back_name_in[5] = {"L", "inv", "Ct", "y", "dn"};
static const char *const slip_single_wheel_d_mhe_back_name_out[1] = {"d"};
static const int32_t slip_single_wheel_d_mhe_back_numel_in[5] = {25, 5, 25, 5, 5};
static const int32_t slip_single_wheel_d_mhe_back_numel_out[1] = {5};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_single_wheel_d_mhe_predict_name_in[4] = {"x", "u", "dt", "p"};
static const char *const slip_single_wheel_d_mhe_predict_name_out[1] = {"x_next"};
static const int32_t slip_single_wheel_d_mhe_predict_numel_in[4] = {5, 2, 1, 2};
static const int32_t slip_single_wheel_d_mhe_predict_numel_out[1] = {5};
#endif

/* Position of each function in slip_single_wheel_d_functions (with the estimators left in) */
enum slip_single_wheel_d_function_index {
#if SLIPEST_WITH_EKF
    slip_single_wheel_d_index_ekf_step,
#endif
#if SLIPEST_WITH_EKF
    slip_single_wheel_d_index_ekf_gate,
#endif
#if SLIPEST_WITH_UKF
    slip_single_wheel_d_index_ukf_step,
#endif
#if SLIPEST_WITH_UKF
    slip_single_wheel_d_index_ukf_gate,
#endif
#if SLIPEST_WITH_SMO
    slip_single_wheel_d_index_smo_init,
#endif
#if SLIPEST_WITH_SMO
    slip_single_wheel_d_index_smo_step,
#endif
#if SLIPEST_WITH_SMO
    slip_single_wheel_d_index_smo_gate,
#endif
#if SLIPEST_WITH_MHE
    slip_single_wheel_d_index_mhe_arrival,
#endif
#if SLIPEST_WITH_MHE
    slip_single_wheel_d_index_mhe_stage,
#endif
#if SLIPEST_WITH_MHE
    slip_single_wheel_d_index_mhe_arrival_cost,
#endif
#if SLIPEST_WITH_MHE
    slip_single_wheel_d_index_mhe_stage_cost,
#endif
#if SLIPEST_WITH_MHE
    slip_single_wheel_d_index_mhe_factor0,
#endif
#if SLIPEST_WITH_MHE
    slip_single_wheel_d_index_mhe_factor,
#endif
#if SLIPEST_WITH_MHE
    slip_single_wheel_d_index_mhe_back,
#endif
#if SLIPEST_WITH_MHE
    slip_single_wheel_d_index_mhe_predict,
#endif
    slip_single_wheel_d_n_functions
};

/* The functions, then a zero entry (so the array is never empty) */
static const slip_function_d_t slip_single_wheel_d_functions[slip_single_wheel_d_n_functions + 1] = {
#if SLIPEST_WITH_EKF
    {"ekf_step", "ekf", "slip_single_wheel_ekf_step_d", slip_single_wheel_ekf_step_d,
     9, 7, slip_single_wheel_d_ekf_step_name_in, slip_single_wheel_d_ekf_step_name_out, slip_single_wheel_d_ekf_step_numel_in, slip_single_wheel_d_ekf_step_numel_out,
     9, 7, 0, 0},
#endif
#if SLIPEST_WITH_EKF
    {"ekf_gate", "ekf", "slip_single_wheel_ekf_gate_d", slip_single_wheel_ekf_gate_d,
     9, 1, slip_single_wheel_d_ekf_gate_name_in, slip_single_wheel_d_ekf_gate_name_out, slip_single_wheel_d_ekf_gate_numel_in, slip_single_wheel_d_ekf_gate_numel_out,
     9, 1, 0, 0},
#endif
#if SLIPEST_WITH_UKF
    {"ukf_step", "ukf", "slip_single_wheel_ukf_step_d", slip_single_wheel_ukf_step_d,
     9, 7, slip_single_wheel_d_ukf_step_name_in, slip_single_wheel_d_ukf_step_name_out, slip_single_wheel_d_ukf_step_numel_in, slip_single_wheel_d_ukf_step_numel_out,
     9, 7, 0, 0},
#endif
#if SLIPEST_WITH_UKF
    {"ukf_gate", "ukf", "slip_single_wheel_ukf_gate_d", slip_single_wheel_ukf_gate_d,
     9, 1, slip_single_wheel_d_ukf_gate_name_in, slip_single_wheel_d_ukf_gate_name_out, slip_single_wheel_d_ukf_gate_numel_in, slip_single_wheel_d_ukf_gate_numel_out,
     9, 1, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_init", "smo", "slip_single_wheel_smo_init_d", slip_single_wheel_smo_init_d,
     4, 1, slip_single_wheel_d_smo_init_name_in, slip_single_wheel_d_smo_init_name_out, slip_single_wheel_d_smo_init_numel_in, slip_single_wheel_d_smo_init_numel_out,
     4, 1, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_step", "smo", "slip_single_wheel_smo_step_d", slip_single_wheel_smo_step_d,
     8, 9, slip_single_wheel_d_smo_step_name_in, slip_single_wheel_d_smo_step_name_out, slip_single_wheel_d_smo_step_numel_in, slip_single_wheel_d_smo_step_numel_out,
     8, 9, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_gate", "smo", "slip_single_wheel_smo_gate_d", slip_single_wheel_smo_gate_d,
     10, 2, slip_single_wheel_d_smo_gate_name_in, slip_single_wheel_d_smo_gate_name_out, slip_single_wheel_d_smo_gate_numel_in, slip_single_wheel_d_smo_gate_numel_out,
     10, 2, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_arrival", "mhe", "slip_single_wheel_mhe_arrival_d", slip_single_wheel_mhe_arrival_d,
     3, 3, slip_single_wheel_d_mhe_arrival_name_in, slip_single_wheel_d_mhe_arrival_name_out, slip_single_wheel_d_mhe_arrival_numel_in, slip_single_wheel_d_mhe_arrival_numel_out,
     3, 3, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_stage", "mhe", "slip_single_wheel_mhe_stage_d", slip_single_wheel_mhe_stage_d,
     12, 6, slip_single_wheel_d_mhe_stage_name_in, slip_single_wheel_d_mhe_stage_name_out, slip_single_wheel_d_mhe_stage_numel_in, slip_single_wheel_d_mhe_stage_numel_out,
     12, 6, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_arrival_cost", "mhe", "slip_single_wheel_mhe_arrival_cost_d", slip_single_wheel_mhe_arrival_cost_d,
     3, 1, slip_single_wheel_d_mhe_arrival_cost_name_in, slip_single_wheel_d_mhe_arrival_cost_name_out, slip_single_wheel_d_mhe_arrival_cost_numel_in, slip_single_wheel_d_mhe_arrival_cost_numel_out,
     3, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_stage_cost", "mhe", "slip_single_wheel_mhe_stage_cost_d", slip_single_wheel_mhe_stage_cost_d,
     11, 1, slip_single_wheel_d_mhe_stage_cost_name_in, slip_single_wheel_d_mhe_stage_cost_name_out, slip_single_wheel_d_mhe_stage_cost_numel_in, slip_single_wheel_d_mhe_stage_cost_numel_out,
     11, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_factor0", "mhe", "slip_single_wheel_mhe_factor0_d", slip_single_wheel_mhe_factor0_d,
     3, 4, slip_single_wheel_d_mhe_factor0_name_in, slip_single_wheel_d_mhe_factor0_name_out, slip_single_wheel_d_mhe_factor0_numel_in, slip_single_wheel_d_mhe_factor0_numel_out,
     3, 4, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_factor", "mhe", "slip_single_wheel_mhe_factor_d", slip_single_wheel_mhe_factor_d,
     7, 5, slip_single_wheel_d_mhe_factor_name_in, slip_single_wheel_d_mhe_factor_name_out, slip_single_wheel_d_mhe_factor_numel_in, slip_single_wheel_d_mhe_factor_numel_out,
     7, 5, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_back", "mhe", "slip_single_wheel_mhe_back_d", slip_single_wheel_mhe_back_d,
     5, 1, slip_single_wheel_d_mhe_back_name_in, slip_single_wheel_d_mhe_back_name_out, slip_single_wheel_d_mhe_back_numel_in, slip_single_wheel_d_mhe_back_numel_out,
     5, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_predict", "mhe", "slip_single_wheel_mhe_predict_d", slip_single_wheel_mhe_predict_d,
     4, 1, slip_single_wheel_d_mhe_predict_name_in, slip_single_wheel_d_mhe_predict_name_out, slip_single_wheel_d_mhe_predict_numel_in, slip_single_wheel_d_mhe_predict_numel_out,
     4, 1, 0, 0},
#endif
    {0}
};

#if SLIPEST_WITH_SMO
static const char *const slip_single_wheel_d_smo_defaults_gain_names[3] = {"L1", "L2", "L3"};
static const double slip_single_wheel_d_smo_defaults_gains[3] = {0.2, 0.06, 1.6};
static const slip_smo_defaults_d_t slip_single_wheel_d_smo_defaults = {
    .n_gains = 3,
    .gain_names = slip_single_wheel_d_smo_defaults_gain_names,
    .gains = slip_single_wheel_d_smo_defaults_gains,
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
static const slip_mhe_defaults_d_t slip_single_wheel_d_mhe_defaults = {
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

static const int32_t slip_single_wheel_d_group[3] = {0, 0, 1};
static const double slip_single_wheel_d_gate_threshold[2] = {10.827566170662935, 13.815510557964272};
static const slip_health_defaults_d_t slip_single_wheel_d_health_defaults = {0.999, 10, 20, 0.999, HUGE_VAL, 2, slip_single_wheel_d_group, 2, slip_single_wheel_d_gate_threshold, 3.090232306167813, 3.2905267314919255, 13.815510557964272};

const slip_model_d_t slip_single_wheel_model_d = {
    .name = "single_wheel",
    .spec_hash = SLIP_SINGLE_WHEEL_SPEC_HASH,
    .casadi_version = "3.8.2",
    .nx = SLIP_SINGLE_WHEEL_NX, .nu = SLIP_SINGLE_WHEEL_NU, .nz = SLIP_SINGLE_WHEEL_NZ,
    .state_names = slip_single_wheel_d_state_names,
    .input_names = slip_single_wheel_d_input_names,
    .measurement_names = slip_single_wheel_d_measurement_names,
    .n_params = SLIP_SINGLE_WHEEL_NP,
    .param_names = slip_single_wheel_d_param_names,
    .param_units = slip_single_wheel_d_param_units,
    .param_default = slip_single_wheel_d_param_default,
    .n_slip = SLIP_SINGLE_WHEEL_N_SLIP,
    .slip_index = slip_single_wheel_d_slip_index,
    .angle_state_mask = slip_single_wheel_d_angle_state_mask,
    .angle_measurement_mask = slip_single_wheel_d_angle_measurement_mask,
    .translation_measurement = slip_single_wheel_d_translation_measurement,
    .state_lower = slip_single_wheel_d_state_lower,
    .state_upper = slip_single_wheel_d_state_upper,
    .input_lower = slip_single_wheel_d_input_lower,
    .input_upper = slip_single_wheel_d_input_upper,
    .measurement_lower = slip_single_wheel_d_measurement_lower,
    .measurement_upper = slip_single_wheel_d_measurement_upper,
    .state_range_lower = slip_single_wheel_d_state_range_lower,
    .state_range_upper = slip_single_wheel_d_state_range_upper,
    .param_lower = slip_single_wheel_d_param_lower,
    .param_upper = slip_single_wheel_d_param_upper,
    .course_state = -1,
    .course_east = -1,
    .course_north = -1,
    .course_min_speed = 0.5,
    .dt_max = 3600.0,
    .variance_min = 1e-18,
    .variance_max = 100000000.0,
    .has_default_tuning = 1,
    .q = slip_single_wheel_d_q,
    .r = slip_single_wheel_d_r,
    .p0 = slip_single_wheel_d_p0,
    .n_functions = slip_single_wheel_d_n_functions,
    .functions = slip_single_wheel_d_functions,
#if SLIPEST_WITH_EKF
    .ekf_step = &slip_single_wheel_d_functions[slip_single_wheel_d_index_ekf_step],
#else
    .ekf_step = NULL,
#endif
#if SLIPEST_WITH_EKF
    .ekf_gate = &slip_single_wheel_d_functions[slip_single_wheel_d_index_ekf_gate],
#else
    .ekf_gate = NULL,
#endif
#if SLIPEST_WITH_UKF
    .ukf_step = &slip_single_wheel_d_functions[slip_single_wheel_d_index_ukf_step],
#else
    .ukf_step = NULL,
#endif
#if SLIPEST_WITH_UKF
    .ukf_gate = &slip_single_wheel_d_functions[slip_single_wheel_d_index_ukf_gate],
#else
    .ukf_gate = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_init = &slip_single_wheel_d_functions[slip_single_wheel_d_index_smo_init],
#else
    .smo_init = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_step = &slip_single_wheel_d_functions[slip_single_wheel_d_index_smo_step],
#else
    .smo_step = NULL,
#endif
    .smo_check = NULL,  /* not generated */
#if SLIPEST_WITH_SMO
    .smo_gate = &slip_single_wheel_d_functions[slip_single_wheel_d_index_smo_gate],
#else
    .smo_gate = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_arrival = &slip_single_wheel_d_functions[slip_single_wheel_d_index_mhe_arrival],
#else
    .mhe_arrival = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_stage = &slip_single_wheel_d_functions[slip_single_wheel_d_index_mhe_stage],
#else
    .mhe_stage = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_arrival_cost = &slip_single_wheel_d_functions[slip_single_wheel_d_index_mhe_arrival_cost],
#else
    .mhe_arrival_cost = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_stage_cost = &slip_single_wheel_d_functions[slip_single_wheel_d_index_mhe_stage_cost],
#else
    .mhe_stage_cost = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_factor0 = &slip_single_wheel_d_functions[slip_single_wheel_d_index_mhe_factor0],
#else
    .mhe_factor0 = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_factor = &slip_single_wheel_d_functions[slip_single_wheel_d_index_mhe_factor],
#else
    .mhe_factor = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_back = &slip_single_wheel_d_functions[slip_single_wheel_d_index_mhe_back],
#else
    .mhe_back = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_predict = &slip_single_wheel_d_functions[slip_single_wheel_d_index_mhe_predict],
#else
    .mhe_predict = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_defaults = &slip_single_wheel_d_smo_defaults,
#else
    .smo_defaults = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_defaults = &slip_single_wheel_d_mhe_defaults,
#else
    .mhe_defaults = NULL,
#endif
    .health_defaults = &slip_single_wheel_d_health_defaults,
};
