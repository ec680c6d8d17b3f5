"""Benchmark of the disk detector on synthetic scans with exact truth (issue 3).

Usage::

    .venv/bin/python benchmarks/bench_detect.py            # 9 scans x 2 styles + one A4
    .venv/bin/python benchmarks/bench_detect.py --no-a4    # skip the full A4
    .venv/bin/python benchmarks/bench_detect.py --size 1000
    .venv/bin/python benchmarks/bench_detect.py --only-a4
    .venv/bin/python benchmarks/bench_detect.py --looks    # family of looks + the A4

The family of looks (issue 13 item 4): one scan per level of each nuisance
factor of :class:`imaging.synthetic.ScanStyle`, the others at the default
realism; per level recall, false detections, centre RMSE, radius bias, ρ
bias against the truth in the same region (at the detected radii, and at the
nominal one) and where the radii came from (``outline``: the rim fits, or the
touching pairs, :mod:`imaging.contact_outline`).

Scans: packing fractions 0.78, 0.82, 0.86 x diameters 4, 5, 6 mm at 600 dpi,
``--size`` px square (default 1500), rendered by :func:`imaging.synthetic.render_scan`
in two styles: ``default`` (the full realism: a flat dark chamfer ring
0.1-0.2 mm wide at every rim, brighter on the lamp side; specular patches,
dust, scratches, uneven lamp, blur, noise) and ``no-chamfer`` (the same
without the chamfer). Only disks
not cut by the border count. Reported per scan:

- recall: found / truth; false: detections (not flagged ``edge``) matching no
  truth disk, per truth disk;
- first-pass RMSE (the Hough circles, the baseline) next to the refined RMSE,
  and their ratio; the refined RMSE with the scan's common offset removed and
  that offset (the chamfer ring, brighter on the lamp side, shifts every
  disk the same way, which no image-only detector can tell from a shifted
  scanner);
- radius bias and spread; detection time.

Then one full A4 (4960 x 7016 px, 4 mm, ρ = 0.82): ``detect`` end to end in a
fresh interpreter (start, read PNG, detect, region, ρ, write CSV/JSON/overlay),
and ``measure_scan`` alone (read + detect + ρ) in another; wall time, CPU time
and peak resident memory (the child's VmHWM; tracemalloc does not see
OpenCV's allocations). Baseline in the same run: the Hough first pass alone.

Also HOUGH_GRADIENT against HOUGH_GRADIENT_ALT on the ρ = 0.86, 4 mm scan (the
numbers behind the choice documented in :mod:`imaging.detect`).

Targets (issue 3): recall ≥ 99.9 %, false ≤ 0.1 %, centre RMSE ≤ 0.05 px,
radius bias ≤ 0.1 px, A4 ≤ 4 s end to end, ≤ 1.5 GB.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from compare.regions import default_scan_region, scan_packing_fraction
from imaging.dense_packing import dense_packing
from imaging.detect import detect_disks
from imaging.stretch import stretch_u8
from imaging.synthetic import ScanStyle, render_scan
from imaging.truth_match import score_detection

DPI = 600.0
PX_PER_MM = DPI / 25.4
STYLES = {"default": ScanStyle(), "no-chamfer": ScanStyle(rim_depth=(0.0, 0.0))}


def scan(size_px, d, phi, seed, style, shape=None):
    rows, cols = shape or (size_px, size_px)
    m = d  # packing margin: disks cut by the border
    pk = dense_packing(cols / PX_PER_MM + 2 * m, rows / PX_PER_MM + 2 * m, d, phi, seed=seed)
    return render_scan(pk, (rows, cols), dpi=DPI, origin_mm=(m, m), seed=seed + 1, style=style)


def score(det: pd.DataFrame, truth: pd.DataFrame, r_exp: float) -> dict:
    """Figures of one detection against its truth (matches closer than 0.3 r)."""
    sc = score_detection(det, truth, 0.3 * r_exp)
    out = {
        "n": sc["n"],
        "recall": sc["recall"],
        "false": sc["false"] / max(sc["n"], 1),
        "rmse": sc["rmse"],
        "rmse_dm": sc["rmse_demeaned"],
        "offset": sc["offset"],
        "rbias": float(sc["dr"].mean()),
        "rsd": float(sc["dr"].std()),
    }
    if "dx0" in sc:
        out["rmse0"] = float(np.sqrt(np.mean(sc["dx0"] ** 2 + sc["dy0"] ** 2)))
    return out


def hough_variant(img, r, method, min_dist_d):
    """Recall / RMSE / time of one cv2.HoughCircles variant on the whole image (baseline)."""
    scale = 24.0 / r
    sub = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    sub = cv2.GaussianBlur(stretch_u8(sub), (0, 0), 1.5)
    r_h = r * scale
    t = time.perf_counter()
    if method == cv2.HOUGH_GRADIENT:
        c = cv2.HoughCircles(
            sub,
            method,
            dp=1,
            minDist=min_dist_d * 2 * r_h,
            param1=60,
            param2=0.15 * 2 * np.pi * int(0.8 * r_h),
            minRadius=int(0.8 * r_h),
            maxRadius=int(np.ceil(1.2 * r_h)),
        )
    else:
        c = cv2.HoughCircles(
            sub,
            method,
            dp=1.5,
            minDist=min_dist_d * 2 * r_h,
            param1=300,
            param2=0.8,
            minRadius=int(0.8 * r_h),
            maxRadius=int(np.ceil(1.2 * r_h)),
        )
    dt = time.perf_counter() - t
    c = np.zeros((0, 3)) if c is None else c[0, :, :3] / scale
    return c, dt


def bench_grid(size, seed):
    rows = []
    for style_name, style in STYLES.items():
        for phi in (0.78, 0.82, 0.86):
            for d in (4.0, 5.0, 6.0):
                img, truth = scan(size, d, phi, seed, style)
                r_exp = 0.5 * d * PX_PER_MM
                detect_disks(img[:300, :300], DPI, d)  # warm-up (Numba cache load)
                t = time.perf_counter()
                det = detect_disks(img, DPI, d, first_pass=True)
                dt = time.perf_counter() - t
                rows.append(
                    {
                        "style": style_name,
                        "phi": phi,
                        "d_mm": d,
                        **score(det, truth, r_exp),
                        "time_s": dt,
                    }
                )
    return pd.DataFrame(rows)


def _looks():
    """(factor, level, ScanStyle, detect_disks options) of the family of looks (issue 13
    item 4), one factor at a time.

    Every other parameter keeps the default realism of :class:`ScanStyle`;
    the detector runs with its defaults except where a level says what a user
    would tell it (the tone curve: ``gamma``).
    """
    base = ScanStyle()
    mm = 1.0 / PX_PER_MM
    out = [("default", "-", base)]
    for p in ("flat", "ramp", "bright", "none"):
        out.append(("rim profile", p, replace(base, rim_profile=p)))
    for prof in ("flat", "ramp", "bright"):
        for w in (0.05, 0.1, 0.15, 0.2, 0.3):
            out.append((f"rim width {prof}", f"{w} mm",
                        replace(base, rim_profile=prof, rim_width_mm=(w, w))))
    for t in ("rings", "brushed", "plain"):
        out.append(("texture", t, replace(base, texture_kind=t, texture=0.06)))
    for sd in (0.0, 0.12, 0.23):  # ±40 % uniform has sd 0.23
        out.append(("reflectivity sd", f"{sd}", replace(base, face_sd=sd)))
    for a in ((0.0, 0.0), (0.1, 0.45), (0.5, 1.0)):
        out.append(("specular", f"{a[0]}-{a[1]}", replace(base, specular=a)))
    for n in (0, 2, 10):
        out.append(("scratches", f"{n}", replace(base, scratches=n)))
    for n in (0.0, 2.0, 10.0):
        out.append(("dust /cm2", f"{n:g}", replace(base, dust_per_cm2=n)))
    for v in (0.0, 0.15, 0.3):
        out.append(("lamp falloff", f"±{v:.0%}", replace(base, vignetting=2 * v, scan_drift=v)))
    for s in (0.5, 1.0, 1.5, 2.0, 3.0):
        out.append(("blur sigma px", f"{s}", replace(base, blur_mm=s * mm)))
    for n in (1.5, 4.0, 8.0, 12.0):
        out.append(("noise grey", f"{n:g}", replace(base, read_noise=n)))
    for q in (95, 60, 30):
        out.append(("jpeg quality", f"{q}", replace(base, jpeg_quality=q)))
    for bits in (8, 16):
        out.append(("bit depth", f"{bits}", replace(base, bit_depth=bits)))
    for pol in ("bright", "dark"):
        out.append(("polarity", pol, replace(base, polarity=pol)))
    out = [(f, lv, st, {}) for f, lv, st in out]
    for prof in ("flat", "none"):
        enc = replace(base, rim_profile=prof, gamma=2.2)
        out.append((f"gamma 2.2, {prof}", "read as linear", enc, {}))
        out.append((f"gamma 2.2, {prof}", "--gamma 2.2", enc, {"gamma": 2.2}))
    return out


def bench_looks(size, seed, d=4.0, phi=0.82):
    """Per factor level: recall, false, centre RMSE, radius bias and ρ bias vs the truth.

    ρ bias: ρ of the detected disks (at their radii, and at the nominal one)
    minus ρ of the truth, both in the same region: the default rectangle of
    the truth's disks (spec §5).
    """
    rows = []
    r_exp = 0.5 * d * PX_PER_MM
    for factor, level, style, options in _looks():
        img, truth = scan(size, d, phi, seed, style)
        t = time.perf_counter()
        try:
            det = detect_disks(img, DPI, d, **options)
        except ValueError as e:
            rows.append({"factor": factor, "level": level, "error": str(e)[:60]})
            continue
        dt = time.perf_counter() - t
        sc = score(det, truth, r_exp)
        reg = default_scan_region(truth, img.shape, 2 * r_exp)
        rho_true = scan_packing_fraction(truth, reg)
        rows.append(
            {
                "factor": factor,
                "level": level,
                **sc,
                "rho_bias": scan_packing_fraction(det, reg) - rho_true,
                "rho_nom_bias": scan_packing_fraction(det.assign(r_px=r_exp), reg) - rho_true,
                # where the radii came from: the rim fits, or the touching pairs
                "outline": det.attrs["params"]["outline_source"],
                "time_s": dt,
            }
        )
    return pd.DataFrame(rows)


def print_looks(looks):
    fmt = {
        "recall": "{:.4f}".format,
        "false": "{:.4f}".format,
        "rmse": "{:.3f}".format,
        "rbias": "{:+.3f}".format,
        "rho_bias": "{:+.4f}".format,
        "rho_nom_bias": "{:+.4f}".format,
        "time_s": "{:.2f}".format,
    }
    cols = ["factor", "level", "n", "recall", "false", "rmse", "rbias", "rho_bias",
            "rho_nom_bias", "outline", "time_s"]
    cols = [c for c in [*cols, "error"] if c in looks.columns]
    print("\nThe family of looks, one factor at a time (4 mm, ρ = 0.82, 600 dpi; px):")
    print("goals: recall ≥ 0.999, false ≤ 0.001, |ρ bias| ≤ 0.002, RMSE ≤ 0.05 px where "
          "blur σ ≤ 1.5 px and noise ≤ 8\n")
    print(looks[cols].to_string(index=False, formatters=fmt, na_rep="-"))
    ok = looks.dropna(subset=["recall"])
    bad = ok[(ok.recall < 0.999) | (ok["false"] > 0.001) | (ok.rho_bias.abs() > 0.002)]
    print(f"\nlevels missing a recall/false/ρ goal: {len(bad)} of {len(looks)}"
          + ("" if bad.empty else ": " + ", ".join(f"{f} {lv}" for f, lv in
                                                   zip(bad.factor, bad.level, strict=True))))


def bench_alt(size, seed):
    img, truth = scan(size, 4.0, 0.86, seed, STYLES["default"])
    r = 2.0 * PX_PER_MM
    full = truth[~truth.cut][["x_px", "y_px"]].to_numpy()
    rows = []
    for name, method, md in (
        ("HOUGH_GRADIENT  minDist 0.6 d", cv2.HOUGH_GRADIENT, 0.6),
        ("HOUGH_GRADIENT  minDist 0.85 d", cv2.HOUGH_GRADIENT, 0.85),
        ("HOUGH_GRADIENT_ALT minDist 0.85 d", cv2.HOUGH_GRADIENT_ALT, 0.85),
        ("HOUGH_GRADIENT_ALT minDist 0.6 d", cv2.HOUGH_GRADIENT_ALT, 0.6),
    ):
        c, dt = hough_variant(img, r, method, md)
        if len(c):
            dist, _ = cKDTree(c[:, :2]).query(full)
        else:
            dist = np.full(len(full), np.inf)
        hit = dist < 0.3 * r
        rmse = float(np.sqrt(np.mean(dist[hit] ** 2))) if hit.any() else float("nan")
        rows.append({"first pass": name, "recall": hit.mean(), "rmse_px": rmse, "time_s": dt})
    return pd.DataFrame(rows)


# Children report their own peak memory as VmHWM (/proc/self/status): ru_maxrss
# would include the RSS of this (large) parent at fork time, which Linux carries
# over exec. CPU time (user + system, all threads) is printed next to the wall
# time because the 2 shared cores make wall times noisy.
_PEAK = r"""
def _peak():
    import resource
    hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0]
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return {"peak_mb": int(hwm.split()[1]) / 1024, "cpu_s": ru.ru_utime + ru.ru_stime}
"""

_CLI_CHILD = (
    _PEAK
    + r"""
