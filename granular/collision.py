"""Walton collision rule for frictional inelastic disks (spec §3; paper App. A).

Conventions (spec §3): ``n`` is the unit vector from disk 2 to disk 1 (from the
wall to the disk), ``t = ẑ × n = (-n_y, n_x)``, ``a = d/2``, angular velocities
are along ẑ (counter-clockwise positive).  The relative velocity of the contact
points is ``g = v1 - v2 - a (ω1 + ω2) t`` with normal part ``g_n = g·n`` (< 0
when approaching) and tangential part ``g_t = g·t``.  Masses are m = 1 and
I = q m a².

The impulse on disk 1 is ``Δp = -(m/2)(1 + ε) g_n n - m η g_t t`` with
``η = q (1 + β) / (2 (1 + q))``, ε = ε(|g_n|) of Eq. (A4) and
``β = min{β0, -1 + μ (1 + 1/q)(1 + ε)|g_n|/|g_t|}`` (Eq. A3; the second branch is
Coulomb sliding, |Δp_t| = μ |Δp_n|).  Against an infinite mass the reduced mass
doubles.  After the collision ``g_n' = -ε g_n`` and ``g_t' = -β g_t``.

The private ``@njit`` kernels below take and return floats only; the event
engine (:mod:`granular._engine`) calls exactly these kernels, with one extra
argument ``vcut``: the engine's elastic cutoff (``config.ZENO_SPEED``, ours),
below which the normal restitution is 1.  The public wrappers use ``vcut = 0``,
i.e. the plain Walton rule of spec §3.
"""

from __future__ import annotations

import math

import numpy as np

from compare.arguments import as_real
from compare.jit import njit
from granular import config
from granular.material import Material, _restitution

__all__ = ["pair_collision", "wall_collision"]


@njit(cache=True, inline="always", error_model="numpy")
def _beta(gn_abs, gt_abs, eps, mu, beta0, q):
    """Tangential restitution β of Eq. (A3) (spec §3 form)."""
    if gt_abs == 0.0:
        return beta0
    b = -1.0 + mu * (1.0 + 1.0 / q) * (1.0 + eps) * gn_abs / gt_abs
    return b if b < beta0 else beta0


@njit(cache=True, inline="always", error_model="numpy")
def _contact_rule(gx, gy, nx, ny, tx, ty, eps0, mu, beta0, v0, q, vcut):
    """The part of the rule shared by pair and wall contacts: from the contact
    velocity g, its components (g_n, g_t), ε (1 below ``vcut``), β and η."""
    gn = gx * nx + gy * ny
    gt = gx * tx + gy * ty
    gna = abs(gn)
    if gna < vcut:
        eps = 1.0
    else:
        eps = _restitution(gna, eps0, v0)
    beta = _beta(gna, abs(gt), eps, mu, beta0, q)
    return gn, gt, eps, beta, q * (1.0 + beta) / (2.0 * (1.0 + q))


@njit(cache=True, inline="always", error_model="numpy")
def _pair_kernel(v1x, v1y, w1, v2x, v2y, w2, nx, ny, eps0, mu, beta0, v0, q, a, vcut):
    """Pair collision of two equal disks (m = 1).

    Returns ``(v1x', v1y', w1', v2x', v2y', w2', g_n, g_t, ε, β)``; the impulse
    on disk 1 is ``v1' - v1``.  ``vcut``: normal speeds below it are elastic.
    """
    tx = -ny
    ty = nx
    om = w1 + w2
    gx = v1x - v2x - a * om * tx
    gy = v1y - v2y - a * om * ty
    gn, gt, eps, beta, eta = _contact_rule(gx, gy, nx, ny, tx, ty, eps0, mu, beta0, v0, q,
                                           vcut)
    cn = -0.5 * (1.0 + eps) * gn
    ct = -eta * gt
    dpx = cn * nx + ct * tx
    dpy = cn * ny + ct * ty
    dw = eta * gt / (q * a)
    return (v1x + dpx, v1y + dpy, w1 + dw, v2x - dpx, v2y - dpy, w2 + dw, gn, gt, eps, beta)


@njit(cache=True, error_model="numpy")
def _wall_kernel(vx, vy, w, nx, ny, eps0, mu, beta0, v0, q, a, vcut):
    """Collision of a disk (m = 1) with an infinite-mass obstacle at rest.

    Returns ``(vx', vy', w', g_n, g_t, ε, β)``.
    """
    tx = -ny
    ty = nx
    gx = vx - a * w * tx
    gy = vy - a * w * ty
    gn, gt, eps, beta, eta = _contact_rule(gx, gy, nx, ny, tx, ty, eps0, mu, beta0, v0, q,
                                           vcut)
    cn = -(1.0 + eps) * gn
    ct = -2.0 * eta * gt
    return (vx + cn * nx + ct * tx, vy + cn * ny + ct * ty, w + 2.0 * eta * gt / (q * a),
            gn, gt, eps, beta)


