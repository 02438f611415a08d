/*
 * slip_bench: time of one estimator step per model, for every compiled-in model and estimator.
 *
 *   slip_bench [--iterations N] [--warmup N] [--json FILE]
 *
 * Each step is timed alone with clock_gettime(CLOCK_MONOTONIC) (the measured timer overhead, the
 * median of empty timed sections, is printed and subtracted). The inputs keep the wheels moving and
 * the measurements follow the estimate with small pseudo-random noise, so every step does the full
 * work (no held slips). Prints a table (median, p99, max ns per step) and the same as JSON (stdout,
 * or --json FILE). The MHE (when the generated folder has it) also reports its Gauss-Newton iterations
 * per step and fallback steps; its "bare generated call" is one mhe_stage call (the compact MHE's
 * per-stage residual and Jacobian blocks, called N times per Gauss-Newton iteration by the runtime,
 * with mhe_factor and the others: it has no single generated iteration call).
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "slipest/slipest.h"

#define MAX_ITER 2000000L

static double samples[MAX_ITER];

typedef struct {
    slip_ekf_t ekf;
    slip_ukf_t ukf;
    slip_smo_t smo;
    slip_mhe_t mhe;
    slip_kalman_out_t kout;
    slip_smo_out_t sout;
    slip_mhe_out_t mout;
} bench_state_t;

static bench_state_t st;

typedef struct {
    char model[64], est[8];
    double median, p99, max, mean;
    double raw_median; /* the bare generated function call, same arguments: the runtime's overhead peer */
    long n;
    double it_mean;    /* MHE: Gauss-Newton iterations per step (mean, max), fallback steps */
    long it_max, fallbacks;
} result_t;

static unsigned long lcg = 1u;
static double urand(void)
{
    lcg = (lcg * 1103515245u + 12345u) & 0x7fffffffu;
    return (double)lcg / (double)0x3fffffff - 1.0;
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y ? 1 : 0;
}

static void sample(const slip_model_t *m, const slip_real_t *x, long k, slip_real_t *u, slip_real_t *z)
{
    int32_t i;
    for (i = 0; i < m->nu; ++i) {
        u[i] = (slip_real_t)(1.0 + 0.3 * sin(1e-3 * (double)k + (double)i) + 0.01 * urand());
    }
    for (i = 0; i < m->nz; ++i) {
        int s = slip_state_index(m, m->measurement_names[i]);
        z[i] = (slip_real_t)((s >= 0 ? (double)x[s] : 0.0) + 0.002 * urand());
    }
}

/* est: 0 ekf, 1 ukf, 2 smo, 3 mhe; returns 0 if not available */
static const char *const names[4] = {"ekf", "ukf", "smo", "mhe"};

