/*
 * slipest generated code: DO NOT EDIT (regenerate instead; edits are lost).
 *
 * model:      none (model-agnostic float math, the same for every model)
 * estimator:  float math for the float build (sin, cos, tan, atan, atan2, floor, ceil, fmin, fmax)
 * generator:  slipest.codegen, casadi 3.8.2
 * regenerate: slipest codegen --model all   (--out DIR for another folder)
 */
/*
 * Float sin, cos, tan, atan, atan2 for the float build (see slip_math_f.h for the accuracy).
 *
 * Why not libm: newlib's float trigonometry put 5.8 kB of flash into the EKF + SMO firmware example
 * (fdlibm's Payne-Hanek reduction __kernel_rem_pio2f/__ieee754_rem_pio2f and tables; this file
 * compiles to 2.7 kB at -O3 for the Cortex-M4F), and the host's glibc and the target's newlib may
 * round differently, so the host float build would not predict the firmware bit for bit. This file is plain C99 float
 * and 32/64-bit integer arithmetic: the same bits wherever float is IEEE single and rounds to
 * nearest (x86-64 SSE, Cortex-M4F FPv4), without FMA contraction (the pragmas below).
 *
 * Method (as fdlibm/musl/SLEEF/Arm optimized-routines):
 * - sin/cos/tan: reduce x to r = x - n pi/2, |r| <= pi/4, then an odd/even minimax polynomial in r.
 *   |x| < pi/4 needs no reduction; |x| < 6400 a 4-part Cody-Waite reduction in float (exact products,
 *   the rounding of the one inexact subtraction kept); beyond, an integer Payne-Hanek reduction valid for every finite
 *   float (the technique of Arm optimized-routines' sinf reduce_large: the float's 24-bit significand
 *   times a 96-bit window of 2/pi picked by the exponent, a 2.62 fixed-point result, exact enough
 *   because no float lies closer than ~2^-29 quadrant to a multiple of pi/2). The remainder is
 *   carried as hi + lo floats into the polynomials.
 * - atan, atan2: atan(|y|/|x|) = base + atan(t), |t| <= 7/16, with fdlibm's breakpoints and bases
 *   (0, atan(1/2), pi/4, atan(2), pi/2), t from |y| and |x| with an exact numerator and one division,
 *   then an odd minimax polynomial; atan(x) is atan2(x, 1).
 * Coefficients: minimax (Remez) fits for relative error, scripts/fit_mathf.py (it also prints the
 * 2/pi table); the fitted kernels' relative errors are 3.8e-9 (sin), 2.6e-10 (cos), 1.3e-9 (tan),
 * 6.7e-10 (atan), well below a float ulp (6e-8), so the float rounding of the evaluation dominates.
 */
#include "slip_math_f.h"

#include <stdint.h>
#include <string.h>

/* No a*b+c fused into an FMA (gcc does it in its GNU modes, clang by default where the FPU has one):
 * the results would then differ from a host build in the last bit. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

static uint32_t bits_of(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static float float_of(uint32_t u)
{
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* floor(2^(8i - 120) * 2/pi) mod 2^32 for i = 15..39 (index i - 15): the 96-bit window of 2/pi that
 * a float of biased exponent E needs starts at word (E >> 3) (scripts/fit_mathf.py prints it). */
static const uint32_t two_over_pi[25] = {
    0x00000000u, 0x000000a2u, 0x0000a2f9u, 0x00a2f983u, 0xa2f9836eu, 0xf9836e4eu,
    0x836e4e44u, 0x6e4e4415u, 0x4e441529u, 0x441529fcu, 0x1529fc27u, 0x29fc2757u,
    0xfc2757d1u, 0x2757d1f5u, 0x57d1f534u, 0xd1f534ddu, 0xf534ddc0u, 0x34ddc0dbu,
    0xddc0db62u, 0xc0db6295u, 0xdb629599u, 0x6295993cu, 0x95993c43u, 0x993c4390u,
    0x3c439041u,
};

#define PIO4_F 0x1.921fb6p-1f /* pi/4 rounded up: |x| below it needs no reduction */

/*
 * x = n pi/2 + (*hi + *lo) for finite |x| >= pi/4 (biased exponent 126..254), |hi + lo| <= pi/4;
 * returns n mod 4. Error of hi + lo: below 2^-60 absolute, 2^-31 relative.
 */
