"""The vehicle file (TOML): its vocabulary, the parsed :class:`Vehicle`, and :func:`load_vehicle`,
which checks every key, unit and signal mapping and names the line of each problem.

:class:`LogError` is the error of every stage of :mod:`slipest.logs`.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from decimal import Decimal
from pathlib import Path

import numpy as np

from slipest.models import MODELS, get_model
from slipest.models.command import check_lag
from slipest.report import one_line
from slipest.models.estimator import DEFAULT_TUNING, InputError, Tuning, check_std


class LogError(ValueError):
    """A problem with the log or the vehicle file, in one line that names where it is (a message
    with line breaks, as a bag library's, is joined into one)."""

    def __init__(self, message):
        super().__init__(one_line(message))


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

TOP_KEYS = {"vehicle", "noise", "sync", "log", "signals", "smo", "mhe", "tune"}
VEHICLE_KEYS = {
    "skid_steer": {"model", "wheel_radius", "track_width", "min_wheel_speed", "antenna_1", "antenna_2",
                   "velocity_antenna"},
    "single_wheel": {"model", "wheel_radius", "min_speed"},
}
NOISE_KEYS = {"antenna_std", "heading_std", "position_std", "wheel_angle_std", "yaw_rate_std", "velocity_std",
              "meas_std", "process_std", "init_std"}
#: ``use`` of [signals.ground_speed] and [signals.yaw_rate]: "reference" (the report's reference slip
#: only) or "estimators" (also a measurement of the estimators: the GNSS velocity channels v_e, v_n, the
#: gyro channel yaw_rate; the reference is then not independent of them). Default per signal: a ground
#: speed is the reference (the one independent check a log has), a yaw rate a gyro for the estimators.
SIGNAL_USES = ("reference", "estimators")
DEFAULT_USE = {"ground_speed": "reference", "yaw_rate": "estimators"}
SYNC_KEYS = {"alignment", "max_attach", "max_interp_span", "max_wheel_gap"}
LOG_KEYS = {"format", "time_unit", "delimiter"}
SIGNAL_KEYS_CSV = {"column", "x", "y", "lat", "lon", "alt", "time", "time_unit", "time_offset", "unit", "scale",
                   "frame", "use", "kind", "lag_s"}
SIGNAL_KEYS_BAG = {"topic", "field", "joint", "x", "y", "lat", "lon", "alt", "stamp", "time_offset", "unit",
                   "scale", "frame", "use", "kind", "lag_s"}
#: ``kind`` of a skid-steer wheel signal: "encoder" (measured speeds, the default) or "command" (the
#: speeds sent to the drives; with ``lag_s``, the drives' first-order lag: slipest.models.command).
WHEEL_KINDS = ("encoder", "command")
WHEEL_SIGNALS = ("wheel_left", "wheel_right")
SMO_KEYS = {"skid_steer": {"Lv", "La", "Lw", "L2", "cutoff_hz", "profile", "tune_horizon"},
            "single_wheel": {"L1", "L2", "L3", "cutoff_hz", "profile", "tune_horizon"}}
#: [smo] keys that are not gains: SMOOptions fields, and `slipest tune`'s horizon (s) of the SMO's criterion.
SMO_OPTION_KEYS = ("cutoff_hz", "profile", "tune_horizon")
MHE_KEYS = {"horizon", "max_iter"}
#: [mhe] key -> its MHEOptions field (the estimate command passes them as such).
MHE_OPTION = {"horizon": "N", "max_iter": "max_iter"}

SYNC_DEFAULTS = {"alignment": "interpolate", "max_attach": None, "max_interp_span": 0.25, "max_wheel_gap": 0.5}

#: The range of each number of the vehicle file that no estimator class owns: key -> (low, high, low
#: excluded). Wide enough for any ground vehicle, narrow enough that a typo (a radius in mm, a gap in
#: ms) is named at its line instead of failing later. The [noise] stds are checked by Tuning, [smo] by
#: SMOOptions (cutoff_hz) and the SMO's gain rule, [mhe] by MHEOptions.
RANGES = {
    "wheel_radius": (0.0, 10.0, True),        # m
    "track_width": (0.0, 50.0, True),         # m
    "min_wheel_speed": (0.0, 100.0, False),   # rad/s
    "min_speed": (0.0, 100.0, False),         # m/s
    "antenna": (-100.0, 100.0, False),        # m, each body coordinate
    "max_attach": (0.0, 3600.0, True),        # s
    "max_interp_span": (0.0, 3600.0, True),   # s
    "max_wheel_gap": (0.0, 3600.0, True),     # s
    "time_offset": (-1e10, 1e10, False),      # s (about 317 years either way: clock epochs)
    "scale": (-1e9, 1e9, False),              # factor, not 0
    "smo_gain": (0.0, 1e9, False),            # the SMO's gains (the SMO itself takes any finite >= 0)
    "tune_horizon": (0.0, 3600.0, True),      # s, slipest tune's SMO criterion (slipest.models.smo_tune)
}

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
    use: str = "estimators"             # ground_speed, yaw_rate: SIGNAL_USES
    source: str = "encoder"             # wheel_left, wheel_right: the vehicle file's kind (WHEEL_KINDS)
    lag_s: float = 0.0                  # s, the motor lag of a commanded wheel speed (0: an encoder)

    @property
    def geodetic(self) -> bool:
        return "lat" in self.components


@dataclasses.dataclass
class Vehicle:
    """A checked vehicle file."""

    path: Path
    model_name: str
    params: dict            # model parameters (ModelSpec fields) for get_model
    log_format: str         # "csv" or "bag"
    signals: dict[str, SignalSpec]
    antennas: dict[str, tuple[float, float]]   # skid_steer: antenna_1 (and antenna_2) body positions
    tuning: Tuning
    sync: dict
    delimiter: str = ","
    smo: dict = dataclasses.field(default_factory=dict)
    mhe: dict = dataclasses.field(default_factory=dict)
    #: ``slipest tune``'s bounds of fitted settings ([tune.bounds]: name -> (lower, upper)).
    tune_bounds: dict = dataclasses.field(default_factory=dict)
    #: The estimators' model (slipest.models.MODELS): the vehicle's model_name, or for a skid-steer with a
    #: gyro or GNSS velocity mapped for the estimators, skid_steer_gyro_doppler (its superset of channels).
    spec_name: str = ""

    def model(self):
        return get_model(self.spec_name or self.model_name, **self.params)

    def where(self, table: str, key: str | None = None) -> str:
        line = _toml_line(self.path, table, key)
        return f"{self.path}:{line}" if line else str(self.path)


def _toml_line(path: Path, table: str, key: str | None) -> int | None:
    """Best-effort line of ``key`` in ``[table]`` of a TOML file (for messages about values)."""
    try:
        lines = Path(path).read_text(encoding="utf-8-sig").splitlines()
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


def _number(path, table, key, v, positive=False, nonneg=False, limits: str | None = None) -> float:
    """A finite number; ``limits``: the name of its range in :data:`RANGES`."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(path, table, key, f"expected a number, got {v!r}")
    if positive and not v > 0:
        _fail(path, table, key, f"must be > 0, got {v!r}")
    if nonneg and not v >= 0:
        _fail(path, table, key, f"must be >= 0, got {v!r}")
    if limits is not None:
        lo, hi, lo_open = RANGES[limits]
        if not ((v > lo if lo_open else v >= lo) and v <= hi):
            _fail(path, table, key, f"must be in {'(' if lo_open else '['}{lo:g}, {hi:g}], got {v!r}")
    return float(v)


def _checked(path, table, key, check):
    """Run a model-side check (``check()``: it raises InputError) and name the line of its failure."""
    try:
        return check()
    except InputError as e:
        _fail(path, table, key, str(e))


def _string(path, table, key, v) -> str:
    if not isinstance(v, str) or not v:
        _fail(path, table, key, f"expected a non-empty string, got {v!r}")
    return v


def _pair(path, table, key, v) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2):
        _fail(path, table, key, f"expected [x, y] in metres (x forward, y left), got {v!r}")
    return (_number(path, table, key, v[0], limits="antenna"), _number(path, table, key, v[1], limits="antenna"))


def _vector(path, table, key, v, n) -> tuple[float, ...]:
    if not (isinstance(v, list) and len(v) == n):
        _fail(path, table, key, f"expected a list of {n} numbers, got {v!r}")
    return tuple(_number(path, table, key, x) for x in v)


def load_vehicle(path) -> Vehicle:
    """Parse and check a vehicle file; every problem is a LogError naming its line."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise LogError(f"{path}: cannot read the vehicle file: {e.strerror or e}") from None
    try:
        doc = tomllib.loads(raw.decode("utf-8-sig"))   # a byte order mark, as some editors write, is fine
    except UnicodeDecodeError as e:
        raise LogError(f"{path}: not UTF-8 text (byte {e.start})") from None
    except RecursionError:
        raise LogError(f"{path}: malformed TOML: arrays or tables nested too deeply") from None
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
    params = {"r": _number(path, "vehicle", "wheel_radius", veh["wheel_radius"], limits="wheel_radius")}
    antennas: dict[str, tuple[float, float]] = {}
    if model_name == "skid_steer":
        if "track_width" not in veh:
            _fail(path, "vehicle", None, "missing key 'track_width' (m, between the left and right wheels)")
        params["b"] = _number(path, "vehicle", "track_width", veh["track_width"], limits="track_width")
        if "min_wheel_speed" in veh:
            params["min_wheel_speed"] = _number(path, "vehicle", "min_wheel_speed", veh["min_wheel_speed"],
                                                limits="min_wheel_speed")
        if "antenna_1" not in veh:
            _fail(path, "vehicle", None, "missing key 'antenna_1' (body position [x, y] m of the first GNSS antenna)")
        for a in ("antenna_1", "antenna_2"):
            if a in veh:
                antennas[a] = _pair(path, "vehicle", a, veh[a])
        if len(antennas) == 2 and np.allclose(antennas["antenna_1"], antennas["antenna_2"]):
            _fail(path, "vehicle", "antenna_2", "the two antennas must be mounted at different body positions")
        # the antenna whose Doppler velocity the ground_speed x/y signal is (default: antenna 1)
        velocity_antenna = _pair(path, "vehicle", "velocity_antenna", veh["velocity_antenna"]) \
            if "velocity_antenna" in veh else antennas.get("antenna_1", (0.0, 0.0))
    else:
        if "min_speed" in veh:
            params["min_speed"] = _number(path, "vehicle", "min_speed", veh["min_speed"], limits="min_speed")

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
    spec_name = model_name
    if model_name == "skid_steer" and any(n in signals and signals[n].use == "estimators" for n in DEFAULT_USE):
        spec_name = "skid_steer_gyro_doppler"   # the skid-steer with the gyro and GNSS velocity channels
        params["velocity_x"], params["velocity_y"] = velocity_antenna
    elif "velocity_antenna" in veh:
        _fail(path, "vehicle", "velocity_antenna", "set but no estimator reads a GNSS velocity (map "
                                                   "[signals.ground_speed] x/y with use = \"estimators\")")
    geo = [s.name for s in signals.values() if s.kind == "position" and s.geodetic]
    loc = [s.name for s in signals.values() if s.kind == "position" and not s.geodetic]
    if geo and loc:
        _fail(path, f"signals.{loc[0]}", None,
              f"mixes local metres with lat/lon ({', '.join(geo)}): use one kind for every position")

    # -- noise / tuning -------------------------------------------------------------------------
    tuning = _tuning(path, doc.get("noise", {}), spec_name, signals, antennas)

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
            sync[k] = _number(path, "sync", k, sync_in[k], limits=k)

    # -- estimator options ----------------------------------------------------------------------
    smo = doc.get("smo", {})
    _check_keys(path, "smo", smo, SMO_KEYS[model_name])
    for k, v in smo.items():
        if k == "cutoff_hz":
            from slipest.models.smo import SMOOptions   # here: it imports python-control (seconds)

            _number(path, "smo", k, v)
            _checked(path, "smo", k, lambda: SMOOptions(cutoff_hz=v))
        elif k == "profile":  # "full" or "lean" (SMOOptions.profile)
            from slipest.models.smo import PROFILES

            if v not in PROFILES:
                _fail(path, "smo", k, f"expected one of {', '.join(repr(p) for p in PROFILES)}, got {v!r}")
        elif k == "tune_horizon":
            _number(path, "smo", k, v, limits=k)
        else:
            _number(path, "smo", k, v, limits="smo_gain")
    mhe = doc.get("mhe", {})
    _check_keys(path, "mhe", mhe, MHE_KEYS)
    for k, v in mhe.items():
        from slipest.models.mhe import MHEOptions

        if isinstance(v, bool) or not isinstance(v, int):
            _fail(path, "mhe", k, f"expected an integer, got {v!r}")
        _checked(path, "mhe", k, lambda: MHEOptions(**{MHE_OPTION[k]: v}))
    tune = doc.get("tune", {})
    _check_keys(path, "tune", tune, {"bounds"})
    bounds = tune.get("bounds", {})
    if not isinstance(bounds, dict):
        _fail(path, "tune", "bounds", "expected a table of setting = [lower, upper]")
    for k, v in bounds.items():   # which names are fitted is checked by slipest tune (it depends on the logs)
        lo, hi = _vector(path, "tune.bounds", k, v, 2)
        if not 0 < lo < hi:
            _fail(path, "tune.bounds", k, f"expected 0 < lower < upper, got [{lo:g}, {hi:g}]")
    try:
        MODELS[spec_name](**params)   # the spec checks the parameters; the command builds the Model once
    except ValueError as e:
        _fail(path, "vehicle", None, str(e))
    return Vehicle(path, model_name, params, fmt, signals, antennas, tuning, sync, delimiter, dict(smo), dict(mhe),
                   {k: tuple(float(x) for x in v) for k, v in bounds.items()}, spec_name)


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
    use = DEFAULT_USE.get(name, "estimators")
    if "use" in spec:
        if name not in DEFAULT_USE:
            _fail(path, table, "use", "use is for the ground_speed and yaw_rate signals")
        if spec["use"] not in SIGNAL_USES:
            _fail(path, table, "use", f"expected \"reference\" (the reference slip only) or \"estimators\" "
                                      f"(also a measurement of the estimators), got {spec['use']!r}")
        use = spec["use"]
        if use == "estimators" and kind == "ground_speed" and "x" not in spec:
            _fail(path, table, "use", "the estimators' GNSS velocity channels are east and north: map x and y "
                                      "(a speed without its course is the reference only)")
    scale = 1.0
    if "scale" in spec:
        if kind not in ("wheel_speed", "ground_speed", "wheel_angle", "yaw_rate"):
            _fail(path, table, "scale", "scale is for speeds and the wheel angle")
        scale = _number(path, table, "scale", spec["scale"], limits="scale")
        if scale == 0:
            _fail(path, table, "scale", "must not be 0")
    source, lag_s = "encoder", 0.0
    if "kind" in spec:
        if not (model_name == "skid_steer" and name in WHEEL_SIGNALS):
            _fail(path, table, "kind", "kind is for the skid-steer's wheel signals (wheel_left, wheel_right)")
        if spec["kind"] not in WHEEL_KINDS:
            _fail(path, table, "kind", f"expected \"encoder\" (measured wheel speeds) or \"command\" (the speeds "
                                       f"sent to the drives, with lag_s), got {spec['kind']!r}")
        source = spec["kind"]
    if "lag_s" in spec:
        if source != "command":
            _fail(path, table, "lag_s", "lag_s (the drives' motor lag) is for a commanded wheel speed: "
                                        "kind = \"command\"")
        try:
            lag_s = check_lag("lag_s", spec["lag_s"])
        except ValueError as e:
            _fail(path, table, "lag_s", str(e))
    elif source == "command":
        _fail(path, table, "kind", "a commanded wheel speed needs lag_s (s, the first-order time constant "
                                   "of the drive from command to wheel speed)")
    offset = Decimal(0)
    if "time_offset" in spec:
        offset = Decimal(repr(_number(path, table, "time_offset", spec["time_offset"], limits="time_offset")))
    s = SignalSpec(name=name, kind=kind, unit=unit, components=comps, time_offset=offset, scale=scale,
                   frame=spec.get("frame", "enu"), use=use, source=source, lag_s=lag_s)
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


def _tuning(path, noise: dict, spec_name: str, signals, antennas) -> Tuning:
    _check_keys(path, "noise", noise, NOISE_KEYS)
    base = DEFAULT_TUNING[spec_name]
    model_name = "single_wheel" if spec_name == "single_wheel" else "skid_steer"
    nx, nz = len(base.process_std), len(base.meas_std)

    def stds(key, n=None, measurement=True):
        """The std (or list of n stds) at ``key``, each in Tuning's range (check_std)."""
        v = noise[key]
        xs = [_number(path, "noise", key, v)] if n is None else _vector(path, "noise", key, v, n)
        for x in xs:
            _checked(path, "noise", key, lambda: check_std(key, x, measurement))
        return xs[0] if n is None else tuple(xs)

    vals = {k: stds(k) for k in ("antenna_std", "heading_std", "position_std", "wheel_angle_std", "yaw_rate_std",
                                 "velocity_std") if k in noise}
    if "meas_std" in noise:
        meas = stds("meas_std", nz)
    elif model_name == "skid_steer":
        if "antenna_std" not in vals:
            _fail(path, "noise", None, "missing key 'antenna_std' (m per antenna and axis) or 'meas_std'")
        s = vals["antenna_std"]
        if "antenna_2" in antennas:
            L = math.dist(antennas["antenna_1"], antennas["antenna_2"])
            # as slipest.models.scenarios: centre averages two antennas, heading = baseline error / L
            meas = (s / math.sqrt(2), s / math.sqrt(2), math.sqrt(2) * s / L)
            for x in meas:
                _checked(path, "noise", "antenna_std", lambda: check_std("the measurement std from antenna_std "
                                                                         "and the antenna baseline", x, True))
        else:
            if "heading_std" not in vals:
                _fail(path, "noise", None, "missing key 'heading_std' (rad; one antenna with a heading signal)")
            meas = (s, s, vals["heading_std"])
        if spec_name != "skid_steer":
            meas = meas + _channel_std(path, vals, signals, base)
        else:
            for k in ("yaw_rate_std", "velocity_std"):
                if k in vals:
                    _fail(path, "noise", k, f"{k} is given but no estimator channel uses it (map "
                                            + ("[signals.yaw_rate])" if k == "yaw_rate_std" else
                                               "[signals.ground_speed] x/y with use = \"estimators\")"))
    else:
        for k in ("position_std", "wheel_angle_std"):
            if k not in vals:
                _fail(path, "noise", None, f"missing key {k!r} (or 'meas_std')")
        meas = (vals["position_std"], vals["position_std"], vals["wheel_angle_std"])
    proc = stds("process_std", nx, measurement=False) if "process_std" in noise else base.process_std
    init = stds("init_std", nx, measurement=False) if "init_std" in noise else base.init_std
    return Tuning(tuple(proc), tuple(meas), tuple(init))


def _channel_std(path, vals: dict, signals, base: Tuning) -> tuple[float, float, float]:
    """R of the skid-steer's yaw_rate, v_e and v_n channels: the [noise] std of each mapped one (required:
    the filters take the wheel speeds as exact, so the std must also cover the wheel-speed noise the
    model turns into the channel), the default tuning's nominal value (unused) for the others."""
    yaw, vel = base.meas_std[3], base.meas_std[4]
    used = {n for n in DEFAULT_USE if n in signals and signals[n].use == "estimators"}
    if "yaw_rate" in used:
        if "yaw_rate_std" not in vals:
            _fail(path, "noise", None, "missing key 'yaw_rate_std' (rad/s: the gyro's noise and the wheel speeds' "
                                       "noise seen as a yaw rate, r sigma_w sqrt(2) / track_width)")
        yaw = vals["yaw_rate_std"]
    if "ground_speed" in used:
        if "velocity_std" not in vals:
            _fail(path, "noise", None, "missing key 'velocity_std' (m/s per axis: the Doppler noise and the wheel "
                                       "speeds' noise seen as a speed, r sigma_w / sqrt(2))")
        vel = vals["velocity_std"]
    for k, needs in (("yaw_rate_std", "yaw_rate"), ("velocity_std", "ground_speed")):
        if k in vals and needs not in used:
            _fail(path, "noise", k, f"{k} is given but no estimator channel uses it (map [signals.{needs}] "
                                    f"with use = \"estimators\")")
    return (yaw, vel, vel)
