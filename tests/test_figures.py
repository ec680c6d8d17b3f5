"""Publication figures: written as PDF + PNG, right panel and curve counts (issue 6)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from _compare_data import SMALL_N, SMALL_PERIOD
from matplotlib.collections import EllipseCollection, PolyCollection

from compare import config, figures
from compare.packing_record import packing_from_arrays
from compare.zeta import zeta_bin_edges


@pytest.fixture(scope="module")
def run():
    from granular import tapping

    res = tapping.run("6@0.03", n=SMALL_N, material="A", seed=7, period=SMALL_PERIOD)
    d = res.params["d"]
    packs = [packing_from_arrays(res.packings[t], d, kind="sim", label=f"t={t}", unit="L",
                                 period=SMALL_PERIOD, frame=t, bed_x=res.bed_x,
                                 meta={"material": "A"})
             for t in sorted(res.packings)]
    return res, packs


def _check_files(paths):
    assert set(paths) == {"pdf", "png"}
    assert paths["pdf"].read_bytes()[:5] == b"%PDF-"
    assert paths["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert paths["pdf"].stat().st_size > 2000 and paths["png"].stat().st_size > 2000


def test_voronoi_map_sim_draws_cells_bed_and_region(run, tmp_path):
    _, packs = run
    p = packs[-1]
    fig = figures.figure_voronoi_map(p)
    ax = fig.axes[0]
    polys = [c for c in ax.collections if isinstance(c, PolyCollection)]
    # valid and excluded cells; every cell crossing x = 0 or L is drawn on both sides
    n_drawn = sum(len(c.get_paths()) for c in polys)
    assert n_drawn >= p.n_disks
    # disks and bed disks drawn as circles: the bed is the collection at y = 0
    circles = [c for c in ax.collections if isinstance(c, EllipseCollection)]
    assert any(np.allclose(c.get_offsets()[:, 1], 0.0) for c in circles)
    assert ax.get_xlim() == pytest.approx((0.0, SMALL_PERIOD))
    assert ax.get_ylim()[0] < 0.0  # the bed is visible
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert len(labels) == 9 and labels[0].startswith("G1") and labels[-1] == "excluded"
    _check_files(figures.save_figure(fig, tmp_path, "map"))
    plt.close(fig)


def test_voronoi_map_scan_is_in_image_orientation(tmp_path):
    from imaging.dense_packing import dense_packing

    df = dense_packing(60.0, 60.0, 4.0, 0.82, seed=3)
    scan = packing_from_arrays(df[["x_mm", "y_mm"]].to_numpy(), 4.0, kind="exp", label="scan",
                               unit="mm", diameters=df["d_mm"].to_numpy())
    fig = figures.figure_voronoi_map(scan)
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    assert lo > hi  # y points down as in the image (spec §1)
    assert ax.get_xlabel() == "x [mm]"
    _check_files(figures.save_figure(fig, tmp_path, "scan"))
    plt.close(fig)


def test_fig1_has_six_panels(run, tmp_path):
    _, packs = run
    fig = figures.figure_fig1(packs, taps=(1, 2, 3, 4, 5, 6), suptitle="A")
    maps = [ax for ax in fig.axes if ax.get_title()]
    assert len(maps) == 6
    assert [ax.get_title()[:3] for ax in maps] == ["(a)", "(b)", "(c)", "(d)", "(e)", "(f)"]
    assert "t = 4" in maps[3].get_title()
    assert len(fig.legends) == 1
    _check_files(figures.save_figure(fig, tmp_path, "fig1"))
    plt.close(fig)
    with pytest.raises(ValueError, match="six taps"):
        figures.figure_fig1(packs, taps=(1, 2, 3))
    with pytest.raises(ValueError, match="no packing at tap"):
        figures.figure_fig1(packs, taps=(1, 2, 3, 4, 5, 60))


def test_zeta_overlay_lines_symbols_and_bands(run, tmp_path):
    _, packs = run
    groups = {"sim": packs[1:4], "exp-like": packs[4:], "one": packs[0]}
    fig = figures.figure_zeta_overlay(groups, kinds={"exp-like": "exp"})
    ax = fig.axes[0]
    lines = [ln for ln in ax.get_lines() if ln.get_label() and not ln.get_label().startswith("_")]
    assert len(lines) == 3
    by_label = {ln.get_label().split(" (")[0]: ln for ln in lines}
    assert by_label["sim"].get_linestyle() == "-" and by_label["sim"].get_marker() in ("None", "")
    assert by_label["exp-like"].get_linestyle() == "None"
    assert by_label["exp-like"].get_marker() == "s"
    # the bootstrap band of the 3-packing group is a filled polygon
    assert any(type(c).__name__ in ("FillBetweenPolyCollection", "PolyCollection")
               for c in ax.collections)
    # P(ζ) drawn is normalised to unit integral. The bins are no longer all
    # equal (was: x[1] - x[0] for every bin): the class edge 1.108 splits one
    x, y = by_label["sim"].get_data()
    edges = zeta_bin_edges(1.0, 1.6, config.ZETA_PLOT_BIN_WIDTH)
    np.testing.assert_allclose(x, 0.5 * (edges[1:] + edges[:-1]))
    assert np.sum(y * np.diff(edges)) == pytest.approx(1.0, rel=1e-9)
    _check_files(figures.save_figure(fig, tmp_path, "overlay"))
    plt.close(fig)
    with pytest.raises(ValueError, match="kind"):
        figures.figure_zeta_overlay({"x": packs[0]}, kinds={"x": "lab"})


def _bands(ax) -> int:
    return sum(type(c).__name__ in ("FillBetweenPolyCollection", "PolyCollection")
               for c in ax.collections)


def test_zeta_overlay_band_is_over_runs_not_frames(run):
    """Frames of one run are one configuration: no band from one trajectory's taps."""
    _, packs = run
    # the same six frames, now as the taps of one GSD run (one source, seed, run_index)
    frames = [packing_from_arrays(p.centers, p.diameter, kind="sim", label=p.label, unit="L",
                                  period=SMALL_PERIOD, frame=p.frame, source="sim/run000.gsd",
                                  meta={"material": "A", "seed": 7, "run_index": 0})
              for p in packs[1:]]
    fig = figures.figure_zeta_overlay({"one run": frames})
    ax = fig.axes[0]
    assert _bands(ax) == 0
    assert "(1 conf.," in ax.get_lines()[0].get_label()
    plt.close(fig)
    # two runs (another run_index in the same file) give a band over 2 configurations
    for p in frames[:2]:
        p.meta["run_index"] = 1
    fig = figures.figure_zeta_overlay({"two runs": frames})
    assert _bands(fig.axes[0]) == 1 and "(2 conf.," in fig.axes[0].get_lines()[0].get_label()
    plt.close(fig)
    # at the user's request every frame counts
    fig = figures.figure_zeta_overlay({"frames": frames}, frames_independent=True)
    assert f"({len(frames)} conf.," in fig.axes[0].get_lines()[0].get_label()
    plt.close(fig)


