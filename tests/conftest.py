"""Shared fixtures of the test suite.

Expensive inputs (simulated runs, detected scans) are built once per test
session and shared by the xdist workers: the first worker to ask builds the
input into a directory beside the workers' temporary directories, under a
file lock, and every other worker reads what it wrote (the pattern of the
pytest-xdist documentation). Without xdist the same code builds once per
session.

The small systems themselves are defined in ``tests/_compare_data.py``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from _compare_data import detected_scan, small_run
from filelock import FileLock


def _worker_id(config) -> str:
    """The xdist worker's id (``gw0`` ...), or ``master`` without xdist."""
    return getattr(config, "workerinput", {}).get("workerid", "master")


def _shared(tmp_path_factory, worker_id: str, name: str, build: Callable[[Path], dict]) -> dict:
    """Build ``name`` once for all workers; return its JSON-friendly description.

    ``build(directory)`` writes files into ``directory`` and returns a dict of
    JSON-friendly values (paths as strings); the dict is stored beside them.
    """
    base = tmp_path_factory.getbasetemp()
    root = base if worker_id == "master" else base.parent
    directory = root / f"shared-{name}"
    done = directory / "built.json"
    with FileLock(str(root / f"shared-{name}.lock")):
        if not done.is_file():
            directory.mkdir(parents=True, exist_ok=True)
            info = build(directory)
            done.write_text(json.dumps(info), encoding="utf-8")
    return json.loads(done.read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def compare_inputs(tmp_path_factory, pytestconfig) -> dict:
    """Two small GSD runs of material B (seeds 1 and 2) and the detected bundled scan.

    Returns ``{"root": Path, "gsd": [Path, Path], "table": Path}``; treat the
    files as read-only (they are shared between tests and workers).
    """

    def build(d: Path) -> dict:
        gsd = [small_run(d / "simB0", seed=1), small_run(d / "simB1", seed=2)]
        table = detected_scan(d / "det")
        return {"root": str(d), "gsd": [str(g) for g in gsd], "table": str(table)}

    info = _shared(tmp_path_factory, _worker_id(pytestconfig), "compare-inputs", build)
    return {"root": Path(info["root"]), "gsd": [Path(g) for g in info["gsd"]],
            "table": Path(info["table"])}
