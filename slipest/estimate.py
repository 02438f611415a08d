"""`slipest estimate LOG --vehicle VEHICLE.toml`: run the estimators on a recorded log, write a report.

Everything is checked and computed first (vehicle file, log, sample stream, every estimator's run);
the outputs are written into a temporary folder beside ``--out`` and moved into place only when
complete, so an error leaves no partial output. Outputs:

- ``estimates.csv``: per step ``t`` (s since the first step), ``t_log`` (the step's timestamp on the
  log's clock, s), each estimator's state (``<est>_<state>``, slips included) and status bits
  (``<est>_status``: :class:`~slipest.models.estimator.Status`, plus :data:`REJECTED`), and the
  reference slip ``ref_<slip>`` when the log has a ground speed;
- ``report.md``: what was read and worked around, per-estimator slip summaries, status counts,
  RMSE against the reference slip;
- ``slips.png``: the slips over time.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from slipest import logs
from slipest.models import estimators as registry  # `estimators` is estimate()'s argument
from slipest.models.estimator import Status
from slipest.report import (HEALTH_COLUMNS, check_out_dir, fmt_abs, health_cells, markdown_table,
                            write_outputs, write_slip_figure)

#: Status bit of ``estimates.csv`` beyond :class:`Status` (clear of its bits): the step's estimate was rejected (non-finite
#: or a covariance not positive definite); the estimator kept its state and the next step predicts over
#: the whole interval since the last accepted step.
REJECTED = 1 << 8
BACKENDS = ("python", "c")
#: The step info the figure draws (+-2 sigma bands, the NIS), kept per step by run_estimator.
FIGURE_INFO = ("P_diag", "P_bar_diag", "nis")
#: Suffix of a smoothed run's name (``--smooth``): ``ekf_smoothed`` beside ``ekf``.
SMOOTHED = "_smoothed"
#: The estimators that have an offline (smoothed) estimate.
SMOOTHABLE = ("ekf", "ukf", "mhe")


class EstimateError(ValueError):
    """A user error of `slipest estimate` (one line, exit 2)."""


def parse_estimators(text: str | None) -> tuple[list[str], bool]:
    """(names, explicit): None means every estimator (explicit False: with --backend c the ones the C
    runtime lacks are then skipped with a note instead of being an error)."""
    known = registry.NAMES
    if text is None:
        return list(known), False
    if text == "all":
        return list(known), True
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise EstimateError(f"--estimators: none given; known: {', '.join(known)}")
    for n in names:
        if n not in known:
            raise EstimateError(f"--estimators: unknown estimator {n!r}; known: {', '.join(known)} or all")
    if len(set(names)) != len(names):
        raise EstimateError(f"--estimators: {text!r} names an estimator twice")
    return names, True


def check_backend(backend: str, names: list[str], explicit: bool):
    """Before any work: the backend exists and runs every estimator named explicitly."""
    if backend not in BACKENDS:
        raise EstimateError(f"--backend: expected python or c, got {backend!r}")
    if backend == "c" and explicit:
        from slipest.codegen.runtime import C_ESTIMATORS
        missing = [n for n in names if n not in C_ESTIMATORS]
        if missing:
            raise EstimateError(f"--backend c: {', '.join(missing)} not in the C runtime yet (it runs "
                                f"{', '.join(C_ESTIMATORS)}); use --backend python for it")


def c_lagged_stream(series: dict, vehicle: logs.Vehicle, model, stream: logs.SampleStream):
    """(the C runs' stream, rows of the C-vs-Python table): with a commanded wheel speed, ``stream`` with
    its inputs through the C runtime's motor lag (slip_command_lag_step, by slipest.c.actual_speeds, in
    the place of the Python lag) and a row with their largest difference from the Python lag's inputs;
    else ``stream`` and no row."""
    if not any(s.source == "command" for s in vehicle.signals.values()):
        return stream, []
    from slipest import c

    U = logs.build_stream(series, vehicle, model, lag=c.actual_speeds).U
    diff = float(np.max(np.abs(U - stream.U)))
    return dataclasses.replace(stream, U=U), [["inputs: the commanded wheels' motor lag (slip_command_lag_step)",
                                               f"{diff:.3g}", "-"]]


def run_c_backend(ests: dict, stream: logs.SampleStream, py_runs: dict, skipped: list[str],
                  log=sys.stderr) -> tuple[dict, list[list[str]]]:
    """Run each estimator through the generated C in-process (slipest.c, double, the Python runner's
    settings); (C runs, rows of the C-vs-Python table). As run_estimator: a rejected step keeps the
    state and the next one predicts over the interval since the last accepted step.

    The C runner keeps the same state as the Python one and calls the same generated step, so the
    estimates agree to rounding; the report gives the largest difference per estimator.
    """
    from slipest import c
    from slipest.codegen.runtime import C_ESTIMATORS

    c_runs, rows = {}, []
    for name, est in ests.items():
        if name not in C_ESTIMATORS:  # only when not named explicitly (check_backend)
            skipped.append(f"{name} (not in the C runtime yet)")
            continue
        try:
            res = c.from_python(est, log=log).run(stream.t, stream.U, stream.Z, stream.mask, keep_rejected=True)
        except c.BindingError as e:
            raise EstimateError(f"--backend c: {name}: {e}") from None
        except ValueError as e:
            raise EstimateError(f"{name} (C): {e}") from None
        rejected = res.status < 0
        recovered = int(np.count_nonzero(~rejected[1:] & rejected[:-1]))
        status = np.where(rejected, REJECTED, res.status)
        c_runs[name] = Run(name, res.x, status, int(rejected.sum()), recovered, res.seconds_per_step,
                           {k: v for k, v in res.info.items() if k in FIGURE_INFO}, res.health)
        slips = est.model.slip_index
        rows.append([name, f"{float(np.max(np.abs(res.x - py_runs[name].x))):.3g}",
                     f"{float(np.max(np.abs(res.x[:, slips] - py_runs[name].x[:, slips]))):.3g}"])
    return c_runs, rows


def build_estimator(name: str, vehicle: logs.Vehicle, model):
    """One estimator from the vehicle file: its tuning ([noise]) and the [smo]/[mhe] options."""
    options = {}
    if name == "smo":
        gains = {k: v for k, v in vehicle.smo.items() if k not in logs.vehicle.SMO_OPTION_KEYS}
        options = {"gains": gains or None, "cutoff_hz": vehicle.smo.get("cutoff_hz"), "profile": vehicle.smo.get("profile")}
    elif name in ("mhe", "mhe_rti"):
        # vehicle-file key -> MHE option
        options = {logs.vehicle.MHE_OPTION[key]: v for key, v in vehicle.mhe.items()}
    return registry.make(name, model, vehicle.tuning, **options)


class Run:
    """One estimator's estimates over the stream."""

    def __init__(self, name, x, status, rejected, recovered, seconds_per_step, info=None, health=None, std=None):
        self.name = name
        #: per key, one row per step 1..K-1 (a rejected step's rows NaN): the figure's sigma bands and NIS
        self.info = info or {}
        self.health = health  # RunResult.health (slipest.models.health), None without a NIS
        self.std = std            # (K, nx) standard deviations, where the estimate has a covariance
        self.x = x
        self.status = status
        self.rejected = rejected
        self.recovered = recovered
        self.seconds_per_step = seconds_per_step

    def count(self, flag: int) -> int:
        return int(np.count_nonzero(self.status[1:] & int(flag)))


