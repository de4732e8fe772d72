"""What defines a simulated episode apart from its room and seed: :class:`SimConfig`, its limits, and the
reader that builds a (nested) config dataclass from plain YAML/JSON data."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from basekit.errors import InputError
from basekit.mapfile import number
from robotsim.dirt import DirtConfig
from robotsim.interface import MAX_TICK_S
from robotsim.noise import NoiseConfig
from robotsim.robot import RobotConfig

MAX_DT = MAX_TICK_S
"""Longest tick a config may ask for (s): the drive and odometry update once per tick."""
MAX_PHYSICS_HZ = 20_000
"""Most physics steps per simulated second (substeps / dt): 170x the default 120 Hz (docs/LIMITS.md)."""
MAX_PHYSICS_STEP_S = 1 / 30
"""Longest physics step (dt / substeps, s): the default is 1/120 s. A robot at 0.35 m/s sank 9 mm into the
furniture at 1/30 s and 0.30 m at 1 s (docs/LIMITS.md)."""
MAX_STEP_TRAVEL_M = 0.006
"""Farthest the robot may drive in one physics step (max_wheel_speed * dt / substeps, m): contacts are
resolved once per step, so this is about how deep it can sink into an obstacle (4.3 mm measured at
5.8 mm a step) and it must stay near the 5 mm bumper travel."""
MAX_MOVER_STEP_M = 0.05
"""Farthest a moving obstacle may go in one tick (its speed * dt, m): the mover waits for the robot tick by
tick, so a longer step could jump across the robot's 34 cm body."""


@dataclass(frozen=True)
class SimConfig:
    """Everything that defines a simulated episode except the room and the seed."""

    dt: float = 1 / 60
    """Tick length in seconds: wheel commands, odometry and the drive joints update per tick."""
    substeps: int = 2
    """pymunk steps per tick (physics runs at substeps / dt Hz)."""
    control_hz: float = 20.0
    """Rate at which controllers act and the brush is stamped; must divide 1/dt."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    """The robot's physical parameters."""
    dirt: DirtConfig = field(default_factory=DirtConfig)
    """Dirt layout and dynamics."""
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    """Sensor and actuator noise (all off by default)."""

    @property
    def control_every(self) -> int:
        return int(round(1.0 / (self.dt * self.control_hz)))

    def validate(self, source: str = "config") -> None:
        """Raise InputError naming ``source`` and the dotted field for any bad value."""
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and 0 < self.dt <= MAX_DT):
            raise InputError(f"must be in (0, {MAX_DT:g}] s", source, "dt")
        if not isinstance(self.substeps, int) or isinstance(self.substeps, bool) or self.substeps < 1:
            raise InputError("must be a positive integer", source, "substeps")
        if self.substeps / self.dt > MAX_PHYSICS_HZ:
            raise InputError(f"substeps / dt is {self.substeps / self.dt:g} physics steps per second, more than the "
                            f"{MAX_PHYSICS_HZ} limit", source, "substeps")
        if self.dt / self.substeps > MAX_PHYSICS_STEP_S * (1 + 1e-9):
            fewest = math.ceil(self.dt / MAX_PHYSICS_STEP_S - 1e-9)
            raise InputError(f"dt / substeps is a {1000 * self.dt / self.substeps:g} ms physics step, longer than the "
                             f"{1000 * MAX_PHYSICS_STEP_S:.3g} ms limit (docs/LIMITS.md): give substeps >= {fewest}",
                             source, "substeps")
        if not (isinstance(self.control_hz, (int, float)) and math.isfinite(self.control_hz) and self.control_hz > 0):
            raise InputError("must be > 0", source, "control_hz")
        ce = 1.0 / (self.dt * self.control_hz)
        if abs(ce - round(ce)) > 1e-6 or round(ce) < 1:
            raise InputError(f"1/dt ({1 / self.dt:g} Hz) must be a multiple of control_hz ({self.control_hz:g})",
                            source, "control_hz")
        for name in ("robot", "dirt", "noise"):
            try:
                getattr(self, name).validate()
            except InputError as exc:
                raise InputError(exc.message, source, f"{name}.{exc.field}") from None
        travel = self.robot.max_wheel_speed * self.dt / self.substeps
        if travel > MAX_STEP_TRAVEL_M * (1 + 1e-9):
            fewest = math.ceil(self.robot.max_wheel_speed * self.dt / MAX_STEP_TRAVEL_M - 1e-9)
            raise InputError(f"robot.max_wheel_speed * dt / substeps is {1000 * travel:.3g} mm per physics step, more "
                             f"than the {1000 * MAX_STEP_TRAVEL_M:g} mm limit (docs/LIMITS.md): give substeps >= "
                             f"{fewest}", source, "substeps")

    def check_movers(self, room) -> None:
        """Every mover of ``room`` goes at most :data:`MAX_MOVER_STEP_M` per tick of this config."""
        for mover in room.movers:
            step = mover.top_speed * self.dt
            if step > MAX_MOVER_STEP_M * (1 + 1e-9):
                raise InputError(f"its top speed {mover.top_speed:g} m/s is {100 * step:.3g} cm per tick of "
                                 f"{self.dt:g} s (the config's dt), more than the {100 * MAX_MOVER_STEP_M:g} cm limit "
                                 "(docs/LIMITS.md): slow it or shorten dt", None, mover.where or room.source)

    @classmethod
    def from_dict(cls, data: dict, source: str = "config") -> "SimConfig":
        """Build from a mapping shaped like :meth:`to_dict` (missing fields keep their defaults)."""
        cfg = dataclass_from_dict(cls, data, source)
        cfg.validate(source)
        return cfg

    @classmethod
    def from_yaml(cls, path: str) -> "SimConfig":
        """Load a YAML file holding a (partial) config mapping, or a result.json (its ``config`` is used)."""
        from basekit.mapfile import read_yaml_mapping

        data = read_yaml_mapping(path)
        if isinstance(data.get("config"), dict) and "metrics" in data:
            data = data["config"]
        return cls.from_dict(data, path)

    def to_dict(self) -> dict:
        return asdict(self)


