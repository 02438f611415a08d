/*
 * slip_math_f (the float build's math, generated/slip_math_f.c) against the host's double libm: the
 * max error of each float result, in ulp of the exact result, over a sweep of float bit patterns (the
 * whole finite range, denser where the estimators live: |x| <= 64), the special values (+-0, +-Inf,
 * NaN, C99 Annex F cases of atan2), and exactness of floor/ceil/fmin/fmax against libm's.
 *
 *   test_math_f [STRIDE]   STRIDE (default 32771): test every STRIDE-th float bit pattern of the whole
 *                          range and every STRIDE/64-th below 64; 1 tests every float (slow: minutes).
 * Prints the max ulp error per function; exit 1 when one exceeds its documented bound (1 or 2 ulp),
 * or a special value or an exact function is wrong.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "slip_math_f.h"


static int failures;

static float f_of(uint32_t u)
{
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}

static uint32_t u_of(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

/* error of got in ulp of the float nearest to ref (ulp of a float subnormal: 2^-149) */
static double ulp_err(float got, double ref)
{
    int e;
    double ulp;
    if (isnan(ref) || isnan(got)) {
        return (isnan(ref) && isnan(got)) ? 0.0 : 1e30;
    }
    if (isinf(ref) || isinf(got)) {
        return ((double)got == ref) ? 0.0 : 1e30;
    }
    (void)frexp(ref, &e); /* |ref| in [2^(e-1), 2^e): float ulp 2^(e-24) */
    ulp = ldexp(1.0, (e - 24 < -149) ? -149 : e - 24);
    return fabs((double)got - ref) / ulp;
}

typedef struct {
    const char *name;
    double bound; /* the documented bound (slip_math_f.h), ulp */
    double max;
    float worst_x, worst_y;
    long n;
} stat_t;

static void record(stat_t *s, double err, float x, float y)
{
    ++s->n;
    if (err > s->max) {
        s->max = err;
        s->worst_x = x;
        s->worst_y = y;
    }
}

static int same(float a, float b) /* bit-identical, or both NaN */
{
    return u_of(a) == u_of(b) || (isnan(a) && isnan(b));
}

/* slip_sincosf: the bits of slip_sinf and slip_cosf (the generated code calls it for both) */
static void check_sincos(float x)
{
    const slip_sincosf_t sc = slip_sincosf(x);
    if (!same(sc.s, slip_sinf(x)) || !same(sc.c, slip_cosf(x))) {
        printf("FAIL sincosf(%a) = (%a, %a), sinf %a, cosf %a\n", (double)x, (double)sc.s, (double)sc.c,
               (double)slip_sinf(x), (double)slip_cosf(x));
        ++failures;
    }
}

static void check_one(stat_t *st, float x)
{
    record(&st[0], ulp_err(slip_sinf(x), sin((double)x)), x, 0.0f);
    record(&st[1], ulp_err(slip_cosf(x), cos((double)x)), x, 0.0f);
    record(&st[2], ulp_err(slip_tanf(x), tan((double)x)), x, 0.0f);
    record(&st[3], ulp_err(slip_atanf(x), atan((double)x)), x, 0.0f);
    check_sincos(x);
}

/* fmin/fmax: as libm's; of two zeros either one (C99 F.9.9.2: the sign of a zero result is unspecified) */
static int same_minmax(float got, float want, float x, float y)
{
    return same(got, want) || (x == 0.0f && y == 0.0f && got == 0.0f && want == 0.0f);
}

static void check_exact(float x, float y)
{
    if (!same(slip_floorf(x), floorf(x)) || !same(slip_ceilf(x), ceilf(x))
        || !same_minmax(slip_fminf(x, y), fminf(x, y), x, y) || !same_minmax(slip_fmaxf(x, y), fmaxf(x, y), x, y)) {
        printf("FAIL exact functions at x = %a, y = %a: floor %a (libm %a), ceil %a (%a), fmin %a (%a), fmax %a (%a)\n",
               (double)x, (double)y, (double)slip_floorf(x), (double)floorf(x), (double)slip_ceilf(x),
               (double)ceilf(x), (double)slip_fminf(x, y), (double)fminf(x, y), (double)slip_fmaxf(x, y),
               (double)fmaxf(x, y));
        ++failures;
    }
}

