#!/usr/bin/env python3
"""The shipped MHE (projected Gauss-Newton) generated to C, per MHE step, against casadi's own
``nlpsol('sqpmethod', {qpsol: 'qrqp'})`` generated to C on the same windows.

Not a test: it prints figures. Skid-steer, N = 20 (the MHE runner's default), double, gcc -O2.

1. Windows from real runs: the Python MHE (``MHE(model, tuning)`` with the scenario's measurement
   noise as R, as ``slipest.compare.build_estimator``) on ``p001_gradual_cornering`` and
   ``p001_stop_and_go``; every window's data, warm start ``X0``, and the Python GN solution are kept;
   IPOPT (:func:`slipest.models.mhe.solve_window_ipopt`) solves each window as the reference.
2. Ours: ``mhe_gn_iter`` + ``mhe_gn_backtrack`` generated with casadi.CodeGenerator into a build
   folder as ``slipest codegen`` does it (``ca.cse``, CasADi's NULL guards dropped), with a small C driver running the bounded loop of :func:`projected_gn_loop` (copied
   line by line, defaults of the MHE runner: max_iter, tol, n_ls, ls_beta = 0.5, max_rate = 0.5), each
   full solve (all iterations) timed with clock_gettime(CLOCK_MONOTONIC), ``--reps`` repetitions.
3. Peer: the same window NLP (same x, p, bounds, warm start) through ``nlpsol('sqpmethod')`` with
   ``qrqp``, generated to C (CodeGenerator.add of the solver) and timed by the same driver.
4. The C program is run ``--runs`` times (the machine is shared and noisy); per run, each window's
   time is the median over the repetitions and the run's median/p99/max are over the windows; the
   table quotes the median over the runs of each figure.

Usage::

    .venv/bin/python scripts/bench_mhe_c.py [--duration S] [--runs 5] [--reps 20] [--peer-reps 3]
        [--build-dir DIR] [--no-peer] [--ipopt-every 1]

Compiled objects are cached in the build folder (default /tmp/slipest_bench_mhe_c), keyed by a
hash of the generated C, so a second invocation does not recompile.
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

from slipest.codegen import ctext, generator
from slipest.models.estimator import Tuning, default_tuning
from slipest.models.mhe import MHE, _residual, _symbols, solve_window_ipopt
from slipest.models.scenarios import make_scenario

SCENARIOS = ("p001_gradual_cornering", "p001_stop_and_go")
CFLAGS = ["-O2", "-std=c99", "-D_POSIX_C_SOURCE=199309L"]

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>
#include "defs.h"

#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int long long int
#endif

/* generated functions (casadi API) */
int mhe_gn_iter(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int mhe_gn_iter_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w);
int mhe_gn_backtrack(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int mhe_gn_backtrack_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w);
#if WITH_PEER
int peer(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int peer_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w);
int peer_checkout(void);
void peer_release(int mem);
int peer_alloc_mem(void);
int peer_init_mem(int mem);
void peer_incref(void);
#endif

static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

/* window data layout (doubles): X0, U, DT, Z, M, node, xbar, Pbar, q, r, lb, ub (casadi order) */
static const int in_size[NPAR + 1] = IN_SIZES;

static casadi_real *gw, *bw;
static casadi_int *giw, *biw;
static const casadi_real **garg, **barg;
static casadi_real **gres, **bres;

/* outputs of mhe_gn_iter */
static casadi_real Xn[NV], D[NV], GA[NV], Xa[NV], X[NV], LB[NV], UB[NV];
static casadi_real dec, cost, cost_next, step_inf, pg_inf, alpha, n_active, conv, fa, ok;

/* The loop of slipest.models.mhe.projected_gn_loop, copied. Returns converged; *iters. */
static int gn_solve(const casadi_real* const* par, const casadi_real* X0, double tol, int* iters) {
  int i, n = 0, k, converged = 0, have_prev = 0;
  double prev_step = 0, a, row[NX], prev_row[NX];
  int have_prev_row = 0;
  for (i = 0; i < NV; ++i) { double v = X0[i]; X[i] = v < LB[i] ? LB[i] : (v > UB[i] ? UB[i] : v); }
  garg[0] = X;
  for (i = 0; i < NPAR; ++i) garg[1 + i] = par[i];
  garg[1 + NPAR] = &tol;
  gres[0] = Xn; gres[1] = D; gres[2] = GA; gres[3] = &dec; gres[4] = &cost; gres[5] = &cost_next;
  gres[6] = &step_inf; gres[7] = &pg_inf; gres[8] = &alpha; gres[9] = &n_active; gres[10] = &conv;
  barg[0] = X; barg[1] = D; barg[2] = GA; barg[3] = &dec; barg[4] = &cost; barg[5] = &a;
  for (i = 0; i < NPAR; ++i) barg[6 + i] = par[i];
  bres[0] = Xa; bres[1] = &fa; bres[2] = &ok;
  for (n = 1; n <= MAX_ITER; ++n) {
    int finite = 1;
    mhe_gn_iter(garg, gres, giw, gw, 0);
    for (i = 0; i < NV; ++i) finite &= isfinite(Xn[i]) ? 1 : 0;
    if (!finite || !isfinite(step_inf)) { converged = 0; break; }
    if (alpha == 0.0) {
      a = 1.0;
      for (k = 0; k < N_LS - 1; ++k) {
        a *= LS_BETA;
        mhe_gn_backtrack(barg, bres, biw, bw, 0);
        if (ok != 0.0) { memcpy(Xn, Xa, sizeof Xn); alpha = a; cost_next = fa; break; }
      }
      if (alpha == 0.0) break; /* stalled */
    }
    for (i = 0; i < NX; ++i) row[i] = 0.0;
    for (i = 0; i < NV; ++i) { double s = fabs(Xn[i] - X[i]); if (s > row[i % NX]) row[i % NX] = s; }
    memcpy(X, Xn, sizeof X);
    converged = conv != 0.0 && (!have_prev || step_inf <= MAX_RATE * prev_step || prev_step <= tol);
#if EST_FACTOR_ON
    if (!converged && alpha == 1.0 && have_prev_row) {
      double est = 0.0; int ok_rate = 1;
      for (i = 0; i < NX; ++i) {
        double th;
        if (row[i] == 0.0) continue;
        if (prev_row[i] == 0.0) { ok_rate = 0; break; }
        th = row[i] / prev_row[i];
        if (!(th <= MAX_RATE)) { ok_rate = 0; break; }
        if (th / (1 - th) * row[i] > est) est = th / (1 - th) * row[i];
      }
      converged = ok_rate && est <= EST_FACTOR * tol;
    }
#endif
    if (converged) break;
    prev_step = step_inf; have_prev = 1;
    have_prev_row = alpha == 1.0;
    memcpy(prev_row, row, sizeof row);
  }
  if (n > MAX_ITER) n = MAX_ITER;
  *iters = n;
  return converged;
}

static int cmp(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : x > y;
}

int main(int argc, char** argv) {
  FILE* f; int nwin, w, r, i, reps, which;
  double *data, *times, *tw;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  if (argc < 5) { fprintf(stderr, "usage: bench data.bin out.bin reps gn|peer\n"); return 2; }
  reps = atoi(argv[3]);
  which = strcmp(argv[4], "peer") == 0;
  f = fopen(argv[1], "rb");
  if (!f || fread(&nwin, sizeof nwin, 1, f) != 1) return 3;
  data = malloc(sizeof(double) * (size_t)nwin * WIN_DOUBLES);
  if (fread(data, sizeof(double), (size_t)nwin * WIN_DOUBLES, f) != (size_t)nwin * WIN_DOUBLES) return 3;
  fclose(f);
  times = malloc(sizeof(double) * (size_t)reps);
  tw = malloc(sizeof(double) * (size_t)nwin * 2);
  f = fopen(argv[2], "wb");
  if (!which) {
    mhe_gn_iter_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    garg = malloc(sizeof(void*) * sz_arg); gres = malloc(sizeof(void*) * sz_res);
    giw = malloc(sizeof(casadi_int) * (sz_iw + 1)); gw = malloc(sizeof(double) * (sz_w + 1));
    mhe_gn_backtrack_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    barg = malloc(sizeof(void*) * sz_arg); bres = malloc(sizeof(void*) * sz_res);
    biw = malloc(sizeof(casadi_int) * (sz_iw + 1)); bw = malloc(sizeof(double) * (sz_w + 1));
    for (w = 0; w < nwin; ++w) {
      const double* d = data + (size_t)w * WIN_DOUBLES;
      const casadi_real* par[NPAR];
      const double* p = d + NV; int iters = 0, conv_ = 0;
      for (i = 0; i < NPAR; ++i) { par[i] = p; p += in_size[1 + i]; }
      /* lb, ub: the last two parameters (nx each), tiled over the nodes */
      for (i = 0; i < NV; ++i) { LB[i] = par[NPAR - 2][i % NX]; UB[i] = par[NPAR - 1][i % NX]; }
      for (r = 0; r < reps; ++r) {
        double t0 = now_us();
        conv_ = gn_solve(par, d, TOL, &iters);
        times[r] = now_us() - t0;
      }
      qsort(times, (size_t)reps, sizeof(double), cmp);
      tw[2 * w] = times[reps / 2]; tw[2 * w + 1] = times[reps - 1];
      { double hdr[3]; hdr[0] = tw[2 * w]; hdr[1] = iters; hdr[2] = conv_;
        fwrite(hdr, sizeof(double), 3, f); fwrite(X, sizeof(double), NV, f); }
    }
  } else {
#if WITH_PEER
    const casadi_real **parg; casadi_real **pres; casadi_int* piw; casadi_real* pw; int mem;
    static casadi_real x[NV], fval, lam_x[NV], lbx[NV], ubx[NV], pv[NP_PEER];
    peer_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    parg = malloc(sizeof(void*) * sz_arg); pres = malloc(sizeof(void*) * sz_res);
    piw = malloc(sizeof(casadi_int) * (sz_iw + 1)); pw = malloc(sizeof(double) * (sz_w + 1));
    peer_incref();
    mem = peer_checkout();
    for (w = 0; w < nwin; ++w) {
      const double* d = data + (size_t)w * WIN_DOUBLES;
      const double* lbp = d + WIN_DOUBLES - 2 * NX;
      for (i = 0; i < NV; ++i) {
        lbx[i] = lbp[i % NX]; ubx[i] = lbp[NX + i % NX];
        x[i] = d[i] < lbx[i] ? lbx[i] : (d[i] > ubx[i] ? ubx[i] : d[i]);
      }
      memcpy(pv, d + NV, sizeof pv);
      for (i = 0; i < (int)sz_arg; ++i) parg[i] = 0;
      for (i = 0; i < (int)sz_res; ++i) pres[i] = 0;
      parg[1] = pv; parg[2] = lbx; parg[3] = ubx;
      pres[0] = x; pres[1] = &fval;
      for (r = 0; r < reps; ++r) {
        double t0;
        static casadi_real xs[NV];
        memcpy(xs, d, sizeof xs);
        for (i = 0; i < NV; ++i) xs[i] = xs[i] < lbx[i] ? lbx[i] : (xs[i] > ubx[i] ? ubx[i] : xs[i]);
        parg[0] = xs;
        t0 = now_us();
        peer(parg, pres, piw, pw, mem);
        times[r] = now_us() - t0;
      }
      qsort(times, (size_t)reps, sizeof(double), cmp);
      { double hdr[3]; hdr[0] = times[reps / 2]; hdr[1] = 0; hdr[2] = 1;
        fwrite(hdr, sizeof(double), 3, f); fwrite(x, sizeof(double), NV, f); }
    }
    peer_release(mem);
#else
    return 4;
#endif
  }
  fclose(f);
  return 0;
}
"""


