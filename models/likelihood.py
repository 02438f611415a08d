"""The innovation likelihood of a Kalman filter over whole logs, and the noise settings that maximise it.

For a filter whose model and noise settings are right, the innovations ``y_k`` are independent
``N(0, S_k)`` (the prediction error decomposition: Schweppe 1965; Harvey 1989, "Forecasting, structural
time series models and the Kalman filter", sec. 3.4), so a log's log-likelihood is::

    l(theta) = -1/2 sum_k ( y_k^T S_k^-1 y_k + log det S_k + m_k log 2 pi )          (H 3.4.7)

with ``m_k`` the channels present at step k (a masked channel's row of S is a unit row: log 1 = 0). No
truth is used: only the logs' inputs and measurements. The filter is the shipped EKF or UKF step
Function itself (built with ``fit=True``: two more outputs, log det S and diag S), folded over a log's
steps as one CasADi expression (``Function.mapaccum``), so ``l`` and its gradient are exact
(algorithmic differentiation through every step), and IPOPT maximises the sum over the logs in the
log-stds ``theta`` (bounded; limited-memory Hessian). Each log's value and gradient is a pure function of
(log, settings): :func:`log_value_and_gradient` is the task a Dask scheduler runs (:class:`Executor`).

What is fitted (:func:`default_params`): every positive process std, and the std of every non-GNSS
measurement channel that the logs have (grouped as the vehicle file states them: ``yaw_rate_std``,
``velocity_std``, ``wheel_angle_std``). The GNSS measurement noise is held at its physical value by
default: GNSS errors are correlated in time, so a white-noise likelihood drives it to its lower bound and
puts the error into the process noise (the fit that :func:`check_fit` calls degenerate). Instead:

- ``fit_gnss=True``: the GNSS white noise fitted too (``antenna_std``; to show that failure);
- ``gnss_markov=True``: a first-order Gauss-Markov GNSS error state added to the model (:func:`with_gnss_markov`):
  per GNSS channel ``e' = -e / tau + w``, measured as ``z = h(x) + e + v``, with the antenna error's std
  ``gnss_markov_std`` and time constant ``gnss_markov_tau`` fitted (the white part held).

Standard errors: from the inverse Hessian of ``-l`` in the log-stds (central differences of the exact
gradient), ``se(value) = value * se(theta)``; none for a parameter at a bound.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import sys
import time
from functools import lru_cache
from typing import Callable

import casadi as ca
import numpy as np

from .estimator import Tuning
from .model import Model, ModelSpec

LOG_2PI = math.log(2 * math.pi)
#: GNSS channels per model kind: held at the vehicle file's physical value unless fit_gnss.
GNSS_CHANNELS = {"skid_steer": ("X", "Y", "phi"), "single_wheel": ("X", "Y")}
#: The vehicle file's [noise] key of each measurement channel, per model kind.
CHANNEL_KEYS = {
    "skid_steer": {"X": "antenna_std", "Y": "antenna_std", "phi": "antenna_std", "yaw_rate": "yaw_rate_std",
                   "v_e": "velocity_std", "v_n": "velocity_std"},
    "single_wheel": {"X": "position_std", "Y": "position_std", "theta": "wheel_angle_std"},
}
#: Default bounds of a fitted std: its start value divided and multiplied by this.
BOUND_FACTOR = 100.0
#: Default start and bounds of the Gauss-Markov GNSS error (the antenna's std m, the time constant s).
MARKOV_START = {"gnss_markov_std": 0.02, "gnss_markov_tau": 5.0}
MARKOV_BOUNDS = {"gnss_markov_std": (1e-4, 10.0), "gnss_markov_tau": (0.1, 600.0)}
#: A parameter within this (in log) of a bound is "at the bound".
AT_BOUND_LOG = 1e-2
#: Degenerate when, after the fit, a channel's normalised innovations have a lag-1 autocorrelation above this.
AUTOCORR_MAX = 0.5
#: Degenerate when a fitted white GNSS std ends more than this many standard errors below the vehicle file's
#: (physical) value: a receiver's error is at least its white noise, so the fit has put the rest elsewhere.
GNSS_SE_BELOW = 2.0
#: Two-sided probability outside the NIS band.
NIS_ALPHA = 0.05


# -- the Gauss-Markov GNSS error state ----------------------------------------------------------------

@lru_cache(maxsize=None)
def with_gnss_markov(base: type) -> type:
    """A model spec class: ``base``'s, with a first-order Gauss-Markov error state ``e_<channel>`` per GNSS
    channel (``e' = -e / gnss_markov_tau``, its process noise the fit's) added to that channel's measurement.
    The time constant is a parameter of the model (a run-time input ``p``, as every parameter)."""
    gnss = GNSS_CHANNELS[base.family or base.name]
    n = len(base.states)
    meas = base.measurements

    @dataclasses.dataclass(frozen=True)
    class GnssMarkov(base):
        gnss_markov_tau: float = dataclasses.field(default=5.0, metadata={"unit": "s", "range": (1e-3, 1e6)})

        name = base.name + "_gnss_markov"
        family = base.family or base.name
        states = base.states + tuple(f"e_{c}" for c in gnss)

        def dynamics(self, x, u):
            return ca.vertcat(base.dynamics(self, x[:n], u), -x[n:] / self.gnss_markov_tau)

        def measurement(self, x, u):
            z = base.measurement(self, x[:n], u)
            return ca.vertcat(*[z[j] + (x[n + gnss.index(m)] if m in gnss else 0) for j, m in enumerate(meas)])

        def observability(self, x, u):
            return ca.vertcat(base.observability(self, x[:n], u), ca.SX.ones(len(gnss)))

    GnssMarkov.__qualname__ = GnssMarkov.__name__ = f"{base.__name__}GnssMarkov"
    return GnssMarkov


def markov_spec(spec: ModelSpec, tau: float = MARKOV_START["gnss_markov_tau"]) -> ModelSpec:
    cls = with_gnss_markov(type(spec))
    return cls(**dataclasses.asdict(spec), gnss_markov_tau=tau)


# -- what is fitted -----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Param:
    """One fitted setting: ``process_std.<state>``, a [noise] key (``yaw_rate_std`` ...) or a
    Gauss-Markov one; fitted as log(value) within [lower, upper]."""

    name: str
    start: float
    lower: float
    upper: float


@dataclasses.dataclass(frozen=True)
class FitSpec:
    """Everything but the data: the model, the filter, the settings held and the ones fitted.

    ``key_values``: the [noise] key value of each measurement group (e.g. ``antenna_std`` 0.02 m, whose
    channels' stds are ``meas_std`` = value * their ratio in ``tuning``); a group without one takes its first
    channel's std. Picklable and hashable (the Dask tasks key their compiled Functions on it).
    """

    spec: ModelSpec
    estimator: str
    tuning: Tuning
    params: tuple[Param, ...]
    key_values: tuple[tuple[str, float], ...] = ()
    gnss_markov: bool = False
    #: ca.Function -> ca.Function applied to the chunk Functions (slipest tune passes
    #: slipest.codegen.jit.compiled: C, about 10x faster); None: CasADi's virtual machine. A module-level
    #: function, so the spec stays picklable for Dask workers.
    jit: Callable[[ca.Function], ca.Function] | None = None

    @property
    def kind(self) -> str:
        return self.spec.kind

    def base_model(self) -> Model:
        return _model(self.spec)

    def model(self) -> Model:
        """The filter's model (with the Gauss-Markov states if asked)."""
        return _model(markov_spec(self.spec) if self.gnss_markov else self.spec)

    def groups(self) -> dict[str, tuple[float, list[int]]]:
        """[noise] key -> (its value in ``tuning``, the measurement indices it sets)."""
        keys = CHANNEL_KEYS[self.kind]
        given = dict(self.key_values)
        out: dict[str, tuple[float, list[int]]] = {}
        m = self.base_model()
        for j, c in enumerate(m.measurements):
            k = keys.get(c, f"meas_std.{c}")
            v, idx = out.get(k, (given.get(k, float(self.tuning.meas_std[j])), []))
            out[k] = (v, idx + [j])
        return out


def default_params(spec: ModelSpec, tuning: Tuning, channels_present, key_values=(), fit_gnss: bool = False,
                   gnss_markov: bool = False, bounds: dict | None = None) -> tuple[Param, ...]:
    """The settings fitted by default (module docstring); ``channels_present``: per measurement, whether any
    log has it; ``bounds``: name -> (lower, upper) overriding BOUND_FACTOR's."""
    bounds = bounds or {}
    fs = FitSpec(spec, "ekf", tuning, (), tuple(key_values))
    m = fs.base_model()
    out = []

    def add(name, v):
        lo, hi = bounds.get(name, MARKOV_BOUNDS.get(name, (v / BOUND_FACTOR, v * BOUND_FACTOR)))
        if not (0 < lo <= v <= hi):
            raise ValueError(f"tune: {name}: start {v:g} not within its bounds [{lo:g}, {hi:g}]")
        out.append(Param(name, float(v), float(lo), float(hi)))

    for j, s in enumerate(m.states):
        if tuning.process_std[j] > 0:
            add(f"process_std.{s}", float(tuning.process_std[j]))
    gnss = GNSS_CHANNELS[m.spec.kind]
    for key, (v, idx) in fs.groups().items():
        if not any(channels_present[j] for j in idx):
            continue
        if any(m.measurements[j] in gnss for j in idx) and not fit_gnss:
            continue
        add(key, v)
    if gnss_markov:
        for name, v in MARKOV_START.items():
            add(name, v)
    unknown = set(bounds) - {p.name for p in out}
    if unknown:
        raise ValueError(f"tune: bounds given for {', '.join(sorted(unknown))}, which are not fitted "
                         f"(fitted: {', '.join(p.name for p in out)})")
    return tuple(out)


@lru_cache(maxsize=32)
def _model(spec: ModelSpec) -> Model:
    return Model(spec)


@lru_cache(maxsize=32)
def _step(spec: ModelSpec, estimator: str) -> ca.Function:
    model = _model(spec)
    if estimator == "ekf":
        from .ekf import ekf_step_function
        return ekf_step_function(model, fit=True)
    if estimator == "ukf":
        from .ukf import ukf_step_function
        return ukf_step_function(model, fit=True)
    raise ValueError(f"tune: estimator {estimator!r} has no innovation likelihood (ekf or ukf)")


def settings(fs: FitSpec, theta):
    """(process_std, meas_std, init_std, p) of the filter's model for the log-values ``theta`` of
    ``fs.params`` (CasADi expressions of theta, or numbers for a numeric theta)."""
    symbolic = isinstance(theta, (ca.MX, ca.SX))
    exp = ca.exp if symbolic else np.exp
    val = {p.name: exp(theta[i]) for i, p in enumerate(fs.params)}
    m = fs.base_model()
    proc = [val.get(f"process_std.{s}", float(fs.tuning.process_std[j])) for j, s in enumerate(m.states)]
    init = [float(v) for v in fs.tuning.init_std]
    meas = [float(v) for v in fs.tuning.meas_std]
    for key, (v0, idx) in fs.groups().items():
        if key in val:
            for j in idx:
                meas[j] = val[key] * (float(fs.tuning.meas_std[j]) / v0)
    p = [float(v) for v in m.p]
    if fs.gnss_markov:
        sig = val.get("gnss_markov_std", MARKOV_START["gnss_markov_std"])
        tau = val.get("gnss_markov_tau", MARKOV_START["gnss_markov_tau"])
        v0, _ = fs.groups()[CHANNEL_KEYS[fs.kind][GNSS_CHANNELS[fs.kind][0]]]
        for c in GNSS_CHANNELS[fs.kind]:   # the channel's std per unit antenna std, as the white part's
            s_e = sig * (float(fs.tuning.meas_std[m.measurements.index(c)]) / v0)
            proc.append(s_e * (2 / tau) ** 0.5)          # stationary std s_e: q = 2 s_e^2 / tau
            init.append(s_e)
        p.append(tau)
    if symbolic:
        return ca.vertcat(*proc), ca.vertcat(*meas), ca.vertcat(*init), ca.vertcat(*p)
    return np.array(proc, float), np.array(meas, float), np.array(init, float), np.array(p, float)


def values(fs: FitSpec, theta) -> dict[str, float]:
    return {p.name: float(np.exp(theta[i])) for i, p in enumerate(fs.params)}


def theta_of(fs: FitSpec, vals: dict | None = None) -> np.ndarray:
    vals = vals or {}
    return np.log([vals.get(p.name, p.start) for p in fs.params])


# -- one log ------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True, eq=False)
class LogData:
    """One log as the estimators see it: ``t`` (K,), ``U`` (K, nu), ``Z`` (K, nz), ``mask`` (K, nz); ``Z``
    is 0 where ``mask`` is 0 (the runners' convention: a missing value may come in as NaN). ``tune`` and
    ``tune --estimator smo`` (slipest.models.smo_tune) both read logs as this."""

    name: str
    t: np.ndarray
    U: np.ndarray
    Z: np.ndarray
    mask: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "Z", np.where(np.asarray(self.mask) == 1, self.Z, 0.0))

    @property
    def key(self) -> str:
        h = hashlib.sha256(self.name.encode())
        for a in (self.t, self.U, self.Z, self.mask):
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        return h.hexdigest()[:16]

    @property
    def n_channel_samples(self) -> int:
        return int(self.mask[1:].sum())


