"""The HTML report: sections, numbers recomputed independently, embedded figures (issue 6)."""

from __future__ import annotations

import base64
import html
import itertools
import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from _compare_data import SMALL_N, SMALL_PERIOD
from scipy import stats as sps

from compare import cli, stats
from compare.inputs import load_packings
from compare.packing_record import Packing, packing_from_arrays
from compare.report import POOLED_CAVEAT, build_report, compare_groups, group_packings
from compare.trajectory import _label_protocols, read_gsd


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
    assert "needs ≥ 2 independent runs per group" in comp["permutation_note"]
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


# ---------------------------------------------------------------------------
# The statistical unit is an independent run; labels (issue 14)
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def unmatched(tmp_path_factory) -> Path:
    """A density-matching run (material A) that does not reach ρ = 0.90 in 4 taps."""
    from granular import tapping

    out = tmp_path_factory.mktemp("unmatched") / "simA"
    with pytest.raises(tapping.TargetNotReachedError):
        tapping.match_density(0.90, tolerance=0.005, max_taps=4, max_attempts=1, n=SMALL_N,
                              material="A", seed=3, period=SMALL_PERIOD, out=out)
    return out / "run000.gsd"


def test_frames_of_one_run_are_one_configuration(compare_inputs, tmp_path):
    """Taps of one trajectory are pooled into one configuration; the report says so."""
    g0, g1 = compare_inputs["gsd"]
    a = read_gsd(g0, [2, 4, 6])  # one run, three frames
    b = read_gsd(g1, [3, 6])  # the other run
    comp = compare_groups(a, b, label_a="a", label_b="b", n_ad_resamples=9)
    assert (comp["runs_a"], comp["packings_a"], comp["configs_a"]) == (1, 3, 1)
    assert (comp["runs_b"], comp["packings_b"], comp["configs_b"]) == (1, 2, 1)
    assert comp["unit"] == "run" and comp["permutation_ks"] is None
    assert comp["permutation_note"].startswith("needs ≥ 2 independent runs per group")
    assert "1 run (3 packings)" in comp["permutation_note"]
    # pooling keeps every cell; the block bootstrap of a one-run group uses one frame
    assert comp["cells_a"] == sum(p.n_valid for p in a)
    assert {bb["packing"] for bb in comp["block_bootstrap"]} == {a[-1].label, b[-1].label}
    assert all("one run of" in bb["note"] for bb in comp["block_bootstrap"])
    # the same frames counted as independent at the user's request: permuted, and labelled
    free = compare_groups(a, b, n_ad_resamples=9, frames_independent=True)
    assert free["unit"] == "frame" and (free["configs_a"], free["configs_b"]) == (3, 2)
    assert free["permutation_ks"]["n_configs_a"] == 3
    assert "frames_independent" in free["permutation_note"]
    assert free["block_bootstrap"] == []


def test_permutation_test_is_over_runs(compare_inputs):
    """With 2 runs per group the test sees 2 configurations each: the per-run pooled ζ."""
    g0, g1 = compare_inputs["gsd"]
    a = read_gsd(g0, [1, 2]) + read_gsd(g1, [1, 2])
    b = read_gsd(g0, [5, 6]) + read_gsd(g1, [5, 6])
    comp = compare_groups(a, b, n_ad_resamples=9)
    assert (comp["configs_a"], comp["configs_b"]) == (2, 2)
    per_run = [np.concatenate([p.zeta for p in grp[i:i + 2]]) for grp in (a, b)
               for i in (0, 2)]
    ref = stats.permutation_test_configurations(per_run[:2], per_run[2:], statistic="ks")
    assert comp["permutation_ks"]["pvalue"] == ref.pvalue
    assert comp["permutation_ks"]["n_permutations"] == 6  # C(4, 2), all enumerated
    # exact over 2 vs 2: p is a multiple of 1/6 and at least 2/6 (a split and its mirror)
    assert comp["permutation_ks"]["pvalue"] >= 2 / 6 - 1e-12


