"""imaging.contact_outline: the outline from the touching pairs, and when it is believed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from compare.regions import default_scan_region, scan_packing_fraction
from imaging import config
from imaging.contact_outline import contact_outline, lowest_gaps, shortest_half_mean
from imaging.dense_packing import dense_packing
from imaging.detect import detect_disks
from imaging.measure import measure_scan
from imaging.synthetic import ScanStyle, render_scan
from imaging.truth_match import score_detection


def _hex(nx, ny, spacing):
    """Centres (N, 2) of a hexagonal lattice."""
    pts = [((i + 0.5 * (j % 2)) * spacing, j * spacing * np.sqrt(3) / 2)
           for j in range(ny) for i in range(nx)]
    return np.array(pts, dtype=float)


def test_shortest_half_mean_ignores_a_one_sided_tail():
    rng = np.random.default_rng(1)
    pile = 0.3 + 0.02 * rng.standard_normal(200)
    tail = rng.uniform(0.3, 3.0, 150)  # the gaps beyond the contacts: one side only
    v = np.concatenate([pile, tail])
    assert np.mean(v) > 0.6  # the mean is pulled by the tail ...
    assert shortest_half_mean(v) == pytest.approx(0.3, abs=0.01)  # ... the shorth is not
    assert shortest_half_mean(np.array([2.0])) == 2.0
    with pytest.raises(ValueError, match="at least one value"):
        shortest_half_mean(np.array([]))


def test_lowest_gaps_of_a_touching_lattice_are_zero():
    xy = _hex(12, 12, 20.0)
    r = np.full(len(xy), 10.0)
    g = lowest_gaps(xy[:, 0], xy[:, 1], r, reach=3.0)
    assert len(g) == len(xy)  # one per disk (a lattice has ~3 touching pairs per disk)
    assert np.allclose(g, 0.0, atol=1e-9)
    # disks 1 px smaller: every touching pair is 2 px apart
    g = lowest_gaps(xy[:, 0], xy[:, 1], r - 1.0, reach=3.0)
    assert np.allclose(g, 2.0, atol=1e-9)
    # nothing within reach: no gaps
    assert len(lowest_gaps(xy[:, 0], xy[:, 1], r - 3.0, reach=3.0)) == 0


def _touching():
    """A hexagonal packing of touching disks of radius 10 px: centres (N, 2), radii (N,)."""
    xy = _hex(14, 14, 20.0)
    return xy, np.full(len(xy), 10.0)


def test_contacts_overrule_fits_that_are_alike_but_all_wrong():
    """The steepest edge 1.5 px inside every silhouette, the rim fits all 0.8 px short.

    The fits' radii are as consistent as the steepest ones, but with them the
    touching pairs are 1.6 px apart: the contacts' offset (1.5 px) is used.
    """
    rng = np.random.default_rng(2)
    xy, r = _touching()
    steep = r - 1.5 + 0.02 * rng.standard_normal(len(r))
    fit = r - 0.8 + 0.02 * rng.standard_normal(len(r))
    out = contact_outline(xy[:, 0], xy[:, 1], steep, fit, sigma=1.3)
    assert out is not None and out.used
    assert out.offset_px == pytest.approx(1.5, abs=0.02)
    assert out.fit_pile_px == pytest.approx(1.6, abs=0.05)
    assert out.fit_offset_px == pytest.approx(0.7, abs=0.02)


def test_contacts_overrule_fits_that_make_the_disks_overlap_however_far_off():
    """The rim fits 6.9 px too large, 4.6 σ: their touching pairs overlap by 13.8 px.

    Found by a random sweep of looks (unchamfered disks, 1200 dpi, a 4.9 px
    blur measured as 3.6 px: ρ +0.088 from the fits). Beyond the agreement
    window the contacts were not believed; hard disks cannot overlap, so the
    common offset, whose touching pairs just touch, is taken. Fits as far off
    the other way (disks apart) stay outside the window: not taken.
    """
    rng = np.random.default_rng(5)
    xy, r = _touching()
    steep = r + 0.5 + 0.05 * rng.standard_normal(len(r))
    big = r + 6.9 + 0.05 * rng.standard_normal(len(r))
    out = contact_outline(xy[:, 0], xy[:, 1], steep, big, sigma=1.5)
    assert out is not None and out.used
    assert abs(out.offset_px - out.fit_offset_px) > config.CONTACT_AGREE_SIGMAS * 1.5
    assert out.offset_px == pytest.approx(-0.5, abs=0.03)
    assert out.fit_pile_px == pytest.approx(-13.8, abs=0.1)
    small = r - 6.9 + 0.05 * rng.standard_normal(len(r))
    out = contact_outline(xy[:, 0], xy[:, 1], steep, small, sigma=1.5)
    assert out is not None and not out.used


def test_contacts_overrule_alike_wrong_fits_twice_as_sharp():
    """Fits alike but 0.7 px short, their pile 2.2 times as sharp as the common offset's.

    An evenly lit 0.2 mm ramp (found by switching off the lamp asymmetry):
    common-offset spread 0.36 px, the fits' 0.17 px, their pile 9 spreads off
    zero; at most twice as wide, the contacts were refused and ρ came out
    −0.031. Up to three times is taken (disks held apart at equal gaps give
    6-12 times, and are still refused: the test below).
    """
    rng = np.random.default_rng(4)
    xy, r = _touching()
    steep = r - 1.4 + 0.25 * rng.standard_normal(len(r))
    fit = r - 0.7 + 0.11 * rng.standard_normal(len(r))
    out = contact_outline(xy[:, 0], xy[:, 1], steep, fit, sigma=1.5)
    assert out is not None
    assert 2.0 < out.spread_px / out.fit_spread_px <= config.CONTACT_OFF_ZERO_RATIO
    assert abs(out.fit_pile_px) > config.CONTACT_FIT_OFF_SPREADS * out.fit_spread_px
    assert out.used and out.offset_px == pytest.approx(1.4, abs=0.15)


def test_contacts_leave_right_fits_of_rims_that_differ_alone():
    """Rim widths drawn per disk (steepest edge 2.4-4.7 px inside), the fits right.

    With one common offset the touching pairs spread over px; with the fits'
    radii they touch: the fits stand.
    """
    rng = np.random.default_rng(3)
    xy, r = _touching()
    steep = r - rng.uniform(2.4, 4.7, len(r))
    fit = r + 0.03 * rng.standard_normal(len(r))
    out = contact_outline(xy[:, 0], xy[:, 1], steep, fit, sigma=1.3)
    assert out is not None and not out.used
    assert out.spread_px > 3 * out.fit_spread_px
    assert abs(out.fit_pile_px) < 0.05


def test_no_contacts_no_contact_outline():
    """Disks 4 px apart at random (a loose layer): the lowest gaps spread, nothing is used."""
    rng = np.random.default_rng(4)
    xy = _hex(14, 14, 20.0) + rng.uniform(-2.0, 2.0, (196, 2))
    r = np.full(len(xy), 7.0)  # gaps of 6 ± 3 px
    steep = r - 1.0 + 0.02 * rng.standard_normal(len(r))
    fit = r + 0.02 * rng.standard_normal(len(r))
    out = contact_outline(xy[:, 0], xy[:, 1], steep, fit, sigma=1.3)
    assert out is not None and not out.used
    assert out.spread_px > config.CONTACT_SPREAD_SIGMAS * 1.3  # no pile: the gaps spread
    # too few disks: no verdict
    assert contact_outline(xy[:10, 0], xy[:10, 1], steep[:10], fit[:10], 1.3) is None
    assert contact_outline(xy[:, 0], xy[:, 1], steep, fit, float("nan")) is None
    with pytest.raises(ValueError, match="1-D arrays of one length"):
        contact_outline(xy[:, 0], xy[:, 1], steep[:-1], fit, 1.3)
    assert contact_outline(xy[:, 0], xy[:, 1], steep, fit, None) is None
    bad = steep.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="must be finite"):
        contact_outline(xy[:, 0], xy[:, 1], bad, fit, 1.3)
    assert len(lowest_gaps(np.zeros(1), np.zeros(1), np.ones(1), 3.0)) == 0


def _narrow_ring_scan(seed, keep=1.0):
    """A 720 px scan of 4 mm disks whose dark chamfer ring is 0.05 mm (1.2 px) wide."""
    pk = dense_packing(34.0, 34.0, 4.0, 0.82, seed=seed)
    if keep < 1.0:
        pk = pk.sample(frac=keep, random_state=seed).reset_index(drop=True)
    style = replace(ScanStyle(), rim_profile="flat", rim_width_mm=(0.05, 0.05))
    return render_scan(pk, (720, 720), dpi=600, origin_mm=(2.0, 2.0), seed=seed + 1,
                       style=style)


def _rho_bias(det, truth, img):
    reg = default_scan_region(truth, img.shape, 2.0 * float(truth.r_px.median()))
    return scan_packing_fraction(det, reg) - scan_packing_fraction(truth, reg)


def test_a_rim_as_narrow_as_the_blur_is_read_from_the_contacts():
    """A 0.05 mm flat ring at blur σ ≈ 1.2 px reads as one blurred step with a larger σ.

    The rim fits alone put the radii ~0.45 px short (ρ −0.017 in the looks
    benchmark); the touching pairs put them right (|ρ bias| ≤ 0.002), and
    the sidecar says so, with a warning naming ``--outline rim``.
    """
    img, truth = _narrow_ring_scan(41)
    auto = detect_disks(img, 600, 4.0)
    rim = detect_disks(img, 600, 4.0, outline="rim")
    m_auto = score_detection(auto, truth, 0.3 * float(truth.r_px.median()))
    m_rim = score_detection(rim, truth, 0.3 * float(truth.r_px.median()))
    assert m_auto["recall"] == m_rim["recall"] == 1.0 and m_auto["false"] == 0
    p = auto.attrs["params"]
    assert p["outline"] == "auto" and p["outline_source"] == "contacts"
    assert rim.attrs["params"]["outline_source"] == "rim fits"
    assert m_rim["dr"].mean() < -0.25, m_rim["dr"].mean()  # the rim fits' known failure
    assert abs(m_auto["dr"].mean()) < 0.05, m_auto["dr"].mean()
    assert abs(_rho_bias(auto, truth, img)) <= 0.002
    # the centres are the rim-independent steepest-edge fits either way
    assert np.allclose(auto[["x_px", "y_px"]], rim[["x_px", "y_px"]])
    _, info = measure_scan(img, dpi=600, diameter_mm=4.0, region_mm=(4.0, 26.0, 4.0, 26.0))
    assert info["detector"]["outline_source"] == "contacts"
    assert any("--outline rim" in w for w in info["warnings"]), info["warnings"]
    # no ρ reported (the default region, 3 d from the border, holds 2 disk centres):
    # no ρ to compare either
    _, small = measure_scan(img, dpi=600, diameter_mm=4.0)
    assert small["packing_fraction"] is None
    assert not any("--outline rim" in w for w in small["warnings"]), small["warnings"]


def test_a_packing_with_few_contacts_still_reads_them():
    """Two disks in five taken away at random: ~0.6 touching pairs per disk are left.

    The shortest half of the lowest gaps is still the touching pairs' pile,
    so the contacts still give the outline, and still right.
    """
    img, truth = _narrow_ring_scan(42, keep=0.6)
    det = detect_disks(img, 600, 4.0)
    assert det.attrs["params"]["outline_source"] == "contacts"
    assert abs(_rho_bias(det, truth, img)) <= 0.002


def test_a_packing_without_contacts_keeps_the_rim_fits():
    """4 mm disks on the sites of a 4.4 mm packing: every gap ≥ 0.4 mm (9 px), no pile."""
    pk = dense_packing(34.0, 34.0, 4.4, 0.82, seed=43).assign(d_mm=4.0)
    style = replace(ScanStyle(), rim_profile="flat", rim_width_mm=(0.2, 0.2))
    img, truth = render_scan(pk, (720, 720), dpi=600, origin_mm=(2.0, 2.0), seed=44,
                             style=style)
    det = detect_disks(img, 600, 4.0)
    assert det.attrs["params"]["outline_source"] == "rim fits"
    m = score_detection(det, truth, 0.3 * float(truth.r_px.median()))
    assert m["recall"] == 1.0 and m["false"] == 0
    assert abs(m["dr"].mean()) < 0.05, m["dr"].mean()


def _hex_packing(spacing_mm, d_mm, n=12):
    """A hexagonal lattice of ``d_mm`` disks at ``spacing_mm`` (a template when spacing > d)."""
    pts = [((i + 0.5 * (j % 2)) * spacing_mm, j * spacing_mm * np.sqrt(3) / 2)
           for j in range(n) for i in range(n)]
    return pd.DataFrame({"x_mm": [p[0] for p in pts], "y_mm": [p[1] for p in pts],
                         "d_mm": d_mm})


def test_disks_held_apart_at_equal_gaps_keep_the_rim_fits():
    """Default-look disks (rim widths drawn per disk) on a lattice with 0.1 mm gaps.

    With the fits' radii the gaps pile up at 0.1 mm (2.4 px), sharply, off
    zero; with one common offset they spread (the rims differ), so the fits
    are not overruled (they were, by the off-zero rule alone: radii +0.75 px,
    ρ +0.028).
    """
    pk = _hex_packing(4.1, 4.0)
    img, truth = render_scan(pk, (720, 720), dpi=600, origin_mm=(2.0, 2.0), seed=5,
                             style=ScanStyle())
    det = detect_disks(img, 600, 4.0)
    p = det.attrs["params"]
    assert p["outline_source"] == "rim fits"
    assert p["contact_spread_px"] > config.CONTACT_OFF_ZERO_RATIO * p["rim_fit_spread_px"]
    m = score_detection(det, truth, 0.3 * float(truth.r_px.median()))
    assert m["recall"] == 1.0 and m["false"] == 0
    assert abs(m["dr"].mean()) < 0.05, m["dr"].mean()


def test_outline_option_is_checked():
    img = np.zeros((300, 300), np.uint8)
    with pytest.raises(ValueError, match="outline must be 'auto' or 'rim', got 'contacts'"):
        detect_disks(img, 600, 4.0, outline="contacts")
