"""Moving horizon estimator: the shipped projected Gauss-Newton solver against IPOPT (the oracle),
bound handling against hand-computed KKT points, the EKF arrival cost, held slips, bad inputs and
the non-convergence fallback.

Timing (2-core VM): the whole file runs in about a minute; most of it is IPOPT on every window.
"""

from __future__ import annotations

import dataclasses
import itertools

import casadi as ca
import numpy as np
import pytest

from slipest.models import Model, ModelSpec, get_model
from slipest.models.ekf import EKF, ekf_step_function
from slipest.models.estimator import InputError, Status, Tuning, default_tuning
from slipest.models.mhe import (MHE, MHEOptions, Window, projected_gn_functions, projected_gn_loop, solve_window_gn,
                                solve_window_ipopt, solve_window_structured)

try:
    from slipest.models.scenarios import SCENARIOS, make_scenario
except ImportError:  # pragma: no cover - scenarios are written in parallel
    SCENARIOS, make_scenario = (), None

GN_IPOPT_TOL = 1e-6


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------
def scenario_tuning(sc) -> Tuning:
    """The model's default process/initial tuning with the scenario's measurement std as R."""
    d = default_tuning(sc.model)
    return Tuning(d.process_std, tuple(float(s) for s in sc.meas_std), d.init_std)


def angle_diff(model, A, B):
    """|A - B| with the angle-state rows wrapped (states along axis 0; the window is 2 pi periodic in them)."""
    D = np.abs(np.asarray(A) - np.asarray(B))
    ang = model.angle_state_mask
    D[ang] = np.abs(np.arctan2(np.sin(D[ang]), np.cos(D[ang])))
    return D


def simulate(model, t, U, x0, slip_fn=None, meas_std=None, seed=0):
    """Truth by the model's own f_disc (slips set per sample by slip_fn), noisy measurements."""
    rng = np.random.default_rng(seed)
    X = np.zeros((t.size, model.nx))
    X[0] = x0
    for k in range(1, t.size):
        x = model.f_disc(X[k - 1], U[k], t[k] - t[k - 1], model.p).full().ravel()
        if slip_fn is not None:
            x[model.slip_index] = slip_fn(t[k])
        X[k] = x
    Z = np.array([model.h(x, u, model.p).full().ravel() for x, u in zip(X, U)])
    if meas_std is not None:
        Z = Z + np.asarray(meas_std) * rng.standard_normal(Z.shape)
    return X, Z


def compare_every_window(model, tuning, t, U, Z, mask, x0, bounds=None, N=20):
    """Run the GN MHE; hand every window to IPOPT. Returns the statistics."""
    mhe = MHE(model, tuning=tuning, N=N, bounds=bounds)
    mhe.reset(x0)
    st = dict(windows=0, gn_converged=0, ipopt_solved=0, compared=0, max_diff=0.0, max_diff_last=0.0,
              bound_windows=0)
    for k in range(1, t.size):
        mhe.step(U[k], Z[k], t[k] - t[k - 1], None if mask is None else mask[k])
        w = mhe.last_window()
        st["windows"] += 1
        st["gn_converged"] += int(w.converged)
        lo, hi = w.lb[:, None], w.ub[:, None]
        active = w.node > 0
        if np.any(((w.X <= lo) | (w.X >= hi))[:, active]):
            st["bound_windows"] += 1
        X_ip, solved, _ = solve_window_ipopt(model, w)
        st["ipopt_solved"] += int(solved)
        if w.converged and solved:
            D = angle_diff(model, w.X, X_ip)[:, active]
            c = int(np.count_nonzero(active)) - 1  # newest node: the estimate
            st["compared"] += 1
            st["max_diff"] = max(st["max_diff"], float(D.max()))
            st["max_diff_last"] = max(st["max_diff_last"], float(angle_diff(model, w.X[:, c], X_ip[:, c]).max()))
    return st


def report(label, st):
    print(f"\n{label}: {st['gn_converged']}/{st['windows']} GN converged, {st['ipopt_solved']} IPOPT solved, "
          f"{st['compared']} compared, max |GN - IPOPT| window {st['max_diff']:.2e}, last state "
          f"{st['max_diff_last']:.2e}, {st['bound_windows']} windows with an active bound")


def check_agreement(st, min_converged=0.97):
    assert st["max_diff"] <= GN_IPOPT_TOL
    assert st["max_diff_last"] <= GN_IPOPT_TOL
    assert st["gn_converged"] >= min_converged * st["windows"]
    assert st["ipopt_solved"] >= 0.97 * st["windows"]
    assert st["compared"] >= 0.95 * st["windows"]


