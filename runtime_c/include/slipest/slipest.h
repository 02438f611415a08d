/**
 * @file slipest.h
 * @brief slipest C runtime: model-agnostic EKF / UKF / SMO / MHE runners over generated CasADi step functions.
 *
 * The runtime holds the estimator state and calls the step function that `slipest codegen` generated
 * for a model (generated/slip_<model>_*.c). Everything model-specific (dimensions, step functions,
 * default tuning) comes from the model descriptor (slip_model_types.h); the runtime never names a model.
 *
 * Usage:
 * @code
 *   const slip_model_t *m = slip_find_model("skid_steer");
 *   slip_ekf_t ekf;                                  // caller-owned, scratch space inside, no malloc
 *   slip_ekf_config_t cfg = {0};                     // NULL q/r/p0: the model's default tuning
 *   cfg.params = vehicle_params;                     // NULL: the parameters it was generated with
 *   slip_real_t x0[SLIP_NX_MAX];
 *   slip_initial_state(m, z0, mask0, x0);            // measured states copied, slips 0
 *   cfg.x0 = x0;
 *   if (slip_ekf_init(&ekf, m, &cfg) != SLIP_OK) ...;
 *   slip_ekf_out_t out;
 *   slip_status_t s = slip_ekf_step(&ekf, u, z, mask, dt, &out);
 *   if (slip_status_is_error(s)) ...;                // state unchanged
 *   else use out.x; out.warnings holds every warning bit of the step
 * @endcode
 *
 * Status convention: every function returns a ::slip_status_t. Errors are negative; a rejected call
 * leaves the estimator exactly as it was (results are computed into scratch space and copied only when
 * the whole step is accepted). Success is SLIP_OK or a positive warning: a step can raise several
 * warnings at once, so the step's out struct carries all of them as a bitmask (`warnings`, the same
 * bits as Python's slipest.models.estimator.Status) and the return value is the most severe one
 * (SLIP_WARNINGS_BY_SEVERITY). The codes, their bits and names are generated from one table
 * (slipest.models.status) into slip_status.h.
 *
 * Time convention (as in Python): a step predicts over dt with the input u that acted over the
 * interval, then corrects with the measurement z taken at its end.
 *
 * Thread safety: no mutable globals; distinct estimator structs can be used from distinct threads.
 */
#ifndef SLIPEST_SLIPEST_H
#define SLIPEST_SLIPEST_H

#include <stddef.h>
#include <stdint.h>

#include "slipest/slipest_config.h"
#include "slip_model_types.h"
#include "slip_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------------------------------ */
/** @name Precision                                                                                 */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
#if SLIP_REAL_IS_FLOAT
typedef float slip_real_t;                  /**< real type of this build (SLIPEST_PRECISION=float) */
typedef slip_model_f_t slip_model_t;        /**< model descriptor of this precision */
typedef slip_function_f_t slip_function_t;  /**< generated function descriptor of this precision */
typedef slip_smo_defaults_f_t slip_smo_defaults_t; /**< SMO defaults of a model descriptor, this precision */
typedef slip_mhe_defaults_f_t slip_mhe_defaults_t; /**< MHE defaults of a model descriptor, this precision */
typedef slip_health_defaults_f_t slip_health_defaults_t; /**< gate/divergence defaults of a model descriptor */
#else
typedef double slip_real_t;                 /**< real type of this build (SLIPEST_PRECISION=double) */
typedef slip_model_d_t slip_model_t;        /**< model descriptor of this precision */
typedef slip_function_d_t slip_function_t;  /**< generated function descriptor of this precision */
typedef slip_smo_defaults_d_t slip_smo_defaults_t; /**< SMO defaults of a model descriptor, this precision */
typedef slip_mhe_defaults_d_t slip_mhe_defaults_t; /**< MHE defaults of a model descriptor, this precision */
typedef slip_health_defaults_d_t slip_health_defaults_t; /**< gate/divergence defaults of a model descriptor */
#endif
/**@}*/

/* ------------------------------------------------------------------------------------------------ */
/** @name Status                                                                                    */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
/* slip_status_t, SLIP_WARNING_MASK and the order of severity: slip_status.h (generated). */

/** 1 if @p s is an error (negative), else 0. */
int slip_status_is_error(slip_status_t s);
/** Static name of a status, e.g. "SLIP_ERR_ARGUMENT" ("SLIP_UNKNOWN" for other values). */
const char *slip_status_name(slip_status_t s);
/** The return code for a warning bitmask: SLIP_OK or its most severe warning. */
slip_status_t slip_status_from_warnings(uint32_t warnings);
/**@}*/

/* ------------------------------------------------------------------------------------------------ */
/** @name Models compiled into this library                                                          */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
/** Number of models compiled in (cache variable SLIPEST_MODELS). */
int slip_model_count(void);
/** Model @p i (0 <= i < slip_model_count()), NULL if out of range. */
const slip_model_t *slip_model_at(int i);
/** Model called @p name, NULL if not compiled in. */
const slip_model_t *slip_find_model(const char *name);
/** Generated function @p name (e.g. "ekf_step") of @p model, NULL if not generated. */
const slip_function_t *slip_model_function(const slip_model_t *model, const char *name);
/**
 * Checks that @p model was generated from the model structure the caller expects: SLIP_OK if its
 * spec_hash (Python's Model.spec_hash: states, inputs, measurements, parameter names and equations,
 * not parameter values) equals @p expected_hash, SLIP_ERR_MODEL if not (regenerate the C), and
 * SLIP_ERR_ARGUMENT for a NULL argument. Call it where a model description from elsewhere (a vehicle
 * file, the Python side) meets the compiled code.
 */
slip_status_t slip_model_check_hash(const slip_model_t *model, const char *expected_hash);
/** Index of model parameter @p name (an entry of model->param_names), -1 if none. */
int slip_param_index(const slip_model_t *model, const char *name);
/** Index of state / input / measurement called @p name, -1 if none. */
int slip_state_index(const slip_model_t *model, const char *name);
/** @copydoc slip_state_index */
int slip_input_index(const slip_model_t *model, const char *name);
/** @copydoc slip_state_index */
int slip_measurement_index(const slip_model_t *model, const char *name);

/**
 * First guess of the state from one measurement, as Python's Model.initial_state: states that are
 * measured directly (same name) are copied from @p z0 where @p mask0 is 1 (NULL: all 1) and the
 * value is finite; a heading no measurement gives is the course of the measured ground velocity when
 * the model has one (model->course_state) and it is at least model->course_min_speed; everything
 * else (slips) is 0. @p x0 receives model->nx values.
 */
