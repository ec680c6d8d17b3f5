"""The ``simulate`` command: compaction runs, density matching, ensembles.

Examples
--------
A compaction run of 100 taps at ξ = 3 %::

    simulate --taps 100 --xi 0.03 --material B --n 1000 --seed 1 --out out/run

The memory-effect protocol of paper Fig. 4 (30 taps at 3 %, then 0.5 %)::

    simulate --schedule 30@0.03,70@0.005 --out out/memory

A packing at ρ = 0.829 ± 0.003 (material B, ξ = 3 %, N = 1000 by default)::

    simulate --match-density 0.829

Ten independent runs on a local Dask cluster of 2 workers, or on a cluster::

    simulate --taps 500 --runs 10 --workers 2 --out out/ens
    simulate --taps 5000 --runs 80 --scheduler-file ~/scheduler.json --out /scratch/ens

Outputs in ``--out`` (spec §8): per run ``runNNN.gsd`` (saved packings,
HOOMD schema), ``runNNN.csv`` (tap, xi, rho, events), ``runNNN.timing.csv`` (the
wall-clock seconds of each tap) and ``runNNN.json`` (parameters, version,
seeds, result), plus ``simulate.json`` for the whole command and
``simulate.timing.json`` (its wall-clock times). Rerunning the same command
after an interruption resumes from the checkpoints (``runNNN.checkpoint.npz``)
and gives the same files bit for bit, all but the two timing files; rerunning
a finished command only reports it. One command at a time owns ``--out``.

Exit codes (``compare.command_line``): 0 success; 1 a ``--match-density``
target was not reached within ``--max-taps`` (the closest ρ and a hint are
printed), a file that cannot be read or written, or ``--out`` in use by
another command; 2 usage error; 130 interrupted (Ctrl-C: checkpoints are kept,
rerun the same command to resume).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

from compare.command_line import (
    EXIT_FAILED,
    EXIT_OK,
    Command,
    FileProblem,
    OutputLock,
    Parser,
    add_common_options,
    prepare_output_dir,
    run_command,
    tally_line,
)
from compare.config import HEX_CLOSE_PACKING
from compare.fileio import UnreadableFileError, atomic_write_text
from compare.provenance import DISTRIBUTION, package_version
from compare.regions import too_few_disks_reason
from granular import config as granular_config
from granular import ensemble, runspec
from granular.material import material_params
from granular.runner import TapProgress, execute
from granular.runspec import RunSpec
from granular.runstore import OutputConflictError, RunResult, check_output
from granular.schedule import Schedule
from granular.tapping import not_reached_hint, not_reached_message

__all__ = ["build_parser", "main"]

#: Default output directory of ``simulate`` (ours).
DEFAULT_OUT = "out/simulate"
#: Default number of taps of a compaction run without ``--taps``/``--schedule`` (ours).
DEFAULT_TAPS = 100
#: File holding the command-level summary.
SUMMARY_NAME = "simulate.json"
#: The wall-clock times of the whole command (not reproducible, so kept apart).
TIMING_NAME = "simulate.timing.json"
#: Glob patterns of the files ``--overwrite`` removes.
_OUTPUT_GLOBS = ("run[0-9][0-9][0-9].*", ".run[0-9][0-9][0-9].gsd*.partial", SUMMARY_NAME,
                 TIMING_NAME)


def build_parser() -> argparse.ArgumentParser:
    """The ``simulate`` argument parser."""
    p = Parser(
        prog="simulate",
        description=(
            "Tap a 2D packing of frictional inelastic disks (Zivkovic et al. 2011): "
            "compaction runs, packings at a target density, independent ensembles."
        ),
        epilog="Exit codes: 0 ok; 1 --match-density target not reached, a file that cannot "
               "be read or written, or --out in use by another command; 2 usage error; "
               "130 interrupted (rerun the same command to resume).",
        allow_abbrev=False,
    )
    mode = p.add_argument_group("what to run (default: --taps 100 --xi 0.03)")
    mode.add_argument("--taps", type=int, help="number of taps at constant --xi (default 100)")
    mode.add_argument("--xi", type=float,
                      help="expansion factor as a fraction, 0.03 for 3 %% (default 0.03)")
    mode.add_argument("--schedule", metavar="TAPS@XI,...",
                      help="taps per expansion factor, e.g. 30@0.03,70@0.005")
    mode.add_argument("--match-density", type=float, metavar="RHO",
                      help="tap at --xi until |rho - RHO| <= --tolerance and save that packing")
    mode.add_argument("--tolerance", type=float,
                      help=f"match tolerance on rho (default {runspec.DEFAULT_TOLERANCE})")
    mode.add_argument("--max-taps", type=int,
                      help=f"give up matching after this many taps "
                           f"(default {runspec.DEFAULT_MAX_TAPS})")
    mode.add_argument("--max-attempts", type=int,
                      help="fresh initial states tried when a tap jumps over the tolerance "
                           f"window (default {runspec.DEFAULT_MAX_ATTEMPTS})")
    sysg = p.add_argument_group("system")
    sysg.add_argument("--material", default="B", type=str.upper, choices=["A", "B"],
                      help="A: eps0=0.6, mu=0.4; B: eps0=0.9, mu=0.2 (default B)")
    sysg.add_argument("--n", type=int, default=runspec.DEFAULT_N,
                      help=f"number of disks (default {runspec.DEFAULT_N})")
    sysg.add_argument("--seed", type=int, default=0,
                      help="root seed; run i uses SeedSequence(seed).spawn child i (default 0)")
    outg = p.add_argument_group("output")
    add_common_options(outg, out_default=DEFAULT_OUT,
                       out_help="output directory of the runs' files")
    outg.add_argument("--save-every", type=int, default=runspec.DEFAULT_SAVE_EVERY,
                      metavar="K",
                      help="save every K-th packing to the GSD file; tap 0, the last tap and "
                           "a matched packing always (default 1)")
    outg.add_argument("--checkpoint-every", type=int, metavar="C",
                      default=runspec.DEFAULT_CHECKPOINT_EVERY,
                      help=f"checkpoint every C taps (default {runspec.DEFAULT_CHECKPOINT_EVERY})")
    outg.add_argument("--overwrite", action="store_true",
                      help="delete earlier results in DIR instead of resuming/reporting them")
    par = p.add_argument_group("parallel runs (Dask)")
    par.add_argument("--runs", type=int, default=1, metavar="R",
                     help="independent runs (default 1)")
    par.add_argument("--workers", type=int, metavar="W",
                     help="worker processes of the local Dask cluster (default: min(R, CPUs))")
    par.add_argument("--scheduler-address", metavar="ADDR",
                     help="use a running Dask scheduler, e.g. tcp://host:8786 "
                          "(also $DASK_SCHEDULER_ADDRESS)")
    par.add_argument("--scheduler-file", metavar="FILE",
                     help="use a running Dask scheduler described by this scheduler file")
    return p


def _validate(p: argparse.ArgumentParser, a: argparse.Namespace) -> RunSpec:
    """Check the arguments; return the spec of run 0 (usage errors exit 2)."""
    match = a.match_density is not None
    if a.schedule is not None and (a.taps is not None or a.xi is not None):
        p.error("--schedule sets xi for every tap, so it cannot be combined with --taps or --xi")
    if match and (a.taps is not None or a.schedule is not None):
        p.error("--match-density taps until the target is reached (at most --max-taps), so it "
                "cannot be combined with --taps or --schedule")
    if not match and (a.tolerance is not None or a.max_taps is not None
                      or a.max_attempts is not None):
        p.error("--tolerance, --max-taps and --max-attempts only apply with --match-density")
    if a.scheduler_address and a.scheduler_file:
        p.error("give either --scheduler-address or --scheduler-file, not both")
    if a.workers is not None and (a.scheduler_address or a.scheduler_file):
        p.error("--workers sizes the local cluster and cannot be combined with "
                "--scheduler-address or --scheduler-file")
    for name, lo in (("n", 2), ("runs", 1), ("save_every", 1), ("checkpoint_every", 1),
                     ("taps", 1), ("max_taps", 1), ("max_attempts", 1), ("workers", 1)):
        v = getattr(a, name)
        if v is not None and v < lo:
            p.error(f"--{name.replace('_', '-')} must be an integer >= {lo}, got {v}")
    if not 0 <= a.seed <= runspec.SEED_MAX:
        p.error(f"--seed must be an integer in [0, 2**63 - 1], got {a.seed}")
    if a.xi is not None and not (math.isfinite(a.xi) and 0 < a.xi < 1):
        p.error(f"--xi must be a fraction in (0, 1), e.g. 0.03 for 3 %, got {a.xi}")
    if match and not (math.isfinite(a.match_density) and 0 < a.match_density < 1):
        p.error(f"--match-density must be a packing fraction in (0, 1), e.g. 0.829, "
                f"got {a.match_density}")
    if a.tolerance is not None and not (math.isfinite(a.tolerance) and 0 < a.tolerance < 1):
        p.error(f"--tolerance must be a positive density difference below 1, got {a.tolerance}")
    if a.scheduler_file is not None and not Path(a.scheduler_file).is_file():
        p.error(f"--scheduler-file {a.scheduler_file} does not exist")
    too_few = too_few_disks_reason(a.n, float(granular_config.DIAMETER),
                                   float(granular_config.PERIOD))
    if too_few:
        p.error(f"--n {a.n}: {too_few}")
    xi = runspec.DEFAULT_XI if a.xi is None else a.xi
    common = dict(n=a.n, material=material_params(a.material), seed=a.seed,
                  save_every=a.save_every)
    try:
        if match:
            return RunSpec(
                target=a.match_density, xi=xi,
                tolerance=runspec.DEFAULT_TOLERANCE if a.tolerance is None else a.tolerance,
                max_taps=runspec.DEFAULT_MAX_TAPS if a.max_taps is None else a.max_taps,
                max_attempts=(runspec.DEFAULT_MAX_ATTEMPTS if a.max_attempts is None
                              else a.max_attempts),
                **common)
        if a.schedule is not None:
            schedule = Schedule.parse(a.schedule)
        else:
            schedule = Schedule.constant(DEFAULT_TAPS if a.taps is None else a.taps, xi)
        return RunSpec(schedule=schedule, **common)
    except ValueError as exc:
        p.error(f"--schedule: {exc}" if a.schedule is not None else str(exc))
    raise AssertionError("unreachable")  # pragma: no cover


def _overwrite(out: Path) -> None:
    for pattern in _OUTPUT_GLOBS:
        for f in out.glob(pattern):
            if f.is_file():
                f.unlink()
            elif f.is_dir():  # pragma: no cover - we never create directories there
                shutil.rmtree(f)


def _describe(spec: RunSpec, res: RunResult, out: Path) -> str:
    t = res.table
    gsd = out / res.files.get("trajectory", f"run{spec.run_index:03d}.gsd")
    note = " (finished earlier; loaded)" if res.from_files else (
        f" (resumed from tap {res.resumed_from})" if res.resumed_from is not None else "")
    head = f"run {spec.run_index}{note}: "
    if spec.mode == "match":
        if res.matched is not None:
            m = res.matched
            return (f"{head}matched rho = {m['rho']:.4f} at tap {m['tap']} of attempt "
                    f"{m['attempt']} (target {spec.target} ± {spec.tolerance}); the packing is "
                    f"the last frame of {gsd}")
        return head + not_reached_message(spec, res)
    return (f"{head}{int(t['tap'].iloc[-1])} taps, rho {t['rho'].iloc[0]:.4f} -> "
            f"{t['rho'].iloc[-1]:.4f}, {int(t['events'].sum())} events, "
            f"{t['seconds'].sum():.1f} s; {gsd}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``simulate``; returns the exit code (0, 1, 2 or 130)."""
    return run_command("simulate", _main, argv)


