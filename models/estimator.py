"""What every estimator shares: input checks, status flags, tuning, and the runner API.

Each estimator is, first, a pure CasADi Function for one step (``step_function``); the Python
runner here and the C runtime only hold the state and call it. A runner is used like this
(FilterPy's names where they fit; the whole text: docs/python-api.md)::

    from slipest.models import get_model
    from slipest.models.ekf import EKF
    ekf = EKF(get_model("skid_steer"), x0=x0)   # or z0=first measurement; or reset(x0) later
    res = ekf.step(u, z, dt)                    # one sample; res.x, res.status, res.info
    ekf.predict(u, dt); ekf.update(z)           # the same step in two calls
    out = ekf.run(t, U, Z)                      # a whole recording from the initial state (RunResult)

A rejected input raises :class:`InputError` and leaves the estimator's state as it was.
"""

from __future__ import annotations

import copy as copy_module

import dataclasses
import time
from typing import Callable

import numpy as np

from . import ranges
from .model import Model
from .status import Status  # noqa: F401  (the step API: StepResult.status)


class InputError(ValueError):
    """Bad input to an estimator (shape, non-finite value, dt <= 0); the state is unchanged."""


@dataclasses.dataclass(frozen=True)
class Tuning:
    """Noise settings shared by the filters (and the MHE weights).

    process_std: per state, std of the random walk per sqrt(second): Q = diag(process_std^2) * dt.
    meas_std:    per measurement, std of the measurement noise: R = diag(meas_std^2).
    init_std:    per state, std of the initial estimate: P0 = diag(init_std^2).

    Ranges (:mod:`slipest.models.ranges`): process_std^2 in [0, VARIANCE_MAX], meas_std^2 in
    [VARIANCE_MIN, VARIANCE_MAX], init_std^2 in [0, VARIANCE_MAX] (the Kalman filters and the MHE need
    P0 positive definite: init_std^2 >= VARIANCE_MIN).
    """

    process_std: tuple[float, ...]
    meas_std: tuple[float, ...]
    init_std: tuple[float, ...]

    def check(self, model: Model) -> "Tuning":
        for name, v, n in (("process_std", self.process_std, model.nx), ("meas_std", self.meas_std, model.nz),
                           ("init_std", self.init_std, model.nx)):
            a = np.asarray(v, dtype=float)
            if a.shape != (n,):
                raise InputError(f"tuning.{name}: expected {n} values for {model.name}, got shape {a.shape}")
            for x in a:
                check_std(f"tuning.{name}", x, measurement=name == "meas_std")
        return self

    @property
    def q(self) -> np.ndarray:
        return np.asarray(self.process_std, dtype=float) ** 2

    @property
    def r(self) -> np.ndarray:
        return np.asarray(self.meas_std, dtype=float) ** 2

    @property
    def p0(self) -> np.ndarray:
        return np.diag(np.asarray(self.init_std, dtype=float) ** 2)


#: Range of every std of a Tuning (its state's or measurement's unit, process_std per sqrt(s)): the
#: square roots of the variance range of :mod:`slipest.models.ranges` (the one rule, the C's too).
STD_MAX = float(np.sqrt(ranges.VARIANCE_MAX))
#: A measurement std must be at least this (R must be invertible); state stds may be 0.
MEAS_STD_MIN = float(np.sqrt(ranges.VARIANCE_MIN))


def check_std(name: str, v, measurement: bool) -> float:
    """One std in its range (:data:`STD_MAX`, :data:`MEAS_STD_MIN`); InputError naming it otherwise."""
    lo = MEAS_STD_MIN if measurement else 0.0
    x = as_number(name, v)
    if not (lo <= x <= STD_MAX):
        raise InputError(f"{name}: a std must be in [{lo:g}, {STD_MAX:g}], got {x!r}")
    return x


