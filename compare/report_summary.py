"""The numbers of the comparison report: groups, statistics, tables -- no files, no HTML.

What :func:`compare.report.build_report` computes before it draws or writes
anything:

- :func:`group_packings`: all scans in one group, the simulated packings per material;
- :func:`compare_groups`: every statistic of one pair of groups, with the
  single-packing check of a one-packing group (spatial block bootstrap);
- :func:`group_comparisons`: which pairs are compared (the scans against each
  simulated group, or without scans every pair of simulated groups);
- :func:`cell_table`: ζ per cell of every packing (the ``zeta_cells.csv`` table);
- :func:`packing_rows`, :func:`class_fractions`, :func:`fit_rows`: the rows
  of the report's tables;
- :func:`summarize`: all of it in one JSON-friendly dict, the content of
  ``report.json`` (:data:`POOLED_CAVEAT` included).

Statistics per comparison (``compare.stats``, spec §7)
-------------------------------------------------------
* pooled cells: two-sample KS (statistic D, p-value), k-sample
  Anderson-Darling (cell-permutation p-value), Wasserstein W₁ (effect size,
  ζ units);
* configuration level: the permutation test over configurations (KS and W₁
  statistics), when both groups hold ≥ 2. A configuration is one independent
  run (``compare.packing_record.run_key``): a scan, or all the frames taken
  from one simulated run pooled, because frames of one trajectory are not
  independent packings (``frames_independent=True`` counts each frame, and
  says so). For a group of one run the spatial block bootstrap interval of W₁
  (its packing vs the pooled other group), next to the W₁ of each
  configuration of the other group against the rest (what one configuration
  of that ensemble scores).
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from compare import config as ccfg
from compare import stats
from compare.packing_record import (
    Packing,
    configurations,
    display_paths,
    run_key,
    run_name,
)
from compare.provenance import package_version
from compare.zeta import zeta_class

__all__ = [
    "FRAMES_INDEPENDENT_NOTE",
    "POOLED_CAVEAT",
    "cell_table",
    "class_fractions",
    "compare_groups",
    "count_runs",
    "fit_rows",
    "group_comparisons",
    "group_counts",
    "group_packings",
    "packing_rows",
    "summarize",
]

#: The caveat printed next to every pooled-cell p-value (spec §7, compare.stats).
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

    Parameters
    ----------
    packings : sequence of Packing
        Scans and/or simulated packings.

    Returns
    -------
    dict label -> list of Packing
        In the order of first appearance.

    Raises
    ------
    ValueError
        If an item is not a `compare.packing_record.Packing`.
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


def compare_groups(
    a: Sequence[Packing],
    b: Sequence[Packing],
    *,
    label_a: str = "a",
    label_b: str = "b",
    seed: int = ccfg.REPORT_SEED,
    n_permutations: int = ccfg.N_PERMUTATIONS,
    n_ad_resamples: int = ccfg.N_AD_RESAMPLES,
    frames_independent: bool = False,
) -> dict:
    """Every statistic of the report for group ``a`` against group ``b``.

    The configuration-level statistics take one configuration per independent
    run (``compare.packing_record.configurations``): the frames of one
    simulated run are pooled, never counted as independent packings.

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
    frames_independent : bool
        True: every packing (frame) is a configuration of its own, as if
        frames of one trajectory were independent; the result says so in
        ``unit`` and ``permutation_note``. Default False (one run, one
        configuration).

    Returns
    -------
    dict
        ``a``, ``b``, ``unit`` ("run" or "frame"), ``runs_a``, ``runs_b``
        (independent runs), ``packings_a``, ``packings_b`` (packings, i.e.
        frames), ``configs_a``, ``configs_b`` (configurations of the
        configuration-level statistics), ``cells_a``, ``cells_b``,
        ``mean_zeta_a``, ``mean_zeta_b`` (ζ dimensionless), ``rho_a``, ``rho_b``
        (ρ of each packing), ``ks`` / ``ad`` / ``wasserstein`` (pooled,
        ``compare.stats`` result dicts; W₁ in ζ units), ``permutation_ks`` and
        ``permutation_wasserstein`` (None with < 2 configurations in a group;
        ``permutation_note`` says why, or that frames were treated as
        independent), ``block_bootstrap`` (list, one per single-run side, or
        empty).
    """
    a, b = list(a), list(b)
    if not a or not b:
        raise ValueError("both groups need at least one packing.")
    za, runs_a = configurations(a, frames_independent=frames_independent)
    zb, runs_b = configurations(b, frames_independent=frames_independent)
    n_runs_a, n_runs_b = count_runs(a), count_runs(b)
    res: dict = {
        "a": label_a, "b": label_b,
        "unit": "frame" if frames_independent else "run",
        "runs_a": n_runs_a, "runs_b": n_runs_b,
        "packings_a": len(a), "packings_b": len(b),
        "configs_a": len(za), "configs_b": len(zb),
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
    if len(za) >= 2 and len(zb) >= 2:
        for name in ("ks", "wasserstein"):
            r = stats.permutation_test_configurations(za, zb, statistic=name,
                                                      n_permutations=n_permutations, seed=seed)
            res[f"permutation_{name}"] = r.as_dict()
        res["permutation_note"] = ""
        if frames_independent and (n_runs_a < len(a) or n_runs_b < len(b)):
            res["permutation_note"] = FRAMES_INDEPENDENT_NOTE.format(
                pa=len(a), ra=n_runs_a, pb=len(b), rb=n_runs_b)
    else:
        res["permutation_note"] = (
            f"needs ≥ 2 independent runs per group ({_sizes(n_runs_a, len(a))} and "
            f"{_sizes(n_runs_b, len(b))} given); see the block bootstrap below"
        )
    res["block_bootstrap"] = []
    for single, other, lab_s, lab_o in ((runs_a, zb, label_a, label_b),
                                        (runs_b, za, label_b, label_a)):
        if len(single) != 1:
            continue
        res["block_bootstrap"].append(_single_packing_check(single[0], other, lab_s, lab_o,
                                                            seed))
    return res


#: The note of a permutation test run over frames of one trajectory at the
#: user's request (``frames_independent=True``).
FRAMES_INDEPENDENT_NOTE = (
    "treats each frame as an independent configuration at the user's request "
    "(frames_independent): {pa} packings from {ra} runs against {pb} packings from {rb} "
    "runs; frames of one trajectory are correlated, so this p-value is too small"
)


def _sizes(runs: int, packings: int) -> str:
    """``"1 run (4 packings)"``: a group's independent runs and packings, as text."""
    return (f"{runs} run{'s' if runs != 1 else ''} "
            f"({packings} packing{'s' if packings != 1 else ''})")