def test_report_of_two_directories_and_an_unmatched_run(compare_inputs, unmatched, tmp_path):
    """Same file names in two directories stay apart; runs and packings per group;
    an unmatched run is never called matched (report, figures' titles, CLI list)."""
    g0, g1 = compare_inputs["gsd"]
    packs = load_packings([g0, g1, unmatched], taps=[2, 4])
    labels = [p.label for p in packs]
    assert len(set(labels)) == len(labels)
    # the path below the three files' common parent replaces the shared stem "run000"
    lab0 = next(lab for lab in labels if lab.endswith("simB0/run000 t=2"))
    lab1 = next(lab for lab in labels if lab.endswith("simB1/run000 t=2"))
    rep = build_report(packs, tmp_path / "rep", taps=[2, 4], figures=False, n_ad_resamples=9)
    js = json.loads(rep.json.read_text(encoding="utf-8"))
    files = {p["label"]: p["file"] for p in js["packings"]}
    assert files[lab0].endswith("simB0/run000.gsd") and files[lab1].endswith("simB1/run000.gsd")
    assert files[lab0] == lab0.replace(" t=2", ".gsd")
    assert js["group_counts"]["simulation B"] == {"runs": 2, "packings": 4,
                                                  "configurations": 2, "unit": "run"}
    assert js["group_counts"]["simulation A"]["runs"] == 1
    assert js["group_counts"]["simulation A"]["packings"] == 2
    assert js["frames_independent"] is False
    comp = js["comparisons"][0]
    assert comp["permutation_ks"] is None and "independent runs" in comp["permutation_note"]
    # the unmatched run: its closest ρ over the file's frames, never "matched to"
    frames = read_gsd(unmatched, all_frames=True)
    closest = min((f.rho for f in frames), key=lambda r: abs(r - 0.90))
    want = f"not matched (target ρ = 0.9 ± 0.005, closest ρ {closest:.4f}) at ξ = 3 %"
    for p in js["packings"]:
        if p["material"] == "A":
            assert p["protocol"] == want
    doc = rep.html.read_text(encoding="utf-8")
    assert "matched to" not in doc and html.escape(want) in doc
    text = _text(doc)
    assert "independent runs" in text and "simB1/run000.gsd" in text


def test_matched_label_follows_each_packings_rho(unmatched):
    """'matched' when |ρ − target| <= tolerance, per packing, else the closest ρ."""
    frames = read_gsd(unmatched, all_frames=True)
    params = dict(frames[0].meta["params"])
    params["target"] = frames[2].rho  # pretend the run aimed at the ρ of tap 2
    params["tolerance"] = 0.5 * abs(frames[2].rho - frames[1].rho)
    _label_protocols(frames, params)
    labels = [f.meta["protocol"] for f in frames]
    assert labels[2].startswith(f"matched to ρ = {frames[2].rho:g}")
    assert all(lab.startswith("not matched") and f"closest ρ {frames[2].rho:.4f}" in lab
               for i, lab in enumerate(labels) if i != 2)


def test_cli_lists_the_unmatched_protocol(unmatched, tmp_path, capsys):
    rc = cli.main([str(unmatched), "--out", str(tmp_path / "r"), "--no-figures"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "not matched (target ρ = 0.9" in out and "matched to" not in out


def test_fig1_of_two_runs_with_the_same_file_name(compare_inputs, tmp_path):
    """simB0/run000.gsd and simB1/run000.gsd each get their own Fig. 1 (was: one file)."""
    g0, g1 = compare_inputs["gsd"]
    taps = [1, 2, 3, 4, 5, 6]
    packs = load_packings([g0, g1], taps=taps)
    rep = build_report(packs, tmp_path, taps=taps, max_maps=0, n_ad_resamples=9)
    fig1 = sorted(s for s in rep.figures if s.startswith("fig1_"))
    assert fig1 == ["fig1_simB0_run000", "fig1_simB1_run000"]
    doc = rep.html.read_text(encoding="utf-8")
    assert "Voronoi maps of simB0/run000.gsd" in doc and "Voronoi maps of simB1/run000.gsd" in doc
