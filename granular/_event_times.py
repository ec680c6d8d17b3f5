"""Event times of the engine (private; see :mod:`granular._engine`).

When a disk in free flight (a parabola under gravity g along -y, a straight
line at g = 0), from its current state, next meets a cell wall
(``_t_wall_linear`` at constant speed, ``_t_line_up`` and ``_t_line_down``
under gravity), the floor (``_t_floor``), a moving disk (``_t_pair``,
``_t_pair_lim``: both disks feel the same gravity, so the relative motion is
straight and the contact a quadratic) or an infinite-mass obstacle, a bed disk
or a disk at rest (``_t_static``: a parabola against a circle, a quartic solved
exactly on [0, horizon] by splitting at the roots of f'' and f' into monotone
pieces, each root by the safeguarded Newton ``_quartic_root``, so grazing
contacts are never missed).  inf: no such event; 0: touching or overlapping
and approaching (event times are never before now).  The candidate loop of
``_engine._scan_neighbours`` writes the moving-pair test out itself, with the
arithmetic of ``_t_pair``.
"""

from __future__ import annotations

import math

from compare.jit import njit
from granular._layout import INF


@njit(cache=True, _nrt=False, error_model="numpy")
def _t_pair(rx, ry, ux, uy, d2):
    """First contact time of |r + u t| = d (straight relative motion), or inf.

    Touching/overlapping and approaching -> 0; receding -> inf.
    """
    b = rx * ux + ry * uy
    if b >= 0.0:
        return INF
    c = rx * rx + ry * ry - d2
    if c <= 0.0:
        return 0.0
    u2 = ux * ux + uy * uy
    disc = b * b - u2 * c
    if disc <= 0.0:
        return INF
    return c / (-b + math.sqrt(disc))


@njit(cache=True, _nrt=False, error_model="numpy")
def _t_pair_lim(rx, ry, ux, uy, d2, tmax):
    """``_t_pair`` that returns inf early (no sqrt) when the contact cannot come
    before ``tmax``: t = c / (-b + sqrt(b² - u² c)) >= c / (-2 b)."""
    b = rx * ux + ry * uy
    if b >= 0.0:
        return INF
    c = rx * rx + ry * ry - d2
    if c <= 0.0:
        return 0.0
    if c >= -2.0 * b * tmax:
        return INF
    disc = b * b - (ux * ux + uy * uy) * c
    if disc <= 0.0:
        return INF
    return c / (-b + math.sqrt(disc))


@njit(cache=True, _nrt=False, error_model="numpy")
def _t_line_up(y, vy, g, b):
    """Time when y + vy t - g t²/2 crosses level b >= y going up, or inf."""
    if vy <= 0.0:
        return INF
    c = b - y
    if c <= 0.0:
        return 0.0
    if g == 0.0:
        return c / vy
    disc = vy * vy - 2.0 * g * c
    if disc < 0.0:
        return INF
    return 2.0 * c / (vy + math.sqrt(disc))


@njit(cache=True, _nrt=False, error_model="numpy")
def _t_line_down(y, vy, g, b):
    """Time when y + vy t - g t²/2 crosses level b <= y going down, or inf."""
    c = y - b
    if g == 0.0:
        if vy >= 0.0:
            return INF
        return max(c, 0.0) / (-vy)
    if c <= 0.0:
        if vy <= 0.0:
            return 0.0
        disc = vy * vy + 2.0 * g * c
        if disc < 0.0:
            return vy / g
        return (vy + math.sqrt(disc)) / g
    disc = vy * vy + 2.0 * g * c
    s = math.sqrt(disc)
    if vy <= 0.0:
        return 2.0 * c / (s - vy)
    return (vy + s) / g


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _t_wall_linear(p, v, k, w, down):
    """Next cell wall of a coordinate p at constant speed v (cells of width w,
    p in cell k): (time, event type ``down - 1`` (wall above) or ``down``), or
    (inf, ``down``) if v = 0.  The same arithmetic as the branchy form of
    ``_predict``, so the same times, but with selects and integer arithmetic
    only: LLVM turns a select between two event types into a branch."""
    pos = v > 0.0
    b = (k + 1) * w if pos else k * w
    t = (b - p) / (v if v != 0.0 else 1.0)
    t = t if t > 0.0 else 0.0
    t = t if v != 0.0 else INF
    return t, down - pos


@njit(cache=True, _nrt=False, error_model="numpy")
def _t_floor(y, vy, g, a):
    """Floor contact y(t) = a: like _t_line_down but touching + g>0 + vy=0 -> now."""
    c = y - a
    if c <= 0.0 and (vy < 0.0 or (vy == 0.0 and g > 0.0)):
        return 0.0
    return _t_line_down(y, vy, g, a)