def test_temporal_evolution_one_curve_per_tap(run, tmp_path):
    _, packs = run
    fig = figures.figure_temporal_evolution({"(a)": {p.frame: p for p in packs[1:]},
                                             "(b)": {p.frame: [p] for p in packs[:3]}})
    assert len(fig.axes) >= 2
    a, b = fig.axes[0], fig.axes[1]
    assert len(a.get_legend().get_texts()) == len(packs) - 1
    assert len(b.get_legend().get_texts()) == 3
    _check_files(figures.save_figure(fig, tmp_path, "temporal"))
    plt.close(fig)


def test_rho_t_marks_switch_and_draws_fits(tmp_path):
    # an exactly stretched-exponential compaction curve with a switch at t_w = 30
    from compare.compaction import compaction_law

    t = np.arange(0, 61)
    rho = np.r_[0.78, compaction_law("stretched_exp", t[1:], rho_inf=0.86, delta_rho=0.08,
                                     tau=12.0, beta=0.6)]
    table = pd.DataFrame({"tap": t, "rho": rho})
    fig, fits = figures.figure_rho_t({"run": table}, switch=30, switch_label="ξ: 3 % → 0.5 %",
                                     mark_equal_density=0.828)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"
    fit_lines = [ln for ln in ax.get_lines() if "ΔAIC" in ln.get_label()]
    assert len(fit_lines) == 3  # the three laws
    tab = fits["run"]
    # fitted only on t <= t_w, and the generating law is recovered
    assert int(tab["n"].iloc[0]) == 30
    assert tab.loc["stretched_exp", "tau"] == pytest.approx(12.0, rel=1e-3)
    vlines = [ln for ln in ax.get_lines() if np.allclose(ln.get_xdata(), 30)]
    assert vlines
    _check_files(figures.save_figure(fig, tmp_path, "rho"))
    plt.close(fig)
    # an ensemble of tables: mean per tap
    fig2, _ = figures.figure_rho_t({"ens": [table, table.assign(rho=table.rho + 0.002)]},
                                   fit=False)
    y = fig2.axes[0].get_lines()[0].get_ydata()
    np.testing.assert_allclose(y, rho[1:] + 0.001)
    plt.close(fig2)


def test_detection_overlay(tmp_path):
    yy, xx = np.mgrid[0:200, 0:200]
    img = (((xx - 60) ** 2 + (yy - 80) ** 2 < 20**2) * 200).astype(np.uint8)
    disks = pd.DataFrame({"x_px": [60.0, 150.0], "y_px": [80.0, 150.0], "r_px": [20.0, 20.0],
                          "edge": [False, True]})
    fig = figures.figure_detection_overlay(img, disks, crop_d=4, truth=disks.iloc[:1])
    ax = fig.axes[0]
    assert len(ax.images) == 1
    assert sum(isinstance(c, EllipseCollection) for c in ax.collections) == 3
    _check_files(figures.save_figure(fig, tmp_path, "overlay"))
    plt.close(fig)
    with pytest.raises(ValueError, match="x_px"):
        figures.figure_detection_overlay(img, pd.DataFrame({"x": [1.0]}))


def test_save_figure_validation(tmp_path):
    fig = plt.figure()
    with pytest.raises(ValueError, match="format"):
        figures.save_figure(fig, tmp_path, "x", formats=("jpg",))
    with pytest.raises(ValueError, match="plain file name"):
        figures.save_figure(fig, tmp_path, "a/b")
    plt.close(fig)


def test_voronoi_maps_of_a_scan_and_a_strip_read_on_one_scale_in_diameters(run):
    """The report draws every map with axes in disk diameters (issue 14)."""
    _res, packs = run
    pk = packs[-1]
    ax = figures.voronoi_map(pk, axes_in_d=True)
    assert ax.get_ylabel() == "y [d]" and ax.get_xlabel().startswith("x [d = ")
    ticks = ax.get_xticks()
    labels = [ax.xaxis.get_major_formatter()(t, i) for i, t in enumerate(ticks)]
    np.testing.assert_allclose([float(lb) for lb in labels], ticks / pk.diameter, rtol=1e-9)
    steps = np.diff(ticks / pk.diameter)
    assert np.allclose(steps, np.round(steps)) and (steps >= 1).all()  # whole diameters
