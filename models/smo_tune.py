"""The SMO's gains and equivalent-control cut-off tuned from the logs alone: the H-ahead pose prediction error.

The SMO has no noise model, so it has no likelihood; what it can be judged by without truth is how well
its slip estimates predict the measured pose. The criterion, for one log::

    J = sum_j  sum_c ( (z_j,c - h_c(x^_j|k))^2 / sigma_c^2 )                                (1)

over every step j at which any of the observer's channels (the pose: X, Y, heading; the single wheel's
X, Y, wheel angle) is measured, and the channels c measured there, that has a step k with t_k <= t_j - H
(the last such k); ``x^_j|k`` is the SMO's estimate at k dead-reckoned to j with the
model's kinematics (its RK4 step ``f_disc``), the logged wheel speeds and the slip estimates of k held,
no correction; ``sigma_c`` the declared std of the channel (the vehicle file's [noise]); heading errors
wrapped. The total is the sum over the logs. No truth is used.

Why a horizon H of about a second (:data:`HORIZON_S`) and not one step: over one 20 ms step the pose moves
by V dt, and a slip error di changes that by V dt di (1 mm for di = 0.05 at 1 m/s), far below the GNSS
noise (cm): the one-step error is the measurement noise whatever the slips. With the true slips held it
is within 1 % of the error with zero slips held (tests/test_tune.py; docs/bench/smo-tune.md), so it
cannot tell good slip estimates from none. Over H the slip error grows to V H di (5 cm at 1 s), above
the noise, while H stays short against the time the slips change over (terrain, turns: seconds).
docs/bench/smo-tune.md (scripts/smo_tune_report.py) shows the criterion at H from one step
to 2 s against the truth's slip RMSE on the simulator's logs, and gains tuned at each H on held-out logs.

The optimiser: the SMO's sign terms and its sliding/not-sliding switch make J piecewise smooth at best
(a gain below the Lyapunov bound loses the sliding mode: J jumps), so no gradient method (IPOPT, as the
Kalman filters' likelihood uses) is used: Nelder-Mead (scipy) in the log of the settings, bounded,
from the vehicle file's values. Each evaluation runs the SMO's own step Function over each log as one
CasADi fold (``mapaccum``: the runner's steps exactly, the full profile; the lean profile's windowed
checks go through the runner).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time

import casadi as ca
import numpy as np

from .likelihood import LogData
from .model import Model, wrap_angle
from .smo import DEFAULT_GAINS, GAIN_NAMES, SMO, SMOOptions, design_lowpass, SMO_CHANNELS

#: Default horizon H (s) of the prediction error (module doc: why about a second).
HORIZON_S = 1.0
#: Bounds of a tuned gain: its start value divided and multiplied by this.
BOUND_FACTOR = 10.0
#: The cut-off's lower bound: its start value divided by this (on the simulator's logs the criterion and
#: the truth's slip RMSE both go on falling below start / 10: docs/bench/smo-tune.md).
CUTOFF_LOW_FACTOR = 100.0
#: The cut-off's upper bound, as a fraction of the logs' sample rate (the Butterworth stays below Nyquist).
CUTOFF_MAX_FRACTION = 0.25
#: A setting within this (in log) of a bound is "at the bound".
AT_BOUND_LOG = 1e-2
#: Nelder-Mead's first simplex: each setting times this.
SIMPLEX_FACTOR = 2.0


@dataclasses.dataclass(frozen=True)
class Setting:
    name: str            # a gain's name, or "cutoff_hz"
    start: float
    lower: float
    upper: float


def default_settings(model: Model, gains: dict, cutoff_hz: float, logs: list[LogData],
                     bounds: dict | None = None) -> list[Setting]:
    """The model's gains and the cut-off, started at the given values (the model's defaults where not
    given), each bounded by :data:`BOUND_FACTOR` (the cut-off's lower bound: :data:`CUTOFF_LOW_FACTOR`); the
    cut-off also below :data:`CUTOFF_MAX_FRACTION` of the fastest log's median sample rate. ``bounds``:
    name -> (lower, upper) replacing those (the vehicle file's ``[tune.bounds]``)."""
    kind = model.spec.kind
    bounds = bounds or {}
    out = []

    def add(name, v, lo, hi):
        lo, hi = bounds.get(name, (lo, hi))
        if not (0 < lo <= v <= hi):
            raise ValueError(f"{name}: start {v:g} not within its bounds [{lo:g}, {hi:g}]")
        out.append(Setting(name, v, lo, hi))

    for k in GAIN_NAMES[kind]:
        v = float(gains.get(k, DEFAULT_GAINS[kind][k]))
        if not v > 0:
            raise ValueError(f"[smo] {k} = {v}: a gain tuned in the log must start > 0")
        add(k, v, v / BOUND_FACTOR, v * BOUND_FACTOR)
    rate = max(1.0 / float(np.median(np.diff(lg.t))) for lg in logs)
    nyquist = CUTOFF_MAX_FRACTION * rate
    hi = min(cutoff_hz * BOUND_FACTOR, nyquist)
    if not cutoff_hz < hi:
        raise ValueError(f"[smo] cutoff_hz = {cutoff_hz}: not below {CUTOFF_MAX_FRACTION:g} of the logs' "
                         f"{rate:.3g} Hz sample rate")
    add("cutoff_hz", float(cutoff_hz), cutoff_hz / CUTOFF_LOW_FACTOR, hi)
    if out[-1].upper > nyquist:
        raise ValueError(f"cutoff_hz: upper bound {out[-1].upper:g} not below {CUTOFF_MAX_FRACTION:g} of the "
                         f"logs' {rate:.3g} Hz sample rate")
    unknown = set(bounds) - {st.name for st in out}
    if unknown:
        raise ValueError(f"bounds given for {', '.join(sorted(unknown))}, which are not tuned "
                         f"(tuned: {', '.join(st.name for st in out)})")
    return out


class Criterion:
    """Equation (1) of the module doc over a set of logs, for the SMO of ``model`` built with ``options``
    (its structure: profile, filter order and method, ...), the gains and cut-off the argument of
    :meth:`__call__`; ``meas_std``: the declared std of each measurement (the vehicle file's)."""

    def __init__(self, model: Model, options: SMOOptions, meas_std, logs: list[LogData], horizon: float = HORIZON_S):
        if not (math.isfinite(horizon) and horizon > 0):
            raise ValueError(f"horizon: must be > 0 s, got {horizon}")
        self.model, self.options, self.logs, self.horizon = model, options, logs, float(horizon)
        self.std = np.asarray(meas_std, dtype=float)[:SMO_CHANNELS]
        self.smo = SMO(model, options=options)          # its step Function and initial state; gains are inputs
        self.gain_names = GAIN_NAMES[model.spec.kind]
        self._folds: dict[int, ca.Function] = {}
        self._maps: dict[tuple, tuple[ca.Function, ca.Function]] = {}
        self._starts = [self._pairs(lg) for lg in logs]
        self.evaluations = 0

    def _pairs(self, lg: LogData):
        """(j, k) of eq. (1): every step j with one of its observer channels measured, and k the last step
        at or before t_j - H (no pair when the log starts later)."""
        pose = np.any(lg.mask[:, :SMO_CHANNELS] == 1, axis=1)
        j = np.nonzero(pose)[0]
        k = np.searchsorted(lg.t, lg.t[j] - self.horizon, side="right") - 1
        ok = k >= 0
        return j[ok], k[ok]

    def estimates(self, lg: LogData, gains: dict, cutoff_hz: float) -> np.ndarray:
        """The SMO's estimates (K, nx) over the log: the runner's (reset from the first sample, then one
        step per sample), with the step Function folded over the log (the full profile)."""
        smo = self.smo
        smo.reset(z0=np.where(lg.mask[0] == 1, lg.Z[0], np.nan))
        g = np.array([float(gains[k]) for k in self.gain_names])
        dts = np.diff(lg.t)
        if smo.check_function is not None:   # lean: the runner (its checks are between steps)
            runner = SMO(self.model, gains=dict(zip(self.gain_names, g)), options=self.options, cutoff_hz=cutoff_hz)
            return runner.run(lg.t, lg.U, np.where(lg.mask == 1, lg.Z, np.nan), lg.mask).x
        uniq, inv = np.unique(dts, return_inverse=True)
        o = self.options
        coeffs = np.column_stack([design_lowpass(cutoff_hz, d, o.order, o.filter_method).coefficients for d in uniq])
        n = dts.size
        if n not in self._folds:
            self._folds[n] = smo.step_function.mapaccum("smo_fold", n)
        out = self._folds[n](smo.xo, lg.U[1:].T, lg.Z[1:].T, lg.mask[1:].T, dts[None, :], g, coeffs[:, inv],
                             self.model.p)
        x = np.array(out[1].full()).T
        return np.vstack([smo.state_estimate()[None, :], x])

    def errors(self, i: int, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(t_j, normalised errors (n, SMO_CHANNELS)) of eq. (1) of log i, from the estimates X; 0 where the
        channel is not measured."""
        lg, (j, k) = self.logs[i], self._starts[i]
        m = self.model
        if j.size == 0:
            return lg.t[j], np.zeros((0, SMO_CHANNELS))
        steps = j - k
        N = int(steps.max())
        key = (j.size, N)
        if key not in self._maps:   # N RK4 steps from each start (one call: mapaccum over steps, map over starts)
            self._maps[key] = (m.f_disc.mapaccum(N).map(j.size), m.h.map(j.size))
        f, h = self._maps[key]
        s = np.arange(1, N + 1)
        idx = np.minimum(k[:, None] + s, lg.t.size - 1)                           # (starts, N)
        dt = np.where(s <= steps[:, None], lg.t[idx] - lg.t[idx - 1], 0.0)       # dt 0: RK4 holds the state
        U = lg.U[idx].reshape(-1, m.nu).T
        x = np.array(f(X[k].T, U, dt.reshape(1, -1), m.p).full())[:, N - 1::N]
        z = np.array(h(x, lg.U[j].T, np.repeat(m.p[:, None], j.size, axis=1)).full())[:SMO_CHANNELS].T
        e = lg.Z[j, :SMO_CHANNELS] - z
        ang = m.angle_measurement_mask[:SMO_CHANNELS]
        e[:, ang] = wrap_angle(e[:, ang])
        return lg.t[j], lg.mask[j, :SMO_CHANNELS] * e / self.std

    def per_log(self, gains: dict, cutoff_hz: float) -> list[float]:
        """Eq. (1) of each log (inf where the SMO's state went non-finite)."""
        self.evaluations += 1
        out = []
        for i, lg in enumerate(self.logs):
            X = self.estimates(lg, gains, cutoff_hz)
            out.append(float(np.sum(self.errors(i, X)[1] ** 2)) if np.all(np.isfinite(X)) else math.inf)
        return out

    def __call__(self, gains: dict, cutoff_hz: float) -> float:
        return float(sum(self.per_log(gains, cutoff_hz)))

    @property
    def n_terms(self) -> int:
        """Steps with a pose fix (one channel at least) that enter eq. (1), over the logs."""
        return int(sum(j.size for j, _ in self._starts))


@dataclasses.dataclass
class Result:
    settings: list[Setting]
    start: dict              # name -> value (the vehicle file's)
    values: dict             # name -> tuned value
    criterion0: float
    criterion: float
    iterations: int
    evaluations: int
    seconds: float
    message: str
    history: list            # (iteration, criterion) per Nelder-Mead iteration

    @property
    def at_bound(self) -> list[str]:
        return [s.name for s in self.settings
                if min(abs(math.log(self.values[s.name] / s.lower)), abs(math.log(s.upper / self.values[s.name])))
                < AT_BOUND_LOG]

    def gains(self) -> dict:
        return {k: v for k, v in self.values.items() if k != "cutoff_hz"}


def _split(settings, theta) -> tuple[dict, float]:
    vals = {s.name: float(math.exp(v)) for s, v in zip(settings, theta)}
    return {k: v for k, v in vals.items() if k != "cutoff_hz"}, vals["cutoff_hz"]


def tune(crit: Criterion, settings: list[Setting], max_iter: int = 200, progress=sys.stderr, label: str = "") -> Result:
    """Nelder-Mead (scipy, bounded) on eq. (1) summed over the logs, in the log of the settings, from their
    start values; a progress line per iteration."""
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    theta0 = np.log([s.start for s in settings])
    lo, hi = np.log([s.lower for s in settings]), np.log([s.upper for s in settings])
    cache: dict[bytes, float] = {}

    def f(theta):
        theta = np.clip(theta, lo, hi)
        key = theta.tobytes()
        if key not in cache:
            cache[key] = crit(*_split(settings, theta))
        return cache[key]

    j0 = f(theta0)
    simplex = [theta0] + [theta0 + math.log(SIMPLEX_FACTOR) * np.eye(len(settings))[i] for i in range(len(settings))]
    simplex = np.clip(np.array(simplex), lo, hi)
    history = []
    prefix = f"{label}: " if label else ""

    def callback(xk):
        history.append((len(history) + 1, f(xk)))
        if progress is not None:
            g, c = _split(settings, xk)
            vals = ", ".join(f"{k} {v:.4g}" for k, v in {**g, "cutoff_hz": c}.items())
            print(f"  {prefix}iteration {len(history):3d}  criterion {history[-1][1]:.6g}  ({vals})", file=progress,
                  flush=True)

    r = minimize(f, theta0, method="Nelder-Mead", bounds=list(zip(lo, hi)), callback=callback,
                 options={"maxiter": max_iter, "initial_simplex": simplex, "xatol": 1e-2, "fatol": 1e-3 * max(j0, 1)})
    theta = np.clip(r.x, lo, hi)
    best = f(theta)
    if not best <= j0:        # never worse than the start
        theta, best = theta0, j0
    g, c = _split(settings, theta)
    return Result(settings, {s.name: s.start for s in settings}, {**g, "cutoff_hz": c}, j0, best, int(r.nit),
                  crit.evaluations, time.perf_counter() - t0, str(r.message), history)


__all__ = ["HORIZON_S", "Criterion", "LogData", "Result", "Setting", "default_settings", "tune"]
