"""`slipest estimate`: logs written from the simulated scenarios, at the sensors' own rates and clocks.

Every log here is a scenario of :mod:`slipest.models.scenarios` (wheel speeds at the scenario's 50 Hz,
GNSS at 10 Hz: every 5th sample, stamped DELTA = 4 ms after its wheel step on a receiver clock that runs
GPS_CLOCK s ahead), so the estimates from the log can be checked against the same estimators run on
the scenario arrays directly, with the measurement of every 5th step (the rest masked).

Tolerances (max |slip difference| over the run, every slip state):

- ``alignment = "nearest"`` with the fix values of the step in local metres: TOL_EXACT = 1e-9. The
  log run sees the same numbers but for text round trips (17 significant digits) and rpm <-> rad/s
  (1 ulp): differences are at the 1e-13 level.
- the same with lat/lon: TOL_GEO = 1e-6. A float64 latitude resolves 7e-15 deg = 8e-10 m and the
  ECEF coordinates (6.4e6 m) 1e-9 m, so the positions carry ~1e-9 m of rounding, 5e-6 of the 0.2 mm
  measurement std; the slips move by that fraction of their own noise (std about 4e-3): ~2e-8. (The
  ENU plane about the first fix is the scenario's frame translated by 0.25 m and rotated by 4e-8 rad;
  the models and the isotropic R are invariant to both.)
- ``alignment = "interpolate"`` with the true pose at the GNSS time plus the scenario's noise: the
  pose interpolated to the step differs from the direct run's by 0.04 x (noise difference of two
  fixes) plus the chord error of the path over 4 ms of a 100 ms span, about 0.1 of the measurement
  std (0.3 mm per antenna). The slips respond to measurement perturbations with their own noise
  (std about 4e-3 here): observed 6.6e-4 (EKF and UKF, seed 0), TOL_INTERP = 2e-3; and the RMSE against
  the truth must agree within 10 %.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from decimal import Decimal
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from slipest import cli, compare, estimate, logs
from slipest.logs.writers import BagWriter
from slipest.models import antennas_from_pose
from slipest.models.scenarios import make_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "vehicles"
DELTA = 0.004            # s, GNSS stamp after its wheel step (common clock)
GPS_CLOCK = 1_700_000_000  # s, receiver clock minus encoder clock
ORIGIN = (48.1, 11.5, 500.0)   # lat, lon, alt of the scenario's origin
TOL_EXACT = 1e-9
TOL_GEO = 1e-6
TOL_INTERP = 2e-3
EVERY = 5                # 50 Hz wheels, 10 Hz GNSS


@lru_cache(maxsize=None)
def scenario(name="p001_gradual_cornering", duration=8.0, noise="gaussian", seed=0):
    return make_scenario(name, noise=noise, seed=seed, duration=duration)


def fix_steps(sc):
    return [k for k in range(0, sc.K - 1, EVERY)]


def gnss_truth(sc, exact_at_step: bool):
    """Per GNSS step k: (tau, rear (2,), front (2,), ground speed) in local metres."""
    m = sc.model
    rear_n, front_n = sc.extras["antennas"]
    out = []
    for k in fix_steps(sc):
        if exact_at_step:
            x = sc.x_true[k]
            rear, front = rear_n[k], front_n[k]
        else:   # the true state DELTA after step k (inputs and slips of the next interval), same noise
            xs = sc.x_true[k].copy()
            xs[m.slip_index] = sc.x_true[k + 1][m.slip_index]
            x = np.asarray(m.f_disc(xs, sc.U_true[k + 1], DELTA, m.p)).reshape(-1)
            r0, f0 = antennas_from_pose(*sc.x_true[k][:3])
            r1, f1 = antennas_from_pose(*x[:3])
            rear, front = r1 + (rear_n[k] - r0), f1 + (front_n[k] - f0)
        u = sc.U_true[min(k + 1, sc.K - 1)]
        xx = sc.x_true[min(k + 1, sc.K - 1)]
        V = m.spec.r * (u[0] * (1 - xx[3]) + u[1] * (1 - xx[4])) / 2
        out.append((sc.t[k] + DELTA, np.asarray(rear), np.asarray(front), V / math.cos(xx[5]), x))
    return out


def direct(sc, name):
    mask = np.zeros_like(sc.mask)
    mask[fix_steps(sc)] = 1
    return compare.build_estimator(name, sc).run(sc.t, sc.U, sc.Z, mask=mask)


# -- CSV ------------------------------------------------------------------------------------------

def write_csv_log(path, sc, *, latlon=True, rpm=False, exact_at_step=False, nan_fix=(), drop_wheel=(),
                  nan_wheel=(), edit=None):
    """A merged CSV log: wheel rows (t_enc ms) and GNSS rows (gps_time s), sorted by common time."""
    f_w = 60 / (2 * math.pi) if rpm else 1.0
    rows = []
    ncol = 11
    for k in range(sc.K):
        if k in drop_wheel:
            continue
        wl, wr = (repr(float(sc.U[k, 0] * f_w)), repr(float(sc.U[k, 1] * f_w))) if k not in nan_wheel else ("nan", "nan")
        rows.append((Decimal(k) * Decimal("0.02"), [str(20 * k), wl, wr] + [""] * (ncol - 3)))
    for j, (tau, rear, front, v, _) in enumerate(gnss_truth(sc, exact_at_step)):
        k = fix_steps(sc)[j]
        tq = Decimal(k) * Decimal("0.02") + Decimal(repr(DELTA))
        if latlon:
            cells = []
            for p in (rear, front):
                la, lo, h = logs.enu_to_geodetic(p[0], p[1], 0.0, *ORIGIN)
                cells += [repr(float(la)), repr(float(lo)), repr(float(h))]
        else:
            cells = [repr(float(rear[0])), repr(float(rear[1])), "", repr(float(front[0])), repr(float(front[1])), ""]
        if j in nan_fix:
            cells[0] = "nan"
        rows.append((tq, ["", "", "", format(tq + GPS_CLOCK, "f")] + cells + [repr(float(v))]))
    rows.sort(key=lambda r: r[0])
    cols = ["t_enc", "wheel_l", "wheel_r", "gps_time", "ant1_lat", "ant1_lon", "ant1_alt", "ant2_lat", "ant2_lon",
            "ant2_alt", "sog"]
    if not latlon:
        cols = ["t_enc", "wheel_l", "wheel_r", "gps_time", "ant1_x", "ant1_y", "unused1", "ant2_x", "ant2_y",
                "unused2", "sog"]
    text = ",".join(cols) + "\n" + "".join(",".join(r) + "\n" for _, r in rows)
    if edit:
        text = edit(text)
    Path(path).write_text(text)
    return text


def csv_vehicle(path, *, latlon=True, rpm=False, alignment="interpolate", edit=None):
    text = (EXAMPLES / "skid_steer_csv.toml").read_text()
    text = text.replace("time_offset = 0.0", f"time_offset = {-GPS_CLOCK}.0")
    text = text.replace('alignment = "interpolate"', f'alignment = "{alignment}"')
    if rpm:
        text = text.replace('column = "wheel_l"\nunit = "rad/s"', 'column = "wheel_l"\nunit = "rpm"')
        text = text.replace('column = "wheel_r"\nunit = "rad/s"', 'column = "wheel_r"\nunit = "rpm"')
    if not latlon:
        for a in ("1", "2"):
            text = text.replace(f'lat = "ant{a}_lat"\nlon = "ant{a}_lon"\nalt = "ant{a}_alt"\nunit = "deg"',
                                f'x = "ant{a}_x"\ny = "ant{a}_y"\nunit = "m"')
    if edit:
        text = edit(text)
    Path(path).write_text(text)
    return path


def run(*args) -> tuple[int, str, str]:
    """cli.main in-process; returns (exit code, stdout, stderr)."""
    import contextlib
    import io
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(["estimate", *map(str, args)])
    return rc, out.getvalue(), err.getvalue()


def max_slip_diff(res, d, model):
    j = model.slip_index
    return float(np.max(np.abs(res.x[:, j] - d.x[:, j])))


def test_csv_latlon_interpolated_matches_direct_run(tmp_path):
    sc = scenario()
    log = tmp_path / "log.csv"
    write_csv_log(log, sc, latlon=True)
    veh = csv_vehicle(tmp_path / "veh.toml", latlon=True)
    out = tmp_path / "out"
    rc, stdout, err = run(log, "--vehicle", veh, "--estimators", "ekf,ukf", "--out", out)
    assert rc == 0, err
    r = estimate.estimate(log, veh, estimators="ekf,ukf", out=tmp_path / "out2", stream_out=None)
    st = r["stream"]
    assert st.K == sc.K and np.allclose(st.t, sc.t, atol=1e-12)
    assert np.array_equal(st.mask[:, 0] == 1, np.isin(np.arange(sc.K), fix_steps(sc)))
    for name in ("ekf", "ukf"):
        d = direct(sc, name)
        assert max_slip_diff(r["runs"][name], d, sc.model) < TOL_INTERP, name
        for s in ("i_l", "i_r", "alpha"):
            j = sc.model.state_index(s)
            rm_log = np.sqrt(np.mean((r["runs"][name].x[:, j] - sc.x_true[:, j]) ** 2))
            rm_dir = np.sqrt(np.mean((d.x[:, j] - sc.x_true[:, j]) ** 2))
            assert abs(rm_log - rm_dir) <= 0.1 * rm_dir + 1e-4, (name, s, rm_log, rm_dir)
    report = (out / "report.md").read_text()
    assert "## Slip estimates" in report and "## Reference slip" in report and "RMSE vs reference" in report
    assert f"interpolated to the step time | {len(fix_steps(sc))} |" in report
    csv_head = (out / "estimates.csv").read_text().splitlines()[0].split(",")
    for col in ("t", "t_log", "ekf_i_l", "ekf_alpha", "ekf_status", "ukf_i_r", "ref_i_l", "ref_i_r"):
        assert col in csv_head
    assert (out / "slips.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # while driving straight (before the turn at 4 s) the reference slip is the true one
    ref = st.reference["i_l"]
    straight = (st.t > 0.5) & (st.t < 3.9)
    assert np.allclose(ref[straight], 0.03, atol=1e-6)


def test_csv_rpm_local_nearest_matches_direct_run_exactly(tmp_path):
    sc = scenario()
    log = tmp_path / "log.csv"
    write_csv_log(log, sc, latlon=False, rpm=True, exact_at_step=True)
    veh = csv_vehicle(tmp_path / "veh.toml", latlon=False, rpm=True, alignment="nearest")
    r = estimate.estimate(log, veh, estimators="ekf,ukf", out=tmp_path / "out", stream_out=None)
    for name in ("ekf", "ukf"):
        assert max_slip_diff(r["runs"][name], direct(sc, name), sc.model) < TOL_EXACT, name


def test_csv_latlon_nearest_matches_direct_run_exactly(tmp_path):
    sc = scenario()
    log = tmp_path / "log.csv"
    write_csv_log(log, sc, latlon=True, exact_at_step=True)
    veh = csv_vehicle(tmp_path / "veh.toml", latlon=True, alignment="nearest")
    r = estimate.estimate(log, veh, estimators="ekf", out=tmp_path / "out", stream_out=None)
    assert max_slip_diff(r["runs"]["ekf"], direct(sc, "ekf"), sc.model) < TOL_GEO


def test_smo_and_mhe_from_a_log_match_direct_runs(tmp_path):
    for mod in ("smo", "mhe"):
        pytest.importorskip(f"slipest.models.{mod}")
    sc = scenario("p001_radical_cornering", duration=3.0)
    log = tmp_path / "log.csv"
    write_csv_log(log, sc, latlon=False, exact_at_step=True)
    veh = csv_vehicle(tmp_path / "veh.toml", latlon=False, alignment="nearest")
    out = tmp_path / "out"
    rc, stdout, err = run(log, "--vehicle", veh, "--estimators", "ekf,ukf,smo,mhe", "--out", out)
    assert rc == 0, err
    r = estimate.estimate(log, veh, estimators="smo,mhe", out=tmp_path / "out2", stream_out=None)
    for name in ("smo", "mhe"):
        assert max_slip_diff(r["runs"][name], direct(sc, name), sc.model) < TOL_EXACT, name
    report = (out / "report.md").read_text()
    for e in ("ekf", "ukf", "smo", "mhe"):
        assert f"| {e} | i_l |" in report


def test_single_wheel_csv_one_stream_matches_direct_run(tmp_path):
    sc = scenario("p000_linear", duration=4.0)
    lines = ["t,carriage_speed,arm_heading,carriage_x,wheel_angle,omega_rpm"]
    for k in range(sc.K):
        vals = (sc.U[k, 0], sc.U[k, 1], sc.Z[k, 0], sc.Z[k, 2], sc.extras["omega"][k] * 60 / (2 * math.pi))
        lines.append(",".join([f"{k / 100:.2f}"] + [repr(float(v)) for v in vals]))
    log = tmp_path / "rig.csv"
    log.write_text("\n".join(lines) + "\n")
    veh = tmp_path / "rig.toml"
    veh.write_text((EXAMPLES / "single_wheel_csv.toml").read_text()
                   + '\n[signals.wheel_speed]\ncolumn = "omega_rpm"\nunit = "rpm"\ntime = "t"\n')
    r = estimate.estimate(log, veh, estimators="ekf", out=tmp_path / "o", stream_out=None)
    d = compare.build_estimator("ekf", sc).run(sc.t, sc.U, sc.Z, mask=sc.mask)
    assert np.array_equal(r["stream"].mask, sc.mask)
    assert max_slip_diff(r["runs"]["ekf"], d, sc.model) < TOL_EXACT
    # reference i = 1 - x_dot / (r omega): the true slip up to the 1 mm/s speed noise (1e-3 / 0.119 = 0.008)
    ref = r["stream"].reference["i"]
    assert np.max(np.abs(ref[1:] - sc.x_true[1:, 3])) < 0.05
    assert np.sqrt(np.mean((ref[1:] - sc.x_true[1:, 3]) ** 2)) < 0.012


# -- bags -----------------------------------------------------------------------------------------

def write_ros2_bag(path, sc, *, exact_at_step=False, backwards_at=None, skip_topics=(), empty_topics=(),
                   storage="sqlite3"):
    base = 1_700_000_000 * 10**9
    with BagWriter(path, ros1=False, storage=storage) as w:
        cj = None if "/joint_states" in skip_topics else w.connection("/joint_states", "sensor_msgs/msg/JointState")
        crear = w.connection("/gnss/rear/fix", "sensor_msgs/msg/NavSatFix")
        cfront = w.connection("/gnss/front/fix", "sensor_msgs/msg/NavSatFix")
        cvel = w.connection("/gnss/vel", "geometry_msgs/msg/TwistStamped")
        if "/joint_states" not in skip_topics + empty_topics:
            for k in range(sc.K):
                ns = base + 20_000_000 * k
                stamp = ns - 30_000_000 if k == backwards_at else ns   # the header stamp; record times stay in order
                w.write(cj, ns + 1_000_000, w.joint_state(stamp, ["left_wheel_joint", "right_wheel_joint"], np.zeros(2),
                                                          [sc.U[k, 0], sc.U[k, 1]]))
        for j, (tau, rear, front, v, x) in enumerate(gnss_truth(sc, exact_at_step)):
            ns = base + 20_000_000 * fix_steps(sc)[j] + int(round(DELTA * 1e9))
            for conn, p in ((crear, rear), (cfront, front)):
                la, lo, h = logs.enu_to_geodetic(p[0], p[1], 0.0, *ORIGIN)
                w.write(conn, ns + 30_000_000, w.navsatfix(ns, la, lo, h))
            heading = x[2] + x[5]     # the velocity's direction: heading plus sideslip
            kk = min(fix_steps(sc)[j] + 1, sc.K - 1)
            u, xx = sc.U_true[kk], sc.x_true[kk]
            yaw_rate = sc.model.spec.r * (u[1] * (1 - xx[4]) - u[0] * (1 - xx[3])) / sc.model.spec.b
            w.write(cvel, ns + 30_000_000, w.twist_stamped(ns, (v * math.cos(heading), v * math.sin(heading), 0.0),
                                                           (0.0, 0.0, yaw_rate)))


@pytest.mark.parametrize("storage,as_file", [("sqlite3", False), ("mcap", True)])
def test_ros2_bag_matches_direct_run(tmp_path, storage, as_file):
    sc = scenario()
    bag = tmp_path / "run_ros2"
    write_ros2_bag(bag, sc, storage=storage)
    if as_file:   # the storage file alone (.mcap / .db3), without its metadata.yaml folder
        bag = next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))
    out = tmp_path / "out"
    rc, stdout, err = run(bag, "--vehicle", EXAMPLES / "skid_steer_ros2.toml", "--estimators", "ekf", "--out", out)
    assert rc == 0, err
    r = estimate.estimate(bag, EXAMPLES / "skid_steer_ros2.toml", estimators="ekf", out=tmp_path / "o2",
                          stream_out=None)
    assert r["stream"].K == sc.K
    assert max_slip_diff(r["runs"]["ekf"], direct(sc, "ekf"), sc.model) < TOL_INTERP
    report = (out / "report.md").read_text()
    assert "ROS 2 bag" in report and "RMSE vs reference" in report
    # velocity projected on the heading and the yaw rate per side: the reference is the true slip, in the
    # turn too (up to interpolating 10 Hz speeds to the steps and the heading noise: < 1e-3)
    st = r["stream"]
    for name in ("i_l", "i_r"):
        ref = st.reference[name]
        ok = np.isfinite(ref)
        assert np.count_nonzero(ok) > 0.95 * sc.K
        assert np.max(np.abs(ref[ok] - sc.x_true[ok, sc.model.state_index(name)])) < 1e-3


def write_ros1_bag(path, sc):
    """One front antenna as geometry_msgs/PoseStamped (local m, heading in the orientation quaternion)."""
    base = 1_600_000_000 * 10**9
    with BagWriter(path, ros1=True) as w:
        cj = w.connection("/wheels", "sensor_msgs/msg/JointState")
        cp = w.connection("/gnss/pose", "geometry_msgs/msg/PoseStamped")
        for k in range(sc.K):
            ns = base + 20_000_000 * k
            w.write(cj, ns, w.joint_state(ns, ["l", "r"], np.zeros(2), [sc.U[k, 0], sc.U[k, 1]]))
        for k in fix_steps(sc):
            ns = base + 20_000_000 * k + int(round(DELTA * 1e9))
            X, Y, phi = sc.Z[k]
            fx, fy = X + 0.3 * math.cos(phi), Y + 0.3 * math.sin(phi)   # antenna 0.3 m ahead of the centre
            w.write(cp, ns, w.pose_stamped(ns, (fx, fy, 0.0), (0.0, 0.0, math.sin(phi / 2), math.cos(phi / 2))))


ROS1_VEHICLE = """
[vehicle]
model = "skid_steer"
wheel_radius = 0.15
track_width = 0.5
antenna_1 = [0.3, 0.0]

