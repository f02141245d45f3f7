"""The map error the filter sees: the white node error through the map's own
interpolation (``gradient_map.seen_white_error``, by its cardinal weights) against a
direct simulation (maps of pure white error, interpolated along random tracks); the
first-order Gauss–Markov fit; the scenario's derived states; R without the map's error
when the states carry it; and each Monte-Carlo run's own map draw."""
import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("xarray")

from ggins.analysis import mapnav as mn  # noqa: E402
from ggins.master.scenario import load  # noqa: E402
from ggins.physics import gradient_map as gm  # noqa: E402

E = gm.EOTVOS
HEIGHTS, FLIGHT, STEP = (950.0, 1100.0), (1000.0, 1050.0), 200.0
FLOWN = tuple(1000.0 + 50.0 * (i + 0.5) / 4 for i in range(4))      # FLIGHT's midpoints


@pytest.fixture(scope="module")
def seen():
    return gm.seen_white_error(500.0, HEIGHTS, FLOWN, STEP, tracks=8, lags=8)


def _simulated(maps=16, tracks=300, lags=8, seed=7):
    """σ (6,) and ρ (lags + 1, 6) of the interpolated error of maps of unit white node
    error (``MapError.draw``), sampled every STEP m along straight tracks of random start,
    heading and height in FLIGHT."""
    rng = np.random.default_rng(seed)
    lat, lon = gm.grid(45.0, 10.0, 14000.0, 500.0)
    M, N = gm.radii(math.radians(45.0))
    acc = np.zeros((lags + 1, 6))
    for _ in range(maps):
        m = gm.sample(gm.flat_field(), lat, lon, HEIGHTS, gm.MapError(white=E), rng=rng)
        th = rng.uniform(0.0, 2 * math.pi, tracks)
        p0 = rng.uniform(-3000.0, 3000.0, (tracks, 2))
        s = np.arange(lags + 1) * STEP
        n, e = p0[:, :1] + np.cos(th)[:, None] * s, p0[:, 1:] + np.sin(th)[:, None] * s
        la = math.radians(45.0) + n / M
        lo = math.radians(10.0) + e / (N * math.cos(math.radians(45.0)))
        h = np.repeat(rng.uniform(*FLIGHT, tracks), lags + 1)
        v = m.anomaly_values(la.ravel(), lo.ravel(), h).reshape(tracks, lags + 1, 6) / E
        acc += np.einsum("tc,tlc->lc", v[:, 0], v)
    acc /= maps * tracks
    return np.sqrt(acc[0]), acc / acc[0]


def test_the_seen_error_is_that_of_interpolated_white_maps(seen):
    """σ of the seen error is 0.66 of the node error (the spline and the Hermite in
    height average nodes), correlated 0.79 and 0.35 one and two samples (200 m) on,
    then nothing: the cardinal weights against 6000 simulated tracks."""
    sigma, rho = _simulated()
    np.testing.assert_allclose(seen.sigma, sigma, rtol=0.05)
    np.testing.assert_allclose(seen.rho[:6, :5].mean(1), rho[:6, :5].mean(1), atol=0.03)
    assert 0.6 < seen.sigma[0] < 0.72 and 0.75 < seen.rho[1, 0] < 0.83   # not the node's 1, 0
    S_seen = 1 + 2 * seen.rho[1:, :5].mean(1).sum()        # what the fit keeps
    S_sim = 1 + 2 * rho[1:, :5].mean(1).sum()
    assert S_seen == pytest.approx(S_sim, abs=0.2) and 2.7 < S_seen < 3.4


def test_the_first_order_fit_keeps_the_variance_and_the_sum_of_the_correlations(seen):
    """An AR(1) sequence is fitted exactly; white is white; the seen error's fit has its
    σ and S = (1 + a)/(1 − a) and says how far its shape is from first order."""
    a = 0.6
    ar1 = gm.SeenError(STEP, np.full(6, 2.0), np.tile(a ** np.arange(40.0)[:, None], 6))
    sigma, fit, misfit = ar1.first_order()
    assert sigma == pytest.approx(2.0) and fit == pytest.approx(a, abs=1e-6) and misfit < 1e-6
    white = gm.SeenError(STEP, np.ones(6), np.eye(5, 6)[:, :1].repeat(6, 1))
    assert white.first_order()[1] == 0.0
    sigma, fit, misfit = seen.first_order()
    S = 1 + 2 * seen.rho[1:, :5].mean(1).sum()
    assert (1 + fit) / (1 - fit) == pytest.approx(S, rel=1e-9)
    assert sigma == pytest.approx(np.sqrt(np.mean(seen.sigma[:5] ** 2)))
    assert misfit > 0.2                          # smoother than first order: said, not hidden


def test_the_scenarios_states_are_derived_from_the_map_and_the_speed():
    """mapnav_flat over a 0.1 E, 500 m map at 200 m/s, matched every second: the states'
    σ is the seen σ, τ = interval/ln(1/a); a correlated part alone gives its own
    τ = length/speed; --white-map-r's model has no states."""
    sc = load("mapnav_flat")
    spec = mn.MapSpec()
    model = mn.map_error_model(sc, spec)
    assert model.sigma_E == pytest.approx(model.seen_sigma_E) and 0.06 < model.sigma_E < 0.072
    assert 1.2 < model.tau_s < 1.8
    g = mn.with_map(sc, "m.nc", spec).aiding.gradient_map
    assert (g.map_error_sigma, g.map_error_tau) == (model.sigma_E, model.tau_s)
    corr = mn.map_error_model(sc, dataclasses.replace(spec, white_E=0.0, correlated_E=0.3,
                                                      length=4000.0))
    assert corr.sigma_E == pytest.approx(0.3) and corr.tau_s == pytest.approx(20.0, rel=1e-9)
    g = mn.with_map(sc, "m.nc", spec, states=False).aiding.gradient_map
    assert (g.map_error_sigma, g.map_error_tau) == (0.0, 0.0)
    assert mn.with_map(sc, "m.nc").aiding.gradient_map.map_error_sigma == 0.0


