"""Numba kernel: sub-pixel circle refinement along rays (private to imaging.detect).

For every disk: sample ``n_rays`` intensity profiles along rays
from the first-pass centre (bilinear, ``step`` px apart), find on each ray the
steepest drop from the bright face to the dark outside with a sub-sample
parabolic peak, keep the rays whose outside reaches the dark background and
stays there (the others ran into a touching neighbour, dust or the border),
then fit a circle to the kept edge points: Gauss–Newton on the geometric
residual, with MAD outlier rejection, for a few rounds. Images are sampled as
``sign * I`` so that disks are always bright (``sign = -1`` for dark disks).
"""

from __future__ import annotations

import numpy as np

from compare.jit import njit

# status codes of a refined disk
OK = 0
TOO_FEW_RAYS = 1
LOW_CONTRAST = 2
FIT_FAILED = 3


@njit(cache=True)
def _steepest(csum, lo_q, hi_q, hb):
    """Sample in [lo_q, hi_q] of the steepest drop of a profile (its cumulative sum
    ``csum``) by differences of boxes of ``hb`` samples: (q, difference), q = -1 if none."""
    best = 0.0
    qb = -1
    for q in range(lo_q, hi_q + 1):
        d = (csum[q + 1 + hb] - csum[q + 1]) - (csum[q] - csum[q - hb])
        if d < best:
            best = d
            qb = q
    return qb, best


@njit(cache=True)
def _window_clipped(img, xc, yc, c, sn, s_lo, step, lo, hi, m, clip):
    """Whether a pixel read by the ray's samples lo..hi-1 (of m; the ray from (xc, yc)
    along (c, sn), sample q at s_lo + q step, bilinear) is at ``clip`` or above."""
    for q in range(max(lo, 0), min(hi, m)):
        s = s_lo + q * step
        j = int(np.floor(xc + s * c))
        i = int(np.floor(yc + s * sn))
        if (img[i, j] >= clip or img[i, j + 1] >= clip or img[i + 1, j] >= clip
                or img[i + 1, j + 1] >= clip):
            return True
    return False


@njit(cache=True)
def _ray_noise(px, py, keep, a, b, r, n_rays):
    """The part of the edge points' scatter about the circle (a, b, r) that is noise (px).

    Half the mean square difference of the residuals of kept rays ``lag``
    apart (a variogram at the shortest lag whose rays sample different
    pixels, >= 2 px apart on the rim): the pixel noise differs from ray to
    ray, while what the disk's shape or lighting does to the edge (a ramp's
    shading, a tilt) varies smoothly round the rim and cancels in the
    difference. NaN with fewer than 4 such pairs.
    """
    lag = max(1, int(np.ceil(2.0 * n_rays / (2.0 * np.pi * max(r, 1e-9)))))
    acc = 0.0
    cnt = 0
    for j in range(n_rays):
        i = (j + lag) % n_rays
        if keep[j] and keep[i]:
            dj = np.sqrt((px[j] - a) ** 2 + (py[j] - b) ** 2) - r
            di = np.sqrt((px[i] - a) ** 2 + (py[i] - b) ** 2) - r
            acc += (dj - di) ** 2
            cnt += 1
    return np.sqrt(0.5 * acc / cnt) if cnt >= 4 else np.nan


@njit(cache=True)
def _segment_inside(xa, ya, xb, yb, w, h):
    """True when the segment (xa, ya)-(xb, yb) lies where bilinear sampling of a
    (h, w) image is defined (both ends in [0, w - 1) x [0, h - 1), px)."""
    return not (
        min(xa, xb) < 0.0
        or min(ya, yb) < 0.0
        or max(xa, xb) >= w - 1
        or max(ya, yb) >= h - 1
    )


@njit(cache=True)
def _bilinear(img, x, y):
    j = int(np.floor(x))
    i = int(np.floor(y))
    fx = x - j
    fy = y - i
    v00 = float(img[i, j])
    v01 = float(img[i, j + 1])
    v10 = float(img[i + 1, j])
    v11 = float(img[i + 1, j + 1])
    return (v00 * (1 - fx) + v01 * fx) * (1 - fy) + (v10 * (1 - fx) + v11 * fx) * fy


