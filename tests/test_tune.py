"""`slipest tune` and the offline smoothers, against the simulator (its truth known, never given to tune)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipest.models import simulator as sim
from slipest.models.simulator.sensors import gauss_markov


def test_gauss_markov_statistics():
    """The simulator's correlated GNSS error: stationary std and the autocorrelation exp(-lag / tau)."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 4000.0, 0.1)
    e = gauss_markov(rng, t, 0.03, 5.0, n_axes=2)
    assert np.std(e) == pytest.approx(0.03, rel=0.05)
    for lag in (1, 10, 50):
        rho = np.mean([np.corrcoef(e[lag:, j], e[:-lag, j])[0, 1] for j in range(2)])
        assert rho == pytest.approx(math.exp(-lag * 0.1 / 5.0), abs=0.03)


def test_gnss_markov_noise_model():
    """noise "gnss_markov" adds the correlated part to the antennas only; the white errors and every other
    sensor stay those of "gaussian" (their own random streams)."""
    a = sim.simulate("sim_turns", seed=4, duration=12.0, noise="gaussian")
    b = sim.simulate("sim_turns", seed=4, duration=12.0, noise="gnss_markov")
    ga, gb = a.streams["gnss"].columns, b.streams["gnss"].columns
    for col in ("vel_e", "vel_n", "fix_ms"):
        assert np.array_equal(ga[col], gb[col])
    assert np.array_equal(a.streams["gyro"].columns["gyro_z"], b.streams["gyro"].columns["gyro_z"])
    d = gb["ant1_e"] - ga["ant1_e"]
    assert 0 < np.std(d) < 3 * a.spec.sensors.gnss_markov_std
    assert np.corrcoef(d[1:], d[:-1])[0, 1] > 0.8          # 0.1 s apart, tau 5 s: exp(-0.02) = 0.98
    with pytest.raises(ValueError, match="not valid for sim_rig"):
        sim.simulate("sim_rig", duration=2.0, noise="gnss_markov")


# -- the likelihood and its gradient --------------------------------------------------------------------

from slipest.models import likelihood as lk                      # noqa: E402
from slipest.models.ekf import EKF                                # noqa: E402
from slipest.models.estimator import DEFAULT_TUNING, Tuning       # noqa: E402
from slipest.codegen.jit import compiled                          # noqa: E402

ANTENNA = (("antenna_std", 0.02),)
#: s per simulated log: short, for a fast test (the truth of the two runs is simulated once)
DURATION = 12.0


def _logs(noise, specs, duration):
    out = []
    for name, seed in specs:
        sc = sim.make_scenario(name, noise=noise, seed=seed, duration=duration)
        out.append(lk.LogData(f"{name}-{seed}", sc.t, sc.U, sc.Z, sc.mask))
    return sc, out


def _fit_spec(sc, logs, **kw):
    base = DEFAULT_TUNING["skid_steer_gyro_doppler"]
    tuning = Tuning(base.process_std, tuple(float(v) for v in sc.meas_std), base.init_std)
    present = np.any(np.vstack([lg.mask[1:] for lg in logs]) == 1, axis=0)
    params = lk.default_params(sc.model.spec, tuning, present, ANTENNA, **kw)
    return lk.FitSpec(sc.model.spec, "ekf", tuning, params, ANTENNA, gnss_markov=kw.get("gnss_markov", False),
                      jit=compiled)


@pytest.fixture(scope="module")
def white():
    return _logs("gaussian", [("sim_turns", 0), ("sim_spiral", 1)], DURATION)


@pytest.fixture(scope="module")
def white_fs(white):
    """One FitSpec for the white logs: its compiled chunk Functions are built (or loaded) once per module."""
    return _fit_spec(*white)


def _head(lg, n):
    """The first n samples of a log."""
    return lk.LogData(f"{lg.name}[:{n}]", lg.t[:n], lg.U[:n], lg.Z[:n], lg.mask[:n])


