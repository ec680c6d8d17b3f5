"""Exact packing fraction of disks in a rectangle or a polygon (spec §5).

ρ = Σ_i area(disk_i ∩ R) / area(R), with the exact circle–rectangle
intersection. One implementation serves the simulation (``granular``) and the
experiment (``imaging``), so the two sides measure density the same way.

The area of a disk of radius r centred at the origin inside the quadrant
{X < a, Y < b} is written as an integral over X of the clipped chord,
∫ max(0, min(b, h(X)) + h(X)) dX with h(X) = √(r² − X²), whose primitive is
closed-form: H(X) = (X h(X) + r² asin(X/r)) / 2. The rectangle area follows by
inclusion–exclusion over its four corners.

A simple polygon (any container: a hopper, a tilted box) is handled by
:func:`disk_polygon_area`: the polygon is a signed sum of the triangles
(centre, vᵢ, vᵢ₊₁) over its edges, and the area of a disk centred at the
triangle's apex inside such a triangle is exact: the edge vᵢ→vᵢ₊₁ is cut at
its intersections with the circle, a piece inside the circle contributes
its triangle (p × q)/2 and a piece outside its circular sector r² θ/2, θ the
signed angle between p and q.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "disk_polygon_area",
    "disk_rectangle_area",
    "packing_fraction",
    "polygon_area",
    "polygon_packing_fraction",
]


def _half_chord_primitive(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """∫_0^x √(r² − X²) dX for |x| ≤ r (elementwise)."""
    u = np.clip(x / r, -1.0, 1.0)
    return 0.5 * r * r * (u * np.sqrt(1.0 - u * u) + np.arcsin(u))


def _quadrant_area(a: np.ndarray, b: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Area of {X < a, Y < b} ∩ disk(0, r), elementwise, exact."""
    a = np.clip(a, -r, r)
    b = np.clip(b, -r, r)
    H = _half_chord_primitive
    # |b| = h(X) at X = ±w; for |X| < w the chord top is clipped by b.
    w = np.sqrt(np.maximum(r * r - b * b, 0.0))
    # Integrand g(X) on [-r, a]:
    #   b >= 0: g = 2h for |X| >= w, g = b + h for |X| < w
    #   b <  0: g = 0  for |X| >= w, g = b + h for |X| < w
    lo = np.minimum(a, -w)  # end of the left outer piece
    mid = np.clip(a, -w, w)  # end of the middle piece
    outer_left = 2.0 * (H(lo, r) - H(-r, r))
    middle = b * (mid + w) + (H(mid, r) - H(-w, r))
    outer_right = 2.0 * (H(np.maximum(a, w), r) - H(w, r))
    return np.where(b >= 0.0, outer_left + outer_right, 0.0) + middle


def disk_rectangle_area(
    centers: np.ndarray, radii: np.ndarray | float, region: Sequence[float]
) -> np.ndarray:
    """Exact area of each disk inside the rectangle ``region``.

    Parameters
    ----------
    centers : ndarray, shape (N, 2)
        Disk centres (x, y), in any length unit.
    radii : float or ndarray, shape (N,)
        Disk radii, same unit as ``centers``.
    region : sequence of 4 floats
        Rectangle (x0, x1, y0, y1) with x0 < x1 and y0 < y1, same unit.

    Returns
    -------
    ndarray, shape (N,)
        area(disk_i ∩ region), in the unit squared.
    """
    c, r, (x0, x1, y0, y1) = _validate(centers, radii, region)
    dx0, dx1 = x0 - c[:, 0], x1 - c[:, 0]
    dy0, dy1 = y0 - c[:, 1], y1 - c[:, 1]
    area = (
        _quadrant_area(dx1, dy1, r)
        - _quadrant_area(dx0, dy1, r)
        - _quadrant_area(dx1, dy0, r)
        + _quadrant_area(dx0, dy0, r)
    )
    return np.maximum(area, 0.0)


def packing_fraction(
    centers: np.ndarray,
    radii: np.ndarray | float,
    region: Sequence[float],
    period: float | None = None,
) -> float:
    """Area fraction of disks inside a rectangular measuring region (spec §5).

    Parameters
    ----------
    centers : ndarray, shape (N, 2)
        Disk centres (x, y); simulation units (L = 1) or mm.
    radii : float or ndarray, shape (N,)
        Disk radii, same unit as ``centers``.
    region : sequence of 4 floats
        Measuring rectangle R = (x0, x1, y0, y1), same unit, x0 < x1, y0 < y1.
    period : float, optional
        Box width for a box periodic in x (simulation). Each disk is then also
        counted through its images at x ± period, so a disk cut by x = 0 or
        x = L contributes its full area to R = [0, L) × [y0, y1]. Requires
        ``x1 - x0 <= period``. ``None`` (default) treats the disks as an open
        set (experiment).

    Returns
    -------
    float
        ρ = Σ_i area(disk_i ∩ R) / area(R), dimensionless.

    Raises
    ------
    ValueError
        On non-finite or mis-shaped input, non-positive radii, an empty or
        inverted region, or a region wider than the period.
    """
    c, r, (x0, x1, y0, y1) = _validate(centers, radii, region)
    if period is not None:
        if not np.isfinite(period) or period <= 0:
            raise ValueError(f"period must be a positive finite box width, got {period!r}.")
        if x1 - x0 > period * (1 + 1e-12):
            raise ValueError(
                f"region width {x1 - x0!r} exceeds the period {period!r}; a periodic "
                "measuring region can be at most one period wide."
            )
        shifts = (-period, 0.0, period)
        c = np.concatenate([c + np.array([s, 0.0]) for s in shifts])
        r = np.tile(r, 3)
    covered = disk_rectangle_area(c, r, (x0, x1, y0, y1)).sum()
    return float(covered / ((x1 - x0) * (y1 - y0)))


