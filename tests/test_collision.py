"""Tests of the Walton collision rule (spec §3) against its invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import granular
from granular import MATERIAL_A, MATERIAL_B, Material
from granular.collision import pair_collision, wall_collision

D = 0.01784
A = 0.5 * D


def kinetic(v, w, q):
    """Kinetic energy of one disk with m = 1, I = q a²."""
    return 0.5 * (v[0] ** 2 + v[1] ** 2) + 0.5 * q * A * A * w * w


def contact_velocities(v1, w1, v2, w2, n):
    """(g_n, g_t) of spec §3."""
    t = np.array([-n[1], n[0]])
    g = np.asarray(v1) - np.asarray(v2) - A * (w1 + w2) * t
    return float(g @ n), float(g @ t)


def eps_reference(v, m: Material):
    """ε(v) of Eq. (A4) written out independently of the package."""
    if m.v0 is None:
        return m.eps0
    if v <= m.v0:
        return 1 - (1 - m.eps0) * (v / m.v0) ** 0.2
    return m.eps0 * (v / m.v0) ** (-0.25)


def beta_reference(gn, gt, eps, m: Material):
    if gt == 0:
        return m.beta0
    return min(m.beta0, -1 + m.mu * (1 + 1 / m.q) * (1 + eps) * abs(gn) / abs(gt))


def general_impulse(v1, w1, m1, v2, w2, m2, n, mat: Material):
    """Impulse-based Walton rule for unequal masses (I_k = q m_k a²), from first
    principles: reduced mass μ_r, g_n' = -ε g_n, g_t' = -β g_t.  ``m2 = inf`` is a
    wall."""
    gn, gt = contact_velocities(v1, w1, v2, w2, n)
    eps = eps_reference(abs(gn), mat)
    beta = beta_reference(gn, gt, eps, mat)
    mr = m1 if math.isinf(m2) else m1 * m2 / (m1 + m2)
    jn = -mr * (1 + eps) * gn
    # tangential: Δg_t = J_t (1/m1 + 1/m2)(1 + 1/q)
    jt = -(1 + beta) * gt * mr * mat.q / (1 + mat.q)
    t = np.array([-n[1], n[0]])
    dp = jn * np.asarray(n) + jt * t
    v1p = np.asarray(v1) + dp / m1
    # torque about centre 1 of the impulse jt t at the contact point -a n:
    # (-a n) × (jt t) = -a jt ẑ; disk 2 gets -jt t at +a n: the same torque
    w1p = w1 - A * jt / (mat.q * m1 * A * A)
    if math.isinf(m2):
        return v1p, w1p, None, None
    v2p = np.asarray(v2) - dp / m2
    w2p = w2 - A * jt / (mat.q * m2 * A * A)
    return v1p, w1p, v2p, w2p


finite = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)
spin = st.floats(min_value=-300.0, max_value=300.0, allow_nan=False)
angle = st.floats(min_value=0.0, max_value=2 * math.pi, allow_nan=False)
materials = st.builds(
    Material,
    eps0=st.floats(min_value=0.05, max_value=1.0),
    mu=st.floats(min_value=0.0, max_value=2.0),
    beta0=st.floats(min_value=-1.0, max_value=1.0),
    v0=st.one_of(st.none(), st.floats(min_value=1e-3, max_value=1.0)),
    q=st.floats(min_value=0.1, max_value=1.0),
)


def approaching_pair(v1, v2, n):
    """Flip the relative normal velocity so the pair approaches."""
    v1 = np.asarray(v1, float)
    v2 = np.asarray(v2, float)
    gn = (v1 - v2) @ n
    if gn > 0:
        v1 = v1 - 2 * gn * n
    # the mirror is lost to round-off when the components differ by hundreds of
    # orders of magnitude (v = (1, 1e-229)); such draws are not a collision
    assume((v1 - v2) @ n <= 0)
    return v1, v2


# ---------------------------------------------------------------- material

def test_presets_match_spec():
    assert (MATERIAL_A.eps0, MATERIAL_A.mu) == (0.6, 0.4)
    assert (MATERIAL_B.eps0, MATERIAL_B.mu) == (0.9, 0.2)
    for m in (MATERIAL_A, MATERIAL_B):
        assert (m.beta0, m.v0, m.q) == (0.5, 0.02, 0.5)


@pytest.mark.parametrize(
    "kwargs",
    [dict(eps0=0.0, mu=0.1), dict(eps0=1.2, mu=0.1), dict(eps0=0.5, mu=-0.1),
     dict(eps0=0.5, mu=0.1, beta0=1.5), dict(eps0=0.5, mu=0.1, beta0=-1.01),
     dict(eps0=0.5, mu=0.1, q=0.0), dict(eps0=0.5, mu=0.1, v0=0.0),
     dict(eps0=float("nan"), mu=0.1), dict(eps0=0.5, mu=0.1, v0="fast")],
)
def test_material_rejects_bad_values(kwargs):
    with pytest.raises(ValueError, match="Material"):
        Material(**kwargs)


def test_restitution_law():
    m = MATERIAL_A
    assert m.restitution(0.0) == 1.0
    assert m.restitution(m.v0) == pytest.approx(m.eps0, rel=1e-15)
    # continuity at v0 and the two power laws
    assert m.restitution(m.v0 * (1 - 1e-12)) == pytest.approx(m.eps0, rel=1e-10)
    assert m.restitution(m.v0 / 32) == pytest.approx(1 - 0.4 * 0.5, rel=1e-14)
    assert m.restitution(16 * m.v0) == pytest.approx(0.6 * 0.5, rel=1e-14)
    assert Material(0.7, 0.1, v0=None).restitution(1e-6) == 0.7
    with pytest.raises(ValueError, match="impact speed"):
        m.restitution(-1.0)


# ---------------------------------------------------------------- pair rule

@settings(max_examples=300, deadline=None)
@given(finite, finite, spin, finite, finite, spin, angle, materials)
def test_pair_invariants(v1x, v1y, w1, v2x, v2y, w2, th, mat):
    n = np.array([math.cos(th), math.sin(th)])
    v1, v2 = approaching_pair([v1x, v1y], [v2x, v2y], n)
    gn, gt = contact_velocities(v1, w1, v2, w2, n)
    v1p, w1p, v2p, w2p = pair_collision(v1, w1, v2, w2, n, mat, D)
    scale = 1.0 + abs(gn) + abs(gt) + np.abs(v1).max() + np.abs(v2).max()
    # linear momentum
    np.testing.assert_allclose(v1p + v2p, v1 + v2, atol=1e-13 * scale)
    # restitution of the contact velocity: g_n' = -ε g_n, g_t' = -β g_t
    eps = eps_reference(abs(gn), mat)
    beta = beta_reference(gn, gt, eps, mat)
    gnp, gtp = contact_velocities(v1p, w1p, v2p, w2p, n)
    assert gnp == pytest.approx(-eps * gn, abs=1e-12 * scale)
    assert gtp == pytest.approx(-beta * gt, abs=1e-12 * scale)
    # energy losses of spec §3, exactly
    de = kinetic(v1p, w1p, mat.q) + kinetic(v2p, w2p, mat.q) - kinetic(v1, w1, mat.q) - kinetic(
        v2, w2, mat.q)
    de_n = -0.25 * (1 - eps * eps) * gn * gn
    de_t = -0.25 * (mat.q / (1 + mat.q)) * (1 - beta * beta) * gt * gt
    e_scale = scale * scale
    assert de == pytest.approx(de_n + de_t, abs=1e-12 * e_scale)
    assert de <= 1e-12 * e_scale
    # angular momentum about the contact point c (disk 1 at c + a n, disk 2 at c - a n)
    def ang(r, v, w):
        return r[0] * v[1] - r[1] * v[0] + mat.q * A * A * w

    before = ang(A * n, v1, w1) + ang(-A * n, v2, w2)
    after = ang(A * n, v1p, w1p) + ang(-A * n, v2p, w2p)
    assert after == pytest.approx(before, abs=1e-13 * scale)
    # Coulomb cone: |Δp_t| <= μ |Δp_n|
    dp = v1p - v1
    t = np.array([-n[1], n[0]])
    assert abs(dp @ t) <= mat.mu * abs(dp @ n) * (1 + 1e-9) + 1e-14 * scale
    # same as the first-principles unequal-mass rule with m1 = m2 = 1
    r1, rw1, r2, rw2 = general_impulse(v1, w1, 1.0, v2, w2, 1.0, n, mat)
    np.testing.assert_allclose(v1p, r1, atol=1e-13 * scale)
    np.testing.assert_allclose(v2p, r2, atol=1e-13 * scale)
    assert w1p == pytest.approx(rw1, abs=1e-9 * scale / A)
    assert w2p == pytest.approx(rw2, abs=1e-9 * scale / A)


def test_sliding_branch():
    """Large tangential slip: Coulomb sliding, |Δp_t| = μ |Δp_n| and β < β0."""
    mat = MATERIAL_B
    n = np.array([0.0, 1.0])
    v1, v2 = np.array([0.5, -0.1]), np.array([0.0, 0.0])
    gn, gt = contact_velocities(v1, 0.0, v2, 0.0, n)
    v1p, w1p, v2p, w2p = pair_collision(v1, 0.0, v2, 0.0, n, mat, D)
    dp = v1p - v1
    assert abs(dp[0]) == pytest.approx(mat.mu * abs(dp[1]), rel=1e-12)
    eps = eps_reference(abs(gn), mat)
    beta = -1 + mat.mu * 3 * (1 + eps) * abs(gn) / abs(gt)
    assert beta < mat.beta0
    assert contact_velocities(v1p, w1p, v2p, w2p, n)[1] == pytest.approx(-beta * gt, rel=1e-12)
    # friction opposes the slip, and both disks spin the same way
    t = np.array([-n[1], n[0]])
    assert np.sign(dp @ t) == -np.sign(gt)
    assert w1p == w2p != 0.0


def test_sticking_branch():
    """Small slip: β = β0, g_t' = -β0 g_t and |Δp_t| < μ |Δp_n|."""
    mat = MATERIAL_A
    n = np.array([0.0, 1.0])
    v1 = np.array([0.01, -0.5])
    v1p, w1p, v2p, w2p = pair_collision(v1, 0.0, [0.0, 0.0], 0.0, n, mat, D)
    _gn, gt = contact_velocities(v1, 0.0, [0, 0], 0.0, n)
    assert contact_velocities(v1p, w1p, v2p, w2p, n)[1] == pytest.approx(-0.5 * gt, rel=1e-12)
    dp = v1p - v1
    assert abs(dp[0]) < mat.mu * abs(dp[1])


