"""GGSensor: the gradiometer driven by a kinematic state (issue 11).

In process: the sensor and the truth share one path, so the same kinematics give the
same readings bit for bit; its input checks and its parameters. Through the FMU:
validation and feedthrough structure, the same readings as GGTruth's FMU, bad input
refused and logged with nothing lost, invalid parameters refused, exact rollback.
"""
import dataclasses
import math

import numpy as np
import pytest

from ggins import INPUT_NAMES
from ggins.fmi import fmustate
from ggins.physics import sensor as sn
from ggins.physics.earth import geodetic_to_ecef
from ggins.physics.gravity import PointMass, ZonalEarth
from ggins.physics.rotation import cross
from ggins.master.scenario import load, shipped

SCENARIOS = sorted(n for n in shipped() if load(n).motion_kind != "vehicle")  # sampled ones


def kinematic_rows(kin):
    """Kinematics (n samples) → n lists of 19 inputs in KINEMATIC_NAMES order."""
    return np.hstack([kin.r_e, kin.v_e, kin.acc_e, kin.q_eb, kin.w_b, kin.dw_b]).tolist()


def scenario_kinematics(name, n):
    """(scenario, times (n,), its truth's readings (n, 18) and state, sensor inputs)."""
    sc = load(name)
    t = np.arange(n) * sc.step
    readings, state = sc.truth(sc.step).sample(t)
    return sc, t, readings, state, kinematic_rows(sc.trajectory.kinematics(t, sc.omega_e))


# --------------------------------------------------------------------------- #
# In process: one path for the truth and the sensor.
# --------------------------------------------------------------------------- #

@pytest.mark.parametrize("name", SCENARIOS)
def test_sensor_on_the_truths_kinematics_gives_its_readings_bit_for_bit(name):
    # noisy_flight included: the noise is the same function of (seed, sample index).
    sc, t, readings, state, rows = scenario_kinematics(name, 300)
    s = sn.Sensor(sc.field, sc.gradiometer, sc.step)
    got = [s.sample(tk, u) for tk, u in zip(t.tolist(), rows)]
    assert np.array_equal(np.array([r for r, _ in got]), readings)
    assert np.array_equal(np.array([g for _, g in got]), state[:, 6:9])


@pytest.mark.parametrize("name", SCENARIOS)
def test_parameters_of_and_build_are_inverse_on_the_shipped_scenarios(name):
    sc = load(name)
    p, earth, seed = sn.parameters_of(sc.field, sc.gradiometer, sc.step)
    assert set(p) == set(sn.DEFAULTS)
    s = sn.build(p, earth, seed)
    assert s.field == sc.field and s.gradiometer == sc.gradiometer and s.dt == sc.step


def test_parameters_of_refuses_what_the_sensor_cannot_hold():
    sc = load("flight")
    e = sc.gradiometer.errors
    grad = dataclasses.replace(sc.gradiometer, errors=dataclasses.replace(e, sampling="mean"))
    with pytest.raises(ValueError, match="sampling 'mean' needs GGTruth"):
        sn.parameters_of(sc.field, grad, sc.step)
    many = dataclasses.replace(sc.field, anomalies=sc.field.anomalies * 5)
    with pytest.raises(ValueError, match="anomalies"):
        sn.parameters_of(many, sc.gradiometer, sc.step)


def test_quaternion_is_normalised_within_its_tolerance():
    sc, t, readings, _, rows = scenario_kinematics("tumbling", 5)
    s = sn.Sensor(sc.field, sc.gradiometer, sc.step)
    for scale in (1 + 0.9e-6, 1 - 0.9e-6):
        u = list(rows[3])
        u[9:13] = [x * scale for x in u[9:13]]
        r, _ = s.sample(t[3], u)
        assert np.abs(r - readings[3]).max() < 1e-14      # m/s²: |q| is divided out


