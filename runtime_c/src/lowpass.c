/* Butterworth low-pass of the SMO's equivalent control, discretised as Python's design_lowpass:
 * continuous state space in normalised companion coordinates, then zero-order hold (matrix exponential
 * of [[A, B], [0, 0]] dt, as scipy's cont2discrete) or the bilinear transform. Computed in double. */
#include "internal.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define N1 (SLIP_LPF_ORDER_MAX + 1)

/* c[0..n]: coefficients [1, c_{n-1}, ..., c_0] of the normalised Butterworth polynomial (np.poly of the poles). */
static void butterworth_poly(int n, double *c)
{
    double re[N1], im[N1];
    int k, j;
    re[0] = 1.0;
    im[0] = 0.0;
    for (k = 1; k <= n; ++k) {
        double th = M_PI * (double)(2 * k + n - 1) / (double)(2 * n);
        double pr = cos(th), pi = sin(th);
        /* a <- convolve(a, [1, -p]) */
        re[k] = 0.0;
        im[k] = 0.0;
        for (j = k; j >= 1; --j) {
            double ar = re[j - 1], ai = im[j - 1];
            re[j] = re[j] - (ar * pr - ai * pi);
            im[j] = im[j] - (ar * pi + ai * pr);
        }
    }
    for (k = 0; k <= n; ++k) {
        c[k] = re[k];
    }
}

/* c = a b, m x m row-major */
static void matmul(int m, const double *a, const double *b, double *c)
{
    int i, j, k;
    for (i = 0; i < m; ++i) {
        for (j = 0; j < m; ++j) {
            double s = 0.0;
            for (k = 0; k < m; ++k) {
                s += a[i * m + k] * b[k * m + j];
            }
            c[i * m + j] = s;
        }
    }
}

/* e = expm(a), m x m row-major: scaling and squaring with a Taylor series to full precision. */
static void expm(int m, const double *a, double *e)
{
    double s[N1 * N1], term[N1 * N1], tmp[N1 * N1];
    double norm = 0.0;
    int i, j, k, sq = 0;
    for (i = 0; i < m; ++i) {
        double row = 0.0;
        for (j = 0; j < m; ++j) {
            row += fabs(a[i * m + j]);
        }
        if (row > norm) {
            norm = row;
        }
    }
    while (norm > 0.5 && sq < 60) {
        norm /= 2.0;
        ++sq;
    }
    for (i = 0; i < m * m; ++i) {
        s[i] = ldexp(a[i], -sq);
        e[i] = 0.0;
        term[i] = 0.0;
    }
    for (i = 0; i < m; ++i) {
        e[i * m + i] = 1.0;
        term[i * m + i] = 1.0;
    }
    for (k = 1; k <= 30; ++k) {
        double mx = 0.0;
        matmul(m, term, s, tmp);
        for (i = 0; i < m * m; ++i) {
            term[i] = tmp[i] / (double)k;
            e[i] += term[i];
            if (fabs(term[i]) > mx) {
                mx = fabs(term[i]);
            }
        }
        if (mx < 1e-18) {
            break;
        }
    }
    for (k = 0; k < sq; ++k) {
        matmul(m, e, e, tmp);
        memcpy(e, tmp, (size_t)(m * m) * sizeof *e);
    }
}

