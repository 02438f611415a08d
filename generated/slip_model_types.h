/*
 * slipest generated code: DO NOT EDIT (regenerate instead; edits are lost).
 *
 * model:      none (model-agnostic descriptor types, the same for every model)
 * estimator:  all (descriptor types: ekf, ukf, smo, mhe)
 * generator:  slipest.codegen, casadi 3.8.2
 * regenerate: slipest codegen --model all   (--out DIR for another folder)
 */
/*
 * Descriptor of a generated model, for the model-agnostic runtime (runtime_c/).
 *
 * Every generated folder holds this header and, per model M (e.g. skid_steer):
 *
 *   slip_M_model.h             dimension, index and work-size macros (SLIP_M_NX, SLIP_M_EKF_STEP_SZ_W ...),
 *                              extern const slip_model_d_t slip_M_model_d / slip_model_f_t slip_M_model_f
 *   slip_M_model_d.c, _f.c     the descriptor of the double / float build
 *   slip_M_<est>_d.c/.h, _f    the estimator's CasADi functions, C names slip_M_<function>_d / _f
 *   slip_math_f.h, slip_math_f.c   the float build's math (slip_sinf ...), called by the _f files
 *
 * A double build compiles the *_d.c files, a float build the *_f.c files; several models link into
 * one program (every external name carries the model prefix). The two precisions use distinct types
 * (slip_model_d_t / slip_model_f_t) so both can be included together; a runtime built for one
 * precision can alias one of them (e.g. typedef slip_model_f_t slip_model_t).
 *
 * Calling a function (CasADi's calling convention):
 *   const slip_function_d_t *fn = slip_skid_steer_model_d.ekf_step;   (NULL if not generated)
 *   const double *arg[SZ_ARG]; double *res[SZ_RES]; int32_t iw[SZ_IW]; double w[SZ_W];
 *   arg[i] = input i: fn->numel_in[i] values, dense, column-major (NULL reads as all zeros);
 *   res[i] = output i: fn->numel_out[i] values (NULL: not computed);
 *   fn->eval(arg, res, iw, w, 0) returns 0 on success.
 *   Size the arrays with the model's macros (SLIP_M_<FUNCTION>_SZ_ARG ... or SLIP_M_SZ_W_MAX ...) at
 *   compile time, or with fn->sz_arg ... at run time; arg and res need at least n_in / n_out entries.
 *   The generated code keeps no state and allocates nothing; mem is always 0.
 *
 * Leaving an estimator out (flash, build time): compile with -DSLIPEST_WITH_<EST>=0 (e.g.
 * SLIPEST_WITH_MHE=0); its slots are then NULL,
 * it is not in functions[], and its slip_M_<est>_<d|f>.c need not be compiled or linked.
 *
 * Estimator defaults: model->smo_defaults / mhe_defaults point to the estimator's run-time defaults
 * (slip_smo_defaults_<d|f>_t ..., below), written from the options dataclasses of models/ (SMOOptions,
 * MHEOptions): the runtime takes them for every setting its config leaves 0 / NULL. NULL where the
 * estimator is not generated for the model or is left out.
 *
 * The input and output order of each function is the Python Function's (models/<est>.py), e.g.
 * ekf_step: (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)
 * (L: the lower Cholesky factor of the covariance P = L L^T);
 * name_in / name_out hold the names for a run-time check.
 *
 * Model parameters (wheel radius, track width ...) are a run-time input of every function: its last
 * input "p", n_params values in the order of param_names (the Python ModelSpec's fields). The
 * generated functions therefore depend only on the model's structure, and spec_hash (the Python
 * Model.spec_hash) names that structure: every place where C and Python meet compares it.
 * param_default holds the values of the spec the code was generated from.
 */
#ifndef SLIP_MODEL_TYPES_H
#define SLIP_MODEL_TYPES_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Layout version of the structs below. */
#define SLIP_MODEL_TYPES_VERSION 7

/** Largest divergence window of the gate's health test (slipest.models.health.WINDOW_MAX). */
#define SLIP_HEALTH_WINDOW_MAX 64