@pytest.mark.parametrize("change, words", [
    ({0: math.nan}, ["r_x", "nan", "not finite"]),
    ({11: math.inf, 18: -math.inf}, ["q_y", "dw_z", "not finite"]),
    ({9: 1.1}, ["quaternion", "not unit"]),
])
def test_unusable_inputs_are_named(change, words):
    sc, t, _, _, rows = scenario_kinematics("flight", 1)
    s = sn.Sensor(sc.field, sc.gradiometer, sc.step)
    u = list(rows[0])
    for i, x in change.items():
        u[i] = x
    with pytest.raises(sn.InputError) as info:
        s.sample(0.0, u)
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize("base", [ZonalEarth(), PointMass()])
def test_a_position_inside_the_earth_is_refused_below_min_height(base):
    sc = load("flight")
    field = dataclasses.replace(sc.field, base=base, anomalies=())
    s = sn.Sensor(field, sc.gradiometer, sc.step, min_height=-500.0)
    u = [0.0] * 19
    u[9] = 1.0
    for h, ok in ((-499.0, True), (-501.0, False), (-6e6, False)):
        u[0:3] = base.surface_point(math.radians(30.0), math.radians(40.0), h).tolist()
        assert (s.problem(u) is None) is ok, (h, s.problem(u))
    assert "inside the Earth" in s.problem(u) and "r_x r_y r_z" in s.problem(u)


@pytest.mark.parametrize("base", [ZonalEarth(), PointMass()])
def test_height_is_the_inverse_of_surface_point(base):
    for lat, lon, h in ((0.3, -2.0, 0.0), (-1.2, 0.5, 8848.0), (1.5, 3.0, -11000.0)):
        assert abs(base.height(*base.surface_point(lat, lon, h)) - h) < 1e-8    # m


def test_cross_is_numpy_cross_bit_for_bit():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(50, 6, 3)) * 1e3, rng.normal(size=(50, 6, 3))
    assert np.array_equal(cross(a, b), np.cross(a, b))
    assert np.array_equal(cross(a[:, :1], b), np.cross(a[:, :1], b))     # broadcast


def test_kinematics_to_motion_adds_the_earth_rate_terms():
    """a₀ = acc + 2 ω_e×v + ω_e×(ω_e×r), checked against an inertial-frame difference:
    the position in a non-rotating frame, differenced twice."""
    sc = load("flight")
    traj, we = sc.trajectory, sc.omega_e
    t0, d = 40.0, 0.5
    ts = t0 + d * np.arange(-2, 3)
    rot = lambda th: np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1.0]])  # noqa: E731
    r_i = np.array([rot(we * tk) @ r for tk, r in zip(ts, traj.kinematics(ts, we).r_e)])
    # fourth-order second difference: rounding of r / d² dominates, 1.3e-8 m/s² measured;
    # the Coriolis term alone is 2 ω_e v = 3.6e-2 m/s²
    a_i = (-r_i[0] + 16 * r_i[1] - 30 * r_i[2] + 16 * r_i[3] - r_i[4]) / (12 * d * d)
    a_e = traj.motion([t0], we).a_e[0]
    assert np.abs(rot(we * t0).T @ a_i - a_e).max() < 1e-7                      # m/s²


@pytest.mark.parametrize("params, earth, seed, words", [
    ({"L": 0.0}, "ZonalEarth", 0, ["L"]),
    ({"dt": -0.01}, "ZonalEarth", 0, ["dt"]),
    ({"noise_psd": -1.0}, "ZonalEarth", 0, ["noise_psd"]),
    ({"mu": 0.0}, "PointMass", 0, ["mu"]),
    ({"radius": -1.0}, "PointMass", 0, ["radius"]),
    ({"J2": math.nan}, "ZonalEarth", 0, ["J2", "not finite"]),
    ({"anomaly3_mass": 1e14, "anomaly3_depth": 0.0}, "ZonalEarth", 0, ["anomaly3_depth"]),
    ({"anomaly8_mass": 1e14, "anomaly8_lat_deg": 91.0}, "ZonalEarth", 0, ["anomaly8_lat_deg"]),
    ({}, "Moon", 0, ["earth", "Moon", "ZonalEarth"]),
    ({}, "ZonalEarth", -1, ["seed"]),
    ({"anomaly9_mass": 1.0}, "ZonalEarth", 0, ["unknown", "anomaly9_mass"]),
])
def test_invalid_parameters_are_named(params, earth, seed, words):
    with pytest.raises(ValueError) as info:
        sn.build(params, earth, seed)
    for w in words:
        assert w in str(info.value)


