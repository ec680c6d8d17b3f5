"""The tapping protocol: initial state, taps, density of each static packing.

This module turns the event-driven engine (:class:`granular.System`) into the
compaction experiment of the paper (Živković et al. 2011, §2) and SPEC §2, §4,
§5:

1. **Initial state** (SPEC §2): ``N`` disks at random non-overlapping
   positions (random sequential addition) in a strip above the rough bed, zero
   velocities, settled under gravity. This settled packing is *tap 0*.
2. **Tap** (SPEC §4): every mobile disk is raised to ``y' = (1 + ξ) y``
   (heights from the floor ``y = 0``), gets random velocities ``vx, vy`` uniform
   in ``[-2 v_T, 2 v_T]`` and ``ω`` uniform in ``[-2 ω_T, 2 ω_T]`` with
   ``v_T = √(2⟨ΔE_p⟩/m)``, ``ω_T = √(2⟨ΔE_p⟩/I)``, ``⟨ΔE_p⟩ = m g ξ ⟨y⟩``,
   ``I = q m (d/2)²``; the mean velocity is subtracted (zero total momentum);
   then the engine settles the packing until every disk is at rest.
3. **Density** (SPEC §5): ``ρ`` is the exact area fraction
   (:func:`compare.packing.packing_fraction`, the implementation shared with
   the experiment) in ``R = [0, L) × [3 d, h_s − 3 d]``, ``h_s`` the mean over
   columns of width ``2 d`` of the highest disk top.

Runs (:func:`run`, :func:`match_density`, :func:`execute`): a *compaction
run* taps through a :class:`~granular.schedule.Schedule`; a *density match*
taps at constant ξ until ``|ρ − target| <= tolerance`` and restarts from a
fresh initial state when a tap jumps over the window **(ours)**. Each tap
builds a new :class:`granular.System` from the static packing (so every disk
is mobile again) on the run's one rough bed. A run is a deterministic
function of ``(seed, run_index)`` (:func:`run_seeds`); with an output
directory it writes ``runNNN.gsd/.csv/.json`` atomically, checkpoints, and
resumes bit for bit (:mod:`granular.checkpoint`, :mod:`granular.trajectory`).

Choices that are ours (not fixed by the paper or SPEC) are marked **(ours)**
below and in the docstrings.

Units: simulation units of SPEC §1 (L = 1, m = 1, g = 1); lengths in units of
L, velocities in √(gL), angular velocities in √(g/L).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from compare.fileio import atomic_path, atomic_write_text
from compare.packing import packing_fraction
from granular import checkpoint as _ckpt
from granular import trajectory as _traj
from granular.rsa import random_sequential_addition
from granular.schedule import Schedule, validate_xi

__all__ = [
    "CLOSE_PACKING",
    "OutputConflictError",
    "RunResult",
    "RunSpec",
    "TargetNotReachedError",
    "check_output",
    "execute",
    "expand",
    "fill_height",
    "initial_positions",
    "match_density",
    "material_params",
    "measuring_region",
    "packing_density",
    "run",
    "surface_height",
    "tap_velocities",
    "thermal_scales",
]

# --------------------------------------------------------------------------
# Protocol constants. (The engine's physical constants -- d, q, materials --
# live in granular/config.py and granular/material.py.)
# --------------------------------------------------------------------------
#: Packing fraction of the dilute initial column (SPEC §2, paper §2: "ρ = 0.5").
INITIAL_FILL_FRACTION = 0.5
#: Margin of the measuring region from the floor and from the free surface, in
#: diameters (SPEC §5: y_b = 3 d, y_t = h_s − 3 d).
REGION_MARGIN_D = 3.0
#: Width of the columns over which the free-surface height is averaged, in
#: diameters (SPEC §5). The column count is rounded so the columns tile the
#: period exactly (ours).
SURFACE_COLUMN_WIDTH_D = 2.0
#: Hexagonal close packing of equal disks, π / (2√3): no packing exceeds it.
CLOSE_PACKING = math.pi / (2.0 * math.sqrt(3.0))
#: Random sequential addition: candidate positions tried per disk before the
#: initial strip is made taller (ours; only ever reached for tiny N, where a
#: strip one or two diameters high cannot hold fraction 0.5 by RSA).
RSA_ATTEMPTS_PER_DISK = 2000
#: Factor by which the initial strip grows after an RSA failure (ours).
RSA_GROWTH = 1.1


# --------------------------------------------------------------------------
# Initial state (SPEC §2)
# --------------------------------------------------------------------------
def fill_height(n: int, d: float, period: float = 1.0) -> float:
    """Top ``H0`` of the initial strip ``[d/2, H0]`` that holds ``n`` disks at fraction 0.5.

    **(ours)** SPEC §2 puts the disks in ``[0, L) × [d/2, 0.5 L]`` "at packing
    fraction 0.5"; for the paper's N = 1000, d = 0.01784 those two statements
    agree only approximately. We keep the fraction exact for every ``n``: the
    strip between the bed tops (``y = d/2``) and ``H0`` has area
    ``n π d² / 4 / 0.5`` (so ``H0 = 0.5089`` for N = 1000), and it is at least
    one diameter high so that any ``n >= 1`` fits.

    Parameters
    ----------
    n : int
        Number of mobile disks.
    d : float
        Disk diameter, units of L.
    period : float
        Box width L, units of L.

    Returns
    -------
    float
        ``H0``, units of L.
    """
    strip = n * math.pi * d * d / 4.0 / (INITIAL_FILL_FRACTION * period)
    return d / 2.0 + max(strip, d)


def initial_positions(
    n: int, rng: np.random.Generator, d: float, period: float = 1.0
) -> np.ndarray:
    """Random non-overlapping disk centres for the initial state (SPEC §2).

    Random sequential addition: candidate centres uniform in
    ``[0, L) × [d, H0 − d/2]`` (disks between the bed tops ``y = d/2`` and
    ``H0`` of :func:`fill_height`, clear of every bed disk since bed centres lie
    on ``y = 0``), each kept when it overlaps no disk kept before (periodic in
    x). **(ours)** If ``RSA_ATTEMPTS_PER_DISK · n`` candidates do not place all
    disks (only for tiny ``n``), the strip is made 10 % taller and RSA restarts.

    Parameters
    ----------
    n : int
        Number of disks, >= 1.
    rng : numpy.random.Generator
        Source of randomness (consumed deterministically).
    d : float
        Disk diameter, units of L.
    period : float
        Box width L (periodic in x), units of L.

    Returns
    -------
    ndarray, shape (n, 2)
        Centres (x, y), x in [0, L), y in [d, H0 − d/2], units of L; pairwise
        distances >= d (minimum image in x).
    """
    if n < 1:
        raise ValueError(f"n must be a positive number of disks, got {n!r}.")
    if not (d > 0 and period >= d):
        raise ValueError(f"need 0 < d <= period, got d={d!r}, period={period!r}.")
    top = fill_height(n, d, period)
    while True:
        out, placed = random_sequential_addition(n, rng, d, period, d, max(top - d / 2.0, d),
                                                 RSA_ATTEMPTS_PER_DISK * n)
        if placed == n:
            return out
        top = d / 2.0 + (top - d / 2.0) * RSA_GROWTH


# --------------------------------------------------------------------------
# The tap (SPEC §4)
# --------------------------------------------------------------------------
def expand(positions: np.ndarray, xi: float) -> np.ndarray:
    """Vertical expansion of a tap: ``y' = (1 + ξ) y``, x unchanged (SPEC §4.1).

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
        Disk centres (x, y), y measured from the floor, units of L.
    xi : float
        Expansion factor, dimensionless fraction (0.03 for 3 %).

    Returns
    -------
    ndarray, shape (N, 2)
        New centres (a copy), units of L. Vertical gaps grow by ``1 + ξ`` and
        horizontal ones are unchanged, so no pair comes closer.
    """
    p = np.array(positions, dtype=float, copy=True)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2), got shape {p.shape}.")
    if not (math.isfinite(xi) and xi >= 0):
        raise ValueError(f"xi must be a non-negative fraction, got {xi!r}.")
    p[:, 1] *= 1.0 + xi
    return p


def thermal_scales(
    mean_height: float, xi: float, d: float, q: float, gravity: float = 1.0, mass: float = 1.0
) -> tuple[float, float]:
    """``(v_T, ω_T)`` of a tap (SPEC §4.2).

    ``⟨ΔE_p⟩ = m g ξ ⟨y⟩``, ``v_T = √(2⟨ΔE_p⟩/m)``, ``ω_T = √(2⟨ΔE_p⟩/I)`` with
    ``I = q m (d/2)²``.

    Parameters
    ----------
    mean_height : float
        ``⟨y⟩``, mean centre height above the floor *before* expansion, units of L.
    xi : float
        Expansion factor, dimensionless.
    d : float
        Disk diameter, units of L.
    q : float
        Moment-of-inertia factor (I = q m (d/2)²), dimensionless.
    gravity : float
        g, units of g (1 in simulation units).
    mass : float
        m, units of m (1 in simulation units).

    Returns
    -------
    v_T : float
        Velocity scale, units of √(gL).
    omega_T : float
        Angular-velocity scale, units of √(g/L).
    """
    de_p = mass * gravity * xi * mean_height
    if not (math.isfinite(de_p) and de_p >= 0):
        raise ValueError(
            f"the potential-energy gain m g ξ ⟨y⟩ must be finite and >= 0, got {de_p!r}."
        )
    inertia = q * mass * (d / 2.0) ** 2
    return math.sqrt(2.0 * de_p / mass), math.sqrt(2.0 * de_p / inertia)


def tap_velocities(
    rng: np.random.Generator,
    positions: np.ndarray,
    xi: float,
    d: float,
    q: float,
    gravity: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Random velocities of a tap with zero total momentum (SPEC §4.2).

    Draw order (fixed, so a seed reproduces a run): ``rng.uniform(-2 v_T, 2 v_T,
    size=(N, 2))`` for (vx, vy), then ``rng.uniform(-2 ω_T, 2 ω_T, size=N)`` for
    ω; then the mean of (vx, vy) is subtracted. ω is not centred (SPEC §4 asks
    for zero linear momentum only).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    positions : ndarray, shape (N, 2)
        Centres *before* expansion (``⟨y⟩`` sets the energy scale), units of L.
    xi, d, q, gravity
        As in :func:`thermal_scales`.

    Returns
    -------
    velocities : ndarray, shape (N, 2)
        Units of √(gL); ``velocities.sum(axis=0)`` is zero to round-off.
    omegas : ndarray, shape (N,)
        Units of √(g/L).
    """
    p = np.asarray(positions, dtype=float)
    n = p.shape[0]
    v_t, w_t = thermal_scales(float(p[:, 1].mean()), xi, d, q, gravity)
    v = rng.uniform(-2.0 * v_t, 2.0 * v_t, size=(n, 2))
    w = rng.uniform(-2.0 * w_t, 2.0 * w_t, size=n)
    v -= v.mean(axis=0)
    return v, w


