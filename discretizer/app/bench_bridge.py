"""Speed of the bridge: motion primitives per second of this process's CPU time, one core, no rendering.

The oracle robot (true pose and dirt) and the honest lidar robot (Monte
Carlo localisation, its own dirt belief) run the same random primitives in
the same room in the same run, so their ratio means something on a machine
whose speed varies from day to day. The episodes are timed by
``time.process_time`` (the whole pipeline is single-threaded), so other
processes sharing the machine do not take their time slices out of one
pipeline and not the other.
"""

from __future__ import annotations

import math

import numpy as np

from basekit.assets import map_path
from basekit.timing import best_rate, round_robin

BENCH_ROOM = str(map_path("furnished.yaml"))
REPEATS = 7
"""Episodes per pipeline, best kept: with 3 the lidar/oracle ratio moved 0.46-0.54 between runs of an hour on
the shared container; with 7 it moved 0.507-0.517."""


def _episodes(pipelines, room: str, steps: int, repeats: int) -> tuple[dict, dict]:
    """Best CPU time of ``repeats`` episodes of ``steps`` random primitives per (sensing, noise) pipeline, the
    repeats taken in turn across the pipelines, so that a burst of load elsewhere lands on all of them alike."""
    from discretizer.env_physics import PhysicsCoverageEnv

    actions = np.random.default_rng(0).integers(4, size=steps)
    envs = {}
    for sensing, noise in pipelines:
        env = envs[sensing, noise] = PhysicsCoverageEnv(room, sensing=sensing, noise=noise, max_steps=steps)
        env.reset(seed=99)
        env.step(0)  # warm-up: numba kernels compile or load from their cache
    def case(env):
        def prepare(i):
            env.reset(seed=i)

            def run():
                for a in actions:
                    env.step(int(a))
            return run
        return prepare

    times = round_robin({key: case(env) for key, env in envs.items()}, repeats)
    return {key: min(times[key]) for key in envs}, envs


def primitive_figures(room: str = BENCH_ROOM, steps: int = 200, repeats: int = REPEATS) -> dict:
    """Best of ``repeats`` physics episodes of ``steps`` random primitives: the oracle and the lidar vacuum,
    each without noise and under the realistic preset (simulating the noise costs time of its own, so the
    pipelines are compared at equal noise too); the localiser's weighting kernel against its reference."""
    cpu, envs = _episodes([(s, n) for s in ("oracle", "lidar") for n in ("none", "realistic")], room, steps, repeats)
    lidar_env = envs["lidar", "realistic"]
    return {"primitives_per_s": steps / cpu["oracle", "none"], "primitive_episode_cpu_s": cpu["oracle", "none"],
            "primitive_episode_steps": steps, "primitive_sim_s": envs["oracle", "none"].driver.time,
            "primitives_per_s_oracle_realistic": steps / cpu["oracle", "realistic"],
            "primitives_per_s_lidar_noiseless": steps / cpu["lidar", "none"],
            "primitives_per_s_lidar": steps / cpu["lidar", "realistic"],
            "lidar_vs_oracle": cpu["oracle", "none"] / cpu["lidar", "realistic"],
            "lidar_vs_oracle_same_noise": {"none": cpu["oracle", "none"] / cpu["lidar", "none"],
                                           "realistic": cpu["oracle", "realistic"] / cpu["lidar", "realistic"]},
            "lidar_localiser_updates_per_primitive": lidar_env.est.updates / steps,
            # Noise lengthens turns and drives, and the honest robot's rests wait for a scan: simulated time.
            "primitive_sim_s_by_pipeline": {f"{s}/{n}": e.driver.time for (s, n), e in envs.items()},
            "lidar_setup": "primitives_per_s_lidar: lidar preset, realistic noise, MCL, own dirt belief; "
                           "primitives_per_s: the oracle (true pose and dirt), noise off",
            **bench_weighting(), **bench_localiser()}


