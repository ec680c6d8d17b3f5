"""The initial state of a run (spec §2): random non-overlapping disks above the bed.

``N`` disks are placed by random sequential addition in a strip above the
rough bed at packing fraction 0.5, with zero velocities; the engine then
settles them under gravity, and that settled packing is tap 0 of the run
(:mod:`granular.runner`). Units: simulation units of spec §1 (lengths in L).
"""

from __future__ import annotations

import math

import numpy as np

from granular import config
from granular.rsa import random_sequential_addition

__all__ = ["INITIAL_FILL_FRACTION", "fill_height", "initial_positions"]

#: Packing fraction of the dilute initial column (spec §2, paper §2: "ρ = 0.5").
INITIAL_FILL_FRACTION = 0.5
#: Random sequential addition: candidate positions tried per disk before the
#: initial strip is made taller (ours; only ever reached for tiny N, where a
#: strip one or two diameters high cannot hold fraction 0.5 by RSA).
RSA_ATTEMPTS_PER_DISK = 2000
#: Factor by which the initial strip grows after an RSA failure (ours).
RSA_GROWTH = 1.1


def fill_height(n: int, d: float, period: float = config.PERIOD) -> float:
    """Top ``H0`` of the initial strip ``[d/2, H0]`` that holds ``n`` disks at fraction 0.5.

    **(ours)** spec §2 puts the disks in ``[0, L) × [d/2, 0.5 L]`` "at packing
    fraction 0.5"; for the paper's N = 1000, d = 0.01784 those two statements
    agree only approximately. We keep the fraction exact for every ``n``: the
    strip between the bed tops (``y = d/2``) and ``H0`` has area
    ``n π d² / 4 / 0.5`` (so ``H0 = 0.5089`` for N = 1000), and it is at least
    one diameter high so that any ``n >= 1`` fits.

    Parameters
    ----------
    n : int
        Number of mobile disks.
    d : float
        Disk diameter, units of L.
    period : float
        Box width L, units of L.

    Returns
    -------
    float
        ``H0``, units of L.
    """
    strip = n * math.pi * d * d / 4.0 / (INITIAL_FILL_FRACTION * period)
    return d / 2.0 + max(strip, d)


def initial_positions(
    n: int, rng: np.random.Generator, d: float, period: float = config.PERIOD
) -> np.ndarray:
    """Random non-overlapping disk centres for the initial state (spec §2).

    Random sequential addition: candidate centres uniform in
    ``[0, L) × [d, H0 − d/2]`` (disks between the bed tops ``y = d/2`` and
    ``H0`` of :func:`fill_height`, clear of every bed disk since bed centres lie
    on ``y = 0``), each kept when it overlaps no disk kept before (periodic in
    x). **(ours)** If ``RSA_ATTEMPTS_PER_DISK · n`` candidates do not place all
    disks (only for tiny ``n``), the strip is made 10 % taller and RSA restarts.

    Parameters
    ----------
    n : int
        Number of disks, >= 1.
    rng : numpy.random.Generator
        Source of randomness (consumed deterministically).
    d : float
        Disk diameter, units of L.
    period : float
        Box width L (periodic in x), units of L.

    Returns
    -------
    ndarray, shape (n, 2)
        Centres (x, y), x in [0, L), y in [d, H0 − d/2], units of L; pairwise
        distances >= d (minimum image in x).
    """
    if n < 1:
        raise ValueError(f"n must be a positive number of disks, got {n!r}.")
    if not (d > 0 and period >= d):
        raise ValueError(f"need 0 < d <= period, got d={d!r}, period={period!r}.")
    top = fill_height(n, d, period)
    while True:
        out, placed = random_sequential_addition(n, rng, d, period, d, max(top - d / 2.0, d),
                                                 RSA_ATTEMPTS_PER_DISK * n)
        if placed == n:
            return out
        top = d / 2.0 + (top - d / 2.0) * RSA_GROWTH
