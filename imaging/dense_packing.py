"""Dense, partly crystalline monodisperse disk packings, for synthetic scans.

The generator (ours) imitates what the experiment produces (paper §4): a
packing fraction of 0.78-0.86, hexagonal grains of random orientation
separated by disordered boundaries, disordered patches, most disks touching
or nearly touching a neighbour. It is not a physical simulation; it gives a
detector realistic neighbourhoods to work on, with an exactly known truth.

Algorithm
---------
1. The number of disks N follows from the target packing fraction and the
   domain area. The domain is periodic along every axis without a wall
   (a wall confines instead), so relaxing overlaps cannot change the density.
2. Grain seeds at random (one per ``grain_size_d``² disk areas); every point
   belongs to its nearest seed (a Voronoi tessellation). A crystalline grain
   is filled with a hexagonal lattice of random orientation and offset, at a
   spacing slightly denser than the target; a disordered grain with a jittered
   lattice at the target density.
3. Close conflicts across grain boundaries are dropped, then disks are added
   or removed at random to make exactly N, diameters are drawn within the
   manufacturing tolerance, and overlaps are relaxed away by iterated
   pairwise separation (minimum-image distances on the periodic axes).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from imaging import config
from imaging._pairs import drop_later_of_pairs
from imaging._relax_kernel import fire_relax

__all__ = ["HEX_PACKING_FRACTION", "MAX_PACKING_FRACTION", "dense_packing"]

HEX_PACKING_FRACTION = np.pi / (2.0 * np.sqrt(3.0))  # 0.9069, the densest packing of equal disks
MAX_PACKING_FRACTION = 0.88  # a single crystal at spacing d + 0.05 mm holds 0.874-0.89 (measured)
# defaults as functions of the target packing fraction (ours, tuned so the target is reachable)
_DEFAULT_CRYSTALLINE = ((0.78, 0.82, 0.86), (0.5, 0.7, 0.9))
_DEFAULT_GRAIN_SIZE = ((0.78, 0.82, 0.86), (8.0, 12.0, 16.0))
_DISORDER_PHI = 0.80  # disordered grains start at this density (2-D jamming is ~0.84)
_DISORDER_VACANCY_WEIGHT = 3.0  # vacancies fall 3x more often in disordered grains (ours)
_HOLE_GRID_D = 0.125  # candidate spacing when looking for holes, x d (ours)
_CONFLICT_D = 0.85  # across a grain boundary, of two points closer than this x d one goes (ours)
_MAX_RELAX_STEPS = 20_000  # per attempt (A4 of 4 mm disks at 0.86: 2 039 steps, measured)
_ATTEMPTS = 3
_JITTER_D = 0.15  # displacement (σ) of points in disordered grains, x d (ours)
_OPEN_SIDE_D = 0.8  # a non-wall side of a walled axis confines disk edges this x d outside
_MIN_PERIOD_D = 24.0  # shorter periodic axes are generated this long and cropped (ours)
_OVERLAP_TOL_MM = 1e-7  # relaxation stops when no overlap exceeds this (0.1 nm)


def dense_packing(
    width_mm: float,
    height_mm: float,
    diameter_mm: float,
    packing_fraction: float,
    *,
    seed: int,
    crystalline_fraction: float | None = None,
    grain_size_d: float | None = None,
    diameter_sd_mm: float | None = None,
    walls: tuple[str, ...] = (),
) -> pd.DataFrame:
    """Generate a dense disk packing covering the rectangle [0, width] x [0, height] mm.

    Parameters
    ----------
    width_mm, height_mm : float
        Size of the domain (mm), at least 4 diameters each.
    diameter_mm : float
        Mean disk diameter d (mm), e.g. 4, 5 or 6.
    packing_fraction : float
        Target area fraction ρ of the domain covered by disks, in [0.5, 0.88].
        Met up to one disk area when every side without a wall is at least
        24 d long: the periodic domain then holds N disks with N · mean disk
        area = ρ · domain area. A shorter periodic side is generated 24 d long
        and the domain is a window of it, whose ρ fluctuates around the target.
    seed : int
        Seed of the random generator; the same arguments give the same packing.
    crystalline_fraction : float, optional
        Fraction of the grains that start hexagonal (the rest disordered).
        Default: 0.5 at ρ ≤ 0.78, 0.7 at 0.82, 0.95 at ≥ 0.86 (denser
        packings are more ordered, paper §3), interpolated linearly.
    grain_size_d : float, optional
        Typical grain diameter in disk diameters. Default: 8 at ρ ≤ 0.78, 20
        at 0.82, 60 at ≥ 0.86 (grain boundaries cost density: with the
        defaults the generator reaches ρ ≈ 0.87 at most).
    diameter_sd_mm : float, optional
        Standard deviation of the diameters (mm); default puts the
        manufacturing tolerance (±0.05 mm, paper §4) at 2.5 σ. Diameters are
        clipped to d ± tolerance.
    walls : tuple of str, optional
        Sides of the domain that are container walls: any of ``"left"``
        (x = 0), ``"right"`` (x = width), ``"top"`` (y = 0), ``"bottom"``
        (y = height). Disks stay entirely inside at a wall. An axis without a
        wall is periodic.

    Returns
    -------
    pandas.DataFrame
        One row per disk whose circle meets the domain: ``x_mm``, ``y_mm``,
        ``d_mm`` (mm). Along a periodic axis the disks that stick out of one
        side reappear, cut, on the other, so the packing has no seam. Sorted
        by y then x; y points down as in image coordinates (spec §1).
    """
    for name, value in (
        ("width_mm", width_mm),
        ("height_mm", height_mm),
        ("diameter_mm", diameter_mm),
    ):
        if not (isinstance(value, (int, float, np.number)) and np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite length in mm, got {value!r}.")
    if min(width_mm, height_mm) < 4 * diameter_mm:
        raise ValueError(
            f"the domain {width_mm} x {height_mm} mm must be at least 4 diameters "
            f"({4 * diameter_mm} mm) on each side."
        )
    if not 0.5 <= packing_fraction <= MAX_PACKING_FRACTION:
        raise ValueError(
            f"packing_fraction must lie in [0.5, {MAX_PACKING_FRACTION}], got {packing_fraction!r}."
        )
    if crystalline_fraction is None:
        crystalline_fraction = float(np.interp(packing_fraction, *_DEFAULT_CRYSTALLINE))
    if grain_size_d is None:
        grain_size_d = float(np.interp(packing_fraction, *_DEFAULT_GRAIN_SIZE))
    if not 0.0 <= crystalline_fraction <= 1.0:
        raise ValueError(f"crystalline_fraction must lie in [0, 1], got {crystalline_fraction!r}.")
    if not grain_size_d >= 1.0:
        raise ValueError(f"grain_size_d must be ≥ 1 disk diameter, got {grain_size_d!r}.")
    bad = set(walls) - {"left", "right", "top", "bottom"}
    if bad:
        raise ValueError(
            f"walls must be among 'left', 'right', 'top', 'bottom', got {sorted(bad)}."
        )
    if diameter_sd_mm is None:
        diameter_sd_mm = config.DIAMETER_TOLERANCE_MM / 2.5
    if not diameter_sd_mm >= 0:
        raise ValueError(f"diameter_sd_mm must be ≥ 0, got {diameter_sd_mm!r}.")

    rng = np.random.default_rng(seed)
    d = float(diameter_mm)
    w, h = float(width_mm), float(height_mm)
    periodic = (not {"left", "right"} & set(walls), not {"top", "bottom"} & set(walls))
    m = _OPEN_SIDE_D * d
    box = (  # limits for disk edges on non-periodic axes
        0.0 if "left" in walls else -m,
        w if "right" in walls else w + m,
        0.0 if "top" in walls else -m,
        h if "bottom" in walls else h + m,
    )
    lo = np.array([0.0 if periodic[0] else box[0], 0.0 if periodic[1] else box[2]])
    span = np.array([w if periodic[0] else box[1] - box[0], h if periodic[1] else box[3] - box[2]])
    # a short periodic axis cannot hold a crystal of random orientation without
    # a jammed seam: generate a longer period and return a window of it
    for ax in (0, 1):
        if periodic[ax]:
            span[ax] = max(span[ax], _MIN_PERIOD_D * d)
    mean_area = np.pi / 4.0 * (d * d + diameter_sd_mm**2)
    n_target = round(packing_fraction * span[0] * span[1] / mean_area)

    # grains: Voronoi cells of random seeds. If the relaxation jams (small
    # periodic domains at high ρ), retry with grains twice as large and
    # mostly crystalline; the random stream continues, so this is deterministic.
    for attempt in range(_ATTEMPTS):
        g_size = grain_size_d * 2.0**attempt
        c_frac = crystalline_fraction if attempt == 0 else max(crystalline_fraction, 0.95)
        n_grains = max(1, round(span[0] * span[1] / (g_size * d) ** 2))
        seeds = lo + rng.random((n_grains, 2)) * span
        crystalline = rng.random(n_grains) < c_frac
        # nearly touching crystals and looser disordered grains
        p, disordered = _fill_grains(
            seeds, crystalline, d, diameter_sd_mm, lo, span, periodic, box, rng
        )
        # exactly n_target disks: vacancies (three times likelier in disordered
        # regions), or insertions into the largest holes
        if len(p) > n_target:
            key = rng.random(len(p)) ** np.where(disordered, 1.0 / _DISORDER_VACANCY_WEIGHT, 1.0)
            p = p[np.sort(np.argsort(key)[len(p) - n_target :])]
        elif len(p) < n_target:
            p = np.concatenate([p, _holes(p, n_target - len(p), d, lo, span, periodic, box, rng)])
        dia = (
            d + rng.normal(0.0, diameter_sd_mm, len(p))
            if diameter_sd_mm > 0
            else np.full(len(p), d)
        )
        dia = np.clip(dia, d - config.DIAMETER_TOLERANCE_MM, d + config.DIAMETER_TOLERANCE_MM)
        # relax with radii inflated by 1 ppm so that "overlap ≤ tol" means a true gap
        steps = fire_relax(
            p,
            dia / 2.0 * (1 + 1e-6),
            lo,
            span,
            np.array(periodic),
            np.array(box),
            _OVERLAP_TOL_MM,
            _MAX_RELAX_STEPS,
        )
        if steps >= 0:
            break
    else:
        raise ValueError(
            f"packing_fraction {packing_fraction} jams in a {w:g} x {h:g} mm domain of "
            f"{d:g} mm disks (overlaps did not relax, {_ATTEMPTS} attempts with grains up to "
            f"{grain_size_d * 2 ** (_ATTEMPTS - 1):g} d); lower it or enlarge the domain."
        )

    # output: every disk meeting the domain, with periodic images on periodic axes
    for ax in (0, 1):
        if periodic[ax]:
            shift = np.zeros(2)
            shift[ax] = span[ax]
            p = np.concatenate([p, p - shift, p + shift])
            dia = np.tile(dia, 3)
    rad = dia / 2.0
    keep = (p[:, 0] + rad > 0) & (p[:, 0] - rad < w) & (p[:, 1] + rad > 0) & (p[:, 1] - rad < h)
    df = pd.DataFrame({"x_mm": p[keep, 0], "y_mm": p[keep, 1], "d_mm": dia[keep]})
    return df.sort_values(["y_mm", "x_mm"], ignore_index=True)


def _fill_grains(seeds, crystalline, d, sd, lo, span, periodic, box, rng):
    """Points of every grain, and whether each point is in a disordered grain.

    A crystalline grain holds a hexagonal lattice at spacing d + 2 σ_d (nearly
    touching), a disordered grain a lattice at density ``_DISORDER_PHI``
    jittered by ``_JITTER_D`` d. Of a pair closer than ``_CONFLICT_D`` d across
    a grain boundary or the periodic seam, the later point (random order) is
    dropped; overlaps between disordered points are left to the relaxation.
    """
    seed_tree = _tree(seeds - lo, span, periodic)
    corners = lo + np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]) * span
    pts, owners = [], []
    for g in range(len(seeds)):
        if crystalline[g]:
            a = d + 2.0 * sd
        else:  # hex spacing at density _DISORDER_PHI
            a = np.sqrt(np.pi * d * d / (2.0 * np.sqrt(3.0) * _DISORDER_PHI))
        th = rng.uniform(0.0, np.pi / 3.0)
        e = a * np.array(
            [[np.cos(th), np.sin(th)], [np.cos(th + np.pi / 3), np.sin(th + np.pi / 3)]]
        )
        ij = (corners - seeds[g]) @ np.linalg.inv(e)  # lattice coordinates of the domain corners
        i0, j0 = np.floor(ij.min(axis=0)).astype(int) - 1
        i1, j1 = np.ceil(ij.max(axis=0)).astype(int) + 1
        ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
        q = seeds[g] + np.column_stack([ii.ravel(), jj.ravel()]) @ e
        q = q[np.all((q >= lo) & (q < lo + span), axis=1)]
        q = q[seed_tree.query(q - lo)[1] == g]
        if not crystalline[g]:
            q = _wrap_or_clip(q + rng.normal(0.0, _JITTER_D * d, size=q.shape), lo, span, periodic)
        pts.append(q)
        owners.append(np.full(len(q), g if crystalline[g] else -1))
    p, owner = np.concatenate(pts), np.concatenate(owners)
    r_max = 0.5 * d + 0.5 * config.DIAMETER_TOLERANCE_MM
    for ax in (0, 1):  # a disk must fit between the walls (else rows would jam against them)
        if not periodic[ax]:
            fits = (p[:, ax] >= box[2 * ax] + r_max) & (p[:, ax] <= box[2 * ax + 1] - r_max)
            p, owner = p[fits], owner[fits]
    perm = rng.permutation(len(p))
    p, owner = p[perm], owner[perm]
    alive = np.ones(len(p), dtype=bool)
    pairs = _tree(p - lo, span, periodic).query_pairs(_CONFLICT_D * d, output_type="ndarray")
    pairs = pairs[(owner[pairs[:, 0]] >= 0) | (owner[pairs[:, 1]] >= 0)]
    drop_later_of_pairs(pairs, alive)
    return p[alive], owner[alive] < 0


def _holes(p, k, d, lo, span, periodic, box, rng) -> np.ndarray:
    """k new points at the centres of the largest holes (grid candidates, ≥ d apart)."""
    step = _HOLE_GRID_D * d
    gx, gy = np.meshgrid(np.arange(0.0, span[0], step), np.arange(0.0, span[1], step))
    cand = np.column_stack([gx.ravel(), gy.ravel()]) + rng.uniform(0.0, step, (gx.size, 2))
    cand = lo + np.minimum(cand, span * (1.0 - 1e-9))
    for ax in (0, 1):  # inside the walls
        if not periodic[ax]:
            r = 0.5 * d
            cand = cand[(cand[:, ax] >= box[2 * ax] + r) & (cand[:, ax] <= box[2 * ax + 1] - r)]
    dist, _ = _tree(p - lo, span, periodic).query(cand - lo)
    cand = cand[np.argsort(-dist, kind="stable")[: 20 * k]]  # the largest holes first
    alive = np.ones(len(cand), dtype=bool)
    drop_later_of_pairs(
        _tree(cand - lo, span, periodic).query_pairs(d, output_type="ndarray"), alive
    )
    new = cand[alive][:k]
    if len(new) < k:  # pragma: no cover - only for absurdly dense requests
        new = np.concatenate([new, lo + rng.random((k - len(new), 2)) * span])
    return new


def _tree(q: np.ndarray, span: np.ndarray, periodic: tuple[bool, bool]) -> cKDTree:
    """KD-tree on coordinates relative to the domain origin, toroidal on periodic axes."""
    # a non-periodic axis gets a period far larger than any pair cutoff
    boxsize = np.where(periodic, span, 1e3 * span.max())
    q = np.where(periodic, np.mod(q, span), q + 10.0 * span.max())
    return cKDTree(q, boxsize=boxsize)


def _wrap_or_clip(p, lo, span, periodic) -> np.ndarray:
    p = p.copy()
    for ax in (0, 1):
        if periodic[ax]:
            p[:, ax] = lo[ax] + np.mod(p[:, ax] - lo[ax], span[ax])
        else:
            p[:, ax] = np.clip(p[:, ax], lo[ax], lo[ax] + span[ax])
    return p