import json, sys, time
t0 = time.perf_counter()
from imaging.cli import main
rc = main(sys.argv[1:])
print(json.dumps({"rc": rc, "in_process_s": time.perf_counter() - t0, **_peak()}))
"""
)

_MEASURE_CHILD = (
    _PEAK
    + r"""
import json, sys, time
t0 = time.perf_counter()
from imaging.measure import measure_scan
t1 = time.perf_counter()
disks, info = measure_scan(sys.argv[1], dpi=600, diameter_mm=4.0)
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "read_detect_rho_s": t2 - t1, "total_s": t2 - t0,
                  "n": len(disks), "rho": info["packing_fraction"], **_peak()}))
"""
)

_HOUGH_CHILD = (
    _PEAK
    + r"""
import json, sys, time
import cv2
from imaging.detect import _hough_tiled
img = cv2.imread(sys.argv[1], cv2.IMREAD_UNCHANGED)
t = time.perf_counter()
c, _, _ = _hough_tiled(img, 2.0 * 600 / 25.4, 2.0 * 600 / 25.4, 2048)
print(json.dumps({"hough_s": time.perf_counter() - t, **_peak()}))
"""
)


def _child(code, *args):
    t = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", code, *map(str, args)], check=True, capture_output=True, text=True
    )
    out = json.loads(res.stdout.strip().splitlines()[-1])
    out["wall_s"] = time.perf_counter() - t
    return out


def bench_a4(seed, tmp):
    img, truth = scan(None, 4.0, 0.82, seed, STYLES["default"], shape=(7016, 4960))
    path = Path(tmp) / "a4.png"
    cv2.imwrite(str(path), img)
    del img
    # the detect command end to end, as a user runs it (interpreter start included)
    cli = _child(_CLI_CHILD, path, "--diameter-mm", "4", "--out", Path(tmp) / "out")
    det = pd.read_csv(Path(tmp) / "out" / "a4.disks.csv")
    acc = score(det, truth, 2.0 * PX_PER_MM)
    meas = _child(_MEASURE_CHILD, path)  # read + detect + ρ, no output files
    hough = _child(_HOUGH_CHILD, path)  # baseline: the Hough first pass alone
    return cli, meas, hough, acc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Benchmark imaging.detect on synthetic scans.")
    ap.add_argument("--size", type=int, default=1500, help="side of the grid scans (px)")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--no-a4", action="store_true", help="skip the full A4 measurement")
    ap.add_argument("--only-a4", action="store_true", help="only the full A4 measurement")
    ap.add_argument("--looks", action="store_true",
                    help="only the family of looks (one factor at a time) and the A4")
    args = ap.parse_args(argv)
    pd.set_option("display.width", 200)

    t0 = time.perf_counter()
    if not args.only_a4:
        print_looks(bench_looks(args.size, args.seed))
    if not args.only_a4 and not args.looks:
        grid = bench_grid(args.size, args.seed)
        fmt = {"recall": "{:.4f}".format, "false": "{:.4f}".format}
        for c in ("rmse0", "rmse", "rmse_dm", "offset", "rbias", "rsd"):
            fmt[c] = "{:+.3f}".format if c == "rbias" else "{:.3f}".format
        fmt["time_s"] = "{:.2f}".format
        grid["ratio"] = grid["rmse0"] / grid["rmse"]
        fmt["ratio"] = "{:.0f}x".format
        cols = [
            "style",
            "phi",
            "d_mm",
            "n",
            "recall",
            "false",
            "rmse0",
            "rmse",
            "ratio",
            "rmse_dm",
            "offset",
            "rbias",
            "rsd",
            "time_s",
        ]
        print(
            f"\nDetection on {args.size} x {args.size} px synthetic scans at 600 dpi "
            "(disks not cut by the border; px)"
        )
        print(
            "rmse0 = Hough first pass (baseline), rmse = refined, ratio = rmse0 / rmse, "
            "rmse_dm = refined with the scan's common offset removed\n"
        )
        print(grid[cols].to_string(index=False, formatters=fmt))
        for style in STYLES:
            g = grid[grid["style"] == style]
            n = g["n"].sum()
            print(
                f"\n{style:>10}: {n} disks, recall {np.average(g.recall, weights=g.n):.5f}, "
                f"false {np.average(g.false, weights=g.n):.5f}, "
                f"RMSE {np.sqrt(np.average(g.rmse**2, weights=g.n)):.3f} px "
                f"(offset-removed {np.sqrt(np.average(g.rmse_dm**2, weights=g.n)):.3f}), "
                f"first pass {np.sqrt(np.average(g.rmse0**2, weights=g.n)):.2f} px, "
                f"radius bias {np.average(g.rbias, weights=g.n):+.3f} px"
            )

        alt = bench_alt(args.size, args.seed)
        print("\nFirst-pass choice (ρ = 0.86, 4 mm, default style; Hough image at r ≈ 24 px):\n")
        print(
            alt.to_string(
                index=False,
                formatters={
                    "recall": "{:.4f}".format,
                    "rmse_px": "{:.2f}".format,
                    "time_s": "{:.3f}".format,
                },
            )
        )

    if not args.no_a4:
        with tempfile.TemporaryDirectory() as tmp:
            cli, meas, hough, acc = bench_a4(args.seed, tmp)
        print("\nFull A4, 4960 x 7016 px, 4 mm disks, ρ = 0.82 (each in a fresh interpreter):\n")
        print(
            f"  detect CLI end to end (start, read, detect, ρ, CSV+JSON+overlay): "
            f"{cli['wall_s']:.2f} s wall, {cli['cpu_s']:.2f} s CPU, peak {cli['peak_mb']:.0f} MB"
        )
        print(
            f"  measure_scan: import {meas['import_s']:.2f} s + read/detect/ρ "
            f"{meas['read_detect_rho_s']:.2f} s = {meas['total_s']:.2f} s wall, "
            f"{meas['cpu_s']:.2f} s CPU, peak {meas['peak_mb']:.0f} MB; "
            f"{meas['n']} disks, ρ = {meas['rho']:.4f}"
        )
        print(
            f"  baseline, Hough first pass alone: {hough['hough_s']:.2f} s "
            f"(read/detect/ρ = {meas['read_detect_rho_s'] / hough['hough_s']:.1f}x that)"
        )
        print(
            f"  accuracy: {acc['n']} disks, recall {acc['recall']:.5f}, "
            f"false {acc['false']:.5f}, RMSE {acc['rmse']:.3f} px "
            f"(offset-removed {acc['rmse_dm']:.3f}), radius bias {acc['rbias']:+.3f} px"
        )
    print(
        f"\n(benchmark wall time {time.perf_counter() - t0:.0f} s; load average "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