def bench_weighting(n_particles: int = 500, n_beams: int = 60, min_time: float = 1.0, seed: int = 0) -> dict:
    """Time the localiser's weighting kernel against its plain-Python reference in this run.

    The case is tracking in the furnished room: a 360-beam scan ray-cast on
    the map from a pose, ``n_beams`` of it used, particles a 5 cm / 3 degree
    cloud around the pose. Returns ``localiser_updates_per_s`` (weighings of
    ``n_particles`` x ``n_beams`` per second), the reference's rate and the ratio.
    """
    from discretizer.localisation.field import LikelihoodField
    from discretizer.localisation.reference import log_likelihood_reference
    from discretizer.localisation.sensor_model import log_likelihood
    from robotsim.raycast import RayCaster
    from robotsim.room import load_room

    room = load_room(BENCH_ROOM)
    field = LikelihoodField.from_room(room)
    pose = (2.0, 0.8, 0.3)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)[:: max(1, 360 // n_beams)][:n_beams]
    ranges = RayCaster(room).cast(pose[0], pose[1], pose[2], angles, 6.0)
    rng = np.random.default_rng(seed)
    particles = np.column_stack((rng.normal(pose[0], 0.05, n_particles), rng.normal(pose[1], 0.05, n_particles),
                                 rng.normal(pose[2], math.radians(3.0), n_particles)))
    args = (0.95, 0.05, 0.05, 6.0)
    out = np.empty(n_particles)
    log_likelihood(particles, angles, ranges, field, *args, out=out)  # compile / load the cache
    kernel = best_rate(lambda: log_likelihood(particles, angles, ranges, field, *args, out=out), 1, min_time)
    as_lists = (particles.tolist(), angles.tolist(), ranges.tolist(), field.distance.tolist())
    reference = best_rate(lambda: log_likelihood_reference(*as_lists, field.resolution, field.max_distance, *args),
                          1, min_time)
    return {"localiser_updates_per_s": kernel, "localiser_reference_updates_per_s": reference,
            "localiser_speedup": kernel / reference, "localiser_particles": n_particles, "localiser_beams": n_beams}


def _converged_track(room, steps: int, seed: int):
    """A robot driving laps of a rectangle in ``room`` in 5 cm steps: (scans, fused-like odometry), the scans
    ray-cast on the map with the realistic preset's range noise and dropouts, the odometry drifting a little."""
    from robotsim.interface import Scan
    from robotsim.noise import sample_odometry
    from robotsim.raycast import RayCaster

    caster = RayCaster(room)
    rng = np.random.default_rng(seed)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    corners = [(1.0, 0.7), (3.0, 0.7), (3.0, 1.15), (1.0, 1.15)]
    true, odom = (corners[0][0], corners[0][1], 0.0), (0.0, 0.0, 0.0)
    scans, odoms = [], []
    leg = 0
    while len(scans) < steps:
        tx, ty = corners[(leg + 1) % 4]
        heading = math.atan2(ty - true[1], tx - true[0])
        turn = (heading - true[2] + math.pi) % (2 * math.pi) - math.pi
        true = (true[0], true[1], true[2] + turn)
        odom = sample_odometry(odom, (turn, 0.0, 0.0), (0.01, 0.005, 0.01, 0.005), rng)
        while math.hypot(tx - true[0], ty - true[1]) > 1e-9 and len(scans) < steps:
            d = min(0.05, math.hypot(tx - true[0], ty - true[1]))
            true = (true[0] + d * math.cos(true[2]), true[1] + d * math.sin(true[2]), true[2])
            odom = sample_odometry(odom, (0.0, d, 0.0), (0.01, 0.005, 0.01, 0.005), rng)
            r = caster.cast(true[0], true[1], true[2], angles, 6.0) + rng.normal(0.0, 0.02, 360)
            r[(r < 0.15) | (r > 6.0) | (rng.random(360) < 0.05)] = np.inf
            scans.append(Scan("lidar", 0.0, angles, r, 0.15, 6.0))
            odoms.append(odom)
        leg += 1
    return (corners[0][0], corners[0][1], 0.0), scans, odoms


KLD_BENCH_ERR = 0.05
"""KLD sampling's bound in the converged-localiser bench (nav2's pf_err)."""


def bench_localiser(repeats: int = 5, warm: int = 40, timed: int = 120, seed: int = 0) -> dict:
    """Sensor updates per second of the whole localiser (motion model, sensor model, resampling, estimate, the
    gate and the carry) while it tracks a converged robot in the furnished room, with KLD sampling
    (``MCLConfig(kld_err=KLD_BENCH_ERR)``: AMCL's adaptive count) and with ``LEGACY_CONFIG`` (the default: a
    fixed 300 particles, the one-kernel likelihood field) in the same run: the best of ``repeats`` passes over
    the same ``timed`` scans, after ``warm`` updates to converge, taken in turn."""
    from basekit.assets import map_path
    from discretizer.localisation import LikelihoodField, MCLConfig, MonteCarloLocaliser
    from discretizer.localisation.config import LEGACY_CONFIG
    from robotsim.config import SimConfig
    from robotsim.hardware import robot_preset
    from robotsim.room import load_room

    room = load_room(map_path("furnished.yaml"))
    field = LikelihoodField.from_room(room)
    spec = robot_preset("lidar", SimConfig())
    start, scans, odoms = _converged_track(room, warm + timed, seed)
    configs = {"now": MCLConfig(kld_err=KLD_BENCH_ERR), "legacy": LEGACY_CONFIG}
    particles = {}

    def case(name, cfg):
        def prepare(_):
            loc = MonteCarloLocaliser(field, spec, cfg, seed, initial_pose=start, initial_sigma=(0.01, 0.01, 0.02))
            loc.begin((0.0, 0.0, 0.0))
            for s, o in zip(scans[:warm], odoms[:warm]):
                loc.update(s, o)

            def run():
                for s, o in zip(scans[warm:], odoms[warm:]):
                    loc.update(s, o)
                particles[name] = len(loc.particles)
            return run
        return prepare

    times = round_robin({name: case(name, cfg) for name, cfg in configs.items()}, repeats)
    best = {name: min(t) for name, t in times.items()}
    return {"localiser_converged_updates_per_s": timed / best["now"],
            "localiser_converged_updates_per_s_legacy": timed / best["legacy"],
            "localiser_converged_vs_legacy": best["legacy"] / best["now"],
            "localiser_converged_particles": particles["now"],
            "localiser_converged_particles_legacy": particles["legacy"]}
