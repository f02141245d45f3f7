"""The native GGSensor's C (native/ggsensor_*.c) against numpy and the Python GGSensor.

- the random numbers: native/ggsensor_random.c mirrors numpy's SeedSequence, PCG64 and
  Generator.standard_normal, with ziggurat tables derived by tools/ziggurat_tables.py;
  the draws must be the same bit patterns as numpy's.
- the core: native/ggsensor_core.c mirrors ggins.physics.sensor.Sensor on flights with
  every instrument term on. With numpy's SIMD dispatch off (numpy then calls libm for
  pow, exp, log1p, as the C does) every reading and gravity value has the same bits;
  with it on (numpy's own pow, exp and log1p, which round differently from libm in
  ~5 % of calls), they agree to a few ulps of 9.8 m/s².
"""
import ctypes
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ggins.build.cc import compile_shared, find_cc
from ggins.physics import sensor as sn

sys.path.insert(0, str(Path(__file__).resolve().parent))
import native_sensor as ns  # noqa: E402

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


# ------------------------------------------------------------------ the core
@pytest.fixture(scope="module")
def core(tmp_path_factory):
    return ns.compile_core(tmp_path_factory.mktemp("ggsensor_core"))


def test_parameter_table_is_the_sensors(core):
    assert [core.ggs_parameter_name(i).decode() for i in range(len(sn.PARAMETERS))] \
        == [p.name for p in sn.PARAMETERS]
    assert core.ggs_parameter_name(len(sn.PARAMETERS)) is None
    assert [core.ggs_parameter_default(i) for i in range(len(sn.PARAMETERS))] \
        == [p.default for p in sn.PARAMETERS]


def test_mean_nodes_are_the_pythons(core):
    offsets = (ctypes.c_double * 3).in_dll(core, "GGS_MEAN_OFFSET")
    weights = (ctypes.c_double * 3).in_dll(core, "GGS_MEAN_WEIGHT")
    assert list(zip(offsets, weights)) == list(ns.MEAN_NODES)


def _simd_features():
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return [f for f in __cpu_dispatch__ if __cpu_features__[f]]


def test_core_equals_the_python_sensor_bit_for_bit_where_both_call_libm():
    """Every reading and gravity value of five flights (every instrument term on; the
    noise across its first block boundary; sampling "instant" and "mean"; ZonalEarth
    with buried masses and PointMass): the same bits, with numpy's SIMD loops off."""
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=" ".join(_simd_features()))
    done = subprocess.run([sys.executable, str(Path(ns.__file__)), "120"], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    for case, result in json.loads(done.stdout).items():
        for what, s in result.items():
            assert s["equal"] == 1.0, (case, what, s)


def test_core_agrees_with_numpys_simd_functions_to_a_few_ulps(core):
    """In this process numpy's pow, exp and log1p are its own: the readings differ from
    the C's in their last bits only, never by more than 4 ulps of 9.8 m/s²."""
    for name, start, sampling in ns.CASES:
        a, b, ga, gb = ns.compare(core, name, start, 60, sampling)
        for what, (x, y) in (("readings", (a, b)), ("gravity", (ga, gb))):
            s = ns.summary(x, y)
            assert s["equal"] > 0.8 and s["of_g"] <= 4, (name, sampling, what, s)


def test_rollback_and_block_boundary_give_the_same_noise(core):
    """The coloured noise is a pure function of the sample index: going back (a restored
    state) or jumping across the 4096-sample block gives the same readings."""
    p, earth, seed = sn.parameters_of(*_flight_parts())
    c = ns.CSensor(core, p, earth, seed)
    u = _a_state()
    first = [c.sample(k * p["dt"], u)[0] for k in (4094, 4095, 4096, 4097)]
    again = [c.sample(k * p["dt"], u)[0] for k in (4096, 4094, 4097, 4095)]
    fresh = ns.CSensor(core, p, earth, seed).sample(4097 * p["dt"], u)[0]
    assert np.array_equal(np.array(first)[[2, 0, 3, 1]], np.array(again))
    assert np.array_equal(first[3], fresh)


def _flight_parts():
    import dataclasses
    sc = ns.load("flight")
    return sc.field, dataclasses.replace(sc.gradiometer, errors=ns.every_term()), sc.step


def _a_state():
    sc = ns.load("flight")
    return ns.rows_of(sc.trajectory.kinematics(np.array([1.0]), sc.omega_e))[0].tolist()


@pytest.mark.parametrize("change, name", [
    ({"L": 0.0}, "L"), ({"dt": -1.0}, "dt"), ({"mu": 0.0}, "mu"), ({"J3": math.nan}, "J3"),
    ({"noise_psd": -1.0}, "noise_psd"), ({"resolution": -1e-9}, "resolution"),
    ({"random_walk": -1.0}, "random_walk"), ({"spec_bias": -1.0}, "spec_bias"),
    ({"flicker_tau1": 10.0, "flicker_tau2": 1.0}, "flicker_tau1"),
    ({"baseline_error": -0.2}, "baseline_error"),
    ({"anomaly3_mass": 1e12, "anomaly3_lat_deg": 91.0}, "anomaly3_lat_deg"),
    ({"anomaly2_mass": 1e12, "anomaly2_depth": 0.0}, "anomaly2_depth"),
    ({"bias_instability": 1e-7, "flicker_tau1": 1e-20, "flicker_tau2": 1e20}, "flicker_tau2"),
])
def test_invalid_parameters_are_refused_naming_them(core, change, name):
    p = {**sn.DEFAULTS, **change}
    with pytest.raises(ValueError, match=name):
        ns.CSensor(core, p)
    if name != "flicker_tau2":                 # the native range: Python has no cap
        with pytest.raises(ValueError, match=name.split("_")[0]):   # Python: "spec bias", "flicker_band"
            sn.build(p)


def test_unusable_inputs_are_refused_with_the_pythons_message(core):
    p = dict(sn.DEFAULTS)
    py, c = sn.build(p), ns.CSensor(core, p)
    u = _a_state()
    cases = []
    for i, v in ((4, math.nan), (12, math.inf)):
        bad = list(u)
        bad[i] = v
        cases.append(bad)
    bad = list(u)
    bad[9:13] = [1.0, 0.1, 0.0, 0.0]
    cases.append(bad)
    bad = list(u)
    bad[0:3] = [1e6, 2e6, -3e6]
    cases.append(bad)
    for bad in cases:
        with pytest.raises(sn.InputError) as want:
            py.sample(0.0, bad)
        with pytest.raises(sn.InputError) as got:
            c.sample(0.0, bad)
        assert str(got.value) == str(want.value)
