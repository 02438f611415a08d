"""Unscented Kalman filter with the slips as random-walk states (paper 001 sec. 4, its UKF).

One step is one pure CasADi SX Function, ``ukf_step``, with the signature of the EKF's
(:func:`slipest.models.ekf.ekf_step_function`), so the Python runner and the C runtime call it alike::

    (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)

A square-root UKF (van der Merwe and Wan, ICASSP 2001) on the scaled unscented transform (Julier, ACC
2002; the parametrisation of Wan and van der Merwe 2000 that FilterPy's ``MerweScaledSigmaPoints``
uses): additive process noise, sigma points redrawn for the update, angle means circular and
residuals wrapped, the gain rows of unobservable states zeroed with the covariance of that gain (the
UKF's Joseph form), every covariance factored from its square roots (every weight Wc_i >= 0,
checked by :func:`ut_weights`). The sums are formed about the centre point from differences (the
float build's accuracy). ``DEFAULT_ALPHA = 1/sqrt(2)``, beta = 2, kappa = 0: Julier and Uhlmann's
n + kappa = 3 for the six-state skid-steer.

The equations, how the sums are formed, and the choice of alpha: docs/estimators/ukf.md (the docs
site's "Estimators / UKF").
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .ekf import (GATE_OUTPUTS, KALMAN_INPUTS, KalmanRunner, group_nis, kalman_outputs, kalman_step_function,
                  kalman_step_symbols, process_sqrt, wrap_masked)
from .estimator import InputError, Tuning
from .health import HealthOptions
from .model import Model, wrap_angle
from .sxlinalg import chol_solve, lower, tria

#: Default sigma-point spread parameter: n + lambda = 3 for the six-state skid-steer (see module doc).
DEFAULT_ALPHA = 1.0 / math.sqrt(2.0)
DEFAULT_BETA = 2.0
DEFAULT_KAPPA = 0.0


def ut_weights(n: int, alpha: float, beta: float, kappa: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Scaled-UT weights (Wm, Wc), each of length 2n + 1, and c = n + lambda (the spread factor).

    InputError for a negative covariance weight (Wc_0 < 0, e.g. alpha < 0.518 with beta = 2, kappa = 0):
    the square-root update needs sqrt(Wc_i)."""
    for name, v in (("alpha", alpha), ("beta", beta), ("kappa", kappa)):
        if not (isinstance(v, (int, float, np.floating, np.integer)) and np.isfinite(v)):
            raise InputError(f"ukf: {name} must be a finite number, got {v!r}")
    if alpha <= 0:
        raise InputError(f"ukf: alpha must be > 0, got {alpha}")
    if n + kappa <= 0:
        raise InputError(f"ukf: n + kappa must be > 0 (n = {n}), got kappa = {kappa}")
    lam = alpha**2 * (n + kappa) - n
    c = n + lam
    wm = np.full(2 * n + 1, 0.5 / c)
    wc = wm.copy()
    wm[0] = lam / c
    wc[0] = lam / c + (1.0 - alpha**2 + beta)
    if wc[0] < 0:
        raise InputError(f"ukf: alpha = {alpha}, beta = {beta}, kappa = {kappa} give the centre point a negative "
                         f"covariance weight ({wc[0]:.3g}); the square-root UKF needs every weight >= 0 (with beta "
                         f"= 2, kappa = 0: alpha in [0.518, 1.93])")
    return wm, wc, float(c)


def _centred_mean(d: ca.SX, wm: np.ndarray, angle_mask) -> ca.SX:
    """Offset of the weighted mean of the points Y_0 + d_i from Y_0, given the columns d_i = Y_i - Y_0.

    The weights sum to 1, so mean_W(Y) = Y_0 + sum_i W_i d_i; angle rows take the circular mean about
    Y_0, atan2(sum_i W_i sin d_i, sum_i W_i cos d_i) (the circular mean of the Y_i rotated by -Y_0: the
    same angle, by rotation invariance). d_0 = 0 (structurally in the step), so W_0 drops out of the
    linear rows: no weight -1 times an absolute position.
    """
    w = ca.DM(wm)
    rows = []
    for j in range(d.shape[0]):
        if angle_mask[j]:
            rows.append(ca.atan2(ca.mtimes(ca.sin(d[j, :]), w), ca.mtimes(ca.cos(d[j, :]), w)))
        else:
            rows.append(ca.mtimes(d[j, :], w))
    return ca.vertcat(*rows)


def _centred_residuals(d: ca.SX, dm: ca.SX, angle_mask) -> ca.SX:
    """Columns Y_i - mean = d_i - dm, angle rows wrapped to (-pi, pi]."""
    D = d - ca.repmat(dm, 1, d.shape[1])
    return ca.vertcat(*[wrap_angle(D[j, :]) if angle_mask[j] else D[j, :] for j in range(D.shape[0])])


def _sigma_offsets(L: ca.SX, c: float) -> ca.SX:
    """Offsets [0, sqrt(c) L, -sqrt(c) L] (n x (2n + 1)) of the sigma points of P = L L^T."""
    A = math.sqrt(c) * L
    return ca.horzcat(ca.SX.zeros(L.shape[0], 1), A, -A)


