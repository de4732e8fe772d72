"""A simulated robot's yaw-rate gyro: :class:`Gyro`, the true turn over a tick plus the error model of
:class:`robotsim.sensors.GyroError`, read per tick or as a mean over the ticks since the last read."""

from __future__ import annotations

import numpy as np

from robotsim.config import SimConfig
from robotsim.pmfast import body_get_angle
from robotsim.sensors import GyroError


class Gyro:
    """The gyro on one robot's chassis: its reading over the last tick (:meth:`yaw_rate`) and, while
    :attr:`integrating`, the mean since the previous :meth:`take_mean` (what a driver reports).

    The true rate of a tick is the chassis's heading after it minus the drive's heading before it
    (``DifferentialDrive.heading_before``), over ``dt``. Lifecycle: :meth:`reset_stream` per episode, then
    :meth:`reset` with the chassis and its drive.
    """

    def __init__(self, config: SimConfig):
        self._noise = config.noise
        self._dt = config.dt

    def reset_stream(self, seed: np.random.SeedSequence) -> None:
        """The SeedSequence the episode's gyro error is drawn from."""
        self._seed = seed

    def reset(self, chassis, drive) -> None:
        """On ``chassis`` (a :class:`robotsim.robot.RobotBody`), its turn read from ``drive`` (a
        :class:`robotsim.drive.DifferentialDrive`): no reading summed, not integrating."""
        self._chassis, self._drive = chassis, drive
        self._cp_body = chassis.body._body  # its chipmunk body (pmfast)
        self._error = GyroError(self._noise, self._dt, self._seed)
        self._sum, self._n = 0.0, 0
        self.integrating = False
        """Sum every tick's reading for :meth:`take_mean` (a driver sets it)."""

    def integrate(self, tick: int) -> None:
        """After tick ``tick``'s physics: add its reading to the sum."""
        # The same reading yaw_rate() gives for this tick.
        error = self._error
        rate = (body_get_angle(self._cp_body) - self._drive.heading_before) / self._dt
        self._sum += rate + error.error(tick) if error.on else rate
        self._n += 1

    def yaw_rate(self, tick: int) -> float:
        """True yaw rate over tick ``tick`` (the last one) plus its noise and drifting bias (rad/s)."""
        if tick == 0:
            true = 0.0
        else:
            true = (self._chassis.body.angle - self._drive.heading_before) / self._dt
        return true + self._error.error(tick) if self._error.on else true

    def take_mean(self, tick: int) -> float:
        """The mean reading since the previous call (the last tick's, :meth:`yaw_rate`, when none has passed)."""
        if self._n == 0:
            return self.yaw_rate(tick)
        rate = self._sum / self._n
        self._sum, self._n = 0.0, 0
        return rate

    def bias(self, tick: int) -> float:
        """The bias during tick ``tick`` (rad/s): simulator truth, for tests and scoring."""
        return self._error.bias(tick)
