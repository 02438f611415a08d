"""`slipest tune LOG... --vehicle V.toml`: the noise settings fitted to the user's own logs (no truth).

The filter's innovation log-likelihood over all the logs together is maximised by IPOPT in the
log-stds (:mod:`slipest.models.likelihood`: what is fitted and what is held, the exact gradient, the
checks). Outputs in ``--out`` (default ``out/tune``), written whole or not at all:

- ``vehicle.toml``: the input vehicle file with its ``[noise]`` values replaced by the fitted ones
  (``process_std``, the fitted channel stds), everything else and every comment kept (tomlkit); written
  only when the fit passed its checks, or with ``--force``;
- ``report.md``: before/after log-likelihood (per log and total), the fitted values with approximate
  standard errors and bounds, per channel the NIS mean and its chi-square band and the innovations'
  lag-1 autocorrelation before and after, the verdict with its reasons, and with ``--validate`` the same
  scores on held-out logs (``--leave-one-out``: each fitting log scored by a fit to the others);
- ``innovations.png``: the normalised innovations of every channel before and after, first log.
"""

from __future__ import annotations

import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from slipest import logs as logs_mod
from slipest.codegen.jit import compiled
from slipest.models import likelihood as lk
from slipest.report import check_out_dir, markdown_table, write_outputs

ESTIMATORS = ("ekf", "ukf")
#: The [noise] keys of the measurement groups (their raw values are the groups' values).
GROUP_KEYS = ("antenna_std", "position_std", "yaw_rate_std", "velocity_std", "wheel_angle_std")


class TuneError(ValueError):
    """A user error of `slipest tune` (one line, exit 2)."""


def load_logs(paths, vehicle_path):
    """(vehicle, model, [LogData]) of the logs, every one read with the one vehicle file."""
    out, vehicle, model = [], None, None
    for p in paths:
        vehicle, model, _, stream = logs_mod.load(p, vehicle_path)
        out.append(lk.LogData(str(p), stream.t, stream.U, stream.Z, stream.mask))
    return vehicle, model, out


def noise_table(vehicle_path) -> dict:
    with open(vehicle_path, "rb") as f:
        return tomllib.load(f).get("noise", {})


def fit_spec(vehicle, model, fit_logs, estimator="ekf", fit_gnss=False, gnss_markov=False) -> lk.FitSpec:
    noise = noise_table(vehicle.path)
    key_values = tuple((k, float(noise[k])) for k in GROUP_KEYS if k in noise and "meas_std" not in noise)
    present = np.any(np.vstack([lg.mask[1:] for lg in fit_logs]) == 1, axis=0)
    try:
        params = lk.default_params(model.spec, vehicle.tuning, present, key_values, fit_gnss=fit_gnss,
                                   gnss_markov=gnss_markov, bounds=vehicle.tune_bounds)
    except ValueError as e:   # a [tune.bounds] entry for a setting not fitted, or not around its start
        raise TuneError(f"{vehicle.where('tune.bounds')}: [tune.bounds]: {str(e).removeprefix('tune: ')}") from None
    return lk.FitSpec(model.spec, estimator, vehicle.tuning, params, key_values, gnss_markov=gnss_markov,
                      jit=compiled)


# -- the tuned vehicle file ---------------------------------------------------------------------------

def tuned_vehicle_text(vehicle_path, res: lk.FitResult, argv: list[str]) -> str:
    """The vehicle file with its [noise] values replaced (tomlkit: comments and layout kept)."""
    import tomlkit

    text = Path(vehicle_path).read_text(encoding="utf-8-sig")
    doc = tomlkit.parse(text)
    if "noise" not in doc:
        doc["noise"] = tomlkit.table()
    noise = doc["noise"]
    tuning = res.tuning()
    vals = res.values
    model = res.fs.base_model()
    noise["process_std"] = _array([float(f"{v:.6g}") for v in tuning.process_std])
    if "meas_std" in noise:
        noise["meas_std"] = _array([float(f"{v:.6g}") for v in tuning.meas_std])
    else:
        for key, (v0, idx) in res.fs.groups().items():
            if key in vals:
                noise[key] = float(f"{vals[key]:.6g}")
                if key == "antenna_std" and "heading_std" in noise:   # scaled with the antennas (one group)
                    noise["heading_std"] = float(f"{float(noise['heading_std']) * vals[key] / v0:.6g}")
    noise["process_std"].comment(f"fitted by slipest tune ({', '.join(model.states)}); see its report.md")
    if res.fs.gnss_markov:
        noise.add(tomlkit.comment(
            f"slipest tune --gnss-markov fitted a Gauss-Markov GNSS error of std {vals['gnss_markov_std']:.4g} m "
            f"per antenna and time constant {vals['gnss_markov_tau']:.4g} s; the estimators do not model it "
            "(not used)"))
    head = f"# Tuned by `slipest {' '.join(argv)}` (report.md beside this file).\n"
    return head + tomlkit.dumps(doc)


