#!/usr/bin/env python3
"""Size of the generated C per model, estimator and precision: lines of the .c file and the object's
bytes (gcc -O2 -c; ``size -A``: its .text, .rodata and .data sections, not .eh_frame or .comment).

    .venv/bin/python scripts/code_size.py [--mhe-window 20] [--no-mhe]

The EKF, UKF and SMO are those of the committed generated/; the MHE (generated on request) is generated
with ``slipest codegen --estimators mhe --mhe-window N --precision double`` into a temporary folder
(compiling its unit at -O2 takes ~30 s). Not a test: it prints a table.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "generated"
MODELS = ("single_wheel", "skid_steer")
ESTIMATORS = ("ekf", "ukf", "smo")


def run(cmd) -> str:
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if p.returncode:
        sys.exit(f"code_size: {' '.join(map(str, cmd))} failed:\n{p.stdout[-2000:]}{p.stderr[-2000:]}")
    return p.stdout


def measure(src: Path, tmp: Path) -> tuple[int, int]:
    """(lines, .text + .rodata + .data bytes of gcc -O2 -c) of one generated unit."""
    obj = tmp / (src.stem + ".o")
    run(["gcc", "-std=c99", "-O2", "-w", "-c", src, "-I", src.parent, "-o", obj])
    sections = [line.split() for line in run(["size", "-A", obj]).splitlines()]
    code = sum(int(f[1]) for f in sections if len(f) >= 2 and f[0].startswith((".text", ".rodata", ".data")))
    return len(src.read_text().splitlines()), code


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mhe-window", type=int, default=20)
    ap.add_argument("--no-mhe", action="store_true")
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        for est in ESTIMATORS:
            for model in MODELS:
                for prec in ("d", "f"):
                    rows.append((est, model, prec, *measure(GENERATED / f"slip_{model}_{est}_{prec}.c", tmp)))
        if not a.no_mhe:
            out = tmp / "mhe"
            run([sys.executable, "-m", "slipest", "codegen", "--model", ",".join(MODELS), "--estimators", "ekf,mhe",
                 "--mhe-window", str(a.mhe_window), "--precision", "double", "--out", out])
            for model in MODELS:
                rows.append((f"mhe (N = {a.mhe_window})", model, "d", *measure(out / f"slip_{model}_mhe_d.c", tmp)))
        math_f = measure(GENERATED / "slip_math_f.c", tmp)
    print("Generated C: lines / object bytes (gcc -O2 -c; .text + .rodata + .data)\n")
    print("| estimator | model | double | float |")
    print("|---|---|---|---|")
    cells = {(e, m, p): f"{n:,} / {b:,}" for e, m, p, n, b in rows}
    for est in [r[0] for r in rows if r[1] == MODELS[0] and r[2] == "d"]:
        for model in MODELS:
            print(f"| {est} | {model} | {cells[(est, model, 'd')]} | {cells.get((est, model, 'f'), '-')} |")
    print(f"\nslip_math_f.c (the float build's math): {math_f[0]:,} / {math_f[1]:,}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
