"""Disk sizes a user gives: one diameter, a list of size classes, or a range (spec §8.1).

``--diameter-mm 4`` (one size), ``--diameter-mm 4,6`` (a bidisperse packing:
every disk is one of the listed sizes), ``--diameter-mm 3.5-6.5`` (a
polydisperse packing: any size in the range), and the same with
``--diameter-px`` for images without a physical scale. The detector works in
px; :class:`DiskSizes` holds the sizes in px, resolved once.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from compare.config import MM_PER_INCH
from imaging import config

__all__ = ["DiskSizes", "parse_sizes", "resolve_sizes"]

_RANGE = re.compile(r"^\s*([0-9.eE+]+)\s*-\s*([0-9.eE+]+)\s*$")


@dataclass(frozen=True)
class DiskSizes:
    """Expected disk diameters of one image, in px.

    Attributes
    ----------
    kind : {"single", "classes", "range"}
        One size, a list of size classes, or a continuous range.
    diameters_px : tuple of float
        The nominal diameters (px), ascending: one for ``single``, the classes
        for ``classes``, the two ends for ``range``.
    unit : {"mm", "px"}
        The unit the user gave them in.
    values : tuple of float
        The same in that unit.
    """

    kind: str
    diameters_px: tuple[float, ...]
    unit: str
    values: tuple[float, ...]

    @property
    def r_lo(self) -> float:
        """Smallest expected radius (px)."""
        return 0.5 * self.diameters_px[0]

    @property
    def r_hi(self) -> float:
        """Largest expected radius (px)."""
        return 0.5 * self.diameters_px[-1]

    @property
    def nominal_px(self) -> float:
        """One representative diameter (px): the single size, or the geometric mean of the ends."""
        return math.sqrt(self.diameters_px[0] * self.diameters_px[-1])

    def class_of(self, r_px):
        """Size class index of radii ``r_px`` (array, px): the nearest class (0 = smallest).

        For ``single`` and ``range`` every disk is class 0.
        """
        r = np.asarray(r_px, dtype=float)
        if self.kind != "classes":
            return np.zeros(r.shape, dtype=int)
        c = 0.5 * np.asarray(self.diameters_px)
        # nearest on a log scale: a radius error is relative
        return np.argmin(np.abs(np.log(r[..., None] / c)), axis=-1)


def parse_sizes(value, unit: str, where: str = "diameter") -> tuple[str, tuple[float, ...]]:
    """Parse a size given by a user into ``(kind, values)`` in ``unit``.

    Parameters
    ----------
    value : float, str or sequence of float
        ``4`` or ``"4"`` (one size), ``"4,6"`` or ``[4, 6]`` (size classes),
        ``"3.5-6.5"`` (a range).
    unit : {"mm", "px"}
        Unit of the values (for the messages and the allowed range).
    where : str
        Name used in error messages (e.g. ``"--diameter-mm"``).

    Returns
    -------
    kind : {"single", "classes", "range"}
    values : tuple of float, ascending

    Raises
    ------
    ValueError
        On a value that is not a positive number, a list or a range of them,
        or outside :data:`imaging.config.DIAMETER_RANGE_MM` (mm) /
        :data:`imaging.config.DIAMETER_RANGE_PX` (px).
    """
    lo, hi = config.DIAMETER_RANGE_MM if unit == "mm" else config.DIAMETER_RANGE_PX
    kind = "single"
    if isinstance(value, str):
        m = _RANGE.match(value)
        if m:
            kind, parts = "range", [m.group(1), m.group(2)]
        else:
            parts = [s for s in value.split(",")]
            kind = "classes" if len(parts) > 1 else "single"
    elif isinstance(value, Sequence):
        parts = list(value)
        kind = "classes" if len(parts) > 1 else "single"
    else:
        parts = [value]
    try:
        given = [float(v) for v in parts]
        vals = tuple(sorted(given))
    except (TypeError, ValueError):
        raise ValueError(
            f"{where} must be a diameter in {unit}, a list (4,6) or a range (3.5-6.5), "
            f"got {value!r}."
        ) from None
    if not vals or not all(math.isfinite(v) and lo <= v <= hi for v in vals):
        raise ValueError(f"{where} must lie in [{lo:g}, {hi:g}] {unit}, got {value!r}.")
    if kind == "range" and not given[1] > given[0]:
        raise ValueError(f"{where}: a range's upper end must exceed its lower, got {value!r}.")
    if kind == "classes" and len(set(vals)) != len(vals):
        raise ValueError(f"{where}: the size classes must differ, got {value!r}.")
    return kind, vals


def resolve_sizes(diameter_mm, diameter_px, dpi: float | None) -> DiskSizes:
    """The expected sizes in px from ``diameter_mm`` (needs ``dpi``) or ``diameter_px``.

    Raises
    ------
    ValueError
        When both or neither are given, mm are given without a scale, or a
        disk would be smaller than :data:`imaging.config.MIN_DIAMETER_PX`.
    """
    if (diameter_mm is None) == (diameter_px is None):
        raise ValueError("give the disk size either in mm or in px, not both.")
    if diameter_px is not None:
        kind, vals = parse_sizes(diameter_px, "px", "diameter_px")
        d_px, unit = vals, "px"
    else:
        if dpi is None:
            raise ValueError("a diameter in mm needs a scale (dpi); give it in px instead.")
        kind, vals = parse_sizes(diameter_mm, "mm", "diameter_mm")
        d_px, unit = tuple(v * dpi / MM_PER_INCH for v in vals), "mm"
    if d_px[0] < config.MIN_DIAMETER_PX:
        at = "" if unit == "px" else f" at {dpi:g} dpi"
        raise ValueError(
            f"{vals[0]:g} {unit}{at} is {d_px[0]:.1f} px across; the detector needs disks of "
            f"≥ {config.MIN_DIAMETER_PX:g} px (raise the dpi)."
        )
    return DiskSizes(kind=kind, diameters_px=tuple(d_px), unit=unit, values=vals)
