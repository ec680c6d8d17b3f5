"""Analytic and reference results the validation cases compare against.

Units: those of spec §1 (m = 1; lengths, times and speeds in whatever units the
caller uses consistently).  "Temperature" T is the kinetic temperature k_B T
per degree of freedom: in 2D a disk's translational kinetic energy is
m <v²>/2 = T_tr, its rotational one I <ω²>/2 = T_rot / 2.

Contents
--------
* Hard-disk equations of state (case 2): Henderson (1975), Luding's P4 (2001),
  Liu (2020), and Henderson's contact value g2(σ).
* 2D Enskog collision frequency and Haff's law (case 3).
* Two-temperature homogeneous cooling of rough disks (case 4).
* The bounce sequence of one disk on the floor (case 1).

Every formula is derived (or its source cited) in its docstring.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = [
    "bounce_sequence",
    "enskog_frequency",
    "eps_walton",
    "haff_T_of_c",
    "haff_T_of_t",
    "haff_tau",
    "henderson_g2",
    "henderson_z",
    "liu_z",
    "luding_g4",
    "luding_z",
    "rough_coefficients",
    "rough_ratio",
    "rough_ratio_of_c",
]


# ============================================================ equation of state
def henderson_z(phi):
    """Henderson's hard-disk equation of state, Z = P A / (N k T).

    Z = (1 + φ²/8) / (1 − φ)²  (D. Henderson, Mol. Phys. 30, 971 (1975), Eq. 5),
    with φ = π n d² / 4 the packing fraction.  Equivalent to the 2D virial
    route Z = 1 + 2 φ g2(σ) with :func:`henderson_g2`; good to ~0.5 % up to
    φ ≈ 0.5 (it over-estimates Z by 0.4 % at φ = 0.5 and 1.2 % at φ = 0.6).

    Parameters
    ----------
    phi : float or ndarray
        Packing fraction, dimensionless, in [0, 1).

    Returns
    -------
    float or ndarray
        Z, dimensionless.
    """
    phi = np.asarray(phi, dtype=float)
    return (1.0 + phi**2 / 8.0) / (1.0 - phi) ** 2


def henderson_g2(phi):
    """Henderson's pair correlation at contact, g2(σ) = (1 − 7φ/16) / (1 − φ)².

    From Z = 1 + 2 φ g2 (2D virial theorem for hard disks, see :mod:`validation.eos`)
    and :func:`henderson_z`: 2 φ g2 = [(1 + φ²/8) − (1 − φ)²]/(1 − φ)²
    = (2φ − 7φ²/8)/(1 − φ)².

    Parameters
    ----------
    phi : float or ndarray
        Packing fraction, dimensionless.

    Returns
    -------
    float or ndarray
        g2(σ), dimensionless.
    """
    phi = np.asarray(phi, dtype=float)
    return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2


def luding_g4(phi):
    """Luding's corrected contact value g4(φ) of the hard-disk fluid.

    g4 = (1 − 7φ/16)/(1 − φ)² − (φ³/16) / (8 (1 − φ)⁴)
    (S. Luding, "Global equation of state of two-dimensional hard sphere
    systems", Phys. Rev. E 63, 042201 (2001); also S. Luding, Nonlinearity 22,
    R101 (2009)).  The correction removes most of Henderson's error in the
    fourth virial coefficient (5.359 vs the exact 5.337 in units of φ⁴, against
    Henderson's 5.375) and keeps the fluid branch accurate up to φ ≈ 0.65.

    Parameters
    ----------
    phi : float or ndarray
        Packing fraction, dimensionless.

    Returns
    -------
    float or ndarray
        g4(σ), dimensionless.
    """
    phi = np.asarray(phi, dtype=float)
    return henderson_g2(phi) - phi**3 / 16.0 / (8.0 * (1.0 - phi) ** 4)


def luding_z(phi):
    """Luding's fluid equation of state, Z = 1 + P4 with P4 = 2 φ g4(φ).

    This is the low-density branch of Luding's global EOS (Phys. Rev. E 63,
    042201 (2001)); the global form P = P4 + m(φ)(P_dense − P4) switches to the
    dense branch through m(φ) = 1/(1 + exp(−(φ − φ_c)/m0)) with φ_c ≈ 0.70,
    m0 ≈ 0.011, so for φ ≤ 0.6 the dense branch enters with a weight < 2e-4 and
    Z = 1 + P4 to better than 1e-4 relative.  Reference of case 2 for all φ ≤ 0.6.

    Parameters
    ----------
    phi : float or ndarray
        Packing fraction, dimensionless.

    Returns
    -------
    float or ndarray
        Z, dimensionless.
    """
    phi = np.asarray(phi, dtype=float)
    return 1.0 + 2.0 * phi * luding_g4(phi)


def liu_z(phi):
    """Liu's fit of the stable hard-disk fluid, used as an independent cross-check.

    Z = (1 + φ²/8 + φ³/18 − 4φ⁴/21) / (1 − φ)²  (H. Liu, "Global equation of
    state and phase transitions of the hard disc systems", arXiv:2010.10624
    (2020), Eq. 1; fitted to modern simulation data).  It agrees with
    :func:`luding_z` to 0.02 % at φ ≤ 0.4, 0.1 % at φ = 0.5 and 0.01 % at
    φ = 0.6; the spread between the two is used as the reference uncertainty.

    Parameters
    ----------
    phi : float or ndarray
        Packing fraction, dimensionless.

    Returns
    -------
    float or ndarray
        Z, dimensionless.
    """
    phi = np.asarray(phi, dtype=float)
    return (1.0 + phi**2 / 8.0 + phi**3 / 18.0 - 4.0 * phi**4 / 21.0) / (1.0 - phi) ** 2


# ============================================================ Enskog and Haff
def enskog_frequency(phi, d, T, g2=None, m=1.0):
    """Enskog collision frequency per particle of hard disks in 2D.

    A disk sees the others at contact density n g2(σ); in the frame of a
    partner the collision cross-section is the length 2 d (the strip a disk of
    diameter d sweeps out against disks of diameter d), so the rate per
    particle is ω = n g2 · 2d · ⟨|v1 − v2|⟩.  For Maxwellian velocities of
    variance T/m per component the relative velocity has variance 2T/m per
    component and ⟨|g|⟩ = √(2T/m) √(π/2) = √(πT/m) (Rayleigh mean), so

        ω = 2 √π n d g2 √(T/m) = (8 φ g2 / (√π d)) √(T/m),   n = 4φ/(π d²).

    Parameters
    ----------
    phi : float
        Packing fraction, dimensionless.
    d : float
        Disk diameter, length units.
    T : float or ndarray
        Temperature per degree of freedom, m × velocity² units.
    g2 : float, optional
        Contact value g2(σ); default :func:`henderson_g2` (phi).
    m : float
        Disk mass.

    Returns
    -------
    float or ndarray
        ω, collisions per particle per time unit (each collision counts for both
        partners).
    """
    if g2 is None:
        g2 = float(henderson_g2(phi))
    return 8.0 * phi * g2 / (math.sqrt(math.pi) * d) * np.sqrt(np.asarray(T, float) / m)


def haff_T_of_c(c, eps, T0=1.0):
    """Temperature of smooth inelastic disks after c collisions per particle.

    Derivation (2D, constant ε, molecular chaos).  A collision removes
    ΔE = (m/4)(1 − ε²) g_n² (spec §3).  Collisions sample the normal relative
    speed with the flux weight |g_n|: with g_n Gaussian of variance 2T/m the
    collision-averaged ⟨g_n²⟩_c = ∫ g³ e^{−g²/4T} / ∫ g e^{−g²/4T} = 4T/m, so a
    collision removes (1 − ε²) T on average.  The N disks hold E = N T
    (2 translational degrees of freedom each), and c collisions per particle are
    N c / 2 collisions, so N dT = −(1 − ε²) T · N dc/2, i.e.

        T(c) = T0 exp(−(1 − ε²) c / 2).

    Parameters
    ----------
    c : float or ndarray
        Collisions per particle (2 × pair collisions / N), dimensionless.
    eps : float
        Constant normal restitution, in (0, 1].
    T0 : float
        Temperature at c = 0.

    Returns
    -------
    float or ndarray
        T(c), same units as T0.
    """
    return T0 * np.exp(-(1.0 - eps * eps) * np.asarray(c, float) / 2.0)


def haff_tau(eps, phi, d, T0, g2=None, m=1.0):
    """Haff's time τ of T(t) = T0 / (1 + t/τ)².

    With dc/dt = ω(T) = K √T (:func:`enskog_frequency`) the cooling law of
    :func:`haff_T_of_c` becomes dT/dt = −(1 − ε²)/2 · K T^{3/2}, whose solution is
    T = T0/(1 + t/τ)² with 1/τ = (1 − ε²) K √T0 / 4 = (1 − ε²) ω(T0) / 4
    (P. K. Haff, J. Fluid Mech. 134, 401 (1983); 2D Enskog form e.g.
    S. Luding et al., Phys. Rev. E 58, 3416 (1998)).

    Parameters
    ----------
    eps : float
        Constant normal restitution, in (0, 1).
    phi, d, T0, g2, m
        As in :func:`enskog_frequency`.

    Returns
    -------
    float
        τ, time units.
    """
    return 4.0 / ((1.0 - eps * eps) * float(enskog_frequency(phi, d, T0, g2, m)))


def haff_T_of_t(t, tau, T0=1.0):
    """Haff's law T(t) = T0 / (1 + t/τ)² (see :func:`haff_tau`)."""
    return T0 / (1.0 + np.asarray(t, float) / tau) ** 2


