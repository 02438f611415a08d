"""A vehicle simulator that is not the estimators' model: logs with truth for testing the estimators.

The estimators' models (:mod:`slipest.models.skid_steer`, :mod:`slipest.models.single_wheel`) are
kinematic: slips are states that drift. Here the slips come out of dynamics: a traction curve per
terrain (:mod:`.traction`), force and moment balances with the vehicle's mass and inertia and motors
with a speed loop, a lag and a torque limit (:mod:`.vehicles`), integrated at 1 ms; sensors at their
own rates with their own errors (:mod:`.sensors`); scenarios of starts, stops, turns and spirals over
terrains in sequence (:mod:`.catalogue`).

    run = simulate("sim_start_stop", seed=0)        # a SimRun: truth at 1 ms, the sensors' streams
    sc = make_scenario("sim_start_stop", seed=0)    # a models.scenarios.Scenario for the estimators

Truth, as the estimators' models define the slips (their docstrings), with the wheels' *actual*
speeds (not the commanded ones):

- skid-steer: ``i_l = 1 - v_l / (R w_l)``, ``i_r = 1 - v_r / (R w_r)`` with ``v_l, v_r = v_x -+ track / 2
  yaw_rate`` the longitudinal speeds of the two sides' centres and ``w_l, w_r`` the sides' wheel
  speeds; ``alpha = atan(v_y / v_x)`` of the body velocity at the geometric centre (0 where v_x = 0).
  Then the estimators' kinematics hold exactly for the truth: ``(v_l + v_r) / 2 = v_x`` and
  ``(v_r - v_l) / track = yaw_rate``. A slip is undefined (NaN in the truth file, 0 in the scenario's
  ``x_true``, not scored by ``slipest compare``) where the estimators call it unobservable:
  ``|w| <= min_wheel_speed`` of the side (both sides' mean for alpha);
- single wheel: ``i = 1 - x' / (R w)`` (carriage speed x', wheel speed w), ``delta = 0`` (the linear
  rig); undefined where ``|x'| <= min_speed``.

:func:`make_scenario` gives the estimators what ``slipest estimate`` gives them from the log with
``alignment = "nearest"``: one step per wheel-encoder sample, the measured encoder speeds as input,
each GNSS record (its logged stamp less the receiver's nominal latency, as the vehicle file's
``time_offset`` has it; the jitter stays) attached to the nearest step and turned into a
pose by the two antennas (:func:`~slipest.models.skid_steer.pose_from_antennas`, the second one
as held), the stream starting at the first step with a fix. (The rig likewise: the carriage encoder's
steps, the position transducer attached, the wheel encoder's angle at every step.)

Seeds draw the sensors' errors only; the truth does not depend on the seed.
"""

from __future__ import annotations

import dataclasses
import math
from functools import lru_cache

import numpy as np

from ..estimator import DEFAULT_TUNING
from ..model import wrap_angle
from ..skid_steer import pose_from_antennas
from .catalogue import SIM_SCENARIOS, SPECS, SimSpec, spec
from .sensors import (LOG_EPOCH, NOISE_MODELS, RigSensors, SkidSteerSensors, Stream, gyro_bias, period_ms,
                      rig_streams, skid_steer_streams)
from .traction import TERRAINS, Terrain, TerrainPlan, terrain
from .vehicles import BASE_DT, RIG_STATES, SKID_STATES, SingleWheelRig, SkidSteerVehicle, integrate, ms_to_s

#: Start-up settling: the time after a start until a slip's RMS error over the next SETTLE_HOLD seconds
#: falls under SETTLE_THRESHOLD (issue: "the time for the slip error to fall under 0.05 after a start").
SETTLE_THRESHOLD = 0.05
SETTLE_HOLD = 1.0
#: s, a start is the command leaving zero after standing at least this long.
MIN_STANDSTILL = 0.5


