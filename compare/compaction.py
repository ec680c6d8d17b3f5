"""Fits of the compaction curve ρ(t) with the classical relaxation laws.

t is the tap number (t > 0, dimensionless) and ρ the packing fraction
(spec §5). Three laws are fitted, each with four parameters:

- ``"inverse_log"``: ρ_∞ − Δρ / (1 + B ln(1 + t/τ))
  (Knight et al., Phys. Rev. E 51, 3957 (1995));
- ``"stretched_exp"``: ρ_∞ − Δρ exp(−(t/τ)^β)
  (Philippe & Bideau, Europhys. Lett. 60, 677 (2002));
- ``"mittag_leffler"``: ρ_∞ − Δρ E_α(−(t/τ)^α)
  (Arsenović et al., Phys. Rev. E 74, 061302 (2006)).

ρ_∞ is the asymptotic density, Δρ = ρ_∞ − ρ(0) the total compaction (ρ(0)
extrapolated to t = 0), τ a time scale in taps, and B, β, α dimensionless
shape parameters. The Mittag-Leffler law interpolates between a stretched
exponential at short times and a power-law tail t^{−α} at long times; the
paper (§5) reports that its simulations follow it. E_α comes from
``compare.mittag_leffler``.

Fitting (ours): nonlinear least squares (``scipy.optimize.curve_fit``, trust
region reflective, bounded) in the internal parameters (ρ_∞, Δρ, ln τ, shape)
-- ln B for the inverse-log law -- so that the time scales are well
conditioned. Starting values come from a grid over the nonlinear parameters
(τ over the data's t range, the shape over its usual range) on which ρ_∞ and
Δρ, which enter linearly, are solved exactly by linear least squares; the two
best grid points are refined and the fit with the smaller residual kept.
Standard errors are the square roots of the diagonal of the covariance
returned by curve_fit (scaled by the residual variance unless ``sigma`` is
given, in which case ``sigma`` is taken as absolute), transformed to τ and B
by the delta method.

Model comparison: Gaussian log-likelihood, with the noise variance estimated
by maximum likelihood (σ̂² = RSS/n, one extra parameter) when ``sigma`` is not
given: ln L = −(n/2)(ln(2π RSS/n) + 1); with ``sigma``: ln L = −χ²/2 −
Σ ln σ_i − (n/2) ln 2π. AIC = 2k − 2 ln L, BIC = k ln n − 2 ln L,
AICc = AIC + 2k(k + 1)/(n − k − 1), k counting every fitted parameter
including the variance. Differences of AIC between laws are meaningful (same
data, same likelihood); absolute values are not.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy import optimize

from compare import config as cfg
from compare.mittag_leffler import mittag_leffler

__all__ = ["LAWS", "FitResult", "compaction_law", "fit_all", "fit_compaction"]


# ---------------------------------------------------------------------------
# The laws
# ---------------------------------------------------------------------------


def _inverse_log(t, rho_inf, delta_rho, B, tau):
    return rho_inf - delta_rho / (1.0 + B * np.log1p(t / tau))


def _stretched_exp(t, rho_inf, delta_rho, tau, beta):
    return rho_inf - delta_rho * np.exp(-((t / tau) ** beta))


def _mittag_leffler_law(t, rho_inf, delta_rho, tau, alpha):
    return rho_inf - delta_rho * mittag_leffler(alpha, -((t / tau) ** alpha))


@dataclass(frozen=True)
class _Law:
    name: str
    params: tuple[str, ...]
    model: Callable[..., np.ndarray]
    reference: str


#: The laws by name, with their parameter names in order.
LAWS: dict[str, _Law] = {
    "inverse_log": _Law(
        "inverse_log", ("rho_inf", "delta_rho", "B", "tau"), _inverse_log,
        "Knight et al., Phys. Rev. E 51, 3957 (1995)",
    ),
    "stretched_exp": _Law(
        "stretched_exp", ("rho_inf", "delta_rho", "tau", "beta"), _stretched_exp,
        "Philippe & Bideau, Europhys. Lett. 60, 677 (2002)",
    ),
    "mittag_leffler": _Law(
        "mittag_leffler", ("rho_inf", "delta_rho", "tau", "alpha"), _mittag_leffler_law,
        "Arsenović et al., Phys. Rev. E 74, 061302 (2006)",
    ),
}


def _law(name: str) -> _Law:
    if name not in LAWS:
        raise ValueError(f"law must be one of {tuple(LAWS)}, got {name!r}.")
    return LAWS[name]


def _check_t(t, name: str = "t") -> np.ndarray:
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of tap numbers (floats).") from None
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; entry {int(np.flatnonzero(~np.isfinite(arr))[0])}"
                         " is not.")
    if np.any(arr <= 0):
        bad = arr[arr <= 0][0]
        raise ValueError(f"{name} must be positive tap numbers (t > 0), got {bad!r}.")
    return arr


def compaction_law(law: str, t: ArrayLike, **params: float) -> np.ndarray:
    """Evaluate a compaction law ρ(t).

    Parameters
    ----------
    law : {"inverse_log", "stretched_exp", "mittag_leffler"}
        The law (module docstring).
    t : array_like, shape (N,)
        Tap numbers, t > 0.
    **params : float
        The law's parameters by name (``LAWS[law].params``): ``rho_inf``,
        ``delta_rho`` (packing fractions), ``tau`` (taps), and ``B``,
        ``beta`` or ``alpha`` (dimensionless).

    Returns
    -------
    ndarray, shape (N,)
        ρ(t), packing fraction.
    """
    lw = _law(law)
    missing = [p for p in lw.params if p not in params]
    extra = [p for p in params if p not in lw.params]
    if missing or extra:
        raise ValueError(
            f"{law} takes parameters {lw.params}; missing {missing}, unexpected {extra}."
        )
    tt = _check_t(np.atleast_1d(np.asarray(t, dtype=float)))
    return lw.model(tt, *(float(params[p]) for p in lw.params))


# ---------------------------------------------------------------------------
# Fit result
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FitResult:
    """A fitted compaction law.

    Attributes
    ----------
    law : str
        Name of the law.
    params : dict[str, float]
        Best-fit parameters (``rho_inf``, ``delta_rho`` in packing fraction,
        ``tau`` in taps, ``B``/``beta``/``alpha`` dimensionless).
    stderr : dict[str, float]
        Standard errors, same units (inf when the covariance is singular).
    covariance : ndarray, shape (4, 4)
        Covariance of the parameters, in the order of ``params``.
    n : int
        Number of data points.
    k : int
        Number of fitted parameters entering the information criteria (the law's
        four, plus the noise variance when ``sigma`` was not given).
    rss : float
        Residual sum of squares Σ (ρ_i − ρ(t_i))², packing fraction².
    chi2 : float
        Σ ((ρ_i − ρ(t_i))/σ_i)² when ``sigma`` was given, else NaN.
    loglik, aic, aicc, bic : float
        Gaussian log-likelihood and information criteria (module docstring).
    sigma_given : bool
        Whether absolute uncertainties ``sigma`` were used.
    """

    law: str
    params: dict[str, float]
    stderr: dict[str, float]
    covariance: np.ndarray = field(repr=False)
    n: int
    k: int
    rss: float
    chi2: float
    loglik: float
    aic: float
    aicc: float
    bic: float
    sigma_given: bool

    def predict(self, t: ArrayLike) -> np.ndarray:
        """ρ(t) of the fitted law at tap numbers ``t`` (> 0), shape (N,)."""
        return compaction_law(self.law, t, **self.params)

    def as_dict(self) -> dict:
        """Flat dict: law, n, k, rss, criteria and ``<param>``/``<param>_err``."""
        out = {
            "law": self.law, "n": self.n, "k": self.k, "rss": self.rss, "chi2": self.chi2,
            "loglik": self.loglik, "aic": self.aic, "aicc": self.aicc, "bic": self.bic,
        }
        for p, v in self.params.items():
            out[p] = v
            out[f"{p}_err"] = self.stderr[p]
        return out


# ---------------------------------------------------------------------------
# Fitting
# ---------------------------------------------------------------------------


def _validate(t, rho, sigma, n_params: int):
    tt = _check_t(t)
    try:
        rr = np.asarray(rho, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("rho must be an array of packing fractions (floats).") from None
    if rr.shape != tt.shape:
        raise ValueError(f"t and rho must have the same length, got {tt.shape} and {rr.shape}.")
    if not np.all(np.isfinite(rr)):
        raise ValueError(
            f"rho must be finite; entry {int(np.flatnonzero(~np.isfinite(rr))[0])} is not."
        )
    need = n_params + cfg.FIT_MIN_EXTRA_POINTS
    if tt.size < need:
        raise ValueError(
            f"a {n_params}-parameter law needs at least {need} points, got {tt.size}."
        )
    if np.unique(tt).size < n_params:
        raise ValueError(
            f"t has only {np.unique(tt).size} distinct values; at least {n_params} are needed."
        )
    sg = None
    if sigma is not None:
        sg = np.broadcast_to(np.asarray(sigma, dtype=float), tt.shape).astype(float)
        if not np.all(np.isfinite(sg) & (sg > 0)):
            raise ValueError("sigma must be positive and finite (one value or one per point).")
    return tt, rr, sg


def _internal_model(law: str):
    """Model in internal parameters and the map internal -> public."""
    if law == "inverse_log":

        def f(t, rho_inf, delta_rho, log_b, log_tau):
            return _inverse_log(t, rho_inf, delta_rho, math.exp(log_b), math.exp(log_tau))

        def to_public(p):
            return np.array([p[0], p[1], math.exp(p[2]), math.exp(p[3])])

        def jac(p):  # d public / d internal
            return np.diag([1.0, 1.0, math.exp(p[2]), math.exp(p[3])])

    else:
        base = _stretched_exp if law == "stretched_exp" else _mittag_leffler_law

        def f(t, rho_inf, delta_rho, log_tau, shape):
            return base(t, rho_inf, delta_rho, math.exp(log_tau), shape)

        def to_public(p):
            return np.array([p[0], p[1], math.exp(p[2]), p[3]])

        def jac(p):
            return np.diag([1.0, 1.0, math.exp(p[2]), 1.0])

    return f, to_public, jac


def _shape_function(law: str, t: np.ndarray, a: float, b: float) -> np.ndarray:
    """f(t) with ρ = ρ_∞ − Δρ f(t), for the grid of nonlinear parameters (a, b)."""
    if law == "inverse_log":  # a = ln B, b = ln τ
        return 1.0 / (1.0 + math.exp(a) * np.log1p(t / math.exp(b)))
    if law == "stretched_exp":  # a = ln τ, b = β
        return np.exp(-((t / math.exp(a)) ** b))
    return mittag_leffler(b, -((t / math.exp(a)) ** b))


def _starts(law: str, t, rho, w, bounds) -> list[np.ndarray]:
    """Best grid points (ρ_∞, Δρ solved linearly), as internal parameter vectors."""
    lt = np.log(t)
    taus = np.quantile(lt, cfg.FIT_TAU_START_QUANTILES)
    taus = np.unique(np.concatenate([taus, [lt.min() - 1.0, lt.max() + 1.0]]))
    if law == "inverse_log":
        grid = [(lb, ltau) for lb in np.log(cfg.FIT_INVLOG_B_STARTS) for ltau in taus]
    else:
        grid = [(ltau, s) for ltau in taus for s in cfg.FIT_SHAPE_STARTS]
    scored = []
    for a, b in grid:
        f = _shape_function(law, t, a, b)
        design = np.column_stack([np.ones_like(f), -f]) * w[:, None]
        coef, *_ = np.linalg.lstsq(design, rho * w, rcond=None)
        resid = rho * w - design @ coef
        p = np.array([coef[0], coef[1], a, b])
        p = np.clip(p, bounds[0], bounds[1])
        scored.append((float(resid @ resid), p))
    scored.sort(key=lambda s: s[0])
    return [p for _, p in scored[: cfg.FIT_N_REFINED_STARTS]]


def _bounds(law: str, t, rho):
    span = float(np.ptp(rho)) or max(abs(float(np.mean(rho))), 1.0) * 1e-3
    lo_r, hi_r = float(rho.min()) - cfg.FIT_RHO_SPAN_FACTOR * span, float(
        rho.max()
    ) + cfg.FIT_RHO_SPAN_FACTOR * span
    dmax = cfg.FIT_RHO_SPAN_FACTOR * span * 5
    lt_lo = math.log(float(t.min())) - cfg.FIT_TAU_LOG_MARGIN
    lt_hi = math.log(float(t.max())) + cfg.FIT_TAU_LOG_MARGIN
    if law == "inverse_log":
        lb = math.log(cfg.FIT_INVLOG_B_RANGE[0]), math.log(cfg.FIT_INVLOG_B_RANGE[1])
        return (np.array([lo_r, -dmax, lb[0], lt_lo]), np.array([hi_r, dmax, lb[1], lt_hi]))
    smin, smax = (cfg.FIT_BETA_MIN, cfg.FIT_BETA_MAX) if law == "stretched_exp" else (
        cfg.FIT_ALPHA_MIN, 1.0)
    return (np.array([lo_r, -dmax, lt_lo, smin]), np.array([hi_r, dmax, lt_hi, smax]))


def fit_compaction(
    t: ArrayLike,
    rho: ArrayLike,
    law: str,
    sigma: ArrayLike | float | None = None,
) -> FitResult:
    """Fit one compaction law to ρ(t).

    Parameters
    ----------
    t : array_like, shape (N,)
        Tap numbers, t > 0 (dimensionless). Any order; repeated t allowed.
    rho : array_like, shape (N,)
        Packing fraction at each t (dimensionless), finite.
    law : {"inverse_log", "stretched_exp", "mittag_leffler"}
        The law (module docstring).
    sigma : float or array_like, shape (N,), optional
        Absolute standard deviations of ρ (e.g. the spread over an ensemble of
        runs divided by √runs). Without it the noise is assumed homoscedastic
        and its variance is estimated from the residuals.

    Returns
    -------
    FitResult
        Parameters with standard errors, covariance, RSS, log-likelihood,
        AIC/AICc/BIC, and ``predict(t)``.

    Raises
    ------
    ValueError
        On t ≤ 0, non-finite values, mismatched lengths, fewer than 6 points
        (4 parameters + 2), an unknown law or bad ``sigma``.
    RuntimeError
        If the least-squares fit fails from every starting point.
    """
    lw = _law(law)
    k_law = len(lw.params)
    tt, rr, sg = _validate(t, rho, sigma, k_law)
    w = np.ones_like(rr) if sg is None else 1.0 / sg
    f, to_public, jac = _internal_model(law)
    bounds = _bounds(law, tt, rr)
    best = None
    last_error = "no starting point"
    for p0 in _starts(law, tt, rr, w, bounds):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optimize.OptimizeWarning)
                popt, pcov = optimize.curve_fit(
                    f, tt, rr, p0=p0, sigma=sg, absolute_sigma=sg is not None,
                    bounds=bounds, method="trf", x_scale="jac", max_nfev=cfg.FIT_MAX_NFEV,
                )
        except (RuntimeError, ValueError) as exc:
            last_error = str(exc)
            continue
        resid = (rr - f(tt, *popt)) * w
        score = float(resid @ resid)
        if best is None or score < best[0]:
            best = (score, popt, pcov)
    if best is None:
        raise RuntimeError(f"the {law} fit failed from every starting point: {last_error}")
    _, popt, pcov = best
    pub = to_public(popt)
    jm = jac(popt)
    cov = jm @ pcov @ jm.T
    with np.errstate(invalid="ignore"):
        err = np.sqrt(np.where(np.diag(cov) >= 0, np.diag(cov), np.nan))
    resid = rr - f(tt, *popt)
    rss = float(resid @ resid)
    n = tt.size
    if sg is None:
        floor = cfg.FIT_RSS_FLOOR_REL * n * float(np.mean(np.abs(rr))) ** 2
        rss_eff = max(rss, floor)
        k = k_law + 1
        loglik = -0.5 * n * (math.log(2 * math.pi * rss_eff / n) + 1.0)
        chi2 = math.nan
    else:
        chi2 = float(np.sum((resid / sg) ** 2))
        k = k_law
        loglik = -0.5 * chi2 - float(np.sum(np.log(sg))) - 0.5 * n * math.log(2 * math.pi)
    aic = 2 * k - 2 * loglik
    bic = k * math.log(n) - 2 * loglik
    aicc = aic + 2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else math.inf
    return FitResult(
        law=law,
        params={p: float(v) for p, v in zip(lw.params, pub, strict=True)},
        stderr={p: float(e) for p, e in zip(lw.params, err, strict=True)},
        covariance=cov,
        n=n, k=k, rss=rss, chi2=chi2, loglik=loglik, aic=aic, aicc=aicc, bic=bic,
        sigma_given=sg is not None,
    )


def fit_all(
    t: ArrayLike,
    rho: ArrayLike,
    sigma: ArrayLike | float | None = None,
    laws: Sequence[str] | None = None,
) -> pd.DataFrame:
    """Fit every compaction law and compare them by AIC.

    Parameters
    ----------
    t, rho, sigma
        As in :func:`fit_compaction`.
    laws : sequence of str, optional
        Laws to fit (default: all of ``LAWS``).

    Returns
    -------
    pandas.DataFrame
        One row per law, index ``law``, sorted by AIC (best first). Columns:
        ``n, k, rss, chi2, loglik, aic, aicc, bic, delta_aic`` (AIC − min AIC),
        ``akaike_weight`` (exp(−Δ/2) normalised), the parameters and their
        standard errors (``<param>``, ``<param>_err``; NaN where a law does not
        have the parameter), ``success``, ``message`` and ``fit`` (the
        :class:`FitResult`, or None when the fit failed).
    """
    names = list(LAWS) if laws is None else [_law(n).name for n in laws]
    if not names:
        raise ValueError("laws must name at least one law.")
    # validate once, with the message of the first law
    _validate(t, rho, sigma, len(LAWS[names[0]].params))
    rows = []
    for name in names:
        try:
            res = fit_compaction(t, rho, name, sigma=sigma)
        except RuntimeError as exc:
            rows.append({"law": name, "success": False, "message": str(exc), "fit": None,
                         "aic": math.inf})
            continue
        row = res.as_dict()
        row.update(success=True, message="", fit=res)
        rows.append(row)
    df = pd.DataFrame(rows).set_index("law")
    finite = np.isfinite(df["aic"].to_numpy(dtype=float))
    best = float(df["aic"][finite].min()) if finite.any() else math.nan
    df["delta_aic"] = df["aic"] - best
    weight = np.exp(-0.5 * df["delta_aic"].to_numpy(dtype=float))
    weight[~finite] = 0.0
    df["akaike_weight"] = weight / weight.sum() if weight.sum() > 0 else np.nan
    lead = ["n", "k", "rss", "chi2", "loglik", "aic", "aicc", "bic", "delta_aic", "akaike_weight"]
    params = []
    for name in LAWS:
        for p in LAWS[name].params:
            if p not in params:
                params += [p]
    pcols = [c for p in params for c in (p, f"{p}_err") if c in df.columns]
    cols = [c for c in lead if c in df.columns] + pcols + ["success", "message", "fit"]
    return df[cols].sort_values("aic")
