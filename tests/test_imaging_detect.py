"""Disk detection (imaging.detect, compare.regions) against exact synthetic truth."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from compare.detection_table import DETECTION_COLUMNS
from compare.packing import packing_fraction
from compare.regions import default_scan_region, parse_region, scan_packing_fraction
from imaging import config
from imaging._rim_kernel import (
    CENS_ABOVE,
    CENS_NONE,
    PDF_TABLE,
    PHI_TABLE,
    RIM_FLAT,
    _rim_fit,
    _rim_model,
)
from imaging.dense_packing import dense_packing
from imaging.detect import detect_disks, estimate_diameter, locate_file, read_scan
from imaging.missed_disks import deepest_points
from imaging.refine import _common_centre_shift, saturation_level
from imaging.scanfile import check_gamma, linearize, tone_full_scale
from imaging.synthetic import ScanStyle, render_scan
from imaging.truth_match import score_detection

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "scans"
MANIFEST = json.loads((FIXTURES / "manifest.json").read_text())


def match(det: pd.DataFrame, truth: pd.DataFrame):
    """Recall, false detections, errors (px) of `det` against the non-cut truth disks."""
    return score_detection(det, truth, 0.3 * float(truth.r_px.median()))


def fixture(stem):
    e = MANIFEST[stem]
    truth = pd.read_csv(FIXTURES / f"{stem}.truth.csv")
    return FIXTURES / f"{stem}.png", truth, e


@pytest.fixture(scope="module")
def demo():
    path, truth, e = fixture("demo_4mm_600dpi")
    return read_scan(path), truth, e


# ---------------------------------------------------------------------------
# accuracy on the fixtures (default realism: chamfered rims, one-sided lamp)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("stem", sorted(MANIFEST))
def test_fixture_recall_false_and_accuracy(stem):
    path, truth, e = fixture(stem)
    det = locate_file(path, dpi=e["dpi"], diameter_mm=e["diameter_mm"])
    assert list(det.columns) == list(DETECTION_COLUMNS)
    m = match(det, truth)
    assert m["recall"] >= 0.995 and m["false"] == 0, m
    # benchmark targets 0.05 px and 0.1 px, a little looser on these few disks:
    # the centre and the OUTER edge of the chamfer ring, not the face edge
    # (which lies 2.4-4.7 px inside at 600 dpi)
    assert m["rmse"] <= 0.06, m
    assert abs(m["dr"].mean()) <= 0.12, m
    assert np.all(np.isfinite(det[list(DETECTION_COLUMNS[:-1])].to_numpy()))
    assert det.score.between(0, 1).all()


def test_no_chamfer_meets_the_benchmark_targets():
    """Without the chamfer the edge is a blurred step: centre RMSE ≤ 0.05 px, |bias| ≤ 0.1 px."""
    pk = dense_packing(34.0, 34.0, 4.0, 0.84, seed=21)
    style = ScanStyle(rim_depth=(0.0, 0.0))
    img, truth = render_scan(pk, (720, 720), dpi=600, origin_mm=(2.0, 2.0), seed=5, style=style)
    det = detect_disks(img, 600, 4.0, first_pass=True)
    m = match(det, truth)
    assert m["recall"] == 1.0 and m["false"] == 0
    assert m["rmse"] <= 0.05 and abs(m["dr"].mean()) <= 0.1, m
    # the refinement is what makes it accurate: first pass ~1 px
    full = truth[~truth.cut]
    d0, _ = cKDTree(det[["x0_px", "y0_px"]].to_numpy()).query(full[["x_px", "y_px"]].to_numpy())
    assert np.sqrt(np.mean(d0**2)) > 5 * m["rmse"]


@pytest.mark.parametrize("width_mm", [0.10, 0.20])
def test_outer_edge_of_a_flat_chamfer_ring(width_mm):
    """A flat dark ring of known width at the rim: the radius is the ring's outer edge."""
    pk = dense_packing(30.0, 30.0, 5.0, 0.82, seed=22)
    style = ScanStyle(rim_width_mm=(width_mm, width_mm), rim_depth=(0.8, 0.8))
    img, truth = render_scan(pk, (640, 640), dpi=600, origin_mm=(2.0, 2.0), seed=6, style=style)
    det = detect_disks(img, 600, 5.0)
    m = match(det, truth)
    assert m["recall"] == 1.0 and m["false"] == 0
    ring_px = width_mm * 600 / 25.4
    # the face edge would be ring_px (2.4 or 4.7 px) inside; the outer edge within 0.12 px
    assert abs(m["dr"].mean()) <= 0.12 < 0.1 * ring_px + 0.12, m
    assert m["rmse"] <= 0.08, m


@pytest.mark.parametrize("profile, tol_px", [("flat", 0.06), ("ramp", 0.1)])
def test_outline_of_a_wide_chamfer(profile, tol_px):
    """A 0.3 mm chamfer: the radius is the outer silhouette.

    ``flat``: a dark ring whose face edge lies 7 px inside; every disk is found
    (the face edge alone lies outside the radius window), and the mean radius is
    within 0.06 px of the truth's geometric circles (|ρ bias| ≤ 0.002 needs
    ≤ ~0.05 px at r = 47 px; a little looser on these ~40 disks). ``ramp``: a
    rounded edge darkening over 7 px, whose steepest point lies ~1.7 px inside;
    a flat-ring model cannot describe it at most blur σ (its fits do not
    converge), and that family then loses the image's rim-family choice
    instead of leaving the scan without any outline correction.
    """
    style = ScanStyle(rim_profile=profile, rim_width_mm=(0.3, 0.3))
    pk = dense_packing(34.0, 34.0, 4.0, 0.82, seed=23)
    img, truth = render_scan(pk, (720, 720), dpi=600, origin_mm=(2.0, 2.0), seed=7, style=style)
    det = detect_disks(img, 600, 4.0)
    m = match(det, truth)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    assert abs(m["dr"].mean()) <= tol_px, m["dr"].mean()


