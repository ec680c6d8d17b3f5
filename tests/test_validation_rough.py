"""Case 4 at test size (N = 256, 8 seeds) and the theory it is judged against.

The engine's T_rot/T_tr of rough disks must follow the molecular-chaos DSMC of
the same collision rule (3σ + 2 %) in every case, and the two-temperature ODE
solution R(c) at the same c (10 % + 3σ at this size) for weak dissipation
(ε = 0.9) and for ε = 0.6, β = 0.5.  At ε = 0.6, β ≤ 0 the DSMC plateau lies
≈ 12 % below the Gaussian theory (REPORT.md), so the ODE is not asserted there.
The theory tests check why the fixed point R* is not the target: the ODE from
R0 = 1 is still ≈ 5 % below R* in the window at ε = 0.6, β = −0.5.
"""

import numpy as np

from validation import config as C
from validation import rough_cooling
from validation.theory import rough_coefficients, rough_ratio, rough_ratio_of_c


def test_rough_case_physics(tmp_path):
    res = rough_cooling.run(scale="small", figure_dir=tmp_path, progress=False)
    vs_dsmc = [c for c in res.checks if "DSMC" in c.quantity and c.passed is not None]
    vs_ode = [c for c in res.checks if "ODE" in c.quantity]
    info = [c for c in res.checks if c.passed is None]
    assert len(vs_dsmc) == 6 and len(vs_ode) == 6
    assert all(c.passed for c in vs_dsmc), [c.line() for c in vs_dsmc if not c.passed]
    # the ODE row is judged exactly where the DSMC (not the engine) is within
    # ROUGH_ODE_VALID_RTOL of it, and then it passes
    for th in vs_ode:
        mc = next(c for c in vs_dsmc if c.case == th.case)
        closure_ok = abs(mc.expected / th.expected - 1) <= C.ROUGH_ODE_VALID_RTOL
        assert (th.passed is not None) == closure_ok, th.line()
        assert th.passed is None or th.passed, th.line()
    judged = [c for c in vs_ode if c.passed is not None]
    assert len(info) == 12 + 6 - len(judged)
    assert any("ε=0.9" in c.case for c in judged)
    # the judged target is the ODE at the same c, not R*: they differ where R* >> 1
    c = next(c for c in vs_ode if c.case == "rough ε=0.6 β=-0.5")
    assert c.expected < 0.97 * rough_ratio(0.6, -0.5)
    assert (tmp_path / "rough_cooling.png").exists()


def test_relaxation_rate_is_the_eigenvalue_gap():
    for eps, beta in ((0.6, -0.5), (0.9, 0.5)):
        _, A, B, Cc = rough_coefficients(eps, beta)
        w = np.linalg.eigvals(np.array([[-A, B], [2 * B, -2 * Cc]]))
        assert abs(abs(w[0] - w[1]) - rough_cooling.relaxation_rate(eps, beta)) < 1e-12


def test_ode_solves_the_riccati_equation_and_tends_to_r_star():
    """R(c) of rough_ratio_of_c obeys dR/dc = 2B + (A − 2C)R − BR², stays at R*
    when started there, and reaches R* within 1 % only after λc ≈ 6.5 for
    ε = 0.6, β = −0.5 (so a window at λc ∈ [4, 6] is still in the transient)."""
    for eps, beta in ((0.6, -0.5), (0.6, 0.0), (0.9, 0.5)):
        _, A, B, Cc = rough_coefficients(eps, beta)
        lam = rough_cooling.relaxation_rate(eps, beta)
        r_star = rough_ratio(eps, beta)
        c = np.linspace(0.0, 12.0 / lam, 4001)
        R = rough_ratio_of_c(c, eps, beta, 1.0)
        h = 1e-5 / lam
        dR = (rough_ratio_of_c(c + h, eps, beta, 1.0)
              - rough_ratio_of_c(np.maximum(c - h, 0.0), eps, beta, 1.0)) / (c + h
                                                                         - np.maximum(c - h, 0))
        rhs = 2 * B + (A - 2 * Cc) * R - B * R * R
        assert np.max(np.abs(dR - rhs)) < 1e-5 * max(1.0, np.max(np.abs(rhs)))
        assert np.allclose(rough_ratio_of_c(c, eps, beta, r_star), r_star, rtol=1e-10)
        assert abs(R[-1] / r_star - 1) < 1e-4
    lam = rough_cooling.relaxation_rate(0.6, -0.5)
    lo, hi = C.ROUGH_WINDOW
    dev = rough_ratio_of_c(np.array([lo, hi]) / lam, 0.6, -0.5, 1.0) / rough_ratio(0.6, -0.5) - 1
    assert dev[0] < -0.10 and dev[1] < -0.01
