"""A robot's parts on their own: the bumper switches on a chassis's contact marks, the dirt sensor on a brush's
total, and a Robot made of them."""

from types import SimpleNamespace

import numpy as np

from robotsim.brush import DirtSensor
from robotsim.bumpers import BumperSwitches, debounce_ticks
from robotsim.config import SimConfig
from robotsim.noise import BlockDraws, NoiseConfig
from robotsim.room import load_room
from robotsim.sim import Simulation
from tests.support import map_path


def _switches(bump_miss=0.0):
    cfg = SimConfig(noise=NoiseConfig(bump_miss=bump_miss))
    switches = BumperSwitches(cfg)
    switches.reset_stream(np.random.default_rng(0))
    chassis = SimpleNamespace(contact_left=False, contact_right=False)
    switches.reset(chassis)
    return switches, chassis, cfg.dt


def _tick(switches, chassis, tick, left=False, right=False):
    chassis.contact_left, chassis.contact_right = left, right
    switches.sense(tick)


def test_bumper_switches_latch_until_taken_and_count_a_flicker_as_one_bump():
    switches, chassis, dt = _switches()
    _tick(switches, chassis, 1, left=True)
    assert (chassis.contact_left, chassis.contact_right) == (False, False)  # read and cleared for the next tick
    assert switches.reported() == switches.contact() == (True, False)
    _tick(switches, chassis, 2)
    assert switches.reported() == (False, False)
    assert switches.take() == (True, False) and switches.take() == (False, False)
    gap = debounce_ticks(dt)  # DEBOUNCE_S in ticks: a contact again within it is the same bump
    _tick(switches, chassis, 1 + gap, right=True)
    assert switches.bump_count == 1 and switches.take() == (False, True)
    _tick(switches, chassis, 2 + gap)
    _tick(switches, chassis, 3 + 2 * gap, left=True, right=True)  # after a longer gap: a new one
    assert switches.bump_count == 2 and switches.take() == (True, True)


def test_a_missed_bump_stays_missed_while_its_contact_lasts_but_is_counted():
    switches, chassis, _ = _switches(bump_miss=1.0)
    for tick in range(1, 20):
        _tick(switches, chassis, tick, left=True)
    assert switches.contact() == (True, False) and switches.reported() == (False, False)
    assert switches.take() == (False, False) and switches.bump_count == 1


def test_the_dirt_sensor_reports_the_brushs_gain_per_period_through_its_noise():
    def sensor(**noise):
        s = DirtSensor(NoiseConfig(**noise), pixel_area=0.01)
        s.reset(BlockDraws(np.random.default_rng(0), "uniform"), removed=5.0)  # the first disc's dirt: not reported
        return s

    clean = sensor()
    clean.sense(7.0)
    clean.sense(7.0)
    clean.sense(8.5)
    assert clean.take() == (2.0 + 1.5) * 0.01 and clean.take() == 0.0
    deaf = sensor(dirt_miss=1.0)
    deaf.sense(9.0)
    assert deaf.take() == 0.0
    alarmed = sensor(dirt_false_alarm=1.0)
    alarmed.sense(5.0)
    assert 0.0 < alarmed.take() <= 0.01  # up to a pixel of dirt where the brush took none


def test_a_robot_is_made_of_its_parts_one_set_per_robot():
    sim = Simulation(load_room(map_path("empty")), seed=0)
    sim.drive.set_wheel_speeds(0.2, 0.2)
    sim.step(60)
    assert sim.drive.odometry().x > 0.15 and sim.bumpers.bump_count == 0
    assert sim.brush.path_length > 0.15 and len(sim.brush.trail) == 60 // sim.control_every + 1
    sim.reset(1)
    assert sim.brush.path_length == 0.0 and sim.drive.encoder_distances() == (0.0, 0.0)
