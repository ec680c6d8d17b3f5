"""Random sequential addition of non-overlapping disks in a strip periodic in x.

Shared by the official initial state (:func:`granular.initial_state.initial_positions`,
spec §2) and the loose starts of tests and benchmarks.
"""

from __future__ import annotations

import numpy as np

from compare.jit import njit


@njit(cache=True)
def _rsa_kernel(cand, d, period, ncx, ncy, cell_w, cell_h, y_lo, grid, counts, out, n_out):
    """Accept candidates in order when they overlap no accepted disk.

    ``cand`` (M, 2) candidate centres; ``grid`` (ncx, ncy, cap) accepted-disk
    indices per cell; ``counts`` (ncx, ncy); ``out`` (N, 2) accepted centres,
    ``n_out`` how many are already accepted. Returns the new ``n_out``.
    """
    n_max = out.shape[0]
    cap = grid.shape[2]
    d2 = d * d
    for k in range(cand.shape[0]):
        if n_out >= n_max:
            break
        x = cand[k, 0]
        y = cand[k, 1]
        cx = min(int(x / cell_w), ncx - 1)
        cy = min(int((y - y_lo) / cell_h), ncy - 1)
        ok = True
        for dx in range(-1, 2):
            ix = (cx + dx) % ncx
            for dy in range(-1, 2):
                iy = cy + dy
                if iy < 0 or iy >= ncy:
                    continue
                for m in range(counts[ix, iy]):
                    j = grid[ix, iy, m]
                    rx = x - out[j, 0]
                    rx -= period * np.floor(rx / period + 0.5)
                    ry = y - out[j, 1]
                    if rx * rx + ry * ry < d2:
                        ok = False
                        break
                if not ok:
                    break
            if not ok:
                break
        if ok and counts[cx, cy] < cap:
            out[n_out, 0] = x
            out[n_out, 1] = y
            grid[cx, cy, counts[cx, cy]] = n_out
            counts[cx, cy] += 1
            n_out += 1
    return n_out


def random_sequential_addition(n: int, rng: np.random.Generator, d: float, period: float,
                               y_lo: float, y_hi: float, max_candidates: int):
    """Place up to ``n`` disks by random sequential addition.

    Candidate centres are uniform in ``[0, period) × [y_lo, y_hi]`` and drawn in
    batches from ``rng``; each is kept when it overlaps no disk kept before
    (minimum image in x), until ``n`` are kept or ``max_candidates`` are spent.

    Parameters
    ----------
    n : int
        Wanted number of disks.
    rng : numpy.random.Generator
        Source of the candidates (consumed deterministically).
    d, period : float
        Disk diameter and box width, units L (period >= d).
    y_lo, y_hi : float
        Range of the centres' heights, units L.
    max_candidates : int
        Budget of candidates.

    Returns
    -------
    out : ndarray, shape (n, 2)
        Centres, units L; only the first ``placed`` rows are set.
    placed : int
        How many disks were placed (``n`` on success).
    """
    ncx = max(1, int(period / d))
    cell_w = period / ncx
    ncy = max(1, int((y_hi - y_lo) / d))
    cell_h = (y_hi - y_lo) / ncy if y_hi > y_lo else d  # >= d
    grid = np.empty((ncx, ncy, 16), dtype=np.int64)
    counts = np.zeros((ncx, ncy), dtype=np.int64)
    out = np.empty((n, 2))
    placed = 0
    budget = max_candidates
    batch = max(4 * n, 1024)
    while placed < n and budget > 0:
        m = min(batch, budget)
        cand = np.column_stack([rng.uniform(0.0, period, m), rng.uniform(y_lo, y_hi, m)])
        budget -= m
        placed = _rsa_kernel(cand, d, period, ncx, ncy, cell_w, cell_h, y_lo, grid, counts,
                             out, placed)
    return out, placed
