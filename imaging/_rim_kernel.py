"""Numba kernel: the outer silhouette of each refined disk from its mean radial rim profile.

Private to :mod:`imaging.detect` (its step 3b). For every disk refined by
:func:`imaging._refine_kernel.refine_circles`, rays from the refined centre
sample the profile across the steepest edge; the clean rays' mean profile is
fitted with a generic rim model (face, a flat or ramped segment, background,
one Gaussian blur), and the silhouette is the segment's outer end. Images are
sampled as ``sign * I`` so that disks are always bright.
"""

from __future__ import annotations

import math

import numpy as np

from compare.jit import njit
from imaging._refine_kernel import (
    _add_normal3,
    _bilinear,
    _quantile,
    _segment_inside,
    _solve_sym3,
)

_PHI_Z = 6.0  # the tables span z in [-6, 6]; Φ is 0 or 1 and φ is 0 to 1e-8 beyond
_PHI_DZ = 1.0 / 512.0  # linear interpolation error < 1e-6 (Φ'' ≤ 0.25, φ'' ≤ 0.4)
PHI_TABLE = 0.5 * np.array(
    [math.erfc(-(-_PHI_Z + i * _PHI_DZ) * 0.7071067811865476) for i in range(6145)]
)
PDF_TABLE = np.array(
    [math.exp(-0.5 * (-_PHI_Z + i * _PHI_DZ) ** 2) / math.sqrt(2.0 * math.pi) for i in range(6145)]
)
# a rim segment narrower than this (px) is a single step (its basis vanishes)
_W_TINY = 0.02
# rim families of the model (measure_rims' ``mode``)
RIM_FLAT = 0
RIM_RAMP = 1


@njit(cache=True)
def _clip_weights(img, x, y, lo, hi):
    """Bilinear weights at (x, y) of the pixels at ``hi`` or above and at ``lo`` or below."""
    j = int(np.floor(x))
    i = int(np.floor(y))
    fx = x - j
    fy = y - i
    w_hi = 0.0
    w_lo = 0.0
    for di in range(2):
        for dj in range(2):
            wt = (fx if dj else 1.0 - fx) * (fy if di else 1.0 - fy)
            v = float(img[i + di, j + dj])
            if v >= hi:
                w_hi += wt
            if v <= lo:
                w_lo += wt
    return w_hi, w_lo


@njit(cache=True)
def _lookup(z, tab, lo, hi):
    """``tab`` (PHI_TABLE or PDF_TABLE) at z by linear interpolation; ``lo``/``hi`` beyond ±6."""
    t = (z + 6.0) * 512.0
    if t <= 0.0:
        return lo
    if t >= tab.shape[0] - 1:
        return hi
    i = int(t)
    f = t - i
    return tab[i] + f * (tab[i + 1] - tab[i])


@njit(cache=True)
def _phi(z, tab):
    """Standard normal CDF by linear interpolation in ``tab`` (PHI_TABLE; ~10x math.erfc)."""
    return _lookup(z, tab, 0.0, 1.0)


@njit(cache=True)
def _rim_basis(uq, ui, w, sg, tab, ptab, bv):
    """The four blurred basis profiles of the rim model at u = ``uq`` (filled into ``bv``).

    Unblurred model: face level F for u < ui, a linear segment from L1 (at
    ui) to L2 (at ui + w), background B beyond ui + w. Convolved with a
    Gaussian of σ = ``sg`` it is B·bv[0] + F·bv[1] + L1·bv[2] + L2·bv[3] with
    bv[0] = 1 − Φ(z2), bv[1] = Φ(z1), bv[3] = J / w, bv[2] = Φ(z2) − Φ(z1) − J / w,
    z1 = (ui − u)/σ, z2 = (ui + w − u)/σ and J = ∫ (t − ui) G(u − t) dt over the
    segment = σ(φ(z1) − φ(z2)) + (u − ui)(Φ(z2) − Φ(z1)).
    """
    we = max(w, _W_TINY)
    z1 = (ui - uq) / sg
    z2 = (ui + we - uq) / sg
    p1 = _lookup(z1, tab, 0.0, 1.0)
    p2 = _lookup(z2, tab, 0.0, 1.0)
    g1 = _lookup(z1, ptab, 0.0, 0.0)
    g2 = _lookup(z2, ptab, 0.0, 0.0)
    jj = sg * (g1 - g2) + (uq - ui) * (p2 - p1)
    bv[0] = 1.0 - p2
    bv[1] = p1
    bv[3] = jj / we
    bv[2] = p2 - p1 - bv[3]


