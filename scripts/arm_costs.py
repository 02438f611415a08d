#!/usr/bin/env python3
"""Cost of the slipest estimators on a Cortex-M: instructions per step, flash, RAM, stack.

    .venv/bin/python scripts/arm_costs.py [--build DIR] [--no-build]

Builds the firmware example (runtime_c/examples/firmware) for the Cortex-M4F (float) and the
Cortex-M7 (double) with runtime_c/cmake/arm-none-eabi.cmake (into DIR, default build/arm-costs), then:

- instructions per step: every instruction executed between entering ``slip_marker_begin()`` and
  entering ``slip_marker_end()`` (the call of one ``slip_*_step`` and its return; the marker's own
  ``bx lr`` not counted), per step of the embedded 2 s scenario. Counted from qemu's exec trace with
  one instruction per translation block (``-singlestep -d exec,nochain``, the stack-painting
  functions filtered out with ``-dfilter``) of the same fw.elf, patched to fw_options.quiet = 1 (no
  printing); condition-failed instructions of IT blocks are counted, as they are architecturally
  executed (what a PMU's instructions-retired event counts). No TCG plugin is needed for this (Debian
  ships none). Cross-check and per-function breakdown: the ``unicorn`` emulator (PyPI) running the
  same ELF from its reset vector (its own startup, FPU enable, .data/.bss), with ``pyelftools`` for the
  symbols; unicorn 2.1.4 does not call code hooks for condition-failed IT-block instructions, so it
  counts a few less (6 of ~4,100 for the EKF). Its M-profile mode keeps its own core
  (ctl_get_cpu_model reports 11, Cortex-M33, whatever is set) with a single-precision FPU: the
  Cortex-M7 double ELF does not run on it (vabs.f64 is invalid). Instructions are not cycles (qemu and
  unicorn count instructions); a Cortex-M4 retires most in 1 cycle, loads/stores/FP divides/branches
  take more.
- flash: ``arm-none-eabi-size`` of each estimator's objects (its generated step + the runtime source
  that drives it), the runtime objects every estimator shares, and the newlib libm/libc members the
  linker pulled in for them (from the link map: members included for those objects, transitively).
- RAM: ``sizeof`` the estimator and output structs (printed by the firmware under qemu) and the stack
  high-water mark of one step (the firmware paints the stack before each step and scans it after;
  the maximum over every step of the scenario, within ~16 bytes).

The budgets (skid-steer, Cortex-M4F float build) are printed with PASS / OVER: the numbers are what was
measured, nothing is tuned to meet them. Not a test: tests/test_firmware.py checks the firmware's results.
"""

from __future__ import annotations

import argparse
import bisect
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE = ROOT / "runtime_c" / "examples" / "firmware"
TOOLCHAIN = ROOT / "runtime_c" / "cmake" / "arm-none-eabi.cmake"
INSTALL = ROOT / "scripts" / "install-arm-toolchain.sh"

#: name: (SLIPEST_ARM_CPU, precision, qemu machine, unicorn cpu model name)
TARGETS = {
    "m4f": ("cortex-m4f", "float", "mps2-an386", "UC_CPU_ARM_CORTEX_M4"),
    "m7": ("cortex-m7", "double", "mps2-an500", "UC_CPU_ARM_CORTEX_M7"),
}
ESTIMATORS = ("ekf", "smo")  # the order of fw_marker_tag values in main.c
MODEL = "skid_steer"


def sh(cmd, **kw) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.exit(f"arm_costs: {' '.join(map(str, cmd))} failed ({r.returncode}):\n{r.stdout[-3000:]}{r.stderr[-3000:]}")
    return r


def ensure_toolchain():
    if shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm"):
        return
    sh(["sh", INSTALL])


def build(target: str, folder: Path):
    cpu = TARGETS[target][0]
    sh(["cmake", "-S", FIRMWARE, "-B", folder, "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_TOOLCHAIN_FILE={TOOLCHAIN}",
        f"-DSLIPEST_ARM_CPU={cpu}", f"-DSLIPEST_PYTHON={sys.executable}"])
    sh(["cmake", "--build", folder, "-j", str(os.cpu_count() or 2)])