slip_status_t slip_initial_state(const slip_model_t *model, const slip_real_t *z0, const uint8_t *mask0,
                                 slip_real_t *x0);
/**@}*/

/* ------------------------------------------------------------------------------------------------ */
/** @name Scratch space                                                                              */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
/** Work arrays of one ekf_step / ukf_step call, sized for every model of this build (slipest_config.h). */
typedef struct slip_kalman_work {
    const slip_real_t *arg[SLIP_KALMAN_SZ_ARG_MAX];   /**< input pointers */
    slip_real_t *res[SLIP_KALMAN_SZ_RES_MAX];         /**< output pointers */
    int32_t iw[SLIP_KALMAN_SZ_IW_MAX];                /**< integer work */
    slip_real_t w[SLIP_KALMAN_SZ_W_MAX];              /**< real work */
    slip_real_t out[SLIP_KALMAN_OUT_TOTAL_MAX];       /**< all outputs of one call, before they are accepted */
    slip_real_t z[SLIP_NZ_MAX];                       /**< measurement with masked entries zeroed */
    slip_real_t mask[SLIP_NZ_MAX];                    /**< mask as reals */
    slip_real_t mask_used[SLIP_NZ_MAX];               /**< the mask after the gate */
    slip_real_t group_nis[SLIP_NZ_MAX];               /**< the gate function's output */
    slip_real_t dt;                                   /**< dt as an input array */
} slip_kalman_work_t;

/** Work arrays of one smo_init / smo_step call, sized for every model of this build. */
typedef struct slip_smo_work {
    const slip_real_t *arg[SLIP_SMO_SZ_ARG_MAX];      /**< input pointers */
    slip_real_t *res[SLIP_SMO_SZ_RES_MAX];            /**< output pointers */
    int32_t iw[SLIP_SMO_SZ_IW_MAX];                   /**< integer work */
    slip_real_t w[SLIP_SMO_SZ_W_MAX];                 /**< real work */
    slip_real_t out[SLIP_SMO_OUT_TOTAL_MAX];          /**< all outputs of one call, before they are accepted */
    slip_real_t xo_check[SLIP_SMO_IN_NUMEL_MAX];      /**< lean: smo_check's observer state, before it is accepted */
    slip_real_t z[SLIP_NZ_MAX];                       /**< measurement with masked entries zeroed */
    slip_real_t mask[SLIP_NZ_MAX];                    /**< mask as reals (after the gate: the step's) */
    slip_real_t read[SLIP_NZ_MAX];                    /**< the observer's channels of the mask, then gated */
    slip_real_t group_nis[SLIP_NZ_MAX];               /**< smo_gate: per measurement group */
    slip_real_t channel_nis[SLIP_NZ_MAX];             /**< smo_gate: per observer channel */
    slip_real_t dt;                                   /**< dt as an input array */
    const slip_real_t *gate_arg[SLIP_SMO_SZ_ARG_MAX]; /**< smo_gate's input pointers */
    slip_real_t *gate_res[SLIP_SMO_SZ_RES_MAX];       /**< and output pointers */
    const void *bound_self;                           /**< the slip_smo_t the fixed pointers of arg, res, gate_arg
                                                           and gate_res point into (another: a copied struct, rebound) */
    const void *bound_out;                            /**< the outputs res points to (out, or this work; NULL: none) */
} slip_smo_work_t;

/** Work arrays of the MHE: the generated stage functions' calls, the window's Gauss-Newton system (block
 *  tridiagonal, one nx x nx diagonal and one coupling block per node) and the arrival-cost EKF step. */
typedef struct slip_mhe_work {
    const slip_real_t *arg[SLIP_MHE_SZ_ARG_MAX];      /**< input pointers of a stage function */
    slip_real_t *res[SLIP_MHE_SZ_RES_MAX];            /**< output pointers of a stage function */
    int32_t iw[SLIP_MHE_SZ_IW_MAX];                   /**< integer work */
    slip_real_t w[SLIP_MHE_SZ_W_MAX];                 /**< real work */
    slip_real_t out[2 * SLIP_NX_MAX];                 /**< mhe_stage's g and g_acc, alternately (mhe_system) */
    slip_real_t Xbuf[2][SLIP_NX_MAX * SLIP_MHE_NODES_MAX]; /**< X and X1 (a step swaps them) */
    slip_real_t *X;                                   /**< current GN iterate (nx, N+1) */
    slip_real_t *X1;                                  /**< the iteration's trial point (nx, N+1) */
    slip_real_t G[SLIP_NX_MAX * SLIP_MHE_NODES_MAX];  /**< gradient J^T r (nx, N+1) */
    slip_real_t D[SLIP_NX_MAX * SLIP_MHE_NODES_MAX];  /**< Gauss-Newton direction (nx, N+1) */
    slip_real_t GA[SLIP_NX_MAX * SLIP_MHE_NODES_MAX]; /**< the gradient on the active set, 0 elsewhere */
    slip_real_t hd[SLIP_NX_MAX * SLIP_MHE_NODES_MAX]; /**< diagonal of J^T J */
    slip_real_t inv[SLIP_NX_MAX * SLIP_MHE_NODES_MAX]; /**< reciprocal diagonals of the block factors */
    slip_real_t Y[SLIP_NX_MAX * SLIP_MHE_NODES_MAX];  /**< forward substitution of the block factorisation */
    slip_real_t B[SLIP_NX_MAX * SLIP_MHE_NODES_MAX];  /**< right-hand side of the reduced system */
    /** per node j, the diagonal block of J^T J in two terms: stage j's H_cc (node 0: the arrival cost's)
     *  and stage j+1's H_pp; then those of the reduced system (nx*nx each) */
    slip_real_t Hc[SLIP_NX_MAX * SLIP_NX_MAX * SLIP_MHE_NODES_MAX];
    slip_real_t Hp[SLIP_NX_MAX * SLIP_NX_MAX * SLIP_MHE_NODES_MAX];
    /** per node j >= 1, the block (j-1, j) of J^T J (nx*nx each) */
    slip_real_t He[SLIP_NX_MAX * SLIP_NX_MAX * SLIP_MHE_NODES_MAX];
    /** per node, the block Cholesky factor of the reduced system and its coupling block C_j^T (nx*nx each) */
    slip_real_t Lf[SLIP_NX_MAX * SLIP_NX_MAX * SLIP_MHE_NODES_MAX];
    slip_real_t Ct[SLIP_NX_MAX * SLIP_NX_MAX * SLIP_MHE_NODES_MAX];
    slip_real_t blk0[SLIP_NX_MAX * SLIP_NX_MAX];      /**< zeros (node N's successor in the back substitution) */
    uint8_t act[SLIP_NX_MAX * SLIP_MHE_NODES_MAX];    /**< 1 for an active bound (Bertsekas' projected active set) */
    uint8_t node_act[SLIP_MHE_NODES_MAX];             /**< 1 for a node with an active bound (its blocks reduced) */
    slip_real_t dec;                                  /**< predicted decrease on the free variables */
    slip_real_t f_sys;                                /**< the cost at the point of the system in G, Hc, ... */
    int32_t sys_valid;                                /**< 1: G, Hc, Hp, He hold the system at the iterate X */
    int32_t x1_finite;                                /**< 1: mhe_iteration found every |X1 - X| finite */
    slip_real_t Mwin[SLIP_NZ_MAX * SLIP_MHE_NODES_MAX]; /**< mask of the window (inactive nodes and node 0: 0) */
    const slip_real_t *mwin;                          /**< the stages' mask: Mwin, or M once the window is full */
    slip_real_t node[SLIP_MHE_NODES_MAX];             /**< 1 for a node holding a sample, 0 for an inactive one */
    slip_real_t x_ekf[SLIP_NX_MAX];                   /**< the EKF step's estimate (fallback) */
    slip_real_t obs[SLIP_NX_MAX];                     /**< the EKF step's observability flags */
    slip_real_t L_new[SLIP_NX_MAX * SLIP_NX_MAX];     /**< the EKF step's covariance factor */
    slip_real_t x_pred[SLIP_NX_MAX];                  /**< the new node's prediction (mhe_predict) */
    slip_real_t row[SLIP_NX_MAX];                     /**< per state, the largest step over the nodes */
    slip_real_t prev_row[SLIP_NX_MAX];                /**< the same of the previous (full) step */
    uint32_t held;                                    /**< the EKF step's held warnings (stopped, unobserved) */
    slip_kalman_work_t ekf;                           /**< the arrival-cost / fallback EKF step */
} slip_mhe_work_t;
/**@}*/