def _vec2(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a length-2 vector, got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}={arr.tolist()} must be finite.")
    return arr


def _check_common(n, material, d):
    n = _vec2("n", n)
    norm = math.hypot(n[0], n[1])
    if abs(norm - 1.0) > config.UNIT_NORMAL_TOL:
        raise ValueError(f"n={n.tolist()} must be a unit vector (|n| = {norm!r}).")
    if not isinstance(material, Material):
        raise ValueError(f"material={material!r} must be a granular.Material.")
    d = as_real("d", d, positive=True)
    return n, d


def pair_collision(v1, w1, v2, w2, n, material: Material, d: float):
    """Velocities after a collision of two equal disks (spec §3, paper Eq. A1-A4).

    Parameters
    ----------
    v1, v2 : array_like, shape (2,)
        Velocities of disks 1 and 2 before contact, units √(gL).
    w1, w2 : float
        Angular velocities (along ẑ, counter-clockwise positive), units √(g/L).
    n : array_like, shape (2,)
        Unit normal from the centre of disk 2 to the centre of disk 1.
    material : Material
        Restitution and friction parameters.
    d : float
        Disk diameter, units L.

    Returns
    -------
    v1p : ndarray, shape (2,)
    w1p : float
    v2p : ndarray, shape (2,)
    w2p : float
        Post-collision velocities and angular velocities (m = 1, I = q m (d/2)²).

    Raises
    ------
    ValueError
        On bad shapes, non-finite values, a non-unit normal, or a receding pair
        (``g_n > 0`` beyond round-off: there is no collision to resolve).
    """
    v1 = _vec2("v1", v1)
    v2 = _vec2("v2", v2)
    w1 = as_real("w1", w1)
    w2 = as_real("w2", w2)
    n, d = _check_common(n, material, d)
    a = 0.5 * d
    gn = (v1[0] - v2[0]) * n[0] + (v1[1] - v2[1]) * n[1]
    if gn > config.UNIT_NORMAL_TOL * (abs(v1[0] - v2[0]) + abs(v1[1] - v2[1])):
        raise ValueError(f"the pair is receding (g_n = {gn!r} > 0); a collision needs g_n <= 0.")
    out = _pair_kernel(v1[0], v1[1], w1, v2[0], v2[1], w2, n[0], n[1], material.eps0,
                       material.mu, material.beta0, material.v0_kernel, material.q, a, 0.0)
    return np.array([out[0], out[1]]), float(out[2]), np.array([out[3], out[4]]), float(out[5])


def wall_collision(v, w, n, material: Material, d: float):
    """Velocity after a collision of a disk with an infinite-mass obstacle at rest.

    Same rule as :func:`pair_collision` with the partner's mass → ∞ (spec §3):
    ``Δp = -m (1 + ε) g_n n - 2 m η g_t t``, ``g = v - a ω t``.

    Parameters
    ----------
    v : array_like, shape (2,)
        Velocity before contact, units √(gL).
    w : float
        Angular velocity (along ẑ), units √(g/L).
    n : array_like, shape (2,)
        Unit normal from the wall (or fixed disk centre) to the disk centre.
    material : Material
        Restitution and friction parameters.
    d : float
        Disk diameter, units L.

    Returns
    -------
    vp : ndarray, shape (2,)
    wp : float
        Post-collision velocity and angular velocity.

    Raises
    ------
    ValueError
        On bad shapes, non-finite values, a non-unit normal, or a disk moving
        away from the wall (``g_n > 0`` beyond round-off).
    """
    v = _vec2("v", v)
    w = as_real("w", w)
    n, d = _check_common(n, material, d)
    a = 0.5 * d
    gn = v[0] * n[0] + v[1] * n[1]
    if gn > config.UNIT_NORMAL_TOL * (abs(v[0]) + abs(v[1])):
        raise ValueError(f"the disk is moving away from the wall (g_n = {gn!r} > 0).")
    out = _wall_kernel(v[0], v[1], w, n[0], n[1], material.eps0, material.mu, material.beta0,
                       material.v0_kernel, material.q, a, 0.0)
    return np.array([out[0], out[1]]), float(out[2])
