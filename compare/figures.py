"""Publication figures of the experiment-vs-simulation comparison (issue 6).

Each ``figure_*`` function returns a matplotlib `Figure`; :func:`save_figure`
writes it as a vector PDF and a PNG, atomically (``compare.fileio``). The
basic Voronoi map is ``compare.plots.plot_voronoi_map``; this module adds what
the paper's figures need around it:

- :func:`voronoi_map` / :func:`figure_voronoi_map`: one packing, a scan in mm
  (image orientation, y down, measuring region outlined) or a simulated
  periodic strip in units of L with the fixed bed disks drawn; excluded cells
  grey and hatched (paper Fig. 1 style, Table 1 colours).
- :func:`figure_fig1`: the paper's Fig. 1, a 2×3 panel of Voronoi maps at
  chosen taps (default 2, 8, 15, 30, 50, 70) with one shared legend.
- :func:`figure_zeta_overlay`: P(ζ) of several groups of packings on one axis,
  lines for simulations and symbols for experiments (paper Fig. 6), with a
  pointwise bootstrap band over configurations (``compare.stats.bootstrap_band``).
- :func:`figure_temporal_evolution`: P(ζ) at several taps, one curve per tap
  (paper Figs. 2, 3), one panel per protocol.
- :func:`figure_rho_t`: ρ(t) on a log t axis for one or several runs, the
  schedule switch marked (paper Fig. 4), and the compaction-law fits of
  ``compare.compaction.fit_all`` drawn.
- :func:`figure_detection_overlay`: a crop of a scan with the detected
  circles drawn, for a person to check the detector.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import FuncFormatter, MultipleLocator

from compare import config
from compare.compaction import fit_all
from compare.fileio import atomic_path
from compare.packing_record import Packing, configurations
from compare.plots import plot_voronoi_map
from compare.stats import bootstrap_band
from compare.zeta import zeta_bin_edges, zeta_class_labels, zeta_distribution

__all__ = [
    "STYLE",
    "class_legend_handles",
    "figure_detection_overlay",
    "figure_fig1",
    "figure_rho_t",
    "figure_temporal_evolution",
    "figure_voronoi_map",
    "figure_zeta_overlay",
    "plot_bootstrap_pzeta",
    "save_figure",
    "voronoi_map",
]

#: rc parameters of every figure **(ours)**: 9-pt text, thin frames, vector
#: fonts embedded as TrueType (Type 42: accepted by journals and editable in
#: Illustrator/Inkscape, unlike Type 3). A "tight" bounding box: equal-aspect
#: maps leave empty margins in a fixed-size figure and wide legends would be
#: cut; it costs a second draw (measured 1.8 s -> 2.7 s per 1000-cell map PDF).
STYLE: dict = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 7.5,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.linewidth": 0.7,
    "lines.linewidth": 1.3,
    "pdf.fonttype": 42,
    "svg.fonttype": "none",
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.03,
}

#: Marker cycle of experimental packings (paper Fig. 6: open square, open circle).
_EXP_MARKERS = ("s", "o", "^", "D", "v", "p")
_LINESTYLES = ("-", "--", "-.", ":")


# ---------------------------------------------------------------------------
# Saving
# ---------------------------------------------------------------------------
def save_figure(
    fig: Figure,
    out_dir: str | os.PathLike,
    stem: str,
    formats: Sequence[str] = ("pdf", "png"),
    dpi: int = config.PNG_DPI,
) -> dict[str, Path]:
    """Write ``fig`` as ``<out_dir>/<stem>.<fmt>`` for each format, atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    out_dir : path-like
        Directory (created when missing).
    stem : str
        File name without suffix.
    formats : sequence of str
        Any of ``"pdf"``, ``"png"``, ``"svg"``.
    dpi : int
        Resolution of raster formats, dots per inch.

    Returns
    -------
    dict of str -> Path
        Written file per format.
    """
    if not stem or any(c in stem for c in "/\\"):
        raise ValueError(f"stem must be a plain file name, got {stem!r}.")
    out = {}
    with plt.rc_context(STYLE):
        for fmt in formats:
            if fmt not in ("pdf", "png", "svg"):
                raise ValueError(f"format must be pdf, png or svg, got {fmt!r}.")
            target = Path(out_dir) / f"{stem}.{fmt}"
            with atomic_path(target) as tmp:
                fig.savefig(tmp, format=fmt, dpi=dpi)
            out[fmt] = target
    return out


# ---------------------------------------------------------------------------
# Voronoi maps
# ---------------------------------------------------------------------------
def class_legend_handles(excluded: bool = True) -> list[Patch]:
    """Legend patches of classes G1..G8 (paper Table 1) and of excluded cells."""
    handles = [Patch(facecolor=c, edgecolor="0.3", linewidth=0.5, label=lab)
               for c, lab in zip(config.ZETA_CLASS_COLORS, zeta_class_labels(), strict=True)]
    if excluded:
        handles.append(Patch(facecolor=config.EXCLUDED_FACE_COLOR, edgecolor="0.3",
                             linewidth=0.5, hatch=config.EXCLUDED_HATCH, label="excluded"))
    return handles


def _check_packing(packing, name: str = "packing") -> Packing:
    if not isinstance(packing, Packing):
        raise ValueError(
            f"{name} must be a compare.packing_record.Packing (read_detection, read_gsd or "
            f"packing_from_arrays), got {type(packing).__name__}."
        )
    return packing


def voronoi_map(
    packing: Packing,
    ax: Axes | None = None,
    *,
    legend: bool = True,
    title: str | None = None,
    disks: bool = True,
    show_region: bool = True,
    xlim: tuple[float, float] | None = None,
    linewidth: float = 0.25,
    axes_in_d: bool = False,
) -> Axes:
    """Voronoi map of one packing, cells coloured by paper Table 1 class.

    Parameters
    ----------
    packing : compare.packing_record.Packing
        A scan (drawn in mm, y pointing down as in the image) or a simulated
        packing (periodic strip [0, L) in units of L, y up, with the fixed bed
        disks drawn in dark grey).
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure when omitted.
    legend : bool
        Legend of the classes and of the excluded cells, right of the map.
    title : str, optional
        Default: the label and ρ.
    disks : bool
        Draw the disk outlines (and the bed).
    show_region : bool
        Outline the measuring region of spec §5 (dashed).
    xlim : (float, float), optional
        Show only this x range (units of the packing), e.g. to zoom into a wide strip.
    linewidth : float
        Width of cell edges and disk outlines, points.
    axes_in_d : bool
        Label the axes in disk diameters instead of the packing's unit, so a
        scan (mm) and a simulated strip (L) are read on one scale side by side.

    Returns
    -------
    matplotlib.axes.Axes
    """
    pk = _check_packing(packing)
    cells = pk.cells
    dia = None
    if disks:
        dia = pk.diameters if pk.diameters is not None else pk.diameter
    if title is None:
        title = f"{pk.label}  (ρ = {pk.rho:.3f})" if math.isfinite(pk.rho) else pk.label
    with plt.rc_context(STYLE):
        if ax is None:
            size = (7.0, 2.9) if pk.period is not None else (5.6, 4.6)
            _, ax = plt.subplots(figsize=size, layout="constrained")
        plot_voronoi_map(cells, ax=ax, diameter=dia, units=pk.unit, legend=False,
                         title=title, linewidth=linewidth)
        d = pk.diameter
        if pk.kind == "sim" and pk.bed_x is not None and pk.bed_x.size:
            per = pk.period or 1.0
            bx = np.concatenate([pk.bed_x - per, pk.bed_x, pk.bed_x + per])
            ax.add_collection(EllipseCollection(
                np.full(bx.size, d), np.full(bx.size, d), 0.0, units="xy",
                offsets=np.c_[bx, np.zeros(bx.size)], offset_transform=ax.transData,
                facecolors="0.25", edgecolors="0.1", linewidths=linewidth))
            ax.axhspan(-d, 0.0, color="0.55", zorder=0.5, lw=0)
            top = float(pk.centers[:, 1].max()) + d
            ax.set_ylim(-0.75 * d, top)
        if show_region and pk.region is not None:
            x0, x1, y0, y1 = pk.region
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--",
                                   lw=0.9, ec="0.05", zorder=5))
        if pk.kind == "exp":
            lo, hi = ax.get_ylim()
            if lo < hi:
                ax.set_ylim(hi, lo)  # image orientation: y down
        if xlim is not None:
            ax.set_xlim(*xlim)
        if axes_in_d:
            in_d = FuncFormatter(lambda v, _pos: f"{v / d:g}")
            ax.xaxis.set_major_formatter(in_d)
            ax.yaxis.set_major_formatter(in_d)
            ax.xaxis.set_major_locator(MultipleLocator(_tick_step(ax.get_xlim(), d)))
            ax.yaxis.set_major_locator(MultipleLocator(_tick_step(ax.get_ylim(), d)))
            ax.set_xlabel(f"x [d = {d:.4g} {pk.unit}]")
            ax.set_ylabel("y [d]")
        if legend:
            ax.legend(handles=class_legend_handles(), loc="upper left",
                      bbox_to_anchor=(1.01, 1.0), frameon=False, handlelength=1.4,
                      borderaxespad=0.0)
    return ax


def _tick_step(lim: tuple[float, float], d: float) -> float:
    """A tick spacing of 1, 2, 5, 10, 20 ... diameters giving about five ticks over ``lim``."""
    span = abs(lim[1] - lim[0]) / d
    for step in (1, 2, 5, 10, 20, 50, 100, 200, 500):
        if span / step <= 8:
            return step * d
    return 1000 * d


def figure_voronoi_map(packing: Packing, **kwargs) -> Figure:
    """A figure holding :func:`voronoi_map` of one packing (kwargs passed on)."""
    return voronoi_map(packing, **kwargs).figure


def figure_fig1(
    packings: Sequence[Packing] | Mapping[int, Packing],
    taps: Sequence[int] = config.FIG1_TAPS,
    *,
    suptitle: str | None = None,
    xlim: tuple[float, float] | None = None,
) -> Figure:
    """The paper's Fig. 1: Voronoi maps of one run at six taps, a 2×3 panel.

    Parameters
    ----------
    packings : sequence of Packing or mapping tap -> Packing
        Simulated packings of one run; those at ``taps`` are drawn (each
        ``Packing.frame`` is its tap).
    taps : sequence of int
        Exactly six taps, panels (a)-(f) (paper Fig. 1: 2, 8, 15, 30, 50, 70).
    suptitle : str, optional
        Figure title (e.g. material and ξ).
    xlim : (float, float), optional
        x range of every panel, units of L (default the whole period).

    Returns
    -------
    Figure
        Six map axes (``fig.axes[:6]``) and one shared class legend below.
    """
    taps = [int(t) for t in taps]
    if len(taps) != 6:
        raise ValueError(f"taps must list six taps for the 2x3 panel, got {taps}.")
    if isinstance(packings, Mapping):
        by_tap = {int(k): _check_packing(v, f"packings[{k}]") for k, v in packings.items()}
    else:
        by_tap = {}
        for i, p in enumerate(packings):
            _check_packing(p, f"packings[{i}]")
            if p.frame is None:
                raise ValueError(f"packings[{i}] ({p.label}) has no tap (frame is None).")
            by_tap[int(p.frame)] = p
    missing = [t for t in taps if t not in by_tap]
    if missing:
        raise ValueError(
            f"no packing at tap(s) {missing}; available taps: {sorted(by_tap)[:20]}."
        )
    with plt.rc_context(STYLE):
        first = by_tap[taps[0]]
        width = (xlim[1] - xlim[0]) if xlim else (first.period or np.ptp(first.centers[:, 0]))
        height = float(max(np.ptp(by_tap[t].centers[:, 1]) for t in taps)) + 2 * first.diameter
        panel_w = 3.6
        panel_h = max(1.2, panel_w * height / width)
        fig, axes = plt.subplots(2, 3, figsize=(3 * panel_w + 0.3, 2 * panel_h + 1.3),
                                 layout="constrained", sharex=True, sharey=True)
        for k, (ax, t) in enumerate(zip(axes.ravel(), taps, strict=True)):
            pk = by_tap[t]
            voronoi_map(pk, ax=ax, legend=False, show_region=False, xlim=xlim, linewidth=0.15,
                        title=f"({'abcdef'[k]}) t = {t}, ρ = {pk.rho:.3f}")
            if k % 3:
                ax.set_ylabel("")
            if k < 3:
                ax.set_xlabel("")
        fig.legend(handles=class_legend_handles(), loc="outside lower center", ncol=5,
                   frameon=False, handlelength=1.2, columnspacing=1.0)
        if suptitle:
            fig.suptitle(suptitle)
    return fig


# ---------------------------------------------------------------------------
# P(ζ)
# ---------------------------------------------------------------------------
def _plot_edges(width: float = config.ZETA_PLOT_BIN_WIDTH) -> np.ndarray:
    """Bin edges of the figures' P(ζ): 1.0-1.6 on the analysis grid, class edges included."""
    return zeta_bin_edges(1.0, 1.6, width)