def count_runs(packings: Sequence[Packing]) -> int:
    """Number of independent runs (``compare.packing_record.run_key``) among ``packings``."""
    return len({run_key(p) for p in packings})


def _single_packing_check(run: list[Packing], ref: list[np.ndarray], lab_p: str, lab_o: str,
                          seed: int) -> dict:
    """Block-bootstrap interval of W₁(packing, pooled others) and the others' own W₁ spread.

    Parameters
    ----------
    run : list of Packing
        The packings of the single run (configuration) of its group: a scan,
        or the frames of one simulated run. The spatial blocks are drawn from
        one packing, the last (for a run, its latest saved tap).
    ref : list of ndarray
        ζ of each configuration of the other group, pooled as the fixed reference.
    lab_p, lab_o : str
        Names of the two groups.
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    dict
        ``packing``, ``group``, ``reference``, ``block_size`` (in ``unit``),
        ``block_size_d`` (in disk diameters), ``unit``, ``w1``, ``ci_low``,
        ``ci_high`` (W₁ and its 95 % interval, ζ units), ``n_blocks``,
        ``reference_w1`` (W₁ of each configuration of the other group against
        the rest, empty with one) and ``note`` (why the interval is rough or
        missing, and which frame of a several-frame run was used).
    """
    p = run[-1]
    out = {"packing": p.label, "group": lab_p, "reference": lab_o, "block_size": None,
           "w1": math.nan, "ci_low": math.nan, "ci_high": math.nan, "n_blocks": 0,
           "reference_w1": [], "note": ""}
    notes = []
    if len(run) > 1:
        notes.append(f"one run of {len(run)} packings: blocks of its last packing only "
                     f"({p.label})")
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
            notes.append(f"only {r.n_blocks} blocks of {bs / p.diameter:.1f} d: a rough "
                         "interval (a larger scan gives a better one)")
    except ValueError as exc:
        notes.append(str(exc))
        out["w1"] = stats.wasserstein(p.zeta, ref).statistic
    out["note"] = "; ".join(notes)
    if len(ref) >= 2:
        out["reference_w1"] = [
            float(stats.wasserstein(ref[i], [ref[j] for j in range(len(ref)) if j != i])
                  .statistic) for i in range(len(ref))]
    return out


