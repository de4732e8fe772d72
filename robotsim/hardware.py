"""Robot presets: the hardware a simulated vacuum has, as :class:`robotsim.interface.HardwareSpec` values.

The body (radius, wheel base, speed and acceleration limits, brush) and the
tick come from :class:`robotsim.robot.RobotConfig` and
:class:`robotsim.sim.SimConfig`, which own them; a preset adds only its
sensors. Ranges are measured from the body centre (the scan's origin, as a
``base_link`` laser frame), so a sensor mounted on the rim whose data sheet
gives its reach from its window has the body radius added.

- ``lidar``: a 360-degree laser distance sensor on a turret at the centre,
  360 beams, 5 Hz, 0.15-6 m (the class of LDS-01 / RPLIDAR A1 in robot
  vacuums: about 2-3 cm accuracy at a few metres).
- ``ir``: no lidar; a forward IR fan (7 beams over +/-60 degrees, 2-80 cm
  beyond the rim, 20 Hz) and a right-side wall sensor (one beam at -90
  degrees, 1-25 cm beyond the rim, 20 Hz), as on a Roomba.

Both have the bumper, wheel encoders, a gyro and the dirt sensor.

The robot robotsim's own runs drive (:func:`fan_robot`, through ``robotsim.driver.fan_driver``) has the
bumper, the encoders, the dirt sensor and the forward fan of range rays its config gives
(``RobotConfig.fan_angles_deg`` up to ``fan_range_max``, read at the control rate), and no gyro.
"""

from __future__ import annotations

import math

from basekit.errors import InputError
from robotsim.interface import HardwareSpec, RangeSensorSpec
from robotsim.config import SimConfig


def _lidar(r: float) -> tuple[RangeSensorSpec, ...]:
    return (RangeSensorSpec("lidar", tuple(math.radians(d) for d in range(360)), 0.15, 6.0, 5.0, sigma=0.02),)


def _ir(r: float) -> tuple[RangeSensorSpec, ...]:
    fan = tuple(math.radians(d) for d in (-60, -40, -20, 0, 20, 40, 60))
    return (RangeSensorSpec("ir_fan", fan, r + 0.02, r + 0.80, 20.0, sigma=0.01),
            RangeSensorSpec("wall", (math.radians(-90.0),), r + 0.01, r + 0.25, 20.0, sigma=0.005))


_RANGERS = {"lidar": _lidar, "ir": _ir}


def robot_preset(name: str, config: SimConfig | None = None) -> HardwareSpec:
    """The :class:`HardwareSpec` of preset ``name`` for the robot and tick of ``config`` (default SimConfig())."""
    if name not in _RANGERS:
        raise InputError(f"unknown robot preset {name!r} (choose from {', '.join(_RANGERS)})", field="robot")
    cfg = config if config is not None else SimConfig()
    rc = cfg.robot
    spec = HardwareSpec(
        name=name,
        radius=rc.radius,
        wheel_base=rc.wheel_base,
        max_wheel_speed=rc.max_wheel_speed,
        max_wheel_accel=rc.max_wheel_accel,
        brush_radius=rc.brush_radius,
        dt=cfg.dt,
        control_hz=cfg.control_hz,
        bumper_arc=math.radians(rc.bumper_arc_deg),
        rangers=_RANGERS[name](rc.radius),
    )
    try:
        spec.validate()
    except ValueError as exc:  # a config whose tick or body the preset's sensors do not fit
        raise InputError(str(exc), field="robot") from None
    return spec


FAN = "fan"
"""The name of :func:`fan_robot`'s range sensor."""


def fan_robot(config: SimConfig | None = None) -> HardwareSpec:
    """The :class:`HardwareSpec` of the robot the classic controllers were made for, as ``config``'s robot and
    tick give it (default SimConfig()): bumpers, encoders, the dirt sensor and the forward fan :data:`FAN`
    (``RobotConfig.fan_angles_deg``, 0 to ``fan_range_max``, at the control rate, ``NoiseConfig.range_sigma``);
    no gyro."""
    cfg = config if config is not None else SimConfig()
    rc = cfg.robot
    fan = RangeSensorSpec(FAN, tuple(math.radians(a) for a in rc.fan_angles_deg), 0.0, rc.fan_range_max,
                          cfg.control_hz, sigma=min(cfg.noise.range_sigma, rc.fan_range_max))
    return HardwareSpec(name=FAN, radius=rc.radius, wheel_base=rc.wheel_base, max_wheel_speed=rc.max_wheel_speed,
                        max_wheel_accel=rc.max_wheel_accel, brush_radius=rc.brush_radius, dt=cfg.dt,
                        control_hz=cfg.control_hz, bumper_arc=math.radians(rc.bumper_arc_deg), rangers=(fan,),
                        has_gyro=False)


ROBOT_PRESETS: dict[str, HardwareSpec] = {name: robot_preset(name) for name in _RANGERS}
"""The presets for the default :class:`SimConfig` (call :func:`robot_preset` for another robot or tick)."""
