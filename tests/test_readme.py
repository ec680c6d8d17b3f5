"""The README cannot drift: its commands and code run, its file formats are the files written.

Every ``detect``/``simulate``/``compare`` line of the README's ``bash`` blocks
runs, in README order, in a scratch directory that holds the bundled
``fixtures/`` (later commands read what earlier ones wrote, as a reader
following the README would). Only the size is cut (fewer taps, runs and disks;
the substitutions are listed below and must each apply); every ``python``
block runs as it is. The columns the "File formats" section names are
checked against the headers of the files those commands wrote.
"""

from __future__ import annotations

import importlib
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from distributed import Client, LocalCluster

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
COMMANDS = ("detect", "simulate", "compare")

#: Size cuts: (README text, text run here). Each must occur in some command.
SMALL = [
    ("--n 1000", "--n 450"),
    ("--schedule 30@0.03,70@0.005", "--schedule 3@0.03,3@0.005 --n 450"),
    ("--taps 500 --runs 10 --workers 2", "--taps 2 --runs 2 --workers 2 --n 450"),
    ("--runs 80 --taps 5000", "--runs 2 --taps 1 --n 450"),
    ("/scratch/ens", "out/ens-cluster"),
]


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.DOTALL)


def _command_lines() -> list[str]:
    lines = []
    for block in _blocks("bash"):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            if line.split(" ", 1)[0] in COMMANDS:
                lines.append(line)
    return lines


@pytest.fixture(scope="module")
def readme_run(tmp_path_factory):
    """Run every README command; return the scratch directory and what each printed."""
    work = tmp_path_factory.mktemp("readme")
    os.symlink(ROOT / "fixtures", work / "fixtures")
    lines = _command_lines()
    used = set()
    bindir = Path(sys.executable).parent
    results = []
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.write_scheduler_file(str(work / "sched.json"))
        for line in lines:
            run = line
            for old, new in SMALL:
                if old in run:
                    run = run.replace(old, new)
                    used.add(old)
            argv = shlex.split(run)
            argv = [str(bindir / argv[0]), *argv[1:], "--no-progress"]
            res = subprocess.run(argv, cwd=work, capture_output=True, text=True, timeout=600,
                                 env={**os.environ, "DASK_SCHEDULER_ADDRESS": ""})
            results.append((line, res))
    assert used == {old for old, _ in SMALL}, f"size cuts that match no command: " \
        f"{sorted({o for o, _ in SMALL} - used)}"
    return work, results


def test_the_readme_lists_every_command():
    lines = _command_lines()
    assert {ln.split()[0] for ln in lines} == set(COMMANDS)
    assert len(lines) >= 8


def test_every_readme_command_runs(readme_run):
    _, results = readme_run
    for line, res in results:
        assert res.returncode == 0, f"{line}\n{res.stderr[-2000:]}"
        assert "Traceback" not in res.stderr


def test_every_python_block_runs(tmp_path):
    blocks = _blocks("python")
    assert blocks
    for code in blocks:
        res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                             text=True, timeout=600)
        assert res.returncode == 0, f"{code}\n{res.stderr[-2000:]}"


def _readme_columns(name: str) -> list[str]:
    """The first backticked comma list after ``name`` in the File formats section."""
    section = README.split("## File formats", 1)[1].split("\n## ", 1)[0]
    text = " ".join(section.split())
    after = text.split(f"`{name}`", 1)[1]
    match = re.search(r"columns `([^`]+)`", after)
    assert match, name
    return [c.strip() for c in match.group(1).split(",")]


def test_file_formats_section_matches_the_files_written(readme_run):
    work, _ = readme_run
    table = pd.read_csv(work / "out" / "detect" / "demo_4mm_600dpi.disks.csv")
    assert list(table.columns) == _readme_columns("<stem>.disks.csv")
    run = pd.read_csv(work / "out" / "run" / "run000.csv")
    assert list(run.columns) == _readme_columns("runNNN.csv")
    timing = pd.read_csv(work / "out" / "run" / "run000.timing.csv")
    assert list(timing.columns) == _readme_columns("runNNN.timing.csv")
    cells = pd.read_csv(work / "out" / "compare" / "zeta_cells.csv")
    assert list(cells.columns) == _readme_columns("zeta_cells.csv")
    for name in ("<stem>.json", "<stem>.overlay.png"):
        assert name in README
    assert (work / "out" / "detect" / "demo_4mm_600dpi.overlay.png").is_file()
    assert (work / "out" / "run" / "simulate.timing.json").is_file()


def test_every_python_name_the_readme_mentions_exists():
    """`package.module.name` in the README resolves (the public API stays where it says)."""
    names = sorted(set(re.findall(r"`((?:compare|granular|imaging|workflows)(?:\.\w+)+)", README)))
    assert len(names) >= 5
    for dotted in names:
        parts = dotted.split(".")
        for cut in range(len(parts), 0, -1):  # the longest importable module prefix
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
            except ModuleNotFoundError:
                continue
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
            break
        else:
            raise AssertionError(f"{dotted} does not resolve")
