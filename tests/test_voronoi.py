"""Voronoi cells and shape factors: analytic lattices, an independent reference,
invariants, the exclusion rules and input validation (issue 2, spec §6)."""

from __future__ import annotations

import builtins
import dis
import math
import types

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, Voronoi

import compare
from compare import _voronoi_domain, _voronoi_kernels, config
from compare.voronoi import CellStatus

HEX = 2.0 * math.sqrt(3.0) / math.pi
SQUARE = 4.0 / math.pi


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------
def hex_lattice(ncols: int, nrows: int, a: float = 1.0) -> np.ndarray:
    """Triangular lattice (hexagonal cells), rows along x; periodic in x with period ncols*a."""
    j, i = np.mgrid[0:nrows, 0:ncols]
    x = a * (i + 0.5 * (j % 2))
    y = a * j * math.sqrt(3.0) / 2.0
    return np.stack([x.ravel(), y.ravel()], axis=1)


def square_lattice(ncols: int, nrows: int, a: float = 1.0) -> np.ndarray:
    j, i = np.mgrid[0:nrows, 0:ncols]
    return np.stack([a * i.ravel(), a * j.ravel()], axis=1).astype(float)


def reference_cells(points: np.ndarray, period: float | None = None):
    """Area, perimeter, sides, neighbours and vertices of each cell, straight from
    scipy.spatial.Voronoi (qhull) with explicit periodic images (+-1, +-2 periods).

    Unbounded cells get NaN. A loop over cells: fine at test sizes.
    """
    n = len(points)
    if period is None:
        allp = points
        shifts = [0]
    else:
        shifts = [0, -1, 1, -2, 2]
        allp = np.concatenate([points + np.array([k * period, 0.0]) for k in shifts])
    vor = Voronoi(allp)
    area = np.full(n, np.nan)
    perim = np.full(n, np.nan)
    sides = np.zeros(n, dtype=int)
    verts: list[np.ndarray | None] = [None] * n
    for i in range(n):
        reg = vor.regions[vor.point_region[i]]
        if len(reg) == 0 or -1 in reg:
            continue
        v = vor.vertices[reg]
        ang = np.arctan2(v[:, 1] - points[i, 1], v[:, 0] - points[i, 0])
        v = v[np.argsort(ang)]
        nxt = np.roll(v, -1, axis=0)
        area[i] = 0.5 * abs(np.sum(v[:, 0] * nxt[:, 1] - nxt[:, 0] * v[:, 1]))
        edge = np.hypot(*(nxt - v).T)
        perim[i] = edge.sum()
        sides[i] = int(np.sum(edge > 1e-9 * math.sqrt(area[i])))
        verts[i] = v
    neigh: list[set[int]] = [set() for _ in range(n)]
    for (a, b), rv in zip(vor.ridge_points, vor.ridge_vertices, strict=True):
        if -1 in rv:
            continue
        if np.hypot(*(vor.vertices[rv[0]] - vor.vertices[rv[1]])) <= 1e-9:
            continue
        if a < n:
            neigh[a].add(int(b % n))
        if b < n:
            neigh[b].add(int(a % n))
    return area, perim, sides, neigh, verts


# --------------------------------------------------------------------------
# analytic lattices (degenerate vertices included)
# --------------------------------------------------------------------------
def test_hexagonal_lattice_periodic_strip_is_exact():
    pts = hex_lattice(12, 14, a=0.01784)
    cells = compare.VoronoiCells(pts, period=12 * 0.01784)
    rows = np.repeat(np.arange(14), 12)
    interior = (rows >= 2) & (rows <= 11)
    assert cells.valid[interior].all()
    assert not cells.valid[(rows == 0) | (rows == 13)].any()
    z = cells.zeta[cells.valid]
    np.testing.assert_allclose(z, HEX, rtol=0, atol=1e-9)
    assert (cells.n_sides[cells.valid] == 6).all()
    area = math.sqrt(3.0) / 2.0 * 0.01784**2
    np.testing.assert_allclose(cells.area[cells.valid], area, rtol=1e-9)


