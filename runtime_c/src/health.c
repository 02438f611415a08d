/* Health of the EKF, UKF, SMO and MHE: the innovation gate per measurement group, its re-opening, the
 * divergence test over a window of NIS, and the counters. Python's slipest.models.health (Health,
 * HealthPlan) is this code line by line; its module docstring gives the rules. */
#include "internal.h"

#if SLIP_REAL_IS_FLOAT
#define H_LOG logf
#define H_EXP expf
#define H_ERFC erfcf
#define H_HUGE HUGE_VALF
#else
#define H_LOG log
#define H_LOG1P log1p
#define H_EXP exp
#define H_ERFC erfc
#define H_HUGE HUGE_VAL
#endif

/* Python's chi2_quantile(p, k) from p's quantiles z = normal_quantile(p), z1 = normal_quantile((1 + p) / 2)
 * and k2 = chi2_quantile(p, 2), computed once: the divergence test's per-step threshold needs a square
 * root only. k2 = HUGE_VAL(F) for p = 1 (finite for every p < 1): then HUGE_VAL(F) for every k. */
static slip_real_t chi2_quantile(int32_t k, slip_real_t z, slip_real_t z1, slip_real_t k2)
{
    slip_real_t c, v;
    if (!(k2 < H_HUGE)) {
        return H_HUGE;
    }
    if (k == 1) {
        return z1 * z1;
    }
    if (k == 2) {
        return k2;
    }
    c = (slip_real_t)2 / ((slip_real_t)9 * (slip_real_t)k);
    v = 1 - c + z * slip_sqrt(c);
    return (slip_real_t)k * v * v * v;
}

#if SLIP_HEALTH_ANY_PROBABILITY
/* The standard normal quantile of p in (0, 1): Acklam's rational approximation (relative error 1.2e-9)
 * and one Halley step on 0.5 erfc(-x / sqrt 2) = p, to the precision of the build (Python: statistics
 * NormalDist.inv_cdf). Only at init, for a probability other than the descriptor's default. The step is
 * needed in float too: the approximation evaluated in float is off by up to ~2,700 ulp (near p = 0.975,
 * cancellation in its central branch), 3 ulp after it. */
static slip_real_t normal_quantile(slip_real_t p)
{
    static const slip_real_t a[6] = {(slip_real_t)-3.969683028665376e+01, (slip_real_t)2.209460984245205e+02,
                                     (slip_real_t)-2.759285104469687e+02, (slip_real_t)1.383577518672690e+02,
                                     (slip_real_t)-3.066479806614716e+01, (slip_real_t)2.506628277459239e+00};
    static const slip_real_t b[5] = {(slip_real_t)-5.447609879822406e+01, (slip_real_t)1.615858368580409e+02,
                                     (slip_real_t)-1.556989798598866e+02, (slip_real_t)6.680131188771972e+01,
                                     (slip_real_t)-1.328068155288572e+01};
    static const slip_real_t c[6] = {(slip_real_t)-7.784894002430293e-03, (slip_real_t)-3.223964580411365e-01,
                                     (slip_real_t)-2.400758277161838e+00, (slip_real_t)-2.549732539343734e+00,
                                     (slip_real_t)4.374664141464968e+00, (slip_real_t)2.938163982698783e+00};
    static const slip_real_t d[4] = {(slip_real_t)7.784695709041462e-03, (slip_real_t)3.224671290700398e-01,
                                     (slip_real_t)2.445134137142996e+00, (slip_real_t)3.754408661907416e+00};
    const slip_real_t sqrt2pi = (slip_real_t)2.5066282746310002, inv_sqrt2 = (slip_real_t)0.7071067811865476;
    slip_real_t q, r, x, e, u;
    if (p > (slip_real_t)0.5) { /* upper half by symmetry: 1 - p is where the digits are */
        return -normal_quantile(1 - p);
    }
    if (p < (slip_real_t)0.02425) {
        q = slip_sqrt(-2 * H_LOG(p));
        x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5])
            / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    } else {
        q = p - (slip_real_t)0.5;
        r = q * q;
        x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q
            / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
    }
    e = (slip_real_t)0.5 * H_ERFC(-x * inv_sqrt2) - p;
    u = e * sqrt2pi * H_EXP(x * x / 2);
    return x - u / (1 + x * u / 2);
}

/* Python's chi2_quantile(p, 2) = -2 log(1 - p), p in [0.5, 1). */
static slip_real_t chi2_quantile_2(slip_real_t p)
{
#if SLIP_REAL_IS_FLOAT
    return -2 * H_LOG(1 - p); /* 1 - p exact for p in [0.5, 1] (Sterbenz): no log1pf linked */
#else
    return -2 * H_LOG1P(-p);
#endif
}
#endif