@dataclasses.dataclass
class SimRun:
    """One simulated run: the truth at every ms, the commands, the sensors' streams."""

    spec: SimSpec
    seed: int
    noise: str
    duration: float
    state_names: tuple[str, ...]
    states: np.ndarray          # (K, nx), row k at k ms
    commands: np.ndarray        # (K - 1, 2): the actuators' inputs over (k, k + 1] ms
    gyro_bias: np.ndarray       # (K,) rad/s (zeros for the rig)
    streams: dict[str, Stream] = dataclasses.field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def K(self) -> int:
        return self.states.shape[0]

    def state(self, name: str, idx=slice(None)) -> np.ndarray:
        return self.states[idx, self.state_names.index(name)]

    def model(self):
        """The estimators' model of this vehicle (its nominal geometry)."""
        from .. import get_model
        v = self.spec.vehicle
        if self.spec.kind == "skid_steer":
            a = self.spec.sensors.antenna_1     # the Doppler velocity is antenna 1's
            return get_model("skid_steer_gyro_doppler", r=v.radius, b=v.track, velocity_x=a[0], velocity_y=a[1])
        return get_model("single_wheel", r=v.radius)

    def slips(self, idx=slice(None)) -> dict[str, np.ndarray]:
        """The true slips at the ms indices ``idx`` (module docstring), NaN where undefined."""
        m = self.model().spec
        v = self.spec.vehicle
        if self.spec.kind == "skid_steer":
            vx, vy, yaw = self.state("v_x", idx), self.state("v_y", idx), self.state("yaw_rate", idx)
            w_l, w_r = self.state("w_l", idx), self.state("w_r", idx)
            out = {}
            for name, w, vs in (("i_l", w_l, vx - v.track / 2 * yaw), ("i_r", w_r, vx + v.track / 2 * yaw)):
                ok = np.abs(w) > m.min_wheel_speed
                out[name] = np.where(ok, 1 - vs / (v.radius * np.where(ok, w, 1.0)), np.nan)
            ok = np.abs(w_l + w_r) / 2 > m.min_wheel_speed
            alpha = np.arctan(vy / np.where(vx == 0, 1.0, vx)) * (vx != 0)
            out["alpha"] = np.where(ok, alpha, np.nan)
            return out
        xd, w = self.state("v", idx), self.state("w", idx)
        ok = (np.abs(xd) > m.min_speed) & (w != 0)
        return {"i": np.where(ok, 1 - xd / (v.radius * np.where(ok, w, 1.0)), np.nan),
                "delta": np.where(ok, 0.0, np.nan)}

    def terrain_names(self, idx=slice(None)) -> list[str]:
        d = self.state("distance" if self.spec.kind == "skid_steer" else "X", idx)
        starts = np.array([s for s, _ in self.spec.plan.segments])
        j = np.searchsorted(starts, np.atleast_1d(d), side="right") - 1
        return [self.spec.plan.segments[k][1] for k in j]

    def truth(self, idx) -> dict[str, np.ndarray]:
        """Every true state, the slips, the terrain and (skid-steer) the gyro bias at the ms indices ``idx``."""
        cols = {n: self.states[idx, j].copy() for j, n in enumerate(self.state_names)}
        if "phi" in cols:
            cols["phi"] = np.asarray(wrap_angle(cols["phi"]))
        cols.update(self.slips(idx))
        if self.spec.kind == "skid_steer":
            cols["gyro_bias"] = self.gyro_bias[idx]
        cols["terrain"] = np.array(self.terrain_names(idx))
        return cols

    def moving_segments(self) -> list[tuple[float, float]]:
        """(start, end) s of each start from rest: the command leaves zero after standing at least
        MIN_STANDSTILL, until it is zero again (or the run ends)."""
        on = np.any(self.commands != 0, axis=1) if self.spec.kind == "skid_steer" else self.commands[:, 0] != 0
        out, k, K = [], 0, on.size
        while k < K:
            if on[k]:
                j = k
                while j < K and on[j]:
                    j += 1
                if k * BASE_DT >= MIN_STANDSTILL and not np.any(on[max(0, k - int(MIN_STANDSTILL / BASE_DT)):k]):
                    out.append((float(ms_to_s(k)), float(ms_to_s(j))))
                k = j
            else:
                k += 1
        return out