# --------------------------------------------------------------------------
# Density (SPEC §5)
# --------------------------------------------------------------------------
def surface_height(positions: np.ndarray, d: float, period: float = 1.0) -> float:
    """Free-surface height ``h_s`` (SPEC §5).

    The period is cut into ``round(L / 2d)`` equal columns (width ≈ 2 d,
    rescaled to tile L exactly -- ours); each disk belongs to the column of its
    centre; ``h_s`` is the mean over columns of the highest disk top
    ``y + d/2``. **(ours)** A column holding no mobile disk counts at the bed
    top, ``d/2``.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
        Mobile disk centres, x in [0, L), units of L.
    d : float
        Disk diameter, units of L.
    period : float
        Box width L, units of L.

    Returns
    -------
    float
        ``h_s``, units of L.
    """
    p = np.asarray(positions, dtype=float)
    ncol = max(1, round(period / (SURFACE_COLUMN_WIDTH_D * d)))
    col = np.clip(np.floor(np.mod(p[:, 0], period) / (period / ncol)).astype(int), 0, ncol - 1)
    tops = np.full(ncol, d / 2.0)
    np.maximum.at(tops, col, p[:, 1] + d / 2.0)
    return float(tops.mean())


def measuring_region(
    positions: np.ndarray, d: float, period: float = 1.0
) -> tuple[float, float, float, float] | None:
    """The measuring region ``R = (0, L, 3 d, h_s − 3 d)`` of SPEC §5.

    Returns
    -------
    tuple of 4 floats or None
        ``(x0, x1, y0, y1)`` in units of L, or ``None`` when the packing is too
        shallow for a region (``h_s − 3 d <= 3 d``).
    """
    h_s = surface_height(positions, d, period)
    y0, y1 = REGION_MARGIN_D * d, h_s - REGION_MARGIN_D * d
    if y1 <= y0:
        return None
    return (0.0, float(period), y0, y1)


