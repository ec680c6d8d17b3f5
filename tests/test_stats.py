"""Tests of compare.stats: known cases, kernels against scipy, null calibration.

The calibration tests are the point of spec §7: for packings drawn from one
ensemble, the configuration-level permutation test must give uniform p-values,
while the pooled-cell KS test rejects far more often than its nominal 5 %.
"""

from __future__ import annotations

import builtins
import dis
import math
import types

import numba
import numpy as np
import pytest
from scipy import ndimage
from scipy import stats as sps

from compare import stats, stats_configurations
from compare.zeta import zeta_distribution

# ---------------------------------------------------------------------------
# Synthetic "packings"
# ---------------------------------------------------------------------------


def random_effect_configs(rng, n_configs, n_cells, config_sd=0.5, scale=0.03):
    """ζ = 1.15 + scale (u_c + e_i): packing-level offset u_c, iid cell noise e_i."""
    return [
        1.15 + scale * (config_sd * rng.standard_normal() + rng.standard_normal(n_cells))
        for _ in range(n_configs)
    ]


def gaussian_field(rng, n, sigma):
    """Stationary, zero-mean, unit-variance Gaussian random field on a periodic n×n grid."""
    delta = np.zeros((n, n))
    delta[0, 0] = 1.0
    kernel = ndimage.gaussian_filter(delta, sigma, mode="wrap")
    field = ndimage.gaussian_filter(rng.standard_normal((n, n)), sigma, mode="wrap")
    return field / math.sqrt(np.sum(kernel**2))


def field_configs(rng, n_configs, n=16, sigma=1.5):
    """Each packing: a correlated field sampled on the cells of an n×n grid."""
    return [1.15 + 0.02 * gaussian_field(rng, n, sigma).ravel() for _ in range(n_configs)]


def grid_points(n):
    iy, ix = np.mgrid[0:n, 0:n]
    return np.column_stack([ix.ravel() + 0.5, iy.ravel() + 0.5]).astype(float)


# ---------------------------------------------------------------------------
# Cell-level tests: known cases
# ---------------------------------------------------------------------------


def test_identical_samples():
    z = np.random.default_rng(1).normal(1.15, 0.03, 400)
    ks = stats.ks_test(z, z.copy())
    assert ks.statistic == 0.0
    assert ks.pvalue == 1.0
    assert stats.wasserstein(z, z.copy()).statistic == 0.0
    ad = stats.anderson_darling(z, z.copy(), n_resamples=99, seed=0)
    assert 0.5 < ad.pvalue <= 1.0


@pytest.mark.parametrize("shift", [0.001, 0.02, -0.05])
def test_wasserstein_of_a_shifted_copy_is_the_shift(shift):
    z = np.random.default_rng(2).normal(1.15, 0.03, 300)
    assert stats.wasserstein(z, z + shift).statistic == pytest.approx(abs(shift), rel=1e-9)


def test_large_shift_is_detected():
    rng = np.random.default_rng(3)
    a = rng.normal(1.15, 0.03, 500)
    b = rng.normal(1.17, 0.03, 500)
    ks = stats.ks_test(a, b)
    assert ks.pvalue < 1e-3
    assert ks.n_a == ks.n_b == 500
    ad = stats.anderson_darling(a, b, n_resamples=199, seed=4)
    assert 0 < ad.pvalue <= 1.0
    assert ad.pvalue == pytest.approx(1 / 200)  # no permutation reaches the observed A
    assert stats.wasserstein(a, b).statistic == pytest.approx(0.02, abs=0.005)


def test_ad_is_reproducible_with_a_seed():
    rng = np.random.default_rng(5)
    a, b = rng.normal(0, 1, 200), rng.normal(0.1, 1, 200)
    p1 = stats.anderson_darling(a, b, n_resamples=99, seed=7).pvalue
    p2 = stats.anderson_darling(a, b, n_resamples=99, seed=7).pvalue
    assert p1 == p2
    assert p1 >= 1 / 100


def test_nan_dropped_and_configurations_pooled():
    rng = np.random.default_rng(6)
    a1, a2, b = rng.normal(size=50), rng.normal(size=70), rng.normal(0.3, 1, 80)
    with_nan = np.concatenate([a1, [np.nan, np.nan]])
    assert stats.ks_test(with_nan, b).n_a == 50
    assert stats.ks_test(with_nan, b).statistic == stats.ks_test(a1, b).statistic
    pooled = stats.ks_test([a1, a2], b)
    assert pooled.n_a == 120
    assert pooled.statistic == stats.ks_test(np.concatenate([a1, a2]), b).statistic
    w = stats.wasserstein([a1, a2], [b])
    assert w.statistic == pytest.approx(sps.wasserstein_distance(np.r_[a1, a2], b))