#: Default tuning per model, chosen once (see README "Tuning"); positions/heading are known at start
#: (paper 001 sec. 4.2: initial variance positive only for the slip states, small here to stay PD).
DEFAULT_TUNING = {
    "single_wheel": Tuning(
        process_std=(1e-3, 1e-3, 1e-3, 0.05, 0.05),
        meas_std=(0.002, 0.002, 0.01),
        init_std=(0.005, 0.005, 0.01, 0.3, 0.3),
    ),
    "skid_steer": Tuning(
        process_std=(1e-3, 1e-3, 1e-3, 0.1, 0.1, 0.05),
        meas_std=(0.02, 0.02, 0.01),
        init_std=(0.02, 0.02, 0.01, 0.3, 0.3, 0.2),
    ),
}
#: The skid-steer with a gyro and GNSS velocity: the skid-steer's, and the gyro bias (a MEMS gyro's
#: turn-on bias ~0.01 rad/s, its walk 2e-4 rad/s/sqrt(s)), the gyro (rad/s) and GNSS velocity (m/s) noise.
DEFAULT_TUNING["skid_steer_gyro_doppler"] = Tuning(
    process_std=DEFAULT_TUNING["skid_steer"].process_std + (2e-4,),
    meas_std=DEFAULT_TUNING["skid_steer"].meas_std + (0.01, 0.05, 0.05),
    init_std=DEFAULT_TUNING["skid_steer"].init_std + (0.01,),
)


def default_tuning(model: Model) -> Tuning:
    """The tuning of :data:`DEFAULT_TUNING` for the model's kind (its spec class's ``name``)."""
    try:
        return DEFAULT_TUNING[model.spec.name]
    except KeyError:
        raise InputError(f"no default tuning for model {model.name!r} (process_std, meas_std, init_std): "
                         f"pass tuning=Tuning(...)") from None


@dataclasses.dataclass
class StepResult:
    """One step's estimate: full model state, status bits, estimator-specific extras."""

    x: np.ndarray
    status: Status
    info: dict


@dataclasses.dataclass
class RunResult:
    """A whole recording: ``x[k]`` is the estimate after sample k; ``info`` arrays per key."""

    estimator: str
    t: np.ndarray
    x: np.ndarray
    status: np.ndarray
    info: dict
    seconds_per_step: float
    #: The run's health counters (:meth:`slipest.models.health.Health.summary`: steps, gated_steps,
    #: gated_channels per measurement, reopened, diverged_steps, rejected_steps, start_reopened); None for an
    #: estimator without a NIS (every shipped one has one: the SMO's is its gate's, slipest.models.smo).
    health: dict | None = None

    def slips(self, model: Model) -> np.ndarray:
        return self.x[:, model.slip_index]

    def count(self, flag: Status) -> int:
        return int(np.count_nonzero(self.status & int(flag)))


class BufferedFunction:
    """Calls a CasADi Function through one preallocated buffer: no DM conversions per call.

    About 3x faster than ``f(*args)`` for the small step Functions here. Inputs and outputs must be
    dense (column-major, as ``DM.full()`` would give); outputs are returned as fresh numpy arrays,
    flattened column-major (``reshape(shape, order="F")`` restores a matrix).
    """

    def __init__(self, f):
        for i in range(f.n_in()):
            if not f.sparsity_in(i).is_dense():
                raise ValueError(f"{f.name()}: input {f.name_in(i)} is not dense")
        for i in range(f.n_out()):
            if not f.sparsity_out(i).is_dense():
                raise ValueError(f"{f.name()}: output {f.name_out(i)} is not dense")
        self.function = f
        self._buf, self._trigger = f.buffer()
        self._ins = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self._ins):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._outs):
            self._buf.set_res(i, memoryview(a))

    def __call__(self, *args) -> list[np.ndarray]:
        for a, v in zip(self._ins, args, strict=True):
            a[:] = np.asarray(v, dtype=float).reshape(-1, order="F")
        self._trigger()
        return [o.copy() for o in self._outs]