#: Steps per compiled chunk of the fold: a log is folded chunk by chunk (the last one padded with steps
#: that have no measurement, whose likelihood term is exactly 0), so one compiled pair of Functions
#: serves logs of every length.
CHUNK = 128
#: dt of a padding step (s): it predicts over almost nothing, and nothing after it is read.
PAD_DT = 1e-9


def _fold(fs: FitSpec, K: int) -> ca.Function:
    """``fold(s0, data, settings) -> (s (ns, K-1), ll (1, K-1), y (nz, K-1), S_diag (nz, K-1), min_pivot)``
    over K - 1 steps; s = [x; vec(L)], a data column = [u; z; mask; dt], settings = [q; r; 0 (nx); p]."""
    return _step_fold(fs.spec, fs.estimator, fs.gnss_markov).mapaccum("likelihood_fold", K - 1)


@lru_cache(maxsize=32)
def _step_fold(spec, estimator, gnss_markov) -> ca.Function:
    fspec = markov_spec(spec) if gnss_markov else spec
    model = _model(fspec)
    step = _step(fspec, estimator)
    nx, nu, nz, n_p = model.nx, model.nu, model.nz, model.n_p
    s = ca.SX.sym("s", nx + nx * nx)
    d = ca.SX.sym("d", nu + 2 * nz + 1)
    par = ca.SX.sym("par", 2 * nx + nz + n_p)
    x, L = s[:nx], ca.reshape(s[nx:], nx, nx)
    u, z, mask, dt = d[:nu], d[nu:nu + nz], d[nu + nz:nu + 2 * nz], d[nu + 2 * nz]
    q, r, p = par[:nx], par[nx:nx + nz], par[2 * nx + nz:]
    x_n, L_n, _, y, nis, _, piv, logdet, s_diag = step(x, L, u, z, mask, dt, q, r, p)
    ll = -0.5 * (nis + logdet + ca.sum1(mask) * LOG_2PI)
    return ca.Function("likelihood_step", [s, d, par], [ca.vertcat(x_n, ca.vec(L_n)), ll, y, s_diag, piv],
                       ["s", "d", "par"], ["s_next", "ll", "y", "S_diag", "min_pivot"])


