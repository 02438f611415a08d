"""The health rules (slipest.models.health): chi-square quantiles against scipy, the gated EKF against
a textbook gated Kalman filter in numpy, re-opening and divergence on a GNSS jump, the MHE's gate, the
SMO's gate on the simulator (not our model) with a GNSS jump and without, and the C runtime's gate,
divergence bits and counters against the Python reference (double and float)."""

from __future__ import annotations

import dataclasses
import functools
import shutil

import numpy as np
import pytest
from scipy import stats

from slipest.models import Model, get_model, scenarios
from slipest.models.ekf import EKF
from slipest.models.estimator import Status
from slipest.models.health import HealthOptions, chi2_quantile, divergence_constants, gate_thresholds
from slipest.models.mhe import MHE
from slipest.models.smo import SMO, SMOOptions, smo_gate_function
from slipest.models.ukf import UKF

from test_filters import C_LIN, D_LIN, LIN_TUNING, Linear4, linear_run, rk4_linear


def test_chi2_quantile_against_scipy():
    for p in (0.9, 0.99, 0.999, 0.9999):
        for k in (1, 2):
            assert chi2_quantile(p, k) == pytest.approx(stats.chi2.ppf(p, k), rel=1e-12)
    for k in range(3, 600):  # Wilson-Hilferty: as the module docstring says
        assert chi2_quantile(0.999, k) == pytest.approx(stats.chi2.ppf(0.999, k), rel=0.018 if k < 20 else 0.003)
    assert chi2_quantile(1.0, 3) == np.inf


def test_options_are_checked():
    for bad in ({"gate_probability": 0.2}, {"gate_probability": 1.5}, {"reopen_after": 0},
                {"divergence_window": 101}, {"divergence_probability": "x"}):
        with pytest.raises(ValueError):
            HealthOptions(**bad)


@dataclasses.dataclass(frozen=True)
class Linear4Grouped(Linear4):
    """Linear4 with p and p + b one group (correlated through p), a alone."""

    name = "linear4_grouped"
    measurement_groups = (("p", "pb"),)


def textbook_gated_kf(x, P, u, z, mask, dt, q, r, groups, gate_p, reopen, consecutive):
    """A textbook linear Kalman filter with a per-group chi-square gate (scipy's quantiles) and the
    re-opening rule, written from the rule's statement in numpy: (x, P, mask used)."""
    Phi, Gam = rk4_linear(dt)
    x = Phi @ x + Gam @ u
    P = Phi @ P @ Phi.T + np.diag(q) * dt
    y = z - C_LIN @ x - D_LIN @ u
    S = C_LIN @ P @ C_LIN.T + np.diag(r)
    used = mask.copy()
    idx = np.flatnonzero(mask == 1)
    if idx.size:
        nis_full = y[idx] @ np.linalg.solve(S[np.ix_(idx, idx)], y[idx])
        present = [[j for j in g if mask[j] == 1] for g in groups]
        if nis_full > min(stats.chi2.ppf(gate_p, len(pg)) for pg in present if pg):
            for gi, pg in enumerate(present):
                if not pg:
                    continue
                nis_g = y[pg] @ np.linalg.solve(S[np.ix_(pg, pg)], y[pg])
                if nis_g <= stats.chi2.ppf(gate_p, len(pg)):
                    consecutive[gi] = 0
                elif consecutive[gi] < reopen:
                    consecutive[gi] += 1
                    used[pg] = 0
        else:
            for gi, pg in enumerate(present):
                if pg:
                    consecutive[gi] = 0
    idx = np.flatnonzero(used == 1)
    if idx.size:
        H = C_LIN[idx]
        K = np.linalg.solve(H @ P @ H.T + np.diag(r[idx]), H @ P).T
        x = x + K @ y[idx]
        P = (np.eye(4) - K @ H) @ P
    return x, P, used


