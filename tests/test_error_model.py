"""The navigator's error model (ggins.nav.error_model) against the nonlinear navigator.

Two navigators are driven by the same readings, one started off by a known error and
fed readings with a bias; their difference must follow the linear model's transition
matrix. This checks F, the bias columns and the attitude-error mapping at once,
against an independent truth (the nonlinear equations themselves).
"""
import numpy as np
import pytest

from ggins.nav import error_model as em
from ggins.nav import linalg
from ggins.nav.navigator import Navigator
from ggins.physics.rotation import quat_multiply, skew
from ggins.master.scenario import load

H = 0.01


@pytest.fixture(scope="module")
def flight():
    truth = load("flight").truth(H)
    readings, states = truth.sample(np.arange(6001) * H)
    return truth, readings, states


def _navigator(truth, s0, e=np.zeros(15)):
    """Navigator started at the true state s0 plus the error e (15,)."""
    q = s0[12:16] + 0.5 * quat_multiply(np.r_[0.0, e[em.PHI]], s0[12:16])
    return Navigator(truth.gradiometer.L, truth.field.omega_e, s0[0:3] + e[em.DR],
                     s0[3:6] + e[em.DV], s0[6:9] + e[em.DG], s0[9:12] + e[em.DW],
                     q / np.linalg.norm(q))


def _error(ref, other):
    """other − ref (15,) in error coordinates, the attitude exactly: exp(φ/2) = q ⊗ q_ref*."""
    a, b = np.array(ref.get_state().report), np.array(other.get_state().report)
    e = np.zeros(15)
    e[em.DW], e[em.DR], e[em.DV], e[em.DG] = b[0:3] - a[0:3], b[7:10] - a[7:10], \
        b[10:13] - a[10:13], b[13:16] - a[13:16]
    qa, qb = a[3:7] / np.linalg.norm(a[3:7]), b[3:7] / np.linalg.norm(b[3:7])
    d = quat_multiply(qb, qa * [1, -1, -1, -1])
    e[em.PHI] = 2.0 * d[1:] * np.sign(d[0])
    return e


