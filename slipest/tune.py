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

``--estimator smo``: the SMO has no noise model and no likelihood; its gains and equivalent-control
cut-off are tuned by the error of its slip estimates' pose prediction over a horizon H (``--horizon``,
else the vehicle file's ``[smo] tune_horizon``, else 1 s), Nelder-Mead on the logs together
(:mod:`slipest.models.smo_tune`: the criterion, why H is about a second and not one step, why no
gradient method). Outputs: ``vehicle.toml`` with its ``[smo]`` gains and ``cutoff_hz`` replaced (comments
kept), ``report.md`` (the criterion before/after per log, the tuned settings and their bounds, the
held-out logs with ``--validate``, leave-one-out) and ``prediction.png`` (the H-ahead errors before/after).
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

ESTIMATORS = ("ekf", "ukf", "smo")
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


def _save_before_after(fig, axes, title, path) -> None:
    """The before/after figures' common finish: title, legend, time axis, written to ``path``."""
    import matplotlib.pyplot as plt

    axes[0, 0].set_title(title, fontsize=8)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time since the first step (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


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
    _save_before_after(fig, axes, title, path)


def tune(log_paths, vehicle_path, estimator="ekf", out="out/tune", fit_gnss=False, gnss_markov=False,
         validate=(), leave_one_out=False, scheduler="local", force=False, max_iter=None, argv=None,
         progress=sys.stderr, horizon=None) -> dict:
    """The whole command; returns what it computed (for tests and scripts). ``max_iter`` None: 60 IPOPT
    iterations (EKF, UKF), :data:`SMO_MAX_ITER` Nelder-Mead ones (SMO)."""
    if estimator not in ESTIMATORS:
        raise TuneError(f"--estimator: tune fits the Kalman filters' noise and the SMO's gains ({', '.join(ESTIMATORS)}); "
                        f"got {estimator!r} (the MHE uses the EKF's weights: tune the EKF)")
    if estimator == "smo":
        return tune_smo(log_paths, vehicle_path, out, validate, leave_one_out, max_iter or SMO_MAX_ITER, argv,
                        progress, horizon, fit_gnss=fit_gnss, gnss_markov=gnss_markov, scheduler=scheduler, force=force)
    if horizon is not None:
        raise TuneError("--horizon: the SMO's criterion (--estimator smo); the Kalman filters' is the likelihood")
    max_iter = max_iter or 60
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


# -- the SMO: gains and cut-off by the H-ahead pose prediction error ----------------------------------

#: Nelder-Mead iterations at most of `tune --estimator smo` (default).
SMO_MAX_ITER = 150


def smo_setup(vehicle, horizon):
    """(SMOOptions of the vehicle file, its gains, the horizon) for `tune --estimator smo`."""
    from slipest.models import smo_tune
    from slipest.models.smo import SMOOptions

    smo = vehicle.smo
    opts = SMOOptions(**{k: smo[k] for k in ("cutoff_hz", "profile") if k in smo})
    gains = {k: v for k, v in smo.items() if k not in logs_mod.vehicle.SMO_OPTION_KEYS}
    h = float(horizon if horizon is not None else smo.get("tune_horizon", smo_tune.HORIZON_S))
    if not (np.isfinite(h) and h > 0):
        raise TuneError(f"--horizon: must be > 0 s, got {h}")
    return opts, gains, h


def tuned_smo_text(vehicle_path, res, horizon: float, argv: list[str]) -> str:
    """The vehicle file with its [smo] gains and cut-off replaced (tomlkit: comments and layout kept)."""
    import tomlkit

    doc = tomlkit.parse(Path(vehicle_path).read_text(encoding="utf-8-sig"))
    if "smo" not in doc:
        doc["smo"] = tomlkit.table()
    smo = doc["smo"]
    for k, v in res.values.items():
        smo[k] = float(f"{v:.6g}")
    first = next(iter(res.values))
    smo[first].comment(f"tuned by slipest tune --estimator smo (pose prediction error over {horizon:g} s); "
                       "see its report.md")
    head = f"# Tuned by `slipest {' '.join(argv)}` (report.md beside this file).\n"
    return head + tomlkit.dumps(doc)


def smo_prediction_figure(path, crit, i, X0, X1, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from slipest.models.smo import SMO_CHANNELS

    names = crit.model.measurements[:SMO_CHANNELS]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.0 * len(names)), sharex=True, squeeze=False)
    for X, label in ((X0, "before (vehicle file)"), (X1, "after (tuned)")):
        t, e = crit.errors(i, X)
        for c, ax in enumerate(axes[:, 0]):
            ax.plot(t, e[:, c], ".", ms=2, alpha=0.6, label=label)
    for c, ax in enumerate(axes[:, 0]):
        ax.set_ylabel(f"{names[c]}\nerror / std", fontsize=8)
        ax.grid(alpha=0.3)
    _save_before_after(fig, axes, title, path)


