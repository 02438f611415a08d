"""Long runs of the C runtime's EKF, UKF and MHE through GNSS outages, float and double (issue 15).

    python scripts/outage_runs.py [--steps 1000000] [--seed 1] [--estimators ekf,ukf,mhe]
                                  [--mhe-tol default,1e-5] [--source DIR --python PY] [--build DIR]
                                  [--json FILE]

The recording is :func:`slipest.models.scenarios.outage_drive` (skid-steer at 1.5 m/s, every
measurement masked for 60-80 s after 60-120 s of fixes, 20 Hz) of this checkout. The runtime measured
is the one of ``--source`` (a slipest checkout, default this one), built with CMake as the tests build
it, with its generated C written by ``--python`` (that checkout's interpreter: ``PY -m slipest
codegen``; the MHE is generated on request). scripts/outage_driver.c steps each estimator over the
recording and writes every step's status and covariance (the MHE's: its newest arrival covariance);
the eigenvalues are numpy's (in double, of the covariance as the runtime holds it).

Printed per precision and estimator: steps; rejected steps (any error) and those rejected as not
positive definite; accepted steps whose covariance is not positive definite (smallest eigenvalue <= 0
or not finite); lost-definiteness steps (the two together); the smallest eigenvalue and the smallest
variance over the accepted steps; the MHE's fallbacks (not converged: the EKF's estimate reported),
in all and on the steps with a fix, for each ``--mhe-tol`` (default: the descriptor's, Python's
MHEOptions.tol = 1e-7; the float MHE's tests use 1e-5, as float resolves 1 m to 6e-8).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from slipest.models import status as status_table
from slipest.models.scenarios import outage_drive

HERE = Path(__file__).resolve().parent
DRIVER = HERE / "outage_driver.c"
STATUS = {c.name: c.value for c in (*status_table.ERRORS, *status_table.WARNINGS)}


def run(cmd, **kw):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if p.returncode != 0:
        sys.exit(f"outage_runs: {' '.join(map(str, cmd))} failed:\n{p.stdout}{p.stderr}")
    return p


def build(source: Path, python: str, root: Path, precisions) -> dict[str, Path]:
    """{precision: driver executable} for the runtime of ``source`` (skid-steer, every estimator)."""
    gen = root / "generated"  # regenerated every run (unchanged files are not rewritten): never a stale folder
    run([python, "-m", "slipest", "codegen", "--model", "skid_steer", "--estimators", "all", "--precision",
         "both", "--out", gen], cwd=source)
    cc = shutil.which("cc") or shutil.which("gcc")
    exes = {}
    for p in precisions:
        b = root / p
        run(["cmake", "-S", source / "runtime_c", "-B", b, "-DCMAKE_BUILD_TYPE=Release",
             "-DCMAKE_C_FLAGS_RELEASE=-O2 -DNDEBUG", f"-DSLIPEST_PRECISION={p}", f"-DSLIPEST_GENERATED_DIR={gen}",
             "-DSLIPEST_MODELS=skid_steer", "-DSLIPEST_BUILD_TESTS=OFF", "-DSLIPEST_BUILD_TOOLS=OFF"])
        run(["cmake", "--build", b, "-j", "2"])
        exe = b / "outage_driver"
        run([cc, "-O2", "-std=c99", "-I", source / "runtime_c" / "include", "-I", b / "include", "-I", gen,
             DRIVER, b / "libslipest_runtime.a", "-lm", "-o", exe])
        exes[p] = exe
    return exes


def write_recording(path: Path, sc) -> None:
    m = sc.model
    K = sc.t.size
    rec = np.column_stack([sc.t, sc.U, np.where(sc.mask == 1, sc.Z, 0.0), sc.mask]).astype(np.float64)
    with open(path, "wb") as f:
        np.array([K, m.nu, m.nz], dtype=np.int64).tofile(f)
        rec.tofile(f)


def measure(exe: Path, est: str, rec: Path, out: Path, nx: int, fix: np.ndarray, tol: str = "default",
            chunk: int = 100_000) -> dict:
    """``fix``: per step, True where it has a measurement (the MHE's fallbacks are counted there too)."""
    run([exe, "skid_steer", est, rec, out, *([] if tol == "default" else [tol])])
    dtype = np.dtype([("status", np.int32), ("warnings", np.uint32), ("P", np.float64, (nx, nx))])
    data = np.memmap(out, dtype=dtype, mode="r")
    status = np.asarray(data["status"])
    warnings = np.asarray(data["warnings"])
    accepted = status >= 0
    not_pd_accepted, min_eig, min_var = 0, np.inf, np.inf
    for a in range(0, status.size, chunk):
        P = np.asarray(data["P"][a:a + chunk])
        ok = accepted[a:a + chunk]
        finite = np.all(np.isfinite(P), axis=(1, 2))
        eig = np.full(P.shape[0], -np.inf)
        eig[finite] = np.linalg.eigvalsh(P[finite])[:, 0]
        not_pd_accepted += int(np.count_nonzero(ok & ~(eig > 0)))
        if np.any(ok):
            min_eig = min(min_eig, float(eig[ok].min()))
            diag = np.diagonal(P[ok], axis1=1, axis2=2)
            min_var = min(min_var, float(np.nanmin(np.where(np.isfinite(diag), diag, -np.inf))))
    del data
    out.unlink()
    rejected_pd = int(np.count_nonzero(status == STATUS["NOT_POSITIVE_DEFINITE"]))
    fell_back = accepted & (warnings & STATUS["NOT_CONVERGED"] != 0)
    fallbacks = int(np.count_nonzero(fell_back)) if est == "mhe" else None
    fix_fallbacks = int(np.count_nonzero(fell_back & fix)) if est == "mhe" else None
    return {"fix_fallbacks": fix_fallbacks, "fix_steps": int(np.count_nonzero(accepted & fix)),"steps": int(status.size), "rejected": int(np.count_nonzero(~accepted)), "rejected_not_pd": rejected_pd,
            "accepted_not_pd": not_pd_accepted, "lost_definiteness": rejected_pd + not_pd_accepted,
            "min_eig": min_eig, "min_variance": min_var, "fallbacks": fallbacks,
            "fallback_rate": None if fallbacks is None else fallbacks / max(int(np.count_nonzero(accepted)), 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--estimators", default="ekf,ukf,mhe")
    ap.add_argument("--precisions", default="double,float")
    ap.add_argument("--mhe-tol", default="default,1e-5", help="the MHE's convergence tolerances to run")
    ap.add_argument("--source", type=Path, default=HERE.parent, help="slipest checkout to measure")
    ap.add_argument("--python", default=sys.executable, help="that checkout's Python (runs its codegen)")
    ap.add_argument("--build", type=Path, default=None, help="build folder (default: <source>/build/outage_runs)")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    source = a.source.resolve()
    root = (a.build or source / "build" / "outage_runs").resolve()
    root.mkdir(parents=True, exist_ok=True)
    precisions = a.precisions.split(",")
    exes = build(source, a.python, root, precisions)
    dt = 0.05
    sc = outage_drive(a.steps * dt, seed=a.seed, dt=dt)
    rec = root / "recording.bin"
    write_recording(rec, sc)
    outage_share = 1 - float(sc.mask[:, 0].mean())
    print(f"recording: {sc.description}; {sc.t.size - 1} steps of {dt} s, {100 * outage_share:.1f}% of them "
          f"in outages; runtime of {source}")
    print("| precision | estimator | steps | rejected | rejected not PD | accepted not PD | lost definiteness "
          "| min eigenvalue of P | min variance | MHE fallbacks |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    results = []
    runs = [(est, tol) for est in a.estimators.split(",")
            for tol in (a.mhe_tol.split(",") if est == "mhe" else ["default"])]
    for p in precisions:
        for est, tol in runs:
            r = measure(exes[p], est, rec, root / f"{p}_{est}.bin", sc.model.nx, sc.mask[1:, 0] == 1, tol)
            r.update(precision=p, estimator=est if tol == "default" else f"{est} (tol {tol})", tol=tol)
            results.append(r)
            fb = "" if r["fallbacks"] is None else (f"{r['fallbacks']} ({100 * r['fallback_rate']:.2f}%; with a fix "
                                                    f"{100 * r['fix_fallbacks'] / max(r['fix_steps'], 1):.2f}%)")
            print(f"| {p} | {r['estimator']} | {r['steps']} | {r['rejected']} | {r['rejected_not_pd']} | {r['accepted_not_pd']} "
                  f"| {r['lost_definiteness']} | {r['min_eig']:.3g} | {r['min_variance']:.3g} | {fb} |", flush=True)
    if a.json:
        a.json.write_text(json.dumps({"source": str(source), "steps": a.steps, "seed": a.seed, "runs": results},
                                     indent=1))
    return 0


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    sys.exit(docpage.main(main, "outage-runs", 'Outage runs: 10^6 C steps through GNSS outages'))
