"""The native GGAidedNavigator (issue 22): the C aided filter (native/ggaided_*.c) against
the Python (ggins.nav.aided and its layers), and its FMI 2.0 and 3.0 FMUs.

- The C core, through ctypes, against the Python with its products in
  ``ggins.nav.linalg``'s fixed order: the gate thresholds, the solve, the Jacobians, F,
  B, expm, Van Loan and a run of aided_flight bit for bit (every output and P after
  every step, every accept/refuse decision): 30 s here, 2 h slow; against numpy's
  products (BLAS), to rounding.
- The FMUs: validated, the Python's variables (FMI 3.0 as arrays, plus the covariance),
  the reference files reproduced, states that continue bit for bit and forged or
  mutated blobs refused, the parameter ranges; and in the bare C host (tests/bare_host.c,
  no Python): two instances bit-identical, the failure paths, the hostile call
  sequences of issue 22 (items 1-3), a fuzz of mutated blobs, under ASan+UBSan, TSan
  and valgrind where they are installed.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.validation import validate_fmu

from ggins import INPUT_NAMES, OUTPUT_NAMES
from ggins.build import aided_reference
from ggins.build import cc as cbuild
from ggins.build import docs as fmudocs
from ggins.build import fmus as fmubuild
from ggins.build import native as nativebuild
from ggins.fmi import fmustate, variables
from ggins.fmi.aidingslave import aided_navigator
from ggins.fmi.fmiclient import FMIError, Slave
from ggins.fmi.fmustate import Field, counts
from ggins.nav import error_model as em
from ggins.nav import kalman, linalg
from ggins.nav.aiding import AIDING_FLAGS, AIDING_REALS, AidingSample
from ggins.nav.navigator import Navigator

HERE = Path(__file__).resolve().parent
NATIVE = HERE.parent / "native"
MODEL = "GGAidedNavigator"
NO_CC = "no C compiler (cc) on PATH: the native aided navigator cannot be built"
BARE_ENV = {"PATH": "/usr/bin:/bin", "LC_ALL": "C"}
SANITIZE = {"asan": ("-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                     "-fno-omit-frame-pointer", "-g"),
            "tsan": ("-fsanitize=thread", "-g")}
CORE_FILES = ("ggnav_core.c", "ggaided_kalman.c", "ggaided_model.c", "ggaided_core.c")
OUTPUTS = variables.AIDED.names("output")        # the Python FMU's 55 outputs
N_OUT = len(OUTPUTS)
MEASUREMENTS = ("baro", "gnss_r", "gnss_v", "star_tracker")
#: The documented fields of a native GGAidedNavigator state (docs/fmu_state.md).
SCHEMA = [Field("mode", "s", range(17)), Field("t0", "f", counts(1)),
          Field("parameters", "f", counts(31), finite=False),
          Field("inputs", "f", counts(29), finite=False), Field("k", "i", counts(1)),
          Field("h", "f", counts(0, 1)), Field("x", "f", counts(0, 16)),
          Field("lo", "f", counts(0, 16)), Field("hist", "f", counts(0, 96)),
          Field("start", "f", range(0, 61, 12)), Field("report", "f", counts(16)),
          Field("u", "f", counts(0, 12)), Field("P", "f", counts(0, 784)),
          Field("e", "f", counts(0, 28)), Field("bias", "f", counts(0, 12)),
          Field("F", "f", counts(0, 729)), Field("B", "f", counts(0, 324)),
          Field("steps", "i", counts(0, 3)), Field("counts", "i", counts(0, 8)),
          Field("flags", "i", counts(3))]


def _needs_cc():
    if cbuild.find_cc() is None:
        pytest.skip(NO_CC)


# --------------------------------------------------------------------------- the core

class Sample(ctypes.Structure):
    _fields_ = [("baro_valid", ctypes.c_int), ("gnss_valid", ctypes.c_int),
                ("st_valid", ctypes.c_int), ("baro_h", ctypes.c_double),
                ("gnss_r", ctypes.c_double * 3), ("gnss_v", ctypes.c_double * 3),
                ("st_q", ctypes.c_double * 4)]


_LOG = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p)
_D = ctypes.c_double


class Core:
    """A gga_state of the C core from GGAidedNavigator's parameters {name: value}."""

    def __init__(self, lib, p):
        self.lib = lib
        values = [p[n] for n in variables.AIDED.names("parameter")]
        self.s = ctypes.create_string_buffer(lib.gga_state_size())
        err = ctypes.create_string_buffer(512)
        if lib.gga_init(self.s, (_D * 18)(*values[:18]), (_D * 13)(*values[18:]), err, 512):
            raise ValueError(err.value.decode())
        self.messages = []
        self._log = _LOG(lambda ctx, m: self.messages.append(m.decode()))
        self._out = (_D * 52)()

    def step(self, readings, h, s: AidingSample):
        z = Sample(s.baro_valid, s.gnss_valid, s.st_valid, s.baro_h, (_D * 3)(*s.gnss_r),
                   (_D * 3)(*s.gnss_v), (_D * 4)(*s.st_q))
        err = ctypes.create_string_buffer(512)
        if self.lib.gga_step(self.s, (_D * 18)(*readings), _D(h), ctypes.byref(z), self._log,
                             None, err, 512):
            raise ValueError(err.value.decode())

    def outputs(self):
        self.lib.gga_outputs(self.s, self._out)
        return np.array(self._out[:N_OUT])

    def counts(self):
        c = (ctypes.c_longlong * 8)()
        self.lib.gga_counts(self.s, c)
        return list(c)

    def covariance(self):
        P = (_D * 784)()
        self.lib.gga_covariance(self.s, P)
        return np.array(P).reshape(28, 28)


