"""The aided navigator (ggins.nav.aided): bit for bit without aiding, closed loop on a
short flight, refusal of bad aiding input, and the measurement models' H."""
import math

import numpy as np
import pytest

from ggins.nav import error_model as em
from ggins.nav.aided import AidedNavigator
from ggins.nav.aiding import NO_AIDING, AidingSample, AidingSensors
from ggins.analysis.consistency import _start, navigation_error, rotation_vector, run, scenario_error
from ggins.nav.measurements import BaroAltitude, GnssPosition, StarTracker
from ggins.nav.navigator import Navigator
from ggins.physics.rotation import quat_multiply
from ggins.master.scenario import load

H = 0.01


@pytest.fixture(scope="module")
def flight():
    """aided_flight's first 60 s: readings, true states, aiding samples."""
    sc = load("aided_flight")
    readings, states = sc.truth(H).sample(np.arange(6001) * H)
    sensors = AidingSensors(sc.aiding, H)
    samples = [sensors.at(k, states[k]) for k in range(6001)]
    return sc, readings.tolist(), states, samples


def _pair(sc, states, log=None):
    """(Navigator, AidedNavigator on its own Navigator) from the scenario's start."""
    start = _start(states[0], scenario_error(sc, states[0]))
    g = sc.gradiometer
    plain = Navigator(g.L, sc.omega_e, *start)
    aided = AidedNavigator(Navigator(g.L, sc.omega_e, *start), sc.aiding, g.errors.noise_psd,
                           g.errors.resolution, log=log)
    return plain, aided


def test_without_valid_aiding_the_aided_navigator_is_the_navigator_bit_for_bit(flight):
    sc, readings, states, samples = flight
    plain, aided = _pair(sc, states)
    invalid = AidingSample(baro_h=3000.0, gnss_r=tuple(states[0, 0:3]))   # values, no flag
    for k in range(1500):
        plain.step(readings[k], H)
        aided.step(readings[k], H, invalid if k % 2 else NO_AIDING)
        assert aided.outputs() == plain.outputs()
    assert aided.nav.get_state() == plain.get_state()
    assert np.all(np.isfinite(aided.P)) and aided.sigma()["r_ned"][0] > 3.0   # P grows


def test_aiding_bounds_the_errors_and_the_filter_knows_them(flight):
    """20 s of the aided flight: the errors fall from the start error to what the
    aiding allows, inside the filter's own 3σ on every axis."""
    sc, readings, states, samples = flight
    plain, aided = _pair(sc, states)
    for k in range(2000):
        plain.step(readings[k], H)
        aided.step(readings[k], H, samples[k])
    e = navigation_error(aided.nav.get_state().report, states[2000])
    free = navigation_error(plain.get_state().report, states[2000])
    sig = np.sqrt(np.diag(aided.P))[:em.N_NAV]
    # measured at 20 s: |δr| 0.23 m (free 3.4 m), |φ| 1.3e-5 rad (free 1.0e-4 rad)
    assert np.linalg.norm(e[em.DR]) < 1.0 < np.linalg.norm(free[em.DR])
    assert np.linalg.norm(e[em.PHI]) < 2e-5 < np.linalg.norm(free[em.PHI])
    assert np.all(np.abs(e) < 3.0 * sig), (e / sig)
    assert aided.counts["gnss_r"][0] == 19 and aided.counts["baro"][0] == 199   # not at t = 0


def _run_to(aided, readings, samples, k_end, bad=None):
    for k in range(k_end):
        aided.step(readings[k], H, bad if (bad is not None and k == k_end - 1) else samples[k])


@pytest.mark.parametrize("case", ["nan baro", "non-unit quaternion", "gnss 10 km off"])
def test_bad_aiding_is_refused_logged_and_changes_nothing(flight, case):
    sc, readings, states, samples = flight
    k = 1000                              # a GNSS, star-tracker and baro epoch
    good = samples[k]
    assert good.gnss_valid and good.st_valid and good.baro_valid
    if case == "nan baro":
        bad, name = good._replace(baro_h=math.nan), "baro"
        same = good._replace(baro_valid=False)
    elif case == "non-unit quaternion":
        bad, name = good._replace(st_q=tuple(1.001 * q for q in good.st_q)), "star_tracker"
        same = good._replace(st_valid=False)
    else:
        off = np.asarray(good.gnss_r) + [1e4, 0.0, 0.0]
        bad = good._replace(gnss_r=tuple(off), gnss_v=tuple(np.add(good.gnss_v, 100.0)))
        name, same = "gnss_r", good._replace(gnss_valid=False)
    messages = []
    _, aided = _pair(sc, states, log=messages.append)
    _, twin = _pair(sc, states)
    _run_to(aided, readings, samples[:k] + [bad], k + 1, bad)
    _run_to(twin, readings, samples[:k] + [same], k + 1, same)
    assert any(name in m and "refused" in m for m in messages), messages
    assert aided.nav.get_state() == twin.nav.get_state()
    assert np.array_equal(aided.P, twin.P) and np.array_equal(aided.e, twin.e)
    assert aided.counts[name][1] >= 1


