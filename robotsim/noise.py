"""Seeded sensor and actuator noise, off by default, with named presets.

Every source draws from its own ``numpy.random.Generator`` spawned from the
simulation's ``SeedSequence``, so switching one source on does not change
the random numbers another sees, and the same seed gives the same run.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from basekit.errors import InputError

SYSTEMATIC_FIELDS = ("wheel_scale_left", "wheel_scale_right", "wheel_base_error", "carpet_drift")
"""The signed NoiseConfig fields: systematic odometry errors in the sense of UMBmark (Borenstein & Feng)."""


MAX_NOISE = 10.0
"""Largest size of any noise number (a relative error, a sigma in m or rad/s, an odometry alpha, a period in s):
far past the realistic preset's, and small enough that no draw overflows."""


@dataclass(frozen=True)
class NoiseConfig:
    """Noise parameters; all zero (the default) means a noiseless, exactly repeatable robot."""

    wheel_speed_sigma: float = 0.0
    """Relative std of each wheel's achieved speed vs. command, redrawn every control period."""
    slip_sigma: float = 0.0
    """Scale of wheel slip: ground speed = wheel speed * (1 - |N(0, slip_sigma)|); encoders do not see it."""
    odom_alpha: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """alpha1..alpha4 of the odometry motion model (Thrun et al., Probabilistic Robotics, 5.4)."""
    odom_period_s: float = 0.2
    """Odometry increments the alpha model perturbs are taken over this period (alphas depend on it)."""
    range_sigma: float = 0.0
    """Std of additive Gaussian range noise in metres."""
    range_dropout: float = 0.0
    """Probability that a ray returns no echo (reads its maximum range)."""
    bump_miss: float = 0.0
    """Probability that a bumper switch does not report a new contact (until that contact ends)."""
    wheel_scale_left: float = 0.0
    """Systematic: the left wheel's true radius is nominal * (1 + this); the encoders assume nominal."""
    wheel_scale_right: float = 0.0
    """Systematic: the right wheel's true radius is nominal * (1 + this) (negative: the encoders over-read)."""
    wheel_base_error: float = 0.0
    """Systematic: the effective wheel base is nominal * (1 + this); odometry uses the nominal base."""
    carpet_drift: float = 0.0
    """Systematic: heading drift in rad per metre travelled (counter-clockwise positive), unseen by encoders."""
    gyro_sigma: float = 0.0
    """White noise on each gyro reading (rad/s, per tick)."""
    gyro_bias_sigma: float = 0.0
    """Std of the gyro's bias at start (rad/s)."""
    gyro_bias_walk: float = 0.0
    """Random walk of the gyro's bias (rad/s per sqrt(s))."""
    dirt_miss: float = 0.0
    """Probability that the dirt sensor reads 0 for a control period in which the brush picked up dirt."""
    dirt_false_alarm: float = 0.0
    """Probability that it reads a small amount (up to one raster pixel) for a period with no dirt."""

    @property
    def enabled(self) -> bool:
        return any(v != 0 for name, v in asdict(self).items() if name not in ("odom_alpha", "odom_period_s")) or any(
            a != 0 for a in self.odom_alpha)

    @property
    def systematic(self) -> bool:
        """True when any systematic odometry error (wheel radii, wheel base, carpet drift) is on."""
        return any(getattr(self, n) != 0 for n in SYSTEMATIC_FIELDS)

    def validate(self, source: str = "noise") -> None:
        for name, v in asdict(self).items():
            vals = v if isinstance(v, (tuple, list)) else (v,)
            for x in vals:
                if isinstance(x, bool) or not (isinstance(x, (int, float)) and math.isfinite(x)):
                    raise InputError(f"must be a finite number, got {v!r}", source, name)
                if abs(x) > MAX_NOISE:
                    raise InputError(f"must be at most {MAX_NOISE:g} in size (docs/LIMITS.md), got {v!r}", source, name)
                if name in SYSTEMATIC_FIELDS:
                    if name != "carpet_drift" and x <= -1:
                        raise InputError(f"is a relative error, must be > -1, got {v!r}", source, name)
                elif x < 0:
                    raise InputError(f"must be >= 0, got {v!r}", source, name)
        for name in ("range_dropout", "bump_miss", "dirt_miss", "dirt_false_alarm"):
            if getattr(self, name) > 1:
                raise InputError("is a probability, must be <= 1", source, name)
        if len(self.odom_alpha) != 4:
            raise InputError(f"needs 4 values (alpha1..alpha4), got {len(self.odom_alpha)}", source, "odom_alpha")
        if self.odom_period_s <= 0:
            raise InputError("must be > 0", source, "odom_period_s")


