"""The planner's robot pressed against something: its localiser takes a held bumper as one piece of evidence and
goes on taking scans (``MCLConfig.bump_onset``), takes its estimate from the cluster of the most weight
(``MCLConfig.cluster_by_mass``), and its follower, stalled with the bumper pressed, backs off instead of pushing on
(``discretizer.planner.STALL_PUSH``).

Scripted scenarios, no physics: the localiser on two particles and odometry told by hand; the follower standing at
one pose with its bumper pressed.
"""

import math

import numpy as np
import pytest

from discretizer.localisation import LikelihoodField, MCLConfig, MonteCarloLocaliser
from discretizer.localisation.particle_filter import _heaviest_neighbourhood, cluster_mean
from discretizer.localisation.reference import _neighbours
from discretizer.planner import BACK_OFF_M, STALL_S, FollowPath, planner_mcl
from robotsim.hardware import ROBOT_PRESETS
from robotsim.loop import Observation
from robotsim.noise import wrap_angle
from robotsim.room import Room

SPEC = ROBOT_PRESETS["lidar"]


@pytest.fixture(scope="module")
def field():
    return LikelihoodField.from_room(Room(cell_size=0.4))


def _two(field, config):
    """A localiser on two particles: one touching the west wall with its bumper, one in the open."""
    loc = MonteCarloLocaliser(field, SPEC, config, 0, initial_pose=(1, 1, 0), initial_sigma=(0, 0, 0))
    loc.particles = np.array([[SPEC.radius + 0.005, 0.8, math.pi], [2.2, 0.8, 0.0]])
    loc.begin((0.0, 0.0, 0.0))
    return loc


def test_a_held_bumper_weighs_once_per_press(field):
    loc = _two(field, MCLConfig(n_particles=2, bump_onset=True))
    here = (0.0, 0.0, 0.0)
    loc.bump(True, False, here)
    once = loc.weights.copy()
    assert once[0] > 0.9
    for _ in range(30):  # held pressed: no new evidence
        loc.bump(True, False, here)
    np.testing.assert_array_equal(loc.weights, once)
    loc.bump(False, False, here)  # released ...
    loc.bump(True, False, here)  # ... and pressed again: evidence again
    assert loc.weights[1] < once[1]
    # The default: every call while pressed weighs again.
    every = _two(field, MCLConfig(n_particles=2))
    every.bump(True, False, here)
    first = every.weights[1]
    every.bump(True, False, here)
    assert every.weights[1] < first


def test_a_held_bumper_leaves_the_scans_gate_where_the_last_scan_put_it(field):
    """Pressed while the wheels turn (slipping against what it pushes), the odometry passes the gate and the next
    scan counts; by default every bump restarts the gate, so a bumper held pressed gets no scan at all."""
    for onset, wants in ((True, True), (False, False)):
        loc = _two(field, MCLConfig(n_particles=2, bump_onset=onset, update_min_d=0.1))
        for k in range(1, 13):
            loc.bump(True, False, (0.01 * k, 0.0, 0.0))
        assert loc.wants_update((0.12, 0.0, 0.0)) is wants


def test_the_estimate_by_mass_is_the_cloud_not_a_lone_heavier_particle():
    rng = np.random.default_rng(np.random.SeedSequence(17))
    cloud = np.column_stack((rng.normal(1.0, 0.05, 199), rng.normal(2.0, 0.05, 199), rng.normal(0.3, 0.05, 199)))
    lone = np.array([[3.0, 0.5, -2.0]])
    particles = np.vstack((cloud, lone))
    w = np.r_[np.full(199, 0.8 / 199), 0.2]  # the lone one outweighs any one of the cloud, not the cloud
    heaviest = cluster_mean(particles, w, 0.3, 0.5)
    assert heaviest == pytest.approx((3.0, 0.5, -2.0))
    x, y, th = cluster_mean(particles, w, 0.3, 0.5, by_mass=True)
    assert math.hypot(x - 1.0, y - 2.0) < 0.03 and abs(wrap_angle(th - 0.3)) < 0.03


