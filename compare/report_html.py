"""The HTML page of the comparison report, rendered from its summary.

:func:`render_html` turns the summary of :func:`compare.report_summary.summarize`
(the content of ``report.json``), the table of packings
(:func:`compare.report_summary.packing_rows`) and the saved figures
(:func:`compare.report_figures.make_figures`) into one self-contained HTML
document: the table of packings (ρ, cell counts, mean ζ), the class fractions
of paper Table 1, the statistics with the explanations and the caveat on
pooled p-values (the summary's ``caveat``), the compaction-law fits and the
figures embedded as base64 PNG. Nothing is computed here but the formatting of
numbers, and nothing is written (the PNGs are read to embed them).
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from pathlib import Path

from compare import config as ccfg
from compare.zeta import zeta_class_labels

__all__ = [
    "BLOCK_BOOTSTRAP_TEXT",
    "GROUPS_FRAMES_TEXT",
    "GROUPS_TEXT",
    "PACKINGS_TEXT",
    "STATISTICS_TEXT",
    "render_html",
]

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

#: Above the table of packings: what ρ is and which cells are excluded.
PACKINGS_TEXT = (
    "ρ is the exact area fraction of the disks in the measuring region R "
    "(spec §5). The same rule on both sides (spec §6): the valid cells, which "
    "carry a ζ, are those of the disks whose centres lie in R, the region whose "
    "ρ is shown; a cell among them that is unbounded, not determined by the "
    "data or open to the free surface is excluded too. A simulated R spans the "
    "x-periodic strip. “file” is the path below the inputs' common directory; "
    "packings of one run (several taps of one trajectory) share a “run”."
)

#: Above the table of groups: the statistical unit.
GROUPS_TEXT = (
    "The statistical unit is an independent run: a scan, or one simulated run "
    "(one GSD file). The taps taken from one run are snapshots of one trajectory, "
    "not independent packings, so the configuration-level test, the bootstrap "
    "bands and the block bootstrap pool them into one configuration."
)

#: Instead of GROUPS_TEXT when the user asked for frames as the unit.
GROUPS_FRAMES_TEXT = (
    "At the user's request (frames_independent) every packing, also each tap of "
    "one trajectory, counts as an independent configuration. Frames of one run "
    "are correlated: p-values and bands over them are too small and too narrow."
)

#: Above the table of comparisons: what each statistic is.
STATISTICS_TEXT = (
    "Pooled cells: two-sample Kolmogorov–Smirnov distance D and p-value, "
    "Anderson–Darling statistic with its cell-permutation p-value, Wasserstein "
    "distance W₁ (effect size, ζ units). Configuration level: permutation test "
    "whose unit is one independent run, reassigning whole runs between the "
    "groups (statistics: pooled KS distance and W₁); it needs ≥ 2 runs per group."
)

#: Above the table of single-packing checks: how to read the block bootstrap
#: (``{block_d}``: the nominal block size in disk diameters, ``BLOCK_SIZE_D``).
BLOCK_BOOTSTRAP_TEXT = (
    "A group of one independent run (a single scan, or the taps of one "
    "simulated run) cannot be permuted. Its uncertainty comes from a "
    "spatial block bootstrap of one of its packings (the last; blocks of "
    "{block_d:g} d, fewer for a small scan): the 95 % "
    "interval of W₁ between the packing and the pooled other group, next to "
    "the W₁ of each run of the other group against the rest of it (what a "
    "member of that ensemble scores). W₁ is biased upward by finite sampling; "
    "compare the interval with the ensemble's own values, not with 0."
)


# ---------------------------------------------------------------------------
# Numbers and HTML pieces
# ---------------------------------------------------------------------------
def _fmt_p(p: float | None) -> str:
    """p-values to 3 significant digits (the report's and the tests' format); "–" for none."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return "–"
    return f"{p:.3g}"


