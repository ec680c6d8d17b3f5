"""One scan end to end: detection, measuring region, ρ, output files (spec §5, §8)."""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from compare import config as ccfg
from compare.detection_table import detection_paths
from compare.fileio import atomic_path
from compare.provenance import DISTRIBUTION, package_version
from compare.regions import default_scan_region, scan_packing_fraction
from imaging import config
from imaging.detect import as_grey, detect_disks, file_dpi, read_scan
from imaging.overlay import draw_overlay

__all__ = ["measure_scan", "summary_line", "write_outputs"]


def measure_scan(
    image: np.ndarray | str | os.PathLike,
    dpi: float | None = None,
    diameter_mm: float | None = None,
    region_mm: Sequence[float] | None = None,
    *,
    source: str | os.PathLike | None = None,
    **detect_kwargs,
) -> tuple[pd.DataFrame, dict]:
    """Detect the disks of one scan and measure its packing fraction.

    Parameters
    ----------
    image : ndarray or path
        The scan, or a file to read with :func:`imaging.detect.read_scan`.
    dpi : float, optional
        Scan resolution (dots per inch). Default: the header of the scan's
        file (:func:`imaging.detect.file_dpi`), else
        :data:`imaging.config.DEFAULT_DPI`; ``info["dpi_source"]`` says which.
    diameter_mm : float, optional
        Disk diameter (mm); estimated when omitted.
    region_mm : (x0, x1, y0, y1), optional
        Measuring region in mm (image coordinates, mm = px · 25.4 / dpi).
        Default: derived from the detected disks, ≥ 3 d from walls, border and
        free surface (:func:`compare.regions.default_scan_region`).
    source : path, optional
        The file an ``image`` array was read from (for its dpi and the JSON);
        implied when ``image`` is a path.
    **detect_kwargs
        Passed to :func:`imaging.detect.detect_disks`.

    Returns
    -------
    disks : pandas.DataFrame
        Detection table (spec §8 columns).
    info : dict
        The JSON sidecar's content: dpi, image size, detector parameters,
        version, measuring region (mm and px) and ρ, counts, timing.

    Raises
    ------
    ValueError
        Bad input (see :func:`imaging.detect.detect_disks`), or a region
        outside the image.
    """
    t0 = time.perf_counter()
    if isinstance(image, (str, os.PathLike)):
        source, image = image, read_scan(image)
    source = None if source is None else os.fspath(source)
    dpi_source = "given"
    if dpi is None and source is not None and (dpi := file_dpi(source)) is not None:
        dpi_source = "file"
    if dpi is None:
        dpi, dpi_source = config.DEFAULT_DPI, "default"
    disks = detect_disks(image, dpi=dpi, diameter_mm=diameter_mm, **detect_kwargs)
    params = dict(disks.attrs["params"])
    rows, cols = image.shape[:2]
    px_per_mm = params["dpi"] / ccfg.MM_PER_INCH
    d_px = params["diameter_mm"] * px_per_mm
    if region_mm is None:
        region_px = default_scan_region(disks, (rows, cols), d_px)
        region_source = "default"
    else:
        x0, x1, y0, y1 = (float(v) for v in region_mm)
        w_mm, h_mm = (cols - 0.5) / px_per_mm, (rows - 0.5) / px_per_mm
        lo_mm = -0.5 / px_per_mm
        if not (x0 >= lo_mm and y0 >= lo_mm and x1 <= w_mm and y1 <= h_mm and x1 > x0 and y1 > y0):
            raise ValueError(
                f"region {tuple(region_mm)} mm does not lie inside the image "
                f"([{lo_mm:.3f}, {w_mm:.3f}] x [{lo_mm:.3f}, {h_mm:.3f}] mm)."
            )
        region_px = (x0 * px_per_mm, x1 * px_per_mm, y0 * px_per_mm, y1 * px_per_mm)
        region_source = "user"
    rho = rho_nominal = None
    n_in = 0
    if region_px is not None:
        rho = scan_packing_fraction(disks, region_px)
        if params["diameter_source"] == "given":
            # every disk at the nominal diameter: free of the detected radii's
            # bias (a darker chamfer shrinks the visible face, see imaging.detect)
            rho_nominal = scan_packing_fraction(disks.assign(r_px=0.5 * d_px), region_px)
        x0, x1, y0, y1 = region_px
        n_in = int(
            (
                (disks.x_px >= x0) & (disks.x_px <= x1) & (disks.y_px >= y0) & (disks.y_px <= y1)
            ).sum()
        )
    info = {
        "scan": source,
        "package": DISTRIBUTION,
        "version": package_version(),
        "dpi": params["dpi"],
        "dpi_source": dpi_source,
        "mm_per_px": 1.0 / px_per_mm,
        "image": {
            "width_px": int(cols),
            "height_px": int(rows),
            "dtype": str(np.asarray(image).dtype),
            "channels": 1 if np.asarray(image).ndim == 2 else int(np.asarray(image).shape[2]),
        },
        "diameter_mm": params["diameter_mm"],
        "diameter_source": params["diameter_source"],
        "detector": {**params, "config": _config_snapshot()},
        "region": None
        if region_px is None
        else {
            "unit": "mm",
            "source": region_source,
            "rule": "spec §5: ≥ 3 d from walls, image border and free surface"
            if region_source == "default"
            else "given by the user",
            "x0_mm": region_px[0] / px_per_mm,
            "x1_mm": region_px[1] / px_per_mm,
            "y0_mm": region_px[2] / px_per_mm,
            "y1_mm": region_px[3] / px_per_mm,
            "px": [float(v) for v in region_px],
        },
        "packing_fraction": rho,
        "packing_fraction_nominal_diameter": rho_nominal,
        "counts": {
            "disks": len(disks),
            "edge": int(disks["edge"].sum()),
            "in_region": n_in,
            "rejected_candidates": int(disks.attrs.get("rejected", 0)),
        },
        "median_score": float(disks["score"].median()) if len(disks) else None,
        "elapsed_s": None,
    }
    info["elapsed_s"] = round(time.perf_counter() - t0, 3)
    return disks, info


