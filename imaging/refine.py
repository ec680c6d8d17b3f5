"""Sub-pixel refinement of first-pass circles: the steepest edge, then the outer silhouette.

Private to :mod:`imaging` (steps 3 and 3b of :mod:`imaging.detect`'s
pipeline). :func:`refine_two_pass` runs the ray kernel
:func:`imaging._refine_kernel.refine_circles` twice (coarse, then fine)
and moves each radius from the steepest edge to the outer silhouette by
:func:`imaging._rim_kernel.measure_rims`, with the image's rim family and
blur σ measured first on a sample of disks. Lengths in px; images are
sampled as ``sign * I`` so that disks are always bright.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from imaging import config
from imaging._refine_kernel import OK, refine_circles
from imaging._rim_kernel import PDF_TABLE, PHI_TABLE, RIM_FLAT, RIM_RAMP, measure_rims
from imaging.scanfile import linearize, tone_full_scale

__all__ = [
    "OutlineImage",
    "Refined",
    "fine_box",
    "outline_image",
    "refine_two_pass",
    "run_chunks",
    "saturation_level",
]

_N_THREADS = max(1, min(4, os.cpu_count() or 1))  # refinement threads (the kernel releases the GIL)


class OutlineImage(NamedTuple):
    """What the outline fits see of one scan, made once per scan by :func:`outline_image`."""

    #: the image linearized (:func:`imaging.scanfile.linearize`); the input itself when gamma = 1
    image: np.ndarray
    #: the tone curve's exponent and its full-scale level (grey levels)
    gamma: float
    full: float
    #: level of ``image`` at which it saturates (:func:`saturation_level`; inf: never)
    saturation: float
    #: ... and of the scan as read (grey levels; the same when gamma = 1)
    raw_saturation: float


class Refined(NamedTuple):
    """What :func:`refine_two_pass` measured of each circle."""

    #: the kernel output (N, 10): centre, radius (px; at the outer silhouette), fit
    #: residuals, face and background levels, status (see :mod:`imaging._refine_kernel`)
    res: np.ndarray
    #: the image's blur σ measured on the rims (px; None when too few disks had a clean rim)
    sigma: float | None
    #: (N,) radius at the steepest edge (px), before the move to the silhouette
    steepest_r: np.ndarray
    #: length of the fine pass's derivative boxes (px; :func:`fine_box`)
    box_px: float


def outline_image(img: np.ndarray, gamma: float = 1.0) -> OutlineImage:
    """The linearized image, its tone curve and its saturation level (see :class:`OutlineImage`)."""
    full = tone_full_scale(img)
    lin = linearize(img, gamma, full)
    raw = saturation_level(img)
    return OutlineImage(lin, gamma, full, raw if gamma == 1.0 else saturation_level(lin), raw)


def saturation_level(img: np.ndarray) -> float:
    """The level at which the image saturates (grey levels of ``img``), inf when it does not.

    A sensor or an encoder that saturates piles pixels up at its largest
    level: the image's largest level is a saturation when at least
    ``CLIP_PILEUP_FRACTION`` of the pixels sit exactly at it. A rim sample
    touching such a pixel is a lower bound on the light, not a measure of it
    (:func:`imaging._rim_kernel.measure_rims`): the light beyond a saturation
    can exceed it by any amount. The black level is not treated so: light is
    never negative, so a clip at black cuts noise only and biases a mean
    profile by a fraction of the noise.
    """
    if img.size == 0:
        return np.inf
    hi = img.max()
    piled = np.count_nonzero(img == hi) >= config.CLIP_PILEUP_FRACTION * img.size
    return float(hi) if piled else np.inf


def _refine(img, sign, circles, band, n_rays, step=config.RAY_STEP_PX, box=config.PROFILE_BOX_PX,
            clip=np.inf):
    """Run the refinement kernel over all circles, split across threads (the kernel is nogil).

    ``clip``: the level of ``img`` at which it saturates (inf: never).
    """
    c = np.ascontiguousarray(circles, dtype=np.float64)
    band = np.ascontiguousarray(band, dtype=np.float64)
    return run_chunks(
        lambda sl: _refine_chunk(img, sign, c[sl], band[sl], n_rays, step, box, clip), len(c))


def fine_box(fine: np.ndarray, sigma: float) -> float:
    """Length (px) of the derivative boxes for the fine pass, from a fine pass's edge scatter.

    ``fine`` (N, 10): :func:`imaging._refine_kernel.refine_circles` output
    with boxes of ``PROFILE_BOX_PX``; ``sigma``: the image's blur σ (px). The
    noise share of a circle's centre error is 2 x the noise of its edge
    points (their ray-to-ray scatter, the kernel's last column) / sqrt(rays
    kept) (a least-squares circle through n points scattered by s: s
    sqrt(2 / n) per coordinate). A scatter that varies smoothly round the rim
    (a ramp's shading) is no noise, and a longer box would not average it out
    but move the edge with it. When the median over the disks exceeds
    ``FINE_NOISE_TARGET_SIGMA`` x σ the boxes grow in proportion, up to
    ``FINE_BOX_MAX_FACTOR`` x (see :mod:`imaging.config`). A sharp, clean scan
    keeps ``PROFILE_BOX_PX``; read noise 8 on a 600 dpi scan takes 2 px.
    """
    ok = (fine[:, 8] == OK) & (fine[:, 3] > 0) & np.isfinite(fine[:, 9])
    if not ok.any():
        return config.PROFILE_BOX_PX
    noise = float(np.median(2.0 * fine[ok, 9] / np.sqrt(fine[ok, 3])))
    target = config.FINE_NOISE_TARGET_SIGMA * sigma
    grow = min(max(noise / target, 1.0), config.FINE_BOX_MAX_FACTOR)
    return config.PROFILE_BOX_PX * grow


def _refine_chunk(img, sign, c, band, n_rays, step, box, clip):
    return refine_circles(
        img,
        float(sign),
        c[:, 0].copy(),
        c[:, 1].copy(),
        c[:, 2].copy(),
        band,
        int(n_rays),
        float(step),
        max(1, round(box / step)),
        config.OUTSIDE_CHECK_PX,
        config.OUTSIDE_DARK_FRACTION,
        config.EDGE_MIN_CONTRAST_FRACTION,
        config.MAD_CUT,
        config.MAD_FLOOR_PX,
        config.FIT_ITERATIONS,
        config.GAUSS_NEWTON_STEPS,
        int(np.ceil(config.MIN_RAYS_FRACTION * n_rays)),
        float(clip),
    )


def refine_two_pass(img, sign, circles, radius, px_per_mm=None, outline=None, box_px=None):
    """Coarse pass (few rays, wide band) then fine pass (many rays, narrow band), outer edge.

    ``radius``: expected radius (px), scalar or one per circle. Returns a
    :class:`Refined`: the kernel output (N, 10), the image's blur σ (px)
    measured on the rims, the steepest-edge radii and the fine boxes' length.
    ``box_px``: that length (px); None: ``PROFILE_BOX_PX``, widened on a noisy
    image by :func:`fine_box` (measured on these circles, so pass the scan's
    value for a small batch of candidates). ``px_per_mm``: the scan's
    scale (None for a photo without one), which bounds the blur and the rim
    width searched in mm as well as in px.
    ``outline``: the scan's :class:`OutlineImage` (None: made from ``img``,
    linear); the outline is fitted on its image, saturated samples as bounds.
    """
    if img.dtype != np.uint8 and img.dtype != np.float32:  # two kernel specialisations only
        img = img.astype(np.float32)
    n = len(circles)
    wide = np.maximum(
        config.COARSE_BAND_MIN_PX, config.COARSE_BAND_R * np.broadcast_to(radius, (n,))
    )
    coarse = _refine(img, sign, circles, wide, config.COARSE_RAYS, config.COARSE_STEP_PX)
    ok = coarse[:, 8] == OK
    start = np.where(ok[:, None], coarse[:, :3], circles)
    band = np.where(ok, config.FINE_BAND_PX, wide)
    outline = outline_image(img) if outline is None else outline

    def fine_and_outer(box, setup=None):
        fine = _refine(img, sign, start, band, config.N_RAYS, box=box,
                       clip=outline.raw_saturation)
        if outline.gamma == 1.0:
            return (fine, *_outer_edge(img, sign, fine, radius, px_per_mm, outline.saturation,
                                       setup))
        lin = fine.copy()  # the face and background levels in the same linear units
        for col in (6, 7):
            lin[:, col] = sign * linearize(sign * fine[:, col], outline.gamma, outline.full)
        out, *measured = _outer_edge(outline.image, sign, lin, radius, px_per_mm,
                                     outline.saturation, setup)
        out[:, 6:8] = fine[:, 6:8]  # scoring compares the stored levels
        return fine, out, *measured

    given = box_px is not None
    box_px = box_px if given else config.PROFILE_BOX_PX
    fine, out, sigma, mode, setup = fine_and_outer(box_px)
    # a noisy image's step edges: longer boxes (fine_box), with the rim setup
    # just measured (the blur and the family are the image's, not the box's);
    # not a ramp's, whose steepest point a longer box moves along the ramp
    # (measured: a 0.3 mm ramp's rho bias -0.0025 -> -0.0051 at 2 px)
    if not given and mode == RIM_FLAT:
        wider = fine_box(fine, sigma)
        if wider > box_px:
            box_px = wider
            fine, out, sigma, mode, setup = fine_and_outer(box_px, setup)
    return Refined(out, sigma, fine[:, 2].copy(), box_px)


def _outer_edge(img, sign, res, radius, px_per_mm=None, saturation=np.inf, setup=None):
    """Move each refined radius from the steepest edge to the disk's outer silhouette (px).

    :func:`imaging._rim_kernel.measure_rims` fits the rim per disk with the
    image's rim family and blur σ (measured first on a sample, see the module
    docstring, step 3b); each ray stops where a neighbour's light begins
    (:func:`_neighbour_lists`); disks without enough clean rays take the median
    offset of the others (the rims are machined alike on all cylinders).
    ``setup``: the image's rim setup measured by an earlier call on the same
    disks (the last item returned): the family, σ and the profile windows are
    then not measured again (they are the image's optics and the disks'
    make, not the steepest edges'). Returns the corrected kernel output, σ
    (px), the rim family (RIM_FLAT or RIM_RAMP; both None when not measured)
    and the setup (None when not measured).
    """
    ok = res[:, 8] == OK
    if not ok.any():
        return res, None, None, None
    w_max = max(config.RIM_MAX_WIDTH_MIN_PX, config.RIM_MAX_WIDTH_R * float(np.median(radius)))
    sg_max = config.RIM_SIGMA_RANGE_PX[1]
    if px_per_mm is not None:  # a scan: the chamfer and the optics' blur are bounded in mm
        w_max = max(w_max, config.RIM_MAX_WIDTH_MM * px_per_mm)
        sg_max = max(sg_max, config.RIM_SIGMA_MAX_MM * px_per_mm)
    sg_range = (config.RIM_SIGMA_RANGE_PX[0], float(sg_max))

    def run(sel, sg_lo, sg_hi, mode, inside, nb=None, sector=(0.0, 2.0 * np.pi),
            n_rays=config.RIM_RAYS, w_fix=None, fall=None):
        fall = fall_px if fall is None else fall
        sel_idx = np.arange(len(res))[sel]
        w_fix = np.full(len(sel_idx), np.nan) if w_fix is None else w_fix
        ptr, nbi, reach = _neighbour_lists(res, ok, sel_idx, nb, w_max + config.RIM_TAIL_PX)
        return measure_rims(
            img,
            float(sign),
            res[sel, 0].copy(),
            res[sel, 1].copy(),
            res[sel, 2].copy(),
            res[sel, 6].copy(),
            ok[sel].copy(),
            n_rays,
            config.RIM_STEP_PX,
            inside,
            w_max,
            config.RIM_TAIL_PX,
            config.RIM_TAIL_FRACTION,
            tail_noise,
            config.OUTSIDE_DARK_FRACTION,
            fall,
            config.RIM_MIN_RAYS,
            ptr,
            nbi,
            res[:, 0].copy(),
            res[:, 1].copy(),
            reach,
            -np.inf,  # the black level clips noise only (light is never negative)
            saturation,
            sector[0],
            sector[1],
            w_fix,
            sg_lo,
            sg_hi,
            mode,
            config.RIM_ITERATIONS,
            config.RIM_MIN_STEP_FRACTION,
            PHI_TABLE,
            PDF_TABLE,
        )

    # 1. on a sample of disks, the image's rim family and blur σ
    #    (:func:`_rim_family_and_blur`); the profile starts RIM_INSIDE_PX inside
    #    the steepest edge, or RIM_INSIDE_SIGMAS σ when the blur measured is
    #    wider (the face level must be seen inside the blurred steps: σ = 3 px
    #    needs 9 px), and then the blur is measured again; 2. where the
    #    neighbours' light begins (both :func:`_rim_setup`)
    idx = np.flatnonzero(ok)
    sample = idx[:: max(1, len(idx) // config.RIM_BLUR_SAMPLE)]
    tail_noise = 0.0  # read by run(); the setup is measured with the contrast's cut alone
    measure = setup is None
    if measure:
        setup = _rim_setup(run, sample, res, sg_range)
        if setup is None:
            return res, None, None, None
        setup = (*setup, 0.0)  # the tail noise, measured just below
    mode, sigma, inside, fall_px, delta, tail_noise = setup  # fall_px, tail_noise: run()'s
    nb = None if delta is None else res[:, 2] + delta + config.RIM_NEIGHBOUR_SIGMAS * sigma
    if measure:
        # 2b. the image's noise in the profiles' tails, so cut:
        #     RIM_TAIL_NOISE_SIGMAS x the sample's median spread of them
        spread = run(sample, sigma, sigma, mode, inside, nb)[:, 8]
        spread = spread[spread > 0]
        if len(spread) >= config.RIM_MIN_DISKS:
            tail_noise = config.RIM_TAIL_NOISE_SIGMAS * float(np.median(spread))
        setup = (*setup[:5], tail_noise)
    # 3. every disk with that σ and that rim family
    rim = run_chunks(lambda sl: run(sl, sigma, sigma, mode, inside, nb), len(res))
    # 3b. the image's common centre error: a flatbed's lamp lights every rim
    #     from the same side, which moves the steepest edges, and so the fitted
    #     centres, the same way (:func:`_common_centre_shift`); each sample
    #     disk's sectors keep the segment width its whole rim was given (just
    #     above). Flat segments only: a flat ring stays flat under any lamp,
    #     only its level changes, but a ramp's shade depends on its slope
    #     towards the lamp, so its sectors differ in shape (measured: a 0.3 mm
    #     ramp's centres went 0.80 -> 1.14 px RMSE)
    shift = None
    if mode == RIM_FLAT:
        whole = rim[sample]
        sub, w_fix = sample[whole[:, 4] == 0], whole[whole[:, 4] == 0, 1].copy()
        shift = _common_centre_shift(
            lambda th: run(sub, sigma, sigma, mode, inside, nb, th, config.RIM_SECTOR_RAYS,
                           w_fix)
        )
    fitted = ok & (rim[:, 4] == 0)
    # a disk whose fit finds no segment where most of the image's disks have a
    # clear one is a fit that lost it (few rays, a blur as wide as the ring),
    # not a disk machined without a chamfer: it takes the others' median offset
    lost = fitted & (rim[:, 1] == 0.0)
    clear = config.RIM_SEGMENT_CLEAR * config.RIM_MIN_STEP_FRACTION
    if 2 * lost.sum() < fitted.sum() and np.median(rim[fitted, 5]) > clear:
        fitted &= ~lost
    offset = rim[:, 0] + rim[:, 1]
    # a blurred circle's level crossings lie σ²/2r inside its edge (the 1-D
    # step model ignores the curvature): 0.015 px at σ = 1.2, 0.1 px at σ = 3
    offset = offset + sigma**2 / (2.0 * np.maximum(res[:, 2] + offset, 1.0))
    fallback = float(np.median(offset[fitted])) if fitted.any() else 0.0
    res = res.copy()
    res[ok, 2] += np.where(fitted[ok], offset[ok], fallback)
    if shift is not None:  # after the radii: the mean radius does not move with the centre
        res[ok, 0] += shift[0]
        res[ok, 1] += shift[1]
    return res, sigma, mode, setup


def _rim_setup(run, sample, res, sg_range):
    """The image's rim family, blur σ and profile windows, measured on ``sample`` disks.

    Steps 1 and 2 of :func:`_outer_edge` (see there); ``run(sel, σ_lo, σ_hi,
    mode, inside, reach, fall=...)`` runs :func:`imaging._rim_kernel.measure_rims`
    on the disks ``sel``. Returns (family, σ px, inside px, fall px, δ px or
    None): δ, the sample's median silhouette offset, when the rays are cut at
    the neighbours' reach (their steepest edge + δ + RIM_NEIGHBOUR_SIGMAS σ),
    else None; None when too few disks have a profile.
    """
    inside = config.RIM_INSIDE_PX
    # a ray counts when the disk's own edge has fallen to the dark level within
    # fall px of its steepest point: RIM_FALL_PX, doubled until the sample has
    # profiles (a wide blur keeps the disk's own edge bright farther out)
    fall = config.RIM_FALL_PX
    choice = _rim_family_and_blur(lambda *a: run(sample, *a, inside, fall=fall), sg_range)
    while choice is None and 2.0 * fall <= config.RIM_FALL_MAX_SIGMAS * sg_range[1]:
        fall *= 2.0
        choice = _rim_family_and_blur(lambda *a, f=fall: run(sample, *a, inside, fall=f), sg_range)
    if choice is None:
        return None
    mode, sigma, clear = choice
    for _ in range(config.RIM_INSIDE_ROUNDS - 1):
        wider = config.RIM_INSIDE_SIGMAS * sigma
        if wider <= inside:
            break
        again = _rim_family_and_blur(lambda *a, i=wider: run(sample, *a, i, fall=fall),
                                     sg_range)
        if again is None:
            break  # too few clean profiles that long: keep the narrower window's measure
        inside, (mode, sigma, clear) = wider, again
    # 2. the neighbours' light: each ray is used only up to where a
    #    neighbour's silhouette (its steepest edge + the sample's median
    #    offset) plus RIM_NEIGHBOUR_SIGMAS σ of blur begins, and σ (the
    #    family too, unless the uncut choice was clear) is measured again on
    #    profiles so cut
    cut_delta = None
    first = run(sample, sigma, sigma, mode, inside, fall=fall)
    good = first[:, 4] == 0
    if good.any():
        delta = max(0.0, float(np.median(first[good, 0] + first[good, 1])))
        reach = res[:, 2] + delta + config.RIM_NEIGHBOUR_SIGMAS * sigma
        cut = run(sample, sigma, sigma, mode, inside, reach, fall=fall)
        # cut profiles are used when most disks keep one (the blur is narrower
        # than the gaps); else the rays run into the neighbours' light regardless
        if (cut[:, 4] == 0).sum() >= config.RIM_CUT_KEEP * good.sum():
            # the family is chosen again unless the uncut profiles chose it
            # clearly (then σ alone: the grid of both families is most of the time)
            again = _rim_family_and_blur(
                lambda *a: run(sample, *a, inside, reach, fall=fall), sg_range,
                mode if clear else None)
            if again is not None:
                mode, sigma, clear = again
                cut_delta = delta
    return mode, sigma, inside, fall, cut_delta


def _common_centre_shift(fit_sector):
    """The centre correction (dx, dy) px common to the image's disks, or None if not measured.

    ``fit_sector((θ_lo, θ_hi))`` runs :func:`imaging._rim_kernel.measure_rims`
    on the sample disks with the rays of that sector only. With a centre
    off by c, the silhouette lies δ_k − c·n(θ) beyond the steepest-edge
    circle in direction n(θ): the silhouette offsets of RIM_SECTORS sectors
    are fitted with one offset per disk (its rim width is its own) plus a
    first harmonic common to all disks (least squares within disks, offsets
    beyond 3 MAD of the residuals dropped once), whose coefficients are −c.
    Disks need RIM_SECTOR_MIN sectors fitted; None when fewer than
    RIM_MIN_DISKS have them.
    """
    n_sec = config.RIM_SECTORS
    edges = np.linspace(0.0, 2.0 * np.pi, n_sec + 1)
    theta = 0.5 * (edges[:-1] + edges[1:])
    with ThreadPoolExecutor(_N_THREADS) as pool:  # the kernel releases the GIL
        outs = list(pool.map(fit_sector, [(float(edges[s]), float(edges[s + 1]))
                                          for s in range(n_sec)]))
    d = np.column_stack([np.where(o[:, 4] == 0, o[:, 0] + o[:, 1], np.nan) for o in outs])
    have = np.isfinite(d)
    use = have.sum(axis=1) >= config.RIM_SECTOR_MIN
    if use.sum() < config.RIM_MIN_DISKS:
        return None
    d, have = d[use], have[use]
    basis = np.stack([np.cos(theta), np.sin(theta)], axis=1)  # (sectors, 2)
    keep = have.copy()
    for _ in range(2):  # fit, drop the outliers once, fit again
        w = keep.astype(float)
        n_k = w.sum(axis=1, keepdims=True)
        dm = np.where(keep, d, 0.0).sum(axis=1, keepdims=True) / n_k
        bm = w @ basis / n_k  # each disk's mean of the basis over its sectors
        y = (d - dm)[keep]
        x = (basis[None, :, :] - bm[:, None, :])[keep]
        coef, *_ = np.linalg.lstsq(x, y, rcond=None)
        resid = np.where(keep, d - dm - (basis[None, :, :] - bm[:, None, :]) @ coef, 0.0)
        mad = 1.4826 * np.median(np.abs(resid[keep]))
        keep = keep & (np.abs(resid) <= config.MAD_CUT * max(mad, 1e-6))
        ok = keep.sum(axis=1) >= config.RIM_SECTOR_MIN
        if ok.sum() < config.RIM_MIN_DISKS:
            return None
        d, keep = d[ok], keep[ok]
    return float(coef[0]), float(coef[1])


def _neighbour_lists(res, ok, sel_idx, reach, window):
    """Neighbours whose light may enter the rim profiles of the disks ``sel_idx``.

    ``reach`` (N,) px: radius, about each refined centre, beyond which that
    disk sends no light; None: no neighbour considered. A disk j counts for
    disk k when its reach circle comes within ``window`` px of k's steepest
    edge (radius ``res[k, 2]``). Returns CSR pointers (len(sel_idx) + 1,),
    the neighbours' indices into ``res`` (int64) and the reach (N,) float64.
    """
    n = len(sel_idx)
    if reach is None:
        return np.zeros(n + 1, np.int64), np.zeros(0, np.int64), np.zeros(len(res))
    reach = np.asarray(reach, dtype=np.float64)
    good = np.flatnonzero(ok)
    pts = res[good, :2]
    far = float(res[good, 2].max()) + window + float(reach[good].max())
    pairs = cKDTree(pts).query_pairs(far, output_type="ndarray")
    k = good[np.concatenate([pairs[:, 0], pairs[:, 1]])]
    j = good[np.concatenate([pairs[:, 1], pairs[:, 0]])]
    d = np.hypot(res[k, 0] - res[j, 0], res[k, 1] - res[j, 1])
    keep = d < res[k, 2] + window + reach[j]
    k, j = k[keep], j[keep]
    row = np.full(len(res), -1, np.int64)
    row[sel_idx] = np.arange(n)
    r = row[k]
    k, j, r = k[r >= 0], j[r >= 0], r[r >= 0]
    order = np.argsort(r, kind="stable")
    ptr = np.zeros(n + 1, np.int64)
    np.add.at(ptr, r + 1, 1)
    return np.cumsum(ptr), j[order].astype(np.int64), reach


def _rim_family_and_blur(fit, sg_range, family=None):
    """The image's rim family and blur σ (px) from fits to a sample of disks; None if too few.

    ``fit(sg_lo, sg_hi, mode)`` runs :func:`imaging._rim_kernel.measure_rims`
    (σ searched over ``sg_range``, px)
    on the sample. The family (a flat segment: ring, bevel, none; or a ramp
    from the face level) and σ: the pair whose fits with σ held fixed leave
    the least total residual over the sample (a profile likelihood on a
    geometric grid of σ, refined by a parabola; a free per-disk σ trades off
    against the rim width and is biased). A fit that does not converge counts
    as the disk's worst residual of any converged fit: a family that cannot
    describe a disk's profile at some σ is at least as bad there as its worst
    description (a wide ramp fails as a flat ring at nearly every σ: it is a
    ramp). σ is then the median of free fits of that family (the profile's
    minimum is shallow where the rim is narrower than ~2σ). Returns (family,
    σ, clear): ``clear`` when one family's total residual is below
    RIM_FAMILY_CLEAR x the other's. With ``family`` given, only σ is measured,
    for that family (None when fewer than RIM_MIN_DISKS fits converge).
    """
    if family is not None:
        free = fit(*sg_range, family)
        good = free[:, 4] == 0
        if good.sum() < config.RIM_MIN_DISKS:
            return None
        return family, float(np.median(free[good, 2])), True
    grid = np.geomspace(*sg_range, config.RIM_SIGMA_GRID)
    jobs = [(mode, sg) for mode in (RIM_FLAT, RIM_RAMP) for sg in grid]
    with ThreadPoolExecutor(_N_THREADS) as pool:  # the kernel releases the GIL
        out = list(pool.map(lambda j: fit(j[1], j[1], j[0])[:, 6], jobs))
    mse = {mode: np.array(out[k * len(grid) : (k + 1) * len(grid)])
           for k, mode in enumerate((RIM_FLAT, RIM_RAMP))}
    both = np.concatenate([mse[RIM_FLAT], mse[RIM_RAMP]])
    seen = (both > 0).any(axis=0)
    if seen.sum() < config.RIM_MIN_DISKS:
        return None
    worst = both[:, seen].max(axis=0)
    best = {}
    for mode, v in mse.items():
        tot = np.where(v[:, seen] > 0, v[:, seen], worst).sum(axis=1)
        i = int(np.argmin(tot))
        best[mode] = (_parabola_min(np.log(grid), tot, i), tot[i])
    mode = RIM_RAMP if best[RIM_RAMP][1] < config.RIM_RAMP_GAIN * best[RIM_FLAT][1] else RIM_FLAT
    free = fit(*sg_range, mode)
    good = free[:, 4] == 0
    sigma = float(np.median(free[good, 2])) if good.any() else float(np.exp(best[mode][0]))
    ratio = best[RIM_RAMP][1] / max(best[RIM_FLAT][1], 1e-300)
    clear = not config.RIM_FAMILY_CLEAR < ratio < 1.0 / config.RIM_FAMILY_CLEAR
    return mode, sigma, clear


def _parabola_min(x, y, i):
    """x at the minimum of the parabola through the grid point i of y(x) and its neighbours."""
    if i == 0 or i == len(x) - 1:
        return float(x[i])
    x0, x1, x2 = x[i - 1 : i + 2]
    y0, y1, y2 = y[i - 1 : i + 2]
    den = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
    b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den
    return float(-b / (2.0 * a)) if a > 0 else float(x1)


def run_chunks(fn, n):
    """Concatenate fn(slice) over up to _N_THREADS chunks of range(n), run in threads."""
    n_chunks = max(1, min(_N_THREADS, n // 64))
    bounds = np.linspace(0, n, n_chunks + 1).astype(int)
    slices = [slice(bounds[k], bounds[k + 1]) for k in range(n_chunks)]
    if n_chunks == 1:
        return fn(slices[0])
    with ThreadPoolExecutor(n_chunks) as pool:
        return np.concatenate(list(pool.map(fn, slices)))