/* ------------------------------------------------------------------------------------------------ */
/** @name Health: innovation gate, divergence test, counters (EKF, UKF, SMO, MHE)                    */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
/**
 * Gate and divergence settings (Python's slipest.models.health.HealthOptions; its module docstring
 * gives the rules). 0 members take the model's health_defaults (the Python defaults).
 *
 * The chi-square thresholds of the default probabilities come from the descriptor (computed by Python);
 * other probabilities are computed at init (normal quantile: erfc, exp, log). A runtime built with
 * SLIPEST_HEALTH_ANY_PROBABILITY=OFF (SLIP_HEALTH_ANY_PROBABILITY 0: no quantile code, smaller flash)
 * accepts only the default probabilities or 1 (off); any other gate or divergence probability is
 * SLIP_ERR_ARGUMENT at init. A float build checks the settings (ranges, defaults) on their values rounded
 * to float, the values it computes with.
 */
typedef struct slip_health_config {
    double gate_probability;        /**< probability inside a group's chi-square gate, in [0.5, 1] (1: no gate) */
    int32_t reopen_after;           /**< consecutive rejections of a group after which it is accepted until it
                                         passes again, >= 1 */
    int32_t divergence_window;      /**< measured steps in the divergence window, 1..SLIP_HEALTH_WINDOW_MAX */
    double divergence_probability;  /**< probability of the window's chi-square test, in [0.5, 1] (1: no test) */
    double start_reopen_s;          /**< s: a held slip observable again after a held stretch at least this long
                                         gets its prior covariance back (> 0; HUGE_VAL: never; the SMO, with no
                                         covariance, refuses a finite one: SLIP_ERR_ARGUMENT) */
} slip_health_config_t;

/** Counters since the last init or reset (Python's RunResult.health). */
typedef struct slip_health_counters {
    uint32_t steps;                        /**< accepted steps */
    uint32_t gated_steps;                  /**< steps with SLIP_WARN_GATED */
    uint32_t reopened;                     /**< group acceptances forced by reopen_after */
    uint32_t diverged_steps;               /**< steps with SLIP_WARN_DIVERGED */
    uint32_t rejected_steps;               /**< steps rejected by their result (not positive definite, non-finite, eval) */
    uint32_t start_reopened;               /**< slips re-opened to their prior at a start (start_reopen_s) */
    uint32_t gated_channels[SLIP_NZ_MAX];  /**< nz: per measurement, the steps it was gated out */
} slip_health_counters_t;

/** Gate and divergence state of an estimator (inside slip_kalman_t, slip_smo_t, slip_mhe_t); private. */
typedef struct slip_health {
    slip_real_t threshold[SLIP_NZ_MAX + 1];       /**< gate by the number of present channels of a group */
    slip_real_t div_chi2_2;                       /**< divergence probability p: chi-square quantile with 2 degrees
                                                       of freedom (HUGE_VAL(F): no test) */
    slip_real_t div_z, div_z1;                    /**< normal quantiles of p and (1 + p) / 2 */
    int32_t reopen_after, window, n_groups;       /**< settings, groups */
    slip_real_t start_reopen_s;                   /**< setting: held stretch (s) after which a start re-opens */
    slip_real_t standing[SLIP_NX_MAX];            /**< per state: seconds of the current held stretch (slips) */
    const int32_t *group;                         /**< nz: group of each measurement (the descriptor's) */
    int32_t consecutive[SLIP_NZ_MAX];             /**< per group: consecutive rejections */
    slip_real_t ring_nis[SLIP_HEALTH_WINDOW_MAX]; /**< the window's NIS */
    uint8_t ring_dof[SLIP_HEALTH_WINDOW_MAX];     /**< and their measured channels (nz < 256) */
    int32_t ring_count, ring_pos;                 /**< entries, next slot */
    slip_real_t ring_prefix;                      /**< ring_nis[0] + ... + ring_nis[ring_pos - 1], summed in that order */
    int32_t ring_dof_total;                       /**< the sum of ring_dof */
    slip_health_counters_t counters;              /**< counters */
} slip_health_t;
/**@}*/

/* ------------------------------------------------------------------------------------------------ */
/** @name Kalman filters (EKF, UKF)                                                                  */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
/**
 * Configuration of an EKF or UKF. NULL members take the model's default tuning (an error if the
 * model has none, see slip_model_t::has_default_tuning). Arrays are read during init only.
 */