def test_as_dict_is_plain():
    z = np.arange(10.0)
    d = stats.ks_test(z, z + 0.5).as_dict()
    assert set(d) == {"statistic", "pvalue", "n_a", "n_b", "test"}
    assert all(isinstance(v, (int, float, str, bool)) for v in d.values())
    w = stats.wasserstein(z, z).as_dict()
    assert math.isnan(w["pvalue"]) and w["statistic"] == 0.0


@pytest.mark.parametrize(
    "a, match",
    [
        ([], "no finite"),
        ([np.nan, np.nan], "no finite"),
        (np.ones((3, 2)), "one-dimensional"),
        ([1.0, np.inf], "infinite"),
        (["x", "y"], "floats"),
    ],
)
def test_cell_level_bad_input(a, match):
    b = np.linspace(1.1, 1.2, 10)
    for fn in (stats.ks_test, stats.wasserstein):
        with pytest.raises(ValueError, match=match):
            fn(a, b)
        with pytest.raises(ValueError, match=match):
            fn(b, a)


def test_ad_bad_input():
    b = np.linspace(1.1, 1.2, 10)
    with pytest.raises(ValueError, match="n_resamples"):
        stats.anderson_darling(b, b, n_resamples=0)
    with pytest.raises(ValueError, match="distinct"):
        stats.anderson_darling(np.ones(5), np.ones(4))


# ---------------------------------------------------------------------------
# Configuration-level permutation test
# ---------------------------------------------------------------------------


def test_kernel_statistics_match_scipy_including_ties():
    rng = np.random.default_rng(10)
    ca = [np.round(rng.normal(1.15, 0.03, n), 3) for n in (40, 55, 61)]
    cb = [np.round(rng.normal(1.16, 0.03, n), 3) for n in (33, 70)]
    pa, pb = np.concatenate(ca), np.concatenate(cb)
    ks = stats.permutation_test_configurations(ca, cb, "ks")
    assert ks.statistic == pytest.approx(sps.ks_2samp(pa, pb).statistic, abs=1e-12)
    w = stats.permutation_test_configurations(ca, cb, "wasserstein")
    assert w.statistic == pytest.approx(sps.wasserstein_distance(pa, pb), rel=1e-10)
    m = stats.permutation_test_configurations(ca, cb, "mean")
    assert m.statistic == pytest.approx(abs(pa.mean() - pb.mean()), rel=1e-10)


@pytest.mark.parametrize("name", ["ks", "wasserstein"])
def test_kernel_null_distribution_matches_callable(name):
    rng = np.random.default_rng(11)
    ca = random_effect_configs(rng, 3, 30)
    cb = random_effect_configs(rng, 3, 25)
    scipy_stat = {
        "ks": lambda a, b: sps.ks_2samp(a, b).statistic,
        "wasserstein": sps.wasserstein_distance,
    }[name]
    fast = stats.permutation_test_configurations(ca, cb, name)
    slow = stats.permutation_test_configurations(ca, cb, scipy_stat)
    assert fast.exact and slow.exact and fast.n_permutations == math.comb(6, 3) == 20
    np.testing.assert_allclose(fast.null_distribution, slow.null_distribution, atol=1e-12)
    assert fast.pvalue == slow.pvalue


def test_exact_pvalue_of_perfectly_separated_groups():
    rng = np.random.default_rng(12)
    ca = [rng.normal(0, 1, 20) for _ in range(2)]
    cb = [rng.normal(100, 1, 20) for _ in range(2)]
    res = stats.permutation_test_configurations(ca, cb, "ks")
    # 6 labelings; the observed one and its mirror reach D = 1
    assert res.exact and res.n_permutations == 6
    assert res.statistic == pytest.approx(1.0)
    assert res.pvalue == pytest.approx(2 / 6)
    assert (res.n_a, res.n_b, res.n_configs_a, res.n_configs_b) == (40, 40, 2, 2)


