"""Small dense linear algebra written out in CasADi SX, so it generates to plain C without work memory.

Used by the filters for their state- and measurement-sized systems (3x3 to 6x6): a triangular
factor of G G^T (:func:`tria`, every covariance of the square-root filters) and triangular solves.
No explicit inverse is ever formed. ``tria`` returns the smallest pivot (squared diagonal of the
factor) so callers can report it: <= 0 or NaN means the factor is not that of a positive definite
matrix, which the runners reject (state kept).
"""

from __future__ import annotations

import casadi as ca


def reciprocal(d: ca.SX) -> ca.SX:
    """1 / d as ``0.5 * (2 / d)``, the same value (a power-of-two scaling is exact) unless 2 / d
    overflows (|d| < 2 / DBL_MAX), so that one division serves a row of products: CasADi rewrites
    ``x * (1 / d)`` back into ``x / d``, but not this form, and the compiler may not fold it either.
    A division costs a Zen 2 core 13 cycles of latency and 4-5 of throughput, a product 3 and 0.5:
    the EKF step's 42 divisions by 3 pivots were a quarter of its time."""
    return 0.5 * (2 / d)


def tan(a: ca.SX) -> ca.SX:
    """tan(a) as sin(a) * reciprocal(cos(a)): the same function, and in generated code one sin/cos pair
    and one division for the value and its derivative, where ``casadi.tan``'s derivative 1 / cos^2
    becomes a division in every Jacobian entry it reaches (six in the skid-steer EKF step)."""
    return ca.sin(a) * reciprocal(ca.cos(a))


