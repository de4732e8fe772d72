"""The IR vacuum's recovery on open floor: lost, it follows a wall to a corner and relocalises there."""

import math

import numpy as np
import pytest

from discretizer.env_physics import PhysicsCoverageEnv, run_alone, sim_robot
from discretizer.relocalise import RelocaliseStats, lost, relocalise_ticks, spread_limit
from tests.support import map_path

ROOM = str(map_path("empty_room"))


def _blind_env(truths):
    """An IR vacuum in the empty room whose environment gets no ground truth (a real robot's case); the truth is
    kept aside in ``truths`` for the test's scoring only."""
    def factory(room, hardware, noise, seed, start):
        driver, truth = sim_robot(room, hardware, noise, seed, start)
        truths.append(truth)
        return driver, None

    return PhysicsCoverageEnv(ROOM, noise="realistic", sensing="ir", robot_factory=factory, wall_relocalise=True)


def _lost_robot(seed):
    """The robot set down, then its filter told a prior 25 cm off with a wide cloud: lost as on open floor."""
    truths = []
    env = _blind_env(truths)
    env.reset(seed=seed, options={"start": (5, 5)})
    x, y, th = env.est.pose()
    env.est.loc.reset((x + 0.2, y - 0.15, th), (0.3, 0.3, math.radians(3.0)))
    return env, truths[0]


def _error(env, truth) -> float:
    p, e = truth.pose(), env.est.loc.pose(env.est.odom.pose)
    return math.hypot(p[0] - e[0], p[1] - e[1])


def test_a_lost_ir_vacuum_follows_a_wall_to_a_corner_and_relocalises_without_ground_truth():
    env, truth = _lost_robot(3)
    assert env.truth is None and lost(env)
    before = _error(env, truth)
    stats = RelocaliseStats()
    settled = run_alone(relocalise_ticks(env, np.random.default_rng(0), stats), env.driver)
    assert settled and stats.started == stats.corners == stats.relocalised == 1 and stats.timed_out == 0
    assert before > 0.2 and _error(env, truth) < 0.05
    assert env.est.loc.spread()[0] < spread_limit(env.room.cell_size)
    # It ends back on its believed cell's centre, ready for the next primitive.
    x, y, _ = env.est.pose()
    cx, cy = env.room.cell_center(*env.room.cell_of(x, y))
    assert math.hypot(x - cx, y - cy) < 0.06


def test_relocalising_runs_the_same_for_a_seed():
    runs = []
    for _ in range(2):
        env, truth = _lost_robot(4)
        stats = RelocaliseStats()
        run_alone(relocalise_ticks(env, np.random.default_rng(1), stats), env.driver)
        runs.append((stats.to_dict(), env.est.pose(), truth.pose()[:3]))
    assert runs[0] == runs[1] and runs[0][0]["corners"] == 1


@pytest.mark.parametrize("flag", [False, True])
def test_the_flag_reaches_the_robot_and_stays_off_by_default(flag):
    from discretizer.transfer_config import TransferConfig
    from discretizer.app.transfer import transfer

    config = TransferConfig(map=ROOM, alpha=1.0, gamma=0.1, lam=1.0, episodes=2, steps=2, seed=0, sensing="ir",
                            controllers=(), wall_relocalise=flag)
    r = transfer(config)
    assert (r["relocalise"] is not None) is flag
    if flag:
        assert set(r["relocalise"]) == {"started", "stuck", "corners", "relocalised", "timed_out", "time_s"}
