"""Sliding mode observer (paper 000 and the skid-steer analogue): models/smo.py."""

import numpy as np
import pytest

from slipest.models import get_model
from slipest.models.estimator import InputError, Status
from slipest.models.health import HealthOptions
from slipest.models.status import HELD_BITS
from slipest.models.smo import CONDITIONS, DEFAULT_GAINS, SMO, SMOOptions, butterworth, design_lowpass

SW = get_model("single_wheel")
SK = get_model("skid_steer")
R = SW.spec.r


def simulate(model, x0, U, dt):
    """Truth by the model's RK4 step with the input held over each interval (time convention)."""
    X = np.empty((len(U), model.nx))
    X[0] = x0
    for k in range(1, len(U)):
        X[k] = np.asarray(model.f_disc(X[k - 1], U[k], dt, model.p)).reshape(-1)
    return X


def run_steps(smo, x0, U, Z, dt, mask=None):
    """Step by step (x0 given), collecting estimates, statuses and the Function's extra outputs."""
    smo.reset(x0)
    out = {"x": [smo.state_estimate()], "status": [0], "s": [None], "violation": [None], "bound": [None],
           "observable": [None], "eq": [None]}
    for k in range(1, len(U)):
        res = smo.step(U[k], Z[k], dt, None if mask is None else mask[k])
        out["x"].append(res.x)
        out["status"].append(int(res.status))
        for key in ("s", "violation", "bound", "observable", "eq"):
            out[key].append(res.info[key])
    return {k: np.array(v if k in ("x", "status") else v[1:]) for k, v in out.items()}


# -- low-pass filter -------------------------------------------------------------------------------
@pytest.mark.parametrize("dt", [0.01, 0.05, 0.2])
def test_lowpass_coefficients_equal_hand_formulas(dt):
    fc = 0.5
    wc = 2 * np.pi * fc
    A = wc * np.array([[0.0, 1.0], [-1.0, -np.sqrt(2)]])  # y'' + sqrt2 wc y' + wc^2 y = wc^2 u
    B = np.array([0.0, wc])
    # zero-order hold: poles -sigma +- j sigma (sigma = wc / sqrt 2), closed-form matrix exponential
    sg = wc / np.sqrt(2)
    Ad = np.exp(-sg * dt) * (np.cos(sg * dt) * np.eye(2) + np.sin(sg * dt) / sg * (A + sg * np.eye(2)))
    Bd = np.linalg.solve(A, (Ad - np.eye(2)) @ B)
    lp = design_lowpass(fc, dt, order=2, method="zoh")
    np.testing.assert_allclose(lp.Ad, Ad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lp.Bd, Bd, rtol=0, atol=1e-12)
    # Tustin: Ad = (I - A dt/2)^-1 (I + A dt/2), Bd = (I - A dt/2)^-1 B dt, 2x2 inverse by the adjugate
    M = np.eye(2) - A * dt / 2
    Minv = np.array([[M[1, 1], -M[0, 1]], [-M[1, 0], M[0, 0]]]) / (M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0])
    lt = design_lowpass(fc, dt, order=2, method="tustin")
    np.testing.assert_allclose(lt.Ad, Minv @ (np.eye(2) + A * dt / 2), rtol=0, atol=1e-12)
    np.testing.assert_allclose(lt.Bd, Minv @ B * dt, rtol=0, atol=1e-12)
    # first order: y' = wc (u - y) -> Ad = exp(-wc dt), Bd = 1 - exp(-wc dt)
    l1 = design_lowpass(fc, dt, order=1)
    assert l1.Ad.item() == pytest.approx(np.exp(-wc * dt), abs=1e-14)
    assert l1.Bd.item() == pytest.approx(1 - np.exp(-wc * dt), abs=1e-14)
    # the step Function's data: [Ad row-major, Bd]
    np.testing.assert_array_equal(lp.coefficients, np.r_[lp.Ad.ravel(), lp.Bd])


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_lowpass_dc_gain_is_one_and_butterworth_at_cutoff(order, method):
    import control

    sysc = butterworth(0.7, order)
    assert control.dcgain(sysc) == pytest.approx(1.0, abs=1e-12)
    mag = abs(control.evalfr(sysc, 2j * np.pi * 0.7))
    assert mag == pytest.approx(1 / np.sqrt(2), abs=1e-12)  # -3 dB at the cut-off, every order
    lp = design_lowpass(0.7, 0.02, order, method)
    assert lp.dc_gain == pytest.approx(1.0, abs=1e-12)
    # a constant input settles at itself through x <- Ad x + Bd u, y = x[0]
    x = np.zeros(order)
    for _ in range(3000):
        x = lp.Ad @ x + lp.Bd * 2.5
    assert x[0] == pytest.approx(2.5, abs=1e-9)