def test_defaults_build_a_sensor_and_its_start_inputs_are_measurable():
    s = sn.build({})
    u = [0.0] * 19
    u[0], u[9], u[15] = geodetic_to_ecef(0.0, 0.0, 0.0)[0], 1.0, s.field.omega_e
    r, g = s.sample(0.0, u)
    # at rest: every triad reads about -g (up, here body x), 9.78 m/s² at the equator
    assert abs(np.linalg.norm(g) - 9.780) < 1e-2 and np.abs(r.reshape(6, 3) + g).max() < 1e-6
    assert len(sn.KINEMATIC_NAMES) == 19 and len(INPUT_NAMES) == 18


# --------------------------------------------------------------------------- #
# Through the FMU (the project's FMI client, as the lifecycle tests' Host).
# --------------------------------------------------------------------------- #

from fmpy import read_model_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402
from test_fmu_lifecycle import DISCARD, ERROR, H, OK, Host  # noqa: E402

OUTS = (*INPUT_NAMES, *sn.GRAVITY_NAMES)


@pytest.fixture(scope="module", autouse=True)
def _remove_extracted():
    """Remove the FMUs this module had extracted (the shared host caches them)."""
    import shutil

    import test_fmu_lifecycle as lc
    before = set(lc._EXTRACTED)
    yield
    for path in set(lc._EXTRACTED) - before:
        shutil.rmtree(lc._EXTRACTED.pop(path)[1], ignore_errors=True)


@pytest.fixture
def sensor(built_fmus):
    h = Host(built_fmus / "GGSensor.fmu", "sensor")
    yield h
    h.close()


def sensor_parameters(sc):
    """GGSensor's parameters {name: value} for a scenario, earth and seed included."""
    p, earth, seed = sn.parameters_of(sc.field, sc.gradiometer, sc.step)
    return dict(p, earth=earth, seed=seed)


def feed(host, rows, k0=0, n=None):
    """Set inputs rows[k], read the readings, step; return the readings read."""
    out = []
    for k in range(k0, k0 + (len(rows) - k0 if n is None else n)):
        host.set(sn.KINEMATIC_NAMES, rows[k])
        out.append(host.get(OUTS))
        assert host.step(k * H) == OK, host.messages()
    return out


def test_validate_fmu_reports_nothing_and_outputs_depend_on_every_input(built_fmus):
    fmu = str(built_fmus / "GGSensor.fmu")
    assert validate_fmu(fmu) == []
    md = read_model_description(fmu)
    by = lambda c: [v.name for v in md.modelVariables if v.causality == c]  # noqa: E731
    assert by("input") == list(sn.KINEMATIC_NAMES)
    assert by("output") == list(OUTS)
    assert [p.name for p in sn.PARAMETERS] + ["seed", "earth"] == by("parameter")
    units = {u.name for u in md.unitDefinitions}
    assert all(v.unit in units for v in md.modelVariables if v.type == "Real")
    assert all(v.description for v in md.modelVariables)
    inputs = {v for v in md.modelVariables if v.causality == "input"}
    assert [u.variable.name for u in md.outputs] == list(OUTS)
    assert all(set(u.dependencies) == inputs for u in md.outputs)      # direct feedthrough
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


