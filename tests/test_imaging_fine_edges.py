"""The fine pass's edges: boxes that follow the noise (imaging.refine.fine_box) and the clip."""

from __future__ import annotations

import numpy as np
import pytest

from imaging import config
from imaging._refine_kernel import _ray_noise
from imaging.dense_packing import dense_packing
from imaging.detect import detect_disks
from imaging.refine import OutlineImage, refine_two_pass
from imaging.scanfile import tone_full_scale
from imaging.synthetic import ScanStyle, render_scan
from imaging.truth_match import score_detection


def test_ray_noise_sees_the_noise_not_the_shape():
    """Edge points scattered by white noise of 0.3 px on an oval rim (±1 px, 2nd harmonic).

    Their rms about the circle is ~0.77 px, mostly the oval; the ray-to-ray
    estimate is the noise's 0.3 px (the oval adds < 5 % at the lag used).
    """
    rng = np.random.default_rng(3)
    n, r = 128, 40.0
    theta = 2.0 * np.pi * (np.arange(n) + 0.5) / n
    s = r + 1.0 * np.cos(2.0 * theta) + rng.normal(0.0, 0.3, n)
    px, py = 5.0 + s * np.cos(theta), -2.0 + s * np.sin(theta)
    keep = np.ones(n, dtype=np.bool_)
    rms = np.sqrt(np.mean((np.hypot(px - 5.0, py + 2.0) - r) ** 2))
    noise = _ray_noise(px, py, keep, 5.0, -2.0, r, n)
    assert rms > 0.6
    assert 0.26 < noise < 0.34, noise
    # rays dropped: only pairs of kept rays count; too few pairs: NaN
    keep[::3] = False
    assert 0.24 < _ray_noise(px, py, keep, 5.0, -2.0, r, n) < 0.36
    keep[:] = False
    keep[:4] = True
    assert np.isnan(_ray_noise(px, py, keep, 5.0, -2.0, r, n))


def _noisy_scan(read_noise, **style):
    pk = dense_packing(44.0, 44.0, 4.0, 0.82, seed=31)
    return render_scan(pk, (1000, 1000), dpi=600, origin_mm=(2.0, 2.0), seed=17,
                       style=ScanStyle(read_noise=read_noise, **style))


def _centre_rmse(img, truth):
    det = detect_disks(img, 600.0, 4.0)
    m = score_detection(det, truth, 0.3 * float(truth.r_px.median()))
    assert m["recall"] == 1.0 and m["false"] == 0, m
    return m["rmse"], det.attrs["params"]["edge_box_px"]


def test_a_noisy_scan_takes_longer_boxes_and_better_centres(monkeypatch):
    """Read noise 8: the boxes grow (to 2 px) and the centre RMSE drops by a fifth or more.

    Measured on the looks benchmark: 0.075 -> 0.048 px. Without the rule
    (the noise target out of reach) the same scan keeps 1 px boxes.
    """
    img, truth = _noisy_scan(8.0)
    rmse, box = _centre_rmse(img, truth)
    assert box > config.PROFILE_BOX_PX
    monkeypatch.setattr(config, "FINE_NOISE_TARGET_SIGMA", np.inf)
    rmse_fixed, box_fixed = _centre_rmse(img, truth)
    assert box_fixed == config.PROFILE_BOX_PX
    assert rmse <= 0.8 * rmse_fixed, (rmse, rmse_fixed)


@pytest.mark.parametrize("style", [{}, {"rim_profile": "ramp", "rim_width_mm": (0.3, 0.3)}],
                         ids=["clean flat ring", "noisy wide ramp"])
def test_boxes_stay_short_on_a_clean_scan_and_on_a_ramp(style):
    """A clean scan's edges are not noisy; a ramp's steepest point is a plateau a longer box
    would move along (its rho bias doubled at 2 px): both keep PROFILE_BOX_PX."""
    img, _ = _noisy_scan(8.0 if style else config.SYNTH_READ_NOISE, **style)
    det = detect_disks(img, 600.0, 4.0)
    assert det.attrs["params"]["edge_box_px"] == config.PROFILE_BOX_PX


