"""The physical range of every estimator input: one table, for Python and (through the generated
model descriptor) for the C runtime.

A value outside its range is not a measurement or a setting of a ground vehicle; it is rejected
before anything is computed, the estimator unchanged: Python raises ``InputError`` naming the input
and its range, the C runtime returns ``SLIP_ERR_RANGE``. The ranges keep the quantities a step
combines finite in float: a measurement's innovation over the smallest variance is at most
(2e7)^2 / 1e-18 = 4e32 (float's limit is 3.4e38), so an accepted step's NIS is finite; what a step
computes from its state is still checked (a non-finite result is rejected, as a factor that is not
positive definite), e.g. covariances grown over several maximal steps (dt_max at the largest wheel
speed) until they overflow.

Step inputs (every estimator):

- ``dt``: (0, :data:`DT_MAX`] s; dt <= 0 is no time step at all (``SLIP_ERR_ARGUMENT``);
- ``u``: per model input, the spec's ``input_ranges`` (:class:`slipest.models.model.ModelSpec`);
- ``z``: a measurement that reads a state (``Model.measured_state``) has that state's range, so its
  magnitude is bounded like the state it measures; another one its ``measurement_ranges`` entry.

Configuration (every estimator that has it):

- process noise intensities ``q`` in [0, :data:`VARIANCE_MAX`], measurement variances ``r`` and the
  initial covariance's diagonal in [:data:`VARIANCE_MIN`, :data:`VARIANCE_MAX`] (P0 must also be
  positive definite: its Cholesky factorisation is the test);
- the initial state ``x0``: per state, the spec's ``state_ranges``, the slip bounds for the slips;
- the model parameters: the ``"range"`` entry of each field's metadata.

Names a spec does not list get :data:`GENERIC`. The estimators' own options (MHE window, tolerances,
SMO cut-off ...) are checked by their options dataclasses.
"""

from __future__ import annotations

import math

#: Largest step (s). A step integrates the input held over dt with one RK4 step; an hour is beyond any
#: interval of an encoder reading or a log gap worth integrating (restart the estimator after one).
DT_MAX = 3600.0

#: Variances (any unit squared): std from 1e-9 (a nanometre) to 1e4 (ten kilometres) units; the
#: vehicle file's and the Tuning's std range is their square root (models.estimator.check_std).
VARIANCE_MIN = 1e-18
VARIANCE_MAX = 1e8

#: Range of an input, state or measurement a spec does not declare: beyond any quantity of a ground
#: vehicle in SI units, and its square finite in float.
GENERIC = (-1e9, 1e9)

#: A position in a local or projected frame (m): UTM northings are below 1e7 m, and the float build's
#: local origin moves exactly by whole metres below 2^24.
POSITION = (-1e7, 1e7)

#: A heading or other angle that is wrapped (rad): four turns either way covers every convention,
#: (-pi, pi] or [0, 2 pi), and a sum of a few wrapped angles.
ANGLE = (-8 * math.pi, 8 * math.pi)


def check_range(what: str, value: float, lo: float, hi: float) -> str | None:
    """None if lo <= value <= hi, else the one-line reason."""
    if lo <= value <= hi:
        return None
    return f"{what} = {value:.6g} is outside its range [{lo:.6g}, {hi:.6g}]"

#: m/s, the slowest GNSS (Doppler) ground velocity whose course initialises a heading that no measurement
#: gives at the first sample (Model.initial_state): at 0.03-0.05 m/s of Doppler noise per axis the
#: course is then within about 0.1 rad.
COURSE_MIN_SPEED = 0.5
