/*
 * slipest generated code: DO NOT EDIT (regenerate instead; edits are lost).
 *
 * model:      skid_steer (slipest.models.skid_steer.SkidSteer)
 * parameters: r [m], b [m], min_wheel_speed [rad/s] (run-time input p)
 * spec hash:  6d182ef95b93936e (structure)
 * estimator:  descriptor of ekf, ukf, smo, mhe
 * precision:  float (casadi_real float, casadi_int int32_t)
 * generator:  slipest.codegen, casadi 3.8.2
 * regenerate: slipest codegen --model skid_steer   (--out DIR for another folder than generated/)
 * defaults:   r=0.15, b=0.5, min_wheel_speed=0.05
 */

#include <math.h>
#include <stddef.h>

#include "slip_skid_steer_model.h"
#if SLIPEST_WITH_EKF
#include "slip_skid_steer_ekf_f.h"
#endif
#if SLIPEST_WITH_UKF
#include "slip_skid_steer_ukf_f.h"
#endif
#if SLIPEST_WITH_SMO
#include "slip_skid_steer_smo_f.h"
#endif
#if SLIPEST_WITH_MHE
#include "slip_skid_steer_mhe_f.h"
#endif

static const char *const slip_skid_steer_f_state_names[6] = {"X", "Y", "phi", "i_l", "i_r", "alpha"};
static const char *const slip_skid_steer_f_input_names[2] = {"w_l", "w_r"};
static const char *const slip_skid_steer_f_measurement_names[3] = {"X", "Y", "phi"};
static const char *const slip_skid_steer_f_param_names[3] = {"r", "b", "min_wheel_speed"};
static const char *const slip_skid_steer_f_param_units[3] = {"m", "m", "rad/s"};
static const float slip_skid_steer_f_param_default[3] = {0.15f, 0.5f, 0.05f};
static const int32_t slip_skid_steer_f_slip_index[3] = {3, 4, 5};
static const uint8_t slip_skid_steer_f_angle_state_mask[6] = {0, 0, 1, 0, 0, 0};
static const uint8_t slip_skid_steer_f_angle_measurement_mask[3] = {0, 0, 1};
static const int32_t slip_skid_steer_f_translation_measurement[6] = {0, 1, -1, -1, -1, -1};
static const float slip_skid_steer_f_state_lower[6] = {-HUGE_VALF, -HUGE_VALF, -HUGE_VALF, -1.0f, -1.0f, -1.0f};
static const float slip_skid_steer_f_state_upper[6] = {HUGE_VALF, HUGE_VALF, HUGE_VALF, 0.95f, 0.95f, 1.0f};
static const float slip_skid_steer_f_input_lower[2] = {-500.0f, -500.0f};
static const float slip_skid_steer_f_input_upper[2] = {500.0f, 500.0f};
static const float slip_skid_steer_f_measurement_lower[3] = {-10000000.0f, -10000000.0f, -25.132741228718345f};
static const float slip_skid_steer_f_measurement_upper[3] = {10000000.0f, 10000000.0f, 25.132741228718345f};
static const float slip_skid_steer_f_state_range_lower[6] = {-10000000.0f, -10000000.0f, -25.132741228718345f, -1.0f, -1.0f, -1.0f};
static const float slip_skid_steer_f_state_range_upper[6] = {10000000.0f, 10000000.0f, 25.132741228718345f, 0.95f, 0.95f, 1.0f};
static const float slip_skid_steer_f_param_lower[3] = {0.001f, 0.01f, 0.0f};
static const float slip_skid_steer_f_param_upper[3] = {10.0f, 100.0f, 100.0f};
static const float slip_skid_steer_f_q[6] = {1e-06f, 1e-06f, 1e-06f, 0.010000000000000002f, 0.010000000000000002f, 0.0025000000000000005f};
static const float slip_skid_steer_f_r[3] = {0.0004f, 0.0004f, 0.0001f};
static const float slip_skid_steer_f_p0[36] = {0.0004f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0004f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0001f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.09f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.09f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.04000000000000001f};