def _scan_and_detect(side_mm, d_mm, packing_seed, side_px, dpi, seed, style=None, origin=0.5):
    """Render a dense packing of ``d_mm`` disks on ``side_mm`` (or (side_mm, ρ); ρ 0.82
    by default) at ``dpi``, the image ``side_px`` square from ``origin`` mm, and detect it.

    Returns (detections, match against the truth).
    """
    side, phi = side_mm if isinstance(side_mm, tuple) else (side_mm, 0.82)
    pk = dense_packing(side, side, d_mm, phi, seed=packing_seed)
    img, truth = render_scan(pk, (side_px, side_px), dpi=dpi, origin_mm=(origin, origin),
                             seed=seed, style=style)
    det = detect_disks(img, dpi, d_mm)
    return det, match(det, truth)


def test_neighbours_light_does_not_widen_the_outline():
    """Blur σ = 2 px in a dense packing: rays beyond the rim stop before a neighbour's light.

    The blurred faces and rims of touching neighbours reach into the profile
    beyond each rim. Taken for the disk's own, they bias this scan's mean
    radius by -0.32 px (ρ by -0.011); cut where the neighbours' light begins,
    the mean radius is within 0.2 px of the truth (-0.12 px; the looks
    benchmark, with twice the disks, gives -0.02 px at this blur).
    """
    _, m = _scan_and_detect((46.0, 0.84), 4.0, 25, 1000, 600, 9,
                            ScanStyle(blur_mm=2.0 * 25.4 / 600), origin=2.0)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    assert abs(m["dr"].mean()) <= 0.2, m["dr"].mean()


def test_outline_at_1200_dpi():
    """A 1200-dpi scan: the blur (σ = 2.4 px) keeps each disk's own edge bright 1.5 px out.

    The rim profiles' neighbour test once required the profile to be dark
    from 1.5 px beyond the steepest edge, which no ray of this scan passes:
    the scan kept its face-edge radii, 7 px (the chamfer ring) short, and
    ρ was 0.11 low. The distance is now widened until the profiles are
    measured: the mean radius is within 0.1 px (0.002 mm) of the truth.
    """
    _, m = _scan_and_detect(22.0, 4.0, 26, 1000, 1200, 10)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    assert abs(m["dr"].mean()) <= 0.1, m["dr"].mean()


def test_outline_at_2400_dpi():
    """At 2400 dpi the optics' 0.05 mm blur is 4.7 px: σ is searched up to 0.1 mm, not 4 px.

    With σ capped at 4 px the rim fits took the excess blur for a narrower
    ring and left the radii 1.6 px (0.017 mm) short; the mean radius is now
    within 0.2 px (0.002 mm).
    """
    _, m = _scan_and_detect(17.0, 4.0, 27, 1500, 2400, 11)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    assert abs(m["dr"].mean()) <= 0.2, m["dr"].mean()


def test_outline_of_a_saturated_bright_bevel():
    """A polished 0.3 mm bevel brighter than the scanner's range: 12 % of the pixels at 255.

    The blurred bevel→background drop is cut flat at 255, and fitted as a
    value the cut corner reads as a dark shelf outside the rim: radii +1.37 px
    (ρ +0.05). With the saturated samples taken as lower bounds on the light
    (a censored fit), the mean radius is within 0.15 px of the truth.
    """
    style = ScanStyle(rim_profile="bright", rim_width_mm=(0.3, 0.3))
    pk = dense_packing(46.0, 46.0, 4.0, 0.82, seed=27)
    img, truth = render_scan(pk, (1000, 1000), dpi=600, origin_mm=(2.0, 2.0), seed=11,
                             style=style)
    assert (img == 255).mean() > 0.05  # the case: the scan saturates
    m = match(detect_disks(img, 600, 4.0), truth)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    assert abs(m["dr"].mean()) <= 0.15, m["dr"].mean()


def test_rim_model_without_a_solution_leaves_finite_residuals():
    """The segment pushed so far inside the window that the face level has no sample.

    The level solve is singular there; the residuals it leaves are what the
    Levenberg–Marquardt's finite differences read next. Left unwritten, they
    were whatever the memory held, and once in CI a NaN that made
    numpy.linalg.solve raise inside the outline fit.
    """
    u = np.arange(-4.0, 12.0, 0.5)
    p = np.where(u < 0.0, 200.0, 20.0)
    resid = np.full(len(u), np.nan)
    ss = _rim_model(u, p, len(u), -9.8, 0.0, 0.3, RIM_FLAT, np.zeros(4), PHI_TABLE, PDF_TABLE,
                    resid, np.empty((len(u), 4)), np.zeros(len(u), np.int64), 0)
    assert ss >= 1e299 and np.all(np.isfinite(resid))


