/* Moving horizon estimator runner: Python's slipest.models.mhe.MHE (solver "gn") with its driver loop
 * projected_gn_loop, the window solved stage by stage. The generated functions are those of one stage
 * (slipest.models.mhe.stage_functions, their size independent of N):
 *   mhe_arrival(x0, xbar, Lbar) -> (cost, g, H)                         the arrival cost on node 0
 *   mhe_stage(x_prev, x, u, dt, z, m, node, xbar, q, r, p, g_acc)
 *     -> (cost, g_prev, g, H_pp, H_pc, H_cc)                            stage j-1 -> j and node j
 *     (g_prev = g_acc + A^T r: node j-1's gradient completed)
 *   mhe_arrival_cost, mhe_stage_cost                                    the costs alone (line search)
 * and the model's ekf_step (arrival covariance recursion, as its Cholesky factor Lbar, and fallback estimate).
 *   mhe_factor, mhe_back                                                one node of the block Cholesky
 *   mhe_predict(x, u, dt, p) -> x_next                                  f_disc: the new node's warm start
 * One Gauss-Newton iteration (slipest.models.mhe._projected_gn, the same formulas) assembles the
 * gradient and the block-tridiagonal Gauss-Newton matrix from the stages, takes Bertsekas' projected
 * active set, and solves the reduced system by a block Cholesky factorisation (the Riccati recursion of
 * the least squares: per node one nx x nx factor and one coupling block), O(N nx^3) operations and
 * O(N nx^2) memory, N up to SLIP_MHE_NODES_MAX - 1 chosen at init.
 *
 * Window layout (as Python): node 0 is always the oldest sample of the window. Before N+1 samples
 * exist, sample s sits at node s and the trailing nodes are inactive; then the window slides by one
 * sample per step. The window arrays are kept in node order: sliding is a shift by one column.
 *
 * Local origin (SLIP_LOCAL_ORIGIN, on in the float build): the translation states (positions; see
 * slip_model_t::translation_measurement) with infinite bounds are kept relative to an origin that moves
 * by whole units after each step so that the estimate stays below 1 in magnitude; the whole window
 * moves with it (the trajectory Xwin, the arrival means Xhat, the stored measurements Z of those states,
 * the current estimate x) and each new measurement is taken relative to it. The window cost is invariant
 * under that shift (the states read by no dynamics, only by their own measurement; every residual is a
 * difference of two shifted values), so the solver sees the same problem, resolved to 6e-8 m rather
 * than 2e-6 m at 30 m or 4.9e-4 m at 4 km. Every output adds the origin back (x_abs). Off (the double
 * build), origin stays 0.
 *
 * Rejection: the only step failures (input checks, the EKF step) are detected before anything is
 * written; after them the step always completes (a solver failure is a fallback, not an error). */
#include "internal.h"
#if SLIP_REAL_IS_FLOAT
#include "slip_math_f.h" /* slip_ceilf (codegen writes it into every float folder) */
#endif

/* Out of line where it is called once: inlined into slip_mhe_step its loops ran out of registers
 * (gcc -Os: spills in every loop) */
#if defined(__GNUC__)
#define SLIP_MHE_NOINLINE __attribute__((noinline))
#else
#define SLIP_MHE_NOINLINE
#endif

static const char *const arr_in[] = {"x0", "xbar", "Lbar", NULL};
static const char *const arr_out[] = {"cost", "g", "H", NULL};
static const char *const cost_out[] = {"cost", NULL};
static const char *const stage_in[] = {"x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p", "g_acc", NULL};
static const char *const stage_cost_in[] = {"x_prev", "x", "u", "dt", "z", "m", "node", "xbar", "q", "r", "p", NULL};
static const char *const stage_out[] = {"cost", "g_prev", "g", "H_pp", "H_pc", "H_cc", NULL};
static const char *const factor0_in[] = {"Hc", "Hp", "b", NULL};
static const char *const factor0_out[] = {"L", "y", "inv", "min_pivot", NULL};
static const char *const factor_in[] = {"Hc", "Hp", "He", "Lp", "invp", "b", "yp", NULL};
static const char *const factor_out[] = {"L", "Ct", "y", "inv", "min_pivot", NULL};
static const char *const back_in[] = {"L", "inv", "Ct", "y", "dn", NULL};
static const char *const back_out[] = {"d", NULL};
static const char *const predict_in[] = {"x", "u", "dt", "p", NULL};
static const char *const predict_out[] = {"x_next", NULL};

/* The generated functions of slip_mhe_t::fn, in this order: the names in mhe_functions. */
#define MHE_NFN 8

enum { EKF_X, EKF_L, EKF_P, EKF_INNOV, EKF_NIS, EKF_OBS, EKF_PIVOT };

#if SLIP_REAL_IS_FLOAT
/* The float build's rounding allowance of the Armijo test. slipest.models.mhe.LS_RTOL = 1e-12 relative
 * is right in double, 8e-6 float units in float, where the window cost (squared residuals weighted up
 * to 1 / sqrt(4.5e-8) on the positions) is computed to ~2e-5 relative (measured: the full GN step near
 * a solution "increased" the cost by up to 2.4e-4 at f = 14 while it predicted a decrease of 2e-6). So
 * once the step is small every full step would be rejected on rounding, the halvings too, and the
 * window stall (not converged: EKF fallback). 2^-13 (1024 float units, 6x the noise measured); the
 * convergence decision is unchanged (the driver's contraction and error-estimate tests). */
#define MHE_LS_RTOL ((slip_real_t)1.220703125e-4)
#else
#define MHE_LS_RTOL ((slip_real_t)d->ls_rtol)
#endif

