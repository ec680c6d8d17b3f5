"""Numba kernels of the Voronoi tessellation (private to `compare.voronoi`).

What is here, in four sections: the signed distance to the data domain (the
test that a vertex circle lies inside it, the per-grid-cell lower bound that
makes the test quick, the ``exclude_within`` mask); the Voronoi cell of one
point, cut out of a box by bisectors found ring by ring on the grid; the loop
over all cells (area, perimeter, sides, exclusion flags, optionally the
polygons), serial and in parallel chunks; the flood of the free space from
outside that marks the cells at the free surface. The rules these implement
are described in the `compare.voronoi` module docstring.

Every kernel takes arrays and scalars (and fixed tuples of them, below) only:
the tolerances (``config.CLIP_RTOL``, ``config.EDGE_MERGE_RTOL``,
``config.CIRCLE_RTOL``) are arguments, passed by `compare.voronoi` from
`compare.config` at call time, and no kernel reads a module global other than
another kernel of this file, ``np``/``math`` and builtins. A global would be
frozen into the on-disk cache (``cache=True``) and survive an edit of
`compare.config`.

Why one file: these kernels form one call graph (the loop over cells calls
the domain test and the cell clipping; the flood calls the cell clipping
too). Numba's cache notices edits only in the file of the cached function,
not in the files of the kernels it calls and inlines (documented limitation;
checked with numba 0.68), so a kernel split from its callers would keep
running stale compiled code after an edit. `tests/test_voronoi.py` checks that
every kernel called by a kernel is defined in the same file.

Records passed as tuples (all lengths in the units of the points):

``grid = (cell_start, gx0, gy0, cw, ch, nx, ny)``
    Neighbour grid: ``cell_start`` int64 (nx * ny + 1,), start of each grid
    cell (row-major, ``j * nx + i``) in the grid-sorted points ``sx, sy``;
    ``(gx0, gy0)`` lower-left corner, ``cw, ch`` cell sides, ``nx, ny`` cells
    per axis. Periodic in x (period ``nx * cw``) when the box is.
``dom = (ux, uy, lx, lyn, xlo, xhi, rad_max, safe, periodic, period)``
    Data domain: upper hull chain ``ux, uy`` (k,) and lower chain ``lx, lyn``
    (m,) with y negated (both sorted by x), x-limits ``xlo, xhi``, the
    largest radius a circle inside can have ``rad_max``, the quick-acceptance
    grid ``safe`` float64 (ny, nx) (`_safe_grid`), ``periodic`` bool and
    ``period`` (1.0 when not periodic). Periodic: the band between the lowest
    and highest point.
``box = (bx0, bx1, by0, by1)``
    Starting box of every cell (the padded data bounding box; periodic: x
    within one period of the point instead).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from compare.jit import njit


# ==========================================================================
# Distance to the data domain (vertex circles, region mask)
# ==========================================================================
@njit(cache=True)
def _chain_min_distance(cx, cy, half_window, vx, vy, stop_below):
    """Smallest distance of (cx, cy) below the lines of the chain edges.

    Parameters
    ----------
    cx, cy : float
        The point (units of the points).
    half_window : float
        Only edges overlapping [cx - half_window, cx + half_window] in x are used.
    vx, vy : ndarray, shape (k,)
        Vertices of an upper convex chain, x increasing.
    stop_below : float
        Return as soon as a value below this is found.

    Returns
    -------
    float
        Minimum signed distance below the supporting lines of those edges
        (positive below the chain), ``inf`` when no edge overlaps the window.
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


