"""The `simulate` command: usage errors, density matching, reproducible and
resumable outputs (small N, few taps)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gsd.hoomd
import numpy as np
import pandas as pd
import pytest

from compare import regions
from compare.trajectory import read_trajectory
from granular import cli, tapping

# Smallest N whose packings are deep enough for the spec §5 region (3 d margins at the
# floor and the surface): ~9 layers, region ~3 d high. (N = 300 packs 5 layers: no region.)
N = 500


def _run(capsys, *argv):
    """main(argv) -> (exit code, stdout, stderr)."""
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


# ------------------------------------------------------------- usage errors
@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--xi", "3"], "--xi must be a fraction in (0, 1), e.g. 0.03 for 3 %, got 3.0"),
        (["--taps", "0"], "--taps must be an integer >= 1, got 0"),
        (["--n", "1"], "--n must be an integer >= 2, got 1"),
        (["--runs", "0"], "--runs must be an integer >= 1"),
        (["--seed", "-4"], "--seed must be an integer in [0, 2**63 - 1], got -4"),
        (["--schedule", "30@0.03,70"], "schedule item '70' must be TAPS@XI"),
        (["--schedule", "30@0.03", "--xi", "0.01"], "cannot be combined with --taps or --xi"),
        (["--match-density", "83"], "--match-density must be a packing fraction in (0, 1)"),
        (["--match-density", "0.8", "--taps", "5"], "cannot be combined with --taps"),
        (["--tolerance", "0.01"], "only apply with --match-density"),
        (["--max-attempts", "3"], "only apply with --match-density"),
        (["--match-density", "0.8", "--max-attempts", "0"], "--max-attempts must be an"),
        (["--match-density", "0.8", "--tolerance", "0"], "--tolerance must be a positive"),
        (["--material", "C"], "invalid choice: 'C'"),
        (["--n", "many"], "invalid int value: 'many'"),
        (["--scheduler-address", "tcp://x:1", "--scheduler-file", "f.json"],
         "either --scheduler-address or --scheduler-file"),
        (["--workers", "2", "--scheduler-address", "tcp://x:1"], "--workers sizes the local"),
        (["--scheduler-file", "/nonexistent/sched.json"], "does not exist"),
    ],
)
def test_usage_errors_exit_2_with_one_sentence(capsys, tmp_path, argv, fragment):
    code, out, err = _run(capsys, *argv, "--out", tmp_path / "o")
    assert code == 2
    assert out == ""
    message = err.strip().splitlines()[-1]
    assert message.startswith("simulate: error: ")
    assert fragment in message
    assert message.endswith(".")
    assert not (tmp_path / "o").exists()  # nothing written on a usage error


def test_version_and_help(capsys):
    code, out, _ = _run(capsys, "--version")
    assert code == 0 and out.startswith("simulate ")
    code, out, _ = _run(capsys, "--help")
    assert code == 0 and "--match-density" in out and "Exit codes" in out


# ------------------------------------------------------ runs (use the engine)
def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _files(out: Path) -> dict:
    return {p.name: p for p in sorted(out.iterdir())}


def _comparable(path: Path):
    """A file's bytes, but simulate.json without its command line (it names --out)."""
    if path.name == "simulate.json":
        meta = json.loads(path.read_text())
        meta.pop("command")
        return meta
    return path.read_bytes()


def _reproducible(out: Path) -> dict:
    """Every output file but the wall-clock ones (names with 'timing')."""
    return {name: _comparable(p) for name, p in _files(out).items() if "timing" not in name}


