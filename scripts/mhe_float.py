#!/usr/bin/env python3
"""The C runtime's float MHE against the double Python MHE: fallbacks, iterations, slip differences.

Not a test; it prints the figures. Generates the MHE's C (both precisions, window N of the Python
runner unless --window) into build/mhe_float/generated, builds the runtime's shared library in float
from it (``slipest.c``, cached under build/), then per scenario (``--duration`` s) runs the Python MHE
(compare tuning, double, on the inputs the float build receives: t, u, z rounded to float32) once
and the float C MHE in-process at each ``--tol``, and prints per scenario and tol: steps,
fallbacks (Python's at its own tol, and the C's: SLIP_WARN_NOT_CONVERGED), mean / max Gauss-Newton
iterations and the largest slip difference from the Python reference (absolute, relative to the run's
largest |slip|, and absolute over the steps where both converged: a fallback of either reports the
EKF estimate). The
Python reference runs at its own tolerance (the runner's default); only the C's --tol changes. Usage::

    .venv/bin/python scripts/mhe_float.py [--duration 4] [--tol 1e-7,1e-5] [--max-iter K] [--window N]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

from slipest import c
from slipest.compare import build_estimator
from slipest.models import scenarios

ROOT = Path(__file__).resolve().parents[1]


def generate(folder: Path, window: int | None) -> Path:
    """The generated folder with the MHE (generated once; regenerated files only when they change)."""
    gen = folder / "generated"
    if not any(gen.glob("slip_*_mhe_f.c")):
        extra = ["--mhe-window", str(window)] if window else []
        p = subprocess.run([sys.executable, "-m", "slipest", "codegen", "--model", "all", "--estimators", "all",
                            "--precision", "both", "--out", str(gen), *extra], capture_output=True, text=True)
        if p.returncode:
            raise SystemExit(f"slipest codegen failed:\n{p.stdout}{p.stderr}")
    return gen


def c_run(gen: Path, est, sc, tol: float, max_iter: int | None):
    """The float C MHE of the Python runner's settings, at ``tol`` (and ``max_iter``)."""
    cls, settings = c.python_settings(est)
    settings.update(tol=tol, float_tol=tol, max_iter=max_iter or est.max_iter)
    return cls(sc.model, **settings, precision="float", generated=gen).run(sc.t, sc.U, sc.Z, mask=sc.mask)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--tol", default="1e-7,1e-5", help="comma list of the C MHE's tolerances")
    ap.add_argument("--max-iter", type=int, default=None, help="the C MHE's iteration budget (default the runner's)")
    ap.add_argument("--window", type=int, default=None, help="MHE window N (default the runner's)")
    ap.add_argument("--build", type=Path, default=ROOT / "build" / "mhe_float",
                    help="folder of the generated C (the float build is cached under build/)")
    ap.add_argument("--scenarios", default="all")
    ap.add_argument("--python-tol", type=float, default=None,
                    help="tolerance of the Python reference (default the runner's, 1e-7); the C's is --tol")
    a = ap.parse_args(argv)
    gen = generate(a.build, a.window)
    tols = [float(t) for t in a.tol.split(",")]
    names = scenarios.SCENARIOS if a.scenarios == "all" else a.scenarios.split(",")
    print("| scenario | tol | steps | Python fallbacks | C fallbacks | iterations mean / max | max abs slip diff "
          "| relative | max abs slip diff, both converged | relative, both converged |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        sc = scenarios.make_scenario(name, duration=a.duration)
        for arr in (sc.t, sc.U, sc.Z):
            arr[...] = arr.astype(np.float32)
        est = build_estimator("mhe", sc)
        if a.window or a.python_tol:
            from slipest.models.mhe import MHE
            opts = {k: v for k, v in (("N", a.window), ("tol", a.python_tol)) if v}
            est = MHE(sc.model, est.tuning, **{"N": est.N, **opts})
        ref = est.run(sc.t, sc.U, sc.Z, mask=sc.mask)
        ref_fb = int(np.count_nonzero(~ref.info["converged"]))
        slip = sc.model.slip_index
        for tol in tols:
            out = c_run(gen, est, sc, tol, a.max_iter)
            steps = out.x.shape[0] - 1  # row 0: the initial state
            fb = int(np.count_nonzero(~out.info["converged"]))
            it = out.info["iterations"]
            dd = np.abs(out.x[:, slip] - ref.x[:, slip]).max(axis=1)
            d = dd.max()
            rel = d / np.abs(ref.x[:, slip]).max()
            both = np.concatenate([[True], out.info["converged"] & ref.info["converged"]])
            print(f"| {name} | {tol:g} | {steps} | {ref_fb} | {fb} | {it.mean():.2f} / {int(it.max())} | {d:.2g} "
                  f"| {rel:.2g} | {dd[both].max():.2g} | {dd[both].max() / np.abs(ref.x[:, slip]).max():.2g} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    sys.exit(docpage.main(main, "mhe-float", 'The float MHE in C against the double Python runner'))
