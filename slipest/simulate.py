"""`slipest simulate SCENARIO --out DIR`: a run of the vehicle simulator (:mod:`slipest.models.simulator`)
written as a log `slipest estimate` reads, with its vehicle file and its truth.

Outputs in ``DIR`` (written into a temporary sibling folder and moved into place when complete):

- the log: ``run.csv`` (``--format csv``: one merged CSV file, each sensor on its own time column),
  ``run.bag`` (``ros1``) or ``run_ros2/`` (``ros2``: a bag folder, MCAP storage); every stamp on the
  logger clock (:data:`~slipest.models.simulator.LOG_EPOCH` + the run's time), GNSS in lat/lon about
  :data:`ORIGIN` (x east, y north);
- ``vehicle.toml``: the vehicle file mapping the log's signals. The sensors it cannot declare yet (the
  gyro, the commanded wheel speeds; the encoder counts and the GNSS fix time too) are in the log and
  listed in it as comments, the TOML they would take ready to uncomment;
- ``truth.csv``: at every wheel-encoder sample (the estimator's steps) its stamp ``t_log`` and every true
  state of the simulator, the true slips (NaN where undefined: see the simulator's docstring), the
  gyro's bias and the terrain;
- ``report.md``: what was simulated (vehicle, sensors, terrains, streams) and the command that
  estimates from the log.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from slipest.logs.geodesy import enu_to_geodetic
from slipest.logs.writers import BagWriter, write_merged_csv
from slipest.models import simulator
from slipest.report import check_out_dir, markdown_table, write_outputs

FORMATS = ("csv", "ros1", "ros2")
#: The log's name in the output folder per format.
LOG_NAMES = {"csv": "run.csv", "ros1": "run.bag", "ros2": "run_ros2"}
#: lat, lon (deg), altitude (m) of the run's origin (x east, y north, on flat ground).
ORIGIN = (48.1, 11.5, 500.0)
#: ns from a message's header stamp to its record time in a bag (the recorder's delay).
RECORD_DELAY_NS = 1_000_000
JOINTS = ("left_wheel_joint", "right_wheel_joint")


def stamp_text(ms) -> str:
    """A stamp (ms since the run's start) on the logger clock in seconds, exactly."""
    ms = int(ms)
    return f"{simulator.LOG_EPOCH + ms // 1000}.{ms % 1000:03d}"


def stamp_ns(ms) -> int:
    return simulator.LOG_EPOCH * 1_000_000_000 + int(ms) * 1_000_000


def _g(v, digits=10) -> str:
    return f"{float(v):.{digits}g}"


def _geodetic(e, n):
    return enu_to_geodetic(e, n, np.zeros_like(e), *ORIGIN)


# -- logs -------------------------------------------------------------------------------------------

def write_skid_steer_csv(path, run):
    st = run.streams
    cols = ["t_wheel", "wheel_l", "wheel_r", "count_l", "count_r", "t_cmd", "cmd_l", "cmd_r", "t_gyro", "gyro_z",
            "t_gnss", "gnss_fix_time", "ant1_lat", "ant1_lon", "ant1_alt", "ant2_lat", "ant2_lon", "ant2_alt"]
    g = st["gnss"].columns
    if "vel_e" in g:
        cols += ["vel_e", "vel_n"]
    rows = []
    w = st["wheels"]
    for k, ms in enumerate(w.stamps):
        c = w.columns
        rows.append(((int(ms), 0), {"t_wheel": stamp_text(ms), "wheel_l": _g(c["w_l"][k]), "wheel_r": _g(c["w_r"][k]),
                                     "count_l": str(int(c["count_l"][k])), "count_r": str(int(c["count_r"][k]))}))
    cm = st["commands"]
    for k, ms in enumerate(cm.stamps):
        rows.append(((int(ms), 1), {"t_cmd": stamp_text(ms), "cmd_l": _g(cm.columns["cmd_l"][k]),
                                    "cmd_r": _g(cm.columns["cmd_r"][k])}))
    gy = st["gyro"]
    for k, ms in enumerate(gy.stamps):
        rows.append(((int(ms), 2), {"t_gyro": stamp_text(ms), "gyro_z": _g(gy.columns["gyro_z"][k], 6)}))
    la1, lo1, h1 = _geodetic(g["ant1_e"], g["ant1_n"])
    la2, lo2, h2 = _geodetic(g["ant2_e"], g["ant2_n"])
    for k, ms in enumerate(st["gnss"].stamps):
        cells = {"t_gnss": stamp_text(ms), "gnss_fix_time": stamp_text(g["fix_ms"][k]),
                 "ant1_lat": f"{la1[k]:.12f}", "ant1_lon": f"{lo1[k]:.12f}", "ant1_alt": f"{h1[k]:.4f}",
                 "ant2_lat": f"{la2[k]:.12f}", "ant2_lon": f"{lo2[k]:.12f}", "ant2_alt": f"{h2[k]:.4f}"}
        if "vel_e" in g:
            cells.update(vel_e=f"{g['vel_e'][k]:.7f}", vel_n=f"{g['vel_n'][k]:.7f}")
        rows.append(((int(ms), 3), cells))
    write_merged_csv(path, cols, rows)


def write_skid_steer_bag(path, run, ros1: bool):
    st = run.streams
    cpr = run.spec.sensors.encoder_cpr
    with BagWriter(path, ros1=ros1) as bag:
        msg = ("sensor_msgs/msg/JointState", "sensor_msgs/msg/NavSatFix", "geometry_msgs/msg/TwistStamped",
               "geometry_msgs/msg/Vector3Stamped")
        c_js = bag.connection("/joint_states", msg[0])
        c_cmd = bag.connection("/wheel_commands", msg[0])
        c_imu = bag.connection("/imu/angular_velocity", msg[3])
        c_rear = bag.connection("/gnss/rear/fix", msg[1])
        c_front = bag.connection("/gnss/front/fix", msg[1])
        g = st["gnss"].columns
        c_vel = bag.connection("/gnss/vel", msg[2]) if "vel_e" in g else None
        w = st["wheels"].columns
        for k, ms in enumerate(st["wheels"].stamps):
            ns = stamp_ns(ms)
            pos = np.array([w["count_l"][k], w["count_r"][k]]) * (2 * math.pi / cpr)
            bag.write(c_js, ns + RECORD_DELAY_NS, bag.joint_state(ns, JOINTS, pos, [w["w_l"][k], w["w_r"][k]]))
        cm = st["commands"].columns
        for k, ms in enumerate(st["commands"].stamps):
            ns = stamp_ns(ms)
            bag.write(c_cmd, ns + RECORD_DELAY_NS, bag.joint_state(ns, JOINTS, [], [cm["cmd_l"][k], cm["cmd_r"][k]]))
        for k, ms in enumerate(st["gyro"].stamps):
            ns = stamp_ns(ms)
            bag.write(c_imu, ns + RECORD_DELAY_NS, bag.vector3_stamped(ns, 0.0, 0.0, st["gyro"].columns["gyro_z"][k]))
        la1, lo1, h1 = _geodetic(g["ant1_e"], g["ant1_n"])
        la2, lo2, h2 = _geodetic(g["ant2_e"], g["ant2_n"])
        for k, ms in enumerate(st["gnss"].stamps):
            ns = stamp_ns(ms)
            bag.write(c_rear, ns + RECORD_DELAY_NS, bag.navsatfix(ns, la1[k], lo1[k], h1[k]))
            bag.write(c_front, ns + RECORD_DELAY_NS, bag.navsatfix(ns, la2[k], lo2[k], h2[k]))
            if c_vel is not None:
                bag.write(c_vel, ns + RECORD_DELAY_NS, bag.twist_stamped(ns, (g["vel_e"][k], g["vel_n"][k], 0.0),
                                                                         (0.0, 0.0, 0.0)))


def write_rig_csv(path, run):
    st = run.streams
    cols = ["t", "carriage_speed", "arm_heading", "wheel_angle", "wheel_speed", "wheel_count", "carriage_count",
            "t_pos", "carriage_x", "t_cmd", "cmd"]
    rows = []
    e = st["encoders"].columns
    for k, ms in enumerate(st["encoders"].stamps):
        rows.append(((int(ms), 0), {"t": stamp_text(ms), "carriage_speed": _g(e["carriage_speed"][k]),
                                     "arm_heading": "0", "wheel_angle": _g(e["wheel_angle"][k]),
                                     "wheel_speed": _g(e["wheel_speed"][k]), "wheel_count": str(int(e["wheel_count"][k])),
                                     "carriage_count": str(int(e["carriage_count"][k]))}))
    for k, ms in enumerate(st["commands"].stamps):
        rows.append(((int(ms), 1), {"t_cmd": stamp_text(ms), "cmd": _g(st["commands"].columns["cmd"][k])}))
    for k, ms in enumerate(st["position"].stamps):
        rows.append(((int(ms), 2), {"t_pos": stamp_text(ms), "carriage_x": f"{st['position'].columns['x'][k]:.6f}"}))
    write_merged_csv(path, cols, rows)


def write_rig_bag(path, run, ros1: bool):
    st = run.streams
    cpm = run.spec.sensors.carriage_counts_per_m
    with BagWriter(path, ros1=ros1) as bag:
        c_j = bag.connection("/rig/joints", "sensor_msgs/msg/JointState")
        c_p = bag.connection("/rig/position", "geometry_msgs/msg/PointStamped")
        c_c = bag.connection("/rig/wheel_command", "sensor_msgs/msg/JointState")
        e = st["encoders"].columns
        for k, ms in enumerate(st["encoders"].stamps):
            ns = stamp_ns(ms)
            bag.write(c_j, ns + RECORD_DELAY_NS, bag.joint_state(
                ns, ("carriage", "arm", "wheel"), [e["carriage_count"][k] / cpm, 0.0, e["wheel_angle"][k]],
                [e["carriage_speed"][k], 0.0, e["wheel_speed"][k]]))
        for k, ms in enumerate(st["position"].stamps):
            ns = stamp_ns(ms)
            bag.write(c_p, ns + RECORD_DELAY_NS, bag.point_stamped(ns, st["position"].columns["x"][k], 0.0, 0.0))
        for k, ms in enumerate(st["commands"].stamps):
            ns = stamp_ns(ms)
            bag.write(c_c, ns + RECORD_DELAY_NS, bag.joint_state(ns, ("wheel",), [], [st["commands"].columns["cmd"][k]]))


# -- vehicle file -----------------------------------------------------------------------------------

def _signal(name: str, comment: str = "", **keys) -> str:
    lines = [f"[signals.{name}]" + (f"   # {comment}" if comment else "")]
    for k, v in keys.items():
        if isinstance(v, float):
            lines.append(f"{k} = {v!r}")
        elif v is not None:
            lines.append(f'{k} = "{v}"')
    return "\n".join(lines)


def vehicle_text(run, fmt: str, argv: list[str], wheels: str = "encoder") -> str:
    sp, s = run.spec, run.spec.sensors
    csv = fmt == "csv"
    command = wheels == "command"
    lag = float(sp.vehicle.motor_lag)
    v = sp.vehicle
    head = [f"# Written by `slipest {' '.join(argv)}`: the simulator's {sp.name} run",
            f"# ({sp.description}), seed {run.seed}, noise {run.noise}, {run.duration:g} s.", ""]
    if sp.kind == "skid_steer":
        body = [
            "[vehicle]", 'model = "skid_steer"', f"wheel_radius = {v.radius:g}", f"track_width = {v.track:g}",
            f"antenna_1 = [{float(s.antenna_1[0])!r}, {float(s.antenna_1[1])!r}]   # m, body frame (x forward, y left): "
            "rear antenna",
            f"antenna_2 = [{float(s.antenna_2[0])!r}, {float(s.antenna_2[1])!r}]    # m: front antenna; it fixes at "
            f"{s.antenna_2_rate:g} Hz, its value repeated in the {s.gnss_rate:g} Hz records in between", "",
            "[noise]", f"antenna_std = {s.antenna_std:g}          # m per antenna and axis"
            + (f" (white); the log's GNSS errors also have a Gauss-Markov part of {s.gnss_markov_std:g} m, "
               f"{s.gnss_markov_tau:g} s" if run.noise == "gnss_markov" else ""),
            f"yaw_rate_std = {float(simulator.meas_std(run)[3])!r}    # rad/s: the gyro's noise and the encoders' "
            "quantisation seen as a yaw rate",
            *([f"velocity_std = {float(simulator.meas_std(run)[4])!r}    # m/s per axis: Doppler noise and the "
               "encoders' quantisation seen as a speed"] if s.doppler_std is not None else []), "",
            "[sync]",
            'alignment = "nearest"        # each fix as logged, at the step nearest its stamp (as the scenario of',
            "                             # `slipest compare` has it); GNSS stamps are "
            f"{s.gnss_latency * 1e3:g} +- {s.gnss_jitter * 1e3:g} ms after the fix:",
            "                             # the GNSS signals' time_offset (the receiver's nominal latency) puts them "
            "at the fix", "",
            "[log]", f'format = "{"csv" if csv else "bag"}"']
        if csv:
            body += ['time_unit = "s"              # every time column: the logger clock', ""]
            if command:
                body += [_signal("wheel_left", f"the commanded speed as sent, {s.command_rate:g} Hz, held between; "
                                 "the drive follows it with its lag", column="cmd_l", unit="rad/s", time="t_cmd",
                                 kind="command", lag_s=lag), "",
                         _signal("wheel_right", column="cmd_r", unit="rad/s", time="t_cmd", kind="command",
                                 lag_s=lag), ""]
            else:
                body += [_signal("wheel_left", f"encoder speed: count difference over each sample, "
                                 f"{s.encoder_rate:g} Hz", column="wheel_l", unit="rad/s", time="t_wheel"), "",
                         _signal("wheel_right", column="wheel_r", unit="rad/s", time="t_wheel"), ""]
            body += [
                     _signal("antenna_1", f"{s.gnss_rate:g} Hz", lat="ant1_lat", lon="ant1_lon", alt="ant1_alt",
                             unit="deg", time_offset=-s.gnss_latency, time="t_gnss"), "",
                     _signal("antenna_2", lat="ant2_lat", lon="ant2_lon", alt="ant2_alt", unit="deg",
                             time_offset=-s.gnss_latency, time="t_gnss")]
            if s.doppler_std is not None:
                body += ["", _signal("ground_speed", "GNSS Doppler velocity of antenna 1 (east, north): the "
                                     "estimators' v_e, v_n and the report's reference slip", x="vel_e", y="vel_n",
                                     unit="m/s", time="t_gnss", use="estimators",
                                     time_offset=-s.gnss_latency)]
            body += ["", _signal("yaw_rate", f"the gyro, {s.gyro_rate:g} Hz, with bias (a state) and noise",
                                 column="gyro_z", unit="rad/s", time="t_gyro")]
            later = [f"wheel_l, wheel_r (time t_wheel): the encoder speeds, rad/s, {s.encoder_rate:g} Hz" if command
                     else f"cmd_l, cmd_r (time t_cmd): the commanded wheel speeds, rad/s, {s.command_rate:g} Hz",
                     f"count_l, count_r (time t_wheel): the encoder counts ({s.encoder_cpr} per wheel revolution)",
                     "gnss_fix_time (time t_gnss): each fix's time of validity on the logger clock (its stamp minus "
                     "the latency)"]
        else:
            if command:
                body += ["",
                         _signal("wheel_left", f"the commanded speed as sent, {s.command_rate:g} Hz; the drive follows "
                                 "it with its lag", topic="/wheel_commands", field="velocity", joint=JOINTS[0],
                                 unit="rad/s", kind="command", lag_s=lag), "",
                         _signal("wheel_right", topic="/wheel_commands", field="velocity", joint=JOINTS[1],
                                 unit="rad/s", kind="command", lag_s=lag), ""]
            else:
                body += ["",
                         _signal("wheel_left", f"encoder speed: count difference over each sample, "
                                 f"{s.encoder_rate:g} Hz", topic="/joint_states", field="velocity", joint=JOINTS[0],
                                 unit="rad/s"), "",
                         _signal("wheel_right", topic="/joint_states", field="velocity", joint=JOINTS[1],
                                 unit="rad/s"), ""]
            body += [
                     _signal("antenna_1", f"{s.gnss_rate:g} Hz", topic="/gnss/rear/fix", lat="latitude",
                             lon="longitude", alt="altitude", unit="deg", time_offset=-s.gnss_latency), "",
                     _signal("antenna_2", topic="/gnss/front/fix", lat="latitude", lon="longitude",
                             alt="altitude", unit="deg", time_offset=-s.gnss_latency)]
            if s.doppler_std is not None:
                body += ["", _signal("ground_speed", "GNSS Doppler velocity of antenna 1 (east, north): the "
                                     "estimators' v_e, v_n and the report's reference slip", topic="/gnss/vel",
                                     x="twist.linear.x", y="twist.linear.y", unit="m/s", use="estimators",
                                     time_offset=-s.gnss_latency)]
            body += ["", _signal("yaw_rate", f"the gyro, {s.gyro_rate:g} Hz, with bias (a state) and noise",
                                 topic="/imu/angular_velocity", field="vector.z", unit="rad/s")]
            later = [f"/joint_states velocity: the encoder speeds, rad/s, {s.encoder_rate:g} Hz" if command else
                     f"/wheel_commands (sensor_msgs/JointState) velocity: the commanded wheel speeds, rad/s, "
                     f"{s.command_rate:g} Hz",
                     f"/joint_states position: the wheel angles from the encoder counts ({s.encoder_cpr} per revolution)"]
        body += ["", "# In the log but not mapped (the vehicle file cannot declare them yet, the estimators do not",
                 "# use them):"] + [f"#   {x}" for x in later]
    else:
        body = ["[vehicle]", 'model = "single_wheel"', f"wheel_radius = {v.radius:g}", "",
                "[noise]", f"position_std = {s.position_std:g}        # m, carriage position transducer",
                f"wheel_angle_std = {simulator.wheel_angle_std(s):.6g}   # rad: the wheel encoder's quantisation "
                f"({s.wheel_cpr} counts per revolution)", "",
                "[sync]", 'alignment = "nearest"        # as the scenario of `slipest compare` attaches the position; '
                f"its stamps are {s.position_latency * 1e3:g} ms late", "",
                "[log]", f'format = "{"csv" if csv else "bag"}"']
        if csv:
            body += ['time_unit = "s"', "",
                     _signal("speed", f"carriage encoder: count difference over each sample, {s.speed_rate:g} Hz",
                             column="carriage_speed", unit="m/s", time="t"), "",
                     _signal("heading", "the wheel plane: the rig's geometry", column="arm_heading", unit="rad",
                             time="t"), "",
                     _signal("position", f"carriage transducer, {s.position_rate:g} Hz", x="carriage_x", unit="m",
                             time="t_pos"), "",
                     _signal("wheel_angle", "wheel encoder", column="wheel_angle", unit="rad", time="t"), "",
                     _signal("wheel_speed", "wheel encoder speed: the report's reference slip",
                             column="wheel_speed", unit="rad/s", time="t")]
            body += ["", "# In the log but not mapped (not declarable yet): cmd (t_cmd), the commanded wheel speed "
                     f"({s.command_rate:g} Hz); wheel_count, carriage_count: the encoders' counts"]
        else:
            body += ["",
                     _signal("speed", f"carriage encoder speed, {s.speed_rate:g} Hz", topic="/rig/joints",
                             field="velocity", joint="carriage", unit="m/s"), "",
                     _signal("heading", "the wheel plane: the rig's geometry", topic="/rig/joints",
                             field="position", joint="arm", unit="rad"), "",
                     _signal("position", f"carriage transducer, {s.position_rate:g} Hz", topic="/rig/position",
                             x="point.x", unit="m"), "",
                     _signal("wheel_angle", "wheel encoder", topic="/rig/joints", field="position", joint="wheel",
                             unit="rad"), "",
                     _signal("wheel_speed", "wheel encoder speed: the report's reference slip", topic="/rig/joints",
                             field="velocity", joint="wheel", unit="rad/s")]
            body += ["", "# In the log but not mapped (not declarable yet): /rig/wheel_command, the commanded wheel "
                     f"speed ({s.command_rate:g} Hz)"]
    return "\n".join(head + body) + "\n"


# -- truth and report -------------------------------------------------------------------------------

def truth_steps(run) -> np.ndarray:
    return run.streams["wheels" if run.spec.kind == "skid_steer" else "encoders"].stamps


def write_truth(path, run):
    steps = truth_steps(run)
    cols = run.truth(steps)
    names = list(cols)
    lines = [",".join(["t_log"] + names)]
    for k, ms in enumerate(steps):
        cells = [stamp_text(ms)]
        for n in names:
            v = cols[n][k]
            cells.append(str(v) if n == "terrain" else ("nan" if not np.isfinite(v) else f"{float(v):.6g}"))
        lines.append(",".join(cells))
    Path(path).write_text("\n".join(lines) + "\n")


def report_text(run, fmt: str, argv: list[str]) -> str:
    sp = run.spec
    def rows(obj):
        return [[f.name, str(getattr(obj, f.name)), f.metadata.get("unit", "")] for f in dataclasses.fields(obj)]

    terr = []
    for start, name in sp.plan.segments:
        t = simulator.terrain(name)
        s_pk, mu_pk = t.peak()
        terr.append([f"{start:g}", name, t.kind, ", ".join(f"{c:g}" for c in t.c), f"{t.rolling:g}",
                     f"{mu_pk:.3f} at slip {s_pk:.3f}", t.source])
    streams = [[s.name, str(s.n), ", ".join(s.columns)] for s in run.streams.values()]
    truth_rows = len(truth_steps(run))
    return (f"# slipest simulate\n\nCommand: `slipest {' '.join(argv)}`\n\n"
            f"Scenario `{sp.name}` ({sp.kind}): {sp.description}. Seed {run.seed}, noise {run.noise}, "
            f"{run.duration:g} s.\n\n"
            f"Estimate from it, in this folder: `slipest estimate {LOG_NAMES[fmt]} --vehicle vehicle.toml`\n\n"
            f"Files: `{LOG_NAMES[fmt]}` (the log), `vehicle.toml`, `truth.csv` ({truth_rows} rows: the truth at every "
            f"wheel-encoder sample).\n\n"
            "## Vehicle\n\n" + markdown_table(["parameter", "value", "unit"], rows(sp.vehicle)) + "\n\n"
            "## Sensors\n\n" + markdown_table(["setting", "value", "unit"], rows(sp.sensors)) + "\n\n"
            "## Terrains along the distance travelled\n\n"
            + markdown_table(["from m", "terrain", "curve", "coefficients", "rolling", "peak mu", "source"], terr)
            + "\n\n## Streams\n\n" + markdown_table(["stream", "samples", "columns"], streams) + "\n")


# -- the command ------------------------------------------------------------------------------------

def simulate(scenario: str, out, fmt: str = "csv", seed: int = 0, duration: float | None = None,
             argv: list[str] | None = None, wheels: str = "encoder", noise: str = "gaussian") -> Path:
    """The whole command: simulate ``scenario`` and write the run to the folder ``out``; returns the log's path.
    ``wheels = "command"``: the vehicle file maps the commanded wheel speeds as the wheel signals; ``noise``:
    the simulator's sensor noise model (``gnss_markov``: GNSS errors correlated in time)."""
    if fmt not in FORMATS:
        raise ValueError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    if wheels not in simulator.WHEEL_SIGNALS:
        raise ValueError(f"--wheels: expected one of {', '.join(simulator.WHEEL_SIGNALS)}, got {wheels!r}")
    if wheels == "command" and simulator.spec(scenario).kind != "skid_steer":
        raise ValueError(f"--wheels command: {scenario} is the single-wheel rig, whose input is the carriage "
                         "speed (its wheel signals are the skid-steer's)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"--seed: expected an integer >= 0, got {seed!r}")
    simulator.spec(scenario)
    out = Path(out)
    check_out_dir(out.resolve())
    argv = argv or (["simulate", scenario, "--out", str(out), "--format", fmt, "--seed", str(seed)]
                    + (["--wheels", wheels] if wheels != "encoder" else [])
                    + (["--noise", noise] if noise != "gaussian" else []))
    run = simulator.simulate(scenario, seed=seed, duration=duration, noise=noise)
    skid = run.spec.kind == "skid_steer"
    if fmt == "csv":
        write_log = write_skid_steer_csv if skid else write_rig_csv
    else:
        bag = write_skid_steer_bag if skid else write_rig_bag
        write_log = lambda p, r: bag(p, r, ros1=fmt == "ros1")  # noqa: E731
    write_outputs(out, {
        LOG_NAMES[fmt]: lambda p: write_log(p, run),
        "vehicle.toml": lambda p: p.write_text(vehicle_text(run, fmt, argv, wheels)),
        "truth.csv": lambda p: write_truth(p, run),
        "report.md": lambda p: p.write_text(report_text(run, fmt, argv)),
    })
    return out / LOG_NAMES[fmt]
