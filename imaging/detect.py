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

3. **Refinement** (:mod:`imaging._refine_kernel`, a Numba kernel that
   releases the GIL, run over chunks of disks in threads). Coarse pass: 48
   rays over ±0.2 r around the Hough circle. Fine pass: 128 rays over
   ±2.5 px around the coarse circle, 0.25 px steps, the steepest drop of each
   ray located to a sub-sample by a parabola, rays whose outside does not
   reach the dark background and stay there rejected (a touching neighbour,
   dust, the border), then a geometric least-squares circle fit
   (Gauss-Newton) with MAD outlier rejection, three rounds.

4. **Clean-up**: a per-disk quality score in [0, 1] (fraction of the rim
   seen, fit residual, edge contrast); circles with a low score, a radius
   outside 0.85-1.15 r or a centre that wandered off are removed (dust,
   scratches, voids between disks); duplicates closer than 0.5 r are merged
   (best score kept); disks whose rim comes within
   :data:`imaging.config.EDGE_MARGIN_PX` of the image border are flagged
   ``edge`` (not dropped).

3b. **Outer edge** (end of step 3, before the clean-up;
   :func:`imaging._refine_kernel.measure_rims`). The steepest drop of step 3
   is the face→chamfer step: a chamfered cylinder's 45° facet shows as a
   flat dark ring 0.1-0.2 mm wide at the rim (see
   :mod:`imaging.synthetic`), and the disk's edge is the ring's outer edge.
   Per disk, 48 rays from the refined centre whose far end reaches the open
   background (not a touching neighbour) are averaged, and the mean profile
   is fitted with two blurred steps (face→ring at ui, ring→gap at ui + w)
   sharing one Gaussian blur σ, the levels solved exactly for each (ui, w,
   σ). σ is the scan's: the median of free fits on up to 200 disks; every
   disk is then fitted with σ fixed, which keeps w from trading off against
   the blur. The radius becomes r + ui + w; a ring step weaker than 4 % of
   the drop is no chamfer (radius r + ui), and steps closer than σ are one
   edge (its centroid). The ring width is measured per disk, not assumed;
   disks with too few clean rays take the scan's median offset. The centre
   stays that of step 3 (the face→ring step is concentric with the rim).

Accuracy (``benchmarks/bench_detect.py``, default realism): centre RMSE
~0.035 px (a common offset of ~0.02 px towards the lamp: the brighter
lamp-side ring pulls the face edge slightly), radius bias ~−0.04 px; without
a chamfer 0.024 px and ~0.00 px. A chamfer narrower than ~σ (~1.3 px at 600
dpi) cannot be told from the blur and is measured as part of it.

Disks are bright on a dark background in the experiment's scans (see
:mod:`imaging.synthetic`), but the polarity is measured, not assumed: the
first-pass circles' insides are compared with the ring just outside them.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd
from PIL import Image, UnidentifiedImageError
from scipy.spatial import cKDTree

from compare.config import MM_PER_INCH
from compare.detection_table import DETECTION_COLUMNS
from imaging import config
from imaging._pairs import drop_later_of_pairs
from imaging._refine_kernel import OK, PHI_TABLE, measure_rims, refine_circles
from imaging.units import check_dpi
from imaging.units import px_per_mm as px_per_mm_at

#: TIFF tag of the horizontal resolution (TIFF 6.0, tag 282).
TIFF_X_RESOLUTION = 282

__all__ = [
    "DetectorParams",
    "detect_disks",
    "estimate_diameter",
    "file_dpi",
    "locate_file",
    "read_scan",
]

_N_THREADS = max(1, min(4, os.cpu_count() or 1))  # refinement threads (the kernel releases the GIL)


@dataclass(frozen=True)
class DetectorParams:
    """Resolved detector settings for one scan (recorded in the JSON sidecar)."""

    dpi: float
    diameter_mm: float
    diameter_source: str  # "given" or "estimated"
    radius_px: float
    polarity: str  # "bright" or "dark" disks
    hough_scale: float
    hough_min_radius: int
    hough_max_radius: int
    hough_min_dist: float
    hough_param1: float
    hough_param2: float
    n_rays: int
    tile_core_px: int


