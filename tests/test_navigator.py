"""Navigator round trips against the exact truth, with FMI streaming semantics.

Thresholds are in physical units, about 10x what an independent implementation
reached (design notes); the measured values are in comments.
"""
import math
import pickle

import numpy as np
import pytest

from ggins.gravity import BuriedMass, GravityField, PointMass, ZonalEarth
from ggins.navigator import ORDER, Navigator
from ggins.trajectory import EquatorialCruise, Flight, Stationary, Tumbling
from ggins.truth import Truth
from ggins.gradiometer import Gradiometer

from ggins.roundtrip import navigate, peak_errors

J2_ANOMALY = GravityField(ZonalEarth(J3=0.0, J4=0.0), (BuriedMass(45.1, 10.1, 8000.0, 5e14),))
FULL = GravityField(ZonalEarth(), (BuriedMass(45.1, 10.1, 8000.0, 5e14),))


def run(trajectory, field, duration, h):
    """Ideal readings at step h [s] through the navigator for duration [s]."""
    return navigate(Truth(trajectory, field, Gradiometer(), h), duration)


def test_flight_600s():
    e = peak_errors(run(Flight(), J2_ANOMALY, 600.0, 0.01))
    # measured (J2-J4 Earth): 1.7e-6 m, 9.0e-9 m/s, 4.6e-12 rad
    assert e["position"] <= 1e-4
    assert e["velocity"] <= 1e-6
    assert e["attitude"] <= 1e-9


@pytest.mark.slow
def test_flight_3600s():
    e = peak_errors(run(Flight(), FULL, 3600.0, 0.01))
    assert e["position"] <= 1e-2       # measured 4.9e-4 m


def test_tumbling_120s():
    e = peak_errors(run(Tumbling(), FULL, 120.0, 0.01))
    # measured: 9.4e-11 rad, 1.8e-11 rad/s, 4.1e-6 m
    assert e["attitude"] <= 2e-6
    assert e["rate"] <= 1e-8
    assert e["position"] <= 0.05


def test_seed_equatorial_case_at_the_floating_point_floor():
    e = peak_errors(run(EquatorialCruise(), GravityField(PointMass(), omega_e=0.0), 300.0, 0.01))
    # Floor: r ~ 6.4e6 m has an ulp of 9e-10 m; readings carry ~1e-15 m/s² rounding.
    # measured over 300 s: 1.1e-8 m, 1.4e-11 m/s, 3e-21 rad/s, 9e-15 rad
    assert e["position"] <= 1e-6
    assert e["velocity"] <= 1e-9
    assert e["rate"] <= 1e-13
    assert e["attitude"] <= 1e-11


def test_stationary_at_the_floating_point_floor():
    e = peak_errors(run(Stationary(), FULL, 300.0, 0.01))
    # At rest the readings are constant, so their rounding acts as a bias: at most
    # ulp(9.8 m/s²)/L = 1.8e-14 rad/s² on ω̇, so a rate error ≤ 1.8e-14·t (5.4e-12 rad/s
    # at 300 s) and an attitude error ≤ 0.9e-14·t² (8e-10 rad). measured over 300 s:
    # 3.0e-12 rad/s, 4.5e-10 rad, 4.4e-7 m/s.
    assert e["rate"] <= 3e-11
    assert e["attitude"] <= 3e-9
    assert e["velocity"] <= 3e-6


def test_at_least_fourth_order_convergence():
    coarse = peak_errors(run(Flight(), FULL, 300.0, 0.04))["position"]
    fine = peak_errors(run(Flight(), FULL, 300.0, 0.02))["position"]
    assert coarse / fine >= 8          # measured 62 (sixth order)


def test_startup_leaves_no_low_order_rate_error():
    states, out, _ = run(Tumbling(), FULL, 1.0, 0.01)
    rate_error = np.linalg.norm(out[ORDER:, 9:12] - states[ORDER:, 9:12], axis=1).max()
    # An O(h²) start (Euler, or a linear mid-point) leaves ~1e-5…1e-7 rad/s here;
    # measured 5.8e-12 rad/s (the quintic interpolation of ω̇ over the start-up).
    assert rate_error <= 2e-11