@njit(cache=True)
def _quantile(v, n, q):
    s = np.sort(v[:n])
    k = q * (n - 1)
    k0 = int(np.floor(k))
    k1 = min(k0 + 1, n - 1)
    return s[k0] + (k - k0) * (s[k1] - s[k0])


@njit(cache=True, inline="always")
def _add_normal3(acc, c0, c1, c2, y):
    """Add the row (c0, c1, c2) with datum y to 3-parameter normal equations held in
    ``acc`` (9,): M's upper triangle m00 m01 m02 m11 m12 m22, then Mᵀy's g0 g1 g2."""
    acc[0] += c0 * c0
    acc[1] += c0 * c1
    acc[2] += c0 * c2
    acc[3] += c1 * c1
    acc[4] += c1 * c2
    acc[5] += c2 * c2
    acc[6] += c0 * y
    acc[7] += c1 * y
    acc[8] += c2 * y


@njit(cache=True, inline="always")
def _solve_sym3(m00, m01, m02, m11, m12, m22, g0, g1, g2, tiny):
    """Solve M x = g for the symmetric 3x3 M by its adjugate (Cramer's rule):
    (x0, x1, x2, True), or (0, 0, 0, False) when |det M| < ``tiny``."""
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    det = m00 * c00 + m01 * c01 + m02 * c02
    if abs(det) < tiny:
        return 0.0, 0.0, 0.0, False
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    return ((c00 * g0 + c01 * g1 + c02 * g2) / det, (c01 * g0 + c11 * g1 + c12 * g2) / det,
            (c02 * g0 + c12 * g1 + c22 * g2) / det, True)


@njit(cache=True)
def _fit_circle(px, py, keep, a, b, r, n_steps):
    """Gauss–Newton steps of the geometric circle fit on the kept points; returns (a, b, r, ok)."""
    n = px.shape[0]
    acc = np.empty(9)
    for _ in range(n_steps):
        acc[:] = 0.0
        for i in range(n):
            if not keep[i]:
                continue
            dx = px[i] - a
            dy = py[i] - b
            d = np.sqrt(dx * dx + dy * dy) + 1e-12
            _add_normal3(acc, -dx / d, -dy / d, -1.0, d - r)
        # solve M delta = -g (3x3 symmetric)
        da, db, dr, ok = _solve_sym3(acc[0], acc[1], acc[2], acc[3], acc[4], acc[5],
                                     -acc[6], -acc[7], -acc[8], 1e-12)
        if not ok:
            return a, b, r, False
        a += da
        b += db
        r += dr
        if abs(da) + abs(db) + abs(dr) < 1e-6:
            break
    return a, b, r, True