# ---------------------------------------------------------------------------
# input
# ---------------------------------------------------------------------------
def read_scan(path: str | os.PathLike) -> np.ndarray:
    """Read a scan (TIFF, PNG, JPEG, ...; 8 or 16 bit; grey or colour) as a 2-D grey array.

    Parameters
    ----------
    path : str or path-like
        Image file.

    Returns
    -------
    ndarray, shape (rows, columns)
        uint8 for 8-bit files, uint16 for 16-bit files; colour is converted
        to grey with the ITU-R BT.601 weights (OpenCV's ``cvtColor``).

    Raises
    ------
    ValueError
        If the file does not exist, cannot be decoded as an image, or is empty.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a directory, not an image file.")
    if not os.path.isfile(path):
        raise ValueError(f"{path}: no such file.")
    if os.path.getsize(path) == 0:
        raise ValueError(f"{path}: the file is empty (0 bytes).")
    _check_header(path)
    with _c_stderr_captured() as said:
        try:
            img = cv2.imread(path, cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
        except cv2.error as exc:
            img, failure = None, " ".join(str(exc).split())
        else:
            failure = None
    codec = " ".join(said.text.split())  # e.g. "libpng error: Not enough image data"
    if img is None:
        why = f" ({codec or failure})" if (codec or failure) else ""
        raise ValueError(f"{path}: not a readable image (expected TIFF, PNG or JPEG){why}.")
    return as_grey(img, name=path)


class _Captured:
    text = ""


@contextlib.contextmanager
def _c_stderr_captured():
    """Collect what C libraries (libpng, libtiff) print on file descriptor 2 meanwhile.

    The image codecs inside OpenCV report a damaged file on the process's
    stderr, behind Python's back; the reader turns that into its own sentence
    instead of a stray line.
    """
    out = _Captured()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.text = tmp.read().decode("utf-8", "replace")


def _check_header(path: str) -> None:
    """Refuse, before any decoding, an image too large for OpenCV or a corrupt PNG.

    OpenCV stops at ``MAX_IMAGE_PIXELS`` with a raw ``cv2.error``, and libpng
    prints its own error line for a damaged PNG; both become one sentence
    here. Pillow reads only the header for the size, and checks a PNG's chunk
    checksums without decoding the pixels.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        guard, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None  # header only: no bomb
        try:
            with Image.open(path) as im:
                width, height = im.size
                if width * height > config.MAX_IMAGE_PIXELS:
                    raise ValueError(
                        f"{path}: the image is {width} x {height} px "
                        f"({width * height / 1e9:.2f} gigapixels), above the "
                        f"{config.MAX_IMAGE_PIXELS / 1e9:.2f}-gigapixel limit of the image "
                        "reader; crop it or scan at a lower dpi.")
                if im.format == "PNG":
                    im.verify()
        except (OSError, UnidentifiedImageError, SyntaxError):
            if path.lower().endswith(".png"):
                raise ValueError(f"{path}: not a readable image (a damaged or truncated PNG)."
                                 ) from None
            # not an image Pillow knows; OpenCV may still read it
        finally:
            Image.MAX_IMAGE_PIXELS = guard