static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s;
}

static void expect(const char *what, float got, float want)
{
    if (!same(got, want)) {
        printf("FAIL %s = %a, expected %a\n", what, (double)got, (double)want);
        ++failures;
    }
}

static void specials(void)
{
    const float inf = f_of(0x7f800000u), nan_ = f_of(0x7fc00000u);
    const float pi = (float)3.14159265358979323846, pio2 = pi / 2.0f, pio4 = pi / 4.0f;
    expect("sinf(+0)", slip_sinf(0.0f), 0.0f);
    expect("sinf(-0)", slip_sinf(-0.0f), -0.0f);
    expect("tanf(-0)", slip_tanf(-0.0f), -0.0f);
    expect("atanf(-0)", slip_atanf(-0.0f), -0.0f);
    expect("cosf(0)", slip_cosf(0.0f), 1.0f);
    expect("cosf(-0)", slip_cosf(-0.0f), 1.0f);
    expect("sinf(Inf)", slip_sinf(inf), nan_);
    expect("cosf(-Inf)", slip_cosf(-inf), nan_);
    expect("tanf(Inf)", slip_tanf(inf), nan_);
    expect("sinf(NaN)", slip_sinf(nan_), nan_);
    expect("cosf(NaN)", slip_cosf(nan_), nan_);
    expect("tanf(NaN)", slip_tanf(nan_), nan_);
    check_sincos(0.0f);
    check_sincos(-0.0f);
    check_sincos(inf);
    check_sincos(-inf);
    check_sincos(nan_);
    expect("atanf(NaN)", slip_atanf(nan_), nan_);
    expect("atanf(Inf)", slip_atanf(inf), pio2);
    expect("atanf(-Inf)", slip_atanf(-inf), -pio2);
    expect("atan2f(+0, +0)", slip_atan2f(0.0f, 0.0f), 0.0f);
    expect("atan2f(-0, +0)", slip_atan2f(-0.0f, 0.0f), -0.0f);
    expect("atan2f(+0, -0)", slip_atan2f(0.0f, -0.0f), pi);
    expect("atan2f(-0, -0)", slip_atan2f(-0.0f, -0.0f), -pi);
    expect("atan2f(+0, -1)", slip_atan2f(0.0f, -1.0f), pi);
    expect("atan2f(-0, 1)", slip_atan2f(-0.0f, 1.0f), -0.0f);
    expect("atan2f(1, +0)", slip_atan2f(1.0f, 0.0f), pio2);
    expect("atan2f(-1, -0)", slip_atan2f(-1.0f, -0.0f), -pio2);
    expect("atan2f(1, Inf)", slip_atan2f(1.0f, inf), 0.0f);
    expect("atan2f(-1, -Inf)", slip_atan2f(-1.0f, -inf), -pi);
    expect("atan2f(Inf, 1)", slip_atan2f(inf, 1.0f), pio2);
    expect("atan2f(-Inf, -1)", slip_atan2f(-inf, -1.0f), -pio2);
    expect("atan2f(Inf, Inf)", slip_atan2f(inf, inf), pio4);
    expect("atan2f(-Inf, -Inf)", slip_atan2f(-inf, -inf), -3.0f * pio4);
    expect("atan2f(NaN, 1)", slip_atan2f(nan_, 1.0f), nan_);
    expect("atan2f(1, NaN)", slip_atan2f(1.0f, nan_), nan_);
    expect("floorf(-0.5)", slip_floorf(-0.5f), -1.0f);
    expect("floorf(-0)", slip_floorf(-0.0f), -0.0f);
    expect("ceilf(-0.5)", slip_ceilf(-0.5f), -0.0f);
    expect("fminf(NaN, 1)", slip_fminf(nan_, 1.0f), 1.0f);
    expect("fmaxf(1, NaN)", slip_fmaxf(1.0f, nan_), 1.0f);
}