typedef struct slip_kalman_config {
    const slip_real_t *q;   /**< nx: process noise intensity, Q = diag(q) dt; finite, >= 0 */
    const slip_real_t *r;   /**< nz: measurement noise variance, R = diag(r); finite, > 0 */
    const slip_real_t *p0;  /**< nx*nx column-major: initial covariance; finite, symmetric, positive definite
                                 (its plain Cholesky factorisation must succeed: no tolerance) */
    const slip_real_t *x0;  /**< nx: initial state (NULL: zeros; see slip_initial_state) */
    const slip_real_t *params; /**< model->n_params: the vehicle's model parameters in param_names order
                                    (NULL: model->param_default); finite */
    slip_health_config_t health; /**< gate and divergence test (0 members: the model's health_defaults) */
} slip_kalman_config_t;

/** Result of one Kalman step (written only when the step succeeds). */
typedef struct slip_kalman_out {
    slip_real_t x[SLIP_NX_MAX];            /**< nx: state estimate after the step */
    slip_real_t p_diag[SLIP_NX_MAX];       /**< nx: diagonal of the covariance after the step */
    slip_real_t innovation[SLIP_NZ_MAX];   /**< nz: masked innovation (angles wrapped) */
    slip_real_t observable[SLIP_NX_MAX];   /**< nx: 1 where the state was observable, 0 where held */
    slip_real_t nis;                       /**< normalised innovation squared */
    slip_real_t min_pivot;                 /**< smallest pivot (squared diagonal) of the step's covariance factors
                                                (predicted, innovation, updated); > 0 on every accepted step */
    uint8_t mask_used[SLIP_NZ_MAX];        /**< nz: the mask of the update, after the gate */
    uint32_t warnings;                     /**< bitmask of SLIP_WARN_* of this step */
} slip_kalman_out_t;

/**
 * Local origin of the Kalman filters (default: on in the float build, off in the double build).
 * States that a measurement reads as a plain translation (slip_model_t::translation_measurement: the
 * positions, a cumulative wheel angle) are stored relative to an origin that moves by whole units so
 * that they stay below 1 in magnitude, and the measurements are shifted alike; the estimators are
 * invariant under that shift. Float resolves 30 m to 2e-6 m, a value below 1 m to 6e-8 m: the rounding
 * of the stored positions was most of the float build's slip error. The shifts are exact while
 * |origin| < 2^24 (16,777 km; a cumulative wheel angle at 10 rad/s gets there in 19 days). Off, the
 * double build computes exactly what the Python reference computes. The MHE keeps its whole window
 * (trajectory, measurements, arrival-cost means, warm start) relative to such an origin too, for the
 * translation states whose bounds are infinite (a bounded one is left in model coordinates).
 */
#ifndef SLIP_LOCAL_ORIGIN
#define SLIP_LOCAL_ORIGIN SLIP_REAL_IS_FLOAT
#endif

/** State of a Kalman filter. Caller-owned; treat the members as private. */
typedef struct slip_kalman {
    uint32_t magic;                        /**< set by init */
    const slip_model_t *model;             /**< the model */
    const slip_function_t *step;           /**< its ekf_step / ukf_step */
    const slip_function_t *gate;           /**< its ekf_gate / ukf_gate (NULL with the gate off) */
    slip_health_t health;                  /**< gate, divergence test, counters */
    slip_real_t q[SLIP_NX_MAX];            /**< nx */
    slip_real_t r[SLIP_NZ_MAX];            /**< nz */
    slip_real_t p0[SLIP_NX_MAX * SLIP_NX_MAX]; /**< nx*nx, used by reset: the configured P0 (lower triangle mirrored) */
    slip_real_t l0[SLIP_NX_MAX * SLIP_NX_MAX]; /**< nx*nx: its lower Cholesky factor */
    slip_real_t params[SLIP_NP_MAX];       /**< n_params: the model parameters */
    /** nx: the state relative to @c origin in x[cur]; a step writes x[cur ^ 1] and flips cur only when
     *  it is accepted, so a rejected step leaves the state as it was without copying it first */
    slip_real_t x[2][SLIP_NX_MAX];
    /** nx*nx column-major: the lower Cholesky factor of the covariance in L[cur] (zeros above the
     *  diagonal), the filter's state: P = L L^T is positive definite by construction */
    slip_real_t L[2][SLIP_NX_MAX * SLIP_NX_MAX];
    slip_real_t P[2][SLIP_NX_MAX * SLIP_NX_MAX]; /**< nx*nx column-major: the covariance L L^T, in P[cur] */
    uint32_t cur;                          /**< 0 or 1: which buffer holds the accepted state */
    slip_real_t origin[SLIP_NX_MAX];       /**< nx: local origin (see SLIP_LOCAL_ORIGIN; 0 when off) */
    slip_real_t x_abs[SLIP_NX_MAX];        /**< nx: the estimate, x[cur] + origin */
    slip_kalman_work_t work;               /**< scratch */
} slip_kalman_t;

typedef slip_kalman_config_t slip_ekf_config_t;  /**< EKF configuration */
typedef slip_kalman_config_t slip_ukf_config_t;  /**< UKF configuration */
typedef slip_kalman_out_t slip_ekf_out_t;        /**< EKF step result */
typedef slip_kalman_out_t slip_ukf_out_t;        /**< UKF step result */
/** EKF state (caller-owned). */
typedef struct slip_ekf { slip_kalman_t k; /**< shared Kalman state */ } slip_ekf_t;
/** UKF state (caller-owned). */
typedef struct slip_ukf { slip_kalman_t k; /**< shared Kalman state */ } slip_ukf_t;

/**
 * Initialise @p ekf for @p model with @p cfg (NULL: defaults). Checks the tuning (SLIP_ERR_ARGUMENT,
 * SLIP_ERR_NONFINITE; SLIP_ERR_RANGE outside the descriptor's ranges; SLIP_ERR_NOT_POSITIVE_DEFINITE
 * for a p0 whose Cholesky factorisation fails), x0 and the parameters (SLIP_ERR_RANGE), and that the
 * model has an ekf_step of the expected signature (SLIP_ERR_MODEL). On error @p ekf is unchanged.
 * The filter carries the covariance as its lower Cholesky factor (a square-root filter): the
 * covariance is positive definite by construction in float and double.
 */