def test_monte_carlo_pvalue_formula_and_seed():
    rng = np.random.default_rng(13)
    ca = [rng.normal(0, 1, 10) for _ in range(10)]
    cb = [rng.normal(5, 1, 10) for _ in range(10)]
    res = stats.permutation_test_configurations(ca, cb, "mean", n_permutations=499, seed=1)
    assert not res.exact and res.n_permutations == 499
    hits = np.count_nonzero(res.null_distribution >= res.statistic * (1 - 1e-12))
    assert res.pvalue == pytest.approx((1 + hits) / 500)
    assert res.pvalue <= 3 / 500
    again = stats.permutation_test_configurations(ca, cb, "mean", n_permutations=499, seed=1)
    assert again.pvalue == res.pvalue
    np.testing.assert_array_equal(again.null_distribution, res.null_distribution)


def test_identical_groups_give_pvalue_one():
    z = np.linspace(1.1, 1.2, 30)
    res = stats.permutation_test_configurations([z, z], [z, z], "wasserstein")
    assert res.statistic == pytest.approx(0.0, abs=1e-15)
    assert res.pvalue == 1.0


def test_permutation_bad_input():
    z = np.linspace(1.1, 1.2, 30)
    with pytest.raises(ValueError, match="at least 2"):
        stats.permutation_test_configurations([z], [z, z])
    with pytest.raises(ValueError, match="single 1-D array"):
        stats.permutation_test_configurations(z, [z, z])
    with pytest.raises(ValueError, match=r"configs_b\[1\] has no finite"):
        stats.permutation_test_configurations([z, z], [z, [np.nan]])
    with pytest.raises(ValueError, match="statistic"):
        stats.permutation_test_configurations([z, z], [z, z], "median")
    with pytest.raises(ValueError, match="n_permutations"):
        stats.permutation_test_configurations([z, z], [z, z], n_permutations=-5)
    d = stats.permutation_test_configurations([z, z], [z, z]).as_dict()
    assert "null_distribution" not in d and d["exact"] is True


def _uniformity_ok(pvalues, alpha_level=0.05):
    """Fraction below 5 % within a 3-sigma binomial band, and no strong KS misfit."""
    p = np.asarray(pvalues)
    r = p.size
    frac = np.mean(p < alpha_level)
    band = alpha_level + 3 * math.sqrt(alpha_level * (1 - alpha_level) / r)
    ks_p = sps.kstest(p, "uniform").pvalue
    return frac, band, ks_p


def test_null_calibration_random_effects_exact():
    """6 vs 6 packings of one ensemble (924 labelings, exact): uniform p-values."""
    rng = np.random.default_rng(20)
    perm_p, pooled_p = [], []
    for _ in range(200):
        ca = random_effect_configs(rng, 6, 60, config_sd=0.7)
        cb = random_effect_configs(rng, 6, 60, config_sd=0.7)
        res = stats.permutation_test_configurations(ca, cb, "ks")
        assert res.exact
        perm_p.append(res.pvalue)
        pooled_p.append(stats.ks_test(ca, cb).pvalue)
    frac, band, ks_p = _uniformity_ok(perm_p)
    assert frac <= band
    assert ks_p > 0.01
    # the pooled-cell KS test, same data: far too many "significant" differences
    assert np.mean(np.asarray(pooled_p) < 0.05) > 0.3


def test_null_calibration_correlated_fields():
    """5 vs 5 packings, each a correlated field on its cells (exact, 252 labelings)."""
    rng = np.random.default_rng(21)
    perm_p, pooled_p = [], []
    for _ in range(120):
        ca = field_configs(rng, 5)
        cb = field_configs(rng, 5)
        perm_p.append(stats.permutation_test_configurations(ca, cb, "wasserstein").pvalue)
        pooled_p.append(stats.ks_test(ca, cb).pvalue)
    frac, band, ks_p = _uniformity_ok(perm_p)
    assert frac <= band
    assert ks_p > 0.01
    assert np.mean(np.asarray(pooled_p) < 0.05) > 0.3


def test_null_calibration_monte_carlo_path():
    """10 vs 10 packings (184756 labelings): the sampled test is calibrated too."""
    rng = np.random.default_rng(22)
    perm_p = []
    for _ in range(100):
        ca = random_effect_configs(rng, 10, 40)
        cb = random_effect_configs(rng, 10, 40)
        res = stats.permutation_test_configurations(
            ca, cb, "ks", n_permutations=199, seed=rng
        )
        assert not res.exact
        perm_p.append(res.pvalue)
    frac, band, ks_p = _uniformity_ok(perm_p)
    assert frac <= band
    assert ks_p > 0.01