def test_runner_designs_the_filter_per_dt():
    smo = SMO(SW)
    a, b = smo.lpf_coefficients(0.01), smo.lpf_coefficients(0.02)
    assert not np.allclose(a, b)
    assert smo.lpf_coefficients(0.01) is a  # cached
    np.testing.assert_array_equal(b, design_lowpass(smo.cutoff_hz, 0.02, 2, "zoh").coefficients)


# -- single wheel: finite-time convergence ---------------------------------------------------------
def test_single_wheel_finite_time_convergence_and_slip():
    dt, T = 0.01, 6.0
    x_dot, phi, i_true, d_true = 0.07, 0.4, 0.3, 0.2
    K = int(round(T / dt)) + 1
    U = np.tile([x_dot, phi], (K, 1))
    X = simulate(SW, [0.0, 0.0, 0.0, i_true, d_true], U, dt)
    Z = X[:, :3]
    g = DEFAULT_GAINS["single_wheel"]
    L1, L2, L3 = g["L1"], g["L2"], g["L3"]
    e0 = np.array([0.010, -0.008, 0.4])  # initial position and wheel-angle errors
    # paper 000's convergence from errors far beyond the tuning's P0 (0.4 rad: 40 std): the gate, which
    # would hold those fixes out for reopen_after steps, is off (its own tests: tests/test_health.py)
    smo = SMO(SW, health=HealthOptions(gate_probability=1.0))
    out = run_steps(smo, np.r_[X[0, :3] - e0, 0.0, 0.0], U, Z, dt)
    t = np.arange(1, K) * dt

    omega = x_dot / (R * (1 - i_true))  # unknown term of the theta channel, eq (9)
    lat = x_dot * np.tan(d_true)  # unknown term of the lateral channel (extension)
    assert L3 > omega and L1 > lat  # the Lyapunov conditions hold
    tt, nn = np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)])
    channels = [  # (sliding variable, gain, |unknown term|, |s(0)|)
        (out["s"][:, 0], L1, 0.0, abs(tt @ e0[:2])),
        (out["s"][:, 1], L1, lat, abs(nn @ e0[:2])),
        (out["s"][:, 2], L3, omega, e0[2]),
    ]
    for s, L, d, s0 in channels:
        t_bound = s0 / (L - d)  # Lyapunov: V_dot <= -(L - |d|) |s|
        inside = np.abs(s) <= L * dt * (1 + 1e-9)  # boundary layer |s| <= L dt
        k_in = int(np.argmax(inside))
        assert inside[k_in:].all(), "left the boundary layer after reaching it"
        assert t[k_in] <= t_bound + 2 * dt
        assert t[k_in] >= 0.5 * s0 / (L + d + L2 * s0)  # and not faster than the injection allows
    # on the surface the estimate equals the measurement (implicit discretisation: no chattering)
    np.testing.assert_allclose(out["x"][-100:, :3], Z[-100:], atol=1e-12)

    # slip: after reaching, the error is the filter's memory of the reaching transient, bounded by
    # |W(T)| <= sqrt2 wc |w|max t_r exp(-sigma (T - t_r - dt)) (2nd-order Butterworth impulse response
    # |h(t)| <= sqrt2 wc exp(-sigma t), sigma = wc / sqrt2, ZOH of the held injection), |w| <= L + L2|e0| + |d|
    wc = 2 * np.pi * smo.cutoff_hz
    sigma = wc / np.sqrt(2)
    S = 1 - np.sqrt(2) * np.exp(-sigma * T)  # step response lower bound of the filter at T
    t_r = max(e0[2] / (L3 - omega), np.linalg.norm(e0[:2]) / (L1 - lat)) + dt
    W_i = np.sqrt(2) * wc * (L3 + L2 * e0[2] + omega) * t_r * np.exp(-sigma * (T - t_r - dt))
    W_d = np.sqrt(2) * wc * (L1 + L2 * np.linalg.norm(e0[:2]) + lat) * t_r * np.exp(-sigma * (T - t_r - dt))
    tol_i = (1 - i_true) * W_i / (omega * S - W_i)  # i = 1 - R_lpf / (r (Omega S + W))
    tol_d = W_d / (x_dot * S)  # tan(delta) = (lat S + W) / (x_dot S), atan 1-Lipschitz
    assert tol_i < 1e-3 and tol_d < 1e-3
    assert abs(out["x"][-1, 3] - i_true) <= tol_i
    assert abs(out["x"][-1, 4] - d_true) <= tol_d
    assert smo.violations == {"L1": 0, "L3": 0}
    assert not np.any(out["status"] & int(Status.GAIN_VIOLATION))