@lru_cache(maxsize=32)
def _chunk_functions(spec, estimator, gnss_markov, jit=None) -> tuple[ca.Function, ca.Function]:
    """``forward(s0, D, par) -> (s_end, l)`` and ``adjoint(s0, D, par, seed) -> (l, ds0, dpar)`` of one
    chunk (the gradient of ``l + seed^T s_end``: reverse-mode AD through the CHUNK steps), each passed
    through ``jit`` (e.g. compiled to C) when given."""
    st = _step_fold(spec, estimator, gnss_markov)
    fold = st.mapaccum("fold", CHUNK)
    s0 = ca.MX.sym("s0", st.size1_in(0))
    D = ca.MX.sym("D", st.size1_in(1), CHUNK)
    par = ca.MX.sym("par", st.size1_in(2))
    seed = ca.MX.sym("seed", st.size1_in(0))
    S, ll = fold(s0, D, par)[:2]
    s_end, l = S[:, -1], ca.sum2(ll)
    obj = l + ca.dot(seed, s_end)
    name = f"lik_{spec.name}_{estimator}{'_gm' if gnss_markov else ''}"
    fwd = ca.Function(f"{name}_fwd", [s0, D, par], [s_end, l])
    adj = ca.Function(f"{name}_adj", [s0, D, par, seed], [l, ca.gradient(obj, s0), ca.gradient(obj, par)])
    return (jit(fwd), jit(adj)) if jit else (fwd, adj)


