"""Disks the first pass missed: fill-in and second-pass candidates, and their refinement.

Private to :mod:`imaging.detect` (spec §9.1 steps 4 and 5b): where no accepted
circle is, :func:`uncovered_blobs` finds disk-sized bright regions and
:func:`material_candidates` disk material a disk fits in (the second pass);
:func:`refine_candidates` refines them as the first pass's circles were. The
acceptance then judges them against the same population.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial import cKDTree

from imaging import config
from imaging._refine_kernel import OK
from imaging.refine import refine_two_pass
from imaging.stretch import stretch_u8

__all__ = ["deepest_points", "material_candidates", "refine_candidates", "uncovered_blobs"]


def refine_candidates(img, sign, circles, radius, scale, outline, offset=None, box=None):
    """Refine fill-in or second-pass candidates (N, 3): (a Refined, circles (N, 3)).

    ``box``: the first pass's fine derivative boxes (px; None: measured on the
    batch), so that the candidates' edges are found as the others' were.
    ``offset``: the first pass's median silhouette offset beyond the steepest
    edge (px; None: not measured). A batch of candidates too small to measure
    the rims on (fewer than RIM_MIN_DISKS) takes it, as a disk without clean
    rays does: left at the steepest edge, a missed disk of a 0.22 mm chamfer
    ring (6.9 px at 800 dpi) came out 0.84 r and was rejected by the radius
    window.

    Their centres come from regions, not from circles, and can be many px off:
    the coarse pass still finds the disk, but the fine pass, searching
    ±FINE_BAND_PX about the coarse circle, then keeps too few rays and sees
    its neighbours' light as the background (a disk in plain view scored 0.10
    and was missed so). A candidate whose refined centre moved more than half
    the fine band is refined once more from where it went; when that second
    refinement stays there (within half the band), its start replaces the
    candidate as the circle the acceptance's "moved from the first pass" test
    measures from (the region's centre is no circle's).
    """
    def refine(c, r):
        out = refine_two_pass(img, sign, c, r, scale, outline, box)
        if out.sigma is None and offset is not None:
            ok = out.res[:, 8] == OK
            out.res[ok, 2] = out.steepest_r[ok] + offset
        return out

    first = refine(circles, radius)
    res = first.res
    moved = np.hypot(res[:, 0] - circles[:, 0], res[:, 1] - circles[:, 1])
    again = np.flatnonzero((res[:, 8] == OK) & (moved > 0.5 * config.FINE_BAND_PX))
    if not len(again):
        return first, circles
    start = np.column_stack([res[again, :2], circles[again, 2]])
    res2, _, steep2, _ = refine(start, np.broadcast_to(radius, len(res))[again])
    stays = (res2[:, 8] == OK) & (
        np.hypot(res2[:, 0] - start[:, 0], res2[:, 1] - start[:, 1]) <= 0.5 * config.FINE_BAND_PX)
    res, steep, circles = res.copy(), first.steepest_r.copy(), circles.copy()
    res[again[stays]] = res2[stays]
    steep[again[stays]] = steep2[stays]
    circles[again[stays]] = start[stays]
    return first._replace(res=res, steepest_r=steep), circles


def _erase(mask, accepted, shape, grow):
    """Set to 0 in ``mask`` (a Hough-scale image) each accepted circle (N, 3; px of the
    full image of ``shape``), grown by ``grow`` px of the mask; returns the scales (x, y)."""
    sy = shape[0] / mask.shape[0]
    sx = shape[1] / mask.shape[1]
    for x, y, r in accepted:
        c = (round(((x + 0.5) / sx - 0.5) * 16), round(((y + 0.5) / sy - 0.5) * 16))
        cv2.circle(mask, c, round((r / sx + grow) * 16), 0, -1, cv2.LINE_8, 4)
    return sx, sy

def uncovered_blobs(shape, small, sign, accepted, sizes):
    """Circles (N, 3) at disk-sized bright regions that no accepted circle covers.

    On the Hough-scale image ``small`` (thresholded with Otsu), the accepted
    circles (grown by 2 px) are erased; every remaining connected region of
    ``FILL_IN_AREA`` x πr² (r from the smallest to the largest expected
    radius) is a candidate at its centroid (moved out to the chord when the
    region touches the border: a cut disk), with the radius of a disk of its
    area: a disk the Hough pass missed (1 disk in ~3 000 in bench_detect.py
    before this step).
    """
    u8 = stretch_u8(small)
    if sign < 0:
        u8 = 255 - u8
    _, fg = cv2.threshold(
        cv2.GaussianBlur(u8, (0, 0), 1.0), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU
    )
    sx, sy = _erase(fg, accepted, shape, 2.0)
    fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, _, stats, cent = cv2.connectedComponentsWithStats(fg, connectivity=8)
    lo, hi = config.FILL_IN_AREA
    a_lo, a_hi = lo * np.pi * (sizes.r_lo / sx) ** 2, hi * np.pi * (sizes.r_hi / sx) ** 2
    keep = [k for k in range(1, n) if a_lo <= stats[k, cv2.CC_STAT_AREA] <= a_hi]
    if not keep:
        return np.zeros((0, 3))
    c = cent[keep].copy()
    r_full = np.clip(np.sqrt(stats[keep, cv2.CC_STAT_AREA] / np.pi) * sx, sizes.r_lo, sizes.r_hi)
    # a region touching the border is the visible part of a cut disk: for a
    # half disk the centroid lies 4r/3π inside the chord; start from the chord
    h, w = fg.shape
    for n_k, k in enumerate(keep):
        x0, y0 = stats[k, cv2.CC_STAT_LEFT], stats[k, cv2.CC_STAT_TOP]
        x1 = x0 + stats[k, cv2.CC_STAT_WIDTH]
        y1 = y0 + stats[k, cv2.CC_STAT_HEIGHT]
        shift = 4.0 * (r_full[n_k] / sx) / (3.0 * np.pi)
        if x0 == 0:
            c[n_k, 0] -= shift
        elif x1 == w:
            c[n_k, 0] += shift
        if y0 == 0:
            c[n_k, 1] -= shift
        elif y1 == h:
            c[n_k, 1] += shift
    return np.column_stack([(c[:, 0] + 0.5) * sx - 0.5, (c[:, 1] + 0.5) * sy - 0.5, r_full])


def material_candidates(shape, small, sign, accepted, sizes, face, gap):
    """Circles (N, 3) where no accepted disk is but a disk fits in disk material (second pass).

    On the Hough-scale image ``small`` (halved again when the disks stay at
    least ``MATERIAL_RADIUS_PX`` in radius), the accepted circles (grown by
    2 px of the Hough image) are erased; the background is the median of what
    remains (the gaps, and any missed disks, a minority), and also the accepted
    disks' median level just outside their rims, ``gap``, when that is lower (in
    a dense, blurred packing the gaps are thin and missed disks can fill most of
    what remains: 29 of 144 unchamfered disks at blur 0.12 mm put that median
    above the faces, and 4 disks stayed missed; with the gap level alone, blurred
    gaps count as material and merge a missed disk with its neighbours' regions).
    Disk material is what lies above it by
    ``MATERIAL_LEVEL`` of the accepted disks' contrast (their median face
    level ``face``, grey levels in units of ``sign * image``, minus the
    background): a face several times darker than its peers still counts,
    the gaps do not. Thin dark lines across a face (scratches) are closed,
    and the deepest points of the distance transform at least
    ``MATERIAL_FIT_R`` x the smallest expected radius deep, each at least that
    radius from the deeper ones (:func:`deepest_points`), are candidate
    centres, with the radius of a disk that deep (px of the full image, within
    the sizes). Done with the median background and, when lower, with ``gap``;
    the second's candidates add to the first's, also for the same disk (a deepest
    point can lie 8-10 px off a missed disk at one level and on it at the other;
    both are refined, the hard-disk merge keeps the better score).
    """
    # a disk ≥ MATERIAL_FIT_R r deep needs no more than ~12 px of radius: halve
    # the Hough-scale image once more (its pixel averaging also smooths the noise)
    grow = 2.0  # px of the image searched, as in uncovered_blobs
    if sizes.r_lo * small.shape[1] / shape[1] >= 2 * config.MATERIAL_RADIUS_PX:
        small = cv2.resize(small, (small.shape[1] // 2, small.shape[0] // 2),
                           interpolation=cv2.INTER_AREA)
        grow = 1.0  # the same margin: a missed disk touching accepted ones keeps its depth
    u = sign * small.astype(np.float32)
    free = np.full(small.shape, 255, np.uint8)
    sx, sy = _erase(free, accepted, shape, grow)
    if not free.any():
        return np.zeros((0, 3))
    median = float(np.median(u[free > 0][:: config.MATERIAL_BG_STRIDE]))
    k = 2 * config.MATERIAL_CLOSE_PX + 1
    close = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    found = []
    for bg in dict.fromkeys((median, min(median, gap))):  # the median, then the gap level
        fg = ((u > bg + config.MATERIAL_LEVEL * (face - bg)) & (free > 0)).astype(np.uint8) * 255
        fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, close)
        fg[:, [0, -1]] = 0  # the border is no disk material (a cut disk fits no whole disk)
        fg[[0, -1], :] = 0
        dt = cv2.distanceTransform(fg, cv2.DIST_L2, 5)
        pos = deepest_points(dt, dt >= config.MATERIAL_FIT_R * sizes.r_lo / sx, sizes.r_lo / sx)
        if not len(pos):
            continue
        r_full = np.clip(dt[pos[:, 0].astype(int), pos[:, 1].astype(int)] * sx
                         / config.MATERIAL_FIT_R, sizes.r_lo, sizes.r_hi)
        found.append(np.column_stack([(pos[:, 1] + 0.5) * sx - 0.5,
                                      (pos[:, 0] + 0.5) * sy - 0.5, r_full]))
    if not found:
        return np.zeros((0, 3))
    cand = found[0]
    for more in found[1:]:  # the gap level's candidates that the median's do not repeat
        if len(cand):
            d, _ = cKDTree(cand[:, :2]).query(more[:, :2])
            more = more[d > 0]
        cand = np.concatenate([cand, more])
    return cand


def deepest_points(dt, deep, spacing):
    """Points (N, 2) (row, column) of ``deep``, deepest first, ≥ ``spacing`` px from earlier ones.

    ``dt``: the distance transform whose ``deep`` pixels are candidate centres.
    One deep region may hold several missed disks that touch: three touching
    disks the Hough pass missed made one region whose deepest point lay between
    them and was no disk's centre; the next deepest points a radius away were.
    """
    yy, xx = np.nonzero(deep)
    order = np.argsort(-dt[yy, xx], kind="stable")
    open_ = np.full(dt.shape, 255, np.uint8)  # 0 within ``spacing`` of a point taken
    out = []
    for y, x in zip(yy[order], xx[order], strict=True):
        if open_[y, x]:
            out.append((y, x))
            cv2.circle(open_, (int(x), int(y)), max(1, int(np.ceil(spacing)) - 1), 0, -1)
    return np.array(out, dtype=float).reshape(-1, 2)