# the censoring of a mean-profile sample (measure_rims' ``cens``), in units of
# sign * image: a ray's pixel at the image's clip level makes the sample a
# bound on the unclipped level, not a value
CENS_NONE = 0
CENS_ABOVE = 1  # the unclipped level is at least the sample (clipped at the top)
CENS_BELOW = 2  # ... at most the sample (clipped at the bottom)
CENS_BOTH = 3  # clipped both ways at this u: no information
_CENS_ROUNDS = 6  # active-set rounds of the censored level solve (ours; settles in 2-3)


@njit(cache=True)
def _rim_model(u, p, m, ui, w, sg, mode, coef, tab, ptab, resid, bm, cens, n_cens):
    """Levels (B, F, L1, L2) of the rim model for fixed (ui, w, σ), solved into
    ``coef``; fills ``resid`` (data − model) and returns the residual sum of squares.

    ``mode`` RIM_FLAT: a flat segment, L1 = L2 (a dark ring, a bright bevel,
    or none); RIM_RAMP: a ramp from the face level, L1 = F (an edge that
    darkens or brightens gradually). Three free levels either way; a tiny
    ridge keeps the normal equations solvable when w → 0 (one blurred step).
    ``bm`` (m, 4) is scratch space for the basis. ``cens`` (m,) marks the
    samples that are bounds (CENS_ABOVE, CENS_BELOW) or void (CENS_BOTH);
    with ``n_cens`` > 0 the levels are the censored least squares (a bound
    counts only where the model violates it: a Tobit fit by active sets) and
    a bound's residual is its violation.
    """
    bv = np.empty(4)
    for q in range(m):
        _rim_basis(u[q], ui, w, sg, tab, ptab, bv)
        for t in range(4):
            bm[q, t] = bv[t]
    act = np.empty(m, dtype=np.bool_)
    for q in range(m):
        act[q] = cens[q] != CENS_BOTH
    rounds = _CENS_ROUNDS if n_cens > 0 else 1
    acc = np.empty(9)
    for rnd in range(rounds):
        acc[:] = 0.0
        for q in range(m):
            if not act[q]:
                continue
            if mode == RIM_FLAT:
                _add_normal3(acc, bm[q, 0], bm[q, 1], bm[q, 2] + bm[q, 3], p[q])
            else:
                _add_normal3(acc, bm[q, 0], bm[q, 1] + bm[q, 2], bm[q, 3], p[q])
        acc[5] += 1e-6 * (acc[0] + acc[3]) + 1e-12
        b_l, f_l, l2, ok = _solve_sym3(acc[0], acc[1], acc[2], acc[3], acc[4], acc[5],
                                       acc[6], acc[7], acc[8], 1e-30)
        if not ok:
            if rnd > 0:
                break  # the bounds left a level undetermined: keep the last solution
            for q in range(m):
                resid[q] = p[q]  # finite, for the caller's finite differences
            return 1e300
        coef[0] = b_l
        coef[1] = f_l
        coef[2] = l2 if mode == RIM_FLAT else f_l
        coef[3] = l2
        changed = False
        for q in range(m):
            e = (p[q] - coef[0] * bm[q, 0] - coef[1] * bm[q, 1] - coef[2] * bm[q, 2]
                 - coef[3] * bm[q, 3])
            c = cens[q]
            a = (c == CENS_NONE) or (c == CENS_ABOVE and e > 0.0) or (c == CENS_BELOW and e < 0.0)
            resid[q] = e if a else 0.0
            if a != act[q]:
                changed = True
                act[q] = a
        if not changed:
            break
    ss = 0.0
    for q in range(m):
        ss += resid[q] * resid[q]
    return ss


