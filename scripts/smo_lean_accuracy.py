#!/usr/bin/env python3
"""Accuracy of the lean SMO profile against the full one, on every scenario: writes docs/bench/smo-lean.md (scripts/docpage.py).

    .venv/bin/python scripts/smo_lean_accuracy.py [--seeds 3] [--no-page]

Per scenario (``slipest.models.scenarios.SCENARIOS``, each with its paper's noise model, ``gaussian``,
seeds 0..seeds-1) the SMO built as ``slipest compare`` builds it (the scenario's gains) with
``SMOOptions()`` (profile "full": second-order filters, per-step Lyapunov proxies) and with
``SMOOptions(profile="lean")`` (first-order filters, the conditions checked once per ``check_period``
by smo_check): the RMSE of each slip against the truth (moving samples: the scenarios' truth
is defined where the wheel turns), the largest difference between the two, and the steps flagged
with GAIN_VIOLATION by each. Not a test: it prints and writes figures.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from slipest.compare import build_estimator
from slipest.models import scenarios
from slipest.models.estimator import Status
from slipest.models.metrics import rmse
from slipest.models.smo import SMO, SMOOptions

ROOT = Path(__file__).resolve().parents[1]


def run(sc, options):
    """The run and its number of condition checks: every step but the first (full), the smo_check calls (lean)."""
    ref = build_estimator("smo", sc)
    smo = SMO(sc.model, gains=ref.gains, options=options)
    res = smo.run(sc.t, sc.U, sc.Z, mask=sc.mask)
    res.info["checks"] = smo.checks if smo.check_function is not None else len(sc.t) - 1
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    a = ap.parse_args(argv)
    lean_opts = SMOOptions(profile="lean")
    rows = []
    for name in scenarios.SCENARIOS:
        for seed in range(a.seeds):
            sc = scenarios.make_scenario(name, noise="gaussian", seed=seed)
            full, lean = run(sc, SMOOptions()), run(sc, lean_opts)
            m = sc.model
            for i in m.slip_index:
                slip = m.states[i]
                angle = slip in ("delta", "alpha")
                truth = sc.x_true[:, i]
                rows.append((name, seed, slip, rmse(full.x[:, i], truth, angle), rmse(lean.x[:, i], truth, angle),
                             float(np.max(np.abs(full.x[:, i] - lean.x[:, i])))))
            flags = [f"{int(np.count_nonzero(r.status & int(Status.GAIN_VIOLATION)))} / {r.info['checks']}"
                     for r in (full, lean)]
            rows.append((name, seed, "GAIN_VIOLATION steps", *flags))
    lines = [f"Full: `SMOOptions()` (Butterworth order 2, Lyapunov proxies every step). Lean: "
             f"`SMOOptions(profile=\"lean\")` (order {lean_opts.order}, the conditions checked by `smo_check` on "
             f"each window of {lean_opts.check_period:g} s, from the window's mean measured rates). "
             f"Both at the scenario's gains and cut-off {lean_opts.cutoff_hz} Hz, noise `gaussian`, "
             f"seeds 0..{a.seeds - 1}; RMSE against the truth over all samples.", "",
             "| scenario | seed | slip | RMSE full | RMSE lean | lean / full | max abs(lean - full) |",
             "|---|---|---|---|---|---|---|"]
    for name, seed, slip, *v in rows:
        if slip == "GAIN_VIOLATION steps":
            lines.append(f"| {name} | {seed} | flagged / checks (full: steps, lean: windows) | {v[0]} | {v[1]} | | |")
        else:
            f, le, d = v
            lines.append(f"| {name} | {seed} | {slip} | {f:.4g} | {le:.4g} | {le / f if f > 0 else float('nan'):.2f} "
                         f"| {d:.3g} |")
    slips = [r for r in rows if r[2] != "GAIN_VIOLATION steps"]
    ratios = [r[4] / r[3] for r in slips if r[3] > 0]
    lines += ["", f"Median lean / full RMSE ratio over the {len(ratios)} rows: {np.median(ratios):.2f} "
              f"(min {min(ratios):.2f}, max {max(ratios):.2f})."]
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "scripts"))
    import docpage

    raise SystemExit(docpage.main(main, "smo-lean", "SMO: lean profile against the full one"))
