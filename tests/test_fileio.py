"""Atomic output: a failed write leaves neither the target nor a temporary file."""

import os
import stat
import subprocess
import sys

import pytest

from compare.fileio import atomic_path, atomic_write_text


def test_success_renames_onto_target(tmp_path):
    target = tmp_path / "sub" / "table.csv"
    atomic_write_text(target, "a,b\n1,2\n")
    assert target.read_text() == "a,b\n1,2\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["table.csv"]


def test_output_gets_umask_permissions_not_mkstemp_0600(tmp_path):
    old = os.umask(0o022)
    try:
        target = atomic_write_text(tmp_path / "run.json", "{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE(target.stat().st_mode) == 0o644


def test_failure_leaves_old_target_and_no_temporary(tmp_path):
    target = tmp_path / "out.png"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        assert tmp.suffix == ".png"  # writers that infer the format still work
        tmp.write_text("half")
        raise RuntimeError("writer crashed")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]


def test_importing_the_light_shared_modules_loads_no_heavy_dependency():
    """``compare`` loads its heavy modules on first use only (issue 12)."""
    code = ("import sys, compare.fileio, compare.config, compare.regions, compare.provenance; "
            "print(sorted(m for m in ('numba', 'compare.voronoi', 'scipy.stats', 'cv2') "
            "if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert res.stdout.strip() == "[]"