/** The SMO runner's defaults (slipest.models.smo.SMOOptions, gains DEFAULT_GAINS[model]), double build. */
typedef struct slip_smo_defaults_d {
    int32_t n_gains;  /**< entries of gains (numel of smo_step's gains input) */
    const char *const *gain_names;  /**< name of each gain, e.g. "Lv" (n_gains entries) */
    const double *gains;  /**< the model's default gains (n_gains entries) */
    double cutoff_hz;  /**< low-pass cut-off (Hz) of the equivalent control */
    int32_t filter_method;  /**< discretisation of the low-pass filter (a slip_lpf_method_t) */
    int32_t order;  /**< order of the low-pass filter the step was generated for */
    const char *discretisation;  /**< the step's observer discretisation, "implicit" or "explicit" (generated into the step) */
    const char *slip_angle_channel;  /**< single wheel: the slip angle channel (generated) */
    double sin_min;  /**< single wheel, X form: hold threshold of |sin phi| (generated) */
    int32_t feedforward;  /**< skid-steer: 1 with the model's prediction fed forward (generated) */
    const char *on_stop;  /**< filters through a standstill, "freeze" or "flush" (generated) */
    double min_charge;  /**< filter charge needed before a slip is updated (generated) */
    const char *profile;  /**< "full" or "lean" (lean: first-order filters, smo_check generated, called once per check_period) */
    double check_period;  /**< lean profile: the window (s) of a Lyapunov check by smo_check */
} slip_smo_defaults_d_t;

/** The MHE runner's defaults (slipest.models.mhe.MHEOptions; N: the generated window), double build. */
typedef struct slip_mhe_defaults_d {
    int32_t N;  /**< window length in steps the functions were generated for (N+1 nodes) */
    int32_t max_iter;  /**< Gauss-Newton iteration budget per step */
    int32_t n_ls;  /**< line-search trials per iteration (full step + n_ls - 1 halvings) */
    double tol;  /**< convergence tolerance in state units (float: MHEOptions.float_tol) */
    double q_floor;  /**< floor of the window's process-noise intensities */
    double est_factor;  /**< error-estimate stop factor (projected_gn_loop's est_factor); < 0: off */
    double ls_beta;  /**< backtracking factor: trials at alpha = ls_beta, ls_beta^2, ... */
    double max_rate;  /**< contraction a converged iteration needs (step <= max_rate * previous) */
    double ls_sigma;  /**< Armijo constant of the line-search test (slipest.models.mhe.LS_SIGMA) */
    double ls_rtol;  /**< rounding allowance of the Armijo test, relative to 1 + |cost| (slipest.models.mhe.LS_RTOL; the float build uses its own) */
    double small_step;  /**< a full step this small is taken without the Armijo test (slipest.models.mhe.SMALL_STEP) */
    double eps_active;  /**< largest distance to a bound of an active variable (slipest.models.mhe.EPS_ACTIVE) */
    int32_t rti;  /**< 1: real-time iteration (one Gauss-Newton iteration per step), 0: converged */
} slip_mhe_defaults_d_t;

/** Gate and divergence-test defaults (slipest.models.health.HealthOptions; the model's measurement groups). */
typedef struct slip_health_defaults_d {
    double gate_probability;  /**< probability inside a group's chi-square gate (1: no gate) */
    int32_t reopen_after;  /**< consecutive rejections of a group after which it is accepted until it passes */
    int32_t divergence_window;  /**< measured steps in the divergence test's window */
    double divergence_probability;  /**< probability of the window's chi-square test (1: no test) */
    double start_reopen_s;  /**< s: held stretch after which a start re-opens a slip's covariance (inf: never) */
    int32_t n_groups;  /**< measurement groups (Model.measurement_groups) */
    const int32_t *group;  /**< nz: the group of each measurement */
    /* The quantiles of the default probabilities above (slipest.models.health.gate_thresholds,
     * divergence_constants): the runtime takes them when its probabilities are these, and needs no
     * quantile code then (SLIPEST_HEALTH_ANY_PROBABILITY=OFF) */
    int32_t n_gate_threshold;  /**< entries of gate_threshold: the largest group's size */
    const double *gate_threshold;  /**< gate of a group with k = 1..n_gate_threshold present channels (at index k - 1) */
    double divergence_z;  /**< normal quantile of divergence_probability */
    double divergence_z1;  /**< normal quantile of (1 + divergence_probability) / 2 */
    double divergence_chi2_2;  /**< chi-square quantile of divergence_probability with 2 degrees of freedom */
} slip_health_defaults_d_t;

/** Calling convention of a generated function, double build. */
typedef int (*slip_eval_d_fn)(const double **arg, double **res, int32_t *iw, double *w, int mem);

