"""Physics tests of the event-driven engine (granular.System), default size.

Heavier versions (1000-disk settles, 10^6 elastic collisions) are in
``tests/test_engine_slow.py`` (marked slow).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granular import MATERIAL_A, MATERIAL_B, Material, System, _cells, _event_times, config
from granular.system import _loose_positions, make_rough_bed

D = config.DIAMETER
A = 0.5 * D
ELASTIC_SMOOTH = Material(eps0=1.0, mu=0.0, v0=None)


# ----------------------------------------------------------------- helpers
def drop_sequence(h, g, eps_of, vcut):
    """Impacts of a disk released at rest a height h above its floor contact,
    with the engine's documented rules (config): normal speeds below ``vcut``
    are elastic (ZENO_SPEED for constant ε, none for ε(v)); the disk rests after
    REST_COLLISIONS consecutive collisions each leaving it below
    REST_ENERGY_TRANS.  Returns (impact times, post speeds)."""
    t = math.sqrt(2 * h / g)
    u = math.sqrt(2 * g * h)
    times, posts = [], []
    nlow = 0
    while True:
        post = u if u < vcut else eps_of(u) * u
        times.append(t)
        posts.append(post)
        nlow = nlow + 1 if 0.5 * post * post < config.REST_ENERGY_TRANS else 0
        if nlow >= config.REST_COLLISIONS:
            return times, posts
        t += 2 * post / g
        u = post


def gap_below(pos, bed_x, d, period):
    """For each disk, the smallest surface gap (units of d) to a disk or bed disk
    whose centre is lower."""
    allc = np.vstack([pos, np.column_stack([bed_x, np.zeros_like(bed_x)])])
    out = np.full(len(pos), np.inf)
    for i in range(len(pos)):
        rx = pos[i, 0] - allc[:, 0]
        rx -= period * np.round(rx / period)
        ry = pos[i, 1] - allc[:, 1]
        r = np.hypot(rx, ry)
        r[i] = np.inf
        lower = ry > 0
        if lower.any():
            out[i] = (r[lower].min() - d) / d
    return out


def assert_no_overlap(s: System, tol=config.OVERLAP_TOL):
    dmin, ymin = s.min_distance()
    assert dmin >= s.d * (1 - tol), f"overlap: min distance {dmin / s.d} d"
    if s.floor:
        assert ymin >= 0.5 * s.d - tol * s.d


def lattice_gas(n_side, phi, seed, height=1.0):
    n = n_side * n_side
    d = math.sqrt(4 * phi * height / (math.pi * n))
    xs = (np.arange(n_side) + 0.5) / n_side
    x, y = np.meshgrid(xs, xs * height)
    pos = np.column_stack([x.ravel(), y.ravel()])
    rng = np.random.default_rng(seed)
    vel = rng.normal(size=(n, 2))
    vel -= vel.mean(axis=0)
    return pos, vel, d


# ----------------------------------------------------------------- single disk
def test_free_flight_is_exact_parabola_and_wraps():
    s = System([[0.95, 0.3]], D, MATERIAL_B, velocities=[[0.7, 0.4]], floor=False)
    r = s.advance(0.5)
    assert s.time == 0.5 and r.reason == "time"
    x, y = s.positions[0]
    assert x == pytest.approx((0.95 + 0.35) % 1.0, abs=1e-15)
    assert y == pytest.approx(0.3 + 0.4 * 0.5 - 0.5 * 0.25, abs=1e-15)
    assert s.velocities[0, 1] == pytest.approx(0.4 - 0.5, abs=1e-15)
    assert r.cell_crossings > 0 and s.n_collisions == 0 and s.n_wall_collisions == 0


def test_periodic_y_wraps():
    s = System([[0.5, 0.9]], D, ELASTIC_SMOOTH, velocities=[[0.0, 1.0]], height=1.0,
               gravity=0.0, floor=False)
    s.advance(0.25)
    assert s.positions[0, 1] == pytest.approx(0.15, abs=1e-14)


@pytest.mark.parametrize("eps0", [0.8, 0.5])
def test_drop_constant_restitution(eps0):
    """Bounce times and heights of the analytic sequence; rest at y = d/2; total
    time against the Zeno limit √(2h/g)(1+ε)/(1-ε)."""
    mat = Material(eps0=eps0, mu=0.4, v0=None)
    h, g = 0.1, 1.0
    times, posts = drop_sequence(h, g, lambda u: eps0, config.ZENO_SPEED)
    s = System([[0.3, A + h]], D, mat, gravity=g)
    for k in range(6):
        t_apex = times[k] + posts[k] / g
        s.advance(t_apex - s.time)
        assert s.n_wall_collisions == k + 1
        assert s.positions[0, 1] == pytest.approx(A + posts[k] ** 2 / (2 * g), rel=1e-12)
        assert abs(s.velocities[0, 1]) < 1e-12
        assert s.velocities[0, 0] == 0.0 and s.omegas[0] == 0.0
    r = s.settle()
    assert r.all_at_rest and r.reason == "at_rest"
    assert s.at_rest[0]
    assert s.time == pytest.approx(times[-1], rel=1e-12)
    assert s.n_wall_collisions == len(times)
    assert abs(s.positions[0, 1] - A) < 1e-12 * D
    t_zeno = math.sqrt(2 * h / g) * (1 + eps0) / (1 - eps0)
    if min(posts) >= config.ZENO_SPEED:  # no elastic cutoff: pure geometric series
        assert t_zeno - s.time == pytest.approx(2 * posts[-1] / (g * (1 - eps0)), rel=1e-9)
    else:  # the elastic cutoff (ours) makes the last hops longer than the series
        assert s.time > times[0]
    assert s.time < t_zeno + 2 * config.REST_COLLISIONS * config.ZENO_SPEED / g


@pytest.mark.parametrize("material", [MATERIAL_A, MATERIAL_B], ids=["A", "B"])
def test_drop_velocity_dependent_restitution(material):
    """u_{k+1} = ε(u_k) u_k (Eq. A4) at every speed (no cutoff with ε(v))."""
    h, g = 0.05, 1.0
    times, posts = drop_sequence(h, g, material.restitution, 0.0)
    s = System([[0.6, A + h]], D, material, gravity=g, bed=None)
    for k in range(8):
        s.advance(times[k] + posts[k] / g - s.time)
        assert s.n_wall_collisions == k + 1
        assert s.positions[0, 1] == pytest.approx(A + posts[k] ** 2 / (2 * g), rel=1e-11)
    r = s.settle()
    assert r.all_at_rest
    assert s.time == pytest.approx(times[-1], rel=1e-12)
    assert abs(s.positions[0, 1] - A) < 1e-12 * D


def test_disk_on_top_of_bed_disk_rests_at_once():
    """Touching, v = 0, pulled into the contact by gravity: zero-impulse
    collisions at t = 0 until the energy rule freezes it (no hang, no motion).
    With the balance test (ours, the default) that frozen disk stands on one
    contact, so the settle releases it: it rolls off and comes to rest on the
    floor (y = d/2), where it stands."""
    s = System([[0.5, D]], D, MATERIAL_A, bed=[0.5], balance=False)
    r = s.settle()
    assert r.all_at_rest and s.time == 0.0
    assert r.rest_disk_collisions == 0 and r.bed_collisions == config.REST_COLLISIONS
    np.testing.assert_array_equal(s.positions, [[0.5, D]])
    s = System([[0.5, D]], D, MATERIAL_A, bed=[0.5])
    r = s.settle()
    assert r.all_at_rest and r.stability["released"] == 1
    assert r.stability["unbalanced_at_rest"] == 0
    assert abs(s.positions[0, 1] - A) <= 1e-2 * D
    assert r.stability["release_energy"] <= (
        2 * config.DETACH_SPEED ** 2 * config.STABLE_KICKS_MAX)


def test_sliding_disk_reaches_rolling_speed():
    """A disk launched sliding on the flat floor: Coulomb friction brings it to
    rolling at v0 / (1 + q) (hard-disk mechanics), through the detachment hops
    (ours).  A rolling disk on a flat floor never rests: settle must still return."""
    v0 = 0.5
    s = System([[0.1, A]], D, MATERIAL_B, velocities=[[v0, 0.0]], bed=None)
    s.advance(1.5)  # sliding phase lasts v0 / (μ g (1 + 1/q)) = 0.83
    vx = s.velocities[0, 0]
    assert vx == pytest.approx(v0 / (1 + MATERIAL_B.q), rel=0.02)
    assert abs(vx + A * s.omegas[0]) < 0.01 * v0  # contact point nearly at rest
    assert s.counters()["detachments"] > 0
    assert s.positions[0, 1] < A + config.DETACH_SPEED ** 2 / 2 + 1e-12
    r = s.settle(max_events=20_000)
    assert r.reason == "max_events" and not r.all_at_rest
    assert_no_overlap(s)


# ----------------------------------------------------------------- touching input
def test_touching_approaching_pair_collides_at_once():
    gap = -5e-10 * D  # overlap within the input tolerance
    pos = [[0.5, 0.5], [0.5 + D + gap, 0.5]]
    s = System(pos, D, ELASTIC_SMOOTH, velocities=[[0.1, 0.0], [-0.1, 0.0]], gravity=0.0,
               floor=False)
    r = s.advance(1e-9)
    assert s.n_collisions == 1
    np.testing.assert_allclose(s.velocities, [[-0.1, 0.0], [0.1, 0.0]], atol=1e-15)
    assert r.corrections["overlap_corrections"] == 1
    # the same overlapping pair receding is left alone
    s = System(pos, D, ELASTIC_SMOOTH, velocities=[[-0.1, 0.0], [0.1, 0.0]], gravity=0.0,
               floor=False)
    s.advance(1.0)
    assert s.n_collisions == 0


def test_rebuilt_from_settled_state_reproduces_rest():
    """The tapping layer builds a fresh System from settled positions (contacts
    with gaps ~1e-16 d): accepted, and it re-settles at once, moving only by the
    small gaps the rest rule left (disks frozen mid-hop, < 0.01 d)."""
    pos = _loose_positions(150, D, 1.0, 2 * D, 0.3, seed=4)
    s = System(pos, D, MATERIAL_B, bed="rough", seed=4)
    assert s.settle().all_at_rest
    p1 = s.positions
    s2 = System(p1, D, MATERIAL_B, bed=s.bed_x)
    np.testing.assert_array_equal(s2.bed_x, s.bed_x)
    r = s2.settle()
    assert r.all_at_rest and r.zeno["forced_rests"] == 0
    assert np.abs(s2.positions - p1).max() < 0.01 * D
    assert r.time < 0.2
    assert_no_overlap(s2)


# ----------------------------------------------------------------- elastic gas
def test_elastic_gas_conserves_energy_momentum_and_henderson_pressure():
    pos, vel, d = lattice_gas(16, 0.4, seed=1)
    s = System(pos, d, ELASTIC_SMOOTH, velocities=vel, height=1.0, gravity=0.0, floor=False)
    e0 = s.kinetic_energy
    p0 = s.velocities.sum(axis=0)
    s.advance(1.0)  # melt the lattice
    c0, v0, t0 = s.n_collisions, s.virial, s.time
    for _ in range(40):
        s.advance(0.2)
        assert_no_overlap(s)
    n_coll = s.n_collisions - c0
    assert n_coll > 80_000
    assert s.kinetic_energy == pytest.approx(e0, rel=1e-12)
    np.testing.assert_allclose(s.velocities.sum(axis=0), p0, atol=1e-12)
    # virial pressure vs the Henderson equation of state of hard disks
    n = len(pos)
    temp = s.kinetic_energy / n  # 2D, m = 1: KE = N kT
    z = 1 + (s.virial - v0) / (2 * (s.time - t0) * n * temp)
    phi = 0.4
    z_henderson = (1 + phi**2 / 8) / (1 - phi) ** 2
    assert z == pytest.approx(z_henderson, rel=0.03)
    c = s.counters()
    assert c["overlap_corrections"] == 0 and c["time_clamps"] == 0


def test_elastic_rough_disks_under_gravity_conserve_energy():
    """ε = 1, β0 = 1 and huge μ (always sticking, β = 1): the Walton rule
    conserves energy including rotation; under gravity with a rough bed and a
    floor this exercises floor, bed (quartic) and cell-crossing events."""
    mat = Material(eps0=1.0, mu=1e6, beta0=1.0, v0=None)
    pos = _loose_positions(200, D, 1.0, 2 * D, 0.25, seed=2)
    rng = np.random.default_rng(3)
    vel = rng.uniform(-0.6, 0.6, size=(200, 2))
    om = rng.uniform(-40, 40, size=200)
    s = System(pos, D, mat, velocities=vel, omegas=om, bed="rough", seed=2)

    def energy():
        return s.kinetic_energy + s.potential_energy

    e0 = energy()
    for _ in range(40):
        s.advance(0.2)
        assert_no_overlap(s)
    c = s.counters()
    assert c["freezes"] == 0
    assert c["bed_collisions"] > 1000 and c["pair_collisions"] > 10_000
    assert energy() == pytest.approx(e0, rel=1e-11)


# ----------------------------------------------------------------- settling
@pytest.mark.parametrize("material", [MATERIAL_A, MATERIAL_B], ids=["A", "B"])
def test_settle_small(material):
    n = 250
    pos = _loose_positions(n, D, 1.0, 2 * D, 0.3, seed=11)
    s = System(pos, D, material, bed="rough", seed=11)
    pe0 = s.potential_energy
    e_prev = pe0
    while True:  # settle in chunks, checking overlaps and energy at intermediate times
        r = s.settle(max_events=40_000)
        assert_no_overlap(s)
        e = s.kinetic_energy + s.potential_energy
        # collisions never add energy; the release starts (ours) add a counted bit
        assert e <= e_prev * (1 + 1e-12) + r.stability["release_energy"]
        e_prev = e
        if r.reason != "max_events":
            break
    assert r.all_at_rest and r.reason == "at_rest"
    assert s.at_rest.all() and s.kinetic_energy == 0.0
    assert s.potential_energy < pe0
    c = s.counters()
    assert c["freezes"] == n + c["releases"] and c["forced_rests"] <= n // 100
    # every collision is counted once per disk that took part
    assert s.collisions_per_disk.sum() == 2 * s.n_collisions + s.n_wall_collisions
    # nobody was frozen in mid-air: something lies below every disk within a hop
    assert gap_below(s.positions, s.bed_x, D, 1.0).max() < 0.02


def test_settle_summary_and_determinism():
    pos = _loose_positions(120, D, 1.0, 2 * D, 0.3, seed=5)
    runs = []
    for _ in range(2):
        s = System(pos, D, MATERIAL_A, bed="rough", seed=5)
        runs.append((s.settle(), s.positions))
    (r1, p1), (r2, p2) = runs
    np.testing.assert_array_equal(p1, p2)
    assert (r1.events, r1.pair_collisions, r1.wall_collisions, r1.time) == (
        r2.events, r2.pair_collisions, r2.wall_collisions, r2.time)
    assert r1.events >= r1.pair_collisions + r1.wall_collisions + r1.cell_crossings
    assert r1.wall_collisions == r1.floor_collisions + r1.bed_collisions + r1.rest_disk_collisions
    epd = r1.events_per_disk
    assert epd["min"] <= epd["median"] <= epd["max"] and 0 < epd["top1pct_share"] <= 1
    assert set(r1.as_dict()) >= {"events", "wall_seconds", "corrections", "zeno"}
    assert r1.wall_seconds >= 0


def test_settle_always_returns():
    s = System([[0.5, 0.5]], D, ELASTIC_SMOOTH, velocities=[[0.3, 0.1]], gravity=0.0,
               floor=False, height=1.0)
    r = s.settle(max_events=1000)
    assert r.reason == "max_events" and not r.all_at_rest
    still = System([[0.5, 0.5]], D, ELASTIC_SMOOTH, gravity=0.0, floor=False, height=1.0)
    assert still.settle().reason == "no_events"


@pytest.mark.parametrize("period", [2.0 * D, 2.3 * D, 3.5 * D])
def test_narrow_periodic_box(period):
    """Boxes of 1 and 2 cell columns (all periodic images are tested): elastic
    smooth disks under gravity conserve energy and never overlap an image."""
    pos = [[0.3 * period, 2 * D], [0.8 * period, 3.5 * D], [0.1 * period, 5 * D]]
    vel = [[0.3, 0.1], [-0.2, 0.0], [0.05, -0.3]]
    s = System(pos, D, ELASTIC_SMOOTH, velocities=vel, period=period)
    e0 = s.kinetic_energy + s.potential_energy
    for _ in range(50):
        s.advance(0.1)
        assert_no_overlap(s)
        assert np.all((s.positions[:, 0] >= 0) & (s.positions[:, 0] < period))
    assert s.n_collisions > 20 and s.n_wall_collisions > 20
    assert s.kinetic_energy + s.potential_energy == pytest.approx(e0, rel=1e-12)


def test_advance_with_an_event_budget_stops_early_and_resumes():
    pos, vel, d = lattice_gas(8, 0.4, seed=5)
    kw = dict(velocities=vel, height=1.0, gravity=0.0, floor=False)
    s = System(pos, d, ELASTIC_SMOOTH, **kw)
    e0 = s.kinetic_energy
    r = s.advance(10.0, max_events=500)
    assert r.reason == "max_events" and 0 < s.time < 10.0
    assert r.events + r.stale_events == 500
    assert_no_overlap(s)
    r = s.advance(10.0 - s.time)  # no budget: reaches the target exactly
    assert r.reason == "time" and s.time == 10.0
    assert s.kinetic_energy == pytest.approx(e0, rel=1e-12)
    with pytest.raises(ValueError, match="max_events=-1 must be a non-negative integer"):
        s.advance(1.0, max_events=-1)


def test_small_periodic_box_in_x_and_y():
    """1-2 cell columns and 2 cell rows, periodic both ways, g = 0: every image
    pair is tested (a disk sits in one neighbourhood array several times)."""
    period, height = 2.3 * D, 2.4 * D
    pos = [[0.2 * period, 0.3 * height], [0.7 * period, 0.8 * height]]
    vel = [[0.31, 0.17], [-0.2, 0.05]]
    s = System(pos, D, ELASTIC_SMOOTH, velocities=vel, period=period, height=height,
               gravity=0.0, floor=False)
    e0, p0 = s.kinetic_energy, s.velocities.sum(axis=0)
    for _ in range(100):
        s.advance(0.05)
        assert_no_overlap(s)
    assert s.n_collisions > 50 and s.counters()["cell_crossings"] > 50
    assert s.kinetic_energy == pytest.approx(e0, rel=1e-12)
    np.testing.assert_allclose(s.velocities.sum(axis=0), p0, atol=1e-13)


def test_neighbourhood_arrays_refuse_more_entries_than_positions_can_hold():
    """Entry positions are int16: widening past NBH_MAX_CAP is a clear error,
    not a silent wrap-around; up to the limit the entries are kept."""
    nbc = np.arange(32, dtype=np.int32).reshape(2, 16)
    wide = _cells.widen_nbh(nbc, 100)
    assert wide.shape[1] >= 100 and np.array_equal(wide[:, :16], nbc)
    with pytest.raises(ValueError, match="at most 32767"):
        _cells.widen_nbh(nbc, _cells.NBH_MAX_CAP)


def test_widening_full_neighbourhood_arrays_mid_run_changes_nothing():
    """Cell neighbourhood arrays cut to their current fill: the first crossing
    into a full array makes the kernel return for wider arrays and resume.  The
    run must be the one an untouched twin does, event for event."""
    pos, vel, d = lattice_gas(15, 0.6, seed=4)
    twin = [System(pos, d, ELASTIC_SMOOTH, velocities=vel, height=1.0, gravity=0.0,
                   floor=False) for _ in range(2)]
    arrays = list(twin[1]._arrays)
    cap0 = int(arrays[5].max())  # the fullest array is full
    arrays[4] = np.ascontiguousarray(arrays[4][:, :cap0])
    twin[1]._arrays = tuple(arrays)
    for s in twin:
        s.advance(1.0)
    assert twin[1]._arrays[4].shape[1] > cap0  # it was widened
    np.testing.assert_array_equal(twin[0].positions, twin[1].positions)
    np.testing.assert_array_equal(twin[0].velocities, twin[1].velocities)
    assert twin[0].counters() == twin[1].counters()
    assert twin[0].n_collisions > 1000


def test_far_flung_disk_does_not_blow_up_the_grid():
    s = System([[0.5, 0.5], [0.5, 1e6]], D, MATERIAL_A, velocities=[[0, 0], [0.1, -5.0]])
    assert s._arrays[5].size < 10_000  # cells
    s.advance(0.1)
    assert s.positions[1, 1] == pytest.approx(1e6 - 0.5 - 0.005, rel=1e-15)


# ----------------------------------------------------------------- bed
def test_rough_bed():
    x = make_rough_bed(1.0, D, seed=7)
    gaps = np.diff(np.concatenate([x, [x[0] + 1.0]]))
    assert gaps.sum() == pytest.approx(1.0, abs=1e-12)
    assert gaps.min() >= D
    assert gaps.max() <= 1.3 * D * 1.05  # nominal [d, 1.3 d], rescaled to tile L
    assert np.all((x >= 0) & (x < 1.0))
    np.testing.assert_array_equal(x, make_rough_bed(1.0, D, seed=7))
    assert not np.array_equal(x, make_rough_bed(1.0, D, seed=8))
    s = System([[0.5, 0.5]], D, MATERIAL_A, bed="rough", seed=7)
    np.testing.assert_array_equal(s.bed_x, x)


# ----------------------------------------------------------------- the quartic
def _f(r0, v, h, d, t):
    rx = r0[0] + v[0] * t
    ry = r0[1] + v[1] * t - h * t * t
    return rx * rx + ry * ry - d * d


def test_parabola_circle_root_never_misses_grazing():
    """Contact of a parabola with a fixed circle, built to graze: the circle's
    radius is the trajectory's minimal distance times (1 + δ).  A contact must be
    found exactly when δ > 0, and it must be the first one."""
    rng = np.random.default_rng(0)
    h = 0.5
    found = missed = 0
    for _ in range(400):
        r0 = rng.uniform(-0.05, 0.05, 2)
        v = rng.uniform(-0.4, 0.4, 2)
        T = rng.uniform(0.01, 0.3)
        ts = np.linspace(0, T, 4001)
        dist = np.sqrt(_f(r0, v, h, 0.0, ts))
        k = int(np.argmin(dist[1:-1])) + 1  # interior minimum only
        if k in (1, len(ts) - 2):
            continue
        lo, hi = ts[k - 1], ts[k + 1]
        for _ in range(200):  # golden-section refine of the minimum distance
            m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
            if _f(r0, v, h, 0, m1) < _f(r0, v, h, 0, m2):
                hi = m2
            else:
                lo = m1
        tmin = 0.5 * (lo + hi)
        rmin = math.sqrt(_f(r0, v, h, 0.0, tmin))
        if rmin < 1e-3 or dist[0] <= rmin * 1.01:
            continue
        for delta in (1e-9, -1e-9, 1e-6, -1e-6):
            d = rmin * (1 + delta)
            t = _event_times._t_static(r0[0], r0[1], v[0], v[1], h, d, T, 100)
            if delta > 0:
                assert t < T and t <= tmin + 1e-9
                assert abs(_f(r0, v, h, d, t)) < 1e-12 * d * d + 1e-18
                assert np.all(_f(r0, v, h, d, np.linspace(0, t, 200)[:-1]) > -1e-15 * d * d)
                found += 1
            else:
                assert t == math.inf
                missed += 1
    assert found > 200 and missed > 200


def test_parabola_circle_touching_start():
    # touching and moving away: no event now, the disk falls back later
    t = _event_times._t_static(0.0, D, 0.0, 0.1, 0.5, D, 1.0, 100)
    assert t == pytest.approx(0.2, rel=1e-12)
    # touching, at rest, gravity pulls it in: contact now
    assert _event_times._t_static(0.0, D, 0.0, 0.0, 0.5, D, 1.0, 100) == 0.0
    # touching from below and at rest: it falls away
    assert _event_times._t_static(0.0, -D, 0.0, 0.0, 0.5, D, 1.0, 100) == math.inf


# ----------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(positions=[[0.5, 0.5], [0.5 + 0.5 * D, 0.5]]), "disks 0 and 1 overlap"),
        (dict(positions=[[0.2, 0.5], [0.5, 0.5], [0.5, 0.5 + 0.9 * D]]), "disks 1 and 2 overlap"),
        (dict(positions=[[1.0, 0.5]]), "disk 0 at x=1.0 is outside the box"),
        (dict(positions=[[0.5, 0.5], [0.5, 0.001]]), "disk 1 at y=0.001 is below the floor"),
        (dict(positions=[[0.5, 0.5], [0.3, 0.011]], bed=[0.3]), "disk 1 overlaps bed disk 0"),
        (dict(positions=[[0.5, 0.5]], bed=[0.1, 0.1 + 0.5 * D]), "bed disks 0 and 1 overlap"),
        (dict(positions=[[0.5, 0.5]], bed="smooth"), "bed='smooth'"),
        (dict(positions=[[0.5, 0.5]], height=1.0), "requires floor=False"),
        (dict(positions=[[0.5, 0.5]], velocities=[[0.0, math.nan]]), r"velocities\[0\]"),
        (dict(positions=[[0.5, 0.5]], omegas=[1.0, 2.0]), "omegas must have shape"),
        (dict(positions=[0.5, 0.5]), "positions must have shape"),
        (dict(positions=[[0.5, 0.5]], period=D), "period="),
        (dict(positions=[[0.5, 0.5]], gravity=-1.0), "gravity=-1.0"),
        (dict(positions=[[0.5, 0.5]], material="steel"), "material="),
        (dict(positions=[[0.5, 0.5]], seed=-3), "seed=-3"),
        (dict(positions=[[0.5, 0.5]], d=0.0), "d=0.0"),
    ],
)
def test_bad_input_raises(kwargs, match):
    args = dict(d=D, material=MATERIAL_A)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        System(**args)


def test_bad_run_arguments():
    s = System([[0.5, 0.5]], D, MATERIAL_A)
    with pytest.raises(ValueError, match="dt="):
        s.advance(-1.0)
    with pytest.raises(ValueError, match="max_events="):
        s.settle(max_events=-5)
