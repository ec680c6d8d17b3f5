"""Tapping protocol pieces against spec §2, §4, §5: schedule, expansion,
velocity draw, initial state, free surface and measuring region."""

import math

import numpy as np
import pytest

from compare import regions
from granular import initial_state, material, runspec, tap
from granular.schedule import Schedule

D = 0.01784  # spec §2


# ----------------------------------------------------------------- schedule
def test_schedule_parse_expands_segments_in_order():
    s = Schedule.parse("3@0.03, 2@0.005")
    assert len(s) == 5
    assert s.xis().tolist() == [0.03, 0.03, 0.03, 0.005, 0.005]
    assert [s.xi_at(t) for t in (1, 3, 4, 5)] == [0.03, 0.03, 0.005, 0.005]
    assert Schedule.parse(str(s)) == s
    assert s.to_list() == [[3, 0.03], [2, 0.005]]


def test_schedule_constant_equals_single_segment():
    assert Schedule.constant(7, 0.007) == Schedule([(7, 0.007)])
    assert list(Schedule.constant(2, 0.01)) == [0.01, 0.01]


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "TAPS@XI"),
        ("30", "must be TAPS@XI"),
        ("x@0.03", "TAPS must be a positive integer"),
        ("30@abc", "XI must be a number"),
        ("0@0.03", "positive integer"),
        ("30@3", "fraction in (0, 1)"),
        ("30@-0.01", "fraction in (0, 1)"),
        ("30@0.03,,5@0.01", "must be TAPS@XI"),
    ],
)
def test_schedule_parse_rejects_bad_text_with_clear_message(text, fragment):
    with pytest.raises(ValueError) as err:
        Schedule.parse(text)
    assert fragment in str(err.value)


def test_schedule_xi_at_out_of_range():
    with pytest.raises(ValueError, match=r"tap must be in 1\.\.2"):
        Schedule.constant(2, 0.03).xi_at(3)


# ---------------------------------------------------------------- expansion
def test_expand_scales_heights_only_and_never_brings_disks_closer():
    rng = np.random.default_rng(3)
    p = np.column_stack([rng.random(200), rng.uniform(0.01, 0.3, 200)])
    q = tap.expand(p, 0.03)
    np.testing.assert_array_equal(q[:, 0], p[:, 0])
    np.testing.assert_array_equal(q[:, 1], p[:, 1] * 1.03)
    assert np.shares_memory(p, q) is False
    dp = np.linalg.norm(p[:, None] - p[None], axis=-1)
    dq = np.linalg.norm(q[:, None] - q[None], axis=-1)
    assert np.all(dq >= dp - 1e-15)


# ------------------------------------------------------------ velocity draw
def test_thermal_scales_formula():
    # <ΔE_p> = m g ξ <y>; v_T = sqrt(2<ΔE_p>/m); ω_T = sqrt(2<ΔE_p>/I), I = q m (d/2)^2
    v_t, w_t = tap.thermal_scales(0.2, 0.03, D, 0.5)
    de = 1.0 * 1.0 * 0.03 * 0.2
    assert v_t == pytest.approx(math.sqrt(2 * de), rel=1e-15)
    assert w_t == pytest.approx(math.sqrt(2 * de / (0.5 * (D / 2) ** 2)), rel=1e-15)
    v_t2, _ = tap.thermal_scales(0.2, 0.03, D, 0.5, gravity=4.0)
    assert v_t2 == pytest.approx(2 * v_t)