@lru_cache(maxsize=32)
def _settings_function(fs: FitSpec) -> ca.Function:
    """theta -> (par, L0 (vec), d par / d theta, d L0 / d theta)."""
    theta = ca.SX.sym("theta", len(fs.params))
    q, r, init, p = settings(fs, theta)
    par = ca.vertcat(q ** 2, r ** 2, ca.SX.zeros(fs.model().nx), p)
    L0 = ca.vec(ca.diag(init))
    return ca.Function("settings", [theta], [par, L0, ca.jacobian(par, theta), ca.jacobian(L0, theta)])


def _data(fs: FitSpec, log: LogData) -> tuple[np.ndarray, np.ndarray]:
    """(x0, data (nd, K-1)) of the fold for this log: x0 from the first measurement (as Estimator.run)."""
    model = fs.model()
    z0 = np.where(log.mask[0] == 1, log.Z[0], np.nan)
    x0 = np.zeros(model.nx)
    x0[:fs.base_model().nx] = fs.base_model().initial_state(z0)
    data = np.vstack([log.U[1:].T, np.where(log.mask[1:] == 1, log.Z[1:], 0.0).T, log.mask[1:].T,
                      np.diff(log.t)[None, :]])
    return x0, data


def _fold_inputs(fs: FitSpec, log: LogData, theta):
    """(s0, data, settings) of the whole-log fold at a numeric theta."""
    par, L0 = (np.asarray(v).reshape(-1) for v in _settings_function(fs)(np.asarray(theta, float))[:2])
    x0, data = _data(fs, log)
    return np.concatenate([x0, L0]), data, par