int main(int argc, char **argv)
{
    stat_t st[5] = {{"sinf", 1.0, 0, 0, 0, 0}, {"cosf", 1.0, 0, 0, 0, 0}, {"tanf", 2.0, 0, 0, 0, 0},
                    {"atanf", 1.0, 0, 0, 0, 0}, {"atan2f", 2.0, 0, 0, 0, 0}};
    const uint32_t stride = argc > 1 ? (uint32_t)strtoul(argv[1], NULL, 10) : 32771u;
    const uint32_t fine = stride / 64u > 0u ? stride / 64u : 1u;
    const uint32_t below64 = u_of(64.0f);
    uint32_t u, seed = 12345u;
    long i;
    int k;

    if (stride == 0u) {
        fprintf(stderr, "test_math_f: STRIDE must be >= 1\n");
        return 2;
    }
    specials();
    /* every STRIDE-th finite float of each sign; every STRIDE/64-th below 64 (the estimators' range) */
    for (u = 0u; u < 0x7f800000u; u += (u < below64 ? fine : stride)) {
        check_one(st, f_of(u));
        check_one(st, f_of(u | 0x80000000u));
        if (u + stride < u) {
            break;
        }
    }
    /* floats nearest to multiples of pi/2 (where the reduction cancels) up to 2^20 quadrants */
    for (k = 1; k < (1 << 20); k += (k < 4096 ? 1 : 97)) {
        float c = (float)(k * 1.57079632679489661923);
        uint32_t b = u_of(c);
        int d;
        for (d = -2; d <= 2; ++d) {
            check_one(st, f_of(b + (uint32_t)d));
        }
    }
    /* atan2: random pairs over every exponent, and pairs of similar magnitude (ratio near 1) */
    for (i = 0; i < 2000000L * (stride < 32771u ? 8 : 1); ++i) {
        float y = f_of(lcg(&seed) & 0xff7fffffu);
        float x = f_of(lcg(&seed) & 0xff7fffffu);
        if (i & 1) { /* |x| within a factor 4 of |y|: the (y - x) / (y + x) branch */
            double ratio = 0.25 + (double)(lcg(&seed) >> 8) * (3.75 / 16777216.0);
            x = (float)((double)y * ratio);
            if (lcg(&seed) & 1u) {
                x = -x;
            }
        }
        if (isnan(x) || isnan(y)) {
            continue;
        }
        record(&st[4], ulp_err(slip_atan2f(y, x), atan2((double)y, (double)x)), y, x);
        check_exact(x, y);
    }
    for (u = 0u; u < 0x7f800000u; u += 999983u) { /* floor/ceil across the range, and near 0 */
        check_exact(f_of(u), f_of(u ^ 0x80000000u));
        check_exact(f_of(u | 0x80000000u), f_of(u >> 1));
    }
    for (k = -4000; k <= 4000; ++k) {
        check_exact((float)k * 0.125f, (float)k * -0.375f);
    }
    for (k = 0; k < 5; ++k) {
        int bad = !(st[k].max <= st[k].bound);
        printf("%-7s max error %.3f ulp over %ld arguments (worst at %a", st[k].name, st[k].max, st[k].n,
               (double)st[k].worst_x);
        if (k == 4) {
            printf(", %a", (double)st[k].worst_y);
        }
        printf(")");
        if (bad) {
            printf("  FAIL: above %.0f ulp", st[k].bound);
        }
        printf("\n");
        failures += bad;
    }
    printf("%s\n", failures ? "FAILED" : "all passed");
    return failures ? 1 : 0;
}
