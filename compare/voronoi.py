"""Voronoi cells of 2D point sets and their shape factor ζ (spec §6): the public API.

This module holds `VoronoiCells`, `shape_factors`, `CellStatus`,
`CellNeighbors` and the validation of their inputs. The loops are private
Numba kernels in `compare._voronoi_kernels`; the data domain and the
neighbour grid are set up by `compare._voronoi_domain`.

Each point's Voronoi cell is obtained by cutting a box down with the
perpendicular bisectors of the nearby points, found ring by ring on a uniform
grid (the approach of voro++, which freud wraps), in a Numba kernel. The grid
is periodic in x when a period is given, so a point near x = 0 sees the images
of the points near x = L and no cell is ever cut at the box edge: no image
copies are made and no margin has to be guessed. A cell is final once the
searched disc around the point reaches twice the cell's largest vertex
distance (no farther point can cut it). This is exact (no triangulation, no
topology that round-off could break), robust for co-circular points, and
faster than the triangulation alone: on this 2-core machine scipy's qhull
Delaunay takes 8-14 s for 1e6 points, this module 2-4 s for the whole job
(benchmarks/bench_voronoi.py compares with freud).

Which cells are excluded (spec §6) -- the rules are **(ours)**
-------------------------------------------------------------
A cell is *valid* (carries a ζ) only if all of this holds:

1. **Bounded.**
2. **Determined by the data.** Every vertex v of the cell of p is the centre
   of an empty circle through p (radius |v - p|); the cell is what it is only
   because no point lies in these circles. So every vertex circle must lie
   inside the **data domain**, the region where the data are complete:

   * open point set (``period=None``, experiment): the convex hull;
   * x-periodic strip (``period=L``, simulation): the periodic convex hull,
     which is the band ``min(y) <= y <= max(y)`` (a concave periodic function
     is constant). x has no boundary.

   No point that could exist outside the domain (beyond the image border,
   below the lowest point, e.g. bed disks that were not passed) can then
   change the cell. At a straight boundary this drops about two layers.
   Status `CellStatus.BOUNDARY` (with 1).
3. **Not open to the free space.** The free space is where a probe disc of
   radius ``probe_radius`` (default one mean spacing, about a disk diameter)
   fits between the points. A cell that the free space *connected to the
   outside* reaches is an open cell at the free surface: the vacuum above a
   simulated packing, a missing disk at the surface, a crack open to it.
   Voids inside the packing (vacancies, whose exits are narrower than the
   probe) do not count: the data say they are empty. Computed by flooding the
   part of the Voronoi diagram with clearance >= probe radius, from outside.
   Status `CellStatus.SURFACE`.

On top of that, ``region=(x0, x1, y0, y1)`` keeps only points inside that
rectangle and ``exclude_within=w`` drops points closer than ``w`` to its edge
(or, without a region, to the domain boundary); with a period the x-distance
is measured across the seam, and an x-range of a whole period bounds y only.
spec §6 counts, on both sides, the cells of the disks whose centres lie in the
measuring region R whose ρ is reported, ``exclude_within =
compare.config.CELL_REGION_MARGIN_D * d`` (0) (``compare.packing_record.Packing.cells``).
Status `CellStatus.REGION`.

Degenerate vertices (four or more co-circular points, e.g. a square lattice)
give one vertex, not several 1e-17 apart: a vertex within
``config.CLIP_RTOL`` of a bisector is not cut, and edges shorter than
``config.EDGE_MERGE_RTOL`` of the cell size are merged, so a square lattice has
``n_sides == 4`` and ζ = 4/π to round-off.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numba
import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from compare import config
from compare._voronoi_domain import _domain_and_grid
from compare._voronoi_kernels import _cells_parallel, _points_inside, _vacuum_flood
from compare.zeta import zeta_class

__all__ = ["CellNeighbors", "CellStatus", "VoronoiCells", "shape_factors"]


class CellStatus(enum.IntEnum):
    """Why a cell does or does not carry a shape factor (``VoronoiCells.status``)."""

    #: Bounded and determined by the data; area, perimeter and ζ are reported.
    VALID = 0
    #: Unbounded, or some vertex circle leaves the data domain (hull / band):
    #: not determined by the data.
    BOUNDARY = 1
    #: The cell reaches the free space connected to the outside (free surface,
    #: a gap open to it): an open cell.
    SURFACE = 2
    #: Valid, but the point is outside ``region`` or within ``exclude_within``
    #: of its edge.
    REGION = 3


# ==========================================================================
# Validation
# ==========================================================================
def _as_points(points: ArrayLike) -> np.ndarray:
    """A float64 copy of ``points``, shape (N, 2) with N >= 3, all finite."""
    try:
        pts = np.array(points, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"points must be a numeric (N, 2) array of x, y coordinates; {exc}.") \
            from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2) (x, y per row), got shape {pts.shape}.")
    if pts.shape[0] < 3:
        raise ValueError(f"need at least 3 points for a Voronoi tessellation, got {pts.shape[0]}.")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"points must be finite, but point {i} is ({pts[i, 0]}, {pts[i, 1]}) "
            f"({int(bad.sum())} non-finite rows in all)."
        )
    return pts


def _as_period(period, pts: np.ndarray) -> float | None:
    """``None`` or a finite positive box width at least the x-spread of ``pts``."""
    if period is None:
        return None
    try:
        per = float(period)
    except (TypeError, ValueError):
        raise ValueError(f"period must be a positive number (box width) or None, got {period!r}.") \
            from None
    if not math.isfinite(per) or per <= 0.0:
        raise ValueError(f"period must be a finite positive box width, got {period!r}.")
    spread = float(np.ptp(pts[:, 0]))
    if spread > per:
        raise ValueError(
            f"period {per:g} is smaller than the x-spread {spread:g} of the points; "
            "pass the box width (all x must fit in one period)."
        )
    return per


def _as_distance(value, name: str, allow_zero: bool) -> float:
    """A finite distance, >= 0 (``allow_zero``) or > 0, as float."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a distance (a number), got {value!r}.") from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        need = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a finite {need} distance, got {value!r}.")
    return v


