"""Logs for `slipest estimate`: the vehicle file (TOML), log readers (CSV, ROS 1/2 bags) and the
resampling of the sensors' own rates and clocks into the estimator's sample stream.

Three stages, each raising :class:`LogError` (a ValueError: the CLI prints it as one line, exit 2)
with the place of the problem (``VEHICLE.toml:LINE``, ``LOG:LINE`` or ``LOG: topic T message I``):

1. :func:`load_vehicle` parses and checks the vehicle file (every key known, units known, the
   signals the model needs are mapped);
2. :func:`read_log` reads the mapped signals from a CSV file or a bag into :class:`Series` (SI
   units, seconds on the vehicle's common clock, one source location per sample);
3. :func:`build_stream` turns the series into a :class:`SampleStream` (``t, U, Z, mask`` for
   ``Estimator.step``), counting every recoverable problem it works around.

Sample stream (time convention of :mod:`slipest.models.model`): one step per wheel-encoder sample
(skid-steer: the ``wheel_left`` timestamps; single wheel: the ``speed`` timestamps); ``u[k]`` is the
reading at ``t[k]``, taken as the speed over ``(t[k-1], t[k]]`` (a count difference over the
interval). A signal on another clock or stream is resampled to the steps: a speed by its average over
each step interval (exact for count-difference speeds), an angle input (single-wheel heading) at the
interval's midpoint. Measurements (GNSS pose, single-wheel position and wheel angle) are attached to
the step nearest in time; with ``alignment = "interpolate"`` (default) the value is interpolated
linearly to the step time between the fix and its neighbour on the step's side (or extrapolated from
the other neighbour at the ends, by at most ``max_attach``), so the sub-period clock offset between
GNSS and encoders does not become a position error; ``"nearest"`` uses the fix as it is. Steps with
no fix are masked (mask 0).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import re
import tomllib
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from slipest.models import get_model, pose_from_antennas
from slipest.models.estimator import DEFAULT_TUNING, InputError, Tuning


class LogError(ValueError):
    """A problem with the log or the vehicle file, in one line that names where it is."""


# ------------------------------------------------------------------------------------------------
# Vocabulary
# ------------------------------------------------------------------------------------------------
#: Signals per model: name -> (kind, required).
MODEL_SIGNALS: dict[str, dict[str, tuple[str, bool]]] = {
    "skid_steer": {
        "wheel_left": ("wheel_speed", True),
        "wheel_right": ("wheel_speed", True),
        "antenna_1": ("position", True),
        "antenna_2": ("position", False),
        "heading": ("heading", False),
        "ground_speed": ("ground_speed", False),
        "yaw_rate": ("yaw_rate", False),
    },
    "single_wheel": {
        "speed": ("ground_speed", True),
        "heading": ("heading", True),
        "position": ("position", True),
        "wheel_angle": ("wheel_angle", True),
        "wheel_speed": ("wheel_speed", False),
    },
}
#: Units per kind of signal: name -> factor to SI (None: handled specially).
UNITS: dict[str, dict[str, float | None]] = {
    "wheel_speed": {"rad/s": 1.0, "rpm": 2 * math.pi / 60, "deg/s": math.pi / 180, "rev/s": 2 * math.pi},
    "ground_speed": {"m/s": 1.0, "km/h": 1 / 3.6},
    "yaw_rate": {"rad/s": 1.0, "deg/s": math.pi / 180},
    "heading": {"rad": 1.0, "deg": math.pi / 180, "quaternion": None},
    "wheel_angle": {"rad": 1.0, "deg": math.pi / 180, "rev": 2 * math.pi},
    "position": {"m": None, "deg": None},
}
TIME_UNITS = {"s": Decimal(1), "ms": Decimal("1e-3"), "us": Decimal("1e-6"), "ns": Decimal("1e-9")}
ESTIMATOR_NAMES = ("ekf", "ukf", "smo", "mhe")

TOP_KEYS = {"vehicle", "noise", "sync", "log", "signals", "smo", "mhe"}
VEHICLE_KEYS = {
    "skid_steer": {"model", "wheel_radius", "track_width", "min_wheel_speed", "antenna_1", "antenna_2"},
    "single_wheel": {"model", "wheel_radius", "min_speed"},
}
NOISE_KEYS = {"antenna_std", "heading_std", "position_std", "wheel_angle_std", "meas_std", "process_std",
              "init_std"}
SYNC_KEYS = {"alignment", "max_attach", "max_interp_span", "max_wheel_gap"}
LOG_KEYS = {"format", "time_unit", "delimiter"}
SIGNAL_KEYS_CSV = {"column", "x", "y", "lat", "lon", "alt", "time", "time_unit", "time_offset", "unit", "scale",
                   "frame"}
SIGNAL_KEYS_BAG = {"topic", "field", "joint", "x", "y", "lat", "lon", "alt", "stamp", "time_offset", "unit",
                   "scale", "frame"}
SMO_KEYS = {"skid_steer": {"Lv", "La", "Lw", "L2", "cutoff_hz"}, "single_wheel": {"L1", "L2", "L3", "cutoff_hz"}}
MHE_KEYS = {"horizon", "max_iter"}

#: The reference slip 1 - v / (r w) is only defined where the wheel's surface speed r |w| is at least this
#: (m/s): below it a small error of v becomes a large one of the slip (1 mm/s is 2 % here).
REFERENCE_MIN_SPEED = 0.05

SYNC_DEFAULTS = {"alignment": "interpolate", "max_attach": None, "max_interp_span": 0.25, "max_wheel_gap": 0.5}


# ------------------------------------------------------------------------------------------------
# Vehicle file
# ------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class SignalSpec:
    """One mapped signal: where its values and timestamps are, and their units."""

    name: str
    kind: str
    unit: str
    #: component -> CSV column or bag field path: "value" (scalar), "x"/"y" or "lat"/"lon"/"alt"
    components: dict[str, str]
    time_column: str | None = None      # CSV
    time_unit: str | None = None        # CSV
    topic: str | None = None            # bag
    joint: str | None = None            # bag, JointState arrays indexed by joint name
    stamp: str = "header"               # bag: "header" (message header stamp) or "bag" (record time)
    time_offset: Decimal = Decimal(0)   # s, added to this signal's timestamps
    scale: float = 1.0
    frame: str = "enu"                  # heading: "enu" (CCW from east) or "compass" (CW from north)

    @property
    def geodetic(self) -> bool:
        return "lat" in self.components


@dataclasses.dataclass
class Vehicle:
    """A checked vehicle file."""

    path: Path
    model_name: str
    params: dict            # model parameters for get_model
    log_format: str         # "csv" or "bag"
    signals: dict[str, SignalSpec]
    antennas: dict[str, tuple[float, float]]   # skid_steer: antenna_1 (and antenna_2) body positions
    tuning: Tuning
    sync: dict
    delimiter: str = ","
    smo: dict = dataclasses.field(default_factory=dict)
    mhe: dict = dataclasses.field(default_factory=dict)

    def model(self):
        return get_model(self.model_name, **self.params)

    def where(self, table: str, key: str | None = None) -> str:
        line = _toml_line(self.path, table, key)
        return f"{self.path}:{line}" if line else str(self.path)


def _toml_line(path: Path, table: str, key: str | None) -> int | None:
    """Best-effort line of ``key`` in ``[table]`` of a TOML file (for messages about values)."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return None
    current = ""
    header_line = None
    norm = lambda s: re.sub(r"\s+", "", s).replace('"', "").replace("'", "")  # noqa: E731
    for n, line in enumerate(lines, 1):
        m = re.match(r"^\s*\[\[?([^\]]+)\]\]?", line)
        if m:
            current = norm(m.group(1))
            if current == table and header_line is None:
                header_line = n
            continue
        if key is not None and current == table and re.match(rf"^\s*[\"']?{re.escape(key)}[\"']?\s*=", line):
            return n
    return header_line