# ------------------------------------------------------------------------------------------------
# GN vs IPOPT
# ------------------------------------------------------------------------------------------------
@pytest.mark.skipif(make_scenario is None, reason="models/scenarios.py not available")
def test_gn_matches_ipopt_skid_steer_braking_and_driving_slip_at_bounds():
    """Stop-and-go with slip bounds (-0.15, 0.12): driving and braking slip sit on the bounds."""
    sc = make_scenario("p001_stop_and_go", duration=7.0)
    m = sc.model
    lo, hi = m.slip_bounds()
    lo, hi = lo.copy(), hi.copy()
    for s in ("i_l", "i_r"):
        lo[m.state_index(s)], hi[m.state_index(s)] = -0.15, 0.12
    assert sc.x_true[:, m.state_index("i_l")].min() < -0.15 and sc.x_true[:, m.state_index("i_l")].max() > 0.12
    st = compare_every_window(m, scenario_tuning(sc), sc.t, sc.U, sc.Z, sc.mask, sc.x_true[0], bounds=(lo, hi))
    report("stop-and-go, slip bounds (-0.15, 0.12)", st)
    check_agreement(st)
    assert st["bound_windows"] >= 0.3 * st["windows"]


def test_gn_matches_ipopt_single_wheel_slip_at_upper_bound():
    """Single wheel (f_disc truth), slip rising through a tight upper bound of 0.25 and back."""
    m = get_model("single_wheel")
    t = np.arange(0, 3.0 + 1e-9, 0.01)
    U = np.column_stack([0.05 + 0.02 * np.sin(2 * t), 0.3 * np.sin(0.8 * t)])
    slip = lambda tt: np.array([0.15 + 0.2 * np.sin(2.0 * tt), 0.05 * np.cos(tt)])  # noqa: E731
    tun = Tuning(process_std=(1e-3, 1e-3, 1e-3, 0.3, 0.05), meas_std=(1e-3, 1e-3, 1e-3),
                 init_std=(0.005, 0.005, 0.01, 0.3, 0.3))
    X, Z = simulate(m, t, U, [0, 0, 0, 0.15, 0.05], slip, meas_std=tun.meas_std)
    lo, hi = m.slip_bounds()
    hi = hi.copy()
    hi[m.state_index("i")] = 0.25
    st = compare_every_window(m, tun, t, U, Z, None, X[0], bounds=(lo, hi))
    report("single wheel, upper slip bound 0.25", st)
    check_agreement(st)
    assert st["bound_windows"] >= 0.2 * st["windows"]


@pytest.mark.skipif(make_scenario is None, reason="models/scenarios.py not available")
@pytest.mark.parametrize("name", SCENARIOS)
def test_gn_matches_ipopt_every_window_of_every_scenario(name):
    """Every window of every scenario (3 s each, default slip bounds): GN = IPOPT to 1e-6."""
    sc = make_scenario(name, duration=3.0)
    st = compare_every_window(sc.model, scenario_tuning(sc), sc.t, sc.U, sc.Z, sc.mask, sc.x_true[0])
    report(name, st)
    check_agreement(st)


def test_ipopt_runner_matches_gn_runner():
    """MHE(solver="ipopt") and MHE(solver="gn") give the same estimates (both converged)."""
    m = get_model("skid_steer")
    t = np.arange(0, 0.8 + 1e-9, 0.02)
    U = np.column_stack([6 + np.sin(t), 6 + 2 * np.cos(t)])
    X, Z = simulate(m, t, U, [0, 0, 0.1, 0.1, 0.15, 0.02], meas_std=(0.02, 0.02, 0.01))
    a = MHE(m, solver="gn").run(t, U, Z, x0=X[0])
    b = MHE(m, solver="ipopt").run(t, U, Z, x0=X[0])
    assert a.count(Status.NOT_CONVERGED) == 0 and b.count(Status.NOT_CONVERGED) == 0
    assert np.max(angle_diff(m, a.x.T, b.x.T)) <= GN_IPOPT_TOL


# ------------------------------------------------------------------------------------------------
# bound handling on small hand-made problems
# ------------------------------------------------------------------------------------------------
def _ls_residual(A, c):
    """r(w) = A (w - c): least squares with Hessian A^T A and unconstrained minimiser c."""
    w = ca.SX.sym("w", A.shape[1])
    return ca.Function("r", [w], [ca.DM(A) @ (w - ca.DM(c))], ["w"], ["r"])


