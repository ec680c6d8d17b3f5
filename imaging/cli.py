"""``detect``: find the disks in flatbed scans and write the spec §8 outputs.

Usage::

    detect scans/*.png [--dpi 600] [--diameter-mm 4 | --diameter-px 94] [--out DIR]
                       [--region x0,x1,y0,y1] [--polarity auto] [--gamma 1]
                       [--outline auto|rim]

``--dpi`` defaults to the resolution in each file's header (scanners record
it; a camera photo's tag is no scale), else 600 dpi, or no scale at all when
the size is given with ``--diameter-px``; ``--diameter-mm`` defaults to an
estimate from each scan. Both accept one size, a list of size classes
(``4,6``) or a range (``3.5-6.5``).
For every scan ``<stem>.<ext>`` it writes ``<stem>.disks.csv``,
``<stem>.json`` and ``<stem>.overlay.png`` into ``--out`` (atomically, the JSON
renamed last), and prints one summary line. A file that cannot be processed
gets one error line; the others are still processed.

**Resuming.** The JSON records the scan file's SHA-256 and the options that
decide the detection (``input``). A rerun into the same ``--out`` skips every
scan whose three files are there and whose JSON matches the file, the options
and the package version (a line says so), so an interrupted batch continues
where it stopped; ``--redo`` detects them all again.

Exit codes: 0 all scans processed; 1 some scans failed; 2 usage error (bad
option value, no input file matched).
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from compare.command_line import (
    EXIT_FAILED,
    EXIT_OK,
    Command,
    OutputLock,
    Parser,
    add_common_options,
    prepare_output_dir,
    run_command,
    tally_line,
)
from compare.detection_table import detection_paths
from compare.provenance import code_fingerprint, package_version
from compare.regions import PolygonRegion, parse_region, read_polygon_csv
from imaging import config
from imaging.detect import read_scan
from imaging.measure import measure_scan, summary_line, write_outputs
from imaging.scanfile import check_gamma
from imaging.sizes import parse_sizes
from imaging.units import check_dpi

#: Default output directory of ``detect`` (ours).
DEFAULT_OUT = os.path.join("out", "detect")


def _dpi(text: str) -> float:
    try:
        return check_dpi(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _gamma(text: str) -> float:
    try:
        return check_gamma(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _sizes(unit: str, option: str):
    """argparse type of a size option: one size (a float) or a list/range (the text)."""

    def parse(text: str):
        try:
            kind, vals = parse_sizes(text, unit, option)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
        return vals[0] if kind == "single" else text

    return parse


_diameter = _sizes("mm", "--diameter-mm")
_diameter_px = _sizes("px", "--diameter-px")


def _region(text: str):
    try:
        if text.lower().endswith(".csv") or os.path.isfile(text):
            return read_polygon_csv(text, "--region")
        return parse_region(text, "--region")
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def build_parser() -> argparse.ArgumentParser:
    """The ``detect`` argument parser."""
    p = Parser(
        prog="detect",
        description="Detect disks in flatbed scans (TIFF/PNG/JPEG, 8/16-bit, grey or colour) and "
        "write <stem>.disks.csv, <stem>.json and <stem>.overlay.png per scan.",
        epilog="Exit codes: 0 ok; 1 some scans failed, an output that cannot be written or "
        "--out in use; 2 usage error; 130 interrupted (finished scans are kept).",
    )
    p.add_argument("scans", nargs="+", help="scan files or glob patterns (e.g. 'scans/*.png')")
    p.add_argument(
        "--dpi",
        type=_dpi,
        default=None,
        help="scan resolution in dots per inch (default: the file's header, else "
        f"{config.DEFAULT_DPI:g})",
    )
    size = p.add_mutually_exclusive_group()
    size.add_argument(
        "--diameter-mm",
        type=_diameter,
        default=None,
        metavar="D|D1,D2|DMIN-DMAX",
        help="disk diameter in mm (default: estimated from each scan): one size (4), size "
        "classes of a bidisperse packing (4,6: each disk gets the size_class of the nearest) "
        "or the range of a polydisperse one (3.5-6.5)",
    )
    size.add_argument(
        "--diameter-px",
        type=_diameter_px,
        default=None,
        metavar="D|D1,D2|DMIN-DMAX",
        help="the same in px, for photos with no physical scale: without --dpi (a camera "
        "photo's resolution tag is no scale) the mm columns stay empty and the region is in px",
    )
    p.add_argument(
        "--region",
        type=_region,
        default=None,
        metavar="x0,x1,y0,y1|POLYGON.csv",
        help="measuring region: a rectangle in mm (image coordinates), or a CSV of polygon "
        "vertices with columns x_mm,y_mm or x_px,y_px (any container); default: ≥ 3 d from "
        "walls, border and free surface (spec §5), a polygon of the region the disks fill "
        "when the packing is no rectangle",
    )
    p.add_argument(
        "--polarity",
        choices=("auto", "bright", "dark"),
        default="auto",
        help="disks brighter or darker than the background (default: measured)",
    )
    p.add_argument(
        "--gamma",
        type=_gamma,
        default=1.0,
        help="the images' tone curve, level ∝ intensity^(1/GAMMA), undone before detection: "
        "1 for linear data (default; 16-bit raw scans), about 2.2 for the 8-bit output of most "
        "scanner drivers and cameras (the outline fit assumes linear intensity)",
    )
    p.add_argument(
        "--outline",
        choices=("auto", "rim"),
        default="auto",
        help="where the radii come from: each disk's rim profile (rim), or, where the packing's "
        "touching pairs describe the outline better, its steepest edge plus the one offset "
        "that makes those pairs touch (auto, the default; a rim as narrow as the blur is read "
        "right only so); give rim for disks held apart at equal gaps",
    )
    p.add_argument(
        "--redo",
        action="store_true",
        help="detect every scan again, also those whose outputs in --out are up to date "
        "(same file, options, version and code; skipped by default, so a rerun resumes a "
        "batch)",
    )
    add_common_options(p, out_default=DEFAULT_OUT,
                       out_help="output directory of the tables, sidecars and overlays")
    return p


def _expand(patterns: Sequence[str]) -> list[str]:
    files: list[str] = []
    for pat in patterns:
        if os.path.exists(pat) or not glob.has_magic(pat):
            files.append(pat)
        else:
            files.extend(sorted(glob.glob(pat)))
    return files


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``detect``; returns the exit code (0, 1, 2 or 130)."""
    return run_command("detect", _main, argv)


