/* Butterworth low-pass of the SMO's equivalent control, discretised as Python's design_lowpass:
 * continuous state space in normalised companion coordinates, then zero-order hold (matrix exponential
 * of [[A, B], [0, 0]] dt, as scipy's cont2discrete) or the bilinear transform.
 * Computed in slip_real_t with + - * / only (no libm): in the float build on a Cortex-M4F it runs on the
 * single-precision FPU and pulls in no software double-precision code. First order (the lean SMO's) has
 * its own few lines, the general code's operations on the entries that are not 0 or 1 (the same values,
 * bit for bit); built with SLIP_LPF_ORDER_MAX 1, that is all there is. */
#include "internal.h"

#define N1 (SLIP_LPF_ORDER_MAX + 1)

/* Taylor series stop: terms below this (the squared-up exponential is then exact to rounding) */
#define EXPM_TOL (SLIP_REAL_IS_FLOAT ? (slip_real_t)1e-10 : (slip_real_t)1e-18)

#if SLIP_LPF_ORDER_MAX != 1 && SLIP_LPF_ORDER_MAX != 4
#error "SLIP_LPF_ORDER_MAX: 4 or 1 (butter_poly has the orders 1 to 4)"
#endif

#if SLIP_LPF_ORDER_MAX > 1
/* [1, c_{n-1}, ..., c_0] of the normalised Butterworth polynomials, orders 1 to 4: the values of
 * Python's butterworth_poly (np.poly of the poles), so the double build matches it to rounding; a table of
 * slip_real_t, so the float build converts nothing at run time. */
static const slip_real_t butter_poly[SLIP_LPF_ORDER_MAX][N1] = {
    {1.0, 1.0},
    {1.0, 1.4142135623730951, 1.0},
    {1.0, 2.0, 2.0, 1.0},
    {1.0, 2.613125929752754, 3.4142135623730967, 2.613125929752754, 1.0},
};

/* c = a b, m x m row-major */
static void matmul(int m, const slip_real_t *a, const slip_real_t *b, slip_real_t *c)
{
    int i, j, k;
    for (i = 0; i < m; ++i) {
        for (j = 0; j < m; ++j) {
            slip_real_t s = 0;
            for (k = 0; k < m; ++k) {
                s += a[i * m + k] * b[k * m + j];
            }
            c[i * m + j] = s;
        }
    }
}

/* e = expm(a), m x m row-major: scaling (by exact halvings) and squaring with a Taylor series. */
static void expm(int m, const slip_real_t *a, slip_real_t *e)
{
    slip_real_t s[N1 * N1], term[N1 * N1], tmp[N1 * N1];
    slip_real_t norm = 0, scale = 1;
    int i, j, k, sq = 0;
    for (i = 0; i < m; ++i) {
        slip_real_t row = 0;
        for (j = 0; j < m; ++j) {
            row += slip_abs(a[i * m + j]);
        }
        if (row > norm) {
            norm = row;
        }
    }
    while (norm > (slip_real_t)0.5 && sq < 60) {
        norm *= (slip_real_t)0.5;
        scale *= (slip_real_t)0.5;
        ++sq;
    }
    for (i = 0; i < m * m; ++i) {
        s[i] = a[i] * scale;
        e[i] = 0;
        term[i] = 0;
    }
    for (i = 0; i < m; ++i) {
        e[i * m + i] = 1;
        term[i * m + i] = 1;
    }
    for (k = 1; k <= 30; ++k) {
        slip_real_t mx = 0, inv_k = (slip_real_t)1 / (slip_real_t)k;
        matmul(m, term, s, tmp);
        for (i = 0; i < m * m; ++i) {
            term[i] = tmp[i] * inv_k;
            e[i] += term[i];
            if (slip_abs(term[i]) > mx) {
                mx = slip_abs(term[i]);
            }
        }
        if (mx < EXPM_TOL) {
            break;
        }
    }
    for (k = 0; k < sq; ++k) {
        matmul(m, e, e, tmp);
        memcpy(e, tmp, (size_t)(m * m) * sizeof *e);
    }
}

