"""CPU time per simulator tick, and where it goes: ``PYTHONPATH=<checkout> python tools/tick_cost.py [seconds]``.

Runs ``run_episode`` (bounce, room30_a, the bench's setting) for ``seconds``
of simulated time (default 120) three times and prints the best CPU time
(``time.process_time``) per tick, then one cProfile run's time by group
(tottime, as a share of the profile). Only public ``robotsim`` names it has
had since before ``robotsim.pmfast`` are used, so the same file times an
older checkout: run it with ``PYTHONPATH`` set to each checkout in turn on
the same machine to compare them (docs/ROBOTSIM.md, "Where the time goes").
"""

from __future__ import annotations

import cProfile
import json
import pstats
import sys
import time

GROUPS = {
    "pymunk Python layer (Space.step, Body properties)": ["space.py:628(step)", "space.py:378(add)", "_typing_attr",
                                                           "pymunk/body.py"],
    "chipmunk step (C)": ["cpSpaceStep"],
    "bumper pre-solve callback": ["_callbacks.py", "on_bumper", "contact_point_set", "world_to_local", "arbiter.py",
                                  "cpArbiter"],
    "motors and control body (drive)": ["(_drive)", "(drive)", "cpBodySet", "cpBodyGet"],
    "encoders, bumpers, odometry (sense)": ["(_sense)", "(sense)", "_sense_bumpers", "_odometry_update"],
    "brush stamp and dirt": ["_control_boundary", "dirt.py", "(_stamp)", "_sense_dirt", "flush_stamp"],
    "controller, observation, coverage record, penetration": ["controllers.py", "Observation", "observe", "odometry",
                                                              "take_bumpers", "set_wheel_speeds", "metrics.py",
                                                              "penetration", "point_query", "cpSpacePointQuery",
                                                              "coverage", "math.cos", "math.sin", "(time)", "(tick)"],
    "tick loop": ["(_run)", "run_one", "(run)", "(step)", "pmfast"],
}


def main(seconds: float = 120.0) -> dict:
    import robotsim.sim
    from robotsim.bench import bench_room
    from robotsim.controllers import make_controller
    from robotsim.episode import run_episode
    from robotsim.sim import Simulation

    room = bench_room()
    sim = Simulation(room, seed=0)
    run_episode(room, make_controller("bounce"), 5.0, seed=0, sim=sim)  # warm-up (numba caches)

    def run(i: int) -> float:
        t0 = time.process_time()
        run_episode(room, make_controller("bounce"), seconds, seed=i, sim=sim)
        return time.process_time() - t0

    cpu = min(run(i) for i in range(3))
    ticks = seconds / sim.config.dt
    profile = cProfile.Profile()
    profile.enable()
    run(0)
    profile.disable()
    shares = dict.fromkeys(GROUPS, 0.0)
    shares["other"] = 0.0
    total = 0.0
    for (path, line, name), (_, _, tottime, _, _) in pstats.Stats(profile).stats.items():
        key = f"{path}:{line}({name})"
        total += tottime
        group = next((g for g, patterns in GROUPS.items() if any(p in key for p in patterns)), "other")
        shares[group] += tottime
    return {"code": robotsim.sim.__file__, "seconds": seconds, "cpu_s": cpu, "us_per_tick": cpu / ticks * 1e6,
            "realtime_factor_cpu": seconds / cpu,
            "profile_shares": {g: round(v / total, 3) for g, v in sorted(shares.items(), key=lambda kv: -kv[1])}}


if __name__ == "__main__":
    print(json.dumps(main(float(sys.argv[1]) if len(sys.argv) > 1 else 120.0), indent=1))
