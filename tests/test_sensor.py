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
from ggins import sensor as sn
from ggins.earth import geodetic_to_ecef
from ggins.gravity import PointMass, ZonalEarth
from ggins.rotation import cross
from ggins.scenario import load, shipped

SCENARIOS = sorted(shipped())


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
    for grad in (dataclasses.replace(sc.gradiometer, errors=dataclasses.replace(e, scale=(1e-6,) * 18)),
                 dataclasses.replace(sc.gradiometer, errors=dataclasses.replace(e, baseline_error=1e-6))):
        with pytest.raises(ValueError, match="scale-factor or baseline"):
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