def test_single_wheel_explicit_euler_chatters_inside_a_wider_layer():
    """The paper's explicit form: boundary layer ~ (L + |d|) dt, estimate still right after filtering."""
    dt, K = 0.01, 801
    x_dot, phi, i_true, d_true = 0.07, 0.4, 0.3, 0.2
    U = np.tile([x_dot, phi], (K, 1))
    X = simulate(SW, [0, 0, 0, i_true, d_true], U, dt)
    smo = SMO(SW, discretisation="explicit")
    out = run_steps(smo, np.r_[X[0, :3] + [0.0, 0.0, 0.1], 0, 0], U, X[:, :3], dt)
    omega = x_dot / (R * (1 - i_true))
    s_th = out["s"][:, 2]
    assert np.all(np.abs(s_th[200:]) <= (1.6 + omega) * dt)
    assert np.max(np.abs(s_th[200:])) > 0.5 * 1.6 * dt  # it does chatter
    assert abs(out["x"][-1, 3] - i_true) < 0.01 and abs(out["x"][-1, 4] - d_true) < 0.01


# -- single wheel: gain too small ------------------------------------------------------------------
def test_gain_too_small_is_reported_and_estimate_wrong_as_theory_says():
    dt, T = 0.01, 5.0
    x_dot, i_true = 0.07, 0.3
    K = int(round(T / dt)) + 1
    U = np.tile([x_dot, 0.0], (K, 1))
    X = simulate(SW, [0, 0, 0, i_true, 0.0], U, dt)
    omega = x_dot / (R * (1 - i_true))  # 1.01 rad/s
    L2, L3 = 0.06, 0.5
    smo = SMO(SW, gains={"L2": L2, "L3": L3}, health=HealthOptions(gate_probability=1.0))  # the theory, ungated
    res = smo.run(np.arange(K) * dt, U, X[:, :3], x0=X[0])
    # reported: every step once the filtered measured rate has charged past L3 (50 % of omega: 0.45 s)
    flagged = (res.status & int(Status.GAIN_VIOLATION)) != 0
    assert smo.violations["L3"] == res.info["violation_counts"]["L3"] == int(res.info["violation"][:, 1].sum())
    assert flagged[int(0.5 / dt):].all() and smo.violations["L3"] > 0.85 * K
    assert smo.violations["L1"] == 0  # straight line, no slip angle: the L1 condition is fine
    # theory: no sliding mode; with the sign saturated, theta_err' = omega - L3 - L2 theta_err, so
    # theta_err(t) = (omega - L3) / L2 (1 - exp(-L2 t)): it grows instead of vanishing in finite time
    t = np.arange(K) * dt
    err = X[:, 2] - res.x[:, 2]
    theory = (omega - L3) / L2 * (1 - np.exp(-L2 * t))
    np.testing.assert_allclose(err[1:], theory[1:], rtol=0.01)
    assert err[-1] > 100 * L3 * dt
    # and the injection, L3 + L2 theta_err = omega - (omega - L3) exp(-L2 t) < omega, gives a wrong slip
    v = omega - (omega - L3) * np.exp(-L2 * t)
    i_theory = 1 - x_dot / (R * v[-1])
    assert res.x[-1, 3] < i_true - 0.3
    assert abs(res.x[-1, 3] - i_theory) < 0.05  # up to the filter's lag on the slowly rising v


