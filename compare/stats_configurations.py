"""Permutation test whose unit is the configuration (one packing), spec §7.

`permutation_test_configurations` reassigns whole packings, never single
cells, to the two groups; `PermutationResult` is its result record. For the
built-in KS and W₁ statistics the null distribution is evaluated by the Numba
kernel `_cdf_distance_kernel`: all cells sorted once, then one pass over them
per labeling (`_PooledKernel` prepares its arrays). The kernel takes arrays
and scalars only and reads no module global.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from compare import config as cfg
from compare._stats_common import _AsDict, _configs, _positive_int
from compare.jit import njit

__all__ = ["PermutationResult", "permutation_test_configurations"]


@dataclass(frozen=True)
class PermutationResult(_AsDict):
    """Configuration-level permutation test (see :func:`permutation_test_configurations`).

    Attributes
    ----------
    statistic : float
        Observed pooled statistic T (KS distance, W₁ in ζ units, or |Δ mean| in
        ζ units).
    pvalue : float
        Exact: #{labelings with T* ≥ T} / n_labelings. Monte Carlo:
        (1 + #{T* ≥ T}) / (1 + n_permutations).
    n_a, n_b : int
        Number of finite ζ values (cells) in each group.
    n_configs_a, n_configs_b : int
        Number of configurations (packings) in each group.
    n_permutations : int
        Number of labelings evaluated (all of them when ``exact``).
    exact : bool
        Whether all C(n_a + n_b, n_a) labelings were enumerated.
    statistic_name : str
        ``"ks"``, ``"wasserstein"``, ``"mean"`` or the callable's name.
    null_distribution : ndarray, shape (n_permutations,)
        T* of every labeling evaluated (not in ``as_dict()``).
    """

    statistic: float
    pvalue: float
    n_a: int
    n_b: int
    n_configs_a: int
    n_configs_b: int
    n_permutations: int
    exact: bool
    statistic_name: str
    null_distribution: np.ndarray = field(repr=False, metadata={"in_dict": False})
    test: str = "configuration-permutation"


@njit(cache=True)
def _cdf_distance_kernel(labels, owner, run_last, gap_after, sizes, want_w1):  # pragma: no cover
    """KS or W₁ between the pooled groups of every labeling, one pass each.

    Parameters
    ----------
    labels : ndarray of uint8, shape (L, C)
        One labeling of the C configurations per row, 1 = in group a.
    owner : ndarray of int64, shape (N,)
        Configuration of each cell, cells sorted by ζ.
    run_last : ndarray of bool, shape (N,)
        True for the last cell of a run of equal ζ values.
    gap_after : ndarray of float64, shape (N,)
        At run ends the distance to the next distinct ζ value (ζ units); 0
        elsewhere and at the last cell.
    sizes : ndarray of float64, shape (C,)
        Number of cells of each configuration.
    want_w1 : bool
        Return W₁ instead of the KS distance.

    Returns
    -------
    ndarray of float64, shape (L,)
        KS distance (dimensionless) or W₁ (ζ units) of every labeling.
    """
    n_lab, n_cfg = labels.shape
    total = 0.0
    for c in range(n_cfg):
        total += sizes[c]
    out = np.empty(n_lab)
    step = np.empty(n_cfg)
    for lab in range(n_lab):
        n_a = 0.0
        for c in range(n_cfg):
            if labels[lab, c]:
                n_a += sizes[c]
        for c in range(n_cfg):  # per-configuration CDF step: no branch per cell
            step[c] = 1.0 / n_a if labels[lab, c] else -1.0 / (total - n_a)
        d = 0.0
        best = 0.0
        w1 = 0.0
        for i in range(owner.size):
            d += step[owner[i]]
            if run_last[i]:
                ad = abs(d)
                if ad > best:
                    best = ad
                w1 += ad * gap_after[i]
        out[lab] = w1 if want_w1 else best
    return out


class _PooledKernel:
    """Pooled two-group statistics for many labelings of whole configurations.

    All cells are sorted once. For a labeling (True = group a) the difference
    of the two empirical CDFs is accumulated along the sorted cells (+1/n_a for
    a cell of group a, −1/n_b otherwise) and read after each run of equal
    values: KS is its maximum modulus and W₁ = Σ_j |F_a − F_b| (v_{j+1} − v_j),
    the formulas of scipy's ks_2samp statistic and wasserstein_distance. One
    pass over the cells per labeling (Numba kernel); "mean" needs only the
    per-configuration sums.
    """

    def __init__(self, configs: list[np.ndarray]):
        self.sizes = np.array([c.size for c in configs], dtype=float)
        self.sums = np.array([c.sum() for c in configs])
        values = np.concatenate(configs)
        owner = np.repeat(np.arange(len(configs)), [c.size for c in configs])
        order = np.argsort(values, kind="stable")
        v = values[order]
        self.owner = owner[order].astype(np.int64)
        self.run_last = np.r_[v[1:] != v[:-1], True]
        ends = np.flatnonzero(self.run_last)
        self.gap_after = np.zeros(v.size)
        self.gap_after[ends[:-1]] = np.diff(v[ends])

    def __call__(self, labels: np.ndarray, name: str) -> np.ndarray:
        if name in ("ks", "wasserstein"):
            return _cdf_distance_kernel(
                np.ascontiguousarray(labels, dtype=np.uint8), self.owner, self.run_last,
                self.gap_after, self.sizes, name == "wasserstein",
            )
        labf = labels.astype(float)  # mean
        n_a = labf @ self.sizes
        s_a = labf @ self.sums
        mean_b = (self.sums.sum() - s_a) / (self.sizes.sum() - n_a)
        return np.abs(s_a / n_a - mean_b)


_BUILTIN_STATISTICS = ("ks", "wasserstein", "mean")


def permutation_test_configurations(
    configs_a: Sequence[ArrayLike],
    configs_b: Sequence[ArrayLike],
    statistic: str | Callable[[np.ndarray, np.ndarray], float] = "ks",
    n_permutations: int = cfg.DEFAULT_N_PERMUTATIONS,
    seed: int | np.random.Generator | None = None,
    exact: bool | None = None,
) -> PermutationResult:
    """Permutation test whose unit is the configuration (one packing), spec §7.

    H0: the packings of group a and of group b come from the same ensemble
    (their labels are exchangeable). The statistic T compares the pooled cells
    of the two groups; the null distribution is obtained by reassigning whole
    packings -- never single cells -- to the two groups, keeping the group
    sizes, and recomputing T.

    Why not the pooled-cell KS p-value? It assumes that the 10³-10⁴ cells are
    independent draws. They are not: neighbouring Voronoi cells share edges
    (one displaced disk changes all its neighbours' cells), ζ is organised in
    ordered domains several cells wide, and whatever distinguishes one packing
    from another (its density, history, detector systematics) shifts all its
    cells together. The effective sample size is much smaller than the cell
    count -- of the order of the number of packings when packings differ as
    wholes -- so a cell-level p-value treats ordinary packing-to-packing
    variation as if it had been measured with 10⁴ independent samples, and two
    packings prepared identically look "significantly" different. Permuting
    configuration labels only assumes that whole packings are exchangeable
    under H0, which holds for independent repetitions of a preparation, so its
    p-value keeps its nominal level. Measured (``tests/test_stats.py``, 6 vs 6
    synthetic packings of one ensemble, 200 repeats): p < 0.05 in 2.5 % of the
    repeats for this test and in 70 % for the pooled-cell KS test; with
    spatially correlated fields (5 vs 5, 120 repeats) 1.7 % against 81 %.

    Parameters
    ----------
    configs_a, configs_b : sequence of array_like, each shape (N_i,)
        ζ values (dimensionless) of each packing of the two groups, e.g. the
        scans and the simulated packings matched to their density. At least
        two per group; NaN (excluded cells) is dropped, each packing must keep
        at least one value.
    statistic : {"ks", "wasserstein", "mean"} or callable, default "ks"
        Pooled-cell statistic (large = different): the KS distance, W₁ (ζ
        units) or |mean_a − mean_b| (ζ units); or ``f(pooled_a, pooled_b) ->
        float`` (slow path: evaluated once per labeling).
    n_permutations : int
        Random labelings for the Monte-Carlo test (ignored when exact).
    seed : int or numpy.random.Generator, optional
        Seed of the random labelings.
    exact : bool, optional
        Enumerate all C(n_a + n_b, n_a) labelings. Default: exactly when there
        are at most ``PERMUTATION_EXACT_MAX_LABELINGS`` (20000) of them.

    Returns
    -------
    PermutationResult
        Observed T, p-value, cell and configuration counts, number of
        labelings, whether exact, and the null distribution.

    Notes
    -----
    Monte Carlo: p = (1 + #{T* ≥ T}) / (1 + n_permutations), which is a valid
    (slightly conservative) p-value (Phipson & Smyth 2010). Exact:
    p = #{labelings with T* ≥ T} / C(n_a + n_b, n_a), the observed labeling
    included, so p ≥ 1/C(...). With a symmetric statistic and n_a = n_b each
    value appears twice (a labeling and its mirror), so the smallest p-value
    with 3 vs 3 packings is 0.1, with 5 vs 5 it is 2/252 = 0.008: the power of
    the test is limited by the number of packings, which is the honest state of
    affairs. T* ≥ T is evaluated with a relative tolerance of 1e-12 so that
    relabelings equivalent to the observed one count.
    """
    ca = _configs(configs_a, "configs_a")
    cb = _configs(configs_b, "configs_b")
    if callable(statistic):
        stat_name = getattr(statistic, "__name__", "callable")
    elif statistic in _BUILTIN_STATISTICS:
        stat_name = str(statistic)
    else:
        raise ValueError(
            f"statistic must be one of {_BUILTIN_STATISTICS} or a callable, got {statistic!r}."
        )
    n_perm = _positive_int(n_permutations, "n_permutations")
    all_cfg = ca + cb
    n, na = len(all_cfg), len(ca)
    n_labelings = math.comb(n, na)
    if exact is None:
        use_exact = n_labelings <= cfg.PERMUTATION_EXACT_MAX_LABELINGS
    else:
        use_exact = bool(exact)
        if use_exact and n_labelings > 100 * cfg.PERMUTATION_EXACT_MAX_LABELINGS:
            raise ValueError(
                f"exact=True would enumerate {n_labelings} labelings; use the Monte-Carlo "
                "test (exact=None or False) for this many configurations."
            )

    observed_labels = np.zeros((1, n), dtype=bool)
    observed_labels[0, :na] = True
    if use_exact:
        labels = np.zeros((n_labelings, n), dtype=bool)
        for row, idx in enumerate(itertools.combinations(range(n), na)):
            labels[row, list(idx)] = True
    else:
        rng = np.random.default_rng(seed)
        labels = rng.permuted(np.repeat(observed_labels, n_perm, axis=0), axis=1)

    if callable(statistic):

        def evaluate(lab: np.ndarray) -> np.ndarray:
            out = np.empty(lab.shape[0])
            for i, row in enumerate(lab):
                pa = np.concatenate([all_cfg[j] for j in np.flatnonzero(row)])
                pb = np.concatenate([all_cfg[j] for j in np.flatnonzero(~row)])
                out[i] = float(statistic(pa, pb))
            return out

    else:
        kernel = _PooledKernel(all_cfg)

        def evaluate(lab: np.ndarray) -> np.ndarray:
            return kernel(lab, stat_name)

    t_obs = float(evaluate(observed_labels)[0])
    null = evaluate(labels)
    hits = int(np.count_nonzero(null >= t_obs - cfg.PERMUTATION_TIE_RTOL * abs(t_obs)))
    pvalue = hits / n_labelings if use_exact else (1 + hits) / (1 + n_perm)
    return PermutationResult(
        statistic=t_obs,
        pvalue=float(pvalue),
        n_a=int(sum(c.size for c in ca)),
        n_b=int(sum(c.size for c in cb)),
        n_configs_a=len(ca),
        n_configs_b=len(cb),
        n_permutations=int(labels.shape[0]),
        exact=use_exact,
        statistic_name=stat_name,
        null_distribution=null,
    )