[noise]
antenna_std = 0.0002121320343559643
heading_std = 0.0008485281374238571

[sync]
alignment = "nearest"

[log]
format = "bag"

[signals.wheel_left]
topic = "/wheels"
field = "velocity[0]"
unit = "rad/s"

[signals.wheel_right]
topic = "/wheels"
field = "velocity[1]"
unit = "rad/s"

[signals.antenna_1]
topic = "/gnss/pose"
x = "pose.position.x"
y = "pose.position.y"
unit = "m"

[signals.heading]
topic = "/gnss/pose"
field = "pose.orientation"
unit = "quaternion"
"""


def test_ros1_bag_one_antenna_and_quaternion_heading(tmp_path):
    sc = scenario()
    bag = tmp_path / "run.bag"
    write_ros1_bag(bag, sc)
    veh = tmp_path / "ros1.toml"
    veh.write_text(ROS1_VEHICLE)
    r = estimate.estimate(bag, veh, estimators="ekf", out=tmp_path / "o", stream_out=None)
    # same measurements as the direct run (one antenna + heading give back the centre); R equal to 1e-16
    assert max_slip_diff(r["runs"]["ekf"], direct(sc, "ekf"), sc.model) < TOL_EXACT


def test_csv_one_antenna_compass_heading_on_its_own_clock(tmp_path):
    """One antenna 0.3 m ahead plus a compass heading (deg, clockwise from north) logged by another
    device at its own times: two heading samples 40 ms either side of each fix, whose linear
    interpolation at the fix is the scenario's heading, so the pose equals the direct run's."""
    sc = scenario()
    rows = []
    for k in range(sc.K):
        rows.append((Decimal(20 * k) / 1000, f"{20 * k},{float(sc.U[k, 0])!r},{float(sc.U[k, 1])!r},,,,,"))
    for k in fix_steps(sc):
        X, Y, phi = (float(v) for v in sc.Z[k])
        tau = Decimal(20 * k) / 1000 + Decimal("0.004")
        rows.append((tau, f",,,{tau},{X + 0.3 * math.cos(phi)!r},{Y + 0.3 * math.sin(phi)!r},,"))
        for dt, dh in ((Decimal("-0.04"), -0.01), (Decimal("0.04"), 0.01)):
            compass = math.degrees(math.pi / 2 - (phi + dh))
            rows.append((tau + dt + Decimal("1e-9"), f",,,,,,{tau + dt},{compass!r}"))
    rows.sort(key=lambda r: r[0])
    log = tmp_path / "one_antenna.csv"
    log.write_text("t_enc,wl,wr,t_gnss,x,y,t_imu,compass\n" + "".join(r + "\n" for _, r in rows))
    veh = tmp_path / "v.toml"
    veh.write_text('''
[vehicle]
model = "skid_steer"
wheel_radius = 0.15
track_width = 0.5
antenna_1 = [0.3, 0.0]
[noise]
antenna_std = 0.0002121320343559643
heading_std = 0.0008485281374238571
[sync]
alignment = "nearest"
[log]
format = "csv"
time_unit = "s"
[signals.wheel_left]
column = "wl"
unit = "rad/s"
time = "t_enc"
time_unit = "ms"
[signals.wheel_right]
column = "wr"
unit = "rad/s"
time = "t_enc"
time_unit = "ms"
[signals.antenna_1]
x = "x"
y = "y"
unit = "m"
time = "t_gnss"
[signals.heading]
column = "compass"
unit = "deg"
frame = "compass"
time = "t_imu"
''')
    r = estimate.estimate(log, veh, estimators="ekf", out=tmp_path / "o", stream_out=None)
    # heading: interpolated at 0.5 between samples 1.6e-3 rad apart (about 1e-16 rad of rounding)
    assert max_slip_diff(r["runs"]["ekf"], direct(sc, "ekf"), sc.model) < TOL_GEO
    assert any("signals.heading has other timestamps than antenna_1" in n for n in r["stream"].notes)


# -- recoverable problems are counted and reported ----------------------------------------------------

def test_recoverable_problems_are_counted_in_the_report(tmp_path):
    sc = scenario()
    log = tmp_path / "log.csv"
    write_csv_log(log, sc, nan_fix=(3, 7), drop_wheel=(100, 101), nan_wheel=(200,))
    veh = csv_vehicle(tmp_path / "veh.toml")
    out = tmp_path / "out"
    rc, stdout, err = run(log, "--vehicle", veh, "--estimators", "ekf", "--out", out)
    assert rc == 0, err
    rep = (out / "report.md").read_text()
    assert "GNSS pose samples rejected: NaN or no fix | 2" in rep
    assert "2 GNSS pose sample(s) with NaN (or no fix) rejected" in rep
    assert "1 wheel sample(s) with a NaN input dropped" in rep
    assert "2 wheel gap(s) longer than 1.5 sample periods" in rep      # dropped rows and the NaN row
    assert f"{log}:" in rep   # each note names its lines


# -- bad input: one line, exit 2, no output --------------------------------------------------------

def one_error(rc, err):
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("slipest: error: "), err
    return lines[0]


def line_of(text: str, needle: str) -> int:
    for n, ln in enumerate(text.splitlines(), 1):
        if needle in ln:
            return n
    raise AssertionError(needle)


@pytest.fixture
def good(tmp_path):
    sc = scenario("p001_gradual_cornering", duration=2.0)
    log = tmp_path / "log.csv"
    text = write_csv_log(log, sc, latlon=False, exact_at_step=True)
    veh = csv_vehicle(tmp_path / "veh.toml", latlon=False)
    return sc, log, text, veh


def replace_line(text, n, new):
    lines = text.splitlines(keepends=True)
    lines[n - 1] = new + "\n"
    return "".join(lines)


CSV_CASES = {
    # name: (edit of the CSV text, expected message parts: "{log}" and "{line}" substituted)
    "missing column": (lambda t: t.replace("wheel_r,", "wheel_x,", 1),
                       ["{log}:1: missing column 'wheel_r'", "signals.wheel_right.column"]),
    "not a number": (lambda t: replace_line(t, 10, "120,1O.3,10.4,,,,,,,,"),
                     ["{log}:10: column 'wheel_l': not a number: '1O.3'"]),
    "timestamp backwards": (lambda t: replace_line(t, 12, "120," + t.splitlines()[11].split(",", 1)[1]),
                            ["{log}:12: timestamp goes backwards in signals.wheel_left", "line 11"]),
    "duplicated timestamp": (lambda t: replace_line(t, 12, t.splitlines()[10].split(",", 1)[0] + ","
                                                    + t.splitlines()[11].split(",", 1)[1]),
                             ["{log}:12: duplicated timestamp in signals.wheel_left"]),
    "NaN timestamp": (lambda t: replace_line(t, 12, "nan," + t.splitlines()[11].split(",", 1)[1]),
                      ["{log}:12: column 't_enc': timestamp is nan", "not recoverable"]),
    "value without timestamp": (lambda t: replace_line(t, 12, "," + t.splitlines()[11].split(",", 1)[1]),
                                ["{log}:12: signals.wheel_left: a value without a timestamp"]),
    "truncated last line": (lambda t: t[: t.rstrip("\n").rfind(",")], ["{log}:{last}: truncated last line"]),
    "wrong field count": (lambda t: replace_line(t, 20, "380,10.3"),
                          ["{log}:20: expected 11 fields as in the header (line 1), got 2"]),
    "empty log": (lambda t: "", ["{log}: empty log"]),
    "header only": (lambda t: t.splitlines(keepends=True)[0], ["{log}:1: empty log: a header and no data rows"]),
    "NaN wheel speeds, long gap": (
        lambda t: "".join(ln.replace(ln.split(",")[1] + "," + ln.split(",")[2], "nan,nan", 1)
                          if 30 <= n <= 70 and ln.split(",")[1] else ln
                          for n, ln in enumerate(t.splitlines(keepends=True), 1)),
        ["exceeds max_wheel_gap = 0.5 s", "NaN sample(s) in between", "signals.wheel_left: gap of"]),
}


@pytest.mark.parametrize("case", list(CSV_CASES))
def test_bad_csv_one_line_exit_2_no_output(good, tmp_path, case):
    sc, log, text, veh = good
    edit, parts = CSV_CASES[case]
    new = edit(text)
    log.write_text(new)
    out = tmp_path / "out"
    msg = one_error(*run(log, "--vehicle", veh, "--estimators", "ekf", "--out", out)[::2])
    last = len(new.splitlines())
    for p in parts:
        assert p.format(log=log, last=last) in msg, msg
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".slipest-")]


def test_half_a_fix_is_an_error(good, tmp_path):
    sc, log, text, veh = good
    n = line_of(text, f"{GPS_CLOCK}.")   # the first GNSS row
    cells = text.splitlines()[n - 1].split(",")
    cells[5] = ""   # ant1_y empty, ant1_x given
    log.write_text(replace_line(text, n, ",".join(cells)))
    msg = one_error(*run(log, "--vehicle", veh, "--out", tmp_path / "out")[::2])
    assert f"{log}:{n}: signals.antenna_1: ant1_x given but ant1_y empty" in msg


VEHICLE_CASES = {
    "unknown unit": (lambda t: t.replace('column = "wheel_l"\nunit = "rad/s"', 'column = "wheel_l"\nunit = "rpms"'),
                     'unit = "rpms"', "[signals.wheel_left] unit: unknown unit 'rpms' for a wheel speed "
                                      "(known: rad/s, rpm, deg/s, rev/s)"),
    "typo in a key": (lambda t: t.replace('column = "wheel_r"\nunit', 'column = "wheel_r"\nunti'), "unti =",
                      "[signals.wheel_right] unti: unknown key 'unti'"),
    "unknown time unit": (lambda t: t.replace('time_unit = "ms"', 'time_unit = "msec"', 1), '"msec"',
                          "unknown time unit 'msec' (known: s, ms, us, ns)"),
    "position unit": (lambda t: t.replace('y = "ant1_y"\nunit = "m"', 'y = "ant1_y"\nunit = "deg"'), 'unit = "deg"',
                      "x/y are local metres: unit = \"m\", got 'deg'"),
    "unknown signal": (lambda t: t + '\n[signals.wheel_centre]\ncolumn = "x"\n', "[signals.wheel_centre]",
                       "unknown signal 'wheel_centre' for skid_steer"),
    "bag key in a CSV mapping": (lambda t: t.replace('column = "wheel_l"', 'topic = "/x"'), 'topic = "/x"',
                                 "'topic' is for bag logs, but [log] format = 'csv'"),
    "bad model": (lambda t: t.replace('model = "skid_steer"', 'model = "tank"'), 'model = "tank"',
                  "expected one of skid_steer, single_wheel, got 'tank'"),
    "malformed TOML": (lambda t: t.replace("track_width = 0.5", "track_width = "), "track_width =",
                       "malformed TOML: Invalid value"),
    "unknown table": (lambda t: t + "\n[filters]\nekf = true\n", "[filters]", "unknown table 'filters'"),
    # every number in its range, checked where it is read (the ranges: vehicle.RANGES and the estimators' own)
    "huge MHE horizon": (lambda t: t + "\n[mhe]\nhorizon = 100000000\n", "horizon =",
                         "[mhe] horizon: N: expected an integer from 1 to 500, got 100000000"),
    "SMO cut-off 0": (lambda t: t + "\n[smo]\ncutoff_hz = 0\n", "cutoff_hz =",
                      "[smo] cutoff_hz: cutoff_hz: must be finite and > 0, got 0"),
    "SMO profile": (lambda t: t + "\n[smo]\nprofile = \"tiny\"\n", "profile =",
                    "[smo] profile: expected one of 'full', 'lean', got 'tiny'"),
    "wheel radius in mm": (lambda t: t.replace("wheel_radius = 0.15", "wheel_radius = 150"), "wheel_radius =",
                           "[vehicle] wheel_radius: must be in (0, 10], got 150"),
    "antenna std too large": (lambda t: t.replace("antenna_std = 0.0003", "antenna_std = 1e9"), "antenna_std =",
                              "[noise] antenna_std: antenna_std: a std must be in [1e-09, 10000], got 1000000000.0"),
    "a zero measurement std": (lambda t: t.replace("antenna_std = 0.0003", "meas_std = [0.02, 0.0, 0.01]"),
                               "meas_std =", "[noise] meas_std: meas_std: a std must be in [1e-09, 10000], got 0.0"),
    "negative process std": (lambda t: t.replace("antenna_std = 0.0003", "antenna_std = 0.0003\n"
                                                 "process_std = [1e-3, 1e-3, 1e-3, 0.1, -0.1, 0.05]"),
                             "process_std =", "a std must be in [0, 10000], got -0.1"),
    "wheel gap in ms": (lambda t: t.replace('alignment = "interpolate"', 'alignment = "interpolate"\n'
                                                                          'max_wheel_gap = 500000'),
                        "max_wheel_gap =", "[sync] max_wheel_gap: must be in (0, 3600], got 500000"),
    "scale 1e300": (lambda t: t.replace('column = "wheel_l"', 'column = "wheel_l"\nscale = 1e300'), "scale =",
                    "[signals.wheel_left] scale: must be in [-1e+09, 1e+09], got 1e+300"),
    "SMO gain NaN": (lambda t: t + "\n[smo]\nLv = nan\n", "Lv =", "[smo] Lv: expected a number, got nan"),
    "SMO tune horizon 0": (lambda t: t + "\n[smo]\ntune_horizon = 0\n", "tune_horizon =",
                           "[smo] tune_horizon: must be in (0, 3600], got 0"),
    "MHE max_iter 0": (lambda t: t + "\n[mhe]\nmax_iter = 0\n", "max_iter =",
                       "[mhe] max_iter: max_iter: expected an integer from 1 to 1000, got 0"),
    "deeply nested TOML": (lambda t: t + "\n[smo]\nLv = " + "[" * 100_000 + "]" * 100_000 + "\n", None,
                           "malformed TOML: arrays or tables nested too deeply"),
}


@pytest.mark.parametrize("case", list(VEHICLE_CASES))
def test_bad_vehicle_file_names_its_line(good, tmp_path, case):
    sc, log, text, veh = good
    edit, needle, part = VEHICLE_CASES[case]
    new = edit(veh.read_text())
    veh.write_text(new)
    out = tmp_path / "out"
    msg = one_error(*run(log, "--vehicle", veh, "--out", out)[::2])
    where = f"{veh}:{line_of(new, needle)}:" if needle else f"{veh}:"
    assert msg.startswith(f"slipest: error: {where}"), msg
    assert part in msg, msg
    assert not out.exists()


def test_vehicle_file_with_a_byte_order_mark(good, tmp_path):
    sc, log, text, veh = good
    veh.write_bytes(b"\xef\xbb\xbf" + veh.read_bytes())
    rc, _, err = run(log, "--vehicle", veh, "--estimators", "ekf", "--out", tmp_path / "out")
    assert rc == 0, err
    # the line numbers of messages count as without it
    bad = veh.read_bytes().replace(b"wheel_radius = 0.15", b"wheel_radius = -1")
    veh.write_bytes(bad)
    msg = one_error(*run(log, "--vehicle", veh, "--out", tmp_path / "out2")[::2])
    assert f"{veh}:{line_of(bad.decode('utf-8-sig'), 'wheel_radius =')}: [vehicle] wheel_radius" in msg


def test_clocks_that_do_not_overlap(good, tmp_path):
    sc, log, text, veh = good
    veh.write_text(veh.read_text().replace(f"time_offset = {-GPS_CLOCK}.0", "time_offset = 0.0"))
    msg = one_error(*run(log, "--vehicle", veh, "--out", tmp_path / "out")[::2])
    assert "no wheel step has every measurement" in msg and "time_offset" in msg


def test_bag_errors(tmp_path):
    sc = scenario("p001_gradual_cornering", duration=1.0)
    veh = EXAMPLES / "skid_steer_ros2.toml"
    out = tmp_path / "out"
    # no matching topic
    bag = tmp_path / "nojoints"
    write_ros2_bag(bag, sc, skip_topics=("/joint_states",))
    msg = one_error(*run(bag, "--vehicle", veh, "--out", out)[::2])
    assert f"{bag}: no topic '/joint_states' for signals.wheel_left" in msg and "/gnss/rear/fix" in msg
    # the topic is there but has no messages
    bag = tmp_path / "nojointmessages"
    write_ros2_bag(bag, sc, empty_topics=("/joint_states",))
    msg = one_error(*run(bag, "--vehicle", veh, "--out", out)[::2])
    assert f"{bag}: topic /joint_states: no message for signals.wheel_left" in msg
    # header stamps going backwards: topic and message index
    bag = tmp_path / "backwards"
    write_ros2_bag(bag, sc, backwards_at=7)
    msg = one_error(*run(bag, "--vehicle", veh, "--out", out)[::2])
    assert f"{bag}: topic /joint_states message 7: timestamp goes backwards in signals.wheel_left" in msg
    # a joint name that is not in the message
    v2 = tmp_path / "v2.toml"
    v2.write_text(veh.read_text().replace('joint = "right_wheel_joint"', 'joint = "rear_right"'))
    bag = tmp_path / "ok"
    write_ros2_bag(bag, sc, exact_at_step=True)
    msg = one_error(*run(bag, "--vehicle", v2, "--out", out)[::2])
    assert f"{bag}: topic /joint_states message 0: signals.wheel_right: no joint 'rear_right'" in msg
    # a folder that is not a bag, and a CSV mapping used on a bag
    (tmp_path / "notabag").mkdir()
    msg = one_error(*run(tmp_path / "notabag", "--vehicle", veh, "--out", out)[::2])
    assert "not a ROS 2 bag (no metadata.yaml)" in msg
    msg = one_error(*run(bag, "--vehicle", EXAMPLES / "skid_steer_csv.toml", "--out", out)[::2])
    assert "is a bag, but" in msg and "format = 'csv'" in msg
    # an empty bag
    with BagWriter(tmp_path / "empty", ros1=False, storage="sqlite3") as w:
        w.connection("/joint_states", "sensor_msgs/msg/JointState")
    msg = one_error(*run(tmp_path / "empty", "--vehicle", veh, "--out", out)[::2])
    assert f"{tmp_path / 'empty'}: empty log: the bag has no messages" in msg
    # a ROS 1 bag cut in half (recording killed)
    good_bag = tmp_path / "whole.bag"
    write_ros1_bag(good_bag, sc)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(good_bag.read_bytes()[: good_bag.stat().st_size // 2])
    v1 = tmp_path / "ros1.toml"
    v1.write_text(ROS1_VEHICLE)
    msg = one_error(*run(cut, "--vehicle", v1, "--out", out)[::2])
    assert f"{cut}: cannot read the bag: " in msg
    assert not out.exists()


def test_a_bag_library_error_of_several_lines_is_one_line(tmp_path):
    # rosbags quotes the YAML parser's message (5 lines with a source excerpt) for a damaged metadata.yaml
    sc = scenario("p001_gradual_cornering", duration=1.0)
    bag = tmp_path / "bag"
    write_ros2_bag(bag, sc, exact_at_step=True)
    with open(bag / "metadata.yaml", "a") as f:
        f.write("  : - [\n")
    msg = one_error(*run(bag, "--vehicle", EXAMPLES / "skid_steer_ros2.toml", "--out", tmp_path / "out")[::2])
    assert f"{bag}: cannot read the bag: Could not load YAML" in msg and " / " in msg


def test_the_first_csv_error_stops_the_read(good, tmp_path):
    """The reader stops at the first bad line: from a pipe whose writer never closes it, the error of
    line 14 comes back without waiting for the rest (a reader holding the whole text would hang)."""
    import os
    import threading
    sc, log, text, veh = good
    lines = text.splitlines(keepends=True)
    lines[13] = "120,1O.3,10.4,,,,,,,,\n"
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    release = threading.Event()

    def writer():
        with open(fifo, "w") as f:
            f.write("".join(lines))      # the whole log ...
            f.flush()
            release.wait(30)             # ... and the pipe kept open: no end of file yet

    th = threading.Thread(target=writer, daemon=True)
    th.start()
    try:
        vehicle = logs.load_vehicle(veh)
        with pytest.raises(logs.LogError, match=f"{fifo}:14: column 'wheel_l': not a number: '1O.3'"):
            logs.read_log(fifo, vehicle)
        assert not release.is_set() and th.is_alive()     # the writer still holds the pipe open
    finally:
        release.set()
        th.join(5)


def test_series_hold_numbers_not_objects(good):
    sc, log, text, veh = good
    series, _ = logs.read_log(log, logs.load_vehicle(veh))
    for s in series.values():
        assert s.times.dtype == np.int64 and s.values.dtype == float and s.locs.numbers.dtype == np.int64
        assert s.locs[0] == f"{log}:{s.locs.numbers[0]}" and logs.ns_text(s.times[0]).count(".") == 1
    assert logs.ns_text(-1_500_000_001) == "-1.500000001" and logs.ns_text(20) == "0.000000020"


@pytest.mark.skipif(shutil.which("cmake") is None, reason="the C backend needs cmake and a C compiler")
def test_backend_c_runs_the_generated_c_and_reports_the_difference(good, tmp_path):
    sc, log, text, veh = good
    out = tmp_path / "out"
    rc, stdout, err = run(log, "--vehicle", veh, "--backend", "c", "--estimators", "ekf,ukf,smo", "--out", out)
    assert rc == 0, err
    report = (out / "report.md").read_text()
    assert "## Backend" in report and "in-process" in report
    rows = [ln.split("|") for ln in report.splitlines() if ln.startswith(("| ekf ", "| ukf ", "| smo "))]
    diffs = {r[1].strip(): float(r[2]) for r in rows if len(r) == 5}
    assert set(diffs) == {"ekf", "ukf", "smo"}
    # the C runtime calls the same generated step the Python runner evaluates through CasADi
    assert max(diffs.values()) <= 1e-9, diffs
    # and the C estimates are the ones written
    py = estimate.estimate(log, veh, estimators="ekf", out=tmp_path / "py", stream_out=None)["runs"]["ekf"]
    est_csv = np.genfromtxt(out / "estimates.csv", delimiter=",", names=True)
    np.testing.assert_allclose(est_csv["ekf_i_l"], py.x[:, 3], rtol=0, atol=1e-9)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="the C backend needs cmake and a C compiler")
def test_backend_c_runs_the_vehicle_of_the_file_not_the_default(good, tmp_path):
    """The vehicle's parameters are run-time inputs of the generated C: a wheel radius and track width
    other than the defaults give the same estimates in C as in Python (the C built for the defaults)."""
    sc, log, text, _ = good

    def other_vehicle(t):
        return t.replace("wheel_radius = 0.15 ", "wheel_radius = 0.165 ").replace("track_width = 0.5 ",
                                                                                 "track_width = 0.555 ")

    veh = csv_vehicle(tmp_path / "other.toml", latlon=False, edit=other_vehicle)
    assert "wheel_radius = 0.165" in veh.read_text()
    out = tmp_path / "out"
    rc, stdout, err = run(log, "--vehicle", veh, "--backend", "c", "--estimators", "ekf,ukf,smo", "--out", out)
    assert rc == 0, err
    report = (out / "report.md").read_text()
    rows = [ln.split("|") for ln in report.splitlines() if ln.startswith(("| ekf ", "| ukf ", "| smo "))]
    diffs = {r[1].strip(): float(r[2]) for r in rows if len(r) == 5}
    assert set(diffs) == {"ekf", "ukf", "smo"} and max(diffs.values()) <= 1e-9, diffs
    py = estimate.estimate(log, veh, estimators="ekf", out=tmp_path / "py", stream_out=None)["runs"]["ekf"]
    default = estimate.estimate(log, good[3], estimators="ekf", out=tmp_path / "d", stream_out=None)["runs"]["ekf"]
    est_csv = np.genfromtxt(out / "estimates.csv", delimiter=",", names=True)
    np.testing.assert_allclose(est_csv["ekf_i_l"], py.x[:, 3], rtol=0, atol=1e-9)
    # and that vehicle is not the default one: its slips differ clearly
    assert np.max(np.abs(py.x[:, 3] - default.x[:, 3])) > 1e-2


def test_backend_c_refuses_an_estimator_it_does_not_run(good, tmp_path):
    from slipest.codegen.runtime import C_ESTIMATORS

    sc, log, text, veh = good
    if "mhe" not in C_ESTIMATORS:  # the MHE runs in C when generated/ holds its C
        msg = one_error(*run(log, "--vehicle", veh, "--backend", "c", "--estimators", "ekf,mhe",
                             "--out", tmp_path / "out")[::2])
        assert "--backend c: mhe not in the C runtime yet" in msg
    msg = one_error(*run(log, "--vehicle", veh, "--estimators", "ekf,pf", "--out", tmp_path / "out")[::2])
    assert "unknown estimator 'pf'" in msg
    assert not (tmp_path / "out").exists()


def test_failure_midway_leaves_no_output(good, tmp_path, monkeypatch):
    sc, log, text, veh = good
    real = estimate.run_estimator

    def flaky(est, stream, progress=None):
        if est.name == "ukf":
            raise ValueError("ukf exploded")
        return real(est, stream, progress)

    monkeypatch.setattr(estimate, "run_estimator", flaky)
    msg = one_error(*run(log, "--vehicle", veh, "--estimators", "ekf,ukf", "--out", tmp_path / "out")[::2])
    assert "ukf exploded" in msg
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".slipest-")]


def test_command_line_exit_code(good, tmp_path):
    sc, log, text, veh = good
    log.write_text(text.replace("wheel_l,", "wheel_q,", 1))
    r = subprocess.run([sys.executable, "-m", "slipest", "estimate", str(log), "--vehicle", str(veh),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and f"{log}:1: missing column 'wheel_l'" in r.stderr
    assert not (tmp_path / "out").exists()


# -- pieces -----------------------------------------------------------------------------------------

def test_geodesy_round_trip():
    e, n, u = np.array([0.0, 12.3, -250.0]), np.array([0.0, -40.1, 310.0]), np.array([0.0, 0.0, 1.5])
    la, lo, h = logs.enu_to_geodetic(e, n, u, *ORIGIN)
    enu = logs.geodetic_to_enu(la, lo, h, *ORIGIN)
    assert np.allclose(enu, np.column_stack([e, n, u]), atol=1e-8)
    # 1e-5 deg of latitude is about 1.11 m
    enu = logs.geodetic_to_enu(ORIGIN[0] + 1e-5, ORIGIN[1], ORIGIN[2], *ORIGIN)
    assert abs(enu[1] - 1.1120) < 2e-3 and abs(enu[0]) < 1e-9


def test_interval_average_is_exact_for_count_speeds():
    ts = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    vs = np.array([1.0, 2.0, 3.0, 4.0, 5.0])        # v[j] over (ts[j-1], ts[j]]
    td = np.array([0.05, 0.15, 0.35])
    avg, cov = logs._interval_average(ts, vs, td)
    assert np.allclose(avg[1:], [(2.0 * 0.05 + 3.0 * 0.05) / 0.1, (3.0 * 0.05 + 4.0 * 0.1 + 5.0 * 0.05) / 0.2])


def test_examples_are_valid_vehicle_files():
    for p in sorted(EXAMPLES.glob("*.toml")):
        v = logs.load_vehicle(p)
        v.tuning.check(v.model())