def log_value_and_gradient(fs: FitSpec, log: LogData, theta) -> tuple[float, np.ndarray]:
    """The per-log task: (l, dl/dtheta) at theta, exact: the compiled chunks forward, then their adjoints
    backward (reverse-mode AD through the whole log), then the chain rule through the settings."""
    fwd, adj = _chunk_functions(fs.spec, fs.estimator, fs.gnss_markov, fs.jit)
    par, L0, dpar, dL0 = _settings_function(fs)(np.asarray(theta, dtype=float))
    x0, data = _data(fs, log)
    n = data.shape[1]
    n_chunks = -(-n // CHUNK)
    pad = np.zeros((data.shape[0], n_chunks * CHUNK - n))
    pad[-1] = PAD_DT
    data = np.hstack([data, pad])
    s = [np.concatenate([x0, np.asarray(L0).reshape(-1)])]
    for c in range(n_chunks - 1):
        s.append(np.asarray(fwd(s[-1], data[:, c * CHUNK:(c + 1) * CHUNK], par)[0]).reshape(-1))
    seed = np.zeros(s[0].size)
    g_par = np.zeros(np.asarray(par).size)
    total = 0.0
    for c in reversed(range(n_chunks)):
        l, ds, dp = adj(s[c], data[:, c * CHUNK:(c + 1) * CHUNK], par, seed)
        total += float(l)
        seed = np.asarray(ds).reshape(-1)
        g_par += np.asarray(dp).reshape(-1)
    nxx = s[0].size - np.asarray(L0).size
    g = np.asarray(dpar).T @ g_par + np.asarray(dL0).T @ seed[nxx:]
    return total, np.asarray(g, dtype=float).reshape(-1)


def value_function(fs: FitSpec, log: LogData) -> ca.Function:
    """``f(theta) -> (l, dl/dtheta)`` of one log as one CasADi expression (the whole fold, AD by CasADi, in
    its virtual machine): the reference :func:`log_value_and_gradient` is checked against."""
    theta = ca.MX.sym("theta", len(fs.params))
    q, r, init, p = settings(fs, theta)
    par = ca.vertcat(q ** 2, r ** 2, ca.DM.zeros(fs.model().nx), p)
    x0, data = _data(fs, log)
    out = _fold(fs, log.t.size)(ca.vertcat(ca.DM(x0), ca.vec(ca.diag(init))), ca.DM(data), par)
    ll = ca.sum2(out[1])
    return ca.Function("log_likelihood", [theta], [ll, ca.gradient(ll, theta)], ["theta"], ["l", "g"])


@dataclasses.dataclass
class Innovations:
    """One log's filter run at some settings: per step (after the first) the log-likelihood term, the
    innovation, diag S and the smallest pivot (> 0: every factor positive definite)."""

    ll: np.ndarray          # (K-1,)
    y: np.ndarray           # (K-1, nz)
    S_diag: np.ndarray      # (K-1, nz)
    min_pivot: np.ndarray   # (K-1,)
    mask: np.ndarray        # (K-1, nz)
    t: np.ndarray           # (K-1,)

    @property
    def normalised(self) -> np.ndarray:
        """y_j / sqrt(S_jj), NaN where the channel is masked."""
        return np.where(self.mask == 1, self.y / np.sqrt(self.S_diag), np.nan)


def innovations(fs: FitSpec, log: LogData, theta) -> Innovations:
    s0, data, par = _fold_inputs(fs, log, np.asarray(theta, dtype=float))
    _, ll, y, sd, piv = _fold(fs, log.t.size)(s0, data, par)
    return Innovations(np.asarray(ll).reshape(-1), np.asarray(y).T, np.asarray(sd).T, np.asarray(piv).reshape(-1),
                       log.mask[1:].copy(), log.t[1:].copy())


# -- where the per-log work runs ----------------------------------------------------------------------

class Executor:
    """Runs the per-log tasks: ``"serial"`` (a loop), ``"local"`` (Dask's in-process threaded scheduler,
    the default) or a Dask cluster (``scheduler`` an address ``tcp://host:port`` or a
    ``distributed.Client``), where the logs are scattered once and each evaluation is one task per log.
    The sum over the logs is formed here, in the logs' order, so every executor gives the same numbers."""

    def __init__(self, scheduler="local"):
        self.client = None
        self.scheduler = scheduler
        if scheduler not in ("serial", "local"):
            from distributed import Client
            self.client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
            self._own = not isinstance(scheduler, Client)
        self._scattered: dict = {}

    def map(self, fn, items: list, *args) -> list:
        if self.scheduler == "serial":
            return [self._call(fn, it, args) for it in items]
        if self.client is None:
            import dask
            return list(dask.compute(*[dask.delayed(self._call, pure=False)(fn, it, args) for it in items],
                                     scheduler="threads"))
        key = tuple(id(it) for it in items)
        if key not in self._scattered:
            self._scattered = {key: self.client.scatter(items, broadcast=False)}
        futures = [self.client.submit(self._call, fn, f, args, pure=False) for f in self._scattered[key]]
        return self.client.gather(futures)

    @staticmethod
    def _call(fn, item, args):
        """``fn(args[0], item, *args[1:])``: the FitSpec first, then the log, then the rest."""
        return fn(args[0], item, *args[1:])

    def close(self):
        if self.client is not None and getattr(self, "_own", False):
            self.client.close()


# -- the fit ------------------------------------------------------------------------------------------

@dataclasses.dataclass
class FitResult:
    fs: FitSpec
    theta0: np.ndarray
    theta: np.ndarray
    loglik0: float
    loglik: float
    std_errors: dict[str, float]
    at_bound: list[str]
    iterations: int
    status: str
    seconds: float
    n_channel_samples: int

    @property
    def values(self) -> dict[str, float]:
        return values(self.fs, self.theta)

    def tuning(self) -> Tuning:
        """The fitted settings as a Tuning of the base model (without the Gauss-Markov states)."""
        q, r, init, _ = settings(self.fs, self.theta)
        nx = self.fs.base_model().nx
        return Tuning(tuple(float(v) for v in q[:nx]), tuple(float(v) for v in r), tuple(float(v) for v in init[:nx]))


def total(fs: FitSpec, logs: list[LogData], theta, executor: Executor) -> tuple[float, np.ndarray]:
    """Sum over the logs of (l, dl/dtheta), each log one task, summed in the logs' order."""
    parts = executor.map(log_value_and_gradient, logs, fs, np.asarray(theta, dtype=float))
    f = 0.0
    g = np.zeros(len(fs.params))
    for fi, gi in parts:
        f += fi
        g = g + gi
    return f, g


class _Objective(ca.Callback):
    """-l / N (N: the channel samples) for IPOPT, with its exact gradient; one evaluation per new theta."""

    def __init__(self, evaluate, n: int, scale: float):
        ca.Callback.__init__(self)
        self.evaluate, self.n, self.scale = evaluate, n, scale
        self.last = (None, None, None)
        self.evaluations = 0
        self.construct("tune_objective", {"enable_fd": False})

    def value(self, theta):
        theta = np.asarray(theta, dtype=float).reshape(-1)
        if self.last[0] is None or not np.array_equal(theta, self.last[0]):
            f, g = self.evaluate(theta)
            self.evaluations += 1
            self.last = (theta.copy(), -f / self.scale, -g / self.scale)
        return self.last[1], self.last[2]

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, 1)

    def eval(self, arg):
        return [self.value(arg[0])[0]]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jac = _Gradient(self, name, opts)
        return self._jac