def test_gated_ekf_equals_textbook_gated_kalman_filter():
    m = Model(Linear4Grouped())
    groups = [list(g) for g in m.measurement_groups]
    assert groups == [[0, 1], [2]]
    rng = np.random.default_rng(5)
    samples = linear_run(rng)
    for k in range(40, len(samples), 37):  # outliers: a spike in p, or in a
        samples[k][1][0 if k % 2 else 2] += 4.0
    for k in range(300, 330):  # a lasting jump of p + b: rejected reopen_after times, then followed
        samples[k][1][1] += 3.0
    opts = HealthOptions(reopen_after=5)
    ekf = EKF(m, LIN_TUNING, health=opts)
    x0 = np.array([0.5, -0.2, 0.1, 0.3])
    ekf.reset(x0)
    x, P, consecutive = x0.copy(), LIN_TUNING.p0.copy(), [0, 0]
    gated = 0
    for u, z, dt, mask in samples:
        res = ekf.step(u, z, dt, mask)
        x, P, used = textbook_gated_kf(x, P, u, np.nan_to_num(z), mask, dt, LIN_TUNING.q, LIN_TUNING.r, groups,
                                       opts.gate_probability, opts.reopen_after, consecutive)
        np.testing.assert_array_equal(res.info["mask_used"], used)
        assert bool(res.status & Status.GATED) == bool(np.any(used != mask))
        np.testing.assert_allclose(res.x, x, atol=1e-9)
        gated += int(np.any(used != mask))
    c = ekf.health.summary()
    assert c["gated_steps"] == gated and gated >= 15
    assert c["reopened"] > 0  # the lasting jump was let in after 5 rejections


def gnss_jump(seed=1, jump=5.0, n=30):
    """The stop-and-go scenario with the GNSS X jumping by ``jump`` metres for ``n`` samples mid-run."""
    sc = scenarios.make_scenario("p001_stop_and_go", seed=seed)
    Z = sc.Z.copy()
    k0 = len(sc.t) // 2
    Z[k0:k0 + n, 0] += jump
    return sc, Z, k0


@pytest.mark.parametrize("cls", [EKF, UKF])
def test_a_spike_is_gated_out_and_a_lasting_jump_reopens(cls):
    m = get_model("skid_steer")
    sc, Z, k0 = gnss_jump(n=3)
    gated = cls(m).run(sc.t, sc.U, Z, sc.mask)
    plain = cls(m, health=HealthOptions(gate_probability=1.0)).run(sc.t, sc.U, Z, sc.mask)
    h = gated.health
    assert h["gated_channels"]["X"] == h["gated_channels"]["Y"] == 3 and h["reopened"] == 0
    assert np.all(gated.status[k0:k0 + 3] & Status.GATED)
    # the 5 m spike moves the ungated filter's position by metres, the gated one's not at all
    err = lambda r: np.max(np.abs(r.x[k0:k0 + 10, 0] - sc.x_true[k0:k0 + 10, 0]))  # noqa: E731
    assert err(gated) < 0.1 < 1.0 < err(plain)
    sc, Z, k0 = gnss_jump(n=200)  # a lasting jump: followed after reopen_after rejections
    r = cls(m).run(sc.t, sc.U, Z, sc.mask)
    assert r.health["reopened"] > 0 and r.health["diverged_steps"] > 0
    assert abs(r.x[k0 + 199, 0] - Z[k0 + 199, 0]) < 0.5


def test_divergence_flag_on_an_overconfident_filter():
    """Every std 100 times too small: the NIS is ~1e4 times its chi-square mean, DIVERGED nearly
    everywhere; with the right tuning and no jump it is rare (p = 0.999 per window)."""
    m = get_model("skid_steer")
    sc = scenarios.make_scenario("p001_gradual_cornering", seed=2)
    ok = EKF(m).run(sc.t, sc.U, sc.Z, sc.mask)
    tu = EKF(m).tuning
    bad_tuning = dataclasses.replace(tu, meas_std=tuple(s / 100 for s in tu.meas_std),
                                     process_std=tuple(s / 100 for s in tu.process_std))
    bad = EKF(m, bad_tuning, health=HealthOptions(gate_probability=1.0)).run(sc.t, sc.U, sc.Z, sc.mask)
    n = len(sc.t) - 1
    assert ok.health["diverged_steps"] < 0.05 * n
    assert bad.health["diverged_steps"] > 0.8 * n
    assert bad.health["gated_steps"] == 0


