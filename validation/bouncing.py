"""Case 1: one disk dropped on the floor — bounce times, heights, time to rest.

Set-up
------
One smooth disk (μ = 0, so no spin and no tangential motion; the detachment
rule of the engine then never acts) of the spec's diameter d, released from rest with
its contact point h = 0.5 L above the flat floor, g = 1.  Restitution either
constant (``Material(ε, mu=0, v0=None)``, ε ∈ {0.6, 0.8, 0.95}) or the ε(v) law
of spec §3 (materials A and B: ε0 = 0.6, 0.9; v0 = 0.02).

Theory (:func:`validation.theory.bounce_sequence`)
--------------------------------------------------
Impact k with speed u_k rebounds with v_k = ε(u_k) u_k, flies 2 v_k/g, rises
h_k = v_k²/2g, so t_{k+1} = t_k + 2 v_k/g from t_1 = √(2h/g).  For constant ε
the sums converge: time to rest √(2h/g)(1 + ε)/(1 − ε) and path
h(1 + ε²)/(1 − ε²) (issue 7).  For ε(v) it is the recursion
v_{k+1} = ε(v_k) v_k.

How the engine cuts the sequence (documented engine choices, granular.config)
-----------------------------------------------------------------------------
* Rest rule (spec §4): after the 10th consecutive impact leaving the disk with
  kinetic energy < E_tr = 5e-5, it is frozen at that impact.  So the engine's
  "time to rest" is the partial sum t_K up to that impact K, and its path the
  partial path; we compare *partial sums up to the K where the rest rule fired*
  (and check that K is the one the rule predicts), and separately check that
  t_K plus the analytic geometric tail √(2h/g) 2ε^K/(1 − ε) gives the closed
  form √(2h/g)(1 + ε)/(1 − ε) (constant ε without elastic impacts).
* Elastic cutoff (ours): for constant-ε materials impacts slower than
  ``ZENO_SPEED`` = 1e-3 are elastic.  The expected sequence includes it; it
  matters for ε = 0.6 only.

Measurement
-----------
The disk is sampled once per flight with ``advance``: from the engine state
(y, v_y) at a time t_s just after impact k, the rebound speed is
v_up = √(v_y² + 2g(y − d/2)) and the impact time t_s − (v_up − v_y)/g (exact
kinematics of the free flight).  The engine's impact counter must grow by
exactly one per flight.  A twin system run with ``settle()`` gives the time of
rest (the time of the freezing impact) and K.

Tolerance: relative 1e-9 on every time, height and sum (round-off is ~1e-13),
exact equality of K, rest position y = d/2 to 1e-9 relative.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

import granular
from granular import config as gconfig
from validation import config as C
from validation.cli import case_main
from validation.outcome import CaseResult, Check
from validation.plotting import plt, save_figure
from validation.theory import bounce_sequence, eps_walton

__all__ = ["expected_rest_impact", "measure_bounces", "run"]

G = 1.0
D = gconfig.DIAMETER


def expected_rest_impact(v: np.ndarray) -> int:
    """1-based index K of the impact at which the spec §4 rest rule freezes a
    disk whose rebound speeds are ``v`` (no spin): the REST_COLLISIONS-th
    consecutive impact with v²/2 < E_tr."""
    low = 0
    for k, vk in enumerate(v):
        low = low + 1 if 0.5 * vk * vk < gconfig.REST_ENERGY_TRANS else 0
        if low >= gconfig.REST_COLLISIONS:
            return k + 1
    return -1


def measure_bounces(material: granular.Material, h: float, max_impacts: int = 5000) -> dict:
    """Impact times and rebound heights of one dropped disk, read from the engine.

    Parameters
    ----------
    material : granular.Material
        μ must be 0 (no spin).
    h : float
        Drop height of the contact point, units of L.
    max_impacts : int
        Safety limit.

    Returns
    -------
    dict
        ``t`` impact times, ``v`` rebound speeds, ``apex`` rebound heights above
        contact (ndarrays, impacts 1..K-1 sampled in flight), ``K`` the impact at
        which the disk froze, ``t_rest`` its time (from ``settle``), ``y_rest``,
        ``counter_ok`` (the impact counter grew by one per flight).
    """
    a = D / 2.0
    s = granular.System([[0.5, a + h]], D, material, gravity=G)
    ts, vs = [], []
    counter_ok = True
    while not s.at_rest[0] and len(ts) < max_impacts:
        y, vy = float(s.positions[0, 1]), float(s.velocities[0, 1])
        # time to the next impact from the current engine state (free flight)
        u = math.sqrt(vy * vy + 2.0 * G * max(y - a, 0.0))
        t_hit = (vy + u) / G
        # sample a short time after the impact: 1/40 of the shortest possible
        # next flight 2 ε u / g for any ε >= 0.1
        n0 = s.n_wall_collisions
        s.advance(t_hit + 0.005 * u / G)
        if s.at_rest[0]:
            break
        if s.n_wall_collisions - n0 != 1:
            counter_ok = False
            break
        y, vy = float(s.positions[0, 1]), float(s.velocities[0, 1])
        v_up = math.sqrt(vy * vy + 2.0 * G * max(y - a, 0.0))
        ts.append(s.time - (v_up - vy) / G)
        vs.append(v_up)
    twin = granular.System([[0.5, a + h]], D, material, gravity=G)
    summ = twin.settle()
    v = np.array(vs)
    return {"t": np.array(ts), "v": v, "apex": v * v / (2.0 * G), "K": twin.n_wall_collisions,
            "t_rest": summ.time, "y_rest": float(twin.positions[0, 1]),
            "all_at_rest": summ.all_at_rest, "counter_ok": counter_ok,
            "zeno": summ.zeno, "corrections": summ.corrections}


def elastic_cutoff(material: granular.Material) -> float:
    """Impact speed below which the engine makes a collision elastic: its
    documented elastic cutoff ``ZENO_SPEED``, applied to constant-restitution
    materials only (granular/system.py: "elastic cutoff only for constant
    restitution"; ε(v) → 1 at low speed already)."""
    return gconfig.ZENO_SPEED if material.v0 is None else 0.0


def _case(label, material, eps_fn, h, closed_form_eps=None):
    m = measure_bounces(material, h)
    n = max(m["K"], len(m["t"])) + 5
    vcut = elastic_cutoff(material)
    th = bounce_sequence(h, G, eps_fn, n, v_elastic=vcut)
    K = m["K"]
    k_exp = expected_rest_impact(th["v"])
    checks = []
    nk = len(m["t"])
    # impacts sampled in flight: 1..nk (the freezing impact K is not followed by a flight)
    rt = np.max(np.abs(m["t"] / th["t"][:nk] - 1.0)) if nk else math.inf
    ra = np.max(np.abs(m["apex"] / th["apex"][:nk] - 1.0)) if nk else math.inf
    checks.append(Check.bound(label, f"impact times t_1..t_{nk} (max rel. dev.)", rt,
                              C.BOUNCE_RTOL, expected=0.0,
                              note="counter +1 per flight" if m["counter_ok"]
                              else "impact counter did not grow by exactly 1 per flight"))
    if not m["counter_ok"]:
        checks[-1].passed = False
    checks.append(Check.bound(label, f"rebound heights h_1..h_{nk} (max rel. dev.)", ra,
                              C.BOUNCE_RTOL, expected=0.0))
    checks.append(Check.equal(label, "impact K where the rest rule froze it", K, k_exp,
                              note=f"rule: {gconfig.REST_COLLISIONS} consecutive impacts "
                                   f"with v²/2 < {gconfig.REST_ENERGY_TRANS:g}"))
    t_part = th["t"][K - 1] if K >= 1 else math.nan
    p_part = th["path"][K - 1] if K >= 1 else math.nan
    n_el = int(np.sum(th["u"][:max(K, 0)] < vcut))
    note_t = f"partial sum to impact K={K}"
    if n_el:
        note_t += f" ({n_el} impacts below the elastic cutoff {vcut:g} are elastic)"
    checks.append(Check.relative(label, "time to rest t_K", m["t_rest"], t_part, C.BOUNCE_RTOL,
                                 note=note_t))
    path_meas = h + 2.0 * float(np.sum(m["apex"][: K - 1])) if K >= 1 else math.nan
    checks.append(Check.relative(label, "path to rest", path_meas, p_part, C.BOUNCE_RTOL,
                                 note=f"h + 2 Σ h_k, k < K={K}"))
    if closed_form_eps is not None:
        e = closed_form_eps
        t_inf = math.sqrt(2 * h / G) * (1 + e) / (1 - e)
        path_inf = h * (1 + e * e) / (1 - e * e)
        if n_el == 0:
            tail = math.sqrt(2 * h / G) * 2 * e**K / (1 - e)
            checks.append(Check.relative(label, "t_K + geometric tail vs √(2h/g)(1+ε)/(1−ε)",
                                         m["t_rest"] + tail, t_inf, C.BOUNCE_RTOL,
                                         note=f"tail = √(2h/g)·2ε^K/(1−ε) = {tail:.3g}"))
            ptail = h * 2 * e ** (2 * K) / (1 - e * e)
            checks.append(Check.relative(label, "path + tail vs h(1+ε²)/(1−ε²)",
                                         path_meas + ptail, path_inf, C.BOUNCE_RTOL,
                                         note=f"tail = 2hε^(2K)/(1−ε²) = {ptail:.3g}"))
        else:
            checks.append(Check.info(label, "time to rest vs closed form √(2h/g)(1+ε)/(1−ε)",
                                     m["t_rest"], expected=t_inf,
                                     note="closed form assumes ε at every speed; the elastic "
                                          "cutoff makes the last impacts elastic"))
    checks.append(Check.relative(label, "rest height y / (d/2)", m["y_rest"] / (D / 2), 1.0,
                                 C.BOUNCE_RTOL, note="at rest on the floor"))
    return checks, m, th


def run(scale: str = "full", figure_dir=None, progress: bool = True) -> CaseResult:
    """Run case 1 (tiny at every scale: one disk).  Returns the CaseResult."""
    C.check_scale(scale)
    t0 = time.perf_counter()
    h = C.BOUNCE_HEIGHT
    res = CaseResult("bouncing", "Bouncing disk")
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    cases = [(f"bounce ε={e:g}", granular.Material(e, 0.0, v0=None),
              (lambda u, e=e: e), e) for e in C.BOUNCE_EPS]
    cases += [(f"bounce ε(v) ε0={e0:g} v0={v0:g}", granular.Material(e0, 0.0, v0=v0),
               (lambda u, e0=e0, v0=v0: eps_walton(u, e0, v0)), None)
              for e0, v0 in C.BOUNCE_EPS_V]
    for label, mat, fn, ce in cases:
        checks, m, th = _case(label, mat, fn, h, ce)
        res.checks += checks
        K = m["K"]
        k = np.arange(1, K + 1)
        line, = ax1.semilogy(k, th["apex"][:K], "-", lw=1, label=label.replace("bounce ", ""))
        ax1.semilogy(np.arange(1, len(m["apex"]) + 1), m["apex"], "o", ms=3,
                     color=line.get_color(), mfc="none")
        ax2.plot(k, th["t"][:K], "-", lw=1, color=line.get_color())
        ax2.plot(np.arange(1, len(m["t"]) + 1), m["t"], "o", ms=3, color=line.get_color(),
                 mfc="none")
        ax2.plot([K], [m["t_rest"]], "k*", ms=8)
        if ce is not None:
            ax2.axhline(math.sqrt(2 * h / G) * (1 + ce) / (1 - ce), color=line.get_color(),
                        ls=":", lw=0.8)
        res.data[label] = {"K": K, "t_rest": m["t_rest"], "t": m["t"].tolist(),
                           "apex": m["apex"].tolist()}
    ax1.axhline(gconfig.REST_ENERGY_TRANS / G, color="0.5", ls="--", lw=0.8)
    ax1.text(1, gconfig.REST_ENERGY_TRANS / G * 1.5, "rest-rule energy E_tr/(mg)", fontsize=7,
             color="0.4")
    ax1.set_xlabel("impact k")
    ax1.set_ylabel("rebound height h_k  [L]")
    ax1.set_title("lines: theory, circles: engine")
    ax1.legend(fontsize=7)
    ax2.set_xlabel("impact k")
    ax2.set_ylabel("impact time t_k  [√(L/g)]")
    ax2.set_title("★ engine's time of rest; dotted: √(2h/g)(1+ε)/(1−ε)")
    res.figures.append(save_figure(fig, "bouncing", figure_dir))
    res.seconds = time.perf_counter() - t0
    res.summary = (
        "One smooth disk dropped from h = 0.5 L (g = 1, d = 0.01784). Impact times and "
        "rebound heights are read from the engine state once per flight and compared "
        "bounce by bounce with the exact sequence t_{k+1} = t_k + 2v_k/g, v_k = ε(u_k)u_k "
        "(constant ε and the ε(v) law of spec §3). The engine's rest rule freezes the disk "
        "at the 10th consecutive impact below E_tr, so time to rest and path are compared "
        "as partial sums up to that impact K (and K itself with the rule); for constant ε "
        "the partial sum plus the analytic geometric tail reproduces the closed forms "
        "√(2h/g)(1+ε)/(1−ε) and h(1+ε²)/(1−ε²). The expected sequence includes the "
        "engine's documented elastic cutoff (impacts slower than 1e-3 are elastic), which "
        "only ε = 0.6 reaches.")
    return res


def main(argv=None) -> int:
    return case_main(run, "bouncing", "Case 1: bouncing disk.", argv)


if __name__ == "__main__":
    sys.exit(main())
