"""Find the disks in a flatbed scan: Hough first pass, sub-pixel ray refinement.

Public functions return one row per disk as a :class:`pandas.DataFrame`
(trackpy style) with the spec §8 columns ``x_px, y_px, r_px, x_mm, y_mm,
d_mm, score, edge``; pixel (row i, column j) has its centre at (x = j, y = i)
and mm = px · 25.4 / dpi (spec §1).

Pipeline
--------
1. **First pass.** The scan is downscaled once so that the expected radius
   is ~24 px (``HOUGH_TARGET_RADIUS_PX``) and cut into tiles (cores of
   :data:`imaging.config.TILE_CORE_PX` full-resolution px plus an overlap of
   1.5 d; a circle is kept by the tile whose core holds its centre, so the
   Hough accumulators stay bounded on a full A4). Each tile is contrast
   stretched, Gaussian blurred (σ 1.5 px) and given to ``cv2.HoughCircles``
   with method ``HOUGH_GRADIENT``, dp = 1, radius window 0.8-1.2 r, minDist
   0.6 d and an accumulator threshold of 0.15 x 2πr votes.

   Why HOUGH_GRADIENT and not HOUGH_GRADIENT_ALT (``benchmarks/bench_detect.py``
   on a ρ = 0.86, 4 mm scan, and notes/detection.md): ALT's ``minDist`` acts as
   a square suppression window, so touching neighbours on the diagonal
   (|dx|, |dy| ≈ 0.7 d) are lost: recall 0.30 at minDist 0.85 d and 0.82 at
   0.6 d, against 1.000 for GRADIENT at either (which applies minDist as a
   Euclidean distance). Their times are alike at this scale (0.05-0.13 s on
   1500² px, noisy); on a full-resolution A4 the notes measured 1.6 s against
   5-6 s. Both localise centres to only ~1.5 px at this scale and quantise
   radii: the first pass only has to find every disk once.

2. **Fill-in.** Bright regions of disk size that no accepted circle covers
   (Otsu threshold of the downscaled scan) are refined as disks too: the
   Hough pass missed 1 disk in ~3 000 in bench_detect.py without this step.
   **Second pass** (:func:`imaging.missed_disks.material_candidates`, after the clean-up's
   acceptance): where no accepted disk is but a disk fits in disk material
   (above the gaps' level by a fraction of the accepted disks' contrast), a
   candidate is refined and accepted on its geometry, so a dark, scratched
   or low-contrast disk that Otsu and the score's contrast factor lose is
   found; its score keeps that factor and lists it as doubtful.

3. **Refinement** (:mod:`imaging._refine_kernel`, a Numba kernel that
   releases the GIL, run over chunks of disks in threads). Coarse pass: 48
   rays over ±0.2 r around the Hough circle. Fine pass: 128 rays over
   ±2.5 px around the coarse circle, 0.25 px steps, the steepest drop of each
   ray located to a sub-sample by a parabola (derivative boxes 1 px, up to
   2 px on a noisy scan: :func:`imaging.refine.fine_box`; shorter where they
   would read a saturated pixel), rays whose outside does not
   reach the dark background and stay there rejected (a touching neighbour,
   dust, the border), then a geometric least-squares circle fit
   (Gauss-Newton) with MAD outlier rejection, three rounds.

4. **Clean-up**: a per-disk quality score in [0, 1] (fraction of the rim
   seen, fit residual, edge contrast, the last two relative to this image's
   own candidates: :mod:`imaging.acceptance`); circles with a low score, a
   radius outside 0.85-1.15 x the nearest size class (or the given range)
   or a centre that wandered off are removed (dust,
   scratches, voids between disks); accepted circles closer than 1.6 r
   (duplicates, and overlaps hard disks cannot have) keep only the best
   score; disks whose rim comes within
   :data:`imaging.config.EDGE_MARGIN_PX` of the image border are flagged
   ``edge`` (not dropped).

3b. **Outer silhouette** (end of step 3, before the clean-up;
   :func:`imaging._rim_kernel.measure_rims`). The steepest drop of step 3
   need not be the disk's outline: a chamfered cylinder's 45° facet shows as a
   flat dark ring at the rim (see :mod:`imaging.synthetic`), a rounded edge as
   a ramp, a polished bevel as a bright ring, and the outline is the outer end
   of any of them. Per disk, 48 rays from the refined centre whose far end
   reaches the open background (not a touching neighbour) are averaged, each
   up to where a neighbour's light can reach (its steepest edge plus the
   image's median rim offset plus 3 σ), and the mean profile is fitted with a
   generic rim: face level, a linear segment of width w from ui, background,
   all blurred by one Gaussian σ, the levels solved exactly for each (ui, w,
   σ). Two things are the image's, measured on a sample of up to 100 disks:
   the rim family (a flat segment, or a ramp from the face level: the one
   whose fits leave the least residual over a grid of σ, a fit that does not
   converge counting as that disk's worst converged residual) and σ (the
   median of free fits of that family). The profile starts 4 px inside the
   steepest drop, or 3 σ when the blur measured is wider (the face level must
   be seen beyond the blurred steps), and then both are measured again; and
   again on profiles cut at the neighbours' light (uncut when that leaves
   fewer than half of the sample's profiles: a blur wider than the gaps).
   Every disk is then fitted with both fixed, which keeps w from trading off
   against the blur. The radius becomes r + ui + w (the outer end of the
   segment) when the segment differs from the background by 4 % of the drop,
   else r + ui (no chamfer), plus σ²/2r (a blurred circle's level crossings
   lie that far inside it). The segment is measured per disk, not assumed;
   disks with too few clean rays take the image's median offset. Samples
   touching a saturated pixel are bounds on the light, not values (a censored
   fit). On a flat-family image the centres then move by the image's common
   centre error (the lamp's), measured on the sample's rims in 8 sectors
   (:mod:`imaging.refine`).

5. **The outline from the contacts** (``outline="auto"``, after the
   clean-up; :mod:`imaging.contact_outline`). Where the rim is about as narrow
   as the blur, the profile fits cannot place the silhouette (a narrow dark
   ring, or a ramp, reads as one blurred step with a larger σ). A dense
   packing's touching pairs then measure it: with the steepest-edge radii and
   one offset common to all disks, the N lowest gaps between neighbours (N
   disks) pile up at twice that offset. The radii become steepest edge +
   offset when that pile is narrower than 0.5 σ and either lies within 1.5 σ
   of the fits' median offset and is sharper than the one the rim fits' radii
   give (or those lie off zero and this pile is at most three times as wide:
   the fits alike but all wrong), or the fits' pile lies that far below zero
   (the fitted disks overlap, which hard disks cannot); else the rim fits
   stand. The sidecar records which (``outline_source``) and both offsets.

Accuracy (``benchmarks/bench_detect.py``, default realism): centre RMSE
~0.028 px, radius bias ~+0.002 px (ρ bias −0.0002); without a chamfer
0.024 px and ~0.01 px. Narrow rims (0.05 mm flat ring, 0.05-0.15 mm ramps)
and a 2.2-encoded scan read as linear are within ρ ± 0.001 through the
contacts. Not yet right (see spec §9.1): a 0.3 mm ramp (ρ −0.0025: neither
the fits nor the contacts, whose pile spreads 0.4σ, place it) and blur σ = 3
px (−0.0022: the rim widths drawn per disk spread the contact pile).

Disks are bright on a dark background in the experiment's scans (see
:mod:`imaging.synthetic`), but the polarity is measured, not assumed: the
first-pass circles' insides are compared with the ring just outside them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from compare.config import MM_PER_INCH
from compare.detection_table import DETECTION_COLUMNS
from imaging import config
from imaging._pairs import drop_later_of_pairs
from imaging._refine_kernel import OK
from imaging.acceptance import expected_radius, population_reference, score_candidates
from imaging.contact_outline import contact_outline
from imaging.missed_disks import material_candidates, refine_candidates, uncovered_blobs
from imaging.refine import outline_image, refine_two_pass
from imaging.scanfile import (
    as_grey,
    check_gamma,
    file_dpi,
    read_scan,
)
from imaging.sizes import resolve_sizes
from imaging.stretch import grey_range, stretch_u8
from imaging.units import check_dpi
from imaging.units import px_per_mm as px_per_mm_at

__all__ = [
    "DetectorParams",
    "detect_disks",
    "estimate_diameter",
    "file_dpi",
    "locate_file",
    "read_scan",
]

@dataclass(frozen=True)
class DetectorParams:
    """Resolved detector settings for one scan (recorded in the JSON sidecar).

    Lengths in px unless the name says mm; ``dpi`` and the mm fields are None
    for an image without a physical scale (sizes given in px, no dpi).
    """

    dpi: float | None
    diameter_mm: float | None  # nominal (single size; geometric mean of a list/range)
    diameter_source: str  # "given" or "estimated"
    diameter_px: float  # nominal diameter (px)
    size_kind: str  # "single", "classes" (bidisperse, ...) or "range" (polydisperse)
    size_unit: str  # unit the sizes were given in: "mm" or "px"
    sizes: tuple  # the given sizes in that unit (classes or the two ends of the range)
    sizes_px: tuple  # the same in px
    radius_px: float
    polarity: str  # "bright" or "dark" disks
    gamma: float  # tone-curve exponent undone for the outline fit (1: linear data)
    hough_scale: float
    hough_min_radius: int
    hough_max_radius: int
    hough_min_dist: float
    hough_param1: float
    hough_param2: float
    n_rays: int
    tile_core_px: int
    rms_scale_px: float  # fit-residual scale of the score, measured on this image
    blur_sigma_px: float | None  # the image's edge blur σ, measured (None: too few disks)
    edge_box_px: float  # the fine pass's derivative boxes (px; longer on a noisy image)
    outline: str  # the rule asked for: "auto" (contacts where they tell better) or "rim"
    # where the radii came from: "rim fits" (each disk's rim profile) or "contacts"
    # (steepest edge + one offset from the touching pairs; imaging.contact_outline)
    outline_source: str
    contact_offset_px: float | None  # that offset (None: too few disks or pairs)
    rim_fit_offset_px: float | None  # the rim fits' median offset, for comparison
    contact_spread_px: float | None  # spread of the N lowest gaps with the offset
    rim_fit_spread_px: float | None  # ... and with the rim fits' radii


# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------
def detect_disks(
    image: np.ndarray,
    dpi: float | None = config.DEFAULT_DPI,
    diameter_mm=None,
    *,
    diameter_px=None,
    polarity: str = "auto",
    gamma: float = 1.0,
    outline: str = "auto",
    tile_px: int = config.TILE_CORE_PX,
    first_pass: bool = False,
) -> pd.DataFrame:
    """Detect disks in a scan or photograph.

    Parameters
    ----------
    image : ndarray, shape (rows, columns) or (rows, columns, 3|4)
        The scan, any integer or float dtype; colour is converted to grey.
    dpi : float or None, optional
        Scan resolution in dots per inch (mm = px · 25.4 / dpi). None: the
        image has no physical scale (then give ``diameter_px``; the mm
        columns are NaN).
    diameter_mm : float, sequence of float or str, optional
        Nominal disk diameter (mm): one size (``4``), size classes of a
        bidisperse packing (``[4, 6]`` or ``"4,6"``) or the range of a
        polydisperse one (``"3.5-6.5"``). Estimated from the image when
        neither it nor ``diameter_px`` is given (:func:`estimate_diameter`;
        one size only).
    diameter_px : float, sequence of float or str, optional
        The same in px, for images without a physical scale.
    polarity : {"auto", "bright", "dark"}, optional
        Whether disks are brighter or darker than the background; ``"auto"``
        measures it.
    gamma : float, optional
        The image's tone curve, level ∝ (linear intensity)^(1/gamma): 1 (the
        default) for linear data, ~2.2 for the 8-bit output of most scanner
        drivers and cameras. It is undone (:func:`imaging.scanfile.linearize`)
        for the outline fit only, which models blurred edges, linear in
        intensity: a 2.2-encoded scan read as linear gives radii 1.3 px too
        large on unchamfered disks (``benchmarks/bench_detect.py --looks``).
        Finding the disks uses the stored levels either way.
    outline : {"auto", "rim"}, optional
        Where the radii come from. ``"rim"``: each disk's rim profile, fitted
        (the outer silhouette; see the module docstring). ``"auto"`` (the
        default): the same, unless the packing's touching pairs describe the
        outline better (:mod:`imaging.contact_outline`): then the steepest edge
        plus one offset common to all disks, the one that makes the touching
        pairs touch. A rim about as narrow as the blur is read right only so
        (a 0.05 mm ring: radii 0.45 px short from the rim fits). Give ``"rim"``
        for disks that do not touch but lie at equal gaps (a template): the
        contacts would read the gaps as part of the disks.
    tile_px : int, optional
        Side of the tile cores of the first pass (px); bounds its memory.
    first_pass : bool, optional
        Also return the Hough circles matched to each disk, as columns
        ``x0_px, y0_px, r0_px`` (for benchmarking the refinement).

    Returns
    -------
    pandas.DataFrame
        One row per disk, sorted by y then x: ``x_px, y_px, r_px`` (px),
        ``x_mm, y_mm, d_mm`` (mm; NaN without a scale), ``score`` (quality
        in [0, 1]: fraction of the rim seen, fit residual and edge contrast,
        each relative to this image's population of disks), ``size_class``
        (index of the nearest given size class, 0 = smallest; 0 for one size
        or a range), ``edge`` (bool: the disk is cut by the image border or
        within ``EDGE_MARGIN_PX`` of it). ``df.attrs["params"]`` holds the
        resolved :class:`DetectorParams` as a dict, ``df.attrs["rejected"]``
        the number of first-pass circles rejected by the clean-up,
        ``df.attrs["doubtful"]`` the row indices of accepted disks scoring
        below ``DOUBTFUL_SCORE`` and ``df.attrs["holes"]`` the circles
        (x, y, r in px) of disk-sized regions of disk material that no
        accepted disk covers (fill-in candidates that failed): both for a
        person to check.

    Raises
    ------
    ValueError
        On an empty or mis-shaped image, a dpi or diameter out of range, mm
        without a dpi, an image too small for one disk, or a featureless image
        whose diameter cannot be estimated.
    """
    img = as_grey(image)
    gamma = check_gamma(gamma)
    if dpi is not None:
        dpi = check_dpi(dpi)
    elif diameter_px is None:
        raise ValueError("an image without a scale (dpi None) needs diameter_px.")
    if polarity not in ("auto", "bright", "dark"):
        raise ValueError(f"polarity must be 'auto', 'bright' or 'dark', got {polarity!r}.")
    if outline not in ("auto", "rim"):
        raise ValueError(f"outline must be 'auto' or 'rim', got {outline!r}.")
    if not (isinstance(tile_px, (int, np.integer)) and tile_px >= 256):
        raise ValueError(f"tile_px must be an integer ≥ 256 px, got {tile_px!r}.")
    if min(img.shape) < config.MIN_IMAGE_SIDE_PX:
        raise ValueError(
            f"image of {img.shape[1]} x {img.shape[0]} px is too small; each side must be "
            f"≥ {config.MIN_IMAGE_SIDE_PX} px."
        )
    if diameter_mm is None and diameter_px is None:
        diameter_mm = estimate_diameter(img, dpi)
        source = "estimated"
    else:
        source = "given"
    sizes = resolve_sizes(diameter_mm, diameter_px, dpi)
    if min(img.shape) < 2.4 * sizes.r_lo:
        raise ValueError(
            f"image of {img.shape[1]} x {img.shape[0]} px is smaller than one disk "
            f"({sizes.diameters_px[0]:.0f} px across)."
        )

    circles, hp, small = _hough_tiled(img, sizes.r_lo, sizes.r_hi, int(tile_px))
    sign = _polarity_sign(img, circles, polarity)
    df, n_rejected, measured, holes = _refine_and_clean(
        img, small, sign, circles, sizes, first_pass, gamma, outline == "auto"
    )
    px_per_mm = px_per_mm_at(dpi) if dpi is not None else np.nan
    params = DetectorParams(
        dpi=dpi,
        diameter_mm=None if dpi is None else float(sizes.nominal_px / px_per_mm),
        diameter_source=source,
        diameter_px=float(sizes.nominal_px),
        size_kind=sizes.kind,
        size_unit=sizes.unit,
        sizes=tuple(float(v) for v in sizes.values),
        sizes_px=tuple(float(v) for v in sizes.diameters_px),
        radius_px=0.5 * float(sizes.nominal_px),
        polarity="bright" if sign > 0 else "dark",
        gamma=float(gamma),
        outline=outline,
        n_rays=config.N_RAYS,
        tile_core_px=int(tile_px),
        **hp,
        **measured,
    )
    df["x_mm"] = df["x_px"] / px_per_mm
    df["y_mm"] = df["y_px"] / px_per_mm
    df["d_mm"] = 2.0 * df["r_px"] / px_per_mm
    df["size_class"] = sizes.class_of(df["r_px"].to_numpy()).astype(int)
    df = df[list(DETECTION_COLUMNS) + (["x0_px", "y0_px", "r0_px"] if first_pass else [])]
    df.attrs["params"] = params.__dict__.copy()
    df.attrs["rejected"] = int(n_rejected)
    df.attrs["doubtful"] = [int(i) for i in np.flatnonzero(df["score"] < config.DOUBTFUL_SCORE)]
    df.attrs["holes"] = [tuple(float(v) for v in h) for h in holes]
    return df


def locate_file(
    path: str | os.PathLike,
    dpi: float | None = None,
    diameter_mm=None,
    **kwargs,
) -> pd.DataFrame:
    """Read a scan file (see :func:`read_scan`) and detect its disks (see :func:`detect_disks`).

    ``dpi=None`` takes the resolution from the file's header (:func:`file_dpi`;
    a camera photo's tag is no scale), else :data:`imaging.config.DEFAULT_DPI`
    unless ``diameter_px`` is given, in which case the image has no scale.
    """
    image = read_scan(path)
    if dpi is None:
        dpi = file_dpi(path)
        if dpi is None and kwargs.get("diameter_px") is None:
            dpi = config.DEFAULT_DPI
    return detect_disks(image, dpi=dpi, diameter_mm=diameter_mm, **kwargs)


def estimate_diameter(image: np.ndarray, dpi: float = config.DEFAULT_DPI) -> float:
    """Estimate the disk diameter (mm) of a scan.

    On a central crop (``ESTIMATE_CROP_PX`` square): (1) a first guess from
    the distance transform of the Otsu-thresholded crop (the majority phase of
    a dense packing is the disks; the distance transform peaks at ~r in every
    disk, touching or not); (2) the regular Hough pass and ray refinement with
    that radius; the result is the median refined diameter of the good
    circles. Must lie in :data:`imaging.config.ESTIMATE_DIAMETER_WINDOW_MM`.

    Raises
    ------
    ValueError
        When fewer than 3 disks are found or the estimate falls outside the
        window (pass the diameter instead).
    """
    img = as_grey(image)
    dpi = check_dpi(dpi)
    px_per_mm = px_per_mm_at(dpi)
    lo_mm, hi_mm = config.ESTIMATE_DIAMETER_WINDOW_MM
    fail = (
        f"could not estimate the disk diameter at {dpi:g} dpi (no packing of {lo_mm}-{hi_mm} mm "
        "disks found); pass diameter_mm (--diameter-mm)."
    )
    rows, cols = img.shape
    side = config.ESTIMATE_CROP_PX
    i0, j0 = max(0, (rows - side) // 2), max(0, (cols - side) // 2)
    crop = np.ascontiguousarray(img[i0 : i0 + side, j0 : j0 + side])
    r_guess = _distance_transform_radius(crop)
    if r_guess is not None and not (0.4 * lo_mm * px_per_mm <= r_guess <= 0.6 * hi_mm * px_per_mm):
        # disk-like blobs, but of a size no 3.2-7.2 mm disk has at this dpi: the
        # dpi is the likelier error (a header without a resolution, a typo)
        d_blob = 2.0 * r_guess
        dpi_lo, dpi_hi = d_blob * MM_PER_INCH / hi_mm, d_blob * MM_PER_INCH / lo_mm
        usual = [f"{v:g}" for v in config.SCANNER_DPIS if dpi_lo <= v <= dpi_hi]
        there = f" (usual settings there: {', '.join(usual)})" if usual else ""
        raise ValueError(
            f"could not estimate the disk diameter at {dpi:g} dpi: the image's disk-like "
            f"blobs are about {d_blob:.0f} px across, a {lo_mm}-{hi_mm} mm disk only at "
            f"{dpi_lo:.0f}-{dpi_hi:.0f} dpi{there}; pass the scan's --dpi, or give the size "
            "with --diameter-mm or --diameter-px.")
    if r_guess is None:
        raise ValueError(fail)
    circles, _, _ = _hough_tiled(crop, r_guess, r_guess, config.TILE_CORE_PX)
    if len(circles) >= 3:
        sign = _polarity_sign(crop, circles, "auto")
        res = refine_two_pass(crop, sign, circles, r_guess).res
        good = res[:, 8] == OK
        good &= res[:, 3] >= 2 * config.MIN_RAYS_FRACTION * config.N_RAYS
        if good.sum() >= 3:
            d_mm = float(2.0 * np.median(res[good, 2]) / px_per_mm)
            if lo_mm <= d_mm <= hi_mm:
                return d_mm
    raise ValueError(fail)


def _distance_transform_radius(crop: np.ndarray) -> float | None:
    """Typical disk radius (px) from the distance transform of the thresholded crop."""
    u8 = cv2.GaussianBlur(stretch_u8(crop), (0, 0), 1.0)
    _, binary = cv2.threshold(u8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    if np.count_nonzero(binary) < binary.size / 2:  # disks are the majority phase
        binary = 255 - binary
    if binary.min() == binary.max():  # featureless crop
        return None
    dist = cv2.distanceTransform(binary, cv2.DIST_L2, 5)
    peaks = (dist == cv2.dilate(dist, np.ones((5, 5), np.uint8))) & (
        dist >= 0.5 * config.MIN_DIAMETER_PX
    )
    values = dist[peaks]
    if values.size < 3:
        return None
    top = values[values >= 0.6 * np.percentile(values, 99)]
    # the Otsu boundary of a blurred edge sits ~at the edge: the peak value is ~r
    return float(np.median(top)) if top.size >= 3 else None


# ---------------------------------------------------------------------------
# first pass
# ---------------------------------------------------------------------------
def _hough_tiled(img, r_lo, r_hi, tile):
    """First-pass circles over all tiles: (circles (N, 3) in full-resolution px, params, small).

    ``r_lo``, ``r_hi``: smallest and largest expected radius (px; equal for
    one size). The scan is downscaled once so that the smallest expected
    radius is ``HOUGH_TARGET_RADIUS_PX`` (``small``, also returned for the fill-in
    step). Each tile of it (core ``tile`` full-resolution px plus an overlap
    of ``TILE_OVERLAP_D`` d) is contrast stretched, blurred and passed to
    ``cv2.HoughCircles`` (HOUGH_GRADIENT); only circles whose centre lies in
    the tile's core are kept, so every disk is reported by one tile.
    """
    rows, cols = img.shape
    scale = min(1.0, config.HOUGH_TARGET_RADIUS_PX / r_lo)
    small = img
    if scale < 1.0:
        size = (max(1, round(cols * scale)), max(1, round(rows * scale)))
        small = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
    sy, sx = rows / small.shape[0], cols / small.shape[1]
    min_r = int(np.floor(config.HOUGH_MIN_RADIUS_R * r_lo / sx))
    max_r = int(np.ceil(config.HOUGH_MAX_RADIUS_R * r_hi / sx))
    min_dist = config.HOUGH_MIN_DIST_D * 2.0 * r_lo / sx
    param2 = config.HOUGH_VOTES_FRACTION * 2.0 * np.pi * max(min_r, 1)
    margin = int(np.ceil(config.TILE_OVERLAP_D * 2.0 * r_hi / sx))
    t = max(1, round(tile / sx))
    h, w = small.shape
    found = []
    for i0 in range(0, h, t):
        for j0 in range(0, w, t):
            i1, j1 = min(h, i0 + t), min(w, j0 + t)
            a0, b0 = max(0, i0 - margin), max(0, j0 - margin)
            sub = stretch_u8(small[a0 : min(h, i1 + margin), b0 : min(w, j1 + margin)])
            sub = cv2.GaussianBlur(sub, (0, 0), config.HOUGH_BLUR_SIGMA_PX)
            c = cv2.HoughCircles(
                sub,
                cv2.HOUGH_GRADIENT,
                dp=1,
                minDist=min_dist,
                param1=config.HOUGH_CANNY_HIGH,
                param2=param2,
                minRadius=min_r,
                maxRadius=max_r,
            )
            if c is None:
                continue
            c = c[0, :, :3].astype(np.float64)
            xs, ys = c[:, 0] + b0, c[:, 1] + a0
            core = (xs >= j0 - 0.5) & (xs < j1 - 0.5) & (ys >= i0 - 0.5) & (ys < i1 - 0.5)
            found.append(
                np.column_stack([(xs + 0.5) * sx - 0.5, (ys + 0.5) * sy - 0.5, c[:, 2] * sx])[core]
            )
    circles = np.concatenate(found) if found else np.zeros((0, 3))
    hp = dict(
        hough_scale=float(1.0 / sx),
        hough_min_radius=min_r,
        hough_max_radius=max_r,
        hough_min_dist=float(min_dist),
        hough_param1=float(config.HOUGH_CANNY_HIGH),
        hough_param2=float(param2),
    )
    return circles, hp, small


def _polarity_sign(img, circles, polarity) -> float:
    """+1 for bright disks, -1 for dark ones: given, or measured on the first-pass circles.

    On up to 200 circles, the grey level at half the radius is compared with
    the darkest and the brightest level just beyond the rim
    (:func:`_polarity_diffs`): a bright disk's surroundings fall below it (the
    gaps), a dark disk's rise above it. A given polarity that at least
    ``POLARITY_CONTRADICTION`` of ≥ ``POLARITY_MIN_SAMPLE`` circles
    contradict is refused (it would fit the disks' surroundings).
    """
    diffs = _polarity_diffs(img, circles)
    measured = 1.0 if (not diffs.size or np.median(diffs) >= 0) else -1.0
    if polarity == "auto":
        return measured
    sign = 1.0 if polarity == "bright" else -1.0
    against = float(np.mean(sign * diffs < 0)) if diffs.size else 0.0
    if diffs.size >= config.POLARITY_MIN_SAMPLE and against >= config.POLARITY_CONTRADICTION:
        other = "dark" if sign > 0 else "bright"
        raise ValueError(
            f"polarity {polarity!r} contradicts the image: {100 * against:.0f} % of the "
            f"{diffs.size} candidate disks are {other}er than their surroundings (use "
            f"polarity 'auto' or {other!r})."
        )
    return sign


def _polarity_diffs(img, circles) -> np.ndarray:
    """How much brighter than its surroundings each of up to 200 first-pass circles is.

    Per circle, on 32 rays: the face level (the median at half the radius);
    the darkest and the brightest level of each ray over POLARITY_OUTSIDE_R
    x the radius (medians over the rays). The result is (face − darkest) −
    (brightest − face), grey levels: positive for a disk brighter than the
    gaps. One level at 1.08 r, as this was, lay on a bright bevel wherever the
    Hough circle had locked onto the bevel's inner edge (0.85 r): evenly lit
    bright bevels were read as dark disks, and 29-70 % of them were lost.
    """
    if len(circles) == 0:
        return np.zeros(0)
    rng = np.random.default_rng(0)
    pick = circles[rng.permutation(len(circles))[:200]]
    th = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    lo, hi = config.POLARITY_OUTSIDE_R
    reach = np.linspace(lo, hi, 9)
    diffs = []
    rows, cols = img.shape
    for x, y, r in pick:
        xo = x + r * reach[:, None] * np.cos(th)  # (9, 32)
        yo = y + r * reach[:, None] * np.sin(th)
        ok = ((xo >= 0) & (xo <= cols - 1) & (yo >= 0) & (yo <= rows - 1)).all(axis=0)
        if ok.sum() < 8:
            continue
        xi = x + 0.5 * r * np.cos(th[ok])
        yi = y + 0.5 * r * np.sin(th[ok])
        face = float(np.median(img[np.rint(yi).astype(int), np.rint(xi).astype(int)]))
        out = img[np.rint(yo[:, ok]).astype(int), np.rint(xo[:, ok]).astype(int)].astype(float)
        darkest = float(np.median(out.min(axis=0)))
        brightest = float(np.median(out.max(axis=0)))
        diffs.append((face - darkest) - (brightest - face))
    return np.asarray(diffs, dtype=float)


# ---------------------------------------------------------------------------
# refinement and clean-up
# ---------------------------------------------------------------------------
def _scan_scale(sizes) -> float | None:
    """px per mm when the sizes were given in mm (a scan), else None (a photo in px)."""
    if sizes.unit != "mm":
        return None
    return float(sizes.diameters_px[0] / sizes.values[0])


def _refine_and_clean(img, small, sign, circles, sizes, keep_first_pass, gamma=1.0,
                      contacts=True):
    """Refine, score, reject, fill in missed disks, dedupe, take the outline, flag edges.

    ``contacts``: whether the touching pairs may give the outline (``outline="auto"``).

    Returns (DataFrame, n rejected, measured, holes): ``measured`` holds what
    was measured on this image (``rms_scale_px``, ``blur_sigma_px``, ``edge_box_px``),
    ``holes`` (M, 3) the fill-in candidates that were not accepted and that
    no accepted disk covers.
    """
    n0 = len(circles)
    floor = config.MIN_CONTRAST_FRACTION * grey_range(img)
    r_exp = expected_radius(circles[:, 2], sizes)
    scale = _scan_scale(sizes)
    outline = outline_image(img, gamma)  # once per scan: the outline fits' image
    res, sigma, steep, box = (refine_two_pass(img, sign, circles, r_exp, scale, outline) if n0
                              else (np.zeros((0, 10)), None, np.zeros(0), None))
    ref = population_reference(res, sizes)
    score, good = score_candidates(res, circles, r_exp, sizes, ref, floor, r_steep=steep)
    # the silhouette beyond the steepest edge, for candidates refined in a batch
    # too small to measure the rims on (imaging.refine: the rims are machined alike)
    fitted = (res[:, 8] == OK) & np.isfinite(res[:, 2] - steep)
    offset = None
    if sigma is not None and fitted.any():
        offset = float(np.median(res[fitted, 2] - steep[fitted]))
    first = circles
    # disks the first pass missed: bright regions no accepted circle covers,
    # judged against the same population reference
    extra = uncovered_blobs(img.shape, small, sign, res[good, :3], sizes)
    holes = np.zeros((0, 3))
    if len(extra):
        r_exp2 = expected_radius(extra[:, 2], sizes)
        (res2, _, steep2, _), extra = refine_candidates(img, sign, extra, r_exp2, scale,
                                                         outline, offset, box)
        score2, good2 = score_candidates(res2, extra, r_exp2, sizes, ref, floor, r_steep=steep2)
        res = np.concatenate([res, res2])
        steep = np.concatenate([steep, steep2])
        score = np.concatenate([score, score2])
        good = np.concatenate([good, good2])
        first = np.concatenate([circles, extra])
        n0 += len(extra)
        holes = extra[~good2]
    # second pass: where no accepted disk is but one fits and the image shows
    # disk material (a dark, scratched or low-contrast disk the first pass and
    # the fill-in missed), accepted on its geometry
    plausible = good & (res[:, 6] > res[:, 7])
    if plausible.any():
        extra = material_candidates(
            img.shape, small, sign, res[good, :3], sizes, float(np.median(res[plausible, 6])),
            float(np.median(res[plausible, 7])),
        )
        if len(extra):
            r_exp3 = expected_radius(extra[:, 2], sizes)
            (res3, _, steep3, _), extra = refine_candidates(img, sign, extra, r_exp3, scale,
                                                             outline, offset, box)
            score3, good3 = score_candidates(
                res3, extra, r_exp3, sizes, ref, floor, judge_contrast=False, r_steep=steep3
            )
            res = np.concatenate([res, res3])
            steep = np.concatenate([steep, steep3])
            score = np.concatenate([score, score3])
            good = np.concatenate([good, good3])
            first = np.concatenate([first, extra])
            n0 += len(extra)
            # its rejects are not listed as holes: a bright textured background
            # (coins) is "material" to this test, not a disk a person would see
    x, y, r = res[:, 0], res[:, 1], res[:, 2]
    idx = np.flatnonzero(good)
    # duplicates, and circles overlapping more than hard disks can: keep the best
    # score of every group closer than HARD_DISK_MIN_DIST_R r
    if len(idx) > 1:
        order = idx[np.argsort(-score[idx], kind="stable")]
        pts = np.column_stack([x[order], y[order]])
        pairs = cKDTree(pts).query_pairs(
            config.HARD_DISK_MIN_DIST_R * sizes.r_lo, output_type="ndarray"
        )
        alive = np.ones(len(order), dtype=bool)
        drop_later_of_pairs(pairs, alive)
        idx = order[alive]
    rows, cols = img.shape
    m = config.EDGE_MARGIN_PX
    xi, yi, ri = x[idx], y[idx], r[idx]
    # the outline from the contacts where they tell it better than the rim fits
    # (imaging.contact_outline): hard disks that touch are r_i + r_j apart
    finite = np.isfinite(np.concatenate([xi, yi, steep[idx], ri])).all()
    contact = (contact_outline(xi, yi, steep[idx], ri, sigma)
               if sigma is not None and finite else None)
    use_contacts = contacts and contact is not None and contact.used
    if use_contacts:
        ri = steep[idx] + contact.offset_px
    edge = (
        (xi - ri < m - 0.5)
        | (yi - ri < m - 0.5)
        | (xi + ri > cols - 0.5 - m)
        | (yi + ri > rows - 0.5 - m)
    )
    df = pd.DataFrame({"x_px": xi, "y_px": yi, "r_px": ri, "score": score[idx], "edge": edge})
    for c in ("x_mm", "y_mm", "d_mm"):
        df[c] = 0.0
    df["size_class"] = 0
    if keep_first_pass:
        df["x0_px"], df["y0_px"], df["r0_px"] = first[idx, 0], first[idx, 1], first[idx, 2]
    df = df.sort_values(["y_px", "x_px"], ignore_index=True)
    measured = {
        "rms_scale_px": ref.rms_scale_px,
        "blur_sigma_px": sigma,
        "edge_box_px": config.PROFILE_BOX_PX if box is None else box,
        "outline_source": "contacts" if use_contacts else "rim fits",
        "contact_offset_px": None if contact is None else contact.offset_px,
        "rim_fit_offset_px": None if contact is None else contact.fit_offset_px,
        "contact_spread_px": None if contact is None else contact.spread_px,
        "rim_fit_spread_px": None if contact is None else contact.fit_spread_px,
    }
    if len(holes) and len(df):
        dist, j = cKDTree(df[["x_px", "y_px"]].to_numpy()).query(holes[:, :2])
        holes = holes[dist > df["r_px"].to_numpy()[j]]
    return df, n0 - len(df), measured, holes
