"""Commanded wheel speeds (slipest.models.command, vehicle-file kind = "command", slip_command_lag_step)
and the heading at the start (Model.initial_state, slip_initial_state).

- the lag against an independent reference: the first-order ODE integrated finely with the command held;
- against the simulator (its drives' own speed loop, not our lag): declaring the commands with the
  drives' lag gives a clearly better slip RMSE than taking the commands as encoders;
- the vehicle file's declarations and their one-line errors;
- the C runtime (slip_replay --command-lag, double and float) against Python on the same commands;
- the heading at the start: a measured heading, else the course of a ground velocity fast enough (Python, C).
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from slipest.codegen.runtime import slip_replay_args
from slipest.compare import build_estimator, defined_samples
from slipest.logs import LogError, load_vehicle
from slipest.models import simulator
from slipest.models.command import LAG_MAX, CommandLag, actual_inputs, actual_speeds

ROOT = Path(__file__).resolve().parents[1]


def lag_reference(t, cmd, tau, n=400):
    """Per interval the mean actual speed: the ODE w' = (c - w) / tau with its integral I' = w, RK4 in n
    substeps, the command in force from its sample on (c = cmd[k-1] over (t[k-1], t[k]]); sample 0: cmd[0]."""
    w = cmd[0]
    means = [cmd[0]]
    for k in range(1, len(t)):
        dt = t[k] - t[k - 1]
        h, c = dt / n, cmd[k - 1]
        f = lambda y: np.array([(c - y[0]) / tau, y[0]])  # noqa: E731
        y = np.array([w, 0.0])
        for _ in range(n):
            k1 = f(y); k2 = f(y + h / 2 * k1); k3 = f(y + h / 2 * k2); k4 = f(y + h * k3)  # noqa: E702
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        w = y[0]
        means.append(y[1] / dt)
    return np.array(means)


def test_lag_against_the_integrated_ode():
    rng = np.random.default_rng(3)
    t = np.cumsum(np.r_[0.0, rng.uniform(0.005, 0.2, 40)])
    cmd = np.repeat(rng.uniform(-20, 20, 11), 4)[:41]
    for tau in (0.01, 0.15, 2.0):
        mean = lag_reference(t, cmd, tau)
        got = actual_speeds(t, cmd, tau)
        assert np.abs(got - mean).max() < 1e-6 * np.abs(cmd).max(), tau
        # one sample at a time: the same numbers, bit for bit
        lag = CommandLag([tau, 0.0])
        rows = [lag.step([c, c], None if k == 0 else t[k] - t[k - 1]) for k, c in enumerate(cmd)]
        assert np.array_equal(np.array(rows)[:, 0], got)
        assert np.array_equal(np.array(rows)[:, 1], cmd)   # lag 0: an encoder, as it is
    # a step command: after 5 tau the wheel is within exp(-5) of it
    t = np.arange(0, 1.0001, 0.01)
    w = actual_speeds(t, np.r_[0.0, np.full(100, 10.0)], 0.1)
    assert w[0] == 0 and w[1] < 10 * 0.01 / 0.1 / 2 * 1.01 and abs(w[-1] - 10) < 10 * math.exp(-9)


def test_lag_rejects_bad_input():
    with pytest.raises(ValueError, match="motor lag must be a number in"):
        actual_speeds([0, 1], [1, 1], 0.0)
    with pytest.raises(ValueError, match="motor lag must be a number in"):
        CommandLag([LAG_MAX * 2])
    with pytest.raises(ValueError, match="finite"):
        actual_speeds([0, 1], [1, np.nan], 0.1)
    lag = CommandLag([0.1])
    lag.step([1.0])
    with pytest.raises(ValueError, match="dt must be"):
        lag.step([2.0], 0.0)
    assert lag.w[0] == 1.0 and lag.cmd[0] == 1.0   # the rejected sample changed nothing


def slip_rmse(sc, X):
    d = defined_samples(sc)
    out = []
    for s in ("i_l", "i_r"):
        j = sc.model.state_index(s)
        out.append(math.sqrt(float(np.mean((X[d[:, j], j] - sc.x_true[d[:, j], j]) ** 2))))
    return max(out)


@pytest.fixture(scope="module")
def command_scenario():
    return simulator.make_scenario("sim_start_stop", seed=0, wheels="command")


def test_declared_commands_beat_commands_as_encoders(command_scenario):
    """The simulator's drives (a speed loop behind a reference filter, torque-limited, wheels on a traction
    curve) against our lag: with the drives' lag declared the slip RMSE is far below that of the same
    commands taken as encoder speeds (which puts the lag into the slips: 0.05 against 0.13; 0.22 before the
    NIS gate of slipest.models.health, which now drops the fixes the undeclared lag puts far off), and near
    that of the encoders themselves."""
    sc = command_scenario
    ekf = build_estimator("ekf", sc)
    as_encoders = slip_rmse(sc, ekf.run(sc.t, sc.U, sc.Z, mask=sc.mask).x)
    declared = slip_rmse(sc, ekf.run(sc.t, actual_inputs(sc.t, sc.U, sc.extras["command_lag"]), sc.Z,
                                     mask=sc.mask).x)
    enc = simulator.make_scenario("sim_start_stop", seed=0)
    encoders = slip_rmse(enc, build_estimator("ekf", enc).run(enc.t, enc.U, enc.Z, mask=enc.mask).x)
    assert declared < 0.5 * as_encoders, (declared, as_encoders)
    assert declared < 1.5 * encoders, (declared, encoders)


def test_simulate_writes_commands_and_estimate_lags_them(tmp_path):
    """`slipest simulate --wheels command` maps the commands with the drives' lag; `slipest estimate`'s
    input is then the lagged commands (the stream's U against actual_speeds of the log's commands)."""
    from slipest import logs
    from slipest.simulate import simulate

    log = simulate("sim_start_stop", tmp_path / "sim", duration=6.0, wheels="command")
    veh = load_vehicle(tmp_path / "sim" / "vehicle.toml")
    assert veh.signals["wheel_left"].source == "command" and veh.signals["wheel_left"].lag_s == 0.15
    _, _, _, stream = logs.load(log, tmp_path / "sim" / "vehicle.toml")
    run = simulator.simulate("sim_start_stop", seed=0, duration=6.0)
    cmd = run.streams["commands"]
    want = actual_speeds(cmd.stamps / 1000.0, cmd.columns["cmd_l"], 0.15)
    k0 = cmd.stamps.size - stream.K                       # the steps before the first complete measurement
    assert np.allclose(stream.U[1:, 0], want[k0 + 1:], rtol=0, atol=1e-9)
    assert any("motor lag of 0.15 s" in n for n in stream.notes)
    from slipest.estimate import estimate
    estimate(log, tmp_path / "sim" / "vehicle.toml", estimators="ekf", out=tmp_path / "est")
    report = (tmp_path / "est" / "report.md").read_text()
    assert "| wheel_left | wheel_speed (command, lag 0.15 s) | w_l | used (input: the actual speed) |" in report


def vehicle_with(tmp_path, extra_left: str, extra_right: str = "") -> Path:
    text = (ROOT / "examples/logs/start_stop_csv/vehicle.toml").read_text()
    text = text.replace("[signals.wheel_left]", "[signals.wheel_left]\n" + extra_left, 1) if extra_left else text
    text = text.replace("[signals.wheel_right]", "[signals.wheel_right]\n" + extra_right, 1) if extra_right else text
    p = tmp_path / "vehicle.toml"
    p.write_text(text)
    return p


def line_of(path: Path, needle: str) -> int:
    return next(n for n, line in enumerate(path.read_text().splitlines(), 1) if line.startswith(needle))


@pytest.mark.parametrize("extra, needle, part", [
    ('kind = "comand"\nlag_s = 0.1', "kind =", 'expected "encoder" (measured wheel speeds) or "command"'),
    ('kind = "command"\nlag_s = 0', "lag_s =", "lag_s: a motor lag must be a number in (0, 60] s, got 0"),
    ('kind = "command"\nlag_s = -0.1', "lag_s =", "got -0.1"),
    ('kind = "command"\nlag_s = "fast"', "lag_s =", "got 'fast'"),
    ('lag_s = 0.1', "lag_s =", 'lag_s (the drives\' motor lag) is for a commanded wheel speed: kind = "command"'),
    ('kind = "encoder"\nlag_s = 0.1', "lag_s =", "is for a commanded wheel speed"),
    ('kind = "command"', "kind =", "a commanded wheel speed needs lag_s"),
])
def test_bad_declaration_names_its_line(tmp_path, extra, needle, part):
    p = vehicle_with(tmp_path, extra)
    with pytest.raises(LogError) as e:
        load_vehicle(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}:{line_of(p, needle)}: [signals.wheel_left] "), msg
    assert part in msg and "\n" not in msg, msg


def test_kind_on_another_signal_is_an_error(tmp_path):
    text = (ROOT / "examples/logs/start_stop_csv/vehicle.toml").read_text()
    p = tmp_path / "vehicle.toml"
    p.write_text(text.replace("[signals.antenna_1]", '[signals.antenna_1]\nkind = "command"', 1))
    with pytest.raises(LogError, match=r":\d+: \[signals.antenna_1\] kind: kind is for the skid-steer's wheel signals"):
        load_vehicle(p)
    ok = load_vehicle(vehicle_with(tmp_path, 'kind = "encoder"'))
    assert ok.signals["wheel_left"].source == "encoder" and ok.signals["wheel_left"].lag_s == 0.0


# -- the C runtime ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    """slip_replay of a small build (one model, the EKF), per precision."""
    if shutil.which("cmake") is None or shutil.which("cc") is None:
        pytest.skip("cmake and a C compiler are needed for the C runtime")
    root = tmp_path_factory.mktemp("command_c")
    out = {}
    for p in ("double", "float"):
        b = root / p
        for cmd in (["cmake", "-S", ROOT / "runtime_c", "-B", b, "-DCMAKE_BUILD_TYPE=Release",
                     f"-DSLIPEST_PRECISION={p}", "-DSLIPEST_MODELS=skid_steer_gyro_doppler", "-DSLIPEST_ESTIMATORS=ekf",
                     "-DSLIPEST_BUILD_TESTS=OFF"], ["cmake", "--build", b, "-j", "2", "--target", "slip_replay"]):
            r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
            assert r.returncode == 0, r.stdout + r.stderr
        out[p] = b / "slip_replay"
    return out


def write_replay_csv(path: Path, sc, U):
    m = sc.model
    Z = np.where(sc.mask == 1, sc.Z, np.nan)
    rows = np.column_stack([sc.t, U, Z])
    head = ",".join(["t"] + [f"u_{n}" for n in m.inputs] + [f"z_{n}" for n in m.measurements])
    path.write_text(head + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")


def test_c_replay_takes_commands_as_python(replay, command_scenario, tmp_path):
    """slip_replay --command-lag on the raw commands against Python's lag + EKF: the same run (double:
    to 1e-9; float: the slips within 1e-4 of the largest |slip|), and a bad lag is refused."""
    sc = command_scenario
    ekf = build_estimator("ekf", sc)
    lags = sc.extras["command_lag"]
    res = ekf.run(sc.t, actual_inputs(sc.t, sc.U, lags), sc.Z, mask=sc.mask)
    log = tmp_path / "cmd.csv"
    write_replay_csv(log, sc, sc.U)
    lag_arg = ",".join(repr(float(x)) for x in lags)
    for precision, exe in replay.items():
        out = tmp_path / f"out_{precision}.csv"
        r = subprocess.run([str(exe), *slip_replay_args(ekf), "--command-lag", lag_arg, "--out", str(out), str(log)],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        got = np.genfromtxt(out, delimiter=",", names=True)
        X = np.column_stack([got[n] for n in sc.model.states])
        if precision == "double":
            assert np.abs(X - res.x).max() <= 1e-9
        else:
            s = sc.model.slip_index
            assert np.abs(X[:, s] - res.x[:, s]).max() <= 1e-4 * np.abs(res.x[:, s]).max()
    # without the lag the C run is the commands-as-encoders one: the option is what makes the difference
    out = tmp_path / "plain.csv"
    r = subprocess.run([str(replay["double"]), *slip_replay_args(ekf), "--out", str(out), str(log)],
                       capture_output=True, text=True)
    plain = np.genfromtxt(out, delimiter=",", names=True)
    assert np.abs(plain["i_l"] - res.x[:, 3]).max() > 0.1
    for bad in ("-0.1,0.15", "0.15", "0.15,1e9"):
        r = subprocess.run([str(replay["double"]), *slip_replay_args(ekf), "--command-lag", bad, "--out",
                            str(tmp_path / "bad.csv"), str(log)], capture_output=True, text=True)
        assert r.returncode == 2 and "--command-lag" in r.stderr and r.stderr.count("\n") == 1, r.stderr
        assert not (tmp_path / "bad.csv").exists()


needs_c = pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("cc") is None,
                             reason="cmake and a C compiler are needed for the C runtime")


@needs_c
def test_c_lag_through_the_bindings_is_python_s():
    """slipest.c.actual_speeds (slip_command_lag_step in-process) against the Python lag: double bit for bit,
    float close; a lag out of range and a bad dt refused with the C's reason."""
    from slipest import c

    rng = np.random.default_rng(1)
    t = np.cumsum(np.r_[0.0, rng.uniform(0.005, 0.04, 400)])
    cmd = np.where((t > 1) & (t < 4), 4.0, 0.0) + 0.3 * np.sin(3 * t)
    want = actual_speeds(t, cmd, 0.15)
    np.testing.assert_array_equal(c.actual_speeds(t, cmd, 0.15), want)
    np.testing.assert_allclose(c.actual_speeds(t, cmd, 0.15, precision="float"), want, rtol=0, atol=1e-5)
    lag = c.CommandLag([0.15, 0.0])
    assert lag.step([2.0, 1.0]).tolist() == [2.0, 1.0]                   # steady state at the first sample
    with pytest.raises(ValueError, match="SLIP_ERR_RANGE|range"):
        lag.step([2.0, 1.0], dt=-0.1)
    with pytest.raises(ValueError, match="refused"):
        c.CommandLag([0.15, 100.0])


