"""Load any number of scanned and simulated packings, in the order given (spec §8).

The kind of each file is told by its suffix: a detection table ``*.csv``
(:func:`compare.detection_table.read_detection`) or a GSD trajectory ``*.gsd``
(:func:`compare.trajectory.read_gsd`). Every packing is a
:class:`compare.packing_record.Packing`.
"""

from __future__ import annotations

import os
from pathlib import Path

from compare import config
from compare.detection_table import read_detection
from compare.packing_record import Packing
from compare.trajectory import read_gsd

__all__ = ["load_packings"]


# ---------------------------------------------------------------------------
# Any number of files
# ---------------------------------------------------------------------------
def load_packings(
    paths: list[str | os.PathLike],
    taps: list[int] | None = None,
    *,
    region: tuple[float, float, float, float] | None = None,
    min_cells: int = config.MIN_VALID_CELLS,
) -> list[Packing]:
    """Read detection tables (``*.csv``) and GSD packings (``*.gsd``) in order.

    Parameters
    ----------
    paths : list of path-like
        Files; the kind is told by the suffix (``.csv`` detection table,
        ``.gsd`` simulated trajectory).
    taps : list of int, optional
        Taps to take from every GSD file (default: its last frame).
    region : tuple of 4 floats, optional
        Measuring region in mm for every detection table (overrides the sidecars).
    min_cells : int
        Every packing must have at least this many valid cells.

    Returns
    -------
    list of Packing
        Scans and simulated packings in the order given (a GSD file gives one
        packing per tap).
    """
    out: list[Packing] = []
    for path in paths:
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix == ".csv":
            packs = [read_detection(p, region=region)]
        elif suffix == ".gsd":
            packs = read_gsd(p, taps)
        else:
            raise ValueError(
                f"{p}: unknown input; expected a detection table (.disks.csv) or a "
                "simulated trajectory (.gsd)."
            )
        for pk in packs:
            pk.check_cells(min_cells)
        out.extend(packs)
    labels = [pk.label for pk in out]
    if len(set(labels)) != len(labels):
        # same stems from different directories: make labels unique
        seen: dict[str, int] = {}
        for pk in out:
            k = seen.get(pk.label, 0)
            seen[pk.label] = k + 1
            if labels.count(pk.label) > 1:
                parent = Path(pk.source).parent.name or "."
                pk.label = f"{pk.label} ({parent}, {k + 1})"
    return out
