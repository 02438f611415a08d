"""Extended Kalman filter with the slips as random-walk states (paper 000's EKF peer, paper 001 sec. 4).

One step is one pure CasADi SX Function, ``ekf_step``::

    (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)

(``p``: the model's parameter vector, :attr:`slipest.models.model.Model.p`.) A square-root filter: it
carries L, the lower Cholesky factor of the covariance P = L L^T, and forms every factor with
:func:`slipest.models.sxlinalg.tria`, so the covariance is positive semi-definite by construction in
float and double. Predict: RK4 with the exact Jacobian, process noise only on states observable now
(a held slip keeps its estimate and variance). Update: one scalar square-root (Carlson) update per
channel, then rank-one updates that give held states the Schmidt-Kalman (Joseph-form) covariance:
equal to the batch Joseph form to rounding. Slips projected onto the
model's slip bounds (Simon 2010, sec. 2.4). ``nis`` = y^T S^-1 y; ``min_pivot`` <= 0 rejects the step.

The derivation, step by step: docs/estimators/ekf.md (the docs site's "Estimators / EKF").

The Python runner is :class:`KalmanRunner` (shared with the UKF of :mod:`slipest.models.ukf`, which
differs only in its step Function); :class:`EKF` is that runner with this Function.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .health import Health, HealthOptions
from .estimator import (BufferedFunction, Estimator, InputError, StepResult, Status, Tuning, checked_covariance,
                        default_tuning)
from .model import Model, wrap_angle
from .status import UNINFORMED_REL
from .sxlinalg import lower, rank_one_update, reciprocal, scalar_update, smallest, solve_lower, sym_lower, tria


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
    n = model.nx

    obs = model.observable(x, u, p)
    x_p = model.f_disc(x, u, dt, p)
    F = model.F(x, u, dt, p)
    L_p, piv_p = tria(ca.horzcat(F @ lower(L_in), ca.diag(process_sqrt(q, obs, dt, fit))))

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
    out = [project_slips(model, x_new), L_new, sym_lower(L_new @ L_new.T), y, nis, obs, smallest(pivots)]
    if fit:  # det S = the product of the sequential innovation variances; diag S = ||h_k L_p||^2 + r~_k
        W = ca.diag(mask) @ H @ L_p
        out += [ca.sum1(ca.log(ca.vertcat(*alphas))), ca.sum2(W * W) + mask * r + (1 - mask)]
    return kalman_step_function("ekf_step", inputs, out)


def factor_diag(L: np.ndarray) -> np.ndarray:
    """diag(L L^T) for lower-triangular L, summed as the C runtime sums it (k = 0..i in order)."""
    out = np.zeros(L.shape[0])
    for i in range(L.shape[0]):
        for k in range(i + 1):
            out[i] += L[i, k] * L[i, k]
    return out


def held_status(model: Model, L_prev: np.ndarray, p_next_diag: np.ndarray, q, obs, dt: float,
                measured: bool = True) -> Status:
    """The "held" bits of a Kalman step (the C runtime's slip_kalman_held): ``SLIP_HELD`` where a slip is
    unobservable by the model (``obs`` 0: stopped, its gain row zeroed), ``SLIP_UNOBSERVED`` where it is
    observable but the update removed less than :data:`~slipest.models.status.UNINFORMED_REL` of its
    predicted variance ``P[i, i] + q_i dt`` (a slip is a random walk: its row of F is the identity), i.e.
    this step's measurements could not inform it (a channel it needs masked, or no information in this
    geometry: the linear rig's slip angle). A step without any measurement (``measured`` False) is
    ``NO_MEASUREMENT`` (the caller's bit), not "by design": it gets no ``SLIP_UNOBSERVED``."""
    status = Status.OK
    prev = factor_diag(L_prev)
    for k in model.slip_index:
        if obs[k] == 0:
            status |= Status.SLIP_HELD
        elif measured and p_next_diag[k] > (1 - UNINFORMED_REL) * (prev[k] + q[k] * obs[k] * dt):
            status |= Status.SLIP_UNOBSERVED
    return status


def group_nis(model: Model, y: ca.SX, B: ca.SX, mask: ca.SX, r: ca.SX) -> ca.SX:
    """Per measurement group (``model.measurement_groups``), the NIS of its present channels,
    ``y_g^T S_gg^-1 y_g`` with ``S_gg = B_g B_g^T + R~_g`` (y and B masked; R~ = diag(mask r + 1 - mask):
    a masked channel is a decoupled unit row with zero innovation, so it adds nothing): S_gg is
    factored from its square roots, ``C = tria([R~_g^1/2, B_g])``, and nis_g = ||C^-1 y_g||^2."""
    out = []
    for g in model.measurement_groups:
        rows = list(g)
        r_sqrt = ca.diag(ca.sqrt(mask[rows] * r[rows] + (1 - mask[rows])))
        C, _ = tria(ca.horzcat(r_sqrt, B[rows, :]))
        w = solve_lower(C, y[rows])
        out.append(ca.dot(w, w))
    return ca.vertcat(*out)


#: Output of the gate Functions (ekf_gate, ukf_gate); their inputs are the step's (KALMAN_INPUTS).
GATE_OUTPUTS = ("group_nis",)


def ekf_gate_function(model: Model) -> ca.Function:
    """``ekf_gate(x, L, u, z, mask, dt, q, r, p) -> group_nis``: per measurement group the NIS of its
    present channels against the EKF step's own prediction (:mod:`slipest.models.health`): the same
    x_p, y and S as :func:`ekf_step_function`, with P_p = A A^T, A = [F L, diag(sqrt(q obs dt))], so
    S = (H_m A)(H_m A)^T + R~ without the prediction's factorisation."""
    inputs = x, L_in, u, z, mask, dt, q, r, p = kalman_step_symbols(model)
    obs = model.observable(x, u, p)
    x_p = model.f_disc(x, u, dt, p)
    A = ca.horzcat(model.F(x, u, dt, p) @ lower(L_in), ca.diag(ca.sqrt(q * obs * dt)))
    z_safe = ca.if_else(mask > 0.5, z, 0)
    y = mask * wrap_masked(z_safe - model.h(x_p, u, p), model.angle_measurement_mask)
    B = ca.diag(mask) @ model.H(x_p, u, p) @ A
    return ca.Function("ekf_gate", list(inputs), [group_nis(model, y, B, mask, r)], list(KALMAN_INPUTS),
                       list(GATE_OUTPUTS))


def ekf_functions(model: Model) -> dict[str, ca.Function]:
    """The generated EKF Functions: the step and its gate."""
    return {"ekf_step": ekf_step_function(model), "ekf_gate": ekf_gate_function(model)}


class KalmanRunner(Estimator):
    """Runner shared by the Kalman filters (EKF, UKF): holds (x, L) and calls a step Function.

    The step Function has the signature of :func:`ekf_step_function`::

        (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)

    and subclasses only say how to build it (``_build_step_function``, and its gate
    ``_build_gate_function``: :func:`ekf_gate_function`'s signature). Each step is gated
    (``health``, :class:`slipest.models.health.HealthOptions`): the step runs with every present
    channel; when its NIS exceeds the smallest gate threshold of the present groups, the gate Function
    gives each group's NIS and the step runs again without the groups that fail (``Status.GATED``,
    ``info["mask_used"]``); the update's NIS then enters the divergence test (``Status.DIVERGED``).
    ``L`` is the lower Cholesky
    factor of the covariance ``P`` (both attributes; the factor is the state). A step whose
    ``min_pivot <= 0`` (a factor it computes is not that of a positive definite matrix) or whose
    outputs (NIS included) are not finite raises FloatingPointError and keeps the state.
    """

    name = "kalman"

    def __init__(self, model: Model, tuning: Tuning | None = None, health: HealthOptions | None = None, *, x0=None,
                 P0=None, z0=None):
        super().__init__(model)
        self.health = Health(model, health)
        self.tuning = (tuning or default_tuning(model)).check(model)
        if np.any(np.asarray(self.tuning.init_std, dtype=float) <= 0):
            raise InputError(f"{self.name}: tuning.init_std must be > 0 for every state (the covariance is "
                             f"carried as a Cholesky factor: P0 must be positive definite), got "
                             f"{list(self.tuning.init_std)}")
        self._L0 = checked_covariance(self.tuning.p0, model.nx, "tuning P0")[1]
        self.step_function = self._build_step_function()
        self.gate_function = self._build_gate_function()
        self._call = BufferedFunction(self.step_function)
        self._gate = BufferedFunction(self.gate_function)
        self.x = None
        self.L = None
        self.P = None
        self._set_initial(x0, z0, P0=P0)

    def _build_step_function(self) -> ca.Function:
        raise NotImplementedError

    def _build_gate_function(self) -> ca.Function:
        raise NotImplementedError

    def _reset(self, x0):
        self.health.reset()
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

    def _step(self, u, z, dt, mask, r=None):
        n = self.model.nx
        r = self.tuning.r if r is None else r
        args = (self.x, self.L, u, z)
        rest = (dt, self.tuning.q, r, self.model.p)
        out = self._checked(self._call(*args, mask, *rest))
        plan = self.health.plan(mask)
        mask_used = mask
        if plan.needs_gate(out[4].item()):  # the joint NIS bounds every group's (slipest.models.health)
            mask_used = plan.gate(self._gate(*args, mask, *rest)[0])
            if np.any(mask_used != mask):
                out = self._checked(self._call(*args, mask_used, *rest))
        else:
            plan.passed()
        x_new, L_new, P_new, innov, nis, obs, _ = out
        L_new = L_new.reshape(n, n, order="F")
        P_new = P_new.reshape(n, n, order="F")
        status = plan.update(nis.item(), mask_used)
        status |= held_status(self.model, self.L, np.diag(P_new), self.tuning.q, obs.reshape(-1), dt, bool(np.any(mask)))
        if not np.any(mask):
            status |= Status.NO_MEASUREMENT
        if plan.starts(obs.reshape(-1), dt):  # a held slip moving again: its prior back (health.start_reopen_s)
            L_new, P_new = plan.reopened_factor(L_new, P_new, self.tuning.p0)

        def commit():
            self.x, self.L, self.P = x_new, L_new, P_new
            plan.commit()

        info = {"innovation": innov, "nis": nis.item(), "P_diag": np.diag(P_new).copy(), "mask_used": mask_used}
        return commit, StepResult(x_new, status, info)

    def _checked(self, out):
        """The step Function's outputs, or FloatingPointError (state kept) for a factor that is not
        positive definite or a non-finite covariance or NIS."""
        _, L_new, P_new, _, nis, _, min_pivot = out
        if not min_pivot.item() > 0:
            raise FloatingPointError(f"{self.name}: a covariance of the step is not positive definite "
                                     f"(min_pivot {min_pivot.item():.3g}); state kept")
        if not (np.all(np.isfinite(L_new)) and np.all(np.isfinite(P_new)) and np.isfinite(nis.item())):
            raise FloatingPointError(f"{self.name}: the step's covariance or NIS is not finite; state kept")
        return out


class EKF(KalmanRunner):
    """EKF runner: holds (x, L) and calls :func:`ekf_step_function`'s Function.

    ``EKF(model, tuning=None, *, x0=None, P0=None, z0=None)``: ``tuning`` None takes the model's
    default; ``x0`` (or ``z0``, a first measurement: measured states from it, slips 0) and ``P0``
    (default ``tuning.p0``) set the initial state, so ``step``/``predict`` work at once and
    :meth:`run` starts from it (without them: ``reset`` first; run starts from its first sample)."""

    name = "ekf"

    def _build_step_function(self) -> ca.Function:
        return ekf_step_function(self.model)

    def _build_gate_function(self) -> ca.Function:
        return ekf_gate_function(self.model)
