"""The localiser's features for what the map does not hold (issue 20), each off by default: nav2 AMCL's beam
skip, the beam model's short-reading term, KLD sampling, and teammates over a simulated radio. The kernels
against their plain references, the filter's behaviour on scripted scans, the radio, and the flags."""

import dataclasses
import math

import numpy as np
import pytest

from discretizer.localisation import LikelihoodField, MCLConfig, MonteCarloLocaliser
from discretizer.localisation.config import LEGACY_CONFIG, SHORT_READING_WEIGHT
from discretizer.localisation.particle_filter import _converged, kld_resample, kld_sample_size
from discretizer.localisation.reference import (
    beam_skip_reference,
    expected_range_reference,
    kld_bound_reference,
    kld_resample_reference,
    log_likelihood_reference,
    short_reading_reference,
)
from discretizer.localisation.sensor_model import LikelihoodFieldModel, _beam_terms, _expected_range
from discretizer.localisation.teammates import Teammates
from discretizer.transfer_config import TransferConfig
from robotsim.interface import RadioSpec, TeammateMessage
from robotsim.radio import RadioChannel
from robotsim.room import load_room
from tests.discretizer.test_localisation import SPEC, SQUARE, _drive, _error, field, room, synthetic_scan  # noqa: F401  (room and field: the module's fixtures, shared)
from tests.support import genome_path, map_path, refused_run


def _cloud(rng, n, centre=(1.5, 1.0, 0.3), sigma=(0.05, 0.05, 0.05)):
    return np.column_stack([rng.normal(c, s, n) for c, s in zip(centre, sigma)])


def test_every_feature_is_off_by_default():
    c = MCLConfig()
    assert c.kld_err == 0 and not c.beam_skip and c.z_short == 0
    assert c == LEGACY_CONFIG
    assert TransferConfig().mcl_config() == MCLConfig()
    assert TransferConfig().radio_spec() is None
    on = TransferConfig(beam_skip=True, short_readings=True, kld_err=0.05).mcl_config()
    assert on.beam_skip and on.z_short == SHORT_READING_WEIGHT and on.kld_err == 0.05


