"""Monte Carlo localisation: the likelihood field, the kernels against their plain reference, the motion
model, the gate and the pose carry, and the filter on synthetic scans of the furnished room (convergence,
kidnap, determinism)."""

import math

import numpy as np
import pytest

from discretizer.localisation import (
    LikelihoodField,
    MCLConfig,
    MonteCarloLocaliser,
    cluster_mean,
    log_likelihood,
    low_variance_resample,
    sample_motion,
)
from discretizer.localisation.reference import (
    cluster_mean_reference,
    even_beams_reference,
    field_distance,
    log_likelihood_reference,
    low_variance_reference,
    sample_motion_reference,
)
from discretizer.localisation.sensor_model import _even_beams, _pairwise_sum
from robotsim.interface import HardwareSpec, Odometry, Scan
from robotsim.noise import sample_odometry, wrap_angle
from robotsim.room import OBSTACLE_FILTER, Room, load_room
from tests.support import map_path

FURNISHED = map_path("furnished")
SPEC = HardwareSpec("lidar", radius=0.17, wheel_base=0.23, max_wheel_speed=0.3, max_wheel_accel=1.0,
                    brush_radius=0.15, dt=1 / 60)
RING = np.linspace(-math.pi, math.pi, 360, endpoint=False)
BLIND = Scan("lidar", 0.0, RING, np.full(360, np.inf), 0.15, 6.0)  # no echo: an update only moves the particles


def synthetic_scan(room, pose, odom, rng=None, sigma=0.0, dropout=0.0, angles=RING, range_min=0.15, range_max=6.0):
    """A scan from ``pose`` by pymunk ray casts on the room's geometry, with Gaussian range noise and dropouts."""
    ranges = np.empty(len(angles))
    for i, a in enumerate(angles):
        th = pose[2] + a
        end = (pose[0] + range_max * math.cos(th), pose[1] + range_max * math.sin(th))
        hit = room.space.segment_query_first((pose[0], pose[1]), end, 0.0, OBSTACLE_FILTER)
        r = math.inf if hit is None else hit.alpha * range_max
        if sigma:
            r += sigma * rng.standard_normal()
        if dropout and rng.random() < dropout:
            r = math.inf
        ranges[i] = r if range_min <= r <= range_max else math.inf
    return Scan("lidar", 0.0, np.asarray(angles, dtype=float), ranges, range_min, range_max, Odometry(*odom, 0.0, 0.0))


@pytest.fixture(scope="module")
def room():
    return load_room(FURNISHED)


@pytest.fixture(scope="module")
def field(room):
    return LikelihoodField.from_room(room)


# --------------------------------------------------------------------------- the field