class _Gradient(ca.Callback):
    def __init__(self, obj: _Objective, name, opts):
        ca.Callback.__init__(self)
        self.obj = obj
        self.construct(name, opts)

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.obj.n, 1) if i == 0 else ca.Sparsity.dense(1, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, self.obj.n)

    def eval(self, arg):
        return [ca.DM(self.obj.value(arg[0])[1]).T]


class _Iterations(ca.Callback):
    """IPOPT's iteration callback: one progress line per iteration (objective, step length in theta)."""

    def __init__(self, nx: int, scale: float, stream, label: str):
        ca.Callback.__init__(self)
        self.nx, self.scale, self.stream, self.label = nx, scale, stream, label
        self.k = 0
        self.prev = None
        self.construct("tune_iterations", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx, 1)
        if n == "f":
            return ca.Sparsity.dense(1, 1)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        x = np.asarray(arg[0]).reshape(-1)
        step = float(np.max(np.abs(x - self.prev))) if self.prev is not None else 0.0
        self.prev = x
        if self.stream is not None:
            print(f"  {self.label} iteration {self.k:3d}: -log-likelihood {float(arg[1]) * self.scale:.6e}, "
                  f"step {step:.3e} (max |d log std|)", file=self.stream, flush=True)
        self.k += 1
        return [0]