def _run_pgn(fs, w0, lb, ub, params=(), max_iter=30, tol=1e-12, n_ls=8):
    """The MHE's own driver loop on a small problem; returns (w, iterations) or (w, None)."""
    it, bt = fs
    lb, ub = np.asarray(lb, float), np.asarray(ub, float)
    w, conv, n, _ = projected_gn_loop(lambda w: it(w, *params, lb, ub, tol),
                                      lambda w, D, GA, dec, f0, a: bt(w, D, GA, dec, f0, a, *params, lb, ub),
                                      np.asarray(w0, float).reshape(-1, 1), lb.reshape(-1, 1), ub.reshape(-1, 1),
                                      tol, max_iter, n_ls)
    return np.asarray(w).ravel(), (n if conv else None)


def _kkt_box_qp(Q, c, lb, ub):
    """Exact minimiser of 1/2 (w-c)^T Q (w-c) on a box, by enumerating the active sets."""
    n = len(c)
    best = None
    for pattern in itertools.product((0, -1, 1), repeat=n):  # free, at lb, at ub
        fixed = {i: (lb[i] if s == -1 else ub[i]) for i, s in enumerate(pattern) if s}
        if any(not np.isfinite(v) for v in fixed.values()):
            continue
        w = np.zeros(n)
        for i, v in fixed.items():
            w[i] = v
        F = [i for i in range(n) if i not in fixed]
        if F:
            Fx = list(fixed)
            rhs = Q[np.ix_(F, F)] @ c[F] - (Q[np.ix_(F, Fx)] @ (w[Fx] - c[Fx]) if Fx else 0)
            w[F] = np.linalg.solve(Q[np.ix_(F, F)], rhs)
        if np.any(w < lb - 1e-12) or np.any(w > ub + 1e-12):
            continue
        g = Q @ (w - c)
        ok = all(abs(g[i]) < 1e-9 for i in F) and all(
            (g[i] >= -1e-12 if pattern[i] == -1 else g[i] <= 1e-12) for i in fixed)
        if ok:
            best = w
    return best


def test_projected_newton_not_a_clamp_two_variables():
    """min 1/2 (w-c)^T Q (w-c), w2 >= 0, c = (1, -1), Q = [[1, .9], [.9, 1]]: KKT point (0.1, 0).

    The clamped unconstrained minimiser is (1, 0): wrong (its gradient (0.9, 1) has a nonzero free
    component). The projected Newton iteration reaches the KKT point.
    """
    Q = np.array([[1.0, 0.9], [0.9, 1.0]])
    c = np.array([1.0, -1.0])
    A = np.linalg.cholesky(Q).T  # A^T A = Q
    lb, ub = np.array([-np.inf, 0.0]), np.array([np.inf, np.inf])
    f = projected_gn_functions(_ls_residual(A, c))
    clamped = np.clip(c, lb, ub)
    w_kkt = np.array([0.1, 0.0])
    assert np.allclose(_kkt_box_qp(Q, c, lb, ub), w_kkt)
    assert np.max(np.abs(clamped - w_kkt)) > 0.5
    for w0 in ([0.5, 0.5], [1.0, 0.0], [-3.0, 2.0], [0.1, 0.0]):
        w, n = _run_pgn(f, w0, lb, ub)
        assert n is not None, f"not converged from {w0}"
        assert np.allclose(w, w_kkt, atol=1e-10), (w0, w)
        g = Q @ (w - c)
        assert abs(g[0]) < 1e-10 and g[1] > 0  # KKT: free gradient 0, bound multiplier > 0


