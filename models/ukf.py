"""Unscented Kalman filter with the slips as random-walk states (paper 001 sec. 4, its UKF).

One step is one pure CasADi SX Function, ``ukf_step``, with the signature of the EKF's
(:func:`slipest.models.ekf.ekf_step_function`), so the Python runner and the C runtime call it alike::

    (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)

A square-root UKF (van der Merwe and Wan, "The square-root unscented Kalman filter for state and
parameter estimation", ICASSP 2001): the state is (x, L), L the lower Cholesky factor of the
covariance, and every covariance is factored from its square roots by
:func:`slipest.models.sxlinalg.tria`, so it is positive semi-definite by construction in float and
double (see :mod:`slipest.models.ekf`); this needs every covariance weight Wc_i >= 0 (checked by
:func:`ut_weights`).

Equations (n = nx states, N = 2n + 1 sigma points, obs = ``model.observable(x, u, p)``):

Scaled unscented transform (Julier, "The scaled unscented transformation", ACC 2002; in the
parametrisation of Wan and van der Merwe, "The unscented Kalman filter for nonlinear estimation",
AS-SPCC 2000, and van der Merwe's thesis 2004, the one FilterPy's ``MerweScaledSigmaPoints`` uses)::

    lambda = alpha^2 (n + kappa) - n,       c = n + lambda = alpha^2 (n + kappa)
    Wm_0 = lambda / c,   Wc_0 = Wm_0 + (1 - alpha^2 + beta),   Wm_i = Wc_i = 1 / (2c)  (i = 1..2n)
    chi_0 = m,  chi_i = m + sqrt(c) L[:, i],  chi_(n+i) = m - sqrt(c) L[:, i],   P = L L^T

L is the filter's factor itself (no Cholesky factorisation, no inverse anywhere).

Predict (additive process noise, added after the transform as in the EKF)::

    Y_i  = f_disc(chi_i(x, P), u, dt) = x + D0_i + inc_i,   D0_i = chi_i - x,   inc_i = f_inc(x + D0_i, u, dt)
    x_p  = mean_W(Y)                                               (circular for angle states)
    P_p  = sum_i Wc_i d_i d_i^T + diag(q * obs) dt,   d_i = wrap(Y_i - x_p)
         = A A^T,  A = [d_i sqrt(Wc_i) .., diag(sqrt(q * obs * dt))],   L_p = tria(A)

Update, with sigma points redrawn from (x_p, P_p) so that the process noise reaches the measurement
statistics (the additive-noise UKF of Wan and van der Merwe, who give redrawing as the alternative to
augmenting the propagated points with +-sqrt(Q) ones; FilterPy redraws too)::

    s_i  = chi_i(x_p, P_p) - x_p                                    (the offsets +-sqrt(c) L_p[:, i])
    Z_i  = h(x_p + s_i, u),        z_hat = mean_W(Z)                (circular for angle measurements)
    e_i  = mask * wrap(Z_i - z_hat)
    S    = sum_i Wc_i e_i e_i^T + R~ = C C^T,  C = tria([e_i sqrt(Wc_i) .., R~^1/2]),
           R~ = diag(mask r + (1 - mask))                           (masked rows: decoupled unit rows)
    Pxz  = sum_i Wc_i s_i e_i^T
    K    = Pxz S^-1  by the solves with C, then diag(obs) K          (rows of unobservable states zeroed)
    y    = mask * wrap(z - z_hat)
    x+   = wrap(x_p + K y)
    P+   = P_p - K Pxz^T - Pxz K^T + K S K^T
         = sum_i Wc_i (s_i - K e_i)(s_i - K e_i)^T + K R~ K^T     (sum_i Wc_i s_i s_i^T = P_p exactly)
    L+   = tria([(s_i - K e_i) sqrt(Wc_i) .., K R~^1/2])
    nis  = y^T S^-1 y = ||C^-1 y||^2

How the sums are formed: about the centre point, from differences that never subtract two absolute
values. The weights sum to 1, so with the centre differences g_i = Y_i - Y_0 (g_0 = 0)::

    x_p = Y_0 + dx,   dx = sum_i Wm_i g_i             (angle rows: atan2(sum Wm_i sin g_i, sum Wm_i cos g_i),
                                                        the circular mean rotated by -Y_0; x_p wrapped)
    d_i = wrap(g_i - dx),   g_i = D0_i + (inc_i - inc_0)         (RK4 increments, Model.f_inc)

and the same for the measurements, with G_i = Z_i - Z_0 taken as s_i[k] itself for a measurement that
reads state k as it is (``Model.measured_state``: the skid-steer's X, Y, phi, the wheel's X, Y,
theta), else as the difference of the two evaluated measurements; z_hat = Z_0 + mean_W(G),
e_i = mask * wrap(G_i - mean_W(G)). In exact arithmetic this is the transform above (the circular mean
is rotation invariant); it is why the float build of the generated C is accurate. Written directly,
the Y_i are absolute positions (up to ~1 m in the float C's local frame, SLIP_LOCAL_ORIGIN, and the
heading up to pi), the mean has the weight Wm_0 = -1 on Y_0 (default alpha, kappa), and d_i = Y_i - x_p
is a sigma-sized difference of two such numbers: a relative error of ulp(|Y|) / std(Y) in every d_i.
Measured in the double run of p001_stop_and_go (10 s): 2^-23 |Y_0| / std(Y) has median 1.8e-4 (X),
8.8e-5 (Y), 3.1e-5 (phi), and up to 4.7e-4; the slips' rows 4e-7. The float C's largest slip error,
relative to the run's largest |slip|, went from 1.77e-4 to 3.3e-5 on stop-and-go (scripts/parity_c.py;
all five scenarios 7.0e-6 / 3.2e-5 / 1.77e-4 / 6.8e-5 / 3.1e-5 -> 2.0e-6 / 7.6e-6 / 3.3e-5 / 1.7e-5 /
7.2e-6), with fewer operations (skid-steer step 4,740 -> 4,361 instructions, single wheel 3,090 ->
2,805: g_0 = 0 and the measured-state rows drop out) and faster (double C, scripts/bench_c.py, old
and new run alternately: skid-steer 1,361 -> 1,211 ns median, single wheel 610 -> 540). The double results moved by rounding only
(states <= 5e-13, relative NIS <= 1e-11).

``P+`` is the covariance of ``x - x+`` for *any* gain K under the transform's statistical
linearisation (the UKF's counterpart of the EKF's Joseph form; for a linear model it is exactly the
Joseph form, since then Pxz = P_p H^T and S = H P_p H^T + R). For the optimal gain it reduces to the
familiar P_p - K S K^T; it is needed because the gain rows of held states are zeroed: such a state
keeps its estimate and its variance (row j of K is 0, so P+[j, j] = P_p[j, j]). With no process
noise on it either, a stopped wheel's slip is held: to rounding, since its predicted mean and
variance come out of the weighted sums of the transform (the EKF holds it bit for bit).

Masking exactly as the EKF: a masked measurement gives a zero residual column and a unit diagonal
entry of S decoupled from the rest, so its gain column is 0. A masked z entry is never read
(``if_else``), so a NaN there is harmless also when the Function is called directly.

Angles: ``mean_W`` of an angle entry is the weighted circular mean
``atan2(sum_i W_i sin a_i, sum_i W_i cos a_i)`` (as in FilterPy's documented ``x_mean_fn`` for
angles; Labbe, "Kalman and Bayesian Filters in Python", ch. 10); residuals of angle entries are
wrapped to (-pi, pi]. The redrawn offsets s_i are used as they are: they are the exact
"sigma point minus mean", equal to its wrapped form while the heading spread is below pi.

``min_pivot`` is the smallest pivot of the three factors of the step (L_p, C, L+): <= 0 (or NaN)
means one of them is not that of a positive definite matrix, and the runner rejects the step (state
kept). The slips are then projected onto the model's slip bounds, as in the EKF
(:func:`slipest.models.ekf.project_slips`): tan(alpha) has period pi, so without it the sideslip
could leave for +-pi/2 and settle near pi after a long outage, where the model cannot tell.

Choice of alpha (``DEFAULT_ALPHA = 1/sqrt(2)``, with beta = 2, kappa = 0). With kappa = 0 the sigma
points sit at +-alpha sqrt(n) standard deviations along each Cholesky direction and the weights
depend on alpha only: Wm_0 = 1 - 1/alpha^2, Wc_0 = 4 - 1/alpha^2 - alpha^2.

- alpha = 1e-3 (a common default) gives Wm_0 = -999999 and Wc_0 ~ -1e6 with spread 0.0024 sigma:
  the transform degenerates into a finite-difference linearisation (an EKF with a second-order mean
  correction, so an EKF-vs-UKF comparison would compare the EKF with itself), the means and
  covariances are differences of terms 1e6 times larger than the result (about 6 digits lost:
  harmless in double, fatal in the float build of the generated C), and the negative Wc_0 can make
  the covariances indefinite.
- with beta = 2, alpha in [0.518, 1.93] makes every Wc_i >= 0: then P_p, S and P+ are sums of
  outer products with nonnegative weights (plus Q, R), whose square roots the step factors; the
  square-root form needs it (:func:`ut_weights` rejects a negative weight), and the weights are
  O(1) (no cancellation in float).
- The spread should stay where the Gaussian has its mass and away from the models' singularities
  (1/(1 - i) at i = 1 in the single wheel's eq (5), tan(alpha) at pi/2) and from heading wrap-around.
  Julier and Uhlmann's rule n + kappa = 3 (sigma points at +-sqrt(3) sigma, matching the fourth
  moment of a Gaussian along each axis) is the usual choice; with kappa = 0 it is alpha = sqrt(3/n),
  i.e. 1/sqrt(2) for paper 001's six-state skid-steer model (1.58 sigma for the five-state wheel).
  Then Wm_0 = 1 - 2 = -1, Wc_0 = 1.5 > 0, Wm_i = Wc_i = 1/6 (n = 6): moderate weights, spread
  1.7 sigma. alpha = 1 (spread 2.45 sigma) would also keep the weights >= 0, but early on (slip
  std 0.3) it puts sigma points at i_hat +- 0.67, which reaches the wheel's singularity i = 1 from
  i_hat = 0.33 on; with 1/sqrt(2) that takes i_hat = 0.53.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .ekf import KalmanRunner, kalman_outputs, process_sqrt, kalman_step_function, kalman_step_symbols, wrap_masked
from .estimator import InputError, Tuning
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


def ukf_step_function(model: Model, alpha: float = DEFAULT_ALPHA, beta: float = DEFAULT_BETA,
                      kappa: float = DEFAULT_KAPPA, fit: bool = False) -> ca.Function:
    """The UKF step as one SX Function (equations in the module docstring); ``fit``: with the
    likelihood's outputs (:data:`~slipest.models.ekf.FIT_OUTPUTS`)."""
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
    R_sqrt = ca.diag(ca.sqrt(mask * r + (1 - mask)))
    C, piv_S = tria(ca.horzcat(E @ Wc_sqrt, R_sqrt))  # S = C C^T
    Pxz = Sx @ Wc @ E.T
    K = ca.diag(obs) @ chol_solve(C, Pxz.T).T
    z_safe = ca.if_else(mask > 0.5, z, 0)
    y = mask * wrap_masked(z_safe - z_hat, amz)
    x_new = wrap_masked(x_p + K @ y, amx)
    L_new, piv_new = tria(ca.horzcat((Sx - K @ E) @ Wc_sqrt, K @ R_sqrt))
    return kalman_step_function("ukf_step", inputs, kalman_outputs(model, x_new, L_new, y, C, obs,
                                                                   [piv_p, piv_S, piv_new], fit))


class UKF(KalmanRunner):
    """UKF runner: holds (x, L) and calls :func:`ukf_step_function`'s Function.

    Same API and status flags as :class:`slipest.models.ekf.EKF`; alpha, beta and kappa must give
    nonnegative covariance weights (:func:`ut_weights`).
    """

    name = "ukf"

    def __init__(self, model: Model, tuning: Tuning | None = None, alpha: float = DEFAULT_ALPHA,
                 beta: float = DEFAULT_BETA, kappa: float = DEFAULT_KAPPA):
        self.alpha, self.beta, self.kappa = alpha, beta, kappa
        super().__init__(model, tuning)

    def _build_step_function(self) -> ca.Function:
        return ukf_step_function(self.model, self.alpha, self.beta, self.kappa)