# -- qemu: sizeof and stack ---------------------------------------------------------------------------
def run_qemu(target: str, elf: Path) -> dict:
    machine = TARGETS[target][2]
    r = subprocess.run(["qemu-system-arm", "-M", machine, "-nographic", "-semihosting-config",
                        "enable=on,target=native", "-kernel", str(elf)], capture_output=True, text=True,
                       timeout=300, stdin=subprocess.DEVNULL)
    if r.returncode != 0 or "FAULT" in r.stdout + r.stderr:
        sys.exit(f"arm_costs: {target} firmware failed under qemu (exit {r.returncode}):\n{r.stdout[-2000:]}{r.stderr}")
    sizes = dict((k, int(v)) for k, v in re.findall(r"(slip_\w+_t) (\d+)", r.stdout))
    m = re.search(r"stack ekf (\d+) smo (\d+)", r.stdout)
    steps = len(re.findall(r"^ekf [1-9]\d* ", r.stdout, flags=re.M))
    return {"sizeof": sizes, "stack": {"ekf": int(m.group(1)), "smo": int(m.group(2))}, "steps": steps}


# -- qemu exec trace: instructions per step (primary) ---------------------------------------------------
def patched_elf(elf_path: Path, out: Path, quiet: int, max_steps: int) -> Path:
    """A copy of the ELF with fw_options = {quiet, max_steps, 0} (its initial value in the file)."""
    from elftools.elf.elffile import ELFFile

    data = bytearray(elf_path.read_bytes())
    with open(elf_path, "rb") as f:
        elf = ELFFile(f)
        addr = elf.get_section_by_name(".symtab").get_symbol_by_name("fw_options")[0]["st_value"]
        for sec in elf.iter_sections():
            if sec["sh_type"] == "SHT_PROGBITS" and sec["sh_addr"] <= addr < sec["sh_addr"] + sec["sh_size"]:
                off = sec["sh_offset"] + addr - sec["sh_addr"]
                break
        else:
            raise KeyError("fw_options")
    data[off:off + 12] = b"".join(v.to_bytes(4, "little") for v in (quiet, max_steps, 0))
    out.write_bytes(bytes(data))
    return out