def test_fold_is_the_filter_and_its_gradient_exact(white, white_fs):
    """The compiled chunked fold and its adjoint against (a) the EKF runner's innovations, (b) the whole
    log as one CasADi expression differentiated by CasADi, (c) central finite differences. The log: 2.5
    chunks (two chunk boundaries and a padded last chunk), so CasADi's whole-log AD stays quick."""
    sc, logs = white
    fs = white_fs
    lg = _head(logs[0], 2 * lk.CHUNK + lk.CHUNK // 2 + 1)
    theta = lk.theta_of(fs) + np.random.default_rng(0).normal(0, 0.3, len(fs.params))
    tuning = lk.FitResult(fs, theta, theta, 0, 0, {}, [], 0, "", 0, 0).tuning()
    ref = EKF(sc.model, tuning).run(lg.t, lg.U, lg.Z, lg.mask)
    inn = lk.innovations(fs, lg, theta)
    assert np.max(np.abs(inn.y - ref.info["innovation"])) < 1e-9
    f, g = lk.log_value_and_gradient(fs, lg, theta)
    f_ref, g_ref = lk.value_function(fs, lg)(theta)
    assert f == pytest.approx(float(f_ref), rel=1e-12)
    assert np.allclose(g, np.asarray(g_ref).ravel(), rtol=1e-8, atol=1e-8)
    assert f == pytest.approx(float(inn.ll.sum()), rel=1e-12)
    h = 1e-5
    for i in (0, 3, len(theta) - 1):
        e = np.zeros_like(theta)
        e[i] = h
        fd = (lk.log_value_and_gradient(fs, lg, theta + e)[0] - lk.log_value_and_gradient(fs, lg, theta - e)[0]) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-4, abs=1e-4)


def test_fit_recovers_the_channel_noise(white, white_fs):
    """GNSS held at its physical value: the gyro's and the Doppler's stds come out near the simulator's."""
    sc, logs = white
    fs = white_fs
    res = lk.fit(fs, logs, lk.Executor("serial"), progress=None, max_iter=15)   # within 1 % of the truth at 15
    assert res.loglik > res.loglik0
    assert res.values["yaw_rate_std"] == pytest.approx(sc.meas_std[3], rel=0.1)
    assert res.values["velocity_std"] == pytest.approx(sc.meas_std[4], rel=0.15)
    check = lk.check_fit(res, logs)
    assert not check.degenerate, check.reasons     # the NIS band for the effective sample size: not flagged


def test_white_fit_on_correlated_gnss_is_caught():
    """The failure seen on real logs: a white-noise GNSS fit on errors correlated in time ends below the
    receiver's own white noise and puts the rest into the process noise; the check calls it degenerate.
    (40 iterations: at 15 the process noise has not yet grown.)"""
    sc, logs = _logs("gnss_markov", [("sim_turns", 0), ("sim_spiral", 1)], DURATION)
    fs = _fit_spec(sc, logs, fit_gnss=True)
    res = lk.fit(fs, logs, lk.Executor("serial"), progress=None, max_iter=40)
    check = lk.check_fit(res, logs)
    assert check.degenerate
    # caught on the GNSS: its std fitted below the receiver's, or a GNSS channel's NIS or autocorrelation
    assert any(r.startswith(("antenna_std fitted below", "X:", "Y:", "phi:")) for r in check.reasons), check.reasons
    assert res.values["process_std.phi"] > 5 * fs.tuning.process_std[2]


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as c:
        yield c


def test_dask_local_cluster_equals_serial(white, white_fs, client):
    """The per-log tasks on a 2-worker distributed.LocalCluster (separate processes) give the serial numbers."""
    sc, logs = white
    fs = white_fs
    theta = lk.theta_of(fs) + 0.1
    serial = lk.total(fs, logs, theta, lk.Executor("serial"))
    local = lk.total(fs, logs, theta, lk.Executor("local"))
    ex = lk.Executor(client)
    cluster = lk.total(fs, logs, theta, ex)
    again = lk.total(fs, logs, theta, ex)     # the logs scattered once, the tasks run again
    for got in (local, cluster, again):
        assert got[0] == serial[0]
        assert np.array_equal(got[1], serial[1])