slip_status_t slip_ekf_init(slip_ekf_t *ekf, const slip_model_t *model, const slip_ekf_config_t *cfg);
/**
 * One step: predict over @p dt (finite, > 0) with input @p u (nu, finite), correct with @p z (nz;
 * entries with @p mask 0 are not read and may be NaN; @p mask NULL: all 1, else entries 0 or 1).
 * SLIP_ERR_RANGE for dt > model->dt_max, an input outside [input_lower, input_upper] or an unmasked
 * measurement outside [measurement_lower, measurement_upper] (slipest.models.ranges).
 * On success writes @p out (may be NULL) and returns SLIP_OK or a warning; on error the filter is
 * unchanged and @p out is not written.
 */
slip_status_t slip_ekf_step(slip_ekf_t *ekf, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_ekf_out_t *out);
/** Restart from state @p x0 (nx, finite) and covariance @p P0 (NULL: the configured p0). */
slip_status_t slip_ekf_reset(slip_ekf_t *ekf, const slip_real_t *x0, const slip_real_t *P0);
/**
 * Measurement noise variances @p r (nz, R = diag(r); checked as slip_kalman_config_t::r) used from the
 * next step on, e.g. a GNSS receiver's accuracy of each fix; kept until set again (a reset keeps it).
 * On error the filter is unchanged.
 */
slip_status_t slip_ekf_set_noise(slip_ekf_t *ekf, const slip_real_t *r);
/** Current estimate (nx values), NULL if @p ekf is not initialised. The pointer is valid until the next
 *  accepted step or reset (the filter keeps two buffers and alternates between them). */
const slip_real_t *slip_ekf_state(const slip_ekf_t *ekf);
/** Current covariance (nx*nx, column-major), NULL if not initialised; valid as slip_ekf_state. */
const slip_real_t *slip_ekf_covariance(const slip_ekf_t *ekf);
/** Health counters since init or the last reset, NULL if not initialised. */
const slip_health_counters_t *slip_ekf_health(const slip_ekf_t *ekf);

/** UKF: as slip_ekf_init (uses the model's ukf_step). */
slip_status_t slip_ukf_init(slip_ukf_t *ukf, const slip_model_t *model, const slip_ukf_config_t *cfg);
/** UKF: as slip_ekf_step (a square-root UKF: its factors' pivots are > 0 on every accepted step). */
slip_status_t slip_ukf_step(slip_ukf_t *ukf, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_ukf_out_t *out);
/** UKF: as slip_ekf_reset. */
slip_status_t slip_ukf_reset(slip_ukf_t *ukf, const slip_real_t *x0, const slip_real_t *P0);
/** UKF: as slip_ekf_set_noise. */
slip_status_t slip_ukf_set_noise(slip_ukf_t *ukf, const slip_real_t *r);
/** UKF: as slip_ekf_state. */
const slip_real_t *slip_ukf_state(const slip_ukf_t *ukf);
/** UKF: as slip_ekf_covariance. */
const slip_real_t *slip_ukf_covariance(const slip_ukf_t *ukf);
/** UKF: as slip_ekf_health. */
const slip_health_counters_t *slip_ukf_health(const slip_ukf_t *ukf);
/**@}*/

/* ------------------------------------------------------------------------------------------------ */
/** @name Sliding mode observer (SMO)                                                                */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
/** Discretisation of the SMO's equivalent-control low-pass filter (as Python's filter_method; each value is
 *  the position of its name in slipest.models.smo.FILTER_METHODS, as slip_smo_defaults_t::filter_method). */
typedef enum slip_lpf_method {
    SLIP_LPF_ZOH = 0,     /**< zero-order hold (matrix exponential); Python "zoh", the default */
    SLIP_LPF_TUSTIN = 1   /**< bilinear transform; Python "tustin" */
} slip_lpf_method_t;

/* SLIP_LPF_ORDER_MAX, the largest SMO filter order: slipest_config.h (SLIPEST_LPF_ORDER_MAX) */
/** Largest number of filter coefficients (order^2 + order). */
#define SLIP_LPF_NC_MAX (SLIP_LPF_ORDER_MAX * SLIP_LPF_ORDER_MAX + SLIP_LPF_ORDER_MAX)

/** Configuration of an SMO. Arrays are read during init only. */
typedef struct slip_smo_config {
    const slip_real_t *gains;  /**< the model's gains (ng = numel of the step's "gains" input), finite, >= 0; required */
    slip_real_t cutoff_hz;     /**< low-pass cut-off (Hz), finite, > 0 (default: model->smo_defaults) */
    slip_lpf_method_t filter_method; /**< discretisation of the low-pass filter */
    const slip_real_t *x0;     /**< nx: initial state (NULL: zeros) */
    /** Nominal step (s): the filter is designed for it in init, and again only for a step with another dt.
     *  0: designed at the first step (whose dt then costs a design). Finite, >= 0. */
    slip_real_t dt;
    const slip_real_t *params; /**< model->n_params: the vehicle's model parameters (NULL: model->param_default) */
    /* The innovation gate (Python's slipest.models.smo, "Health"): r and the diagonal of p0 of the
     * observer's channels (X, Y, phi; its gains bound their rates: no process noise); NULL: the model's
     * default tuning, as slip_kalman_config_t. */
    const slip_real_t *r;      /**< nz: measurement noise variance; finite, > 0 */
    const slip_real_t *p0;     /**< nx*nx column-major: initial covariance (its diagonal is read); finite, >= 0 */
    slip_health_config_t health; /**< gate and divergence test (0 members: the model's health_defaults) */
} slip_smo_config_t;

/**
 * Result of one SMO step. The generated step writes it in place (no copy): it is complete after a
 * successful step; after SLIP_ERR_NONFINITE_RESULT or SLIP_ERR_EVAL it may be partly written (the
 * observer state is unchanged even then); input and argument errors do not touch it.
 */
