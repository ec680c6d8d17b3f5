"""The ``detect`` command: outputs, summaries, exit codes, atomic writes."""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from compare.detection_table import DETECTION_COLUMNS, read_detection
from compare.provenance import code_fingerprint
from imaging import cli

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "scans"


@pytest.fixture()
def scans(tmp_path):
    """Two small 600-dpi fixture scans copied into a temporary directory."""
    d = tmp_path / "scans"
    d.mkdir()
    for stem in ("dark_5mm_600dpi", "wall_6mm_600dpi"):
        shutil.copy(FIXTURES / f"{stem}.png", d / f"{stem}.png")
    return d


def test_outputs_for_each_scan(tmp_path, capsys):
    src = tmp_path / "in"
    src.mkdir()
    shutil.copy(FIXTURES / "lowres_4mm_300dpi.png", src / "a.png")
    out = tmp_path / "out"
    rc = cli.main([str(src / "a.png"), "--dpi", "300", "--diameter-mm", "4", "--out", str(out)])
    assert rc == 0
    stdout = capsys.readouterr().out
    assert "a.png:" in stdout and "disks" in stdout and "ρ = 0.8" in stdout
    assert sorted(p.name for p in out.iterdir()) == ["a.disks.csv", "a.json", "a.overlay.png"]
    df = pd.read_csv(out / "a.disks.csv")
    assert list(df.columns) == list(DETECTION_COLUMNS)
    assert df.edge.dtype == bool and len(df) > 400
    meta = json.loads((out / "a.json").read_text())
    for key in ("dpi", "image", "detector", "version", "region", "packing_fraction", "counts"):
        assert key in meta
    assert meta["dpi"] == 300 and meta["image"] == {
        "width_px": 1000,
        "height_px": 1000,
        "dtype": "uint8",
        "channels": 1,
    }
    assert meta["counts"]["disks"] == len(df) and meta["counts"]["edge"] == int(df.edge.sum())
    assert 0.78 < meta["packing_fraction"] < 0.86
    assert meta["region"]["source"] == "default"
    overlay = cv2.imread(str(out / "a.overlay.png"))
    assert overlay.shape == (1000, 1000, 3)
    # the overlay shows green circles, orange edge circles and the cyan region
    bgr = overlay.reshape(-1, 3).astype(int)
    assert np.any((bgr[:, 1] > 200) & (bgr[:, 0] < 100) & (bgr[:, 2] < 100))
    assert np.any((bgr[:, 2] > 230) & (bgr[:, 1] > 100) & (bgr[:, 1] < 180) & (bgr[:, 0] < 40))
    assert np.any((bgr[:, 0] > 230) & (bgr[:, 1] > 230) & (bgr[:, 2] < 40))
    # the comparison package reads the table and sidecar back
    pk = read_detection(out / "a.disks.csv")
    assert abs(pk.rho - meta["packing_fraction"]) < 1e-9


def test_user_region_and_estimated_diameter(tmp_path, capsys):
    out = tmp_path / "out"
    rc = cli.main(
        [
            str(FIXTURES / "lowres_4mm_300dpi.png"),
            "--dpi",
            "300",
            "--out",
            str(out),
            "--region",
            "20,60,20,60",
        ]
    )
    assert rc == 0
    meta = json.loads((out / "lowres_4mm_300dpi.json").read_text())
    assert meta["region"]["source"] == "user"
    assert [meta["region"][k] for k in ("x0_mm", "x1_mm", "y0_mm", "y1_mm")] == pytest.approx(
        [20, 60, 20, 60]
    )
    assert meta["diameter_source"] == "estimated" and abs(meta["diameter_mm"] - 4.0) < 0.06


def test_bad_file_gets_one_error_line_and_others_continue(scans, tmp_path, capsys):
    (scans / "broken.png").write_bytes(b"\x89PNG not really")
    (scans / "empty.tif").write_bytes(b"")
    out = tmp_path / "out"
    rc = cli.main([str(scans / "*.png"), str(scans / "empty.tif"), "--out", str(out)])
    assert rc == 1
    captured = capsys.readouterr()
    err_lines = [ln for ln in captured.err.splitlines() if ln.startswith("detect: error:")]
    assert len(err_lines) == 2
    assert "detect: 2 of 4 scans done, 2 failed" in captured.out  # the final tally
    assert any("broken.png" in ln and "not a readable image" in ln for ln in err_lines)
    assert any("empty.tif" in ln and "empty" in ln for ln in err_lines)
    names = sorted(p.name for p in out.iterdir())
    assert "dark_5mm_600dpi.disks.csv" in names and "wall_6mm_600dpi.json" in names
    assert not any(n.startswith(("broken", "empty", ".")) for n in names)  # nothing partial


def test_too_small_image_fails_that_file(tmp_path, capsys):
    cv2.imwrite(str(tmp_path / "tiny.png"), np.zeros((20, 20), np.uint8))
    rc = cli.main([str(tmp_path / "tiny.png"), "--diameter-mm", "4", "--out", str(tmp_path / "o")])
    assert rc == 1
    assert "too small" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args",
    [
        ["--dpi", "0"],
        ["--dpi", "abc"],
        ["--diameter-mm", "-4"],
        ["--diameter-mm", "four"],
        ["--region", "1,2,3"],
        ["--polarity", "sideways"],
        ["--gamma", "0"],
        ["--gamma", "srgb"],
        ["--outline", "contacts"],
    ],
)
def test_usage_errors_exit_2(scans, args, capsys):
    assert cli.main([str(scans / "wall_6mm_600dpi.png"), *args]) == 2
    assert "detect: error:" in capsys.readouterr().err


def test_no_file_matched_exits_2(tmp_path, capsys):
    assert cli.main([str(tmp_path / "*.png")]) == 2
    assert "no file matched" in capsys.readouterr().err