def packing_density(positions: np.ndarray, d: float, period: float = 1.0) -> float:
    """Packing fraction ``ρ`` of a static packing (SPEC §5).

    Exact area fraction of the mobile disks inside :func:`measuring_region`,
    computed by :func:`compare.packing.packing_fraction` with ``period`` (disks
    cut by x = 0 or x = L count through their periodic images).

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
        Mobile disk centres, x in [0, L), y from the floor, units of L.
    d : float
        Disk diameter, units of L.
    period : float
        Box width L, units of L.

    Returns
    -------
    float
        ``ρ``, dimensionless; NaN when the packing is too shallow for a
        measuring region (fewer than about 6 layers).
    """
    p = np.asarray(positions, dtype=float)
    region = measuring_region(p, d, period)
    if region is None:
        return float("nan")
    x = np.mod(p[:, 0], period)
    return packing_fraction(np.column_stack([x, p[:, 1]]), d / 2.0, region, period=period)


# --------------------------------------------------------------------------
# Runs: a schedule of taps from the initial state, or tapping to a density
# --------------------------------------------------------------------------
#: Defaults of the `simulate` command and of :func:`run` / :func:`match_density`
#: (issue 5).
DEFAULT_N = 1000
DEFAULT_XI = 0.03
DEFAULT_TOLERANCE = 0.003
DEFAULT_MAX_TAPS = 500
#: Density matching: most fresh initial states tried when a tap jumps over the
#: tolerance window (ours; at N = 1000, B, ξ = 3 % a tap moves ρ by up to ~0.01,
#: more than the default window of ±0.003).
DEFAULT_MAX_ATTEMPTS = 10
#: Save every tap's packing unless told otherwise (ours: the notebooks pick
#: packings at arbitrary taps; 16 kB per frame for N = 1000).
DEFAULT_SAVE_EVERY = 1
#: Checkpoint every this many taps (ours; a tap of N = 1000 takes ~0.1-1 s).
DEFAULT_CHECKPOINT_EVERY = 10
#: Columns of the per-tap table; ``seconds`` is wall-clock time (not reproducible).
TABLE_COLUMNS = ("tap", "xi", "rho", "events", "seconds")
TIMING_COLUMNS = ("seconds",)
#: Largest accepted seed: seeds are logged as unsigned 64-bit integers.
SEED_MAX = 2**63 - 1
#: Distribution name, for the version recorded in every output.
DISTRIBUTION = "granular-compaction"


class TargetNotReachedError(RuntimeError):
    """Raised by :func:`match_density` when no packing came within tolerance.

    Attributes
    ----------
    result : RunResult
        The full run (``result.closest`` holds the closest tap and ρ).
    """

    def __init__(self, message: str, result: RunResult):
        super().__init__(message)
        self.result = result


class OutputConflictError(ValueError):
    """The output directory holds files of a different run (other parameters).

    Attributes
    ----------
    reason : str
        What conflicts, without advice (the CLI adds its own).
    """

    def __init__(self, reason: str):
        super().__init__(f"{reason}; choose another output directory or delete those files.")
        self.reason = reason


def package_version() -> str:
    """Installed version of the distribution (``"unknown"`` when not installed)."""
    from importlib import metadata

    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:  # pragma: no cover - source checkout only
        return "unknown"


# ----------------------------------------------------------------- materials
_MATERIAL_FIELDS = ("eps0", "mu", "beta0", "v0", "q")


def material_params(material) -> dict:
    """Material as a JSON-friendly dict ``{name, eps0, mu, beta0, v0, q}``.

    Parameters
    ----------
    material : granular.Material, "A", "B" or mapping
        An engine material, a preset name (SPEC §2), or a mapping with the
        fields of :class:`granular.Material` (``name`` optional).

    Returns
    -------
    dict
        ``name`` is ``"A"``/``"B"`` when the values are those of a preset,
        else the given name or ``"custom"``.
    """
    from granular import material as gm

    presets = {"A": gm.MATERIAL_A, "B": gm.MATERIAL_B}
    name = None
    if isinstance(material, str):
        key = material.strip().upper()
        if key not in presets:
            raise ValueError(f"material must be 'A' or 'B' (SPEC §2), got {material!r}.")
        name, material = key, presets[key]
    if isinstance(material, Mapping):
        missing = [k for k in _MATERIAL_FIELDS if k not in material]
        if missing:
            raise ValueError(f"material mapping lacks {missing}; expected {_MATERIAL_FIELDS}.")
        vals = {k: material[k] for k in _MATERIAL_FIELDS}
        name = material.get("name", name)
    else:
        try:
            vals = {k: getattr(material, k) for k in _MATERIAL_FIELDS}
        except AttributeError:
            raise ValueError(
                f"material must be a granular.Material, 'A', 'B' or a mapping, got {material!r}."
            ) from None
    vals = {k: (None if v is None else float(v)) for k, v in vals.items()}
    gm.Material(**vals)  # validates (raises ValueError on bad values)
    if name is None:
        for key, preset in presets.items():
            if all(vals[k] == _as_float(getattr(preset, k)) for k in _MATERIAL_FIELDS):
                name = key
                break
    return {"name": name or "custom", **vals}


def _as_float(v):
    return None if v is None else float(v)


def _make_material(params: Mapping):
    from granular import material as gm

    return gm.Material(**{k: params[k] for k in _MATERIAL_FIELDS})


def _system_class():
    from granular.system import System

    return System


def _default_d() -> float:
    from granular import config

    return float(config.DIAMETER)