def file_dpi(path: str | os.PathLike) -> float | None:
    """Resolution recorded in an image file's header (PNG pHYs, TIFF, JPEG JFIF), or None.

    Scanners write it; a file without one gives None, and so does a value below
    the lowest scanner resolution (``config.DPI_RANGE``: a TIFF without
    resolution tags reads as 1 dpi). PNG stores pixels per metre as an
    integer, so values within 0.01 of a whole dpi are rounded.

    Raises
    ------
    ValueError
        If the file records different x and y resolutions (non-square pixels:
        pass the dpi explicitly after resampling).
    """
    try:
        with Image.open(path) as im:
            dpi = im.info.get("dpi")
            if im.format == "TIFF" and TIFF_X_RESOLUTION not in getattr(im, "tag_v2", {}):
                dpi = None  # Pillow reports (1, 1) for a TIFF without resolution tags
    except (OSError, UnidentifiedImageError, Image.DecompressionBombError):
        return None
    if not dpi:
        return None
    vals = [float(v) for v in (dpi if isinstance(dpi, (tuple, list)) else (dpi, dpi))][:2]
    vals = [round(v) if abs(v - round(v)) < 0.01 else v for v in vals]
    if not all(np.isfinite(v) and v >= config.DPI_RANGE[0] for v in vals):
        return None  # a resolution no scanner has (0, 1 dpi) records no scale
    if abs(vals[0] - vals[-1]) > 1e-3 * vals[0]:
        raise ValueError(
            f"{os.fspath(path)}: the file records x and y resolutions {vals[0]:g} and "
            f"{vals[-1]:g} dpi; non-square pixels are not supported."
        )
    return float(vals[0])


