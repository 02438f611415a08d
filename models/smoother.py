"""Offline estimates: the state at time t from the data before and after t.

- EKF: the extended Rauch-Tung-Striebel smoother (Rauch, Tung and Striebel 1965; Särkkä 2013,
  "Bayesian Filtering and Smoothing", sec. 9.1), backwards over the filter's estimates x_k, P_k::

      x_p = f_disc(x_k, u_{k+1}, dt),  F = d f_disc / dx (x_k),  P_p = F P_k F^T + diag(q obs dt)
      G   = P_k F^T P_p^-1
      x_s,k = x_k + G (x_s,k+1 - x_p),  P_s,k = P_k + G (P_s,k+1 - P_p) G^T

  (the filter's own prediction: the same RK4 step, Jacobian and process noise, none on a held state);
- UKF: the unscented RTS smoother (Särkkä 2008, "Unscented Rauch-Tung-Striebel smoother", IEEE TAC
  53(3), eqs (13)-(14); Särkkä 2013 sec. 9.3): the sigma points of (x_k, P_k) with the UKF's own weights
  propagated by f_disc, ``P_p = sum Wc (Y_i - x_p)(Y_i - x_p)^T + Q``, the cross covariance
  ``C = sum Wc (X_i - x_k)(Y_i - x_p)^T`` and ``G = C P_p^-1``, then as above;
- MHE: fixed-lag, the state ``lag`` samples behind the newest in each window solution (x_{k-lag|k}); the
  last ``lag`` samples from the last window; no covariance.

Angle states are wrapped in every difference; the slips are projected onto their bounds as the
filters project them. A step the filter rejected (it kept its state) is skipped: the chain runs over
the accepted steps, with the interval since the last accepted one.
"""

from __future__ import annotations

import math

import numpy as np

from .model import Model, wrap_angle


def _wrap(v: np.ndarray, angle_mask) -> np.ndarray:
    v = np.array(v, dtype=float, copy=True)
    v[angle_mask] = wrap_angle(v[angle_mask])
    return v


def _project(model: Model, x: np.ndarray) -> np.ndarray:
    lo, hi = model.slip_bounds()
    return np.clip(x, lo, hi)


def _gain(P_k: np.ndarray, cross: np.ndarray, P_p: np.ndarray) -> np.ndarray:
    """G = cross P_p^-1 (P_p symmetric positive definite: a Cholesky solve, no inverse)."""
    c = np.linalg.cholesky((P_p + P_p.T) / 2)
    return np.linalg.solve(c.T, np.linalg.solve(c, cross.T)).T


def rts(model: Model, x: np.ndarray, P: np.ndarray, t: np.ndarray, U: np.ndarray, q: np.ndarray,
        accepted: np.ndarray | None = None, sigma_points=None) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed (x_s (K, nx), P_s (K, nx, nx)) from the filtered x (K, nx), P (K, nx, nx) of a run over
    (t, U) with process variances q; ``sigma_points``: None (EKF, the extended RTS) or the UKF's
    ``(wm, wc, c)`` (:func:`slipest.models.ukf.ut_weights`; the unscented RTS)."""
    K = x.shape[0]
    acc = np.ones(K, dtype=bool) if accepted is None else np.asarray(accepted, dtype=bool).copy()
    acc[0] = True
    idx = np.flatnonzero(acc)
    am = model.angle_state_mask
    xs, Ps = x.copy(), P.copy()
    p = model.p
    for a, b in zip(idx[-2::-1], idx[:0:-1]):     # a: this accepted step, b: the next accepted one
        dt = float(t[b] - t[a])
        u = U[b]
        obs = np.asarray(model.observable(x[a], u, p)).reshape(-1)
        Q = np.diag(q * obs * dt)
        if sigma_points is None:
            F = np.asarray(model.F(x[a], u, dt, p))
            x_p = np.asarray(model.f_disc(x[a], u, dt, p)).reshape(-1)
            P_p = F @ P[a] @ F.T + Q
            cross = P[a] @ F.T
        else:
            wm, wc, c = sigma_points
            L = np.linalg.cholesky((P[a] + P[a].T) / 2)
            D = np.hstack([np.zeros((model.nx, 1)), math.sqrt(c) * L, -math.sqrt(c) * L])
            inc = np.hstack([np.asarray(model.f_inc(x[a] + D[:, i], u, dt, p)) for i in range(D.shape[1])])
            d = D + (inc - inc[:, :1])                   # Y_i - Y_0, as the UKF forms them
            dm = d @ wm
            dm[am] = np.arctan2(np.sin(d[am]) @ wm, np.cos(d[am]) @ wm)
            x_p = _wrap(x[a] + inc[:, 0] + dm, am)
            R = d - dm[:, None]
            R[am] = wrap_angle(R[am])
            P_p = (R * wc) @ R.T + Q
            cross = (D * wc) @ R.T
        G = _gain(P[a], cross, P_p)
        dx = _wrap(xs[b] - x_p, am)
        xs[a] = _project(model, _wrap(x[a] + G @ dx, am))
        Pa = P[a] + G @ (Ps[b] - P_p) @ G.T
        Ps[a] = (Pa + Pa.T) / 2
    for k in range(1, K):       # a rejected step: the filter kept its state, the smoother its estimate
        if not acc[k]:
            xs[k], Ps[k] = xs[k - 1], Ps[k - 1]
    return xs, Ps


def fixed_lag(windows: list, x_causal: np.ndarray, lag: int) -> np.ndarray:
    """The MHE's fixed-lag estimate (K, nx): x_{k|k+lag}, the node ``lag`` samples behind the newest of the
    window solved at step k + lag (``windows[k]``: (X (nx, N+1), newest node, converged) after step k, None
    where the step was rejected); the causal estimate where that window did not converge or holds no such
    node, the last window's nodes for the last ``lag`` steps."""
    K = x_causal.shape[0]
    out = x_causal.copy()
    for k in range(K):
        j = min(k + lag, K - 1)
        w = windows[j]
        if w is None:
            continue
        X, newest, converged = w
        node = newest - (j - k)
        if converged and 0 <= node <= newest:
            out[k] = X[:, node]
    return out
