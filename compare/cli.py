"""The ``compare`` command: scanned vs simulated packings, one HTML report (issue 6).

Usage::

    compare EXP.disks.csv [...] SIM.gsd [...] [--taps 2,8,...] [--out DIR]

Reads any number of detection tables (``detect`` output, spec §8) and
simulated trajectories (``simulate`` output), prints the density and cell
counts of each packing, computes ζ with the shared Voronoi module, and writes
into ``--out``: ``report.html`` (self-contained), ``report.json``,
``zeta_cells.csv`` (ζ per cell) and ``figures/*.pdf|png``.

Exit codes (``compare.command_line``): 0 ok; 1 an input that cannot be read
(missing, unreadable, not a detection table or trajectory, a table and sidecar
that do not belong together), an output that cannot be written, or ``--out``
in use by another command; 2 usage error (bad arguments, or inputs that do not
fit them: too few cells, an empty region, a missing tap); 130 interrupted
(nothing is half-written). One sentence on stderr.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from compare import config as ccfg
from compare.command_line import (
    EXIT_OK,
    Command,
    FileProblem,
    OutputLock,
    Parser,
    UsageError,
    add_common_options,
    prepare_output_dir,
    run_command,
)
from compare.fileio import UnreadableFileError
from compare.inputs import load_packings
from compare.regions import parse_region
from compare.report import build_report
from compare.trajectory import read_trajectory

#: Default output directory of ``compare`` (ours).
DEFAULT_OUT = "out/compare"


def _int_list(text: str) -> list[int]:
    try:
        vals = [int(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated tap numbers such as 2,8,15, got {text!r}") from None
    if not vals or any(v < 0 for v in vals):
        raise argparse.ArgumentTypeError(f"taps must be integers >= 0, got {text!r}")
    return vals


def _region(text: str) -> tuple[float, float, float, float]:
    try:
        return parse_region(text, "--region")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).rstrip(".")) from None


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``compare``."""
    p = Parser(
        prog="compare",
        description="Compare scanned (detect) and simulated (simulate) 2D packings by the "
                    "Voronoi shape factor zeta: densities, P(zeta), KS/AD/Wasserstein and a "
                    "configuration-level permutation test, in one HTML report.",
        epilog="Exit codes: 0 ok; 1 an input that cannot be read, an output that cannot be "
               "written or --out in use; 2 usage error; 130 interrupted.")
    p.add_argument("inputs", nargs="+", metavar="FILE",
                   help="detection tables (*.disks.csv, with their .json sidecar) and "
                        "simulated trajectories (*.gsd)")
    p.add_argument("--taps", type=_int_list, default=None, metavar="T1,T2,...",
                   help="taps to take from every trajectory (default: its last packing)")
    p.add_argument("--region", type=_region, default=None, metavar="X0,X1,Y0,Y1",
                   help="measuring region of the scans in mm (default: from each sidecar)")
    p.add_argument("--min-cells", type=_positive_int, default=ccfg.MIN_VALID_CELLS,
                   metavar="N", help="fewest valid Voronoi cells per packing "
                                     f"(default {ccfg.MIN_VALID_CELLS})")
    p.add_argument("--permutations", type=_positive_int, default=ccfg.N_PERMUTATIONS,
                   metavar="N", help="random labelings of the configuration-level test when "
                                     f"it is not exact (default {ccfg.N_PERMUTATIONS})")
    p.add_argument("--seed", type=int, default=ccfg.REPORT_SEED,
                   help=f"seed of all resampling (default {ccfg.REPORT_SEED})")
    p.add_argument("--frames-independent", action="store_true",
                   help="treat every saved tap of a run as an independent configuration in "
                        "the permutation test and the bootstrap (default: one run is one "
                        "configuration; the report says which)")
    p.add_argument("--no-figures", action="store_true", help="write no figures")
    add_common_options(p, out_default=DEFAULT_OUT,
                       out_help="output directory of the report, the cell table and the figures")
    return p