def test_a_gross_gnss_position_is_gated_while_its_velocity_is_used(flight):
    sc, readings, states, samples = flight
    k = 1000
    messages = []
    _, aided = _pair(sc, states, log=messages.append)
    bad = samples[k]._replace(gnss_r=tuple(np.asarray(samples[k].gnss_r) + [0.0, 1e4, 0.0]))
    _run_to(aided, readings, samples[:k] + [bad], k + 1, bad)
    assert [m for m in messages if "gnss_r" in m and "χ² gate" in m]
    assert aided.counts["gnss_v"][0] == 10 and aided.counts["gnss_r"] == [9, 1]   # t = 1 … 10 s
    e = navigation_error(aided.nav.get_state().report, states[k + 1])
    assert np.linalg.norm(e[em.DR]) < 2.0          # measured 0.67 m: not pulled 10 km off


def test_nis_of_one_run_is_chi_square(flight):
    """The average NIS per measurement over 60 s: it must lie in the 99.9 % band of
    χ²(m·n)/n; a wrong R, H, sign or propagation moves it out."""
    from scipy import stats
    sc, readings, states, samples = flight
    _, aided = _pair(sc, states)
    aided.record = True
    _run_to(aided, readings, samples, 6000)
    for name, m in (("baro", 1), ("gnss_r", 3), ("gnss_v", 3), ("star_tracker", 3)):
        nis = np.array([i[2] for i in aided.innovations if i[1] == name])
        lo, hi = stats.chi2.ppf([0.0005, 0.9995], m * len(nis)) / len(nis)
        # measured over 60 s: baro 1.037 in [0.821, 1.201] (599), gnss_r 2.66, gnss_v 2.90,
        # star tracker 3.62 in [2.06, 4.16] (59)
        assert lo < nis.mean() < hi, (name, nis.mean(), lo, hi)


# ------------------------------------------------------------------ measurement models

def _state(states, k):
    s = states[k]
    return (*s[9:12], *s[12:16], *s[0:9])


def test_measurement_jacobians_follow_the_nonlinear_residual(flight):
    sc, readings, states, samples = flight
    x = np.array(_state(states, 0))
    rng = np.random.default_rng(5)
    e = np.zeros(em.N_FILTER)
    e[em.DR], e[em.PHI] = rng.normal(0, 3.0, 3), rng.normal(0, 1e-4, 3)
    T, _ = em.coordinates(x[3:7])
    x_off = x + T @ e[:em.N_NAV]
    lat, lon, h = states[0, 16:19]
    for m, z in ((BaroAltitude(0.5), (h,)), (GnssPosition(1.5), tuple(states[0, 0:3])),
                 (StarTracker(1e-5), tuple(states[0, 12:16]))):
        y0, H0 = m.residual(x, z)
        y1, _ = m.residual(x_off, z)
        # measured: baro 4.3e-7 relative (the ellipsoid's curvature, |δr|²/2R), others exact
        np.testing.assert_allclose(y1 - y0, H0 @ e, rtol=0, atol=2e-6 * np.abs(y1 - y0).max())


def test_rotation_vector_is_exact_for_large_angles():
    q = np.array([0.3, -0.1, 0.9, 0.2])
    q /= np.linalg.norm(q)
    phi = np.array([0.5, -1.2, 0.3])
    a = np.linalg.norm(phi)
    dq = np.r_[math.cos(a / 2), math.sin(a / 2) * phi / a]
    np.testing.assert_allclose(rotation_vector(quat_multiply(dq, q), q), phi, atol=1e-14)
    np.testing.assert_allclose(rotation_vector(-quat_multiply(dq, q), q), phi, atol=1e-14)


def test_aided_run_records_the_true_error_and_the_filter_covariance():
    sc = load("aided_flight")
    r = run(sc, duration=10.0, record_every=100)
    assert r.t[-1] == pytest.approx(10.0) and r.error.shape == (11, em.N_FILTER)
    # at t = 0 the error is the scenario's start error and P the prior
    np.testing.assert_allclose(r.error[0, em.DR], sc.initial_errors.dr_e, atol=1e-9)
    assert r.P[0, 0, 0] == pytest.approx(9.0)
    assert np.all(r.nees("position")[1:] < 30.0)


def test_a_refused_step_changes_nothing(flight):
    """A non-finite reading at a step with aiding: Navigator.step refuses it after the
    filter has updated and fed back; the aided navigator goes back to where it was."""
    sc, readings, states, samples = flight
    _, aided = _pair(sc, states)
    _run_to(aided, readings, samples, 1000)
    before = aided.get_state()
    bad = list(readings[1000])
    bad[4] = math.nan
    with pytest.raises(ValueError, match="a2_y"):
        aided.step(bad, H, samples[1000])
    assert aided.get_state() == before
    aided.step(readings[1000], H, samples[1000])        # and it goes on
    assert aided.counts["gnss_r"][0] == 10


