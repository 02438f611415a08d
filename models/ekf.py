"""Extended Kalman filter with the slips as random-walk states (paper 000's EKF peer, paper 001 sec. 4).

One step is one pure CasADi SX Function, ``ekf_step``::

    (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)

(``p``: the model's parameter vector, :attr:`slipest.models.model.Model.p`.)

A square-root filter: the state is (x, L) with L the lower Cholesky factor of the covariance,
P = L L^T (the input's upper triangle is not read). The predicted factor is computed by
:func:`slipest.models.sxlinalg.tria` (L with L L^T = G G^T for a compound G), the update by scalar
square-root updates and rank-one updates; every pivot of each is a sum of squares (or a product of
positive numbers): the covariance the filter carries is L L^T itself, positive semi-definite by definition in
float and double alike, and definite when every pivot is > 0, which the runners require of a step.
(An earlier form, P_p - max(obs_i, obs_j) M with M = K S K^T, took 1,335 SX operations for the
skid-steer step instead of 2,359 (the batch square-root form; 1,525 now), but is a difference of two large matrices: after long GNSS outages
or a huge wheel speed it produced accepted covariances with negative variances, after which every fix
was rejected: 430,044 of 10^6 steps of the float C in scripts/outage_runs.py.)

- predict: x_p = f_disc(x, u, dt) (RK4), with F the exact Jacobian
  P_p = F P F^T + diag(q * obs) dt = A A^T for A = [F L, diag(sqrt(q * obs * dt))], L_p = tria(A);
  process noise is not added to a state that is unobservable now (``observable`` 0), so a held slip
  keeps its estimate and its variance;
- update, one scalar measurement at a time (R is diagonal, so this is the batch update to rounding):
  y = mask * (z - h(x_p)) (angle measurements wrapped; a masked z entry is not read, so a NaN there is
  harmless also when the Function is called directly), H the Jacobian of h at x_p, and for each
  channel k with h_k = mask_k H[k, :] and r~_k = mask_k r_k + (1 - mask_k) (a masked channel is a
  zero row of unit variance: it changes nothing, exactly): Carlson's triangular square-root update
  (:func:`slipest.models.sxlinalg.scalar_update`) L <- L+ with L+ L+^T = P - e e^T / alpha,
  e = P h_k^T, alpha = h_k P h_k^T + r~_k, and the correction dx <- dx + e (y_k - h_k dx) / alpha.
  For a measurement that reads a state (the GNSS pose: H selects X, Y, phi, the first states) the
  update touches only the factor's first k + 1 columns. Every alpha and every new diagonal entry is a
  positive number by construction (sums of squares plus r, products of positive numbers);
- held states (``observable`` 0): the batch filter's gain K' = D K (D = diag(obs), the rows of held
  states zeroed) with the Joseph-form covariance P = (I - K' H_m) P_p (I - K' H_m)^T + K' R~ K'^T, the
  Schmidt-Kalman ("consider") update. Since H_m P_p = S K^T this is P = P_opt + (I - D) K S K^T (I - D)
  with P_opt the optimal update and K S K^T = sum_k e_k e_k^T / alpha_k, so the sequential optimal
  update is followed by rank-one *updates* (:func:`slipest.models.sxlinalg.rank_one_update`, positive
  definite by construction) with v_k = (1 - obs) e_k / sqrt(alpha_k), and x = x_p + D dx: a held
  state keeps its estimate and its variance (to rounding) while its cross-covariances get the update.
  Equal to the batch Joseph form to rounding (tests/test_filters.py checks it against a numpy Joseph
  form, <= 1e-12 relative);
- P_next = L_next L_next^T (its lower triangle mirrored, :func:`slipest.models.sxlinalg.sym_lower`:
  exactly symmetric), for the caller; the runners carry L_next;
- the slips are kept in their physical range, the model's slip bounds (the MHE's constraints):
  after the update each one is projected onto its interval (estimate projection with the identity
  weight, Simon 2010, "Kalman filtering with state constraints: a survey of linear and nonlinear
  algorithms", sec. 2.4): the other states are not moved and L is not changed (the projected
  covariance would be singular);
- nis = y^T S^-1 y = sum_k nu_k^2 / alpha_k with nu_k = y_k - h_k dx the sequential innovations
  (normalised innovation squared), min_pivot = the smallest of the pivots of L_p, the alphas (the
  pivots of S's Cholesky factor) and the squared diagonal of L_next: <= 0 (or NaN) and the step is
  rejected.

Operation count (skid-steer, SX instructions after common subexpressions, as generated): 1,958 for
the batch square-root form with three triangularisations (C = tria([R~^1/2, W]), L_next =
tria([L_p - K' W, K' R~^1/2])), 1,525 for this one; the predict's tria of [F L, Q^1/2] is most of the
rest beside the model (f_disc and F): F is upper triangular (the pose depends on the slips, not the
reverse) and L lower, so F L is not triangular and the predict needs a full re-triangularisation.

The Python runner is :class:`KalmanRunner` (shared with the UKF of :mod:`slipest.models.ukf`, which
differs only in its step Function); :class:`EKF` is that runner with this Function.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .estimator import (BufferedFunction, Estimator, InputError, StepResult, Status, Tuning, checked_covariance,
                        default_tuning)
from .model import Model, wrap_angle
from .sxlinalg import lower, rank_one_update, reciprocal, scalar_update, smallest, solve_lower, sym_lower, tria


def wrap_masked(v: ca.SX, angle_mask) -> ca.SX:
    """Wrap the entries of v flagged in angle_mask to (-pi, pi]."""
    return ca.vertcat(*[wrap_angle(v[j]) if angle_mask[j] else v[j] for j in range(v.numel())])


KALMAN_INPUTS = ("x", "L", "u", "z", "mask", "dt", "q", "r", "p")
KALMAN_OUTPUTS = ("x_next", "L_next", "P_next", "innovation", "nis", "observable", "min_pivot")


def kalman_step_symbols(model: Model) -> tuple[ca.SX, ...]:
    """The inputs of every Kalman step Function, in :data:`KALMAN_INPUTS` order."""
    nx, nu, nz = model.nx, model.nu, model.nz
    return (ca.SX.sym("x", nx), ca.SX.sym("L", nx, nx), ca.SX.sym("u", nu), ca.SX.sym("z", nz),
            ca.SX.sym("mask", nz), ca.SX.sym("dt"), ca.SX.sym("q", nx), ca.SX.sym("r", nz),
            ca.SX.sym("p", model.n_p))


def kalman_step_function(name: str, inputs, outputs) -> ca.Function:
    """A Kalman step Function with the shared signature (the C runtime calls EKF and UKF alike)."""
    return ca.Function(name, list(inputs), list(outputs), list(KALMAN_INPUTS), list(KALMAN_OUTPUTS))


def project_slips(model: Model, x: ca.SX) -> ca.SX:
    """x with every slip projected onto the model's slip bounds (states without bounds unchanged)."""
    lo, hi = model.slip_bounds()
    return ca.vertcat(*[ca.fmin(ca.fmax(x[i], lo[i]), hi[i]) if np.isfinite(lo[i]) or np.isfinite(hi[i]) else x[i]
                        for i in range(model.nx)])


