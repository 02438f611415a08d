"""Single wheel with longitudinal slip and slip angle: paper 000, eqs (1)-(5).

State ``x = [X, Y, theta, i, delta]``: wheel centre position in the global frame (m), wheel rotation
angle (rad, cumulative encoder angle, not wrapped), longitudinal slip i (eq (1), i = 1 - x_dot/(r w);
driving slip > 0, braking slip < 0) and slip angle delta (eq (2), delta = atan(y_dot / x_dot)).
Input ``u = [x_dot, phi]``: longitudinal speed of the wheel centre (m/s) and heading of the wheel
plane (rad), both measured on the rigs of paper 000. Measurement ``z = [X, Y, theta]``; the linear
rig has no Y (the estimators' measurement mask drops it).

Dynamics (eqs (3)-(5)), slips as constant (random-walk) states::

    X_dot     = x_dot (cos phi - tan(delta) sin phi)      (3)
    Y_dot     = x_dot (sin phi + tan(delta) cos phi)      (4)
    theta_dot = x_dot / (r (1 - i))                       (5)
    i_dot = delta_dot = 0

Slip is unobservable when the wheel hardly moves (x_dot near 0: eq (5) no longer depends on i);
the slip angle is unobservable then as well.
"""

from __future__ import annotations

import dataclasses

import casadi as ca

from . import ranges
from .model import ModelSpec
from .sxlinalg import tan as sx_tan


@dataclasses.dataclass(frozen=True)
class SingleWheel(ModelSpec):
    """Paper 000's rig wheel: r = 0.099 m (0.198 m diameter)."""

    r: float = dataclasses.field(default=0.099, metadata={"unit": "m", "range": (1e-3, 10.0)})
    #: Below this |x_dot| (m/s) slip and slip angle are held (unobservable).
    min_speed: float = dataclasses.field(default=0.005, metadata={"unit": "m/s", "range": (0.0, 100.0)})

    name = "single_wheel"
    states = ("X", "Y", "theta", "i", "delta")
    inputs = ("x_dot", "phi")
    measurements = ("X", "Y", "theta")
    measurement_groups = (("X", "Y"),)
    slip_states = ("i", "delta")
    slip_bounds = {"i": (-1.0, 0.95), "delta": (-1.5, 1.5)}
    #: Speed of the wheel centre (m/s) and heading of the wheel plane (rad).
    input_ranges = {"x_dot": (-100.0, 100.0), "phi": ranges.ANGLE}
    #: theta is the cumulative wheel angle (not wrapped): 1e7 rad is 11 days at 10 rad/s (the float
    #: build's local origin moves exactly below 2^24).
    state_ranges = {"X": ranges.POSITION, "Y": ranges.POSITION, "theta": (-1e7, 1e7)}

    def __post_init__(self):
        if not self.r > 0:
            raise ValueError(f"single_wheel: wheel radius r must be > 0, got {self.r}")

    def dynamics(self, x, u):
        _, _, _, i, delta = ca.vertsplit(x)
        x_dot, phi = ca.vertsplit(u)
        return ca.vertcat(
            x_dot * (ca.cos(phi) - sx_tan(delta) * ca.sin(phi)),
            x_dot * (ca.sin(phi) + sx_tan(delta) * ca.cos(phi)),
            x_dot / (self.r * (1 - i)),
            0,
            0,
        )

    def measurement(self, x, u):
        return x[:3]

    def observability(self, x, u):
        moving = ca.fabs(u[0]) > self.min_speed
        return ca.vertcat(1, 1, 1, moving, moving)


def slip_from_speeds(x_dot, omega, r=0.099):
    """Eq (1): i = 1 - x_dot / (r omega)."""
    return 1.0 - x_dot / (r * omega)