def _fmt(x: float | None, nd: int = 4) -> str:
    """``x`` with ``nd`` decimals; "–" for None, NaN or infinite."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{nd}f}"


def _table(header: list[str], rows: list[list], left: int = 1) -> str:
    """An HTML table; the first ``left`` columns left-aligned, every cell escaped."""
    def cell(tag: str, i: int, c) -> str:
        cls = ' class="l"' if i < left else ""
        return f"<{tag}{cls}>{html.escape(str(c))}</{tag}>"

    h = "".join(cell("th", i, c) for i, c in enumerate(header))
    body = ["<tr>" + "".join(cell("td", i, c) for i, c in enumerate(r)) + "</tr>" for r in rows]
    return f"<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _img(path: Path) -> str:
    """The PNG file at ``path`` as an ``<img>`` with a base64 data URI."""
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(Path(path).stem)}" src="data:image/png;base64,{data}">'


# ---------------------------------------------------------------------------
# Table rows
# ---------------------------------------------------------------------------
def _packing_rows(packings: Sequence[dict]) -> list[list]:
    """Cells of the table of packings from :func:`compare.report_summary.packing_rows`."""
    return [[p["label"], p["kind"], p["file"], "" if p["frame"] is None else p["frame"],
             p["material"], p["protocol"], _fmt(p["rho"]), p["n_disks"], p["n_valid"],
             _fmt(p["mean_zeta"]), f"{p['diameter']:.4g} {p['unit']}"] for p in packings]


def _comparison_rows(comps: list[dict]) -> list[list]:
    """Cells of the table of comparisons (one row per :func:`compare_groups` result)."""
    rows = []
    for c in comps:
        pk, pw = c["permutation_ks"], c["permutation_wasserstein"]
        rows.append([
            f"{c['a']} vs {c['b']}",
            f"{c['runs_a']} / {c['runs_b']}",
            f"{c['packings_a']} / {c['packings_b']}",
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


def _block_bootstrap_rows(comps: list[dict]) -> list[list]:
    """Cells of the table of single-packing checks (W₁ and its block-bootstrap interval)."""
    rows = []
    for c in comps:
        for b in c["block_bootstrap"]:
            ref = b["reference_w1"]
            rows.append([b["packing"], b["reference"], _fmt(b["w1"], 5),
                         f"[{_fmt(b['ci_low'], 5)}, {_fmt(b['ci_high'], 5)}]",
                         b["n_blocks"],
                         (f"{min(ref):.5f}–{max(ref):.5f}" if ref else "–"),
                         b["note"]])
    return rows


# ---------------------------------------------------------------------------
# The page
# ---------------------------------------------------------------------------
def render_html(
    summary: dict,
    packings: Sequence[dict],
    figures: Sequence[tuple[str, str, dict]] = (),
) -> str:
    """The self-contained HTML report.

    Parameters
    ----------
    summary : dict
        :func:`compare.report_summary.summarize` (the content of ``report.json``;
        NaN, not None, for undefined statistics).
    packings : sequence of dict
        :func:`compare.report_summary.packing_rows` of the same packings.
    figures : sequence of (stem, caption, paths)
        ``compare.report_figures.ReportFigure`` entries, in the order shown;
        ``paths["png"]`` is read and embedded, the PDF named as
        ``figures/<stem>.pdf``.

    Returns
    -------
    str
        The HTML document (lines joined by ``"\\n"``).
    """
    title = summary["title"]
    command = summary["command"]
    comps = summary["comparisons"]
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>",
             f"<p class='small'>granular-compaction {html.escape(summary['version'])}, "
             f"{html.escape(summary['created'])}"
             + (f"<br><code>{html.escape(command)}</code>" if command else "") + "</p>"]
    parts.append("<h2 id='packings'>Packings</h2>")
    parts.append(f"<p>{PACKINGS_TEXT}</p>")
    parts.append(_table(["packing", "kind", "file", "tap", "material", "protocol", "ρ", "disks",
                         "valid cells", "mean ζ", "d"], _packing_rows(packings), left=3))
    parts.append("<h2 id='groups'>Groups</h2>")
    frames = summary.get("frames_independent", False)
    parts.append(f"<p>{GROUPS_FRAMES_TEXT if frames else GROUPS_TEXT}</p>")
    parts.append(_table(["group", "independent runs", "packings (frames)",
                         "configurations"],
                        [[k, v["runs"], v["packings"], f"{v['configurations']} ({v['unit']}s)"]
                         for k, v in summary["group_counts"].items()]))
    parts.append("<h2 id='classes'>Class fractions (paper Table 1)</h2>")
    labels = [s.split()[0] for s in zeta_class_labels()]
    parts.append(_table(["group", *labels],
                        [[k, *[f"{f:.3f}" for f in v]]
                         for k, v in summary["class_fractions"].items()]))
    parts.append("<h2 id='statistics'>Statistics</h2>")
    if comps:
        parts.append(f"<p>{STATISTICS_TEXT}</p>")
        parts.append(_table(
            ["comparison", "runs", "packings", "configurations", "cells", "KS D",
             "KS p (pooled)", "AD",
             "AD p (pooled)", "W₁", "perm. p (KS)", "perm. p (W₁)", "perm."],
            _comparison_rows(comps)))
        notes = [f"{c['a']} vs {c['b']}: permutation test {c['permutation_note']}."
                 for c in comps if c["permutation_note"]]
        for n in notes:
            parts.append(f"<p class='small'>{html.escape(n)}</p>")
        bb_rows = _block_bootstrap_rows(comps)
        if bb_rows:
            text = BLOCK_BOOTSTRAP_TEXT.format(block_d=ccfg.BLOCK_SIZE_D)
            parts.append(f"<p>{text}</p>")
            parts.append(_table(["packing", "reference", "W₁", "95 % interval", "blocks",
                                 "W₁ of reference members", "note"], bb_rows))
        parts.append(f"<p class='caveat'><b>Caveat on pooled p-values.</b> "
                     f"{html.escape(summary['caveat'])}</p>")
    else:
        parts.append("<p>Only one group of packings: nothing to compare.</p>")
    if summary["compaction_fits"]:
        parts.append("<h2 id='fits'>Compaction-law fits</h2>")
        for k, rows in summary["compaction_fits"].items():
            if not rows:
                continue
            parts.append(f"<p><b>{html.escape(k)}</b></p>")
            parts.append(_table(["law", "ρ∞", "Δρ", "τ (taps)", "shape", "ΔAIC", "weight",
                                 "note"],
                                [[r["law"], r["rho_inf"], r["delta_rho"], r["tau"], r["shape"],
                                  r["delta_aic"], r["weight"], r["note"]] for r in rows]))
    if figures:
        parts.append("<h2 id='figures'>Figures</h2>")
        for stem, caption, paths in figures:
            parts.append(f"<figure>{_img(paths['png'])}<figcaption>{html.escape(caption)} "
                         f"<span class='small'>(vector: figures/{html.escape(stem)}.pdf)"
                         f"</span></figcaption></figure>")
    parts.append("<h2 id='files'>Files</h2><ul>")
    for f in ("report.json", "zeta_cells.csv"):
        parts.append(f"<li><code>{f}</code></li>")
    parts.append("</ul></body></html>")
    return "\n".join(parts)