def run_estimator(est, stream: logs.SampleStream, progress=None, record=None) -> Run:
    """As ``Estimator.run`` (same reset, same steps), but a rejected step keeps the state and goes on.

    Without rejections the estimates are those of ``est.run(t, U, Z, mask)``. ``record(k, est, accepted)``,
    if given, is called after the reset (k = 0) and after every step (the smoothers keep what they need).
    """
    t, U, Z, M = stream.t, stream.U, stream.Z, stream.mask
    K = t.size
    est.reset(z0=np.where(M[0] == 1, Z[0], np.nan))
    xs = np.empty((K, est.model.nx))
    status = np.zeros(K, dtype=np.int64)
    xs[0] = est.state_estimate()
    if record is not None:
        record(0, est, True)
    last = t[0]
    rejected = recovered = 0
    pending = False
    t_start = time.perf_counter()
    info: dict[str, np.ndarray] = {}
    for k in range(1, K):
        try:
            res = est.step(U[k], Z[k], t[k] - last, M[k])
        except FloatingPointError:
            xs[k] = est.state_estimate()
            status[k] = REJECTED
            rejected += 1
            pending = True
            if record is not None:
                record(k, est, False)
            continue
        except ValueError as e:
            raise EstimateError(f"{est.name}: step {k} at {stream.locs[k]}: {e}") from None
        last = t[k]
        if pending:
            recovered += 1
            pending = False
        xs[k] = res.x
        status[k] = int(res.status)
        for key in FIGURE_INFO:
            if key in res.info:
                v = np.asarray(res.info[key], dtype=float)
                if key not in info:
                    info[key] = np.full((K - 1,) + v.shape, np.nan)
                info[key][k - 1] = v
        if record is not None:
            record(k, est, True)
        if progress is not None:
            progress(k, K - 1)
    elapsed = time.perf_counter() - t_start
    return Run(est.name, xs, status, rejected, recovered, elapsed / max(K - 1, 1), info,
               None if est.health is None else est.health.summary())


