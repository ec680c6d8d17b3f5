"""Material parameters of the Walton collision model (spec §2, §3; paper App. A).

A :class:`Material` holds the normal restitution law ε(v) of Eq. (A4), the
Coulomb friction coefficient μ and the roughness coefficient β0 of Eq. (A3),
and the moment-of-inertia factor q (I = q m (d/2)²).  ``v0=None`` selects a
constant restitution ε = ε0 (used by the validation runs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from compare.jit import njit
from granular import config

__all__ = [
    "MATERIAL_A",
    "MATERIAL_B",
    "MATERIAL_FIELDS",
    "PRESETS",
    "Material",
    "material_from_params",
    "material_params",
    "preset_name",
]


@njit(cache=True, inline="always", error_model="numpy")
def _restitution(v, eps0, v0):
    """ε(v) of Eq. (A4); ``v0 <= 0`` encodes constant restitution ε0.

    ε = 1 − (1 − ε0)(v/v0)^(1/5) for v ≤ v0 and ε0 (v/v0)^(−1/4) above (paper
    Eq. A4, spec §3); the two exponents are part of the law, not parameters.
    """
    if v0 <= 0.0:
        return eps0
    if v <= v0:
        return 1.0 - (1.0 - eps0) * (v / v0) ** 0.2
    return eps0 * (v / v0) ** -0.25


@dataclass(frozen=True)
class Material:
    """Collision parameters of one material (same for disk-disk and disk-wall).

    Parameters
    ----------
    eps0 : float
        Normal restitution ε0 at the critical impact speed v0 (dimensionless),
        in (0, 1].  With ``v0=None`` the restitution is ε0 at every speed.
    mu : float
        Coulomb friction coefficient μ ≥ 0 (dimensionless); 0 = smooth disks.
    beta0 : float, default 0.5
        Roughness coefficient β0 in [-1, 1] (dimensionless, paper Eq. A3).
    v0 : float or None, default 0.02
        Critical impact speed of Eq. (A4) in units of √(gL), > 0; ``None`` means
        constant ε = ε0.
    q : float, default 0.5
        Moment-of-inertia factor, I = q m (d/2)², > 0 (1/2 = uniform disk).

    Raises
    ------
    ValueError
        If a value is outside its range or not finite.
    """

    eps0: float
    mu: float
    beta0: float = config.BETA0
    v0: float | None = config.V0
    q: float = config.Q_INERTIA

    def __post_init__(self) -> None:
        for name in ("eps0", "mu", "beta0", "q"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"Material {name}={value!r} must be a real number.")
            if not math.isfinite(value):
                raise ValueError(f"Material {name}={value!r} must be finite.")
            object.__setattr__(self, name, float(value))
        if not 0.0 < self.eps0 <= 1.0:
            raise ValueError(f"Material eps0={self.eps0!r} must lie in (0, 1].")
        if self.mu < 0.0:
            raise ValueError(f"Material mu={self.mu!r} must be >= 0.")
        if not -1.0 <= self.beta0 <= 1.0:
            raise ValueError(f"Material beta0={self.beta0!r} must lie in [-1, 1].")
        if self.q <= 0.0:
            raise ValueError(f"Material q={self.q!r} must be > 0.")
        if self.v0 is not None:
            if isinstance(self.v0, bool) or not isinstance(self.v0, (int, float)):
                raise ValueError(f"Material v0={self.v0!r} must be a positive number or None.")
            if not (math.isfinite(self.v0) and self.v0 > 0.0):
                raise ValueError(f"Material v0={self.v0!r} must be > 0 and finite, or None.")
            object.__setattr__(self, "v0", float(self.v0))

    @property
    def v0_kernel(self) -> float:
        """v0 as passed to the kernels: ``-1.0`` encodes constant restitution."""
        return -1.0 if self.v0 is None else float(self.v0)

    def restitution(self, v: float) -> float:
        """Normal restitution ε(v) of Eq. (A4) at normal impact speed ``v`` ≥ 0.

        Parameters
        ----------
        v : float
            Normal impact speed |g_n| in units of √(gL).

        Returns
        -------
        float
            ε(v) in (0, 1].
        """
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"impact speed v={v!r} must be finite and >= 0.")
        return float(_restitution(float(v), self.eps0, self.v0_kernel))

    def as_dict(self) -> dict:
        """Parameters as a plain dict (for logs and output metadata)."""
        return {"eps0": self.eps0, "mu": self.mu, "beta0": self.beta0, "v0": self.v0,
                "q": self.q}


#: Material A, ceramic-like: ε0 = 0.6, μ = 0.4 (spec §2, paper §2).
MATERIAL_A = Material(eps0=config.MATERIAL_A_EPS0, mu=config.MATERIAL_A_MU)
#: Material B, stainless-steel-like: ε0 = 0.9, μ = 0.2 (spec §2, paper §2).
MATERIAL_B = Material(eps0=config.MATERIAL_B_EPS0, mu=config.MATERIAL_B_MU)

#: The presets by name (spec §2).
PRESETS = {"A": MATERIAL_A, "B": MATERIAL_B}
#: Fields of a material, in the order of :class:`Material` and of the GSD log.
MATERIAL_FIELDS = ("eps0", "mu", "beta0", "v0", "q")


def _as_float(v):
    return None if v is None else float(v)


def preset_name(values: Mapping) -> str | None:
    """``"A"`` or ``"B"`` when ``values`` (the :data:`MATERIAL_FIELDS`) are a preset's, else None.

    The one rule that names a material: every field must equal the preset's.
    """
    for key, preset in PRESETS.items():
        if all(_as_float(values[k]) == _as_float(getattr(preset, k)) for k in MATERIAL_FIELDS):
            return key
    return None


def material_params(material) -> dict:
    """Material as a JSON-friendly dict ``{name, eps0, mu, beta0, v0, q}``.

    Parameters
    ----------
    material : Material, "A", "B" or mapping
        An engine material, a preset name (spec §2), or a mapping with the
        fields of :class:`Material` (``name`` optional).

    Returns
    -------
    dict
        ``name`` is ``"A"``/``"B"`` when the values are those of a preset
        (:func:`preset_name`), else the given name or ``"custom"``.
    """
    name = None
    if isinstance(material, str):
        key = material.strip().upper()
        if key not in PRESETS:
            raise ValueError(f"material must be 'A' or 'B' (spec §2), got {material!r}.")
        name, material = key, PRESETS[key]
    if isinstance(material, Mapping):
        missing = [k for k in MATERIAL_FIELDS if k not in material]
        if missing:
            raise ValueError(f"material mapping lacks {missing}; expected {MATERIAL_FIELDS}.")
        vals = {k: material[k] for k in MATERIAL_FIELDS}
        name = material.get("name", name)
    else:
        try:
            vals = {k: getattr(material, k) for k in MATERIAL_FIELDS}
        except AttributeError:
            raise ValueError(
                f"material must be a granular.Material, 'A', 'B' or a mapping, got {material!r}."
            ) from None
    vals = {k: _as_float(v) for k, v in vals.items()}
    Material(**vals)  # validates (raises ValueError on bad values)
    if name is None:
        name = preset_name(vals)
    return {"name": name or "custom", **vals}


def material_from_params(params: Mapping) -> Material:
    """The :class:`Material` of a :func:`material_params` dict."""
    return Material(**{k: params[k] for k in MATERIAL_FIELDS})