def _duration(spec: SimSpec, duration) -> float:
    if duration is None:
        return spec.duration
    try:
        d = float(duration)
    except (TypeError, ValueError):
        raise ValueError(f"duration must be a number of seconds > 0, got {duration!r}") from None
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"duration must be finite and > 0 s, got {duration}")
    if d < 1.0:
        raise ValueError(f"duration must be at least 1 s (a few GNSS fixes), got {d:g}")
    return d


def _commands(spec: SimSpec, K: int) -> np.ndarray:
    """The actuators' inputs per ms step (K - 1, 2) from the key frames (module docstring of .catalogue)."""
    f = np.array(spec.keyframes, dtype=float)
    ms = np.arange(K - 1)
    period = period_ms(spec.sensors.command_rate, "command_rate")
    sent = (ms // period) * period * BASE_DT           # the command in force: the latest one sent
    a = np.interp(sent, f[:, 0], f[:, 1])
    b = np.interp(sent, f[:, 0], f[:, 2])
    if spec.kind == "skid_steer":
        v = spec.vehicle
        return np.column_stack([(a - b * v.track / 2) / v.radius, (a + b * v.track / 2) / v.radius])
    return np.column_stack([a, np.interp(ms * BASE_DT, f[:, 0], f[:, 2])])   # wheel as sent, drawbar continuous


@lru_cache(maxsize=16)
def _truth(name: str, duration: float):
    sp = spec(name)
    K = int(round(duration / BASE_DT)) + 1
    commands = _commands(sp, K)
    names = SKID_STATES if sp.kind == "skid_steer" else RIG_STATES
    x0 = np.zeros(len(names))
    if sp.kind == "skid_steer":
        x0[names.index("phi")] = sp.heading0
    states = integrate(sp.vehicle, x0, commands, sp.plan)
    if not np.all(np.isfinite(states)):
        raise FloatingPointError(f"{name}: the simulation diverged")   # a bug, not a user error
    states.setflags(write=False)
    commands.setflags(write=False)
    return names, states, commands


def simulate(name: str, seed: int = 0, duration: float | None = None, noise: str = "gaussian") -> SimRun:
    """Run simulator scenario ``name`` (:data:`SIM_SCENARIOS`) for ``duration`` s (default: the scenario's),
    the sensors' errors drawn from ``seed`` (``noise = "none"``: without random errors; ``"gnss_markov"``:
    the GNSS errors also correlated in time, :mod:`.sensors`)."""
    sp = spec(name)
    if noise not in NOISE_MODELS or (noise == "gnss_markov" and sp.kind != "skid_steer"):
        valid = NOISE_MODELS if sp.kind == "skid_steer" else tuple(n for n in NOISE_MODELS if n != "gnss_markov")
        raise ValueError(f"noise model {noise!r} is not valid for {name}; valid: {', '.join(valid)}")
    d = _duration(sp, duration)
    names, states, commands = _truth(name, d)
    if sp.kind == "skid_steer":
        bias = gyro_bias(states.shape[0], sp.sensors, seed, noise)
        run = SimRun(sp, int(seed), noise, d, names, states, commands, bias)
        run.streams = skid_steer_streams(run, sp.sensors, seed, noise)
    else:
        run = SimRun(sp, int(seed), noise, d, names, states, commands, np.zeros(states.shape[0]))
        run.streams = rig_streams(run, sp.sensors, seed, noise)
    return run


# -- the estimators' view ---------------------------------------------------------------------------

def attach_nearest(steps: np.ndarray, stamps: np.ndarray, max_attach: float) -> np.ndarray:
    """Per step the index of the sample attached to it (-1: none), as ``slipest estimate`` attaches
    (``alignment = "nearest"``): each sample to the nearer of the two steps around its stamp (the
    earlier one on a tie), within ``max_attach``; of two samples on one step the nearer one."""
    owner = np.full(steps.size, -1)
    dist = np.full(steps.size, np.inf)
    j = np.searchsorted(steps, stamps)
    for i, tau in enumerate(stamps):
        cands = [k for k in (j[i] - 1, j[i]) if 0 <= k < steps.size]
        k = min(cands, key=lambda kk: abs(steps[kk] - tau))
        d = abs(steps[k] - tau)
        if d <= max_attach and d < dist[k]:
            owner[k], dist[k] = i, d
    return owner


#: s, as ``slipest estimate``'s default [sync] max_interp_span (slipest.logs.SYNC_DEFAULTS).
MAX_INTERP_SPAN = 0.25


def gnss_pose(run: SimRun) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X, Y, phi) of each GNSS record from its two antennas (paper 001 eqs (3)-(4)), as ``slipest
    estimate`` reads the log: a record repeating antenna 2's previous value exactly carries no new fix,
    antenna 2 is interpolated there (in record time) between its own fixes, over at most twice their
    median period (or MAX_INTERP_SPAN if longer); NaN where it cannot be."""
    gnss = run.streams["gnss"]
    g = gnss.columns
    s = run.spec.sensors
    a2 = np.column_stack([g["ant2_e"], g["ant2_n"]])
    held = np.zeros(len(a2), dtype=bool)
    held[1:] = np.all(a2[1:] == a2[:-1], axis=1)
    if np.any(held):
        t = ms_to_s(gnss.stamps)
        tf, af = t[~held], a2[~held]
        span = max(MAX_INTERP_SPAN, 2 * float(np.median(np.diff(tf))))
        j = np.clip(np.searchsorted(tf, t), 1, tf.size - 1)
        w = (t - tf[j - 1]) / (tf[j] - tf[j - 1])
        interp = af[j - 1] + w[:, None] * (af[j] - af[j - 1])
        ok = (t >= tf[0]) & (t <= tf[-1]) & (tf[j] - tf[j - 1] <= span)
        a2 = np.where(held[:, None], np.where(ok[:, None], interp, np.nan), a2)
    return pose_from_antennas(np.column_stack([g["ant1_e"], g["ant1_n"]]), a2, s.antenna_1, s.antenna_2)


def meas_std(run: SimRun) -> np.ndarray:
    """The honest R of the estimators' measurements (as the vehicle file written for the run states it)."""
    s = run.spec.sensors
    if run.spec.kind == "skid_steer":
        sig = s.antenna_std
        # The filters take the wheel speeds as exact, so a channel that the model predicts from them also
        # sees their noise: an encoder speed (a count difference) is off by the difference of two
        # quantisation errors, std (2 pi / cpr) * rate / sqrt(6) per wheel; through the model that is
        # r sigma_w sqrt(2) / b on the yaw rate and r sigma_w / sqrt(2) on the speed.
        v = run.spec.vehicle
        sigma_w = 2 * math.pi / s.encoder_cpr * s.encoder_rate / math.sqrt(6)
        yaw_in, speed_in = v.radius * sigma_w * math.sqrt(2) / v.track, v.radius * sigma_w / math.sqrt(2)
        gyro = math.hypot(s.gyro_noise_density * math.sqrt(s.gyro_rate), yaw_in)   # the bias is a state
        doppler = math.hypot(s.doppler_std if s.doppler_std is not None else DEFAULT_TUNING["skid_steer"].meas_std[4],
                             speed_in)
        return np.array([sig / math.sqrt(2), sig / math.sqrt(2), math.sqrt(2) * sig / math.dist(s.antenna_1, s.antenna_2),
                         gyro, doppler, doppler])
    return np.array([s.position_std, s.position_std, wheel_angle_std(s)])


