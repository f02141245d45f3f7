"""In-flight calibration of the scale factors and misalignments (ggins.nav.error_model
CAL, ggins.nav.aided with [aiding.filter] calibration = true).

The model, δu = W f_O with W = D E, is checked against the instrument itself: the
truth's readings with scale factors and misalignments on (ggins.physics.instrument, an
independent path) decode to W f_O; a navigator fed them drifts from one fed the clean
readings as the linear model's new F columns say; and the filter's feedback takes the
error out again.
"""
import dataclasses

import numpy as np
import pytest

from ggins.analysis.consistency import (BLOCKS, CAL_LABELS, _start, calibration_observability,
                                       monte_carlo, run, run_to_json, scenario_error, summary)
from ggins.master.scenario import load
from ggins.nav import error_model as em
from ggins.nav.aided import AidedNavigator, filter_layout, initial_covariance
from ggins.nav.aiding import AidingSensors, FilterSettings
from ggins.nav.navigator import Navigator
from ggins.physics.instrument import InstrumentErrors

H = 0.01
CAL = slice(em.N_FILTER, em.N_FILTER + em.N_CAL)


def _readings(sigma, n, seed=5):
    """flight's clean readings, the same with scale factors and misalignments of 1σ
    ``sigma`` (drawn here), the true states, and (k, m) drawn."""
    sc = load("flight")
    rng = np.random.default_rng(seed)
    k, m = rng.normal(0, sigma, (6, 3)), rng.normal(0, sigma, (6, 3, 2))
    grad = sc.gradiometer
    t = np.arange(n) * H
    clean, states = dataclasses.replace(
        sc, gradiometer=dataclasses.replace(grad, errors=InstrumentErrors())).truth(H).sample(t)
    bad = dataclasses.replace(sc, gradiometer=dataclasses.replace(
        grad, errors=InstrumentErrors(scale_factor=k, misalignment=m))).truth(H).sample(t)[0]
    return sc, clean, bad, states, k, m


def _navigator(sc, s0):
    return Navigator(sc.gradiometer.L, sc.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])