@pytest.mark.parametrize("seed", range(6))
def test_projected_newton_three_variables_random_boxes(seed):
    """Random 3-variable least squares with boxes: the iteration reaches the enumerated KKT point."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((4, 3))
    Q = A.T @ A
    c = rng.standard_normal(3) * 2
    lb = np.array([-0.5, -np.inf, -1.0])
    ub = np.array([0.5, 0.3, np.inf])
    w_kkt = _kkt_box_qp(Q, c, lb, ub)
    f = projected_gn_functions(_ls_residual(A, c))
    w, n = _run_pgn(f, np.clip(rng.standard_normal(3), lb, ub), lb, ub)
    assert n is not None
    assert np.allclose(w, w_kkt, atol=1e-9)


def test_projected_newton_nonlinear_bound_active():
    """A nonlinear least squares (a curved valley) with the bound active: GN iteration = IPOPT.

    The valley needs one backtracking step down to alpha = 1/64 (the 7th trial)."""
    w = ca.SX.sym("w", 2)
    p = ca.SX.sym("p", 2)
    r = ca.vertcat(w[0] - p[0], 10 * (w[1] - w[0] ** 2), 0.5 * (w[1] - p[1]))
    res = ca.Function("r", [w, p], [r], ["w", "p"], ["r"])
    fs = projected_gn_functions(res)
    pv = [1.5, 3.0]
    lb, ub = [-np.inf, -np.inf], [1.0, np.inf]  # the unconstrained minimiser has w0 ~ 1.5 > 1
    x = ca.SX.sym("x", 2)
    nlp = ca.nlpsol("s", "ipopt", {"x": x, "f": 0.5 * ca.sumsqr(res(x, pv))},
                    {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-14}})
    ref = nlp(x0=[0.0, 0.0], lbx=lb, ubx=ub)["x"].full().ravel()
    wk, n = _run_pgn(fs, [0.0, 0.0], lb, ub, params=(pv,), n_ls=8)
    assert n is not None
    assert wk[0] == 1.0  # exactly on the bound
    assert _run_pgn(fs, [0.0, 0.0], lb, ub, params=(pv,), n_ls=4)[1] is None  # stalls: reported
    assert np.max(np.abs(wk - ref)) < 1e-7


# ------------------------------------------------------------------------------------------------
# arrival cost
# ------------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Linear(ModelSpec):
    """Double integrator with a random-walk bias: linear, so EKF = KF and MHE = KF exactly."""

    name = "linear_test"
    states = ("p", "v", "b")
    inputs = ("a",)
    measurements = ("p", "v")
    slip_states = ("b",)

    def dynamics(self, x, u):
        return ca.vertcat(x[1], u[0] + x[2], 0)

    def measurement(self, x, u):
        return ca.vertcat(x[0], x[1] + 0.5 * x[2])


@pytest.mark.parametrize("N", [3, 10])
def test_mhe_equals_kalman_filter_on_linear_model(N):
    """Linear Gaussian model: the MHE with the EKF (filtering) arrival cost is the Kalman filter."""
    m = Model(Linear())
    tun = Tuning(process_std=(0.01, 0.1, 0.2), meas_std=(0.05, 0.1), init_std=(0.1, 0.2, 0.5))
    t = np.arange(0, 1.0 + 1e-9, 0.02)
    U = np.sin(3 * t).reshape(-1, 1)
    _, Z = simulate(m, t, U, [0, 0, 0.3], meas_std=tun.meas_std)
    kf = EKF(m, tuning=tun).run(t, U, Z, x0=np.zeros(3))
    mh = MHE(m, tuning=tun, N=N, tol=1e-11).run(t, U, Z, x0=np.zeros(3))
    assert mh.count(Status.NOT_CONVERGED) == 0
    assert np.max(np.abs(mh.x - kf.x)) < 1e-8


@pytest.mark.skipif(make_scenario is None, reason="models/scenarios.py not available")
def test_mhe_close_to_ekf_long_window_no_bounds():
    """Gradual cornering, N = 40, no bounds: the MHE stays close to the EKF and is not worse."""
    sc = make_scenario("p001_gradual_cornering", duration=4.0)
    m = sc.model
    tun = scenario_tuning(sc)
    free = (np.full(m.nx, -np.inf), np.full(m.nx, np.inf))
    ekf = EKF(m, tuning=tun).run(sc.t, sc.U, sc.Z, sc.mask, x0=sc.x_true[0])
    mh = MHE(m, tuning=tun, N=40, bounds=free).run(sc.t, sc.U, sc.Z, sc.mask, x0=sc.x_true[0])
    assert mh.count(Status.NOT_CONVERGED) == 0
    s = m.slip_index
    assert np.max(np.abs(mh.x[:, s] - ekf.x[:, s])) < 0.02
    rmse = lambda x: np.sqrt(np.mean((x[:, s] - sc.x_true[:, s]) ** 2))  # noqa: E731
    assert rmse(mh.x) <= 1.05 * rmse(ekf.x)


def test_arrival_cost_is_the_ekf_covariance_recursion():
    """P_bar of each window = the EKF covariance recursion along the MHE's own estimates, and it
    follows the tuning: a larger slip q gives a larger P_bar."""
    m = get_model("skid_steer")
    t = np.arange(0, 1.0 + 1e-9, 0.02)
    U = np.column_stack([6 + np.sin(t), 6 + 2 * np.cos(t)])
    X, Z = simulate(m, t, U, [0, 0, 0.1, 0.1, 0.15, 0.02], meas_std=(0.02, 0.02, 0.01))
    d = default_tuning(m)
    big = Tuning(tuple(np.array(d.process_std) * np.array([1, 1, 1, 3, 3, 3])), d.meas_std, d.init_std)
    N = 10
    pbars = {}
    for label, tun in (("default", d), ("big", big)):
        mh = MHE(m, tuning=tun, N=N)
        mh.reset(X[0])
        ekf_f = ekf_step_function(m)
        xs, Ls, Ps = [X[0]], [np.linalg.cholesky(tun.p0)], [tun.p0]
        for k in range(1, t.size):
            res = mh.step(U[k], Z[k], t[k] - t[k - 1])
            out = ekf_f(xs[-1], Ls[-1], U[k], Z[k], np.ones(3), t[k] - t[k - 1], tun.q, tun.r, m.p)
            xs.append(res.x)
            Ls.append(out[1].full())
            Ps.append(out[2].full())
            w = mh.last_window()
            s0 = max(0, k - N)  # the window's first sample
            assert np.allclose(w.Lbar, Ls[s0], rtol=1e-12, atol=1e-15)
            assert np.allclose(w.Lbar @ w.Lbar.T, Ps[s0], rtol=1e-12, atol=1e-15)
            assert np.allclose(w.xbar, xs[s0], rtol=0, atol=1e-15)
        pbars[label] = Ps[max(0, t.size - 1 - N)]
    s = m.slip_index
    assert np.all(np.diag(pbars["big"])[s] > 1.5 * np.diag(pbars["default"])[s])


# ------------------------------------------------------------------------------------------------
# stopped wheel, bad inputs, non-convergence
# ------------------------------------------------------------------------------------------------
def test_stopped_wheel_slip_held_and_finite():
    """Skid-steer whose left wheel stops for 1 s (> the window): i_l is held and flagged, no NaN."""
    m = get_model("skid_steer")
    t = np.arange(0, 2.5 + 1e-9, 0.02)
    stopped = (t > 0.8) & (t < 1.8)
    U = np.column_stack([np.where(stopped, 0.0, 5.0), np.full(t.size, 5.0)])
    X, Z = simulate(m, t, U, [0, 0, 0.0, 0.1, 0.15, 0.0], meas_std=(0.02, 0.02, 0.01))
    mh = MHE(m)
    res = mh.run(t, U, Z, x0=X[0])
    assert np.all(np.isfinite(res.x))
    held = (res.status & int(Status.SLIP_HELD)) > 0
    assert np.array_equal(held[1:], stopped[1:])
    assert res.count(Status.NOT_CONVERGED) <= 2
    i_l = res.x[:, m.state_index("i_l")]
    k0 = int(np.argmax(stopped))
    assert np.all(i_l[stopped] == i_l[k0 - 1])  # held at the last estimate before the stop
    assert abs(i_l[k0 - 1] - 0.1) < 0.05
    # the other slips keep being estimated, and i_l is estimated again after the stop
    after = ~stopped & (t > 1.8)
    assert np.any(i_l[after] != i_l[k0 - 1])
    assert np.all(np.isfinite(mh.last_window().X))


def test_single_wheel_standstill_no_nan():
    """Single wheel at standstill (x_dot = 0): slip and slip angle unobservable, held, finite."""
    m = get_model("single_wheel")
    t = np.arange(0, 1.5 + 1e-9, 0.01)
    xdot = np.where((t > 0.4) & (t < 1.0), 0.0, 0.05)
    U = np.column_stack([xdot, np.full(t.size, 0.2)])
    X, Z = simulate(m, t, U, [0, 0, 0, 0.2, 0.05], meas_std=(1e-3, 1e-3, 1e-3))
    res = MHE(m).run(t, U, Z, x0=X[0])
    assert np.all(np.isfinite(res.x))
    held = (res.status & int(Status.SLIP_HELD)) > 0
    assert np.array_equal(held[1:], (xdot == 0)[1:])


def _snapshot(mh):
    return {k: np.array(v, copy=True) for k, v in vars(mh).items() if isinstance(v, np.ndarray)} | {"count": mh.count}


@pytest.mark.parametrize("bad", [
    dict(u=[np.nan, 5.0]), dict(u=[5.0]), dict(z=[0.0, 0.0]), dict(z=[np.inf, 0, 0]), dict(dt=0.0),
    dict(dt=-0.02), dict(dt=np.nan), dict(mask=[1, 0.5, 1]),
])
def test_bad_inputs_raise_and_keep_state(bad):
    m = get_model("skid_steer")
    mh, twin = MHE(m), MHE(m)
    x0 = [0, 0, 0.1, 0.1, 0.1, 0.0]
    for e in (mh, twin):
        e.reset(x0)
        e.step([5, 5], [0.01, 0.0, 0.1], 0.02)
    before = _snapshot(mh)
    args = dict(u=[5.0, 5.0], z=[0.02, 0.0, 0.1], dt=0.02, mask=None) | bad
    with pytest.raises(InputError):
        mh.step(args["u"], args["z"], args["dt"], args["mask"])
    after = _snapshot(mh)
    assert before.keys() == after.keys()
    assert all(np.array_equal(before[k], after[k], equal_nan=True) for k in before)
    a = mh.step([5, 5], [0.02, 0.0, 0.1], 0.02)
    b = twin.step([5, 5], [0.02, 0.0, 0.1], 0.02)
    assert np.array_equal(a.x, b.x)


def test_masked_nan_measurement_is_fine():
    m = get_model("skid_steer")
    mh = MHE(m)
    mh.reset([0, 0, 0.1, 0.1, 0.1, 0.0])
    r = mh.step([5, 5], [np.nan, 0.0, 0.1], 0.02, mask=[0, 1, 1])
    assert np.all(np.isfinite(r.x)) and r.info["converged"]
    r = mh.step([5, 5], [np.nan] * 3, 0.02, mask=[0, 0, 0])
    assert r.status & Status.NO_MEASUREMENT


def test_constructor_checks():
    m = get_model("skid_steer")
    with pytest.raises(InputError):
        MHE(m, N=0)
    with pytest.raises(InputError):
        MHE(m, solver="sqp")
    with pytest.raises(InputError):
        MHE(m, bounds=(np.zeros(6), -np.ones(6)))
    with pytest.raises(InputError):
        MHE(m, max_iter=0)
    with pytest.raises(InputError, match="unknown option.*max_iters"):
        MHE(m, max_iters=3)
    with pytest.raises(InputError, match="est_factor"):
        MHE(m, est_factor=0.0)
    assert MHE(m).name == "mhe"


def test_options_are_one_dataclass():
    """MHE(model, options=MHEOptions(...)) and keyword overrides give the same runner settings; the
    defaults are MHEOptions' and reach the driver loop (est_factor None: the error-estimate stop off)."""
    m = get_model("skid_steer")
    a = MHE(m, options=MHEOptions(N=6, max_iter=3, est_factor=None))
    b = MHE(m, N=6, max_iter=3, est_factor=None)
    assert a.options == b.options == MHEOptions(N=6, max_iter=3, est_factor=None)
    assert (a.N, a.max_iter, a.est_factor, a.tol) == (6, 3, None, MHEOptions().tol)
    assert MHE(m, options=a.options, max_iter=5).options == dataclasses.replace(a.options, max_iter=5)
    assert MHE(m).options == MHEOptions()