# -- slip angle: lateral extension vs the paper's X form --------------------------------------------
def circle_run(channel):
    dt, T = 0.02, 30.0
    x_dot, d_true, i_true, rate = 0.07, 0.15, 0.2, 2 * np.pi / 20
    K = int(round(T / dt)) + 1
    t = np.arange(K) * dt
    phi = 0.3 + rate * (t - dt / 2)  # heading over the interval (t[k-1], t[k]]
    U = np.c_[np.full(K, x_dot), phi]
    X = simulate(SW, [0, 0, 0, i_true, d_true], U, dt)
    smo = SMO(SW, slip_angle_channel=channel)
    res = smo.run(t, U, X[:, :3], x0=np.r_[X[0, :3], 0, 0])
    return t, U, X, res, d_true


def test_lateral_extension_estimates_through_sin_phi_zero():
    t, U, X, res, d_true = circle_run("lateral")
    late = t > 5
    near_zero = late & (np.abs(np.sin(U[:, 1])) < 0.05)
    assert near_zero.sum() > 20  # the circle passes sin(phi) = 0 several times
    np.testing.assert_allclose(res.x[late, 4], d_true, atol=1e-3)
    np.testing.assert_allclose(res.x[late, 3], 0.2, atol=1e-3)
    assert not np.any(res.status[late] & int(Status.SLIP_HELD))
    assert np.all(res.info["observable"][late[1:], 4] == 1)


def test_x_form_holds_where_sin_phi_is_small():
    t, U, X, res, d_true = circle_run("x")
    late = t > 5
    s = np.abs(np.sin(U[:, 1]))
    small = late & (s < 0.2)
    k = np.flatnonzero(small)
    assert k.size > 50
    np.testing.assert_array_equal(res.x[k, 4], res.x[k - 1, 4])  # held, not divided by ~0
    assert np.all(res.status[k] & int(Status.SLIP_UNOBSERVED))  # held by design (geometry), not stopped
    assert not np.any(res.status[k] & int(Status.SLIP_HELD))
    assert np.all(res.info["observable"][k - 1, 4] == 0)
    big = late & (s > 0.6)
    np.testing.assert_allclose(res.x[big, 4], d_true, atol=2e-3)
    assert np.all(np.isfinite(res.x))


def test_linear_rig_y_masked_holds_delta_and_tracks_slip():
    dt, K = 0.01, 501
    U = np.tile([0.05, 0.0], (K, 1))
    X = simulate(SW, [0, 0, 0, 0.4, 0.0], U, dt)
    Z = X[:, :3].copy()
    Z[:, 1] = np.nan
    mask = np.tile([1.0, 0.0, 1.0], (K, 1))
    for channel in ("lateral", "x"):
        smo = SMO(SW, slip_angle_channel=channel)
        res = smo.run(np.arange(K) * dt, U, Z, mask=mask, x0=np.r_[X[0, :3], 0.0, 0.1])
        assert np.all(res.x[:, 4] == 0.1)  # nothing to estimate delta from: held
        assert np.all(res.status[1:] & int(Status.SLIP_UNOBSERVED))  # by design (no Y), not stopped
        assert not np.any(res.status[1:] & int(Status.SLIP_HELD))
        assert abs(res.x[-1, 3] - 0.4) < 1e-4
        np.testing.assert_allclose(res.x[-1, 0], X[-1, 0], atol=1e-9)  # X corrected alone (eq (6))
        # Y coasts with eq (4) at the held delta: x_dot (sin 0 + tan(0.1) cos 0) t
        assert res.x[-1, 1] == pytest.approx(0.05 * np.tan(0.1) * (K - 1) * dt, rel=1e-9)