typedef struct slip_smo_out {
    slip_real_t x[SLIP_NX_MAX];                 /**< nx: state estimate after the step */
    slip_real_t observable[SLIP_NX_MAX];        /**< nx: 1 where updated, 0 where held */
    slip_real_t violation[SLIP_SMO_OUT_NUMEL_MAX];  /**< per Lyapunov condition: 1 where it failed */
    slip_real_t bound[SLIP_SMO_OUT_NUMEL_MAX];      /**< per condition: the measured-rate bound proxy */
    slip_real_t bound_model[SLIP_SMO_OUT_NUMEL_MAX];/**< per condition: the model expression at the estimates */
    slip_real_t s[SLIP_SMO_OUT_NUMEL_MAX];          /**< sliding variables */
    slip_real_t eq[SLIP_SMO_OUT_NUMEL_MAX];         /**< filtered equivalent controls and regressors */
    slip_real_t model_observable[SLIP_NX_MAX];  /**< nx: the model's observability (0: stopped; a held state
                                                     with 1 is unobservable by design: SLIP_WARN_SLIP_UNOBSERVED) */
    int32_t n_conditions;                       /**< entries of violation / bound / bound_model */
    int32_t n_s, n_eq;                          /**< entries of s / eq */
    slip_real_t nis;                            /**< NIS of the channels the step used (after the gate) */
    uint8_t mask_used[SLIP_NZ_MAX];             /**< nz: the mask of the step, after the gate */
    uint32_t warnings;                          /**< bitmask of SLIP_WARN_* of this step */
} slip_smo_out_t;

/** State of an SMO. Caller-owned; treat the members as private. */
typedef struct slip_smo {
    uint32_t magic;                             /**< set by init */
    const slip_model_t *model;                  /**< the model */
    const slip_function_t *init_fn;             /**< its smo_init */
    const slip_function_t *step;                /**< its smo_step */
    const slip_function_t *check;               /**< the lean profile's smo_check (NULL: the full profile) */
    const slip_function_t *gate;                /**< its smo_gate */
    slip_health_t health;                       /**< gate, divergence test, counters */
    int32_t n_channels;                         /**< channels the observer reads (smo_gate's var) */
    slip_real_t r[SLIP_NZ_MAX];                 /**< nz: the gate's measurement noise */
    slip_real_t p0_diag[SLIP_NX_MAX];           /**< nx: the diagonal of p0 */
    slip_real_t var[SLIP_NZ_MAX];               /**< n_channels: the estimate's variance at the channel's last
                                                     accepted measurement (at a reset: p0's) */
    slip_real_t age[SLIP_NZ_MAX];               /**< n_channels: the time since (0 at a reset) */
    slip_real_t check_period;                   /**< lean: the window (s) of a Lyapunov check (smo_defaults) */
    slip_real_t check_window;                   /**< lean: time since init/reset or the last check */
    int32_t n_xo, n_gains, order, n_lpf;        /**< sizes of the observer state, gains, filter */
    int32_t n_conditions, n_s, n_eq;            /**< sizes of the violation, s and eq outputs */
    slip_real_t gains[SLIP_SMO_IN_NUMEL_MAX];       /**< n_gains */
    slip_real_t params[SLIP_NP_MAX];            /**< n_params: the model parameters */
    slip_real_t cutoff_hz;                      /**< filter cut-off */
    slip_lpf_method_t filter_method;            /**< filter discretisation */
    slip_real_t lpf_dt;                         /**< dt of the cached coefficients (0: none) */
    slip_real_t lpf[SLIP_LPF_NC_MAX];           /**< cached coefficients [Ad row-major, Bd] */
    /** Observer state, double-buffered: xo[cur] is the state (xo[cur][0:nx] the estimate); a step writes
     *  xo[1 - cur] and an accepted step flips cur, so a rejected one leaves xo[cur] as it was. */
    slip_real_t xo[2][SLIP_SMO_IN_NUMEL_MAX];
    int32_t cur;                                /**< index of the current observer state in xo */
    slip_smo_work_t work;                       /**< scratch */
} slip_smo_t;

/**
 * Initialise @p smo for @p model (needs the generated smo_init and smo_step: else SLIP_ERR_MODEL).
 * @p cfg is required (the gains). The observer starts from cfg->x0 with no previous measurement.
 */
slip_status_t slip_smo_init(slip_smo_t *smo, const slip_model_t *model, const slip_smo_config_t *cfg);
/**
 * Restart from @p x0 (nx, finite). @p z0 (nz, may be NULL) seeds the measured-rate proxies where
 * @p mask0 (NULL: all 1) is 1 and z0 is finite, as Python's SMO.reset(x0, z0).
 */
slip_status_t slip_smo_reset(slip_smo_t *smo, const slip_real_t *x0, const slip_real_t *z0, const uint8_t *mask0);
/**
 * One step, arguments and errors as slip_ekf_step. May warn SLIP_WARN_GAIN_VIOLATION. @p out (may be
 * NULL) is written in place by the generated step (see slip_smo_out_t). The filter is redesigned only
 * when @p dt differs from the dt of the cached coefficients (cfg->dt at init, else the last new dt).
 */
slip_status_t slip_smo_step(slip_smo_t *smo, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_smo_out_t *out);
/** Current estimate (nx values), NULL if not initialised. */
const slip_real_t *slip_smo_state(const slip_smo_t *smo);
/** SMO: the health counters since the last init or reset (as slip_ekf_health), NULL if not initialised. */
const slip_health_counters_t *slip_smo_health(const slip_smo_t *smo);

/**
 * The Python SMO runner's defaults for @p model, from its descriptor (model->smo_defaults: gains,
 * cut-off, filter discretisation; x0 NULL, dt 0: set cfg->dt to the loop period to design the filter
 * in init rather than at the first step). @p cfg->gains then points to the descriptor's constant
 * table. SLIP_ERR_MODEL if the model has no generated SMO (smo_defaults NULL) or its gains do not fit
 * the step.
 */
slip_status_t slip_smo_default_config(const slip_model_t *model, slip_smo_config_t *cfg);

/**
 * Discretised Butterworth low-pass filter of the SMO, as Python's design_lowpass(cutoff_hz, dt,
 * order, method).coefficients: @p coef receives order^2 + order values [Ad row-major, Bd].
 * Computed in slip_real_t with arithmetic only (no libm, no double in the float build); the double build
 * equals python-control's design to ~1e-15.
 */
slip_status_t slip_lowpass_design(slip_real_t cutoff_hz, slip_real_t dt, int order, slip_lpf_method_t method,
                                  slip_real_t *coef);
/**@}*/


/* ------------------------------------------------------------------------------------------------ */
/** @name Moving horizon estimator (MHE)                                                              */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
/**
 * Configuration of an MHE (Python's slipest.models.mhe.MHE). NULL / 0 members take the defaults: the
 * model's default tuning, its slip bounds, and the descriptor's model->mhe_defaults (the Python
 * runner's, slipest.models.mhe.MHEOptions; the loop's ls_beta and max_rate are always those). The
 * window length N is a run-time setting up to slip_mhe_horizon_max() (the build's SLIP_MHE_NODES_MAX - 1,
 * CMake SLIPEST_MHE_N_MAX): the generated functions are those of one stage. Arrays are read during init only.
 */