# --------------------------------------------------------------------- specs
@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run (picklable; sent to Dask workers).

    Two modes: ``schedule`` given -> tap through the schedule; ``target``
    given -> tap at constant ``xi`` until ``|ρ − target| <= tolerance`` or
    ``max_taps`` taps.

    Parameters
    ----------
    n : int
        Number of mobile disks, >= 2.
    material : dict
        :func:`material_params` output.
    schedule : Schedule, optional
        Schedule mode.
    target : float, optional
        Density to match (dimensionless, in (0, 1)); match mode.
    xi : float
        Expansion factor of match mode, fraction.
    tolerance : float
        Match tolerance on ρ, > 0.
    max_taps : int
        Tap budget of match mode (all attempts together), >= 1.
    max_attempts : int
        Match mode: most fresh initial states tried (see :func:`execute`), >= 1.
    seed : int
        Root seed; the run uses child ``run_index`` of
        ``numpy.random.SeedSequence(seed).spawn``.
    run_index : int
        Index among independent runs, >= 0.
    save_every : int
        Save the packing of every ``save_every``-th tap (tap 0, the last tap
        and a matched packing are always saved).
    d : float, optional
        Disk diameter, units of L (default ``granular.config.D``).
    period : float
        Box width L, units of L.
    gravity : float
        g, simulation units.
    max_events : int, optional
        Per-settle event cap passed to ``System.settle`` (None: no cap).
    """

    n: int = DEFAULT_N
    material: dict = field(default_factory=lambda: material_params("B"))
    schedule: Schedule | None = None
    target: float | None = None
    xi: float = DEFAULT_XI
    tolerance: float = DEFAULT_TOLERANCE
    max_taps: int = DEFAULT_MAX_TAPS
    max_attempts: int = DEFAULT_MAX_ATTEMPTS
    seed: int = 0
    run_index: int = 0
    save_every: int = DEFAULT_SAVE_EVERY
    d: float | None = None
    period: float = 1.0
    gravity: float = 1.0
    max_events: int | None = None

    def __post_init__(self):
        _check_int("n", self.n, 2)
        _check_int("seed", self.seed, 0, SEED_MAX)
        _check_int("run_index", self.run_index, 0)
        _check_int("save_every", self.save_every, 1)
        if self.max_events is not None:
            _check_int("max_events", self.max_events, 1)
        if (self.schedule is None) == (self.target is None):
            raise ValueError(
                "give exactly one of schedule (a compaction run) or target (match mode)."
            )
        if self.schedule is not None and not isinstance(self.schedule, Schedule):
            raise ValueError(f"schedule must be a Schedule, got {self.schedule!r}.")
        if self.target is not None:
            t = self.target
            if not (isinstance(t, (int, float)) and math.isfinite(t) and 0.0 < t < 1.0):
                raise ValueError(f"target density must be a fraction in (0, 1), got {t!r}.")
            validate_xi(self.xi, "xi")
            tol = self.tolerance
            if not (isinstance(tol, (int, float)) and math.isfinite(tol) and 0.0 < tol < 1.0):
                raise ValueError(f"tolerance must be a positive density difference, got {tol!r}.")
            _check_int("max_taps", self.max_taps, 1)
            _check_int("max_attempts", self.max_attempts, 1)
        if self.d is None:
            object.__setattr__(self, "d", _default_d())
        for name in ("d", "period", "gravity"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}.")
        if self.d > self.period:
            raise ValueError(f"d = {self.d!r} must not exceed the period {self.period!r}.")
        material_params(self.material)

    @property
    def mode(self) -> str:
        """``"schedule"`` or ``"match"``."""
        return "schedule" if self.schedule is not None else "match"

    @property
    def total_taps(self) -> int:
        """Taps of the schedule, or the tap budget of match mode."""
        return len(self.schedule) if self.schedule is not None else int(self.max_taps)

    def xi_of(self, tap: int) -> float:
        """ξ of tap ``tap`` (1-based)."""
        return self.schedule.xi_at(tap) if self.schedule is not None else float(self.xi)

    def params(self) -> dict:
        """The parameters that determine the run's result, JSON-friendly."""
        p = {
            "mode": self.mode,
            "n": int(self.n),
            "material": dict(self.material),
            "d": float(self.d),
            "period": float(self.period),
            "gravity": float(self.gravity),
            "seed": int(self.seed),
            "run_index": int(self.run_index),
            "save_every": int(self.save_every),
            "max_events": self.max_events,
            "initial_fill_fraction": INITIAL_FILL_FRACTION,
            "region_margin_d": REGION_MARGIN_D,
            "surface_column_width_d": SURFACE_COLUMN_WIDTH_D,
        }
        if self.schedule is not None:
            p["schedule"] = self.schedule.to_list()
        else:
            p.update(
                target=float(self.target),
                xi=float(self.xi),
                tolerance=float(self.tolerance),
                max_taps=int(self.max_taps),
                max_attempts=int(self.max_attempts),
            )
        return p


def _check_int(name, value, lo, hi=None):
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not ok or value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be an integer {rng}, got {value!r}.")


def run_seeds(seed: int, run_index: int) -> tuple[np.random.Generator, dict]:
    """Generator and seed record of run ``run_index`` of root seed ``seed``.

    The run's ``SeedSequence`` is child ``run_index`` of
    ``SeedSequence(seed).spawn(...)`` (independent streams, the same for any
    number of runs). It spawns two grandchildren: the first gives the integer
    seed of the rough bed (``System(bed='rough', seed=...)``), the second the
    PCG64 stream of initial positions and tap velocities.

    Returns
    -------
    rng : numpy.random.Generator
    seeds : dict
        ``seed``, ``run_index``, ``spawn_key``, ``bed_seed`` (JSON-friendly).
    """
    child = np.random.SeedSequence(seed).spawn(run_index + 1)[run_index]
    bed_ss, dyn_ss = child.spawn(2)
    bed_seed = int(bed_ss.generate_state(1, np.uint32)[0])
    rng = np.random.Generator(np.random.PCG64(dyn_ss))
    return rng, {
        "seed": int(seed),
        "run_index": int(run_index),
        "spawn_key": [int(k) for k in child.spawn_key],
        "bed_seed": bed_seed,
    }


# ------------------------------------------------------------------- results
@dataclass
class RunResult:
    """Outcome of one run.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per tap (tap 0 = settled initial state): ``tap`` (int),
        ``xi`` (fraction; 0 for tap 0), ``rho`` (SPEC §5), ``events`` (engine
        events of that settle), ``seconds`` (wall-clock time of the tap). In
        match mode a first column ``attempt`` numbers the initial states
        tried (``tap`` restarts at 0 with each).
    packings : dict of int -> ndarray, shape (N, 2)
        Disk centres of the saved taps (simulation coordinates, units of L),
        exactly as the GSD file returns them (within one ulp of the engine's
        positions, see :func:`granular.trajectory.stored_positions`).
    bed_x : ndarray, shape (M,)
        Bed-disk x centres, units of L (bed centres lie on y = 0).
    params : dict
        :meth:`RunSpec.params`.
    seeds : dict
        :func:`run_seeds` record.
    matched : dict or None
        Match mode: ``{"attempt", "tap", "rho"}`` of the matched packing (the
        last row of the table).
    closest : dict or None
        Match mode: ``{"attempt", "tap", "rho"}`` of the packing closest to
        the target.
    files : dict
        Output files (names relative to the output directory), if any.
    resumed_from : int or None
        Tap of the checkpoint the run resumed from.
    from_files : bool
        True when a finished run was found in the output directory and
        loaded instead of rerun.
    """

    table: pd.DataFrame
    packings: dict
    bed_x: np.ndarray
    params: dict
    seeds: dict
    matched: dict | None = None
    closest: dict | None = None
    files: dict = field(default_factory=dict)
    resumed_from: int | None = None
    from_files: bool = False

    @property
    def positions(self) -> np.ndarray:
        """Disk centres of the last tap, shape (N, 2), units of L (if saved)."""
        return self.packings[int(self.table["tap"].iloc[-1])]

    @property
    def rho(self) -> float:
        """ρ of the last tap."""
        return float(self.table["rho"].iloc[-1])

    def summary(self) -> dict:
        """JSON-friendly result summary (no timings)."""
        t = self.table
        return {
            "taps": int(t["tap"].iloc[-1]),
            "attempts": int(t["attempt"].iloc[-1]) + 1 if "attempt" in t else 1,
            "rho_initial": _json_float(self.table["rho"].iloc[0]),
            "rho_final": _json_float(self.table["rho"].iloc[-1]),
            "events_total": int(self.table["events"].sum()),
            "matched": self.matched,
            "closest": self.closest,
        }