@njit(cache=True)
def _domain_distance(cx, cy, half_window, dom, stop_below):
    """Signed distance of a point to the boundary of the (convex) data domain.

    Parameters
    ----------
    cx, cy : float
        The point (units of the points); x is wrapped into the period.
    half_window : float
        Half-width in x of the boundary edges used. The value is exact for
        points inside whose true distance is below ``half_window`` (minimum
        over the supporting lines of the boundary edges that overlap the
        window in x); otherwise a value >= min(true, window) is not
        guaranteed -- callers use a window at least the radius they test.
    dom : tuple
        Data domain (module docstring).
    stop_below : float
        Return early once the value drops below this.

    Returns
    -------
    float
        Distance to the boundary, positive inside (units of the points).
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


@njit(cache=True)
def _circle_inside(cx, cy, rad, dom, grid, circle_rtol):
    """True when the circle (cx, cy, rad) lies inside the data domain.

    Parameters
    ----------
    cx, cy, rad : float
        Centre and radius of the circle (units of the points).
    dom, grid : tuple
        Data domain and neighbour grid (module docstring); ``dom``'s ``safe``
        gives a quick acceptance on the grid cell of the centre.
    circle_rtol : float
        The circle may stick out by ``circle_rtol * rad``
        (``config.CIRCLE_RTOL``), so that circles tangent to a straight hull
        edge are accepted.

    Returns
    -------
    bool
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


@njit(cache=True)
def _safe_grid(grid, dom, window):
    """Per grid cell, a lower bound of the domain distance over the cell.

    Parameters
    ----------
    grid, dom : tuple
        Neighbour grid and data domain (module docstring; ``dom``'s ``safe``
        is not used).
    window : float
        Cap of the stored distances (units of the points).

    Returns
    -------
    ndarray, shape (ny, nx)
        The minimum over the cell's four corners of min(distance, window):
        exact distances below ``window``, capped at ``window`` (a valid lower
        bound, since the distance to the boundary of a convex set is concave).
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


@njit(cache=True)
def _points_inside(x, y, w, dom, grid):
    """True for points farther than ``w`` from the data-domain boundary.

    Parameters
    ----------
    x, y : ndarray, shape (N,)
        The points (units of the points).
    w : float
        Distance from the boundary (``exclude_within``).
    dom, grid : tuple
        Data domain and neighbour grid (module docstring).

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    out = np.empty(x.shape[0], dtype=np.bool_)
    for k in range(x.shape[0]):
        out[k] = _domain_distance(x[k], y[k], w, dom, w) >= w
    return out


# ==========================================================================
# One cell: cutting the box down with bisectors
# ==========================================================================
@njit(cache=True)
def _clip_cell(p, sx, sy, grid, periodic, period, box, dup_tol2, b0, clip_rtol, merge_rtol,
               vx, vy, vg, sv, ox, oy, og):
    """Voronoi cell of point ``p`` (index into the grid-sorted arrays ``sx, sy``).

    Starts from the box and cuts it with the bisectors of the points found ring
    by ring on the grid, until the searched disc has twice the radius of the
    cell's farthest vertex. The search starts from a square of half-width
    ``b0`` around the point (typical cells fit in a few spacings, so fewer
    candidate bisectors cut a huge polygon); if the final cell still touches
    that square it is redone from the full box.

    Parameters
    ----------
    p : int
        Index of the point in ``sx, sy``.
    sx, sy : ndarray, shape (N,)
        Points sorted by grid cell (wrapped into the period).
    grid, box : tuple
        Neighbour grid and starting box (module docstring).
    periodic : bool
    period : float
        Box width (unused when not periodic).
    dup_tol2 : float
        Squared duplicate distance: closer points are reported, not used.
    b0 : float
        Half-width of the small starting square; 0 for the full box.
    clip_rtol : float
        A vertex within ``clip_rtol * |q - p|`` of the bisector of p and q is
        not cut (``config.CLIP_RTOL``).
    merge_rtol : float
        Consecutive vertices closer than ``merge_rtol`` times the largest
        vertex distance are merged (``config.EDGE_MERGE_RTOL``).
    vx, vy : ndarray, shape (2 * cap,)
    vg : ndarray of int64, shape (2 * cap,)
    sv : ndarray, shape (cap,)
        Work buffers.
    ox, oy : ndarray, shape (cap,)
        Output: the merged polygon relative to the point, counter-clockwise.
    og : ndarray of int64, shape (cap,)
        Output: ``og[k]`` is the point across the edge from vertex k to vertex
        k+1 (-1: box edge).

    Returns
    -------
    n : int
        Number of vertices written.
    rmax2 : float
        Squared largest vertex distance.
    code : int
        0 ok, 1 buffer overflow (retry with a larger ``cap``), 2 collapsed.
    dup : int
        Index of a duplicate of ``p`` in ``sx, sy``, or -1.
    """
    nk, rmax2, code, dupq = _clip_cell_box(p, sx, sy, grid, periodic, period, box, dup_tol2,
                                           b0, clip_rtol, merge_rtol, vx, vy, vg, sv, ox, oy, og)
    if code == 3:  # the cell reached the small starting box: redo from the full box
        nk, rmax2, code, dupq = _clip_cell_box(p, sx, sy, grid, periodic, period, box, dup_tol2,
                                               0.0, clip_rtol, merge_rtol, vx, vy, vg, sv, ox, oy,
                                               og)
    return nk, rmax2, code, dupq


