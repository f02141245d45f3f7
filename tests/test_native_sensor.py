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
    buf = ctypes.create_string_buffer(32)
    assert [core.ggs_parameter_name(i, buf).decode() for i in range(len(sn.PARAMETERS))] \
        == [p.name for p in sn.PARAMETERS]
    assert core.ggs_parameter_name(len(sn.PARAMETERS), buf) is None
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
])
def test_invalid_parameters_are_refused_naming_them(core, change, name):
    p = {**sn.DEFAULTS, **change}
    with pytest.raises(ValueError, match=name):
        ns.CSensor(core, p)
    with pytest.raises(ValueError, match=name.split("_")[0]):   # Python: "spec bias", "flicker_band"
        sn.build(p)


@pytest.mark.parametrize("change, name", [
    ({"L": 1e-300}, "L"), ({"mu": 1e308}, "mu"), ({"omega_e": 1e308}, "omega_e"),
    ({"dt": 1e-300}, "dt"), ({"J2": 1e300}, "J2"), ({"a": 1.0}, "a"),
    ({"min_height": -1e7}, "min_height"), ({"noise_psd": 1e300}, "noise_psd"),
    ({"position4_y_z": 1e10}, "position4_y_z"), ({"scale_factor2_x": 3.0}, "scale_factor2_x"),
    ({"bias_instability": 1e-7, "flicker_tau2": 1e20}, "flicker_tau2"),
    ({"anomaly5_mass": 1e30}, "anomaly5_mass"),
    ({"anomaly5_mass": 1e12, "anomaly5_depth": 1e7}, "anomaly5_depth"),
])
def test_parameters_that_can_never_give_a_finite_sample_are_refused(core, change, name):
    """The ranges (native/README.md; sensor.PARAMETER_RANGES): named by both sensors."""
    p = {**sn.DEFAULTS, **change}
    with pytest.raises(ValueError, match=f"parameter {name} = .*native FMU's range"):
        ns.CSensor(core, p)
    with pytest.raises(ValueError, match=f"parameter {name} = "):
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


