"""The honest robot: a transfer that runs on the driver interface alone, its localiser, belief and log."""

import json
import math

import numpy as np
import pytest

from discretizer.app.cli import main
from discretizer.app.transfer import transfer
from discretizer.belief import DirtBelief
from discretizer.env_physics import PhysicsCoverageEnv, sim_robot
from discretizer.transfer_config import TransferConfig
from robotsim import RobotConfig, load_room
from robotsim.dirt import DirtConfig, DirtField
from robotsim.interface import RobotDriver
from tests.support import map_path, refused

ROOM30 = map_path("room30_a")
FURNISHED = map_path("furnished")
FIXED = {"alpha": 1.0, "gamma": 0.1, "lam": 1.0}
PROTOCOL = {"spec", "time", "command", "wait", "odometry", "yaw_rate", "bumpers", "scan", "dirt"}
OPTIONAL = {"radio"}  # a fleet's driver may offer one (robotsim.interface.Radio); a lone robot's has none


class ProtocolOnly:
    """A driver that offers exactly the RobotDriver protocol: reaching for anything else fails the test (asking
    for an optional member finds it absent, as on a driver that has none)."""

    def __init__(self, driver):
        object.__setattr__(self, "_driver", driver)

    def __getattr__(self, name):
        if name in OPTIONAL:
            raise AttributeError(name)
        if name not in PROTOCOL:
            raise AssertionError(f"the control path reached for {name!r}, which no robot driver provides")
        return getattr(object.__getattribute__(self, "_driver"), name)


