"""The native GGNavigator FMUs, FMI 2.0 and FMI 3.0 in C (issue 9).

In layers: the interface is today's, generated from one table; a bare C host with no
Python in its process runs the 600 s flight, two instances bit-identical, on threads
too, and under ASan/UBSan and TSan; the FMI behaviour (errors, discards, FMU state)
through fmpy, FMI 2.0 and 3.0; the goldens and the Python navigator, bit for bit;
the importers (fmpy validate and simulate_fmu, libcosim, the container); the source
FMU alone; the build without a compiler. Every test that needs a C compiler skips,
saying so, when there is none.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.util import read_csv
from fmpy.validation import validate_fmu
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ggins import INPUT_NAMES, OUTPUT_NAMES
from ggins.build import cc as cbuild
from ggins.build import fmus as fmubuild
from ggins.fmi import artifacts
from ggins.build import docs as fmudocs
from ggins.fmi import artifacts, fmustate
from ggins.build import native as nativebuild
from ggins.fmi import artifacts
from ggins.fmi import variables
from ggins.fmi.fmiclient import FMIError
from ggins.fmi.fmustate import Field, counts
from ggins.nav.navigator import Navigator
from ggins.master.scenario import load
from test_fmu_lifecycle import (DISCARD, ERROR, OK, Host, flight, in_process_nav,  # noqa: F401
                                run_nav, truth)
# The navigator's FMU behaviour, as the Python FMU's tests state it, run again on the
# native FMI 2.0 FMU through this module's `nav` fixture.
from test_fmu_lifecycle import (  # noqa: F401
    test_fmu_navigator_is_bit_identical_to_in_process,
    test_navigator_state_rollback_is_bit_identical,
    test_non_finite_input_is_discarded_and_retry_continues_exactly,
    test_outputs_are_valid_in_initialisation_mode, test_step_rounding_by_the_host_is_absorbed,
    test_wrong_step_size_and_skipped_steps_are_discarded)
from test_fmu_state import _mutations

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "golden"
H = 0.01
NO_CC = "no C compiler (cc) on PATH: the native FMUs are not built, nothing to test"
#: A host process for the native FMU: no Python, no preloads (checked in run_host).
BARE_ENV = {"PATH": "/usr/bin:/bin", "LC_ALL": "C"}
SANITIZE = {"asan": ("-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                     "-fno-omit-frame-pointer", "-g"),
            "tsan": ("-fsanitize=thread", "-g")}
#: The documented fields of a native GGNavigator state (docs/fmu_state.md), in order.
NATIVE_SCHEMA = [Field("mode", "s", range(17)), Field("t0", "f", counts(1)),
                 Field("parameters", "f", counts(18), finite=False),
                 Field("inputs", "f", counts(18), finite=False), Field("k", "i", counts(1)),
                 Field("h", "f", counts(0, 1)), Field("x", "f", counts(0, 16)),
                 Field("lo", "f", counts(0, 16)), Field("hist", "f", counts(0, 96)),
                 Field("start", "f", range(0, 61, 12)), Field("report", "f", counts(16)),
                 Field("u", "f", counts(0, 12))]


# --------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def native(built_fmus):
    """{FMI version: path} of the native FMUs that ggins build wrote."""
    if cbuild.find_cc() is None:
        pytest.skip(NO_CC)
    paths = {fmi: built_fmus / rel for fmi, rel in nativebuild.NATIVE_FMUS.items()}
    for p in paths.values():
        assert p.is_file(), f"{p} was not built although there is a compiler"
    return paths


@pytest.fixture(scope="module")
def unzipped(native, tmp_path_factory):
    """{FMI version: folder} of the extracted native FMUs, removed afterwards."""
    root = tmp_path_factory.mktemp("native_unzipped")
    dirs = {fmi: Path(extract(str(p), str(root / f"fmi{fmi}"))) for fmi, p in native.items()}
    yield dirs
    shutil.rmtree(root, ignore_errors=True)


@pytest.fixture
def nav(native):
    """The native FMI 2.0 navigator through fmpy (the lifecycle tests' host), freed after."""
    h = Host(native[2], "nav")
    yield h
    h.close()


@pytest.fixture(scope="module")
def flight_600(tmp_path_factory):
    """The default flight at 100 Hz for 600 s from GGNavigator's default parameters:
    the Python navigator's run (fmudocs.ReferenceRun) and its readings as a CSV file in
    the format of GGNavigator_in.csv (%.17g: exact when read back)."""
    run = fmudocs.reference_run(fmubuild.navigator_defaults(), duration=600.0)
    path = tmp_path_factory.mktemp("flight600") / "readings.csv"
    np.savetxt(path, np.column_stack([run.t, run.readings]), fmt="%.17g", delimiter=",",
               header=",".join(f'"{n}"' for n in ("time", *INPUT_NAMES)), comments="")
    yield run, path
    shutil.rmtree(path.parent, ignore_errors=True)


def compile_fmu_library(sources: Path, fmi: int, output: Path, flags=()) -> Path:
    """The FMU's binary from its sources/ alone, with the units its description lists."""
    return cbuild.compile_shared([sources / u for u in nativebuild.compilation_units(fmi)],
                                 output, include_dirs=[sources],
                                 extra_flags=(*nativebuild.EXTRA_FLAGS, *flags))


@pytest.fixture(scope="module")
def bare_host(unzipped, tmp_path_factory):
    """(compile(flags) -> executable, FMU folder with a library built with the same
    flags): the bare host and the native FMI 2.0 FMU, plain or with sanitizers."""
    root = tmp_path_factory.mktemp("bare_host")
    made = {}

    def build(kind=None):
        if kind not in made:
            flags = SANITIZE.get(kind, ())
            fmu = root / f"fmu_{kind}"
            shutil.copytree(unzipped[2], fmu)
            if kind is not None:
                compile_fmu_library(fmu / "sources", 2, fmu / nativebuild.binary_path(2), flags)
            exe = cbuild.compile_program([HERE / "bare_host.c"], root / f"bare_host_{kind}",
                                         include_dirs=[fmu / "sources"],
                                         extra_flags=("-pthread", *flags))
            made[kind] = (exe, fmu)
        return made[kind]
    yield build
    shutil.rmtree(root, ignore_errors=True)


def run_host(exe, fmu, readings, mode, out=None, env=(), timeout=600):
    """Run the bare host with no Python in its process or environment."""
    environ = {**BARE_ENV, **dict(env)}
    assert not [k for k in environ if k.startswith("PYTHON") or k == "LD_PRELOAD"]
    cmd = [*map(str, exe if isinstance(exe, list) else [exe]), str(fmu), str(readings),
           mode] + ([str(out)] if out is not None else [])
    return subprocess.run(cmd, env=environ, capture_output=True, text=True, timeout=timeout)


def outputs_of(path: Path, n: int) -> np.ndarray:
    """The bare host's outputs file: n rows of (t, 19 outputs) float64."""
    return np.fromfile(path, dtype=np.float64).reshape(n, 1 + len(OUTPUT_NAMES))


# --------------------------------------------------------------------------- interface

def _variables(path):
    md = read_model_description(str(path))
    return md, [(v.name, v.valueReference, v.causality, v.variability, v.initial, v.unit,
                 v.start, v.description) for v in md.modelVariables]


def test_fmi2_interface_is_todays_python_navigator(built_fmus, native):
    """It swaps in without touching a connection: every variable's name, value
    reference, causality, variability, unit, start value and description."""
    py, py_vars = _variables(built_fmus / "GGNavigator.fmu")
    md, c_vars = _variables(native[2])
    strip = lambda vs: [v[:4] + v[5:] for v in vs]  # noqa: E731 - `initial` is written out
    assert strip(c_vars) == strip(py_vars)
    assert [u.name for u in md.unitDefinitions] == [u.name for u in py.unitDefinitions]
    assert md.defaultExperiment.stepSize == py.defaultExperiment.stepSize
    assert md.description == py.description
    assert [u.variable.name for u in md.outputs] == list(OUTPUT_NAMES)
    assert [u.variable.name for u in md.initialUnknowns] == list(OUTPUT_NAMES)
    cs = md.coSimulation
    assert not cs.needsExecutionTool and not cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert md.guid == nativebuild.instantiation_token(
        nativebuild.build_of({"ggnav_build.h": zipfile.ZipFile(native[2]).read(
            "sources/ggnav_build.h")}))


def test_fmi3_interface_is_the_same_variables_as_arrays(native):
    md = read_model_description(str(native[3]))
    by = {v.name: v for v in md.modelVariables}
    assert by["time"].causality == "independent"
    groups = {g.name: g for g in variables.NAVIGATOR.groups}
    assert [v.name for v in md.modelVariables][1:] == list(groups)
    assert [tuple(v.shape) for v in md.modelVariables][1:] == [g.shape for g in groups.values()]
    assert by["a"].shape == (6, 3) and by["a"].causality == "input"
    assert by["q0"].shape == (4,) and by["r"].shape == (3,)
    flat2 = {v.name: v for v in read_model_description(str(native[2])).modelVariables}
    for name, g in groups.items():
        v = by[name]
        assert (v.type, v.causality, v.variability, v.unit) == \
            ("Float64", g.causality, g.variability, g.unit)
        if g.causality == "parameter":    # the same start values, element by element
            starts = [float(x) for x in str(v.start).split()]
            assert starts == [float(flat2[e].start) for e in g.elements]
    assert md.coSimulation.canGetAndSetFMUstate and not md.coSimulation.needsExecutionTool


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_validate_is_clean(native, fmi):
    assert validate_fmu(str(native[fmi])) == []


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_fmu_carries_its_sources_and_lists_them(native, fmi):
    z = zipfile.ZipFile(native[fmi])
    names = set(z.namelist())
    units = nativebuild.compilation_units(fmi)
    if fmi == 2:
        root = ET.fromstring(z.read("modelDescription.xml"))
        listed = [f.get("name") for f in root.iter("File")]
    else:
        listed = [f.get("name") for f in
                  ET.fromstring(z.read("sources/buildDescription.xml")).iter("SourceFile")]
    assert listed == units
    assert {f"sources/{u}" for u in units} <= names
    assert nativebuild.binary_path(fmi) in names
    assert {"documentation/index.html", "documentation/errors.png"} <= names
    assert "documentation/externalDependencies.txt" not in names       # it needs nothing


def test_python_fmus_follow_the_variable_table(built_fmus):
    for model in variables.MODELS.values():
        md = read_model_description(str(built_fmus / f"{model.identifier}.fmu"))
        got = [(v.name, v.valueReference, v.causality, v.unit, v.description)
               for v in md.modelVariables]
        want = [(s.name, s.vr, s.causality, s.unit, s.description)
                for s in model.scalars(fmubuild.navigator_defaults())]
        # GGTruth's aiding variables (ggins.fmi.aidingslave) come after the table's, which keep
        # their value references; they are not in the table yet.
        assert got[:len(want)] == want, model.identifier
        assert model.identifier == "GGTruth" or len(got) == len(want)


def test_readme_variable_tables_are_generated_from_the_table():
    readme = (HERE.parent / "README.md").read_text(encoding="utf-8")
    assert "<!-- variables GGNavigator -->" in readme
    assert variables.update_readme(readme) == readme, \
        "regenerate with: python -m ggins.fmi.variables README.md"


# ------------------------------------------------------------- documentation, reference files

def test_every_fmu_carries_its_documentation(built_fmus, native):
    for path, kind in [(built_fmus / "GGNavigator.fmu", "python"),
                       (built_fmus / "GGTruth.fmu", "python"), (native[2], "native"),
                       (native[3], "native")]:
        z = zipfile.ZipFile(path)
        page = z.read("documentation/index.html").decode()
        for words in ("Semantics", "Failure behaviour", "errors.png", "Variables", "the paper"):
            assert words in page, (path, words)
        assert z.read("documentation/errors.png")[:8] == b"\x89PNG\r\n\x1a\n"
        if kind == "python":
            deps = z.read("documentation/externalDependencies.txt").decode()
            for words in ("3.11", "numpy", "LD_PRELOAD", "PYTHONHOME", "PYTHONPATH",
                          "free every instance", "#202"):
                assert words in deps, (path, words)
    assert "exitInitializationMode</code> returns Error" in \
        zipfile.ZipFile(native[2]).read("documentation/index.html").decode()


@pytest.mark.parametrize("fmi", [2, 3])
def test_reference_files_follow_the_cross_check_rules(native, fmi):
    folder = native[fmi].parent
    md = read_model_description(str(native[fmi]))
    names = {v.name for v in md.modelVariables}
    for name in ("GGNavigator_in.csv", "GGNavigator_ref.csv"):
        path = folder / name
        assert path.stat().st_size <= fmudocs.MAX_CSV_BYTES
        header = [h.strip('"') for h in path.read_text().splitlines()[0].split(",")]
        assert header[0] == "time" and set(header[1:]) <= names, header
    opt = dict(line.split(", ") for line in (folder / "GGNavigator_ref.opt").read_text()
               .splitlines())
    assert float(opt["StepSize"]) == H and float(opt["StopTime"]) == fmudocs.REFERENCE_DURATION
    assert {"StartTime", "RelTol"} <= set(opt)


def _navigator_fmus(built_fmus):
    """{kind: path} of every navigator FMU built beside its reference files."""
    fmus = {"python": built_fmus / "GGNavigator.fmu"}
    if cbuild.find_cc() is not None:
        fmus.update({f"native-fmi{fmi}": built_fmus / rel
                     for fmi, rel in nativebuild.NATIVE_FMUS.items()})
    return fmus


@pytest.mark.parametrize("kind", ["python", "native-fmi2", "native-fmi3"])
def test_fmpys_defaults_with_the_input_file_reproduce_the_reference(built_fmus, kind):
    """``fmpy simulate GGNavigator.fmu --input-file GGNavigator_in.csv`` and nothing
    else: the DefaultExperiment is the reference run's, so the result is _ref.csv."""
    fmu = _navigator_fmus(built_fmus).get(kind)
    if fmu is None:
        pytest.skip(NO_CC)
    inputs = read_csv(fmu.parent / "GGNavigator_in.csv")
    ref = read_csv(fmu.parent / "GGNavigator_ref.csv")
    opt = dict(line.split(", ") for line in (fmu.parent / "GGNavigator_ref.opt")
               .read_text().splitlines())
    ex = read_model_description(str(fmu)).defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize)) == \
        (float(opt["StartTime"]), float(opt["StopTime"]), float(opt["StepSize"]))
    res = simulate_fmu(str(fmu), input=inputs, output=list(ref.dtype.names[1:]))
    assert len(res) == len(ref) and res["time"][-1] == ref["time"][-1]
    for name in ref.dtype.names[1:]:          # bit for bit: the reference is Python's
        assert np.array_equal(res[name], ref[name]), name