NOISE_PRESETS: dict[str, NoiseConfig] = {
    "none": NoiseConfig(),
    # A well-kept robot on hard floor.
    "mild": NoiseConfig(
        wheel_speed_sigma=0.02,
        slip_sigma=0.01,
        odom_alpha=(0.005, 0.002, 0.005, 0.002),
        range_sigma=0.005,
        range_dropout=0.01,
        bump_miss=0.02,
        # UMBmark's uncalibrated robots: wheel diameters 0.2 % apart, the base 0.5 % off
        # (about the uncalibrated LabMate of Borenstein & Feng, scaled to this square).
        wheel_scale_left=0.001,
        wheel_scale_right=-0.001,
        wheel_base_error=0.005,
        # A consumer MEMS gyro, bias calibrated at standstill.
        gyro_sigma=0.005,
        gyro_bias_sigma=math.radians(0.1),
        gyro_bias_walk=math.radians(0.005),
        dirt_miss=0.05,
        dirt_false_alarm=0.01,
    ),
    # Carpet, worn wheels, cheap IR rangers.
    "realistic": NoiseConfig(
        wheel_speed_sigma=0.05,
        slip_sigma=0.03,
        odom_alpha=(0.02, 0.01, 0.02, 0.01),
        range_sigma=0.02,
        range_dropout=0.05,
        bump_miss=0.05,
        # Carpet: a Create 2's encoders over-read distance by 8-12 %; unequal sinkage,
        # a wider effective base and a heading drift along the pile.
        wheel_scale_left=-0.085,
        wheel_scale_right=-0.095,
        wheel_base_error=0.02,
        carpet_drift=0.015,
        gyro_sigma=0.01,
        gyro_bias_sigma=math.radians(0.5),
        gyro_bias_walk=math.radians(0.01),
        dirt_miss=0.15,
        dirt_false_alarm=0.05,
    ),
}


def noise_preset(name: str, **overrides) -> NoiseConfig:
    """A named preset (none, mild, realistic), optionally with fields replaced."""
    if name not in NOISE_PRESETS:
        raise InputError(f"unknown noise preset {name!r} (choose from {', '.join(NOISE_PRESETS)})", field="noise")
    return replace(NOISE_PRESETS[name], **overrides) if overrides else NOISE_PRESETS[name]


class BlockDraws:
    """One generator's standard normals (``kind="normal"``) or uniforms (``"uniform"``), drawn in blocks and
    handed out a few at a time as Python floats.

    A numpy ``Generator`` keeps no state between calls but its bit generator's (each normal and each
    uniform takes its own 64-bit words), so ``take(k)`` returns exactly the numbers ``rng.standard_normal(k)``
    or ``rng.random(k)`` would have returned at that point: the stream is unchanged, the cost of one numpy
    call per control period is not. The generator must have no other consumer.
    """

    BLOCK = 1024

    def __init__(self, rng: np.random.Generator, kind: str):
        if kind not in ("normal", "uniform"):
            raise ValueError(f"kind must be 'normal' or 'uniform', got {kind!r}")
        self._draw = rng.standard_normal if kind == "normal" else rng.random
        self._buf: list[float] = []
        self._i = 0

    def take(self, k: int) -> list[float]:
        """The next ``k`` numbers of the stream."""
        i = self._i
        if i + k > len(self._buf):
            self._buf = self._buf[i:] + self._draw(max(self.BLOCK, k)).tolist()
            i = 0
        self._i = i + k
        return self._buf[i:i + k]


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Angle (or an array of them) mapped to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def odometry_increment(p0: tuple[float, float, float], p1: tuple[float, float, float]):
    """(rot1, trans, rot2) taking pose p0 to p1, with reverse driving kept as negative trans.

    Without the reverse case, backing up 5 cm would read as "turn 180 degrees,
    drive, turn 180 degrees" and the alpha1 term would explode.
    """
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    trans = math.hypot(dx, dy)
    dtheta = wrap_angle(p1[2] - p0[2])
    if trans < 1e-9:
        return 0.0, 0.0, dtheta
    rot1 = wrap_angle(math.atan2(dy, dx) - p0[2])
    if abs(rot1) > math.pi / 2:
        rot1 = wrap_angle(rot1 - math.pi)
        trans = -trans
    return rot1, trans, wrap_angle(dtheta - rot1)


