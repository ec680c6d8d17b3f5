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

Statistics per comparison (``compare.stats``, SPEC §7)
-------------------------------------------------------
* pooled cells: two-sample KS (statistic D, p-value), k-sample
  Anderson-Darling (cell-permutation p-value), Wasserstein W₁ (effect size,
  ζ units);
* configuration level: the permutation test over whole packings (KS and W₁
  statistics), when both groups hold ≥ 2 packings; for a single scan the
  spatial block bootstrap interval of W₁ (scan vs the pooled simulated
  packings), next to the W₁ of each simulated packing against the others
  (what one configuration of the simulated ensemble scores).

All outputs are written atomically (``compare.fileio``).
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare import config as ccfg
from compare.fileio import atomic_path, atomic_write_text
from compare.packing_record import Packing
from compare.provenance import package_version
from compare.report_figures import make_figures
from compare.report_summary import (
    POOLED_CAVEAT,
    cell_table,
    compare_groups,
    group_comparisons,
    group_packings,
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

# ---------------------------------------------------------------------------
# HTML formatting
# ---------------------------------------------------------------------------
def _fmt_p(p: float | None) -> str:
    """p-values to 3 significant digits (the report's and the tests' format)."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return "–"
    return f"{p:.3g}"


def _fmt(x: float | None, nd: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{nd}f}"


# ---------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------
_CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:.2em;
margin-top:2em}table{border-collapse:collapse;margin:.6em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}
th{background:#f2f2f2}td.l,th.l{text-align:left}figure{margin:1.2em 0}
figure img{max-width:100%;border:1px solid #eee}figcaption{font-size:.9em;color:#444}
.caveat{background:#fff6e0;border-left:4px solid #e0a000;padding:.6em 1em}
.small{font-size:.85em;color:#555}code{background:#f4f4f4;padding:0 .2em}
"""


def _table(header: list[str], rows: list[list], left: int = 1) -> str:
    def cell(tag: str, i: int, c) -> str:
        cls = ' class="l"' if i < left else ""
        return f"<{tag}{cls}>{html.escape(str(c))}</{tag}>"

    h = "".join(cell("th", i, c) for i, c in enumerate(header))
    body = ["<tr>" + "".join(cell("td", i, c) for i, c in enumerate(r)) + "</tr>" for r in rows]
    return f"<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _img(path: Path) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(Path(path).stem)}" src="data:image/png;base64,{data}">'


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
        The content of ``report.json``.
    """

    html: Path
    json: Path
    cells_csv: Path
    figures: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)


def _packing_rows(packings: Sequence[Packing]) -> list[list]:
    rows = []
    for p in packings:
        z = p.zeta
        mat = p.meta.get("material", "") if p.kind == "sim" else ""
        rows.append([p.label, p.kind, Path(p.source).name,
                     "" if p.frame is None else p.frame, mat, p.meta.get("protocol", ""),
                     _fmt(p.rho), p.n_disks, p.n_valid, _fmt(float(np.mean(z))),
                     f"{p.diameter:.4g} {p.unit}"])
    return rows


def _comparison_rows(comps: list[dict]) -> list[list]:
    rows = []
    for c in comps:
        pk, pw = c["permutation_ks"], c["permutation_wasserstein"]
        rows.append([
            f"{c['a']} vs {c['b']}",
            f"{c['configs_a']} / {c['configs_b']}",
            f"{c['cells_a']} / {c['cells_b']}",
            _fmt(c["ks"]["statistic"]), _fmt_p(c["ks"]["pvalue"]),
            _fmt(c["ad"]["statistic"], 2), _fmt_p(c["ad"]["pvalue"]),
            _fmt(c["wasserstein"]["statistic"], 5),
            "–" if pk is None else _fmt_p(pk["pvalue"]),
            "–" if pw is None else _fmt_p(pw["pvalue"]),
            "–" if pk is None else ("exact" if pk["exact"] else f"MC {pk['n_permutations']}"),
        ])
    return rows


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
    groups = group_packings(packings)
    comps = group_comparisons(groups, seed=seed, n_permutations=n_permutations,
                              n_ad_resamples=n_ad_resamples)

    cells = cell_table(packings)
    cells_path = out / "zeta_cells.csv"
    # a plain CSV (no comment header: labels and paths may contain "#"); the
    # version and parameters are in report.json beside it
    with atomic_path(cells_path) as tmp:
        tmp.write_text(cells.to_csv(index=False, float_format="%.9g"), encoding="utf-8")

    fig_list, fits = ([], {})
    if figures:
        fig_list, fits = make_figures(packings, groups, out / "figures", taps, rho_runs,
                                      max_maps)

    summary = summarize(packings, groups, comps, fits, title=title, command=command,
                        seed=seed)
    fractions = summary["class_fractions"]
    json_path = atomic_write_text(out / "report.json",
                                  json.dumps(_finite(summary), indent=1, default=_json_default,
                                             allow_nan=False))

    # ---- HTML
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>",
             f"<p class='small'>granular-compaction {html.escape(package_version())}, "
             f"{html.escape(summary['created'])}"
             + (f"<br><code>{html.escape(command)}</code>" if command else "") + "</p>"]
    parts.append("<h2 id='packings'>Packings</h2>")
    parts.append("<p>ρ is the exact area fraction of the disks in the measuring region "
                 "(SPEC §5). Valid cells carry a ζ; excluded are, for scans, the cells of "
                 "disks within 2 d of the measuring region's edge, for simulated packings "
                 "those touching the free surface or the bed (SPEC §6).</p>")
    parts.append(_table(["packing", "kind", "file", "tap", "material", "protocol", "ρ", "disks",
                         "valid cells", "mean ζ", "d"], _packing_rows(packings), left=3))
    parts.append("<h2 id='classes'>Class fractions (paper Table 1)</h2>")
    from compare.zeta import zeta_class_labels

    labels = [s.split()[0] for s in zeta_class_labels()]
    parts.append(_table(["group", *labels],
                        [[k, *[f"{f:.3f}" for f in v]] for k, v in fractions.items()]))
    parts.append("<h2 id='statistics'>Statistics</h2>")
    if comps:
        parts.append(
            "<p>Pooled cells: two-sample Kolmogorov–Smirnov distance D and p-value, "
            "Anderson–Darling statistic with its cell-permutation p-value, Wasserstein "
            "distance W₁ (effect size, ζ units). Configuration level: permutation test "
            "whose unit is one packing, reassigning whole packings between the groups "
            "(statistics: pooled KS distance and W₁).</p>")
        parts.append(_table(
            ["comparison", "packings", "cells", "KS D", "KS p (pooled)", "AD",
             "AD p (pooled)", "W₁", "perm. p (KS)", "perm. p (W₁)", "perm."],
            _comparison_rows(comps)))
        notes = [f"{c['a']} vs {c['b']}: permutation test {c['permutation_note']}."
                 for c in comps if c["permutation_note"]]
        for n in notes:
            parts.append(f"<p class='small'>{html.escape(n)}</p>")
        bb_rows = []
        for c in comps:
            for b in c["block_bootstrap"]:
                ref = b["reference_w1"]
                bb_rows.append([b["packing"], b["reference"], _fmt(b["w1"], 5),
                                f"[{_fmt(b['ci_low'], 5)}, {_fmt(b['ci_high'], 5)}]",
                                b["n_blocks"],
                                (f"{min(ref):.5f}–{max(ref):.5f}" if ref else "–"),
                                b["note"]])
        if bb_rows:
            parts.append(
                "<p>A single packing cannot be permuted. Its uncertainty comes from a "
                f"spatial block bootstrap (blocks of {ccfg.BLOCK_SIZE_D:g} d, fewer for a "
                "small scan): the 95 % "
                "interval of W₁ between the packing and the pooled other group, next to "
                "the W₁ of each packing of the other group against the rest of it (what a "
                "member of that ensemble scores). W₁ is biased upward by finite sampling; "
                "compare the interval with the ensemble's own values, not with 0.</p>")
            parts.append(_table(["packing", "reference", "W₁", "95 % interval", "blocks",
                                 "W₁ of reference members", "note"], bb_rows))
        parts.append(f"<p class='caveat'><b>Caveat on pooled p-values.</b> "
                     f"{html.escape(POOLED_CAVEAT)}</p>")
    else:
        parts.append("<p>Only one group of packings: nothing to compare.</p>")
    if fits:
        parts.append("<h2 id='fits'>Compaction-law fits</h2>")
        for k, rows in summary["compaction_fits"].items():
            if not rows:
                continue
            parts.append(f"<p><b>{html.escape(k)}</b></p>")
            parts.append(_table(["law", "ρ∞", "Δρ", "τ (taps)", "shape", "ΔAIC", "weight",
                                 "note"],
                                [[r["law"], r["rho_inf"], r["delta_rho"], r["tau"], r["shape"],
                                  r["delta_aic"], r["weight"], r["note"]] for r in rows]))
    if fig_list:
        parts.append("<h2 id='figures'>Figures</h2>")
        for stem, caption, paths in fig_list:
            parts.append(f"<figure>{_img(paths['png'])}<figcaption>{html.escape(caption)} "
                         f"<span class='small'>(vector: figures/{html.escape(stem)}.pdf)"
                         f"</span></figcaption></figure>")
    parts.append("<h2 id='files'>Files</h2><ul>")
    for f in ("report.json", "zeta_cells.csv"):
        parts.append(f"<li><code>{f}</code></li>")
    parts.append("</ul></body></html>")
    html_path = atomic_write_text(out / "report.html", "\n".join(parts))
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
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    return str(o)
