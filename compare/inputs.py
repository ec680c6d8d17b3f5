"""Load any number of scanned and simulated packings, in the order given (spec §8).

The kind of each file is told by its suffix: a detection table ``*.csv``
(:func:`compare.detection_table.read_detection`) or a GSD trajectory ``*.gsd``
(:func:`compare.trajectory.read_gsd`). Every packing is a
:class:`compare.packing_record.Packing`.
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

from compare import config
from compare.detection_table import read_detection
from compare.packing_record import Packing, display_paths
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
        packing per tap), with distinct labels: equal labels from files of the
        same name in different directories are prefixed with the path below
        the files' common parent (``simA/run000 t=5``).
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
    _unique_labels(out)
    return out


def _unique_labels(packings: list[Packing]) -> None:
    """Make labels distinct: the file's path below the common parent replaces a shared stem.

    Two packings of ``simA/run000.gsd`` and ``simB/run000.gsd`` at tap 5 are
    both read as ``"run000 t=5"``; they become ``"simA/run000 t=5"`` and
    ``"simB/run000 t=5"`` (``compare.packing_record.display_paths``). A label
    still repeated (the same file given twice) gets `` (2)``, `` (3)`` ...
    """
    counts = Counter(pk.label for pk in packings)
    files_of_stem: dict[str, set[str]] = {}
    for pk in packings:
        files_of_stem.setdefault(_stem(pk.source), set()).add(pk.source)
    # equal labels, or one stem from several files (simA/run000 t=5 and
    # simB/run000 t=2 would both read "run000 ..."): name the directory too
    dups = [pk for pk in packings
            if counts[pk.label] > 1 or len(files_of_stem[_stem(pk.source)]) > 1]
    if not dups:
        return
    names = display_paths([pk.source for pk in dups])
    for pk in dups:
        stem = _stem(pk.source)
        rel = names[pk.source]
        rel_stem = rel[: len(rel) - len(Path(pk.source).name)] + stem
        if pk.label.startswith(stem):
            pk.label = rel_stem + pk.label[len(stem):]
    seen: Counter = Counter()
    counts = Counter(pk.label for pk in packings)
    for pk in packings:
        if counts[pk.label] > 1:
            seen[pk.label] += 1
            if seen[pk.label] > 1:
                pk.label = f"{pk.label} ({seen[pk.label]})"


def _stem(source: str) -> str:
    """The stem the readers label a file by: ``scan_a`` of ``scan_a.disks.csv``, ``run000``."""
    name = Path(source).name
    for suffix in (".disks.csv", ".csv", ".gsd"):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return Path(source).stem
