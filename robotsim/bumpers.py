"""A simulated robot's bumper switches: :class:`BumperSwitches`, the chassis's contacts as switches report them
(a latch between reads, missed bumps) and the bumps counted (:data:`DEBOUNCE_S`)."""

from __future__ import annotations

import numpy as np

from robotsim.config import SimConfig

_NO_CONTACT = (False, False)

DEBOUNCE_S = 0.1
"""Contacts that flicker (a bumper sliding along a wall, two robots rubbing) are one event: a new one counts
only after this long without contact."""


def debounce_ticks(dt: float) -> int:
    """:data:`DEBOUNCE_S` in whole ticks of ``dt`` (at least one)."""
    return max(1, int(round(DEBOUNCE_S / dt)))


class BumperSwitches:
    """The left and right bumper switches of one robot.

    The chassis (a :class:`robotsim.robot.RobotBody`) marks its bumper's contacts during the physics
    (``contact_left``, ``contact_right``); :meth:`sense` reads and clears them after each tick. A switch
    misses a new contact with probability ``NoiseConfig.bump_miss`` and then stays silent while that contact
    lasts, as a stuck switch would; what it reports is latched until :meth:`take`. :attr:`bump_count` counts
    contact onsets (either side, debounced), before any missed bump. Lifecycle: :meth:`reset_stream` per
    episode, then :meth:`reset` with the chassis.
    """

    def __init__(self, config: SimConfig):
        self._miss = config.noise.bump_miss
        self._debounce = debounce_ticks(config.dt)

    def reset_stream(self, rng: np.random.Generator) -> None:
        """The episode's stream of missed bumps."""
        self._rng = rng

    def reset(self, chassis) -> None:
        """On ``chassis``, nothing pressed, no bump counted."""
        self._chassis = chassis
        self.bump_count = 0
        """Contact onsets (debounced; ground truth)."""
        self._latch = [False, False]
        self._true_contact = _NO_CONTACT
        self._true_prev_any = False
        self._last_contact_tick = -(10**9)
        self._masked = [False, False]
        self._prev_sides = _NO_CONTACT

    def sense(self, tick: int) -> None:
        """After tick ``tick``'s physics: the chassis's contacts of the tick, through the switches."""
        chassis = self._chassis
        left, right = chassis.contact_left, chassis.contact_right
        if left or right:
            chassis.contact_left = chassis.contact_right = False  # the next tick's physics marks them afresh
            self._press(left, right, tick)
        else:
            self._true_prev_any = False
            self._true_contact = self._prev_sides = _NO_CONTACT
            masked = self._masked
            masked[0] = masked[1] = False

    def _press(self, left: bool, right: bool, tick: int) -> None:
        # Contacts that flicker while the robot slides along a wall are one
        # bump: a new one counts only after DEBOUNCE_S without contact.
        if not self._true_prev_any and tick - self._last_contact_tick > self._debounce:
            self.bump_count += 1
        self._last_contact_tick = tick
        self._true_prev_any = True
        self._true_contact = (left, right)
        p = self._miss
        prev = self._prev_sides
        masked = self._masked
        for i, c in enumerate((left, right)):
            if not c:
                masked[i] = False
            elif p > 0 and not prev[i] and self._rng.random() < p:
                # A missed bump stays missed while that contact lasts, as a stuck switch would.
                masked[i] = True
            if c and not masked[i]:
                self._latch[i] = True
        self._prev_sides = (left, right)

    def take(self) -> tuple[bool, bool]:
        """(left, right) pressed at any time since the previous call (as reported); clears the latch."""
        latch = self._latch
        out = (latch[0], latch[1])
        latch[0] = latch[1] = False
        return out

    def reported(self) -> tuple[bool, bool]:
        """(left, right) switches during the last tick, as reported (missed bumps applied)."""
        left, right = self._true_contact
        return (left and not self._masked[0], right and not self._masked[1])

    def contact(self) -> tuple[bool, bool]:
        """(left, right) contact during the last tick, before any missed bump."""
        return self._true_contact