def wheel_angle_std(sensors: RigSensors) -> float:
    """rad: the std of an encoder angle's quantisation (uniform over one count)."""
    return 2 * math.pi / sensors.wheel_cpr / math.sqrt(12)


#: The skid-steer's wheel signals: the encoders' speeds, or the commanded speeds as the controller sent them.
WHEEL_SIGNALS = ("encoder", "command")


def make_scenario(name: str, noise: str = "gaussian", seed: int = 0, duration: float | None = None,
                  wheels: str = "encoder"):
    """The run as a :class:`~slipest.models.scenarios.Scenario` (module docstring: what the estimators get).

    ``wheels = "command"`` (skid-steer): the steps and the input are the commanded wheel speeds at the
    command rate, as a log whose wheel signals are commands gives them (raw: the lag is the estimator
    side's, :mod:`slipest.models.command`); ``extras["command_lag"]``: the drives' lag per input (s).

    ``extras``: ``run`` (the :class:`SimRun`), ``step_ms`` (each step's ms index), ``starts`` ((start, end)
    s of each start from rest, on the scenario's time axis), ``terrain`` (per step), ``slips`` (the true
    slips per step, NaN where undefined).
    """
    from ..scenarios import Scenario

    if wheels not in WHEEL_SIGNALS:
        raise ValueError(f"wheels: expected one of {', '.join(WHEEL_SIGNALS)}, got {wheels!r}")
    run = simulate(name, seed=seed, duration=duration, noise=noise)
    model = run.model()
    command_lag = None
    if wheels == "command" and run.spec.kind != "skid_steer":
        raise ValueError(f"{name}: commanded wheel speeds as the input are for the skid-steer scenarios")
    if run.spec.kind == "skid_steer":
        if wheels == "command":
            cmd = run.streams["commands"]
            steps = cmd.stamps
            U = np.column_stack([cmd.columns["cmd_l"], cmd.columns["cmd_r"]])
            command_lag = (run.spec.vehicle.motor_lag,) * 2
        else:
            enc = run.streams["wheels"]
            steps = enc.stamps
            U = np.column_stack([enc.columns["w_l"], enc.columns["w_r"]])
        Z = np.full((steps.size, model.nz), np.nan)
        gnss = run.streams["gnss"]
        period = float(np.median(np.diff(steps)))
        # the vehicle file's time_offset on the GNSS signals: the receiver's nominal latency (its jitter stays)
        latency_ms = int(round(run.spec.sensors.gnss_latency / BASE_DT))
        owner = attach_nearest(steps, gnss.stamps - latency_ms, period)
        pose = np.column_stack(gnss_pose(run))
        got = owner >= 0
        if "vel_e" in gnss.columns:   # the GNSS velocity: its own channels, also where the pose is not
            Z[got, 4] = gnss.columns["vel_e"][owner[got]]
            Z[got, 5] = gnss.columns["vel_n"][owner[got]]
        owner[got & ~np.all(np.isfinite(pose[np.maximum(owner, 0)]), axis=1)] = -1   # no antenna 2 there
        got = owner >= 0
        Z[got, :3] = pose[owner[got]]
        gyro = run.streams["gyro"]
        g_owner = attach_nearest(steps, gyro.stamps, period)
        Z[g_owner >= 0, 3] = gyro.columns["gyro_z"][g_owner[g_owner >= 0]]
        U_true = np.column_stack([run.state("w_l", steps), run.state("w_r", steps)])
    else:
        enc = run.streams["encoders"]
        steps = enc.stamps
        U = np.column_stack([enc.columns["carriage_speed"], enc.columns["heading"]])
        Z = np.full((steps.size, 3), np.nan)
        pos = run.streams["position"]
        owner = attach_nearest(steps, pos.stamps, float(np.median(np.diff(steps))))
        Z[owner >= 0, 0] = pos.columns["x"][owner[owner >= 0]]
        Z[:, 2] = enc.columns["wheel_angle"]
        U_true = np.column_stack([run.state("v", steps), np.zeros(steps.size)])
    mask = np.isfinite(Z).astype(float)
    k0 = int(np.argmax(owner >= 0))                   # the stream starts at its first complete measurement
    steps, U, Z, mask, U_true = steps[k0:], U[k0:], Z[k0:], mask[k0:], U_true[k0:]
    t = ms_to_s(steps - steps[0])
    truth = run.truth(steps)
    if "gyro_bias" in truth:
        truth["b_g"] = truth["gyro_bias"]   # the skid-steer model's gyro-bias state
    # the model's states from the truth (the rig's Y: 0); undefined slips 0 (not scored)
    x_true = np.column_stack([np.nan_to_num(truth[n], nan=0.0) if n in truth else np.zeros(steps.size)
                              for n in model.states])
    t_first = float(ms_to_s(steps[0]))
    starts = [(a - t_first, b - t_first) for a, b in run.moving_segments() if a >= t_first]
    extras = {"run": run, "step_ms": steps, "starts": starts, "terrain": truth["terrain"], "command_lag": command_lag,
              "slips": {n: truth[n] for n in model.spec.slip_states},
              "Z_true": model.h.map(steps.size)(x_true.T, U_true.T, model.p).full().T}
    return Scenario(name=name, paper="sim", description=run.spec.description, model=model, t=t, U=U, Z=Z, mask=mask,
                    x_true=x_true, U_true=U_true, meas_std=meas_std(run), smo_gains={}, noise=noise, seed=int(seed),
                    slip_ranges=[], reported_slips=run.spec.reported_slips, input_std=np.zeros(model.nu),
                    extras=extras)