def test_mhe_gates_the_newest_measurement():
    m = get_model("skid_steer")
    sc, Z, k0 = gnss_jump(n=3)
    sl = slice(0, k0 + 40)
    r = MHE(m, N=5, max_iter=4).run(sc.t[sl], sc.U[sl], Z[sl], sc.mask[sl])
    assert r.health["gated_channels"]["X"] == 3 and np.all(r.status[k0:k0 + 3] & Status.GATED)
    np.testing.assert_array_equal(r.info["mask_used"][k0 - 1:k0 + 2, :2], 0)  # info rows are steps 1..
    assert np.max(np.abs(r.x[k0:k0 + 10, 0] - sc.x_true[k0:k0 + 10, 0])) < 0.1


# -- the SMO: its gate on the simulator's vehicle (slipest.models.smo, "Health") --------------------
def sim_jump(name="sim_start_stop", seed=0, jump=3.0, seconds=0.8):
    """A simulator scenario (its own dynamics, not the estimators' model) and its pose fixes with X, Y
    off by ``jump`` metres (diagonally) for ``seconds`` mid-run, as scripts/health_before_after.py."""
    from slipest.models import simulator

    sc = simulator.make_scenario(name, seed=seed)
    Z = sc.Z.copy()
    k0 = sc.K // 2
    k1 = int(np.searchsorted(sc.t, sc.t[k0] + seconds))
    Z[k0:k1, 0:2] += jump / np.sqrt(2)
    return sc, Z, k0, k1


def slip_rmse(sc, x):
    from slipest.compare import defined_samples

    d = defined_samples(sc)
    err = np.concatenate([x[d[:, j], j] - sc.x_true[d[:, j], j] for j in sc.model.slip_index])
    return float(np.sqrt(np.mean(err ** 2)))


def test_smo_gate_nis_is_the_textbook_one():
    """smo_gate's NIS against numpy from its definition (slipest.models.smo, "Health"): e = z - x_pred with
    the observer's own prediction, S = r + var + (G a)^2 / 3, G the rate bound of its gains; both models."""
    sk, sw = get_model("skid_steer"), get_model("single_wheel")
    var, age, dt = np.array([1e-4, 2e-4, 3e-4]), np.array([0.1, 0.0, 0.3]), 0.02
    a = age + dt
    for model, x, u, z, gains, G in (
            (sk, np.array([1.0, -2.0, 3.1, 0.1, 0.2, 0.05]), np.array([6.0, 8.0]), np.array([1.05, -1.9, -3.1]),
             np.array([2.0, 0.6, 3.5, 1.0]), np.array([2.6, 2.6, 3.5])),
            (sw, np.array([1.0, -2.0, 3.0, 0.1, 0.2]), np.array([0.07, 0.4]), np.array([1.05, -1.9, 3.2]),
             np.array([0.2, 0.06, 1.6]), np.array([0.2, 0.2, 1.6]))):
        r = np.full(model.nz, 4e-4)
        gn, cn = (np.array(v).reshape(-1) for v in smo_gate_function(model)(x, u, z, np.ones(model.nz), dt, var, age,
                                                                             gains, r, model.p))
        pred = x[:3].copy()
        if model is sw:  # eq (6)'s known part x_dot (cos phi, sin phi)
            pred[:2] += dt * u[0] * np.array([np.cos(u[1]), np.sin(u[1])])
        e = z - pred
        if model is sk:  # the heading, across +-pi: wrapped
            e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi
        S = r[:3] + var + (G * a) ** 2 / 3
        np.testing.assert_allclose(cn, e * e / S, rtol=1e-12)
        np.testing.assert_allclose(gn, [cn[0] + cn[1], cn[2]], rtol=1e-12)
    ff = np.array(smo_gate_function(sk, feedforward=True)(x := np.array([1.0, -2.0, 0.3, 0.1, 0.2, 0.05]),
                                                          [6.0, 8.0], x[:3], np.ones(3), dt, var, age,
                                                          [2.0, 0.6, 3.5, 1.0], np.full(3, 4e-4), sk.p)[1])
    e = dt * np.array(sk.f_cont(x, [6.0, 8.0], sk.p)).reshape(-1)[:3]  # with feedforward: the model's motion
    np.testing.assert_allclose(ff.reshape(-1), e * e / (4e-4 + var + (np.array([2.6, 2.6, 3.5]) * a) ** 2 / 3),
                               rtol=1e-12)


