"""CPU time per simulator tick, and where it goes: ``PYTHONPATH=<checkout> python tools/tick_cost.py [seconds]``.

Runs ``run_episode`` (bounce, room30_a, the bench's setting) for ``seconds``
of simulated time (default 120) three times and prints the best CPU time
(``time.process_time``) per tick, then one cProfile run's time by group
(tottime, as a share of the profile). Only public ``robotsim`` names it has
had since before ``robotsim.pmfast`` are used, so the same file times an
older checkout: run it with ``PYTHONPATH`` set to each checkout in turn on
the same machine to compare them (docs/ROBOTSIM.md, "Where the time goes").

``python tools/tick_cost.py bridge SENSING NOISE [repeats]`` does the same for the bridge: the episode of
``python -m discretizer bench`` (200 random primitives in the furnished room, ``PhysicsCoverageEnv`` with
``SENSING`` and ``NOISE``), best of ``repeats`` (default 3) per tick, and one profile by group. It too uses
only names the bridge has had since the issue-time code (33e11eb).

``python tools/tick_cost.py lidar-parts [repeats]`` takes the bench's three pipelines in turn (the oracle without
noise, the oracle and the lidar vacuum under realistic noise; best of ``repeats``, default 5), then times the lidar
episode's own parts once more by wrapping them (``time.perf_counter`` around each call, about 0.1 us each; their
shares of that episode's time, times the best CPU time): the
filter updates (``MonteCarloLocaliser.update``: motion model, sensor model, resampling, estimate), the scans
(``SimDriver.scan``: casting and noise), the fused odometry (``FusedOdometry.update``, every tick) and the dirt
belief's sweeps; ``budget_s`` is the lidar episode's CPU time that would read 0.55 in ``lidar_vs_oracle``;
``us_per_tick`` is each pipeline's best CPU time per tick, and ``noise_cost_s`` splits the realistic oracle's time
beyond the noiseless one into its extra ticks (at the noiseless cost per tick) and its extra cost per tick. It uses
names the bridge has had since 788665a.

``python tools/tick_cost.py noise-parts [repeats]`` times what the realistic preset's noise costs a tick: the bench's
oracle episode (the true pose, so the noise moves the robot but no estimate) without noise, with the realistic
preset, and with the realistic preset less one source at a time (``NOISE_SOURCES``), best CPU time per tick of
``repeats`` (default 5) taken in turn; ``source_us_per_tick`` is each source's share (the preset's figure less the
figure without it).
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
    "encoders, bumpers, odometry (sense)": ["(_sense)", "(sense)", "_sense_bumpers", "_odometry_update", "(count)",
                                            "(_press)", "gyro.py"],
    "brush stamp and dirt": ["_control_boundary", "dirt.py", "(_stamp)", "_sense_dirt", "flush_stamp", "brush.py",
                             "(redraw_noise)"],
    "controller, observation, coverage record, penetration": ["controllers.py", "Observation", "observe", "odometry",
                                                              "take_bumpers", "set_wheel_speeds", "metrics.py",
                                                              "penetration", "point_query", "cpSpacePointQuery",
                                                              "coverage", "math.cos", "math.sin", "(time)", "(tick)"],
    "tick loop": ["(_run)", "run_one", "(run)", "(step)", "pmfast"],
}


def main(seconds: float = 120.0) -> dict:
    import robotsim.sim
    from robotsim.bench_sim import bench_room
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
    return {"code": robotsim.sim.__file__, "seconds": seconds, "cpu_s": cpu, "us_per_tick": cpu / ticks * 1e6,
            "realtime_factor_cpu": seconds / cpu, "profile_shares": _profile_shares(lambda: run(0), GROUPS)}


BRIDGE_GROUPS = {
    "scoring and truth reads (coverage record, true cells, held cells, info; the oracle's true pose)": [
        "metrics.py", "(cell_dirt)", "truth.py", "discretizer/scoring.py", "_info", "belief_accuracy",
        "ternary_cells", "_methods.py", "numeric.py", "method 'reduce'", "method 'copy'"],
    "physics tick (motors, chipmunk, encoders, gyro, bumpers, brush, scan schedule)": [
        "robotsim/sim.py", "robotsim/world.py", "robotsim/body.py", "pmfast", "cpSpace", "cpBody", "robotsim/dirt.py",
        "robotsim/drive.py", "robotsim/gyro.py", "robotsim/bumpers.py", "robotsim/brush.py", "robotsim/rays.py",
        "(error)", "(_load)", "noise.py:166(take)", "(fire)", "(moving_geometry)"],
    "localiser updates (motion model, sensor model, filter, gate's scan, carry)": [
        "sensor_model.py", "particle_filter.py", "motion_model.py", "localiser.py:182(update)", "(_move_to)",
        "(_anchor_at)", "(_take)", "(_update)", "(bump)", "mcl.py"],
    "scans (ray casting, range noise)": ["raycast.py", "robotsim/sensors.py", "_read_ranges", "(_take_scans)",
                                         "(scan)", "method 'advance'", "standard_normal", "method 'random'"],
    "estimator per tick (fused odometry, gate, pose carry, driver readings)": [
        "estimators.py", "odometry.py", "localiser.py", "localisation.py", "robotsim/driver.py", "noise.py"],
    "primitive controller (turn, drive, rest)": ["primitives.py"],
    "dirt belief": ["belief.py"],
    "percept (state index per primitive)": ["sensing.py", "grid.py", "nearest_dirt.py"],
    "bridge tick loop (env, run_alone, step)": ["env_physics.py"],
}


def bridge(sensing: str, noise: str, repeats: int = 3) -> dict:
    """Per-tick CPU of the discretizer bench's episode (``sensing``, ``noise``) and its profile by group."""
    from pathlib import Path

    import numpy as np

    import discretizer
    from discretizer.env_physics import PhysicsCoverageEnv

    room = str(Path(discretizer.__file__).resolve().parents[1] / "assets" / "maps" / "furnished.yaml")
    steps = 200
    actions = np.random.default_rng(0).integers(4, size=steps)
    env = PhysicsCoverageEnv(room, sensing=sensing, noise=noise, max_steps=steps)
    env.reset(seed=99)
    env.step(0)  # warm-up (numba caches)

    def run(i: int) -> float:
        env.reset(seed=i)
        t0 = time.process_time()
        for a in actions:
            env.step(int(a))
        return time.process_time() - t0

    cpu = min(run(i) for i in range(repeats))
    ticks = round(env.driver.time / env.hardware_spec.dt)
    shares = _profile_shares(lambda: run(0), BRIDGE_GROUPS)
    return {"code": discretizer.__file__, "sensing": sensing, "noise": noise, "primitives": steps, "ticks": ticks,
            "cpu_s": cpu, "primitives_per_s": steps / cpu, "us_per_tick": cpu / ticks * 1e6, "profile_shares": shares}


