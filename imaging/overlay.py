"""Overlay image: the scan with the detected circles drawn, for a person to check (spec §8)."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
import pandas as pd

from imaging import config

__all__ = ["draw_overlay"]

# BGR colours (OpenCV order)
_INTERIOR = (60, 220, 60)  # green: disks used
_EDGE = (0, 140, 255)  # orange: disks cut by / too close to the border
_REGION = (255, 255, 0)  # cyan: measuring region
_DOUBTFUL = (40, 40, 255)  # red: low-score disks and uncovered holes, for a person to check
_DASHES = 12  # dashes per doubtful circle
_TEXT_BG = (0, 0, 0)
_SHIFT = 4  # sub-pixel drawing: coordinates in 1/16 px


def draw_overlay(
    image: np.ndarray,
    disks: pd.DataFrame,
    region_px: Sequence[float] | None = None,
    caption: str = "",
    max_side: int = config.OVERLAY_MAX_SIDE_PX,
    doubtful: Sequence[tuple[float, float, float]] = (),
) -> np.ndarray:
    """Return a BGR uint8 image: the scan (grey) with circles, centres, region and caption.

    Parameters
    ----------
    image : ndarray, shape (rows, columns)
        Grey scan (uint8, uint16 or float).
    disks : pandas.DataFrame
        Detection table (``x_px, y_px, r_px, edge``).
    region_px : (x0, x1, y0, y1) or array (M, 2), optional
        Measuring region in px: a rectangle, or a polygon's vertices.
    caption : str, optional
        Text (one or more lines) drawn in the top-left corner.
    max_side : int, optional
        The overlay is downscaled so that its longer side is at most this (px).
    doubtful : sequence of (x, y, r), optional
        Circles (px) a person should check: low-score disks and uncovered
        disk-sized holes, drawn in red, dashed.

    Returns
    -------
    ndarray, shape (rows', columns', 3), uint8
        Green circles: disks; orange: ``edge`` disks; red dashed: doubtful
        disks and holes; cyan: measuring region.
    """
    grey = image
    if grey.dtype != np.uint8:
        lo, hi = np.percentile(
            grey[:: max(1, grey.shape[0] // 512), :: max(1, grey.shape[1] // 512)], (0.5, 99.5)
        )
        scale = 255.0 / max(hi - lo, 1e-9)
        grey = cv2.convertScaleAbs(grey, alpha=scale, beta=-lo * scale)
    rows, cols = grey.shape
    f = min(1.0, max_side / max(rows, cols))
    if f < 1.0:
        grey = cv2.resize(grey, (round(cols * f), round(rows * f)), interpolation=cv2.INTER_AREA)
    # dim the scan a little so the coloured marks stand out
    out = cv2.cvtColor((grey.astype(np.uint16) * 3 // 4).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    r_med = float(np.median(disks["r_px"])) * f if len(disks) else 10.0
    thick = max(1, round(r_med / 20.0))

    def pt(x, y):
        # pixel-centre convention: px coordinate x maps to (x + 0.5) f - 0.5
        return (
            round(((x + 0.5) * f - 0.5) * (1 << _SHIFT)),
            round(((y + 0.5) * f - 0.5) * (1 << _SHIFT)),
        )

    for x, y, r, edge in disks[["x_px", "y_px", "r_px", "edge"]].itertuples(index=False):
        colour = _EDGE if edge else _INTERIOR
        cv2.circle(out, pt(x, y), round(r * f * (1 << _SHIFT)), colour, thick, cv2.LINE_AA, _SHIFT)
        cv2.circle(out, pt(x, y), max(1, thick) << _SHIFT, colour, -1, cv2.LINE_AA, _SHIFT)
    for x, y, r in doubtful:
        _dashed_circle(out, pt(x, y), (r + 2 * thick / f) * f, _DOUBTFUL, thick)
    if region_px is not None and np.ndim(region_px) == 2:  # a polygon's vertices
        pts = np.array([pt(x, y) for x, y in region_px], dtype=np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], True, _REGION, thick + 1, cv2.LINE_AA, _SHIFT)
    elif region_px is not None:
        x0, x1, y0, y1 = region_px
        cv2.rectangle(out, pt(x0, y0), pt(x1, y1), _REGION, thick + 1, cv2.LINE_AA, _SHIFT)
    if caption:
        _put_caption(out, caption.splitlines(), thick)
    return out


def _dashed_circle(out, centre, radius, colour, thick) -> None:
    """A dashed circle (``_DASHES`` arcs) at ``centre`` (1/16 px units) of ``radius`` (px)."""
    c = (centre[0] >> _SHIFT, centre[1] >> _SHIFT)
    step = 360.0 / (2 * _DASHES)
    for k in range(_DASHES):
        a0 = 2 * k * step
        cv2.ellipse(out, c, (round(radius), round(radius)), 0.0, a0, a0 + step, colour,
                    thick + 1, cv2.LINE_AA)


def _put_caption(out: np.ndarray, lines: list[str], thick: int) -> None:
    """White text on a black box in the top-left corner, shrunk to fit the width."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    scale = max(0.4, min(out.shape[:2]) / 1500.0)
    width = max(cv2.getTextSize(s, font, scale, thick)[0][0] for s in lines)
    if width > out.shape[1] - 12:
        scale *= (out.shape[1] - 12) / width
    sizes = [cv2.getTextSize(s, font, scale, thick) for s in lines]
    line_h = max(h + b for (_, h), b in sizes) + 6
    box_w = max(w for (w, _), _ in sizes) + 12
    cv2.rectangle(out, (0, 0), (box_w, line_h * len(lines) + 6), _TEXT_BG, -1)
    for k, s in enumerate(lines):
        y = 6 + line_h * k + sizes[k][0][1]
        cv2.putText(out, s, (6, y), font, scale, (255, 255, 255), thick, cv2.LINE_AA)
