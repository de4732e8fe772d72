"""A simulated radio between the robots of one room: :class:`robotsim.interface.Radio`, each robot's on its clock.

A message sent at time t reaches each other robot at t + ``latency_s``, or,
with probability ``loss`` drawn for each recipient apart, never. Delivery is
in order of sending; the draws come from the channel's own stream, so the
same seed gives the same losses whatever the robots send.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from robotsim.interface import RadioSpec, TeammateMessage


class RadioChannel:
    """The shared medium of ``n_robots`` radios. Each endpoint sends and receives on a clock (s): its own
    (``endpoint(robot, clock)``, its robot's time, as a real robot's radio stamps with the robot's clock), else
    the channel's ``clock``."""

    def __init__(self, spec: RadioSpec, n_robots: int, seed, clock=None):
        self.spec = spec.validate()
        self.clock = clock
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self._rng = np.random.default_rng(ss)
        self._queues = [deque() for _ in range(int(n_robots))]
        self.sent = 0
        """Messages handed to the channel (each counts once, whatever the number of recipients)."""
        self.lost = 0
        """(message, recipient) pairs dropped."""

    def endpoint(self, robot: int, clock=None) -> RadioEndpoint:
        """Robot ``robot``'s radio, on ``clock()`` (default: the channel's)."""
        if not 0 <= robot < len(self._queues):
            raise ValueError(f"robot {robot} is not one of the channel's {len(self._queues)}")
        clock = self.clock if clock is None else clock
        if clock is None:
            raise ValueError(f"robot {robot}'s radio needs a clock: the channel has none")
        return RadioEndpoint(self, robot, clock)

    def send(self, robot: int, message: TeammateMessage, now: float) -> None:
        """Robot ``robot``'s broadcast of ``message`` at its time ``now``: due at every other robot ``latency_s``
        later, unless lost."""
        due = now + self.spec.latency_s
        self.sent += 1
        for j, queue in enumerate(self._queues):
            if j == robot:
                continue
            if self.spec.loss > 0.0 and self._rng.random() < self.spec.loss:
                self.lost += 1
                continue
            queue.append((due, message))

    def receive(self, robot: int, now: float) -> list[TeammateMessage]:
        """The messages due at robot ``robot`` by its time ``now``, oldest first."""
        now = now + 1e-9
        queue = self._queues[robot]
        out = []
        while queue and queue[0][0] <= now:
            out.append(queue.popleft()[1])
        return out


class RadioEndpoint:
    """One robot's radio on a :class:`RadioChannel` (implements :class:`robotsim.interface.Radio`)."""

    def __init__(self, channel: RadioChannel, robot: int, clock):
        self._channel = channel
        self._clock = clock
        self.robot = robot
        self.spec = channel.spec

    def send(self, message: TeammateMessage) -> None:
        """Broadcast ``message`` to every other robot of the channel."""
        self._channel.send(self.robot, message, self._clock())

    def receive(self) -> list[TeammateMessage]:
        """The messages that have reached this robot since the previous call, oldest first."""
        return self._channel.receive(self.robot, self._clock())