def as_grey(image: np.ndarray, name: str = "image") -> np.ndarray:
    """Return a 2-D grey view/copy of ``image`` (uint8, uint16 or float32), validating it."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        if img.dtype not in (np.uint8, np.uint16, np.float32):
            img = img.astype(np.float32)
        code = cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        img = cv2.cvtColor(img, code)
    elif img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim != 2:
        raise ValueError(
            f"{name}: expected a 2-D grey or 3-channel colour image, got shape {img.shape}."
        )
    if img.size == 0:
        raise ValueError(f"{name}: the image is empty (shape {img.shape}).")
    if img.dtype == np.bool_ or not (
        np.issubdtype(img.dtype, np.integer) or np.issubdtype(img.dtype, np.floating)
    ):
        raise ValueError(f"{name}: expected integer or float pixels, got dtype {img.dtype}.")
    if img.dtype not in (np.uint8, np.uint16, np.float32):
        img = img.astype(np.float32)
    if img.dtype == np.float32 and not np.all(np.isfinite(img)):
        raise ValueError(f"{name}: the image contains NaN or infinite pixels.")
    return np.ascontiguousarray(img)


# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------
def detect_disks(
    image: np.ndarray,
    dpi: float = config.DEFAULT_DPI,
    diameter_mm: float | None = None,
    *,
    polarity: str = "auto",
    tile_px: int = config.TILE_CORE_PX,
    first_pass: bool = False,
) -> pd.DataFrame:
    """Detect disks in a scan.

    Parameters
    ----------
    image : ndarray, shape (rows, columns) or (rows, columns, 3|4)
        The scan, any integer or float dtype; colour is converted to grey.
    dpi : float, optional
        Scan resolution in dots per inch (mm = px · 25.4 / dpi).
    diameter_mm : float, optional
        Nominal disk diameter (mm). Estimated from the image when omitted
        (see :func:`estimate_diameter`).
    polarity : {"auto", "bright", "dark"}, optional
        Whether disks are brighter or darker than the background; ``"auto"``
        measures it.
    tile_px : int, optional
        Side of the tile cores of the first pass (px); bounds its memory.
    first_pass : bool, optional
        Also return the Hough circles matched to each disk, as columns
        ``x0_px, y0_px, r0_px`` (for benchmarking the refinement).

    Returns
    -------
    pandas.DataFrame
        One row per disk, sorted by y then x: ``x_px, y_px, r_px`` (px),
        ``x_mm, y_mm, d_mm`` (mm), ``score`` (quality in [0, 1]: fraction of
        the rim seen, fit residual and edge contrast), ``edge`` (bool: the
        disk is cut by the image border or within ``EDGE_MARGIN_PX`` of it).
        ``df.attrs["params"]`` holds the resolved :class:`DetectorParams` as a
        dict, ``df.attrs["rejected"]`` the number of first-pass circles
        rejected by the clean-up.

    Raises
    ------
    ValueError
        On an empty or mis-shaped image, a dpi or diameter out of range, an
        image too small for one disk, or a featureless image whose diameter
        cannot be estimated.
    """
    img = as_grey(image)
    dpi = check_dpi(dpi)
    if polarity not in ("auto", "bright", "dark"):
        raise ValueError(f"polarity must be 'auto', 'bright' or 'dark', got {polarity!r}.")
    if not (isinstance(tile_px, (int, np.integer)) and tile_px >= 256):
        raise ValueError(f"tile_px must be an integer ≥ 256 px, got {tile_px!r}.")
    px_per_mm = px_per_mm_at(dpi)
    if min(img.shape) < config.MIN_IMAGE_SIDE_PX:
        raise ValueError(
            f"image of {img.shape[1]} x {img.shape[0]} px is too small; each side must be "
            f"≥ {config.MIN_IMAGE_SIDE_PX} px."
        )
    if diameter_mm is None:
        diameter_mm = estimate_diameter(img, dpi)
        source = "estimated"
    else:
        diameter_mm = _check_diameter(diameter_mm, dpi)
        source = "given"
    radius = 0.5 * diameter_mm * px_per_mm
    if min(img.shape) < 1.2 * radius:
        raise ValueError(
            f"image of {img.shape[1]} x {img.shape[0]} px is smaller than one disk "
            f"({2 * radius:.0f} px for {diameter_mm} mm at {dpi:g} dpi)."
        )

    circles, hp, small = _hough_tiled(img, radius, int(tile_px))
    sign = _polarity_sign(img, circles, polarity)
    params = DetectorParams(
        dpi=dpi,
        diameter_mm=float(diameter_mm),
        diameter_source=source,
        radius_px=float(radius),
        polarity="bright" if sign > 0 else "dark",
        n_rays=config.N_RAYS,
        tile_core_px=int(tile_px),
        **hp,
    )
    df, n_rejected = _refine_and_clean(img, small, sign, circles, radius, first_pass)
    df["x_mm"] = df["x_px"] / px_per_mm
    df["y_mm"] = df["y_px"] / px_per_mm
    df["d_mm"] = 2.0 * df["r_px"] / px_per_mm
    df = df[list(DETECTION_COLUMNS) + (["x0_px", "y0_px", "r0_px"] if first_pass else [])]
    df.attrs["params"] = params.__dict__.copy()
    df.attrs["rejected"] = int(n_rejected)
    return df


def locate_file(
    path: str | os.PathLike,
    dpi: float | None = None,
    diameter_mm: float | None = None,
    **kwargs,
) -> pd.DataFrame:
    """Read a scan file (see :func:`read_scan`) and detect its disks (see :func:`detect_disks`).

    ``dpi=None`` takes the resolution from the file's header (:func:`file_dpi`),
    else :data:`imaging.config.DEFAULT_DPI`.
    """
    image = read_scan(path)
    if dpi is None:
        dpi = file_dpi(path) or config.DEFAULT_DPI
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
    if r_guess is None or not (0.4 * lo_mm * px_per_mm <= r_guess <= 0.6 * hi_mm * px_per_mm):
        raise ValueError(fail)
    circles, _, _ = _hough_tiled(crop, r_guess, config.TILE_CORE_PX)
    if len(circles) >= 3:
        sign = _polarity_sign(crop, circles, "auto")
        res = _refine_two_pass(crop, sign, circles, r_guess)
        good = res[:, 8] == OK
        good &= res[:, 3] >= 2 * config.MIN_RAYS_FRACTION * config.N_RAYS
        if good.sum() >= 3:
            d_mm = float(2.0 * np.median(res[good, 2]) / px_per_mm)
            if lo_mm <= d_mm <= hi_mm:
                return d_mm
    raise ValueError(fail)


def _distance_transform_radius(crop: np.ndarray) -> float | None:
    """Typical disk radius (px) from the distance transform of the thresholded crop."""
    u8 = cv2.GaussianBlur(_stretch_u8(crop), (0, 0), 1.0)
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
# validation helpers
# ---------------------------------------------------------------------------
def _check_diameter(diameter_mm, dpi: float) -> float:
    lo, hi = config.DIAMETER_RANGE_MM
    try:
        value = float(diameter_mm)
    except (TypeError, ValueError):
        raise ValueError(f"diameter_mm must be a length in mm, got {diameter_mm!r}.") from None
    if not (np.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"diameter_mm must lie in [{lo:g}, {hi:g}] mm, got {diameter_mm!r}.")
    d_px = value * dpi / MM_PER_INCH
    if d_px < config.MIN_DIAMETER_PX:
        raise ValueError(
            f"{value:g} mm at {dpi:g} dpi is {d_px:.1f} px across; the detector needs disks of "
            f"≥ {config.MIN_DIAMETER_PX:g} px (raise the dpi)."
        )
    return value


# ---------------------------------------------------------------------------
# first pass
# ---------------------------------------------------------------------------
def _range(img: np.ndarray) -> float:
    """Robust grey-level range of an image: its 1st-99th percentile spread (subsampled)."""
    sample = img[:: max(1, img.shape[0] // 512), :: max(1, img.shape[1] // 512)]
    lo, hi = np.percentile(sample, config.STRETCH_PERCENTILES)
    return float(hi - lo)


def _stretch_u8(tile: np.ndarray) -> np.ndarray:
    """Map the tile's 1st-99th percentile to 0-255 (uint8; saturating)."""
    sample = tile[:: max(1, tile.shape[0] // 256), :: max(1, tile.shape[1] // 256)]
    lo, hi = np.percentile(sample, config.STRETCH_PERCENTILES)
    if hi - lo < 1e-6:
        return np.zeros(tile.shape, np.uint8)
    scale = 255.0 / (hi - lo)
    if tile.dtype == np.uint8:  # a lookup table is exact and fast
        lut = np.clip(np.rint((np.arange(256) - lo) * scale), 0, 255).astype(np.uint8)
        return cv2.LUT(tile, lut)
    return cv2.convertScaleAbs(tile, alpha=scale, beta=-lo * scale)


def _hough_tiled(img, radius, tile):
    """First-pass circles over all tiles: (circles (N, 3) in full-resolution px, params, small).

    The scan is downscaled once to an expected radius of
    ``HOUGH_TARGET_RADIUS_PX`` (``small``, also returned for the fill-in
    step). Each tile of it (core ``tile`` full-resolution px plus an overlap
    of ``TILE_OVERLAP_D`` d) is contrast stretched, blurred and passed to
    ``cv2.HoughCircles`` (HOUGH_GRADIENT); only circles whose centre lies in
    the tile's core are kept, so every disk is reported by one tile.
    """
    rows, cols = img.shape
    scale = min(1.0, config.HOUGH_TARGET_RADIUS_PX / radius)
    small = img
    if scale < 1.0:
        size = (max(1, round(cols * scale)), max(1, round(rows * scale)))
        small = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
    sy, sx = rows / small.shape[0], cols / small.shape[1]
    r_h = radius / sx
    min_r = int(np.floor(config.HOUGH_MIN_RADIUS_R * r_h))
    max_r = int(np.ceil(config.HOUGH_MAX_RADIUS_R * r_h))
    min_dist = config.HOUGH_MIN_DIST_D * 2.0 * r_h
    param2 = config.HOUGH_VOTES_FRACTION * 2.0 * np.pi * max(min_r, 1)
    margin = int(np.ceil(config.TILE_OVERLAP_D * 2.0 * r_h))
    t = max(1, round(tile / sx))
    h, w = small.shape
    found = []
    for i0 in range(0, h, t):
        for j0 in range(0, w, t):
            i1, j1 = min(h, i0 + t), min(w, j0 + t)
            a0, b0 = max(0, i0 - margin), max(0, j0 - margin)
            sub = _stretch_u8(small[a0 : min(h, i1 + margin), b0 : min(w, j1 + margin)])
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
    if polarity == "bright":
        return 1.0
    if polarity == "dark":
        return -1.0
    if len(circles) == 0:
        return 1.0
    rng = np.random.default_rng(0)
    pick = circles[rng.permutation(len(circles))[:200]]
    th = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    diffs = []
    rows, cols = img.shape
    for x, y, r in pick:
        xi = x + 0.5 * r * np.cos(th)
        yi = y + 0.5 * r * np.sin(th)
        xo = x + 1.08 * r * np.cos(th)
        yo = y + 1.08 * r * np.sin(th)
        ok = (xo >= 0) & (xo <= cols - 1) & (yo >= 0) & (yo <= rows - 1)
        if ok.sum() < 8:
            continue
        vin = img[np.rint(yi[ok]).astype(int), np.rint(xi[ok]).astype(int)].astype(float)
        vout = img[np.rint(yo[ok]).astype(int), np.rint(xo[ok]).astype(int)].astype(float)
        diffs.append(np.median(vin) - np.median(vout))
    if not diffs:
        return 1.0
    return 1.0 if np.median(diffs) >= 0 else -1.0


# ---------------------------------------------------------------------------
# refinement and clean-up
# ---------------------------------------------------------------------------
def _refine(img, sign, circles, band, n_rays, step=config.RAY_STEP_PX):
    """Run the refinement kernel over all circles, split across threads (the kernel is nogil)."""
    c = np.ascontiguousarray(circles, dtype=np.float64)
    band = np.ascontiguousarray(band, dtype=np.float64)
    n = len(c)
    n_chunks = max(1, min(_N_THREADS, n // 64))
    bounds = np.linspace(0, n, n_chunks + 1).astype(int)
    if n_chunks == 1:
        return _refine_chunk(img, sign, c, band, n_rays, step)
    with ThreadPoolExecutor(n_chunks) as pool:
        parts = pool.map(
            lambda k: _refine_chunk(
                img,
                sign,
                c[bounds[k] : bounds[k + 1]],
                band[bounds[k] : bounds[k + 1]],
                n_rays,
                step,
            ),
            range(n_chunks),
        )
        return np.concatenate(list(parts))


def _refine_chunk(img, sign, c, band, n_rays, step):
    return refine_circles(
        img,
        float(sign),
        c[:, 0].copy(),
        c[:, 1].copy(),
        c[:, 2].copy(),
        band,
        int(n_rays),
        float(step),
        max(1, round(config.PROFILE_BOX_PX / step)),
        config.OUTSIDE_CHECK_PX,
        config.OUTSIDE_DARK_FRACTION,
        config.EDGE_MIN_CONTRAST_FRACTION,
        config.MAD_CUT,
        config.MAD_FLOOR_PX,
        config.FIT_ITERATIONS,
        config.GAUSS_NEWTON_STEPS,
        int(np.ceil(config.MIN_RAYS_FRACTION * n_rays)),
    )


def _refine_two_pass(img, sign, circles, radius):
    """Coarse pass (few rays, wide band) then fine pass (many rays, narrow band)."""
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
    fine = _refine(img, sign, start, band, config.N_RAYS)
    return _outer_edge(img, sign, fine, radius)


def _outer_edge(img, sign, res, radius):
    """Move each refined radius from the face edge to the outer edge of the chamfer ring.

    :func:`imaging._refine_kernel.measure_rims` fits the ring per disk; disks
    without enough clean rays take the median offset of the others (the
    chamfer is machined alike on all cylinders).
    """
    ok = res[:, 8] == OK
    if not ok.any():
        return res
    w_max = max(config.RIM_MAX_WIDTH_MIN_PX, config.RIM_MAX_WIDTH_R * float(np.median(radius)))

    def run(sel, sg_lo, sg_hi):
        return measure_rims(
            img,
            float(sign),
            res[sel, 0].copy(),
            res[sel, 1].copy(),
            res[sel, 2].copy(),
            res[sel, 6].copy(),
            ok[sel].copy(),
            config.RIM_RAYS,
            config.RIM_STEP_PX,
            config.RIM_INSIDE_PX,
            w_max,
            config.RIM_TAIL_PX,
            config.RIM_TAIL_FRACTION,
            config.OUTSIDE_DARK_FRACTION,
            config.RIM_MIN_RAYS,
            sg_lo,
            sg_hi,
            config.RIM_ITERATIONS,
            config.RIM_MIN_STEP_FRACTION,
            config.RIM_MIN_WIDTH_SIGMA,
            PHI_TABLE,
        )

    # 1. the scan's blur σ: free fits on a sample of disks (for w ≲ σ a free
    #    σ trades off against w, so the per-disk fits below keep σ fixed)
    idx = np.flatnonzero(ok)
    sample = idx[:: max(1, len(idx) // config.RIM_BLUR_SAMPLE)]
    free = run(sample, *config.RIM_SIGMA_RANGE_PX)
    good = free[:, 4] == 0
    if not good.any():
        return res
    sigma = float(np.median(free[good, 2]))
    # 2. every disk with that σ
    rim = _run_chunks(lambda sl: run(sl, sigma, sigma), len(res))
    fitted = ok & (rim[:, 4] == 0)
    offset = rim[:, 0] + rim[:, 1]
    fallback = float(np.median(offset[fitted])) if fitted.any() else 0.0
    res = res.copy()
    res[ok, 2] += np.where(fitted[ok], offset[ok], fallback)
    return res


def _run_chunks(fn, n):
    """Concatenate fn(slice) over up to _N_THREADS chunks of range(n), run in threads."""
    n_chunks = max(1, min(_N_THREADS, n // 64))
    bounds = np.linspace(0, n, n_chunks + 1).astype(int)
    slices = [slice(bounds[k], bounds[k + 1]) for k in range(n_chunks)]
    if n_chunks == 1:
        return fn(slices[0])
    with ThreadPoolExecutor(n_chunks) as pool:
        return np.concatenate(list(pool.map(fn, slices)))


def _refine_and_clean(img, small, sign, circles, radius, keep_first_pass):
    """Refine, score, reject, fill in missed disks, dedupe, flag edges; (DataFrame, n rejected)."""
    n0 = len(circles)
    floor = config.MIN_CONTRAST_FRACTION * _range(img)
    res, score, good = _refine_and_score(img, sign, circles, radius, floor, None)
    first = circles
    # disks the first pass missed: bright regions no accepted circle covers
    med_contrast = float(np.median(res[good, 6] - res[good, 7])) if good.any() else None
    extra = _uncovered_blobs(img.shape, small, sign, res[good, :3], radius)
    if len(extra):
        res2, score2, good2 = _refine_and_score(img, sign, extra, radius, floor, med_contrast)
        res = np.concatenate([res, res2])
        score = np.concatenate([score, score2])
        good = np.concatenate([good, good2])
        first = np.concatenate([circles, extra])
        n0 += len(extra)
    x, y, r = res[:, 0], res[:, 1], res[:, 2]
    idx = np.flatnonzero(good)
    # duplicates: keep the best score of every group closer than DUPLICATE_DIST_R r
    if len(idx) > 1:
        order = idx[np.argsort(-score[idx], kind="stable")]
        pts = np.column_stack([x[order], y[order]])
        pairs = cKDTree(pts).query_pairs(config.DUPLICATE_DIST_R * radius, output_type="ndarray")
        alive = np.ones(len(order), dtype=bool)
        drop_later_of_pairs(pairs, alive)
        idx = order[alive]
    rows, cols = img.shape
    m = config.EDGE_MARGIN_PX
    xi, yi, ri = x[idx], y[idx], r[idx]
    edge = (
        (xi - ri < m - 0.5)
        | (yi - ri < m - 0.5)
        | (xi + ri > cols - 0.5 - m)
        | (yi + ri > rows - 0.5 - m)
    )
    df = pd.DataFrame({"x_px": xi, "y_px": yi, "r_px": ri, "score": score[idx], "edge": edge})
    for c in ("x_mm", "y_mm", "d_mm"):
        df[c] = 0.0
    if keep_first_pass:
        df["x0_px"], df["y0_px"], df["r0_px"] = first[idx, 0], first[idx, 1], first[idx, 2]
    df = df.sort_values(["y_px", "x_px"], ignore_index=True)
    return df, n0 - len(df)


def _refine_and_score(img, sign, circles, radius, contrast_floor, med_contrast):
    """Refine circles; return (kernel output, score in [0, 1], accepted mask)."""
    if len(circles) == 0:
        return np.zeros((0, 9)), np.zeros(0), np.zeros(0, dtype=bool)
    res = _refine_two_pass(img, sign, circles, radius)
    ok = res[:, 8] == OK
    x, y, r = res[:, 0], res[:, 1], res[:, 2]
    rms = res[:, 5]
    contrast = res[:, 6] - res[:, 7]
    if med_contrast is None:
        med_contrast = float(np.median(contrast[ok])) if ok.any() else 1.0
    score = (
        np.minimum(res[:, 3] / config.N_RAYS / config.SCORE_RAYS_FULL, 1.0)
        * np.exp(-((rms / config.SCORE_RMS_PX) ** 2))
        * np.clip(contrast / max(med_contrast, 1e-9), 0.0, 1.0)
    )
    lo, hi = config.RADIUS_WINDOW_R
    shift = np.hypot(x - circles[:, 0], y - circles[:, 1])
    good = ok & (r >= lo * radius) & (r <= hi * radius) & (shift <= config.MAX_SHIFT_R * radius)
    good &= (score >= config.MIN_SCORE) & (contrast >= contrast_floor)
    return res, score, good


def _uncovered_blobs(shape, small, sign, accepted, radius):
    """Centres (N, 3) of disk-sized bright regions that no accepted circle covers.

    On the Hough-scale image ``small`` (thresholded with Otsu), the accepted
    circles (grown by 2 px) are erased; every remaining connected region of
    ``FILL_IN_AREA`` x πr² is a candidate at its centroid (moved out to the
    chord when the region touches the border: a cut disk): a disk the Hough
    pass missed (1 disk in ~3 000 in bench_detect.py before this step).
    """
    u8 = _stretch_u8(small)
    if sign < 0:
        u8 = 255 - u8
    _, fg = cv2.threshold(
        cv2.GaussianBlur(u8, (0, 0), 1.0), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU
    )
    sy = shape[0] / small.shape[0]
    sx = shape[1] / small.shape[1]
    for x, y, r in accepted:
        c = (round(((x + 0.5) / sx - 0.5) * 16), round(((y + 0.5) / sy - 0.5) * 16))
        cv2.circle(fg, c, round((r / sx + 2.0) * 16), 0, -1, cv2.LINE_8, 4)
    fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, _, stats, cent = cv2.connectedComponentsWithStats(fg, connectivity=8)
    area_disk = np.pi * (radius / sx) ** 2
    lo, hi = config.FILL_IN_AREA
    keep = [
        k for k in range(1, n) if lo * area_disk <= stats[k, cv2.CC_STAT_AREA] <= hi * area_disk
    ]
    if not keep:
        return np.zeros((0, 3))
    c = cent[keep].copy()
    # a region touching the border is the visible part of a cut disk: for a
    # half disk the centroid lies 4r/3π inside the chord; start from the chord
    h, w = fg.shape
    r_h = radius / sx
    for n_k, k in enumerate(keep):
        x0, y0 = stats[k, cv2.CC_STAT_LEFT], stats[k, cv2.CC_STAT_TOP]
        x1 = x0 + stats[k, cv2.CC_STAT_WIDTH]
        y1 = y0 + stats[k, cv2.CC_STAT_HEIGHT]
        shift = 4.0 * r_h / (3.0 * np.pi)
        if x0 == 0:
            c[n_k, 0] -= shift
        elif x1 == w:
            c[n_k, 0] += shift
        if y0 == 0:
            c[n_k, 1] -= shift
        elif y1 == h:
            c[n_k, 1] += shift
    return np.column_stack(
        [(c[:, 0] + 0.5) * sx - 0.5, (c[:, 1] + 0.5) * sy - 0.5, np.full(len(keep), radius)]
    )