def _bench_episodes(cases, repeats: int):
    from pathlib import Path

    import numpy as np

    import discretizer
    from discretizer.env_physics import PhysicsCoverageEnv

    room = str(Path(discretizer.__file__).resolve().parents[1] / "assets" / "maps" / "furnished.yaml")
    actions = np.random.default_rng(0).integers(4, size=200)
    envs = {}
    for sensing, noise in cases:
        env = envs[sensing, noise] = PhysicsCoverageEnv(room, sensing=sensing, noise=noise, max_steps=len(actions))
        env.reset(seed=99)
        env.step(0)  # warm-up (numba caches)

    def run(env, i: int) -> float:
        env.reset(seed=i)
        t0 = time.process_time()
        for a in actions:
            env.step(int(a))
        return time.process_time() - t0

    best = {key: run(env, 0) for key, env in envs.items()}
    per_tick = {key: best[key] / _ticks(env) for key, env in envs.items()}
    for i in range(1, repeats):  # in turn, so that a burst of load elsewhere lands on all of them alike
        for key, env in envs.items():
            cpu = run(env, i)
            best[key] = min(best[key], cpu)
            per_tick[key] = min(per_tick[key], cpu / _ticks(env))
    return envs, best, per_tick, run  # per_tick: each case's best CPU per tick (tick counts differ by seed)


def _ticks(env) -> int:
    return round(env.driver.time / env.hardware_spec.dt)