def test_not_converged_uses_the_ekf_estimate():
    """max_iter = 1 from a poor start: every window is NOT_CONVERGED and the estimate is the EKF's."""
    m = get_model("skid_steer")
    t = np.arange(0, 0.6 + 1e-9, 0.02)
    U = np.column_stack([6 + np.sin(t), 6 + 2 * np.cos(t)])
    X, Z = simulate(m, t, U, [0, 0, 0.1, 0.4, 0.3, 0.1], meas_std=(0.02, 0.02, 0.01))
    x0 = [0, 0, 0.1, 0.0, 0.0, 0.0]  # slips far from the truth: a hard first window
    res = MHE(m, max_iter=1).run(t, U, Z, x0=x0)
    assert res.count(Status.NOT_CONVERGED) == t.size - 1
    ekf = EKF(m).run(t, U, Z, x0=x0)
    assert np.max(np.abs(res.x - ekf.x)) < 1e-12
    assert np.allclose(res.info["x_ekf"], res.x[1:])
    # with the default budget the same run converges
    ok = MHE(m).run(t, U, Z, x0=x0)
    assert ok.count(Status.NOT_CONVERGED) == 0


# ------------------------------------------------------------------------------------------------
# the iteration Function (for code generation)
# ------------------------------------------------------------------------------------------------
def test_iteration_function_interface_and_codegen(tmp_path):
    m = get_model("skid_steer")
    from slipest.models.mhe import gn_backtrack_function, gn_iteration_function

    mh = MHE(m)
    f = gn_iteration_function(m, mh.N)
    assert isinstance(f, ca.Function) and f.is_a("SXFunction")
    assert f.name_in() == ["X", "U", "DT", "Z", "M", "node", "xbar", "Lbar", "q", "r", "lb", "ub", "p", "tol"]
    assert f.name_out() == ["X_next", "D", "GA", "dec", "cost", "cost_next", "step_inf", "pg_inf", "alpha",
                            "n_active", "converged"]
    b = gn_backtrack_function(m, mh.N)
    assert b.is_a("SXFunction") and not b.has_free()
    assert b.name_in() == ["X", "D", "GA", "dec", "cost", "alpha", *f.name_in()[1:-1]]
    assert b.name_out() == ["X_trial", "cost_trial", "ok"]
    assert f.size_in("X") == (m.nx, mh.N + 1) and f.size_out("X_next") == (m.nx, mh.N + 1)
    assert not f.has_free()
    assert mh.cost_function.name_in() == f.name_in()[:-1]