/* Solve a x = b for x (n x n row-major a, n x nr row-major b), partial pivoting; a, b overwritten. */
static int solve(int n, double *a, double *b, int nr)
{
    int i, j, k, c;
    for (k = 0; k < n; ++k) {
        int p = k;
        for (i = k + 1; i < n; ++i) {
            if (fabs(a[i * n + k]) > fabs(a[p * n + k])) {
                p = i;
            }
        }
        if (a[p * n + k] == 0.0) {
            return 0;
        }
        if (p != k) {
            for (j = 0; j < n; ++j) {
                double t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
            for (c = 0; c < nr; ++c) {
                double t = b[k * nr + c];
                b[k * nr + c] = b[p * nr + c];
                b[p * nr + c] = t;
            }
        }
        for (i = k + 1; i < n; ++i) {
            double f = a[i * n + k] / a[k * n + k];
            for (j = k; j < n; ++j) {
                a[i * n + j] -= f * a[k * n + j];
            }
            for (c = 0; c < nr; ++c) {
                b[i * nr + c] -= f * b[k * nr + c];
            }
        }
    }
    for (k = n - 1; k >= 0; --k) {
        for (c = 0; c < nr; ++c) {
            double s = b[k * nr + c];
            for (j = k + 1; j < n; ++j) {
                s -= a[k * n + j] * b[j * nr + c];
            }
            b[k * nr + c] = s / a[k * n + k];
        }
    }
    return 1;
}

slip_status_t slip_lowpass_design(double cutoff_hz, double dt, int order, slip_lpf_method_t method, double *coef)
{
    double c[N1], A[SLIP_LPF_ORDER_MAX * SLIP_LPF_ORDER_MAX], B[SLIP_LPF_ORDER_MAX];
    double wc;
    int n = order, i, j;
    if (coef == NULL || n < 1 || n > SLIP_LPF_ORDER_MAX || (method != SLIP_LPF_ZOH && method != SLIP_LPF_TUSTIN)) {
        return SLIP_ERR_ARGUMENT;
    }
    if (!isfinite(cutoff_hz) || !isfinite(dt)) {
        return SLIP_ERR_NONFINITE;
    }
    if (!(cutoff_hz > 0) || !(dt > 0)) {
        return SLIP_ERR_ARGUMENT;
    }
    wc = 2.0 * M_PI * cutoff_hz;
    butterworth_poly(n, c); /* c[0] = 1, c[n - k] = c_k */
    for (i = 0; i < n * n; ++i) {
        A[i] = 0.0;
    }
    for (i = 0; i + 1 < n; ++i) {
        A[i * n + i + 1] = wc * 1.0;
    }
    for (j = 0; j < n; ++j) {
        A[(n - 1) * n + j] = wc * -c[n - j]; /* -c_j */
    }
    for (i = 0; i < n; ++i) {
        B[i] = 0.0;
    }
    B[n - 1] = wc * 1.0;
    if (method == SLIP_LPF_ZOH) {
        double em[N1 * N1], ms[N1 * N1];
        int m = n + 1;
        for (i = 0; i < m * m; ++i) {
            em[i] = 0.0;
        }
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                em[i * m + j] = A[i * n + j] * dt;
            }
            em[i * m + n] = B[i] * dt;
        }
        expm(m, em, ms);
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                coef[i * n + j] = ms[i * m + j];
            }
            coef[n * n + i] = ms[i * m + n];
        }
    } else {
        /* generalised bilinear, alpha = 1/2: Ad = (I - A dt/2)^-1 (I + A dt/2), Bd = (I - A dt/2)^-1 B dt */
        double ima[SLIP_LPF_ORDER_MAX * SLIP_LPF_ORDER_MAX], rhs[SLIP_LPF_ORDER_MAX * N1];
        int nr = n + 1;
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                double eye = i == j ? 1.0 : 0.0;
                ima[i * n + j] = eye - 0.5 * dt * A[i * n + j];
                rhs[i * nr + j] = eye + 0.5 * dt * A[i * n + j];
            }
            rhs[i * nr + n] = dt * B[i];
        }
        if (!solve(n, ima, rhs, nr)) {
            return SLIP_ERR_NOT_POSITIVE_DEFINITE;
        }
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                coef[i * n + j] = rhs[i * nr + j];
            }
            coef[n * n + i] = rhs[i * nr + n];
        }
    }
    for (i = 0; i < n * n + n; ++i) {
        if (!isfinite(coef[i])) {
            return SLIP_ERR_NONFINITE_RESULT;
        }
    }
    return SLIP_OK;
}
