#!/usr/bin/env python3
"""Build and run the libFuzzer harnesses of the estimators' C API (runtime_c/fuzz), printed.

    .venv/bin/python scripts/fuzz.py [--seconds 300] [--estimators ekf,ukf,smo,mhe] [--precision double]
                                     [--check-nis] [--jobs 1]

Steps: generate every model's C with the MHE (``slipest codegen --estimators all``) into
build/fuzz-generated, configure and build runtime_c/fuzz with clang (ASan + UBSan + libFuzzer) in
build/fuzz-<precision>, write the seed corpus (runtime_c/fuzz/corpus/<est>: the papers' scenarios
encoded as the harness reads them; ``--write-seeds`` rewrites the committed files), then run each
harness for --seconds on a copy of its seeds and print its executions, coverage, corpus size and
findings (a crash-* / leak-* / timeout-* file per finding, kept in build/fuzz-<precision>/findings).
Exit 1 if any harness found something. tests/test_fuzz.py runs the same for about a minute in all.
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FUZZ_SRC = ROOT / "runtime_c" / "fuzz"
CORPUS = FUZZ_SRC / "corpus"
GENERATED = ROOT / "build" / "fuzz-generated"
ESTIMATORS = ("ekf", "ukf", "smo", "mhe")


class FuzzSetupError(RuntimeError):
    """clang or its libFuzzer runtime is missing, or the build failed."""


def build_dir(precision: str, check_nis: bool = False) -> Path:
    return ROOT / "build" / f"fuzz-{precision}{'-nis' if check_nis else ''}"


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)


def build(precision: str = "double", check_nis: bool = False, log=sys.stderr) -> Path:
    """Generate (only changed files are rewritten, so the build stays incremental), configure, build."""
    if shutil.which("clang") is None or shutil.which("cmake") is None:
        raise FuzzSetupError("the fuzz harnesses need clang and cmake (scripts/install-test-tools.sh installs them)")
    p = _run([sys.executable, "-m", "slipest", "codegen", "--model", "all", "--estimators", "all", "--out", GENERATED])
    if p.returncode != 0:
        raise FuzzSetupError(f"codegen failed: {p.stdout}{p.stderr}")
    out = build_dir(precision, check_nis)
    if not (out / "CMakeCache.txt").exists():
        print(f"fuzz: configuring {out.relative_to(ROOT)} (the first build takes minutes: ASan over the generated C)",
              file=log)
    p = _run(["cmake", "-S", FUZZ_SRC, "-B", out, "-DCMAKE_C_COMPILER=clang", f"-DSLIPEST_GENERATED_DIR={GENERATED}",
              f"-DSLIPEST_FUZZ_PRECISION={precision}", f"-DSLIPEST_FUZZ_CHECK_NIS={'ON' if check_nis else 'OFF'}"])
    if p.returncode != 0:
        raise FuzzSetupError(f"cmake configure failed: {p.stdout[-2000:]}{p.stderr[-2000:]}")
    p = _run(["cmake", "--build", out, "-j2"])
    if p.returncode != 0:
        text = p.stdout + p.stderr
        if "libclang_rt.fuzzer" in text:
            raise FuzzSetupError("clang's libFuzzer runtime is missing (Debian: apt-get install libclang-rt-dev)")
        raise FuzzSetupError(f"build failed: {text[-3000:]}")
    return out


# -- the seed corpus: inputs in the harness's encoding (fuzz_estimator.c, take_real) ----------------

def real(v: float) -> bytes:
    """A realistic value: tag 32 + (e + 12) and a 16-bit mantissa m with v = m / 32768 * 2^e."""
    if v == 0 or not math.isfinite(v):      # a masked measurement (NaN in a scenario): 0
        return bytes([32 + 12]) + struct.pack("<h", 0)
    e = max(-12, min(11, math.frexp(abs(v))[1]))   # |v| < 2^e
    m = max(-32768, min(32767, round(v / 2.0 ** e * 32768)))
    return bytes([32 + e + 12]) + struct.pack("<h", m)


def seed(model_index: int, sc, steps: int = 40) -> bytes:
    """Model, default config (flags 0), x0 from the first measurement, then steps of 20 ms (op 19)
    with the scenario's inputs and measurements, GNSS on every step its mask has."""
    out = bytes([model_index, 0]) + b"".join(real(float(v)) for v in sc.Z[0])
    op = max(0, min(199, round((float(sc.dt) - 0.001) / 0.001)))
    for k in range(1, min(steps, sc.K)):
        bits = sum(1 << j for j in range(sc.Z.shape[1]) if sc.mask[k, j])
        out += bytes([op, bits]) + b"".join(real(float(v)) for v in sc.U[k]) + b"".join(real(float(v)) for v in sc.Z[k])
    return out