@pytest.mark.parametrize("profile", ["full", "lean"])
def test_smo_gates_a_gnss_jump_in_the_simulator(profile):
    """A 3 m GNSS jump for 0.8 s: the gate rejects 7 of its 8 fixes (X and Y; the sixth, 0.6 s after the
    last accepted fix, is a move the gains allow: let in, and the next ones held out again) and none
    outside it, and the slip error is less than half of that with the gate off; the clean run is not
    gated at all (0 of its 1499 steps, measured) and the gate changes nothing there."""
    from slipest.compare import build_estimator

    sc, Z, k0, k1 = sim_jump()
    tuning = build_estimator("smo", sc).tuning  # R from the simulated sensors, as slipest compare
    runs = {}
    for label, ZZ in (("clean", sc.Z), ("jump", Z)):
        for p in (1.0, 0.999):
            smo = SMO(sc.model, tuning, options=SMOOptions(profile=profile),
                      health=HealthOptions(gate_probability=p))
            runs[label, p] = smo.run(sc.t, sc.U, ZZ, mask=sc.mask)
    on, off = runs["jump", 0.999], runs["jump", 1.0]
    assert int(np.sum(sc.mask[k0:k1, 0])) == 8
    gated = np.flatnonzero(on.status & Status.GATED)
    assert on.health["gated_channels"]["X"] == on.health["gated_channels"]["Y"] == gated.size == 7
    assert np.all((gated >= k0) & (gated < k1)) and on.health["gated_channels"]["phi"] == 0
    assert on.health["reopened"] == 0 and off.health["gated_steps"] == 0
    assert slip_rmse(sc, on.x) < 0.5 * slip_rmse(sc, off.x)
    assert runs["clean", 0.999].health["gated_steps"] == 0
    np.testing.assert_array_equal(runs["clean", 0.999].x, runs["clean", 1.0].x)
    assert off.health["diverged_steps"] > 0 == runs["clean", 0.999].health["diverged_steps"]


def test_smo_per_call_R_is_the_gates():
    """A per-call R is what the gate reads (the tuning's r for that step)."""
    import dataclasses as dc

    m = get_model("skid_steer")
    sc, Z, k0 = gnss_jump(n=3)
    tu = SMO(m).tuning
    wide = dc.replace(tu, meas_std=tuple(s * 100 for s in tu.meas_std))
    a, b = SMO(m, z0=sc.Z[0]), SMO(m, wide, z0=sc.Z[0])
    for k in range(1, k0 + 3):
        ra = a.step(sc.U[k], Z[k], sc.t[k] - sc.t[k - 1], sc.mask[k], R=wide.r)
        rb = b.step(sc.U[k], Z[k], sc.t[k] - sc.t[k - 1], sc.mask[k])
        np.testing.assert_array_equal(ra.x, rb.x)
        assert ra.info["nis"] == rb.info["nis"]
    assert a.health.counters["gated_steps"] == 0  # 5 m against 2 m std: not gated


# -- the C runtime: the same gate, bits and counters ----------------------------------------------
needs_c = pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("cc") is None,
                             reason="cmake and a C compiler are needed for the C runtime")