def test_the_attitude_error_obeys_its_closed_form(flight):
    """φ̇ = C_eb δω_b − ω_e × φ: exactly what the mapped Jacobian must give."""
    truth, readings, states = flight
    nav = _navigator(truth, states[0])
    for k in range(700):
        nav.step(readings[k].tolist(), H)
    x = nav.get_state().report
    F, _ = em.system(nav, x, nav._decode(readings[700].tolist()))
    np.testing.assert_allclose(F[em.PHI, em.DW], em.dcm(x[3:7]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(F[em.PHI, em.PHI], -skew([0, 0, truth.field.omega_e]),
                               rtol=0, atol=1e-17)
    assert not F[em.N_NAV:].any()                  # constant biases


def test_the_linear_model_follows_the_nonlinear_navigator_for_60_s(flight):
    truth, readings, states = flight
    e0 = np.zeros(em.N)
    e0[em.DR], e0[em.DV], e0[em.DG] = [1.0, -2.0, 0.5], [0.01, 0.02, -0.01], [1e-6, -2e-6, 1e-6]
    e0[em.PHI], e0[em.DW] = [2e-6, -1e-6, 3e-6], [1e-8, -2e-8, 1e-8]
    bias = np.random.default_rng(1).normal(0.0, 1e-9, 18)      # [m/s²] on the readings
    ref, off = _navigator(truth, states[0]), _navigator(truth, states[0], e0[:15])
    e0[em.N_NAV:] = em.decoding_matrix(ref) @ bias
    plain, biased = readings.tolist(), (readings + bias).tolist()
    phi, every = np.eye(em.N), 10                    # F held over 0.1 s
    for k in range(6000):
        if k % every == 0:
            F, B = em.system(ref, ref.get_state().report, ref._decode(plain[k]))
            phi = em.discretise(F, B, np.zeros((12, 12)), every * H)[0] @ phi
        ref.step(plain[k], H)
        off.step(biased[k], H)
    linear, actual = (phi @ e0)[:15], _error(ref, off)
    rel = {name: np.linalg.norm(linear[s] - actual[s]) / np.linalg.norm(actual[s])
           for name, s in (("r", em.DR), ("v", em.DV), ("g", em.DG), ("att", em.PHI),
                           ("w", em.DW))}
    # measured: r 4.5e-5, v 1.3e-4, g 1.0e-3, att 3.8e-4, w 1.0e-7 (second-order terms
    # of a 2 m, 2e-2 m/s, 3e-6 rad error, and F held over 0.1 s)
    bounds = {"r": 3e-4, "v": 1e-3, "g": 5e-3, "att": 2e-3, "w": 1e-6}
    assert all(rel[c] < bounds[c] for c in bounds), rel
    assert np.linalg.norm(actual[em.DR]) > 1.0      # the error is there to be followed


def test_discretisation_matches_the_exponential_and_the_noise_integral():
    """Φ = exp(F dt), and Q_d = ∫ Φ(s) B Q Bᵀ Φ(s)ᵀ ds, for a 2-state oscillator."""
    w = 2.0
    F, B, Q = np.array([[0.0, 1.0], [-w * w, 0.0]]), np.array([[0.0], [1.0]]), np.array([[3.0]])
    dt = 0.7
    phi, Qd = em.discretise(F, B, Q, dt)
    c, s = np.cos(w * dt), np.sin(w * dt)
    np.testing.assert_allclose(phi, [[c, s / w], [-w * s, c]], rtol=0, atol=1e-13)
    t = np.linspace(0.0, dt, 20001)
    g = np.stack([np.sin(w * t) / w, np.cos(w * t)])            # Φ(s) B
    integrand = 3.0 * np.einsum("it,jt->ijt", g, g)
    np.testing.assert_allclose(Qd, np.trapezoid(integrand, t, axis=-1), rtol=1e-7)


def test_constant_states_give_van_loan_s_phi_and_noise(flight):
    """hold_constants (the biases random constants: the aided filter's discretisation)
    against Van Loan's whole matrix, and Φ against scipy's expm, at points of the flight;
    in numpy's products and in the fixed order alike."""
    scipy = pytest.importorskip("scipy.linalg")
    truth, readings, states = flight
    nav = _navigator(truth, states[0])
    Qu = em.noise_intensity(nav, 1e-12)
    for k in range(0, 3000, 1000):
        nav.step(readings[k].tolist(), H)
        F, B = em.system(nav, nav.get_state().report, nav._decode(readings[k].tolist()))
        Phi_vl, Qd_vl = em.discretise(F, B, Qu, 0.1)
        for fixed in (False, True):
            with linalg.fixed_order(fixed):
                Phi, Qd = em.discretise(F, B, Qu, 0.1, em.N - em.N_NAV)
            np.testing.assert_allclose(Phi, Phi_vl, rtol=0, atol=1e-13 * abs(Phi_vl).max())
            np.testing.assert_allclose(Qd, Qd_vl, rtol=0, atol=1e-12 * abs(Qd_vl).max())
            np.testing.assert_allclose(Phi, scipy.expm(F * 0.1), rtol=0, atol=1e-14 * abs(Phi).max())
            assert np.all(Phi[em.N_NAV:] == np.eye(em.N)[em.N_NAV:]) and not Qd[em.N_NAV:].any()
            assert np.all(Qd == Qd.T)
    with pytest.raises(ValueError, match="zero rows"):
        em.discretise(np.ones((4, 4)), np.ones((4, 1)), np.eye(1), 0.1, 2)


@pytest.mark.parametrize("scale", [0.01, 0.3, 3.0])
def test_hold_constants_stops_its_series_only_where_the_rest_is_negligible(scale):
    """hold_constants' remainder bound on dense matrices that are far from nilpotent
    (ν = ‖F₁₁ dt‖ from about 0.05 to 15: no halving to 2 halvings, terms to the limit's
    side), against scipy's expm of Van Loan's matrix."""
    scipy = pytest.importorskip("scipy.linalg")
    rng = np.random.default_rng(7)
    m, n, dt = 15, 27, 0.1
    F = np.zeros((n, n))
    F[:m] = rng.normal(size=(m, n)) * scale / dt / np.sqrt(m)
    B = np.zeros((n, 12))
    B[:m] = rng.normal(size=(m, 12))
    Qu = np.diag(rng.uniform(0.5, 2.0, 12))
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -F, B @ Qu @ B.T, F.T
    E = scipy.expm(M * dt)
    Phi_vl = E[n:, n:].T
    Qd_vl = Phi_vl @ E[:n, n:]
    for fixed in (False, True):
        with linalg.fixed_order(fixed):
            Phi, Qd = em.discretise(F, B, Qu, dt, n - m)
        np.testing.assert_allclose(Phi, Phi_vl, rtol=0, atol=1e-13 * abs(Phi_vl).max())
        np.testing.assert_allclose(Qd, 0.5 * (Qd_vl + Qd_vl.T), rtol=0, atol=1e-12 * abs(Qd_vl).max())


# ------------------------------------------------- closed-loop corrections of the navigator

def test_a_zero_correction_changes_nothing(flight):
    truth, readings, states = flight
    nav, twin = _navigator(truth, states[0]), _navigator(truth, states[0])
    for k in range(20):
        nav.step(readings[k].tolist(), H)
        twin.step(readings[k].tolist(), H)
    twin.correct([0.0] * 16)
    for k in range(20, 40):
        nav.step(readings[k].tolist(), H)
        twin.step(readings[k].tolist(), H)
    assert nav.get_state() == twin.get_state()


def test_a_correction_by_the_true_error_puts_the_navigator_back_on_track(flight):
    """A navigator started 2 m and 3e-6 rad off, corrected at 10 s by its error measured
    against a clean twin, then follows the twin: what is left is second order."""
    truth, readings, states = flight
    e0 = np.zeros(15)
    e0[em.DR], e0[em.DV], e0[em.PHI], e0[em.DW] = [1.0, -2.0, 0.5], [0.01, 0.02, -0.01], \
        [2e-6, -1e-6, 3e-6], [1e-8, -2e-8, 1e-8]
    ref, off, free = (_navigator(truth, states[0], e) for e in (np.zeros(15), e0, e0))
    for k in range(6000):
        for nav in (ref, off, free):
            nav.step(readings[k].tolist(), H)
        if k == 999:
            before = _error(ref, off)
            T, _ = em.coordinates(off.get_state().report[3:7])
            off.correct(-(T @ before))
            np.testing.assert_allclose(_error(ref, off), 0.0, atol=1e-9 * np.abs(before).max())
    left, kept = _error(ref, off), _error(ref, free)
    # measured at 60 s: r 2.3e-8 m against 1.77 m uncorrected (1.3e-8 of it),
    # v 9.8e-10 m/s against 2.5e-2 m/s (4.0e-8)
    assert np.linalg.norm(left[em.DR]) < 1e-7 * np.linalg.norm(kept[em.DR]), (left, kept)
    assert np.linalg.norm(left[em.DV]) < 2e-7 * np.linalg.norm(kept[em.DV])


def test_no_correction_before_the_multistep_has_started(flight):
    truth, readings, states = flight
    nav = _navigator(truth, states[0])
    nav.step(readings[0].tolist(), H)
    before = nav.get_state()
    with pytest.raises(ValueError, match="start-up"):
        nav.correct([1.0] * 16)
    for _ in range(6):
        nav.step(readings[0].tolist(), H)
    with pytest.raises(ValueError, match="finite"):
        nav.correct([float("nan")] * 16)
    assert nav.get_state().k == 7 and before.k == 1
