/*
 * slipest generated code: DO NOT EDIT (regenerate instead; edits are lost).
 *
 * model:      none (model-agnostic status codes, the same for every model)
 * estimator:  none (status codes: slipest.models.status)
 * generator:  slipest.codegen, casadi 3.8.2
 * regenerate: slipest codegen --model all   (--out DIR for another folder)
 */
#ifndef SLIP_STATUS_H
#define SLIP_STATUS_H

/** Return code of every runtime function: < 0 error (nothing changed), 0 OK, > 0 warning (success). */
typedef enum slip_status {
    SLIP_OK = 0,                         /**< success, no warning */
    /* warnings: success; one bit each, the bits of Python's slipest.models.estimator.Status */
    SLIP_WARN_SLIP_HELD = 1,             /**< held, stopped: a slip was unobservable by the model now (wheel almost stopped: Model.observable 0); its estimate was held, not updated */
    SLIP_WARN_GAIN_VIOLATION = 2,        /**< SMO: a Lyapunov gain condition of paper 000 did not hold at this step */
    SLIP_WARN_NOT_CONVERGED = 4,         /**< MHE: the window did not converge in its iteration budget; the EKF fallback estimate was used */
    SLIP_WARN_NO_MEASUREMENT = 8,        /**< every measurement was masked: prediction only */
    SLIP_WARN_GATED = 16,                /**< EKF/UKF/SMO/MHE: a measurement group failed its chi-square gate on the NIS and was left out of this step's update (slipest.models.health) */
    SLIP_WARN_DIVERGED = 32,             /**< EKF/UKF/SMO/MHE: the NIS summed over the last divergence_window measured steps exceeds its chi-square quantile (slipest.models.health): the estimate is not consistent with the measurements */
    SLIP_WARN_SLIP_UNOBSERVED = 64,      /**< held, unobservable by design: the vehicle moves and measurements came, but they could not inform a slip (a channel it needs masked or absent, or no information in this geometry); its estimate was not updated */
    /* errors: the estimator state is unchanged */
    SLIP_ERR_ARGUMENT = -1,              /**< NULL pointer, bad size, dt <= 0, mask not 0/1, bad config, not initialised */
    SLIP_ERR_NONFINITE = -2,             /**< a non-finite input (u, dt, unmasked z, x0, tuning) */
    SLIP_ERR_NOT_POSITIVE_DEFINITE = -3, /**< a covariance the step factorises was not positive definite (min_pivot <= 0) */
    SLIP_ERR_NONFINITE_RESULT = -4,      /**< the step produced a non-finite state */
    SLIP_ERR_MODEL = -5,                 /**< the model lacks the estimator's generated function or its signature differs */
    SLIP_ERR_EVAL = -6,                  /**< a generated function returned an error */
    SLIP_ERR_MHE_NOT_CONVERGED = -7,     /**< MHE: not converged and no fallback available (reserved) */
    SLIP_ERR_RANGE = -8,                 /**< an input outside its physical range (slipest.models.ranges): u, unmasked z, dt > dt_max, q, r, P0's diagonal, x0, model parameters */
} slip_status_t;

/** Every warning bit (of slip_*_out_t::warnings). */
#define SLIP_WARNING_MASK 127u

/** The warnings that mean "held" (slipest.models.status.HELD_BITS): stopped or unobservable by design. */
#define SLIP_HELD_BITS 65u

/** A Kalman step does not inform a slip the model says is observable when its variance after the
 *  update is above (1 - SLIP_UNINFORMED_REL) times P[i, i] + q_i dt (slipest.models.status.UNINFORMED_REL). */
#define SLIP_UNINFORMED_REL 0.0001

/** Number of warnings. */
#define SLIP_N_WARNINGS 7

/** The warnings, most severe first: a step returns the first one it raised (initialiser of a
 *  slip_status_t array of SLIP_N_WARNINGS). */
#define SLIP_WARNINGS_BY_SEVERITY {SLIP_WARN_NOT_CONVERGED, SLIP_WARN_DIVERGED, SLIP_WARN_GAIN_VIOLATION, SLIP_WARN_GATED, SLIP_WARN_SLIP_HELD, SLIP_WARN_SLIP_UNOBSERVED, SLIP_WARN_NO_MEASUREMENT}

/** X macro over every status code, X(code), e.g. for a table of names. */
#define SLIP_STATUS_LIST(X) X(SLIP_OK) X(SLIP_WARN_SLIP_HELD) X(SLIP_WARN_GAIN_VIOLATION) X(SLIP_WARN_NOT_CONVERGED) X(SLIP_WARN_NO_MEASUREMENT) X(SLIP_WARN_GATED) X(SLIP_WARN_DIVERGED) X(SLIP_WARN_SLIP_UNOBSERVED) X(SLIP_ERR_ARGUMENT) X(SLIP_ERR_NONFINITE) X(SLIP_ERR_NOT_POSITIVE_DEFINITE) X(SLIP_ERR_NONFINITE_RESULT) X(SLIP_ERR_MODEL) X(SLIP_ERR_EVAL) X(SLIP_ERR_MHE_NOT_CONVERGED) X(SLIP_ERR_RANGE)

#endif /* SLIP_STATUS_H */
