"""Molecular-chaos reference for the rough-disk cooling (case 4): direct
simulation Monte Carlo of the spec §3 collision rule without space.

Bird's DSMC (G. A. Bird, *Molecular Gas Dynamics and the Direct Simulation of
Gas Flows*, 1994) samples the homogeneous Boltzmann (Enskog) equation: random
pairs, a random unit normal n (flipped so that g_n < 0), accepted with
probability |g_n| / g_max (the collision rate of a pair is proportional to its
normal approach speed), then the Walton rule with constant ε and β
(re-implemented here with numpy, independently of ``granular.collision``).  It
has exactly the molecular-chaos assumption of the two-temperature theory but
no Gaussian assumption, so it tells how far the theory's fixed point R* is from
the true molecular-chaos ratio; an event-driven gas that stays homogeneous must
follow it.  Units: m = 1, a = 1/2, I = q m a².
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["dsmc_rough"]


def dsmc_rough(eps: float, beta: float, c_samples, n: int = 40000, q: float = 0.5,
               R0: float = 1.0, seed: int = 0) -> np.ndarray:
    """R(c) = T_rot/T_tr of the molecular-chaos cooling of rough disks.

    Parameters
    ----------
    eps, beta : float
        Constant normal and tangential restitution.
    c_samples : array_like
        Increasing collisions-per-particle values at which R is recorded.
    n : int
        Number of simulated particles.
    q : float
        Moment-of-inertia factor.
    R0 : float
        Initial T_rot/T_tr (Gaussian velocities and spins).
    seed : int
        RNG seed.

    Returns
    -------
    ndarray
        R at each of ``c_samples`` (linear interpolation between batches, each of
        which advances c by ~0.1).
    """
    rng = np.random.default_rng(seed)
    a = 0.5
    inertia = q * a * a
    eta = q * (1.0 + beta) / (2.0 * (1.0 + q))
    v = rng.normal(size=(n, 2))
    v -= v.mean(axis=0)
    v *= math.sqrt(n / (0.5 * np.sum(v * v)))  # T_tr = 1 exactly
    w = rng.normal(size=n)
    w *= math.sqrt(n * R0 / (inertia * np.sum(w * w)))  # T_rot = R0 exactly
    targets = np.asarray(c_samples, dtype=float)
    cs = [0.0]
    rs = [(inertia * np.sum(w * w)) / (0.5 * np.sum(v * v))]
    c = 0.0
    while c < targets[-1]:
        p = rng.permutation(n)
        i, j = p[0::2], p[1::2]
        th = rng.uniform(0.0, 2.0 * math.pi, size=i.size)
        nx, ny = np.cos(th), np.sin(th)
        gn = (v[i, 0] - v[j, 0]) * nx + (v[i, 1] - v[j, 1]) * ny
        s = np.where(gn > 0.0, -1.0, 1.0)
        nx, ny, gn = nx * s, ny * s, -np.abs(gn)
        gmax = 2.0 * float(np.sqrt(np.max(np.sum(v * v, axis=1)))) * 1.0001
        acc = rng.uniform(size=i.size) * gmax < -gn
        i, j, nx, ny, gn = i[acc], j[acc], nx[acc], ny[acc], gn[acc]
        tx, ty = -ny, nx
        om = w[i] + w[j]
        gt = (v[i, 0] - v[j, 0] - a * om * tx) * tx + (v[i, 1] - v[j, 1] - a * om * ty) * ty
        cn = -0.5 * (1.0 + eps) * gn
        ct = -eta * gt
        dpx = cn * nx + ct * tx
        dpy = cn * ny + ct * ty
        v[i, 0] += dpx
        v[i, 1] += dpy
        v[j, 0] -= dpx
        v[j, 1] -= dpy
        dw = eta * gt / (q * a)
        w[i] += dw
        w[j] += dw
        c += 2.0 * i.size / n
        cs.append(c)
        rs.append((inertia * np.sum(w * w)) / (0.5 * np.sum(v * v)))
    # one batch advances c by ~0.1: interpolate between batches
    return np.interp(targets, np.array(cs), np.array(rs))