@needs_c
@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("name", ["ekf", "ukf", "smo", "mhe"])
def test_c_health_matches_python(name, precision):
    from slipest import c
    from test_runtime_c import has_generated

    m = get_model("skid_steer")
    if name == "mhe" and not has_generated("skid_steer", "mhe"):
        pytest.skip("no generated MHE (slipest codegen --estimators all)")
    sc, Z, k0 = gnss_jump(n=40)
    sl = slice(0, k0 + 120) if name == "mhe" else slice(None)
    t, U, Z, M = sc.t[sl], sc.U[sl], Z[sl], sc.mask[sl]
    if precision == "float":  # the Python reference on what a float API receives
        t, U, Z = (np.asarray(a, np.float32).astype(float) for a in (t, U, Z))
    py = {"ekf": EKF, "ukf": UKF, "smo": SMO, "mhe": MHE}[name](m, health=HealthOptions(reopen_after=7))
    ref = py.run(t, U, Z, M)
    out = c.from_python(py, precision=precision).run(t, U, Z, M)
    if precision == "double":
        assert out.health == ref.health
        np.testing.assert_array_equal(out.status, ref.status)
        np.testing.assert_allclose(out.x, ref.x, atol=1e-9)
    elif name == "mhe":
        # the float MHE stops at a tolerance float can just reach and falls back to its EKF on other
        # steps than the double one (scripts/mhe_float.py), so a gate decision near the threshold can
        # flip and the runs part: the float C MHE is held to the gate working on the jump, not to parity
        assert out.health["gated_channels"]["X"] > 0 and out.health["gated_channels"]["Y"] > 0
        assert out.health["steps"] == ref.health["steps"] and np.all(np.isfinite(out.x))
    else:
        for k in ("gated_channels", "gated_steps", "reopened", "steps"):
            assert out.health[k] == ref.health[k], k
        assert abs(out.health["diverged_steps"] - ref.health["diverged_steps"]) <= 2
        slips = m.slip_index
        scale = np.max(np.abs(ref.x[:, slips]))
        assert np.max(np.abs(out.x[:, slips] - ref.x[:, slips])) <= 1e-3 * scale
    assert ref.health["gated_steps"] > 0 and ref.health["reopened"] > 0


@needs_c
@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("model", ["skid_steer", "skid_steer_gyro_doppler", "single_wheel"])
def test_c_health_quantiles_are_pythons(model, precision):
    """The descriptor's health quantiles are Python's (gate_thresholds, divergence_constants) rounded once
    to the precision, and those are scipy's (exact for 1 and 2 degrees of freedom); the C takes them at
    the default probabilities (0 or their value) and computes others at init (SLIPEST_HEALTH_ANY_PROBABILITY,
    on in this build) to a few float ulp / 1e-12 of Python's quantiles of the probability it computes with."""
    from slipest import c

    m = get_model(model)
    real = np.float64 if precision == "double" else np.float32
    largest = max(len(g) for g in m.measurement_groups)
    ho = HealthOptions()
    # None: the config's 0 members; ho: the default values given
    for opts in (None, ho, HealthOptions(gate_probability=0.99, divergence_probability=0.95),
                 HealthOptions(gate_probability=0.9999, divergence_probability=0.5001)):
        est = c.EKF(m, precision=precision, health=opts)
        d, h = est._desc.health_defaults, est._est.k.health
        assert d.n_gate_threshold == largest
        gate = gate_thresholds(ho.gate_probability, largest)
        div = divergence_constants(ho.divergence_probability)
        assert [d.gate_threshold[k] for k in range(largest)] == [real(v) for v in gate]
        assert [d.divergence_z, d.divergence_z1, d.divergence_chi2_2] == [real(v) for v in div]
        want_scipy = [stats.chi2.ppf(ho.gate_probability, k) for k in range(1, 3)][:largest]
        np.testing.assert_allclose(gate, want_scipy, rtol=1e-13)
        np.testing.assert_allclose(div, [stats.norm.ppf(ho.divergence_probability),
                                         stats.norm.ppf(0.5 + 0.5 * ho.divergence_probability),
                                         stats.chi2.ppf(ho.divergence_probability, 2)], rtol=1e-13)
        got_gate = [h.threshold[k] for k in range(1, largest + 1)]
        got_div = [h.div_z, h.div_z1, h.div_chi2_2]
        assert h.threshold[0] == h.threshold[largest + 1] == np.inf
        if opts in (None, ho):  # the defaults: the descriptor's, bit for bit
            assert got_gate == [real(v) for v in gate] and got_div == [real(v) for v in div]
            continue
        # another probability: the C's quantiles of it in its precision (Acklam + a Halley step)
        pg, pd = (float(real(p)) for p in (opts.gate_probability, opts.divergence_probability))
        rtol = 1e-12 if precision == "double" else 1e-6
        np.testing.assert_allclose(got_gate, gate_thresholds(pg, largest), rtol=rtol)
        np.testing.assert_allclose(got_div, divergence_constants(pd), rtol=rtol)
        assert got_gate != [real(v) for v in gate]