#: The longitudinal slips of each model: the ones whose start-up settling is measured.
LONGITUDINAL = {"skid_steer": ("i_l", "i_r"), "single_wheel": ("i",)}


def start_settling(sc, x_est: np.ndarray) -> list[float]:
    """Per start from rest of a simulator scenario, the settling time (s, NaN: not settled) of its
    estimate ``x_est`` (K, nx): the longest of the longitudinal slips' :func:`settling_time`."""
    out = []
    for a, b in sc.extras["starts"]:
        times = [settling_time(sc.t, x_est[:, sc.model.state_index(n)] - sc.extras["slips"][n], a, b)
                 for n in LONGITUDINAL[sc.model.spec.kind]]
        out.append(max(times) if all(np.isfinite(times)) else math.nan)
    return out


def settling_time(t: np.ndarray, err: np.ndarray, start: float, end: float,
                  threshold: float = SETTLE_THRESHOLD, hold: float = SETTLE_HOLD) -> float:
    """Seconds from ``start`` to the first time ``t0`` whose next ``hold`` seconds have an RMS error under
    ``threshold`` (the window inside [start, end)); NaN if there is none. The RMS, not every sample, so an
    estimate's noise around a settled value is not a failure to settle. NaN errors (a slip not scored)
    are left out of a window's RMS; a window without any scored sample does not count."""
    sel = (t >= start) & (t < end)
    ts, e = t[sel], err[sel]
    ok = np.isfinite(e)
    sq = np.concatenate([[0.0], np.cumsum(np.where(ok, e, 0.0) ** 2)])
    n = np.concatenate([[0], np.cumsum(ok)])
    stop = np.searchsorted(ts, ts + hold, side="left")          # window j: samples j .. stop[j] - 1
    for j in range(ts.size):
        if ts[j] + hold > end:
            break
        m = n[stop[j]] - n[j]
        if m and (sq[stop[j]] - sq[j]) / m < threshold ** 2:
            return float(ts[j] - start)
    return math.nan


__all__ = ["SIM_SCENARIOS", "SPECS", "SimSpec", "SimRun", "Stream", "Terrain", "TerrainPlan", "TERRAINS", "terrain",
           "SkidSteerVehicle", "SingleWheelRig", "SkidSteerSensors", "RigSensors", "NOISE_MODELS", "LOG_EPOCH",
           "BASE_DT", "simulate", "make_scenario", "attach_nearest", "gnss_pose", "meas_std", "wheel_angle_std",
           "settling_time", "start_settling", "LONGITUDINAL", "WHEEL_SIGNALS", "SETTLE_THRESHOLD", "SETTLE_HOLD", "spec"]
