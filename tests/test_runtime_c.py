"""The hand-written C runtime (runtime_c/) against the Python runners.

- builds runtime_c with CMake once per session (double and float, Release, -O2) into a temporary
  folder, with the C unit tests (ctest), the tools and the shared library of ``slipest.c``;
- parity through ``slipest.c`` (the runtime in-process): every estimator generated in generated/ on
  every scenario, the C runner of a Python runner's settings against ``Estimator.run`` on the same
  samples (double: max abs difference of every state and step output <= 1e-9 and identical status
  bits; float: the slips within a relative tolerance stated below); its errors as the Python runners';
- ``slip_replay``, the user's command-line tool: its defaults and outputs against the same runs, its
  error paths (``file:line:column: message`` on stderr, exit 2, no output file) and exit codes;
- the C unit tests (ctest), also under ASan/UBSan when the compiler supports it;
- install + ``find_package(slipest_runtime)`` from the example consumer project.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from slipest import c
from slipest.codegen import runtime
from slipest.compare import build_estimator
from slipest.models import scenarios
from slipest.models.mhe import MHEOptions

ROOT = Path(__file__).resolve().parents[1]
RUNTIME = ROOT / "runtime_c"
#: The generated folder the runtime is built for (overridable to try a fresh `slipest codegen --out DIR`).
GENERATED = Path(os.environ.get("SLIPEST_TEST_GENERATED_DIR", ROOT / "generated")).resolve()

pytestmark = pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("cc") is None,
                                reason="cmake and a C compiler are needed for the C runtime tests")

#: Scenario length for the parity runs (s): p000 at 100 Hz, p001 at 50 Hz.
DURATION = 10.0
#: double: the C replay calls the same generated step as CasADi evaluates in Python.
TOL_DOUBLE = 1e-9
#: float: max |C - Python| of the slips (slip angle included) relative to max |slip| of the run, the
#: Python reference run on the inputs the float build receives (t, u, z rounded to float32: a float API
#: cannot pass more, and 2e-6 m of rounding at 30 m moves the slips by ~1e-5). Measured on these 10 s
#: runs: EKF <= 3.0e-5, UKF <= 3.3e-5 (stop-and-go; 1.8e-4 before its sigma-point sums were formed
#: about the centre point from differences of RK4 increments, see models/ukf.py), SMO <= 1.4e-5. The
#: positions are kept relative to a local origin in the float build (SLIP_LOCAL_ORIGIN, EKF/UKF):
#: without it, the rounding of the stored positions made the EKF's 1.3e-4 and the UKF's 9e-4.
TOL_FLOAT_REL = {"ekf": 1e-4, "ukf": 1e-4, "smo": 1e-4, "mhe": 1e-4}  # mhe: test_mhe_float_replay_converges


def generated_estimators() -> list[str]:
    """Estimators with generated C for at least one model (double build)."""
    out = []
    for est in ("ekf", "ukf", "smo"):
        if list(GENERATED.glob(f"slip_*_{est}_d.c")):
            out.append(est)
    return out


def has_generated(model: str, est: str) -> bool:
    return (GENERATED / f"slip_{model}_{est}_d.c").exists()


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, errors="replace", **kw)


def cmake_build(src: Path, build: Path, *defs: str, cc: str | None = None) -> Path:
    env = dict(os.environ, CC=cc) if cc else None
    cfg = run(["cmake", "-S", src, "-B", build, "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_C_FLAGS_RELEASE=-O2 -DNDEBUG",
               *defs], env=env)
    assert cfg.returncode == 0, cfg.stdout + cfg.stderr
    b = run(["cmake", "--build", build, "-j", str(os.cpu_count() or 2)], env=env)
    assert b.returncode == 0, b.stdout + b.stderr
    return build


#: Compiler per precision: gcc builds the double runtime, clang (when installed) the float one, so both
#: compilers check the strict flags (-Wall -Wextra -Werror -pedantic) without a third build of the
#: generated code (the MHE's generated C takes minutes to compile).
COMPILERS = {"double": shutil.which("gcc") or "cc", "float": shutil.which("clang") or shutil.which("gcc") or "cc"}


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """{precision: build folder} of runtime_c (tools, C tests, slipest.c's shared library), built once for
    this module."""
    root = tmp_path_factory.mktemp("runtime_c")
    return {p: cmake_build(RUNTIME, root / p, f"-DSLIPEST_PRECISION={p}", f"-DSLIPEST_GENERATED_DIR={GENERATED}",
                           "-DSLIPEST_BUILD_SHARED=ON", cc=COMPILERS[p])
            for p in ("double", "float")}


def c_runner(py, build: Path, precision: str = "double", generated: Path = GENERATED):
    """The slipest.c runner of a Python runner's settings, with the shared library of a test build."""
    return c.from_python(py, precision=precision, generated=generated, build_dir=build)


def replay_exe(build: Path) -> Path:
    return build / "slip_replay"


def write_log(path: Path, sc) -> None:
    """The replay CSV: t, u_*, z_* (nan where masked) and an unknown column; exact (repr) values."""
    m = sc.model
    cols = ["t"] + [f"u_{n}" for n in m.inputs] + [f"z_{n}" for n in m.measurements] + ["true_X"]
    Z = np.where(sc.mask == 1, sc.Z, np.nan)
    data = np.column_stack([sc.t, sc.U, Z, sc.x_true[:, 0]])
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for row in data:
            f.write(",".join(repr(float(v)) for v in row) + "\n")


def health_args(options) -> list[str]:
    """slip_replay's health options for a Python HealthOptions (every setting passed, defaults too)."""
    return ["--gate-probability", repr(options.gate_probability), "--divergence-probability",
            repr(options.divergence_probability), "--reopen-after", str(options.reopen_after),
            "--divergence-window", str(options.divergence_window), "--start-reopen", repr(options.start_reopen_s)]


def replay_args(est_name: str, est) -> list[str]:
    def join(v):
        return ",".join(repr(float(x)) for x in v)

    rp = ["--r", join(est.tuning.r), "--p0-diag", join(np.diag(est.tuning.p0))] + health_args(est.health.options)
    if est_name in ("ekf", "ukf"):
        return ["--q", join(est.tuning.q)] + rp
    return rp + ["--gains", join(est.gains_vector), "--cutoff", repr(float(est.cutoff_hz)), "--filter",
                     est.filter_method]


def read_replay(path: Path, model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    out = np.genfromtxt(path, delimiter=",", names=True)
    X = np.column_stack([out[n] for n in model.states])
    return out["t"], X, out["status"].astype(int)


_PY_CACHE: dict = {}


def python_run(scenario: str, est_name: str, float_inputs: bool = False):
    """The scenario and the Python run (float_inputs: t, u and z rounded to float32 first)."""
    key = (scenario, est_name, float_inputs)
    if key not in _PY_CACHE:
        sc = scenarios.make_scenario(scenario, duration=DURATION)
        if float_inputs:
            for a in (sc.t, sc.U, sc.Z):
                a[...] = a.astype(np.float32)
        est = build_estimator(est_name, sc)
        res = est.run(sc.t, sc.U, sc.Z, mask=sc.mask)
        _PY_CACHE[key] = (sc, est, res)
    return _PY_CACHE[key]


def _state_diff(m, X, Y):
    d = np.abs(X - Y)
    a = m.angle_state_mask
    d[..., a] = np.abs(np.angle(np.exp(1j * (X[..., a] - Y[..., a]))))
    return d


def assert_run_parity(m, out, res, tol=TOL_DOUBLE):
    """A C run equals a Python run: states and every step output within tol (the window cost relative
    to 1 + |cost|), status bits and counts exactly."""
    assert out.x.shape == res.x.shape
    d = _state_diff(m, out.x, res.x)
    assert d.max() <= tol, f"max abs difference {d.max():.3g} at {np.unravel_index(d.argmax(), d.shape)}"
    np.testing.assert_array_equal(out.status, res.status)
    assert set(out.info) == set(res.info)
    for k, v in res.info.items():
        if k == "violation_counts":
            assert out.info[k] == v
            continue
        got, want = np.asarray(out.info[k], dtype=float), np.asarray(v, dtype=float)
        assert got.shape == want.shape, k
        np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
        err = np.abs(got - want) / (1 + np.abs(want) if k == "cost" else 1)
        assert np.nanmax(err, initial=0.0) <= tol, f"{k}: difference {np.nanmax(err):.3g}"


# the papers' scenarios (skid_steer, single_wheel) and a simulator one: skid_steer_gyro_doppler, its gyro
# and GNSS velocity channels each at their own rate
PARITY = [(e, s) for e in ("ekf", "ukf", "smo") for s in scenarios.SCENARIOS + ("sim_spiral",)]


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("est_name,scenario", PARITY)
def test_c_parity(builds, precision, est_name, scenario):
    sc0 = scenarios.make_scenario(scenario, duration=0.1 if scenario in scenarios.SCENARIOS else 1.0)  # its model
    if not has_generated(sc0.model.name, est_name):
        pytest.skip(f"no generated {est_name} for {sc0.model.name} in generated/")
    sc, est, res = python_run(scenario, est_name, float_inputs=precision == "float")
    m = sc.model
    out = c_runner(est, builds[precision], precision).run(sc.t, sc.U, sc.Z, mask=sc.mask)
    np.testing.assert_array_equal(out.t, sc.t)
    if precision == "double":
        assert_run_parity(m, out, res)
    else:
        slip = _state_diff(m, out.x, res.x)[:, m.slip_index]
        rel = slip.max() / np.abs(res.x[:, m.slip_index]).max()
        assert rel <= TOL_FLOAT_REL[est_name], f"float: max slip difference {slip.max():.3g}, relative {rel:.3g}"


def test_defaults_match_python_defaults(builds, tmp_path):
    """Without settings (slipest.c None, slip_replay without options) the C takes the generated
    defaults: the Python runners' defaults, step by step; slip_replay's run is the binding's, bit for bit."""
    from slipest.models.ekf import EKF
    from slipest.models.smo import SMO
    from slipest.models.ukf import UKF

    sc = scenarios.make_scenario("p001_gradual_cornering", duration=5.0)
    m = sc.model
    write_log(tmp_path / "log.csv", sc)
    b = {"generated": GENERATED, "build_dir": builds["double"]}
    for name, py, cr in (("ekf", EKF, c.EKF), ("ukf", UKF, c.UKF), ("smo", SMO, c.SMO)):
        if not has_generated(m.name, name):
            continue
        res = py(m).run(sc.t, sc.U, sc.Z, mask=sc.mask)
        out = cr(m, **b).run(sc.t, sc.U, sc.Z, mask=sc.mask)
        assert_run_parity(m, out, res)
        p = run([replay_exe(builds["double"]), "--model", m.name, "--estimator", name,
                 "--out", tmp_path / f"{name}.csv", tmp_path / "log.csv"])
        assert p.returncode == 0, p.stderr
        _, X, status = read_replay(tmp_path / f"{name}.csv", m)
        np.testing.assert_array_equal(X, out.x)
        np.testing.assert_array_equal(status, out.status)


@pytest.mark.parametrize("est_name", ["ekf", "ukf", "smo"])
def test_c_parity_with_jittered_sample_times(builds, est_name):
    """Irregular dt (the SMO designs its low-pass filter for every new dt, in C and in Python)."""
    sc = scenarios.make_scenario("p001_gradual_cornering", duration=4.0)
    if not has_generated(sc.model.name, est_name):
        pytest.skip(f"no generated {est_name}")
    rng = np.random.default_rng(3)
    dt = np.diff(sc.t) * rng.uniform(0.6, 1.4, sc.t.size - 1)
    sc.t = np.concatenate([[0.0], np.cumsum(dt)])
    est = build_estimator(est_name, sc)
    res = est.run(sc.t, sc.U, sc.Z, mask=sc.mask)
    assert_run_parity(sc.model, c_runner(est, builds["double"]).run(sc.t, sc.U, sc.Z, mask=sc.mask), res)


def other_vehicle(sc):
    """The scenario with a skid-steer of other parameters than the generated C's defaults (r = 0.15,
    b = 0.5): the same structure, so the same generated C, given the parameters at run time."""
    import dataclasses

    from slipest.models import Model

    m = Model(dataclasses.replace(sc.model.spec, r=0.165, b=0.555))
    assert m.spec_hash == sc.model.spec_hash and not np.array_equal(m.p, sc.model.p)
    return dataclasses.replace(sc, model=m)


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("est_name", ["ekf", "ukf", "smo"])
def test_c_parity_with_other_vehicle_parameters(builds, precision, est_name):
    """Model parameters other than the defaults reach the C (cfg.params = model.p): C == Python to 1e-9
    in double (the float slips within TOL_FLOAT_REL), and they matter: the default vehicle's estimates
    differ from them."""
    sc = scenarios.make_scenario("p001_gradual_cornering", duration=DURATION)
    if precision == "float":
        for a in (sc.t, sc.U, sc.Z):
            a[...] = a.astype(np.float32)
    other = other_vehicle(sc)
    m = other.model
    py = build_estimator(est_name, other)
    res = py.run(sc.t, sc.U, sc.Z, mask=sc.mask)
    out = c_runner(py, builds[precision], precision).run(sc.t, sc.U, sc.Z, mask=sc.mask)
    if precision == "double":
        assert_run_parity(m, out, res)
    else:
        slip = _state_diff(m, out.x, res.x)[:, m.slip_index]
        assert slip.max() / np.abs(res.x[:, m.slip_index]).max() <= TOL_FLOAT_REL[est_name]
    default = build_estimator(est_name, sc).run(sc.t, sc.U, sc.Z, mask=sc.mask)
    assert _state_diff(m, default.x, out.x)[:, m.slip_index].max() > 1e-3


@pytest.mark.parametrize("est_name", ["ekf", "ukf", "smo"])
def test_c_rejects_as_python_and_keeps_its_state(builds, est_name):
    """A step either side refuses raises the same exception in C as in Python (InputError for bad input:
    non-finite, dt <= 0, 1e300 inputs outside their physical range), the C state is kept, and both go on
    alike."""
    from slipest.models.estimator import InputError

    sc = scenarios.make_scenario("p001_stop_and_go", duration=1.0)
    py = build_estimator(est_name, sc)
    cr = c_runner(py, builds["double"])
    with pytest.raises(InputError, match="reset"):
        cr.step(sc.U[1], sc.Z[1], 0.02)
    for r in (py, cr):
        r.reset(z0=sc.Z[0])
        r.step(sc.U[1], sc.Z[1], sc.t[1] - sc.t[0])
    x = cr.state_estimate()
    bad = [([np.nan, 1.0], sc.Z[2], 0.02), (sc.U[2], [np.inf, 0.0, 0.0], 0.02), (sc.U[2], sc.Z[2], 0.0),
           ([1e300, 1e300], [0.0, 0.0, 0.0], 1e300)]
    for u, z, dt in bad:
        with pytest.raises((InputError, FloatingPointError)) as e_py:
            py.step(u, z, dt)
        with pytest.raises(type(e_py.value), match="state kept|non-finite|dt|outside its range"):
            cr.step(u, z, dt)
        np.testing.assert_array_equal(cr.state_estimate(), x)
    for k in (2, 3):
        dt = sc.t[k] - sc.t[k - 1]
        assert np.abs(cr.step(sc.U[k], sc.Z[k], dt).x - py.step(sc.U[k], sc.Z[k], dt).x).max() <= TOL_DOUBLE


@pytest.mark.parametrize("est_name", ["ekf", "smo"])
def test_c_predict_update_is_step_and_runs_continue(builds, est_name):
    """The C runners' predict + update is their step (the C state saved and put back, bit for bit), as
    the Python runners'; a run continued from an earlier one is the whole run; a per-call R: the C EKF
    takes one (tests/test_api.py compares it with the Python runner's), the C SMO takes R at init only."""
    from slipest.models.estimator import InputError

    sc = scenarios.make_scenario("p001_stop_and_go", duration=1.5)
    py = build_estimator(est_name, sc)
    a, b = c_runner(py, builds["double"]), c_runner(py, builds["double"])
    for r in (a, b):
        r.reset(z0=sc.Z[0])
    for k in range(1, 30):
        dt = sc.t[k] - sc.t[k - 1]
        want = a.step(sc.U[k], sc.Z[k], dt, sc.mask[k])
        b.predict(sc.U[k], dt)
        got = b.update(sc.Z[k], sc.mask[k])
        np.testing.assert_array_equal(got.x, want.x)
        assert got.status == want.status
    if est_name == "smo":
        with pytest.raises(InputError, match="per-call R is not used"):
            a.step(sc.U[30], sc.Z[30], 0.02, R=[1.0, 1.0, 1.0])
    else:
        a.step(sc.U[30], sc.Z[30], 0.02, R=[1.0, 1.0, 1.0])
    whole = a.run(sc.t, sc.U, sc.Z, mask=sc.mask)
    a.run(sc.t[:40], sc.U[:40], sc.Z[:40], mask=sc.mask[:40])
    rest = a.run(sc.t[40:], sc.U[40:], sc.Z[40:], mask=sc.mask[40:], continue_=True)
    np.testing.assert_array_equal(rest.x, whole.x[40:])
    np.testing.assert_array_equal(rest.status, whole.status[40:])


@pytest.mark.parametrize("est_name", ["ekf", "ukf", "smo"])
def test_c_run_stops_or_keeps_going_as_python(builds, est_name):
    """run: a bad sample stops it with the Python run's InputError message (same sample, same words): a
    non-finite measurement, and wheel speeds outside their physical range (the C's SLIP_ERR_RANGE, which
    before the ranges were an overflow the step rejected); keep_rejected=True gives the estimates of
    `slipest estimate`'s loop (estimate.run_estimator). (With inputs in their ranges the square-root
    filters do not reject a step for its result: issue 15.)"""
    from slipest import estimate
    from slipest.models.estimator import InputError

    sc = scenarios.make_scenario("p001_stop_and_go", duration=2.0)
    py = build_estimator(est_name, sc)
    cr = c_runner(py, builds["double"])
    Z = sc.Z.copy()
    Z[17, 0] = np.nan
    M = sc.mask.copy()
    M[17, 0] = 1
    with pytest.raises(InputError) as e_py:
        py.run(sc.t, sc.U, Z, mask=M)
    with pytest.raises(InputError) as e_c:
        cr.run(sc.t, sc.U, Z, mask=M)
    assert str(e_c.value) == str(e_py.value) and str(e_py.value).startswith("sample 17 ")
    if est_name == "smo":
        return  # its estimates stay finite whatever the input (it clips): no step is rejected
    U = sc.U.copy()
    U[30] = 1e300
    with pytest.raises(InputError) as e_py:
        py.run(sc.t, U, sc.Z, mask=sc.mask)
    for keep in (False, True):
        with pytest.raises(InputError) as e_c:
            cr.run(sc.t, U, sc.Z, mask=sc.mask, keep_rejected=keep)
        assert str(e_c.value) == str(e_py.value) and "sample 30 " in str(e_py.value)
        assert "outside its range" in str(e_py.value)
    stream = type("Stream", (), {"t": sc.t, "U": sc.U, "Z": sc.Z, "mask": sc.mask})()
    ref = estimate.run_estimator(py, stream)
    assert ref.rejected == 0
    out = cr.run(sc.t, sc.U, sc.Z, mask=sc.mask, keep_rejected=True)
    assert _state_diff(sc.model, out.x, ref.x).max() <= TOL_DOUBLE
    np.testing.assert_array_equal(out.status, ref.status)


def test_c_float_refuses_input_beyond_float_range(builds):
    """1e39 is a finite double and inf in float: outside the physical ranges (the float build's too), so
    the Python check refuses it in step(), and in run() (whose steps the C checks) the float C's
    SLIP_ERR_NONFINITE is the same InputError with the Python check's words; the state kept."""
    from slipest.models.estimator import InputError

    sc = scenarios.make_scenario("p001_stop_and_go", duration=1.0)
    cr = c_runner(build_estimator("ekf", sc), builds["float"], "float")
    cr.reset(z0=sc.Z[0])
    x = cr.state_estimate()
    with pytest.raises(InputError, match=r"u: w_l = 1e\+39 is outside its range"):
        cr.step([1e39, 1.0], sc.Z[1], 0.02)
    np.testing.assert_array_equal(cr.state_estimate(), x)
    assert np.all(np.isfinite(cr.step(sc.U[1], sc.Z[1], 0.02).x))
    U = sc.U.copy()
    U[5, 0] = 1e39
    with pytest.raises(InputError, match=r"sample 5 .*u: w_l = 1e\+39 is outside its range"):
        cr.run(sc.t, U, sc.Z, mask=sc.mask)


def test_c_refuses_what_the_generated_c_does_not_compute(builds):
    """A model whose specification differs from the generated one's (one line naming both hashes), and
    runner settings that the generated C fixes: BindingError before anything runs."""
    import dataclasses

    from slipest.models import Model
    from slipest.models.skid_steer import SkidSteer
    from slipest.models.smo import SMO
    from slipest.models.ukf import UKF

    @dataclasses.dataclass(frozen=True)
    class FasterSkidSteer(SkidSteer):
        def dynamics(self, x, u):
            return 2 * super().dynamics(x, u)

    m = Model(FasterSkidSteer())
    assert m.name == "skid_steer"
    b = {"generated": GENERATED, "build_dir": builds["double"]}
    with pytest.raises(c.BindingError) as e:
        c.EKF(m, **b)
    msg = str(e.value)
    gen_hash = (GENERATED / "slip_skid_steer_model.h").read_text().split('SPEC_HASH "')[1].split('"')[0]
    assert "\n" not in msg and m.spec_hash in msg and gen_hash in msg, msg
    sk = scenarios.make_scenario("p001_stop_and_go", duration=0.1).model
    with pytest.raises(c.BindingError, match="feedforward"):
        c.from_python(SMO(sk, feedforward=True), **b)
    with pytest.raises(c.BindingError, match="alpha, beta, kappa"):
        c.from_python(UKF(sk, alpha=0.6), **b)
    from slipest.models.estimator import InputError

    with pytest.raises(InputError, match="filter_method: one of zoh, tustin, got 'foh'"):
        c.SMO(sk, filter_method="foh", **b)


def test_c_layout_check_refuses_declarations_that_differ(builds, tmp_path):
    """The struct sizes of the declarations cffi reads are checked against the library's own (each runner
    checks the types it uses; check_layout all of them)."""
    build = builds["double"]
    cdef = (build / "slipest_cdef.h").read_text()
    bad = cdef.replace("slip_real_t nis;", "slip_real_t nis, extra;", 1)
    assert bad != cdef
    (tmp_path / "cdef.h").write_text(bad)
    rt = c.Runtime(build / "libslipest_runtime.so", tmp_path / "cdef.h", "double", GENERATED)
    rt.check(rt.ffi.typeof("slip_ekf_t"))  # its own layout is the library's
    with pytest.raises(c.BindingError, match=r"slip_(ekf|kalman)_out_t is \d+ bytes in the library, \d+ in its"):
        rt.check_layout()
    with pytest.raises(c.BindingError, match="slip_kalman_out_t is .* bytes in the library"):
        rt.check(rt.ffi.typeof(rt.lib.slip_ekf_step).args[5].item)  # what an EKF runner checks


def test_c_builds_on_first_use_and_says_what_it_lacks(tmp_path, monkeypatch):
    """A generated folder of its own (single_wheel, EKF only): built on first use, said on the log;
    quiet when up to date; a model or an estimator it lacks, and no cmake / no compiler, one line each."""
    import io
    import sys

    from slipest.models import get_model

    gen, folder = tmp_path / "gen", tmp_path / "build"
    p = run([sys.executable, "-m", "slipest", "codegen", "--model", "single_wheel", "--estimators", "ekf",
             "--precision", "double", "--out", gen])
    assert p.returncode == 0, p.stderr
    log = io.StringIO()
    rt = c.load("double", gen, folder, log=log)
    assert log.getvalue() == f"building the C runtime (double) in {folder} ...\n"
    again = io.StringIO()
    runtime.build("double", gen, build_dir=folder, log=again)
    assert again.getvalue() == ""
    sw, sk = get_model("single_wheel"), get_model("skid_steer")
    assert rt.descriptor(sw).nx == sw.nx
    b = {"generated": gen, "build_dir": folder}
    c.EKF(sw, **b).reset(x0=np.zeros(sw.nx))
    with pytest.raises(c.BindingError, match="no usable generated ukf for single_wheel"):
        c.UKF(sw, **b)
    with pytest.raises(c.BindingError, match="model skid_steer: not in the C runtime built from .*single_wheel"):
        c.EKF(sk, **b)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(c.BindingError, match="^cmake not found: the C runtime needs cmake and a C compiler"):
        c.load("double", gen, tmp_path / "other")
    monkeypatch.undo()
    monkeypatch.setenv("CC", "no-such-cc")
    with pytest.raises(runtime.RuntimeBuildError, match=r"^no-such-cc not found: .*a C compiler \(no-such-cc\)"):
        runtime.build("double", gen, build_dir=tmp_path / "other")
    monkeypatch.undo()
    with pytest.raises(runtime.RuntimeBuildError, match="configured with SLIPEST_PRECISION=double, not float"):
        runtime.build("float", gen, build_dir=folder)


@pytest.mark.parametrize("est_name", ["ekf", "ukf", "smo"])
def test_replay_diagnostics_match_python_info(builds, tmp_path, est_name):
    """--diagnostics: nis, P diagonal (EKF/UKF) and Lyapunov violations and bounds (SMO) as in step info."""
    sc, est, res = python_run("p001_stop_and_go", est_name)
    if not has_generated(sc.model.name, est_name):
        pytest.skip(f"no generated {est_name}")
    write_log(tmp_path / "log.csv", sc)
    p = run([replay_exe(builds["double"]), "--model", sc.model.name, "--estimator", est_name, "--diagnostics",
             *replay_args(est_name, est), "--out", tmp_path / "out.csv", tmp_path / "log.csv"])
    assert p.returncode == 0, p.stderr
    out = np.genfromtxt(tmp_path / "out.csv", delimiter=",", names=True)
    if est_name == "smo":
        viol = np.column_stack([out[f"violation_{k}"] for k in range(res.info["violation"].shape[1])])
        bound = np.column_stack([out[f"bound_{k}"] for k in range(res.info["bound"].shape[1])])
        assert np.all(np.isnan(viol[0]))
        np.testing.assert_array_equal(viol[1:], res.info["violation"])
        assert np.abs(bound[1:] - res.info["bound"]).max() <= TOL_DOUBLE
    else:
        assert np.isnan(out["nis"][0])
        assert np.abs(out["nis"][1:] - res.info["nis"]).max() <= TOL_DOUBLE
        pd = np.column_stack([out[f"P_{n}"] for n in sc.model.states])
        assert np.abs(pd[1:] - res.info["P_diag"]).max() <= TOL_DOUBLE


def test_replay_reads_the_compare_csv(builds, tmp_path):
    """The CSV `slipest compare` writes (t, u_*, z_*, true_*, estimator columns) replays as it is."""
    from slipest.codegen.runtime import slip_replay_args
    from slipest.compare import ScenarioResult, build_report, write_csv
    from slipest.models.estimator import default_tuning

    sc, est, res = python_run("p001_stop_and_go", "ekf")
    path = tmp_path / "compare.csv"
    write_csv(path, ScenarioResult(sc, {"ekf": res}))
    p = run([replay_exe(builds["double"]), *slip_replay_args(est), "--out", tmp_path / "out.csv", path])
    assert p.returncode == 0, p.stderr
    t, X, status = read_replay(tmp_path / "out.csv", sc.model)
    assert X.shape == res.x.shape
    # exact values and the run's settings (the scenario's R differs from the model's default): parity
    assert np.abs(X - res.x).max() <= TOL_DOUBLE
    # the command compare's report gives is this one
    report, _ = build_report([ScenarioResult(sc, {"ekf": res}, {"ekf": est})], ["compare"])
    r_values = ",".join(repr(float(v)) for v in est.tuning.r)
    assert " ".join(slip_replay_args(est)[:4]) in report and f"--r {r_values}" in report
    assert not np.array_equal(est.tuning.r, default_tuning(sc.model).r)  # the setting the CSV cannot carry


# -- slip_replay error paths --------------------------------------------------------------------

GOOD_HEADER = "t,u_w_l,u_w_r,z_X,z_Y,z_phi"
GOOD_ROWS = ["0,1,1,0,0,0", "0.02,1,1,0.003,0,0", "0.04,1,1,0.006,,nan"]


def bad_cases():
    """(name, csv text, expected line, expected column, words in the message)."""
    return [
        ("not_a_number", [GOOD_HEADER, GOOD_ROWS[0], "0.02,1,abc,0.003,0,0"], 3, 8, "u_w_r"),
        ("field_count", [GOOD_HEADER, GOOD_ROWS[0], "0.02,1,1,0.003,0"], 3, 16, "fields"),
        ("missing_column", ["t,u_w_l,z_X,z_Y,z_phi", GOOD_ROWS[0]], 1, 1, "u_w_r"),
        ("time_not_increasing", [GOOD_HEADER, GOOD_ROWS[0], "0,1,1,0,0,0"], 3, 1, "increase"),
        ("nan_input", [GOOD_HEADER, GOOD_ROWS[0], "0.02,nan,1,0,0,0"], 3, 6, "non-finite"),
        ("inf_measurement", [GOOD_HEADER, GOOD_ROWS[0], "0.02,1,1,inf,0,0"], 3, 10, "infinite"),
        ("empty_time", [GOOD_HEADER, GOOD_ROWS[0], ",1,1,0,0,0"], 3, 1, "t:"),
        ("no_rows", [GOOD_HEADER], 1, 1, "no data rows"),
        ("late_error", [GOOD_HEADER] + GOOD_ROWS + ["0.06,1,1,x,0,0"], 5, 10, "z_X"),
    ]


@pytest.mark.parametrize("case", bad_cases(), ids=lambda c: c[0])
def test_replay_rejects_malformed_csv(builds, tmp_path, case):
    name, lines, line, col, words = case
    log = tmp_path / f"{name}.csv"
    log.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.csv"
    p = run([replay_exe(builds["double"]), "--model", "skid_steer", "--estimator", "ekf", "--out", out, log])
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith(f"{log}:{line}:{col}: "), p.stderr
    assert words in p.stderr
    assert not out.exists() and not Path(f"{out}.tmp").exists()


def test_replay_good_csv_and_masked_values(builds, tmp_path):
    log = tmp_path / "good.csv"
    log.write_text("\n".join([GOOD_HEADER] + GOOD_ROWS) + "\n")
    out = tmp_path / "out.csv"
    p = run([replay_exe(builds["double"]), "--model", "skid_steer", "--estimator", "ekf", "--out", out, log])
    assert p.returncode == 0, p.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "t,X,Y,phi,i_l,i_r,alpha,status"
    assert len(lines) == 4


@pytest.mark.parametrize("args,words", [
    (["--model", "nope", "--estimator", "ekf"], "unknown model"),
    (["--model", "skid_steer", "--estimator", "pf"], "--estimator"),
    (["--model", "skid_steer", "--estimator", "ekf", "--r", "1,2"], "--r"),
    (["--model", "skid_steer", "--estimator", "ekf", "--q", "1,x,3,4,5,6"], "--q"),
])
def test_replay_rejects_bad_options(builds, tmp_path, args, words):
    log = tmp_path / "good.csv"
    log.write_text("\n".join([GOOD_HEADER] + GOOD_ROWS) + "\n")
    out = tmp_path / "out.csv"
    p = run([replay_exe(builds["double"]), *args, "--out", out, log])
    assert p.returncode == 2
    assert words in p.stderr
    assert not out.exists()


def test_replay_rejected_step_keeps_state_and_exits_3(builds, tmp_path):
    """A step the runtime rejects (here: a dt and wheel speeds outside their physical range) keeps the
    state, status < 0, exit 3."""
    log = tmp_path / "overflow.csv"
    log.write_text("\ufeff" + "\r\n".join([GOOD_HEADER, GOOD_ROWS[0], "1e300,1e300,1e300,0,0,0", "1e300,1,1,0,0,0",
                                            "2e300,1,1,0,0,0"]) + "\r\n")
    out = tmp_path / "out.csv"
    p = run([replay_exe(builds["double"]), "--model", "skid_steer", "--estimator", "ekf", "--out", out, log])
    assert p.returncode == 2 and ":4:1: " in p.stderr  # 1e300 twice: time must increase
    log.write_text("\ufeff" + "\r\n".join([GOOD_HEADER, GOOD_ROWS[0], "1e300,1e300,1e300,0,0,0",
                                            "2e300,1,1,0,0,0"]) + "\r\n")
    p = run([replay_exe(builds["double"]), "--model", "skid_steer", "--estimator", "ekf", "--out", out, log])
    assert p.returncode == 3, p.stderr
    rows = [r.split(",") for r in out.read_text().splitlines()[1:]]
    assert len(rows) == 3
    from slipest.models.status import ERRORS

    rng = next(e.value for e in ERRORS if e.name == "RANGE")
    assert rows[1][1:-1] == rows[0][1:-1] and int(rows[1][-1]) == rng  # SLIP_ERR_RANGE, state kept


def test_replay_predicts_from_the_last_accepted_step_after_a_rejection(builds, tmp_path):
    """After a rejected step the state is the last accepted row's: the next step predicts over the time
    since then, as slipest estimate's loop and slipest.c's run(keep_rejected=True) do."""
    from slipest import c
    from slipest.models import get_model

    model = get_model("skid_steer")
    t = np.arange(8) * 0.02
    U = np.tile([3.0, 3.2], (8, 1))
    U[3] = [1e300, 1e300]  # outside the input range: rejected, state kept
    Z = np.column_stack([0.45 * t, 0.01 * t, 0.02 * t])
    log = tmp_path / "log.csv"
    log.write_text("t,u_w_l,u_w_r,z_X,z_Y,z_phi\n" + "".join(",".join(repr(float(v)) for v in row) + "\n"
                                                         for row in np.column_stack([t, U, Z])))
    p = run([replay_exe(builds["double"]), "--model", "skid_steer", "--estimator", "ekf", "--out",
             tmp_path / "out.csv", log])
    assert p.returncode == 3, p.stderr
    _, X, status = read_replay(tmp_path / "out.csv", model)
    assert status[3] < 0 and np.all(status[[0, 1, 2, 4, 5, 6, 7]] >= 0)
    keep = np.arange(8) != 3  # the log without the rejected row: predicts from row 2 to row 4
    ref = c.EKF(model).run(t[keep], U[keep], Z[keep])
    np.testing.assert_array_equal(X[4:], ref.x[3:])


def test_replay_keeps_an_existing_output_on_error(builds, tmp_path):
    log = tmp_path / "bad.csv"
    log.write_text("\n".join([GOOD_HEADER, GOOD_ROWS[0], "0.02,1,1,0,0"]) + "\n")
    out = tmp_path / "out.csv"
    out.write_text("previous\n")
    p = run([replay_exe(builds["double"]), "--model", "skid_steer", "--estimator", "ekf", "--out", out, log])
    assert p.returncode == 2
    assert out.read_text() == "previous\n"


# -- C unit tests (ctest), plain and under ASan/UBSan ----------------------------------------------

@pytest.mark.parametrize("precision", ["double", "float"])
def test_ctest(builds, precision):
    p = run(["ctest", "--output-on-failure"], cwd=builds[precision])
    assert p.returncode == 0, p.stdout + p.stderr
    assert "100% tests passed" in p.stdout


def _sanitizers_work(tmp: Path) -> bool:
    src = tmp / "probe.c"
    src.write_text("int main(void) { return 0; }\n")
    p = run(["cc", "-fsanitize=address,undefined", src, "-o", tmp / "probe"])
    return p.returncode == 0 and run([tmp / "probe"]).returncode == 0


def test_sanitizers(tmp_path_factory):
    """The C unit tests and a replay under -fsanitize=address,undefined (any report fails)."""
    tmp = tmp_path_factory.mktemp("asan")
    if not _sanitizers_work(tmp):
        pytest.skip("the compiler cannot build/run -fsanitize=address,undefined programs here")
    flags = "-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
    cfg = run(["cmake", "-S", RUNTIME, "-B", tmp / "build", "-DCMAKE_BUILD_TYPE=Debug", f"-DCMAKE_C_FLAGS={flags}",
               f"-DCMAKE_EXE_LINKER_FLAGS={flags}", f"-DSLIPEST_GENERATED_DIR={GENERATED}"])
    assert cfg.returncode == 0, cfg.stdout + cfg.stderr
    b = run(["cmake", "--build", tmp / "build", "-j", str(os.cpu_count() or 2)])
    assert b.returncode == 0, b.stdout + b.stderr
    p = run(["ctest", "--output-on-failure"], cwd=tmp / "build")
    assert p.returncode == 0, p.stdout + p.stderr
    sc = scenarios.make_scenario("p001_stop_and_go", duration=4.0)
    write_log(tmp / "log.csv", sc)
    for est in generated_estimators():
        if not has_generated(sc.model.name, est):
            continue
        p = run([tmp / "build" / "slip_replay", "--model", sc.model.name, "--estimator", est,
                 "--out", tmp / f"{est}.csv", tmp / "log.csv"])
        assert p.returncode == 0, p.stderr
    # the CSV reader on mutated logs: exit 0, 2 or 3, never a crash or a sanitizer report, no FILE.tmp left
    rng = np.random.default_rng(0)
    base = (tmp / "log.csv").read_bytes()[:4000]
    alphabet = b"0123456789.,-+eEnaNI \r\n\t\x00\xff\"x"
    for i in range(150):
        data = bytearray(base)
        for _ in range(int(rng.integers(1, 12))):
            pos = int(rng.integers(0, len(data)))
            op = int(rng.integers(0, 3))
            ch = alphabet[int(rng.integers(0, len(alphabet)))]
            if op == 0:
                data[pos] = ch
            elif op == 1:
                data.insert(pos, ch)
            else:
                del data[pos]
        if i % 25 == 0:
            data = data[: int(rng.integers(0, len(data)))]  # truncated
        f = tmp / "fuzz.csv"
        f.write_bytes(bytes(data))
        out = tmp / "fuzz_out.csv"
        if out.exists():
            out.unlink()
        est = ("ekf", "ukf", "smo")[i % 3]
        p = run([tmp / "build" / "slip_replay", "--model", sc.model.name, "--estimator", est, "--out", out, f])
        assert p.returncode in (0, 2, 3), (i, p.returncode, p.stderr[-2000:])
        assert "runtime error" not in p.stderr and "Sanitizer" not in p.stderr, p.stderr[-2000:]
        assert not Path(f"{out}.tmp").exists()
        assert out.exists() == (p.returncode != 2)


# -- slip_bench, install + find_package ---------------------------------------------------------

def test_bench_prints_table_and_json(builds, tmp_path):
    import json

    js = tmp_path / "bench.json"
    p = run([builds["double"] / "slip_bench", "--iterations", "200", "--warmup", "10", "--json", js])
    assert p.returncode == 0, p.stderr
    assert "| model | estimator | median ns | p99 ns | max ns |" in p.stdout
    data = json.loads(js.read_text())
    got = {(r["model"], r["estimator"]) for r in data["results"]}
    for est in generated_estimators():
        for path in GENERATED.glob(f"slip_*_{est}_d.c"):
            model = path.name[len("slip_"):-len(f"_{est}_d.c")]
            assert (model, est) in got
    assert all(0 <= r["median_ns"] <= r["p99_ns"] <= r["max_ns"] for r in data["results"])
    p = run([builds["double"] / "slip_bench", "--iterations", "0"])
    assert p.returncode == 2


@pytest.mark.parametrize("precision", ["double", "float"])
def test_install_and_find_package(builds, tmp_path, precision):
    prefix = tmp_path / "prefix"
    p = run(["cmake", "--install", builds[precision], "--prefix", prefix])
    assert p.returncode == 0, p.stdout + p.stderr
    assert (prefix / "include" / "slipest" / "slipest.h").exists()
    cons = tmp_path / "consumer"
    cfg = run(["cmake", "-S", RUNTIME / "examples" / "consumer", "-B", cons, f"-DCMAKE_PREFIX_PATH={prefix}",
               "-DCMAKE_BUILD_TYPE=Release"])
    assert cfg.returncode == 0, cfg.stdout + cfg.stderr
    assert f"precision {precision}" in cfg.stdout
    b = run(["cmake", "--build", cons])
    assert b.returncode == 0, b.stdout + b.stderr
    r = run([cons / "consumer"])
    assert r.returncode == 0, r.stderr
    assert "ekf after 100 steps" in r.stdout


def test_built_with_both_compilers(builds):
    """The strict build above used gcc (double) and, when installed, clang (float)."""
    ids = {p: (b / "CMakeCache.txt").read_text() for p, b in builds.items()}
    assert "CMAKE_C_COMPILER:" in ids["double"]
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        assert shutil.which("clang"), "CI: clang missing (./tasks test installs it: scripts/install-test-tools.sh)"
    if shutil.which("clang"):
        assert "clang" in [l for l in ids["float"].splitlines() if l.startswith("CMAKE_C_COMPILER:")][0]


def test_cache_variables_select_models_and_estimators(tmp_path):
    """SLIPEST_MODELS / SLIPEST_ESTIMATORS compile a subset; unknown names fail at configure time."""
    cfg = run(["cmake", "-S", RUNTIME, "-B", tmp_path / "b", f"-DSLIPEST_GENERATED_DIR={GENERATED}",
               "-DSLIPEST_MODELS=skid_steer", "-DSLIPEST_ESTIMATORS=ekf"])
    assert cfg.returncode == 0, cfg.stdout + cfg.stderr
    b = run(["cmake", "--build", tmp_path / "b", "-j", str(os.cpu_count() or 2)])
    assert b.returncode == 0, b.stdout + b.stderr
    p = run(["ctest", "--output-on-failure"], cwd=tmp_path / "b")
    assert p.returncode == 0, p.stdout + p.stderr
    log = tmp_path / "good.csv"
    log.write_text("\n".join([GOOD_HEADER] + GOOD_ROWS) + "\n")
    ok = run([tmp_path / "b" / "slip_replay", "--model", "skid_steer", "--estimator", "ekf", "--out",
              tmp_path / "o.csv", log])
    assert ok.returncode == 0, ok.stderr
    no_ukf = run([tmp_path / "b" / "slip_replay", "--model", "skid_steer", "--estimator", "ukf", "--out",
                  tmp_path / "u.csv", log])
    assert no_ukf.returncode == 2 and "SLIP_ERR_MODEL" in no_ukf.stderr
    assert not (tmp_path / "u.csv").exists()
    other = run([tmp_path / "b" / "slip_replay", "--model", "single_wheel", "--estimator", "ekf", "--out",
                 tmp_path / "w.csv", log])
    assert other.returncode == 2 and "unknown model" in other.stderr
    for var, bad in (("SLIPEST_MODELS", "nope"), ("SLIPEST_ESTIMATORS", "nope"), ("SLIPEST_PRECISION", "half")):
        c = run(["cmake", "-S", RUNTIME, "-B", tmp_path / f"bad_{var}", f"-DSLIPEST_GENERATED_DIR={GENERATED}",
                 f"-D{var}={bad}"])
        assert c.returncode != 0 and var in c.stderr, c.stderr
    c = run(["cmake", "-S", RUNTIME, "-B", tmp_path / "bad_dir", f"-DSLIPEST_GENERATED_DIR={tmp_path}"])
    assert c.returncode != 0 and "slip_model_types.h" in c.stderr


def test_public_header_is_documented():
    """Every function, type and enum value of slipest.h carries a Doxygen comment."""
    import re

    text = (RUNTIME / "include" / "slipest" / "slipest.h").read_text()
    lines = text.splitlines()
    missing = []
    for i, line in enumerate(lines):
        is_proto = None if line.startswith("typedef") else re.match(r"^[a-z_][a-z0-9_ \*]*\b(slip_[a-z0-9_]+)\(", line)
        is_type = re.match(r"^typedef .*\b(slip_[a-z0-9_]+_t);", line) or re.match(r"^} (slip_[a-z0-9_]+_t);", line)
        if not (is_proto or is_type):
            continue
        name = (is_proto or is_type).group(1)
        if is_type and ("/**<" in line or line.startswith("}")):
            # a struct/enum closing line: its opening typedef line must be documented
            if line.startswith("}"):
                j = max(k for k in range(i) if lines[k].startswith("typedef"))
                if "*/" not in lines[j - 1]:
                    missing.append(name)
            continue
        if "*/" not in lines[i - 1] and "/**<" not in line:
            missing.append(name)
    assert not missing, f"undocumented in slipest.h: {missing}"
    for m in re.finditer(r"^\s+(SLIP_[A-Z_]+) = -?\d+,?(.*)$", text, re.M):
        assert "/**<" in m.group(2), f"enum value {m.group(1)} has no /**< comment"


# -- MHE: C runtime vs the Python runner, and the Python windows vs IPOPT --------------------------

#: MHE parity runs (s): shorter than DURATION, the Python runner and IPOPT are the slow part.
MHE_DURATION = 4.0
#: IPOPT (the reference oracle, exact Hessian, interior point) vs the converged GN window solutions.
TOL_MHE_IPOPT = 1e-6


@pytest.fixture(scope="module")
def mhe_generated() -> Path:
    """generated/, which holds the MHE's stage functions for every model."""
    assert list(GENERATED.glob("slip_*_mhe_d.c")), "generated/ has no MHE (slipest codegen --model all)"
    return GENERATED


@pytest.fixture(scope="module")
def mhe_build(builds):
    return builds["double"]


@pytest.fixture(scope="module")
def mhe_build_float(builds):
    return builds["float"]


_MHE_CACHE: dict = {}


def mhe_python_run(scenario: str, **options):
    """(scenario, MHE runner, RunResult, windows): Estimator.run of the Python MHE (the compare tuning),
    with every step's window NLP (MHE.last_window) recorded."""
    key = (scenario, tuple(sorted(options.items())))
    if key not in _MHE_CACHE:
        from slipest.compare import build_estimator as build
        from slipest.models.mhe import MHE

        sc = scenarios.make_scenario(scenario, duration=MHE_DURATION)
        est = build("mhe", sc)
        if options:
            est = MHE(sc.model, est.tuning, **options)
        windows = []
        step = est.step

        def recording_step(*a, **kw):
            r = step(*a, **kw)
            windows.append(est.last_window())
            return r

        est.step = recording_step
        res = est.run(sc.t, sc.U, sc.Z, mask=sc.mask)
        _MHE_CACHE[key] = (sc, est, res, windows)
    return _MHE_CACHE[key]


def _check_mhe_parity(sc, res, out):
    """C MHE run == Python MHE run; also the same Gauss-Newton path: iterations, convergence and active
    bounds equal at every step."""
    m = sc.model
    conv = out.info["converged"]
    both = np.concatenate([[True], conv & res.info["converged"]])
    d = _state_diff(m, out.x, res.x)
    assert d[both].max() <= TOL_DOUBLE, f"converged steps: max abs difference {d[both].max():.3g}"
    assert_run_parity(m, out, res)  # fallback steps too: the EKF's estimate
    return out.info["iterations"], conv


def mhe_c_run(sc, est, build: Path, generated: Path, precision: str = "double"):
    return c_runner(est, build, precision, generated).run(sc.t, sc.U, sc.Z, mask=sc.mask)


@pytest.mark.parametrize("scenario", scenarios.SCENARIOS)
def test_mhe_c_parity(mhe_build, mhe_generated, scenario):
    """C MHE == Python MHE (same tuning, N, tol, bounds): every state <= 1e-9, same status bits, same
    Gauss-Newton iteration count and convergence flag at every step, same active bounds."""
    sc, est, res, _ = mhe_python_run(scenario)
    iters, conv = _check_mhe_parity(sc, res, mhe_c_run(sc, est, mhe_build, mhe_generated))
    assert conv.mean() >= 0.95, f"only {conv.mean():.1%} of the windows converged"


@pytest.mark.parametrize("scenario", scenarios.SCENARIOS)
def test_mhe_windows_match_ipopt(scenario):
    """Every window the Python MHE reports converged agrees with IPOPT's solution of the same NLP
    (solve_window_ipopt from the same warm start) to 1e-6, on every node. The C runtime solves the same
    windows (same data, same warm start: test_mhe_c_parity checks its estimates, iteration counts
    and convergence flags equal Python's to 1e-9), so its converged windows agree with IPOPT to
    1e-6 + 1e-9 as well."""
    from slipest.models.mhe import solve_window_ipopt

    sc, est, res, windows = mhe_python_run(scenario)
    assert len(windows) == sc.t.size - 1
    worst, n = 0.0, 0
    for k, w in enumerate(windows):
        if not w.converged:
            continue
        X, solved, st = solve_window_ipopt(sc.model, w)
        assert solved, f"window {k}: IPOPT {st['return_status']}"
        worst = max(worst, float(_state_diff(sc.model, X.T, w.X.T).max()))
        n += 1
    assert n >= 0.95 * len(windows)
    assert worst <= TOL_MHE_IPOPT, f"{scenario}: GN vs IPOPT max abs difference {worst:.3g} over {n} windows"


def test_mhe_c_parity_with_fallbacks(mhe_build, mhe_generated):
    """A small iteration budget: some windows do not converge; C and Python fall back to the EKF estimate
    at the same steps (SLIP_WARN_NOT_CONVERGED = Status.NOT_CONVERGED) and agree everywhere else."""
    sc, est, res, _ = mhe_python_run("p001_stop_and_go", max_iter=2)
    out = mhe_c_run(sc, est, mhe_build, mhe_generated)
    iters, conv = _check_mhe_parity(sc, res, out)
    assert 0 < np.count_nonzero(~conv) < conv.size
    assert np.all(iters <= 2)
    assert np.all((out.status[1:] & 4 != 0) == ~conv)


def test_mhe_c_parity_with_other_vehicle_parameters(mhe_build, mhe_generated):
    """The MHE with model parameters other than the defaults: C == Python to 1e-9, same GN path."""
    sc = other_vehicle(scenarios.make_scenario("p001_stop_and_go", duration=MHE_DURATION))
    est = build_estimator("mhe", sc)
    res = est.run(sc.t, sc.U, sc.Z, mask=sc.mask)
    _check_mhe_parity(sc, res, mhe_c_run(sc, est, mhe_build, mhe_generated))


def test_mhe_c_parity_other_window_and_rti(mhe_build, mhe_generated):
    """N is a run-time setting of the C MHE (its code does not depend on it): N = 10 and the real-time
    iteration mode (MHEOptions.rti, one iteration per step) equal Python's to 1e-9 with the same
    iteration counts and flags; a window beyond the build's buffers or IPOPT is a BindingError."""
    from slipest.models.mhe import MHE

    sc, est, _, _ = mhe_python_run("p001_gradual_cornering")
    for opts in ({"N": 10}, {"rti": True}):
        py = MHE(sc.model, est.tuning, **opts)
        res = py.run(sc.t, sc.U, sc.Z, mask=sc.mask)
        iters, conv = _check_mhe_parity(sc, res, mhe_c_run(sc, py, mhe_build, mhe_generated))
        assert np.array_equal(iters, res.info["iterations"]) and conv.all()
    m = sc.model
    b = {"generated": mhe_generated, "build_dir": mhe_build}
    n_max = c.from_python(MHE(m), **b).runtime.lib.slip_mhe_horizon_max()
    with pytest.raises(c.BindingError, match=f"holds windows N = 1 to {n_max}, not {n_max + 1}"):
        c.from_python(MHE(m, N=n_max + 1), **b)
    with pytest.raises(c.BindingError, match="Gauss-Newton solver, not 'ipopt'"):
        c.from_python(MHE(m, solver="ipopt"), **b)


def test_mhe_ctest_with_generated_mhe(mhe_build):
    """The C unit tests on a build that has the MHE (fallback with max_iter 1, rejected steps keep the window)."""
    p = run(["ctest", "--output-on-failure"], cwd=mhe_build)
    assert p.returncode == 0, p.stdout + p.stderr


def test_mhe_ctest_float_with_generated_mhe(mhe_build_float):
    """The C unit tests on a float build with the MHE: among them test_mhe_local_origin, a float MHE at
    4096 m giving the slips, iterations and convergence decisions of one at the origin bit for bit
    (SLIP_LOCAL_ORIGIN)."""
    p = run(["ctest", "--output-on-failure"], cwd=mhe_build_float)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "test_runtime (float)" in run([mhe_build_float / "tests" / "test_runtime"]).stdout


#: Float MHE at its default tol (MHEOptions.float_tol, 1e-5) against the double Python MHE at the same tol, on the inputs the
#: float build receives (t, u, z rounded to float32, as TOL_FLOAT_REL's runs): no fallback on any
#: scenario (before the local origin and the float line-search allowance of mhe.c: 31-143 per scenario)
#: and the slips within TOL_FLOAT_REL's 1e-4 of Python's relative to max |slip|. Measured on these 4 s
#: runs (scripts/mhe_float.py --tol 1e-5 --python-tol 1e-5): <= 3.0e-5 (p001_stop_and_go).
MHE_FLOAT_TOL = MHEOptions().float_tol


@pytest.mark.parametrize("scenario", scenarios.SCENARIOS)
def test_mhe_float_c_converges(mhe_build_float, mhe_generated, scenario):
    """The float C MHE (SLIP_LOCAL_ORIGIN, float line-search allowance) at its default tol (the runner of
    a default Python MHE: MHEOptions.float_tol): every window converges (2.0-2.2 iterations per step)
    and the slips follow the double Python MHE's at that tol."""
    from slipest.models.mhe import MHE

    sc = scenarios.make_scenario(scenario, duration=MHE_DURATION)
    for a in (sc.t, sc.U, sc.Z):
        a[...] = a.astype(np.float32)
    tuning = build_estimator("mhe", sc).tuning
    res = MHE(sc.model, tuning, tol=MHE_FLOAT_TOL).run(sc.t, sc.U, sc.Z, mask=sc.mask)
    assert res.info["converged"].all()
    cr = c_runner(MHE(sc.model, tuning), mhe_build_float, "float", mhe_generated)
    assert cr._est.tol == np.float32(MHE_FLOAT_TOL)  # the float tol, not the double 1e-7, reached the C
    out = cr.run(sc.t, sc.U, sc.Z, mask=sc.mask)
    conv = out.info["converged"]
    assert conv.all(), f"{np.count_nonzero(~conv)} of {conv.size} float windows fell back"
    assert out.info["iterations"].mean() <= 2.5
    m = sc.model
    d = _state_diff(m, out.x, res.x)[:, m.slip_index].max()
    rel = d / np.abs(res.x[:, m.slip_index]).max()
    print(f"{scenario}: float MHE slips vs Python: {d:.2g} abs, {rel:.2g} relative")
    assert rel <= TOL_FLOAT_REL["mhe"], f"float MHE slips {rel:.3g} relative from Python's"


def test_mhe_bench_and_horizon(mhe_build, tmp_path):
    """slip_bench times the MHE step (with its iterations per step); --horizon checks the generated N."""
    import json

    js = tmp_path / "bench.json"
    p = run([mhe_build / "slip_bench", "--iterations", "100", "--warmup", "5", "--json", js])
    assert p.returncode == 0, p.stderr
    rows = [r for r in json.loads(js.read_text())["results"] if r["estimator"] == "mhe"]
    assert rows and all(1 <= r["iterations_mean"] <= r["iterations_max"] <= 10 for r in rows)
    log = tmp_path / "good.csv"
    log.write_text("\n".join([GOOD_HEADER] + GOOD_ROWS) + "\n")
    bad = run([replay_exe(mhe_build), "--model", "skid_steer", "--estimator", "mhe", "--horizon", "700", "--out",
               tmp_path / "o.csv", log])
    assert bad.returncode == 2 and "holds N from 1 to 20, not 700" in bad.stderr
    ok = run([replay_exe(mhe_build), "--model", "skid_steer", "--estimator", "mhe", "--horizon", "7", "--out",
              tmp_path / "o.csv", log])
    assert ok.returncode == 0, ok.stderr


def test_mhe_sanitizers(mhe_generated, tmp_path_factory):
    """The MHE under -fsanitize=address,undefined: the C unit tests and a replay (one model, the EKF it
    needs and the MHE only: SLIPEST_ESTIMATORS=ekf;mhe)."""
    tmp = tmp_path_factory.mktemp("asan_mhe")
    if not _sanitizers_work(tmp):
        pytest.skip("the compiler cannot build/run -fsanitize=address,undefined programs here")
    flags = "-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
    cfg = run(["cmake", "-S", RUNTIME, "-B", tmp / "build", "-DCMAKE_BUILD_TYPE=Debug", f"-DCMAKE_C_FLAGS={flags}",
               f"-DCMAKE_EXE_LINKER_FLAGS={flags}", f"-DSLIPEST_GENERATED_DIR={mhe_generated}",
               "-DSLIPEST_MODELS=skid_steer", "-DSLIPEST_ESTIMATORS=ekf;mhe"])
    assert cfg.returncode == 0, cfg.stdout + cfg.stderr
    b = run(["cmake", "--build", tmp / "build", "-j", str(os.cpu_count() or 2)])
    assert b.returncode == 0, b.stdout + b.stderr
    p = run(["ctest", "--output-on-failure"], cwd=tmp / "build")
    assert p.returncode == 0, p.stdout + p.stderr
    from slipest.models.mhe import MHE

    sc = scenarios.make_scenario("p001_stop_and_go", duration=MHE_DURATION)
    res = MHE(sc.model).run(sc.t, sc.U, sc.Z, mask=sc.mask)  # the runner's defaults: slip_replay's without options
    write_log(tmp / "log.csv", sc)
    p = run([tmp / "build" / "slip_replay", "--model", sc.model.name, "--estimator", "mhe", "--out", tmp / "m.csv",
             tmp / "log.csv"])
    assert p.returncode == 0, p.stderr
    _, X, status = read_replay(tmp / "m.csv", sc.model)
    assert _state_diff(sc.model, X, res.x).max() <= TOL_DOUBLE
    np.testing.assert_array_equal(status, res.status)
    no_ukf = run([tmp / "build" / "slip_replay", "--model", "skid_steer", "--estimator", "ukf", "--out",
                  tmp / "u.csv", tmp / "log.csv"])
    assert no_ukf.returncode == 2 and "SLIP_ERR_MODEL" in no_ukf.stderr


def test_mhe_defaults_match_python_defaults(mhe_build, mhe_generated, tmp_path):
    """Without settings (slipest.c None, slip_replay without options) the C MHE takes every setting from
    the descriptor's mhe_defaults (written from MHEOptions): the Python MHE(model) defaults, step by
    step; slip_replay's run (with its --diagnostics columns) is the binding's, bit for bit."""
    from slipest.models.mhe import MHE

    sc = scenarios.make_scenario("p001_gradual_cornering", duration=2.0)
    res = MHE(sc.model).run(sc.t, sc.U, sc.Z, mask=sc.mask)
    out = c.MHE(sc.model, generated=mhe_generated, build_dir=mhe_build).run(sc.t, sc.U, sc.Z, mask=sc.mask)
    _check_mhe_parity(sc, res, out)
    write_log(tmp_path / "log.csv", sc)
    p = run([replay_exe(mhe_build), "--model", sc.model.name, "--estimator", "mhe", "--diagnostics",
             "--out", tmp_path / "out.csv", tmp_path / "log.csv"])
    assert p.returncode == 0, p.stderr
    csv = np.genfromtxt(tmp_path / "out.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(np.column_stack([csv[n] for n in sc.model.states]), out.x)
    np.testing.assert_array_equal(csv["status"].astype(int), out.status)
    for k in ("iterations", "converged", "cost", "n_active"):
        np.testing.assert_array_equal(csv[k][1:], np.asarray(out.info[k], dtype=float))


LOWPASS_DRIVER = r"""
#include <stdio.h>
#include "slipest/slipest.h"
int main(void)
{
    double fc, dt;
    int order, method, i;
    while (scanf("%lf %lf %d %d", &fc, &dt, &order, &method) == 4) {
        slip_real_t c[SLIP_LPF_NC_MAX];
        slip_status_t s = slip_lowpass_design((slip_real_t)fc, (slip_real_t)dt, order, (slip_lpf_method_t)method, c);
        printf("%d", (int)s);
        for (i = 0; s == SLIP_OK && i < order * order + order; ++i) {
            printf(" %.17g", (double)c[i]);
        }
        printf("\n");
    }
    return 0;
}
"""


@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_lowpass_design_equals_python_control(builds, tmp_path, precision):
    """slip_lowpass_design (slip_real_t arithmetic, no libm) against python-control's design, the reference:
    double to 1e-12 (relative, at least absolute) on every order, method, cut-off and dt of the grid;
    float (designed in float) to 1e-5."""
    from slipest.models.smo import FILTER_METHODS, design_lowpass

    build = builds[precision]
    src = tmp_path / "lowpass_driver.c"
    src.write_text(LOWPASS_DRIVER)
    exe = tmp_path / "lowpass_driver"
    cc = run([COMPILERS[precision], "-O2", "-o", exe, src, "-I", RUNTIME / "include", "-I", build / "include",
              "-I", GENERATED, build / "libslipest_runtime.a", "-lm"])
    assert cc.returncode == 0, cc.stdout + cc.stderr
    cases = [(fc, dt, order, method) for fc in (0.1, 0.5, 2.0, 10.0) for dt in (0.001, 0.01, 0.05, 0.2)
             for order in (1, 2, 3, 4) for method in range(len(FILTER_METHODS))]
    p = run([exe], input="".join(f"{fc!r} {dt!r} {o} {m}\n" for fc, dt, o, m in cases))
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == len(cases)
    worst = 0.0
    for (fc, dt, order, method), line in zip(cases, lines):
        status, *vals = line.split()
        assert status == "0", (fc, dt, order, method, line)
        want = design_lowpass(fc, dt, order, FILTER_METHODS[method]).coefficients  # the descriptor's numbering
        got = np.array([float(v) for v in vals])
        err = float(np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want))))
        worst = max(worst, err)
        # float: each squaring of the scaled exponential doubles the rounding (wc dt = 12.6: 5 squarings)
        assert err <= (1e-5 if precision == "float" else 1e-12), (fc, dt, order, method, got, want)
    print(f"lowpass {precision}: worst relative difference to python-control {worst:.2e}")