@pytest.mark.parametrize("name", ["flight", "noisy_flight"])
def test_fmu_fed_the_truths_kinematics_gives_the_truth_fmus_readings(built_fmus, sensor, name):
    sc, t, readings, state, rows = scenario_kinematics(name, 200)
    truth = Host(built_fmus / "GGTruth.fmu", "truth")
    try:
        truth.init(scenario=name)
        expected = []
        for k in range(len(rows)):
            expected.append(truth.get((*INPUT_NAMES, "g_x", "g_y", "g_z")))
            assert truth.step(k * H) == OK
    finally:
        truth.close()
    sensor.init(**sensor_parameters(sc))
    assert feed(sensor, rows) == expected                       # bit for bit
    assert not sensor.messages(1)


def test_outputs_follow_the_inputs_set_now_also_in_initialisation_mode(sensor):
    sc, t, readings, _, rows = scenario_kinematics("flight", 3)
    f = sensor.fmu
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    for name, value in sensor_parameters(sc).items():
        kind = sensor.var[name].type
        (f.setString if kind == "String" else f.setInteger if kind == "Integer" else f.setReal)(
            [sensor.vr[name]], [value])
    sensor.set(sn.KINEMATIC_NAMES, rows[0])
    assert sensor.get(INPUT_NAMES) == readings[0].tolist()      # before initialisation ends
    f.exitInitializationMode()
    sensor.set(sn.KINEMATIC_NAMES, rows[2])
    assert sensor.get(INPUT_NAMES) != readings[0].tolist()      # moved with the inputs
    sensor.set(sn.KINEMATIC_NAMES, rows[0])
    assert sensor.get(INPUT_NAMES) == readings[0].tolist()


@pytest.mark.parametrize("index, value, words", [
    (10, 1.05, ["q_w", "not unit"]),                 # q_x scaled: |q| ≠ 1
    (4, math.nan, ["v_y", "not finite"]),
    (0, 1000.0, ["r_x", "inside the Earth"]),
])
def test_bad_input_is_refused_and_logged_and_nothing_is_lost(sensor, index, value, words):
    sc, t, readings, _, rows = scenario_kinematics("noisy_flight", 12)
    sensor.init(**sensor_parameters(sc))
    got = feed(sensor, rows, 0, 5)
    bad = list(rows[5])
    bad[index] = value if index != 10 else bad[index] * value + 0.05
    sensor.set(sn.KINEMATIC_NAMES, bad)
    n_log = len(sensor.log)
    assert all(math.isnan(x) for x in sensor.get(OUTS))           # no stale reading passes on
    errors = [m for s, m in sensor.log[n_log:] if s == ERROR]
    assert errors and all(w in errors[0] for w in words), sensor.log[n_log:]
    assert "t=0.05 s" in errors[0]
    assert sensor.step(5 * H) == DISCARD
    discards = [m for s, m in sensor.log[n_log:] if s == DISCARD]
    assert discards and all(w in discards[0] for w in words)
    assert sensor.step(5 * H) == DISCARD                         # still the same inputs
    got += feed(sensor, rows, 5)                                  # corrected: the retry
    assert got == [r + g for r, g in zip(readings.tolist(), scenario_kinematics(
        "noisy_flight", 12)[3][:, 6:9].tolist())]


@pytest.mark.parametrize("params, words", [
    ({"L": 0.0}, ["L"]),
    ({"dt": 0.0}, ["dt"]),
    ({"earth": "Moon"}, ["earth", "Moon"]),
    ({"seed": -3}, ["seed"]),
    ({"anomaly2_mass": 1e14, "anomaly2_depth": -5.0}, ["anomaly2_depth"]),
    ({"bias4_z": math.inf}, ["bias4_z"]),
    ({"mu": math.nan}, ["mu"]),
])
def test_invalid_parameters_are_refused_at_initialisation(sensor, params, words):
    sensor.init(**params)
    refusals = [m for m in sensor.messages(ERROR) if "refused" in m]
    assert refusals and all(w in refusals[0] for w in words), sensor.log
    assert sensor.step(0.0) == DISCARD