def loop_est_factor():
    """projected_gn_loop's error-estimate factor (None: the loop has no such stop, e.g. an older
    checkout), so the C driver copies the loop of the code being measured."""
    import inspect

    from slipest.models import mhe

    p = inspect.signature(mhe.projected_gn_loop).parameters.get("est_factor")
    return None if p is None else p.default


def scenario_tuning(sc) -> Tuning:
    d = default_tuning(sc.model)
    return Tuning(d.process_std, tuple(float(s) for s in sc.meas_std), d.init_std)


def angle_diff(model, A, B):
    D = np.abs(np.asarray(A) - np.asarray(B))
    ang = model.angle_state_mask
    D[ang] = np.abs(np.arctan2(np.sin(D[ang]), np.cos(D[ang])))
    return D


def collect(duration, ipopt_every):
    """Windows of real runs: (model, mhe, [(window, X_ipopt or None, ipopt solved)]), python s/step."""
    out = []
    model = mhe = None
    for name in SCENARIOS:
        sc = make_scenario(name, duration=duration) if duration else make_scenario(name)
        model = sc.model
        mhe = MHE(model, scenario_tuning(sc))
        mhe.reset(sc.x_true[0])
        for k in range(1, sc.t.size):
            mhe.step(sc.U[k], sc.Z[k], sc.t[k] - sc.t[k - 1], None if sc.mask is None else sc.mask[k])
            w = mhe.last_window()
            ref = None
            if ipopt_every and (k - 1) % ipopt_every == 0:
                X_ip, solved, _ = solve_window_ipopt(model, w)
                ref = (X_ip, solved)
            out.append((name, w, ref))
    return model, mhe, out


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