def test_the_by_mass_choice_equals_the_reference_on_the_neighbourhoods_edges():
    # Pairs exactly at the radius and at the angle, one ulp either side of them, across the +-pi seam and beyond it
    # (headings not wrapped), and NaNs: the kernel's shortcuts must decide each pair as the exact tests do.
    r, a = 0.3, 0.5
    up, down = (lambda v: float(np.nextafter(v, math.inf))), (lambda v: float(np.nextafter(v, -math.inf)))
    xs = [0.0, r, up(r), down(r), 2 * r, -r, 0.1]
    ths = [0.0, a, up(a), down(a), -a, math.pi - 1e-12, -math.pi + 1e-12, 2 * math.pi + a, math.pi, -math.pi]
    pts = [(x, y, th) for x in xs for y in (0.0, r, down(r)) for th in ths]
    pts += [(math.nan, 0.0, 0.0), (0.0, 0.0, math.nan)]
    particles = np.ascontiguousarray(pts, dtype=np.float64)

    def reference(w):
        mass = [sum(m[0] for m in _neighbours(pts, list(w), i, r, a)) if w[i] > 0 else -1.0 for i in range(len(pts))]
        return max(range(len(pts)), key=lambda i: (mass[i], -i))

    rng = np.random.default_rng(np.random.SeedSequence(19))
    for w in (rng.random(len(pts)), np.ones(len(pts)), rng.integers(0, 3, len(pts)).astype(float)):
        assert _heaviest_neighbourhood(particles, np.ascontiguousarray(w), r, a) == reference(w)
    for centre in range(len(pts)):  # one heavy particle at a time: the others' choice turns on their pairs with it
        w = np.full(len(pts), 1e-3)
        w[centre] = 1.0
        assert _heaviest_neighbourhood(particles, w, r, a) == reference(w)


def test_the_planners_localiser_is_the_given_one_with_both():
    assert planner_mcl().bump_onset and planner_mcl().cluster_by_mass
    given = planner_mcl(MCLConfig(beam_skip=True, n_particles=250))
    assert given.beam_skip and given.n_particles == 250 and given.bump_onset and given.cluster_by_mass
    assert not MCLConfig().bump_onset and not MCLConfig().cluster_by_mass  # the agent's localiser: neither


def _pressed(known, seconds: float = STALL_S + 10.0):
    """A follower on a path east from (1, 1), its bumper pressed all along and its pose never changing (the wheels
    slip against what it pushes, and so does the back-off, which gives up after its own time-out); the motion and
    the wheel commands it gave."""
    pose = (1.0, 1.0, 0.0)

    def sense(t):
        return Observation(t, (True, True), None, None, (), pose, True, None)

    motion = FollowPath([pose[:2], (2.0, 1.0), (2.0, 2.0)], Room(cell_size=0.4), SPEC, sense(0.0), known=known,
                        known_side=lambda x, y, th: 1.0)
    commands = []
    for k in range(int(round(seconds / SPEC.dt))):
        wheels = motion.act(sense(k * SPEC.dt))
        if motion.done:
            break
        commands.append(wheels)
    return motion, commands


def test_stalled_against_what_the_map_lacks_it_backs_off_and_counts_a_bump():
    motion, commands = _pressed(lambda x, y, th: False)
    assert motion.done and motion.result.reason == "bumped"
    assert motion.bumped_at == (1.0, 1.0, 0.0)
    assert any(left < 0 and right < 0 for left, right in commands)  # it reversed
    assert tuple(motion.rest[-1]) == (2.0, 2.0)  # the rest, driven next round the place taken out
    assert BACK_OFF_M > 0


def test_stalled_against_the_maps_wall_it_backs_off_and_leaves_no_rest_to_push_on():
    motion, commands = _pressed(lambda x, y, th: True)
    assert motion.done and motion.result.reason == "timeout" and motion.bumped_at is None
    assert any(left < 0 and right < 0 for left, right in commands)
    assert motion.rest == ()  # it got nowhere: the rest would start where it stalled