def _zeta_configs(item, name: str, frames_independent: bool = False) -> list[np.ndarray]:
    """A group of configurations as a list of finite ζ arrays.

    Packings are pooled per independent run (``compare.packing_record.configurations``):
    the frames of one simulated run make one configuration unless
    ``frames_independent``. ζ arrays are taken as configurations as given.
    """
    if isinstance(item, Packing):
        item = [item]
    elif isinstance(item, np.ndarray) and item.ndim == 1:
        item = [item]
    item = list(item)
    if item and all(isinstance(c, Packing) for c in item):
        item, _ = configurations(item, frames_independent=frames_independent)
    out = []
    for i, c in enumerate(item):
        z = c.zeta if isinstance(c, Packing) else np.asarray(c, dtype=float)
        z = z[np.isfinite(z)]
        if z.size == 0:
            raise ValueError(f"{name}[{i}] has no valid ζ values.")
        out.append(z)
    if not out:
        raise ValueError(f"{name} holds no configurations.")
    return out


def _group_kind(item) -> str | None:
    if isinstance(item, Packing):
        return item.kind
    try:
        kinds = {c.kind for c in item if isinstance(c, Packing)}
    except TypeError:
        return None
    return kinds.pop() if len(kinds) == 1 else None


def plot_bootstrap_pzeta(
    ax: Axes,
    configs: Sequence[np.ndarray],
    *,
    kind: str = "sim",
    label: str | None = None,
    color=None,
    marker: str = "s",
    linestyle: str = "-",
    band: bool = True,
    bins: np.ndarray | None = None,
    n_boot: int = config.N_BOOT_BAND,
    seed: int = config.REPORT_SEED,
) -> dict:
    """Draw one group's P(ζ) into ``ax``: a line (sim) or symbols (exp), with a band.

    Parameters
    ----------
    ax : Axes
    configs : sequence of ndarray
        ζ (dimensionless) of each configuration of the group.
    kind : {"sim", "exp"}
        Line or open symbols (paper Fig. 6).
    label, color, marker, linestyle
        Style.
    band : bool
        With ≥ 2 configurations, the pointwise 95 % bootstrap band over
        configurations (``compare.stats.bootstrap_band``): a shaded band for
        lines, error bars for symbols.
    bins : ndarray, optional
        Bin edges (default: width ``ZETA_PLOT_BIN_WIDTH`` on the grid from 1.0,
        every class edge of paper Table 1 a bin edge; ``compare.zeta.zeta_bin_edges``).
    n_boot, seed
        Bootstrap replicates and seed.

    Returns
    -------
    dict
        ``centers``, ``p`` (pooled P(ζ)), ``low``, ``high`` (None without band), ``n``.
    """
    edges = _plot_edges() if bins is None else np.asarray(bins, dtype=float)
    pooled = np.concatenate(configs)
    dist = zeta_distribution(pooled, bins=edges)
    centers, p = dist.centers, dist.density
    low = high = None
    if band and len(configs) >= 2:
        bb = bootstrap_band(configs, bins=edges, n_boot=n_boot, seed=seed)
        low, high = bb.low, bb.high
    nconf = len(configs)
    text = f"{label} ({nconf} conf., {dist.n} cells)" if label else None
    show = p > 0
    if kind == "exp":
        line = ax.plot(centers[show], p[show], ls="none", marker=marker, mfc="none", ms=4.5,
                       mew=1.0, color=color, label=text, zorder=4)[0]
        if low is not None:
            ax.errorbar(centers[show], p[show],
                        yerr=[np.maximum(p - low, 0)[show], np.maximum(high - p, 0)[show]],
                        ls="none", color=line.get_color(), elinewidth=0.7, capsize=1.5,
                        zorder=3)
    else:
        # a line through the bin centres, zero outside the data
        line = ax.plot(centers, p, ls=linestyle, color=color, label=text, zorder=3)[0]
        if low is not None:
            ax.fill_between(centers, low, high, color=line.get_color(), alpha=0.22, lw=0,
                            zorder=2)
    return {"centers": centers, "p": p, "low": low, "high": high, "n": dist.n}