def dataclass_from_dict(cls, data, source: str, prefix: str = ""):
    """A (nested) config dataclass from plain YAML/JSON data, refusing unknown or mistyped fields."""
    import typing
    from dataclasses import fields, is_dataclass

    if not isinstance(data, dict):
        raise InputError(f"must be a mapping, got {type(data).__name__}", source, prefix.rstrip(".") or None)
    from basekit.userfiles import check_known_keys

    hints = typing.get_type_hints(cls)
    check_known_keys(data, [f.name for f in fields(cls)], source, prefix.rstrip(".") or None, error=InputError)
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            continue
        value, hint, fld = data[f.name], hints[f.name], f"{prefix}{f.name}"
        if is_dataclass(hint):
            kwargs[f.name] = dataclass_from_dict(hint, value, source, fld + ".")
            continue
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            kwargs[f.name] = None
            continue
        base = typing.get_origin(hint) or hint
        if base is tuple or tuple in (typing.get_origin(a) for a in args):
            if not isinstance(value, (list, tuple)) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
            ):
                raise InputError(f"must be a list of numbers, got {value!r}", source, fld)
            kwargs[f.name] = tuple(number(v, source, f"{fld}[{i}]") for i, v in enumerate(value))
        elif hint is int:
            if not isinstance(value, int) or isinstance(value, bool):
                raise InputError(f"must be an integer, got {value!r}", source, fld)
            kwargs[f.name] = value
        elif hint is str:
            if not isinstance(value, str):
                raise InputError(f"must be a string, got {value!r}", source, fld)
            kwargs[f.name] = value
        else:  # float or float | None
            kwargs[f.name] = number(value, source, fld)
    return cls(**kwargs)
