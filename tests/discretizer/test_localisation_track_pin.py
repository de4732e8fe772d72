"""The honest robot's localisation track, pinned bit for bit.

PINNED REGRESSION VALUES, measured on commit 33e11eb (before the localiser
became the ``discretizer.localisation`` package) by running these very calls
there on the project's 2-core container. Each case drives the physics
environment with a fixed random action sequence and records, after every
primitive, the estimate (x, y, theta), the true pose's distance from it, the
filter's updates and recoveries; the whole track is hashed (the float64 bytes),
and a few of its numbers are kept readable. If a hash moves, a change altered
what the localiser, the fused odometry, the gate or the pose carry compute.

The cases cover the filter's paths: tracking with bumps (furnished), a person
and a cat in the scans with recoveries (furnished_living), a kidnap and its
recovery (furnished), and the IR fan's updates without an echo (empty room).
"""

import hashlib

import numpy as np
import pytest

from discretizer.app import transfer
from discretizer.env_physics import PhysicsCoverageEnv
from tests.support import map_path

CASES = {
    "furnished-lidar": dict(room=map_path("furnished"), sensing="lidar", steps=40, kidnap=None),
    "living-lidar": dict(room=map_path("furnished_living"), sensing="lidar", steps=40, kidnap=None),
    "furnished-kidnap": dict(room=map_path("furnished"), sensing="lidar", steps=40, kidnap=15),
    "empty-ir": dict(room=map_path("empty_room"), sensing="ir", steps=30, kidnap=None),
}


def localisation_track(room, sensing, steps, kidnap, seed=3, noise="realistic", live_obstacles=False):
    """(n, 6) float64: estimate x, y, theta, localisation error, updates, recoveries after each primitive."""
    env = PhysicsCoverageEnv(room, noise=noise, sensing=sensing, max_steps=steps, live_obstacles=live_obstacles)
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).integers(4, size=steps)
    rows = []
    for t, a in enumerate(actions):
        if t == kidnap:
            transfer.kidnap(env, np.random.default_rng(seed))
        _, _, _, _, info = env.step(int(a))
        rows.append((*env.est.pose(), info["localisation_error_m"], info["localiser_updates"], info["recoveries"]))
    return np.array(rows, dtype=np.float64)


PINNED = {
    "furnished-lidar": {"sha256": "478f71d4b11a5098a016a899d4fd1c5cd7f581c653cab49d5ed237101cdf4059",
        "final": [2.182738677984596, 0.19602507519295667, 0.023790147255231542, 0.016574060521685793, 314.0, 0.0],
        "mean_error_m": 0.006774942530608822},
    "living-lidar": {"sha256": "9152e17f80d58410d0cbf414e7a4d15905c8355a333b8883c26962ca21158860",
        "final": [2.186444999007466, 0.20112248430175653, -0.009072482233649648, 0.008121755321539807, 286.0, 50.0],
        "mean_error_m": 0.009578315043603161},
    "furnished-kidnap": {"sha256": "ea6e27b553f0b5cb642c36f43d9cd307cb083a12233d62d5232657cc16d0e610",
        "final": [1.7662600252435066, 0.1982818337128763, -0.0017142334195159314, 0.011189331267717083, 303.0, 3.0],
        "mean_error_m": 0.006541105690645366},
    "empty-ir": {"sha256": "da7056703a389be6e42d935a60c0a5572a6c01200995e2a3a086db2d330f6325",
        "final": [3.0029440157456673, 1.0127811322660005, -1.602675409259156, 0.29295920342057497, 47.0, 0.0],
        "mean_error_m": 0.13136935406763342},
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_localisation_track_is_bit_identical(name):
    track = localisation_track(**CASES[name])
    digest = hashlib.sha256(np.ascontiguousarray(track).tobytes()).hexdigest()
    got = {"sha256": digest, "final": [float(v) for v in track[-1]],
           "mean_error_m": float(track[:, 3].mean())}
    assert got == PINNED[name]


def test_acting_on_seen_obstacles_leaves_a_static_room_track_bit_identical():
    # A room as mapped holds nothing the map lacks, kidnapped or not: the obstacle belief stays empty.
    track = localisation_track(**CASES["furnished-kidnap"], live_obstacles=True)
    assert hashlib.sha256(np.ascontiguousarray(track).tobytes()).hexdigest() == PINNED["furnished-kidnap"]["sha256"]