/* rare (|x| >= 6400) and the largest part: one copy, not inlined into sin, cos and tan */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static uint32_t reduce_large(uint32_t ix, float *hi, float *lo)
{
    uint32_t e = (ix >> 23) & 0xffu;
    const uint32_t *w = &two_over_pi[(e >> 3) - 15u];
    /* x = m 2^(8(e>>3) - 150) with m the significand shifted by the low exponent bits (< 2^31) */
    uint32_t m = ((ix & 0x7fffffu) | 0x800000u) << (e & 7u);
    /* q = x 2/pi * 2^62 mod 2^64: the integer quadrant in the top 2 bits, 62 fraction bits */
    uint64_t q = (uint64_t)(m * w[0]) << 32;
    uint64_t a;
    uint64_t s;
    uint32_t n;
    int neg;
    float f2, f1, f0, h, l, t;
    q += (uint64_t)m * w[4];
    q += ((uint64_t)m * w[8]) >> 32;
    /* round to the nearest quadrant; what is left is a signed fraction of a quadrant, |.| <= 1/2 */
    n = (uint32_t)((q + ((uint64_t)1 << 61)) >> 62);
    q -= (uint64_t)n << 62;
    neg = (q >> 63) != 0;
    a = neg ? (uint64_t)0 - q : q; /* |fraction| * 2^62 < 2^61 */
    /* radians: s = a * (pi/2 * 2^31) / 2^32, i.e. r = s 2^-61 */
    s = (a >> 32) * 0xc90fdaa2u + (((a & 0xffffffffu) * 0xc90fdaa2u) >> 32);
    /* three pieces that convert to float exactly (21 + 24 + 16 bits), summed into hi + lo */
    f2 = (float)(uint32_t)(s >> 40) * 0x1p-21f;
    f1 = (float)(uint32_t)((s >> 16) & 0xffffffu) * 0x1p-45f;
    f0 = (float)(uint32_t)(s & 0xffffu) * 0x1p-61f;
    h = f2 + f1;
    l = (f1 - (h - f2)) + f0; /* Fast2Sum: f2 is 0 or larger than f1 */
    t = h + l;
    l = l - (t - h);
    h = t;
    if (neg) {
        h = -h;
        l = -l;
    }
    if (ix >> 31) { /* x < 0: sin(-x) = -sin(x) ... the reduction of -x is -(reduction of x) */
        h = -h;
        l = -l;
        n = 0u - n;
    }
    *hi = h;
    *lo = l;
    return n & 3u;
}

/*
 * The same for pi/4 <= |x| < 6400 (|n| < 2^12), cheaper: Cody-Waite with pi/2 = C1 + C2 + C3 + C4,
 * C1..C3 of 12 bits (scripts/fit_mathf.py: pi/2 truncated at 2^-11, 2^-23, 2^-35) so that n Ci is
 * exact; x - n C1 is exact (Sterbenz) and so is - n C2 (a multiple of 2^-24 below 1); - n C3 is
 * rounded, its error kept by TwoSum into lo, with - n C4 (error of hi + lo below 2^-46 absolute).
 */
static uint32_t reduce_medium(float x, float *hi, float *lo)
{
    /* round(x 2/pi) to an integer: adding 1.5 * 2^23 leaves no fraction bits (|x 2/pi| < 2^22) */
    const float fn = (x * 0x1.45f306p-1f + 0x1.8p23f) - 0x1.8p23f;
    const int32_t n = (int32_t)fn;
    const float r = (x - fn * 0x1.920000p0f) - fn * 0x1.fb4000p-12f; /* exact */
    const float p = fn * 0x1.444000p-24f;                           /* exact */
    const float h = r - p;
    const float b = h - r;
    float l = (r - (h - b)) - (p + b); /* TwoSum: h + l = r - p exactly */
    float t;
    l -= fn * 0x1.68c234p-39f;
    t = h + l;
    *lo = l - (t - h);
    *hi = t;
    return (uint32_t)n & 3u;
}

/* The reduction and the kernels inlined into slip_sincosf (the models' trigonometry: the MHE calls it
 * ~120 times a step, where the calls were a third of its instructions); sin, cos and tan call one
 * out-of-line copy (flash). */
#if defined(__GNUC__)
#define SLIP_MATH_INLINE static inline __attribute__((always_inline))
#else
#define SLIP_MATH_INLINE static inline
#endif

/* sin(hi + lo) on |hi| <= pi/4, |lo| <= ulp(hi): hi + (lo + hi z P(z)), z = hi^2 */
SLIP_MATH_INLINE float sin_kernel_inline(float hi, float lo)
{
    const float z = hi * hi;
    const float p = -0x1.555546p-3f + z * (0x1.11073ap-7f + z * -0x1.9943e0p-13f);
    return hi + (lo + hi * z * p);
}

