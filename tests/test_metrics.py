"""Metrics against hand-computed values."""

import math

import numpy as np
import pytest

from slipest.models.metrics import range_index, relative_rms_pct, rmse, slip_range_table


def test_rmse_hand_computed():
    assert rmse([1.0, 2.0, 3.0], [1.0, 2.0, 5.0]) == pytest.approx(math.sqrt(4 / 3))
    assert rmse(np.zeros((2, 3)), np.ones((2, 3))) == pytest.approx(1.0)
    assert rmse([0.5], [0.5]) == 0.0


def test_rmse_angle_wraps():
    # pi - 0.1 and -pi + 0.1 are 0.2 rad apart, not 2 pi - 0.2
    assert rmse([math.pi - 0.1], [-math.pi + 0.1], angle=True) == pytest.approx(0.2)
    assert rmse([math.pi - 0.1], [-math.pi + 0.1]) == pytest.approx(2 * math.pi - 0.2)


def test_rmse_rejects_bad_input_and_propagates_nan():
    with pytest.raises(ValueError):
        rmse([1.0, 2.0], [1.0])
    with pytest.raises(ValueError):
        rmse([], [])
    assert math.isnan(rmse([np.nan, 1.0], [0.0, 1.0]))


def test_relative_rms_pct_hand_computed():
    # errors 0.01, -0.01, 0.02: RMS = sqrt(0.0006/3) = 0.014142; mean |true| = 0.1
    v = relative_rms_pct([0.11, 0.09, 0.12], [0.1, 0.1, 0.1])
    assert v == pytest.approx(100 * math.sqrt(0.0006 / 3) / 0.1)
    # mean of |true|, not of true: [-0.2, 0.2] has mean |.| 0.2
    assert relative_rms_pct([-0.1, 0.1], [-0.2, 0.2]) == pytest.approx(50.0)
    assert math.isnan(relative_rms_pct([0.1], [0.0]))


def test_slip_range_table_hand_computed():
    true = [0.05, 0.05, 0.15, 0.25, 0.9, -0.1]
    est = [0.06, 0.04, 0.18, 0.25, 0.8, 0.0]
    ranges = [(0.0, 0.1), (0.1, 0.2), (0.2, 0.3), (0.3, 0.4), (0.7, 0.9)]
    rows = slip_range_table(true, est, ranges)
    assert [r["range"] for r in rows] == ranges
    assert [r["n"] for r in rows] == [2, 1, 1, 0, 1]   # -0.1 (braking) is in no range
    assert rows[0]["rmse"] == pytest.approx(0.01)
    assert rows[0]["relative_pct"] == pytest.approx(20.0)
    assert rows[1]["rmse"] == pytest.approx(0.03)
    assert rows[1]["relative_pct"] == pytest.approx(20.0)
    assert rows[2]["rmse"] == 0.0 and rows[2]["relative_pct"] == 0.0
    assert math.isnan(rows[3]["rmse"]) and math.isnan(rows[3]["relative_pct"])
    # 0.9 equals the top of the last range: counted there
    assert rows[4]["rmse"] == pytest.approx(0.1)
    assert rows[4]["relative_pct"] == pytest.approx(100 * 0.1 / 0.9)


def test_range_boundaries_half_open():
    ranges = [(0.0, 0.1), (0.1, 0.2)]
    np.testing.assert_array_equal(range_index([0.0, 0.1, 0.2, 0.2000001, -1e-9], ranges), [0, 1, 1, -1, -1])
    with pytest.raises(ValueError):
        range_index([0.0], [(0.2, 0.1)])


def test_group_by_other_variable():
    # slip angle errors tabulated by the true longitudinal slip's range (paper 000 Table 2)
    slip = [0.05, 0.15, 0.15]
    delta_true = [0.5, 1.0, 1.0]
    delta_est = [0.4, 1.0, 1.2]
    rows = slip_range_table(delta_true, delta_est, [(0.0, 0.1), (0.1, 0.2)], group_by=slip)
    assert [r["n"] for r in rows] == [1, 2]
    assert rows[0]["rmse"] == pytest.approx(0.1)
    assert rows[0]["relative_pct"] == pytest.approx(20.0)
    assert rows[1]["rmse"] == pytest.approx(math.sqrt(0.04 / 2))
    assert rows[1]["relative_pct"] == pytest.approx(100 * math.sqrt(0.02) / 1.0)
    with pytest.raises(ValueError):
        slip_range_table(delta_true, delta_est, [(0.0, 0.1)], group_by=[0.0])
