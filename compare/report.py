"""Self-contained HTML report of an experiment-vs-simulation comparison (issue 6).

:func:`build_report` takes any number of `compare.packing_record.Packing` (scans and
simulated packings), groups them (all scans; the simulated packings per
material), compares every simulated group with the scans -- or, without
scans, the simulated groups with each other -- and writes into ``out_dir``:

- ``report.html``: one file, figures embedded as base64 PNG, with the table
  of packings (ρ, cell counts, mean ζ), the class fractions of paper Table 1,
  the statistics and the caveat on pooled p-values;
- ``report.json``: every number of the report, machine readable;
- ``zeta_cells.csv``: ζ per cell of every packing (:func:`cell_table`);
- the figures as vector PDF + PNG (``figures/``).

This module only orchestrates and writes; each step has its own module:

- :mod:`compare.report_summary` -- the numbers: groups, the statistics of each
  pair of groups (``compare.stats``, spec §7), the cell table, the summary dict
  that becomes ``report.json``;
- :mod:`compare.report_figures` -- the figures (``compare.figures``) and the
  compaction-law fits of the ρ(t) figure;
- :mod:`compare.report_html` -- the HTML page, rendered from the summary.

The public names of those modules that the report's users need
(:data:`POOLED_CAVEAT`, :func:`group_packings`, :func:`compare_groups`,
:func:`cell_table`) are importable from here as before. All outputs are
written atomically (``compare.fileio``).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare import config as ccfg
from compare.fileio import atomic_write_text
from compare.packing_record import Packing
from compare.report_figures import make_figures
from compare.report_html import render_html
from compare.report_summary import (
    POOLED_CAVEAT,
    cell_table,
    compare_groups,
    group_comparisons,
    group_packings,
    packing_rows,
    summarize,
)

__all__ = [
    "POOLED_CAVEAT",
    "Report",
    "build_report",
    "cell_table",
    "compare_groups",
    "group_packings",
]


@dataclass
class Report:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    html : Path
        The self-contained HTML report.
    json : Path
        All numbers of the report.
    cells_csv : Path
        ζ per cell.
    figures : dict of str -> dict of str -> Path
        Figure stem -> {"pdf": path, "png": path}.
    summary : dict
        The content of ``report.json`` (NaN where the file has null).
    """

    html: Path
    json: Path
    cells_csv: Path
    figures: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)


def build_report(
    packings: Sequence[Packing],
    out_dir: str | os.PathLike,
    *,
    taps: Sequence[int] | None = None,
    rho_runs: dict | None = None,
    title: str = "Experiment vs simulation: Voronoi shape factor ζ",
    command: str | None = None,
    seed: int = ccfg.REPORT_SEED,
    n_permutations: int = ccfg.N_PERMUTATIONS,
    n_ad_resamples: int = ccfg.N_AD_RESAMPLES,
    figures: bool = True,
    max_maps: int = 6,
    frames_independent: bool = False,
) -> Report:
    """Compare the packings and write the HTML report, its JSON, the cell CSV and figures.

    Parameters
    ----------
    packings : sequence of Packing
        Scans and/or simulated packings (``compare.inputs.load_packings``).
    out_dir : path-like
        Output directory (created).
    taps : sequence of int, optional
        Taps taken from the trajectories (several: a temporal-evolution figure).
    rho_runs : dict label -> per-tap table, optional
        ρ(t) of the simulated runs (columns ``tap``, ``rho``) for the ρ(t) figure.
    title : str
        Report title.
    command : str, optional
        Command line that produced the report (shown and stored).
    seed, n_permutations, n_ad_resamples
        Resampling (see :func:`compare_groups`).
    figures : bool
        Make and embed the figures.
    max_maps : int
        Most Voronoi maps drawn.
    frames_independent : bool
        False (default): the statistical unit is an independent run; the
        frames (taps) taken from one simulated run are pooled into one
        configuration for the permutation test, the block bootstrap and the
        bootstrap bands (``compare.packing_record.configurations``). True:
        every frame counts as a configuration, as if frames of one trajectory
        were independent; the report labels the results so.

    Returns
    -------
    Report
        Paths written and the summary dictionary.
    """
    packings = list(packings)
    if not packings:
        raise ValueError("no packings to report on.")
    for p in packings:
        if not isinstance(p, Packing):
            raise ValueError(f"expected compare.packing_record.Packing, got {type(p).__name__}.")
        if p.n_valid == 0:
            raise ValueError(f"{p.label} has no valid Voronoi cell; nothing to compare.")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    # summarize: the statistics; figures (they bring the compaction-law fits); render
    groups = group_packings(packings)
    comps = group_comparisons(groups, seed=seed, n_permutations=n_permutations,
                              n_ad_resamples=n_ad_resamples,
                              frames_independent=frames_independent)
    fig_list, fits = ([], {})
    if figures:
        fig_list, fits = make_figures(packings, groups, out / "figures", taps, rho_runs,
                                      max_maps, frames_independent=frames_independent)
    summary = summarize(packings, groups, comps, fits, title=title, command=command,
                        seed=seed, frames_independent=frames_independent)
    doc = render_html(summary, packing_rows(packings), fig_list)

    # write every file atomically, the HTML last. zeta_cells.csv is a plain CSV (no
    # comment header: labels and paths may contain "#"); version and parameters are
    # in report.json beside it
    cells_path = atomic_write_text(
        out / "zeta_cells.csv",
        cell_table(packings).to_csv(index=False, float_format="%.9g"))
    json_path = atomic_write_text(
        out / "report.json",
        json.dumps(_finite(summary), indent=1, default=_json_default, allow_nan=False))
    html_path = atomic_write_text(out / "report.html", doc)
    return Report(html=html_path, json=json_path, cells_csv=cells_path,
                  figures={s: p for s, _, p in fig_list}, summary=summary)


def _finite(o):
    """``o`` with NaN/inf floats replaced by None (strict JSON has no NaN)."""
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    if isinstance(o, (float, np.floating)):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.bool_):
        return bool(o)
    return o


def _json_default(o):
    """JSON of what ``json`` cannot encode: numpy scalars and arrays, paths, else ``str``."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    return str(o)
