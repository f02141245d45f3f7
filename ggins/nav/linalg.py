"""Small dense linear algebra in a fixed order, written once here and once in C.

The aided filter (``ggins.nav.kalman``, ``ggins.nav.error_model``) solves small systems
(the innovation covariance, m ≤ 6; the decoding's D Dᵀ, 12 × 12). LAPACK's order of
operations is its own and differs between builds, so the native filter
(``native/ggaided_kalman.c``, ``gga_solve``) could not repeat it. ``solve`` is Gaussian
elimination with partial pivoting, every sum written out in the order below; the C
repeats it operation for operation, and the tests hold both to numpy.linalg.solve.
"""
from __future__ import annotations

import numpy as np


def solve(A, B):
    """X with A X = B, A (n, n), B (n,) or (n, m): Gaussian elimination with partial
    pivoting (the first row of largest |pivot|), then back substitution.

    Order: for each column c, the pivot row is swapped to c, then for every row
    r > c (in order) f = a[r][c] / a[c][c] and a[r][j] ← a[r][j] − f·a[c][j] for
    j > c, b[r][j] ← b[r][j] − f·b[c][j]; back substitution from the last row,
    x[r][j] = (b[r][j] − Σ_{i>r, in order} a[r][i]·x[i][j]) / a[r][r].
    Raises ValueError for a singular (zero-pivot) or non-finite A.
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    vector = B.ndim == 1
    n = len(A)
    if A.shape != (n, n) or B.shape[0] != n:
        raise ValueError(f"solve: A must be square and B have {n} rows, got {A.shape}, {B.shape}")
    a = A.tolist()
    b = B.reshape(n, -1).tolist()
    m = len(b[0]) if n else 0
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(a[r][c]) > abs(a[p][c]):
                p = r
        if not abs(a[p][c]) > 0.0 or a[p][c] != a[p][c] or abs(a[p][c]) == float("inf"):
            raise ValueError(f"solve: singular or non-finite matrix (pivot {a[p][c]!r} "
                             f"in column {c})")
        a[c], a[p] = a[p], a[c]
        b[c], b[p] = b[p], b[c]
        ac, bc, d = a[c], b[c], a[c][c]
        for r in range(c + 1, n):
            ar, br = a[r], b[r]
            f = ar[c] / d
            for j in range(c + 1, n):
                ar[j] = ar[j] - f * ac[j]
            for j in range(m):
                br[j] = br[j] - f * bc[j]
    x = [[0.0] * m for _ in range(n)]
    for r in range(n - 1, -1, -1):
        ar = a[r]
        for j in range(m):
            s = b[r][j]
            for i in range(r + 1, n):
                s = s - ar[i] * x[i][j]
            x[r][j] = s / ar[r]
    out = np.array(x, float).reshape(n, m)
    return out[:, 0] if vector else out
