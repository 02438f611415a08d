#!/usr/bin/env python3
"""Time and memory of the CSV log reader on a large log (default 200 MB), printed.

Writes a merged skid-steer CSV log in the layout of examples/vehicles/skid_steer_csv.toml (wheel rows
at 50 Hz, two-antenna lat/lon GNSS rows at 10 Hz) of about --mb megabytes, and three copies of it:
an error on line 14, an error on the last line. Then, each in a fresh process (--runs times, medians):

- ``slipest estimate`` on the log with the error on line 14 (the whole command: interpreter start,
  imports, vehicle file, read up to the error) and, as the peer in the same run, the same command on
  a 1 kB log with the same error: a one-pass reader takes the same time on both;
- ``slipest estimate`` on the log with the error on its last line (a full read);
- ``read_log`` alone on the valid log: its time, the bytes of the arrays it yields (times, values,
  places of every series), the peak RSS of the process (os.wait4's ru_maxrss) and the RSS of the same
  process after its imports, before the read (the interpreter, numpy, casadi), and the ratios.

    .venv/bin/python scripts/big_csv.py [--mb 200] [--runs 3] [--dir DIR]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VEHICLE = ROOT / "examples" / "vehicles" / "skid_steer_csv.toml"
HEADER = "t_enc,wheel_l,wheel_r,gps_time,ant1_lat,ant1_lon,ant1_alt,ant2_lat,ant2_lon,ant2_alt,sog\n"


def write_log(path: Path, megabytes: float):
    """A circle at 1.5 m/s (two antennas 0.5 m apart, as examples/vehicles/skid_steer_csv.toml): wheel rows every 20 ms, a GNSS row every 100 ms, until the size is reached."""
    target = megabytes * 1e6
    lat0, lon0, m_per_deg = 48.1, 11.5, 111_320.0
    size, k = 0, 0
    with open(path, "w", newline="") as f:
        f.write(HEADER)
        while size < target:
            lines = []
            for k in range(k, k + 5000):
                t = 0.02 * k
                lines.append(f"{20 * k},{10.0 + 0.3 * math.sin(0.1 * t):.6f},{10.4 + 0.3 * math.cos(0.1 * t):.6f}"
                             f",,,,,,,,\n")
                if k % 5 == 0:
                    a = 0.05 * t
                    x, y = 30 * math.cos(a), 30 * math.sin(a)
                    la1, lo1 = lat0 + y / m_per_deg, lon0 + x / (m_per_deg * math.cos(math.radians(lat0)))
                    # the front antenna 0.5 m ahead along the direction of travel (the vehicle file's baseline)
                    x2, y2 = x - 0.5 * math.sin(a), y + 0.5 * math.cos(a)
                    la2, lo2 = lat0 + y2 / m_per_deg, lon0 + x2 / (m_per_deg * math.cos(math.radians(lat0)))
                    lines.append(f",,,{t + 0.004:.3f},{la1:.9f},{lo1:.9f},500.0,{la2:.9f},{lo2:.9f},500.0,1.5\n")
            k += 1
            chunk = "".join(lines)
            f.write(chunk)
            size += len(chunk)


def with_error(src: Path, dst: Path, line: int | None):
    """A copy of ``src`` with line ``line`` (None: the last) replaced by one with a bad number."""
    bad = "120,1O.3,10.4,,,,,,,,\n"
    with open(src) as fi, open(dst, "w", newline="") as fo:
        if line is not None:
            for n, text in enumerate(fi, 1):
                fo.write(bad if n == line else text)
            return
        prev = None
        for text in fi:
            if prev is not None:
                fo.write(prev)
            prev = text
        fo.write(bad)


def run(cmd: list[str]) -> tuple[float, int, int, str]:
    """(wall s, exit code, peak RSS kB, stderr) of one process."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = p.stderr.read()
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    return wall, p.returncode, usage.ru_maxrss, err.strip()


