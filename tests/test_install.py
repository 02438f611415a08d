"""slipest as a user installs it: the wheel built from this tree, installed with pip into a fresh venv
in a temporary folder outside the tree, and used from another folder: `slipest runtime-path`, codegen,
the C runtime's CMake build and ctest from the installed sources, the consumer example against
`cmake --install`, and `slipest estimate --backend c` building the runtime in the user's cache folder
(site-packages read-only).

The venv gets slipest from the wheel (pip, --no-deps) and its dependencies from this test's own
environment through a path entry (no download; the editable slipest there is not on that path: a
.pth line adds a folder, it does not process the .pth files inside it).
"""

from __future__ import annotations

import os
import shutil
import site
import stat
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LOG = ROOT / "examples" / "logs" / "start_stop_csv"

needs_tools = pytest.mark.skipif(not (shutil.which("cmake") and shutil.which(os.environ.get("CC", "cc"))),
                                 reason="cmake and a C compiler are needed")


def run(cmd, cwd, env=None, timeout=600):
    print(f"$ (cd {cwd}) {' '.join(map(str, cmd))}")  # pytest -s shows the commands
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"{' '.join(map(str, cmd))} exited {p.returncode}:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


def tracked(folder: str) -> set[str]:
    """Files of a folder of the tree (git's list; the folder's files without caches outside git)."""
    p = subprocess.run(["git", "-C", str(ROOT), "ls-files", folder], capture_output=True, text=True)
    if p.returncode == 0 and p.stdout.strip():
        return set(p.stdout.split())
    return {str(f.relative_to(ROOT)) for f in (ROOT / folder).rglob("*") if f.is_file() and "__pycache__" not in f.parts}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    dist = tmp_path_factory.mktemp("dist")
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", dist, ROOT], cwd=dist)
    (whl,) = dist.glob("slipest-*.whl")
    return whl


def test_the_wheel_carries_the_runtime_and_the_generated_c(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for folder in ("runtime_c", "generated"):
        missing = sorted(f for f in tracked(folder) if f"slipest/{f}" not in names)
        assert not missing, f"not in the wheel (add the folder to pyproject's packages/package-data): {missing[:10]}"
    assert "slipest/codegen/c/slip_math_f.c" in names and "slipest/models/ekf.py" in names


@needs_tools
def test_installed_outside_the_tree(wheel, tmp_path):
    venv, work, cache = tmp_path / "venv", tmp_path / "work", tmp_path / "cache"
    work.mkdir()
    run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    py = venv / "bin" / "python"
    purelib = Path(run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=work).stdout.strip())
    # this environment's dependencies (casadi, numpy, ...), not its slipest: a plain path entry
    deps = [p for p in site.getsitepackages() + [sysconfig.get_paths()["purelib"]] if Path(p).is_dir()]
    (purelib / "slipest_test_deps.pth").write_text("\n".join(dict.fromkeys(deps)) + "\n")
    run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index", "-q", wheel], cwd=work)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["XDG_CACHE_HOME"] = str(cache)
    slipest = venv / "bin" / "slipest"

    assert run([slipest, "--version"], work, env).stdout.startswith("slipest 0.1")
    runtime = Path(run([slipest, "runtime-path"], work, env).stdout.strip())
    assert runtime == purelib / "slipest" / "runtime_c" and (runtime / "CMakeLists.txt").is_file()
    assert not runtime.resolve().is_relative_to(ROOT)
    where = run([py, "-c", "import slipest.codegen.runtime as r; print(r.__file__)"], work, env).stdout.strip()
    assert Path(where).is_relative_to(purelib), where

    # codegen, then the runtime's CMake build and its C tests from the installed sources
    run([slipest, "codegen", "--model", "skid_steer", "--precision", "double", "--out", "gen"], work, env)
    run(["cmake", "-S", runtime, "-B", "build", "-DCMAKE_BUILD_TYPE=Release", f"-DSLIPEST_GENERATED_DIR={work / 'gen'}",
         "-DSLIPEST_MODELS=skid_steer"], work, env)
    run(["cmake", "--build", "build", "-j", str(os.cpu_count() or 2)], work, env)
    tests = run(["ctest", "--test-dir", "build", "--output-on-failure"], work, env)
    assert "tests passed" in tests.stdout
    run(["cmake", "--install", "build", "--prefix", "inst"], work, env)
    run(["cmake", "-S", runtime / "examples" / "consumer", "-B", "cbuild", f"-DCMAKE_PREFIX_PATH={work / 'inst'}"],
        work, env)
    run(["cmake", "--build", "cbuild"], work, env)
    assert "ekf after 100 steps" in run([work / "cbuild" / "consumer"], work, env).stdout

    # --backend c builds the runtime on first use, in the user's cache folder: site-packages read-only
    shutil.copytree(LOG, work / "log")
    package = purelib / "slipest"
    modes = {p: p.stat().st_mode for p in [package, *package.rglob("*")] if p.is_dir()}
    try:
        for p, m in modes.items():
            p.chmod(m & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
        est = run([slipest, "estimate", "log/run.csv", "--vehicle", "log/vehicle.toml", "--estimators", "ekf,smo",
                   "--backend", "c", "--out", "est"], work, env)
    finally:
        for p, m in modes.items():
            p.chmod(m)
    assert "building the C runtime" in est.stderr and str(cache / "slipest") in est.stderr
    assert any((cache / "slipest").glob("runtime_c-double-generated-*/libslipest_runtime.so"))
    assert not (package / "build").exists()
    report = (work / "est" / "report.md").read_text()
    assert "Backend" in report and (work / "est" / "estimates.csv").is_file()
