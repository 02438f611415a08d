"""Commanded wheel speeds: the wheel's actual speed from its command through a first-order motor lag.

A vehicle that logs the speeds it *commands* (not encoders) gives the estimators a wheel speed that
leads the wheel's: a drive follows its command as a first-order lag of time constant ``tau`` (s). The
slips are defined against the wheel's *actual* speed (``i = 1 - v / (r w)`` with ``w`` the actual
speed, as for encoders), so a commanded input is first turned into the actual speed by the lag; the
slip then does not absorb the lag.

The rule, written once here (:data:`MOTOR_LAG`) and generated into ``generated/slip_motor_lag_{d,f}.c``
for the C runtime (``slip_command_lag_step``): a command sample at ``t[k]`` is the command in force
from ``t[k]`` until the next sample (a command is held, as a controller sends it). Over the interval
``(t[k-1], t[k]]`` of ``dt`` the command ``c = cmd[k-1]`` is constant, so the first-order lag
``w' = (c - w) / tau`` is solved exactly::

    a        = 1 - exp(-dt / tau)                     (-expm1(-dt / tau): no cancellation for dt << tau)
    w[k]     = w[k-1] + a (c - w[k-1])                (the actual speed at t[k])
    u[k]     = c + (w[k-1] - c) a tau / dt            (its mean over the interval: the estimator's input)

The estimators' input ``u[k]`` is the interval mean, as an encoder's count difference is (the time
convention of :mod:`slipest.models.model`). Sample 0 starts in steady state: ``w[0] = u[0] = cmd[0]``
(at rest for a log that starts standing). An input whose ``tau`` is 0 is an encoder, passed through.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np


def _motor_lag() -> ca.Function:
    w, cmd, dt, tau = (ca.SX.sym(n) for n in ("w", "cmd", "dt", "tau"))
    a = -ca.expm1(-dt / tau)
    w_next = w + a * (cmd - w)
    w_mean = cmd + (w - cmd) * (a * tau / dt)
    return ca.Function("motor_lag", [w, cmd, dt, tau], [w_next, w_mean], ["w", "cmd", "dt", "tau"],
                       ["w_next", "w_mean"])


#: ``motor_lag(w, cmd, dt, tau) -> (w_next, w_mean)``: one interval of the lag (module docstring).
MOTOR_LAG = _motor_lag()
#: s, the largest motor lag a vehicle file may declare (a drive slower than a minute is not a lag).
LAG_MAX = 60.0


def check_lag(name: str, tau) -> float:
    """A motor lag time constant: a number in (0, LAG_MAX] s; ValueError naming ``name`` otherwise."""
    if isinstance(tau, bool) or not isinstance(tau, (int, float, np.integer, np.floating)) \
            or not math.isfinite(tau) or not 0 < tau <= LAG_MAX:
        raise ValueError(f"{name}: a motor lag must be a number in (0, {LAG_MAX:g}] s, got {tau!r}")
    return float(tau)


def actual_speeds(t, cmd, tau: float) -> np.ndarray:
    """The estimators' inputs (K,) from the commands ``cmd`` (K,) sampled at ``t`` (K,): sample 0 the
    command itself, then each interval's mean actual speed (module docstring)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    cmd = np.asarray(cmd, dtype=float).reshape(-1)
    tau = check_lag("tau", tau)
    if t.size != cmd.size or t.size < 1:
        raise ValueError(f"actual_speeds: t and cmd must have the same size >= 1, got {t.size} and {cmd.size}")
    if not (np.all(np.isfinite(cmd)) and np.all(np.diff(t) > 0)):
        raise ValueError("actual_speeds: the commands must be finite and the time strictly increasing")
    out = np.empty_like(cmd)
    out[0] = cmd[0]
    if t.size > 1:
        n = t.size - 1
        _, mean = MOTOR_LAG.mapaccum(n)(cmd[0], cmd[:-1].reshape(1, -1), np.diff(t).reshape(1, -1), tau)
        out[1:] = np.asarray(mean).reshape(-1)
    return out


def actual_inputs(t, U, lags) -> np.ndarray:
    """:func:`actual_speeds` of every column of ``U`` (K, nu) whose lag in ``lags`` (nu,) is > 0; the
    others (0: encoders) as they are."""
    U = np.array(U, dtype=float)
    lags = np.asarray(lags, dtype=float).reshape(-1)
    if U.ndim != 2 or lags.size != U.shape[1]:
        raise ValueError(f"actual_inputs: expected one lag per input column, got {lags.size} for shape {U.shape}")
    for j, tau in enumerate(lags):
        if tau != 0:
            U[:, j] = actual_speeds(t, U[:, j], float(tau))
    return U


class CommandLag:
    """The lag one sample at a time (a control loop's use): ``step(cmd, dt)`` returns the estimator's
    input; the same numbers as :func:`actual_inputs` on the whole recording. ``lags``: per input, the
    lag (s) of a commanded input, 0 for an encoder."""

    def __init__(self, lags):
        self.lags = np.array([0.0 if float(x) == 0 else check_lag(f"lags[{j}]", float(x))
                              for j, x in enumerate(np.asarray(lags, dtype=float).reshape(-1))])
        self.w = None
        self.cmd = None

    def step(self, u, dt=None) -> np.ndarray:
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.size != self.lags.size or not np.all(np.isfinite(u)):
            raise ValueError(f"CommandLag.step: expected {self.lags.size} finite inputs, got {u.tolist()}")
        if self.w is None:
            self.w, self.cmd = u.copy(), u.copy()
            return u.copy()
        if np.any(self.lags > 0) and (dt is None or not (math.isfinite(dt) and dt > 0)):
            raise ValueError(f"CommandLag.step: dt must be finite and > 0, got {dt!r}")
        out = u.copy()
        for j, tau in enumerate(self.lags):
            if tau > 0:
                w_next, mean = MOTOR_LAG(self.w[j], self.cmd[j], dt, tau)
                self.w[j], out[j] = float(w_next), float(mean)
        self.cmd = u.copy()
        return out