@pytest.fixture(scope="module")
def core(tmp_path_factory):
    """The C core (no FMU layer) as a shared library, through ctypes."""
    _needs_cc()
    path = cbuild.compile_shared([NATIVE / f for f in CORE_FILES],
                                 tmp_path_factory.mktemp("aided_core") / "ggaided_core.so",
                                 include_dirs=[NATIVE])
    lib = ctypes.CDLL(str(path))
    lib.gga_state_size.restype = ctypes.c_size_t
    lib.gga_gate_threshold.restype = ctypes.c_double
    lib.gga_gate_threshold.argtypes = [ctypes.c_int]
    return lib


def python_outputs(a):
    """The Python GGAidedNavigator's outputs (fmu_src/ggaided_slave.py _publish)."""
    y = a.outputs()
    s = a.sigma(y[16], y[17])
    est, sig = a.instrument_errors()
    return np.r_[y, s["r_ned"], s["v_ned"], s["att_ned"], est[:12], sig[:12]]


def python_counts(a):
    return [c for n in MEASUREMENTS for c in a.counts.get(n, [0, 0])]


def aided_flight(steps):
    """(parameters, [(readings, AidingSample)] of the first ``steps`` steps, h) of
    aided_flight, as the master makes them (ggins.master.plan)."""
    from ggins.master.parts import InProcessTruth
    from ggins.master.plan import aided_parameters, initial_nav_parameters
    from ggins.master.scenario import load
    sc = load("aided_flight")
    h = float(sc.step)
    truth = InProcessTruth(sc, h, aided=True)
    truth.exchange()
    p = dict(initial_nav_parameters(truth.out[-19:], sc.initial_errors), L=sc.gradiometer.L,
             omega_e=sc.omega_e)
    p.update(aided_parameters(sc))

    def rows():
        for k in range(steps):
            if k:
                truth.step(k * h, h)
                truth.exchange()
            yield (truth.out[:18].tolist(),
                   AidingSample.from_values(truth.out[18:29], truth.flags))
    return p, rows(), h


class Python:
    """The Python aided navigator from GGAidedNavigator's parameters, with its products
    in ``linalg``'s fixed order (``fixed``, the order of the C) or numpy's ``@``."""

    def __init__(self, p, fixed=True):
        self.fixed = fixed
        with linalg.fixed_order(fixed):            # P0 and D⁺ are products too
            self.a = aided_navigator(p, log=lambda m: None)

    def step(self, readings, h, s: AidingSample):
        with linalg.fixed_order(self.fixed):
            self.a.step(readings, h, s)

    def outputs(self):
        with linalg.fixed_order(self.fixed):
            return python_outputs(self.a)

    def counts(self):
        return python_counts(self.a)

    def covariance(self):
        return self.a.P


def same_bits(a, b) -> bool:
    """a and b hold the same doubles, bit for bit (−0.0 is not +0.0)."""
    a, b = np.ascontiguousarray(a, float), np.ascontiguousarray(b, float)
    return a.shape == b.shape and bool(np.all(a.view(np.uint64) == b.view(np.uint64)))


def compare_run(make, steps, detail=None, exact=False):
    """Run two aided navigators side by side on aided_flight, ``make`` = (reference,
    other), each a callable of the parameters (``Python``, ``Core``); (worst difference
    of each output relative to its largest magnitude over the run, the final counts).
    The counts must agree after every step; with ``exact`` the outputs and P too, bit
    for bit. ``detail``: a dict that gets the worst absolute differences, the scales and
    the final sigmas of the bias estimates."""
    p, rows, h = aided_flight(steps)
    ref, other = make[0](p), make[1](p)
    scale, worst = np.zeros(N_OUT), np.zeros(N_OUT)
    for k, (readings, sample) in enumerate(rows):
        ref.step(readings, h, sample)
        other.step(readings, h, sample)
        yr, yo = ref.outputs(), other.outputs()
        scale, worst = np.maximum(scale, np.abs(yr)), np.maximum(worst, np.abs(yo - yr))
        assert other.counts() == ref.counts(), f"step {k}: another accept/refuse decision"
        if exact and not (same_bits(yo, yr) and same_bits(other.covariance(), ref.covariance())):
            differ = [n for n, a, b in zip(OUTPUTS, yo, yr) if not same_bits(a, b)]
            P_same = same_bits(other.covariance(), ref.covariance())
            raise AssertionError(f"step {k} (t = {k * h:g} s): not bit-identical: outputs "
                                 f"{differ or 'none'}; P {'the same' if P_same else 'differs'}")
    P = ref.covariance()
    np.testing.assert_allclose(other.covariance(), P, rtol=0, atol=1e-9 * np.abs(P).max())
    if detail is not None:
        detail.update(worst=worst, scale=scale, sigma=ref.outputs()[N_OUT - 12:])
    return worst / np.where(scale > 0, scale, 1.0), other.counts()


