"""ggins.nav.linalg: the fixed-order products and reductions (against numpy, against the
sum written out, and on hand examples whose value depends on the order), and the two
modes of ``product``. The solve is tested with the C in tests/test_native_aided.py."""
from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from ggins.nav import linalg


def written_out(A, B):
    """A B with every element summed as the fixed order says, in plain Python floats."""
    A, B = np.atleast_2d(A).tolist(), np.asarray(B, float).reshape(len(A[0]), -1).tolist()
    out = []
    for row in A:
        out.append([])
        for j in range(len(B[0])):
            s = 0.0
            for a, b in zip(row, (r[j] for r in B)):
                s = s + a * b
            out[-1].append(s)
    return np.array(out)


#: (n, k, m) of every product the aided filter forms, and a few more.
SHAPES = [(28, 28, 28), (54, 54, 54), (30, 30, 30), (27, 27, 27), (15, 16, 16), (15, 16, 15),
          (1, 28, 28), (3, 28, 28), (6, 28, 28), (28, 3, 28), (28, 28, 1), (16, 16, 1),
          (12, 18, 12), (18, 12, 1), (3, 3, 3), (3, 3, 1), (2, 2, 1), (1, 2, 2), (1, 5, 1)]


def _wide(rng, shape):
    """Values over 16 decades, so that the order of a sum shows in its last bits."""
    return rng.normal(size=shape) * 10.0 ** rng.integers(-8, 8, size=shape)


@pytest.mark.parametrize("n, k, m", SHAPES)
def test_matmul_is_the_sum_written_out_bit_for_bit(n, k, m):
    rng = np.random.default_rng(n * 10_000 + k * 100 + m)
    A, B = _wide(rng, (n, k)), _wide(rng, (k, m))
    assert linalg.matmul(A, B).tolist() == written_out(A, B).tolist()
    # transposed views (the filter multiplies by Φᵀ, Hᵀ, Kᵀ): the same sums
    assert linalg.matmul(A.T.copy().T, B.T.copy().T).tolist() == written_out(A, B).tolist()


def test_matmul_agrees_with_numpy():
    rng = np.random.default_rng(7)
    for n, k, m in SHAPES:
        A, B = rng.normal(size=(n, k)), rng.normal(size=(k, m))
        np.testing.assert_allclose(linalg.matmul(A, B), A @ B, rtol=1e-12,
                                   atol=1e-12 * np.abs(A).max() * np.abs(B).max() * k)


def test_hand_examples_whose_value_is_the_order():
    big = 2.0**53
    # (((0 + 2^53) + 1) + 1) − 2^53 = 0 in order; pairwise or reversed sums give 2 or 4
    a, b = [big, 1.0, 1.0, -big], [1.0, 1.0, 1.0, 1.0]
    assert linalg.matmul(np.array(a), np.array(b)) == 0.0
    assert linalg.matmul(np.array([a, a[::-1]]), np.array(b)).tolist() == [0.0, 2.0]
    # each element in its own order, as a row of a matrix product
    A = np.array([a, a[::-1], [1.0, big, -big, 1.0]])
    assert linalg.matmul(A, np.ones((4, 2))).tolist() == [[0.0, 0.0], [2.0, 2.0], [1.0, 1.0]]
    # no fused multiply-add: (1 + 2^-30)(1 − 2^-30) rounds to 1 before the − 1
    e = 2.0**-30
    assert linalg.matmul(np.array([1 + e, -1.0]), np.array([1 - e, 1.0])) == 0.0
    # a sum started at +0.0 is never −0.0
    assert math.copysign(1.0, linalg.matmul(np.array([-0.0, 0.0]), np.array([1.0, 1.0]))) == 1.0
    assert linalg.matmul(np.eye(2), np.array([[1.0, 2.0], [3.0, 4.0]])).tolist() == \
        [[1.0, 2.0], [3.0, 4.0]]


def test_shapes_and_bad_operands():
    v, M = np.arange(3.0), np.arange(6.0).reshape(3, 2)
    assert linalg.matmul(v, M).shape == (2,) and linalg.matmul(M.T, v).shape == (2,)
    assert np.ndim(linalg.matmul(v, v)) == 0 and linalg.matmul(v, v) == 5.0
    assert linalg.matmul(np.zeros((2, 0)), np.zeros((0, 3))).tolist() == [[0.0] * 3] * 2
    with pytest.raises(ValueError, match="inner dimensions differ"):
        linalg.matmul(M, M)
    with pytest.raises(ValueError, match="vectors or matrices"):
        linalg.matmul(np.zeros((2, 2, 2)), np.zeros(2))


def test_reductions():
    big = 2.0**53
    A = np.array([[big, 1.0, 1.0, -big], [-1.0, 2.0, -3.0, 4.0]])
    # |row| sums in order: 2^53 + 1 + 1 + 2^53 → 2^54 exactly (the 1s are lost one by one)
    assert linalg.row_sums(A).tolist() == [2.0**54, 10.0]
    assert linalg.norm([3.0, 4.0]) == 5.0 and linalg.norm([]) == 0.0
    q = np.random.default_rng(3).normal(size=4)
    assert linalg.norm(q) == math.sqrt(((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3])
    for x, want in ((0.75, 0), (1.0, 0), (1.5, 1), (2.0, 1), (2.0000000000000004, 2),
                    (1024.0, 10), (1025.0, 11), (2.0**-3, -3), (0.3, -1)):
        assert linalg.ceil_log2(x) == want == math.ceil(math.log2(x)), x


def test_product_has_two_modes_and_fixed_order_is_local_to_its_thread():
    rng = np.random.default_rng(11)
    A, B, C = _wide(rng, (28, 28)), _wide(rng, (28, 28)), _wide(rng, (28, 3))
    fixed = linalg.matmul(linalg.matmul(A, B), C)
    assert not linalg.is_fixed_order()
    np.testing.assert_array_equal(linalg.product(A, B, C), A @ B @ C)
    with linalg.fixed_order():
        assert linalg.is_fixed_order()
        seen = []
        t = threading.Thread(target=lambda: seen.append(linalg.is_fixed_order()))
        t.start()
        t.join()
        assert seen == [False]                   # another thread keeps numpy's order
        assert linalg.product(A, B, C).tolist() == fixed.tolist()
        with linalg.fixed_order(False):
            np.testing.assert_array_equal(linalg.product(A, B), A @ B)
        assert linalg.is_fixed_order()
    assert not linalg.is_fixed_order()
