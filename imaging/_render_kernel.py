"""Numba kernels that paint the reflectance of a synthetic scan (private to imaging.synthetic).

Pixel (row i, column j) is the unit square centred at (x = j, y = i) (spec §1).
A disk's coverage of an edge pixel is the exact area of the pixel on the
inner side of the tangent line of the circle at the pixel centre's radial
position (exact for a straight edge; the curvature error is ~1/(12 r) of a
pixel area, i.e. ~0.002 px in radius for r = 47 px).
"""

from __future__ import annotations

import numpy as np

from compare.jit import njit


@njit(cache=True)
def box_halfplane_area(s, c, sn):
    """Area of the unit square centred at 0 on the side {n·x ≤ s}, n = (c, sn) a unit vector."""
    a = abs(c)
    b = abs(sn)
    if a < b:
        a, b = b, a
    h = 0.5 * (a + b)
    if s <= -h:
        return 0.0
    if s >= h:
        return 1.0
    k = 0.5 * (a - b)
    if b < 1e-12:
        return s + 0.5
    if s < -k:
        return (s + h) ** 2 / (2.0 * a * b)
    if s <= k:
        return 0.5 + s / a
    return 1.0 - (h - s) ** 2 / (2.0 * a * b)


@njit(cache=True)
def paint_disks(
    acc,
    cov,
    x,
    y,
    r,
    refl,
    tilt_x,
    tilt_y,
    spec_x,
    spec_y,
    spec_s,
    spec_a,
    rim_w,
    rim_d,
    lamp_a,
    lamp_c,
    lamp_s,
    tex_a,
    tex_k,
    tex_ph,
    rim_kind=0,
    tex_dir=None,
    bright_gain=0.5,
):
    """Add each disk's coverage-weighted face reflectance to ``acc`` and its coverage to ``cov``.

    Face reflectance at radius ρ, angle θ (θ measured in image axes):
    refl · (1 + tilt·(dx, dy)/r) · (1 + tex_a sin(tex_k ρ + tex_ph))
    · (1 + spec_a exp(−|p − p_spec|² / 2 spec_s²)) · rim(ρ, θ), with
    rim = (1 − rim_d) · (1 + lamp_a · rim_d · cos(θ − θ_lamp)) on the chamfer
    ring r − rim_w < ρ ≤ r (flat: the 45° facet sends the lamp's light
    sideways, only scattered light comes back) and 1 on the face inside it;
    rim_d = 0 is a disk without a chamfer. The face/ring step is painted with
    exact pixel coverage like the outer edge.

    ``rim_kind`` 1 (ramp): the ring darkens linearly from the face level at
    r − rim_w to (1 − rim_d) at r (a rounded or bevelled edge); 2 (bright
    bevel): the flat ring is brighter than the face, (1 + bright_gain · rim_d)
    (a polished facet catching the lamp). ``tex_dir`` (radians, one per disk):
    when given, the texture is straight brushing marks across the face along
    that direction instead of concentric rings.
    """
    h, w = acc.shape
    for k in range(x.shape[0]):
        xc, yc, rk = x[k], y[k], r[k]
        j0 = max(0, int(np.floor(xc - rk - 1.0)))
        j1 = min(w - 1, int(np.ceil(xc + rk + 1.0)))
        i0 = max(0, int(np.floor(yc - rk - 1.0)))
        i1 = min(h - 1, int(np.ceil(yc + rk + 1.0)))
        inner = rk - rim_w[k]
        for i in range(i0, i1 + 1):
            dy = i - yc
            for j in range(j0, j1 + 1):
                dx = j - xc
                rho = np.sqrt(dx * dx + dy * dy)
                if rho > rk + 0.75:
                    continue
                if rho > 1e-9:
                    c = dx / rho
                    sn = dy / rho
                else:
                    c = 1.0
                    sn = 0.0
                a = box_halfplane_area(rk - rho, c, sn)
                if a <= 0.0:
                    continue
                rr = min(rho, rk)
                f = refl[k] * (1.0 + (tilt_x[k] * dx + tilt_y[k] * dy) / rk)
                if tex_dir is None:
                    f *= 1.0 + tex_a[k] * np.sin(tex_k[k] * rr + tex_ph[k])
                else:
                    u = dx * np.cos(tex_dir[k]) + dy * np.sin(tex_dir[k])
                    f *= 1.0 + tex_a[k] * np.sin(tex_k[k] * u + tex_ph[k])
                ex = dx - spec_x[k]
                ey = dy - spec_y[k]
                f *= 1.0 + spec_a[k] * np.exp(-(ex * ex + ey * ey) / (2.0 * spec_s[k] ** 2))
                if rim_d[k] > 0.0 and rho > inner - 0.75:
                    # flat chamfer ring on [r - rim_w, r]: the pixel's disk coverage
                    # splits exactly into face (a_in) and ring (a - a_in)
                    a_in = box_halfplane_area(inner - rho, c, sn) if inner > 0.0 else 0.0
                    facing = c * lamp_c + sn * lamp_s  # cos(θ − θ_lamp)
                    if rim_kind == 1:  # ramp: level at the pixel centre's radius
                        t = min(1.0, max(0.0, (rho - inner) / max(rim_w[k], 1e-9)))
                        ring = (1.0 - rim_d[k] * t) * (1.0 + lamp_a * rim_d[k] * t * facing)
                    elif rim_kind == 2:  # bright bevel
                        ring = (1.0 + bright_gain * rim_d[k]) * (1.0 + lamp_a * rim_d[k] * facing)
                    else:
                        ring = (1.0 - rim_d[k]) * (1.0 + lamp_a * rim_d[k] * facing)
                    f *= a_in + (a - a_in) * ring
                else:
                    f *= a
                acc[i, j] += f
                cov[i, j] += a