def _per_log_table(logs, crit, c0, c1) -> str:
    rows = []
    for lg, j, a, b in zip(logs, crit._starts, c0, c1):
        n = max(j[0].size, 1)
        rows.append([str(lg.name), str(j[0].size), f"{a / n:.4g}", f"{b / n:.4g}", f"{(b - a) / a:+.1%}"])
    return markdown_table(["log", "pose fixes scored", "criterion per fix, vehicle file", "tuned", "change"], rows)


def tune_smo(log_paths, vehicle_path, out, validate, leave_one_out, max_iter, argv, progress, horizon,
             fit_gnss, gnss_markov, scheduler, force) -> dict:
    from slipest.models import smo_tune

    for flag, given in (("--fit-gnss", fit_gnss), ("--gnss-markov", gnss_markov), ("--force", force),
                        ("--scheduler", scheduler not in ("local", "serial"))):
        if given:
            raise TuneError(f"{flag}: for the Kalman filters' fit; the SMO's tuning runs here, serially, and "
                            "always writes its tuned vehicle file")
    if not log_paths:
        raise TuneError("no LOG given")
    out = Path(out)
    check_out_dir(out.resolve())
    argv = argv or ["tune", *map(str, log_paths), "--vehicle", str(vehicle_path), "--estimator", "smo"]
    vehicle, model, fit_logs = load_logs(log_paths, vehicle_path)
    held = load_logs(validate, vehicle_path)[2] if validate else []
    opts, gains, h = smo_setup(vehicle, horizon)
    meas_std = vehicle.tuning.meas_std
    try:
        crit = smo_tune.Criterion(model, opts, meas_std, fit_logs, h)
        settings = smo_tune.default_settings(model, gains, opts.cutoff_hz, fit_logs)
    except ValueError as e:
        raise TuneError(f"{vehicle.path}: {e}") from None
    if vehicle.tune_bounds:
        try:
            settings = smo_tune.default_settings(model, gains, opts.cutoff_hz, fit_logs, vehicle.tune_bounds)
        except ValueError as e:   # a [tune.bounds] entry for a setting not tuned, or not around its start
            raise TuneError(f"{vehicle.where('tune.bounds')}: [tune.bounds]: {e}") from None
    if crit.n_terms == 0:
        raise TuneError(f"no pose fix {h:g} s after a step in the logs: nothing to score (--horizon)")
    print(f"slipest tune: {len(fit_logs)} log(s), smo, tuning {', '.join(s.name for s in settings)} by the pose "
          f"prediction error over {h:g} s ({crit.n_terms} pose fixes)", file=progress)
    res = smo_tune.tune(crit, settings, max_iter=max_iter, progress=progress)
    start = ({k: v for k, v in res.start.items() if k != "cutoff_hz"}, res.start["cutoff_hz"])
    tuned = (res.gains(), res.values["cutoff_hz"])
    c0, c1 = crit.per_log(*start), crit.per_log(*tuned)
    hcrit = smo_tune.Criterion(model, opts, meas_std, held, h) if held else None
    loo = []
    if leave_one_out and len(fit_logs) > 1:
        for i, lg in enumerate(fit_logs):
            others = smo_tune.Criterion(model, opts, meas_std, fit_logs[:i] + fit_logs[i + 1:], h)
            r = smo_tune.tune(others, settings, max_iter=max_iter, progress=progress, label=f"leave out {i + 1}")
            one = smo_tune.Criterion(model, opts, meas_std, [lg], h)
            loo.append((lg, r, one(*start), one(r.gains(), r.values["cutoff_hz"])))
    text = smo_report_text(argv, vehicle, opts, h, res, crit, fit_logs, c0, c1, held, hcrit, start, tuned, loo)
    X0, X1 = crit.estimates(fit_logs[0], *start), crit.estimates(fit_logs[0], *tuned)
    tuned_text = tuned_smo_text(vehicle_path, res, h, argv)
    write_outputs(out, {"report.md": lambda p: p.write_text(text), "vehicle.toml": lambda p: p.write_text(tuned_text),
                        "prediction.png": lambda p: smo_prediction_figure(
                            p, crit, 0, X0, X1, f"{Path(fit_logs[0].name).name}: pose prediction error over {h:g} s")})
    print(f"slipest tune: criterion {res.criterion0:.6g} -> {res.criterion:.6g} "
          f"({(res.criterion - res.criterion0) / res.criterion0:+.1%})"
          + (f"; at a bound: {', '.join(res.at_bound)}" if res.at_bound else ""), file=progress)
    print(f"report: {out / 'report.md'}; tuned vehicle file: {out / 'vehicle.toml'}", file=progress)
    return {"result": res, "criterion": crit, "held": held, "held_criterion": hcrit, "loo": loo, "horizon": h}


