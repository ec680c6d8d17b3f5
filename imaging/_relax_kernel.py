"""Numba kernel: remove overlaps between disks by FIRE minimisation of a soft-disk energy.

Private to :mod:`imaging.dense_packing`. Energy (mm², unit stiffness):
E = ½ Σ_pairs max(0, r_i + r_j − |p_i − p_j|)² + ½ Σ_walls penetration²,
minimised with FIRE (Bitzek et al., PRL 97, 170201, 2006) using a cell list,
minimum-image distances on periodic axes and harmonic walls on the others.
"""

from __future__ import annotations

import numpy as np

from compare.jit import njit

# FIRE parameters (Bitzek et al. 2006, Table I defaults; dt in the units of
# the unit-stiffness, unit-mass harmonic contacts: stable for dt < ~0.6)
_N_MIN = 5
_F_INC = 1.1
_F_DEC = 0.5
_ALPHA0 = 0.1
_F_ALPHA = 0.99
_DT0 = 0.05
_DT_MAX = 0.3


@njit(cache=True)
def _forces(p, rad, lo, span, per, box, cs, ncx, ncy, head, nxt, f):
    n = p.shape[0]
    for c in range(ncx * ncy):
        head[c] = -1
    for i in range(n):
        cx = int((p[i, 0] - lo[0]) / cs[0])
        cy = int((p[i, 1] - lo[1]) / cs[1])
        cx = min(max(cx, 0), ncx - 1)
        cy = min(max(cy, 0), ncy - 1)
        c = cx * ncy + cy
        nxt[i] = head[c]
        head[c] = i
    for i in range(n):
        f[i, 0] = 0.0
        f[i, 1] = 0.0
    max_ov = 0.0
    for cx in range(ncx):
        for cy in range(ncy):
            i = head[cx * ncy + cy]
            while i >= 0:
                for ox in range(-1, 2):
                    qx = cx + ox
                    if per[0]:
                        qx = qx % ncx
                    elif qx < 0 or qx >= ncx:
                        continue
                    for oy in range(-1, 2):
                        qy = cy + oy
                        if per[1]:
                            qy = qy % ncy
                        elif qy < 0 or qy >= ncy:
                            continue
                        j = head[qx * ncy + qy]
                        while j >= 0:
                            if j > i:
                                dx = p[i, 0] - p[j, 0]
                                dy = p[i, 1] - p[j, 1]
                                if per[0]:
                                    dx -= span[0] * np.round(dx / span[0])
                                if per[1]:
                                    dy -= span[1] * np.round(dy / span[1])
                                s = rad[i] + rad[j]
                                d2 = dx * dx + dy * dy
                                if d2 < s * s:
                                    dist = np.sqrt(d2) + 1e-300
                                    ov = s - dist
                                    if ov > max_ov:
                                        max_ov = ov
                                    fx = ov * dx / dist
                                    fy = ov * dy / dist
                                    f[i, 0] += fx
                                    f[i, 1] += fy
                                    f[j, 0] -= fx
                                    f[j, 1] -= fy
                            j = nxt[j]
                i = nxt[i]
    for ax in range(2):
        if not per[ax]:
            for i in range(n):
                ov = box[2 * ax] + rad[i] - p[i, ax]
                if ov > 0.0:
                    f[i, ax] += ov
                    if ov > max_ov:
                        max_ov = ov
                ov = p[i, ax] + rad[i] - box[2 * ax + 1]
                if ov > 0.0:
                    f[i, ax] -= ov
                    if ov > max_ov:
                        max_ov = ov
    return max_ov


@njit(cache=True)
def fire_relax(p, rad, lo, span, per, box, tol, max_steps):
    """Move disks (in place) until no overlap exceeds ``tol``; return the steps taken or -1.

    Parameters
    ----------
    p : float64 array (N, 2), mm; rad : float64 array (N,), mm
    lo, span : float64 arrays (2,), origin and size of the cell grid (mm);
        on a periodic axis the period is ``span``.
    per : bool array (2,), which axes are periodic.
    box : float64 array (4,), (x_lo, x_hi, y_lo, y_hi) walls for disk edges on
        non-periodic axes (mm).
    tol : float, overlap tolerance (mm); max_steps : int.
    """
    n = p.shape[0]
    cs = np.empty(2)
    ncx = max(1, int(span[0] / (2.0 * rad.max())))
    ncy = max(1, int(span[1] / (2.0 * rad.max())))
    cs[0] = span[0] / ncx
    cs[1] = span[1] / ncy
    head = np.empty(ncx * ncy, dtype=np.int64)
    nxt = np.empty(n, dtype=np.int64)
    f = np.zeros((n, 2))
    v = np.zeros((n, 2))
    dt = _DT0
    alpha = _ALPHA0
    n_pos = 0
    for step in range(max_steps):
        for ax in range(2):
            if per[ax]:
                for i in range(n):
                    p[i, ax] = lo[ax] + (p[i, ax] - lo[ax]) % span[ax]
        max_ov = _forces(p, rad, lo, span, per, box, cs, ncx, ncy, head, nxt, f)
        if max_ov <= tol:
            return step
        power = 0.0
        vn = 0.0
        fn = 0.0
        for i in range(n):
            power += f[i, 0] * v[i, 0] + f[i, 1] * v[i, 1]
            vn += v[i, 0] ** 2 + v[i, 1] ** 2
            fn += f[i, 0] ** 2 + f[i, 1] ** 2
        if power > 0.0:
            scale = alpha * np.sqrt(vn) / (np.sqrt(fn) + 1e-300)
            for i in range(n):
                v[i, 0] = (1.0 - alpha) * v[i, 0] + scale * f[i, 0]
                v[i, 1] = (1.0 - alpha) * v[i, 1] + scale * f[i, 1]
            n_pos += 1
            if n_pos > _N_MIN:
                dt = min(dt * _F_INC, _DT_MAX)
                alpha *= _F_ALPHA
        else:
            n_pos = 0
            dt *= _F_DEC
            alpha = _ALPHA0
            for i in range(n):
                v[i, 0] = 0.0
                v[i, 1] = 0.0
        for i in range(n):
            v[i, 0] += dt * f[i, 0]
            v[i, 1] += dt * f[i, 1]
            p[i, 0] += dt * v[i, 0]
            p[i, 1] += dt * v[i, 1]
    return -1