/** One generated CasADi function, double build. */
typedef struct slip_function_d {
    const char *name;                /**< function name, e.g. "ekf_step" */
    const char *estimator;           /**< estimator it belongs to, e.g. "ekf" */
    const char *c_name;              /**< C symbol of eval, e.g. "slip_skid_steer_ekf_step_d" */
    slip_eval_d_fn eval;             /**< the function */
    int32_t n_in, n_out;              /**< number of inputs / outputs */
    const char *const *name_in;      /**< n_in input names */
    const char *const *name_out;     /**< n_out output names */
    const int32_t *numel_in;         /**< n_in: values of each input (dense, column-major) */
    const int32_t *numel_out;        /**< n_out: values of each output (dense, column-major) */
    int32_t sz_arg, sz_res;          /**< entries of the arg / res pointer arrays */
    int32_t sz_iw, sz_w;             /**< elements of the integer / real work arrays */
} slip_function_d_t;

/** A generated model, double build. Arrays are const and live as long as the program. */
typedef struct slip_model_d {
    const char *name;                /**< model name, e.g. "skid_steer" */
    const char *spec_hash;           /**< slipest Model.spec_hash of the specification */
    const char *casadi_version;      /**< casadi version that generated the functions */
    int32_t nx, nu, nz;               /**< numbers of states, inputs, measurements */
    const char *const *state_names;        /**< nx */
    const char *const *input_names;        /**< nu */
    const char *const *measurement_names;  /**< nz */
    int32_t n_params;                /**< number of model parameters: the input "p" of every function */
    const char *const *param_names;        /**< n_params, the ModelSpec's fields in declaration order */
    const char *const *param_units;        /**< n_params, e.g. "m" ("" where the spec declares none) */
    const double *param_default;        /**< n_params: the parameters of the spec the code was generated from */
    int32_t n_slip;                  /**< number of slip states */
    const int32_t *slip_index;       /**< n_slip: state index of each slip state */
    const uint8_t *angle_state_mask;       /**< nx: 1 for an angle state (wrapped to (-pi, pi]) */
    const uint8_t *angle_measurement_mask; /**< nz: 1 for an angle measurement */
    const int32_t *translation_measurement; /**< nx: measurement reading this state as a plain translation
                                           (Model.translation_measurement), -1 if none */
    const double *state_lower;          /**< nx: lower bound per state (slip bounds; -HUGE_VAL(F) elsewhere) */
    const double *state_upper;          /**< nx: upper bound per state (HUGE_VAL(F) elsewhere) */
    /* physical ranges of the inputs (slipest.models.ranges): outside, SLIP_ERR_RANGE and nothing changes */
    const double *input_lower;          /**< nu: lowest value of each input */
    const double *input_upper;          /**< nu: highest value of each input */
    const double *measurement_lower;    /**< nz: lowest value of each measurement (the range of the state it reads) */
    const double *measurement_upper;    /**< nz: highest value of each measurement */
    const double *state_range_lower;    /**< nx: lowest value of each state in x0 (the slip bounds for the slips) */
    const double *state_range_upper;    /**< nx: highest value of each state in x0 */
    const double *param_lower;          /**< n_params: lowest value of each model parameter */
    const double *param_upper;          /**< n_params: highest value of each model parameter */
    int32_t course_state;           /**< heading state initialised from a ground velocity's course where no
                                           measurement gives it (Model.course_heading), -1 if none */
    int32_t course_east, course_north; /**< the measurements of that ground velocity (east, north) */
    double course_min_speed;            /**< slowest ground velocity whose course is used (ranges.COURSE_MIN_SPEED) */
    double dt_max;                      /**< largest step (s): dt in (0, dt_max] */
    double variance_min;                /**< smallest r and P0 diagonal entry */
    double variance_max;                /**< largest q, r and P0 diagonal entry */
    int has_default_tuning;          /**< 1 if q, r and p0 below are set, 0 (NULLs) if the model has none */
    const double *q;                    /**< nx: process noise intensity, Q = diag(q) dt */
    const double *r;                    /**< nz: measurement noise variance, R = diag(r) */
    const double *p0;                   /**< nx*nx, column-major: initial covariance */
    int32_t n_functions;             /**< number of generated functions */
    const slip_function_d_t *functions; /**< all of them, in estimator registry order */
    const slip_function_d_t *ekf_step;  /**< ekf: ekf_step, NULL if not generated */
    const slip_function_d_t *ekf_gate;  /**< ekf: ekf_gate, NULL if not generated */
    const slip_function_d_t *ukf_step;  /**< ukf: ukf_step, NULL if not generated */
    const slip_function_d_t *ukf_gate;  /**< ukf: ukf_gate, NULL if not generated */
    const slip_function_d_t *smo_init;  /**< smo: smo_init, NULL if not generated */
    const slip_function_d_t *smo_step;  /**< smo: smo_step, NULL if not generated */
    const slip_function_d_t *smo_check;  /**< smo: smo_check, NULL if not generated */
    const slip_function_d_t *smo_gate;  /**< smo: smo_gate, NULL if not generated */
    const slip_function_d_t *mhe_arrival;  /**< mhe: mhe_arrival, NULL if not generated */
    const slip_function_d_t *mhe_stage;  /**< mhe: mhe_stage, NULL if not generated */
    const slip_function_d_t *mhe_arrival_cost;  /**< mhe: mhe_arrival_cost, NULL if not generated */
    const slip_function_d_t *mhe_stage_cost;  /**< mhe: mhe_stage_cost, NULL if not generated */
    const slip_function_d_t *mhe_factor0;  /**< mhe: mhe_factor0, NULL if not generated */
    const slip_function_d_t *mhe_factor;  /**< mhe: mhe_factor, NULL if not generated */
    const slip_function_d_t *mhe_back;  /**< mhe: mhe_back, NULL if not generated */
    const slip_function_d_t *mhe_predict;  /**< mhe: mhe_predict, NULL if not generated */
    const slip_smo_defaults_d_t *smo_defaults;  /**< smo: its defaults, NULL if not generated */
    const slip_mhe_defaults_d_t *mhe_defaults;  /**< mhe: its defaults, NULL if not generated */
    const slip_health_defaults_d_t *health_defaults;  /**< gate and divergence test defaults (slipest.models.health) */
} slip_model_d_t;

