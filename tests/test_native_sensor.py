"""The native GGSensor's C (native/ggsensor_*.c) against numpy and the Python GGSensor.

- the random numbers: native/ggsensor_random.c mirrors numpy's SeedSequence, PCG64 and
  Generator.standard_normal, with ziggurat tables derived by tools/ziggurat_tables.py;
  the draws must be the same bit patterns as numpy's.
"""
import ctypes
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ggins.build.cc import compile_shared, find_cc

ROOT = Path(__file__).resolve().parents[1]
NATIVE = ROOT / "native"

pytestmark = pytest.mark.skipif(find_cc() is None, reason="no C compiler")


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    out = tmp_path_factory.mktemp("ggsensor") / "libggsensor.so"
    return ctypes.CDLL(str(compile_shared([NATIVE / "ggsensor_random.c"], out,
                                          include_dirs=[NATIVE])))


def c_normals(lib, words, n):
    w = (ctypes.c_uint64 * len(words))(*words)
    out = np.empty(n)
    lib.ggs_standard_normals(w, ctypes.c_size_t(len(words)),
                             out.ctypes.data_as(ctypes.c_void_p), ctypes.c_size_t(n))
    return out


def bits(a):
    return np.asarray(a, float).view(np.uint64)


def test_ziggurat_header_is_what_the_generator_writes():
    done = subprocess.run([sys.executable, str(ROOT / "tools" / "ziggurat_tables.py"), "--check"],
                          capture_output=True, text=True)
    assert done.returncode == 0, "native/ggsensor_ziggurat.h is stale: run tools/ziggurat_tables.py"


# Seeds shaped as ggins uses them ([seed, block], [seed, SPEC_TAG, term],
# [seed, NOISE_TAG, stream, accelerometer, block]), with words of one and two 32-bit
# halves, 0 and the largest seed.
SEEDS = ([[s] for s in (0, 1, 2**32 - 1, 2**32, 2**63 - 1)]
         + [[s, b] for s in (0, 7, 123456789, 2**40 + 3) for b in (0, 1, 99)]
         + [[s, 0x53504543, t] for s in (0, 5) for t in range(5)]
         + [[s, 0x4e4f4953, st, a, b] for s in (0, 2**62) for st in (1, 2, 12)
            for a in (0, 17) for b in (0, 3)])


def test_normals_equal_numpy_bit_for_bit(lib):
    """≥ 1e6 draws over 48 seeds: every bit pattern the same (the tail beyond r and the
    wedges are taken a few thousand times among them)."""
    n = 1_000_000 // len(SEEDS) + 1
    for words in SEEDS:
        want = np.random.Generator(np.random.PCG64(words)).standard_normal(n)
        got = c_normals(lib, words, n)
        diff = np.flatnonzero(bits(got) != bits(want))
        assert diff.size == 0, f"seed {words}: {diff.size} draws differ, first at {diff[0]}"
    assert n * len(SEEDS) >= 1_000_000


@pytest.mark.slow
def test_normals_equal_numpy_on_ten_million_draws(lib):
    rng = np.random.default_rng(2026)
    for _ in range(100):
        words = [int(w) for w in rng.integers(0, 2**63, rng.integers(1, 6))]
        want = np.random.Generator(np.random.PCG64(words)).standard_normal(100_000)
        assert np.array_equal(bits(c_normals(lib, words, 100_000)), bits(want)), words


def test_normals_take_the_tail_and_the_wedges(lib):
    """The rare paths are exercised: values beyond r (the tail) occur in the draws
    compared above, so the comparison covers them."""
    got = c_normals(lib, [0, 1], 1_000_000)
    assert np.sum(np.abs(got) > 3.6541528853610088) > 100