def _json_float(x) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def _table(rows: list, match: bool) -> pd.DataFrame:
    """Per-tap table from ``(attempt, tap, xi, rho, events, seconds)`` rows.

    The ``attempt`` column is kept in match mode only.
    """
    df = pd.DataFrame(rows, columns=["attempt", *TABLE_COLUMNS])
    df = df.astype({"attempt": np.int64, "tap": np.int64, "xi": float, "rho": float,
                    "events": np.int64, "seconds": float})
    return df if match else df.drop(columns="attempt")


# --------------------------------------------------------------------- files
class RunFiles:
    """The files of run ``stem`` in directory ``out``.

    ``STEM.gsd`` (trajectory), ``STEM.csv`` (per-tap table), ``STEM.json``
    (parameters, version, seeds, result; written last, so its presence marks
    a finished run), ``STEM.checkpoint.npz`` (only while running) and the
    hidden partial trajectory ``.STEM.gsd.partial`` (``.STEM.gsd.aK.partial``
    for attempt K > 0 of a density-matching run).
    """

    def __init__(self, out: str | os.PathLike, stem: str):
        self.out = Path(out)
        self.stem = stem
        self.gsd = self.out / f"{stem}.gsd"
        self.csv = self.out / f"{stem}.csv"
        self.json = self.out / f"{stem}.json"
        self.checkpoint = self.out / f"{stem}.checkpoint.npz"
        self.partial = _traj.partial_path(self.gsd)

    def partial_of(self, attempt: int) -> Path:
        """In-progress trajectory of attempt ``attempt``."""
        if attempt == 0:
            return self.partial
        return self.out / f".{self.gsd.name}.a{attempt}.partial"

    def partials(self) -> list[Path]:
        """Every in-progress trajectory file of this run on disk."""
        return sorted(self.out.glob(f".{self.gsd.name}*.partial"))

    def all(self) -> list[Path]:
        return [self.gsd, self.csv, self.json, self.checkpoint, *self.partials()]

    def remove(self) -> None:
        """Delete every file of this run."""
        for p in self.all():
            p.unlink(missing_ok=True)


def _load_complete(files: RunFiles, phash: str, keep_packings: bool) -> RunResult | None:
    """The finished run stored in ``files`` (None if not finished)."""
    if not files.json.exists():
        return None
    meta = json.loads(files.json.read_text(encoding="utf-8"))
    if meta.get("params_hash") != phash:
        raise OutputConflictError(f"{files.json} belongs to a run with other parameters")
    if not (files.gsd.exists() and files.csv.exists()):
        raise OutputConflictError(
            f"{files.json} says the run finished but {files.gsd.name} or {files.csv.name} is "
            "missing"
        )
    df = pd.read_csv(files.csv)  # pandas >= 2 parses floats round-trip exactly
    match = "attempt" in df.columns
    if not match:
        df.insert(0, "attempt", 0)
    table = _table(df[["attempt", *TABLE_COLUMNS]].to_numpy().tolist(), match)
    packs = _traj.read_trajectory(files.gsd)
    res = meta.get("result", {})
    return RunResult(
        table=table,
        packings={p.tap: p.positions for p in packs} if keep_packings else {},
        bed_x=packs[0].bed_x if packs else np.empty(0),
        params=meta["params"],
        seeds=meta["seeds"],
        matched=res.get("matched"),
        closest=res.get("closest"),
        files=meta.get("files", {}),
        resumed_from=None,
        from_files=True,
    )


def check_output(spec: RunSpec, out: str | os.PathLike, stem: str | None = None) -> str:
    """State of ``spec``'s files in ``out``: ``"new"``, ``"resume"`` or ``"complete"``.

    Raises
    ------
    OutputConflictError
        If ``out`` holds a finished run or a checkpoint with other parameters.
    """
    files = RunFiles(out, stem or f"run{spec.run_index:03d}")
    phash = _ckpt.params_hash(spec.params())
    if files.json.exists():
        meta = json.loads(files.json.read_text(encoding="utf-8"))
        if meta.get("params_hash") != phash:
            raise OutputConflictError(f"{files.json} belongs to a run with other parameters")
        return "complete"
    if files.checkpoint.exists():
        if _ckpt.load_checkpoint(files.checkpoint).params_hash != phash:
            raise OutputConflictError(
                f"{files.checkpoint} is a checkpoint of a run with other parameters"
            )
        return "resume"
    return "new"


# ----------------------------------------------------------------- execution
def _settle(system, max_events, tap):
    system.settle(max_events=max_events)
    at_rest = np.asarray(system.at_rest, dtype=bool)
    if not at_rest.all():
        raise RuntimeError(
            f"settling after tap {tap} stopped with {int((~at_rest).sum())} disks still "
            f"moving (max_events={max_events}); raise max_events or leave it unset."
        )
    return np.array(system.positions, dtype=np.float64), at_rest, int(system.n_events)


