#!/usr/bin/env python3
"""Minimax (Remez exchange) fits of the polynomial kernels of codegen/c/slip_math_f.c.

    .venv/bin/python scripts/fit_mathf.py

Each kernel is f(r) = r + r*z*P(z) (odd: sin, tan, atan) or 1 - z/2 + z*z*P(z) (cos), z = r*r, on
the reduced interval of slip_math_f.c. P minimises the maximum *relative* error of f (weight
w(z) = (term multiplying P) / f) by the classic Remez exchange (linear system on n+2 reference points,
exchange with the extrema of the error on a dense grid), in float64: the fitted errors (~1e-9 and less)
are far above float64's resolution, and what matters for the float kernels is far coarser still
(2^-24 = 6e-8). The targets P_true(z) come from their Taylor series (no cancellation near z = 0), or
for tan from the double libm away from 0. The coefficients are printed as C float literals with the
fit's relative error; slip_math_f.c copies them (rounded to float by the compiler) and the test
(tests/test_math_f.py) measures the ulp error of the float code itself, which is what counts.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np


def _sin_p(z):  # (sin r - r) / r^3 = sum (-1)^(k+1) z^k / (2k+3)!
    return sum((-1) ** (k + 1) * z ** k / math.factorial(2 * k + 3) for k in range(20))


def _cos_p(z):  # (cos r - 1 + z/2) / z^2 = sum (-1)^k z^k / (2k+4)!
    return sum((-1) ** k * z ** k / math.factorial(2 * k + 4) for k in range(20))


def _atan_p(z):  # (atan t - t) / t^3 = sum (-1)^(k+1) z^k / (2k+3)
    return sum((-1) ** (k + 1) * z ** k / (2 * k + 3) for k in range(200))


_TAN_SERIES = (1 / 3, 2 / 15, 17 / 315, 62 / 2835, 1382 / 155925, 21844 / 6081075, 929569 / 638512875)


def _tan_p(z):  # (tan r - r) / r^3; series below 1e-3 (where the subtraction would cancel)
    z = np.asarray(z, dtype=float)
    series = sum(c * z ** k for k, c in enumerate(_TAN_SERIES))
    r = np.sqrt(np.maximum(z, 1e-300))
    direct = (np.tan(r) - r) / (r * z + (z == 0))
    return np.where(z < 1e-3, series, direct)


def remez(target, weight, a, b, degree, iters=60, grid=200001):
    """Coefficients c[0..degree] of P minimising max |weight(z) (target(z) - P(z))| on [a, b]."""
    n = degree + 1
    k = np.arange(n + 1)
    ref = (a + b) / 2 - (b - a) / 2 * np.cos(np.pi * k / n)  # Chebyshev extrema
    zs = np.linspace(a, b, grid)
    ts, ws = target(zs), weight(zs)
    c = None
    for _ in range(iters):
        A = np.zeros((n + 1, n + 1))
        for i, z in enumerate(ref):
            A[i, :n] = z ** np.arange(n)
            A[i, n] = (-1) ** i / weight(z)
        sol = np.linalg.solve(A, target(ref))
        c = sol[:n]
        err = ws * (ts - np.polyval(c[::-1], zs))
        # new reference: the extremum of each run of equal sign (n+1 runs for a converged fit)
        sign = np.sign(err)
        sign[sign == 0] = 1
        edges = np.flatnonzero(np.diff(sign)) + 1
        runs = np.split(np.arange(grid), edges)
        peaks = [r[np.argmax(np.abs(err[r]))] for r in runs]
        if len(peaks) < n + 1:
            break
        # keep the n+1 consecutive peaks with the largest minimum magnitude
        best = max(range(len(peaks) - n), key=lambda s: np.min(np.abs(err[peaks[s:s + n + 1]])))
        new = zs[peaks[best:best + n + 1]]
        if np.allclose(new, ref, rtol=0, atol=(b - a) / grid):
            break
        ref = new
    return c, float(np.max(np.abs(err)))


def main():
    pi4 = math.pi / 4
    # atan: |t| <= 7/16 (the reduction of slip_math_f.c), a little wider: the C picks the branch by a
    # rounded comparison
    t_atan = 7 / 16 * (1 + 1e-4)
    fits = {
        # name: (target, weight, z range, degree of P)
        "sin": (_sin_p, lambda z: z * np.sqrt(z) / np.where(z > 0, np.sin(np.sqrt(z)), 1) + (z == 0) * 0,
                (0.0, pi4 ** 2), 2),
        "cos": (_cos_p, lambda z: z * z / np.cos(np.sqrt(z)), (0.0, pi4 ** 2), 2),
        "tan": (_tan_p, lambda z: z * np.sqrt(z) / np.where(z > 0, np.tan(np.sqrt(z)), 1), (0.0, pi4 ** 2), 6),
        "atan": (_atan_p, lambda z: z * np.sqrt(z) / np.where(z > 0, np.arctan(np.sqrt(z)), 1),
                 (0.0, t_atan ** 2), 4),
    }
    for name, (target, weight, (a, b), degree) in fits.items():
        # sin/tan/atan weights are 0/0 at z = 0 (-> 0): fit from a tiny z up
        c, e = remez(target, weight, max(a, 1e-12), b, degree)
        print(f"{name}: P of degree {degree} in z on [{a:g}, {b:.9g}], max relative error of the kernel "
              f"{e:.3g} ({math.log2(e):.1f} bits)")
        for i, v in enumerate(c):
            print(f"  c{i} = {_c_hex(v)} /* {float(np.float32(v)):.9g} */  (float64 {v!r})")
    print("2/pi table of slip_math_f.c (word i = floor(2^(8i - 120) * 2/pi) mod 2^32, i = 15..39):")
    words = [_two_over_pi_word(i) for i in range(15, 40)]
    for k in range(0, len(words), 6):
        print("   " + "".join(f" 0x{w:08x}u," for w in words[k:k + 6]))
    print(f"pi/2 * 2^31 rounded: 0x{(_pi_fixed(200) * 2 ** 30 + 2 ** 199) >> 200:08x}u")
    print("atan bases as float hi + lo (exact rationals: pi by Machin, atan(1/2) by its series):")
    for name, v in _atan_bases().items():
        hi = float(np.float32(float(v)))
        lo = float(np.float32(float(v - Fraction(hi))))
        print(f"  {name:>14}: {_c_hex(hi)}, {_c_hex(lo)}")
    pio2 = Fraction(_pi_fixed(300), 2 ** 301)
    c1 = _truncate(pio2, -11)
    c2 = _truncate(pio2 - c1, -23)
    c3 = _truncate(pio2 - c1 - c2, -35)
    print(f"Cody-Waite pi/2 = C1 + C2 + C3 + C4 (C1..C3 truncated at 2^-11, 2^-23, 2^-35): "
          f"{', '.join(_c_hex(float(c)) for c in (c1, c2, c3))}, {_c_hex(float(pio2 - c1 - c2 - c3))}")


def _truncate(v: Fraction, lsb_exp: int) -> Fraction:
    return Fraction(int(v * 2 ** -lsb_exp), 2 ** -lsb_exp)


def _atan_bases() -> dict:
    pi = Fraction(_pi_fixed(300), 2 ** 300)
    atan_half = sum(Fraction((-1) ** k, (2 * k + 1) * 2 ** (2 * k + 1)) for k in range(120))
    bases = {"0": Fraction(0), "atan(1/2)": atan_half, "pi/4": pi / 4, "atan(2)": pi / 2 - atan_half,
             "pi/2": pi / 2}
    bases.update({f"pi - {k}": pi - v for k, v in list(bases.items())})
    return bases


def _c_hex(v) -> str:
    """A C99 hexadecimal float literal of v rounded to float."""
    m, e = math.frexp(float(np.float32(v)))  # v = m 2^e, 0.5 <= |m| < 1
    if m == 0:
        return "0.0f"
    q = int(abs(m) * 2 ** 24)  # 24 bits: 1.xxxxxx (23 fraction bits), as 6 hex digits after shifting
    return ("-" if m < 0 else "") + f"0x1.{(q - 2 ** 23) << 1:06x}p{e - 1}f"


def _pi_fixed(bits: int) -> int:
    """floor(pi * 2^bits), Machin's formula in integers (pi = 16 atan(1/5) - 4 atan(1/239))."""
    def atan_inv(n):
        s, t, k, sign = 0, (1 << (bits + 16)) // n, 1, 1
        while t:
            s += sign * (t // k)
            t //= n * n
            k += 2
            sign = -sign
        return s
    return (16 * atan_inv(5) - 4 * atan_inv(239)) >> 16


def _two_over_pi_word(i: int) -> int:
    bits = 600
    two_over_pi = (2 << (2 * bits)) // _pi_fixed(bits)  # 2/pi * 2^bits
    sh = 8 * i - 120
    v = two_over_pi << sh if sh >= 0 else two_over_pi >> -sh
    return (v >> bits) & 0xFFFFFFFF


if __name__ == "__main__":
    main()
