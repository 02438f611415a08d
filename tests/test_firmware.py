"""The bare-metal firmware example (runtime_c/examples/firmware) on Cortex-M under qemu.

- builds the firmware twice with the arm-none-eabi toolchain file (runtime_c/cmake/arm-none-eabi.cmake):
  Cortex-M4F float (runs on ``qemu-system-arm -M mps2-an386``) and Cortex-M7 double (``-M mps2-an500``);
- builds the same main.c for the host (platform_host.c) in float and in double: the reference;
- runs each firmware in qemu with semihosting (timeout), parses every printed estimate (EKF and SMO, all
  samples of a 2 s ``p001_gradual_cornering`` scenario written into the build folder by
  make_scenario_data.py) and compares it with the host build of the same precision;
- a fault (the HardFault handler prints ``FAULT`` and exits 3) or a non-zero exit fails; a test checks
  that an undefined instruction is reported that way.

Tolerances (|firmware - host| <= tol * (1 + |host|), every state of every step):

- float, Cortex-M4F vs host float: 0, bit-identical. The runtime and the generated code are compiled
  with -std=c99 (no FMA contraction) on both, and the float build's math is slipest's own
  (generated/slip_math_f.c: IEEE float and integer arithmetic only), not newlib's vs glibc's; what is
  left of libm (fabsf, sqrtf) is exact or correctly rounded on both. A model calling another libm
  function (expf, logf...) could differ in the last bit: then this is where it shows.
- double, Cortex-M7 vs host double: 1e-12. Measured: 1.0e-17 abs (EKF), 4.3e-19 (SMO), from newlib's
  double libm (sin/cos/tan) differing from glibc's in the last bit.

The toolchain comes from scripts/install-arm-toolchain.sh (apt-get) when it is missing. Without it the
tests skip, except in CI (env CI=true), where they fail.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE = ROOT / "runtime_c" / "examples" / "firmware"
TOOLCHAIN = ROOT / "runtime_c" / "cmake" / "arm-none-eabi.cmake"
INSTALL = ROOT / "scripts" / "install-arm-toolchain.sh"
GENERATED = Path(os.environ.get("SLIPEST_TEST_GENERATED_DIR", ROOT / "generated")).resolve()

#: target: (SLIPEST_ARM_CPU, precision, qemu machine)
TARGETS = {"m4f": ("cortex-m4f", "float", "mps2-an386"), "m7": ("cortex-m7", "double", "mps2-an500")}
TOL = {"float": 0.0, "double": 1e-12}
QEMU_TIMEOUT = 120
IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")

LINE = re.compile(r"^(ekf|smo) (\d+) (-?\d+) (.*)$")


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)


def toolchain_missing() -> list[str]:
    missing = [t for t in ("arm-none-eabi-gcc", "qemu-system-arm", "cmake") if shutil.which(t) is None]
    if not missing:
        spec = run(["arm-none-eabi-gcc", "-print-file-name=rdimon.specs"]).stdout.strip()
        if not Path(spec).is_file():
            missing.append("newlib (rdimon.specs)")
    return missing


@pytest.fixture(scope="module")
def toolchain():
    """Installs the cross toolchain and qemu with the project's script if needed; skip/fail without."""
    missing = toolchain_missing()
    if missing:
        r = run(["sh", INSTALL])
        missing = toolchain_missing()
        if missing:
            msg = (f"cross toolchain missing ({', '.join(missing)}); {INSTALL.relative_to(ROOT)} failed:\n"
                   f"{r.stdout[-2000:]}{r.stderr[-2000:]}")
            if IN_CI:
                pytest.fail(msg)
            pytest.skip(msg)


def cmake_build(build: Path, *defs: str) -> Path:
    cfg = run(["cmake", "-S", FIRMWARE, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
               f"-DSLIPEST_PYTHON={sys.executable}", f"-DSLIPEST_GENERATED_DIR={GENERATED}", *defs])
    assert cfg.returncode == 0, cfg.stdout + cfg.stderr
    b = run(["cmake", "--build", build, "-j", str(os.cpu_count() or 2)])
    assert b.returncode == 0, b.stdout[-5000:] + b.stderr[-5000:]
    return build


@pytest.fixture(scope="module")
def builds(toolchain, tmp_path_factory):
    """{name: build folder}: m4f, m7 (firmware, fw.elf) and host-float, host-double (fw)."""
    root = tmp_path_factory.mktemp("firmware")
    jobs = {name: (root / name, f"-DCMAKE_TOOLCHAIN_FILE={TOOLCHAIN}", f"-DSLIPEST_ARM_CPU={cpu}")
            for name, (cpu, _, _) in TARGETS.items()}
    for prec in ("float", "double"):
        jobs[f"host-{prec}"] = (root / f"host-{prec}", f"-DSLIPEST_PRECISION={prec}")
    with ThreadPoolExecutor(max_workers=2) as ex:
        futs = {name: ex.submit(cmake_build, *args) for name, args in jobs.items()}
        return {name: f.result() for name, f in futs.items()}


