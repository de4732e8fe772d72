"""How hard the planner's path follower drives the motors: :class:`Pace`, the paces by name (:data:`PACES`) and the
default (:data:`DEFAULT_PACE`).

Light to import (no simulator, no numpy): the command lines' ``--pace`` reads its choices and default here
(``discretizer.transfer_config``, ``discretizer.app.cli_study``); the follower itself is
``discretizer.planner.FollowPath``.
"""

from __future__ import annotations

from dataclasses import dataclass

from basekit.errors import InputError


@dataclass(frozen=True)
class Pace:
    """How hard the follower drives the motors."""

    wheel_limit: float
    """Of the top wheel speed, the most it commands a wheel, steering included (a wheel told more would scale the
    pair, and so the speed, down)."""
    spin_brake: float
    """Of the motors' angular deceleration a turn on the spot plans to brake with (the control loop lags)."""
    spin_gain: float | None
    """A turn on the spot's last degrees: rad/s per rad of heading error (None: the primitives' heading gain,
    ``PrimitiveConfig.k_heading``)."""
    pivot_max_m: float
    """Two corners turning the path back the way it came at most this far apart are driven as one half circle
    (``discretizer.planner.pivoted``; 0: never)."""
    clear_wheel_limit: float | None = None
    """The wheels' limit while driving along the path once nothing the map lacks has been in sight for a while (every
    scan on the map and no point seen off it for ``discretizer.planner.CLEAR_S``); None: wheel_limit always. Turns on
    the spot keep wheel_limit: turning faster loses the localiser (docs/COVERAGE.md)."""


CAUTIOUS = Pace(wheel_limit=0.9, spin_brake=0.6, spin_gain=None, pivot_max_m=0.0, clear_wheel_limit=1.0)
"""The default: a tenth of the wheels' speed kept in reserve, as the grid's primitives keep it for their drives
(``PrimitiveConfig.speed_fraction``), unless nothing the map lacks has been in sight for a while (a person, the cat, a
chair moved: what the reserve is for), then the wheels up to their top speed along the path; turns on the spot at 0.9
of the wheels' top speed, braking at 0.6 of the motors' limit, always."""
MOTORS = Pace(wheel_limit=1.0, spin_brake=0.8, spin_gain=None, pivot_max_m=0.12)
"""The motors' limits: wheels up to their top speed, turns on the spot braking at 0.8 of the motors' limit, a
corridor's dead end turned about in one half circle. Its typical run reached 90 % of a static room's floor 0.1-0.4
T_min sooner than the cautious pace before that had its clear wheel limit; not the default because the living room's floor at 480 s fell below 0.90 on two of seeds 0-2 with it
(docs/COVERAGE.md)."""
PACES = {"cautious": CAUTIOUS, "motors": MOTORS}
"""The paces by name (``run_planner(pace=...)``, ``--pace``)."""
DEFAULT_PACE = "cautious"
"""The pace a planner follows unless told otherwise (a name in PACES)."""


def pace_of(pace) -> Pace:
    """A :class:`Pace`, or one of PACES by name."""
    if isinstance(pace, Pace):
        return pace
    if pace not in PACES:
        raise InputError(f"unknown pace {pace!r} (choose from {', '.join(PACES)})", field="pace")
    return PACES[pace]