def test_the_gate_thresholds_are_the_pythons(core):
    assert [core.gga_gate_threshold(m) for m in range(1, 7)] == \
        [kalman.GATE_THRESHOLDS[m] for m in range(1, 7)]


def test_solve_is_the_pythons_bit_for_bit_and_numpy_s_to_rounding(core):
    rng = np.random.default_rng(22)
    for n, m in ((1, 1), (3, 1), (3, 28), (6, 28), (12, 18)):
        A = rng.normal(size=(n, n))
        A = A @ A.T + n * np.eye(n)
        B = rng.normal(size=(n, m))
        a, b, x = (_D * (n * n))(*A.ravel()), (_D * (n * m))(*B.ravel()), (_D * (n * m))()
        assert core.gga_solve(n, m, a, b, x) == 0
        assert np.array(x).reshape(n, m).tolist() == linalg.solve(A, B).tolist()
        np.testing.assert_allclose(linalg.solve(A, B), np.linalg.solve(A, B), rtol=1e-12,
                                   atol=1e-14)
    singular = (_D * 4)(1.0, 2.0, 2.0, 4.0)
    assert core.gga_solve(2, 1, singular, (_D * 2)(1.0, 1.0), (_D * 2)()) != 0
    with pytest.raises(ValueError, match="singular"):
        linalg.solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0])


def _point(seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=4)
    x = np.r_[rng.normal(size=3) * 1e-2, q / np.linalg.norm(q), 6.4e6 + rng.normal(size=3) * 1e5,
              rng.normal(size=3) * 200, rng.normal(size=3) * 9.8]
    return x, rng.normal(size=12) * np.r_[[10] * 3, [1e-6] * 6, [1e-3] * 3]


def test_the_jacobians_are_the_pythons_complex_step_bit_for_bit(core):
    nav = Navigator(0.1, 7.292115e-5, [6.4e6, 0, 0], [0, 0, 0], [-9.8, 0, 0], [0, 0, 7e-5],
                    [1, 0, 0, 0])
    for seed in range(5):
        x, u = _point(seed)
        jx, ju = (_D * 256)(), (_D * 192)()
        core.gga_jacobians(_D(nav.omega_e), (_D * 16)(*x), (_D * 12)(*u), jx, ju)
        px, pu = nav.jacobians(x, u)
        assert np.array(jx).reshape(16, 16).tolist() == px.tolist()
        assert np.array(ju).reshape(16, 12).tolist() == pu.tolist()


#: The decoded-sample biases: random constants, the last 12 of the 27 states.
BIASES = em.N - em.N_NAV


