"""The simulator's sensors, each at its own rate on the logger's clock, sampled from the 1 ms truth.

Every sample time is a whole number of milliseconds since the start of the run (``stamps``, int64);
the logger clock is :data:`LOG_EPOCH` + stamp / 1000 s. A sensor's errors are drawn from its own
random stream (``numpy.random.SeedSequence(seed).spawn``), so the noise of one sensor does not change
when another one is configured differently. With ``noise = "none"`` every random error is zero (no
white noise, bias, latency jitter or encoder phase); quantisation, rates, latency and the held
antenna stay, as they are properties of the sensors, not noise.

Skid-steer (:class:`SkidSteerSensors`):

- wheel encoders: the count ``floor(theta cpr / 2 pi + phase)`` of each side's wheel angle (``phase``
  uniform in [0, 1): where the count boundaries fall), sampled at ``encoder_rate``; the logged speed is
  the count difference over the sample interval (``2 pi dcount / (cpr dt)``, rad/s), the time
  convention of slipest (the input over ``(t[k-1], t[k]]``). The first sample (t = 0) gives no speed.
- commands: the commanded wheel speeds as the controller sent them (``command_rate``, held between).
- GNSS: fixes valid every ``1 / gnss_rate`` s, logged ``gnss_latency`` (+- ``gnss_jitter``, uniform in
  whole ms) later, each antenna's position with white noise ``antenna_std`` per axis (east, north);
  the second antenna fixes at ``antenna_2_rate`` only, and every record repeats its latest fix (valid
  at or before the record's) until the next: the held values of a moving-base receiver. Optional
  Doppler velocity of antenna 1 (east, north, ``doppler_std`` per axis), in the same record. The
  record also carries the fix's time of validity (``fix_ms``), as a receiver reports it.
  With ``noise = "gnss_markov"`` each antenna's position error also has a part correlated in time, as
  receivers' errors are (multipath, atmosphere, the receiver's own filtering): per antenna and axis a
  first-order Gauss-Markov process of std ``gnss_markov_std`` and time constant ``gnss_markov_tau``
  (defaults 0.03 m, 5 s), stationary from the first fix, sampled at that antenna's fixes:
  ``e_k = a e_{k-1} + sqrt(1 - a^2) std n_k``, ``a = exp(-dt / tau)``. The white part stays. The
  default noise model (``gaussian``) has white GNSS errors only.
- gyro: the true yaw rate plus a bias (turn-on ``gyro_bias_std`` plus a random walk of
  ``gyro_bias_walk`` rad/s/sqrt(s)) plus white noise of density ``gyro_noise_density`` rad/s/sqrt(Hz)
  (std ``density sqrt(rate)`` per sample), at ``gyro_rate``.

Single-wheel rig (:class:`RigSensors`): the carriage's encoder (its speed as a count difference at
``speed_rate``, the step stream), the wheel's encoder (its cumulative angle from the counts at the
same clock), the carriage position transducer (white noise ``position_std``, ``position_rate``,
``position_latency``), the commanded wheel speed; the wheel plane's heading is the rig's geometry (0).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .vehicles import BASE_DT, unit

#: s, the logger clock's value at the start of every run (a recent Unix time, as bags carry).
LOG_EPOCH = 1_700_000_000
NOISE_MODELS = ("gaussian", "gnss_markov", "none")


def period_ms(rate: float, what: str) -> int:
    """A sensor's period in whole base steps (ms); its rate must give one."""
    p = 1.0 / (rate * BASE_DT)
    if not (rate > 0 and abs(p - round(p)) < 1e-9 and round(p) >= 1):
        raise ValueError(f"{what}: rate {rate} Hz is not a whole number of {BASE_DT * 1e3:g} ms periods")
    return int(round(p))


@dataclasses.dataclass
class Stream:
    """One sensor's samples: stamps (ms since the start, on the logger clock) and named columns."""

    name: str
    stamps: np.ndarray                 # int64 ms
    columns: dict[str, np.ndarray]

    @property
    def n(self) -> int:
        return int(self.stamps.size)