typedef struct slip_mhe_config {
    const slip_real_t *q;   /**< nx: process noise intensity (window weights and arrival EKF); finite, >= 0 */
    const slip_real_t *r;   /**< nz: measurement noise variance; finite, > 0 */
    const slip_real_t *p0;  /**< nx*nx column-major: first arrival covariance; finite, symmetric, positive definite */
    const slip_real_t *x0;  /**< nx: initial state (NULL: zeros; see slip_initial_state) */
    const slip_real_t *lb;  /**< nx: lower bound of every node (NULL: the model's slip bounds, -inf elsewhere) */
    const slip_real_t *ub;  /**< nx: upper bound (NULL: the model's); lb <= ub, no NaN */
    int32_t max_iter;       /**< Gauss-Newton iteration budget per step, >= 1 (0: default) */
    int32_t n_ls;           /**< line-search trials per iteration (full step + n_ls - 1 halvings), >= 1 (0: default) */
    double tol;             /**< convergence tolerance in state units, > 0 (0: default) */
    double q_floor;         /**< floor of the window's process-noise intensities, > 0 (0: default) */
    double est_factor;      /**< error-estimate stop: after two full steps in a row, converged when every state's
                                 step contracted by <= max_rate and the estimated error left is <= est_factor *
                                 tol (Python's projected_gn_loop est_factor); 0: default, < 0: off */
    const slip_real_t *params; /**< model->n_params: the vehicle's model parameters (NULL: model->param_default) */
    int32_t N;              /**< window length in steps, 1 .. slip_mhe_horizon_max() (0: slip_mhe_horizon(model)) */
    int32_t rti;            /**< 1: real-time iteration (one Gauss-Newton iteration per step, its step taken),
                                 -1: iterate to convergence, 0: default (mhe_defaults->rti) */
    slip_health_config_t health; /**< gate of the newest measurement, divergence test (0 members: the defaults) */
} slip_mhe_config_t;

/** Result of one MHE step (written only when the step succeeds). */
typedef struct slip_mhe_out {
    slip_real_t x[SLIP_NX_MAX];            /**< nx: estimate after the step (the newest node, or the EKF's on fallback) */
    slip_real_t x_ekf[SLIP_NX_MAX];        /**< nx: the arrival EKF's estimate (the fallback) */
    slip_real_t p_bar_diag[SLIP_NX_MAX];   /**< nx: diagonal of the arrival covariance the window used */
    slip_real_t observable[SLIP_NX_MAX];   /**< nx: 1 where the state was observable, 0 where held */
    slip_real_t cost;                      /**< window cost after the last iteration (NaN if none ran) */
    int32_t iterations;                    /**< Gauss-Newton iterations of this step */
    int32_t converged;                     /**< 1 if the window converged (else SLIP_WARN_NOT_CONVERGED) */
    int32_t n_active;                      /**< bounds active in the window solution (nodes holding samples) */
    slip_real_t nis;                       /**< the arrival EKF step's NIS (after the gate) */
    uint8_t mask_used[SLIP_NZ_MAX];        /**< nz: the newest measurement's mask after the gate */
    uint32_t warnings;                     /**< bitmask of SLIP_WARN_* of this step */
} slip_mhe_out_t;

/** slip_mhe_t::Lbuf is a ring (slip_mhe_t::lhead); without this macro, node j's factor is slot j. */
#define SLIP_MHE_LBUF_RING 1

/** State of an MHE. Caller-owned (large: the window and its scratch); treat the members as private. */
typedef struct slip_mhe {
    uint32_t magic;                        /**< set by init */
    const slip_model_t *model;             /**< the model */
    /** its mhe_arrival, mhe_stage, mhe_arrival_cost, mhe_stage_cost, mhe_factor0, mhe_factor, mhe_back,
     *  mhe_predict */
    const slip_function_t *fn[8];
    const slip_function_t *ekf;            /**< its ekf_step (arrival covariance and fallback) */
    const slip_function_t *gate;           /**< its ekf_gate (the newest measurement's gate; NULL with it off) */
    int32_t N;                             /**< window length in steps (N+1 nodes) */
    int32_t count;                         /**< samples in the window, 1..N+1 (1 after a reset) */
    int32_t max_iter, n_ls;                /**< iteration budget, line-search trials */
    int32_t rti;                           /**< 1: real-time iteration mode */
    slip_real_t tol;                       /**< convergence tolerance */
    slip_real_t est_factor;                /**< error-estimate stop factor (< 0: off) */
    slip_real_t q[SLIP_NX_MAX];            /**< nx: q of the EKF */
    slip_real_t qw[SLIP_NX_MAX];           /**< nx: q of the window, max(q, q_floor) */
    slip_real_t r[SLIP_NZ_MAX];            /**< nz */
    slip_real_t lb[SLIP_NX_MAX];           /**< nx: bounds */
    slip_real_t ub[SLIP_NX_MAX];           /**< nx */
    /** the states with a finite bound (lb > -inf or ub < inf), n_bnd of them in state order: only they
     *  are clipped and can be active (on the others the clip is the identity, the bound tests fail) */
    int32_t n_bnd;
    uint8_t bnd[SLIP_NX_MAX];
    uint8_t bounded[SLIP_NX_MAX];          /**< nx: 1 for a state in bnd */
    uint8_t local[SLIP_NX_MAX];            /**< nx: 1 for a state kept relative to the local origin */
    slip_real_t l0[SLIP_NX_MAX * SLIP_NX_MAX]; /**< nx*nx: the lower Cholesky factor of the configured p0 (reset) */
    slip_real_t p0_diag[SLIP_NX_MAX];      /**< nx: the configured p0's diagonal (a slip's prior at a start) */
    slip_real_t params[SLIP_NP_MAX];       /**< n_params: the model parameters */
    /** nx: current estimate, relative to @c origin (as every state of the window below: the
     *  translation states are stored relative to it with SLIP_LOCAL_ORIGIN, and their measurements in Z) */
    slip_real_t x[SLIP_NX_MAX];
    slip_real_t origin[SLIP_NX_MAX];       /**< nx: local origin (see SLIP_LOCAL_ORIGIN; 0 when off) */
    slip_real_t x_abs[SLIP_NX_MAX];        /**< nx: the estimate, x + origin */
    slip_real_t U[SLIP_NU_MAX * SLIP_MHE_NODES_MAX];  /**< (nu, N+1) inputs per node (node 0 the oldest sample) */
    slip_real_t DT[SLIP_MHE_NODES_MAX];               /**< (N+1) time steps per node */
    slip_real_t Z[SLIP_NZ_MAX * SLIP_MHE_NODES_MAX];  /**< (nz, N+1) measurements (masked entries 0) */
    slip_real_t M[SLIP_NZ_MAX * SLIP_MHE_NODES_MAX];  /**< (nz, N+1) measurement masks */
    slip_real_t Xhat[SLIP_NX_MAX * SLIP_MHE_NODES_MAX]; /**< (nx, N+1) filtered estimate per window sample */
    /** per window sample, the lower Cholesky factor of the arrival EKF's covariance (nx*nx each), a ring:
     *  node j's in slot (lhead + j) mod (N+1) (the window slides without moving the factors) */
    slip_real_t Lbuf[SLIP_NX_MAX * SLIP_NX_MAX * SLIP_MHE_NODES_MAX];
    int32_t lhead;                         /**< the slot of node 0 in Lbuf (SLIP_MHE_LBUF_RING) */
    slip_real_t Xwin[SLIP_NX_MAX * SLIP_MHE_NODES_MAX]; /**< (nx, N+1) last window solution (warm start) */
    slip_mhe_work_t work;                  /**< scratch */
    /** gate, divergence test, counters (last: the solver's fields ahead of it, at shorter offsets) */
    slip_health_t health;
} slip_mhe_t;

