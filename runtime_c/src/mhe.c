/* Moving horizon estimator runner over the generated
 *   mhe_gn_iter(X, U, DT, Z, M, node, xbar, Lbar, q, r, lb, ub, p, tol)
 *     -> (X_next, D, GA, dec, cost, cost_next, step_inf, pg_inf, alpha, n_active, converged)
 *   mhe_gn_backtrack(X, D, GA, dec, cost, alpha, U, DT, Z, M, node, xbar, Lbar, q, r, lb, ub, p)
 *     -> (X_trial, cost_trial, ok)
 * and the model's ekf_step (arrival covariance recursion, as its Cholesky factor Lbar, and fallback estimate), as Python's
 * slipest.models.mhe.MHE (solver "gn", warm start "ekf") with its driver loop projected_gn_loop.
 *
 * Window layout (as Python): node 0 is always the oldest sample of the window. Before N+1 samples
 * exist, sample s sits at node s and the trailing nodes are inactive; then the window slides by one
 * sample per step. The window arrays are kept in node order (the generated functions take them so):
 * sliding is a shift by one column, the same copy a ring buffer would need to linearise them.
 *
 * Local origin (SLIP_LOCAL_ORIGIN, on in the float build): the translation states (positions; see
 * slip_model_t::translation_measurement) with infinite bounds are kept relative to an origin that moves
 * by whole units after each step so that the estimate stays below 1 in magnitude; the whole window
 * moves with it (the trajectory Xwin, the arrival means Xhat, the stored measurements Z of those states,
 * the current estimate x) and each new measurement is taken relative to it. The window cost is invariant
 * under that shift (the states read by no dynamics, only by their own measurement; every residual is a
 * difference of two shifted values), so the solver sees the same problem, resolved to 6e-8 m rather
 * than 2e-6 m at 30 m or 4.9e-4 m at 4 km. Every output adds the origin back (x_abs). Off (the double
 * build), origin stays 0 and the arithmetic is exactly Python's.
 *
 * Rejection: the only step failures (input checks, the EKF step) are detected before anything is
 * written; after them the step always completes (a solver failure is a fallback, not an error). */
#include "internal.h"

static const char *const iter_in[] = {"X", "U", "DT", "Z", "M", "node", "xbar", "Lbar", "q", "r", "lb", "ub", "p",
                                      "tol", NULL};
static const char *const iter_out[] = {"X_next", "D", "GA", "dec", "cost", "cost_next", "step_inf", "pg_inf",
                                       "alpha", "n_active", "converged", NULL};
static const char *const bt_in[] = {"X", "D", "GA", "dec", "cost", "alpha", "U", "DT", "Z", "M", "node", "xbar",
                                    "Lbar", "q", "r", "lb", "ub", "p", NULL};
static const char *const bt_out[] = {"X_trial", "cost_trial", "ok", NULL};

enum { IT_X_NEXT, IT_D, IT_GA, IT_DEC, IT_COST, IT_COST_NEXT, IT_STEP_INF, IT_PG_INF, IT_ALPHA, IT_N_ACTIVE,
       IT_CONVERGED };
enum { BT_X, BT_COST, BT_OK };
enum { EKF_X, EKF_L, EKF_P, EKF_INNOV, EKF_NIS, EKF_OBS, EKF_PIVOT };

#if SLIP_REAL_IS_FLOAT
/* The float build's line search. The generated Armijo test (slipest.models.mhe._armijo) allows
 * LS_RTOL = 1e-12 relative for the rounding of the cost: right in double, 8e-6 float units in float,
 * where the window cost (squared residuals weighted up to 1 / sqrt(4.5e-8) on the positions) is
 * computed to ~2e-5 relative (measured: the full GN step near a solution "increased" the cost by up to
 * 2.4e-4 at f = 14 while it predicted a decrease of 2e-6). So once the step is small, every full step is
 * rejected on rounding, the halvings too, and the window stalls (not converged: EKF fallback). Here a
 * rejected full step is tested again, and the halvings, with the allowance MHE_LS_RTOL_FLOAT (2^-13,
 * 1024 float units, 6x the noise measured) of the same test; the convergence decision is unchanged (the
 * driver's contraction and error-estimate tests), as the generated small-step rule relies on too; the
 * Armijo constant is the generated test's (mhe_defaults->ls_sigma). */
#define MHE_LS_RTOL_FLOAT ((slip_real_t)1.220703125e-4)

