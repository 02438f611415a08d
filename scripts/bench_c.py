#!/usr/bin/env python3
"""C runtime time per step (slip_bench), with the Python runner of the same estimator as the peer.

Not a test: it prints figures. Builds runtime_c's slip_bench (Release, -O2: the build cached under
build/ that ``slipest.c`` uses, or ``--build-dir``), runs ``slip_bench --json`` ``--repeats`` times
and quotes, per model and estimator, the median over the repeats of the median / p99 ns per step
(max: the largest seen), and the ratio of the Python runner's mean time per step (``Estimator.run`` on
a scenario of that model, measured in this process) to the C median. The column "slipest.c us/step"
is the same run through the C in-process (``slipest.c``, the Python runner's loop and input checks
around the C step): what a Python caller of the C pays per step.

``--peer EXE``: another build's slip_bench, run alternately with this one (one run of each per repeat):
its median ns and the median over the repeats of the per-pair ratio this / peer (and each pair's
ratio), the same-run comparison of two builds on a shared machine. ``--peer-rev REV`` builds that peer
from a git revision of this repository (e.g. ``main``, the previous build): its runtime_c/ and
generated/ (``git archive``) into a temporary folder, slip_bench configured as this checkout's
(Release, the same flags). ``--exe EXE`` times that slip_bench instead of building this checkout's
(e.g. a build with the MHE generated). Usage::

    .venv/bin/python scripts/bench_c.py [--precision double|float|both] [--repeats 5] [--iterations 100000]
                                        [--peer EXE | --peer-rev REV] [--exe EXE] [--no-python]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from slipest import c
from slipest.codegen import runtime
from slipest.compare import build_estimator
from slipest.models import scenarios

#: Scenario per model for the Python peer.
PEER_SCENARIO = {"skid_steer": "p001_gradual_cornering", "single_wheel": "p000_2d"}


def step_seconds(model: str, est: str, repeats: int, duration: float, precision: str | None = None) -> float | None:
    """Median over ``repeats`` runs of ``Estimator.run``'s time per step: the Python runner, or with
    ``precision`` its slipest.c runner (None if the estimator does not exist for the model)."""
    sc = scenarios.make_scenario(PEER_SCENARIO[model], duration=duration)
    try:
        e = build_estimator(est, sc)
        if precision is not None:
            e = c.from_python(e, precision=precision)
    except (ValueError, c.BindingError):
        return None
    times = [e.run(sc.t, sc.U, sc.Z, mask=sc.mask).seconds_per_step for _ in range(repeats + 1)]
    return statistics.median(times[1:])  # the first run warms up (discarded)


def build_peer(rev: str, precision: str, folder: Path) -> Path:
    """slip_bench of git revision ``rev`` (its runtime_c/ and generated/) built in ``folder``."""
    src = folder / "src"
    src.mkdir(parents=True)
    root = Path(__file__).resolve().parents[1]
    archive = subprocess.run(["git", "-C", str(root), "archive", rev, "runtime_c", "generated"], capture_output=True)
    if archive.returncode:
        sys.exit(f"bench_c: git archive {rev}: {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(src)], input=archive.stdout, check=True)
    build = folder / "build"
    for cmd in (["cmake", "-S", str(src / "runtime_c"), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                 f"-DCMAKE_C_FLAGS_RELEASE={runtime.RELEASE_FLAGS}", f"-DSLIPEST_PRECISION={precision}",
                 f"-DSLIPEST_GENERATED_DIR={src / 'generated'}", "-DSLIPEST_BUILD_TESTS=OFF"],
                ["cmake", "--build", str(build), "-j", "2", "--target", "slip_bench"]):
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode:
            sys.exit(f"bench_c: building the peer {rev} failed:\n{p.stdout[-2000:]}{p.stderr[-2000:]}")
    return build / "slip_bench"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--precision", choices=("double", "float", "both"), default="double")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--iterations", type=int, default=100000)
    ap.add_argument("--python-duration", type=float, default=10.0, help="scenario length (s) for the Python peer")
    ap.add_argument("--build-dir", type=Path, default=None)
    ap.add_argument("--peer", type=Path, default=None, help="another build's slip_bench, run alternately")
    ap.add_argument("--peer-rev", default=None, help="build the peer from this git revision (e.g. main)")
    ap.add_argument("--exe", type=Path, default=None, help="the slip_bench to time instead of this checkout's")
    ap.add_argument("--no-python", action="store_true", help="skip the Python peers (the build peer only)")
    a = ap.parse_args(argv)
    precisions = ("double", "float") if a.precision == "both" else (a.precision,)
    if a.peer and a.peer_rev:
        sys.exit("bench_c: give --peer or --peer-rev, not both")
    if (a.peer or a.exe) and len(precisions) > 1:
        sys.exit("bench_c: --peer and --exe time one build each: give one --precision")
    peer_name = a.peer_rev or (a.peer and str(a.peer))

    def bench(exe: Path, js: Path) -> dict:
        p = subprocess.run([str(exe), "--iterations", str(a.iterations), "--json", str(js)], capture_output=True,
                           text=True)
        if p.returncode:
            sys.exit(f"bench_c: {exe} failed:\n{p.stderr}")
        return json.loads(js.read_text())

    with tempfile.TemporaryDirectory() as tmp:
        for prec in precisions:
            try:
                exe = a.exe or runtime.tool("slip_bench", prec, build_dir=a.build_dir and a.build_dir / prec)
            except runtime.RuntimeBuildError as e:
                sys.exit(f"bench_c: {e}")
            peer = a.peer or (build_peer(a.peer_rev, prec, Path(tmp) / f"peer-{prec}") if a.peer_rev else None)
            runs, peer_runs = [], []
            for _ in range(a.repeats):  # this build and the peer alternately: the same machine state for both
                runs.append(bench(exe, Path(tmp) / f"{prec}.json"))
                if peer:
                    peer_runs.append(bench(peer, Path(tmp) / f"{prec}_peer.json"))
            keys = [(r["model"], r["estimator"]) for r in runs[0]["results"]]
            print(f"\nC runtime, {prec}, gcc -O2: median over {a.repeats} runs of {a.iterations} steps each "
                  f"(timer overhead {runs[0]['timer_overhead_ns']:.0f} ns subtracted)\n")
            if peer:
                print(f"peer: {peer_name}, run alternately with this build ({a.repeats} pairs)\n")
            peer_cols = " peer median ns | this / peer | per pair |" if peer else ""
            print("| model | estimator | median ns | p99 ns | max ns | bare call ns | Python us/step | Python / C "
                  "| slipest.c us/step |" + peer_cols)
            print("|---|---|---|---|---|---|---|---|---|" + ("---|---|---|" if peer else ""))
            for model, est in keys:
                rs = [next(r for r in run["results"] if (r["model"], r["estimator"]) == (model, est)) for run in runs]
                med = statistics.median(r["median_ns"] for r in rs)
                p99 = statistics.median(r["p99_ns"] for r in rs)
                mx = max(r["max_ns"] for r in rs)
                bare = statistics.median(r["bare_call_median_ns"] for r in rs)
                reps = max(1, min(a.repeats, 3))
                py, inproc = (step_seconds(model, est, reps, a.python_duration, p)
                              if model in PEER_SCENARIO and not a.no_python else None for p in (None, prec))
                py_txt, in_txt = ("-" if v is None else f"{v * 1e6:.1f}" for v in (py, inproc))
                ratio = "-" if py is None or med <= 0 else f"{py * 1e9 / med:.0f}x"
                peer_txt = ""
                if peer:
                    pairs = [(r, next((q for q in pr["results"] if (q["model"], q["estimator"]) == (model, est)),
                                      None)) for r, pr in zip(rs, peer_runs)]
                    pairs = [(r, q) for r, q in pairs if q is not None]
                    ratios = [r["median_ns"] / q["median_ns"] for r, q in pairs]
                    peer_txt = (" - | - | - |" if not pairs else
                                f" {statistics.median(q['median_ns'] for _, q in pairs):.0f} | "
                                f"{statistics.median(ratios):.2f} | {' '.join(f'{v:.2f}' for v in ratios)} |")
                print(f"| {model} | {est} | {med:.0f} | {p99:.0f} | {mx:.0f} | {bare:.0f} | {py_txt} | {ratio} "
                      f"| {in_txt} |" + peer_txt)
    return 0


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    sys.exit(docpage.main(main, "c-runtime", 'C runtime: time per step, the Python runners as peers'))
