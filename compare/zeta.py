"""Shape-factor classes G1..G8 (paper Table 1) and the distribution P(ζ) (spec §6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from compare import config

__all__ = [
    "ZetaDistribution",
    "zeta_bin_edges",
    "zeta_class",
    "zeta_class_labels",
    "zeta_distribution",
]


def _as_zeta(zeta: ArrayLike) -> np.ndarray:
    try:
        z = np.asarray(zeta, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"zeta must be an array of shape factors (floats); {exc}.") from None
    return z


def zeta_class(zeta: ArrayLike) -> np.ndarray:
    """Class of each shape factor in paper Table 1: G1..G8 as 1..8, 0 for NaN.

    Parameters
    ----------
    zeta : array_like, any shape
        Shape factors ζ (dimensionless). NaN (excluded cell) and ±inf map to 0.

    Returns
    -------
    ndarray of int64, same shape as ``zeta``
        1 for ζ < 1.108, 2 for 1.108 <= ζ < 1.125, ..., 8 for ζ >= 1.250
        (edges `compare.config.ZETA_CLASS_EDGES`; an edge value belongs to the
        upper class).

    Examples
    --------
    >>> zeta_class([1.1027, 1.108, 1.2732, float("nan")]).tolist()
    [1, 2, 8, 0]
    """
    z = _as_zeta(zeta)
    edges = np.asarray(config.ZETA_CLASS_EDGES)
    cls = np.searchsorted(edges, z, side="right").astype(np.int64) + 1
    cls[~np.isfinite(z)] = config.ZETA_CLASS_EXCLUDED
    return cls


def zeta_class_labels() -> list[str]:
    """Legend text of the eight classes, e.g. ``"G1  ζ < 1.108"`` (paper Table 1)."""
    e = config.ZETA_CLASS_EDGES
    out = [f"{config.ZETA_CLASS_NAMES[0]}  ζ < {e[0]:.3f}"]
    for k in range(1, len(e)):
        out.append(f"{config.ZETA_CLASS_NAMES[k]}  {e[k - 1]:.3f} ≤ ζ < {e[k]:.3f}")
    out.append(f"{config.ZETA_CLASS_NAMES[-1]}  ζ ≥ {e[-1]:.3f}")
    return out


@dataclass(frozen=True)
class ZetaDistribution:
    """Histogram estimate of P(ζ), normalised to unit integral (spec §6).

    Attributes
    ----------
    edges : ndarray, shape (B + 1,)
        Bin edges in ζ (dimensionless), increasing.
    counts : ndarray of int64, shape (B,)
        Number of finite ζ values in each bin [edges[k], edges[k+1]) (the last
        bin includes its right edge).
    density : ndarray, shape (B,)
        P(ζ) in each bin: ``counts / (n * widths)``. ``sum(density * widths)``
        is 1 when every finite value lies within the edges (always for the
        default bins), else the fraction ``(n - n_outside) / n``.
    n : int
        Number of finite values (NaNs, i.e. excluded cells, are dropped).
    n_outside : int
        Finite values outside ``[edges[0], edges[-1]]``.
    """

    edges: np.ndarray
    counts: np.ndarray
    density: np.ndarray
    n: int
    n_outside: int

    @property
    def centers(self) -> np.ndarray:
        """Bin centres, shape (B,)."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    @property
    def widths(self) -> np.ndarray:
        """Bin widths, shape (B,)."""
        return np.diff(self.edges)

    def integral(self) -> float:
        """∫ P(ζ) dζ over the bins (1 unless values fall outside the edges)."""
        return float(np.sum(self.density * self.widths))

    def to_dataframe(self) -> pd.DataFrame:
        """Columns ``zeta_lo, zeta_hi, zeta, count, density`` (one row per bin)."""
        return pd.DataFrame(
            {
                "zeta_lo": self.edges[:-1],
                "zeta_hi": self.edges[1:],
                "zeta": self.centers,
                "count": self.counts,
                "density": self.density,
            }
        )