/* The Armijo test at the trial (Xa, fa) of step a along the iteration's D (w->res: its GA, dec, cost at
 * w->X), with the float allowance. */
static int mhe_armijo_float(const slip_mhe_work_t *w, const slip_real_t *Xa, slip_real_t fa, slip_real_t a,
                            int32_t n, slip_real_t ls_sigma)
{
    const slip_real_t *GA = w->res[IT_GA];
    slip_real_t f0 = w->res[IT_COST][0], pred = a * w->res[IT_DEC][0];
    int32_t i;
    for (i = 0; i < n; ++i) {
        pred += GA[i] * (w->X[i] - Xa[i]);
    }
    return f0 - fa >= ls_sigma * pred - MHE_LS_RTOL_FLOAT * (1 + slip_abs(f0));
}
#endif

/* The three generated functions of the model and N, checked against this build's capacities. 0 if unusable. */
static int mhe_functions(const slip_model_t *m, const slip_function_t **it, const slip_function_t **bt,
                         const slip_function_t **ekf, int32_t *N)
{
    int32_t nx, nn, i;
    *N = 0; /* also on failure: gcc -Os (no MHE compiled in) cannot see that the caller then returns */
    if (m == NULL || m->nx < 1 || m->nx > SLIP_NX_MAX || m->nz < 0 || m->nz > SLIP_NZ_MAX || m->nu > SLIP_NU_MAX) {
        return 0;
    }
    nx = m->nx;
    *it = slip_model_function(m, "mhe_gn_iter");
    *bt = slip_model_function(m, "mhe_gn_backtrack");
    *ekf = slip_model_function(m, "ekf_step");
    {
        /* capacities only (slip_function_matches reads no pointer of the view) */
        slip_work_view_t v = {NULL, NULL, NULL, SLIP_MHE_SZ_ARG_MAX, SLIP_MHE_SZ_RES_MAX, SLIP_MHE_SZ_IW_MAX,
                              SLIP_MHE_SZ_W_MAX, SLIP_MHE_OUT_TOTAL_MAX, SLIP_MHE_IN_NUMEL_MAX};
        slip_work_view_t vk = {NULL, NULL, NULL, SLIP_KALMAN_SZ_ARG_MAX, SLIP_KALMAN_SZ_RES_MAX, SLIP_KALMAN_SZ_IW_MAX,
                               SLIP_KALMAN_SZ_W_MAX, SLIP_KALMAN_OUT_TOTAL_MAX, SLIP_NX_MAX * SLIP_NX_MAX};
        if (!slip_function_matches(*it, iter_in, iter_out, &v) || !slip_function_matches(*bt, bt_in, bt_out, &v)
            || !slip_function_matches(*ekf, slip_kalman_in, slip_kalman_out, &vk)) {
            return 0;
        }
    }
    nn = (*it)->numel_in[2]; /* DT: N+1 */
    if (nn < 2 || nn > SLIP_MHE_NODES_MAX) {
        return 0;
    }
    {
        /* iteration: X U DT Z M node xbar Lbar q r lb ub p tol; backtrack: X D GA dec cost alpha U ... ub p */
        const int32_t np = m->n_params;
        const int32_t want_it[14] = {nx * nn, m->nu * nn, nn, m->nz * nn, m->nz * nn, nn, nx, nx * nx, nx, m->nz,
                                     nx, nx, np, 1};
        const int32_t want_bt[18] = {nx * nn, nx * nn, nx * nn, 1, 1, 1, m->nu * nn, nn, m->nz * nn, m->nz * nn,
                                     nn, nx, nx * nx, nx, m->nz, nx, nx, np};
        for (i = 0; i < 14; ++i) {
            if ((*it)->numel_in[i] != want_it[i]) {
                return 0;
            }
        }
        for (i = 0; i < 18; ++i) {
            if ((*bt)->numel_in[i] != want_bt[i]) {
                return 0;
            }
        }
        for (i = 0; i < 3; ++i) {
            if ((*it)->numel_out[i] != nx * nn) {
                return 0;
            }
        }
        for (i = 3; i < 11; ++i) {
            if ((*it)->numel_out[i] != 1) {
                return 0;
            }
        }
        if ((*bt)->numel_out[BT_X] != nx * nn || (*bt)->numel_out[BT_COST] != 1 || (*bt)->numel_out[BT_OK] != 1) {
            return 0;
        }
        if ((*ekf)->numel_in[0] != nx || (*ekf)->numel_in[1] != nx * nx || (*ekf)->numel_in[2] != m->nu
            || (*ekf)->numel_in[3] != m->nz || (*ekf)->numel_in[8] != m->n_params || (*ekf)->numel_out[EKF_X] != nx
            || (*ekf)->numel_out[EKF_L] != nx * nx
            || (*ekf)->numel_out[EKF_OBS] != nx || (*ekf)->numel_out[EKF_PIVOT] != 1) {
            return 0;
        }
    }
    if (m->mhe_defaults == NULL || m->mhe_defaults->N != nn - 1) {
        return 0; /* the descriptor's MHE defaults belong to the generated window */
    }
    *N = nn - 1;
    return 1;
}