def test_expm_and_van_loan_are_the_pythons_fixed_order_bit_for_bit(core):
    """In linalg's fixed order, F, B, expm and Φ, Q_d (the biases held as constants,
    error_model.hold_constants) are the C's bit for bit; with numpy's products and
    Van Loan's whole 54 × 54 matrix they agree to rounding, and expm with scipy's."""
    nav = Navigator(0.1, 7.292115e-5, [6.4e6, 0, 0], [0, 0, 0], [-9.8, 0, 0], [0, 0, 7e-5],
                    [1, 0, 0, 0])
    x, u = _point(3)
    Fc, Bc = (_D * 729)(), (_D * 324)()
    core.gga_system(_D(nav.omega_e), (_D * 16)(*x), (_D * 12)(*u), Fc, Bc)
    Fc_, Bc_ = np.array(Fc).reshape(27, 27), np.array(Bc).reshape(27, 12)
    Qu = em.noise_intensity(nav, 1e-12)
    Pc, Qc = (_D * 729)(), (_D * 729)()
    core.gga_discretise(Fc, Bc, (_D * 144)(*Qu.ravel()), _D(0.1), Pc, Qc, 27, (_D * (8 * 15 * 15 + 3 * 15 * 12))())
    Pc_, Qc_ = np.array(Pc).reshape(27, 27), np.array(Qc).reshape(27, 27)
    rng = np.random.default_rng(5)
    Ms = [rng.normal(size=(n, n)) * scale for n, scale in ((20, 0.7), (54, 0.05), (3, 4.0))]
    expms = []
    for M in Ms:
        n = len(M)
        E, work = (_D * (n * n))(), (_D * (3 * n * n))()
        core.gga_expm(n, (_D * (n * n))(*M.ravel()), E, work)
        expms.append(np.array(E).reshape(n, n))
    with linalg.fixed_order():
        F, B = em.system(nav, x, u)
        assert same_bits(Fc_, F) and same_bits(Bc_, B)
        Phi, Qd = em.discretise(F, B, em.noise_intensity(nav, 1e-12), 0.1, BIASES)
        assert same_bits(Pc_, Phi) and same_bits(Qc_, Qd)
        for M, E in zip(Ms, expms):
            assert same_bits(E, em.expm(M))
    F, B = em.system(nav, x, u)                        # numpy's products
    np.testing.assert_allclose(Fc_, F, rtol=1e-13, atol=1e-13 * abs(F).max())
    np.testing.assert_allclose(Bc_, B, rtol=1e-13, atol=1e-13 * abs(B).max())
    Phi, Qd = em.discretise(F, B, Qu, 0.1)             # the whole 54 x 54 Van Loan matrix
    np.testing.assert_allclose(Pc_, Phi, rtol=0, atol=1e-12 * abs(Phi).max())
    np.testing.assert_allclose(Qc_, Qd, rtol=0, atol=1e-12 * abs(Qd).max())
    np.testing.assert_allclose(expms[0], em.expm(Ms[0]), rtol=1e-12, atol=1e-12)
    scipy = pytest.importorskip("scipy.linalg")
    for M, E in zip(Ms, expms):
        np.testing.assert_allclose(E, scipy.expm(M), rtol=1e-10, atol=1e-10 * abs(E).max())


def test_30_s_of_aided_flight_are_the_pythons_fixed_order_bit_for_bit(core):
    """Every output and P bit for bit after every step, every measurement decided alike
    (GNSS, the star tracker and a star-tracker fix refused by the gate at 3 s are in it),
    against the Python in linalg's fixed order; against numpy's products, to rounding."""
    c = lambda p: Core(core, p)  # noqa: E731
    rel, counts_ = compare_run((Python, c), 3000, exact=True)
    assert rel.max() == 0.0
    assert counts_[0] > 250 and counts_[2] > 25 and counts_[7] >= 1   # baro, GNSS, a refusal
    rel, counts_ = compare_run((lambda p: Python(p, fixed=False), c), 1000)
    assert rel.max() <= 1e-9, dict(zip(OUTPUTS, rel))
    assert rel[:19].max() <= 1e-12                 # navigation: to the last bits


@pytest.mark.slow
def test_2_h_of_aided_flight_are_the_pythons_fixed_order_bit_for_bit(core):
    """Every output and P bit for bit after each of the 720,000 steps, every measurement
    decided alike (tools/aided_agreement.py 7200 prints the same run's figures; measured:
    bit for bit, counts [71987, 12, 6298, 1, 6299, 0, 7197, 2], 28 min at a load of 14)."""
    rel, counts_ = compare_run((Python, lambda p: Core(core, p)), 720_000, exact=True)
    assert rel.max() == 0.0


def test_a_step_of_the_core_needs_well_under_64_kB_of_stack(tmp_path):
    """300 steps of aided_flight (baro, GNSS and star-tracker updates, three filter
    intervals' discretisations) on a thread of a 48 kB stack (tests/aided_stack.c;
    measured: 40 kB runs, 36 kB dies; gcc -fstack-usage ≈ 32 kB for the deepest chain);
    on a 16 kB one it dies of SIGSEGV (main's core needed about 180 kB)."""
    _needs_cc()
    exe = cbuild.compile_program([HERE / "aided_stack.c", *(NATIVE / f for f in CORE_FILES)],
                                 tmp_path / "aided_stack", include_dirs=[NATIVE],
                                 extra_flags=("-pthread",))
    p, rows, h = aided_flight(300)
    values = [p[n] for n in variables.AIDED.names("parameter")]
    data = [300.0, h, *values]
    for r, s in rows:
        data += [*r, s.baro_valid, s.gnss_valid, s.st_valid, s.baro_h, *s.gnss_r, *s.gnss_v,
                 *s.st_q]
    (tmp_path / "in.bin").write_bytes(np.array(data, float).tobytes())
    ok = subprocess.run([str(exe), str(tmp_path / "in.bin"), "48"], capture_output=True,
                        text=True, timeout=120)
    assert ok.returncode == 0 and "300 steps on a 48 kB stack" in ok.stdout, ok.stderr
    small = subprocess.run([str(exe), str(tmp_path / "in.bin"), "16"], capture_output=True,
                           text=True, timeout=120)
    assert small.returncode not in (0, 2), small.stderr   # overflowed: the check can fail


