"""The ``compare`` command: inputs, exit codes, messages, ζ CSV (issue 6)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

import compare
from compare import cli
from compare.detection_table import read_detection
from compare.inputs import load_packings
from compare.trajectory import read_gsd


@pytest.fixture
def data(compare_inputs):
    """Two small GSD runs and a detected scan, built once per session (tests/conftest.py)."""
    return compare_inputs


def run_cli(args, capsys):
    try:
        rc = cli.main([str(a) for a in args])
    except SystemExit as exc:  # argparse exits
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def error_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("compare: error:")]
    assert len(lines) == 1, err
    return lines[0]


# ---------------------------------------------------------------------------
# success
# ---------------------------------------------------------------------------
def test_cli_writes_report_csv_and_prints_densities(data, tmp_path, capsys):
    out = tmp_path / "rep"
    rc, stdout, _ = run_cli([data["table"], *data["gsd"], "--out", out, "--no-figures"], capsys)
    assert rc == 0
    side = json.loads(data["table"].with_suffix("").with_suffix(".json").read_text())
    # the scan's density is the sidecar's, each simulated one its last frame's log
    assert f"rho = {side['packing_fraction']:.4f}" in stdout
    for g in data["gsd"]:
        rho = read_gsd(g)[0].rho
        assert f"rho = {rho:.4f}" in stdout
    assert "report:" in stdout and (out / "report.html").is_file()
    cells = pd.read_csv(out / "zeta_cells.csv", )
    assert list(cells.columns) == ["source", "label", "kind", "frame", "cell", "x", "y", "unit",
                                   "area", "perimeter", "n_sides", "zeta", "zeta_class", "valid"]
    assert set(cells["kind"]) == {"exp", "sim"}
    # no temporary files left behind
    assert not [p for p in out.iterdir() if ".tmp" in p.name]


def test_cli_report_with_figures(data, tmp_path, capsys):
    out = tmp_path / "rep"
    rc, _, _ = run_cli([data["table"], data["gsd"][0], "--out", out], capsys)
    assert rc == 0
    names = {p.name for p in (out / "figures").iterdir()}
    stem = data["table"].name[: -len(".disks.csv")]
    for f in ("pzeta_overlay", f"detection_{stem}", f"map_{stem}"):
        assert f"{f}.pdf" in names and f"{f}.png" in names
    doc = (out / "report.html").read_text(encoding="utf-8")
    assert doc.count("data:image/png;base64,") == len(names) // 2


def test_zeta_csv_matches_shape_factors(data, tmp_path, capsys):
    """The CSV's ζ are compare.shape_factors with the exclusion rule of each kind (spec §6)."""
    out = tmp_path / "rep"
    rc, _, _ = run_cli([data["table"], data["gsd"][0], "--out", out, "--no-figures"], capsys)
    assert rc == 0
    cells = pd.read_csv(out / "zeta_cells.csv", )
    # simulation: periodic in x, mobile disks only, probe of one diameter, and (spec §6,
    # one rule on both sides; was: no region at all) only the disks whose centres lie
    # in the §5 strip R = [0, L) x [3 d, h_s - 3 d] whose rho is reported
    sim = cells[cells.kind == "sim"]
    pk = read_gsd(data["gsd"][0])[0]
    r_sim = compare.regions.measuring_region(pk.centers, pk.diameter, pk.period)
    assert pk.region == pytest.approx(r_sim)
    z = compare.shape_factors(pk.centers, period=pk.period, region=r_sim,
                              probe_radius=pk.diameter)
    y = pk.centers[:, 1]
    assert np.isnan(z[(y < r_sim[2]) | (y > r_sim[3])]).all()
    assert (~np.isnan(z)).sum() >= 50
    np.testing.assert_array_equal(np.isnan(z), sim["zeta"].isna().to_numpy())
    np.testing.assert_allclose(sim["zeta"].to_numpy(), z, rtol=1e-8, equal_nan=True)
    assert (sim["valid"] == ~np.isnan(z)).all()
    np.testing.assert_array_equal(sim["zeta_class"].to_numpy(), compare.zeta_class(z))
    # experiment: non-edge disks whose centres lie in the sidecar's region, with the
    # same margin as the simulation, config.CELL_REGION_MARGIN_D = 0 (was: 2 d from
    # the region's edge excluded, a scan-only rule)
    exp = cells[cells.kind == "exp"]
    tab = pd.read_csv(data["table"])
    keep = ~tab["edge"].astype(bool)
    side = json.loads(data["table"].with_suffix("").with_suffix(".json").read_text())
    reg = side["region"]
    region = (reg["x0_mm"], reg["x1_mm"], reg["y0_mm"], reg["y1_mm"])
    d = float(tab.loc[keep, "d_mm"].median())
    xy = tab.loc[keep, ["x_mm", "y_mm"]].to_numpy()
    assert compare.config.CELL_REGION_MARGIN_D == 0.0
    z = compare.shape_factors(xy, region=region, probe_radius=d)
    inside = ((xy[:, 0] >= region[0]) & (xy[:, 0] <= region[1]) & (xy[:, 1] >= region[2])
              & (xy[:, 1] <= region[3]))
    assert np.isnan(z[~inside]).all()
    np.testing.assert_allclose(exp[["x", "y"]].to_numpy(), xy)
    np.testing.assert_allclose(exp["zeta"].to_numpy(), z, rtol=1e-8, equal_nan=True)
    assert int((~np.isnan(z)).sum()) >= 50
    # ζ >= 1 always (isoperimetric inequality) and n_sides >= 3 for valid cells
    valid = cells[cells["valid"]]
    assert (valid["zeta"] >= 1.0).all() and (valid["n_sides"] >= 3).all()


