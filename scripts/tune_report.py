"""`slipest tune` on the simulator's logs (truth known, never given to the fit): prints the figures and
writes them into docs/bench/tune.md (scripts/docpage.py).

1. fitted noise against the simulator's true noise (white GNSS: the gyro's and the Doppler's std, GNSS held;
   correlated GNSS: the Gauss-Markov std and time constant with --gnss-markov);
2. slip RMSE on held-out logs with the default settings, the truth's noise and the tuned settings, per
   estimator, causal and smoothed;
3. the degenerate fit caught: the white-noise GNSS fit on correlated GNSS errors;
4. tune wall time for 1, 4 and 16 logs, serial and on a 2-worker distributed.LocalCluster (a fixed
   number of IPOPT iterations, so the two do the same work; median of --repeats runs; the ratio);
5. the validate report of the tuned settings on the held-out logs.

    .venv/bin/python scripts/tune_report.py [--duration 20] [--repeats 3] [--no-page]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
import types
from pathlib import Path

import numpy as np

from slipest import estimate, tune
from slipest.codegen.jit import compiled
from slipest.models import estimators, likelihood as lk, simulator as sim
from slipest.models.estimator import DEFAULT_TUNING, Tuning
from slipest.report import markdown_table

FIT = [("sim_turns", 0), ("sim_spiral", 1), ("sim_start_stop", 2), ("sim_turns", 3)]
HELD = [("sim_spiral", 10), ("sim_turns", 11)]
ANTENNA = (("antenna_std", 0.02),)


def logs_of(specs, noise, duration):
    out, scs = [], []
    for name, seed in specs:
        sc = sim.make_scenario(name, noise=noise, seed=seed, duration=duration)
        scs.append(sc)
        out.append(lk.LogData(f"{name} seed {seed}", sc.t, sc.U, sc.Z, sc.mask))
    return scs, out


def truth_tuning(sc) -> Tuning:
    base = DEFAULT_TUNING["skid_steer_gyro_doppler"]
    return Tuning(base.process_std, tuple(float(v) for v in sc.meas_std), base.init_std)


def fit_spec(sc, logs, tuning, **kw):
    present = np.any(np.vstack([lg.mask[1:] for lg in logs]) == 1, axis=0)
    return lk.FitSpec(sc.model.spec, "ekf", tuning, lk.default_params(sc.model.spec, tuning, present, ANTENNA, **kw),
                      ANTENNA, gnss_markov=kw.get("gnss_markov", False), jit=compiled)


def slip_rmse(sc, tuning) -> dict[str, float]:
    """RMSE of i_l, i_r (pooled) per estimator, causal and smoothed, against the true slips."""
    stream = types.SimpleNamespace(t=sc.t, U=sc.U, Z=sc.Z, mask=sc.mask, locs=None)
    truth = np.column_stack([sc.extras["slips"][s] for s in ("i_l", "i_r")])
    ok = np.all(np.isfinite(truth), axis=1)
    j = [sc.model.state_index(s) for s in ("i_l", "i_r")]
    out = {}
    for name in ("ekf", "ukf", "mhe"):
        est = estimators.make(name, sc.model, tuning)
        kept = {}
        causal = estimate.run_estimator(est, stream, record=estimate._recorder(kept))
        smooth = estimate.smoothed_run(est, stream, causal, kept, None)
        for label, r in (("causal", causal), ("smoothed", smooth)):
            out[f"{name} {label}"] = math.sqrt(float(np.mean((r.x[ok][:, j] - truth[ok]) ** 2)))
    return out


def timing(fs, logs16, repeats, max_iter):
    from distributed import Client, LocalCluster

    rows = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            Client(cl) as client:
        lk.total(fs, logs16[:1], lk.theta_of(fs), lk.Executor(client))   # workers load the compiled chunks
        for n in (1, 4, 16):
            logs = logs16[:n]
            ser, clu = [], []
            for _ in range(repeats):      # alternately, the same work each
                ser.append(_timed(fs, logs, "serial", max_iter))
                clu.append(_timed(fs, logs, client, max_iter))
            s, c = statistics.median(ser), statistics.median(clu)
            rows.append([str(n), f"{s:.1f}", f"{c:.1f}", f"{c / s:.2f}"])
            print(f"  {n} logs: serial {s:.1f} s, LocalCluster(2) {c:.1f} s", file=sys.stderr, flush=True)
    return rows


def _timed(fs, logs, scheduler, max_iter):
    ex = lk.Executor(scheduler)
    t0 = time.perf_counter()
    lk.fit(fs, logs, ex, max_iter=max_iter, progress=None, tol=1e-12)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=20.0, help="s per simulated log (default 20)")
    ap.add_argument("--repeats", type=int, default=3, help="timing runs per configuration (median; default 3)")
    ap.add_argument("--timing-iterations", type=int, default=10, help="IPOPT iterations of a timed fit (default 10)")
    a = ap.parse_args(argv)
    parts = [f"Fit logs: {', '.join(f'{n} seed {s}' for n, s in FIT)}; held out: "
             f"{', '.join(f'{n} seed {s}' for n, s in HELD)}; {a.duration:g} s each (skid-steer with gyro and GNSS "
             "Doppler, 50 Hz steps, GNSS 10 Hz). The fit sees the logs only; the truth is used here to score it.\n"]

    print("1. white GNSS: fit with GNSS held", file=sys.stderr)
    scs, logs = logs_of(FIT, "gaussian", a.duration)
    hscs, held = logs_of(HELD, "gaussian", a.duration)
    start = truth_tuning(scs[0])
    fs = fit_spec(scs[0], logs, start)
    res = lk.fit(fs, logs, lk.Executor("local"), progress=sys.stderr)
    true_ms = scs[0].meas_std
    rows = [["yaw_rate_std (rad/s)", f"{true_ms[3]:.4g}", f"{res.values['yaw_rate_std']:.4g}",
             f"{res.std_errors['yaw_rate_std']:.2g}"],
            ["velocity_std (m/s)", f"{true_ms[4]:.4g}", f"{res.values['velocity_std']:.4g}",
             f"{res.std_errors['velocity_std']:.2g}"],
            ["process_std.b_g (rad/s/sqrt(s))", f"{scs[0].extras['run'].spec.sensors.gyro_bias_walk:.3g}",
             f"{res.values['process_std.b_g']:.3g}", f"{res.std_errors['process_std.b_g']:.2g}"]]
    check = lk.check_fit(res, logs)
    parts.append("## 1. Fitted noise against the simulator's\n\nWhite GNSS errors (noise `gaussian`), GNSS noise held "
                 f"at its physical value (the default). IPOPT {res.status}, {res.iterations} iterations, log-likelihood "
                 f"{res.loglik0:.1f} -> {res.loglik:.1f}; the checks: "
                 + ("passed" if not check.degenerate else "degenerate: " + "; ".join(check.reasons)) + ".\n\n"
                 + markdown_table(["setting", "simulator's true value", "fitted", "approx. std error"], rows)
                 + "\n\nThe true yaw-rate and velocity stds are the gyro's and the Doppler's noise with the encoders' "
                 "quantisation seen through the model (`simulator.meas_std`); the slips' process noise has no "
                 "true value (the slips come out of the simulator's dynamics). All fitted settings:\n\n"
                 + tune.param_table(res) + "\n")

    print("1b. correlated GNSS: --gnss-markov", file=sys.stderr)
    mscs, mlogs = logs_of(FIT, "gnss_markov", a.duration)
    fsm = fit_spec(mscs[0], mlogs, truth_tuning(mscs[0]), gnss_markov=True)
    resm = lk.fit(fsm, mlogs, lk.Executor("local"), progress=sys.stderr)
    s = mscs[0].extras["run"].spec.sensors
    parts.append("Correlated GNSS errors (noise `gnss_markov`: a Gauss-Markov part per antenna and axis on top of "
                 f"the white one), fitted with `--gnss-markov`. IPOPT {resm.status}, {resm.iterations} iterations:\n\n"
                 + markdown_table(["setting", "simulator's true value", "fitted", "approx. std error"], [
                     ["gnss_markov_std (m)", f"{s.gnss_markov_std:g}", f"{resm.values['gnss_markov_std']:.4g}",
                      f"{resm.std_errors['gnss_markov_std']:.2g}"],
                     ["gnss_markov_tau (s)", f"{s.gnss_markov_tau:g}", f"{resm.values['gnss_markov_tau']:.4g}",
                      f"{resm.std_errors['gnss_markov_tau']:.2g}"],
                     ["yaw_rate_std (rad/s)", f"{true_ms[3]:.4g}", f"{resm.values['yaw_rate_std']:.4g}",
                      f"{resm.std_errors['yaw_rate_std']:.2g}"]]) + "\n")

    print("2. slip RMSE on the held-out logs", file=sys.stderr)
    tunings = {"default settings": DEFAULT_TUNING["skid_steer_gyro_doppler"], "truth's noise": truth_tuning(hscs[0]),
               "tuned": res.tuning()}
    table = {}
    for label, tng in tunings.items():
        vals = [slip_rmse(sc, tng) for sc in hscs]
        table[label] = {k: float(np.mean([v[k] for v in vals])) for k in vals[0]}
    cols = list(next(iter(table.values())))
    parts.append("## 2. Slip RMSE on the held-out logs\n\nRMSE of i_l and i_r against the simulator's true slips (where "
                 "defined), mean over the held-out logs. Default settings: `DEFAULT_TUNING`; the truth's noise: R from "
                 "the simulator's sensors with the default process noise (what `slipest simulate` writes into "
                 "`vehicle.toml`: the fit's start); tuned: the fit of section 1. Smoothed: RTS (EKF, UKF), fixed lag "
                 "N/2 (MHE).\n\n" + markdown_table(["settings"] + cols,
                                                   [[k] + [f"{v[c]:.4f}" for c in cols] for k, v in table.items()])
                 + "\n")

    print("3. the degenerate fit", file=sys.stderr)
    fsd = fit_spec(mscs[0], mlogs, truth_tuning(mscs[0]), fit_gnss=True)
    resd = lk.fit(fsd, mlogs, lk.Executor("local"), progress=sys.stderr)
    chk = lk.check_fit(resd, mlogs)
    parts.append("## 3. A degenerate fit caught\n\nThe white-noise fit of the GNSS noise too (`--fit-gnss`) on the "
                 "correlated GNSS errors: " + ("**degenerate**, so no tuned vehicle file is written:\n\n"
                                               + "\n".join(f"- {r}" for r in chk.reasons) if chk.degenerate
                                               else "NOT caught") + "\n\n" + tune.param_table(resd) + "\n")

    print("4. timing", file=sys.stderr)
    _, logs16 = logs_of([(FIT[k % 3][0], 100 + k) for k in range(16)], "gaussian", a.duration)
    rows = timing(fs, logs16, a.repeats, a.timing_iterations)
    parts.append(f"## 4. Tune wall time\n\n{a.timing_iterations} IPOPT iterations (the same work for both; the "
                 "standard errors included), median of "
                 f"{a.repeats} runs, serial and on a `distributed.LocalCluster` of 2 worker processes on this "
                 "2-core machine (shared with other jobs: the ratio is the figure to read).\n\n"
                 + markdown_table(["logs", "serial s", "LocalCluster(2) s", "cluster / serial"], rows) + "\n")

    print("5. validate", file=sys.stderr)
    tbl, h0, h1 = tune.score_logs(fs, res.theta0, res.theta, held)
    parts.append("## 5. The validate report on the held-out logs\n\nAs `slipest tune --validate` writes it: the "
                 "settings of section 1 on logs not used for the fit.\n\n" + tbl + "\n\n"
                 + tune.channel_table(lk.channel_stats(fs.model(), h0), lk.channel_stats(fs.model(), h1)) + "\n")
    print("\n".join(parts))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import docpage

    sys.exit(docpage.main(main, "tune", "Tuning the noise from the logs: `slipest tune` on the simulator"))