def test_tap_velocities_are_centred_uniform_draws_in_spec_ranges():
    n = 20000
    rng = np.random.default_rng(11)
    y = rng.uniform(0.01, 0.4, n)
    p = np.column_stack([rng.random(n), y])
    v_t, w_t = tap.thermal_scales(float(y.mean()), 0.03, D, 0.5)

    v, w = tap.tap_velocities(np.random.default_rng(5), p, 0.03, D, 0.5)
    # the same stream, drawn as spec §4 says: vx, vy ∈ U[-2v_T, 2v_T], ω ∈ U[-2ω_T, 2ω_T]
    ref = np.random.default_rng(5)
    raw_v = ref.uniform(-2 * v_t, 2 * v_t, size=(n, 2))
    raw_w = ref.uniform(-2 * w_t, 2 * w_t, size=n)
    np.testing.assert_array_equal(v, raw_v - raw_v.mean(axis=0))
    np.testing.assert_array_equal(w, raw_w)
    # zero total momentum (m = 1)
    assert np.all(np.abs(v.sum(axis=0)) < 1e-12 * n * v_t)
    # the raw draws fill exactly [-2v_T, 2v_T] and [-2ω_T, 2ω_T]
    raw_back = v + raw_v.mean(axis=0)
    assert raw_back.min() >= -2 * v_t - 1e-15 and raw_back.max() <= 2 * v_t + 1e-15
    assert raw_back.min() < -1.99 * v_t and raw_back.max() > 1.99 * v_t
    assert np.abs(w).max() <= 2 * w_t and np.abs(w).max() > 1.99 * w_t
    # uniform on [-2a, 2a] has variance (4a)^2 / 12
    assert v.var(axis=0) == pytest.approx([(4 * v_t) ** 2 / 12] * 2, rel=0.03)
    assert w.var() == pytest.approx((4 * w_t) ** 2 / 12, rel=0.03)