@njit(cache=True)
def _rim_fit(u, p, m, w_max, w_lo, w_hi, sg_lo, sg_hi, mode, n_iter, tab, ptab, cens, n_cens):
    """Best of four Levenberg–Marquardt starts of (ui, w, σ) of the rim model.

    Starts: the segment outside the steepest edge (ui = 0, w = 0.25 and 0.75
    w_max: a dark ring whose face→ring drop is the steepest), and across or
    inside it (ui = −0.5 w_max, w = 0.5 and 1.0 w_max: a ramp, whose
    steepest point lies inside it, or a bright bevel, whose bevel→background
    drop is the steepest). Returns ui, w, σ (px), the levels B, F, L1, L2 and
    the residual SS (1e300 when no start converged).
    """
    best = np.zeros(8)
    best[7] = 1e300
    for ui0, f in ((0.0, 0.25), (0.0, 0.75), (-0.5, 0.5)):
        w0 = min(max(f * w_max, w_lo), w_hi)
        res = _rim_fit_from(u, p, m, ui0 * w_max, w0, w_max, w_lo, w_hi, sg_lo, sg_hi, mode,
                            n_iter, tab, ptab, cens, n_cens)
        # a flat segment that starts more than 2 px inside the steepest edge must be
        # brighter than the face (a bevel catching the lamp); a darker one is a
        # blurred or uneven face edge, not a rim
        if mode == RIM_FLAT and res[0] < -2.0 and res[5] <= res[4]:
            continue
        if res[7] < best[7]:
            best = res
    return best


@njit(cache=True)
def _rim_fit_from(u, p, m, ui0, w0, w_max, w_lo, w_hi, sg_lo, sg_hi, mode, n_iter, tab, ptab,
                  cens, n_cens):
    """Least-squares (ui, w, σ) of the rim model by Levenberg–Marquardt from (ui0, w0).

    w ∈ [w_lo, w_hi] and σ ∈ [sg_lo, sg_hi]; each is held fixed when its
    bounds are equal (σ: the image's measured blur; w: a disk's width
    measured on its whole rim).
    Returns the array (ui, w, σ, B, F, L1, L2, SS).
    """
    coef = np.zeros(4)
    x = np.array([ui0, w0, min(max(1.0, sg_lo), sg_hi)])
    lo = np.array([-2.0 - w_max, w_lo, sg_lo])
    hi = np.array([2.0, w_hi, sg_hi])
    r0 = np.empty(m)
    rt = np.empty(m)
    bm = np.empty((m, 4))
    ss = _rim_model(u, p, m, x[0], x[1], x[2], mode, coef, tab, ptab, r0, bm, cens, n_cens)
    lam = 1e-2
    h = 1e-3
    jac = np.empty((m, 3))
    fixed = hi <= lo
    for _ in range(n_iter):
        _rim_model(u, p, m, x[0], x[1], x[2], mode, coef, tab, ptab, r0, bm, cens, n_cens)
        for t in range(3):
            if fixed[t]:
                for q in range(m):
                    jac[q, t] = 0.0
                continue
            xt = x.copy()
            # one-sided differences pointing into the box (w at its lower bound 0)
            ht = h if xt[t] + h <= hi[t] else -h
            xt[t] += ht
            _rim_model(u, p, m, xt[0], xt[1], xt[2], mode, coef, tab, ptab, rt, bm, cens, n_cens)
            for q in range(m):
                jac[q, t] = (rt[q] - r0[q]) / ht
        jtj = jac.T @ jac
        jtr = jac.T @ r0
        if not (np.all(np.isfinite(jtj)) and np.all(np.isfinite(jtr))):
            break  # a model that cannot be evaluated here: keep the last point
        for t in range(3):
            if fixed[t]:
                jtj[t, t] = 1.0
        improved = False
        step_len = 0.0
        for _try in range(6):
            a = jtj.copy()
            for t in range(3):
                a[t, t] += lam * (jtj[t, t] + 1e-12)
            d = np.linalg.solve(a, -jtr)
            xn = np.minimum(np.maximum(x + d, lo), hi)
            ssn = _rim_model(u, p, m, xn[0], xn[1], xn[2], mode, coef, tab, ptab, rt, bm, cens,
                             n_cens)
            if ssn < ss:
                step_len = np.abs(xn - x).sum()
                x = xn
                ss = ssn
                lam = max(lam * 0.3, 1e-6)
                improved = True
                break
            lam *= 10.0
        if not improved or step_len < 1e-4:
            break
    out = np.empty(8)
    out[7] = _rim_model(u, p, m, x[0], x[1], x[2], mode, coef, tab, ptab, r0, bm, cens, n_cens)
    out[0] = x[0]
    out[1] = x[1]
    out[2] = x[2]
    for t in range(4):
        out[3 + t] = coef[t]
    return out


