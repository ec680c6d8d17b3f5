"""Benchmark: the measurement chain round trip on full-size packings (issue 6).

Simulated packings of the paper's size (N = 1000 disks of material B, tapped
twice at ξ = 3 %, paper Fig. 6) are rendered as 600-dpi scans of 4 mm disks
(~5300 x 1900 px each), detected, matched to the truth, and P(ζ) of the
detected centres is compared with P(ζ) of the true centres in the same
measuring region (``workflows.roundtrip``). Optionally (``--a4``) also one
scanner-size dense packing (210 x 297 mm, ~3500 disks of 4 mm, paper §4).

Printed figures
---------------
* per packing: recall, precision, centre RMSE (px and d), diameter bias, ρ
  of the detected vs the true disks, valid cells, KS and W₁ detected vs true;
* the chain's effect on P(ζ) against the baseline measured in the same run:
  the KS distance between the true P(ζ) of two *different* packings
  (packing-to-packing variation). The ratio median KS(detected_i, true_i) /
  median KS(true_i, true_j) is the detector's share (< 1: invisible next to
  the ensemble's own spread);
* the configuration-level permutation p-value (detected vs true packings);
* a corrupted detection (centres jittered by 0.2 d) as a positive control;
* wall-clock time of rendering and detection per megapixel, against the
  time of the Voronoi analysis of the same packings (ratio).

Run: ``.venv/bin/python benchmarks/bench_roundtrip.py [--packings 4] [--a4]``.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import pandas as pd


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--packings", type=int, default=4, help="simulated packings (default 4)")
    ap.add_argument("--n", type=int, default=1000, help="disks per packing (default 1000)")
    ap.add_argument("--dpi", type=float, default=600.0, help="scan resolution (default 600)")
    ap.add_argument("--a4", action="store_true", help="also one 210 x 297 mm dense packing")
    ap.add_argument("--seed", type=int, default=20110101)
    args = ap.parse_args(argv)
    # scipy falls back from the exact KS p-value for large samples; harmless here
    warnings.filterwarnings("ignore", message="ks_2samp: Exact calculation unsuccessful")

    from compare import config as ccfg
    from compare.packing_record import packing_from_arrays
    from compare.voronoi import VoronoiCells
    from granular import tapping
    from workflows import roundtrip as rt

    t0 = time.perf_counter()
    packs = []
    for i in range(args.packings):
        res = tapping.run("2@0.03", n=args.n, material="B", seed=args.seed, run_index=i)
        packs.append(packing_from_arrays(res.positions, res.params["d"], kind="sim",
                                         label=f"B run {i}", unit="L", bed_x=res.bed_x))
    t_sim = time.perf_counter() - t0
    print(f"simulated {len(packs)} packings of N = {args.n} (B, 2 taps at 3 %) in {t_sim:.1f} s")

    # render, then detect + match + ζ (chain_packing), timed separately
    chains, t_render, t_detect, mpix = [], 0.0, 0.0, 0.0
    items = list(packs)
    if args.a4:
        df = rt.generated_packings(1, width_d=210 / 4.0, height_d=297 / 4.0, rho=0.83,
                                   seed=args.seed)[0]
        items.append(df)
    for k, pk in enumerate(items):
        t = time.perf_counter()
        scan = rt.render_packing(pk, dpi=args.dpi, seed=args.seed + k,
                                 label=pk.label if hasattr(pk, "label") else "A4 dense")
        t_render += time.perf_counter() - t
        mpix += scan.image.size / 1e6
        t = time.perf_counter()
        chains.append(rt.chain_packing(scan))
        t_detect += time.perf_counter() - t
    # the same statistics as rt.round_trip, on the chains computed above
    from compare import stats

    zd = [c.detected.zeta for c in chains]
    zt = [c.true.zeta for c in chains]
    perm = stats.permutation_test_configurations(zd, zt, "ks", seed=args.seed)
    paired = np.array([c.ks for c in chains])
    between = np.array([stats.ks_test(zt[i], zt[j]).statistic
                        for i in range(len(zt)) for j in range(i + 1, len(zt))])
    table = pd.DataFrame([c.summary() for c in chains])
    pd.set_option("display.width", 200)
    print(table.drop(columns=["n_true", "n_detected"]).to_string(
        index=False, float_format=lambda v: f"{v:.4g}"))
    print()
    print(f"pooled KS D (detected vs true)      {stats.ks_test(zd, zt).statistic:.4f}")
    print(f"pooled W1 (detected vs true)        {stats.wasserstein(zd, zt).statistic:.5f}")
    print(f"configuration permutation p (KS)    {perm.pvalue:.3f}  ({perm.n_configs_a} vs "
          f"{perm.n_configs_b}, exact = {perm.exact})")
    share = float(np.median(paired) / np.median(between))
    print(f"median KS(detected_i, true_i)       {np.median(paired):.4f}")
    print(f"baseline: median KS(true_i, true_j) {np.median(between):.4f}")
    print(f"ratio (detector share)              {share:.3f}")

    # positive control: the same scans with centres jittered by 0.2 d
    jit = rt.round_trip(packs[: max(2, min(len(packs), 4))], dpi=args.dpi, jitter_d=0.2,
                        seed=args.seed)
    s = jit.summary()
    print(f"control, jitter 0.2 d: KS {s['paired_ks_median']:.3f} (ratio "
          f"{s['detector_share']:.2f}), permutation p {s['permutation_pvalue']:.3f}")

    # timing against the Voronoi analysis of the same packings
    t = time.perf_counter()
    for c in chains:
        VoronoiCells(c.true.centers, None, region=c.true.region,
                     exclude_within=ccfg.CELL_REGION_MARGIN_D * c.true.diameter)
    t_vor = time.perf_counter() - t
    print()
    print(f"render  {t_render:6.1f} s  ({t_render / mpix:.2f} s/Mpx, {mpix:.0f} Mpx)")
    print(f"detect  {t_detect:6.1f} s  ({t_detect / mpix:.2f} s/Mpx; with matching and ζ)")
    ratio = t_detect / max(t_vor, 1e-9)
    print(f"voronoi {t_vor:6.2f} s  (baseline); detect/voronoi = {ratio:.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