@pytest.mark.parametrize("kind", ["python", "native-fmi2", "native-fmi3"])
def test_the_reference_files_pass_fmpys_cross_check_validator(built_fmus, tmp_path, kind):
    """fmpy.cross_check.validate_vendor_repo.validate_test_fmu on the vendor-repository
    layout fmus/<FMI version>/cs/<platform>/<tool>/<version>/<model>/ finds no problem."""
    from fmpy import platform
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    import ggins
    fmu = _navigator_fmus(built_fmus).get(kind)
    if fmu is None:
        pytest.skip(NO_CC)
    version = read_model_description(str(fmu)).fmiVersion
    folder = tmp_path / "fmus" / version / "cs" / platform / "ggins" / ggins.__version__ / \
        "GGNavigator"
    folder.mkdir(parents=True)
    for name in ("GGNavigator.fmu", "GGNavigator_in.csv", "GGNavigator_ref.csv",
                 "GGNavigator_ref.opt"):
        shutil.copyfile(fmu.parent / name, folder / name)
    assert "np.float64" not in (folder / "GGNavigator_ref.opt").read_text()
    assert validate_test_fmu(str(folder)) == []


# --------------------------------------------------------------------------- bare C host

def test_bare_host_runs_600_s_with_no_python_and_two_identical_instances(bare_host,
                                                                          flight_600, tmp_path):
    exe, fmu = bare_host()
    run, readings = flight_600
    out = tmp_path / "outputs.f64"
    r = run_host(exe, fmu, readings, "run", out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "bare_host: ok" in r.stdout and not r.stderr, r.stderr
    got = outputs_of(out, len(run.t))
    assert np.array_equal(got[:, 0], run.t)
    # Every output at every one of the 60001 points equals the Python navigator's, so
    # the errors against the truth are the same numbers.
    assert np.array_equal(got[:, 1:], run.outputs)
    err = np.linalg.norm(got[:, 1:4] - run.truth[:, 0:3], axis=1)
    assert err.max() == np.linalg.norm(run.outputs[:, 0:3] - run.truth[:, 0:3], axis=1).max()
    assert err[6:].max() < 1e-5                                   # metres: it navigates


def test_bare_host_threads_are_bit_identical_to_one_after_the_other(bare_host, flight_600):
    exe, fmu = bare_host()
    r = run_host(exe, fmu, flight_600[1], "threads")
    assert r.returncode == 0 and "bit-identical to the sequential runs: yes" in r.stdout, \
        r.stdout + r.stderr


def test_bare_host_exercises_the_failure_paths(bare_host, native):
    exe, fmu = bare_host()
    r = run_host(exe, fmu, native[2].parent / "GGNavigator_in.csv", "exercise")
    assert r.returncode == 0 and "0 failure(s)" in r.stdout, r.stdout + r.stderr


def test_sanitizers_report_nothing(bare_host, native, tmp_path):
    """ASan, UBSan and LeakSanitizer over a NaN input, rollbacks, refused blobs, a reset,
    an invalid parameter and calls out of order; every byte freed (the host dlcloses)."""
    exe, fmu = bare_host("asan")
    readings = native[2].parent / "GGNavigator_in.csv"
    env = {"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1"}
    for mode in ("exercise", "run", "threads"):
        r = run_host(exe, fmu, readings, mode, tmp_path / "o.f64" if mode == "run" else None,
                     env)
        assert r.returncode == 0, (mode, r.stdout, r.stderr[-3000:])
        assert "Sanitizer" not in r.stderr and "runtime error" not in r.stderr, r.stderr


def test_thread_sanitizer_reports_nothing(bare_host, native):
    exe, fmu = bare_host("tsan")
    r = run_host(exe, fmu, native[2].parent / "GGNavigator_in.csv", "threads",
                 env={"TSAN_OPTIONS": "halt_on_error=1"})
    assert r.returncode == 0 and "ThreadSanitizer" not in r.stderr, r.stderr[-3000:]
    assert "bit-identical to the sequential runs: yes" in r.stdout


def test_bare_host_survives_any_serialized_state(bare_host, native, tmp_path):
    """Random, truncated, flipped, re-versioned and huge-count blobs, in a C host under
    ASan and UBSan: every one refused with the instance unchanged, or a valid state."""
    from test_fmu_state import _flip, _huge_count
    exe, fmu = bare_host("asan")
    good = [_blob_after(native[2], k) for k in (0, 3, 8)]
    rng = np.random.default_rng(9)
    invalid = [rng.bytes(int(n)) for n in rng.integers(0, 400, 60)]      # must be refused
    maybe = list(good)                       # the unmutated blobs, then flips of them
    for g in good:
        invalid += [g[:int(i)] for i in rng.integers(0, len(g), 60)]
        invalid += [g[:8] + struct.pack("=I", v) + g[12:] for v in (0, 1, 3, 2**32 - 1)]
        invalid += [_huge_count(g, int(i), n) for i in range(4) for n in (2**32 - 1, 2**31)]
        invalid.append(g + b"\0")
        maybe += [_flip(g, int(i), int(b)) for i, b in zip(rng.integers(0, len(g), 200),
                                                            rng.integers(1, 256, 200))]
    for name, corpus, lo, hi in (("invalid", invalid, 0, 0), ("mutated", maybe, len(good),
                                                              len(maybe))):
        path = tmp_path / f"{name}.bin"
        path.write_bytes(b"".join(struct.pack("=I", len(b)) + b for b in corpus))
        r = run_host(exe, fmu, native[2].parent / "GGNavigator_in.csv", "blobs", path,
                     {"ASAN_OPTIONS": "detect_leaks=1"})
        assert r.returncode == 0 and "Sanitizer" not in r.stderr, r.stdout + r.stderr[-3000:]
        accepted = int(r.stdout.split("blobs: ")[1].split(" accepted")[0])
        assert accepted == lo, (name, r.stdout)      # only the unmutated blobs


def test_the_crash_sequences_of_the_python_wrapper_give_the_documented_status(bare_host,
                                                                              native):
    """Issue 22, items 1-3 and 8, on the native FMU in a bare C host, plain and under
    ASan, UBSan and LeakSanitizer: a state freed twice, serialize buffers of the wrong
    size, NULL pointers, and states the host never frees."""
    readings = native[2].parent / "GGNavigator_in.csv"
    for kind, env in ((None, {}), ("asan", {"ASAN_OPTIONS": "detect_leaks=1"})):
        exe, fmu = bare_host(kind)
        r = run_host(exe, fmu, readings, "hostile", env=env)
        assert r.returncode == 0 and "bare_host: ok" in r.stdout, r.stdout + r.stderr[-3000:]
        assert "Sanitizer" not in r.stderr and "runtime error" not in r.stderr, r.stderr


def test_the_crash_sequences_through_the_fmi3_calls_under_asan(unzipped, tmp_path):
    """The same sequences in the bare FMI 3.0 host (tests/bare_host3.c, mode hostile),
    the FMU's library and the host under ASan, UBSan and LeakSanitizer."""
    fmu = tmp_path / "fmu3"
    shutil.copytree(unzipped[3], fmu)
    compile_fmu_library(fmu / "sources", 3, fmu / nativebuild.binary_path(3),
                        SANITIZE["asan"])
    exe = cbuild.compile_program([HERE / "bare_host3.c"], tmp_path / "host3",
                                 include_dirs=[fmu / "sources"], extra_flags=SANITIZE["asan"])
    r = subprocess.run([str(exe), str(fmu), "hostile"], env={**BARE_ENV,
                       "ASAN_OPTIONS": "detect_leaks=1"}, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0 and "bare_host3: ok" in r.stdout, r.stdout + r.stderr[-3000:]
    assert "Sanitizer" not in r.stderr and "runtime error" not in r.stderr, r.stderr


@pytest.mark.parametrize("fmi", [2, 3])
def test_state_functions_refuse_null_pointers_and_wrong_sizes(native, fmi):
    """Issue 22, items 1-3, through the raw FMI functions of both native FMUs (ctypes):
    the documented status, a message, never a crash."""
    import ctypes as C
    h = Host(native[fmi], f"raw{fmi}")
    try:
        h.init()
        dll, c = h.fmu.dll, h.fmu.component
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
        byte = C.c_char if fmi == 2 else C.c_ubyte             # fmi2Byte, fmi3Byte
        buf, small = (byte * (n.value + 4096))(), (byte * 16)()
        log = len(h.log)
        for size, into in ((n.value + 4096, buf), (256 << 20, small), (16, small)):  # 2
            assert ser(c, s, into, size) == ERROR
        assert bytes(small) == b"\0" * 16
        assert any("the state needs" in m for _, m in h.log[log:])
        assert ser(c, s, buf, n.value) == OK
        log = len(h.log)
        assert get(c, None) == ERROR and free(c, None) == ERROR                # 3: NULLs
        assert size_of(c, s, None) == ERROR and deser(c, buf, n, None) == ERROR
        assert set_(c, None) == ERROR and size_of(c, None, C.byref(n)) == ERROR
        v, vr = (C.c_double * 1)(), (C.c_uint32 * 1)(h.vr["L"] if fmi == 2 else 1)
        if fmi == 2:
            assert dll.fmi2GetReal(None, vr, 1, v) == ERROR
            assert dll.fmi2SetReal(c, vr, 1, None) == ERROR
        else:
            assert dll.fmi3GetFloat64(None, vr, 1, v, 1) == ERROR
            assert dll.fmi3SetFloat64(c, vr, 1, None, 1) == ERROR
        assert len([m for st, m in h.log[log:] if st == ERROR]) >= 5
        assert set_(c, s) == OK and free(c, C.byref(s)) == OK    # still a working instance
        h.set(INPUT_NAMES, [0.0] * 18)
        assert h.step(0.0) == OK
    finally:
        h.close()


def test_valgrind_finds_no_leak_with_unfreed_states(bare_host, native):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    exe, fmu = bare_host()
    r = run_host(["valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
                  "--error-exitcode=9", str(exe)], fmu, native[2].parent / "GGNavigator_in.csv",
                 "hostile")
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    assert "definitely lost: 0 bytes" in r.stderr or "no leaks are possible" in r.stderr, \
        r.stderr[-3000:]


def test_random_hostile_api_sequences_return_statuses_under_asan(bare_host, native):
    """750 sequences of 60 calls in any order with hostile values (NaN, huge, wrong times
    and steps, states of the sequence, serialized and corrupted), in the one bare host
    every native model shares: a status every time, no sanitizer report, every
    instance freed with the states it holds."""
    exe, fmu = bare_host("asan")
    r = run_host(exe, fmu, native[2].parent / "GGNavigator_in.csv", "sequences", 750,
                 {"ASAN_OPTIONS": "detect_leaks=1"})
    assert r.returncode == 0 and "Sanitizer" not in r.stderr, r.stdout + r.stderr[-3000:]
    assert "750 of 60 calls" in r.stdout and ", 0 bad statuses" in r.stdout, r.stdout


def _fuzz(bare_host, native, kind, n):
    exe, fmu = bare_host(kind)
    r = run_host(exe, fmu, native[2].parent / "GGNavigator_in.csv", "fuzz", n,
                 {"ASAN_OPTIONS": "detect_leaks=1"} if kind else {}, timeout=7200)
    assert r.returncode == 0 and "Sanitizer" not in r.stderr, r.stdout + r.stderr[-3000:]
    mutations, accepted = r.stdout.split("fuzz: ")[1].split(" accepted")[0].split(
        " mutations, ")
    assert int(mutations) > 0.99 * n and int(accepted) == 0, r.stdout


def test_no_mutated_blob_is_accepted_fast(bare_host, native):
    _fuzz(bare_host, native, None, 20_000)


@pytest.mark.slow
def test_no_mutated_blob_is_accepted_in_a_million_under_asan(bare_host, native):
    _fuzz(bare_host, native, "asan", 1_000_000)


# --------------------------------------------------- FMI through the FMI client, both

def _params(fmi, init):
    """Navigator(**init) arguments as parameters of the FMI ``fmi`` FMU."""
    groups = dict(zip(("L", "omega_e", "r0", "v0", "g0", "w0", "q0"), init.values()))
    if fmi == 3:
        return groups
    return {e: float(v) for name, value in groups.items()
            for e, v in zip(variables.NAVIGATOR.group(name).elements, np.ravel(value))}


def _drive(host, readings, h, k0=0, t0=0.0):
    out = [host.get()]
    for k, a in enumerate(readings, start=k0):
        host.set(INPUT_NAMES, list(a))
        assert host.step(t0 + k * h, h) == OK, host.messages(DISCARD)
        out.append(host.get())
    return out


def _golden(name):
    return json.loads((GOLDEN / name).read_text())


def _unhex(values):
    return [float.fromhex(v) for v in values]


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmus_reproduce_the_golden_600_s_run(native, fmi):
    g = _golden("flight_600s.json")
    init = {k: (float.fromhex(v) if isinstance(v, str) else _unhex(v))
            for k, v in g["init"].items()}
    readings = np.fromfile(GOLDEN / g["readings_file"], "<f8").reshape(g["steps"], 18)
    host = Host(native[fmi])
    try:
        host.init(**_params(fmi, init))
        out = _drive(host, readings, float.fromhex(g["h"]))
    finally:
        host.close()
    assert hashlib.sha256(np.asarray(out, "<f8").tobytes()).hexdigest() == g["sha256"]


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("scenario", ["flight", "tumbling"])
def test_fmus_reproduce_the_golden_start_up(native, fmi, scenario):
    g = _golden("startup.json")[scenario]
    init = {k: (float.fromhex(v) if isinstance(v, str) else _unhex(v))
            for k, v in g["init"].items()}
    host = Host(native[fmi])
    try:
        host.init(**_params(fmi, init))
        out = _drive(host, [_unhex(s["readings"]) for s in g["steps"][1:]],
                     float.fromhex(g["h"]))
    finally:
        host.close()
    assert out == [_unhex(s["outputs"]) for s in g["steps"]]


def test_tumbling_body_120_s_through_the_fmu_equals_the_python_navigator(native):
    from ggins.nav.roundtrip import navigate
    sc = load("tumbling")
    trip = navigate(sc.truth(H), 120.0)
    s0 = trip.states[0]
    init = {"L": sc.gradiometer.L, "omega_e": sc.omega_e, "r0": s0[0:3], "v0": s0[3:6],
            "g0": s0[6:9], "w0": s0[9:12], "q0": s0[12:16]}
    readings, _ = sc.truth(H).sample(np.arange(len(trip.states) - 1) * H)
    host = Host(native[2], "tumbling")
    try:
        host.init(**_params(2, init))
        out = np.array(_drive(host, readings, H))
    finally:
        host.close()
    assert np.array_equal(out, trip.outputs)          # every output, bit for bit


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("params, words", [
    ({"L": 0.0}, ["baseline L must be positive"]), ({"L": -0.1}, ["L"]),
    ({"q0_w": 2.0}, ["unit quaternion"]), ({"r0_x": math.nan}, ["not finite: r0_x = nan"]),
    ({"v0_y": math.inf}, ["v0_y = inf"]), ({"omega_e": math.nan}, ["omega_e = nan"]),
    # issue 22, item 9: finite, but no step could be (docs/fmu_state.md, the ranges)
    ({"L": 1e-300}, ["parameter L = 1e-300 m is outside [1e-06, 1e+03] m"]),
    ({"omega_e": 1e308}, ["parameter omega_e = 1e+308 rad/s"]), ({"v0_x": 1e308}, ["|v0|"]),
    ({"g0_y": 1e308}, ["|g0|"]), ({"w0_z": 1e308}, ["|w0|"]),
    ({"r0_x": 1e8}, ["|r0| = "]), ({"r0_x": 1.0}, ["|r0| = "]),
])
def test_invalid_parameters_make_exit_initialization_return_error(native, fmi, params, words):
    host = Host(native[fmi])
    try:
        if fmi == 3:          # the same scalar, in its array
            (name, value), = params.items()
            g = next(g for g in variables.NAVIGATOR.groups if name in g.elements)
            array = [float(fmubuild.navigator_defaults()[e]) for e in g.elements]
            array[g.elements.index(name)] = value
            params = {g.name: array}
        with pytest.raises(FMIError) as exc:
            host.init(**params)
        assert exc.value.status == ERROR
        msg = [m for m in host.messages(ERROR) if "ExitInitializationMode" in m]
        assert msg and all(w in msg[0] for w in words), host.log
        assert host.step(0.0) == ERROR                  # not running
        host.fmu.reset()                                # then it starts again
        host.init()
        host.set(INPUT_NAMES, [0.0] * 18)
        assert host.step(0.0) == OK
    finally:
        host.close()


def test_calls_out_of_order_are_errors_with_a_message(native):
    h = Host(native[2], "order")
    f = h.fmu
    try:
        calls = [("doStep before initialisation", lambda: f.doStep(0.0, H)),
                 ("getReal before initialisation", lambda: f.getReal([h.vr["r_x"]])),
                 ("exit before enter", lambda: f.exitInitializationMode()),
                 ("terminate before initialisation", lambda: f.terminate())]
        for what, call in calls:
            n = len(h.log)
            with pytest.raises(FMICallException) as exc:
                call()
            assert exc.value.status == ERROR, what
            assert any("not allowed in state instantiated" in m for _, m in h.log[n:]), what
        h.init()
        for what, call, words in [
                ("an output set", lambda: f.setReal([h.vr["r_x"]], [1.0]), "output r_x"),
                ("a parameter after initialisation", lambda: f.setReal([h.vr["L"]], [0.2]),
                 "parameter L cannot be set after initialization"),
                ("an unknown reference", lambda: f.getReal([10_000]), "value reference 10000"),
                ("an Integer", lambda: f.getInteger([0]), "no Integer variables"),
                ("initialise twice", lambda: f.enterInitializationMode(), "not allowed")]:
            n = len(h.log)
            with pytest.raises(FMICallException) as exc:
                call()
            assert exc.value.status == ERROR, what
            assert any(words in m for _, m in h.log[n:]), (what, h.log[n:])
        assert f.getReal([h.vr["L"]]) == [0.1]          # nothing was set
        h.set(INPUT_NAMES, [0.0] * 18)
        assert h.step(0.0) == OK
    finally:
        h.close()


# --------------------------------------------------------------------------- FMU state

def _build_id(fmu_path):
    text = zipfile.ZipFile(fmu_path).read("sources/ggnav_build.h").decode()
    return nativebuild.build_of({"ggnav_build.h": text.encode()})


def _blob_after(fmu_path, k, fmi_host=None):
    """A serialized state of the native FMI 2.0 FMU after k steps of the flight (k = 0:
    initialised, no step)."""
    readings = fmudocs.reference_run(fmubuild.navigator_defaults(), duration=0.2).readings
    h = fmi_host or Host(fmu_path, f"blob{k}")
    try:
        h.init()
        _drive(h, readings[:k], H)
        state = h.fmu.getFMUstate()
        blob = bytes(h.fmu.serializeFMUstate(state))
        h.fmu.freeFMUstate(state)
        return blob
    finally:
        if fmi_host is None:
            h.close()


def test_a_native_state_holds_the_documented_fields(native):
    build = _build_id(native[2])
    for k in (0, 3, 8):
        f = fmustate.decode(_blob_after(native[2], k), "GGNavigator", build, NATIVE_SCHEMA)
        assert f["mode"] == "initialised" and f["k"] == (k,)
        assert len(f["h"]) == (k >= 1) and len(f["u"]) == 12 * (k >= 1)
        assert len(f["x"]) == len(f["lo"]) == 16 * (k >= 6) and len(f["hist"]) == 96 * (k >= 6)
        assert len(f["start"]) == 12 * k * (k < 6)
        assert list(f["parameters"]) == [fmubuild.navigator_defaults()[n] for n in
                                         variables.NAVIGATOR.names("parameter")]


@pytest.mark.parametrize("t0", [0.0, 5.0])
@pytest.mark.parametrize("fmi", [2, 3])
def test_a_serialized_state_continues_bit_for_bit_in_a_fresh_instance(native, fmi, t0):
    """Also from an instance started at t0 = 5 s: the fresh one, never set up, takes
    the start time from the state and accepts doStep(5 + k·h)."""
    readings = fmudocs.reference_run(fmubuild.navigator_defaults(), duration=0.3).readings
    a, b = Host(native[fmi], "a"), Host(native[fmi], "b")
    try:
        a.init(start=t0)
        _drive(a, readings[:9], H, t0=t0)
        state = a.fmu.getFMUstate() if fmi == 2 else a.fmu.getFMUState()
        blob = bytes(a.fmu.serializeFMUstate(state) if fmi == 2 else
                     a.fmu.serializeFMUState(state))
        (a.fmu.freeFMUstate if fmi == 2 else a.fmu.freeFMUState)(state)
        ahead = _drive(a, readings[9:20], H, 9, t0)
        restored = (b.fmu.deSerializeFMUstate if fmi == 2 else b.fmu.deserializeFMUState)(blob)
        (b.fmu.setFMUstate if fmi == 2 else b.fmu.setFMUState)(restored)   # b: instantiated
        (b.fmu.freeFMUstate if fmi == 2 else b.fmu.freeFMUState)(restored)
        assert _drive(b, readings[9:20], H, 9, t0) == ahead
    finally:
        a.close()
        b.close()


def test_refused_states_say_why_and_change_nothing(built_fmus, native):
    build = _build_id(native[2])
    good = _blob_after(native[2], 8)
    f = fmustate.decode(good, "GGNavigator", build, NATIVE_SCHEMA)

    def edited(**changes):
        fields = [(s.name, s.kind, changes.get(s.name, f[s.name])) for s in NATIVE_SCHEMA]
        return fmustate.encode("GGNavigator", build, fields)

    v = len(fmustate.MAGIC)
    py_nav = Host(built_fmus / "GGNavigator.fmu", "python")
    try:
        py_nav.init()
        state = py_nav.fmu.getFMUstate()
        python_blob = bytes(py_nav.fmu.serializeFMUstate(state))
        py_nav.fmu.freeFMUstate(state)
    finally:
        py_nav.close()
    body, seal = good[:-fmustate.DIGEST_SIZE], fmustate.seal   # forged: a valid checksum
    cases = {
        "SHA-256 checksum does not match": good[:100] + bytes([good[100] ^ 1]) + good[101:],
        "shorter than its SHA-256 checksum": good[:31],
        "no GGINSFMU magic": seal(b"X" + body[1:]),
        "format version 3": seal(body[:v] + struct.pack("=I", 3) + body[v + 4:]),
        "other byte order": seal(body[:v + 4] + struct.pack("=I", 0x04030201) + body[v + 8:]),
        'of model "GGTruth"': fmustate.encode("GGTruth", build, []),
        "of build": python_blob,                              # the Python FMU's blob
        "truncated": seal(body[:-3]),
        "bytes follow the last field": seal(body + b"\0"),
        '"x" has the wrong number': edited(x=f["x"][:15]),
        '"report" holds a non-finite': edited(report=(math.nan,) + f["report"][1:]),
        "step h must be positive": edited(h=(-0.01,)),
        "k is out of range": edited(k=(-1,)),
        "unknown mode": edited(mode="refused"),
        "parameters are invalid": edited(parameters=(-0.1,) + f["parameters"][1:]),
        "parameter |r0| = 0 m is outside": edited(parameters=f["parameters"][:2] + (0.0,) * 3
                                                  + f["parameters"][5:]),
        "declares more data than follows": seal(body.replace(
            b"\x04hist" + b"f" + struct.pack("=I", 96), b"\x04hist" + b"f" + struct.pack("=I", 2**31))),
        # issue 22, item 6: r_x + 1000 km in the report, and a history that is not its own
        "report is not what its own samples": edited(report=f["report"][:7]
                                                     + (f["report"][7] + 1e6,) + f["report"][8:]),
        "report is not what": edited(hist=(f["hist"][0] * 2,) + f["hist"][1:]),
        "a navigator report in a state before initialization": edited(
            mode="initialising", k=(0,), h=(), x=(), lo=(), hist=(), start=(), u=()),
    }
    assert edited() == good            # the C digest is hashlib's SHA-256 (an independent path)
    h = Host(native[2], "refusals")
    try:
        h.init()
        before = h.get()
        for why, blob in cases.items():
            n = len(h.log)
            with pytest.raises(FMICallException) as exc:
                h.fmu.deSerializeFMUstate(blob)
            assert exc.value.status == ERROR, why
            msg = [m for _, m in h.log[n:]]
            assert msg and "refused" in msg[0] and why in msg[0], (why, msg)
            assert h.get() == before
        h.set(INPUT_NAMES, [0.0] * 18)
        assert h.step(0.0) == OK
    finally:
        h.close()


def test_the_fmi2_and_fmi3_fmus_refuse_each_others_states(native):
    blob2 = _blob_after(native[2], 3)
    h = Host(native[3], "fmi3")
    try:
        h.init()
        with pytest.raises(FMICallException):
            h.fmu.deserializeFMUState(blob2)
        assert any("build" in m and "refused" in m for m in h.messages(ERROR))
    finally:
        h.close()


@pytest.fixture(scope="module")
def good_native_blobs(native):
    return [_blob_after(native[2], k) for k in (0, 3, 8, 8)]


@pytest.fixture(scope="module")
def fuzz_host(native):
    """A native FMI 2.0 instance after 8 steps, and its state then (freed afterwards)."""
    h = Host(native[2], "fuzz")
    h.init()
    _drive(h, fmudocs.reference_run(fmubuild.navigator_defaults(), duration=0.1).readings[:8], H)
    start = h.fmu.getFMUstate()
    yield h, start
    h.fmu.freeFMUstate(start)
    h.close()


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_only_an_unmutated_blob_is_accepted(native, fuzz_host, good_native_blobs,
                                                        data):
    """Random bytes, valid blobs truncated, flipped, re-versioned, of another model,
    with huge counts (the Python FMUs' fuzz strategy): only an unmutated blob is
    accepted."""
    blob = data.draw(_mutations(good_native_blobs))
    h, start = fuzz_host
    h.fmu.setFMUstate(start)
    before = h.get()
    n = len(h.log)
    try:
        state = h.fmu.deSerializeFMUstate(blob)
    except FMICallException as exc:
        assert exc.status == ERROR
        assert [m for _, m in h.log[n:] if "refused" in m and "nothing was changed" in m]
        assert h.get() == before
        return
    h.fmu.freeFMUstate(state)
    assert blob in good_native_blobs, "a mutated blob was accepted"


# --------------------------------------------------------------------------- systems, runs

@pytest.fixture(scope="module")
def system_dir(built_fmus, native, tmp_path_factory):
    """The built FMUs, native ones included, with the system files written beside them."""
    from ggins.build import systems
    d = tmp_path_factory.mktemp("native_system")
    for name in ("GGTruth.fmu", "GGNavigator.fmu"):
        shutil.copy(built_fmus / name, d / name)
    shutil.copytree(built_fmus / "native", d / "native")
    systems.write_systems(d)
    yield d
    shutil.rmtree(d, ignore_errors=True)


def test_systems_use_the_native_navigator_and_say_what_needs_python(system_dir):
    from fmpy.ssp.ssd import read_ssd
    ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    osp = ET.parse(system_dir / "OspSystemStructure.xml").getroot()
    sims = {s.get("name"): s.get("source") for s in osp.findall("o:Simulators/o:Simulator", ns)}
    assert sims == {"truth": "GGTruth.fmu", "nav": "native/fmi2/GGNavigator.fmu"}
    read_ssd(str(system_dir / "GGSystem.ssp"), validate=True)
    with zipfile.ZipFile(system_dir / "GGSystem.ssp") as z:
        inner = z.read("resources/GGNavigator.fmu")
    assert inner == (system_dir / "native/fmi2/GGNavigator.fmu").read_bytes()
    container = system_dir / "GGSystem.fmu"
    with zipfile.ZipFile(container) as z:
        names = z.namelist()
        deps = z.read("documentation/externalDependencies.txt").decode()
    assert "Container.zip" not in names and "documentation/index.html" in names
    md = read_model_description(str(container))
    assert md.coSimulation.needsExecutionTool
    for text in (md.description, deps):
        assert "for GGTruth" in text and "navigator inside is the native one" in text
    assert validate_fmu(str(container)) == []


def _master(fmu_dir, navigator, duration=10.0):
    """The project master on the default scenario: nav outputs (n, 19), truth (n, 19)."""
    from ggins.master import cosim
    from ggins.master import scenario
    from ggins.master.results import read_results
    sc = scenario.load().with_run(duration=duration, step=H, record_interval=H)
    run = cosim.run(sc, fmu_dir / f"master_{navigator}", mode="fmu", fmu_dir=fmu_dir,
                    navigator=navigator, progress=False)
    assert run.complete
    res = read_results(run.results_path)
    assert res.info["settings"]["navigator"] == (
        "native/fmi2/GGNavigator.fmu" if navigator == "native" else "GGNavigator.fmu")
    return (np.column_stack([res[f"nav_{n}"] for n in OUTPUT_NAMES]),
            np.column_stack([res[f"truth_{n}"] for n in OUTPUT_NAMES]))


def test_ggins_run_gives_the_same_results_with_either_navigator(system_dir):
    """The C repeats the Python's arithmetic, so the whole co-simulation is bit-identical."""
    native_nav, truth_a = _master(system_dir, "native")
    python_nav, truth_b = _master(system_dir, "python")
    assert np.array_equal(truth_a, truth_b)
    assert np.array_equal(native_nav, python_nav)
    assert np.linalg.norm(native_nav[:, :3] - truth_a[:, :3], axis=1).max() < 1e-4   # metres


def test_libcosim_runs_the_osp_system_with_the_native_navigator(system_dir, libcosim_execution):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.WARNING)
    n = 1000
    ex = libcosim_execution(CosimExecution.from_osp_config_file, str(system_dir))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.simulate_until(int(round(n * H * 1e9)))
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx["nav"])}
    got = obs.last_real_values(idx["nav"], [refs[name] for name in OUTPUT_NAMES])
    nav, truth = _master(system_dir, "native", n * H)
    assert np.array_equal(got, nav[-1])              # libcosim steps as the master does
    assert np.linalg.norm(np.array(got[:3]) - truth[-1, :3]) < 1e-4


