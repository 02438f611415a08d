"""The estimator's sample stream: a log's series resampled to the steps of ``Estimator.step``.

Time convention of :mod:`slipest.models.model`: one step per wheel-encoder sample
(skid-steer: the ``wheel_left`` timestamps; single wheel: the ``speed`` timestamps); ``u[k]`` is the
reading at ``t[k]``, taken as the speed over ``(t[k-1], t[k]]`` (a count difference over the
interval). A signal on another clock or stream is resampled to the steps: a speed by its average over
each step interval (exact for count-difference speeds), an angle input (single-wheel heading) at the
interval's midpoint. Measurements (GNSS pose, single-wheel position and wheel angle) are attached to
the step nearest in time; with ``alignment = "interpolate"`` (default) the value is interpolated
linearly to the step time between the fix and its neighbour on the step's side (or extrapolated from
the other neighbour at the ends, by at most ``max_attach``), so the sub-period clock offset between
GNSS and encoders does not become a position error; ``"nearest"`` uses the fix as it is. Steps with
no fix are masked (mask 0).
"""

from __future__ import annotations

import dataclasses
import math
from decimal import Decimal

import numpy as np

from slipest.models import pose_from_antennas
from slipest.models.command import actual_speeds

from .geodesy import geodetic_to_enu
from .readers import Locs, Series, _short, ns_text  # noqa: F401 (ns_text: see SampleStream)
from .vehicle import UNITS, LogError, Vehicle

#: The measured distance between the two GNSS antennas against the vehicle file's: a warning when the
#: median is off by more than this fraction of it, or the spread (5th to 95th percentile) is wider than
#: twice what the antennas' noise explains (3.29 sigma_d, sigma_d = sqrt 2 antenna_std) plus this
#: fraction; an error when the median is off by more than ANTENNA_DISTANCE_ERROR of it (a wrong lever
#: arm or a wrong antenna: every heading would be wrong).
ANTENNA_DISTANCE_WARN = 0.05
ANTENNA_DISTANCE_ERROR = 0.25

#: The GNSS fix time against the wheel clock (:func:`gnss_clock_lag`): a warning when the measured lag
#: of the GNSS speed behind the wheel speed, after the signals' time_offset, has a median beyond this
#: (s; 20 ms is 3 cm at 1.5 m/s, the size of a fix's noise), or drifts by more than it over the log.
GNSS_LAG_WARN = 0.02
#: Lags searched (s) either way, their grid (s), and the length of the windows each gives one lag (s).
GNSS_LAG_MAX = 0.5
GNSS_LAG_STEP = 0.002
GNSS_LAG_WINDOW = 10.0
#: Fixes spanned by a speed from positions: the noise of |p_(i+b) - p_i| / dt biases a speed near 0
#: upwards (a floor of sqrt(2) antenna_std / dt), which distorts the starts and shifts the lag; over 3
#: fixes the floor is a third (the example log start_stop_csv: 27 ms of lag from it over 1 fix, 0.6 ms over 3;
#: its Doppler speed 0.3 ms).
GNSS_LAG_BASELINE = 3
#: A window needs this spread of the wheel speed (m/s, std) to time anything (a constant speed has no lag).
GNSS_LAG_MIN_SPREAD = 0.05


