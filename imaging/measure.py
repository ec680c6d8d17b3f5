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
from scipy.spatial import cKDTree

from compare import config as ccfg
from compare.detection_table import detection_paths
from compare.fileio import atomic_path
from compare.provenance import DISTRIBUTION, package_version
from compare.regions import (
    PolygonRegion,
    default_scan_region,
    scan_packing_fraction,
    scan_polygon_packing_fraction,
)
from imaging import config
from imaging.detect import detect_disks
from imaging.overlay import draw_overlay
from imaging.region_extent import choose_default_region, points_in_polygon
from imaging.scale_check import check_scale as check_image_scale
from imaging.scanfile import as_grey, camera_tag_dpi, file_dpi, read_scan

__all__ = ["measure_scan", "summary_line", "write_outputs"]


def measure_scan(
    image: np.ndarray | str | os.PathLike,
    dpi: float | None = None,
    diameter_mm=None,
    region_mm: Sequence[float] | None = None,
    *,
    diameter_px=None,
    source: str | os.PathLike | None = None,
    check_scale: bool = True,
    **detect_kwargs,
) -> tuple[pd.DataFrame, dict]:
    """Detect the disks of one scan or photo and measure its packing fraction.

    Parameters
    ----------
    image : ndarray or path
        The scan, or a file to read with :func:`imaging.detect.read_scan`.
    dpi : float, optional
        Scan resolution (dots per inch). Default: the header of the scan's
        file (:func:`imaging.detect.file_dpi`; a camera photo's tag is no
        scale), else :data:`imaging.config.DEFAULT_DPI`, except when the size
        is given in px: then the image has no scale (``dpi`` null, mm columns
        empty). ``info["dpi_source"]`` says which (given/file/default/none).
    diameter_mm : float, sequence or str, optional
        Disk diameter (mm): one size, size classes (``"4,6"``) or a range
        (``"3.5-6.5"``); estimated when neither it nor ``diameter_px`` is given.
    region_mm : (x0, x1, y0, y1) or compare.regions.PolygonRegion, optional
        Measuring region: a rectangle in mm (image coordinates, mm = px ·
        25.4 / dpi), or a polygon in mm or px (:func:`compare.regions.
        read_polygon_csv`; ρ from the exact disk-polygon areas). Default:
        derived from the detected disks, ≥ 3 d from walls, border and free
        surface (:func:`compare.regions.default_scan_region`), or, when that
        rectangle does not lie inside the packing (a hopper, a tilted box, a
        black frame), the region the disks fill shrunk by 3 d, a polygon
        (:mod:`imaging.region_extent`).
    diameter_px : float, sequence or str, optional
        The disk size in px (same forms as ``diameter_mm``).
    source : path, optional
        The file an ``image`` array was read from (for its dpi and the JSON);
        implied when ``image`` is a path.
    check_scale : bool, optional
        Refuse a detection that contradicts the image's own scale
        (:func:`imaging.scale_check.check_scale`), default True.
    **detect_kwargs
        Passed to :func:`imaging.detect.detect_disks`.

    Returns
    -------
    disks : pandas.DataFrame
        Detection table (spec §8 columns).
    info : dict
        The JSON sidecar's content: dpi, image size, detector parameters,
        version, measuring region (mm and px) and ρ, counts, doubtful disks
        and uncovered holes, warnings, timing.

    Raises
    ------
    ValueError
        Bad input (see :func:`imaging.detect.detect_disks`), a region outside
        the image or in mm without a scale, no disk found, or a scale the
        image contradicts.
    """
    t0 = time.perf_counter()
    if isinstance(image, (str, os.PathLike)):
        source, image = image, read_scan(image)
    source = None if source is None else os.fspath(source)
    dpi_source = "given"
    ignored_tag = None
    if dpi is None and source is not None:
        if (dpi := file_dpi(source)) is not None:
            dpi_source = "file"
        else:
            ignored_tag = camera_tag_dpi(source)
    if dpi is None:
        if diameter_px is not None:
            dpi_source = "none"
        elif ignored_tag is not None:
            raise ValueError(
                f"{source} is a camera photo: its {ignored_tag:g} dpi tag is no physical scale; "
                "give the disk size in px (--diameter-px) or the scale (--dpi)."
            )
        else:
            dpi, dpi_source = config.DEFAULT_DPI, "default"
    disks = detect_disks(
        image, dpi=dpi, diameter_mm=diameter_mm, diameter_px=diameter_px, **detect_kwargs
    )
    params = dict(disks.attrs["params"])
    if check_scale:
        check_image_scale(as_grey(image), disks, params)
    rows, cols = image.shape[:2]
    scaled = params["dpi"] is not None
    px_per_mm = params["dpi"] / ccfg.MM_PER_INCH if scaled else None
    d_px = params["diameter_px"]
    polygon_px = None  # vertices (M, 2) when the region is a polygon
    if region_mm is None:
        rect = default_scan_region(disks, (rows, cols), d_px)
        kind, reg = choose_default_region(disks, (rows, cols), d_px, rect)
        region_px = reg if kind == "rectangle" else None
        if kind == "polygon":
            polygon_px = reg
        region_source = "default" if kind != "polygon" else "default (packing extent)"
    elif isinstance(region_mm, PolygonRegion):
        if region_mm.unit == "mm" and not scaled:
            raise ValueError(
                f"{region_mm.source}: a polygon in mm needs a scale; give --dpi, or its "
                "vertices in px (columns x_px, y_px)."
            )
        polygon_px = region_mm.vertices * (px_per_mm if region_mm.unit == "mm" else 1.0)
        lo, w, h = -0.5, cols - 0.5, rows - 0.5
        if not (
            polygon_px[:, 0].min() >= lo - 1e-9 and polygon_px[:, 0].max() <= w + 1e-9
            and polygon_px[:, 1].min() >= lo - 1e-9 and polygon_px[:, 1].max() <= h + 1e-9
        ):
            raise ValueError(
                f"{region_mm.source}: the polygon does not lie inside the image "
                f"([{lo}, {w}] x [{lo}, {h}] px)."
            )
        region_px = None
        region_source = "user"
    else:
        if not scaled:
            raise ValueError(
                "a region in mm needs a scale; give --dpi (the image has none: its size was "
                "given in px)."
            )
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
    warnings: list[str] = []
    if region_px is not None or polygon_px is not None:

        def rho_of(table):
            if polygon_px is not None:
                return scan_polygon_packing_fraction(table, polygon_px)
            return scan_packing_fraction(table, region_px)

        rho = rho_of(disks)
        nominal_r = _nominal_radii(disks, params)
        if params["diameter_source"] == "given" and nominal_r is not None:
            # every disk at its nominal diameter: free of the detected radii's
            # bias (a darker chamfer shrinks the visible face, see imaging.detect)
            rho_nominal = rho_of(disks.assign(r_px=nominal_r))
            if abs(rho - rho_nominal) > config.RHO_NOMINAL_WARNING:
                warnings.append(
                    f"ρ at the detected diameters ({rho:.4f}) and at the nominal ones "
                    f"({rho_nominal:.4f}) differ by {abs(rho - rho_nominal):.4f} > "
                    f"{config.RHO_NOMINAL_WARNING}: check the diameter and the overlay."
                )
            if rho_nominal > ccfg.HEX_CLOSE_PACKING:
                warnings.append(
                    f"ρ at the nominal diameters ({rho_nominal:.4f}) exceeds hexagonal close "
                    f"packing π/(2√3) = {ccfg.HEX_CLOSE_PACKING:.4f}, which no packing of equal "
                    "disks exceeds: the given diameter is too large for these disks."
                )
        xy = disks[["x_px", "y_px"]].to_numpy(float)
        if polygon_px is not None:
            n_in = int(points_in_polygon(xy, polygon_px).sum()) if len(xy) else 0
            region_px = (
                float(polygon_px[:, 0].min()), float(polygon_px[:, 0].max()),
                float(polygon_px[:, 1].min()), float(polygon_px[:, 1].max()),
            )
        else:
            x0, x1, y0, y1 = region_px
            n_in = int(
                ((xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)).sum()
            )
        if n_in < ccfg.MIN_REGION_DISKS:
            rho = rho_nominal = None
            warnings = [w for w in warnings if not w.startswith("ρ ")]
            warnings.append(
                f"the measuring region holds only {n_in} disk centre(s), fewer than "
                f"{ccfg.MIN_REGION_DISKS}: its ρ would be decided by where its edges cut the "
                "disks, so none is reported; give a larger --region, or an image of more disks."
            )
        shift = _contact_shift(params)
        if rho is not None and shift:
            # the contacts overruled the rim fits: say by how much, in ρ
            rho_rim = rho_of(disks.assign(r_px=disks["r_px"] - shift))
            if abs(rho - rho_rim) > config.RHO_NOMINAL_WARNING:
                warnings.append(
                    f"ρ from the touching pairs ({rho:.4f}, the radii reported) and from the "
                    f"rim fits' median outline ({rho_rim:.4f}) differ by "
                    f"{abs(rho - rho_rim):.4f} > "
                    f"{config.RHO_NOMINAL_WARNING}: the pairs put the outline {shift:+.2f} px "
                    "from where the rim profiles put it; if these disks do not touch, use "
                    "--outline rim."
                )
    n_overlap = _overlapping_pairs(disks)
    if n_overlap:
        warnings.append(
            f"{n_overlap} pair(s) of detected disks overlap by more than "
            f"{100 * config.OVERLAP_WARNING_D:.0f} % of a diameter, which hard disks cannot: "
            "check them on the overlay (wrong sizes, or deformable particles)."
        )
    mm = (lambda v: v / px_per_mm) if scaled else (lambda v: None)
    doubtful = [
        {"row": int(i), "x_px": float(disks.x_px[i]), "y_px": float(disks.y_px[i]),
         "r_px": float(disks.r_px[i]), "score": float(disks.score[i])}
        for i in disks.attrs.get("doubtful", [])
    ]
    holes = [
        {"x_px": float(x), "y_px": float(y), "r_px": float(r)}
        for x, y, r in disks.attrs.get("holes", [])
    ]
    if doubtful or holes:
        warnings.append(
            f"{len(doubtful)} low-score disks and {len(holes)} uncovered disk-sized holes: "
            "check them on the overlay (red)."
        )
    info = {
        "scan": source,
        "package": DISTRIBUTION,
        "version": package_version(),
        "dpi": params["dpi"],
        "dpi_source": dpi_source,
        "dpi_tag_ignored": ignored_tag,
        "mm_per_px": None if not scaled else 1.0 / px_per_mm,
        "image": {
            "width_px": int(cols),
            "height_px": int(rows),
            "dtype": str(np.asarray(image).dtype),
            "channels": 1 if np.asarray(image).ndim == 2 else int(np.asarray(image).shape[2]),
        },
        "diameter_mm": params["diameter_mm"],
        "diameter_px": params["diameter_px"],
        "diameter_source": params["diameter_source"],
        "sizes": {
            "kind": params["size_kind"],
            "unit": params["size_unit"],
            "values": list(params["sizes"]),
            "px": list(params["sizes_px"]),
        },
        "detector": {**params, "config": _config_snapshot()},
        "region": None
        if region_px is None
        else {
            "unit": "mm" if scaled else "px",
            "source": region_source,
            "rule": {
                "default": "spec §5: ≥ 3 d from walls, image border and free surface",
                "default (packing extent)": "spec §5: ≥ 3 d inside the region the disks fill "
                "and the image border (imaging/region_extent.py)",
            }.get(region_source, "given by the user"),
            "shape": "rectangle" if polygon_px is None else "polygon",
            "x0_mm": mm(region_px[0]),
            "x1_mm": mm(region_px[1]),
            "y0_mm": mm(region_px[2]),
            "y1_mm": mm(region_px[3]),
            "px": [float(v) for v in region_px],
            **(
                {}
                if polygon_px is None
                else {
                    "vertices_px": polygon_px.tolist(),
                    "vertices_mm": None if not scaled else (polygon_px / px_per_mm).tolist(),
                }
            ),
        },
        "packing_fraction": rho,
        "packing_fraction_nominal_diameter": rho_nominal,
        "counts": {
            "disks": len(disks),
            "edge": int(disks["edge"].sum()),
            "in_region": n_in,
            "rejected_candidates": int(disks.attrs.get("rejected", 0)),
            "doubtful": len(doubtful),
            "holes": len(holes),
        },
        "doubtful": doubtful,
        "holes": holes,
        "warnings": warnings,
        "median_score": float(disks["score"].median()) if len(disks) else None,
        "elapsed_s": None,
    }
    info["elapsed_s"] = round(time.perf_counter() - t0, 3)
    return disks, info