def execute(
    spec: RunSpec,
    out: str | os.PathLike | None = None,
    *,
    stem: str | None = None,
    checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY,
    progress: Callable[[dict], None] | None = None,
    keep_packings: bool = True,
) -> RunResult:
    """Run one tapping run described by ``spec``; resume it if a checkpoint exists.

    Compaction (``spec.schedule``): the settled initial state (tap 0), then
    one tap per schedule entry. Density matching (``spec.target``): tap at
    ``spec.xi`` until a packing has ``|ρ − target| <= tolerance``. **(ours)**
    When a tap jumps over the whole tolerance window (ρ below it before, above
    it after) or an initial state is already denser than the window, the
    compaction will not come back, so the run starts a new *attempt* from a
    fresh random initial state (drawn from the same seeded stream), at most
    ``spec.max_attempts`` attempts and ``spec.max_taps`` taps in all. The GSD
    file and ``packings`` hold the saved taps of the final attempt (the
    history of the matched packing); the table holds every attempt.

    Parameters
    ----------
    spec : RunSpec
        What to run.
    out : path-like, optional
        Output directory. ``None`` keeps everything in memory (no files, no
        checkpoints). Otherwise writes ``STEM.gsd``, ``STEM.csv``,
        ``STEM.json`` and checkpoints every ``checkpoint_every`` taps; a
        finished run with the same parameters is loaded instead of rerun, and
        an unfinished one resumes from its checkpoint.
    stem : str, optional
        File stem (default ``runNNN`` from ``spec.run_index``).
    checkpoint_every : int
        Taps between checkpoints (>= 1).
    progress : callable, optional
        Called after every settle with a dict ``run_index, attempt, tap, step,
        total, xi, rho, events, seconds`` (``step`` counts taps over all
        attempts, ``total`` is the tap budget).
    keep_packings : bool
        Keep the saved packings in ``RunResult.packings`` (False saves memory
        when only the files matter).

    Returns
    -------
    RunResult
        In match mode ``matched`` is None when the target was not reached (no
        exception here; :func:`match_density` raises).

    Raises
    ------
    OutputConflictError
        If ``out`` holds files of a run with different parameters.
    """
    _check_int("checkpoint_every", checkpoint_every, 1)
    params = spec.params()
    phash = _ckpt.params_hash(params)
    files = RunFiles(out, stem or f"run{spec.run_index:03d}") if out is not None else None
    if files is not None:
        done = _load_complete(files, phash, keep_packings)
        if done is not None:
            return done
    return _Runner(spec, params, phash, files, checkpoint_every, progress, keep_packings).run()