@njit(cache=True, nogil=True)
def measure_rims(
    img,
    sign,
    xc,
    yc,
    r_in,
    face,
    ok,
    n_rays,
    step,
    inside_px,
    w_max,
    tail_px,
    tail_frac,
    tail_noise,
    dark_frac,
    fall_px,
    min_rays,
    nb_ptr,
    nb_idx,
    nb_x,
    nb_y,
    nb_reach,
    clip_lo,
    clip_hi,
    th_lo,
    th_hi,
    w_fix,
    sg_lo,
    sg_hi,
    mode,
    n_iter,
    min_step,
    tab,
    ptab,
):
    """Outer silhouette of each refined disk from its mean radial profile (px).

    Rays (``n_rays``, from the refined centre) are sampled on
    u ∈ [−inside_px, w_max + tail_px] around the refined (steepest-edge)
    radius ``r_in``. A ray counts when its last ``tail_px / 2`` px are at the
    background: the 25 % quantile of those tails + ``tail_frac`` x contrast,
    or + ``tail_noise`` (levels: the image's, :func:`imaging.refine._outer_edge`)
    when that is more (a noisy scan's clean tails spread by more than 1.5 % of
    the contrast, and a cut inside that spread keeps the rays whose tails the
    noise lowered, which reads the step farther out)
    and its profile falls below bg + ``dark_frac`` x contrast within
    ``fall_px`` of the edge and does not rise to that level again (no touching
    neighbour). Each ray ends where it enters a neighbour's reach circle
    (disk k's neighbours: ``nb_idx[nb_ptr[k]:nb_ptr[k + 1]]``, circles of
    radius ``nb_reach`` px about (``nb_x``, ``nb_y``), indexed like those
    arrays): beyond it the neighbour's blurred light adds to the profile.
    The mean profile averages, at each u, the rays that reach it; it ends
    where fewer than ``min_rays`` do, and a profile ending before
    ``tail_px`` beyond the edge is not fitted. It is fitted with a generic
    rim: the face level F for u < ui, a linear segment of width w from level
    L1 to L2, the background B beyond ui + w, all blurred by one Gaussian σ in
    [sg_lo, sg_hi] (``sg_lo == sg_hi``: σ fixed, the image's measured blur).
    ``mode`` is the image's rim family: RIM_FLAT (L1 = L2: a dark ring, a
    bright bevel, or no segment) or RIM_RAMP (L1 = F: an edge that darkens or
    brightens gradually); the three free levels are solved exactly for each
    (ui, w, σ). The silhouette is the outermost transition from disk material
    to background: ui + w when the segment differs from the background by
    more than ``min_step`` x the face→background drop, else ui (the segment
    is background: a rim without chamfer). ``clip_lo``, ``clip_hi`` (grey
    levels of ``img``; ∓inf: none): levels at which the image is clipped. A
    mean-profile sample whose rays touch a clipped pixel is a bound on the
    light, not a value (censored levels, :func:`_rim_model`), and on such a
    profile a segment narrower than σ is no segment. Only rays at angles θ ∈
    [``th_lo``, ``th_hi``) (radians, from +x towards +y) are used: [0, 2π)
    for the whole rim, less for one sector of it. ``w_fix`` (N,) px: a
    disk's segment width held fixed (its whole rim's, for a sector; the
    silhouette is then ui + w_fix), NaN where it is fitted.

    Returns
    -------
    ndarray (N, 9): ui, edge − ui (px), σ (px), rays used, status (0 fitted,
    1 not), segment mean level above background / drop, the fit's mean
    squared residual (levels², 0 when no profile was fitted), outer step
    (L2 − B) / drop, the tails' spread (levels: (q25 − q10) / 0.607 of the
    rays' tail means, an sd from their lower half, which a neighbour's light
    does not reach; 0 when not measured).
    """
    n = xc.shape[0]
    h, wd = img.shape
    out = np.zeros((n, 9))
    m = int(np.ceil((inside_px + w_max + tail_px) / step)) + 1
    u = np.empty(m)
    for q in range(m):
        u[q] = -inside_px + q * step
    n_tail = max(1, int(0.5 * tail_px / step))
    prof = np.empty((n_rays, m))
    clipped = clip_hi < np.inf or clip_lo > -np.inf  # else no sample is looked at for it
    clip_up = np.zeros((n_rays, m))  # clipped share of each sample, in units of sign * image
    clip_dn = np.zeros((n_rays, m))
    cens = np.empty(m, dtype=np.int64)
    n_up = np.empty(m)
    n_dn = np.empty(m)
    tail = np.empty(n_rays)
    use = np.zeros(n_rays, dtype=np.bool_)
    mean = np.empty(m)
    cnt = np.empty(m)
    stop = np.empty(n_rays, dtype=np.int64)
    q15 = int(np.ceil((inside_px + 1.5) / step))
    q0 = int(np.ceil(inside_px / step))  # the steepest edge
    q_fall_max = int(np.ceil((inside_px + fall_px) / step))
    for k in range(n):
        out[k, 4] = 1.0
        if not ok[k]:
            continue
        n_v = 0
        for j in range(n_rays):
            use[j] = False
            theta = 2.0 * np.pi * (j + 0.25) / n_rays
            if theta < th_lo or theta >= th_hi:
                continue  # outside the sector asked for
            c = np.cos(theta)
            sn = np.sin(theta)
            s0 = r_in[k] + u[0]
            s1 = r_in[k] + u[m - 1]
            xa = xc[k] + s0 * c
            ya = yc[k] + s0 * sn
            xb = xc[k] + s1 * c
            yb = yc[k] + s1 * sn
            if not _segment_inside(xa, ya, xb, yb, wd, h):
                continue
            # the ray is used up to where a neighbour's light can reach: its
            # circle of radius nb_reach (its silhouette plus the blur's reach)
            t_stop = 1e30
            for t_i in range(nb_ptr[k], nb_ptr[k + 1]):
                g = nb_idx[t_i]
                gx = nb_x[g] - xc[k]
                gy = nb_y[g] - yc[k]
                b = gx * c + gy * sn
                cc = gx * gx + gy * gy - nb_reach[g] * nb_reach[g]
                disc = b * b - cc
                if b > 0.0 and disc > 0.0:
                    t_stop = min(t_stop, b - np.sqrt(disc))
            last = m
            for q in range(m):
                if r_in[k] + u[q] > t_stop:
                    last = q
                    break
            if last < q15 + n_tail:
                continue  # a neighbour's light right outside the edge: no profile
            stop[j] = last
            acc = 0.0
            for q in range(last):
                s = r_in[k] + u[q]
                v = sign * _bilinear(img, xc[k] + s * c, yc[k] + s * sn)
                prof[j, q] = v
                if clipped:
                    w_hi, w_lo = _clip_weights(img, xc[k] + s * c, yc[k] + s * sn, clip_lo,
                                               clip_hi)
                    clip_up[j, q] = w_hi if sign > 0 else w_lo
                    clip_dn[j, q] = w_lo if sign > 0 else w_hi
                if q >= last - n_tail:
                    acc += v
            tail[j] = acc / n_tail
            use[j] = True
            n_v += 1
        if n_v < min_rays:
            continue
        tmp = np.empty(n_v)
        c_v = 0
        for j in range(n_rays):
            if use[j]:
                tmp[c_v] = tail[j]
                c_v += 1
        bg = _quantile(tmp, n_v, 0.25)
        contrast = face[k] - bg
        if contrast <= 0.0:
            continue
        # the tails' spread, from their lower half (a neighbour's light raises
        # tails, never lowers them): q25 - q10 is 0.607 sd of a normal
        out[k, 8] = (bg - _quantile(tmp, n_v, 0.10)) / 0.6071
        tail_max = bg + max(tail_frac * contrast, tail_noise)
        dark = bg + dark_frac * contrast
        n_u = 0
        for q in range(m):
            mean[q] = 0.0
            cnt[q] = 0.0
            cens[q] = CENS_NONE
            n_up[q] = 0.0
            n_dn[q] = 0.0
        for j in range(n_rays):
            if not use[j]:
                continue
            if tail[j] > tail_max:
                continue
            # the disk's own edge falls to the dark level within fall_px; a
            # profile that stays bright longer or rises to it again runs into a
            # touching neighbour
            q_fall = q0
            while q_fall < stop[j] and prof[j, q_fall] > dark:
                q_fall += 1
            if q_fall > q_fall_max:
                continue  # not dark soon enough beyond the edge
            again = False
            for q in range(q_fall + 1, stop[j]):
                if prof[j, q] > dark:
                    again = True
                    break
            if again:
                continue
            for q in range(stop[j]):
                mean[q] += prof[j, q]
                cnt[q] += 1.0
                n_up[q] += clip_up[j, q]
                n_dn[q] += clip_dn[j, q]
            n_u += 1
        out[k, 3] = n_u
        if n_u < min_rays:
            continue
        m_k = m  # the profile ends where fewer than min_rays rays reach
        for q in range(m):
            if cnt[q] < min_rays:
                m_k = q
                break
            mean[q] /= cnt[q]
        if m_k < m:
            if u[m_k - 1] < tail_px:
                continue  # too short to see the background beyond the rim
        # a sample is a bound when any of its rays' pixels is clipped: the light
        # beyond a clip can exceed it by any amount
        n_cens = 0
        for q in range(m_k):
            if n_up[q] > 0.0:
                cens[q] |= CENS_ABOVE
            if n_dn[q] > 0.0:
                cens[q] |= CENS_BELOW
            if cens[q] != CENS_NONE:
                n_cens += 1
        w_free = np.isnan(w_fix[k])
        w_lo = 0.0 if w_free else w_fix[k]
        w_hi = w_max if w_free else w_fix[k]
        fit = _rim_fit(u, mean, m_k, w_max, w_lo, w_hi, sg_lo, sg_hi, mode, n_iter, tab, ptab,
                       cens, n_cens)
        if fit[7] >= 1e299:
            continue  # no fit: the disk takes the image's median offset
        ui, w, sg = fit[0], fit[1], fit[2]
        b_l, f_l, l1, l2 = fit[3], fit[4], fit[5], fit[6]
        out[k, 6] = fit[7] / m_k  # mean squared residual of the fit (levels²)
        drop = f_l - b_l
        out[k, 0] = ui
        out[k, 2] = sg
        if drop <= 0.0:
            continue
        seg = 0.5 * (l1 + l2) - b_l  # the segment's mean level above the background
        out[k, 5] = seg / drop
        out[k, 7] = (l2 - b_l) / drop
        if (
            ui > 1.9
            or ui < -1.9 - w_max
            or (w_free and w > 0.95 * w_max)
            or (sg_hi > sg_lo and (sg <= 1.01 * sg_lo or sg >= 0.99 * sg_hi))
        ):
            continue  # the fit ran to a bound: not a face/rim/background profile
        if not w_free:
            out[k, 1] = w  # the silhouette as the whole rim's fit placed it
        elif max(l1, l2) - b_l <= min_step * drop or (n_cens > 0 and w < sg):
            # the segment is background: the face edge is the outer one; or,
            # where the profile is saturated, a segment narrower than the blur
            # (the face level unseen, a faint shelf there is one with a brighter
            # edge)
            out[k, 1] = 0.0
        else:
            out[k, 1] = w
        out[k, 4] = 0.0
    return out
