"""Whether a refined candidate is a disk: thresholds that follow the image (spec §9.1 step 6).

No absolute pixel constant decides whether a disk exists. Every threshold is
relative either to the expected disk size (the given or estimated diameter)
or to what this image shows: the population of its own candidates' fit
residuals and edge contrasts, and its grey-level range.

- **Fit residual.** The score's residual factor is ``exp(-(rms / τ)²)`` with
  τ = ``RMS_SCALE_FACTOR`` x the median rms of this image's candidates that
  look like disks (status OK, radius in the window), at least
  ``RMS_FLOOR_R`` x r and at most ``RMS_MAX_R`` x r. A sharp synthetic scan
  fits its edges to ~0.15 px and a camera photo to ~1 px (notes/detection.md):
  the same rule keeps the typical disk of either at a factor ~0.9 and sinks a
  candidate whose edge fits several times worse than its peers.
- **Contrast.** Relative to the median contrast of the same population, and
  at least ``MIN_CONTRAST_FRACTION`` of the image's 1st-99th percentile range.
- **Size.** The refined radius must lie within ``RADIUS_WINDOW_R`` of the
  nearest given size class (one size, a list of classes) or of the given
  range, and the centre may move at most ``MAX_SHIFT_R`` x r.
"""

from __future__ import annotations

import numpy as np

from imaging import config
from imaging._refine_kernel import OK
from imaging.sizes import DiskSizes

__all__ = ["Reference", "expected_radius", "population_reference", "score_candidates"]


class Reference:
    """What this image's plausible candidates look like: typical fit rms and contrast.

    Attributes
    ----------
    rms_scale_px : float
        τ of the score's residual factor (px), per the module docstring.
    contrast : float
        Median face-minus-background contrast of the population (grey levels,
        in units of ``sign * image``).
    """

    def __init__(self, rms_scale_px: float, contrast: float):
        self.rms_scale_px = float(rms_scale_px)
        self.contrast = float(contrast)


def expected_radius(r0: np.ndarray, sizes: DiskSizes) -> np.ndarray:
    """Expected radius (px) of each first-pass circle of radius ``r0`` (px, shape (N,)).

    One size: that radius. Size classes: the class nearest to ``r0``. A
    range: ``r0`` clipped to it.
    """
    r0 = np.asarray(r0, dtype=float)
    if sizes.kind == "classes":
        c = 0.5 * np.asarray(sizes.diameters_px)
        return c[sizes.class_of(np.maximum(r0, 1e-9))]
    return np.clip(r0, sizes.r_lo, sizes.r_hi)


def _in_window(r: np.ndarray, sizes: DiskSizes) -> np.ndarray:
    lo, hi = config.RADIUS_WINDOW_R
    if sizes.kind == "classes":
        c = 0.5 * np.asarray(sizes.diameters_px)
        near = c[sizes.class_of(np.maximum(r, 1e-9))]
        return (r >= lo * near) & (r <= hi * near)
    return (r >= lo * sizes.r_lo) & (r <= hi * sizes.r_hi)


def population_reference(res: np.ndarray, sizes: DiskSizes) -> Reference:
    """The :class:`Reference` of one image from its refined first-pass candidates.

    Parameters
    ----------
    res : ndarray, shape (N, 10)
        Output of :func:`imaging._refine_kernel.refine_circles` (after the
        outer-edge step): x, y, r, rays kept, rays valid, rms (px), face and
        background levels, status.
    sizes : DiskSizes
        The expected sizes.
    """
    plausible = (res[:, 8] == OK) & _in_window(res[:, 2], sizes) if len(res) else np.zeros(0, bool)
    r_nom = 0.5 * sizes.nominal_px
    floor = config.RMS_FLOOR_R * r_nom
    med_rms = float(np.median(res[plausible, 5])) if plausible.any() else floor
    tau = config.RMS_SCALE_FACTOR * min(max(med_rms, floor), config.RMS_MAX_R * r_nom)
    contrast = res[plausible, 6] - res[plausible, 7]
    return Reference(tau, float(np.median(contrast)) if contrast.size else 1.0)


def score_candidates(
    res: np.ndarray,
    circles: np.ndarray,
    r_exp: np.ndarray,
    sizes: DiskSizes,
    ref: Reference,
    contrast_floor: float,
    *,
    judge_contrast: bool = True,
    r_steep: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Quality score in [0, 1] and acceptance of refined candidates.

    Parameters
    ----------
    res : ndarray, shape (N, 10)
        Refined candidates (see :func:`population_reference`).
    circles : ndarray, shape (N, 3)
        Their first-pass circles (x, y, r in px).
    r_exp : ndarray, shape (N,)
        Their expected radii (px, :func:`expected_radius`).
    sizes : DiskSizes
        The expected sizes.
    ref : Reference
        This image's population reference.
    contrast_floor : float
        Smallest accepted contrast (grey levels): ``MIN_CONTRAST_FRACTION`` x
        the image's 1st-99th percentile range.
    judge_contrast : bool, optional
        False for the second pass (:func:`imaging.missed_disks.material_candidates`):
        a candidate found where the image shows disk material is accepted on
        its geometry (rays seen and fit residual, ``MIN_SCORE``) and the floor
        alone, so a dark or low-contrast disk is kept; its reported score
        still includes the contrast factor, which lists it as doubtful.
    r_steep : ndarray, shape (N,), optional
        Their radii at the steepest edge (px). A candidate's radius is in the
        window when either it or this one is: the rim fits can miss the
        silhouette by several px where the contacts later set the radii (a
        2.5 px blur at 300 dpi put them 0.11 r out, and the radius window
        rejected 67 disks of a crystal that the second pass had found), and
        the steepest edge lies inside it by at most the rim's width.

    Returns
    -------
    score : ndarray, shape (N,)
        min(1, f / SCORE_RAYS_FULL) · exp(−(rms/τ)²) · min(1, contrast /
        median contrast), f the accepted-ray fraction.
    good : ndarray of bool, shape (N,)
        Accepted: fitted, radius (or ``r_steep``) in the window, centre shift ≤ MAX_SHIFT_R r,
        score ≥ MIN_SCORE and contrast ≥ ``contrast_floor``.
    """
    if len(res) == 0:
        return np.zeros(0), np.zeros(0, dtype=bool)
    ok = res[:, 8] == OK
    x, y, r = res[:, 0], res[:, 1], res[:, 2]
    contrast = res[:, 6] - res[:, 7]
    geometry = np.minimum(res[:, 3] / config.N_RAYS / config.SCORE_RAYS_FULL, 1.0) * np.exp(
        -((res[:, 5] / ref.rms_scale_px) ** 2)
    )
    score = geometry * np.clip(contrast / max(ref.contrast, 1e-9), 0.0, 1.0)
    shift = np.hypot(x - circles[:, 0], y - circles[:, 1])
    window = _in_window(r, sizes)
    if r_steep is not None:
        window |= _in_window(np.asarray(r_steep, dtype=float), sizes)
    good = ok & window & (shift <= config.MAX_SHIFT_R * r_exp)
    judged = score if judge_contrast else geometry
    good &= (judged >= config.MIN_SCORE) & (contrast >= contrast_floor)
    return score, good