def test_permutation_test_has_power_against_a_real_difference():
    rng = np.random.default_rng(23)
    ca = random_effect_configs(rng, 6, 150)
    cb = [c + 0.03 for c in random_effect_configs(rng, 6, 150)]  # one cell sd
    res = stats.permutation_test_configurations(ca, cb, "ks")
    assert res.pvalue == pytest.approx(2 / 924)  # the smallest attainable value


# ---------------------------------------------------------------------------
# Spatial block bootstrap
# ---------------------------------------------------------------------------


def _coverage(rng, block_size, repeats, n=64, sigma=2.0, n_boot=200):
    pts = grid_points(n)
    hits = 0
    for _ in range(repeats):
        z = 1.15 + 0.02 * gaussian_field(rng, n, sigma).ravel()
        res = stats.block_bootstrap(pts, z, block_size, "mean", n_boot=n_boot, seed=rng)
        hits += res.ci_low <= 1.15 <= res.ci_high
    return hits / repeats


def test_block_bootstrap_covers_the_true_mean_of_a_stationary_field():
    # Field correlation length ~2σ = 4 cells; blocks of 16 cells (4 lengths, 16
    # blocks). Measured while writing: 0.90 for the nominal 0.95 (the block
    # bootstrap loses the correlation across block boundaries), 0.20 for the
    # iid bootstrap of cells.
    rng = np.random.default_rng(30)
    cover_block = _coverage(rng, 16.0, 50)
    cover_iid = _coverage(rng, 1.0, 25)  # one cell per block = the naive bootstrap
    assert cover_block >= 0.75
    assert cover_iid < 0.5
    assert cover_block > cover_iid + 0.3


def test_block_bootstrap_result_fields_and_tiling():
    rng = np.random.default_rng(31)
    pts = grid_points(30) * 0.5  # 15 × 15 mm
    z = 1.15 + 0.02 * gaussian_field(rng, 30, 1.5).ravel()
    z[::17] = np.nan
    res = stats.block_bootstrap(pts, z, 3.2, n_boot=100, seed=1)
    assert res.statistic == pytest.approx(np.nanmean(z))
    assert res.ci_low <= res.statistic <= res.ci_high
    assert res.n_cells == np.count_nonzero(~np.isnan(z))
    # bounding box 14.5 mm wide -> round(14.5/3.2) = 5 blocks per axis
    assert res.n_blocks == 25
    assert res.block_width == pytest.approx(14.5 / 5)
    assert res.replicates.shape == (100,)
    again = stats.block_bootstrap(pts, z, 3.2, n_boot=100, seed=1)
    np.testing.assert_array_equal(res.replicates, again.replicates)
    d = res.as_dict()
    assert "replicates" not in d and d["statistic_name"] == "mean"
    med = stats.block_bootstrap(pts, z, 3.2, "median", n_boot=20, seed=1)
    assert med.statistic == pytest.approx(np.nanmedian(z))
    own = stats.block_bootstrap(pts, z, 3.2, lambda v: float(np.mean(v < 1.15)), n_boot=20)
    assert own.statistic == pytest.approx(np.mean(z[~np.isnan(z)] < 1.15))


def test_block_bootstrap_distance_to_a_reference():
    rng = np.random.default_rng(32)
    pts = grid_points(40)
    scan = 1.15 + 0.02 * gaussian_field(rng, 40, 1.5).ravel()
    same = [1.15 + 0.02 * gaussian_field(rng, 40, 1.5).ravel() for _ in range(3)]
    shifted = [c + 0.01 for c in same]
    w_same = stats.block_bootstrap_distance(pts, scan, same, 8.0, n_boot=100, seed=2)
    w_shift = stats.block_bootstrap_distance(pts, scan, shifted, 8.0, n_boot=100, seed=2)
    assert w_same.statistic == pytest.approx(
        sps.wasserstein_distance(scan, np.concatenate(same))
    )
    assert w_same.statistic_name == "wasserstein"
    assert w_shift.ci_low > w_same.ci_high  # a half-sd shift separates clearly
    ks = stats.block_bootstrap_distance(pts, scan, same, 8.0, metric="ks", n_boot=50, seed=2)
    assert 0 <= ks.ci_low <= ks.ci_high <= 1


