"""The measurement-chain round trip: render -> detect -> match -> P(ζ) (issue 6).

The chain must not distinguish the detected from the true centres, and it
must distinguish a deliberately corrupted detection (centres jittered by
0.2 d), so that the test can fail.
"""

from __future__ import annotations

import numpy as np
import pytest
from _compare_data import SMALL_N, SMALL_PERIOD

from compare.packing_record import packing_from_arrays
from imaging.truth_match import match_centers
from workflows import roundtrip as rt

#: 300 dpi keeps the scans small (4 mm disks are 47 px across) and the test fast.
DPI = 300.0


@pytest.fixture(scope="module")
def packings():
    # five independent dense packings, 20 d x 20 d of 4 mm disks (~390 disks each)
    return rt.generated_packings(5, width_d=20, height_d=20, rho=0.83, seed=11)


@pytest.fixture(scope="module")
def clean(packings):
    return rt.round_trip(packings, dpi=DPI, seed=0)


def test_chain_does_not_distinguish_detected_from_true(clean):
    s = clean.summary()
    # every disk found once, centres to a small fraction of a pixel
    assert s["recall_min"] >= 0.99 and s["precision_min"] >= 0.99
    assert s["rmse_d_median"] < 0.01
    # configuration-level permutation test: no difference (exact, C(10, 5) labelings)
    assert clean.permutation.exact and clean.permutation.n_permutations == 252
    assert clean.permutation.pvalue > 0.2
    # the detector's effect on P(ζ) is much smaller than packing-to-packing variation
    assert s["paired_ks_median"] < 0.5 * s["between_ks_median"]
    assert s["pooled_wasserstein"] < 1e-3


def test_chain_distinguishes_jittered_detection(packings, clean):
    bad = rt.round_trip(packings, dpi=DPI, seed=0, jitter_d=0.2)
    s = bad.summary()
    # the smallest p-value 5 vs 5 packings can give (a labeling and its mirror)
    assert bad.permutation.pvalue == pytest.approx(2 / 252)
    assert s["paired_ks_median"] > 2 * s["between_ks_median"]
    assert s["pooled_wasserstein"] > 20 * clean.summary()["pooled_wasserstein"]
    # jitter makes cells less regular: mean ζ goes up
    zd = np.concatenate([c.detected.zeta for c in bad.chains])
    zt = np.concatenate([c.true.zeta for c in bad.chains])
    assert zd.mean() > zt.mean() + 0.02


def test_match_centers_counts():
    true = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0]])
    det = np.array([[0.3, 0.4], [10.0, 0.0], [25.0, 0.0], [20.1, 0.0], [100.0, 0.0]])
    m = match_centers(true, det, max_distance=2.0)
    assert m.n_matched == 3 and m.n_true == 4 and m.n_detected == 5
    assert m.recall == pytest.approx(0.75) and m.precision == pytest.approx(0.6)
    assert m.rmse == pytest.approx(np.sqrt((0.25 + 0.0 + 0.01) / 3))
    assert sorted(map(tuple, m.pairs.tolist())) == [(0, 0), (1, 1), (2, 3)]
    # two detections of one disk: only the nearer one matches
    m2 = match_centers(true[:1], np.array([[0.1, 0.0], [0.5, 0.0]]), max_distance=2.0)
    assert m2.n_matched == 1 and m2.pairs.tolist() == [[0, 0]]


def test_simulated_packing_rendered_and_detected():
    """A simulated strip (units of L) becomes a scan of 4 mm disks; the chain keeps ζ."""
    from granular import tapping

    # twice the usual small run: ~22 rows, deep enough for the scan's 3 d + 2 d margins
    res = tapping.run("3@0.03", n=2 * SMALL_N, material="B", seed=5, period=SMALL_PERIOD)
    pk = packing_from_arrays(res.positions, res.params["d"], kind="sim", label="sim",
                             unit="L", period=SMALL_PERIOD, bed_x=res.bed_x)
    scan = rt.render_packing(pk, dpi=DPI, diameter_mm=4.0, seed=1)
    truth = scan.truth
    # mobile + bed disks, plus the periodic images drawn at the two side borders
    assert len(truth) >= 2 * SMALL_N + len(res.bed_x)
    assert truth["d_mm"].to_numpy() == pytest.approx(4.0)
    rows, cols = scan.image.shape
    assert cols * 25.4 / DPI == pytest.approx(SMALL_PERIOD / res.params["d"] * 4.0, abs=0.1)
    x0, x1, y0, y1 = scan.region_mm
    assert 0 < x0 < x1 < cols * 25.4 / DPI and 0 < y0 < y1 < rows * 25.4 / DPI
    ch = rt.chain_packing(scan)
    assert ch.match.recall >= 0.99 and ch.match.precision >= 0.99
    assert ch.true.n_valid > 50
    assert abs(ch.detected.n_valid - ch.true.n_valid) <= 2
    assert ch.wasserstein < 2e-3
    with pytest.raises(ValueError, match="jitter_d"):
        rt.chain_packing(scan, jitter_d=-1.0)


def test_validation():
    with pytest.raises(ValueError, match="empty"):
        rt.round_trip([])
    with pytest.raises(ValueError, match="x_mm"):
        rt.render_packing(__import__("pandas").DataFrame({"x": [1.0]}))
    with pytest.raises(ValueError, match="dpi"):
        rt.render_packing(rt.generated_packings(1, width_d=8, height_d=8)[0], dpi=-3)