def test_field_matches_brute_force_distance():
    rng = np.random.default_rng(3)
    n, res, max_d = 17, 0.1, 0.75
    occ = rng.random((n, n)) < 0.12
    f = LikelihoodField(occ, res, max_distance=max_d)
    # Occupied pixels: the raster's, plus the wall ring just outside the room.
    occupied = [(iy, ix) for iy in range(-1, n + 1) for ix in range(-1, n + 1)
                if not (0 <= iy < n and 0 <= ix < n) or occ[iy, ix]]
    free = [(iy, ix) for iy in range(n) for ix in range(n) if not occ[iy, ix]]
    for iy in range(n):
        for ix in range(n):
            others = free if occ[iy, ix] else occupied
            d = min(math.hypot(iy - jy, ix - jx) for jy, jx in others) * res
            assert f.distance[iy, ix] == pytest.approx(min(d, max_d), abs=1e-12)
    # Point look-ups: nearest pixel inside, distance to the room's square outside.
    xs = rng.uniform(-0.5, n * res + 0.5, 300)
    ys = rng.uniform(-0.5, n * res + 0.5, 300)
    got = f.at(xs, ys)
    want = [field_distance(f.distance, res, max_d, x, y) for x, y in zip(xs, ys)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # Outside the room: the distance to the room's square from the centre of the pixel holding the point
    # (so within half a pixel's diagonal of the exact one), and max_distance past the margin.
    exact = np.minimum(np.hypot(np.maximum(0, np.maximum(-xs, xs - n * res)),
                                np.maximum(0, np.maximum(-ys, ys - n * res))), max_d)
    outside = (xs < 0) | (ys < 0) | (xs >= n * res) | (ys >= n * res)
    assert outside.sum() > 50
    assert np.abs(got[outside] - exact[outside]).max() <= res / math.sqrt(2) + 1e-12
    assert f.at(-0.33, 0.5) == pytest.approx(0.35)  # the pixel from -0.4 to -0.3 m
    assert f.at(-max_d - res, 0.5) == max_d and f.at(0.5, n * res + 5.0) == max_d


def test_field_from_room_counts_the_walls_and_free_space_needs_clearance(room, field):
    empty = LikelihoodField.from_room(Room(cell_size=0.4), resolution=0.02, max_distance=3.0)
    # Pixel centre 2.01 m from the west wall: 2.0 m to the east wall ring's pixel centres.
    assert empty.distance[100, 100] == pytest.approx(2.0, abs=1e-9)
    assert empty.at(0.05, 2.0) == pytest.approx(0.06, abs=1e-9)
    iy, ix = field.free_pixels(SPEC.radius).T
    res = field.resolution
    for k in np.random.default_rng(0).choice(len(iy), 50, replace=False):
        assert room.point_clear((ix[k] + 0.5) * res, (iy[k] + 0.5) * res, SPEC.radius - res)


def test_indexed_beam_table_is_the_table_bit_for_bit(field):
    table, far = field.log_beam_table(0.95, 0.05 / 6.0, 0.1)
    index, values, far_too = field.log_beam_index(0.95, 0.05 / 6.0, 0.1)
    assert far_too == far and index.shape == table.shape and index.dtype == np.uint16
    assert len(values) < len(np.unique(field.padded)) < table.size  # the terms are far fewer than the pixels
    assert (values[index].view(np.int64) == table.view(np.int64)).all()
    assert field.log_beam_index(0.95, 0.05 / 6.0, 0.1)[0] is index  # computed once per parameter set
    # A fine raster with a wide margin and a wide Gaussian has more distinct terms than uint16 counts: a wider index.
    fine = LikelihoodField(np.zeros((20, 20), bool), 0.001, max_distance=0.7)
    index, values, _ = fine.log_beam_index(0.9, 0.01, 1.0)
    table, _ = fine.log_beam_table(0.9, 0.01, 1.0)
    assert len(values) > 1 << 16 and index.dtype == np.uint32
    assert (values[index].view(np.int64) == table.view(np.int64)).all()


def test_field_rejects_bad_rasters():
    with pytest.raises(ValueError, match="square"):
        LikelihoodField(np.zeros((3, 4), bool), 0.1)
    with pytest.raises(ValueError, match="boolean"):
        LikelihoodField(np.zeros((3, 3)), 0.1)
    with pytest.raises(ValueError, match="resolution"):
        LikelihoodField(np.zeros((3, 3), bool), 0.0)


# --------------------------------------------------------------------------- kernels vs reference


def test_weighting_kernel_equals_reference(field):
    rng = np.random.default_rng(np.random.SeedSequence(11))
    n, m = 300, 45
    # Some particles near the walls so that endpoints fall outside the room too.
    particles = np.column_stack((rng.uniform(-0.2, 4.2, n), rng.uniform(-0.2, 4.2, n), rng.uniform(-4, 4, n)))
    angles = rng.uniform(-math.pi, math.pi, m)
    ranges = rng.uniform(0.0, 5.0, m)
    args = (0.9, 0.1, 0.07, 6.0)
    got = log_likelihood(particles, angles, ranges, field, *args)
    want = log_likelihood_reference(particles.tolist(), angles.tolist(), ranges.tolist(), field.distance,
                                    field.resolution, field.max_distance, *args)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
    assert np.ptp(got) > 1.0  # the particles are told apart


@pytest.mark.parametrize("n", [1, 7, 8, 9, 127, 128, 129, 300, 301, 1000, 2000, 9001])
def test_weighting_sum_is_numpys_to_the_last_bit(n):
    # The normalised weights must stay the numbers NumPy's pairwise sum gave; a running sum differs from it.
    rng = np.random.default_rng(n)
    for _ in range(5):
        w = rng.random(n) * np.exp(rng.normal(0.0, 8.0, n))
        got = _pairwise_sum(w, 0, n)
        assert got == w.sum()
        if n > 128:
            assert _pairwise_sum(w, 3, n - 3) == w[3:].sum()


def test_update_weights_equal_the_reference_on_an_even_beam_subsample(room, field):
    rng = np.random.default_rng(2)
    cfg = MCLConfig(max_beams=40)
    loc = MonteCarloLocaliser(field, SPEC, cfg, 0, initial_pose=(0.6, 0.6, 0.3), initial_sigma=(0.1, 0.1, 0.1))
    prior = loc.particles.copy()
    scan = synthetic_scan(room, (0.6, 0.6, 0.3), (0.0, 0.0, 0.0), rng, sigma=0.01, dropout=0.2)
    assert loc.update(scan)
    echoes = np.flatnonzero(np.isfinite(scan.ranges))
    used = echoes[[k * len(echoes) // 40 for k in range(40)]]
    ll = np.array(log_likelihood_reference(prior.tolist(), scan.angles[used].tolist(), scan.ranges[used].tolist(),
                                           field.distance, field.resolution, field.max_distance, cfg.z_hit,
                                           cfg.z_rand, cfg.sigma_hit, scan.range_max))
    w = np.exp(ll - ll.max())
    np.testing.assert_allclose(loc.weights, w / w.sum(), rtol=1e-9, atol=1e-300)


def test_resampling_kernel_equals_reference():
    rng = np.random.default_rng(np.random.SeedSequence(5))
    for n in (1, 7, 500):
        w = rng.random(n) ** 4
        w /= w.sum()
        u = float(rng.random())
        got = low_variance_resample(w, u)
        assert got.tolist() == low_variance_reference(w.tolist(), u, n)
    # Low variance: a particle of weight w is drawn floor(n w) or ceil(n w) times.
    counts = np.bincount(got, minlength=n)
    assert np.all(np.abs(counts - n * w) < 1.0 + 1e-9)


@pytest.mark.parametrize("inc", [(0.3, 0.12, -0.2), (0.0, -0.1, 0.0), (-3.0, 0.0, 3.1)])
def test_motion_kernel_equals_reference_from_the_same_stream(inc):
    rng = np.random.default_rng(np.random.SeedSequence(8))
    particles = np.column_stack((rng.uniform(0, 4, 200), rng.uniform(0, 4, 200), rng.uniform(-math.pi, math.pi, 200)))
    alphas = (0.1, 0.05, 0.1, 0.05)
    want = sample_motion_reference(particles.tolist(), np.random.default_rng(21).standard_normal((200, 3)).tolist(),
                                   inc, alphas)
    sample_motion(particles, inc, alphas, np.random.default_rng(21))
    np.testing.assert_allclose(particles, want, rtol=0, atol=1e-12)
    assert np.all((-math.pi <= particles[:, 2]) & (particles[:, 2] < math.pi))
    with pytest.raises(ValueError, match="C-contiguous float64"):
        sample_motion(np.zeros((3, 3), dtype=np.float32), inc, alphas, rng)
    with pytest.raises(ValueError, match="finite"):
        sample_motion(particles, (0.0, math.nan, 0.0), alphas, rng)


def _two_clouds(seed: int, n: tuple[int, int], spread: tuple[float, float], turn: tuple[float, float],
                second: tuple[float, float]):
    """Two clouds of particles (counts ``n``, position and heading spreads ``spread`` and ``turn``), the first
    straddling the +-pi seam round (1, 2), the second heading 0 round ``second``; and the generator, drawn on."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    (na, nb), (sa, sb), (ta, tb) = n, spread, turn
    a = np.column_stack((rng.normal(1.0, sa, na), rng.normal(2.0, sa, na), rng.normal(math.pi, ta, na)))
    b = np.column_stack((rng.normal(second[0], sb, nb), rng.normal(second[1], sb, nb), rng.normal(0.0, tb, nb)))
    particles = np.vstack((a, b))
    particles[:, 2] = wrap_angle(particles[:, 2])
    return particles, rng


def test_cluster_mean_kernel_equals_reference():
    # Two clouds, the second lighter; ties for the heaviest broken by order.
    particles, rng = _two_clouds(12, (150, 150), (0.1, 0.1), (0.2, 0.2), (3.0, 1.0))
    for w in (rng.random(300) * np.r_[np.ones(150), 0.5 * np.ones(150)], np.ones(300), np.r_[np.zeros(299), 1.0]):
        w = w / w.sum()
        got = cluster_mean(particles, w, 0.3, 0.5)
        want = cluster_mean_reference(particles.tolist(), w.tolist(), 0.3, 0.5)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # The lone heavy particle is its own cluster; the first cloud's mean heading is near pi, not 0.
    assert got == pytest.approx(tuple(particles[-1]), abs=1e-12)
    first = cluster_mean(particles, np.r_[np.ones(150), np.zeros(150)] / 150, 0.3, 0.5)
    assert abs(wrap_angle(first[2] - math.pi)) < 0.1 and first[0] == pytest.approx(1.0, abs=0.1)
    with pytest.raises(ValueError, match="not all 0"):
        cluster_mean(particles, np.zeros(300), 0.3, 0.5)
    # By mass (MCLConfig.cluster_by_mass): wider clouds, so that neighbourhoods differ from particle to particle.
    wide, wide_rng = _two_clouds(18, (120, 80), (0.2, 0.3), (0.4, 0.4), (2.5, 1.0))
    for w in (wide_rng.random(200), np.ones(200), np.r_[np.zeros(199), 1.0], np.r_[np.zeros(120), np.ones(80)]):
        w = w / w.sum()
        got = cluster_mean(wide, w, 0.3, 0.5, by_mass=True)
        want = cluster_mean_reference(wide.tolist(), w.tolist(), 0.3, 0.5, by_mass=True)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_beam_subsample_kernel_equals_reference():
    rng = np.random.default_rng(np.random.SeedSequence(9))
    for n, k in ((360, 30), (360, 360), (25, 30), (7, 1), (0, 5)):
        angles = rng.uniform(-math.pi, math.pi, n)
        ranges = rng.uniform(0.0, 7.0, n)
        ranges[rng.random(n) < 0.2] = math.inf
        ranges[rng.random(n) < 0.05] = math.nan
        angles[rng.random(n) < 0.05] = math.nan
        out_a, out_r = np.empty(k), np.empty(k)
        m = _even_beams(angles, ranges, 0.15, 6.0, k, out_a, out_r)
        want_a, want_r = even_beams_reference(angles.tolist(), ranges.tolist(), 0.15, 6.0, k)
        echoes = int((np.isfinite(angles) & (ranges >= 0.15) & (ranges <= 6.0)).sum())
        assert m == min(k, echoes)
        assert out_a[:m].tolist() == want_a and out_r[:m].tolist() == want_r


def test_kernel_wrappers_validate():
    f = LikelihoodField(np.zeros((4, 4), bool), 0.1)
    with pytest.raises(ValueError, match="finite"):
        log_likelihood(np.zeros((2, 3)), np.zeros(1), np.array([np.inf]), f, 0.9, 0.1, 0.1, 6.0)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        log_likelihood(np.zeros((2, 2)), np.zeros(1), np.ones(1), f, 0.9, 0.1, 0.1, 6.0)
    with pytest.raises(ValueError, match="sum to 1"):
        low_variance_resample(np.array([0.5, 0.2]), 0.1)
    with pytest.raises(ValueError, match="u must"):
        low_variance_resample(np.array([0.5, 0.5]), 1.0)


# --------------------------------------------------------------------------- motion model


def _moved(field, config, pose, odoms, seed=0):
    loc = MonteCarloLocaliser(field, SPEC, config, seed, initial_pose=pose, initial_sigma=(0.0, 0.0, 0.0))
    loc.begin(odoms[0])
    for o in odoms[1:]:
        assert not loc.update(BLIND, o)  # no echo: the motion model runs, the sensor model does not
    return loc


@pytest.mark.parametrize("trans", [0.3, -0.3])
def test_zero_alphas_move_particles_exactly_by_the_increment(field, trans):
    cfg = MCLConfig(alpha1=0.0, alpha2=0.0, alpha3=0.0, alpha4=0.0)
    # The odometry frame is turned against the map's: only the increment counts.
    o0, th0 = (1.0, -2.0, 2.0), 0.5
    o1 = (o0[0] + trans * math.cos(o0[2]), o0[1] + trans * math.sin(o0[2]), o0[2] + 0.2)
    loc = _moved(field, cfg, (2.0, 1.0, th0), [o0, o1])
    np.testing.assert_allclose(loc.particles[:, 0], 2.0 + trans * math.cos(th0), atol=1e-12)
    np.testing.assert_allclose(loc.particles[:, 1], 1.0 + trans * math.sin(th0), atol=1e-12)
    # Reversing is not a half turn.
    np.testing.assert_allclose(loc.particles[:, 2], th0 + 0.2, atol=1e-12)


def test_motion_spread_grows_with_the_alphas(field):
    along, heading = [], []
    for a in (0.005, 0.05, 0.2):
        cfg = MCLConfig(n_particles=4000, alpha1=a, alpha2=a, alpha3=a, alpha4=a)
        straight = _moved(field, cfg, (2.0, 2.0, 0.0), [(0.0, 0.0, 0.0), (0.5, 0.0, 0.0)])
        along.append(straight.particles[:, 0].std())
        turn = _moved(field, cfg, (2.0, 2.0, 0.0), [(0.0, 0.0, 0.0), (0.0, 0.0, 1.0)])
        heading.append(turn.spread()[1])
        # The sd is the square root of the alpha-weighted variance: sqrt(alpha3) * trans along the
        # way, sqrt(alpha1) * rot in heading (the variance itself would give 0.5 * a and a).
        assert along[-1] == pytest.approx(0.5 * math.sqrt(a), rel=0.1)
        assert heading[-1] == pytest.approx(math.sqrt(a), rel=0.1)
    assert along[0] < along[1] < along[2] and heading[0] < heading[1] < heading[2]


def test_the_gate_waits_for_motion_and_the_pose_follows_pending_odometry(field):
    cfg = MCLConfig(alpha1=0.0, alpha2=0.0, alpha3=0.0, alpha4=0.0, update_min_d=0.2, update_min_a=0.5)
    loc = _moved(field, cfg, (2.0, 2.0, 0.0), [(0.0, 0.0, 0.0)])
    assert not loc.wants_update((0.05, 0.0, 0.0)) and not loc.wants_update((0.0, 0.0, 0.4))
    assert loc.wants_update((0.0, 0.0, -0.5)) and loc.wants_update((0.2, 0.0, 0.0))
    np.testing.assert_allclose(loc.particles[:, 0], 2.0)
    assert loc.pose((0.05, 0.0, 0.0)) == pytest.approx((2.05, 2.0, 0.0))
    loc.update(BLIND, (0.25, 0.0, 0.0))
    np.testing.assert_allclose(loc.particles[:, 0], 2.25)
    # The gate counts from the last update: 0.05 m more is not enough.
    assert not loc.wants_update((0.3, 0.0, 0.0)) and loc.wants_update((0.45, 0.0, 0.0))


@pytest.mark.parametrize("bad", [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf),
                                 Odometry(0.0, math.nan, 0.0, 0.0, 0.0), [0.0, 0.0, math.nan]])
def test_the_gate_and_the_carry_refuse_odometry_that_is_not_finite(field, bad):
    loc = _moved(field, MCLConfig(), (2.0, 2.0, 0.0), [(0.0, 0.0, 0.0)])
    for call in (loc.wants_update, loc.pose, loc.begin):
        with pytest.raises(ValueError, match="finite"):
            call(bad)
    assert loc.pose((0.0, 0.0, 0.0)) == loc.pose([0.0, 0.0, 0.0]) == loc.pose(Odometry(0.0, 0.0, 0.0, 1.0, 1.0))


def test_the_carry_is_the_anchor_frames_arithmetic_and_a_checked_odometry_is_checked_again_when_new(field):
    """pose() writes out the anchor frames' compose and relative: the same bits as compose_pose(relative_pose());
    the odometry check it remembers for one tuple does not let a new, non-finite one through."""
    from robotsim.noise import compose_increment, compose_pose, odometry_increment, relative_pose

    loc = _moved(field, MCLConfig(), (2.0, 2.0, 0.3), [(0.0, 0.0, 0.0), (0.3, 0.1, 0.4)])
    # No echo: the estimate stands at the first odometry, the anchor is it moved to the second without noise.
    anchor_odom = (0.3, 0.1, 0.4)
    anchor = compose_increment(loc.estimate(), odometry_increment((0.0, 0.0, 0.0), anchor_odom))
    rng = np.random.default_rng(0)
    for _ in range(200):
        odom = tuple(float(v) for v in rng.uniform(-3.0, 3.0, 3))
        want = compose_pose((anchor[0], anchor[1], wrap_angle(anchor[2])), relative_pose(anchor_odom, odom))
        assert loc.pose(odom) == want
        assert loc.wants_update(odom) == loc.wants_update(odom)
        assert loc.pose(odom) == want  # the remembered check gives the same pose
        with pytest.raises(ValueError, match="finite"):
            loc.pose((odom[0], math.nan, odom[2]))


def test_a_bump_moves_the_particles_only_past_the_gate(field):
    cfg = MCLConfig(alpha1=0.0, alpha2=0.0, alpha3=0.0, alpha4=0.0, update_min_d=0.2)
    loc = _moved(field, cfg, (2.0, 2.0, 0.0), [(0.0, 0.0, 0.0)])
    loc.bump(True, False, (0.1, 0.0, 0.0))
    np.testing.assert_allclose(loc.particles[:, 0], 2.0)  # below the gate: the particles wait
    assert loc.pose((0.15, 0.0, 0.0)) == pytest.approx((2.15, 2.0, 0.0))
    loc.bump(True, False, (0.25, 0.0, 0.0))
    np.testing.assert_allclose(loc.particles[:, 0], 2.25)


# --------------------------------------------------------------------------- the filter


def _drive(room, loc, true, odom, path, rng, sigma=0.015, dropout=0.03, alpha=(0.02, 0.01, 0.02, 0.01),
           scale=0.03):
    """Drive the true pose along ``path`` ((trans, rot) legs in 5 steps each) with drifting odometry,
    updating the filter from a scan after each step the gate lets through and once at rest after each leg."""
    if loc._anchor is None:
        loc.begin(odom)
    for trans, rot in path:
        for _ in range(5):
            x, y, th = true
            true = (x + trans / 5 * math.cos(th), y + trans / 5 * math.sin(th), th + rot / 5)
            odom = sample_odometry(odom, (0.0, trans / 5 * (1 + scale), rot / 5 * (1 + scale)), alpha, rng)
            scan = synthetic_scan(room, true, odom, rng, sigma, dropout)
            if loc.wants_update(odom):
                loc.update(scan)
        loc.update(synthetic_scan(room, true, odom, rng, sigma, dropout))
    loc.odom_now = odom
    return true, odom


def _error(loc, true):
    e = loc.pose(loc.odom_now)
    return math.hypot(e[0] - true[0], e[1] - true[1]), abs(wrap_angle(e[2] - true[2]))


SQUARE = [(0.4, 0.0), (0.0, math.pi / 2), (0.4, 0.0), (0.0, math.pi / 2)]


@pytest.mark.parametrize("seed", [0, 1])
def test_converges_from_a_wide_prior(room, field, seed):
    rng = np.random.default_rng(100 + seed)
    true, odom = (0.6, 0.6, 0.3), (0.0, 0.0, 0.0)
    loc = MonteCarloLocaliser(field, SPEC, MCLConfig(), seed)  # uniform over the free configuration space
    assert loc.spread()[0] > 0.5
    true, odom = _drive(room, loc, true, odom, SQUARE, rng)
    pos, heading = _error(loc, true)
    assert pos < 0.05 and heading < math.radians(3.0)
    assert loc.spread()[0] < 0.05


def test_recovers_a_kidnapped_robot(room, field):
    rng = np.random.default_rng(7)
    true, odom = (0.6, 0.6, 0.3), (0.0, 0.0, 0.0)
    loc = MonteCarloLocaliser(field, SPEC, MCLConfig(), 3, initial_pose=true)
    true, odom = _drive(room, loc, true, odom, SQUARE[:2], rng)
    assert _error(loc, true)[0] < 0.05 and loc.recoveries == 0
    # Carried 1.9 m away; odometry sees nothing.
    true = (2.0, 0.5, 2.0)
    assert room.point_clear(true[0], true[1], SPEC.radius)
    for leg in range(6):
        true, odom = _drive(room, loc, true, odom, [SQUARE[leg % 4]], rng)
        if _error(loc, true)[0] < 0.05:
            break
    assert _error(loc, true)[0] < 0.05 and leg <= 3
    assert loc.recoveries >= 1


def test_same_seed_same_particles(room, field):
    def run(seed):
        rng = np.random.default_rng(1)
        loc = MonteCarloLocaliser(field, SPEC, MCLConfig(n_particles=200), seed)
        _drive(room, loc, (0.6, 0.6, 0.3), (0.0, 0.0, 0.0), SQUARE[:1], rng)
        return loc.particles.copy()

    a, b, c = run(4), run(4), run(5)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_an_update_at_rest_weighs_without_resampling_and_a_blind_scan_only_moves(room, field):
    loc = MonteCarloLocaliser(field, SPEC, MCLConfig(), 0, initial_pose=(0.6, 0.6, 0.3))
    loc.begin((0.0, 0.0, 0.0))
    scan = synthetic_scan(room, (0.6, 0.6, 0.3), (0.0, 0.0, 0.0))
    assert not loc.wants_update((0.0, 0.0, 0.0))
    before = loc.particles.copy()
    assert loc.update(scan)
    # At rest the weights take the evidence; resampling waits for motion (it would only make copies).
    assert np.array_equal(loc.particles, before) and loc.weights.max() > 10 * loc.weights.min()
    assert loc.wants_update((0.15, 0.0, 0.0))
    assert loc.update(synthetic_scan(room, (0.6, 0.6, 0.3), (0.15, 0.0, 0.0)))
    assert loc.updates == 2
    assert not loc.update(BLIND, (0.15, 0.0, 0.0))
    assert loc.updates == 2


def test_a_pressed_bumper_favours_particles_at_an_obstacle(field):
    loc = MonteCarloLocaliser(field, SPEC, MCLConfig(n_particles=2), 0, initial_pose=(1, 1, 0),
                              initial_sigma=(0, 0, 0))
    # One particle faces the west wall from 17 cm (touching), the other stands in the open.
    loc.particles = np.array([[SPEC.radius + 0.005, 0.8, math.pi], [2.2, 0.8, 0.0]])
    here = (0.0, 0.0, 0.0)
    loc.bump(False, False, here)
    assert loc.weights.tolist() == [0.5, 0.5]
    loc.bump(True, False, here)
    assert loc.weights[0] > 0.9
    # Turned so that the wall is 80 degrees to its left: the left half of the arc touches it, the right does not.
    loc.particles[0, 2] = math.pi - math.radians(80)
    loc.weights[:] = 0.5
    loc.bump(False, True, here)
    assert loc.weights[0] == pytest.approx(0.5)
    loc.bump(True, False, here)
    assert loc.weights[0] > 0.9


def test_config_is_validated(field):
    with pytest.raises(ValueError, match="n_particles"):
        MonteCarloLocaliser(field, SPEC, MCLConfig(n_particles=0))
    with pytest.raises(ValueError, match="sigma_hit"):
        MCLConfig(sigma_hit=0.0).validate()
    with pytest.raises(ValueError, match="alpha3"):
        MCLConfig(alpha3=-1.0).validate()


def test_estimate_is_the_heaviest_cluster_and_reset_drops_pending_odometry(field):
    loc = MonteCarloLocaliser(field, SPEC, MCLConfig(n_particles=4, update_min_d=1.0), 0, initial_pose=(1, 1, 0))
    loc.begin((0.0, 0.0, 0.0))
    loc.particles = np.array([[1.0, 1.0, 0.1], [1.02, 1.0, -0.1], [3.0, 3.0, 2.0], [3.0, 3.0, 2.0]])
    loc.weights = np.array([0.3, 0.3, 0.2, 0.2])
    loc.filter._remember_estimate()
    loc._anchor_at((0.0, 0.0, 0.0))
    assert loc.estimate() == pytest.approx((1.01, 1.0, 0.0), abs=1e-12)
    assert loc.pose((0.5, 0.0, 0.0)) == pytest.approx((1.51, 1.0, 0.0), abs=1e-12)  # pending: carried
    loc.bump(False, False, (0.5, 0.0, 0.0))  # the localiser hears of the odometry (below the gate)
    loc.reset((2.0, 2.0, 1.0), (0.0, 0.0, 0.0))
    assert loc.pose((0.5, 0.0, 0.0)) == pytest.approx((2.0, 2.0, 1.0), abs=1e-12)
    assert loc.pose((0.6, 0.0, 0.0)) == pytest.approx((2.0 + 0.1 * math.cos(1.0), 2.0 + 0.1 * math.sin(1.0), 1.0),
                                                      abs=1e-12)
