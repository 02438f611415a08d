"""The SMO's lean profile (issue 13): first-order filters, no per-step Lyapunov proxies, the conditions
checked by smo_check once per check_period; its C (slipest codegen --smo-profile lean) against the
Python runner in double and float."""

import subprocess
import sys

import numpy as np
import pytest

from slipest import c
from slipest.models import get_model
from slipest.models.estimator import InputError, Status
from slipest.models.smo import SMO, SMOOptions

SK = get_model("skid_steer")
SW = get_model("single_wheel")
LEAN = SMOOptions(profile="lean")


def simulate(model, x0, U, dt):
    """Truth by the model's RK4 step with the input held over each interval (time convention)."""
    X = np.empty((len(U), model.nx))
    X[0] = x0
    for k in range(1, len(U)):
        X[k] = np.asarray(model.f_disc(X[k - 1], U[k], dt, model.p)).reshape(-1)
    return X


def turn(K=1500, dt=0.02, slips=(0.1, 0.2, 0.05)):
    U = np.tile([6.0, 8.0], (K, 1))
    X = simulate(SK, [0, 0, 0, *slips], U, dt)
    Z = X[:, :3].copy()
    Z[:, 2] = np.angle(np.exp(1j * Z[:, 2]))
    return np.arange(K) * dt, U, Z, X


def test_options():
    assert LEAN.order == 1 and SMOOptions().order == 2 and SMOOptions(order=3).order == 3
    assert LEAN.structure()["profile"] == "lean"
    for bad, msg in (({"profile": "lean", "order": 2}, "order"), ({"profile": "tiny"}, "profile"),
                     ({"profile": "lean", "check_period": 0.0}, "check_period")):
        with pytest.raises(InputError, match=msg):
            SMOOptions(**bad)
    with pytest.raises(InputError, match="feedforward"):
        SMO(SK, options=LEAN, feedforward=True)
    smo = SMO(SK, options=LEAN)
    assert smo.check_function is not None and SMO(SK).check_function is None
    assert smo.step_function.numel_in(0) < SMO(SK).step_function.numel_in(0)  # no proxy filters in the state


def test_lean_converges_as_the_full_observer_on_a_constant_slip_turn():
    t, U, Z, X = turn()
    full, lean = (SMO(SK, options=o).run(t, U, Z, x0=X[0]) for o in (SMOOptions(), LEAN))
    tail = slice(len(t) // 2, None)
    for res in (full, lean):
        np.testing.assert_allclose(res.x[tail, 3:6], X[tail, 3:6], atol=2e-3)
    assert not np.any(lean.status & int(Status.GAIN_VIOLATION))


def test_checks_once_per_period_and_flag_a_small_gain():
    """A spin in place (phi_dot 4.8 rad/s) against Lw = 3.5: the lean observer flags Lw at its checks
    only (one per second of data), never Lv, as the full observer flags it at every step."""
    dt, K = 0.01, 500
    U = np.tile([-8.0, 8.0], (K, 1))
    X = simulate(SK, [0, 0, 0, 0.0, 0.0, 0.0], U, dt)
    Z = X[:, :3].copy()
    Z[:, 2] = np.angle(np.exp(1j * Z[:, 2]))
    smo = SMO(SK, gains={"Lw": 3.5}, options=LEAN)
    res = smo.run(np.arange(K) * dt, U, Z, x0=X[0])
    flagged = np.flatnonzero(res.status & int(Status.GAIN_VIOLATION))
    period = round(LEAN.check_period / dt)
    # the first step starts the first window (the reset had no z0), then one check per period
    assert smo.checks == 1 + (K - 2) // period
    assert smo.violations["Lw"] == len(flagged) == smo.checks - 1 and smo.violations["Lv"] == 0
    # a window ends at the first step where the summed dt reaches the period (100 or 101 sums of 0.01)
    assert flagged[0] in (1 + period, 2 + period) and set(np.diff(flagged)) <= {period, period + 1}
    np.testing.assert_allclose(res.info["bound"][flagged - 1, 2], 4.8, rtol=0.02)  # the mean yaw rate (info from step 1)


def test_single_wheel_lean_tracks_slip():
    dt, K = 0.01, 2000
    U = np.column_stack([np.full(K, 0.1), np.linspace(0, 2.0, K)])
    X = simulate(SW, [0, 0, 0, 0.3, 0.1], U, dt)
    res = SMO(SW, options=LEAN).run(np.arange(K) * dt, U, X[:, :3], x0=X[0])
    np.testing.assert_allclose(res.x[-200:, 3:5], X[-200:, 3:5], atol=5e-3)
    assert not np.any(res.status & int(Status.GAIN_VIOLATION))


@pytest.fixture(scope="module")
def lean_generated(tmp_path_factory):
    gen = tmp_path_factory.mktemp("generated_lean")
    p = subprocess.run([sys.executable, "-m", "slipest", "codegen", "--model", "skid_steer,single_wheel",
                        "--smo-profile", "lean", "--out", str(gen)], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "smo_check" in (gen / "slip_skid_steer_smo_d.h").read_text()
    return gen


@pytest.mark.parametrize("precision, tol", [("double", 1e-12), ("float", 1e-4)])
def test_c_equals_python(lean_generated, tmp_path_factory, precision, tol):
    t, U, Z, X = turn(K=600)
    Zn = Z + np.random.default_rng(3).normal(0, 0.01, Z.shape)
    Zn[300:320, :2] += 2.0  # a GNSS jump: the gate's decisions and counters to compare (tests/test_health.py)
    for model, (tt, UU, ZZ, x0) in ((SK, (t, U, Zn, X[0])),):
        py = SMO(model, gains={"La": 0.05}, options=LEAN)  # La too small in this turn: flags to compare
        cr = c.from_python(py, precision=precision, generated=lean_generated,
                           build_dir=tmp_path_factory.mktemp(f"lean_{precision}"))
        a, b = py.run(tt, UU, ZZ, x0=x0), cr.run(tt, UU, ZZ, x0=x0)
        np.testing.assert_allclose(b.x, a.x, rtol=0, atol=tol)
        assert py.violations["La"] > 0 and a.health["gated_steps"] > 0
        if precision == "double":
            np.testing.assert_array_equal(b.status, a.status)
            assert cr.violations == py.violations and b.health == a.health
        else:  # the float build's gate decisions on these clear-cut fixes are the double's
            assert b.health["gated_channels"] == a.health["gated_channels"] and b.health["steps"] == a.health["steps"]
    with pytest.raises(c.BindingError, match="profile"):  # the full profile's C refuses a lean runner
        c.from_python(SMO(SK, options=LEAN), precision=precision)