def test_monte_carlo_seeds_on_the_cluster_equal_serial(client, tmp_path):
    """`slipest compare --seeds`: one task per seed; the cluster's entries are the serial ones, and the
    report's mean and spread are those of the seeds' values."""
    import io

    from slipest import montecarlo

    args = (["p001_gradual_cornering"], ["ekf", "smo"], "gaussian", [0, 1], 2.0)
    serial = montecarlo.run_seeds(*args, scheduler="serial", log=io.StringIO())
    log = io.StringIO()
    cluster = montecarlo.run_seeds(*args, scheduler=client, log=log)
    local = montecarlo.run_seeds(*args, scheduler="local", log=io.StringIO())
    assert cluster == serial == local
    assert log.getvalue().count("seed ") == 2
    sc, slip, e, v = montecarlo.summary(serial)[0]
    assert np.array_equal(v, [serial[s][0][3] for s in (0, 1)])
    text = montecarlo.report_text(["compare"], serial, "gaussian", 2.0)
    assert f"| {sc} | {slip} | {e} | 2 | {v.mean():.4f} | {v.std(ddof=1):.4f} |" in text
    assert montecarlo.parse_seeds("0:100") == list(range(100))
    with pytest.raises(ValueError, match="--seeds"):
        montecarlo.parse_seeds("5:2")


def test_tune_command(tmp_path):
    """`slipest tune` on simulated logs: report, figure and the tuned vehicle file (comments kept); the
    degenerate white GNSS fit writes no vehicle file unless --force."""
    from slipest import simulate, tune

    logs = []
    for seed in (0, 1):
        logs.append(simulate.simulate("sim_turns", tmp_path / f"s{seed}", seed=seed, duration=4.0))
    held = simulate.simulate("sim_turns", tmp_path / "v", seed=7, duration=4.0)
    veh = tmp_path / "s0" / "vehicle.toml"
    out = tune.tune(logs, veh, out=tmp_path / "tuned", validate=[held], max_iter=10, progress=None)
    files = sorted(p.name for p in (tmp_path / "tuned").iterdir())
    report = (tmp_path / "tuned" / "report.md").read_text()
    assert "## Held-out logs (--validate)" in report and "## Innovations per channel" in report
    if out["check"].degenerate:
        assert "vehicle.toml" not in files
    else:
        text = (tmp_path / "tuned" / "vehicle.toml").read_text()
        assert "# m per antenna and axis" in text          # the input's comments kept
        assert "process_std = [" in text
        from slipest.logs import load_vehicle
        v = load_vehicle(tmp_path / "tuned" / "vehicle.toml")
        assert v.tuning.meas_std[3] == pytest.approx(out["result"].values["yaw_rate_std"], rel=1e-5)
    with pytest.raises(tune.TuneError, match="--estimator"):
        tune.tune(logs, veh, estimator="mhe", out=tmp_path / "x", progress=None)
    with pytest.raises(tune.TuneError, match="--horizon"):
        tune.tune(logs, veh, horizon=1.0, out=tmp_path / "x", progress=None)


# -- the SMO: gains and cut-off by the H-ahead pose prediction error ---------------------------------------

from slipest.models import smo_tune                                # noqa: E402
from slipest.models.smo import DEFAULT_GAINS, SMO, SMOOptions     # noqa: E402


def _smo_logs(specs, duration):
    scs = [sim.make_scenario(n, seed=s, duration=duration) for n, s in specs]
    return scs, [smo_tune.LogData(f"{n}-{s}", sc.t, sc.U, sc.Z, sc.mask) for (n, s), sc in zip(specs, scs)]


def _slip_rmse(sc, X):
    truth = np.column_stack([sc.extras["slips"][s] for s in ("i_l", "i_r")])
    j = [sc.model.state_index(s) for s in ("i_l", "i_r")]
    ok = np.isfinite(truth)
    return float(np.sqrt(np.mean((X[:, j][ok] - truth[ok]) ** 2)))


def test_smo_criterion_runs_the_smo_and_ranks_true_slips_first():
    """The criterion's SMO estimates are the runner's (bit for bit); with the true slips held it is lower
    than with zero slips held over 1 s, and over one 20 ms step the two are within 1 % (why H is not a step)."""
    (sc,), (lg,) = _smo_logs([("sim_turns", 0)], 10.0)
    gains = {"Lv": 3.0, "La": 0.5, "Lw": 4.0, "L2": 0.7}
    crit = smo_tune.Criterion(sc.model, SMOOptions(), sc.meas_std, [lg], 1.0)
    X = crit.estimates(lg, gains, 0.3)
    ref = SMO(sc.model, gains=gains, cutoff_hz=0.3).run(sc.t, sc.U, sc.Z, sc.mask).x
    assert np.array_equal(X, ref)
    slip = sc.model.slip_index
    for h, separated in ((1.0, True), (0.02, False)):
        c = smo_tune.Criterion(sc.model, SMOOptions(), sc.meas_std, [lg], h)
        true_held, zero_held = X.copy(), X.copy()
        true_held[:, slip], zero_held[:, slip] = sc.x_true[:, slip], 0.0
        jt, jz = (float(np.sum(c.errors(0, Y)[1] ** 2)) for Y in (true_held, zero_held))
        assert (jt < 0.8 * jz) if separated else (abs(jt - jz) < 0.01 * jz), (h, jt, jz)