def _array(values):
    import tomlkit
    a = tomlkit.array()
    a.extend(values)
    return a


# -- report -------------------------------------------------------------------------------------------

def _g(v, digits=4):
    return "-" if v is None or not np.isfinite(v) else f"{v:.{digits}g}"


def param_table(res: lk.FitResult) -> str:
    rows = []
    for p in res.fs.params:
        v = res.values[p.name]
        rows.append([p.name, _g(p.start), _g(v), _g(res.std_errors[p.name], 2), f"[{p.lower:.3g}, {p.upper:.3g}]",
                     "yes" if p.name in res.at_bound else "no"])
    return markdown_table(["setting", "start (vehicle file)", "fitted", "approx. std error", "bounds", "at bound"],
                          rows)


def held_table(res: lk.FitResult) -> str:
    fitted = {p.name for p in res.fs.params}
    rows = []
    model = res.fs.base_model()
    for j, s in enumerate(model.states):
        if f"process_std.{s}" not in fitted:
            rows.append([f"process_std.{s}", _g(res.fs.tuning.process_std[j]), "zero in the vehicle file"
                         if res.fs.tuning.process_std[j] == 0 else "held"])
    gnss = lk.GNSS_CHANNELS[model.spec.kind]
    for key, (v, idx) in res.fs.groups().items():
        if key in fitted:
            continue
        chans = [model.measurements[j] for j in idx]
        why = ("held at its physical value (GNSS errors are correlated in time; --fit-gnss fits it)"
               if any(c in gnss for c in chans) else "not fitted: no log has these channels")
        rows.append([key, _g(v), why])
    return markdown_table(["setting", "value", "why not fitted"], rows)


def channel_table(before: list[lk.ChannelStats], after: list[lk.ChannelStats]) -> str:
    rows = []
    for a, b in zip(before, after):
        rows.append([a.name, str(a.n), f"{b.n_eff:.0f}", f"{a.nis_mean:.3f}", f"{b.nis_mean:.3f}",
                     f"[{b.band[0]:.3f}, {b.band[1]:.3f}]",
                     "yes" if b.in_band else "no", f"{a.autocorr:.3f}", f"{b.autocorr:.3f}"])
    return markdown_table(["channel", "samples", "effective samples after", "NIS mean before", "NIS mean after",
                           f"{100 * (1 - lk.NIS_ALPHA):g} % band", "in band", "lag-1 autocorr. before",
                           "lag-1 autocorr. after"], rows)


def score_logs(fs, theta0, theta, held_out: list[lk.LogData]) -> tuple[str, list, list]:
    """Table of log-likelihood before/after per log; and the runs at theta0 and theta."""
    r0 = [lk.innovations(fs, lg, theta0) for lg in held_out]
    r1 = [lk.innovations(fs, lg, theta) for lg in held_out]
    rows = []
    for lg, a, b in zip(held_out, r0, r1):
        n = lg.n_channel_samples
        rows.append([Path(lg.name).name, str(n), f"{a.ll.sum():.2f}", f"{b.ll.sum():.2f}",
                     f"{(b.ll.sum() - a.ll.sum()) / max(n, 1):+.4f}"])
    return markdown_table(["log", "channel samples", "log-likelihood before", "after", "gain per sample"], rows), r0, r1


