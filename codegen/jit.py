"""A CasADi Function compiled to C once (casadi's code generator, gcc -O1) and loaded back.

Used by `slipest tune` for the likelihood's chunk Functions (models/likelihood.py builds them and takes
this as its ``FitSpec.jit``; the math knows nothing of C). Compiled, the fold and its adjoint run about
10x faster than in CasADi's virtual machine.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import casadi as ca


def cache_dir() -> Path:
    """Where compiled Functions are kept: $SLIPEST_CACHE, else build/ of the repository this runs from,
    else the user's cache dir ($XDG_CACHE_HOME or ~/.cache)/slipest."""
    if os.environ.get("SLIPEST_CACHE"):
        return Path(os.environ["SLIPEST_CACHE"])
    repo = Path(__file__).resolve().parents[1]
    if (repo / "pyproject.toml").exists():
        return repo / "build"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "slipest"


_COMPILING = threading.Lock()


def compiled(f: ca.Function, folder: Path | None = None, log=sys.stderr) -> ca.Function:
    """``f`` as C compiled once and loaded (``casadi.external``); the library is kept under ``folder``
    (default ``cache_dir()/likelihood``) by a hash of ``f``, so later processes (and Dask workers) load it.
    Without a C compiler: ``f`` itself (said on ``log``)."""
    folder = Path(folder or cache_dir() / "likelihood")
    key = hashlib.sha256(f.serialize().encode()).hexdigest()[:16]
    so = folder / f"{f.name()}_{key}.so"
    with _COMPILING:  # Dask's threads of one process ask for the same Function at once: compile it once
        if not so.exists():
            cc = shutil.which("gcc") or shutil.which("cc")
            if cc is None:
                print(f"slipest: no C compiler: {f.name()} runs in CasADi's virtual machine (slower)", file=log)
                return f
            folder.mkdir(parents=True, exist_ok=True)
            # unique per writer (other processes: Dask workers), renamed into place whole
            tmp = f"tmp_{f.name()}_{os.getpid()}_{secrets.token_hex(4)}_{key}"
            print(f"slipest: compiling {f.name()} (once, into {folder})", file=log, flush=True)
            gen = ca.CodeGenerator(f"{tmp}.c", {"with_header": False})
            gen.add(f)
            gen.generate(str(folder) + os.sep)
            try:
                subprocess.run([cc, "-O1", "-shared", "-fPIC", "-o", str(folder / f"{tmp}.so"),
                                str(folder / f"{tmp}.c"), "-lm"], check=True, capture_output=True)
                os.replace(folder / f"{tmp}.so", so)
            finally:
                (folder / f"{tmp}.c").unlink(missing_ok=True)
    return ca.external(f.name(), str(so))