def test_taps_select_frames(data, tmp_path, capsys):
    out = tmp_path / "rep"
    rc, stdout, _ = run_cli([data["gsd"][0], "--taps", "0,3,6", "--out", out, "--no-figures"],
                            capsys)
    assert rc == 0
    cells = pd.read_csv(out / "zeta_cells.csv", )
    assert sorted(cells["frame"].unique().tolist()) == [0, 3, 6]
    assert "t=3" in stdout


# ---------------------------------------------------------------------------
# usage errors: exit 2, one sentence
# ---------------------------------------------------------------------------
def test_missing_file(tmp_path, capsys):
    rc, _, err = run_cli([tmp_path / "nope.disks.csv"], capsys)
    assert rc == 2
    assert "no such file" in error_line(err)


def test_unknown_suffix(tmp_path, capsys):
    f = tmp_path / "scan.png"
    f.write_bytes(b"\x89PNG")
    rc, _, err = run_cli([f], capsys)
    assert rc == 2
    assert ".disks.csv" in error_line(err) and ".gsd" in error_line(err)


def test_not_a_detection_table(tmp_path, capsys):
    f = tmp_path / "x.disks.csv"
    f.write_text("a,b\n1,2\n")
    rc, _, err = run_cli([f], capsys)
    assert rc == 1  # a file that cannot be read as a table: exit 1
    line = error_line(err)
    assert "not a detection table" in line and "x_mm" in line


def test_garbage_gsd(tmp_path, capsys):
    f = tmp_path / "x.gsd"
    f.write_bytes(b"this is not a gsd file" * 10)
    rc, _, err = run_cli([f], capsys)
    assert rc == 1  # not a trajectory: exit 1
    assert "x.gsd" in error_line(err)


def test_missing_tap(data, tmp_path, capsys):
    rc, _, err = run_cli([data["gsd"][0], "--taps", "99", "--out", tmp_path], capsys)
    assert rc == 2
    line = error_line(err)
    # the whole set of taps, compressed to ranges (was: the first 12, then "...")
    assert "tap(s) 99;" in line and line.rstrip(".").endswith("holds taps 0-6")


def test_mismatched_units(data, tmp_path, capsys):
    """A sidecar whose dpi does not convert the table's px to its mm is rejected."""
    d = tmp_path / "bad"
    d.mkdir()
    table = d / data["table"].name
    shutil.copy(data["table"], table)
    side = json.loads(data["table"].with_suffix("").with_suffix(".json").read_text())
    side["dpi"] = 600.0  # the scan is 300 dpi
    table.with_suffix("").with_suffix(".json").write_text(json.dumps(side))
    rc, _, err = run_cli([table, "--out", tmp_path / "o"], capsys)
    assert rc == 1  # table and sidecar do not belong together: exit 1
    line = error_line(err)
    assert "mismatched units" in line and "dpi = 600" in line


def test_too_few_valid_cells(data, tmp_path, capsys):
    rc, _, err = run_cli([data["gsd"][0], "--min-cells", "100000", "--out", tmp_path], capsys)
    assert rc == 2
    assert "valid Voronoi cells" in error_line(err)


def test_region_without_disks(data, tmp_path, capsys):
    rc, _, err = run_cli([data["table"], "--region", "1000,1100,1000,1100", "--out", tmp_path],
                         capsys)
    assert rc == 2
    line = error_line(err)
    assert "contains none of the detected disks" in line


@pytest.mark.parametrize("bad", [["--taps", "2,x"], ["--region", "1,2,3"], ["--min-cells", "0"]])
def test_bad_option_values(data, tmp_path, capsys, bad):
    rc, _, err = run_cli([data["gsd"][0], *bad, "--out", tmp_path], capsys)
    assert rc == 2
    error_line(err)


def test_sidecar_without_region(data, tmp_path):
    """detect writes region = null for scans too small for the margins: a clear error."""
    d = tmp_path / "small"
    d.mkdir()
    table = d / data["table"].name
    shutil.copy(data["table"], table)
    side = json.loads(data["table"].with_suffix("").with_suffix(".json").read_text())
    side["region"] = None
    table.with_suffix("").with_suffix(".json").write_text(json.dumps(side))
    with pytest.raises(ValueError, match="--region"):
        read_detection(table)
    # a region given in mm overrides the sidecar and ρ is recomputed in it
    side_ok = json.loads(data["table"].with_suffix("").with_suffix(".json").read_text())
    reg = side_ok["region"]
    pk = read_detection(table, region=(reg["x0_mm"], reg["x1_mm"], reg["y0_mm"], reg["y1_mm"]))
    assert pk.rho == pytest.approx(side_ok["packing_fraction"], abs=1e-5)  # CSV rounding


def test_load_packings_labels_and_units(data):
    packs = load_packings([data["table"], data["gsd"][0], data["gsd"][1]])
    assert [p.kind for p in packs] == ["exp", "sim", "sim"]
    assert packs[0].unit == "mm" and packs[1].unit == "L"
    assert len({p.label for p in packs}) == 3  # same stems made unique
    # ζ is unit-free: the same scan in units of d gives the same ζ
    p = packs[0]
    # (the scan's cells: centres in R with the shared margin, 0 d; was 2 d for scans)
    z_d = compare.shape_factors(p.centers_d, region=tuple(np.array(p.region) / p.diameter),
                                exclude_within=compare.config.CELL_REGION_MARGIN_D,
                                probe_radius=1.0)
    np.testing.assert_allclose(z_d, p.cells.zeta, rtol=1e-9, equal_nan=True)
