"""Any container (issue 13 item 7): exact disk ∩ polygon areas, polygon regions, and the
default region from the packing's own extent."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from compare.detection_table import read_detection
from compare.packing import (
    disk_polygon_area,
    disk_rectangle_area,
    polygon_area,
    polygon_packing_fraction,
)
from compare.regions import PolygonRegion, read_polygon_csv
from imaging import cli
from imaging.dense_packing import dense_packing
from imaging.measure import measure_scan
from imaging.region_extent import points_in_polygon
from imaging.synthetic import render_scan

SCANS = Path(__file__).resolve().parents[1] / "fixtures" / "scans"
DPI = 600.0
PX_PER_MM = DPI / 25.4


# ---------------------------------------------------------------- exact areas
def test_polygon_area_matches_the_rectangle_formula_on_random_disks():
    rng = np.random.default_rng(3)
    c = rng.uniform(-2, 4, (3000, 2))
    r = rng.uniform(0.05, 2.0, 3000)
    rect = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    exact = disk_rectangle_area(c, r, (0.0, 2.0, 0.0, 1.0))
    assert np.allclose(disk_polygon_area(c, r, rect), exact, atol=1e-12, rtol=0)
    assert np.allclose(disk_polygon_area(c, r, rect[::-1]), exact, atol=1e-12, rtol=0)


@pytest.mark.parametrize(
    "centre, r, expected",
    [
        ((5.0, 0.0), 1.0, np.pi / 2),  # centred on a straight edge: half
        ((10.0, 0.0), 1.0, np.pi / 8),  # in a 45° corner: an eighth
        ((0.0, 10.0), 1.0, np.pi / 8),
        ((2.0, 2.0), 1.0, np.pi),  # well inside
        ((40.0, 40.0), 1.0, 0.0),  # outside
    ],
)
def test_analytic_cases_in_a_right_isosceles_triangle(centre, r, expected):
    # triangle (0, 0), (10, 0), (0, 10): right angle at the origin, 45° at the others
    tri = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    got = disk_polygon_area(np.array([centre]), r, tri)[0]
    assert got == pytest.approx(expected, abs=1e-12)


def test_right_angle_corner_is_a_quarter_and_circle_segment_is_exact():
    tri = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    assert disk_polygon_area(np.array([[0.0, 0.0]]), 1.0, tri)[0] == pytest.approx(np.pi / 4)
    # a disk cut by the hypotenuse x + y = 10 at distance h from its centre
    h, r = 0.4, 1.0
    cx = cy = 5.0 - h / np.sqrt(2.0)
    segment = r * r * np.arccos(h / r) - h * np.sqrt(r * r - h * h)  # the part beyond the chord
    got = disk_polygon_area(np.array([[cx, cy]]), r, tri)[0]
    assert got == pytest.approx(np.pi * r * r - segment, abs=1e-12)


def test_polygon_containing_the_disk_and_disk_containing_the_polygon():
    hexagon = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 6, False)])
    # the hexagon inside a large disk: its own area (3√3/2)
    assert disk_polygon_area(np.zeros((1, 2)), 5.0, hexagon)[0] == pytest.approx(
        1.5 * np.sqrt(3.0)
    )
    assert polygon_area(hexagon) == pytest.approx(1.5 * np.sqrt(3.0))
    # the inscribed disk (r = √3/2) inside the hexagon: its own area
    r = np.sqrt(3.0) / 2
    assert disk_polygon_area(np.zeros((1, 2)), r, hexagon)[0] == pytest.approx(np.pi * r * r)
    # the hexagon's circumscribed disk (r = 1): the hexagon
    assert disk_polygon_area(np.zeros((1, 2)), 1.0, hexagon)[0] == pytest.approx(
        1.5 * np.sqrt(3.0)
    )


def test_concave_polygon_and_rho():
    # an L shape made of three unit squares; one disk fully in each square
    L = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    c = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [1.5, 1.5]])
    a = disk_polygon_area(c, 0.4, L)
    assert np.allclose(a, [np.pi * 0.16] * 3 + [0.0])  # the fourth lies in the notch
    assert polygon_packing_fraction(c, 0.4, L) == pytest.approx(3 * np.pi * 0.16 / 3.0)


@pytest.mark.parametrize("bad", [[[0, 0], [1, 1]], [[0, 0], [1, 1], [2, 2]], [[0, 0], [1, 0],
                                                                              [np.nan, 1]]])
def test_polygon_validation(bad):
    with pytest.raises(ValueError, match="polygon"):
        polygon_area(bad)


def test_points_in_polygon():
    L = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    pts = np.array([[0.5, 0.5], [1.5, 1.5], [0.5, 1.5], [3, 3], [1.5, 0.5]])
    assert points_in_polygon(pts, L).tolist() == [True, False, True, False, True]


# ---------------------------------------------------------------- regions on scans
def _hopper_scan():
    """A V-shaped hopper: the disks fill a trapezoid, the rest of the frame is empty."""
    rows, cols, d = 2000, 2000, 4.0
    w, h = cols / PX_PER_MM, rows / PX_PER_MM
    pk = dense_packing(w, h, d, 0.8, seed=5)
    x, y = pk.x_mm.to_numpy(), pk.y_mm.to_numpy()
    # hopper walls: the packing is 20 % of the width wide at the bottom, full at the top
    half = 0.5 * w * (1.0 - 0.8 * y / h)
    keep = np.abs(x - 0.5 * w) + 0.5 * d <= half
    img, truth = render_scan(pk[keep].reset_index(drop=True), (rows, cols), dpi=DPI, seed=6)
    return img, truth, d


def test_hopper_gets_a_polygon_region_and_its_rho():
    img, truth, d = _hopper_scan()
    _, info = measure_scan(img, dpi=DPI, diameter_mm=d)
    reg = info["region"]
    assert reg is not None and reg["shape"] == "polygon"
    assert reg["source"] == "default (packing extent)"
    poly = np.asarray(reg["vertices_px"])
    # every vertex is ≥ 3 d - (simplification) inside the packing: no empty hopper corner
    d_px = d * PX_PER_MM
    inside = points_in_polygon(truth[["x_px", "y_px"]].to_numpy(), poly)
    assert inside.sum() >= 10 and inside.sum() == info["counts"]["in_region"]
    # ρ in the polygon: the truth's ρ in the same polygon, within the detector's accuracy
    rho_true = polygon_packing_fraction(truth[["x_px", "y_px"]].to_numpy(), truth.r_px, poly)
    assert abs(info["packing_fraction"] - rho_true) < 0.01
    assert 0.7 < rho_true < 0.86  # a packed region, not the empty space beside the walls
    # the region keeps 3 d from the packing's outline: no truth disk centre outside the
    # packing lies within 2.5 d of a vertex
    far = np.min(np.hypot(*(poly[:, None, :] - truth[["x_px", "y_px"]].to_numpy()[None]).T),
                 axis=0)
    assert far.max() < 1.0 * d_px  # every vertex sits amid disks


def test_box_packing_keeps_its_rectangle():
    _, info = measure_scan(SCANS / "lowres_4mm_300dpi.png", dpi=300, diameter_mm=4)
    assert info["region"]["shape"] == "rectangle" and info["region"]["source"] == "default"


def test_polygon_csv_region_from_the_cli(tmp_path, capsys):
    src = tmp_path / "a.png"
    shutil.copy(SCANS / "lowres_4mm_300dpi.png", src)
    # a triangle in mm inside the 1000 px (84.7 mm) scan, and the same in px
    tri_mm = pd.DataFrame({"x_mm": [10.0, 70.0, 10.0], "y_mm": [10.0, 10.0, 70.0]})
    tri_mm.to_csv(tmp_path / "tri_mm.csv", index=False)
    out = tmp_path / "o"
    rc = cli.main([str(src), "--dpi", "300", "--diameter-mm", "4", "--region",
                   str(tmp_path / "tri_mm.csv"), "--out", str(out)])
    assert rc == 0
    meta = json.loads((out / "a.json").read_text())
    assert meta["region"]["shape"] == "polygon" and meta["region"]["source"] == "user"
    assert np.allclose(meta["region"]["vertices_mm"], tri_mm.to_numpy())
    rho_mm = meta["packing_fraction"]
    assert 0.78 < rho_mm < 0.86
    tri_px = pd.DataFrame({"x_px": tri_mm.x_mm * 300 / 25.4, "y_px": tri_mm.y_mm * 300 / 25.4})
    tri_px.to_csv(tmp_path / "tri_px.csv", index=False)
    _, info = measure_scan(src, dpi=300, diameter_mm=4,
                           region_mm=read_polygon_csv(tmp_path / "tri_px.csv"))
    assert info["packing_fraction"] == pytest.approx(rho_mm, abs=1e-9)
    # compare cannot use a polygon: it says so and asks for a rectangle
    with pytest.raises(ValueError, match="polygon"):
        read_detection(out / "a.disks.csv")
    assert read_detection(out / "a.disks.csv", region=(20, 60, 20, 60)).rho > 0.7


def test_polygon_region_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"x": [1, 2, 3], "y": [1, 2, 1]}).to_csv(bad, index=False)
    with pytest.raises(ValueError, match="x_mm, y_mm or x_px, y_px"):
        read_polygon_csv(bad)
    with pytest.raises(ValueError, match="no such polygon file"):
        read_polygon_csv(tmp_path / "missing.csv")
    outside = PolygonRegion([[0, 0], [5000, 0], [0, 10]], "px", "test")
    with pytest.raises(ValueError, match="does not lie inside the image"):
        measure_scan(SCANS / "lowres_4mm_300dpi.png", dpi=300, diameter_mm=4, region_mm=outside)
    in_mm = PolygonRegion([[1, 1], [5, 1], [1, 5]], "mm", "test")
    with pytest.raises(ValueError, match="a polygon in mm needs a scale"):
        measure_scan(Path(__file__).resolve().parents[1] / "fixtures/real/coins/coins.png",
                     diameter_px="36-64", region_mm=in_mm)
