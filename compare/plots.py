"""Figures of the shared analysis: Voronoi maps coloured by ζ class, P(ζ).

Matplotlib only. Every function draws into ``ax`` (a new figure when omitted)
and returns the Axes; save with ``ax.figure.savefig`` through
`compare.fileio.atomic_path`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection, PolyCollection
from matplotlib.patches import Patch
from numpy.typing import ArrayLike

from compare import config
from compare.voronoi import VoronoiCells
from compare.zeta import ZetaDistribution, zeta_class, zeta_class_labels, zeta_distribution

__all__ = ["plot_voronoi_map", "plot_zeta_distribution"]


def _new_axes(ax: Axes | None, figsize: tuple[float, float]) -> Axes:
    if ax is not None:
        return ax
    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def plot_voronoi_map(
    cells_or_points: VoronoiCells | ArrayLike,
    period: float | None = None,
    *,
    ax: Axes | None = None,
    diameter: float | ArrayLike | None = None,
    units: str = "",
    legend: bool = True,
    title: str | None = None,
    edge_color: str = "0.35",
    linewidth: float = 0.3,
) -> Axes:
    """Voronoi map with cells coloured by their paper Table 1 class (Fig. 1 style).

    Parameters
    ----------
    cells_or_points : VoronoiCells or array_like, shape (N, 2)
        Computed cells, or disk centres (then ``VoronoiCells(points, period)``
        is computed with default options).
    period : float, optional
        Box width of an x-periodic box when points are given (ignored for
        `VoronoiCells`, which carry their own). Periodic maps show [0, L) in x
        with the cells that cross x = 0 or x = L drawn on both sides.
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure when omitted.
    diameter : float or array_like (N,), optional
        Disk diameter(s), units of the points: draws the disks as outlines.
    units : str
        Length unit for the axis labels (e.g. ``"mm"``, ``"L"``).
    legend : bool
        Add the legend of classes G1..G8 with their ζ ranges and the excluded cells.
    title : str, optional
    edge_color, linewidth
        Style of the cell edges.

    Returns
    -------
    matplotlib.axes.Axes
        Excluded cells (NaN ζ) are light grey and hatched; unbounded cells are
        cut at the padded data bounding box.
    """
    cells = (cells_or_points if isinstance(cells_or_points, VoronoiCells)
             else VoronoiCells(cells_or_points, period))
    per = cells.period
    ax = _new_axes(ax, (8.0, 4.0) if per is not None else (6.0, 6.0))
    polys = cells.cell_polygons()
    cls = zeta_class(cells.zeta)
    pts = cells.points
    shifts = [0.0]
    if per is not None:
        base = -np.floor(pts[:, 0] / per) * per  # bring each point into [0, L)
        shifts = [-per, 0.0, per]
    else:
        base = np.zeros(len(pts))
    valid_polys, valid_colors, excl_polys = [], [], []
    for i, poly in enumerate(polys):
        if len(poly) < 3:
            continue
        for s in shifts:
            q = poly + np.array([base[i] + s, 0.0])
            if per is not None and (q[:, 0].max() < 0.0 or q[:, 0].min() > per):
                continue
            if cls[i] > 0:
                valid_polys.append(q)
                valid_colors.append(config.ZETA_CLASS_COLORS[cls[i] - 1])
            else:
                excl_polys.append(q)
    if excl_polys:
        ax.add_collection(PolyCollection(excl_polys, facecolors=config.EXCLUDED_FACE_COLOR,
                                         edgecolors=edge_color, linewidths=linewidth,
                                         hatch=config.EXCLUDED_HATCH))
    if valid_polys:
        ax.add_collection(PolyCollection(valid_polys, facecolors=valid_colors,
                                         edgecolors=edge_color, linewidths=linewidth))
    xy = pts + np.c_[base, np.zeros(len(pts))]
    if diameter is not None:
        dia = np.broadcast_to(np.asarray(diameter, dtype=float), (len(pts),))
        centers = [xy + np.array([s, 0.0]) for s in shifts]
        ax.add_collection(EllipseCollection(
            np.tile(dia, len(shifts)), np.tile(dia, len(shifts)), 0.0, units="xy",
            offsets=np.concatenate(centers), offset_transform=ax.transData,
            facecolors="none", edgecolors="0.15", linewidths=0.4))
    pad = 0.5 * cells.spacing
    if per is not None:
        ax.set_xlim(0.0, per)
    else:
        ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    unit = f" [{units}]" if units else ""
    ax.set_xlabel(f"x{unit}")
    ax.set_ylabel(f"y{unit}")
    if title:
        ax.set_title(title)
    if legend:
        handles = [Patch(facecolor=c, edgecolor="0.3", label=lab)
                   for c, lab in zip(config.ZETA_CLASS_COLORS, zeta_class_labels(), strict=True)]
        handles.append(Patch(facecolor=config.EXCLUDED_FACE_COLOR, edgecolor="0.3",
                             hatch=config.EXCLUDED_HATCH, label="excluded (boundary)"))
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  fontsize="small", frameon=False)
    return ax


def plot_zeta_distribution(
    data: ArrayLike | ZetaDistribution | Mapping[str, ArrayLike | ZetaDistribution]
    | Sequence[ZetaDistribution],
    *,
    ax: Axes | None = None,
    bins: int | ArrayLike | None = None,
    class_edges: bool = True,
    references: bool = True,
    **plot_kwargs,
) -> Axes:
    """P(ζ), normalised to unit integral (spec §6; paper Figs. 2-6 style).

    Parameters
    ----------
    data : array_like of ζ, ZetaDistribution, or a mapping label -> either
        One curve, or one curve per entry (NaNs are dropped; distributions are
        computed with `compare.zeta_distribution` and ``bins``).
    ax : matplotlib Axes, optional
    bins : passed to `compare.zeta_distribution` for raw ζ arrays.
    class_edges : bool
        Mark the class edges of paper Table 1 with thin dotted lines.
    references : bool
        Mark the regular hexagon (2√3/π) and square (4/π).
    **plot_kwargs
        Passed to ``ax.plot`` for every curve.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _new_axes(ax, (6.0, 4.0))
    if isinstance(data, Mapping):
        items = list(data.items())
    elif isinstance(data, Sequence) and data and isinstance(data[0], ZetaDistribution):
        items = [(None, d) for d in data]
    else:
        items = [(None, data)]
    zmax = 1.2
    for label, item in items:
        dist = item if isinstance(item, ZetaDistribution) else zeta_distribution(item, bins=bins)
        ax.plot(dist.centers, dist.density, label=label if label is None else
                f"{label} (n = {dist.n})", **plot_kwargs)
        if dist.n:
            nz = np.flatnonzero(dist.counts)
            zmax = max(zmax, float(dist.edges[nz[-1] + 1]))
    if class_edges:
        for e in config.ZETA_CLASS_EDGES:
            ax.axvline(e, color="0.7", lw=0.6, ls=":")
    if references:
        ax.axvline(config.ZETA_HEXAGON, color="0.4", lw=0.8, ls="--")
        ax.text(config.ZETA_HEXAGON, 0.98, " hexagon", transform=ax.get_xaxis_transform(),
                va="top", ha="left", fontsize="small", color="0.3")
        ax.axvline(config.ZETA_SQUARE, color="0.4", lw=0.8, ls="--")
        ax.text(config.ZETA_SQUARE, 0.98, " square", transform=ax.get_xaxis_transform(),
                va="top", ha="left", fontsize="small", color="0.3")
    ax.set_xlim(1.05, max(1.32, min(zmax, 1.6)))
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("ζ")
    ax.set_ylabel("P(ζ)")
    if any(label is not None for label, _ in items):
        ax.legend(frameon=False)
    return ax