@dataclasses.dataclass(frozen=True)
class SkidSteerSensors:
    encoder_rate: float = unit(50.0, "Hz")
    encoder_cpr: int = 2048                        # counts per wheel revolution
    command_rate: float = unit(20.0, "Hz")
    gnss_rate: float = unit(10.0, "Hz")
    gnss_latency: float = unit(0.06, "s")          # from a fix's time of validity to its log stamp
    gnss_jitter: float = unit(0.004, "s")          # the latency varies by up to +- this
    antenna_std: float = unit(0.02, "m")           # per axis
    antenna_1: tuple[float, float] = unit((-0.3, 0.0), "m")   # body position (x forward, y left)
    antenna_2: tuple[float, float] = unit((0.3, 0.0), "m")
    antenna_2_rate: float = unit(4.0, "Hz")        # the second antenna's own fixes
    doppler_std: float | None = unit(0.03, "m/s")  # per axis; None: no Doppler velocity
    gyro_rate: float = unit(100.0, "Hz")
    gyro_bias_std: float = unit(0.005, "rad/s")
    gyro_bias_walk: float = unit(2e-4, "rad/s/sqrt(s)")
    gyro_noise_density: float = unit(3e-4, "rad/s/sqrt(Hz)")
    gnss_markov_std: float = unit(0.03, "m")       # noise "gnss_markov": the correlated part, per antenna and axis
    gnss_markov_tau: float = unit(5.0, "s")        # its time constant

    def __post_init__(self):
        if not (self.gnss_markov_std >= 0 and self.gnss_markov_tau > 0):
            raise ValueError("gnss_markov_std must be >= 0 and gnss_markov_tau > 0")
        for name in ("encoder_rate", "command_rate", "gnss_rate", "antenna_2_rate", "gyro_rate"):
            period_ms(getattr(self, name), name)
        if not 0 <= self.gnss_jitter <= self.gnss_latency < 1 / self.gnss_rate - self.gnss_jitter:
            raise ValueError("gnss_latency +- gnss_jitter must be >= 0 and shorter than the fix period")
        if math.dist(self.antenna_1, self.antenna_2) == 0:
            raise ValueError("the two antennas must be mounted at different body positions")


@dataclasses.dataclass(frozen=True)
class RigSensors:
    speed_rate: float = unit(100.0, "Hz")         # carriage and wheel encoders (the step stream)
    carriage_counts_per_m: float = unit(20000.0, "1/m")
    wheel_cpr: int = 4096                          # counts per wheel revolution
    command_rate: float = unit(20.0, "Hz")
    position_rate: float = unit(25.0, "Hz")
    position_latency: float = unit(0.01, "s")
    position_std: float = unit(0.001, "m")

    def __post_init__(self):
        for name in ("speed_rate", "command_rate", "position_rate"):
            period_ms(getattr(self, name), name)


def _rngs(seed: int, n: int):
    return [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(n)]


def gauss_markov(rng, t: np.ndarray, std: float, tau: float, n_axes: int = 2) -> np.ndarray:
    """(len(t), n_axes) samples at the times ``t`` (s, increasing) of a stationary first-order Gauss-Markov
    process of std ``std`` and time constant ``tau`` (exact discretisation between the samples)."""
    e = np.empty((t.size, n_axes))
    n = rng.standard_normal((t.size, n_axes))
    if t.size:
        e[0] = std * n[0]
    a = np.exp(-np.diff(t) / tau)
    for k in range(1, t.size):
        e[k] = a[k - 1] * e[k - 1] + math.sqrt(1 - a[k - 1] ** 2) * std * n[k]
    return e


def _counts(theta, cpr, phase):
    return np.floor(theta * cpr / (2 * math.pi) + phase).astype(np.int64)


def _encoder(theta_ms, period, cpr, phase):
    """Stamps (from one period on), counts and count-difference speeds of one or more wheel angles (K, c)."""
    idx = np.arange(0, theta_ms.shape[0], period)
    counts = _counts(theta_ms[idx], cpr, phase)
    speed = np.diff(counts, axis=0) * (2 * math.pi / cpr) / (period * BASE_DT)
    return idx[1:].astype(np.int64), counts[1:], speed