@njit(cache=True)
def _clip_cell_box(p, sx, sy, grid, periodic, period, box, dup_tol2, b0, clip_rtol, merge_rtol,
                   vx, vy, vg, sv, ox, oy, og):
    """`_clip_cell` from the full box (b0 = 0) or a square of half-width b0.

    Same parameters and returns as `_clip_cell`, and code 3 when a polygon
    edge still lies on the small square. The polygon lives in one half of the
    double-size buffers ``vx, vy, vg`` (offset ``a``) and is cut into the
    other half (offset ``b``); swapping offsets instead of arrays avoids
    reference counting in the hot loop.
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


# ==========================================================================
# All cells: area, perimeter, sides, exclusion flags, polygons
# ==========================================================================
@njit(cache=True)
def _cells_serial(which, sx, sy, grid, periodic, period, box, dom, dup_tol2, b0, clip_rtol,
                  merge_rtol, circle_rtol, cap, fill, offsets, area, perim, nsides, flags, dup,
                  overflow, out_vx, out_vy, out_gen, out_len):
    """Area, perimeter, sides and exclusion flags of the cells ``which``.

    Parameters
    ----------
    which : ndarray of int64, shape (M,)
        Indices into ``sx, sy`` of the cells to compute.
    sx, sy, grid, periodic, period, box, dup_tol2, b0, clip_rtol, merge_rtol
        As in `_clip_cell`.
    dom : tuple
        Data domain (module docstring).
    circle_rtol : float
        Tolerance of the vertex-circle test, see `_circle_inside`.
    cap : int
        Vertex capacity of the polygon buffers.
    fill : bool
        Also write vertices, neighbours and edge lengths.
    offsets : ndarray of int64, shape (N + 1,)
        With ``fill``: start of each cell's block in the ``out_*`` arrays.
    area, perim : ndarray, shape (N,)
        Output: area (units²) and perimeter (units), NaN for collapsed cells.
    nsides : ndarray of int64, shape (N,)
        Output: number of vertices (0 for collapsed cells).
    flags : ndarray of int8, shape (N,)
        Output: 0 valid; 1 unbounded (touches the box) or collapsed; 2 a
        vertex circle leaves the data domain.
    dup : ndarray of int64, shape (N,)
        Output: index of a duplicate point, left unchanged when none.
    overflow : ndarray of bool, shape (N,)
        Output: True where the polygon buffer was too small (area, perimeter,
        sides and flags of that cell are not written).
    out_vx, out_vy : ndarray, shape (K,)
        With ``fill``: vertices (absolute, around the wrapped point).
    out_gen : ndarray of int64, shape (K,)
        With ``fill``: neighbour across each edge (-1: box edge).
    out_len : ndarray, shape (K,)
        With ``fill``: length of each edge (units).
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


@njit(cache=True, parallel=True)
def _cells_parallel(nchunks, which, sx, sy, grid, periodic, period, box, dom, dup_tol2, b0,
                    clip_rtol, merge_rtol, circle_rtol, cap, fill, offsets, area, perim, nsides,
                    flags, dup, overflow, out_vx, out_vy, out_gen, out_len):
    """Run `_cells_serial` on ``nchunks`` contiguous chunks of ``which`` in parallel.

    ``nchunks`` (int) is the number of chunks; the other arguments are those
    of `_cells_serial`. Chunks write disjoint entries of the outputs.
    """
    nw = which.shape[0]
    for c in prange(nchunks):
        lo = (c * nw) // nchunks
        hi = ((c + 1) * nw) // nchunks
        _cells_serial(which[lo:hi], sx, sy, grid, periodic, period, box, dom, dup_tol2, b0,
                      clip_rtol, merge_rtol, circle_rtol, cap, fill, offsets, area, perim, nsides,
                      flags, dup, overflow, out_vx, out_vy, out_gen, out_len)