# ------------------------------------------------------------------ the FMUs
SANITIZE = {"asan": ("-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                     "-fno-omit-frame-pointer", "-g"),
            "tsan": ("-fsanitize=thread", "-g")}
BARE_ENV = {"PATH": "/usr/bin:/bin", "LC_ALL": "C"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """{2: FMU path, 3: FMU path}: the native GGSensor FMUs, built here."""
    from ggins.build import native
    from ggins.build.fmus import navigator_defaults
    out = tmp_path_factory.mktemp("native_sensor")
    return {fmi: native.build_native_fmu(fmi, out, navigator_defaults(), model="GGSensor")
            for fmi in (2, 3)}


@pytest.fixture(scope="module")
def bare_host(fmus, tmp_path_factory):
    """compile(sanitize: None, "asan" or "tsan") -> (tests/bare_host.c for GGSensor (its
    descriptor tests/bare_host_ggsensor.h), extracted FMI 2.0 FMU whose library has the
    same flags)."""
    import shutil
    import zipfile
    from ggins.build import cc, native
    root = tmp_path_factory.mktemp("bare_host_sensor")
    made = {}

    def build(sanitize=None):
        if sanitize not in made:
            fmu = root / f"fmu_{sanitize}"
            with zipfile.ZipFile(fmus[2]) as z:
                z.extractall(fmu)
            flags = SANITIZE.get(sanitize, ())
            if sanitize:
                src = fmu / "sources"
                cc.compile_shared([src / u for u in native.compilation_units(2, "GGSensor")],
                                  fmu / native.binary_path(2, None, "GGSensor"),
                                  include_dirs=[src], extra_flags=(*native.EXTRA_FLAGS, *flags))
            exe = cc.compile_program([ROOT / "tests" / "bare_host.c"],
                                     root / f"bare_host_sensor_{sanitize}",
                                     include_dirs=[fmu / "sources"],
                                     extra_flags=(*flags, "-pthread", "-ldl",
                                                  '-DBARE_HOST_MODEL="bare_host_ggsensor.h"'))
            made[sanitize] = (exe, fmu)
        return made[sanitize]
    yield build
    shutil.rmtree(root, ignore_errors=True)


def run_host(exe, fmu, *args, timeout=900):
    """The bare host on the sensor's own synthetic inputs ("-"): MODE [N]."""
    done = subprocess.run([str(exe), str(fmu), "-", *map(str, args)], env=BARE_ENV,
                          capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0 and "bare_host: ok" in done.stdout, \
        done.stdout[-2000:] + done.stderr[-4000:]
    return done.stdout


def test_model_descriptions_hold_the_python_sensors_variables(fmus):
    """FMI 2.0: every scalar of the Python GGSensor under its name and value reference
    (seed and earth after the Reals); FMI 3.0: the same as arrays."""
    from fmpy import read_model_description
    from ggins.fmi.variables import SENSOR
    md2 = read_model_description(str(fmus[2]))
    got = [(v.name, v.valueReference, v.causality, v.type) for v in md2.modelVariables]
    types = {"Real": "Real", "Integer": "Integer", "String": "String"}
    want = [(s.name, s.vr, s.causality, types[s.type]) for s in SENSOR.scalars(sn.DEFAULTS)]
    assert got == want
    md3 = read_model_description(str(fmus[3]))
    v3 = {v.name: v for v in md3.modelVariables}
    assert [d.start for d in v3["a"].dimensions] == ["6", "3"] or \
        [int(d.start) for d in v3["a"].dimensions] == [6, 3]
    for name, n in (("r", 3), ("q", 4), ("g", 3), ("bias", 18), ("position", 54)):
        size = math.prod(int(d.start) for d in v3[name].dimensions)
        assert size == n, name
    assert v3["zonal_radius"].causality == "parameter"        # FMI 2.0's "a"
    assert v3["seed"].type == "Int64" and v3["earth"].type == "String"


def _drive(fmu_path, fmi, p, earth, seed, rows, t, dt):
    """The readings (n, 18) of a native FMU driven through fmpy by the rows of inputs."""
    import shutil
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    from ggins import INPUT_NAMES
    from ggins.fmi.variables import SENSOR
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    where = extract(str(fmu_path))
    cls = FMU2Slave if fmi == 2 else FMU3Slave
    f = cls(guid=md.guid, unzipDirectory=where, modelIdentifier="GGSensor", instanceName="s")
    out = []
    try:
        f.instantiate()
        if fmi == 2:
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            f.setReal([vr[k] for k in p], list(p.values()))
            f.setInteger([vr["seed"]], [seed])
            f.setString([vr["earth"]], [earth])
        else:
            f.enterInitializationMode(startTime=0.0)
            for g in SENSOR.groups:
                if g.causality == "parameter" and g.type == "Real":
                    f.setFloat64([vr[g.name]], [p[e] for e in g.elements])
            f.setInt64([vr["seed"]], [seed])
            f.setString([vr["earth"]], [earth])
        f.exitInitializationMode()
        for k, u in enumerate(rows):
            if fmi == 2:
                f.setReal([vr[n] for n in sn.KINEMATIC_NAMES], list(u))
                out.append(f.getReal([vr[n] for n in INPUT_NAMES]))
            else:
                for name, sl in (("r", slice(0, 3)), ("v", slice(3, 6)), ("acc", slice(6, 9)),
                                 ("q", slice(9, 13)), ("w", slice(13, 16)),
                                 ("dw", slice(16, 19))):
                    f.setFloat64([vr[name]], list(u[sl]))
                out.append(f.getFloat64([vr["a"]], 18))
            f.doStep(currentCommunicationPoint=t[k], communicationStepSize=dt)
        f.terminate()
    finally:
        f.freeInstance()
        shutil.rmtree(where, ignore_errors=True)
    return np.array(out)


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmus_validate_and_read_as_the_python_sensor(fmus, fmi):
    import dataclasses
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(fmus[fmi])) == []
    sc = ns.load("flight")
    grad = dataclasses.replace(sc.gradiometer, errors=ns.every_term())
    p, earth, seed = sn.parameters_of(sc.field, grad, sc.step)
    py = sn.build(p, earth, seed)
    t = np.arange(40) * sc.step
    rows = ns.rows_of(sc.trajectory.kinematics(t, sc.omega_e))
    want = np.array([py.sample(tk, u)[0] for tk, u in zip(t.tolist(), rows.tolist())])
    got = _drive(fmus[fmi], fmi, p, earth, seed, rows, t, sc.step)
    s = ns.summary(want, got)
    assert s["equal"] > 0.8 and s["of_g"] <= 4, s


def test_bare_host_two_instances_rollback_bad_inputs_and_calls_out_of_order(bare_host):
    """5000 steps (across the noise's block boundary at 4096) of two instances, bit for
    bit; rollbacks, NaN and non-unit inputs, steps at the wrong time or size, calls out
    of order, an invalid parameter: each the documented status (tests/bare_host.c, modes
    run and exercise)."""
    exe, fmu = bare_host()
    assert "5000 steps" in run_host(exe, fmu, "run", 5000)
    assert "5000 steps, two instances bit for bit" in run_host(exe, fmu, "exercise", 5000)


def test_crash_sequences_1_to_3_and_unfreed_states_under_asan(bare_host):
    """Issue 22's crash sequences (a state freed twice, serialize buffers of the wrong
    size, NULL pointers everywhere): the documented status, no sanitizer report; states
    left unfreed are freed by freeInstance (LeakSanitizer)."""
    exe, fmu = bare_host("asan")
    run_host(exe, fmu, "hostile")
    run_host(exe, fmu, "exercise", 300)


def test_750_random_hostile_api_sequences_return_statuses_under_asan(bare_host):
    """Calls in any order with hostile values (NaN, huge, wrong times and steps, states
    of the sequence, serialized and corrupted): a status every time, no sanitizer report,
    every instance freed with the states it holds."""
    exe, fmu = bare_host("asan")
    out = run_host(exe, fmu, "sequences", 750)
    assert "750 of 60 calls" in out and ", 0 bad statuses" in out


def test_fuzzed_state_blobs_are_all_refused_under_asan(bare_host):
    exe, fmu = bare_host("asan")
    tried, accepted = _fuzzed(run_host(exe, fmu, "fuzz", 10000))
    assert tried > 9900 and accepted == 0


@pytest.mark.slow
def test_a_million_fuzzed_state_blobs_are_all_refused_under_asan(bare_host):
    exe, fmu = bare_host("asan")
    tried, accepted = _fuzzed(run_host(exe, fmu, "fuzz", 1_000_000, timeout=3600))
    assert tried > 990_000 and accepted == 0


def _fuzzed(out):
    """(mutations tried, accepted) of the host's fuzz line (no-op mutations not counted)."""
    import re
    m = re.search(r"fuzz: (\d+) mutations, (\d+) accepted", out)
    return int(m[1]), int(m[2])


@pytest.mark.parametrize("fmi", [2, 3])
def test_state_functions_refuse_null_pointers_and_wrong_sizes_in_both_fmi_versions(fmus, fmi):
    """Issue 22, items 1-3, through the raw FMI functions (ctypes) of both FMUs: the
    documented status, never a crash; the instance works after."""
    import ctypes as C
    import shutil
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    md = read_model_description(str(fmus[fmi]))
    where = extract(str(fmus[fmi]))
    f = (FMU2Slave if fmi == 2 else FMU3Slave)(guid=md.guid, unzipDirectory=where,
                                               modelIdentifier="GGSensor", instanceName="raw")
    OK, ERROR = 0, 3
    try:
        f.instantiate()
        if fmi == 2:
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
        else:
            f.enterInitializationMode(startTime=0.0)
        f.exitInitializationMode()
        dll, c = f.dll, f.component
        S = "FMUstate" if fmi == 2 else "FMUState"
        fn = lambda name: getattr(dll, f"fmi{fmi}{name.replace('FMUstate', S)}")  # noqa: E731
        get, free, size_of, ser, set_ = (fn(n) for n in (
            "GetFMUstate", "FreeFMUstate", "SerializedFMUstateSize", "SerializeFMUstate",
            "SetFMUstate"))
        deser = fn("DeSerializeFMUstate" if fmi == 2 else "DeserializeFMUState")
        s, n = C.c_void_p(), C.c_size_t()
        assert get(c, C.byref(s)) == OK and s.value
        assert free(c, C.byref(s)) == OK and s.value is None      # 1: set to NULL
        assert free(c, C.byref(s)) == OK                          # a second free: no-op
        assert get(c, C.byref(s)) == OK and size_of(c, s, C.byref(n)) == OK
        byte = C.c_char if fmi == 2 else C.c_ubyte
        buf, small = (byte * (n.value + 4096))(), (byte * 16)()
        for size, into in ((n.value + 4096, buf), (256 << 20, small), (16, small)):  # 2
            assert ser(c, s, into, size) == ERROR
        assert bytes(small) == b"\0" * 16
        assert ser(c, s, buf, n.value) == OK
        assert get(c, None) == ERROR and free(c, None) == ERROR                # 3: NULLs
        assert size_of(c, s, None) == ERROR and deser(c, buf, n, None) == ERROR
        assert set_(c, None) == ERROR and size_of(c, None, C.byref(n)) == ERROR
        v, vr = (C.c_double * 1)(), (C.c_uint32 * 1)(1)
        if fmi == 2:
            assert dll.fmi2GetReal(None, vr, 1, v) == ERROR
            assert dll.fmi2SetReal(c, vr, 1, None) == ERROR
        else:
            assert dll.fmi3GetFloat64(None, vr, 1, v, 1) == ERROR
            assert dll.fmi3SetFloat64(c, vr, 1, None, 1) == ERROR
        assert set_(c, s) == OK and free(c, C.byref(s)) == OK    # still a working instance
        f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
        f.terminate()
    finally:
        f.freeInstance()
        shutil.rmtree(where, ignore_errors=True)


def test_four_instances_on_four_threads_are_bit_identical_under_tsan(bare_host):
    exe, fmu = bare_host("tsan")
    assert "4 instances, 300 steps each" in run_host(exe, fmu, "threads", 300)


def test_valgrind_finds_no_leak_or_error_with_unfreed_states(bare_host):
    import shutil
    if shutil.which("valgrind") is None:
        pytest.skip("no valgrind")
    exe, fmu = bare_host()
    done = subprocess.run(["valgrind", "--leak-check=full", "--error-exitcode=9",
                           "--errors-for-leak-kinds=definite,indirect", str(exe), str(fmu),
                           "-", "hostile"], env=BARE_ENV, capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0 and "All heap blocks were freed" in done.stderr, \
        done.stderr[-3000:]


def test_the_benchmark_runs_and_reports_its_ratio():
    from benchmarks import native_sensor as bench
    r = bench.compare(samples=30, repeat=1)
    assert r["ratio_python_over_native"] == (r["python_in_process"]["us_cpu_per_sample"]
                                             / r["native_through_fmpy"]["us_cpu_per_sample"])
    assert r["native_through_fmpy"]["us_cpu_per_sample"] > 0


@pytest.mark.slow           # wine and qemu start slowly (~25 s)
def test_the_core_gives_the_same_bits_on_every_platform_that_runs_here(tmp_path):
    """The core's readings of 4200 samples (every term on but quantisation, across the
    noise's block boundary) on this machine and, where an emulator is installed, on
    aarch64-linux (qemu) and x86_64-windows (wine). Linux (glibc's libm on both): the
    same bytes. Windows: mingw's libm rounds exp, log, pow, sin and cos differently, so
    ~30 % of the readings differ in their last bits, by at most a few ulps of 9.8 m/s²."""
    from ggins.build import cc
    host = cc.host_platform()
    results = {}
    for name in cc.PLATFORMS:
        runner = cc.runner(name)
        if name.endswith("darwin") or runner is None or cc.compiler(name) is None:
            continue
        exe = tmp_path / f"native_sensor_run_{name}{'.exe' if 'windows' in name else ''}"
        cc.compile_program([ROOT / "tests" / "native_sensor_run.c", NATIVE / "ggsensor_core.c",
                            NATIVE / "ggsensor_random.c"], exe, include_dirs=[NATIVE],
                           platform=name)
        out = tmp_path / f"{name}.bin"
        env = dict(BARE_ENV, WINEDEBUG="-all", WINEPREFIX=str(tmp_path / "wine"))
        done = subprocess.run([*runner, str(exe), "4200", str(out)], capture_output=True,
                              text=True, timeout=900, env=env)
        assert done.returncode == 0, (name, done.stderr[-2000:])
        results[name] = np.fromfile(out, dtype=np.float64).reshape(-1, 21)
    want = results.pop(host)
    assert want.shape == (4200, 21) and np.all(np.isfinite(want))
    for name, got in results.items():
        s = ns.summary(want, got)
        assert (s["equal"] == 1.0) if name.endswith("-linux") else (s["of_g"] <= 4), (name, s)


def test_the_fmi2_and_fmi3_fmus_refuse_each_others_states_and_continue_from_their_own(fmus):
    """A state is of one build: the other FMI version refuses it (its build id differs);
    its own FMU continues from it bit for bit (the states are freed by freeInstance)."""
    import shutil
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    opened = []
    try:
        for fmi in (2, 3):
            md = read_model_description(str(fmus[fmi]))
            where = extract(str(fmus[fmi]))
            f = (FMU2Slave if fmi == 2 else FMU3Slave)(
                guid=md.guid, unzipDirectory=where, modelIdentifier="GGSensor",
                instanceName=f"s{fmi}")
            f.instantiate()
            if fmi == 2:
                f.setupExperiment(startTime=0.0)
                f.enterInitializationMode()
            else:
                f.enterInitializationMode(startTime=0.0)
            f.exitInitializationMode()
            opened.append((f, where, md))
        (f2, _, md2), (f3, _, md3) = opened
        a2 = [v.valueReference for v in md2.modelVariables if v.name == "a1_x"]
        for k in range(3):
            f2.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        blob2 = f2.serializeFMUState(f2.getFMUState())
        blob3 = f3.serializeFMUState(f3.getFMUState())
        for f, blob in ((f3, blob2), (f2, blob3)):
            with pytest.raises(Exception, match="status 3"):
                f.deserializeFMUState(blob)
        before = f2.getReal(a2)
        f2.doStep(currentCommunicationPoint=0.03, communicationStepSize=0.01)
        f2.setFMUState(f2.deserializeFMUState(blob2))
        assert f2.getReal(a2) == before
    finally:
        for f, where, _ in opened:
            f.freeInstance()
            shutil.rmtree(where, ignore_errors=True)


def test_in_initialisation_mode_the_outputs_follow_the_parameters_set_so_far(fmus):
    import shutil
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmus[2]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    where = extract(str(fmus[2]))
    f = FMU2Slave(guid=md.guid, unzipDirectory=where, modelIdentifier="GGSensor",
                  instanceName="init")
    try:
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        at_rest = f.getReal([vr["a1_x"], vr["g_x"]])
        assert all(math.isfinite(x) for x in at_rest) and abs(at_rest[1]) > 9.7   # g, equator
        f.setReal([vr["bias1_x"]], [1.0])
        assert f.getReal([vr["a1_x"]])[0] == at_rest[0] + 1.0      # a bias of exactly 1 m/s2
        f.setReal([vr["L"]], [0.0])
        assert all(math.isnan(x) for x in f.getReal([vr["a1_x"], vr["g_x"]]))   # Warning
        f.setReal([vr["L"]], [0.1])
        assert f.getReal([vr["a1_x"]])[0] == at_rest[0] + 1.0
        f.exitInitializationMode()
        f.terminate()
    finally:
        f.freeInstance()
        shutil.rmtree(where, ignore_errors=True)


def test_crash_sequences_1_to_3_in_an_fmi3_host_under_asan(fmus, tmp_path):
    """The same sequences through the fmi3 calls, in a bare FMI 3.0 C host, the FMU's
    library and the host under ASan, UBSan and LeakSanitizer (states left unfreed)."""
    import zipfile
    from ggins.build import cc, native
    fmu = tmp_path / "fmu3"
    with zipfile.ZipFile(fmus[3]) as z:
        z.extractall(fmu)
    src = fmu / "sources"
    cc.compile_shared([src / u for u in native.compilation_units(3, "GGSensor")],
                      fmu / native.binary_path(3, None, "GGSensor"), include_dirs=[src],
                      extra_flags=(*native.EXTRA_FLAGS, *SANITIZE["asan"]))
    exe = cc.compile_program([ROOT / "tests" / "bare_host3.c"], tmp_path / "host3",
                             include_dirs=[src],
                             extra_flags=(*SANITIZE["asan"], "-ldl",
                                          '-DBARE_HOST_MODEL="bare_host_ggsensor.h"'))
    done = subprocess.run([str(exe), str(fmu), "hostile"], env=BARE_ENV, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0 and "bare_host3: ok" in done.stdout, \
        done.stdout + done.stderr[-4000:]
