"""Pair-distance checks on the engine's arrays (private; see :mod:`granular.system`).

Read-only scans of every pair that a neighbourhood array lists (see
:mod:`granular._cells`): ``first_overlap``, the construction's check that no two
disks overlap, and ``min_pair_distance``, the smallest centre distance and the
lowest centre at a given time (``System.min_distance``).
"""

from __future__ import annotations

import math

from compare.jit import njit
from granular._layout import FT, FVX, FVY, FX, FY, I_N, ICELL, INF, IST, MOVING, P_D, P_G, P_H, P_L


@njit(cache=True, _nrt=False, error_model="numpy")
def first_overlap(fs, ist, nbc, nbn, fpar, ipar, tol):
    """First disk pair closer than d (1 - tol): (i, j, distance) with i < j
    minimal (i mobile, j mobile or bed), or (-1, -1, 0)."""
    N = ipar[I_N]
    L = fpar[P_L]
    H = fpar[P_H]
    d = fpar[P_D]
    lim = d * (1.0 - tol)
    for i in range(N):
        bestj = -1
        bestr = 0.0
        c = ist[i, ICELL]
        for m in range(nbn[c]):
            code = nbc[c, m]
            j = code >> 8
            if j > i:
                rx = fs[i, FX] - (fs[j, FX] + (((code >> 2) & 3) - 1) * L)
                ry = fs[i, FY] - (fs[j, FY] + ((code & 3) - 1) * H)
                r = math.sqrt(rx * rx + ry * ry)
                if r < lim and (bestj < 0 or j < bestj):
                    bestj = j
                    bestr = r
        if bestj >= 0:
            return i, bestj, bestr
    return -1, -1, 0.0


@njit(cache=True, _nrt=False, error_model="numpy")
def min_pair_distance(fs, ist, nbc, nbn, fpar, ipar, t):
    """Smallest centre distance at time t over all pairs with a mobile disk
    (positions extrapolated from the delayed states), and the floor gap."""
    N = ipar[I_N]
    L = fpar[P_L]
    H = fpar[P_H]
    h = 0.5 * fpar[P_G]
    dmin = INF
    ymin = INF
    for i in range(N):
        dti = t - fs[i, FT] if ist[i, IST] == MOVING else 0.0
        xi = fs[i, FX] + fs[i, FVX] * dti
        yi = fs[i, FY] + (fs[i, FVY] - h * dti) * dti
        if yi < ymin:
            ymin = yi
        c = ist[i, ICELL]
        for m in range(nbn[c]):
            code = nbc[c, m]
            j = code >> 8
            if j > i:
                dtj = t - fs[j, FT] if ist[j, IST] == MOVING else 0.0
                xj = fs[j, FX] + fs[j, FVX] * dtj + (((code >> 2) & 3) - 1) * L
                yj = fs[j, FY] + (fs[j, FVY] - h * dtj) * dtj + ((code & 3) - 1) * H
                r = math.sqrt((xi - xj) ** 2 + (yi - yj) ** 2)
                if r < dmin:
                    dmin = r
    return dmin, ymin
