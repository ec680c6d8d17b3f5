"""Detections against the truth: match centres, count misses and false detections.

The one matcher of the project, used by the tests, ``benchmarks/bench_detect.py``
and the measurement round trip (:mod:`workflows.roundtrip`). Two centres are
matched when each is the other's nearest neighbour and they are closer than
``max_distance``: a one-to-one matching that, with ``max_distance`` ≤ d/2, can
never pair a detection with a neighbour of its disk (neighbours are ≥ 1 d
apart).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from compare.arguments import as_real

__all__ = ["MatchResult", "match_centers", "score_detection"]


@dataclass(frozen=True)
class MatchResult:
    """Detected centres matched one-to-one to true centres.

    Attributes
    ----------
    pairs : ndarray of int, shape (M, 2)
        (true index, detected index) of each match.
    n_true, n_detected, n_matched : int
    recall : float
        n_matched / n_true.
    precision : float
        n_matched / n_detected.
    rmse : float
        RMS centre error of the matches, units of the inputs.
    """

    pairs: np.ndarray = field(repr=False)
    n_true: int
    n_detected: int
    n_matched: int
    recall: float
    precision: float
    rmse: float


def match_centers(true_xy: np.ndarray, detected_xy: np.ndarray, max_distance: float) -> MatchResult:
    """Match detected to true centres: mutual nearest neighbours closer than ``max_distance``.

    Parameters
    ----------
    true_xy : ndarray, shape (N, 2)
        True centres, any length unit.
    detected_xy : ndarray, shape (M, 2)
        Detected centres, same unit as ``true_xy``.
    max_distance : float
        Largest accepted distance, same unit, > 0; half a diameter can never
        pair a detection with a neighbour of its disk.

    Returns
    -------
    MatchResult
    """
    t = np.asarray(true_xy, dtype=float).reshape(-1, 2)
    q = np.asarray(detected_xy, dtype=float).reshape(-1, 2)
    r = as_real("max_distance", max_distance, positive=True)
    if len(t) == 0 or len(q) == 0:
        return MatchResult(np.empty((0, 2), int), len(t), len(q), 0, 0.0, 0.0, math.nan)
    dt, it = cKDTree(t).query(q, distance_upper_bound=r)  # nearest true of each detection
    _, iq = cKDTree(q).query(t, distance_upper_bound=r)  # nearest detection of each true
    det = np.flatnonzero(np.isfinite(dt))
    mutual = det[iq[it[det]] == det]
    pairs = np.c_[it[mutual], mutual].astype(int)
    err = np.linalg.norm(t[pairs[:, 0]] - q[pairs[:, 1]], axis=1)
    m = len(pairs)
    return MatchResult(pairs=pairs, n_true=len(t), n_detected=len(q), n_matched=m,
                       recall=m / len(t), precision=m / len(q),
                       rmse=float(np.sqrt(np.mean(err**2))) if m else math.nan)


def score_detection(det: pd.DataFrame, truth: pd.DataFrame, max_distance_px: float) -> dict:
    """Recall, false detections and errors (px) of a detection table against its truth table.

    Parameters
    ----------
    det : pandas.DataFrame
        Detection table (``x_px, y_px, r_px, edge``; optional first-pass
        ``x0_px, y0_px``).
    truth : pandas.DataFrame
        Truth table of the synthetic scan (``x_px, y_px, r_px, cut``).
    max_distance_px : float
        Largest centre distance of a match, px.

    Returns
    -------
    dict
        ``n`` (true disks not cut by the border), ``recall`` (fraction of them
        matched), ``false`` (non-edge detections matched to no true disk,
        cut ones included, as a count), ``dx, dy, dr`` (px, detected − true,
        per match), ``rmse`` (px), ``rmse_demeaned`` (px, the mean offset
        removed), ``offset`` (px, length of the mean offset), and ``dx0, dy0``
        of the first pass when the table has it.
    """
    full = truth[~truth["cut"].astype(bool)].reset_index(drop=True)
    xy_det = det[["x_px", "y_px"]].to_numpy(float)
    m = match_centers(full[["x_px", "y_px"]].to_numpy(float), xy_det, max_distance_px)
    ti, di = m.pairs[:, 0], m.pairs[:, 1]
    dx = det["x_px"].to_numpy(float)[di] - full["x_px"].to_numpy(float)[ti]
    dy = det["y_px"].to_numpy(float)[di] - full["y_px"].to_numpy(float)[ti]
    dr = det["r_px"].to_numpy(float)[di] - full["r_px"].to_numpy(float)[ti]
    everything = match_centers(truth[["x_px", "y_px"]].to_numpy(float), xy_det, max_distance_px)
    matched = np.zeros(len(det), bool)
    matched[everything.pairs[:, 1]] = True
    false = int((~matched & ~det["edge"].to_numpy(bool)).sum())
    out = {
        "n": len(full),
        "recall": m.recall,
        "false": false,
        "dx": dx,
        "dy": dy,
        "dr": dr,
        "rmse": float(np.sqrt(np.mean(dx**2 + dy**2))) if len(dx) else math.nan,
        "rmse_demeaned": float(np.sqrt(np.var(dx) + np.var(dy))) if len(dx) else math.nan,
        "offset": float(np.hypot(dx.mean(), dy.mean())) if len(dx) else math.nan,
    }
    if "x0_px" in det:
        out["dx0"] = det["x0_px"].to_numpy(float)[di] - full["x_px"].to_numpy(float)[ti]
        out["dy0"] = det["y0_px"].to_numpy(float)[di] - full["y_px"].to_numpy(float)[ti]
    return out