/** The SMO runner's defaults (slipest.models.smo.SMOOptions, gains DEFAULT_GAINS[model]), float build. */
typedef struct slip_smo_defaults_f {
    int32_t n_gains;  /**< entries of gains (numel of smo_step's gains input) */
    const char *const *gain_names;  /**< name of each gain, e.g. "Lv" (n_gains entries) */
    const float *gains;  /**< the model's default gains (n_gains entries) */
    float cutoff_hz;  /**< low-pass cut-off (Hz) of the equivalent control */
    int32_t filter_method;  /**< discretisation of the low-pass filter (a slip_lpf_method_t) */
    int32_t order;  /**< order of the low-pass filter the step was generated for */
    const char *discretisation;  /**< the step's observer discretisation, "implicit" or "explicit" (generated into the step) */
    const char *slip_angle_channel;  /**< single wheel: the slip angle channel (generated) */
    float sin_min;  /**< single wheel, X form: hold threshold of |sin phi| (generated) */
    int32_t feedforward;  /**< skid-steer: 1 with the model's prediction fed forward (generated) */
    const char *on_stop;  /**< filters through a standstill, "freeze" or "flush" (generated) */
    float min_charge;  /**< filter charge needed before a slip is updated (generated) */
    const char *profile;  /**< "full" or "lean" (lean: first-order filters, smo_check generated, called once per check_period) */
    float check_period;  /**< lean profile: the window (s) of a Lyapunov check by smo_check */
} slip_smo_defaults_f_t;

/** The MHE runner's defaults (slipest.models.mhe.MHEOptions; N: the generated window), float build. */
typedef struct slip_mhe_defaults_f {
    int32_t N;  /**< window length in steps the functions were generated for (N+1 nodes) */
    int32_t max_iter;  /**< Gauss-Newton iteration budget per step */
    int32_t n_ls;  /**< line-search trials per iteration (full step + n_ls - 1 halvings) */
    float tol;  /**< convergence tolerance in state units (float: MHEOptions.float_tol) */
    float q_floor;  /**< floor of the window's process-noise intensities */
    float est_factor;  /**< error-estimate stop factor (projected_gn_loop's est_factor); < 0: off */
    float ls_beta;  /**< backtracking factor: trials at alpha = ls_beta, ls_beta^2, ... */
    float max_rate;  /**< contraction a converged iteration needs (step <= max_rate * previous) */
    float ls_sigma;  /**< Armijo constant of the line-search test (slipest.models.mhe.LS_SIGMA) */
    float ls_rtol;  /**< rounding allowance of the Armijo test, relative to 1 + |cost| (slipest.models.mhe.LS_RTOL; the float build uses its own) */
    float small_step;  /**< a full step this small is taken without the Armijo test (slipest.models.mhe.SMALL_STEP) */
    float eps_active;  /**< largest distance to a bound of an active variable (slipest.models.mhe.EPS_ACTIVE) */
    int32_t rti;  /**< 1: real-time iteration (one Gauss-Newton iteration per step), 0: converged */
} slip_mhe_defaults_f_t;