def test_common_centre_shift_recovers_the_lamp_offset():
    """Sector silhouettes δ_k − c·n(θ) of disks with their own widths δ_k: the fit returns −c.

    Noise 0.05 px, a fifth of the disk-sectors unfitted, two wild fits.
    """
    rng = np.random.default_rng(5)
    c = np.array([0.06, -0.04])  # px: the centres' common error
    n_disks = 60
    delta = rng.uniform(1.0, 4.0, n_disks)  # each disk's own rim width (px)

    def fit_sector(th):
        theta = 0.5 * (th[0] + th[1])
        out = np.zeros((n_disks, 8))
        out[:, 0] = delta - c @ [np.cos(theta), np.sin(theta)] + rng.normal(0, 0.05, n_disks)
        out[:, 4] = rng.random(n_disks) < 0.2  # status 1: not fitted
        out[:2, 0] += 5.0  # wild fits
        return out

    shift = _common_centre_shift(fit_sector)
    assert shift is not None
    assert np.allclose(shift, -c, atol=0.01), shift
    # too few disks with enough sectors: no measure
    assert _common_centre_shift(lambda th: np.column_stack([np.zeros((3, 4)), np.ones(3),
                                                            np.zeros((3, 3))])) is None


def test_lamp_offset_removed_from_flat_rim_centres():
    """A one-sided lamp brightens the flat chamfer ring on one side of every disk.

    The steepest edges move there, and every fitted centre by the same
    0.06 px towards the lamp; measured on the sample disks' rims in sectors,
    that common error is taken out: the mean centre error is under 0.02 px
    and the centre RMSE under 0.05 px.
    """
    _, m = _scan_and_detect(46.0, 4.0, 29, 1000, 600, 13, ScanStyle(rim_width_mm=(0.1, 0.1)),
                            origin=2.0)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    assert np.hypot(m["dx"].mean(), m["dy"].mean()) < 0.02, (m["dx"].mean(), m["dy"].mean())
    assert np.sqrt(np.mean(m["dx"] ** 2 + m["dy"] ** 2)) < 0.05


def test_a_candidate_far_from_its_disk_is_refined_again():
    """A disk in plain view between six touching neighbours that no pass's circle hit.

    The Hough pass missed it and the second pass's candidate (the deepest
    point of its disk-material region) lay 18 px from its centre: refined
    from there it reached the disk, but kept 22 of 128 rays, took its
    neighbours' light for the background and scored 0.10. Refined once more
    from where it went, it keeps 56 rays and scores 0.79: recall 1.0.
    """
    px_per_mm = 600 / 25.4
    pk = dense_packing(1500 / px_per_mm + 8.0, 1500 / px_per_mm + 8.0, 4.0, 0.82, seed=3)
    style = ScanStyle(rim_profile="bright", rim_width_mm=(0.05, 0.05))
    img, truth = render_scan(pk, (1500, 1500), dpi=600, origin_mm=(4.0, 4.0), seed=4,
                             style=style)
    m = match(detect_disks(img, 600, 4.0), truth)
    assert m["recall"] == 1.0 and m["false"] == 0, m


def _swept_scene(side_px, dpi, d_mm, phi, seed, **style):
    """A scan of the random sweep of looks that found a failure: (image, truth).

    A ``side_px`` square at ``dpi`` of a ``dense_packing`` of ``d_mm`` disks at
    ``phi`` (seed ``seed``), one diameter of it beyond every border, rendered
    with seed + 1 and ``ScanStyle(**style)``.
    """
    px_per_mm = dpi / 25.4
    pk = dense_packing(side_px / px_per_mm + 2 * d_mm, side_px / px_per_mm + 2 * d_mm, d_mm,
                       phi, seed=seed)
    return render_scan(pk, (side_px, side_px), dpi=dpi, origin_mm=(d_mm, d_mm), seed=seed + 1,
                       style=ScanStyle(**style))


def test_deepest_points_split_touching_disks():
    """Three touching disks in one region of disk material: a candidate for each.

    Its deepest point is where they meet (the blur closes the gap between
    them), no disk's centre; the deepest points a radius from it lie within
    0.2 r of the three centres. A lone disk gives one point, at its centre.
    """
    r = 12.0
    centres = [(40.0, 40.0), (64.0, 40.0), (52.0, 40.0 + 24.0 * math.sqrt(3) / 2)]
    mask = np.zeros((100, 100), np.uint8)
    for x, y in centres:
        cv2.circle(mask, (round(x), round(y)), round(r), 255, -1)
    hub = np.array(centres, dtype=np.int32).reshape(-1, 1, 2)
    cv2.fillPoly(mask, [hub], 255)
    dt = cv2.distanceTransform(mask, cv2.DIST_L2, 5)
    pts = deepest_points(dt, dt >= 0.6 * r, r)  # (row, column)
    for x, y in centres:
        assert np.hypot(pts[:, 1] - x, pts[:, 0] - y).min() <= 0.2 * r, (x, y, pts)
    one = np.zeros((100, 100), np.uint8)
    cv2.circle(one, (50, 50), round(r), 255, -1)
    dt = cv2.distanceTransform(one, cv2.DIST_L2, 5)
    pts = deepest_points(dt, dt >= 0.6 * r, r)
    assert len(pts) == 1 and np.hypot(pts[0, 0] - 50, pts[0, 1] - 50) <= 1.0, pts


def test_second_pass_finds_three_touching_disks_the_hough_pass_missed():
    """A blurred, noisy JPEG of unchamfered dark-look disks (found by a random sweep of looks).

    The Hough pass missed three touching disks in plain view; the second pass
    took one candidate at the deepest point of their shared region, between
    them, whose refinement failed: recall 0.982 and no hole listed. With a
    candidate at each deepest point a radius from the deeper ones, all found.
    """
    img, truth = _swept_scene(1322, 600, 4.0, 0.79724888, 344550, face_sd=0.07755382,
                              rim_width_mm=(0.10562672, 0.13531055), vignetting=0.24072938,
                              scan_drift=0.05752312, blur_mm=0.08819356, read_noise=5.23595612,
                              polarity="dark", rim_profile="none", jpeg_quality=50)
    m = match(detect_disks(img, 600, 4.0), truth)
    assert m["recall"] == 1.0 and m["false"] == 0, m


