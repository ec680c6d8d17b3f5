"""Physics of the tapping protocol with the real engine (small N, few taps):
tapping compacts the loose initial state, every packing is a valid static
packing, and a run is a deterministic function of its seed."""

import numpy as np
import pytest

from compare import config as ccfg
from granular import schedule, tapping

# N = 500 gives ~9 layers, so the spec §5 region (3 d from floor and surface) is
# ~3 d high; N = 300 packs only ~5 layers and leaves no region at all.
N = 500
D = 0.01784
TAPS = 6


def _assert_valid_packing(p, bed_x, d=D):
    assert p.shape == (N, 2) and np.all(np.isfinite(p))
    assert np.all((p[:, 0] >= 0) & (p[:, 0] < 1))
    assert p[:, 1].min() >= d / 2 * (1 - 1e-9)  # above the floor
    dx = p[:, None, 0] - p[None, :, 0]
    dx -= np.round(dx)
    r = np.hypot(dx, p[:, None, 1] - p[None, :, 1])
    np.fill_diagonal(r, np.inf)
    assert r.min() >= d * (1 - 1e-9)  # no overlap beyond 1e-9 d (spec §4)
    bx = p[:, None, 0] - bed_x[None, :]
    bx -= np.round(bx)
    assert np.hypot(bx, p[:, None, 1]).min() >= d * (1 - 1e-9)  # nor with the bed


@pytest.mark.parametrize("xi", [0.03, 0.007])
@pytest.mark.parametrize("material", ["A", "B"])
def test_tapping_compacts_the_loose_initial_state(material, xi):
    gains = []
    for seed in (100, 101):
        res = tapping.run(schedule.Schedule.constant(TAPS, xi), n=N, material=material,
                          seed=seed, save_every=TAPS)
        rho = res.table["rho"].to_numpy()
        assert res.table["tap"].tolist() == list(range(TAPS + 1))
        assert np.all(np.isfinite(rho)) and np.all((rho > 0.7) & (rho < ccfg.HEX_CLOSE_PACKING))
        assert (res.table["events"] > 0).all()
        for tap in (0, TAPS):
            _assert_valid_packing(res.packings[tap], res.bed_x)
        # the late taps are denser than the start, in every run ...
        assert rho[-3:].mean() > rho[0]
        gains.append(rho[-3:].mean() - rho[0])
    # ... and on average by a margin well above the tap-to-tap noise (~0.005)
    assert np.mean(gains) > 0.008


def test_run_is_deterministic_and_schedule_sets_xi_per_tap():
    kw = dict(n=N, material="B", seed=7)
    a = tapping.run("2@0.03,2@0.005", **kw)
    b = tapping.run(schedule.Schedule([(2, 0.03), (2, 0.005)]), **kw)
    assert a.table["xi"].tolist() == [0.0, 0.03, 0.03, 0.005, 0.005]
    np.testing.assert_array_equal(a.table["rho"], b.table["rho"])
    np.testing.assert_array_equal(a.table["events"], b.table["events"])
    for tap in range(5):
        np.testing.assert_array_equal(a.packings[tap], b.packings[tap])
    np.testing.assert_array_equal(a.bed_x, b.bed_x)
    # tap 0 is the same initial state whatever the schedule (same seed stream)
    c = tapping.run("1@0.01", **kw)
    np.testing.assert_array_equal(c.packings[0], a.packings[0])
    assert c.table["rho"].iloc[1] != a.table["rho"].iloc[1]