def test_the_container_runs_with_the_native_navigator(system_dir):
    res = simulate_fmu(str(system_dir / "GGSystem.fmu"), stop_time=2.0, output_interval=H,
                       output=[f"nav.{n}" for n in ("r_x", "r_y", "r_z")]
                       + [f"truth.{n}" for n in ("r_x", "r_y", "r_z")])
    err = np.sqrt(sum((res[f"nav.{a}"] - res[f"truth.{a}"]) ** 2 for a in ("r_x", "r_y", "r_z")))
    assert err.max() < 1e-4


# --------------------------------------------------------------------------- the build

@pytest.mark.parametrize("fmi", [2, 3])
def test_the_source_fmu_compiles_alone_with_the_same_results(native, tmp_path, fmi):
    """sources/ alone, compiled into a fresh library, gives the shipped FMU's results."""
    fresh = tmp_path / "fmu"
    with zipfile.ZipFile(native[fmi]) as z:
        members = [m for m in z.namelist() if not m.startswith("binaries/")]
        z.extractall(fresh, members)
    binary = fresh / nativebuild.binary_path(fmi)
    binary.parent.mkdir(parents=True)
    if fmi == 2:
        units = [f.get("name") for f in ET.parse(fresh / "modelDescription.xml").iter("File")]
    else:
        units = [f.get("name") for f in
                 ET.parse(fresh / "sources/buildDescription.xml").iter("SourceFile")]
    cbuild.compile_shared([fresh / "sources" / u for u in units], binary,
                          include_dirs=[fresh / "sources"])
    run = fmudocs.reference_run(fmubuild.navigator_defaults(), duration=2.0)
    host = Host(fresh, "fresh")                   # the extracted folder, as it is
    try:
        host.init()
        out = _drive(host, run.readings[:-1], H)
    finally:
        host.close()
    assert np.array_equal(out, run.outputs)