def build(build_dir: Path, mhe, with_peer: bool, nwin_doubles: int, est_factor):
    model, N = mhe.model, mhe.N
    nv = model.nx * (N + 1)
    it, bt = mhe.iteration_function, mhe.backtrack_function
    for f in (it, bt):
        for i in range(f.n_in()):
            assert f.sparsity_in(i).is_dense(), f.name_in(i)
    src = build_dir / "src"
    src.mkdir(parents=True, exist_ok=True)
    # As `slipest codegen` ships them: common subexpressions merged, CasADi's NULL guards dropped.
    cg = ca.CodeGenerator("mhe_gn.c", {"with_header": False})
    cg.add(generator._renamed(it, it.name()))
    cg.add(generator._renamed(bt, bt.name()))
    cg.generate(str(src) + "/")
    (src / "mhe_gn.c").write_text(ctext.drop_null_checks((src / "mhe_gn.c").read_text()))
    peer_path = None
    if with_peer:
        ps = peer_solver(model, N)
        cgp = ca.CodeGenerator("peer.c", {"with_header": False})
        cgp.add(ps)
        cgp.generate(str(src) + "/")
        peer_path = src / "peer.c"
    sizes = [it.numel_in(i) for i in range(it.n_in() - 1)]
    npar = it.n_in() - 2
    defs = "\n".join([
        f"#define NX {model.nx}", f"#define NV {nv}", f"#define NPAR {npar}",
        f"#define IN_SIZES {{{', '.join(map(str, sizes))}}}", f"#define WIN_DOUBLES {nwin_doubles}",
        f"#define NP_PEER {nwin_doubles - nv}",
        f"#define MAX_ITER {mhe.max_iter}", f"#define TOL {mhe.tol!r}", f"#define N_LS {mhe.n_ls}",
        "#define LS_BETA 0.5", "#define MAX_RATE 0.5", f"#define EST_FACTOR_ON {int(est_factor is not None)}", f"#define EST_FACTOR {est_factor or 0.0!r}", f"#define WITH_PEER {int(with_peer)}", ""])
    (src / "defs.h").write_text(defs)
    (src / "driver.c").write_text(DRIVER)
    objs = []
    info = {"gn_c_kB": (src / "mhe_gn.c").stat().st_size / 1e3}
    for name in ["mhe_gn.c", "driver.c"] + (["peer.c"] if with_peer else []):
        text = (src / name).read_bytes() + (src / "defs.h").read_bytes()
        h = hashlib.sha256(text + " ".join(CFLAGS).encode()).hexdigest()[:16]
        obj = build_dir / f"{name[:-2]}-{h}.o"
        if not obj.exists():
            t0 = time.perf_counter()
            subprocess.run(["gcc", *CFLAGS, "-c", str(src / name), "-I", str(src), "-o", str(obj)], check=True)
            info[f"compile_{name}_s"] = time.perf_counter() - t0
        objs.append(str(obj))
    if with_peer:
        info["peer_c_kB"] = peer_path.stat().st_size / 1e3
    exe = build_dir / "bench"
    subprocess.run(["gcc", *CFLAGS, *objs, "-o", str(exe), "-lm"], check=True)
    return exe, info


