#!/usr/bin/env python3
"""The shipped MHE (the runtime's slip_mhe_step: projected Gauss-Newton over the generated stage
functions, the window's block-tridiagonal system factorised node by node), converged and in its
real-time iteration mode, per MHE step, against casadi's own ``nlpsol('sqpmethod', {qpsol: 'qrqp'})``
generated to C on the same windows, interleaved in the same run.

Not a test: it prints figures. Skid-steer, N = 20 (the MHE runner's default), double, gcc -O2.

1. Windows from real runs: the Python MHE (``MHE(model, tuning)`` with the scenario's measurement
   noise as R, as ``slipest.compare.build_estimator``) on ``p001_gradual_cornering`` and
   ``p001_stop_and_go``; every window's data and warm start ``X0`` are kept; IPOPT
   (:func:`slipest.models.mhe.solve_window_ipopt`) solves each window as the reference.
2. Ours: the runtime's own ``slip_mhe_step`` (runtime_c/src/mhe.c over generated/), through
   ``slipest.c`` with the Python runner's settings, converged and with ``rti=True`` (one Gauss-Newton
   iteration per step): each recording stepped in one C loop (``run(..., timed=True)``), every step timed in C
   with clock_gettime(CLOCK_MONOTONIC); ``--reps`` passes over the recordings per run, a step's time
   the median over the passes. A step is the whole of it: the arrival-cost EKF step, the window shift
   and warm start, the Gauss-Newton iterations.
3. Peer: the same window NLP (same x, p, bounds, warm start) through ``nlpsol('sqpmethod')`` with
   ``qrqp``, generated to C (CodeGenerator.add of the solver) and timed per window solve by a small C
   driver (clock_gettime), ``--peer-reps`` repetitions per window.
4. ``--runs`` rounds, each one run of ours (converged), ours (RTI) and the peer, one after the other
   (the machine is shared and noisy: a ratio within a round compares the same machine state); a run's
   median/p99/max are over the steps (windows); the table quotes the median over the rounds of each,
   and the ratios peer / ours per round and their median.

Usage::

    .venv/bin/python scripts/bench_mhe_c.py [--duration S] [--runs 5] [--reps 20] [--peer-reps 3]
        [--build-dir DIR] [--no-peer] [--ipopt-every 1]

The peer's objects are kept in the build folder (default build/bench_mhe_c), the runtime's build is
cached under build/ (slipest.c), so a second invocation does not recompile.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from slipest import c
from slipest.models.estimator import Status, Tuning, default_tuning
from slipest.models.mhe import _PARAM_NAMES, MHE, _residual, _symbols, solve_window_ipopt
from slipest.models.scenarios import make_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("p001_gradual_cornering", "p001_stop_and_go")
CFLAGS = ["-O2", "-std=c99", "-D_POSIX_C_SOURCE=199309L"]

#: The peer's timing driver: each window solved by the generated sqpmethod from the clipped warm start.
PEER_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "defs.h"

#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int long long int
#endif

int peer(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int peer_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w);
int peer_checkout(void);
void peer_release(int mem);
void peer_incref(void);

static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static int cmp(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : x > y;
}

/* window data (doubles): X0 (NV), then the parameters in casadi order; lb and ub (NX each) at LB_OFF */
int main(int argc, char** argv) {
  FILE* f; int nwin, w, r, i, reps, mem;
  double *data, *times;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  const casadi_real **parg; casadi_real **pres; casadi_int* piw; casadi_real* pw;
  static casadi_real x[NV], xs[NV], fval, lbx[NV], ubx[NV], pv[NP_PEER];
  if (argc < 4) { fprintf(stderr, "usage: peer_bench data.bin out.bin reps\n"); return 2; }
  reps = atoi(argv[3]);
  f = fopen(argv[1], "rb");
  if (!f || fread(&nwin, sizeof nwin, 1, f) != 1) return 3;
  data = malloc(sizeof(double) * (size_t)nwin * WIN_DOUBLES);
  if (fread(data, sizeof(double), (size_t)nwin * WIN_DOUBLES, f) != (size_t)nwin * WIN_DOUBLES) return 3;
  fclose(f);
  times = malloc(sizeof(double) * (size_t)reps);
  f = fopen(argv[2], "wb");
  peer_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  parg = malloc(sizeof(void*) * sz_arg); pres = malloc(sizeof(void*) * sz_res);
  piw = malloc(sizeof(casadi_int) * (sz_iw + 1)); pw = malloc(sizeof(double) * (sz_w + 1));
  peer_incref();
  mem = peer_checkout();
  for (w = 0; w < nwin; ++w) {
    const double* d = data + (size_t)w * WIN_DOUBLES;
    const double* lbp = d + LB_OFF;
    for (i = 0; i < NV; ++i) { lbx[i] = lbp[i % NX]; ubx[i] = lbp[NX + i % NX]; }
    memcpy(pv, d + NV, sizeof pv);
    for (i = 0; i < (int)sz_arg; ++i) parg[i] = 0;
    for (i = 0; i < (int)sz_res; ++i) pres[i] = 0;
    parg[1] = pv; parg[2] = lbx; parg[3] = ubx;
    pres[0] = x; pres[1] = &fval;
    for (r = 0; r < reps; ++r) {
      double t0;
      for (i = 0; i < NV; ++i) xs[i] = d[i] < lbx[i] ? lbx[i] : (d[i] > ubx[i] ? ubx[i] : d[i]);
      parg[0] = xs;
      t0 = now_us();
      peer(parg, pres, piw, pw, mem);
      times[r] = now_us() - t0;
    }
    qsort(times, (size_t)reps, sizeof(double), cmp);
    fwrite(&times[reps / 2], sizeof(double), 1, f);
    fwrite(x, sizeof(double), NV, f);
  }
  peer_release(mem);
  fclose(f);
  return 0;
}
"""


