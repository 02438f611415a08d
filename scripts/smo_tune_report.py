"""`slipest tune --estimator smo` on the simulator's logs (truth known, never given to the tuner): does its
criterion, the pose prediction error over a horizon H, rank the SMO's settings as the truth's slip RMSE
does, and do the tuned settings beat the defaults on held-out logs? Writes docs/bench/smo-tune.md (scripts/docpage.py).

1. a grid of settings (all gains scaled together, times the cut-off) on the fit logs: the criterion at
   several horizons (one step, 20 ms, among them) against the truth's slip RMSE, and their rank correlation;
2. tuned at each of --tune-horizons on the fit logs: the held-out logs' slip RMSE and criterion, defaults
   against tuned.

    .venv/bin/python scripts/smo_tune_report.py [--duration 30] [--max-iter 100] [--tune-horizons 0.02,1]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.stats import spearmanr

import docpage
from slipest.models import simulator as sim, smo_tune as st
from slipest.models.smo import DEFAULT_GAINS, SMOOptions
from slipest.report import markdown_table

FIT = [("sim_turns", 0), ("sim_start_stop", 1)]
#: Held out: other seeds of the fit scenarios (the same trajectory and slips, other sensor errors) and a
#: scenario not fitted (sim_spiral: another trajectory, other terrains).
HELD = [("sim_turns", 10), ("sim_start_stop", 11), ("sim_spiral", 12)]
SCALES = (0.5, 1.0, 2.0, 4.0)
CUTOFFS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)


def logs_of(specs, duration):
    scs = [sim.make_scenario(n, seed=s, duration=duration) for n, s in specs]
    return scs, [st.LogData(f"{n} seed {s}", sc.t, sc.U, sc.Z, sc.mask) for (n, s), sc in zip(specs, scs)]


def slip_rmse(sc, X, names) -> float:
    """RMSE of the slips ``names`` (pooled) against the simulator's, where it defines them."""
    truth = np.column_stack([sc.extras["slips"][s] for s in names])
    j = [sc.model.state_index(s) for s in names]
    ok = np.isfinite(truth)
    return float(np.sqrt(np.mean((X[:, j][ok] - truth[ok]) ** 2)))


