"""Workflows that need both sides: the demo chain and the measurement round trip.

The three packages are layered one way (see ``pyproject.toml``'s
import-linter contract): :mod:`compare` is the shared ground (geometry, the
measuring regions, Voronoi/ζ, statistics, file schemas); :mod:`granular`
(simulation) and :mod:`imaging` (detection) build on it and never import each
other. What needs both a simulator and a detector sits here, above them:

- :mod:`workflows.demo_chain` -- ``make demo``: detect a bundled scan,
  simulate packings matched to its density, compare them in one report;
- :mod:`workflows.roundtrip` -- the measurement round trip: render a known
  packing as a scan, detect it, and measure what the chain does to ρ and P(ζ).
"""
