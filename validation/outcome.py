"""Result records of the validation cases: one :class:`Check` per compared
quantity, one :class:`CaseResult` per case."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

__all__ = ["CaseResult", "Check"]


def _fmt(x: float) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if x == 0:
        return "0"
    ax = abs(x)
    if ax >= 1e4 or ax < 1e-3:
        return f"{x:.4g}"
    return f"{x:.5g}"


@dataclass
class Check:
    """One measured quantity against its expected value.

    Attributes
    ----------
    case : str
        Case and sub-case label, e.g. ``"eos φ=0.3"``.
    quantity : str
        What is compared, e.g. ``"Z"``.
    measured, err : float
        Measured value and its standard error (0 for exact/deterministic).
    expected : float
        Reference value (``nan`` for report-only rows).
    tolerance : str
        The acceptance rule in words, e.g. ``"3σ + 0.05 %"``.
    passed : bool or None
        Verdict; ``None`` for information-only rows.
    deviation : str
        Deviation in σ and/or % (filled by the constructor helpers).
    note : str
        Anything the reader needs to interpret the row.
    """

    case: str
    quantity: str
    measured: float
    err: float
    expected: float
    tolerance: str
    passed: bool | None
    deviation: str = ""
    note: str = ""

    @classmethod
    def statistical(cls, case, quantity, measured, err, expected, n_sigma, abs_allow=0.0,
                    allow_text="", note=""):
        """Pass when |measured − expected| <= n_sigma·err + abs_allow."""
        diff = measured - expected
        sig = diff / err if err > 0 else math.inf * (1 if diff else 0)
        pct = 100.0 * diff / expected if expected else math.nan
        tol = f"{n_sigma:g}σ" + (f" + {allow_text}" if allow_text else "")
        passed = bool(abs(diff) <= n_sigma * err + abs_allow)
        dev = f"{sig:+.2f}σ, {pct:+.3g} %" if math.isfinite(sig) else f"{pct:+.3g} %"
        return cls(case, quantity, float(measured), float(err), float(expected), tol, passed,
                   dev, note)

    @classmethod
    def relative(cls, case, quantity, measured, expected, rtol, err=0.0, note=""):
        """Pass when |measured/expected − 1| <= rtol."""
        rel = measured / expected - 1.0 if expected else math.nan
        passed = bool(abs(rel) <= rtol) if math.isfinite(rel) else False
        # four significant figures, so that e.g. −10.04 % next to a ±10 % FAIL
        # does not read as "−10 %"
        dev = f"{100 * rel:+.4g} %" if abs(rel) >= 1e-6 else f"{rel:+.2e} (rel)"
        if err > 0 and math.isfinite(rel):
            dev += f" ({(measured - expected) / err:+.1f}σ)"
        return cls(case, quantity, float(measured), float(err), float(expected),
                   f"±{_pct(rtol)}", passed, dev, note)

    def reported(self, why: str) -> Check:
        """This comparison as a report-only row, its deviation and its would-be
        verdict kept in the tolerance column (``why``: why it is not judged)."""
        was = "PASS" if self.passed else "FAIL"
        return Check(self.case, self.quantity, self.measured, self.err, self.expected,
                     f"{self.tolerance} (would {was}; not judged: {why})", None,
                     self.deviation, self.note)

    @classmethod
    def equal(cls, case, quantity, measured, expected, note=""):
        """Pass when measured == expected exactly (integers, counts)."""
        passed = bool(measured == expected)
        dev = "0" if passed else f"{measured - expected:+g}"
        return cls(case, quantity, float(measured), 0.0, float(expected), "exact", passed, dev,
                   note)

    @classmethod
    def bound(cls, case, quantity, measured, limit, *, upper=True, note="", expected=None,
              tolerance=None):
        """Pass when measured <= limit (``upper``) or >= limit."""
        passed = bool(measured <= limit) if upper else bool(measured >= limit)
        tol = tolerance or (f"≤ {_fmt(limit)}" if upper else f"≥ {_fmt(limit)}")
        exp = float(limit) if expected is None else float(expected)
        return cls(case, quantity, float(measured), 0.0, exp, tol, passed, "", note)

    @classmethod
    def info(cls, case, quantity, measured, err=0.0, expected=math.nan, note=""):
        """Report-only row (no verdict)."""
        return cls(case, quantity, float(measured), float(err), float(expected), "report only",
                   None, "", note)

    @property
    def verdict(self) -> str:
        return "info" if self.passed is None else ("PASS" if self.passed else "FAIL")

    def line(self) -> str:
        """``case: measured ± err vs expected (deviation)`` as printed by the scripts."""
        m = _fmt(self.measured) + (f" ± {_fmt(self.err)}" if self.err else "")
        e = _fmt(self.expected)
        dev = f" ({self.deviation})" if self.deviation else ""
        return (f"{self.case}: {self.quantity} = {m} vs {e}{dev} "
                f"[{self.tolerance}] {self.verdict}")

    def row(self) -> list[str]:
        m = _fmt(self.measured) + (f" ± {_fmt(self.err)}" if self.err else "")
        return [self.case, self.quantity, m, _fmt(self.expected), self.deviation or "—",
                self.tolerance, self.verdict]


def _pct(r: float) -> str:
    return f"{100 * r:.3g} %" if r >= 1e-4 else f"{r:.0e} (rel)"


@dataclass
class CaseResult:
    """All checks of one case, its figure and its cost.

    Attributes
    ----------
    name : str
        Case module name (``"eos"``...).
    title : str
        Human title.
    checks : list of Check
    figures : list of str
        PNG paths written by the case.
    seconds : float
        Wall-clock seconds of the case.
    summary : str
        Markdown paragraph for the report (method, references, findings).
    data : dict
        Raw numbers (JSON-serialisable) for re-plotting.
    """

    name: str
    title: str
    checks: list = field(default_factory=list)
    figures: list = field(default_factory=list)
    seconds: float = 0.0
    summary: str = ""
    data: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.passed is not False for c in self.checks)

    @property
    def failures(self) -> list:
        return [c for c in self.checks if c.passed is False]

    def print(self) -> None:
        for c in self.checks:
            print(c.line(), flush=True)
        print(f"[{self.name}] {len(self.failures)} failure(s), {self.seconds:.1f} s", flush=True)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["passed"] = self.passed
        return d