def test_a_missed_disk_refined_alone_takes_the_scans_rim_offset():
    """A fill-in candidate refined in a batch of one keeps the silhouette offset of its peers.

    Dark-look disks with chamfer rings of 0.22-0.32 mm (7-10 px at 800 dpi)
    and 2.1 px of blur (found by a random sweep of looks): the Hough pass
    missed one disk in plain view. Refined alone, too few disks to measure the
    rims on, its radius stayed at the face edge, 0.84 r, and the radius window
    rejected it (listed as a hole). With the first pass's median offset, found.
    """
    img, truth = _swept_scene(1322, 800, 3.0, 0.76217632, 70638, face_sd=0.17339459,
                              rim_width_mm=(0.21717269, 0.31526177), vignetting=0.03444633,
                              scan_drift=0.05098576, blur_mm=0.08837129, read_noise=1.36912500,
                              polarity="dark", texture_kind="brushed", jpeg_quality=84)
    m = match(detect_disks(img, 800, 3.0), truth)
    assert m["recall"] == 1.0 and m["false"] == 0, m


def test_a_blurred_crystal_at_300_dpi_is_found_whole_and_nothing_between():
    """Bright-bevel 4 mm disks at 300 dpi with 2.5 px of blur (found by a random sweep).

    In the crystalline patches the blur fills the gaps: the Hough pass and the
    fill-in miss a third of the disks, and the second pass finds them, but the
    rim fits put their radii 2.5 px (0.11 r) out, so the radius window rejected
    67 of them (recall 0.67, ρ −0.27); the contacts set the radii later. Judged
    on the steepest edge as well, they are kept; and two second-pass circles of
    score 0.03-0.05 between the disks, 1.1 r from them, go (hard disks cannot
    overlap so): recall 1.0, no false detection.
    """
    img, truth = _swept_scene(661, 300, 4.0, 0.82446669, 443697, face_sd=0.09903998,
                              rim_width_mm=(0.14297024, 0.19767854), vignetting=0.34910603,
                              scan_drift=0.11298357, blur_mm=0.20826276, read_noise=4.61410372,
                              rim_profile="bright")
    det = detect_disks(img, 300, 4.0)
    m = match(det, truth)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    xy = det[["x_px", "y_px"]].to_numpy()  # no two circles overlap by 20 % of d
    assert cKDTree(xy).query(xy, k=2)[0][:, 1].min() >= 0.8 * 4.0 * 300 / 25.4


def test_bright_bevels_under_an_even_lamp_are_bright_disks():
    """Polished bevels, 0.2 mm, lit evenly (no lamp asymmetry): the bevels saturate all round.

    Where the Hough pass took a bevel's inner edge (0.85 r), the one level the
    polarity test read at 1.08 r lay on the bevel, brighter than the face: the
    disks were read as dark, and 29-70 % of them were lost. Judged from the
    darkest and brightest levels beyond the rim, they are bright: all found.
    """
    img, truth = _swept_scene(800, 600, 4.0, 0.82, 2024, rim_profile="bright",
                              rim_width_mm=(0.2, 0.2), lamp_asymmetry=0.0)
    det = detect_disks(img, 600, 4.0)
    assert det.attrs["params"]["polarity"] == "bright"
    m = match(det, truth)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    # the same scan inverted is dark disks on a bright ground
    dark = detect_disks(255 - img, 600, 4.0)
    assert dark.attrs["params"]["polarity"] == "dark"
    assert match(dark, truth)["recall"] == 1.0


def test_saturation_level_needs_a_pile_up():
    """The largest level is a saturation only when pixels pile up at it."""
    rng = np.random.default_rng(3)
    img = rng.normal(120.0, 20.0, (400, 400)).clip(0, 255).astype(np.uint8)
    assert saturation_level(img) == np.inf  # a few pixels at the top of a noise tail
    img[:40, :40] = 255  # 1 % of the image at the top level
    assert saturation_level(img) == 255.0
    assert saturation_level(img.astype(np.float32) / 255.0) == 1.0
    assert saturation_level(np.zeros((0, 0))) == np.inf


def test_censored_rim_fit_recovers_a_clipped_edge():
    """A blurred step from 1.6 to 0 clipped at 1.0: as bounds the clipped samples give the edge.

    Fitted as values (σ = 1.3 px given), the face level comes out at the clip
    and the edge 0.2 px inside, with a spike of a segment making up the
    corner; as lower bounds, the face level is 1.6 and the edge within 0.05 px.
    """
    u = np.arange(-4.0, 14.0, 0.5)
    true = 1.6 * 0.5 * np.array([math.erfc((x - 0.0) / (1.3 * math.sqrt(2))) for x in u])
    p = np.minimum(true, 1.0)
    cens = np.where(p >= 1.0, CENS_ABOVE, CENS_NONE).astype(np.int64)
    args = (u, p, len(u), 4.0, 0.0, 4.0, 1.3, 1.3, RIM_FLAT, 12, PHI_TABLE, PDF_TABLE)
    as_values = _rim_fit(*args, np.zeros(len(u), np.int64), 0)
    as_bounds = _rim_fit(*args, cens, int((cens != CENS_NONE).sum()))

    def edge(fit):  # the outer end of a segment that is material, as measure_rims reads it
        seg = max(fit[5], fit[6]) - fit[3] > 0.04 * (fit[4] - fit[3])
        return fit[0] + (fit[1] if seg else 0.0)

    assert as_values[4] < 1.1 and abs(edge(as_values)) > 0.1, as_values
    assert abs(as_bounds[4] - 1.6) <= 0.03 and abs(edge(as_bounds)) <= 0.05, as_bounds