def test_square_lattice_periodic_strip_is_exact_despite_degenerate_vertices():
    pts = square_lattice(10, 12, a=0.5)
    cells = compare.VoronoiCells(pts, period=5.0)
    rows = np.repeat(np.arange(12), 10)
    assert cells.valid[(rows >= 2) & (rows <= 9)].all()
    np.testing.assert_allclose(cells.zeta[cells.valid], SQUARE, rtol=0, atol=1e-9)
    # four co-circular points per vertex: one vertex, not two 1e-17 apart
    assert (cells.n_sides[cells.valid] == 4).all()
    counts = cells.neighbors.counts
    assert (counts[cells.valid] == 4).all()


@pytest.mark.parametrize("offset", [0.0, 1234.5])
def test_lattices_open_interior_cells_exact(offset):
    for pts, zref, nside in ((hex_lattice(14, 16), HEX, 6), (square_lattice(12, 12), SQUARE, 4)):
        pts = pts + offset
        cells = compare.VoronoiCells(pts)
        c = pts.mean(axis=0)
        central = np.max(np.abs(pts - c), axis=1) < 3.0
        assert central.sum() >= 20
        assert cells.valid[central].all()
        np.testing.assert_allclose(cells.zeta[cells.valid], zref, rtol=0, atol=1e-9)
        assert (cells.n_sides[cells.valid] == nside).all()


def test_rotated_square_lattice_open_is_exact():
    th = 0.3
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    pts = (square_lattice(14, 14) - 6.5) @ rot.T
    cells = compare.VoronoiCells(pts)
    assert cells.valid.sum() >= 50
    np.testing.assert_allclose(cells.zeta[cells.valid], SQUARE, atol=1e-9)
    assert (cells.n_sides[cells.valid] == 4).all()


def test_regular_100gon_cell_needs_a_buffer_larger_than_the_default():
    # the centre's cell is a regular 100-gon (more vertices than the kernel's
    # initial buffer): ζ = (N/π) tan(π/N) exactly
    k = 100
    t = 2 * np.pi * np.arange(k) / k
    t2 = 2 * np.pi * (np.arange(2 * k) + 0.5) / (2 * k)
    pts = np.concatenate([[[0.0, 0.0]], np.c_[np.cos(t), np.sin(t)], 2 * np.c_[np.cos(t2),
                                                                                np.sin(t2)]])
    assert k > config.POLYGON_CAPACITY
    cells = compare.VoronoiCells(pts)
    assert cells.valid[0]
    assert cells.n_sides[0] == k
    assert cells.zeta[0] == pytest.approx(config.zeta_regular_polygon(k), abs=1e-9)


# --------------------------------------------------------------------------
# independent reference on random points
# --------------------------------------------------------------------------
@pytest.mark.parametrize("period", [None, 1.0])
def test_random_points_match_scipy_voronoi(period):
    rng = np.random.default_rng(7)
    pts = rng.random((600, 2)) * [1.0, 0.8]
    cells = compare.VoronoiCells(pts, period=period)
    area, perim, sides, neigh, _ = reference_cells(pts, period)
    v = cells.valid
    assert v.sum() > 400
    assert np.isfinite(area[v]).all()  # valid cells are bounded in the reference
    np.testing.assert_allclose(cells.area[v], area[v], rtol=1e-10, atol=0)
    np.testing.assert_allclose(cells.perimeter[v], perim[v], rtol=1e-10, atol=0)
    np.testing.assert_allclose(cells.zeta[v], perim[v] ** 2 / (4 * np.pi * area[v]), rtol=1e-10)
    np.testing.assert_array_equal(cells.n_sides[v], sides[v])
    nb = cells.neighbors
    for i in np.flatnonzero(v):
        got = set(nb.indices[nb.offsets[i]:nb.offsets[i + 1]].tolist())
        assert got == neigh[i]


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(40, 300),
    aspect=st.floats(0.3, 3.0),
    periodic=st.booleans(),
)
def test_random_points_match_scipy_voronoi_property(seed, n, aspect, periodic):
    rng = np.random.default_rng(seed)
    pts = rng.random((n, 2)) * [1.0, aspect]
    period = 1.0 if periodic else None
    cells = compare.VoronoiCells(pts, period=period)
    area, perim, _, _, _ = reference_cells(pts, period)
    v = cells.valid
    np.testing.assert_allclose(cells.area[v], area[v], rtol=1e-9)
    np.testing.assert_allclose(cells.perimeter[v], perim[v], rtol=1e-9)
    assert np.all(cells.zeta[v] >= 1.0)  # isoperimetric inequality


