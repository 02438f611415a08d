"""Re-opening a held slip's covariance at a start (issue 11 item 2; HealthOptions.start_reopen_s): slip RMSE,
start-up settling and the number of re-openings per setting, on the simulator's skid-steer scenarios and
several seeds, in one run; writes docs/bench/start-reopen.md (scripts/docpage.py).

    python scripts/start_reopen.py [--scenario sim_start_stop,sim_turns,sim_spiral] [--wheels encoder,command]
        [--estimators ekf,ukf,mhe] [--seeds 0,1,2] [--settings off,0.02,0.5,1,2] [--mhe-seeds 0]
        [--mhe-settings off,0.5] [--jobs 2] [--no-page]

Each run is the "after" estimator of scripts/sim_sensors_before_after.py (the skid_steer_gyro_doppler model on
every sensor, commanded speeds declared with the drives' lag, the model's DEFAULT_TUNING with the scenario's
sensor noise: slipest.compare.build_estimator) with HealthOptions(start_reopen_s=T); "off" (T = inf) is the
shipped default. The MHE (whose arrival EKF re-opens) runs on --mhe-seeds and --mhe-settings only: one run
takes minutes on a shared 2-core machine. Scoring as `slipest compare`: RMSE over the samples where the true
slip is defined, the mean over the seeds; settling as slipest.models.simulator.start_settling (per start from
rest, the time until the RMS slip error over the next second stays under 0.05), median and max over every
start of every seed; re-openings: the health counter start_reopened summed over the seeds.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from slipest.compare import build_estimator, defined_samples
from slipest.models import estimators, simulator
from slipest.models.command import actual_inputs
from slipest.report import markdown_table

ROOT = Path(__file__).resolve().parents[1]

FINDING = """\
After the step at which a held slip (SLIP_HELD: its wheel stopped) becomes observable again, having been held
at least start_reopen_s, its variance is set to the prior's (P0) and its cross-covariances to 0
(slipest.models.health.reopen_slip; the MHE: its arrival EKF's covariance). While a slip is held our filters
keep its variance (no process noise, no gain: the EKF's consider updates, the UKF's zeroed gain rows;
tests/test_health.py checks it per held step), so a start meets the variance the slip had when the
vehicle stopped, not one that shrank while standing: re-opening throws away what the filter learnt of
the terrain before the stop. How long a wheel is held depends on the wheel signal: with encoders the
simulator's stops hold it for under 1 s at a time (the measured speed crosses the model's
min_wheel_speed several times while the vehicle slows down and stands), so 1 s re-opens only at the
first start of a log (it stands 1.02 s at the beginning); a commanded speed's lagged actual speed
stays under it longer, so with commanded wheels 1 s re-opens at later starts too. 2 s re-opens nowhere in these scenarios ("re-openings" 0:
the same numbers as "off")."""


def parse_setting(text: str) -> float:
    return math.inf if text == "off" else float(text)


def one_run(job):
    """(RMSE per slip, settling times per start, re-openings) of one (scenario, wheels, seed, estimator, T)."""
    sname, wheels, seed, name, T = job
    sc = simulator.make_scenario(sname, seed=seed, wheels=wheels)
    U = sc.U if wheels == "encoder" else actual_inputs(sc.t, sc.U, sc.extras["command_lag"])
    base = build_estimator(name, sc)
    est = estimators.make(name, sc.model, base.tuning,
                          health=dataclasses.replace(base.health.options, start_reopen_s=T))
    res = est.run(sc.t, U, sc.Z, mask=sc.mask)
    defined = defined_samples(sc)
    rmse = []
    for s in sc.model.spec.slip_states:
        j = sc.model.state_index(s)
        d = defined[:, j]
        rmse.append(math.sqrt(float(np.mean((res.x[d, j] - sc.x_true[d, j]) ** 2))))
    return rmse, simulator.start_settling(sc, res.x), res.health["start_reopened"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="sim_start_stop,sim_turns,sim_spiral")
    ap.add_argument("--wheels", default="encoder,command")
    ap.add_argument("--estimators", default="ekf,ukf,mhe")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--settings", default="off,0.02,0.5,1,2", help="start_reopen_s values (s; off: inf)")
    ap.add_argument("--mhe-seeds", default="0")
    ap.add_argument("--mhe-settings", default="off,0.5")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    keys = []
    for sname in a.scenario.split(","):
        for wheels in a.wheels.split(","):
            for name in a.estimators.split(","):
                mhe = name.startswith("mhe")
                seeds = [int(v) for v in (a.mhe_seeds if mhe else a.seeds).split(",")]
                for setting in (a.mhe_settings if mhe else a.settings).split(","):
                    keys.append(((sname, wheels, name, setting), [(sname, wheels, sd, name, parse_setting(setting))
                                                                  for sd in seeds]))
    jobs = [j for _, js in keys for j in js]
    with ProcessPoolExecutor(a.jobs) as pool:
        results = dict(zip(jobs, pool.map(one_run, jobs)))
    rows = []
    for (sname, wheels, name, setting), js in keys:
        out = [results[j] for j in js]
        st = np.array([v for r in out for v in r[1]])
        ok = st[np.isfinite(st)]
        settle = (f"{np.median(ok):.2f} / {ok.max():.2f}" if ok.size else "-") \
            + (f" ({st.size - ok.size} of {st.size} not settled)" if ok.size < st.size else "")
        rows.append([sname, wheels, name, setting if setting == "off" else f"{setting} s",
                     ",".join(str(j[2]) for j in js), str(sum(r[2] for r in out)),
                     *(f"{v:.4f}" for v in np.mean([r[0] for r in out], axis=0)), settle])
    table = markdown_table(["scenario", "wheels", "estimator", "start_reopen_s", "seeds", "re-openings",
                            "RMSE i_l", "RMSE i_r", "RMSE alpha", "settling median / max s"], rows)
    print("The simulator's own dynamics and sensors, not the estimators' model; truth known; the seeds draw the "
          "sensors' errors.\n\n" + FINDING + "\n\n" + __doc__.split("\n\n", 2)[2].strip() + "\n\n" + table)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import docpage

    sys.exit(docpage.main(main, "start-reopen", "Re-opening a held slip's covariance at a start"))