@needs_c
def test_c_without_quantile_code_takes_only_the_defaults(tmp_path):
    """runtime_c built with SLIPEST_HEALTH_ANY_PROBABILITY=OFF (the firmware's build): no erfc, exp or log
    in health.c's object (the ON build has them), and its C unit tests pass, which check that the
    defaults (0 or their value) and 1 (off) are taken, another gate or divergence probability refused
    (SLIP_ERR_ARGUMENT)."""
    import subprocess

    from test_runtime_c import GENERATED, RUNTIME

    quantile_math = {"erfcf", "expf", "logf", "erfc", "exp", "log", "log1p"}
    for flag in ("OFF", "ON"):
        b = tmp_path / flag
        for cmd in (["cmake", "-S", RUNTIME, "-B", b, "-DSLIPEST_PRECISION=float", f"-DSLIPEST_GENERATED_DIR={GENERATED}",
                     "-DSLIPEST_MODELS=skid_steer", "-DSLIPEST_ESTIMATORS=ekf;smo", "-DSLIPEST_BUILD_TOOLS=OFF",
                     f"-DSLIPEST_HEALTH_ANY_PROBABILITY={flag}"],
                    ["cmake", "--build", b, "-j", "2"], ["ctest", "--output-on-failure", "--test-dir", b]):
            p = subprocess.run([str(a) for a in cmd], capture_output=True, text=True)
            assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
        config = (b / "include" / "slipest" / "slipest_config.h").read_text()
        assert f"#define SLIP_HEALTH_ANY_PROBABILITY {int(flag == 'ON')}" in config
        obj = next(b.rglob("health.c.o"))
        nm = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout
        used = {line.split()[-1] for line in nm.splitlines() if line.strip()} & quantile_math
        assert (used == set()) if flag == "OFF" else (used >= {"erfcf", "expf", "logf"}), (flag, used)


