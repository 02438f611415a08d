"""Sliding mode observer (SMO) of paper 000 for the single wheel, and its skid-steer analogue.

Each observer is one pure CasADi SX Function for one step, plus one for the initial observer state;
the :class:`SMO` runner (and the C runtime) only holds the observer state vector and calls them.
Everything tunable is *data* (gains, low-pass coefficients: inputs of the step Function); structural
choices (discretisation, filter order, slip angle channel, feed-forward, ``on_stop``, ``min_charge``)
are fixed when the Function is built::

    smo_init(x0[nx], z0[nz], m0[nz], p[np]) -> xo[no]
    smo_step(xo[no], u[nu], z[nz], mask[nz], dt, gains[ng], lpf[nc], p[np])
        -> (xo_next[no], x[nx], violation[nk], observable[nx], bound[nk], bound_model[nk], s[3], eq[ne],
            model_observable[nx])

Paper 000 (papers/NOTES.md): observer eqs (6)-(7), error dynamics (8)-(9), Lyapunov condition
L > |d|^+, equivalent controls (10)-(11) and the slips from them, eq (12); the lateral extension
(slip angle from the lateral position error, no sin(phi) singularity) and the skid-steer analogue
(conditions Lv > |V|^+, La > |V tan alpha|^+, Lw > |phi_dot|^+). Discretised implicitly (backward
Euler with the set-valued sign, Acary and Brogliato 2010: no chattering); equivalent controls through
a matched Butterworth low-pass (python-control, zero-order hold or Tustin); Lyapunov conditions
checked at run time against measured-rate proxies.

Health (:mod:`slipest.models.health`: the same gate, re-opening and divergence rules as the EKF, UKF and
MHE, the same :class:`~slipest.models.health.HealthOptions`). The observer has no covariance, so its
innovation gets a variance from its own structure (:func:`smo_gate_function`, generated as
``smo_gate``)::

    smo_gate(x[nx], u[nu], z[nz], mask[nz], dt, var[3], age[3], gains[ng], r[nz], p[np]) -> (group_nis, channel_nis[3])

The observer reads z_c (c < 3: X, Y, phi / X, Y, theta) as the state x_c itself. Its innovation is
e_c = z_c - x_pred,c with its own prediction before the correction: the estimate moved by the part of
the motion the observer knows (skid-steer: none, or the model's with ``feedforward``; single wheel:
x_dot (cos phi, sin phi) dt, eq (6)'s known part). What it does not know is the rate its gains are
designed to dominate (the Lyapunov conditions: |V| and |V tan alpha| < Lv, La, so |X_dot|, |Y_dot| <
Lv + La, the bound of its per-axis injection; |phi_dot| < Lw; single wheel |x_dot tan delta| < L1,
omega < L3): over the time a since the channel's last accepted measurement it moves the channel by at
most G_c a. Taken as uniform in (-G_c a, G_c a), variance (G_c a)^2 / 3, so
S_c = r_c + var_c + (G_c a)^2 / 3 with var_c the estimate's variance at that measurement: r_c (the
implicit observer lands on an accepted measurement when |s| <= L dt: its error is then the
measurement's), P0_cc at a reset. S is diagonal, so a group's NIS is the sum of its channels'
e_c^2 / S_c, tested against the chi-square quantile of its present channels; a group that fails is
masked out of that step's correction (``Status.GATED``); the divergence test sums the accepted
channels' e_c^2 / S_c. A run inside the observer's Lyapunov conditions has |e_c| <= G_c a + noise, so
e_c^2 / S_c stays near 3 at most and the gate does not fire on it (0 gated steps on the simulator's
sim_start_stop, sim_turns and sim_spiral, both profiles); a fix that moved further than the gains
allow (a GNSS jump) is held out, until the time since the last accepted fix makes the move possible
or ``reopen_after`` rejections re-open the group. Of the Tuning the gate reads r and the diagonal of
P0 of the observer's channels; its process noise (q) and slip entries are not read (the gains bound
the rates; the observer's slips come from its gains and filter).

The derivation, the choices and their measurements: docs/estimators/smo.md (the docs site's
"Estimators / SMO").
"""

from __future__ import annotations

import collections
import dataclasses
import math

import casadi as ca
import control
import numpy as np

from .estimator import (BufferedFunction, Estimator, InputError, Status, StepResult, Tuning, as_number, default_tuning,
                        options_with)
from .health import Health, HealthOptions
from .model import Model, wrap_angle

#: Default gains per model. Single wheel: paper 000's values (L2 = 0.06 1/s both rigs, L3 = 1.6 rad/s
#: linear rig, covers omega < 1.6 rad/s, i.e. x_dot <~ 0.16 (1 - i) m/s on r = 0.099 m); L1 = 0.2 m/s
#: instead of the 2-D rig's 0.01 because the lateral extension must cover |x_dot tan delta| without the
#: sin(phi) factor, and the 2-D rig reaches delta ~ 1 rad (x_dot <= 0.13 m/s at delta = 1 rad); the
#: paper's 0.01 violates even its own X-form condition there (flagged at ~80-95 % of the p000_2d
#: steps). Skid-steer (r = 0.15 m, b = 0.5 m, |w| <= 10 rad/s): V <= 1.5 m/s for i >= 0, Lv = 2.0 m/s
#: leaves 33 % (braking slip down to -0.33); La = 0.6 m/s covers |V tan alpha| for |alpha| <= 0.38 rad
#: at full speed; Lw = 3.5 rad/s covers the yaw rate of a turn with |w_r - w_l| <= 11 rad/s at zero slip
#: (a spin in place at full speed, 6 rad/s, is flagged); L2 = 1 1/s only acts off the sliding surface
#: (time constant 1 s for large errors). The p001 scenarios stay inside these (V <= 1.5 m/s,
#: |V tan alpha| <= 0.29 m/s, |phi_dot| <= 1.26 rad/s): no violation flagged there.
DEFAULT_GAINS: dict[str, dict[str, float]] = {
    "single_wheel": {"L1": 0.2, "L2": 0.06, "L3": 1.6},
    "skid_steer": {"Lv": 2.0, "La": 0.6, "Lw": 3.5, "L2": 1.0},
}
GAIN_NAMES = {name: tuple(g) for name, g in DEFAULT_GAINS.items()}
#: Names of the Lyapunov conditions, in the order of the ``violation``/``bound`` outputs.
CONDITIONS = {"single_wheel": ("L1", "L3"), "skid_steer": ("Lv", "La", "Lw")}
#: Discretisations of the equivalent-control low-pass filter (``filter_method``); the position of each
#: is its value in the C runtime (slip_lpf_method_t).
FILTER_METHODS = ("zoh", "tustin")
#: Profiles (``profile``): "full", the observer with its per-step Lyapunov-condition proxies, and
#: "lean", first-order filters and the conditions checked by ``smo_check`` once per ``check_period``.
PROFILES = ("full", "lean")
#: The low-pass filter order of each profile (``order`` None).
PROFILE_ORDER = {"full": 2, "lean": 1}


