"""Bootstrap intervals of ζ statistics (spec §7).

A spatial block bootstrap of one scan (`block_bootstrap`, and
`block_bootstrap_distance` for the distance of the scan to a fixed reference),
whose result record is `BlockBootstrapResult`, and the pointwise bootstrap
band of P(ζ) over whole configurations (`bootstrap_band`, record
`BootstrapBand`). Both resample units larger than a cell (blocks, packings) so
that the correlations between neighbouring cells are kept (`compare.stats`
module docstring).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats as sps

from compare import config as cfg
from compare._stats_common import _AsDict, _configs, _level, _pooled, _positive_int
from compare.zeta import zeta_distribution

__all__ = [
    "BlockBootstrapResult",
    "BootstrapBand",
    "block_bootstrap",
    "block_bootstrap_distance",
    "bootstrap_band",
]


# ---------------------------------------------------------------------------
# Result records
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class BlockBootstrapResult(_AsDict):
    """Spatial block bootstrap of a statistic of one scan (see :func:`block_bootstrap`).

    Attributes
    ----------
    statistic : float
        The statistic of the full data.
    ci_low, ci_high : float
        Percentile confidence interval at ``level``.
    level : float
        Two-sided confidence level, e.g. 0.95.
    std_error : float
        Standard deviation of the bootstrap replicates.
    n_boot : int
        Number of bootstrap replicates.
    n_blocks : int
        Number of non-empty blocks resampled.
    block_width, block_height : float
        Actual block sides, in the units of ``points``.
    n_cells : int
        Number of cells with finite ζ.
    statistic_name : str
        Name of the statistic.
    replicates : ndarray, shape (n_boot,)
        The bootstrap replicates (not in ``as_dict()``).
    """

    statistic: float
    ci_low: float
    ci_high: float
    level: float
    std_error: float
    n_boot: int
    n_blocks: int
    block_width: float
    block_height: float
    n_cells: int
    statistic_name: str
    replicates: np.ndarray = field(repr=False, metadata={"in_dict": False})
    test: str = "block-bootstrap"


@dataclass(frozen=True)
class BootstrapBand(_AsDict):
    """Pointwise confidence band of P(ζ) from a bootstrap over configurations.

    Attributes
    ----------
    edges : ndarray, shape (B + 1,)
        Bin edges in ζ.
    centers : ndarray, shape (B,)
        Bin centres in ζ.
    p : ndarray, shape (B,)
        P(ζ) of all configurations pooled (as ``compare.zeta.zeta_distribution``).
    mean : ndarray, shape (B,)
        Mean of the bootstrap replicates of P(ζ).
    low, high : ndarray, shape (B,)
        Pointwise percentile band at ``level``.
    level : float
        Two-sided confidence level.
    n_boot : int
        Number of bootstrap replicates.
    n_configs : int
        Number of configurations resampled.
    """

    edges: np.ndarray
    centers: np.ndarray
    p: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    level: float
    n_boot: int
    n_configs: int


# ---------------------------------------------------------------------------
# Spatial block bootstrap of one scan
# ---------------------------------------------------------------------------


_ONE_SAMPLE = {"mean": np.mean, "median": np.median, "std": np.std}


def _distance_ks(sample: np.ndarray, reference: np.ndarray) -> float:
    return float(sps.ks_2samp(sample, reference).statistic)


def _distance_w1(sample: np.ndarray, reference: np.ndarray) -> float:
    return float(sps.wasserstein_distance(sample, reference))


_TWO_SAMPLE = {"wasserstein": _distance_w1, "ks": _distance_ks}


def block_bootstrap(
    points: ArrayLike,
    zeta: ArrayLike,
    block_size: float,
    statistic: str | Callable | None = None,
    reference: ArrayLike | Sequence[ArrayLike] | None = None,
    n_boot: int = cfg.DEFAULT_N_BOOT,
    seed: int | np.random.Generator | None = None,
    level: float = cfg.DEFAULT_CONFIDENCE_LEVEL,
    region: Sequence[float] | None = None,
) -> BlockBootstrapResult:
    """Spatial block bootstrap confidence interval for a statistic of one scan.

    One large scan is one configuration, so a configuration-level test has
    nothing to permute; its uncertainty is instead estimated from the scan
    itself by resampling spatial blocks. The measuring region is tiled into
    a regular grid of (nearly) square blocks of side ≈ ``block_size``; the
    non-empty blocks are drawn with replacement, as many as there are, and the
    statistic is recomputed on the ζ values of the drawn blocks.

    Choice of method (ours): non-overlapping blocks on a grid (Hall 1985; see
    Lahiri, *Resampling Methods for Dependent Data*, 2003, ch. 12). Blocks
    keep the correlations between neighbouring cells that an iid bootstrap of
    cells destroys (cells share edges, ordered domains span several cells),
    so the interval is not spuriously narrow; correlations across block
    boundaries are lost, so blocks should be a few correlation lengths of ζ
    wide -- several cell diameters; ordered domains in dense packings can
    span ~5-10 d -- yet small enough to give a few dozen blocks. Check that
    the interval is stable over two or three block sizes. The number of
    blocks per axis is round(side / block_size) (≥ 1), and the blocks are
    stretched to tile the region exactly, so that no cell is left out; the
    actual block sides are reported.

    Expect some under-coverage. Measured on a stationary Gaussian field of
    correlation length ℓ ≈ 4 cells (``tests/test_stats.py``), the nominal 95 %
    interval of the mean covered the true mean in 81 % of repeats with
    blocks of 2ℓ (64 blocks) and 88 % with blocks of 4ℓ (16 blocks); the iid
    bootstrap of cells covered it in 20 %.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Cell (disk) centres (x, y), e.g. in mm for a scan.
    zeta : array_like, shape (N,)
        ζ of each cell (dimensionless); NaN cells (excluded) are ignored.
    block_size : float
        Target block side, same unit as ``points``; > 0.
    statistic : str or callable, optional
        Without ``reference``: ``"mean"`` (default), ``"median"``, ``"std"`` or
        ``f(zeta_1d) -> float``. With ``reference``: ``"wasserstein"``
        (default) or ``"ks"`` distance between the resampled scan and the
        reference, or ``f(zeta_1d, reference_1d) -> float``.
    reference : array_like or sequence of array_like, optional
        Reference ζ sample (e.g. pooled simulated packings), held fixed: the
        interval reflects the scan's sampling variability only.
    n_boot : int
        Number of bootstrap replicates.
    seed : int or numpy.random.Generator, optional
        Seed of the resampling.
    level : float
        Two-sided confidence level of the percentile interval, in (0, 1).
    region : sequence of 4 floats, optional
        Measuring rectangle (x0, x1, y0, y1) to tile, same unit as ``points``
        (the convention of ``compare.packing``). Default: the bounding box of
        the points. Every cell with finite ζ must lie inside.

    Returns
    -------
    BlockBootstrapResult
        Observed statistic, percentile interval, standard error, block count
        and actual block sides, replicates.

    Notes
    -----
    For a distance to a reference (W₁, KS) the observed value is biased upward
    by finite sampling, and the percentile interval describes the spread of
    that biased estimate; it does not contain 0 even for a scan drawn from the
    reference ensemble. Compare it with the same quantity for a simulated
    packing of the same size, or use the configuration-level permutation test
    when several scans exist.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got shape {pts.shape}.")
    z = np.asarray(zeta, dtype=float)
    if z.ndim != 1 or z.shape[0] != pts.shape[0]:
        raise ValueError(
            f"zeta must have shape ({pts.shape[0]},) to match points, got shape {z.shape}."
        )
    if np.any(np.isinf(z)):
        raise ValueError("zeta contains infinite values; mark excluded cells with NaN.")
    try:
        bs = float(block_size)
    except (TypeError, ValueError):
        raise ValueError(f"block_size must be a positive number, got {block_size!r}.") from None
    if not (math.isfinite(bs) and bs > 0):
        raise ValueError(f"block_size must be a positive finite length, got {block_size!r}.")
    n_b = _positive_int(n_boot, "n_boot")
    lv = _level(level)
    keep = ~np.isnan(z)
    if not np.any(keep):
        raise ValueError("zeta has no finite values (all cells excluded).")
    if not np.all(np.isfinite(pts[keep])):
        raise ValueError("points of cells with finite zeta must be finite.")
    pts, z = pts[keep], z[keep]

    if region is None:
        x0, x1 = float(pts[:, 0].min()), float(pts[:, 0].max())
        y0, y1 = float(pts[:, 1].min()), float(pts[:, 1].max())
    else:
        reg = np.asarray(region, dtype=float)
        ok = reg.shape == (4,) and np.all(np.isfinite(reg))
        if not ok or reg[1] <= reg[0] or reg[3] <= reg[2]:
            raise ValueError(
                f"region must be four finite numbers (x0, x1, y0, y1) with x0 < x1, y0 < y1, "
                f"got {region!r}."
            )
        x0, x1, y0, y1 = (float(v) for v in reg)
        inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
        if not np.all(inside):
            bad = pts[np.flatnonzero(~inside)[0]].tolist()
            raise ValueError(f"cell at {bad} lies outside region {tuple(reg.tolist())}.")
    nx = max(1, round((x1 - x0) / bs))
    ny = max(1, round((y1 - y0) / bs))
    bw = (x1 - x0) / nx if x1 > x0 else bs
    bh = (y1 - y0) / ny if y1 > y0 else bs
    ix = np.clip(((pts[:, 0] - x0) / bw).astype(int), 0, nx - 1)
    iy = np.clip(((pts[:, 1] - y0) / bh).astype(int), 0, ny - 1)
    block_id = ix * ny + iy
    order = np.argsort(block_id, kind="stable")
    z_sorted = z[order]
    ids, starts, counts = np.unique(block_id[order], return_index=True, return_counts=True)
    n_blocks = ids.size
    if n_blocks < cfg.BLOCK_BOOTSTRAP_MIN_BLOCKS:
        raise ValueError(
            f"block_size={block_size!r} leaves only {n_blocks} non-empty block(s) in a "
            f"{x1 - x0:g} x {y1 - y0:g} region; use a smaller block (at least "
            f"{cfg.BLOCK_BOOTSTRAP_MIN_BLOCKS} blocks are needed)."
        )

    fn, name = _resolve_block_statistic(statistic, reference)
    rng = np.random.default_rng(seed)
    observed = float(fn(z))
    reps = np.empty(n_b)
    for i in range(n_b):
        pick = rng.integers(0, n_blocks, size=n_blocks)
        lens = counts[pick]
        # indices of all cells of the picked blocks: run k covers starts[k] .. + lens[k]
        offset = np.repeat(starts[pick] - (np.cumsum(lens) - lens), lens)
        reps[i] = float(fn(z_sorted[offset + np.arange(lens.sum())]))
    lo, hi = np.percentile(reps, [50 * (1 - lv), 50 * (1 + lv)])
    return BlockBootstrapResult(
        statistic=observed,
        ci_low=float(lo),
        ci_high=float(hi),
        level=lv,
        std_error=float(np.std(reps, ddof=1)) if n_b > 1 else math.nan,
        n_boot=n_b,
        n_blocks=int(n_blocks),
        block_width=float(bw),
        block_height=float(bh),
        n_cells=int(z.size),
        statistic_name=name,
        replicates=reps,
    )


