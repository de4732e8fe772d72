"""Lane ends driven as U-turns (``CoveragePlanner.u_turn``), and the planner's localiser set by its caller."""

import math
from dataclasses import replace

import numpy as np

from discretizer.coverage_plan import STRAIGHT_ON, UTURN_MISS_PX, CoveragePlanner, Leg, Motion
from robotsim import RobotConfig
from robotsim.hardware import ROBOT_PRESETS
from robotsim.room import Room
from robotsim.shapes import Rect

RC = RobotConfig()


def _planner(room, start=(0.5, 0.5)):
    return CoveragePlanner(room, RC.radius, RC.brush_radius, start, Motion.of(ROBOT_PRESETS["lidar"]))


def _edge_swept(p):
    centres = np.zeros(p.free.shape, dtype=np.uint8)
    for loop in p.edge_loops(p.target):
        centres[loop[:, 0], loop[:, 1]] = 1
    return p.sweep(centres)


def _swept(p, points):
    return p.covered_by([Leg(tuple(map(tuple, points)), "lane")])


def _turns(points):
    h = np.arctan2(*np.diff(np.asarray(points), axis=0).T[::-1])
    return np.abs(np.remainder(np.diff(h) + np.pi, 2 * np.pi) - np.pi)


def _north_lanes(p):
    """Two neighbouring lanes, the first driven north to the wall's margin (as a lane is), the next back south."""
    top, x0, x1 = round((4.0 - RC.radius - 0.03) / p.res), 50, 50 + p.lane_px  # pixels, as lanes' ends are
    return p.centre(50, x0), p.centre(top, x0), p.centre(top, x1), p.centre(50, x1)


def test_a_u_turn_keeps_to_the_free_space_and_leaves_none_of_the_lanes_ends_floor():
    p = _planner(Room(cell_size=0.4))
    a0, a, b, b1 = _north_lanes(p)
    floor = p.target & ~_edge_swept(p)  # what the lanes are for: the edge pass sweeps the strip along the wall
    turn = p.u_turn(a0, a, b, b1, floor)
    assert turn is not None
    pts = np.asarray(turn)
    assert all(p.space[p.pixel(x, y)] for x, y in turn)
    # Both lanes cut back by half their spacing, the apex level with their ends: no nearer the wall than they went.
    half = 0.5 * (b[0] - a[0])
    assert np.allclose(pts[0], (a[0], a[1] - half)) and np.allclose(pts[-1], (b[0], b[1] - half))
    assert pts[:, 1].max() <= a[1] + 1e-9 and pts[:, 1].max() >= a[1] - 0.01
    # Driven without a stop: from the lane, round the arc and into the next lane, no corner the follower stops at.
    path = [a0, *turn, b1]
    assert (_turns(path) <= STRAIGHT_ON).all()
    # The lanes cut short and the arc sweep what the whole lanes would of the floor they are for.
    whole = _swept(p, [a0, a]) | _swept(p, [b, b1])
    assert int((floor & whole & ~_swept(p, path)).sum()) <= UTURN_MISS_PX


def test_no_u_turn_where_it_would_leave_floor_or_meet_an_obstacle():
    p = _planner(Room(cell_size=0.4))
    a0, a, b, b1 = _north_lanes(p)
    # Without the edge pass the lanes' ends sweep floor along the wall that the arc, cut back, would not.
    assert p.u_turn(a0, a, b, b1, p.target) is None
    # A box just beyond the lanes' ends, between them: the arc would run into it.
    ends = (1.0, 2.4), (1.0 + p.lane_px * p.res, 2.4)
    boxed = _planner(Room(cell_size=0.4, shapes=(Rect(1.0 + 0.5 * p.lane_px * p.res, 2.6, 0.05, 0.05),)))
    assert boxed.space[boxed.pixel(*ends[0])] and boxed.space[boxed.pixel(*ends[1])]
    assert boxed.u_turn((1.0, 1.0), ends[0], ends[1], (ends[1][0], 1.0), np.zeros_like(boxed.free)) is None
    # The same lanes in the open room: the turn fits (nothing left to sweep, so nothing is left).
    assert p.u_turn((1.0, 1.0), ends[0], ends[1], (ends[1][0], 1.0), np.zeros_like(p.free)) is not None


def test_a_rooms_plan_joins_its_lanes_by_u_turns():
    """In an empty room the lanes meet the edge pass's strip at both ends: one lane leg runs through them all."""
    room = Room(cell_size=0.4)
    p = _planner(room)
    legs = p.plan(0.5, 0.5)
    lanes = [leg for leg in legs if leg.kind == "lane"]
    assert len(lanes) == 1 and len(lanes[0].points) > 40
    assert (_turns(lanes[0].points) <= STRAIGHT_ON).all()
    assert np.array_equal(p.covered_by(legs) & p.target, p.target)


def test_the_planners_localiser_takes_the_mcl_config_it_is_given(monkeypatch):
    """Through the controller registry (as transfer makes it) the planner localises with the ControllerSetting's
    MCLConfig; without one, with MCLConfig's defaults (the agent's)."""
    import discretizer.planner as planner
    from discretizer.controller_registry import ControllerSetting, make_bridge_controller
    from discretizer.localisation.config import MCLConfig

    used = []

    class Env(planner.PhysicsCoverageEnv):
        def reset(self, **kw):
            out = super().reset(**kw)
            used.append(self.est.loc.config)
            return out

    monkeypatch.setattr(planner, "PhysicsCoverageEnv", Env)
    room = Room(cell_size=0.25)
    given = MCLConfig(beam_skip=True, n_particles=150)
    # The planner's robot adds its own two options to what it is given (discretizer.planner.planner_mcl).
    own = {"bump_onset": True, "cluster_by_mass": True}
    for cfg, expect in ((given, replace(given, **own)), (None, MCLConfig(**own))):
        setting = ControllerSetting(RC, room, np.zeros((10, 10), dtype=bool), mcl_config=cfg)
        r = make_bridge_controller("planner", setting).run(room, 2.0, 0)
        assert used[-1] == expect and r["record"] is not None
    assert math.isfinite(r["localisation_error_mean_m"])


def test_without_u_turns_each_lane_is_a_leg_of_its_own():
    """What robots splitting one plan drive (discretizer.physics_fleet): the lanes stopped at and hopped between."""
    p = CoveragePlanner(Room(cell_size=0.4), RC.radius, RC.brush_radius, (0.5, 0.5), Motion.of(ROBOT_PRESETS["lidar"]),
                        u_turns=False)
    legs = p.plan(0.5, 0.5)
    lanes = [leg for leg in legs if leg.kind == "lane"]
    assert len(lanes) > 10 and all(len(leg.points) == 2 for leg in lanes)
    assert np.array_equal(p.covered_by(legs) & p.target, p.target)
