"""The figures of the comparison report: which are drawn, their captions and file names.

:func:`make_figures` chooses the figures that the packings allow, draws them
with :mod:`compare.figures` and saves each as vector PDF + PNG (atomically,
``compare.figures.save_figure``) under one directory:

- ``pzeta_overlay``: P(ζ) of every group (paper Fig. 6), always;
- ``pzeta_temporal``: P(ζ) per tap (paper Figs. 2, 3), with several taps;
- ``fig1_<run>``: Voronoi maps at six taps of a trajectory (paper Fig. 1), with ≥ 6 taps;
- ``rho_t``: ρ(t) with the compaction-law fits (paper Fig. 4), with ρ(t) tables;
- ``detection_<scan>``: a crop of each scan with its detected circles, when the
  image named in the detection sidecar can be read;
- ``map_<packing>``: Voronoi maps of every scan and of the first packing of
  each simulated group.

The report's HTML (:mod:`compare.report_html`) embeds the PNGs with the captions
returned here; the compaction-law fits of the ρ(t) figure go into the summary
(:func:`compare.report_summary.summarize`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import cv2
import matplotlib.pyplot as plt
import pandas as pd

from compare import figures
from compare.packing_record import Packing, display_paths

__all__ = ["ReportFigure", "make_figures"]


class ReportFigure(NamedTuple):
    """One saved figure of the report.

    Attributes
    ----------
    stem : str
        File name without suffix (``pzeta_overlay``, ``map_scan_a`` ...).
    caption : str
        Caption shown under the figure in the HTML report (plain text).
    paths : dict of str -> Path
        ``{"pdf": path, "png": path}`` as written by ``compare.figures.save_figure``.
    """

    stem: str
    caption: str
    paths: dict


def _safe_stem(text: str) -> str:
    """``text`` with every non-alphanumeric character replaced by ``_`` (file names)."""
    return "".join(c if c.isalnum() else "_" for c in text)


def make_figures(
    packings: Sequence[Packing],
    groups: Mapping[str, list[Packing]],
    out_dir: Path,
    taps: Sequence[int] | None,
    rho_runs: Mapping[str, pd.DataFrame] | None,
    max_maps: int,
    *,
    frames_independent: bool = False,
) -> tuple[list[ReportFigure], dict[str, pd.DataFrame]]:
    """Draw and save the figures of the report.

    Parameters
    ----------
    packings : sequence of Packing
        Every packing of the report, in the order given.
    groups : mapping str -> list of Packing
        The groups of :func:`compare.report_summary.group_packings`.
    out_dir : Path
        Directory of the figure files (created).
    taps : sequence of int or None
        Taps taken from the trajectories: more than one distinct tap draws the
        temporal evolution, six or more the paper-Fig.-1 panels (of at most
        two trajectories).
    rho_runs : mapping label -> DataFrame, or None
        ρ(t) of the simulated runs (columns ``tap``, ``rho``; ρ dimensionless,
        taps counted from 0) for the ρ(t) figure and its compaction-law fits.
    max_maps : int
        Most Voronoi maps drawn, and most detection checks.
    frames_independent : bool
        False (default): the P(ζ) bands resample independent runs (the frames
        of one run pooled); True: they resample frames, and the caption says so.

    Returns
    -------
    figures : list of ReportFigure
        The saved figures in the order they are shown.
    fits : dict label -> DataFrame
        ``compare.compaction.fit_all`` table of each ρ(t) run (empty without
        ``rho_runs``).
    """
    made: list[ReportFigure] = []

    def keep(fig, stem, caption):
        paths = figures.save_figure(fig, out_dir, stem)
        plt.close(fig)
        made.append(ReportFigure(stem, caption, paths))

    # P(ζ) overlay of the groups (paper Fig. 6); bands over independent runs
    unit = "frames (as if independent)" if frames_independent else "independent runs"
    fig = figures.figure_zeta_overlay(
        {f"{k}": v for k, v in groups.items()},
        title=f"P(ζ); bands: 95 % bootstrap over {unit}",
        frames_independent=frames_independent)
    keep(fig, "pzeta_overlay",
         "P(ζ) of every group (paper Fig. 6 style): symbols for scans, lines for simulated "
         "packings; error bars and bands are pointwise 95 % intervals of a bootstrap over "
         + ("whole packings, each frame counted as independent at the user's request "
            "(frames of one trajectory are correlated: the bands are too narrow)"
            if frames_independent else
            "independent runs, the frames of one run pooled (only for groups of ≥ 2 runs)")
         + "; bins of 0.005 with every class edge of paper Table 1 a bin edge.")
    # temporal evolution when several taps were taken from the trajectories
    sims = [p for p in packings if p.kind == "sim"]
    if taps and len(set(taps)) > 1 and sims:
        panels: dict[str, dict[int, list]] = {}
        for p in sims:
            key = f"{Path(p.source).stem}: material {p.meta.get('material', '?')}"
            panels.setdefault(key, {}).setdefault(int(p.frame), []).append(p)
        fig = figures.figure_temporal_evolution(panels)
        keep(fig, "pzeta_temporal",
             "Temporal evolution of P(ζ), one curve per tap, each tap pooled over runs "
             "(paper Figs. 2 and 3).")
    # paper Fig. 1: six taps of one trajectory
    if taps and len(set(taps)) >= 6:
        by_src: dict[str, dict[int, Packing]] = {}
        for p in sims:
            by_src.setdefault(p.source, {})[int(p.frame)] = p
        names = display_paths(list(by_src))  # simA/run000.gsd, simB/run000.gsd apart
        for src, by_tap in list(by_src.items())[:2]:
            six = sorted(by_tap)[:6]
            if len(six) < 6:
                continue
            # the run's protocol as its final packing (the matched one, if any) states it
            last = by_tap[max(by_tap)]
            name = names[src]
            fig = figures.figure_fig1(by_tap, six, suptitle=f"{name}: material "
                                      f"{last.meta.get('material', '?')}, "
                                      f"{last.meta.get('protocol', '')}")
            stem = "fig1_" + _safe_stem(name.rsplit(".", 1)[0])
            keep(fig, stem, f"Voronoi maps of {name} at taps "
                 f"{', '.join(map(str, six))} (paper Fig. 1 style).")
    # ρ(t) of the trajectories
    if rho_runs:
        fig, fits = figures.figure_rho_t(rho_runs, title="compaction ρ(t)")
        keep(fig, "rho_t", "ρ(t) of the simulated runs on a logarithmic tap axis, with "
             "the compaction-law fits (inverse-log, stretched exponential, Mittag-Leffler; "
             "legend: ΔAIC).")
    else:
        fits = {}
    # detection check: a crop of each scan (its image named in the sidecar)
    for p in [q for q in packings if q.kind == "exp"][:max_maps]:
        img_path = p.meta.get("scan")
        if not img_path or not Path(img_path).is_file():
            continue
        try:
            image = cv2.imread(str(img_path), cv2.IMREAD_GRAYSCALE)
            table = pd.read_csv(p.source)
        except Exception:  # an unreadable image only costs the check figure
            continue
        size = p.meta.get("image_size") or {}
        if image is None or (size and (image.shape[1], image.shape[0]) != (
                size.get("width_px"), size.get("height_px"))):
            continue  # unreadable, or not the image the table was detected in
        fig = figures.figure_detection_overlay(image, table,
                                               title=f"{p.label}: detection check")
        stem = "detection_" + _safe_stem(p.label)[:60]
        keep(fig, stem, f"Detection check of {p.label}: a crop of the scan "
             f"({Path(img_path).name}) with the detected circles (green; orange: cut by the "
             "border, not used).")
    # Voronoi maps: every scan, the first packing of each simulated group
    shown = 0
    for key, group in groups.items():
        chosen = group if key == "experiment" else group[:1]
        for p in chosen:
            if shown >= max_maps:
                break
            fig = figures.figure_voronoi_map(p, axes_in_d=True)  # scans and strips alike
            stem = "map_" + _safe_stem(p.label)[:60]
            keep(fig, stem, f"Voronoi map of {p.label} ({key}); cells coloured by paper "
                 "Table 1 class, excluded cells grey and hatched, measuring region dashed.")
            shown += 1
    return made, fits
