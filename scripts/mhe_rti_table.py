#!/usr/bin/env python3
"""Accuracy of the MHE's real-time iteration mode (``mhe_rti``: one Gauss-Newton iteration per step)
against the converged MHE and the EKF, on every scenario; writes docs/bench/mhe-rti.md (scripts/docpage.py).

    .venv/bin/python scripts/mhe_rti_table.py [--duration S] [--no-page]

Each scenario (slipest.models.scenarios, its default noise and seed) runs through the C runtime
(slipest.c, generated/; the C equals the Python runners to 1e-9, tests/test_runtime_c.py) with the
compare tuning (slipest.compare.build_estimator): EKF, MHE (converged) and MHE RTI. Per reported slip:
the RMS error against the truth over the samples where the slip is defined (as ``slipest compare``
scores them), the RMS and largest difference of the RTI estimate from the converged MHE's, and the
steps where an MHE fell back to its EKF estimate.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from slipest import c
from slipest.compare import build_estimator, defined_samples
from slipest.models import metrics, scenarios

ROOT = Path(__file__).resolve().parents[1]
ESTIMATORS = ("ekf", "mhe", "mhe_rti")


def run(sc) -> dict:
    out = {}
    for name in ESTIMATORS:
        out[name] = c.from_python(build_estimator(name, sc)).run(sc.t, sc.U, sc.Z, mask=sc.mask, x0=sc.x_true[0])
    return out


def rows_for(sc, runs) -> list[list[str]]:
    keep_all = defined_samples(sc)
    rows = []
    for slip in sc.reported_slips:
        j = sc.model.state_index(slip)
        keep = keep_all[:, j]
        truth = sc.x_true[keep, j]
        err = [metrics.rmse(runs[e].x[keep, j], truth) for e in ESTIMATORS]
        d = runs["mhe_rti"].x[keep, j] - runs["mhe"].x[keep, j]
        falls = [int(np.count_nonzero(~runs[e].info["converged"])) for e in ("mhe", "mhe_rti")]
        rows.append([sc.name, slip, *(f"{v:.4g}" for v in err), f"{np.sqrt(np.mean(d ** 2)):.2g}",
                     f"{np.max(np.abs(d)):.2g}", f"{falls[0]} / {falls[1]}", str(sc.t.size - 1)])
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=None, help="scenario length (s); default: the full scenarios")
    a = ap.parse_args(argv)
    header = ["scenario", "slip", "EKF RMSE", "MHE RMSE", "MHE RTI RMSE", "RMS RTI - MHE", "max abs RTI - MHE",
              "fallbacks MHE / RTI", "steps"]
    rows = []
    for name in scenarios.SCENARIOS:
        sc = scenarios.make_scenario(name, duration=a.duration)
        rows += rows_for(sc, run(sc))
        print(" | ".join(rows[-1]), file=sys.stderr, flush=True)  # progress
    lines = ["The MHE in its real-time iteration mode (`mhe_rti`, `MHEOptions.rti`: one Gauss-Newton iteration "
             "per step from the shifted window, the projected step) against the MHE iterated to convergence "
             "(`mhe`) and the EKF, on every scenario, through the C runtime with the compare tuning. RMSE: "
             "against the truth, over the samples where the slip is defined (as `slipest compare` scores "
             "them); the RTI - MHE columns compare the two MHE estimates sample by sample; fallbacks: steps "
             "where the MHE reported its EKF estimate (not converged, or for RTI its step not taken).", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "scripts"))
    import docpage

    sys.exit(docpage.main(main, "mhe-rti", "MHE real-time iteration: accuracy"))