READ_ONLY = r"""
import resource, sys, time
from pathlib import Path
from slipest import logs
vehicle = logs.load_vehicle(sys.argv[2])
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
series, notes = logs.read_log(Path(sys.argv[1]), vehicle)
dt = time.perf_counter() - t0
nbytes = sum(s.times.nbytes + s.values.nbytes + s.locs.numbers.nbytes for s in series.values())
rows = sum(s.n for s in series.values())
print(dt, nbytes, before, rows)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mb", type=float, default=200.0, help="size of the log in MB (default 200)")
    ap.add_argument("--runs", type=int, default=3, help="runs of each measurement (median; default 3)")
    ap.add_argument("--dir", default=None, help="folder for the logs (default: a temporary folder)")
    args = ap.parse_args(argv)
    slipest = [sys.executable, "-m", "slipest"]
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        d = Path(tmp)
        valid, err14, err_last, small = d / "valid.csv", d / "err14.csv", d / "err_last.csv", d / "small14.csv"
        t0 = time.perf_counter()
        write_log(valid, args.mb)
        with_error(valid, err14, 14)
        with_error(valid, err_last, None)
        with open(valid) as f:
            small.write_text("".join(next(f) for _ in range(40)))
        with_error(small, small.with_name("small_err.csv"), 14)
        small = small.with_name("small_err.csv")
        size = valid.stat().st_size
        with open(valid) as f:
            nlines = sum(1 for _ in f)
        print(f"logs written in {time.perf_counter() - t0:.1f} s: {size / 1e6:.1f} MB, {nlines} lines "
              f"(valid, error on line 14, error on line {nlines})")

        def estimate(log):
            out = d / "out"
            return run(slipest + ["estimate", str(log), "--vehicle", str(VEHICLE), "--estimators", "ekf",
                                  "--out", str(out)])

        for label, log in (("error on line 14, 200 MB log", err14), ("error on line 14, 1 kB log (peer)", small),
                           (f"error on the last line ({nlines})", err_last)):
            res = [estimate(log) for _ in range(args.runs)]
            walls = [r[0] for r in res]
            rss = [r[2] for r in res]
            codes = {r[1] for r in res}
            print(f"slipest estimate, {label}: wall median {statistics.median(walls):.3f} s "
                  f"(runs {', '.join(f'{w:.3f}' for w in walls)}), peak RSS median {statistics.median(rss) / 1024:.0f} MB, "
                  f"exit {sorted(codes)}: {res[0][3][:120]}")
            if label.startswith("error on line 14, 200"):
                big14 = statistics.median(walls)
            elif "peer" in label:
                print(f"  ratio 200 MB / 1 kB: {big14 / statistics.median(walls):.2f}")

        res = []
        for _ in range(args.runs):
            p = subprocess.Popen([sys.executable, "-c", READ_ONLY, str(valid), str(VEHICLE)], stdout=subprocess.PIPE,
                                 text=True)
            out = p.stdout.read()
            _, status, usage = os.wait4(p.pid, 0)
            if os.waitstatus_to_exitcode(status) != 0:
                print("read_log failed", file=sys.stderr)
                return 1
            dt, nbytes, before, rows = out.split()
            res.append((float(dt), int(nbytes), int(before), usage.ru_maxrss, int(rows)))
        dt = statistics.median(r[0] for r in res)
        nbytes = res[0][1]
        before = statistics.median(r[2] for r in res)
        peak = statistics.median(r[3] for r in res)
        print(f"read_log, valid log: median {dt:.2f} s ({size / 1e6 / dt:.1f} MB/s, {res[0][4]} samples), "
              f"arrays yielded {nbytes / 1e6:.1f} MB; process RSS after imports {before / 1024:.0f} MB, "
              f"peak {peak / 1024:.0f} MB: peak / arrays = {peak * 1024 / nbytes:.2f}, "
              f"(peak - after imports) / arrays = {(peak - before) * 1024 / nbytes:.2f}")
    return 0


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    sys.exit(docpage.main(main, "big-csv", 'Reading a large CSV log: time and peak memory'))
