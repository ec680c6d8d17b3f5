"""The fine pass's derivative boxes follow the image's noise (imaging.refine.fine_box)."""

from __future__ import annotations

import numpy as np
import pytest

from imaging import config
from imaging._refine_kernel import _ray_noise
from imaging.dense_packing import dense_packing
from imaging.detect import detect_disks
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
