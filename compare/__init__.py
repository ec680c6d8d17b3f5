"""Shared analysis of scanned and simulated 2D packings: Voronoi cells, ζ, P(ζ), ρ.

Public API (spec §5, §6):

- `shape_factors` -- ζ = C²/(4πS) of each point's Voronoi cell, NaN if excluded;
- `VoronoiCells` -- compute class with area, perimeter, sides, ζ, neighbours, polygons;
- `zeta_class` -- paper Table 1 classes G1..G8 as 1..8 (0 for NaN);
- `zeta_distribution` -- P(ζ) normalised to unit integral, with counts;
- `packing_fraction` -- exact area fraction of disks in a rectangle (spec §5);
- statistics (spec §7; :mod:`compare.stats`) -- `ks_test`, `anderson_darling`,
  `wasserstein` on pooled cells, `permutation_test_configurations` over whole
  packings, `block_bootstrap` for one scan, `bootstrap_band` for P(ζ);
- compaction laws (:mod:`compare.compaction`) -- `fit_compaction`, `fit_all`
  (inverse-log, stretched exponential, Mittag-Leffler; E_α in
  :mod:`compare.mittag_leffler`, not re-exported so the module name stays the module).
"""

import importlib

__all__ = [
    "CellNeighbors",
    "CellStatus",
    "VoronoiCells",
    "ZetaDistribution",
    "anderson_darling",
    "block_bootstrap",
    "bootstrap_band",
    "fit_all",
    "fit_compaction",
    "ks_test",
    "packing_fraction",
    "permutation_test_configurations",
    "shape_factors",
    "wasserstein",
    "zeta_class",
    "zeta_class_labels",
    "zeta_distribution",
]

# Every name loads its module on first use (PEP 562), so that importing a
# light module of the shared layer (``compare.fileio``, ``compare.config``,
# ``compare.regions``) does not load the Voronoi kernels, Numba, pandas or
# scipy.stats; ``compare.shape_factors`` etc. work as before.
_LAZY = {
    "packing_fraction": "compare.packing",
    "CellNeighbors": "compare.voronoi",
    "CellStatus": "compare.voronoi",
    "VoronoiCells": "compare.voronoi",
    "shape_factors": "compare.voronoi",
    "ZetaDistribution": "compare.zeta",
    "zeta_class": "compare.zeta",
    "zeta_class_labels": "compare.zeta",
    "zeta_distribution": "compare.zeta",
    "anderson_darling": "compare.stats",
    "block_bootstrap": "compare.stats",
    "bootstrap_band": "compare.stats",
    "ks_test": "compare.stats",
    "permutation_test_configurations": "compare.stats",
    "wasserstein": "compare.stats",
    "fit_all": "compare.compaction",
    "fit_compaction": "compare.compaction",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'compare' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