/** Gate and divergence-test defaults (slipest.models.health.HealthOptions; the model's measurement groups). */
typedef struct slip_health_defaults_f {
    float gate_probability;  /**< probability inside a group's chi-square gate (1: no gate) */
    int32_t reopen_after;  /**< consecutive rejections of a group after which it is accepted until it passes */
    int32_t divergence_window;  /**< measured steps in the divergence test's window */
    float divergence_probability;  /**< probability of the window's chi-square test (1: no test) */
    float start_reopen_s;  /**< s: held stretch after which a start re-opens a slip's covariance (inf: never) */
    int32_t n_groups;  /**< measurement groups (Model.measurement_groups) */
    const int32_t *group;  /**< nz: the group of each measurement */
    /* The quantiles of the default probabilities above (slipest.models.health.gate_thresholds,
     * divergence_constants): the runtime takes them when its probabilities are these, and needs no
     * quantile code then (SLIPEST_HEALTH_ANY_PROBABILITY=OFF) */
    int32_t n_gate_threshold;  /**< entries of gate_threshold: the largest group's size */
    const float *gate_threshold;  /**< gate of a group with k = 1..n_gate_threshold present channels (at index k - 1) */
    float divergence_z;  /**< normal quantile of divergence_probability */
    float divergence_z1;  /**< normal quantile of (1 + divergence_probability) / 2 */
    float divergence_chi2_2;  /**< chi-square quantile of divergence_probability with 2 degrees of freedom */
} slip_health_defaults_f_t;

/** Calling convention of a generated function, float build. */
typedef int (*slip_eval_f_fn)(const float **arg, float **res, int32_t *iw, float *w, int mem);

/** One generated CasADi function, float build. */
typedef struct slip_function_f {
    const char *name;                /**< function name, e.g. "ekf_step" */
    const char *estimator;           /**< estimator it belongs to, e.g. "ekf" */
    const char *c_name;              /**< C symbol of eval, e.g. "slip_skid_steer_ekf_step_f" */
    slip_eval_f_fn eval;             /**< the function */
    int32_t n_in, n_out;              /**< number of inputs / outputs */
    const char *const *name_in;      /**< n_in input names */
    const char *const *name_out;     /**< n_out output names */
    const int32_t *numel_in;         /**< n_in: values of each input (dense, column-major) */
    const int32_t *numel_out;        /**< n_out: values of each output (dense, column-major) */
    int32_t sz_arg, sz_res;          /**< entries of the arg / res pointer arrays */
    int32_t sz_iw, sz_w;             /**< elements of the integer / real work arrays */
} slip_function_f_t;