# -- report -------------------------------------------------------------------------------------

def _stats(v: np.ndarray) -> list[str]:
    v = v[np.isfinite(v)]
    if not v.size:
        return ["-"] * 6
    p = np.percentile(v, [5, 50, 95])
    return [f"{np.mean(v):.4f}", f"{p[0]:.4f}", f"{p[1]:.4f}", f"{p[2]:.4f}", f"{v.min():.4f}", f"{v.max():.4f}"]


def slip_table(model, runs: dict[str, Run]) -> str:
    rows = []
    for e, r in runs.items():
        for s in model.spec.slip_states:
            j = model.state_index(s)
            rows.append([e, s] + _stats(r.x[1:, j]))
    return markdown_table(["estimator", "slip", "mean", "p5", "p50", "p95", "min", "max"], rows)


def status_table(runs: dict[str, Run], K: int) -> str:
    flags = [Status.SLIP_HELD, Status.SLIP_UNOBSERVED, Status.GAIN_VIOLATION, Status.NOT_CONVERGED,
             Status.NO_MEASUREMENT]
    rows = []
    for e, r in runs.items():
        rows.append([e, str(K - 1)] + [str(r.count(f)) for f in flags]
                    + [str(r.rejected), str(r.recovered)] + health_cells(r.health)
                    + [f"{r.seconds_per_step * 1e6:.0f}" if math.isfinite(r.seconds_per_step) else "-"])
    return markdown_table(["estimator", "steps", "held: stopped", "held: unobservable by design", "violation",
                           "not converged", "no measurement", "rejected", "recovered"] + HEALTH_COLUMNS + ["us/step"],
                          rows)


def reference_table(model, runs: dict[str, Run], stream: logs.SampleStream) -> str:
    rows = []
    for s, ref in stream.reference.items():
        j = model.state_index(s)
        keep = np.isfinite(ref)
        keep[0] = False
        n = int(np.count_nonzero(keep))
        ref_mean = f"{np.mean(ref[keep]):.4f}" if n else "-"
        for e, r in runs.items():
            err = r.x[keep, j] - ref[keep]
            rmse = math.sqrt(float(np.mean(err ** 2))) if n else math.nan
            rows.append([s, e, fmt_abs(rmse), ref_mean, str(n), str(stream.K - 1 - n)])
    return markdown_table(["slip", "estimator", "RMSE vs reference", "reference mean", "samples scored",
                           "not scored (wheel slow or stopped, no ground speed)"], rows)


