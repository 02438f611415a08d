"""What the report commands (`slipest compare`, `slipest estimate`) share: the output folder written
whole or not at all, markdown tables and number formats, the progress line, the figures' line styles.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

from slipest.files import fsync_tree, new_temp_dir, recover_killed_runs, replace_dir

#: Line style of each estimator in the figures.
LINE_STYLES = {"ekf": "-.", "ukf": ":", "smo": "--", "mhe": "-"}


class Progress:
    """One line per (scenario or log, estimator) on stderr, updated in place on a terminal."""

    def __init__(self, stream=sys.stderr):
        self.stream = stream
        self.tty = stream.isatty()
        self.label = ""
        self.last = -1

    def start(self, label: str):
        self.label, self.last = label, -1
        self(0, 1)

    def __call__(self, k: int, n: int):
        pct = int(100 * k / max(n, 1))
        step = 1 if self.tty else 25
        if pct // step != self.last // step or pct == 100:
            if pct != self.last:
                end = "\r" if self.tty and pct < 100 else "\n"
                self.stream.write(f"  {self.label:<40s} {pct:3d}%{end}")
                self.stream.flush()
            self.last = pct


def one_line(text) -> str:
    """A message on one line: its lines joined with " / " (a dependency's error can carry a YAML or a
    message-definition dump), at most 1000 characters (the place of the problem comes first)."""
    parts = [ln.strip() for ln in str(text).splitlines() if ln.strip()]
    line = " / ".join(parts) or "(no message)"
    return line if len(line) <= 1000 else line[:997] + "..."


def fmt_pct(v):
    return "-" if v is None or not np.isfinite(v) else f"{v:.2f}"


def fmt_abs(v):
    return "-" if v is None or not np.isfinite(v) else f"{v:.4f}"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


class OutputError(ValueError):
    """The output could not be written (a full disk, no permission): one line, exit 2."""


#: Columns of :func:`health_cells` (slipest.models.health: the gate and the divergence test).
HEALTH_COLUMNS = ["gated steps", "gated channels", "reopened", "diverged"]


def health_cells(health: dict | None) -> list[str]:
    """A run's health counters (RunResult.health) as table cells; "-" for an estimator without a NIS."""
    if health is None:
        return ["-"] * len(HEALTH_COLUMNS)
    channels = ", ".join(f"{n} {v}" for n, v in health["gated_channels"].items() if v) or "none"
    return [str(health["gated_steps"]), channels, str(health["reopened"]), str(health["diverged_steps"])]


def check_out_dir(out: Path):
    """Refuse to replace a folder that is not an earlier report (checked before any long work).

    First puts back a report that a run killed in the middle of replacing it left aside
    (:func:`recover_killed_runs`), so the check sees what is really there."""
    recover_killed_runs(out.parent)
    if out.exists() and (not out.is_dir() or (not (out / "report.md").exists() and any(out.iterdir()))):
        raise ValueError(f"{out}: exists and is not a slipest report folder; choose another --out")


def write_outputs(out: Path, files: dict):
    """``files``: name -> writer(path). Everything goes to a temporary sibling folder, then moves into place.

    An existing report folder at ``out`` is replaced only once the new one is complete
    (:func:`replace_dir`); what killed runs left beside ``out`` is cleaned up first.
    """
    out = out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    check_out_dir(out)
    tmp = new_temp_dir(out.parent)
    try:
        for name, writer in files.items():
            try:
                writer(tmp / name)
            except OSError as e:
                raise OutputError(f"{out}: cannot write {name}: {e.strerror or e}; the folder was left as it "
                                  f"was") from None
        try:
            fsync_tree(tmp)      # a write error the filesystem reports late (a full disk) stops us here
            replace_dir(tmp, out)
        except OSError as e:
            raise OutputError(f"{out}: cannot write the report: {e.strerror or e}; the folder was left as it "
                              f"was") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