def test_periodic_cells_near_the_seam_match_images_and_are_not_cut():
    rng = np.random.default_rng(3)
    pts = rng.random((400, 2)) * [1.0, 1.0]
    cells = compare.VoronoiCells(pts, period=1.0)
    seam = (pts[:, 0] < 0.05) | (pts[:, 0] > 0.95)
    both = seam & cells.valid
    assert both.sum() > 10
    area, _, _, _, _ = reference_cells(pts, 1.0)
    np.testing.assert_allclose(cells.area[both], area[both], rtol=1e-10)
    # polygons of seam cells cross x = 0 or x = 1 (unwrapped), and contain their point
    polys = cells.cell_polygons()
    crosses = [i for i in np.flatnonzero(both) if polys[i][:, 0].min() < 0 or
               polys[i][:, 0].max() > 1]
    assert len(crosses) > 3


def test_doubly_periodic_areas_sum_to_the_box():
    # images in y make the middle copy fully covered: its cells tile L x H
    rng = np.random.default_rng(11)
    L, H = 1.0, 0.6
    pts = rng.random((500, 2)) * [L, H]
    allp = np.concatenate([pts + np.array([0.0, k * H]) for k in (0, -1, 1)])
    cells = compare.VoronoiCells(allp, period=L)
    mid = np.arange(len(allp)) < len(pts)
    assert cells.valid[mid].all()
    assert cells.area[mid].sum() == pytest.approx(L * H, rel=1e-12)


def test_wrapping_and_shifts_do_not_change_periodic_cells():
    rng = np.random.default_rng(5)
    pts = rng.random((300, 2)) * [2.0, 1.0]
    z0 = compare.shape_factors(pts, period=2.0)
    shifted = pts + np.array([0.737, 0.0])
    shifted[:, 0] = np.mod(shifted[:, 0], 2.0)
    z1 = compare.shape_factors(shifted, period=2.0)
    outside = pts - [0.3, 0.0]  # x in [-0.3, 1.7): slightly outside [0, L), wrapped
    z2 = compare.shape_factors(outside, period=2.0)
    np.testing.assert_allclose(z1, z0, rtol=1e-10, equal_nan=True)
    np.testing.assert_allclose(z2, z0, rtol=1e-10, equal_nan=True)
    cells = compare.VoronoiCells(outside, period=2.0)
    polys = cells.cell_polygons()
    for i in np.flatnonzero(cells.valid)[:50]:
        c = polys[i].mean(axis=0)
        assert np.hypot(*(c - outside[i])) < 0.5  # around the point as given


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(1e-3, 1e3), angle=st.floats(0, 6.3),
       shift=st.floats(-1e3, 1e3))
def test_similarity_invariance_open(seed, scale, angle, shift):
    rng = np.random.default_rng(seed)
    pts = rng.random((150, 2))
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    c0 = compare.VoronoiCells(pts)
    c1 = compare.VoronoiCells(scale * pts @ rot.T + shift)
    both = c0.valid & c1.valid
    assert both.sum() >= 0.8 * max(c0.valid.sum(), 1)
    np.testing.assert_allclose(c1.zeta[both], c0.zeta[both], rtol=1e-8)
    np.testing.assert_allclose(c1.area[both], scale**2 * c0.area[both], rtol=1e-8)


def test_shape_factors_is_the_compute_class_zeta():
    rng = np.random.default_rng(2)
    pts = rng.random((200, 2))
    np.testing.assert_array_equal(compare.shape_factors(pts), compare.VoronoiCells(pts).zeta)


# --------------------------------------------------------------------------
# exclusion rules
# --------------------------------------------------------------------------
def test_unbounded_hull_cells_are_excluded():
    rng = np.random.default_rng(9)
    pts = rng.random((300, 2))
    cells = compare.VoronoiCells(pts)
    area, _, _, _, _ = reference_cells(pts)
    unbounded = np.isnan(area)
    assert unbounded.sum() > 5
    assert np.isnan(cells.zeta[unbounded]).all()
    assert (cells.status[unbounded] == CellStatus.BOUNDARY).all()
    hull = ConvexHull(pts).vertices
    assert np.isnan(cells.zeta[hull]).all()