def signals_table(vehicle: logs.Vehicle, model, stream: logs.SampleStream, ests: dict) -> str:
    """Per mapped signal: its channels and, per estimator, used / unused (and why)."""
    rows = []
    for name in vehicle.signals:
        ch = stream.channels.get(name, ())
        sig = vehicle.signals[name]
        row = [name, sig.kind + (f" (command, lag {sig.lag_s:g} s)" if sig.source == "command" else ""),
               ", ".join(ch) or "-"]
        for e, est in ests.items():
            if any(c in model.inputs for c in ch):
                row.append("used (input)" if sig.source != "command" else "used (input: the actual speed)")
            elif not ch:
                row.append("unused" + (" (reference slip only)" if name in ("ground_speed", "yaw_rate", "wheel_speed")
                                       and stream.reference else ""))
            elif any(c in est.channels() for c in ch):
                row.append("used")
            else:
                row.append("unused (not in its equations)")
        rows.append(row)
    return markdown_table(["signal", "kind", "fills"] + list(ests), rows)


def build_report(log_path, vehicle: logs.Vehicle, model, stream: logs.SampleStream, runs: dict[str, Run],
                 skipped: list[str], argv: list[str], c_rows: list[list[str]] | None = None,
                 ests: dict | None = None) -> tuple[str, str]:
    """(report.md text, the tables printed on the terminal); ``c_rows``: the C backend's differences."""
    kind = "CSV" if logs.log_kind(Path(log_path)) == "csv" else (
        "ROS 1 bag" if Path(log_path).suffix == ".bag" else "ROS 2 bag")
    params = ", ".join(f"{k} = {v:g}" for k, v in model.spec.parameters().items())
    dur = float(stream.t[-1] - stream.t[0])
    head = (f"Log: `{log_path}` ({kind}), {stream.K} steps over {dur:.2f} s from t_log = {format(stream.t0, 'f')} s\n\n"
            f"Vehicle: `{vehicle.path}`: model {vehicle.model_name} ({params}); measurement std "
            f"{', '.join(f'{v:.4g}' for v in vehicle.tuning.meas_std)} "
            f"({', '.join(model.measurements)}); alignment {vehicle.sync['alignment']}")
    parts = ["## Input\n\n" + markdown_table(["item", "count"], [[a, str(b)] for a, b in stream.counts])]
    if ests:
        parts.append("## Signals\n\nEvery mapped signal, the model inputs or measurements it fills, and whether "
                     "each estimator used it.\n\n" + signals_table(vehicle, model, stream, ests))
    if stream.notes:
        parts.append("Recoverable problems and remarks (each worked around as said, none dropped silently):\n\n"
                     + "\n".join(f"- {n}" for n in stream.notes))
    else:
        parts.append("Recoverable problems: none.")
    if skipped:
        parts.append("Estimators not run: " + "; ".join(skipped))
    if c_rows is not None:
        parts.append("## Backend\n\nEstimates from the generated C (in-process, slipest.c, double; a commanded "
                     "wheel speed through the C runtime's motor lag). Largest absolute difference from the Python "
                     "backend over every step:\n\n"
                     + markdown_table(["estimator (or input)", "max abs(C - Python), all states (inputs)", "slips"],
                                      c_rows))
    smoothed = [e for e in runs if e.endswith(SMOOTHED)]
    if smoothed:
        parts.append("## Causal and smoothed estimates\n\nEach `<estimator>` row is the causal estimate (from the "
                     "data up to each step, as on the vehicle); each `<estimator>" + SMOOTHED + "` row beside it is "
                     "the offline one (`--smooth`), from the data before and after each step: the EKF and UKF by a "
                     "Rauch-Tung-Striebel pass (with its standard deviations in `estimates.csv`, "
                     "`<est>" + SMOOTHED + "_std_<slip>`), the MHE at a fixed lag inside its window. Smoothed "
                     "estimates are not available in real time.")
    parts.append("## Slip estimates\n\nOver every step after the first (held values included).\n\n"
                 + slip_table(model, runs))
    parts.append("## Status counts\n\nSteps flagged: held (this step's measurements could not inform a slip, "
                 "the same meaning for every estimator; stopped: the model says the slip is unobservable now, the "
                 "wheel almost stopped; unobservable by design: moving, but no measurement there informs it), "
                 "violation (SMO "
                 "Lyapunov condition), not converged (MHE used its EKF fallback), no measurement (no fix "
                 "attached: prediction only); rejected steps (estimate not finite: state kept) and the "
                 "recoveries after them; health (EKF, UKF, SMO, MHE; slipest.models.health): steps with a "
                 "measurement group gated out by its chi-square test on the NIS, the gated steps per "
                 "channel, groups let in again after repeated rejections (reopened), and steps whose NIS "
                 "over the last measured steps failed the divergence test.\n\n" + status_table(runs, stream.K))
    if stream.reference:
        if vehicle.model_name == "skid_steer":
            how = ("v is the side's ground speed: the centre's longitudinal speed ("
                   + ("velocity projected on the measured heading" if "x" in vehicle.signals["ground_speed"].components
                      else "the speed signal as it is, sideslip included")
                   + ("), -+ track_width / 2 * yaw_rate" if "yaw_rate" in vehicle.signals
                      else "); no yaw_rate signal: in turns the sides' speeds differ by -+ b yaw_rate / 2, so "
                           "there the reference is biased"))
        else:
            how = "v is the speed input, w the wheel_speed signal"
        parts.append("## Reference slip\n\nFrom the ground speed v and each wheel speed w: i = 1 - v / (r w) where "
                     f"the wheel moves (r |w| >= {logs.REFERENCE_MIN_SPEED:g} m/s); {how}.\n\n" + reference_table(model, runs, stream))
    tables = "\n\n".join(parts)
    report = (f"# slipest estimate\n\nCommand: `slipest {' '.join(argv)}`\n\n{head}\n\n{tables}\n\n"
              f"## Figure\n\n![slips](slips.png)\n\nTime series: `estimates.csv`.\n")
    return report, head + "\n\n" + tables


