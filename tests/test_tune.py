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
