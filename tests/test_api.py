"""The runner API as docs/python-api.md and the README say it works.

- the README's snippet and docs/python-api.md run as doctests;
- predict + update is step, bit for bit, for every estimator; update without predict, and rejected
  input in either, raise and keep the state;
- construction with x0 / z0 / P0 is reset with them; run() starts from the initial state every
  time, ``continue_=True`` goes on (a recording cut in two is the whole recording);
- a per-call R is the tuning's R of an independently built runner (EKF, UKF, MHE), checked alike for
  the SMO (its gate's R: tests/test_health.py).
"""

from __future__ import annotations

import dataclasses
import doctest
from pathlib import Path

import numpy as np
import pytest

from slipest.models import estimators, get_model
from slipest.models.ekf import EKF
from slipest.models.estimator import InputError, default_tuning
from slipest.models.scenarios import make_scenario

ROOT = Path(__file__).resolve().parents[1]
OPTIONS = {"mhe": {"N": 5}}  # a short window: the tests are about the API, not the MHE


@pytest.fixture(scope="module")
def sc():
    return make_scenario("p001_gradual_cornering", noise="gnss", seed=1, duration=2.0)


@pytest.fixture(scope="module")
def model():
    return get_model("skid_steer")


def make(name, model, **kw):
    return estimators.make(name, model, **OPTIONS.get(name, {}), **kw)