def test_wrong_step_size_and_skipped_steps_are_discarded(sensor):
    sc, t, readings, _, rows = scenario_kinematics("flight", 4)
    sensor.init(**sensor_parameters(sc))
    sensor.set(sn.KINEMATIC_NAMES, rows[0])
    assert sensor.step(0.0, 0.02) == DISCARD
    assert any("dt = 0.01" in m for m in sensor.messages(DISCARD))
    assert sensor.step(0.03) == DISCARD
    assert feed(sensor, rows)[3][:18] == readings[3].tolist()


def test_state_rollback_and_a_fresh_instance_continue_bit_for_bit(built_fmus, sensor):
    sc, t, readings, _, rows = scenario_kinematics("noisy_flight", 20)
    sensor.init(**sensor_parameters(sc))
    feed(sensor, rows, 0, 8)
    sensor.set(sn.KINEMATIC_NAMES, rows[8])
    state = sensor.fmu.getFMUstate()
    blob = sensor.fmu.serializeFMUstate(state)
    ahead = feed(sensor, rows, 8)
    sensor.fmu.setFMUstate(state)
    assert feed(sensor, rows, 8) == ahead
    sensor.fmu.freeFMUstate(state)
    other = Host(built_fmus / "GGSensor.fmu", "other")
    try:
        other.init()                                   # default parameters: the state's rule
        restored = other.fmu.deSerializeFMUstate(blob)
        other.fmu.setFMUstate(restored)
        other.fmu.freeFMUstate(restored)
        assert other.get(OUTS) == ahead[0]             # recomputed from the restored inputs
        assert feed(other, rows, 8) == ahead
        assert not other.messages(ERROR)
    finally:
        other.close()


def test_an_unusable_state_is_refused_and_changes_nothing(built_fmus, sensor):
    sc, t, readings, _, rows = scenario_kinematics("flight", 6)
    sensor.init(**sensor_parameters(sc))
    feed(sensor, rows, 0, 3)
    state = sensor.fmu.getFMUstate()
    blob = bytes(sensor.fmu.serializeFMUstate(state))
    sensor.fmu.freeFMUstate(state)
    nav = Host(built_fmus / "GGNavigator.fmu", "nav")
    try:
        nav.init()
        s = nav.fmu.getFMUstate()
        nav_blob = bytes(nav.fmu.serializeFMUstate(s))
        nav.fmu.freeFMUstate(s)
    finally:
        nav.close()
    assert blob.count(b"ZonalEarth") == 1
    forged = fmustate.seal(blob[:-fmustate.DIGEST_SIZE].replace(b"ZonalEarth", b"ZonalMoon!"))
    for bad, words in ((blob.replace(b"ZonalEarth", b"ZonalMoon!"), "SHA-256"),
                       (forged, "do not build a sensor"), (nav_blob, "not of 'GGSensor'")):
        n_log = len(sensor.log)
        restored = sensor.fmu.deSerializeFMUstate(bad)
        sensor.fmu.setFMUstate(restored)
        sensor.fmu.freeFMUstate(restored)
        assert any(words in m for m in sensor.messages(ERROR)[-1:]), sensor.log[n_log:]
    restored = sensor.fmu.deSerializeFMUstate(blob)   # after a refusal, steps are discarded
    sensor.fmu.setFMUstate(restored)                  # until a valid state is set
    sensor.fmu.freeFMUstate(restored)
    assert feed(sensor, rows, 3) == [r + g for r, g in zip(
        readings[3:].tolist(), scenario_kinematics("flight", 6)[3][3:, 6:9].tolist())]


_EXTREME = [0.0, -0.0, 5e-324, 1e308, -1e308, math.inf, -math.inf, math.nan, 1.0, -1.0]


@pytest.fixture(scope="module")
def fuzz_sensor(built_fmus):
    h = Host(built_fmus / "GGSensor.fmu", "fuzz-sensor")
    h.init()
    yield h
    h.close()


