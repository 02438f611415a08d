"""The estimator registry (slipest.models.estimators): names, make(), and the callers that map their
inputs (a scenario, a vehicle file) onto it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from slipest import compare, estimate, logs, report
from slipest.models import MODELS, estimators, get_model
from slipest.models.ekf import EKF
from slipest.models.estimator import Tuning, default_tuning
from slipest.models.mhe import MHE, MHERTI
from slipest.models.scenarios import make_scenario
from slipest.models.smo import SMO
from slipest.models.ukf import UKF

ROOT = Path(__file__).resolve().parents[1]


def test_names_and_runner_classes():
    assert estimators.NAMES == ("ekf", "ukf", "smo", "mhe", "mhe_rti")
    assert [estimators.runner(n) for n in estimators.NAMES] == [EKF, UKF, SMO, MHE, MHERTI]
    for n in estimators.NAMES:
        assert estimators.runner(n).name == n  # a runner's own name is its registry key


@pytest.mark.parametrize("model_name", sorted(MODELS))
@pytest.mark.parametrize("name", estimators.NAMES)
def test_make_builds_each_runner_for_each_model(name, model_name):
    model = get_model(model_name)
    est = estimators.make(name, model)
    assert type(est) is estimators.runner(name) and est.name == name and est.model is model


def test_make_passes_the_tuning_to_the_runners_that_take_one():
    model = get_model("skid_steer")
    base = default_tuning(model)
    tuning = Tuning(base.process_std, (0.5, 0.5, 0.05), base.init_std)
    # the SMO's tuning: its innovation gate's q, r, P0 (slipest.models.smo, "Health")
    assert [estimators.takes_tuning(n) for n in estimators.NAMES] == [True, True, True, True, True]
    for n in ("ekf", "ukf", "smo", "mhe"):
        assert estimators.make(n, model, tuning).tuning == tuning
        assert estimators.make(n, model).tuning == base


def test_make_forwards_options():
    model = get_model("skid_steer")
    mhe = estimators.make("mhe", model, N=7, max_iter=3)
    assert (mhe.N, mhe.max_iter) == (7, 3)
    smo = estimators.make("smo", model, gains={"Lw": 3.5}, cutoff_hz=2.0)
    assert smo.gains["Lw"] == 3.5 and smo.cutoff_hz == 2.0


def test_unknown_name_or_option_is_one_line():
    model = get_model("skid_steer")
    with pytest.raises(ValueError) as e:
        estimators.make("pf", model)
    assert str(e.value) == "unknown estimator 'pf'; known: ekf, ukf, smo, mhe, mhe_rti"
    with pytest.raises(ValueError) as e:
        estimators.make("mhe", model, horizon=5)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("mhe: unknown option 'horizon'") and " N, " in msg
    with pytest.raises(ValueError, match="smo: unknown option 'tol'"):
        estimators.make("smo", model, tol=1e-3)


def test_compare_builds_from_the_scenario():
    sc = make_scenario("p000_2d", duration=1.0)
    ekf = compare.build_estimator("ekf", sc)
    assert ekf.tuning.meas_std == tuple(float(s) for s in sc.meas_std)
    assert ekf.tuning.process_std == default_tuning(sc.model).process_std
    smo = compare.build_estimator("smo", sc)
    assert smo.gains == sc.smo_gains and smo.model is sc.model
    with pytest.raises(ValueError, match="unknown estimator 'pf'"):
        compare.build_estimator("pf", sc)


def test_estimate_builds_from_the_vehicle_file(tmp_path):
    text = (ROOT / "examples" / "vehicles" / "skid_steer_csv.toml").read_text()
    veh = tmp_path / "v.toml"
    veh.write_text(text + "\n[smo]\nLw = 3.5\ncutoff_hz = 2.0\nprofile = \"lean\"\n\n[mhe]\nhorizon = 7\nmax_iter = 3\n")
    vehicle = logs.load_vehicle(veh)
    model = vehicle.model()
    smo = estimate.build_estimator("smo", vehicle, model)
    assert smo.gains["Lw"] == 3.5 and smo.cutoff_hz == 2.0 and smo.model is model
    assert smo.options.profile == "lean" and smo.order == 1 and smo.check_function is not None
    mhe = estimate.build_estimator("mhe", vehicle, model)
    assert (mhe.N, mhe.max_iter) == (7, 3) and mhe.tuning == vehicle.tuning
    ekf = estimate.build_estimator("ekf", vehicle, model)
    assert np.allclose(ekf.tuning.r, np.asarray(vehicle.tuning.meas_std) ** 2)


def test_every_estimator_has_a_line_style():
    assert set(report.LINE_STYLES) == set(estimators.NAMES)


def test_models_import_neither_codegen_nor_the_front_door():
    """slipest.models is the math: importing every module of it (and building every runner) loads no
    module of slipest.codegen or of the command line."""
    modules = sorted(p.stem for p in (ROOT / "models").glob("*.py") if p.stem != "__init__")
    code = ("import importlib, sys\n"
            f"for m in {modules!r}: importlib.import_module('slipest.models.' + m)\n"
            "from slipest.models import estimators, get_model\n"
            "for n in estimators.NAMES: estimators.make(n, get_model('skid_steer'))\n"
            "bad = [m for m in sys.modules if m.startswith('slipest.') and not m.startswith('slipest.models')]\n"
            "print(' '.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == [], f"slipest.models imported {out}"
