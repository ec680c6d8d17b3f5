"""Exact circle–rectangle packing fraction (spec §5) against hand-computed areas."""

import itertools

import numpy as np
import pytest
from scipy import integrate

from compare.packing import disk_rectangle_area, packing_fraction


def _segment_area(r, h):
    """Area of the circular segment beyond a chord at distance h from the centre."""
    return r * r * np.arccos(h / r) - h * np.sqrt(r * r - h * h)


def _quad_area(cx, cy, r, region):
    """Independent numerical area of disk ∩ rectangle (adaptive quadrature)."""
    x0, x1, y0, y1 = region

    def chord(x):
        h = np.sqrt(max(r * r - (x - cx) ** 2, 0.0))
        return max(0.0, min(cy + h, y1) - max(cy - h, y0))

    lo, hi = max(x0, cx - r), min(x1, cx + r)
    if hi <= lo:
        return 0.0
    # Split at the kinks of the integrand (where the circle crosses y0 or y1).
    kinks = [lo, hi]
    for y in (y0, y1):
        if abs(y - cy) < r:
            w = np.sqrt(r * r - (y - cy) ** 2)
            kinks += [x for x in (cx - w, cx + w) if lo < x < hi]
    kinks = sorted(kinks)
    return sum(
        integrate.quad(chord, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
        for a, b in itertools.pairwise(kinks)
    )


def test_disk_fully_inside_gives_pi_r2():
    a = disk_rectangle_area([[0.0, 0.0]], 1.5, (-5, 5, -5, 5))
    assert a[0] == pytest.approx(np.pi * 1.5**2, rel=1e-14)


def test_disk_cut_by_one_edge_is_a_circular_segment():
    r, h = 2.0, 0.7
    # Edge y = h above the centre: inside part is the disk minus the segment above the chord.
    a = disk_rectangle_area([[0.0, 0.0]], r, (-10, 10, -10, h))[0]
    assert a == pytest.approx(np.pi * r * r - _segment_area(r, h), rel=1e-13)
    # Edge x = -h left of the centre: the segment beyond it is outside.
    a = disk_rectangle_area([[0.0, 0.0]], r, (-h, 10, -10, 10))[0]
    assert a == pytest.approx(np.pi * r * r - _segment_area(r, h), rel=1e-13)


def test_disk_cut_by_two_edges_through_centre_is_a_quarter():
    a = disk_rectangle_area([[1.0, 2.0]], 0.5, (1.0, 9.0, 2.0, 9.0))[0]
    assert a == pytest.approx(np.pi * 0.25 / 4, rel=1e-13)


def test_disk_cut_by_two_parallel_edges_is_disk_minus_two_segments():
    r = 1.0
    a = disk_rectangle_area([[0.0, 0.0]], r, (-0.3, 0.6, -5, 5))[0]
    expected = np.pi - _segment_area(r, 0.3) - _segment_area(r, 0.6)
    assert a == pytest.approx(expected, rel=1e-13)


def test_corner_inside_disk_matches_quadrature():
    rng = np.random.default_rng(3)
    for _ in range(40):
        cx, cy = rng.uniform(-1, 1, 2)
        r = rng.uniform(0.2, 1.5)
        x0, y0 = rng.uniform(-2, 0.5, 2)
        region = (x0, x0 + rng.uniform(0.1, 3), y0, y0 + rng.uniform(0.1, 3))
        a = disk_rectangle_area([[cx, cy]], r, region)[0]
        assert a == pytest.approx(_quad_area(cx, cy, r, region), abs=1e-10)


def test_packing_fraction_of_square_lattice_is_pi_over_4():
    # Touching disks of diameter 1 on a unit square lattice; the region spans
    # whole lattice cells (edges through centres), so ρ is exactly π/4.
    xs, ys = np.meshgrid(np.arange(-1, 12), np.arange(-1, 12))
    centers = np.column_stack([xs.ravel(), ys.ravel()]).astype(float)
    rho = packing_fraction(centers, 0.5, (0.0, 10.0, 0.0, 10.0))
    assert rho == pytest.approx(np.pi / 4, rel=1e-13)


def test_periodic_images_count_a_disk_cut_by_x_zero_fully():
    r, L = 0.05, 1.0
    c = np.array([[0.01, 0.5]])  # straddles x = 0
    open_rho = packing_fraction(c, r, (0.0, L, 0.0, 1.0))
    periodic_rho = packing_fraction(c, r, (0.0, L, 0.0, 1.0), period=L)
    assert periodic_rho == pytest.approx(np.pi * r * r, rel=1e-13)
    assert open_rho < periodic_rho


@pytest.mark.parametrize(
    ("centers", "radii", "region", "period", "match"),
    [
        ([[0.0, np.nan]], 1.0, (0, 1, 0, 1), None, "centre 0"),
        ([0.0, 1.0], 1.0, (0, 1, 0, 1), None, "shape"),
        ([[0.0, 0.0]], -1.0, (0, 1, 0, 1), None, "radius 0"),
        ([[0.0, 0.0]], 1.0, (1, 0, 0, 1), None, "empty"),
        ([[0.0, 0.0]], 1.0, (0, 1, 0), None, "four finite"),
        ([[0.0, 0.0]], 1.0, (0, 2, 0, 1), 1.0, "exceeds the period"),
        ([[0.0, 0.0]], 1.0, (0, 1, 0, 1), 0.0, "period"),
    ],
)
def test_bad_input_raises_clear_value_error(centers, radii, region, period, match):
    with pytest.raises(ValueError, match=match):
        packing_fraction(centers, radii, region, period=period)
