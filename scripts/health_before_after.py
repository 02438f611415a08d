"""The EKF, UKF and SMO on the simulator's skid-steer scenarios without and with the health rules of
slipest.models.health (the chi-square gate per measurement group with re-opening; the divergence test
runs in both, as an observer), in one run, same scenarios and seeds: slip RMSE, the largest slip error,
and the health counters.

    python scripts/health_before_after.py [--scenario sim_start_stop,sim_turns,sim_spiral] [--seed 0]
        [--estimators ekf,ukf,smo] [--no-page]

"Before" is the gate off (HealthOptions(gate_probability=1)): exactly the estimators before the gate
(the step Function is unchanged; only the gate's extra calls are skipped). The SMO's gate has no
covariance to work from: its innovation variance is the declared R and the move its gains allow since
the last accepted fix (slipest.models.smo, "Health"; docs/estimators/smo.md). Three cases per scenario:

- as simulated (the tuning of `slipest compare`: R from the simulated sensors);
- a GNSS jump: the pose channels X, Y off by 3 m for 0.8 s (8 fixes at 10 Hz) mid-run, the
  multipath a real receiver gives near a wall;
- antenna noise declared 10 times too small (X, Y, phi std / 10): the filter trusts every fix too much
  (the SMO's correction does not read R; only its gate does).

Scoring as `slipest compare`: over the samples where the true slip is defined; RMSE and max error are
over the three slips (i_l, i_r, alpha) together. The table goes to stdout and to
docs/bench/health.md (scripts/docpage.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from slipest.compare import build_estimator, defined_samples
from slipest.models import simulator
from slipest.models.health import HealthOptions
from slipest.report import markdown_table

JUMP_M, JUMP_S = 3.0, 0.8
NOISE_FACTOR = 10.0


def cases(sc):
    """(label, Z, tuning factor for the pose channels' std) of the three cases."""
    Z = sc.Z.copy()
    k0 = sc.K // 2
    k1 = int(np.searchsorted(sc.t, sc.t[k0] + JUMP_S))
    Z[k0:k1, 0:2] += JUMP_M / math.sqrt(2)
    return [("as simulated", sc.Z, 1.0), (f"GNSS jump {JUMP_M:g} m, {JUMP_S:g} s", Z, 1.0),
            (f"antenna noise declared /{NOISE_FACTOR:g}", sc.Z, 1.0 / NOISE_FACTOR)]


def score(sc, x):
    d = defined_samples(sc)
    err = np.concatenate([x[d[:, j], j] - sc.x_true[d[:, j], j] for j in sc.model.slip_index])
    return math.sqrt(float(np.mean(err ** 2))), float(np.max(np.abs(err)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="sim_start_stop,sim_turns,sim_spiral")
    ap.add_argument("--estimators", default="ekf,ukf,smo")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    rows = []
    for sname in a.scenario.split(","):
        sc = simulator.make_scenario(sname, seed=a.seed)
        for label, Z, factor in cases(sc):
            for e in a.estimators.split(","):
                est = build_estimator(e, sc)
                std = list(est.tuning.meas_std)
                std[:3] = [s * factor for s in std[:3]]
                tuning = dataclasses.replace(est.tuning, meas_std=tuple(std))
                runs = {}
                extra = {"gains": est.gains} if e == "smo" else {}  # the scenario's gains, as slipest compare
                for when, health in (("before", HealthOptions(gate_probability=1.0)), ("after", HealthOptions())):
                    r = type(est)(sc.model, tuning, health=health, **extra).run(sc.t, sc.U, Z, mask=sc.mask)
                    runs[when] = (score(sc, r.x), r.health)
                (rb, mb), hb = runs["before"]
                (ra, ma), ha = runs["after"]
                channels = ", ".join(f"{n} {v}" for n, v in ha["gated_channels"].items() if v) or "none"
                rows.append([sname, label, e, f"{rb:.4f}", f"{ra:.4f}", f"{mb:.3f}", f"{ma:.3f}",
                             str(hb["diverged_steps"]), str(ha["diverged_steps"]), str(ha["gated_steps"]), channels,
                             str(ha["reopened"]), str(sc.K - 1)])
                print(" | ".join(rows[-1]), file=sys.stderr, flush=True)  # progress
    table = markdown_table(["scenario", "case", "estimator", "slip RMSE before", "after", "max slip error before",
                            "after", "diverged steps before", "after", "gated steps", "gated per channel", "reopened",
                            "steps"], rows)
    print(__doc__.split("\n\n", 2)[2].strip() + "\n\n" + table)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import docpage

    sys.exit(docpage.main(main, "health", "Health: the gate and the divergence test, before and after"))