int32_t slip_mhe_horizon(const slip_model_t *model)
{
    const slip_function_t *it, *bt, *ekf;
    int32_t N;
    return mhe_functions(model, &it, &bt, &ekf, &N) ? N : 0;
}

/* State i is kept relative to the local origin: a translation state, unbounded (a shift of a bounded
 * one would move its bounds too). Never with SLIP_LOCAL_ORIGIN off. */
static int mhe_local(const slip_mhe_t *e, int32_t i)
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
    static const slip_mhe_config_t none = {NULL, NULL, NULL, NULL, NULL, NULL, 0, 0, 0.0, 0.0, 0.0, NULL,
                                           {0, 0, 0, 0}};
    slip_health_t health;
    const slip_function_t *gate = NULL;
    slip_real_t params[SLIP_NP_MAX];
    const slip_function_t *it, *bt, *ekf;
    const slip_mhe_defaults_t *d;
    const slip_real_t *q, *r, *p0;
    slip_real_t zeros[SLIP_NX_MAX];
    int32_t N, i, nx, nz, max_iter, n_ls;
    double tol, q_floor, est_factor;
    slip_status_t s;
    if (mhe == NULL || model == NULL) {
        return SLIP_ERR_ARGUMENT;
    }
    if (cfg == NULL) {
        cfg = &none;
    }
    if (!mhe_functions(model, &it, &bt, &ekf, &N)) {
        return SLIP_ERR_MODEL;
    }
    d = model->mhe_defaults; /* non-NULL: mhe_functions checked it */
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
    mhe->iter = it;
    mhe->backtrack = bt;
    mhe->ekf = ekf;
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
    if (nz > 0) {
        memcpy(mhe->r, r, (size_t)nz * sizeof *r);
    }
    memcpy(mhe->l0, mhe->work.ekf.out + nx * nx, (size_t)(nx * nx) * sizeof *mhe->l0);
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
static slip_real_t mhe_wrap(slip_real_t a)
{
    const slip_real_t pi = (slip_real_t)3.141592653589793, two_pi = (slip_real_t)6.283185307179586;
#if SLIP_REAL_IS_FLOAT
    return a - two_pi * ceilf((a - pi) / two_pi);
#else
    return a - two_pi * ceil((a - pi) / two_pi);
#endif
}