@njit(cache=True, nogil=True)
def refine_circles(
    img,
    sign,
    x0,
    y0,
    r0,
    band,
    n_rays,
    step,
    half_box,
    out_check,
    dark_frac,
    contrast_frac,
    mad_cut,
    mad_floor,
    n_rounds,
    n_gn,
    min_rays,
    clip_hi,
):
    """Refine circles (x0, y0, r0) in ``img``; return an (N, 10) float64 array per disk.

    Parameters (px unless noted)
    ----------
    img : 2-D array (uint8, uint16 or float32), the scan.
    sign : +1.0 for bright disks, -1.0 for dark disks.
    x0, y0, r0 : float64 (N,), first-pass circles.
    band : float64 (N,), the edge is searched in [r0 - band, r0 + band].
    n_rays : int; step : sampling step along a ray.
    half_box : derivative filter half-width in samples (difference of two boxes).
    out_check : the profile must stay dark this far beyond the edge.
    dark_frac, contrast_frac : ray acceptance thresholds, fractions of the
        disk's face-minus-background contrast.
    mad_cut, mad_floor : MAD rejection of edge points.
    n_rounds, n_gn : fit rounds and Gauss–Newton steps per round.
    min_rays : minimum number of kept rays.
    clip_hi : level of ``img`` at which it saturates (grey levels; inf: never).
        A derivative box that touches a pixel at it is shortened.

    Returns
    -------
    ndarray (N, 10): x, y, r, rays kept, rays valid (inside the image), rms
    residual (px), face level, background level, status (see module codes),
    and the residuals' ray-to-ray noise (px; :func:`_ray_noise`). Levels are
    in units of ``sign * img``.
    """
    n = x0.shape[0]
    h, w = img.shape
    clipped = clip_hi < np.inf
    out = np.zeros((n, 10))
    inside_px = 3.0  # inside level measured 1.5-3 px inside the edge
    cos_t = np.empty(n_rays)
    sin_t = np.empty(n_rays)
    for j in range(n_rays):
        cos_t[j] = np.cos(2.0 * np.pi * (j + 0.5) / n_rays)
        sin_t[j] = np.sin(2.0 * np.pi * (j + 0.5) / n_rays)
    for k in range(n):
        b_k = band[k]
        s_lo = r0[k] - b_k - inside_px - half_box * step
        s_hi = r0[k] + b_k + out_check + half_box * step
        m = int(np.ceil((s_hi - s_lo) / step)) + 1
        prof = np.empty(m)
        csum = np.empty(m + 1)
        edge = np.full(n_rays, np.nan)
        lev_in = np.empty(n_rays)
        lev_out = np.empty(n_rays)
        lev_rise = np.empty(n_rays)
        valid = np.zeros(n_rays, dtype=np.bool_)
        n_valid = 0
        i_lo = int(np.ceil((r0[k] - b_k - s_lo) / step))
        i_hi = int(np.floor((r0[k] + b_k - s_lo) / step))
        for j in range(n_rays):
            c = cos_t[j]
            sn = sin_t[j]
            # the ray is a segment: inside the image iff both ends are
            s_end = s_lo + (m - 1) * step
            xa = x0[k] + s_lo * c
            ya = y0[k] + s_lo * sn
            xb = x0[k] + s_end * c
            yb = y0[k] + s_end * sn
            if not _segment_inside(xa, ya, xb, yb, w, h):
                continue
            for q in range(m):
                s = s_lo + q * step
                prof[q] = sign * _bilinear(img, x0[k] + s * c, y0[k] + s * sn)
            valid[j] = True
            n_valid += 1
            csum[0] = 0.0
            for q in range(m):
                csum[q + 1] = csum[q] + prof[q]
            # derivative: (mean of next hb samples - mean of previous), per px;
            # hb shortened until the boxes at the peak touch no clipped sample
            # (beyond a clip the light is unknown: a box reaching into a
            # saturated bevel reads its drop short on the inner side and moves
            # the peak outwards, by as much as the bevel's level exceeds the clip)
            hb = half_box
            while True:
                lo_q = max(i_lo, hb + 1)
                hi_q = min(i_hi, m - hb - 2)
                qb, best = _steepest(csum, lo_q, hi_q, hb)
                if hb == 1 or qb < 0 or not (clipped and _window_clipped(
                        img, x0[k], y0[k], c, sn, s_lo, step, qb - hb - 1, qb + hb + 2, m,
                        clip_hi)):
                    break
                hb -= 1
            if qb < 0 or qb <= lo_q or qb >= hi_q:
                continue
            dm = (csum[qb + hb] - csum[qb]) - (csum[qb - 1] - csum[qb - 1 - hb])
            dp = (csum[qb + 2 + hb] - csum[qb + 2]) - (csum[qb + 1] - csum[qb + 1 - hb])
            den = dm - 2.0 * best + dp
            off = 0.0
            if den > 0.0:
                off = 0.5 * (dm - dp) / den
                off = min(0.5, max(-0.5, off))
            e = s_lo + (qb + off) * step
            edge[j] = e
            # levels around the edge
            qe = (e - s_lo) / step
            a0 = int(qe - inside_px / step)
            a1 = int(qe - 0.5 * inside_px / step)
            lev_in[j] = (csum[a1] - csum[a0]) / max(a1 - a0, 1)
            b0 = int(np.ceil(qe + 1.5 / step))
            b1 = min(m, int(np.ceil(qe + out_check / step)) + 1)
            lo_v = 1e30
            hi_v = -1e30
            acc = 0.0
            cnt = 0
            for q in range(b0, b1):
                v = prof[q]
                lo_v = min(lo_v, v)
                hi_v = max(hi_v, v)
                if q < b0 + int(1.5 / step):
                    acc += v
                    cnt += 1
            lev_out[j] = acc / max(cnt, 1)
            lev_rise[j] = hi_v
        # per-disk levels and ray acceptance
        cand = np.zeros(n_rays, dtype=np.bool_)
        n_c = 0
        tmp_in = np.empty(n_rays)
        tmp_out = np.empty(n_rays)
        for j in range(n_rays):
            if valid[j] and not np.isnan(edge[j]):
                tmp_in[n_c] = lev_in[j]
                tmp_out[n_c] = lev_out[j]
                cand[j] = True
                n_c += 1
        out[k, 4] = n_valid
        if n_c < min_rays:
            out[k, 8] = TOO_FEW_RAYS
            continue
        face = _quantile(tmp_in, n_c, 0.5)
        bg = _quantile(tmp_out, n_c, 0.25)
        contrast = face - bg
        out[k, 6] = face
        out[k, 7] = bg
        if contrast <= 0.0:
            out[k, 8] = LOW_CONTRAST
            continue
        keep = np.zeros(n_rays, dtype=np.bool_)
        px = np.zeros(n_rays)
        py = np.zeros(n_rays)
        n_keep = 0
        dark = bg + dark_frac * contrast
        for j in range(n_rays):
            if not cand[j]:
                continue
            if lev_in[j] - lev_out[j] < contrast_frac * contrast:
                continue
            if lev_out[j] > dark or lev_rise[j] > dark:
                continue
            px[j] = x0[k] + edge[j] * cos_t[j]
            py[j] = y0[k] + edge[j] * sin_t[j]
            keep[j] = True
            n_keep += 1
        if n_keep < min_rays:
            out[k, 8] = TOO_FEW_RAYS
            out[k, 3] = n_keep
            continue
        a = x0[k]
        b = y0[k]
        r = 0.0
        for j in range(n_rays):
            if keep[j]:
                r += edge[j]
        r /= n_keep
        res = np.empty(n_rays)
        ok = True
        for _ in range(n_rounds):
            a, b, r, ok = _fit_circle(px, py, keep, a, b, r, n_gn)
            if not ok:
                break
            cnt = 0
            for j in range(n_rays):
                if keep[j]:
                    res[cnt] = np.sqrt((px[j] - a) ** 2 + (py[j] - b) ** 2) - r
                    cnt += 1
            med = _quantile(res, cnt, 0.5)
            for j in range(cnt):
                res[j] = abs(res[j] - med)
            mad = max(1.4826 * _quantile(res, cnt, 0.5), mad_floor)
            n_keep = 0
            for j in range(n_rays):
                if keep[j]:
                    rr = np.sqrt((px[j] - a) ** 2 + (py[j] - b) ** 2) - r
                    if abs(rr - med) > mad_cut * mad:
                        keep[j] = False
                    else:
                        n_keep += 1
            if n_keep < min_rays:
                ok = False
                break
        if not ok:
            out[k, 8] = FIT_FAILED if n_keep >= min_rays else TOO_FEW_RAYS
            out[k, 3] = n_keep
            continue
        a, b, r, ok = _fit_circle(px, py, keep, a, b, r, n_gn)
        ss = 0.0
        for j in range(n_rays):
            if keep[j]:
                ss += (np.sqrt((px[j] - a) ** 2 + (py[j] - b) ** 2) - r) ** 2
        out[k, 0] = a
        out[k, 1] = b
        out[k, 2] = r
        out[k, 3] = n_keep
        out[k, 5] = np.sqrt(ss / max(n_keep, 1))
        out[k, 9] = _ray_noise(px, py, keep, a, b, r, n_rays)
        out[k, 8] = OK if ok else FIT_FAILED
    return out