def test_linearize_inverts_a_tone_curve():
    """Levels stored as 255 (linear / 255)^(1/2.2), as in imaging.synthetic: linearize undoes it."""
    lin = np.linspace(0.0, 255.0, 1001)
    enc = 255.0 * (lin / 255.0) ** (1 / 2.2)
    assert np.allclose(linearize(enc, 2.2, 255.0), lin, atol=1e-9)
    lut = linearize(np.arange(256, dtype=np.uint8), 2.2, tone_full_scale(np.zeros(1, np.uint8)))
    assert lut.dtype == np.float32 and lut[0] == 0 and lut[255] == 255 and np.all(np.diff(lut) > 0)
    assert linearize(enc, 1.0, 255.0) is enc
    for bad in (0, 10, True, "srgb", float("nan"), None):
        with pytest.raises(ValueError, match="gamma must be a number"):
            check_gamma(bad)


def test_outline_of_a_gamma_encoded_scan():
    """Blur is linear in intensity: a 2.2-encoded scan's rims fit only once linearized.

    Unchamfered disks, levels stored as (linear)^(1/2.2). The rim fits alone
    (the contacts never believed): read as linear, the encoded edge's bright
    foot outside the disk reads as a rim segment (radii ~0.7-1.3 px too
    large); with ``gamma=2.2`` the radii are right. With the contacts (the
    default) the packing's touching pairs contradict the too-large radii and
    give them right whatever the tone curve. The disks are found on the stored
    levels either way, the same ones (here the encoding's brighter gaps
    between touching disks hide 2 of them from the first pass: recall 0.96,
    1.0 on the linear scan).
    """
    pk = dense_packing(34.0, 34.0, 4.0, 0.82, seed=28)
    style = ScanStyle(rim_profile="none", gamma=2.2)
    img, truth = render_scan(pk, (720, 720), dpi=600, origin_mm=(2.0, 2.0), seed=12, style=style)
    default_det = detect_disks(img, 600, 4.0)
    default = match(default_det, truth)
    assert default_det.attrs["params"]["outline_source"] == "contacts"
    assert abs(default["dr"].mean()) <= 0.1, default["dr"].mean()
    raw_det = detect_disks(img, 600, 4.0, outline="rim")  # the rim fits alone
    raw = match(raw_det, truth)
    told_det = detect_disks(img, 600, 4.0, gamma=2.2, outline="rim")
    told = match(told_det, truth)
    for det in (raw_det, told_det):
        assert det.attrs["params"]["outline_source"] == "rim fits"
    assert raw["recall"] == told["recall"] == default["recall"] >= 0.95
    assert told["false"] == raw["false"] == default["false"] == 0
    assert raw["dr"].mean() > 0.5, raw["dr"].mean()
    assert abs(told["dr"].mean()) <= 0.1, told["dr"].mean()
    assert told_det.attrs["params"]["gamma"] == 2.2


def test_outline_at_3600_dpi():
    """At 3600 dpi (blur 0.05 mm = 7 px) the disk's own edge is bright for ~10 px beyond
    its steepest point: the ray test's distance grows with the blur searched.

    Capped at 6 px, no ray passed, σ was not measured and the radii stayed at
    the face edge, 21 px inside; now σ is the optics' (7.1 px, within 15 %)
    and the mean radius within 1 px (0.007 mm, 0.35 % of r).
    """
    det, m = _scan_and_detect(20.0, 4.0, 31, 2400, 3600, 15)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    sigma = det.attrs["params"]["blur_sigma_px"]
    assert sigma is not None and abs(sigma / (0.05 * 3600 / 25.4) - 1) <= 0.15, sigma
    assert abs(m["dr"].mean()) <= 1.0, m["dr"].mean()


def test_outline_of_small_disks():
    """2 mm disks at 600 dpi: the 0.1-0.2 mm chamfer is 0.1-0.2 r, searched up to 0.33 mm.

    A rim window of 0.17 r (4 px) cut the wider rings short: radii 0.45 px small
    (ρ -0.029). Now within 0.15 px.
    """
    _, m = _scan_and_detect(30.0, 2.0, 30, 660, 600, 14, origin=1.0)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    assert abs(m["dr"].mean()) <= 0.15, m["dr"].mean()


def test_second_pass_in_a_blurred_unchamfered_packing():
    """Unchamfered disks blurred by 0.12 mm (2.8 px): the first pass misses ~13 % of them.

    The second pass looks for disk material above the background; taken as the
    median of what no accepted disk covers, that "background" was mostly missed
    disks (the blur fills the thin gaps), lay above the faces, and left them
    missed (recall 0.87). Bounded by the gap level measured beside the accepted
    disks, every disk is found, and nothing else.
    """
    _, m = _scan_and_detect(36.0, 4.0, 32, 800, 600, 32,
                            ScanStyle(rim_profile="none", blur_mm=0.12), origin=1.0)
    assert m["recall"] == 1.0 and m["false"] == 0, m