def _held_commands(commands_ms, period):
    """(stamps, values) of the commands as sent: every ``period`` ms, the value held until the next."""
    idx = np.arange(0, commands_ms.shape[0], period)
    return idx.astype(np.int64), commands_ms[idx]


def skid_steer_streams(run, sensors: SkidSteerSensors, seed: int, noise: str) -> dict[str, Stream]:
    """The sensors' streams of a skid-steer run (``run.states`` at every ms, ``run.commands`` per ms)."""
    quiet = noise == "none"
    r_enc, r_gnss, r_a1, r_a2, r_dop, r_gyro = _rngs(seed, 6)
    S = run.states
    ix = {n: j for j, n in enumerate(run.state_names)}
    K = S.shape[0]
    out = {}

    phase = np.zeros(2) if quiet else r_enc.uniform(0, 1, 2)
    p = period_ms(sensors.encoder_rate, "encoder_rate")
    st, counts, speed = _encoder(S[:, [ix["theta_l"], ix["theta_r"]]], p, sensors.encoder_cpr, phase)
    out["wheels"] = Stream("wheels", st, {"count_l": counts[:, 0], "count_r": counts[:, 1],
                                          "w_l": speed[:, 0], "w_r": speed[:, 1]})

    st, cmd = _held_commands(run.commands, period_ms(sensors.command_rate, "command_rate"))
    out["commands"] = Stream("commands", st, {"cmd_l": cmd[:, 0], "cmd_r": cmd[:, 1]})

    # GNSS: validity times, log stamps with latency
    pg = period_ms(sensors.gnss_rate, "gnss_rate")
    valid = np.arange(0, K, pg)
    lat_ms = int(round(sensors.gnss_latency / BASE_DT))
    jit = int(round(sensors.gnss_jitter / BASE_DT))
    jitter = np.zeros(valid.size, dtype=np.int64) if quiet or jit == 0 else r_gnss.integers(-jit, jit + 1, valid.size)
    stamps = valid + lat_ms + jitter
    keep = stamps < K                      # a fix logged after the end of the run is not in the log
    valid, stamps = valid[keep], stamps[keep]

    def antenna(body, t_idx):
        bx, by = body
        Xa, Ya, pa = S[t_idx, ix["X"]], S[t_idx, ix["Y"]], S[t_idx, ix["phi"]]
        return np.column_stack([Xa + np.cos(pa) * bx - np.sin(pa) * by, Ya + np.sin(pa) * bx + np.cos(pa) * by])

    sig = 0.0 if quiet else sensors.antenna_std
    a1 = antenna(sensors.antenna_1, valid) + sig * r_a1.standard_normal((valid.size, 2))
    p2 = period_ms(sensors.antenna_2_rate, "antenna_2_rate")
    valid2 = np.arange(0, K, p2)
    fixes2 = antenna(sensors.antenna_2, valid2) + sig * r_a2.standard_normal((valid2.size, 2))
    if noise == "gnss_markov":          # their own streams: the white errors stay those of "gaussian"
        r_m1, r_m2 = _rngs(seed, 9)[7:]
        a1 = a1 + gauss_markov(r_m1, valid * BASE_DT, sensors.gnss_markov_std, sensors.gnss_markov_tau)
        fixes2 = fixes2 + gauss_markov(r_m2, valid2 * BASE_DT, sensors.gnss_markov_std, sensors.gnss_markov_tau)
    latest = np.searchsorted(valid2, valid, side="right") - 1       # the latest antenna-2 fix at or before
    a2 = fixes2[latest]
    cols = {"fix_ms": valid.astype(np.int64), "ant1_e": a1[:, 0], "ant1_n": a1[:, 1],
            "ant2_e": a2[:, 0], "ant2_n": a2[:, 1]}
    if sensors.doppler_std is not None:
        vx, vy, yaw = S[valid, ix["v_x"]], S[valid, ix["v_y"]], S[valid, ix["yaw_rate"]]
        c, s = np.cos(S[valid, ix["phi"]]), np.sin(S[valid, ix["phi"]])
        bx, by = sensors.antenna_1
        bvx, bvy = vx - yaw * by, vy + yaw * bx                      # antenna velocity in the body frame
        sd = 0.0 if quiet else sensors.doppler_std
        dn = sd * r_dop.standard_normal((valid.size, 2))
        cols["vel_e"] = c * bvx - s * bvy + dn[:, 0]
        cols["vel_n"] = s * bvx + c * bvy + dn[:, 1]
    out["gnss"] = Stream("gnss", stamps.astype(np.int64), cols)

    pgy = period_ms(sensors.gyro_rate, "gyro_rate")
    idx = np.arange(pgy, K, pgy)
    out["gyro"] = Stream("gyro", idx.astype(np.int64),
                         {"gyro_z": S[idx, ix["yaw_rate"]] + run.gyro_bias[idx]
                          + (0.0 if quiet else sensors.gyro_noise_density * math.sqrt(sensors.gyro_rate))
                          * r_gyro.standard_normal(idx.size)})
    return out


