"""Skid-steer vehicle with left/right wheel slip and sideslip angle: paper 001, eq (1), consistent form.

State ``x = [X, Y, phi, i_l, i_r, alpha]``: centre position (m) and heading (rad) in the global
frame, longitudinal slip of the left and right wheels (eq (2), i = 1 - v_x / (r w)) and sideslip
angle alpha = atan(v_y / v_x) of the body velocity. Input ``u = [w_l, w_r]``: wheel angular speeds
(rad/s) from the encoders. Parameters: wheel radius ``r`` and track width ``b`` (distance between the
left and right wheels). Measurement ``z = [X, Y, phi]`` (paper 001 eq (6)).

Dynamics, with v_l = r w_l (1 - i_l), v_r = r w_r (1 - i_r) the ground speeds of the two sides::

    V         = (v_l + v_r) / 2
    X_dot     = V (cos phi - tan(alpha) sin phi)
    Y_dot     = V (sin phi + tan(alpha) cos phi)
    phi_dot   = (v_r - v_l) / b
    slips constant (random walk)

Departures from the printed eq (1), both errata listed in papers/NOTES.md:

- the sign in X_dot: rotating the body velocity (v_x, v_x tan alpha) into the global frame gives
  ``cos phi - tan(alpha) sin phi``, as paper 000 eq (3); the printed ``+`` is not a rotation;
- the yaw rate: the printed ``r/(2b) [w_o(1-i_o) + w_i(1-i_i)]`` is proportional to the forward
  speed and would turn the vehicle while driving straight. Skid-steer kinematics give the difference
  of the side speeds over the track width, as above (inner/outer of the paper = left/right here).

Paper 001 eq (5) (its discretisation, with alpha for tan(alpha) and a 2/B yaw term) is not used: we
discretise the continuous model with RK4 (:meth:`slipest.models.model.Model.rk4`).
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from . import ranges
from .model import ModelSpec
from .sxlinalg import tan as sx_tan


@dataclasses.dataclass(frozen=True)
class SkidSteer(ModelSpec):
    """A small skid-steer UGV: r = 0.15 m wheels, b = 0.5 m track (paper 001 gives no values)."""

    r: float = dataclasses.field(default=0.15, metadata={"unit": "m", "range": (1e-3, 10.0)})
    b: float = dataclasses.field(default=0.5, metadata={"unit": "m", "range": (1e-2, 100.0)})
    #: Below this |w| (rad/s) a wheel's slip is held; below r * this forward speed alpha is held.
    min_wheel_speed: float = dataclasses.field(default=0.05, metadata={"unit": "rad/s", "range": (0.0, 100.0)})

    name = "skid_steer"
    states = ("X", "Y", "phi", "i_l", "i_r", "alpha")
    inputs = ("w_l", "w_r")
    measurements = ("X", "Y", "phi")
    slip_states = ("i_l", "i_r", "alpha")
    angle_states = ("phi",)
    angle_measurements = ("phi",)
    measurement_groups = (("X", "Y"),)
    slip_bounds = {"i_l": (-1.0, 0.95), "i_r": (-1.0, 0.95), "alpha": (-1.0, 1.0)}
    #: Wheel speeds (rad/s): 500 rad/s is 75 m/s on the 0.15 m wheel, 270 km/h on a car's.
    input_ranges = {"w_l": (-500.0, 500.0), "w_r": (-500.0, 500.0)}
    state_ranges = {"X": ranges.POSITION, "Y": ranges.POSITION, "phi": ranges.ANGLE}

    def __post_init__(self):
        if not (self.r > 0 and self.b > 0):
            raise ValueError(f"skid_steer: r and b must be > 0, got r={self.r}, b={self.b}")

    def side_speeds(self, x, u):
        v_l = self.r * u[0] * (1 - x[3])
        v_r = self.r * u[1] * (1 - x[4])
        return v_l, v_r

    def dynamics(self, x, u):
        phi, alpha = x[2], x[5]
        v_l, v_r = self.side_speeds(x, u)
        V = (v_l + v_r) / 2
        return ca.vertcat(
            V * (ca.cos(phi) - sx_tan(alpha) * ca.sin(phi)),
            V * (ca.sin(phi) + sx_tan(alpha) * ca.cos(phi)),
            (v_r - v_l) / self.b,
            0,
            0,
            0,
        )

    def measurement(self, x, u):
        return x[:3]

    def observability(self, x, u):
        left = ca.fabs(u[0]) > self.min_wheel_speed
        right = ca.fabs(u[1]) > self.min_wheel_speed
        moving = ca.fabs(u[0] + u[1]) / 2 > self.min_wheel_speed
        return ca.vertcat(1, 1, 1, left, right, moving)


def pose_from_antennas(p_rear, p_front, rear_body=(-0.25, 0.0), front_body=(0.25, 0.0)):
    """Paper 001 eqs (3)-(4), two-antenna form: vehicle centre and heading from two GNSS antennas.

    ``p_rear``/``p_front`` are global positions (..., 2) of antennas mounted at body-frame positions
    ``rear_body``/``front_body`` (m, x forward, y left). For antennas on the longitudinal axis at equal
    distance from the centre this is centre = (p1 + p2)/2 and phi = atan2(Y2 - Y1, X2 - X1) (the
    printed eq (3) has a minus: an erratum). General mounting: the heading is the global baseline angle
    minus the body baseline angle; the centre is an antenna position minus its rotated lever arm.
    Returns (X, Y, phi).
    """
    p1 = np.asarray(p_rear, dtype=float)
    p2 = np.asarray(p_front, dtype=float)
    b1 = np.asarray(rear_body, dtype=float)
    b2 = np.asarray(front_body, dtype=float)
    if np.allclose(b1, b2):
        raise ValueError("the two antennas must be mounted at different body positions")
    d = p2 - p1
    phi = np.arctan2(d[..., 1], d[..., 0]) - np.arctan2(b2[1] - b1[1], b2[0] - b1[0])
    phi = np.arctan2(np.sin(phi), np.cos(phi))
    c, s = np.cos(phi), np.sin(phi)
    # centre = mean of (p_k - R(phi) b_k): exact for the mean of the two lever arms
    bm = (b1 + b2) / 2
    X = (p1[..., 0] + p2[..., 0]) / 2 - (c * bm[0] - s * bm[1])
    Y = (p1[..., 1] + p2[..., 1]) / 2 - (s * bm[0] + c * bm[1])
    return X, Y, phi


def antennas_from_pose(X, Y, phi, rear_body=(-0.25, 0.0), front_body=(0.25, 0.0)):
    """Inverse of :func:`pose_from_antennas`: global positions (..., 2) of the rear and front antennas."""
    c, s = np.cos(phi), np.sin(phi)
    out = []
    for bx, by in (rear_body, front_body):
        out.append(np.stack([X + c * bx - s * by, Y + s * bx + c * by], axis=-1))
    return out[0], out[1]


@dataclasses.dataclass(frozen=True)
class SkidSteerGyroDoppler(SkidSteer):
    """The skid-steer of :class:`SkidSteer` with the sensors a real vehicle has besides the GNSS pose.

    State ``x = [X, Y, phi, i_l, i_r, alpha, b_g]``: :class:`SkidSteer`'s and the gyro's bias b_g
    (rad/s, a slowly varying random walk; its process and initial std are the tuning's, 0 and 0 for a
    gyro without bias). Measurement ``z = [X, Y, phi, yaw_rate, v_e, v_n]``, a superset masked per step,
    each channel at its own rate (a channel the vehicle lacks is always masked):

    - ``X, Y, phi``: the GNSS pose, as :class:`SkidSteer`;
    - ``yaw_rate = phi_dot + b_g``: a gyro (rad/s);
    - ``v_e, v_n``: the GNSS (Doppler) ground velocity, east and north (m/s), of the antenna at body
      position ``(velocity_x, velocity_y)``: the centre's velocity (V, V tan alpha) in the body frame plus
      ``yaw_rate x lever arm``, rotated by phi. It reads the sideslip directly.

    The dynamics are :class:`SkidSteer`'s (the bias constant); the slips mean the same.
    """

    #: Body position (x forward, y left) of the antenna whose Doppler velocity is the v_e, v_n channels.
    velocity_x: float = dataclasses.field(default=0.0, metadata={"unit": "m"})
    velocity_y: float = dataclasses.field(default=0.0, metadata={"unit": "m"})

    name = "skid_steer_gyro_doppler"
    family = "skid_steer"
    states = SkidSteer.states + ("b_g",)
    measurements = SkidSteer.measurements + ("yaw_rate", "v_e", "v_n")
    course_heading = ("phi", "v_e", "v_n")
    measurement_groups = (("X", "Y"), ("v_e", "v_n"))

    def dynamics(self, x, u):
        return ca.vertcat(super().dynamics(x, u), 0)

    def measurement(self, x, u):
        phi, alpha = x[2], x[5]
        v_l, v_r = self.side_speeds(x, u)
        V = (v_l + v_r) / 2
        yaw = (v_r - v_l) / self.b
        bx = V - yaw * self.velocity_y          # body-frame velocity of the Doppler antenna
        by = V * sx_tan(alpha) + yaw * self.velocity_x
        c, s = ca.cos(phi), ca.sin(phi)
        return ca.vertcat(super().measurement(x, u), yaw + x[6], c * bx - s * by, s * bx + c * by)

    def observability(self, x, u):
        return ca.vertcat(super().observability(x, u), 1)
