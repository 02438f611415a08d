"""Extended Kalman filter with the slips as random-walk states (paper 000's EKF peer, paper 001 sec. 4).

One step is one pure CasADi SX Function, ``ekf_step``::

    (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)

(``p``: the model's parameter vector, :attr:`slipest.models.model.Model.p`.)

A square-root filter: the state is (x, L) with L the lower Cholesky factor of the covariance,
P = L L^T (the input's upper triangle is not read). Every factor is computed by
:func:`slipest.models.sxlinalg.tria` (L with L L^T = G G^T for a compound G), whose pivots are sums
of squares: the covariance the filter carries is L L^T itself, positive semi-definite by definition in
float and double alike, and definite when every pivot is > 0, which the runners require of a step.
(The previous form, P_p - max(obs_i, obs_j) M with M = K S K^T, took 1,335 SX operations for the
skid-steer step instead of 2,359, but is a difference of two large matrices: after long GNSS outages
or a huge wheel speed it produced accepted covariances with negative variances, after which every fix
was rejected: 430,044 of 10^6 steps of the float C in scripts/outage_runs.py.)

- predict: x_p = f_disc(x, u, dt) (RK4), with F the exact Jacobian
  P_p = F P F^T + diag(q * obs) dt = A A^T for A = [F L, diag(sqrt(q * obs * dt))], L_p = tria(A);
  process noise is not added to a state that is unobservable now (``observable`` 0), so a held slip
  keeps its estimate and its variance;
- update: y = mask * (z - h(x_p)) (angle measurements wrapped; a masked z entry is not read, so a
  NaN there is harmless also when the Function is called directly), H_m = diag(mask) H, W = H_m L_p,
  R~ = diag(mask r + (1 - mask)) (a masked row is a decoupled unit row, so it contributes nothing),
  S = H_m P_p H_m^T + R~ = C C^T with C = tria([R~^1/2, W]) (the innovation covariance factored from
  its square roots, never formed), the optimal gain K = P_p H_m^T S^-1 = L_p (C^-T C^-1 W)^T with its
  rows zeroed for unobservable states (K' = D K, D = diag(obs)), x = x_p + K' y (angle states wrapped);
- covariance of that gain, the Joseph form P = (I - K' H_m) P_p (I - K' H_m)^T + K' R~ K'^T (valid for
  any gain) as a square root: P = G G^T with G = [L_p - K' W, K' R~^1/2], L_next = tria(G). A held
  state's row of G is its row of L_p (its gain row is 0), so its variance stays P_p's (to the rounding
  of the re-triangularisation, a few units in the last place per step) while its cross-covariances
  get the update: the Schmidt-Kalman ("consider") update of the held states;
- P_next = L_next L_next^T (its lower triangle mirrored, :func:`slipest.models.sxlinalg.sym_lower`:
  exactly symmetric), for the caller; the runners carry L_next;
- the slips are kept in their physical range, the model's slip bounds (the MHE's constraints):
  after the update each one is projected onto its interval (estimate projection with the identity
  weight, Simon 2010, "Kalman filtering with state constraints: a survey of linear and nonlinear
  algorithms", sec. 2.4): the other states are not moved and L is not changed (the projected
  covariance would be singular);
- nis = y^T S^-1 y = ||C^-1 y||^2 (normalised innovation squared), min_pivot = the smallest pivot of
  the three factors (L_p, C, L_next): <= 0 (or NaN) and the step is rejected.

The Python runner is :class:`KalmanRunner` (shared with the UKF of :mod:`slipest.models.ukf`, which
differs only in its step Function); :class:`EKF` is that runner with this Function.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .estimator import (BufferedFunction, Estimator, InputError, StepResult, Status, Tuning, checked_covariance,
                        default_tuning)
from .model import Model, wrap_angle
from .sxlinalg import chol_solve, lower, smallest, solve_lower, sym_lower, tria


def wrap_masked(v: ca.SX, angle_mask) -> ca.SX:
    """Wrap the entries of v flagged in angle_mask to (-pi, pi]."""
    return ca.vertcat(*[wrap_angle(v[j]) if angle_mask[j] else v[j] for j in range(v.numel())])


KALMAN_INPUTS = ("x", "L", "u", "z", "mask", "dt", "q", "r", "p")
KALMAN_OUTPUTS = ("x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot")
#: What a step Function built with ``fit=True`` adds (for the innovation likelihood of
#: :mod:`slipest.models.likelihood`; the shipped steps and the generated C do not have them).
FIT_OUTPUTS = ("log_det_S", "S_diag")


def kalman_step_symbols(model: Model) -> tuple[ca.SX, ...]:
    """The inputs of every Kalman step Function, in :data:`KALMAN_INPUTS` order."""
    nx, nu, nz = model.nx, model.nu, model.nz
    return (ca.SX.sym("x", nx), ca.SX.sym("L", nx, nx), ca.SX.sym("u", nu), ca.SX.sym("z", nz),
            ca.SX.sym("mask", nz), ca.SX.sym("dt"), ca.SX.sym("q", nx), ca.SX.sym("r", nz),
            ca.SX.sym("p", model.n_p))


def kalman_step_function(name: str, inputs, outputs) -> ca.Function:
    """A Kalman step Function with the shared signature (the C runtime calls EKF and UKF alike), and
    the :data:`FIT_OUTPUTS` after it when ``outputs`` has them."""
    names = list(KALMAN_OUTPUTS) + list(FIT_OUTPUTS)[:len(outputs) - len(KALMAN_OUTPUTS)]
    return ca.Function(name, list(inputs), list(outputs), list(KALMAN_INPUTS), names)


def process_sqrt(q, obs, dt, fit: bool = False) -> ca.SX:
    """sqrt(q obs dt): the process noise's square root, 0 for a held state. With ``fit`` (the likelihood's
    step, differentiated in q) as sqrt(q dt) obs, the same value for obs in {0, 1}, whose derivative in q is
    0 and not 0 * inf = NaN where obs = 0."""
    return ca.sqrt(q * dt) * obs if fit else ca.sqrt(q * obs * dt)


def project_slips(model: Model, x: ca.SX) -> ca.SX:
    """x with every slip projected onto the model's slip bounds (states without bounds unchanged)."""
    lo, hi = model.slip_bounds()
    return ca.vertcat(*[ca.fmin(ca.fmax(x[i], lo[i]), hi[i]) if np.isfinite(lo[i]) or np.isfinite(hi[i]) else x[i]
                        for i in range(model.nx)])