/**
 * Initialise @p mhe for @p model with @p cfg (NULL: defaults), as Python's MHE(model, tuning) followed
 * by reset(x0). Needs the generated stage functions (mhe_arrival, mhe_stage, their _cost forms, mhe_factor0,
 * mhe_factor, mhe_back, mhe_predict) and
 * the model's ekf_step (the arrival covariance recursion); SLIP_ERR_MODEL if one is missing (the build
 * leaves the MHE out: SLIPEST_WITH_MHE=0) or does not fit this build; SLIP_ERR_ARGUMENT for an N
 * beyond slip_mhe_horizon_max(). On error @p mhe is unchanged.
 */
slip_status_t slip_mhe_init(slip_mhe_t *mhe, const slip_model_t *model, const slip_mhe_config_t *cfg);
/**
 * One step, arguments and input errors as slip_ekf_step. The EKF step at the head of the window
 * gives the arrival covariance and the fallback estimate (its failure rejects the step:
 * SLIP_ERR_NOT_POSITIVE_DEFINITE / SLIP_ERR_NONFINITE_RESULT, state unchanged); then the window (the
 * previous solution shifted, the new node predicted from the previous newest node, inactive nodes at
 * the arrival mean, projected onto the bounds) is solved by projected Gauss-Newton (Python's
 * projected_gn_loop). Not
 * converged in max_iter iterations (or stalled, or non-finite): the EKF estimate is reported,
 * (real-time iteration: one iteration; its step not taken, stalled or non-finite: the same fallback)
 * out->converged = 0 and SLIP_WARN_NOT_CONVERGED. Unobservable slips are held (SLIP_WARN_SLIP_HELD); a slip
 * the arrival EKF's update does not inform is flagged SLIP_WARN_SLIP_UNOBSERVED (as the EKF's).
 */
slip_status_t slip_mhe_step(slip_mhe_t *mhe, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_mhe_out_t *out);
/** Restart from state @p x0 (nx, finite) and first arrival covariance @p P0 (NULL: the configured p0; a given P0
 *  is used for this restart only, as Python's MHE.reset(P0=...)); the window is empty again. */
slip_status_t slip_mhe_reset(slip_mhe_t *mhe, const slip_real_t *x0, const slip_real_t *P0);
/** Current estimate (nx values), NULL if @p mhe is not initialised. */
const slip_real_t *slip_mhe_state(const slip_mhe_t *mhe);
/** Health counters since init or the last reset, NULL if not initialised. */
const slip_health_counters_t *slip_mhe_health(const slip_mhe_t *mhe);
/** Default window length N of the MHE of @p model: mhe_defaults->N, or slip_mhe_horizon_max() if that is
 *  shorter (0 if the model has no usable MHE in this build). */
int32_t slip_mhe_horizon(const slip_model_t *model);
/** Longest window N this build holds (SLIP_MHE_NODES_MAX - 1). */
int32_t slip_mhe_horizon_max(void);
/**@}*/

/* ------------------------------------------------------------------------------------------------ */
/** @name Commanded wheel speeds                                                                     */
/* ------------------------------------------------------------------------------------------------ */
/**@{*/
/**
 * Commanded inputs turned into the wheels' actual speeds by a first-order motor lag, before an
 * estimator step (Python: slipest.models.command; the rule is generated: slip_motor_lag_<d|f>.c). A
 * command sample is in force from its time until the next; over each interval the lag is solved
 * exactly and the estimator's input is the interval's mean actual speed. Inputs with lag 0 (encoders)
 * pass through. Caller-owned, no malloc.
 */
typedef struct slip_command_lag {
    int32_t n;                        /**< number of inputs (the model's nu) */
    int32_t started;                  /**< 0 until the first sample */
    slip_real_t tau[SLIP_NU_MAX];     /**< per input: lag time constant (s) of a command, 0 for an encoder */
    slip_real_t w[SLIP_NU_MAX];       /**< actual speed at the last sample */
    slip_real_t cmd[SLIP_NU_MAX];     /**< the command in force since the last sample */
} slip_command_lag_t;

/** Set up @p lag for @p n inputs (1..SLIP_NU_MAX) with lags @p tau (n values: 0, or in (0, 60] s).
 *  SLIP_ERR_ARGUMENT (NULL, n out of range) or SLIP_ERR_RANGE (a lag outside its range). */
slip_status_t slip_command_lag_init(slip_command_lag_t *lag, int32_t n, const slip_real_t *tau);
/** One sample: @p u (n commands and encoder speeds) to @p u_actual (n values: the estimator's input).
 *  The first sample starts in steady state (u_actual = u, @p dt ignored); later ones need dt in
 *  (0, SLIP_MOTOR_LAG_DT_MAX] when an input has a lag (encoders only: dt is the estimator's to check).
 *  A non-finite @p u (SLIP_ERR_NONFINITE) or a bad dt (SLIP_ERR_RANGE) leaves @p lag as it was. */
slip_status_t slip_command_lag_step(slip_command_lag_t *lag, const slip_real_t *u, slip_real_t dt,
                                    slip_real_t *u_actual);
/**@}*/

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* SLIPEST_SLIPEST_H */
