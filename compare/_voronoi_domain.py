"""Data domain and neighbour grid of a point set (private to `compare.voronoi`).

Everything about a point set that the kernels of `compare._voronoi_kernels`
need and that is computed once per `compare.voronoi.VoronoiCells`: the points
wrapped into the period, the data domain (convex hull as an upper and a lower
chain, or the band ``min(y) <= y <= max(y)`` of an x-periodic strip, with its
quick-acceptance grid), the mean spacing sqrt(domain area / N) and the probe
radius, the uniform neighbour grid with the points sorted by grid cell, the
starting box of the cells and the duplicate tolerance. Geometric constants
are read from `compare.config` when called. The two kernels here (upper convex
chain, counting sort into the grid) are leaves: they call no other kernel.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from compare import config
from compare._voronoi_kernels import _safe_grid
from compare.jit import njit


@njit(cache=True)
def _upper_chain(x, y):
    """Indices of the upper convex chain of points sorted by strictly increasing x.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        Points, x strictly increasing.

    Returns
    -------
    ndarray of int64, shape (k,)
        Indices of the chain's vertices, left to right (Andrew's monotone chain).
    """
    n = x.shape[0]
    h = np.empty(n, dtype=np.int64)
    m = 0
    for k in range(n):
        while m >= 2:
            o = h[m - 2]
            a = h[m - 1]
            cr = (x[a] - x[o]) * (y[k] - y[o]) - (y[a] - y[o]) * (x[k] - x[o])
            if cr >= 0.0:
                m -= 1
            else:
                break
        h[m] = k
        m += 1
    return h[:m]


@njit(cache=True)
def _grid_sort(px, py, gx0, gy0, cw, ch, nx, ny):
    """Counting sort of points into the cells of a uniform grid.

    Parameters
    ----------
    px, py : ndarray, shape (N,)
        Points (units of the points); points outside are put in the nearest cell.
    gx0, gy0 : float
        Lower-left corner of the grid.
    cw, ch : float
        Cell sides.
    nx, ny : int
        Cells per axis.

    Returns
    -------
    cell_start : ndarray of int64, shape (nx * ny + 1,)
        Start of each cell (row-major, ``j * nx + i``) in ``order``.
    order : ndarray of int64, shape (N,)
        Point indices sorted by cell (stable within a cell).
    """
    n = px.shape[0]
    ncell = nx * ny
    cid = np.empty(n, dtype=np.int64)
    counts = np.zeros(ncell + 1, dtype=np.int64)
    for k in range(n):
        i = int((px[k] - gx0) / cw)
        j = int((py[k] - gy0) / ch)
        i = min(max(i, 0), nx - 1)
        j = min(max(j, 0), ny - 1)
        c = j * nx + i
        cid[k] = c
        counts[c + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    fillpos = counts[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for k in range(n):
        c = cid[k]
        order[fillpos[c]] = k
        fillpos[c] += 1
    return counts, order


class _DomainGrid(NamedTuple):
    """What the kernels need to know about a point set, built once per `VoronoiCells`.

    Attributes
    ----------
    x, y : ndarray, shape (N,)
        The points in the caller's order, x wrapped into [0, period).
    order : ndarray of int64, shape (N,)
        ``order[k]`` is the caller's index of the k-th grid-sorted point.
    sx, sy : ndarray, shape (N,)
        ``x[order]``, ``y[order]``.
    grid, dom, box : tuple
        Neighbour grid, data domain and starting box (records described in
        `compare._voronoi_kernels`).
    spacing : float
        Mean spacing sqrt(domain area / N), units of the points.
    probe_radius : float
        Free-space probe radius, units of the points.
    dup_tol : float
        Points closer than this are duplicates (``config.DUPLICATE_RTOL``
        spacings), units of the points.
    """

    x: np.ndarray
    y: np.ndarray
    order: np.ndarray
    sx: np.ndarray
    sy: np.ndarray
    grid: tuple
    dom: tuple
    box: tuple[float, float, float, float]
    spacing: float
    probe_radius: float
    dup_tol: float


def _domain_and_grid(points: np.ndarray, period: float | None,
                     probe: float | None) -> _DomainGrid:
    """Data domain, neighbour grid and starting box of validated ``points``.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Validated points (finite, N >= 3), any length unit.
    period : float or None
        Box width of an x-periodic box, or ``None`` (open point set).
    probe : float or None
        Probe radius, units of the points; ``None`` for
        ``config.PROBE_SPACINGS`` mean spacings.

    Returns
    -------
    _DomainGrid

    Raises
    ------
    ValueError
        When all points are collinear (every cell unbounded).
    """
    pts = points
    n = pts.shape[0]
    x = pts[:, 0].copy()
    y = pts[:, 1].copy()
    per = period
    periodic = per is not None
    if periodic:
        x = np.mod(x, per)
        x[x >= per] -= per  # np.mod(-1e-17, 1.0) == 1.0
    ymin, ymax = float(y.min()), float(y.max())
    height = ymax - ymin
    if periodic:
        xmin, xmax, width = 0.0, per, per
    else:
        xmin, xmax = float(x.min()), float(x.max())
        width = xmax - xmin
    if height <= 0.0 or width <= 0.0:
        raise ValueError(
            "all points are collinear (zero extent in "
            f"{'y' if height <= 0.0 else 'x'}); their Voronoi cells are all unbounded."
        )
    # ---- data domain. Periodic: the periodic convex hull is the band
    # ymin <= y <= ymax (a concave periodic function is constant).
    # Open: the convex hull, as an upper and a lower chain.
    if periodic:
        ux = np.array([-1e150, 1e150])  # finite: the edge length is squared
        uy = np.array([ymax, ymax])
        lx = ux.copy()
        lyn = np.array([-ymin, -ymin])
        xlo, xhi = -np.inf, np.inf
        rad_max = 0.5 * height
        dom_area = width * height
    else:
        o = np.lexsort((y, x))
        xs, ys = x[o], y[o]
        last = np.append(xs[1:] != xs[:-1], True)  # highest point per distinct x
        first = np.insert(xs[1:] != xs[:-1], 0, True)  # lowest point per distinct x
        ux, uy = xs[last], ys[last]
        lx, lyn = xs[first], -ys[first]
        hu = _upper_chain(ux, uy)
        hl = _upper_chain(lx, lyn)
        ux, uy, lx, lyn = ux[hu], uy[hu], lx[hl], lyn[hl]
        cx = np.concatenate([ux, lx[::-1]])
        cy = np.concatenate([uy, -lyn[::-1]])
        dom_area = 0.5 * abs(float(np.sum(cx * np.roll(cy, -1) - np.roll(cx, -1) * cy)))
        if dom_area <= 1e-12 * width * height:
            raise ValueError("all points are collinear; their Voronoi cells are all unbounded.")
        xlo, xhi = xmin, xmax
        rad_max = 0.5 * min(width, height)
    spacing = math.sqrt(dom_area / n)
    alpha = config.PROBE_SPACINGS * spacing if probe is None else probe
    # ---- neighbour grid (points sorted by grid cell for memory locality)
    cs = spacing * math.sqrt(config.GRID_POINTS_PER_CELL)
    nx = max(1, int(width / cs))
    ny = max(1, int(height / cs))
    cw = width / nx
    ch = height / ny
    cell_start, order = _grid_sort(x, y, xmin, ymin, cw, ch, nx, ny)
    grid = (cell_start, float(xmin), float(ymin), float(cw), float(ch), int(nx), int(ny))
    dom = (ux, uy, lx, lyn, float(xlo), float(xhi), float(rad_max), np.zeros((1, 1)),
           periodic, float(per) if periodic else 1.0)
    safe = _safe_grid(grid, dom, config.SAFE_GRID_CELLS * max(cw, ch))
    dom = (*dom[:7], safe, *dom[8:])
    pad = max(config.BOX_PAD_SPACINGS * spacing, 2.0 * alpha)
    return _DomainGrid(
        x=x,
        y=y,
        order=order,
        sx=x[order],
        sy=y[order],
        grid=grid,
        dom=dom,
        box=(xmin - pad, xmax + pad, ymin - pad, ymax + pad),
        spacing=spacing,
        probe_radius=float(alpha),
        dup_tol=config.DUPLICATE_RTOL * spacing,
    )
