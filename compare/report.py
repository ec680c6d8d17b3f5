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
import datetime as _dt
import html
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from compare import config as ccfg
from compare import stats
from compare.fileio import atomic_path, atomic_write_text
from compare.packing_record import Packing
from compare.provenance import package_version
from compare.report_figures import make_figures
from compare.zeta import zeta_class

__all__ = [
    "POOLED_CAVEAT",
    "Report",
    "build_report",
    "cell_table",
    "compare_groups",
    "group_packings",
]

#: The caveat printed next to every pooled-cell p-value (SPEC §7, compare.stats).
POOLED_CAVEAT = (
    "The KS and Anderson–Darling p-values treat every Voronoi cell as an independent draw. "
    "They are not: neighbouring cells share edges, ζ is organised in ordered domains "
    "several cells wide, and whatever distinguishes one packing from another (its density, "
    "its history, the detector) shifts all of its cells at once. The effective sample size "
    "is therefore closer to the number of packings than to the number of cells, and these "
    "p-values are far too small: two packings prepared in the same way routinely come out "
    "“significantly different”. Judge agreement by the configuration-level test (its unit "
    "is one packing) and by the effect size W₁ (in ζ units; the class widths of paper "
    "Table 1 are 0.005–0.09)."
)


# ---------------------------------------------------------------------------
# Groups and comparisons
# ---------------------------------------------------------------------------
def group_packings(packings: Sequence[Packing]) -> dict[str, list[Packing]]:
    """Group packings: ``"experiment"`` (all scans), ``"simulation <material>"``.

    Returns
    -------
    dict label -> list of Packing
        In the order of first appearance.
    """
    groups: dict[str, list[Packing]] = {}
    for p in packings:
        if not isinstance(p, Packing):
            raise ValueError(f"expected compare.packing_record.Packing, got {type(p).__name__}.")
        if p.kind == "exp":
            key = "experiment"
        else:
            mat = p.meta.get("material") or ""
            key = f"simulation {mat}".strip()
        groups.setdefault(key, []).append(p)
    return groups


def _fmt_p(p: float | None) -> str:
    """p-values to 3 significant digits (the report's and the tests' format)."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return "–"
    return f"{p:.3g}"


def _fmt(x: float | None, nd: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{nd}f}"


def compare_groups(
    a: Sequence[Packing],
    b: Sequence[Packing],
    *,
    label_a: str = "a",
    label_b: str = "b",
    seed: int = ccfg.REPORT_SEED,
    n_permutations: int = ccfg.N_PERMUTATIONS,
    n_ad_resamples: int = ccfg.N_AD_RESAMPLES,
) -> dict:
    """Every statistic of the report for group ``a`` against group ``b``.

    Parameters
    ----------
    a, b : sequence of Packing
        The two groups (e.g. the scans and the simulated packings of one material).
    label_a, label_b : str
        Group names.
    seed : int
        Seed of all resampling.
    n_permutations, n_ad_resamples : int
        Random labelings of the configuration-level test (when not exact) and
        cell permutations of the Anderson-Darling test.

    Returns
    -------
    dict
        ``a``, ``b``, ``configs_a``, ``configs_b``, ``cells_a``, ``cells_b``,
        ``mean_zeta_a``, ``mean_zeta_b``, ``ks`` / ``ad`` / ``wasserstein``
        (pooled, ``compare.stats`` result dicts), ``permutation_ks`` and
        ``permutation_wasserstein`` (or None with < 2 packings in a group,
        ``permutation_note`` says why), ``block_bootstrap`` (list, one per
        single-packing side, or empty).
    """
    a, b = list(a), list(b)
    if not a or not b:
        raise ValueError("both groups need at least one packing.")
    za = [p.zeta for p in a]
    zb = [p.zeta for p in b]
    res: dict = {
        "a": label_a, "b": label_b,
        "configs_a": len(a), "configs_b": len(b),
        "cells_a": int(sum(z.size for z in za)), "cells_b": int(sum(z.size for z in zb)),
        "mean_zeta_a": float(np.mean(np.concatenate(za))),
        "mean_zeta_b": float(np.mean(np.concatenate(zb))),
        "rho_a": [float(p.rho) for p in a], "rho_b": [float(p.rho) for p in b],
    }
    res["ks"] = stats.ks_test(za, zb).as_dict()
    try:
        res["ad"] = stats.anderson_darling(za, zb, n_resamples=n_ad_resamples,
                                           seed=seed).as_dict()
    except ValueError as exc:
        res["ad"] = {"statistic": math.nan, "pvalue": math.nan, "note": str(exc)}
    res["wasserstein"] = stats.wasserstein(za, zb).as_dict()
    res["permutation_ks"] = res["permutation_wasserstein"] = None
    if len(a) >= 2 and len(b) >= 2:
        for name in ("ks", "wasserstein"):
            r = stats.permutation_test_configurations(za, zb, statistic=name,
                                                      n_permutations=n_permutations, seed=seed)
            res[f"permutation_{name}"] = r.as_dict()
        res["permutation_note"] = ""
    else:
        res["permutation_note"] = (
            f"needs at least 2 packings per group ({len(a)} and {len(b)} given); "
            "see the block bootstrap below"
        )
    res["block_bootstrap"] = []
    for single, other, lab_s, lab_o in ((a, b, label_a, label_b), (b, a, label_b, label_a)):
        if len(single) != 1:
            continue
        res["block_bootstrap"].append(_single_packing_check(single[0], other, lab_s, lab_o,
                                                            seed))
    return res


def _single_packing_check(p: Packing, others: list[Packing], lab_p: str, lab_o: str,
                          seed: int) -> dict:
    """Block-bootstrap interval of W₁(p, pooled others) and the others' own W₁ spread."""
    ref = [o.zeta for o in others]
    out = {"packing": p.label, "group": lab_p, "reference": lab_o, "block_size": None,
           "w1": math.nan, "ci_low": math.nan, "ci_high": math.nan, "n_blocks": 0,
           "reference_w1": [], "note": ""}
    cells = p.cells
    keep = cells.valid
    pts = p.centers[keep]
    # tile the area that holds valid cells: the bounding box of their centres
    x0, x1 = float(pts[:, 0].min()), float(pts[:, 0].max())
    y0, y1 = float(pts[:, 1].min()), float(pts[:, 1].max())
    region = (x0, x1, y0, y1)
    # blocks of BLOCK_SIZE_D diameters, smaller for a small scan so that at
    # least 2 x 2 blocks exist (the interval is then rough: see the note)
    bs = min(ccfg.BLOCK_SIZE_D * p.diameter, 0.5 * min(x1 - x0, y1 - y0))
    out["block_size"] = bs
    out["block_size_d"] = bs / p.diameter
    out["unit"] = p.unit
    try:
        r = stats.block_bootstrap_distance(pts, cells.zeta[keep], ref, bs,
                                           metric="wasserstein", seed=seed, region=region)
        out.update(w1=r.statistic, ci_low=r.ci_low, ci_high=r.ci_high, n_blocks=r.n_blocks)
        if r.n_blocks < 16:
            out["note"] = (f"only {r.n_blocks} blocks of {bs / p.diameter:.1f} d: a rough "
                           "interval (a larger scan gives a better one)")
    except ValueError as exc:
        out["note"] = str(exc)
        out["w1"] = stats.wasserstein(p.zeta, ref).statistic
    if len(ref) >= 2:
        out["reference_w1"] = [
            float(stats.wasserstein(ref[i], [ref[j] for j in range(len(ref)) if j != i])
                  .statistic) for i in range(len(ref))]
    return out