/* The bound window functions' data inputs (U .. ub): the same pointers for the iteration and the trial. */
static void mhe_bind_params(slip_mhe_t *e, const slip_real_t **a)
{
    slip_mhe_work_t *w = &e->work;
    a[0] = e->U;
    a[1] = e->DT;
    a[2] = e->Z;
    a[3] = w->Mwin;
    a[4] = w->node;
    a[5] = e->Xhat;            /* xbar: node 0's filtered estimate */
    a[6] = e->Lbuf;            /* Lbar: node 0's covariance factor */
    a[7] = e->qw;
    a[8] = e->r;
    a[9] = e->lb;
    a[10] = e->ub;
    a[11] = e->params;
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
    int32_t nx, nu, nz, N, nn, c, i, j, n, iters, n_active;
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
        slip_work_view_t vi = {w->arg, w->res, w->out, SLIP_MHE_SZ_ARG_MAX, SLIP_MHE_SZ_RES_MAX, SLIP_MHE_SZ_IW_MAX,
                               SLIP_MHE_SZ_W_MAX, SLIP_MHE_OUT_TOTAL_MAX, SLIP_MHE_IN_NUMEL_MAX};
        slip_work_view_t vb = {w->arg_bt, w->res_bt, w->out_bt, SLIP_MHE_SZ_ARG_MAX, SLIP_MHE_SZ_RES_MAX,
                               SLIP_MHE_SZ_IW_MAX, SLIP_MHE_SZ_W_MAX, SLIP_MHE_OUT_TOTAL_MAX, SLIP_MHE_IN_NUMEL_MAX};
        if (!slip_bind_outputs(mhe->ekf, &vk) || !slip_bind_outputs(mhe->iter, &vi)
            || !slip_bind_outputs(mhe->backtrack, &vb)) {
            return SLIP_ERR_MODEL;
        }
    }
    /* EKF step from the previous estimate and the newest covariance: arrival covariance and fallback; the
     * newest measurement gated against its prediction first (Python's MHE._step) */
    L_last = mhe->Lbuf + (mhe->count - 1) * nx * nx;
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
    /* the new node's warm start: f_disc from the previous window's newest node, i.e. the same EKF step
     * without measurements (K = 0: x_next = f_disc(x, u, dt), angles wrapped; the window residuals
     * wrap every angle difference, so a 2 pi shift of an angle changes nothing) */
    full = mhe->count == nn;
    c = full ? N : mhe->count; /* node of the new sample */
    for (i = 0; i < nz; ++i) {
        w->zero[i] = (slip_real_t)0;
    }
    wk->arg[0] = mhe->Xwin + (full ? N : c - 1) * nx;
    wk->arg[3] = w->zero;
    wk->arg[4] = w->zero;
    if (mhe->ekf->eval(wk->arg, wk->res, wk->iw, wk->w, 0) != 0) {
        return SLIP_ERR_EVAL;
    }
    x_pred = wk->res[EKF_X];
    x_ekf = w->x_ekf;
    obs = w->obs;

    /* accepted from here on: the window slides (or fills) by the new sample */
    mhe_put(mhe->U, nu, nn, full, c, u);
    mhe_put(mhe->DT, 1, nn, full, c, &wk->dt);
    mhe_put(mhe->Z, nz, nn, full, c, wk->z);
    mhe_put(mhe->M, nz, nn, full, c, wk->mask);
    mhe_put(mhe->Lbuf, nx * nx, nn, full, c, w->L_new);
    mhe_put(mhe->Xhat, nx, nn, full, c, x_ekf); /* column c replaced by the MHE estimate below */
    for (j = 0; j < nn; ++j) {
        w->node[j] = j <= c ? (slip_real_t)1 : (slip_real_t)0;
        for (i = 0; i < nz; ++i) {
            w->Mwin[i + j * nz] = j == 0 ? (slip_real_t)0 : mhe->M[i + j * nz] * w->node[j];
        }
    }
    /* warm start: previous solution shifted, new node predicted, inactive nodes at xbar, projected */
    memcpy(w->X0, mhe->Xwin, (size_t)(nx * nn) * sizeof *w->X0);
    mhe_put(w->X0, nx, nn, full, c, x_pred);
    for (j = c + 1; j < nn; ++j) {
        memcpy(w->X0 + j * nx, mhe->Xhat, (size_t)nx * sizeof *w->X0);
    }
    for (j = 0; j < nn; ++j) {
        for (i = 0; i < nx; ++i) {
            slip_real_t v = w->X0[i + j * nx];
            /* np.clip(v, lb, ub) = minimum(maximum(v, lb), ub) */
            v = v < mhe->lb[i] ? mhe->lb[i] : v;
            v = v > mhe->ub[i] ? mhe->ub[i] : v;
            w->X0[i + j * nx] = v;
        }
    }
    memcpy(w->X, w->X0, (size_t)(nx * nn) * sizeof *w->X);

    /* projected Gauss-Newton: Python's projected_gn_loop */
    w->tol = mhe->tol;
    w->arg[0] = w->X;
    mhe_bind_params(mhe, w->arg + 1);
    w->arg[13] = &w->tol;
    w->arg_bt[0] = w->X;
    w->arg_bt[1] = w->res[IT_D];
    w->arg_bt[2] = w->res[IT_GA];
    w->arg_bt[3] = w->res[IT_DEC];
    w->arg_bt[4] = w->res[IT_COST];
    w->arg_bt[5] = &w->alpha;
    mhe_bind_params(mhe, w->arg_bt + 6);
    converged = 0;
    have_prev = 0;
    have_prev_row = 0;
    cost = (slip_real_t)NAN;
    for (n = 1; n <= mhe->max_iter; ++n) {
        const slip_real_t *X_next;
        slip_real_t step, alpha; /* the loop in slip_real_t: no software double on a Cortex-M4F */
        if (mhe->iter->eval(w->arg, w->res, w->iw, w->w, 0) != 0) {
            converged = 0; /* a solver failure: not converged, the fallback is used */
            break;
        }
        X_next = w->res[IT_X_NEXT];
        cost = w->res[IT_COST_NEXT][0];
        step = w->res[IT_STEP_INF][0];
        if (!slip_all_finite(X_next, nx * nn) || !slip_all_finite(&step, 1)) {
            converged = 0;
            break;
        }
        alpha = w->res[IT_ALPHA][0];
        if (alpha == 0) {
            slip_real_t a = 1;
            int32_t t;
            /* double: the n_ls - 1 halvings; float: the full step again first (MHE_LS_RTOL_FLOAT) */
            for (t = SLIP_REAL_IS_FLOAT ? -1 : 0; t < mhe->n_ls - 1; ++t) {
                int ok;
                if (t >= 0) {
                    a *= d->ls_beta;
                }
                w->alpha = a;
                if (mhe->backtrack->eval(w->arg_bt, w->res_bt, w->iw, w->w, 0) != 0) {
                    break;
                }
                ok = w->res_bt[BT_OK][0] != 0;
#if SLIP_REAL_IS_FLOAT
                ok = ok || mhe_armijo_float(w, w->res_bt[BT_X], w->res_bt[BT_COST][0], a, nx * nn, d->ls_sigma);
#endif
                if (ok) {
                    X_next = w->res_bt[BT_X];
                    alpha = a;
                    cost = w->res_bt[BT_COST][0];
                    break;
                }
            }
            if (alpha == 0) {
                break; /* stalled: not converged */
            }
        }
        for (i = 0; i < nx; ++i) { /* per state (row of X), the largest step over the nodes */
            slip_real_t r = 0;
            for (j = 0; j < nn; ++j) {
                slip_real_t d = slip_abs(X_next[i + j * nx] - w->X[i + j * nx]);
                r = d > r ? d : r;
            }
            w->row[i] = r;
        }
        memcpy(w->X, X_next, (size_t)(nx * nn) * sizeof *w->X);
        converged = w->res[IT_CONVERGED][0] != 0
                    && (!have_prev || step <= d->max_rate * prev_step || prev_step <= mhe->tol);
        full_step = alpha == 1;
        if (!converged && mhe->est_factor >= 0 && full_step && have_prev_row) {
            /* two full steps in a row: every state's step contracted and the error left, estimated per
             * state as theta / (1 - theta) * step, is <= est_factor * tol */
            int all_contract = 1;
            slip_real_t est = 0;
            for (i = 0; i < nx; ++i) {
                slip_real_t r = w->row[i], pr = w->prev_row[i], theta;
                theta = r == 0 ? 0 : pr == 0 ? (slip_real_t)INFINITY : r / pr;
                if (!(theta <= d->max_rate)) {
                    all_contract = 0;
                    break;
                }
                theta = theta / (1 - theta) * r;
                est = theta > est ? theta : est;
            }
            if (all_contract) {
                converged = est <= mhe->est_factor * mhe->tol;
            }
        }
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
    iters = n > mhe->max_iter ? mhe->max_iter : n;
    if (!slip_all_finite(w->X, nx * nn)) {
        converged = 0;
        memcpy(w->X, w->X0, (size_t)(nx * nn) * sizeof *w->X); /* keep a usable warm start */
    }

    /* the estimate: the newest node (angles wrapped, unobservable slips held) or the EKF's */
    for (i = 0; i < m->n_slip; ++i) {
        if (obs[m->slip_index[i]] == 0) {
            warnings |= (uint32_t)SLIP_WARN_SLIP_HELD;
        }
    }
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
    for (j = 0; j < nn; ++j) {
        for (i = 0; i < nx; ++i) {
            slip_real_t v = w->X[i + j * nx];
            if (j <= c && (v <= mhe->lb[i] || v >= mhe->ub[i])) {
                ++n_active;
            }
            mhe->Xwin[i + j * nx] = m->angle_state_mask[i] ? mhe_wrap(v) : v;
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
        for (i = 0; i < nx; ++i) { /* diag(Lbar Lbar^T), summed as Python's factor_diag */
            slip_real_t d = 0;
            for (j = 0; j <= i; ++j) {
                d += mhe->Lbuf[i + j * nx] * mhe->Lbuf[i + j * nx];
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
