"""The rough region in the truth: the prisms' closed form (ggins.physics.gravity.
prism_field) against harmonica, an independent implementation, and against its own
derivatives; the truth's field over prisms; the map scenario's bodies are the rough
region's."""
import math

import numpy as np
import pytest

from ggins.physics import gravity
from ggins.physics.earth import geodetic_to_ecef

PRISM = gravity.Prism(45.0, 10.0, 4000.0, 6000.0, 800.0, 3000.0, 250.0)
BASE = gravity.ZonalEarth()


def _enu_points(n, seed=1):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-8000, 8000, n), rng.uniform(-8000, 8000, n),
                            rng.uniform(200, 3000, n)])


def test_the_prism_gradient_is_the_derivative_of_its_attraction():
    """T against central differences of g' (±1 m: g' is smooth to ~1e-9 of itself there),
    both from the closed form; symmetric and traceless outside the body."""
    origin, M = PRISM.frame(BASE)
    r = origin + _enu_points(20) @ M.T
    _, T = gravity.prism_field(PRISM, origin, M, r)
    step = 1.0
    num = np.stack([(gravity.prism_field(PRISM, origin, M, r + step * e, False)[0]
                     - gravity.prism_field(PRISM, origin, M, r - step * e, False)[0]) / (2 * step)
                    for e in np.eye(3)], -1)                      # num[n, i, j] = ∂g_i/∂x_j
    assert np.abs(num - T).max() < 1e-6 * np.abs(T).max()
    assert np.abs(T - np.swapaxes(T, 1, 2)).max() == 0.0
    assert np.abs(np.trace(T, axis1=1, axis2=2)).max() < 1e-9 * np.abs(T).max()


def test_a_small_prism_attracts_as_a_point_mass():
    s, depth, rho = 50.0, 2000.0, 2500.0
    p = gravity.Prism(45.0, 10.0, s, s, depth - s / 2, depth + s / 2, rho)
    point = gravity.GravityField(BASE, (gravity.BuriedMass(45.0, 10.0, depth, rho * s**3),), 0.0)
    box = gravity.GravityField(BASE, (), 0.0, (p,))
    r = geodetic_to_ecef(np.radians([45.0, 45.01]), np.radians([10.0, 9.99]), np.array([1000.0, 300.0]))
    ga, Ta = box.gravitation(r)
    gb, Tb = point.gravitation(r)
    ga, Ta = ga - BASE.gravitation(r)[0], Ta - BASE.gravitation(r)[1]
    gb, Tb = gb - BASE.gravitation(r)[0], Tb - BASE.gravitation(r)[1]
    assert np.abs(ga - gb).max() < 1e-3 * np.abs(gb).max()
    assert np.abs(Ta - Tb).max() < 2e-3 * np.abs(Tb).max()


def test_the_truth_field_over_prisms_differences_its_offsets():
    """offset_differences (what the gradiometer's pairs see) against the field's own
    gravitation at the shifted points, over prisms."""
    field = gravity.GravityField(BASE, (), gravity.OMEGA_E, (PRISM,))
    origin, M = PRISM.frame(BASE)
    r = origin + _enu_points(5) @ M.T
    d = np.random.default_rng(2).normal(0.0, 0.1, (5, 4, 3))
    diff = field.offset_differences(r, d)
    shifted = field.gravitation((r[:, None, :] + d).reshape(-1, 3), False)[0].reshape(d.shape)
    direct = shifted - field.gravitation(r, False)[0][:, None, :]
    assert np.abs(diff - direct).max() < 1e-14          # direct subtraction of ~10 m/s²: ~2e-15


def test_the_prism_refuses_bad_sizes():
    with pytest.raises(ValueError, match="bottom > top"):
        gravity.Prism(45.0, 10.0, 100.0, 100.0, 500.0, 400.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        gravity.Prism(45.0, 10.0, math.nan, 100.0, 400.0, 500.0, 1.0)


def test_the_map_scenarios_fly_the_rough_and_the_flat_regions():
    """The truth's [earth] of mapnav_rough is rough_field(45, 10), body for body (the map
    is made from the scenario, so they cannot drift apart); mapnav_flat has no bodies."""
    pytest.importorskip("scipy")
    from ggins.master.scenario import load
    from ggins.physics import gradient_map as gm
    rough, flat = load("mapnav_rough"), load("mapnav_flat")
    assert gm.AnomalyField.of(rough.field) == gm.rough_field(45.0, 10.0)
    assert not flat.field.anomalies and not flat.field.prisms
    assert rough.trajectory == flat.trajectory


def test_ggsensor_refuses_a_field_with_prisms():
    from ggins.physics.gradiometer import Gradiometer
    from ggins.physics.sensor import parameters_of
    with pytest.raises(ValueError, match="prisms"):
        parameters_of(gravity.GravityField(BASE, (), gravity.OMEGA_E, (PRISM,)), Gradiometer(), 0.01)


@pytest.mark.slow
def test_the_prism_closed_form_is_harmonicas():
    """harmonica.prism_gravity (numba; compiled on first use: ~35 s) on the prism's own
    east-north-up axes. Its g_z and its g_ez, g_nz are taken downward."""
    harmonica = pytest.importorskip("harmonica")
    origin, M = PRISM.frame(BASE)
    enu = _enu_points(50)
    g, T = gravity.prism_field(PRISM, origin, M, origin + enu @ M.T)
    g, T = g @ M, np.einsum("ji,njk,kl->nil", M, T, M)             # back to ENU
    box = [-2000.0, 2000.0, -3000.0, 3000.0, -3000.0, -800.0]
    h = {f: harmonica.prism_gravity(tuple(enu.T), [box], [PRISM.density], field=f)
         for f in ("g_e", "g_n", "g_z", "g_ee", "g_nn", "g_zz", "g_en", "g_ez", "g_nz")}
    ref_g = np.column_stack([h["g_e"], h["g_n"], -h["g_z"]]) * 1e-5          # mGal
    ref_T = np.array([[h["g_ee"], h["g_en"], -h["g_ez"]], [h["g_en"], h["g_nn"], -h["g_nz"]],
                      [-h["g_ez"], -h["g_nz"], h["g_zz"]]]).transpose(2, 0, 1) * 1e-9   # E
    assert np.abs(g - ref_g).max() < 1e-10 * np.abs(ref_g).max()     # measured 1.8e-13
    assert np.abs(T - ref_T).max() < 1e-9 * 1e-9                     # measured 6.5e-12 E