def run_c(exe, data_path, out_path, reps, which, nwin, nv):
    subprocess.run([str(exe), str(data_path), str(out_path), str(reps), which], check=True)
    raw = np.fromfile(out_path, dtype=float).reshape(nwin, 3 + nv)
    return raw[:, 0], raw[:, 1].astype(int), raw[:, 2] > 0, raw[:, 3:]


def pct(a, q):
    return float(np.percentile(a, q))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=0.0, help="scenario length (s); 0: the full scenarios")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--reps", type=int, default=20, help="repetitions of each window's solve per run (ours)")
    ap.add_argument("--peer-reps", type=int, default=3)
    ap.add_argument("--peer-runs", type=int, default=3)
    ap.add_argument("--ipopt-every", type=int, default=1, help="IPOPT on every k-th window (0: none)")
    ap.add_argument("--build-dir", default="/tmp/slipest_bench_mhe_c")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--est-factor", default=None,
                    help="C driver only: error-estimate factor instead of projected_gn_loop's default ('off': none); "
                         "the C solutions then differ from the Python GN ones within the tolerance")
    a = ap.parse_args(argv)

    t0 = time.perf_counter()
    model, mhe, wins = collect(a.duration, a.ipopt_every)
    it, bt = mhe.iteration_function, mhe.backtrack_function
    N, nv = mhe.N, model.nx * (mhe.N + 1)
    print(f"windows: {len(wins)} ({', '.join(SCENARIOS)}), collected with IPOPT in {time.perf_counter() - t0:.0f} s")
    vecs = np.array([window_vector(w) for _, w, _ in wins])
    build_dir = Path(a.build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    data_path = build_dir / "windows.bin"
    with open(data_path, "wb") as fh:
        np.array([len(wins)], dtype=np.int32).tofile(fh)
        vecs.astype(float).tofile(fh)
    est = loop_est_factor() if a.est_factor is None else (None if a.est_factor == "off" else float(a.est_factor))
    exe, info = build(build_dir, mhe, not a.no_peer, vecs.shape[1], est)
    print(f"mhe_gn_iter: {it.n_instructions()} SX instructions, mhe_gn_backtrack {bt.n_instructions()}, "
          f"{info['gn_c_kB']:.0f} kB of C" + "".join(f", {k} {v:.1f}" for k, v in info.items() if k.startswith("compile")))

    # ours
    runs = []
    for _ in range(a.runs):
        runs.append(run_c(exe, data_path, build_dir / "out_gn.bin", a.reps, "gn", len(wins), nv))
    tw, iters, conv, Xc = runs[-1]
    active = [w.node > 0 for _, w, _ in wins]
    py_diff = max(float(np.max(np.abs(Xc[i].reshape(model.nx, N + 1, order="F") - w.X))) for i, (_, w, _) in enumerate(wins))
    conv_py = np.array([w.converged for _, w, _ in wins])
    iters_py = np.array([w.iterations for _, w, _ in wins])
    ip_diff, n_cmp, n_ip_solved = 0.0, 0, 0
    for i, (_, w, ref) in enumerate(wins):
        if ref is None:
            continue
        n_ip_solved += int(ref[1])
        if ref[1] and conv[i]:
            D = angle_diff(model, Xc[i].reshape(model.nx, N + 1, order="F"), ref[0])[:, active[i]]
            ip_diff = max(ip_diff, float(D.max()))
            n_cmp += 1
    per_it = [r[0] / r[1] for r in runs]

    def figs(rs):
        return {"median": statistics.median(pct(r[0], 50) for r in rs),
                "p99": statistics.median(pct(r[0], 99) for r in rs),
                "max": statistics.median(float(np.max(r[0])) for r in rs)}

    ours = figs(runs)
    print(f"ours: converged {int(conv.sum())}/{len(wins)} (Python {int(conv_py.sum())}), iterations mean "
          f"{iters.mean():.2f} (Python {iters_py.mean():.2f}), max {iters.max()}, "
          f"us per iteration median {statistics.median(pct(p, 50) for p in per_it):.2f}")
    print(f"agreement: C vs Python GN {py_diff:.1e} ({'ok' if py_diff <= 1e-9 else 'OVER'} <= 1e-9); C vs IPOPT "
          f"{ip_diff:.1e} ({'ok' if ip_diff <= 1e-6 else 'OVER'} <= 1e-6) on {n_cmp} windows (IPOPT solved {n_ip_solved})")
    print("ours per run (median/p99/max us): " + "; ".join(f"{pct(r[0], 50):.1f}/{pct(r[0], 99):.1f}/{np.max(r[0]):.1f}" for r in runs))

    peer = None
    if not a.no_peer:
        pruns = [run_c(exe, data_path, build_dir / "out_peer.bin", a.peer_reps, "peer", len(wins), nv)
                 for _ in range(a.peer_runs)]
        peer = figs(pruns)
        Xp = pruns[-1][3]
        pd_gn = max(float(np.max(angle_diff(model, Xp[i].reshape(model.nx, N + 1, order="F"), Xc[i].reshape(
            model.nx, N + 1, order="F"))[:, active[i]])) for i in range(len(wins)) if conv[i])
        # peer iterations: the same solver in Python on the same windows (the C does not report them)
        ps = peer_solver(model, N)
        pit = []
        for i, (_, w, _) in enumerate(wins[:: max(1, len(wins) // 200)]):
            v = window_vector(w)
            lbx, ubx = np.tile(w.lb, N + 1), np.tile(w.ub, N + 1)
            ps(x0=np.clip(v[:nv], lbx, ubx), p=v[nv:], lbx=lbx, ubx=ubx)
            pit.append(ps.stats()["iter_count"])
        print(f"peer: {info['peer_c_kB']:.0f} kB of C, iterations mean {np.mean(pit):.2f} (sample of {len(pit)} "
              f"windows, Python), |peer - ours| {pd_gn:.1e}")
        print("peer per run (median/p99/max us): " + "; ".join(
            f"{pct(r[0], 50):.1f}/{pct(r[0], 99):.1f}/{np.max(r[0]):.1f}" for r in pruns))
    print()
    print("| solver (generated C, gcc -O2) | median us/step | p99 | max | iterations mean/max |")
    print("|---|---|---|---|---|")
    print(f"| projected GN (ours) | {ours['median']:.1f} | {ours['p99']:.1f} | {ours['max']:.1f} | "
          f"{iters.mean():.2f}/{iters.max()} |")
    if peer:
        print(f"| sqpmethod + qrqp (peer) | {peer['median']:.1f} | {peer['p99']:.1f} | {peer['max']:.1f} | "
              f"{np.mean(pit):.2f}/{np.max(pit)} |")
        print(f"\nratio peer/ours: median {peer['median'] / ours['median']:.1f}x, p99 {peer['p99'] / ours['p99']:.1f}x")
    print(f"(median over {a.runs} runs of {a.reps} repetitions per window; per-window time = median of its repetitions)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
