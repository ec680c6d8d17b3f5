"""An image's robust grey-level range and its stretch to 8 bits (the 1st-99th percentiles).

Private to :mod:`imaging`: the Hough pass, the fill-in of missed disks and the
acceptance's contrast floor read an image through these, so that a dim scan,
a 16-bit one and a bright one are seen alike.
"""

from __future__ import annotations

import cv2
import numpy as np

from imaging import config

__all__ = ["grey_range", "stretch_u8"]


def grey_range(img: np.ndarray) -> float:
    """Robust grey-level range of an image: its 1st-99th percentile spread (subsampled)."""
    sample = img[:: max(1, img.shape[0] // 512), :: max(1, img.shape[1] // 512)]
    lo, hi = np.percentile(sample, config.STRETCH_PERCENTILES)
    return float(hi - lo)


def stretch_u8(tile: np.ndarray) -> np.ndarray:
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
