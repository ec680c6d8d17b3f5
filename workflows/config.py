"""Constants of the workflows above the two sides (the round trip), with their sources."""

from __future__ import annotations

# ---------------------------------------------------------------------------
# Measurement-chain round trip (workflows.roundtrip)
# ---------------------------------------------------------------------------
#: Scan resolution of the round trip (paper §4: 600 dpi).
ROUNDTRIP_DPI: float = 600.0
#: Disk diameter of the rendered packings, mm (paper §4: 4, 5 and 6 mm
#: cylinders; 4 mm is the smallest, i.e. the hardest case for the detector).
ROUNDTRIP_DIAMETER_MM: float = 4.0
#: A detected centre matches a true one when closer than this many diameters
#: **(ours)**: neighbours are ≥ 1 d apart, so 0.5 d can never match the wrong disk.
MATCH_RADIUS_D: float = 0.5
#: Image margin around the rendered packing, in diameters **(ours)**: room for
#: the edge flag, so that no disk of the measuring region is cut.
RENDER_MARGIN_D: float = 1.0
