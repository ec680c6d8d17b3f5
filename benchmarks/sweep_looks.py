"""Random combinations of looks, scales and packings: what the detector does on scans
no one tuned it on (issue 13).

Usage::

    .venv/bin/python benchmarks/sweep_looks.py                 # 60 scans, seed 1
    .venv/bin/python benchmarks/sweep_looks.py --n 20 --seed 2

:mod:`benchmarks.bench_detect` ``--looks`` varies one nuisance factor at a
time; here every factor is drawn at once, per scan, uniformly: the scanner
(300, 400, 600, 800 or 1200 dpi; blur σ 0.5-3 px of the image), the disks
(3, 4, 5, 6 or 8 mm; rim profile flat, ramp, bright bevel or none, 0.05-0.3
mm wide, widths up to 1.5 x apart from disk to disk; texture; reflectivity
spread up to 0.2), the packing (ρ 0.74-0.86, ``dense_packing``), the
sensor (read noise 1-8 grey levels, JPEG quality 40-94 for 40 % of the
scans, polarity) and the lamp (falloff up to ±20 % and drift up to ±20 %).
Each scan is a square of 14 diameters (600-2200 px). Per scan: truth disks
not cut by the border, recall, false detections, centre RMSE (px), ρ bias of
the detected radii and, as the baseline, of the nominal diameter, against the
truth in the same region (spec §5), the radius bias and per-disk scatter
(px), and where the radii came from. Then the totals against the issue's
goals (recall ≥ 99.9 %, false ≤ 0.1 %, |ρ bias| ≤ 0.002). The measuring region
is 8 d square (the spec's 3 d margins), ~65 disks: a per-disk radius scatter
s alone moves ρ by about 2ρ s / (r √65), 0.0013 for s = 0.3 px on 4 mm disks at
600 dpi, which is why the one-factor table uses larger scans.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import numpy as np
import pandas as pd

from compare.regions import default_scan_region, scan_packing_fraction
from imaging.dense_packing import dense_packing
from imaging.detect import detect_disks
from imaging.synthetic import ScanStyle, render_scan
from imaging.truth_match import score_detection


def draw_scan(rng: np.random.Generator) -> dict:
    """One random combination: dpi, d (mm), ρ, side (px), ScanStyle and seed."""
    dpi = float(rng.choice([300, 400, 600, 800, 1200]))
    d = float(rng.choice([3.0, 4.0, 5.0, 6.0, 8.0]))
    phi = float(rng.uniform(0.74, 0.86))
    px_per_mm = dpi / 25.4
    side = int(min(2200, max(600, 14 * d * px_per_mm)))
    prof = str(rng.choice(["flat", "ramp", "bright", "none"]))
    w = float(rng.uniform(0.05, 0.3))
    style = replace(
        ScanStyle(),
        rim_profile=prof,
        rim_width_mm=(w, min(0.3, w * float(rng.uniform(1, 1.5)))),
        texture_kind=str(rng.choice(["rings", "brushed", "plain"])),
        face_sd=float(rng.uniform(0, 0.2)),
        blur_mm=float(rng.uniform(0.5, 3.0)) / px_per_mm,
        read_noise=float(rng.uniform(1, 8)),
        jpeg_quality=(None if rng.random() < 0.6 else int(rng.integers(40, 95))),
        polarity=str(rng.choice(["bright", "dark"])),
        vignetting=float(rng.uniform(0, 0.4)),
        scan_drift=float(rng.uniform(0, 0.2)),
    )
    return {"dpi": dpi, "d_mm": d, "phi": phi, "side": side, "style": style,
            "seed": int(rng.integers(1e6))}


def run_scan(case: dict) -> dict:
    """Render one drawn scan, detect, and score it against its truth."""
    d, dpi, side = case["d_mm"], case["dpi"], case["side"]
    px_per_mm = dpi / 25.4
    pk = dense_packing(side / px_per_mm + 2 * d, side / px_per_mm + 2 * d, d, case["phi"],
                       seed=case["seed"])
    img, truth = render_scan(pk, (side, side), dpi=dpi, origin_mm=(d, d), seed=case["seed"] + 1,
                             style=case["style"])
    st = case["style"]
    row = {"dpi": dpi, "d_mm": d, "phi": round(case["phi"], 3), "rim": st.rim_profile,
           "rim_mm": round(st.rim_width_mm[0], 2), "blur_px": round(st.blur_mm * px_per_mm, 2),
           "noise": round(st.read_noise, 1), "jpeg": st.jpeg_quality or "-",
           "polarity": st.polarity}
    r = 0.5 * d * px_per_mm
    t = time.perf_counter()
    det = detect_disks(img, dpi, d)
    row["time_s"] = time.perf_counter() - t
    sc = score_detection(det, truth, 0.3 * r)
    row.update(n=sc["n"], recall=sc["recall"], false=sc["false"], rmse=sc["rmse"],
               rbias=float(sc["dr"].mean()), rsd=float(sc["dr"].std()),
               outline=det.attrs["params"]["outline_source"])
    reg = default_scan_region(truth, img.shape, 2 * r)
    if reg is None:  # 14 d at 1200 dpi and 8 mm exceeds 2200 px: too small for the margins
        row["rho_bias"] = row["rho_nom_bias"] = np.nan
        return row
    rho = scan_packing_fraction(truth, reg)
    row["rho_bias"] = scan_packing_fraction(det, reg) - rho
    row["rho_nom_bias"] = scan_packing_fraction(det.assign(r_px=r), reg) - rho
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=60, help="scans to draw")
    ap.add_argument("--seed", type=int, default=1, help="seed of the draws")
    args = ap.parse_args(argv)
    if args.n < 1:
        ap.error(f"--n must be at least 1, got {args.n}.")
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    rows = []
    for k in range(args.n):
        r = run_scan(draw_scan(rng))
        rows.append({"scan": k, **r})
        print(f"{k:3d} {r['dpi']:5.0f} dpi {r['d_mm']:.0f} mm ρ {r['phi']:.3f} {r['rim']:6s} "
              f"{r['rim_mm']:.2f} mm blur {r['blur_px']:.2f} px noise {r['noise']:.1f} "
              f"jpeg {r['jpeg']!s:>2} {r['polarity']:6s} | n {r['n']:4d} recall "
              f"{r['recall']:.4f} false {r['false']} rmse {r['rmse']:.3f} dr "
              f"{r['rbias']:+.3f} ± {r['rsd']:.3f} px ρ bias "
              f"{r['rho_bias']:+.4f} (nominal {r['rho_nom_bias']:+.4f}) {r['outline']}",
              flush=True)
    df = pd.DataFrame(rows)
    n = int(df.n.sum())
    missed = int(np.round(df.n * (1 - df.recall)).sum())
    rho = df.rho_bias.dropna()
    nom = df.rho_nom_bias.dropna()
    print(f"\n{len(df)} scans (seed {args.seed}), {n} disks: {missed} missed "
          f"(recall {1 - missed / n:.5f}), {int(df['false'].sum())} false")
    print(f"|ρ bias| ≤ 0.002 in {int((rho.abs() <= 0.002).sum())} of {len(rho)} scans with a "
          f"region; median {rho.median():+.4f}, range {rho.min():+.4f} to {rho.max():+.4f}")
    print(f"radius bias, median over the scans {df.rbias.median():+.3f} px (range "
          f"{df.rbias.min():+.3f} to {df.rbias.max():+.3f}); per-disk scatter, median "
          f"{df.rsd.median():.3f} px")
    print(f"baseline, ρ at the nominal diameter: ≤ 0.002 in {int((nom.abs() <= 0.002).sum())} "
          f"of {len(nom)}, median {nom.median():+.4f}")
    print(f"(wall time {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
