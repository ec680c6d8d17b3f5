"""Shared pieces of the `compare.stats` modules (private).

The ``as_dict()`` mixin of the result records, and the validation of the
inputs: ζ samples (1-D, NaN = excluded cell dropped, ±inf rejected), lists of
configurations (one ζ array per packing), positive counts and confidence
levels. Each validator raises ``ValueError`` naming the argument.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np


class _AsDict:
    """``as_dict()`` for the result dataclasses: plain Python scalars/lists.

    Fields declared with ``metadata={"in_dict": False}`` (large arrays such as
    bootstrap replicates) are left out.
    """

    def as_dict(self) -> dict:
        out = {}
        for f in fields(self):  # type: ignore[arg-type]
            if not f.metadata.get("in_dict", True):
                continue
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v = v.tolist()
            elif isinstance(v, np.generic):
                v = v.item()
            out[f.name] = v
        return out


# ---------------------------------------------------------------------------
# Input validation
# ---------------------------------------------------------------------------


def _finite_1d_allow_empty(values, name: str) -> np.ndarray:
    """1-D float array with NaNs (excluded cells) dropped; may be empty."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of ζ values (floats).") from None
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}.")
    if np.any(np.isinf(arr)):
        raise ValueError(f"{name} contains infinite values; mark excluded cells with NaN.")
    return arr[~np.isnan(arr)]


def _finite_1d(values, name: str) -> np.ndarray:
    """As ``_finite_1d_allow_empty`` but at least one finite value is required."""
    arr = _finite_1d_allow_empty(values, name)
    if arr.size == 0:
        raise ValueError(f"{name} has no finite ζ values (empty or all NaN).")
    return arr


def _is_config_list(sample) -> bool:
    """True for a non-empty list or tuple of arrays (one per configuration)."""
    return isinstance(sample, (list, tuple)) and len(sample) > 0 and all(
        np.ndim(c) >= 1 for c in sample
    )


def _pooled(sample, name: str) -> np.ndarray:
    """Accept one 1-D array, or a list of 1-D arrays (configurations) to pool."""
    if _is_config_list(sample):
        parts = [_finite_1d_allow_empty(c, f"{name}[{i}]") for i, c in enumerate(sample)]
        return _finite_1d(np.concatenate(parts), name)
    return _finite_1d(sample, name)


def _configs(configs, name: str, min_configs: int = 2) -> list[np.ndarray]:
    """A list of ≥ min_configs configurations, each with ≥ 1 finite ζ."""
    if isinstance(configs, np.ndarray) and configs.ndim == 1:
        raise ValueError(
            f"{name} must be a sequence of configurations (one array of ζ per packing), "
            "got a single 1-D array."
        )
    try:
        items = list(configs)
    except TypeError:
        raise ValueError(
            f"{name} must be a sequence of configurations (one array of ζ per packing)."
        ) from None
    if len(items) < min_configs:
        raise ValueError(
            f"{name} has {len(items)} configuration(s); at least {min_configs} are needed "
            "for a test whose unit is the configuration."
        )
    out = []
    for i, c in enumerate(items):
        arr = _finite_1d_allow_empty(c, f"{name}[{i}]")
        if arr.size == 0:
            raise ValueError(f"{name}[{i}] has no finite ζ values (empty or all NaN).")
        out.append(arr)
    return out


def _positive_int(value, name: str) -> int:
    """``value`` as an int >= 1 (bools and floats rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}.")
    return int(value)


def _level(level) -> float:
    """Two-sided confidence level as a float in (0, 1)."""
    try:
        lv = float(level)
    except (TypeError, ValueError):
        raise ValueError(f"level must be a number in (0, 1), got {level!r}.") from None
    if not 0.0 < lv < 1.0:
        raise ValueError(f"level must be in (0, 1), e.g. 0.95, got {level!r}.")
    return lv