# -- skid-steer -------------------------------------------------------------------------------------
def test_skid_steer_feedforward_variant_converges_with_small_gains():
    dt, K = 0.01, 801
    U = np.tile([6.0, 8.0], (K, 1))
    X = simulate(SK, [0.0, 0.0, 0.5, 0.1, 0.2, 0.05], U, dt)
    smo = SMO(SK, feedforward=True, gains={"Lv": 0.5, "La": 0.2, "Lw": 1.0})
    res = smo.run(np.arange(K) * dt, U, X[:, :3], x0=np.r_[X[0, :3], 0, 0, 0])
    np.testing.assert_allclose(res.x[-1, 3:], [0.1, 0.2, 0.05], atol=1e-4)
    assert smo.violations == {c: 0 for c in CONDITIONS["skid_steer"]}
    # bound_model is 0 with feed-forward: the unknown term is the prediction error, not V
    assert np.all(res.info["bound_model"] == 0)


def test_skid_steer_constant_slip_turn_converges():
    dt, T = 0.01, 8.0
    K = int(round(T / dt)) + 1
    il, ir, al = 0.1, 0.2, 0.05
    U = np.tile([6.0, 8.0], (K, 1))
    X = simulate(SK, [1.0, -2.0, 2.0, il, ir, al], U, dt)  # heading passes pi: wrap
    Z = X[:, :3].copy()
    Z[:, 2] = np.arctan2(np.sin(Z[:, 2]), np.cos(Z[:, 2]))
    r, b = SK.spec.r, SK.spec.b
    V = r * (6 * (1 - il) + 8 * (1 - ir)) / 2
    yaw = r * (8 * (1 - ir) - 6 * (1 - il)) / b
    g = DEFAULT_GAINS["skid_steer"]
    assert g["Lv"] > V and g["La"] > V * np.tan(al) and g["Lw"] > yaw
    e0 = np.array([0.05, -0.05, 0.1])
    smo = SMO(SK, health=HealthOptions(gate_probability=1.0))  # errors beyond P0 (10 std): the theory, ungated
    out = run_steps(smo, np.r_[Z[0] - e0, 0, 0, 0], U, Z, dt)
    t = np.arange(1, K) * dt
    eta = min(g["Lv"] - V, g["La"] - V * np.tan(al))
    for j, (L, t_bound) in enumerate([(g["Lv"], np.linalg.norm(e0[:2]) / eta),
                                      (g["La"], np.linalg.norm(e0[:2]) / eta),
                                      (g["Lw"], e0[2] / (g["Lw"] - yaw))]):
        inside = np.abs(out["s"][:, j]) <= L * dt * (1 + 1e-9)
        k_in = int(np.argmax(inside))
        assert inside[k_in:].all() and t[k_in] <= t_bound + 2 * dt
    est = out["x"][-1]
    assert abs(est[3] - il) < 1e-4 and abs(est[4] - ir) < 1e-4 and abs(est[5] - al) < 1e-4
    assert abs(np.angle(np.exp(1j * (est[2] - X[-1, 2])))) < 1e-9
    assert smo.violations == {c: 0 for c in CONDITIONS["skid_steer"]}


def test_skid_steer_stopped_wheel_holds_its_slip_only():
    dt = 0.01
    K1, K2 = 400, 300
    U = np.r_[np.tile([6.0, 7.0], (K1, 1)), np.tile([0.0, 7.0], (K2, 1))]  # left wheel stops
    X = simulate(SK, [0, 0, 0, 0.1, 0.2, 0.03], U, dt)
    smo = SMO(SK)
    res = smo.run(np.arange(K1 + K2) * dt, U, X[:, :3], x0=X[0] * [1, 1, 1, 0, 0, 0])
    stop = np.arange(K1, K1 + K2)
    assert np.all(res.x[stop, 3] == res.x[K1 - 1, 3])  # i_l held at its last value
    assert abs(res.x[K1 - 1, 3] - 0.1) < 1e-3
    assert np.all(res.status[stop] & int(Status.SLIP_HELD))
    assert np.all(res.info["observable"][stop - 1, 3] == 0) and np.all(res.info["observable"][stop - 1, 4] == 1)
    assert abs(res.x[-1, 4] - 0.2) < 1e-3  # the right wheel keeps being estimated
    assert np.all(np.isfinite(res.x)) and all(np.all(np.isfinite(v)) for v in res.info.values()
                                              if isinstance(v, np.ndarray))


