"""The controllers the bridge can run beside the agent (``--controllers``) or as a robot (``--robots``): one registry.

They are robotsim's classic controllers (``robotsim.controllers.CONTROLLERS``)
and the bridge's own, which may read the known map (a real robot has it), so
they live above robotsim. Adding one of the bridge's is one line in
:data:`BRIDGE_CONTROLLERS`; adding a classic one is one entry in robotsim's
registry. Either way every command line, the transfer and the fleet accept
the name. A controller has ``reset(rng)`` and ``act(obs)`` and is driven
through ``robotsim.loop.DriverLoop`` on the robot's driver.

Importing this module is light; robotsim's registry is read when a name is asked for.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from basekit.errors import InputError
from discretizer.pace import DEFAULT_PACE

AGENT = "agent"  # the robot kind that runs the grid agent (``--robots agent,bounce``), not a controller

BRIDGE_CONTROLLERS: dict[str, str] = {
    "planner": "discretizer.planner:planner_controller",  # coverage planned on the known map (docs/COVERAGE.md)
}
"""The bridge's own controllers: name -> ``"module:function"``, the function making one from a ControllerSetting.

A controller with ``localises = True`` (the ``planner``) is not a ``reset``/``act`` controller on a bare driver:
it localises as the agent does and runs on its own :class:`discretizer.env_physics.PhysicsCoverageEnv`
(``run(room, seconds, seed, noise, start)`` for a lone robot; in a room of several, the fleet gives it its env)."""


@dataclass(frozen=True)
class ControllerSetting:
    """What a controller is made from: the robot's body and the room's known map, never the ground truth."""

    robot: object
    """The robot's ``robotsim.RobotConfig`` (radius, fan of range angles...)."""
    room: object
    """The known map (a ``robotsim.Room``)."""
    obstacles: object
    """(n, n) bool: the cells of the room's grid version the robot cannot sit in."""
    hardware: str = "lidar"
    """The robot preset the controller drives: "lidar" or "ir"."""
    sensing: str | None = None
    """How a controller that localises senses (``discretizer.sensing``; None: ``hardware``)."""
    estimator: str = "mcl"
    """How a controller that localises does it (``discretizer.localisation.ESTIMATORS``)."""
    mcl_config: object = None
    """The localiser's ``discretizer.localisation.MCLConfig`` for a controller that localises on MCL (None: its
    defaults, as the agent's)."""
    pace: str = DEFAULT_PACE
    """How hard a controller that follows a path drives the motors (the ``planner``: a name in
    ``discretizer.pace.PACES``)."""


def classic_names() -> tuple[str, ...]:
    """robotsim's classic controllers: the ones run beside the agent unless ``--controllers`` says otherwise."""
    from robotsim.controllers import CONTROLLERS

    return tuple(CONTROLLERS)


def controller_names() -> tuple[str, ...]:
    """Every controller the bridge can run, classic ones first."""
    classic = classic_names()
    clash = sorted(set(classic) & set(BRIDGE_CONTROLLERS))
    if clash:
        raise ValueError(f"controller names registered twice (robotsim and the bridge): {', '.join(clash)}")
    return (*classic, *BRIDGE_CONTROLLERS)


def make_bridge_controller(name: str, setting: ControllerSetting):
    """The controller ``name`` made for ``setting``."""
    if name in BRIDGE_CONTROLLERS:
        module, function = BRIDGE_CONTROLLERS[name].split(":")
        return getattr(importlib.import_module(module), function)(setting)
    if name not in controller_names():
        raise InputError(f"unknown controller {name!r} (choose from {', '.join(controller_names())})",
                         field="controller")
    from robotsim.controllers import make_controller

    return make_controller(name, setting.robot)