def _resolve_block_statistic(statistic, reference) -> tuple[Callable[[np.ndarray], float], str]:
    if reference is None:
        if statistic is None:
            statistic = "mean"
        if callable(statistic):
            return statistic, getattr(statistic, "__name__", "callable")
        if statistic in _ONE_SAMPLE:
            return _ONE_SAMPLE[statistic], str(statistic)
        raise ValueError(
            f"statistic must be one of {tuple(_ONE_SAMPLE)} or a callable f(zeta) when no "
            f"reference is given, got {statistic!r}."
        )
    ref = _pooled(reference, "reference")
    if statistic is None:
        statistic = "wasserstein"
    if callable(statistic):
        two = statistic
        name = getattr(statistic, "__name__", "callable")
    elif statistic in _TWO_SAMPLE:
        two = _TWO_SAMPLE[statistic]
        name = str(statistic)
    else:
        raise ValueError(
            f"statistic must be one of {tuple(_TWO_SAMPLE)} or a callable f(zeta, reference) "
            f"when a reference is given, got {statistic!r}."
        )
    return (lambda s: two(s, ref)), name


def block_bootstrap_distance(
    points: ArrayLike,
    zeta: ArrayLike,
    reference: ArrayLike | Sequence[ArrayLike],
    block_size: float,
    metric: str = "wasserstein",
    n_boot: int = cfg.DEFAULT_N_BOOT,
    seed: int | np.random.Generator | None = None,
    level: float = cfg.DEFAULT_CONFIDENCE_LEVEL,
    region: Sequence[float] | None = None,
) -> BlockBootstrapResult:
    """Block-bootstrap interval of the distance between one scan and a reference.

    Convenience for the single-scan vs reference comparison: the scan's cells
    are block-resampled (see :func:`block_bootstrap` for the method and its
    parameters), the reference (e.g. pooled ζ of the matched simulated
    packings) is held fixed, and ``metric`` is ``"wasserstein"`` (W₁, ζ units)
    or ``"ks"`` (KS distance).

    Returns
    -------
    BlockBootstrapResult
        Observed distance, percentile interval, standard error, replicates.
    """
    if metric not in _TWO_SAMPLE:
        raise ValueError(f"metric must be one of {tuple(_TWO_SAMPLE)}, got {metric!r}.")
    return block_bootstrap(
        points, zeta, block_size, statistic=metric, reference=reference, n_boot=n_boot,
        seed=seed, level=level, region=region,
    )