# ============================================================ rough disks
def rough_coefficients(eps, beta, q=0.5):
    """Coefficients of the two-temperature cooling of rough disks in 2D.

    Derivation (constant ε and β, equal disks m, radius a, I = q m a², spec §3
    rule with η = q(1 + β)/(2(1 + q)); molecular chaos with Maxwellian,
    uncorrelated translational velocities (variance T_tr/m per component) and
    spins (variance T_rot/I)).  Writing v12 = v1 − v2, Ω = ω1 + ω2,
    g_t = v12·t − aΩ, the impulse Δp = −(m/2)(1 + ε) g_n n − m η g_t t and
    Δω1 = Δω2 = η g_t/(q a) give per collision

        ΔE_tr  = −(m/4)(1 − ε²) g_n² − m η(1 − η) g_t² − m η aΩ g_t,
        ΔE_rot = m η aΩ g_t + (m η²/q) g_t².

    Collision averages: ⟨g_n²⟩_c = 4T_tr/m (flux weight, see
    :func:`haff_T_of_c`); g_t is independent of g_n with
    ⟨g_t²⟩ = 2T_tr/m + 2T_rot/(q m) and ⟨aΩ g_t⟩ = −a²⟨Ω²⟩ = −2T_rot/(q m).  So

        ⟨ΔE_tr⟩  = −(1 − ε²) T_tr − 2η(1 − η) T_tr + 2(η²/q) T_rot,
        ⟨ΔE_rot⟩ = 2(η²/q) T_tr − 2(η/q)(1 − η/q) T_rot.

    With E_tr = N T_tr, E_rot = N T_rot/2 and N dc/2 collisions per dc
    collisions per particle:

        dT_tr/dc  = −A T_tr + B T_rot,       dT_rot/dc = 2 (B T_tr − C T_rot),
        A = (1 − ε²)/2 + η(1 − η),   B = η²/q,   C = (η/q)(1 − η/q),

    the equations of S. Luding, M. Huthmann, S. McNamara and A. Zippelius,
    Phys. Rev. E 58, 3416 (1998) in 2D with the time replaced by c = ∫ω dt.
    This derivation agrees with the coefficients given in issue 7.

    Parameters
    ----------
    eps : float
        Normal restitution, in (0, 1].
    beta : float
        Tangential restitution, in [−1, 1].
    q : float
        Moment-of-inertia factor, I = q m a².

    Returns
    -------
    eta, A, B, C : float
        Dimensionless.
    """
    eta = q * (1.0 + beta) / (2.0 * (1.0 + q))
    A = (1.0 - eps * eps) / 2.0 + eta * (1.0 - eta)
    B = eta * eta / q
    C = (eta / q) * (1.0 - eta / q)
    return eta, A, B, C