def _overlapping_pairs(disks: pd.DataFrame) -> int:
    """Pairs of detected disks overlapping by more than OVERLAP_WARNING_D x the smaller d."""
    if len(disks) < 2:
        return 0
    xy = disks[["x_px", "y_px"]].to_numpy(float)
    r = disks["r_px"].to_numpy(float)
    pairs = cKDTree(xy).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if len(pairs) == 0:
        return 0
    i, j = pairs[:, 0], pairs[:, 1]
    gap = np.hypot(*(xy[i] - xy[j]).T) - (r[i] + r[j])
    return int(np.sum(gap < -config.OVERLAP_WARNING_D * 2.0 * np.minimum(r[i], r[j])))


def _contact_shift(params: dict) -> float:
    """How far (px) the contacts moved the radii from the rim fits' median outline (0: not)."""
    if params.get("outline_source") != "contacts" or params.get("rim_fit_offset_px") is None:
        return 0.0
    return float(params["contact_offset_px"] - params["rim_fit_offset_px"])


def _nominal_radii(disks: pd.DataFrame, params: dict) -> np.ndarray | None:
    """Each disk's nominal radius (px): its size class's; None for a range (no nominal size)."""
    if params["size_kind"] == "range":
        return None
    classes = 0.5 * np.asarray(params["sizes_px"], dtype=float)
    return classes[disks["size_class"].to_numpy(int)]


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
    region = None
    if info["region"] is not None:
        region = info["region"].get("vertices_px") or info["region"]["px"]
    doubtful = [(d["x_px"], d["y_px"], d["r_px"]) for d in info.get("doubtful", [])]
    doubtful += [(h["x_px"], h["y_px"], h["r_px"]) for h in info.get("holes", [])]
    overlay = draw_overlay(as_grey(image), disks, region, caption, doubtful=doubtful)
    with contextlib.ExitStack() as stack:
        # the JSON entered first is renamed last: its presence marks a complete set
        order = ("json", *(k for k in paths if k != "json"))
        tmp = {k: stack.enter_context(atomic_path(paths[k])) for k in order}
        disks.to_csv(tmp["csv"], index=False, float_format="%.4f")
        tmp["json"].write_text(
            json.dumps(info, indent=2, default=_json_default) + "\n", encoding="utf-8"
        )
        # encoded in memory and written by Python, so a full disk is an OSError that
        # names the file and its reason (cv2.imwrite only returns False)
        ok, png = cv2.imencode(".png", overlay)
        if not ok:
            raise OSError(f"could not encode the overlay {paths['overlay']} as PNG.")
        tmp["overlay"].write_bytes(png.tobytes())
    return paths