/* The MHE's generated functions (fn) and the EKF step of the model, checked against this build's capacities. 0 if unusable. */
static int mhe_functions(const slip_model_t *m, const slip_function_t **f, const slip_function_t **ekf)
{
    static const char *const names[MHE_NFN] = {"mhe_arrival", "mhe_stage", "mhe_arrival_cost", "mhe_stage_cost",
                                               "mhe_factor0", "mhe_factor", "mhe_back", "mhe_predict"};
    int32_t nx, nu, nz, np, i;
    if (m == NULL || m->nx < 1 || m->nx > SLIP_NX_MAX || m->nz < 0 || m->nz > SLIP_NZ_MAX || m->nu > SLIP_NU_MAX
        || m->mhe_defaults == NULL) {
        return 0;
    }
    nx = m->nx;
    nu = m->nu;
    nz = m->nz;
    np = m->n_params;
    for (i = 0; i < MHE_NFN; ++i) {
        f[i] = slip_model_function(m, names[i]);
    }
    *ekf = slip_model_function(m, "ekf_step");
    {
        /* capacities only (slip_function_matches reads no pointer of the view) */
        slip_work_view_t v = {NULL, NULL, NULL, SLIP_MHE_SZ_ARG_MAX, SLIP_MHE_SZ_RES_MAX, SLIP_MHE_SZ_IW_MAX,
                              SLIP_MHE_SZ_W_MAX, 1 + 2 * SLIP_NX_MAX + 3 * SLIP_NX_MAX * SLIP_NX_MAX,
                              SLIP_NX_MAX * SLIP_NX_MAX};
        slip_work_view_t vk = {NULL, NULL, NULL, SLIP_KALMAN_SZ_ARG_MAX, SLIP_KALMAN_SZ_RES_MAX, SLIP_KALMAN_SZ_IW_MAX,
                               SLIP_KALMAN_SZ_W_MAX, SLIP_KALMAN_OUT_TOTAL_MAX, SLIP_NX_MAX * SLIP_NX_MAX};
        if (!slip_function_matches(f[0], arr_in, arr_out, &v) || !slip_function_matches(f[1], stage_in, stage_out, &v)
            || !slip_function_matches(f[2], arr_in, cost_out, &v) || !slip_function_matches(f[3], stage_cost_in, cost_out, &v)
            || !slip_function_matches(f[4], factor0_in, factor0_out, &v)
            || !slip_function_matches(f[5], factor_in, factor_out, &v) || !slip_function_matches(f[6], back_in, back_out, &v)
            || !slip_function_matches(f[7], predict_in, predict_out, &v)
            || !slip_function_matches(*ekf, slip_kalman_in, slip_kalman_out, &vk)) {
            return 0;
        }
    }
    {
        const int32_t want_arr[3] = {nx, nx, nx * nx};
        const int32_t want_stage[12] = {nx, nx, nu, 1, nz, nz, 1, nx, nx, nz, np, nx};
        const int32_t want_out[6] = {1, nx, nx, nx * nx, nx * nx, nx * nx};
        for (i = 0; i < 3; ++i) {
            if (f[0]->numel_in[i] != want_arr[i] || f[2]->numel_in[i] != want_arr[i]
                || f[0]->numel_out[i] != want_out[i == 2 ? 3 : i]) {
                return 0;
            }
        }
        for (i = 0; i < 12; ++i) { /* mhe_stage_cost: the same but g_acc */
            if (f[1]->numel_in[i] != want_stage[i] || (i < 11 && f[3]->numel_in[i] != want_stage[i])) {
                return 0;
            }
        }
        for (i = 0; i < 6; ++i) {
            if (f[1]->numel_out[i] != want_out[i]) {
                return 0;
            }
        }
        if (f[2]->numel_out[0] != 1 || f[3]->numel_out[0] != 1) {
            return 0;
        }
        for (i = 0; i < 4; ++i) { /* mhe_factor0 (Hc, Hp, b) -> (L, y, inv, min_pivot) */
            if ((i < 3 && f[4]->numel_in[i] != (i < 2 ? nx * nx : nx))
                || f[4]->numel_out[i] != (i == 0 ? nx * nx : i < 3 ? nx : 1)) {
                return 0;
            }
        }
        for (i = 0; i < 7; ++i) { /* mhe_factor (Hc, Hp, He, Lp, invp, b, yp) -> (L, Ct, y, inv, min_pivot) */
            if (f[5]->numel_in[i] != (i < 4 ? nx * nx : nx)
                || (i < 5 && f[5]->numel_out[i] != (i < 2 ? nx * nx : i < 4 ? nx : 1))) {
                return 0;
            }
        }
        for (i = 0; i < 5; ++i) { /* mhe_back (L, inv, Ct, y, dn) -> d */
            if (f[6]->numel_in[i] != (i == 0 || i == 2 ? nx * nx : nx)) {
                return 0;
            }
        }
        if (f[6]->numel_out[0] != nx) {
            return 0;
        }
        if (f[7]->numel_in[0] != nx || f[7]->numel_in[1] != nu || f[7]->numel_in[2] != 1 || f[7]->numel_in[3] != np
            || f[7]->numel_out[0] != nx) { /* mhe_predict (x, u, dt, p) -> x_next */
            return 0;
        }
        if ((*ekf)->numel_in[0] != nx || (*ekf)->numel_in[1] != nx * nx || (*ekf)->numel_in[2] != nu
            || (*ekf)->numel_in[3] != nz || (*ekf)->numel_in[8] != np || (*ekf)->numel_out[EKF_X] != nx
            || (*ekf)->numel_out[EKF_L] != nx * nx || (*ekf)->numel_out[EKF_OBS] != nx
            || (*ekf)->numel_out[EKF_PIVOT] != 1) {
            return 0;
        }
    }
    return 1;
}

int32_t slip_mhe_horizon(const slip_model_t *model)
{
    const slip_function_t *f[MHE_NFN], *ekf;
    int32_t N;
    if (!mhe_functions(model, f, &ekf)) {
        return 0;
    }
    N = model->mhe_defaults->N;
    return N < SLIP_MHE_NODES_MAX ? N : SLIP_MHE_NODES_MAX - 1; /* the default, or the longest this build holds */
}

int32_t slip_mhe_horizon_max(void)
{
    return SLIP_MHE_NODES_MAX - 1;
}

/* State i is kept relative to the local origin: a translation state, unbounded (a shift of a bounded
 * one would move its bounds too). Never with SLIP_LOCAL_ORIGIN off. At init, into e->local. */
static int mhe_local_state(const slip_mhe_t *e, int32_t i)
{
#if SLIP_LOCAL_ORIGIN
    return e->model->translation_measurement[i] >= 0 && e->lb[i] == -(slip_real_t)INFINITY
           && e->ub[i] == (slip_real_t)INFINITY;
#else
    (void)e;
    (void)i;
    return 0;
#endif
}

/* e->local[i]: mhe_local_state, fixed at init */
static int mhe_local(const slip_mhe_t *e, int32_t i)
{
    return e->local[i];
}

/* x_abs = x + origin for every state (x itself where the origin is not used: bit for bit, -0 kept). */
static void mhe_set_abs(slip_mhe_t *e)
{
    int32_t i;
    for (i = 0; i < e->model->nx; ++i) {
        e->x_abs[i] = mhe_local(e, i) ? e->x[i] + e->origin[i] : e->x[i];
    }
}

/* After a step: moves the origin of each local state by slip_origin_shift(x[i]), and the window with
 * it: x, the window solution Xwin and the arrival means Xhat (every node: the inactive ones too hold local
 * values), the stored measurements of that state (where measured: masked entries stay 0) and @p also
 * (the step's EKF estimate, reported with the same origin). The window's values are within its span of
 * x, so their shifts by an integer are exact too. */
static void mhe_move_origin(slip_mhe_t *e, slip_real_t *also)
{
    const slip_model_t *m = e->model;
    int32_t nx = m->nx, nz = m->nz, nn = e->N + 1, i, j;
    for (i = 0; i < nx; ++i) {
        slip_real_t s;
        int32_t k;
        if (!mhe_local(e, i)) {
            continue;
        }
        s = slip_origin_shift(e->x[i]);
        if (s == 0) {
            continue;
        }
        k = m->translation_measurement[i];
        e->x[i] -= s;
        also[i] -= s;
        e->origin[i] += s;
        for (j = 0; j < nn; ++j) {
            e->Xwin[i + j * nx] -= s;
            e->Xhat[i + j * nx] -= s;
            if (e->M[k + j * nz] != 0) {
                e->Z[k + j * nz] -= s;
            }
        }
    }
    mhe_set_abs(e);
}

/* Python's MHE._reset: one sample (the reset's) in the window, every node at x0, every covariance factor L0
 * (x0 in model coordinates: the origin restarts at slip_origin_shift(x0) for the local states). */
static void mhe_reset_window(slip_mhe_t *e, const slip_real_t *x0_abs, const slip_real_t *L0)
{
    const slip_model_t *m = e->model;
    int32_t nx = m->nx, nn = e->N + 1, i, j;
    slip_real_t x0[SLIP_NX_MAX];
    slip_health_reset(&e->health);
    for (i = 0; i < nx; ++i) {
        e->origin[i] = mhe_local(e, i) ? slip_origin_shift(x0_abs[i]) : (slip_real_t)0;
        x0[i] = mhe_local(e, i) ? x0_abs[i] - e->origin[i] : x0_abs[i]; /* bit for bit off (-0 kept) */
    }
    e->count = 1;
    e->lhead = 0;
    memset(e->U, 0, sizeof e->U);
    memset(e->Z, 0, sizeof e->Z);
    memset(e->M, 0, sizeof e->M);
    for (j = 0; j < nn; ++j) {
        e->DT[j] = (slip_real_t)1;
        memcpy(e->Xhat + j * nx, x0, (size_t)nx * sizeof *x0);
        memcpy(e->Xwin + j * nx, x0, (size_t)nx * sizeof *x0);
        memcpy(e->Lbuf + j * nx * nx, L0, (size_t)(nx * nx) * sizeof *L0);
    }
    memcpy(e->x, x0, (size_t)nx * sizeof *x0);
    mhe_set_abs(e);
}