def test_skid_steer_yaw_gain_too_small_is_reported():
    dt, K = 0.01, 300
    U = np.tile([-8.0, 8.0], (K, 1))  # spin in place: phi_dot = 2 r 8 / b = 4.8 rad/s
    X = simulate(SK, [0, 0, 0, 0.0, 0.0, 0.0], U, dt)
    Z = X[:, :3].copy()
    Z[:, 2] = np.angle(np.exp(1j * Z[:, 2]))
    smo = SMO(SK, gains={"Lw": 3.5})
    res = smo.run(np.arange(K) * dt, U, Z, x0=X[0])
    assert smo.violations["Lw"] > K // 2 and smo.violations["Lv"] == 0
    assert np.all(res.status[K // 2:] & int(Status.GAIN_VIOLATION))
    assert np.all(res.status[1:] & int(Status.SLIP_HELD))  # V = 0: alpha held
    assert np.all(res.x[:, 5] == 0.0)


# -- stopped wheel, masks, bad input ----------------------------------------------------------------
def test_single_wheel_stopped_holds_slip():
    dt = 0.01
    speed = np.r_[np.full(300, 0.07), np.zeros(200), np.full(200, 0.07)]
    U = np.c_[speed, np.full(speed.size, 0.5)]
    X = simulate(SW, [0, 0, 0, 0.25, 0.1], U, dt)
    smo = SMO(SW)
    res = smo.run(np.arange(speed.size) * dt, U, X[:, :3], x0=np.r_[X[0, :3], 0, 0])
    stop = np.arange(300, 500)
    assert np.all(res.status[stop] & int(Status.SLIP_HELD))
    np.testing.assert_array_equal(res.x[stop, 3:], np.tile(res.x[299, 3:], (stop.size, 1)))
    assert abs(res.x[299, 3] - 0.25) < 1e-3 and abs(res.x[299, 4] - 0.1) < 1e-3
    assert not np.any(res.status[520:] & int(Status.SLIP_HELD))  # filters resume where they froze
    assert abs(res.x[-1, 3] - 0.25) < 1e-3 and abs(res.x[-1, 4] - 0.1) < 1e-3
    assert np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.info["eq"]))
    # a wheel that never moves: everything held, nothing NaN
    smo.reset(np.zeros(5))
    for _ in range(20):
        r = smo.step([0.0, 0.0], [0.0, 0.0, 0.0], dt)
        assert r.status & Status.SLIP_HELD and np.all(np.isfinite(r.x)) and np.all(r.x == 0)


def test_masked_theta_coasts_with_eq5():
    smo = SMO(SW)
    smo.reset([0.0, 0.0, 1.0, 0.3, 0.0])
    res = smo.step([0.07, 0.0], [0.0007, 0.0, np.nan], 0.01, mask=[1, 1, 0])
    assert res.x[2] == pytest.approx(1.0 + 0.01 * 0.07 / (R * 0.7), abs=1e-14)
    assert res.info["observable"][3] == 0 and res.status & Status.SLIP_UNOBSERVED  # moving: not "stopped"
    res = smo.step([0.07, 0.0], [np.nan] * 3, 0.01, mask=[0, 0, 0])
    assert res.status & Status.NO_MEASUREMENT and np.all(np.isfinite(res.x))