def _as_region(region) -> tuple[float, float, float, float] | None:
    """``None`` or four finite floats (x0, x1, y0, y1) with x0 < x1, y0 < y1."""
    if region is None:
        return None
    try:
        vals = tuple(float(v) for v in region)
    except (TypeError, ValueError):
        raise ValueError(f"region must be (x0, x1, y0, y1), got {region!r}.") from None
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"region must be four finite numbers (x0, x1, y0, y1), got {region!r}.")
    x0, x1, y0, y1 = vals
    if not (x0 < x1 and y0 < y1):
        raise ValueError(f"region (x0, x1, y0, y1) needs x0 < x1 and y0 < y1, got {region!r}.")
    return vals


# ==========================================================================
# Public API
# ==========================================================================
@dataclass(frozen=True)
class CellNeighbors:
    """Voronoi neighbours in compressed-row form (like freud's ``NeighborList``).

    The neighbours of cell ``i`` are ``indices[offsets[i]:offsets[i + 1]]``, in
    counter-clockwise order of the cell's edges; ``lengths`` holds the length of
    the shared Voronoi edge (units of the points). In a periodic box the indices
    are those of the original points (a neighbour across x = 0 or x = L is the
    point itself, not an image).

    Attributes
    ----------
    offsets : ndarray of int64, shape (N + 1,)
    indices : ndarray of int64, shape (K,)
    lengths : ndarray of float64, shape (K,)
        Edge lengths, units of the points.
    """

    offsets: np.ndarray
    indices: np.ndarray
    lengths: np.ndarray

    @property
    def counts(self) -> np.ndarray:
        """Number of neighbours of each cell, shape (N,)."""
        return np.diff(self.offsets)

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Unique neighbour pairs ``(i, j)`` with ``i < j`` and their edge length.

        Returns
        -------
        pairs : ndarray of int64, shape (M, 2)
        lengths : ndarray of float64, shape (M,)
            For a pair seen from both cells, the mean of the two lengths.
        """
        owner = np.repeat(np.arange(self.offsets.size - 1), self.counts)
        i = np.minimum(owner, self.indices)
        j = np.maximum(owner, self.indices)
        keep = i != j
        key = np.stack([i[keep], j[keep]], axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.ravel()
        total = np.bincount(inv, weights=self.lengths[keep], minlength=len(uniq))
        count = np.bincount(inv, minlength=len(uniq))
        return uniq.astype(np.int64), total / count


class VoronoiCells:
    """Voronoi cells of a 2D point set: area, perimeter, sides, ζ, neighbours.

    A compute class in the style of ``freud.locality.Voronoi``: the
    constructor computes the per-cell scalars; neighbours and polygons are
    computed on first access.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Disk centres (x, y), any length unit (simulation units of spec §1, or mm).
    period : float, optional
        Box width for a box periodic in x (simulation, spec §1); x may lie
        anywhere within one period (e.g. in [0, L), or slightly outside) and is
        wrapped. ``None`` (default): an open point set (experiment).
    region : tuple of float (x0, x1, y0, y1), optional
        Measuring region in the units of ``points``: cells of points outside it
        are excluded (status ``REGION``). With a period, an x-range of at least
        one period means "all x".
    exclude_within : float, optional
        Also exclude points closer than this to the region's edge (or, without
        a region, to the data domain's boundary), units of ``points``. spec §6,
        both sides: ``config.CELL_REGION_MARGIN_D * d``. Default 0.
    probe_radius : float, optional
        Radius of the probe disc that defines the free space (vacuum) around the
        packing, units of ``points``. Default ``config.PROBE_SPACINGS`` times the
        mean spacing sqrt(domain area / N), about one disk diameter for a dense
        packing; pass the disk diameter d to tie it to the disks.

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        The points as given.
    period : float or None
    area : ndarray, shape (N,)
        Cell area S (units², NaN for excluded cells).
    perimeter : ndarray, shape (N,)
        Cell perimeter C (units, NaN for excluded cells).
    n_sides : ndarray of int64, shape (N,)
        Number of Voronoi edges after merging degenerate vertices (0 if excluded).
    zeta : ndarray, shape (N,)
        Shape factor ζ = C²/(4πS), dimensionless (NaN for excluded cells).
    status : ndarray of int8, shape (N,)
        `CellStatus` code of each cell.
    valid : ndarray of bool, shape (N,)
        ``status == CellStatus.VALID``.
    probe_radius : float
        The probe radius used (units of ``points``).
    spacing : float
        Mean point spacing sqrt(domain area / N) (units of ``points``).

    Notes
    -----
    The exclusion rule (which cells are "determined by the data" and which
    touch the free surface, spec §6) is described in the docstring of the
    `compare.voronoi` module.

    Examples
    --------
    >>> import numpy as np, compare
    >>> g = np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0)), -1).reshape(-1, 2)
    >>> cells = compare.VoronoiCells(g, period=10.0)
    >>> bool(np.allclose(cells.zeta[cells.valid], 4 / np.pi)), int(cells.n_sides.max())
    (True, 4)
    """

    def __init__(
        self,
        points: ArrayLike,
        period: float | None = None,
        *,
        region: tuple[float, float, float, float] | None = None,
        exclude_within: float = 0.0,
        probe_radius: float | None = None,
    ) -> None:
        pts = _as_points(points)
        self.points = pts
        self.period = _as_period(period, pts)
        self.region = _as_region(region)
        self.exclude_within = _as_distance(exclude_within, "exclude_within", allow_zero=True)
        probe = None if probe_radius is None else _as_distance(probe_radius, "probe_radius",
                                                                allow_zero=False)
        self._setup(probe)
        self._compute_scalars()
        self._neighbors: CellNeighbors | None = None
        self._polygons: list[np.ndarray] | None = None

    # ------------------------------------------------------------------ setup
    def _setup(self, probe: float | None) -> None:
        """Domain, grid and the kernels' tolerances, read from `compare.config` now."""
        d = _domain_and_grid(self.points, self.period, probe)
        self.spacing = d.spacing
        self.probe_radius = d.probe_radius
        self._x, self._y = d.x, d.y
        self._order = d.order
        self._sx, self._sy = d.sx, d.sy
        self._grid = d.grid
        self._dom = d.dom
        self._box = d.box
        self._dup_tol = d.dup_tol
        # tolerances of the kernels, read now (not frozen at import) and kept, so
        # that the lazily computed polygons use the same ones as the scalars
        self._clip_rtol = float(config.CLIP_RTOL)
        self._merge_rtol = float(config.EDGE_MERGE_RTOL)
        self._circle_rtol = float(config.CIRCLE_RTOL)

    def _run(self, which: np.ndarray, fill: bool, offsets: np.ndarray,
             outs: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
        """Kernel on sorted indices ``which``; results indexed by sorted index."""
        n = self.points.shape[0]
        area = np.full(n, np.nan)
        perim = np.full(n, np.nan)
        nsides = np.zeros(n, dtype=np.int64)
        flags = np.ones(n, dtype=np.int8)
        dup = np.full(n, -1, dtype=np.int64)
        overflow = np.zeros(n, dtype=np.bool_)
        periodic = self.period is not None
        per = float(self.period) if periodic else 1.0
        cap = config.POLYGON_CAPACITY
        nchunks = max(1, min(numba.get_num_threads() * 8, which.size // 256))
        pending = which
        while pending.size:
            overflow[:] = False
            _cells_parallel(nchunks, pending, self._sx, self._sy, self._grid, periodic, per,
                            self._box, self._dom, self._dup_tol**2,
                            config.START_BOX_SPACINGS * self.spacing, self._clip_rtol,
                            self._merge_rtol, self._circle_rtol, cap, fill, offsets,
                            area, perim, nsides, flags, dup, overflow, *outs)
            pending = np.flatnonzero(overflow).astype(np.int64)
            cap *= 4
            nchunks = 1
        self._cap = cap
        found = np.flatnonzero(dup >= 0)
        if found.size:
            i = int(self._order[found[0]])
            j = int(self._order[dup[found[0]]])
            dist = float(np.hypot(*(self.points[i] - self.points[j])))
            if self.period is not None:
                dx = abs(self.points[i, 0] - self.points[j, 0]) % self.period
                dist = float(np.hypot(min(dx, self.period - dx),
                                      self.points[i, 1] - self.points[j, 1]))
            raise ValueError(
                f"points {min(i, j)} and {max(i, j)} coincide (distance {dist:.3g} <= duplicate "
                f"tolerance {self._dup_tol:.3g}); remove duplicate points."
            )
        return area, perim, nsides, flags

    @staticmethod
    def _dummy_outs() -> tuple[np.ndarray, ...]:
        return (np.empty(1), np.empty(1), np.empty(1, dtype=np.int64), np.empty(1))

    def _compute_scalars(self) -> None:
        """Area, perimeter, sides, status and ζ of every cell (caller's order)."""
        n = self.points.shape[0]
        which = np.arange(n, dtype=np.int64)
        area_s, perim_s, nsides_s, flags_s = self._run(which, False, np.zeros(1, np.int64),
                                                       self._dummy_outs())
        periodic = self.period is not None
        seeds = np.flatnonzero(flags_s & 1).astype(np.int64)
        cap = max(self._cap, 4 * int(nsides_s.max(initial=0)) + 64)
        touched_s = _vacuum_flood(seeds, self._sx, self._sy, self._grid, periodic,
                                  float(self.period) if periodic else 1.0, self._box,
                                  self.probe_radius, config.VERTEX_MATCH_RTOL * self.spacing,
                                  self._clip_rtol, self._merge_rtol, cap)
        status_s = np.full(n, CellStatus.VALID, dtype=np.int8)
        status_s[touched_s] = CellStatus.SURFACE
        status_s[flags_s != 0] = CellStatus.BOUNDARY
        # back to the caller's order
        order = self._order
        area = np.empty(n)
        perim = np.empty(n)
        nsides = np.empty(n, dtype=np.int64)
        status = np.empty(n, dtype=np.int8)
        area[order] = area_s
        perim[order] = perim_s
        nsides[order] = nsides_s
        status[order] = status_s
        status[(status == CellStatus.VALID) & ~self._region_mask()] = CellStatus.REGION
        valid = status == CellStatus.VALID
        area[~valid] = np.nan
        perim[~valid] = np.nan
        nsides[~valid] = 0
        with np.errstate(invalid="ignore", divide="ignore"):
            zeta = perim**2 / (4.0 * np.pi * area)
        self.area = area
        self.perimeter = perim
        self.n_sides = nsides
        self.zeta = zeta
        self.status = status
        self.valid = valid

    def _region_mask(self) -> np.ndarray:
        """True for points kept by ``region`` / ``exclude_within`` (caller's order)."""
        x, y = self._x, self._y
        w = self.exclude_within
        if self.region is None:
            if w == 0.0:
                return np.ones(x.size, dtype=bool)
            return _points_inside(x, y, w, self._dom, self._grid)
        x0, x1, y0, y1 = self.region
        keep = (y >= y0 + w) & (y <= y1 - w)
        if self.period is not None and x1 - x0 >= self.period:
            return keep
        dx = np.mod(x - x0, self.period) if self.period is not None else x - x0
        return keep & (dx >= w) & (dx <= (x1 - x0) - w)

    # ------------------------------------------------------------ geometry
    def _compute_geometry(self) -> None:
        """Polygons and neighbours of all cells, as CSR arrays in the caller's order."""
        n = self.points.shape[0]
        order = self._order
        which = np.arange(n, dtype=np.int64)
        _, _, counts_s, _ = self._run(which, False, np.zeros(1, np.int64), self._dummy_outs())
        off_s = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts_s, out=off_s[1:])
        total = int(off_s[-1])
        outs = (np.empty(total), np.empty(total), np.empty(total, dtype=np.int64),
                np.empty(total))
        self._run(which, True, off_s, outs)
        vx_s, vy_s, gen_s, len_s = outs
        # reorder the CSR blocks from sorted to the caller's order
        inv = np.empty(n, dtype=np.int64)
        inv[order] = np.arange(n)  # inv[original] = sorted index
        counts = counts_s[inv]
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=offsets[1:])
        src = np.repeat(off_s[inv] - offsets[:-1], counts) + np.arange(total)
        vx, vy, gen, length = vx_s[src], vy_s[src], gen_s[src], len_s[src]
        owner = np.repeat(np.arange(n), counts)
        if self.period is not None:
            vx = vx + (self.points[:, 0] - self._x)[owner]  # around the points as given
        self._poly_offsets = offsets
        self._poly_xy = np.stack([vx, vy], axis=1)
        keep = gen >= 0
        ncount = np.bincount(owner[keep], minlength=n)
        noff = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(ncount, out=noff[1:])
        self._neighbors = CellNeighbors(noff, order[gen[keep]], length[keep])

    @property
    def neighbors(self) -> CellNeighbors:
        """Voronoi neighbours of every cell (`CellNeighbors`, computed on first access).

        Given for all cells; for unbounded cells the edges on the drawing box
        are left out.
        """
        if self._neighbors is None:
            self._compute_geometry()
        return self._neighbors

    def cell_polygons(self) -> list[np.ndarray]:
        """Vertices of every cell, counter-clockwise, as a list of (k, 2) arrays.

        Computed on first call. Units of the points. In a periodic box the
        polygon of a point surrounds the point as given (unwrapped: a cell of a
        point near x = 0 may extend to x < 0). Unbounded cells are cut by the
        data bounding box padded by ``config.BOX_PAD_SPACINGS`` mean spacings
        (at least two probe radii).
        """
        if self._polygons is None:
            if self._neighbors is None:
                self._compute_geometry()
            off = self._poly_offsets
            xy = self._poly_xy
            self._polygons = [xy[off[i]:off[i + 1]] for i in range(off.size - 1)]
        return self._polygons

    # ------------------------------------------------------------ outputs
    def to_dataframe(self) -> pd.DataFrame:
        """One row per point: x, y, area, perimeter, n_sides, zeta, zeta_class, status, valid."""
        names = [s.name.lower() for s in CellStatus]
        return pd.DataFrame(
            {
                "x": self.points[:, 0],
                "y": self.points[:, 1],
                "area": self.area,
                "perimeter": self.perimeter,
                "n_sides": self.n_sides,
                "zeta": self.zeta,
                "zeta_class": zeta_class(self.zeta),
                "status": pd.Categorical.from_codes(self.status.astype(np.int64),
                                                    categories=names),
                "valid": self.valid,
            }
        )

    def __len__(self) -> int:
        return self.points.shape[0]

    def __repr__(self) -> str:
        kind = "open" if self.period is None else f"periodic in x, period={self.period:g}"
        return f"<VoronoiCells: {len(self)} points ({kind}), {int(self.valid.sum())} valid cells>"


def shape_factors(
    points: ArrayLike,
    period: float | None = None,
    *,
    region: tuple[float, float, float, float] | None = None,
    exclude_within: float = 0.0,
    probe_radius: float | None = None,
) -> np.ndarray:
    """Shape factor ζ = C²/(4πS) of each point's Voronoi cell (paper Eq. (1), spec §6).

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Disk centres (x, y), any length unit.
    period : float, optional
        Box width of a box periodic in x (simulation); ``None`` for an open set
        (experiment).
    region, exclude_within, probe_radius
        Optional measuring region, edge distance and free-space probe radius,
        see `VoronoiCells`.

    Returns
    -------
    ndarray, shape (N,)
        ζ of each cell (dimensionless), NaN for excluded cells: unbounded or
        not determined by the data (see `compare.voronoi`), or outside the region.

    Examples
    --------
    >>> import numpy as np, compare
    >>> rows = [(i + 0.5 * (j % 2), j * np.sqrt(3) / 2) for j in range(12) for i in range(10)]
    >>> z = compare.shape_factors(rows, period=10.0)
    >>> bool(np.allclose(z[~np.isnan(z)], 2 * np.sqrt(3) / np.pi))
    True
    """
    return VoronoiCells(points, period, region=region, exclude_within=exclude_within,
                        probe_radius=probe_radius).zeta