def _decorate_pzeta(ax: Axes, zrange=config.ZETA_PLOT_RANGE, references: bool = True) -> None:
    ax.set_xlim(*zrange)
    if references:
        # regular hexagon, pentagon and square (paper §3) as ticks of the top axis,
        # so that their labels never collide with the curves or the legend
        refs = [(z, name) for z, name in ((config.ZETA_HEXAGON, "hexagon"),
                                          (config.ZETA_PENTAGON, "pentagon"),
                                          (config.ZETA_SQUARE, "square"))
                if zrange[0] < z < zrange[1]]
        for z, _ in refs:
            ax.axvline(z, color="0.6", lw=0.6, ls=":", zorder=1)
        top = ax.secondary_xaxis("top")
        top.set_xticks([z for z, _ in refs], labels=[n for _, n in refs], fontsize=7,
                       color="0.35")
        top.tick_params(length=2, pad=1)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("shape factor ζ")
    ax.set_ylabel("P(ζ)")


def figure_zeta_overlay(
    groups: Mapping[str, Packing | Sequence],
    kinds: Mapping[str, str] | None = None,
    *,
    band: bool = True,
    title: str | None = None,
    zrange: tuple[float, float] = config.ZETA_PLOT_RANGE,
    ax: Axes | None = None,
    n_boot: int = config.N_BOOT_BAND,
    seed: int = config.REPORT_SEED,
    frames_independent: bool = False,
) -> Figure:
    """P(ζ) of several groups on one axis (paper Fig. 6 style).

    Parameters
    ----------
    groups : mapping label -> Packing, sequence of Packing, or sequence of ζ arrays
        One group per curve; a group of several configurations (e.g. the
        simulated packings matched to a scan's density) is pooled, and its
        band is a bootstrap over the configurations. A configuration is one
        independent run: packings (frames) of one run are pooled into one
        (``compare.packing_record.configurations``); ζ arrays are taken as
        configurations as given.
    kinds : mapping label -> {"sim", "exp"}, optional
        Line (sim) or symbols (exp); default: the packings' kind, else "sim".
    band : bool
        Draw bootstrap bands / error bars for groups of ≥ 2 configurations.
    title : str, optional
    zrange : (float, float)
        ζ axis range.
    ax : Axes, optional
        Draw into this axes instead of a new figure.
    n_boot, seed
        Bootstrap replicates and seed.
    frames_independent : bool
        Count every packing as a configuration, even frames of one run.

    Returns
    -------
    Figure
    """
    if not isinstance(groups, Mapping) or not groups:
        raise ValueError("groups must be a non-empty mapping label -> packings.")
    with plt.rc_context(STYLE):
        if ax is None:
            _, ax = plt.subplots(figsize=(5.2, 3.6), layout="constrained")
        i_exp = i_sim = 0
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, (label, item) in enumerate(groups.items()):
            kind = (kinds or {}).get(label) or _group_kind(item) or "sim"
            if kind not in ("sim", "exp"):
                raise ValueError(f"kind of {label!r} must be 'sim' or 'exp', got {kind!r}.")
            configs = _zeta_configs(item, f"groups[{label!r}]", frames_independent)
            if kind == "exp":
                style = {"marker": _EXP_MARKERS[i_exp % len(_EXP_MARKERS)]}
                i_exp += 1
            else:
                style = {"linestyle": _LINESTYLES[i_sim % len(_LINESTYLES)]}
                i_sim += 1
            plot_bootstrap_pzeta(ax, configs, kind=kind, label=label,
                                 color=colors[k % len(colors)], band=band, n_boot=n_boot,
                                 seed=seed, **style)
        _decorate_pzeta(ax, zrange)
        ax.legend(frameon=False, loc="upper right")
        if title:
            ax.set_title(title)
    return ax.figure