def _window_system(model, w):
    """g = J^T r and H = J^T J of the whole window from casadi.jacobian of its residual (the reference)."""
    from slipest.models.mhe import residual_function

    f = residual_function(model, w.N)
    X = ca.SX.sym("X", model.nx, w.N + 1)
    ps = [ca.SX.sym(f"p{i}", *f.size_in(i + 1)) for i in range(f.n_in() - 1)]
    res = f(X, *ps)
    J = ca.jacobian(res, ca.vec(X))
    Jf = ca.Function("J", [X, *ps], [res, J])
    r, Jv = (np.asarray(o.full()) for o in Jf(w.X, *w.params()))
    return Jv.T @ r.reshape(-1), Jv.T @ Jv


def _stage_system(model, w, fs):
    """The same assembled from the stage Functions (as runtime_c/src/mhe.c does): g, H dense."""
    nx, nn = model.nx, w.N + 1
    g, H = np.zeros(nx * nn), np.zeros((nx * nn, nx * nn))
    ev = lambda f, *a: [np.asarray(o.full()) for o in f(*a)]  # noqa: E731
    _, ga, Ha = ev(fs["mhe_arrival"], w.X[:, 0], w.xbar, w.Lbar)
    g[:nx] += ga.reshape(-1)
    H[:nx, :nx] += Ha
    blocks = {"Hc": [Ha], "Hp": [], "He": [None]}
    for j in range(1, nn):
        _, gp, gc, Hpp, Hpc, Hcc = ev(fs["mhe_stage"], w.X[:, j - 1], w.X[:, j], w.U[:, j], w.DT[j], w.Z[:, j],
                                      w.M[:, j], w.node[j], w.xbar, w.q, w.r, w.p, np.zeros(nx))
        a, b = slice((j - 1) * nx, j * nx), slice(j * nx, (j + 1) * nx)
        g[a] += gp.reshape(-1)
        g[b] += gc.reshape(-1)
        H[a, a] += Hpp
        H[a, b] += Hpc
        H[b, a] += Hpc.T
        H[b, b] += Hcc
        blocks["Hc"].append(Hcc)
        blocks["Hp"].append(Hpp)
        blocks["He"].append(Hpc)
    blocks["Hp"].append(np.zeros((nx, nx)))
    return g, H, blocks


