"""Benchmark of the statistics kernels against straightforward baselines.

Run: ``.venv/bin/python benchmarks/bench_stats.py [--quick]``

1. Configuration-level permutation test: the batched CDF-difference kernel of
   ``compare.stats_configurations`` against recomputing the KS statistic (sort
   + searchsorted, as scipy.stats.ks_2samp does) on the pooled cells of every
   labeling (the callable path), per labeling.
2. Mittag-Leffler E_α(−x): the vectorised tanh-sinh quadrature against
   ``scipy.integrate.quad`` of the same integral point by point, per point,
   with the largest relative difference between the two.
3. ``compare.compaction.fit_all`` on 100 points of ρ(t) (all three laws).

Prints one line per item: time of ours, of the baseline, and the ratio.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy import integrate

from compare import mittag_leffler as mlmod
from compare import stats
from compare.compaction import compaction_law, fit_all


def _timeit(fn, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_permutation(quick: bool) -> None:
    rng = np.random.default_rng(0)
    n_cells = 500 if quick else 2000
    ca = [1.15 + 0.03 * rng.standard_normal(n_cells) for _ in range(8)]
    cb = [1.15 + 0.03 * rng.standard_normal(n_cells) for _ in range(8)]
    res = stats.permutation_test_configurations(ca, cb, "ks")  # exact: C(16, 8) = 12870
    ours = _timeit(lambda: stats.permutation_test_configurations(ca, cb, "ks"), 2)
    per_ours = ours / res.n_permutations

    # baseline: the same test on the same packings with the KS statistic
    # recomputed (sort + searchsorted, as scipy does) on each labeling's pooled cells
    n_base = 30 if quick else 60

    def ks(a, b):  # the statistic of scipy.stats.ks_2samp, without its p-value
        a, b = np.sort(a), np.sort(b)
        both = np.concatenate([a, b])
        fa = np.searchsorted(a, both, side="right") / a.size
        fb = np.searchsorted(b, both, side="right") / b.size
        return float(np.max(np.abs(fa - fb)))

    base = _timeit(
        lambda: stats.permutation_test_configurations(
            ca, cb, ks, n_permutations=n_base, exact=False, seed=1
        ),
        2,
    ) / (n_base + 1)
    print(
        f"permutation test 8 vs 8 packings x {n_cells} cells, {res.n_permutations} labelings: "
        f"{per_ours * 1e6:.1f} us/labeling (sort + searchsorted per labeling: "
        f"{base * 1e6:.1f} us) -> {base / per_ours:.1f}x"
    )


def bench_mittag_leffler(quick: bool) -> None:
    alpha = 0.6
    n = 2000 if quick else 20000
    x = np.geomspace(0.6, 10.0, n)  # the quadrature regime
    ours = _timeit(lambda: mlmod._quadrature(alpha, x))
    ap = alpha * math.pi

    def point(xi):
        def f(p):
            return math.exp(-((xi * math.sin(p) / math.sin(ap - p)) ** (1 / alpha)))

        split = math.atan2(math.sin(ap), xi + math.cos(ap))
        a = integrate.quad(f, 0.0, split, epsabs=0, epsrel=1e-13, limit=200)[0]
        b = integrate.quad(f, split, ap, epsabs=0, epsrel=1e-13, limit=200)[0]
        return (a + b) / ap

    sample = x[:: max(1, n // 200)]
    t0 = time.perf_counter()
    ref = np.array([point(xi) for xi in sample])
    base = (time.perf_counter() - t0) / sample.size
    diff = np.max(np.abs(mlmod._quadrature(alpha, sample) / ref - 1))
    per = ours / n
    print(
        f"Mittag-Leffler E_0.6(-x), {n} points in the quadrature regime: {per * 1e6:.2f} us/point "
        f"(scipy quad: {base * 1e6:.0f} us/point) -> {base / per:.0f}x; max rel. diff {diff:.1e}"
    )


def bench_fit(quick: bool) -> None:
    t = np.unique(np.round(np.geomspace(1, 1000, 100)))
    rho = compaction_law("mittag_leffler", t, rho_inf=0.845, delta_rho=0.06, tau=15.0, alpha=0.6)
    rho = rho + 5e-4 * np.random.default_rng(1).standard_normal(t.size)
    secs = _timeit(lambda: fit_all(t, rho), 1 if quick else 2)
    df = fit_all(t, rho)
    print(
        f"fit_all, {t.size} points, 3 laws: {secs:.2f} s; best {df.index[0]}, "
        f"delta AIC of the others {df['delta_aic'].iloc[1]:.1f}, {df['delta_aic'].iloc[2]:.1f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (a few seconds)")
    args = ap.parse_args()
    bench_permutation(args.quick)
    bench_mittag_leffler(args.quick)
    bench_fit(args.quick)


if __name__ == "__main__":
    main()