/* A double setting of the config in slip_real_t, 0 taking the default @p d. The checks are then made on
 * the value the runtime computes with, in its precision: a float build compares no double (libgcc's
 * soft-float double compares, ~320 B on a single-precision FPU), and tests a given 0 on the bits (a
 * nonzero double that rounds to 0 in float is then out of range, not the default). */
static slip_real_t setting(double given, slip_real_t d)
{
#if SLIP_REAL_IS_FLOAT
    uint64_t b;
    memcpy(&b, &given, sizeof b);
    return (b << 1) == 0 ? d : (slip_real_t)given; /* +-0 */
#else
    return given != 0 ? given : d;
#endif
}

slip_status_t slip_health_init(slip_health_t *h, const slip_model_t *m, const slip_health_config_t *cfg)
{
    static const slip_health_config_t none = {0, 0, 0, 0, 0};
    const slip_health_defaults_t *d = m->health_defaults;
    slip_real_t pg, pd, ts;
    int32_t reopen, window, i, k, largest = 0;
    int gate_default, div_default;
    if (d == NULL || d->group == NULL || d->n_groups < 0 || d->n_groups > SLIP_NZ_MAX) {
        return SLIP_ERR_MODEL;
    }
    if (cfg == NULL) {
        cfg = &none;
    }
    pg = setting(cfg->gate_probability, d->gate_probability);
    pd = setting(cfg->divergence_probability, d->divergence_probability);
    reopen = cfg->reopen_after != 0 ? cfg->reopen_after : d->reopen_after;
    window = cfg->divergence_window != 0 ? cfg->divergence_window : d->divergence_window;
    ts = setting(cfg->start_reopen_s, d->start_reopen_s);
    if (isnan(pg) || isnan(pd) || isnan(ts)) {
        return SLIP_ERR_NONFINITE;
    }
    if (!(pg >= (slip_real_t)0.5 && pg <= 1) || !(pd >= (slip_real_t)0.5 && pd <= 1) || !(ts > 0) || reopen < 1
        || window < 1 || window > SLIP_HEALTH_WINDOW_MAX) {
        return SLIP_ERR_ARGUMENT;
    }
    /* the descriptor's quantiles where the probability is the default one */
    gate_default = pg == d->gate_probability;
    div_default = pd == d->divergence_probability;
#if !SLIP_HEALTH_ANY_PROBABILITY
    if ((!gate_default && pg < 1) || (!div_default && pd < 1)) {
        return SLIP_ERR_ARGUMENT; /* no quantile code in this build */
    }
#endif
    for (i = 0; i < m->nz; ++i) {
        if (d->group[i] < 0 || d->group[i] >= d->n_groups) {
            return SLIP_ERR_MODEL;
        }
    }
    for (k = 0; k < d->n_groups; ++k) { /* largest group */
        int32_t n = 0;
        for (i = 0; i < m->nz; ++i) {
            n += d->group[i] == k;
        }
        largest = n > largest ? n : largest;
    }
    if (gate_default && pg < 1 && (d->gate_threshold == NULL || d->n_gate_threshold < largest)) {
        return SLIP_ERR_MODEL;
    }
    memset(h, 0, sizeof *h);
    h->group = d->group;
    h->n_groups = d->n_groups;
    h->reopen_after = reopen;
    h->window = window;
    h->start_reopen_s = ts;
    for (k = 0; k <= SLIP_NZ_MAX; ++k) {
        h->threshold[k] = H_HUGE;
    }
    if (pg < 1 && gate_default) {
        for (k = 1; k <= largest; ++k) {
            h->threshold[k] = d->gate_threshold[k - 1];
        }
    }
#if SLIP_HEALTH_ANY_PROBABILITY
    else if (pg < 1) {
        /* not the default: given (nonzero); (1 + p) / 2 of the double given, rounded once */
        slip_real_t z = normal_quantile(pg), z1 = normal_quantile((slip_real_t)(0.5 + 0.5 * cfg->gate_probability));
        slip_real_t k2 = chi2_quantile_2(pg);
        for (k = 1; k <= largest; ++k) {
            h->threshold[k] = chi2_quantile(k, z, z1, k2);
        }
    }
#endif
    h->div_chi2_2 = H_HUGE;
    if (pd < 1 && div_default) {
        h->div_z = d->divergence_z;
        h->div_z1 = d->divergence_z1;
        h->div_chi2_2 = d->divergence_chi2_2;
    }
#if SLIP_HEALTH_ANY_PROBABILITY
    else if (pd < 1) {
        h->div_z = normal_quantile(pd);
        h->div_z1 = normal_quantile((slip_real_t)(0.5 + 0.5 * cfg->divergence_probability));
        h->div_chi2_2 = chi2_quantile_2(pd);
    }
#endif
    return SLIP_OK;
}