def test_with_map_error_states_R_holds_the_instrument_only():
    from ggins.nav.aided import filter_layout
    from ggins.nav.measurements import GradientMapMatch
    sc = mn.with_map(load("mapnav_flat"), "m.nc", mn.MapSpec())
    lat, lon = gm.grid(45.0, 10.0, 3000.0, 500.0)
    m = gm.sample(gm.flat_field(), lat, lon, HEIGHTS, gm.MapError(white=0.1 * E),
                  rng=np.random.default_rng(0))
    x = np.r_[np.zeros(3), 1.0, np.zeros(3), gm.geodetic_to_ecef(math.radians(45.0), math.radians(10.0), 1000.0),
              np.zeros(6)]
    states = GradientMapMatch(m, np.zeros((6, 6)), layout=filter_layout(sc.aiding))
    plain = GradientMapMatch(m, np.zeros((6, 6)))
    np.testing.assert_array_equal(states.covariance(x), np.zeros((5, 5)))
    np.testing.assert_allclose(np.diag(plain.covariance(x)), np.full(5, (0.1 * E) ** 2))


def test_each_run_flies_its_own_draw_of_the_map_error(tmp_path):
    """Seeds give different error draws over the same field (the field sampled once)."""
    sc = load("mapnav_flat")
    spec = mn.MapSpec(extent=4000.0, spacing=500.0)
    a = gm.load(mn.map_for(sc, spec, tmp_path))
    b = gm.load(mn.map_for(sc, dataclasses.replace(spec, seed=1), tmp_path))
    d = (a.values - b.values)[..., :5] / E
    assert np.std(d) / math.sqrt(2) == pytest.approx(0.1, abs=0.01)    # two draws of 0.1 E
    clean = gm.load(mn.map_for(sc, dataclasses.replace(spec, white_E=0.0), tmp_path))
    assert np.abs(clean.values).max() == 0.0


def test_the_slope_of_the_white_error_is_that_of_interpolated_white_maps():
    """σ of ∂ε/∂n, ∂ε/∂e by the cardinal weights against central differences of 8
    simulated white maps at 4000 points (0.1 E map, 500 m, at 1025 m): 2.2e-4 E/m."""
    derived = 0.1 * gm.white_slope_sigma(500.0, HEIGHTS, (1025.0,), points=8)[0]   # (3, 6) [E/m]
    rng = np.random.default_rng(3)
    lat, lon = gm.grid(45.0, 10.0, 12000.0, 500.0)
    M, N = gm.radii(math.radians(45.0))
    k = N * math.cos(math.radians(45.0))
    slopes = []
    for _ in range(8):
        m = gm.sample(gm.flat_field(), lat, lon, HEIGHTS, gm.MapError(white=0.1 * E), rng=rng)
        p = rng.uniform(-3000.0, 3000.0, (500, 2))
        la, lo, h = math.radians(45.0) + p[:, 0] / M, math.radians(10.0) + p[:, 1] / k, np.full(500, 1025.0)
        d = 2.0
        slopes.append(np.stack([(m.anomaly_values(la + d / M, lo, h) - m.anomaly_values(la - d / M, lo, h)) / (2 * d),
                                (m.anomaly_values(la, lo + d / k, h) - m.anomaly_values(la, lo - d / k, h)) / (2 * d)]))
    simulated = np.concatenate(slopes, 1).std(1) / E                         # (2, 6)
    np.testing.assert_allclose(derived[:2, :5], simulated[:, :5], rtol=0.1)
    assert 1.8e-4 < derived[0, 0] < 2.6e-4


def test_the_measurement_takes_the_fields_slope_not_the_maps_error_slope():
    """Over a flat region the spline's slope is its white error's, and the signal slope
    keeps under 5 % of its power; over the rough region it keeps the spline's slope to a
    few per cent (its direction exactly)."""
    lat, lon = gm.grid(45.0, 10.0, 12000.0, 500.0)
    rng = np.random.default_rng(4)
    flat = gm.sample(gm.flat_field(), lat, lon, HEIGHTS, gm.MapError(white=0.1 * E), rng=rng)
    rough = gm.sample(gm.rough_field(45.0, 10.0), lat, lon, HEIGHTS, gm.MapError(white=0.1 * E), rng=rng)
    pts = [(math.radians(45.0 + a), math.radians(10.0 + b), 1025.0)
           for a, b in rng.uniform(-0.03, 0.03, (20, 2))]
    raw = np.array([flat.anomaly(*p)[1] for p in pts])
    kept = np.array([flat.signal_slope(*p)[1] for p in pts])
    assert np.sum(kept**2) < 0.05 * np.sum(raw**2)
    for p in pts[:5]:
        v, g = rough.anomaly(*p)
        v2, g2 = rough.signal_slope(*p)
        np.testing.assert_array_equal(v, v2)
        w = np.linalg.norm(g2, axis=1) / np.linalg.norm(g, axis=1)
        assert np.all((0.9 < w) & (w <= 1.0)) and np.mean(w) > 0.97, w
        np.testing.assert_allclose(g2, g * w[:, None], rtol=1e-12)
    clean = gm.sample(gm.flat_field(), lat, lon, HEIGHTS)
    assert np.array_equal(clean.signal_slope(*pts[0])[1], clean.anomaly(*pts[0])[1])
