"""Log checks of slipest.logs (antenna distance, also on separate timestamps; held GNSS values; the GNSS
fix time against the wheel clock) and the vehicle file's gyro and GNSS
velocity channels, end to end through `slipest estimate` on the example simulated CSV log."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slipest import estimate, logs
from slipest.logs.stream import (ANTENNA_DISTANCE_ERROR, ANTENNA_DISTANCE_WARN, check_antenna_distance, gnss_clock_lag,
                                 held_samples)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "logs" / "start_stop_csv"


def test_held_samples_are_exact_repeats_of_the_previous_sample():
    v = np.array([[1.0, 2.0], [1.0, 2.0], [1.0, 2.5], [np.nan, 1.0], [np.nan, 1.0], [1.0, 2.5], [1.0, 2.5]])
    np.testing.assert_array_equal(held_samples(v), [False, True, False, False, False, False, True])


def test_antenna_distance_thresholds():
    rng = np.random.default_rng(0)
    d = 0.85 + 0.01 * rng.standard_normal(200)
    assert check_antenna_distance(d, 0.85, 0.01, "log:1", "veh:2") is None
    note = check_antenna_distance(d, 0.85 / (1 + 2 * ANTENNA_DISTANCE_WARN), 0.01, "log:1", "veh:2")
    assert note.startswith("warning: the two antennas are 0.85") and "veh:2" in note
    wide = np.concatenate([d, [0.02, 2.4] * 20])     # the log: 0.02 to 2.4 m apart
    assert "spread wider" in check_antenna_distance(wide, 0.85, 0.01, "log:1", "veh:2")
    with pytest.raises(logs.LogError, match=r"^log:1: signals.antenna_2: the two antennas are 0.850 m apart"):
        check_antenna_distance(d, 0.85 / (1 + 2 * ANTENNA_DISTANCE_ERROR), 0.01, "log:1", "veh:2")


def _vehicle(tmp_path, old: str, new: str) -> Path:
    text = (EXAMPLE / "vehicle.toml").read_text()
    assert old in text
    p = tmp_path / "vehicle.toml"
    p.write_text(text.replace(old, new))
    return p


def test_wrong_antenna_distance_is_an_error(tmp_path):
    veh = _vehicle(tmp_path, "antenna_2 = [0.3, 0.0]", "antenna_2 = [0.55, 0.0]")
    with pytest.raises(logs.LogError, match=r"the vehicle file says 0.850 m .*vehicle.toml:\d+\): wrong antenna"):
        logs.load(EXAMPLE / "run.csv", veh)


def test_held_antenna_values_are_no_new_fix():
    """The example's second antenna fixes at 4 Hz, held in the 10 Hz records: each held record is found,
    antenna 2 interpolated between its own fixes; the stream's phi then follows the truth closely."""
    vehicle, model, series, stream = logs.load(EXAMPLE / "run.csv", EXAMPLE / "vehicle.toml")
    counts = dict(stream.counts)
    a2 = series["antenna_2"].values
    n_held = int(np.count_nonzero(np.all(a2[1:] == a2[:-1], axis=1)))
    assert n_held > 0 and counts["antenna_2 records held (the previous fix repeated, no new fix)"] == n_held
    assert any("no new fix" in n for n in stream.notes)


def test_gyro_and_doppler_channels_from_the_vehicle_file(tmp_path):
    """The example maps the log's gyro and GNSS velocity for the estimators: skid_steer_gyro_doppler; the
    report lists each signal as used (the SMO: not in its equations); a missing std is an error, a std
    without its signal too; use = "reference" leaves the plain skid_steer."""
    text = (EXAMPLE / "vehicle.toml").read_text()
    import re
    no_std = tmp_path / "no_std.toml"
    no_std.write_text(re.sub(r"(?m)^yaw_rate_std = .*$", "", text))
    with pytest.raises(logs.LogError, match=r"\[noise\]: missing key 'yaw_rate_std'"):
        logs.load_vehicle(no_std)
    ref = tmp_path / "reference.toml"
    ref.write_text(text.replace('time = "t_gyro"', 'time = "t_gyro"\nuse = "reference"')
                   .replace('use = "estimators"', 'use = "reference"'))
    with pytest.raises(logs.LogError, match=r"\[noise\] yaw_rate_std: yaw_rate_std is given but no estimator"):
        logs.load_vehicle(ref)
    ref.write_text(re.sub(r"(?m)^(yaw_rate_std|velocity_std) = .*$", "", ref.read_text()))
    assert logs.load_vehicle(ref).spec_name == "skid_steer"
    v = logs.load_vehicle(EXAMPLE / "vehicle.toml")
    assert v.spec_name == "skid_steer_gyro_doppler" and len(v.tuning.meas_std) == 6
    assert v.params["velocity_x"] == -0.3        # antenna 1's Doppler velocity (the default)
    r = estimate.estimate(EXAMPLE / "run.csv", EXAMPLE / "vehicle.toml", estimators="ekf,smo", out=tmp_path / "out",
                          stream_out=None)
    st = r["stream"]
    assert st.channels["yaw_rate"] == ("yaw_rate",) and st.channels["ground_speed"] == ("v_e", "v_n")
    m = r["model"]
    assert st.mask[:, m.measurements.index("yaw_rate")].mean() > 0.9   # 100 Hz gyro, 50 Hz steps
    assert 0.1 < st.mask[:, m.measurements.index("v_e")].mean() < 0.3  # 10 Hz GNSS
    report = (tmp_path / "out" / "report.md").read_text()
    assert "| yaw_rate | yaw_rate | yaw_rate | used | unused (not in its equations) |" in report
    assert "| ground_speed | ground_speed | v_e, v_n | used | unused (not in its equations) |" in report