@pytest.mark.parametrize("model", [SW, SK], ids=["single_wheel", "skid_steer"])
def test_bad_input_raises_and_keeps_state(model):
    smo = SMO(model)
    smo.reset(np.r_[np.zeros(3), np.full(model.nx - 3, 0.1)])
    u = np.full(model.nu, 0.5)
    for _ in range(5):
        smo.step(u, np.full(model.nz, 0.01), 0.01)
    xo = smo.xo.copy()
    viol = dict(smo.violations)
    bad = [
        (np.r_[np.nan, u[1:]], np.zeros(model.nz), 0.01, None),
        (u, np.r_[np.nan, np.zeros(model.nz - 1)], 0.01, None),
        (u, np.zeros(model.nz + 1), 0.01, None),
        (np.zeros(model.nu + 1), np.zeros(model.nz), 0.01, None),
        (u, np.zeros(model.nz), 0.0, None),
        (u, np.zeros(model.nz), -0.01, None),
        (u, np.zeros(model.nz), np.nan, None),
        (u, np.zeros(model.nz), 0.01, [1, 0.5, 1]),
    ]
    for args in bad:
        with pytest.raises(InputError):
            smo.step(*args)
        np.testing.assert_array_equal(smo.xo, xo)
        assert smo.violations == viol


def test_constructor_checks_and_function_signature():
    with pytest.raises(InputError, match="unknown"):
        SMO(SW, gains={"Lv": 1.0})
    with pytest.raises(InputError):
        SMO(SW, gains={"L1": -1.0})
    with pytest.raises(InputError):
        SMO(SW, slip_angle_channel="y")
    with pytest.raises(InputError):
        SMO(SW, cutoff_hz=0.0)
    with pytest.raises(InputError):
        SMO(SW, feedforward=True)
    with pytest.raises(InputError, match="unknown option.*cutoff"):
        SMO(SW, cutoff=1.0)
    assert SMO(SW, cutoff_hz=None).options == SMOOptions()  # None: the default
    assert SMO(SW, options=SMOOptions(order=3), cutoff_hz=1.0).options == SMOOptions(order=3, cutoff_hz=1.0)
    smo = SMO(SK, gains={"Lw": 5.0})
    assert smo.gains == {**DEFAULT_GAINS["skid_steer"], "Lw": 5.0}
    f = smo.step_function
    assert f.name_in() == ["xo", "u", "z", "mask", "dt", "gains", "lpf", "p"]
    assert f.name_out() == ["xo_next", "x", "violation", "observable", "bound", "bound_model", "s", "eq",
                            "model_observable"]
    assert f.size1_in(0) == smo.layout.n == f.size1_out(0)
    assert f.size1_in(5) == 4 and f.size1_in(6) == 6 and f.size1_out(1) == SK.nx and f.size1_out(2) == 3
    # gains and filter coefficients are data: the same Function with other values behaves differently
    xo = np.asarray(smo.init_function(np.zeros(6), np.zeros(3), np.zeros(3), SK.p)).reshape(-1)
    args = (xo, [5.0, 5.0], [0.01, 0.0, 0.0], [1, 1, 1], 0.01)
    a = np.asarray(f(*args, [2.0, 0.6, 3.5, 1.0], smo.lpf_coefficients(0.01), SK.p)[0]).reshape(-1)
    b = np.asarray(f(*args, [0.5, 0.6, 3.5, 1.0], smo.lpf_coefficients(0.01), SK.p)[0]).reshape(-1)
    assert not np.allclose(a, b)
    # and so are the vehicle's parameters
    c = np.asarray(f(*args, [2.0, 0.6, 3.5, 1.0], smo.lpf_coefficients(0.01), [0.2, 0.6, 0.05])[0]).reshape(-1)
    assert not np.allclose(a, c)