def kalman_outputs(model: Model, x_new, L_new, y, S_chol, obs, pivots) -> list:
    """The outputs every Kalman step ends with, from its estimate before the slips' projection, its
    new factor and its innovation and innovation factor (:data:`KALMAN_OUTPUTS` order)."""
    w = solve_lower(S_chol, y)
    return [project_slips(model, x_new), L_new, sym_lower(L_new @ L_new.T), y, ca.dot(w, w), obs, smallest(pivots)]


def ekf_step_function(model: Model) -> ca.Function:
    inputs = x, L_in, u, z, mask, dt, q, r, p = kalman_step_symbols(model)
    n = model.nx

    obs = model.observable(x, u, p)
    x_p = model.f_disc(x, u, dt, p)
    F = model.F(x, u, dt, p)
    L_p, piv_p = tria(ca.horzcat(F @ lower(L_in), ca.diag(ca.sqrt(q * obs * dt))))

    z_safe = ca.if_else(mask > 0.5, z, 0)  # a masked entry is never read: NaN there is harmless
    y = mask * wrap_masked(z_safe - model.h(x_p, u, p), model.angle_measurement_mask)
    H = model.H(x_p, u, p)
    L, dx, nis, alphas, held_terms = L_p, ca.SX.zeros(n), ca.SX(0), [], []
    for k in range(model.nz):
        h = mask[k] * H[k, :]
        L, e, alpha = scalar_update(L, (h @ L).T, mask[k] * r[k] + (1 - mask[k]))
        nu = y[k] - h @ dx  # the sequential innovation
        inv_alpha = reciprocal(alpha)
        dx = dx + e * (nu * inv_alpha)
        nis = nis + nu * nu * inv_alpha
        alphas.append(alpha)
        held_terms.append((1 - obs) * e * reciprocal(ca.sqrt(alpha)))
    for v in held_terms:  # the consider update of the held states: P_opt + (I - D) K S K^T (I - D)
        L = rank_one_update(L, v)
    L_new = ca.densify(L)
    x_new = wrap_masked(x_p + obs * dx, model.angle_state_mask)
    pivots = [piv_p, *alphas, *(L_new[i, i] * L_new[i, i] for i in range(n))]
    return kalman_step_function("ekf_step", inputs, [project_slips(model, x_new), L_new, sym_lower(L_new @ L_new.T),
                                                     y, nis, obs, smallest(pivots)])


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
