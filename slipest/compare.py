"""`slipest compare`: run the estimators on the papers' scenarios, print the papers' tables, write a report.

Everything is computed first and written into a temporary folder beside ``--out``; only when the
whole report is complete is it moved into place, so a failed run leaves no partial report.
"""

from __future__ import annotations

import dataclasses
import shlex
from pathlib import Path

import numpy as np

from slipest.models import estimators, metrics, scenarios, simulator
from slipest.models.estimator import RunResult, Status, Tuning, default_tuning
from slipest.models.status import UNINFORMED_REL
from slipest.report import (HEALTH_COLUMNS, Progress, fmt_abs, fmt_pct, health_cells, markdown_table,
                            write_slip_figure)


def build_estimator(name: str, scenario):
    """One estimator for one scenario: the model's default tuning with R from the scenario's sensors,
    the SMO with the scenario's gains."""
    model = scenario.model
    base = default_tuning(model)
    tuning = Tuning(base.process_std, tuple(float(s) for s in scenario.meas_std), base.init_std)
    options = {"gains": scenario.smo_gains or None} if name == "smo" else {}
    return estimators.make(name, model, tuning, **options)


def parse_list(text: str, known: tuple[str, ...], what: str) -> list[str]:
    if text == "all":
        return list(known)
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ValueError(f"no {what} given; known: {', '.join(known)}")
    for n in names:
        if n not in known:
            raise ValueError(f"unknown {what} {n!r}; known: {', '.join(known)} or all")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{what} {', '.join(twice)} given twice in {text!r}: name each {what} once")
    return names


@dataclasses.dataclass
class ScenarioResult:
    scenario: object
    runs: dict[str, RunResult]
    #: The runners (their settings: the report's slip_replay commands)
    estimators: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        self.defined = defined_samples(self.scenario)


def run_compare(scenario_names, estimator_names, noise: str, seed: int, progress: Progress | None = None,
                duration: float | None = None) -> list[ScenarioResult]:
    # Build every scenario first: a bad name/noise combination fails before any long work starts.
    built = [scenarios.make_scenario(n, noise=noise, seed=seed, duration=duration) for n in scenario_names]
    results = []
    for sc in built:
        runs, ests = {}, {}
        for est_name in estimator_names:
            ests[est_name] = est = build_estimator(est_name, sc)
            if progress:
                progress.start(f"{sc.name} / {est_name}")
            runs[est_name] = est.run(sc.t, sc.U, sc.Z, mask=sc.mask, progress=progress)
        results.append(ScenarioResult(sc, runs, ests))
    return results


# -- tables ---------------------------------------------------------------------------------------

def defined_samples(sc) -> np.ndarray:
    """(K, nx) True where the true state is defined: a stopped wheel's slip (0/0) is not scored.

    The estimators hold a slip while it is unobservable; scoring that held value against a
    conventional truth of 0 would rank the estimators by a convention, so those samples are left out
    of every RMSE (their count is in the report).
    """
    obs = sc.model.observable.map(len(sc.t))(sc.x_true.T, sc.U_true.T, sc.model.p).full().T
    return obs == 1


def scored(res: ScenarioResult, est: str, j: int):
    """(estimate, truth, mask) of state j restricted to the samples where the truth is defined."""
    keep = res.defined[:, j]
    return res.runs[est].x[keep, j], res.scenario.x_true[keep, j], keep


def paper000_tables(res: ScenarioResult) -> list[str]:
    """Paper 000 Tables 1-2: RMS error per slip range (relative % as the paper, and absolute).

    Rows are the ranges of the true longitudinal slip, for the slip and for the slip angle alike
    (paper 000 Table 2 groups both parameters by slip range).
    """
    sc = res.scenario
    model = sc.model
    group_by = sc.x_true[:, model.state_index(model.spec.slip_states[0])]
    out = []
    for slip in sc.reported_slips:
        j = model.state_index(slip)
        keep = res.defined[:, j]
        truth = sc.x_true[keep, j]
        header = ["slip range"] + [f"{e} rel %" for e in res.runs] + [f"{e} abs" for e in res.runs]
        per_est = {e: metrics.slip_range_table(truth, r.x[keep, j], sc.slip_ranges, group_by=group_by[keep])
                   for e, r in res.runs.items()}
        rows = []
        for k, (lo, hi) in enumerate(sc.slip_ranges):
            row = [f"{lo * 100:.0f}-{hi * 100:.0f}%"]
            row += [fmt_pct(per_est[e][k]["relative_pct"]) for e in res.runs]
            row += [fmt_abs(per_est[e][k]["rmse"]) for e in res.runs]
            rows.append(row)
        total = ["all"] + [fmt_pct(metrics.relative_rms_pct(*scored(res, e, j)[:2])) for e in res.runs]
        total += [fmt_abs(metrics.rmse(*scored(res, e, j)[:2])) for e in res.runs]
        rows.append(total)
        out.append(f"**{sc.name}: {slip}** (RMS error by range of the true slip)\n\n" + markdown_table(header, rows))
    return out


