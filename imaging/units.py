"""Units of the imaging package: the scan resolution and mm <-> px (spec §1)."""

from __future__ import annotations

import numpy as np

from compare.config import MM_PER_INCH
from imaging import config

__all__ = ["check_dpi", "px_per_mm", "usual_dpi"]


def check_dpi(dpi) -> float:
    """Return ``dpi`` as a float, or raise ValueError naming it if it is not a plausible dpi.

    Accepts numbers and numeric strings in :data:`imaging.config.DPI_RANGE`.
    """
    lo, hi = config.DPI_RANGE
    try:
        value = float(dpi)
    except (TypeError, ValueError):
        raise ValueError(f"dpi must be a number of dots per inch, got {dpi!r}.") from None
    if not (np.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"dpi must lie in [{lo:g}, {hi:g}] dots per inch, got {dpi!r}.")
    return value


def usual_dpi(dpi: float) -> float:
    """The nearest usual scanner setting within ``config.SCANNER_DPI_SNAP``, else ``dpi`` rounded.

    Parameters
    ----------
    dpi : float
        A resolution in dots per inch, > 0.

    Returns
    -------
    float
        One of ``config.SCANNER_DPIS`` when that close (relative, log scale), else
        ``round(dpi)``.
    """
    usual = np.asarray(config.SCANNER_DPIS, dtype=float)
    k = int(np.argmin(np.abs(np.log(usual / dpi))))
    return float(usual[k]) if abs(np.log(usual[k] / dpi)) <= config.SCANNER_DPI_SNAP else round(dpi)


def px_per_mm(dpi: float) -> float:
    """Pixels per millimetre at ``dpi`` dots per inch (1 inch = 25.4 mm)."""
    return float(dpi) / MM_PER_INCH