def _block_solve(model, nn, blocks, rhs, fs):
    """H d = rhs by the generated node kernels mhe_factor0 / mhe_factor / mhe_back, H given by the stage
    blocks (node j's diagonal block Hc[j] + Hp[j], coupling He[j])."""
    nx = model.nx
    Hc, Hp, He = blocks["Hc"], blocks["Hp"], blocks["He"]
    ev = lambda f, *a: [np.asarray(o.full()) for o in f.call([ca.DM(np.asarray(x, float)) for x in a])]  # noqa: E731
    L, y, inv, Ct = [None] * nn, [None] * nn, [None] * nn, [None] * nn
    L[0], y[0], inv[0], piv = ev(fs["mhe_factor0"], Hc[0], Hp[0], rhs[:nx])
    assert piv > 0
    for j in range(1, nn):
        L[j], Ct[j], y[j], inv[j], piv = ev(fs["mhe_factor"], Hc[j], Hp[j], He[j], L[j - 1], inv[j - 1].reshape(-1),
                                            rhs[j * nx:(j + 1) * nx], y[j - 1])
        assert piv > 0
    d = [None] * nn
    for j in reversed(range(nn)):
        d[j] = ev(fs["mhe_back"], L[j], inv[j], Ct[j + 1] if j < nn - 1 else np.zeros((nx, nx)), y[j],
                  d[j + 1] if j < nn - 1 else np.zeros(nx))[0].reshape(-1)
    return np.concatenate(d)