def _main(cmd: Command, argv: Sequence[str] | None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    for pat in args.scans:
        if os.path.isdir(pat):
            parser.error(f"{pat} is a directory; give image files or a glob such as "
                         f"'{os.path.join(pat, '*.png')}'")
    files = _expand(args.scans)
    if not files:
        parser.error(f"no file matched {' '.join(args.scans)}")
    stems = [Path(f).name.rsplit(".", 1)[0] for f in files]
    dup = sorted({s for s in stems if stems.count(s) > 1})
    if dup:
        parser.error(f"several inputs share the stem(s) {', '.join(dup)}; their outputs "
                     "would overwrite each other")
    out = prepare_output_dir(args.out)
    cmd.out = out
    with OutputLock(out, "detect"):
        return _detect(cmd, args, argv, files, stems, out)


def _options(args) -> dict:
    """The options that decide a detection, as the JSON records them (``input.options``)."""
    region = args.region
    if isinstance(region, PolygonRegion):
        region = {"unit": region.unit, "vertices": region.vertices.tolist()}
    elif region is not None:
        region = list(region)
    return {"dpi": args.dpi, "diameter_mm": args.diameter_mm, "diameter_px": args.diameter_px,
            "region": region, "polarity": args.polarity, "gamma": args.gamma,
            "outline": args.outline}


def _sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _up_to_date(out: Path, stem: str, record: dict) -> bool:
    """True when ``out`` holds all three files of ``stem`` and its JSON has this ``input``."""
    paths = detection_paths(out, stem)
    if not all(p.exists() for p in paths.values()):
        return False
    try:
        meta = json.loads(paths["json"].read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return (isinstance(meta, dict) and meta.get("input") == record
            and meta.get("version") == package_version())


def _detect(cmd, args, argv, files, stems, out) -> int:
    quiet = args.quiet
    failed = done = skipped = 0
    options = _options(args)
    # JSON round trip: the record compared is the one a JSON file gives back
    options = json.loads(json.dumps(options))
    for path, stem in tqdm(
        list(zip(files, stems, strict=True)),
        desc="detect",
        unit="scan",
        file=sys.stderr,
        disable=quiet or args.no_progress,
    ):
        cmd.on_interrupt = (f"{done} scan(s) finished and written to {out}, each with all "
                            "three files; rerun the same command to continue with the others")
        try:
            wanted = {"sha256": _sha256(path), "options": options,
                      "code": code_fingerprint(("imaging", "compare"))}
            if not args.redo and _up_to_date(out, stem, wanted):
                skipped += 1
                done += 1
                if not quiet:
                    tqdm.write(f"{path}: up to date in {out} (--redo detects it again)")
                continue
            image = read_scan(path)
            disks, info = measure_scan(
                image,
                dpi=args.dpi,
                diameter_mm=args.diameter_mm,
                diameter_px=args.diameter_px,
                region_mm=args.region,
                source=path,
                polarity=args.polarity,
                gamma=args.gamma,
                outline=args.outline,
            )
            info["command"] = ["detect", *argv]  # with the version: reproducible from the JSON
            info["input"] = wanted
            # the wall-clock time goes to the summary line only: every file is
            # then the same bit for bit when the command is rerun
            record = {k: v for k, v in info.items() if k != "elapsed_s"}
            write_outputs(out, stem, image, disks, record)
        except (ValueError, OSError) as e:
            failed += 1
            msg = str(e)
            if isinstance(e, OSError) and e.filename is None and e.strerror:
                msg = f"cannot write its outputs in {out}: {e.strerror}"  # a full disk, say
            tqdm.write(f"detect: error: {msg if path in msg else f'{path}: {msg}'}",
                       file=sys.stderr)
            continue
        done += 1
        if not quiet or len(files) == 1:
            tqdm.write(summary_line(path, info))
    if len(files) > 1:
        line = tally_line("detect", done, failed, "scans")
        print(line + (f" ({skipped} up to date from an earlier run)" if skipped else ""))
    return EXIT_FAILED if failed else EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