def qemu(machine: str, elf: Path) -> subprocess.CompletedProcess:
    return run(["qemu-system-arm", "-M", machine, "-nographic", "-semihosting-config", "enable=on,target=native",
                "-kernel", elf], timeout=QEMU_TIMEOUT, stdin=subprocess.DEVNULL)


def parse(text: str) -> dict:
    """{(est, k): (status, values)} from the firmware's output (values from the exact bits)."""
    out = {}
    for line in text.splitlines():
        m = LINE.match(line)
        if not m:
            continue
        _, bits = m.group(4).split("|")
        words = bits.split()
        if len(words[0]) == 8:
            vals = np.array([int(w, 16) for w in words], dtype=np.uint32).view(np.float32).astype(float)
        else:
            vals = np.array([int(w, 16) for w in words], dtype=np.uint64).view(np.float64)
        out[(m.group(1), int(m.group(2)))] = (int(m.group(3)), vals)
    return out


@pytest.fixture(scope="module")
def outputs(builds):
    """{target: stdout} of each firmware under qemu, checked to have exited 0 without a fault."""
    res = {}
    for name, (_, _, machine) in TARGETS.items():
        p = qemu(machine, builds[name] / "fw.elf")
        assert "FAULT" not in p.stdout + p.stderr, f"{name}: the firmware faulted:\n{p.stdout[-3000:]}{p.stderr}"
        assert p.returncode == 0, f"{name}: exit {p.returncode}\n{p.stdout[-3000:]}{p.stderr}"
        res[name] = p.stdout
    return res


@pytest.mark.parametrize("target", list(TARGETS))
def test_firmware_runs_every_step(outputs, target):
    text = outputs[target]
    cpu, prec, _ = TARGETS[target]
    assert f"{prec} build" in text and ("Cortex-M4" if cpu == "cortex-m4f" else "Cortex-M7") in text, text[:500]
    assert "done failures 0" in text
    got = parse(text)
    k_max = max(k for (_, k) in got)
    assert k_max >= 100  # 2 s at 50 Hz
    for est in ("ekf", "smo"):
        steps = [got[(est, k)] for k in range(k_max + 1)]
        assert all(s >= 0 for s, _ in steps), f"{target} {est}: rejected steps"
        assert all(np.all(np.isfinite(v)) and v.size == 6 for _, v in steps)
    m = re.search(r"stack ekf (\d+) smo (\d+)", text)
    assert m and 0 < int(m.group(1)) < 256 * 1024 and 0 < int(m.group(2)) < 256 * 1024, text[-300:]


@pytest.mark.parametrize("target", list(TARGETS))
def test_firmware_matches_host_build(builds, outputs, target):
    _, prec, _ = TARGETS[target]
    host = run([builds[f"host-{prec}"] / "fw"], timeout=QEMU_TIMEOUT)
    assert host.returncode == 0, host.stdout[-2000:] + host.stderr
    fw, ref = parse(outputs[target]), parse(host.stdout)
    assert fw.keys() == ref.keys() and len(ref) > 200
    worst = 0.0
    for key, (status, ref_x) in ref.items():
        fw_status, fw_x = fw[key]
        assert fw_status == status, f"{target} {key}: status {fw_status}, host {status}"
        err = np.max(np.abs(fw_x - ref_x) / (1.0 + np.abs(ref_x)))
        worst = max(worst, float(err))
        assert err <= TOL[prec], f"{target} {key}: firmware {fw_x} vs host {ref_x} (scaled error {err:.3g})"
    print(f"{target} ({prec}) vs host: max |fw - host| / (1 + |host|) = {worst:.3g}")


def test_fault_is_reported_and_exits_nonzero(builds, tmp_path):
    """fw_options.fault_test = 1 (patched in a copy of the ELF): an undefined instruction is a fault."""
    if not IN_CI:
        pytest.importorskip("elftools", reason="pyelftools (pip install -e .[test]) patches the ELF")
    from elftools.elf.elffile import ELFFile

    elf = builds["m4f"] / "fw.elf"
    data = bytearray(elf.read_bytes())
    with open(elf, "rb") as f:
        e = ELFFile(f)
        sym = e.get_section_by_name(".symtab").get_symbol_by_name("fw_options")[0]
        addr = sym["st_value"]
        for sec in e.iter_sections():
            if sec["sh_type"] == "SHT_PROGBITS" and sec["sh_addr"] <= addr < sec["sh_addr"] + sec["sh_size"]:
                off = sec["sh_offset"] + addr - sec["sh_addr"]
                break
        else:
            raise AssertionError("fw_options not in a loaded section")
    data[off + 8:off + 12] = (1).to_bytes(4, "little")  # fault_test
    patched = tmp_path / "fw_fault.elf"
    patched.write_bytes(bytes(data))
    p = qemu("mps2-an386", patched)
    text = p.stdout + p.stderr  # the fault handler writes with SYS_WRITE0: qemu's stderr
    assert "FAULT" in text and "CFSR=0x00010000" in text, text  # UsageFault UNDEFINSTR
    assert p.returncode == 3, p.returncode
