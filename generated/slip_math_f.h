/*
 * slipest generated code: DO NOT EDIT (regenerate instead; edits are lost).
 *
 * model:      none (model-agnostic float math, the same for every model)
 * estimator:  float math for the float build (sin, cos, tan, atan, atan2, floor, ceil, fmin, fmax)
 * generator:  slipest.codegen, casadi 3.8.2
 * regenerate: slipest codegen --model all   (--out DIR for another folder)
 */
/*
 * Float math of the float build (slip_*_f.c): small, branch-light replacements for the libm calls the
 * generated code makes, the same bits on every IEEE-754 single-precision target (no libm inside, no
 * FMA contraction), e.g. a Cortex-M4F and the host that checks it.
 *
 * Accuracy, against the double libm (runtime_c/tests/test_math_f.c checks these bounds on a sweep
 * of every exponent; "every float": each float argument was checked once, on the host):
 *   slip_sinf, slip_cosf  < 1 ulp   every float: max 0.98 (sin), 0.97 (cos)
 *   slip_tanf             < 2 ulp   every float: max 1.73
 *   slip_atanf            < 1 ulp   every float: max 0.85
 *   slip_atan2f           < 2 ulp   2e8 sampled pairs: max 1.47 (1.6 by the error analysis)
 *   slip_floorf, slip_ceilf, slip_fminf, slip_fmaxf: exact, as C99 (signed zeros, NaN operands).
 * Range: sin, cos and tan take any float (|x| < 6400 rad a Cody-Waite reduction; beyond, an integer
 * Payne-Hanek reduction with a 2/pi table: slower but as exact).
 * NaN in gives NaN out; sin/cos/tan(+-Inf) are NaN; atan/atan2 follow C99 Annex F for +-0 and +-Inf.
 * The floating-point exception flags and errno are not set as libm would set them.
 *
 * Not valid under -ffast-math / -ffinite-math-only (the NaN tests x != x would be folded away).
 */
#ifndef SLIP_MATH_F_H
#define SLIP_MATH_F_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* const (the result depends on the arguments only): gcc and clang then compute a repeated call once,
 * as they do for libm's sinf (CasADi's generated code repeats calls like sin(a) in Jacobians). */
#if defined(__GNUC__)
#define SLIP_MATH_F_CONST __attribute__((const))
#else
#define SLIP_MATH_F_CONST
#endif

SLIP_MATH_F_CONST float slip_sinf(float x);
SLIP_MATH_F_CONST float slip_cosf(float x);
/** sin and cos of one argument with one reduction, each the same bits as slip_sinf / slip_cosf (the
 *  float build calls it where the generated code takes both of one value: ctext.sincos_pairs). */
typedef struct slip_sincosf {
    float s, c;
} slip_sincosf_t;
SLIP_MATH_F_CONST slip_sincosf_t slip_sincosf(float x);
SLIP_MATH_F_CONST float slip_tanf(float x);
SLIP_MATH_F_CONST float slip_atanf(float x);
SLIP_MATH_F_CONST float slip_atan2f(float y, float x);

/* Inline: a compare and a select on a single-precision FPU, where libm's fminf/fmaxf/floorf are
 * calls (the Cortex-M4's FPv4 has no VMINNM/VRINTM). */

/** C99 fminf: the other operand when one is NaN. */
static inline float slip_fminf(float x, float y)
{
    return (x < y || y != y) ? x : y;
}

/** C99 fmaxf: the other operand when one is NaN. */
static inline float slip_fmaxf(float x, float y)
{
    return (x > y || y != y) ? x : y;
}

/** C99 floorf (keeps -0). */
static inline float slip_floorf(float x)
{
    /* |x| >= 2^23, Inf and NaN: already integral (or NaN), returned as they are */
    if (x > -8388608.0f && x < 8388608.0f) {
        float t = (float)(int32_t)x; /* exact: truncation toward zero */
        if (t > x) {
            t -= 1.0f;
        }
        return t == 0.0f ? x * 0.0f : t; /* floor(-0) = -0, floor(0.5) = +0 */
    }
    return x;
}

/** C99 ceilf (keeps -0, ceil(-0.5) = -0). */
static inline float slip_ceilf(float x)
{
    if (x > -1.0f && x <= 0.0f) { /* first: the angle wraps' (a - pi) / (2 pi) for a in (-pi, pi] */
        return x * 0.0f;           /* -0, or x for +-0: the value below */
    }
    if (x > -8388608.0f && x < 8388608.0f) {
        float t = (float)(int32_t)x;
        if (t < x) {
            t += 1.0f;
        }
        return t == 0.0f ? x * 0.0f : t;
    }
    return x;
}

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* SLIP_MATH_F_H */