def paper001_table(results: list[ScenarioResult], mark: str = " (not the paper's)") -> str:
    """Paper 001 Figs. 5-7 as numbers: RMSE of each slip state per scenario and estimator (``mark``: after
    a slip the scenario does not report)."""
    ests = list(results[0].runs)
    header = ["scenario", "state"] + ests
    rows = []
    for res in results:
        sc = res.scenario
        for slip in sc.model.spec.slip_states:
            j = sc.model.state_index(slip)
            unscored = int(np.count_nonzero(~res.defined[:, j]))
            rows.append([sc.name, slip + ("" if slip in sc.reported_slips else mark)]
                        + [fmt_abs(metrics.rmse(*scored(res, e, j)[:2])) for e in ests] + [str(unscored)])
    return markdown_table(header + ["samples not scored (wheel stopped)"], rows)


def startup_table(results: list[ScenarioResult]) -> str:
    """Simulator scenarios: per estimator the start-up settling time of each start from rest."""
    rows = []
    for res in results:
        for e, r in res.runs.items():
            times = simulator.start_settling(res.scenario, r.x)
            ok = [x for x in times if np.isfinite(x)]
            rows.append([res.scenario.name, e, str(len(times)), f"{np.median(ok):.2f}" if ok else "-",
                         f"{max(ok):.2f}" if ok else "-", str(len(times) - len(ok)),
                         ", ".join(f"{x:.2f}" if np.isfinite(x) else "-" for x in times)])
    return markdown_table(["scenario", "estimator", "starts", "median s", "max s", "not settled", "per start (s)"], rows)


def timing_table(results: list[ScenarioResult]) -> str:
    ests = list(results[0].runs)
    rows = []
    for res in results:
        rows.append([res.scenario.name] + [f"{res.runs[e].seconds_per_step * 1e6:.0f}" for e in ests])
    return markdown_table(["scenario"] + [f"{e} us/step" for e in ests], rows)


def held_pct(r: RunResult, flag: Status) -> str:
    """Percent of the run's steps with ``flag`` (the held reasons are reported as shares of the steps)."""
    n = max(len(r.t) - 1, 1)
    return f"{100.0 * r.count(flag) / n:.1f}"


def status_table(results: list[ScenarioResult]) -> str:
    ests = list(results[0].runs)
    rows = []
    for res in results:
        for e in ests:
            r = res.runs[e]
            rows.append([res.scenario.name, e, str(len(r.t) - 1), held_pct(r, Status.SLIP_HELD),
                         held_pct(r, Status.SLIP_UNOBSERVED)]
                        + [str(r.count(f)) for f in (Status.GAIN_VIOLATION, Status.NOT_CONVERGED)]
                        + health_cells(r.health))
    return markdown_table(["scenario", "estimator", "steps", "held: stopped %", "held: unobservable by design %",
                           "gain_violation", "not_converged"] + HEALTH_COLUMNS, rows)


#: What the status table's columns mean (report.md).
STATUS_NOTE = ("\"Held\" means the same for every estimator: at that step the measurements could not inform a "
               "slip, and its estimate was kept. *Stopped*: the model says the slip is unobservable now (the wheel "
               "almost stopped; the same test in every estimator). *Unobservable by design*: the vehicle moves, but "
               "the measurements there are cannot inform the slip (a channel it needs is absent, as the linear "
               "rig's Y for the slip angle, or the geometry gives no information; the SMO also while its filters "
               "charge after a start). A Kalman filter (and the MHE's arrival EKF) counts a slip as not informed "
               f"when its update removes less than {100 * UNINFORMED_REL:g} % of its predicted variance.")


# -- files ----------------------------------------------------------------------------------------

def write_csv(path: Path, res: ScenarioResult):
    sc = res.scenario
    m = sc.model
    cols = {"t": sc.t}
    for j, n in enumerate(m.inputs):
        cols[f"u_{n}"] = sc.U[:, j]
    for j, n in enumerate(m.measurements):
        cols[f"z_{n}"] = np.where(sc.mask[:, j] == 1, sc.Z[:, j], np.nan)
    for j, n in enumerate(m.states):
        cols[f"true_{n}"] = sc.x_true[:, j]
    for e, r in res.runs.items():
        for j, n in enumerate(m.states):
            cols[f"{e}_{n}"] = r.x[:, j]
        cols[f"{e}_status"] = r.status
    header = ",".join(cols)
    data = np.column_stack(list(cols.values()))
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")


