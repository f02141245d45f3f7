"""Small dense linear algebra in a fixed order, written once here and once in C.

The aided filter (``ggins.nav.kalman``, ``ggins.nav.error_model``, ``ggins.nav.aided``)
multiplies small matrices (28 × 28 covariances, the series and doublings of the
discretisation) and solves small systems (the innovation covariance, m ≤ 6; the
decoding's D Dᵀ, 12 × 12). BLAS and LAPACK sum in orders of their own (blocked, with
fused multiply-adds, different between builds and CPUs), which the native filter
(``native/ggaided_kalman.c``) cannot repeat. So everything here has one documented
order that the C repeats operation for operation:

- ``matmul``: each element of A B summed over k ascending, starting from +0.0, one
  multiply and one add per term (no fused multiply-add); matrix-vector and dot products
  are its special cases. ``gga_matmul`` in C; it skips exact-zero terms, which changes
  no sum (a sum started at +0.0 is never −0.0, and adding ±0 to it changes nothing);
- ``row_sums``: Σ_j |a_ij| in the same order (the expm's norm);
- ``norm``: √(Σ v_i²) in the same order;
- ``ceil_log2``: ⌈log₂ x⌉ exactly, from the binary exponent (no libm log2);
- ``solve``: Gaussian elimination with partial pivoting, in the order of its docstring.

Products have two modes. numpy's ``@`` (BLAS) is the default: the fixed order costs the
Python aided navigator 1.13–1.40 times its time per step (``python -m
benchmarks.native_aided``, four runs; 1.48 before the discretisation's series stopped
at its remainder), around the 1.3 that would have made it the only mode, so it stays a
mode. Inside ``with fixed_order():``
every product of the filter (``product``) goes through ``matmul`` instead, and the
Python then computes what the C computes, bit for bit (tools/aided_agreement.py,
tests/test_native_aided.py). The other functions have one order in both modes.
"""
from __future__ import annotations

import contextvars
import math
from contextlib import contextmanager

import numpy as np

_FIXED = contextvars.ContextVar("ggins_linalg_fixed_order", default=False)


@contextmanager
def fixed_order(on: bool = True):
    """Within the block (this thread or task), ``product`` multiplies in ``matmul``'s
    fixed order (on) or with numpy's ``@`` (off)."""
    token = _FIXED.set(bool(on))
    try:
        yield
    finally:
        _FIXED.reset(token)


def is_fixed_order() -> bool:
    """True inside ``fixed_order()``."""
    return _FIXED.get()


def matmul(A, B):
    """A @ B in the fixed order: element (i, j) is ((0.0 + a_i0 b_0j) + a_i1 b_1j) + …,
    k ascending, each term one multiply and one add. A (n, k) or (k,), B (k, m) or (k,),
    the result shaped as numpy's ``@`` shapes it.

    The terms of every element are formed at once, T[l] = a[:, l] b[l, :], and summed
    over l by numpy's reduction over the leading axis, which adds T[0], T[1], … in turn
    elementwise (its inner loop runs over the contiguous trailing axis); a single
    element (a dot product) is summed by a plain loop. tests/test_linalg.py holds both
    to the loop written out, on sums whose order changes their value.
    """
    A, B = np.asarray(A, float), np.asarray(B, float)
    if not (1 <= A.ndim <= 2 and 1 <= B.ndim <= 2):
        raise ValueError(f"matmul: operands must be vectors or matrices, got shapes "
                         f"{A.shape} and {B.shape}")
    a = A.reshape(1, -1) if A.ndim == 1 else A
    b = B.reshape(-1, 1) if B.ndim == 1 else B
    (n, k), (k2, m) = a.shape, b.shape
    if k != k2:
        raise ValueError(f"matmul: inner dimensions differ: {A.shape} and {B.shape}")
    if n * m == 1:
        s = 0.0
        for x, y in zip(a[0].tolist(), b[:, 0].tolist()):
            s = s + x * y
        C = np.array([[s]])
    else:
        terms = np.multiply(a.T[:, :, None], b[:, None, :], order="C")   # (k, n, m)
        C = np.add.reduce(terms, axis=0, initial=0.0)
    if A.ndim == 1 and B.ndim == 1:
        return C[0, 0]
    return C[0] if A.ndim == 1 else C[:, 0] if B.ndim == 1 else C


def product(*factors):
    """The product of the factors, left to right ((A B) C …): numpy's ``@`` by default,
    ``matmul`` inside ``fixed_order()``."""
    out = factors[0]
    mul = matmul if _FIXED.get() else np.matmul
    for f in factors[1:]:
        out = mul(out, f)
    return out


def row_sums(A):
    """(n,) Σ_j |a_ij| of A (n, m), j ascending from +0.0 (``matmul`` by ones)."""
    A = np.abs(np.asarray(A, float))
    return matmul(A, np.ones(A.shape[1])) if A.shape[1] else np.zeros(len(A))


def norm(v) -> float:
    """√(Σ v_i²), i ascending from +0.0 (the C's √(v₀v₀ + v₁v₁ + …))."""
    s = 0.0
    for c in np.asarray(v, float).tolist():
        s = s + c * c
    return math.sqrt(s)


def ceil_log2(x: float) -> int:
    """⌈log₂ x⌉ for a finite x > 0, exactly: x = f·2^e with ½ ≤ f < 1 (frexp), so it
    is e − 1 when f = ½ (x a power of two) and e otherwise."""
    f, e = math.frexp(x)
    return e - 1 if f == 0.5 else e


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