def test_unusable_measurements_are_refused_alike(core):
    p, rows, h = aided_flight(12)
    a, c = Python(p), Core(core, p)
    for k, (readings, s) in enumerate(rows):
        if k >= 8:                 # after the start-up: a NaN fix and a non-unit quaternion
            s = s._replace(gnss_valid=True, gnss_r=(math.nan, 0.0, 0.0), st_valid=True,
                           st_q=(1.0, 0.1, 0.0, 0.0), baro_valid=True, baro_h=math.inf)
        a.step(readings, h, s)
        c.step(readings, h, s)
        assert c.counts() == a.counts()
    assert c.counts() == [0, 4, 0, 4, 0, 4, 0, 4]    # gnss_v (0 m/s) by the gate, the rest unusable
    assert any("not a unit quaternion" in m for m in c.messages)
    assert any("above the chi-square gate" in m for m in c.messages)
    assert same_bits(c.outputs(), a.outputs()) and same_bits(c.covariance(), a.covariance())


def test_the_core_refuses_a_bad_step_and_changes_nothing(core):
    p, rows, h = aided_flight(20)
    c = Core(core, p)
    for readings, s in rows:
        c.step(readings, h, s)
    before = (c.outputs().tolist(), c.covariance().tolist(), c.counts())
    with pytest.raises(ValueError, match="non-finite reading"):
        c.step([math.nan] * 18, h, AidingSample())
    with pytest.raises(ValueError, match="step must stay"):
        c.step([0.0] * 18, 2 * h, AidingSample())
    assert (c.outputs().tolist(), c.covariance().tolist(), c.counts()) == before


# --------------------------------------------------------------------------- the FMUs

@pytest.fixture(scope="module")
def aided(built_fmus):
    """{FMI version: path} of the native GGAidedNavigator FMUs that ggins build wrote."""
    _needs_cc()
    paths = {fmi: built_fmus / nativebuild.native_model(MODEL).fmu(fmi) for fmi in (2, 3)}
    for p in paths.values():
        assert p.is_file(), f"{p} was not built although there is a compiler"
    return paths


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_fmus_validate_and_carry_their_sources(aided, fmi):
    assert validate_fmu(str(aided[fmi])) == []
    names = zipfile.ZipFile(aided[fmi]).namelist()
    for unit in nativebuild.compilation_units(fmi, MODEL):
        assert f"sources/{unit}" in names
    assert nativebuild.binary_path(fmi, model=MODEL) in names
    assert "documentation/index.html" in names
    for f in ("_in.csv", "_ref.csv", "_ref.opt"):
        assert (aided[fmi].parent / f"{MODEL}{f}").is_file()


def test_the_variables_are_the_python_fmus(built_fmus, aided):
    py = {v.name: v for v in read_model_description(str(built_fmus / f"{MODEL}.fmu")).modelVariables}
    c2 = {v.name: v for v in read_model_description(str(aided[2])).modelVariables}
    extra = [n for n in c2 if n not in py]
    assert len(extra) == 28 * 28 and all(n.startswith("P_") for n in extra)  # the covariance
    for name, v in py.items():
        w = c2[name]
        assert (w.causality, w.type, w.unit if w.unit else None) == \
            (v.causality, v.type, v.unit if v.unit else None), name
    md3 = read_model_description(str(aided[3]))
    shapes = {v.name: tuple(int(d.start) for d in v.dimensions) for v in md3.modelVariables}
    for name, shape in {"a": (6, 3), "gnss_r": (3,), "gnss_v": (3,), "st_q": (4,),
                        "sig_r": (3,), "sig_v": (3,), "sig_att": (3,), "P": (28, 28),
                        "baro_valid": ()}.items():
        assert shapes[name] == shape, name


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_fmus_reproduce_their_reference_files(aided, fmi):
    """The reference run (aided by noisy baro, GNSS and star tracker) through the FMU's
    own input file, against the Python reference to RelTol."""
    run = fmudocs.reference_run(fmubuild.navigator_defaults())
    reals, flags, want = aided_reference.reference_outputs(fmubuild.navigator_defaults(), run)
    inputs = np.column_stack([run.readings, reals])
    names = OUTPUT_NAMES + variables.SIGMA_NAMES
    with Slave(aided[fmi], "ref") as s:
        s.initialise()
        out, i, fl = s.outputs(names), s.inputs(INPUT_NAMES + AIDING_REALS), s.flags(AIDING_FLAGS)
        got = [out.read().copy()]
        for k in range(len(run.t) - 1):
            i.write(inputs[k])
            fl.write([bool(f) for f in flags[k]])
            s.step(k * run.step, run.step)
            got.append(out.read().copy())
    np.testing.assert_allclose(np.array(got), want, rtol=fmudocs.REFERENCE_RELTOL, atol=0)
    assert flags[:, 1].sum() >= 9                         # GNSS fixes were used