def gnss_clock_lag(t_wheel, v_wheel, t_gnss, v_gnss, window: float = GNSS_LAG_WINDOW):
    """Per window of ``window`` seconds (the whole log if shorter than two), the lag (s) of the GNSS
    speed ``v_gnss`` (at ``t_gnss``) behind the wheel speed ``v_wheel`` (at ``t_wheel``, one clock):
    the shift tau that maximises the correlation of v_gnss(t) with v_wheel(t - tau) over the grid of
    :data:`GNSS_LAG_STEP` in [-GNSS_LAG_MAX, GNSS_LAG_MAX], refined by a parabola through the best
    three. Slip scales the GNSS speed; the correlation does not see a scale. Returns (window centre
    times, lags); windows whose wheel speed is nearly constant are left out."""
    ok = np.isfinite(v_gnss)
    t_gnss, v_gnss = t_gnss[ok], v_gnss[ok]
    okw = np.isfinite(v_wheel)
    t_wheel, v_wheel = t_wheel[okw], v_wheel[okw]
    if t_gnss.size < 10 or t_wheel.size < 10:
        return np.zeros(0), np.zeros(0)
    t_lo, t_hi = max(t_gnss[0], t_wheel[0]) + GNSS_LAG_MAX, min(t_gnss[-1], t_wheel[-1]) - GNSS_LAG_MAX
    if t_hi - t_lo <= 0:
        return np.zeros(0), np.zeros(0)
    n_win = max(1, int((t_hi - t_lo) // window))
    edges = np.linspace(t_lo, t_hi, n_win + 1)
    taus = np.arange(-GNSS_LAG_MAX, GNSS_LAG_MAX + GNSS_LAG_STEP / 2, GNSS_LAG_STEP)
    centres, lags = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (t_gnss >= a) & (t_gnss <= b)
        if np.count_nonzero(sel) < 10:
            continue
        tg, vg = t_gnss[sel], v_gnss[sel]
        shifted = np.interp(tg[None, :] - taus[:, None], t_wheel, v_wheel)
        if np.std(shifted[taus.size // 2]) < GNSS_LAG_MIN_SPREAD or np.std(vg) == 0:
            continue
        sc = shifted - shifted.mean(axis=1, keepdims=True)
        corr = sc @ (vg - vg.mean()) / np.maximum(np.linalg.norm(sc, axis=1), 1e-300)
        i = int(np.argmax(corr))
        lag = taus[i]
        if 0 < i < taus.size - 1:
            den = corr[i - 1] - 2 * corr[i] + corr[i + 1]
            if den < 0:
                lag += 0.5 * (corr[i - 1] - corr[i + 1]) / den * GNSS_LAG_STEP
        centres.append(0.5 * (a + b))
        lags.append(lag)
    return np.asarray(centres), np.asarray(lags)


def check_gnss_clock(label: str, centres, lags, where: str) -> str | None:
    """The note on the measured lags of a GNSS signal behind the wheel clock (None: within
    :data:`GNSS_LAG_WARN` and no drift beyond it)."""
    if lags.size == 0:
        return None
    med = float(np.median(lags))
    p5, p95 = (float(v) for v in np.percentile(lags, [5, 95]))
    drift = float(np.polyfit(centres, lags, 1)[0] * (centres[-1] - centres[0])) if lags.size >= 3 else 0.0
    what = (f"{label} fixes lag the wheel clock by {med * 1e3:.0f} ms after its time_offset (median of {lags.size} "
            f"window(s) of the speeds' correlation; 5-95 % {p5 * 1e3:.0f} to {p95 * 1e3:.0f} ms; drift "
            f"{drift * 1e3:.0f} ms over the log)")
    if abs(med) > GNSS_LAG_WARN:
        return (f"warning: {what}: beyond {GNSS_LAG_WARN * 1e3:.0f} ms: a latency not declared (add "
                f"{-med:+.3f} s to time_offset in {where}) or the clocks differ")
    if abs(drift) > GNSS_LAG_WARN:
        return f"warning: {what}: the GNSS and wheel clocks drift apart ({where})"
    return None


def held_samples(values: np.ndarray) -> np.ndarray:
    """(n,) True where a sample repeats the previous one exactly (every component): a receiver's
    record that carries its last fix again ("no new fix"). NaN samples are never held."""
    v = np.asarray(values, dtype=float)
    out = np.zeros(v.shape[0], dtype=bool)
    if v.shape[0] > 1:
        out[1:] = np.all(v[1:] == v[:-1], axis=1)
    return out


def check_antenna_distance(d: np.ndarray, expected: float, sigma_d: float, where: str,
                           vehicle_where: str) -> str | None:
    """The note on the measured antenna distances ``d`` (finite, m) against ``expected`` (None: fine),
    ``sigma_d`` the distance's std from the stated antenna noise; a LogError when the median is far off."""
    med = float(np.median(d))
    p5, p95 = (float(x) for x in np.percentile(d, [5, 95]))
    what = (f"the two antennas are {med:.3f} m apart (median of {d.size} fixes; 5-95 % {p5:.3f} to {p95:.3f} m), "
            f"the vehicle file says {expected:.3f} m")
    if abs(med - expected) > ANTENNA_DISTANCE_ERROR * expected:
        raise LogError(f"{where}: signals.antenna_2: {what} ({vehicle_where}): wrong antenna positions or "
                       f"signals? (off by more than {ANTENNA_DISTANCE_ERROR:.0%}; not recoverable)")
    if abs(med - expected) > ANTENNA_DISTANCE_WARN * expected:
        return f"warning: {what}: off by more than {ANTENNA_DISTANCE_WARN:.0%} ({vehicle_where})"
    if p95 - p5 > 2 * 3.29 * sigma_d + ANTENNA_DISTANCE_WARN * expected:
        return (f"warning: {what}: spread wider than the stated antenna noise explains (sigma "
                f"{sigma_d:.3f} m for the distance; {vehicle_where})")
    return None


#: The reference slip 1 - v / (r w) is only defined where the wheel's surface speed r |w| is at least this
#: (m/s): below it a small error of v becomes a large one of the slip (1 mm/s is 2 % here).
REFERENCE_MIN_SPEED = 0.05


@dataclasses.dataclass
class SampleStream:
    """The estimator's input: ``t, U, Z, mask`` (time convention above), and what it took to build.

    ``t`` is in seconds since ``t0`` (the first step's time on the common clock, Decimal seconds);
    ``times``: each step's time on that clock, integer ns (:func:`ns_text` writes them exactly).
    ``reference`` maps a slip state to its reference values (K,) (NaN where undefined), from a ground
    speed signal. ``counts``: (label, number) rows for the report; ``notes``: each recoverable
    problem worked around, with its place in the log.
    """

    t: np.ndarray
    U: np.ndarray
    Z: np.ndarray
    mask: np.ndarray
    t0: Decimal
    reference: dict[str, np.ndarray]
    counts: list[tuple[str, object]]
    notes: list[str]
    locs: Locs            # each step's place in the log
    times: np.ndarray     # int64 ns of each step on the common clock
    #: mapped signal -> the model inputs or measurements it fills (empty: not an estimator's input or
    #: measurement, e.g. a ground speed for the reference slip only)
    channels: dict[str, tuple[str, ...]] = dataclasses.field(default_factory=dict)

    @property
    def K(self) -> int:
        return int(self.t.size)


def _median_period(t: np.ndarray) -> float:
    d = np.diff(t)
    return float(np.median(d)) if d.size else math.nan


def _interval_average(ts, vs, td):
    """Average over each interval (td[k-1], td[k]] of the piecewise-constant speed vs[j] on (ts[j-1], ts[j]].

    Returns (avg (K,), covered (K,) bool); td[0]'s interval is taken as (td[0] - (td[1] - td[0]), td[0]].
    A sample's speed also covers (ts[0] - (ts[1] - ts[0]), ts[0]] for the first one.
    """
    ts = np.asarray(ts, float)
    edges = np.concatenate([[ts[0] - (ts[1] - ts[0]) if ts.size > 1 else ts[0] - 1.0], ts])
    cum = np.concatenate([[0.0], np.cumsum(vs * np.diff(edges))])   # integral at each edge

    def integral(x):
        j = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, ts.size - 1)
        return cum[j] + vs[j] * (x - edges[j])

    lo = np.concatenate([[td[0] - (td[1] - td[0])], td[:-1]])
    avg = (integral(td) - integral(lo)) / (td - lo)
    covered = (lo >= edges[0] - 1e-12) & (td <= edges[-1] + 1e-12)
    return avg, covered


def _interp_at(ts, vs, tq, max_span, angle=False):
    """Linear interpolation of samples (ts, vs) at tq: exact at a sample time, NaN where the two
    bracketing samples are more than ``max_span`` apart or tq is outside the samples."""
    ts = np.asarray(ts, float)
    vs = np.asarray(vs, float)
    tq = np.asarray(tq, float)
    out = np.full(tq.shape, np.nan)
    n = ts.size
    if n == 0:
        return out
    j = np.searchsorted(ts, tq, side="left")
    exact = (j < n) & (ts[np.minimum(j, n - 1)] == tq)
    out[exact] = vs[j[exact]]
    mid = ~exact & (j > 0) & (j < n)
    jm = j[mid]
    span = ts[jm] - ts[jm - 1]
    w = (tq[mid] - ts[jm - 1]) / span
    d = vs[jm] - vs[jm - 1]
    if angle:
        d = np.arctan2(np.sin(d), np.cos(d))
    out[mid] = np.where(span <= max_span, vs[jm - 1] + w * d, np.nan)
    return out


def _rel_seconds(times: np.ndarray, t0: int) -> np.ndarray:
    """Seconds since ``t0`` of int64 ns times: the ns difference is exact and one division rounds it."""
    return (times - np.int64(t0)).astype(float) / 1e9


def attach(t_steps, tau, values, angle_cols, mode: str, max_attach: float, max_span: float):
    """Attach measurement samples (tau (n,), values (n, c), all finite) to the nearest steps.

    Returns (Z (K, c) NaN where none, attached step per sample (-1: none), counts dict). With mode
    "interpolate" the value is interpolated to the step time (see the module docstring).
    """
    K = t_steps.size
    n = tau.size
    Z = np.full((K, values.shape[1]), np.nan)
    owner = np.full(K, -1)
    dist = np.full(K, np.inf)
    counts = {"outside": 0, "superseded": 0, "interpolated": 0, "raw": 0, "exact": 0}
    step_of = np.full(n, -1)
    j = np.searchsorted(t_steps, tau)
    for i in range(n):
        cands = [k for k in (j[i] - 1, j[i]) if 0 <= k < K]
        k = min(cands, key=lambda kk: abs(t_steps[kk] - tau[i]))
        d = abs(t_steps[k] - tau[i])
        if d > max_attach:
            counts["outside"] += 1
            continue
        if d < dist[k]:
            if owner[k] >= 0:
                counts["superseded"] += 1
                step_of[owner[k]] = -1
            owner[k], dist[k] = i, d
            step_of[i] = k
        else:
            counts["superseded"] += 1
    angle_cols = list(angle_cols)

    def toward(i, i2, tk):
        w = (tk - tau[i]) / (tau[i2] - tau[i])
        d = values[i2] - values[i]
        for c in angle_cols:
            d[c] = math.atan2(math.sin(d[c]), math.cos(d[c]))
        return values[i] + w * d

    for k in range(K):
        i = owner[k]
        if i < 0:
            continue
        tk = t_steps[k]
        if tk == tau[i]:
            Z[k] = values[i]
            counts["exact"] += 1
            continue
        if mode == "nearest":
            Z[k] = values[i]
            counts["raw"] += 1
            continue
        side = [i - 1, i + 1] if tk < tau[i] else [i + 1, i - 1]
        for i2 in side:
            if 0 <= i2 < n and abs(tau[i2] - tau[i]) <= max_span:
                Z[k] = toward(i, i2, tk)
                counts["interpolated"] += 1
                break
        else:
            Z[k] = values[i]
            counts["raw"] += 1
    return Z, step_of, counts


def build_stream(series: dict[str, Series], vehicle: Vehicle, model, notes=(), lag=actual_speeds) -> SampleStream:
    """The estimator's sample stream from the series (see the module docstring); ``model``: the
    vehicle's Model (``vehicle.model()``, built once by the caller); ``lag``: the motor lag of a commanded
    wheel speed, ``lag(t, cmd, tau) -> actual speeds`` (slipest.models.command.actual_speeds; the C
    runtime's for ``slipest estimate --backend c``: slipest.c.actual_speeds)."""
    notes: list[str] = list(notes)
    counts: list[tuple[str, object]] = []
    sync = vehicle.sync
    skid = vehicle.model_name == "skid_steer"
    step_name = "wheel_left" if skid else "speed"
    step = series[step_name]
    t0 = step.times[0]
    for s in series.values():
        s.t = _rel_seconds(s.times, t0)

    # -- inputs at the step stream's timestamps ---------------------------------------------------
    def si(s: Series, col=0):
        f = UNITS[s.spec.kind][s.spec.unit]
        return s.values[:, col] * f * s.spec.scale

    in_names = ("wheel_left", "wheel_right") if skid else ("speed", "heading")
    t_all = step.t
    u_cols = []
    for nm in in_names:
        s = series[nm]
        if nm == "heading":
            v = _heading_si(s)
        else:
            v = si(s)
        if s.spec.source == "command":
            # the wheel's actual speed: the commands (held from each sample on) through the drive's lag, the
            # interval means as an encoder's (slipest.models.command); a NaN sample: the command before holds
            ok = np.isfinite(v)
            if np.count_nonzero(ok):
                v = v.copy()
                v[ok] = lag(s.t[ok], v[ok], s.spec.lag_s)
            notes.append(f"signals.{nm}: commanded wheel speeds, turned into the wheel's actual speed by a "
                         f"first-order motor lag of {s.spec.lag_s:g} s (lag_s); the slips are against it")
        u_cols.append((nm, s, v))
    # valid samples of the step stream: its own value and the other input (when on the same stream)
    valid = np.isfinite(u_cols[0][2])
    same = [s.t.size == t_all.size and np.array_equal(s.t, t_all) for _, s, _ in u_cols]
    for (nm, s, v), sm in zip(u_cols[1:], same[1:]):
        if sm:
            valid &= np.isfinite(v)
    n_nan = int(np.count_nonzero(~valid))
    if n_nan:
        bad = np.flatnonzero(~valid)
        notes.append(f"{n_nan} wheel sample(s) with a NaN input dropped, the step after each covers the gap: "
                     + ", ".join(step.locs[b] for b in bad[:5]) + (" ..." if n_nan > 5 else ""))
    idx = np.flatnonzero(valid)
    if idx.size < 2:
        raise LogError(f"{step.locs[0] if step.n else vehicle.path}: signals.{step_name}: fewer than 2 usable samples "
                       f"({step.n} read, {n_nan} NaN)")
    t = t_all[idx]
    locs = step.locs[idx]
    times = step.times[idx]
    period = _median_period(t)
    dts = np.diff(t)
    gap_lim = sync["max_wheel_gap"]
    long = np.flatnonzero(dts > gap_lim)
    if long.size:
        k = long[0] + 1
        cause = ""
        skipped = [i for i in range(idx[k - 1] + 1, idx[k])]
        if skipped:
            cause = f"; {len(skipped)} NaN sample(s) in between, first at {_short(step.locs[skipped[0]])}"
        raise LogError(f"{locs[k]}: signals.{step_name}: gap of {dts[k - 1]:.3f} s since {_short(locs[k - 1])} "
                       f"exceeds max_wheel_gap = {gap_lim:g} s{cause} (not recoverable: set [sync] max_wheel_gap "
                       f"to bridge it)")
    bridged = np.flatnonzero(dts > 1.5 * period)
    if bridged.size:
        notes.append(f"{bridged.size} wheel gap(s) longer than 1.5 sample periods ({period * 1e3:.1f} ms) bridged, "
                     f"longest {dts[bridged].max():.3f} s: " + ", ".join(locs[b + 1] for b in bridged[:5])
                     + (" ..." if bridged.size > 5 else ""))
    U = np.empty((t.size, model.nu))
    U[:, 0] = u_cols[0][2][idx]
    for j, ((nm, s, v), sm) in enumerate(zip(u_cols[1:], same[1:]), start=1):
        if sm:
            U[:, j] = v[idx]
            continue
        ok = np.isfinite(v)
        if np.count_nonzero(ok) < 2:
            raise LogError(f"{s.locs[0]}: signals.{nm}: fewer than 2 usable samples")
        if nm == "heading":   # an angle input: at the midpoint of each step interval
            mid = np.concatenate([[t[0]], (t[1:] + t[:-1]) / 2])
            col = _interp_at(s.t[ok], v[ok], mid, sync["max_interp_span"], angle=True)
            # sample 0 only initialises the estimator: its input is not used
            col[0] = col[0] if np.isfinite(col[0]) else (col[1] if col.size > 1 else 0.0)
            bad = ~np.isfinite(col)
        else:                  # a speed: its average over each step interval
            col, cov = _interval_average(s.t[ok], v[ok], t)
            cov[0] = True
            bad = ~cov
        if np.any(bad[1:]):
            k = int(np.flatnonzero(bad[1:])[0]) + 1
            raise LogError(f"{locs[k]}: signals.{nm} has no samples around this step (t = {t[k]:.3f} s after "
                           f"the first step); its samples span {s.t[ok][0]:.3f} to {s.t[ok][-1]:.3f} s")
        U[:, j] = col
        notes.append(f"signals.{nm} is on another clock/stream than signals.{step_name}: resampled to its steps "
                     + ("(interval midpoints, linear)" if nm == "heading" else "(average over each step interval)"))
    counts.append((f"{step_name} samples read", step.n))

    # -- measurements ----------------------------------------------------------------------------
    K = t.size
    Z = np.full((K, model.nz), np.nan)
    M = np.zeros((K, model.nz))
    max_attach = sync["max_attach"] if sync["max_attach"] is not None else period
    origin = None
    geo = [s for s in series.values() if s.spec.kind == "position" and s.spec.geodetic]
    if geo:
        first = geo[0] if not skid else series["antenna_1"]
        okf = np.all(np.isfinite(first.values[:, :2]), axis=1)
        if not np.any(okf):
            raise LogError(f"{first.locs[0]}: signals.{first.spec.name}: no valid fix (every lat/lon is NaN)")
        i0 = int(np.argmax(okf))
        alt0 = first.values[i0, 2] if "alt" in first.spec.components and np.isfinite(first.values[i0, 2]) else 0.0
        origin = (first.values[i0, 0], first.values[i0, 1], alt0)
        notes.append(f"lat/lon converted to a local ENU tangent plane (x east, y north, m) about the first fix "
                     f"({origin[0]:.8f}, {origin[1]:.8f}, {origin[2]:.2f} m) at {first.locs[i0]}")

    def xy(s: Series) -> np.ndarray:
        if not s.spec.geodetic:
            out = np.full((s.n, 2), np.nan)
            out[:, 0] = s.values[:, 0]
            if s.values.shape[1] > 1:
                out[:, 1] = s.values[:, 1]
            return out
        alt = s.values[:, 2] if "alt" in s.spec.components else np.full(s.n, origin[2])
        alt = np.where(np.isfinite(alt), alt, origin[2])
        enu = geodetic_to_enu(s.values[:, 0], s.values[:, 1], alt, *origin)
        return enu[:, :2]

    groups = []   # (label, series for locations, tau, values (n, c), z columns, angle columns)
    channels: dict[str, tuple[str, ...]] = {n: (m,) for n, m in zip(in_names, model.inputs)}
    if skid:
        a1 = series["antenna_1"]
        p1 = xy(a1)
        b1 = vehicle.antennas["antenna_1"]
        for name, pa in (("antenna_1", p1),):
            held = held_samples(pa)
            if np.any(held):
                pa[held] = np.nan
                counts.append((f"{name} records rejected: held (the previous fix repeated, no new fix)",
                               int(held.sum())))
                notes.append(f"{int(held.sum())} {name} record(s) repeat the previous fix exactly: no new fix, "
                             f"their steps masked: " + ", ".join(a1.locs[i] for i in np.flatnonzero(held)[:5])
                             + (" ..." if held.sum() > 5 else ""))
        if "antenna_2" in series:
            a2 = series["antenna_2"]
            p2 = xy(a2)
            held = held_samples(p2)
            if np.any(held):   # a held value is no new fix: antenna 2 is interpolated between its own fixes
                p2[held] = np.nan
                counts.append(("antenna_2 records held (the previous fix repeated, no new fix)", int(held.sum())))
                notes.append(f"{int(held.sum())} antenna_2 record(s) repeat the previous fix exactly: no new fix; "
                             f"antenna_2 interpolated between its own fixes (max_interp_span = "
                             f"{sync['max_interp_span']:g} s): " + ", ".join(a2.locs[i] for i in np.flatnonzero(held)[:5])
                             + (" ..." if held.sum() > 5 else ""))
            fresh = np.all(np.isfinite(p2), axis=1)
            if np.array_equal(a2.t, a1.t):
                both = fresh & np.all(np.isfinite(p1), axis=1)
                if np.any(both):
                    # the tuning's X std is antenna_std / sqrt 2: the distance's std is sqrt 2 antenna_std
                    note = check_antenna_distance(np.linalg.norm(p2[both] - p1[both], axis=1),
                                                  math.dist(b1, vehicle.antennas["antenna_2"]),
                                                  2 * vehicle.tuning.meas_std[0],
                                                  a2.locs[int(np.flatnonzero(both)[0])],
                                                  vehicle.where("vehicle", "antenna_2"))
                    if note:
                        notes.append(note)
            else:   # its own timestamps: antenna 1 (the faster) interpolated to antenna 2's fixes
                ok1 = np.all(np.isfinite(p1), axis=1)
                p1_at2 = np.column_stack([_interp_at(a1.t[ok1], p1[ok1, c], a2.t, sync["max_interp_span"])
                                          for c in (0, 1)])
                both = fresh & np.all(np.isfinite(p1_at2), axis=1)
                if np.any(both):
                    note = check_antenna_distance(np.linalg.norm(p2[both] - p1_at2[both], axis=1),
                                                  math.dist(b1, vehicle.antennas["antenna_2"]),
                                                  2 * vehicle.tuning.meas_std[0],
                                                  a2.locs[int(np.flatnonzero(both)[0])],
                                                  vehicle.where("vehicle", "antenna_2"))
                    if note:
                        notes.append(note)
            if np.any(held) or not np.array_equal(a2.t, a1.t):
                ok2 = np.all(np.isfinite(p2), axis=1)
                span = sync["max_interp_span"]
                if np.any(held):   # between an antenna's own fixes, at its own (slower) rate
                    span = max(span, 2 * _median_period(a2.t[ok2]))
                p2 = np.column_stack([_interp_at(a2.t[ok2], p2[ok2, c], a1.t, span) for c in (0, 1)])
                if not np.array_equal(a2.t, a1.t):
                    notes.append("signals.antenna_2 has other timestamps than antenna_1: interpolated to antenna_1's")
            X, Y, phi = pose_from_antennas(p1, p2, b1, vehicle.antennas["antenna_2"])
        else:
            hs = series["heading"]
            hv = _heading_si(hs)
            if np.array_equal(hs.t, a1.t):
                phi = hv
            else:
                okh = np.isfinite(hv)
                phi = _interp_at(hs.t[okh], hv[okh], a1.t, sync["max_interp_span"], angle=True)
                notes.append("signals.heading has other timestamps than antenna_1: interpolated to antenna_1's")
            c, s_ = np.cos(phi), np.sin(phi)
            X = p1[:, 0] - (c * b1[0] - s_ * b1[1])
            Y = p1[:, 1] - (s_ * b1[0] + c * b1[1])
        groups.append(("GNSS pose", a1, np.column_stack([X, Y, phi]), [0, 1, 2], [2]))
        channels["antenna_1"] = ("X", "Y") + (("phi",) if "antenna_2" in series else ())
        channels["antenna_2" if "antenna_2" in series else "heading"] = ("phi",) + \
            (("X", "Y") if "antenna_2" in series else ())
        if "yaw_rate" in series and series["yaw_rate"].spec.use == "estimators":   # the gyro, at its own rate
            ys = series["yaw_rate"]
            groups.append(("yaw rate", ys, si(ys)[:, None], [model.measurements.index("yaw_rate")], []))
            channels["yaw_rate"] = ("yaw_rate",)
        gs = series.get("ground_speed")
        if gs is not None and gs.spec.use == "estimators":   # GNSS (Doppler) velocity, east and north
            f = UNITS["ground_speed"][gs.spec.unit] * gs.spec.scale
            groups.append(("GNSS velocity", gs, gs.values[:, :2] * f,
                           [model.measurements.index("v_e"), model.measurements.index("v_n")], []))
            channels["ground_speed"] = ("v_e", "v_n")
    else:
        ps = series["position"]
        p = xy(ps)
        cols = [0, 1] if "y" in ps.spec.components or ps.spec.geodetic else [0]
        groups.append(("position", ps, p[:, cols], cols, []))
        wa = series["wheel_angle"]
        groups.append(("wheel angle", wa, (si(wa))[:, None], [2], []))
        channels["position"] = ("X", "Y") if len(cols) == 2 else ("X",)
        channels["wheel_angle"] = ("theta",)

    for label, s, vals, zcols, acols in groups:
        ok = np.all(np.isfinite(vals), axis=1)
        n_bad = int(np.count_nonzero(~ok))
        counts.append((f"{label} samples read", s.n))
        if n_bad:
            bad = np.flatnonzero(~ok)
            counts.append((f"{label} samples rejected: NaN or no fix", n_bad))
            notes.append(f"{n_bad} {label} sample(s) with NaN (or no fix) rejected, their steps masked: "
                         + ", ".join(s.locs[b] for b in bad[:5]) + (" ..." if n_bad > 5 else ""))
        if not np.any(ok):
            raise LogError(f"{s.locs[0]}: signals.{s.spec.name}: no valid {label} sample (all NaN)")
        tau = s.t[ok]
        fix_period = _median_period(tau)
        if tau.size > 2:
            g = np.diff(tau)
            gaps = np.flatnonzero(g > 2.5 * fix_period)
            if gaps.size:
                okl = s.locs[np.flatnonzero(ok)]
                counts.append((f"{label} gaps > 2.5 periods ({fix_period * 1e3:.0f} ms)", int(gaps.size)))
                notes.append(f"{gaps.size} {label} gap(s) longer than 2.5 periods, longest {g[gaps].max():.3f} s "
                             f"(steps without a fix are masked): " + ", ".join(okl[i + 1] for i in gaps[:5])
                             + (" ..." if gaps.size > 5 else ""))
        Zg, step_of, c = attach(t, tau, vals[ok], [zcols.index(a) for a in acols], sync["alignment"],
                                max_attach, sync["max_interp_span"])
        for jj, zc in enumerate(zcols):
            Z[:, zc] = Zg[:, jj]
            M[:, zc] = np.isfinite(Zg[:, jj]).astype(float)
        attached = int(np.count_nonzero(step_of >= 0))
        counts.append((f"{label} samples attached to a step", attached))
        counts.append((f"{label}: at the step time exactly", c["exact"]))
        if sync["alignment"] == "interpolate":
            counts.append((f"{label}: interpolated to the step time", c["interpolated"]))
            counts.append((f"{label}: used as is (no neighbour within max_interp_span)", c["raw"]))
        else:
            counts.append((f"{label}: used as is at the nearest step", c["raw"]))
        if c["outside"]:
            counts.append((f"{label} samples rejected: no step within max_attach = {max_attach * 1e3:.1f} ms", c["outside"]))
            notes.append(f"{c['outside']} {label} sample(s) with no wheel step within {max_attach * 1e3:.1f} ms "
                         f"(outside the wheel log's time span, or in a wheel gap) rejected")
        if c["superseded"]:
            counts.append((f"{label} samples rejected: another sample nearer the same step", c["superseded"]))
            notes.append(f"{c['superseded']} {label} sample(s) rejected: another one is nearer the same step")

    # -- the GNSS fix time against the wheel clock (after the declared time_offset) ---------------
    v_wheel = model.spec.r * 0.5 * (U[:, 0] + U[:, 1]) if skid else U[:, 0]
    gnss_speeds = []
    pos = series["antenna_1" if skid else "position"]
    pxy = xy(pos)
    if pxy.shape[1] == 2:
        okp = np.all(np.isfinite(pxy), axis=1) & ~held_samples(pxy)
        tp, pp = pos.t[okp], pxy[okp]
        b = GNSS_LAG_BASELINE
        if tp.size > b + 1:  # the speed over b fixes, at their midpoint, signed as the wheels'
            vp = np.linalg.norm(pp[b:] - pp[:-b], axis=1) / (tp[b:] - tp[:-b])
            tm = 0.5 * (tp[b:] + tp[:-b])
            gnss_speeds.append((f"signals.{pos.spec.name}", tm, vp * np.sign(np.interp(tm, t, v_wheel))))
    gs = series.get("ground_speed")
    if gs is not None and gs.values.shape[1] >= 2:
        f = UNITS["ground_speed"][gs.spec.unit] * gs.spec.scale
        gnss_speeds.append(("signals.ground_speed", gs.t, np.linalg.norm(gs.values[:, :2], axis=1) * f
                            * np.sign(np.interp(gs.t, t, v_wheel))))
    for label, tg, vg in gnss_speeds:
        centres, lags = gnss_clock_lag(t, v_wheel, tg, vg)
        if lags.size:
            counts.append((f"{label}: lag behind the wheel clock, median ms", round(float(np.median(lags)) * 1e3, 1)))
        note = check_gnss_clock(label, centres, lags, vehicle.where(label, "time_offset"))
        if note:
            notes.append(note)

    # -- reference slip from a ground speed -------------------------------------------------------
    reference = {}
    if skid and "ground_speed" in series:
        gs = series["ground_speed"]
        f = UNITS["ground_speed"][gs.spec.unit] * gs.spec.scale
        span = sync["max_interp_span"]
        counts.append(("ground speed samples read", gs.n))
        if "x" in gs.spec.components:
            # velocity components: the longitudinal speed is their projection on the measured heading
            okg = np.all(np.isfinite(gs.values), axis=1)
            vx = _interp_at(gs.t[okg], gs.values[okg, 0] * f, t, span)
            vy = _interp_at(gs.t[okg], gs.values[okg, 1] * f, t, span)
            pose = groups[0]
            okp = np.all(np.isfinite(pose[2]), axis=1)
            phi_t = _interp_at(pose[1].t[okp], pose[2][okp, 2], t, span, angle=True)
            vt = vx * np.cos(phi_t) + vy * np.sin(phi_t)
        else:
            v = gs.values[:, 0] * f
            okg = np.isfinite(v)
            vt = _interp_at(gs.t[okg], v[okg], t, span)
        if np.count_nonzero(~okg):
            counts.append(("ground speed samples rejected: NaN", int(np.count_nonzero(~okg))))
        yaw = np.zeros_like(t)
        if "yaw_rate" in series:
            ys = series["yaw_rate"]
            yv = ys.values[:, 0] * UNITS["yaw_rate"][ys.spec.unit] * ys.spec.scale
            oky = np.isfinite(yv)
            counts.append(("yaw rate samples read", ys.n))
            yaw = _interp_at(ys.t[oky], yv[oky], t, span)
        half = model.spec.b / 2
        for j, (st, side) in enumerate((("i_l", -1.0), ("i_r", 1.0))):
            w = U[:, j]
            v_side = vt + side * half * yaw
            moving = (np.abs(w) > model.spec.min_wheel_speed) & (model.spec.r * np.abs(w) >= REFERENCE_MIN_SPEED)
            reference[st] = np.where(moving & np.isfinite(v_side),
                                     1 - v_side / np.where(moving, model.spec.r * w, 1.0), np.nan)
    elif not skid and "wheel_speed" in series:
        ws = series["wheel_speed"]
        w = si(ws)
        okw = np.isfinite(w)
        counts.append(("wheel speed samples read", ws.n))
        wt = _interp_at(ws.t[okw], w[okw], t, sync["max_interp_span"])
        moving = (model.spec.r * np.abs(wt) >= REFERENCE_MIN_SPEED) & (np.abs(U[:, 0]) > model.spec.min_speed)
        reference["i"] = np.where(moving, 1 - U[:, 0] / np.where(moving, model.spec.r * wt, 1.0), np.nan)
    # -- start at the first step with a full measurement (the estimator initialises from it) ------
    # (every measured state: the initial state copies them; a gyro or velocity sample is not needed)
    init_cols = [zc for g in groups for zc in g[3] if model.measurements[zc] in model.states]
    full = np.all(M[:, init_cols] == 1, axis=1)
    if not np.any(full):
        spans = "; ".join(f"signals.{g[1].spec.name} {g[1].t[0]:.3f} to {g[1].t[-1]:.3f} s" for g in groups)
        raise LogError(f"{step.locs[0]}: no wheel step has every measurement ({', '.join(g[0] for g in groups)}) "
                       f"attached: signals.{step_name} spans {t[0]:.3f} to {t[-1]:.3f} s, {spans}: do the clocks "
                       f"overlap? (check time_offset in {vehicle.path})")
    k0 = int(np.argmax(full))
    if k0:
        notes.append(f"{k0} wheel step(s) before the first complete measurement skipped (the estimator starts "
                     f"from its first measurement), first kept step at {locs[k0]}")
    counts.append(("steps skipped before the first complete measurement", k0))
    t, U, Z, M, locs, times = t[k0:], U[k0:], Z[k0:], M[k0:], locs[k0:], times[k0:]
    reference = {k: v[k0:] for k, v in reference.items()}
    t0 = times[0]
    t = _rel_seconds(times, t0)
    t0 = Decimal(int(t0)).scaleb(-9)
    counts.insert(1, ("steps (estimator samples)", int(t.size)))
    counts.append(("steps with a measurement", int(np.count_nonzero(np.any(M == 1, axis=1)))))
    counts.append(("steps without a measurement (masked)", int(np.count_nonzero(~np.any(M == 1, axis=1)))))

    for name in series:
        channels.setdefault(name, ())
    return SampleStream(t=t, U=U, Z=Z, mask=M, t0=t0, reference=reference, counts=counts, notes=notes, locs=locs,
                        times=times, channels=channels)


def _heading_si(s: Series) -> np.ndarray:
    f = UNITS["heading"][s.spec.unit]
    h = s.values[:, 0] * (1.0 if f is None else f)
    if s.spec.frame == "compass":
        h = math.pi / 2 - h
    return np.arctan2(np.sin(h), np.cos(h))