def _main(cmd: Command, argv: list[str] | None) -> int:
    p = build_parser()
    a = p.parse_args(argv)
    spec0 = _validate(p, a)
    specs = ensemble.ensemble_specs(spec0, a.runs)
    out = prepare_output_dir(a.out)
    cmd.out = out
    with OutputLock(out, "simulate"):
        return _run(cmd, p, a, spec0, specs, out, argv)


def _execute_all(a, spec0, specs, out: Path, external: bool, progress: bool) -> list:
    """Run (or resume, or load) every run: on Dask for several runs, else in this process."""
    if a.runs > 1 or external:
        return ensemble.run_ensemble(
            specs, out,
            workers=None if external else (a.workers or min(a.runs, os.cpu_count() or 1)),
            scheduler_address=a.scheduler_address, scheduler_file=a.scheduler_file,
            checkpoint_every=a.checkpoint_every, progress=progress,
            keep_packings=False)
    bar = TapProgress(spec0.total_taps, desc="run 0") if progress else None
    try:
        return [execute(spec0, out, checkpoint_every=a.checkpoint_every, progress=bar,
                        keep_packings=False)]
    finally:
        if bar is not None:
            bar.close()


def _run(cmd, p, a, spec0, specs, out, argv) -> int:
    if a.overwrite:
        _overwrite(out)
    try:
        for s in specs:
            check_output(s, out)
    except OutputConflictError as exc:
        p.error(f"{exc.reason}; pass --overwrite to replace it or choose another --out")
    except UnreadableFileError as exc:  # a damaged record or checkpoint of an earlier run
        raise FileProblem(f"{exc} Pass --overwrite to start afresh, or choose another "
                          "--out.") from None
    if spec0.mode == "match" and spec0.target > HEX_CLOSE_PACKING:
        print(f"simulate: warning: {not_reached_hint(spec0, None)}; tapping anyway "
              f"up to --max-taps {spec0.max_taps}.", file=sys.stderr)
    progress = not (a.no_progress or a.quiet)
    cmd.on_interrupt = (f"the finished runs and the checkpoints (every {a.checkpoint_every} "
                        f"taps) are kept in {out}; rerun the same command to resume")
    external = bool(a.scheduler_address or a.scheduler_file
                    or os.environ.get(ensemble.SCHEDULER_ENV))
    t0 = time.perf_counter()
    try:
        results = _execute_all(a, spec0, specs, out, external, progress)
    except UnreadableFileError as exc:  # a damaged file of a finished run
        raise FileProblem(f"{exc} Pass --overwrite to start afresh, or choose another "
                          "--out.") from None
    wall = time.perf_counter() - t0
    summary = {
        "command": ["simulate", *(sys.argv[1:] if argv is None else argv)],
        "package": DISTRIBUTION,
        "version": package_version(),
        "params": {k: v for k, v in spec0.params().items() if k != "run_index"},
        "runs": a.runs,
        "seeds": [r.seeds for r in results],
        "results": [{"run_index": s.run_index, **r.summary(), "files": r.files}
                    for s, r in zip(specs, results, strict=True)],
        "timing": TIMING_NAME,
    }
    timing = {"wall_seconds": wall,
              "run_seconds": [float(r.table["seconds"].sum()) for r in results]}
    atomic_write_text(out / TIMING_NAME, json.dumps(timing, indent=2, sort_keys=True) + "\n")
    atomic_write_text(out / SUMMARY_NAME, json.dumps(summary, indent=2, sort_keys=True) + "\n")
    failed = 0
    for s, r in zip(specs, results, strict=True):
        line = _describe(s, r, out)
        if s.mode == "match" and r.matched is None:
            failed += 1
            print(f"simulate: {line}", file=sys.stderr)
        else:
            print(line)
    if len(specs) > 1:
        print(tally_line("simulate", len(specs) - failed, failed, "runs"))
    return EXIT_FAILED if failed else EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