def _rho_tables(paths: Sequence[Path]) -> dict[str, pd.DataFrame]:
    """ρ per tap of each trajectory: its ``runNNN.csv`` table, else its frames."""
    out = {}
    for p in paths:
        table = p.with_suffix(".csv")
        tb = None
        if table.is_file():
            try:
                tb = pd.read_csv(table, comment="#")
            except Exception:  # a foreign CSV beside the file: fall back to the frames
                tb = None
            if tb is not None and not {"tap", "rho"} <= set(tb.columns):
                tb = None
        if tb is None:
            frames = read_trajectory(p)
            tb = pd.DataFrame({"tap": [f.frame for f in frames], "rho": [f.rho for f in frames]})
        if "attempt" in tb.columns:
            tb = tb[tb["attempt"] == tb["attempt"].max()]
        if int((tb["tap"] >= 1).sum()) >= 8:
            out[p.stem if p.parent.name in ("", ".") else f"{p.parent.name}/{p.stem}"] = tb
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``compare``; returns the exit code (0, 1, 2 or 130)."""
    return run_command("compare", _main, argv)


def _main(cmd: Command, argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    for f in args.inputs:
        path = Path(f)
        if path.is_dir():
            parser.error(f"{f} is a directory; give the files in it, e.g. {path}/*.gsd or "
                         f"{path}/*.disks.csv")
        if path.suffix.lower() not in (".csv", ".gsd"):
            parser.error(f"{f}: expected a detection table (.disks.csv) or a simulated "
                         "trajectory (.gsd)")
        if not path.is_file():
            parser.error(f"{f}: no such file")
    out = prepare_output_dir(args.out)  # before any of the work
    cmd.out = out
    cmd.on_interrupt = f"nothing was written to {out} (the report is written last)"
    with OutputLock(out, "compare"):
        return _compare(parser, args, out, argv)


def _compare(parser, args, out: Path, argv) -> int:
    try:
        packings = load_packings(args.inputs, args.taps, region=args.region,
                                 min_cells=args.min_cells)
    except UnreadableFileError as exc:  # a missing, unreadable or foreign file: exit 1
        raise FileProblem(str(exc)) from None
    except ValueError as exc:  # the content does not fit the options: exit 2
        raise UsageError(str(exc)) from None

    width = max(len(p.label) for p in packings)
    if not args.quiet:
        print(f"compare: {len(packings)} packing(s)")
    for p in packings if not args.quiet else []:
        extra = ""
        if p.kind == "sim":
            extra = f"  material {p.meta.get('material', '?')}, {p.meta.get('protocol', '')}"
        print(f"  {p.label:<{width}}  {p.kind}  rho = {p.rho:.4f}  "
              f"disks {p.n_disks:5d}  valid cells {p.n_valid:5d}{extra}")

    gsd = list(dict.fromkeys(Path(f) for f in args.inputs if Path(f).suffix.lower() == ".gsd"))
    rho_runs = _rho_tables(gsd) if gsd and not args.no_figures else None
    command = "compare " + " ".join(shlex.quote(a) for a in (
        sys.argv[1:] if argv is None else list(argv)))
    try:
        rep = build_report(packings, out, taps=args.taps, rho_runs=rho_runs,
                           command=command, seed=args.seed, n_permutations=args.permutations,
                           figures=not args.no_figures,
                           frames_independent=args.frames_independent)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    unit = "frames" if args.frames_independent else "runs"
    for c in rep.summary["comparisons"]:
        pk = c["permutation_ks"]
        perm = (f"permutation p = {pk['pvalue']:.3g} ({c['configs_a']} vs {c['configs_b']} "
                f"{unit})" if pk else f"permutation test: {c['permutation_note']}")
        print(f"  {c['a']} vs {c['b']}: KS D = {c['ks']['statistic']:.4f} "
              f"(pooled p = {c['ks']['pvalue']:.3g}), W1 = {c['wasserstein']['statistic']:.5f}, "
              f"{perm}")
    print(f"report: {rep.html}")
    print(f"cells:  {rep.cells_csv}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