def group_comparisons(
    groups: Mapping[str, list[Packing]],
    *,
    seed: int = ccfg.REPORT_SEED,
    n_permutations: int = ccfg.N_PERMUTATIONS,
    n_ad_resamples: int = ccfg.N_AD_RESAMPLES,
    frames_independent: bool = False,
) -> list[dict]:
    """The comparisons of the report: the scans against each simulated group.

    Without scans, every pair of simulated groups (in group order); with one
    group and no scans, nothing.

    Parameters
    ----------
    groups : mapping str -> list of Packing
        The groups of :func:`group_packings`.
    seed, n_permutations, n_ad_resamples, frames_independent
        Resampling and its unit (see :func:`compare_groups`).

    Returns
    -------
    list of dict
        One :func:`compare_groups` result per pair.
    """
    exp = groups.get("experiment")
    sim_keys = [k for k in groups if k != "experiment"]
    comps: list[dict] = []
    if exp:
        for k in sim_keys:
            comps.append(compare_groups(exp, groups[k], label_a="experiment", label_b=k,
                                        seed=seed, n_permutations=n_permutations,
                                        n_ad_resamples=n_ad_resamples,
                                        frames_independent=frames_independent))
    else:
        for i in range(len(sim_keys)):
            for j in range(i + 1, len(sim_keys)):
                comps.append(compare_groups(groups[sim_keys[i]], groups[sim_keys[j]],
                                            label_a=sim_keys[i], label_b=sim_keys[j],
                                            seed=seed, n_permutations=n_permutations,
                                            n_ad_resamples=n_ad_resamples,
                                            frames_independent=frames_independent))
    return comps


# ---------------------------------------------------------------------------
# Tables
# ---------------------------------------------------------------------------
def class_fractions(z: np.ndarray) -> list[float]:
    """Fraction of the cells in each class of paper Table 1.

    Parameters
    ----------
    z : ndarray, shape (n,)
        ζ of the valid cells (dimensionless).

    Returns
    -------
    list of 8 float
        Fractions of G1..G8; they add up to 1 (all 0 for no cell).
    """
    cls = zeta_class(z)
    counts = np.bincount(cls, minlength=9)[1:]
    return (counts / max(int(counts.sum()), 1)).tolist()


def cell_table(packings: Sequence[Packing]) -> pd.DataFrame:
    """ζ per cell of every packing: one row per disk.

    Parameters
    ----------
    packings : sequence of Packing
        At least one.

    Returns
    -------
    DataFrame, shape (total disks, 14)
        Columns ``source, label, kind, frame, cell, x, y, unit, area, perimeter,
        n_sides, zeta, zeta_class, valid`` (see `Packing.cell_table`): ``frame``
        is the tap of a simulated packing (empty for scans), ``cell`` the disk's
        index in the packing, lengths in ``unit`` (area in unit²), ζ NaN and
        class 0 for excluded cells.
    """
    if not packings:
        raise ValueError("no packings to tabulate.")
    return pd.concat([p.cell_table() for p in packings], ignore_index=True)


def packing_rows(packings: Sequence[Packing]) -> list[dict]:
    """One row of the report's table of packings per packing.

    Parameters
    ----------
    packings : sequence of Packing
        In the order of the table.

    Returns
    -------
    list of dict
        ``label``, ``kind``, ``file`` (the source file's path below the common
        parent of all the sources, so that ``simA/run000.gsd`` and
        ``simB/run000.gsd`` stay apart: ``compare.packing_record.display_paths``),
        ``run`` (its independent run, ``run_name``), ``frame`` (tap, None for a
        scan), ``material`` ("" for a scan), ``protocol``, ``rho``
        (dimensionless), ``n_disks``, ``n_valid``, ``mean_zeta`` (over the
        valid cells), ``diameter`` (in ``unit``), ``unit``.
    """
    names = display_paths([p.source for p in packings])
    return [{"label": p.label, "kind": p.kind, "file": names[p.source], "run": run_name(p),
             "frame": p.frame,
             "material": p.meta.get("material", "") if p.kind == "sim" else "",
             "protocol": p.meta.get("protocol", ""), "rho": float(p.rho),
             "n_disks": p.n_disks, "n_valid": p.n_valid,
             "mean_zeta": float(np.mean(p.zeta)), "diameter": float(p.diameter),
             "unit": p.unit} for p in packings]