def polygon_area(vertices: np.ndarray) -> float:
    """Area of a simple polygon (shoelace formula), whatever its orientation.

    Parameters
    ----------
    vertices : ndarray, shape (M, 2)
        Vertices (x, y) in order, M ≥ 3, not repeating the first.

    Returns
    -------
    float
        The area, in the vertices' unit squared.
    """
    v = _validate_polygon(vertices)
    x, y = v[:, 0], v[:, 1]
    return float(abs(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def _sector_triangle(px, py, qx, qy, r):
    """Signed area of disk(0, r) ∩ triangle(0, p, q), elementwise over disks (exact)."""
    dx, dy = qx - px, qy - py
    a = dx * dx + dy * dy
    b = px * dx + py * dy
    c = px * px + py * py - r * r
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    safe = np.where(a > 0, a, 1.0)
    t1 = np.where(disc > 0, np.clip((-b - root) / safe, 0.0, 1.0), 0.0)
    t2 = np.where(disc > 0, np.clip((-b + root) / safe, 0.0, 1.0), 0.0)
    total = np.zeros_like(r)
    for ta, tb in ((0.0, t1), (t1, t2), (t2, 1.0)):
        ax, ay = px + ta * dx, py + ta * dy
        bx, by = px + tb * dx, py + tb * dy
        mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
        cross = ax * by - ay * bx
        inside = mx * mx + my * my < r * r
        sector = 0.5 * r * r * np.arctan2(cross, ax * bx + ay * by)
        total += np.where(inside, 0.5 * cross, sector)
    return total


def disk_polygon_area(
    centers: np.ndarray, radii: np.ndarray | float, vertices: np.ndarray
) -> np.ndarray:
    """Exact area of each disk inside a simple polygon (module docstring).

    Parameters
    ----------
    centers : ndarray, shape (N, 2)
        Disk centres (x, y), in any length unit.
    radii : float or ndarray, shape (N,)
        Disk radii, same unit.
    vertices : ndarray, shape (M, 2)
        The polygon's vertices in order (either orientation), M ≥ 3, same unit.

    Returns
    -------
    ndarray, shape (N,)
        area(disk_i ∩ polygon), in the unit squared.
    """
    v = _validate_polygon(vertices)
    c, r, _ = _validate(centers, radii, (0.0, 1.0, 0.0, 1.0))
    total = np.zeros(len(c))
    w = np.roll(v, -1, axis=0)
    for (ax, ay), (bx, by) in zip(v, w, strict=True):
        total += _sector_triangle(ax - c[:, 0], ay - c[:, 1], bx - c[:, 0], by - c[:, 1], r)
    return np.clip(np.abs(total), 0.0, np.pi * r * r)


def polygon_packing_fraction(
    centers: np.ndarray, radii: np.ndarray | float, vertices: np.ndarray
) -> float:
    """ρ = Σ area(disk_i ∩ P) / area(P) for a simple polygon P (spec §5), dimensionless.

    Raises
    ------
    ValueError
        On non-finite or mis-shaped input, non-positive radii, or a polygon
        with fewer than 3 vertices or no area.
    """
    return float(disk_polygon_area(centers, radii, vertices).sum() / polygon_area(vertices))


def _validate_polygon(vertices) -> np.ndarray:
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise ValueError(f"a polygon needs shape (M >= 3, 2) vertices, got shape {v.shape}.")
    if not np.all(np.isfinite(v)):
        raise ValueError("the polygon's vertices must be finite.")
    x, y = v[:, 0], v[:, 1]
    if abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) <= 1e-12 * max(np.ptp(v) ** 2, 1e-300):
        raise ValueError("the polygon has no area (its vertices are collinear or repeated).")
    return v


def _validate(centers, radii, region):
    c = np.asarray(centers, dtype=float)
    if c.ndim != 2 or c.shape[1] != 2:
        raise ValueError(f"centers must have shape (N, 2), got shape {c.shape}.")
    if not np.all(np.isfinite(c)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(c), axis=1))[0])
        raise ValueError(f"centers must be finite; centre {bad} is {c[bad].tolist()}.")
    r = np.broadcast_to(np.asarray(radii, dtype=float), (c.shape[0],)).astype(float)
    if not np.all(np.isfinite(r) & (r > 0)):
        bad = int(np.flatnonzero(~(np.isfinite(r) & (r > 0)))[0])
        raise ValueError(f"radii must be positive and finite; radius {bad} is {r[bad]!r}.")
    reg = np.asarray(region, dtype=float)
    if reg.shape != (4,) or not np.all(np.isfinite(reg)):
        raise ValueError(f"region must be four finite numbers (x0, x1, y0, y1), got {region!r}.")
    x0, x1, y0, y1 = reg
    if not (x1 > x0 and y1 > y0):
        raise ValueError(
            f"region (x0, x1, y0, y1) = {tuple(reg.tolist())} is empty; "
            "expected x0 < x1 and y0 < y1."
        )
    return c, r, (x0, x1, y0, y1)