def count_qemu(target: str, elf_path: Path, steps_per_estimator: int, tmp: Path) -> dict:
    """{estimator: [instructions of each step]} from qemu's one-instruction-per-block exec trace.

    qemu -singlestep -d exec,nochain logs one line per executed instruction (condition-failed
    instructions of an IT block included: they are architecturally executed, as a PMU's
    INST_RETIRED counts them); the stack painting functions are left out of the log with -dfilter.
    """
    from elftools.elf.elffile import ELFFile

    with open(elf_path, "rb") as f:
        symtab = ELFFile(f).get_section_by_name(".symtab")
        sym = {s.name: (s["st_value"] & ~1, s["st_size"]) for s in symtab.iter_symbols() if s.name}
    quiet = patched_elf(elf_path, tmp / f"{target}_quiet.elf", 1, 0)
    lo = min(sym["fw_stack_paint"][0], sym["fw_stack_used"][0])
    hi = max(a + n for a, n in (sym["fw_stack_paint"], sym["fw_stack_used"]))
    log = tmp / f"{target}_exec.log"
    r = subprocess.run(["qemu-system-arm", "-M", TARGETS[target][2], "-nographic", "-semihosting-config",
                        "enable=on,target=native", "-singlestep", "-d", "exec,nochain", "-D", str(log),
                        "-dfilter", f"0x0..{lo:#x},{hi:#x}..0xffffffff", "-kernel", str(quiet)],
                       capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    if r.returncode != 0:
        sys.exit(f"arm_costs: {target}: traced qemu run exited {r.returncode}: {r.stderr[-2000:]}")
    begin, end = sym["slip_marker_begin"][0], sym["slip_marker_end"][0]
    begin_end = begin + sym["slip_marker_begin"][1]
    pat = re.compile(rb"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/")
    steps, n, on = [], 0, False
    with open(log, "rb") as f:
        for line in f:
            m = pat.match(line)
            if not m:
                continue
            pc = int(m.group(1), 16)
            if pc == begin:
                on, n = True, 0
            elif pc == end and on:
                steps.append(n)
                on = False
            elif on and not (begin <= pc < begin_end):
                n += 1
    log.unlink()
    if len(steps) != steps_per_estimator * len(ESTIMATORS):
        sys.exit(f"arm_costs: {target}: {len(steps)} marker pairs in the trace, expected "
                 f"{steps_per_estimator} per estimator")
    # main.c runs the estimators one after the other, in ESTIMATORS order
    return {est: steps[i * steps_per_estimator:(i + 1) * steps_per_estimator] for i, est in enumerate(ESTIMATORS)}


# -- unicorn: instructions per step --------------------------------------------------------------------
def count_instructions(target: str, elf_path: Path) -> dict:
    """{estimator: [instructions of each step]} from emulating the ELF with unicorn."""
    from elftools.elf.elffile import ELFFile
    from unicorn import UC_ARCH_ARM, UC_HOOK_CODE, UC_MODE_MCLASS, UC_MODE_THUMB, Uc
    from unicorn import arm_const

    with open(elf_path, "rb") as f:
        elf = ELFFile(f)
        syms = {s.name: s["st_value"] for s in elf.get_section_by_name(".symtab").iter_symbols() if s.name}
        loads = [(seg["p_paddr"], seg["p_vaddr"], seg.data()) for seg in elf.iter_segments()
                 if seg["p_type"] == "PT_LOAD" and seg["p_filesz"]]
        size_of = {s.name: s["st_size"] for s in elf.get_section_by_name(".symtab").iter_symbols() if s.name}
        funcs = sorted((s["st_value"] & ~1, s["st_size"], s.name) for s in elf.get_section_by_name(".symtab").iter_symbols()
                       if s["st_info"]["type"] == "STT_FUNC" and s["st_size"] > 0)
    starts = [f[0] for f in funcs]

    uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS)
    uc.ctl_set_cpu_model(getattr(arm_const, TARGETS[target][3]))
    uc.mem_map(0x00000000, 4 << 20)  # ZBT SSRAM1 ("flash"), as mps2.ld
    uc.mem_map(0x20000000, 4 << 20)  # SSRAM2/3
    uc.mem_map(0xE0000000, 1 << 20)  # system control space (CPACR, CCR, SHCSR writes of the startup)
    for paddr, _, data in loads:
        uc.mem_write(paddr, data)

    def lma(vaddr: int) -> int:  # initial value of a .data variable: its load address
        for paddr, v, data in loads:
            if v <= vaddr < v + len(data):
                return paddr + vaddr - v
        raise KeyError(hex(vaddr))

    uc.mem_write(lma(syms["fw_options"]), (1).to_bytes(4, "little") + (0).to_bytes(4, "little"))  # quiet, all steps

    begin, end, exit_ = (syms[n] & ~1 for n in ("slip_marker_begin", "slip_marker_end", "fw_exit"))
    begin_size = size_of["slip_marker_begin"]
    tag_addr = syms["fw_marker_tag"]
    st = {"event": None, "skip": None, "n": 0, "by": {}}

    def on_event(uc, addr, size, _):
        if st["skip"] == addr:  # resuming at the instruction we stopped on
            st["skip"] = None
            return
        st["event"] = addr
        uc.emu_stop()

    def on_insn(uc, addr, size, _):
        if not (begin <= addr < begin + begin_size):
            st["n"] += 1
            i = bisect.bisect_right(starts, addr) - 1
            name = funcs[i][2] if i >= 0 and addr < funcs[i][0] + funcs[i][1] else "?"
            st["by"][name] = st["by"].get(name, 0) + 1

    for a in (begin, end, exit_):
        uc.hook_add(UC_HOOK_CODE, on_event, begin=a, end=a)
    counts: dict[str, list[int]] = {e: [] for e in ESTIMATORS}
    by_function: dict[str, dict[str, int]] = {e: {} for e in ESTIMATORS}
    sp = int.from_bytes(uc.mem_read(0, 4), "little")
    pc = int.from_bytes(uc.mem_read(4, 4), "little")
    uc.reg_write(arm_const.UC_ARM_REG_SP, sp)
    counter = None
    while True:
        st["event"] = None
        uc.emu_start(pc | 1, 0xFFFFFFFF)
        pc = uc.reg_read(arm_const.UC_ARM_REG_PC)
        ev = st["event"]
        if ev is None:
            sys.exit(f"arm_costs: {target}: emulation stopped at {pc:#x} without reaching fw_exit")
        st["skip"] = pc
        if ev == exit_:
            rc = uc.reg_read(arm_const.UC_ARM_REG_R0)
            if rc != 0:
                sys.exit(f"arm_costs: {target}: the firmware exited {rc} under unicorn")
            break
        if ev == begin:
            st["n"] = 0
            st["by"] = {}
            counter = uc.hook_add(UC_HOOK_CODE, on_insn, begin=0, end=(4 << 20) - 1)
            uc.ctl_remove_cache(0, 4 << 20)
        elif ev == end:
            uc.hook_del(counter)
            uc.ctl_remove_cache(0, 4 << 20)
            tag = int.from_bytes(uc.mem_read(tag_addr, 4), "little")
            counts[ESTIMATORS[tag]].append(st["n"])
            if len(counts[ESTIMATORS[tag]]) > 1:  # steady state: every step but the first
                acc = by_function[ESTIMATORS[tag]]
                for name, n in st["by"].items():
                    acc[name] = acc.get(name, 0) + n
    for est in ESTIMATORS:
        steps = max(len(counts[est]) - 1, 1)
        by_function[est] = {k: v / steps for k, v in by_function[est].items()}
    counts["by_function"] = by_function
    return counts