def _rollout(factory, steps=14, sensing="lidar", noise="mild", seed=3):
    env = PhysicsCoverageEnv(ROOM30, noise=noise, sensing=sensing, max_steps=steps, robot_factory=factory)
    obs, info = env.reset(seed=seed)
    trace = [obs]
    for t in range(steps):
        obs, reward, _, _, info = env.step((t * 7 + t // 3) % 4)
        trace.append((obs, reward, info["primitive"].reason, info["position"]))
    return trace, info


def test_the_honest_pipeline_runs_on_the_interface_alone_and_truth_changes_nothing():
    assert isinstance(sim_robot(load_room(ROOM30), "lidar", "none", 0, load_room(ROOM30).default_start(0.17))[0],
                      RobotDriver)

    def with_truth(room, hardware, noise, seed, start):
        driver, truth = sim_robot(room, hardware, noise, seed, start)
        return ProtocolOnly(driver), truth

    def without_truth(room, hardware, noise, seed, start):
        driver, _ = sim_robot(room, hardware, noise, seed, start)
        return ProtocolOnly(driver), None

    a, info_a = _rollout(with_truth)
    b, info_b = _rollout(without_truth)
    assert a == b
    assert "true_position" in info_a and "true_position" not in info_b and "cell_coverage" not in info_b
    with pytest.raises(ValueError, match="oracle"):
        PhysicsCoverageEnv(ROOM30, sensing="oracle", robot_factory=without_truth).reset(seed=0)


def test_the_environment_holds_truth_only_through_its_score():
    from discretizer.scoring import TruthScore
    from robotsim.truth import GroundTruth

    env = PhysicsCoverageEnv(ROOM30, noise="mild", sensing="lidar", max_steps=3)
    env.reset(seed=1)
    env.step(1)
    assert isinstance(env.score, TruthScore) and isinstance(env.score.truth, GroundTruth)
    assert env.truth is env.score.truth
    assert not [k for k, v in vars(env).items() if isinstance(v, GroundTruth)]  # no other reference of its own
    assert env.coverage_record() is not None

    def without_truth(room, hardware, noise, seed, start):
        return sim_robot(room, hardware, noise, seed, start)[0], None

    env = PhysicsCoverageEnv(ROOM30, noise="mild", sensing="lidar", max_steps=3, robot_factory=without_truth)
    env.reset(seed=1)
    _, _, _, _, info = env.step(1)
    assert env.score is None and env.truth is None and env.coverage_record() is None
    assert "held_cells" not in info and "floor_coverage" not in info


def test_lidar_vacuum_without_noise_replays_the_grid():
    r = transfer(TransferConfig(map=ROOM30, **FIXED, episodes=5, steps=40, seed=1, sensing="lidar", controllers=()))
    assert r["physics"]["cell_coverage"] == r["grid"]["cell_coverage"]
    assert r["primitive_success_rate"] == 1.0
    assert r["localisation_error_mean_m"] < 0.01 and r["localisation_error_p95_m"] < 0.02
    assert r["belief_accuracy"] >= 0.98
    assert r["steps_in_wrong_cell"] == 0
    assert r["returns_to_grid"] == 0  # a robot that stays on the grid never needs to come back to it


def test_same_seed_same_honest_transfer():
    config = TransferConfig(map=FURNISHED, **FIXED, episodes=3, steps=15, seed=2, noise="realistic", sensing="lidar",
                            controllers=())
    a, b = transfer(config), transfer(config)
    for key in ("states", "actions", "physics", "localisation_error_mean_m", "belief_accuracy", "recoveries"):
        assert a[key] == b[key], key


def test_kidnapped_robot_finds_itself_again():
    back = []
    for seed in range(3):
        r = transfer(TransferConfig(map=FURNISHED, **FIXED, episodes=3, steps=30, seed=seed, noise="realistic",
                                    sensing="lidar", controllers=(), kidnap_at=8))
        k = r["kidnap"]
        assert math.dist(k["from"][:2], k["to"][:2]) >= 1.0
        assert r["recoveries"] >= 1  # the localiser noticed, and injected particles
        assert k["recovered_after_primitives"] is not None, seed
        back.append(k["recovered_after_primitives"])
    assert sum(b <= 10 for b in back) >= 2, back  # the aim: within 10 primitives in 9 of 10 trials


def test_dirt_belief_is_the_dirt_field_swept_along_the_estimate_and_the_sensor_corrects_it():
    room = load_room(ROOM30)
    obstacles = room.obstructed_cells(RobotConfig().radius)
    belief = DirtBelief(room, obstacles, brush_radius=0.15, confirm=3, dirt_returns=True)
    truth = DirtField(room.free_mask(20), room.cell_size / 20, room.n_cells, DirtConfig())
    truth.reset(np.random.default_rng(0))
    path = [(0.6, 1.8), (1.0, 1.8), (1.4, 1.8), (1.8, 1.8)]  # along row 5, all floor
    belief.reset(path[0])
    truth.stamp(*path[0], *path[0], 0.15, first=True)
    for p0, p1 in zip(path, path[1:]):
        belief.sweep(p1)
        truth.stamp(*p0, *p1, 0.15)
    np.testing.assert_allclose(belief.cell_dirt(), truth.cell_dirt())
    # Standing on clean floor, the sensor reports dirt: twice is noise, three times running is evidence.
    row, col = room.cell_of(1.8, 1.8)
    before = belief.cell_dirt()[row, col]
    belief.sweep((1.8, 1.8), sensed_dirt=0.004)
    belief.sweep((1.8, 1.8), sensed_dirt=0.004)
    assert belief.corrections == 0 and belief.cell_dirt()[row, col] == before
    belief.sweep((1.8, 1.8), sensed_dirt=0.004)
    assert belief.corrections == 1 and belief.cell_dirt()[row, col] > before
    # In a static room the same evidence is only counted: the sweep itself puts the cell right.
    static = DirtBelief(room, obstacles, brush_radius=0.15, confirm=3)
    static.reset((1.8, 1.8))
    for _ in range(3):
        static.sweep((1.8, 1.8), sensed_dirt=0.004)
    assert static.surprises == 1 and static.corrections == 0


def test_record_then_replay_gives_the_same_percepts_and_actions(tmp_path):
    from discretizer.app.replay import replay_agent, replay_localiser

    log = tmp_path / "run.npz"
    r = transfer(TransferConfig(map=ROOM30, **FIXED, episodes=3, steps=12, seed=4, noise="mild", sensing="lidar",
                                controllers=(), record=str(log)))
    replayed = replay_agent(str(log))
    assert replayed["states"] == r["states"] and replayed["actions"] == r["actions"]
    track = replay_localiser(str(log))
    assert track.shape[1] == 4 and np.all(np.isfinite(track))


def test_cli_transfer_lidar_kidnap_record_and_replay(tmp_path, capsys):
    out, log = tmp_path / "run", tmp_path / "log.npz"
    assert main(["transfer", "--map", ROOM30, "--alpha", "1", "--gamma", "0.1", "--lam", "1", "--episodes", "3",
                 "--steps", "10", "--sensing", "lidar", "--noise", "mild", "--controllers", "none",
                 "--record", str(log), "--out", str(out)]) == 0
    r = json.loads((out / "result.json").read_text())
    assert r["sensing"] == "lidar" and r["estimator"] == "mcl" and "localisation_error_p95_m" in r
    assert main(["replay", "--log", str(log), "--out", str(tmp_path / "replay")]) == 0
    assert "strictly" in capsys.readouterr().out
    assert main(["replay", "--log", str(log), "--localiser-only", "--out", str(tmp_path / "loc")]) == 0
    assert (tmp_path / "loc" / "track.csv").read_text().startswith("t,x,y,theta\n")


def _bad(capsys, args, expected, out):
    refused(main, args, capsys, expected, out=out)


@pytest.mark.parametrize("extra, expected", [
    (["--sensing", "sonar"], "--sensing"),
    (["--sensing", "lidar", "--kidnap-at", "10"], "--kidnap-at"),
    (["--sensing", "oracle", "--kidnap-at", "3"], "--kidnap-at"),  # the oracle reads the true pose
    (["--estimator", "gps"], "--estimator"),
    (["--record", "x.json"], "--record"),
])
def test_bad_sensing_flags(tmp_path, capsys, extra, expected):
    out = tmp_path / "out"
    _bad(capsys, ["transfer", "--map", ROOM30, "--alpha", "1", "--gamma", "0.1", "--lam", "1", "--steps", "10",
                  *extra, "--out", str(out)], expected, out)


def test_bad_logs_are_refused_in_one_line(tmp_path, capsys):
    log = tmp_path / "log.npz"
    assert main(["transfer", "--map", ROOM30, "--alpha", "1", "--gamma", "0.1", "--lam", "1", "--episodes", "2",
                 "--steps", "4", "--sensing", "lidar", "--controllers", "none", "--record", str(log),
                 "--out", str(tmp_path / "run")]) == 0
    data = log.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: len(data) // 2])
    out = tmp_path / "out"
    _bad(capsys, ["replay", "--log", str(cut), "--out", str(out)], str(cut), out)
    with np.load(log, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(bytes(arrays["meta"]).decode() if arrays["meta"].dtype == np.uint8 else str(arrays["meta"]))
    meta["version"] = 2
    arrays["meta"] = (np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8) if arrays["meta"].dtype == np.uint8
                      else np.array(json.dumps(meta)))
    v2 = tmp_path / "v2.npz"
    np.savez(v2, **arrays)
    _bad(capsys, ["replay", "--log", str(v2), "--out", str(out)], "version", out)


def test_bench_reports_the_lidar_pipeline_beside_the_oracle(monkeypatch):
    import discretizer.app.bench_bridge as bench
    from discretizer.app.bench_bridge import primitive_figures

    real = bench.bench_weighting
    monkeypatch.setattr(bench, "bench_weighting", lambda: real(min_time=0.05))
    f = primitive_figures(steps=3, repeats=1)
    for key in ("primitives_per_s", "primitives_per_s_lidar", "localiser_updates_per_s", "localiser_speedup"):
        assert f[key] > 0, key
    assert set(f["lidar_vs_oracle_same_noise"]) == {"none", "realistic"}