def test_duplicate_stems_exit_2(scans, tmp_path, capsys):
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(scans / "wall_6mm_600dpi.png", other / "wall_6mm_600dpi.png")
    rc = cli.main([str(scans / "wall_6mm_600dpi.png"), str(other / "wall_6mm_600dpi.png")])
    assert rc == 2 and "share the stem" in capsys.readouterr().err


def test_failed_write_leaves_no_outputs(scans, tmp_path, monkeypatch, capsys):
    def disk_full(self, data):  # the overlay, written last, meets a full disk
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, "write_bytes", disk_full)
    out = tmp_path / "out"
    rc = cli.main([str(scans / "wall_6mm_600dpi.png"), "--out", str(out)])
    assert rc == 1
    assert f"cannot write its outputs in {out}: No space left on device" in (
        capsys.readouterr().err)
    assert list(out.iterdir()) == []  # neither the CSV nor the JSON nor a temporary file


def test_console_script_runs():
    exe = Path(sys.executable).with_name("detect")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "imaging.cli"]
    res = subprocess.run([*cmd, "--help"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and "--diameter-mm" in res.stdout


def test_dpi_is_taken_from_the_file_header(tmp_path):
    out = tmp_path / "out"
    assert cli.main([str(FIXTURES / "lowres_4mm_300dpi.png"), "--out", str(out)]) == 0
    meta = json.loads((out / "lowres_4mm_300dpi.json").read_text())
    assert meta["dpi"] == 300 and meta["dpi_source"] == "file"
    # a file without a header falls back to 600 dpi, and --dpi overrides the header
    img = cv2.imread(str(FIXTURES / "wall_6mm_600dpi.png"), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(tmp_path / "bare.png"), img)  # OpenCV writes no pHYs chunk
    assert cli.main([str(tmp_path / "bare.png"), "--out", str(out)]) == 0
    meta = json.loads((out / "bare.json").read_text())
    assert meta["dpi"] == 600 and meta["dpi_source"] == "default"
    assert cli.main([str(tmp_path / "bare.png"), "--dpi", "600", "--out", str(out)]) == 0
    assert json.loads((out / "bare.json").read_text())["dpi_source"] == "given"


def test_region_outside_the_image_fails_that_file(tmp_path, capsys):
    out = tmp_path / "out"
    rc = cli.main(
        [str(FIXTURES / "lowres_4mm_300dpi.png"), "--region", "0,500,0,10", "--out", str(out)]
    )
    assert rc == 1
    assert "does not lie inside the image" in capsys.readouterr().err
    assert not out.exists() or list(out.iterdir()) == []


def test_json_records_the_command(tmp_path):
    out = tmp_path / "out"
    args = [str(FIXTURES / "wall_6mm_600dpi.png"), "--diameter-mm", "6", "--out", str(out)]
    assert cli.main(args) == 0
    assert json.loads((out / "wall_6mm_600dpi.json").read_text())["command"] == ["detect", *args]


def test_a_rerun_skips_the_scans_that_are_up_to_date_and_only_those(scans, tmp_path, capsys):
    out = tmp_path / "out"
    a, b = scans / "dark_5mm_600dpi.png", scans / "wall_6mm_600dpi.png"
    opts = ["--dpi", "600", "--out", str(out), "--no-progress"]
    # a batch stopped after its first scan: only that scan's files are there
    assert cli.main([str(a), *opts]) == 0
    first = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    assert cli.main([str(a), str(b), *opts]) == 0
    text = capsys.readouterr().out
    assert f"{a}: up to date in {out}" in text and f"{b}: " in text and " disks " in text
    assert "2 of 2 scans done (1 up to date from an earlier run)" in text
    assert {n: t for n, t in ((p.name, p.stat().st_mtime_ns) for p in out.iterdir())
            if n in first} == first  # the finished scan's files were not rewritten
    meta = json.loads((out / "wall_6mm_600dpi.json").read_text())
    assert meta["input"]["options"]["dpi"] == 600 and len(meta["input"]["sha256"]) == 64
    assert meta["input"]["code"] == code_fingerprint(("imaging", "compare"))

    def redone(args):
        capsys.readouterr()
        assert cli.main(args) == 0
        return "up to date" not in capsys.readouterr().out

    assert not redone([str(a), *opts])
    assert redone([str(a), *opts, "--redo"])  # asked for
    stale = json.loads((out / "dark_5mm_600dpi.json").read_text())
    stale["input"]["code"] = "0" * 16  # written by other code under the same version
    (out / "dark_5mm_600dpi.json").write_text(json.dumps(stale))
    assert redone([str(a), *opts])
    assert redone([str(a), *opts, "--polarity", "dark"])  # another option
    assert redone([str(a), *opts, "--polarity", "dark", "--gamma", "2.2"])
    meta = json.loads((out / "dark_5mm_600dpi.json").read_text())
    assert meta["input"]["options"]["gamma"] == 2.2 and meta["detector"]["gamma"] == 2.2
    assert redone([str(a), *opts, "--polarity", "dark", "--gamma", "2.2", "--outline", "rim"])
    meta = json.loads((out / "dark_5mm_600dpi.json").read_text())
    assert meta["input"]["options"]["outline"] == meta["detector"]["outline"] == "rim"
    assert meta["detector"]["outline_source"] == "rim fits"
    img = cv2.imread(str(a), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(a), np.flipud(img))  # another image under the same name
    assert redone([str(a), "--dpi", "600", "--polarity", "dark", "--out", str(out)])
    (out / "dark_5mm_600dpi.disks.csv").unlink()  # an incomplete set
    assert redone([str(a), "--dpi", "600", "--polarity", "dark", "--out", str(out)])