def figure_temporal_evolution(
    panels: Mapping[str, Mapping[int, Packing | Sequence]],
    *,
    zrange: tuple[float, float] = config.ZETA_PLOT_RANGE,
    cmap: str = "viridis",
    suptitle: str | None = None,
) -> Figure:
    """Temporal evolution of P(ζ), one curve per tap (paper Figs. 2 and 3).

    Parameters
    ----------
    panels : mapping title -> (mapping tap -> packings)
        One panel per protocol, e.g. ``{"(a) ξ = 3 %": {2: [...], 30: [...]}}``;
        each tap's packings (one per independent run) are pooled.
    zrange : (float, float)
        ζ axis range.
    cmap : str
        Colour map running over the taps (early = dark).
    suptitle : str, optional

    Returns
    -------
    Figure
        One axes per panel, side by side.
    """
    if not isinstance(panels, Mapping) or not panels:
        raise ValueError("panels must be a non-empty mapping title -> {tap: packings}.")
    with plt.rc_context(STYLE):
        n = len(panels)
        fig, axes = plt.subplots(1, n, figsize=(4.3 * n, 3.3), layout="constrained",
                                 sharey=True, squeeze=False)
        cm = plt.get_cmap(cmap)
        for ax, (title, by_tap) in zip(axes[0], panels.items(), strict=True):
            if not isinstance(by_tap, Mapping) or not by_tap:
                raise ValueError(f"panel {title!r} must map taps to packings.")
            taps = sorted(int(t) for t in by_tap)
            for j, t in enumerate(taps):
                configs = _zeta_configs(by_tap[t], f"panels[{title!r}][{t}]")
                color = cm(0.9 * j / max(len(taps) - 1, 1))
                res = plot_bootstrap_pzeta(ax, configs, kind="sim", color=color, band=False)
                ax.lines[-1].set_label(f"t = {t}  (n = {res['n']})")
            _decorate_pzeta(ax, zrange, references=True)
            ax.set_title(title)
            ax.legend(frameon=False, loc="upper right")
        for ax in axes[0][1:]:
            ax.set_ylabel("")
        if suptitle:
            fig.suptitle(suptitle)
    return fig


