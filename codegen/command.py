"""``slipest codegen``: generate (or ``--check``) the C of models into a folder."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from .common import DEFAULT_OUT, estimators_option, regenerate_command
from .generator import compare_files, generate_files, parse_precisions, resolve_models, write_files
from .registry import (mhe_window_option, parse_estimators, parse_mhe_window, smo_profile_option, with_mhe_window,
                       with_smo_profile)


def run(model: str, precision: str = "both", out: str = DEFAULT_OUT, check: bool = False,
        estimators: str | None = None, mhe_window=None, stdout=None, smo_profile: str | None = None) -> int:
    """Generate or check; user errors raise ValueError (one line). Returns the exit code.
    ``mhe_window``: the MHE's window N (None: the Python MHE runner's default); ``smo_profile``: the
    SMO's profile (None: SMOOptions' default)."""
    stdout = stdout or sys.stdout
    precisions = parse_precisions(precision)
    ests = with_smo_profile(with_mhe_window(parse_estimators(estimators), parse_mhe_window(mhe_window)), smo_profile)
    targets = resolve_models(model)
    # estimators asked for by name must exist for every model; the default set and `all` skip with a note
    required = () if estimators in (None, "", "default", "all") else tuple(e.name for e in ests)
    notes: list[str] = []
    t0 = time.perf_counter()
    files = generate_files(targets, precisions, ests, required, notes)
    for note in notes:
        print(f"slipest codegen: {note}", file=stdout)
    out_dir = Path(out)
    names = ", ".join(t.name for t in targets)
    if check:
        differ, diff = compare_files(files, out_dir, targets)
        if not differ:
            print(f"slipest codegen --check: {out} is up to date ({len(files)} files, {names})", file=stdout)
            return 0
        stdout.write(diff)
        cmds = sorted({_command(t, precisions, out, model, targets, ests) for t in targets})
        print(f"\nslipest codegen --check: {len(differ)} file(s) in {out} differ from a fresh generation "
              f"({', '.join(differ[:8])}{', ...' if len(differ) > 8 else ''}).\nRegenerate with:\n  "
              + "\n  ".join(cmds), file=stdout)
        return 1
    written, removed = write_files(files, out_dir, targets)
    print(f"slipest codegen: {names} -> {out}: {len(written)} file(s) written, "
          f"{len(files) - len(written)} unchanged" + (f", {len(removed)} stale removed ({', '.join(removed)})"
                                                     if removed else "")
          + f" ({time.perf_counter() - t0:.1f} s)", file=stdout)
    return 0


def _command(target, precisions, out, model_arg, targets, ests) -> str:
    if len(targets) > 1:
        # One command for the whole selection, as the user wrote it.
        cmd = f"slipest codegen --model {model_arg}" + estimators_option(ests) + mhe_window_option(ests) + smo_profile_option(ests)
        if len(precisions) == 1:
            cmd += f" --precision {precisions[0]}"
        return cmd + (f" --out {out}" if out != DEFAULT_OUT else "")
    return regenerate_command(target, precisions, out if out != DEFAULT_OUT else None, ests)