def test_valid_cells_have_all_vertex_circles_inside_the_hull():
    # the rule, checked independently with scipy's hull and vertices
    rng = np.random.default_rng(4)
    pts = rng.random((400, 2)) * [1.0, 0.5]
    cells = compare.VoronoiCells(pts)
    _, _, _, _, verts = reference_cells(pts)
    eq = ConvexHull(pts).equations  # n.x + c <= 0 inside

    def inside(i):
        v = verts[i]
        rho = np.hypot(*(v - pts[i]).T)
        dist = -(v @ eq[:, :2].T + eq[:, 2])  # (k, facets), distance inside
        return bool(np.all(dist.min(axis=1) >= rho * (1 - 1e-9)))

    for i in range(len(pts)):
        if cells.status[i] == CellStatus.VALID:
            assert inside(i)
        elif cells.status[i] == CellStatus.BOUNDARY:
            assert verts[i] is None or not inside(i)


def test_bottom_cells_of_a_strip_depend_on_missing_points_and_are_excluded():
    # the lowest layer of a periodic strip (bed disks not passed) is excluded,
    # and the cells kept do not change when the bed row is added
    pts = hex_lattice(10, 10)
    bed = hex_lattice(10, 1) - [0.0, math.sqrt(3.0) / 2.0]
    c0 = compare.VoronoiCells(pts, period=10.0)
    c1 = compare.VoronoiCells(np.concatenate([pts, bed]), period=10.0)
    rows = np.repeat(np.arange(10), 10)
    assert not c0.valid[rows == 0].any()
    kept = c0.valid
    np.testing.assert_allclose(c1.zeta[:100][kept], c0.zeta[kept], atol=1e-12)


def surface_strip(ncols=12, nrows=10, extra=6):
    """Hex strip with a two-row cap over ``extra`` columns: the top row beside
    the cap is a rough free surface well below the highest point."""
    pts = hex_lattice(ncols, nrows)
    cap = hex_lattice(ncols, nrows + 2)[nrows * ncols:]
    cap = cap[np.tile(np.arange(ncols), 2) < extra]
    return np.concatenate([pts, cap])


def test_cell_next_to_a_gap_in_the_free_surface_is_excluded():
    ncols, nrows = 12, 10
    pts = surface_strip(ncols, nrows)
    base = compare.VoronoiCells(pts, period=float(ncols))
    rows = np.repeat(np.arange(nrows), ncols)
    cols = np.tile(np.arange(ncols), nrows)
    row_below = np.flatnonzero(rows == nrows - 2)
    # with an intact surface the layer below the top row is valid away from the cap
    far = row_below[cols[row_below] >= 8]
    assert base.valid[far].all()
    # remove one disk from the top row, in the uncovered part: a gap open to the vacuum
    gap = (nrows - 1) * ncols + 9
    keep = np.ones(len(pts), dtype=bool)
    keep[gap] = False
    cells = compare.VoronoiCells(pts[keep], period=float(ncols))
    idx = np.cumsum(keep) - 1  # new index of old point
    below = [(nrows - 2) * ncols + 9, (nrows - 2) * ncols + 10]  # the two disks under the gap
    assert np.isnan(cells.zeta[idx[below]]).all()
    assert (cells.status[idx[below]] == CellStatus.SURFACE).all()
    # cells away from the gap in the same layer stay valid
    assert cells.valid[idx[(nrows - 2) * ncols + 11]]


@pytest.mark.parametrize("shift", [2.6, 9.3])
def test_free_surface_exclusion_is_the_same_across_the_periodic_seam(shift):
    # the gap and the cap moved across x = 0 / x = L: same cells excluded, same ζ
    ncols, nrows = 12, 10
    pts = surface_strip(ncols, nrows)
    keep = np.ones(len(pts), dtype=bool)
    keep[(nrows - 1) * ncols + 9] = False
    pts = pts[keep]
    c0 = compare.VoronoiCells(pts, period=float(ncols))
    moved = pts.copy()
    moved[:, 0] = np.mod(moved[:, 0] + shift, ncols)
    c1 = compare.VoronoiCells(moved, period=float(ncols))
    np.testing.assert_array_equal(c1.status, c0.status)
    np.testing.assert_allclose(c1.zeta, c0.zeta, atol=1e-12, equal_nan=True)
    assert (c0.status == CellStatus.SURFACE).sum() >= 2