@needs_c
@pytest.mark.parametrize("name", ["ekf", "ukf", "smo"])
def test_slip_replay_prints_the_python_counters(name, tmp_path):
    import subprocess

    from slipest.codegen import runtime
    from test_runtime_c import replay_args, write_log

    m = get_model("skid_steer")
    sc, Z, _ = gnss_jump(n=40)
    sc = dataclasses.replace(sc, Z=Z)
    py = {"ekf": EKF, "ukf": UKF, "smo": SMO}[name](m)
    ref = py.run(sc.t, sc.U, sc.Z, sc.mask).health
    exe = runtime.build("double", targets=("slip_replay",)) / "slip_replay"
    write_log(tmp_path / "in.csv", sc)
    p = subprocess.run([str(exe), "--model", "skid_steer", "--estimator", name, *replay_args(name, py),
                        "--out", str(tmp_path / "out.csv"), str(tmp_path / "in.csv")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("health:")][0]
    want = (f"health: steps {ref['steps']}, gated_steps {ref['gated_steps']}, reopened {ref['reopened']}, "
            f"diverged_steps {ref['diverged_steps']}, rejected_steps {ref['rejected_steps']}, "
            f"start_reopened {ref['start_reopened']}, gated_channels "
            + " ".join(f"{n}:{v}" for n, v in ref["gated_channels"].items()))
    assert line == want and ref["gated_steps"] > 0


# -- re-opening a held slip's covariance at a start (HealthOptions.start_reopen_s) ---------------------------

def test_reopen_slip_is_the_prior_in_the_dense_matrix():
    """reopen_slip's factor against the dense rule (slip i's row and column of P set to the prior's), for
    every i of a random positive definite P; in float32 too its factor stays that of a positive definite P."""
    from slipest.models.health import reopen_slip

    rng = np.random.default_rng(3)
    A = rng.standard_normal((7, 7))
    P = A @ A.T + 0.05 * np.eye(7)
    L = np.linalg.cholesky(P)
    for i in range(7):
        L2, P2 = reopen_slip(L, P, i, 0.09)
        want = P.copy()
        want[i, :] = want[:, i] = 0.0
        want[i, i] = 0.09
        np.testing.assert_array_equal(P2, want)
        np.testing.assert_allclose(L2 @ L2.T, want, atol=1e-13)
        assert np.all(np.triu(L2, 1) == 0) and np.all(np.diag(L2) > 0)
        L32, _ = reopen_slip(L.astype(np.float32).astype(float), P, i, 0.09)
        assert np.all(np.linalg.eigvalsh(L32 @ L32.T) > 0)


@functools.cache
def _start_stop(K: int = 420):
    """The simulator's start-stop run (its first start and two stops in K steps), with the tuning of
    slipest compare (slipest.compare.build_estimator)."""
    from slipest.compare import build_estimator
    from slipest.models import simulator

    sc = simulator.make_scenario("sim_start_stop", seed=0)
    tuning = build_estimator("ekf", sc).tuning
    return sc, tuning, (sc.t[:K], sc.U[:K], sc.Z[:K], sc.mask[:K])


@pytest.mark.parametrize("name", ["ekf", "ukf", "mhe"])
def test_a_held_slip_keeps_its_variance_and_reopens_at_a_start(name):
    """While a slip is held (stopped) its variance does not change (no process noise, no gain: what a
    start meets is the variance it had when it stopped); with start_reopen_s, after the step at which it
    is observable again after a held stretch of at least that long (the test's own bookkeeping of the
    rule) its variance is P0's and its cross-covariances 0; shorter stretches re-open nothing."""
    from slipest.models import estimators

    sc, tuning, (t, U, Z, M) = _start_stop()
    m = sc.model
    T = 0.5
    est = estimators.make(name, m, tuning, health=HealthOptions(start_reopen_s=T))
    est.reset(z0=np.where(M[0] == 1, Z[0], np.nan))

    def cov():
        L = est.L if name != "mhe" else est.Lbuf[:, :, est.count - 1]
        return L @ L.T

    held = dict.fromkeys(m.slip_index, 0.0)
    n_held = n_reopened = 0
    for k in range(1, t.size):
        P_before = cov()
        obs = np.asarray(m.observable(est.x, U[k], m.p)).reshape(-1)
        est.step(U[k], Z[k], t[k] - t[k - 1], M[k])
        P = cov()
        for i in m.slip_index:
            if obs[i] == 0:
                n_held += 1
                held[i] += t[k] - t[k - 1]
                assert P[i, i] == pytest.approx(P_before[i, i], rel=1e-12)
                continue
            if held[i] >= T:
                n_reopened += 1
                assert P[i, i] == pytest.approx(tuning.p0[i, i], rel=1e-12)
                assert np.max(np.abs(np.delete(P[i], i))) < 1e-15
            held[i] = 0.0
    assert n_held > 100 and n_reopened >= 3
    assert est.health.counters["start_reopened"] == n_reopened


def test_start_reopen_is_off_by_default_and_checked():
    sc, tuning, (t, U, Z, M) = _start_stop()
    ref = EKF(sc.model, tuning).run(t, U, Z, M)
    never = EKF(sc.model, tuning, health=HealthOptions(start_reopen_s=1e6)).run(t, U, Z, M)
    np.testing.assert_array_equal(ref.x, never.x)
    assert ref.health["start_reopened"] == 0 and HealthOptions().start_reopen_s == np.inf
    for bad in (0, -1.0, float("nan"), "x"):
        with pytest.raises(ValueError, match="start_reopen_s"):
            HealthOptions(start_reopen_s=bad)


@needs_c
@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("name", ["ekf", "ukf", "mhe"])
def test_c_start_reopen_matches_python(name, precision):
    """The C runtime re-opens the same slips at the same steps: double bit for bit, float close."""
    from slipest import c
    from slipest.models import estimators
    from test_runtime_c import has_generated

    sc, tuning, (t, U, Z, M) = _start_stop()
    if name == "mhe" and not has_generated(sc.model.name, "mhe"):
        pytest.skip("no generated MHE (slipest codegen --estimators all)")
    if precision == "float":  # the Python reference on what a float API receives
        t, U, Z = (np.asarray(a, np.float32).astype(float) for a in (t, U, Z))
    py = estimators.make(name, sc.model, tuning, health=HealthOptions(start_reopen_s=0.5))
    ref = py.run(t, U, Z, M)
    out = c.from_python(py, precision=precision).run(t, U, Z, M)
    assert ref.health["start_reopened"] >= 3
    if precision == "double":
        assert out.health == ref.health
        np.testing.assert_array_equal(out.x, ref.x)
        if name != "mhe":
            np.testing.assert_array_equal(out.info["P_diag"], ref.info["P_diag"])
    else:
        assert out.health["start_reopened"] == ref.health["start_reopened"]
        slips = sc.model.slip_index
        if name != "mhe":  # the float MHE falls back on other steps than the double one (test above)
            assert np.max(np.abs(out.x[:, slips] - ref.x[:, slips])) <= 1e-5
        assert np.all(np.isfinite(out.x))


@needs_c
@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_slip_replay_takes_the_health_options(name, tmp_path):
    """slip_replay's --start-reopen and the other health options are the Python runner's HealthOptions:
    the command slipest prints (slip_replay_args) replays a run with start_reopen_s = 0.5 to the same
    counters, the start re-openings among them; the SMO refuses a finite --start-reopen in one line."""
    import subprocess
    import types

    from slipest.codegen import runtime
    from slipest.models import estimators
    from test_runtime_c import write_log

    sc, tuning, (t, U, Z, M) = _start_stop()
    opts = HealthOptions(start_reopen_s=0.5, gate_probability=0.995, divergence_window=15)
    py = estimators.make(name, sc.model, tuning, health=opts)
    ref = py.run(t, U, Z, M).health
    args = runtime.slip_replay_args(py)
    assert args[-6:] == ["--gate-probability", "0.995", "--divergence-window", "15", "--start-reopen", "0.5"]
    exe = runtime.build("double", targets=("slip_replay",)) / "slip_replay"
    write_log(tmp_path / "in.csv", types.SimpleNamespace(model=sc.model, t=t, U=U, Z=Z, mask=M, x_true=np.zeros((len(t), 1))))
    p = subprocess.run([str(exe), *args, "--out", str(tmp_path / "out.csv"), str(tmp_path / "in.csv")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("health:")][0]
    assert f"start_reopened {ref['start_reopened']}," in line and ref["start_reopened"] >= 3
    assert f"gated_steps {ref['gated_steps']}," in line and f"diverged_steps {ref['diverged_steps']}," in line
    p = subprocess.run([str(exe), "--model", "skid_steer", "--estimator", "smo", "--start-reopen", "1",
                        "--out", str(tmp_path / "smo.csv"), str(tmp_path / "in.csv")], capture_output=True, text=True)
    assert p.returncode != 0 and p.stderr.strip().splitlines() == [
        "slip_replay: --start-reopen: the SMO has no covariance to re-open (inf or leave it out)"]


def test_smo_refuses_start_reopen():
    """The SMO has no covariance to re-open: a finite start_reopen_s is refused (Python and C), not ignored."""
    from slipest import c
    from slipest.models.estimator import InputError

    model = get_model("skid_steer")
    with pytest.raises(InputError, match="smo: start_reopen_s = 1 is not used here"):
        SMO(model, health=HealthOptions(start_reopen_s=1.0))
    with pytest.raises(InputError, match="smo \\(C\\): the settings were refused"):
        c.SMO(model, health=HealthOptions(start_reopen_s=1.0))
    c.SMO(model, health=HealthOptions())  # inf (the default): fine