def scenario_tuning(sc) -> Tuning:
    d = default_tuning(sc.model)
    return Tuning(d.process_std, tuple(float(s) for s in sc.meas_std), d.init_std)


def angle_diff(model, A, B):
    D = np.abs(np.asarray(A) - np.asarray(B))
    ang = model.angle_state_mask
    D[ang] = np.abs(np.arctan2(np.sin(D[ang]), np.cos(D[ang])))
    return D


def collect(duration, ipopt_every):
    """Real runs of the Python MHE: (model, mhe, recordings [(sc, Python RunResult)], windows [(scenario,
    window, (X_ipopt, solved) or None)])."""
    recs, wins = [], []
    model = mhe = None
    for name in SCENARIOS:
        sc = make_scenario(name, duration=duration) if duration else make_scenario(name)
        model = sc.model
        mhe = MHE(model, scenario_tuning(sc))
        mhe.reset(sc.x_true[0])
        xs, status = [sc.x_true[0]], [0]
        for k in range(1, sc.t.size):
            r = mhe.step(sc.U[k], sc.Z[k], sc.t[k] - sc.t[k - 1], sc.mask[k])
            xs.append(r.x)
            status.append(int(r.status))
            w = mhe.last_window()
            ref = None
            if ipopt_every and (k - 1) % ipopt_every == 0:
                X_ip, solved, _ = solve_window_ipopt(model, w)
                ref = (X_ip, solved)
            wins.append((name, w, ref))
        recs.append((sc, np.array(xs), np.array(status)))
    return model, mhe, recs, wins


def window_vector(w):
    return np.concatenate([np.asarray(w.X0, float).reshape(-1, order="F")]
                          + [np.asarray(a, float).reshape(-1, order="F") for a in w.params()])