def test_smo_tune_improves_the_criterion_and_the_held_out_slips():
    """Tuned on one simulated log (truth unused), the gains and cut-off lower the criterion there and the
    truth's slip RMSE on a held-out log, against the defaults."""
    scs, logs = _smo_logs([("sim_start_stop", 1)], 12.0)
    (hsc,), held = _smo_logs([("sim_turns", 5)], 12.0)
    model = scs[0].model
    crit = smo_tune.Criterion(model, SMOOptions(), scs[0].meas_std, logs)
    g0 = DEFAULT_GAINS["skid_steer"]
    res = smo_tune.tune(crit, smo_tune.default_settings(model, g0, SMOOptions().cutoff_hz, logs), max_iter=25,
                        progress=None)
    assert res.criterion < 0.8 * res.criterion0
    assert crit(res.gains(), res.values["cutoff_hz"]) == pytest.approx(res.criterion, rel=1e-12)
    before = _slip_rmse(hsc, crit.estimates(held[0], g0, SMOOptions().cutoff_hz))
    after = _slip_rmse(hsc, crit.estimates(held[0], res.gains(), res.values["cutoff_hz"]))
    assert after < 0.8 * before, (before, after)


def test_tune_smo_command(tmp_path):
    """`slipest tune --estimator smo`: the [smo] section written (the file's comments kept, the tuned file
    loads), the report with the held-out logs, the horizon from the vehicle file."""
    from slipest import cli, simulate
    from slipest.logs import load_vehicle

    logs = [simulate.simulate("sim_turns", tmp_path / "s0", seed=0, duration=5.0)]
    held = simulate.simulate("sim_turns", tmp_path / "v", seed=7, duration=5.0)
    veh = tmp_path / "s0" / "vehicle.toml"
    veh.write_text(veh.read_text() + "\n[smo]\nLv = 2.0   # my start\ntune_horizon = 0.8\n")
    rc = cli.main(["tune", str(logs[0]), "--vehicle", str(veh), "--estimator", "smo", "--out", str(tmp_path / "t"),
                   "--validate", str(held), "--max-iter", "4"])
    assert rc == 0
    report = (tmp_path / "t" / "report.md").read_text()
    assert "## Held-out logs (--validate)" in report and "0.8 s ahead" in report
    assert (tmp_path / "t" / "prediction.png").stat().st_size > 0
    text = (tmp_path / "t" / "vehicle.toml").read_text()
    assert "# m per antenna and axis" in text and "tune_horizon = 0.8" in text
    v = load_vehicle(tmp_path / "t" / "vehicle.toml")
    assert set(v.smo) == {"Lv", "La", "Lw", "L2", "cutoff_hz", "tune_horizon"}
    assert cli.main(["tune", str(logs[0]), "--vehicle", str(veh), "--estimator", "smo", "--out", str(tmp_path / "x"),
                     "--horizon", "-1"]) == 2