static int bench(const slip_model_t *m, int est, long iters, long warmup, double overhead, result_t *r)
{
    slip_real_t u[SLIP_NU_MAX], z[SLIP_NZ_MAX];
    const slip_real_t dt = (slip_real_t)0.02;
    const slip_real_t *x;
    long k, n = 0;
    slip_status_t s;
    double sum = 0.0, it_sum = 0.0;
    memset(&st, 0, sizeof st);
    r->it_mean = 0.0;
    r->it_max = 0;
    r->fallbacks = 0;
    if (est == 0) {
        s = slip_ekf_init(&st.ekf, m, NULL);
        x = slip_ekf_state(&st.ekf);
    } else if (est == 1) {
        s = slip_ukf_init(&st.ukf, m, NULL);
        x = slip_ukf_state(&st.ukf);
    } else if (est == 3) {
        s = slip_mhe_init(&st.mhe, m, NULL);
        x = slip_mhe_state(&st.mhe);
    } else {
        slip_smo_config_t cfg;
        s = slip_smo_default_config(m, &cfg);
        if (s == SLIP_OK) s = slip_smo_init(&st.smo, m, &cfg);
        x = slip_smo_state(&st.smo);
    }
    if (s != SLIP_OK) {
        /* not compiled in (SLIP_ERR_MODEL), or no default tuning/gains for a user's model: say which */
        fprintf(stderr, "slip_bench: %s %s not timed: init returned %s%s\n", m->name, names[est], slip_status_name(s),
                s == SLIP_ERR_MODEL ? " (not in this build)"
                : m->has_default_tuning ? "" : " (the model has no default tuning)");
        return 0;
    }
    for (k = 0; k < warmup + iters; ++k) {
        double t0, t1;
        sample(m, x, k, u, z);
        t0 = now_ns();
        if (est == 0) {
            s = slip_ekf_step(&st.ekf, u, z, NULL, dt, &st.kout);
        } else if (est == 1) {
            s = slip_ukf_step(&st.ukf, u, z, NULL, dt, &st.kout);
        } else if (est == 3) {
            s = slip_mhe_step(&st.mhe, u, z, NULL, dt, &st.mout);
        } else {
            s = slip_smo_step(&st.smo, u, z, NULL, dt, &st.sout);
        }
        t1 = now_ns();
        if (slip_status_is_error(s)) {
            fprintf(stderr, "slip_bench: %s step %ld failed: %s\n", m->name, k, slip_status_name(s));
            return 0;
        }
        if (k >= warmup) {
            double v = t1 - t0 - overhead;
            samples[n++] = v > 0 ? v : 0;
            sum += samples[n - 1];
            if (est == 3) {
                it_sum += (double)st.mout.iterations;
                if (st.mout.iterations > r->it_max) {
                    r->it_max = st.mout.iterations;
                }
                r->fallbacks += st.mout.converged ? 0 : 1;
            }
        }
    }
    qsort(samples, (size_t)n, sizeof samples[0], cmp_double);
    r->n = n;
    r->median = samples[n / 2];
    r->p99 = samples[(long)((double)(n - 1) * 0.99)];
    r->max = samples[n - 1];
    r->mean = sum / (double)n;
    r->it_mean = it_sum / (double)n;
    if (est == 3) {
        /* peer: one generated mhe_stage call with the arguments of the last stage evaluated */
        const slip_function_t *fn = st.mhe.fn[1];
        slip_mhe_work_t *wm = &st.mhe.work;
        long m2 = n < 20000 ? n : 20000;
        int32_t nx = st.mhe.model->nx;
        wm->res[0] = wm->out;
        wm->res[1] = wm->out + 1;
        wm->res[2] = wm->res[1] + nx;
        wm->res[3] = wm->res[2] + nx;
        wm->res[4] = wm->res[3] + nx * nx;
        wm->res[5] = wm->res[4] + nx * nx;
        for (k = 0; k < m2; ++k) {
            double t0 = now_ns(), t1, v;
            fn->eval(wm->arg, wm->res, wm->iw, wm->w, 0);
            t1 = now_ns();
            v = t1 - t0 - overhead;
            samples[k] = v > 0 ? v : 0;
        }
        qsort(samples, (size_t)m2, sizeof samples[0], cmp_double);
        r->raw_median = samples[m2 / 2];
        return 1;
    }
    {
        /* peer: the generated step alone, with the arguments of the last step (bound in the work arrays) */
        const slip_function_t *fn = est == 0 ? st.ekf.k.step : est == 1 ? st.ukf.k.step : st.smo.step;
        slip_kalman_work_t *wk = est == 0 ? &st.ekf.k.work : &st.ukf.k.work;
        slip_smo_work_t *ws = &st.smo.work;
        long m2 = n < 20000 ? n : 20000;
        if (est == 2) {
            ws->arg[6] = st.smo.lpf;
        }
        for (k = 0; k < m2; ++k) {
            double t0 = now_ns(), t1, v;
            if (est == 2) {
                fn->eval(ws->arg, ws->res, ws->iw, ws->w, 0);
            } else {
                fn->eval(wk->arg, wk->res, wk->iw, wk->w, 0);
            }
            t1 = now_ns();
            v = t1 - t0 - overhead;
            samples[k] = v > 0 ? v : 0;
        }
        qsort(samples, (size_t)m2, sizeof samples[0], cmp_double);
        r->raw_median = samples[m2 / 2];
    }
    return 1;
}

