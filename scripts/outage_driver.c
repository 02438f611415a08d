/*
 * outage_driver: the C runtime's EKF, UKF or MHE over a binary recording, writing after every step its
 * status, warnings and covariance; scripts/outage_runs.py builds it against a runtime build and reads
 * what it writes (the eigenvalues are numpy's).
 *
 *   outage_driver MODEL ekf|ukf|mhe IN.bin OUT.bin [MHE_TOL]
 *
 * IN.bin: int64 K, int64 nu, int64 nz, then K records of doubles: t, u[nu], z[nz], mask[nz] (0/1).
 * Sample 0 initialises the estimator (slip_initial_state from z, the model's default tuning); sample k
 * steps with dt = t[k] - t[k-1] (as slip_replay). MHE_TOL: the MHE's convergence tolerance (default: the
 * descriptor's, Python's MHEOptions.tol). OUT.bin: per step k = 1..K-1, int32 status, uint32
 * warnings, then the covariance after the step (nx*nx doubles, column-major): the filter's
 * (slip_<est>_covariance) or the MHE's newest arrival covariance (its arrival EKF's; the MHE has no
 * public accessor: read from its struct, Pbuf before the square-root runtime, L L^T of Lbuf after).
 * A measuring tool: it uses the runtime's struct internals and is not part of the library.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "slipest/slipest.h"

static slip_ekf_t ekf;
static slip_ukf_t ukf;
static slip_mhe_t mhe;

static void mhe_covariance(double *P, int32_t nx)
{
    int32_t i, j, k;
    const slip_real_t *a;
#if SLIP_MODEL_TYPES_VERSION >= 5
#ifdef SLIP_MHE_LBUF_RING
    a = mhe.Lbuf + ((mhe.lhead + mhe.count - 1) % (mhe.N + 1)) * nx * nx; /* a ring */
#else
    a = mhe.Lbuf + (mhe.count - 1) * nx * nx;
#endif
    for (j = 0; j < nx; ++j) {
        for (i = 0; i < nx; ++i) {
            double s = 0;
            for (k = 0; k <= (i < j ? i : j); ++k) {
                s += (double)a[i + k * nx] * (double)a[j + k * nx];
            }
            P[i + j * nx] = s;
        }
    }
#else
    (void)k;
    a = mhe.Pbuf + (mhe.count - 1) * nx * nx;
    for (j = 0; j < nx; ++j) {
        for (i = 0; i < nx; ++i) {
            P[i + j * nx] = (double)a[i + j * nx];
        }
    }
#endif
}

int main(int argc, char **argv)
{
    const slip_model_t *m;
    FILE *in, *out;
    int64_t head[3];
    int32_t nx, nu, nz, i, est;
    int64_t K, k;
    double *rec, t_prev = 0, P[SLIP_NX_MAX * SLIP_NX_MAX];
    slip_real_t u[SLIP_NU_MAX], z[SLIP_NZ_MAX], x0[SLIP_NX_MAX];
    uint8_t mask[SLIP_NZ_MAX];
    slip_status_t s;
    if (argc != 5 && argc != 6) {
        fprintf(stderr, "usage: outage_driver MODEL ekf|ukf|mhe IN.bin OUT.bin [MHE_TOL]\n");
        return 2;
    }
    m = slip_find_model(argv[1]);
    est = strcmp(argv[2], "ekf") == 0 ? 0 : strcmp(argv[2], "ukf") == 0 ? 1 : strcmp(argv[2], "mhe") == 0 ? 2 : -1;
    if (m == NULL || est < 0) {
        fprintf(stderr, "outage_driver: unknown model or estimator\n");
        return 2;
    }
    nx = m->nx;
    nu = m->nu;
    nz = m->nz;
    in = fopen(argv[3], "rb");
    out = fopen(argv[4], "wb");
    if (in == NULL || out == NULL || fread(head, sizeof head, 1, in) != 1 || head[1] != nu || head[2] != nz) {
        fprintf(stderr, "outage_driver: cannot read %s or write %s (or the dimensions differ)\n", argv[3], argv[4]);
        return 2;
    }
    K = head[0];
    rec = malloc((size_t)(1 + nu + 2 * nz) * sizeof *rec);
    for (k = 0; k < K; ++k) {
        uint32_t warnings = 0;
        int32_t st;
        if (fread(rec, sizeof *rec, (size_t)(1 + nu + 2 * nz), in) != (size_t)(1 + nu + 2 * nz)) {
            fprintf(stderr, "outage_driver: %s is short\n", argv[3]);
            return 2;
        }
        for (i = 0; i < nu; ++i) {
            u[i] = (slip_real_t)rec[1 + i];
        }
        for (i = 0; i < nz; ++i) {
            mask[i] = rec[1 + nu + nz + i] != 0;
            z[i] = mask[i] ? (slip_real_t)rec[1 + nu + i] : (slip_real_t)0;
        }
        if (k == 0) {
            slip_initial_state(m, z, mask, x0);
            if (est == 0) {
                slip_ekf_config_t c = {NULL, NULL, NULL, x0, NULL, {0, 0, 0, 0}};
                s = slip_ekf_init(&ekf, m, &c);
            } else if (est == 1) {
                slip_ukf_config_t c = {NULL, NULL, NULL, x0, NULL, {0, 0, 0, 0}};
                s = slip_ukf_init(&ukf, m, &c);
            } else {
                slip_mhe_config_t c;
                memset(&c, 0, sizeof c);
                c.x0 = x0;
                c.tol = argc == 6 ? atof(argv[5]) : 0.0;
                s = slip_mhe_init(&mhe, m, &c);
            }
            if (s != SLIP_OK) {
                fprintf(stderr, "outage_driver: init failed: %s\n", slip_status_name(s));
                return 2;
            }
            t_prev = rec[0];
            continue;
        }
        if (est == 0) {
            slip_ekf_out_t o;
            s = slip_ekf_step(&ekf, u, z, mask, (slip_real_t)(rec[0] - t_prev), &o);
            warnings = slip_status_is_error(s) ? 0 : o.warnings;
        } else if (est == 1) {
            slip_ukf_out_t o;
            s = slip_ukf_step(&ukf, u, z, mask, (slip_real_t)(rec[0] - t_prev), &o);
            warnings = slip_status_is_error(s) ? 0 : o.warnings;
        } else {
            slip_mhe_out_t o;
            s = slip_mhe_step(&mhe, u, z, mask, (slip_real_t)(rec[0] - t_prev), &o);
            warnings = slip_status_is_error(s) ? 0 : o.warnings;
        }
        t_prev = rec[0];
        if (est == 2) {
            mhe_covariance(P, nx);
        } else {
            const slip_real_t *c = est == 0 ? slip_ekf_covariance(&ekf) : slip_ukf_covariance(&ukf);
            for (i = 0; i < nx * nx; ++i) {
                P[i] = (double)c[i];
            }
        }
        st = (int32_t)s;
        fwrite(&st, sizeof st, 1, out);
        fwrite(&warnings, sizeof warnings, 1, out);
        fwrite(P, sizeof *P, (size_t)(nx * nx), out);
    }
    free(rec);
    fclose(in);
    return fclose(out) == 0 ? 0 : 1;
}