def write_outputs(
    out_dir: str | os.PathLike, stem: str, image: np.ndarray, disks: pd.DataFrame, info: dict
) -> dict[str, Path]:
    """Write ``<stem>.disks.csv``, ``<stem>.json`` and ``<stem>.overlay.png`` into ``out_dir``.

    All three are first written to temporary files; only when every one has
    been written are they renamed into place (``compare.fileio.atomic_path``),
    so a failure leaves neither partial files nor a partial set.

    Returns
    -------
    dict
        ``{"csv": path, "json": path, "overlay": path}``.
    """
    paths = detection_paths(out_dir, stem)
    caption = _caption(disks, info)
    region = None if info["region"] is None else info["region"]["px"]
    overlay = draw_overlay(as_grey(image), disks, region, caption)
    with contextlib.ExitStack() as stack:
        tmp = {k: stack.enter_context(atomic_path(p)) for k, p in paths.items()}
        disks.to_csv(tmp["csv"], index=False, float_format="%.4f")
        tmp["json"].write_text(
            json.dumps(info, indent=2, default=_json_default) + "\n", encoding="utf-8"
        )
        if not cv2.imwrite(str(tmp["overlay"]), overlay):
            raise OSError(f"could not write the overlay {paths['overlay']}.")
    return paths


def summary_line(name: str, info: dict) -> str:
    """One line per scan: disks found, cut disks, ρ in the measuring region."""
    c = info["counts"]
    rho = info["packing_fraction"]
    if rho is None:
        rho_txt = "ρ n/a (scan smaller than the 3 d margins)"
    else:
        r = info["region"]
        nominal = info.get("packing_fraction_nominal_diameter")
        rho_txt = (
            f"ρ = {rho:.4f}"
            + ("" if nominal is None else f" ({nominal:.4f} at the nominal d)")
            + f" in [{r['x0_mm']:.1f}, {r['x1_mm']:.1f}] x "
            f"[{r['y0_mm']:.1f}, {r['y1_mm']:.1f}] mm ({c['in_region']} disks)"
        )
    return (
        f"{name}: {c['disks']} disks ({c['edge']} at the border), d = {info['diameter_mm']:.3f} mm "
        f"({info['diameter_source']}), {rho_txt}, {info['elapsed_s']:.1f} s"
    )


def _caption(disks: pd.DataFrame, info: dict) -> str:
    rho = info["packing_fraction"]
    rho_txt = "n/a" if rho is None else f"{rho:.4f}"
    return (
        f"{len(disks)} disks (green), {int(disks['edge'].sum())} at the border (orange)\n"
        f"measuring region (cyan): rho = {rho_txt}; d = {info['diameter_mm']:.3f} mm"
    )


#: The shared constants that decide a scan's measuring region (spec §5),
#: recorded in every sidecar beside the detector's own.
_REGION_CONSTANTS = ("MM_PER_INCH", "REGION_MARGIN_D", "REGION_STRIP_D", "REGION_BORDER_SLACK_D")


def _config_snapshot() -> dict:
    snap = {
        k: getattr(config, k) for k in dir(config) if k.isupper() and not k.startswith("SYNTH_")
    }
    snap.update({k: getattr(ccfg, k) for k in _REGION_CONSTANTS})
    return dict(sorted(snap.items()))


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.bool_,)):
        return bool(o)
    if isinstance(o, tuple):
        return list(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