/* cos(hi + lo) = 1 - z/2 + z^2 P(z) - hi lo; 1 - z/2 with its rounding error kept (w + err) */
SLIP_MATH_INLINE float cos_kernel_inline(float hi, float lo)
{
    const float z = hi * hi;
    const float hz = 0.5f * z;
    const float w = 1.0f - hz;
    const float p = 0x1.55554ep-5f + z * (-0x1.6c0e78p-10f + z * 0x1.9a6f62p-16f);
    return w + (((1.0f - w) - hz) + (z * z * p - hi * lo));
}

/* Reduction shared by sin, cos and tan: n mod 4 and r = hi + lo; NaN and Inf give hi = NaN.
 * TINY (instead of 0) when |x| < 2^-12: there sin x and tan x round to x (|x^3/3| < ulp(x)/4), and
 * returning x also keeps sin(-0) = -0, which the polynomial would lose (-0 + +0 is +0). */
#define TINY 4u
SLIP_MATH_INLINE uint32_t reduce_inline(float x, float *hi, float *lo)
{
    const uint32_t ix = bits_of(x);
    const uint32_t ax = ix & 0x7fffffffu;
    if (ax < bits_of(PIO4_F)) {
        *hi = x;
        *lo = 0.0f;
        return ax < 0x39800000u ? TINY : 0u;
    }
    if (ax < 0x45c80000u) { /* |x| < 6400: Cody-Waite, below */
        return reduce_medium(x, hi, lo);
    }
    if (ax >= 0x7f800000u) { /* Inf, NaN: NaN (x - x is NaN for both) */
        *hi = x - x;
        *lo = 0.0f;
        return 0u;
    }
    return reduce_large(ix, hi, lo);
}

static float sin_kernel(float hi, float lo)
{
    return sin_kernel_inline(hi, lo);
}

static float cos_kernel(float hi, float lo)
{
    return cos_kernel_inline(hi, lo);
}

static uint32_t reduce(float x, float *hi, float *lo)
{
    return reduce_inline(x, hi, lo);
}

float slip_sinf(float x)
{
    float hi, lo, v;
    const uint32_t n = reduce(x, &hi, &lo);
    if (n == TINY) {
        return x;
    }
    v = (n & 1u) ? cos_kernel(hi, lo) : sin_kernel(hi, lo);
    return (n & 2u) ? -v : v;
}

float slip_cosf(float x)
{
    float hi, lo, v;
    const uint32_t n = reduce(x, &hi, &lo) & 3u;
    v = (n & 1u) ? sin_kernel(hi, lo) : cos_kernel(hi, lo);
    return ((n + 1u) & 2u) ? -v : v;
}

slip_sincosf_t slip_sincosf(float x)
{
    slip_sincosf_t r;
    float hi, lo, s, c;
    const uint32_t n = reduce_inline(x, &hi, &lo);
    if (n == TINY) { /* as slip_sinf; cos_kernel(x, 0) is slip_cosf's value there (n 0) */
        r.s = x;
        r.c = cos_kernel_inline(hi, lo);
        return r;
    }
    s = sin_kernel_inline(hi, lo);
    c = cos_kernel_inline(hi, lo);
    /* slip_sinf: n odd takes cos, n & 2 negates; slip_cosf: n odd takes sin, (n + 1) & 2 negates */
    r.s = (n & 1u) ? c : s;
    r.c = (n & 1u) ? s : c;
    r.s = (n & 2u) ? -r.s : r.s;
    r.c = ((n + 1u) & 2u) ? -r.c : r.c;
    return r;
}

float slip_tanf(float x)
{
    float hi, lo, z, p, t;
    const uint32_t n = reduce(x, &hi, &lo);
    if (n == TINY) {
        return x;
    }
    z = hi * hi;
    p = 0x1.555560p-2f + z * (0x1.110d8ep-3f + z * (0x1.badbe0p-5f + z * (0x1.5cafe0p-6f
        + z * (0x1.6311c6p-7f + z * (0x1.77584cp-14f + z * 0x1.1ece02p-8f)))));
    /* tan(hi + lo) = tan(hi) + lo (1 + tan^2 hi), with tan^2 hi ~ z */
    t = hi + (lo * (1.0f + z) + hi * z * p);
    return (n & 1u) ? -1.0f / t : t; /* odd quadrant: tan(r + pi/2) = -1/tan(r) */
}

/* atan(t) - t for |t| <= 7/16 (a little more is fine): t z P(z) */
static float atan_poly(float t)
{
    const float z = t * t;
    const float p = -0x1.555542p-2f + z * (0x1.998dbcp-3f + z * (-0x1.236bd6p-3f
                    + z * (0x1.adb1f4p-4f + z * -0x1.dca93ep-5f)));
    return t * z * p;
}