def smo_report_text(argv, vehicle, opts, h, res, crit, fit_logs, c0, c1, held, hcrit, start, tuned, loo) -> str:
    from slipest.models import smo_tune

    model = crit.model
    lines = [f"# slipest tune --estimator smo\n\nCommand: `slipest {' '.join(argv)}`\n",
             f"Vehicle: `{vehicle.path}` (model {model.spec.name}); the SMO's profile {opts.profile}. The SMO has no "
             "noise model, so no likelihood: its gains and equivalent-control cut-off are tuned by what it can be "
             f"judged by without truth, the error of the pose it predicts {h:g} s ahead. From the SMO's estimate at "
             "each step, the pose is dead-reckoned with the model's kinematics, the logged wheel speeds and the "
             f"slip estimates of that step held (no correction) to the pose fix {h:g} s later, and compared with "
             "it, each channel divided by its declared std ([noise]); the squares summed over the fixes and the "
             f"{len(fit_logs)} log(s). No ground truth used.\n",
             f"Why {h:g} s and not one step: over one step a slip error moves the pose by far less than the GNSS "
             "noise, so the one-step error does not tell good slips from zero slips; over about a second it "
             "does (`slipest.models.smo_tune`, docs/estimators/smo.md \"Tuning\").\n",
             "## Search\n\nNelder-Mead (scipy) in the log of the settings, bounded, from the vehicle file's values: "
             "the SMO's sign terms and its sliding switch make the criterion non-smooth (a gain below its Lyapunov "
             f"bound loses the sliding mode), so no gradient method (IPOPT) is used. {res.iterations} iterations, "
             f"{res.evaluations} evaluations, {res.seconds:.1f} s; {res.message.rstrip('.')}. Criterion {res.criterion0:.6g} "
             f"(vehicle file) -> {res.criterion:.6g} (tuned), {(res.criterion - res.criterion0) / res.criterion0:+.1%}; "
             f"{crit.n_terms} pose fixes.\n",
             "Per log:\n\n" + _per_log_table(fit_logs, crit, c0, c1) + "\n"]
    rows = [[s.name, _g(s.start), _g(res.values[s.name]), f"[{s.lower:.3g}, {s.upper:.3g}]",
             "yes" if s.name in res.at_bound else "no"] for s in res.settings]
    lines.append("## Tuned settings\n\n" + markdown_table(["setting", "start (vehicle file)", "tuned", "bounds",
                                                           "at bound"], rows)
                 + f"\n\nBounds: the start divided and multiplied by {smo_tune.BOUND_FACTOR:g} (the cut-off: divided "
                 f"by {smo_tune.CUTOFF_LOW_FACTOR:g}, and below {smo_tune.CUTOFF_MAX_FRACTION:g} of the sample rate). "
                 + (f"At a bound: {', '.join(res.at_bound)}: the criterion would go further; widen the start in the "
                    "vehicle file to let it." if res.at_bound else "None at a bound.")
                 + "\n\n![prediction errors](prediction.png)\n")
    if held:
        h0, h1 = hcrit.per_log(*start), hcrit.per_log(*tuned)
        lines.append("## Held-out logs (--validate)\n\nThe criterion of the tuned settings on logs not used for "
                     "tuning.\n\n" + _per_log_table(held, hcrit, h0, h1) + "\n")
    if loo:
        rows = [[str(lg.name), f"{a:.6g}", f"{b:.6g}", f"{(b - a) / a:+.1%}"]
                + [_g(r.values[s.name]) for s in res.settings] for lg, r, a, b in loo]
        lines.append("## Leave one log out\n\nEach log scored by the settings tuned on the others.\n\n"
                     + markdown_table(["left out", "criterion, vehicle file", "tuned on the others", "change"]
                                      + [s.name for s in res.settings], rows) + "\n")
    return "\n".join(lines)


__all__ = ["tune", "TuneError", "fit_spec", "load_logs", "tuned_vehicle_text", "tuned_smo_text"]