def zeta_bin_edges(lo: float, hi: float, width: float = config.ZETA_BIN_WIDTH) -> np.ndarray:
    """Bin edges of P(ζ) on the grid 1.0 + k · ``width``, with every class edge inserted.

    Parameters
    ----------
    lo, hi : float
        ζ range to cover (dimensionless); the edges run from the grid point at
        or below ``lo`` to the one at or above ``hi``.
    width : float
        Grid spacing in ζ (default ``config.ZETA_BIN_WIDTH`` = 0.005).

    Returns
    -------
    ndarray, shape (B + 1,)
        Increasing edges. Every edge of paper Table 1
        (``config.ZETA_CLASS_EDGES``) inside the range is an edge, exactly:
        grid points within 10⁻⁹ of a class edge are replaced by it, and a class
        edge off the grid (1.108 with width 0.005) splits its grid bin. So no
        bin straddles two classes, and a value on an edge falls into the upper
        class's bin, as in :func:`zeta_class` (bins are half-open).

    Examples
    --------
    >>> e = zeta_bin_edges(1.10, 1.13)
    >>> [round(float(v), 3) for v in e]
    [1.1, 1.105, 1.108, 1.11, 1.115, 1.12, 1.125, 1.13]
    """
    lo, hi, w = float(lo), float(hi), float(width)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"the ζ range must be finite with lo < hi, got ({lo!r}, {hi!r}).")
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"the bin width must be a positive number, got {width!r}.")
    k0 = math.floor((lo - 1.0) / w + 1e-9)
    k1 = math.ceil((hi - 1.0) / w - 1e-9)
    grid = 1.0 + w * np.arange(k0, max(k1, k0 + 1) + 1)
    tol = 1e-9
    out = list(grid)
    for e in config.ZETA_CLASS_EDGES:
        if not grid[0] < e < grid[-1]:
            continue
        near = np.flatnonzero(np.abs(grid - e) <= tol)
        if near.size:
            out[int(near[0])] = e
        else:
            out.append(e)
    return np.array(sorted(out))


def _default_edges(z: np.ndarray) -> np.ndarray:
    lo, hi = config.ZETA_HIST_RANGE
    if z.size:
        lo = min(lo, float(z.min()))
        hi = max(hi, float(z.max()))
    edges = zeta_bin_edges(lo, hi)
    if z.size and edges[-1] < z.max():  # round-off at the top grid point
        edges = np.append(edges, edges[-1] + config.ZETA_BIN_WIDTH)
    return edges


def zeta_distribution(
    zeta: ArrayLike,
    bins: int | ArrayLike | None = None,
    range: tuple[float, float] | None = None,  # numpy.histogram's name
) -> ZetaDistribution:
    """P(ζ), the probability density of the shape factor, normalised to unit integral.

    Parameters
    ----------
    zeta : array_like
        Shape factors (dimensionless), any shape; NaN (excluded cells) are dropped.
    bins : int or array_like or None
        ``None`` (default): bins of width ``config.ZETA_BIN_WIDTH`` (0.005) on a
        fixed grid from 1.0 with every class edge of paper Table 1 a bin edge
        (:func:`zeta_bin_edges`), covering ``config.ZETA_HIST_RANGE`` and
        extended to every value, so distributions of different packings share
        their bins.
        An int: that many equal bins over ``range`` (default: min..max of the
        data). An array: the bin edges (increasing).
    range : (float, float), optional
        Range of the equal bins when ``bins`` is an int.

    Returns
    -------
    ZetaDistribution
        Edges, counts, density (P(ζ)), number of values and of values outside.

    Examples
    --------
    >>> d = zeta_distribution([1.10, 1.11, 1.12, float("nan")])
    >>> d.n, round(d.integral(), 12)
    (3, 1.0)
    """
    z = _as_zeta(zeta).ravel()
    z = z[np.isfinite(z)]
    if bins is None:
        edges = _default_edges(z)
    elif np.ndim(bins) == 0:
        try:
            nb = int(bins)
        except (TypeError, ValueError):
            raise ValueError(f"bins must be None, a positive int or edges, got {bins!r}.") \
                from None
        if nb < 1 or nb != bins:
            raise ValueError(f"bins must be a positive integer number of bins, got {bins!r}.")
        if range is None:
            if z.size == 0:
                raise ValueError("cannot choose a bin range: no finite ζ values; pass range=.")
            lo, hi = float(z.min()), float(z.max())
            if lo == hi:
                lo, hi = lo - 0.5 * config.ZETA_BIN_WIDTH, hi + 0.5 * config.ZETA_BIN_WIDTH
        else:
            lo, hi = (float(v) for v in range)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"range must be finite (lo, hi) with lo < hi, got {range!r}.")
        edges = np.linspace(lo, hi, nb + 1)
    else:
        edges = np.asarray(bins, dtype=np.float64)
        if edges.ndim != 1 or edges.size < 2 or not np.all(np.isfinite(edges)) or np.any(
            np.diff(edges) <= 0
        ):
            raise ValueError(
                "bin edges must be a 1-D increasing finite array of at least 2 values, "
                f"got {bins!r}."
            )
    counts, _ = np.histogram(z, bins=edges)
    n = int(z.size)
    n_outside = n - int(counts.sum())
    widths = np.diff(edges)
    density = counts / (n * widths) if n else np.zeros(counts.size)
    return ZetaDistribution(edges=edges, counts=counts.astype(np.int64), density=density, n=n,
                            n_outside=n_outside)