@dataclasses.dataclass(frozen=True)
class SMOOptions:
    """Options of the SMO runner (the gains are per model: :data:`DEFAULT_GAINS`): the one place their
    defaults are written. ``slipest codegen`` builds the generated step with them and writes them, with
    the model's gains, into the generated descriptor (``smo_defaults``) for the C runtime.

    The structural ones (:meth:`structure`: order, discretisation, slip_angle_channel, sin_min,
    feedforward, on_stop, min_charge) are fixed when the step Function is built; cutoff_hz and
    filter_method only change the filter coefficients, an input of the step.
    """

    #: Low-pass cut-off (Hz) of the equivalent control (why this value: module doc, "Equivalent control").
    cutoff_hz: float = 0.5
    #: Butterworth order of the low-pass filter, 1 to 4 (None: the profile's, :data:`PROFILE_ORDER`; the
    #: lean profile is first order only).
    order: int | None = None
    #: Discretisation of the low-pass filter, one of :data:`FILTER_METHODS`.
    filter_method: str = "zoh"
    #: Observer discretisation: "implicit" (backward Euler with the set-valued sign) or "explicit".
    discretisation: str = "implicit"
    #: Single wheel: slip angle from the lateral position error ("lateral") or paper 000's X form ("x").
    slip_angle_channel: str = "lateral"
    #: Single wheel, X form: |sin phi| below which the slip angle is held.
    sin_min: float = 0.2
    #: Skid-steer: add the model's prediction at the current slip estimates to the observer.
    feedforward: bool = False
    #: Filters through a standstill: "freeze" (kept) or "flush" (zeroed).
    on_stop: str = "freeze"
    #: Hold the slip until the regressor's filter output reaches this fraction of the regressor, [0, 1).
    min_charge: float = 0.0
    #: Filter designs kept per dt by the Python runner.
    cache_size: int = 1024
    #: "full" or "lean" (:data:`PROFILES`): the lean observer has first-order filters and no per-step
    #: Lyapunov proxies; its conditions are checked by the ``smo_check`` Function at the first step whose
    #: window (the time since init/reset or the last check) reaches ``check_period``, from the mean
    #: measured rates over that window.
    profile: str = "full"
    #: Lean profile: the window (s) of a Lyapunov check. 1 s: the mean rates' noise is then that of the
    #: full profile's 0.5 Hz proxy filters (a second-order Butterworth averages over ~ 1 / cutoff).
    check_period: float = 1.0

    def __post_init__(self):
        if self.profile not in PROFILES:
            raise InputError(f"profile: one of {', '.join(PROFILES)}, got {self.profile!r}")
        if self.order is None:
            object.__setattr__(self, "order", PROFILE_ORDER[self.profile])
        for name in ("order", "cache_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or int(v) != v:
                raise InputError(f"{name}: expected an integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("cutoff_hz", "sin_min", "min_charge", "check_period"):
            object.__setattr__(self, name, as_number(name, getattr(self, name)))
        butterworth(self.cutoff_hz, self.order)  # validates cut-off and order
        if self.filter_method not in FILTER_METHODS:
            raise InputError(f"filter_method: one of {', '.join(FILTER_METHODS)}, got {self.filter_method!r}")
        if self.discretisation not in ("implicit", "explicit"):
            raise InputError(f"discretisation: 'implicit' or 'explicit', got {self.discretisation!r}")
        if self.slip_angle_channel not in ("lateral", "x"):
            raise InputError(f"slip_angle_channel: 'lateral' or 'x', got {self.slip_angle_channel!r}")
        if not 0 < self.sin_min < 1:
            raise InputError(f"sin_min: must be in (0, 1), got {self.sin_min}")
        if not isinstance(self.feedforward, (bool, np.bool_)):
            raise InputError(f"feedforward: expected True or False, got {self.feedforward!r}")
        if self.on_stop not in ("flush", "freeze"):
            raise InputError(f"on_stop: 'flush' or 'freeze', got {self.on_stop!r}")
        if not 0 <= self.min_charge < 1:
            raise InputError(f"min_charge: must be in [0, 1), got {self.min_charge}")
        if self.cache_size < 1:
            raise InputError(f"cache_size: must be >= 1, got {self.cache_size}")
        if self.profile == "lean" and self.order != 1:
            raise InputError(f"order: the lean profile has first-order filters (order 1), got {self.order}")
        if not 0 < self.check_period <= 3600:
            raise InputError(f"check_period: must be in (0, 3600] s, got {self.check_period}")

    def structure(self) -> dict:
        """The options the step Function is built with (the keywords of the model's builder)."""
        return {k: getattr(self, k) for k in ("order", "discretisation", "slip_angle_channel", "sin_min",
                                              "feedforward", "on_stop", "min_charge", "profile", "check_period")}


# ------------------------------------------------------------------------------------------------
# Low-pass filter design (python-control)
# ------------------------------------------------------------------------------------------------
def butterworth_poly(order: int) -> np.ndarray:
    """Coefficients [1, c_{n-1}, ..., c_0] of the normalised (wc = 1) Butterworth polynomial."""
    k = np.arange(1, order + 1)
    poles = np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    return np.real(np.poly(poles))


def butterworth(cutoff_hz: float, order: int = PROFILE_ORDER["full"]) -> control.StateSpace:
    """Continuous unity-DC-gain Butterworth low-pass as a python-control state space.

    Normalised companion coordinates: x1 = y, x_{j+1} = y^(j) / wc^j (wc = 2 pi cutoff_hz), so
    A = wc * companion, B = wc e_n, C = e_1, D = 0; the state means the same for every sample time.
    """
    if not (np.isfinite(cutoff_hz) and cutoff_hz > 0):
        raise InputError(f"cutoff_hz: must be finite and > 0, got {cutoff_hz}")
    if int(order) != order or not 1 <= order <= 4:
        raise InputError(f"order: 1 to 4, got {order}")
    order = int(order)
    wc = 2 * np.pi * cutoff_hz
    c = butterworth_poly(order)[::-1]  # c_0 ... c_{n-1}, 1
    A = np.zeros((order, order))
    A[:-1, 1:] = np.eye(order - 1)
    A[-1, :] = -c[:-1]
    B = np.zeros((order, 1))
    B[-1, 0] = 1.0
    C = np.zeros((1, order))
    C[0, 0] = 1.0
    return control.ss(wc * A, wc * B, C, np.zeros((1, 1)))


@dataclasses.dataclass(frozen=True)
class LowPass:
    """A discretised low-pass filter: x <- Ad x + Bd u, y = x[0]."""

    cutoff_hz: float
    order: int
    method: str
    dt: float
    Ad: np.ndarray
    Bd: np.ndarray

    @property
    def coefficients(self) -> np.ndarray:
        """The ``lpf`` input of the step Function: [Ad row-major, Bd]."""
        return np.concatenate([self.Ad.reshape(-1), self.Bd.reshape(-1)])

    @property
    def dc_gain(self) -> float:
        n = self.order
        return float(np.linalg.solve(np.eye(n) - self.Ad, self.Bd.reshape(n))[0])


def design_lowpass(cutoff_hz: float, dt: float, order: int = PROFILE_ORDER["full"],
                   method: str = SMOOptions.filter_method) -> LowPass:
    """Butterworth low-pass (python-control) discretised over ``dt`` by ``control.sample_system``.

    ``method``: "zoh" (exact for an input held over the interval) or "tustin" (bilinear). Both give
    the update x <- Ad x + Bd u on the continuous state, read as y = x[0] after the update.
    """
    if method not in FILTER_METHODS:
        raise InputError(f"filter method: one of {', '.join(FILTER_METHODS)}, got {method!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt: must be finite and > 0, got {dt}")
    sysc = butterworth(cutoff_hz, order)
    sysd = control.sample_system(sysc, dt, method="zoh" if method == "zoh" else "bilinear")
    return LowPass(float(cutoff_hz), int(order), method, float(dt), np.array(sysd.A, dtype=float),
                   np.array(sysd.B, dtype=float).reshape(-1))


# ------------------------------------------------------------------------------------------------
# Building blocks (CasADi SX)
# ------------------------------------------------------------------------------------------------
class _Layout:
    """Named slices of the observer state vector."""

    def __init__(self):
        self.slices: dict[str, slice] = {}
        self.n = 0

    def add(self, name: str, size: int):
        self.slices[name] = slice(self.n, self.n + size)
        self.n += size


#: The measurements the observers were derived for (paper 000; its skid-steer analogue): the first
#: three of the model's measurement vector (X, Y, phi / X, Y, theta). A model's other channels (the
#: skid-steer's gyro and GNSS velocity) are inputs of the step Function, so that it has the shared
#: signature, but the observer does not read them: reports list them as unused by the SMO.
SMO_CHANNELS = 3


def _step_symbols(fields, n_gains: int, order: int, n_p: int, nz: int):
    """Observer layout and the inputs of an SMO step Function (both models: 2 inputs, ``nz`` measurements
    of which the observer reads the first :data:`SMO_CHANNELS`).

    Returns (layout, (xo, u, z, mask, dt, gains, lpf, p), Ad, Bd, slices of xo by field name, (z_in, mask_in));
    ``z``/``mask`` are the first SMO_CHANNELS entries of the Function's inputs ``z_in``/``mask_in``; ``lpf``
    is the low-pass filter data ``[Ad row-major, Bd]``, ``p`` the model's parameter vector.
    """
    lay = _Layout()
    for name, size in fields:
        lay.add(name, size)
    xo = ca.SX.sym("xo", lay.n)
    lpf = ca.SX.sym("lpf", order * order + order)
    z_in, m_in = ca.SX.sym("z", nz), ca.SX.sym("mask", nz)
    inputs = (xo, ca.SX.sym("u", 2), z_in[:SMO_CHANNELS], m_in[:SMO_CHANNELS], ca.SX.sym("dt"),
              ca.SX.sym("gains", n_gains), lpf, ca.SX.sym("p", n_p))
    Ad = ca.reshape(lpf[: order * order], order, order).T
    Bd = lpf[order * order:]
    return lay, inputs, Ad, Bd, {k: xo[s] for k, s in lay.slices.items()}, (z_in, m_in)


def _inject(s, L, L2, dt, implicit: bool):
    """Correction of one sliding channel: error after the step e and injection v = (s - e) / dt."""
    if implicit:
        over = ca.fabs(s) - L * dt
        e = (over > 0) * (ca.copysign(over, s) / (1 + L2 * dt))  # = sign(s) over there: s != 0
    else:
        e = s - dt * (L * ca.sign(s) + L2 * s)
    return e, (s - e) / dt


def _pick(c, a, b):
    """``a`` where c is 1, ``b`` where c is 0, for c exactly 0.0 or 1.0 (a comparison, a product of them, a
    mask) and finite a, b: c a + (1 - c) b is then a or b exactly (x + 0 = x; only the sign of a zero can
    differ). Not if_else: CasADi writes that as two selects and an add, and a Cortex-M4F (no VSEL) spends
    a compare, a flag transfer and an IT block on each select; here it is two multiply-adds. Every
    operand in this module is finite for finite inputs (divisions are guarded); a non-finite one would
    make the result NaN and the runners reject the step, state kept."""
    return c * a + (1 - c) * b


def _lpf(xf, u, Ad, Bd, active, flush=0):
    """One filter step x <- Ad x + Bd u if active, else zeroed if flush, else frozen; (state, y = x[0]).

    u must be finite also when inactive (:func:`_pick`); every caller's is."""
    kept = xf if isinstance(flush, (int, float)) and flush == 0 else _pick(flush, ca.DM.zeros(xf.numel()), xf)
    xn = _pick(active, ca.mtimes(Ad, xf) + Bd * u, kept)
    return xn, xn[0]


def _clip(v, lo, hi):
    """min(max(v, lo), hi) by comparisons: equal to fmin(fmax(v, lo), hi) for the finite v it gets (guarded
    divisions), and no library call in C (newlib's fmaxf with its NaN checks: ~47 instructions on an M4F).
    Selected by multiply-adds as :func:`_pick` (lo < hi, both finite: the slip bounds)."""
    assert np.isfinite(lo) and np.isfinite(hi) and lo < hi
    below, above = v < lo, v > hi
    return below * lo + above * hi + (1 - below - above) * v  # as _pick: exactly lo, hi or v


def _step_function(inputs, outputs, in_names, out_names) -> ca.Function:
    """The smo_step Function, common subexpressions merged (ca.cse: e.g. cos(psi) of t and n once)."""
    return ca.Function("smo_step", list(inputs), ca.cse(list(outputs)), list(in_names), list(out_names))


def _violated(bound, L, active):
    """1.0 where the condition failed on an active channel, else 0.0 (a product of 0/1 values: no select)."""
    return active * (bound >= L) * (bound > 0)


def _charged(y, ref, min_charge: float):
    """|y| >= min_charge |ref| (the ``min_charge`` hold); with min_charge 0 always true: no comparison."""
    return 1 if min_charge == 0 else ca.fabs(y) >= min_charge * ca.fabs(ref)


# ------------------------------------------------------------------------------------------------
# Single wheel (paper 000)
# ------------------------------------------------------------------------------------------------
def _single_wheel_functions(model: Model, order: int, implicit: bool, channel: str, sin_min: float,
                            flush: float, min_charge: float, lean: bool = False):
    spec = model.spec
    n = order
    lay, (xo, u, z, mask, dt, gains, lpf, params), Ad, Bd, g, (z_in, m_in) = _step_symbols(
        (("p", 2), ("theta", 1), ("i", 1), ("delta", 1), ("tan", 1),
         ("f_i_v", n), ("f_i_r", n), ("f_d_v", n), ("f_d_r", n),
         *((("t_win", 1), ("k_win", 2)) if lean else (("f_q_d", n), ("f_q_i", n))), ("z_prev", 3), ("m_prev", 3)),
        n_gains=3,
        order=n, n_p=model.n_p, nz=model.nz)
    sym = spec.symbolic(params)  # the parameters as inputs of the Functions
    r, vmin = sym.r, sym.min_speed
    (i_lo, i_hi), (d_lo, d_hi) = spec.slip_bounds["i"], spec.slip_bounds["delta"]
    L1, L2, L3 = gains[0], gains[1], gains[2]
    x_dot, phi = u[0], u[1]
    mX, mY, mT = mask[0], mask[1], mask[2]
    zp = z[:2] * mask[:2]
    zt = z[2] * mT
    p, th, i_h, d_h = g["p"], g["theta"], g["i"], g["delta"]
    zp_prev, m_prev = g["z_prev"], g["m_prev"]

    t = ca.vertcat(ca.cos(phi), ca.sin(phi))
    nv = ca.vertcat(-ca.sin(phi), ca.cos(phi))
    obs = model.observable(ca.vertcat(p, th, i_h, d_h), u, params)
    moving_i, moving_d = obs[3], obs[4]
    known = x_dot * t  # known part of p_dot (eq (6))
    tan_d_h = g["tan"]  # tan(d_h), carried in the state (set by smo_init, updated below): no tan per step
    vel_model = x_dot * (t + tan_d_h * nv)  # eqs (3)-(4) at the current slip angle
    omega_model = x_dot / (r * ca.fmax(1 - i_h, 1 - i_hi))  # eq (5); i_h <= i_hi < 1

    # -- theta channel, eq (7): no model term; masked: coast with eq (5)
    th_pred = th + dt * ((1 - mT) * omega_model)
    s_th = mT * (zt - th_pred)
    e_th, v_th = _inject(s_th, L3, L2, dt, implicit)
    th_new = th_pred + s_th - e_th

    # -- position: both X and Y in the lateral mode -> (t, n) frame; else per axis (eq (6))
    both = mX * mY
    sv = zp - (p + dt * known)
    s_lon, s_lat = ca.dot(t, sv), ca.dot(nv, sv)
    e_lon, v_lon = _inject(s_lon, L1, L2, dt, implicit)
    e_lat, v_lat = _inject(s_lat, L1, L2, dt, implicit)
    p_frame = zp - (t * e_lon + nv * e_lat)
    m_ax = mask[:2]
    p_pred_ax = p + dt * (known + (1 - m_ax) * (vel_model - known))
    s_ax = m_ax * (zp - p_pred_ax)
    e_x, v_x = _inject(s_ax[0], L1, L2, dt, implicit)
    e_y, _ = _inject(s_ax[1], L1, L2, dt, implicit)
    p_axis = p_pred_ax + s_ax - ca.vertcat(e_x, e_y)
    if channel == "lateral":
        use_frame = both
        p_new = _pick(use_frame, p_frame, p_axis)
        s_out = _pick(use_frame, ca.vertcat(s_lon, s_lat), s_ax)
    else:
        use_frame = 0
        p_new = p_axis
        s_out = s_ax

    # -- slip angle channel: injection and its matched regressor
    rate_x = (zp[0] - zp_prev[0]) / dt - x_dot * ca.cos(phi)  # X_dot - known part
    rate_y = (zp[1] - zp_prev[1]) / dt - x_dot * ca.sin(phi)
    if channel == "lateral":
        act_d = both * moving_d
        v_d, reg_d = v_lat, x_dot  # (L1 sign(s_lat))_eq = x_dot tan(delta)
        # the proxy follows the position channel in use: lateral, or X / Y alone
        rate_ok = _pick(both, m_prev[0] * m_prev[1], mX * m_prev[0] + mY * m_prev[1])
        rate_d = _pick(both, ca.dot(nv, zp - zp_prev[:2]) / dt, _pick(mX, rate_x, rate_y))
    else:
        act_d = mX * moving_d
        v_d, reg_d = v_x, -x_dot * ca.sin(phi)  # (L1 sign(s1))_eq = -x_dot sin(phi) tan(delta)
        rate_ok = mX * m_prev[0]
        rate_d = rate_x
    fl_d = (1 - moving_d) * flush
    f_d_v, y_d_v = _lpf(g["f_d_v"], v_d, Ad, Bd, act_d, fl_d)
    f_d_r, y_d_r = _lpf(g["f_d_r"], reg_d, Ad, Bd, act_d, fl_d)
    if channel == "lateral":
        ok_d = act_d * (ca.fabs(y_d_r) > vmin) * _charged(y_d_r, reg_d, min_charge)
    else:
        ok_d = act_d * (ca.fabs(ca.sin(phi)) >= sin_min) * (ca.fabs(y_d_r) >= sin_min * ca.fabs(x_dot)) \
            * (ca.fabs(y_d_r) > 0)
    ratio_d = y_d_v / _pick(ok_d, y_d_r, 1)
    d_new = _pick(ok_d, _clip(ca.atan(ratio_d), d_lo, d_hi), d_h)
    # tan(d_new) with tan(atan(y)) = y (tan is increasing on the bounds, inside (-pi/2, pi/2))
    tan_d_new = _pick(ok_d, _clip(ratio_d, np.tan(d_lo), np.tan(d_hi)), tan_d_h)

    # -- longitudinal slip, eq (12) matched: i = 1 - (x_dot)_lpf / (r (v_theta)_lpf)
    act_i = mT * moving_i
    fl_i = (1 - moving_i) * flush
    f_i_v, y_i_v = _lpf(g["f_i_v"], v_th, Ad, Bd, act_i, fl_i)
    f_i_r, y_i_r = _lpf(g["f_i_r"], x_dot, Ad, Bd, act_i, fl_i)
    ok_i = act_i * (ca.fabs(r * y_i_v) > vmin) * (ca.fabs(y_i_r) > vmin) \
        * _charged(y_i_r, x_dot, min_charge)
    i_new = _pick(ok_i, _clip(1 - y_i_r / _pick(ok_i, r * y_i_v, 1), i_lo, i_hi), i_h)

    eq_names = ("omega_eq", "x_dot_lpf", "lat_eq" if channel == "lateral" else "x_eq",
                "x_dot_lpf_lat" if channel == "lateral" else "neg_x_dot_sin_phi_lpf")
    if lean:  # no proxies in the step: the window's time, the window's first measurement kept for smo_check
        x_est = ca.vertcat(p_new, th_new, i_new, d_new)
        return _lean_functions(model, lay, g, (xo, u, z_in, m_in, dt, gains, lpf, params),
                               ca.vertcat(x_est, tan_d_new, f_i_v, f_i_r, f_d_v, f_d_r, g["t_win"] + dt,
                                          g["k_win"] + dt * known, zp_prev, m_prev),
                               x_est, ca.vertcat(1, 1, 1, ok_i, ok_d), obs, ca.vertcat(s_out, s_th),
                               ca.vertcat(y_i_v, y_i_r, y_d_v, y_d_r), ("p", "theta", "i", "delta"), "delta",
                               eq_names, _single_wheel_check(model, lay, channel))

    # -- Lyapunov conditions with the current estimates and the filtered measured rates
    f_q_d, y_q_d = _lpf(g["f_q_d"], rate_d, Ad, Bd, rate_ok)
    th_ok = mT * m_prev[2]
    f_q_i, y_q_i = _lpf(g["f_q_i"], (zt - g["z_prev"][2]) / dt, Ad, Bd, th_ok)
    if channel == "lateral":
        model_d_new = _pick(use_frame, ca.fabs(x_dot * tan_d_new),
                            _pick(mX, ca.fabs(x_dot * ca.sin(phi) * tan_d_new),
                                  ca.fabs(x_dot * ca.cos(phi) * tan_d_new)))
        pos_active = ca.fmax(mX, mY)
    else:
        model_d_new = ca.fabs(x_dot * ca.sin(phi) * tan_d_new)
        pos_active = mX
    b1, b3 = ca.fabs(y_q_d), ca.fabs(y_q_i)
    violation = ca.vertcat(_violated(b1, L1, pos_active), _violated(b3, L3, mT))
    bound = ca.vertcat(b1, b3)
    bound_model = ca.vertcat(model_d_new, ca.fabs(x_dot) / (r * ca.fmax(1 - i_new, 1 - i_hi)))

    x_est = ca.vertcat(p_new, th_new, i_new, d_new)
    observable = ca.vertcat(1, 1, 1, ok_i, ok_d)
    z_prev_new = _pick(mask, z, g["z_prev"])  # z: masked entries 0 (the runners; zp above needs it too)
    xo_next = ca.vertcat(p_new, th_new, i_new, d_new, tan_d_new, f_i_v, f_i_r, f_d_v, f_d_r, f_q_d, f_q_i,
                         z_prev_new, mask)
    s_all = ca.vertcat(s_out, s_th)
    eq = ca.vertcat(y_i_v, y_i_r, y_d_v, y_d_r)
    step = _step_function(
        [xo, u, z_in, m_in, dt, gains, lpf, params],
        [xo_next, x_est, violation, observable, bound, bound_model, s_all, eq, obs],
        ["xo", "u", "z", "mask", "dt", "gains", "lpf", "p"],
        ["xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq", "model_observable"],
    )
    init = _init_function(model, lay, ("p", "theta", "i", "delta"), "delta")
    return init, step, lay, eq_names, None


# ------------------------------------------------------------------------------------------------
# Lean profile: the step without proxies, and smo_check on a decimated schedule
# ------------------------------------------------------------------------------------------------
CHECK_INPUTS = ("xo", "u", "z", "mask", "gains", "p")
CHECK_OUTPUTS = ("xo_next", "violation", "bound")


def _lean_functions(model, lay, g, inputs, xo_next, x_est, observable, model_observable, s_all, eq, est_names, tan_of,
                    eq_names, check):
    """(init, step, layout, eq names, check) of a lean observer: the step's outputs as the full one's (the
    runtimes call both alike), its ``violation``, ``bound`` and ``bound_model`` 0 (``smo_check`` gives the
    first two on its schedule; the model expression at the estimates is not computed)."""
    nk = len(CONDITIONS[model.spec.kind])
    zeros = ca.SX.zeros(nk)
    step = _step_function(list(inputs), [xo_next, x_est, zeros, observable, zeros, zeros, s_all, eq, model_observable],
                          ["xo", "u", "z", "mask", "dt", "gains", "lpf", "p"],
                          ["xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq",
                           "model_observable"])
    return _init_function(model, lay, est_names, tan_of), step, lay, eq_names, check


def _check_symbols(model, lay, n_gains):
    """Inputs of smo_check and the pieces it reads: the window's time and first measurement (z_prev,
    m_prev: set by smo_init from z0, then by each check), the measurement now."""
    xo = ca.SX.sym("xo", lay.n)
    u, z_in, m_in = ca.SX.sym("u", model.nu), ca.SX.sym("z", model.nz), ca.SX.sym("mask", model.nz)
    gains, params = ca.SX.sym("gains", n_gains), ca.SX.sym("p", model.n_p)
    g = {k: xo[sl] for k, sl in lay.slices.items()}
    z, mask = z_in[:SMO_CHANNELS], m_in[:SMO_CHANNELS]
    return (xo, u, z_in, m_in, gains, params), g, z, mask


def _check_function(lay, inputs, g, z, mask, violation, bound, restart) -> ca.Function:
    """smo_check: the conditions over the window that ends now, and the observer state with the next
    window started (its time 0, its first measurement this one, the model's window sums ``restart``)."""
    xo = inputs[0]
    xo_next = ca.SX(xo)
    xo_next[lay.slices["t_win"]] = 0
    for k, v in restart.items():
        xo_next[lay.slices[k]] = v
    xo_next[lay.slices["z_prev"]] = _pick(mask, z * mask, g["z_prev"])
    xo_next[lay.slices["m_prev"]] = mask
    return ca.Function("smo_check", list(inputs), ca.cse([xo_next, violation, bound]), list(CHECK_INPUTS),
                       list(CHECK_OUTPUTS))


def _skid_steer_check(model, lay) -> ca.Function:
    """The skid-steer conditions Lv > |V|, La > |V tan alpha|, Lw > |phi_dot| against the mean measured
    rates over the window (its position chord in the frame of its mid heading, which for a constant
    yaw rate and sideslip the chord follows: the (t, n) components are V and V tan alpha averaged; the
    measured heading change over its length), as the full profile's proxies but a window mean instead
    of a low-pass filter, and evaluated once per window. The heading change is the observer's, summed
    by the steps without wrapping (``h_win``: a window may turn by more than pi), corrected by the
    observer's heading error at both ends (small, so wrapping it is unambiguous): the measured change."""
    inputs, g, z, mask = _check_symbols(model, lay, 4)
    Lv, La, Lw = inputs[4][0], inputs[4][1], inputs[4][2]
    inv_t = 1 / g["t_win"]  # > 0: a check follows a step (dt > 0)
    zp, zphi = z[:2] * mask[:2], z[2] * mask[2]
    m_prev, z_prev = g["m_prev"], g["z_prev"]
    yaw_ok = mask[2] * m_prev[2]
    e_now = mask[2] * wrap_angle(zphi - g["phi"])
    dphi = g["h_win"] + e_now - g["e_ref"]
    psi = g["phi"] - g["h_win"] / 2  # the observer's mid heading
    t = ca.vertcat(ca.cos(psi), ca.sin(psi))
    nv = ca.vertcat(-ca.sin(psi), ca.cos(psi))
    pos_ok = mask[0] * mask[1] * m_prev[0] * m_prev[1]
    chord = (zp - z_prev[:2]) * inv_t
    b_lon, b_lat, b_yaw = pos_ok * ca.fabs(ca.dot(t, chord)), pos_ok * ca.fabs(ca.dot(nv, chord)), \
        yaw_ok * ca.fabs(dphi * inv_t)
    violation = ca.vertcat(_violated(b_lon, Lv, pos_ok), _violated(b_lat, La, pos_ok), _violated(b_yaw, Lw, yaw_ok))
    return _check_function(lay, inputs, g, z, mask, violation, ca.vertcat(b_lon, b_lat, b_yaw),
                           {"h_win": 0, "e_ref": e_now})


def _single_wheel_check(model, lay, channel: str) -> ca.Function:
    """The single wheel's conditions (L1 on the slip angle channel, L3 > omega) against the mean measured
    rates over the window, as the full profile's proxies (module doc) but a window mean: the position
    displacement less the known part x_dot t integrated over the window by the steps (``k_win``), i.e.
    the mean of the unknown term x_dot tan(delta) n; its norm in the lateral form (the frame turns with
    phi over the window), its X or Y component alone when only one is measured, and in the X form."""
    inputs, g, z, mask = _check_symbols(model, lay, 3)
    L1, L3 = inputs[4][0], inputs[4][2]
    inv_t = 1 / g["t_win"]  # > 0: a check follows a step (dt > 0)
    zp, zt = z[:2] * mask[:2], z[2] * mask[2]
    m_prev, z_prev = g["m_prev"], g["z_prev"]
    mX, mY = mask[0], mask[1]
    d = (zp - z_prev[:2] - g["k_win"]) * inv_t  # mean of x_dot tan(delta) n over the window
    rate_x, rate_y = d[0], d[1]
    if channel == "lateral":
        both = mX * mY
        rate_ok = _pick(both, m_prev[0] * m_prev[1], mX * m_prev[0] + mY * m_prev[1])
        rate_d = _pick(both, ca.norm_2(d), _pick(mX, rate_x, rate_y))
        pos_active = ca.fmax(mX, mY)
    else:
        rate_ok, rate_d, pos_active = mX * m_prev[0], rate_x, mX
    th_ok = mask[2] * m_prev[2]
    b1, b3 = rate_ok * ca.fabs(rate_d), th_ok * ca.fabs((zt - z_prev[2]) * inv_t)
    violation = ca.vertcat(_violated(b1, L1, pos_active * rate_ok), _violated(b3, L3, th_ok))
    return _check_function(lay, inputs, g, z, mask, violation, ca.vertcat(b1, b3), {"k_win": ca.SX.zeros(2)})


def _init_function(model: Model, lay: _Layout, est_names, tan_of: str):
    """smo_init: the estimate x0, tan of its slip angle ``tan_of`` (slice "tan"), zero filters, z0 and m0."""
    x0 = ca.SX.sym("x0", model.nx)
    z0 = ca.SX.sym("z0", model.nz)
    m0 = ca.SX.sym("m0", model.nz)
    params = ca.SX.sym("p", model.n_p)  # unused: every generated function takes the parameters
    assert sum(lay.slices[k].stop - lay.slices[k].start for k in est_names) == model.nx
    assert lay.slices["tan"].start == model.nx
    # sin / cos: the float C then needs no tanf beside the sin and cos the step calls
    a0 = x0[lay.slices[tan_of].start]
    parts = [x0, ca.sin(a0) / ca.cos(a0)]
    rest = lay.n - model.nx - 1 - 2 * SMO_CHANNELS
    parts.append(ca.SX.zeros(rest))
    parts += [z0[:SMO_CHANNELS] * m0[:SMO_CHANNELS], m0[:SMO_CHANNELS]]
    xo = ca.vertcat(*parts)
    return ca.Function("smo_init", [x0, z0, m0, params], [xo], ["x0", "z0", "m0", "p"], ["xo"])


# ------------------------------------------------------------------------------------------------
# Skid-steer analogue
# ------------------------------------------------------------------------------------------------
def _skid_steer_functions(model: Model, order: int, implicit: bool, feedforward: bool, flush: float,
                          min_charge: float, lean: bool = False):
    spec = model.spec
    bounds = spec.slip_bounds
    n = order
    proxies = (("t_win", 1), ("h_win", 1), ("e_ref", 1)) if lean else (("f_q_lon", n), ("f_q_lat", n), ("f_q_yaw", n))
    lay, (xo, u, z, mask, dt, gains, lpf, params), Ad, Bd, g, (z_in, m_in) = _step_symbols(
        (("p", 2), ("phi", 1), ("i_l", 1), ("i_r", 1), ("alpha", 1), ("extra", model.nx - 6), ("tan", 1),
         ("f_l_v", n), ("f_l_r", n), ("f_r_v", n), ("f_r_r", n), ("f_a_v", n), ("f_a_r", n),
         *proxies, ("z_prev", 3), ("m_prev", 3)), n_gains=4, order=n, n_p=model.n_p, nz=model.nz)
    sym = spec.symbolic(params)  # the parameters as inputs of the Functions
    r, b = sym.r, sym.b
    vmin = r * sym.min_wheel_speed
    Lv, La, Lw, L2 = gains[0], gains[1], gains[2], gains[3]
    w_l, w_r = u[0], u[1]
    mX, mY, mP = mask[0], mask[1], mask[2]
    zp = z[:2] * mask[:2]
    zphi = z[2] * mP
    p, ph = g["p"], g["phi"]
    il, ir, al = g["i_l"], g["i_r"], g["alpha"]
    z_prev, m_prev = g["z_prev"], g["m_prev"]
    ff = 1.0 if feedforward else 0.0

    obs = model.observable(ca.vertcat(p, ph, il, ir, al, g["extra"]), u, params)

    def kin(il_, ir_, tan_al_):
        v_l = r * w_l * (1 - il_)
        v_r = r * w_r * (1 - ir_)
        V = (v_l + v_r) / 2
        return V, V * tan_al_, (v_r - v_l) / b

    tan_al = g["tan"]  # tan(al), carried in the state (set by smo_init, updated below): no tan per step
    V_h, lat_h, yaw_h = kin(il, ir, tan_al)

    # -- heading channel
    ph_pred = ph + dt * yaw_h * (mP * ff + (1 - mP))
    s_ph = mP * wrap_angle(zphi - ph_pred)
    e_ph, v_ph = _inject(s_ph, Lw, L2, dt, implicit)
    ph_step = (ph_pred - ph) + s_ph - e_ph  # heading change over the step
    ph_new = wrap_angle(ph + ph_step)
    yaw_tot = ff * yaw_h + v_ph
    psi = ph + ph_step / 2  # midpoint frame
    t = ca.vertcat(ca.cos(psi), ca.sin(psi))
    nv = ca.vertcat(-ca.sin(psi), ca.cos(psi))
    vel_model = V_h * t + lat_h * nv

    # -- position channels
    both = mX * mY
    sv = zp - (p + dt * ff * vel_model)
    s_lon, s_lat = ca.dot(t, sv), ca.dot(nv, sv)
    e_lon, v_lon = _inject(s_lon, Lv, L2, dt, implicit)
    e_lat, v_lat = _inject(s_lat, La, L2, dt, implicit)
    p_frame = zp - (t * e_lon + nv * e_lat)
    m_ax = mask[:2]
    p_pred_ax = p + dt * vel_model * (ff * m_ax + (1 - m_ax))
    s_ax = m_ax * (zp - p_pred_ax)
    e_x, _ = _inject(s_ax[0], Lv + La, L2, dt, implicit)
    e_y, _ = _inject(s_ax[1], Lv + La, L2, dt, implicit)
    p_axis = p_pred_ax + s_ax - ca.vertcat(e_x, e_y)
    p_new = _pick(both, p_frame, p_axis)
    s_pos = _pick(both, ca.vertcat(s_lon, s_lat), s_ax)
    lon_tot = ff * V_h + v_lon
    lat_tot = ff * lat_h + v_lat

    # -- matched equivalent-control filters, all three measurements needed
    m_all = both * mP
    u_l = lon_tot - b * yaw_tot / 2
    u_r = lon_tot + b * yaw_tot / 2
    act_l, act_r, act_a = m_all * obs[3], m_all * obs[4], m_all * obs[5]
    fl_l, fl_r, fl_a = (1 - obs[3]) * flush, (1 - obs[4]) * flush, (1 - obs[5]) * flush
    f_l_v, y_l_v = _lpf(g["f_l_v"], u_l, Ad, Bd, act_l, fl_l)
    f_l_r, y_l_r = _lpf(g["f_l_r"], r * w_l, Ad, Bd, act_l, fl_l)
    f_r_v, y_r_v = _lpf(g["f_r_v"], u_r, Ad, Bd, act_r, fl_r)
    f_r_r, y_r_r = _lpf(g["f_r_r"], r * w_r, Ad, Bd, act_r, fl_r)
    f_a_v, y_a_v = _lpf(g["f_a_v"], lat_tot, Ad, Bd, act_a, fl_a)
    f_a_r, y_a_r = _lpf(g["f_a_r"], lon_tot, Ad, Bd, act_a, fl_a)
    ok_l = act_l * (ca.fabs(y_l_r) > vmin) * _charged(y_l_r, r * w_l, min_charge)
    ok_r = act_r * (ca.fabs(y_r_r) > vmin) * _charged(y_r_r, r * w_r, min_charge)
    V_reg = r * (w_l * (1 - il) + w_r * (1 - ir)) / 2
    ok_a = act_a * (ca.fabs(y_a_r) > vmin) * _charged(y_a_r, V_reg, min_charge)
    lo, hi = bounds["i_l"]
    il_new = _pick(ok_l, _clip(1 - y_l_v / _pick(ok_l, y_l_r, 1), lo, hi), il)
    lo, hi = bounds["i_r"]
    ir_new = _pick(ok_r, _clip(1 - y_r_v / _pick(ok_r, y_r_r, 1), lo, hi), ir)
    lo, hi = bounds["alpha"]
    ratio_a = y_a_v / _pick(ok_a, y_a_r, 1)
    al_new = _pick(ok_a, _clip(ca.atan(ratio_a), lo, hi), al)
    # tan(al_new) with tan(atan(y)) = y (tan is increasing on the bounds, inside (-pi/2, pi/2))
    tan_al_new = _pick(ok_a, _clip(ratio_a, np.tan(lo), np.tan(hi)), tan_al)

    x_est = ca.vertcat(p_new, ph_new, il_new, ir_new, al_new, g["extra"])
    observable = ca.vertcat(1, 1, 1, ok_l, ok_r, ok_a, ca.SX.ones(model.nx - 6))
    s_all = ca.vertcat(s_pos, s_ph)
    eq = ca.vertcat(y_l_v, y_l_r, y_r_v, y_r_r, y_a_v, y_a_r)
    filters = (f_l_v, f_l_r, f_r_v, f_r_r, f_a_v, f_a_r)
    if lean:  # no proxies in the step: the window's time, the window's first measurement kept for smo_check
        return _lean_functions(model, lay, g, (xo, u, z_in, m_in, dt, gains, lpf, params),
                               ca.vertcat(x_est, tan_al_new, *filters, g["t_win"] + dt, g["h_win"] + ph_step,
                                          g["e_ref"], z_prev, m_prev),
                               x_est, observable, obs, s_all, eq, ("p", "phi", "i_l", "i_r", "alpha", "extra"), "alpha",
                               ("v_l_eq", "r_w_l_lpf", "v_r_eq", "r_w_r_lpf", "lat_eq", "lon_eq"),
                               _skid_steer_check(model, lay))

    # -- Lyapunov conditions: model at the current estimates, and filtered measured rates
    V_n, lat_n, yaw_n = kin(il_new, ir_new, tan_al_new)
    yaw_ok = mP * m_prev[2]
    rate_yaw = wrap_angle(zphi - z_prev[2]) / dt
    pos_ok = both * m_prev[0] * m_prev[1]
    rate_p = (zp - z_prev[:2]) / dt
    f_q_yaw, y_q_yaw = _lpf(g["f_q_yaw"], rate_yaw - ff * yaw_h, Ad, Bd, yaw_ok)
    f_q_lon, y_q_lon = _lpf(g["f_q_lon"], ca.dot(t, rate_p) - ff * V_h, Ad, Bd, pos_ok)
    f_q_lat, y_q_lat = _lpf(g["f_q_lat"], ca.dot(nv, rate_p) - ff * lat_h, Ad, Bd, pos_ok)
    b_lon, b_lat, b_yaw = ca.fabs(y_q_lon), ca.fabs(y_q_lat), ca.fabs(y_q_yaw)
    bound = ca.vertcat(b_lon, b_lat, b_yaw)
    # model expression at the current estimates (with feed-forward the unknown term is the error: 0)
    bound_model = (1.0 - ff) * ca.vertcat(ca.fabs(V_n), ca.fabs(lat_n), ca.fabs(yaw_n))
    violation = ca.vertcat(_violated(b_lon, Lv, both), _violated(b_lat, La, both), _violated(b_yaw, Lw, mP))

    # a model's states beyond the skid-steer's (the gyro bias): kept as initialised, the observer reads
    # no channel of them
    z_prev_new = _pick(mask, z, z_prev)  # z: masked entries 0 (the runners; zp above needs it too)
    xo_next = ca.vertcat(x_est, tan_al_new, *filters, f_q_lon, f_q_lat, f_q_yaw, z_prev_new, mask)
    step = _step_function(
        [xo, u, z_in, m_in, dt, gains, lpf, params],
        [xo_next, x_est, violation, observable, bound, bound_model, s_all, eq, obs],
        ["xo", "u", "z", "mask", "dt", "gains", "lpf", "p"],
        ["xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq", "model_observable"],
    )
    init = _init_function(model, lay, ("p", "phi", "i_l", "i_r", "alpha", "extra"), "alpha")
    eq_names = ("v_l_eq", "r_w_l_lpf", "v_r_eq", "r_w_r_lpf", "lat_eq", "lon_eq")
    return init, step, lay, eq_names, None


def smo_options(options: SMOOptions | None, overrides: dict, what: str) -> SMOOptions:
    """``options`` with ``overrides`` (:func:`slipest.models.estimator.options_with`); a ``profile`` given
    without an ``order`` takes that profile's order (:data:`PROFILE_ORDER`), not the one of ``options``."""
    if "profile" in overrides and "order" not in overrides:
        overrides = {**overrides, "order": None}
    return options_with(SMOOptions, options, overrides, what)


def smo_functions(model: Model, options: SMOOptions | None = None, **overrides):
    """(init Function, step Function, layout, eq names, check Function or None) of the SMO for ``model``
    (see module doc), built with the structural options of ``options`` (None: :class:`SMOOptions`'
    defaults) and ``overrides``; the check Function (``smo_check``) only for the lean profile."""
    o = smo_options(options, overrides, "smo")
    implicit = o.discretisation == "implicit"
    flush = 1.0 if o.on_stop == "flush" else 0.0
    lean = o.profile == "lean"
    if model.spec.kind == "single_wheel":
        if o.feedforward:
            raise InputError("feedforward: only for skid_steer (the single wheel follows paper 000)")
        return _single_wheel_functions(model, o.order, implicit, o.slip_angle_channel, o.sin_min, flush,
                                       o.min_charge, lean)
    if model.spec.kind == "skid_steer":
        if lean and o.feedforward:
            raise InputError("feedforward: not in the lean profile (its window check bounds the measured rates)")
        return _skid_steer_functions(model, o.order, implicit, bool(o.feedforward), flush, o.min_charge, lean)
    raise InputError(f"smo: no observer for model {model.name!r} (single_wheel, skid_steer)")


def smo_step_function(model: Model, **options) -> ca.Function:
    """The step Function alone (see :func:`smo_functions`)."""
    return smo_functions(model, **options)[1]


SMO_GATE_INPUTS = ("x", "u", "z", "mask", "dt", "var", "age", "gains", "r", "p")
SMO_GATE_OUTPUTS = ("group_nis", "channel_nis")


def smo_gate_function(model: Model, feedforward: bool = False) -> ca.Function:
    """``smo_gate`` (module docstring, "Health"): per measurement group (``model.measurement_groups``) the
    NIS of its present observer channels, and each channel's e_c^2 / S_c: e = z - x_pred with the
    observer's own prediction (the part of the motion it knows: skid-steer the estimate, plus the model's
    motion with ``feedforward``; single wheel the position moved by x_dot (cos phi, sin phi) dt, eq (6)'s
    known part, and the wheel angle as it is), S_c = r_c + var_c + (G_c a)^2 / 3, a = age_c + dt the time
    since the channel's last accepted measurement and G_c the bound of the unknown rate the observer's
    gains are designed to dominate (skid-steer: Lv + La for X and Y, as its per-axis injection, Lw for
    phi; single wheel: L1 for X and Y, L3 for theta), the variance of a rate uniform in (-G_c, G_c).
    Channels the observer does not read (c >= :data:`SMO_CHANNELS`) are 0 in both outputs; the runners
    mask them out of the gate. The same for both profiles (it reads the estimate x = xo[:nx])."""
    n = SMO_CHANNELS
    kind = model.spec.kind
    if kind not in DEFAULT_GAINS:
        raise InputError(f"smo: no observer for model {model.name!r} (single_wheel, skid_steer)")
    if list(model.measured_state[:n]) != list(range(n)):
        raise InputError(f"smo: the gate needs the first {n} measurements of {model.name} to be its first {n} "
                         f"states (the observer reads them so)")
    x, u, z, mask = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu), ca.SX.sym("z", model.nz), \
        ca.SX.sym("mask", model.nz)
    dt, var, age, r, p = ca.SX.sym("dt"), ca.SX.sym("var", n), ca.SX.sym("age", n), ca.SX.sym("r", model.nz), \
        ca.SX.sym("p", model.n_p)
    gains = ca.SX.sym("gains", len(GAIN_NAMES[kind]))
    if kind == "skid_steer":
        Lv, La, Lw = gains[0], gains[1], gains[2]
        motion = dt * model.f_cont(x, u, p)[:n] if feedforward else ca.SX.zeros(n)
        bound = ca.vertcat(Lv + La, Lv + La, Lw)
    else:
        L1, L3 = gains[0], gains[2]
        motion = ca.vertcat(dt * u[0] * ca.cos(u[1]), dt * u[0] * ca.sin(u[1]), 0)
        bound = ca.vertcat(L1, L1, L3)
    x_pred = x[:n] + motion
    m = mask[:n]
    z_safe = ca.if_else(m > 0.5, z[:n], 0)  # a masked entry is never read: NaN there is harmless
    e = ca.vertcat(*[wrap_angle(z_safe[c] - x_pred[c]) if model.angle_measurement_mask[c] else z_safe[c] - x_pred[c]
                     for c in range(n)])
    ga = bound * (age + dt)
    S = m * (r[:n] + var + ga * ga / 3) + (1 - m)
    cn = m * e * e / S
    group_nis = ca.vertcat(*[sum((cn[c] for c in g if c < n), ca.SX(0)) for g in model.measurement_groups])
    return ca.Function("smo_gate", [x, u, z, mask, dt, var, age, gains, r, p], [group_nis, cn],
                       list(SMO_GATE_INPUTS), list(SMO_GATE_OUTPUTS))


# ------------------------------------------------------------------------------------------------
# Runner
# ------------------------------------------------------------------------------------------------
class SMO(Estimator):
    """Sliding mode observer runner: holds the observer state and calls the step Function.

    ``gains``: dict of the model's gain names (missing ones take :data:`DEFAULT_GAINS`), all >= 0.
    ``options``: :class:`SMOOptions` (the low-pass filter, designed for the dt of each step and cached
    per dt, and the observer's structure; None: the defaults); keyword ``overrides`` replace single
    fields, None leaving the field as it is (``SMO(model, cutoff_hz=1.0)``). ``x0`` / ``z0``: the
    initial state, as :class:`slipest.models.ekf.EKF`'s (no P0: the observer has no covariance).
    ``violations`` counts the
    steps at which each Lyapunov condition failed since the last reset (also
    ``info["violation_counts"]`` of :meth:`run`).

    ``tuning`` (None: the model's default) and ``health`` (:class:`~slipest.models.health.HealthOptions`):
    the innovation gate and divergence test of the module docstring ("Health"), from the tuning's q, r
    and P0 of the observer's channels (a per-call R replaces r for that step, as in the filters). Each
    step evaluates ``smo_gate`` first; the groups that fail are masked out of the step
    (``Status.GATED``, ``info["mask_used"]``); ``info["nis"]`` is the accepted channels' NIS.
    """

    name = "smo"
    #: Its options (keywords of the constructor too).
    options_class = SMOOptions

    def __init__(self, model: Model, tuning: Tuning | None = None, gains: dict | None = None,
                 options: SMOOptions | None = None, health: HealthOptions | None = None, *, x0=None,
                 z0=None, **overrides):
        super().__init__(model)
        kind = model.spec.kind  # the observer equations are derived per model kind
        if kind not in DEFAULT_GAINS:
            raise InputError(f"smo: no observer for model {model.name!r} (single_wheel, skid_steer)")
        self.options = o = smo_options(options, {k: v for k, v in overrides.items() if v is not None}, "SMO")
        names = GAIN_NAMES[kind]
        given = dict(gains or {})
        unknown = set(given) - set(names)
        if unknown:
            raise InputError(f"gains: unknown {sorted(unknown)} for {model.name} (expected {', '.join(names)})")
        self.gains = {}
        for k in names:
            v = given.get(k, DEFAULT_GAINS[kind][k])
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise InputError(f"gains: {k} must be a number, got {v!r}") from None
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"gains: {k} must be finite and >= 0, got {v}")
            self.gains[k] = v
        self.gains_vector = np.array([self.gains[k] for k in names])
        self.tuning = (tuning or default_tuning(model)).check(model)
        if health is not None and math.isfinite(health.start_reopen_s):
            raise InputError(f"smo: start_reopen_s = {health.start_reopen_s:g} is not used here: the observer has "
                             "no covariance to re-open (the EKF, UKF and MHE have)")
        self.health = Health(model, health)
        self.gate_function = smo_gate_function(model, bool(o.feedforward))
        self._gate = BufferedFunction(self.gate_function)
        self._p0_diag = np.diag(self.tuning.p0).copy()
        #: per observer channel: the estimate's variance at its last accepted measurement (at the reset:
        #: P0's) and the time since (module docstring, "Health")
        self.var = self._p0_diag[:SMO_CHANNELS].copy()
        self.age = np.zeros(SMO_CHANNELS)
        self.cutoff_hz, self.order, self.filter_method = o.cutoff_hz, o.order, o.filter_method
        self.init_function, self.step_function, self.layout, self.eq_names, self.check_function = \
            smo_functions(model, o)
        self.check_period = o.check_period
        self._window = 0.0
        self.conditions = CONDITIONS[kind]
        self._cache: collections.OrderedDict[float, np.ndarray] = collections.OrderedDict()
        self._cache_size = o.cache_size
        self.xo = None
        self._buffer = None
        self.violations = {c: 0 for c in self.conditions}
        self._set_initial(x0, z0)

    # -- filter coefficients per dt ---------------------------------------------------------------
    def lowpass(self, dt: float) -> LowPass:
        return design_lowpass(self.cutoff_hz, dt, self.order, self.filter_method)

    def lpf_coefficients(self, dt: float) -> np.ndarray:
        key = float(dt)
        c = self._cache.get(key)
        if c is None:
            c = self.lowpass(key).coefficients
            self._cache[key] = c
            if len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return c

    # -- state --------------------------------------------------------------------------------------
    def reset(self, x0=None, z0=None):
        """Start from ``x0`` (or from ``z0``, slips 0); ``z0`` also seeds the measured-rate proxies."""
        super().reset(x0=x0, z0=z0)
        if z0 is not None:
            z0 = np.asarray(z0, dtype=float).reshape(-1)
            if z0.shape == (self.model.nz,):
                m0 = np.isfinite(z0).astype(float)
                self.xo = np.array(self.init_function(self.state_estimate(), np.where(m0 == 1, z0, 0.0), m0,
                                                      self.model.p).full()).reshape(-1)
                self._window = 0.0  # lean: z0 starts the first window

    def channels(self) -> tuple[str, ...]:
        """The first :data:`SMO_CHANNELS` measurements: the observer's equations read no others."""
        return self.model.measurements[:SMO_CHANNELS]

    def _reset(self, x0):
        nz = self.model.nz
        self.xo = np.array(self.init_function(x0, np.zeros(nz), np.zeros(nz), self.model.p).full()).reshape(-1)
        self.health.reset()
        self.var = self._p0_diag[:SMO_CHANNELS].copy()
        self.age = np.zeros(SMO_CHANNELS)
        self.violations = {c: 0 for c in self.conditions}
        # lean: time since the last check; a reset without z0 has no window start: the first step starts it
        self._window = self.check_period
        self.checks = 0  # lean: smo_check calls since the reset

    def state_estimate(self):
        return self.xo[: self.model.nx].copy()

    def _call(self, *args) -> list[np.ndarray]:
        if self._buffer is None:
            self._buffer = BufferedFunction(self.step_function)
        return self._buffer(*args)

    def _step(self, u, z, dt, mask, r=None):
        n = SMO_CHANNELS
        r = self.tuning.r if r is None else r
        group_nis, channel_nis = self._gate(self.xo[: self.model.nx], u, z, mask, dt, self.var, self.age,
                                            self.gains_vector, r, self.model.p)
        if not np.all(np.isfinite(group_nis)):
            raise FloatingPointError(f"{self.name}: the gate's NIS is not finite; state kept")
        read = mask.copy()
        read[n:] = 0.0  # the channels the observer reads: the others are not gated (nor used)
        plan = self.health.plan(read)
        read_used = plan.gate(group_nis)  # = passed() when every present group passes
        mask_used = mask.copy()
        mask_used[:n] = read_used[:n]
        nis = 0.0
        for c in range(n):  # in channel order, as the C sums it
            if read_used[c]:
                nis += float(channel_nis[c])
        out = self._call(self.xo, u, z, mask_used, dt, self.gains_vector, self.lpf_coefficients(dt), self.model.p)
        xo_next, x, viol, obs, bound, bound_model, s, eq, model_obs = out
        window = self._window + dt  # as the step sums the observer's t_win (after a reset without z0: due)
        due = self.check_function is not None and window >= self.check_period
        if due:  # lean: the conditions over the window since the last check, and the next window started
            xo_next, viol, bound = (np.array(v.full()).reshape(-1) for v in self.check_function(
                xo_next, u, z, mask_used, self.gains_vector, self.model.p))
        if not np.all(np.isfinite(xo_next)):
            raise FloatingPointError(f"{self.name}: step produced a non-finite observer state; state kept")
        status = Status.OK
        held = self.model.slip_index[obs[self.model.slip_index] == 0]
        if np.any(model_obs[held] == 0):
            status |= Status.SLIP_HELD  # stopped
        if np.any(model_obs[held] != 0) and np.any(mask):
            status |= Status.SLIP_UNOBSERVED  # moving, but the observer has nothing to update it from
        if np.any(viol > 0):
            status |= Status.GAIN_VIOLATION
        if not np.any(mask):
            status |= Status.NO_MEASUREMENT
        status |= plan.update(nis, read_used)
        accepted = read_used[:n] == 1
        var_next, age_next = np.where(accepted, r[:n], self.var), np.where(accepted, 0.0, self.age + dt)

        def commit():
            self.xo = xo_next
            self.var, self.age = var_next, age_next
            plan.commit()
            self._window = 0.0 if due else window
            self.checks += int(due)
            for c, v in zip(self.conditions, viol):
                if v > 0:
                    self.violations[c] += 1

        info = {"violation": viol, "bound": bound, "bound_model": bound_model, "observable": obs, "s": s, "eq": eq,
                "nis": nis, "mask_used": mask_used}
        return commit, StepResult(x, status, info)

    def run(self, *args, **kwargs):
        res = super().run(*args, **kwargs)
        res.info["violation_counts"] = dict(self.violations)
        return res