def scored_slips(sc) -> list[str]:
    """The slips the report scores: paper 000's tables the ones it reports, the others every slip."""
    return list(sc.reported_slips) if sc.paper == "000" else list(sc.model.spec.slip_states)


def write_figure(path: Path, res: ScenarioResult):
    """Every scored slip against the truth (the samples not scored shaded), +-2 sigma bands, where each
    estimator held the slips, and the filters' NIS (:func:`slipest.report.write_slip_figure`)."""
    sc = res.scenario
    m = sc.model
    slips = [(s, m.state_index(s)) for s in scored_slips(sc)]
    write_slip_figure(path, sc.t, slips, {e: (r.x, r.status, r.info) for e, r in res.runs.items()},
                      title=f"{sc.name}: noise {sc.noise}, seed {sc.seed}", subtitle=sc.description,
                      truth={j: sc.x_true[:, j] for _, j in slips},
                      unscored={j: ~res.defined[:, j] for _, j in slips}, mask=sc.mask)


def build_report(results: list[ScenarioResult], argv: list[str]) -> tuple[str, str]:
    """(report.md text, the tables as printed on the terminal)."""
    parts = []
    p000 = [r for r in results if r.scenario.paper == "000"]
    p001 = [r for r in results if r.scenario.paper == "001"]
    if p000:
        parts.append("## Paper 000: RMS error per slip range\n\nRelative % is 100 RMS(error) / mean(|truth|) "
                     "over the samples whose true slip lies in the range (the paper's \"mean RMS error in %\"); "
                     "abs is the RMS error itself.")
        for r in p000:
            parts += paper000_tables(r)
    if p001:
        parts.append("## Paper 001: RMSE per scenario\n\n" + paper001_table(p001))
    sim = [r for r in results if r.scenario.paper == "sim"]
    if sim:
        parts.append("## Simulator: RMSE against the simulator's truth\n\n" + paper001_table(sim, " (not reported)"))
        parts.append(f"## Simulator: start-up settling\n\nAfter each start from rest, the time until the RMS error of "
                     f"every longitudinal slip over the next {simulator.SETTLE_HOLD:g} s falls under "
                     f"{simulator.SETTLE_THRESHOLD:g} (\"-\": not before the start's run ends).\n\n" + startup_table(sim))
    parts.append("## Python time per step (us)\n\n" + timing_table(results))
    parts.append("## Status counts\n\n" + STATUS_NOTE + "\n\n" + status_table(results))
    tables = "\n\n".join(parts)
    figs = "\n".join(f"![{r.scenario.name}]({r.scenario.name}.png)" for r in results)
    report = (f"# slipest compare\n\nCommand: `slipest {' '.join(argv)}`\n\n" + tables
              + "\n\n## Figures\n\n" + figs
              + "\n\nTime series of every run: `<scenario>.csv` (truth, measurements, every estimator; exact "
              "values).\n" + replay_section(results))
    return report, tables


def replay_section(results: list[ScenarioResult]) -> str:
    """The slip_replay commands that rerun each run in C from its CSV with the settings it had (the
    scenario's measurement noise, the model's parameters): the CSV alone does not carry them."""
    from slipest.codegen.runtime import slip_replay_args

    lines = []
    for r in results:
        for name, est in r.estimators.items():
            args = " ".join(shlex.quote(a) for a in slip_replay_args(est))
            lines.append(f"slip_replay {args} --out {r.scenario.name}_{name}_c.csv {r.scenario.name}.csv")
    if not lines:
        return ""
    return ("\n## Replaying in C\n\nThe generated C of each run, from its CSV and with its settings (the "
            "build of runtime_c/ with the generated/ folder):\n\n```sh\n" + "\n".join(lines)
            + "\n```\n")


def report_files(results: list[ScenarioResult], report: str) -> dict:
    """The files of a compare report: a CSV and a figure per scenario, and report.md."""
    files = {}
    for r in results:
        files[f"{r.scenario.name}.csv"] = lambda p, r=r: write_csv(p, r)
        files[f"{r.scenario.name}.png"] = lambda p, r=r: write_figure(p, r)
    files["report.md"] = lambda p: p.write_text(report)
    return files
