"""One tap (spec §4, paper §2): the expansion and the random velocities.

1. **Expansion**: every mobile disk is raised to ``y' = (1 + ξ) y`` (heights
   from the floor ``y = 0``).
2. **Random velocities**: ``vx, vy`` uniform in ``[-2 v_T, 2 v_T]`` and ``ω``
   uniform in ``[-2 ω_T, 2 ω_T]`` with ``v_T = √(2⟨ΔE_p⟩/m)``,
   ``ω_T = √(2⟨ΔE_p⟩/I)``, ``⟨ΔE_p⟩ = m g ξ ⟨y⟩``, ``I = q m (d/2)²``; the
   mean velocity is subtracted (zero total momentum).
3. **Settling** is the engine's (:meth:`granular.System.settle`), driven by
   :mod:`granular.runner`.

Units: simulation units of spec §1 (L = 1, m = 1, g = 1); lengths in units of
L, velocities in √(gL), angular velocities in √(g/L).
"""

from __future__ import annotations

import math

import numpy as np

from granular import config

__all__ = ["expand", "tap_velocities", "thermal_scales"]


def expand(positions: np.ndarray, xi: float) -> np.ndarray:
    """Vertical expansion of a tap: ``y' = (1 + ξ) y``, x unchanged (spec §4.1).

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
        Disk centres (x, y), y measured from the floor, units of L.
    xi : float
        Expansion factor, dimensionless fraction (0.03 for 3 %).

    Returns
    -------
    ndarray, shape (N, 2)
        New centres (a copy), units of L. Vertical gaps grow by ``1 + ξ`` and
        horizontal ones are unchanged, so no pair comes closer.
    """
    p = np.array(positions, dtype=float, copy=True)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2), got shape {p.shape}.")
    if not (math.isfinite(xi) and xi >= 0):
        raise ValueError(f"xi must be a non-negative fraction, got {xi!r}.")
    p[:, 1] *= 1.0 + xi
    return p


def thermal_scales(
    mean_height: float,
    xi: float,
    d: float,
    q: float,
    gravity: float = config.GRAVITY,
    mass: float = config.MASS,
) -> tuple[float, float]:
    """``(v_T, ω_T)`` of a tap (spec §4.2).

    ``⟨ΔE_p⟩ = m g ξ ⟨y⟩``, ``v_T = √(2⟨ΔE_p⟩/m)``, ``ω_T = √(2⟨ΔE_p⟩/I)`` with
    ``I = q m (d/2)²``.

    Parameters
    ----------
    mean_height : float
        ``⟨y⟩``, mean centre height above the floor *before* expansion, units of L.
    xi : float
        Expansion factor, dimensionless.
    d : float
        Disk diameter, units of L.
    q : float
        Moment-of-inertia factor (I = q m (d/2)²), dimensionless.
    gravity : float
        g, units of g (1 in simulation units).
    mass : float
        m, units of m (1 in simulation units).

    Returns
    -------
    v_T : float
        Velocity scale, units of √(gL).
    omega_T : float
        Angular-velocity scale, units of √(g/L).
    """
    de_p = mass * gravity * xi * mean_height
    if not (math.isfinite(de_p) and de_p >= 0):
        raise ValueError(
            f"the potential-energy gain m g ξ ⟨y⟩ must be finite and >= 0, got {de_p!r}."
        )
    inertia = q * mass * (d / 2.0) ** 2
    return math.sqrt(2.0 * de_p / mass), math.sqrt(2.0 * de_p / inertia)


def tap_velocities(
    rng: np.random.Generator,
    positions: np.ndarray,
    xi: float,
    d: float,
    q: float,
    gravity: float = config.GRAVITY,
) -> tuple[np.ndarray, np.ndarray]:
    """Random velocities of a tap with zero total momentum (spec §4.2).

    Draw order (fixed, so a seed reproduces a run): ``rng.uniform(-2 v_T, 2 v_T,
    size=(N, 2))`` for (vx, vy), then ``rng.uniform(-2 ω_T, 2 ω_T, size=N)`` for
    ω; then the mean of (vx, vy) is subtracted. ω is not centred (spec §4 asks
    for zero linear momentum only).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    positions : ndarray, shape (N, 2)
        Centres *before* expansion (``⟨y⟩`` sets the energy scale), units of L.
    xi, d, q, gravity
        As in :func:`thermal_scales`.

    Returns
    -------
    velocities : ndarray, shape (N, 2)
        Units of √(gL); ``velocities.sum(axis=0)`` is zero to round-off.
    omegas : ndarray, shape (N,)
        Units of √(g/L).
    """
    p = np.asarray(positions, dtype=float)
    n = p.shape[0]
    v_t, w_t = thermal_scales(float(p[:, 1].mean()), xi, d, q, gravity)
    v = rng.uniform(-2.0 * v_t, 2.0 * v_t, size=(n, 2))
    w = rng.uniform(-2.0 * w_t, 2.0 * w_t, size=n)
    v -= v.mean(axis=0)
    return v, w