def write_figure(path, model, run0: lk.Innovations, run1: lk.Innovations, title: str):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chans = [j for j in range(model.nz) if np.any(run0.mask[:, j] == 1)]
    fig, axes = plt.subplots(len(chans), 1, figsize=(9, 2.0 * len(chans)), sharex=True, squeeze=False)
    for ax, j in zip(axes[:, 0], chans):
        for run, label, style in ((run0, "before (vehicle file)", "."), (run1, "after (tuned)", ".")):
            v = run.normalised[:, j]
            ok = np.isfinite(v)
            ax.plot(run.t[ok], v[ok], style, ms=2, label=label, alpha=0.6)
        ax.set_ylabel(f"{model.measurements[j]}\ny / sqrt(S)", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title, fontsize=8)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time since the first step (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def tune(log_paths, vehicle_path, estimator="ekf", out="out/tune", fit_gnss=False, gnss_markov=False,
         validate=(), leave_one_out=False, scheduler="local", force=False, max_iter=60, argv=None,
         progress=sys.stderr) -> dict:
    """The whole command; returns what it computed (for tests and scripts)."""
    if estimator not in ESTIMATORS:
        raise TuneError(f"--estimator: tune fits the Kalman filters' noise ({', '.join(ESTIMATORS)}); got "
                        f"{estimator!r} (the SMO has no noise model; the MHE uses the EKF's weights: tune the EKF)")
    if fit_gnss and gnss_markov:
        raise TuneError("--fit-gnss and --gnss-markov: choose one (the Gauss-Markov fit holds the white part)")
    if not log_paths:
        raise TuneError("no LOG given")
    out = Path(out)
    check_out_dir(out.resolve())
    argv = argv or ["tune", *map(str, log_paths), "--vehicle", str(vehicle_path)]
    vehicle, model, fit_logs = load_logs(log_paths, vehicle_path)
    held = load_logs(validate, vehicle_path)[2] if validate else []
    fs = fit_spec(vehicle, model, fit_logs, estimator, fit_gnss, gnss_markov)
    executor = lk.Executor(scheduler)
    try:
        print(f"slipest tune: {len(fit_logs)} log(s), {estimator}, fitting {len(fs.params)} setting(s): "
              f"{', '.join(p.name for p in fs.params)}", file=progress)
        res = lk.fit(fs, fit_logs, executor, max_iter=max_iter, progress=progress)
        loo = []
        if leave_one_out and len(fit_logs) > 1:
            for i, lg in enumerate(fit_logs):
                others = fit_logs[:i] + fit_logs[i + 1:]
                r = lk.fit(fs, others, executor, max_iter=max_iter, progress=progress, label=f"leave out {i + 1}")
                a, b = lk.innovations(fs, lg, r.theta0), lk.innovations(fs, lg, r.theta)
                loo.append((lg, r, a, b))
    finally:
        executor.close()
    runs0 = [lk.innovations(fs, lg, res.theta0) for lg in fit_logs]
    runs1 = [lk.innovations(fs, lg, res.theta) for lg in fit_logs]
    check = lk.check_fit(res, fit_logs, runs0, runs1)
    write_tuned = not check.degenerate or force
    text = report_text(argv, vehicle, fs, res, check, fit_logs, runs0, runs1, held, loo, write_tuned, force)
    files = {"report.md": lambda p: p.write_text(text),
             "innovations.png": lambda p: write_figure(p, model, runs0[0], runs1[0],
                                                       f"{Path(fit_logs[0].name).name}: normalised innovations")}
    if write_tuned:
        tuned = tuned_vehicle_text(vehicle_path, res, argv)
        files["vehicle.toml"] = lambda p: p.write_text(tuned)
    write_outputs(out, files)
    verdict = "degenerate: " + "; ".join(check.reasons) if check.degenerate else "passed its checks"
    print(f"slipest tune: log-likelihood {res.loglik0:.2f} -> {res.loglik:.2f}; the fit {verdict}", file=progress)
    print(f"report: {out / 'report.md'}" + (f"; tuned vehicle file: {out / 'vehicle.toml'}" if write_tuned else
                                            " (no tuned vehicle file: --force writes it)"), file=progress)
    return {"result": res, "check": check, "fs": fs, "written": write_tuned, "loo": loo, "held": held}


def report_text(argv, vehicle, fs, res, check, fit_logs, runs0, runs1, held, loo, written, force) -> str:
    model = fs.model()
    lines = [f"# slipest tune\n\nCommand: `slipest {' '.join(argv)}`\n",
             f"Vehicle: `{vehicle.path}` (model {model.spec.name}{', with a Gauss-Markov GNSS error state' if fs.gnss_markov else ''}); "
             f"estimator {fs.estimator}. The settings maximise the {fs.estimator.upper()}'s innovation log-likelihood "
             f"over the {len(fit_logs)} log(s) together (IPOPT, exact gradient; no ground truth used).\n"]
    verdict = ("**The fit is degenerate**, for these reasons:\n\n" + "\n".join(f"- {r}" for r in check.reasons)
               + ("\n\nThe tuned vehicle file was written anyway (`--force`)." if written else
                  "\n\nNo tuned vehicle file was written (`--force` writes it).")) if check.degenerate else \
        "The fit passed its checks (no setting at a bound, innovations not correlated, the NIS within its bands): " \
        "`vehicle.toml` beside this report is the tuned vehicle file."
    lines.append("## Verdict\n\n" + verdict + "\n")
    lines.append(f"## Fit\n\nIPOPT: {res.status}, {res.iterations} iterations, {res.seconds:.1f} s wall time; "
                 f"{res.n_channel_samples} channel samples. Log-likelihood {res.loglik0:.2f} (vehicle file) -> "
                 f"{res.loglik:.2f} (tuned), {(res.loglik - res.loglik0) / res.n_channel_samples:+.4f} per sample.\n")
    lines.append("Per log:\n\n" + markdown_table(
        ["log", "steps", "log-likelihood before", "after"],
        [[Path(lg.name).name, str(lg.t.size), f"{a.ll.sum():.2f}", f"{b.ll.sum():.2f}"]
         for lg, a, b in zip(fit_logs, runs0, runs1)]) + "\n")
    lines.append("## Fitted settings\n\nStandard errors from the inverse Hessian of the negative log-likelihood "
                 "(central differences of its exact gradient), none at a bound.\n\n" + param_table(res) + "\n")
    lines.append("Held:\n\n" + held_table(res) + "\n")
    lines.append("## Innovations per channel\n\nNIS mean: y^2 / S per sample (1 for a filter whose noise is right), "
                 "with the band of the mean of n_eff = n (1 - rho) / (1 + rho) independent chi-square(1) samples "
                 "(the effective samples; rho the lag-1 autocorrelation, 0 when negative); lag-1 autocorrelation of the "
                 "normalised innovations (0 when white; above "
                 f"{lk.AUTOCORR_MAX:g} after the fit is degenerate).\n\n" + channel_table(check.before, check.after)
                 + "\n\n![innovations](innovations.png)\n")
    if held:
        table, h0, h1 = score_logs(fs, res.theta0, res.theta, held)
        lines.append("## Held-out logs (--validate)\n\nThe tuned settings on logs not used for the fit.\n\n" + table
                     + "\n\n" + channel_table(lk.channel_stats(model, h0), lk.channel_stats(model, h1)) + "\n")
    if loo:
        rows = []
        for lg, r, a, b in loo:
            rows.append([Path(lg.name).name, f"{a.ll.sum():.2f}", f"{b.ll.sum():.2f}",
                         f"{(b.ll.sum() - a.ll.sum()) / max(lg.n_channel_samples, 1):+.4f}"]
                        + [_g(r.values[p.name]) for p in fs.params])
        lines.append("## Leave one log out\n\nEach log scored by the settings fitted to the others.\n\n"
                     + markdown_table(["left out", "log-likelihood, vehicle file", "tuned on the others",
                                       "gain per sample"] + [p.name for p in fs.params], rows) + "\n")
    return "\n".join(lines)


def timed_fit(fs, logs, scheduler, max_iter=60) -> tuple[lk.FitResult, float]:
    """(fit, wall seconds) on a scheduler (scripts' benchmark)."""
    ex = lk.Executor(scheduler)
    try:
        t0 = time.perf_counter()
        r = lk.fit(fs, logs, ex, max_iter=max_iter, progress=None)
        return r, time.perf_counter() - t0
    finally:
        ex.close()


__all__ = ["tune", "TuneError", "fit_spec", "load_logs", "tuned_vehicle_text"]
