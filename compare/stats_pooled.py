"""Cell-level comparisons of two ζ samples with the cells pooled (spec §7).

`ks_test` (two-sample Kolmogorov-Smirnov), `anderson_darling` (two-sample
Anderson-Darling with a permutation p-value over cells) and `wasserstein`
(the W₁ distance, an effect size in ζ units), with their result records
`KSResult`, `ADResult` and `WassersteinResult`. Readers of the paper expect
these tests, but their p-values assume independent cells, which neighbouring
Voronoi cells are not (`compare.stats` module docstring): report
`compare.stats_configurations.permutation_test_configurations` next to them.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats as sps

from compare import config as cfg
from compare._stats_common import _AsDict, _pooled, _positive_int

__all__ = [
    "ADResult",
    "KSResult",
    "WassersteinResult",
    "anderson_darling",
    "ks_test",
    "wasserstein",
]


# ---------------------------------------------------------------------------
# Result records
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class KSResult(_AsDict):
    """Two-sample Kolmogorov-Smirnov test on pooled cells.

    Attributes
    ----------
    statistic : float
        Maximum distance between the two empirical CDFs (dimensionless, [0, 1]).
    pvalue : float
        scipy's p-value, assuming independent cells (see the `compare.stats`
        module docstring).
    n_a, n_b : int
        Number of finite ζ values in each sample.
    """

    statistic: float
    pvalue: float
    n_a: int
    n_b: int
    test: str = "ks"


@dataclass(frozen=True)
class ADResult(_AsDict):
    """k-sample (here two-sample) Anderson-Darling test, permutation p-value.

    Attributes
    ----------
    statistic : float
        Normalised AD statistic of Scholz & Stephens (1987), midrank variant.
    pvalue : float
        (1 + #{A* ≥ A}) / (1 + n_resamples) over random reassignments of the
        *cells* (still assumes independent cells).
    n_a, n_b : int
        Number of finite ζ values in each sample.
    n_resamples : int
        Number of cell permutations.
    """

    statistic: float
    pvalue: float
    n_a: int
    n_b: int
    n_resamples: int
    test: str = "anderson-darling"


@dataclass(frozen=True)
class WassersteinResult(_AsDict):
    """First Wasserstein (earth mover's) distance between two ζ samples.

    Attributes
    ----------
    statistic : float
        W₁ = ∫ |F_a(ζ) − F_b(ζ)| dζ, in ζ units (dimensionless). For a copy of a
        sample shifted by c it equals |c|.
    pvalue : float
        Always NaN: an effect size, not a test.
    n_a, n_b : int
        Number of finite ζ values in each sample.
    """

    statistic: float
    n_a: int
    n_b: int
    pvalue: float = math.nan
    test: str = "wasserstein"


# ---------------------------------------------------------------------------
# Tests
# ---------------------------------------------------------------------------


def ks_test(zeta_a: ArrayLike, zeta_b: ArrayLike) -> KSResult:
    """Two-sample Kolmogorov-Smirnov test on pooled ζ values.

    Parameters
    ----------
    zeta_a, zeta_b : array_like, shape (N,), or sequence of such arrays
        Shape factors (dimensionless) of the two samples. A list of arrays (one
        per configuration) is pooled. NaN (excluded cells) is dropped.

    Returns
    -------
    KSResult
        Statistic D, p-value (``scipy.stats.ks_2samp``, method ``"auto"``),
        n_a, n_b.

    Notes
    -----
    The p-value assumes independent cells and is far too small for Voronoi
    cells (`compare.stats` module docstring); report
    :func:`compare.stats.permutation_test_configurations` next to it.
    """
    a = _pooled(zeta_a, "zeta_a")
    b = _pooled(zeta_b, "zeta_b")
    res = sps.ks_2samp(a, b)
    return KSResult(float(res.statistic), float(res.pvalue), int(a.size), int(b.size))


def _permutation_method(n_resamples: int, rng: np.random.Generator):
    params = inspect.signature(sps.PermutationMethod).parameters
    if "rng" in params:
        return sps.PermutationMethod(n_resamples=n_resamples, rng=rng)
    return sps.PermutationMethod(n_resamples=n_resamples, random_state=rng)  # scipy < 1.15


def anderson_darling(
    zeta_a: ArrayLike,
    zeta_b: ArrayLike,
    n_resamples: int = cfg.DEFAULT_AD_RESAMPLES,
    seed: int | np.random.Generator | None = None,
) -> ADResult:
    """Two-sample Anderson-Darling test with a permutation p-value.

    Parameters
    ----------
    zeta_a, zeta_b : array_like, shape (N,), or sequence of such arrays
        Shape factors (dimensionless); lists of configurations are pooled; NaN
        is dropped.
    n_resamples : int
        Number of random reassignments of the pooled cells to the two samples
        (``scipy.stats.PermutationMethod``); the smallest p-value is
        1/(1 + n_resamples).
    seed : int or numpy.random.Generator, optional
        Seed of the permutations (same seed, same p-value).

    Returns
    -------
    ADResult
        Statistic (scipy's normalised, midrank variant), permutation p-value in
        (0, 1], n_a, n_b, n_resamples.

    Notes
    -----
    ``scipy.stats.anderson_ksamp`` with ``method=PermutationMethod(...)``. The
    AD statistic weights the tails of the distributions more than KS does
    (useful for the long right tail of P(ζ), paper §3). Like KS it permutes
    cells, so its p-value has the same independence problem.
    """
    a = _pooled(zeta_a, "zeta_a")
    b = _pooled(zeta_b, "zeta_b")
    n_res = _positive_int(n_resamples, "n_resamples")
    if np.unique(np.concatenate([a, b])).size < 2:
        raise ValueError("anderson_darling needs at least two distinct ζ values in the samples.")
    rng = np.random.default_rng(seed)
    kwargs = {"method": _permutation_method(n_res, rng)}
    if "variant" in inspect.signature(sps.anderson_ksamp).parameters:
        kwargs["variant"] = "midrank"
    res = sps.anderson_ksamp([a, b], **kwargs)
    return ADResult(float(res.statistic), float(res.pvalue), int(a.size), int(b.size), n_res)


def wasserstein(zeta_a: ArrayLike, zeta_b: ArrayLike) -> WassersteinResult:
    """First Wasserstein distance between two ζ samples (effect size, ζ units).

    Parameters
    ----------
    zeta_a, zeta_b : array_like, shape (N,), or sequence of such arrays
        Shape factors (dimensionless); lists of configurations are pooled; NaN
        is dropped.

    Returns
    -------
    WassersteinResult
        W₁ = ∫ |F_a − F_b| dζ (``scipy.stats.wasserstein_distance``), the mean
        distance a unit of probability mass must move; same unit as ζ. The
        regular hexagon and pentagon differ by 0.053 in ζ, the class widths of
        paper Table 1 are 0.005-0.09, which sets the scale of a "large" W₁.
    """
    a = _pooled(zeta_a, "zeta_a")
    b = _pooled(zeta_b, "zeta_b")
    return WassersteinResult(float(sps.wasserstein_distance(a, b)), int(a.size), int(b.size))