# ------------------------------------------------------------------------------------------------
# Issue 15: covariances positive definite by construction, the sideslip in its range


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("est_name", ["ekf", "ukf"])
def test_outages_keep_the_covariance_positive_definite(builds, tmp_path, precision, est_name):
    """600 s at 1.5 m/s with GNSS outages of 60-80 s (scenarios.outage_drive): before the square-root
    filters the float EKF rejected 1,742 of these 12,000 steps as not positive definite (a negative
    variance accepted after an outage, every later fix rejected). Now every step is accepted, with every
    variance and factor pivot > 0."""
    sc = scenarios.outage_drive(600.0, seed=1)
    write_log(tmp_path / "log.csv", sc)
    out = tmp_path / "out.csv"
    p = run([replay_exe(builds[precision]), "--model", "skid_steer", "--estimator", est_name, "--diagnostics",
             "--out", out, tmp_path / "log.csv"])
    assert p.returncode == 0, p.stderr
    d = np.genfromtxt(out, delimiter=",", names=True)
    assert np.all(d["status"] >= 0)
    assert np.all(d["min_pivot"][1:] > 0)
    for name in sc.model.states:
        assert np.all(d[f"P_{name}"][1:] > 0), name


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("est_name", ["ekf", "ukf"])
def test_sideslip_stays_in_its_range_after_an_outage_c(builds, tmp_path, precision, est_name):
    """The C filters as tests/test_filters.py's Python ones: paper 001's radical cornering with a 30 s
    outage (the UKF's sideslip settled near -pi in 2 of 3 seeds before): alpha within the slip bounds
    at every step, back at the truth at the end."""
    for seed in range(3):
        sc = scenarios.make_scenario("p001_radical_cornering", seed=seed, duration=90.0)
        off = (sc.t >= 20) & (sc.t < 50)
        sc.mask[off], sc.Z[off] = 0, np.nan
        write_log(tmp_path / "log.csv", sc)
        out = tmp_path / "out.csv"
        p = run([replay_exe(builds[precision]), "--model", "skid_steer", "--estimator", est_name, "--out", out,
                 tmp_path / "log.csv"])
        assert p.returncode == 0, p.stderr
        alpha = np.genfromtxt(out, delimiter=",", names=True)["alpha"]
        lo, hi = sc.model.slip_bounds()
        k = sc.model.state_index("alpha")
        assert np.all(alpha >= np.float32(lo[k])) and np.all(alpha <= np.float32(hi[k]))
        assert abs(alpha[-1] - sc.x_true[-1, k]) < 0.05, (seed, alpha[-1])


def test_mhe_outages_keep_the_arrival_covariance_positive_definite(mhe_build_float, tmp_path):
    """The float MHE over the outage drive at its default tol: its arrival EKF's covariance stays positive
    definite, so no step is rejected (before the square-root EKF, 3,390 of these 12,000 steps were), and
    the window converges on the steps with a fix (at the double default tol 1e-7 it fell back on 31 % of
    them; docs/bench/outage-runs.md)."""
    sc = scenarios.outage_drive(600.0, seed=1)
    write_log(tmp_path / "log.csv", sc)
    out = tmp_path / "out.csv"
    p = run([replay_exe(mhe_build_float), "--model", "skid_steer", "--estimator", "mhe",
             "--diagnostics", "--out", out, tmp_path / "log.csv"])
    assert p.returncode == 0, p.stderr
    csv = np.genfromtxt(out, delimiter=",", names=True)
    assert np.all(csv["status"] >= 0)
    fix = sc.mask[1:, 0] == 1
    fell_back = csv["converged"][1:] == 0
    assert np.count_nonzero(fell_back & fix) <= 0.01 * np.count_nonzero(fix), np.count_nonzero(fell_back & fix)
