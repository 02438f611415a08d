"""Error metrics for the slip tables: RMSE and paper 000's per-slip-range "mean RMS error in %".

Paper 000 (Tables 1-2, Figs. 7, 10, 11) reports a "mean RMS error in %" per slip range without
defining it. Ours, per range, over the samples whose *true* slip lies in that range:

- ``rmse``         = sqrt(mean(e^2)), e = estimate - truth, in the units of the slip (absolute);
- ``relative_pct`` = 100 * sqrt(mean(e^2)) / mean(|truth|), the RMS error relative to the mean
  magnitude of the true value in that range (so 0.01 of error at a true slip of 0.05 is 20 %).

Every sample of the recording is counted, including the estimator's initial convergence: no
samples are skipped (a report wanting a warm-up can slice the arrays before calling). Samples whose
grouping value lies in no range (e.g. braking slip < 0, or above the last range) are not counted in
any row. A range is half-open, ``lo <= s < hi``, except that a value equal to the largest ``hi`` of
all ranges belongs to the range ending there (so 0.9 counts in 70-90 %).
"""

from __future__ import annotations

import numpy as np

__all__ = ["rmse", "relative_rms_pct", "slip_range_table", "range_index"]


def _pair(est, true) -> tuple[np.ndarray, np.ndarray]:
    e = np.asarray(est, dtype=float)
    t = np.asarray(true, dtype=float)
    if e.shape != t.shape:
        raise ValueError(f"estimate and truth must have the same shape, got {e.shape} and {t.shape}")
    if e.size == 0:
        raise ValueError("empty arrays: no samples to compare")
    return e, t


def _error(e: np.ndarray, t: np.ndarray, angle: bool) -> np.ndarray:
    d = e - t
    return np.arctan2(np.sin(d), np.cos(d)) if angle else d


def rmse(est, true, angle: bool = False) -> float:
    """Root mean square of ``est - true`` over all entries (any shape; same shape for both).

    ``angle=True`` wraps each difference to (-pi, pi] first (for headings). NaN propagates: an
    estimator that produced NaN gets a NaN score, not a silently better one.
    """
    e, t = _pair(est, true)
    return float(np.sqrt(np.mean(_error(e, t, angle) ** 2)))


def relative_rms_pct(est, true, angle: bool = False) -> float:
    """100 * RMS(est - true) / mean(|true|): the relative form of :func:`rmse` (NaN if the truth is all 0)."""
    e, t = _pair(est, true)
    denom = float(np.mean(np.abs(t)))
    err = float(np.sqrt(np.mean(_error(e, t, angle) ** 2)))
    return 100.0 * err / denom if denom > 0 else float("nan")


def range_index(values, ranges) -> np.ndarray:
    """Per value, the index of the range it lies in (rules in the module docstring), -1 if none."""
    v = np.asarray(values, dtype=float).reshape(-1)
    ranges = [(float(lo), float(hi)) for lo, hi in ranges]
    for lo, hi in ranges:
        if not hi > lo:
            raise ValueError(f"slip range ({lo}, {hi}): need lo < hi")
    idx = np.full(v.shape, -1, dtype=int)
    if not ranges:
        return idx
    top = max(hi for _, hi in ranges)
    for j, (lo, hi) in enumerate(ranges):
        inside = (v >= lo) & ((v < hi) | ((hi == top) & (v == hi))) & (idx == -1)
        idx[inside] = j
    return idx


def slip_range_table(true_slip, est_slip, ranges, group_by=None, angle: bool = False) -> list[dict]:
    """Paper 000's table: per slip range, the error of ``est_slip`` against ``true_slip``.

    Samples are grouped by the TRUE slip's range (``group_by`` overrides the grouping values, e.g.
    the true longitudinal slip when tabulating the slip-angle error by slip range as in Table 2).
    Returns one dict per range, in the order given::

        {"range": (lo, hi), "n": samples, "rmse": absolute RMSE, "relative_pct": 100*RMS(e)/mean(|true|)}

    A range without samples has ``n = 0`` and NaN errors.
    """
    e, t = _pair(est_slip, true_slip)
    e, t = e.reshape(-1), t.reshape(-1)
    g = t if group_by is None else np.asarray(group_by, dtype=float).reshape(-1)
    if g.shape != t.shape:
        raise ValueError(f"group_by must have one value per sample ({t.size}), got {g.size}")
    idx = range_index(g, ranges)
    rows = []
    for j, (lo, hi) in enumerate(ranges):
        sel = idx == j
        n = int(np.count_nonzero(sel))
        if n == 0:
            rows.append({"range": (float(lo), float(hi)), "n": 0, "rmse": float("nan"),
                         "relative_pct": float("nan")})
            continue
        rows.append({"range": (float(lo), float(hi)), "n": n, "rmse": rmse(e[sel], t[sel], angle),
                     "relative_pct": relative_rms_pct(e[sel], t[sel], angle)})
    return rows