def test_bounds_from_the_vehicle_file(tmp_path):
    """[tune.bounds] sets a fitted setting's bounds; a name not fitted, or bounds not around the start,
    is a one-line error at its line of the vehicle file; a malformed entry is refused on loading."""
    from slipest import simulate, tune
    from slipest.logs import LogError, load_vehicle

    log = simulate.simulate("sim_turns", tmp_path / "s", seed=0, duration=2.0)
    base = (tmp_path / "s" / "vehicle.toml").read_text()

    def spec(extra):
        veh = tmp_path / "vehicle.toml"
        veh.write_text(base + "\n[tune.bounds]\n" + extra)
        vehicle, model, logs = tune.load_logs([log], veh)
        return veh, tune.fit_spec(vehicle, model, logs)

    veh, fs = spec('"process_std.phi" = [1e-5, 0.5]\n')
    lines = veh.read_text().splitlines()
    at = next(i for i, ln in enumerate(lines, 1) if ln.startswith('"process_std.phi"'))
    (phi,) = [p for p in fs.params if p.name == "process_std.phi"]
    assert (phi.lower, phi.upper) == (1e-5, 0.5)
    others = [p for p in fs.params if p.name != "process_std.phi"]
    assert others and all((p.lower, p.upper) == pytest.approx((p.start / lk.BOUND_FACTOR, p.start * lk.BOUND_FACTOR))
                          for p in others)  # the default bounds
    with pytest.raises(tune.TuneError, match=rf"vehicle.toml:{at - 1}: \[tune.bounds\]: bounds given for "
                                              r"antenna_std, which are not fitted"):
        spec('antenna_std = [0.001, 0.1]\n')
    with pytest.raises(tune.TuneError, match=r"\[tune.bounds\]: process_std.phi: start .* not within its bounds"):
        spec('"process_std.phi" = [1.0, 2.0]\n')
    # the SMO's tuning takes them too: its gains' and cut-off's names
    veh.write_text(base + "\n[tune.bounds]\ncutoff_hz = [0.001, 2.0]\nLv = [0.1, 50.0]\n")
    vehicle, model, logs = tune.load_logs([log], veh)
    from slipest.models import smo_tune

    opts, gains, _ = tune.smo_setup(vehicle, None)
    got = {st.name: (st.lower, st.upper) for st in
           smo_tune.default_settings(model, gains, opts.cutoff_hz, logs, vehicle.tune_bounds)}
    assert got["cutoff_hz"] == (0.001, 2.0) and got["Lv"] == (0.1, 50.0)
    veh.write_text(base + "\n[tune.bounds]\nyaw_rate_std = [0.001, 0.1]\n")
    with pytest.raises(tune.TuneError, match=r"\[tune.bounds\]: bounds given for yaw_rate_std, which are not tuned"):
        tune.tune([log], veh, estimator="smo", out=tmp_path / "x", progress=None)
    veh.write_text(base + '\n[tune.bounds]\n"process_std.phi" = [0.5, 1e-5]\n')
    with pytest.raises(LogError, match=rf"vehicle.toml:{at}: \[tune.bounds\] process_std.phi: expected 0 < lower < upper"):
        load_vehicle(veh)


# -- smoothers ---------------------------------------------------------------------------------------

import dataclasses  # noqa: E402
import types  # noqa: E402

import casadi as ca  # noqa: E402

from slipest.models.model import Model, ModelSpec  # noqa: E402
from slipest.models import smoother  # noqa: E402


@dataclasses.dataclass(frozen=True)
class _ConstantVelocity(ModelSpec):
    """A linear model (position, velocity, a constant drift): RK4 is a linear map, so the extended and the
    unscented RTS smoothers are both the linear RTS smoother."""

    name = "cv_test"
    states = ("X", "v", "c")
    inputs = ("a",)
    measurements = ("X",)
    slip_states = ()

    def dynamics(self, x, u):
        return ca.vertcat(x[1], u[0] + x[2], 0)

    def measurement(self, x, u):
        return x[:1]