def rough_ratio(eps, beta, q=0.5):
    """Asymptotic ratio R = T_rot/T_tr of the two-temperature theory.

    From :func:`rough_coefficients`, dR/dc = (dT_rot − R dT_tr)/(T_tr dc)
    = 2B + (A − 2C) R − B R², whose positive root is

        R = [(A − 2C) + √((A − 2C)² + 8B²)] / (2B).

    For β = −1 (smooth, B = 0) the rotational energy is not coupled and R is
    undefined; this returns ``nan`` there.  Elastic, perfectly rough disks
    (ε = β = 1) give equipartition, R = 1.

    Parameters
    ----------
    eps, beta, q : float
        As in :func:`rough_coefficients`.

    Returns
    -------
    float
        R, dimensionless.
    """
    _, A, B, C = rough_coefficients(eps, beta, q)
    if B == 0.0:
        return math.nan
    s = A - 2.0 * C
    return (s + math.sqrt(s * s + 8.0 * B * B)) / (2.0 * B)


def rough_ratio_of_c(c, eps, beta, R0, q=0.5):
    """R(c) = T_rot/T_tr of the two-temperature theory from R(0) = R0.

    The linear system of :func:`rough_coefficients` in c, x' = M x with
    x = (T_tr, T_rot), M = [[−A, B], [2B, −2C]], is solved exactly with the
    matrix exponential (eigen-decomposition; M has real eigenvalues because
    M12 M21 = 2B² ≥ 0).

    Parameters
    ----------
    c : ndarray
        Collisions per particle, dimensionless, ≥ 0.
    eps, beta, q : float
        As in :func:`rough_coefficients`.
    R0 : float
        Initial ratio T_rot/T_tr, > 0.

    Returns
    -------
    ndarray
        R(c), dimensionless.
    """
    _, A, B, C = rough_coefficients(eps, beta, q)
    M = np.array([[-A, B], [2.0 * B, -2.0 * C]])
    w, V = np.linalg.eig(M)
    w = w.real
    V = V.real
    coef = np.linalg.solve(V, np.array([1.0, R0]))
    c = np.asarray(c, dtype=float)
    x = V[:, :, None] * (coef[:, None] * np.exp(np.outer(w, c)))[None, :, :]
    x = x.sum(axis=1)
    return x[1] / x[0]