# -- sizes ---------------------------------------------------------------------------------------------
def object_sizes(folder: Path) -> dict[str, tuple[int, int, int]]:
    """{object basename: (text incl. rodata, data, bss)} of the runtime and generated objects."""
    objs = sorted(folder.glob("slipest_runtime/**/*.obj"))
    out = sh(["arm-none-eabi-size", *objs]).stdout.splitlines()[1:]
    res = {}
    for line in out:
        f = line.split()
        res[Path(f[5]).name] = (int(f[0]), int(f[1]), int(f[2]))
    return res


def library_members(folder: Path, roots: set[str]) -> dict[str, tuple[int, int, int]]:
    """newlib members the link map says were included for @p roots (transitively): {member: sizes}."""
    text = (folder / "fw.map").read_text()
    head = text.split("Discarded input sections")[0].split("Memory Configuration")[0]
    pairs = re.findall(r"^(\S+\.a\((\S+?)\))\n\s+(\S+)", head, flags=re.M)
    need, keep, changed = set(roots), {}, True
    while changed:
        changed = False
        for full, member, by in pairs:
            by_name = re.sub(r".*\((.*)\)$", r"\1", by)
            by_name = Path(by_name).name
            if by_name in need and member not in need:
                need.add(member)
                keep[member] = full.split("(")[0]
                changed = True
    sizes = {}
    for member, archive in keep.items():
        if not archive.endswith(("libm.a", "libc.a", "libgcc.a", "librdimon.a")):
            continue
        r = sh(["arm-none-eabi-size", archive]).stdout
        for line in r.splitlines():
            f = line.split()
            if len(f) >= 6 and f[5] == member:
                sizes[member] = (int(f[0]), int(f[1]), int(f[2]))
                break
    return sizes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Cortex-M cost of the slipest estimators (unicorn, qemu, size)")
    ap.add_argument("--build", type=Path, default=ROOT / "build" / "arm-costs", help="build folder")
    ap.add_argument("--no-build", action="store_true", help="use the firmware already built in --build")
    a = ap.parse_args(argv)

    ensure_toolchain()
    results = {}
    for target, (_, prec, _, _) in TARGETS.items():
        folder = a.build / target
        if not a.no_build:
            build(target, folder)
        elf = folder / "fw.elf"
        q = run_qemu(target, elf)
        with tempfile.TemporaryDirectory() as tmp:
            qcounts = count_qemu(target, elf, q["steps"], Path(tmp))
        try:
            counts = count_instructions(target, elf)
        except Exception as e:  # unicorn 2.1.4: its M-profile core has no double-precision VFP
            counts = {est: None for est in ESTIMATORS}
            counts["by_function"] = None
            print(f"arm_costs: {target}: no unicorn cross-check, unicorn failed: {e}", file=sys.stderr)
        objs = object_sizes(folder)
        s = "f" if prec == "float" else "d"
        own = {"ekf": [f"slip_{MODEL}_ekf_{s}.c.obj", "kalman.c.obj"],
               "smo": [f"slip_{MODEL}_smo_{s}.c.obj", "smo.c.obj", "lowpass.c.obj"]}
        # slip_math_f: the float build's sin/cos/atan2... (generated/slip_math_f.c), shared by both
        shared = ["status.c.obj", "models.c.obj", "slip_models.c.obj", f"slip_{MODEL}_model_{s}.c.obj",
                  "slip_math_f.c.obj"]
        dragged = [o for o in objs if re.match(rf"slip_{MODEL}_(ukf|mhe)_{s}\.c\.obj", o)]
        libs = library_members(folder, set(own["ekf"] + own["smo"] + shared))
        results[target] = dict(elf=elf, prec=prec, q=q, qcounts=qcounts, counts=counts, objs=objs, own=own, shared=shared, libs=libs,
                               dragged=dragged)

    def flash(objs, names):
        return sum(objs[n][0] + objs[n][1] for n in names if n in objs)

    print("## Cortex-M cost of the slipest estimators (skid_steer, 2 s p001_gradual_cornering, 100 steps)\n")
    print("Instructions per step: executed instructions between the step markers of fw.elf, from qemu's")
    print("one-instruction-per-block exec trace (first step / median / max of the other steps); unicorn 2.1.4")
    print("on the same ELF as a cross-check (median; it does not report condition-failed IT-block instructions).")
    print("Flash: arm-none-eabi-size (text + rodata + data) of the objects; RAM: sizeof and the painted stack.\n")
    print("| target | estimator | instructions/step: first / median / max | unicorn median | flash own objects (B) "
          "| struct + out (B) | stack of one step (B) |")
    print("|---|---|---|---|---|---|---|")
    for target, r in results.items():
        for est in ESTIMATORS:
            qc = r["qcounts"][est]
            c = r["counts"][est]
            sz = r["q"]["sizeof"]
            ram = sz[f"slip_{est}_t"] + sz[f"slip_{est}_out_t"]
            ins = f"{qc[0]:,} / {int(statistics.median(qc[1:])):,} / {max(qc[1:]):,}"
            uc = f"{int(statistics.median(c[1:])):,}" if c else "n/a (no double VFP)"
            print(f"| {target} {r['prec']} | {est} | {ins} | {uc} "
                  f"| {flash(r['objs'], r['own'][est]):,} | {ram:,} | {r['q']['stack'][est]:,} |")
    print()
    for target, r in results.items():
        shared_b = flash(r["objs"], r["shared"])
        libs_b = sum(t + d for t, d, _ in r["libs"].values())
        drag_b = flash(r["objs"], r["dragged"])
        elf_text, elf_data, elf_bss = (int(v) for v in sh(["arm-none-eabi-size", r["elf"]]).stdout.splitlines()[1].split()[:3])
        print(f"{target} {r['prec']}: shared runtime objects (status, models, descriptor, float math) {shared_b:,} B; newlib "
              f"members for the EKF/SMO objects {libs_b:,} B ({len(r['libs'])} members, largest: "
              f"{', '.join(f'{n} {t + d:,}' for n, (t, d, _) in sorted(r['libs'].items(), key=lambda kv: -kv[1][0])[:5])}); "
              f"other generated estimators compiled in {drag_b:,} B (SLIPEST_ESTIMATORS); the whole example fw.elf "
              f"(with newlib's printf and the scenario data) text {elf_text:,} B, data {elf_data:,} B, bss {elf_bss:,} B.")
    print()

    for target, r in results.items():
        parts = ", ".join(f"{n} {r['objs'][n][0] + r['objs'][n][1]:,}" for est in ESTIMATORS for n in r["own"][est]
                          if n in r["objs"])
        print(f"{target} {r['prec']} objects (B, text + rodata + data): {parts}")
    print()
    for target, r in results.items():
        bf = r["counts"]["by_function"]
        if not bf:
            continue
        for est in ESTIMATORS:
            top = sorted(bf[est].items(), key=lambda kv: -kv[1])
            total = sum(bf[est].values())
            shown = ", ".join(f"{name} {n:,.0f}" for name, n in top[:8])
            print(f"{target} {est}: unicorn instructions of a steady-state step by function (mean of steps 2..100, "
                  f"total {total:,.0f}): {shown}")
    print()

    r = results["m4f"]
    c, sz, objs = r["qcounts"], r["q"]["sizeof"], r["objs"]
    ekf_smo_flash = (flash(objs, r["own"]["ekf"] + r["own"]["smo"] + r["shared"])
                     + sum(t + d for t, d, _ in r["libs"].values()))
    ekf_ram = sz["slip_ekf_t"] + sz["slip_ekf_out_t"] + r["q"]["stack"]["ekf"]
    rows = [
        ("EKF instructions per step (max over the steps)", max(c["ekf"]), 3000),
        ("SMO instructions per step (max over steps 2..100)", max(c["smo"][1:]), 300),
        ("SMO first step (also designs the low-pass filter for dt: double, software on the M4F)", c["smo"][0], 300),
        ("MHE N=10 instructions per step", None, 200000),
        ("EKF + SMO code: own objects + shared runtime + newlib members (B)", ekf_smo_flash, 16 * 1024),
        ("EKF RAM: slip_ekf_t (state + scratch) + slip_ekf_out_t + stack of one step (B)", ekf_ram, 2 * 1024),
        ("MHE N=10 RAM (B)", None, 32 * 1024),
    ]
    print("### Budgets: Cortex-M4F, float build, skid_steer\n")
    print("| quantity | measured | budget | verdict |")
    print("|---|---|---|---|")
    for name, val, budget in rows:
        if val is None:
            print(f"| {name} | not measured (no MHE in the C runtime yet) | {budget:,} | - |")
        else:
            print(f"| {name} | {val:,} | {budget:,} | {'PASS' if val <= budget else 'OVER'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
