#!/usr/bin/env python3
"""Python time per step of each estimator, with FilterPy's EKF and UKF as peers in the same run.

Not a test: it prints figures. Each estimator runs the same recording (a scenario) ``--repeats``
times; the table gives the median over repeats of the mean time per step, and the ratio to
FilterPy's filter of the same kind on the same model (same f, h, Jacobians, Q, R), measured in the
same process. Usage::

    .venv/bin/python scripts/bench_python.py [--scenario p001_gradual_cornering] [--repeats 5] [--steps 500]
"""

from __future__ import annotations

import argparse
import sys
import statistics
import time

import numpy as np

from slipest.compare import build_estimator
from slipest.models import estimators, scenarios


def filterpy_ekf_run(sc, tuning, steps):
    from filterpy.kalman import ExtendedKalmanFilter

    m = sc.model
    f = m.f_disc
    F = m.F
    h = m.h
    H = m.H
    ekf = ExtendedKalmanFilter(dim_x=m.nx, dim_z=m.nz)
    ekf.x = m.initial_state(np.where(sc.mask[0] == 1, sc.Z[0], np.nan)).reshape(-1, 1)
    ekf.P = tuning.p0.copy()
    ekf.R = np.diag(tuning.r)
    t0 = time.perf_counter()
    for k in range(1, steps + 1):
        dt = sc.t[k] - sc.t[k - 1]
        u = sc.U[k]
        ekf.F = F(ekf.x, u, dt, m.p).full()
        ekf.Q = np.diag(tuning.q) * dt
        ekf.x = f(ekf.x, u, dt, m.p).full()
        ekf.P = ekf.F @ ekf.P @ ekf.F.T + ekf.Q
        ekf.update(sc.Z[k].reshape(-1, 1), lambda x: H(x, u, m.p).full(), lambda x: h(x, u, m.p).full())
    return (time.perf_counter() - t0) / steps


def filterpy_ukf_run(sc, tuning, steps):
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    from slipest.models import ukf as ukf_module

    m = sc.model
    f = m.f_disc
    h = m.h
    alpha = getattr(ukf_module, "DEFAULT_ALPHA", 1.0)
    pts = MerweScaledSigmaPoints(m.nx, alpha=alpha, beta=2.0, kappa=0.0)
    ukf = UnscentedKalmanFilter(dim_x=m.nx, dim_z=m.nz, dt=1.0, points=pts,
                                fx=lambda x, dt, u: f(x, u, dt, m.p).full().ravel(),
                                hx=lambda x, u: h(x, u, m.p).full().ravel())
    ukf.x = m.initial_state(np.where(sc.mask[0] == 1, sc.Z[0], np.nan))
    ukf.P = tuning.p0.copy()
    ukf.R = np.diag(tuning.r)
    t0 = time.perf_counter()
    for k in range(1, steps + 1):
        dt = sc.t[k] - sc.t[k - 1]
        ukf.Q = np.diag(tuning.q) * dt
        ukf.predict(dt=dt, u=sc.U[k])
        ukf.update(sc.Z[k], u=sc.U[k])
    return (time.perf_counter() - t0) / steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="p001_gradual_cornering")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--estimators", default=",".join(estimators.NAMES))
    args = ap.parse_args(argv)
    sc = scenarios.make_scenario(args.scenario)
    steps = min(args.steps, len(sc.t) - 1)
    t, U, Z, M = sc.t[: steps + 1], sc.U[: steps + 1], sc.Z[: steps + 1], sc.mask[: steps + 1]
    times: dict[str, list[float]] = {}
    for _ in range(args.repeats):
        for name in args.estimators.split(","):
            est = build_estimator(name, sc)
            times.setdefault(name, []).append(est.run(t, U, Z, mask=M).seconds_per_step)
        tuning = build_estimator("ekf", sc).tuning
        times.setdefault("filterpy_ekf", []).append(filterpy_ekf_run(sc, tuning, steps))
        times.setdefault("filterpy_ukf", []).append(filterpy_ukf_run(sc, tuning, steps))
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"scenario {sc.name}, model {sc.model.name}, {steps} steps, median of {args.repeats} repeats")
    print(f"{'estimator':<14s} {'us/step':>10s} {'min':>8s} {'max':>8s}  ratio to peer")
    for k, v in times.items():
        peer = {"ekf": "filterpy_ekf", "ukf": "filterpy_ukf"}.get(k)
        ratio = f"{med[k] / med[peer]:.2f}x filterpy" if peer else ""
        print(f"{k:<14s} {med[k] * 1e6:10.1f} {min(v) * 1e6:8.1f} {max(v) * 1e6:8.1f}  {ratio}")


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    sys.exit(docpage.main(main, "python", 'Python runners: time per step, FilterPy as the peer'))