@pytest.mark.parametrize("kind", ["ekf", "ukf"])
def test_rts_equals_the_linear_rts_smoother(kind):
    """On a linear model both smoothers reproduce FilterPy's rts_smoother fed with the same filter."""
    from filterpy.kalman import KalmanFilter
    from slipest.models import estimators
    from slipest.models.ukf import ut_weights

    model = Model(_ConstantVelocity())
    tuning = Tuning((0.01, 0.3, 0.05), (0.2,), (0.5, 0.5, 0.5))
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.05, 0.15, 80))
    U = np.zeros((80, 1))       # FilterPy's smoother predicts with F x (no input)
    Z = np.cumsum(rng.normal(0, 0.3, (80, 1)), axis=0)
    mask = (rng.uniform(size=(80, 1)) > 0.2).astype(float)
    mask[0] = 1
    est = estimators.make(kind, model, tuning)
    est.reset(z0=Z[0])
    xs, Ps = [est.state_estimate()], [est.P.copy()]
    for k in range(1, 80):
        est.step(U[k], Z[k], t[k] - t[k - 1], mask[k])
        xs.append(est.state_estimate())
        Ps.append(est.P.copy())
    xs, Ps = np.array(xs), np.array(Ps)
    sp = ut_weights(3, est.alpha, est.beta, est.kappa) if kind == "ukf" else None
    x_s, P_s = smoother.rts(model, xs, Ps, t, U, tuning.q, sigma_points=sp)
    Fs = [np.eye(3)] + [np.asarray(model.F(xs[k - 1], U[k], t[k] - t[k - 1], model.p)) for k in range(1, 80)]
    Qs = [np.zeros((3, 3))] + [np.diag(tuning.q * (t[k] - t[k - 1])) for k in range(1, 80)]
    ref_x, ref_P, _, _ = KalmanFilter(dim_x=3, dim_z=1).rts_smoother(xs[:, :, None], Ps, Fs, Qs)
    assert np.allclose(x_s, ref_x[:, :, 0], atol=1e-9)
    assert np.allclose(P_s, ref_P, atol=1e-9)
    assert np.max(np.abs(x_s - xs)) > 1e-3       # it did smooth


def test_smoothed_slips_beat_causal_on_the_simulator():
    """Offline estimates (RTS for the EKF and UKF, fixed lag for the MHE) against the simulator's true slips
    (a 4 s log, 200 MHE windows: smoothed/causal RMSE on 4 and 6 s logs: MHE 0.78, 0.76; EKF, UKF 0.65)."""
    from slipest import estimate
    from slipest.models import estimators

    sc = sim.make_scenario("sim_turns", seed=3, duration=4.0)
    stream = types.SimpleNamespace(t=sc.t, U=sc.U, Z=sc.Z, mask=sc.mask, locs=None)
    tuning = Tuning(DEFAULT_TUNING["skid_steer_gyro_doppler"].process_std, tuple(sc.meas_std),
                    DEFAULT_TUNING["skid_steer_gyro_doppler"].init_std)
    truth = np.column_stack([sc.extras["slips"][s] for s in ("i_l", "i_r")])
    j = [sc.model.state_index(s) for s in ("i_l", "i_r")]
    ok = np.all(np.isfinite(truth), axis=1)
    for name in ("ekf", "ukf", "mhe"):
        est = estimators.make(name, sc.model, tuning)
        kept = {}
        causal = estimate.run_estimator(est, stream, record=estimate._recorder(kept))
        sm = estimate.smoothed_run(est, stream, causal, kept, None)
        rmse = [math.sqrt(np.mean((r.x[ok][:, j] - truth[ok]) ** 2)) for r in (causal, sm)]
        assert rmse[1] < (0.9 if name == "mhe" else 0.8) * rmse[0], (name, rmse)   # the MHE's lag: 0.2 s
        if name != "mhe":
            assert np.all(sm.std[1:, j] < np.sqrt(np.array(kept["P"])[1:, j, j]) + 1e-12)   # smoothing never adds variance


def test_estimate_smooth_command(tmp_path):
    """`slipest estimate --smooth`: causal and smoothed side by side in the report, the CSV and the figure."""
    from pathlib import Path

    from slipest import estimate

    ex = Path(__file__).resolve().parents[1] / "examples" / "logs" / "start_stop_csv"
    out = estimate.estimate(ex / "run.csv", ex / "vehicle.toml", estimators="ekf,smo,mhe", out=tmp_path / "e",
                            smooth=True, stream_out=None)
    assert set(out["runs"]) == {"ekf", "ekf_smoothed", "smo", "mhe", "mhe_smoothed"}
    report = (tmp_path / "e" / "report.md").read_text()
    assert "## Causal and smoothed estimates" in report and "| ekf_smoothed |" in report
    head = (tmp_path / "e" / "estimates.csv").read_text().splitlines()[0].split(",")
    assert "ekf_smoothed_i_l" in head and "ekf_smoothed_std_i_l" in head and "mhe_smoothed_i_l" in head
    with pytest.raises(estimate.EstimateError, match="--smooth"):
        estimate.estimate(ex / "run.csv", ex / "vehicle.toml", backend="c", out=tmp_path / "c", smooth=True)