def test_block_bootstrap_bad_input():
    pts = grid_points(10)
    z = np.full(100, 1.15)
    with pytest.raises(ValueError, match="block_size"):
        stats.block_bootstrap(pts, z, -1.0)
    with pytest.raises(ValueError, match="block_size"):
        stats.block_bootstrap(pts, z, float("nan"))
    with pytest.raises(ValueError, match="non-empty block"):
        stats.block_bootstrap(pts, z, 50.0)
    with pytest.raises(ValueError, match="shape"):
        stats.block_bootstrap(pts, z[:-1], 2.0)
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        stats.block_bootstrap(pts[:, 0], z, 2.0)
    with pytest.raises(ValueError, match="no finite"):
        stats.block_bootstrap(pts, np.full(100, np.nan), 2.0)
    with pytest.raises(ValueError, match="outside region"):
        stats.block_bootstrap(pts, z, 2.0, region=(0, 5, 0, 5))
    with pytest.raises(ValueError, match="level"):
        stats.block_bootstrap(pts, z, 2.0, level=1.5)
    with pytest.raises(ValueError, match="n_boot"):
        stats.block_bootstrap(pts, z, 2.0, n_boot=0)
    with pytest.raises(ValueError, match="statistic"):
        stats.block_bootstrap(pts, z, 2.0, "wasserstein")
    with pytest.raises(ValueError, match="metric"):
        stats.block_bootstrap_distance(pts, z, z, 2.0, metric="mean")


# ---------------------------------------------------------------------------
# Bootstrap band of P(ζ)
# ---------------------------------------------------------------------------


def test_bootstrap_band_normalisation_matches_zeta_distribution():
    rng = np.random.default_rng(40)
    configs = random_effect_configs(rng, 8, 300)
    configs[0][:5] = np.nan
    band = stats.bootstrap_band(configs, n_boot=300, seed=3)
    ref = zeta_distribution(np.concatenate(configs))
    np.testing.assert_array_equal(band.edges, ref.edges)
    np.testing.assert_allclose(band.p, ref.density)
    widths = np.diff(band.edges)
    assert np.sum(band.mean * widths) == pytest.approx(1.0)
    assert np.all(band.low <= band.high)
    assert np.all(band.low <= band.mean + 1e-12) and np.all(band.mean <= band.high + 1e-12)
    assert np.max(band.high - band.low) > 0
    assert band.n_configs == 8 and band.centers.shape == band.p.shape


def test_bootstrap_band_identical_configurations_has_zero_width():
    z = np.random.default_rng(41).normal(1.15, 0.03, 500)
    band = stats.bootstrap_band([z, z, z], bins=20, n_boot=50, seed=0)
    np.testing.assert_allclose(band.low, band.high)
    np.testing.assert_allclose(band.mean, band.p)


def test_bootstrap_band_narrows_with_more_packings():
    rng = np.random.default_rng(42)
    edges = np.linspace(1.0, 1.3, 31)
    few = stats.bootstrap_band(random_effect_configs(rng, 4, 300), edges, n_boot=400, seed=1)
    many = stats.bootstrap_band(random_effect_configs(rng, 32, 300), edges, n_boot=400, seed=1)
    assert np.mean(many.high - many.low) < 0.6 * np.mean(few.high - few.low)


def test_bootstrap_band_bad_input():
    z = np.linspace(1.1, 1.2, 30)
    with pytest.raises(ValueError, match="at least 2"):
        stats.bootstrap_band([z])
    with pytest.raises(ValueError, match="level"):
        stats.bootstrap_band([z, z], level=0.0)
    with pytest.raises(ValueError, match="bin"):
        stats.bootstrap_band([z, z], bins=np.array([1.2, 1.1]))


# ---------------------------------------------------------------------------
# Kernels: no constants frozen into Numba's on-disk cache
# ---------------------------------------------------------------------------


def test_permutation_kernel_reads_only_modules_builtins_and_its_own_files_kernels():
    mod = stats_configurations
    kernels = [f for f in vars(mod).values()
               if numba.extending.is_jitted(f) and f.py_func.__module__ == mod.__name__]
    assert kernels
    for fn in kernels:
        for ins in dis.get_instructions(fn.py_func):
            if ins.opname != "LOAD_GLOBAL":
                continue
            name = ins.argval
            if name not in fn.py_func.__globals__:
                assert hasattr(builtins, name), name
                continue
            value = fn.py_func.__globals__[name]
            if numba.extending.is_jitted(value):
                assert value.py_func.__code__.co_filename == fn.py_func.__code__.co_filename
            else:
                assert isinstance(value, types.ModuleType), f"{fn.__name__} reads {name}"