def test_tap_velocities_scale_with_sqrt_xi_and_height():
    p = np.column_stack([np.linspace(0, 1, 100, endpoint=False), np.full(100, 0.1)])
    v1, w1 = tap.tap_velocities(np.random.default_rng(0), p, 0.01, D, 0.5)
    v4, w4 = tap.tap_velocities(np.random.default_rng(0), p, 0.04, D, 0.5)
    np.testing.assert_allclose(v4, 2 * v1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(w4, 2 * w1, rtol=1e-12)


# ------------------------------------------------------------ initial state
@pytest.mark.parametrize("n", [2, 30, 300, 1000])
def test_initial_positions_nonoverlapping_inside_strip(n):
    p = initial_state.initial_positions(n, np.random.default_rng(n), D)
    assert p.shape == (n, 2)
    assert np.all((p[:, 0] >= 0) & (p[:, 0] < 1))
    assert p[:, 1].min() >= D  # clear of every bed disk (centres on y = 0)
    dx = p[:, None, 0] - p[None, :, 0]
    dx -= np.round(dx)  # minimum image, period 1
    r = np.hypot(dx, p[:, None, 1] - p[None, :, 1])
    np.fill_diagonal(r, np.inf)
    assert r.min() >= D * (1 - 1e-12)


def test_initial_positions_fill_fraction_half_and_deterministic():
    n = 1000
    top = initial_state.fill_height(n, D)
    p = initial_state.initial_positions(n, np.random.default_rng(1), D)
    assert p[:, 1].max() <= top - D / 2
    # strip [d/2, H0] x [0, 1) holds the disks at packing fraction 0.5 (spec §2)
    assert n * math.pi * D**2 / 4 / (top - D / 2) == pytest.approx(0.5, rel=1e-12)
    assert top == pytest.approx(0.5, abs=D)  # "up to 0.5 L" of the paper
    q = initial_state.initial_positions(n, np.random.default_rng(1), D)
    np.testing.assert_array_equal(p, q)


# ------------------------------------------------- free surface and density
def _square_lattice(rows: int, d: float):
    """Rows of touching disks, centres at y = (k + 1/2) d, x = (j + 1/2) d; L = 1."""
    per_row = round(1 / d)
    x = (np.arange(per_row) + 0.5) * d
    return np.array([(xx, (k + 0.5) * d) for k in range(rows) for xx in x])


def test_surface_height_is_mean_column_top():
    d = 1 / 56
    p = _square_lattice(10, d)
    assert regions.surface_height(p, d) == pytest.approx(10 * d, rel=1e-14)
    # remove the top row in the first half of the box: h_s drops by d on half the columns
    keep = ~((p[:, 1] > 9 * d) & (p[:, 0] < 0.5))
    ncol = round(1 / (2 * d))  # 28 columns of width 2d
    assert regions.surface_height(p[keep], d) == pytest.approx(10 * d - d * 14 / ncol)


def test_surface_height_counts_empty_column_at_bed_top():
    d = D
    ncol = round(1 / (2 * d))
    p = np.array([[0.5 / ncol, 0.1]])  # one disk in column 0
    expected = ((0.1 + d / 2) + (ncol - 1) * d / 2) / ncol
    assert regions.surface_height(p, d) == pytest.approx(expected)


def test_measuring_region_is_spec_rectangle():
    d = 1 / 56
    p = _square_lattice(12, d)
    x0, x1, y0, y1 = regions.measuring_region(p, d)
    assert (x0, x1) == (0.0, 1.0)
    assert y0 == pytest.approx(3 * d) and y1 == pytest.approx(12 * d - 3 * d)
    assert regions.measuring_region(_square_lattice(5, d), d) is None  # too shallow
    assert math.isnan(regions.packing_density(_square_lattice(5, d), d))


def test_density_of_square_lattice_is_pi_over_4():
    # region edges at 3d and (K-3)d fall between rows: exactly π/4 per unit cell
    d = 1 / 56
    for rows in (8, 15):
        p = _square_lattice(rows, d)
        assert regions.packing_density(p, d) == pytest.approx(math.pi / 4, rel=1e-12)


def test_density_counts_disks_across_the_periodic_edge():
    d = 1 / 56
    p = _square_lattice(10, d)
    shifted = p.copy()
    shifted[:, 0] = np.mod(shifted[:, 0] + 0.3 * d, 1.0)  # some disks now straddle x = 0
    assert regions.packing_density(shifted, d) == pytest.approx(math.pi / 4, rel=1e-12)


# --------------------------------------------------------- specs, materials
def test_material_params_presets_and_custom():
    a = material.material_params("a")
    assert (a["name"], a["eps0"], a["mu"]) == ("A", 0.6, 0.4)
    b = material.material_params({"eps0": 0.9, "mu": 0.2, "beta0": 0.5, "v0": 0.02, "q": 0.5})
    assert b["name"] == "B"
    c = material.material_params({"name": "steel", "eps0": 0.8, "mu": 0.1, "beta0": 0.5,
                                 "v0": None, "q": 0.5})
    assert c["name"] == "steel" and c["v0"] is None
    with pytest.raises(ValueError, match="'A' or 'B'"):
        material.material_params("C")
    with pytest.raises(ValueError, match="eps0"):
        material.material_params({"eps0": 1.5, "mu": 0.2, "beta0": 0.5, "v0": 0.02, "q": 0.5})


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({}, "exactly one of schedule"),
        ({"schedule": Schedule.constant(1, 0.03), "target": 0.8}, "exactly one of schedule"),
        ({"target": 1.2}, "target density"),
        ({"target": 0.8, "tolerance": 0.0}, "tolerance"),
        ({"target": 0.8, "max_taps": 0}, "max_taps"),
        ({"target": 0.8, "xi": 0.0}, "xi"),
        ({"schedule": Schedule.constant(1, 0.03), "n": 1}, "n must be"),
        ({"schedule": Schedule.constant(1, 0.03), "seed": -1}, "seed must be"),
        ({"schedule": Schedule.constant(1, 0.03), "save_every": 0}, "save_every"),
    ],
)
def test_runspec_validation(kwargs, fragment):
    with pytest.raises(ValueError) as err:
        runspec.RunSpec(**kwargs)
    assert fragment in str(err.value)


def test_run_seeds_are_spawned_children_independent_of_run_count():
    rng0, s0 = runspec.run_seeds(7, 0)
    rng2, s2 = runspec.run_seeds(7, 2)
    child2 = np.random.SeedSequence(7).spawn(5)[2]
    assert s2["spawn_key"] == list(child2.spawn_key) == [2]
    ref = np.random.Generator(np.random.PCG64(child2.spawn(2)[1]))
    assert rng2.random() == ref.random()
    assert s0["bed_seed"] != s2["bed_seed"]
    again, _ = runspec.run_seeds(7, 0)
    assert rng0.random() == again.random()
