"""The on-disk kernel cache cannot serve stale code (compare.jit; issue 12).

Numba's own ``cache=True`` keys a kernel on its bytecode and its own file's
time stamp, so an edited tolerance in a config module, or an edited kernel in
another file that this kernel inlines, left the old machine code in a warm
cache. Each case below runs a fresh interpreter twice on the same cache
directory, edits one source file in between, and checks the new value arrives
while untouched kernels still load from the cache.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("compare", "granular", "imaging", "workflows")

KCONF = "TOL = 1.0\n"
KB = textwrap.dedent("""
    from compare.jit import njit

    @njit(cache=True, inline="always")
    def helper(x):
        return x * 2.0
""")
KA = textwrap.dedent("""
    from compare.jit import njit
    from kpkg.kb import helper
    from kpkg.kconf import TOL

    @njit(cache=True)
    def kernel(x):
        return helper(x) + TOL

    @njit(cache=True)
    def untouched(x):
        return x + 1.0
""")
RUN = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, sys.argv[1])
    from kpkg.ka import kernel, untouched
    out = {"kernel": kernel(1.0), "untouched": untouched(1.0)}
    out["hits"] = {"kernel": sum(kernel.stats.cache_hits.values()),
                   "untouched": sum(untouched.stats.cache_hits.values())}
    print(json.dumps(out))
""")


@pytest.fixture
def kpkg(tmp_path):
    pkg = tmp_path / "src" / "kpkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "kconf.py").write_text(KCONF)
    (pkg / "kb.py").write_text(KB)
    (pkg / "ka.py").write_text(KA)
    (tmp_path / "run.py").write_text(RUN)
    return tmp_path


def _run(tmp: Path) -> dict:
    # no .pyc: Python checks a .pyc against the source's size and mtime in whole
    # seconds, so a same-size edit within a second of the first run would be missed
    env = {"NUMBA_CACHE_DIR": str(tmp / "cache"), "PATH": "/usr/bin:/bin",
           "PYTHONPATH": str(ROOT), "PYTHONDONTWRITEBYTECODE": "1"}
    res = subprocess.run([sys.executable, str(tmp / "run.py"), str(tmp / "src")], env=env,
                         capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_warm_cache_is_used_when_nothing_changed(kpkg):
    first, second = _run(kpkg), _run(kpkg)
    assert first["kernel"] == second["kernel"] == 3.0
    assert first["hits"] == {"kernel": 0, "untouched": 0}
    assert second["hits"] == {"kernel": 1, "untouched": 1}


def test_edited_constant_in_another_module_reaches_a_warm_cached_kernel(kpkg):
    assert _run(kpkg)["kernel"] == 3.0
    (kpkg / "src" / "kpkg" / "kconf.py").write_text("TOL = 5.0\n")
    after = _run(kpkg)
    assert after["kernel"] == 7.0  # numba.njit(cache=True) alone still says 3.0
    assert after["hits"] == {"kernel": 0, "untouched": 1}


def test_edited_inlined_kernel_in_another_file_reaches_its_caller(kpkg):
    assert _run(kpkg)["kernel"] == 3.0
    kb = kpkg / "src" / "kpkg" / "kb.py"
    kb.write_text(kb.read_text().replace("x * 2.0", "x * 3.0"))
    after = _run(kpkg)
    assert after["kernel"] == 4.0
    assert after["hits"]["untouched"] == 1


def test_project_tolerance_edit_reaches_the_voronoi_kernels_with_a_warm_cache(tmp_path):
    """Edit a tolerance of a copy of compare/config.py between two runs on one warm cache."""
    copy = tmp_path / "src"
    copy.mkdir()
    for name in PACKAGES[:1]:
        src = ROOT / name
        dst = copy / name
        dst.mkdir()
        for f in src.glob("*.py"):
            (dst / f.name).write_text(f.read_text(encoding="utf-8"), encoding="utf-8")
    script = tmp_path / "vor.py"
    script.write_text(textwrap.dedent("""
        import json, sys
        sys.path.insert(0, sys.argv[1])
        import numpy as np
        import compare
        from compare import config, voronoi
        assert compare.__file__.startswith(sys.argv[1]), compare.__file__
        # a square lattice: every vertex is shared by four cells, so its cells
        # are squares only while near-duplicate vertices are merged
        g = np.arange(12, dtype=float)
        jitter = 1e-11 * np.sin(np.arange(288)).reshape(-1, 2)
        pts = np.array([(x, y) for y in g for x in g]) + jitter
        cells = compare.VoronoiCells(pts, None)
        sides = cells.n_sides[cells.valid]
        print(json.dumps({"rtol": config.EDGE_MERGE_RTOL, "max_sides": int(sides.max()),
                          "n_valid": int(cells.valid.sum())}))
    """))
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin",
           "PYTHONDONTWRITEBYTECODE": "1"}

    def run() -> dict:
        res = subprocess.run([sys.executable, str(script), str(copy)], env=env,
                             capture_output=True, text=True, timeout=600, check=False)
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout.strip().splitlines()[-1])

    before = run()
    assert before["max_sides"] == 4 and before["n_valid"] > 0
    cfg = copy / "compare" / "config.py"
    text = cfg.read_text(encoding="utf-8")
    new, n = re.subn(r"^EDGE_MERGE_RTOL(: float)? = .*$", "EDGE_MERGE_RTOL: float = 0.0", text,
                     flags=re.MULTILINE)
    assert n == 1
    cfg.write_text(new, encoding="utf-8")
    after = run()
    assert after["rtol"] == 0.0
    assert after["max_sides"] > 4  # no merging: the jittered 4-fold vertices split


def test_every_kernel_of_the_project_uses_the_dependency_keyed_cache():
    """No module of the packages decorates a kernel with numba's own njit/jit."""
    offenders = []
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).glob("*.py")):
            if f.name == "jit.py":
                continue
            text = f.read_text(encoding="utf-8")
            if re.search(r"^\s*(from numba import .*\b(njit|jit)\b|@numba\.(n?jit))", text,
                         flags=re.MULTILINE):
                offenders.append(f.relative_to(ROOT).as_posix())
    assert offenders == []