def group_counts(groups: Mapping[str, list[Packing]], *,
                 frames_independent: bool = False) -> dict[str, dict]:
    """How many independent runs, packings and configurations each group holds.

    Parameters
    ----------
    groups : mapping str -> list of Packing
        The groups of :func:`group_packings`.
    frames_independent : bool
        Whether the statistics count each frame as a configuration
        (:func:`compare_groups`).

    Returns
    -------
    dict group -> dict
        ``runs`` (independent runs, ``compare.packing_record.run_key``),
        ``packings`` (packings, i.e. frames and scans), ``configurations``
        (the unit of the configuration-level statistics: ``runs``, or
        ``packings`` with ``frames_independent``) and ``unit`` ("run" or
        "frame").
    """
    return {k: {"runs": count_runs(v), "packings": len(v),
                "configurations": len(v) if frames_independent else count_runs(v),
                "unit": "frame" if frames_independent else "run"}
            for k, v in groups.items()}


def fit_rows(table: pd.DataFrame | None) -> list[dict]:
    """The successful laws of one ``compare.compaction.fit_all`` table, as text.

    Parameters
    ----------
    table : DataFrame or None
        ``fit_all`` result of one run (index: law), or None / empty.

    Returns
    -------
    list of dict
        Per successful law: ``law``, ``rho_inf``, ``delta_rho``, ``tau`` (in
        taps), ``shape`` (B, β or α), each "value ± error"; ``delta_aic``,
        ``weight`` (Akaike weight) and ``note`` (ρ∞ above hexagonal close packing).
    """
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


# ---------------------------------------------------------------------------
# The summary (report.json)
# ---------------------------------------------------------------------------
def summarize(
    packings: Sequence[Packing],
    groups: Mapping[str, list[Packing]],
    comparisons: list[dict],
    fits: Mapping[str, pd.DataFrame],
    *,
    title: str,
    command: str | None,
    seed: int,
    created: str | None = None,
    frames_independent: bool = False,
) -> dict:
    """Every number of the report in one dict (the content of ``report.json``).

    Parameters
    ----------
    packings : sequence of Packing
        Every packing of the report.
    groups : mapping str -> list of Packing
        Their groups (:func:`group_packings`).
    comparisons : list of dict
        :func:`group_comparisons` of the groups.
    fits : mapping label -> DataFrame
        Compaction-law fits of the ρ(t) runs (``compare.report_figures.make_figures``),
        possibly empty.
    title : str
        Report title.
    command : str or None
        Command line that produced the report.
    seed : int
        Seed of all resampling.
    created : str, optional
        Time stamp (ISO 8601); default: now, UTC, to the second.
    frames_independent : bool
        Whether the statistics counted each frame as a configuration.

    Returns
    -------
    dict
        ``title, version, created, command, seed, frames_independent, packings``
        (``Packing.summary`` of each, plus ``file`` and ``run`` of
        :func:`packing_rows`), ``groups`` (labels), ``group_counts``
        (:func:`group_counts`), ``class_fractions`` (group -> 8 fractions),
        ``comparisons``, ``compaction_fits`` (run -> :func:`fit_rows`),
        ``caveat`` (:data:`POOLED_CAVEAT`), ``cells_csv`` (file name and columns).
        Plain Python values; NaN where a statistic is undefined.
    """
    if created is None:
        created = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    fractions = {k: class_fractions(np.concatenate([p.zeta for p in v]))
                 for k, v in groups.items()}
    return {
        "title": title,
        "version": package_version(),
        "created": created,
        "command": command,
        "seed": seed,
        "frames_independent": bool(frames_independent),
        "packings": [{**p.summary(), "file": r["file"], "run": r["run"]}
                     for p, r in zip(packings, packing_rows(packings), strict=True)],
        "groups": {k: [p.label for p in v] for k, v in groups.items()},
        "group_counts": group_counts(groups, frames_independent=frames_independent),
        "class_fractions": fractions,
        "comparisons": comparisons,
        "compaction_fits": {k: fit_rows(v) for k, v in fits.items()},
        "caveat": POOLED_CAVEAT,
        "cells_csv": {
            "file": "zeta_cells.csv",
            "columns": "source, label, kind, frame (tap), cell (disk index), x, y, unit, area "
                       "(unit^2), perimeter (unit), n_sides, zeta = C^2/(4 pi S), zeta_class "
                       "(1..8 = G1..G8, 0 excluded), valid",
        },
    }
