"""EKF and UKF against independent references.

- model Jacobians against central finite differences;
- on a linear model: the EKF against a textbook Kalman filter in numpy (missing measurements
  dropped, not masked), the UKF against the EKF (the unscented transform is exact for linear maps);
- FilterPy's UnscentedKalmanFilter / ExtendedKalmanFilter on the skid-steer model;
- the contracts of the step: Joseph-form P symmetric positive definite, heading wrap-around,
  pure prediction when everything is masked, held slips for a stopped wheel, rejected inputs
  leave the state as it was, convergence to constant slips.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from slipest.models import Model, ModelSpec, get_model, wrap_angle
from slipest.models.ekf import EKF, ekf_step_function, project_slips
from slipest.models.estimator import InputError, Status, Tuning
from slipest.models.health import HealthOptions
from slipest.models.ukf import DEFAULT_ALPHA, UKF, ukf_step_function, ut_weights

FILTERS = [EKF, UKF]


@pytest.fixture(scope="module")
def skid():
    return get_model("skid_steer")


@pytest.fixture(scope="module")
def wheel():
    return get_model("single_wheel")


def dm(f, *args):
    return np.array(f(*args).full())


# ------------------------------------------------------------------------------------------------
# Jacobians


def random_point(model, rng):
    if model.name == "skid_steer":
        x = np.r_[rng.uniform(-5, 5, 2), rng.uniform(-np.pi, np.pi), rng.uniform(-0.3, 0.6, 2),
                  rng.uniform(-0.4, 0.4)]
        u = rng.uniform(-8, 8, 2)
    else:
        x = np.r_[rng.uniform(-5, 5, 2), rng.uniform(-10, 10), rng.uniform(-0.5, 0.8), rng.uniform(-0.5, 0.5)]
        u = np.r_[rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi)]
    return x, u, rng.uniform(0.01, 0.2)


@pytest.mark.parametrize("name", ["skid_steer", "single_wheel"])
def test_jacobians_match_central_differences(name):
    m = get_model(name)
    rng = np.random.default_rng(7)
    eps = 1e-6
    for _ in range(6):
        x, u, dt = random_point(m, rng)
        Fd = np.empty((m.nx, m.nx))
        Hd = np.empty((m.nz, m.nx))
        for j in range(m.nx):
            e = np.zeros(m.nx)
            e[j] = eps
            Fd[:, j] = (dm(m.f_disc, x + e, u, dt, m.p) - dm(m.f_disc, x - e, u, dt, m.p)).ravel() / (2 * eps)
            Hd[:, j] = (dm(m.h, x + e, u, m.p) - dm(m.h, x - e, u, m.p)).ravel() / (2 * eps)
        # central differences: truncation ~eps^2 |f'''|, rounding ~1e-16 |f| / eps ~ 1e-9
        np.testing.assert_allclose(dm(m.F, x, u, dt, m.p), Fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(dm(m.H, x, u, m.p), Hd, rtol=1e-6, atol=1e-7)


# ------------------------------------------------------------------------------------------------
# A linear model and a textbook Kalman filter

A_LIN = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-0.5, -0.2, 0.3, 0.0],
                  [0.0, 0.0, -1.0, 0.0],
                  [0.0, 0.0, 0.0, 0.0]])
B_LIN = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
C_LIN = np.array([[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0]])
D_LIN = np.array([[0.0, 0.0], [0.0, 0.0], [0.1, 0.0]])


@dataclasses.dataclass(frozen=True)
class Linear4(ModelSpec):
    """x_dot = A x + B u, z = C x + D u: a damped oscillator driven by a first-order state, plus a
    random-walk bias b seen only through the second measurement (p + b)."""

    name = "linear4"
    states = ("p", "v", "a", "b")
    inputs = ("f", "g")
    measurements = ("p", "pb", "a")
    slip_states = ("b",)

    def dynamics(self, x, u):
        return ca.mtimes(ca.DM(A_LIN), x) + ca.mtimes(ca.DM(B_LIN), u)

    def measurement(self, x, u):
        return ca.mtimes(ca.DM(C_LIN), x) + ca.mtimes(ca.DM(D_LIN), u)


LIN_TUNING = Tuning(process_std=(0.05, 0.1, 0.05, 0.02), meas_std=(0.1, 0.2, 0.05), init_std=(1.0, 1.0, 1.0, 0.5))


@pytest.fixture(scope="module")
def lin():
    return Model(Linear4())


def rk4_linear(dt):
    """Classical RK4 on x_dot = A x + B u (u held) in numpy: x+ = Phi x + Gamma u, Phi = I + dt M A."""
    Ad = A_LIN * dt
    M = np.eye(4) + Ad / 2 + Ad @ Ad / 6 + Ad @ Ad @ Ad / 24
    return np.eye(4) + M @ Ad, M @ B_LIN * dt


#: No gate: the references below have none (the gate's own reference is in tests/test_health.py).
NO_GATE = HealthOptions(gate_probability=1.0)


def textbook_kf(x, P, u, z, mask, dt, q, r):
    """Standard-form linear Kalman filter; missing measurements are simply left out."""
    Phi, Gam = rk4_linear(dt)
    x = Phi @ x + Gam @ u
    P = Phi @ P @ Phi.T + np.diag(q) * dt
    idx = np.flatnonzero(mask == 1)
    if idx.size:
        H = C_LIN[idx]
        S = H @ P @ H.T + np.diag(r[idx])
        K = np.linalg.solve(S, H @ P).T
        x = x + K @ (z[idx] - H @ x - D_LIN[idx] @ u)
        P = (np.eye(4) - K @ H) @ P
    return x, P


def linear_run(rng, K=600):
    """Random inputs, steps, masks (some all-masked) and a noisy truth for the linear model."""
    r = LIN_TUNING.r
    xt = np.array([0.5, -0.2, 0.1, 0.3])
    samples = []
    for k in range(K):
        dt = rng.uniform(0.02, 0.12)
        u = rng.normal(0, 1, 2)
        Phi, Gam = rk4_linear(dt)
        xt = Phi @ xt + Gam @ u + rng.normal(0, LIN_TUNING.q ** 0.5 * dt ** 0.5)
        z = C_LIN @ xt + D_LIN @ u + rng.normal(0, r ** 0.5)
        mask = (rng.uniform(size=3) > 0.3).astype(float)
        if k % 50 == 7:
            mask[:] = 0
        samples.append((u, np.where(mask == 1, z, np.nan), dt, mask))
    return samples


def test_linear_model_rk4_is_the_numpy_transition(lin):
    for dt in (0.01, 0.1, 0.5):
        Phi, Gam = rk4_linear(dt)
        x, u = np.array([0.3, -1.0, 2.0, 0.5]), np.array([0.7, -0.4])
        np.testing.assert_allclose(dm(lin.f_disc, x, u, dt, lin.p).ravel(), Phi @ x + Gam @ u, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(dm(lin.F, x, u, dt, lin.p), Phi, rtol=1e-14, atol=1e-14)


def test_ekf_equals_textbook_kalman_filter_on_linear_model(lin):
    rng = np.random.default_rng(3)
    ekf = EKF(lin, LIN_TUNING, health=NO_GATE)  # the textbook filter has no gate (tests/test_health.py)
    x0 = np.array([0.0, 0.0, 0.0, 0.0])
    ekf.reset(x0)
    x, P = x0.copy(), LIN_TUNING.p0.copy()
    worst_x = worst_P = 0.0
    for u, z, dt, mask in linear_run(rng):
        res = ekf.step(u, z, dt, mask)
        x, P = textbook_kf(x, P, u, z, mask, dt, LIN_TUNING.q, LIN_TUNING.r)
        worst_x = max(worst_x, np.max(np.abs(res.x - x)))
        worst_P = max(worst_P, np.max(np.abs(ekf.P - P)))
        assert (res.status & Status.NO_MEASUREMENT) == (Status.NO_MEASUREMENT if not mask.any() else 0)
    # states are O(1), P entries O(1e-2..1)
    assert worst_x < 1e-10 and worst_P < 1e-10, (worst_x, worst_P)


def test_ukf_equals_ekf_on_linear_model(lin):
    """The unscented transform of a linear map is exact, so the UKF is the Kalman filter too."""
    rng = np.random.default_rng(4)
    ekf, ukf = EKF(lin, LIN_TUNING, health=NO_GATE), UKF(lin, LIN_TUNING, health=NO_GATE)
    x0 = np.array([1.0, -0.5, 0.2, 0.0])
    ekf.reset(x0)
    ukf.reset(x0)
    for u, z, dt, mask in linear_run(rng):
        re, ru = ekf.step(u, z, dt, mask), ukf.step(u, z, dt, mask)
        np.testing.assert_allclose(ru.x, re.x, rtol=0, atol=1e-8)
        np.testing.assert_allclose(ukf.P, ekf.P, rtol=0, atol=1e-8)
        np.testing.assert_allclose(ru.info["innovation"], re.info["innovation"], rtol=0, atol=1e-8)
        assert ru.info["nis"] == pytest.approx(re.info["nis"], rel=1e-7, abs=1e-8)
        assert ru.status == re.status


@pytest.mark.parametrize("alpha", [0.52, DEFAULT_ALPHA, 1.0, 1.5, 1.93])
def test_ukf_exact_on_linear_model_for_any_alpha(lin, alpha):
    rng = np.random.default_rng(5)
    ekf, ukf = EKF(lin, LIN_TUNING, health=NO_GATE), UKF(lin, LIN_TUNING, alpha=alpha, health=NO_GATE)
    ekf.reset(np.zeros(4))
    ukf.reset(np.zeros(4))
    for u, z, dt, mask in linear_run(rng, K=60):
        re, ru = ekf.step(u, z, dt, mask), ukf.step(u, z, dt, mask)
    np.testing.assert_allclose(ru.x, re.x, rtol=0, atol=1e-8)
    np.testing.assert_allclose(ukf.P, ekf.P, rtol=0, atol=1e-8)


def test_ut_weights():
    wm, wc, c = ut_weights(6, DEFAULT_ALPHA, 2.0, 0.0)
    assert c == pytest.approx(3.0)  # sigma points at +-sqrt(3) std for the 6-state model
    assert wm.sum() == pytest.approx(1.0) and wm[0] == pytest.approx(-1.0)
    assert np.all(wc >= 0)  # every covariance weight nonnegative: P_p is PSD by construction
    with pytest.raises(InputError):
        ut_weights(6, 0.0, 2.0, 0.0)
    # the square-root form needs every covariance weight >= 0: alpha in [0.518, 1.93] for beta 2, kappa 0
    for alpha in (0.5, 0.3, 1e-3, 2.0):
        with pytest.raises(InputError, match="negative covariance weight"):
            ut_weights(6, alpha, 2.0, 0.0)
    with pytest.raises(InputError):
        ut_weights(6, 1.0, 2.0, -6.0)


# ------------------------------------------------------------------------------------------------
# Skid-steer simulations


def simulate_skid(m, K, dt, x0, inputs, rng, meas_std=(0.02, 0.02, 0.01)):
    """Truth by the model's own f_disc (constant slips), measurements with Gaussian noise, phi wrapped."""
    xt = np.array(x0, dtype=float)
    U, Z, X = [], [], []
    for k in range(K):
        u = np.asarray(inputs(k * dt), dtype=float)
        xt = dm(m.f_disc, xt, u, dt, m.p).ravel()
        z = xt[:3] + rng.normal(0, meas_std)
        z[2] = wrap_angle(z[2])
        U.append(u)
        Z.append(z)
        X.append(xt.copy())
    return np.array(U), np.array(Z), np.array(X)