def _drive(slave, rows, h, k0=0):
    out, i, fl = slave.outputs(OUTPUTS), slave.inputs(INPUT_NAMES + AIDING_REALS), \
        slave.flags(AIDING_FLAGS)
    ys = []
    for k, (readings, s) in enumerate(rows, start=k0):
        i.write(np.r_[readings, s.reals()])
        fl.write(list(s.flags()))
        assert slave.step(k * h, h) == 0, slave.log_tail()
        ys.append(out.read().copy())
    return np.array(ys)


def _state(slave, fmi):
    f = slave.fmu
    state = f.getFMUstate() if fmi == 2 else f.getFMUState()
    blob = bytes(f.serializeFMUstate(state) if fmi == 2 else f.serializeFMUState(state))
    (f.freeFMUstate if fmi == 2 else f.freeFMUState)(state)
    return blob


def _restore(slave, fmi, blob):
    f = slave.fmu
    state = (f.deSerializeFMUstate if fmi == 2 else f.deserializeFMUState)(blob)
    (f.setFMUstate if fmi == 2 else f.setFMUState)(state)
    (f.freeFMUstate if fmi == 2 else f.freeFMUState)(state)


@pytest.fixture(scope="module")
def flight_rows():
    p, rows, h = aided_flight(1200)
    return p, list(rows), h


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_fmu_runs_as_the_python_and_a_state_continues_bit_for_bit(aided, flight_rows, fmi):
    p, rows, h = flight_rows
    a = aided_navigator(p, log=lambda m: None)
    want = []
    for readings, s in rows:
        a.step(readings, h, s)
        want.append(python_outputs(a))
    with Slave(aided[fmi], "a") as x, Slave(aided[fmi], "b") as y:
        x.initialise(p)
        first = _drive(x, rows[:700], h)
        blob = _state(x, fmi)
        ahead = _drive(x, rows[700:], h, 700)
        _restore(y, fmi, blob)                    # y: instantiated only
        assert _drive(y, rows[700:], h, 700).tolist() == ahead.tolist()
    got, want = np.r_[first, ahead], np.array(want)
    scale = np.maximum(np.abs(want).max(axis=0), 1e-300)
    assert (np.abs(got - want).max(axis=0) / scale).max() <= 1e-9


def test_a_step_refused_after_it_changed_p_f_and_b_leaves_the_same_state(aided, flight_rows):
    """A step saves P, F and B only once it changes them (gga_step's keep_large). Refused
    at an interval's start, where it linearises anew (without aiding: only F and B
    change; with it, the update changes P first), its outputs not finite, it leaves the
    FMU state of a twin that never saw it, byte for byte."""
    p, rows, h = flight_rows
    with Slave(aided[2], "x") as x, Slave(aided[2], "y") as y:
        x.initialise(p)
        y.initialise(p)
        _drive(x, rows[:30], h)
        _drive(y, rows[:30], h)
        for s in (AidingSample(), rows[30][1]):          # k = 30: every = 10 steps
            for z in (x, y):                             # the inputs are in the state too
                z.inputs(INPUT_NAMES + AIDING_REALS).write(np.r_[[1e300] * 18, s.reals()])
                z.flags(AIDING_FLAGS).write(list(s.flags()))
            with pytest.raises(FMIError, match="non-finite outputs"):
                x.step(30 * h, h)
            assert _state(x, 2) == _state(y, 2)
        assert _drive(x, rows[30:60], h, 30).tolist() == _drive(y, rows[30:60], h, 30).tolist()


def _build_id(fmu):
    return nativebuild.build_of({"ggaided_build.h":
                                 zipfile.ZipFile(fmu).read("sources/ggaided_build.h")})