def scores(crits, scs, logs, gains, cutoff):
    """(criterion per fix at each horizon, i_l/i_r RMSE, alpha RMSE (the turn logs)) over the logs."""
    c0 = next(iter(crits.values()))
    Xs = [c0.estimates(lg, gains, cutoff) for lg in logs]
    per_h = {}
    for h, c in crits.items():
        tot = sum(float(np.sum(c.errors(i, X)[1] ** 2)) for i, X in enumerate(Xs))
        per_h[h] = tot / c.n_terms
    lon = float(np.mean([slip_rmse(sc, X, ("i_l", "i_r")) for sc, X in zip(scs, Xs)]))
    turns = [(sc, X) for sc, X in zip(scs, Xs) if "alpha" in sc.reported_slips]
    lat = float(np.mean([slip_rmse(sc, X, ("alpha",)) for sc, X in turns])) if turns else float("nan")
    return per_h, lon, lat, Xs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="s per simulated log (default 30)")
    ap.add_argument("--horizons", default="0.02,0.2,0.5,1,2", help="horizons (s) of the grid's criterion")
    ap.add_argument("--tune-horizons", default="0.02,1", help="horizons (s) tuned at")
    ap.add_argument("--max-iter", type=int, default=100, help="Nelder-Mead iterations per tune (default 100)")
    a = ap.parse_args(argv)
    horizons = [float(v) for v in a.horizons.split(",")]
    scs, logs = logs_of(FIT, a.duration)
    hscs, held = logs_of(HELD, a.duration)
    model, std = scs[0].model, scs[0].meas_std
    opts = SMOOptions()
    g0, cut0 = DEFAULT_GAINS[model.spec.kind], opts.cutoff_hz
    crits = {h: st.Criterion(model, opts, std, logs, h) for h in horizons}
    print(f"Fit logs: {', '.join(lg.name for lg in logs)}; held out: {', '.join(lg.name for lg in held)}; "
          f"{a.duration:g} s each (skid-steer, 50 Hz wheel steps, GNSS pose at 10 Hz, noise `gaussian`). The "
          "criterion (`slipest.models.smo_tune`) sees the logs only; the truth is used here to score it. "
          "Criterion: per pose fix, the squared pose error (X, Y, heading, each over its declared std) of the "
          "SMO's estimate dead-reckoned H ahead with its slips held. Slip RMSE: i_l and i_r pooled; alpha on "
          "the logs with turns (sim_start_stop is straight). A seed changes the sensor errors only: the "
          "trajectory and the true slips are the scenario's.\n")

    print("## 1. The criterion against the truth's slip RMSE\n")
    print(f"The SMO's default gains ({', '.join(f'{k} {v:g}' for k, v in g0.items())}) all scaled by one factor, "
          f"and the cut-off, on the fit logs. Criterion per pose fix at each horizon H.\n")
    rows, table = [], []
    for scale in SCALES:
        for cut in CUTOFFS:
            per_h, lon, lat, _ = scores(crits, scs, logs, {k: v * scale for k, v in g0.items()}, cut)
            table.append((scale, cut, per_h, lon, lat))
            rows.append([f"{scale:g}", f"{cut:g}"] + [f"{per_h[h]:.4g}" for h in horizons] + [f"{lon:.4f}", f"{lat:.4f}"])
            print(f"  gains x{scale:g}, cut-off {cut:g} Hz: RMSE {lon:.4f}", file=sys.stderr, flush=True)
    ref = []
    _, _, _, Xs = scores(crits, scs, logs, g0, cut0)
    slip = model.slip_index
    for label, fill in (("true slips held", "truth"), ("zero slips held", "zero")):
        vals = []
        for h, c in crits.items():
            tot = 0.0
            for i, (sc, X) in enumerate(zip(scs, Xs)):
                Y = X.copy()
                Y[:, slip] = sc.x_true[:, slip] if fill == "truth" else 0.0
                tot += float(np.sum(c.errors(i, Y)[1] ** 2))
            vals.append(tot / c.n_terms)
        ref.append([label, "(default SMO's pose)"] + [f"{v:.4g}" for v in vals] + ["0" if fill == "truth" else "-", "-"])
    print(markdown_table(["gains x", "cut-off Hz"] + [f"criterion H={h:g} s" for h in horizons]
                         + ["slip RMSE i_l, i_r", "slip RMSE alpha"], rows + ref) + "\n")
    rmse = np.array([r[3] for r in table])
    best, worst = int(np.argmin(rmse)), int(np.argmax(rmse))
    corr = [[f"{h:g}", f"{spearmanr([r[2][h] for r in table], rmse).statistic:.2f}",
             f"{table[best][2][h]:.4g}", f"{table[worst][2][h]:.4g}",
             "yes" if table[best][2][h] < table[worst][2][h] else "no",
             f"{table[int(np.argmin([r[2][h] for r in table]))][3]:.4f}"] for h in horizons]
    print(f"Spearman rank correlation of the criterion with the slip RMSE over the {len(table)} settings; the "
          f"criterion at the RMSE-best settings (gains x{table[best][0]:g}, {table[best][1]:g} Hz, RMSE "
          f"{rmse[best]:.4f}) and at the worst (x{table[worst][0]:g}, {table[worst][1]:g} Hz, RMSE {rmse[worst]:.4f}); "
          "the slip RMSE of the settings the criterion ranks best.\n")
    print(markdown_table(["H s", "rank correlation", "criterion at RMSE-best", "at RMSE-worst", "best < worst",
                          "RMSE of the criterion's best"], corr) + "\n")

    print("## 2. Tuned against the defaults on held-out logs\n")
    print(f"`smo_tune.tune` (what `slipest tune --estimator smo` runs) on the fit logs from the defaults, at most "
          f"{a.max_iter} Nelder-Mead iterations; then the held-out logs' criterion (at the tuning's H) and slip RMSE.\n")
    rows = []
    d_crit = {}
    for h in [float(v) for v in a.tune_horizons.split(",")]:
        crit = st.Criterion(model, opts, std, logs, h)
        hcrit = st.Criterion(model, opts, std, held, h)
        print(f"tuning at H = {h:g} s", file=sys.stderr, flush=True)
        res = st.tune(crit, st.default_settings(model, g0, cut0, logs), max_iter=a.max_iter, progress=sys.stderr)
        if h not in d_crit:
            _, lon0, lat0, _ = scores({h: hcrit}, hscs, held, g0, cut0)
            rows.append([f"defaults (H {h:g} s)"] + [f"{v:g}" for v in g0.values()] + [f"{cut0:g}", "-",
                        f"{hcrit(g0, cut0) / hcrit.n_terms:.4g}", f"{lon0:.4f}", f"{lat0:.4f}"])
            d_crit[h] = lon0
        _, lon1, lat1, _ = scores({h: hcrit}, hscs, held, res.gains(), res.values["cutoff_hz"])
        rows.append([f"tuned at H {h:g} s"] + [f"{res.values[k]:.4g}" for k in g0] + [
            f"{res.values['cutoff_hz']:.4g}", f"{res.criterion0 / crit.n_terms:.4g} -> {res.criterion / crit.n_terms:.4g}"
            + (f" (at bound: {', '.join(res.at_bound)})" if res.at_bound else ""),
            f"{hcrit(res.gains(), res.values['cutoff_hz']) / hcrit.n_terms:.4g}", f"{lon1:.4f}", f"{lat1:.4f}"])
    zero = [np.zeros_like(sc.x_true) for sc in hscs]
    lon_z = float(np.mean([slip_rmse(sc, X, ("i_l", "i_r")) for sc, X in zip(hscs, zero)]))
    lat_z = float(np.mean([slip_rmse(sc, X, ("alpha",)) for sc, X in zip(hscs, zero) if "alpha" in sc.reported_slips]))
    rows.append(["zero slips (no estimator)"] + ["-"] * (len(g0) + 3) + [f"{lon_z:.4f}", f"{lat_z:.4f}"])
    print(markdown_table(["settings"] + list(g0) + ["cut-off Hz", "fit criterion per fix", "held-out criterion per fix",
                                                    "held-out slip RMSE i_l, i_r", "held-out slip RMSE alpha"], rows))
    print("\nSlip RMSE: mean over the held-out logs of each log's RMSE. The zero-slip row is the RMSE of "
          "estimating no slip at all, the floor an estimator has to beat.")
    return 0


if __name__ == "__main__":
    sys.exit(docpage.main(main, "smo-tune", "Tuning the SMO by its pose prediction error: `slipest tune --estimator smo` "
                                            "on the simulator"))
