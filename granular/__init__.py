"""granular: event-driven simulation of frictional inelastic hard disks under gravity.

Public API (spec §1-§4; issues 4 and 5):

- :class:`Material`, presets :data:`MATERIAL_A` and :data:`MATERIAL_B`;
- :mod:`granular.collision`: the Walton collision rule
  (:func:`~granular.collision.pair_collision`, :func:`~granular.collision.wall_collision`);
- :class:`System`: the event-driven engine (``advance``, ``settle``);
- the tapping protocol (:mod:`granular.tapping`): :func:`run` a :class:`Schedule`
  of taps, :func:`match_density`; its parts live in :mod:`granular.initial_state`,
  :mod:`granular.tap`, :mod:`granular.runspec`, :mod:`granular.runstore` and
  :mod:`granular.runner`;
- re-exported from the shared layer :mod:`compare`: :func:`packing_density`
  (spec §5, :mod:`compare.regions`), :func:`read_trajectory` and the record
  :class:`Packing` of GSD packings (:mod:`compare.trajectory`);
- ensembles over Dask (:mod:`granular.ensemble`): :func:`run_ensemble`,
  :func:`ensemble_specs` (imported on first use: Dask is heavy to import).

Choices that are ours (the paper is silent) are documented in
:mod:`granular.config`, :mod:`granular.system`, :mod:`granular.initial_state`
and :mod:`granular.runner` (see docs/spec.md).
"""

import importlib

from compare.packing_record import Packing
from compare.regions import packing_density
from compare.trajectory import read_trajectory
from granular import collision
from granular.material import MATERIAL_A, MATERIAL_B, Material
from granular.runspec import RunSpec
from granular.runstore import RunResult
from granular.schedule import Schedule
from granular.system import RunSummary, System
from granular.tapping import TargetNotReachedError, match_density, run

__all__ = [
    "MATERIAL_A",
    "MATERIAL_B",
    "Material",
    "Packing",
    "RunResult",
    "RunSpec",
    "RunSummary",
    "Schedule",
    "System",
    "TargetNotReachedError",
    "collision",
    "ensemble_specs",
    "match_density",
    "packing_density",
    "read_trajectory",
    "run",
    "run_ensemble",
]

_LAZY = {"run_ensemble", "ensemble_specs"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module("granular.ensemble"), name)
    raise AttributeError(f"module 'granular' has no attribute {name!r}")