def test_the_calibration_state_is_what_the_instrument_puts_into_the_decoded_sample():
    sc, clean, bad, states, k, m = _readings(1e-6, 3001)
    nav = _navigator(sc, states[0])
    D = em.decoding_matrix(nav)
    W = em.calibration_state(nav, k, m).reshape(12, 3)
    E = em.reading_calibration(k, m)
    for i in (0, 1500, 3000):
        a = clean[i].reshape(6, 3)                      # ≈ the specific force at each triad
        own = np.array([E[r] @ a[r // 3] for r in range(18)])
        np.testing.assert_allclose(bad[i] - clean[i], own, rtol=0,
                                   atol=1e-5 * np.abs(own).max())   # but k·m ~ 1e-12
        du = D @ (bad[i] - clean[i])                    # what the instrument did
        want = W @ (D @ clean[i])[0:3]
        assert np.abs(want).max() > 1e-6
        # The lever-arm part k·(Ω² + Ω̇ − T)ρ is left out: relative to W f_O about
        # |Ω² + Ω̇ − T| L / |f_O|, 5e-4 on this flight's wobble (measured 4.9e-4 max).
        np.testing.assert_allclose(du, want, rtol=0, atol=2e-3 * np.abs(want).max())


def test_the_calibration_prior_is_the_covariance_of_drawn_instruments():
    sc, _, _, states, _, _ = _readings(0.0, 1)
    nav = _navigator(sc, states[0])
    sk, sm = 2e-6, 5e-6
    rng = np.random.default_rng(3)
    w = np.array([em.calibration_state(nav, rng.normal(0, sk, (6, 3)),
                                       rng.normal(0, sm, (6, 3, 2))) for _ in range(4000)])
    P = em.calibration_covariance(nav, sk, sm)
    sd = np.sqrt(np.diag(P))
    np.testing.assert_allclose(w.std(axis=0), sd, rtol=0.06)          # 4000 draws: ~1.1 %
    corr = np.corrcoef(w.T) - P / np.outer(sd, sd)
    assert np.abs(corr).max() < 0.07
    assert np.linalg.matrix_rank(P, tol=1e-9 * P.max()) == em.N_CAL     # every state is in the prior


def test_the_calibration_columns_of_F_follow_the_nonlinear_navigator():
    """60 s of flight: a navigator fed the readings of an instrument with scale factors
    and misalignments drifts from one fed the clean readings as Φ e0 with e0[CAL] = vec(W)
    (F's new columns), the same start for both."""
    sc, clean, bad, states, k, m = _readings(1e-10, 6001)
    ref, off = _navigator(sc, states[0]), _navigator(sc, states[0])
    e0 = np.zeros(em.N + em.N_CAL)
    e0[em.N:] = em.calibration_state(ref, k, m)
    phi, every = np.eye(len(e0)), 10
    for i in range(6000):
        if i % every == 0:
            F, B = em.system(ref, ref.get_state().report, ref._decode(clean[i].tolist()),
                             calibration=True)
            phi = em.discretise(F, B, np.zeros((12, 12)), every * H)[0] @ phi
        ref.step(clean[i].tolist(), H)
        off.step(bad[i].tolist(), H)
    from test_error_model import _error
    linear, actual = (phi @ e0)[:15], _error(ref, off)
    rel = {name: np.linalg.norm(linear[s] - actual[s]) / np.linalg.norm(actual[s])
           for name, s in (("r", em.DR), ("v", em.DV), ("att", em.PHI), ("w", em.DW))}
    # measured: r 5.1e-4, v 4.6e-4, att 4.8e-4, w 2.0e-4: the lever-arm part W f_O leaves
    # out (5e-4 here, above) and F held over 0.1 s
    assert all(v < 5e-3 for v in rel.values()), rel
    assert np.linalg.norm(actual[em.DR]) > 0.01 and np.linalg.norm(actual[em.PHI]) > 1e-7
    # without the CAL columns the model would say nothing happened
    assert not np.any((phi[:15, :em.N] @ e0[:em.N]))


def test_the_fed_back_calibration_takes_the_error_out_of_the_readings():
    sc, clean, bad, states, k, m = _readings(1e-6, 2)
    cal = load("calibrated_flight")
    aided = AidedNavigator(_navigator(sc, states[0]), cal.aiding,
                           spec=cal.gradiometer.errors.spec)
    D = aided._D
    w = em.calibration_state(aided.nav, k, m)
    aided._set_calibration(w)
    left = D @ (np.asarray(aided._corrected(bad[1].tolist())) - clean[1])
    before = D @ (bad[1] - clean[1])
    # what is left is the lever-arm part (above): measured 3.2e-4 of the error
    assert np.abs(left).max() < 2e-3 * np.abs(before).max(), (left, before)
    s = aided.get_state()
    assert len(s.calibration) == em.N_CAL and len(s.P) == (em.N_FILTER + em.N_CAL)**2


def test_calibration_needs_a_prior():
    sc = load("calibrated_flight")
    nav = _navigator(sc, sc.truth(H).sample(np.array([0.0]))[1][0])
    a = dataclasses.replace(sc.aiding, filter=FilterSettings(calibration=True))
    with pytest.raises(ValueError, match="calibration = true needs a prior"):
        initial_covariance(nav, a)
    assert filter_layout(a)["CAL"] == CAL
    P = initial_covariance(nav, dataclasses.replace(a, filter=FilterSettings(
        calibration=True, scale_factor_sigma=1e-11, misalignment_sigma=0.0)))
    np.testing.assert_array_equal(P[CAL, CAL], em.calibration_covariance(nav, 1e-11, 0.0))
    with pytest.raises(ValueError, match="calibration must be true or false"):
        FilterSettings(calibration="yes")


def test_a_calibrated_run_continues_bit_for_bit_from_its_state():
    sc = load("calibrated_flight")
    readings, states = sc.truth(H).sample(np.arange(301) * H)
    sensors = AidingSensors(sc.aiding, H)
    start = _start(states[0], scenario_error(sc, states[0]))
    g = sc.gradiometer
    aided = AidedNavigator(Navigator(g.L, sc.omega_e, *start), sc.aiding, g.errors.noise_psd,
                           g.errors.resolution, spec=g.errors.spec, log=lambda msg: None)
    for k in range(200):
        aided.step(readings[k].tolist(), H, sensors.at(k, states[k]))
    saved = aided.get_state()
    assert np.any(saved.calibration)                           # something was fed back
    outs = []
    for _ in range(2):
        aided.set_state(saved)
        for k in range(200, 300):
            aided.step(readings[k].tolist(), H, sensors.at(k, states[k]))
        outs.append((aided.outputs(), aided.get_state()))
    assert outs[0] == outs[1]
    with pytest.raises(ValueError, match="wrong shape"):
        aided.set_state(saved._replace(calibration=()))


def test_one_minute_of_calibrated_flight_is_consistent():
    """The scenario as written: the navigation NEES and every calibration state's error
    inside their σ after 60 s; the true W is the truth instrument's (drawn from its spec)."""
    sc = load("calibrated_flight")
    r = run(sc, duration=60.0, record_every=100, log=lambda msg: None)
    e, P = r.error[:, CAL], r.P[:, CAL, CAL]
    z = np.abs(e) / np.sqrt(np.einsum("tii->ti", P))
    # measured: NEES time-means position 2.1, velocity 2.3, attitude 4.3; max |e|/σ 3.05
    assert np.all(z < 4.0), z.max()
    assert np.abs(r.calibration).max() > 1e-10               # the errors are on
    for b in BLOCKS:
        assert r.nees(b)[1:].mean() < 12.0, (b, r.nees(b))
    np.testing.assert_allclose(r.calibration_estimate, r.calibration - e[-1], rtol=0,
                               atol=1e-6 * r.calibration_sigma.min())
    obs = calibration_observability(r)
    p = obs["principal"]
    assert np.all(np.diff(p) >= 0) and 0 < p[0] and p[-1] <= 1 + 1e-9
    assert np.all(obs["ratio"] <= 1 + 1e-9) and np.all(obs["decoded"] <= 1 + 1e-9)
    assert p[0] <= obs["ratio"].min() + 1e-12          # no single state beats the best combination
    assert "principal combinations" in summary(r)
    doc = run_to_json(r, sc.name)["calibration"]
    assert set(doc["states"]) == set(CAL_LABELS) and len(CAL_LABELS) == em.N_CAL


@pytest.mark.slow
def test_ten_runs_of_calibrated_flight_are_consistent():
    res = monte_carlo(load("calibrated_flight"), runs=10, duration=300.0, progress=False)
    print(res.table())
    lo, hi = res.band()
    m = res.mean_nees()[1:].mean(axis=0)
    # measured (4 min 52 s at a load of 17): time-mean NEES̄ 2.87, 2.61, 2.51 in [1.68,
    # 4.70]; calibration NEES̄ 36.06 in [30.93, 41.45], 94.2 % of its components within 2σ
    assert np.all((m > lo) & (m < hi)), m
    clo, chi = res.band(dof=em.N_CAL)
    assert clo < res.cal_nees.mean() < chi, res.cal_nees
    assert np.mean(np.abs(res.cal_err / res.cal_sig) < 2.0) > 0.9


def test_the_discretisation_of_constant_states_is_the_whole_van_loan():
    """discretise(..., constants=36) against Van Loan's method on the whole system."""
    rng = np.random.default_rng(4)
    F = np.zeros((63, 63))
    F[:27] = rng.normal(0, 0.3, (27, 63))
    B = np.zeros((63, 12))
    B[:27] = rng.normal(0, 1.0, (27, 12))
    Q = np.diag(rng.uniform(0.5, 2.0, 12))
    whole = em.discretise(F, B, Q, 0.1)
    split = em.discretise(F, B, Q, 0.1, constants=36)
    for a, b in zip(whole, split):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())
    with pytest.raises(ValueError, match="constant states"):
        em.discretise(F.T, B, Q, 0.1, constants=36)
