"""`slipest compare --seeds A:B [--scheduler ...]`: a Monte Carlo sweep over the sensors' random seeds.

Each seed is one task (every scenario and estimator of :func:`slipest.compare.run_compare` with that
seed), returning the slip RMSE of every (scenario, slip, estimator) entry of the comparison table;
the tasks run on Dask (``local``: its in-process scheduler, the default; ``serial``: a loop; an address:
an existing cluster), one progress line per seed as it finishes. The report gives per entry the mean,
the standard deviation, the min and max over the seeds, and ``seeds.csv`` every seed's value.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from slipest.report import markdown_table


def parse_seeds(text: str) -> list[int]:
    """``A:B`` (A included, B not, as Python's range) or a single seed."""
    try:
        if ":" in text:
            a, b = (int(v) for v in text.split(":"))
        else:
            a = int(text)
            b = a + 1
    except ValueError:
        raise ValueError(f"--seeds: expected A:B (integers, B excluded) or one seed, got {text!r}") from None
    if not 0 <= a < b:
        raise ValueError(f"--seeds: expected 0 <= A < B, got {text!r}")
    return list(range(a, b))


def seed_entries(names, ests, noise, seed, duration) -> list[tuple[str, str, str, float]]:
    """The task: (scenario, slip, estimator, RMSE) of every entry, for one seed."""
    from slipest import compare
    from slipest.models import metrics

    out = []
    for res in compare.run_compare(names, ests, noise, seed, duration=duration):
        sc = res.scenario
        for slip in sc.model.spec.slip_states:
            j = sc.model.state_index(slip)
            for e in ests:
                out.append((sc.name, slip, e, float(metrics.rmse(*compare.scored(res, e, j)[:2]))))
    return out


def run_seeds(names, ests, noise, seeds, duration=None, scheduler="local", log=sys.stderr) -> dict[int, list]:
    """seed -> its entries, each seed one task on ``scheduler``."""
    args = (names, ests, noise)
    done = {}

    def note(seed):
        print(f"  seed {seed}: done ({len(done)} of {len(seeds)})", file=log, flush=True)

    if scheduler == "serial":
        for s in seeds:
            done[s] = seed_entries(*args, s, duration)
            note(s)
    elif scheduler == "local":
        import dask
        from dask.callbacks import Callback

        tasks = {s: dask.delayed(seed_entries, pure=True)(*args, s, duration) for s in seeds}
        by_key = {t.key: s for s, t in tasks.items()}

        class _Progress(Callback):
            def _posttask(self, key, result, dsk, state, worker_id):
                if key in by_key:
                    done[by_key[key]] = result
                    note(by_key[key])

        with _Progress():
            results = dask.compute(*tasks.values(), scheduler="threads")
        done = dict(zip(tasks, results))
    else:
        from distributed import Client, as_completed

        client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        try:
            futures = {client.submit(seed_entries, *args, s, duration, pure=False): s for s in seeds}
            for f in as_completed(futures):
                done[futures[f]] = f.result()
                note(futures[f])
        finally:
            if not isinstance(scheduler, Client):
                client.close()
    return {s: done[s] for s in seeds}


def summary(per_seed: dict[int, list]) -> list[tuple[str, str, str, np.ndarray]]:
    """(scenario, slip, estimator, the values over the seeds) per entry, in the table's order."""
    first = next(iter(per_seed.values()))
    return [(sc, slip, e, np.array([per_seed[s][k][3] for s in per_seed])) for k, (sc, slip, e, _) in enumerate(first)]


def report_text(argv, per_seed, noise, duration) -> str:
    rows = []
    for sc, slip, e, v in summary(per_seed):
        ok = v[np.isfinite(v)]
        rows.append([sc, slip, e, str(ok.size)] + ([f"{ok.mean():.4f}", f"{ok.std(ddof=1) if ok.size > 1 else math.nan:.4f}",
                                                    f"{ok.min():.4f}", f"{ok.max():.4f}"] if ok.size else ["-"] * 4))
    seeds = list(per_seed)
    return (f"# slipest compare: Monte Carlo over seeds\n\nCommand: `slipest {' '.join(argv)}`\n\n"
            f"Seeds {seeds[0]} to {seeds[-1]} ({len(seeds)}), noise {noise}"
            + (f", {duration:g} s per scenario" if duration else "") + ". Slip RMSE against the truth (samples "
            "where the truth is defined), per entry over the seeds: mean, standard deviation, min, max. Every "
            "seed's value: `seeds.csv`.\n\n"
            + markdown_table(["scenario", "slip", "estimator", "seeds", "mean RMSE", "std", "min", "max"], rows) + "\n")


def seeds_csv(per_seed) -> str:
    lines = ["seed,scenario,slip,estimator,rmse"]
    for s, entries in per_seed.items():
        lines += [f"{s},{sc},{slip},{e},{v:.8g}" for sc, slip, e, v in entries]
    return "\n".join(lines) + "\n"
