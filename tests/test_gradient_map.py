"""The gradient map: interpolation against the analytic field, the file and its refusals,
the map-error model, and the prisms against the point-mass limit (their closed form
against harmonica is in tests/test_mapnav_field.py)."""
import math

import numpy as np
import pytest

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")
pytest.importorskip("scipy")

from ggins.physics import gradient_map as gm  # noqa: E402
from ggins.physics.earth import C_en, ecef_to_geodetic, geodetic_to_ecef  # noqa: E402
from ggins.physics.gravity import BuriedMass  # noqa: E402

E = gm.EOTVOS
LAT0, LON0 = 45.0, 10.0
FIELD = gm.AnomalyField(masses=(BuriedMass(45.02, 10.01, 6000.0, 5e14),
                                BuriedMass(44.97, 9.97, 4000.0, -2e14)))


@pytest.fixture(scope="module")
def small():
    """A 7 × 7 map for the file tests."""
    lat, lon = gm.grid(LAT0, LON0, 3000.0, 500.0)
    return gm.sample(FIELD, lat, lon, [900.0, 1100.0])


@pytest.fixture(scope="module")
def gmap():
    lat, lon = gm.grid(LAT0, LON0, 20000.0, 500.0)
    return gm.sample(FIELD, lat, lon, [900.0, 1100.0])


def _points(n, seed=1):
    rng = np.random.default_rng(seed)
    return [(math.radians(LAT0 + rng.uniform(-0.08, 0.08)), math.radians(LON0 + rng.uniform(-0.11, 0.11)),
             rng.uniform(900.0, 1100.0)) for _ in range(n)]


def _analytic_gradient(lat, lon, h, step=5.0):
    """∂ΔT/∂(n, e, d) of the field itself, NED components followed along a displacement
    (central differences through ECEF: an independent path from the map's)."""
    def at(d):
        r = geodetic_to_ecef(lat, lon, h) + C_en(lat, lon) @ d
        return FIELD.anomaly(*ecef_to_geodetic(r))[0]
    return np.column_stack([(at(step * e) - at(-step * e)) / (2 * step) for e in np.eye(3)])


def test_the_field_is_strong_and_traceless(gmap):
    peak = np.abs(gmap.values).max()
    assert 50 * E < peak < 1000 * E                        # tens to hundreds of E
    assert np.abs(gmap.values[..., 0] + gmap.values[..., 3] + gmap.values[..., 5]).max() < 1e-9 * peak


def test_interpolation_against_the_analytic_field(gmap):
    """Measured at 500 m spacing, masses 5-7 km below the flight: value ≤ 0.007 E,
    gradient ≤ 7e-5 E/m (of ~0.03 E/m); the bounds leave a factor ~3."""
    worst_v = worst_g = 0.0
    for lat, lon, h in _points(25):
        v, g = gmap.anomaly(lat, lon, h)
        worst_v = max(worst_v, np.abs(v - FIELD.anomaly(lat, lon, h)[0]).max())
        worst_g = max(worst_g, np.abs(g - _analytic_gradient(lat, lon, h)).max())
    assert worst_v < 0.02 * E
    assert worst_g < 2e-4 * E


def test_a_single_height_extrapolates_with_the_tensor_symmetry():
    """One height: ∂T/∂d from the horizontal derivatives (T's third derivatives are
    symmetric) and ∂²T/∂d² = −∇²_h T; 50 m off the map's height the value holds to
    0.01 E (measured 0.005 E; first order alone left 0.058 E), where ignoring the
    height would be off by ~1 E."""
    lat, lon = gm.grid(LAT0, LON0, 20000.0, 500.0)
    single = gm.sample(FIELD, lat, lon, [1000.0])
    point = (math.radians(45.015), math.radians(10.005))
    v, g = single.anomaly(*point, 1050.0)
    truth = FIELD.anomaly(*point, 1050.0)[0]
    assert np.abs(v - truth).max() < 0.01 * E
    assert np.abs(FIELD.anomaly(*point, 1000.0)[0] - truth).max() > 0.5 * E
    np.testing.assert_allclose(g, _analytic_gradient(*point, 1050.0), atol=3e-4 * E)


def test_a_truths_field_gives_its_anomalies():
    from ggins.physics.gravity import GravityField, PointMass
    points = np.radians([[45.0, 10.0], [45.03, 9.99]])
    truth = gm.AnomalyField.of(GravityField(anomalies=FIELD.masses))
    np.testing.assert_array_equal(truth.anomaly(points[:, 0], points[:, 1], 1000.0),
                                  FIELD.anomaly(points[:, 0], points[:, 1], 1000.0))
    with pytest.raises(ValueError, match="normal field is a ZonalEarth, got a PointMass"):
        gm.AnomalyField.of(GravityField(base=PointMass()))


def test_outside_the_map_is_refused(gmap):
    lat, lon = math.radians(LAT0), math.radians(LON0)
    assert gmap.outside(lat, lon, 1000.0) is None
    assert "outside the map" in gmap.outside(lat + math.radians(0.2), lon, 1000.0)
    assert "height 1200.0 m" in gmap.outside(lat, lon, 1200.0)


def test_the_normal_field_adds_its_vertical_gradient(gmap):
    lat, lon = math.radians(LAT0), math.radians(LON0)
    T, dT = gmap.tensor(lat, lon, 1000.0)
    anomaly, danomaly = gmap.anomaly(lat, lon, 1000.0)
    normal, dnormal = T - anomaly, dT - danomaly
    # T_dd of the normal field ≈ 2 GM/r³ ≈ 3080 E, falling with height by 3 T_dd / r
    assert 3000 * E < normal[5] < 3200 * E
    assert dnormal[5, 2] == pytest.approx(3 * normal[5] / 6.37e6, rel=0.01)


