"""The measurement-chain round trip: does the detector change P(ζ)? (issue 6)

A packing whose disk centres are known exactly (a simulated packing, or a
dense packing generated in mm) is rendered as a synthetic flatbed scan
(``imaging.synthetic.render_scan``: blur, noise, dust, uneven lamp), the disks
are detected (``imaging.detect.detect_disks``), the detected centres are
matched to the true ones, and P(ζ) of the detected centres is compared with
P(ζ) of the true centres, both in the same measuring region with the
experiment's cell rule (spec §6: the cells of the disks whose centres lie in
the measuring region count). This measures the effect of the whole scanning
and detection chain on P(ζ).

What is reported
----------------
* Matching: recall, precision, centre RMSE (px and in units of d).
* Pooled-cell KS distance and p-value, W₁ (ζ units) between all detected and
  all true cells -- but the detected and true cells of one packing are
  *paired* (same disks), so the pooled p-value is meaningless here beyond
  "no detectable difference"; see ``compare.stats`` for why pooled p-values
  are too small in general.
* The configuration-level permutation test (``compare.stats``): detected
  packings vs true packings, the packing as unit. With k packings per group
  the smallest attainable p-value is 2/C(2k, k) (k = 5: 0.008).
* The **paired** view, which is what tells the detector's effect from the
  ensemble's: the KS distance between detected and true ζ of the *same*
  packing, against the KS distance between the true ζ of two *different*
  packings (the packing-to-packing variability every comparison with a
  simulation has to live with). Their ratio is the detector's share.

A deliberately corrupted detection (``jitter_d``: centres displaced by a
Gaussian of this many diameters per coordinate) checks that the chain can
detect a difference at all.

Geometry of a rendered simulated packing (ours): the x-periodic strip
[0, L) is drawn as a scan of width L (disks crossing x = 0 or x = L drawn
cut, from their periodic images), y flipped to image orientation, the bed
disks included, a margin of ``RENDER_MARGIN_D`` diameters around; the
measuring region is the simulation's (spec §5: 3 d above the floor to
h_s − 3 d) cut to ≥ 3 d from the left and right image borders.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from compare import config as ccfg
from compare import stats
from compare.arguments import as_real
from compare.packing_record import Packing, packing_from_arrays
from imaging.dense_packing import dense_packing
from imaging.detect import detect_disks
from imaging.synthetic import render_scan
from imaging.truth_match import MatchResult, match_centers
from workflows import config as wcfg

__all__ = [
    "ChainResult",
    "MatchResult",
    "RenderedScan",
    "RoundTripResult",
    "chain_packing",
    "generated_packings",
    "match_centers",
    "render_packing",
    "round_trip",
]


# ---------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------
@dataclass
class RenderedScan:
    """A synthetic scan of a packing with its exact truth.

    Attributes
    ----------
    label : str
    image : ndarray of uint8, shape (rows, columns)
    truth : pandas.DataFrame
        ``imaging.synthetic.render_scan`` truth: ``x_px, y_px, r_px, x_mm,
        y_mm, d_mm, cut`` (image coordinates, mm = px · 25.4 / dpi).
    region_mm : tuple of 4 floats
        Measuring region (x0, x1, y0, y1) in image mm.
    dpi : float
    diameter_mm : float
        Nominal disk diameter, mm.
    """

    label: str
    image: np.ndarray = field(repr=False)
    truth: pd.DataFrame = field(repr=False)
    region_mm: tuple[float, float, float, float]
    dpi: float
    diameter_mm: float


def render_packing(
    packing: Packing | pd.DataFrame,
    *,
    dpi: float = wcfg.ROUNDTRIP_DPI,
    diameter_mm: float = wcfg.ROUNDTRIP_DIAMETER_MM,
    seed: int = 0,
    style=None,
    label: str | None = None,
) -> RenderedScan:
    """Render a packing as a synthetic scan (``imaging.synthetic.render_scan``).

    Parameters
    ----------
    packing : compare.packing_record.Packing or pandas.DataFrame
        A simulated packing (``kind="sim"``: centres in units of L, periodic
        in x; rescaled so that its disks are ``diameter_mm`` wide), or a
        packing in mm with columns ``x_mm, y_mm, d_mm`` (e.g.
        ``imaging.dense_packing.dense_packing``), drawn as it is over its
        bounding box [0, max x] x [0, max y].
    dpi : float
        Scan resolution, dots per inch (paper §4: 600).
    diameter_mm : float
        Disk diameter of a rescaled simulated packing, mm (paper §4: 4-6 mm).
    seed : int
        Seed of the rendering (faces, dirt, noise).
    style : imaging.synthetic.ScanStyle, optional
        Realism parameters (default: the realistic defaults).
    label : str, optional

    Returns
    -------
    RenderedScan
    """
    dpi = as_real("dpi", dpi, positive=True)
    diameter_mm = as_real("diameter_mm", diameter_mm, positive=True)
    px_per_mm = dpi / ccfg.MM_PER_INCH
    if isinstance(packing, Packing):
        if packing.kind != "sim":
            raise ValueError(
                f"{packing.label}: only simulated packings (kind='sim') are rescaled and "
                "rendered; pass a scan's disks as a DataFrame x_mm, y_mm, d_mm."
            )
        d = packing.diameter
        s = diameter_mm / d  # mm per unit of L
        per = packing.period or 1.0
        m = wcfg.RENDER_MARGIN_D * d
        xy = packing.centers.copy()
        xy[:, 0] = np.mod(xy[:, 0], per)
        bed = packing.bed_x if packing.bed_x is not None else np.empty(0)
        allxy = np.concatenate([xy, np.c_[np.mod(bed, per), np.zeros(bed.size)]])
        # periodic images of disks that reach across x = 0 or x = L
        imgs = [allxy]
        for shift in (-per, per):
            q = allxy + np.array([shift, 0.0])
            imgs.append(q[(q[:, 0] > -d) & (q[:, 0] < per + d)])
        allxy = np.concatenate(imgs)
        y_top = float(xy[:, 1].max()) + 0.5 * d + m
        y_bot = -0.5 * d - m
        width_mm = per * s
        height_mm = (y_top - y_bot) * s
        df = pd.DataFrame({"x_mm": allxy[:, 0] * s, "y_mm": (y_top - allxy[:, 1]) * s,
                           "d_mm": np.full(len(allxy), diameter_mm)})
        reg = packing.region
        if reg is None:
            raise ValueError(f"{packing.label}: no measuring region (packing too shallow).")
        margin = ccfg.REGION_MARGIN_D * diameter_mm
        region = (margin, width_mm - margin, (y_top - reg[3]) * s, (y_top - reg[2]) * s)
        name = label or packing.label
    elif isinstance(packing, pd.DataFrame):
        missing = {"x_mm", "y_mm", "d_mm"} - set(packing.columns)
        if missing:
            raise ValueError(f"packing lacks the columns {sorted(missing)} (x_mm, y_mm, d_mm).")
        df = packing[["x_mm", "y_mm", "d_mm"]].astype(float)
        diameter_mm = float(df["d_mm"].median())
        width_mm = float((df.x_mm + 0.5 * df.d_mm).max())
        height_mm = float((df.y_mm + 0.5 * df.d_mm).max())
        margin = ccfg.REGION_MARGIN_D * diameter_mm
        region = (margin, width_mm - margin, margin, height_mm - margin)
        name = label or "generated"
    else:
        raise ValueError(
            "packing must be a compare.packing_record.Packing or a DataFrame, got "
            f"{type(packing).__name__}."
        )
    if region[1] <= region[0] or region[3] <= region[2]:
        raise ValueError(f"{name}: the packing is too small for a measuring region.")
    shape = (math.ceil(height_mm * px_per_mm), math.ceil(width_mm * px_per_mm))
    image, truth = render_scan(df, shape, dpi=dpi, seed=seed, style=style)
    return RenderedScan(label=name, image=image, truth=truth, region_mm=tuple(map(float, region)),
                        dpi=dpi, diameter_mm=diameter_mm)


def generated_packings(
    n: int,
    *,
    width_d: float = 20.0,
    height_d: float = 20.0,
    rho: float = 0.83,
    diameter_mm: float = wcfg.ROUNDTRIP_DIAMETER_MM,
    seed: int = 0,
) -> list[pd.DataFrame]:
    """``n`` independent dense packings in mm (``imaging.dense_packing.dense_packing``).

    Parameters
    ----------
    n : int
        Number of packings (seeds ``seed``, ``seed + 1``, ...).
    width_d, height_d : float
        Domain size in disk diameters.
    rho : float
        Target packing fraction (0.78-0.86 as in the experiment, paper §4).
    diameter_mm : float
        Disk diameter, mm.
    seed : int
        First seed.

    Returns
    -------
    list of pandas.DataFrame
        Columns ``x_mm, y_mm, d_mm`` (y down), disks inside the domain only.
    """
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"n must be a positive integer, got {n!r}.")
    out = []
    w, h = width_d * diameter_mm, height_d * diameter_mm
    for k in range(int(n)):
        df = dense_packing(w, h, diameter_mm, rho, seed=seed + k)
        r = 0.5 * df["d_mm"]
        inside = (df.x_mm - r >= 0) & (df.x_mm + r <= w) & (df.y_mm - r >= 0) & (df.y_mm + r <= h)
        out.append(df[inside].reset_index(drop=True))
    return out


# ---------------------------------------------------------------------------
# One packing through the chain
# ---------------------------------------------------------------------------
@dataclass
class ChainResult:
    """One packing through render -> detect -> match -> ζ.

    Attributes
    ----------
    label : str
    true : Packing
        The true centres (all disks meeting the image), mm, kind "exp".
    detected : Packing
        The detected non-edge centres (jittered when asked), mm, kind "exp",
        in the same measuring region.
    match : MatchResult
        Detections matched to the truth (mm); ``n_true`` and ``recall`` count
        the disks entirely inside the image, ``n_detected`` and ``precision``
        the detections not flagged ``edge``.
    ks : float
        KS distance between the detected and true ζ of this packing.
    wasserstein : float
        W₁ between them, ζ units.
    dpi : float
        Resolution of the scan, dots per inch.
    d_bias : float
        Mean relative diameter error of the matched detections,
        mean(d_detected) / mean(d_true) − 1 (dimensionless); it biases the
        detected ρ by about twice as much.
    scan : RenderedScan or None
        The scan (kept only when asked).
    detections : pandas.DataFrame
        The detector's full table (px and mm).
    """

    label: str
    true: Packing
    detected: Packing
    match: MatchResult
    ks: float
    wasserstein: float
    dpi: float
    d_bias: float
    detections: pd.DataFrame = field(repr=False)
    scan: RenderedScan | None = field(default=None, repr=False)

    def summary(self) -> dict:
        """One row of the round-trip table."""
        d_mm = self.true.diameter
        return {
            "packing": self.label,
            "n_true": self.match.n_true,
            "n_detected": self.match.n_detected,
            "recall": self.match.recall,
            "precision": self.match.precision,
            "rmse_px": self.match.rmse * self.dpi / ccfg.MM_PER_INCH,
            "rmse_d": self.match.rmse / d_mm,
            "cells_true": self.true.n_valid,
            "cells_detected": self.detected.n_valid,
            "rho_true": self.true.rho,
            "rho_detected": self.detected.rho,
            "d_bias": self.d_bias,
            "ks": self.ks,
            "wasserstein": self.wasserstein,
        }


def chain_packing(
    scan: RenderedScan,
    *,
    jitter_d: float = 0.0,
    seed: int = 0,
    keep_scan: bool = False,
    detect_kwargs: dict | None = None,
) -> ChainResult:
    """Detect the disks of a rendered scan and compare their ζ with the truth's.

    Parameters
    ----------
    scan : RenderedScan
        From :func:`render_packing`.
    jitter_d : float
        Corrupt the detected centres by a Gaussian displacement with this
        standard deviation per coordinate, in disk diameters (0: none).
    seed : int
        Seed of the jitter.
    keep_scan : bool
        Keep the image in the result (for the overlay figure).
    detect_kwargs : dict, optional
        Passed to ``imaging.detect.detect_disks`` (default: the nominal
        diameter, i.e. ``diameter_mm=scan.diameter_mm``).

    Returns
    -------
    ChainResult
    """
    if not isinstance(scan, RenderedScan):
        raise ValueError(f"scan must be a RenderedScan, got {type(scan).__name__}.")
    if not (math.isfinite(jitter_d) and jitter_d >= 0):
        raise ValueError(f"jitter_d must be a non-negative number of diameters, got {jitter_d!r}.")
    kw = {"diameter_mm": scan.diameter_mm}
    kw.update(detect_kwargs or {})
    det = detect_disks(scan.image, dpi=scan.dpi, **kw)
    d_mm = scan.diameter_mm
    truth = scan.truth
    t_xy = truth[["x_mm", "y_mm"]].to_numpy()
    keep = ~det["edge"].astype(bool).to_numpy()
    q_xy = det.loc[keep, ["x_mm", "y_mm"]].to_numpy()
    q_d = det.loc[keep, "d_mm"].to_numpy()
    match = match_centers(t_xy, det[["x_mm", "y_mm"]].to_numpy(),
                          wcfg.MATCH_RADIUS_D * d_mm)
    # recall over the disks entirely inside the image (a disk cut by the border
    # need not be found), precision over the detections not flagged `edge`
    cut = truth["cut"].to_numpy(dtype=bool) if "cut" in truth else np.zeros(len(truth), bool)
    found_t = np.zeros(len(truth), bool)
    found_t[match.pairs[:, 0]] = True
    found_d = np.zeros(len(det), bool)
    found_d[match.pairs[:, 1]] = True
    match = MatchResult(pairs=match.pairs, n_true=int((~cut).sum()), n_detected=int(keep.sum()),
                        n_matched=match.n_matched,
                        recall=float(found_t[~cut].mean()) if (~cut).any() else math.nan,
                        precision=float(found_d[keep].mean()) if keep.any() else math.nan,
                        rmse=match.rmse)
    if jitter_d > 0:
        rng = np.random.default_rng(seed)
        q_xy = q_xy + rng.normal(0.0, jitter_d * d_mm, q_xy.shape)
    true_pk = packing_from_arrays(t_xy, float(truth["d_mm"].median()), kind="exp",
                                  label=f"{scan.label} (true)", unit="mm",
                                  region=scan.region_mm, diameters=truth["d_mm"].to_numpy())
    # the cell rule's margin and the probe use the true diameter on both
    # sides, so that they select the same cells: otherwise the detector's
    # diameter bias (d_bias, ~-0.7 %) moves a few cells across the region's
    # edge and the comparison mixes that with the centre errors. ρ uses the detected
    # diameters (its bias is reported as rho_detected - rho_true).
    det_pk = packing_from_arrays(q_xy, true_pk.diameter, kind="exp",
                                 label=f"{scan.label} (detected)", unit="mm",
                                 region=scan.region_mm, diameters=q_d,
                                 meta={"jitter_d": jitter_d,
                                       "median_detected_d_mm": float(np.median(q_d))})
    zt, zd = true_pk.zeta, det_pk.zeta
    if zt.size == 0 or zd.size == 0:
        raise ValueError(f"{scan.label}: no valid cells in the measuring region {scan.region_mm}.")
    ks = _ks_distance(zd, zt)
    return ChainResult(label=scan.label, true=true_pk, detected=det_pk, match=match, ks=ks,
                       wasserstein=stats.wasserstein(zd, zt).statistic, dpi=scan.dpi,
                       d_bias=_diameter_bias(truth, det, match), detections=det,
                       scan=scan if keep_scan else None)


def _ks_distance(a, b) -> float:
    """KS distance only; scipy's warning about its exact p-value is irrelevant here."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="ks_2samp: Exact calculation unsuccessful")
        return stats.ks_test(a, b).statistic