def write_csv(path: Path, model, stream: logs.SampleStream, runs: dict[str, Run]):
    cols = ["t", "t_log"]
    order = list(model.spec.slip_states) + [s for s in model.states if s not in model.spec.slip_states]
    for e, r in runs.items():
        cols += [f"{e}_{s}" for s in order] + [f"{e}_status"]
        if r.std is not None:
            cols += [f"{e}_std_{s}" for s in model.spec.slip_states]
    cols += [f"ref_{s}" for s in stream.reference]
    with open(path, "w", newline="") as f:
        f.write(",".join(cols) + "\n")
        for k in range(stream.K):
            row = [f"{stream.t[k]:.9f}", logs.ns_text(stream.times[k])]
            for e, r in runs.items():
                row += [f"{r.x[k, model.state_index(s)]:.10g}" for s in order] + [str(int(r.status[k]))]
                if r.std is not None:
                    row += [f"{r.std[k, model.state_index(s)]:.6g}" for s in model.spec.slip_states]
            row += [f"{v[k]:.10g}" for v in stream.reference.values()]
            f.write(",".join(row) + "\n")


def write_figure(path: Path, model, stream: logs.SampleStream, runs: dict[str, Run], title: str):
    """Every slip (the reference where the log has one; not scored where it has none), +-2 sigma bands,
    where each estimator held the slips, and the filters' NIS (:func:`slipest.report.write_slip_figure`)."""
    slips = [(s, model.state_index(s)) for s in model.spec.slip_states]
    ref = {model.state_index(s): v for s, v in stream.reference.items()}
    unscored = {j: ~np.isfinite(v) for j, v in ref.items()} or None
    write_slip_figure(path, stream.t, slips, {e: (r.x, r.status, r.info) for e, r in runs.items()}, title=title,
                      xlabel="time since the first step (s)", reference=ref or None, unscored=unscored,
                      mask=stream.mask)