def _refine_truth(img, truth, clip=np.inf):
    """refine_two_pass started 0.3 px off the true circles clear of the border:
    (its kernel output (N, 10), those true circles (N, 3)); ``clip``: the saturation."""
    t = truth.loc[~truth["cut"].astype(bool), ["x_px", "y_px", "r_px"]].to_numpy()
    h, w = img.shape
    t = t[(t[:, 0] > t[:, 2] + 15) & (t[:, 0] < w - t[:, 2] - 15)
          & (t[:, 1] > t[:, 2] + 15) & (t[:, 1] < h - t[:, 2] - 15)]
    start = t + np.random.default_rng(0).normal(0.0, 0.3, t.shape)
    outline = OutlineImage(img, 1.0, tone_full_scale(img), clip, clip)
    res = refine_two_pass(img, 1.0, start, float(np.median(t[:, 2])), 600 / 25.4, outline).res
    return res, t


def test_derivative_boxes_do_not_read_a_saturated_bevel():
    """Bright bevels that saturate on the lamp's side (8 % of the pixels at 255).

    A box reaching into the clipped samples reads the drop short on its inner
    side and moves the edge outwards there; shortened until it touches none,
    the centres' RMSE falls by a fifth or more (the looks benchmark's 0.1 mm
    bevel: 0.062 -> 0.043 px). An image that never reaches the clip level is
    refined exactly as without one.
    """
    pk = dense_packing(44.0, 44.0, 4.0, 0.82, seed=31)
    img, truth = render_scan(pk, (1000, 1000), dpi=600, origin_mm=(2.0, 2.0), seed=17,
                             style=ScanStyle(rim_profile="bright", rim_width_mm=(0.1, 0.1)))
    assert np.mean(img == 255) > 0.02
    rmse = []
    for clip in (255.0, np.inf):
        res, t = _refine_truth(img, truth, clip)
        rmse.append(float(np.sqrt(np.mean(np.sum((res[:, :2] - t[:, :2]) ** 2, axis=1)))))
    assert rmse[0] <= 0.8 * rmse[1], rmse
    dim = (img // 2).astype(np.uint8)  # nothing at 255 now
    res_a, _ = _refine_truth(dim, truth, 255.0)
    res_b, _ = _refine_truth(dim, truth, np.inf)
    np.testing.assert_array_equal(res_a, res_b)


def _radius_bias(img, truth):
    """Mean radius error (px) of :func:`_refine_truth`."""
    res, t = _refine_truth(img, truth)
    return float(np.mean(res[:, 2] - t[:, 2]))


def test_rim_tails_are_judged_against_the_scans_noise(monkeypatch):
    """Read noise 12: a ray's tail must lie within 2 sd of the scan's tail noise of the
    background, not within 1.5 % of the contrast (2.7 grey levels).

    The narrow cut kept the rays whose tails the noise had lowered (9 of 14 per
    disk) and read the radii large: over six seeds of the looks benchmark
    +0.15 px (ρ +0.005), over six scenes like this one +0.05 to +0.34 px, and
    judged against the noise -0.06 to +0.10 px, every scene 0.07 px or more
    below the narrow cut.
    """
    pk = dense_packing(66.0, 66.0, 4.0, 0.82, seed=8)
    img, truth = render_scan(pk, (1500, 1500), dpi=600, origin_mm=(2.0, 2.0), seed=9,
                             style=ScanStyle(read_noise=12.0))
    bias = _radius_bias(img, truth)
    monkeypatch.setattr(config, "RIM_TAIL_NOISE_SIGMAS", 0.0)  # the contrast's cut alone
    bias_narrow = _radius_bias(img, truth)
    assert abs(bias) < 0.06, bias
    assert bias_narrow > bias + 0.07, (bias_narrow, bias)



def test_a_fit_that_loses_the_ring_takes_the_scans_offset(monkeypatch):
    """Blur σ = 2 px on 0.1-0.2 mm rings: a few disks' rim fits find no segment and put
    the silhouette at the face edge, a ring width (2.4-4.7 px) short.

    In a scan whose disks have a clear ring they take the others' median offset
    instead: no disk reads more than 2.5 px short (without the rule two did, the
    worst by 3.3 px; radii -0.123 -> -0.087 px over six seeds of the looks).
    """
    pk = dense_packing(66.0, 66.0, 4.0, 0.82, seed=8)
    img, truth = render_scan(pk, (1500, 1500), dpi=600, origin_mm=(2.0, 2.0), seed=9,
                             style=ScanStyle(blur_mm=2.0 * 25.4 / 600))
    res, t = _refine_truth(img, truth)
    assert (res[:, 2] - t[:, 2]).min() > -2.5
    monkeypatch.setattr(config, "RIM_SEGMENT_CLEAR", np.inf)  # every fit stands
    res, t = _refine_truth(img, truth)
    assert (res[:, 2] - t[:, 2]).min() < -3.0