def test_unchamfered_disks_keep_the_flat_family():
    """Disks without a chamfer: a blurred step, which a very short ramp fits about as well.

    On profiles cut at the neighbours' light a short ramp fitted this scan's
    step 6 % better than a step; taken for a rounded edge, its end put the
    radii 0.38 px out (ρ +0.013). The ramp must win by 10 %: within 0.1 px.
    """
    _, m = _scan_and_detect(130.0, 4.0, 0, 3000, 600, 0, ScanStyle(rim_profile="none"),
                            origin=2.0)
    assert m["recall"] >= 0.999 and m["false"] == 0, m
    assert abs(m["dr"].mean()) <= 0.1, m["dr"].mean()


def _darkened_disk(factor):
    """A default-look scan with its most central disk's contrast x ``factor`` and a scratch
    across it; returns (image, truth, that disk's truth row)."""
    pk = dense_packing(34.0, 34.0, 4.0, 0.82, seed=3)
    img, truth = render_scan(pk, (720, 720), dpi=600, origin_mm=(2.0, 2.0), seed=5)
    full = truth[~truth.cut]
    c = full.iloc[int(np.argmin(np.hypot(full.x_px - 360, full.y_px - 360)))]
    yy, xx = np.mgrid[:720, :720]
    inside = np.hypot(xx - c.x_px, yy - c.y_px) <= c.r_px + 1.5
    bg = float(np.median(img[~inside & (img < 40)]))  # the gaps (faces are > 100)
    out = img.astype(float)
    out[inside] = bg + (out[inside] - bg) * factor
    a = (int(c.x_px - 1.2 * c.r_px), int(c.y_px - 0.3 * c.r_px))
    b = (int(c.x_px + 1.2 * c.r_px), int(c.y_px + 0.4 * c.r_px))
    cv2.line(out, a, b, bg, 2)
    return np.clip(out, 0, 255).astype(np.uint8), truth, c


def test_second_pass_finds_a_dark_scratched_disk():
    """A disk with 15 % of its peers' contrast and a scratch across it is found and doubtful.

    The first pass and the bright-blob fill-in miss it (its face lies below
    the Otsu threshold and its score, with the contrast factor, below
    MIN_SCORE); the second pass looks where no disk is but one fits in disk
    material (issue 13 item 3).
    """
    img, truth, c = _darkened_disk(0.15)
    det = detect_disks(img, 600, 4.0)
    m = match(det, truth)
    assert m["recall"] == 1.0 and m["false"] == 0, m
    dist = np.hypot(det.x_px - c.x_px, det.y_px - c.y_px)
    k = int(np.argmin(dist))
    # the centre to sub-pixel accuracy; the radius between the face edge and the
    # outline (its faint chamfer ring may go unmeasured: 0.1 r = 4.7 px)
    assert dist[k] <= 0.5 and abs(det.r_px[k] - c.r_px) <= 0.1 * c.r_px, det.iloc[k]
    assert k in det.attrs["doubtful"]  # for a person to check


def test_detection_mm_columns_and_sorting(demo):
    img, _truth, e = demo
    det = detect_disks(img, e["dpi"], e["diameter_mm"])
    mm = 25.4 / e["dpi"]
    np.testing.assert_allclose(det.x_mm, det.x_px * mm)
    np.testing.assert_allclose(det.y_mm, det.y_px * mm)
    np.testing.assert_allclose(det.d_mm, 2 * det.r_px * mm)
    assert det.y_px.is_monotonic_increasing or (np.diff(det.y_px) >= 0).all()
    assert det.attrs["params"]["polarity"] == "bright"


def test_edge_flag_marks_disks_at_the_border(demo):
    img, truth, e = demo
    det = detect_disks(img, e["dpi"], e["diameter_mm"])
    rows, cols = img.shape
    gap = np.minimum.reduce(
        [
            det.x_px - det.r_px + 0.5,
            det.y_px - det.r_px + 0.5,
            cols - 0.5 - det.x_px - det.r_px,
            rows - 0.5 - det.y_px - det.r_px,
        ]
    )
    assert (det.edge == (gap < config.EDGE_MARGIN_PX)).all()
    assert det.edge.any()
    # cut disks that are found are flagged, never reported as whole
    cut = truth[truth.cut]
    d, idx = cKDTree(det[["x_px", "y_px"]].to_numpy()).query(cut[["x_px", "y_px"]].to_numpy())
    found = d < 10
    assert found.sum() >= 0.5 * len(cut)
    assert det.edge.to_numpy()[idx[found]].all()


def test_diameter_estimated_when_not_given(demo):
    img, truth, e = demo
    d = estimate_diameter(img, e["dpi"])
    assert abs(d - e["diameter_mm"]) < 0.06  # within the ±0.05 mm tolerance + detection error
    det = detect_disks(img, e["dpi"])
    assert det.attrs["params"]["diameter_source"] == "estimated"
    assert match(det, truth)["recall"] >= 0.995


def test_dark_disks_found_without_being_told(tmp_path):
    path, truth, e = fixture("dark_5mm_600dpi")
    det = locate_file(path, dpi=e["dpi"], diameter_mm=e["diameter_mm"])
    assert det.attrs["params"]["polarity"] == "dark"
    assert match(det, truth)["recall"] == 1.0
    # forcing the wrong polarity is refused with a sentence naming it (it used
    # to find almost nothing; with thresholds relative to the image's own
    # candidates it would fit the disks' surroundings instead)
    with pytest.raises(ValueError, match="polarity 'bright' contradicts the image"):
        locate_file(path, dpi=e["dpi"], diameter_mm=e["diameter_mm"], polarity="bright")