def lidar_parts(repeats: int = 5) -> dict:
    """The bench's three pipelines side by side and the lidar episode's own parts (see the module docstring)."""
    import discretizer
    from discretizer.belief import DirtBelief
    from discretizer.localisation.localiser import MonteCarloLocaliser
    from discretizer.localisation.odometry import FusedOdometry
    from robotsim.driver import SimDriver

    cases = [("oracle", "none"), ("oracle", "realistic"), ("lidar", "realistic")]
    envs, best, per_tick, run = _bench_episodes(cases, repeats)
    parts = {"filter updates": (MonteCarloLocaliser, "update"), "scans": (SimDriver, "scan"),
             "fused odometry": (FusedOdometry, "update"), "dirt belief sweeps": (DirtBelief, "sweep")}
    spent = dict.fromkeys(parts, 0.0)
    calls = dict.fromkeys(parts, 0)
    originals = {name: getattr(cls, attr) for name, (cls, attr) in parts.items()}

    def timed(name, fn):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[name] += time.perf_counter() - t0
                calls[name] += 1
        return wrapper

    for name, (cls, attr) in parts.items():
        setattr(cls, attr, timed(name, originals[name]))
    try:
        env = envs["lidar", "realistic"]
        t0 = time.perf_counter()
        run(env, 0)
        total = time.perf_counter() - t0
    finally:
        for name, (cls, attr) in parts.items():
            setattr(cls, attr, originals[name])
    lidar = best["lidar", "realistic"]
    share = {name: spent[name] / total for name in parts}
    us = {key: t * 1e6 for key, t in per_tick.items()}
    ticks = {key: _ticks(e) for key, e in envs.items()}  # the last episodes': seed repeats - 1, and the parts' run
    noiseless, noisy = ("oracle", "none"), ("oracle", "realistic")
    return {"code": discretizer.__file__,
            "cpu_s": {f"{s}/{n}": round(t, 4) for (s, n), t in best.items()},
            "ticks_last_episode": {f"{s}/{n}": t for (s, n), t in ticks.items()},
            "us_per_tick": {f"{s}/{n}": round(t, 2) for (s, n), t in us.items()},
            # The realistic oracle's time beyond the noiseless one, in two parts: its extra ticks at the noiseless
            # cost per tick (noise lengthens turns and drives), and its extra cost per tick over all its ticks.
            "noise_cost_s": {"extra_ticks": round(us[noiseless] * (ticks[noisy] - ticks[noiseless]) * 1e-6, 4),
                             "per_tick": round((us[noisy] - us[noiseless]) * ticks[noisy] * 1e-6, 4)},
            "lidar_vs_oracle": best["oracle", "none"] / lidar, "budget_s": best["oracle", "none"] / 0.55,
            "lidar_filter_updates": envs["lidar", "realistic"].est.loc.updates,
            "lidar_parts_cpu_s": {name: round(share[name] * lidar, 4) for name in parts},
            "lidar_parts_calls": calls,
            "lidar_parts_us_per_call": {name: round(share[name] * lidar / max(1, calls[name]) * 1e6, 2)
                                        for name in parts},
            "lidar_rest_over_oracle_realistic_s": round(lidar * (1 - sum(share.values())) - best["oracle", "realistic"],
                                                        4)}


NOISE_SOURCES = {"gyro": ("gyro_sigma", "gyro_bias_sigma", "gyro_bias_walk"), "odometry alpha": ("odom_alpha",),
                 "wheel speed and slip": ("wheel_speed_sigma", "slip_sigma"),
                 "dirt sensor": ("dirt_miss", "dirt_false_alarm"), "bump misses": ("bump_miss",),
                 "range noise": ("range_sigma", "range_dropout"),
                 "systematic (wheel radii, base, carpet)": ("wheel_scale_left", "wheel_scale_right",
                                                            "wheel_base_error", "carpet_drift")}


def noise_parts(repeats: int = 5) -> dict:
    """CPU per tick of the bench's oracle episode (true pose: the noise moves the robot, not the estimate) without
    noise, under the realistic preset, and under it with each source in turn set to zero (their episodes differ:
    only the per-tick figures compare), best of ``repeats`` taken in turn."""
    from dataclasses import fields, replace

    from robotsim.noise import NOISE_PRESETS, NoiseConfig

    real = NOISE_PRESETS["realistic"]
    zero = {f.name: f.default for f in fields(NoiseConfig)}
    variants = {"none": NOISE_PRESETS["none"], "realistic": real}
    for name, keys in NOISE_SOURCES.items():
        variants["realistic without " + name] = replace(real, **{k: zero[k] for k in keys})
    envs, best, per_tick, _ = _bench_episodes([("oracle", nz) for nz in variants.values()], repeats)
    names = {("oracle", nz): name for name, nz in variants.items()}
    us = {names[key]: t * 1e6 for key, t in per_tick.items()}
    return {"us_per_tick": {name: round(t, 2) for name, t in us.items()},
            "ticks_last_episode": {names[key]: _ticks(e) for key, e in envs.items()},
            "source_us_per_tick": {name: round(us["realistic"] - us["realistic without " + name], 2)
                                   for name in NOISE_SOURCES}}


def _profile_shares(fn, groups) -> dict:
    profile = cProfile.Profile()
    profile.enable()
    fn()
    profile.disable()
    shares = dict.fromkeys(groups, 0.0)
    shares["other"] = 0.0
    total = 0.0
    for (path, line, name), (_, _, tottime, _, _) in pstats.Stats(profile).stats.items():
        key = f"{path}:{line}({name})"
        total += tottime
        group = next((g for g, patterns in groups.items() if any(p in key for p in patterns)), "other")
        shares[group] += tottime
    return {g: round(v / total, 3) for g, v in sorted(shares.items(), key=lambda kv: -kv[1])}


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "noise-parts":
        print(json.dumps(noise_parts(int(sys.argv[2]) if len(sys.argv) > 2 else 5), indent=1))
    elif len(sys.argv) > 1 and sys.argv[1] == "lidar-parts":
        print(json.dumps(lidar_parts(int(sys.argv[2]) if len(sys.argv) > 2 else 5), indent=1))
    elif len(sys.argv) > 1 and sys.argv[1] == "bridge":
        print(json.dumps(bridge(sys.argv[2], sys.argv[3], int(sys.argv[4]) if len(sys.argv) > 4 else 3), indent=1))
    else:
        print(json.dumps(main(float(sys.argv[1]) if len(sys.argv) > 1 else 120.0), indent=1))
