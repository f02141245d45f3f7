"""Acquisition by a batch profile match (ggins.nav.acquisition): a 1 km start error
found over the rough region from the truth's own gradients, and its two failure modes
(no fit: a map without the truth's anomaly; two fits: a profile too noisy for the map),
and the flat control, which the normal field alone still informs."""
import math

import numpy as np
import pytest

pytest.importorskip("scipy")

from ggins.nav.acquisition import profile_match  # noqa: E402
from ggins.physics import gradient_map as gm  # noqa: E402
from ggins.physics.earth import C_en, ecef_to_geodetic  # noqa: E402
from ggins.physics.trajectory import Loiter  # noqa: E402

E = gm.EOTVOS
SIGMA = 0.15 * E                  # the 0.1 E map plus a sample's instrument noise, rounded up


@pytest.fixture(scope="module")
def profile():
    """60 s of the mapnav loiter, one sample per second: the true positions and the
    truth's T on ECEF axes (the rough field, exactly), with 0.1 E of noise."""
    field = gm.rough_field(45.0, 10.0)
    kin = Loiter().kinematics(np.arange(60.0), 7.292115e-5)
    lat, lon, h = ecef_to_geodetic(kin.r_e)
    T_n = gm.tensor(field.anomaly(lat, lon, h)) + np.array(
        [gm.tensor(gm.normal_tensor(field.base, a, b, c)[0]) for a, b, c in zip(lat, lon, h)])
    rng = np.random.default_rng(5)
    noise = gm.tensor(rng.normal(0.0, 0.1 * E, (60, 6)))
    C = C_en(lat, lon)
    T_e = np.einsum("nij,njk,nlk->nil", C, T_n + noise, C)
    return field, lat, lon, h, T_e


def _shifted(lat, lon, h, dn, de):
    M, N = gm.radii(lat[0])
    return lat + dn / (M + h), lon + de / ((N + h) * np.cos(lat))


def _map(field, white=0.0):
    la, lo = gm.grid(45.0, 10.0, 40000.0, 500.0)
    return gm.sample(field, la, lo, [950.0, 1100.0], gm.MapError(white=white),
                     rng=np.random.default_rng(1))


def test_a_1_km_start_error_is_found_over_the_rough_region(profile):
    field, lat, lon, h, T_e = profile
    dn, de = 700.0, -650.0                                   # |δ| = 955 m
    fix = profile_match(_map(field, 0.1 * E), *_shifted(lat, lon, h, dn, de), h, T_e, SIGMA,
                        radius=1500.0, step=100.0)
    assert fix.ok, fix.why
    assert math.hypot(fix.offset[0] - dn, fix.offset[1] - de) < 20.0
    assert fix.cost < 2.0 * fix.expected
    assert fix.evaluations == (31 * 31 + 21 * 21) * 60


def test_a_wrong_map_fits_nowhere_and_a_noisy_profile_fits_twice(profile):
    field, lat, lon, h, T_e = profile
    la, lo = _shifted(lat, lon, h, 700.0, -650.0)
    flat = profile_match(_map(gm.flat_field()), la, lo, h, T_e, SIGMA, radius=1000.0, step=250.0)
    assert not flat.ok and "fits nowhere" in flat.why          # the profile has the anomaly
    other = gm.AnomalyField(masses=field.masses)              # the prisms missing from the map
    wrong = profile_match(_map(other), la, lo, h, T_e, SIGMA, radius=1000.0, step=250.0)
    assert not wrong.ok and "fits nowhere" in wrong.why
    # A profile too short and too noisy for the map: one sample with 100 E of error
    # fits every offset within the search as well.
    lone = profile_match(_map(field), la[:1], lo[:1], h[:1], T_e[:1], 100 * E,
                         radius=1000.0, step=250.0)
    assert not lone.ok and "two fits" in lone.why


def test_the_flat_control_is_not_information_free(profile):
    """A flat truth over a flat map: the normal field's turn with position (T_dd/R ≈
    5e-4 E/m) alone places 10 samples with 0.1 E of noise to ~100 m of a 955 m error."""
    field, lat, lon, h, _ = profile
    la, lo = _shifted(lat[:10], lon[:10], h[:10], 700.0, -650.0)
    C = C_en(lat[:10], lon[:10])
    normal = np.array([gm.tensor(gm.normal_tensor(field.base, a, b, c)[0])
                       for a, b, c in zip(lat[:10], lon[:10], h[:10])])
    noise = gm.tensor(np.random.default_rng(9).normal(0.0, 0.1 * E, (10, 6)))
    T_e = np.einsum("nij,njk,nlk->nil", C, normal + noise, C)
    fix = profile_match(_map(gm.flat_field()), la, lo, h[:10], T_e, SIGMA, radius=1000.0, step=100.0)
    assert math.hypot(fix.offset[0] - 700.0, fix.offset[1] + 650.0) < 300.0


def test_the_fix_knows_its_own_covariance(profile):
    """40 noise draws on a 20-sample profile over an error-free map: the fixes scatter
    as their own covariance (2 A⁻¹ of J's fitted quadratic) says: the mean of
    d̂ᵀ C⁻¹ d̂ is χ²(2)'s 2 (95 % band of 40 draws: [1.4, 2.7]), and the trace agrees."""
    field, lat, lon, h, _ = profile
    gmap = _map(field)
    n = 20
    T_n = gm.tensor(field.anomaly(lat[:n], lon[:n], h[:n])) + np.array(
        [gm.tensor(gm.normal_tensor(field.base, a, b, c)[0]) for a, b, c in zip(lat[:n], lon[:n], h[:n])])
    C = C_en(lat[:n], lon[:n])
    rng = np.random.default_rng(11)
    d2, offsets, covs = [], [], []
    for _ in range(40):
        noise = gm.tensor(rng.normal(0.0, 0.1 * E, (n, 6)))
        T_e = np.einsum("nij,njk,nlk->nil", C, T_n + noise, C)
        fix = profile_match(gmap, lat[:n], lon[:n], h[:n], T_e, 0.1 * E, radius=200.0, step=100.0)
        assert fix.ok, fix.why
        d2.append(fix.offset @ np.linalg.solve(fix.covariance, fix.offset))
        offsets.append(fix.offset)
        covs.append(fix.covariance)
    assert 1.4 < np.mean(d2) < 2.7
    ratio = np.trace(np.cov(np.array(offsets).T)) / np.trace(np.mean(covs, 0))
    assert 0.6 < ratio < 1.6
    assert 0.05 < math.sqrt(np.trace(np.mean(covs, 0))) < 2.0      # metres, not the grid's
