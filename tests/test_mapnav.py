"""``ggins mapnav``: the generated map (cached, the scenario's own field), the CRLB pass
against the aided filter's own covariance on a run that starts on the truth (an
independent path: the filter's machinery, not the CRLB loop), the statistics on known
numbers, the H columns of the measurement that need no spline against a complex step,
and the command's refusals."""
import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("xarray")

from ggins.analysis import mapnav as mn  # noqa: E402
from ggins.master.scenario import InitialErrors, load  # noqa: E402
from ggins.physics import gradient_map as gm  # noqa: E402

SPEC = mn.MapSpec(extent=40000.0, spacing=500.0)


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    return tmp_path_factory.mktemp("maps")


def test_the_map_is_made_once_from_the_scenarios_field(maps):
    sc = load("mapnav_rough")
    a = mn.map_for(sc, SPEC, maps)
    assert mn.map_for(sc, SPEC, maps) == a                      # found again, not remade
    other = mn.map_for(sc, dataclasses.replace(SPEC, white_E=1.0), maps)
    assert other != a
    m = gm.load(a)
    assert m.provenance == gm.AnomalyField.of(sc.field).provenance()
    assert m.error.white == pytest.approx(0.1 * gm.EOTVOS)
    assert m.spacing[0] == pytest.approx(500.0, rel=1e-3)    # at the map's height


def test_the_crlb_is_the_filters_covariance_on_a_run_from_the_truth(maps):
    """20 s of mapnav_rough started on the truth with the paper's instrument: the filter
    linearises within metres of the truth, so its P is the CRLB's to first order; the
    horizontal σ agree to 2 % (the difference: P at a held interval's start or end,
    and the navigated state's metres)."""
    sc = load("mapnav_rough").with_run(duration=20.0, record_interval=1.0)
    sc = mn.with_map(dataclasses.replace(sc, initial_errors=InitialErrors()), mn.map_for(sc, SPEC, maps))
    from ggins.analysis.consistency import run
    r = run(sc, log=lambda msg: None)
    t, P = mn.crlb(sc, record_every=100)
    _, Pf = mn.horizontal(r)
    assert np.array_equal(t, r.t)
    s_crlb, s_filter = np.sqrt(np.einsum("tii->ti", P)), np.sqrt(np.einsum("tii->ti", Pf))
    assert s_filter[-1, 0] < 0.2 * s_filter[0, 0]                # the map informs
    np.testing.assert_allclose(s_crlb[5:], s_filter[5:], rtol=0.02)


def test_the_statistics_on_known_numbers():
    t = np.arange(3.0)
    err = np.zeros((4, 3, 2))
    err[:, :, 0] = [[0, 3, 3], [0, -3, 3], [0, 4, -4], [0, 0, 30]]
    P = np.broadcast_to(np.eye(2) * 4.0, (4, 3, 2, 2)).copy()
    res = mn.MapnavResult("x", t, err, P, np.ones((4, 3, 3)), np.arange(1, 5),
                          np.broadcast_to(np.eye(2), (3, 2, 2)), {}, SPEC, 1.0)
    assert res.drms()[1] == pytest.approx(math.sqrt((9 + 9 + 16) / 4))
    assert res.crlb_drms()[0] == pytest.approx(math.sqrt(2))
    assert res.sigma_drms()[0] == pytest.approx(math.sqrt(8))
    assert list(res.false_fixes()) == [False, False, False, True]   # 30 m at σ 2 m: 15σ
    doc = res.to_json()
    assert doc["false_fix"]["runs"] == 1 and doc["false_fix"]["seeds"] == [4]


def test_H_of_attitude_rate_and_S_bias_against_a_complex_step():
    """The columns of H that need no map derivative, analytic against a complex step of
    T_n = C_nb (S + Ω²) C_bn through (I + [φ×]) C_eb, Ω(ω) and S: exact to rounding.
    (The δr column goes through the splines and the geodetic conversion, which carry
    no complex step; tests/test_map_measurement.py holds it against central
    differences.) z is made so that T_n equals the map's T, the point where H's
    commutator with the map's T is the derivative of −T_n."""
    from ggins.nav import error_model as em
    from ggins.nav.measurements import GradientMapMatch
    from ggins.physics.earth import C_en, geodetic_to_ecef
    from ggins.physics.rotation import skew
    lat, lon = gm.grid(45.0, 10.0, 8000.0, 500.0)
    field = gm.AnomalyField(masses=(gm.BuriedMass(45.01, 10.01, 3000.0, 4e14),))
    m = GradientMapMatch(gm.sample(field, lat, lon, [900.0, 1100.0]), np.eye(6) * 1e-24,
                         components=gm.COMPONENTS)
    la, lo, h = math.radians(45.003), math.radians(9.998), 1000.0
    q = np.array([0.8, 0.1, -0.3, 0.5]) / np.linalg.norm([0.8, 0.1, -0.3, 0.5])
    w = np.array([0.02, -0.03, 0.05])
    x = np.concatenate([w, q, geodetic_to_ecef(la, lo, h), np.zeros(6)])
    C_ne, C_eb = C_en(la, lo).T, em.dcm(q)
    T_map = gm.tensor(m.map.tensor(la, lo, h)[0])
    C_nb = C_ne @ C_eb
    W = skew(w)
    S = C_nb.T @ T_map @ C_nb - W @ W                  # the z at which T_n = T_map
    z = gm.components(S)[[0, 3, 5, 1, 2, 4]]            # S11 S22 S33 S12 S13 S23
    _, H = m.residual(x, z)
    eps = 1e-30

    def y(phi=np.zeros(3), dw=np.zeros(3), dS=np.zeros(6)):
        Cnb = C_ne @ (np.eye(3) + skew(phi)) @ C_eb    # first order in φ: exact in a complex step
        Wc = skew(w + dw)
        return -gm.components(Cnb @ (sym(z + dS) + Wc @ Wc) @ Cnb.T)

    def sym(v):                                        # S11 S22 S33 S12 S13 S23, complex
        return np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])

    def skew(v):
        return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]], dtype=complex)

    for j in range(3):
        e = np.zeros(3, complex)
        e[j] = 1j * eps
        np.testing.assert_allclose(y(phi=e).imag / eps, H[:, em.PHI.start + j], rtol=0, atol=1e-12 * np.abs(T_map).max())
        np.testing.assert_allclose(y(dw=e).imag / eps, H[:, em.DW.start + j], rtol=0, atol=1e-12 * np.abs(H[:, em.DW]).max())
    for k in range(6):
        e = np.zeros(6, complex)
        e[k] = 1j * eps
        np.testing.assert_allclose(y(dS=e).imag / eps, H[:, em.BS.start + k], rtol=0, atol=1e-15)