@pytest.mark.parametrize("name", ["single_wheel", "skid_steer"])
def test_stage_functions_assemble_the_window_system_and_solve_it(name):
    """The stage Functions the C runtime solves the window with (stage_functions): their gradient and
    Gauss-Newton blocks assembled equal J^T r and J^T J of the whole window's residual (casadi.jacobian
    of residual_function), their costs the window cost, and the generated block Cholesky kernels
    solve that block-tridiagonal system as numpy.linalg.solve does. On the windows of a real run
    (a full one, and one not yet full: inactive pinned nodes)."""
    from slipest.models.mhe import cost_function, stage_functions

    m = get_model(name)
    fs = stage_functions(m)
    t = np.arange(0, 0.3 + 1e-9, 0.01)
    U = np.column_stack([0.3 + 0 * t, 0.5 + 0 * t]) if name == "skid_steer" else np.column_stack([0.05 + 0 * t,
                                                                                                  0.2 + 0 * t])
    x0 = np.zeros(m.nx)
    X, Z = simulate(m, t, U, x0, meas_std=tuple(1e-3 for _ in range(m.nz)))
    mh = MHE(m, N=8)
    mh.reset(X[0])
    windows = []
    for k in range(1, t.size):
        mh.step(U[k], Z[k], t[k] - t[k - 1])
        windows.append(mh.last_window())
    for w in (windows[4], windows[-1]):
        w.X = w.X0 + 1e-3  # off the solution: a gradient to compare
        g_ref, H_ref = _window_system(m, w)
        g, H, blocks = _stage_system(m, w, fs)
        assert np.max(np.abs(g - g_ref)) <= 1e-9 * np.max(np.abs(g_ref))
        assert np.max(np.abs(H - H_ref)) <= 1e-12 * np.max(np.abs(H_ref))
        cost = float(fs["mhe_arrival_cost"](w.X[:, 0], w.xbar, w.Lbar)) + sum(
            float(fs["mhe_stage_cost"](w.X[:, j - 1], w.X[:, j], w.U[:, j], w.DT[j], w.Z[:, j], w.M[:, j],
                                       w.node[j], w.xbar, w.q, w.r, w.p)) for j in range(1, w.N + 1))
        assert cost == pytest.approx(float(cost_function(m, w.N)(w.X, *w.params())), rel=1e-12)
        rhs = -g_ref
        d = _block_solve(m, w.N + 1, blocks, rhs, fs)
        d_ref = np.linalg.solve(H_ref, rhs)
        assert np.max(np.abs(d - d_ref)) <= 1e-8 * np.max(np.abs(d_ref))


def test_rti_one_iteration_per_step_close_to_the_converged_mhe():
    """MHEOptions.rti: one Gauss-Newton iteration per step (iterations 1, its step taken: converged),
    the window warm-started by the shift; on a cornering run its slips stay within 0.01 of the
    converged MHE's after the first second (the window's warm start carries the earlier iterations)."""
    sc = make_scenario("p001_gradual_cornering", duration=3.0)
    tun = scenario_tuning(sc)
    conv = MHE(sc.model, tun).run(sc.t, sc.U, sc.Z, mask=sc.mask, x0=sc.x_true[0])
    rti = MHE(sc.model, tun, rti=True).run(sc.t, sc.U, sc.Z, mask=sc.mask, x0=sc.x_true[0])
    assert np.all(rti.info["iterations"] == 1) and np.all(rti.info["converged"])
    late = sc.t >= 1.0
    d = np.abs(rti.x[late][:, sc.model.slip_index] - conv.x[late][:, sc.model.slip_index])
    assert d.max() <= 1e-2, f"RTI slips {d.max():.3g} from the converged MHE's"
    with pytest.raises(InputError, match="rti"):
        MHEOptions(rti="yes")
    with pytest.raises(InputError, match="rti"):
        MHEOptions(rti=True, solver="ipopt")


def test_last_window_roundtrip():
    """last_window() holds the exact data: re-solving it with the runner's (stage-structured) driver gives
    the same answer bit for bit, and the whole-window SX iteration (the independent reference) to 1e-9."""
    m = get_model("single_wheel")
    t = np.arange(0, 0.4 + 1e-9, 0.01)
    U = np.column_stack([0.05 + 0 * t, 0.2 + 0 * t])
    X, Z = simulate(m, t, U, [0, 0, 0, 0.2, 0.05], meas_std=(1e-3, 1e-3, 1e-3))
    mh = MHE(m, N=8)
    r = mh.run(t, U, Z, x0=X[0])
    w = mh.last_window()
    assert isinstance(w, Window) and w.N == 8 and w.converged
    X2, conv, _, _ = solve_window_structured(m, w, mh.options)
    assert conv and np.array_equal(X2, w.X)
    X3, conv3, _, _ = solve_window_gn(m, w, mh.options)
    assert conv3 and np.allclose(X3, w.X, rtol=0, atol=1e-9)
    assert np.allclose(r.x[-1], w.X[:, -1])