void slip_health_reset(slip_health_t *h)
{
    memset(h->consecutive, 0, sizeof h->consecutive);
    memset(h->ring_nis, 0, sizeof h->ring_nis);
    memset(h->ring_dof, 0, sizeof h->ring_dof);
    h->ring_count = 0;
    h->ring_pos = 0;
    h->ring_prefix = 0;
    h->ring_dof_total = 0;
    memset(h->standing, 0, sizeof h->standing);
    memset(&h->counters, 0, sizeof h->counters);
}

/* Only what a step reads is set (the groups', the measurements' entries; no memset of the whole plan):
 * the standing times are copied by slip_health_starts, the one function that changes them. */
void slip_health_plan(const slip_health_t *h, int32_t nz, const slip_real_t *mask, slip_health_plan_t *p)
{
    int32_t j, g;
    for (g = 0; g < h->n_groups; ++g) {
        p->present[g] = 0;
        p->consecutive[g] = h->consecutive[g];
    }
    for (j = 0; j < nz && j < SLIP_NZ_MAX; ++j) {
        p->present[h->group[j]] += mask[j] != 0;
        p->gated[j] = 0;
    }
    p->reopened = 0;
    p->warnings = 0;
    p->push = 0;
    p->dof = 0;
    p->nis = 0;
    p->has_standing = 0;
    p->n_reopen = 0;
}

int slip_health_needs_gate(const slip_health_t *h, const slip_health_plan_t *p, slip_real_t nis_full)
{
    int32_t g;
    slip_real_t thr = H_HUGE;
    for (g = 0; g < h->n_groups; ++g) {
        if (p->present[g] > 0 && h->threshold[p->present[g]] < thr) {
            thr = h->threshold[p->present[g]];
        }
    }
    return nis_full > thr;
}

void slip_health_passed(const slip_health_t *h, slip_health_plan_t *p)
{
    int32_t g;
    for (g = 0; g < h->n_groups; ++g) {
        if (p->present[g] > 0) {
            p->consecutive[g] = 0;
        }
    }
}

int slip_health_gate(const slip_health_t *h, slip_health_plan_t *p, int32_t nz, const slip_real_t *group_nis,
                     slip_real_t *mask)
{
    int32_t g, j, changed = 0;
    for (g = 0; g < h->n_groups; ++g) {
        int32_t k = p->present[g];
        if (k == 0) {
            continue;
        }
        if (!(group_nis[g] > h->threshold[k])) {
            p->consecutive[g] = 0;
        } else if (p->consecutive[g] < h->reopen_after) {
            p->consecutive[g] += 1;
            for (j = 0; j < nz && j < SLIP_NZ_MAX; ++j) {
                if (h->group[j] == g && mask[j] != 0) {
                    p->gated[j] = 1;
                    mask[j] = 0;
                    changed = 1;
                }
            }
        } else {
            p->reopened += 1;
        }
    }
    if (changed) {
        p->warnings |= (uint32_t)SLIP_WARN_GATED;
    }
    return changed;
}

uint32_t slip_health_update(const slip_health_t *h, slip_health_plan_t *p, int32_t nz, slip_real_t nis,
                            const slip_real_t *mask_used)
{
    int32_t j, dof = 0;
    for (j = 0; j < nz && j < SLIP_NZ_MAX; ++j) {
        dof += mask_used[j] != 0;
    }
    if (dof > 0) {
        p->push = 1;
        p->nis = nis;
        p->dof = dof;
        if ((h->ring_count + 1 < h->window ? h->ring_count + 1 : h->window) == h->window) {
            /* the ring with this step's entry, summed in ring order (as Python): the entries before
             * ring_pos (their sum in that order kept by commit: the same additions, so the same
             * float), this step's, the entries after it; the channels from their kept total (integers) */
            slip_real_t total = h->ring_prefix + nis;
            int32_t i, D = h->ring_dof_total - h->ring_dof[h->ring_pos] + dof;
            for (i = h->ring_pos + 1; i < h->window; ++i) {
                total += h->ring_nis[i];
            }
            if (total > chi2_quantile(D, h->div_z, h->div_z1, h->div_chi2_2)) {
                p->warnings |= (uint32_t)SLIP_WARN_DIVERGED;
            }
        }
    }
    return p->warnings;
}

