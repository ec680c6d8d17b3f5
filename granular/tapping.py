"""The tapping protocol: initial state, taps, density of each static packing.

This module turns the event-driven engine (:class:`granular.System`) into the
compaction experiment of the paper (Živković et al. 2011, §2) and spec §2, §4,
§5:

1. **Initial state** (spec §2): ``N`` disks at random non-overlapping
   positions (random sequential addition) in a strip above the rough bed, zero
   velocities, settled under gravity. This settled packing is *tap 0*.
2. **Tap** (spec §4): every mobile disk is raised to ``y' = (1 + ξ) y``
   (heights from the floor ``y = 0``), gets random velocities ``vx, vy`` uniform
   in ``[-2 v_T, 2 v_T]`` and ``ω`` uniform in ``[-2 ω_T, 2 ω_T]`` with
   ``v_T = √(2⟨ΔE_p⟩/m)``, ``ω_T = √(2⟨ΔE_p⟩/I)``, ``⟨ΔE_p⟩ = m g ξ ⟨y⟩``,
   ``I = q m (d/2)²``; the mean velocity is subtracted (zero total momentum);
   then the engine settles the packing until every disk is at rest.
3. **Density** (spec §5): ``ρ`` is the exact area fraction
   (:func:`compare.regions.packing_density`, the implementation shared with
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
resumes bit for bit.

Where each part lives:

- :mod:`granular.initial_state` -- the settled random initial state (tap 0);
- :mod:`granular.tap` -- one tap's expansion and random velocities;
- :mod:`compare.regions` -- the measuring region and ρ, shared with scans;
- :mod:`granular.runspec` -- :class:`RunSpec`, defaults and seeds;
- :mod:`granular.runstore` -- the run's files and :class:`RunResult`;
- :mod:`granular.runner` -- :func:`execute`, checkpoints and resume;
- this module -- the two entry points :func:`run` and :func:`match_density`.

Choices that are ours (not fixed by the paper or the spec, docs/spec.md) are marked **(ours)**
below and in the docstrings.

Units: simulation units of spec §1 (L = 1, m = 1, g = 1); lengths in units of
L, velocities in √(gL), angular velocities in √(g/L).
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from compare.config import HEX_CLOSE_PACKING
from compare.regions import too_few_disks_reason
from granular.material import material_params
from granular.runner import TapProgress, execute
from granular.runspec import (
    DEFAULT_CHECKPOINT_EVERY,
    DEFAULT_MAX_ATTEMPTS,
    DEFAULT_MAX_TAPS,
    DEFAULT_N,
    DEFAULT_SAVE_EVERY,
    DEFAULT_TOLERANCE,
    DEFAULT_XI,
    RunSpec,
)
from granular.runstore import RunResult
from granular.schedule import Schedule

__all__ = [
    "TargetNotReachedError",
    "match_density",
    "not_reached_hint",
    "not_reached_message",
    "run",
]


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
        Default material B (spec §2).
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
    _warn_if_too_few(spec)
    return _execute_with_bar(spec, out, checkpoint_every, progress)


def _warn_if_too_few(spec: RunSpec) -> None:
    """ρ of a packing too shallow for the spec §5 region is NaN: say so, once, up front."""
    reason = too_few_disks_reason(spec.n, float(spec.d), float(spec.period))
    if reason is not None:
        warnings.warn(f"{reason}; the run goes on, with ρ = NaN", stacklevel=3)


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
        Wanted packing fraction (spec §5), in (0, 1).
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
    if target > HEX_CLOSE_PACKING:
        warnings.warn(not_reached_hint(spec, None), stacklevel=2)
    _warn_if_too_few(spec)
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
    if spec.target > HEX_CLOSE_PACKING:
        return (f"target {spec.target} exceeds hexagonal close packing "
                f"π/(2√3) = {HEX_CLOSE_PACKING:.4f}, which no packing of equal disks exceeds")
    rho = np.array([]) if result is None else result.table["rho"].dropna().to_numpy()
    too_few = too_few_disks_reason(spec.n, float(spec.d), float(spec.period))
    if too_few is not None or (result is not None and rho.size == 0):
        return too_few or ("the packings are too shallow for the measuring region of spec §5 "
                           "(3 d from the floor and from the surface), so ρ is undefined")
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