@pytest.mark.parametrize("page", ["README.md", "docs/python-api.md"])
def test_documented_examples_run(page):
    result = doctest.testfile(str(ROOT / page), module_relative=False,
                              optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{page}: no examples found"
    assert result.failed == 0, f"{page}: {result.failed} of {result.attempted} examples failed (output above)"


@pytest.mark.parametrize("name", estimators.NAMES)
def test_predict_then_update_is_step(name, model, sc):
    a, b = make(name, model, z0=sc.Z[0]), make(name, model, z0=sc.Z[0])
    for k in range(1, 40):
        dt = sc.t[k] - sc.t[k - 1]
        mask = sc.mask[k].copy()
        if k % 7 == 0:
            mask[1] = 0  # a channel missing now and then
        want = a.step(sc.U[k], sc.Z[k], dt, mask)
        prior = b.predict(sc.U[k], dt)
        assert prior.status & prior.status.NO_MEASUREMENT and not prior.status & prior.status.SLIP_UNOBSERVED
        np.testing.assert_array_equal(b.state_estimate(), prior.x)
        got = b.update(sc.Z[k], mask)
        np.testing.assert_array_equal(got.x, want.x)
        assert got.status == want.status
    np.testing.assert_array_equal(a.state_estimate(), b.state_estimate())


def test_predict_is_the_prediction(model, sc):
    """EKF predict: x_p = f_disc(x, u, dt) and P_p = F P F^T + Q dt, against the model's own f and F."""
    ekf = EKF(model, z0=sc.Z[0])
    x, P = ekf.x.copy(), ekf.P.copy()
    u, dt = sc.U[1], sc.t[1] - sc.t[0]
    ekf.predict(u, dt)
    F = np.array(model.F(x, u, dt, model.p).full())
    np.testing.assert_allclose(ekf.x, np.array(model.f_disc(x, u, dt, model.p).full()).ravel(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ekf.P, F @ P @ F.T + np.diag(ekf.tuning.q) * dt, rtol=1e-10, atol=1e-15)


def test_two_predicts_then_update(model, sc):
    a, b = EKF(model, z0=sc.Z[0]), EKF(model, z0=sc.Z[0])
    dt1, dt2 = sc.t[1] - sc.t[0], sc.t[2] - sc.t[1]
    a.step(sc.U[1], sc.Z[1], dt1, np.zeros(3))
    want = a.step(sc.U[2], sc.Z[2], dt2)
    b.predict(sc.U[1], dt1)
    b.predict(sc.U[2], dt2)
    np.testing.assert_array_equal(b.update(sc.Z[2]).x, want.x)


def test_update_needs_a_prediction_and_bad_input_keeps_the_state(model, sc):
    ekf = EKF(model, z0=sc.Z[0])
    with pytest.raises(InputError, match="predict"):
        ekf.update(sc.Z[1])
    x0 = ekf.state_estimate()
    with pytest.raises(InputError, match="dt"):
        ekf.predict(sc.U[1], -1.0)
    with pytest.raises(InputError, match="u: non-finite"):
        ekf.predict([np.nan, 1.0], 0.02)
    np.testing.assert_array_equal(ekf.state_estimate(), x0)
    prior = ekf.predict(sc.U[1], 0.02)
    with pytest.raises(InputError, match="z: non-finite"):
        ekf.update([np.inf, 0.0, 0.0])
    with pytest.raises(InputError, match="R"):
        ekf.update(sc.Z[1], R=[0.0, 1.0, 1.0])
    np.testing.assert_array_equal(ekf.state_estimate(), prior.x)  # the prior kept, still pending
    ref = EKF(model, z0=sc.Z[0])
    np.testing.assert_array_equal(ekf.update(sc.Z[1]).x, ref.step(sc.U[1], sc.Z[1], 0.02).x)


def test_no_state_names_reset(model, sc):
    for call in (lambda e: e.step(sc.U[1], sc.Z[1], 0.02), lambda e: e.predict(sc.U[1], 0.02),
                 lambda e: e.update(sc.Z[1])):
        with pytest.raises(InputError, match=r"x0=.*reset\(x0\)"):
            call(EKF(model))
    with pytest.raises(InputError, match="P0 given without x0 or z0"):
        EKF(model, P0=np.eye(6))


@pytest.mark.parametrize("name", estimators.NAMES)
def test_construction_sets_the_initial_state(name, model, sc):
    x0 = sc.x_true[0] + 0.01
    kw = {} if name == "smo" else {"P0": np.diag(np.full(6, 0.04))}
    a = make(name, model, x0=x0, **kw)
    b = make(name, model)
    b.reset(x0=x0, **kw)
    np.testing.assert_array_equal(a.state_estimate(), x0)
    for k in (1, 2, 3):
        dt = sc.t[k] - sc.t[k - 1]
        np.testing.assert_array_equal(a.step(sc.U[k], sc.Z[k], dt).x, b.step(sc.U[k], sc.Z[k], dt).x)
    # run() starts from the constructor's state (with its P0), not from Z[0] nor from the last state
    ra = a.run(sc.t, sc.U, sc.Z, sc.mask)
    b.reset(x0=x0, **kw)
    np.testing.assert_array_equal(ra.x[0], x0)
    for k in range(1, 20):
        np.testing.assert_array_equal(ra.x[k], b.step(sc.U[k], sc.Z[k], sc.t[k] - sc.t[k - 1], sc.mask[k]).x)


@pytest.mark.parametrize("name", estimators.NAMES)
def test_run_starts_afresh_or_continues(name, model, sc):
    est = make(name, model)
    whole = est.run(sc.t, sc.U, sc.Z, sc.mask)
    est.step(sc.U[5], sc.Z[5], 0.02)  # stepping after a run goes on from its last state ...
    again = est.run(sc.t, sc.U, sc.Z, sc.mask)  # ... and the next run starts afresh all the same
    np.testing.assert_array_equal(again.x, whole.x)
    np.testing.assert_array_equal(again.status, whole.status)
    cut = 37
    est.run(sc.t[:cut], sc.U[:cut], sc.Z[:cut], sc.mask[:cut])
    rest = est.run(sc.t[cut:], sc.U[cut:], sc.Z[cut:], sc.mask[cut:], continue_=True)
    np.testing.assert_array_equal(rest.x, whole.x[cut:])
    np.testing.assert_array_equal(rest.status, whole.status[cut:])
    assert est.t_last == sc.t[-1]
    with pytest.raises(InputError, match="after the state's time"):
        est.run(sc.t, sc.U, sc.Z, sc.mask, continue_=True)
    est.reset(z0=sc.Z[0])
    with pytest.raises(InputError, match="time of the current state"):
        est.run(sc.t[cut:], sc.U[cut:], sc.Z[cut:], sc.mask[cut:], continue_=True)


@pytest.mark.parametrize("name", ["ekf", "ukf", "mhe"])
def test_per_call_R_is_the_tuning_R(name, model, sc):
    """R given to every step = a runner built with that R in its tuning (another path to the same maths)."""
    R = np.array([0.05, 0.03, 0.02]) ** 2
    tuned = dataclasses.replace(default_tuning(model), meas_std=tuple(np.sqrt(R)))
    a = make(name, model, tuning=tuned, z0=sc.Z[0])
    b = make(name, model, z0=sc.Z[0])
    c = make(name, model, z0=sc.Z[0])
    for k in range(1, 30):
        dt = sc.t[k] - sc.t[k - 1]
        xa = a.step(sc.U[k], sc.Z[k], dt).x
        xb = b.step(sc.U[k], sc.Z[k], dt, R=np.diag(R)).x
        c.predict(sc.U[k], dt)
        xc = c.update(sc.Z[k], R=R).x
        xd = c.state_estimate()
        np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-10)
        np.testing.assert_array_equal(xc, xb)
        np.testing.assert_array_equal(xd, xb)
    default = make(name, model, z0=sc.Z[0]).run(sc.t[:30], sc.U[:30], sc.Z[:30]).x[-1]
    assert np.abs(default - xa).max() > 1e-4  # the R made a difference


def test_R_checks(model, sc):
    ekf = EKF(model, z0=sc.Z[0])
    for R, words in (([1.0, 1.0], "R"), (np.ones((3, 3)), "diagonal"), ([1.0, np.nan, 1.0], "R: Y"),
                     ([1.0, -1.0, 1.0], "R: Y")):
        with pytest.raises(InputError, match=words):
            ekf.step(sc.U[1], sc.Z[1], 0.02, R=R)
    smo = estimators.make("smo", model, z0=sc.Z[0])  # its gate's R (tests/test_health.py): checked alike
    for R, words in (([1.0, 1.0], "R"), (np.ones((3, 3)), "diagonal"), ([1.0, np.nan, 1.0], "R: Y")):
        with pytest.raises(InputError, match=words):
            smo.step(sc.U[1], sc.Z[1], 0.02, R=R)


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_per_call_R_in_C_is_the_python_runners(name, model, sc):
    """The C runners take a per-call R (slip_*_set_noise for that step, then the configured R again):
    the Python runner with the same R (1e-9, double), and the step after it as an untouched runner's."""
    from slipest import c

    R = np.array([0.05, 0.03, 0.02]) ** 2
    py = make(name, model, z0=sc.Z[0])
    cr, plain = c.from_python(make(name, model)), c.from_python(make(name, model))
    cr.reset(z0=sc.Z[0])
    for k in range(1, 30):
        dt = sc.t[k] - sc.t[k - 1]
        r = R if k % 2 else None  # every other step its own R
        want = py.step(sc.U[k], sc.Z[k], dt, R=r).x
        if k % 3:
            got = cr.step(sc.U[k], sc.Z[k], dt, R=r).x
        else:
            cr.predict(sc.U[k], dt)
            got = cr.update(sc.Z[k], R=r).x
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    # the configured R is back: from the same state, the next step is the one of a runner never given an R
    plain.reset(x0=cr.state_estimate(), P0=cr.covariance())
    dt = sc.t[30] - sc.t[29]
    np.testing.assert_array_equal(cr.step(sc.U[30], sc.Z[30], dt).x, plain.step(sc.U[30], sc.Z[30], dt).x)
    x = cr.state_estimate()
    with pytest.raises(InputError, match="R: Y"):
        cr.step(sc.U[31], sc.Z[31], dt, R=[1.0, -1.0, 1.0])
    np.testing.assert_array_equal(cr.state_estimate(), x)
    mhe = c.from_python(make("mhe", model))
    mhe.reset(z0=sc.Z[0])
    with pytest.raises(InputError, match="mhe: a per-call R is not used"):
        mhe.step(sc.U[1], sc.Z[1], 0.02, R=R)