def _ukf_transform(model: Model, alpha: float, beta: float, kappa: float, fit: bool = False):
    """The UKF step up to its innovation (module docstring): the step's inputs and
    (obs, x_p, L_p, piv_p, Sx, E, y, Wc, Wc_sqrt), shared by :func:`ukf_step_function` and
    :func:`ukf_gate_function`."""
    nx = model.nx
    wm, wc, c = ut_weights(nx, float(alpha), float(beta), float(kappa))
    N = 2 * nx + 1
    Wc = ca.diag(ca.DM(wc))
    Wc_sqrt = ca.diag(ca.DM(np.sqrt(wc)))
    amx, amz = model.angle_state_mask, model.angle_measurement_mask

    inputs = x, L_in, u, z, mask, dt, q, r, p = kalman_step_symbols(model)

    obs = model.observable(x, u, p)

    # predict: differences of the propagated points from Y_0 by differences of RK4 increments,
    # Y_i - Y_0 = D0_i + (inc_i - inc_0), never by subtracting two absolute positions
    D0 = _sigma_offsets(lower(L_in), c)  # reads L's lower triangle only
    inc = ca.horzcat(*[model.f_inc(x + D0[:, i], u, dt, p) for i in range(N)])
    d = D0 + (inc - ca.repmat(inc[:, 0], 1, N))
    dx = _centred_mean(d, wm, amx)
    x_p = wrap_masked(x + inc[:, 0] + dx, amx)  # Y_0 + dx; the angle rows wrapped like atan2's
    D = _centred_residuals(d, dx, amx)
    L_p, piv_p = tria(ca.horzcat(D @ Wc_sqrt, ca.diag(process_sqrt(q, obs, dt, fit))))

    # update, sigma points redrawn from (x_p, P_p); Z_i - Z_0 is s_i itself for a measurement that reads a
    # state as it is, else the difference of the two evaluated measurements
    Sx = _sigma_offsets(L_p, c)
    Z = ca.horzcat(*[model.h(x_p + Sx[:, i], u, p) for i in range(N)])
    ms = model.measured_state
    dZ = ca.vertcat(*[Sx[ms[j], :] if ms[j] >= 0 else Z[j, :] - Z[j, 0] for j in range(model.nz)])
    dz = _centred_mean(dZ, wm, amz)
    z_hat = Z[:, 0] + dz
    E = ca.diag(mask) @ _centred_residuals(dZ, dz, amz)
    z_safe = ca.if_else(mask > 0.5, z, 0)
    y = mask * wrap_masked(z_safe - z_hat, amz)
    return inputs, (obs, x_p, L_p, piv_p, Sx, E, y, Wc, Wc_sqrt)


def ukf_step_function(model: Model, alpha: float = DEFAULT_ALPHA, beta: float = DEFAULT_BETA,
                      kappa: float = DEFAULT_KAPPA, fit: bool = False) -> ca.Function:
    """The UKF step as one SX Function (equations in the module docstring); ``fit``: with the
    likelihood's outputs (:data:`~slipest.models.ekf.FIT_OUTPUTS`)."""
    inputs, (obs, x_p, L_p, piv_p, Sx, E, y, Wc, Wc_sqrt) = _ukf_transform(model, alpha, beta, kappa, fit)
    mask, r = inputs[4], inputs[7]
    R_sqrt = ca.diag(ca.sqrt(mask * r + (1 - mask)))
    C, piv_S = tria(ca.horzcat(E @ Wc_sqrt, R_sqrt))  # S = C C^T
    Pxz = Sx @ Wc @ E.T
    K = ca.diag(obs) @ chol_solve(C, Pxz.T).T
    x_new = wrap_masked(x_p + K @ y, model.angle_state_mask)
    L_new, piv_new = tria(ca.horzcat((Sx - K @ E) @ Wc_sqrt, K @ R_sqrt))
    return kalman_step_function("ukf_step", inputs, kalman_outputs(model, x_new, L_new, y, C, obs,
                                                                   [piv_p, piv_S, piv_new], fit))


def ukf_gate_function(model: Model, alpha: float = DEFAULT_ALPHA, beta: float = DEFAULT_BETA,
                      kappa: float = DEFAULT_KAPPA) -> ca.Function:
    """``ukf_gate(x, L, u, z, mask, dt, q, r, p) -> group_nis``: per measurement group the NIS of its
    present channels with the UKF step's own innovation y and S = sum_i Wc_i e_i e_i^T + R~
    (:func:`slipest.models.ekf.group_nis` with B = E diag(sqrt(Wc)); :mod:`slipest.models.health`)."""
    inputs, (_, _, _, _, _, E, y, _, Wc_sqrt) = _ukf_transform(model, alpha, beta, kappa)
    return ca.Function("ukf_gate", list(inputs), [group_nis(model, y, E @ Wc_sqrt, inputs[4], inputs[7])],
                       list(KALMAN_INPUTS), list(GATE_OUTPUTS))


def ukf_functions(model: Model) -> dict[str, ca.Function]:
    """The generated UKF Functions (default alpha, beta, kappa): the step and its gate."""
    return {"ukf_step": ukf_step_function(model), "ukf_gate": ukf_gate_function(model)}


class UKF(KalmanRunner):
    """UKF runner: holds (x, L) and calls :func:`ukf_step_function`'s Function.

    Same API, initial state keywords and status flags as :class:`slipest.models.ekf.EKF`; alpha, beta and kappa must give
    nonnegative covariance weights (:func:`ut_weights`).
    """

    name = "ukf"

    def __init__(self, model: Model, tuning: Tuning | None = None, alpha: float = DEFAULT_ALPHA,
                 beta: float = DEFAULT_BETA, kappa: float = DEFAULT_KAPPA, health: HealthOptions | None = None, *,
                 x0=None, P0=None, z0=None):
        self.alpha, self.beta, self.kappa = alpha, beta, kappa
        super().__init__(model, tuning, health, x0=x0, P0=P0, z0=z0)

    def _build_step_function(self) -> ca.Function:
        return ukf_step_function(self.model, self.alpha, self.beta, self.kappa)

    def _build_gate_function(self) -> ca.Function:
        return ukf_gate_function(self.model, self.alpha, self.beta, self.kappa)
