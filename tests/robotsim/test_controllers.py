"""Every classic controller runs in every shipped room; episodes are deterministic."""

import glob
import os

import numpy as np
import pytest

from basekit.errors import InputError
from robotsim.controllers import CONTROLLERS, make_controller
from robotsim.episode import run_episode
from robotsim.noise import noise_preset
from robotsim.room import Room, load_room
from robotsim.config import SimConfig
from robotsim.sim import Simulation
from tests.support import MAPS

SHIPPED = sorted(glob.glob(os.path.join(MAPS, "*.yaml")) + glob.glob(os.path.join(MAPS, "ros", "*.yaml")))


@pytest.fixture(scope="module")
def rooms():
    return {os.path.basename(p): load_room(p) for p in SHIPPED}


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controller_runs_in_every_shipped_room(rooms, name):
    for room_name, room in rooms.items():
        sim = Simulation(room, seed=0)
        worst = 0.0

        def watch(s):
            nonlocal worst
            worst = max(worst, s.penetration())

        result = run_episode(room, make_controller(name, sim.config.robot), 40.0, seed=1, sim=sim,
                             on_frame=watch, frame_every_s=0.5)
        assert result.path_length_m > 0.5, (room_name, result)
        assert 0 < result.floor_coverage <= 1
        assert worst < 0.005, room_name
        p = sim.pose()
        assert all(np.isfinite(p)), room_name


def test_controllers_cover_the_empty_room():
    room = Room(cell_size=0.4)
    got = {}
    for name in CONTROLLERS:
        got[name] = run_episode(room, make_controller(name), 240.0, seed=0).floor_coverage
    # Loose floors: each is a working coverage strategy, boustrophedon the most systematic.
    assert got["boustrophedon"] > 0.75
    assert min(got.values()) > 0.3, got


def test_same_seed_same_episode_under_noise():
    room = Room(cell_size=0.4)
    cfg = SimConfig(noise=noise_preset("realistic"))
    a = run_episode(room, make_controller("bounce"), 60.0, seed=11, config=cfg)
    b = run_episode(room, make_controller("bounce"), 60.0, seed=11, config=cfg)
    c = run_episode(room, make_controller("bounce"), 60.0, seed=12, config=cfg)
    assert a.to_dict() == b.to_dict()
    assert a.to_dict() != c.to_dict()


def test_metrics_definitions_hold():
    room = Room(cell_size=0.4)
    r = run_episode(room, make_controller("boustrophedon"), 300.0, seed=0)
    assert r.redundancy == pytest.approx(r.swept_area_m2 / r.unique_area_m2 - 1)
    assert r.unique_area_m2 <= r.swept_area_m2
    assert r.dirt_removed == pytest.approx(r.dirt_removed_m2 / (room.size**2), rel=0.02)
    curve = np.array(r.floor_curve)
    assert np.all(np.diff(curve[:, 1]) >= 0) and np.all(np.diff(curve[:, 0]) > 0)
    if r.time_to_90_s is not None:
        assert curve[curve[:, 0] < r.time_to_90_s - 1, 1].max(initial=0) < 0.9
        assert r.floor_coverage >= 0.9


def test_unknown_controller():
    with pytest.raises(InputError, match="unknown controller 'zigzag'"):
        make_controller("zigzag")