def _fail(veh_path: Path, table: str, key: str | None, msg: str):
    line = _toml_line(veh_path, table, key)
    where = f"{veh_path}:{line}" if line else str(veh_path)
    name = f"[{table}]" + (f" {key}" if key else "")
    raise LogError(f"{where}: {name}: {msg}")


def _check_keys(path, table: str, d: dict, known: set[str], hint: str = ""):
    for k in d:
        if k not in known:
            _fail(path, table, k, f"unknown key {k!r} (known: {', '.join(sorted(known))}){hint}")


def _number(path, table, key, v, positive=False, nonneg=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(path, table, key, f"expected a number, got {v!r}")
    if positive and not v > 0:
        _fail(path, table, key, f"must be > 0, got {v!r}")
    if nonneg and not v >= 0:
        _fail(path, table, key, f"must be >= 0, got {v!r}")
    return float(v)


def _string(path, table, key, v) -> str:
    if not isinstance(v, str) or not v:
        _fail(path, table, key, f"expected a non-empty string, got {v!r}")
    return v


def _pair(path, table, key, v) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2):
        _fail(path, table, key, f"expected [x, y] in metres (x forward, y left), got {v!r}")
    return (_number(path, table, key, v[0]), _number(path, table, key, v[1]))


def _vector(path, table, key, v, n, positive=False) -> tuple[float, ...]:
    if not (isinstance(v, list) and len(v) == n):
        _fail(path, table, key, f"expected a list of {n} numbers, got {v!r}")
    return tuple(_number(path, table, key, x, positive=positive, nonneg=True) for x in v)