# ------------------------------------------------------------------------ the file
def test_the_file_round_trips(small, tmp_path):
    path = tmp_path / "map.nc"
    small.to_netcdf(path)
    back = gm.load(path)
    np.testing.assert_allclose(back.values, small.values, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(back.lat, small.lat)
    assert back.provenance == small.provenance and back.error == small.error
    with xr.open_dataset(path, engine="h5netcdf") as ds:     # what another tool sees
        assert ds["T_dd"].attrs["units"] == "E" and ds["lat"].attrs["units"] == "degrees_north"


def _broken(small, tmp_path, edit):
    path = tmp_path / "good.nc"
    small.to_netcdf(path)
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        ds = edit(ds.load())
    bad = tmp_path / "bad.nc"
    ds.to_netcdf(bad, engine="h5netcdf")
    return bad


def _set(name, index, value):
    def edit(ds):
        data = ds[name].values.copy()
        data[index] = value
        ds[name] = (ds[name].dims, data, ds[name].attrs)
        return ds
    return edit


def _units(name, unit):
    def edit(ds):
        ds[name].attrs["units"] = unit
        return ds
    return edit


@pytest.mark.parametrize("edit, message", [
    (lambda ds: ds.drop_vars("T_ed"), "no variable T_ed"),
    (_units("T_nn", "mE"), "T_nn in 'mE', expected 'E'"),
    (_units("lat", "radians"), "axis lat in 'radians'"),
    (_set("T_ne", (0, 3, 4), np.nan), "non-finite values, the first T_ne"),
    (lambda ds: ds.assign(T_dd=-ds["T_dd"]), "traceless"),
    (lambda ds: ds.assign(**{f"T_{c}": ds[f"T_{c}"] * 1e9 for c in gm.COMPONENTS}), "wrong units?"),
    (lambda ds: ds.isel(lon=slice(None, None, -1)), "axis lon must be strictly ascending"),
    (lambda ds: ds.assign_coords(lat=ds.lat + 60.0), "axis lat spans"),
    (lambda ds: ds.isel(lat=slice(0, 3)), "at least 4 × 4 nodes"),
])
def test_a_bad_map_is_refused(small, tmp_path, edit, message):
    bad = _broken(small, tmp_path, edit)
    with pytest.raises(ValueError, match="gradient map .*bad.nc: ") as info:
        gm.load(bad)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_not_a_netcdf_file_is_refused(tmp_path):
    path = tmp_path / "map.nc"
    path.write_text("not a map")
    with pytest.raises(ValueError, match="not a readable NetCDF file"):
        gm.load(path)


# ------------------------------------------------------------------- map errors
def test_map_errors_are_traceless_with_the_stated_statistics():
    err = gm.MapError(white=0.1 * E, correlated=0.3 * E, length=2000.0)
    e = err.draw((1, 200, 200), (500.0, 500.0), np.random.default_rng(3))
    assert np.abs(e[..., 0] + e[..., 3] + e[..., 5]).max() < 1e-24
    ne = e[0, :, :, 1]
    assert ne.std() == pytest.approx(math.hypot(0.1, 0.3) * E, rel=0.1)
    # lag-one correlation of the correlated part: ρ = e^(−500/2000) = 0.78, diluted by white
    lag = np.mean(ne[:, 1:] * ne[:, :-1]) / ne.var()
    assert lag == pytest.approx(0.09 / 0.10 * math.exp(-0.25), abs=0.05)
    assert err.along_track(200.0) == (0.3 * E, 10.0)


def test_a_map_with_errors_differs_by_them():
    lat, lon = gm.grid(LAT0, LON0, 5000.0, 500.0)
    err = gm.MapError(white=0.1 * E)
    clean = gm.sample(FIELD, lat, lon, [1000.0])
    noisy = gm.sample(FIELD, lat, lon, [1000.0], error=err, rng=np.random.default_rng(0))
    d = (noisy.values - clean.values)[..., 1]
    assert d.std() == pytest.approx(0.1 * E, rel=0.3)


# ------------------------------------------------------------------- the prisms
def test_a_small_prism_is_a_point_mass_and_the_rough_region_is_rough():
    """The prism's signs: a 100 m cube 3 km down against the same mass as a point, to
    the prism's own O((s/r)²) departure; then the rough region's size."""
    s, depth, rho = 100.0, 3000.0, 2000.0
    prism = gm.AnomalyField(prisms=(gm.Prism(LAT0, LON0, s, s, depth - s / 2, depth + s / 2, rho),))
    point = gm.AnomalyField(masses=(BuriedMass(LAT0, LON0, depth, rho * s**3),))
    lat, lon, h = np.radians([45.0, 45.01, 44.99]), np.radians([10.0, 10.013, 9.98]), [1000.0, 500.0, 1500.0]
    a, b = prism.anomaly(lat, lon, h), point.anomaly(lat, lon, h)
    assert np.abs(a - b).max() < 1e-3 * np.abs(b).max()
    rough = gm.rough_field(LAT0, LON0)
    glat, glon = gm.grid(LAT0, LON0, 40000.0, 1000.0)
    values = gm.sample(rough, glat, glon, [1000.0]).values
    assert 50 * E < np.abs(values).max() < 1000 * E