def test_elastic_smooth_limit():
    """ε = 1, μ = 0: normal components exchanged, tangential and spins untouched."""
    mat = Material(eps0=1.0, mu=0.0, v0=None)
    th = 0.3
    n = np.array([math.cos(th), math.sin(th)])
    t = np.array([-n[1], n[0]])
    v1, v2 = np.array([-0.7, 0.2]), np.array([0.4, 0.9])
    v1p, w1p, v2p, w2p = pair_collision(v1, 5.0, v2, -3.0, n, mat, D)
    assert v1p @ n == pytest.approx(v2 @ n, abs=1e-15)
    assert v2p @ n == pytest.approx(v1 @ n, abs=1e-15)
    assert v1p @ t == pytest.approx(v1 @ t, abs=1e-15)
    assert (w1p, w2p) == (5.0, -3.0)
    ke = kinetic(v1p, w1p, 0.5) + kinetic(v2p, w2p, 0.5)
    assert ke == pytest.approx(kinetic(v1, 5.0, 0.5) + kinetic(v2, -3.0, 0.5), rel=1e-15)


# ---------------------------------------------------------------- wall rule

@settings(max_examples=300, deadline=None)
@given(finite, finite, spin, angle, materials)
def test_wall_is_pair_with_infinite_mass(vx, vy, w, th, mat):
    n = np.array([math.cos(th), math.sin(th)])
    v = np.array([vx, vy])
    if v @ n > 0:
        v = v - 2 * (v @ n) * n
    vp, wp = wall_collision(v, w, n, mat, D)
    scale = 1.0 + np.abs(v).max() + A * abs(w)
    rv, rw, _, _ = general_impulse(v, w, 1.0, [0.0, 0.0], 0.0, math.inf, n, mat)
    np.testing.assert_allclose(vp, rv, atol=1e-13 * scale)
    assert wp == pytest.approx(rw, abs=1e-10 * scale / A)
    # a very heavy partner converges to the wall
    hv, _hw, _, _ = general_impulse(v, w, 1.0, [0.0, 0.0], 0.0, 1e12, n, mat)
    np.testing.assert_allclose(vp, hv, atol=1e-9 * scale)
    # wall energy losses: reduced mass m instead of m/2
    gn, gt = contact_velocities(v, w, [0, 0], 0.0, n)
    eps = eps_reference(abs(gn), mat)
    beta = beta_reference(gn, gt, eps, mat)
    de = kinetic(vp, wp, mat.q) - kinetic(v, w, mat.q)
    de_ref = -0.5 * (1 - eps**2) * gn**2 - 0.5 * (mat.q / (1 + mat.q)) * (1 - beta**2) * gt**2
    assert de == pytest.approx(de_ref, abs=1e-12 * scale * scale)
    assert de <= 1e-12 * scale * scale
    # angular momentum about the contact point is conserved (the wall's impulse acts there)
    def ang(r, vv, ww):
        return r[0] * vv[1] - r[1] * vv[0] + mat.q * A * A * ww

    assert ang(A * n, vp, wp) == pytest.approx(ang(A * n, v, w), abs=1e-13 * scale)


