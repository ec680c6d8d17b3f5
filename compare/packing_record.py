"""The one record of a static packing, scanned or simulated: `Packing` (spec §8).

Every reader of the toolkit returns it (:func:`compare.detection_table.read_detection`
for a scan's detection table, :func:`compare.trajectory.read_trajectory` for the
frames of a GSD trajectory), and every analysis takes it. A `Packing` carries
its centres in a stated unit (``"mm"`` or ``"L"``), the disk diameter in that
unit, its measuring region and ρ (spec §5), and its Voronoi cells under the one
rule of both kinds (spec §6): the cells counted are those of the disks whose
centres lie in the measuring region whose ρ is reported
(``config.CELL_REGION_MARGIN_D``), minus cells not determined by the data or
open to the free surface. ζ = C²/(4πS) is unit-free, so packings in
mm and in units of L are compared directly; `Packing.centers_d` gives the
centres in units of the disk diameter for anything that needs lengths on a
common scale.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from compare import config
from compare.packing import packing_fraction
from compare.regions import centre_box_region, measuring_region
from compare.voronoi import VoronoiCells

__all__ = [
    "KINDS",
    "MEMORY_SOURCE",
    "Packing",
    "configurations",
    "display_paths",
    "jsonable",
    "packing_from_arrays",
    "run_key",
    "run_name",
]

#: The two kinds of packing: scanned (experiment) and simulated.
KINDS = ("exp", "sim")
#: ``Packing.source`` of a packing built in memory (no file).
MEMORY_SOURCE = "<memory>"


@dataclass(eq=False)
class Packing:
    """One static packing, scanned or simulated, ready for the comparison.

    Attributes
    ----------
    label : str
        Short display name, e.g. ``"scan_a"`` or ``"run000 t=30"``.
    kind : {"exp", "sim"}
        Scanned (experiment) or simulated.
    source : str
        File it was read from (or ``"<memory>"``).
    frame : int or None
        Tap index of a simulated packing; None for a scan.
    centers : ndarray, shape (N, 2)
        Disk centres (x, y) in ``unit``. Scans: image coordinates in mm (y
        down, spec §1), non-edge disks only. Simulations: x in [0, L), y up
        from the floor, units of L, mobile disks only.
    diameter : float
        Disk diameter d in ``unit`` (scans: median detected diameter).
    unit : {"mm", "L"}
        Length unit of every length of the record.
    rho : float
        Packing fraction (spec §5), dimensionless; NaN when unknown.
    region : tuple of 4 floats or None
        Measuring region (x0, x1, y0, y1) in ``unit`` (spec §5).
    period : float or None
        Box width of the x-periodic box (simulations), None for scans.
    diameters : ndarray, shape (N,) or None
        Per-disk diameters in ``unit`` (scans), None when all equal ``diameter``.
    bed_x : ndarray, shape (M,) or None
        x of the fixed bed disks (centres on y = 0), simulations only.
    meta : dict
        Anything else worth reporting: ``xi``, ``material``, ``run_index``,
        ``dpi``, ``n_edge``, ``rho_source`` ...
    """

    label: str
    kind: str
    source: str
    frame: int | None
    centers: np.ndarray
    diameter: float
    unit: str
    rho: float
    region: tuple[float, float, float, float] | None
    period: float | None
    diameters: np.ndarray | None = None
    bed_x: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    _cells: VoronoiCells | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be 'exp' or 'sim', got {self.kind!r}.")
        c = np.asarray(self.centers, dtype=float)
        if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 1:
            raise ValueError(
                f"{self.label}: centers must have shape (N, 2) with N >= 1, got {c.shape}."
            )
        if not np.all(np.isfinite(c)):
            raise ValueError(f"{self.label}: centers contain NaN or infinite values.")
        self.centers = c
        if not (math.isfinite(self.diameter) and self.diameter > 0):
            raise ValueError(f"{self.label}: diameter must be positive, got {self.diameter!r}.")

    # ------------------------------------------------------------------ cells
    @property
    def cells(self) -> VoronoiCells:
        """Voronoi cells with the one cell rule of both kinds (spec §6).

        The cells counted are those of the disks whose centres lie in the
        measuring region ``region`` whose ρ is reported, at least
        ``config.CELL_REGION_MARGIN_D`` d from its edge, on both sides: scans
        tessellate their (non-edge) disks as an open point set, simulations
        x-periodically (their R spans the period, so it only bounds y). Cells
        that are unbounded, not determined by the data or open to the free
        space (probe: one disk diameter) are excluded as well
        (``compare.voronoi``). Without a region (ρ is NaN) no region applies.
        Computed on first access.
        """
        if self._cells is None:
            self._cells = VoronoiCells(
                self.centers, self.period, region=self.region,
                exclude_within=(config.CELL_REGION_MARGIN_D * self.diameter
                                if self.region is not None else 0.0),
                probe_radius=self.diameter)
        return self._cells

    @property
    def zeta(self) -> np.ndarray:
        """ζ of the valid cells, shape (n_valid,), dimensionless."""
        z = self.cells.zeta
        return z[self.cells.valid]

    @property
    def n_valid(self) -> int:
        """Number of valid cells (carrying a ζ)."""
        return int(self.cells.valid.sum())

    @property
    def centers_d(self) -> np.ndarray:
        """Centres in units of the disk diameter, shape (N, 2), dimensionless."""
        return self.centers / self.diameter

    @property
    def n_disks(self) -> int:
        """Number of disks in ``centers``."""
        return int(self.centers.shape[0])

    def check_cells(self, min_cells: int = config.MIN_VALID_CELLS) -> Packing:
        """Raise ValueError when fewer than ``min_cells`` cells are valid; return self."""
        n = self.n_valid
        if n < min_cells:
            raise ValueError(
                f"{self.label} ({self.source}) has only {n} valid Voronoi cells of "
                f"{self.n_disks} disks; at least {min_cells} are needed for P(ζ) "
                "(a larger scan, a larger measuring region, or more disks)."
            )
        return self

    def cell_table(self) -> pd.DataFrame:
        """One row per disk: source, kind, frame, cell, x, y, unit, area, ... valid.

        Columns ``source, label, kind, frame, cell, x, y, unit, area,
        perimeter, n_sides, zeta, zeta_class, valid``; lengths in ``unit``
        (area in unit²), ζ dimensionless, NaN/0 for excluded cells.
        """
        df = self.cells.to_dataframe()
        n = len(df)
        out = pd.DataFrame({
            "source": self.source,
            "label": self.label,
            "kind": self.kind,
            "frame": pd.array([self.frame] * n, dtype="Int64"),
            "cell": np.arange(n),
            "x": df["x"],
            "y": df["y"],
            "unit": self.unit,
            "area": df["area"],
            "perimeter": df["perimeter"],
            "n_sides": df["n_sides"],
            "zeta": df["zeta"],
            "zeta_class": df["zeta_class"],
            "valid": df["valid"],
        })
        return out

    def summary(self) -> dict:
        """JSON-friendly one-line description (label, kind, ρ, counts, unit ...)."""
        return {
            "label": self.label,
            "kind": self.kind,
            "source": self.source,
            "frame": self.frame,
            "unit": self.unit,
            "diameter": float(self.diameter),
            "rho": float(self.rho),
            "n_disks": self.n_disks,
            "n_valid": self.n_valid,
            "region": None if self.region is None else [float(v) for v in self.region],
            "period": self.period,
            **{k: v for k, v in self.meta.items() if jsonable(v)},
        }


# ---------------------------------------------------------------------------
# Independent runs: the statistical unit (spec §7)
# ---------------------------------------------------------------------------
def run_key(packing: Packing) -> tuple:
    """The independent run a packing belongs to: the statistical unit of spec §7.

    Frames of one simulated run are snapshots of one trajectory, not
    independent packings, so they share a key.

    Parameters
    ----------
    packing : Packing
        A scan or a simulated packing.

    Returns
    -------
    tuple
        Scans: ``("exp", source)`` (one scan is one run). Simulations:
        ``("sim", source, seed, run_index)`` (one GSD file holds one run; seed
        and ``run_index`` from ``meta`` tell runs apart should a file ever hold
        several). A packing built in memory (``source == MEMORY_SOURCE``) has
        no file to tell its run, and is a run of its own.
    """
    if not isinstance(packing, Packing):
        raise ValueError(f"expected compare.packing_record.Packing, got "
                         f"{type(packing).__name__}.")
    if packing.source == MEMORY_SOURCE:
        return (packing.kind, MEMORY_SOURCE, id(packing))
    src = os.path.normpath(os.path.abspath(packing.source))
    if packing.kind == "exp":
        return ("exp", src)
    return ("sim", src, packing.meta.get("seed"), packing.meta.get("run_index"))


def run_name(packing: Packing) -> str:
    """Readable name of :func:`run_key`: the source file, plus seed and run index of a run."""
    if packing.source == MEMORY_SOURCE:
        return packing.label
    if packing.kind == "exp":
        return str(packing.source)
    return (f"{packing.source} (seed {packing.meta.get('seed', '?')}, "
            f"run {packing.meta.get('run_index', '?')})")


def configurations(
    packings: Sequence[Packing], *, frames_independent: bool = False
) -> tuple[list[np.ndarray], list[list[Packing]]]:
    """The configurations of a group: ζ pooled per independent run (spec §7).

    Parameters
    ----------
    packings : sequence of Packing
        One group (e.g. several taps of several runs).
    frames_independent : bool
        False (default): the valid cells of all frames of one run
        (:func:`run_key`) are pooled into one configuration. True: every
        packing is a configuration of its own, as if frames of one trajectory
        were independent (they are not; only on the user's request).

    Returns
    -------
    configs : list of ndarray, each shape (n_cells,)
        ζ (dimensionless) of the valid cells of each configuration, in order of
        first appearance.
    members : list of list of Packing
        The packings of each configuration.
    """
    groups: dict = {}
    for p in packings:
        if not isinstance(p, Packing):
            raise ValueError(f"expected compare.packing_record.Packing, got "
                             f"{type(p).__name__}.")
        key = (id(p),) if frames_independent else run_key(p)
        groups.setdefault(key, []).append(p)
    members = list(groups.values())
    return [np.concatenate([p.zeta for p in m]) for m in members], members


def display_paths(sources: Sequence[str]) -> dict[str, str]:
    """Short, distinct display names of files: each path relative to their common parent.

    Parameters
    ----------
    sources : sequence of str
        File paths (``MEMORY_SOURCE`` is kept as it is).

    Returns
    -------
    dict str -> str
        ``source -> name``: with one parent directory the file name
        (``run000.gsd``), else the path below the deepest common directory of
        all the files (``simA/run000.gsd`` and ``simB/run000.gsd``), always
        with ``/``.
    """
    files = sorted({s for s in sources if s != MEMORY_SOURCE})
    out = {s: s for s in sources if s == MEMORY_SOURCE}
    if not files:
        return out
    absolute = {s: os.path.normpath(os.path.abspath(s)) for s in files}
    try:
        common = os.path.commonpath([os.path.dirname(a) for a in absolute.values()])
    except ValueError:  # different drives
        common = ""
    for s, a in absolute.items():
        rel = os.path.relpath(a, common) if common else a
        out[s] = Path(rel).as_posix()
    return out


def jsonable(v) -> bool:
    """True when ``v`` can be written to JSON as it is."""
    try:
        json.dumps(v)
    except (TypeError, ValueError):
        return False
    return True


# ---------------------------------------------------------------------------
# In-memory packings
# ---------------------------------------------------------------------------
def packing_from_arrays(
    centers: np.ndarray,
    diameter: float,
    *,
    kind: str,
    label: str,
    unit: str,
    period: float | None = None,
    region: tuple[float, float, float, float] | None = None,
    rho: float | None = None,
    frame: int | None = None,
    bed_x: np.ndarray | None = None,
    diameters: np.ndarray | None = None,
    source: str = MEMORY_SOURCE,
    meta: dict | None = None,
) -> Packing:
    """Build a `Packing` from arrays (e.g. the positions of a ``granular.run`` result).

    Parameters
    ----------
    centers : ndarray, shape (N, 2)
        Disk centres in ``unit``.
    diameter : float
        Disk diameter in ``unit``.
    kind : {"exp", "sim"}
        Scan-like (open set, region exclusion) or simulation-like (x-periodic).
    label : str
        Display name.
    unit : str
        Length unit of ``centers`` (``"mm"``, ``"L"``, ...).
    period : float, optional
        Box width for ``kind="sim"`` (default 1, spec §1).
    region : tuple of 4 floats, optional
        Measuring region in ``unit``. Simulations: default from
        ``compare.regions.measuring_region`` (spec §5). Scans: default the
        bounding box of the centres shrunk by 3 d
        (``compare.regions.centre_box_region``).
    rho : float, optional
        Packing fraction; computed with ``compare.packing.packing_fraction``
        in ``region`` when omitted.
    frame, bed_x, diameters, source, meta
        See `Packing`.
    """
    c = np.asarray(centers, dtype=float)
    if c.ndim != 2 or c.shape[1] != 2:
        raise ValueError(f"centers must have shape (N, 2), got {c.shape}.")
    d = float(diameter)
    if kind == "sim":
        period = 1.0 if period is None else float(period)
        if region is None:
            region = measuring_region(c, d, period)
    elif kind == "exp":
        period = None
        if region is None:
            region = centre_box_region(c, d)
    else:
        raise ValueError(f"kind must be 'exp' or 'sim', got {kind!r}.")
    if rho is None:
        if region is None:
            rho = math.nan
        else:
            radii = 0.5 * (d if diameters is None else np.asarray(diameters, dtype=float))
            rho = packing_fraction(np.column_stack([np.mod(c[:, 0], period), c[:, 1]])
                                   if period else c, radii, region, period=period)
    return Packing(label=label, kind=kind, source=source, frame=frame, centers=c, diameter=d,
                   unit=unit, rho=float(rho), region=None if region is None else
                   tuple(float(v) for v in region), period=period, diameters=diameters,
                   bed_x=None if bed_x is None else np.asarray(bed_x, dtype=float),
                   meta=dict(meta or {}))
