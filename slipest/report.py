"""What the report commands (`slipest compare`, `slipest estimate`) share: the output folder written
whole or not at all, markdown tables and number formats, the progress line, the figures' line styles.
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path

import numpy as np

from slipest.codegen.files import fsync_tree, new_temp_dir, recover_killed_runs, replace_dir

#: How each estimator is drawn in the figures: colour, line style and width, and draw order
#: (``zorder``): the widest, palest line (the MHE's) at the bottom and the thin dotted EKF on top, so
#: that estimators that agree (EKF, UKF and MHE often do to the line width) all stay visible.
STYLES = {
    "mhe": {"color": "tab:red", "ls": "-", "lw": 3.2, "alpha": 0.45, "zorder": 3},
    "smo": {"color": "tab:green", "ls": "-.", "lw": 1.4, "alpha": 1.0, "zorder": 4},
    "ukf": {"color": "tab:orange", "ls": "--", "lw": 1.7, "alpha": 1.0, "zorder": 5},
    "ekf": {"color": "tab:blue", "ls": ":", "lw": 1.8, "alpha": 1.0, "zorder": 6},
    "mhe_rti": {"color": "tab:purple", "ls": "-", "lw": 1.2, "alpha": 0.9, "zorder": 4.5},
}
#: Line style of each estimator in the figures.
LINE_STYLES = {e: s["ls"] for e, s in STYLES.items()}
#: The covariance a run's ``info`` carries per step (its diagonal), for the +-2 sigma bands: the filters'
#: own, the MHE's arrival covariance (the filtered covariance N steps back: wider than its window's).
SIGMA_KEYS = {"ekf": "P_diag", "ukf": "P_diag", "mhe": "P_bar_diag", "mhe_rti": "P_bar_diag"}


class Progress:
    """One line per (scenario or log, estimator) on stderr, updated in place on a terminal, with the
    overall count of those jobs, the time so far and an estimate of the time left.

    The estimate is per estimator: a job of an estimator already timed (on an earlier scenario, or
    its share done so far) is expected to take that long again, so an MHE late in the list is counted
    at the MHE's pace, not at the average job's. ``plan`` names the estimator of every job in order
    (``start`` then takes its jobs in that order); without it every job counts the same."""

    def __init__(self, stream=sys.stderr, total: int = 0, clock=time.monotonic, plan: list[str] | None = None):
        self.stream = stream
        self.tty = stream.isatty()
        self.label = ""
        self.last = -1
        self.plan = list(plan) if plan is not None else None
        self.total = len(self.plan) if self.plan is not None else total
        self.job = 0
        self.clock = clock
        self.t0 = None
        self.job_t0 = None
        self.took: dict[str, list[float]] = {}  # estimator -> seconds of its finished jobs

    def start(self, label: str):
        now = self.clock()
        if self.t0 is None:
            self.t0 = now
        elif self.job_t0 is not None:
            self.took.setdefault(self._kind(self.job), []).append(now - self.job_t0)
        self.job += 1
        self.job_t0 = now
        self.label, self.last = label, -1
        self(0, 1)

    def _kind(self, job: int) -> str:
        return self.plan[job - 1] if self.plan is not None and 0 < job <= len(self.plan) else ""

    def __call__(self, k: int, n: int):
        pct = int(100 * k / max(n, 1))
        step = 1 if self.tty else 25
        if pct // step != self.last // step or pct == 100:
            if pct != self.last:
                end = "\r" if self.tty and pct < 100 else "\n"
                self.stream.write(f"  {self.counter()}{self.label:<40s} {pct:3d}%{self.eta(k / max(n, 1))}{end}")
                self.stream.flush()
            self.last = pct

    def counter(self) -> str:
        if self.total <= 1:
            return ""
        w = len(str(self.total))
        return f"[{self.job:{w}d}/{self.total}] "

    def eta(self, frac_of_job: float) -> str:
        """", 0:12 elapsed, about 0:40 left" over all the jobs (nothing before 1 s or without a total)."""
        if self.total <= 1 or self.t0 is None:
            return ""
        now = self.clock()
        elapsed, in_job = now - self.t0, now - self.job_t0
        frac = min(max(frac_of_job, 0.0), 1.0)
        if elapsed < 1.0 or (self.job - 1 + frac) <= 0 or (self.job >= self.total and frac >= 1):
            return f"  {_mmss(elapsed)} elapsed"
        # What each estimator's job takes: its finished jobs' mean, else its current pace, else the
        # mean of all jobs so far.
        took = {kind: sum(v) / len(v) for kind, v in self.took.items()}
        kind = self._kind(self.job)
        current = in_job / frac if frac > 0 else took.get(kind)
        average = elapsed / (self.job - 1 + frac)
        if current is not None and kind not in took:
            took[kind] = current
        left = (current if current is not None else average) * (1 - frac)
        left += sum(took.get(self._kind(j), average) for j in range(self.job + 1, self.total + 1))
        return f"  {_mmss(elapsed)} elapsed, about {_mmss(left)} left"


def _mmss(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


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
    for up in out.parents:  # a file where a folder of the path must be: said now, not after the run
        if up.exists():
            if not up.is_dir():
                raise ValueError(f"{up}: a file is in the way: a folder is needed there (choose another --out "
                                 "or remove the file)")
            break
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


# -- figures ----------------------------------------------------------------------------------------

def intervals(t: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    """(start, width) of each run of flagged samples; sample k covers (t[k-1], t[k]] (sample 0: a point)."""
    out = []
    k, K = 0, len(t)
    while k < K:
        if flags[k]:
            j = k
            while j + 1 < K and flags[j + 1]:
                j += 1
            a = t[k - 1] if k > 0 else t[0]
            out.append((float(a), float(t[j] - a)))
            k = j + 1
        else:
            k += 1
    return out


def write_slip_figure(path, t, slips, runs: dict, title: str, subtitle: str = "", xlabel: str = "time (s)",
                      truth: dict | None = None, reference: dict | None = None, unscored: dict | None = None,
                      mask: np.ndarray | None = None):
    """The figure of ``compare`` and ``estimate``: one panel per slip, then the NIS panel.

    ``slips``: (name, state index) of each slip panel; ``runs``: name -> (x (K, nx), status (K,), info
    with one row per step 1..K-1); ``truth`` / ``reference``: state index -> (K,) values (a line / dots);
    ``unscored``: state index -> (K,) True where that slip is not scored (shaded grey); ``mask``: (K, nz)
    the measurements present per sample, the NIS's degrees of freedom. Per slip panel: every run's line
    (:data:`STYLES`) and +-2 sigma bands of the runs with a covariance (:data:`SIGMA_KEYS`); then a
    "held" panel, a row per run where it held a slip (dark: stopped; pale: unobservable by design). NIS
    panel: each filter's normalised innovation squared and the 95 % band of the chi-square distribution
    with as many degrees of freedom as measurements present (a consistent filter has ~95 % inside).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    from scipy.stats import chi2

    from slipest.models.estimator import Status

    names = [e for e in STYLES if e in runs] + [e for e in runs if e not in STYLES]
    nis_runs = [e for e in names if "nis" in runs[e][2] and mask is not None]
    heights = [2.5] * len(slips) + [0.25 * len(names) + 0.35] + ([2.2] if nis_runs else [])
    fig, axes = plt.subplots(len(heights), 1, figsize=(10, sum(heights) + 1.2), sharex=True, squeeze=False,
                             layout="constrained", gridspec_kw={"height_ratios": heights})
    axes = axes[:, 0]
    ts = t[1:]
    colors = {}
    for ax, (slip, j) in zip(axes, slips):
        lo_hi = []
        if unscored is not None and np.any(unscored.get(j, False)):
            for a, w in intervals(t, unscored[j]):
                ax.axvspan(a, a + w, facecolor="none", edgecolor="0.6", hatch="//", zorder=0, lw=0)
        if truth is not None:
            ax.plot(t, truth[j], color="k", lw=0.9, zorder=8, label="truth")
            lo_hi.append(truth[j])
        if reference is not None and j in reference:
            ax.plot(t, reference[j], ".", color="0.35", ms=2, zorder=8, label="reference")
            lo_hi.append(reference[j])
        for e in names:
            x, status, info = runs[e]
            st = STYLES.get(e, {"color": None, "ls": "-", "lw": 1.2, "alpha": 1.0, "zorder": 4})
            line, = ax.plot(t, x[:, j], ls=st["ls"], lw=st["lw"], color=st["color"], alpha=st["alpha"],
                            zorder=st["zorder"], label=e.upper())
            colors[e] = line.get_color()
            lo_hi.append(x[1:, j])
            key = SIGMA_KEYS.get(e)
            if key in info and len(info[key]):
                sd = np.sqrt(np.asarray(info[key], dtype=float)[:, j])
                ax.fill_between(ts, x[1:, j] - 2 * sd, x[1:, j] + 2 * sd, color=colors[e], alpha=0.13, lw=0,
                                zorder=1)
        vals = np.concatenate([np.asarray(v, dtype=float).ravel() for v in lo_hi])
        vals = vals[np.isfinite(vals)]
        if vals.size:
            lo, hi = np.percentile(vals, [0.5, 99.5])
            pad = 0.15 * (hi - lo) + 0.02
            ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(f"{slip} (rad)" if slip in ("alpha", "delta") else f"{slip} (-)")
        ax.grid(alpha=0.3)
    # held: a row per run (the status bits are per step, for any of its slips)
    ax = axes[len(slips)]
    for i, e in enumerate(names):
        status = np.asarray(runs[e][1])
        for bit, alpha in ((Status.SLIP_HELD, 0.9), (Status.SLIP_UNOBSERVED, 0.35)):
            spans = intervals(t, (status & int(bit)) != 0)
            if spans:
                ax.broken_barh(spans, (i - 0.4, 0.8), color=colors.get(e, "0.4"), alpha=alpha, lw=0)
    ax.set_yticks(range(len(names)), [e.upper() for e in names], fontsize=7)
    ax.set_ylim(len(names) - 0.5, -0.5)
    ax.set_ylabel("held", fontsize=8)
    ax.grid(alpha=0.3, axis="x")
    if nis_runs:
        ax = axes[-1]
        dof = mask[1:].sum(axis=1)
        ok = dof > 0
        # the band of the last step with measurements carried over the steps without (a GNSS fix every
        # few encoder steps would otherwise cut it into slivers)
        last = np.maximum.accumulate(np.where(ok, np.arange(dof.size), 0))
        band_dof = np.maximum(dof[last], 1)
        ax.fill_between(ts, chi2.ppf(0.025, band_dof), chi2.ppf(0.975, band_dof), step="pre", color="0.8",
                        alpha=0.7, lw=0, zorder=0, label="chi-square 95 % band")
        lo, hi = chi2.ppf(0.025, np.maximum(dof, 1)), chi2.ppf(0.975, np.maximum(dof, 1))
        for e in nis_runs:
            nis = np.asarray(runs[e][2]["nis"], dtype=float)
            st = STYLES.get(e, {"color": None, "ls": "-", "lw": 1.0, "alpha": 1.0, "zorder": 4})
            inside = ok & (nis >= lo) & (nis <= hi)
            share = 100.0 * np.count_nonzero(inside) / max(np.count_nonzero(ok), 1)
            ax.plot(ts[ok], np.maximum(nis[ok], 1e-4), ls="-", lw=0.6, marker=".", ms=2, color=st["color"],
                    alpha=0.8 if st["alpha"] == 1.0 else st["alpha"], zorder=st["zorder"],
                    label=f"{e.upper()} NIS ({share:.0f} % in band)")
        ax.set_yscale("log")
        ax.set_ylabel("NIS")
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel(xlabel)
    handles, labels = axes[0].get_legend_handles_labels()
    handles += [Patch(facecolor="none", edgecolor="0.6", hatch="//", label="not scored"), Patch(color="0.4", alpha=0.9, label="held: stopped"),
                Patch(color="0.4", alpha=0.35, label="held: unobservable by design"),
                Patch(color="0.4", alpha=0.13, label="+-2 sigma (MHE: arrival)")]
    if unscored is None or not any(np.any(v) for v in unscored.values()):
        handles.pop(len(handles) - 4)
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 6), fontsize=8, frameon=False)
    import textwrap
    fig.suptitle(title + ("\n" + textwrap.fill(subtitle, 130) if subtitle else ""), fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)
