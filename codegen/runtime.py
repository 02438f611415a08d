"""Build the C runtime (runtime_c/) for Python: its shared library (``slipest.c``) and its tools.

One CMake build folder per precision and generated folder, configured on first use and built
incrementally afterwards: under ``build/`` of a repository checkout; for an installed slipest (a
wheel carries runtime_c/ and generated/ beside this package) under the user's cache folder
(``$XDG_CACHE_HOME/slipest``, default ``~/.cache/slipest``), never in site-packages::

    from slipest.codegen import runtime
    folder = runtime.build("double")                     # build/runtime_c-double-generated-<hash>
    so, cdef = runtime.shared_library("double")          # libslipest_runtime.so, slipest_cdef.h
    exe = runtime.tool("slip_replay", "double")          # the command-line tools

``slipest.c`` loads the shared library in-process; the tools (``slip_replay``, ``slip_bench``) are the
user's command-line programs and the C benchmark.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

from slipest.models import estimators
from slipest.models.health import HealthOptions
from slipest.models.mhe import MHEOptions

#: The repository checkout, or the installed ``slipest`` package folder (which holds runtime_c/ and
#: generated/ as package data).
REPO = Path(__file__).resolve().parents[1]
RUNTIME_DIR = REPO / "runtime_c"
GENERATED_DIR = REPO / "generated"

PRECISIONS = ("double", "float")
#: File each build target makes (a target not listed makes a file of its own name).
ARTIFACTS = {"slipest_runtime_shared": "libslipest_runtime.so"}
#: Compiler flags of the builds made here (the tests' and benchmarks' -O2).
RELEASE_FLAGS = "-O2 -DNDEBUG"


class RuntimeBuildError(RuntimeError):
    """The C runtime could not be built (no cmake/compiler, or a build error): one-line summary."""


def generated_estimators(generated: Path | str | None = None) -> tuple[str, ...]:
    """Estimators with generated C (double) for some model in ``generated`` (default generated/): every
    one by default (``mhe_rti`` is the MHE's C in another mode)."""
    folder = Path(generated or GENERATED_DIR)
    unit = {"mhe_rti": "mhe"}
    return tuple(e for e in estimators.NAMES if any(folder.glob(f"slip_*_{unit.get(e, e)}_d.c")))


#: Estimators the C runtime runs with the default generated folder (generated/).
C_ESTIMATORS = generated_estimators()


def build_root() -> Path:
    """build/ of a repository checkout; for an installed slipest the user's cache folder."""
    if (REPO / "pyproject.toml").is_file():
        return REPO / "build"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "slipest"


def build_folder(precision: str, generated: Path | str | None = None) -> Path:
    """The cached build of ``precision`` for the generated folder: <build root>/runtime_c-<precision>-<folder
    name>-<hash of its absolute path>."""
    gen = Path(generated or GENERATED_DIR).resolve()
    key = hashlib.sha256(str(gen).encode()).hexdigest()[:8]
    return build_root() / f"runtime_c-{precision}-{gen.name}-{key}"


def build(precision: str = "double", generated: Path | str | None = None, targets=("slipest_runtime_shared",),
          build_dir: Path | str | None = None, log=None) -> Path:
    """Configure (first use) and build ``targets`` of runtime_c for ``precision`` and the generated folder
    (default generated/); returns the build folder (default :func:`build_folder`). An existing
    ``build_dir`` configured for another precision or folder is refused; one configured without the
    shared library is reconfigured with it."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be double or float, got {precision!r}")
    gen = Path(generated or GENERATED_DIR).resolve()
    if not (RUNTIME_DIR / "CMakeLists.txt").is_file():
        raise RuntimeBuildError(f"{RUNTIME_DIR}: no runtime_c sources (reinstall slipest from a wheel, which carries "
                                "them, or use a repository checkout)")
    if not (gen / "slip_model_types.h").is_file():
        raise RuntimeBuildError(f"{gen}: not a generated folder (no slip_model_types.h; run: slipest codegen --out DIR)")
    cc = os.environ.get("CC", "cc")
    for tool, what in (("cmake", "cmake"), (cc, f"a C compiler ({cc})")):
        if shutil.which(tool) is None:
            raise RuntimeBuildError(f"{tool} not found: the C runtime needs cmake and a C compiler; install {what}")
    folder = Path(build_dir) if build_dir is not None else build_folder(precision, gen)
    folder.mkdir(parents=True, exist_ok=True)
    with _locked(folder):
        cache = _cache_values(folder)
        if cache:
            for var, want in (("SLIPEST_PRECISION", precision), ("SLIPEST_GENERATED_DIR", str(gen))):
                if cache.get(var) != want:
                    raise RuntimeBuildError(f"{folder}: configured with {var}={cache.get(var)}, not {want}")
        if not cache or not all((folder / ARTIFACTS.get(t, t)).exists() for t in targets):
            # sys.stderr looked up now, not at import: a test runner swaps it (and closes the old one)
            print(f"building the C runtime ({precision}) in {folder} ...", file=log or sys.stderr, flush=True)
        if cache.get("SLIPEST_BUILD_SHARED") == "ON" and _up_to_date(folder, targets, gen):
            return folder
        if cache.get("SLIPEST_BUILD_SHARED") != "ON":
            _run(["cmake", "-S", RUNTIME_DIR, "-B", folder, "-DCMAKE_BUILD_TYPE=Release",
                  f"-DCMAKE_C_FLAGS_RELEASE={RELEASE_FLAGS}", f"-DSLIPEST_PRECISION={precision}",
                  f"-DSLIPEST_GENERATED_DIR={gen}", "-DSLIPEST_BUILD_TESTS=OFF", "-DSLIPEST_BUILD_SHARED=ON"]
                 if not cache else ["cmake", "-B", folder, "-DSLIPEST_BUILD_SHARED=ON"], "configure")
        _run(["cmake", "--build", folder, "-j", str(os.cpu_count() or 2), "--target", *targets], "build")
        for t in targets:
            (folder / f".slipest-built-{t}").touch()
    return folder


def shared_library(precision: str = "double", generated: Path | str | None = None,
                   build_dir: Path | str | None = None, log=None) -> tuple[Path, Path]:
    """(libslipest_runtime.so, slipest_cdef.h: its declarations for cffi), built as :func:`build` does."""
    folder = build(precision, generated, ("slipest_runtime_shared",), build_dir, log)
    return folder / "libslipest_runtime.so", folder / "slipest_cdef.h"


def tool(name: str, precision: str = "double", generated: Path | str | None = None,
         build_dir: Path | str | None = None, log=None) -> Path:
    """Path of a runtime tool (``slip_replay``, ``slip_bench``), built as :func:`build` does."""
    if name not in ("slip_replay", "slip_bench"):
        raise ValueError(f"unknown runtime tool {name!r} (slip_replay, slip_bench)")
    return build(precision, generated, (name,), build_dir, log) / name


def _up_to_date(folder: Path, targets, gen: Path) -> bool:
    """True if every target was built (by :func:`build`) after the last change of anything it is built
    from: runtime_c/, the generated folder, the build's cache. Checking this here instead of asking
    CMake saves ~0.3 s per process that loads the library."""
    stamps = [folder / f".slipest-built-{t}" for t in targets]
    if not all(s.exists() and (folder / ARTIFACTS.get(t, t)).exists() for s, t in zip(stamps, targets)):
        return False
    built = min(s.stat().st_mtime for s in stamps)
    inputs = [RUNTIME_DIR, gen, folder / "CMakeCache.txt", *RUNTIME_DIR.rglob("*"), *gen.iterdir()]
    return all(p.stat().st_mtime < built for p in inputs)


def _cache_values(folder: Path) -> dict[str, str]:
    """The CMakeCache.txt entries of a build folder ({} if not configured)."""
    path = folder / "CMakeCache.txt"
    if not path.is_file():
        return {}
    out = {}
    for line in path.read_text(errors="replace").splitlines():
        key, sep, value = line.partition("=")
        if sep and not line.startswith(("#", "//")):
            out[key.split(":", 1)[0]] = value
    return out


@contextlib.contextmanager
def _locked(folder: Path):
    """One build of a folder at a time (two processes using the same cached build)."""
    with open(folder / ".slipest-build.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _run(cmd, what):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if p.returncode != 0:
        lines = (p.stderr.strip() or p.stdout.strip()).splitlines()
        errors = [ln for ln in lines if "error" in ln.lower()] or lines[-1:] or ["(no output)"]
        raise RuntimeBuildError(f"C runtime {what} failed: {errors[0].strip()} (command: {' '.join(map(str, cmd))})")


def slip_replay_args(est) -> list[str]:
    """The ``slip_replay`` options that reproduce a Python runner's run from its CSV: the model's
    structure hash and parameters, then the tuning (EKF, UKF, MHE), the SMO's gains and filter, the
    MHE's loop settings. ``slipest compare`` prints them beside its CSVs; the tests replay with them."""
    def join(v):
        return ",".join(repr(float(x)) for x in v)

    m = est.model
    args = ["--model", m.name, "--estimator", "mhe" if est.name == "mhe_rti" else est.name, "--spec-hash", m.spec_hash]
    if m.n_p:
        args += ["--params", join(m.p)]
    if est.name == "smo":  # its innovation gate's R and P0 (no process noise)
        args += ["--r", join(est.tuning.r), "--p0-diag", join(est.tuning.p0.diagonal())]
    if est.name in ("ekf", "ukf", "mhe", "mhe_rti"):
        args += ["--q", join(est.tuning.q), "--r", join(est.tuning.r), "--p0-diag", join(est.tuning.p0.diagonal())]
    if est.name == "smo":
        args += ["--gains", join(est.gains_vector), "--cutoff", repr(float(est.cutoff_hz)), "--filter",
                 est.filter_method]
    elif est.name in ("mhe", "mhe_rti"):
        # --tol only when not the default: a float slip_replay then runs at its own (MHEOptions.float_tol)
        tol = [] if est.tol == MHEOptions().tol else ["--tol", repr(est.tol)]
        args += ["--horizon", str(est.N), "--max-iter", str(est.max_iter), *tol, "--n-ls",
                 str(est.n_ls), "--q-floor", repr(est.q_floor),
                 "--est-factor", "off" if est.est_factor is None else repr(est.est_factor)]
        if est.options.rti:
            args += ["--rti"]
    elif est.name not in ("ekf", "ukf"):
        raise ValueError(f"slip_replay runs ekf, ukf, smo and mhe, not {est.name!r}")
    return args + _health_replay_args(est.health.options)


def _health_replay_args(options) -> list[str]:
    """slip_replay's health options where ``options`` differs from HealthOptions() (slip_replay's
    defaults are the descriptor's health_defaults, written from HealthOptions())."""
    default, args = HealthOptions(), []
    for flag, name in (("--gate-probability", "gate_probability"), ("--divergence-probability", "divergence_probability"),
                       ("--reopen-after", "reopen_after"), ("--divergence-window", "divergence_window"),
                       ("--start-reopen", "start_reopen_s")):
        v = getattr(options, name)
        if v != getattr(default, name):
            args += [flag, "inf" if v == float("inf") else repr(v)]
    return args