# ---------------------------------------------------------------------------
# Bootstrap band of P(ζ) over configurations
# ---------------------------------------------------------------------------


def bootstrap_band(
    configs: Sequence[ArrayLike],
    bins: int | ArrayLike | None = None,
    n_boot: int = cfg.DEFAULT_N_BOOT,
    seed: int | np.random.Generator | None = None,
    level: float = cfg.DEFAULT_CONFIDENCE_LEVEL,
) -> BootstrapBand:
    """Pointwise confidence band of P(ζ) from a bootstrap over whole packings.

    Each replicate draws as many configurations as there are, with
    replacement, pools their cells and computes P(ζ) with the same bins and
    the same normalisation as ``compare.zeta.zeta_distribution`` (unit
    integral: counts / (n · bin width), n = all finite values). The band is
    the pointwise percentile interval of the replicates. Resampling packings
    rather than cells keeps the packing-to-packing variability that the cell
    correlations hide (`compare.stats` module docstring).

    Parameters
    ----------
    configs : sequence of array_like, each shape (N_i,)
        ζ (dimensionless) of each packing; at least two. NaN is dropped.
    bins : None, int or array_like
        As in ``compare.zeta.zeta_distribution``: ``None`` for its standard
        grid (width 0.005), an int for that many equal bins over the pooled
        range, or increasing edges.
    n_boot : int
        Number of bootstrap replicates.
    seed : int or numpy.random.Generator, optional
        Seed of the resampling.
    level : float
        Two-sided confidence level, in (0, 1).

    Returns
    -------
    BootstrapBand
        Edges, centres, pooled P(ζ), bootstrap mean, low and high.
    """
    cs = _configs(configs, "configs")
    n_b = _positive_int(n_boot, "n_boot")
    lv = _level(level)
    pooled = np.concatenate(cs)
    dist = zeta_distribution(pooled, bins=bins)
    edges = dist.edges
    widths = np.diff(edges)
    counts = np.array([np.histogram(c, bins=edges)[0] for c in cs], dtype=float)
    sizes = np.array([c.size for c in cs], dtype=float)
    rng = np.random.default_rng(seed)
    k = len(cs)
    mult = rng.multinomial(k, np.full(k, 1.0 / k), size=n_b).astype(float)
    reps = (mult @ counts) / ((mult @ sizes)[:, None] * widths[None, :])
    lo, hi = np.percentile(reps, [50 * (1 - lv), 50 * (1 + lv)], axis=0)
    return BootstrapBand(
        edges=edges,
        centers=0.5 * (edges[1:] + edges[:-1]),
        p=dist.density,
        mean=reps.mean(axis=0),
        low=lo,
        high=hi,
        level=lv,
        n_boot=n_b,
        n_configs=k,
    )
