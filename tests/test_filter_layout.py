"""The aided filter's state layout (ggins.nav.error_model.FilterLayout)."""
import numpy as np
import pytest

from ggins.nav import error_model as em
from ggins.nav.measurements import BaroAltitude, GnssPosition, StarTracker


def test_the_default_layout_is_the_27_states_and_the_baro_bias():
    lay = em.FilterLayout()
    assert lay == em.DEFAULT_LAYOUT and lay.n == em.N_FILTER == 28
    assert lay["BH"] == em.BH and lay["ERROR"] == slice(0, em.N)
    assert np.array_equal(lay.dynamic_index, np.arange(em.N))


def test_a_block_is_appended_after_the_baro_bias_and_can_be_dynamic():
    lay = em.DEFAULT_LAYOUT.with_block("CAL", 36, dynamic=True).with_block("MAP", 5)
    assert lay.n == 28 + 36 + 5 and lay["CAL"] == slice(28, 64) and lay["MAP"] == slice(64, 69)
    assert lay["BH"] == em.BH                         # never moves
    assert np.array_equal(lay.dynamic_index, np.r_[np.arange(27), np.arange(28, 64)])
    assert "MAP" in lay and "XYZ" not in lay and lay != em.DEFAULT_LAYOUT


@pytest.mark.parametrize("blocks, dynamic", [((("BH", 1),), ()), ((("A", 0),), ()),
                                             ((("A", 2), ("A", 3)), ()), ((("A", 2),), ("B",))])
def test_a_bad_layout_is_refused(blocks, dynamic):
    with pytest.raises(ValueError, match="FilterLayout"):
        em.FilterLayout(blocks, dynamic)
    with pytest.raises(KeyError, match="no block 'B'"):
        em.DEFAULT_LAYOUT["B"]


def test_measurements_build_their_jacobian_with_the_layouts_size():
    lay = em.DEFAULT_LAYOUT.with_block("X", 4)
    x = np.r_[np.zeros(3), 1.0, 0, 0, 0, 6378137.0 + 100.0, 0, 0, np.zeros(6)]
    for m in (BaroAltitude(0.5, lay), GnssPosition(1.0, lay), StarTracker(1e-5, lay)):
        z = (100.0,) if m.size == 1 else x[7:10] if m.size == 3 else (1.0, 0.0, 0.0, 0.0)
        y, H = m.residual(x, z)
        assert H.shape == (len(y), lay.n) and not H[:, lay["X"]].any()
        y0, H0 = type(m)(m.sigma).residual(x, z)       # the default layout: the same columns
        assert np.array_equal(H[:, :em.N_FILTER], H0) and np.array_equal(y, y0)