slip_status_t slip_mhe_init(slip_mhe_t *mhe, const slip_model_t *model, const slip_mhe_config_t *cfg)
{
    static const slip_mhe_config_t none = {NULL, NULL, NULL, NULL, NULL, NULL, 0, 0, 0.0, 0.0, 0.0, NULL, 0, 0,
                                           {0, 0, 0, 0, 0}};
    slip_health_t health;
    const slip_function_t *gate = NULL;
    slip_real_t params[SLIP_NP_MAX];
    const slip_function_t *f[MHE_NFN], *ekf;
    const slip_mhe_defaults_t *d;
    const slip_real_t *q, *r, *p0;
    slip_real_t zeros[SLIP_NX_MAX];
    int32_t N, i, nx, nz, max_iter, n_ls, rti;
    double tol, q_floor, est_factor;
    slip_status_t s;
    if (mhe == NULL || model == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    if (cfg == NULL) {
        cfg = &none;
    }
    if (!mhe_functions(model, f, &ekf)) {
        return SLIP_ERR_MODEL;
    }
    d = model->mhe_defaults; /* non-NULL: mhe_functions checked it */
    N = cfg->N != 0 ? cfg->N : slip_mhe_horizon(model);
    rti = cfg->rti != 0 ? cfg->rti > 0 : d->rti != 0;
    if (N < 1 || N >= SLIP_MHE_NODES_MAX) {
        return SLIP_ERR_ARGUMENT; /* the window does not fit this build's SLIP_MHE_NODES_MAX */
    }
    nx = model->nx;
    nz = model->nz;
    s = slip_health_init(&health, model, &cfg->health);
    if (s != SLIP_OK) {
        return s;
    }
    if (health.threshold[1] < HUGE_VAL) { /* the gate is on: the EKF's gate function is needed */
        slip_work_view_t vk = SLIP_WORK_VIEW(&mhe->work.ekf, SLIP_NX_MAX * SLIP_NX_MAX);
        gate = slip_model_function(model, "ekf_gate");
        if (!slip_function_matches(gate, slip_kalman_in, slip_gate_out, &vk) || gate->numel_out[0] != health.n_groups) {
            return SLIP_ERR_MODEL;
        }
    }
    q = cfg->q != NULL ? cfg->q : model->q;
    r = cfg->r != NULL ? cfg->r : model->r;
    p0 = cfg->p0 != NULL ? cfg->p0 : model->p0;
    if (q == NULL || r == NULL || p0 == NULL) {
        return SLIP_ERR_ARGUMENT; /* no default tuning in the model */
    }
    max_iter = cfg->max_iter != 0 ? cfg->max_iter : d->max_iter;
    n_ls = cfg->n_ls != 0 ? cfg->n_ls : d->n_ls;
    tol = cfg->tol != 0.0 ? cfg->tol : (double)d->tol;
    q_floor = cfg->q_floor != 0.0 ? cfg->q_floor : (double)d->q_floor;
    est_factor = cfg->est_factor != 0.0 ? cfg->est_factor : (double)d->est_factor;
    if (max_iter < 1 || n_ls < 1 || !(tol > 0) || !(q_floor > 0) || isnan(est_factor)) {
        return SLIP_ERR_ARGUMENT;
    }
    if (!isfinite(tol) || !isfinite(q_floor)) {
        return SLIP_ERR_NONFINITE;
    }
    s = slip_check_tuning(model, q, r);
    if (s == SLIP_OK) {
        s = slip_check_x0(model, cfg->x0);
    }
    if (s != SLIP_OK) {
        return s;
    }
    for (i = 0; i < nx; ++i) {
        double lo = cfg->lb != NULL ? (double)cfg->lb[i] : (double)model->state_lower[i];
        double hi = cfg->ub != NULL ? (double)cfg->ub[i] : (double)model->state_upper[i];
        if (isnan(lo) || isnan(hi) || lo > hi) {
            return SLIP_ERR_ARGUMENT;
        }
    }
    /* P0 mirrored and its factor into scratch (the EKF work's out area holds L_next and P_next: >= 2 nx^2) */
    s = slip_covariance_factor(model, p0, mhe->work.ekf.out, mhe->work.ekf.out + nx * nx);
    if (s == SLIP_OK) {
        s = slip_copy_params(model, cfg->params, params);
    }
    if (s != SLIP_OK) {
        return s;
    }
    /* accepted */
    mhe->model = model;
    memcpy(mhe->params, params, sizeof params);
    for (i = 0; i < MHE_NFN; ++i) {
        mhe->fn[i] = f[i];
    }
    for (i = 0; i < nx * nx; ++i) { /* node N's successor coupling in mhe_back */
        mhe->work.blk0[i] = 0;
    }
    memset(mhe->work.act, 0, sizeof mhe->work.act); /* the states without a bound stay inactive */
    memset(mhe->work.GA, 0, sizeof mhe->work.GA);   /* and their GA 0 (mhe_trial_state writes the others') */
    /* the blocks' entries outside the stage functions' structure (never written by them; the reduction
     * writes zeros only there) and node N's H_pp block (no successor stage) */
    memset(mhe->work.Hc, 0, sizeof mhe->work.Hc);
    memset(mhe->work.Hp, 0, sizeof mhe->work.Hp);
    memset(mhe->work.He, 0, sizeof mhe->work.He);
    memset(mhe->work.Lf, 0, sizeof mhe->work.Lf); /* the factors' upper triangles (mhe_factor0, mhe_factor) */
    memset(mhe->work.Ct, 0, sizeof mhe->work.Ct);
    mhe->ekf = ekf;
    mhe->rti = rti;
    mhe->gate = gate;
    mhe->health = health;
    mhe->N = N;
    mhe->max_iter = max_iter;
    mhe->n_ls = n_ls;
    mhe->tol = (slip_real_t)tol;
    mhe->est_factor = est_factor < 0 ? (slip_real_t)-1 : (slip_real_t)est_factor;
    for (i = 0; i < nx; ++i) {
        mhe->q[i] = q[i];
        mhe->qw[i] = q[i] > (slip_real_t)q_floor ? q[i] : (slip_real_t)q_floor; /* numpy maximum */
        mhe->lb[i] = cfg->lb != NULL ? cfg->lb[i] : (slip_real_t)model->state_lower[i];
        mhe->ub[i] = cfg->ub != NULL ? cfg->ub[i] : (slip_real_t)model->state_upper[i];
        zeros[i] = (slip_real_t)0;
    }
    mhe->n_bnd = 0;
    for (i = 0; i < nx; ++i) {
        mhe->bounded[i] = (uint8_t)(mhe->lb[i] > -(slip_real_t)INFINITY || mhe->ub[i] < (slip_real_t)INFINITY);
        if (mhe->bounded[i]) {
            mhe->bnd[mhe->n_bnd++] = (uint8_t)i;
        }
        mhe->local[i] = (uint8_t)mhe_local_state(mhe, i);
    }
    if (nz > 0) {
        memcpy(mhe->r, r, (size_t)nz * sizeof *r);
    }
    memcpy(mhe->l0, mhe->work.ekf.out + nx * nx, (size_t)(nx * nx) * sizeof *mhe->l0);
    for (i = 0; i < nx; ++i) {
        mhe->p0_diag[i] = mhe->work.ekf.out[i + i * nx];
    }
    mhe_reset_window(mhe, cfg->x0 != NULL ? cfg->x0 : zeros, mhe->l0);
    mhe->magic = SLIP_MAGIC_MHE;
    return SLIP_OK;
}

slip_status_t slip_mhe_reset(slip_mhe_t *mhe, const slip_real_t *x0, const slip_real_t *P0)
{
    slip_status_t s;
    if (mhe == NULL || mhe->magic != SLIP_MAGIC_MHE || x0 == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    s = slip_check_x0(mhe->model, x0);
    if (s != SLIP_OK) {
        return s;
    }
    if (P0 != NULL) {
        int32_t nx = mhe->model->nx;
        s = slip_covariance_factor(mhe->model, P0, mhe->work.ekf.out, mhe->work.ekf.out + nx * nx);
        if (s != SLIP_OK) {
            return s;
        }
    }
    /* P0 for this reset only, as Python's reset(P0) */
    mhe_reset_window(mhe, x0, P0 != NULL ? mhe->work.ekf.out + mhe->model->nx * mhe->model->nx : mhe->l0);
    return SLIP_OK;
}

const slip_real_t *slip_mhe_state(const slip_mhe_t *mhe)
{
    return mhe == NULL || mhe->magic != SLIP_MAGIC_MHE ? NULL : mhe->x_abs;
}

/* Node j's arrival covariance factor in the ring Lbuf. */
static slip_real_t *mhe_lfactor(slip_mhe_t *e, int32_t j)
{
    int32_t nx = e->model->nx, k = e->lhead + j;
    return e->Lbuf + (k > e->N ? k - e->N - 1 : k) * nx * nx;
}

/* Node 0's: the arrival cost's Lbar. */
static const slip_real_t *mhe_lbar(slip_mhe_t *e)
{
    return mhe_lfactor(e, 0);
}

/* Python's put(): when the window is full, shift every column left by one; then column c = col. */
static void mhe_put(slip_real_t *a, int32_t rows, int32_t nn, int full, int32_t c, const slip_real_t *col)
{
    if (full) {
        memmove(a, a + rows, (size_t)(rows * (nn - 1)) * sizeof *a);
    }
    if (rows > 0) {
        memcpy(a + c * rows, col, (size_t)rows * sizeof *a);
    }
}

/* slipest.models.model.wrap_angle: a - 2 pi ceil((a - pi) / (2 pi)), in slip_real_t */
#if defined(__GNUC__)
__attribute__((always_inline)) /* in the window's loop over the nodes: ~12 calls a step */
#endif
static inline slip_real_t mhe_wrap(slip_real_t a)
{
    const slip_real_t pi = (slip_real_t)3.141592653589793, two_pi = (slip_real_t)6.283185307179586;
#if SLIP_REAL_IS_FLOAT
    return a - two_pi * slip_ceilf((a - pi) / two_pi); /* C99's ceilf, inline (as the generated wraps) */
#else
    return a - two_pi * ceil((a - pi) / two_pi);
#endif
}

/* ---- one stage at a time ------------------------------------------------------------------------ */

/* Binds the inputs of stage 1 of the window at iterate X: x_0, x_1, node 1's data and those every
 * stage shares; mhe_stage_next moves them to the next stage (no other call in between). */
static void mhe_stage_first(const slip_mhe_t *e, const slip_real_t *X, const slip_real_t **a)
{
    const slip_mhe_work_t *w = &e->work;
    int32_t nx = e->model->nx, nu = e->model->nu, nz = e->model->nz;
    a[0] = X;
    a[1] = X + nx;
    a[2] = e->U + nu;
    a[3] = e->DT + 1;
    a[4] = e->Z + nz;
    a[5] = w->mwin + nz;
    a[6] = w->node + 1;
    a[7] = e->Xhat; /* xbar: node 0's filtered estimate (the pin of inactive nodes) */
    a[8] = e->qw;
    a[9] = e->r;
    a[10] = e->params;
}

/* Stage j's inputs (mhe_stage_first's) to stage j + 1's: x_j, x_{j+1} and node j+1's data. */
static inline void mhe_stage_next(const slip_real_t **a, int32_t nx, int32_t nu, int32_t nz)
{
    a[0] = a[1];
    a[1] += nx;
    a[2] += nu;
    a[3] += 1;
    a[4] += nz;
    a[5] += nz;
    a[6] += 1;
}

#if SLIP_REAL_IS_FLOAT
typedef slip_eval_f_fn mhe_eval_fn;
#else
typedef slip_eval_d_fn mhe_eval_fn;
#endif

/* A generated function's eval, its pointer held by the caller's loop (not reloaded per call). */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline int mhe_call(mhe_eval_fn ev, slip_mhe_work_t *w)
{
    return ev(w->arg, w->res, w->iw, w->w, 0) == 0;
}

/* Inlined (an always_inline call is ~6 instructions shorter: ~80 calls a step) */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline int mhe_eval(const slip_function_t *fn, slip_mhe_work_t *w)
{
    return fn->eval(w->arg, w->res, w->iw, w->w, 0) == 0;
}

/* The window cost at X (arrival + every stage, in node order). 0 if an evaluation failed. */
static int mhe_cost(slip_mhe_t *e, const slip_real_t *X, slip_real_t *cost)
{
    slip_mhe_work_t *w = &e->work;
    slip_real_t c, f;
    mhe_eval_fn ev;
    int32_t nx = e->model->nx, nu = e->model->nu, nz = e->model->nz, j;
    w->arg[0] = X;
    w->arg[1] = e->Xhat;
    w->arg[2] = mhe_lbar(e);
    w->res[0] = &c;
    if (!mhe_eval(e->fn[2], w)) {
        return 0;
    }
    f = c;
    mhe_stage_first(e, X, w->arg);
    ev = e->fn[3]->eval;
    for (j = 1; j <= e->N; ++j) {
        if (j > 1) {
            mhe_stage_next(w->arg, nx, nu, nz);
        }
        if (!mhe_call(ev, w)) {
            return 0;
        }
        f += c;
    }
    *cost = f;
    return 1;
}

/* The Gauss-Newton system at X: w->G = J^T r (nx, N+1), the blocks of J^T J: node j's diagonal block
 * w->Hc[j] + w->Hp[j] (stage j's H_cc, the arrival's on node 0, and stage j+1's H_pp) and the
 * off-diagonal blocks w->He[j] = H_{j-1, j} (j >= 1), and the cost. 0 if an evaluation failed. */
static int mhe_system(slip_mhe_t *e, const slip_real_t *X, slip_real_t *cost)
{
    slip_mhe_work_t *w = &e->work;
    int32_t nx = e->model->nx, nu = e->model->nu, nz = e->model->nz, nn = e->N + 1, n2 = nx * nx, j;
    slip_real_t f, c, *g_in = w->out, *g_out = w->out + SLIP_NX_MAX;
    mhe_eval_fn ev;
    w->arg[0] = X;
    w->arg[1] = e->Xhat;
    w->arg[2] = mhe_lbar(e);
    w->res[0] = &c;
    w->res[1] = g_in; /* node 0's gradient so far: the arrival cost's */
    w->res[2] = w->Hc; /* node 0's "H_cc": the arrival cost's */
    if (!mhe_eval(e->fn[0], w)) {
        return 0;
    }
    f = c;
    mhe_stage_first(e, X, w->arg);
    /* node j-1's gradient completed from its part so far (g_in) into G; node j's part, stage j's B^T r,
     * into the other buffer (no output aliases an input); stage 1's bindings, then moved to the next */
    w->arg[11] = g_in;
    w->res[1] = w->G;
    w->res[2] = nn > 2 ? g_out : w->G + nx; /* stage N's B^T r: node N's gradient (no successor stage) */
    w->res[3] = w->Hp;
    w->res[4] = w->He + n2;
    w->res[5] = w->Hc + n2;
    ev = e->fn[1]->eval;
    for (j = 1; j < nn; ++j) {
        if (j > 1) { /* the buffers alternate: this stage's g_in is the last one's g_out */
            mhe_stage_next(w->arg, nx, nu, nz);
            w->arg[11] = w->res[2];
            w->res[2] = j < nn - 1 ? w->out + (j & 1) * SLIP_NX_MAX : w->G + (nn - 1) * nx;
            w->res[1] += nx;
            w->res[3] += n2;
            w->res[4] += n2;
            w->res[5] += n2;
        }
        if (!mhe_call(ev, w)) {
            return 0;
        }
        f += c;
    }
    *cost = f; /* w->Hp of node N (no successor stage): zeros, from init (no stage writes it) */
    return 1;
}

/* The reduced Gauss-Newton system (Python's _projected_gn: the rows and columns of the active variables
 * replaced by the identity, right-hand side -g on the free ones, 0 on the active) solved in w->D by the
 * block Cholesky factorisation of its block-tridiagonal matrix, node by node with the generated
 * mhe_factor0 / mhe_factor (L_j L_j^T = Hr_jj - C_j C_j^T, C_j^T = L_{j-1}^-1 Hr_{j-1,j} with node j-1's inv,
 * y_j = L_j^-1 (b_j - C_j y_{j-1})) and mhe_back (D_j = L_j^-T (y_j - C_{j+1}^T D_{j+1})). The reduction
 * is made here, on the nodes with an active bound only (w->node_act; Hc, Hp, He overwritten); the
 * right-hand side w->B is mhe_iteration's. 0 if a pivot is not > 0 or an evaluation failed. */
static int mhe_reduced_solve(slip_mhe_t *e)
{
    slip_mhe_work_t *w = &e->work;
    int32_t nx = e->model->nx, nn = e->N + 1, n2 = nx * nx, j, a, b;
    slip_real_t pivot;
    mhe_eval_fn ev;
    for (j = 0; j < nn; ++j) {
        const uint8_t *act = w->act + j * nx;
        slip_real_t *Hc = w->Hc + j * n2, *Hp = w->Hp + j * n2, *He = w->He + j * n2, *Hn = w->He + (j + 1) * n2;
        if (!w->node_act[j]) {
            continue;
        }
        for (a = 0; a < nx; ++a) {
            if (!act[a]) {
                continue;
            }
            for (b = 0; b < nx; ++b) { /* row and column a: the identity's */
                Hc[a + b * nx] = a == b ? (slip_real_t)1 : (slip_real_t)0;
                Hc[b + a * nx] = a == b ? (slip_real_t)1 : (slip_real_t)0;
                Hp[a + b * nx] = 0;
                Hp[b + a * nx] = 0;
                if (j > 0) {
                    He[b + a * nx] = 0; /* column a of H_{j-1, j} */
                }
                if (j < nn - 1) {
                    Hn[a + b * nx] = 0; /* row a of H_{j, j+1} */
                }
            }
        }
    }
    w->arg[0] = w->Hc;
    w->arg[1] = w->Hp;
    w->arg[2] = w->B;
    w->res[0] = w->Lf;
    w->res[1] = w->Y;
    w->res[2] = w->inv;
    w->res[3] = &pivot;
    if (!mhe_eval(e->fn[4], w) || !(pivot > 0)) {
        return 0;
    }
    /* node 1's bindings, then each node's moved to the next (node j-1's outputs L, inv, y are node j's
     * inputs Lp, invp, yp) */
    w->arg[0] = w->Hc + n2;
    w->arg[1] = w->Hp + n2;
    w->arg[2] = w->He + n2;
    w->arg[3] = w->Lf;
    w->arg[4] = w->inv;
    w->arg[5] = w->B + nx;
    w->arg[6] = w->Y;
    w->res[0] = w->Lf + n2;
    w->res[1] = w->Ct + n2;
    w->res[2] = w->Y + nx;
    w->res[3] = w->inv + nx;
    w->res[4] = &pivot;
    ev = e->fn[5]->eval;
    for (j = 1; j < nn; ++j) {
        if (j > 1) {
            w->arg[0] += n2;
            w->arg[1] += n2;
            w->arg[2] += n2;
            w->arg[3] = w->res[0];
            w->arg[4] = w->res[3];
            w->arg[5] += nx;
            w->arg[6] = w->res[2];
            w->res[0] += n2;
            w->res[1] += n2;
            w->res[2] += nx;
            w->res[3] += nx;
        }
        if (!mhe_call(ev, w) || !(pivot > 0)) {
            return 0;
        }
    }
    /* node N's bindings (no successor: zeros), then each node's moved to the one before (node j's
     * output d and its C_j^T are node j-1's inputs dn, Ct) */
    w->arg[0] = w->Lf + (nn - 1) * n2;
    w->arg[1] = w->inv + (nn - 1) * nx;
    w->arg[2] = w->blk0;
    w->arg[3] = w->Y + (nn - 1) * nx;
    w->arg[4] = w->blk0;
    w->res[0] = w->D + (nn - 1) * nx;
    ev = e->fn[6]->eval;
    for (j = nn - 1; j >= 0; --j) {
        if (j < nn - 1) {
            w->arg[0] -= n2;
            w->arg[1] -= nx;
            w->arg[2] = w->Ct + (j + 1) * n2;
            w->arg[3] -= nx;
            w->arg[4] = w->res[0];
            w->res[0] -= nx;
        }
        if (!mhe_call(ev, w)) {
            return 0;
        }
    }
    return 1;
}

static slip_real_t mhe_clip(slip_real_t v, slip_real_t lo, slip_real_t hi)
{
    v = v > lo ? v : lo; /* casadi fmin(fmax(v, lb), ub) */
    return v < hi ? v : hi;
}

/* ---- mhe_iteration's loops, each out of line (gcc -Os spilled the loop variables of a long function) */

/* One state over the nn nodes (x, g, h, b: its entries of X, G, hd, B, stride nx; hc, hp: its diagonal
 * entries of node 0's Hc and Hp, stride nx * nx): the diagonal h of J^T J (Hc + Hp), the reduced
 * system's right-hand side b = -g (0 on the active bounds: mhe_iteration's), and max(pg, its scaled
 * projected gradient |x - clip(x - g / h)|) returned; the clip only where a bound is finite (elsewhere
 * the identity). */
static SLIP_MHE_NOINLINE slip_real_t mhe_pg_state(const slip_real_t *x, const slip_real_t *g, slip_real_t *h,
                                                  slip_real_t *b, const slip_real_t *hc, const slip_real_t *hp,
                                                  int32_t nx, int32_t nn, int bounded, slip_real_t lo, slip_real_t hi,
                                                  slip_real_t pg)
{
    const slip_real_t *end = x + nx * nn;
    const int32_t n2 = nx * nx;
    /* (the values in locals: the stores may alias the inputs for the compiler, which would reload them) */
    if (bounded) {
        for (; x < end; x += nx, g += nx, h += nx, b += nx, hc += n2, hp += n2) {
            const slip_real_t xv = *x, gv = *g, hv = *hc + *hp;
            slip_real_t v;
            *h = hv;
            *b = -gv;
            v = slip_abs(xv - mhe_clip(xv - gv / hv, lo, hi));
            pg = v > pg ? v : pg;
        }
    } else {
        for (; x < end; x += nx, g += nx, h += nx, b += nx, hc += n2, hp += n2) {
            const slip_real_t xv = *x, gv = *g, hv = *hc + *hp;
            slip_real_t v;
            *h = hv;
            *b = -gv;
            v = slip_abs(xv - (xv - gv / hv));
            pg = v > pg ? v : pg;
        }
    }
    return pg;
}

/* One bounded state over the nn nodes (x, g, act, b: its entries of X, G, act, B, stride nx): Bertsekas'
 * active set at the thresholds lo, hi (the bounds moved in by eps), b = 0 there and the node marked in
 * node_act (stride 1). */
static SLIP_MHE_NOINLINE void mhe_active_state(const slip_real_t *x, const slip_real_t *g, uint8_t *act,
                                               slip_real_t *b, uint8_t *node_act, int32_t nx, int32_t nn,
                                               slip_real_t lo, slip_real_t hi)
{
    const slip_real_t *end = x + nx * nn;
    for (; x < end; x += nx, g += nx, act += nx, b += nx, ++node_act) {
        const slip_real_t xv = *x, gv = *g;
        const uint8_t av = (uint8_t)((xv <= lo && gv > 0) || (xv >= hi && gv < 0));
        *act = av;
        if (av) {
            *b = 0;
            *node_act = 1;
        }
    }
}

/* The sums of mhe_trial_state over the states. */
typedef struct mhe_sums {
    slip_real_t sum; /* of |X1 - X|: NaN or Inf if one is (or overflows: then the Armijo test's full sum) */
    slip_real_t dec; /* the predicted decrease -sum G D over the free variables, state by state (as Python) */
} mhe_sums_t;

/* One state over the nn nodes (x, x1, d, g, ga, hd, act: its entries of X, X1, D, G, GA, hd, act, stride
 * nx): the direction on its active bounds (the scaled gradient step onto the bound) and GA there, the
 * trial x1 = clip(x + d) and its largest |x1 - x| (returned), the sums in @p s. Without a bound (
 * @p bounded 0: never active, GA 0 from init) no clip. */
static SLIP_MHE_NOINLINE slip_real_t mhe_trial_state(slip_real_t *x1, const slip_real_t *x, slip_real_t *d,
                                                     const slip_real_t *g, slip_real_t *ga, const slip_real_t *hd,
                                                     const uint8_t *act, int32_t nx, int32_t nn, int bounded,
                                                     slip_real_t lo, slip_real_t hi, mhe_sums_t *s)
{
    slip_real_t r = 0, sum = s->sum, dec = s->dec;
    const slip_real_t *end = x + nx * nn;
    if (bounded) {
        for (; x < end; x += nx, x1 += nx, d += nx, g += nx, ga += nx, hd += nx, act += nx) {
            const slip_real_t xv = *x, gv = *g;
            slip_real_t v, dv, t;
            if (*act) {
                dv = -gv / *hd;
                *d = dv;
                *ga = gv;
            } else {
                dv = *d;
                dec -= gv * dv;
                *ga = 0;
            }
            t = mhe_clip(xv + dv, lo, hi);
            *x1 = t;
            v = slip_abs(t - xv);
            r = v > r ? v : r;
            sum += v;
        }
    } else {
        for (; x < end; x += nx, x1 += nx, d += nx, g += nx) {
            const slip_real_t xv = *x, dv = *d, t = xv + dv;
            slip_real_t v;
            dec -= *g * dv;
            *x1 = t;
            v = slip_abs(t - xv);
            r = v > r ? v : r;
            sum += v;
        }
    }
    s->sum = sum;
    s->dec = dec;
    return r;
}

/* Bertsekas (1982) eq. (32) with the rounding allowance: Python's slipest.models.mhe._armijo at the
 * trial Xa (cost fa) of step a, w->GA / w->dec / f0 the iteration's at w->X. @p finite: every X - Xa is
 * finite; then the free variables' terms (GA = 0) are +-0 and left out: the same sum but for the sign
 * of a zero, which the test's subtraction of the allowance (> 0, or a zero that compares equal) drops. */
static int mhe_armijo(const slip_mhe_t *e, const slip_real_t *Xa, slip_real_t f0, slip_real_t fa, slip_real_t a,
                      int finite)
{
    const slip_mhe_defaults_t *d = e->model->mhe_defaults;
    const slip_mhe_work_t *w = &e->work;
    int32_t i, j, k, nx = e->model->nx, n = nx * (e->N + 1);
    slip_real_t pred = a * w->dec;
    if (finite) {
        for (j = 0, i = 0; i < n; ++j, i += nx) { /* in the same order: node by node, the active ones */
            if (!w->node_act[j]) {
                continue;
            }
            for (k = i; k < i + nx; ++k) {
                if (w->act[k]) {
                    pred += w->GA[k] * (w->X[k] - Xa[k]);
                }
            }
        }
    } else {
        for (i = 0; i < n; ++i) {
            pred += w->GA[i] * (w->X[i] - Xa[i]);
        }
    }
    return f0 - fa >= (slip_real_t)d->ls_sigma * pred - MHE_LS_RTOL * (1 + slip_abs(f0));
}

/* The loop's convergence test (Python's projected_gn_loop) for a step taken: the projected full step
 * and gradient <= tol (@p conv) and the step contracted or the previous one was already <= tol; else,
 * after two full steps in a row (@p rows_test; w->row: the full step's largest change per state over
 * the nodes, from mhe_iteration), every state's step contracted and the error left, estimated per
 * state as theta / (1 - theta) * step, is <= est_factor * tol. */
static int mhe_converged(const slip_mhe_t *e, slip_real_t step, int conv, int have_prev, slip_real_t prev_step,
                         int rows_test)
{
    const slip_mhe_defaults_t *d = e->model->mhe_defaults;
    const slip_mhe_work_t *w = &e->work;
    int32_t nx = e->model->nx, i;
    slip_real_t est = 0;
    if (conv && (!have_prev || step <= (slip_real_t)d->max_rate * prev_step || prev_step <= e->tol)) {
        return 1;
    }
    if (e->est_factor < 0 || !rows_test) {
        return 0;
    }
    for (i = 0; i < nx; ++i) {
        slip_real_t r = w->row[i], pr = w->prev_row[i], theta;
        theta = r == 0 ? 0 : pr == 0 ? (slip_real_t)INFINITY : r / pr;
        if (!(theta <= (slip_real_t)d->max_rate)) {
            return 0;
        }
        theta = theta / (1 - theta) * r;
        est = theta > est ? theta : est;
    }
    return est <= e->est_factor * e->tol;
}

/* One projected Gauss-Newton iteration at w->X (Python's StructuredGN.iterate, _projected_gn's formulas):
 * the full step's trial in w->X1 with its cost, the direction w->D, w->GA, w->dec; *alpha 1 if the full
 * step passed (Armijo or a step <= small_step; real-time iteration: always), else 0; *step (step_inf),
 * *conv (step_inf and pg_inf <= tol), *f0 the cost at X. The system at X is the previous trial's when
 * w->sys_valid. @p have_prev, @p prev_step, @p have_prev_row: the loop's state, for its convergence test
 * ahead of the trial. 0 if an evaluation failed or the reduced system is not positive definite. */
static SLIP_MHE_NOINLINE int mhe_iteration(slip_mhe_t *e, slip_real_t *f0, slip_real_t *f1, slip_real_t *step, slip_real_t *alpha,
                         int *conv, int have_prev, slip_real_t prev_step, int have_prev_row)
{
    const slip_mhe_defaults_t *d = e->model->mhe_defaults;
    slip_mhe_work_t *w = &e->work;
    int32_t nx = e->model->nx, nn = e->N + 1, nb = e->n_bnd, a, k;
    slip_real_t pg = 0, eps, st = 0, lo[SLIP_NX_MAX], hi[SLIP_NX_MAX];
    mhe_sums_t sums = {0, 0};
    const uint8_t *bounded = e->bounded;
    if (!w->sys_valid && !mhe_system(e, w->X, &w->f_sys)) {
        return 0;
    }
    *f0 = w->f_sys;
    w->sys_valid = 0;
    memset(w->node_act, 0, (size_t)nn);
    for (k = 0; k < nx; ++k) { /* the scaled projected gradient, in state units, state by state */
        pg = mhe_pg_state(w->X + k, w->G + k, w->hd + k, w->B + k, w->Hc + k * (nx + 1), w->Hp + k * (nx + 1), nx, nn,
                          bounded[k], e->lb[k], e->ub[k], pg);
    }
    eps = (slip_real_t)d->eps_active < pg ? (slip_real_t)d->eps_active : pg;
    for (a = 0; a < nx; ++a) { /* the active set's thresholds, per state */
        lo[a] = e->lb[a] + eps;
        hi[a] = e->ub[a] - eps;
    }
    for (k = 0; k < nb; ++k) { /* the active set: the bounded states (the others' bound tests fail) */
        a = e->bnd[k];
        mhe_active_state(w->X + a, w->G + a, w->act + a, w->B + a, w->node_act, nx, nn, lo[a], hi[a]);
    }
    if (!mhe_reduced_solve(e)) {
        return 0;
    }
    /* the direction, the trial, the step's size and, per state (row of X), its largest change over the
     * nodes (w->row) */
    for (k = 0; k < nx; ++k) {
        slip_real_t r = mhe_trial_state(w->X1 + k, w->X + k, w->D + k, w->G + k, w->GA + k, w->hd + k, w->act + k, nx,
                                        nn, bounded[k], e->lb[k], e->ub[k], &sums);
        w->row[k] = r;
        st = r > st ? r : st;
    }
    w->dec = sums.dec;
    /* a finite sum: every |X1 - X| finite, so X1 (and X) too; else slip_mhe_step tests X1 itself */
    w->x1_finite = sums.sum - sums.sum == 0;
    *step = st;
    *conv = st <= e->tol && pg <= e->tol;
    if (e->rti) { /* real-time iteration: the projected full step, no line search */
        *f1 = *f0;
        *alpha = 1;
        return 1;
    }
    if (mhe_converged(e, st, *conv, have_prev, prev_step, have_prev_row)) {
        /* the loop ends here if the full step is taken: the trial's cost alone for the Armijo test (the
         * same sums of the same expressions as the system's cost: the same number) */
        if (!mhe_cost(e, w->X1, f1)) {
            return 0;
        }
    } else {
        /* the whole system at the trial: its cost for the Armijo test, and the next iteration's system
         * when the full step is taken (the stages' trigonometry once, not twice) */
        if (!mhe_system(e, w->X1, &w->f_sys)) {
            return 0;
        }
        *f1 = w->f_sys;
        w->sys_valid = 1;
    }
    *alpha = (mhe_armijo(e, w->X1, *f0, *f1, 1, w->x1_finite) || st <= (slip_real_t)d->small_step) ? (slip_real_t)1
                                                                                                    : (slip_real_t)0;
    return 1;
}

/* The arrival EKF step from the current estimate with @p mask (wk->z, wk->dt set): SLIP_OK or the
 * result's error; wk->res holds its outputs. */
static slip_status_t mhe_arrival_eval(slip_mhe_t *mhe, const slip_real_t *u, const slip_real_t *L_last,
                                      const slip_real_t *mask)
{
    slip_kalman_work_t *wk = &mhe->work.ekf;
    int32_t nx = mhe->model->nx;
    slip_real_t pivot;
    wk->arg[0] = mhe->x;
    wk->arg[1] = L_last;
    wk->arg[2] = u;
    wk->arg[3] = wk->z;
    wk->arg[4] = mask;
    wk->arg[5] = &wk->dt;
    wk->arg[6] = mhe->q;
    wk->arg[7] = mhe->r;
    wk->arg[8] = mhe->params;
    if (mhe->ekf->eval(wk->arg, wk->res, wk->iw, wk->w, 0) != 0) {
        return SLIP_ERR_EVAL;
    }
    pivot = wk->res[EKF_PIVOT][0];
    if (isnan(pivot)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    if (!(pivot > 0)) {
        return SLIP_ERR_NOT_POSITIVE_DEFINITE;
    }
    if (!slip_all_finite(wk->res[EKF_X], nx) || !slip_all_finite(wk->res[EKF_L], nx * nx)
        || !slip_all_finite(wk->res[EKF_NIS], 1)) {
        return SLIP_ERR_NONFINITE_RESULT;
    }
    return SLIP_OK;
}

slip_status_t slip_mhe_step(slip_mhe_t *mhe, const slip_real_t *u, const slip_real_t *z, const uint8_t *mask,
                            slip_real_t dt, slip_mhe_out_t *out)
{
    const slip_model_t *m;
    const slip_mhe_defaults_t *d;
    slip_mhe_work_t *w;
    slip_kalman_work_t *wk;
    int32_t nx, nu, nz, N, nn, c, i, j, n, iters, n_active, max_iter, taken;
    int any = 0, full, converged, have_prev, have_prev_row, full_step;
    uint32_t warnings = 0;
    slip_real_t cost, nis;
    slip_health_plan_t plan;
    const slip_real_t *x_ekf, *obs, *x_pred, *L_last;
    slip_real_t prev_step = 0;
    slip_status_t s;
    if (mhe == NULL || mhe->magic != SLIP_MAGIC_MHE) {
        return SLIP_ERR_ARGUMENT;
    }
    m = mhe->model;
    d = m->mhe_defaults; /* the loop's ls_beta, max_rate, ls_sigma (checked in init) */
    w = &mhe->work;
    wk = &w->ekf;
    nx = m->nx;
    nu = m->nu;
    nz = m->nz;
    N = mhe->N;
    nn = N + 1;
    s = slip_check_step_inputs(m, u, z, mask, dt, wk->z, wk->mask, &any);
    if (s != SLIP_OK) {
        return s;
    }
    for (i = 0; i < nx; ++i) { /* the measurements of the local states relative to the origin */
        int32_t k = m->translation_measurement[i];
        if (mhe_local(mhe, i) && wk->mask[k] != 0) {
            wk->z[k] -= mhe->origin[i];
        }
    }
    /* bind every output first: nothing can fail once the window is modified */
    {
        slip_work_view_t vk = SLIP_WORK_VIEW(wk, SLIP_NX_MAX * SLIP_NX_MAX);
        if (!slip_bind_outputs(mhe->ekf, &vk)) {
            return SLIP_ERR_MODEL;
        }
    }
    /* EKF step from the previous estimate and the newest covariance: arrival covariance and fallback; the
     * newest measurement gated against its prediction first (Python's MHE._step) */
    L_last = mhe_lfactor(mhe, mhe->count - 1);
    wk->dt = dt;
    s = mhe_arrival_eval(mhe, u, L_last, wk->mask);
    if (s == SLIP_OK) {
        memcpy(wk->mask_used, wk->mask, (size_t)nz * sizeof *wk->mask);
        slip_health_plan(&mhe->health, nz, wk->mask, &plan);
        if (mhe->gate != NULL && slip_health_needs_gate(&mhe->health, &plan, wk->res[EKF_NIS][0])) {
            slip_real_t *res0 = wk->res[0];
            wk->res[0] = wk->group_nis;
            if (mhe->gate->eval(wk->arg, wk->res, wk->iw, wk->w, 0) != 0) {
                s = SLIP_ERR_EVAL;
            }
            wk->res[0] = res0;
            if (s == SLIP_OK && slip_health_gate(&mhe->health, &plan, nz, wk->group_nis, wk->mask_used)) {
                for (i = 0; i < nz; ++i) { /* the window stores the gated measurement as a missing one */
                    if (wk->mask_used[i] == 0) {
                        wk->z[i] = 0;
                    }
                }
                s = mhe_arrival_eval(mhe, u, L_last, wk->mask_used);
            }
        } else {
            slip_health_passed(&mhe->health, &plan);
        }
    }
    if (s != SLIP_OK) {
        mhe->health.counters.rejected_steps += (uint32_t)slip_is_result_error(s);
        return s;
    }
    memcpy(wk->mask, wk->mask_used, (size_t)nz * sizeof *wk->mask);
    nis = wk->res[EKF_NIS][0];
    warnings = slip_health_update(&mhe->health, &plan, nz, nis, wk->mask);
    memcpy(w->x_ekf, wk->res[EKF_X], (size_t)nx * sizeof *w->x_ekf);
    memcpy(w->obs, wk->res[EKF_OBS], (size_t)nx * sizeof *w->obs);
    memcpy(w->L_new, wk->res[EKF_L], (size_t)(nx * nx) * sizeof *w->L_new);
    w->held = slip_kalman_held(m, L_last, w->L_new, NULL, mhe->q, w->obs, dt, any);
    if (slip_health_starts(&mhe->health, &plan, m, w->obs, dt) > 0) { /* a held slip moving: the arrival's prior */
        slip_health_reopen(&plan, mhe->p0_diag, 1, nx, w->L_new, NULL);
    }
    /* the new node's warm start: f_disc from the previous window's newest node (mhe_predict, Python's
     * x_pred; it was the EKF step without measurements, K = 0, at 5x the instructions) */
    full = mhe->count == nn;
    c = full ? N : mhe->count; /* node of the new sample */
    w->arg[0] = mhe->Xwin + (full ? N : c - 1) * nx;
    w->arg[1] = u;
    w->arg[2] = &wk->dt;
    w->arg[3] = mhe->params;
    w->res[0] = w->x_pred;
    if (!mhe_eval(mhe->fn[7], w)) {
        return SLIP_ERR_EVAL;
    }
    x_pred = w->x_pred;
    x_ekf = w->x_ekf;
    obs = w->obs;

    /* accepted from here on: the window slides (or fills) by the new sample */
    mhe_put(mhe->U, nu, nn, full, c, u);
    mhe_put(mhe->DT, 1, nn, full, c, &wk->dt);
    mhe_put(mhe->Z, nz, nn, full, c, wk->z);
    mhe_put(mhe->M, nz, nn, full, c, wk->mask);
    if (full) { /* the ring turns: node 0's factor leaves, its slot becomes node N's */
        mhe->lhead = mhe->lhead == N ? 0 : mhe->lhead + 1;
    }
    memcpy(mhe_lfactor(mhe, c), w->L_new, (size_t)(nx * nx) * sizeof *w->L_new);
    mhe_put(mhe->Xhat, nx, nn, full, c, x_ekf); /* column c replaced by the MHE estimate below */
    w->mwin = mhe->M; /* full: every node holds a sample, M * 1 = M (the stages read nodes 1..N) */
    for (j = 0; j < nn; ++j) {
        w->node[j] = j <= c ? (slip_real_t)1 : (slip_real_t)0;
    }
    if (!full) {
        w->mwin = w->Mwin;
        for (j = 0; j < nn; ++j) {
            for (i = 0; i < nz; ++i) {
                w->Mwin[i + j * nz] = j == 0 ? (slip_real_t)0 : mhe->M[i + j * nz] * w->node[j];
            }
        }
    }
    /* warm start: previous solution shifted, new node predicted, inactive nodes at xbar, projected; X and
     * X1 bound here (not at init: a copied slip_mhe_t holds no pointer into another one across steps) */
    w->X = w->Xbuf[0];
    w->X1 = w->Xbuf[1];
    memcpy(w->X, mhe->Xwin + (full ? nx : 0), (size_t)(nx * c) * sizeof *w->X); /* nodes 0..c-1 (mhe_put's) */
    memcpy(w->X + c * nx, x_pred, (size_t)nx * sizeof *w->X);
    for (j = c + 1; j < nn; ++j) {
        memcpy(w->X + j * nx, mhe->Xhat, (size_t)nx * sizeof *w->X);
    }
    for (n = 0; n < mhe->n_bnd; ++n) { /* the states with a bound (the others' clip is the identity) */
        slip_real_t *x = w->X + mhe->bnd[n], *end = x + nn * nx;
        const slip_real_t lo = mhe->lb[mhe->bnd[n]], hi = mhe->ub[mhe->bnd[n]];
        for (; x < end; x += nx) {
            slip_real_t v = *x;
            /* np.clip(v, lb, ub) = minimum(maximum(v, lb), ub) */
            v = v < lo ? lo : v;
            v = v > hi ? hi : v;
            *x = v;
        }
    }

    /* projected Gauss-Newton: Python's projected_gn_loop (real-time iteration: one iteration, taken) */
    w->sys_valid = 0;
    converged = 0;
    have_prev = 0;
    have_prev_row = 0;
    taken = 0;
    cost = (slip_real_t)NAN;
    max_iter = mhe->rti ? 1 : mhe->max_iter;
    for (n = 1; n <= max_iter; ++n) {
        slip_real_t step, alpha, f0, f1; /* the loop in slip_real_t: no software double on a Cortex-M4F */
        int conv;
        if (!mhe_iteration(mhe, &f0, &f1, &step, &alpha, &conv, have_prev, prev_step, have_prev_row)) {
            converged = 0; /* a solver failure: not converged, the fallback is used */
            break;
        }
        cost = alpha != 0 ? f1 : f0;
        if (!(w->x1_finite || slip_all_finite(w->X1, nx * nn)) || !slip_all_finite(&step, 1)) {
            converged = 0;
            break;
        }
        if (alpha == 0) {
            slip_real_t a = 1;
            int32_t t;
            w->sys_valid = 0; /* the system is the rejected trial's */
            for (t = 0; t < mhe->n_ls - 1; ++t) {
                slip_real_t fa;
                a *= (slip_real_t)d->ls_beta;
                for (j = 0, i = 0; j < nn; ++j) {
                    int32_t k;
                    for (k = 0; k < nx; ++k, ++i) { /* D finite (X1 was) where not bounded: no clip */
                        slip_real_t v = w->X[i] + a * w->D[i];
                        w->X1[i] = mhe->bounded[k] ? mhe_clip(v, mhe->lb[k], mhe->ub[k]) : v;
                    }
                }
                if (!mhe_cost(mhe, w->X1, &fa)) {
                    break;
                }
                if (mhe_armijo(mhe, w->X1, f0, fa, a, 0)) {
                    alpha = a;
                    cost = fa;
                    break;
                }
            }
            if (alpha == 0) {
                break; /* stalled: not converged */
            }
        }
        full_step = alpha == 1; /* then w->row is this step's */
        converged = mhe_converged(mhe, step, conv, have_prev, prev_step, full_step && have_prev_row);
        { /* X = X1: the buffers swap (the next trial overwrites X1) */
            slip_real_t *t = w->X;
            w->X = w->X1;
            w->X1 = t;
        }
        ++taken;
        if (converged) {
            break;
        }
        prev_step = step;
        have_prev = 1;
        have_prev_row = full_step;
        if (full_step) {
            memcpy(w->prev_row, w->row, (size_t)nx * sizeof *w->row);
        }
    }
    if (mhe->rti) {
        converged = taken == 1; /* the one iteration's step was taken: its window is the estimate */
    }
    iters = n > max_iter ? max_iter : n;
    /* w->X is finite here or the warm start: a step is taken only with a finite X1 (the line search's
     * trials then too: X + a D on the states without a bound, D finite there, clipped to finite bounds
     * elsewhere), and no step leaves the warm start */

    /* the estimate: the newest node (angles wrapped, unobservable slips held) or the EKF's; held,
     * stopped or unobservable by design: the arrival EKF's test (computed before the window moved) */
    warnings |= w->held;
    if (converged) {
        slip_real_t xn[SLIP_NX_MAX];
        for (i = 0; i < nx; ++i) {
            xn[i] = m->angle_state_mask[i] ? mhe_wrap(w->X[i + c * nx]) : w->X[i + c * nx];
        }
        for (i = 0; i < m->n_slip; ++i) {
            int32_t k = m->slip_index[i];
            if (obs[k] == 0) {
                xn[k] = mhe->x[k]; /* unobservable now: held, as the EKF does */
            }
        }
        memcpy(mhe->x, xn, (size_t)nx * sizeof *xn);
    } else {
        memcpy(mhe->x, x_ekf, (size_t)nx * sizeof *x_ekf);
        warnings |= (uint32_t)SLIP_WARN_NOT_CONVERGED;
    }
    if (!any) {
        warnings |= (uint32_t)SLIP_WARN_NO_MEASUREMENT;
    }
    memcpy(mhe->Xhat + c * nx, mhe->x, (size_t)nx * sizeof *mhe->x);
    n_active = 0;
    for (n = 0; n < mhe->n_bnd; ++n) { /* the active bounds of the nodes holding a sample */
        const slip_real_t *x = w->X + mhe->bnd[n], *end = x + (c + 1) * nx;
        const slip_real_t lo = mhe->lb[mhe->bnd[n]], hi = mhe->ub[mhe->bnd[n]];
        int32_t k = 0; /* this state's (a local: the sum over the states lives on the stack) */
        for (; x < end; x += nx) {
            k += *x <= lo || *x >= hi;
        }
        n_active += k;
    }
    memcpy(mhe->Xwin, w->X, (size_t)(nx * nn) * sizeof *w->X);
    for (i = 0; i < nx; ++i) {
        if (m->angle_state_mask[i]) {
            for (j = 0; j < nn; ++j) {
                mhe->Xwin[i + j * nx] = mhe_wrap(mhe->Xwin[i + j * nx]);
            }
        }
    }
    if (mhe->count < nn) {
        ++mhe->count;
    }
    slip_health_commit(&mhe->health, &plan, nz);
    mhe_move_origin(mhe, w->x_ekf); /* and x_abs */
    if (out != NULL) {
        memcpy(out->x, mhe->x_abs, (size_t)nx * sizeof *mhe->x_abs);
        for (i = 0; i < nx; ++i) {
            out->x_ekf[i] = mhe_local(mhe, i) ? x_ekf[i] + mhe->origin[i] : x_ekf[i];
        }
        memcpy(out->observable, obs, (size_t)nx * sizeof *obs);
        const slip_real_t *lbar = mhe_lbar(mhe);
        for (i = 0; i < nx; ++i) { /* diag(Lbar Lbar^T), summed as Python's factor_diag */
            slip_real_t d = 0;
            for (j = 0; j <= i; ++j) {
                d += lbar[i + j * nx] * lbar[i + j * nx];
            }
            out->p_bar_diag[i] = d;
        }
        out->cost = cost;
        out->iterations = iters;
        out->converged = converged;
        out->n_active = n_active;
        out->nis = nis;
        for (i = 0; i < nz; ++i) {
            out->mask_used[i] = wk->mask[i] != 0;
        }
        out->warnings = warnings;
    }
    return slip_status_from_warnings(warnings);
}

const slip_health_counters_t *slip_mhe_health(const slip_mhe_t *mhe)
{
    return mhe == NULL || mhe->magic != SLIP_MAGIC_MHE ? NULL : &mhe->health.counters;
}
