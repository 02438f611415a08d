"""Slip RMSE and start-up settling on the simulator's skid-steer scenarios, before and after the real-vehicle
work (issue 11, items 1-2), in one run on the same scenarios and seeds; writes docs/bench/sim-before-after.md (scripts/docpage.py).

    python scripts/sim_sensors_before_after.py [--scenario sim_start_stop,sim_turns,sim_spiral]
        [--estimators ekf,ukf,smo,mhe] [--seed 0] [--wheels encoder,command] [--no-page]

Per scenario, per wheel signal the log has (the encoders; or the commanded speeds, ``make_scenario(...,
wheels="command")``), per estimator:

- before: the plain skid_steer model on the GNSS pose alone (X, Y, phi: the gyro and the GNSS velocity
  were not read), and commanded wheel speeds taken as if they were encoder speeds (they could not be
  declared);
- after: the skid_steer_gyro_doppler model on every sensor the simulated vehicle has, and commanded
  speeds declared (kind = "command", lag_s = the drives' lag: slipest.models.command);
- zero slip, the floor an estimator must beat.

Tuning chosen once (README "Tuning"): the model's DEFAULT_TUNING, R the scenario's honest sensor noise
(slipest.compare.build_estimator). The heading at the start comes from the two antennas in both (these
scenarios measure it at their first step, so the GNSS-velocity course of Model.initial_state does not
act here). The SMO's observer reads X, Y, phi only: its encoder rows are the same before and after.
Both run with the default health settings (item 3 of the issue: the NIS gate, the divergence test).
Scoring as `slipest compare`: RMSE over the samples where the true slip is defined; settling as
slipest.models.simulator.start_settling (per start from rest, the time until the RMS slip error over
the next second stays under 0.05; median and max over the starts; "-": not settled).

Re-opening a held slip's covariance at a start (item 2 of the issue, HealthOptions.start_reopen_s): measured by
scripts/start_reopen.py (docs/bench/start-reopen.md).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from slipest.compare import build_estimator, defined_samples
from slipest.models import estimators, get_model, simulator
from slipest.models.command import actual_inputs
from slipest.models.estimator import Tuning, default_tuning
from slipest.report import markdown_table

POSE = 3   # X, Y, phi: the first three measurements of both models
ROOT = Path(__file__).resolve().parents[1]


def pose_only_run(name: str, sc, U):
    """The plain skid_steer model on the scenario's GNSS pose alone (its first three channels)."""
    p = sc.model.spec
    model = get_model("skid_steer", r=p.r, b=p.b, min_wheel_speed=p.min_wheel_speed)
    base = default_tuning(model)
    tuning = Tuning(base.process_std, tuple(float(s) for s in sc.meas_std[:POSE]), base.init_std)
    est = estimators.make(name, model, tuning) if estimators.takes_tuning(name) else estimators.make(name, model)
    res = est.run(sc.t, U, sc.Z[:, :POSE], mask=sc.mask[:, :POSE])
    return np.column_stack([res.x, np.zeros(sc.K)])   # b_g: not estimated


def scores(sc, X) -> tuple[list[float], str]:
    """(RMSE per slip state, settling "median / max" over the starts)."""
    defined = defined_samples(sc)
    rmse = []
    for s in sc.model.spec.slip_states:
        j = sc.model.state_index(s)
        d = defined[:, j]
        rmse.append(math.sqrt(float(np.mean((X[d, j] - sc.x_true[d, j]) ** 2))))
    st = np.array(simulator.start_settling(sc, X))
    ok = st[np.isfinite(st)]
    settle = (f"{np.median(ok):.2f} / {ok.max():.2f}" if ok.size else "-") \
        + (f" ({st.size - ok.size} of {st.size} not settled)" if ok.size < st.size else "")
    return rmse, settle


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="sim_start_stop,sim_turns,sim_spiral")
    ap.add_argument("--estimators", default="ekf,ukf,smo,mhe")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--wheels", default="encoder,command")
    a = ap.parse_args(argv)
    names = a.estimators.split(",")
    head = ["scenario", "wheels", "estimator", "settings", "RMSE i_l", "RMSE i_r", "RMSE alpha",
            "settling median / max s"]
    rows = []
    for sname in a.scenario.split(","):
        for wheels in a.wheels.split(","):
            sc = simulator.make_scenario(sname, seed=a.seed, wheels=wheels)
            U_after = sc.U if wheels == "encoder" else actual_inputs(sc.t, sc.U, sc.extras["command_lag"])
            rmse, settle = scores(sc, np.zeros_like(sc.x_true))
            rows.append([sname, wheels, "-", "zero slip", *(f"{r:.4f}" for r in rmse), "-"])
            for e in names:
                for label, X in (("before", pose_only_run(e, sc, sc.U)),
                                 ("after", build_estimator(e, sc).run(sc.t, U_after, sc.Z, mask=sc.mask).x)):
                    rmse, settle = scores(sc, X)
                    rows.append([sname, wheels, e, label, *(f"{r:.4f}" for r in rmse), settle])
                print(f"{sname} {wheels} {e} done", file=sys.stderr)
    table = markdown_table(head, rows)
    print(f"The simulator's own dynamics and sensors, not the estimators' model; truth known; seed {a.seed} draws "
          "the sensors' errors.\n\n"
          + __doc__.split("\n\n", 2)[2].split("\nRe-opening a held")[0].strip() + "\n\n" + table + "\n\nRe-opening a "
          "held slip's covariance at a start (HealthOptions.start_reopen_s, off in the \"after\" settings here): "
          "[its own page](start-reopen.md).")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import docpage

    sys.exit(docpage.main(main, "sim-before-after", "Simulator scenarios: before and after the real-vehicle work"))