def gyro_bias(K: int, sensors: SkidSteerSensors, seed: int, noise: str) -> np.ndarray:
    """The gyro's bias at every ms (rad/s): turn-on value plus a random walk (its own random stream)."""
    if noise == "none":
        return np.zeros(K)
    rng = _rngs(seed, 7)[6]
    b0 = sensors.gyro_bias_std * rng.standard_normal()
    steps = sensors.gyro_bias_walk * math.sqrt(BASE_DT) * rng.standard_normal(K)
    steps[0] = 0.0
    return b0 + np.cumsum(steps)


def rig_streams(run, sensors: RigSensors, seed: int, noise: str) -> dict[str, Stream]:
    quiet = noise == "none"
    r_car, r_wheel, r_pos = _rngs(seed, 3)
    S = run.states
    ix = {n: j for j, n in enumerate(run.state_names)}
    K = S.shape[0]
    p = period_ms(sensors.speed_rate, "speed_rate")
    # the carriage encoder counts the carriage position (counts per metre, its own phase)
    phase_c = 0.0 if quiet else r_car.uniform()
    idx = np.arange(0, K, p)
    cc = np.floor(S[idx, ix["X"]] * sensors.carriage_counts_per_m + phase_c).astype(np.int64)
    speed = np.diff(cc) / sensors.carriage_counts_per_m / (p * BASE_DT)
    phase_w = 0.0 if quiet else r_wheel.uniform()
    wc = _counts(S[idx, ix["theta"]], sensors.wheel_cpr, phase_w)
    wc = wc - wc[0]                       # the wheel's encoder starts from 0 at the start of the log
    wheel_speed = np.diff(wc) * (2 * math.pi / sensors.wheel_cpr) / (p * BASE_DT)
    out = {"encoders": Stream("encoders", idx[1:].astype(np.int64), {
        "carriage_count": cc[1:], "carriage_speed": speed, "heading": np.zeros(idx.size - 1),
        "wheel_count": wc[1:], "wheel_angle": wc[1:] * (2 * math.pi / sensors.wheel_cpr), "wheel_speed": wheel_speed})}
    st, cmd = _held_commands(run.commands[:, :1], period_ms(sensors.command_rate, "command_rate"))
    out["commands"] = Stream("commands", st, {"cmd": cmd[:, 0]})
    pp = period_ms(sensors.position_rate, "position_rate")
    valid = np.arange(0, K, pp)
    stamps = valid + int(round(sensors.position_latency / BASE_DT))
    valid, stamps = valid[stamps < K], stamps[stamps < K]
    sig = 0.0 if quiet else sensors.position_std
    out["position"] = Stream("position", stamps.astype(np.int64),
                             {"x": S[valid, ix["X"]] + sig * r_pos.standard_normal(valid.size)})
    return out
