#!/usr/bin/env python3
"""C runtime time per step (slip_bench), with the Python runner of the same estimator as the peer.

Not a test: it prints figures. Builds runtime_c (Release, -O2) into a temporary folder (or
``--build-dir``), runs ``slip_bench --json`` ``--repeats`` times and quotes, per model and estimator,
the median over the repeats of the median / p99 ns per step (max: the largest seen), and the ratio
of the Python runner's mean time per step (``Estimator.run`` on a scenario of that model, measured in
this process) to the C median. Usage::

    .venv/bin/python scripts/bench_c.py [--precision double|float|both] [--repeats 5] [--iterations 100000]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from slipest.compare import build_estimator
from slipest.models import scenarios

ROOT = Path(__file__).resolve().parents[1]
#: Scenario per model for the Python peer.
PEER_SCENARIO = {"skid_steer": "p001_gradual_cornering", "single_wheel": "p000_2d"}


def build(build_dir: Path, precision: str) -> Path:
    for cmd in (["cmake", "-S", ROOT / "runtime_c", "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release",
                 "-DCMAKE_C_FLAGS_RELEASE=-O2 -DNDEBUG", f"-DSLIPEST_PRECISION={precision}",
                 "-DSLIPEST_BUILD_TESTS=OFF"],
                ["cmake", "--build", build_dir, "-j", str(os.cpu_count() or 2), "--target", "slip_bench"]):
        p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
        if p.returncode:
            sys.exit(f"bench_c: {' '.join(map(str, cmd))} failed:\n{p.stdout}{p.stderr}")
    return build_dir / "slip_bench"


def python_step_seconds(model: str, est: str, repeats: int, duration: float) -> float | None:
    sc = scenarios.make_scenario(PEER_SCENARIO[model], duration=duration)
    times = []
    for i in range(repeats + 1):  # the first run warms up (discarded)
        try:
            e = build_estimator(est, sc)
        except Exception:
            return None
        t = e.run(sc.t, sc.U, sc.Z, mask=sc.mask).seconds_per_step
        if i:
            times.append(t)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--precision", choices=("double", "float", "both"), default="double")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--iterations", type=int, default=100000)
    ap.add_argument("--python-duration", type=float, default=10.0, help="scenario length (s) for the Python peer")
    ap.add_argument("--build-dir", type=Path, default=None)
    a = ap.parse_args(argv)
    precisions = ("double", "float") if a.precision == "both" else (a.precision,)
    with tempfile.TemporaryDirectory() as tmp:
        base = a.build_dir or Path(tmp)
        for prec in precisions:
            exe = build(base / prec, prec)
            runs = []
            for _ in range(a.repeats):
                js = base / f"{prec}.json"
                p = subprocess.run([str(exe), "--iterations", str(a.iterations), "--json", str(js)],
                                   capture_output=True, text=True)
                if p.returncode:
                    sys.exit(f"bench_c: slip_bench failed:\n{p.stderr}")
                runs.append(json.loads(js.read_text()))
            keys = [(r["model"], r["estimator"]) for r in runs[0]["results"]]
            print(f"\nC runtime, {prec}, gcc -O2: median over {a.repeats} runs of {a.iterations} steps each "
                  f"(timer overhead {runs[0]['timer_overhead_ns']:.0f} ns subtracted)\n")
            print("| model | estimator | median ns | p99 ns | max ns | bare call ns | Python us/step | Python / C |")
            print("|---|---|---|---|---|---|---|---|")
            for model, est in keys:
                rs = [next(r for r in run["results"] if (r["model"], r["estimator"]) == (model, est)) for run in runs]
                med = statistics.median(r["median_ns"] for r in rs)
                p99 = statistics.median(r["p99_ns"] for r in rs)
                mx = max(r["max_ns"] for r in rs)
                bare = statistics.median(r["bare_call_median_ns"] for r in rs)
                py = python_step_seconds(model, est, max(1, min(a.repeats, 3)), a.python_duration) \
                    if model in PEER_SCENARIO else None
                py_txt = "-" if py is None else f"{py * 1e6:.1f}"
                ratio = "-" if py is None or med <= 0 else f"{py * 1e9 / med:.0f}x"
                print(f"| {model} | {est} | {med:.0f} | {p99:.0f} | {mx:.0f} | {bare:.0f} | {py_txt} | {ratio} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