def test_without_a_compiler_the_python_fmus_still_build(monkeypatch, tmp_path, capsys):
    """No compiler: one clear line, the Python FMUs and their reference files all the same."""
    from ggins.cli.command import main
    monkeypatch.setattr(cbuild, "find_cc", lambda: None)
    assert main(["build", "--out", str(tmp_path), "--no-systems"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"ggins: native {', '.join(nativebuild.NATIVE_MODELS)} FMUs not built: "
                   "no C compiler (cc) on PATH"]               # one line for every native model
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "GGAidedNavigator.fmu", "GGNavigator.fmu", "GGNavigator_in.csv", "GGNavigator_ref.csv",
        "GGNavigator_ref.opt", "GGSensor.fmu", "GGTruth.fmu", "RigidBodyVehicle.fmu"]
    assert artifacts.navigator_fmu(tmp_path) == tmp_path / "GGNavigator.fmu"


def test_native_builds_are_reproducible_and_staleness_is_seen(native, tmp_path):
    defaults = fmubuild.navigator_defaults()
    assert nativebuild.stale_native(native[2].parent.parent.parent, defaults) == []
    docs = tmp_path / "docs"             # the same documentation as the built FMU's
    with zipfile.ZipFile(native[2]) as z:
        for m in z.namelist():
            if m.startswith("documentation/"):
                (docs / m).parent.mkdir(parents=True, exist_ok=True)
                (docs / m).write_bytes(z.read(m))
    again = nativebuild.build_native_fmu(2, tmp_path, defaults, docs / "documentation")
    assert again.read_bytes() == native[2].read_bytes()              # byte for byte
    assert nativebuild.stale_native(tmp_path, defaults) == [3]      # only FMI 2.0 is there
    assert nativebuild.stale_native(tmp_path, {**defaults, "L": 0.2}) == [2, 3]