# --------------------------------------------------------------------------- beam skip


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_beam_skip_kernel_equals_the_nav2_rule(room, field, seed):
    """The kept beams and each particle's log-likelihood on them are nav2's: a scan with a crowd (beams cut
    short) and a mask, on a converged cloud."""
    rng = np.random.default_rng(seed)
    c = MCLConfig(beam_skip=True, beam_skip_distance=0.15, beam_skip_threshold=0.5)
    model = LikelihoodFieldModel(field, SPEC, c)
    particles = _cloud(rng, 90)
    scan = synthetic_scan(room, (1.5, 1.0, 0.3), (0, 0, 0), rng, 0.01)
    angles, ranges = model.beams(scan)
    ranges = ranges.copy()
    crowd = rng.random(len(ranges)) < (0.3 if seed < 2 else 1.0)  # seed 2: all, so every beam counts
    ranges[crowd] *= rng.uniform(0.2, 0.6, crowd.sum())
    masked = rng.random(len(ranges)) < 0.1
    out = np.empty(len(particles))
    used = model.log_likelihoods(particles, angles, ranges, 6.0, out, masked, converged=True)
    stride = max(1, -(-len(particles) // model.AGREEMENT_PARTICLES))
    kept = beam_skip_reference(particles.tolist(), angles.tolist(), ranges.tolist(), masked.tolist(),
                               field.distance.tolist(), field.resolution, field.max_distance, c.beam_skip_distance,
                               c.beam_skip_threshold, c.beam_skip_error_threshold, stride)
    assert used == len(kept)
    if seed < 2:
        assert 0 < used < (~masked).sum()  # something was skipped, not everything
    else:
        assert used == (~masked).sum()
    want = log_likelihood_reference(particles.tolist(), angles[kept].tolist(), ranges[kept].tolist(),
                                    field.distance.tolist(), field.resolution, field.max_distance, c.z_hit, c.z_rand,
                                    c.sigma_hit, 6.0)
    assert np.allclose(out, want, rtol=1e-10, atol=1e-9)
    # Not converged: nothing is skipped, only the mask applies.
    used = model.log_likelihoods(particles, angles, ranges, 6.0, out, masked, converged=False)
    assert used == (~masked).sum()


def test_converged_is_nav2s_every_particle_near_the_mean():
    p = np.zeros((10, 3))
    p[:, 0] = np.linspace(0, 0.9, 10)  # mean 0.45: every particle within 0.45
    assert _converged(p, 0.5)
    p[9, 0] = 2.0
    assert not _converged(p, 0.5)


# --------------------------------------------------------------------------- the short-reading term


def test_expected_range_sphere_traced_is_the_first_occupied_pixel(field):
    rng = np.random.default_rng(4)
    occ = field.occupied.tolist()
    march = field.march_steps()
    res = field.resolution
    free = field.free_pixels(0.05)
    for _ in range(200):
        iy, ix = free[rng.integers(len(free))]
        x, y = (ix + rng.random()) * res, (iy + rng.random()) * res
        th = rng.uniform(-math.pi, math.pi)
        bx, by = math.cos(th), math.sin(th)
        got = _expected_range(x, y, bx, by, 8.0, march, field.inv_resolution)
        want = expected_range_reference(occ, res, x, y, bx, by, 8.0)
        # Sphere tracing never passes the first occupied pixel and stops within one pixel past its edge.
        assert want - 1e-3 <= got <= want + 1.5 * res


@pytest.mark.parametrize("seed", [0, 1])
def test_short_reading_terms_equal_the_beam_model(room, field, seed):
    rng = np.random.default_rng(10 + seed)
    c = MCLConfig(z_short=0.05)
    particles = _cloud(rng, 12, sigma=(0.03, 0.03, 0.03))
    scan = synthetic_scan(room, (1.5, 1.0, 0.3), (0, 0, 0), rng, 0.01)
    model = LikelihoodFieldModel(field, SPEC, c)
    angles, ranges = model.beams(scan)
    ranges = ranges.copy()
    short = rng.random(len(ranges)) < 0.4
    ranges[short] *= rng.uniform(0.3, 0.8, short.sum())
    density = c.z_rand / 6.0
    table, far = field.log_beam_table(c.z_hit, density, c.sigma_hit)
    cos_a, sin_a = np.cos(angles), np.sin(angles)
    terms = np.empty((len(particles), len(ranges)))
    march = field.march_steps()
    trace_past = 4.0 * c.sigma_hit
    _beam_terms(particles, cos_a, sin_a, ranges, table, far, field.inv_resolution, float(field.margin), march,
                field.log_term(c.short_min_distance, c.z_hit, density, c.sigma_hit), c.z_hit, c.z_short,
                c.lambda_short, density, 1.0 / (2.0 * c.sigma_hit ** 2), trace_past, terms)

    def expected(x, y, bx, by, z):  # the kernel's own trace: the term's arithmetic is what is checked here
        return _expected_range(x, y, bx, by, z + trace_past, march, field.inv_resolution)

    want = short_reading_reference(particles.tolist(), angles.tolist(), ranges.tolist(), field.distance.tolist(),
                                   field.resolution, field.max_distance, expected, c.z_hit, c.z_short,
                                   c.lambda_short, density, c.sigma_hit, c.short_min_distance)
    assert np.allclose(terms, want, rtol=1e-10, atol=1e-9)
    # The short beams that end in free space are judged by the beam model: the same for the particles that
    # see the map's surface behind them, instead of the field's reward for ending near some other furniture.
    plain = np.array(log_likelihood_reference(particles[:1].tolist(), angles.tolist(), ranges.tolist(),
                                              field.distance.tolist(), field.resolution, field.max_distance,
                                              c.z_hit, c.z_rand, c.sigma_hit, 6.0))
    assert not np.isclose(terms[0].sum(), plain[0])


# --------------------------------------------------------------------------- a person walks across the beams


def _with_person(scan, pose, person, radius=0.15):
    """``scan`` with the beams that hit a disc (the person) at ``person`` cut short there."""
    x, y, th = pose
    r = scan.ranges.copy()
    for j, a in enumerate(scan.angles):
        dx, dy = math.cos(th + a), math.sin(th + a)
        ox, oy = person[0] - x, person[1] - y
        along = ox * dx + oy * dy
        miss2 = ox * ox + oy * oy - along * along
        if along > 0 and miss2 < radius * radius:
            hit = along - math.sqrt(radius * radius - miss2)
            if hit < r[j]:
                r[j] = hit
    return dataclasses.replace(scan, ranges=r)


def _walk_past(room, field, config, seed=0):
    """The robot drives 1 m east along y = 1.0 while a person crosses in front of it; the largest error after
    the first few updates, and the error at the end."""
    rng = np.random.default_rng(seed)
    true, odom = (1.0, 1.0, 0.0), (0.0, 0.0, 0.0)
    loc = MonteCarloLocaliser(field, SPEC, config, seed, initial_pose=true, initial_sigma=(0.01, 0.01, 0.02))
    loc.begin(odom)
    from robotsim.noise import sample_odometry

    worst = 0.0
    for k in range(40):
        true = (true[0] + 0.025, true[1], true[2])
        odom = sample_odometry(odom, (0.0, 0.025 * 1.03, 0.0), (0.02, 0.01, 0.02, 0.01), rng)
        person = (true[0] + 0.45, 0.4 + 0.03 * k)  # walks north across the beams ahead, 45 cm away
        scan = _with_person(synthetic_scan(room, true, odom, rng, 0.015, 0.03), true, person, 0.2)
        loc.update(scan)
        e = loc.pose(odom)
        worst = max(worst, math.hypot(e[0] - true[0], e[1] - true[1]))
    return worst


@pytest.mark.parametrize("config", [MCLConfig(beam_skip=True), MCLConfig(z_short=SHORT_READING_WEIGHT),
                                    MCLConfig(beam_skip=True, z_short=SHORT_READING_WEIGHT)],
                         ids=["beam-skip", "short-readings", "both"])
def test_a_person_walking_across_the_beams_leaves_the_estimate_within_3_cm(room, field, config):
    assert _walk_past(room, field, config) < 0.03


def test_without_them_the_person_drags_the_estimate_away(room, field):
    assert _walk_past(room, field, MCLConfig()) > 0.5  # what the two features are for


# --------------------------------------------------------------------------- KLD sampling


def test_kld_bound_is_fox_2003():
    for k in (0, 1, 2, 5, 40, 300, 5000):
        assert kld_sample_size(k, 100, 2000, 0.05, 2.326) == kld_bound_reference(k, 100, 2000, 0.05, 2.326)
    # Fox 2003: more bins, more particles; a tighter bound, more particles.
    assert kld_sample_size(40, 1, 10**6, 0.05, 2.326) < kld_sample_size(80, 1, 10**6, 0.05, 2.326)
    assert kld_sample_size(40, 1, 10**6, 0.05, 2.326) < kld_sample_size(40, 1, 10**6, 0.01, 2.326)
    with pytest.raises(ValueError):
        kld_sample_size(3, 10, 5, 0.05, 2.326)


@pytest.mark.parametrize("spread", [0.02, 0.3, 2.0])
def test_kld_resample_kernel_equals_reference(spread):
    rng = np.random.default_rng(int(spread * 100))
    particles = _cloud(rng, 500, centre=(2.1, 2.1, 0.3), sigma=(spread, spread, spread))
    w = rng.random(500)
    w /= w.sum()
    got = kld_resample(w, 0.37, particles, 50, 3000, 0.05, 2.326, 0.25, 0.1745)
    want = kld_resample_reference(w.tolist(), 0.37, particles.tolist(), 50, 3000, 0.05, 2.326, 0.25, 0.1745)
    assert got.tolist() == want
    if spread == 0.02:
        assert len(got) == 50
    if spread == 2.0:
        assert len(got) > 500


def test_kld_particle_count_falls_when_converged_and_rises_after_a_kidnap(room, field):
    rng = np.random.default_rng(7)
    cfg = MCLConfig(kld_err=0.05)
    true, odom = (0.6, 0.6, 0.3), (0.0, 0.0, 0.0)
    loc = MonteCarloLocaliser(field, SPEC, cfg, 3, initial_pose=true)
    assert len(loc.particles) == cfg.n_particles
    true, odom = _drive(room, loc, true, odom, SQUARE[:2], rng)
    converged = len(loc.particles)
    assert converged < cfg.n_particles and _error(loc, true)[0] < 0.05
    true = (2.0, 0.5, 2.0)  # carried away, odometry sees nothing
    most = converged
    for leg in range(6):
        true, odom = _drive(room, loc, true, odom, [SQUARE[leg % 4]], rng)
        most = max(most, len(loc.particles))
        if _error(loc, true)[0] < 0.05:
            break
    assert most > 1.5 * converged and loc.recoveries >= 1
    assert _error(loc, true)[0] < 0.05


def test_kld_off_keeps_the_count_fixed(room, field):
    rng = np.random.default_rng(7)
    loc = MonteCarloLocaliser(field, SPEC, MCLConfig(), 3, initial_pose=(0.6, 0.6, 0.3))
    _drive(room, loc, (0.6, 0.6, 0.3), (0.0, 0.0, 0.0), SQUARE[:2], rng)
    assert len(loc.particles) == MCLConfig().n_particles


# --------------------------------------------------------------------------- the radio and teammates


def test_radio_delivers_after_its_latency_and_loses_by_its_own_stream():
    now = [0.0]
    ch = RadioChannel(RadioSpec(latency_s=0.1, loss=0.0), 3, 0, lambda: now[0])
    a, b, c = ch.endpoint(0), ch.endpoint(1), ch.endpoint(2)
    m = TeammateMessage(0, 0.0, 1.0, 2.0, 0.0, 0.01, 0.17)
    a.send(m)
    now[0] = 0.05
    assert b.receive() == [] and c.receive() == []
    now[0] = 0.1
    assert b.receive() == [m] and c.receive() == [m] and a.receive() == []
    assert b.receive() == []

    def lost(seed):
        ch = RadioChannel(RadioSpec(latency_s=0.0, loss=0.5), 2, seed, lambda: 0.0)
        for k in range(200):
            ch.endpoint(0).send(TeammateMessage(0, float(k), 0, 0, 0, 0, 0.17))
        return [msg.stamp for msg in ch.endpoint(1).receive()]

    got = lost(1)
    assert 60 < len(got) < 140 and got == lost(1) and got != lost(2)


def test_each_radio_sends_and_receives_on_its_own_robots_clock():
    clocks = [0.0, 0.0]
    ch = RadioChannel(RadioSpec(latency_s=0.1, loss=0.0), 2, 0)  # no clock of its own: a fleet's
    a, b = (ch.endpoint(i, lambda i=i: clocks[i]) for i in range(2))
    clocks[0] = 2.0  # robot 0's clock ahead of robot 1's: the message is due at 2.1 on robot 1's
    m = TeammateMessage(0, 2.0, 1.0, 2.0, 0.0, 0.01, 0.17)
    a.send(m)
    clocks[1] = 2.05
    assert b.receive() == []
    clocks[1] = 2.1
    assert b.receive() == [m]
    with pytest.raises(ValueError, match="needs a clock"):
        ch.endpoint(0)


@pytest.mark.parametrize("bad", [dict(latency_s=-0.1), dict(latency_s=2.5), dict(loss=1.0), dict(loss=-0.1),
                                 dict(latency_s=float("nan")), dict(rate_hz=0.0)])
def test_radio_spec_refuses_values_outside_its_range(bad):
    with pytest.raises(ValueError):
        RadioSpec(**bad).validate()


class _Air:
    """A radio that delivers what it is handed, at once."""

    spec = RadioSpec()

    def __init__(self, robot):
        self.robot, self.inbox = robot, []

    def send(self, message):
        pass

    def receive(self):
        out, self.inbox = self.inbox, []
        return out


def test_teammates_mask_the_beams_ending_on_a_believed_body():
    air = _Air(0)
    team = Teammates(air, 0, speed=0.3, margin=0.05)
    angles = np.array([0.0, math.pi / 2, math.pi])
    ranges = np.array([0.83, 1.0, 1.0])
    assert team.mask((1.0, 1.0, 0.0), angles, ranges, 0.0) is None  # nobody heard yet: nothing masked
    air.inbox = [TeammateMessage(1, 1.0, 2.0, 1.0, math.pi, 0.0, 0.17), TeammateMessage(0, 1.0, 9, 9, 0, 0, 0.17)]
    team.hear()
    assert set(team.latest) == {1}  # its own message is not a teammate
    # The teammate's front (2.0 - 0.17) is where beam 0 ends; the others end far from it.
    assert team.mask((1.0, 1.0, 0.0), angles, ranges, 1.0).tolist() == [True, False, False]
    # An old message: the body may have moved, so the believed disc grows with speed times age.
    assert team.bodies(3.0)[0, 2] == pytest.approx(0.17 + 0.05 + 0.3 * 2.0)
    air.inbox = [TeammateMessage(1, 0.5, 5.0, 5.0, 0.0, 0.0, 0.17)]  # older than the one kept
    team.hear()
    assert team.latest[1].stamp == 1.0


def test_a_mask_leaving_no_beam_only_moves_the_particles(room, field):
    rng = np.random.default_rng(0)
    loc = MonteCarloLocaliser(field, SPEC, MCLConfig(), 0, initial_pose=(0.6, 0.6, 0.3))
    loc.begin((0.0, 0.0, 0.0))

    class Everything:
        def mask(self, pose, angles, ranges, now):
            return np.ones(len(ranges), dtype=bool)

    w = loc.filter.weights.copy()
    assert not loc.update(synthetic_scan(room, (0.6, 0.6, 0.3), (0.0, 0.0, 0.0), rng), (0.0, 0.0, 0.0),
                          Everything())
    assert np.array_equal(loc.filter.weights, w) and loc.filter.updates == 0


def _facing(room, field, team: bool, seed=0):
    """Two robots in the empty room face each other 0.7 m apart and turn in place a little left and right, each
    scan showing the other's body; each localiser told the other's pose (``team``) or not. The largest
    distance of each estimate from its start, and the beams masked."""
    from robotsim.noise import sample_odometry

    rng = np.random.default_rng(seed)
    poses = [(1.2, 1.3, 0.0), (1.9, 1.3, math.pi)]
    moved, masked = [], 0
    for me, other in ((0, 1), (1, 0)):
        true, odom = poses[me], (0.0, 0.0, 0.0)
        loc = MonteCarloLocaliser(field, SPEC, MCLConfig(), seed, initial_pose=true, initial_sigma=(0.01, 0.01, 0.02))
        loc.begin(odom)
        air = _Air(me)
        mates = Teammates(air, me, speed=SPEC.max_wheel_speed) if team else None
        worst = 0.0
        for k in range(30):
            turn = 0.2 if (k // 5) % 2 == 0 else -0.2
            true = (true[0], true[1], true[2] + turn)
            odom = sample_odometry(odom, (0.0, 0.0, turn), (0.02, 0.01, 0.02, 0.01), rng)
            if mates is not None:
                o = poses[other]
                air.inbox = [TeammateMessage(other, float(k), o[0], o[1], o[2], 0.01, SPEC.radius)]
                mates.hear()
            scan = _with_person(synthetic_scan(room, true, odom, rng, 0.015, 0.03), true, poses[other][:2],
                                SPEC.radius)
            loc.update(scan, odom, mates)
            e = loc.pose(odom)
            worst = max(worst, math.hypot(e[0] - poses[me][0], e[1] - poses[me][1]))
        moved.append(worst)
        masked += 0 if mates is None else mates.masked
    return moved, masked


def test_two_robots_facing_each_other_neither_estimate_moves():
    room = load_room(map_path("empty_room"))
    field = LikelihoodField.from_room(room)
    moved, masked = _facing(room, field, team=True)
    assert max(moved) < 0.03
    # Each scan's beams on the other's body were left out (about 20 of 360 beams at 0.7 m, 60 of them kept).
    assert masked >= 2 * 30


# --------------------------------------------------------------------------- the flags


@pytest.mark.parametrize("flags, field_name", [
    (["--kld-err", "0"], "--kld-err"), (["--kld-err", "inf"], "--kld-err"), (["--kld-err", "nan"], "--kld-err"),
    (["--robots", "2", "--radio", "--radio-latency", "3"], "--radio-latency"),
    (["--robots", "2", "--radio", "--radio-loss", "1"], "--radio-loss"),
    (["--radio"], "--radio"),
])
def test_bad_localiser_flags_are_one_line_and_exit_2(tmp_path, flags, field_name):
    refused_run(["-m", "discretizer", "transfer", "--map", map_path("empty_room"), "--genome",
                 genome_path("best_obstacles30"), "--out", tmp_path / "out", *flags], field_name, out=tmp_path / "out")


def test_masked_update_weighs_as_the_plain_field_on_the_beams_kept(room, field):
    """The filter's second path (a mask, beam skip or the short-reading term): the posterior and its estimate
    equal the one-kernel field's on the beams kept, to rounding."""
    rng = np.random.default_rng(3)
    scan = synthetic_scan(room, (1.5, 1.0, 0.3), (0, 0, 0), rng, 0.01)
    a = MonteCarloLocaliser(field, SPEC, MCLConfig(), 0, initial_pose=(1.5, 1.0, 0.3))
    b = MonteCarloLocaliser(field, SPEC, MCLConfig(), 0, initial_pose=(1.5, 1.0, 0.3))
    angles, ranges = a.sensor.beams(scan)
    mask = np.zeros(len(ranges), dtype=bool)
    mask[::4] = True
    assert a.filter.observe(angles, ranges, 6.0, mask)
    b.filter.observe(angles[~mask], ranges[~mask], 6.0)
    assert np.allclose(a.filter.weights, b.filter.weights, rtol=1e-9, atol=1e-15)
    assert np.allclose(a.filter.estimate, b.filter.estimate, atol=1e-12)


def test_short_reading_log_likelihoods_sum_the_kept_terms(room, field):
    rng = np.random.default_rng(5)
    c = MCLConfig(z_short=SHORT_READING_WEIGHT)
    model = LikelihoodFieldModel(field, SPEC, c)
    particles = _cloud(rng, 20)
    angles, ranges = model.beams(synthetic_scan(room, (1.5, 1.0, 0.3), (0, 0, 0), rng, 0.01))
    ranges = ranges * np.where(rng.random(len(ranges)) < 0.3, 0.5, 1.0)
    mask = rng.random(len(ranges)) < 0.2
    out, full = np.empty(len(particles)), np.empty(len(particles))
    assert model.log_likelihoods(particles, angles, ranges, 6.0, out, mask) == (~mask).sum()
    model.log_likelihoods(particles, angles[~mask], ranges[~mask], 6.0, full)
    assert np.allclose(out, full, rtol=1e-12)


def test_a_radio_with_no_teammate_changes_nothing():
    """A fleet of one with a radio hears nobody and masks nothing: its track is the one without a radio, bit
    for bit (what it tells is its estimate after the tick's update, which the control path reads unchanged)."""
    from discretizer.controller_registry import AGENT
    from discretizer.physics_fleet import FleetSpec, PhysicsFleet
    from discretizer.sensing import SensingConfig

    def track(radio):
        fleet = PhysicsFleet(map_path("furnished"), FleetSpec((AGENT,)), noise="realistic",
                             sensing=SensingConfig(mode="lidar").validate(), radio=radio)
        fleet.reset(3, (8, 4))
        rows = []
        for a in (0, 1, 1, 2, 3, 0, 1):
            fleet.step({0: a})
            rows.append(fleet.envs[0].est.pose())
        return rows, fleet.envs[0].est

    plain, _ = track(None)
    told, est = track(RadioSpec())
    assert told == plain and est.team is not None and est.team.masked == 0