def test_wall_bounce_floor():
    """Vertical drop on the floor: vy' = -ε(v) vy, no spin."""
    vp, wp = wall_collision([0.0, -0.1], 0.0, [0.0, 1.0], MATERIAL_B, D)
    assert vp[0] == 0.0 and wp == 0.0
    assert vp[1] == pytest.approx(0.1 * 0.9 * (0.1 / 0.02) ** -0.25, rel=1e-14)


# ---------------------------------------------------------------- validation

def test_public_functions_validate():
    m = MATERIAL_A
    with pytest.raises(ValueError, match="unit vector"):
        pair_collision([0, -1], 0, [0, 0], 0, [0, 2], m, D)
    with pytest.raises(ValueError, match="length-2"):
        pair_collision([0, -1, 0], 0, [0, 0], 0, [0, 1], m, D)
    with pytest.raises(ValueError, match="receding"):
        pair_collision([0, 1], 0, [0, 0], 0, [0, 1], m, D)
    with pytest.raises(ValueError, match="material"):
        pair_collision([0, -1], 0, [0, 0], 0, [0, 1], "steel", D)
    with pytest.raises(ValueError, match="d="):
        wall_collision([0, -1], 0, [0, 1], m, -1.0)
    with pytest.raises(ValueError, match="moving away"):
        wall_collision([0, 1], 0, [0, 1], m, D)
    with pytest.raises(ValueError, match="finite"):
        wall_collision([0, float("nan")], 0, [0, 1], m, D)


def test_package_exports():
    assert granular.collision.pair_collision is pair_collision
    assert granular.Material is Material
