"""What the rest rule's balance test does to the packings (issue 15 item 3; not a test).

Runs ``--runs`` tapping runs of ``--taps`` taps at ξ = ``--xi`` for materials A
and B (N = ``--n``) with the engine on ``sys.path`` (run it once from this
worktree and once from a checkout without the balance test, e.g. with
``PYTHONPATH``), and prints per material and tap 0, 2 and the last tap:

* ρ (spec §5) mean ± standard error over runs;
* ⟨ζ⟩ and the spread σ_ζ of P(ζ) (valid Voronoi cells, ``compare.Packing``)
  mean ± standard error over runs;
* the fraction of disks with fewer than two contacts (gap ≤ 1e-2 d, bed disks
  and floor count) and the fraction without support (no contact with the floor,
  a bed disk or a lower disk), from the final positions alone
  (``validation.settled.contact_analysis``), summed over runs;
* settle wall seconds and events per tap (median over runs and taps >= 1).

It writes the numbers as JSON to ``--json`` when given.

Usage::

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python benchmarks/stability_effect.py \
        --n 1000 --runs 4 --taps 20 --json out/stability-after.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

import granular
from compare.packing_record import packing_from_arrays
from granular import tapping
from validation.settled import contact_analysis


def _mean_err(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    err = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
    return float(v.mean()), err


def measure(material: str, n: int, runs: int, taps: int, xi: float, seed: int) -> dict:
    """Tap ``runs`` runs and collect ρ, P(ζ) moments, contacts and costs per tap."""
    report_taps = sorted({0, 2, taps})
    rows = {t: {"rho": [], "zeta_mean": [], "zeta_std": [], "lt2": 0, "unsup": 0, "n": 0}
            for t in report_taps}
    secs, events = [], []
    for r in range(runs):
        res = tapping.run(f"{taps}@{xi}", n=n, material=material, seed=seed, run_index=r,
                          save_every=1)
        tab = res.table
        secs += list(tab["seconds"].iloc[1:])
        events += list(tab["events"].iloc[1:])
        for t in report_taps:
            p = res.packings[t]
            rows[t]["rho"].append(float(tab["rho"].iloc[t]))
            pk = packing_from_arrays(p, granular.config.DIAMETER, kind="sim", label="run",
                                     unit="L")
            z = pk.zeta
            rows[t]["zeta_mean"].append(float(np.mean(z)))
            rows[t]["zeta_std"].append(float(np.std(z)))
            ca = contact_analysis(p, res.bed_x, granular.config.DIAMETER)
            rows[t]["lt2"] += int(np.sum(ca["z"] < 2))
            rows[t]["unsup"] += int(np.sum(~ca["supported"]))
            rows[t]["n"] += p.shape[0]
    out = {"material": material, "n": n, "runs": runs, "xi": xi,
           "settle_seconds_median": float(np.median(secs)),
           "events_per_settle_median": float(np.median(events)), "taps": {}}
    for t, row in rows.items():
        out["taps"][t] = {
            "rho": _mean_err(row["rho"]), "zeta_mean": _mean_err(row["zeta_mean"]),
            "zeta_std": _mean_err(row["zeta_std"]),
            "frac_lt2_contacts": row["lt2"] / row["n"], "frac_unsupported": row["unsup"] / row["n"],
            "n_lt2": row["lt2"], "n_unsupported": row["unsup"], "n_disks": row["n"]}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--taps", type=int, default=20)
    ap.add_argument("--xi", type=float, default=0.03)
    ap.add_argument("--seed", type=int, default=2011)
    ap.add_argument("--materials", default="A,B")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    print(f"engine: {granular.__file__}")
    results = []
    for mat in a.materials.split(","):
        m = measure(mat, a.n, a.runs, a.taps, a.xi, a.seed)
        results.append(m)
        print(f"\n# material {mat}, N = {a.n}, {a.runs} runs, xi = {a.xi}: settle median "
              f"{m['settle_seconds_median']:.3f} s, {m['events_per_settle_median']:.0f} events")
        print("tap   rho              <zeta>            sigma_zeta        <2 contacts  unsupported")
        for t, r in m["taps"].items():
            print(f"{t:3d}  {r['rho'][0]:.4f}±{r['rho'][1]:.4f}  "
                  f"{r['zeta_mean'][0]:.4f}±{r['zeta_mean'][1]:.4f}  "
                  f"{r['zeta_std'][0]:.4f}±{r['zeta_std'][1]:.4f}  "
                  f"{r['frac_lt2_contacts']:.4f}      {r['frac_unsupported']:.4f}")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
