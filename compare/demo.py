"""End-to-end demo of the shared analysis on the bundled packing (``make demo``).

Loads ``fixtures/packings/polycrystal.csv`` (or ``--packing FILE``: a CSV with
columns x, y, d and ``# key: value`` header comments, ``period`` among them for
an x-periodic box), computes the Voronoi cells and ζ, prints a short table and
writes under ``--out``:

- ``voronoi_map.png`` / ``voronoi_map.pdf``: cells coloured by paper Table 1 class;
- ``zeta_distribution.png`` / ``.pdf``: P(ζ) normalised to unit integral;
- ``cells.csv``: per-cell values (x, y, area, perimeter, n_sides, zeta, class,
  status), with a header carrying the package version and the parameters.

Run: ``python -m compare.demo --out out``.
"""

from __future__ import annotations

import argparse
import io
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import compare
from compare.fileio import atomic_path, atomic_write_text
from compare.plots import plot_voronoi_map, plot_zeta_distribution
from compare.provenance import package_version
from compare.regions import measuring_region

DEFAULT_PACKING = Path(__file__).resolve().parents[1] / "fixtures" / "packings" / "polycrystal.csv"


def load_packing(path: str | Path) -> tuple[pd.DataFrame, dict[str, str]]:
    """Read a packing CSV (columns x, y, d; ``# key: value`` header comments).

    Returns
    -------
    (DataFrame, dict)
        The disks and the header metadata (strings).
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    meta: dict[str, str] = {}
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        key, sep, value = line[1:].partition(":")
        if sep:
            meta[key.strip()] = value.strip()
    df = pd.read_csv(io.StringIO(text), comment="#")
    missing = {"x", "y", "d"} - set(df.columns)
    if missing:
        raise ValueError(f"{path}: missing column(s) {sorted(missing)}; expected x, y, d.")
    return df, meta


def summary_table(cells: compare.VoronoiCells, rho: float | None) -> str:
    """The text table the demo prints: counts, mean ζ, class fractions."""
    z = cells.zeta[cells.valid]
    cls = compare.zeta_class(z)
    frac = np.bincount(cls, minlength=9)[1:] / max(len(z), 1)
    rows = [
        ("cells", f"{len(cells)}"),
        ("valid cells", f"{int(cells.valid.sum())}"),
        ("excluded: boundary / surface / region",
         " / ".join(str(int(np.sum(cells.status == s))) for s in
                    (compare.CellStatus.BOUNDARY, compare.CellStatus.SURFACE,
                     compare.CellStatus.REGION))),
        ("mean ζ (valid cells)", f"{np.mean(z):.4f}" if len(z) else "n/a"),
    ]
    if rho is not None:
        rows.append(("packing fraction ρ (spec §5)", f"{rho:.4f}"))
    for label, f in zip(compare.zeta_class_labels(), frac, strict=True):
        rows.append((f"fraction {label}", f"{f:.3f}"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def _packing_fraction(df: pd.DataFrame, period: float | None) -> tuple[float, tuple] | None:
    """ρ in the spec §5 simulation region, when the packing is x-periodic."""
    if period is None:
        return None
    pts = df[["x", "y"]].to_numpy()
    d = float(df["d"].median())
    region = measuring_region(pts, d, period)
    if region is None:
        return None
    rho = compare.packing_fraction(pts, 0.5 * df["d"].to_numpy(), region, period=period)
    return float(rho), region


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m compare.demo",
        description="Voronoi cells, shape factors and P(ζ) of a bundled packing.",
    )
    parser.add_argument("--out", type=Path, default=Path("out"),
                        help="output directory (created; default: out)")
    parser.add_argument("--packing", type=Path, default=DEFAULT_PACKING,
                        help="packing CSV with columns x, y, d (default: the bundled one)")
    args = parser.parse_args(argv)
    if not args.packing.is_file():
        parser.error(f"packing file {args.packing} does not exist")
    try:
        df, meta = load_packing(args.packing)
    except ValueError as exc:
        parser.error(str(exc))
    period = float(meta["period"]) if "period" in meta else None
    units = meta.get("units", "").split(" ")[0] or ""
    unit_label = "L" if units == "simulation" else units

    pts = df[["x", "y"]].to_numpy()
    cells = compare.VoronoiCells(pts, period=period)
    rr = _packing_fraction(df, period)
    rho = rr[0] if rr else None

    print(f"compare demo: {args.packing.name} ({len(pts)} disks, "
          f"{'x-periodic, L = ' + format(period, 'g') if period else 'open'})")
    print(summary_table(cells, rho))

    out = args.out
    written: list[Path] = []
    ax = plot_voronoi_map(cells, diameter=df["d"].to_numpy(), units=unit_label,
                          title=f"Voronoi cells by shape factor ζ ({args.packing.name})")
    for ext in ("png", "pdf"):
        target = out / f"voronoi_map.{ext}"
        with atomic_path(target) as tmp:
            ax.figure.savefig(tmp, dpi=200)
        written.append(target)
    plt.close(ax.figure)

    dist = compare.zeta_distribution(cells.zeta)
    ax = plot_zeta_distribution({args.packing.stem: dist}, marker="o", ms=3)
    for ext in ("png", "pdf"):
        target = out / f"zeta_distribution.{ext}"
        with atomic_path(target) as tmp:
            ax.figure.savefig(tmp, dpi=200)
        written.append(target)
    plt.close(ax.figure)

    table = cells.to_dataframe()
    table.insert(2, "d", df["d"].to_numpy())
    header = [
        f"# compare.demo, granular-compaction {package_version()}",
        f"# packing: {args.packing.name}",
        f"# period: {period if period is not None else 'none (open)'}",
        f"# probe_radius: {cells.probe_radius:.9g}",
        f"# units: {meta.get('units', 'as in the packing file')}",
        "# zeta = C^2/(4 pi S), NaN for excluded cells; zeta_class 1..8 = G1..G8, 0 excluded",
    ]
    if rr:
        header.append(f"# rho: {rr[0]:.6f} in region (x0, x1, y0, y1) = {rr[1]}")
    target = out / "cells.csv"
    atomic_write_text(target, "\n".join(header) + "\n" + table.to_csv(index=False,
                                                                        float_format="%.9g"))
    written.append(target)
    print("wrote:")
    for p in written:
        print(f"  {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