# ============================================================ bouncing disk
def eps_walton(v: float, eps0: float, v0: float | None) -> float:
    """Normal restitution of spec §3 / paper Eq. (A4), written independently of
    the engine: ε = 1 − (1 − ε0)(v/v0)^(1/5) for v ≤ v0, ε0 (v/v0)^(−1/4) above;
    constant ε0 when ``v0`` is None."""
    if v0 is None:
        return eps0
    if v <= v0:
        return 1.0 - (1.0 - eps0) * (v / v0) ** 0.2
    return eps0 * (v / v0) ** -0.25


def bounce_sequence(h: float, g: float, eps: Callable[[float], float], n_max: int,
                    v_elastic: float = 0.0) -> dict:
    """Impact times, speeds and apex heights of a disk dropped from height h.

    The disk falls from rest at height h above its floor contact, so it first
    hits at t_1 = √(2h/g) with speed u_1 = √(2gh).  Impact k with speed u_k
    sends it up with v_k = ε(u_k) u_k, it flies a parabola for 2 v_k/g, rises to
    h_k = v_k²/(2g) above contact and hits again with u_{k+1} = v_k.  So

        t_{k+1} = t_k + 2 v_k/g,   v_k = ε(v_{k−1}) v_{k−1}.

    For constant ε: v_k = ε^k √(2gh), t_K = √(2h/g)[1 + 2ε(1 − ε^{K−1})/(1 − ε)]
    → √(2h/g)(1 + ε)/(1 − ε), and the path to impact K is
    h[1 + 2ε²(1 − ε^{2(K−1)})/(1 − ε²)] → h(1 + ε²)/(1 − ε²).

    Parameters
    ----------
    h : float
        Drop height of the contact point above the floor, length units, > 0.
    g : float
        Gravity, > 0.
    eps : callable
        ε(u) as a function of the impact speed.
    n_max : int
        Number of impacts to compute.
    v_elastic : float
        Impacts slower than this are elastic (the engine's documented elastic
        cutoff, ``granular.config.ZENO_SPEED``); 0 for the plain law.

    Returns
    -------
    dict of ndarray, each of length n_max
        ``t`` impact times, ``u`` impact speeds, ``v`` rebound speeds,
        ``apex`` rebound heights above contact, ``path`` distance travelled up
        to each impact.
    """
    t = np.empty(n_max)
    u = np.empty(n_max)
    v = np.empty(n_max)
    path = np.empty(n_max)
    t[0] = math.sqrt(2.0 * h / g)
    u[0] = math.sqrt(2.0 * g * h)
    path[0] = h
    for k in range(n_max):
        e = 1.0 if u[k] < v_elastic else eps(u[k])
        v[k] = e * u[k]
        if k + 1 < n_max:
            t[k + 1] = t[k] + 2.0 * v[k] / g
            u[k + 1] = v[k]
            path[k + 1] = path[k] + v[k] ** 2 / g
    return {"t": t, "u": u, "v": v, "apex": v**2 / (2.0 * g), "path": path}