def test_forged_and_edited_states_are_refused(aided, flight_rows):
    """Issue 22, items 4-7 on the native FMU: a P of zero or of 1e300, an estimate of 1e6,
    a bias of 1e3, a mode that disagrees with the content: each refused, by name."""
    p, rows, h = flight_rows
    build = _build_id(aided[2])
    with Slave(aided[2], "forge") as s:
        s.initialise(p)
        _drive(s, rows[:300], h)
        good = _state(s, 2)
        f = fmustate.decode(good, MODEL, build, SCHEMA)
        P = np.array(f["P"]).reshape(28, 28)
        bad = P.copy()                            # a correlation of 10: not a covariance
        bad[0, 1] = bad[1, 0] = 10 * math.sqrt(P[0, 0] * P[1, 1])

        def edited(**changes):
            return fmustate.encode(MODEL, build, [(x.name, x.kind, changes.get(x.name, f[x.name]))
                                                  for x in SCHEMA])

        assert edited() == good
        L = p["L"]
        cases = {
            "zero (or negative) where the initial P": edited(P=(0.0,) * 784),
            "above its bound": edited(P=tuple((1e300 * np.eye(28)).ravel())),
            "not symmetric": edited(P=tuple((P + np.triu(np.full((28, 28), 1e-30), 1)).ravel())),
            "not positive semi-definite": edited(P=tuple(bad.ravel())),
            "closed loop has not fed back": edited(e=(1e6,) + f["e"][1:]),
            "beyond any accelerometer": edited(bias=(1e3,) + f["bias"][1:]),
            "beyond any accelerometer's": edited(bias=f["bias"][:5] + (20.0 / L,) + f["bias"][6:]),
            "step counters": edited(steps=(f["steps"][0], f["steps"][1], 7)),
            "out of range for the mode": fmustate.encode(MODEL, build, [
                (x.name, x.kind, "instantiated" if x.name == "mode" else f[x.name])
                for x in SCHEMA]),
            "not what its own samples": edited(report=f["report"][:7] + (f["report"][7] + 1e6,)
                                               + f["report"][8:]),
            "not of the navigator's error model": edited(F=(1.0,) * 729),
            "Boolean input other than 0 and 1": edited(flags=(2, 0, 0)),
            "SHA-256 checksum does not match": good[:200] + bytes([good[200] ^ 4]) + good[201:],
        }
        before = s.get(OUTPUTS).tolist()
        for why, blob in cases.items():
            n = len(s.log)
            with pytest.raises(Exception):
                _restore(s, 2, blob)
            assert any(why in m for _, m in list(s.log)[n:]), (why, list(s.log)[n:])
            assert s.get(OUTPUTS).tolist() == before, why
        _restore(s, 2, good)                      # the unedited blob is accepted


def test_parameters_that_can_never_step_are_refused_by_name(aided):
    for name, value, words in (("L", 1e-300, "parameter L"),
                               ("sig0_att", 1e3, "parameter sig0_att"),
                               ("gnss_sigma_r", -1.0, "parameter gnss_sigma_r"),
                               ("noise_psd", math.nan, "noise_psd")):
        with Slave(aided[2], "bad") as s:
            with pytest.raises(FMIError):
                s.initialise({name: value})
            assert any(words in m for _, m in s.log), (name, list(s.log))


# --------------------------------------------------------------------------- bare C host

@pytest.fixture(scope="module")
def bare(aided, tmp_path_factory):
    """build(kind) -> (bare host, FMU folder with its library built with the same flags):
    tests/bare_host.c on the FMI 2.0 GGAidedNavigator (its descriptor
    tests/bare_host_ggaided.h), plain or with sanitizers."""
    root = tmp_path_factory.mktemp("aided_bare")
    unz = Path(extract(str(aided[2]), str(root / "fmu")))
    made = {}

    def build(kind=None):
        if kind not in made:
            flags = SANITIZE.get(kind, ())
            fmu = root / f"fmu_{kind}"
            shutil.copytree(unz, fmu)
            if kind is not None:
                src = fmu / "sources"
                cbuild.compile_shared([src / u for u in nativebuild.compilation_units(2, MODEL)],
                                      fmu / nativebuild.binary_path(2, model=MODEL),
                                      include_dirs=[src],
                                      extra_flags=(*nativebuild.EXTRA_FLAGS, *flags))
            exe = cbuild.compile_program([HERE / "bare_host.c"], root / f"bare_host_{kind}",
                                         include_dirs=[fmu / "sources"],
                                         extra_flags=("-pthread", *flags,
                                                      '-DBARE_HOST_MODEL="bare_host_ggaided.h"'))
            made[kind] = (exe, fmu)
        return made[kind]
    yield build
    shutil.rmtree(root, ignore_errors=True)


def run_host(exe, fmu, readings, mode, out=None, prefix=(), timeout=900):
    cmd = [*map(str, prefix), str(exe), str(fmu), str(readings), mode] + \
        ([str(out)] if out is not None else [])
    return subprocess.run(cmd, env=BARE_ENV, capture_output=True, text=True, timeout=timeout)


def _readings(aided):
    return aided[2].parent / f"{MODEL}_in.csv"


def test_two_instances_are_bit_identical_in_a_bare_c_host(bare, aided, tmp_path):
    exe, fmu = bare()
    out = tmp_path / "out.bin"
    r = run_host(exe, fmu, _readings(aided), "run", out)
    assert r.returncode == 0, r.stdout + r.stderr
    got = np.fromfile(out, dtype=np.float64).reshape(-1, 1 + variables.AIDED_NATIVE.names(
        "output").__len__())
    run = fmudocs.reference_run(fmubuild.navigator_defaults())
    want = aided_reference.reference_outputs(fmubuild.navigator_defaults(), run)[2]
    np.testing.assert_allclose(got[:, 1:29], want[:len(got)], rtol=1e-9, atol=0)


@pytest.mark.parametrize("mode", ["exercise", "hostile"])
def test_failure_paths_and_the_hostile_sequences_in_a_bare_c_host(bare, aided, mode):
    """Issue 22 items 1-3: a state freed twice, serialize buffers 4096 bytes too large,
    of 256 MiB and of 16 bytes, NULL pointers in every state function and in get/set:
    each returns the documented status (Error), never a crash."""
    exe, fmu = bare()
    r = run_host(exe, fmu, _readings(aided), mode)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "bare_host: ok" in r.stdout