# ---------------------------------------------------------------------------
# ρ(t)
# ---------------------------------------------------------------------------
def _as_curve(item, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(t, mean ρ, standard error or None) from a table, a list of tables or (t, ρ)."""
    if isinstance(item, pd.DataFrame):
        tables = [item]
    elif isinstance(item, (list, tuple)) and item and all(isinstance(x, pd.DataFrame)
                                                          for x in item):
        tables = list(item)
    elif isinstance(item, (list, tuple)) and len(item) == 2:
        t = np.asarray(item[0], dtype=float)
        r = np.asarray(item[1], dtype=float)
        if t.shape != r.shape or t.ndim != 1:
            raise ValueError(f"{name}: t and ρ must be 1-D arrays of one length.")
        return t, r, None
    else:
        raise ValueError(
            f"{name} must be a per-tap table (columns tap, rho), a list of such tables "
            "(an ensemble), or a pair (t, rho)."
        )
    frames = []
    for k, tb in enumerate(tables):
        if not {"tap", "rho"} <= set(tb.columns):
            raise ValueError(f"{name}[{k}] lacks the columns tap and rho.")
        tb = tb[["tap", "rho"]]
        if "attempt" in tables[k].columns:  # density matching: last attempt only
            tb = tables[k][tables[k]["attempt"] == tables[k]["attempt"].max()][["tap", "rho"]]
        frames.append(tb.assign(run=k))
    allr = pd.concat(frames)
    g = allr.groupby("tap")["rho"]
    t = g.mean().index.to_numpy(dtype=float)
    mean = g.mean().to_numpy()
    sem = (g.std(ddof=1) / np.sqrt(g.count())).to_numpy() if len(tables) > 1 else None
    return t, mean, sem


def figure_rho_t(
    runs: Mapping[str, object],
    *,
    switch: int | Mapping[str, int] | None = None,
    switch_label: str | Mapping[str, str] | None = None,
    fit: bool = True,
    laws: Sequence[str] | None = None,
    title: str | None = None,
    mark_equal_density: float | None = None,
) -> tuple[Figure, dict[str, pd.DataFrame]]:
    """ρ(t) on a logarithmic tap axis (paper Fig. 4), with compaction-law fits.

    Parameters
    ----------
    runs : mapping label -> table, list of tables, or (t, ρ)
        Per-tap tables of ``granular.tapping.run`` (columns ``tap``, ``rho``);
        a list of tables (an ensemble) is averaged per tap and drawn with its
        standard error.
    switch : int or mapping label -> int, optional
        Tap t_w after which the schedule changes; marked with a vertical line.
    switch_label : str or mapping, optional
        Text at the switch, e.g. ``"ξ: 3 % → 0.5 %"``.
    fit : bool
        Fit ``compare.compaction.fit_all`` to each run (t ≥ 1; only t ≤ t_w
        when the run switches, the relaxation at constant ξ) and draw every
        successful law; the legend gives each law's ΔAIC.
    laws : sequence of str, optional
        Laws to fit (default all three).
    title : str, optional
    mark_equal_density : float, optional
        Draw a horizontal line at this ρ (paper Fig. 4: ρ(t_w) = 0.828).

    Returns
    -------
    (Figure, dict label -> DataFrame)
        The figure and each run's ``fit_all`` table (empty dict entries for
        runs too short to fit).
    """
    if not isinstance(runs, Mapping) or not runs:
        raise ValueError("runs must be a non-empty mapping label -> per-tap table.")
    law_styles = {"inverse_log": ":", "stretched_exp": "--", "mittag_leffler": "-."}
    fits: dict[str, pd.DataFrame] = {}
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(5.4, 3.7), layout="constrained")
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, (label, item) in enumerate(runs.items()):
            t, rho, sem = _as_curve(item, f"runs[{label!r}]")
            keep = (t >= 1) & np.isfinite(rho)
            t, rho = t[keep], rho[keep]
            sem = None if sem is None else sem[keep]
            color = colors[k % len(colors)]
            tw = switch.get(label) if isinstance(switch, Mapping) else switch
            ax.plot(t, rho, marker="o", ms=2.5, lw=1.0, color=color, label=label, zorder=3)
            if sem is not None and np.any(np.isfinite(sem)):
                ax.fill_between(t, rho - sem, rho + sem, color=color, alpha=0.2, lw=0)
            if tw is not None:
                ax.axvline(tw, color=color, lw=0.8, ls="--", alpha=0.8)
                txt = switch_label.get(label) if isinstance(switch_label, Mapping) else \
                    switch_label
                if txt:
                    ax.text(tw, 0.03 + 0.07 * k, f" {txt}", color=color, fontsize=7,
                            transform=ax.get_xaxis_transform())
            if not fit:
                continue
            sel = t <= tw if tw is not None else np.ones_like(t, dtype=bool)
            if sel.sum() < 8:
                fits[label] = pd.DataFrame()
                continue
            try:
                table = fit_all(t[sel], rho[sel], sigma=None if sem is None or not np.all(
                    sem[sel] > 0) else sem[sel], laws=laws)
            except (ValueError, RuntimeError):
                fits[label] = pd.DataFrame()
                continue
            fits[label] = table
            tt = np.geomspace(t[sel].min(), t[sel].max(), 200)
            for law, row in table.iterrows():
                if not row["success"]:
                    continue
                ax.plot(tt, row["fit"].predict(tt), color=color, lw=0.9,
                        ls=law_styles.get(law, "-"), alpha=0.9,
                        label=f"  {law.replace('_', ' ')} (ΔAIC {row['delta_aic']:.1f})")
        if mark_equal_density is not None:
            ax.axhline(mark_equal_density, color="0.4", lw=0.7, ls=":")
        ax.set_xscale("log")
        ax.set_xlabel("t (taps)")
        ax.set_ylabel("packing fraction ρ")
        ax.legend(frameon=False, loc="lower right", fontsize=6.5)
        if title:
            ax.set_title(title)
    return fig, fits


# ---------------------------------------------------------------------------
# Detection overlay
# ---------------------------------------------------------------------------
def figure_detection_overlay(
    image: np.ndarray,
    disks: pd.DataFrame,
    *,
    center_px: tuple[float, float] | None = None,
    crop_d: float = config.OVERLAY_CROP_D,
    truth: pd.DataFrame | None = None,
    title: str | None = None,
) -> Figure:
    """A crop of a scan with the detected circles drawn (detector check).

    Parameters
    ----------
    image : ndarray, shape (rows, columns)
        Grey scan.
    disks : pandas.DataFrame
        Detection table (columns ``x_px, y_px, r_px``, optional ``edge``).
    center_px : (float, float), optional
        Crop centre (x, y) in px; default the image centre.
    crop_d : float
        Side of the square crop, in median disk diameters.
    truth : pandas.DataFrame, optional
        True circles (``x_px, y_px, r_px``), drawn dashed for comparison.
    title : str, optional

    Returns
    -------
    Figure
        Detected circles in green (edge disks orange), centres as "+".
    """
    img = np.asarray(image)
    if img.ndim != 2 or img.size == 0:
        raise ValueError(f"image must be a non-empty 2-D grey array, got shape {img.shape}.")
    need = {"x_px", "y_px", "r_px"}
    if not isinstance(disks, pd.DataFrame) or not need <= set(disks.columns):
        raise ValueError("disks must be a detection table with columns x_px, y_px, r_px.")
    if len(disks) == 0:
        raise ValueError("disks is empty: nothing to draw.")
    rows, cols = img.shape
    r_med = float(disks["r_px"].median())
    half = 0.5 * crop_d * 2 * r_med
    cx, cy = center_px if center_px is not None else (0.5 * (cols - 1), 0.5 * (rows - 1))
    x0, x1 = int(max(0, cx - half)), int(min(cols, cx + half))
    y0, y1 = int(max(0, cy - half)), int(min(rows, cy + half))
    crop = img[y0:y1, x0:x1]
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(4.8, 4.8 * (y1 - y0) / max(x1 - x0, 1) + 0.3),
                               layout="constrained")
        ax.imshow(crop, cmap="gray", extent=(x0 - 0.5, x1 - 0.5, y1 - 0.5, y0 - 0.5),
                  interpolation="nearest")
        sel = disks[(disks.x_px > x0 - r_med) & (disks.x_px < x1 + r_med)
                    & (disks.y_px > y0 - r_med) & (disks.y_px < y1 + r_med)]
        edge = sel["edge"].astype(bool).to_numpy() if "edge" in sel else np.zeros(len(sel), bool)
        for flag, col in ((False, "#00e000"), (True, "#ff9900")):
            s = sel[edge == flag]
            if len(s):
                ax.add_collection(EllipseCollection(
                    2 * s.r_px.to_numpy(), 2 * s.r_px.to_numpy(), 0.0, units="xy",
                    offsets=s[["x_px", "y_px"]].to_numpy(), offset_transform=ax.transData,
                    facecolors="none", edgecolors=col, linewidths=0.9))
                ax.plot(s.x_px, s.y_px, "+", color=col, ms=4, mew=0.8)
        if truth is not None:
            t = truth[(truth.x_px > x0 - r_med) & (truth.x_px < x1 + r_med)
                      & (truth.y_px > y0 - r_med) & (truth.y_px < y1 + r_med)]
            ax.add_collection(EllipseCollection(
                2 * t.r_px.to_numpy(), 2 * t.r_px.to_numpy(), 0.0, units="xy",
                offsets=t[["x_px", "y_px"]].to_numpy(), offset_transform=ax.transData,
                facecolors="none", edgecolors="#ff3030", linewidths=0.6, linestyles="--"))
        ax.set_xlim(x0 - 0.5, x1 - 0.5)
        ax.set_ylim(y1 - 0.5, y0 - 0.5)
        ax.set_xlabel("x [px]")
        ax.set_ylabel("y [px]")
        handles = [Patch(facecolor="none", edgecolor="#00e000", label="detected"),
                   Patch(facecolor="none", edgecolor="#ff9900", label="detected (edge)")]
        if truth is not None:
            handles.append(Patch(facecolor="none", edgecolor="#ff3030", ls="--", label="truth"))
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.09), ncol=3,
                  frameon=False)
        ax.set_title(title or f"detection check: {len(sel)} disks in a {crop_d:g} d crop")
    return fig