def test_vacancy_inside_the_packing_does_not_exclude_its_neighbours():
    ncols, nrows = 12, 12
    pts = hex_lattice(ncols, nrows)
    vac = 6 * ncols + 6
    keep = np.ones(len(pts), dtype=bool)
    keep[vac] = False
    cells = compare.VoronoiCells(pts[keep], period=float(ncols))
    d = np.hypot(*(pts[keep] - pts[vac]).T)
    ring = d < 1.01
    assert ring.sum() == 6
    assert cells.valid[ring].all()
    # their cells are bigger than a regular hexagon: they share the hole
    assert (cells.zeta[ring] > HEX + 1e-3).all()


def test_region_and_exclude_within():
    rng = np.random.default_rng(8)
    pts = rng.random((800, 2)) * 10.0
    free = compare.VoronoiCells(pts)
    region = (2.0, 8.0, 1.0, 9.0)
    cells = compare.VoronoiCells(pts, region=region, exclude_within=0.5)
    x, y = pts.T
    inner = (x >= 2.5) & (x <= 7.5) & (y >= 1.5) & (y <= 8.5)
    assert not cells.valid[~inner].any()
    assert (cells.status[~inner & free.valid] == CellStatus.REGION).all()
    np.testing.assert_array_equal(cells.valid, free.valid & inner)
    np.testing.assert_array_equal(cells.zeta[cells.valid], free.zeta[cells.valid])
    # without a region: distance to the hull
    c2 = compare.VoronoiCells(pts, exclude_within=1.0)
    eq = ConvexHull(pts).equations
    dist = -(pts @ eq[:, :2].T + eq[:, 2]).max(axis=1)
    np.testing.assert_array_equal(c2.valid, free.valid & (dist >= 1.0))


def test_region_in_a_periodic_box_wraps_in_x():
    rng = np.random.default_rng(12)
    pts = rng.random((600, 2)) * [1.0, 1.0]
    free = compare.VoronoiCells(pts, period=1.0)
    full = compare.VoronoiCells(pts, period=1.0, region=(0.0, 1.0, 0.2, 0.8))
    inb = (pts[:, 1] >= 0.2) & (pts[:, 1] <= 0.8)
    np.testing.assert_array_equal(full.valid, free.valid & inb)
    seam = compare.VoronoiCells(pts, period=1.0, region=(0.8, 1.2, 0.0, 1.0))
    ins = (pts[:, 0] >= 0.8) | (pts[:, 0] <= 0.2)
    np.testing.assert_array_equal(seam.valid, free.valid & ins)


def test_region_with_margin_in_a_periodic_box():
    """Region and margin together with a period: the margin acts across the seam in x.

    The rule of spec §6 on a simulated strip (R spans the period, so only y is
    bounded) and on a narrower x-range straddling x = 0 = L.
    """
    rng = np.random.default_rng(21)
    pts = rng.random((700, 2))
    free = compare.VoronoiCells(pts, period=1.0)
    w = 0.05
    strip = compare.VoronoiCells(pts, period=1.0, region=(0.0, 1.0, 0.2, 0.8),
                                 exclude_within=w)
    x, y = pts.T
    iny = (y >= 0.2 + w) & (y <= 0.8 - w)
    np.testing.assert_array_equal(strip.valid, free.valid & iny)  # no margin at x = 0, L
    seam = compare.VoronoiCells(pts, period=1.0, region=(0.8, 1.2, 0.0, 1.0),
                                exclude_within=w)
    dx = np.mod(x - 0.8, 1.0)  # distance along x from the region's left edge, wrapped
    inx = (dx >= w) & (dx <= 0.4 - w) & (y >= w) & (y <= 1.0 - w)
    np.testing.assert_array_equal(seam.valid, free.valid & inx)
    assert (seam.status[free.valid & ~inx] == CellStatus.REGION).all()
    # the region does not change the cells that stay valid
    np.testing.assert_array_equal(seam.zeta[seam.valid], free.zeta[seam.valid])


def test_one_cell_margin_for_both_sides():
    """One margin for scans and simulations (spec §6): the cells of the centres in R.

    Replaces the scan-only constant EXPERIMENT_EXCLUDE_DIAMETERS = 2 (a 2 d margin
    that simulations did not have): R already keeps 3 d from every boundary.
    """
    assert config.CELL_REGION_MARGIN_D == 0.0
    assert not hasattr(config, "EXPERIMENT_EXCLUDE_DIAMETERS")