def test_asan_ubsan_report_nothing_on_the_hostile_calls_and_a_fuzz(bare, aided):
    try:
        exe, fmu = bare("asan")
    except RuntimeError as exc:
        pytest.skip(f"ASan/UBSan not available with this compiler: {exc}")
    for mode, arg in (("hostile", None), ("exercise", None), ("sequences", 300), ("fuzz", 3000)):
        r = run_host(exe, fmu, _readings(aided), mode, arg)
        assert r.returncode == 0, (mode, r.stdout + r.stderr)
        assert "ERROR: " not in r.stderr and "runtime error" not in r.stderr, r.stderr
    assert "3000 mutations, 0 accepted" in r.stdout or ", 0 accepted" in r.stdout, r.stdout


def test_the_crash_sequences_through_the_fmi3_calls_under_asan(aided, tmp_path):
    """Issue 22 items 1-3 and unfreed states through the fmi3 calls, in the bare FMI 3.0
    host (tests/bare_host3.c), the FMU's library and the host under ASan and UBSan."""
    fmu = Path(extract(str(aided[3]), str(tmp_path / "fmu3")))
    src = fmu / "sources"
    flags = SANITIZE["asan"]
    try:
        cbuild.compile_shared([src / u for u in nativebuild.compilation_units(3, MODEL)],
                              fmu / nativebuild.binary_path(3, model=MODEL), include_dirs=[src],
                              extra_flags=(*nativebuild.EXTRA_FLAGS, *flags))
        exe = cbuild.compile_program([HERE / "bare_host3.c"], tmp_path / "host3",
                                     include_dirs=[src], extra_flags=(
                                         *flags, '-DBARE_HOST_MODEL="bare_host_ggaided.h"'))
    except RuntimeError as exc:
        pytest.skip(f"ASan/UBSan not available with this compiler: {exc}")
    r = subprocess.run([str(exe), str(fmu), "hostile"], env=BARE_ENV, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0 and "bare_host3: ok" in r.stdout, r.stdout + r.stderr[-3000:]
    assert "ERROR: " not in r.stderr and "runtime error" not in r.stderr, r.stderr


@pytest.mark.slow
def test_a_million_mutated_blobs_are_refused_under_asan(bare, aided):
    try:
        exe, fmu = bare("asan")
    except RuntimeError as exc:
        pytest.skip(f"ASan/UBSan not available with this compiler: {exc}")
    r = run_host(exe, fmu, _readings(aided), "fuzz", 1_000_000, timeout=7200)
    assert r.returncode == 0, r.stdout + r.stderr
    assert ", 0 accepted" in r.stdout, r.stdout


def test_thread_sanitizer_reports_nothing(bare, aided):
    try:
        exe, fmu = bare("tsan")
    except RuntimeError as exc:
        pytest.skip(f"TSan not available with this compiler: {exc}")
    r = run_host(exe, fmu, _readings(aided), "threads")
    if "FATAL: ThreadSanitizer" in r.stderr and "memory layout" in r.stderr:
        pytest.skip("TSan cannot run here (the kernel's address-space layout)")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "WARNING: ThreadSanitizer" not in r.stderr, r.stderr


def test_valgrind_finds_no_leak_with_unfreed_states(bare, aided):
    """freeInstance frees the FMU states the host never freed (issue 22 item 8)."""
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    exe, fmu = bare()
    r = run_host(exe, fmu, _readings(aided), "hostile",
                 prefix=("valgrind", "--leak-check=full", "--error-exitcode=3",
                         "--errors-for-leak-kinds=definite,indirect"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "definitely lost: 0 bytes" in r.stderr or "no leaks are possible" in r.stderr, \
        r.stderr[-2000:]


def test_scenarios_the_c_does_not_mirror_are_refused_by_name():
    """Calibration states, a gradient map, a sensor bias model: refused, the feature named."""
    import dataclasses
    from ggins.master.plan import native_aided_problem
    from ggins.master.scenario import load
    from ggins.nav.aiding import GradientMapAiding
    sc = load("aided_flight")
    assert native_aided_problem(sc) is None
    assert "calibration" in native_aided_problem(load("calibrated_flight"))
    mapped = dataclasses.replace(sc, aiding=dataclasses.replace(
        sc.aiding, gradient_map=GradientMapAiding(path="map.nc")))
    assert "gradient-map" in native_aided_problem(mapped)
    biased = dataclasses.replace(sc, aiding=dataclasses.replace(
        sc.aiding, baro=dataclasses.replace(sc.aiding.baro, bias_sigma=1.0, bias_tau=60.0)))
    assert "baro bias" in native_aided_problem(biased)