def fit(fs: FitSpec, logs: list[LogData], executor: Executor | None = None, max_iter: int = 60, tol: float = 1e-5,
        progress=sys.stderr, label: str = "tune") -> FitResult:
    """Maximise the summed log-likelihood over ``fs.params`` with IPOPT (log-stds within their bounds)."""
    if not fs.params:
        raise ValueError("tune: nothing to fit (no parameter is free)")
    executor = executor or Executor()
    t0 = time.perf_counter()
    n = len(fs.params)
    N = sum(lg.n_channel_samples for lg in logs)
    if N == 0:
        raise ValueError("tune: the logs have no measurement after their first step")
    obj = _Objective(lambda th: total(fs, logs, th, executor), n, float(N))
    x = ca.MX.sym("theta", n)
    iters = _Iterations(n, float(N), progress, label)
    solver = ca.nlpsol("tune", "ipopt", {"x": x, "f": obj(x)}, {
        "ipopt.hessian_approximation": "limited-memory", "ipopt.print_level": 0, "print_time": False,
        "ipopt.max_iter": int(max_iter), "ipopt.tol": tol, "ipopt.acceptable_tol": 1e-3, "ipopt.acceptable_iter": 5,
        "ipopt.sb": "yes", "iteration_callback": iters})
    theta0 = theta_of(fs)
    lo = np.log([p.lower for p in fs.params])
    hi = np.log([p.upper for p in fs.params])
    f0 = -obj.value(theta0)[0] * N
    sol = solver(x0=theta0, lbx=lo, ubx=hi)
    theta = np.asarray(sol["x"]).reshape(-1)
    stats = solver.stats()
    f1 = -obj.value(theta)[0] * N
    at = [p.name for i, p in enumerate(fs.params) if min(theta[i] - lo[i], hi[i] - theta[i]) < AT_BOUND_LOG]
    se = standard_errors(lambda th: total(fs, logs, th, executor)[1], theta,
                         [i for i, p in enumerate(fs.params) if p.name not in at])
    return FitResult(fs, theta0, theta, f0, f1, {p.name: se.get(i, math.nan) * math.exp(theta[i])
                                                   for i, p in enumerate(fs.params)},
                     at, int(stats.get("iter_count", 0)), str(stats.get("return_status", "")),
                     time.perf_counter() - t0, N)


def standard_errors(gradient, theta, free: list[int], h: float = 1e-4) -> dict[int, float]:
    """Approximate standard errors of theta[free]: sqrt of the diagonal of the inverse of the Hessian of
    -l over the free parameters, the Hessian from central differences of the exact gradient."""
    if not free:
        return {}
    H = np.zeros((len(free), len(free)))
    for a, i in enumerate(free):
        e = np.zeros(theta.size)
        e[i] = h
        H[:, a] = -(gradient(theta + e)[free] - gradient(theta - e)[free]) / (2 * h)
    H = (H + H.T) / 2
    try:
        C = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return {i: math.nan for i in free}
    d = np.diag(C)
    return {i: (math.sqrt(d[a]) if d[a] > 0 else math.nan) for a, i in enumerate(free)}


# -- is the fit to be trusted? ------------------------------------------------------------------------

@dataclasses.dataclass
class ChannelStats:
    """One measurement channel over the logs: samples, NIS mean (y^2 / S_jj, chi-square(1) per sample
    for a filter whose noise is right: mean 1), the lag-1 autocorrelation rho of the normalised innovations
    (0 for white innovations), the effective sample size n_eff = n (1 - rho) / (1 + rho) (an AR(1)
    sequence's; rho below 0 taken as 0) and the two-sided band of the NIS mean for n_eff independent
    samples: chi2(n_eff) / n_eff. Even a right filter's innovations are correlated a little over a short
    log (its linearisation, its start), and the band for n independent samples then flags good fits."""

    name: str
    n: int
    nis_mean: float
    band: tuple[float, float]
    autocorr: float
    n_eff: float = math.nan

    @property
    def in_band(self) -> bool:
        return self.band[0] <= self.nis_mean <= self.band[1]