def smoothed_run(est, stream: logs.SampleStream, causal: Run, kept: dict, lag: int | None) -> Run:
    """The offline estimate beside a causal run (:mod:`slipest.models.smoother`): RTS for the EKF and UKF
    (with its standard deviations), fixed-lag for the MHE (``lag`` samples, default half its window)."""
    from slipest.models import smoother

    accepted = causal.status & REJECTED == 0
    if est.name == "mhe":
        lag = est.N // 2 if lag is None else lag
        if not 0 < lag <= est.N:
            raise EstimateError(f"--smooth-lag: the MHE's lag must be in 1..{est.N} (its window), got {lag}")
        x = smoother.fixed_lag(kept["windows"], causal.x, lag)
        return Run(est.name + SMOOTHED, x, causal.status, causal.rejected, causal.recovered, math.nan)
    sp = None
    if est.name == "ukf":
        from slipest.models.ukf import ut_weights
        sp = ut_weights(est.model.nx, est.alpha, est.beta, est.kappa)
    x, P = smoother.rts(est.model, causal.x, np.array(kept["P"]), stream.t, stream.U, est.tuning.q, accepted, sp)
    std = np.sqrt(np.maximum(np.diagonal(P, axis1=1, axis2=2), 0.0))
    return Run(est.name + SMOOTHED, x, causal.status, causal.rejected, causal.recovered, math.nan, std=std)


def _recorder(kept: dict):
    """What the smoothers need of a run, per step: the filter's covariance, the MHE's window solution."""
    def record(k, est, accepted):
        if hasattr(est, "Xwin"):
            ok = accepted and not (est._window is not None and not est._window.converged)
            kept.setdefault("windows", []).append((est.Xwin.copy(), est.count - 1, ok) if accepted else None)
        else:
            kept.setdefault("P", []).append(est.P.copy())
    return record


def estimate(log_path, vehicle_path, estimators: str | None = None, backend: str = "python",
             out="out/estimate", argv: list[str] | None = None, progress=None, stream_out=sys.stdout,
             smooth: bool = False, smooth_lag: int | None = None) -> dict:
    """The whole command; returns the runs (for tests). Raises ValueError subclasses on user errors.
    ``smooth``: beside each causal EKF, UKF and MHE estimate an offline one (``<est>_smoothed``)."""
    names, explicit = parse_estimators(estimators)
    check_backend(backend, names, explicit)
    if smooth and backend != "python":
        raise EstimateError("--smooth: the smoothers run on the Python backend's estimates (--backend python)")
    if smooth_lag is not None and not smooth:
        raise EstimateError("--smooth-lag is given without --smooth")
    out = Path(out)
    check_out_dir(out.resolve())
    vehicle, model, series, stream = logs.load(log_path, vehicle_path)
    ests, skipped = {}, []
    for n in names:
        try:
            ests[n] = build_estimator(n, vehicle, model)
        except ValueError as e:
            raise EstimateError(f"{n}: {e}") from None
    runs = {}
    if progress is not None:
        progress.plan, progress.total = list(ests), len(ests)
    for n, est in ests.items():
        if progress is not None:
            progress.start(f"{Path(log_path).name} / {n}")
        if smooth and n in SMOOTHABLE:
            kept: dict = {}
            runs[n] = run_estimator(est, stream, progress=progress, record=_recorder(kept))
            runs[n + SMOOTHED] = smoothed_run(est, stream, runs[n], kept, smooth_lag)
        else:
            runs[n] = run_estimator(est, stream, progress=progress)
    if smooth and not any(n in SMOOTHABLE for n in ests):
        skipped.append("--smooth: none of the estimators has a smoother (ekf, ukf, mhe)")
    c_rows = None
    if backend == "c":
        c_stream, lag_row = c_lagged_stream(series, vehicle, model, stream)
        runs, c_rows = run_c_backend(ests, c_stream, runs, skipped)
        c_rows += lag_row
        if not runs:
            raise EstimateError("--backend c: none of the estimators asked for is in the C runtime")
    report, tables = build_report(log_path, vehicle, model, stream, runs, skipped,
                                  argv or ["estimate", str(log_path), "--vehicle", str(vehicle_path)], c_rows,
                                  {n: ests[n] for n in runs if n in ests})
    title = f"{Path(log_path).name} ({vehicle.model_name}, {Path(vehicle.path).name})"
    write_outputs(out, {
        "estimates.csv": lambda p: write_csv(p, model, stream, runs),
        "slips.png": lambda p: write_figure(p, model, stream, runs, title),
        "report.md": lambda p: p.write_text(report),
    })
    if stream_out is not None:
        print(tables, file=stream_out)
        print(f"\nreport: {out / 'report.md'}", file=stream_out)
    return {"vehicle": vehicle, "stream": stream, "runs": runs, "model": model}