def write_seeds(estimators=ESTIMATORS) -> None:
    from slipest.models.scenarios import make_scenario

    # the harness picks slip_model_at(first byte % count): the models in the C build's order (sorted names)
    names = sorted(["single_wheel", "skid_steer"])
    scenarios = {"single_wheel": ("p000_2d", "p000_linear"), "skid_steer": ("p001_gradual_cornering", "p001_stop_and_go")}
    for est in estimators:
        d = CORPUS / est
        d.mkdir(parents=True, exist_ok=True)
        for old in d.iterdir():
            old.unlink()
        for i, name in enumerate(names):
            for scen in scenarios[name]:
                sc = make_scenario(scen, duration=2.0, seed=1)
                (d / f"{scen}.bin").write_bytes(seed(i, sc))


# -- running ----------------------------------------------------------------------------------------

def run(exe: Path, seconds: float, work: Path, seeds: Path | None = None) -> dict:
    """Run one harness for ``seconds`` on a copy of ``seeds``; its final stats and findings."""
    corpus = work / "corpus"
    findings = work / "findings"
    shutil.rmtree(work, ignore_errors=True)
    corpus.mkdir(parents=True)
    findings.mkdir()
    if seeds is not None and seeds.is_dir():
        for f in seeds.iterdir():
            shutil.copy(f, corpus / f.name)
    cmd = [exe, f"-max_total_time={int(seconds)}", "-print_final_stats=1", "-timeout=10", "-rss_limit_mb=2048",
           f"-artifact_prefix={findings}/", corpus]
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=seconds + 120)
    text = p.stderr
    stats = dict(re.findall(r"^stat::(\w+):\s+(\d+)", text, re.M))
    cov = re.findall(r"cov: (\d+) ft: (\d+)", text)
    found = sorted(f.name for f in findings.iterdir())
    messages = sorted(set(re.findall(r"^(fuzz_\w+: contract violated: .*|SUMMARY: .*)$", text, re.M)))
    return {"exit": p.returncode, "executions": int(stats.get("number_of_executed_units", 0)),
            "per_second": int(stats.get("average_exec_per_sec", 0)), "cov": int(cov[-1][0]) if cov else 0,
            "corpus": len(list(corpus.iterdir())), "findings": found, "messages": messages,
            "peak_rss_mb": int(stats.get("peak_rss_mb", 0)), "log": text}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=300.0, help="run time of each harness (default 300)")
    ap.add_argument("--estimators", default=",".join(ESTIMATORS), help="comma list (default: all four)")
    ap.add_argument("--precision", default="double", choices=("double", "float"))
    ap.add_argument("--check-nis", action="store_true", help="also require a finite NIS on accepted Kalman steps")
    ap.add_argument("--write-seeds", action="store_true", help="rewrite the committed seed corpus and stop")
    args = ap.parse_args(argv)
    ests = [e.strip() for e in args.estimators.split(",") if e.strip()]
    if args.write_seeds:
        write_seeds(ests)
        print(f"seeds written to {CORPUS.relative_to(ROOT)}")
        return 0
    try:
        out = build(args.precision, args.check_nis)
    except FuzzSetupError as e:
        print(f"fuzz: {e}", file=sys.stderr)
        return 2
    bad = 0
    for est in ests:
        exe = out / f"fuzz_{est}"
        if not exe.exists():
            print(f"fuzz_{est}: not built (the generated folder has no {est})")
            continue
        r = run(exe, args.seconds, out / "runs" / est, CORPUS / est)
        bad += bool(r["findings"]) or r["exit"] != 0
        print(f"fuzz_{est} ({args.precision}{', NIS checked' if args.check_nis else ''}): {r['executions']} executions "
              f"in {args.seconds:.0f} s ({r['per_second']}/s), coverage {r['cov']} edges, corpus {r['corpus']}, "
              f"peak RSS {r['peak_rss_mb']} MB, exit {r['exit']}, findings: {len(r['findings'])}"
              + "".join(f"\n  {m}" for m in r["messages"]) + "".join(f"\n  {f}" for f in r["findings"]))
        if r["findings"]:
            keep = out / "findings" / est
            keep.mkdir(parents=True, exist_ok=True)
            for f in r["findings"]:
                shutil.copy(out / "runs" / est / "findings" / f, keep / f)
    return 1 if bad else 0


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    sys.exit(docpage.main(main, "fuzz", 'Fuzzing the C API: executions per harness'))