/** A generated model, float build. Arrays are const and live as long as the program. */
typedef struct slip_model_f {
    const char *name;                /**< model name, e.g. "skid_steer" */
    const char *spec_hash;           /**< slipest Model.spec_hash of the specification */
    const char *casadi_version;      /**< casadi version that generated the functions */
    int32_t nx, nu, nz;               /**< numbers of states, inputs, measurements */
    const char *const *state_names;        /**< nx */
    const char *const *input_names;        /**< nu */
    const char *const *measurement_names;  /**< nz */
    int32_t n_params;                /**< number of model parameters: the input "p" of every function */
    const char *const *param_names;        /**< n_params, the ModelSpec's fields in declaration order */
    const char *const *param_units;        /**< n_params, e.g. "m" ("" where the spec declares none) */
    const float *param_default;        /**< n_params: the parameters of the spec the code was generated from */
    int32_t n_slip;                  /**< number of slip states */
    const int32_t *slip_index;       /**< n_slip: state index of each slip state */
    const uint8_t *angle_state_mask;       /**< nx: 1 for an angle state (wrapped to (-pi, pi]) */
    const uint8_t *angle_measurement_mask; /**< nz: 1 for an angle measurement */
    const int32_t *translation_measurement; /**< nx: measurement reading this state as a plain translation
                                           (Model.translation_measurement), -1 if none */
    const float *state_lower;          /**< nx: lower bound per state (slip bounds; -HUGE_VAL(F) elsewhere) */
    const float *state_upper;          /**< nx: upper bound per state (HUGE_VAL(F) elsewhere) */
    /* physical ranges of the inputs (slipest.models.ranges): outside, SLIP_ERR_RANGE and nothing changes */
    const float *input_lower;          /**< nu: lowest value of each input */
    const float *input_upper;          /**< nu: highest value of each input */
    const float *measurement_lower;    /**< nz: lowest value of each measurement (the range of the state it reads) */
    const float *measurement_upper;    /**< nz: highest value of each measurement */
    const float *state_range_lower;    /**< nx: lowest value of each state in x0 (the slip bounds for the slips) */
    const float *state_range_upper;    /**< nx: highest value of each state in x0 */
    const float *param_lower;          /**< n_params: lowest value of each model parameter */
    const float *param_upper;          /**< n_params: highest value of each model parameter */
    int32_t course_state;           /**< heading state initialised from a ground velocity's course where no
                                           measurement gives it (Model.course_heading), -1 if none */
    int32_t course_east, course_north; /**< the measurements of that ground velocity (east, north) */
    float course_min_speed;            /**< slowest ground velocity whose course is used (ranges.COURSE_MIN_SPEED) */
    float dt_max;                      /**< largest step (s): dt in (0, dt_max] */
    float variance_min;                /**< smallest r and P0 diagonal entry */
    float variance_max;                /**< largest q, r and P0 diagonal entry */
    int has_default_tuning;          /**< 1 if q, r and p0 below are set, 0 (NULLs) if the model has none */
    const float *q;                    /**< nx: process noise intensity, Q = diag(q) dt */
    const float *r;                    /**< nz: measurement noise variance, R = diag(r) */
    const float *p0;                   /**< nx*nx, column-major: initial covariance */
    int32_t n_functions;             /**< number of generated functions */
    const slip_function_f_t *functions; /**< all of them, in estimator registry order */
    const slip_function_f_t *ekf_step;  /**< ekf: ekf_step, NULL if not generated */
    const slip_function_f_t *ekf_gate;  /**< ekf: ekf_gate, NULL if not generated */
    const slip_function_f_t *ukf_step;  /**< ukf: ukf_step, NULL if not generated */
    const slip_function_f_t *ukf_gate;  /**< ukf: ukf_gate, NULL if not generated */
    const slip_function_f_t *smo_init;  /**< smo: smo_init, NULL if not generated */
    const slip_function_f_t *smo_step;  /**< smo: smo_step, NULL if not generated */
    const slip_function_f_t *smo_check;  /**< smo: smo_check, NULL if not generated */
    const slip_function_f_t *smo_gate;  /**< smo: smo_gate, NULL if not generated */
    const slip_function_f_t *mhe_arrival;  /**< mhe: mhe_arrival, NULL if not generated */
    const slip_function_f_t *mhe_stage;  /**< mhe: mhe_stage, NULL if not generated */
    const slip_function_f_t *mhe_arrival_cost;  /**< mhe: mhe_arrival_cost, NULL if not generated */
    const slip_function_f_t *mhe_stage_cost;  /**< mhe: mhe_stage_cost, NULL if not generated */
    const slip_function_f_t *mhe_factor0;  /**< mhe: mhe_factor0, NULL if not generated */
    const slip_function_f_t *mhe_factor;  /**< mhe: mhe_factor, NULL if not generated */
    const slip_function_f_t *mhe_back;  /**< mhe: mhe_back, NULL if not generated */
    const slip_function_f_t *mhe_predict;  /**< mhe: mhe_predict, NULL if not generated */
    const slip_smo_defaults_f_t *smo_defaults;  /**< smo: its defaults, NULL if not generated */
    const slip_mhe_defaults_f_t *mhe_defaults;  /**< mhe: its defaults, NULL if not generated */
    const slip_health_defaults_f_t *health_defaults;  /**< gate and divergence test defaults (slipest.models.health) */
} slip_model_f_t;

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* SLIP_MODEL_TYPES_H */