def test_the_reading_at_t_drives_the_step_from_t():
    # Feeding the reading at t + h instead (a one-sample lag of the wrong sign) must
    # show at once: the navigator really assumes standard FMI semantics.
    h = 0.01
    truth = Truth(Tumbling(), FULL, Gradiometer(), h)
    readings, states = truth.sample(np.arange(201) * h)
    s0 = states[0]
    nav = Navigator(0.1, FULL.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])
    for k in range(200):
        nav.step(readings[k + 1].tolist() if k < 199 else readings[k].tolist(), h)
    assert np.linalg.norm(np.array(nav.outputs()[9:12]) - states[200, 9:12]) > 1e-4


def test_geodetic_outputs_match_the_truth():
    states, out, _ = run(Flight(), FULL, 20.0, 0.01)
    assert np.abs(out[ORDER:, 16:18] - states[ORDER:, 16:18]).max() < 1e-13   # rad
    assert np.abs(out[ORDER:, 18] - states[ORDER:, 18]).max() < 1e-6          # m


def _nav_and_readings(n=40, h=0.01):
    truth = Truth(Flight(), FULL, Gradiometer(), h)
    readings, states = truth.sample(np.arange(n) * h)
    s0 = states[0]
    return Navigator(0.1, FULL.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16]), readings


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_reading_is_refused_and_changes_nothing(bad):
    nav, readings = _nav_and_readings()
    ref, _ = _nav_and_readings()
    for k in range(20):
        if k in (3, 10):
            broken = readings[k].tolist()
            broken[7] = bad
            before = nav.outputs()
            with pytest.raises(ValueError, match="a3_y"):
                nav.step(broken, 0.01)
            assert nav.outputs() == before
        nav.step(readings[k].tolist(), 0.01)
        ref.step(readings[k].tolist(), 0.01)
    assert nav.outputs() == ref.outputs()


def test_state_snapshot_restores_bit_identically():
    nav, readings = _nav_and_readings()
    for k in range(15):
        nav.step(readings[k].tolist(), 0.01)
    snap = pickle.loads(pickle.dumps(nav.get_state()))
    for k in range(15, 40):
        nav.step(readings[k].tolist(), 0.01)
    end = nav.outputs()
    nav.set_state(snap)
    for k in range(15, 40):
        nav.step(readings[k].tolist(), 0.01)
    assert nav.outputs() == end
    # also across the start-up phase
    nav.reset()
    nav.step(readings[0].tolist(), 0.01)
    early = nav.get_state()
    for k in range(1, 40):
        nav.step(readings[k].tolist(), 0.01)
    nav.set_state(early)
    for k in range(1, 40):
        nav.step(readings[k].tolist(), 0.01)
    assert nav.outputs() == end


def test_reset_returns_to_the_initial_state_exactly():
    nav, readings = _nav_and_readings()
    start = nav.outputs()
    for k in range(10):
        nav.step(readings[k].tolist(), 0.01)
    nav.reset()
    assert nav.outputs() == start and nav.t == 0.0
    for k in range(40):
        nav.step(readings[k].tolist(), 0.01)
    fresh, _ = _nav_and_readings()
    for k in range(40):
        fresh.step(readings[k].tolist(), 0.01)
    assert nav.outputs() == fresh.outputs()


def test_step_must_stay_fixed():
    nav, readings = _nav_and_readings()
    nav.step(readings[0].tolist(), 0.01)
    with pytest.raises(ValueError, match="step must stay"):
        nav.step(readings[1].tolist(), 0.02)


@pytest.mark.parametrize("change, match", [
    (dict(L=0.0), "L must be positive"),
    (dict(L=-1.0), "L must be positive"),
    (dict(q0_eb=(1.0, 0.1, 0.0, 0.0)), "unit quaternion"),
    (dict(r0_e=(math.nan, 0.0, 0.0)), "r0_e must be finite"),
    (dict(w0_b=(0.0, 0.0)), "w0_b needs 3"),
])
def test_invalid_parameters_are_refused(change, match):
    args = dict(L=0.1, omega_e=7.292115e-5, r0_e=(6.4e6, 0, 0), v0_e=(0, 0, 0), g0_e=(-9.8, 0, 0),
                w0_b=(0, 0, 0), q0_eb=(1.0, 0, 0, 0))
    args.update(change)
    with pytest.raises(ValueError, match=match):
        Navigator(**args)