def kalman_outputs(model: Model, x_new, L_new, y, S_chol, obs, pivots, fit: bool = False) -> list:
    """The outputs every Kalman step ends with, from its estimate before the slips' projection, its
    new factor and its innovation and innovation factor (:data:`KALMAN_OUTPUTS` order); with ``fit``
    also log det S = 2 sum log diag(C) (a masked row's pivot is 1) and diag(S) (:data:`FIT_OUTPUTS`)."""
    w = solve_lower(S_chol, y)
    out = [project_slips(model, x_new), L_new, sym_lower(L_new @ L_new.T), y, ca.dot(w, w), obs, smallest(pivots)]
    if fit:
        out += [2 * ca.sum1(ca.log(ca.diag(S_chol))), ca.sum2(S_chol * S_chol)]
    return out


def ekf_step_function(model: Model, fit: bool = False) -> ca.Function:
    inputs = x, L_in, u, z, mask, dt, q, r, p = kalman_step_symbols(model)

    obs = model.observable(x, u, p)
    x_p = model.f_disc(x, u, dt, p)
    F = model.F(x, u, dt, p)
    L_p, piv_p = tria(ca.horzcat(F @ lower(L_in), ca.diag(process_sqrt(q, obs, dt, fit))))

    z_safe = ca.if_else(mask > 0.5, z, 0)  # a masked entry is never read: NaN there is harmless
    y = mask * wrap_masked(z_safe - model.h(x_p, u, p), model.angle_measurement_mask)
    W = ca.diag(mask) @ model.H(x_p, u, p) @ L_p
    R_sqrt = ca.diag(ca.sqrt(mask * r + (1 - mask)))
    C, piv_S = tria(ca.horzcat(R_sqrt, W))  # S = C C^T
    K = ca.diag(obs) @ L_p @ chol_solve(C, W).T  # P_p H^T S^-1, rows of held states zeroed
    x_new = wrap_masked(x_p + K @ y, model.angle_state_mask)
    L_new, piv_new = tria(ca.horzcat(L_p - K @ W, K @ R_sqrt))  # Joseph form, square root
    return kalman_step_function("ekf_step", inputs, kalman_outputs(model, x_new, L_new, y, C, obs,
                                                                   [piv_p, piv_S, piv_new], fit))