int main(int argc, char **argv)
{
    long iters = 100000, warmup = 1000, k;
    const char *json = NULL;
    result_t res[64];
    int nres = 0, i, e;
    double overhead;
    FILE *jf;
    for (i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--iterations") == 0 && i + 1 < argc) {
            iters = atol(argv[++i]);
        } else if (strcmp(argv[i], "--warmup") == 0 && i + 1 < argc) {
            warmup = atol(argv[++i]);
        } else if (strcmp(argv[i], "--json") == 0 && i + 1 < argc) {
            json = argv[++i];
        } else {
            fprintf(stderr, "usage: slip_bench [--iterations N] [--warmup N] [--json FILE]\n");
            return 2;
        }
    }
    if (iters < 1 || iters > MAX_ITER || warmup < 0) {
        fprintf(stderr, "slip_bench: --iterations 1..%ld, --warmup >= 0\n", MAX_ITER);
        return 2;
    }
    /* timer overhead: median of empty timed sections */
    for (k = 0; k < 10001; ++k) {
        double t0 = now_ns();
        double t1 = now_ns();
        samples[k] = t1 - t0;
    }
    qsort(samples, 10001, sizeof samples[0], cmp_double);
    overhead = samples[5000];

    printf("slipest runtime step times (%s, %ld iterations, dt 0.02 s; timer overhead %.0f ns subtracted)\n\n",
           SLIP_REAL_IS_FLOAT ? "float" : "double", iters, overhead);
    printf("caller-owned state: sizeof(slip_ekf_t) = sizeof(slip_ukf_t) = %u bytes, sizeof(slip_smo_t) = %u bytes, "
           "sizeof(slip_mhe_t) = %u bytes\n\n",
           (unsigned)sizeof(slip_ekf_t), (unsigned)sizeof(slip_smo_t), (unsigned)sizeof(slip_mhe_t));
    printf("| model | estimator | median ns | p99 ns | max ns | mean ns | bare generated call, median ns |\n"
           "|---|---|---|---|---|---|---|\n");
    for (i = 0; i < slip_model_count(); ++i) {
        const slip_model_t *m = slip_model_at(i);
        for (e = 0; e < 4 && nres < 64; ++e) {
            result_t *r = &res[nres];
            if (!bench(m, e, iters, warmup, overhead, r)) {
                continue;
            }
            strncpy(r->model, m->name, sizeof r->model - 1);
            r->model[sizeof r->model - 1] = '\0';
            strcpy(r->est, names[e]);
            printf("| %s | %s | %.0f | %.0f | %.0f | %.0f | %.0f |\n", r->model, r->est, r->median, r->p99, r->max,
                   r->mean, r->raw_median);
            ++nres;
        }
    }
    for (i = 0; i < nres; ++i) {
        if (strcmp(res[i].est, "mhe") == 0) {
            printf("\n%s mhe (N = %d): %.2f Gauss-Newton iterations per step (max %ld), %ld fallback step(s); "
                   "bare generated call = one mhe_stage (one stage of the window)\n", res[i].model, (int)slip_mhe_horizon(slip_find_model(res[i].model)),
                   res[i].it_mean, res[i].it_max, res[i].fallbacks);
        }
    }
    jf = json ? fopen(json, "w") : stdout;
    if (jf == NULL) {
        fprintf(stderr, "slip_bench: cannot write %s\n", json);
        return 2;
    }
    if (!json) {
        printf("\n");
    }
    fprintf(jf, "{\"precision\": \"%s\", \"iterations\": %ld, \"timer_overhead_ns\": %.1f, \"results\": [",
            SLIP_REAL_IS_FLOAT ? "float" : "double", iters, overhead);
    for (i = 0; i < nres; ++i) {
        fprintf(jf, "%s\n  {\"model\": \"%s\", \"estimator\": \"%s\", \"median_ns\": %.1f, \"p99_ns\": %.1f, "
                    "\"max_ns\": %.1f, \"mean_ns\": %.1f, \"bare_call_median_ns\": %.1f",
                i ? "," : "", res[i].model, res[i].est, res[i].median, res[i].p99, res[i].max, res[i].mean,
                res[i].raw_median);
        if (strcmp(res[i].est, "mhe") == 0) {
            fprintf(jf, ", \"iterations_mean\": %.3f, \"iterations_max\": %ld, \"fallbacks\": %ld", res[i].it_mean,
                    res[i].it_max, res[i].fallbacks);
        }
        fprintf(jf, "}");
    }
    fprintf(jf, "\n]}\n");
    if (json) {
        fclose(jf);
    }
    return 0;
}
