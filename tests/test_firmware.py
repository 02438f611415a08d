"""The bare-metal firmware example (examples/firmware) on Cortex-M under qemu.

- builds the firmware twice with the arm-none-eabi toolchain file (runtime_c/cmake/arm-none-eabi.cmake):
  Cortex-M4F float (runs on ``qemu-system-arm -M mps2-an386``) and Cortex-M7 double (``-M mps2-an500``);
- builds the same main.c for the host (platform_host.c) in float and in double: the reference;
- runs each firmware in qemu with semihosting (timeout), parses every printed estimate (EKF, SMO and
  MHE, all samples of a 2 s ``p001_gradual_cornering`` scenario written into the build folder by
  make_scenario_data.py) and compares it with the host build of the same precision;
- the MHE is the one of window N = 10 (the firmware's FW_MHE_WINDOW default, which sizes its buffers):
  its stage functions come from generated/ as the EKF's and SMO's;
- a fault (the HardFault handler prints ``FAULT`` and exits 3) or a non-zero exit fails; a test checks
  that an undefined instruction is reported that way.

Tolerances (|firmware - host| <= tol * (1 + |host|), every state of every step):

- float, Cortex-M4F vs host float: 0, bit-identical. The runtime and the generated code are compiled
  with -std=c99 (no FMA contraction) on both, and the float build's math is slipest's own
  (generated/slip_math_f.c: IEEE float and integer arithmetic only), not newlib's vs glibc's; what is
  left of libm (fabsf, sqrtf) is exact or correctly rounded on both. A model calling another libm
  function (expf, logf...) could differ in the last bit: then this is where it shows.
- double, Cortex-M7 vs host double: 1e-12. Measured: 1.0e-17 abs (EKF), 4.3e-19 (SMO), from newlib's
  double libm (sin/cos/tan) differing from glibc's in the last bit; MHE N = 10: 9.0e-16 scaled (the
  last-bit differences carried through the Gauss-Newton iterations).
- The MHE's status bits and its iteration counts (sum and max over the steps, the steps that fell back
  to the EKF estimate) must be the same as the host's: a different convergence decision would show.
  Measured: float bit-identical, 252 iterations, max 10, 5 fallbacks; double 203, max 3, none.
- The Cortex-M7 double MHE against the Python MHE runner at the same window (MHE(model, N=10), the
  model's default tuning, as the firmware): 1e-12 scaled, the same status bits and iteration counts.
  Measured: 9.0e-16 scaled (host double: 3.5e-17 abs), 203 iterations on both. (Float M4F against
  it: 1.2e-6 on the slips.)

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
FIRMWARE = ROOT / "examples" / "firmware"
TOOLCHAIN = ROOT / "runtime_c" / "cmake" / "arm-none-eabi.cmake"
INSTALL = ROOT / "scripts" / "install-arm-toolchain.sh"
GENERATED = Path(os.environ.get("SLIPEST_TEST_GENERATED_DIR", ROOT / "generated")).resolve()

#: target: (SLIPEST_ARM_CPU, precision, qemu machine)
TARGETS = {"m4f": ("cortex-m4f", "float", "mps2-an386"), "m7": ("cortex-m7", "double", "mps2-an500")}
TOL = {"float": 0.0, "double": 1e-12}
QEMU_TIMEOUT = 120
IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")

ESTIMATORS = ("ekf", "smo", "mhe")
#: the MHE window of the firmware (its CMake's FW_MHE_WINDOW default)
MHE_WINDOW = 10
#: The firmware's MHE iteration budget per step (main.c FW_MHE_MAX_ITER: its real-time bound).
FW_MHE_MAX_ITER = 3
LINE = re.compile(r"^(ekf|smo|mhe) (\d+) (-?\d+) (.*)$")
MHE_ITERATIONS = re.compile(r"^mhe iterations sum (\d+) max (\d+) fallbacks (\d+)$", re.M)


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


def cmake_build(build: Path, *defs: str, build_type: str = "Release") -> Path:
    cfg = run(["cmake", "-S", FIRMWARE, "-B", build, f"-DCMAKE_BUILD_TYPE={build_type}",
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
    for est in ESTIMATORS:
        steps = [got[(est, k)] for k in range(k_max + 1)]
        assert all(s >= 0 for s, _ in steps), f"{target} {est}: rejected steps"
        assert all(np.all(np.isfinite(v)) and v.size == 6 for _, v in steps)
    assert f"mhe window N {MHE_WINDOW}\n" in text, text[:500]
    it = MHE_ITERATIONS.search(text)
    assert it and int(it.group(1)) > 0 and 1 <= int(it.group(2)) <= FW_MHE_MAX_ITER, text[-300:]
    # the MHE is not the EKF under another name: its estimates differ from the EKF's somewhere
    assert any(np.max(np.abs(got[("mhe", k)][1] - got[("ekf", k)][1])) > 1e-6 for k in range(1, k_max + 1))
    m = re.search(r"stack ekf (\d+) smo (\d+) mhe (\d+)", text)
    assert m and all(0 < int(v) < 256 * 1024 for v in m.groups()), text[-300:]


@pytest.mark.parametrize("target", list(TARGETS))
def test_firmware_matches_host_build(builds, outputs, target):
    _, prec, _ = TARGETS[target]
    host = run([builds[f"host-{prec}"] / "fw"], timeout=QEMU_TIMEOUT)
    assert host.returncode == 0, host.stdout[-2000:] + host.stderr
    fw, ref = parse(outputs[target]), parse(host.stdout)
    assert fw.keys() == ref.keys() and len(ref) > 300 and {est for est, _ in ref} == set(ESTIMATORS)
    fw_it, ref_it = MHE_ITERATIONS.search(outputs[target]), MHE_ITERATIONS.search(host.stdout)
    assert fw_it and ref_it and fw_it.groups() == ref_it.groups(), (
        f"{target}: MHE iterations/fallbacks {fw_it and fw_it.groups()}, host {ref_it and ref_it.groups()}")
    worst = dict.fromkeys(ESTIMATORS, 0.0)
    for key, (status, ref_x) in ref.items():
        fw_status, fw_x = fw[key]
        assert fw_status == status, f"{target} {key}: status {fw_status}, host {status}"
        err = np.max(np.abs(fw_x - ref_x) / (1.0 + np.abs(ref_x)))
        worst[key[0]] = max(worst[key[0]], float(err))
        assert err <= TOL[prec], f"{target} {key}: firmware {fw_x} vs host {ref_x} (scaled error {err:.3g})"
    print(f"{target} ({prec}) vs host: max |fw - host| / (1 + |host|): "
          + ", ".join(f"{est} {v:.3g}" for est, v in worst.items()))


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


def test_firmware_mhe_matches_the_python_runner(outputs):
    """The N = 10 MHE generated for the firmware is the Python runner's MHE(model, N=10): the M7 double
    run against Estimator.run on the same scenario (same samples: make_scenario_data.py's defaults)."""
    from slipest.models.mhe import MHE
    from slipest.models.scenarios import make_scenario

    sc = make_scenario("p001_gradual_cornering", noise="gaussian", seed=0, duration=2.0)
    # the model's default tuning, the firmware's iteration budget (main.c FW_MHE_MAX_ITER)
    res = MHE(sc.model, N=MHE_WINDOW, max_iter=FW_MHE_MAX_ITER).run(sc.t, sc.U, sc.Z, mask=sc.mask)
    got = parse(outputs["m7"])
    X = np.array([got[("mhe", k)][1] for k in range(len(sc.t))])
    status = np.array([got[("mhe", k)][0] for k in range(len(sc.t))])
    np.testing.assert_array_equal(status, res.status)
    err = float(np.max(np.abs(X - res.x) / (1.0 + np.abs(res.x))))
    assert err <= TOL["double"], f"m7 MHE vs the Python MHE (N = {MHE_WINDOW}): scaled error {err:.3g}"
    it = MHE_ITERATIONS.search(outputs["m7"])
    iters = np.asarray(res.info["iterations"])
    fallbacks = int(np.sum(~np.asarray(res.info["converged"], dtype=bool)))
    assert it and tuple(map(int, it.groups())) == (int(iters.sum()), int(iters.max()), fallbacks), it.groups()
    print(f"m7 MHE vs Python MHE N={MHE_WINDOW}: scaled error {err:.3g}, {int(iters.sum())} iterations")


def test_firmware_without_the_mhe_gives_the_same_ekf_and_smo(builds, tmp_path):
    """-DFW_MHE_WINDOW=0 builds EKF and SMO from SLIPEST_GENERATED_DIR (generated/) alone; their estimates
    are bit for bit those of the MHE build, whose model comes from the folder generated at configure time."""
    build = cmake_build(tmp_path / "host-float-no-mhe", "-DSLIPEST_PRECISION=float", "-DFW_MHE_WINDOW=0")
    assert not list(build.glob("generated-mhe*"))
    plain = run([build / "fw"], timeout=QEMU_TIMEOUT)
    with_mhe = run([builds["host-float"] / "fw"], timeout=QEMU_TIMEOUT)
    assert plain.returncode == 0 and with_mhe.returncode == 0, plain.stdout[-2000:] + plain.stderr
    assert "mhe window N 0\n" in plain.stdout and not re.search(r"^mhe \d", plain.stdout, re.M)
    a, b = parse(plain.stdout), parse(with_mhe.stdout)
    assert a.keys() == {k for k in b if k[0] != "mhe"} and len(a) > 200
    for key in a:
        assert a[key][0] == b[key][0] and np.array_equal(a[key][1], b[key][1]), key


def test_lean_smo_firmware_has_first_order_filters_only(builds, tmp_path):
    """-DFW_SMO_PROFILE=lean: the lean SMO generated into the build folder and a runtime with first-order
    filters only (SLIPEST_LPF_ORDER_MAX=1: no matrix exponential or solve compiled in). Every step runs;
    the EKF's estimates are bit for bit those of the full-profile build (the SMO's profile is not theirs)."""
    build = cmake_build(tmp_path / "host-float-lean", "-DSLIPEST_PRECISION=float", "-DFW_MHE_WINDOW=0",
                        "-DFW_SMO_PROFILE=lean")
    config = (build / "slipest_runtime" / "include" / "slipest" / "slipest_config.h").read_text()
    assert re.search(r"^#define SLIP_LPF_ORDER_MAX 1$", config, re.M)
    assert "smo_check" in (build / "generated-smo-lean" / "slip_skid_steer_smo_f.h").read_text()
    lean = run([build / "fw"], timeout=QEMU_TIMEOUT)
    full = run([builds["host-float"] / "fw"], timeout=QEMU_TIMEOUT)
    assert lean.returncode == 0 and "done failures 0" in lean.stdout, lean.stdout[-2000:] + lean.stderr
    a, b = parse(lean.stdout), parse(full.stdout)
    ekf = [k for k in b if k[0] == "ekf"]
    assert len(ekf) > 100 and {k for k in a if k[0] == "smo"} == {k for k in b if k[0] == "smo"}
    for key in ekf:
        assert a[key][0] == b[key][0] and np.array_equal(a[key][1], b[key][1]), key


def test_m4f_size_build_without_the_mhe_runs_and_matches(builds, outputs, tmp_path):
    """The configuration scripts/arm_costs.py measures the EKF + SMO flash of: Cortex-M4F, -Os
    (MinSizeRel), no MHE compiled in. It builds warning-free (-Werror), runs under qemu, and its EKF and
    SMO estimates are bit for bit those of the -O3 firmware (no floating-point contraction either way)."""
    build = cmake_build(tmp_path / "m4f-os-no-mhe", f"-DCMAKE_TOOLCHAIN_FILE={TOOLCHAIN}", "-DSLIPEST_ARM_CPU=cortex-m4f",
                        "-DFW_MHE_WINDOW=0", build_type="MinSizeRel")
    p = qemu(TARGETS["m4f"][2], build / "fw.elf")
    assert "FAULT" not in p.stdout + p.stderr and p.returncode == 0, p.stdout[-3000:] + p.stderr
    a, b = parse(p.stdout), parse(outputs["m4f"])
    assert a.keys() == {k for k in b if k[0] != "mhe"} and len(a) > 200
    for key in a:
        assert a[key][0] == b[key][0] and np.array_equal(a[key][1], b[key][1]), key
    check_control_loop(qemu(TARGETS["m4f"][2], build / "control_loop.elf"), b)


def check_control_loop(p: subprocess.CompletedProcess, firmware: dict):
    """control_loop (the README's fixed-rate EKF + SMO loop) exited 0 and its last EKF and SMO estimates
    (status and exact bits) are the firmware's at the same sample."""
    assert "FAULT" not in p.stdout + p.stderr and p.returncode == 0, p.stdout[-3000:] + p.stderr
    last = parse(p.stdout)
    assert {k[0] for k in last} == {"ekf", "smo"} and len(last) == 2, p.stdout
    for key, (status, values) in last.items():
        assert key in firmware and firmware[key][0] == status and np.array_equal(firmware[key][1], values), key


@pytest.mark.parametrize("target", list(TARGETS))
def test_control_loop_example_matches_the_firmware(builds, outputs, target):
    """The README's control loop, built as control_loop.elf beside fw.elf, on both cores."""
    check_control_loop(qemu(TARGETS[target][2], builds[target] / "control_loop.elf"), parse(outputs[target]))


def test_control_loop_example_on_the_host(builds):
    for prec in ("float", "double"):
        fw = run([builds[f"host-{prec}"] / "fw"], timeout=QEMU_TIMEOUT)
        assert fw.returncode == 0, fw.stdout[-2000:] + fw.stderr
        check_control_loop(run([builds[f"host-{prec}"] / "control_loop"], timeout=QEMU_TIMEOUT), parse(fw.stdout))
