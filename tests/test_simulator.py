"""The vehicle simulator (slipest.models.simulator), `slipest simulate` and the example logs.

Physics against independent references: the published traction curves typed in here (Burckhardt's
coefficients; the Janosi-Hanamoto shear curve integrated by quadrature), Newton's law by finite
differences of the truth, the truth's kinematics integrated, the estimators' own kinematic model
evaluated on the truth; sensors against the truth they sample; the logs read back by
`slipest estimate`'s readers against the scenario `slipest compare` runs.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from slipest import cli, compare, estimate, logs, simulate
from slipest.models import simulator as sim
from slipest.models.simulator.traction import TerrainPlan, mu_sx, terrain_at_sx
from slipest.models.simulator.vehicles import SingleWheelRig, SkidSteerVehicle, integrate

ROOT = Path(__file__).resolve().parents[1]
G = 9.81
#: Burckhardt's coefficients (c1, c2, c3) as published, typed here independently of the simulator.
BURCKHARDT = {"asphalt": (1.2801, 23.99, 0.52), "snow": (0.1946, 94.129, 0.0646)}


def burckhardt(s, c):
    c1, c2, c3 = c
    return c1 * (1 - np.exp(-c2 * s)) - c3 * s


def bisect(f, lo, hi, n=200):
    for _ in range(n):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return (lo + hi) / 2


def wheel_loads(v: SkidSteerVehicle):
    """Front and rear wheel normal loads from the centre of mass position (moment balance about each axle)."""
    front = v.mass * G * (v.wheelbase / 2 + v.x_cg) / v.wheelbase / 2
    return front, v.mass * G / 2 - front


def straight(veh, terrain, w_cmd, seconds):
    K = int(seconds * 1000) + 1
    cmd = np.full((K - 1, 2), float(w_cmd))
    return integrate(veh, np.zeros(15), cmd, TerrainPlan(((0.0, terrain),))), cmd


# -- traction curves ------------------------------------------------------------------------------

def test_traction_curves_are_the_published_ones():
    s = np.linspace(0.0, 1.0, 101)
    for name, c in BURCKHARDT.items():
        t = sim.terrain(name)
        assert np.allclose(t.mu(s), burckhardt(s, c), atol=1e-14)
    # Janosi-Hanamoto: the shear curve 1 - exp(-j / K), j = s x along a patch of length l, averaged over it
    sand = sim.terrain("sand")
    tan_phi, k = sand.c[0], sand.c[1]
    u = np.linspace(0.0, 1.0, 20001)
    for si in (0.01, 0.1, 0.3, 0.7, 1.0):
        ref = tan_phi * np.trapezoid(1 - np.exp(-si * u / k), u)
        assert sand.mu(si) == pytest.approx(ref, rel=1e-7)
    # the CasADi form the simulator integrates is the same curve, and the plan picks the segment by distance
    import casadi as ca
    sx, d = ca.SX.sym("s"), ca.SX.sym("d")
    plan = TerrainPlan(((0.0, "asphalt"), (5.0, "sand")))
    f = ca.Function("f", [sx, d], [mu_sx(sx, terrain_at_sx(d, plan.vector))])
    for dist, t in ((0.0, sim.terrain("asphalt")), (4.99, sim.terrain("asphalt")), (5.0, sand), (50.0, sand)):
        for si in (0.0, 0.02, 0.5, 1.0, 1.5):
            assert float(f(si, dist)) == pytest.approx(float(t.mu(si)), abs=1e-12)


# -- physics --------------------------------------------------------------------------------------

def test_straight_run_on_asphalt_has_the_slip_that_balances_the_resistance():
    veh = SkidSteerVehicle()
    w_cmd = 1.0 / veh.radius
    X, _ = straight(veh, "asphalt", w_cmd, 8.0)
    x = X[-1]
    # thrust N mu(s) = rolling N on every wheel: mu(s) = rolling
    s_ref = bisect(lambda s: burckhardt(s, BURCKHARDT["asphalt"]) - sim.terrain("asphalt").rolling, 0.0, 0.05)
    assert s_ref < 1e-3                                     # near zero on asphalt
    for side in (6, 7):
        i = 1 - x[3] / (veh.radius * x[side])
        assert i == pytest.approx(s_ref, rel=1e-4)
        assert x[side] == pytest.approx(w_cmd, rel=1e-9)   # the speed loop holds the command
    assert abs(x[4]) < 1e-12 and abs(x[5]) < 1e-12 and abs(x[2]) < 1e-12   # straight


def test_step_on_snow_slip_rises_and_the_forces_are_the_curve_and_newton():
    veh = SkidSteerVehicle()
    X, cmd = straight(veh, "snow", 1.5 / veh.radius, 4.0)
    vx, w = X[:, 3], X[:, 6]
    slip = 1 - vx / (veh.radius * np.where(w > 0, w, np.inf))
    assert slip.max() > 0.5                                  # the wheels spin up faster than the vehicle
    assert abs(slip[-1]) < 0.01                              # and the slip falls back once it follows
    diag = veh.diagnostics
    front, rear = wheel_loads(veh)
    loads = np.array([front, rear, front, rear])
    c = BURCKHARDT["snow"]
    rolling = sim.terrain("snow").rolling
    plan = TerrainPlan(((0.0, "snow"),)).vector
    # from 50 ms on: in the first tens of ms (wheel and vehicle both below v_eps) the forces change within a ms
    for k in range(50, X.shape[0] - 5, 37):
        Fx, Fy, R, tau, _ = (np.asarray(a).ravel() for a in diag(X[k], cmd[k], plan))
        rw = veh.radius * X[k, 6]
        s = (rw - vx[k]) / max(abs(rw), abs(vx[k]), veh.v_eps)
        assert np.allclose(Fx, loads * burckhardt(min(abs(s), 1.0), c) * np.sign(s), rtol=1e-9, atol=1e-9)
        assert np.allclose(Fy, 0, atol=1e-12)
        assert np.allclose(R, rolling * loads * np.tanh(vx[k] / veh.v_roll), rtol=1e-12)
        # Newton, by central differences of the truth (1 ms): m v_x' = sum(F_x - R); J w' = tau - r (F_front + F_rear)
        a = (vx[k + 1] - vx[k - 1]) / 2e-3
        assert veh.mass * a == pytest.approx(np.sum(Fx - R), abs=1e-3 * max(1.0, abs(np.sum(Fx - R))))
        wd = (X[k + 1, 6] - X[k - 1, 6]) / 2e-3
        torque = tau[0] - veh.radius * (Fx[0] + Fx[1])
        assert veh.wheel_inertia * wd == pytest.approx(torque, abs=1e-3 * max(1.0, abs(tau[0])))


def test_wheel_speed_follows_its_command_as_a_first_order_lag():
    veh = SkidSteerVehicle()
    step = 0.3 / veh.radius                 # small: within the torque limit on asphalt
    X, _ = straight(veh, "asphalt", step, 1.5)
    t = np.arange(X.shape[0]) * 1e-3
    expected = step * (1 - np.exp(-t / veh.motor_lag))
    assert np.max(np.abs(X[:, 6] - expected)) < 0.01 * step


def test_truth_kinematics_integrate_to_the_position_and_match_the_estimators_model():
    run = sim.simulate("sim_spiral", duration=20.0, noise="none")
    S = run.states
    dt = 1e-3
    ix = {n: j for j, n in enumerate(run.state_names)}
    phi, vx, vy, yaw = S[:, ix["phi"]], S[:, ix["v_x"]], S[:, ix["v_y"]], S[:, ix["yaw_rate"]]

    def integral(rate):
        return np.concatenate([[0.0], np.cumsum((rate[1:] + rate[:-1]) / 2 * dt)])

    X = integral(vx * np.cos(phi) - vy * np.sin(phi)) + S[0, ix["X"]]
    Y = integral(vx * np.sin(phi) + vy * np.cos(phi)) + S[0, ix["Y"]]
    assert np.max(np.abs(X - S[:, ix["X"]])) < 1e-4 and np.max(np.abs(Y - S[:, ix["Y"]])) < 1e-4
    assert np.max(np.abs(integral(yaw) + S[0, ix["phi"]] - phi)) < 1e-5
    assert np.max(np.abs(integral(S[:, ix["w_l"]]) - S[:, ix["theta_l"]])) < 1e-4
    assert np.max(np.abs(integral(np.hypot(vx, vy)) - S[:, ix["distance"]])) < 1e-4
    # the estimators' kinematic model with the true slips (as defined) and the true wheel speeds gives the
    # simulator's velocity and yaw rate
    model = run.model()
    idx = np.arange(1500, run.K, 250)        # moving (the start is at 1 s)
    tr = run.truth(idx)
    x = np.column_stack([tr["X"], tr["Y"], tr["phi"], tr["i_l"], tr["i_r"], tr["alpha"], tr["gyro_bias"]])
    u = np.column_stack([tr["w_l"], tr["w_r"]])
    assert np.all(np.isfinite(x))
    xdot = model.f_cont.map(idx.size)(x.T, u.T, model.p).full().T
    assert np.allclose(xdot[:, 0], vx[idx] * np.cos(phi[idx]) - vy[idx] * np.sin(phi[idx]), atol=1e-9)
    assert np.allclose(xdot[:, 1], vx[idx] * np.sin(phi[idx]) + vy[idx] * np.cos(phi[idx]), atol=1e-9)
    assert np.allclose(xdot[:, 2], yaw[idx], atol=1e-9)


@pytest.mark.parametrize("kind", ["skid_steer", "single_wheel"])
def test_integration_has_converged(kind):
    """Twice the RK4 substeps change the truth by under 1e-4 (m, rad, m/s, rad/s; a turning start at the
    torque limit over three terrains): a thousandth of the encoders' speed resolution (0.15 rad/s). The
    torque limit's and the slip denominator's kinks make RK4 first order at the steps where they switch."""
    if kind == "skid_steer":
        base = SkidSteerVehicle()
        K = 6001
        cmd = np.zeros((K - 1, 2))
        cmd[100:] = [3.0, 9.0]
        cmd[4000:] = 0.0
        plan = TerrainPlan(((0.0, "asphalt"), (1.5, "snow"), (3.0, "sand")))
        nx = 15
    else:
        base = SingleWheelRig()
        K = 8001
        cmd = np.zeros((K - 1, 2))
        cmd[100:] = [1.2, 15.0]
        cmd[6000:] = 0.0
        plan = TerrainPlan(((0.0, "soil"), (0.3, "sand")))
        nx = 6
    a = integrate(base, np.zeros(nx), cmd, plan)
    b = integrate(dataclasses.replace(base, substeps=2 * base.substeps), np.zeros(nx), cmd, plan)
    assert np.max(np.abs(a - b)) < 1e-4


def test_rig_slip_follows_the_drawbar_load():
    """Steady state on sand: the thrust load mu(s) balances the drawbar and the motion resistance."""
    rig = SingleWheelRig()
    K = 12001
    drawbar = 17.0
    cmd = np.column_stack([np.full(K - 1, 1.2), np.full(K - 1, drawbar)])
    X = integrate(rig, np.zeros(6), cmd, TerrainPlan(((0.0, "sand"),)))
    v, w = X[-1, 1], X[-1, 2]
    i = 1 - v / (rig.radius * w)
    sand = sim.terrain("sand")
    need = (drawbar * math.tanh(v / rig.v_roll) + sand.rolling * rig.load * math.tanh(v / rig.v_roll)) / rig.load
    tan_phi, k = sand.c[0], sand.c[1]
    u = np.linspace(0.0, 1.0, 20001)
    s_ref = bisect(lambda s: tan_phi * np.trapezoid(1 - np.exp(-s * u / k), u) - need, 1e-6, 1.0)
    assert 0.2 < i < 0.6 and i == pytest.approx(s_ref, rel=1e-4)


# -- sensors --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def quiet():
    return sim.simulate("sim_turns", duration=10.0, noise="none")


@pytest.fixture(scope="module")
def noisy():
    return sim.simulate("sim_turns", duration=10.0, seed=3)


def test_sensor_rates_latency_and_quantisation(quiet, noisy):
    s = quiet.spec.sensors
    st = quiet.streams
    assert np.all(np.diff(st["wheels"].stamps) == 1000 / s.encoder_rate)
    assert np.all(np.diff(st["gyro"].stamps) == 1000 / s.gyro_rate)
    assert np.all(np.diff(st["commands"].stamps) == 1000 / s.command_rate)
    g = st["gnss"]
    assert np.all(np.diff(g.columns["fix_ms"]) == 1000 / s.gnss_rate)
    assert np.all(g.stamps - g.columns["fix_ms"] == round(s.gnss_latency * 1000))
    lag = noisy.streams["gnss"].stamps - noisy.streams["gnss"].columns["fix_ms"]
    jit = round(s.gnss_jitter * 1000)
    assert lag.min() >= 60 - jit and lag.max() <= 60 + jit and np.unique(lag).size > 3
    # encoders: counts of the true wheel angle, speeds their differences
    w = st["wheels"]
    theta = quiet.states[w.stamps][:, [quiet.state_names.index("theta_l"), quiet.state_names.index("theta_r")]]
    assert np.array_equal(w.columns["count_l"], np.floor(theta[:, 0] * s.encoder_cpr / (2 * math.pi)).astype(int))
    q = 2 * math.pi / s.encoder_cpr * s.encoder_rate
    counts = w.columns["w_l"] / q
    assert np.allclose(counts, np.round(counts), atol=1e-9) and np.unique(np.round(counts)).size > 5
    assert np.allclose(w.columns["w_l"][1:], np.diff(w.columns["count_l"]) * q, atol=1e-12)


def antenna_truth(run, body, ms):
    ix = run.state_names.index
    X, Y, phi = run.states[ms, ix("X")], run.states[ms, ix("Y")], run.states[ms, ix("phi")]
    return np.column_stack([X + np.cos(phi) * body[0] - np.sin(phi) * body[1],
                            Y + np.sin(phi) * body[0] + np.cos(phi) * body[1]])


def test_gnss_antennas_held_second_antenna_and_doppler(quiet, noisy):
    s = quiet.spec.sensors
    g = quiet.streams["gnss"].columns
    fix = g["fix_ms"]
    a1 = np.column_stack([g["ant1_e"], g["ant1_n"]])
    assert np.allclose(a1, antenna_truth(quiet, s.antenna_1, fix), atol=1e-12)
    # the second antenna: its own fix at every 1 / antenna_2_rate, repeated until the next one
    p2 = round(1000 / s.antenna_2_rate)
    held_at = (fix // p2) * p2
    a2 = np.column_stack([g["ant2_e"], g["ant2_n"]])
    assert np.allclose(a2, antenna_truth(quiet, s.antenna_2, held_at), atol=1e-12)
    repeated = np.all(np.diff(a2, axis=0) == 0, axis=1)
    assert not np.any(~repeated & (np.diff(held_at) == 0))     # a value changes only with a new fix of its own
    assert np.count_nonzero(repeated) > 0.5 * repeated.size
    # Doppler: the first antenna's velocity (4th-order central difference of its true position at 1 ms; at
    # the kinks of a start at the torque limit it is good to 1e-4 m/s, 1/300 of the Doppler noise)
    pos = lambda d: antenna_truth(quiet, s.antenna_1, fix[1:] + d)  # noqa: E731
    v_ref = (-pos(2) + 8 * pos(1) - 8 * pos(-1) + pos(-2)) / 12e-3
    assert np.allclose(np.column_stack([g["vel_e"], g["vel_n"]])[1:], v_ref, atol=2e-4)
    # with noise: the errors have the configured spread
    gn = noisy.streams["gnss"].columns
    err = np.column_stack([gn["ant1_e"], gn["ant1_n"]]) - antenna_truth(noisy, s.antenna_1, gn["fix_ms"])
    assert np.std(err) == pytest.approx(s.antenna_std, rel=0.15)


def test_gyro_bias_and_noise(quiet, noisy):
    s = noisy.spec.sensors
    gy = noisy.streams["gyro"]
    yaw = noisy.states[gy.stamps, noisy.state_names.index("yaw_rate")]
    bias = noisy.gyro_bias[gy.stamps]
    resid = gy.columns["gyro_z"] - yaw - bias
    assert np.std(resid) == pytest.approx(s.gyro_noise_density * math.sqrt(s.gyro_rate), rel=0.1)
    assert abs(np.mean(resid)) < 4 * np.std(resid) / math.sqrt(resid.size)
    assert np.std(np.diff(noisy.gyro_bias)) == pytest.approx(s.gyro_bias_walk * math.sqrt(1e-3), rel=0.05)
    assert bias[0] != 0
    q = quiet.streams["gyro"]
    assert np.array_equal(q.columns["gyro_z"], quiet.states[q.stamps, quiet.state_names.index("yaw_rate")])


def test_seeds_draw_the_sensor_errors_only():
    a, b, c = (sim.simulate("sim_rig", duration=6.0, seed=s) for s in (5, 5, 6))
    for name, st in a.streams.items():
        for col, v in st.columns.items():
            assert np.array_equal(v, b.streams[name].columns[col]), (name, col)
    assert np.array_equal(a.states, c.states)
    assert not np.array_equal(a.streams["position"].columns["x"], c.streams["position"].columns["x"])
    x, y = (sim.simulate("sim_start_stop", duration=4.0, seed=s) for s in (1, 2))
    assert not np.array_equal(x.streams["gyro"].columns["gyro_z"], y.streams["gyro"].columns["gyro_z"])
    assert np.array_equal(x.streams["wheels"].stamps, y.streams["wheels"].stamps)


def test_truth_slips_are_undefined_only_where_the_estimators_hold_them():
    run = sim.simulate("sim_start_stop", duration=18.0)
    tr = run.truth(np.arange(run.K))
    assert np.array_equal(np.isnan(tr["i_l"]), np.abs(tr["w_l"]) <= run.model().spec.min_wheel_speed)
    assert np.isnan(tr["i_l"][:1000]).all() and np.isfinite(tr["i_l"][1200:5000]).all()
    # the start on sand (at 13 s): the slip peaks, then settles to the one whose thrust balances the sand's
    # motion resistance (the Janosi-Hanamoto curve by quadrature)
    assert tr["terrain"][13100] == "sand" and np.nanmax(tr["i_l"][13050:14000]) > 0.3
    sand = sim.terrain("sand")
    u = np.linspace(0.0, 1.0, 20001)
    s_ref = bisect(lambda s: sand.c[0] * np.trapezoid(1 - np.exp(-s * u / sand.c[1]), u) - sand.rolling, 1e-6, 1.0)
    assert tr["i_l"][16800] == pytest.approx(s_ref, abs=2e-3) and 0.02 < s_ref < 0.1


# -- the estimators' view: scenario and logs ------------------------------------------------------

def test_scenario_is_the_log_slipest_estimate_reads(tmp_path):
    """`slipest compare`'s scenario of a run equals the stream `slipest estimate` builds from its log
    (positions up to the ENU plane about the first fix: a translation and a 1e-8 rad rotation), and so do
    the estimates."""
    for name, fmt in (("sim_turns", "csv"), ("sim_turns", "ros2"), ("sim_spiral", "ros1"), ("sim_rig", "csv"),
                      ("sim_rig", "ros2")):
        out = tmp_path / f"{name}_{fmt}"
        log = simulate.simulate(name, out, fmt=fmt, seed=2, duration=5.0)
        sc = sim.make_scenario(name, seed=2, duration=5.0)
        vehicle, model, _, st = logs.load(log, out / "vehicle.toml")
        assert st.K == sc.K and np.array_equal(st.t, sc.t), (name, fmt)
        assert np.array_equal(st.mask, sc.mask)
        assert np.allclose(st.U, sc.U, rtol=1e-9, atol=1e-12)
        m = sc.mask[:, 0] == 1
        shift = st.Z[m][0, :2] - sc.Z[m][0, :2]
        d = st.Z - sc.Z
        d[:, :2] -= shift
        assert np.nanmax(np.abs(d)) < 2e-6, (name, fmt)
        assert np.allclose(vehicle.tuning.meas_std, sc.meas_std, rtol=1e-12)
        r = estimate.estimate(log, out / "vehicle.toml", estimators="ekf,smo", out=tmp_path / "est", stream_out=None)
        for est in ("ekf", "smo"):
            direct = compare.build_estimator(est, sc).run(sc.t, sc.U, sc.Z, mask=sc.mask)
            j = sc.model.slip_index
            assert np.max(np.abs(r["runs"][est].x[:, j] - direct.x[:, j])) < 1e-5, (name, fmt, est)


def test_truth_file_and_vehicle_file(tmp_path):
    out = tmp_path / "run"
    simulate.simulate("sim_start_stop", out, fmt="csv", seed=0, duration=4.0)
    run = sim.simulate("sim_start_stop", seed=0, duration=4.0)
    with open(out / "truth.csv") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    steps = run.streams["wheels"].stamps
    assert head[0] == "t_log" and set(run.state_names) <= set(head) and {"i_l", "i_r", "alpha", "gyro_bias"} <= set(head)
    assert [r[0] for r in body] == [simulate.stamp_text(ms) for ms in steps]
    truth = run.truth(steps)
    for n in ("X", "v_x", "w_l", "i_l", "alpha", "gyro_bias"):
        col = np.array([float(r[head.index(n)]) for r in body])
        assert np.allclose(col, truth[n], rtol=1e-5, atol=1e-9, equal_nan=True), n
    assert body[0][head.index("i_l")] == "nan" and body[0][head.index("terrain")] == "asphalt"
    text = (out / "vehicle.toml").read_text()
    assert "gyro_z" in text and "cmd_l" in text           # logged, listed as not mapped
    v = logs.load_vehicle(out / "vehicle.toml")
    assert v.antennas == {"antenna_1": (-0.3, 0.0), "antenna_2": (0.3, 0.0)} and v.sync["alignment"] == "nearest"
    header = (out / "run.csv").read_text().splitlines()[0].split(",")
    assert {"gyro_z", "cmd_l", "cmd_r", "count_l", "gnss_fix_time", "vel_e"} <= set(header)


def run_cli(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main([*map(str, args)])
    return rc, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("args,message", [
    (["simulate", "mars_rover"], "unknown simulator scenario 'mars_rover'; known: sim_start_stop"),
    (["simulate", "sim_rig", "--format", "xml"], "--format: expected one of csv, ros1, ros2, got 'xml'"),
    (["simulate", "sim_rig", "--duration", "0"], "--duration must be > 0, got 0.0"),
    (["simulate", "sim_rig", "--seed", "-1"], "--seed: expected an integer >= 0, got -1"),
])
def test_simulate_errors_are_one_line(tmp_path, args, message):
    rc, out, err = run_cli(*args, "--out", tmp_path / "o")
    assert rc == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "o").exists()


def test_simulate_refuses_a_folder_that_is_not_its_output(tmp_path):
    d = tmp_path / "mine"
    d.mkdir()
    (d / "notes.txt").write_text("keep")
    rc, out, err = run_cli("simulate", "sim_rig", "--out", d, "--duration", "2")
    assert rc == 2 and "exists and is not a slipest report folder" in err
    assert [p.name for p in d.iterdir()] == ["notes.txt"]
    rc, out, err = run_cli("simulate", "sim_rig", "--out", tmp_path / "ok", "--duration", "2")
    assert rc == 0 and sorted(p.name for p in (tmp_path / "ok").iterdir()) == ["report.md", "run.csv", "truth.csv",
                                                                             "vehicle.toml"]
    rc, out, err = run_cli("simulate", "sim_rig", "--out", tmp_path / "ok", "--duration", "3")  # replaces its own
    assert rc == 0 and "--duration 3" in (tmp_path / "ok" / "report.md").read_text()


def test_settling_time():
    """The RMS of the error over the next second (50 samples) under 0.05: one sample of 0.3 among 49 of
    0.01 is 0.044, two are 0.061."""
    t = np.arange(0, 10, 0.02)
    err = np.where(t < 2.5, 0.3, 0.01)
    assert sim.settling_time(t, err, 1.0, 8.0) == pytest.approx(1.48)       # the window from 2.48 s
    noisy = np.where(t < 2.5, 0.3, 0.04 * np.where(np.arange(t.size) % 2, 1.0, -1.0))
    noisy[(t > 3.0) & (t < 3.04)] = 0.07        # a sample over 0.05 does not undo the settling (RMS 0.041)
    assert sim.settling_time(t, noisy, 1.0, 8.0) == pytest.approx(1.5)     # (with 0.3 at 2.48 s: RMS 0.059)
    blip = err.copy()
    blip[(t > 3.0) & (t < 3.1)] = 0.3            # 4 samples of 0.3 (3.02-3.08 s): settled from the window at 3.08 s
    assert sim.settling_time(t, blip, 1.0, 8.0) == pytest.approx(2.08)
    assert math.isnan(sim.settling_time(t, np.full(t.size, 0.2), 1.0, 8.0))
    assert math.isnan(sim.settling_time(t, err, 1.0, 3.0))       # no whole second of small error before the end
    nan = np.where(t < 2.5, np.nan, err)          # not scored before 2.5 s: left out; the window from 1.52 s has 2.5 s
    assert sim.settling_time(t, nan, 1.0, 8.0) == pytest.approx(0.52)


def test_compare_runs_the_simulator_scenarios(tmp_path):
    rc, out, err = run_cli("compare", "--scenario", "sim_rig,p001_stop_and_go", "--estimators", "ekf", "--duration",
                           "20", "--out", tmp_path / "c")
    assert rc == 0, err
    report = (tmp_path / "c" / "report.md").read_text()
    assert "## Simulator: RMSE against the simulator's truth" in report and "## Simulator: start-up settling" in report
    assert "| sim_rig | ekf | 2 |" in report and "## Paper 001" in report
    assert (tmp_path / "c" / "sim_rig.png").exists()


# -- example logs ---------------------------------------------------------------------------------

EXAMPLE_DIRS = sorted(p for p in (ROOT / "examples" / "logs").iterdir() if p.is_dir())


def test_example_logs_are_a_fresh_generation():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "make_example_logs.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    total = sum(f.stat().st_size for d in EXAMPLE_DIRS for f in d.rglob("*") if f.is_file())
    assert total < 450_000  # four logs


@pytest.mark.parametrize("folder", EXAMPLE_DIRS, ids=lambda p: p.name)
def test_example_logs_run_through_estimate(folder, tmp_path):
    log = next(p for p in folder.iterdir() if p.name.startswith("run"))
    rc, out, err = run_cli("estimate", log, "--vehicle", folder / "vehicle.toml", "--out", tmp_path / "e")
    assert rc == 0, err
    report = (tmp_path / "e" / "report.md").read_text()
    assert "Recoverable problems" in report and "| mhe |" in report


def test_the_simulator_imports_neither_codegen_nor_the_front_door():
    code = ("import sys\nfrom slipest.models import simulator\n"
            "simulator.make_scenario('sim_rig', duration=2.0)\n"
            "print(' '.join(m for m in sys.modules if m.startswith('slipest.') and not m.startswith('slipest.models')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == []
