"""Write the example logs under examples/logs/ (one folder each: the log, vehicle.toml, truth.csv,
report.md), each `slipest simulate` output as the command below would write it.

    .venv/bin/python scripts/make_example_logs.py            # regenerate examples/logs/
    .venv/bin/python scripts/make_example_logs.py --check    # compare a fresh generation with it (exit 1 on a difference)

Short runs (the four together about 0.41 MB): the README's `slipest estimate` commands run on them;
start_stop_command_csv logs the commanded wheel speeds (`--wheels command`: its vehicle file declares
kind = "command" and the drives' lag_s, docs/commanded_wheels.md).
"""

from __future__ import annotations

import argparse
import filecmp
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDER = Path("examples") / "logs"
#: folder name -> (scenario, format, duration s, wheel signals); seed 0 for every one.
EXAMPLES = {
    "start_stop_csv": ("sim_start_stop", "csv", 6.0, "encoder"),
    "turns_ros2": ("sim_turns", "ros2", 3.0, "encoder"),
    "spiral_ros1": ("sim_spiral", "ros1", 3.0, "encoder"),
    "start_stop_command_csv": ("sim_start_stop", "csv", 3.0, "command"),
}


def argv_of(name: str) -> list[str]:
    scenario, fmt, duration, wheels = EXAMPLES[name]
    return (["simulate", scenario, "--out", str(FOLDER / name), "--format", fmt, "--seed", "0", "--duration",
             f"{duration:g}"] + (["--wheels", wheels] if wheels != "encoder" else []))


def generate(into: Path):
    """Every example into ``into`` (a folder per example)."""
    from slipest import simulate

    for name, (scenario, fmt, duration, wheels) in EXAMPLES.items():
        simulate.simulate(scenario, into / name, fmt=fmt, seed=0, duration=duration, argv=argv_of(name),
                          wheels=wheels)


def differences(a: Path, b: Path) -> list[str]:
    """Files that differ between two trees (relative paths), or that one of them lacks."""
    out = []
    cmp = filecmp.dircmp(a, b)

    def walk(c, rel: Path):
        out.extend(str(rel / n) for n in c.left_only + c.right_only + c.funny_files)
        _, mismatch, errors = filecmp.cmpfiles(c.left, c.right, c.common_files, shallow=False)
        out.extend(str(rel / n) for n in mismatch + errors)
        for n, sub in c.subdirs.items():
            walk(sub, rel / n)

    walk(cmp, Path("."))
    return sorted(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare a fresh generation with examples/logs/")
    a = p.parse_args(argv)
    target = ROOT / FOLDER
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Path(tmp) / "logs"
        generate(fresh)
        if a.check:
            diff = differences(fresh, target) if target.exists() else ["examples/logs (missing)"]
            if diff:
                print("examples/logs differ from a fresh generation: " + ", ".join(diff)
                      + "\nregenerate with: .venv/bin/python scripts/make_example_logs.py", file=sys.stderr)
                return 1
            print("examples/logs: as generated")
            return 0
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(fresh, target)
    for name in EXAMPLES:
        size = sum(f.stat().st_size for f in (target / name).rglob("*") if f.is_file())
        print(f"{FOLDER / name}: {size / 1e3:.0f} kB  (slipest {' '.join(argv_of(name))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
