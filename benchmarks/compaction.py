"""Compaction curves ρ(t) and tapping speed (issue 5 validation; not a test).

Runs the tapping protocol for both materials at ξ = 0.7 % and 3 % (N = 1000 by
default), several independent runs each through Dask, and prints

1. speed: seconds per tap and taps per second on one core (N, material B,
   ξ = 3 %), after JIT warm-up;
2. scaling: R runs of a few taps on a LocalCluster with 1 worker and with
   ``--workers`` workers; the ratio is measured against the 1-worker baseline
   of the same invocation;
3. the compaction table ⟨ρ⟩(t) ± standard error over runs, with the paper's
   expectations next to it (Živković et al. 2011 §2-§3 and Arsenović et al.
   2006): B denser than A after the same taps; ξ = 3 % compacts faster at
   first; B at 3 % near ρ ≈ 0.83 after 2 taps; steady states for ξ < 3 % above
   ≈ 0.86. Disagreement is reported, not tuned away.

It writes ``compaction.png`` (ρ vs log t, and seconds per tap) into ``--out``,
and each run's files (``runNNN.gsd/.csv/.json``) into per-case directories:
a rerun with the same arguments reuses the finished runs (their recorded
seconds per tap are reported again) and resumes interrupted ones.

Example (the default; see ``--help`` for the knobs). Measured cost on the
2-core build machine: ~1.6 CPU s per tap summed over the four cases at
N = 1000, so the default (200 taps x 3 runs) is ~8 min of compaction on 2 idle
cores plus ~1 min of speed and scaling; ``--taps 100 --runs 2`` takes ~3 min::

    .venv/bin/python benchmarks/compaction.py --n 1000 --taps 200 --runs 3 --workers 2
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from compare import provenance
from granular import ensemble, runner, runspec
from granular.schedule import Schedule

CASES = [("A", 0.03), ("B", 0.03), ("A", 0.007), ("B", 0.007)]
REPORT_TAPS = (0, 1, 2, 3, 5, 10, 20, 50, 100, 200, 300, 500, 1000, 2000, 5000)


def _parser():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=1000, help="disks (default 1000)")
    p.add_argument("--taps", type=int, default=200, help="taps per run (default 200)")
    p.add_argument("--runs", type=int, default=3, help="runs per case (default 3)")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="Dask workers (default 2)")
    p.add_argument("--seed", type=int, default=2011)
    p.add_argument("--speed-taps", type=int, default=10,
                   help="taps timed for the single-core speed figure (default 10)")
    p.add_argument("--scaling-runs", type=int, default=10, help="runs of the scaling test")
    p.add_argument("--scaling-taps", type=int, default=3, help="taps per scaling run")
    p.add_argument("--skip-speed", action="store_true")
    p.add_argument("--skip-scaling", action="store_true")
    p.add_argument("--skip-compaction", action="store_true")
    p.add_argument("--out", default="out/bench-compaction", help="output directory")
    return p


def _spec(n, material, xi, taps, seed, run_index=0):
    return runspec.RunSpec(n=n, material=material.material_params(material),
                           schedule=Schedule.constant(taps, xi), seed=seed,
                           run_index=run_index, save_every=max(taps, 1))


def speed(args):
    print(f"\n== speed: N = {args.n}, material B, xi = 3 %, one core ==")
    t0 = time.perf_counter()
    runner.execute(_spec(64, "B", 0.03, 1, args.seed), keep_packings=False)
    print(f"JIT warm-up (N = 64, 1 tap, incl. cache load/compile): "
          f"{time.perf_counter() - t0:.1f} s")
    res = runner.execute(_spec(args.n, "B", 0.03, args.speed_taps, args.seed),
                          keep_packings=False)
    t = res.table
    taps = t[t.tap > 0]
    med = float(taps.seconds.median())
    print(f"initial settle (tap 0): {t.seconds.iloc[0]:.2f} s, {int(t.events.iloc[0])} events")
    print(f"taps 1-{args.speed_taps}: median {med:.3f} s/tap "
          f"(min {taps.seconds.min():.3f}, max {taps.seconds.max():.3f}), "
          f"median {int(taps.events.median())} events/tap, "
          f"{taps.events.sum() / taps.seconds.sum():.3g} events/s")
    print(f"=> {1 / med:.2f} taps/s per core (goal >= 2)")
    return med


def scaling(args):
    print(f"\n== scaling: {args.scaling_runs} runs x {args.scaling_taps} taps, N = {args.n}, "
          f"B, xi = 3 % ==")
    specs = ensemble.ensemble_specs(_spec(args.n, "B", 0.03, args.scaling_taps, args.seed + 1),
                                    args.scaling_runs)
    walls, busy = {}, {}
    for w in sorted({1, args.workers}):
        with ensemble.connect(workers=w) as client:
            client.run(_warm)  # JIT/cache load on every worker, outside the timing
            cpu0 = client.run(time.process_time)
            t0 = time.perf_counter()
            ensemble.run_ensemble(specs, client=client, progress=False, keep_packings=False)
            walls[w] = time.perf_counter() - t0
            cpu1 = client.run(time.process_time)
        busy[w] = sum(cpu1[k] - cpu0[k] for k in cpu1)
        print(f"{w} worker(s): {walls[w]:.1f} s wall, workers busy {busy[w]:.1f} CPU s "
              f"(utilisation {busy[w] / (walls[w] * w):.0%} of {w} core(s))")
    if args.workers > 1:
        print(f"=> speed-up {walls[1] / walls[args.workers]:.2f}x on {args.workers} workers "
              f"vs 1 (goal >= 1.8x on 2); utilisation below ~95 % means the cores were "
              f"shared with other processes (load average {os.getloadavg()[0]:.1f})")
    return walls


def _warm():
    runner.execute(_spec(64, "B", 0.03, 1, 0), keep_packings=False)


def compaction(args):
    print(f"\n== compaction: N = {args.n}, {args.taps} taps, {args.runs} runs per case, "
          f"{args.workers} workers ==")
    out = Path(args.out)
    tables = {}
    t0 = time.perf_counter()
    with ensemble.connect(workers=args.workers) as client:
        for mat, xi in CASES:
            specs = ensemble.ensemble_specs(_spec(args.n, mat, xi, args.taps, args.seed),
                                            args.runs)
            res = ensemble.run_ensemble(specs, out / f"{mat}-xi{xi:g}", client=client,
                                        progress=sys.stderr.isatty(), keep_packings=False)
            tables[(mat, xi)] = res
            print(f"  {mat}, xi = {xi:g}: done ({time.perf_counter() - t0:.0f} s so far)",
                  flush=True)
    return tables


def report(args, tables):
    rows = [t for t in REPORT_TAPS if t <= args.taps]
    head = "tap  " + "  ".join(f"{m} {xi * 100:.1f}%".rjust(15) for m, xi in CASES)
    print("\n<rho>(t) +- standard error over runs\n" + head)
    mean = {}
    for case, res in tables.items():
        rho = np.array([r.table.rho.to_numpy() for r in res])  # (runs, taps + 1)
        mean[case] = (rho.mean(axis=0), rho.std(axis=0, ddof=1) / math.sqrt(len(res))
                      if len(res) > 1 else np.zeros(rho.shape[1]))
    for t in rows:
        cells = [f"{mean[c][0][t]:.4f}+-{mean[c][1][t]:.4f}".rjust(15) for c in CASES]
        print(f"{t:>4} " + "  ".join(cells))
    print("\nseconds per tap (mean over taps >= 1 and runs), events per tap")
    for case, res in tables.items():
        sec = np.concatenate([r.table.seconds.to_numpy()[1:] for r in res])
        ev = np.concatenate([r.table.events.to_numpy()[1:] for r in res])
        print(f"  {case[0]} {case[1] * 100:.1f}%: {sec.mean():.3f} s/tap "
              f"(median {np.median(sec):.3f}), {ev.mean():.3g} events/tap")

    last = args.taps
    tail = slice(max(1, last - max(10, last // 5)), last + 1)  # last 20 % of taps
    plateau = {c: float(mean[c][0][tail].mean()) for c in CASES}
    print("\npaper expectations vs this run")
    for xi in (0.03, 0.007):
        a, b = plateau[("A", xi)], plateau[("B", xi)]
        print(f"  B denser than A at xi = {xi * 100:.1f}% (mean of last taps): "
              f"A {a:.4f}, B {b:.4f} -> {'yes' if b > a else 'NO'}")
    if last >= 5:
        for m in "AB":
            f3, f07 = mean[(m, 0.03)][0][5], mean[(m, 0.007)][0][5]
            print(f"  3 % compacts faster at first ({m}, rho at tap 5): 3 % {f3:.4f}, "
                  f"0.7 % {f07:.4f} -> {'yes' if f3 > f07 else 'NO'}")
    if last >= 2:
        b2 = mean[("B", 0.03)][0][2]
        print(f"  B at 3 % after 2 taps near 0.83: {b2:.4f} "
              f"({'yes' if abs(b2 - 0.83) < 0.01 else 'NO'}, |diff| = {abs(b2 - 0.83):.4f})")
    for m in "AB":
        s = plateau[(m, 0.007)]
        print(f"  steady state at 0.7 % above 0.86 ({m}, mean of taps {tail.start}-{last}): "
              f"{s:.4f} -> {'yes' if s > 0.86 else 'NO'}"
              + ("" if last >= 1000 else " (run may be far from steady state)"))
    _plot(args, tables, mean)


def _plot(args, tables, mean):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from compare.fileio import atomic_path

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    for case in CASES:
        m, e = mean[case]
        t = np.arange(len(m))
        label = f"{case[0]}, ξ = {case[1] * 100:.1f} %"
        ax.plot(t[1:], m[1:], label=label)
        ax.fill_between(t[1:], (m - e)[1:], (m + e)[1:], alpha=0.25)
        sec = np.array([r.table.seconds.to_numpy() for r in tables[case]]).mean(axis=0)
        bx.plot(t[1:], sec[1:], label=label, lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("t (taps)")
    ax.set_ylabel("ρ")
    ax.set_title(f"N = {args.n}, {args.runs} runs per case")
    ax.legend()
    bx.set_xlabel("t (taps)")
    bx.set_ylabel("wall seconds per tap")
    bx.set_xscale("log")
    fig.tight_layout()
    target = Path(args.out) / "compaction.png"
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=120)
    print(f"\nplot: {target}")


def main(argv=None):
    args = _parser().parse_args(argv)
    print(f"machine: {os.cpu_count()} CPUs; granular-compaction {provenance.package_version()}")
    if not args.skip_speed:
        speed(args)
    if not args.skip_scaling:
        scaling(args)
    if not args.skip_compaction:
        report(args, compaction(args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
