"""Tapping schedules: the expansion factor ξ of every tap (spec §4, paper §3.1).

A schedule is a list of segments ``(taps, xi)``: ``taps`` consecutive taps at
expansion factor ``xi`` (a fraction, 0.03 for 3 %). A constant-ξ compaction
run is one segment; the memory-effect protocol of paper Fig. 4 is two, e.g.
``Schedule.parse("30@0.03,70@0.005")`` and its reverse ``"30@0.005,70@0.03"``.

Taps are numbered from 1; tap 0 is the settled initial state (no expansion).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Schedule", "validate_xi"]

# Largest accepted expansion factor (ours): ξ is a fraction of the height, and
# ξ >= 1 (100 %) is almost always a percent typed as a fraction (``--xi 3``).
XI_MAX = 1.0


def validate_xi(xi: float, name: str = "xi") -> float:
    """Return ``xi`` as a float after checking it is a fraction in (0, 1).

    Parameters
    ----------
    xi : float
        Expansion factor, dimensionless fraction (0.03 for 3 %).
    name : str
        Name used in the error message.

    Raises
    ------
    ValueError
        If ``xi`` is not a finite number in (0, 1).
    """
    try:
        value = float(xi)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {xi!r}.") from None
    if not (math.isfinite(value) and 0.0 < value < XI_MAX):
        raise ValueError(
            f"{name} must be a fraction in (0, 1), e.g. 0.03 for 3 %, got {xi!r}."
        )
    return value


@dataclass(frozen=True)
class Schedule:
    """Expansion factor per tap, as consecutive ``(taps, xi)`` segments.

    Parameters
    ----------
    segments : sequence of (int, float)
        ``(taps, xi)`` pairs: ``taps`` >= 1 taps at expansion factor ``xi``
        (dimensionless fraction in (0, 1)).

    Examples
    --------
    >>> s = Schedule.parse("2@0.03,1@0.005")
    >>> len(s), s.xi_at(1), s.xi_at(3)
    (3, 0.03, 0.005)
    >>> s.xis().tolist()
    [0.03, 0.03, 0.005]
    """

    segments: tuple[tuple[int, float], ...]

    def __init__(self, segments: Sequence[tuple[int, float]]):
        segs = []
        if isinstance(segments, (str, bytes)) or len(segments) == 0:
            raise ValueError(
                f"a schedule needs at least one (taps, xi) segment, got {segments!r}."
            )
        for k, seg in enumerate(segments):
            try:
                taps, xi = seg
            except (TypeError, ValueError):
                raise ValueError(
                    f"schedule segment {k} must be a (taps, xi) pair, got {seg!r}."
                ) from None
            if isinstance(taps, (bool, np.bool_)) or not float(taps).is_integer() or taps < 1:
                raise ValueError(
                    f"schedule segment {k}: the number of taps must be a positive "
                    f"integer, got {taps!r}."
                )
            segs.append((int(taps), validate_xi(xi, f"schedule segment {k}: xi")))
        object.__setattr__(self, "segments", tuple(segs))

    @classmethod
    def constant(cls, taps: int, xi: float) -> Schedule:
        """``taps`` taps at constant expansion factor ``xi`` (fraction)."""
        return cls([(taps, xi)])

    @classmethod
    def parse(cls, text: str) -> Schedule:
        """Parse ``"TAPS@XI,TAPS@XI,..."``, e.g. ``"30@0.03,70@0.005"``.

        Raises
        ------
        ValueError
            On anything that is not comma-separated ``TAPS@XI`` items with a
            positive integer TAPS and a fraction XI in (0, 1).
        """
        if not isinstance(text, str) or not text.strip():
            raise ValueError(
                f"schedule must look like '30@0.03,70@0.005' (TAPS@XI items), got {text!r}."
            )
        segs = []
        for item in text.split(","):
            parts = item.strip().split("@")
            if len(parts) != 2:
                raise ValueError(
                    f"schedule item {item.strip()!r} must be TAPS@XI, e.g. 30@0.03."
                )
            taps_s, xi_s = (p.strip() for p in parts)
            try:
                taps = int(taps_s)
            except ValueError:
                raise ValueError(
                    f"schedule item {item.strip()!r}: TAPS must be a positive integer."
                ) from None
            try:
                xi = float(xi_s)
            except ValueError:
                raise ValueError(
                    f"schedule item {item.strip()!r}: XI must be a number, e.g. 0.03 for 3 %."
                ) from None
            segs.append((taps, xi))
        return cls(segs)

    def __len__(self) -> int:
        """Total number of taps."""
        return sum(t for t, _ in self.segments)

    def __iter__(self) -> Iterator[float]:
        """ξ of taps 1, 2, ..., len(self)."""
        for taps, xi in self.segments:
            for _ in range(taps):
                yield xi

    def xis(self) -> np.ndarray:
        """ξ of every tap, shape (len(self),), dimensionless."""
        return np.array(list(self), dtype=float)

    def xi_at(self, tap: int) -> float:
        """ξ of tap number ``tap`` (1-based, 1 <= tap <= len(self))."""
        if not 1 <= tap <= len(self):
            raise ValueError(f"tap must be in 1..{len(self)}, got {tap!r}.")
        end = 0
        for taps, xi in self.segments:
            end += taps
            if tap <= end:
                return xi
        raise AssertionError("unreachable")  # pragma: no cover

    def __str__(self) -> str:
        return ",".join(f"{t}@{xi!r}" for t, xi in self.segments)

    def to_list(self) -> list[list]:
        """JSON-friendly ``[[taps, xi], ...]``."""
        return [[t, xi] for t, xi in self.segments]
