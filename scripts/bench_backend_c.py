#!/usr/bin/env python3
"""`slipest estimate LOG --vehicle V --backend c` wall time: the C in-process (slipest.c, now) against
the subprocess path it replaced (slip_replay run per estimator with the settings as repr() text on
argv and the samples in temporary CSV files), on one log, in the same run. The old path is measured
as it was ("old": ``cmake --build`` of slip_replay at each command, then the subprocesses) and with
today's build check ("old bridge": CMake not run when nothing changed), which tells the two savings
apart.

Not a test: it prints figures. The log is the p001_gradual_cornering scenario (``--duration`` s,
50 Hz wheels, 10 Hz GNSS) written as tests/test_estimate.py writes its CSV logs, with its vehicle
file (examples/vehicles/skid_steer_csv.toml). Each repeat runs the whole command in a fresh Python
process per path, the paths alternating (``--repeats`` times after one warm-up of each, which
also builds the C); quoted: the medians of the command's wall time and of the part spent in
``run_c_backend`` (the C runs, after the Python runs the report compares them with), and the ratio
old / new. Usage::

    .venv/bin/python scripts/bench_backend_c.py [--duration 60] [--repeats 7] [--estimators ekf,ukf,smo]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


# -- the subprocess path this change removed (codegen/runtime.py before it), kept here to measure against --

def _old_replay_args(est) -> list[str]:
    def join(v):
        return ",".join(repr(float(x)) for x in v)

    if est.name in ("ekf", "ukf"):
        return ["--q", join(est.tuning.q), "--r", join(est.tuning.r), "--p0-diag", join(np.diag(est.tuning.p0))]
    if est.name == "smo":
        return ["--gains", join(est.gains_vector), "--cutoff", repr(float(est.cutoff_hz)), "--filter", est.filter_method]
    raise ValueError(f"{est.name}: not measured here (ekf, ukf, smo)")


def _old_replay(exe: Path, est, t, U, Z, mask) -> tuple[np.ndarray, np.ndarray]:
    model = est.model
    with tempfile.TemporaryDirectory(prefix="slipest-replay-") as tmp:
        src, dst = Path(tmp) / "in.csv", Path(tmp) / "out.csv"
        cols = ["t"] + [f"u_{n}" for n in model.inputs] + [f"z_{n}" for n in model.measurements]
        data = np.column_stack([t, U, np.where(np.asarray(mask) == 1, Z, np.nan)])
        with open(src, "w") as f:
            f.write(",".join(cols) + "\n")
            for row in data:
                f.write(",".join(repr(float(v)) for v in row) + "\n")
        cmd = [exe, "--model", model.name, "--estimator", est.name, *_old_replay_args(est), "--out", dst, src]
        p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
        if p.returncode not in (0, 3):
            raise RuntimeError(f"slip_replay failed ({p.returncode}): {p.stderr.strip()}")
        out = np.genfromtxt(dst, delimiter=",", names=True)
    return np.column_stack([out[n] for n in model.states]), out["status"].astype(int)


def _old_run_c_backend(ests, stream, py_runs, skipped, log=sys.stderr, cmake_each_time=True):
    from slipest import estimate
    from slipest.codegen import runtime

    exe = runtime.tool("slip_replay", "double", log=log)
    if cmake_each_time:  # what the old replay_executable did at every use
        folder = exe.parent
        subprocess.run(["cmake", "--build", str(folder), "--target", "slip_replay", "-j", "2"], check=True,
                       capture_output=True)
    c_runs, rows = {}, []
    for name, est in ests.items():
        t0 = time.perf_counter()
        X, status = _old_replay(exe, est, stream.t, stream.U, stream.Z, stream.mask)
        elapsed = time.perf_counter() - t0
        rejected = status < 0
        status = np.where(rejected, estimate.REJECTED, status)
        c_runs[name] = estimate.Run(name, X, status, int(rejected.sum()), 0, elapsed / max(stream.K - 1, 1))
        slips = est.model.slip_index
        rows.append([name, f"{float(np.max(np.abs(X - py_runs[name].x))):.3g}",
                     f"{float(np.max(np.abs(X[:, slips] - py_runs[name].x[:, slips]))):.3g}"])
    return c_runs, rows


def child(path: str, argv: list[str]) -> int:
    """One `slipest estimate` in this process, with the old or the new run_c_backend; prints the
    seconds spent in it on stderr."""
    from slipest import cli, estimate

    backend = {"old": _old_run_c_backend, "bridge": lambda *a, **kw: _old_run_c_backend(*a, cmake_each_time=False, **kw),
               "new": estimate.run_c_backend}[path]

    def timed(*a, **kw):
        t0 = time.perf_counter()
        out = backend(*a, **kw)
        print(f"run_c_backend_seconds={time.perf_counter() - t0!r}", file=sys.stderr)
        return out

    estimate.run_c_backend = timed
    return cli.main(argv)


def make_log(folder: Path, duration: float) -> tuple[Path, Path]:
    sys.path.insert(0, str(ROOT / "tests"))
    import test_estimate as te  # the tests' CSV log writer and vehicle file

    sc = te.scenario("p001_gradual_cornering", duration=duration)
    log = folder / "log.csv"
    te.write_csv_log(log, sc, latlon=False, exact_at_step=True)
    return log, te.csv_vehicle(folder / "vehicle.toml", latlon=False)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=60.0, help="log length (s)")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--estimators", default="ekf,ukf,smo")
    ap.add_argument("--child", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        return child(a.child[0], a.child[1:])
    with tempfile.TemporaryDirectory(prefix="bench-backend-c-") as tmp:
        log, veh = make_log(Path(tmp), a.duration)
        lines = log.read_text().count("\n") - 1
        paths = {"old": "old: cmake --build, slip_replay, argv + CSV (as it was)",
                 "bridge": "old bridge with today's build check: slip_replay, argv + CSV",
                 "new": "new: in-process, slipest.c"}
        walls: dict[str, list[float]] = {p: [] for p in paths}
        parts: dict[str, list[float]] = {p: [] for p in paths}
        csvs = {}
        for i in range(a.repeats + 1):
            for path in paths:
                out = Path(tmp) / f"out_{path}"
                cmd = [sys.executable, __file__, "--child", path, "estimate", str(log), "--vehicle", str(veh),
                       "--backend", "c", "--estimators", a.estimators, "--out", str(out)]
                t0 = time.perf_counter()
                p = subprocess.run(cmd, capture_output=True, text=True)
                wall = time.perf_counter() - t0
                if p.returncode:
                    sys.exit(f"bench_backend_c: {path}: exit {p.returncode}\n{p.stderr}")
                part = float(p.stderr.split("run_c_backend_seconds=")[1].split()[0])
                csvs[path] = (out / "estimates.csv").read_text()
                if i:  # the first of each: warm-up (and the C build)
                    walls[path].append(wall)
                    parts[path].append(part)
        same = "identical" if len(set(csvs.values())) == 1 else "DIFFERENT"
        steps = csvs["new"].count("\n") - 1
        print(f"log: p001_gradual_cornering, {a.duration:g} s, {lines} CSV rows, {steps} steps; estimators "
              f"{a.estimators}; --backend c, double; estimates.csv of the paths: {same}\n")
        print("| path | command wall s (median) | run_c_backend s (median) | runs |")
        print("|---|---|---|---|")
        for path, what in paths.items():
            print(f"| {what} | {statistics.median(walls[path]):.3f} | {statistics.median(parts[path]):.3f} | "
                  f"{len(walls[path])} |")
        med = {p: (statistics.median(walls[p]), statistics.median(parts[p])) for p in paths}
        for p in ("old", "bridge"):
            print(f"\nratio {p} / new: command {med[p][0] / med['new'][0]:.2f}x, run_c_backend "
                  f"{med[p][1] / med['new'][1]:.1f}x", end="")
        print("\nper run (old/bridge/new command s): "
              + "; ".join("/".join(f"{w:.2f}" for w in ws) for ws in zip(*walls.values())))
    return 0


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    if "--child" in sys.argv:  # one timed run of the parent's: no page
        raise SystemExit(main())
    sys.exit(docpage.main(main, "backend-c", 'slipest estimate --backend c: the in-process C against the subprocess path'))
