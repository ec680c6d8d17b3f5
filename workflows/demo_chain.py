"""End-to-end demo of issue 6 (``make demo``): scan -> detect -> simulate -> compare.

1. ``detect`` the bundled synthetic scan ``fixtures/scans/lowres_4mm_300dpi.png``
   (4 mm disks at 300 dpi, ~450 disks); its sidecar gives the measuring
   region and the packing fraction ρ of spec §5.
2. Simulate packings of material B (the experiment's stainless-steel-like
   disks, paper §4) tapped at ξ = 3 % until their ρ matches the scan's
   (``granular.match_density``), and one of material A for contrast.
3. Run ``compare`` on the detection table and the GSD files: the HTML report
   with the Voronoi maps, P(ζ) overlays, KS/AD/W₁ and the configuration-level
   permutation test.

Run: ``python -m workflows.demo_chain --out out/demo`` (about 1-3 minutes on a
loaded 2-core machine; finished simulations are reused on a second run).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from compare.cli import main as compare_main
from compare.detection_table import detection_paths
from granular.runstore import OutputConflictError, RunFiles
from granular.tapping import TargetNotReachedError, match_density
from imaging.cli import main as detect_main

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SCAN = REPO / "fixtures" / "scans" / "lowres_4mm_300dpi.png"
DEFAULT_DPI = 300.0
#: Density tolerance of the matched simulations (spec §5 ρ; ±0.005 is about the
#: experiment's quoted uncertainty, paper §4: "±0.01").
MATCH_TOLERANCE = 0.005
#: Expansion factor of the matching runs (paper Fig. 6: ξ = 3 %).
MATCH_XI = 0.03


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m workflows.demo_chain",
        description="Detect a bundled scan, simulate packings matched to its density, and "
                    "compare them (HTML report).")
    p.add_argument("--out", type=Path, default=Path("out/demo"),
                   help="output directory (default out/demo)")
    p.add_argument("--scan", type=Path, default=DEFAULT_SCAN, help="scan to detect")
    p.add_argument("--dpi", type=float, default=DEFAULT_DPI, help="its resolution (dpi)")
    p.add_argument("--n", type=int, default=1000, help="disks per simulated packing (1000)")
    p.add_argument("--runs", type=int, default=3, help="matched packings of material B (3)")
    p.add_argument("--seed", type=int, default=6, help="root seed of the simulations")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; returns 0 on success, 1 if no simulated packing matched, 2 on usage errors."""
    args = _parser().parse_args(argv)
    if not args.scan.is_file():
        print(f"demo: error: scan {args.scan} not found.", file=sys.stderr)
        return 2
    if args.n < 200 or args.runs < 1:
        print("demo: error: --n must be >= 200 and --runs >= 1.", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    out = args.out

    # 1. detect -------------------------------------------------------------
    print(f"[1/3] detect {args.scan.name}")
    rc = detect_main([str(args.scan), "--dpi", f"{args.dpi:g}", "--out", str(out / "detect")])
    if rc != 0:
        print("demo: error: detection failed.", file=sys.stderr)
        return 1
    det = detection_paths(out / "detect", args.scan.stem)
    table = det["csv"]
    side = json.loads(det["json"].read_text(encoding="utf-8"))
    rho = side.get("packing_fraction")
    if rho is None:
        print("demo: error: the scan has no measuring region; use a larger scan.", file=sys.stderr)
        return 1
    print(f"      scan density rho = {rho:.4f}")

    # 2. simulate -----------------------------------------------------------
    print(f"[2/3] simulate {args.runs} packing(s) of material B (and 1 of A) matched to "
          f"rho = {rho:.4f} ± {MATCH_TOLERANCE} at xi = {100 * MATCH_XI:g} %")
    gsd: list[Path] = []
    for material, runs in (("B", args.runs), ("A", 1)):
        sim_dir = out / f"sim{material}"
        for i in range(runs):
            kw = dict(xi=MATCH_XI, tolerance=MATCH_TOLERANCE, n=args.n, material=material,
                      seed=args.seed, run_index=i, out=sim_dir, progress=True)
            try:
                try:
                    res = match_density(rho, **kw)
                except OutputConflictError:
                    # An earlier demo matched another density (the scan or the
                    # detector changed): the demo owns out/, so start this run afresh.
                    RunFiles(sim_dir, f"run{i:03d}").remove()
                    res = match_density(rho, **kw)
            except TargetNotReachedError as exc:
                print(f"      {material} run {i}: {exc}")
                continue
            m = res.matched
            print(f"      {material} run {i}: rho = {m['rho']:.4f} at tap {m['tap']} "
                  f"(attempt {m['attempt']})")
            gsd.append(sim_dir / f"run{i:03d}.gsd")
    if not any("simB" in str(g) for g in gsd):
        print("demo: error: no simulated packing of B matched the scan's density.",
              file=sys.stderr)
        return 1

    # 3. compare ------------------------------------------------------------
    print("[3/3] compare")
    rc = compare_main([str(table), *map(str, gsd), "--out", str(out / "compare")])
    if rc != 0:
        return rc
    html = (out / "compare" / "report.html").resolve()
    print(f"demo finished in {time.perf_counter() - t0:.0f} s")
    print(f"HTML report: {html}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