# --------------------------------------------------------------------------
# neighbours, polygons, dataframe
# --------------------------------------------------------------------------
def test_neighbors_are_symmetric_and_polygons_consistent():
    rng = np.random.default_rng(6)
    pts = rng.random((300, 2))
    cells = compare.VoronoiCells(pts, period=1.0)
    nb = cells.neighbors
    assert nb.offsets.shape == (301,)
    lookup = {}
    for i in range(300):
        for j, ln in zip(nb.indices[nb.offsets[i]:nb.offsets[i + 1]],
                         nb.lengths[nb.offsets[i]:nb.offsets[i + 1]], strict=True):
            lookup[(i, int(j))] = ln
    for (i, j), ln in lookup.items():
        if cells.valid[i] and cells.valid[j]:
            assert lookup[(j, i)] == pytest.approx(ln, rel=1e-9)
    pairs, lengths = nb.pairs()
    assert (pairs[:, 0] < pairs[:, 1]).all()
    assert len(pairs) == len(np.unique(pairs, axis=0))
    assert (lengths > 0).all()
    polys = cells.cell_polygons()
    assert len(polys) == 300
    for i in np.flatnonzero(cells.valid):
        v = polys[i]
        nxt = np.roll(v, -1, axis=0)
        a = 0.5 * np.sum(v[:, 0] * nxt[:, 1] - nxt[:, 0] * v[:, 1])
        assert a == pytest.approx(cells.area[i], rel=1e-10)  # counter-clockwise, same area
        assert len(v) == cells.n_sides[i] == nb.counts[i]
        np.testing.assert_allclose(nb.lengths[nb.offsets[i]:nb.offsets[i + 1]].sum(),
                                   cells.perimeter[i], rtol=1e-10)


def test_dataframe_columns():
    rng = np.random.default_rng(1)
    cells = compare.VoronoiCells(rng.random((100, 2)))
    df = cells.to_dataframe()
    assert list(df.columns) == ["x", "y", "area", "perimeter", "n_sides", "zeta", "zeta_class",
                                "status", "valid"]
    assert len(df) == 100
    assert (df["zeta_class"][~df["valid"]] == 0).all()
    assert set(df["status"].astype(str)) <= {"valid", "boundary", "surface", "region"}
    assert "valid cells" in repr(cells)


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------
GOOD = np.random.default_rng(0).random((20, 2))


@pytest.mark.parametrize(
    ("points", "kwargs", "match"),
    [
        (np.r_[GOOD, [[np.nan, 0.5]]], {}, r"finite.*point 20"),
        (np.r_[GOOD, [[0.5, np.inf]]], {}, r"finite.*point 20"),
        (np.zeros((5, 3)), {}, r"shape \(N, 2\).*\(5, 3\)"),
        (np.zeros(6), {}, r"shape \(N, 2\)"),
        (GOOD[:2], {}, r"at least 3 points.*got 2"),
        ([["a", "b"], ["c", "d"], ["e", "f"]], {}, r"numeric"),
        (np.r_[GOOD, GOOD[3:4]], {}, r"points 3 and 20 coincide"),
        (np.r_[GOOD, [[0.0, 0.5], [1.0 - 1e-13, 0.5]]], {"period": 1.0},
         r"points 20 and 21 coincide"),
        (GOOD, {"period": 0.0}, r"period must be a finite positive.*0\.0"),
        (GOOD, {"period": -1.0}, r"period must be a finite positive"),
        (GOOD, {"period": float("nan")}, r"period must be a finite positive"),
        (GOOD, {"period": "wide"}, r"period must be a positive number"),
        (GOOD * [3.0, 1.0], {"period": 1.0}, r"period 1 is smaller than the x-spread"),
        (np.c_[np.arange(5.0), 2 * np.arange(5.0)], {}, r"collinear"),
        (np.c_[np.arange(5.0), np.zeros(5)], {"period": 10.0}, r"collinear"),
        (GOOD, {"region": (0, 1, 0)}, r"region must be four"),
        (GOOD, {"region": (1, 0, 0, 1)}, r"x0 < x1"),
        (GOOD, {"exclude_within": -1.0}, r"exclude_within must be a finite non-negative"),
        (GOOD, {"exclude_within": "x"}, r"exclude_within must be a distance"),
        (GOOD, {"probe_radius": 0.0}, r"probe_radius must be a finite positive"),
    ],
)
def test_bad_input_raises_valueerror_naming_it(points, kwargs, match):
    with pytest.raises(ValueError, match=match):
        compare.VoronoiCells(points, **kwargs)
    with pytest.raises(ValueError, match=match):
        compare.shape_factors(points, **kwargs)