int32_t slip_health_starts(const slip_health_t *h, slip_health_plan_t *p, const slip_model_t *m,
                           const slip_real_t *obs, slip_real_t dt)
{
    int32_t s;
    p->n_reopen = 0;
    memcpy(p->standing, h->standing, sizeof p->standing);
    p->has_standing = 1;
    for (s = 0; s < m->n_slip; ++s) { /* slip_index is increasing */
        int32_t i = m->slip_index[s];
        if (obs[i] == 0) {
            p->standing[i] += dt;
        } else {
            if (p->standing[i] >= h->start_reopen_s) {
                p->reopen[p->n_reopen++] = i;
            }
            p->standing[i] = 0;
        }
    }
    return p->n_reopen;
}

/* Slip i's row and column of P = L L^T set to the prior's (variance p0_ii, cross-covariances 0) in the
 * factor: rows and columns before i kept, row i sqrt(p0_ii) e_i^T, the trailing block the factor of
 * L_22 L_22^T + v v^T (v = L[i+1:, i]) by Givens rotations (no subtraction: positive definite in float). */
static void reopen_slip(slip_real_t *L, slip_real_t *P, int32_t nx, int32_t i, slip_real_t p0_ii)
{
    slip_real_t v[SLIP_NX_MAX];
    int32_t j, k;
    for (k = 0; k < nx; ++k) {
        v[k] = 0;
        if (k > i) {
            v[k] = L[k + i * nx];
            L[k + i * nx] = 0;
        } else if (k < i) {
            L[i + k * nx] = 0;
        }
        if (P != NULL) {
            P[i + k * nx] = 0;
            P[k + i * nx] = 0;
        }
    }
    L[i + i * nx] = slip_sqrt(p0_ii);
    if (P != NULL) {
        P[i + i * nx] = p0_ii;
    }
    for (k = i + 1; k < nx; ++k) {
        slip_real_t lkk = L[k + k * nx], vk = v[k];
        slip_real_t r = slip_sqrt(lkk * lkk + vk * vk);
        L[k + k * nx] = r;
        for (j = k + 1; j < nx; ++j) {
            slip_real_t ljk = L[j + k * nx];
            L[j + k * nx] = (lkk * ljk + vk * v[j]) / r;
            v[j] = (lkk * v[j] - vk * ljk) / r;
        }
    }
}

void slip_health_reopen(const slip_health_plan_t *p, const slip_real_t *p0, int32_t p0_stride, int32_t nx,
                        slip_real_t *L, slip_real_t *P)
{
    int32_t s;
    for (s = 0; s < p->n_reopen; ++s) {
        reopen_slip(L, P, nx, p->reopen[s], p0[p->reopen[s] * p0_stride]);
    }
}

void slip_health_commit(slip_health_t *h, const slip_health_plan_t *p, int32_t nz)
{
    int32_t j;
    slip_health_counters_t *c = &h->counters;
    for (j = 0; j < h->n_groups; ++j) {
        h->consecutive[j] = p->consecutive[j];
    }
    if (p->has_standing) {
        memcpy(h->standing, p->standing, sizeof h->standing);
    }
    c->start_reopened += (uint32_t)p->n_reopen;
    if (p->push) {
        int32_t pos = h->ring_pos;
        h->ring_dof_total += p->dof - h->ring_dof[pos];
        h->ring_nis[pos] = p->nis;
        h->ring_dof[pos] = (uint8_t)p->dof;
        h->ring_count = h->ring_count + 1 < h->window ? h->ring_count + 1 : h->window;
        if (pos + 1 < h->window) {
            h->ring_prefix += p->nis; /* the next update's entries before ring_pos, in ring order */
            h->ring_pos = pos + 1;
        } else {
            h->ring_prefix = 0;
            h->ring_pos = 0;
        }
    }
    c->steps += 1;
    if (p->warnings & (uint32_t)SLIP_WARN_GATED) { /* gated[] is 0 without it (slip_health_gate) */
        for (j = 0; j < nz && j < SLIP_NZ_MAX; ++j) {
            c->gated_channels[j] += p->gated[j];
        }
        c->gated_steps += 1;
    }
    c->reopened += (uint32_t)p->reopened;
    c->diverged_steps += (p->warnings & (uint32_t)SLIP_WARN_DIVERGED) != 0;
}
