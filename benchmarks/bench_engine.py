"""Benchmark of the event-driven engine (granular.System).

Prints, in one run on this machine:

1. JIT warm-up (first construction + first run; loads the Numba cache if present);
2. elastic smooth hard disks, N = 4000, φ = 0.5, periodic in x and y, g = 0:
   collisions per second (goal >= 2e6), against a naive O(N²)-per-event
   next-collision search measured in the same run at small N (the baseline);
3. settling 1000 disks of material B after a ξ = 3 % tap (expansion y' = (1+ξ) y
   and random velocities as in spec §4, drawn locally here): median wall time
   per settle (goal <= 0.5 s) and events per settle, and its cost per event
   relative to the elastic gas;
4. cost per event of the elastic gas for N = 1000 ... 16000 at φ = 0.5 (goal:
   flat).

Usage::

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python benchmarks/bench_engine.py [--quick]

Timings are wall-clock (``time.perf_counter``) on a shared 2-core machine, so
they are noisy; the lead reruns them.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
from numba import njit

from granular import MATERIAL_B, Material, System
from granular.system import _loose_positions

D = 0.01784
ELASTIC = Material(eps0=1.0, mu=0.0, v0=None)
ANCHORS = (
    "anchors (notes/event-driven.md, this machine): Smallenburg EDMD 3D N=4000 "
    "0.6-1.2e6 coll/s; DynamO 1.3-1.6e5 coll/s; LAMMPS soft-sphere DEM settles 1000 "
    "frictional disks in 4-15 s"
)


def gas(n: int, phi: float, seed: int):
    """Square lattice of n disks in the unit periodic box at area fraction phi,
    Gaussian velocities with zero total momentum."""
    side = math.ceil(math.sqrt(n))
    d = math.sqrt(4 * phi / (math.pi * n))
    xs = (np.arange(side) + 0.5) / side
    x, y = np.meshgrid(xs, xs)
    pos = np.column_stack([x.ravel(), y.ravel()])[:n]
    rng = np.random.default_rng(seed)
    vel = rng.normal(size=(n, 2))
    vel -= vel.mean(axis=0)
    return pos, vel, d


def gas_rate(n: int, phi: float = 0.5, min_collisions: int = 1_000_000):
    """(collisions/s, events/s, ns per event) of the elastic gas after melting."""
    pos, vel, d = gas(n, phi, seed=n)
    s = System(pos, d, ELASTIC, velocities=vel, period=1.0, height=1.0, gravity=0.0,
               floor=False)
    s.advance(0.05)
    # collision rate per unit time, to size the measured stretch
    c0, t0 = s.n_collisions, s.time
    s.advance(0.02)
    rate = max(1.0, (s.n_collisions - c0) / (s.time - t0))
    c0, e0 = s.n_collisions, s.counters()["popped"]
    w0 = time.perf_counter()
    p0 = time.process_time()
    s.advance(min_collisions / rate)
    wall = time.perf_counter() - w0
    cpu = time.process_time() - p0
    nc = s.n_collisions - c0
    ne = s.counters()["popped"] - e0
    return nc / wall, ne / wall, 1e9 * wall / ne, nc / cpu


@njit(cache=True)
def _naive_gas(pos, vel, d, n_coll):
    """Baseline: after every collision, scan all N(N-1)/2 pairs (minimum image in
    the unit periodic box) for the next one.  Returns the simulated time."""
    n = pos.shape[0]
    t = 0.0
    for _ in range(n_coll):
        best = math.inf
        bi = -1
        bj = -1
        for i in range(n):
            for j in range(i + 1, n):
                rx = pos[i, 0] - pos[j, 0]
                ry = pos[i, 1] - pos[j, 1]
                rx -= math.floor(rx + 0.5)
                ry -= math.floor(ry + 0.5)
                ux = vel[i, 0] - vel[j, 0]
                uy = vel[i, 1] - vel[j, 1]
                b = rx * ux + ry * uy
                if b >= 0.0:
                    continue
                c = rx * rx + ry * ry - d * d
                disc = b * b - (ux * ux + uy * uy) * c
                if disc <= 0.0:
                    continue
                tc = c / (-b + math.sqrt(disc)) if c > 0.0 else 0.0
                if tc < best:
                    best = tc
                    bi = i
                    bj = j
        for k in range(n):
            pos[k, 0] = (pos[k, 0] + vel[k, 0] * best) % 1.0
            pos[k, 1] = (pos[k, 1] + vel[k, 1] * best) % 1.0
        t += best
        rx = pos[bi, 0] - pos[bj, 0]
        ry = pos[bi, 1] - pos[bj, 1]
        rx -= math.floor(rx + 0.5)
        ry -= math.floor(ry + 0.5)
        r = math.sqrt(rx * rx + ry * ry)
        nx = rx / r
        ny = ry / r
        gn = (vel[bi, 0] - vel[bj, 0]) * nx + (vel[bi, 1] - vel[bj, 1]) * ny
        vel[bi, 0] -= gn * nx
        vel[bi, 1] -= gn * ny
        vel[bj, 0] += gn * nx
        vel[bj, 1] += gn * ny
    return t


def naive_rate(n: int, n_coll: int):
    pos, vel, d = gas(n, 0.5, seed=n)
    _naive_gas(pos.copy(), vel.copy(), d, 2)  # compile / load
    w0 = time.perf_counter()
    _naive_gas(pos, vel, d, n_coll)
    return n_coll / (time.perf_counter() - w0)


def tap_state(pos, xi, material, d, rng):
    """spec §4 tap: y' = (1 + ξ) y; v, ω uniform in ±2 v_T, ±2 ω_T with
    ⟨ΔE_p⟩ = m g ξ ⟨y⟩; zero total momentum.  (Local draw for the benchmark; the
    official one is the tapping layer's.)"""
    n = len(pos)
    new = pos.copy()
    de_p = xi * pos[:, 1].mean()
    new[:, 1] *= 1.0 + xi
    v_t = math.sqrt(2 * de_p)
    w_t = math.sqrt(2 * de_p / (material.q * (0.5 * d) ** 2))
    vel = rng.uniform(-2 * v_t, 2 * v_t, size=(n, 2))
    vel -= vel.mean(axis=0)
    om = rng.uniform(-2 * w_t, 2 * w_t, size=n)
    return new, vel, om


def settle_taps(n: int, period: float, n_taps: int, xi: float = 0.03, seed: int = 1):
    """Settle a loose start, then time ``n_taps`` tap+settle cycles."""
    pos = _loose_positions(n, D, period, 2 * D, 0.3, seed=seed)
    s = System(pos, D, MATERIAL_B, period=period, bed="rough", seed=seed)
    first = s.settle()
    bed = s.bed_x
    rng = np.random.default_rng(seed)
    walls, events, popped, forced = [], [], [], 0
    for _ in range(n_taps):
        p, v, w = tap_state(s.positions, xi, MATERIAL_B, D, rng)
        s = System(p, D, MATERIAL_B, velocities=v, omegas=w, period=period, bed=bed)
        r = s.settle()
        assert r.all_at_rest, r.reason
        walls.append(r.wall_seconds)
        events.append(r.events)
        popped.append(r.events + r.stale_events)
        forced += r.zeno["forced_rests"]
    return first, np.array(walls), np.array(events), np.array(popped), forced


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller runs (for a smoke test)")
    ap.add_argument("--settle-table", action="store_true",
                    help="also print the settle cost per event for N = 1000, 4000, 16000 "
                         "(period scaled with N, same column height; ~1 min)")
    args = ap.parse_args()
    quick = args.quick
    print(ANCHORS)
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
          f"(other jobs inflate the wall times)")

    w0 = time.perf_counter()
    s = System([[0.5, 0.5], [0.52, 0.5]], D, MATERIAL_B, velocities=[[0.1, 0], [-0.1, 0]],
               bed="rough")
    s.settle()
    System([[0.5, 0.5]], D, ELASTIC, height=1.0, floor=False, gravity=0.0).advance(0.1)
    print(f"JIT warm-up (compile or cache load): {time.perf_counter() - w0:.2f} s")

    print("\n# elastic smooth disks, N = 4000, phi = 0.5, periodic x and y, g = 0")
    coll_s, ev_s, ns_ev, coll_cpu = gas_rate(4000, min_collisions=200_000 if quick else 2_000_000)
    n_naive = 250
    naive = naive_rate(n_naive, 200 if quick else 2000)
    print(f"engine : {coll_s:.3e} collisions/s  ({ev_s:.3e} calendar events/s, "
          f"{ns_ev:.0f} ns/event; {coll_cpu:.3e} collisions per CPU second)   "
          f"goal >= 2e6 collisions/s")
    print(f"naive O(N^2)-per-collision search, N = {n_naive}: {naive:.3e} collisions/s   "
          f"-> engine at N = 4000 is {coll_s / naive:.0f}x faster than the baseline at "
          f"N = {n_naive}")

    print("\n# settling 1000 disks of material B after a xi = 3 % tap (rough bed)")
    n_taps = 3 if quick else 10
    first, walls, events, popped, forced = settle_taps(1000, 1.0, n_taps)
    ns_settle = 1e9 * walls.sum() / popped.sum()
    print(f"initial settle from a loose start: {first.wall_seconds:.2f} s, {first.events} events")
    print(f"tap settles: median {np.median(walls):.3f} s (min {walls.min():.3f}, max "
          f"{walls.max():.3f}) over {n_taps} taps   goal <= 0.5 s")
    print(f"events per settle: median {int(np.median(events))} (min {events.min()}, max "
          f"{events.max()}; plus stale calendar entries: {int(np.median(popped))} popped); "
          f"forced rests {forced} in {n_taps} taps")
    print(f"cost per calendar event: settle {ns_settle:.0f} ns vs elastic gas {ns_ev:.0f} ns "
          f"(ratio {ns_settle / ns_ev:.2f})")

    print("\n# cost per event vs N (elastic gas, phi = 0.5)")
    print(f"{'N':>6} {'coll/s':>10} {'events/s':>10} {'ns/event':>9} {'ratio':>6}")
    ref = None
    for n in (1000, 2000, 4000, 8000, 16000):
        c, e, ns, _ = gas_rate(n, min_collisions=100_000 if quick else 1_000_000)
        ref = ref or ns
        print(f"{n:>6} {c:>10.3e} {e:>10.3e} {ns:>9.0f} {ns / ref:>6.2f}")

    if args.settle_table:
        print("\n# settle cost per event vs N (material B, xi = 3 %, period = N / 1000)")
        print(f"{'N':>6} {'median s':>9} {'events':>9} {'ns/event':>9} {'ratio':>6}")
        ref = None
        for n in (1000, 4000, 16000):
            _, w, ev, pop, _ = settle_taps(n, n / 1000, 2)
            ns = 1e9 * w.sum() / pop.sum()
            ref = ref or ns
            print(f"{n:>6} {np.median(w):>9.3f} {int(np.median(ev)):>9} {ns:>9.0f} "
                  f"{ns / ref:>6.2f}")


if __name__ == "__main__":
    main()