# ==========================================================================
# Free surface: flood of the free space connected to the outside
# ==========================================================================
@njit(cache=True)
def _push(stack, top, value):
    """Push ``value`` on an int64 stack of ``top`` entries, doubling it when full.

    Returns
    -------
    (stack, top) : the (possibly new) stack array and the new number of entries.
    """
    if top == stack.shape[0]:
        grown = np.empty(2 * top, dtype=np.int64)
        grown[:top] = stack
        stack = grown
    stack[top] = value
    return stack, top + 1


@njit(cache=True)
def _segment_distance(px, py, ax, ay, bx, by):
    """Distance from (px, py) to the segment from (ax, ay) to (bx, by), same units."""
    ex = bx - ax
    ey = by - ay
    l2 = ex * ex + ey * ey
    t = 0.0
    if l2 > 0.0:
        t = min(max(((px - ax) * ex + (py - ay) * ey) / l2, 0.0), 1.0)
    return math.hypot(ax + t * ex - px, ay + t * ey - py)


@njit(cache=True)
def _pool_add(cell, sx, sy, grid, periodic, period, box, clip_rtol, merge_rtol, bufs, slot, cnt,
              pvx, pvy, pgen, pown, pmark, used):
    """Compute the polygon of ``cell`` into the pool (growing it) unless already there.

    Parameters
    ----------
    cell : int
        Index into ``sx, sy``.
    sx, sy, grid, periodic, period, box, clip_rtol, merge_rtol
        As in `_clip_cell`.
    bufs : tuple of ndarray
        The work buffers ``(vx, vy, vg, sv, ox, oy, og)`` of `_clip_cell`.
    slot : ndarray of int64, shape (N,)
        Start of each cell's vertices in the pool; -1 not yet computed, -2
        failed (overflow or collapsed: the cell is not flooded).
    cnt : ndarray of int64, shape (N,)
        Number of vertices of each pooled cell.
    pvx, pvy : ndarray, shape (P,)
        Pool of absolute vertex coordinates.
    pgen, pown : ndarray of int64, shape (P,)
        Neighbour across the edge after each vertex (-1: box edge), and the
        cell the vertex belongs to.
    pmark : ndarray of bool, shape (P,)
        Vertex reached by the flood.
    used : int
        Number of pool entries in use.

    Returns
    -------
    (pvx, pvy, pgen, pown, pmark, used)
        The pool arrays (new ones when grown) and the new number in use.
    """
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


@njit(cache=True)
def _vacuum_flood(seeds, sx, sy, grid, periodic, period, box, alpha, match_tol, clip_rtol,
                  merge_rtol, cap):
    """Cells reached by the free space connected to the outside.

    The free space is where a probe disc of radius ``alpha`` fits between the
    points (distance >= alpha from all of them). It retracts onto the part of
    the Voronoi diagram with clearance >= alpha, so it is flooded along that
    graph: from the corners on the box edges (outside the data, clearance >=
    box pad >= alpha) along Voronoi edges whose whole length keeps the probe
    clear, and across cells through shared vertices. Polygons are computed
    only for the cells reached.

    Parameters
    ----------
    seeds : ndarray of int64, shape (S,)
        Indices into ``sx, sy`` of the cells flagged unbounded or collapsed
        (flag 1 of `_cells_serial`), where the flood starts.
    sx, sy, grid, periodic, period, box, clip_rtol, merge_rtol
        As in `_clip_cell`.
    alpha : float
        Probe radius (units of the points).
    match_tol : float
        Two vertices of neighbouring cells closer than this are the same
        Voronoi vertex (units of the points).
    cap : int
        Vertex capacity of the polygon buffers.

    Returns
    -------
    ndarray of bool, shape (N,)
        True for the cells (sorted order) that the free space reaches.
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
