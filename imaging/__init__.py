"""imaging: synthetic flatbed scans with exact truth, and the disk detector (issue 3).

Modules
-------
- :mod:`imaging.detect` -- ``detect_disks(image, dpi, diameter_mm)`` and
  ``locate_file(path)``: one row per disk (spec §8 columns) as a DataFrame.
- :mod:`imaging.measure` -- one scan end to end: detection, measuring region,
  packing fraction, the CSV/JSON/overlay outputs of the ``detect`` command.
- :mod:`imaging.synthetic` -- ``render_scan(packing, shape, dpi)``: a
  realistic 8-bit scan of a packing and its truth table.
- :mod:`imaging.dense_packing` -- ``dense_packing(w, h, d, ρ, seed)``: dense,
  partly crystalline packings to render.
- :mod:`imaging.overlay`, :mod:`imaging.units`, :mod:`imaging.config` (every
  constant and tolerance, with its source), :mod:`imaging.cli` (``detect``).

Submodules are imported explicitly (``from imaging.detect import detect_disks``).
The measuring region and ρ of a scan (spec §5) live in :mod:`compare.regions`,
shared with the simulation; the detection table's schema and reader in
:mod:`compare.detection_table`.
"""