def tria(G: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Lower-triangular L (n x n, dense with zeros above the diagonal) with L L^T = G G^T, for G of
    n rows and m >= n columns, and the smallest pivot L[j, j]^2.

    Row-wise modified Gram-Schmidt: L[j, j] = ||g_j|| of row j after the projections on the earlier
    rows' directions were taken out, q_j = g_j / L[j, j], L[i, j] = g_i . q_j for the later rows, which
    then lose that component. The L it computes is that of Householder QR applied to G^T (Bjorck and
    Paige 1992: MGS is Householder QR of the matrix stacked under zeros), i.e. backward stable: the
    exact factor of a G perturbed by a few units of rounding relative to its rows' norms. What makes
    the square-root filters positive definite by construction is simpler still: every pivot is a sum
    of squares, so L[j, j] >= 0 whatever the rounding, and the matrix the filter carries is L L^T
    itself, positive semi-definite by definition and definite when every pivot is > 0. A pivot is 0
    only for rows that are exactly linearly dependent (or underflow); the division by it then makes
    the later entries NaN, and the runners reject the step.

    Rows that are already orthogonal to the earlier ones with exact zeros (a masked measurement's
    decoupled unit row) are kept exactly: their products with the earlier directions are 0.
    """
    n, m = G.shape
    if m < n:
        raise ValueError(f"tria: G must have at least as many columns as rows, got {n} x {m}")
    rows = [G[i, :] for i in range(n)]
    L = ca.SX.zeros(n, n)
    pivots = []
    for j in range(n):
        d = ca.dot(rows[j], rows[j])
        pivots.append(d)
        L[j, j] = ca.sqrt(d)
        qj = rows[j] * reciprocal(L[j, j])
        for i in range(j + 1, n):
            c = ca.dot(rows[i], qj)
            L[i, j] = c
            rows[i] = rows[i] - c * qj
    return ca.densify(L), smallest(pivots)


def lower(M: ca.SX) -> ca.SX:
    """The lower triangle of square M (diagonal included), zeros above: a factor read from a dense input."""
    n = M.shape[0]
    return ca.vertcat(*[ca.horzcat(*[M[i, j] if j <= i else ca.SX(0) for j in range(n)]) for i in range(n)])


def smallest(values) -> ca.SX:
    """The smallest of the SX values (fmin folded left to right)."""
    out = values[0]
    for v in values[1:]:
        out = ca.fmin(out, v)
    return out


def solve_lower(L: ca.SX, B: ca.SX) -> ca.SX:
    """Forward substitution: X with L X = B."""
    n = L.shape[0]
    X = ca.SX.zeros(n, B.shape[1])
    for i in range(n):
        X[i, :] = (B[i, :] - sum((L[i, k] * X[k, :] for k in range(i)), ca.SX.zeros(1, B.shape[1]))) \
            * reciprocal(L[i, i])
    return X


def solve_upper_t(L: ca.SX, B: ca.SX) -> ca.SX:
    """Back substitution with L^T: X with L^T X = B."""
    n = L.shape[0]
    X = ca.SX.zeros(n, B.shape[1])
    for i in reversed(range(n)):
        X[i, :] = (B[i, :] - sum((L[k, i] * X[k, :] for k in range(i + 1, n)), ca.SX.zeros(1, B.shape[1]))) \
            * reciprocal(L[i, i])
    return X


def sym_lower(M: ca.SX) -> ca.SX:
    """The symmetric matrix made of the lower triangle of square M (M[i, j] for i >= j, mirrored).

    The upper triangle's expressions are not used, so a Function built on the result computes only
    n (n + 1) / 2 entries, and the result is exactly symmetric (no (M + M^T) / 2 rounding)."""
    n = M.shape[0]
    return ca.vertcat(*[ca.horzcat(*[M[max(i, j), min(i, j)] for j in range(n)]) for i in range(n)])


def chol_solve(L: ca.SX, B: ca.SX) -> ca.SX:
    """X with (L L^T) X = B."""
    return solve_upper_t(L, solve_lower(L, B))


def _nonzero(v) -> bool:
    """False for an SX value that is structurally 0 (a constant zero), so the loops below skip it."""
    return not ca.SX(v).is_zero()


def scalar_update(L: ca.SX, f: ca.SX, r: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Carlson's square-root measurement update of one scalar measurement, for a lower-triangular L.

    With P = L L^T, a measurement row h of variance r and f = L^T h^T, returns (L+, e, alpha):
    L+ lower triangular with L+ L+^T = L (I - f f^T / alpha) L^T = P - e e^T / alpha, e = L f = P h^T
    (the unnormalised gain, K = e / alpha) and alpha = r + f^T f, the innovation variance. Carlson
    1973, "Fast triangular formulation of the square root filter" (Bierman 1977, "Factorization
    methods for discrete sequential estimation", sec. V.3), written for a lower factor: the columns
    are taken from the last to the first, with alpha_j = r + sum_{l >= j} f_l^2 and
    L+[i, j] = b_j L[i, j] - c_j e_i, b_j = sqrt(alpha_{j+1} / alpha_j), c_j = f_j / sqrt(alpha_{j+1} alpha_j).

    Positive definite by construction: every alpha_j is r plus squares, so b_j > 0, and the diagonal
    entry L+[j, j] = b_j L[j, j] (e_j is still 0 there: L is lower triangular), a positive number times
    the old diagonal. A column with f_j structurally 0 is skipped (b = 1, c = 0): for a measurement
    that reads state k, f_j = L[k, j] is 0 for j > k, so only columns 0..k are touched; with f = 0
    numerically (a masked measurement, r = 1) every b is sqrt(1) = 1 and c = 0: L+ = L exactly.
    """
    n = L.shape[0]
    L = ca.SX(L)
    e = [ca.SX(0)] * n
    a = r
    for j in reversed(range(n)):
        if not _nonzero(f[j]):
            continue
        a_next = a + f[j] * f[j]
        b = ca.sqrt(a * reciprocal(a_next))
        c = f[j] * reciprocal(ca.sqrt(a * a_next))
        for i in range(j, n):
            s = L[i, j]
            L[i, j] = b * s - c * e[i]
            e[i] = e[i] + f[j] * s
        a = a_next
    return L, ca.vertcat(*e), a


def rank_one_update(L: ca.SX, v: ca.SX) -> ca.SX:
    """Lower-triangular L+ with L+ L+^T = L L^T + v v^T (the Cholesky rank-one update, Golub and Van Loan
    2013, sec. 6.5.4, by Givens rotations). Each new pivot is sqrt(L[k, k]^2 + v_k^2) >= |L[k, k]|: an
    update (never a downdate) keeps the factor positive definite by construction. Entries of v that are
    structurally 0 from the start are skipped (their columns are unchanged)."""
    n = L.shape[0]
    L = ca.SX(L)
    v = [v[i] for i in range(n)]
    for k in range(n):
        if not _nonzero(v[k]):
            continue
        d = ca.sqrt(L[k, k] * L[k, k] + v[k] * v[k])
        inv = reciprocal(L[k, k])
        c, s = d * inv, v[k] * inv
        inv_c = reciprocal(c)
        L[k, k] = d
        for i in range(k + 1, n):
            li = (L[i, k] + s * v[i]) * inv_c
            v[i] = c * v[i] - s * li
            L[i, k] = li
    return L
