"""The analytic formulas of validation.theory, against limits and exact results
(virial coefficients, equipartition, single-collision Monte Carlo)."""

import math

import numpy as np
import pytest

from validation import theory as th
from validation.dsmc import dsmc_rough

# exact reduced virial coefficients of hard disks, Z = 1 + Σ b_k φ^k (B_n/B_2^(n-1)
# of Clisby & McCoy, J. Stat. Phys. 122, 15 (2006), times 2^(n-1))
B_EXACT = (2.0, 3.128018, 4.257854)


@pytest.mark.parametrize("fn", [th.henderson_z, th.luding_z, th.liu_z])
def test_eos_low_density_virial_coefficients(fn):
    h = 1e-3
    z = [float(fn(k * h)) for k in range(5)]
    b1 = (z[1] - z[0]) / h
    assert z[0] == 1.0
    assert b1 == pytest.approx(B_EXACT[0], rel=2e-3)
    # second coefficient from a quadratic fit of (Z - 1 - 2φ)/φ²
    phi = np.linspace(1e-3, 2e-2, 20)
    b2 = np.polyfit(phi, (fn(phi) - 1 - 2 * phi) / phi**2, 1)[1]
    assert b2 == pytest.approx(B_EXACT[1], rel=3e-3)


def test_henderson_is_the_enskog_form_of_its_g2():
    phi = np.linspace(0.01, 0.7, 50)
    np.testing.assert_allclose(th.henderson_z(phi), 1 + 2 * phi * th.henderson_g2(phi),
                               rtol=1e-14)
    # Luding's correction lowers Z, by < 0.5 % below φ = 0.5 and ~1 % at 0.6
    r = th.luding_z(phi) / th.henderson_z(phi) - 1
    assert np.all(r < 0) and np.all(r[phi <= 0.5] > -0.005)


def test_enskog_frequency_and_haff_tau_scale():
    w1 = th.enskog_frequency(0.3, 0.01, 1.0)
    assert th.enskog_frequency(0.3, 0.01, 4.0) == pytest.approx(2 * w1)
    assert th.enskog_frequency(0.3, 0.02, 1.0) == pytest.approx(w1 / 2)
    # 1/τ = (1-ε²) ω(T0) / 4
    assert th.haff_tau(0.9, 0.3, 0.01, 1.0) == pytest.approx(4 / (0.19 * w1))
    t = np.linspace(0, 5, 11)
    assert th.haff_T_of_t(t, 2.0, 3.0)[0] == 3.0
    np.testing.assert_allclose(th.haff_T_of_t(2.0, 2.0, 1.0), 0.25)


def test_rough_ratio_limits():
    # elastic perfectly rough disks: equipartition
    assert th.rough_ratio(1.0, 1.0) == pytest.approx(1.0, abs=1e-12)
    # the fixed point is a zero of dR/dc = 2B + (A - 2C)R - BR²
    for eps in (0.6, 0.9):
        for beta in (-0.5, 0.0, 0.5):
            _, A, B, C = th.rough_coefficients(eps, beta)
            R = th.rough_ratio(eps, beta)
            assert 2 * B + (A - 2 * C) * R - B * R * R == pytest.approx(0, abs=1e-12)
            # the exact transient tends to it and starts at R0
            Rc = th.rough_ratio_of_c(np.array([0.0, 400.0]), eps, beta, 1.0)
            assert Rc[0] == pytest.approx(1.0) and Rc[1] == pytest.approx(R, rel=1e-9)
    assert math.isnan(th.rough_ratio(0.9, -1.0))