def test_fmi3_discards_a_non_finite_input_and_a_changed_step(native):
    readings = fmudocs.reference_run(fmubuild.navigator_defaults(), duration=0.1).readings
    h = Host(native[3], "fmi3")
    try:
        h.init()
        _drive(h, readings[:3], H)
        before = h.get()
        bad = list(readings[3])
        bad[16] = math.inf
        h.set(INPUT_NAMES, bad)
        assert h.step(3 * H) == DISCARD
        assert "a6_y=inf" in h.messages(DISCARD)[-1] and "t=0.03 s" in h.messages(DISCARD)[-1]
        assert h.get() == before
        h.set(INPUT_NAMES, readings[3])
        assert h.step(3 * H, 2 * H) == DISCARD and "the step must stay" in h.messages()[-1]
        assert h.step(3 * H) == OK
        assert h.fmu.getFloat64([0]) == [4 * H]                    # time, value reference 0
    finally:
        h.close()


def test_ggins_run_chooses_the_navigator(built_fmus, native, tmp_path, monkeypatch, capsys):
    from ggins.cli.command import main
    from ggins.master.results import read_results
    d = tmp_path / "fmus"
    d.mkdir()
    for name in ("GGTruth.fmu", "GGNavigator.fmu"):
        shutil.copy(built_fmus / name, d / name)
    args = ["run", "--duration", "0.2", "--fmu-dir", str(d), "--no-plot", "--no-progress"]
    monkeypatch.setattr(cbuild, "find_cc", lambda: None)     # no compiler: no native one
    assert main([*args, "--navigator", "native", "--out", str(tmp_path / "a")]) == 2
    assert "no native navigator" in capsys.readouterr().err
    assert main([*args, "--out", str(tmp_path / "b")]) == 0              # default: Python
    assert "(fmu, python navigator GGNavigator.fmu)" in capsys.readouterr().err
    shutil.copytree(built_fmus / "native", d / "native")
    assert main([*args, "--out", str(tmp_path / "c")]) == 0              # default: native
    assert "(fmu, native navigator native/fmi2/GGNavigator.fmu)" in capsys.readouterr().err
    b, c = (read_results(tmp_path / x / "results.csv") for x in "bc")
    assert c.info["settings"]["navigator"] == "native/fmi2/GGNavigator.fmu"
    assert np.array_equal(b.data, c.data)