def channel_stats(model: Model, runs: list[Innovations], alpha: float = NIS_ALPHA) -> list[ChannelStats]:
    """Per measurement channel with samples, pooled over the logs (the autocorrelation within each log,
    weighted by its samples)."""
    from scipy.stats import chi2

    out = []
    for j, c in enumerate(model.measurements):
        vals, rho_sum, rho_n = [], 0.0, 0
        for r in runs:
            v = r.normalised[:, j]
            v = v[np.isfinite(v)]
            vals.append(v)
            if v.size > 2 and np.std(v) > 0:
                rho_sum += float(np.corrcoef(v[1:], v[:-1])[0, 1]) * v.size
                rho_n += v.size
        v = np.concatenate(vals) if vals else np.zeros(0)
        if v.size == 0:
            continue
        n = int(v.size)
        rho = rho_sum / rho_n if rho_n else math.nan
        r = min(max(rho, 0.0), 1.0 - 1e-9) if np.isfinite(rho) else 0.0
        n_eff = max(n * (1 - r) / (1 + r), 1.0)
        band = (float(chi2.ppf(alpha / 2, n_eff) / n_eff), float(chi2.ppf(1 - alpha / 2, n_eff) / n_eff))
        out.append(ChannelStats(c, n, float(np.mean(v ** 2)), band, rho, n_eff))
    return out


@dataclasses.dataclass
class Check:
    """The verdict on a fit: degenerate when any reason is given."""

    before: list[ChannelStats]
    after: list[ChannelStats]
    reasons: list[str]
    min_pivot: float

    @property
    def degenerate(self) -> bool:
        return bool(self.reasons)


def check_fit(res: FitResult, logs: list[LogData], runs0=None, runs1=None) -> Check:
    """A fit is degenerate (not to be written) when a parameter ends at a bound, when a fitted white GNSS
    std ends below its physical value (GNSS_SE_BELOW standard errors), when a channel's
    normalised innovations stay correlated (lag-1 autocorrelation above AUTOCORR_MAX after the fit), or when
    the likelihood rose but a channel's NIS mean is outside its chi-square band; also when a factor of the
    filter was not positive definite on some step."""
    fs = res.fs
    runs0 = runs0 or [innovations(fs, lg, res.theta0) for lg in logs]
    runs1 = runs1 or [innovations(fs, lg, res.theta) for lg in logs]
    model = fs.model()
    before, after = channel_stats(model, runs0), channel_stats(model, runs1)
    reasons = [f"{p} ended at a bound ({res.values[p]:.4g}, bounds [{q.lower:g}, {q.upper:g}])"
               for p in res.at_bound for q in fs.params if q.name == p]
    gnss = GNSS_CHANNELS[fs.kind]
    for key, (v0, idx) in fs.groups().items():     # a white GNSS fit below the receiver's own white noise
        v, se = res.values.get(key), res.std_errors.get(key, math.nan)
        if v is not None and any(fs.base_model().measurements[j] in gnss for j in idx) and \
                v < v0 - GNSS_SE_BELOW * (se if np.isfinite(se) else 0.0):
            reasons.append(f"{key} fitted below its physical value ({v:.4g} < {v0:.4g}, {GNSS_SE_BELOW:g} standard "
                           f"errors {se:.2g}): correlated GNSS error put into the process noise (--gnss-markov "
                           f"models it; by default the GNSS noise is held)")
    for c in after:
        if c.autocorr > AUTOCORR_MAX:
            reasons.append(f"{c.name}: the normalised innovations stay correlated (lag-1 autocorrelation "
                           f"{c.autocorr:.2f} > {AUTOCORR_MAX:g})")
    if res.loglik > res.loglik0:
        for c in after:
            if not c.in_band:
                reasons.append(f"{c.name}: the likelihood rose but its NIS mean {c.nis_mean:.3f} is outside its "
                               f"{100 * (1 - NIS_ALPHA):g} % chi-square band [{c.band[0]:.3f}, {c.band[1]:.3f}]")
    piv = min(float(np.min(r.min_pivot)) for r in runs1)
    if not piv > 0:
        reasons.append(f"a covariance factor of the fitted filter is not positive definite (min pivot {piv:.3g})")
    return Check(before, after, reasons, piv)