def test_same_seed_gives_identical_outputs(capsys, tmp_path):
    args = ["--taps", 3, "--xi", 0.03, "--material", "A", "--n", N, "--save-every", 2,
            "--no-progress"]
    assert _run(capsys, *args, "--seed", 5, "--out", tmp_path / "a")[0] == 0
    assert _run(capsys, *args, "--seed", 5, "--out", tmp_path / "b")[0] == 0
    fa, fb = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert sorted(fa) == sorted(fb) == ["run000.csv", "run000.gsd", "run000.json",
                                        "run000.timing.csv", "simulate.json",
                                        "simulate.timing.json"]
    assert _reproducible(tmp_path / "a") == _reproducible(tmp_path / "b")  # bit for bit
    for name in fa:  # every output readable by colleagues, as an ordinary open() makes it
        assert fa[name].stat().st_mode & 0o777 == 0o666 & ~_umask(), name
    # a different seed gives a different run
    assert _run(capsys, *args, "--seed", 6, "--out", tmp_path / "c")[0] == 0
    assert (tmp_path / "c/run000.gsd").read_bytes() != fa["run000.gsd"].read_bytes()

    # outputs: per-tap CSV, JSON with parameters/version/seeds, GSD of saved taps
    table = pd.read_csv(fa["run000.csv"])
    assert list(table.columns) == ["tap", "xi", "rho", "events"]
    timing = pd.read_csv(fa["run000.timing.csv"])
    assert list(timing.columns) == ["tap", "seconds"] and (timing["seconds"] > 0).all()
    assert table["tap"].tolist() == [0, 1, 2, 3]
    assert table["xi"].tolist() == [0.0, 0.03, 0.03, 0.03]
    assert (table["events"] > 0).all()
    meta = json.loads(fa["run000.json"].read_text())
    assert meta["params"]["n"] == N and meta["params"]["material"]["name"] == "A"
    assert meta["params"]["schedule"] == [[3, 0.03]]
    assert meta["seeds"]["seed"] == 5 and meta["version"]
    with gsd.hoomd.open(fa["run000.gsd"]) as traj:
        assert [int(f.configuration.step) for f in traj] == [0, 2, 3]  # every 2nd + last
        assert np.count_nonzero(traj[0].particles.typeid == 0) == N
    packs = read_trajectory(fa["run000.gsd"])
    np.testing.assert_array_equal([p.rho for p in packs], table["rho"].iloc[[0, 2, 3]])


def test_rerun_of_finished_command_reports_and_conflicting_rerun_is_refused(capsys, tmp_path):
    out = tmp_path / "o"
    args = ["--taps", 1, "--n", N, "--seed", 2, "--no-progress", "--out", out]
    assert _run(capsys, *args)[0] == 0
    before = (out / "run000.gsd").read_bytes()
    code, stdout, _ = _run(capsys, *args)
    assert code == 0 and "finished earlier; loaded" in stdout
    assert (out / "run000.gsd").read_bytes() == before
    code, _, err = _run(capsys, "--taps", 2, *args[2:])
    assert code == 2 and "other parameters" in err and "--overwrite" in err
    code, stdout, _ = _run(capsys, "--taps", 2, *args[2:], "--overwrite")
    assert code == 0 and "2 taps" in stdout


def test_match_density_reaches_target_and_saves_that_packing(capsys, tmp_path):
    out = tmp_path / "m"
    # material B at 3 % compacts from the loose start (ρ ≈ 0.80-0.82) within a few taps
    target, tol = 0.84, 0.006
    code, stdout, err = _run(capsys, "--match-density", target, "--tolerance", tol,
                             "--max-taps", 40, "--n", N, "--seed", 1, "--no-progress",
                             "--out", out)
    assert code == 0, err
    meta = json.loads((out / "run000.json").read_text())
    matched = meta["result"]["matched"]
    assert abs(matched["rho"] - target) <= tol
    packs = read_trajectory(out / "run000.gsd")
    last = packs[-1]
    assert (last.meta["attempt"], last.frame, last.rho) == (matched["attempt"], matched["tap"],
                                                  matched["rho"])
    assert [p.frame for p in packs] == list(range(matched["tap"] + 1))  # history of the match
    assert f"matched rho = {matched['rho']:.4f} at tap {matched['tap']}" in stdout
    table = pd.read_csv(out / "run000.csv")
    assert list(table.columns) == ["attempt", "tap", "xi", "rho", "events"]
    assert (table["attempt"].iloc[-1], table["tap"].iloc[-1]) == (matched["attempt"],
                                                                 matched["tap"])
    assert (abs(table["rho"].iloc[:-1] - target) > tol).all()  # stops at the first match
    # the packing itself has the reported density (spec §5, recomputed from the file)
    rho = regions.packing_density(last.centers, last.diameter)
    assert rho == pytest.approx(matched["rho"], abs=1e-12)