def peer_solver(model, N):
    """The window NLP for casadi's sqpmethod + qrqp (same variables, parameters and bounds as ours).

    Exact Hessian (sqpmethod's default). Tolerances tol_pr = 1e-8, tol_du = 1e-6 (the gradient of this
    unscaled cost is ~1e3-1e8 times a state error, so 1e-6 on it is tight): on a sample of these
    windows 3.35 SQP iterations, within 3e-8 of our GN solution; 1e-10/1e-10 took 4.65 iterations for
    the same answer (1e-9), and hit small-step exits (Search_Direction_Becomes_Too_Small, counted as
    solved here, its x is the converged one) more often."""
    X, p = _symbols(model, N)
    res = _residual(model, N, X, p)
    nlp = {"x": ca.vec(X), "p": ca.vertcat(*[ca.vec(a) for a in p]), "f": 0.5 * ca.dot(res, res)}
    opts = {"qpsol": "qrqp", "print_time": False, "print_header": False, "print_iteration": False,
            "print_status": False, "max_iter": 50, "tol_pr": 1e-8, "tol_du": 1e-6, "min_step_size": 1e-16,
            "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                              "error_on_fail": False}, "error_on_fail": False}
    return ca.nlpsol("peer", "sqpmethod", nlp, opts)


def build_peer(build_dir: Path, mhe, nwin_doubles: int):
    """The peer's generated solver and its timing driver, compiled (objects cached by content hash)."""
    model, N = mhe.model, mhe.N
    nv = model.nx * (N + 1)
    src = build_dir / "src"
    src.mkdir(parents=True, exist_ok=True)
    cgp = ca.CodeGenerator("peer.c", {"with_header": False})
    cgp.add(peer_solver(model, N))
    cgp.generate(str(src) + "/")
    _, params = _symbols(model, N)
    lb_off = nv + sum(a.numel() for a in params[: _PARAM_NAMES.index("lb")])  # ub follows lb
    defs = "\n".join([f"#define NX {model.nx}", f"#define NV {nv}", f"#define WIN_DOUBLES {nwin_doubles}",
                      f"#define NP_PEER {nwin_doubles - nv}", f"#define LB_OFF {lb_off}", ""])
    (src / "defs.h").write_text(defs)
    (src / "peer_driver.c").write_text(PEER_DRIVER)
    objs, info = [], {"peer_c_kB": (src / "peer.c").stat().st_size / 1e3}
    for name in ("peer.c", "peer_driver.c"):
        text = (src / name).read_bytes() + (src / "defs.h").read_bytes()
        h = hashlib.sha256(text + " ".join(CFLAGS).encode()).hexdigest()[:16]
        obj = build_dir / f"{name[:-2]}-{h}.o"
        if not obj.exists():
            t0 = time.perf_counter()
            subprocess.run(["gcc", *CFLAGS, "-c", str(src / name), "-I", str(src), "-o", str(obj)], check=True)
            info[f"compile_{name}_s"] = time.perf_counter() - t0
        objs.append(str(obj))
    exe = build_dir / "peer_bench"
    subprocess.run(["gcc", *CFLAGS, *objs, "-o", str(exe), "-lm"], check=True)
    return exe, info


def run_peer(exe, data_path, out_path, reps, nwin, nv):
    subprocess.run([str(exe), str(data_path), str(out_path), str(reps)], check=True)
    raw = np.fromfile(out_path, dtype=float).reshape(nwin, 1 + nv)
    return raw[:, 0], raw[:, 1:]


def run_ours(cr, recs, reps):
    """One run of the C MHE over the recordings, ``reps`` passes: (us per step (median over the passes),
    the last pass's RunResults)."""
    passes, last = [], None
    for _ in range(reps):
        last = [cr.run(sc.t, sc.U, sc.Z, sc.mask, x0=sc.x_true[0], timed=True) for sc, _, _ in recs]
        passes.append(np.concatenate([r.info["step_ns"] for r in last]))
    return np.median(np.array(passes), axis=0) * 1e-3, last


def pct(a, q):
    return float(np.percentile(a, q))


def newest_node(w) -> int:
    return int(np.count_nonzero(w.node)) - 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=0.0, help="scenario length (s); 0: the full scenarios")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--reps", type=int, default=20, help="passes over the recordings per run (ours)")
    ap.add_argument("--peer-reps", type=int, default=3)
    ap.add_argument("--ipopt-every", type=int, default=1, help="IPOPT on every k-th window (0: none)")
    ap.add_argument("--build-dir", type=Path, default=ROOT / "build" / "bench_mhe_c")
    ap.add_argument("--no-peer", action="store_true")
    a = ap.parse_args(argv)
    lines = []

    def say(text=""):
        print(text, flush=True)
        lines.append(text)

    t0 = time.perf_counter()
    model, mhe, recs, wins = collect(a.duration, a.ipopt_every)
    N, nv = mhe.N, model.nx * (mhe.N + 1)
    say(f"windows: {len(wins)} ({', '.join(SCENARIOS)}), collected with IPOPT in {time.perf_counter() - t0:.0f} s")
    a.build_dir.mkdir(parents=True, exist_ok=True)
    cr = c.from_python(mhe)
    cr_rti = c.from_python(MHE(model, mhe.tuning, rti=True))
    if not a.no_peer:
        vecs = np.array([window_vector(w) for _, w, _ in wins])
        data_path = a.build_dir / "windows.bin"
        with open(data_path, "wb") as fh:
            np.array([len(wins)], dtype=np.int32).tofile(fh)
            vecs.astype(float).tofile(fh)
        exe, info = build_peer(a.build_dir, mhe, vecs.shape[1])

    # the rounds: ours converged, ours RTI, the peer, one after the other
    runs, runs_rti, pruns = [], [], []
    for _ in range(a.runs):
        runs.append(run_ours(cr, recs, a.reps))
        runs_rti.append(run_ours(cr_rti, recs, a.reps))
        if not a.no_peer:
            pruns.append(run_peer(exe, data_path, a.build_dir / "out_peer.bin", a.peer_reps, len(wins), nv))
    last = runs[-1][1]
    status = np.concatenate([r.status[1:] for r in last])
    x_c = np.concatenate([r.x[1:] for r in last])
    iters = np.concatenate([r.info["iterations"] for r in last])
    conv = np.concatenate([r.info["converged"] for r in last])
    held = (status & int(Status.SLIP_HELD)) != 0
    x_py = np.concatenate([x[1:] for _, x, _ in recs])
    py_diff = float(np.max(angle_diff(model, x_c.T, x_py.T)))
    conv_py = np.array([w.converged for _, w, _ in wins])
    iters_py = np.array([w.iterations for _, w, _ in wins])
    ip_diff, n_cmp, n_ip_solved = 0.0, 0, 0
    for i, (_, w, ref) in enumerate(wins):
        if ref is None:
            continue
        n_ip_solved += int(ref[1])
        if ref[1] and conv[i] and not held[i]:  # the estimate is the newest node of the window solution
            ip_diff = max(ip_diff, float(np.max(angle_diff(model, x_c[i], ref[0][:, newest_node(w)]))))
            n_cmp += 1
    x_rti = np.concatenate([r.x[1:] for r in runs_rti[-1][1]])
    conv_rti = np.concatenate([r.info["converged"] for r in runs_rti[-1][1]])
    rti_diff = angle_diff(model, x_rti.T, x_c.T)

    def figs(times):
        return {"median": statistics.median(pct(t, 50) for t in times),
                "p99": statistics.median(pct(t, 99) for t in times),
                "max": statistics.median(float(np.max(t)) for t in times)}

    ours, rti = figs([r[0] for r in runs]), figs([r[0] for r in runs_rti])
    per_it = [r[0] / np.maximum(iters, 1) for r in runs]
    say(f"ours: slip_mhe_step, converged {int(conv.sum())}/{len(wins)} (Python {int(conv_py.sum())}), iterations "
          f"mean {iters.mean():.2f} (Python {iters_py.mean():.2f}), max {iters.max()}, us per step and iteration "
          f"median {statistics.median(pct(p, 50) for p in per_it):.2f}")
    say(f"agreement: C vs Python MHE {py_diff:.1e} ({'ok' if py_diff <= 1e-9 else 'OVER'} <= 1e-9); C vs IPOPT "
          f"{ip_diff:.1e} ({'ok' if ip_diff <= 1e-6 else 'OVER'} <= 1e-6) on {n_cmp} windows (IPOPT solved "
          f"{n_ip_solved}; converged, no slip held)")
    say(f"RTI: step taken on {int(conv_rti.sum())}/{conv_rti.size}; |RTI - converged| slips max "
          f"{rti_diff[model.slip_index].max():.1e}, median {np.median(rti_diff[model.slip_index]):.1e}")

    def per_run(rs):
        return "; ".join(f"{pct(r[0], 50):.1f}/{pct(r[0], 99):.1f}/{np.max(r[0]):.1f}" for r in rs)

    say("ours per run (median/p99/max us): " + per_run(runs))
    say("ours RTI per run (median/p99/max us): " + per_run(runs_rti))
    pit = [0]
    if pruns:
        peer = figs([r[0] for r in pruns])
        Xp = pruns[-1][1]
        pd = max(float(np.max(angle_diff(model, Xp[i].reshape(model.nx, N + 1, order="F")[:, newest_node(w)],
                                          x_c[i]))) for i, (_, w, _) in enumerate(wins) if conv[i] and not held[i])
        # peer iterations: the same solver in Python on the same windows (the C does not report them)
        ps = peer_solver(model, N)
        pit = []
        for _, w, _ in wins[:: max(1, len(wins) // 200)]:
            v = window_vector(w)
            lbx, ubx = np.tile(w.lb, N + 1), np.tile(w.ub, N + 1)
            ps(x0=np.clip(v[:nv], lbx, ubx), p=v[nv:], lbx=lbx, ubx=ubx)
            pit.append(ps.stats()["iter_count"])
        say(f"peer: {info['peer_c_kB']:.0f} kB of C, iterations mean {np.mean(pit):.2f} (sample of {len(pit)} "
              f"windows, Python), |peer - ours| at the newest node {pd:.1e}")
        say("peer per run (median/p99/max us): " + per_run(pruns))
        ratios = [pct(p[0], 50) / pct(o[0], 50) for p, o in zip(pruns, runs)]
        ratios_rti = [pct(p[0], 50) / pct(o[0], 50) for p, o in zip(pruns, runs_rti)]
        say("same-round ratio peer/ours median (converged): " + ", ".join(f"{x:.1f}x" for x in ratios))
        say("same-round ratio peer/ours median (RTI): " + ", ".join(f"{x:.1f}x" for x in ratios_rti))
    say()
    say("| MHE step (generated C, gcc -O2) | median us/step | p99 | max | iterations mean/max |")
    say("|---|---|---|---|---|")
    say(f"| slip_mhe_step: EKF arrival step + projected GN to convergence (ours) | {ours['median']:.1f} | "
          f"{ours['p99']:.1f} | {ours['max']:.1f} | {iters.mean():.2f}/{iters.max()} |")
    say(f"| slip_mhe_step, real-time iteration (ours, rti) | {rti['median']:.1f} | {rti['p99']:.1f} | "
          f"{rti['max']:.1f} | 1/1 |")
    if pruns:
        say(f"| sqpmethod + qrqp window solve (peer) | {peer['median']:.1f} | {peer['p99']:.1f} | {peer['max']:.1f} | "
              f"{np.mean(pit):.2f}/{np.max(pit)} |")
        say(f"\nratio peer/ours, median over {a.runs} rounds of the same-round ratios: converged "
              f"{statistics.median(ratios):.1f}x (median), RTI {statistics.median(ratios_rti):.1f}x; of the "
              f"rounds' medians: converged {peer['median'] / ours['median']:.1f}x, p99 {peer['p99'] / ours['p99']:.1f}x")
    say(f"(ours: median over {a.runs} rounds of each step's median over {a.reps} passes; peer: each window's "
          f"median over {a.peer_reps} repetitions)")
    return 0


if __name__ == "__main__":
    import docpage  # scripts/docpage.py: the docs page of what this prints
    sys.exit(docpage.main(main, "mhe-c", "MHE in C against casadi's sqpmethod + qrqp generated to C"))
