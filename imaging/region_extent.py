"""The measuring region from the packing's own extent, for any container (spec §5, ours).

The rectangle of :func:`compare.regions.default_scan_region` assumes a
rectangular box filled edge to edge. A hopper, a funnel, a tilted box or a
photo with a black frame has another outline, and there the rectangle either
does not exist (no ρ) or takes in empty space (ρ biased low). The region the
disks fill is measured instead:

1. the detected disks are drawn, filled, on a grid of ``EXTENT_GRID_PX_PER_D``
   cells per diameter;
2. closed with a disk of ``EXTENT_CLOSE_D`` diameters, so that the gaps
   between touching disks and small voids belong to the packing, and holes
   enclosed by disks are filled; the largest connected part is the packing;
3. everything closer than ``REGION_MARGIN_D`` (3 d, spec §5) to its outline
   or to the image border is removed (a Euclidean distance transform);
4. the outline of what remains (its largest part) is simplified to a polygon
   within ``EXTENT_SIMPLIFY_D`` diameters (Douglas-Peucker).

:func:`choose_default_region` keeps the rectangle whenever it lies inside the
packing (≥ 3 d − ``REGION_BORDER_SLACK_D`` from its outline), so boxes keep
their rectangle as before; otherwise the polygon is used.
"""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd

from compare import config as ccfg
from imaging import config

__all__ = ["choose_default_region", "packing_extent_polygon", "points_in_polygon"]


def points_in_polygon(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Whether each point (N, 2) lies inside the polygon (M, 2) (even-odd rule), bool (N,)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    v = np.asarray(vertices, dtype=float)
    x, y = p[:, 0:1], p[:, 1:2]
    ax, ay = v[:, 0][None, :], v[:, 1][None, :]
    bx, by = np.roll(v[:, 0], -1)[None, :], np.roll(v[:, 1], -1)[None, :]
    crosses = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = ax + (y - ay) * (bx - ax) / (by - ay)
    return np.count_nonzero(crosses & (x < xc), axis=1) % 2 == 1


def _packing_mask(disks: pd.DataFrame, shape: tuple[int, int], d_px: float):
    """Filled packing on the coarse grid: (mask uint8, cells per px)."""
    f = config.EXTENT_GRID_PX_PER_D / d_px
    rows, cols = max(1, round(shape[0] * f)), max(1, round(shape[1] * f))
    mask = np.zeros((rows, cols), np.uint8)
    for x, y, r in disks[["x_px", "y_px", "r_px"]].itertuples(index=False):
        cv2.circle(mask, (round((x + 0.5) * f - 0.5), round((y + 0.5) * f - 0.5)),
                   max(1, round(r * f)), 1, -1)
    k = max(3, 2 * round(0.5 * config.EXTENT_CLOSE_D * d_px * f) + 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    pad = k
    big = cv2.copyMakeBorder(mask, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    big = cv2.morphologyEx(big, cv2.MORPH_CLOSE, kernel)
    mask = big[pad:-pad, pad:-pad].copy()
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return np.zeros_like(mask), f
    main = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    mask = (labels == main).astype(np.uint8)
    # fill holes: what the outside (flood from the border) does not reach
    flood = cv2.copyMakeBorder(1 - mask, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=1)
    ff = np.zeros((flood.shape[0] + 2, flood.shape[1] + 2), np.uint8)
    cv2.floodFill(flood, ff, (0, 0), 2)
    mask[flood[1:-1, 1:-1] == 1] = 1
    return mask, f


def _inner(mask: np.ndarray, margin_cells: float) -> np.ndarray:
    """Cells at least ``margin_cells`` from the mask's outline and from the grid border."""
    padded = cv2.copyMakeBorder(mask, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    return (dist >= margin_cells).astype(np.uint8)


def packing_extent_polygon(
    disks: pd.DataFrame, shape: tuple[int, int], d_px: float
) -> np.ndarray | None:
    """The region the disks fill, 3 d inside its outline and the border, as a polygon (px).

    Parameters
    ----------
    disks : pandas.DataFrame
        Detection table (``x_px, y_px, r_px``, px), all disks.
    shape : (int, int)
        Image (rows, columns), px.
    d_px : float
        Nominal disk diameter (px).

    Returns
    -------
    ndarray, shape (M, 2) or None
        Vertices (x, y) in px, or None when fewer than 3 disks were found or
        nothing is left 3 d inside the packing.
    """
    if len(disks) < 3 or not (np.isfinite(d_px) and d_px > 0):
        return None
    mask, f = _packing_mask(disks, shape, d_px)
    inner = _inner(mask, ccfg.REGION_MARGIN_D * d_px * f)
    contours, _ = cv2.findContours(inner, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    c = max(contours, key=cv2.contourArea)
    if cv2.contourArea(c) <= 0:
        return None
    poly = cv2.approxPolyDP(c, config.EXTENT_SIMPLIFY_D * d_px * f, True)[:, 0, :]
    if len(poly) < 3:
        return None
    return (poly.astype(float) + 0.5) / f - 0.5


def choose_default_region(
    disks: pd.DataFrame, shape: tuple[int, int], d_px: float, rect_px
) -> tuple[str, object]:
    """``("rectangle", rect_px)`` if the rectangle lies inside the packing, else the polygon.

    Parameters
    ----------
    disks, shape, d_px
        As for :func:`packing_extent_polygon`.
    rect_px : (x0, x1, y0, y1) or None
        The default rectangle (px) of :func:`compare.regions.default_scan_region`.

    Returns
    -------
    (kind, region)
        ``("rectangle", (x0, x1, y0, y1))``, ``("polygon", vertices (M, 2))``
        or ``("none", None)``.
    """
    if len(disks) < 3:
        return ("rectangle", rect_px) if rect_px is not None else ("none", None)
    mask, f = _packing_mask(disks, shape, d_px)
    if rect_px is not None:
        slack = (ccfg.REGION_MARGIN_D - ccfg.REGION_BORDER_SLACK_D) * d_px * f
        ok = _inner(mask, slack)
        x0, x1, y0, y1 = ((np.asarray(rect_px) + 0.5) * f - 0.5)
        i0, i1 = max(0, int(np.floor(y0))), min(ok.shape[0], int(np.ceil(y1)) + 1)
        j0, j1 = max(0, int(np.floor(x0))), min(ok.shape[1], int(np.ceil(x1)) + 1)
        inside = ok[i0:i1, j0:j1]
        if inside.size and inside.mean() >= config.EXTENT_RECT_INSIDE_FRACTION:
            return ("rectangle", rect_px)
    poly = packing_extent_polygon(disks, shape, d_px)
    if poly is None:
        return ("rectangle", rect_px) if rect_px is not None else ("none", None)
    return ("polygon", poly)