@pytest.mark.parametrize("cls", FILTERS)
def test_joseph_form_keeps_P_symmetric_positive_definite(skid, cls):
    rng = np.random.default_rng(11)
    dt = 0.05

    def inputs(t):  # drive, turn, stop one side, stop both, reverse
        phase = int(t // 10) % 5
        return [(4, 5), (3 + np.sin(t), 6), (0, 4), (0, 0), (-3, -2.5)][phase]

    U, Z, _ = simulate_skid(skid, 3000, dt, [0, 0, 0.2, 0.15, 0.1, 0.02], inputs, rng)
    f = cls(skid)
    f.reset(np.r_[Z[0], 0, 0, 0])
    min_eig = np.inf
    for k in range(1, len(U)):
        mask = (rng.uniform(size=3) > 0.2).astype(float)
        f.step(U[k], Z[k], dt, mask)
        assert np.array_equal(f.P, f.P.T)
        min_eig = min(min_eig, np.linalg.eigvalsh(f.P).min())
        assert min_eig > 0, k
    assert np.all(np.isfinite(f.P))


@pytest.mark.parametrize("cls", FILTERS)
def test_heading_crossing_pi_does_not_jump_the_innovation(skid, cls):
    rng = np.random.default_rng(12)
    dt = 0.05
    # turning on a circle at ~0.5 rad/s from just below pi: several crossings of +-pi
    U, Z, X = simulate_skid(skid, 800, dt, [0, 0, np.pi - 0.05, 0.1, 0.1, 0.0], lambda t: (2.0, 4.0), rng)
    assert np.sum(np.abs(np.diff(Z[:, 2])) > np.pi) >= 4  # the measured heading wrapped
    f = cls(skid)
    f.reset(np.r_[Z[0], 0.1, 0.1, 0.0], P0=np.diag([4e-4, 4e-4, 1e-4, 0.01, 0.01, 0.01]))
    innov, err = [], []
    for k in range(1, len(U)):
        res = f.step(U[k], Z[k], dt)
        innov.append(res.info["innovation"][2])
        err.append(wrap_angle(res.x[2] - X[k, 2]))
        assert -np.pi < res.x[2] <= np.pi
    innov, err = np.abs(innov), np.abs(err)
    # innovation std sqrt(P_phi + r_phi) ~ 0.012 rad: 0.1 is ~8 std, a jump would be ~2 pi
    assert innov.max() < 0.1, innov.max()
    assert err.max() < 0.05


@pytest.mark.parametrize("cls", FILTERS)
def test_rotating_the_world_rotates_the_estimate(skid, cls):
    """Reference: the same drive seen in a world rotated by c = pi - 0.2, so the heading now crosses
    +-pi six times. With isotropic X/Y tuning the estimate must be the rotated one and the slips the
    same. EKF: exact (to rounding). UKF: its sigma points come from a Cholesky factor, which is not
    rotation-equivariant, so the two runs use different (equally valid) square roots and agree to the
    transform's accuracy: measured 6e-5 on the slips; an unwrapped heading residual gives 6e-2."""
    rng = np.random.default_rng(41)
    dt = 0.05
    U, Z, X = simulate_skid(skid, 400, dt, [0, 0, 0.3, 0.15, 0.1, 0.05],
                            lambda t: (4.235 + 1.5 * np.sin(t), 4.0 + 1.5 * np.sin(t + 2.0)), rng)
    c = np.pi - 0.2
    R = np.array([[np.cos(c), -np.sin(c)], [np.sin(c), np.cos(c)]])
    Zr = np.c_[Z[:, :2] @ R.T, wrap_angle(Z[:, 2] + c)]
    assert np.sum(np.abs(np.diff(Zr[:, 2])) > np.pi) >= 4
    a, b = cls(skid), cls(skid)
    a.reset(np.r_[Z[0], 0, 0, 0])
    b.reset(np.r_[Zr[0], 0, 0, 0])
    tol = 1e-10 if cls is EKF else 1e-3
    for k in range(1, len(U)):
        ra, rb = a.step(U[k], Z[k], dt), b.step(U[k], Zr[k], dt)
        np.testing.assert_allclose(rb.x[:2], R @ ra.x[:2], rtol=0, atol=tol)
        assert abs(wrap_angle(ra.x[2] + c - rb.x[2])) < tol
        np.testing.assert_allclose(rb.x[3:], ra.x[3:], rtol=0, atol=tol)
        np.testing.assert_allclose(b.P[2:, 2:], a.P[2:, 2:], rtol=0, atol=tol * 1e-2)


@dataclasses.dataclass(frozen=True)
class Compass(ModelSpec):
    """Heading from a biased gyro, measured by a compass that reports the wrapped heading.

    Its h wraps, so near +-pi the measurement sigma points straddle the cut: the test model for the
    circular mean. Shifting the heading by a constant changes nothing else (f and h commute with it)."""

    name = "compass"
    states = ("phi", "b")
    inputs = ("gyro",)
    measurements = ("psi",)
    slip_states = ("b",)
    angle_states = ("phi",)
    angle_measurements = ("psi",)

    def dynamics(self, x, u):
        return ca.vertcat(u[0] - x[1], 0)

    def measurement(self, x, u):
        return wrap_angle(x[0])


@pytest.mark.parametrize("cls", FILTERS)
def test_heading_shift_equivariance_with_wrapping_measurement(cls):
    """Reference: the run near heading 0 (no wrap anywhere), shifted by pi. With a sigma-point heading
    spread of a few tenths of a radian, an arithmetic mean of the straddling measurement sigma points (~0 instead of
    ~pi) or an unwrapped residual would break it by O(1); the circular mean keeps it exact."""
    m = Model(Compass())
    tuning = Tuning(process_std=(0.05, 0.01), meas_std=(0.2,), init_std=(0.3, 0.1))
    rng = np.random.default_rng(51)
    dt = 0.1
    phi, bias = 0.0, 0.05
    runs = [cls(m, tuning), cls(m, tuning)]
    runs[0].reset([0.0, 0.0])
    runs[1].reset([np.pi, 0.0])
    crossed = 0
    for k in range(300):
        gyro = 0.8 * np.sin(0.05 * k) + bias
        phi += (gyro - bias) * dt
        z = phi + rng.normal(0, 0.2)
        r0 = runs[0].step([gyro], [wrap_angle(z)], dt)
        r1 = runs[1].step([gyro], [wrap_angle(z + np.pi)], dt)
        crossed += abs(r1.x[0]) > 3.0
        assert abs(wrap_angle(r1.x[0] - r0.x[0] - np.pi)) < 1e-9
        assert r1.x[1] == pytest.approx(r0.x[1], abs=1e-9)
        np.testing.assert_allclose(runs[1].P, runs[0].P, rtol=1e-9, atol=1e-12)
        assert abs(r1.info["innovation"][0] - r0.info["innovation"][0]) < 1e-9
    assert crossed > 20


@pytest.mark.parametrize("cls", FILTERS)
def test_ukf_and_ekf_at_exactly_pi(skid, cls):
    """Heading estimate at pi with sigma points on both sides of the cut; measurement at -pi + tiny."""
    f = cls(skid)
    f.reset([0, 0, np.pi, 0.1, 0.1, 0.0])
    res = f.step([3, 3], [0.0, 0.0, -np.pi + 1e-3], 0.01)
    assert abs(res.info["innovation"][2]) < 0.01
    assert abs(wrap_angle(res.x[2] - np.pi)) < 0.01


def test_fully_masked_step_is_pure_prediction_ekf(skid, wheel):
    for m, x, u in ((skid, [1.0, -2.0, 3.1, 0.2, 0.1, 0.05], [3.0, 4.5]), (wheel, [0.1, 0.2, 5.0, 0.3, 0.1], [0.05, 0.7])):
        f = EKF(m)
        x = np.asarray(x)
        f.reset(x)
        P = f.P.copy()
        dt = 0.1
        res = f.step(u, np.full(m.nz, np.nan), dt, np.zeros(m.nz))
        x_p = dm(m.f_disc, x, u, dt, m.p).ravel()
        x_p[m.angle_state_mask] = wrap_angle(x_p[m.angle_state_mask])
        F = dm(m.F, x, u, dt, m.p)
        P_p = F @ P @ F.T + np.diag(f.tuning.q) * dt
        np.testing.assert_allclose(res.x, x_p, rtol=0, atol=1e-14)
        np.testing.assert_allclose(f.P, P_p, rtol=1e-13, atol=1e-16)
        assert res.status & Status.NO_MEASUREMENT
        assert res.info["nis"] == 0 and not np.any(res.info["innovation"])


def test_fully_masked_step_is_pure_prediction_ukf(skid, lin):
    """UKF: the unscented prediction (FilterPy's predict as reference); linear model: f_disc, F P F^T + Q."""
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    x = np.array([1.0, -2.0, 1.1, 0.2, 0.1, 0.05])
    u, dt = np.array([3.0, 4.5]), 0.1
    f = UKF(skid)
    f.reset(x)
    fp = UnscentedKalmanFilter(6, 3, dt, hx=None, fx=lambda s, dt, u: dm(skid.f_disc, s, u, dt, skid.p).ravel(),
                               points=MerweScaledSigmaPoints(6, DEFAULT_ALPHA, 2.0, 0.0))
    fp.x, fp.P, fp.Q = x.copy(), f.P.copy(), np.diag(f.tuning.q) * dt
    fp.predict(dt=dt, u=u)
    res = f.step(u, np.full(3, np.nan), dt, np.zeros(3))
    np.testing.assert_allclose(res.x, fp.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(f.P, fp.P, rtol=1e-10, atol=1e-15)
    assert res.status & Status.NO_MEASUREMENT and res.info["nis"] == 0

    g = UKF(lin, LIN_TUNING)
    x = np.array([0.3, -1.0, 2.0, 0.5])
    g.reset(x)
    res = g.step([0.7, -0.4], [np.nan] * 3, 0.2, [0, 0, 0])
    Phi, Gam = rk4_linear(0.2)
    np.testing.assert_allclose(res.x, Phi @ x + Gam @ [0.7, -0.4], rtol=0, atol=1e-13)
    np.testing.assert_allclose(g.P, Phi @ LIN_TUNING.p0 @ Phi.T + np.diag(LIN_TUNING.q) * 0.2, rtol=1e-12, atol=1e-14)


# ------------------------------------------------------------------------------------------------
# Stopped wheel: slips held


def held_check(f, u_stop, idx, z_fn, steps=200):
    x0, P0 = f.x.copy(), f.P.copy()
    for k in range(steps):
        res = f.step(u_stop, z_fn(k), 0.05)
        assert res.status & Status.SLIP_HELD
        assert np.all(np.isfinite(res.x)) and np.all(np.isfinite(f.P))
    return x0[idx], np.diag(P0)[idx], f.x[idx], np.diag(f.P)[idx]


def assert_held(cls, x0, p0, x1, p1):
    """The EKF holds the estimate bit for bit (its gain row is 0, its prediction the identity); the
    variance of both filters is recomputed by the square-root factorisation each step, held to rounding
    (measured after 2,000 held steps: EKF 1.2e-14, UKF 2.8e-13 relative); an unheld variance moves by
    1e-3 relative and more per step."""
    if cls is EKF:
        assert np.array_equal(x1, x0)
        np.testing.assert_allclose(p1, p0, rtol=1e-13)
    else:  # the unscented transform's weighted sums: the estimate too (measured drift ~1e-14)
        np.testing.assert_allclose(x1, x0, rtol=0, atol=1e-13)
        np.testing.assert_allclose(p1, p0, rtol=1e-12)


@pytest.mark.parametrize("cls", FILTERS)
def test_stopped_wheel_holds_slip_skid_steer(skid, cls):
    rng = np.random.default_rng(21)
    f = cls(skid)
    f.reset([0, 0, 0.3, 0.1, 0.1, 0.0])
    for k in range(100):  # moving: slips become correlated with the pose
        f.step([3.0, 3.5], [0.02 * k, 0.006 * k, 0.3] + rng.normal(0, 0.01, 3), 0.05)
    i_l, i_r, alpha = (skid.state_index(s) for s in ("i_l", "i_r", "alpha"))
    # left wheel stopped (pivot turn): i_l held, i_r and alpha still estimated
    x0, p0, x1, p1 = held_check(f, [0.0, 2.0], [i_l], lambda k: f.x[:3] + rng.normal(0, 0.01, 3))
    before_r = f.x[i_r]
    assert_held(cls, x0, p0, x1, p1)
    # both wheels stopped: every slip held, NaN-free
    x0, p0, x1, p1 = held_check(f, [0.0, 0.0], [i_l, i_r, alpha], lambda k: f.x[:3] + rng.normal(0, 0.01, 3))
    assert_held(cls, x0, p0, x1, p1)
    assert x1[1] == pytest.approx(before_r, abs=1e-13)


@pytest.mark.parametrize("cls", FILTERS)
def test_stopped_wheel_holds_slip_single_wheel(wheel, cls):
    f = cls(wheel)
    f.reset([0, 0, 0, 0.2, 0.05])
    for k in range(50):
        f.step([0.05, 0.3], [0.05 * 0.05 * k, 0.0, 0.6 * 0.05 * k], 0.05)
    idx = [wheel.state_index("i"), wheel.state_index("delta")]
    z_hold = f.x[:3].copy()
    x0, p0, x1, p1 = held_check(f, [0.0, 0.3], idx, lambda k: z_hold + 1e-3 * np.sin(k))
    assert_held(cls, x0, p0, x1, p1)


# ------------------------------------------------------------------------------------------------
# Rejected inputs


BAD_STEPS = [
    (dict(u=[1.0, 2.0, 3.0]), "u: expected shape"),
    (dict(z=[0.0, 0.0]), "z: expected shape"),
    (dict(mask=[1, 1]), "mask: expected shape"),
    (dict(mask=[1, 0.5, 1]), "mask: entries must be 0 or 1"),
    (dict(u=[np.nan, 1.0]), "u: non-finite"),
    (dict(u=[1.0, np.inf]), "u: non-finite"),
    (dict(z=[0.0, np.nan, 0.0]), "z: non-finite measurement Y"),
    (dict(z=[-np.inf, 0.0, 0.0]), "z: non-finite measurement X"),
    (dict(dt=0.0), "dt: must be finite and > 0"),
    (dict(dt=-0.05), "dt: must be finite and > 0"),
    (dict(dt=np.nan), "dt: must be finite and > 0"),
    (dict(dt="fast"), "dt: expected a number"),
]


@pytest.mark.parametrize("cls", FILTERS)
@pytest.mark.parametrize("bad,message", BAD_STEPS)
def test_bad_inputs_raise_and_keep_state(skid, cls, bad, message):
    f = cls(skid)
    f.reset([0.1, 0.2, 0.3, 0.1, 0.1, 0.0])
    f.step([3.0, 3.0], [0.12, 0.2, 0.3], 0.05)
    x0, P0 = f.x.copy(), f.P.copy()
    args = dict(u=[3.0, 3.0], z=[0.15, 0.2, 0.3], dt=0.05, mask=None) | bad
    with pytest.raises(InputError, match=message):
        f.step(**args)
    assert np.array_equal(f.x, x0) and np.array_equal(f.P, P0)
    f.step([3.0, 3.0], [0.15, 0.2, 0.3], 0.05)  # still usable


@pytest.mark.parametrize("cls", FILTERS)
def test_step_before_reset_and_bad_reset(skid, cls):
    f = cls(skid)
    with pytest.raises(InputError, match="reset"):
        f.step([1.0, 1.0], [0.0, 0.0, 0.0], 0.05)
    f.reset([0.1, 0.2, 0.3, 0.1, 0.1, 0.0])
    x0, P0 = f.x.copy(), f.P.copy()
    for kw in (dict(x0=[0.0] * 5), dict(x0=[np.nan] * 6), dict(x0=[0.0] * 6, P0=np.ones((6, 5))),
               dict(x0=[0.0] * 6, P0=-np.eye(6)), dict(x0=[0.0] * 6, P0=np.triu(np.ones((6, 6))))):
        with pytest.raises(InputError):
            f.reset(**kw)
        assert np.array_equal(f.x, x0) and np.array_equal(f.P, P0)


@pytest.mark.parametrize("cls", FILTERS)
def test_filters_need_positive_definite_P0(skid, cls):
    """The covariance is carried as its Cholesky factor: P0 must be positive definite, by an absolute
    test (the factorisation itself, as the MHE's init), not one relative to the largest variance."""
    with pytest.raises(InputError, match="init_std"):
        cls(skid, Tuning(process_std=(1e-3,) * 6, meas_std=(0.02, 0.02, 0.01), init_std=(0, 0, 0, 0.3, 0.3, 0.2)))
    f = cls(skid)
    f.reset([0.0] * 6)
    for P0 in (np.diag([0, 0, 0, 0.1, 0.1, 0.1]),  # the paper's semi-definite P0
               np.diag([1e4, 1e4, 1e-4, 0.09, 0.09, -0.005]),  # indefinite beside a large variance (issue 15)
               np.diag([1e30, 1, 1, 1, 1, 1])):
        with pytest.raises(InputError, match=r"P0\[\d, \d\] = .* outside its range"):
            f.reset([0.0] * 6, P0=P0)
    # variances in range, indefinite by a correlation beside a large variance: the Cholesky says so
    P0 = np.diag([1e4, 1e4, 1e-4, 0.09, 0.09, 0.04])
    P0[3, 4] = P0[4, 3] = 0.1
    with pytest.raises(InputError, match="P0: not positive definite .Cholesky pivot 4"):
        f.reset([0.0] * 6, P0=P0)
    # a tiny positive variance beside huge ones is fine, and the factor is the one carried
    P0 = np.diag([1e8, 1e8, 1e-10, 0.09, 0.09, 0.04])
    f.reset([0.0] * 6, P0=P0)
    np.testing.assert_array_equal(f.L, np.sqrt(P0))
    np.testing.assert_array_equal(f.P, P0)


@pytest.mark.parametrize("cls", FILTERS)
def test_nan_in_masked_measurement_is_fine(skid, cls):
    a, b = cls(skid), cls(skid)
    for f in (a, b):
        f.reset([0.1, 0.2, 0.3, 0.1, 0.1, 0.0])
    ra = a.step([3.0, 3.2], [0.15, np.nan, 0.3], 0.05, mask=[1, 0, 1])
    rb = b.step([3.0, 3.2], [0.15, 123.0, 0.3], 0.05, mask=[1, 0, 1])
    assert np.all(np.isfinite(ra.x)) and np.array_equal(ra.x, rb.x) and np.array_equal(a.P, b.P)
    assert ra.info["innovation"][1] == 0


@pytest.mark.parametrize("build", [ekf_step_function, ukf_step_function])
def test_step_function_ignores_masked_nan_when_called_directly(skid, build):
    """The C runtime calls the Function itself: a masked NaN must not reach the arithmetic."""
    fn = build(skid)
    x, P = np.array([0.1, 0.2, 0.3, 0.1, 0.1, 0.0]), np.diag([1e-3] * 3 + [0.05] * 3)
    rest = (np.array([1.0, 0.0, 1.0]), 0.05, np.full(6, 1e-4), np.array([4e-4, 4e-4, 1e-4]), skid.p)
    out = [np.array(o.full()) for o in fn(x, P, [3.0, 3.2], [0.15, np.nan, 0.3], *rest)]
    ref = [np.array(o.full()) for o in fn(x, P, [3.0, 3.2], [0.15, 0.0, 0.3], *rest)]
    assert all(np.all(np.isfinite(o)) for o in out)
    assert all(np.array_equal(a, b) for a, b in zip(out, ref))


# ------------------------------------------------------------------------------------------------
# Convergence and external references


def varying_drive(t):
    return (4.0 + 2.0 * np.sin(0.6 * t), 4.0 + 2.0 * np.sin(0.4 * t + 1.0))


@pytest.mark.parametrize("cls", FILTERS)
def test_converges_to_constant_slips(skid, cls):
    """Constant slips, noise as the tuning's R; the random walk of the slips is given a small std
    since the truth is constant. Tolerance: 4 posterior std (the filter's own P, consistent here as
    the model is exact and the noise Gaussian with the assumed R), and that std itself < 0.02."""
    rng = np.random.default_rng(31)
    truth = np.array([0.2, 0.1, 0.05])
    dt = 0.05
    U, Z, X = simulate_skid(skid, 1600, dt, np.r_[0, 0, 0.3, truth], varying_drive, rng)
    tuning = Tuning(process_std=(1e-3, 1e-3, 1e-3, 2e-3, 2e-3, 2e-3), meas_std=(0.02, 0.02, 0.01),
                    init_std=(0.02, 0.02, 0.01, 0.3, 0.3, 0.2))
    f = cls(skid, tuning)
    f.reset(np.r_[Z[0], 0, 0, 0])
    for k in range(1, len(U)):
        f.step(U[k], Z[k], dt)
    idx = skid.slip_index
    est, std = f.x[idx], np.sqrt(np.diag(f.P)[idx])
    assert np.all(std < 0.02), std
    assert np.all(np.abs(est - truth) < 4 * std), (est, truth, std)


def test_ukf_matches_filterpy(skid):
    """FilterPy's UnscentedKalmanFilter, MerweScaledSigmaPoints(alpha, beta=2, kappa=0), fx = f_disc,
    hx = h, Q = diag(q) dt added after the transform, sigma points redrawn after predict (as ours).
    FilterPy's defaults (arithmetic mean, np.subtract residuals) are used: the heading stays in
    (-1, 0.5) rad, far from +-pi, where our circular mean and wrapped residuals coincide with them to
    rounding (the heading spread of the sigma points is ~0.01 rad). Every wheel keeps moving (no hold)."""
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    rng = np.random.default_rng(41)
    dt = 0.05
    drive = lambda t: (4.235 + 1.5 * np.sin(t), 4.0 + 1.5 * np.sin(t + 2.0))  # noqa: E731
    U, Z, X = simulate_skid(skid, 400, dt, [0, 0, 0.3, 0.15, 0.1, 0.05], drive, rng)
    assert np.all(np.abs(X[:, 2]) < 1.5)
    ukf = UKF(skid)
    x0 = np.r_[Z[0], 0, 0, 0]
    ukf.reset(x0)
    fp = UnscentedKalmanFilter(6, 3, dt, hx=lambda s, u: dm(skid.h, s, u, skid.p).ravel(),
                               fx=lambda s, dt, u: dm(skid.f_disc, s, u, dt, skid.p).ravel(),
                               points=MerweScaledSigmaPoints(6, ukf.alpha, ukf.beta, ukf.kappa))
    fp.x, fp.P, fp.R = x0.copy(), ukf.tuning.p0.copy(), np.diag(ukf.tuning.r)
    for k in range(1, len(U)):
        res = ukf.step(U[k], Z[k], dt)
        fp.Q = np.diag(ukf.tuning.q) * dt
        fp.predict(dt=dt, u=U[k])
        fp.update(Z[k], u=U[k])
        np.testing.assert_allclose(res.x, fp.x, rtol=0, atol=1e-8)
        sd = np.sqrt(np.diag(fp.P))
        np.testing.assert_allclose(ukf.P / np.outer(sd, sd), fp.P / np.outer(sd, sd), rtol=0, atol=1e-8)
        np.testing.assert_allclose(res.info["innovation"], fp.y, rtol=0, atol=1e-8)


def test_ekf_matches_filterpy(skid):
    """FilterPy's ExtendedKalmanFilter with predict_x overridden by f_disc (its documented extension
    point), F = model.F, Q = diag(q) dt; its update is the Joseph form with K = P H^T inv(S)."""
    from filterpy.kalman import ExtendedKalmanFilter

    class Reference(ExtendedKalmanFilter):
        def predict_x(self, u=0):
            self.x = dm(skid.f_disc, self.x, u, self.dt, skid.p).ravel()

    rng = np.random.default_rng(42)
    dt = 0.05
    U, Z, X = simulate_skid(skid, 400, dt, [0, 0, 0.3, 0.15, 0.1, 0.05],
                            lambda t: (4.235 + 1.5 * np.sin(t), 4.0 + 1.5 * np.sin(t + 2.0)), rng)
    ekf = EKF(skid, health=NO_GATE)  # FilterPy has no gate
    x0 = np.r_[Z[0], 0, 0, 0]
    ekf.reset(x0)
    fp = Reference(6, 3)
    fp.x, fp.P, fp.R, fp.dt = x0.copy(), ekf.tuning.p0.copy(), np.diag(ekf.tuning.r), dt
    for k in range(1, len(U)):
        res = ekf.step(U[k], Z[k], dt)
        fp.F = dm(skid.F, fp.x, U[k], dt, skid.p)
        fp.Q = np.diag(ekf.tuning.q) * dt
        fp.predict(u=U[k])
        fp.update(Z[k], lambda s: dm(skid.H, s, U[k], skid.p), lambda s: dm(skid.h, s, U[k], skid.p).ravel())
        np.testing.assert_allclose(res.x, fp.x, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ekf.P, fp.P, rtol=1e-9, atol=1e-15)


# ------------------------------------------------------------------------------------------------
# Issue 15: a covariance that cannot lose definiteness, inputs bounded


@pytest.mark.parametrize("build", [ekf_step_function, ukf_step_function])
def test_huge_wheel_speed_then_a_fix_keeps_P_positive_definite(skid, build):
    """Issue 15's reproduction: one masked step with a wheel speed of 1e7 (the position variance grows
    to 4e18), then one fix. The previous EKF update (P_p - M) gave P diag (128, 0, ...) there with a
    negative eigenvalue, after which every fix was rejected. The square-root step (called directly:
    the runners reject 1e7 as out of range) keeps the factor's pivots > 0 and P = L L^T positive
    definite, and the fix shrinks the variances it measures."""
    from slipest.models.estimator import default_tuning

    t = default_tuning(skid)
    fn = build(skid)
    x, L = np.array([0.0, 0.0, 0.3, 0.1, 0.1, 0.0]), np.linalg.cholesky(t.p0)
    priors = []
    for u, z, mask in (([1e7, 1e7], [0.0] * 3, [0, 0, 0]), ([3.0, 3.0], [0.1, 0.0, 0.3], [1, 1, 1])):
        x, L, P, _, nis, _, pivot = (np.array(o.full()) for o in fn(x, L, u, z, mask, 0.05, t.q, t.r, skid.p))
        x = x.ravel()
        priors.append(np.diag(P).copy())
        assert pivot.item() > 0 and np.all(np.isfinite(P)) and np.isfinite(nis.item())
        assert np.array_equal(P, P.T)
        np.testing.assert_array_equal(np.triu(L, 1), 0)
        assert np.all(np.diag(L) > 0)
        assert np.linalg.eigvalsh(L @ L.T).min() > 0
    assert np.all(priors[1][:3] < 1e-3) and np.all(priors[1] <= priors[0])


@pytest.mark.parametrize("cls", FILTERS)
def test_inputs_outside_their_ranges_are_rejected(skid, cls):
    """slipest.models.ranges: dt <= dt_max, wheel speeds within +-500 rad/s, a measurement within the
    range of the state it reads, x0 within the state ranges; rejected with the state unchanged. A finite
    but extreme z (DBL_MAX) used to give an accepted step with NIS = inf."""
    from slipest.models import ranges

    f = cls(skid)
    f.reset([0.1, 0.2, 0.3, 0.1, 0.1, 0.0])
    f.step([3.0, 3.0], [0.12, 0.2, 0.3], 0.05)
    x0, L0 = f.x.copy(), f.L.copy()
    big = np.finfo(float).max
    for kw, message in ((dict(dt=big), r"dt = 1.79769e\+308 is outside its range \[0, 3600\]"),
                        (dict(dt=ranges.DT_MAX * 1.001), "dt = 3603.6 is outside"),
                        (dict(u=[1e7, 3.0]), r"u: w_l = 1e\+07 is outside its range \[-500, 500\]"),
                        (dict(u=[3.0, -501.0]), "u: w_r = -501 is outside"),
                        (dict(z=[big, 0.2, 0.3]), r"z: X = 1.79769e\+308 is outside its range \[-1e\+07, 1e\+07\]"),
                        (dict(z=[0.1, 0.2, 30.0]), "z: phi = 30 is outside")):
        args = dict(u=[3.0, 3.0], z=[0.15, 0.2, 0.3], dt=0.05) | kw
        with pytest.raises(InputError, match=message):
            f.step(**args)
        assert np.array_equal(f.x, x0) and np.array_equal(f.L, L0)
    # a masked entry is not read, so not checked; dt = dt_max is a step
    res = f.step([3.0, 3.0], [big, 0.2, 0.3], 0.05, mask=[0, 1, 1])
    assert np.isfinite(res.info["nis"])
    res = f.step([3.0, 3.0], [0.15, 0.2, 0.3], ranges.DT_MAX)
    assert np.isfinite(res.info["nis"])
    with pytest.raises(InputError, match=r"x0: i_l = 2 is outside its range \[-1, 0.95\]"):
        f.reset([0.0, 0.0, 0.0, 2.0, 0.0, 0.0])
    with pytest.raises(InputError, match=r"tuning.meas_std: a std must be in \[1e-09, 10000\], got 1e-10"):
        cls(skid, Tuning((1e-3,) * 6, (1e-10, 0.02, 0.01), (0.02,) * 6))


@pytest.mark.parametrize("cls", FILTERS)
def test_sideslip_stays_in_its_range_after_an_outage(cls):
    """Issue 15: after a 30 s outage in paper 001's radical cornering the UKF's sideslip left for
    -pi/2 and settled near -pi in 2 of 3 seeds (tan(alpha) has period pi: the model cannot tell). The
    filters project the slips onto the model's slip bounds after each update: alpha stays in
    [-1, 1] and is back at the truth once the fixes return."""
    from slipest.models import scenarios

    for seed in range(3):
        sc = scenarios.make_scenario("p001_radical_cornering", seed=seed, duration=90.0)
        mask, Z = sc.mask.copy(), sc.Z.copy()
        off = (sc.t >= 20) & (sc.t < 50)
        mask[off], Z[off] = 0, np.nan
        res = cls(sc.model).run(sc.t, sc.U, Z, mask)
        k = sc.model.state_index("alpha")
        lo, hi = sc.model.slip_bounds()
        assert np.all(res.x[:, k] >= lo[k]) and np.all(res.x[:, k] <= hi[k])
        assert abs(res.x[-1, k] - sc.x_true[-1, k]) < 0.05, (seed, res.x[-1, k])


# ------------------------------------------------------------------------------------------------
# Issue 13: the sequential square-root update equals the batch Joseph form


def joseph_reference(model, x, P, u, z, mask, dt, q, r):
    """One EKF step in numpy, written from the textbook, not from the step Function: the covariance as a
    matrix, P_p = F P F^T + diag(q obs) dt, the batch gain K = P_p H^T S^-1 with the rows of held states
    zeroed (K' = D K), x = x_p + K' y and the Joseph form (I - K' H) P_p (I - K' H)^T + K' R K'^T, masked
    channels dropped (their rows and columns removed)."""
    obs = dm(model.observable, x, u, model.p).ravel()
    x_p = dm(model.f_disc, x, u, dt, model.p).ravel()
    F = dm(model.F, x, u, dt, model.p)
    P_p = F @ P @ F.T + np.diag(q * obs * dt)
    keep = mask > 0.5
    H = dm(model.H, x_p, u, model.p)[keep]
    y = (z - dm(model.h, x_p, u, model.p).ravel())[keep]
    ang = np.asarray(model.angle_measurement_mask, dtype=bool)[keep]
    y[ang] = wrap_angle(y[ang])
    S = H @ P_p @ H.T + np.diag(r[keep])
    K = np.diag(obs) @ np.linalg.solve(S, H @ P_p).T
    A = np.eye(model.nx) - K @ H
    x_new = x_p + K @ y
    x_new[model.angle_state_mask] = wrap_angle(x_new[model.angle_state_mask])
    return x_new, A @ P_p @ A.T + K @ np.diag(r[keep]) @ K.T, y @ np.linalg.solve(S, y)


@pytest.mark.parametrize("name", ["skid_steer", "single_wheel", "skid_steer_gyro_doppler"])
def test_ekf_step_equals_batch_joseph_form(name):
    """Every step of a run (moving, stopped wheels: held slips, masked channels) against
    :func:`joseph_reference` from the same (x, P): estimate, covariance and NIS within 1e-12 relative."""
    model = get_model(name)
    ekf = EKF(model)
    step = ekf.step_function
    rng = np.random.default_rng(5)
    dt = 0.05
    x = np.zeros(model.nx)
    x[3:6] = [0.2, 0.1, 0.05][: model.nx - 3] if model.nx > 5 else [0.2, 0.1]
    L = np.linalg.cholesky(np.diag(rng.uniform(0.01, 0.2, model.nx)) + 0.01)
    s = ca.SX.sym("s", model.nx)
    project = ca.Function("project", [s], [project_slips(model, s)])  # the slip bounds, as the EKF's
    held_seen = masked_seen = 0
    for k in range(300):
        if model.name == "single_wheel":
            u = np.array([0.0 if 100 <= k < 130 else 0.3 + 0.1 * np.sin(0.05 * k), 0.02 * k])
        else:
            w = 0.0 if 100 <= k < 130 else 4 + np.sin(0.05 * k)
            u = np.array([w, 0.0 if 200 <= k < 220 else w + 1.5])
        z = dm(model.h, x, u, model.p).ravel() + rng.normal(0, 0.05, model.nz)
        mask = (rng.uniform(size=model.nz) > 0.25).astype(float)
        q, r = np.asarray(ekf.tuning.q, float), np.asarray(ekf.tuning.r, float)
        x_ref, P_ref, nis_ref = joseph_reference(model, x, L @ L.T, u, z, mask, dt, q, r)
        x_new, L_new, P_new, _innov, nis, obs, pivot = (np.array(v) for v in step(x, L, u, z, mask, dt, q, r, model.p))
        x_ref = dm(project, x_ref).ravel()
        n = model.nx
        P_new = P_new.reshape(n, n, order="F")
        L_new = L_new.reshape(n, n, order="F")
        assert pivot.item() > 0
        np.testing.assert_allclose(x_new.ravel(), x_ref, rtol=1e-12, atol=1e-12 * max(1.0, np.max(np.abs(x_ref))))
        sd = np.sqrt(np.diag(P_ref))
        np.testing.assert_allclose(P_new / np.outer(sd, sd), P_ref / np.outer(sd, sd), rtol=0, atol=1e-12)
        np.testing.assert_allclose(L_new @ L_new.T, P_new, rtol=1e-15, atol=1e-15 * np.max(np.abs(P_new)))
        np.testing.assert_allclose(nis.item(), nis_ref, rtol=1e-12, atol=1e-15)
        held_seen += int(np.any(obs.ravel() == 0))
        masked_seen += int(np.any(mask == 0))
        x, L = x_new.ravel(), L_new
    assert held_seen >= 20 and masked_seen >= 100