def test_a_native_build_that_fails_never_runs_an_older_binary(built_fmus, native, tmp_path,
                                                              monkeypatch, capsys):
    """The C sources changed and no longer compile (a planted syntax error): the native
    FMUs in the folder are of other sources, their rebuild fails, and they go.
    --navigator native stops (exit 2) with the compiler's message; the default runs the
    Python navigator and says so in one line; without a compiler they go as well."""
    from ggins.cli.command import main
    from ggins.master.results import read_results
    d = tmp_path / "fmus"
    d.mkdir()
    for name in artifacts.SLAVES:
        shutil.copy(built_fmus / f"{name}.fmu", d / f"{name}.fmu")
    broken = tmp_path / "native_src"
    shutil.copytree(nativebuild.native_dir(), broken)
    with open(broken / "ggnav_core.c", "a", encoding="utf-8") as f:
        f.write("\nthis is not C;\n")
    monkeypatch.setattr(nativebuild, "native_dir", lambda: broken)
    old = {fmi: d / rel for fmi, rel in nativebuild.NATIVE_FMUS.items()}
    args = ["run", "--duration", "0.1", "--fmu-dir", str(d), "--no-plot", "--no-progress"]

    def put_back_the_old_binaries():
        shutil.copytree(built_fmus / "native", d / "native", dirs_exist_ok=True)
        assert nativebuild.stale_native(d, fmubuild.navigator_defaults()) == [2, 3]

    put_back_the_old_binaries()
    assert main([*args, "--navigator", "native", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "the C compiler failed" in err and "ggnav_core.c" in err and "error" in err, err
    assert err.strip().splitlines()[-1].startswith("ggins: error: no native navigator in")
    assert not any(p.exists() for p in old.values())
    assert not list((tmp_path / "a").glob("results*"))

    put_back_the_old_binaries()
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    err = capsys.readouterr().err
    assert len([line for line in err.splitlines() if "Python navigator" in line]) == 1, err
    assert "(fmu, python navigator GGNavigator.fmu)" in err and not any(p.exists() for p in old.values())
    b = read_results(tmp_path / "b" / "results.csv")
    assert b.info["settings"]["navigator"] == "GGNavigator.fmu"

    put_back_the_old_binaries()
    monkeypatch.setattr(cbuild, "find_cc", lambda: None)     # nothing to rebuild them with
    assert main([*args, "--out", str(tmp_path / "c")]) == 0
    err = capsys.readouterr().err
    assert "removed: no C compiler" in err and "(fmu, python navigator GGNavigator.fmu)" in err, err
    assert not any(p.exists() for p in old.values())