def test_match_density_api_returns_packing_within_tolerance():

    res = tapping.match_density(0.845, tolerance=0.006, n=N, seed=3, max_taps=40)
    assert abs(res.matched["rho"] - 0.845) <= 0.006
    assert abs(regions.packing_density(res.positions, 0.01784) - 0.845) <= 0.006
    with pytest.raises(tapping.TargetNotReachedError, match="closest ρ") as err:
        tapping.match_density(0.89, tolerance=0.002, xi=0.007, n=N, seed=3, max_taps=2)
    assert err.value.result.matched is None
    assert len(err.value.result.table) == 3


def test_target_above_close_packing_exits_1_at_max_taps(capsys, tmp_path):
    out = tmp_path / "u"
    code, _, err = _run(capsys, "--match-density", 0.95, "--max-taps", 2, "--n", N,
                        "--no-progress", "--out", out)
    assert code == 1
    table = pd.read_csv(out / "run000.csv")
    assert table["tap"].tolist() == [0, 1, 2]  # stopped at --max-taps
    best = table["rho"].max()
    assert "warning: target 0.95 exceeds hexagonal close packing" in err
    assert f"closest ρ = {best:.4f}" in err
    assert "Hint: target 0.95 exceeds hexagonal close packing π/(2√3) = 0.9069" in err
    assert (out / "run000.gsd").exists()  # the packings are still written


def test_target_looser_than_every_packing_exits_1_with_hint(capsys, tmp_path):
    out = tmp_path / "u"
    code, _, err = _run(capsys, "--match-density", 0.70, "--max-attempts", 2, "--n", N,
                        "--no-progress", "--out", out)
    assert code == 1
    table = pd.read_csv(out / "run000.csv")
    assert table["attempt"].tolist() == [0, 1] and table["tap"].tolist() == [0, 0]
    best = table["rho"].min()
    assert f"closest ρ = {best:.4f}" in err
    assert "denser than the target" in err and "material A" in err


# ----------------------------------------------- checkpoint kill and resume
KILL_ARGS = ["--schedule", "6@0.03,14@0.007", "--material", "B", "--n", str(N), "--seed", "9",
             "--checkpoint-every", "2", "--no-progress"]


def _cli(out):
    return [sys.executable, "-m", "granular.cli", *KILL_ARGS, "--out", str(out)]


def test_killed_run_resumes_bit_identical(tmp_path, capsys):
    env = dict(os.environ)
    ref_out, out = tmp_path / "ref", tmp_path / "killed"
    assert _run(capsys, *KILL_ARGS, "--out", ref_out)[0] == 0  # uninterrupted, in-process

    proc = subprocess.Popen(_cli(out), env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ckpt = out / "run000.checkpoint.npz"
    deadline = time.monotonic() + 120
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)  # a real kill, right after the first checkpoint
    proc.wait()
    assert ckpt.exists(), "the run finished before it could be killed"
    assert not (out / "run000.gsd").exists()  # no file that reads as a finished trajectory
    assert not (out / "run000.json").exists()

    done = subprocess.run(_cli(out), check=True, env=env, capture_output=True, text=True)
    assert "resumed from tap" in done.stdout
    assert not ckpt.exists()
    ref, got = read_trajectory(ref_out / "run000.gsd"), read_trajectory(out / "run000.gsd")
    assert [p.frame for p in got] == [p.frame for p in ref] == list(range(21))
    for a, b in zip(ref, got, strict=True):
        np.testing.assert_array_equal(a.centers, b.centers)
        assert (a.rho, a.meta["events"]) == (b.rho, b.meta["events"])
    assert _reproducible(out) == _reproducible(ref_out)  # every file, byte for byte