class _Runner:
    """State and steps of one run (private; see :func:`execute`)."""

    def __init__(self, spec, params, phash, files, checkpoint_every, progress, keep_packings):
        self.spec, self.params, self.phash, self.files = spec, params, phash, files
        self.checkpoint_every, self.progress, self.keep = checkpoint_every, progress, keep_packings
        self.rng, self.seeds = run_seeds(spec.seed, spec.run_index)
        self.material = _make_material(spec.material)
        self.System = _system_class()
        self.d, self.period, self.g = float(spec.d), float(spec.period), float(spec.gravity)
        self.q = float(spec.material["q"])
        self.ly = _traj.box_height(fill_height(spec.n, self.d, self.period), self.d)
        self.match = spec.mode == "match"
        self.packings: dict[int, np.ndarray] = {}
        self.writer = None
        self.resumed_from = None
        self.rows: list[tuple] = []  # (attempt, tap, xi, rho, events, seconds)
        self.attempt, self.tap, self.taps_used = 0, 0, 0
        self.closest = None
        self.saved = None  # (attempt, tap) of the last packing saved
        self.bed_x = None

    # ----------------------------------------------------------- the loop
    def run(self) -> RunResult:
        ck = self._load_checkpoint()
        if ck is not None:
            self._resume(ck)
        else:
            self._initial_state(first=True)
        spec = self.spec
        while not self._matched():
            if not self.match:
                if self.tap >= spec.total_taps:
                    break
            else:
                if self._restart_needed():
                    if self.attempt + 1 >= spec.max_attempts:
                        break
                    self._initial_state(first=False)
                    continue
                if self.taps_used >= spec.max_taps:
                    break
            self._tap()
            if (self.files is not None and self.taps_used % self.checkpoint_every == 0
                    and not self._matched()):
                self._checkpoint()
        return self._finish()

    def _matched(self) -> bool:
        rho = self.rows[-1][3]
        return (self.match and not math.isnan(rho)
                and abs(rho - self.spec.target) <= self.spec.tolerance)

    def _restart_needed(self) -> bool:
        """The window was jumped over, or the attempt started above it (ours)."""
        hi = self.spec.target + self.spec.tolerance
        lo = self.spec.target - self.spec.tolerance
        rho = self.rows[-1][3]
        if math.isnan(rho) or rho <= hi:
            return False
        if self.tap == 0:
            return True
        before = self.rows[-2][3]
        return not math.isnan(before) and before < lo

    # -------------------------------------------------------------- steps
    def _initial_state(self, first: bool) -> None:
        spec, files = self.spec, self.files
        if not first:
            self.attempt += 1
        self.tap = 0
        t0 = time.perf_counter()
        pos0 = initial_positions(spec.n, self.rng, self.d, self.period)
        bed = "rough" if self.bed_x is None else self.bed_x
        system = self.System(pos0, self.d, self.material, period=self.period, gravity=self.g,
                             floor=True, bed=bed, seed=self.seeds["bed_seed"])
        if self.bed_x is None:
            self.bed_x = np.array(system.bed_x, dtype=np.float64)
        self.positions, self.at_rest, events = _settle(system, spec.max_events, 0)
        rho = packing_density(self.positions, self.d, self.period)
        self.rows.append((self.attempt, 0, 0.0, rho, events, time.perf_counter() - t0))
        self._update_closest()
        old_partial = None
        if files is not None:
            if self.writer is not None:
                old_partial = self.writer.partial
            self.writer = _traj.TrajectoryWriter(
                files.gsd, bed_x=self.bed_x, partial=files.partial_of(self.attempt),
                **self._writer_kw())
        self.packings.clear()
        self._save()
        self._report()
        if old_partial is not None:
            # a new attempt: make the files consistent at once, then drop the old frames
            self._checkpoint()
            old_partial.unlink(missing_ok=True)

    def _tap(self) -> None:
        spec = self.spec
        self.tap += 1
        self.taps_used += 1
        xi = spec.xi_of(self.tap)
        t0 = time.perf_counter()
        v, w = tap_velocities(self.rng, self.positions, xi, self.d, self.q, self.g)
        system = self.System(expand(self.positions, xi), self.d, self.material, velocities=v,
                             omegas=w, period=self.period, gravity=self.g, floor=True,
                             bed=self.bed_x, seed=self.seeds["bed_seed"])
        self.positions, self.at_rest, events = _settle(system, spec.max_events, self.tap)
        rho = packing_density(self.positions, self.d, self.period)
        self.rows.append((self.attempt, self.tap, xi, rho, events, time.perf_counter() - t0))
        self._update_closest()
        if self.tap % spec.save_every == 0 or self._matched():
            self._save()
        self._report()

    def _update_closest(self) -> None:
        if not self.match:
            return
        attempt, tap, _, rho, _, _ = self.rows[-1]
        c = self.closest
        if not math.isnan(rho) and (
                c is None or abs(rho - self.spec.target) < abs(c["rho"] - self.spec.target)):
            self.closest = {"attempt": int(attempt), "tap": int(tap), "rho": float(rho)}

    def _save(self) -> None:
        attempt, tap, xi, rho, events, _ = self.rows[-1]
        if self.writer is not None:
            self.writer.add(tap=tap, attempt=attempt, xi=xi, rho=rho, events=events,
                            positions=self.positions)
        if self.keep:
            self.packings[int(tap)] = _traj.stored_positions(self.positions, self.d,
                                                             self.period, self.ly)
        self.saved = (int(attempt), int(tap))

    def _report(self) -> None:
        if self.progress is None:
            return
        attempt, tap, xi, rho, events, secs = self.rows[-1]
        self.progress({"run_index": self.spec.run_index, "attempt": int(attempt),
                       "tap": int(tap), "step": self.taps_used, "total": self.spec.total_taps,
                       "xi": float(xi), "rho": float(rho), "events": int(events),
                       "seconds": float(secs)})

    # -------------------------------------------------- files, checkpoints
    def _writer_kw(self) -> dict:
        return dict(d=self.d, period=self.period, ly=self.ly, material=self.spec.material,
                    seed=self.spec.seed, run_index=self.spec.run_index,
                    bed_seed=self.seeds["bed_seed"], params=self.params)

    def _load_checkpoint(self):
        files = self.files
        if files is None or not files.checkpoint.exists():
            return None
        ck = _ckpt.load_checkpoint(files.checkpoint)
        if ck.params_hash != self.phash:
            raise OutputConflictError(
                f"{files.checkpoint} is a checkpoint of a run with other parameters"
            )
        return ck

    def _checkpoint(self) -> None:
        n_frames = self.writer.commit()
        cols = ("attempt", *TABLE_COLUMNS)
        table = {c: np.array([r[i] for r in self.rows]) for i, c in enumerate(cols)}
        extra = {"closest": self.closest, "attempt": self.attempt, "taps_used": self.taps_used,
                 "saved": list(self.saved) if self.saved else None}
        _ckpt.save_checkpoint(
            self.files.checkpoint,
            _ckpt.Checkpoint(
                params_hash=self.phash, tap=self.tap, n_frames=n_frames,
                rng_state=self.rng.bit_generator.state, positions=self.positions,
                at_rest=self.at_rest, bed_x=self.bed_x, table=table, extra=extra,
            ),
        )

    def _resume(self, ck) -> None:
        files = self.files
        self.rng = _ckpt.generator_from_state(ck.rng_state)
        self.positions, self.at_rest = ck.positions.copy(), ck.at_rest.copy()
        self.bed_x = ck.bed_x.copy()
        cols = [ck.table[c].tolist() for c in ("attempt", *TABLE_COLUMNS)]
        self.rows = [tuple(r) for r in zip(*cols, strict=True)]
        self.tap = ck.tap
        self.attempt = int(ck.extra["attempt"])
        self.taps_used = int(ck.extra["taps_used"])
        self.closest = ck.extra.get("closest")
        self.saved = tuple(ck.extra["saved"]) if ck.extra.get("saved") else None
        self.resumed_from = self.tap
        partial = files.partial_of(self.attempt)
        if not partial.exists() and files.gsd.exists():
            os.replace(files.gsd, partial)  # killed between the final rename and the JSON
        self.writer = _traj.TrajectoryWriter(files.gsd, bed_x=self.bed_x, partial=partial,
                                             valid_frames=ck.n_frames, **self._writer_kw())
        if self.keep and ck.n_frames:
            self.packings = {p.tap: p.positions for p in _traj.read_trajectory(partial)}
        self._report()

    def _finish(self) -> RunResult:
        files = self.files
        last = self.rows[-1]
        if self.saved != (int(last[0]), int(last[1])):
            self._save()  # the last packing is always saved
        matched = ({"attempt": int(last[0]), "tap": int(last[1]), "rho": float(last[3])}
                   if self._matched() else None)
        result = RunResult(
            table=_table(self.rows, self.match),
            packings=self.packings,
            bed_x=self.bed_x,
            params=self.params,
            seeds=self.seeds,
            matched=matched,
            closest=self.closest,
            resumed_from=self.resumed_from,
        )
        if files is None:
            return result
        self._checkpoint()
        result.files = {"trajectory": files.gsd.name, "table": files.csv.name,
                        "metadata": files.json.name}
        with atomic_path(files.csv) as tmp:
            result.table.to_csv(tmp, index=False)
        self.writer.finalize()
        meta = {
            "package": DISTRIBUTION,
            "version": package_version(),
            "params": self.params,
            "params_hash": self.phash,
            "seeds": self.seeds,
            "result": result.summary(),
            "files": result.files,
            "timing": {"wall_seconds": float(result.table["seconds"].sum())},
        }
        atomic_write_text(files.json, json.dumps(meta, indent=2, sort_keys=True) + "\n")
        files.checkpoint.unlink(missing_ok=True)
        for stale in files.partials():
            stale.unlink(missing_ok=True)
        return result


# ----------------------------------------------------------------- progress
class TapProgress:
    """tqdm bar over the taps of one run, showing ρ and events per second.

    Use as the ``progress`` callback of :func:`execute`; call :meth:`close`
    at the end.
    """

    def __init__(self, total: int, desc: str = "taps", disable: bool = False):
        from tqdm.auto import tqdm

        self._bar = tqdm(total=total + 1, desc=desc, unit="tap", disable=disable,
                         dynamic_ncols=True)
        self._events = 0
        self._seconds = 0.0

    def __call__(self, info: dict) -> None:
        self._events += info["events"]
        self._seconds += info["seconds"]
        rate = self._events / self._seconds if self._seconds > 0 else 0.0
        self._bar.set_postfix(rho=f"{info['rho']:.4f}", ev_s=f"{rate:.3g}", refresh=False)
        self._bar.update(info["step"] + 1 - self._bar.n)

    def close(self) -> None:
        self._bar.close()


# --------------------------------------------------------------------- API
def _as_schedule(schedule) -> Schedule:
    if isinstance(schedule, Schedule):
        return schedule
    if isinstance(schedule, str):
        return Schedule.parse(schedule)
    return Schedule(schedule)


