"""Relocalising by the walls: a robot whose estimate has spread follows a wall to a corner and relocalises there.

The IR vacuum sees at most 0.97 m ahead, so on open floor its filter has
nothing to weigh particles by and the cloud spreads with the odometry's
noise (docs/BRIDGE.md, "The IR vacuum's recovery"). A real vacuum that knows
it is lost makes for a wall. With ``wall_relocalise`` the environment
(:class:`discretizer.env_physics.PhysicsCoverageEnv`) checks the
localiser's position spread (the particle cloud's standard deviation) after
each step; above ``SPREAD_CELLS`` of a cell (half a cell: the believed cell
is then a guess) it runs :func:`relocalise_ticks` before it reads the next
state:

1. seek and follow a wall on the right with robotsim's classic wall follower
   (:class:`robotsim.controllers.WallFollow`, one owner of that logic), fed
   the fan from the scans the estimator took (``robotsim.loop.DriverLoop``),
   while the filter updates as on any drive;
   kept ``FOLLOW_GAP_M`` off the wall (the IR fan reads nothing nearer than
   2 cm: at the follower's own 3 cm it lost the wall and scraped it) with
   its right ray from the side wall sensor; wedged (the wheels turning and
   no echo moving, ``_StuckWatch``), it backs out and turns;
2. at an inner corner (``WallFollow.at_corner``: a wall ahead and on the
   right, after ``CORNER_AFTER_M`` of following, so not a wall met head-on)
   stand and take a reading at rest, then follow on, round the corner and
   along the next wall;
3. stop when the spread is below ``SETTLED_FRACTION`` of the trigger, or after
   ``TIMEOUT_S`` of driving; then drive back onto the believed cell's centre.

Off by default: it makes the IR vacuum's estimate centimetre-good in the
empty room and loses it in the furnished one (docs/BRIDGE.md).

Everything here reads the driver seam (scans, odometry, bumpers) and the
localiser; nothing reads the simulator's truth.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

SPREAD_CELLS = 0.5  # the trigger: a position spread above half a cell's side
FOLLOW_GAP_M = 0.12  # kept between rim and wall: inside the IR fan's 2-80 cm and the wall sensor's 1-25 cm
CORNER_AFTER_M = 0.3  # a corner counts once the robot has followed a wall this far (not a wall met head-on)
STUCK_WINDOW_S = 3.0  # stuck: over this long the wheels went STUCK_MOVED_M while no echo moved STUCK_STILL_M
STUCK_MOVED_M = 0.3
STUCK_STILL_M = 0.02
SIDE_SENSOR = "wall"  # the IR vacuum's right-side wall sensor: the follower's right ray when the robot has one
SETTLED_FRACTION = 0.5  # relocalised: the spread back below this fraction of the trigger
TIMEOUT_S = 90.0  # the longest a relocalisation drives (an empty 5 m room's perimeter is 20 m: 80 s at 0.25 m/s)


@dataclass
class RelocaliseStats:
    """What the relocalisations of a run did: started, got stuck and backed out (``stuck``: times), reached a
    corner, ended with the spread settled (else timed out), and the seconds they drove."""

    started: int = 0
    stuck: int = 0
    corners: int = 0
    relocalised: int = 0
    timed_out: int = 0
    time_s: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


def spread_limit(cell_size: float) -> float:
    """The position spread (m) above which a robot goes to relocalise."""
    return SPREAD_CELLS * cell_size


def lost(env) -> bool:
    """Whether ``env``'s localiser has spread beyond :func:`spread_limit` (only a Monte Carlo localiser has a
    spread to tell)."""
    loc = getattr(env.est, "loc", None)
    return loc is not None and loc.spread()[0] > spread_limit(env.room.cell_size)


def relocalise_ticks(env, rng: np.random.Generator, stats: RelocaliseStats):
    """Follow a wall to a corner and relocalise there (a tick programme on ``env``'s driver); updates ``stats``
    and returns whether the spread settled."""
    from robotsim import RobotConfig
    from robotsim.controllers import WallFollow
    from robotsim.loop import DriverLoop, Observation

    rc = RobotConfig()
    fan = "ir_fan" if env.hardware == "ir" else None
    loop = DriverLoop(env.driver, rc.fan_angles_deg, rc.fan_range_max, fan_sensor=fan)
    side = [r for r in env.hardware_spec.rangers if r.name == SIDE_SENSOR]
    right = int(np.argmin([abs(a + 90.0) for a in rc.fan_angles_deg]))
    # No lap: it keeps to the first wall.
    follower = WallFollow(rc, lap_s=math.inf, distance=env.hardware_spec.radius + FOLLOW_GAP_M)  # at its own speed
    follower.reset(rng)
    stats.started += 1
    t0 = env.driver.time
    settled = spread_limit(env.room.cell_size) * SETTLED_FRACTION
    cornered = False
    done = False
    followed, last = 0.0, None
    stuck = _StuckWatch(rc.fan_range_max)
    while env.driver.time - t0 < TIMEOUT_S:
        env.est.look()  # the fan as it is now (the filter takes its scans at its own gate)
        obs = loop.observe(env.est.last_scans)
        if side:
            obs = Observation(obs.time, obs.bumpers, obs.odometry, obs.wheel_speeds,
                              _with_side(obs.fan, right, env.est.last_scans.get(SIDE_SENSOR), rc.fan_range_max))
        o = obs.odometry
        if follower.mode == "follow" and last is not None:
            followed += math.hypot(o.x - last[0], o.y - last[1])
        last = (o.x, o.y)
        if stuck.check(obs):
            # Wheels turning, nothing in view moving: wedged (a chair's legs, a sofa's side the bumper misses).
            stats.stuck += 1
            follower.queue_escape(obs, math.pi / 2, back_s=0.6)
        if not cornered and followed >= CORNER_AFTER_M and follower.at_corner(obs):
            cornered = True
            stats.corners += 1
            yield from env._look()  # a reading at rest, two walls in view
        if cornered and env.est.loc.spread()[0] < settled:
            done = True
            break
        env.driver.command(*follower.act(obs))
        yield from env._tick(resting=False)
    env.driver.command(0.0, 0.0)
    stats.time_s += env.driver.time - t0
    if done:
        stats.relocalised += 1
    else:
        stats.timed_out += 1
    x, y, _ = env.est.pose()
    cell = env.room.cell_of(x, y)
    if env.movable[cell]:
        yield from env._recentre(cell)
    return done


def _with_side(fan: tuple, index: int, scan, fan_max: float) -> tuple:
    """The fan with its right ray read from the side sensor's one beam (no echo: the fan's reach)."""
    if scan is None or not len(scan.ranges):
        return fan
    r = float(scan.ranges[0])
    out = list(fan)
    out[index] = min(r, fan_max) if math.isfinite(r) else fan_max
    return tuple(out)


class _StuckWatch:
    """Wedged: over STUCK_WINDOW_S the odometry travelled STUCK_MOVED_M while every ray that echoed at both ends
    of the window (two at least) read within STUCK_STILL_M of what it read then. Sampled every 0.5 s."""

    def __init__(self, fan_max: float):
        self.fan_max = fan_max  # a ray reading this had no echo
        self.samples: list = []  # (time, odometry distance so far, fan)
        self.distance = 0.0
        self.last = None

    def check(self, obs) -> bool:
        o = obs.odometry
        if self.last is not None:
            self.distance += math.hypot(o.x - self.last[0], o.y - self.last[1])
        self.last = (o.x, o.y)
        if self.samples and obs.time - self.samples[-1][0] < 0.5:
            return False
        self.samples.append((obs.time, self.distance, obs.fan))
        while self.samples and obs.time - self.samples[0][0] > STUCK_WINDOW_S + 1e-9:
            self.samples.pop(0)
        t, d, fan = self.samples[0]
        if obs.time - t < STUCK_WINDOW_S - 0.5 or self.distance - d < STUCK_MOVED_M:
            return False
        both = [(a, b) for a, b in zip(fan, obs.fan) if a < self.fan_max and b < self.fan_max]
        if len(both) >= 2 and all(abs(a - b) < STUCK_STILL_M for a, b in both):
            self.samples = []  # one escape per wedging
            return True
        return False