@needs_c
def test_estimate_backend_c_runs_the_lag_in_c(tmp_path, monkeypatch):
    """`slipest estimate --backend c` on a commanded-wheel log: the C runs' inputs come from the C runtime's
    lag (slipest.c.actual_speeds, called: not the Python lag), equal to the Python backend's, and the
    estimates agree with the Python backend's to rounding; the report says the inputs' difference."""
    from slipest import c
    from slipest.estimate import estimate
    from slipest.simulate import simulate

    log = simulate("sim_start_stop", tmp_path / "sim", duration=6.0, wheels="command")
    veh = tmp_path / "sim" / "vehicle.toml"
    calls = []
    c_lag = c.actual_speeds
    monkeypatch.setattr(c, "actual_speeds", lambda *a, **k: calls.append(a[2]) or c_lag(*a, **k))
    py = estimate(log, veh, estimators="ekf,ukf", out=tmp_path / "py", stream_out=None)
    assert not calls                                                       # the Python backend: the Python lag
    got = estimate(log, veh, estimators="ekf,ukf", backend="c", out=tmp_path / "c", stream_out=None)
    assert calls == [0.15, 0.15]                                           # both wheels through the C lag
    for n in ("ekf", "ukf"):
        np.testing.assert_allclose(got["runs"][n].x, py["runs"][n].x, rtol=0, atol=1e-9)
    report = (tmp_path / "c" / "report.md").read_text()
    assert "| inputs: the commanded wheels' motor lag (slip_command_lag_step) | 0 | - |" in report