def test_dust_and_scratches_are_not_detected():
    pk = pd.DataFrame({"x_mm": [-50.0], "y_mm": [-50.0], "d_mm": [4.0]})  # no disk in frame
    style = ScanStyle(
        dust_per_cm2=60.0, fibres_per_cm2=3.0, scratches=6, dust_radius_mm=(0.02, 0.6)
    )
    img, _ = render_scan(pk, (500, 500), seed=3, style=style)
    assert detect_disks(img, 600, 4.0).empty
    # and dust on a real packing adds no detection
    path, truth, e = fixture("wall_6mm_600dpi")
    det = locate_file(path, dpi=e["dpi"], diameter_mm=e["diameter_mm"])
    m = match(det, truth)
    assert m["false"] == 0 and m["recall"] == 1.0


def test_tiling_gives_the_same_disks(demo):
    img, _, e = demo
    whole = detect_disks(img, e["dpi"], e["diameter_mm"])
    tiled = detect_disks(img, e["dpi"], e["diameter_mm"], tile_px=300)  # 16 tiles
    # whole disks are found once and refined identically; a disk cut by the
    # image border may be found or not depending on its tile's contrast stretch
    w, t = whole[~whole.edge], tiled[~tiled.edge]
    assert len(t) == len(w)
    d, _ = cKDTree(w[["x_px", "y_px"]].to_numpy()).query(t[["x_px", "y_px"]].to_numpy())
    assert d.max() < 0.2
    assert abs(len(tiled) - len(whole)) <= 0.05 * len(whole)


def test_input_formats_give_the_same_disks(tmp_path, demo):
    img, _truth, e = demo
    ref = detect_disks(img, e["dpi"], e["diameter_mm"])
    crop = img[:600, :600]
    ref = detect_disks(crop, e["dpi"], e["diameter_mm"])
    variants = {
        "grey16.png": (crop.astype(np.uint16) * 257, []),
        "grey16.tif": (crop.astype(np.uint16) * 257, []),
        "colour.png": (cv2.cvtColor(crop, cv2.COLOR_GRAY2BGR), []),
        "colour.jpg": (cv2.cvtColor(crop, cv2.COLOR_GRAY2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92]),
        "grey.tif": (crop, []),
    }
    for name, (arr, opts) in variants.items():
        p = tmp_path / name
        assert cv2.imwrite(str(p), arr, opts)
        raw = read_scan(p)
        assert raw.ndim == 2
        assert raw.dtype == (np.uint16 if "16" in name else np.uint8)
        det = locate_file(p, dpi=e["dpi"], diameter_mm=e["diameter_mm"])
        assert len(det) == len(ref), name
        d, _ = cKDTree(ref[["x_px", "y_px"]].to_numpy()).query(det[["x_px", "y_px"]].to_numpy())
        # same pixels, different dtype: the same disks up to the path dependence of the
        # MAD rejection (a different first pass can drop a different edge point)
        assert d.max() < (0.15 if name.endswith(".jpg") else 0.05), name
    # float images and colour arrays are accepted by the API too
    assert len(detect_disks(crop.astype(np.float64) / 255.0, e["dpi"], e["diameter_mm"])) == len(
        ref
    )


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "image, kwargs, match_",
    [
        (np.zeros((0, 0), np.uint8), {}, "empty"),
        (np.zeros(100, np.uint8), {}, "2-D"),
        (np.zeros((10, 10), np.uint8), {"diameter_mm": 4.0}, "too small"),
        (np.zeros((50, 50), np.uint8), {"diameter_mm": 4.0}, "smaller than one disk"),
        (np.zeros((300, 300), np.uint8), {"dpi": 0}, "dpi"),
        (np.zeros((300, 300), np.uint8), {"dpi": float("nan")}, "dpi"),
        (np.zeros((300, 300), np.uint8), {"dpi": "six hundred"}, "dpi"),
        (np.zeros((300, 300), np.uint8), {"diameter_mm": 0.0}, "diameter_mm"),
        (np.zeros((300, 300), np.uint8), {"diameter_mm": 400.0}, "diameter_mm"),
        (np.zeros((300, 300), np.uint8), {"diameter_mm": 1.0, "dpi": 100}, "px across"),
        (np.zeros((300, 300), np.uint8), {}, "could not estimate"),
        (np.full((300, 300), np.nan, np.float32), {"diameter_mm": 4.0}, "NaN"),
        (np.zeros((300, 300), bool), {"diameter_mm": 4.0}, "dtype"),
        (np.zeros((300, 300), np.uint8), {"diameter_mm": 4.0, "polarity": "up"}, "polarity"),
        (np.zeros((300, 300), np.uint8), {"diameter_mm": 4.0, "tile_px": 10}, "tile_px"),
    ],
)
def test_bad_input_raises_one_clear_error(image, kwargs, match_):
    with pytest.raises(ValueError, match=match_):
        detect_disks(image, **kwargs)


def test_blank_image_with_diameter_finds_nothing():
    det = detect_disks(np.full((400, 400), 30, np.uint8), 600, 4.0)
    assert det.empty and list(det.columns) == list(DETECTION_COLUMNS)