/* hi + lo of the bases 0, atan(1/2), pi/4, atan(2), pi/2, then pi - each (atan2 with x < 0);
 * scripts/fit_mathf.py prints them (and the pi/2, pi/4 parts used above) */
static const float base_hi[10] = {
    0.0f, 0x1.dac670p-2f, 0x1.921fb6p-1f, 0x1.1b6e1ap0f, 0x1.921fb6p0f,
    0x1.921fb6p1f, 0x1.56c6e8p1f, 0x1.2d97c8p1f, 0x1.0468a8p1f, 0x1.921fb6p0f,
};
static const float base_lo[10] = {
    0.0f, 0x1.586ed4p-28f, -0x1.777a5cp-26f, -0x1.a28838p-25f, -0x1.777a5cp-25f,
    -0x1.777a5cp-24f, -0x1.8d014ap-24f, -0x1.99bc5cp-28f, 0x1.59c9bep-24f, -0x1.777a5cp-25f,
};
#define FLT_BIG 0x1.fffffep127f /* FLT_MAX: above it, Inf */

/* base + atan(t) (base 0..4) or base - atan(t) (5..9), the small terms first */
static float atan_sum(int base, float t)
{
    const float p = atan_poly(t);
    if (base < 5) {
        return base_hi[base] + (t + (p + base_lo[base]));
    }
    return base_hi[base] + ((base_lo[base] - p) - t);
}

/*
 * atan(ay / ax) for ay, ax >= 0 (not both 0, finite, below 2^126) as base + atan(t), |t| <= 7/16,
 * with fdlibm's breakpoints of ay/ax (7/16, 11/16, 19/16, 39/16) and bases atan(1/2), pi/4, atan(2)
 * chosen so that the numerator of t is exact (Sterbenz: 2ay - ax, ay - ax, ay - 2ax) and one
 * division rounds: the error of t is then small against the result.
 */
static float atan_ratio(float ay, float ax, int flip)
{
    float num, den;
    int base;
    if (ay < 0x1.cp-2f * ax) { /* ay/ax < 7/16 */
        num = ay;
        den = ax;
        base = 0;
    } else if (ay < 0x1.6p-1f * ax) { /* < 11/16: atan(1/2) + atan((2ay - ax) / (2ax + ay)) */
        num = 2.0f * ay - ax;
        den = 2.0f * ax + ay;
        base = 1;
    } else if (ay < 0x1.3p0f * ax) { /* < 19/16: pi/4 + atan((ay - ax) / (ay + ax)) */
        num = ay - ax;
        den = ay + ax;
        base = 2;
    } else if (ay < 0x1.38p1f * ax) { /* < 39/16: atan(2) + atan((ay - 2ax) / (ax + 2ay)) */
        num = ay - 2.0f * ax;
        den = ax + 2.0f * ay;
        base = 3;
    } else { /* pi/2 - atan(ax / ay); also ax = 0 */
        num = -ax;
        den = ay;
        base = 4;
    }
    return atan_sum(base + (flip ? 5 : 0), num / den);
}

float slip_atanf(float x)
{
    const uint32_t ix = bits_of(x);
    const float a = float_of(ix & 0x7fffffffu);
    float r;
    if (a != a) {
        return x + x;
    }
    r = atan_ratio(a, 1.0f, 0); /* +Inf: pi/2 - atan(1/Inf) */
    return (ix >> 31) ? -r : r;
}

float slip_atan2f(float y, float x)
{
    const uint32_t iy = bits_of(y);
    const uint32_t ixx = bits_of(x);
    float ay = float_of(iy & 0x7fffffffu);
    float ax = float_of(ixx & 0x7fffffffu);
    const int flip = (int)(ixx >> 31); /* x < 0 or -0: pi - atan(|y/x|) */
    float r;
    if (ax != ax || ay != ay) {
        return x + y;
    }
    if (ay == 0.0f || ax > FLT_BIG || ay > FLT_BIG) {
        /* C99 Annex F: y = +-0 gives 0 (x > 0) or pi (x < 0, or -0); an infinite x or y the limit */
        int base;
        if (ax > FLT_BIG) {
            base = ay > FLT_BIG ? 2 : 0;
        } else {
            base = ay == 0.0f ? 0 : 4;
        }
        r = atan_sum(base + (flip ? 5 : 0), 0.0f);
    } else {
        if (ax > 0x1p125f || ay > 0x1p125f) { /* 2ax + ay must not overflow: scale both (exact) */
            ax *= 0.25f;
            ay *= 0.25f;
        }
        r = atan_ratio(ay, ax, flip);
    }
    return (iy >> 31) ? -r : r;
}