def run(
    schedule: Schedule | str | list,
    *,
    n: int = DEFAULT_N,
    material=None,
    seed: int = 0,
    run_index: int = 0,
    save_every: int = DEFAULT_SAVE_EVERY,
    out: str | os.PathLike | None = None,
    checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY,
    progress: bool = False,
    **kwargs,
) -> RunResult:
    """Tap through ``schedule`` from the settled initial state.

    Parameters
    ----------
    schedule : Schedule, str or list of (taps, xi)
        E.g. ``Schedule.constant(100, 0.03)``, ``"30@0.03,70@0.005"`` or
        ``[(30, 0.03), (70, 0.005)]``; ξ are fractions.
    n : int
        Number of mobile disks (>= 2; the paper uses 1000).
    material : granular.Material, "A", "B" or mapping, optional
        Default material B (SPEC §2).
    seed, run_index : int
        Root seed and run index (see :func:`run_seeds`); the same pair gives
        the same run bit for bit.
    save_every : int
        Keep/save the packing of every ``save_every``-th tap (tap 0 and the
        last tap always).
    out : path-like, optional
        Write ``runNNN.gsd/.csv/.json`` there, checkpoint, and resume.
    checkpoint_every : int
        Taps between checkpoints when ``out`` is given.
    progress : bool
        Show a tqdm bar over taps.
    **kwargs
        Further :class:`RunSpec` fields (``d``, ``period``, ``gravity``,
        ``max_events``).

    Returns
    -------
    RunResult
        ``.table`` (pandas, one row per tap: tap, xi, rho, events, seconds)
        and ``.packings`` (``{tap: positions (N, 2)}``).

    Examples
    --------
    >>> res = run("5@0.03", n=300, material="A", seed=1)   # doctest: +SKIP
    >>> res.table[["tap", "rho"]]                           # doctest: +SKIP
    """
    spec = RunSpec(n=n, material=material_params("B" if material is None else material),
                   schedule=_as_schedule(schedule), seed=seed, run_index=run_index,
                   save_every=save_every, **kwargs)
    return _execute_with_bar(spec, out, checkpoint_every, progress)


def match_density(
    target: float,
    *,
    xi: float = DEFAULT_XI,
    tolerance: float = DEFAULT_TOLERANCE,
    max_taps: int = DEFAULT_MAX_TAPS,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    n: int = DEFAULT_N,
    material=None,
    seed: int = 0,
    run_index: int = 0,
    save_every: int = DEFAULT_SAVE_EVERY,
    out: str | os.PathLike | None = None,
    checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY,
    progress: bool = False,
    **kwargs,
) -> RunResult:
    """Tap at constant ``xi`` until a packing has ``|ρ − target| <= tolerance``.

    Parameters
    ----------
    target : float
        Wanted packing fraction (SPEC §5), in (0, 1).
    xi : float
        Expansion factor, fraction (0.03 for 3 %).
    tolerance : float
        Accepted |ρ − target|.
    max_taps : int
        Give up after this many taps (all attempts together).
    max_attempts : int
        Most fresh initial states to try when a tap jumps over the tolerance
        window (see :func:`execute`).
    n, material, seed, run_index, save_every, out, checkpoint_every, progress, **kwargs
        As in :func:`run`.

    Returns
    -------
    RunResult
        ``.matched`` = ``{"attempt", "tap", "rho"}``; the matched packing is
        ``.packings[matched["tap"]]`` (also ``.positions``) and the last frame
        of the GSD file.

    Raises
    ------
    TargetNotReachedError
        When no packing came within tolerance in ``max_taps`` taps; the
        message gives the closest ρ and a hint, ``.result`` the run.
    """
    spec = RunSpec(n=n, material=material_params("B" if material is None else material),
                   target=target, xi=xi, tolerance=tolerance, max_taps=max_taps,
                   max_attempts=max_attempts, seed=seed,
                   run_index=run_index, save_every=save_every, **kwargs)
    if target > CLOSE_PACKING:
        import warnings

        warnings.warn(not_reached_hint(spec, None), stacklevel=2)
    res = _execute_with_bar(spec, out, checkpoint_every, progress)
    if res.matched is None:
        raise TargetNotReachedError(not_reached_message(spec, res), res)
    return res


def _execute_with_bar(spec, out, checkpoint_every, progress):
    bar = TapProgress(spec.total_taps, desc=f"run {spec.run_index}") if progress else None
    try:
        return execute(spec, out, checkpoint_every=checkpoint_every, progress=bar)
    finally:
        if bar is not None:
            bar.close()


def not_reached_hint(spec: RunSpec, result: RunResult | None) -> str:
    """One-sentence hint on why ``spec.target`` was (or may be) out of reach."""
    if spec.target > CLOSE_PACKING:
        return (f"target {spec.target} exceeds hexagonal close packing "
                f"π/(2√3) = {CLOSE_PACKING:.4f}, which no packing of equal disks exceeds")
    rho = np.array([]) if result is None else result.table["rho"].dropna().to_numpy()
    if result is not None and rho.size == 0:
        return ("the packings are too shallow for the measuring region of SPEC §5 (3 d "
                "from the floor and from the surface), so ρ is undefined; use N >= 450")
    lo, hi = spec.target - spec.tolerance, spec.target + spec.tolerance
    if rho.size and (rho > hi).all():
        return ("every packing, the initial states included, was denser than the target; "
                "looser packings need material A (more dissipative)")
    if rho.size and (rho > hi).any() and (rho < lo).any():
        step = float(np.abs(np.diff(result.table["rho"].to_numpy())).max())
        return (f"taps jumped across the window (|Δρ| up to {step:.4f} per tap); "
                "a wider --tolerance, a smaller --xi (smaller steps) or more "
                "--max-attempts helps")
    return ("denser packings need more taps (--max-taps) or a smaller xi (slower "
            "compaction to a higher steady state); material B compacts further than A")


def not_reached_message(spec: RunSpec, result: RunResult) -> str:
    """Message of :class:`TargetNotReachedError` (closest ρ and a hint)."""
    c = result.closest
    seen = (f"closest ρ = {c['rho']:.4f} at tap {c['tap']} of attempt {c['attempt']}"
            if c is not None else "no packing had a measurable ρ")
    t = result.table
    taps = int((t["tap"] > 0).sum())
    attempts = int(t["attempt"].iloc[-1]) + 1 if "attempt" in t else 1
    return (f"target ρ = {spec.target} ± {spec.tolerance} not reached in {taps} taps "
            f"({attempts} attempt{'s' if attempts > 1 else ''}) at xi = {spec.xi} "
            f"(material {spec.material['name']}, N = {spec.n}, run {spec.run_index}); "
            f"{seen}. Hint: {not_reached_hint(spec, result)}.")