# -- the heading at the start -------------------------------------------------------------------

def first_measurements():
    """z0 of the gyro/Doppler model: (name, z0, the heading Model.initial_state must give)."""
    nan = math.nan
    return [("two-antenna heading", [1.0, 2.0, 0.7, nan, 0.3, -0.4], 0.7),        # measured: the course is not used
            ("course", [1.0, 2.0, nan, nan, -0.6, 0.8], math.atan2(0.8, -0.6)),   # 1 m/s: its course
            ("too slow", [1.0, 2.0, nan, nan, 0.3, 0.3], 0.0),                     # 0.42 m/s < COURSE_MIN_SPEED
            ("no velocity", [1.0, 2.0, nan, 0.1, nan, nan], 0.0)]


def test_initial_heading_from_the_measurements():
    from slipest.models import get_model
    from slipest.models.ekf import EKF

    m = get_model("skid_steer_gyro_doppler")
    for name, z0, phi in first_measurements():
        x0 = m.initial_state(z0)
        assert x0[2] == phi and x0[0] == 1.0 and x0[1] == 2.0, name
        ekf = EKF(m)
        ekf.reset(z0=z0)
        assert ekf.state_estimate()[2] == phi, name
    # a model without GNSS velocity channels: the rule does not apply
    assert get_model("skid_steer").course_index == (-1, -1, -1)


def test_c_initial_heading_is_python_s(replay, tmp_path):
    """slip_replay's row 0 is slip_initial_state's x0: the same heading as Python's on each first measurement."""
    from slipest.models import get_model
    from slipest.models.ekf import EKF

    m = get_model("skid_steer_gyro_doppler")
    head = ",".join(["t"] + [f"u_{n}" for n in m.inputs] + [f"z_{n}" for n in m.measurements])
    for name, z0, phi in first_measurements():
        log = tmp_path / "start.csv"
        row0 = ",".join(["0", "0", "0"] + ["" if math.isnan(v) else repr(v) for v in z0])
        log.write_text(f"{head}\n{row0}\n0.02,0,0,{','.join([''] * m.nz)}\n")
        for precision, exe in replay.items():
            out = tmp_path / f"start_{precision}.csv"
            r = subprocess.run([str(exe), *slip_replay_args(EKF(m)), "--out", str(out), str(log)],
                               capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
            got = np.genfromtxt(out, delimiter=",", names=True)
            tol = 0 if precision == "double" else 1e-6
            assert abs(got["phi"][0] - m.initial_state(z0)[2]) <= tol and abs(got["phi"][0] - phi) <= tol, \
                (name, precision, got["phi"][0])