def _diameter_bias(truth: pd.DataFrame, det: pd.DataFrame, match: MatchResult) -> float:
    if match.n_matched == 0:
        return math.nan
    dt = truth["d_mm"].to_numpy()[match.pairs[:, 0]]
    dd = det["d_mm"].to_numpy()[match.pairs[:, 1]]
    return float(dd.mean() / dt.mean() - 1.0)


# ---------------------------------------------------------------------------
# Several packings: the round trip
# ---------------------------------------------------------------------------
@dataclass
class RoundTripResult:
    """The round trip over several packings.

    Attributes
    ----------
    chains : list of ChainResult
    pooled_ks : stats.KSResult
        Detected vs true, all cells pooled (paired data: see module docstring).
    pooled_wasserstein : stats.WassersteinResult
    permutation : stats.PermutationResult or None
        Detected packings vs true packings, the packing as unit (needs ≥ 2).
    paired_ks : ndarray, shape (k,)
        KS(detected_i, true_i) per packing.
    between_ks : ndarray, shape (k (k - 1) / 2,)
        KS(true_i, true_j), i < j: the packing-to-packing baseline.
    jitter_d : float
    """

    chains: list[ChainResult]
    pooled_ks: stats.KSResult
    pooled_wasserstein: stats.WassersteinResult
    permutation: stats.PermutationResult | None
    paired_ks: np.ndarray
    between_ks: np.ndarray
    jitter_d: float

    @property
    def detector_share(self) -> float:
        """Median paired KS / median between-packing KS (< 1: the detector's effect is smaller)."""
        if self.between_ks.size == 0:
            return math.nan
        return float(np.median(self.paired_ks) / np.median(self.between_ks))

    def table(self) -> pd.DataFrame:
        """One row per packing (:meth:`ChainResult.summary`)."""
        return pd.DataFrame([c.summary() for c in self.chains])

    def summary(self) -> dict:
        """The headline numbers, JSON-friendly."""
        tb = self.table()
        return {
            "packings": len(self.chains),
            "jitter_d": self.jitter_d,
            "recall_min": float(tb["recall"].min()),
            "precision_min": float(tb["precision"].min()),
            "rmse_px_median": float(tb["rmse_px"].median()),
            "rmse_d_median": float(tb["rmse_d"].median()),
            "d_bias_median": float(tb["d_bias"].median()),
            "rho_bias_median": float((tb["rho_detected"] - tb["rho_true"]).median()),
            "cells_true": int(tb["cells_true"].sum()),
            "cells_detected": int(tb["cells_detected"].sum()),
            "pooled_ks": self.pooled_ks.statistic,
            "pooled_ks_pvalue": self.pooled_ks.pvalue,
            "pooled_wasserstein": self.pooled_wasserstein.statistic,
            "permutation_statistic": None if self.permutation is None
            else self.permutation.statistic,
            "permutation_pvalue": None if self.permutation is None else self.permutation.pvalue,
            "permutation_exact": None if self.permutation is None else self.permutation.exact,
            "paired_ks_median": float(np.median(self.paired_ks)),
            "between_ks_median": float(np.median(self.between_ks))
            if self.between_ks.size else None,
            "detector_share": self.detector_share,
        }