@njit(cache=True)
def paint_blobs(img, x, y, r, alpha, level):
    """Blend round specks into ``img``: img ← img (1 − α a) + α a level, a = pixel coverage."""
    h, w = img.shape
    for k in range(x.shape[0]):
        j0 = max(0, int(np.floor(x[k] - r[k] - 1.0)))
        j1 = min(w - 1, int(np.ceil(x[k] + r[k] + 1.0)))
        i0 = max(0, int(np.floor(y[k] - r[k] - 1.0)))
        i1 = min(h - 1, int(np.ceil(y[k] + r[k] + 1.0)))
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                dx = j - x[k]
                dy = i - y[k]
                rho = np.sqrt(dx * dx + dy * dy)
                if rho > 1e-9:
                    a = box_halfplane_area(r[k] - rho, dx / rho, dy / rho)
                else:
                    a = box_halfplane_area(r[k], 1.0, 0.0)
                if a > 0.0:
                    b = alpha[k] * a
                    img[i, j] = img[i, j] * (1.0 - b) + b * level[k]


@njit(cache=True)
def paint_polyline(img, px, py, half_width, alpha, level):
    """Blend a polyline of the given half width (px) into ``img`` (anti-aliased)."""
    h, w = img.shape
    x0 = max(0, int(np.floor(px.min() - half_width - 1)))
    x1 = min(w - 1, int(np.ceil(px.max() + half_width + 1)))
    y0 = max(0, int(np.floor(py.min() - half_width - 1)))
    y1 = min(h - 1, int(np.ceil(py.max() + half_width + 1)))
    n = px.shape[0]
    for s in range(n - 1):
        ax, ay, bx, by = px[s], py[s], px[s + 1], py[s + 1]
        sx0 = max(x0, int(np.floor(min(ax, bx) - half_width - 1)))
        sx1 = min(x1, int(np.ceil(max(ax, bx) + half_width + 1)))
        sy0 = max(y0, int(np.floor(min(ay, by) - half_width - 1)))
        sy1 = min(y1, int(np.ceil(max(ay, by) + half_width + 1)))
        vx = bx - ax
        vy = by - ay
        ll = vx * vx + vy * vy + 1e-12
        for i in range(sy0, sy1 + 1):
            for j in range(sx0, sx1 + 1):
                t = ((j - ax) * vx + (i - ay) * vy) / ll
                t = min(1.0, max(0.0, t))
                dx = j - (ax + t * vx)
                dy = i - (ay + t * vy)
                dist = np.sqrt(dx * dx + dy * dy)
                a = min(1.0, max(0.0, half_width - dist + 0.5))
                if a > 0.0:
                    b = alpha * a
                    img[i, j] = img[i, j] * (1.0 - b) + b * level