def test_rough_collision_averages_match_single_collision_monte_carlo():
    """⟨ΔE_tr⟩ and ⟨ΔE_rot⟩ per collision of the spec §3 rule for Maxwellian
    partners, flux-weighted, against the closed forms behind A, B, C."""
    rng = np.random.default_rng(1)
    m, q, a = 400_000, 0.5, 0.5
    inertia = q * a * a
    t_tr, t_rot = 1.0, 0.7
    eps, beta = 0.8, 0.3
    eta = q * (1 + beta) / (2 * (1 + q))
    v1 = rng.normal(size=(m, 2)) * math.sqrt(t_tr)
    v2 = rng.normal(size=(m, 2)) * math.sqrt(t_tr)
    w1 = rng.normal(size=m) * math.sqrt(t_rot / inertia)
    w2 = rng.normal(size=m) * math.sqrt(t_rot / inertia)
    ang = rng.uniform(0, 2 * np.pi, m)
    n = np.c_[np.cos(ang), np.sin(ang)]
    t = np.c_[-n[:, 1], n[:, 0]]
    gn = np.sum((v1 - v2) * n, 1)
    wt = np.where(gn < 0, -gn, 0.0)
    gt = np.sum((v1 - v2 - a * (w1 + w2)[:, None] * t) * t, 1)
    dp = -(0.5 * (1 + eps) * gn)[:, None] * n - (eta * gt)[:, None] * t
    de_tr = 0.5 * (np.sum((v1 + dp) ** 2 + (v2 - dp) ** 2 - v1**2 - v2**2, 1))
    dw = eta * gt / (q * a)
    de_rot = 0.5 * inertia * ((w1 + dw) ** 2 + (w2 + dw) ** 2 - w1**2 - w2**2)
    mc_tr = np.sum(wt * de_tr) / wt.sum()
    mc_rot = np.sum(wt * de_rot) / wt.sum()
    _, A, B, C = th.rough_coefficients(eps, beta, q)
    # dT_tr/dc = -A T_tr + B T_rot  <=>  <ΔE_tr> = 2 (-A T_tr + B T_rot); E_rot = T_rot/2
    assert mc_tr == pytest.approx(2 * (-A * t_tr + B * t_rot), rel=0.01)
    assert mc_rot == pytest.approx(2 * (B * t_tr - C * t_rot), rel=0.01)


def test_dsmc_follows_the_theory_initially_and_conserves_equipartition():
    c = np.array([0.0, 0.2, 0.4])
    R = dsmc_rough(0.9, 0.0, c, n=40_000, seed=3)
    ref = th.rough_ratio_of_c(c, 0.9, 0.0, 1.0)
    # Gaussian start: the exact initial slope; later the closure error appears
    np.testing.assert_allclose(R, ref, rtol=0.01)
    Re = dsmc_rough(1.0, 1.0, np.array([0.0, 3.0]), n=40_000, seed=4)
    assert Re[1] == pytest.approx(1.0, abs=0.03)  # 1/√N-level fluctuations


def test_bounce_sequence_closed_forms():
    h, g, e = 0.5, 1.0, 0.8
    s = th.bounce_sequence(h, g, lambda u: e, 400)
    assert s["t"][-1] == pytest.approx(math.sqrt(2 * h / g) * (1 + e) / (1 - e), rel=1e-12)
    assert s["path"][-1] == pytest.approx(h * (1 + e * e) / (1 - e * e), rel=1e-12)
    np.testing.assert_allclose(s["apex"][:5], h * e ** (2 * np.arange(1, 6)), rtol=1e-12)
    # elastic cutoff: impacts slower than it keep their speed
    s2 = th.bounce_sequence(h, g, lambda u: e, 60, v_elastic=1e-3)
    k = np.flatnonzero(s2["u"] < 1e-3)
    assert k.size and np.all(s2["v"][k] == s2["u"][k])


def test_eps_walton_is_continuous_at_v0():
    assert th.eps_walton(0.02, 0.6, 0.02) == pytest.approx(0.6)
    assert th.eps_walton(0.02 * (1 + 1e-12), 0.6, 0.02) == pytest.approx(0.6)
    assert th.eps_walton(0.0, 0.6, 0.02) == 1.0
    assert th.eps_walton(5.0, 0.6, None) == 0.6