def test_flush_on_stop_restarts_from_new_data():
    """on_stop="flush": filters zeroed at standstill; after the restart only new data counts."""
    dt = 0.01
    speed = np.r_[np.full(300, 0.07), np.zeros(100), np.full(300, 0.07)]
    U = np.c_[speed, np.full(speed.size, 0.5)]
    X = simulate(SW, [0, 0, 0, 0.25, 0.1], U, dt)
    X[400:] = simulate(SW, np.r_[X[399, :3], -0.2, 0.1], U[399:], dt)[1:]  # braking slip after the stop
    res = {}
    for on_stop in ("freeze", "flush"):
        smo = SMO(SW, on_stop=on_stop, min_charge=0.5)
        res[on_stop] = smo.run(np.arange(speed.size) * dt, U, X[:, :3], x0=np.r_[X[0, :3], 0, 0])
    fl, fr = res["flush"], res["freeze"]
    assert np.all(fl.x[300:400, 3] == fl.x[299, 3]) and np.all(fl.status[300:400] & int(Status.SLIP_HELD))
    # flushed: exact as soon as the new data is used (matched ratio from a zero state); frozen: still
    # mixing the pre-stop slip
    k = 400 + int(np.argmax((fl.status[400:] & HELD_BITS) == 0))  # held stopped, then while charging
    assert k < 460  # min_charge 0.5 reached in ~0.45 s
    assert abs(fl.x[k + 10, 3] + 0.2) < 1e-6
    assert abs(fr.x[k + 10, 3] + 0.2) > 0.05
    assert abs(fl.x[-1, 3] + 0.2) < 1e-6 and abs(fr.x[-1, 3] + 0.2) < 5e-3  # frozen memory decays too


# -- the scenarios module (paper 000 linear rig) ----------------------------------------------------
def test_p000_linear_noise_free_tracks_slip():
    """On the linear rig omega is constant, so the matched ratio is the low-passed true slip exactly."""
    from slipest.models.scenarios import make_scenario

    sc = make_scenario("p000_linear", noise="none", seed=0)
    smo = SMO(sc.model, gains=sc.smo_gains)
    res = smo.run(sc.t, sc.U, sc.Z, mask=sc.mask)
    i_true = sc.true_slip("i")
    # i_hat = (1 - x_dot)_lpf... = lpf(i) / lpf(1): the filter (zero start) applied to the true slip
    lp = smo.lowpass(sc.dt)
    xi, x1 = np.zeros(2), np.zeros(2)
    ref = np.zeros(sc.K)
    for k in range(1, sc.K):
        xi, x1 = lp.Ad @ xi + lp.Bd * i_true[k], lp.Ad @ x1 + lp.Bd
        ref[k] = xi[0] / x1[0]
    late = sc.t >= 1.0
    np.testing.assert_allclose(res.x[late, 3], ref[late], atol=1e-9)
    # so the error is the filter's lag on the slip changes: RMS over the whole run
    rms = np.sqrt(np.mean((res.x[:, 3] - i_true) ** 2))
    assert rms < 0.035 and rms == pytest.approx(np.sqrt(np.mean((ref[1:] - i_true[1:]) ** 2)), rel=0.05)
    assert res.info["violation_counts"] == {"L1": 0, "L3": 0}
    assert np.all(res.x[:, 4] == 0)  # Y not measured on the linear rig: delta held


@pytest.mark.parametrize("model", [SW, SK], ids=lambda m: m.name)
def test_observer_state_carries_tan_of_the_slip_angle(model):
    """The "tan" slice is tan of the slip angle estimate after init, reset and every step (tan(atan(y)) = y),
    including steps where the angle is clipped to its bounds."""
    from slipest.models import scenarios

    name = "p000_2d" if model.name == "single_wheel" else "p001_radical_cornering"
    sc = scenarios.make_scenario(name, noise="gaussian", seed=0)
    smo = SMO(sc.model)
    ia, it = model.nx - 1, smo.layout.slices["tan"].start
    smo.reset(np.r_[np.zeros(model.nx - 1), 0.3])
    assert smo.xo[it] == pytest.approx(np.tan(0.3), rel=1e-15)
    smo.reset(z0=sc.Z[0])
    worst, changed = 0.0, 0
    for k in range(1, len(sc.t)):
        before = smo.xo[ia]
        smo.step(sc.U[k], sc.Z[k], sc.t[k] - sc.t[k - 1], sc.mask[k] if sc.mask is not None else None)
        worst = max(worst, abs(smo.xo[it] - np.tan(smo.xo[ia])) / max(1.0, abs(smo.xo[it])))
        changed += smo.xo[ia] != before
    assert changed > len(sc.t) // 2  # the slip angle channel was active
    assert worst <= 1e-14
