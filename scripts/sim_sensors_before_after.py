"""Slip RMSE and start-up settling on the simulator's skid-steer scenarios, before and after the real-vehicle
work (issue 11, items 1-2), in one run on the same scenarios and seeds; writes docs/results/sim_before_after.md.

    python scripts/sim_sensors_before_after.py [--scenario sim_start_stop,sim_turns,sim_spiral]
        [--estimators ekf,ukf,smo,mhe] [--seed 0] [--wheels encoder,command] [--out docs/results/sim_before_after.md]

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
Item 3 of the issue (health: gating, divergence bit) is another branch's and not in this run.
Scoring as `slipest compare`: RMSE over the samples where the true slip is defined; settling as
slipest.models.simulator.start_settling (per start from rest, the time until the RMS slip error over
the next second stays under 0.05; median and max over the starts; "-": not settled).

Re-opening a held slip's covariance at a start (item 2 of the issue), measured here and not landed: after
the step at which a held slip becomes observable again, having been held at least T s, its row and
column of P are set to the prior's (P0, zero cross-covariance), for the EKF and the UKF ("after" settings).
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
#: s, held at least this long before a re-opening (0: every start; 1: only after standing a second).
REOPEN_AFTER = (0.0, 1.0)


def pose_only_run(name: str, sc, U):
    """The plain skid_steer model on the scenario's GNSS pose alone (its first three channels)."""
    p = sc.model.spec
    model = get_model("skid_steer", r=p.r, b=p.b, min_wheel_speed=p.min_wheel_speed)
    base = default_tuning(model)
    tuning = Tuning(base.process_std, tuple(float(s) for s in sc.meas_std[:POSE]), base.init_std)
    est = estimators.make(name, model, tuning) if estimators.takes_tuning(name) else estimators.make(name, model)
    res = est.run(sc.t, U, sc.Z[:, :POSE], mask=sc.mask[:, :POSE])
    return np.column_stack([res.x, np.zeros(sc.K)])   # b_g: not estimated


def reopening(est, after_s: float):
    """``est`` (EKF or UKF) re-opening a held slip's covariance to the prior's at a start (module docstring)."""
    step = est._step
    held = np.zeros(est.model.nx)
    slips = est.model.slip_index
    p0 = est.tuning.p0

    def _step(u, z, dt, mask):
        commit, res = step(u, z, dt, mask)
        obs = np.asarray(est.model.observable(est.x, u, est.model.p)).reshape(-1)   # the step's observability

        def commit_and_reopen():
            commit()
            again = [i for i in slips if obs[i] == 1 and held[i] > 0 and held[i] >= after_s]
            for i in slips:
                held[i] = held[i] + dt if obs[i] == 0 else 0.0
            if again:
                P = est.P.copy()
                for i in again:
                    P[i, :] = 0.0
                    P[:, i] = 0.0
                    P[i, i] = p0[i, i]
                est.P, est.L = P, np.linalg.cholesky(P)
        return commit_and_reopen, res

    est._step = _step
    return est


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
    ap.add_argument("--out", default=str(ROOT / "docs" / "sim_before_after.md"))
    a = ap.parse_args(argv)
    names = a.estimators.split(",")
    head = ["scenario", "wheels", "estimator", "settings", "RMSE i_l", "RMSE i_r", "RMSE alpha",
            "settling median / max s"]
    rows, reopen_rows = [], []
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
                if e in ("ekf", "ukf"):
                    for T in REOPEN_AFTER:
                        X = reopening(build_estimator(e, sc), T).run(sc.t, U_after, sc.Z, mask=sc.mask).x
                        rmse, settle = scores(sc, X)
                        reopen_rows.append([sname, wheels, e, f"after + re-open (held >= {T:g} s)",
                                            *(f"{r:.4f}" for r in rmse), settle])
                print(f"{sname} {wheels} {e} done", file=sys.stderr)
    table = markdown_table(head, rows)
    reopen = markdown_table(head, reopen_rows) if reopen_rows else "(no EKF or UKF in this run)"
    cmd = "python scripts/sim_sensors_before_after.py " + " ".join(
        f"--{k} {v}" for k, v in (("scenario", a.scenario), ("estimators", a.estimators), ("seed", a.seed),
                                  ("wheels", a.wheels)))
    print(table + "\n\nRe-opening the held slips' covariance at a start (measured, not landed):\n\n" + reopen)
    page = ("<!-- generated by scripts/sim_sensors_before_after.py: do not edit; rerun it -->\n"
            "# Simulator scenarios: before and after the real-vehicle work\n\n"
            f"Printed by `{cmd}` (the simulator's own dynamics and sensors, not the estimators' model; "
            f"truth known; seed {a.seed} draws the sensors' errors).\n\n"
            + __doc__.split("\n\n", 2)[2].split("\nRe-opening a held")[0].strip() + "\n\n" + table + "\n\n## Re-opening a held slip's covariance at a start: measured, not landed\n\n"
            "After the step at which a held slip becomes observable again, having been held at least T s, its "
            "row and column of P are set to the prior's (P0, zero cross-covariance); EKF and UKF with the "
            "\"after\" settings. Compare with their \"after\" rows above.\n\n" + reopen + "\n")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page)
    print(f"written: {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
