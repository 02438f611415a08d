/* Minimal consumer of the installed slipest runtime: an EKF on the first compiled-in model, a few
 * steps with a moving input, prints the estimate. Exit 0 on success. */
#include <stdio.h>

#include <slipest/slipest.h>

int main(void)
{
    static slip_ekf_t ekf; /* caller-owned; static to keep it off a small stack */
    slip_ekf_out_t out;
    slip_real_t x0[SLIP_NX_MAX], u[SLIP_NU_MAX], z[SLIP_NZ_MAX];
    slip_real_t q[SLIP_NX_MAX], r[SLIP_NZ_MAX], p0[SLIP_NX_MAX * SLIP_NX_MAX];
    slip_ekf_config_t cfg = {NULL, NULL, NULL, NULL, NULL, {0, 0, 0, 0, 0}};
    const slip_model_t *m = slip_find_model("skid_steer") ? slip_find_model("skid_steer") : slip_model_at(0);
    slip_status_t s;
    int32_t i;
    int k;
    if (m == NULL) {
        fprintf(stderr, "consumer: no model compiled in\n");
        return 1;
    }
    for (i = 0; i < m->nz; ++i) {
        z[i] = 0;
    }
    slip_initial_state(m, z, NULL, x0);
    cfg.x0 = x0;
    if (!m->has_default_tuning) {
        /* a user's own model comes without a tuning: give one (here a plain one for the demonstration) */
        for (i = 0; i < m->nx; ++i) {
            q[i] = (slip_real_t)1e-4;
        }
        for (i = 0; i < m->nx * m->nx; ++i) {
            p0[i] = i % (m->nx + 1) == 0 ? (slip_real_t)1e-2 : (slip_real_t)0;
        }
        for (i = 0; i < m->nz; ++i) {
            r[i] = (slip_real_t)1e-4;
        }
        cfg.q = q;
        cfg.r = r;
        cfg.p0 = p0;
        printf("consumer: %s has no default tuning: q = 1e-4, r = 1e-4, P0 = 1e-2 I\n", m->name);
    }
    s = slip_ekf_init(&ekf, m, &cfg);
    if (s != SLIP_OK) {
        fprintf(stderr, "consumer: init: %s\n", slip_status_name(s));
        return 1;
    }
    for (k = 0; k < 100; ++k) {
        for (i = 0; i < m->nu; ++i) {
            u[i] = (slip_real_t)1;
        }
        for (i = 0; i < m->nz; ++i) {
            int j = slip_state_index(m, m->measurement_names[i]);
            z[i] = j >= 0 ? slip_ekf_state(&ekf)[j] : (slip_real_t)0;
        }
        s = slip_ekf_step(&ekf, u, z, NULL, (slip_real_t)0.02, &out);
        if (slip_status_is_error(s)) {
            fprintf(stderr, "consumer: step %d: %s\n", k, slip_status_name(s));
            return 1;
        }
    }
    printf("consumer: %s ekf after 100 steps:", m->name);
    for (i = 0; i < m->nx; ++i) {
        printf(" %s=%.6g", m->state_names[i], (double)out.x[i]);
    }
    printf("\n");
    return 0;
}