def summary_line(name: str, info: dict) -> str:
    """One line per scan: disks found, cut disks, ρ in the measuring region."""
    c = info["counts"]
    rho = info["packing_fraction"]
    if rho is None and info["region"] is None:
        rho_txt = "ρ n/a (scan smaller than the 3 d margins)"
    elif rho is None:
        rho_txt = (f"ρ n/a (only {c['in_region']} disks in the measuring region, fewer than "
                   f"{ccfg.MIN_REGION_DISKS})")
    else:
        r = info["region"]
        nominal = info.get("packing_fraction_nominal_diameter")
        if r["x0_mm"] is None:
            x0, x1, y0, y1 = r["px"]
            where, unit = f"[{x0:.0f}, {x1:.0f}] x [{y0:.0f}, {y1:.0f}]", "px"
        else:
            where = f"[{r['x0_mm']:.1f}, {r['x1_mm']:.1f}] x [{r['y0_mm']:.1f}, {r['y1_mm']:.1f}]"
            unit = "mm"
        rho_txt = (
            f"ρ = {rho:.4f}"
            + ("" if nominal is None else f" ({nominal:.4f} at the nominal d)")
            + f" in {where} {unit} ({c['in_region']} disks)"
        )
    extra = ""
    if c.get("doubtful") or c.get("holes"):
        extra = f", {c['doubtful']} doubtful, {c['holes']} holes (see overlay)"
    rho_warnings = [w for w in info.get("warnings", []) if w.startswith("ρ ")]
    tail = "".join(f"; warning: {w.rstrip('.')}" for w in rho_warnings)
    return (
        f"{name}: {c['disks']} disks ({c['edge']} at the border){extra}, d = {_d_text(info)} "
        f"({info['diameter_source']}), {rho_txt}, {info['elapsed_s']:.1f} s{tail}"
    )


def _d_text(info: dict) -> str:
    """The nominal diameter as a user gave it: '4.000 mm', '4/6 mm', '3.5-6.5 mm', '107 px'."""
    sizes = info.get("sizes")
    if not sizes:
        return f"{info['diameter_mm']:.3f} mm"
    vals = sizes["values"]
    if sizes["kind"] == "single":
        txt = f"{vals[0]:.3f}" if sizes["unit"] == "mm" else f"{vals[0]:.1f}"
    else:
        txt = ("-" if sizes["kind"] == "range" else "/").join(f"{v:g}" for v in vals)
    return f"{txt} {sizes['unit']}"


def _caption(disks: pd.DataFrame, info: dict) -> str:
    rho = info["packing_fraction"]
    rho_txt = "n/a" if rho is None else f"{rho:.4f}"
    c = info["counts"]
    return (
        f"{len(disks)} disks (green), {int(disks['edge'].sum())} at the border (orange), "
        f"{c.get('doubtful', 0)} doubtful + {c.get('holes', 0)} holes to check (red)\n"
        f"measuring region (cyan): rho = {rho_txt}; d = {_d_text(info)}"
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