#if SLIPEST_WITH_EKF
static const char *const slip_skid_steer_f_ekf_step_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_skid_steer_f_ekf_step_name_out[7] = {"x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot"};
static const int32_t slip_skid_steer_f_ekf_step_numel_in[9] = {6, 36, 2, 3, 3, 1, 6, 3, 3};
static const int32_t slip_skid_steer_f_ekf_step_numel_out[7] = {6, 36, 36, 3, 1, 6, 1};
#endif
#if SLIPEST_WITH_EKF
static const char *const slip_skid_steer_f_ekf_gate_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_skid_steer_f_ekf_gate_name_out[1] = {"group_nis"};
static const int32_t slip_skid_steer_f_ekf_gate_numel_in[9] = {6, 36, 2, 3, 3, 1, 6, 3, 3};
static const int32_t slip_skid_steer_f_ekf_gate_numel_out[1] = {2};
#endif
#if SLIPEST_WITH_UKF
static const char *const slip_skid_steer_f_ukf_step_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_skid_steer_f_ukf_step_name_out[7] = {"x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot"};
static const int32_t slip_skid_steer_f_ukf_step_numel_in[9] = {6, 36, 2, 3, 3, 1, 6, 3, 3};
static const int32_t slip_skid_steer_f_ukf_step_numel_out[7] = {6, 36, 36, 3, 1, 6, 1};
#endif
#if SLIPEST_WITH_UKF
static const char *const slip_skid_steer_f_ukf_gate_name_in[9] = {"x", "L", "u", "z", "mask", "dt", "q", "r", "p"};
static const char *const slip_skid_steer_f_ukf_gate_name_out[1] = {"group_nis"};
static const int32_t slip_skid_steer_f_ukf_gate_numel_in[9] = {6, 36, 2, 3, 3, 1, 6, 3, 3};
static const int32_t slip_skid_steer_f_ukf_gate_numel_out[1] = {2};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_skid_steer_f_smo_init_name_in[4] = {"x0", "z0", "m0", "p"};
static const char *const slip_skid_steer_f_smo_init_name_out[1] = {"xo"};
static const int32_t slip_skid_steer_f_smo_init_numel_in[4] = {6, 3, 3, 3};
static const int32_t slip_skid_steer_f_smo_init_numel_out[1] = {31};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_skid_steer_f_smo_step_name_in[8] = {"xo", "u", "z", "mask", "dt", "gains", "lpf", "p"};
static const char *const slip_skid_steer_f_smo_step_name_out[9] = {"xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq", "model_observable"};
static const int32_t slip_skid_steer_f_smo_step_numel_in[8] = {31, 2, 3, 3, 1, 4, 6, 3};
static const int32_t slip_skid_steer_f_smo_step_numel_out[9] = {31, 6, 3, 6, 3, 3, 3, 6, 6};
#endif
#if SLIPEST_WITH_SMO
static const char *const slip_skid_steer_f_smo_gate_name_in[10] = {"x", "u", "z", "mask", "dt", "var", "age", "gains", "r", "p"};
static const char *const slip_skid_steer_f_smo_gate_name_out[2] = {"group_nis", "channel_nis"};
static const int32_t slip_skid_steer_f_smo_gate_numel_in[10] = {6, 2, 3, 3, 1, 3, 3, 4, 3, 3};
static const int32_t slip_skid_steer_f_smo_gate_numel_out[2] = {2, 3};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_f_mhe_arrival_name_in[3] = {"x0", "xbar", "Lbar"};
static const char *const slip_skid_steer_f_mhe_arrival_name_out[3] = {"cost", "g", "H"};
static const int32_t slip_skid_steer_f_mhe_arrival_numel_in[3] = {6, 6, 36};
static const int32_t slip_skid_steer_f_mhe_arrival_numel_out[3] = {1, 6, 36};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_f_mhe_stage_name_in[12] = {"x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p", "g_acc"};
static const char *const slip_skid_steer_f_mhe_stage_name_out[6] = {"cost", "g_prev", "g", "H_pp", "H_pc", "H_cc"};
static const int32_t slip_skid_steer_f_mhe_stage_numel_in[12] = {6, 6, 2, 1, 3, 3, 1, 6, 6, 3, 3, 6};
static const int32_t slip_skid_steer_f_mhe_stage_numel_out[6] = {1, 6, 6, 36, 36, 36};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_f_mhe_arrival_cost_name_in[3] = {"x0", "xbar", "Lbar"};
static const char *const slip_skid_steer_f_mhe_arrival_cost_name_out[1] = {"cost"};
static const int32_t slip_skid_steer_f_mhe_arrival_cost_numel_in[3] = {6, 6, 36};
static const int32_t slip_skid_steer_f_mhe_arrival_cost_numel_out[1] = {1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_f_mhe_stage_cost_name_in[11] = {"x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p"};
static const char *const slip_skid_steer_f_mhe_stage_cost_name_out[1] = {"cost"};
static const int32_t slip_skid_steer_f_mhe_stage_cost_numel_in[11] = {6, 6, 2, 1, 3, 3, 1, 6, 6, 3, 3};
static const int32_t slip_skid_steer_f_mhe_stage_cost_numel_out[1] = {1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_f_mhe_factor0_name_in[3] = {"Hc", "Hp", "b"};
static const char *const slip_skid_steer_f_mhe_factor0_name_out[4] = {"L", "y", "inv", "min_pivot"};
static const int32_t slip_skid_steer_f_mhe_factor0_numel_in[3] = {36, 36, 6};
static const int32_t slip_skid_steer_f_mhe_factor0_numel_out[4] = {36, 6, 6, 1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_f_mhe_factor_name_in[7] = {"Hc", "Hp", "He", "Lp", "invp", "b", "yp"};
static const char *const slip_skid_steer_f_mhe_factor_name_out[5] = {"L", "Ct", "y", "inv", "min_pivot"};
static const int32_t slip_skid_steer_f_mhe_factor_numel_in[7] = {36, 36, 36, 36, 6, 6, 6};
static const int32_t slip_skid_steer_f_mhe_factor_numel_out[5] = {36, 36, 6, 6, 1};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_f_mhe_back_name_in[5] = {"L", "inv", "Ct", "y", "dn"};
static const char *const slip_skid_steer_f_mhe_back_name_out[1] = {"d"};
static const int32_t slip_skid_steer_f_mhe_back_numel_in[5] = {36, 6, 36, 6, 6};
static const int32_t slip_skid_steer_f_mhe_back_numel_out[1] = {6};
#endif
#if SLIPEST_WITH_MHE
static const char *const slip_skid_steer_f_mhe_predict_name_in[4] = {"x", "u", "dt", "p"};
static const char *const slip_skid_steer_f_mhe_predict_name_out[1] = {"x_next"};
static const int32_t slip_skid_steer_f_mhe_predict_numel_in[4] = {6, 2, 1, 3};
static const int32_t slip_skid_steer_f_mhe_predict_numel_out[1] = {6};
#endif

/* Position of each function in slip_skid_steer_f_functions (with the estimators left in) */
enum slip_skid_steer_f_function_index {
#if SLIPEST_WITH_EKF
    slip_skid_steer_f_index_ekf_step,
#endif
#if SLIPEST_WITH_EKF
    slip_skid_steer_f_index_ekf_gate,
#endif
#if SLIPEST_WITH_UKF
    slip_skid_steer_f_index_ukf_step,
#endif
#if SLIPEST_WITH_UKF
    slip_skid_steer_f_index_ukf_gate,
#endif
#if SLIPEST_WITH_SMO
    slip_skid_steer_f_index_smo_init,
#endif
#if SLIPEST_WITH_SMO
    slip_skid_steer_f_index_smo_step,
#endif
#if SLIPEST_WITH_SMO
    slip_skid_steer_f_index_smo_gate,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_f_index_mhe_arrival,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_f_index_mhe_stage,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_f_index_mhe_arrival_cost,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_f_index_mhe_stage_cost,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_f_index_mhe_factor0,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_f_index_mhe_factor,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_f_index_mhe_back,
#endif
#if SLIPEST_WITH_MHE
    slip_skid_steer_f_index_mhe_predict,
#endif
    slip_skid_steer_f_n_functions
};

/* The functions, then a zero entry (so the array is never empty) */
static const slip_function_f_t slip_skid_steer_f_functions[slip_skid_steer_f_n_functions + 1] = {
#if SLIPEST_WITH_EKF
    {"ekf_step", "ekf", "slip_skid_steer_ekf_step_f", slip_skid_steer_ekf_step_f,
     9, 7, slip_skid_steer_f_ekf_step_name_in, slip_skid_steer_f_ekf_step_name_out, slip_skid_steer_f_ekf_step_numel_in, slip_skid_steer_f_ekf_step_numel_out,
     9, 7, 0, 0},
#endif
#if SLIPEST_WITH_EKF
    {"ekf_gate", "ekf", "slip_skid_steer_ekf_gate_f", slip_skid_steer_ekf_gate_f,
     9, 1, slip_skid_steer_f_ekf_gate_name_in, slip_skid_steer_f_ekf_gate_name_out, slip_skid_steer_f_ekf_gate_numel_in, slip_skid_steer_f_ekf_gate_numel_out,
     9, 1, 0, 0},
#endif
#if SLIPEST_WITH_UKF
    {"ukf_step", "ukf", "slip_skid_steer_ukf_step_f", slip_skid_steer_ukf_step_f,
     9, 7, slip_skid_steer_f_ukf_step_name_in, slip_skid_steer_f_ukf_step_name_out, slip_skid_steer_f_ukf_step_numel_in, slip_skid_steer_f_ukf_step_numel_out,
     9, 7, 0, 0},
#endif
#if SLIPEST_WITH_UKF
    {"ukf_gate", "ukf", "slip_skid_steer_ukf_gate_f", slip_skid_steer_ukf_gate_f,
     9, 1, slip_skid_steer_f_ukf_gate_name_in, slip_skid_steer_f_ukf_gate_name_out, slip_skid_steer_f_ukf_gate_numel_in, slip_skid_steer_f_ukf_gate_numel_out,
     9, 1, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_init", "smo", "slip_skid_steer_smo_init_f", slip_skid_steer_smo_init_f,
     4, 1, slip_skid_steer_f_smo_init_name_in, slip_skid_steer_f_smo_init_name_out, slip_skid_steer_f_smo_init_numel_in, slip_skid_steer_f_smo_init_numel_out,
     4, 1, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_step", "smo", "slip_skid_steer_smo_step_f", slip_skid_steer_smo_step_f,
     8, 9, slip_skid_steer_f_smo_step_name_in, slip_skid_steer_f_smo_step_name_out, slip_skid_steer_f_smo_step_numel_in, slip_skid_steer_f_smo_step_numel_out,
     8, 9, 0, 0},
#endif
#if SLIPEST_WITH_SMO
    {"smo_gate", "smo", "slip_skid_steer_smo_gate_f", slip_skid_steer_smo_gate_f,
     10, 2, slip_skid_steer_f_smo_gate_name_in, slip_skid_steer_f_smo_gate_name_out, slip_skid_steer_f_smo_gate_numel_in, slip_skid_steer_f_smo_gate_numel_out,
     10, 2, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_arrival", "mhe", "slip_skid_steer_mhe_arrival_f", slip_skid_steer_mhe_arrival_f,
     3, 3, slip_skid_steer_f_mhe_arrival_name_in, slip_skid_steer_f_mhe_arrival_name_out, slip_skid_steer_f_mhe_arrival_numel_in, slip_skid_steer_f_mhe_arrival_numel_out,
     3, 3, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_stage", "mhe", "slip_skid_steer_mhe_stage_f", slip_skid_steer_mhe_stage_f,
     12, 6, slip_skid_steer_f_mhe_stage_name_in, slip_skid_steer_f_mhe_stage_name_out, slip_skid_steer_f_mhe_stage_numel_in, slip_skid_steer_f_mhe_stage_numel_out,
     12, 6, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_arrival_cost", "mhe", "slip_skid_steer_mhe_arrival_cost_f", slip_skid_steer_mhe_arrival_cost_f,
     3, 1, slip_skid_steer_f_mhe_arrival_cost_name_in, slip_skid_steer_f_mhe_arrival_cost_name_out, slip_skid_steer_f_mhe_arrival_cost_numel_in, slip_skid_steer_f_mhe_arrival_cost_numel_out,
     3, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_stage_cost", "mhe", "slip_skid_steer_mhe_stage_cost_f", slip_skid_steer_mhe_stage_cost_f,
     11, 1, slip_skid_steer_f_mhe_stage_cost_name_in, slip_skid_steer_f_mhe_stage_cost_name_out, slip_skid_steer_f_mhe_stage_cost_numel_in, slip_skid_steer_f_mhe_stage_cost_numel_out,
     11, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_factor0", "mhe", "slip_skid_steer_mhe_factor0_f", slip_skid_steer_mhe_factor0_f,
     3, 4, slip_skid_steer_f_mhe_factor0_name_in, slip_skid_steer_f_mhe_factor0_name_out, slip_skid_steer_f_mhe_factor0_numel_in, slip_skid_steer_f_mhe_factor0_numel_out,
     3, 4, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_factor", "mhe", "slip_skid_steer_mhe_factor_f", slip_skid_steer_mhe_factor_f,
     7, 5, slip_skid_steer_f_mhe_factor_name_in, slip_skid_steer_f_mhe_factor_name_out, slip_skid_steer_f_mhe_factor_numel_in, slip_skid_steer_f_mhe_factor_numel_out,
     7, 5, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_back", "mhe", "slip_skid_steer_mhe_back_f", slip_skid_steer_mhe_back_f,
     5, 1, slip_skid_steer_f_mhe_back_name_in, slip_skid_steer_f_mhe_back_name_out, slip_skid_steer_f_mhe_back_numel_in, slip_skid_steer_f_mhe_back_numel_out,
     5, 1, 0, 0},
#endif
#if SLIPEST_WITH_MHE
    {"mhe_predict", "mhe", "slip_skid_steer_mhe_predict_f", slip_skid_steer_mhe_predict_f,
     4, 1, slip_skid_steer_f_mhe_predict_name_in, slip_skid_steer_f_mhe_predict_name_out, slip_skid_steer_f_mhe_predict_numel_in, slip_skid_steer_f_mhe_predict_numel_out,
     4, 1, 0, 0},
#endif
    {0}
};

#if SLIPEST_WITH_SMO
static const char *const slip_skid_steer_f_smo_defaults_gain_names[4] = {"Lv", "La", "Lw", "L2"};
static const float slip_skid_steer_f_smo_defaults_gains[4] = {2.0f, 0.6f, 3.5f, 1.0f};
static const slip_smo_defaults_f_t slip_skid_steer_f_smo_defaults = {
    .n_gains = 4,
    .gain_names = slip_skid_steer_f_smo_defaults_gain_names,
    .gains = slip_skid_steer_f_smo_defaults_gains,
    .cutoff_hz = 0.5f,
    .filter_method = 0,
    .order = 2,
    .discretisation = "implicit",
    .slip_angle_channel = "lateral",
    .sin_min = 0.2f,
    .feedforward = 0,
    .on_stop = "freeze",
    .min_charge = 0.0f,
    .profile = "full",
    .check_period = 1.0f,
};
#endif
#if SLIPEST_WITH_MHE
static const slip_mhe_defaults_f_t slip_skid_steer_f_mhe_defaults = {
    .N = 20,
    .max_iter = 10,
    .n_ls = 8,
    .tol = 1e-05f,
    .q_floor = 1e-10f,
    .est_factor = 0.5f,
    .ls_beta = 0.5f,
    .max_rate = 0.5f,
    .ls_sigma = 0.0001f,
    .ls_rtol = 1e-12f,
    .small_step = 1e-06f,
    .eps_active = 1e-06f,
    .rti = 0,
};
#endif

static const int32_t slip_skid_steer_f_group[3] = {0, 0, 1};
static const float slip_skid_steer_f_gate_threshold[2] = {10.827566170662935f, 13.815510557964272f};
static const slip_health_defaults_f_t slip_skid_steer_f_health_defaults = {0.999f, 10, 20, 0.999f, HUGE_VALF, 2, slip_skid_steer_f_group, 2, slip_skid_steer_f_gate_threshold, 3.090232306167813f, 3.2905267314919255f, 13.815510557964272f};

const slip_model_f_t slip_skid_steer_model_f = {
    .name = "skid_steer",
    .spec_hash = SLIP_SKID_STEER_SPEC_HASH,
    .casadi_version = "3.8.2",
    .nx = SLIP_SKID_STEER_NX, .nu = SLIP_SKID_STEER_NU, .nz = SLIP_SKID_STEER_NZ,
    .state_names = slip_skid_steer_f_state_names,
    .input_names = slip_skid_steer_f_input_names,
    .measurement_names = slip_skid_steer_f_measurement_names,
    .n_params = SLIP_SKID_STEER_NP,
    .param_names = slip_skid_steer_f_param_names,
    .param_units = slip_skid_steer_f_param_units,
    .param_default = slip_skid_steer_f_param_default,
    .n_slip = SLIP_SKID_STEER_N_SLIP,
    .slip_index = slip_skid_steer_f_slip_index,
    .angle_state_mask = slip_skid_steer_f_angle_state_mask,
    .angle_measurement_mask = slip_skid_steer_f_angle_measurement_mask,
    .translation_measurement = slip_skid_steer_f_translation_measurement,
    .state_lower = slip_skid_steer_f_state_lower,
    .state_upper = slip_skid_steer_f_state_upper,
    .input_lower = slip_skid_steer_f_input_lower,
    .input_upper = slip_skid_steer_f_input_upper,
    .measurement_lower = slip_skid_steer_f_measurement_lower,
    .measurement_upper = slip_skid_steer_f_measurement_upper,
    .state_range_lower = slip_skid_steer_f_state_range_lower,
    .state_range_upper = slip_skid_steer_f_state_range_upper,
    .param_lower = slip_skid_steer_f_param_lower,
    .param_upper = slip_skid_steer_f_param_upper,
    .course_state = -1,
    .course_east = -1,
    .course_north = -1,
    .course_min_speed = 0.5f,
    .dt_max = 3600.0f,
    .variance_min = 1e-18f,
    .variance_max = 100000000.0f,
    .has_default_tuning = 1,
    .q = slip_skid_steer_f_q,
    .r = slip_skid_steer_f_r,
    .p0 = slip_skid_steer_f_p0,
    .n_functions = slip_skid_steer_f_n_functions,
    .functions = slip_skid_steer_f_functions,
#if SLIPEST_WITH_EKF
    .ekf_step = &slip_skid_steer_f_functions[slip_skid_steer_f_index_ekf_step],
#else
    .ekf_step = NULL,
#endif
#if SLIPEST_WITH_EKF
    .ekf_gate = &slip_skid_steer_f_functions[slip_skid_steer_f_index_ekf_gate],
#else
    .ekf_gate = NULL,
#endif
#if SLIPEST_WITH_UKF
    .ukf_step = &slip_skid_steer_f_functions[slip_skid_steer_f_index_ukf_step],
#else
    .ukf_step = NULL,
#endif
#if SLIPEST_WITH_UKF
    .ukf_gate = &slip_skid_steer_f_functions[slip_skid_steer_f_index_ukf_gate],
#else
    .ukf_gate = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_init = &slip_skid_steer_f_functions[slip_skid_steer_f_index_smo_init],
#else
    .smo_init = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_step = &slip_skid_steer_f_functions[slip_skid_steer_f_index_smo_step],
#else
    .smo_step = NULL,
#endif
    .smo_check = NULL,  /* not generated */
#if SLIPEST_WITH_SMO
    .smo_gate = &slip_skid_steer_f_functions[slip_skid_steer_f_index_smo_gate],
#else
    .smo_gate = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_arrival = &slip_skid_steer_f_functions[slip_skid_steer_f_index_mhe_arrival],
#else
    .mhe_arrival = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_stage = &slip_skid_steer_f_functions[slip_skid_steer_f_index_mhe_stage],
#else
    .mhe_stage = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_arrival_cost = &slip_skid_steer_f_functions[slip_skid_steer_f_index_mhe_arrival_cost],
#else
    .mhe_arrival_cost = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_stage_cost = &slip_skid_steer_f_functions[slip_skid_steer_f_index_mhe_stage_cost],
#else
    .mhe_stage_cost = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_factor0 = &slip_skid_steer_f_functions[slip_skid_steer_f_index_mhe_factor0],
#else
    .mhe_factor0 = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_factor = &slip_skid_steer_f_functions[slip_skid_steer_f_index_mhe_factor],
#else
    .mhe_factor = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_back = &slip_skid_steer_f_functions[slip_skid_steer_f_index_mhe_back],
#else
    .mhe_back = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_predict = &slip_skid_steer_f_functions[slip_skid_steer_f_index_mhe_predict],
#else
    .mhe_predict = NULL,
#endif
#if SLIPEST_WITH_SMO
    .smo_defaults = &slip_skid_steer_f_smo_defaults,
#else
    .smo_defaults = NULL,
#endif
#if SLIPEST_WITH_MHE
    .mhe_defaults = &slip_skid_steer_f_mhe_defaults,
#else
    .mhe_defaults = NULL,
#endif
    .health_defaults = &slip_skid_steer_f_health_defaults,
};