/* Solve a x = b for x (n x n row-major a, n x nr row-major b), partial pivoting; a, b overwritten. */
static int solve(int n, slip_real_t *a, slip_real_t *b, int nr)
{
    int i, j, k, c;
    for (k = 0; k < n; ++k) {
        int p = k;
        for (i = k + 1; i < n; ++i) {
            if (slip_abs(a[i * n + k]) > slip_abs(a[p * n + k])) {
                p = i;
            }
        }
        if (a[p * n + k] == 0) {
            return 0;
        }
        if (p != k) {
            for (j = 0; j < n; ++j) {
                slip_real_t t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
            for (c = 0; c < nr; ++c) {
                slip_real_t t = b[k * nr + c];
                b[k * nr + c] = b[p * nr + c];
                b[p * nr + c] = t;
            }
        }
        for (i = k + 1; i < n; ++i) {
            slip_real_t f = a[i * n + k] / a[k * n + k];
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
            slip_real_t s = b[k * nr + c];
            for (j = k + 1; j < n; ++j) {
                s -= a[k * n + j] * b[j * nr + c];
            }
            b[k * nr + c] = s / a[k * n + k];
        }
    }
    return 1;
}
#endif

/* The first-order design, [Ad, Bd] into coef. ZOH: the exponential of [[a, b], [0, 0]] (a = -wc dt,
 * b = wc dt) as expm computes it: [[e, f], [0, 1]] with the series' terms [[t, u], [0, 0]] (t_k = t_{k-1} a / k,
 * u_k = t_{k-1} b / k) and the squarings [[e^2, e f + f], [0, 1]]. Tustin: solve's 1 x 1 system. */
static int design_first_order(slip_real_t wc, slip_real_t dt, slip_lpf_method_t method, slip_real_t *coef)
{
    if (method == SLIP_LPF_ZOH) {
        slip_real_t a = -wc * dt, b = wc * dt;
        slip_real_t norm = slip_abs(a) + slip_abs(b), scale = 1, t = 1, e = 1, f = 0;
        int k, sq = 0;
        while (norm > (slip_real_t)0.5 && sq < 60) {
            norm *= (slip_real_t)0.5;
            scale *= (slip_real_t)0.5;
            ++sq;
        }
        a *= scale;
        b *= scale;
        for (k = 1; k <= 30; ++k) {
            slip_real_t inv_k = (slip_real_t)1 / (slip_real_t)k;
            slip_real_t u = t * b * inv_k;
            t = t * a * inv_k;
            e += t;
            f += u;
            if ((slip_abs(t) > slip_abs(u) ? slip_abs(t) : slip_abs(u)) < EXPM_TOL) {
                break;
            }
        }
        for (k = 0; k < sq; ++k) {
            f = e * f + f;
            e = e * e;
        }
        coef[0] = e;
        coef[1] = f;
    } else {
        slip_real_t h = (slip_real_t)0.5 * dt, A = -wc;
        slip_real_t ima = (slip_real_t)1 - h * A;
        if (ima == 0) {
            return 0;
        }
        coef[0] = ((slip_real_t)1 + h * A) / ima;
        coef[1] = dt * wc / ima;
    }
    return 1;
}

slip_status_t slip_lowpass_design(slip_real_t cutoff_hz, slip_real_t dt, int order, slip_lpf_method_t method,
                                  slip_real_t *coef)
{
    slip_real_t wc;
    int n = order;
    if (coef == NULL || n < 1 || n > SLIP_LPF_ORDER_MAX || (method != SLIP_LPF_ZOH && method != SLIP_LPF_TUSTIN)) {
        return SLIP_ERR_ARGUMENT;
    }
    if (!slip_all_finite(&cutoff_hz, 1) || !slip_all_finite(&dt, 1)) {
        return SLIP_ERR_NONFINITE;
    }
    if (!(cutoff_hz > 0) || !(dt > 0)) {
        return SLIP_ERR_ARGUMENT;
    }
    wc = (slip_real_t)6.283185307179586 * cutoff_hz; /* 2 pi cutoff */
    if (n == 1) {
        if (!design_first_order(wc, dt, method, coef)) {
            return SLIP_ERR_NOT_POSITIVE_DEFINITE;
        }
        return slip_all_finite(coef, 2) ? SLIP_OK : SLIP_ERR_NONFINITE_RESULT;
    }
#if SLIP_LPF_ORDER_MAX > 1
    {
    slip_real_t A[SLIP_LPF_ORDER_MAX * SLIP_LPF_ORDER_MAX], B[SLIP_LPF_ORDER_MAX];
    const slip_real_t *c = butter_poly[n - 1]; /* c[0] = 1, c[n - k] = c_k */
    int i, j;
    for (i = 0; i < n * n; ++i) {
        A[i] = 0;
    }
    for (i = 0; i + 1 < n; ++i) {
        A[i * n + i + 1] = wc;
    }
    for (j = 0; j < n; ++j) {
        A[(n - 1) * n + j] = wc * -c[n - j]; /* -c_j */
    }
    for (i = 0; i < n; ++i) {
        B[i] = 0;
    }
    B[n - 1] = wc;
    if (method == SLIP_LPF_ZOH) {
        slip_real_t em[N1 * N1], ms[N1 * N1];
        int m = n + 1;
        for (i = 0; i < m * m; ++i) {
            em[i] = 0;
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
        slip_real_t ima[SLIP_LPF_ORDER_MAX * SLIP_LPF_ORDER_MAX], rhs[SLIP_LPF_ORDER_MAX * N1];
        slip_real_t h = (slip_real_t)0.5 * dt;
        int nr = n + 1;
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                slip_real_t eye = i == j ? (slip_real_t)1 : (slip_real_t)0;
                ima[i * n + j] = eye - h * A[i * n + j];
                rhs[i * nr + j] = eye + h * A[i * n + j];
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
    return slip_all_finite(coef, n * n + n) ? SLIP_OK : SLIP_ERR_NONFINITE_RESULT;
    }
#else
    return SLIP_ERR_ARGUMENT; /* not reached: n <= SLIP_LPF_ORDER_MAX */
#endif
}
