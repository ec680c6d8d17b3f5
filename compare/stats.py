"""Comparing distributions of the Voronoi shape factor ζ (spec §7): the public entry point.

This module lists the public names; the code is in one module per family:
`compare.stats_pooled` (cell-level KS, Anderson-Darling, Wasserstein),
`compare.stats_configurations` (the configuration-level permutation test and
its Numba kernel), `compare.stats_bootstrap` (block bootstrap of one scan,
bootstrap band of P(ζ)); `compare._stats_common` holds the shared
``as_dict()`` mixin and input validation. ``compare.stats.ks_test`` and
``compare.stats_pooled.ks_test`` are the same object.

Two families of tests are offered, and a report should show both:

* **Cell-level tests** on pooled ζ values -- the two-sample Kolmogorov-Smirnov
  test (:func:`ks_test`), the k-sample Anderson-Darling test with a
  permutation p-value (:func:`anderson_darling`) -- because readers of the
  paper expect them, and the Wasserstein distance (:func:`wasserstein`) as an
  effect size in ζ units.
* **Configuration-level inference**, whose unit is one packing (one scan, one
  simulated packing): a permutation test over whole packings
  (:func:`permutation_test_configurations`), a spatial block bootstrap for a
  single large scan (:func:`block_bootstrap`, :func:`block_bootstrap_distance`)
  and a bootstrap band of P(ζ) over packings (:func:`bootstrap_band`).

Why pooled-cell p-values are too small
--------------------------------------
A KS (or AD) p-value assumes that every ζ is an independent draw. Voronoi cells
are not: neighbouring cells share edges (moving one disk changes the shape of
all its neighbours' cells), and in a tapped packing ζ is organised in domains
of near-regular hexagons separated by disordered strings (paper §3), so ζ is
correlated over several cell diameters. Worse, everything a preparation does
to a packing -- its density, its history, the detector's systematic errors --
acts on the whole packing at once. The effective number of independent values
is therefore far smaller than the 10³-10⁴ cells, and the natural unit of
replication is the packing. With 10⁴ correlated cells the KS p-value treats a
packing-to-packing fluctuation as if it were measured with 10⁴ independent
samples: two packings made in the same way routinely come out "significantly
different" (``tests/test_stats.py`` shows the false-positive rate of the
pooled KS test at the nominal 5 % level far above 5 %). The configuration-level
tests keep their nominal level because they only assume that whole packings
are exchangeable.

All ζ inputs are dimensionless. NaN marks an excluded cell (spec §6) and is
dropped; ±inf is rejected.
"""

from __future__ import annotations

from compare.stats_bootstrap import (
    BlockBootstrapResult,
    BootstrapBand,
    block_bootstrap,
    block_bootstrap_distance,
    bootstrap_band,
)
from compare.stats_configurations import PermutationResult, permutation_test_configurations
from compare.stats_pooled import (
    ADResult,
    KSResult,
    WassersteinResult,
    anderson_darling,
    ks_test,
    wasserstein,
)

__all__ = [
    "ADResult",
    "BlockBootstrapResult",
    "BootstrapBand",
    "KSResult",
    "PermutationResult",
    "WassersteinResult",
    "anderson_darling",
    "block_bootstrap",
    "block_bootstrap_distance",
    "bootstrap_band",
    "ks_test",
    "permutation_test_configurations",
    "wasserstein",
]