def round_trip(
    packings: Sequence[Packing | pd.DataFrame],
    *,
    dpi: float = wcfg.ROUNDTRIP_DPI,
    diameter_mm: float = wcfg.ROUNDTRIP_DIAMETER_MM,
    jitter_d: float = 0.0,
    seed: int = 0,
    n_permutations: int = ccfg.N_PERMUTATIONS,
    keep_scans: bool = False,
    style=None,
    progress: bool = False,
) -> RoundTripResult:
    """Run every packing through the chain and compare detected with true P(ζ).

    Parameters
    ----------
    packings : sequence of Packing (kind "sim") or DataFrame (x_mm, y_mm, d_mm)
        Packings with exactly known centres; at least one, at least two for
        the configuration-level test.
    dpi, diameter_mm, style
        Rendering (:func:`render_packing`).
    jitter_d : float
        Corrupt the detections (:func:`chain_packing`), in diameters.
    seed : int
        Packing k is rendered with seed ``seed + k`` and jittered with seed
        ``seed + 1000 + k``.
    n_permutations : int
        Random labelings when there are too many packings for the exact test.
    keep_scans : bool
        Keep the images (memory: ~10 MB per full-size scan).
    progress : bool
        tqdm bar over packings.

    Returns
    -------
    RoundTripResult
    """
    items = list(packings)
    if not items:
        raise ValueError("packings is empty; pass at least one packing with known centres.")
    chains = []
    for k, pk in enumerate(tqdm(items, desc="round trip", disable=not progress)):
        label = pk.label if isinstance(pk, Packing) else f"packing {k}"
        scan = render_packing(pk, dpi=dpi, diameter_mm=diameter_mm, seed=seed + k, style=style,
                              label=label)
        chains.append(chain_packing(scan, jitter_d=jitter_d, seed=seed + 1000 + k,
                                    keep_scan=keep_scans))
    zd = [c.detected.zeta for c in chains]
    zt = [c.true.zeta for c in chains]
    perm = None
    if len(chains) >= 2:
        perm = stats.permutation_test_configurations(zd, zt, statistic="ks",
                                                     n_permutations=n_permutations, seed=seed)
    paired = np.array([c.ks for c in chains])
    between = np.array([_ks_distance(zt[i], zt[j])
                        for i in range(len(zt)) for j in range(i + 1, len(zt))])
    return RoundTripResult(chains=chains, pooled_ks=stats.ks_test(zd, zt),
                           pooled_wasserstein=stats.wasserstein(zd, zt), permutation=perm,
                           paired_ks=paired, between_ks=between, jitter_d=float(jitter_d))
