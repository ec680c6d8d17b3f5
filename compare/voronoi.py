"""Voronoi cells of 2D point sets and their shape factor ζ (SPEC §6).

Each point's Voronoi cell is obtained by cutting a box down with the
perpendicular bisectors of the nearby points, found ring by ring on a uniform
grid (the approach of voro++, which freud wraps), in a Numba kernel. The grid
is periodic in x when a period is given, so a point near x = 0 sees the images
of the points near x = L and no cell is ever cut at the box edge: no image
copies are made and no margin has to be guessed. A cell is final once the
searched disc around the point reaches twice the cell's largest vertex
distance (no farther point can cut it). This is exact (no triangulation, no
topology that round-off could break), robust for co-circular points, and
faster than the triangulation alone: on this 2-core machine scipy's qhull
Delaunay takes 8-14 s for 1e6 points, this module 2-4 s for the whole job
(benchmarks/bench_voronoi.py compares with freud).

Which cells are excluded (SPEC §6) -- the rules are **(ours)**
-------------------------------------------------------------
A cell is *valid* (carries a ζ) only if all of this holds:

1. **Bounded.**
2. **Determined by the data.** Every vertex v of the cell of p is the centre
   of an empty circle through p (radius |v - p|); the cell is what it is only
   because no point lies in these circles. So every vertex circle must lie
   inside the **data domain**, the region where the data are complete:

   * open point set (``period=None``, experiment): the convex hull;
   * x-periodic strip (``period=L``, simulation): the periodic convex hull,
     which is the band ``min(y) <= y <= max(y)`` (a concave periodic function
     is constant). x has no boundary.

   No point that could exist outside the domain (beyond the image border,
   below the lowest point, e.g. bed disks that were not passed) can then
   change the cell. At a straight boundary this drops about two layers.
   Status `CellStatus.BOUNDARY` (with 1).
3. **Not open to the free space.** The free space is where a probe disc of
   radius ``probe_radius`` (default one mean spacing, about a disk diameter)
   fits between the points. A cell that the free space *connected to the
   outside* reaches is an open cell at the free surface: the vacuum above a
   simulated packing, a missing disk at the surface, a crack open to it.
   Voids inside the packing (vacancies, whose exits are narrower than the
   probe) do not count: the data say they are empty. Computed by flooding the
   part of the Voronoi diagram with clearance >= probe radius, from outside.
   Status `CellStatus.SURFACE`.

On top of that, ``region=(x0, x1, y0, y1)`` keeps only points inside that
rectangle and ``exclude_within=w`` drops points closer than ``w`` to its edge
(or, without a region, to the domain boundary): SPEC §6 asks to exclude the
cells of disks within 2 d of the measuring region's edge in experiments, i.e.
``exclude_within=2 * d`` (``compare.config.EXPERIMENT_EXCLUDE_DIAMETERS``).
Status `CellStatus.REGION`.

Degenerate vertices (four or more co-circular points, e.g. a square lattice)
give one vertex, not several 1e-17 apart: a vertex within
``config.CLIP_RTOL`` of a bisector is not cut, and edges shorter than
``config.EDGE_MERGE_RTOL`` of the cell size are merged, so a square lattice has
``n_sides == 4`` and ζ = 4/π to round-off.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numba
import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from compare import config
from compare.zeta import zeta_class

__all__ = ["CellNeighbors", "CellStatus", "VoronoiCells", "shape_factors"]


class CellStatus(enum.IntEnum):
    """Why a cell does or does not carry a shape factor (``VoronoiCells.status``)."""

    #: Bounded and determined by the data; area, perimeter and ζ are reported.
    VALID = 0
    #: Unbounded, or some vertex circle leaves the data domain (hull / band):
    #: not determined by the data.
    BOUNDARY = 1
    #: The cell reaches the free space connected to the outside (free surface,
    #: a gap open to it): an open cell.
    SURFACE = 2
    #: Valid, but the point is outside ``region`` or within ``exclude_within``
    #: of its edge.
    REGION = 3


# ==========================================================================
# Numba kernels (private; arrays and scalars only)
# ==========================================================================
@numba.njit(cache=True)
def _push(stack, top, value):
    """Push ``value`` on an int64 stack of ``top`` entries, doubling it when full."""
    if top == stack.shape[0]:
        grown = np.empty(2 * top, dtype=np.int64)
        grown[:top] = stack
        stack = grown
    stack[top] = value
    return stack, top + 1


@numba.njit(cache=True)
def _upper_chain(x, y):
    """Indices of the upper convex chain of points sorted by strictly increasing x."""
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


@numba.njit(cache=True)
def _chain_min_distance(cx, cy, half_window, vx, vy, stop_below):
    """Smallest distance of (cx, cy) below the lines of the chain edges.

    Only edges overlapping [cx - half_window, cx + half_window] in x are used.
    Returns early as soon as a value below ``stop_below`` is found.
    """
    n = vx.shape[0]
    i = np.searchsorted(vx, cx - half_window) - 1
    if i < 0:
        i = 0
    best = np.inf
    while i < n - 1 and vx[i] <= cx + half_window:
        ex = vx[i + 1] - vx[i]
        ey = vy[i + 1] - vy[i]
        ln = math.sqrt(ex * ex + ey * ey)
        if ln > 0.0:
            d = (ey * (cx - vx[i]) - ex * (cy - vy[i])) / ln
            if d < best:
                best = d
                if best < stop_below:
                    return best
        i += 1
    return best


@numba.njit(cache=True)
def _domain_distance(cx, cy, half_window, dom, stop_below):
    """Signed distance of a point to the boundary of the (convex) data domain.

    ``dom = (ux, uy, lx, lyn, xlo, xhi, rad_max, safe, periodic, period)``.
    Positive inside; exact for points inside when the true distance is below
    ``half_window`` (minimum over the supporting lines of the boundary edges
    that overlap the window in x), otherwise a value >= min(true, window) is
    not guaranteed -- callers use a window at least the radius they test.
    Returns early once the value drops below ``stop_below``.
    """
    ux, uy, lx, lyn, xlo, xhi, _, _, periodic, period = dom
    if periodic:
        cx = cx - math.floor(cx / period) * period
    best = min(cx - xlo, xhi - cx)
    if best < stop_below:
        return best
    d = _chain_min_distance(cx, cy, half_window, ux, uy, stop_below)
    if d < best:
        best = d
        if best < stop_below:
            return best
    d = _chain_min_distance(cx, -cy, half_window, lx, lyn, stop_below)
    if d < best:
        best = d
    return best


@numba.njit(cache=True)
def _circle_inside(cx, cy, rad, dom, grid, circle_rtol):
    """True when the circle (cx, cy, rad) lies inside the data domain.

    The circle may stick out by ``circle_rtol * rad`` (``config.CIRCLE_RTOL``).
    """
    _, _, _, _, _, _, rad_max, safe, periodic, period = dom
    _, gx0, gy0, cw, ch, nx, ny = grid
    r_need = rad * (1.0 - circle_rtol)
    if r_need > rad_max:
        return False
    # quick acceptance: `safe` holds, per grid cell, a lower bound of the
    # domain distance over the cell (min over its corners; the distance to the
    # boundary of a convex set is concave, so its minimum is at a corner)
    xx = cx
    if periodic:
        xx = cx - math.floor(cx / period) * period
    fi = (xx - gx0) / cw
    fj = (cy - gy0) / ch
    if fi >= 0.0 and fj >= 0.0 and fi < nx and fj < ny:
        if r_need <= safe[int(fj), int(fi)]:
            return True
    return _domain_distance(cx, cy, rad, dom, r_need) >= r_need


@numba.njit(cache=True)
def _safe_grid(grid, dom, window):
    """Per grid cell, a lower bound of the domain distance over the cell.

    The minimum over the cell's four corners of min(distance, window): exact
    distances below ``window``, capped at ``window`` (a valid lower bound).
    """
    _, gx0, gy0, cw, ch, nx, ny = grid
    corner = np.empty((ny + 1, nx + 1))
    for j in range(ny + 1):
        for i in range(nx + 1):
            d = _domain_distance(gx0 + i * cw, gy0 + j * ch, window, dom, -np.inf)
            corner[j, i] = min(d, window)
    safe = np.empty((ny, nx))
    for j in range(ny):
        for i in range(nx):
            safe[j, i] = min(corner[j, i], corner[j, i + 1], corner[j + 1, i],
                             corner[j + 1, i + 1])
    return safe


@numba.njit(cache=True)
def _grid_sort(px, py, gx0, gy0, cw, ch, nx, ny):
    """Counting sort of points into grid cells: (cell_start (ncell+1,), order (N,))."""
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


@numba.njit(cache=True)
def _clip_cell(p, sx, sy, grid, periodic, period, box, dup_tol2, b0, clip_rtol, merge_rtol,
               vx, vy, vg, sv, ox, oy, og):
    """Voronoi cell of point ``p`` (index into the grid-sorted arrays ``sx, sy``).

    Starts from the box and cuts it with the bisectors of the points found ring
    by ring on the grid, until the searched disc has twice the radius of the
    cell's farthest vertex. Writes the merged polygon, relative to the point,
    counter-clockwise, into ``ox, oy``; ``og[k]`` is the point across the edge
    from vertex k to vertex k+1 (-1: box edge).

    The search starts from a square of half-width ``b0`` around the point
    (typical cells fit in a few spacings, so fewer candidate bisectors cut a
    huge polygon); if the final cell still touches that square it is redone
    from the full box. A vertex within ``clip_rtol * |q - p|`` of the
    bisector of p and q is not cut (``config.CLIP_RTOL``); consecutive
    vertices closer than ``merge_rtol`` times the largest vertex distance are
    merged (``config.EDGE_MERGE_RTOL``).

    Returns
    -------
    (n, rmax2, code, dup) : n vertices, squared largest vertex distance,
    code 0 ok / 1 buffer overflow / 2 collapsed, index of a duplicate or -1.
    """
    nk, rmax2, code, dupq = _clip_cell_box(p, sx, sy, grid, periodic, period, box, dup_tol2,
                                           b0, clip_rtol, merge_rtol, vx, vy, vg, sv, ox, oy, og)
    if code == 3:  # the cell reached the small starting box: redo from the full box
        nk, rmax2, code, dupq = _clip_cell_box(p, sx, sy, grid, periodic, period, box, dup_tol2,
                                               0.0, clip_rtol, merge_rtol, vx, vy, vg, sv, ox, oy,
                                               og)
    return nk, rmax2, code, dupq


@numba.njit(cache=True)
def _clip_cell_box(p, sx, sy, grid, periodic, period, box, dup_tol2, b0, clip_rtol, merge_rtol,
                   vx, vy, vg, sv, ox, oy, og):
    """`_clip_cell` from the full box (b0 = 0) or a square of half-width b0.

    Returns code 3 when a polygon edge still lies on the small square. The
    polygon lives in one half of the double-size buffers ``vx, vy, vg``
    (offset ``a``) and is cut into the other half (offset ``b``); swapping
    offsets instead of arrays avoids reference counting in the hot loop.
    """
    cell_start, gx0, gy0, cw, ch, nx, ny = grid
    bx0, bx1, by0, by1 = box
    cap = sv.shape[0]
    a = 0
    b = cap
    xp = sx[p]
    yp = sy[p]
    dupq = -1
    if periodic:
        x0 = -period
        x1 = period
    else:
        x0 = bx0 - xp
        x1 = bx1 - xp
    y0 = by0 - yp
    y1 = by1 - yp
    small = False
    if b0 > 0.0:
        if -b0 > x0:
            x0 = -b0
            small = True
        if b0 < x1:
            x1 = b0
            small = True
        if -b0 > y0:
            y0 = -b0
            small = True
        if b0 < y1:
            y1 = b0
            small = True
    vx[0] = x0
    vy[0] = y0
    vx[1] = x1
    vy[1] = y0
    vx[2] = x1
    vy[2] = y1
    vx[3] = x0
    vy[3] = y1
    for k in range(4):
        vg[k] = -1
    n = 4
    rmax2 = 0.0
    for k in range(n):
        rmax2 = max(rmax2, vx[k] * vx[k] + vy[k] * vy[k])
    ci = min(max(int((xp - gx0) / cw), 0), nx - 1)
    cj = min(max(int((yp - gy0) / ch), 0), ny - 1)
    r = 0
    while True:
        for side in range(4):
            # ring r: rows cj-r and cj+r in full, columns ci-r and ci+r inside
            if r == 0:
                if side > 0:
                    break
                i_lo = ci
                i_hi = ci
                j_lo = cj
                j_hi = cj
            elif side == 0:
                i_lo = ci - r
                i_hi = ci + r
                j_lo = cj - r
                j_hi = cj - r
            elif side == 1:
                i_lo = ci - r
                i_hi = ci + r
                j_lo = cj + r
                j_hi = cj + r
            elif side == 2:
                i_lo = ci - r
                i_hi = ci - r
                j_lo = cj - r + 1
                j_hi = cj + r - 1
            else:
                i_lo = ci + r
                i_hi = ci + r
                j_lo = cj - r + 1
                j_hi = cj + r - 1
            for j in range(max(j_lo, 0), min(j_hi, ny - 1) + 1):
                for i in range(i_lo, i_hi + 1):
                    if periodic:
                        im = i % nx
                        shift = ((i - im) // nx) * period
                    else:
                        if i < 0 or i >= nx:
                            continue
                        im = i
                        shift = 0.0
                    c = j * nx + im
                    for q in range(cell_start[c], cell_start[c + 1]):
                        if q == p and shift == 0.0:
                            continue
                        wx = sx[q] + shift - xp
                        wy = sy[q] - yp
                        d2 = wx * wx + wy * wy
                        if d2 >= 4.0 * rmax2:
                            continue
                        if d2 <= dup_tol2:
                            dupq = q
                            continue
                        # cut by the half plane v.w <= |w|^2 / 2
                        hw = 0.5 * d2
                        eps = clip_rtol * d2
                        anyout = False
                        for k in range(n):
                            s = vx[a + k] * wx + vy[a + k] * wy - hw
                            sv[k] = s
                            if s > eps:
                                anyout = True
                        if not anyout:
                            continue
                        if n + 1 > cap:
                            return 0, rmax2, 1, dupq
                        m = 0
                        rmax2 = 0.0
                        for k in range(n):
                            k2 = k + 1 if k + 1 < n else 0
                            si = sv[k]
                            sj = sv[k2]
                            ini = si <= eps
                            inj = sj <= eps
                            if ini:
                                xx = vx[a + k]
                                yy = vy[a + k]
                                vx[b + m] = xx
                                vy[b + m] = yy
                                vg[b + m] = vg[a + k]
                                rmax2 = max(rmax2, xx * xx + yy * yy)
                                m += 1
                            if ini != inj:
                                f = min(max(si / (si - sj), 0.0), 1.0)
                                xx = vx[a + k] + f * (vx[a + k2] - vx[a + k])
                                yy = vy[a + k] + f * (vy[a + k2] - vy[a + k])
                                vx[b + m] = xx
                                vy[b + m] = yy
                                vg[b + m] = q if ini else vg[a + k]
                                rmax2 = max(rmax2, xx * xx + yy * yy)
                                m += 1
                        a, b = b, a
                        n = m
                        if n < 3:
                            return 0, rmax2, 2, dupq
        # distance from p to the outside of the searched block of grid cells
        rcov = np.inf
        if periodic or ci - r > 0:
            rcov = min(rcov, xp - (gx0 + (ci - r) * cw))
        if periodic or ci + r + 1 < nx:
            rcov = min(rcov, gx0 + (ci + r + 1) * cw - xp)
        if cj - r > 0:
            rcov = min(rcov, yp - (gy0 + (cj - r) * ch))
        if cj + r + 1 < ny:
            rcov = min(rcov, gy0 + (cj + r + 1) * ch - yp)
        if 4.0 * rmax2 <= rcov * rcov:
            break  # no farther point can cut the cell: it is final
        r += 1
    # merge vertices closer than merge_rtol * cell size
    tol2 = merge_rtol * merge_rtol * rmax2
    start = -1
    for k in range(n):
        km = k - 1 if k > 0 else n - 1
        if (vx[a + k] - vx[a + km]) ** 2 + (vy[a + k] - vy[a + km]) ** 2 > tol2:
            start = k
            break
    if start < 0:
        return 0, rmax2, 2, dupq
    nk = 0
    for k in range(n):
        kk = start + k
        if kk >= n:
            kk -= n
        kk += a
        if nk > 0 and (vx[kk] - ox[nk - 1]) ** 2 + (vy[kk] - oy[nk - 1]) ** 2 <= tol2:
            og[nk - 1] = vg[kk]  # the merged edge continues with kk's edge
            continue
        ox[nk] = vx[kk]
        oy[nk] = vy[kk]
        og[nk] = vg[kk]
        nk += 1
    if nk < 3:
        return nk, rmax2, 2, dupq
    if small:
        for k in range(nk):
            if og[k] < 0:
                return nk, rmax2, 3, dupq
    return nk, rmax2, 0, dupq


@numba.njit(cache=True)
def _cells_serial(which, sx, sy, grid, periodic, period, box, dom, dup_tol2, b0, clip_rtol,
                  merge_rtol, circle_rtol, cap, fill, offsets, area, perim, nsides, flags, dup,
                  overflow, out_vx, out_vy, out_gen, out_len):
    """Area, perimeter, sides and exclusion flags of the cells ``which``.

    ``flags`` bit 1: unbounded (touches the box) or collapsed; bit 2: a vertex
    circle leaves the data domain. With ``fill``, also writes vertices
    (absolute, around the wrapped point), edge neighbours and edge lengths at
    ``offsets[p]``.
    """
    vx = np.empty(2 * cap)
    vy = np.empty(2 * cap)
    vg = np.empty(2 * cap, dtype=np.int64)
    sv = np.empty(cap)
    ox = np.empty(cap)
    oy = np.empty(cap)
    og = np.empty(cap, dtype=np.int64)
    for w in range(which.shape[0]):
        p = which[w]
        n, _, code, dq = _clip_cell(p, sx, sy, grid, periodic, period, box, dup_tol2, b0,
                                    clip_rtol, merge_rtol, vx, vy, vg, sv, ox, oy, og)
        if dq >= 0:
            dup[p] = dq
        if code == 1:
            overflow[p] = True
            continue
        if code == 2:
            flags[p] = 1
            area[p] = np.nan
            perim[p] = np.nan
            nsides[p] = 0
            continue
        xp = sx[p]
        yp = sy[p]
        a2 = 0.0
        per = 0.0
        fl = 0
        for k in range(n):
            k2 = k + 1 if k + 1 < n else 0
            a2 += ox[k] * oy[k2] - ox[k2] * oy[k]
            per += math.sqrt((ox[k2] - ox[k]) ** 2 + (oy[k2] - oy[k]) ** 2)
            if og[k] < 0:
                fl = 1
        if fl == 0:
            for k in range(n):
                rho = math.sqrt(ox[k] * ox[k] + oy[k] * oy[k])
                if not _circle_inside(xp + ox[k], yp + oy[k], rho, dom, grid, circle_rtol):
                    fl = 2
                    break
        flags[p] = fl
        area[p] = 0.5 * a2
        perim[p] = per
        nsides[p] = n
        if fill:
            o = offsets[p]
            for k in range(n):
                k2 = k + 1 if k + 1 < n else 0
                out_vx[o + k] = xp + ox[k]
                out_vy[o + k] = yp + oy[k]
                out_gen[o + k] = og[k]
                out_len[o + k] = math.hypot(ox[k2] - ox[k], oy[k2] - oy[k])


@numba.njit(cache=True, parallel=True)
def _cells_parallel(nchunks, which, sx, sy, grid, periodic, period, box, dom, dup_tol2, b0,
                    clip_rtol, merge_rtol, circle_rtol, cap, fill, offsets, area, perim, nsides,
                    flags, dup, overflow, out_vx, out_vy, out_gen, out_len):
    """Run `_cells_serial` on ``nchunks`` contiguous chunks of ``which`` in parallel."""
    nw = which.shape[0]
    for c in numba.prange(nchunks):
        lo = (c * nw) // nchunks
        hi = ((c + 1) * nw) // nchunks
        _cells_serial(which[lo:hi], sx, sy, grid, periodic, period, box, dom, dup_tol2, b0,
                      clip_rtol, merge_rtol, circle_rtol, cap, fill, offsets, area, perim, nsides,
                      flags, dup, overflow, out_vx, out_vy, out_gen, out_len)


@numba.njit(cache=True)
def _segment_distance(px, py, ax, ay, bx, by):
    """Distance from (px, py) to the segment from (ax, ay) to (bx, by)."""
    ex = bx - ax
    ey = by - ay
    l2 = ex * ex + ey * ey
    t = 0.0
    if l2 > 0.0:
        t = min(max(((px - ax) * ex + (py - ay) * ey) / l2, 0.0), 1.0)
    return math.hypot(ax + t * ex - px, ay + t * ey - py)


@numba.njit(cache=True)
def _pool_add(cell, sx, sy, grid, periodic, period, box, clip_rtol, merge_rtol, bufs, slot, cnt,
              pvx, pvy, pgen, pown, pmark, used):
    """Compute the polygon of ``cell`` into the pool (growing it) unless already there."""
    if slot[cell] != -1:
        return pvx, pvy, pgen, pown, pmark, used
    vx, vy, vg, sv, ox, oy, og = bufs
    n, _, code, _ = _clip_cell(cell, sx, sy, grid, periodic, period, box, 0.0, 0.0, clip_rtol,
                               merge_rtol, vx, vy, vg, sv, ox, oy, og)
    if code != 0:
        slot[cell] = -2
        return pvx, pvy, pgen, pown, pmark, used
    if used + n > pvx.shape[0]:
        newcap = 2 * (used + n)
        a = np.empty(newcap)
        a[:used] = pvx[:used]
        pvx = a
        a = np.empty(newcap)
        a[:used] = pvy[:used]
        pvy = a
        b = np.empty(newcap, dtype=np.int64)
        b[:used] = pgen[:used]
        pgen = b
        b = np.empty(newcap, dtype=np.int64)
        b[:used] = pown[:used]
        pown = b
        m = np.zeros(newcap, dtype=np.bool_)
        m[:used] = pmark[:used]
        pmark = m
    for k in range(n):
        pvx[used + k] = sx[cell] + ox[k]
        pvy[used + k] = sy[cell] + oy[k]
        pgen[used + k] = og[k]
        pown[used + k] = cell
        pmark[used + k] = False
    slot[cell] = used
    cnt[cell] = n
    return pvx, pvy, pgen, pown, pmark, used + n


@numba.njit(cache=True)
def _vacuum_flood(seeds, sx, sy, grid, periodic, period, box, alpha, match_tol, clip_rtol,
                  merge_rtol, cap):
    """Cells reached by the free space connected to the outside (see module doc).

    The free space is where a probe disc of radius ``alpha`` fits between the
    points (distance >= alpha from all of them). It retracts onto the part of
    the Voronoi diagram with clearance >= alpha, so it is flooded along that
    graph: from the corners on the box edges (outside the data, clearance >=
    box pad >= alpha) along Voronoi edges whose whole length keeps the probe
    clear, and across cells through shared vertices. Polygons are computed
    only for the cells reached. Returns a bool per (sorted) point.
    """
    npts = sx.shape[0]
    bufs = (np.empty(2 * cap), np.empty(2 * cap), np.empty(2 * cap, dtype=np.int64),
            np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap, dtype=np.int64))
    slot = np.full(npts, -1, dtype=np.int64)
    cnt = np.zeros(npts, dtype=np.int64)
    pvx = np.empty(1024)
    pvy = np.empty(1024)
    pgen = np.empty(1024, dtype=np.int64)
    pown = np.empty(1024, dtype=np.int64)
    pmark = np.zeros(1024, dtype=np.bool_)
    used = 0
    stack = np.empty(1024, dtype=np.int64)
    top = 0
    for s in range(seeds.shape[0]):
        cell = seeds[s]
        pvx, pvy, pgen, pown, pmark, used = _pool_add(cell, sx, sy, grid, periodic, period, box,
                                                      clip_rtol, merge_rtol, bufs, slot, cnt,
                                                      pvx, pvy, pgen, pown, pmark, used)
        base = slot[cell]
        if base < 0:
            continue
        n = cnt[cell]
        for k in range(n):
            kin = base + (k - 1 if k > 0 else n - 1)
            j = base + k
            if (pgen[j] < 0 or pgen[kin] < 0) and not pmark[j]:
                pmark[j] = True
                stack, top = _push(stack, top, j)
    while top > 0:
        top -= 1
        j = stack[top]
        cell = pown[j]
        base = slot[cell]
        n = cnt[cell]
        k = j - base
        jn = base + (k + 1 if k + 1 < n else 0)
        jp = base + (k - 1 if k > 0 else n - 1)
        xj = pvx[j]
        yj = pvy[j]
        for side in range(2):
            if side == 0:
                j2 = jn
                g = pgen[j]
            else:
                j2 = jp
                g = pgen[jp]
            # along the edge of this cell
            if not pmark[j2]:
                if g < 0 or _segment_distance(sx[cell], sy[cell], xj, yj, pvx[j2],
                                              pvy[j2]) >= alpha:
                    pmark[j2] = True
                    stack, top = _push(stack, top, j2)
            # the same vertex in the neighbouring cell across that edge
            if g >= 0:
                pvx, pvy, pgen, pown, pmark, used = _pool_add(g, sx, sy, grid, periodic, period,
                                                              box, clip_rtol, merge_rtol, bufs,
                                                              slot, cnt, pvx, pvy, pgen, pown,
                                                              pmark, used)
                gb = slot[g]
                if gb < 0:
                    continue
                best = -1
                bestd = match_tol
                for m in range(gb, gb + cnt[g]):
                    dx = pvx[m] - xj
                    if periodic:
                        dx -= round(dx / period) * period
                    d = math.hypot(dx, pvy[m] - yj)
                    if d <= bestd:
                        bestd = d
                        best = m
                if best >= 0 and not pmark[best]:
                    pmark[best] = True
                    stack, top = _push(stack, top, best)
    touched = np.zeros(npts, dtype=np.bool_)
    for j in range(used):
        if pmark[j]:
            touched[pown[j]] = True
    return touched


@numba.njit(cache=True)
def _points_inside(x, y, w, dom, grid):
    """True for points farther than ``w`` from the data-domain boundary."""
    out = np.empty(x.shape[0], dtype=np.bool_)
    for k in range(x.shape[0]):
        out[k] = _domain_distance(x[k], y[k], w, dom, w) >= w
    return out


# ==========================================================================
# Validation
# ==========================================================================
def _as_points(points: ArrayLike) -> np.ndarray:
    try:
        pts = np.array(points, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"points must be a numeric (N, 2) array of x, y coordinates; {exc}.") \
            from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2) (x, y per row), got shape {pts.shape}.")
    if pts.shape[0] < 3:
        raise ValueError(f"need at least 3 points for a Voronoi tessellation, got {pts.shape[0]}.")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"points must be finite, but point {i} is ({pts[i, 0]}, {pts[i, 1]}) "
            f"({int(bad.sum())} non-finite rows in all)."
        )
    return pts


def _as_period(period, pts: np.ndarray) -> float | None:
    if period is None:
        return None
    try:
        per = float(period)
    except (TypeError, ValueError):
        raise ValueError(f"period must be a positive number (box width) or None, got {period!r}.") \
            from None
    if not math.isfinite(per) or per <= 0.0:
        raise ValueError(f"period must be a finite positive box width, got {period!r}.")
    spread = float(np.ptp(pts[:, 0]))
    if spread > per:
        raise ValueError(
            f"period {per:g} is smaller than the x-spread {spread:g} of the points; "
            "pass the box width (all x must fit in one period)."
        )
    return per


def _as_distance(value, name: str, allow_zero: bool) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a distance (a number), got {value!r}.") from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        need = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a finite {need} distance, got {value!r}.")
    return v


def _as_region(region) -> tuple[float, float, float, float] | None:
    if region is None:
        return None
    try:
        vals = tuple(float(v) for v in region)
    except (TypeError, ValueError):
        raise ValueError(f"region must be (x0, x1, y0, y1), got {region!r}.") from None
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"region must be four finite numbers (x0, x1, y0, y1), got {region!r}.")
    x0, x1, y0, y1 = vals
    if not (x0 < x1 and y0 < y1):
        raise ValueError(f"region (x0, x1, y0, y1) needs x0 < x1 and y0 < y1, got {region!r}.")
    return vals


# ==========================================================================
# Public API
# ==========================================================================
@dataclass(frozen=True)
class CellNeighbors:
    """Voronoi neighbours in compressed-row form (like freud's ``NeighborList``).

    The neighbours of cell ``i`` are ``indices[offsets[i]:offsets[i + 1]]``, in
    counter-clockwise order of the cell's edges; ``lengths`` holds the length of
    the shared Voronoi edge (units of the points). In a periodic box the indices
    are those of the original points (a neighbour across x = 0 or x = L is the
    point itself, not an image).

    Attributes
    ----------
    offsets : ndarray of int64, shape (N + 1,)
    indices : ndarray of int64, shape (K,)
    lengths : ndarray of float64, shape (K,)
        Edge lengths, units of the points.
    """

    offsets: np.ndarray
    indices: np.ndarray
    lengths: np.ndarray

    @property
    def counts(self) -> np.ndarray:
        """Number of neighbours of each cell, shape (N,)."""
        return np.diff(self.offsets)

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Unique neighbour pairs ``(i, j)`` with ``i < j`` and their edge length.

        Returns
        -------
        pairs : ndarray of int64, shape (M, 2)
        lengths : ndarray of float64, shape (M,)
            For a pair seen from both cells, the mean of the two lengths.
        """
        owner = np.repeat(np.arange(self.offsets.size - 1), self.counts)
        i = np.minimum(owner, self.indices)
        j = np.maximum(owner, self.indices)
        keep = i != j
        key = np.stack([i[keep], j[keep]], axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.ravel()
        total = np.bincount(inv, weights=self.lengths[keep], minlength=len(uniq))
        count = np.bincount(inv, minlength=len(uniq))
        return uniq.astype(np.int64), total / count


class VoronoiCells:
    """Voronoi cells of a 2D point set: area, perimeter, sides, ζ, neighbours.

    A compute class in the style of ``freud.locality.Voronoi``: the
    constructor computes the per-cell scalars; neighbours and polygons are
    computed on first access.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Disk centres (x, y), any length unit (simulation units of SPEC §1, or mm).
    period : float, optional
        Box width for a box periodic in x (simulation, SPEC §1); x may lie
        anywhere within one period (e.g. in [0, L), or slightly outside) and is
        wrapped. ``None`` (default): an open point set (experiment).
    region : tuple of float (x0, x1, y0, y1), optional
        Measuring region in the units of ``points``: cells of points outside it
        are excluded (status ``REGION``). With a period, an x-range of at least
        one period means "all x".
    exclude_within : float, optional
        Also exclude points closer than this to the region's edge (or, without
        a region, to the data domain's boundary), units of ``points``. SPEC §6
        for experiments: 2 d (``config.EXPERIMENT_EXCLUDE_DIAMETERS * d``).
        Default 0.
    probe_radius : float, optional
        Radius of the probe disc that defines the free space (vacuum) around the
        packing, units of ``points``. Default ``config.PROBE_SPACINGS`` times the
        mean spacing sqrt(domain area / N), about one disk diameter for a dense
        packing; pass the disk diameter d to tie it to the disks.

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        The points as given.
    period : float or None
    area : ndarray, shape (N,)
        Cell area S (units², NaN for excluded cells).
    perimeter : ndarray, shape (N,)
        Cell perimeter C (units, NaN for excluded cells).
    n_sides : ndarray of int64, shape (N,)
        Number of Voronoi edges after merging degenerate vertices (0 if excluded).
    zeta : ndarray, shape (N,)
        Shape factor ζ = C²/(4πS), dimensionless (NaN for excluded cells).
    status : ndarray of int8, shape (N,)
        `CellStatus` code of each cell.
    valid : ndarray of bool, shape (N,)
        ``status == CellStatus.VALID``.
    probe_radius : float
        The probe radius used (units of ``points``).
    spacing : float
        Mean point spacing sqrt(domain area / N) (units of ``points``).

    Notes
    -----
    The exclusion rule (which cells are "determined by the data" and which
    touch the free surface, SPEC §6) is described in the docstring of the
    `compare.voronoi` module.

    Examples
    --------
    >>> import numpy as np, compare
    >>> g = np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0)), -1).reshape(-1, 2)
    >>> cells = compare.VoronoiCells(g, period=10.0)
    >>> bool(np.allclose(cells.zeta[cells.valid], 4 / np.pi)), int(cells.n_sides.max())
    (True, 4)
    """

    def __init__(
        self,
        points: ArrayLike,
        period: float | None = None,
        *,
        region: tuple[float, float, float, float] | None = None,
        exclude_within: float = 0.0,
        probe_radius: float | None = None,
    ) -> None:
        pts = _as_points(points)
        self.points = pts
        self.period = _as_period(period, pts)
        self.region = _as_region(region)
        self.exclude_within = _as_distance(exclude_within, "exclude_within", allow_zero=True)
        probe = None if probe_radius is None else _as_distance(probe_radius, "probe_radius",
                                                                allow_zero=False)
        self._setup(probe)
        self._compute_scalars()
        self._neighbors: CellNeighbors | None = None
        self._polygons: list[np.ndarray] | None = None

    # ------------------------------------------------------------------ setup
    def _setup(self, probe: float | None) -> None:
        pts = self.points
        n = pts.shape[0]
        x = pts[:, 0].copy()
        y = pts[:, 1].copy()
        per = self.period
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
        self.spacing = spacing
        self.probe_radius = float(alpha)
        self._x, self._y = x, y
        self._order = order
        self._sx, self._sy = x[order], y[order]
        self._grid = grid
        self._dom = dom
        self._box = (xmin - pad, xmax + pad, ymin - pad, ymax + pad)
        self._dup_tol = config.DUPLICATE_RTOL * spacing
        # tolerances of the kernels, read now (not frozen at import) and kept, so
        # that the lazily computed polygons use the same ones as the scalars
        self._clip_rtol = float(config.CLIP_RTOL)
        self._merge_rtol = float(config.EDGE_MERGE_RTOL)
        self._circle_rtol = float(config.CIRCLE_RTOL)

    def _run(self, which: np.ndarray, fill: bool, offsets: np.ndarray,
             outs: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
        """Kernel on sorted indices ``which``; results indexed by sorted index."""
        n = self.points.shape[0]
        area = np.full(n, np.nan)
        perim = np.full(n, np.nan)
        nsides = np.zeros(n, dtype=np.int64)
        flags = np.ones(n, dtype=np.int8)
        dup = np.full(n, -1, dtype=np.int64)
        overflow = np.zeros(n, dtype=np.bool_)
        periodic = self.period is not None
        per = float(self.period) if periodic else 1.0
        cap = config.POLYGON_CAPACITY
        nchunks = max(1, min(numba.get_num_threads() * 8, which.size // 256))
        pending = which
        while pending.size:
            overflow[:] = False
            _cells_parallel(nchunks, pending, self._sx, self._sy, self._grid, periodic, per,
                            self._box, self._dom, self._dup_tol**2,
                            config.START_BOX_SPACINGS * self.spacing, self._clip_rtol,
                            self._merge_rtol, self._circle_rtol, cap, fill, offsets,
                            area, perim, nsides, flags, dup, overflow, *outs)
            pending = np.flatnonzero(overflow).astype(np.int64)
            cap *= 4
            nchunks = 1
        self._cap = cap
        found = np.flatnonzero(dup >= 0)
        if found.size:
            i = int(self._order[found[0]])
            j = int(self._order[dup[found[0]]])
            dist = float(np.hypot(*(self.points[i] - self.points[j])))
            if self.period is not None:
                dx = abs(self.points[i, 0] - self.points[j, 0]) % self.period
                dist = float(np.hypot(min(dx, self.period - dx),
                                      self.points[i, 1] - self.points[j, 1]))
            raise ValueError(
                f"points {min(i, j)} and {max(i, j)} coincide (distance {dist:.3g} <= duplicate "
                f"tolerance {self._dup_tol:.3g}); remove duplicate points."
            )
        return area, perim, nsides, flags

    @staticmethod
    def _dummy_outs() -> tuple[np.ndarray, ...]:
        return (np.empty(1), np.empty(1), np.empty(1, dtype=np.int64), np.empty(1))

    def _compute_scalars(self) -> None:
        n = self.points.shape[0]
        which = np.arange(n, dtype=np.int64)
        area_s, perim_s, nsides_s, flags_s = self._run(which, False, np.zeros(1, np.int64),
                                                       self._dummy_outs())
        periodic = self.period is not None
        seeds = np.flatnonzero(flags_s & 1).astype(np.int64)
        cap = max(self._cap, 4 * int(nsides_s.max(initial=0)) + 64)
        touched_s = _vacuum_flood(seeds, self._sx, self._sy, self._grid, periodic,
                                  float(self.period) if periodic else 1.0, self._box,
                                  self.probe_radius, config.VERTEX_MATCH_RTOL * self.spacing,
                                  self._clip_rtol, self._merge_rtol, cap)
        status_s = np.full(n, CellStatus.VALID, dtype=np.int8)
        status_s[touched_s] = CellStatus.SURFACE
        status_s[flags_s != 0] = CellStatus.BOUNDARY
        # back to the caller's order
        order = self._order
        area = np.empty(n)
        perim = np.empty(n)
        nsides = np.empty(n, dtype=np.int64)
        status = np.empty(n, dtype=np.int8)
        area[order] = area_s
        perim[order] = perim_s
        nsides[order] = nsides_s
        status[order] = status_s
        status[(status == CellStatus.VALID) & ~self._region_mask()] = CellStatus.REGION
        valid = status == CellStatus.VALID
        area[~valid] = np.nan
        perim[~valid] = np.nan
        nsides[~valid] = 0
        with np.errstate(invalid="ignore", divide="ignore"):
            zeta = perim**2 / (4.0 * np.pi * area)
        self.area = area
        self.perimeter = perim
        self.n_sides = nsides
        self.zeta = zeta
        self.status = status
        self.valid = valid

    def _region_mask(self) -> np.ndarray:
        """True for points kept by ``region`` / ``exclude_within`` (caller's order)."""
        x, y = self._x, self._y
        w = self.exclude_within
        if self.region is None:
            if w == 0.0:
                return np.ones(x.size, dtype=bool)
            return _points_inside(x, y, w, self._dom, self._grid)
        x0, x1, y0, y1 = self.region
        keep = (y >= y0 + w) & (y <= y1 - w)
        if self.period is not None and x1 - x0 >= self.period:
            return keep
        dx = np.mod(x - x0, self.period) if self.period is not None else x - x0
        return keep & (dx >= w) & (dx <= (x1 - x0) - w)

    # ------------------------------------------------------------ geometry
    def _compute_geometry(self) -> None:
        """Polygons and neighbours of all cells, as CSR arrays in the caller's order."""
        n = self.points.shape[0]
        order = self._order
        which = np.arange(n, dtype=np.int64)
        _, _, counts_s, _ = self._run(which, False, np.zeros(1, np.int64), self._dummy_outs())
        off_s = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts_s, out=off_s[1:])
        total = int(off_s[-1])
        outs = (np.empty(total), np.empty(total), np.empty(total, dtype=np.int64),
                np.empty(total))
        self._run(which, True, off_s, outs)
        vx_s, vy_s, gen_s, len_s = outs
        # reorder the CSR blocks from sorted to the caller's order
        inv = np.empty(n, dtype=np.int64)
        inv[order] = np.arange(n)  # inv[original] = sorted index
        counts = counts_s[inv]
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=offsets[1:])
        src = np.repeat(off_s[inv] - offsets[:-1], counts) + np.arange(total)
        vx, vy, gen, length = vx_s[src], vy_s[src], gen_s[src], len_s[src]
        owner = np.repeat(np.arange(n), counts)
        if self.period is not None:
            vx = vx + (self.points[:, 0] - self._x)[owner]  # around the points as given
        self._poly_offsets = offsets
        self._poly_xy = np.stack([vx, vy], axis=1)
        keep = gen >= 0
        ncount = np.bincount(owner[keep], minlength=n)
        noff = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(ncount, out=noff[1:])
        self._neighbors = CellNeighbors(noff, order[gen[keep]], length[keep])

    @property
    def neighbors(self) -> CellNeighbors:
        """Voronoi neighbours of every cell (`CellNeighbors`, computed on first access).

        Given for all cells; for unbounded cells the edges on the drawing box
        are left out.
        """
        if self._neighbors is None:
            self._compute_geometry()
        return self._neighbors

    def cell_polygons(self) -> list[np.ndarray]:
        """Vertices of every cell, counter-clockwise, as a list of (k, 2) arrays.

        Computed on first call. Units of the points. In a periodic box the
        polygon of a point surrounds the point as given (unwrapped: a cell of a
        point near x = 0 may extend to x < 0). Unbounded cells are cut by the
        data bounding box padded by ``config.BOX_PAD_SPACINGS`` mean spacings
        (at least two probe radii).
        """
        if self._polygons is None:
            if self._neighbors is None:
                self._compute_geometry()
            off = self._poly_offsets
            xy = self._poly_xy
            self._polygons = [xy[off[i]:off[i + 1]] for i in range(off.size - 1)]
        return self._polygons

    # ------------------------------------------------------------ outputs
    def to_dataframe(self) -> pd.DataFrame:
        """One row per point: x, y, area, perimeter, n_sides, zeta, zeta_class, status, valid."""
        names = [s.name.lower() for s in CellStatus]
        return pd.DataFrame(
            {
                "x": self.points[:, 0],
                "y": self.points[:, 1],
                "area": self.area,
                "perimeter": self.perimeter,
                "n_sides": self.n_sides,
                "zeta": self.zeta,
                "zeta_class": zeta_class(self.zeta),
                "status": pd.Categorical.from_codes(self.status.astype(np.int64),
                                                    categories=names),
                "valid": self.valid,
            }
        )

    def __len__(self) -> int:
        return self.points.shape[0]

    def __repr__(self) -> str:
        kind = "open" if self.period is None else f"periodic in x, period={self.period:g}"
        return f"<VoronoiCells: {len(self)} points ({kind}), {int(self.valid.sum())} valid cells>"


def shape_factors(
    points: ArrayLike,
    period: float | None = None,
    *,
    region: tuple[float, float, float, float] | None = None,
    exclude_within: float = 0.0,
    probe_radius: float | None = None,
) -> np.ndarray:
    """Shape factor ζ = C²/(4πS) of each point's Voronoi cell (paper Eq. (1), SPEC §6).

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Disk centres (x, y), any length unit.
    period : float, optional
        Box width of a box periodic in x (simulation); ``None`` for an open set
        (experiment).
    region, exclude_within, probe_radius
        Optional measuring region, edge distance and free-space probe radius,
        see `VoronoiCells`.

    Returns
    -------
    ndarray, shape (N,)
        ζ of each cell (dimensionless), NaN for excluded cells: unbounded or
        not determined by the data (see `compare.voronoi`), or outside the region.

    Examples
    --------
    >>> import numpy as np, compare
    >>> rows = [(i + 0.5 * (j % 2), j * np.sqrt(3) / 2) for j in range(12) for i in range(10)]
    >>> z = compare.shape_factors(rows, period=10.0)
    >>> bool(np.allclose(z[~np.isnan(z)], 2 * np.sqrt(3) / np.pi))
    True
    """
    return VoronoiCells(points, period, region=region, exclude_within=exclude_within,
                        probe_radius=probe_radius).zeta