def test_any_input_gives_finite_readings_or_a_logged_refusal(fuzz_sensor):
    """Random and extreme inputs around a valid state: never a crash; the readings are
    finite and the step goes on, or they are NaN, a message is logged and the step is
    discarded."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    sc, t, _, _, rows = scenario_kinematics("tumbling", 1)
    h = fuzz_sensor
    steps = [0]                                  # steps taken: the sensor's time is steps·H

    @settings(max_examples=60, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(st.dictionaries(st.integers(0, 18), st.one_of(st.sampled_from(_EXTREME),
                                                          st.floats(-1e9, 1e9)), max_size=4))
    def check(changes):
        u = list(rows[0])
        for i, x in changes.items():
            u[i] = x
        h.set(sn.KINEMATIC_NAMES, u)
        n = len(h.log)
        y = h.get(OUTS)
        status = h.step(steps[0] * H)
        if all(map(math.isfinite, y)):
            assert status == OK
            steps[0] += 1
        else:
            assert all(math.isnan(x) for x in y) and status == DISCARD
            assert {ERROR, DISCARD} <= {s for s, _ in h.log[n:]}

    check()


def test_a_position_out_of_any_range_is_refused_not_raised():
    s = sn.build({})
    u = [1e200, 0.0, 0.0] + [0.0] * 16
    u[9] = 1.0
    assert "no height" in s.problem(u)
    u[0:3] = [4.2e7, 0.0, 0.0]                        # geostationary distance: fine
    assert s.problem(u) is None


def test_default_fmu_reads_the_rest_state_at_the_equator(sensor):
    sensor.init()
    y = sensor.get(OUTS)
    g = np.array(y[18:21])
    assert abs(np.linalg.norm(g) - 9.780) < 1e-2 and g[0] < 0           # m/s², down is -x
    assert np.abs(np.array(y[:18]).reshape(6, 3) + g).max() < 1e-6     # at rest: f = -g
    assert sensor.step(0.0) == OK and not sensor.messages(1)


# ------------------------------------------------------------------ parameter ranges
@pytest.mark.parametrize("name, value", [
    ("L", 1e-300), ("dt", 1e4), ("bias3_y", -1e4), ("scale_factor2_z", 2.0),
    ("misalignment1_x_y", -3.0), ("position6_z_x", 1e4), ("flicker_tau2", 0.0),
    ("mu", 1e20), ("J3", 2.0), ("omega_e", 1.0), ("random_walk", 1e9)])
def test_a_parameter_no_sample_could_survive_is_refused_by_name(name, value):
    from ggins.physics import sensor
    assert sensor.parameter_problem(dict(sensor.DEFAULTS)) is None
    with pytest.raises(ValueError, match=rf"parameter {name} = .*must be in"):
        sensor.build({name: value})


def test_a_buried_mass_out_of_range_is_refused_only_when_it_is_there():
    from ggins.physics import sensor
    sensor.build({"anomaly2_depth": 1e7})                   # no mass: nothing there
    with pytest.raises(ValueError, match="parameter anomaly2_depth = 10000000.0 m: must be <= 1000000.0 m"):
        sensor.build({"anomaly2_mass": 1e12, "anomaly2_depth": 1e7})
    with pytest.raises(ValueError, match="parameter anomaly2_mass"):
        sensor.build({"anomaly2_mass": 1e23})


def test_the_python_and_native_sensor_hold_one_range_table():
    """The C's RANGES rows, read from its source, are the Python table's, in order."""
    import re
    from ggins.build.native import native_dir
    from ggins.physics import sensor
    c = (native_dir() / "ggsensor_core.c").read_text()
    body = c.split("RANGES[] = {", 1)[1].split("};", 1)[0]
    rows = re.findall(r"\{(GGS_\w+(?: \+ \d)?), (\d+), ([\d.e+-]+), ([\d.e+-]+), \"([^\"]+)\"\}", body)
    c_rows = [(float(lo), float(hi), unit) for _, _, lo, hi, unit in rows]
    py_rows = []
    for name, lo, hi, unit in sensor.PARAMETER_RANGES:    # the C folds J2..J4 and the taus
        if name in ("J3", "J4", "flicker_tau2"):
            continue
        py_rows.append((lo, hi, unit))
    assert c_rows == py_rows
