"""A physically simulated robot vacuum (pymunk): rooms, a differential-drive
robot with bumpers and range sensors, a dirt raster, seeded noise, classic
coverage controllers, metrics and off-screen H.264 video.

The public entry points are re-exported here lazily so that ``import robotsim``
stays cheap (numba and OpenCV load only when used).
"""

from __future__ import annotations

from basekit.interrupt import stop_early

stop_early("robotsim")  # a signal while the command line imports is one line, not a traceback

import importlib  # noqa: E402

from basekit.version import __version__  # noqa: E402,F401 (the package metadata is its one source)

_EXPORTS = {
    "InputError": "basekit.errors",
    "Room": "robotsim.room",
    "Pose": "robotsim.room",
    "load_room": "robotsim.room",
    "RobotConfig": "robotsim.robot",
    "DirtConfig": "robotsim.dirt",
    "NoiseConfig": "robotsim.noise",
    "noise_preset": "robotsim.noise",
    "SimConfig": "robotsim.config",
    "Simulation": "robotsim.sim",
    "World": "robotsim.world",
    "Robot": "robotsim.body",
    "make_fleet": "robotsim.fleet",
    "fleet_metrics": "robotsim.fleet",
    "Observation": "robotsim.loop",
    "Ranges": "robotsim.rays",
    "RobotDriver": "robotsim.interface",
    "HardwareSpec": "robotsim.interface",
    "RangeSensorSpec": "robotsim.interface",
    "Odometry": "robotsim.interface",
    "Scan": "robotsim.interface",
    "SimDriver": "robotsim.driver",
    "make_sim_driver": "robotsim.driver",
    "GroundTruth": "robotsim.truth",
    "robot_preset": "robotsim.hardware",
    "ROBOT_PRESETS": "robotsim.hardware",
    "RayCaster": "robotsim.raycast",
    "drive_straight": "robotsim.motion",
    "turn_in_place": "robotsim.motion",
    "VideoWriter": "robotsim.video",
    "make_controller": "robotsim.controllers",
    "CONTROLLERS": "robotsim.controllers",
    "run_episode": "robotsim.episode",
    "EpisodeResult": "robotsim.metrics",
    "Renderer": "robotsim.render",
    "RenderConfig": "robotsim.render",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'robotsim' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