def load_vehicle(path) -> Vehicle:
    """Parse and check a vehicle file; every problem is a LogError naming its line."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise LogError(f"{path}: cannot read the vehicle file: {e.strerror or e}") from None
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise LogError(f"{path}: not UTF-8 text (byte {e.start})") from None
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            raise LogError(f"{path}:{m.group(1)}:{m.group(2)}: malformed TOML: "
                           f"{msg[:m.start()].strip()}") from None
        raise LogError(f"{path}: malformed TOML: {msg}") from None

    for k in doc:
        if k not in TOP_KEYS:
            _fail(path, k, None, f"unknown table {k!r} (known: {', '.join(sorted(TOP_KEYS))})")
    for k in TOP_KEYS & set(doc):
        if not isinstance(doc[k], dict):
            _fail(path, k, None, "expected a table")
    veh = doc.get("vehicle")
    if veh is None:
        raise LogError(f"{path}: missing table [vehicle] (with model = \"skid_steer\" or \"single_wheel\")")
    model_name = veh.get("model")
    if model_name not in MODEL_SIGNALS:
        _fail(path, "vehicle", "model", f"expected one of {', '.join(MODEL_SIGNALS)}, got {model_name!r}")
    _check_keys(path, "vehicle", veh, VEHICLE_KEYS[model_name])
    if "wheel_radius" not in veh:
        _fail(path, "vehicle", None, "missing key 'wheel_radius' (m)")
    params = {"r": _number(path, "vehicle", "wheel_radius", veh["wheel_radius"], positive=True)}
    antennas: dict[str, tuple[float, float]] = {}
    if model_name == "skid_steer":
        if "track_width" not in veh:
            _fail(path, "vehicle", None, "missing key 'track_width' (m, between the left and right wheels)")
        params["b"] = _number(path, "vehicle", "track_width", veh["track_width"], positive=True)
        if "min_wheel_speed" in veh:
            params["min_wheel_speed"] = _number(path, "vehicle", "min_wheel_speed", veh["min_wheel_speed"], nonneg=True)
        if "antenna_1" not in veh:
            _fail(path, "vehicle", None, "missing key 'antenna_1' (body position [x, y] m of the first GNSS antenna)")
        for a in ("antenna_1", "antenna_2"):
            if a in veh:
                antennas[a] = _pair(path, "vehicle", a, veh[a])
        if len(antennas) == 2 and np.allclose(antennas["antenna_1"], antennas["antenna_2"]):
            _fail(path, "vehicle", "antenna_2", "the two antennas must be mounted at different body positions")
    else:
        if "min_speed" in veh:
            params["min_speed"] = _number(path, "vehicle", "min_speed", veh["min_speed"], nonneg=True)

    # -- log ------------------------------------------------------------------------------------
    log = doc.get("log", {})
    _check_keys(path, "log", log, LOG_KEYS)
    fmt = log.get("format")
    if fmt not in ("csv", "bag"):
        _fail(path, "log", "format" if "format" in log else None,
              f"format: expected \"csv\" or \"bag\" (ROS 1 .bag, ROS 2 folder/.mcap/.db3), got {fmt!r}")
    default_tu = log.get("time_unit")
    if default_tu is not None:
        if fmt != "csv":
            _fail(path, "log", "time_unit", "time_unit is for CSV logs (bag stamps are in ns)")
        if default_tu not in TIME_UNITS:
            _fail(path, "log", "time_unit", f"unknown time unit {default_tu!r} (known: {', '.join(TIME_UNITS)})")
    delimiter = log.get("delimiter", ",")
    if fmt == "bag" and "delimiter" in log:
        _fail(path, "log", "delimiter", "delimiter is for CSV logs")
    if not (isinstance(delimiter, str) and len(delimiter) == 1):
        _fail(path, "log", "delimiter", f"expected one character, got {delimiter!r}")

    # -- signals --------------------------------------------------------------------------------
    sigs = doc.get("signals", {})
    wanted = MODEL_SIGNALS[model_name]
    signals: dict[str, SignalSpec] = {}
    for name, spec in sigs.items():
        if name not in wanted:
            _fail(path, f"signals.{name}", None,
                  f"unknown signal {name!r} for {model_name} (known: {', '.join(wanted)})")
        if not isinstance(spec, dict):
            _fail(path, "signals", name, "expected a table")
        signals[name] = _signal(path, name, wanted[name][0], spec, fmt, default_tu, model_name)
    for name, (_, required) in wanted.items():
        if required and name not in signals:
            _fail(path, "signals", None, f"missing signal [signals.{name}] (required by {model_name})")
    if model_name == "skid_steer":
        if "antenna_2" in antennas and "antenna_2" not in signals:
            _fail(path, "signals", None, "[vehicle] antenna_2 is set but [signals.antenna_2] is not mapped")
        if "antenna_2" in signals and "antenna_2" not in antennas:
            _fail(path, "signals.antenna_2", None, "mapped but [vehicle] antenna_2 (its body position) is not set")
        if "antenna_2" in signals and "heading" in signals:
            _fail(path, "signals.heading", None,
                  "the heading comes from the two antennas; map either antenna_2 or heading, not both")
        if "antenna_2" not in signals and "heading" not in signals:
            _fail(path, "signals", None, "one antenna needs a heading source: map [signals.heading] or antenna_2")
        for a in ("antenna_1", "antenna_2"):
            if a in signals and not signals[a].geodetic and "y" not in signals[a].components:
                _fail(path, f"signals.{a}", None, "a GNSS antenna needs both x and y (or lat and lon)")
    geo = [s.name for s in signals.values() if s.kind == "position" and s.geodetic]
    loc = [s.name for s in signals.values() if s.kind == "position" and not s.geodetic]
    if geo and loc:
        _fail(path, f"signals.{loc[0]}", None,
              f"mixes local metres with lat/lon ({', '.join(geo)}): use one kind for every position")

    # -- noise / tuning -------------------------------------------------------------------------
    tuning = _tuning(path, doc.get("noise", {}), model_name, signals, antennas)

    # -- sync -----------------------------------------------------------------------------------
    sync_in = doc.get("sync", {})
    _check_keys(path, "sync", sync_in, SYNC_KEYS)
    sync = dict(SYNC_DEFAULTS)
    if "alignment" in sync_in:
        if sync_in["alignment"] not in ("interpolate", "nearest"):
            _fail(path, "sync", "alignment", f"expected \"interpolate\" or \"nearest\", got {sync_in['alignment']!r}")
        sync["alignment"] = sync_in["alignment"]
    for k in ("max_attach", "max_interp_span", "max_wheel_gap"):
        if k in sync_in:
            sync[k] = _number(path, "sync", k, sync_in[k], positive=True)

    # -- estimator options ----------------------------------------------------------------------
    smo = doc.get("smo", {})
    _check_keys(path, "smo", smo, SMO_KEYS[model_name])
    for k, v in smo.items():
        _number(path, "smo", k, v, nonneg=True)
    mhe = doc.get("mhe", {})
    _check_keys(path, "mhe", mhe, MHE_KEYS)
    for k, v in mhe.items():
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            _fail(path, "mhe", k, f"expected an integer >= 1, got {v!r}")
    try:
        get_model(model_name, **params)
    except ValueError as e:
        _fail(path, "vehicle", None, str(e))
    return Vehicle(path, model_name, params, fmt, signals, antennas, tuning, sync, delimiter, dict(smo), dict(mhe))


def _signal(path, name, kind, spec, fmt, default_tu, model_name) -> SignalSpec:
    table = f"signals.{name}"
    known = SIGNAL_KEYS_CSV if fmt == "csv" else SIGNAL_KEYS_BAG
    other = SIGNAL_KEYS_BAG - SIGNAL_KEYS_CSV if fmt == "csv" else SIGNAL_KEYS_CSV - SIGNAL_KEYS_BAG
    for k in spec:
        if k in other:
            _fail(path, table, k, f"{k!r} is for {'bag' if fmt == 'csv' else 'CSV'} logs, but [log] format = {fmt!r}")
    _check_keys(path, table, spec, known)
    for k, v in spec.items():
        if k in ("column", "field", "x", "y", "lat", "lon", "alt", "time", "topic", "joint", "unit", "stamp",
                 "frame", "time_unit"):
            _string(path, table, k, v)
    if "unit" not in spec:
        _fail(path, table, None, f"missing key 'unit' (one of {', '.join(UNITS[kind])})")
    unit = spec["unit"]
    if unit not in UNITS[kind]:
        _fail(path, table, "unit", f"unknown unit {unit!r} for a {kind.replace('_', ' ')} "
                                   f"(known: {', '.join(UNITS[kind])})")
    scalar_key = "column" if fmt == "csv" else "field"
    comps: dict[str, str] = {}
    if kind == "position":
        local = [k for k in ("x", "y") if k in spec]
        geo = [k for k in ("lat", "lon", "alt") if k in spec]
        if scalar_key in spec:
            _fail(path, table, scalar_key, f"a position maps x/y (unit \"m\") or lat/lon (unit \"deg\"), not {scalar_key}")
        if local and geo:
            _fail(path, table, geo[0], "give x/y (local metres) or lat/lon (degrees), not both")
        if geo:
            if unit != "deg":
                _fail(path, table, "unit", f"lat/lon are in degrees: unit = \"deg\", got {unit!r}")
            for k in ("lat", "lon"):
                if k not in spec:
                    _fail(path, table, None, f"missing key {k!r} (lat and lon both needed)")
            comps = {k: spec[k] for k in geo}
        else:
            if unit != "m":
                _fail(path, table, "unit", f"x/y are local metres: unit = \"m\", got {unit!r}")
            if "x" not in spec:
                _fail(path, table, None, "missing key 'x' (or lat/lon)")
            if "y" not in spec and model_name != "single_wheel":
                _fail(path, table, None, "missing key 'y'")
            comps = {k: spec[k] for k in local}
    elif kind == "ground_speed" and ("x" in spec or "y" in spec):
        if scalar_key in spec:
            _fail(path, table, scalar_key, f"give {scalar_key} (a speed) or x/y (velocity components), not both")
        for k in ("x", "y"):
            if k not in spec:
                _fail(path, table, None, f"missing key {k!r} (velocity components x and y)")
        comps = {"x": spec["x"], "y": spec["y"]}
    else:
        for k in ("x", "y", "lat", "lon", "alt"):
            if k in spec:
                _fail(path, table, k, f"{k!r} is for positions (and ground_speed components); use {scalar_key}")
        if scalar_key not in spec:
            _fail(path, table, None, f"missing key {scalar_key!r}")
        comps = {"value": spec[scalar_key]}
    if "frame" in spec:
        if kind != "heading":
            _fail(path, table, "frame", "frame is for the heading signal")
        if spec["frame"] not in ("enu", "compass"):
            _fail(path, table, "frame", f"expected \"enu\" (counter-clockwise from east) or \"compass\" "
                                        f"(clockwise from north), got {spec['frame']!r}")
    scale = 1.0
    if "scale" in spec:
        if kind not in ("wheel_speed", "ground_speed", "wheel_angle", "yaw_rate"):
            _fail(path, table, "scale", "scale is for speeds and the wheel angle")
        scale = _number(path, table, "scale", spec["scale"])
        if scale == 0:
            _fail(path, table, "scale", "must not be 0")
    offset = Decimal(0)
    if "time_offset" in spec:
        offset = Decimal(repr(_number(path, table, "time_offset", spec["time_offset"])))
    s = SignalSpec(name=name, kind=kind, unit=unit, components=comps, time_offset=offset, scale=scale,
                   frame=spec.get("frame", "enu"))
    if fmt == "csv":
        if unit == "quaternion":
            _fail(path, table, "unit", "a quaternion heading needs a bag message field; a CSV heading is rad or deg")
        if "time" not in spec:
            _fail(path, table, None, "missing key 'time' (the column of this signal's timestamps)")
        s.time_column = spec["time"]
        tu = spec.get("time_unit", default_tu)
        if tu is None:
            _fail(path, table, None, "missing key 'time_unit' (s, ms, us, ns; or [log] time_unit for all signals)")
        if tu not in TIME_UNITS:
            _fail(path, table, "time_unit", f"unknown time unit {tu!r} (known: {', '.join(TIME_UNITS)})")
        s.time_unit = tu
    else:
        if "topic" not in spec:
            _fail(path, table, None, "missing key 'topic'")
        s.topic = spec["topic"]
        s.joint = spec.get("joint")
        st = spec.get("stamp", "header")
        if st not in ("header", "bag"):
            _fail(path, table, "stamp", f"expected \"header\" (message header stamp) or \"bag\" (record time), got {st!r}")
        s.stamp = st
    return s


def _tuning(path, noise: dict, model_name: str, signals, antennas) -> Tuning:
    _check_keys(path, "noise", noise, NOISE_KEYS)
    base = DEFAULT_TUNING[model_name]
    nx, nz = len(base.process_std), len(base.meas_std)
    vals = {}
    for k in ("antenna_std", "heading_std", "position_std", "wheel_angle_std"):
        if k in noise:
            vals[k] = _number(path, "noise", k, noise[k], positive=True)
    if "meas_std" in noise:
        meas = _vector(path, "noise", "meas_std", noise["meas_std"], nz, positive=True)
        if any(v <= 0 for v in meas):
            _fail(path, "noise", "meas_std", "values must be > 0")
    elif model_name == "skid_steer":
        if "antenna_std" not in vals:
            _fail(path, "noise", None, "missing key 'antenna_std' (m per antenna and axis) or 'meas_std'")
        s = vals["antenna_std"]
        if "antenna_2" in antennas:
            L = math.dist(antennas["antenna_1"], antennas["antenna_2"])
            # as slipest.models.scenarios: centre averages two antennas, heading = baseline error / L
            meas = (s / math.sqrt(2), s / math.sqrt(2), math.sqrt(2) * s / L)
        else:
            if "heading_std" not in vals:
                _fail(path, "noise", None, "missing key 'heading_std' (rad; one antenna with a heading signal)")
            meas = (s, s, vals["heading_std"])
    else:
        for k in ("position_std", "wheel_angle_std"):
            if k not in vals:
                _fail(path, "noise", None, f"missing key {k!r} (or 'meas_std')")
        meas = (vals["position_std"], vals["position_std"], vals["wheel_angle_std"])
    proc = _vector(path, "noise", "process_std", noise["process_std"], nx) if "process_std" in noise else base.process_std
    init = _vector(path, "noise", "init_std", noise["init_std"], nx) if "init_std" in noise else base.init_std
    return Tuning(tuple(proc), tuple(meas), tuple(init))


# ------------------------------------------------------------------------------------------------
# Series and readers
# ------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Series:
    """One signal's samples: times (Decimal s on the common clock), values (n, c) in SI, locations.

    ``values`` columns follow ``spec.components`` (lat/lon in degrees, converted later); a sample with
    a non-finite value is kept here (NaN) and dealt with by :func:`build_stream`.
    """

    spec: SignalSpec
    times: list            # Decimal seconds (time_offset applied)
    values: np.ndarray     # (n, c)
    locs: list             # per sample: its place in the log, e.g. "log.csv:17" or "bag: topic /x message 3"
    t: np.ndarray | None = None   # float seconds relative to the stream's reference (set by build_stream)

    @property
    def n(self) -> int:
        return len(self.times)


def log_kind(path: Path) -> str:
    """"csv" or "bag" from the path: a .bag/.mcap/.db3 file or a folder is a bag, anything else CSV."""
    if path.is_dir() or path.suffix in (".bag", ".mcap", ".db3"):
        return "bag"
    return "csv"


def read_log(path, vehicle: Vehicle) -> tuple[dict[str, Series], list[str]]:
    """Read every mapped signal of ``vehicle`` from the log at ``path`` (CSV file or bag).

    Returns the series by signal name and notes on what was accepted with a remark.
    """
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such log file or bag folder")
    kind = log_kind(path)
    if kind != vehicle.log_format:
        what = "a bag" if kind == "bag" else "a CSV file"
        raise LogError(f"{path}: is {what}, but {vehicle.where('log', 'format')}: maps "
                       f"{'bag topics' if vehicle.log_format == 'bag' else 'CSV columns'} (format = {vehicle.log_format!r})")
    notes: list[str] = []
    series = read_csv(path, vehicle, notes) if kind == "csv" else read_bag(path, vehicle)
    for s in series.values():
        _check_monotonic(s)
    return series, notes


def _check_monotonic(s: Series):
    for i in range(1, s.n):
        if s.times[i] <= s.times[i - 1]:
            what = "duplicated timestamp" if s.times[i] == s.times[i - 1] else "timestamp goes backwards"
            before = "as" if s.times[i] == s.times[i - 1] else f"after {s.times[i - 1]} s"
            raise LogError(f"{s.locs[i]}: {what} in signals.{s.spec.name} ({s.times[i]} s, {before} at "
                           f"{_short(s.locs[i - 1])})")


def _short(loc: str) -> str:
    """'log.csv:17' -> 'line 17'; 'bag: topic /x message 3' -> 'message 3'."""
    m = re.search(r":(\d+)$", loc)
    if m:
        return f"line {m.group(1)}"
    m = re.search(r"(message \d+)$", loc)
    return m.group(1) if m else loc


def _float_cell(cell: str):
    """A numeric cell: float, or raises ValueError. 'nan'/'NaN' give NaN (a sample without a value)."""
    return float(cell)


def read_csv(path: Path, vehicle: Vehicle, notes: list[str]) -> dict[str, Series]:
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    if not raw.strip():
        raise LogError(f"{path}: empty log ({'0 bytes' if not raw else 'only blank lines'})")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise LogError(f"{path}: not UTF-8 text (byte {e.start})") from None
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=vehicle.delimiter)
    rows: list[tuple[int, list[str]]] = []
    try:
        for row in reader:
            rows.append((reader.line_num, row))
    except csv.Error as e:
        raise LogError(f"{path}:{reader.line_num}: unreadable CSV: {e}") from None
    rows = [(n, r) for n, r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise LogError(f"{path}: empty log")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    ncol = len(header)
    seen = {}
    for j, h in enumerate(header):
        if h in seen:
            raise LogError(f"{path}:{header_line}: duplicated column name {h!r} (columns {seen[h] + 1} and {j + 1})")
        seen[h] = j
    data = rows[1:]
    if not data:
        raise LogError(f"{path}:{header_line}: empty log: a header and no data rows")
    last_line, last = data[-1]
    if not text.endswith(("\n", "\r")) and len(last) < ncol:
        raise LogError(f"{path}:{last_line}: truncated last line: {len(last)} of {ncol} fields and no line end "
                       f"(the log was cut while being written?)")
    for n, r in data:
        if len(r) != ncol:
            raise LogError(f"{path}:{n}: expected {ncol} fields as in the header (line {header_line}), got {len(r)}")
    if not text.endswith(("\n", "\r")):
        notes.append(f"{path}:{last_line}: the last line has no line end; all {ncol} fields are present, "
                     f"so it was read (its last value may be cut if the write was interrupted)")

    out: dict[str, Series] = {}
    for name, spec in vehicle.signals.items():
        cols = {}
        for comp, col in list(spec.components.items()) + [("time", spec.time_column)]:
            if col not in seen:
                key = "time" if comp == "time" else ("column" if comp == "value" else comp)
                raise LogError(f"{path}:{header_line}: missing column {col!r} (signals.{name}.{key} in "
                               f"{vehicle.where('signals.' + name, key)}); columns: {', '.join(header)}")
            cols[comp] = seen[col]
        tcol = cols.pop("time")
        factor = TIME_UNITS[spec.time_unit]
        comp_names = list(spec.components)
        times, vals, locs = [], [], []
        for n, r in data:
            cells = [r[cols[c]].strip() for c in comp_names]
            tcell = r[tcol].strip()
            present = [c != "" for c in cells]
            if not any(present):
                continue          # this row carries no sample of this signal
            if not all(present):
                miss = [spec.components[c] for c, p in zip(comp_names, present) if not p]
                has = [spec.components[c] for c, p in zip(comp_names, present) if p]
                raise LogError(f"{path}:{n}: signals.{name}: {', '.join(has)} given but {', '.join(miss)} empty")
            if tcell == "":
                raise LogError(f"{path}:{n}: signals.{name}: a value without a timestamp (column "
                               f"{spec.time_column!r} is empty)")
            try:
                tv = Decimal(tcell)
            except InvalidOperation:
                raise LogError(f"{path}:{n}: column {spec.time_column!r}: timestamp is not a number: {tcell!r}") from None
            if not tv.is_finite():
                raise LogError(f"{path}:{n}: column {spec.time_column!r}: timestamp is {tcell} (a sample cannot be "
                               f"placed in time; not recoverable)")
            v = []
            for c, cell in zip(comp_names, cells):
                try:
                    v.append(_float_cell(cell))
                except ValueError:
                    raise LogError(f"{path}:{n}: column {spec.components[c]!r}: not a number: {cell!r}") from None
            times.append(tv * factor + spec.time_offset)
            vals.append(v)
            locs.append(f"{path}:{n}")
        if not times:
            raise LogError(f"{path}: signals.{name}: no sample (columns {', '.join(spec.components.values())} "
                           f"are empty on every line)")
        out[name] = Series(spec, times, np.array(vals, dtype=float), locs)
    return out


def _resolve(obj, path: str):
    """Field path like 'pose.position.x' or 'velocity[0]' on a deserialised message."""
    cur = obj
    for part in path.split("."):
        m = re.fullmatch(r"([A-Za-z_]\w*)((?:\[\d+\])*)", part)
        if not m:
            raise KeyError(f"bad field path {path!r}")
        name, idx = m.group(1), m.group(2)
        if not hasattr(cur, name):
            fields = [f for f in getattr(cur, "__dataclass_fields__", {}) if not f.startswith("_")]
            raise KeyError(f"no field {name!r} in {getattr(cur, '__msgtype__', type(cur).__name__)} "
                           f"(fields: {', '.join(fields)})")
        cur = getattr(cur, name)
        for i in re.findall(r"\[(\d+)\]", idx):
            i = int(i)
            if i >= len(cur):
                raise IndexError(f"{name}[{i}]: the message has only {len(cur)} entries")
            cur = cur[i]
    return cur


def _quat_yaw(q) -> float:
    try:
        x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    except AttributeError:
        raise KeyError("unit \"quaternion\": the field must be a quaternion (x, y, z, w), e.g. pose.orientation") from None
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def read_bag(path: Path, vehicle: Vehicle) -> dict[str, Series]:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as e:  # pragma: no cover - a dependency of slipest
        raise LogError(f"reading bags needs the 'rosbags' package: {e}") from None
    if path.is_dir() and not (path / "metadata.yaml").exists():
        raise LogError(f"{path}: a folder but not a ROS 2 bag (no metadata.yaml)")
    ros1 = path.suffix == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([path], default_typestore=store)
        reader.open()
    except Exception as e:  # AnyReaderError and the several kinds rosbags raises for damaged files
        raise LogError(f"{path}: cannot read the bag: {e}") from None
    try:
        return _read_bag_open(path, vehicle, reader)
    finally:
        try:
            reader.close()
        except Exception:
            pass


def _read_bag_open(path: Path, vehicle: Vehicle, reader) -> dict[str, Series]:
    topics: dict[str, str] = {}
    for c in reader.connections:
        topics.setdefault(c.topic, c.msgtype)
    if not topics or sum(c.msgcount for c in reader.connections) == 0:
        raise LogError(f"{path}: empty log: the bag has no messages")
    listing = ", ".join(f"{t} ({m})" for t, m in sorted(topics.items()))
    by_topic: dict[str, list[SignalSpec]] = {}
    for name, spec in vehicle.signals.items():
        if spec.topic not in topics:
            raise LogError(f"{path}: no topic {spec.topic!r} for signals.{name} "
                           f"({vehicle.where('signals.' + name, 'topic')}); topics in the bag: {listing}")
        by_topic.setdefault(spec.topic, []).append(spec)
    conns = [c for c in reader.connections if c.topic in by_topic]
    acc = {name: ([], [], []) for name in vehicle.signals}
    index = {t: -1 for t in by_topic}
    try:
        for conn, stamp_ns, rawdata in reader.messages(connections=conns):
            index[conn.topic] += 1
            i = index[conn.topic]
            where = f"{path}: topic {conn.topic} message {i}"
            try:
                msg = reader.deserialize(rawdata, conn.msgtype)
            except Exception as e:
                raise LogError(f"{where}: cannot decode {conn.msgtype}: {e}") from None
            for spec in by_topic[conn.topic]:
                times, vals, locs = acc[spec.name]
                try:
                    v = _bag_values(msg, spec)
                except (KeyError, IndexError, ValueError, TypeError) as e:
                    msg_ = e.args[0] if e.args else str(e)
                    raise LogError(f"{where}: signals.{spec.name}: {msg_}") from None
                if spec.stamp == "header":
                    hdr = getattr(msg, "header", None)
                    if hdr is None:
                        raise LogError(f"{where}: signals.{spec.name}: {conn.msgtype} has no header; "
                                       f"set stamp = \"bag\" to use the record time")
                    ns = int(hdr.stamp.sec) * 1_000_000_000 + int(hdr.stamp.nanosec)
                else:
                    ns = int(stamp_ns)
                if v is None:
                    continue
                times.append(Decimal(ns) * TIME_UNITS["ns"] + spec.time_offset)
                vals.append(v)
                locs.append(where)
    except LogError:
        raise
    except Exception as e:
        raise LogError(f"{path}: cannot read the bag: {e}") from None
    out = {}
    for name, (times, vals, locs) in acc.items():
        spec = vehicle.signals[name]
        if not times:
            raise LogError(f"{path}: topic {spec.topic}: no message for signals.{name} (the topic is in the bag "
                           f"but has no messages)")
        out[name] = Series(spec, times, np.array(vals, dtype=float), locs)
    return out


def _bag_values(msg, spec: SignalSpec):
    vals = []
    for comp, field in spec.components.items():
        if spec.joint is not None:
            names = list(getattr(msg, "name", []))
            if spec.joint not in names:
                raise KeyError(f"no joint {spec.joint!r} in the message (names: {', '.join(names) or 'none'})")
            arr = _resolve(msg, field)
            j = names.index(spec.joint)
            if j >= len(arr):
                raise IndexError(f"joint {spec.joint!r} is entry {j} but {field} has {len(arr)} entries")
            v = arr[j]
        else:
            v = _resolve(msg, field)
        if spec.unit == "quaternion":
            vals.append(_quat_yaw(v))
            continue
        try:
            vals.append(float(v))
        except (TypeError, ValueError):
            raise TypeError(f"field {field!r} is not a number ({type(v).__name__})") from None
    if spec.kind == "position" and spec.geodetic and getattr(msg, "__msgtype__", "").endswith("NavSatFix"):
        if int(msg.status.status) < 0:        # STATUS_NO_FIX: a sample without a fix
            vals = [math.nan] * len(vals)
    return vals


# ------------------------------------------------------------------------------------------------
# Geodesy: WGS-84 lat/lon to a local ENU tangent plane
# ------------------------------------------------------------------------------------------------
WGS84_A = 6378137.0
WGS84_F = 1 / 298.257223563
WGS84_E2 = WGS84_F * (2 - WGS84_F)


def geodetic_to_ecef(lat_deg, lon_deg, h):
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    N = WGS84_A / np.sqrt(1 - WGS84_E2 * np.sin(lat) ** 2)
    return np.stack([(N + h) * np.cos(lat) * np.cos(lon), (N + h) * np.cos(lat) * np.sin(lon),
                     (N * (1 - WGS84_E2) + h) * np.sin(lat)], axis=-1)


def _enu_rotation(lat0_deg, lon0_deg):
    la, lo = math.radians(lat0_deg), math.radians(lon0_deg)
    return np.array([[-math.sin(lo), math.cos(lo), 0.0],
                     [-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)],
                     [math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)]])


def geodetic_to_enu(lat, lon, h, lat0, lon0, h0):
    """East, north, up (m) of WGS-84 points in the tangent plane at (lat0, lon0, h0)."""
    d = geodetic_to_ecef(lat, lon, h) - geodetic_to_ecef(lat0, lon0, h0)
    return d @ _enu_rotation(lat0, lon0).T


def enu_to_geodetic(e, n, u, lat0, lon0, h0):
    """Inverse of :func:`geodetic_to_enu` (iterative, converged to well below a micrometre)."""
    enu = np.stack(np.broadcast_arrays(np.asarray(e, float), np.asarray(n, float), np.asarray(u, float)), axis=-1)
    p = geodetic_to_ecef(lat0, lon0, h0) + enu @ _enu_rotation(lat0, lon0)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    lon = np.arctan2(y, x)
    rho = np.hypot(x, y)
    lat = np.arctan2(z, rho * (1 - WGS84_E2))
    for _ in range(8):
        N = WGS84_A / np.sqrt(1 - WGS84_E2 * np.sin(lat) ** 2)
        h = rho / np.cos(lat) - N
        lat = np.arctan2(z, rho * (1 - WGS84_E2 * N / (N + h)))
    N = WGS84_A / np.sqrt(1 - WGS84_E2 * np.sin(lat) ** 2)
    h = rho / np.cos(lat) - N
    return np.degrees(lat), np.degrees(lon), h


# ------------------------------------------------------------------------------------------------
# The estimator's sample stream
# ------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class SampleStream:
    """The estimator's input: ``t, U, Z, mask`` (time convention above), and what it took to build.

    ``t`` is in seconds since ``t0`` (the first step's time on the common clock, Decimal seconds).
    ``reference`` maps a slip state to its reference values (K,) (NaN where undefined), from a ground
    speed signal. ``counts``: (label, number) rows for the report; ``notes``: each recoverable
    problem worked around, with its place in the log.
    """

    t: np.ndarray
    U: np.ndarray
    Z: np.ndarray
    mask: np.ndarray
    t0: Decimal
    reference: dict[str, np.ndarray]
    counts: list[tuple[str, object]]
    notes: list[str]
    locs: list[str]
    times: list           # Decimal seconds of each step on the common clock

    @property
    def K(self) -> int:
        return int(self.t.size)


def _median_period(t: np.ndarray) -> float:
    d = np.diff(t)
    return float(np.median(d)) if d.size else math.nan


def _interval_average(ts, vs, td):
    """Average over each interval (td[k-1], td[k]] of the piecewise-constant speed vs[j] on (ts[j-1], ts[j]].

    Returns (avg (K,), covered (K,) bool); td[0]'s interval is taken as (td[0] - (td[1] - td[0]), td[0]].
    A sample's speed also covers (ts[0] - (ts[1] - ts[0]), ts[0]] for the first one.
    """
    ts = np.asarray(ts, float)
    edges = np.concatenate([[ts[0] - (ts[1] - ts[0]) if ts.size > 1 else ts[0] - 1.0], ts])
    cum = np.concatenate([[0.0], np.cumsum(vs * np.diff(edges))])   # integral at each edge

    def integral(x):
        j = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, ts.size - 1)
        return cum[j] + vs[j] * (x - edges[j])

    lo = np.concatenate([[td[0] - (td[1] - td[0])], td[:-1]])
    avg = (integral(td) - integral(lo)) / (td - lo)
    covered = (lo >= edges[0] - 1e-12) & (td <= edges[-1] + 1e-12)
    return avg, covered


def _interp_at(ts, vs, tq, max_span, angle=False):
    """Linear interpolation of samples (ts, vs) at tq: exact at a sample time, NaN where the two
    bracketing samples are more than ``max_span`` apart or tq is outside the samples."""
    ts = np.asarray(ts, float)
    vs = np.asarray(vs, float)
    tq = np.asarray(tq, float)
    out = np.full(tq.shape, np.nan)
    n = ts.size
    if n == 0:
        return out
    j = np.searchsorted(ts, tq, side="left")
    exact = (j < n) & (ts[np.minimum(j, n - 1)] == tq)
    out[exact] = vs[j[exact]]
    mid = ~exact & (j > 0) & (j < n)
    jm = j[mid]
    span = ts[jm] - ts[jm - 1]
    w = (tq[mid] - ts[jm - 1]) / span
    d = vs[jm] - vs[jm - 1]
    if angle:
        d = np.arctan2(np.sin(d), np.cos(d))
    out[mid] = np.where(span <= max_span, vs[jm - 1] + w * d, np.nan)
    return out


def _rel_seconds(times, t0: Decimal) -> np.ndarray:
    return np.array([float(x - t0) for x in times], dtype=float)


def attach(t_steps, tau, values, angle_cols, mode: str, max_attach: float, max_span: float):
    """Attach measurement samples (tau (n,), values (n, c), all finite) to the nearest steps.

    Returns (Z (K, c) NaN where none, attached step per sample (-1: none), counts dict). With mode
    "interpolate" the value is interpolated to the step time (see the module docstring).
    """
    K = t_steps.size
    n = tau.size
    Z = np.full((K, values.shape[1]), np.nan)
    owner = np.full(K, -1)
    dist = np.full(K, np.inf)
    counts = {"outside": 0, "superseded": 0, "interpolated": 0, "raw": 0, "exact": 0}
    step_of = np.full(n, -1)
    j = np.searchsorted(t_steps, tau)
    for i in range(n):
        cands = [k for k in (j[i] - 1, j[i]) if 0 <= k < K]
        k = min(cands, key=lambda kk: abs(t_steps[kk] - tau[i]))
        d = abs(t_steps[k] - tau[i])
        if d > max_attach:
            counts["outside"] += 1
            continue
        if d < dist[k]:
            if owner[k] >= 0:
                counts["superseded"] += 1
                step_of[owner[k]] = -1
            owner[k], dist[k] = i, d
            step_of[i] = k
        else:
            counts["superseded"] += 1
    angle_cols = list(angle_cols)

    def toward(i, i2, tk):
        w = (tk - tau[i]) / (tau[i2] - tau[i])
        d = values[i2] - values[i]
        for c in angle_cols:
            d[c] = math.atan2(math.sin(d[c]), math.cos(d[c]))
        return values[i] + w * d

    for k in range(K):
        i = owner[k]
        if i < 0:
            continue
        tk = t_steps[k]
        if tk == tau[i]:
            Z[k] = values[i]
            counts["exact"] += 1
            continue
        if mode == "nearest":
            Z[k] = values[i]
            counts["raw"] += 1
            continue
        side = [i - 1, i + 1] if tk < tau[i] else [i + 1, i - 1]
        for i2 in side:
            if 0 <= i2 < n and abs(tau[i2] - tau[i]) <= max_span:
                Z[k] = toward(i, i2, tk)
                counts["interpolated"] += 1
                break
        else:
            Z[k] = values[i]
            counts["raw"] += 1
    return Z, step_of, counts


def build_stream(series: dict[str, Series], vehicle: Vehicle, notes=()) -> SampleStream:
    """The estimator's sample stream from the series (see the module docstring)."""
    model = vehicle.model()
    notes: list[str] = list(notes)
    counts: list[tuple[str, object]] = []
    sync = vehicle.sync
    skid = vehicle.model_name == "skid_steer"
    step_name = "wheel_left" if skid else "speed"
    step = series[step_name]
    t0 = step.times[0]
    for s in series.values():
        s.t = _rel_seconds(s.times, t0)

    # -- inputs at the step stream's timestamps ---------------------------------------------------
    def si(s: Series, col=0):
        f = UNITS[s.spec.kind][s.spec.unit]
        return s.values[:, col] * f * s.spec.scale

    in_names = ("wheel_left", "wheel_right") if skid else ("speed", "heading")
    t_all = step.t
    u_cols = []
    for nm in in_names:
        s = series[nm]
        if nm == "heading":
            v = _heading_si(s)
        else:
            v = si(s)
        u_cols.append((nm, s, v))
    # valid samples of the step stream: its own value and the other input (when on the same stream)
    valid = np.isfinite(u_cols[0][2])
    same = [s.t.size == t_all.size and np.array_equal(s.t, t_all) for _, s, _ in u_cols]
    for (nm, s, v), sm in zip(u_cols[1:], same[1:]):
        if sm:
            valid &= np.isfinite(v)
    n_nan = int(np.count_nonzero(~valid))
    if n_nan:
        bad = np.flatnonzero(~valid)
        notes.append(f"{n_nan} wheel sample(s) with a NaN input dropped, the step after each covers the gap: "
                     + ", ".join(step.locs[b] for b in bad[:5]) + (" ..." if n_nan > 5 else ""))
    idx = np.flatnonzero(valid)
    if idx.size < 2:
        raise LogError(f"{step.locs[0] if step.n else vehicle.path}: signals.{step_name}: fewer than 2 usable samples "
                       f"({step.n} read, {n_nan} NaN)")
    t = t_all[idx]
    locs = [step.locs[i] for i in idx]
    times = [step.times[i] for i in idx]
    period = _median_period(t)
    dts = np.diff(t)
    gap_lim = sync["max_wheel_gap"]
    long = np.flatnonzero(dts > gap_lim)
    if long.size:
        k = long[0] + 1
        cause = ""
        skipped = [i for i in range(idx[k - 1] + 1, idx[k])]
        if skipped:
            cause = f"; {len(skipped)} NaN sample(s) in between, first at {_short(step.locs[skipped[0]])}"
        raise LogError(f"{locs[k]}: signals.{step_name}: gap of {dts[k - 1]:.3f} s since {_short(locs[k - 1])} "
                       f"exceeds max_wheel_gap = {gap_lim:g} s{cause} (not recoverable: set [sync] max_wheel_gap "
                       f"to bridge it)")
    bridged = np.flatnonzero(dts > 1.5 * period)
    if bridged.size:
        notes.append(f"{bridged.size} wheel gap(s) longer than 1.5 sample periods ({period * 1e3:.1f} ms) bridged, "
                     f"longest {dts[bridged].max():.3f} s: " + ", ".join(locs[b + 1] for b in bridged[:5])
                     + (" ..." if bridged.size > 5 else ""))
    U = np.empty((t.size, model.nu))
    U[:, 0] = u_cols[0][2][idx]
    for j, ((nm, s, v), sm) in enumerate(zip(u_cols[1:], same[1:]), start=1):
        if sm:
            U[:, j] = v[idx]
            continue
        ok = np.isfinite(v)
        if np.count_nonzero(ok) < 2:
            raise LogError(f"{s.locs[0]}: signals.{nm}: fewer than 2 usable samples")
        if nm == "heading":   # an angle input: at the midpoint of each step interval
            mid = np.concatenate([[t[0]], (t[1:] + t[:-1]) / 2])
            col = _interp_at(s.t[ok], v[ok], mid, sync["max_interp_span"], angle=True)
            # sample 0 only initialises the estimator: its input is not used
            col[0] = col[0] if np.isfinite(col[0]) else (col[1] if col.size > 1 else 0.0)
            bad = ~np.isfinite(col)
        else:                  # a speed: its average over each step interval
            col, cov = _interval_average(s.t[ok], v[ok], t)
            cov[0] = True
            bad = ~cov
        if np.any(bad[1:]):
            k = int(np.flatnonzero(bad[1:])[0]) + 1
            raise LogError(f"{locs[k]}: signals.{nm} has no samples around this step (t = {t[k]:.3f} s after "
                           f"the first step); its samples span {s.t[ok][0]:.3f} to {s.t[ok][-1]:.3f} s")
        U[:, j] = col
        notes.append(f"signals.{nm} is on another clock/stream than signals.{step_name}: resampled to its steps "
                     + ("(interval midpoints, linear)" if nm == "heading" else "(average over each step interval)"))
    counts.append((f"{step_name} samples read", step.n))

    # -- measurements ----------------------------------------------------------------------------
    K = t.size
    Z = np.full((K, model.nz), np.nan)
    M = np.zeros((K, model.nz))
    max_attach = sync["max_attach"] if sync["max_attach"] is not None else period
    origin = None
    geo = [s for s in series.values() if s.spec.kind == "position" and s.spec.geodetic]
    if geo:
        first = geo[0] if not skid else series["antenna_1"]
        okf = np.all(np.isfinite(first.values[:, :2]), axis=1)
        if not np.any(okf):
            raise LogError(f"{first.locs[0]}: signals.{first.spec.name}: no valid fix (every lat/lon is NaN)")
        i0 = int(np.argmax(okf))
        alt0 = first.values[i0, 2] if "alt" in first.spec.components and np.isfinite(first.values[i0, 2]) else 0.0
        origin = (first.values[i0, 0], first.values[i0, 1], alt0)
        notes.append(f"lat/lon converted to a local ENU tangent plane (x east, y north, m) about the first fix "
                     f"({origin[0]:.8f}, {origin[1]:.8f}, {origin[2]:.2f} m) at {first.locs[i0]}")

    def xy(s: Series) -> np.ndarray:
        if not s.spec.geodetic:
            out = np.full((s.n, 2), np.nan)
            out[:, 0] = s.values[:, 0]
            if s.values.shape[1] > 1:
                out[:, 1] = s.values[:, 1]
            return out
        alt = s.values[:, 2] if "alt" in s.spec.components else np.full(s.n, origin[2])
        alt = np.where(np.isfinite(alt), alt, origin[2])
        enu = geodetic_to_enu(s.values[:, 0], s.values[:, 1], alt, *origin)
        return enu[:, :2]

    groups = []   # (label, series for locations, tau, values (n, c), z columns, angle columns)
    if skid:
        a1 = series["antenna_1"]
        p1 = xy(a1)
        b1 = vehicle.antennas["antenna_1"]
        if "antenna_2" in series:
            a2 = series["antenna_2"]
            p2 = xy(a2)
            if not np.array_equal(a2.t, a1.t):
                ok2 = np.all(np.isfinite(p2), axis=1)
                p2 = np.column_stack([_interp_at(a2.t[ok2], p2[ok2, c], a1.t, sync["max_interp_span"]) for c in (0, 1)])
                notes.append("signals.antenna_2 has other timestamps than antenna_1: interpolated to antenna_1's")
            X, Y, phi = pose_from_antennas(p1, p2, b1, vehicle.antennas["antenna_2"])
        else:
            hs = series["heading"]
            hv = _heading_si(hs)
            if np.array_equal(hs.t, a1.t):
                phi = hv
            else:
                okh = np.isfinite(hv)
                phi = _interp_at(hs.t[okh], hv[okh], a1.t, sync["max_interp_span"], angle=True)
                notes.append("signals.heading has other timestamps than antenna_1: interpolated to antenna_1's")
            c, s_ = np.cos(phi), np.sin(phi)
            X = p1[:, 0] - (c * b1[0] - s_ * b1[1])
            Y = p1[:, 1] - (s_ * b1[0] + c * b1[1])
        groups.append(("GNSS pose", a1, np.column_stack([X, Y, phi]), [0, 1, 2], [2]))
    else:
        ps = series["position"]
        p = xy(ps)
        cols = [0, 1] if "y" in ps.spec.components or ps.spec.geodetic else [0]
        groups.append(("position", ps, p[:, cols], cols, []))
        wa = series["wheel_angle"]
        groups.append(("wheel angle", wa, (si(wa))[:, None], [2], []))

    for label, s, vals, zcols, acols in groups:
        ok = np.all(np.isfinite(vals), axis=1)
        n_bad = int(np.count_nonzero(~ok))
        counts.append((f"{label} samples read", s.n))
        if n_bad:
            bad = np.flatnonzero(~ok)
            counts.append((f"{label} samples rejected: NaN or no fix", n_bad))
            notes.append(f"{n_bad} {label} sample(s) with NaN (or no fix) rejected, their steps masked: "
                         + ", ".join(s.locs[b] for b in bad[:5]) + (" ..." if n_bad > 5 else ""))
        if not np.any(ok):
            raise LogError(f"{s.locs[0]}: signals.{s.spec.name}: no valid {label} sample (all NaN)")
        tau = s.t[ok]
        fix_period = _median_period(tau)
        if tau.size > 2:
            g = np.diff(tau)
            gaps = np.flatnonzero(g > 2.5 * fix_period)
            if gaps.size:
                okl = [s.locs[i] for i in np.flatnonzero(ok)]
                counts.append((f"{label} gaps > 2.5 periods ({fix_period * 1e3:.0f} ms)", int(gaps.size)))
                notes.append(f"{gaps.size} {label} gap(s) longer than 2.5 periods, longest {g[gaps].max():.3f} s "
                             f"(steps without a fix are masked): " + ", ".join(okl[i + 1] for i in gaps[:5])
                             + (" ..." if gaps.size > 5 else ""))
        Zg, step_of, c = attach(t, tau, vals[ok], [zcols.index(a) for a in acols], sync["alignment"],
                                max_attach, sync["max_interp_span"])
        for jj, zc in enumerate(zcols):
            Z[:, zc] = Zg[:, jj]
            M[:, zc] = np.isfinite(Zg[:, jj]).astype(float)
        attached = int(np.count_nonzero(step_of >= 0))
        counts.append((f"{label} samples attached to a step", attached))
        counts.append((f"{label}: at the step time exactly", c["exact"]))
        if sync["alignment"] == "interpolate":
            counts.append((f"{label}: interpolated to the step time", c["interpolated"]))
            counts.append((f"{label}: used as is (no neighbour within max_interp_span)", c["raw"]))
        else:
            counts.append((f"{label}: used as is at the nearest step", c["raw"]))
        if c["outside"]:
            counts.append((f"{label} samples rejected: no step within max_attach = {max_attach * 1e3:.1f} ms", c["outside"]))
            notes.append(f"{c['outside']} {label} sample(s) with no wheel step within {max_attach * 1e3:.1f} ms "
                         f"(outside the wheel log's time span, or in a wheel gap) rejected")
        if c["superseded"]:
            counts.append((f"{label} samples rejected: another sample nearer the same step", c["superseded"]))
            notes.append(f"{c['superseded']} {label} sample(s) rejected: another one is nearer the same step")

    # -- reference slip from a ground speed -------------------------------------------------------
    reference = {}
    if skid and "ground_speed" in series:
        gs = series["ground_speed"]
        f = UNITS["ground_speed"][gs.spec.unit] * gs.spec.scale
        span = sync["max_interp_span"]
        counts.append(("ground speed samples read", gs.n))
        if "x" in gs.spec.components:
            # velocity components: the longitudinal speed is their projection on the measured heading
            okg = np.all(np.isfinite(gs.values), axis=1)
            vx = _interp_at(gs.t[okg], gs.values[okg, 0] * f, t, span)
            vy = _interp_at(gs.t[okg], gs.values[okg, 1] * f, t, span)
            pose = groups[0]
            okp = np.all(np.isfinite(pose[2]), axis=1)
            phi_t = _interp_at(pose[1].t[okp], pose[2][okp, 2], t, span, angle=True)
            vt = vx * np.cos(phi_t) + vy * np.sin(phi_t)
        else:
            v = gs.values[:, 0] * f
            okg = np.isfinite(v)
            vt = _interp_at(gs.t[okg], v[okg], t, span)
        if np.count_nonzero(~okg):
            counts.append(("ground speed samples rejected: NaN", int(np.count_nonzero(~okg))))
        yaw = np.zeros_like(t)
        if "yaw_rate" in series:
            ys = series["yaw_rate"]
            yv = ys.values[:, 0] * UNITS["yaw_rate"][ys.spec.unit] * ys.spec.scale
            oky = np.isfinite(yv)
            counts.append(("yaw rate samples read", ys.n))
            yaw = _interp_at(ys.t[oky], yv[oky], t, span)
        half = model.spec.b / 2
        for j, (st, side) in enumerate((("i_l", -1.0), ("i_r", 1.0))):
            w = U[:, j]
            v_side = vt + side * half * yaw
            moving = (np.abs(w) > model.spec.min_wheel_speed) & (model.spec.r * np.abs(w) >= REFERENCE_MIN_SPEED)
            reference[st] = np.where(moving & np.isfinite(v_side),
                                     1 - v_side / np.where(moving, model.spec.r * w, 1.0), np.nan)
    elif not skid and "wheel_speed" in series:
        ws = series["wheel_speed"]
        w = si(ws)
        okw = np.isfinite(w)
        counts.append(("wheel speed samples read", ws.n))
        wt = _interp_at(ws.t[okw], w[okw], t, sync["max_interp_span"])
        moving = (model.spec.r * np.abs(wt) >= REFERENCE_MIN_SPEED) & (np.abs(U[:, 0]) > model.spec.min_speed)
        reference["i"] = np.where(moving, 1 - U[:, 0] / np.where(moving, model.spec.r * wt, 1.0), np.nan)
    # -- start at the first step with a full measurement (the estimator initialises from it) ------
    full = np.all(M[:, [zc for g in groups for zc in g[3]]] == 1, axis=1)
    if not np.any(full):
        spans = "; ".join(f"signals.{g[1].spec.name} {g[1].t[0]:.3f} to {g[1].t[-1]:.3f} s" for g in groups)
        raise LogError(f"{step.locs[0]}: no wheel step has every measurement ({', '.join(g[0] for g in groups)}) "
                       f"attached: signals.{step_name} spans {t[0]:.3f} to {t[-1]:.3f} s, {spans}: do the clocks "
                       f"overlap? (check time_offset in {vehicle.path})")
    k0 = int(np.argmax(full))
    if k0:
        notes.append(f"{k0} wheel step(s) before the first complete measurement skipped (the estimator starts "
                     f"from its first measurement), first kept step at {locs[k0]}")
    counts.append(("steps skipped before the first complete measurement", k0))
    t, U, Z, M, locs, times = t[k0:], U[k0:], Z[k0:], M[k0:], locs[k0:], times[k0:]
    reference = {k: v[k0:] for k, v in reference.items()}
    t0 = times[0]
    t = _rel_seconds(times, t0)
    counts.insert(1, ("steps (estimator samples)", int(t.size)))
    counts.append(("steps with a measurement", int(np.count_nonzero(np.any(M == 1, axis=1)))))
    counts.append(("steps without a measurement (masked)", int(np.count_nonzero(~np.any(M == 1, axis=1)))))

    return SampleStream(t=t, U=U, Z=Z, mask=M, t0=t0, reference=reference, counts=counts, notes=notes, locs=locs,
                        times=times)


def _heading_si(s: Series) -> np.ndarray:
    f = UNITS["heading"][s.spec.unit]
    h = s.values[:, 0] * (1.0 if f is None else f)
    if s.spec.frame == "compass":
        h = math.pi / 2 - h
    return np.arctan2(np.sin(h), np.cos(h))


def load(log_path, vehicle_path) -> tuple[Vehicle, dict[str, Series], SampleStream]:
    """Vehicle file, log and sample stream in one call (every check done before any estimation)."""
    vehicle = load_vehicle(vehicle_path)
    series, notes = read_log(log_path, vehicle)
    return vehicle, series, build_stream(series, vehicle, notes)


__all__ = ["LogError", "Vehicle", "SignalSpec", "Series", "SampleStream", "load_vehicle", "read_log",
           "build_stream", "load", "geodetic_to_enu", "enu_to_geodetic", "attach", "InputError"]