def test_a_gauss_markov_baro_bias_is_estimated_against_gnss():
    """aided_flight with a baro bias of 2 m σ (Gauss–Markov, 1 h): after 60 s the
    filter's baro-bias state (BH, never reset) has found it to within its σ, which
    GNSS has brought far below the prior."""
    import dataclasses
    sc = load("aided_flight")
    baro = dataclasses.replace(sc.aiding.baro, bias_sigma=2.0, bias_tau=3600.0)
    sc = dataclasses.replace(sc, aiding=dataclasses.replace(sc.aiding, baro=baro))
    r = run(sc, duration=60.0, record_every=100)
    b = em.BH.start
    err, sig = r.error[:, b], np.sqrt(r.P[:, b, b])
    # measured: true bias −2.45 m, error −0.135 m at 60 s against σ 0.240 m (prior 2 m)
    assert abs(r.bias[-1]) > 0.3 and sig[0] == 2.0
    assert sig[-1] < 0.3 and abs(err[-1]) < 2.0 * sig[-1], (r.bias[-1], err[-1], sig[-1])
    assert np.all(np.abs(err) < 3.0 * sig)


def test_a_decoded_bias_taken_out_of_the_readings_leaves_the_decoded_sample(flight):
    """D D⁺ = I: the reading offsets the filter applies remove exactly the estimated
    decoded-sample bias."""
    sc, readings, states, samples = flight
    _, aided = _pair(sc, states)
    nav = aided.nav
    D, Dp = em.decoding_matrix(nav), em.bias_to_readings(nav)
    np.testing.assert_allclose(D @ Dp, np.eye(12), atol=1e-12)
    b = np.random.default_rng(2).normal(0.0, 1e-9, 12)
    a = np.asarray(readings[0])
    np.testing.assert_allclose(np.array(nav._decode(list(a - Dp @ b))) - nav._decode(list(a)),
                               -b, rtol=0, atol=1e-14)


# ------------------------------------------------------------------ what the filter uses

def ned_sigmas(P, lat, lon):
    """{r, v, att: 1-σ on north, east, down} of the filter covariance P at geodetic lat,
    lon [rad]: sqrt(diag(C_enᵀ P_block C_en)) with C_en's columns built here from the
    ellipsoid normal (up), east = ẑ × up, north = up × east, down = −up."""
    up = np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
    east = np.cross([0.0, 0.0, 1.0], up)
    east /= np.linalg.norm(east)
    C = np.column_stack([np.cross(up, east), east, -up])
    return {q: np.sqrt(np.diag(C.T @ P[s, s] @ C)) for q, s in
            (("r", em.DR), ("v", em.DV), ("att", em.PHI))}


def test_the_process_noise_is_the_instruments(flight, monkeypatch):
    """Q_u, the white-noise intensity of the decoded sample u = D a that the filter
    propagates, is (N² + Δ² h / 12) D Dᵀ: each reading carries white noise of root PSD N
    (variance N²/h a sample) and a quantisation error uniform over Δ (variance Δ²/12 a
    sample, white at the step h: intensity Δ² h / 12)."""
    sc, readings, states, samples = flight
    psd, resolution = 1e-12, 3e-11                  # the two terms of the same order
    start = _start(states[0], scenario_error(sc, states[0]))
    aided = AidedNavigator(Navigator(sc.gradiometer.L, sc.omega_e, *start), sc.aiding, psd,
                           resolution)
    used = []
    discretise = em.discretise
    monkeypatch.setattr(em, "discretise", lambda F, B, Qu, dt, *c: (used.append(Qu),
                                                                 discretise(F, B, Qu, dt, *c))[1])
    _run_to(aided, readings, samples, 25)
    D = em.decoding_matrix(aided.nav)
    intensity = psd**2 + resolution**2 * H / 12.0    # [(m/s²)²/Hz]
    assert used and resolution**2 * H / 12.0 > 0.5 * psd**2
    for Qu in used:
        np.testing.assert_allclose(Qu, intensity * (D @ D.T), rtol=1e-12, atol=0)


def test_sigma_resolves_the_covariance_on_north_east_down(flight):
    """sigma() against sqrt(diag(C_enᵀ P C_en)) written out here; and by hand: with only
    the baro aiding for 5 s, the vertical σ is the small one."""
    import dataclasses
    sc, readings, states, samples = flight
    _, aided = _pair(sc, states)
    _run_to(aided, readings, samples, 1500)
    lat, lon = aided.outputs()[16:18]
    want, got = ned_sigmas(aided.P, lat, lon), aided.sigma()
    for q in ("r", "v", "att"):
        np.testing.assert_allclose(got[f"{q}_ned"], want[q], rtol=1e-12)
    baro_only = dataclasses.replace(sc.aiding, gnss=None, star_tracker=None)
    start = _start(states[0], scenario_error(sc, states[0]))
    aided = AidedNavigator(Navigator(sc.gradiometer.L, sc.omega_e, *start), baro_only,
                           sc.gradiometer.errors.noise_psd, sc.gradiometer.errors.resolution)
    _run_to(aided, readings, [s._replace(gnss_valid=False, st_valid=False) for s in samples],
            500)
    n, e, d = aided.sigma()["r_ned"]
    # measured: n 3.010, e 3.010, d 0.114 m (the prior: 3 m on each axis)
    assert d < 0.3 < 2.9 < min(n, e), (n, e, d)