@njit(cache=True, _nrt=False, error_model="numpy")
def _quartic_root(A, B, C, D, E, lo, hi, deriv, maxit):
    """Safeguarded Newton for a root of f (deriv=0) or f' (deriv=1) on [lo, hi].

    f(t) = A t⁴ + B t³ + C t² + D t + E; the caller guarantees a sign change.
    """
    if deriv == 0:
        plo = (((A * lo + B) * lo + C) * lo + D) * lo + E
    else:
        plo = ((4.0 * A * lo + 3.0 * B) * lo + 2.0 * C) * lo + D
    slo = plo > 0.0
    t = lo
    for _ in range(maxit):
        if deriv == 0:
            p = (((A * t + B) * t + C) * t + D) * t + E
            dp = ((4.0 * A * t + 3.0 * B) * t + 2.0 * C) * t + D
        else:
            p = ((4.0 * A * t + 3.0 * B) * t + 2.0 * C) * t + D
            dp = (12.0 * A * t + 6.0 * B) * t + 2.0 * C
        if p == 0.0:
            return t
        if (p > 0.0) == slo:
            lo = t
        else:
            hi = t
        if dp != 0.0:
            tn = t - p / dp
            if not (tn > lo and tn < hi):
                tn = 0.5 * (lo + hi)
        else:
            tn = 0.5 * (lo + hi)
        if abs(tn - t) <= 4e-16 * abs(tn) or hi - lo <= 4e-16 * abs(hi):
            return tn
        t = tn
    return t


@njit(cache=True, _nrt=False, error_model="numpy")
def _t_static(rx, ry, vx, vy, h, d, T, maxit):
    """First contact time in [0, T] of a disk on the parabola r + v t - (0, h t²)
    (h = g/2, r relative to a fixed circle centre) with |r| = d, or inf."""
    r2 = rx * rx + ry * ry
    r = math.sqrt(r2)
    E = (r - d) * (r + d)
    D = 2.0 * (rx * vx + ry * vy)
    if h == 0.0:
        return _t_pair(rx, ry, vx, vy, d * d)
    vabs = math.sqrt(vx * vx + vy * vy)
    if T < INF and r - vabs * T - h * T * T > d:
        return INF
    A = h * h
    B = -2.0 * h * vy
    C = vx * vx + vy * vy - 2.0 * h * ry
    if E <= 0.0:
        if D < 0.0 or (D == 0.0 and C < 0.0):
            return 0.0
    if not T < INF:
        return INF  # (unreachable when g > 0: the caller's horizon is finite)
    # breakpoints of f' monotonicity: roots of f'' = 12 A t² + 6 B t + 2 C
    p1 = T
    p2 = T
    disc = 9.0 * B * B - 24.0 * A * C
    if disc > 0.0:
        s = math.sqrt(disc)
        q1 = (-3.0 * B - s) / (12.0 * A)
        q2 = (-3.0 * B + s) / (12.0 * A)
        if q1 > 0.0 and q1 < T:
            p1 = q1
            if q2 > 0.0 and q2 < T:
                p2 = q2
        elif q2 > 0.0 and q2 < T:
            p1 = q2
    # roots of f' on [0, p1], [p1, p2], [p2, T]  ->  monotone pieces of f
    e0 = T
    e1 = T
    e2 = T
    ne = 0
    a_ = 0.0
    fa = D
    for seg in range(3):
        if seg == 0:
            b_ = p1
        elif seg == 1:
            b_ = p2
        else:
            b_ = T
        if b_ <= a_:
            continue
        fb = ((4.0 * A * b_ + 3.0 * B) * b_ + 2.0 * C) * b_ + D
        if (fa < 0.0 and fb > 0.0) or (fa > 0.0 and fb < 0.0):
            root = _quartic_root(A, B, C, D, E, a_, b_, 1, maxit)
            if ne == 0:
                e0 = root
            elif ne == 1:
                e1 = root
            else:
                e2 = root
            ne += 1
        a_ = b_
        fa = fb
    # walk the monotone pieces [0,e0], [e0,e1], [e1,e2], [e2,T]
    a_ = 0.0
    fa = E
    for piece in range(4):
        if piece == 0:
            b_ = e0
        elif piece == 1:
            b_ = e1
        elif piece == 2:
            b_ = e2
        else:
            b_ = T
        if b_ < a_:
            b_ = a_
        fb = (((A * b_ + B) * b_ + C) * b_ + D) * b_ + E
        if fb < fa:  # decreasing piece
            if fa <= 0.0:
                return a_
            if fb <= 0.0:
                return _quartic_root(A, B, C, D, E, a_, b_, 0, maxit)
        if b_ >= T:
            break
        a_ = b_
        fa = fb
    return INF