def sample_odometry(
    pose: tuple[float, float, float],
    inc: tuple[float, float, float],
    alpha: tuple[float, float, float, float],
    rng: np.random.Generator,
) -> tuple[float, float, float]:
    """Apply one measured increment to ``pose`` with the alpha1..alpha4 noise model (variances)."""
    # Python floats: the pose is carried in plain float arithmetic
    return perturb_odometry(pose, inc, alpha, rng.standard_normal(3).tolist())


def perturb_odometry(
    pose: tuple[float, float, float],
    inc: tuple[float, float, float],
    alpha: tuple[float, float, float, float],
    e,
) -> tuple[float, float, float]:
    """:func:`sample_odometry` with its three standard normals ``e`` given (for a caller that draws them in
    blocks, :class:`BlockDraws`)."""
    rot1, trans, rot2 = inc
    a1, a2, a3, a4 = alpha
    r1 = rot1 - e[0] * math.sqrt(a1 * rot1 * rot1 + a2 * trans * trans)
    tr = trans - e[1] * math.sqrt(a3 * trans * trans + a4 * (rot1 * rot1 + rot2 * rot2))
    r2 = rot2 - e[2] * math.sqrt(a1 * rot2 * rot2 + a2 * trans * trans)
    x, y, th = pose
    return (x + tr * math.cos(th + r1), y + tr * math.sin(th + r1), th + r1 + r2)


def compose_increment(pose: tuple[float, float, float], inc: tuple[float, float, float]):
    """Apply an increment without noise."""
    rot1, trans, rot2 = inc
    x, y, th = pose
    return (x + trans * math.cos(th + rot1), y + trans * math.sin(th + rot1), th + rot1 + rot2)


def compose_pose(a: tuple, b: tuple) -> tuple:
    """Pose composition a (+) b, with b expressed in a's frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])


def relative_pose(a: tuple, b: tuple) -> tuple:
    """b expressed in a's frame (the inverse of :func:`compose_pose`; theta not wrapped)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return (c * dx + s * dy, -s * dx + c * dy, b[2] - a[2])


class PoseFrame:
    """A pose with its heading's cosine and sine kept: :func:`relative_pose` and :func:`compose_pose` against
    it, to the last bit, for the per-tick paths that use one frame for many ticks (odometry frames, the
    localiser's correction) and would otherwise take the same cos and sin every tick."""

    __slots__ = ("x", "y", "theta", "c", "s")

    def __init__(self, pose):
        self.x, self.y, self.theta = pose[0], pose[1], pose[2]
        self.c, self.s = math.cos(self.theta), math.sin(self.theta)

    def relative(self, x: float, y: float, theta: float) -> tuple[float, float, float]:
        """relative_pose(self, (x, y, theta))."""
        c, s = self.c, self.s
        dx, dy = x - self.x, y - self.y
        return (c * dx + s * dy, -s * dx + c * dy, theta - self.theta)

    def compose(self, x: float, y: float, theta: float) -> tuple[float, float, float]:
        """compose_pose(self, (x, y, theta))."""
        c, s = self.c, self.s
        return (self.x + c * x - s * y, self.y + s * x + c * y, self.theta + theta)

    def carry(self, into: "PoseFrame", x: float, y: float, theta: float) -> tuple[float, float, float]:
        """``into.compose(*self.relative(x, y, theta))`` in one call: a pose of this frame's world moved on
        to ``into``'s, with the same arithmetic (an odometry frame carried to its correction every tick)."""
        c, s = self.c, self.s
        dx, dy = x - self.x, y - self.y
        rx, ry, rth = c * dx + s * dy, -s * dx + c * dy, theta - self.theta
        c, s = into.c, into.s
        return (into.x + c * rx - s * ry, into.y + s * rx + c * ry, into.theta + rth)
