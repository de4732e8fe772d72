"""A simulated radio between the robots of one room: :class:`robotsim.interface.Radio` on the room's clock.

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
    """The shared medium of ``n_robots`` radios; ``clock()`` is the room's time (s)."""

    def __init__(self, spec: RadioSpec, n_robots: int, seed, clock):
        self.spec = spec.validate()
        self.clock = clock
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self._rng = np.random.default_rng(ss)
        self._queues = [deque() for _ in range(int(n_robots))]
        self.sent = 0
        """Messages handed to the channel (each counts once, whatever the number of recipients)."""
        self.lost = 0
        """(message, recipient) pairs dropped."""

    def endpoint(self, robot: int) -> RadioEndpoint:
        """Robot ``robot``'s radio."""
        if not 0 <= robot < len(self._queues):
            raise ValueError(f"robot {robot} is not one of the channel's {len(self._queues)}")
        return RadioEndpoint(self, robot)

    def _send(self, robot: int, message: TeammateMessage) -> None:
        due = self.clock() + self.spec.latency_s
        self.sent += 1
        for j, queue in enumerate(self._queues):
            if j == robot:
                continue
            if self.spec.loss > 0.0 and self._rng.random() < self.spec.loss:
                self.lost += 1
                continue
            queue.append((due, message))

    def _receive(self, robot: int) -> list[TeammateMessage]:
        now = self.clock() + 1e-9
        queue = self._queues[robot]
        out = []
        while queue and queue[0][0] <= now:
            out.append(queue.popleft()[1])
        return out


class RadioEndpoint:
    """One robot's radio on a :class:`RadioChannel` (implements :class:`robotsim.interface.Radio`)."""

    def __init__(self, channel: RadioChannel, robot: int):
        self._channel = channel
        self.robot = robot
        self.spec = channel.spec

    def send(self, message: TeammateMessage) -> None:
        """Broadcast ``message`` to every other robot of the channel."""
        self._channel._send(self.robot, message)

    def receive(self) -> list[TeammateMessage]:
        """The messages that have reached this robot since the previous call, oldest first."""
        return self._channel._receive(self.robot)
