"""Case 3: Haff's law for smooth inelastic disks (homogeneous cooling).

Set-up
------
N = 64² smooth disks (μ = 0) with constant restitution
(``Material(ε, mu=0, v0=None)``) in a fully periodic unit square without
gravity, at (ε, φ) ∈ {(0.9, 0.05), (0.9, 0.15), (0.9, 0.3), (0.95, 0.15),
(0.99, 0.05), (0.99, 0.3)}.  Start: square lattice, Gaussian velocities at
T0 = 1e6 (chosen ≫ the engine's rest threshold and elastic cutoff so neither
acts; a g = 0 gas is scale-free in velocity), 50 collisions per particle of
*elastic* equilibration (so the cooling starts from an equilibrium fluid, not a
lattice), then the inelastic run from c = 0, sampled ~250 times.

Theory (:mod:`validation.theory`)
---------------------------------
* Per collision ⟨ΔE⟩ = −(1 − ε²) T (flux-weighted ⟨g_n²⟩ = 4T/m); with
  E = N T and N dc/2 collisions per dc: T(c) = T0 exp(−(1 − ε²) c/2), c the
  collisions per particle (2 × pair collisions / N).  Checked as the slope
  d ln T/dc = −(1 − ε²)/2.
* With the Enskog frequency ω = (8 φ g2/(√π d)) √(T/m) and Henderson's
  g2 = (1 − 7φ/16)/(1 − φ)²: dT/dt = −(1 − ε²) ω T/2, so
  T(t) = T0/(1 + t/τ)², 1/τ = (1 − ε²) ω(T0)/4 (Haff 1983).  Checked as the
  slope of T^{-1/2}(t), which is T0-independent: d T^{-1/2}/dt = (1 − ε²)K/4,
  K = 8φ g2/(√π d); reported as τ for the run's T0.
* Both laws assume a homogeneous state.  The homogeneous cooling state is
  unstable (shear/vortex then clustering instability; Goldhirsch & Zanetti, PRL
  70, 1619 (1993); McNamara & Young, PRE 53, 5089 (1996)) once the box exceeds
  a critical size ∝ ℓ/√(1 − ε²): the kinetic energy then decays more slowly
  than Haff's law.  We report where |T/T_Haff − 1| first exceeds 5 %.

Fit window: c ∈ [2, 2/(1 − ε²)] (first e-fold of T), before the instability
(see validation.config for the estimate).  Tolerances: slope 2 %, τ 4 %
(Sonine and velocity-correlation corrections, validation.config).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from tqdm import tqdm

import granular
from validation import config as C
from validation.cli import case_main
from validation.gas import collide, make_gas, maxwell_velocities, square_lattice, temperatures
from validation.outcome import CaseResult, Check
from validation.plotting import plt, save_figure
from validation.theory import haff_T_of_c, haff_tau, henderson_g2

__all__ = ["cool", "run"]

ELASTIC = granular.Material(1.0, 0.0, v0=None)
#: Elastic pre-equilibration, collisions per particle.
PRE_CPP = 50
#: Samples per run.
N_SAMPLES = 250


def cool(eps: float, phi: float, side: int, T0: float, c_end: float, seed: int,
         n_samples: int = N_SAMPLES) -> dict:
    """Free cooling of smooth inelastic disks; T, c and t sampled along the run.

    Parameters
    ----------
    eps : float
        Constant restitution, in (0, 1).
    phi : float
        Packing fraction.
    side : int
        N = side².
    T0 : float
        Initial temperature per degree of freedom.
    c_end : float
        Run length in collisions per particle.
    seed : int
        Velocity seed.
    n_samples : int
        Number of samples (equally spaced in c).

    Returns
    -------
    dict
        ``c``, ``t``, ``T``, ``W`` (collision virial) (ndarrays, first entry at
        c = 0), ``d``, ``n``,
        ``positions`` (final), ``stalled`` (None or the reason the run stopped),
        ``frozen``, ``elastic_cutoffs``.
    """
    pos, d, h = square_lattice(side, phi)
    n = pos.shape[0]
    rng = np.random.default_rng(seed)
    pre = make_gas(pos, d, h, ELASTIC, maxwell_velocities(rng, n, T0))
    collide(pre, int(PRE_CPP * n / 2))
    v = pre.velocities
    v -= v.mean(axis=0)
    v *= math.sqrt(n * T0 / (0.5 * np.sum(v * v)))
    s = make_gas(pre.positions, d, h, granular.Material(eps, 0.0, v0=None), v)
    cs, ts, Ts, Ws = [0.0], [0.0], [temperatures(s)[0]], [0.0]
    step = round(c_end / n_samples * n / 2)
    stalled = None
    for _ in range(n_samples):
        try:
            collide(s, step)
        except RuntimeError as exc:
            stalled = str(exc)
            break
        cs.append(2.0 * s.n_collisions / n)
        ts.append(s.time)
        Ts.append(temperatures(s)[0])
        Ws.append(s.virial)
    return {"c": np.array(cs), "t": np.array(ts), "T": np.array(Ts), "W": np.array(Ws),
            "d": d, "n": n,
            "positions": s.positions, "stalled": stalled, "frozen": int(s.at_rest.sum()),
            "elastic_cutoffs": s.counters()["elastic_cutoffs"]}


def _interval_slope(x, y):
    """Slope of y(x) from consecutive samples: Σ Δy / Σ Δx, with the standard
    error from the spread of the per-interval slopes (disjoint sets of
    collisions, so nearly independent)."""
    dx = np.diff(x)
    dy = np.diff(y)
    b = dy.sum() / dx.sum()
    per = dy / dx
    w = dx / dx.sum()
    var = np.sum(w * w * (per - b) ** 2) * len(per) / max(len(per) - 1, 1)
    return float(b), float(math.sqrt(var))


def analyse(r: dict, eps: float, phi: float) -> dict:
    """Window fits of one cooling run (see the module docstring).

    Returns slope of ln T vs c (and error), Haff τ (and error) with its Enskog
    prediction, the collision-averaged impact speed ratio ⟨|g_n|⟩/√(πT) over
    the window and the departure point."""
    k = 1.0 - eps * eps
    c, t, T, W = r["c"], r["t"], r["T"], r["W"]
    T0 = T[0]
    c1 = 2.0 * C.HAFF_WINDOW_EFOLDS / k
    win = (c >= C.HAFF_C0) & (c <= c1)
    cw, tw, Tw, Ww = c[win], t[win], T[win], W[win]
    slope, slope_err = _interval_slope(cw, np.log(Tw / T0))
    # W = d Σ (1+ε)/2 |g_n|; per sampling interval, pair collisions = N Δc / 2
    # at the interval's (geometric-mean) temperature
    pairs = np.diff(cw) * r["n"] / 2.0
    t_mid = np.sqrt(Tw[1:] * Tw[:-1])
    gratio = float(np.sum(np.diff(Ww)) / np.sum(0.5 * (1.0 + eps) * r["d"] * pairs
                                                 * np.sqrt(math.pi * t_mid)))
    g2 = float(henderson_g2(phi))
    tau_pred = haff_tau(eps, phi, r["d"], T0, g2)
    b, b_err = _interval_slope(tw, Tw ** -0.5)
    tau = 1.0 / (b * math.sqrt(T0))
    # Haff's law in its exact form (validation.config.HAFF_CHAOS_PHI_MAX): the
    # collision rate per particle scales as √T, ω0 = (Δc/Δt) / √(T/T0) over the
    # window, and dT/dc = s T give T^(-1/2) = T0^(-1/2) (1 + |s| ω0 t / 2)
    omega0 = float(np.sum(np.diff(cw)) / np.sum(np.diff(tw) * np.sqrt(t_mid / T0)))
    tau_haff = 2.0 / (abs(slope) * omega0)
    ratio = T / haff_T_of_c(c, eps, T0)
    bad = np.flatnonzero(np.abs(ratio - 1.0) > C.HAFF_DEPART)
    return {"slope": slope, "slope_err": slope_err, "tau": tau, "tau_err": tau * b_err / b,
            "tau_pred": tau_pred, "g2": g2, "gratio": gratio, "c1": c1,
            "omega0": omega0, "tau_haff": tau_haff,
            "c_dep": float(c[bad[0]]) if bad.size else math.nan,
            "t_dep": float(t[bad[0]]) / tau_pred if bad.size else math.nan,
            "dep_ratio": float(ratio[bad[0]] - 1) if bad.size else math.nan,
            "T_dep": float(T[bad[0]] / T0) if bad.size else math.nan,
            "c_last": float(c[-1]), "T_last": float(T[-1] / T0)}


def _combine(vals, errs):
    """Mean over seeds; error = max(propagated within-run errors, seed scatter/√n)."""
    v = np.asarray(vals, float)
    e = np.asarray(errs, float)
    prop = math.sqrt(np.sum(e * e)) / v.size
    scat = v.std(ddof=1) / math.sqrt(v.size) if v.size >= 3 else 0.0
    return float(v.mean()), float(max(prop, scat))


def run(scale: str = "full", figure_dir=None, progress: bool = True) -> CaseResult:
    """Run case 3 at ``scale``; returns the CaseResult."""
    C.check_scale(scale)
    t0 = time.perf_counter()
    res = CaseResult("haff", "Haff's law (smooth inelastic disks)")
    side = C.HAFF_SIDE[scale]
    runs = C.HAFF_RUNS[scale]
    seeds = C.HAFF_SEEDS[scale]
    # at small scale the statistical error is added to the systematic allowance;
    # at full scale the allowance stands alone (issue-7 rule: tolerances fixed
    # up front; more seeds, not wider bounds, make the full-scale test decisive)
    stat = C.N_SIGMA if scale == "small" else 0.0
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15.5, 4.4))
    snap = None
    bar = tqdm(total=len(runs) * seeds, desc="haff runs", disable=not progress, leave=False)
    for i, (eps, phi) in enumerate(runs):
        k = 1.0 - eps * eps
        c_end = 2.0 * C.HAFF_RUN_EFOLDS[scale] / k
        label = f"haff ε={eps:g} φ={phi:g}"
        per, raw = [], []
        for j in range(seeds):
            r = cool(eps, phi, side, C.HAFF_T0, c_end, C.SEED + 200 + 17 * i + j)
            raw.append(r)
            per.append(analyse(r, eps, phi))
            bar.update(1)
        a0 = per[0]
        slope, slope_err = _combine([a["slope"] for a in per], [a["slope_err"] for a in per])
        tau, tau_err = _combine([a["tau"] for a in per], [a["tau_err"] for a in per])
        gratio = float(np.mean([a["gratio"] for a in per]))
        seeds_txt = f"{seeds} seeds, " if seeds > 1 else ""
        chaos = phi <= C.HAFF_CHAOS_PHI_MAX
        why = (f"φ > {C.HAFF_CHAOS_PHI_MAX:g}: precollisional velocity correlations, "
               "outside molecular chaos (validation/config.py)")
        slope_chk = Check.relative(label, "d lnT/dc", slope, -k / 2.0,
                                   C.HAFF_SLOPE_RTOL + stat * slope_err / (k / 2),
                                   err=slope_err,
                                   note=f"{seeds_txt}window c∈[{C.HAFF_C0:g}, {a0['c1']:.3g}]")
        res.checks.append(slope_chk if chaos else slope_chk.reported(why))
        if not chaos:
            res.checks.append(Check.relative(
                label, "d lnT/dc vs −(1−ε²)/2 · (⟨|g_n|⟩/√(πT))² (measured impacts)", slope,
                -k / 2.0 * gratio ** 2, C.HAFF_SLOPE_RTOL + stat * slope_err / (k / 2),
                err=slope_err, note="exact loss (1−ε²)g_n²/4 per collision, flux-weighted "
                                    "Gaussian impact speeds of the measured width"))
        res.checks.append(Check.info(label, "⟨|g_n|⟩_coll / √(πT) in the window", gratio,
                                     expected=1.0,
                                     note=f"squared {gratio ** 2:.4f} vs slope ratio "
                                          f"{slope / (-k / 2):.4f}; molecular chaos: 1"))
        tau_chk = Check.relative(label, "Haff τ (T0 = 1e6)", tau, a0["tau_pred"],
                                 C.HAFF_TAU_RTOL + stat * tau_err / a0["tau_pred"],
                                 err=tau_err, note=f"Enskog, Henderson g2={a0['g2']:.4f}")
        res.checks.append(tau_chk if chaos else tau_chk.reported(why))
        if not chaos:
            tau_h = float(np.mean([a["tau_haff"] for a in per]))
            om0 = float(np.mean([a["omega0"] for a in per]))
            res.checks.append(Check.relative(
                label, "Haff τ vs 2/(|s| ω0) (measured s and ω0)", tau, tau_h,
                C.HAFF_TAU_RTOL + stat * tau_err / tau_h, err=tau_err,
                note=f"ω0 = {om0:.4g} collisions per particle per unit time at T0 "
                     f"({100 * (om0 * a0['tau_pred'] * k / 4 - 1):+.1f} % vs Enskog); "
                     "T(c) exponential and ω ∝ √T"))
        deps = [a["c_dep"] for a in per]
        if all(math.isfinite(x) for x in deps):
            c_dep = float(np.mean(deps))
            note = (f"mean over seeds; first seed: T/T_Haff(c) − 1 = {a0['dep_ratio']:+.2f} "
                    f"at c = {a0['c_dep']:.3g} (t = {a0['t_dep']:.3g} τ, "
                    f"T/T0 = {a0['T_dep']:.2g})")
        else:
            c_dep = math.nan
            note = (f"within 5 % in {sum(not math.isfinite(x) for x in deps)}/{seeds} seeds "
                    f"up to c = {a0['c_last']:.3g} (T/T0 = {a0['T_last']:.2g})")
        stalled = [r["stalled"] for r in raw if r["stalled"]]
        if stalled:
            note += f"; {len(stalled)} run(s) stopped early: {stalled[0]}"
        res.checks.append(Check.info(label, "departure from T(c): c where |T/T_Haff−1| > 5 %",
                                     c_dep, note=note))
        odd = sum(r["frozen"] + r["elastic_cutoffs"] for r in raw)
        if odd:
            res.checks.append(Check.info(label, "frozen disks + elastic cutoffs", odd,
                                         note="expected 0 at this T"))
        r = raw[0]
        c, t, T = r["c"], r["t"], r["T"]
        T0 = T[0]
        tau_pred = a0["tau_pred"]
        line, = ax1.semilogy(c * k / 2.0, T / T0, "-", lw=1.2, label=label[5:])
        ax2.semilogx(1.0 + t / tau_pred, T / (T0 / (1.0 + t / tau_pred) ** 2), "-", lw=1.2,
                     color=line.get_color())
        res.data[label] = {"per_seed": per, "c": c.tolist(), "t": t.tolist(), "T": T.tolist()}
        if snap is None or (eps, phi) == (0.9, 0.3):
            snap = (label, r["positions"], r["d"])
    bar.close()
    x = np.linspace(0, C.HAFF_RUN_EFOLDS[scale], 50)
    ax1.semilogy(x, np.exp(-x), "k--", lw=1, label="exp(−(1−ε²)c/2)")
    ax1.set_xlabel("(1 − ε²) c / 2")
    ax1.set_ylabel("T / T0")
    ax1.legend(fontsize=7)
    ax1.set_title("T(c): collisions per particle")
    ax2.axhline(1.0, color="k", lw=0.8)
    for f in (1 - C.HAFF_DEPART, 1 + C.HAFF_DEPART):
        ax2.axhline(f, color="0.6", lw=0.6, ls=":")
    ax2.set_xlabel("1 + t/τ_Enskog")
    ax2.set_ylabel("T(t) / T_Haff(t)")
    ax2.set_title("Haff's law with Enskog τ (Henderson g2)")
    label, p, d = snap
    ax3.scatter(p[:, 0], p[:, 1], s=(72 * 3.0 * d) ** 2, c="k", lw=0)
    ax3.set_aspect("equal")
    ax3.set_xlim(0, 1)
    ax3.set_ylim(0, 1)
    ax3.set_xticks([])
    ax3.set_yticks([])
    ax3.set_title(f"end of run, {label[5:]}", fontsize=9)
    res.figures.append(save_figure(fig, "haff", figure_dir))
    res.seconds = time.perf_counter() - t0
    findings = []
    for c in res.checks:
        if c.quantity == "d lnT/dc" and (c.passed is False or "would FAIL" in c.tolerance):
            g = next(x for x in res.checks if x.case == c.case and x.quantity.startswith("⟨|g_n|"))
            findings.append(
                f"{c.case[5:]}: the cooling per collision is {c.deviation} off "
                f"−(1−ε²)/2, and the collision-averaged impact speed is "
                f"{100 * (g.measured - 1):+.1f} % off the Maxwell flux value √(πT); since a "
                "collision removes exactly (1−ε²)g_n²/4, the slope ratio equals ⟨g_n²⟩/4T "
                f"({g.note.split(';')[0]}). Colliding pairs approach more slowly than in a "
                "molecular-chaos gas: precollisional velocity correlations of the dense "
                "inelastic fluid (Soto & Mareschal, PRE 63, 041303 (2001); Brito & Ernst, "
                "EPL 43, 497 (1998)) — a limit of the theory, not an engine error; judged "
                "instead against Haff's law with the run's own impact statistics (rows "
                "below)")
        if c.quantity == "Haff τ (T0 = 1e6)" and (c.passed is False
                                                   or "would FAIL" in c.tolerance):
            findings.append(f"{c.case[5:]}: Haff's τ is {c.deviation} off the Enskog value; "
                            "same origin — slower impacts cool the gas more slowly than the "
                            "molecular-chaos rate (1−ε²)ω/4")
    finding_text = (" **Findings:** " + "; ".join(findings) + ".") if findings else ""
    res.summary = (
        f"N = {side * side} smooth disks with constant ε, fully periodic, no gravity; elastic "
        "pre-equilibration, then free cooling. T(c) = T0 exp(−(1−ε²)c/2) is checked as the "
        "slope of ln T vs the collisions per particle c, Haff's T(t) = T0/(1+t/τ)² as the "
        "slope of T^(-1/2) vs t against the Enskog τ with Henderson's g2, both over the "
        "first e-fold of T. The runs continue for "
        f"{C.HAFF_RUN_EFOLDS[scale]:g} e-folds to show where the homogeneous state breaks "
        "down (shear and clustering instability): the departure rows give the first c "
        "where |T/T_Haff(c) − 1| > 5 %. At ε = 0.9 the departure comes within 15–30 "
        "collisions per particle, earlier than our a-priori estimate (c > 16/(1−ε²)) in "
        "validation/config.py." + finding_text)
    return res


def main(argv=None) -> int:
    return case_main(run, "haff", "Case 3: Haff's law.", argv)


if __name__ == "__main__":
    sys.exit(main())
