#!/usr/bin/env python3
"""C runtime against the Python reference: the largest differences per estimator and precision.

Not a test (tests/test_runtime_c.py asserts the bounds); it prints the figures. Every estimator with
generated C on every scenario (10 s), in-process through ``slipest.c`` (the shared library built under
build/ on first use) with the Python runner's settings. Double: the largest absolute difference of any state. Float:
the Python runner on the inputs the float build receives (t, u, z rounded to float32), the largest slip
difference absolute and relative to the run's largest |slip|. Usage::

    .venv/bin/python scripts/parity_c.py [--duration 10] [--estimator ukf ...] [--per-scenario]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from slipest import c
from slipest.compare import build_estimator
from slipest.models import scenarios


def differences(est_name: str, scenario: str, precision: str, duration: float):
    sc = scenarios.make_scenario(scenario, duration=duration)
    if precision == "float":
        for a in (sc.t, sc.U, sc.Z):
            a[...] = a.astype(np.float32)
    est = build_estimator(est_name, sc)
    res = est.run(sc.t, sc.U, sc.Z, mask=sc.mask)
    X = c.from_python(est, precision=precision).run(sc.t, sc.U, sc.Z, mask=sc.mask).x
    d = np.abs(X - res.x)
    a = sc.model.angle_state_mask
    d[:, a] = np.abs(np.angle(np.exp(1j * (X[:, a] - res.x[:, a]))))
    slip = sc.model.slip_index
    return d.max(), d[:, slip].max(), d[:, slip].max() / np.abs(res.x[:, slip]).max()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--estimator", action="append", help="only these estimators (repeatable)")
    ap.add_argument("--per-scenario", action="store_true", help="also print the float figures per scenario")
    a = ap.parse_args(argv)
    ests = [e for e in ("ekf", "ukf", "smo") if e in c.available_estimators() and (not a.estimator or e in a.estimator)]
    print("| estimator | double: max abs, any state | float: max abs slip | float: relative to max abs slip |")
    print("|---|---|---|---|")
    for est_name in ests:
        dbl = max(differences(est_name, s, "double", a.duration)[0] for s in scenarios.SCENARIOS)
        flt = [differences(est_name, s, "float", a.duration)[1:] for s in scenarios.SCENARIOS]
        print(f"| {est_name} | {dbl:.2g} | {max(f[0] for f in flt):.2g} | {max(f[1] for f in flt):.2g} |")
        if a.per_scenario:
            for s, f in zip(scenarios.SCENARIOS, flt):
                print(f"|   {est_name} {s} | | {f[0]:.3g} | {f[1]:.3g} |")
    return 0


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    sys.exit(docpage.main(main, "parity-c", 'The C runtime against the Python runners: largest differences'))