def as_vector(value, n: int, what: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape == (n, 1) or a.shape == (1, n):
        a = a.reshape(n)
    if a.shape != (n,):
        raise InputError(f"{what}: expected shape ({n},), got {a.shape}")
    return a


def as_number(name: str, v) -> float:
    """``v`` as a float (bool and non-numbers: an InputError naming ``name``)."""
    if isinstance(v, bool):
        raise InputError(f"{name}: expected a number, got {v!r}")
    try:
        return float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {v!r}") from None


def options_with(cls, options, overrides: dict, what: str):
    """``options`` (an instance of the frozen options dataclass ``cls``, None: its defaults) with the
    keyword ``overrides`` replaced; an unknown keyword is an InputError naming the known ones."""
    base = cls() if options is None else options
    if not isinstance(base, cls):
        raise InputError(f"{what}: options must be a {cls.__name__}, got {type(base).__name__}")
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise InputError(f"{what}: unknown option(s) {', '.join(unknown)} (known: {', '.join(names)})")
    return dataclasses.replace(base, **overrides) if overrides else base


#: Relative tolerance of the symmetry check of a given covariance (the C runtime's SLIP_SYMMETRY_TOL in double).
SYMMETRY_TOL = 1e-12


def cholesky_factor(P, what: str) -> np.ndarray:
    """Lower Cholesky factor of symmetric P (its lower triangle read), the loop of the C runtime's
    ``slip_cholesky_ok`` (no tolerance: the same test as the MHE's init), so that Python and C start
    from the same factor; InputError naming the first pivot that is not > 0."""
    n = P.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        for i in range(j, n):
            s = P[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not s > 0:
                    raise InputError(f"{what}: not positive definite (Cholesky pivot {j} is {s:.6g})")
                L[j, j] = np.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return L


def checked_covariance(P, n: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    """A covariance given by the user as (P, L): finite, (n, n), its diagonal in [VARIANCE_MIN,
    VARIANCE_MAX] (:mod:`slipest.models.ranges`), symmetric to rounding (relative to its largest entry,
    at least 1), positive definite by its Cholesky factor L. P is its lower triangle mirrored (the
    triangle the factor reads). InputError otherwise."""
    P = np.array(P, dtype=float)
    if P.shape != (n, n) or not np.all(np.isfinite(P)):
        raise InputError(f"{what}: expected a finite ({n}, {n}) matrix, got shape {P.shape}")
    for k in range(n):
        bad = ranges.check_range(f"{what}[{k}, {k}]", P[k, k], ranges.VARIANCE_MIN, ranges.VARIANCE_MAX)
        if bad:
            raise InputError(bad)
    scale = max(1.0, float(np.max(np.abs(P))))
    if np.any(np.abs(P - P.T) > SYMMETRY_TOL * scale):
        raise InputError(f"{what}: must be symmetric")
    P = np.tril(P) + np.tril(P, -1).T
    return P, cholesky_factor(P, what)


def check_step_inputs(model: Model, u, z, dt, mask):
    """Validate one sample; returns (u, z with masked entries zeroed, dt, mask) as floats."""
    u = as_vector(u, model.nu, "u")
    z = as_vector(z, model.nz, "z")
    mask = np.ones(model.nz) if mask is None else as_vector(mask, model.nz, "mask")
    if not np.all((mask == 0) | (mask == 1)):
        raise InputError(f"mask: entries must be 0 or 1, got {[float(v) for v in mask]}")
    if not np.all(np.isfinite(u)):
        raise InputError(f"u: non-finite input {[float(v) for v in u]} ({', '.join(model.inputs)})")
    bad = (mask == 1) & ~np.isfinite(z)
    if np.any(bad):
        names = [m for m, b in zip(model.measurements, bad) if b]
        raise InputError(f"z: non-finite measurement {', '.join(names)}; mask it out if it is missing")
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise InputError(f"dt: expected a number, got {dt!r}") from None
    if not np.isfinite(dt) or dt <= 0:
        raise InputError(f"dt: must be finite and > 0, got {dt}")
    check_in_range("u", model.inputs, u, model.input_range)
    check_in_range("z", model.measurements, np.where(mask == 1, z, 0.0), model.measurement_range, mask == 1)
    bad = ranges.check_range("dt", dt, 0.0, ranges.DT_MAX)
    if bad:
        raise InputError(bad)
    return u, np.where(mask == 1, z, 0.0), dt, mask


def check_in_range(what: str, names, values, bounds, used=None):
    """InputError for the first value (where ``used``) outside its physical range (:mod:`slipest.models.ranges`)."""
    lo, hi = bounds
    for k, name in enumerate(names):
        if used is None or used[k]:
            bad = ranges.check_range(f"{what}: {name}", float(values[k]), lo[k], hi[k])
            if bad:
                raise InputError(bad)


def check_recording(model: Model, t, U, Z, mask=None):
    """Validate a recording's shapes and time; returns (t, U, Z, mask) as float arrays (mask all 1 if None)."""
    m = model
    t = np.asarray(t, dtype=float).reshape(-1)
    K = t.size
    U = np.asarray(U, dtype=float)
    Z = np.asarray(Z, dtype=float)
    if K < 1:
        raise InputError("run: empty recording")
    if U.shape != (K, m.nu) or Z.shape != (K, m.nz):
        raise InputError(f"run: expected U ({K}, {m.nu}) and Z ({K}, {m.nz}), got {U.shape} and {Z.shape}")
    M = np.ones((K, m.nz)) if mask is None else np.asarray(mask, dtype=float)
    if M.shape != (K, m.nz):
        raise InputError(f"run: expected mask ({K}, {m.nz}), got {M.shape}")
    dts = np.diff(t)
    if not np.all(np.isfinite(t)) or np.any(dts <= 0):
        k = int(np.argmax(~(dts > 0))) + 1 if dts.size else 0
        raise InputError(f"run: time must be finite and strictly increasing (sample {k})")
    return t, U, Z, M


class Estimator:
    """Base runner. Subclasses implement ``_reset(x0)`` and ``_step(u, z, dt, mask, r) -> (commit, result)``
    (``r``: the measurement variances of this step, or None for the tuning's; only runners whose
    :attr:`takes_R` is true get one).

    ``_step`` must not modify the estimator's state; it returns a ``commit`` callable that does, so a
    step whose result is rejected (non-finite output) leaves the state as it was.
    """

    name = "estimator"
    #: Whether a per-call measurement noise ``R`` is used (the filters and the MHE; the SMO has none),
    #: and what to say when it is not.
    takes_R = True
    no_R_reason = "its settings are given at construction"
    #: The run's :class:`slipest.models.health.Health` (gate, divergence test, counters); None for an
    #: estimator without a NIS.
    health = None

    def __init__(self, model: Model):
        if not isinstance(model, Model):
            raise TypeError(f"expected a slipest Model, got {type(model).__name__}")
        self.model = model
        self.initialised = False
        #: Time of the current state: set by :meth:`run` (its last sample), advanced by each accepted
        #: step and predict when known; None after a reset (the runner does not know the clock).
        self.t_last: float | None = None
        self._initial: dict = {}
        self._pending = None  # (state before, u, dt) of the last predict(), until update() or step()

    def _set_initial(self, x0=None, z0=None, **more):
        """The constructor's initial state: reset to it now (so step() works at once) and keep it as
        the state :meth:`run` starts from. ``more``: the runner's other reset keywords (P0)."""
        given = {k: v for k, v in dict(x0=x0, z0=z0, **more).items() if v is not None}
        if given and x0 is None and z0 is None:
            raise InputError(f"{self.name}: {', '.join(given)} given without x0 or z0 (the initial state)")
        if given:
            self.reset(**given)
        self._initial = given

    # -- public API -----------------------------------------------------------------------------
    def reset(self, x0=None, z0=None):
        """Start from state ``x0``, or from the first measurement ``z0`` (slips 0) if x0 is None."""
        if x0 is None:
            if z0 is None:
                raise InputError("reset: give x0 or a first measurement z0")
            x0 = self.model.initial_state(as_vector(z0, self.model.nz, "z0"))
        x0 = as_vector(x0, self.model.nx, "x0")
        if not np.all(np.isfinite(x0)):
            raise InputError(f"x0: non-finite initial state {[float(v) for v in x0]}")
        check_in_range("x0", self.model.states, x0, self.model.state_range)
        self._reset(x0)
        self.initialised = True
        self.t_last = None
        self._pending = None

    def _require_state(self, what: str):
        if not self.initialised:
            raise InputError(f"{self.name}: no state to {what} from: construct it with x0= (or z0=, a first "
                             f"measurement), or call reset(x0) / reset(z0=z) first")

    def measurement_variances(self, R) -> np.ndarray | None:
        """A per-call measurement noise ``R`` as the nz variances the step takes (None: the tuning's).

        ``R``: nz variances, or a diagonal (nz, nz) matrix (the channels are independent in every
        estimator here), each in [VARIANCE_MIN, VARIANCE_MAX] (:mod:`slipest.models.ranges`); a masked
        channel's entry is not read but still checked. InputError otherwise, and for a runner without a
        measurement noise model (:attr:`takes_R` false)."""
        if R is None:
            return None
        if not self.takes_R:
            raise InputError(f"{self.name}: a per-call R is not used here: {self.no_R_reason}")
        nz = self.model.nz
        a = np.asarray(R, dtype=float)
        if a.shape == (nz, nz):
            if np.any(a - np.diag(np.diag(a))):
                raise InputError("R: only a diagonal R is supported (independent channels); got off-diagonal entries")
            a = np.diag(a).copy()
        a = as_vector(a, nz, "R (variances)")
        for name, v in zip(self.model.measurements, a):
            bad = ranges.check_range(f"R: {name}", v, ranges.VARIANCE_MIN, ranges.VARIANCE_MAX)
            if bad:
                raise InputError(bad)
        return a

    def step(self, u, z, dt, mask=None, R=None) -> StepResult:
        """Predict over ``dt`` with input ``u``, then correct with measurement ``z`` (mask 0 = missing).

        ``R``: this step's measurement noise (:meth:`measurement_variances`), None for the tuning's."""
        self._require_state("step")
        u, z, dt, mask = check_step_inputs(self.model, u, z, dt, mask)
        result = self._commit_step(u, z, dt, mask, self.measurement_variances(R))
        self._pending = None
        return result

    def predict(self, u, dt) -> StepResult:
        """The prediction over ``dt`` with input ``u``: the step with every measurement masked (status
        ``NO_MEASUREMENT``), committed, so :meth:`state_estimate` (and the filters' ``P``) are the prior.

        A following :meth:`update` replaces it by the whole step ``step(u, z, dt)`` from the state before
        this call: ``predict(u, dt); update(z, mask)`` gives exactly ``step(u, z, dt, mask)``. Each
        estimator's step is one Function (prediction and correction together), so this is also what
        predict/update mean for the SMO (the prediction is its coasting with the model at the current
        slips) and the MHE (a window whose newest node has no measurement). Several predicts in a
        row each predict from the last; update corrects the last one."""
        self._require_state("predict")
        nz = self.model.nz
        u, _, dt, none = check_step_inputs(self.model, u, np.zeros(nz), dt, np.zeros(nz))
        before = self._snapshot()
        result = self._commit_step(u, np.zeros(nz), dt, none, None)
        self._pending = (before, u, dt)
        return result

    def update(self, z, mask=None, R=None) -> StepResult:
        """Correct the pending :meth:`predict` with measurement ``z`` (mask 0 = missing; ``R`` as in
        :meth:`step`): the state becomes that of ``step(u, z, dt, mask, R)`` with the predict's u and dt.

        Without a pending predict (none yet, or already updated): InputError naming the alternatives
        (every channel measured at one time goes into one update; a step predicts and corrects)."""
        self._require_state("update")
        if self._pending is None:
            raise InputError(f"{self.name}: update() corrects the prediction of predict(u, dt) and none is pending "
                             f"(call predict(u, dt) first; pass every channel of one time in one update(z, mask); "
                             f"or use step(u, z, dt))")
        before, u, dt = self._pending
        _, z, dt, mask = check_step_inputs(self.model, u, z, dt, mask)
        r = self.measurement_variances(R)
        prior = self._snapshot()
        self._restore(before)
        try:
            result = self._commit_step(u, z, dt, mask, r)
        except BaseException:
            self._restore(prior)
            raise
        self._pending = None
        return result

    def _commit_step(self, u, z, dt, mask, r) -> StepResult:
        """One checked step: the subclass's ``_step``, its estimate checked, then committed."""
        try:
            commit, result = self._step(u, z, dt, mask) if r is None else self._step(u, z, dt, mask, r=r)
            if not np.all(np.isfinite(result.x)):
                raise FloatingPointError(f"{self.name}: step produced a non-finite estimate; state kept")
        except FloatingPointError:
            if self.health is not None:
                self.health.reject()
            raise
        commit()
        if self.t_last is not None:
            self.t_last += dt
        return result

    def _snapshot(self) -> dict:
        """The runner's attributes (arrays, dicts and lists copied): what :meth:`update` goes back to.
        Every attribute, not a list of the state's, so that one added to a runner is not forgotten."""
        def copy(k, v):
            if k == "health" and v is not None:  # the gate's run of rejections and the counters
                return copy_module.deepcopy(v)
            keep = k in self._snapshot_by_reference or not isinstance(v, (np.ndarray, dict, list))
            return v if keep else v.copy()
        return {k: copy(k, v) for k, v in vars(self).items() if k != "_pending"}

    #: Attributes :meth:`_snapshot` keeps as they are, not copied (the C runners' buffers the C reads).
    _snapshot_by_reference: tuple[str, ...] = ()

    def _restore(self, snapshot: dict):
        vars(self).update(snapshot)

    def _start_run(self, x0, z0):
        """The reset of a run: ``x0`` if given (with the constructor's P0), else the constructor's
        initial state, else the recording's first measurement ``z0``."""
        start = dict(self._initial)
        if x0 is not None:
            start.pop("z0", None)
            start["x0"] = x0
        elif not start:
            start["z0"] = z0
        self.reset(**start)

    def run(self, t, U, Z, mask=None, x0=None, progress: Callable[[int, int], None] | None = None,
            continue_: bool = False) -> RunResult:
        """Run a whole recording (time convention in :mod:`slipest.models.model`).

        By default the run starts afresh: sample 0 initialises the estimator (from ``x0``, else the
        constructor's initial state, else ``Z[0]``); each later sample is one
        ``step(U[k], Z[k], t[k] - t[k-1], mask[k])``. ``continue_=True`` goes on from the current state
        instead (a recording cut in pieces): sample 0 is then a step too, over ``t[0] - t_last`` (the
        time of the state, known after an earlier run). Returns the estimate after every sample; the
        ``info`` arrays have a row per step (K - 1 rows, K when continuing).
        """
        m = self.model
        t, U, Z, M = check_recording(m, t, U, Z, mask)
        K = t.size
        dts = np.diff(t)
        xs = np.empty((K, m.nx))
        status = np.zeros(K, dtype=np.int64)
        infos: dict[str, list] = {}
        if continue_:
            if x0 is not None:
                raise InputError("run: x0 starts afresh; continue_=True goes on from the current state: give one")
            self._require_state("continue")
            if self.t_last is None:
                raise InputError(f"{self.name}: run(continue_=True) needs the time of the current state, which "
                                 f"only a run() gives (after reset() or step() alone it is unknown)")
            if not t[0] > self.t_last:
                raise InputError(f"run(continue_=True): t[0] = {t[0]:g} must be after the state's time "
                                 f"{self.t_last:g}")
            dts = np.concatenate([[t[0] - self.t_last], dts])
            first = 0
        else:
            self._start_run(x0, np.where(M[0] == 1, Z[0], np.nan))
            xs[0] = self.state_estimate()
            dts = np.concatenate([[np.nan], dts])
            first = 1
        self.t_last = None  # the steps below do not advance an old clock; set to t[-1] at the end
        t_start = time.perf_counter()
        for k in range(first, K):
            try:
                res = self.step(U[k], Z[k], dts[k], M[k])
            except InputError as e:
                raise InputError(f"sample {k} (t = {t[k]:g}): {e}") from None
            xs[k] = res.x
            status[k] = int(res.status)
            for key, val in res.info.items():
                infos.setdefault(key, []).append(val)
            if progress is not None:
                progress(k, K - 1)
        elapsed = time.perf_counter() - t_start
        self.t_last = float(t[-1])
        info = {key: np.asarray(v) for key, v in infos.items()}
        return RunResult(self.name, t, xs, status, info, elapsed / max(K - first, 1),
                         None if self.health is None else self.health.summary())

    def state_estimate(self) -> np.ndarray:
        """Current estimate of the model state."""
        raise NotImplementedError

    def channels(self) -> tuple[str, ...]:
        """The measurements this estimator reads (when unmasked): every one of the model's; the SMO,
        whose observer equations were derived for some of them, overrides this."""
        return self.model.measurements

    # -- subclass hooks -------------------------------------------------------------------------
    def _reset(self, x0: np.ndarray):
        raise NotImplementedError

    def _step(self, u, z, dt, mask):
        raise NotImplementedError