# --------------------------------------------------------------------------
# tolerances reach the kernels when called; kernels read no constants
# --------------------------------------------------------------------------
def _jittered_square_lattice() -> np.ndarray:
    """10 x 10 square lattice, period 10, moved by ~1e-7: cells with edges ~1e-7 long."""
    rng = np.random.default_rng(0)
    return square_lattice(10, 10) + 1e-7 * rng.standard_normal((100, 2))


def test_edge_merge_tolerance_is_read_from_config_when_called(monkeypatch):
    pts = _jittered_square_lattice()
    default = compare.VoronoiCells(pts, period=10.0)
    assert default.n_sides[default.valid].max() > 4  # the short edges are kept
    monkeypatch.setattr(config, "EDGE_MERGE_RTOL", 1e-4)
    merged = compare.VoronoiCells(pts, period=10.0)
    assert np.all(merged.n_sides[merged.valid] == 4)
    # the polygons, computed later, use the tolerance the cells were built with
    monkeypatch.setattr(config, "EDGE_MERGE_RTOL", 1e-9)
    assert np.all(merged.neighbors.counts[merged.valid] == 4)


def test_clip_and_circle_tolerances_are_read_from_config_when_called(monkeypatch):
    pts = _jittered_square_lattice()
    default = compare.VoronoiCells(pts, period=10.0)
    monkeypatch.setattr(config, "CLIP_RTOL", 1e-5)  # vertices 1e-7 off a bisector: not cut
    assert compare.VoronoiCells(pts, period=10.0).n_sides.sum() < default.n_sides.sum()
    monkeypatch.setattr(config, "CLIP_RTOL", 1e-12)
    monkeypatch.setattr(config, "CIRCLE_RTOL", 0.5)  # vertex circles may stick out by half
    assert compare.VoronoiCells(pts, period=10.0).valid.sum() > default.valid.sum()


def _kernel_global_problems(module: types.ModuleType) -> list[str]:
    """Globals read by the @njit kernels defined in ``module`` that are not allowed.

    Allowed: modules (np, math), builtins, numba's prange and other kernels
    (whose edits ``compare.jit`` keys the cache on). A constant would be frozen
    into the compiled code: tolerances reach the kernels as arguments.
    """
    problems = []
    for name, fn in vars(module).items():
        if not numba.extending.is_jitted(fn) or fn.py_func.__module__ != module.__name__:
            continue
        code = fn.py_func.__code__
        for ins in dis.get_instructions(code):
            if ins.opname not in ("LOAD_GLOBAL", "LOAD_NAME"):
                continue
            g = ins.argval
            if g in fn.py_func.__globals__:
                value = fn.py_func.__globals__[g]
            elif hasattr(builtins, g):
                continue
            else:
                problems.append(f"{name} reads undefined global {g}")
                continue
            if isinstance(value, types.ModuleType) or value is numba.prange:
                continue
            if numba.extending.is_jitted(value):
                continue
            problems.append(f"{name} reads global {g} = {value!r}")
    return problems


@pytest.mark.parametrize("module", [_voronoi_kernels, _voronoi_domain])
def test_kernels_read_no_module_constants(module):
    assert _kernel_global_problems(module) == []


def test_kernel_global_check_catches_a_constant():
    mod = types.ModuleType("fake_kernels")
    exec(
        "import numba\n"
        "from compare._voronoi_kernels import _push\n"
        "TOL = 1e-9\n"
        "@numba.njit\n"
        "def k(x):\n"
        "    return x * TOL\n"
        "@numba.njit\n"
        "def j(s):\n"
        "    return _push(s, 0, 1)\n",
        mod.__dict__,
    )
    problems = _kernel_global_problems(mod)
    assert any("reads global TOL" in p for p in problems)
    assert not any(p.startswith("j ") for p in problems)  # calling a kernel is fine
