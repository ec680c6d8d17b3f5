"""Shape-factor classes (paper Table 1) and P(ζ) (spec §6)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import compare
from compare import config


def test_regular_polygon_reference_values():
    assert config.ZETA_HEXAGON == pytest.approx(1.10266, abs=1e-5)
    assert config.ZETA_SQUARE == pytest.approx(1.27324, abs=1e-5)
    assert config.ZETA_PENTAGON == pytest.approx(1.15633, abs=1e-5)
    triangle = 3.0 * math.sqrt(3.0) / math.pi  # (3/π) tan(π/3)
    for n, ref in ((3, triangle), (4, config.ZETA_SQUARE), (5, config.ZETA_PENTAGON),
                   (6, config.ZETA_HEXAGON)):
        assert config.zeta_regular_polygon(n) == pytest.approx(ref, rel=1e-15)
    # decreasing towards the circle
    z = [config.zeta_regular_polygon(n) for n in range(3, 50)]
    assert all(a > b for a, b in itertools.pairwise(z)) and z[-1] > 1.0
    with pytest.raises(ValueError, match=r"at least 3 sides, got n_sides=2"):
        config.zeta_regular_polygon(2)


def test_class_table_matches_paper_table_1():
    assert config.ZETA_CLASS_EDGES == (1.108, 1.125, 1.130, 1.135, 1.140, 1.160, 1.250)
    assert config.ZETA_CLASS_COLORS == ("yellow", "magenta", "cyan", "red", "green", "blue",
                                        "white", "black")
    labels = compare.zeta_class_labels()
    assert len(labels) == 8 and labels[0].startswith("G1") and "1.250" in labels[-1]


def test_zeta_class_on_and_around_every_edge():
    edges = np.array(config.ZETA_CLASS_EDGES)
    # an edge value belongs to the upper class, the float just below to the lower one
    np.testing.assert_array_equal(compare.zeta_class(edges), np.arange(2, 9))
    below = np.nextafter(edges, -np.inf)
    np.testing.assert_array_equal(compare.zeta_class(below), np.arange(1, 8))
    mids = 0.5 * (edges[1:] + edges[:-1])
    np.testing.assert_array_equal(compare.zeta_class(mids), np.arange(2, 8))


def test_zeta_class_reference_shapes_nan_and_shape():
    z = np.array([[config.ZETA_HEXAGON, config.ZETA_PENTAGON],
                  [config.ZETA_SQUARE, np.nan]])
    cls = compare.zeta_class(z)
    assert cls.shape == (2, 2)
    assert cls.dtype == np.int64
    np.testing.assert_array_equal(cls, [[1, 6], [8, 0]])
    np.testing.assert_array_equal(compare.zeta_class([np.inf, -np.inf, 1.0, 5.0]), [0, 0, 1, 8])
    with pytest.raises(ValueError, match=r"zeta must be an array of shape factors"):
        compare.zeta_class(["x"])


def test_distribution_integrates_to_one_and_drops_nan():
    rng = np.random.default_rng(0)
    z = 1.1 + rng.gamma(2.0, 0.02, 5000)
    z[::7] = np.nan
    d = compare.zeta_distribution(z)
    n_finite = int(np.isfinite(z).sum())
    assert d.n == n_finite
    assert d.counts.sum() == n_finite
    assert d.n_outside == 0
    assert d.integral() == pytest.approx(1.0, abs=1e-12)
    # fixed grid of width 0.005 starting at 1.0 (comparable between packings),
    # plus the G1/G2 class edge 1.108, which is off that grid and splits one bin
    # (was: a pure 0.005 grid, whose bin [1.105, 1.110) mixed G1 and G2 cells)
    assert d.edges[0] == pytest.approx(1.0)
    on_grid = np.isclose((d.edges - 1.0) / config.ZETA_BIN_WIDTH,
                         np.round((d.edges - 1.0) / config.ZETA_BIN_WIDTH), atol=1e-9)
    np.testing.assert_array_equal(d.edges[~on_grid], [1.108])
    np.testing.assert_allclose(np.diff(d.edges[on_grid]), config.ZETA_BIN_WIDTH, rtol=1e-9)
    np.testing.assert_allclose(d.centers, 0.5 * (d.edges[1:] + d.edges[:-1]))
    # the same density as numpy's
    ref, _ = np.histogram(z[np.isfinite(z)], bins=d.edges, density=True)
    np.testing.assert_allclose(d.density, ref, rtol=1e-12)
    df = d.to_dataframe()
    assert list(df.columns) == ["zeta_lo", "zeta_hi", "zeta", "count", "density"]
    assert len(df) == len(d.counts)


@pytest.mark.parametrize("width", [config.ZETA_BIN_WIDTH, config.ZETA_PLOT_BIN_WIDTH, 0.01])
def test_bins_never_straddle_a_class_edge(width):
    """Every class edge of paper Table 1 is a bin edge, so each bin holds one class."""
    edges = compare.zeta.zeta_bin_edges(1.0, 1.5, width)
    for e in config.ZETA_CLASS_EDGES:
        assert e in edges  # exactly, not to round-off
    # the class of a bin's left edge is the class of every value inside it
    lo, hi = edges[:-1], edges[1:]
    inner = lo + 0.999999 * (hi - lo)
    np.testing.assert_array_equal(compare.zeta_class(lo), compare.zeta_class(inner))
    # a value on an edge falls into the bin that starts there (half-open, as the classes)
    d = compare.zeta_distribution(np.array(config.ZETA_CLASS_EDGES), bins=edges)
    starts = np.flatnonzero(d.counts)
    np.testing.assert_allclose(edges[starts], config.ZETA_CLASS_EDGES)
    # G3-G5 (0.005 wide) are resolved: at least one bin each at the analysis width
    if width <= 0.005:
        cls = compare.zeta_class(lo)
        assert all((cls == k).sum() >= 1 for k in (3, 4, 5))


def test_default_bins_extend_to_outliers():
    z = np.array([1.10, 1.2, 1.73])  # beyond the default upper end 1.5
    d = compare.zeta_distribution(z)
    assert d.edges[-1] >= 1.73 and d.n_outside == 0
    assert d.integral() == pytest.approx(1.0, abs=1e-12)


def test_explicit_edges_and_int_bins():
    z = np.array([1.10, 1.11, 1.12, 1.13, 1.40])
    d = compare.zeta_distribution(z, bins=[1.1, 1.12, 1.14])
    assert d.n == 5 and d.n_outside == 1
    np.testing.assert_array_equal(d.counts, [2, 2])
    assert d.integral() == pytest.approx(4 / 5)
    d = compare.zeta_distribution(z, bins=3)
    assert d.edges[0] == 1.10 and d.edges[-1] == 1.40 and d.counts.sum() == 5
    d = compare.zeta_distribution(z, bins=4, range=(1.0, 1.2))
    assert d.n_outside == 1 and len(d.counts) == 4
    d = compare.zeta_distribution([1.2, 1.2], bins=2)
    assert d.integral() == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"bins": 0}, r"positive integer number of bins, got 0"),
        ({"bins": -3}, r"positive integer"),
        ({"bins": 2.5}, r"positive integer"),
        ({"bins": [1.2, 1.1]}, r"increasing"),
        ({"bins": [1.1]}, r"at least 2"),
        ({"bins": 4, "range": (1.2, 1.1)}, r"range must be finite"),
        ({"bins": "auto"}, r"bins must be None"),
    ],
)
def test_distribution_bad_bins(kwargs, match):
    with pytest.raises(ValueError, match=match):
        compare.zeta_distribution([1.1, 1.2], **kwargs)


def test_distribution_of_nothing():
    d = compare.zeta_distribution([np.nan, np.nan])
    assert d.n == 0 and d.counts.sum() == 0 and d.integral() == 0.0
    with pytest.raises(ValueError, match=r"no finite ζ values; pass range="):
        compare.zeta_distribution([np.nan], bins=5)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.integers(1, 300),
              elements=st.one_of(st.floats(1.0, 3.0), st.just(math.nan))))
def test_distribution_property(z):
    d = compare.zeta_distribution(z)
    n = int(np.isfinite(z).sum())
    assert d.n == n and d.counts.sum() == n and d.n_outside == 0
    if n:
        assert d.integral() == pytest.approx(1.0, abs=1e-9)
    cls = compare.zeta_class(z)
    assert ((cls == 0) == np.isnan(z)).all()
    assert ((cls >= 0) & (cls <= 8)).all()


def test_lattice_cells_fall_in_their_class():
    # end to end: hexagonal cells are G1, square cells G8
    j, i = np.mgrid[0:10, 0:10]
    hexa = np.c_[(i + 0.5 * (j % 2)).ravel(), (j * math.sqrt(3) / 2).ravel()]
    cls = compare.zeta_class(compare.shape_factors(hexa, period=10.0))
    assert set(cls.tolist()) == {0, 1}
    sq = np.c_[i.ravel(), j.ravel()].astype(float)
    cls = compare.zeta_class(compare.shape_factors(sq, period=10.0))
    assert set(cls.tolist()) == {0, 8}
