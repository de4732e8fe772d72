"""Teammates over the radio: what one robot believes of the others, and which of its beams end on them.

Every robot of a fleet broadcasts its pose estimate, its spread and its body
radius (:class:`robotsim.interface.TeammateMessage`) ``rate_hz`` times a
second over its driver's radio. Each keeps the newest message of every
teammate and, before each filter update, masks the beams whose endpoints,
placed through its own estimate, fall within a teammate's believed body:
its radius, plus ``margin``, plus two of its position standard deviations,
plus the distance it may have driven since the message was stamped (its top
speed times the message's age). Those beams say where a teammate is, not
where the map is, so the sensor model leaves them out for every particle. A
robot with no radio (alone in its room) has no teammates and nothing is masked.
"""

from __future__ import annotations

import math

import numpy as np

from robotsim.interface import TeammateMessage

DEFAULT_MARGIN_M = 0.05
"""Added to a teammate's believed body: its outline as a range sensor sees it, plus the sensor's noise."""


class Teammates:
    """The newest word from each teammate on ``radio`` (a :class:`robotsim.interface.Radio`) of robot ``me``.

    ``speed`` (m/s) bounds how far a teammate can have moved since its message.
    """

    def __init__(self, radio, me: int, speed: float, margin: float = DEFAULT_MARGIN_M):
        if not (math.isfinite(speed) and speed >= 0 and math.isfinite(margin) and margin >= 0):
            raise ValueError("speed and margin must be finite and >= 0")
        self.radio = radio
        self.me = int(me)
        self.speed = float(speed)
        self.margin = float(margin)
        self.latest: dict[int, TeammateMessage] = {}
        """The newest message of each teammate, by sender."""
        self.masked = 0
        """Beams masked so far."""

    def hear(self) -> None:
        """Take the messages that have arrived; keep each teammate's newest."""
        for m in self.radio.receive():
            if m.sender == self.me:
                continue
            old = self.latest.get(m.sender)
            if old is None or m.stamp >= old.stamp:
                self.latest[m.sender] = m

    def tell(self, message: TeammateMessage) -> None:
        """Broadcast this robot's own message."""
        self.radio.send(message)

    def bodies(self, now: float) -> np.ndarray:
        """(k, 3): each teammate's believed centre (x, y) and the radius within which its body may be now."""
        out = [(m.x, m.y, m.radius + self.margin + 2.0 * m.sigma_xy + self.speed * max(0.0, now - m.stamp))
               for m in self.latest.values()]
        return np.asarray(out, dtype=np.float64).reshape(-1, 3)

    def mask(self, pose, angles: np.ndarray, ranges: np.ndarray, now: float) -> np.ndarray | None:
        """True for the beams (body-frame ``angles``, ``ranges``) whose endpoint through ``pose`` lies on a
        teammate's believed body; None when no teammate is known (nothing to mask)."""
        if not self.latest:
            return None
        x, y, th = pose
        ex = x + ranges * np.cos(th + angles)
        ey = y + ranges * np.sin(th + angles)
        hit = np.zeros(len(ranges), dtype=bool)
        for cx, cy, reach in self.bodies(now):
            hit |= (ex - cx) ** 2 + (ey - cy) ** 2 < reach * reach
        self.masked += int(hit.sum())
        return hit

    def heading_for(self) -> set[tuple[int, int]]:
        """The grid cells teammates said they are driving to."""
        return {tuple(m.heading_for) for m in self.latest.values() if m.heading_for is not None}