def _class_fractions(z: np.ndarray) -> list[float]:
    cls = zeta_class(z)
    counts = np.bincount(cls, minlength=9)[1:]
    return (counts / max(int(counts.sum()), 1)).tolist()


# ---------------------------------------------------------------------------
# Cell table (CSV)
# ---------------------------------------------------------------------------
def cell_table(packings: Sequence[Packing]) -> pd.DataFrame:
    """ζ per cell of every packing: one row per disk.

    Columns ``source, label, kind, frame, cell, x, y, unit, area, perimeter,
    n_sides, zeta, zeta_class, valid`` (see `Packing.cell_table`): ``frame``
    is the tap of a simulated packing (empty for scans), ``cell`` the disk's
    index in the packing, lengths in ``unit``, ζ NaN and class 0 for excluded
    cells.
    """
    if not packings:
        raise ValueError("no packings to tabulate.")
    return pd.concat([p.cell_table() for p in packings], ignore_index=True)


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
    exp = groups.get("experiment")
    sim_keys = [k for k in groups if k != "experiment"]
    comps: list[dict] = []
    if exp:
        for k in sim_keys:
            comps.append(compare_groups(exp, groups[k], label_a="experiment", label_b=k,
                                        seed=seed, n_permutations=n_permutations,
                                        n_ad_resamples=n_ad_resamples))
    else:
        for i in range(len(sim_keys)):
            for j in range(i + 1, len(sim_keys)):
                comps.append(compare_groups(groups[sim_keys[i]], groups[sim_keys[j]],
                                            label_a=sim_keys[i], label_b=sim_keys[j],
                                            seed=seed, n_permutations=n_permutations,
                                            n_ad_resamples=n_ad_resamples))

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

    fractions = {k: _class_fractions(np.concatenate([p.zeta for p in v]))
                 for k, v in groups.items()}
    summary = {
        "title": title,
        "version": package_version(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": command,
        "seed": seed,
        "packings": [p.summary() for p in packings],
        "groups": {k: [p.label for p in v] for k, v in groups.items()},
        "class_fractions": fractions,
        "comparisons": comps,
        "compaction_fits": {k: _fit_rows(v) for k, v in fits.items()},
        "caveat": POOLED_CAVEAT,
        "cells_csv": {
            "file": "zeta_cells.csv",
            "columns": "source, label, kind, frame (tap), cell (disk index), x, y, unit, area "
                       "(unit^2), perimeter (unit), n_sides, zeta = C^2/(4 pi S), zeta_class "
                       "(1..8 = G1..G8, 0 excluded), valid",
        },
    }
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


def _fit_rows(table: pd.DataFrame) -> list[dict]:
    rows = []
    if table is None or len(table) == 0:
        return rows
    for law, r in table.iterrows():
        if not r.get("success", False):
            continue
        shape = next((f"{k} = {r[k]:.3g} ± {r[k + '_err']:.2g}" for k in ("B", "beta", "alpha")
                      if k in r and np.isfinite(r[k])), "")
        rows.append({"law": law,
                     "rho_inf": f"{r['rho_inf']:.4f} ± {r['rho_inf_err']:.2g}",
                     "delta_rho": f"{r['delta_rho']:.4f} ± {r['delta_rho_err']:.2g}",
                     "tau": f"{r['tau']:.3g} ± {r['tau_err']:.2g}",
                     "shape": shape, "delta_aic": f"{r['delta_aic']:.2f}",
                     "weight": f"{r['akaike_weight']:.3f}",
                     "note": ("ρ∞ above close packing π/(2√3): the run is too short to fix "
                              "the asymptote" if r["rho_inf"] > ccfg.HEX_CLOSE_PACKING else "")})
    return rows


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