class KalmanRunner(Estimator):
    """Runner shared by the Kalman filters (EKF, UKF): holds (x, L) and calls a step Function.

    The step Function has the signature of :func:`ekf_step_function`::

        (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)

    and subclasses only say how to build it (``_build_step_function``). ``L`` is the lower Cholesky
    factor of the covariance ``P`` (both attributes; the factor is the state). A step whose
    ``min_pivot <= 0`` (a factor it computes is not that of a positive definite matrix) or whose
    outputs (NIS included) are not finite raises FloatingPointError and keeps the state.
    """

    name = "kalman"

    def __init__(self, model: Model, tuning: Tuning | None = None):
        super().__init__(model)
        self.tuning = (tuning or default_tuning(model)).check(model)
        if np.any(np.asarray(self.tuning.init_std, dtype=float) <= 0):
            raise InputError(f"{self.name}: tuning.init_std must be > 0 for every state (the covariance is "
                             f"carried as a Cholesky factor: P0 must be positive definite), got "
                             f"{list(self.tuning.init_std)}")
        self._L0 = checked_covariance(self.tuning.p0, model.nx, "tuning P0")[1]
        self.step_function = self._build_step_function()
        self._call = BufferedFunction(self.step_function)
        self.x = None
        self.L = None
        self.P = None

    def _build_step_function(self) -> ca.Function:
        raise NotImplementedError

    def _reset(self, x0):
        self.x = x0.copy()
        self.P, self.L = self.tuning.p0.copy(), self._L0.copy()

    def reset(self, x0=None, z0=None, P0=None):
        """As :meth:`Estimator.reset`, optionally with an initial covariance P0 (default tuning.p0):
        finite, symmetric and positive definite (its Cholesky factor, the filter's state, is computed
        as the C runtime does; no tolerance).

        Everything is checked before anything changes: a rejected reset leaves the state as it was.
        """
        if P0 is not None:
            P0, L0 = checked_covariance(P0, self.model.nx, "P0")
        super().reset(x0=x0, z0=z0)
        if P0 is not None:
            self.P, self.L = P0, L0

    def state_estimate(self):
        return self.x.copy()

    def _step(self, u, z, dt, mask):
        n = self.model.nx
        x_new, L_new, P_new, innov, nis, obs, min_pivot = self._call(self.x, self.L, u, z, mask, dt, self.tuning.q,
                                                                     self.tuning.r, self.model.p)
        if not min_pivot.item() > 0:
            raise FloatingPointError(f"{self.name}: a covariance of the step is not positive definite "
                                     f"(min_pivot {min_pivot.item():.3g}); state kept")
        if not (np.all(np.isfinite(L_new)) and np.all(np.isfinite(P_new)) and np.isfinite(nis.item())):
            raise FloatingPointError(f"{self.name}: the step's covariance or NIS is not finite; state kept")
        L_new = L_new.reshape(n, n, order="F")
        P_new = P_new.reshape(n, n, order="F")
        status = Status.OK
        if np.any(obs.reshape(-1)[self.model.slip_index] == 0):
            status |= Status.SLIP_HELD
        if not np.any(mask):
            status |= Status.NO_MEASUREMENT

        def commit():
            self.x, self.L, self.P = x_new, L_new, P_new

        info = {"innovation": innov, "nis": nis.item(), "P_diag": np.diag(P_new).copy()}
        return commit, StepResult(x_new, status, info)


class EKF(KalmanRunner):
    """EKF runner: holds (x, L) and calls :func:`ekf_step_function`'s Function."""

    name = "ekf"

    def _build_step_function(self) -> ca.Function:
        return ekf_step_function(self.model)
