"""The HTML report: sections, numbers recomputed independently, embedded figures (issue 6)."""

from __future__ import annotations

import base64
import itertools
import json
import re
import warnings

import numpy as np
import pytest
from _compare_data import SMALL_N, SMALL_PERIOD
from scipy import stats as sps

from compare.packing_record import Packing, packing_from_arrays
from compare.report import POOLED_CAVEAT, build_report, group_packings


def _sim(material: str, seed: int, taps: int = 5) -> Packing:
    from granular import tapping

    res = tapping.run(f"{taps}@0.03", n=SMALL_N, material=material, seed=seed,
                      period=SMALL_PERIOD)
    d = res.params["d"]
    return packing_from_arrays(res.positions, d, kind="sim", label=f"{material}{seed}",
                               unit="L", period=SMALL_PERIOD, rho=res.rho, frame=taps,
                               bed_x=res.bed_x, meta={"material": material, "xi": 0.03})


@pytest.fixture(scope="module")
def sims():
    return {"A": [_sim("A", 1), _sim("A", 2)], "B": [_sim("B", 3), _sim("B", 4)]}


def _text(html_doc: str) -> str:
    return re.sub(r"<[^>]+>", " ", re.sub(r"<img[^>]*>", "", html_doc))


def test_numbers_match_independent_computation(sims, tmp_path):
    """KS, AD, W1 and the exact configuration permutation p-value, recomputed with scipy."""
    packs = sims["A"] + sims["B"]
    rep = build_report(packs, tmp_path, figures=False, n_ad_resamples=99)
    doc = rep.html.read_text(encoding="utf-8")
    text = _text(doc)
    za = [p.cells.zeta[p.cells.valid] for p in sims["A"]]
    zb = [p.cells.zeta[p.cells.valid] for p in sims["B"]]
    pa, pb = np.concatenate(za), np.concatenate(zb)
    ks = sps.ks_2samp(pa, pb)
    w1 = sps.wasserstein_distance(pa, pb)
    with warnings.catch_warnings():  # scipy warns about its floored p-value
        warnings.simplefilter("ignore", UserWarning)
        ad = sps.anderson_ksamp([pa, pb], variant="midrank").statistic
    assert f"{ks.statistic:.4f}" in text
    assert f"{ks.pvalue:.3g}" in text
    assert f"{w1:.5f}" in text
    assert f"{ad:.2f}" in text
    # exact permutation test over the 4 packings: C(4, 2) = 6 labelings
    allz = za + zb
    t_obs = ks.statistic
    null = []
    for idx in itertools.combinations(range(4), 2):
        ga = np.concatenate([allz[i] for i in idx])
        gb = np.concatenate([allz[i] for i in range(4) if i not in idx])
        null.append(sps.ks_2samp(ga, gb).statistic)
    p_exact = np.mean(np.array(null) >= t_obs * (1 - 1e-12))
    comp = rep.summary["comparisons"][0]
    assert comp["permutation_ks"]["exact"] is True
    assert comp["permutation_ks"]["pvalue"] == pytest.approx(p_exact)
    assert comp["configs_a"] == 2 and comp["configs_b"] == 2
    row = next(r for r in doc.split("<tr>") if "simulation A vs simulation B" in r)
    assert f"<td>{p_exact:.3g}</td>" in row
    # the packing table: ρ and valid-cell counts of every packing
    for p in packs:
        assert f"{p.rho:.4f}" in text
        assert f" {p.n_valid} " in text
    # the JSON carries the same numbers
    js = json.loads(rep.json.read_text())
    assert js["comparisons"][0]["ks"]["statistic"] == pytest.approx(ks.statistic)
    assert js["comparisons"][0]["wasserstein"]["statistic"] == pytest.approx(w1)
    assert [q["n_valid"] for q in js["packings"]] == [p.n_valid for p in packs]


def test_sections_caveat_and_class_fractions(sims, tmp_path):
    rep = build_report(sims["A"] + sims["B"], tmp_path, figures=False, n_ad_resamples=99)
    doc = rep.html.read_text(encoding="utf-8")
    for sec in ("id='packings'", "id='classes'", "id='statistics'"):
        assert sec in doc
    assert "Caveat on pooled p-values" in doc
    assert POOLED_CAVEAT.split(".")[0] in doc.replace("&#x27;", "'")
    # class fractions of each group add up to one
    for frac in rep.summary["class_fractions"].values():
        assert sum(frac) == pytest.approx(1.0)
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]


def test_single_scan_uses_block_bootstrap(sims, tmp_path):
    """One scan cannot be permuted: the report says so and shows the block bootstrap."""
    from imaging.dense_packing import dense_packing

    # a stand-in scan: a dense packing of 4 mm disks, 26 d x 26 d, as an open set
    df = dense_packing(104.0, 104.0, 4.0, 0.82, seed=5)
    scan = packing_from_arrays(df[["x_mm", "y_mm"]].to_numpy(), 4.0, kind="exp", label="scan",
                               unit="mm", diameters=df["d_mm"].to_numpy())
    assert scan.n_valid > 100
    rep = build_report([scan, *sims["B"]], tmp_path, figures=False, n_ad_resamples=99)
    comp = rep.summary["comparisons"][0]
    assert comp["a"] == "experiment" and comp["permutation_ks"] is None
    assert "needs at least 2 packings per group" in comp["permutation_note"]
    bb = comp["block_bootstrap"][0]
    assert bb["packing"] == "scan" and bb["n_blocks"] >= 4
    assert 0 < bb["ci_low"] <= bb["ci_high"] and bb["w1"] > 0
    assert len(bb["reference_w1"]) == 2
    doc = rep.html.read_text(encoding="utf-8")
    assert "spatial block bootstrap" in doc


def test_figures_are_embedded(sims, tmp_path):
    rep = build_report(sims["A"] + sims["B"][:1], tmp_path, max_maps=1, n_ad_resamples=99)
    doc = rep.html.read_text(encoding="utf-8")
    imgs = re.findall(r'src="data:image/png;base64,([^"]+)"', doc)
    assert len(imgs) == len(rep.figures) >= 2
    for b64 in imgs:
        assert base64.b64decode(b64)[:8] == b"\x89PNG\r\n\x1a\n"
    for paths in rep.figures.values():
        assert paths["pdf"].read_bytes()[:5] == b"%PDF-"
        assert paths["png"].stat().st_size > 1000


def test_validation(tmp_path):
    with pytest.raises(ValueError, match="no packings"):
        build_report([], tmp_path)
    with pytest.raises(ValueError, match="Packing"):
        group_packings([np.zeros((3, 2))])
    tiny = packing_from_arrays(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]), 1.0,
                               kind="exp", label="tiny", unit="mm", region=(0, 1, 0, 1))
    with pytest.raises(ValueError, match="no valid Voronoi cell"):
        build_report([tiny], tmp_path)
