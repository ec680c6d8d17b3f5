"""Validation of scalar arguments shared by the public functions of every package
(one clear sentence naming the bad value, ``ValueError``)."""

from __future__ import annotations

import math


def as_real(name: str, value, *, positive: bool = False, nonneg: bool = False) -> float:
    """``value`` as a finite float, or ValueError naming ``name``.

    Parameters
    ----------
    name : str
        Argument name used in the message.
    value : real number
        A bool is rejected (it would silently mean 0 or 1).
    positive, nonneg : bool
        Also require > 0, or >= 0.

    Returns
    -------
    float
    """
    if isinstance(value, bool):
        raise ValueError(f"{name}={value!r} must be a real number, not a bool.")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} must be a real number.") from None
    if not math.isfinite(out):
        raise ValueError(f"{name}={value!r} must be finite.")
    if positive and out <= 0:
        raise ValueError(f"{name}={value!r} must be > 0.")
    if nonneg and out < 0:
        raise ValueError(f"{name}={value!r} must be >= 0.")
    return out
