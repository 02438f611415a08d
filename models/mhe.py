"""Moving horizon estimator: a window of N steps, least squares with an EKF arrival cost, slip bounds.

One window NLP per sample (N+1 nodes, multiple shooting, one fixed size from the first sample on):
cost 1/2 ||r(w)||^2 with the arrival cost on node 0 (``L_bar^-1 wrap(x_0 - x_bar)``), the process
residuals ``W_j^-1/2 wrap(x_j - f_disc(x_{j-1}, u_j, dt_j))`` with ``W_j = diag(max(q, q_floor)) dt_j``,
the masked measurement residuals (node 0's masked out: it is inside the prior), slip bounds on every
node. The arrival cost is the filtering update of Rao, Rawlings and Lee (2003) with the covariance of
an EKF run at the head of the window (:func:`slipest.models.ekf.ekf_step_function`, square-root);
its estimate is the fallback (``Status.NOT_CONVERGED``). Unobservable slips are held in the reported
estimate (``Status.SLIP_HELD``).

Solvers: ``solver="gn"`` (the one shipped as C), structured Gauss-Newton with a projected-Newton
active set (Bertsekas 1982), one iteration = one SX Function (:func:`gn_iteration_function`);
``solver="ipopt"``, the reference oracle (:func:`solve_window_ipopt`).

The window NLP, the arrival cost and why it uses the filtered estimate: docs/estimators/mhe.md (the
docs site's "Estimators / MHE").
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from .ekf import ekf_gate_function, ekf_step_function, factor_diag, held_status, wrap_masked
from .health import Health, HealthOptions
from .estimator import (Estimator, InputError, Status, StepResult, Tuning, as_number, checked_covariance,
                        default_tuning, options_with)
from .model import Model, wrap_angle
from .sxlinalg import lower, reciprocal, smallest, solve_lower, sym_lower


#: Largest window N: the window's CasADi functions grow linearly with N (built in about 1 s and 60 MB
#: at N = 20, 7 s and 190 MB at N = 200 on a 2-core x86 machine), so 500 is minutes and a GB of C.
N_MAX = 500
#: Largest Gauss-Newton budget per step and line-search trials per iteration.
MAX_ITER_MAX = 1000
N_LS_MAX = 64


@dataclasses.dataclass(frozen=True)
class MHEOptions:
    """Options of the MHE runner and its Gauss-Newton driver loop (:func:`projected_gn_loop`): the one
    place their defaults are written. ``slipest codegen`` writes them into the generated descriptor
    (``mhe_defaults``), which the C runtime's MHE takes for every setting its config leaves 0."""

    #: Window length in steps (N+1 nodes). The generated C is built for one N (``--mhe-window``).
    N: int = 20
    #: ``"gn"`` (projected Gauss-Newton, the one that ships as C) or ``"ipopt"`` (the reference).
    solver: str = "gn"
    #: Gauss-Newton iteration budget per step; for IPOPT ``max(max_iter, 100)`` is its iteration limit.
    max_iter: int = 10
    #: Convergence tolerance in state units (``step_inf``/``pg_inf`` of :func:`gn_iteration_function`).
    #: Why 1e-7: a converged window's last full step is <= tol and contracted by <= max_rate from the
    #: previous one, so under GN's linear convergence the error left is <= rate / (1 - rate) * step <=
    #: tol, 10x inside the 1e-6 agreement with IPOPT the tests ask for (the measured rate is ~1e-3, so
    #: the error is ~1e-10); a looser 1e-6 would sit on that limit. Measured on the p001 scenarios: 3.06
    #: iterations per window on average at 1e-7, 3.48 at 1e-8.
    tol: float = 1e-7
    #: The convergence tolerance of the float C build (this Python MHE is double: it uses ``tol``). Near
    #: the float runtime's local origin (translation states kept under 1 m: float spacing 1.2e-7) the
    #: projected step does not fall under 1e-7 on a third of the steps, which then fall back to the
    #: EKF: measured by scripts/outage_runs.py (20,000 steps, float), fallbacks on steps with a fix
    #: 30.6 % at 1e-7, 2.4 % at 1e-6, 0.20 % from 3e-6 to 3e-5. 1e-5: 3x above that knee, and 100x
    #: inside the float C's 1e-3 agreement with this Python MHE the tests ask for.
    float_tol: float = 1e-5
    #: Line-search trials per iteration: the full step, then ``n_ls - 1`` backtracking calls.
    n_ls: int = 8
    #: Floor of the window's process-noise intensities (per state, unit^2 / s).
    q_floor: float = 1e-10
    #: Error-estimate stop of :func:`projected_gn_loop` (estimated error left <= est_factor * tol);
    #: None: off. 0.5 (was 0.1): on the 2,710 p001 windows of scripts/bench_mhe_c.py the C MHE stays
    #: within 1.7e-7 of IPOPT (6x inside the 1e-6 agreement) with 2.43 instead of 2.68 iterations per step.
    est_factor: float | None = 0.5
    #: Backtracking factor: the trials after a rejected full step take alpha = ls_beta, ls_beta^2, ...
    ls_beta: float = 0.5
    #: Contraction a converged iteration needs: step_inf <= max_rate * the previous step_inf.
    max_rate: float = 0.5
    #: Real-time iteration (estimator ``mhe_rti``): one Gauss-Newton iteration per step from the shifted
    #: window (the projected step, so the iterate stays inside the bounds), its result the estimate;
    #: the EKF fallback only when that step is not taken (line search stalled) or not finite.
    #: ``max_iter`` and the convergence tests are then not used.
    rti: bool = False

    def __post_init__(self):
        for name, most in (("N", N_MAX), ("max_iter", MAX_ITER_MAX), ("n_ls", N_LS_MAX)):
            v = getattr(self, name)
            if (isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or not np.isfinite(v)
                    or int(v) != v or not 1 <= v <= most):
                raise InputError(f"{name}: expected an integer from 1 to {most}, got {v!r}")
            object.__setattr__(self, name, int(v))
        if self.solver not in ("gn", "ipopt"):
            raise InputError(f"solver: expected 'gn' or 'ipopt', got {self.solver!r}")
        if not isinstance(self.rti, (bool, np.bool_)):
            raise InputError(f"rti: expected True or False, got {self.rti!r}")
        object.__setattr__(self, "rti", bool(self.rti))
        if self.rti and self.solver != "gn":
            raise InputError("rti: the real-time iteration is a Gauss-Newton mode (solver 'gn')")
        for name in ("tol", "float_tol", "q_floor"):
            v = as_number(name, getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"{name}: must be finite and > 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if self.est_factor is not None:
            v = as_number("est_factor", self.est_factor)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"est_factor: must be finite and > 0 (None: off), got {self.est_factor!r}")
            object.__setattr__(self, "est_factor", v)
        for name in ("ls_beta", "max_rate"):
            v = as_number(name, getattr(self, name))
            if not 0 < v < 1:
                raise InputError(f"{name}: must be in (0, 1), got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)


#: The defaults (for the keyword defaults of the lower-level functions below).
_DEFAULT = MHEOptions()


# ------------------------------------------------------------------------------------------------
# Window data
# ------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Window:
    """All the data of one window NLP (the iteration Function's inputs, as numpy arrays).

    X0: (nx, N+1) initial guess (warm start, inside the bounds); U: (nu, N+1) inputs per node;
    DT: (N+1,) time steps per node (dt_j = t_j - t_{j-1}; > 0 everywhere, DT[0] unused); Z, M: (nz, N+1)
    measurements and their mask (0 = not used; column 0 always 0; a node whose step had its own R
    (``MHE.step(..., R=)``) carries the weights sqrt(r / R) instead of its 1s); node: (N+1,) 1 for a node holding
    a sample (node 0 always), 0 for a trailing inactive node (window not yet full); xbar, Lbar:
    arrival-cost mean (nx,) and the lower Cholesky factor (nx, nx) of its covariance (upper triangle
    not read); q: (nx,) process-noise intensities (already
    floored), r: (nz,) measurement variances; lb, ub: (nx,) bounds, applied to every node; p: the
    model's parameter vector (:attr:`slipest.models.model.Model.p`).
    After a solve, ``X`` holds the solution, ``converged``/``iterations`` the solver's outcome.
    """

    X0: np.ndarray
    U: np.ndarray
    DT: np.ndarray
    Z: np.ndarray
    M: np.ndarray
    node: np.ndarray
    xbar: np.ndarray
    Lbar: np.ndarray
    q: np.ndarray
    r: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    p: np.ndarray
    X: np.ndarray | None = None
    converged: bool | None = None
    iterations: int | None = None

    @property
    def N(self) -> int:
        return self.X0.shape[1] - 1

    def params(self) -> list:
        """The data inputs of the window Functions, in their order (after the iterate X)."""
        return [self.U, self.DT.reshape(1, -1), self.Z, self.M, self.node.reshape(1, -1), self.xbar,
                self.Lbar, self.q, self.r, self.lb, self.ub, self.p]

    def copy(self) -> "Window":
        return dataclasses.replace(self, **{f.name: (None if getattr(self, f.name) is None else
                                                     np.array(getattr(self, f.name), copy=True))
                                            for f in dataclasses.fields(self)
                                            if isinstance(getattr(self, f.name), np.ndarray)})


# ------------------------------------------------------------------------------------------------
# Symbolic building blocks
# ------------------------------------------------------------------------------------------------
_PARAM_NAMES = ["U", "DT", "Z", "M", "node", "xbar", "Lbar", "q", "r", "lb", "ub", "p"]


def _symbols(model: Model, N: int):
    nx, nu, nz = model.nx, model.nu, model.nz
    X = ca.SX.sym("X", nx, N + 1)
    p = [ca.SX.sym("U", nu, N + 1), ca.SX.sym("DT", 1, N + 1), ca.SX.sym("Z", nz, N + 1),
         ca.SX.sym("M", nz, N + 1), ca.SX.sym("node", 1, N + 1), ca.SX.sym("xbar", nx),
         ca.SX.sym("Lbar", nx, nx), ca.SX.sym("q", nx), ca.SX.sym("r", nz), ca.SX.sym("lb", nx),
         ca.SX.sym("ub", nx), ca.SX.sym("p", model.n_p)]
    return X, p


def _residual(model: Model, N: int, X: ca.SX, p: list) -> ca.SX:
    """The stacked residual vector r (see the module docstring), ordered node by node (banded J)."""
    U, DT, Z, M, node, xbar, Lbar, q, r, _, _, params = p
    L = lower(Lbar)
    w_meas = 1 / ca.sqrt(r)
    ang_x = model.angle_state_mask
    ang_z = model.angle_measurement_mask
    blocks = [solve_lower(L, wrap_masked(X[:, 0] - xbar, ang_x))]  # arrival cost on node 0
    for j in range(N + 1):
        xj = X[:, j]
        if j > 0:
            # stage j-1 -> j, active when node j holds a sample; an inactive node is pinned (decoupled)
            x_pred = model.f_disc(X[:, j - 1], U[:, j], DT[j], params)
            blocks.append(node[j] / ca.sqrt(q * DT[j]) * wrap_masked(xj - x_pred, ang_x))
            blocks.append((1 - node[j]) * (xj - xbar))
        blocks.append(M[:, j] * w_meas * wrap_masked(Z[:, j] - model.h(xj, U[:, j], params), ang_z))
    return ca.vertcat(*blocks)


_CACHE: dict = {}


def _cached(key, build):
    if key not in _CACHE:
        _CACHE[key] = build()
    return _CACHE[key]


def _model_key(model: Model):
    """The Functions depend on the model's structure only (its parameters are an input)."""
    return (type(model.spec), model.spec_hash)


def residual_function(model: Model, N: int) -> ca.Function:
    """``mhe_residual(X, U, DT, Z, M, node, xbar, Lbar, q, r, lb, ub, p) -> res``: the window's residual."""

    def build():
        X, p = _symbols(model, N)
        return ca.Function("mhe_residual", [X, *p], [_residual(model, N, X, p)], ["X", *_PARAM_NAMES], ["res"])

    return _cached(("res", _model_key(model), N), build)


def cost_function(model: Model, N: int) -> ca.Function:
    """``mhe_cost(X, U, DT, Z, M, node, xbar, Lbar, q, r, lb, ub, p) -> cost = 1/2 ||r||^2``."""

    def build():
        X, p = _symbols(model, N)
        res = _residual(model, N, X, p)
        return ca.Function("mhe_cost", [X, *p], [0.5 * ca.dot(res, res)], ["X", *_PARAM_NAMES], ["cost"])

    return _cached(("cost", _model_key(model), N), build)


#: The per-stage functions the C runtime's structured MHE calls (runtime_c/src/mhe.c), by name.
STAGE_FUNCTIONS = ("mhe_arrival", "mhe_stage", "mhe_arrival_cost", "mhe_stage_cost", "mhe_factor0", "mhe_factor",
                   "mhe_back", "mhe_predict")
_STAGE_IN = ["x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p"]
#: Outputs of :func:`stage_functions` whose zero entries (their structural zeros) the generated C leaves
#: unwritten, {function: {output: keep_diagonal}}: the C runtime zeroes those buffers once (init) and
#: writes only zeros there besides (the reduction of the active rows and columns; its identity's 1 on the
#: diagonal of H_cc, so that diagonal is written all the same).
UNWRITTEN_ZEROS = {"mhe_stage": {"H_pp": False, "H_pc": False, "H_cc": True},
                   "mhe_factor0": {"L": False}, "mhe_factor": {"L": False, "Ct": False}}


def _stage_residual(model: Model, x_prev, x, u, dt, z, m, node, xbar, q, r, p):
    """The residual blocks of stage j-1 -> j and node j, as in :func:`_residual` (process, pin, measurement)."""
    ang_x, ang_z = model.angle_state_mask, model.angle_measurement_mask
    x_pred = model.f_disc(x_prev, u, dt, p)
    return ca.vertcat(node / ca.sqrt(q * dt) * wrap_masked(x - x_pred, ang_x), (1 - node) * (x - xbar),
                      m / ca.sqrt(r) * wrap_masked(z - model.h(x, u, p), ang_z))


def _pattern_matrix(M: ca.SX, pattern: ca.Sparsity) -> ca.SX:
    """M with the entries outside ``pattern`` replaced by structural zeros (a generated function then never
    reads them: they are zero for every input, as the stage Jacobians' structure says)."""
    n, m = M.shape
    out = ca.SX.zeros(n, m)
    for i, j in zip(*pattern.get_triplet()):
        out[i, j] = M[i, j]
    return out


def _block_cholesky_functions(n: int, hc_pattern: ca.Sparsity, hp_pattern: ca.Sparsity, he_pattern: ca.Sparsity):
    """``mhe_factor0``, ``mhe_factor`` and ``mhe_back`` of :func:`stage_functions` for blocks of size n,
    ``hc_pattern``, ``hp_pattern``, ``he_pattern`` the structure of a stage's H_cc, H_pp and H_pc (the
    diagonal is added to hc_pattern: the reduction puts the identity's there)."""

    def chol_forward(S, rhs):
        L = ca.SX.zeros(n, n)
        inv = ca.SX.zeros(n, 1)
        pivots = []
        for j in range(n):
            piv = S[j, j] - sum((L[j, k] * L[j, k] for k in range(j)), ca.SX(0))
            pivots.append(piv)
            L[j, j] = ca.sqrt(piv)
            inv[j] = reciprocal(L[j, j])
            for i in range(j + 1, n):
                L[i, j] = (S[i, j] - sum((L[i, k] * L[j, k] for k in range(j)), ca.SX(0))) * inv[j]
        y = ca.SX.zeros(n, 1)
        for i in range(n):
            y[i] = (rhs[i] - sum((L[i, k] * y[k] for k in range(i)), ca.SX(0))) * inv[i]
        return L, inv, y, smallest(pivots)

    Hc, Hp, He, Lp_in = (ca.SX.sym("Hc", n, n), ca.SX.sym("Hp", n, n), ca.SX.sym("He", n, n),
                         ca.SX.sym("Lp", n, n))
    b, yp, invp = ca.SX.sym("b", n), ca.SX.sym("yp", n), ca.SX.sym("invp", n)
    Hp_s = sym_lower(_pattern_matrix(Hp, hp_pattern))
    # node 0: the arrival cost (Hc, dense) makes its block dense; no predecessor
    L, inv, y, piv = chol_forward(sym_lower(Hc) + Hp_s, b)
    factor0 = ca.Function("mhe_factor0", [Hc, Hp, b], ca.cse([ca.densify(L), ca.densify(y), inv, piv]),
                          ["Hc", "Hp", "b"], ["L", "y", "inv", "min_pivot"])
    # Ct = Lp^-1 He with the previous node's inv (its reciprocal pivots: the values solve_lower would
    # recompute from Lp's diagonal, without its n divisions)
    Lp_l, He_s = lower(Lp_in), _pattern_matrix(He, he_pattern)
    Ct = ca.SX.zeros(n, n)
    for i in range(n):
        Ct[i, :] = (He_s[i, :] - sum((Lp_l[i, k] * Ct[k, :] for k in range(i)), ca.SX.zeros(1, n))) * invp[i]
    S = sym_lower(_pattern_matrix(Hc, hc_pattern)) + Hp_s - Ct.T @ Ct
    L, inv, y, piv = chol_forward(S, b - Ct.T @ yp)
    factor = ca.Function("mhe_factor", [Hc, Hp, He, Lp_in, invp, b, yp],
                         ca.cse([ca.densify(L), ca.densify(Ct), ca.densify(y), inv, piv]),
                         ["Hc", "Hp", "He", "Lp", "invp", "b", "yp"], ["L", "Ct", "y", "inv", "min_pivot"])
    Lb, invb, Ctn, yb, dn = (ca.SX.sym("L", n, n), ca.SX.sym("inv", n), ca.SX.sym("Ct", n, n), ca.SX.sym("y", n),
                             ca.SX.sym("dn", n))
    rhs = yb - _pattern_matrix(Ctn, ca.Sparsity.lower(n) if he_pattern.is_tril() else ca.Sparsity.dense(n, n)) @ dn
    d = ca.SX.zeros(n, 1)
    for i in reversed(range(n)):  # L^T d = rhs, L's strict lower triangle read
        d[i] = (rhs[i] - sum((Lb[k, i] * d[k] for k in range(i + 1, n)), ca.SX(0))) * invb[i]
    back = ca.Function("mhe_back", [Lb, invb, Ctn, yb, dn], [ca.cse(ca.densify(d))], ["L", "inv", "Ct", "y", "dn"],
                       ["d"])
    return factor0, factor, back


def stage_functions(model: Model) -> dict[str, ca.Function]:
    """The window NLP stage by stage, for a structured solver (the C runtime's; :data:`STAGE_FUNCTIONS`).

    The window cost of :func:`cost_function` is ``f = f_arr(x_0) + sum_{j=1..N} f_j(x_{j-1}, x_j)`` with
    ``f_arr`` the arrival cost and ``f_j`` stage j's process, pin and measurement residuals (node 0's
    measurement is always masked, so it has none). With the residual ``r_j`` and its Jacobians
    ``A = d r_j / d x_{j-1}``, ``B = d r_j / d x_j``, the Gauss-Newton matrix ``J^T J`` is block
    tridiagonal: diagonal block j = ``B_j^T B_j + A_{j+1}^T A_{j+1}`` (plus the arrival's on node 0),
    off-diagonal block (j-1, j) = ``A_j^T B_j``; the gradient ``J^T r`` adds ``A_j^T r_j`` to node j-1
    and ``B_j^T r_j`` to node j. Every function's size is that of one stage, whatever N:

    - ``mhe_arrival(x0, xbar, Lbar) -> (cost, g, H)``: ``r = Lbar^-1 wrap(x0 - xbar)``, ``g = J^T r``,
      ``H = J^T J`` (nx x nx);
    - ``mhe_stage(x_prev, x, u, dt, z, m, node, xbar, q, r, p, g_acc) -> (cost, g_prev, g, H_pp, H_pc, H_cc)``:
      ``1/2 ||r_j||^2``, ``g_acc + A^T r``, ``B^T r``, ``A^T A``, ``A^T B``, ``B^T B`` (q already floored, m the
      window's mask of node j, node its flag; g_acc node j-1's gradient so far, stage j-1's ``B^T r`` or
      the arrival's g: g_prev is then node j-1's whole gradient);
    - ``mhe_arrival_cost``, ``mhe_stage_cost``: the costs alone, for the line search's trials;
    - ``mhe_factor(Hc, Hp, He, Lp, invp, b, yp) -> (L, Ct, y, inv, min_pivot)`` and ``mhe_back(L, inv, Ct, y,
      dn) -> d``: one node of the block Cholesky factorisation of a block-tridiagonal system, the
      reduced Gauss-Newton system of :func:`_projected_gn` (the runtime replaces the rows and columns
      of the active variables by the identity and the right-hand side there by 0, b = -g elsewhere):
      node j's diagonal block ``Hd = Hc + Hp`` (stage j's H_cc and stage j+1's H_pp, lower triangles
      read), ``Ct = Lp^-1 He`` (He stage j's H_pc, Lp node j-1's factor and invp its inv), ``L L^T = Hd - Ct^T Ct``,
      forward ``y = L^-1 (b - Ct^T yp)``, ``inv`` = 1 / diag(L); back ``d = L^-T (y - Ct_{j+1} d_{j+1})``;
      node 0 by ``mhe_factor0(Hc, Hp, b) -> (L, y, inv, min_pivot)`` with Hc the arrival cost's H (no
      predecessor; dense), node N's back step with ``Ct = 0``. ``min_pivot``: the smallest pivot (<= 0 or
      NaN: not positive definite). Generated on the structural nonzeros of the stage's blocks (e.g. the
      coupling block ``A^T B = -F^T W^-1`` is lower triangular for the skid-steer, so ``Ct`` is too);
      as loops over dense blocks in the runtime the factorisation took 5x the instructions;
    - ``mhe_predict(x, u, dt, p) -> x_next``: ``f_disc``, the new node's warm start from the previous
      window's newest node (:meth:`MHE._step`'s ``x_pred``).

    The matrices are dense (column-major); the wrap's derivative is 1 (its ceil is piecewise constant).
    """

    def build():
        nx, nu, nz = model.nx, model.nu, model.nz
        x0, xbar, Lbar = ca.SX.sym("x0", nx), ca.SX.sym("xbar", nx), ca.SX.sym("Lbar", nx, nx)
        ra = solve_lower(lower(Lbar), wrap_masked(x0 - xbar, model.angle_state_mask))
        Ja = ca.jacobian(ra, x0)
        ca_arr = 0.5 * ca.dot(ra, ra)
        arr = ca.Function("mhe_arrival", [x0, xbar, Lbar],
                          ca.cse([ca_arr, ca.densify(Ja.T @ ra), ca.densify(Ja.T @ Ja)]),
                          ["x0", "xbar", "Lbar"], ["cost", "g", "H"])
        arr_cost = ca.Function("mhe_arrival_cost", [x0, xbar, Lbar], [ca.cse(ca_arr)], ["x0", "xbar", "Lbar"],
                               ["cost"])
        ins = [ca.SX.sym("x_prev", nx), ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("dt"),
               ca.SX.sym("z", nz), ca.SX.sym("m", nz), ca.SX.sym("node"), ca.SX.sym("xbar", nx),
               ca.SX.sym("q", nx), ca.SX.sym("r", nz), ca.SX.sym("p", model.n_p)]
        rs = _stage_residual(model, *ins)
        A, B = ca.jacobian(rs, ins[0]), ca.jacobian(rs, ins[1])
        cs = 0.5 * ca.dot(rs, rs)
        g_acc = ca.SX.sym("g_acc", nx)  # node j-1's gradient so far: the runtime's sum made here
        outs = ca.cse([cs, ca.densify(g_acc + A.T @ rs), ca.densify(B.T @ rs), ca.densify(A.T @ A),
                       ca.densify(A.T @ B), ca.densify(B.T @ B)])
        stage = ca.Function("mhe_stage", ins + [g_acc], outs, _STAGE_IN + ["g_acc"],
                            ["cost", "g_prev", "g", "H_pp", "H_pc", "H_cc"])
        stage_cost = ca.Function("mhe_stage_cost", ins, [ca.cse(cs)], _STAGE_IN, ["cost"])
        Hpp, Hpc, Hcc = A.T @ A, A.T @ B, B.T @ B
        factor0, factor, back = _block_cholesky_functions(nx, Hcc.sparsity() + ca.Sparsity.diag(nx), Hpp.sparsity(),
                                                          Hpc.sparsity())
        xp, up, dtp, pp = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("dt"), ca.SX.sym("p", model.n_p)
        predict = ca.Function("mhe_predict", [xp, up, dtp, pp], [ca.cse(model.f_disc(xp, up, dtp, pp))],
                              ["x", "u", "dt", "p"], ["x_next"])
        return dict(zip(STAGE_FUNCTIONS, (arr, stage, arr_cost, stage_cost, factor0, factor, back, predict)))

    return _cached(("stages", _model_key(model)), build)


def block_solve_function(model: Model, N: int) -> ca.Function:
    """``mhe_block_solve(Hc, Hp, He, B) -> (D, pivots)``: the block-tridiagonal system of
    :func:`stage_functions` (node j's blocks ``Hc[:, j nx:(j+1) nx]`` ...) solved by calling its
    kernels ``mhe_factor0``, ``mhe_factor`` (nodes 1..N) and ``mhe_back`` in the C runtime's order (an
    MX Function of those calls: the same arithmetic as the C, in one Python call). ``pivots``: each
    node's smallest pivot (every one > 0: positive definite)."""

    def build():
        fs = stage_functions(model)
        nx, nn = model.nx, N + 1
        Hc, Hp, He = (ca.MX.sym(n, nx, nx * nn) for n in ("Hc", "Hp", "He"))
        B = ca.MX.sym("B", nx, nn)
        blk = lambda M, j: M[:, j * nx:(j + 1) * nx]  # noqa: E731
        L, Y, inv, Ct, piv = [None] * nn, [None] * nn, [None] * nn, [None] * (nn + 1), [None] * nn
        L[0], Y[0], inv[0], piv[0] = fs["mhe_factor0"](blk(Hc, 0), blk(Hp, 0), B[:, 0])
        for j in range(1, nn):
            L[j], Ct[j], Y[j], inv[j], piv[j] = fs["mhe_factor"](blk(Hc, j), blk(Hp, j), blk(He, j), L[j - 1],
                                                                  inv[j - 1], B[:, j], Y[j - 1])
        D = [None] * nn
        zb, zv = ca.MX.zeros(nx, nx), ca.MX.zeros(nx, 1)
        for j in reversed(range(nn)):
            D[j] = fs["mhe_back"](L[j], inv[j], Ct[j + 1] if j < nn - 1 else zb, Y[j], D[j + 1] if j < nn - 1 else zv)
        return ca.Function("mhe_block_solve", [Hc, Hp, He, B], [ca.horzcat(*D), ca.vertcat(*piv)],
                           ["Hc", "Hp", "He", "B"], ["D", "pivots"])

    return _cached(("block_solve", _model_key(model), N), build)


#: Outputs of the iteration Functions after the new iterate (``X_next`` / ``w_next``).
_GN_OUT = ["D", "GA", "dec", "cost", "cost_next", "step_inf", "pg_inf", "alpha", "n_active", "converged"]
_BT_IN = ["D", "GA", "dec", "cost", "alpha"]
_BT_OUT = ["cost_trial", "ok"]

#: Line-search settings (Bertsekas' Armijo rule on the projection arc), shared by both Functions.
LS_SIGMA = 1e-4
LS_RTOL = 1e-12
SMALL_STEP = 1e-6
EPS_ACTIVE = 1e-6


def _clip(v, LB, UB):
    return ca.fmin(ca.fmax(v, LB), UB)


def _armijo(f0, fa, alpha, dec, GA, w, wa, ls_sigma, ls_rtol):
    """Bertsekas (1982) eq. (32): f(w) - f(w(alpha)) >= sigma (alpha sum_free -g d + sum_act g (w - w(alpha))),
    with a rounding allowance ls_rtol (1 + |f(w)|)."""
    pred = alpha * dec + ca.dot(GA, w - wa)
    return (f0 - fa) >= ls_sigma * pred - ls_rtol * (1 + ca.fabs(f0))


def _projected_gn(w, res, LB, UB, tol, cost_at, ls_sigma=LS_SIGMA, eps_active=EPS_ACTIVE, ls_rtol=LS_RTOL,
                  small_step=SMALL_STEP, amd=False):
    """The projected Gauss-Newton iteration on SX expressions (see :func:`gn_iteration_function`).

    ``w`` the variables (column), ``res`` the residual r(w), ``LB``/``UB`` bounds of w (same size),
    ``cost_at(wa)`` the cost 1/2||r||^2 at a trial point as an SX expression. Returns
    ``[w_next, D, GA, dec, cost, cost_next, step_inf, pg_inf, alpha, n_active, converged]``.
    """
    nv = w.numel()
    J = ca.jacobian(res, w)
    g = J.T @ res
    H = J.T @ J
    H = ca.triu(H) + ca.triu(H, False).T  # exactly symmetric values and structure
    H = H + ca.SX(ca.Sparsity.diag(nv), 0)  # diagonal structurally present
    hd = ca.diag(H)
    pg_inf = ca.mmax(ca.fabs(w - _clip(w - g / hd, LB, UB)))
    eps = ca.fmin(eps_active, pg_inf)
    act = ca.logic_or(ca.logic_and(w <= LB + eps, g > 0), ca.logic_and(w >= UB - eps, g < 0))
    free = 1 - act
    # reduced system: rows/columns of the active variables replaced by the identity, rhs 0
    Hr = ca.diag(free) @ H @ ca.diag(free) + ca.diag(act)
    D, LT, perm = ca.ldl(Hr, amd)
    d_free = ca.ldl_solve(-free * g, D, LT, perm)
    d = free * d_free - act * g / hd  # active variables: scaled gradient step onto their bound
    w1 = _clip(w + d, LB, UB)
    step_inf = ca.mmax(ca.fabs(w1 - w))
    f0 = 0.5 * ca.dot(res, res)
    dec = -ca.dot(free * g, d)  # = g_f^T Hr^-1 g_f >= 0
    GA = act * g
    f1 = cost_at(w1)
    ok = ca.logic_or(_armijo(f0, f1, 1.0, dec, GA, w, w1, ls_sigma, ls_rtol), step_inf <= small_step)
    w_next = ca.if_else(ok, w1, w)
    converged = ca.logic_and(step_inf <= tol, pg_inf <= tol)
    return [w_next, d, GA, dec, f0, ca.if_else(ok, f1, f0), step_inf, pg_inf, ca.if_else(ok, 1.0, 0.0),
            ca.sum1(act), converged]


def _backtrack(w, d, GA, dec, f0, alpha, LB, UB, cost_at, ls_sigma=LS_SIGMA, ls_rtol=LS_RTOL):
    wa = _clip(w + alpha * d, LB, UB)
    fa = cost_at(wa)
    return [wa, fa, _armijo(f0, fa, alpha, dec, GA, w, wa, ls_sigma, ls_rtol)]


def projected_gn_functions(residual: ca.Function, name: str = "pgn", **options) -> tuple[ca.Function, ca.Function]:
    """The same projected Gauss-Newton pair for any least squares ``1/2 ||r(w, p)||^2``, lb <= w <= ub.

    ``residual``: an SX Function ``(w, *params) -> r`` with w a column. Returns the iteration Function
    ``(w, *params, lb, ub, tol) -> (w_next, D, GA, dec, cost, cost_next, step_inf, pg_inf, alpha, n_active,
    converged)`` and the backtracking Function ``(w, D, GA, dec, cost, alpha, *params, lb, ub) -> (w_trial,
    cost_trial, ok)``, built by the very code of :func:`gn_iteration_function` (to test the bound
    handling on small hand-made problems with :func:`projected_gn_loop`). ``options``: ls_sigma,
    eps_active, ls_rtol, small_step, amd.
    """
    ins = residual.sx_in()
    w, params = ins[0], ins[1:]
    n = w.numel()
    lb, ub, tol = ca.SX.sym("lb", n), ca.SX.sym("ub", n), ca.SX.sym("tol")
    res = residual(w, *params)
    cost_f = ca.Function("cost", [w, *params], [0.5 * ca.dot(res, res)])
    cost_at = lambda wa: cost_f(wa, *params)  # noqa: E731
    outs = _projected_gn(w, res, lb, ub, tol, cost_at, **options)
    names = [residual.name_in(i) for i in range(residual.n_in())]
    it = ca.Function(name + "_iter", [w, *params, lb, ub, tol], outs, [*names, "lb", "ub", "tol"],
                     ["w_next", *_GN_OUT])
    d, GA, dec, f0, alpha = ca.SX.sym("D", n), ca.SX.sym("GA", n), ca.SX.sym("dec"), ca.SX.sym("cost"), ca.SX.sym("a")
    bt_opts = {k: v for k, v in options.items() if k in ("ls_sigma", "ls_rtol")}
    bt = ca.Function(name + "_backtrack", [w, d, GA, dec, f0, alpha, *params, lb, ub],
                     _backtrack(w, d, GA, dec, f0, alpha, lb, ub, cost_at, **bt_opts),
                     [names[0], *_BT_IN, *names[1:], "lb", "ub"], ["w_trial", *_BT_OUT])
    return it, bt


def gn_iteration_function(model: Model, N: int, eps_active: float = EPS_ACTIVE, small_step: float = SMALL_STEP,
                          amd: bool = False) -> ca.Function:
    """One projected Gauss-Newton iteration on the window NLP, as a single self-contained SX Function.

    ``mhe_gn_iter(X, U, DT, Z, M, node, xbar, Lbar, q, r, lb, ub, p, tol)
    -> (X_next, D, GA, dec, cost, cost_next, step_inf, pg_inf, alpha, n_active, converged)``

    Inputs: ``X`` (nx, N+1) the current iterate, which must satisfy ``lb <= X <= ub`` (the driver
    projects its warm start); the window data as in :class:`Window` (``DT`` and ``node`` as rows
    (1, N+1), ``lb``/``ub`` (nx,) applied to every node); ``tol`` the convergence tolerance. Pure SX:
    plain C without work memory beyond CasADi's own.

    With r, J = dr/dw (sparse, banded), g = J^T r, H = J^T J (block tridiagonal), w = vec(X):

    1. scaled projected gradient ``pg_inf = max |w - clip(w - g / diag(H), lb, ub)|`` (state units; 0
       exactly at a KKT point of the bounded least squares);
    2. active set (Bertsekas 1982): ``i`` with ``w_i <= lb_i + eps`` and ``g_i > 0``, or ``w_i >= ub_i - eps``
       and ``g_i < 0``, ``eps = min(eps_active, pg_inf)``;
    3. reduced GN system: rows/columns of the active variables replaced by the identity, rhs 0; solved
       with ``casadi.ldl`` + ``casadi.ldl_solve`` (sparse symbolic LDL^T without pivoting: the reduced
       matrix is positive definite because J has full column rank, the arrival/pin and process blocks
       being invertible); the active variables take the diagonally scaled gradient step ``-g_i / H_ii``
       (towards and, after projection, onto their bound). ``D`` is this direction;
    4. full step on the projection arc ``w(1) = clip(w + D, lb, ub)``, accepted (``alpha = 1``,
       ``X_next = w(1)``) when it passes Bertsekas' Armijo test ``f(w) - f(w(a)) >= sigma (a dec +
       GA . (w - w(a))) - ls_rtol (1 + |f(w)|)`` with ``dec = -g_free . D >= 0``, ``GA = g`` on the active
       set (0 elsewhere), sigma = 1e-4, ls_rtol = 1e-12; also accepted when ``step_inf <= small_step``
       (1e-6): near the solution the true decrease (~ step^2 times the weights) is below the rounding
       of f (~1e-10 here: 1e-4 m measurement stds on positions of tens of metres), so an Armijo test
       would stall there; GN is locally contracting on these small-residual problems and the driver's
       convergence test checks the contraction. Rejected: ``alpha = 0``, ``X_next = X``, and the driver
       backtracks along the arc with :func:`gn_backtrack_function` (``D, GA, dec, cost`` are outputs for
       that);
    5. other outputs: ``cost`` at X, ``cost_next`` at X_next, ``step_inf = max |w(1) - w|`` (the projected
       full GN step), ``pg_inf``, the number of active variables, and ``converged`` (1 when
       ``step_inf <= tol`` and ``pg_inf <= tol``).

    Measured on the scenarios: the full step is accepted in all but 1 of ~60,000 iterations.
    """

    def build():
        X, p = _symbols(model, N)
        lb, ub = p[9], p[10]
        tol = ca.SX.sym("tol")
        res = _residual(model, N, X, p)
        cost_f = cost_function(model, N)
        outs = _projected_gn(ca.vec(X), res, ca.repmat(lb, N + 1, 1), ca.repmat(ub, N + 1, 1), tol,
                             lambda wa: cost_f(ca.reshape(wa, model.nx, N + 1), *p), eps_active=eps_active,
                             small_step=small_step, amd=amd)
        for i in (0, 1, 2):  # X_next, D, GA as (nx, N+1)
            outs[i] = ca.reshape(outs[i], model.nx, N + 1)
        outs = ca.cse(outs)  # one evaluation per distinct subexpression (trig of the RK4 stages, Jacobian)
        return ca.Function("mhe_gn_iter", [X, *p, tol], outs, ["X", *_PARAM_NAMES, "tol"], ["X_next", *_GN_OUT])

    return _cached(("gn", _model_key(model), N, eps_active, small_step, amd), build)


def gn_backtrack_function(model: Model, N: int) -> ca.Function:
    """One backtracking trial on the projection arc, the companion of :func:`gn_iteration_function`.

    ``mhe_gn_backtrack(X, D, GA, dec, cost, alpha, U, DT, Z, M, node, xbar, Lbar, q, r, lb, ub, p)
    -> (X_trial, cost_trial, ok)``: ``X_trial = clip(X + alpha D, lb, ub)``, its cost, and Bertsekas'
    Armijo test (as in the iteration Function) with ``D, GA, dec, cost`` the iteration's outputs at X.
    The driver (:func:`solve_window_gn`, and the C runtime) calls it with ``alpha = beta, beta^2, ..``
    only when the iteration rejected its full step, so an iteration costs one trial evaluation.
    """

    def build():
        X, p = _symbols(model, N)
        lb, ub = p[9], p[10]
        nx = model.nx
        D, GA = ca.SX.sym("D", nx, N + 1), ca.SX.sym("GA", nx, N + 1)
        dec, f0, alpha = ca.SX.sym("dec"), ca.SX.sym("cost"), ca.SX.sym("alpha")
        cost_f = cost_function(model, N)
        outs = _backtrack(ca.vec(X), ca.vec(D), ca.vec(GA), dec, f0, alpha, ca.repmat(lb, N + 1, 1),
                          ca.repmat(ub, N + 1, 1), lambda wa: cost_f(ca.reshape(wa, nx, N + 1), *p))
        outs[0] = ca.reshape(outs[0], nx, N + 1)
        outs = ca.cse(outs)
        return ca.Function("mhe_gn_backtrack", [X, D, GA, dec, f0, alpha, *p], outs,
                           ["X", *_BT_IN, *_PARAM_NAMES], ["X_trial", *_BT_OUT])

    return _cached(("bt", _model_key(model), N), build)


# ------------------------------------------------------------------------------------------------
# Reference solver: IPOPT on the same NLP
# ------------------------------------------------------------------------------------------------
def _ipopt_solver(model: Model, N: int, tol: float, max_iter: int):
    def build():
        Y = ca.SX.sym("Y", model.nx, N + 1)
        s = ca.SX.sym("scale", model.nx)
        _, p = _symbols(model, N)
        res = _residual(model, N, Y * ca.repmat(s, 1, N + 1), p)
        nlp = {"x": ca.vec(Y), "p": ca.vertcat(s, *[ca.vec(a) for a in p]), "f": 0.5 * ca.dot(res, res)}
        opts = {"print_time": False,
                "ipopt": {"print_level": 0, "sb": "yes", "tol": tol, "max_iter": max_iter,
                          "mu_strategy": "monotone", "mu_init": 1e-3, "bound_relax_factor": 0.0,
                          "hessian_approximation": "exact"}}
        return ca.nlpsol("mhe_ipopt", "ipopt", nlp, opts)

    return _cached(("ipopt", _model_key(model), N, tol, max_iter), build)


#: IPOPT exits counted as solved. ``Search_Direction_Becomes_Too_Small`` is its exit when the primal
#: step is below machine precision relative to x (the iterate no longer moves); measured on the
#: scenarios, such solutions agree with a tightly converged GN solution to ~1e-13.
IPOPT_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small")


def ipopt_scale(window: Window) -> np.ndarray:
    """Per-state variable scale of the IPOPT problem: ``sqrt(q dt_mean)``, the process noise std per step."""
    dt = window.DT[1:][window.node[:-1] > 0]
    return np.sqrt(window.q * (np.mean(dt) if dt.size else np.mean(window.DT)))


def solve_window_ipopt(model: Model, window: Window, tol: float = 1e-12, max_iter: int = 100):
    """Solve one window NLP with IPOPT (exact Hessian of the cost, not GN) from the window's ``X0``.

    The same NLP in scaled variables ``X = diag(s) Y`` with ``s = sqrt(q dt)`` per state
    (:func:`ipopt_scale`): the process weights make the curvature of the unscaled problem ~1e3-1e8
    per variable, which IPOPT's tolerances (on the gradient) cannot resolve (it then exits on its
    iteration limit or a too small search direction); scaled, ``tol = 1e-12`` is meaningful. Options:
    monotone barrier from mu_init = 1e-3 (the start is a warm start), no bound relaxation, IPOPT's
    default acceptable level (15 consecutive iterations at 1e-6), ``max_iter`` iterations. Measured
    on the scenarios against a GN solution converged to 1e-13: within 1e-10 (interior point: an active
    bound is approached to ~1e-8, since IPOPT's complementarity test is on the multiplier times the
    distance). Tightening the acceptable level or the complementarity tolerance made IPOPT hit its
    iteration limit without a more accurate answer.

    Returns ``(X, solved, stats)``: the (nx, N+1) solution, whether IPOPT's exit is in
    :data:`IPOPT_SOLVED`, and its stats dict (``return_status``, ``iter_count``). The reference oracle
    of the Gauss-Newton solver: same residual, same bounds, independent algorithm (interior point).
    """
    N = window.N
    solver = _ipopt_solver(model, N, tol, max_iter)
    s = ipopt_scale(window)
    pvec = np.concatenate([s] + [np.asarray(a, dtype=float).reshape(-1, order="F") for a in window.params()])
    lbx = np.tile(window.lb / s, N + 1)
    ubx = np.tile(window.ub / s, N + 1)
    sol = solver(x0=(window.X0 / s[:, None]).reshape(-1, order="F"), p=pvec, lbx=lbx, ubx=ubx)
    st = solver.stats()
    X = np.asarray(sol["x"].full()).reshape(model.nx, N + 1, order="F") * s[:, None]
    X = np.clip(X, window.lb[:, None], window.ub[:, None])  # rounding of the scaling at a bound
    return X, st["return_status"] in IPOPT_SOLVED, st


# ------------------------------------------------------------------------------------------------
# Gauss-Newton driver (the loop the C runtime will run)
# ------------------------------------------------------------------------------------------------
def projected_gn_loop(iterate, backtrack, X0, lb, ub, tol: float, max_iter: int = _DEFAULT.max_iter,
                      n_ls: int = _DEFAULT.n_ls, ls_beta: float = _DEFAULT.ls_beta, max_rate: float = _DEFAULT.max_rate,
                      est_factor: float | None = _DEFAULT.est_factor):
    """The driver loop of the projected Gauss-Newton pair (the loop the C runtime runs).

    ``iterate(X) -> outputs of the iteration Function`` (X_next first, then :data:`_GN_OUT`) and
    ``backtrack(X, D, GA, dec, cost, alpha) -> (X_trial, cost_trial, ok)``. Per iteration: one call of
    ``iterate``; if its full step was rejected (``alpha = 0``), up to ``n_ls - 1`` backtracking trials
    ``alpha = ls_beta, ls_beta^2, ..`` (the first passing one is taken; none: stalled, stop, not
    converged). Converged when the iteration reports ``converged`` (projected full step and scaled
    projected gradient <= tol, in state units) and, if there was a previous iteration, the step
    contracted (``step_inf <= max_rate * previous step_inf``: GN converges linearly, so the error left
    after the step is about ``rate / (1 - rate) * step_inf``) or the previous step was already <= tol
    (two steps in a row at the rounding floor); the iteration's X_next is kept. A non-finite iterate
    stops the loop, not converged. Returns ``(X, converged, iterations, info)``, info = the last
    iteration's outputs (plus ``alpha`` as taken).

    Also converged (``est_factor`` not None): after two full steps in a row (alpha = 1 both), when
    every row of X (a state over the window's nodes; each entry for a column X) contracted,
    ``theta_r = max_j |step_rj| / max_j |previous step_rj| <= max_rate`` (0 where the step is 0),
    and the error left estimated row by row, ``max_r theta_r / (1 - theta_r) max_j |step_rj|``, is
    <= ``est_factor * tol`` (the a-posteriori estimate of Newton-type iterations, e.g. Hairer & Wanner,
    "Solving ODEs II", IV.8, taken per state because the states converge at different rates: a
    single max-norm ratio mixes metres and slips and under-estimated the slow slip rows 30x on the
    stop-and-go windows). Typical MHE windows: steps 1e-2, 5e-6, 1e-9 (rate ~1e-3): the second step
    already leaves ~1e-9, so the third iteration is skipped. Measured on the p001/p000 scenarios
    (est_factor 0.1, tol 1e-7): error vs a GN solution converged to 1e-13 at most 2.6e-8, 2.7-2.9
    iterations per window instead of 3.0; with the default (:attr:`MHEOptions.est_factor`): see there.
    The keyword defaults are :class:`MHEOptions`'.
    """
    X = np.clip(np.asarray(X0, dtype=float), lb, ub)
    info = {}
    converged = False
    prev_step = None
    prev_row = None  # per-row max |step| of the previous iteration when it was a full step, else None
    n = 0
    taken = 0  # iterations whose step was taken
    for n in range(1, max_iter + 1):
        out = iterate(X)
        X_next = _as_array(out[0])
        info = dict(zip(_GN_OUT, out[1:]))
        for key in _GN_OUT[3:]:
            info[key] = float(info[key])
        if not np.all(np.isfinite(X_next)) or not np.isfinite(info["step_inf"]):
            converged = False
            break
        if info["alpha"] == 0.0:
            alpha = 1.0
            for _ in range(n_ls - 1):
                alpha *= ls_beta
                Xa, fa, ok = backtrack(X, info["D"], info["GA"], info["dec"], info["cost"], alpha)
                if float(ok):
                    X_next, info["alpha"], info["cost_next"] = _as_array(Xa), alpha, float(fa)
                    break
            if info["alpha"] == 0.0:
                break  # stalled
        row = np.max(np.abs(X_next - X), axis=1) if X.ndim == 2 else np.abs(X_next - X)
        X = X_next
        taken += 1
        converged = bool(info["converged"]) and (prev_step is None or info["step_inf"] <= max_rate * prev_step
                                                 or prev_step <= tol)
        full = info["alpha"] == 1.0
        if not converged and est_factor is not None and full and prev_row is not None:
            theta = np.where(row == 0, 0.0, row / np.where(prev_row == 0, 1.0, prev_row))
            theta[(row > 0) & (prev_row == 0)] = np.inf
            if np.all(theta <= max_rate):
                converged = bool(np.max(theta / (1 - theta) * row) <= est_factor * tol)
        if converged:
            break
        prev_step = info["step_inf"]
        prev_row = row if full else None
    for key in ("D", "GA", "dec"):
        info.pop(key, None)
    info["taken"] = taken
    return X, converged, n, info


def solve_window_gn(model: Model, window: Window, options: MHEOptions = _DEFAULT, iteration=None, backtrack=None):
    """Solve one window with the projected Gauss-Newton pair and :func:`projected_gn_loop` with the
    loop settings of ``options`` (its N is the window's).

    Starts from ``window.X0`` projected onto the bounds. Returns ``(X, converged, iterations, info)``.
    """
    it = iteration or gn_iteration_function(model, window.N)
    bt = backtrack or gn_backtrack_function(model, window.N)
    params = window.params()
    lb = np.tile(window.lb.reshape(-1, 1), (1, window.N + 1))
    ub = np.tile(window.ub.reshape(-1, 1), (1, window.N + 1))
    o = options
    return projected_gn_loop(lambda X: it(X, *params, o.tol),
                             lambda X, D, GA, dec, f0, a: bt(X, D, GA, dec, f0, a, *params),
                             window.X0, lb, ub, o.tol, o.max_iter, o.n_ls, o.ls_beta, o.max_rate, o.est_factor)


# ------------------------------------------------------------------------------------------------
# Structured solver: the window stage by stage (what runtime_c/src/mhe.c runs, operation for operation)
# ------------------------------------------------------------------------------------------------
class StructuredGN:
    """The projected Gauss-Newton iteration of :func:`_projected_gn` on one window, assembled from the
    stage Functions (:func:`stage_functions`) and solved by their block Cholesky kernels, in the order
    of operations of the C runtime (runtime_c/src/mhe.c), so that the two agree to rounding: the sums
    that the C makes sequentially (cost, ``dec``, the Armijo prediction) are made sequentially here too.

    ``iterate(X, rti)`` returns the outputs of :func:`gn_iteration_function` (as numpy arrays and floats,
    for :func:`projected_gn_loop`); ``backtrack`` the trial of :func:`gn_backtrack_function`. The full
    step's cost comes from ``mhe_stage`` (the C evaluates the whole stage at the trial, the next
    iteration's system), a backtracking trial's from ``mhe_stage_cost``. With ``rti`` the full projected
    step is taken without a line search (``alpha`` 1, ``cost_next`` the cost at X).
    """

    def __init__(self, model: Model, window: Window, options: MHEOptions = _DEFAULT):
        self.m, self.w, self.o = model, window, options
        self.fs = stage_functions(model)
        N = window.N
        self.stage_map, self.cost_map, self.solve = _window_functions(model, N)
        w = window
        rep = lambda v: np.tile(np.asarray(v, float).reshape(-1, 1), (1, N))  # noqa: E731
        self.stage_data = [ca.DM(a) for a in (w.U[:, 1:], w.DT[1:].reshape(1, -1), w.Z[:, 1:], w.M[:, 1:],
                                              w.node[1:].reshape(1, -1), rep(w.xbar), rep(w.q), rep(w.r), rep(w.p))]
        self.arrival_data = [ca.DM(w.xbar), ca.DM(w.Lbar)]

    def _stages(self, f, X, *extra):
        return [np.asarray(o.full()) for o in f.call([ca.DM(X[:, :-1]), ca.DM(X[:, 1:]), *self.stage_data, *extra])]

    def cost(self, X) -> float:
        """The window cost: arrival, then the stages in order (sequential sum)."""
        f = float(self.fs["mhe_arrival_cost"].call([ca.DM(X[:, 0]), *self.arrival_data])[0])
        for c in self._stages(self.cost_map, X)[0].reshape(-1):
            f += float(c)
        return f

    def system(self, X):
        """(cost, G, Hc, Hp, He) at X: gradient (nx, N+1) and the blocks of J^T J (lists of nx x nx)."""
        nx, N = self.m.nx, self.w.N
        ca_, ga, Ha = (np.asarray(o.full()) for o in self.fs["mhe_arrival"].call([ca.DM(X[:, 0]), *self.arrival_data]))
        # g_acc 0: g_prev = 0 + A^T r, added below as the C's mhe_stage adds it (the same sum but for the
        # sign of a zero)
        costs, gp, gc, Hpp, Hpc, Hcc = self._stages(self.stage_map, X, ca.DM.zeros(nx, N))
        f = ca_.item()
        G = np.zeros((nx, N + 1))
        G[:, 0] = ga.reshape(-1)
        for j in range(1, N + 1):
            f += float(costs[0, j - 1])
            G[:, j - 1] += gp[:, j - 1]
            G[:, j] = gc[:, j - 1]
        blk = lambda M, j: np.array(M[:, (j - 1) * nx:j * nx])  # noqa: E731
        Hc = [Ha] + [blk(Hcc, j) for j in range(1, N + 1)]
        Hp = [blk(Hpp, j) for j in range(1, N + 1)] + [np.zeros((nx, nx))]
        He = [None] + [blk(Hpc, j) for j in range(1, N + 1)]
        return f, G, Hc, Hp, He

    def armijo(self, X, Xa, GA, dec, f0, fa, a) -> bool:
        pred = a * dec
        for gi, xi, xa in zip(GA.T.reshape(-1), X.T.reshape(-1), Xa.T.reshape(-1)):
            pred += gi * (xi - xa)
        return f0 - fa >= LS_SIGMA * pred - LS_RTOL * (1 + abs(f0))

    def iterate(self, X, tol, rti=False):
        nx, nn = self.m.nx, self.w.N + 1
        lb, ub = self.w.lb[:, None], self.w.ub[:, None]
        f0, G, Hc, Hp, He = self.system(X)
        hd = np.column_stack([np.diag(Hc[j]) + np.diag(Hp[j]) for j in range(nn)])
        pg = float(np.max(np.abs(X - _np_clip(X - G / hd, lb, ub))))
        eps = EPS_ACTIVE if EPS_ACTIVE < pg else pg
        act = ((X <= lb + eps) & (G > 0)) | ((X >= ub - eps) & (G < 0))
        B = np.where(act, 0.0, -G)
        for a, j in zip(*np.nonzero(act)):  # the reduced system: rows and columns a of node j the identity's
            Hc[j][a, :] = Hc[j][:, a] = 0.0
            Hc[j][a, a] = 1.0
            Hp[j][a, :] = Hp[j][:, a] = 0.0
            if j > 0:
                He[j][:, a] = 0.0
            if j < nn - 1:
                He[j + 1][a, :] = 0.0
        He[0] = np.zeros((nx, nx))
        D, piv = (np.asarray(v.full()) for v in self.solve.call([ca.DM(np.hstack(Hc)), ca.DM(np.hstack(Hp)),
                                                                    ca.DM(np.hstack(He)), ca.DM(B)]))
        nan = np.nan
        if not np.all(piv > 0):  # not positive definite: a failed iteration (the driver stops, not converged)
            return [X, np.zeros_like(X), np.zeros_like(X), nan, f0, nan, nan, pg, 1.0, float(act.sum()), 0.0]
        GA = np.zeros((nx, nn))
        dec = 0.0
        for a in range(nx):  # state by state (the C's order)
            for j in range(nn):
                if act[a, j]:
                    D[a, j] = -G[a, j] / hd[a, j]
                    GA[a, j] = G[a, j]
                else:
                    dec -= G[a, j] * D[a, j]
        X1 = _np_clip(X + D, lb, ub)
        step = float(np.max(np.abs(X1 - X)))
        if rti:
            f1, alpha = f0, 1.0
        else:
            f1 = self.system(X1)[0]
            alpha = 1.0 if (self.armijo(X, X1, GA, dec, f0, f1, 1.0) or step <= SMALL_STEP) else 0.0
        conv = step <= tol and pg <= tol
        X_next = X1 if alpha == 1.0 else X
        return [X_next, D, GA, dec, f0, f1 if alpha else f0, step, pg, alpha, float(act.sum()), float(conv)]

    def backtrack(self, X, D, GA, dec, f0, a):
        D, GA = _as_array(D), _as_array(GA)
        dec, f0 = float(dec), float(f0)
        Xa = _np_clip(X + a * D, self.w.lb[:, None], self.w.ub[:, None])
        fa = self.cost(Xa)
        return Xa, fa, float(self.armijo(X, Xa, GA, dec, f0, fa, a))


def _window_functions(model: Model, N: int):
    def build():
        fs = stage_functions(model)
        return fs["mhe_stage"].map(N), fs["mhe_stage_cost"].map(N), block_solve_function(model, N)

    return _cached(("window_functions", _model_key(model), N), build)


def _as_array(v) -> np.ndarray:
    """numpy array of a casadi.DM (the SX Functions' outputs) or an array (StructuredGN's)."""
    return np.asarray(v.full()) if hasattr(v, "full") else np.asarray(v, dtype=float)


def _np_clip(v, lo, hi):
    """casadi's fmin(fmax(v, lo), hi), the C runtime's mhe_clip."""
    return np.minimum(np.maximum(v, lo), hi)


def solve_window_structured(model: Model, window: Window, options: MHEOptions = _DEFAULT):
    """Solve one window with :class:`StructuredGN` and :func:`projected_gn_loop` (the loop settings of
    ``options``; its ``rti``: one iteration, its full projected step taken). Returns ``(X, converged,
    iterations, info)`` as :func:`solve_window_gn`; with rti, converged = the step was taken."""
    s = StructuredGN(model, window, options)
    o = options
    X0 = _np_clip(np.asarray(window.X0, float), window.lb[:, None], window.ub[:, None])
    if o.rti:
        out = s.iterate(X0, o.tol, rti=True)
        X = out[0]
        info = {k: float(v) for k, v in zip(_GN_OUT[3:], out[4:])}
        ok = bool(np.all(np.isfinite(X))) and np.isfinite(info["step_inf"])
        info["taken"] = int(ok)
        return (X if ok else X0), ok, 1, info
    return projected_gn_loop(lambda X: s.iterate(X, o.tol), s.backtrack, X0, window.lb[:, None] + 0 * X0,
                             window.ub[:, None] + 0 * X0, o.tol, o.max_iter, o.n_ls, o.ls_beta, o.max_rate,
                             o.est_factor)


# ------------------------------------------------------------------------------------------------
# Runner
# ------------------------------------------------------------------------------------------------
class MHE(Estimator):
    """Moving horizon estimator runner (name ``"mhe"``); same reset/step/run API as the EKF.

    ``MHE(model, tuning=None, bounds=None, options=None, **overrides)``

    - ``tuning``: the shared :class:`~slipest.models.estimator.Tuning` (q for the window's process
      weights and the arrival EKF, r for the measurement weights, P0 for the first arrival cost);
    - ``bounds``: ``(lo, hi)`` arrays of nx values (``-inf``/``inf`` for none), default
      ``model.slip_bounds()``;
    - ``options``: :class:`MHEOptions` (window N, solver, iteration budget, tolerance, line search,
      q_floor, est_factor; None: the defaults); keyword ``overrides`` replace single fields
      (``MHE(model, N=10, max_iter=3)``). The settings are also attributes (``mhe.N``, ``mhe.tol`` ...);
    - ``x0``, ``P0``, ``z0``: the initial state, as :class:`slipest.models.ekf.EKF`'s.

    Window layout: node 0 always holds the oldest sample of the window (the arrival node). Before
    N+1 samples exist, sample s sits at node s and the trailing nodes are inactive (``node`` 0:
    pinned, decoupled, no data); from then on the window slides by one sample per step. The estimate
    after a step is the state at the newest sample's node. Before the window is full the arrival
    cost is the reset's ``(x0, P0)`` at sample 0.

    Per step: one EKF step (the arrival-cost covariance recursion and the fallback estimate, see the
    module docstring), with the newest measurement gated first (``health``, :mod:`slipest.models.health`):
    each measurement group is tested against this EKF's prediction from the previous estimate, the
    only prediction of the new sample before the window is solved, and a rejected group is masked in
    the EKF step and in the window's newest node, so it never enters the least squares (gating inside
    the window would need its residuals at a solution it is part of); the divergence test takes this
    EKF step's NIS. Then the window built and warm-started (the previous solution shifted by one node,
    the new node predicted with ``f_disc`` from the previous newest node, inactive nodes at x_bar,
    all projected onto the bounds), then GN iterations (or IPOPT). Not converged: the estimate is the
    EKF's (``Status.NOT_CONVERGED``); the window iterate is still kept as the next warm start.

    Solver "gn": :func:`solve_window_structured` (the window stage by stage, as the C runtime; the
    whole-window SX iteration :func:`gn_iteration_function` / :func:`solve_window_gn` is its
    independent reference in the tests). Attributes: :attr:`cost_function`
    (:func:`cost_function`), :attr:`residual_function`, :attr:`ekf_function`
    (:func:`slipest.models.ekf.ekf_step_function`, the arrival-cost / fallback step).
    :meth:`last_window` returns the last window's NLP data (for :func:`solve_window_ipopt`).
    Step ``info``: ``iterations``, ``converged``, ``cost``, ``x_ekf`` (the fallback estimate),
    ``P_bar_diag`` (diagonal of the arrival covariance used), ``n_active`` (active bounds at the end).
    With ``rti=True`` (:attr:`MHEOptions.rti`) one iteration per step; ``converged`` then says its step was taken.
    """

    name = "mhe"
    #: Its options (keywords of the constructor too).
    options_class = MHEOptions

    def __init__(self, model: Model, tuning: Tuning | None = None, bounds=None, options: MHEOptions | None = None,
                 health: HealthOptions | None = None, *, x0=None, P0=None, z0=None, **overrides):
        super().__init__(model)
        self.health = Health(model, health)
        self.tuning = (tuning or default_tuning(model)).check(model)
        self._L0 = checked_covariance(self.tuning.p0, model.nx, "tuning P0 (it weights the arrival cost)")[1]
        self.options = o = options_with(MHEOptions, options, overrides, "MHE")
        self.N, self.solver, self.max_iter, self.tol, self.n_ls = o.N, o.solver, o.max_iter, o.tol, o.n_ls
        self.q_floor, self.est_factor = o.q_floor, o.est_factor
        nx = model.nx
        lo, hi = model.slip_bounds() if bounds is None else bounds
        lo = np.asarray(lo, dtype=float).reshape(-1)
        hi = np.asarray(hi, dtype=float).reshape(-1)
        if lo.shape != (nx,) or hi.shape != (nx,) or np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
            raise InputError(f"bounds: expected two arrays of {nx} values (lo, hi) with lo <= hi")
        self.lb, self.ub = lo, hi
        self.q_window = np.maximum(self.tuning.q, self.q_floor)
        self.cost_function = cost_function(model, self.N)
        self.residual_function = residual_function(model, self.N)
        self.ekf_function = ekf_step_function(model)
        self.gate_function = ekf_gate_function(model)
        self._window = None
        self._set_initial(x0, z0, P0=P0)

    # -- state ---------------------------------------------------------------------------------
    def _reset(self, x0):
        N, m = self.N, self.model
        self.health.reset()
        self.count = 1  # samples in the window (sample 0 = the reset)
        self.U = np.zeros((m.nu, N + 1))
        self.DT = np.ones(N + 1)
        self.Z = np.zeros((m.nz, N + 1))
        self.M = np.zeros((m.nz, N + 1))
        self.Xhat = np.tile(x0.reshape(-1, 1), (1, N + 1))  # filtered estimate per window sample
        self.Lbuf = np.tile(self._L0[:, :, None], (1, 1, N + 1))  # EKF covariance factor per window sample
        self.Xwin = np.tile(x0.reshape(-1, 1), (1, N + 1))  # last window solution (warm start)
        self.x = x0.copy()
        self._window = None

    def reset(self, x0=None, z0=None, P0=None):
        """As :meth:`Estimator.reset`, optionally with the first arrival covariance P0 (default tuning.p0):
        finite, symmetric and positive definite by its Cholesky factor (it weights the arrival cost)."""
        if P0 is not None:
            _, L0 = checked_covariance(P0, self.model.nx, "P0")
        super().reset(x0=x0, z0=z0)
        if P0 is not None:
            self.Lbuf[:] = L0[:, :, None]

    def state_estimate(self):
        return self.x.copy()

    def last_window(self) -> Window | None:
        """The last step's window NLP (a copy): initial guess, data, arrival cost, bounds, solution."""
        return None if self._window is None else self._window.copy()

    # -- one step --------------------------------------------------------------------------------
    def _step(self, u, z, dt, mask, r=None):
        m, N = self.model, self.N
        q = self.tuning.q
        # a step's own R: the arrival EKF takes it; the window (one R for all nodes) weights this node's
        # residuals by sqrt(r / r_k) through its mask column (the same cost as a per-node R)
        weight_scale = None if r is None else np.sqrt(self.tuning.r / r)
        r = self.tuning.r if r is None else r
        # EKF step from the previous estimate: arrival covariance recursion and fallback estimate; the
        # newest measurement is gated against this prediction before it enters the window
        L_prev = self.Lbuf[:, :, self.count - 1]
        x_ekf, L_new, nis, obs = self._arrival_step(L_prev, u, z, mask, dt, r)
        plan = self.health.plan(mask)
        mask_used = mask
        if plan.needs_gate(nis):
            group_nis = np.array(self.gate_function(self.x, L_prev, u, z, mask, dt, q, r, m.p).full()).reshape(-1)
            mask_used = plan.gate(group_nis)
            if np.any(mask_used != mask):
                z = np.where(mask_used == 1, z, 0.0)
                x_ekf, L_new, nis, obs = self._arrival_step(L_prev, u, z, mask_used, dt, r)
        else:
            plan.passed()
        any_measurement = bool(np.any(mask))
        mask = mask_used
        weight = mask if weight_scale is None else mask * weight_scale

        full = self.count == N + 1
        c = N if full else self.count  # node of the new sample

        def put(a, col):
            a = a.copy()
            if full:
                a[..., :-1] = a[..., 1:]
            a[..., c] = col
            return a

        U, DT, Z, M = put(self.U, u), put(self.DT, dt), put(self.Z, z), put(self.M, weight)
        # a held slip moving again: the arrival EKF's covariance gets its prior back (health.start_reopen_s),
        # after the held test below has read the step's own
        L_held = L_new
        if plan.starts(obs, dt):
            L_new, _ = plan.reopened_factor(L_new, np.zeros((m.nx, m.nx)),
                                            self.tuning.p0)
        Lbuf = put(self.Lbuf, L_new)
        Xhat = put(self.Xhat, x_ekf)  # newest column replaced by the MHE estimate below
        xbar, Lbar = Xhat[:, 0].copy(), Lbuf[:, :, 0].copy()
        node = np.zeros(N + 1)
        node[: c + 1] = 1
        M_win = M * node
        M_win[:, 0] = 0.0  # the arrival node's measurement is inside the filtered prior
        # warm start: previous solution shifted, new node predicted, inactive nodes at xbar, projected
        x_pred = m.f_disc(self.Xwin[:, c - 1 + (1 if full else 0)], u, dt, m.p).full().reshape(-1)
        X0 = put(self.Xwin, x_pred)
        X0[:, c + 1:] = xbar[:, None]
        X0 = np.clip(X0, self.lb[:, None], self.ub[:, None])
        win = Window(X0=X0, U=U, DT=DT, Z=Z, M=M_win, node=node, xbar=xbar, Lbar=Lbar, q=self.q_window.copy(),
                     r=np.array(self.tuning.r, dtype=float), lb=self.lb.copy(), ub=self.ub.copy(), p=m.p.copy())
        if self.solver == "gn":
            X, converged, iters, gn_info = solve_window_structured(m, win, self.options)
            cost = gn_info.get("cost_next", np.nan)
        else:
            X, converged, st = solve_window_ipopt(m, win, max_iter=max(self.max_iter, 100))
            iters = int(st.get("iter_count", 0))
            cost = float(self.cost_function(X, *win.params()))
        converged = bool(converged) and bool(np.all(np.isfinite(X)))
        if not np.all(np.isfinite(X)):
            X = X0  # keep a usable warm start
        win.X, win.converged, win.iterations = X.copy(), converged, iters
        status = plan.update(nis, mask)
        held = m.slip_index[obs[m.slip_index] == 0]
        if converged:
            x_new = wrap_masked_np(X[:, c], m.angle_state_mask)
            x_new[held] = self.x[held]  # unobservable now: held, as the EKF does
        else:
            x_new = x_ekf
            status |= Status.NOT_CONVERGED
        # held, stopped or unobservable by design: the arrival EKF's test (the same information)
        status |= held_status(m, L_prev, factor_diag(L_held.reshape(m.nx, m.nx, order="F")), q, obs, dt,
                              any_measurement)
        if not any_measurement:
            status |= Status.NO_MEASUREMENT
        Xhat[:, c] = x_new
        X_keep = X.copy()
        X_keep[m.angle_state_mask, :] = wrap_angle(X_keep[m.angle_state_mask, :])
        act = int(np.count_nonzero((X[:, : c + 1] <= self.lb[:, None]) | (X[:, : c + 1] >= self.ub[:, None])))

        def commit():
            self.U, self.DT, self.Z, self.M = U, DT, Z, M
            self.Xhat, self.Lbuf, self.Xwin = Xhat, Lbuf, X_keep
            self.x = x_new
            self.count = min(self.count + 1, N + 1)
            self._window = win
            plan.commit()

        info = {"iterations": iters, "converged": converged, "cost": cost, "x_ekf": x_ekf,
                "P_bar_diag": factor_diag(Lbar), "n_active": act, "nis": nis, "mask_used": mask}
        return commit, StepResult(x_new.copy(), status, info)

    def _arrival_step(self, L_prev, u, z, mask, dt, r):
        """The arrival EKF step from the current estimate with measurement variances ``r``: (x_ekf,
        L_new, nis, obs), or FloatingPointError (state kept)."""
        out = self.ekf_function(self.x, L_prev, u, z, mask, dt, self.tuning.q, r, self.model.p)
        x_ekf, L_new, _, _, nis, obs, min_pivot = (np.array(o.full()) for o in out)
        if not min_pivot.item() > 0:
            raise FloatingPointError(f"{self.name}: a covariance of the arrival EKF step is not positive definite "
                                     f"(min_pivot {min_pivot.item():.3g}); state kept")
        if not np.all(np.isfinite(L_new)) or not np.all(np.isfinite(x_ekf)) or not np.isfinite(nis.item()):
            raise FloatingPointError(f"{self.name}: the arrival EKF step is not finite; state kept")
        return x_ekf.reshape(-1), L_new, nis.item(), obs.reshape(-1)


class MHERTI(MHE):
    """The MHE in its real-time iteration mode (name ``"mhe_rti"``): :class:`MHE` with
    :attr:`MHEOptions.rti` on (one Gauss-Newton iteration per step from the shifted window)."""

    name = "mhe_rti"

    def __init__(self, model: Model, tuning: Tuning | None = None, bounds=None, options: MHEOptions | None = None,
                 health: HealthOptions | None = None, *, x0=None, P0=None, z0=None, **overrides):
        if overrides.get("rti", True) is not True or (options is not None and not options.rti and "rti" in overrides):
            raise InputError("mhe_rti: the real-time iteration MHE has rti=True (use mhe for the converged one)")
        overrides["rti"] = True
        super().__init__(model, tuning, bounds, options, health, x0=x0, P0=P0, z0=z0, **overrides)


def wrap_masked_np(v: np.ndarray, angle_mask) -> np.ndarray:
    """Wrap the entries of v flagged in angle_mask to (-pi, pi] (numpy)."""
    out = np.array(v, dtype=float, copy=True)
    out[angle_mask] = wrap_angle(out[angle_mask])
    return out
