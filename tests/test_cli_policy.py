"""One error policy for detect, simulate and compare (compare.command_line; issue 14).

Every run ends with exit 0, 1, 2 or 130 and never with a bare traceback:
random argument vectors and malformed files (Hypothesis), outputs that cannot
be written, an output directory in use, internal errors, Ctrl-C.
"""

from __future__ import annotations

import collections
import contextlib
import errno
import io
import json
import os
import shlex
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from compare import cli as compare_cli
from compare.command_line import LOCK_NAME, OutputLock, prepare_output_dir, run_command
from granular import cli as simulate_cli
from imaging import cli as detect_cli
from imaging.detect import file_dpi, read_scan

ROOT = Path(__file__).resolve().parents[1]
SCAN = ROOT / "fixtures" / "scans" / "dark_5mm_600dpi.png"
EXITS = {0, 1, 2, 130}
MAIN = {"detect": detect_cli.main, "simulate": simulate_cli.main, "compare": compare_cli.main}
#: Disks per simulated run in these tests: just above the fewest the spec 5 region needs.
N_SMALL = 430


def _call(prog: str, argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = MAIN[prog]([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


# --------------------------------------------------------------------------
# malformed files, made once per session
# --------------------------------------------------------------------------
@pytest.fixture(scope="session")
def bad_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    png = SCAN.read_bytes()
    files = {
        "empty.png": b"",
        "garbage.png": b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4,
        "truncated.png": png[: len(png) // 3],
        "text.tif": b"not a tiff at all\n",
        "empty.disks.csv": b"",
        "garbage.disks.csv": b"\x00\x01\x02,\n\xff\xfe",
        "columns.disks.csv": b"a,b,c\n1,2,3\n",
        "nan.disks.csv": b"x_px,y_px,r_px,x_mm,y_mm,d_mm,score,edge\nnan,1,1,1,1,1,1,false\n",
        "garbage.gsd": b"GSD?" + bytes(200),
        "empty.gsd": b"",
        "bad.json": b"{not json",
    }
    for name, data in files.items():
        (d / name).write_bytes(data)
    # a well-formed table whose sidecar is not JSON
    (d / "nosidecar.disks.csv").write_text(
        "x_px,y_px,r_px,x_mm,y_mm,d_mm,score,edge\n" + "".join(
            f"{10 * i},{10 * j},4,{i},{j},0.8,1,false\n" for i in range(10) for j in range(10)))
    (d / "nosidecar.json").write_bytes(b"[1, 2")
    shutil.copy(SCAN, d / "scan.png")
    (d / "adir").mkdir()
    (d / "afile").write_text("a file where a directory is expected\n")
    return d


def _token(bad: Path):
    """Strategy of one command-line token: option values, paths, junk."""
    paths = [str(p) for p in sorted(bad.iterdir())] + [str(bad / "missing.png"),
                                                     str(bad / "afile" / "sub")]
    junk = ["", "-", "--", "x", "-1", "0", "1e999", "nan", "3.5", "0,1,2", "1,2,3,4",
            "2@0.03", "@", "é", "../", "--help"]
    return st.sampled_from(paths + junk)


OPTIONS = {
    "detect": ["--dpi", "--diameter-mm", "--region", "--polarity", "--out"],
    "simulate": ["--taps", "--xi", "--schedule", "--match-density", "--tolerance", "--n",
                 "--seed", "--material", "--save-every", "--checkpoint-every", "--runs",
                 "--workers", "--scheduler-address", "--scheduler-file", "--out"],
    "compare": ["--taps", "--region", "--min-cells", "--permutations", "--seed", "--out"],
}


def _argv(prog: str, bad: Path, base: list[str]):
    """Random tokens, or a valid command line with random additions (reaches real work)."""
    opt = st.tuples(st.sampled_from(OPTIONS[prog]), _token(bad)).map(list)
    flag = st.sampled_from(["--quiet", "--no-progress", "--no-figures", "--overwrite",
                            "--bogus"]).map(lambda f: [f])
    pieces = st.lists(st.one_of(opt, flag, _token(bad).map(lambda t: [t])), max_size=4)
    tokens = pieces.map(lambda ps: [t for p in ps for t in p])
    return st.one_of(tokens, tokens.map(lambda extra: [*base, *extra]))


def _bounded(prog: str, argv: list[str], out: Path) -> list[str]:
    """Keep every run cheap: a small system and few taps for simulate, a fresh --out."""
    if prog == "simulate":
        mode = ["--match-density", "0.5", "--max-attempts", "1"] if "--match-density" in argv \
            else ["--taps", "1"]
        if any(a in argv for a in ("--taps", "--schedule")):
            mode = []
        argv = [*argv, *mode, "--n", str(N_SMALL), "--no-progress"]
    return [*argv, "--out", str(out)]


@pytest.mark.parametrize("prog", ["detect", "simulate", "compare"])
def test_random_arguments_and_malformed_files_never_end_in_a_traceback(prog, bad_files,
                                                                      compare_inputs):
    base = {"detect": [str(bad_files / "scan.png")],
            "simulate": ["--taps", "1"],
            "compare": [str(compare_inputs["table"]), str(compare_inputs["gsd"][0]),
                        "--no-figures", "--permutations", "9"]}[prog]
    outs = Path(tempfile.mkdtemp(prefix=f"hyp-{prog}-"))
    counter = iter(range(10**6))
    codes: list[int] = []

    @settings(max_examples=30, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(argv=_argv(prog, bad_files, base))
    def check(argv):
        args = _bounded(prog, argv, outs / f"o{next(counter)}")
        code, out, err = _call(prog, args)
        codes.append(code)
        assert code in EXITS, (args, code, err)
        assert "Traceback" not in out + err, (args, err)
        if code == 2:
            assert f"{prog}: error:" in err, (args, err)
            # one sentence after the usage line
            errors = [ln for ln in err.splitlines() if ln.startswith(f"{prog}: error:")]
            assert len(errors) == 1, (args, err)

    check()
    shutil.rmtree(outs, ignore_errors=True)
    print(prog, sorted(collections.Counter(codes).items()))
    assert len(set(codes)) > 1  # the draws reach past the argument parser


# --------------------------------------------------------------------------
# outputs that cannot be written, a directory in use, internal errors
# --------------------------------------------------------------------------
def _prog_args(prog: str, bad: Path) -> list[str]:
    return {"detect": [bad / "scan.png", "--diameter-mm", "5"],
            "simulate": ["--taps", "1", "--n", N_SMALL, "--no-progress"],
            "compare": [bad / "nosidecar.disks.csv", "--region", "2,7,2,7"]}[prog]


@pytest.mark.parametrize("prog", ["detect", "simulate", "compare"])
@pytest.mark.parametrize("where", ["afile", "afile/sub", "/proc/version/out"])
def test_an_output_that_cannot_be_written_exits_1_before_any_work(prog, where, bad_files):
    out = Path(where) if where.startswith("/") else bad_files / where
    code, stdout, err = _call(prog, [*_prog_args(prog, bad_files), "--out", out])
    assert code == 1, err
    line = err.strip().splitlines()[-1]
    assert line.startswith(f"{prog}: error: cannot write to --out {out}") and line.endswith(".")
    assert "Traceback" not in err and stdout == ""


def test_prepare_output_dir_creates_and_checks(tmp_path):
    out = prepare_output_dir(tmp_path / "a" / "b")
    assert out.is_dir() and list(out.iterdir()) == []  # the write test leaves nothing


@pytest.mark.parametrize("prog", ["detect", "simulate", "compare"])
def test_a_second_writer_fails_at_once_naming_the_first(prog, bad_files, tmp_path):
    out = tmp_path / "busy"
    out.mkdir()
    (out / "keep.txt").write_text("earlier result\n")
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock = {"pid": holder.pid, "host": os.uname().nodename, "prog": "simulate",
                "command": ["simulate", "--seed", "1"], "started": "now"}
        (out / LOCK_NAME).write_text(json.dumps(lock))
        t0 = time.monotonic()
        code, _, err = _call(prog, [*_prog_args(prog, bad_files), "--out", out])
        assert code == 1 and time.monotonic() - t0 < 30
        assert f"is in use by 'simulate --seed 1' (pid {holder.pid}" in err
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME, "keep.txt"]  # nothing lost
    finally:
        holder.kill()
        holder.wait()
    # the holder is gone: its lock is stale and the next command takes it over
    code, _, err = _call(prog, [*_prog_args(prog, bad_files), "--out", out])
    assert code in (0, 1) and "in use" not in err, err
    assert not (out / LOCK_NAME).exists()  # released at the end


@pytest.mark.parametrize("code", ["ENOSPC", "EROFS", "EDQUOT"])
def test_a_full_or_read_only_disk_is_a_file_problem_not_an_internal_error(code, tmp_path,
                                                                          capsys):
    def body(cmd, argv):
        cmd.out = tmp_path
        cmd.on_interrupt = "the checkpoints are kept"
        no = getattr(errno, code)
        raise OSError(no, os.strerror(no))  # as gsd or numpy raise it: no file name

    assert run_command("simulate", body, []) == 1
    err = capsys.readouterr().err.strip()
    assert err == (f"simulate: error: cannot write in {tmp_path}: "
                   f"{os.strerror(getattr(errno, code))}; the checkpoints are kept.")
    assert not list(tmp_path.glob("*error*"))  # no traceback to report: it is no bug


def test_lock_is_exclusive_within_one_process(tmp_path):
    with OutputLock(tmp_path, "test"):
        with pytest.raises(Exception, match="in use by"):
            OutputLock(tmp_path, "test").acquire()
    OutputLock(tmp_path, "test").acquire().release()


def test_taking_the_lock_removes_what_a_killed_writer_left_and_nothing_else(tmp_path):
    # a writer killed inside atomic_path: its temporary file stays, the target never appears
    killer = ("import os, sys; from compare.fileio import atomic_path\n"
              f"with atomic_path({str(tmp_path / 'run000.csv')!r}) as tmp:\n"
              "    tmp.write_text('half a table'); os.kill(os.getpid(), 9)\n")
    subprocess.run([sys.executable, "-c", killer], cwd=Path(__file__).parents[1], check=False)
    left = [p.name for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(".run000.csv.") and left[0].endswith(".tmp.csv")
    kept = ["run000.csv.bak", ".hidden", "notes.tmp", "run001.gsd"]
    for name in kept:
        (tmp_path / name).write_text("mine")
    with OutputLock(tmp_path, "test"):
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted([LOCK_NAME, *kept])


def test_an_internal_error_prints_one_sentence_and_saves_the_traceback(bad_files, tmp_path,
                                                                       monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("an unexpected failure deep inside")

    monkeypatch.setattr(detect_cli, "measure_scan", boom)
    out = tmp_path / "o"
    code, _, err = _call("detect", [bad_files / "scan.png", "--out", out])
    assert code == 1 and "Traceback" not in err
    line = err.strip().splitlines()[-1]
    assert "internal error (RuntimeError: an unexpected failure deep inside)" in line
    saved = Path(line.split("the full traceback is in ")[1].split(";")[0])
    assert saved.parent == out and "Traceback" in saved.read_text()
    assert "boom" in saved.read_text()


# --------------------------------------------------------------------------
# Ctrl-C and kills at a random moment after the first checkpoint
# --------------------------------------------------------------------------
INTERRUPT_ARGS = ["--schedule", "4@0.03,8@0.007", "--material", "B", "--n", "600", "--seed",
                  "3", "--checkpoint-every", "2", "--no-progress"]


def _simulate(out: Path, *extra) -> list[str]:
    return [sys.executable, "-m", "granular.cli", *INTERRUPT_ARGS, *extra, "--out", str(out)]


def _reproducible(out: Path) -> dict:
    """Every output file but the wall-clock ones; simulate.json without its command line."""
    files = {}
    for p in sorted(out.iterdir()):
        if "timing" in p.name:
            continue
        if p.name == "simulate.json":
            meta = json.loads(p.read_text())
            meta.pop("command")
            files[p.name] = meta
        else:
            files[p.name] = p.read_bytes()
    return files


def _ctrl_c_reaches_it() -> None:
    """In the child: SIGINT at its default, as in a terminal.

    A test run started in the background of a non-interactive shell inherits
    SIGINT ignored, and Python then keeps ignoring it (rightly: a command
    started that way is not meant to be stopped by Ctrl-C).
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _stop_after_first_checkpoint(proc, out: Path, sig, delay: float) -> bool:
    ckpt = sorted(out.glob("run*.checkpoint.npz"))
    deadline = time.monotonic() + 180
    while not ckpt and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
        ckpt = sorted(out.glob("run*.checkpoint.npz"))
    time.sleep(delay)
    if proc.poll() is not None:
        return False
    proc.send_signal(sig)
    return True


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    subprocess.run(_simulate(out), check=True, capture_output=True, timeout=600)
    return _reproducible(out)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=["ctrl-c", "sigterm", "kill"])
def test_interrupt_at_a_random_moment_then_rerun_gives_every_file_byte_for_byte(
        sig, uninterrupted, tmp_path):
    rng = np.random.default_rng(14 + int(sig))
    for attempt in range(5):  # a delay past the end of the run is drawn again, shorter
        out = tmp_path / f"run{attempt}"
        proc = subprocess.Popen(_simulate(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, preexec_fn=_ctrl_c_reaches_it)
        stopped = _stop_after_first_checkpoint(proc, out, sig, rng.uniform(0, 0.4 / (attempt + 1)))
        _, err = proc.communicate(timeout=120)
        # a signal sent while the process was alive but already past its work (its last
        # file written) has nothing to interrupt: that attempt is drawn again
        stopped = stopped and not (out / "simulate.json").exists()
        if stopped:
            break
    assert stopped, "the run always finished before it could be interrupted"
    if sig in (signal.SIGINT, signal.SIGTERM):
        assert proc.returncode == 130, err
        assert "simulate: interrupted; the finished runs and the checkpoints" in err
        assert "rerun the same command to resume" in err and "Traceback" not in err
    assert not (out / LOCK_NAME).exists() or sig == signal.SIGKILL
    done = subprocess.run(_simulate(out), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert _reproducible(out) == uninterrupted


@pytest.mark.parametrize("argv", ["None", "[]"])
def test_a_signal_after_the_exit_code_is_decided_changes_nothing(argv):
    """From the shell (argv None) the code stands; as a function call, signals are the caller's."""
    code = ("import os, signal, sys, time\n"
            "from compare.command_line import run_command\n"
            f"rc = run_command('t', lambda cmd, argv: 0, {argv})\n"
            "os.kill(os.getpid(), signal.SIGINT); os.kill(os.getpid(), signal.SIGTERM)\n"
            "time.sleep(0.5)\n"
            "sys.exit(rc)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=Path(__file__).parents[1], preexec_fn=_ctrl_c_reaches_it,
                          timeout=60)
    if argv == "None":
        assert done.returncode == 0 and done.stderr == "", done.stderr
    else:  # the default handlers again: the interpreter dies of the signal or the Ctrl-C
        assert done.returncode != 0


def test_an_error_raised_while_an_interrupt_unwinds_is_the_interrupt(capsys, tmp_path):
    """Ctrl-C inside threading.Condition.wait can surface as "release unlocked lock"
    raised from the KeyboardInterrupt (a Dask gather): exit 130 with the interrupt's
    sentence, not an internal error; the same error raised from another one stays an
    internal error (exit 1)."""

    def raised_while(handled):
        def body(cmd, argv):
            cmd.out = tmp_path  # where an internal error's traceback goes
            cmd.on_interrupt = "the checkpoints are kept"
            try:
                raise handled
            except BaseException:
                raise RuntimeError("release unlocked lock")  # noqa: B904 (the case itself)
        return body

    assert run_command("simulate", raised_while(ValueError("x")), ["x"]) == 1
    assert "internal error" in capsys.readouterr().err
    assert run_command("simulate", raised_while(KeyboardInterrupt()), ["x"]) == 130
    err = capsys.readouterr().err
    assert "simulate: interrupted; the checkpoints are kept." in err and "internal" not in err


def test_ctrl_c_stops_the_dask_workers_and_keeps_the_checkpoints(tmp_path):
    for attempt in range(3):  # a Ctrl-C that lands after the last file is drawn again
        out = tmp_path / f"ens{attempt}"
        args = _simulate(out, "--runs", "2", "--workers", "2")
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, start_new_session=True,
                                preexec_fn=_ctrl_c_reaches_it)
        stopped = _stop_after_first_checkpoint(proc, out, signal.SIGINT, 0.05 / (attempt + 1))
        if stopped:
            os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C reaches the whole group
        try:
            _, err = proc.communicate(timeout=60)  # the workers do not run on to the end
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
        stopped = stopped and not (out / "simulate.json").exists()
        if stopped:
            break
    assert stopped, "the ensemble finished before it could be interrupted"
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "rerun the same command to resume" in err
    assert list(out.glob("run*.checkpoint.npz")) or list(out.glob("run*.json"))


# --------------------------------------------------------------------------
# images the reader refuses in one sentence, and a TIFF without resolution tags
# --------------------------------------------------------------------------
def _png(width: int, height: int, data: bytes) -> bytes:
    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(data))
            + chunk(b"IEND", b""))


@pytest.mark.parametrize(("name", "content", "fragment"), [
    ("huge.png", _png(40000, 40000, b"\0" * 64), "above the 1.07-gigapixel limit"),
    ("truncated.png", _png(100, 100, b"\0" * 50), "libpng error: Not enough image data"),
])
def test_detect_refuses_an_unreadable_image_in_one_sentence_without_stray_lines(
        tmp_path, capfd, name, content, fragment):
    (tmp_path / name).write_bytes(content)
    code = detect_cli.main([str(tmp_path / name), "--out", str(tmp_path / "o"), "--no-progress"])
    err = capfd.readouterr().err  # file descriptor 2: what C libraries print, too
    assert code == 1
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"detect: error: {tmp_path / name}"), err
    assert fragment in lines[0]


def test_a_tiff_without_resolution_tags_gets_the_default_dpi(tmp_path):
    grey = read_scan(SCAN)
    Image.fromarray(grey).save(tmp_path / "nodpi.tif")  # Pillow reads it back as "1 dpi"
    assert Image.open(tmp_path / "nodpi.tif").info.get("dpi") == (1, 1)
    assert file_dpi(tmp_path / "nodpi.tif") is None
    Image.fromarray(grey).save(tmp_path / "dpi.tif", dpi=(600, 600))
    assert file_dpi(tmp_path / "dpi.tif") == 600.0
    code, _, err = _call("detect", [tmp_path / "nodpi.tif", "--diameter-mm", "5",
                                      "--out", tmp_path / "o"])
    assert code == 0, err
    meta = json.loads((tmp_path / "o" / "nodpi.json").read_text())
    assert meta["dpi"] == 600.0 and meta["dpi_source"] == "default"


def test_a_closed_output_pipe_ends_quietly(tmp_path):
    """``detect a.png b.png | head -c 0``: no traceback, no message, exit 1."""
    scans = [ROOT / "fixtures" / "scans" / f
             for f in ("dark_5mm_600dpi.png", "wall_6mm_600dpi.png")]
    cmd = (f"{shlex.quote(sys.executable)} -m imaging.cli {' '.join(map(str, scans))} "
           f"--out {tmp_path / 'o'} --no-progress | head -c 0; exit ${{PIPESTATUS[0]}}")
    res = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=120)
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    assert "Exception ignored" not in res.stderr, res.stderr


@pytest.mark.parametrize("damage", ["run000.gsd", "run000.json", "run000.csv"])
def test_a_damaged_file_of_an_earlier_run_exits_1_naming_it(tmp_path, damage):
    out = tmp_path / "o"
    args = ["--taps", "1", "--n", N_SMALL, "--seed", "1", "--no-progress", "--out", out]
    assert _call("simulate", args)[0] == 0
    (out / damage).write_text("{ damaged")
    code, _, err = _call("simulate", args)
    line = err.strip().splitlines()[-1]
    assert code == 1 and "Traceback" not in err, err
    assert line.startswith("simulate: error: ") and "--overwrite" in line
    assert _call("simulate", [*args, "--overwrite"])[0] == 0  # the way out it names works


def test_a_damaged_checkpoint_exits_1_naming_it(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "run000.checkpoint.npz").write_bytes(b"PK\x03\x04 truncated")
    code, _, err = _call("simulate", ["--taps", "1", "--n", N_SMALL, "--no-progress",
                                      "--out", out])
    assert code == 1 and f"{out / 'run000.checkpoint.npz'} is not a readable" in err


def test_a_scan_of_another_dpi_without_a_header_gets_a_hint_naming_dpi(tmp_path):
    """A 300-dpi scan saved without its resolution is read at the 600-dpi default."""
    grey = read_scan(ROOT / "fixtures" / "scans" / "lowres_4mm_300dpi.png")
    Image.fromarray(grey).save(tmp_path / "nohdr.png")  # no pHYs chunk
    assert file_dpi(tmp_path / "nohdr.png") is None
    code, _, err = _call("detect", [tmp_path / "nohdr.png", "--out", tmp_path / "o",
                                    "--no-progress"])
    assert code == 1
    line = err.strip().splitlines()[-1]
    assert "pass the scan's --dpi" in line and "300" in line.split("usual settings there")[1]
    args = [tmp_path / "nohdr.png", "--dpi", "300", "--out", tmp_path / "o"]
    assert _call("detect", args)[0] == 0  # the hint works


def test_a_nominal_diameter_too_large_for_the_disks_warns(tmp_path):
    """--diameter-mm 4.4 on 4 mm disks: ρ at the nominal d above close packing is said."""
    code, out, _ = _call("detect", [ROOT / "fixtures" / "scans" / "demo_4mm_600dpi.png",
                                    "--diameter-mm", "4.4", "--out", tmp_path, "--no-progress"])
    assert code == 0
    assert "exceeds hexagonal close packing" in out and ".;" not in out
    meta = json.loads((tmp_path / "demo_4mm_600dpi.json").read_text())
    assert any("close packing" in w for w in meta["warnings"])