@pytest.mark.parametrize("offset, lag_ms", [(-0.06, 0.0), (0.0, 60.0), (-0.16, -100.0)])
def test_gnss_fix_time_against_the_wheel_clock(tmp_path, offset, lag_ms):
    """The simulator logs the GNSS 60 ms after the fix (the example's time_offset -0.06 s): the lag the
    speeds' correlation measures is the latency the vehicle file does not declare, to a few ms, from the
    positions and from the Doppler velocity alike; beyond 20 ms it is a warning naming the fix."""
    veh = _vehicle(tmp_path, "time_offset = -0.06", f"time_offset = {offset}")
    _, _, _, stream = logs.load(EXAMPLE / "run.csv", veh)
    counts = dict(stream.counts)
    for sig in ("antenna_1", "ground_speed"):
        assert counts[f"signals.{sig}: lag behind the wheel clock, median ms"] == pytest.approx(lag_ms, abs=5)
    notes = [n for n in stream.notes if "lag the wheel clock" in n]
    if lag_ms == 0:
        assert notes == []
    else:
        assert len(notes) == 2 and all(n.startswith("warning: signals.") and "to time_offset in" in n for n in notes)


def test_gnss_clock_lag_of_a_shifted_copy():
    t = np.arange(0, 40, 0.02)
    v = np.clip(np.sin(0.7 * t) * 2, 0, None) + 0.3 * np.sin(2.1 * t)
    tg = np.arange(0.013, 40, 0.1)
    for lag in (-0.2, 0.0, 0.037, 0.3):
        centres, lags = gnss_clock_lag(t, v, tg, np.interp(tg - lag, t, v))
        assert lags.size == 3 and np.all(np.abs(lags - lag) < 2e-3)
    assert gnss_clock_lag(t, np.ones_like(t), tg, np.ones_like(tg))[1].size == 0  # constant speed: no timing


def _own_antenna_2_clock(tmp_path, antenna_2="antenna_2 = [0.3, 0.0]"):
    """The example log with antenna 2 on its own time column, 10 ms after antenna 1's."""
    import csv
    rows = list(csv.reader((EXAMPLE / "run.csv").open()))
    head = rows[0]
    it, ia = head.index("t_gnss"), head.index("ant2_lat")
    head.append("t_ant2")
    for r in rows[1:]:
        r.append(repr(float(r[it]) + 0.01) if r[it] and r[ia] else "")
    log = tmp_path / "run.csv"
    with log.open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    text = (EXAMPLE / "vehicle.toml").read_text().replace("antenna_2 = [0.3, 0.0]", antenna_2)
    i = text.index("[signals.antenna_2]")
    j = text.index('time = "t_gnss"', i)
    veh = tmp_path / "vehicle.toml"
    veh.write_text(text[:j] + 'time = "t_ant2"' + text[j + len('time = "t_gnss"'):])
    return log, veh


def test_antenna_distance_on_separate_timestamps(tmp_path):
    log, veh = _own_antenna_2_clock(tmp_path)
    _, _, _, stream = logs.load(log, veh)
    assert any("other timestamps than antenna_1" in n for n in stream.notes)
    assert not any("two antennas are" in n for n in stream.notes)
    log, veh = _own_antenna_2_clock(tmp_path, "antenna_2 = [0.55, 0.0]")
    with pytest.raises(logs.LogError, match=r"the vehicle file says 0.850 m"):
        logs.load(log, veh)
