"""The status codes of an estimator step: one table for Python and for the generated C.

Warnings are bits: a step can raise several at once and still succeed (the estimate is usable).
Python's :class:`Status` flags are built from :data:`WARNINGS`; ``slipest codegen`` writes the same
table into the C runtime's status header (``SLIP_WARN_<name>``, ``SLIP_ERR_<name>``, the warning
mask and the names). Errors are return codes of the C runtime only: a Python runner raises
``InputError`` / ``FloatingPointError`` instead, its state unchanged in both.
"""

from __future__ import annotations

import dataclasses
import enum


@dataclasses.dataclass(frozen=True)
class StatusCode:
    #: Upper-case name: Python ``Status.<name>``; C ``SLIP_WARN_<name>`` or ``SLIP_ERR_<name>``.
    name: str
    #: A warning: one bit (> 0); an error: < 0.
    value: int
    #: One line.
    doc: str


#: Success without warning (0).
OK = StatusCode("OK", 0, "success, no warning")

#: Warnings, most severe first: the C step returns the first one it raised (its out struct has them all).
WARNINGS: tuple[StatusCode, ...] = (
    StatusCode("NOT_CONVERGED", 4, "MHE: the window did not converge in its iteration budget; the EKF fallback "
                                   "estimate was used"),
    StatusCode("DIVERGED", 32, "EKF/UKF/SMO/MHE: the NIS summed over the last divergence_window measured steps "
                              "exceeds its chi-square quantile (slipest.models.health): the estimate is not "
                              "consistent with the measurements"),
    StatusCode("GAIN_VIOLATION", 2, "SMO: a Lyapunov gain condition of paper 000 did not hold at this step"),
    StatusCode("GATED", 16, "EKF/UKF/SMO/MHE: a measurement group failed its chi-square gate on the NIS and was left "
                            "out of this step's update (slipest.models.health)"),
    StatusCode("SLIP_HELD", 1, "held, stopped: a slip was unobservable by the model now (wheel almost stopped: "
                               "Model.observable 0); its estimate was held, not updated"),
    StatusCode("SLIP_UNOBSERVED", 64, "held, unobservable by design: the vehicle moves and measurements came, but "
                                      "they could not inform a slip (a channel it needs masked or absent, or no "
                                      "information in this geometry); its estimate was not updated"),
    StatusCode("NO_MEASUREMENT", 8, "every measurement was masked: prediction only"),
)

#: Errors of the C runtime (the estimator is unchanged after each).
ERRORS: tuple[StatusCode, ...] = (
    StatusCode("ARGUMENT", -1, "NULL pointer, bad size, dt <= 0, mask not 0/1, bad config, not initialised"),
    StatusCode("NONFINITE", -2, "a non-finite input (u, dt, unmasked z, x0, tuning)"),
    StatusCode("NOT_POSITIVE_DEFINITE", -3, "a covariance the step factorises was not positive definite "
                                            "(min_pivot <= 0)"),
    StatusCode("NONFINITE_RESULT", -4, "the step produced a non-finite state"),
    StatusCode("MODEL", -5, "the model lacks the estimator's generated function or its signature differs"),
    StatusCode("EVAL", -6, "a generated function returned an error"),
    StatusCode("MHE_NOT_CONVERGED", -7, "MHE: not converged and no fallback available (reserved)"),
    StatusCode("RANGE", -8, "an input outside its physical range (slipest.models.ranges): u, unmasked z, "
                            "dt > dt_max, q, r, P0's diagonal, x0, model parameters"),
)


def _check_table() -> None:
    names = [c.name for c in (OK, *WARNINGS, *ERRORS)]
    if len(set(names)) != len(names):
        raise ValueError(f"status table: duplicate names in {names}")
    bits = [w.value for w in WARNINGS]
    if any(b <= 0 or b & (b - 1) for b in bits) or len(set(bits)) != len(bits):
        raise ValueError(f"status table: warnings must be distinct single bits, got {bits}")
    values = [e.value for e in ERRORS]
    if any(v >= 0 for v in values) or len(set(values)) != len(values):
        raise ValueError(f"status table: errors must be distinct negative values, got {values}")


_check_table()

#: All warning bits.
WARNING_MASK = sum(w.value for w in WARNINGS)

#: "Held" (one meaning for every estimator: this step's measurements could not inform a slip, and it
#: kept its estimate), for either reason: stopped (SLIP_HELD) or unobservable by design (SLIP_UNOBSERVED).
HELD_BITS = sum(w.value for w in WARNINGS if w.name in ("SLIP_HELD", "SLIP_UNOBSERVED"))

#: When a Kalman step (the EKF, the UKF, the MHE's arrival EKF) counts as not informing a slip that the
#: model says is observable (SLIP_UNOBSERVED): its variance after the update is above
#: (1 - UNINFORMED_REL) times its predicted variance P[i, i] + q_i dt (a slip is a random walk), i.e.
#: the measurements removed less than this fraction of it. 1e-4: far above the rounding of the
#: square-root update in float (~1e-7 relative), far below what an informed slip loses per step
#: (the process noise q dt it gains back, 10 % and more of its variance on the papers' rigs).
UNINFORMED_REL = 1e-4

#: Status bits of one step (``StepResult.status``, ``RunResult.status``); the members and values of
#: :data:`WARNINGS`, plus ``OK``.
Status = enum.IntFlag("Status", [(OK.name, OK.value)]
                      + [(w.name, w.value) for w in sorted(WARNINGS, key=lambda w: w.value)], module=__name__)
Status.__doc__ = "Status bits of one step: " + "; ".join(f"{w.name}: {w.doc}" for w in WARNINGS) + "."