@pytest.mark.parametrize("argv, words", [
    (["mapnav_rough", "--runs", "1"], "at least 2 runs"),
    (["aided_flight", "--runs", "2"], "no [aiding.gradient_map]"),
    (["mapnav_rough", "--workers", "0"], "at least one worker"),
    (["mapnav_rough", "--duration", "0.005"], "duration"),
])
def test_the_command_refuses_bad_usage_before_any_run(argv, words, capsys):
    from ggins.cli.command import main
    assert main(["mapnav", *argv]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1


def test_the_map_error_states_are_a_gauss_markov_block_seen_with_H_identity(maps):
    """[aiding.gradient_map] map_error_sigma, map_error_tau: a MAP block of one state per
    component, P0 its steady σ², Φ = e^(−dt/τ) I with Q_d = σ²(1 − Φ²), and H = I on it;
    without them, the default layout. A short run with the block accepts its map updates."""
    from ggins.nav import error_model as em
    from ggins.nav.aided import filter_layout
    from ggins.nav.aiding import GradientMapAiding
    sc = load("mapnav_rough").with_run(duration=5.0, record_interval=1.0)
    sc = mn.with_map(sc, mn.map_for(sc, SPEC, maps))
    assert filter_layout(sc.aiding) == em.DEFAULT_LAYOUT
    g = dataclasses.replace(sc.aiding.gradient_map, map_error_sigma=0.3, map_error_tau=25.0)
    sc = dataclasses.replace(sc, aiding=dataclasses.replace(sc.aiding, gradient_map=g))
    layout = filter_layout(sc.aiding)
    s = layout["MAP"]
    assert s.stop - s.start == 5 and layout.n == em.N_FILTER + 5
    from ggins.analysis.consistency import run
    r = run(sc, log=lambda msg: None)
    assert r.counts["gradient_map"][1] == 0 and r.counts["gradient_map"][0] >= 3
    P0 = r.P[0][s, s]
    np.testing.assert_allclose(P0, np.eye(5) * (0.3e-9) ** 2, rtol=1e-12)
    # the navigator's own transitions, and H
    from ggins.nav.aided import AidedNavigator
    from ggins.nav.navigator import Navigator
    nav = Navigator(0.1, 7.292115e-5, [6.4e6, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [1, 0, 0, 0])
    a = AidedNavigator(nav, sc.aiding)
    (block, Phi, Q), = [t for t in a._own_transitions(2.0) if t[0] == s]
    np.testing.assert_allclose(Phi, np.eye(5) * math.exp(-2.0 / 25.0), rtol=1e-12)
    np.testing.assert_allclose(Q, np.eye(5) * (0.3e-9) ** 2 * (1 - math.exp(-4.0 / 25.0)), rtol=1e-9)
    x = r.truth[3]
    from ggins.analysis.consistency import _report
    _, H = a.measurements["gradient_map"].residual(_report(x[None])[0], np.zeros(6))
    np.testing.assert_array_equal(H[:, s], np.eye(5))
    with pytest.raises(ValueError, match="both"):
        GradientMapAiding(path="m.nc", map_error_sigma=0.3)


@pytest.mark.slow
def test_a_short_monte_carlo_over_the_rough_region(maps):
    """4 runs of 60 s on two Dask workers: the horizontal ANEES inside its band, no
    false fix, the DRMS within 1.5× the CRLB at the end, and the map used."""
    sc = load("mapnav_rough")
    res = mn.monte_carlo(sc, 4, SPEC, maps, duration=60.0, progress=False)
    doc = res.to_json()
    lo, hi = doc["anees"]["horizontal"]["band_95"]
    assert lo < doc["anees"]["horizontal"]["time_mean"] < hi
    assert doc["false_fix"]["runs"] == 0
    assert doc["final"]["drms_over_crlb"] < 1.5
    assert doc["measurements"]["gradient_map"]["accepted"] > 4 * 50