def test_unreadable_files(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        read_scan(tmp_path / "missing.png")
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(ValueError, match="empty"):
        read_scan(tmp_path / "empty.png")
    (tmp_path / "junk.png").write_bytes(b"this is not an image" * 10)
    with pytest.raises(ValueError, match="not a readable image"):
        read_scan(tmp_path / "junk.png")


# ---------------------------------------------------------------------------
# measuring region and ρ
# ---------------------------------------------------------------------------
def test_region_keeps_three_diameters_from_border_and_wall():
    path, truth, e = fixture("lowres_4mm_300dpi")
    det = locate_file(path, dpi=e["dpi"], diameter_mm=e["diameter_mm"])
    d_px = e["diameter_mm"] * e["dpi"] / 25.4
    rows, cols = e["shape"]
    reg = default_scan_region(det, (rows, cols), d_px)
    assert reg is not None
    # packing cut by all four borders: the region is the frame minus 3 d
    np.testing.assert_allclose(
        reg,
        (-0.5 + 3 * d_px, cols - 0.5 - 3 * d_px, -0.5 + 3 * d_px, rows - 0.5 - 3 * d_px),
        atol=1e-9,
    )
    # ρ from the detections equals ρ of the exact truth within the radius bias
    rho = scan_packing_fraction(det, reg)
    rho_true = packing_fraction(truth[["x_px", "y_px"]].to_numpy(), truth.r_px.to_numpy(), reg)
    bias = 2 * det.r_px.mean() / truth.r_px.mean() - 2  # relative area change ≈ 2 δr/r
    assert abs(rho - rho_true * (1 + bias)) < 0.005
    assert abs(rho - rho_true) < 0.03


def test_rho_at_the_nominal_diameter_matches_the_truth():
    from imaging.measure import measure_scan

    path, truth, _e = fixture("lowres_4mm_300dpi")
    _disks, info = measure_scan(path, diameter_mm=4.0)
    assert info["dpi_source"] == "file" and info["dpi"] == 300
    reg = info["region"]["px"]
    rho_true = packing_fraction(truth[["x_px", "y_px"]].to_numpy(), truth.r_px.to_numpy(), reg)
    # detected radii (bias ≤ 0.12 px of 23.6: ≤ 1 % in area) and the nominal diameter
    assert abs(info["packing_fraction_nominal_diameter"] - rho_true) < 0.003
    assert abs(info["packing_fraction"] - rho_true) < 0.01 * rho_true
    assert measure_scan(path)[1]["packing_fraction_nominal_diameter"] is None  # estimated d


def test_region_follows_a_wall_and_a_free_surface():
    d = 4.0
    px = 600 / 25.4
    pk = dense_packing(60.0, 60.0, d, 0.82, seed=8, walls=("left",))
    pk = pk[pk.y_mm > 20.0]  # free surface at y ≈ 20 mm (packing below, empty above)
    img, _truth = render_scan(
        pk, (1418, 1512), dpi=600, origin_mm=(-4.0, 0.0), seed=1, walls={"left": 0.0}
    )
    det = detect_disks(img, 600, d)
    x0, x1, y0, y1 = default_scan_region(det, img.shape, d * px)
    wall = 4.0 * px  # the wall's inner face in the image
    # ≥ 3 d from the wall (the front is the mean of the first disks' rims, spec §5 style)
    assert wall + 3 * d * px <= x0 <= wall + 4 * d * px
    assert abs(x1 - (img.shape[1] - 0.5 - 3 * d * px)) < 1e-6  # 3 d from the border
    assert 20.0 * px + 3 * d * px - d * px < y0 < 20.0 * px + 3 * d * px + d * px  # free surface
    assert abs(y1 - (img.shape[0] - 0.5 - 3 * d * px)) < 1e-6


def test_region_none_when_scan_is_too_small():
    path, _truth, e = fixture("dark_5mm_600dpi")
    det = locate_file(path, dpi=e["dpi"], diameter_mm=e["diameter_mm"])
    assert default_scan_region(det, e["shape"], e["diameter_mm"] * e["dpi"] / 25.4) is None


@pytest.mark.parametrize("text", ["1,2,3", "a,b,c,d", "5,1,0,2", "0,1,nan,2"])
def test_parse_region_rejects(text):
    with pytest.raises(ValueError, match="region"):
        parse_region(text)


def test_parse_region_accepts():
    assert parse_region(" 1, 2.5,3,4 ") == (1.0, 2.5, 3.0, 4.0)


def test_config_constants_are_documented():
    src = (Path(config.__file__)).read_text()
    for line in src.splitlines():
        if line[:1].isupper() and "=" in line and not line.startswith(("#",)):
            name = line.split("=")[0].strip()
            idx = src.index(line)
            before = src[:idx].rstrip().splitlines()[-1]
            assert "#" in line or before.startswith("#"), f"{name} has no comment"


def test_scan_style_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ScanStyle().blur_mm = 1.0  # type: ignore[misc]


def test_file_dpi_from_headers(tmp_path):
    from PIL import Image

    from imaging.detect import file_dpi

    assert file_dpi(FIXTURES / "lowres_4mm_300dpi.png") == 300.0
    arr = np.zeros((40, 40), np.uint8)
    for ext in ("png", "tif", "jpg"):
        Image.fromarray(arr).save(tmp_path / f"a.{ext}", dpi=(1200, 1200))
        assert file_dpi(tmp_path / f"a.{ext}") == 1200.0
    cv2.imwrite(str(tmp_path / "bare.png"), arr)
    assert file_dpi(tmp_path / "bare.png") is None
    assert file_dpi(tmp_path / "missing.png") is None
    Image.fromarray(arr).save(tmp_path / "aniso.tif", dpi=(600, 300))
    with pytest.raises(ValueError, match="non-square pixels"):
        file_dpi(tmp_path / "aniso.tif")
